//! The error type of the output modules.

use std::path::PathBuf;

/// An error while writing or reading a flem output file. Every message names
/// the file and the object concerned.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output file could not be created.
    #[error("cannot create {}: {reason}", path.display())]
    Create {
        /// The file that was to be created.
        path: PathBuf,
        /// Why, e.g. "directory `out` does not exist".
        reason: String,
    },

    /// A frame could not be committed. The file still holds every frame
    /// before it.
    #[error("cannot write frame {frame} to {}: {source}", path.display())]
    WriteFrame {
        /// The output file.
        path: PathBuf,
        /// Index of the frame that was lost.
        frame: u64,
        /// The underlying HDF5 / I/O error.
        #[source]
        source: hdf5_pure::Error,
    },

    /// Some other object could not be written.
    #[error("cannot write {object} to {}: {source}", path.display())]
    Write {
        /// The output file.
        path: PathBuf,
        /// What was being written, e.g. "/mesh" or "series /history/energy".
        object: String,
        /// The underlying HDF5 / I/O error.
        #[source]
        source: hdf5_pure::Error,
    },

    /// The caller passed data of the wrong shape, type or name; nothing was
    /// written.
    #[error("invalid {object} for {}: {message}", path.display())]
    InvalidData {
        /// The output file.
        path: PathBuf,
        /// What was invalid, e.g. "frame 12" or "mesh".
        object: String,
        /// What is wrong, e.g. "field `stress` has 40 values, expected
        /// n_elements*4 = 48".
        message: String,
    },

    /// The writer cannot continue after an earlier failure it could not
    /// recover from (the file keeps every frame committed before it).
    #[error("output {} is unusable after an earlier error: {reason}", path.display())]
    Unusable {
        /// The output file.
        path: PathBuf,
        /// The earlier failure.
        reason: String,
    },

    /// The file could not be opened as HDF5.
    #[error("cannot open {}: {source}", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// The underlying HDF5 / I/O error.
        #[source]
        source: hdf5_pure::Error,
    },

    /// The file is HDF5 but not a flem output file.
    #[error("{} is not a flem output file: {reason}", path.display())]
    NotFlemFile {
        /// The file.
        path: PathBuf,
        /// What is missing or different.
        reason: String,
    },

    /// The file was written by a newer flem with a layout this one cannot read.
    #[error(
        "{} uses output format version {found}, newer than version {supported} that this flem \
         reads; use a newer flem",
        path.display()
    )]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// Version found in the file.
        found: i64,
        /// Newest version this build reads.
        supported: i64,
    },

    /// An object could not be read.
    #[error("cannot read {object} from {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The object, e.g. "/frames/000003/position".
        object: String,
        /// The underlying HDF5 / I/O error.
        #[source]
        source: hdf5_pure::Error,
    },

    /// An object is missing or has an unexpected type or shape.
    #[error("{} is malformed: {object}: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The object, e.g. "/mesh/junction".
        object: String,
        /// What is wrong.
        message: String,
    },

    /// A frame index past the end was requested.
    #[error("{} has {count} frames, there is no frame {index}", path.display())]
    NoSuchFrame {
        /// The file.
        path: PathBuf,
        /// The requested index.
        index: u64,
        /// Number of frames in the file.
        count: u64,
    },

    /// The XDMF index could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Xdmf {
        /// The `.xdmf` file (or its temporary).
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
}
