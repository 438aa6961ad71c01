//! Parallelism as an explicit argument (as faer's `Par`), and the fixed chunk sizes that
//! make every reduction independent of the thread count.

/// How a pass runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Par {
    /// On the calling thread.
    Seq,
    /// On the current rayon pool (`--threads` sets its size). Drive the run from a
    /// worker of that pool (`ThreadPool::install`, as `flem run` does): called from
    /// another thread, every pass is handed to the pool and waited for, and the short
    /// passes between steps (the separation check) lost about a fifth of their time to
    /// those hand-overs (80k elements, 2 threads).
    #[default]
    Rayon,
}

/// Elements per work chunk. Fixed (never derived from the thread count), so that per-chunk
/// partial sums, reduced in chunk order, give the same bits with 1 or N threads.
pub const ELEMENT_CHUNK: usize = 256;

/// Node groups per work chunk (same reasoning as [`ELEMENT_CHUNK`]).
pub const GROUP_CHUNK: usize = 1024;
