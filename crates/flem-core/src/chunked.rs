//! Passes over fixed-size chunks of a slice, on the calling thread or on the rayon pool as
//! a [`Par`] says. Each chunk is given its index, and per-chunk results come back in chunk
//! order, so what a pass computes does not depend on the thread count.

use rayon::prelude::*;

use crate::par::Par;

/// Calls `body(chunk_index, chunk)` for each `size`-long chunk of `data` (the last may be
/// shorter).
pub fn for_each_chunk_mut<T, F>(par: Par, data: &mut [T], size: usize, body: F)
where
    T: Send,
    F: Fn(usize, &mut [T]) + Sync + Send,
{
    match par {
        Par::Seq => data
            .chunks_mut(size)
            .enumerate()
            .for_each(|(ci, chunk)| body(ci, chunk)),
        Par::Rayon => data
            .par_chunks_mut(size)
            .enumerate()
            .for_each(|(ci, chunk)| body(ci, chunk)),
    }
}

/// `body(chunk_index, chunk)` of each `size`-long chunk of `data`, in chunk order.
pub fn map_chunks_mut<T, R, F>(par: Par, data: &mut [T], size: usize, body: F) -> Vec<R>
where
    T: Send,
    R: Send,
    F: Fn(usize, &mut [T]) -> R + Sync + Send,
{
    match par {
        Par::Seq => data
            .chunks_mut(size)
            .enumerate()
            .map(|(ci, chunk)| body(ci, chunk))
            .collect(),
        Par::Rayon => data
            .par_chunks_mut(size)
            .enumerate()
            .map(|(ci, chunk)| body(ci, chunk))
            .collect(),
    }
}

/// `body(i, chunk, item)` for the `i`-th `size`-long chunk of `data` and the `i`-th item
/// of `items` (as many as there are chunks), `min_len` items at least per task.
pub fn for_each_chunk_zip_mut<T, U, F>(
    par: Par,
    data: &mut [T],
    size: usize,
    items: &mut [U],
    min_len: usize,
    body: F,
) where
    T: Send,
    U: Send,
    F: Fn(usize, &mut [T], &mut U) + Sync + Send,
{
    debug_assert_eq!(data.len().div_ceil(size), items.len());
    match par {
        Par::Seq => data
            .chunks_mut(size)
            .zip(items.iter_mut())
            .enumerate()
            .for_each(|(i, (chunk, item))| body(i, chunk, item)),
        Par::Rayon => data
            .par_chunks_mut(size)
            .zip(items.par_iter_mut())
            .enumerate()
            .with_min_len(min_len)
            .for_each(|(i, (chunk, item))| body(i, chunk, item)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_schedules_visit_every_chunk_once_with_its_index() {
        for par in [Par::Seq, Par::Rayon] {
            let mut data = vec![0usize; 1000];
            for_each_chunk_mut(par, &mut data, 64, |ci, chunk| {
                for (i, v) in chunk.iter_mut().enumerate() {
                    *v += ci * 64 + i;
                }
            });
            assert!(data.iter().enumerate().all(|(i, &v)| v == i), "{par:?}");
            let lengths = map_chunks_mut(par, &mut data, 64, |ci, chunk| (ci, chunk.len()));
            assert_eq!(lengths.len(), 16);
            assert!(lengths.iter().enumerate().all(|(i, &(ci, _))| ci == i));
            assert_eq!(lengths[15].1, 1000 - 15 * 64);
        }
    }

    #[test]
    fn seq_runs_on_the_calling_thread() {
        let caller = std::thread::current().id();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let mut data = vec![0u8; 4096];
        let threads = pool.install(|| {
            map_chunks_mut(Par::Seq, &mut data, 16, |_, _| std::thread::current().id())
        });
        // Inside `install` the caller is a pool worker; outside it, the test thread.
        assert!(threads.windows(2).all(|w| w[0] == w[1]));
        let outside = map_chunks_mut(Par::Seq, &mut data, 16, |_, _| std::thread::current().id());
        assert!(outside.iter().all(|&t| t == caller));
    }
}
