//! Data parallelism for the per-track and per-row loops of crowd-sized frames, on scoped
//! standard threads (no thread pool, no dependency). Work is split into contiguous chunks of
//! at least `min_chunk` items, one per thread (or, for uneven items, into more chunks of
//! about equal estimated work that the threads take in turn: [`map_balanced`]), and results
//! are put back in input order, so every result is independent of the thread count (each
//! item is computed by the same code whichever thread runs it). Small inputs run on the
//! calling thread.
//!
//! The thread count is `CROWDSORT_THREADS` when set to a positive integer, else the
//! machine's available parallelism.

use std::cell::Cell;
use std::sync::OnceLock;

thread_local! {
    /// Set on the workers of an outer parallel loop, whose nested [`join`]s then run in turn.
    static WORKER: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` as a worker of an outer parallel loop (one thread per core already busy): the
/// [`join`]s inside it run on this thread instead of spawning more.
pub fn as_worker<R>(f: impl FnOnce() -> R) -> R {
    let was = WORKER.with(|w| w.replace(true));
    let r = f();
    WORKER.with(|w| w.set(was));
    r
}

/// Runs `a` on this thread and `b` beside it on a scoped thread, unless this thread is already
/// a worker of an outer parallel loop or one thread is configured (then `b` runs after `a`).
/// `b`'s panic comes back as its `Err`, as `JoinHandle::join` gives it.
pub fn join<A, B: Send>(
    a: impl FnOnce() -> A,
    b: impl FnOnce() -> B + Send,
) -> (A, std::thread::Result<B>) {
    if threads() == 1 || WORKER.with(Cell::get) {
        let ra = a();
        return (ra, Ok(b()));
    }
    std::thread::scope(|s| {
        let hb = s.spawn(b);
        let ra = a();
        (ra, hb.join())
    })
}

/// Threads the loops may use (at least 1).
pub fn threads() -> usize {
    static THREADS: OnceLock<usize> = OnceLock::new();
    *THREADS.get_or_init(|| {
        std::env::var("CROWDSORT_THREADS")
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
            .filter(|&n| n > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    })
}

/// Chunk length for `len` items: `len` itself when one thread should do it all (one thread
/// configured, or this thread a worker of an outer parallel loop).
fn chunk_len(len: usize, min_chunk: usize) -> usize {
    if WORKER.with(Cell::get) {
        return len.max(1);
    }
    let parts = threads().min(len / min_chunk.max(1)).max(1);
    len.div_ceil(parts).max(1)
}

/// `f(start, chunk)` over contiguous chunks of `items` (`start` is the chunk's offset), the
/// results in chunk order.
pub fn map_chunks<T: Sync, R: Send>(
    items: &[T],
    min_chunk: usize,
    f: impl Fn(usize, &[T]) -> R + Sync,
) -> Vec<R> {
    let len = chunk_len(items.len(), min_chunk);
    if len >= items.len() {
        return vec![f(0, items)];
    }
    spawn_chunks(items.chunks(len), len, &f)
}

/// [`map_chunks`] of an `f` that returns a list per chunk, the lists concatenated in chunk
/// order (a single chunk's list comes back as it is, without a copy).
pub fn flat_map_chunks<T: Sync, R: Send>(
    items: &[T],
    min_chunk: usize,
    f: impl Fn(usize, &[T]) -> Vec<R> + Sync,
) -> Vec<R> {
    let mut parts = map_chunks(items, min_chunk, f);
    if parts.len() == 1 {
        return parts.pop().unwrap_or_default();
    }
    let mut all = Vec::with_capacity(parts.iter().map(Vec::len).sum());
    for part in parts {
        all.extend(part);
    }
    all
}

/// Chunks per thread in [`map_balanced`]: enough that a thread which drew the heavy items
/// does not hold the others up for long, few enough that taking a chunk costs nothing.
const CHUNKS_PER_THREAD: usize = 8;

/// `f(chunk)` over contiguous chunks of `items` of about equal total `weight` (an estimate of
/// each item's work), the results in chunk order. The threads take the chunks in turn as they
/// finish the previous one, so that uneven items (a crowd's few large association components
/// among thousands of small ones) keep every core busy. Inputs of less than twice
/// `min_weight` in all run on the calling thread, as one chunk.
pub fn map_balanced<T: Sync, R: Send>(
    items: &[T],
    weight: impl Fn(&T) -> u64,
    min_weight: u64,
    f: impl Fn(&[T]) -> R + Sync,
) -> Vec<R> {
    let total: u64 = items.iter().map(&weight).sum();
    let threads = if WORKER.with(Cell::get) { 1 } else { threads() };
    let max_chunks = (total / min_weight.max(1)) as usize;
    let chunks = (threads * CHUNKS_PER_THREAD).min(max_chunks);
    if threads == 1 || chunks < 2 {
        return vec![f(items)];
    }
    // Cut where the running weight passes each multiple of `total / chunks`.
    let (mut cuts, mut sum) = (vec![0], 0u64);
    for (k, item) in items.iter().enumerate() {
        sum += weight(item);
        if sum * chunks as u64 >= total * cuts.len() as u64 && k + 1 < items.len() {
            cuts.push(k + 1);
        }
    }
    cuts.push(items.len());
    let parts: Vec<&[T]> = cuts.windows(2).map(|w| &items[w[0]..w[1]]).collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let take = || {
        as_worker(|| {
            let mut done = Vec::new();
            loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(part) = parts.get(k) else {
                    return done;
                };
                done.push((k, f(part)));
            }
        })
    };
    let mut results: Vec<Option<R>> = std::iter::repeat_with(|| None).take(parts.len()).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (1..threads.min(parts.len()))
            .map(|_| s.spawn(take))
            .collect();
        let mine = take();
        for done in handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .chain([mine])
        {
            for (k, r) in done {
                results[k] = Some(r);
            }
        }
    });
    results.into_iter().flatten().collect()
}

/// `f(start, chunk)` over contiguous chunks of `items` (`start` is the chunk's offset), in
/// parallel.
pub fn for_each_chunk_mut<T: Send>(
    items: &mut [T],
    min_chunk: usize,
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    map_chunks_mut(items, min_chunk, f);
}

/// `f(start, chunk)` over contiguous mutable chunks of `items` (`start` is the chunk's
/// offset), in parallel, the results in chunk order.
pub fn map_chunks_mut<T: Send, R: Send>(
    items: &mut [T],
    min_chunk: usize,
    f: impl Fn(usize, &mut [T]) -> R + Sync,
) -> Vec<R> {
    let len = chunk_len(items.len(), min_chunk);
    if len >= items.len() {
        return vec![f(0, items)];
    }
    spawn_chunks(items.chunks_mut(len), len, &f)
}

/// `f(k * len, chunk)` for the `k`-th chunk of `chunks`, each on a scoped thread of its own,
/// the results in chunk order (a chunk's panic is raised again here).
fn spawn_chunks<C: Send, R: Send>(
    chunks: impl Iterator<Item = C>,
    len: usize,
    f: &(impl Fn(usize, C) -> R + Sync),
) -> Vec<R> {
    std::thread::scope(|s| {
        let handles: Vec<_> = chunks
            .enumerate()
            .map(|(k, c)| s.spawn(move || f(k * len, c)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    })
}

/// `f(first_row, rows)` over contiguous chunks of the whole `dim`-long rows of `data` (a
/// row-major matrix, e.g. a frame's embeddings), at least `min_rows` rows each, in parallel
/// (a remainder shorter than `dim` comes last, as a chunk of its own).
pub fn for_each_rows_mut<T: Send>(
    data: &mut [T],
    dim: usize,
    min_rows: usize,
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    let rows = data.len().checked_div(dim).unwrap_or(0);
    let len = chunk_len(rows, min_rows);
    if len >= rows {
        f(0, data);
        return;
    }
    std::thread::scope(|s| {
        let f = &f;
        for (k, c) in data.chunks_mut(len * dim).enumerate() {
            s.spawn(move || f(k * len, c));
        }
    });
}

/// `f(start, a_chunk, b_chunk)` over matching contiguous chunks of two equally long slices
/// (e.g. the means and covariances of a track batch), in parallel.
pub fn for_each_chunk_mut2<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    min_chunk: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) + Sync,
) {
    let n = a.len().min(b.len());
    let (a, b) = (&mut a[..n], &mut b[..n]);
    let len = chunk_len(n, min_chunk);
    if len >= n {
        f(0, a, b);
        return;
    }
    std::thread::scope(|s| {
        let f = &f;
        for (k, (ca, cb)) in a.chunks_mut(len).zip(b.chunks_mut(len)).enumerate() {
            s.spawn(move || f(k * len, ca, cb));
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_everything_in_order() {
        let items: Vec<u64> = (0..10_007).collect();
        for min in [1, 100, 20_000] {
            let sums = map_chunks(&items, min, |start, c| (start, c.iter().sum::<u64>()));
            let total: u64 = sums.iter().map(|s| s.1).sum();
            assert_eq!(total, items.iter().sum::<u64>());
            assert_eq!(sums[0].0, 0);
            assert!(sums.windows(2).all(|w| w[0].0 < w[1].0));
        }
        let (mut a, mut b) = (vec![0usize; 5000], vec![0usize; 5000]);
        for_each_chunk_mut2(&mut a, &mut b, 7, |start, ca, cb| {
            for (k, (x, y)) in ca.iter_mut().zip(cb.iter_mut()).enumerate() {
                *x = start + k;
                *y = 2 * (start + k);
            }
        });
        assert!(a.iter().enumerate().all(|(k, &v)| v == k));
        assert!(b.iter().enumerate().all(|(k, &v)| v == 2 * k));
        let mut c = vec![0usize; 3001];
        for_each_chunk_mut(&mut c, 7, |start, cs| {
            for (k, x) in cs.iter_mut().enumerate() {
                *x = start + k;
            }
        });
        assert!(c.iter().enumerate().all(|(k, &v)| v == k));
        for (len, dim, min) in [
            (3 * 5_000, 3, 7),
            (3 * 5_000 + 2, 3, 7),
            (10, 0, 1),
            (12, 4, 100),
        ] {
            let mut m = vec![0usize; len];
            for_each_rows_mut(&mut m, dim, min, |first, rows| {
                for (k, x) in rows.iter_mut().enumerate() {
                    *x = first * dim.max(1) + k;
                }
            });
            let want: Vec<usize> = (0..len).collect();
            assert_eq!(m, want, "{len} values in rows of {dim}");
        }
        for min in [1, 100, 20_000] {
            let mut d = vec![1u64; 10_007];
            let parts = map_chunks_mut(&mut d, min, |start, cs| {
                cs.iter_mut().for_each(|x| *x += start as u64);
                (start, cs.len())
            });
            assert_eq!(parts.iter().map(|p| p.1).sum::<usize>(), d.len());
            assert!(parts.windows(2).all(|w| w[0].0 + w[0].1 == w[1].0));
            assert!(d.iter().all(|&x| x >= 1));
        }
        assert_eq!(map_chunks(&[] as &[u8], 4, |_, c| c.len()), vec![0]);
        // Uneven weights: the chunks still cover everything, in order, none is empty, there
        // are at most eight a thread, and the heavy items do not all land in one chunk.
        let items: Vec<u64> = (0..2_000)
            .map(|k| if k % 97 == 0 { 5_000 } else { 1 })
            .collect();
        for min in [1, 1_000, 1_000_000] {
            let parts = map_balanced(&items, |&w| w, min, |c| c.to_vec());
            assert_eq!(parts.concat(), items, "min weight {min}");
            assert!(parts.iter().all(|p| !p.is_empty()), "min weight {min}");
            assert!(
                parts.len() <= threads() * CHUNKS_PER_THREAD,
                "min weight {min}"
            );
            let heaviest = parts.iter().map(|p| p.iter().sum::<u64>()).max();
            if min == 1_000 && threads() > 1 {
                assert!(parts.len() > 2 && heaviest < Some(items.iter().sum::<u64>() / 2));
            }
        }
        assert_eq!(map_balanced(&[] as &[u64], |&w| w, 1, |c| c.len()), vec![0]);
        let items: Vec<u32> = (0..5_003).collect();
        for min in [1, 100, 20_000] {
            let doubled = flat_map_chunks(&items, min, |start, cs| {
                cs.iter()
                    .enumerate()
                    .flat_map(|(k, &x)| [(start + k) as u32, x])
                    .collect()
            });
            let want: Vec<u32> = items.iter().flat_map(|&x| [x, x]).collect();
            assert_eq!(doubled, want, "min chunk {min}");
        }
    }
}
