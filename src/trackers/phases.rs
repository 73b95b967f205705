//! Where a tracker's time goes, by phase (Kalman predict, candidate search and costs,
//! assignment, Kalman and gallery update), for `crowdsort bench scale`. Off by default; while
//! off, a phase boundary costs one thread-local read.
//!
//! Accounting is exclusive: a phase entered inside another (the cost callback a dense stage
//! calls from inside its assignment) pauses the outer one, so the phases never count the same
//! time twice. Times are per thread; trackers record on the thread that calls `update`.

use std::cell::Cell;
use std::time::{Duration, Instant};

/// A phase of a tracker's frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Kalman predict (and camera-motion warps).
    Predict,
    /// Candidate search (gating) and the costs of the pairs.
    Costs,
    /// Assignment (the solver) and stage bookkeeping.
    Assign,
    /// Kalman update of the matches and appearance galleries.
    Update,
}

const PHASES: usize = 4;

/// Time spent per phase since the last [`take`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhaseTimes {
    /// Per [`Phase`], in declaration order.
    pub spent: [Duration; PHASES],
}

impl PhaseTimes {
    /// Time spent in `phase`.
    pub fn get(&self, phase: Phase) -> Duration {
        self.spent[phase as usize]
    }
}

thread_local! {
    static ENABLED: Cell<bool> = const { Cell::new(false) };
    static SPENT: Cell<[Duration; PHASES]> = const { Cell::new([Duration::ZERO; PHASES]) };
    static CURRENT: Cell<Option<(Phase, Instant)>> = const { Cell::new(None) };
}

/// Turns recording on or off for this thread.
pub fn enable(on: bool) {
    ENABLED.with(|e| e.set(on));
}

/// Whether recording is on for this thread.
pub fn enabled() -> bool {
    ENABLED.with(Cell::get)
}

/// Adds `times` (recorded on another thread) to this thread's.
pub fn absorb(times: PhaseTimes) {
    for (k, d) in times.spent.iter().enumerate() {
        SPENT.with(|s| {
            let mut v = s.get();
            v[k] += *d;
            s.set(v);
        });
    }
}

/// The times recorded on this thread since the last call, resetting them.
pub fn take() -> PhaseTimes {
    PhaseTimes {
        spent: SPENT.with(|s| s.replace([Duration::ZERO; PHASES])),
    }
}

fn add(phase: Phase, d: Duration) {
    SPENT.with(|s| {
        let mut v = s.get();
        v[phase as usize] += d;
        s.set(v);
    });
}

/// Runs `f`, counting its time (less that of phases nested in it) to `phase`.
pub fn timed<R>(phase: Phase, f: impl FnOnce() -> R) -> R {
    if !ENABLED.with(Cell::get) {
        return f();
    }
    let now = Instant::now();
    let outer = CURRENT.with(|c| c.replace(Some((phase, now))));
    if let Some((p, since)) = outer {
        add(p, now - since);
    }
    let r = f();
    let end = Instant::now();
    if let Some((p, since)) = CURRENT.with(|c| c.replace(outer.map(|(q, _)| (q, end)))) {
        add(p, end - since);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spin(d: Duration) {
        let t = Instant::now();
        while t.elapsed() < d {}
    }

    #[test]
    fn nested_phases_are_exclusive() {
        let _ = take();
        timed(Phase::Assign, spin_ms);
        assert_eq!(take(), PhaseTimes::default(), "recorded while disabled");
        enable(true);
        let start = Instant::now();
        timed(Phase::Assign, || {
            spin(Duration::from_millis(4));
            timed(Phase::Costs, || spin(Duration::from_millis(6)));
        });
        let total = start.elapsed();
        enable(false);
        let t = take();
        let (a, c) = (t.get(Phase::Assign), t.get(Phase::Costs));
        assert!(
            c >= Duration::from_millis(6) && a >= Duration::from_millis(4),
            "{t:?}"
        );
        // Counted once: the two add up to the wall time, not to more.
        assert!(a + c <= total, "{t:?} over {total:?}");
        assert_eq!(t.get(Phase::Predict), Duration::ZERO);
    }

    #[test]
    fn the_switch_is_per_thread_and_absorbed_times_add_up() {
        let _ = take();
        assert!(!enabled(), "off by default");
        enable(true);
        assert!(enabled());
        std::thread::spawn(|| assert!(!enabled(), "another thread starts off"))
            .join()
            .unwrap();
        enable(false);
        assert!(!enabled());
        let ms = Duration::from_millis;
        let times = PhaseTimes {
            spent: [ms(1), ms(2), ms(3), ms(4)],
        };
        absorb(times);
        absorb(times);
        let t = take();
        assert_eq!(t.spent, [ms(2), ms(4), ms(6), ms(8)]);
        assert_eq!(t.get(Phase::Update), ms(8));
        assert_eq!(take(), PhaseTimes::default(), "take resets");
    }

    fn spin_ms() {
        spin(Duration::from_millis(1));
    }
}
