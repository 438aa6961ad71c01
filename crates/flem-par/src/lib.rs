//! # flem-par: parallelism as an explicit argument
//!
//! A leaf crate holding only [`Par`], so that flem-contact and flem-core (which depends on
//! flem-contact) take the same argument; flem-core re-exports it as `flem_core::Par`.

/// How a pass runs (as faer's `Par`): the results are the same bits either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Par {
    /// On the calling thread.
    Seq,
    /// On the current rayon pool (`--threads` sets its size). Drive the run from a
    /// worker of that pool (`ThreadPool::install`, as `flem run` does): called from
    /// another thread, every pass is handed to the pool and waited for, which costs the
    /// short passes between steps a large share of their time.
    #[default]
    Rayon,
}
