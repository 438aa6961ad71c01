//! HDF5 writer and reader for the layout described in [the module
//! docs](crate::output).
//!
//! # Writer design
//!
//! [`H5Writer::create`] builds the initial file (root attributes, `/mesh`,
//! empty `/time` and `/step`) in memory, writes it to `<file>.tmp`, `fsync`s it
//! and renames it into place, so a half-written file never carries the final
//! name. It then opens one `hdf5-pure` read-write session
//! ([`hdf5_pure::File::open_rw`]) without `hdf5-pure`'s own lock and keeps it
//! for the whole run, while a second handle holds a shared advisory lock on
//! the file (see [Reading a file that is being
//! written](crate::output#reading-a-file-that-is-being-written)).
//!
//! The files: `writer.rs` (the session, frames and series), `create.rs` (the
//! initial file and the checks of the path), `options.rs` (the writer's options),
//! `check.rs` (the caller's arrays),
//! `values.rs` (conversions to `hdf5-pure`'s types), `reader.rs`.
//!
//! Each [`H5Writer::write_frame`] stages the frame group with its attributes
//! and datasets, one entry on `/time` and `/step` (`append_staged`) and every
//! buffered [`H5Writer::append_series`] value, then runs a single `commit`.
//! `hdf5-pure` writes everything new past the end of the file and repoints the
//! superblock last, so the file on disk is always the state after some
//! complete commit. If a commit fails, the writer drops the session (which
//! discards the staged edits), reopens the file and carries on from what the
//! file holds; the error names the frame that was lost.
//!
//! Frame datasets are contiguous. Appendable 1-D datasets (`/time`, `/step`,
//! series) are chunked with an unlimited dimension and chunks of at most
//! [`MAX_CHUNK_ELEMENTS`] elements.

mod check;
mod create;
mod options;
mod reader;
#[cfg(test)]
mod tests;
mod values;
mod writer;

pub use options::{WriterOptions, XdmfUpdate, MAX_CHUNK_ELEMENTS};
pub use reader::H5Reader;
pub use writer::H5Writer;
