//! The recent observations of an OC-SORT track (Cao et al. 2023; the official
//! `KalmanBoxTracker.observations` reduced to the ages its `k_previous_obs` can still read),
//! ages ascending. Up to [`INLINE`] of them are held in the track itself, so the per-frame
//! passes over a crowd's tracks follow no pointer; more (a `delta_t` above 3) go to the heap.

use std::collections::VecDeque;

use super::observations::Observation;

/// Observations held inline: `delta_t + 1` with the official `delta_t = 3`.
const INLINE: usize = 4;

const EMPTY: (u32, Observation) = (
    0,
    Observation {
        tlwh: [0.0; 4],
        score: 0.0,
    },
);

/// `(age, observation)` pairs, ages ascending.
#[derive(Debug, Clone)]
pub(super) enum Recent {
    /// The first `len` entries of `items`.
    Inline {
        len: usize,
        items: [(u32, Observation); INLINE],
    },
    /// More than [`INLINE`] entries.
    Heap(VecDeque<(u32, Observation)>),
}

impl Default for Recent {
    fn default() -> Self {
        Self::Inline {
            len: 0,
            items: [EMPTY; INLINE],
        }
    }
}

impl Recent {
    /// The entries, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &(u32, Observation)> {
        let (a, b) = match self {
            Self::Inline { len, items } => (&items[..*len], &[][..]),
            Self::Heap(v) => v.as_slices(),
        };
        a.iter().chain(b)
    }

    /// The observations, oldest first, to edit in place.
    pub fn observations_mut(&mut self) -> impl Iterator<Item = &mut Observation> {
        let (a, b) = match self {
            Self::Inline { len, items } => (&mut items[..*len], &mut [][..]),
            Self::Heap(v) => v.as_mut_slices(),
        };
        a.iter_mut().chain(b).map(|(_, o)| o)
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        match self {
            Self::Inline { len, .. } => *len,
            Self::Heap(v) => v.len(),
        }
    }

    /// The newest entry.
    pub fn back(&self) -> Option<&(u32, Observation)> {
        match self {
            Self::Inline { len, items } => len.checked_sub(1).map(|i| &items[i]),
            Self::Heap(v) => v.back(),
        }
    }

    /// Drops the entries older than `oldest`, then appends `entry` (whose age is newer than
    /// every entry's, and never below `oldest`).
    pub fn push(&mut self, entry: (u32, Observation), oldest: u32) {
        match self {
            Self::Inline { len, items } => {
                let drop = items[..*len]
                    .iter()
                    .take_while(|(k, _)| *k < oldest)
                    .count();
                items.copy_within(drop..*len, 0);
                *len -= drop;
                if *len < INLINE {
                    items[*len] = entry;
                    *len += 1;
                } else {
                    let mut v: VecDeque<_> = items.iter().copied().collect();
                    v.push_back(entry);
                    *self = Self::Heap(v);
                }
            }
            Self::Heap(v) => {
                while v.front().is_some_and(|(k, _)| *k < oldest) {
                    v.pop_front();
                }
                v.push_back(entry);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(k: u32) -> (u32, Observation) {
        let o = Observation {
            tlwh: [k as f32, 1.0, 2.0, 3.0],
            score: 0.5,
        };
        (k, o)
    }

    #[test]
    fn keeps_the_entries_from_oldest_on_inline_or_on_the_heap() {
        // Against a plain deque for windows that fit inline and windows that spill.
        for window in [0u32, 1, 2, 3, 4, 6, 9] {
            let mut r = Recent::default();
            let mut want: VecDeque<(u32, Observation)> = VecDeque::new();
            for age in (1u32..80).filter(|a| a % 7 != 3 && a % 11 != 5) {
                let oldest = age.saturating_sub(window);
                r.push(obs(age), oldest);
                want.retain(|(k, _)| *k >= oldest);
                want.push_back(obs(age));
                let got: Vec<_> = r.iter().copied().collect();
                assert_eq!(got, Vec::from(want.clone()), "window {window} age {age}");
                assert_eq!(r.len(), want.len());
                assert_eq!(r.back(), want.back());
            }
            let spilled = matches!(r, Recent::Heap(_));
            assert_eq!(spilled, window + 1 > INLINE as u32, "window {window}");
            for o in r.observations_mut() {
                o.score = 2.0;
            }
            assert!(r.iter().all(|(_, o)| o.score == 2.0));
        }
        let empty = Recent::default();
        assert_eq!(
            (empty.len(), empty.back(), empty.iter().count()),
            (0, None, 0)
        );
    }
}
