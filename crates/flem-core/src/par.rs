//! Parallelism as an explicit argument (as faer's `Par`), and the fixed chunk sizes that
//! make every reduction independent of the thread count.

/// How a pass runs: defined in the leaf crate `flem-par`, so that flem-contact takes the
/// same argument.
pub use flem_par::Par;

/// Elements per work chunk. Fixed (never derived from the thread count), so that per-chunk
/// partial sums, reduced in chunk order, give the same bits with 1 or N threads.
pub const ELEMENT_CHUNK: usize = 256;

/// Node groups per work chunk (same reasoning as [`ELEMENT_CHUNK`]).
pub const GROUP_CHUNK: usize = 1024;
