//! # flem-io: scenario files, meshes and output
//!
//! - [`scenario`]: the TOML scenario format (SI units, tension positive, angles in
//!   degrees), parsed with errors that name the file, line, column and key;
//! - [`mesh`]: structured mesh generators (rectangles, mapped four-sided regions, joined
//!   regions) with named node, edge and element sets;
//! - [`model_build`]: turns a scenario and its mesh into the engine's model and stages;
//! - [`output`]: HDF5 time-history output (format version 1) with an XDMF index, and its
//!   reader.

pub mod mesh;
pub mod model_build;
pub mod output;
pub mod scenario;
