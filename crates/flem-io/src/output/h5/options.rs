//! The options of an [`H5Writer`](super::H5Writer): a leaf of the writer's files, read by
//! `create.rs` (the initial file) and `writer.rs` (the session).

/// Largest chunk dimension (in elements) the writer ever creates.
pub const MAX_CHUNK_ELEMENTS: u64 = 65_535;

/// Default chunk length of series datasets.
pub(super) const DEFAULT_SERIES_CHUNK: u64 = 1024;

/// When the writer writes the `.xdmf` index beside the `.h5` file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum XdmfUpdate {
    /// Never; call [`write_xdmf`](crate::output::write_xdmf) yourself if needed.
    Never,
    /// After every committed frame, so the index lists exactly the committed
    /// frames: written whole at the first (via `<name>.xdmf.tmp` and a
    /// rename), then extended in place by each frame's grid (see
    /// [`xdmf`](crate::output::xdmf)).
    EveryFrame,
    /// Once, in [`H5Writer::close`](super::H5Writer::close).
    OnClose,
}

/// Options of an [`H5Writer`](super::H5Writer).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriterOptions {
    /// `fsync` at every commit (default `true`): a committed frame survives a
    /// power loss. With `false` nothing is `fsync`ed before
    /// [`H5Writer::close`](super::H5Writer::close): a committed frame survives a crash or kill of the
    /// process (its bytes are in the OS page cache), but a power loss during
    /// the run can leave the whole file unreadable.
    pub sync_each_frame: bool,
    /// When to maintain the `.xdmf` index (default [`XdmfUpdate::EveryFrame`]).
    pub xdmf: XdmfUpdate,
    /// Chunk length in elements of datasets created by
    /// [`H5Writer::append_series`](super::H5Writer::append_series) (default 1024, clamped to
    /// 1..=[`MAX_CHUNK_ELEMENTS`]).
    pub series_chunk: u64,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            sync_each_frame: true,
            xdmf: XdmfUpdate::EveryFrame,
            series_chunk: DEFAULT_SERIES_CHUNK,
        }
    }
}
