//! Data parallelism over both cores without a thread pool: the planners' hot loops (grasp
//! detection, images, classification, normals, ICP, the wall planner's settling) split their
//! work into blocks that scoped threads take in turn.

use std::sync::atomic::{AtomicUsize, Ordering};

/// How many blocks the work is split into (fewer when `min_chunk` says so): enough that the
/// cores finish within a block of each other when items cost unevenly (a detection sample on
/// the stone's edge costs several times one on a face; one chunk per core left a core idle
/// for a sixth of the reorientation planner's time).
const BLOCKS: usize = 16;

/// Splits `0..n` into contiguous blocks of at least `min_chunk` items and maps each with `f`,
/// the cores taking the next block as they finish one (on one core, or for small `n`,
/// inline). Results come back in block order, and the blocks depend on `n` and `min_chunk`
/// alone, so neither a merge nor a sum of the results depends on the core count.
pub(crate) fn par_chunks<T: Send>(
    n: usize,
    min_chunk: usize,
    f: impl Fn(std::ops::Range<usize>) -> T + Sync,
) -> Vec<T> {
    let block = block_len(n, min_chunk);
    let blocks = n.div_ceil(block).max(1);
    let range = |b: usize| b * block..((b + 1) * block).min(n);
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get()).min(blocks);
    if threads == 1 {
        return (0..blocks).map(|b| f(range(b))).collect();
    }
    let next = AtomicUsize::new(0);
    let mut done: Vec<(usize, T)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                let (f, next, range) = (&f, &next, &range);
                s.spawn(move || {
                    let mut mine = Vec::new();
                    loop {
                        let b = next.fetch_add(1, Ordering::Relaxed);
                        if b >= blocks {
                            return mine;
                        }
                        mine.push((b, f(range(b))));
                    }
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    });
    done.sort_by_key(|(b, _)| *b);
    done.into_iter().map(|(_, t)| t).collect()
}

/// The items per block [`par_chunks`] splits `n` items into.
fn block_len(n: usize, min_chunk: usize) -> usize {
    n.div_ceil(BLOCKS).max(min_chunk.max(1))
}

/// [`par_chunks`] writing into two outputs, `a` holding `a.1` values for each item and `b`
/// holding `b.1`: `f` gets each block's item range and its parts of both, to fill in place
/// (no block's results are gathered and copied: a plan's grasp images are 60 MB).
pub(crate) fn par_fill_pair<A: Send, B: Send>(
    a: (&mut [A], usize),
    b: (&mut [B], usize),
    min_chunk: usize,
    f: impl Fn(std::ops::Range<usize>, &mut [A], &mut [B]) + Sync,
) {
    let (per_a, per_b) = (a.1.max(1), b.1.max(1));
    let n = (a.0.len() / per_a).min(b.0.len() / per_b);
    let block = block_len(n, min_chunk);
    let parts: Vec<std::sync::Mutex<(&mut [A], &mut [B])>> = a.0[..n * per_a]
        .chunks_mut(block * per_a)
        .zip(b.0[..n * per_b].chunks_mut(block * per_b))
        .map(std::sync::Mutex::new)
        .collect();
    par_chunks(n, min_chunk, |r| {
        if let Some(part) = parts.get(r.start / block) {
            let mut part = part.lock().unwrap_or_else(|p| p.into_inner());
            let (pa, pb) = &mut *part;
            f(r, pa, pb);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn par_chunks_covers_everything_in_order() {
        let parts = par_chunks(10_001, 100, |r| r.len());
        assert_eq!(parts.iter().sum::<usize>(), 10_001);
        assert_eq!(par_chunks(5, 100, |r| r), vec![0..5]);
        assert_eq!(par_chunks(0, 8, |r| r), vec![0..0]);
        // Blocks in order, contiguous, none smaller than asked but the last.
        let blocks = par_chunks(1000, 10, |r| r);
        assert_eq!(blocks.len(), 16);
        assert!(blocks.windows(2).all(|w| w[0].end == w[1].start && w[0].len() >= 10));
        assert_eq!((blocks[0].start, blocks[15].end), (0, 1000));
    }

    #[test]
    fn par_fill_pair_gives_each_block_its_own_parts() {
        let (mut a, mut b) = (vec![0usize; 3 * 1001], vec![0u8; 1001]);
        par_fill_pair((&mut a, 3), (&mut b, 1), 10, |r, pa, pb| {
            assert_eq!((pa.len(), pb.len()), (3 * r.len(), r.len()));
            for (k, v) in pa.iter_mut().enumerate() {
                *v = r.start * 3 + k;
            }
            pb.fill(1);
        });
        assert!(a.iter().enumerate().all(|(k, v)| k == *v));
        assert!(b.iter().all(|&v| v == 1));
        par_fill_pair((&mut [0u8; 0], 4), (&mut [0u8; 0], 1), 1, |r, _, _| assert!(r.is_empty()));
    }
}
