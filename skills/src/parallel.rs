//! Data parallelism over both cores without a thread pool: the planners' hot loops (grasp
//! detection, images, classification, normals, ICP, the wall planner's settling) split their
//! work into one contiguous chunk per core on scoped threads.

/// Splits `0..n` into one contiguous chunk per core and maps each with `f` on its own
/// scoped thread (on one core, or for small `n`, inline). Results come back in chunk order.
pub(crate) fn par_chunks<T: Send>(
    n: usize,
    min_chunk: usize,
    f: impl Fn(std::ops::Range<usize>) -> T + Sync,
) -> Vec<T> {
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get()).min(n / min_chunk.max(1)).max(1);
    if threads == 1 {
        return vec![f(0..n)];
    }
    let step = n.div_ceil(threads);
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                let f = &f;
                s.spawn(move || f(k * step..((k + 1) * step).min(n)))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn par_chunks_covers_everything_in_order() {
        let parts = par_chunks(10_001, 100, |r| r.len());
        assert_eq!(parts.iter().sum::<usize>(), 10_001);
        assert_eq!(par_chunks(5, 100, |r| r), vec![0..5]);
    }
}
