//! HDF5 writer and reader for the layout described in [the module
//! docs](crate::output).
//!
//! # Writer design
//!
//! [`H5Writer::create`] builds the initial file (root attributes, `/mesh`,
//! empty `/time` and `/step`) in memory, writes it to `<file>.tmp`, `fsync`s it
//! and renames it into place, so a half-written file never carries the final
//! name. It then opens one `hdf5-pure` read-write session
//! ([`hdf5_pure::File::open_rw`]) and keeps it for the whole run; the session
//! holds an exclusive advisory lock on the file (see [Reading a file that is
//! being written](crate::output#reading-a-file-that-is-being-written)).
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

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write as _;
use std::path::{Path, PathBuf};

use hdf5_pure::{
    AttrValue, DType, DatasetBuilder, File, FileAccessProperties, FileBuilder, MaxExtent,
    SyncPolicy,
};

use super::xdmf::{self, XdmfField, XdmfFrame};
use super::{
    ArrayData, AttrScalar, Center, Field, FieldArray, FieldValues, FileHeader, Frame, FrameData,
    Mesh, MeshData, OutputError, StoredHeader, ValueType, FORMAT_NAME, FORMAT_VERSION,
};

/// Largest chunk dimension (in elements) the writer ever creates.
pub const MAX_CHUNK_ELEMENTS: u64 = 65_535;

/// Chunk length of `/time` and `/step`.
const INDEX_CHUNK: u64 = 256;

/// Default chunk length of series datasets.
const DEFAULT_SERIES_CHUNK: u64 = 1024;

/// Attribute names of a frame group that [`FrameData::attrs`] may not reuse.
const RESERVED_FRAME_ATTRS: [&str; 4] = ["time", "step", "stage", "stage_name"];

/// Root-level names a series path may not start with.
const RESERVED_ROOT_NAMES: [&str; 4] = ["mesh", "frames", "time", "step"];

/// When the writer rewrites the `.xdmf` index beside the `.h5` file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum XdmfUpdate {
    /// Never; call [`write_xdmf`](super::write_xdmf) yourself if needed.
    Never,
    /// After every committed frame (atomically, via `<name>.xdmf.tmp` and a
    /// rename), so the index always lists exactly the committed frames.
    EveryFrame,
    /// Once, in [`H5Writer::close`].
    OnClose,
}

/// Options of an [`H5Writer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriterOptions {
    /// `fsync` at every commit (default `true`): a committed frame survives a
    /// power loss. With `false` nothing is `fsync`ed before
    /// [`H5Writer::close`]: a committed frame survives a crash or kill of the
    /// process (its bytes are in the OS page cache), but a power loss during
    /// the run can leave the whole file unreadable.
    pub sync_each_frame: bool,
    /// When to maintain the `.xdmf` index (default [`XdmfUpdate::EveryFrame`]).
    pub xdmf: XdmfUpdate,
    /// Chunk length in elements of datasets created by
    /// [`H5Writer::append_series`] (default 1024, clamped to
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

/// A committed series dataset: its type and length.
#[derive(Clone, Copy, Debug)]
struct SeriesState {
    value_type: ValueType,
    len: u64,
}

/// Writes a flem output file frame by frame. See [the module docs](self).
#[derive(Debug)]
pub struct H5Writer {
    path: PathBuf,
    file: Option<File>,
    options: WriterOptions,
    n_elements: usize,
    n_element_nodes: usize,
    frames: u64,
    last_time: Option<f64>,
    /// Groups that exist in the file (paths without a leading `/`).
    groups: BTreeSet<String>,
    /// Committed series datasets by path (without a leading `/`).
    series: BTreeMap<String, SeriesState>,
    /// Series values waiting for the next commit.
    pending: BTreeMap<String, ArrayData>,
    xdmf: xdmf::XdmfDocument,
    /// Set when the session could not be reopened after a failure.
    unusable: Option<String>,
    /// Notices the file being removed or replaced during the run (see `guard`).
    guard: Option<super::guard::FileGuard>,
}

impl H5Writer {
    /// Creates (or replaces) the output file at `path` with default
    /// [`WriterOptions`], writing the root attributes, `/mesh` and empty
    /// `/time` and `/step`.
    pub fn create(
        path: &Path,
        header: &FileHeader,
        mesh: &MeshData<'_>,
    ) -> Result<H5Writer, OutputError> {
        Self::create_with_options(path, header, mesh, WriterOptions::default())
    }

    /// [`create`](Self::create) with explicit options.
    pub fn create_with_options(
        path: &Path,
        header: &FileHeader,
        mesh: &MeshData<'_>,
        options: WriterOptions,
    ) -> Result<H5Writer, OutputError> {
        let path = path.to_path_buf();
        let invalid_mesh = |message: String| OutputError::InvalidData {
            path: path.clone(),
            object: "mesh".into(),
            message,
        };
        let (n_elements, n_element_nodes) = check_mesh(mesh).map_err(invalid_mesh)?;
        let create_error = |reason: String| OutputError::Create {
            path: path.clone(),
            reason,
        };
        check_parent_dir(&path).map_err(create_error)?;
        check_not_being_written(&path).map_err(create_error)?;

        let xdmf_doc = xdmf::XdmfDocument::new(&path, n_elements, n_element_nodes);
        let xdmf_doc = match (options.xdmf, xdmf_doc) {
            (XdmfUpdate::Never, _) => None,
            (_, Ok(doc)) => Some(doc),
            (_, Err(message)) => return Err(create_error(message)),
        };

        let bytes =
            build_initial_file(header, mesh, n_elements).map_err(|e| OutputError::Write {
                path: path.clone(),
                object: "/mesh".into(),
                source: e,
            })?;
        write_file_atomically(&path, &bytes, options.sync_each_frame)
            .map_err(|e| create_error(e.to_string()))?;
        drop(bytes);

        // A stale index from an earlier run would describe frames this file
        // does not have.
        let xdmf_path = xdmf::xdmf_path_for(&path);
        match std::fs::remove_file(&xdmf_path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(OutputError::Xdmf {
                    path: xdmf_path,
                    source: e,
                })
            }
        }

        let file = File::open_rw_with_options(&path, access_properties(&options)).map_err(|e| {
            OutputError::Open {
                path: path.clone(),
                source: e,
            }
        })?;

        let guard = super::guard::FileGuard::open(&path).ok();
        let mut groups = BTreeSet::new();
        groups.insert(String::new());
        groups.insert("mesh".to_string());
        groups.insert("frames".to_string());
        Ok(H5Writer {
            path,
            file: Some(file),
            options: WriterOptions {
                series_chunk: options.series_chunk.clamp(1, MAX_CHUNK_ELEMENTS),
                ..options
            },
            n_elements,
            n_element_nodes,
            frames: 0,
            last_time: None,
            groups,
            series: BTreeMap::new(),
            pending: BTreeMap::new(),
            xdmf: xdmf_doc.unwrap_or_else(xdmf::XdmfDocument::disabled),
            unusable: None,
            guard,
        })
    }

    /// The output file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of frames committed so far (the index the next frame gets).
    pub fn frames_written(&self) -> u64 {
        self.frames
    }

    /// Number of elements of the mesh.
    pub fn n_elements(&self) -> usize {
        self.n_elements
    }

    /// Number of element nodes of the mesh.
    pub fn n_element_nodes(&self) -> usize {
        self.n_element_nodes
    }

    /// Validates `frame`, then writes it as `/frames/NNNNNN` together with its
    /// `/time` and `/step` entries and any buffered series values, in one
    /// durable commit. Returns the frame index.
    ///
    /// On an error nothing of the frame is in the file, which still holds
    /// every earlier frame; the writer stays usable unless the error is
    /// [`OutputError::Unusable`]. An [`OutputError::Xdmf`] error is the
    /// exception: the frame is committed, only the `.xdmf` index could not be
    /// rewritten.
    pub fn write_frame(&mut self, frame: &FrameData<'_>) -> Result<u64, OutputError> {
        self.check_usable()?;
        self.check_still_there()?;
        let index = self.frames;
        self.check_frame(index, frame)?;

        let staged = self
            .stage_frame(index, frame)
            .and_then(|()| self.stage_pending());
        let result = staged.and_then(|()| self.file()?.commit());
        match result {
            Ok(()) => self.after_commit(Some((index, frame))),
            Err(source) => {
                // The commit may still have published (a failure after the
                // superblock repoint): the reopened file tells.
                self.recover()?;
                if self.frames == index + 1 {
                    self.after_commit(Some((index, frame)))
                } else {
                    Err(OutputError::WriteFrame {
                        path: self.path.clone(),
                        frame: index,
                        source,
                    })
                }
            }
        }?;
        Ok(index)
    }

    /// Appends `values` to the chunked, unlimited 1-D dataset at `path` (e.g.
    /// `/separation/time` or `history/energy`), creating it and any missing
    /// groups on first use.
    ///
    /// The values are buffered and published by the next commit: the next
    /// [`write_frame`](Self::write_frame), [`flush`](Self::flush) or
    /// [`close`](Self::close). A series keeps the value type of its first
    /// values. Paths under `/mesh` or `/frames`, and `/time` and `/step`, are
    /// reserved.
    pub fn append_series(
        &mut self,
        path: &str,
        values: FieldValues<'_>,
    ) -> Result<(), OutputError> {
        self.check_usable()?;
        let key = self.check_series_path(path, values.value_type())?;
        match self.pending.get_mut(&key) {
            Some(buffer) => extend(buffer, values),
            None => {
                self.pending.insert(key, values.to_owned_data());
            }
        }
        Ok(())
    }

    /// Commits buffered series values now (a no-op when there are none).
    pub fn flush(&mut self) -> Result<(), OutputError> {
        self.check_usable()?;
        self.check_still_there()?;
        if self.pending.is_empty() {
            return Ok(());
        }
        let result = self.stage_pending().and_then(|()| self.file()?.commit());
        match result {
            Ok(()) => self.after_commit(None),
            Err(source) => {
                self.recover()?;
                if self.pending.is_empty() {
                    Ok(())
                } else {
                    Err(OutputError::Write {
                        path: self.path.clone(),
                        object: "buffered series".into(),
                        source,
                    })
                }
            }
        }
    }

    /// Commits buffered series values, writes the `.xdmf` index if
    /// [`WriterOptions::xdmf`] asks for it, and closes the file (forcing it
    /// to disk).
    pub fn close(mut self) -> Result<(), OutputError> {
        self.flush()?;
        if self.options.xdmf == XdmfUpdate::OnClose {
            self.xdmf.write()?;
        }
        if let Some(file) = self.file.take() {
            file.close().map_err(|e| OutputError::Write {
                path: self.path.clone(),
                object: "the file on close".into(),
                source: e,
            })?;
        }
        Ok(())
    }

    // ---- internals ------------------------------------------------------

    fn file(&self) -> Result<&File, hdf5_pure::Error> {
        self.file.as_ref().ok_or(hdf5_pure::Error::FileClosed)
    }

    /// Stops the writer when its file was removed or replaced (see `guard`): the
    /// committed frames are written back and the writer becomes unusable.
    fn check_still_there(&mut self) -> Result<(), OutputError> {
        let Some(guard) = &mut self.guard else {
            return Ok(());
        };
        if let Err(reason) = guard.check(&self.path) {
            self.guard = None;
            self.file = None;
            self.unusable = Some(reason);
            self.check_usable()?;
        }
        Ok(())
    }

    fn check_usable(&self) -> Result<(), OutputError> {
        match &self.unusable {
            Some(reason) => Err(OutputError::Unusable {
                path: self.path.clone(),
                reason: reason.clone(),
            }),
            None => Ok(()),
        }
    }

    fn check_frame(&self, index: u64, frame: &FrameData<'_>) -> Result<(), OutputError> {
        let invalid = |message: String| OutputError::InvalidData {
            path: self.path.clone(),
            object: format!("frame {index}"),
            message,
        };
        if !frame.time.is_finite() {
            return Err(invalid(format!("time {} is not finite", frame.time)));
        }
        if let Some(last) = self.last_time {
            if frame.time < last {
                return Err(invalid(format!(
                    "time {} s is before the previous frame's {} s",
                    frame.time, last
                )));
            }
        }
        let mut names = BTreeSet::new();
        for (name, _) in frame.attrs {
            if !valid_name(name) {
                return Err(invalid(format!(
                    "attribute name `{name}` is not a valid name"
                )));
            }
            if RESERVED_FRAME_ATTRS.contains(name) || name == &"center" {
                return Err(invalid(format!("attribute name `{name}` is reserved")));
            }
            if !names.insert(*name) {
                return Err(invalid(format!("attribute `{name}` is given twice")));
            }
        }
        check_fields(frame.fields, self.n_elements, self.n_element_nodes).map_err(invalid)?;
        for name in super::STANDARD_FIELDS {
            let Some(field) = frame.fields.iter().find(|f| f.name == name) else {
                return Err(invalid(format!("the standard field `{name}` is missing")));
            };
            let (center, components) = if name == "stress" {
                (Center::Cell, 4)
            } else {
                (Center::Node, 2)
            };
            if field.center != center
                || field.components != components
                || field.values.value_type() != ValueType::F64
            {
                return Err(invalid(format!(
                    "field `{name}` must be {} f64 with {components} components, got {} {} \
                     with {} components",
                    center.as_str(),
                    field.center.as_str(),
                    field.values.value_type().name(),
                    field.components
                )));
            }
        }
        Ok(())
    }

    /// Checks a series path and returns it without the leading `/`.
    fn check_series_path(&self, path: &str, value_type: ValueType) -> Result<String, OutputError> {
        let invalid = |message: String| OutputError::InvalidData {
            path: self.path.clone(),
            object: format!("series `{path}`"),
            message,
        };
        let key = path.strip_prefix('/').unwrap_or(path);
        let parts: Vec<&str> = key.split('/').collect();
        if parts.iter().any(|p| !valid_name(p)) {
            return Err(invalid(
                "each path component must be a valid name (ASCII letters, digits, `_`, `-`)".into(),
            ));
        }
        if RESERVED_ROOT_NAMES.contains(&parts[0]) {
            return Err(invalid(format!(
                "`/{}` is reserved for the frame data",
                parts[0]
            )));
        }
        if let Some(state) = self.series.get(key) {
            if state.value_type != value_type {
                return Err(invalid(format!(
                    "the series holds {} values, got {}",
                    state.value_type.name(),
                    value_type.name()
                )));
            }
            return Ok(key.to_string());
        }
        if let Some(buffer) = self.pending.get(key) {
            if buffer.value_type() != value_type {
                return Err(invalid(format!(
                    "the series holds {} values, got {}",
                    buffer.value_type().name(),
                    value_type.name()
                )));
            }
            return Ok(key.to_string());
        }
        // A new series: no ancestor may be a dataset and it may not be a group.
        let mut prefix = String::new();
        for part in &parts[..parts.len() - 1] {
            if !prefix.is_empty() {
                prefix.push('/');
            }
            prefix.push_str(part);
            if self.series.contains_key(&prefix) || self.pending.contains_key(&prefix) {
                return Err(invalid(format!("`/{prefix}` is a series, not a group")));
            }
        }
        let as_group = format!("{key}/");
        if self.groups.contains(key)
            || self
                .series
                .keys()
                .chain(self.pending.keys())
                .any(|k| k.starts_with(&as_group))
        {
            return Err(invalid("the path is a group".into()));
        }
        Ok(key.to_string())
    }

    fn stage_frame(&self, index: u64, frame: &FrameData<'_>) -> Result<(), hdf5_pure::Error> {
        let file = self.file()?;
        file.root()
            .create_group_with(&frame_group_path(index), |g| {
                g.set_attr("time", AttrValue::F64(frame.time));
                g.set_attr("step", AttrValue::U64(frame.step));
                g.set_attr("stage", AttrValue::U32(frame.stage));
                g.set_attr(
                    "stage_name",
                    AttrValue::String(frame.stage_name.to_string()),
                );
                for (name, value) in frame.attrs {
                    g.set_attr(name, attr_value(value));
                }
                for field in frame.fields {
                    g.create_dataset(field.name, |b| field_dataset(b, field));
                }
            })
            .map(drop)?;
        file.dataset("time")?.append_staged(|a| {
            a.append_f64(&[frame.time]);
        })?;
        file.dataset("step")?.append_staged(|a| {
            a.append_u64(&[frame.step]);
        })?;
        Ok(())
    }

    fn stage_pending(&self) -> Result<(), hdf5_pure::Error> {
        let file = self.file()?;
        let root = file.root();
        let mut staged_groups = BTreeSet::new();
        for (key, data) in &self.pending {
            if self.series.contains_key(key) {
                if data.is_empty() {
                    continue;
                }
                file.dataset(key)?.append_staged(|a| match data {
                    ArrayData::F64(v) => {
                        a.append_f64(v);
                    }
                    ArrayData::U32(v) => {
                        a.append_u32(v);
                    }
                    ArrayData::U8(v) => {
                        a.append_u8(v);
                    }
                    ArrayData::I64(v) => {
                        a.append_i64(v);
                    }
                })?;
                continue;
            }
            let mut prefix = String::new();
            let parts: Vec<&str> = key.split('/').collect();
            for part in &parts[..parts.len() - 1] {
                if !prefix.is_empty() {
                    prefix.push('/');
                }
                prefix.push_str(part);
                if !self.groups.contains(&prefix) && staged_groups.insert(prefix.clone()) {
                    root.create_group(&prefix).map(drop)?;
                }
            }
            let chunk = self.options.series_chunk;
            root.create_dataset(key, |b| {
                put_values(b, data.as_values());
                b.with_shape(&[data.len() as u64])
                    .with_maxshape(&[MaxExtent::Unlimited])
                    .with_chunks(&[chunk]);
            })
            .map(drop)?;
        }
        Ok(())
    }

    /// Updates the in-memory state after a successful commit.
    fn after_commit(&mut self, frame: Option<(u64, &FrameData<'_>)>) -> Result<(), OutputError> {
        for (key, data) in std::mem::take(&mut self.pending) {
            let parts: Vec<&str> = key.split('/').collect();
            let mut prefix = String::new();
            for part in &parts[..parts.len() - 1] {
                if !prefix.is_empty() {
                    prefix.push('/');
                }
                prefix.push_str(part);
                self.groups.insert(prefix.clone());
            }
            let state = self.series.entry(key).or_insert(SeriesState {
                value_type: data.value_type(),
                len: 0,
            });
            state.len += data.len() as u64;
        }
        if let Some((index, frame)) = frame {
            self.frames = index + 1;
            self.last_time = Some(frame.time);
            if self.options.xdmf != XdmfUpdate::Never {
                self.xdmf.push_frame(&XdmfFrame {
                    index,
                    time: frame.time,
                    fields: frame
                        .fields
                        .iter()
                        .map(|f| XdmfField {
                            name: f.name.to_string(),
                            center: f.center,
                            components: f.components,
                            value_type: f.values.value_type(),
                        })
                        .collect(),
                });
                if self.options.xdmf == XdmfUpdate::EveryFrame {
                    self.xdmf.write()?;
                }
            }
        }
        Ok(())
    }

    /// Drops the session (discarding staged edits), reopens the file and
    /// re-reads the frame count and the lengths of buffered series, so that
    /// the writer continues from what the file holds. Fails with
    /// [`OutputError::Unusable`] if the file cannot be reopened.
    fn recover(&mut self) -> Result<(), OutputError> {
        self.file = None;
        let reopened = File::open_rw_with_options(&self.path, access_properties(&self.options))
            .and_then(|file| {
                let frames = file.dataset("time")?.shape()?.first().copied().unwrap_or(0);
                // Series whose buffered values the failed commit did publish.
                let mut published = Vec::new();
                for (key, data) in &self.pending {
                    let before = self.series.get(key).map_or(0, |s| s.len);
                    if let Ok(ds) = file.dataset(key) {
                        let len = ds.shape()?.first().copied().unwrap_or(0);
                        if len == before + data.len() as u64 {
                            published.push(key.clone());
                        }
                    }
                }
                Ok((file, frames, published))
            });
        match reopened {
            Ok((file, frames, published)) => {
                self.file = Some(file);
                if frames == self.frames {
                    // Not published: keep the buffered series for the next
                    // commit, unless some of them were (cannot happen with one
                    // commit, kept for safety).
                    for key in published {
                        if let Some(data) = self.pending.remove(&key) {
                            let state = self.series.entry(key).or_insert(SeriesState {
                                value_type: data.value_type(),
                                len: 0,
                            });
                            state.len += data.len() as u64;
                        }
                    }
                } else {
                    self.frames = frames;
                }
                Ok(())
            }
            Err(e) => {
                let reason = format!("cannot reopen the file after a failed write: {e}");
                self.unusable = Some(reason.clone());
                Err(OutputError::Unusable {
                    path: self.path.clone(),
                    reason,
                })
            }
        }
    }
}

impl Drop for H5Writer {
    /// Best effort: commits buffered series values. The file itself is valid
    /// whether or not this runs.
    fn drop(&mut self) {
        if self.file.is_some() && !self.pending.is_empty() && self.unusable.is_none() {
            let _ = self.flush();
        }
    }
}

// ---- reader ---------------------------------------------------------------

/// Reads a flem output file. Opens the file without loading it whole
/// (metadata and datasets are read on demand) and takes no lock, so it can
/// read a file a writer is still appending to: it sees the frames committed
/// when it was opened.
#[derive(Debug)]
pub struct H5Reader {
    path: PathBuf,
    file: File,
    header: StoredHeader,
    frame_count: u64,
    /// `/time` and `/step`, read at open (their chunks are rewritten by the
    /// writer's later commits).
    times: Vec<f64>,
    steps: Vec<u64>,
}

impl H5Reader {
    /// Opens `path`, checking that it is a flem output file of a supported
    /// format version.
    pub fn open(path: &Path) -> Result<H5Reader, OutputError> {
        let path = path.to_path_buf();
        let file = File::open_streaming(&path).map_err(|e| OutputError::Open {
            path: path.clone(),
            source: e,
        })?;
        let attrs = file.root().attrs().map_err(|e| OutputError::Read {
            path: path.clone(),
            object: "the root attributes".into(),
            source: e,
        })?;
        let not_flem = |reason: String| OutputError::NotFlemFile {
            path: path.clone(),
            reason,
        };
        let format = match attrs.get("format").and_then(|v| v.as_str()) {
            Some(f) => f.to_string(),
            None => return Err(not_flem("it has no root attribute `format`".into())),
        };
        if format != FORMAT_NAME {
            return Err(not_flem(format!(
                "its `format` attribute is \"{format}\", not \"{FORMAT_NAME}\""
            )));
        }
        let Some(format_version) = attrs.get("format_version").and_then(|v| v.as_i64()) else {
            return Err(not_flem(
                "it has no integer root attribute `format_version`".into(),
            ));
        };
        if format_version > FORMAT_VERSION {
            return Err(OutputError::UnsupportedVersion {
                path,
                found: format_version,
                supported: FORMAT_VERSION,
            });
        }
        let string_attr = |name: &str| -> Result<String, OutputError> {
            attrs
                .get(name)
                .and_then(|v| v.as_str())
                .map(str::to_string)
                .ok_or_else(|| OutputError::Malformed {
                    path: path.clone(),
                    object: format!("root attribute `{name}`"),
                    message: "missing or not a string".into(),
                })
        };
        let header = StoredHeader {
            format,
            format_version,
            flem_version: string_attr("flem_version")?,
            scenario: string_attr("scenario")?,
        };
        let mut reader = H5Reader {
            path,
            file,
            header,
            frame_count: 0,
            times: Vec::new(),
            steps: Vec::new(),
        };
        let mut times = reader
            .dataset("/time")?
            .read_f64()
            .map_err(|e| reader.read_error("/time", e))?;
        let mut steps = reader
            .dataset("/step")?
            .read_u64()
            .map_err(|e| reader.read_error("/step", e))?;
        let n = times.len().min(steps.len());
        times.truncate(n);
        steps.truncate(n);
        reader.frame_count = n as u64;
        reader.times = times;
        reader.steps = steps;
        Ok(reader)
    }

    /// Reopens the file, picking up the frames a running writer committed
    /// since this reader was opened. A reader of a file that is still being
    /// written sees the file as it was when opened; the writer reuses space it
    /// freed (old copies of `/`, `/frames`, `/time`, `/step` and series), so
    /// reopen before reading again after the writer has moved on, and on a
    /// read error.
    pub fn refresh(&mut self) -> Result<(), OutputError> {
        *self = H5Reader::open(&self.path)?;
        Ok(())
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The root attributes.
    pub fn header(&self) -> &StoredHeader {
        &self.header
    }

    /// Number of committed frames (the length of `/time`).
    pub fn frame_count(&self) -> u64 {
        self.frame_count
    }

    /// The time of every frame, s.
    pub fn frame_times(&self) -> Result<Vec<f64>, OutputError> {
        Ok(self.times.clone())
    }

    /// The step of every frame.
    pub fn frame_steps(&self) -> Result<Vec<u64>, OutputError> {
        Ok(self.steps.clone())
    }

    /// The mesh.
    pub fn mesh(&self) -> Result<Mesh, OutputError> {
        let element_nodes = self.read_u32_exact("/mesh/element_nodes", None)?;
        let n_elements = element_nodes.len() / 4;
        let material = self.read_u32_exact("/mesh/material", Some(n_elements))?;
        let junction = self.read_u32_exact("/mesh/junction", Some(n_elements * 4))?;
        let reference_position = self.read_array("/mesh/reference_position")?;
        let Some(reference_position) = reference_position.data.as_f64().map(<[f64]>::to_vec) else {
            return Err(self.malformed("/mesh/reference_position", "not f64".into()));
        };
        if reference_position.len() != junction.len() * 2 {
            return Err(self.malformed(
                "/mesh/reference_position",
                format!(
                    "{} values, expected n_element_nodes*2 = {}",
                    reference_position.len(),
                    junction.len() * 2
                ),
            ));
        }
        let group = self.group("/mesh")?;
        let names = group.datasets().map_err(|e| self.read_error("/mesh", e))?;
        let mut extra = BTreeMap::new();
        for name in names {
            if [
                "element_nodes",
                "junction",
                "reference_position",
                "material",
            ]
            .contains(&name.as_str())
            {
                continue;
            }
            let array = self.read_array(&format!("/mesh/{name}"))?;
            extra.insert(name, array);
        }
        Ok(Mesh {
            element_nodes,
            junction,
            reference_position,
            material,
            extra,
        })
    }

    /// Frame `index` with all its attributes and fields.
    pub fn frame(&self, index: u64) -> Result<Frame, OutputError> {
        let group_path = self.frame_path(index)?;
        let group = self.group(&group_path)?;
        let attrs = group.attrs().map_err(|e| self.read_error(&group_path, e))?;
        let mut time = None;
        let mut step = None;
        let mut stage = None;
        let mut stage_name = None;
        let mut extra = BTreeMap::new();
        for (name, value) in &attrs {
            match name.as_str() {
                "time" => time = value.as_f64(),
                "step" => step = value.as_u64(),
                "stage" => stage = value.as_u64().and_then(|s| u32::try_from(s).ok()),
                "stage_name" => stage_name = value.as_str().map(str::to_string),
                _ => {
                    if let Some(v) = attr_scalar(value) {
                        extra.insert(name.clone(), v);
                    }
                }
            }
        }
        let missing = |what: &str| {
            self.malformed(
                &group_path,
                format!("attribute `{what}` missing or of the wrong type"),
            )
        };
        let time = time.ok_or_else(|| missing("time"))?;
        let step = step.ok_or_else(|| missing("step"))?;
        let stage = stage.ok_or_else(|| missing("stage"))?;
        let stage_name = stage_name.ok_or_else(|| missing("stage_name"))?;
        let names = group
            .datasets()
            .map_err(|e| self.read_error(&group_path, e))?;
        let mut fields = BTreeMap::new();
        for name in names {
            let array = self.read_array(&format!("{group_path}/{name}"))?;
            fields.insert(name, array);
        }
        Ok(Frame {
            index,
            time,
            step,
            stage,
            stage_name,
            attrs: extra,
            fields,
        })
    }

    /// One field of frame `index` (cheaper than [`frame`](Self::frame) when
    /// only one is needed).
    pub fn frame_field(&self, index: u64, name: &str) -> Result<FieldArray, OutputError> {
        let group_path = self.frame_path(index)?;
        self.read_array(&format!("{group_path}/{name}"))
    }

    /// Names, centres, shapes and types of the fields of frame `index`,
    /// without reading their values.
    pub fn frame_field_info(&self, index: u64) -> Result<Vec<XdmfField>, OutputError> {
        let group_path = self.frame_path(index)?;
        let group = self.group(&group_path)?;
        let names = group
            .datasets()
            .map_err(|e| self.read_error(&group_path, e))?;
        let mut out = Vec::with_capacity(names.len());
        for name in names {
            let object = format!("{group_path}/{name}");
            let ds = self.dataset(&object)?;
            let shape = ds.shape().map_err(|e| self.read_error(&object, e))?;
            let value_type = self.value_type(&object, &ds)?;
            out.push(XdmfField {
                name,
                center: self.center_of(&object, &ds)?,
                components: shape
                    .get(1..)
                    .map_or(1, |d| d.iter().product::<u64>() as usize),
                value_type,
            });
        }
        Ok(out)
    }

    /// A series written with [`H5Writer::append_series`] (or any dataset, by
    /// absolute path), typed.
    pub fn series(&self, path: &str) -> Result<FieldArray, OutputError> {
        let path = if path.starts_with('/') {
            path.to_string()
        } else {
            format!("/{path}")
        };
        self.read_array(&path)
    }

    /// A series converted to f64.
    pub fn series_f64(&self, path: &str) -> Result<Vec<f64>, OutputError> {
        Ok(self.series(path)?.data.to_f64_vec())
    }

    /// Paths of every dataset outside `/mesh`, `/frames`, `/time` and `/step`
    /// (the series), sorted.
    pub fn series_paths(&self) -> Result<Vec<String>, OutputError> {
        let mut out = Vec::new();
        let mut stack = vec![String::new()];
        while let Some(prefix) = stack.pop() {
            let group = if prefix.is_empty() {
                self.file.root()
            } else {
                self.group(&prefix)?
            };
            let location = if prefix.is_empty() {
                "/"
            } else {
                prefix.as_str()
            };
            for name in group.datasets().map_err(|e| self.read_error(location, e))? {
                let path = format!("{prefix}/{name}");
                if path != "/time" && path != "/step" {
                    out.push(path);
                }
            }
            for name in group.groups().map_err(|e| self.read_error(location, e))? {
                let path = format!("{prefix}/{name}");
                if path != "/mesh" && path != "/frames" {
                    stack.push(path);
                }
            }
        }
        out.sort();
        Ok(out)
    }

    // ---- internals ------------------------------------------------------

    fn frame_path(&self, index: u64) -> Result<String, OutputError> {
        if index >= self.frame_count {
            return Err(OutputError::NoSuchFrame {
                path: self.path.clone(),
                index,
                count: self.frame_count,
            });
        }
        Ok(format!("/{}", frame_group_path(index)))
    }

    fn read_error(&self, object: &str, source: hdf5_pure::Error) -> OutputError {
        OutputError::Read {
            path: self.path.clone(),
            object: object.to_string(),
            source,
        }
    }

    fn malformed(&self, object: &str, message: String) -> OutputError {
        OutputError::Malformed {
            path: self.path.clone(),
            object: object.to_string(),
            message,
        }
    }

    fn dataset(&self, object: &str) -> Result<hdf5_pure::Dataset, OutputError> {
        self.file
            .dataset(object)
            .map_err(|e| self.read_error(object, e))
    }

    fn group(&self, object: &str) -> Result<hdf5_pure::Group, OutputError> {
        self.file
            .group(object)
            .map_err(|e| self.read_error(object, e))
    }

    fn value_type(&self, object: &str, ds: &hdf5_pure::Dataset) -> Result<ValueType, OutputError> {
        match ds.dtype().map_err(|e| self.read_error(object, e))? {
            DType::F64 => Ok(ValueType::F64),
            DType::U32 => Ok(ValueType::U32),
            DType::U8 => Ok(ValueType::U8),
            DType::I64 => Ok(ValueType::I64),
            other => Err(self.malformed(object, format!("unsupported element type {other}"))),
        }
    }

    fn center_of(&self, object: &str, ds: &hdf5_pure::Dataset) -> Result<Center, OutputError> {
        let attrs = ds.attrs().map_err(|e| self.read_error(object, e))?;
        Ok(attrs
            .get("center")
            .and_then(|v| v.as_str())
            .and_then(Center::parse)
            .unwrap_or(Center::Other))
    }

    fn read_array(&self, object: &str) -> Result<FieldArray, OutputError> {
        let ds = self.dataset(object)?;
        let shape = ds.shape().map_err(|e| self.read_error(object, e))?;
        let value_type = self.value_type(object, &ds)?;
        let err = |e| self.read_error(object, e);
        let data = match value_type {
            ValueType::F64 => ArrayData::F64(ds.read_f64().map_err(err)?),
            ValueType::U32 => ArrayData::U32(ds.read_u32().map_err(err)?),
            ValueType::U8 => ArrayData::U8(ds.read_u8().map_err(err)?),
            ValueType::I64 => ArrayData::I64(ds.read_i64().map_err(err)?),
        };
        let expected: u64 = shape.iter().product();
        if data.len() as u64 != expected {
            return Err(self.malformed(
                object,
                format!("read {} values for shape {shape:?}", data.len()),
            ));
        }
        Ok(FieldArray {
            name: object.rsplit('/').next().unwrap_or(object).to_string(),
            center: self.center_of(object, &ds)?,
            shape,
            data,
        })
    }

    fn read_u32_exact(&self, object: &str, len: Option<usize>) -> Result<Vec<u32>, OutputError> {
        let array = self.read_array(object)?;
        let Some(values) = array.data.as_u32() else {
            return Err(self.malformed(
                object,
                format!("expected u32, found {}", array.data.value_type().name()),
            ));
        };
        if let Some(len) = len {
            if values.len() != len {
                return Err(
                    self.malformed(object, format!("{} values, expected {len}", values.len()))
                );
            }
        }
        Ok(values.to_vec())
    }
}

// ---- helpers ----------------------------------------------------------------

/// `frames/NNNNNN` (no leading `/`).
pub(crate) fn frame_group_path(index: u64) -> String {
    format!("frames/{index:06}")
}

/// A dataset or attribute name: ASCII letters, digits, `_` and `-`, starting
/// with a letter or `_`, at most 64 bytes.
pub(crate) fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    match chars.next() {
        Some(c) if c.is_ascii_alphabetic() || c == '_' => {}
        _ => return false,
    }
    name.len() <= 64 && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Checks names, uniqueness and sizes of `fields` (Node: n_element_nodes
/// rows, Cell: n_elements rows, Other: a whole number of rows).
fn check_fields(
    fields: &[Field<'_>],
    n_elements: usize,
    n_element_nodes: usize,
) -> Result<(), String> {
    let mut names = BTreeSet::new();
    for field in fields {
        let name = field.name;
        if !valid_name(name) {
            return Err(format!(
                "field name `{name}` is not valid (ASCII letters, digits, `_`, `-`, starting \
                 with a letter or `_`)"
            ));
        }
        if !names.insert(name) {
            return Err(format!("field `{name}` is given twice"));
        }
        if field.components == 0 {
            return Err(format!("field `{name}` has 0 components"));
        }
        let len = field.values.len();
        let c = field.components;
        match field.center {
            Center::Node => {
                if len != n_element_nodes * c {
                    return Err(format!(
                        "field `{name}` has {len} values, expected n_element_nodes*{c} = {}",
                        n_element_nodes * c
                    ));
                }
            }
            Center::Cell => {
                if len != n_elements * c {
                    return Err(format!(
                        "field `{name}` has {len} values, expected n_elements*{c} = {}",
                        n_elements * c
                    ));
                }
            }
            Center::Other => {
                if len % c != 0 {
                    return Err(format!(
                        "field `{name}` has {len} values, not a whole number of rows of {c}"
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Checks the mesh arrays' sizes and returns (n_elements, n_element_nodes).
fn check_mesh(mesh: &MeshData<'_>) -> Result<(usize, usize), String> {
    let n_elements = mesh.material.len();
    let n_element_nodes = mesh.junction.len();
    if n_elements == 0 {
        return Err("the mesh has no elements".into());
    }
    if mesh.element_nodes.len() != n_elements * 4 {
        return Err(format!(
            "`element_nodes` has {} values, expected n_elements*4 = {} (n_elements = {} from \
             `material`)",
            mesh.element_nodes.len(),
            n_elements * 4,
            n_elements
        ));
    }
    if n_element_nodes != n_elements * 4 {
        return Err(format!(
            "`junction` has {n_element_nodes} values, expected one per element node, \
             n_elements*4 = {}",
            n_elements * 4
        ));
    }
    if mesh.reference_position.len() != n_element_nodes * 2 {
        return Err(format!(
            "`reference_position` has {} values, expected n_element_nodes*2 = {}",
            mesh.reference_position.len(),
            n_element_nodes * 2
        ));
    }
    if let Some((i, &id)) = mesh
        .element_nodes
        .iter()
        .enumerate()
        .find(|(_, &id)| id as usize >= n_element_nodes)
    {
        return Err(format!(
            "`element_nodes[{i}]` = {id} is not an element node id (< {n_element_nodes})"
        ));
    }
    for field in mesh.extra {
        if [
            "element_nodes",
            "junction",
            "reference_position",
            "material",
        ]
        .contains(&field.name)
        {
            return Err(format!(
                "extra mesh array `{}` has a reserved name",
                field.name
            ));
        }
    }
    check_fields(mesh.extra, n_elements, n_element_nodes)?;
    Ok((n_elements, n_element_nodes))
}

/// Fails with a readable reason if the folder of `path` is missing or not a
/// folder.
fn check_parent_dir(path: &Path) -> Result<(), String> {
    if path.file_name().is_none() {
        return Err("the path has no file name".into());
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(format!("`{}` is not a directory", dir.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Err(format!("directory `{}` does not exist", dir.display()))
        }
        Err(e) => Err(format!("cannot access directory `{}`: {e}", dir.display())),
    }
}

/// Refuses to replace a file another writer holds open: its run would lose
/// its output. (A live [`H5Writer`] holds an exclusive advisory lock.)
fn check_not_being_written(path: &Path) -> Result<(), String> {
    let Ok(file) = std::fs::File::open(path) else {
        return Ok(()); // absent (or unreadable: the rename will tell)
    };
    match file.try_lock() {
        Ok(()) => {
            let _ = file.unlock();
            Ok(())
        }
        Err(std::fs::TryLockError::WouldBlock) => Err(
            "the file is being written by another process (it is locked); choose another \
             output path or stop that run"
                .into(),
        ),
        // No locking on this filesystem: nothing to check.
        Err(std::fs::TryLockError::Error(_)) => Ok(()),
    }
}

fn access_properties(options: &WriterOptions) -> FileAccessProperties {
    let sync = if options.sync_each_frame {
        SyncPolicy::Always
    } else {
        SyncPolicy::OnClose
    };
    FileAccessProperties::new().with_sync_policy(sync)
}

/// The initial file: root attributes, `/mesh`, empty `/frames`, `/time` and
/// `/step`.
fn build_initial_file(
    header: &FileHeader,
    mesh: &MeshData<'_>,
    n_elements: usize,
) -> Result<Vec<u8>, hdf5_pure::Error> {
    let mut b = FileBuilder::new();
    b.set_attr("format", AttrValue::String(FORMAT_NAME.into()));
    b.set_attr("format_version", AttrValue::I64(FORMAT_VERSION));
    b.set_attr(
        "flem_version",
        AttrValue::String(header.flem_version.clone()),
    );
    b.set_attr("scenario", AttrValue::String(header.scenario.clone()));

    let mut g = b.create_group("mesh");
    g.create_dataset("element_nodes")
        .with_u32_data(mesh.element_nodes)
        .with_shape(&[n_elements as u64, 4]);
    g.create_dataset("junction").with_u32_data(mesh.junction);
    g.create_dataset("reference_position")
        .with_f64_data(mesh.reference_position)
        .with_shape(&[mesh.junction.len() as u64, 2]);
    g.create_dataset("material").with_u32_data(mesh.material);
    for field in mesh.extra {
        field_dataset(g.create_dataset(field.name), field);
    }
    b.add_group(g.finish());

    let frames = b.create_group("frames");
    b.add_group(frames.finish());

    b.create_dataset("time")
        .with_f64_data(&[])
        .with_shape(&[0])
        .with_maxshape(&[MaxExtent::Unlimited])
        .with_chunks(&[INDEX_CHUNK]);
    b.create_dataset("step")
        .with_u64_data(&[])
        .with_shape(&[0])
        .with_maxshape(&[MaxExtent::Unlimited])
        .with_chunks(&[INDEX_CHUNK]);
    b.finish()
}

/// Writes `bytes` to `<path>.tmp`, optionally `fsync`s it, and renames it to
/// `path`.
fn write_file_atomically(path: &Path, bytes: &[u8], sync: bool) -> std::io::Result<()> {
    let tmp = tmp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        if sync {
            f.sync_all()?;
        }
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return result;
    }
    if sync {
        if let Some(dir) = path.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            // Makes the rename durable; not every filesystem supports it.
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
    }
    Ok(())
}

/// `<path>.tmp` (the extension is appended, not replaced).
pub(crate) fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_os_string();
    name.push(".tmp");
    PathBuf::from(name)
}

/// Configures a contiguous dataset for `field`: values, shape, `center`.
fn field_dataset(b: &mut DatasetBuilder, field: &Field<'_>) {
    put_values(b, field.values);
    let rows = (field.values.len() / field.components.max(1)) as u64;
    if field.components == 1 {
        b.with_shape(&[rows]);
    } else {
        b.with_shape(&[rows, field.components as u64]);
    }
    b.set_attr("center", AttrValue::String(field.center.as_str().into()));
}

fn put_values(b: &mut DatasetBuilder, values: FieldValues<'_>) {
    match values {
        FieldValues::F64(v) => b.with_f64_data(v),
        FieldValues::U32(v) => b.with_u32_data(v),
        FieldValues::U8(v) => b.with_u8_data(v),
        FieldValues::I64(v) => b.with_i64_data(v),
    };
}

fn extend(buffer: &mut ArrayData, values: FieldValues<'_>) {
    match (buffer, values) {
        (ArrayData::F64(b), FieldValues::F64(v)) => b.extend_from_slice(v),
        (ArrayData::U32(b), FieldValues::U32(v)) => b.extend_from_slice(v),
        (ArrayData::U8(b), FieldValues::U8(v)) => b.extend_from_slice(v),
        (ArrayData::I64(b), FieldValues::I64(v)) => b.extend_from_slice(v),
        // The caller checked the types.
        _ => {}
    }
}

fn attr_value(value: &AttrScalar) -> AttrValue {
    match value {
        AttrScalar::F64(v) => AttrValue::F64(*v),
        AttrScalar::I64(v) => AttrValue::I64(*v),
        AttrScalar::U64(v) => AttrValue::U64(*v),
        AttrScalar::Str(s) => AttrValue::String(s.clone()),
    }
}

fn attr_scalar(value: &AttrValue) -> Option<AttrScalar> {
    if let Some(s) = value.as_str() {
        return Some(AttrScalar::Str(s.to_string()));
    }
    if let Some(v) = value.as_f64() {
        return Some(AttrScalar::F64(v));
    }
    match value {
        AttrValue::U8(_) | AttrValue::U16(_) | AttrValue::U32(_) | AttrValue::U64(_) => {
            value.as_u64().map(AttrScalar::U64)
        }
        _ => value.as_i64().map(AttrScalar::I64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::test_support::{header, SampleFrame, SampleMesh};
    use crate::output::StoredHeader;

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn assert_field_eq(read: &FieldArray, written: &Field<'_>) {
        assert_eq!(read.name, written.name);
        assert_eq!(read.center, written.center, "center of {}", written.name);
        let rows = (written.values.len() / written.components) as u64;
        let shape = if written.components == 1 {
            vec![rows]
        } else {
            vec![rows, written.components as u64]
        };
        assert_eq!(read.shape, shape, "shape of {}", written.name);
        match (&read.data, written.values) {
            (ArrayData::F64(r), FieldValues::F64(w)) => {
                assert_eq!(bits(r), bits(w), "{}", written.name)
            }
            (ArrayData::U32(r), FieldValues::U32(w)) => assert_eq!(r.as_slice(), w),
            (ArrayData::U8(r), FieldValues::U8(w)) => assert_eq!(r.as_slice(), w),
            (ArrayData::I64(r), FieldValues::I64(w)) => assert_eq!(r.as_slice(), w),
            (r, w) => panic!("type mismatch for {}: {r:?} vs {w:?}", written.name),
        }
    }

    fn no_xdmf() -> WriterOptions {
        WriterOptions {
            xdmf: XdmfUpdate::Never,
            ..WriterOptions::default()
        }
    }

    #[test]
    fn round_trip_mesh_frames_and_series() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.h5");
        let mesh = SampleMesh::new();
        let layer: Vec<i64> = vec![-3, 7];
        let extra = [
            Field::cell("density", 1, FieldValues::F64(&mesh.density)),
            Field::cell("layer", 1, FieldValues::I64(&layer)),
        ];
        let mut writer = H5Writer::create(&path, &header(), &mesh.data(&extra)).unwrap();
        let frames: Vec<SampleFrame> = (0..3)
            .map(|k| SampleFrame::new(k, &mesh.reference_position))
            .collect();
        for (k, f) in frames.iter().enumerate() {
            let fields = f.fields();
            assert_eq!(writer.write_frame(&f.data(&fields)).unwrap(), k as u64);
            writer
                .append_series(
                    "/history/energy",
                    FieldValues::F64(&[k as f64, -(k as f64)]),
                )
                .unwrap();
            writer
                .append_series("separation/junction", FieldValues::U32(&[k as u32]))
                .unwrap();
        }
        writer
            .append_series("history/count", FieldValues::I64(&[-1]))
            .unwrap();
        writer.close().unwrap();

        let reader = H5Reader::open(&path).unwrap();
        assert_eq!(
            reader.header(),
            &StoredHeader {
                format: "flem".into(),
                format_version: 1,
                flem_version: header().flem_version,
                scenario: header().scenario,
            }
        );
        let m = reader.mesh().unwrap();
        assert_eq!(m.element_nodes, mesh.element_nodes);
        assert_eq!(m.junction, mesh.junction);
        assert_eq!(bits(&m.reference_position), bits(&mesh.reference_position));
        assert_eq!(m.material, mesh.material);
        assert_eq!(m.extra.len(), 2);
        assert_field_eq(&m.extra["density"], &extra[0]);
        assert_field_eq(&m.extra["layer"], &extra[1]);

        assert_eq!(reader.frame_count(), 3);
        assert_eq!(reader.frame_times().unwrap(), vec![0.0, 0.5, 1.0]);
        assert_eq!(reader.frame_steps().unwrap(), vec![0, 100, 200]);
        for (k, f) in frames.iter().enumerate() {
            let read = reader.frame(k as u64).unwrap();
            assert_eq!(read.index, k as u64);
            assert_eq!(read.time.to_bits(), f.time.to_bits());
            assert_eq!(read.step, f.step);
            assert_eq!(read.stage, f.stage);
            assert_eq!(read.stage_name, f.stage_name);
            let attrs: BTreeMap<String, AttrScalar> = f
                .attrs
                .iter()
                .map(|(n, v)| (n.to_string(), v.clone()))
                .collect();
            assert_eq!(read.attrs, attrs);
            let fields = f.fields();
            assert_eq!(read.fields.len(), fields.len());
            for field in &fields {
                assert_field_eq(&read.fields[field.name], field);
                assert_field_eq(&reader.frame_field(k as u64, field.name).unwrap(), field);
            }
        }
        assert!(matches!(
            reader.frame(3),
            Err(OutputError::NoSuchFrame {
                index: 3,
                count: 3,
                ..
            })
        ));

        assert_eq!(
            reader.series_paths().unwrap(),
            vec!["/history/count", "/history/energy", "/separation/junction"]
        );
        assert_eq!(
            reader.series_f64("history/energy").unwrap(),
            vec![0.0, -0.0, 1.0, -1.0, 2.0, -2.0]
        );
        let junction = reader.series("/separation/junction").unwrap();
        assert_eq!(junction.data, ArrayData::U32(vec![0, 1, 2]));
        assert_eq!(
            reader.series("/history/count").unwrap().data,
            ArrayData::I64(vec![-1])
        );
    }

    #[test]
    fn file_is_valid_after_every_frame() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.h5");
        let mesh = SampleMesh::new();
        let mut writer =
            H5Writer::create_with_options(&path, &header(), &mesh.data(&[]), no_xdmf()).unwrap();
        // Readable before any frame.
        let mut early = H5Reader::open(&path).unwrap();
        assert_eq!(early.frame_count(), 0);
        let mut snapshots = Vec::new();
        for k in 0..5u64 {
            let f = SampleFrame::new(k, &mesh.reference_position);
            let fields = f.fields();
            writer.write_frame(&f.data(&fields)).unwrap();
            writer
                .append_series("history/k", FieldValues::U32(&[k as u32]))
                .unwrap();
            // Opened while the writer still holds the file.
            let reader = H5Reader::open(&path).unwrap();
            assert_eq!(reader.frame_count(), k + 1);
            let last = reader.frame(k).unwrap();
            assert_eq!(bits(last.f64_field("position").unwrap()), bits(&f.position));
            // The series appended after frame k is published with frame k+1.
            if k > 0 {
                assert_eq!(reader.series("history/k").unwrap().rows() as u64, k);
            }
            // And a byte copy of the file, as a crash would leave it.
            let bytes = std::fs::read(&path).unwrap();
            let copy = dir.path().join(format!("copy{k}.h5"));
            std::fs::write(&copy, &bytes).unwrap();
            assert_eq!(H5Reader::open(&copy).unwrap().frame_count(), k + 1);
            snapshots.push(bytes);
        }
        writer.close().unwrap();
        early.refresh().unwrap();
        assert_eq!(early.frame_count(), 5);
        assert_eq!(early.frame_times().unwrap(), vec![0.0, 0.5, 1.0, 1.5, 2.0]);

        // A crash in the middle of committing frame 3 (index 2) leaves the
        // bytes of the state after frame 2 with part of the new commit's data
        // appended past its end (the superblock is repointed last). Every
        // such prefix must still read as the two committed frames.
        let before = &snapshots[1];
        let after = &snapshots[2];
        assert!(after.len() > before.len());
        let tail = &after[before.len()..];
        for cut in [
            0,
            1,
            7,
            tail.len() / 3,
            tail.len() / 2,
            tail.len() - 1,
            tail.len(),
        ] {
            let mut crashed = before.clone();
            crashed.extend_from_slice(&tail[..cut]);
            let p = dir.path().join(format!("crash{cut}.h5"));
            std::fs::write(&p, &crashed).unwrap();
            let reader = H5Reader::open(&p).unwrap();
            assert_eq!(reader.frame_count(), 2, "cut at {cut}");
            reader.frame(1).unwrap();
        }
        // Garbage past the end (e.g. a torn write) is ignored too.
        let mut garbage = before.clone();
        garbage.extend((0..10_000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8));
        let p = dir.path().join("garbage.h5");
        std::fs::write(&p, &garbage).unwrap();
        assert_eq!(H5Reader::open(&p).unwrap().frame_count(), 2);
    }

    #[test]
    fn missing_directory_is_reported_with_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no_such_dir").join("run.h5");
        let mesh = SampleMesh::new();
        let err = H5Writer::create(&path, &header(), &mesh.data(&[])).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, OutputError::Create { .. }), "{err:?}");
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(msg.contains("does not exist"), "{msg}");

        // A file where the folder should be.
        let not_dir = dir.path().join("plain");
        std::fs::write(&not_dir, b"x").unwrap();
        let err =
            H5Writer::create(&not_dir.join("run.h5"), &header(), &mesh.data(&[])).unwrap_err();
        assert!(err.to_string().contains("is not a directory"), "{err}");
    }

    #[test]
    fn wrong_shapes_are_reported_and_the_writer_stays_usable() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.h5");
        let mesh = SampleMesh::new();
        let mut writer =
            H5Writer::create_with_options(&path, &header(), &mesh.data(&[]), no_xdmf()).unwrap();
        let f = SampleFrame::new(0, &mesh.reference_position);

        let mut fields = f.fields();
        fields[3] = Field::cell("stress", 4, FieldValues::F64(&f.stress[..7]));
        let err = writer.write_frame(&f.data(&fields)).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("field `stress` has 7 values, expected n_elements*4 = 8"),
            "{msg}"
        );
        assert!(msg.contains("frame 0") && msg.contains("run.h5"), "{msg}");

        let mut fields = f.fields();
        fields[5] = Field::node("separated", 1, FieldValues::U8(&f.separated[..3]));
        let msg = writer
            .write_frame(&f.data(&fields))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("field `separated` has 3 values, expected n_element_nodes*1 = 8"),
            "{msg}"
        );

        let fields: Vec<Field<'_>> = f
            .fields()
            .into_iter()
            .filter(|x| x.name != "velocity")
            .collect();
        let msg = writer
            .write_frame(&f.data(&fields))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("standard field `velocity` is missing"),
            "{msg}"
        );

        let mut fields = f.fields();
        fields[7] = Field::other("contacts", 3, FieldValues::F64(&[1.0, 2.0]));
        let msg = writer
            .write_frame(&f.data(&fields))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("not a whole number of rows of 3"), "{msg}");

        let mut fields = f.fields();
        fields.push(Field::cell(
            "bad/name",
            1,
            FieldValues::F64(&f.plastic_strain),
        ));
        let msg = writer
            .write_frame(&f.data(&fields))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("`bad/name`"), "{msg}");

        let mut fields = f.fields();
        fields[0] = Field::node("position", 1, FieldValues::F64(&f.stress[..8]));
        let msg = writer
            .write_frame(&f.data(&fields))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("`position` must be node f64 with 2 components"),
            "{msg}"
        );

        let fields = f.fields();
        let mut data = f.data(&fields);
        data.time = f64::NAN;
        assert!(writer
            .write_frame(&data)
            .unwrap_err()
            .to_string()
            .contains("not finite"));

        // Series type and path checks.
        let msg = writer
            .append_series("frames/x", FieldValues::F64(&[1.0]))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("reserved"), "{msg}");
        writer
            .append_series("h/a", FieldValues::F64(&[1.0]))
            .unwrap();
        let msg = writer
            .append_series("h/a", FieldValues::U8(&[1]))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("holds f64 values, got u8"), "{msg}");
        let msg = writer
            .append_series("h/a/b", FieldValues::U8(&[1]))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("is a series, not a group"), "{msg}");

        // Nothing was written; a good frame still gets index 0.
        assert_eq!(writer.write_frame(&f.data(&f.fields())).unwrap(), 0);
        let f1 = SampleFrame::new(1, &mesh.reference_position);
        let fields = f1.fields();
        let mut early = f1.data(&fields);
        early.time = -1.0;
        let msg = writer.write_frame(&early).unwrap_err().to_string();
        assert!(msg.contains("before the previous frame"), "{msg}");
        writer.close().unwrap();
        let reader = H5Reader::open(&path).unwrap();
        assert_eq!(reader.frame_count(), 1);
        assert_eq!(reader.series_f64("h/a").unwrap(), vec![1.0]);
    }

    #[test]
    fn bad_meshes_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.h5");
        let mesh = SampleMesh::new();
        let mut data = mesh.data(&[]);
        data.reference_position = &mesh.reference_position[..15];
        let msg = H5Writer::create(&path, &header(), &data)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("`reference_position` has 15 values, expected n_element_nodes*2 = 16"),
            "{msg}"
        );
        let bad_nodes = [0, 1, 2, 3, 4, 5, 6, 8];
        let mut data = mesh.data(&[]);
        data.element_nodes = &bad_nodes;
        let msg = H5Writer::create(&path, &header(), &data)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("`element_nodes[7]` = 8"), "{msg}");
        assert!(!path.exists());
    }

    #[test]
    fn reader_refuses_foreign_and_newer_files() {
        let dir = tempfile::tempdir().unwrap();
        let foreign = dir.path().join("foreign.h5");
        let mut b = FileBuilder::new();
        b.create_dataset("x").with_f64_data(&[1.0]);
        b.write(&foreign).unwrap();
        let msg = H5Reader::open(&foreign).unwrap_err().to_string();
        assert!(
            msg.contains("is not a flem output file") && msg.contains("foreign.h5"),
            "{msg}"
        );

        let other = dir.path().join("other.h5");
        let mut b = FileBuilder::new();
        b.set_attr("format", AttrValue::String("vtkhdf".into()));
        b.write(&other).unwrap();
        let msg = H5Reader::open(&other).unwrap_err().to_string();
        assert!(msg.contains("\"vtkhdf\", not \"flem\""), "{msg}");

        let newer = dir.path().join("newer.h5");
        let mut b = FileBuilder::new();
        b.set_attr("format", AttrValue::String("flem".into()));
        b.set_attr("format_version", AttrValue::I64(FORMAT_VERSION + 1));
        b.write(&newer).unwrap();
        let err = H5Reader::open(&newer).unwrap_err();
        assert!(matches!(
            err,
            OutputError::UnsupportedVersion {
                found: 2,
                supported: 1,
                ..
            }
        ));
        assert!(err.to_string().contains("newer than version 1"), "{err}");

        let text = dir.path().join("text.h5");
        std::fs::write(&text, b"not hdf5 at all").unwrap();
        let msg = H5Reader::open(&text).unwrap_err().to_string();
        assert!(
            msg.starts_with("cannot open") && msg.contains("text.h5"),
            "{msg}"
        );
    }

    #[test]
    fn series_chunks_never_exceed_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.h5");
        let mesh = SampleMesh::new();
        let options = WriterOptions {
            series_chunk: 1_000_000, // clamped
            ..no_xdmf()
        };
        let mut writer =
            H5Writer::create_with_options(&path, &header(), &mesh.data(&[]), options).unwrap();
        let big: Vec<f64> = (0..200_000).map(f64::from).collect();
        writer
            .append_series("history/big", FieldValues::F64(&big))
            .unwrap();
        writer.flush().unwrap();
        writer
            .append_series("history/big", FieldValues::F64(&big[..70_001]))
            .unwrap();
        writer
            .append_series("history/empty", FieldValues::I64(&[]))
            .unwrap();
        writer.flush().unwrap();
        writer
            .append_series("history/empty", FieldValues::I64(&[]))
            .unwrap();
        writer
            .append_series("history/big", FieldValues::F64(&[]))
            .unwrap();
        let small: Vec<u8> = vec![1; 200_000];
        writer
            .append_series("history/small", FieldValues::U8(&small))
            .unwrap();
        writer.close().unwrap();

        let file = File::open(&path).unwrap();
        for name in ["history/big", "history/small", "time", "step"] {
            let ds = file.dataset(name).unwrap();
            let chunk = ds.chunk_shape().unwrap().expect("chunked");
            assert!(
                chunk.iter().all(|&c| c <= MAX_CHUNK_ELEMENTS),
                "{name}: {chunk:?}"
            );
            assert_eq!(ds.maxshape().unwrap(), Some(vec![MaxExtent::Unlimited]));
        }
        let reader = H5Reader::open(&path).unwrap();
        let read = reader.series_f64("history/big").unwrap();
        assert_eq!(read.len(), 270_001);
        assert_eq!(read[..200_000], big[..]);
        assert_eq!(read[200_000..], big[..70_001]);
        let empty = reader.series("history/empty").unwrap();
        assert_eq!((empty.shape, empty.data), (vec![0], ArrayData::I64(vec![])));
    }

    #[test]
    fn many_attributes_and_empty_tables() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.h5");
        let mesh = SampleMesh::new();
        let mut writer =
            H5Writer::create_with_options(&path, &header(), &mesh.data(&[]), no_xdmf()).unwrap();
        let f = SampleFrame::new(3, &mesh.reference_position);
        assert!(f.contacts.is_empty());
        let names: Vec<String> = (0..12).map(|i| format!("extra_{i}")).collect();
        let attrs: Vec<(&str, AttrScalar)> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_str(), AttrScalar::I64(-(i as i64))))
            .collect();
        let fields = f.fields();
        let data = FrameData {
            attrs: &attrs,
            ..f.data(&fields)
        };
        writer.write_frame(&data).unwrap();
        writer.close().unwrap();
        let frame = H5Reader::open(&path).unwrap().frame(0).unwrap();
        assert_eq!(frame.attrs.len(), 12);
        assert_eq!(frame.attrs["extra_11"], AttrScalar::I64(-11));
        assert_eq!(frame.stage_name, "load");
        let contacts = &frame.fields["contacts"];
        assert_eq!(contacts.shape, vec![0, 3]);
        assert!(contacts.data.is_empty());
    }

    /// A mesh of `nx * ny` unit elements, each with its own 4 element nodes.
    fn grid_mesh(nx: usize, ny: usize) -> (Vec<u32>, Vec<u32>, Vec<f64>, Vec<u32>) {
        let ne = nx * ny;
        let element_nodes: Vec<u32> = (0..4 * ne as u32).collect();
        let mut junction = Vec::with_capacity(4 * ne);
        let mut reference = Vec::with_capacity(8 * ne);
        for j in 0..ny {
            for i in 0..nx {
                for (di, dj) in [(0, 0), (1, 0), (1, 1), (0, 1)] {
                    junction.push(((j + dj) * (nx + 1) + i + di) as u32);
                    reference.push((i + di) as f64);
                    reference.push((j + dj) as f64);
                }
            }
        }
        let material = vec![0; ne];
        (element_nodes, junction, reference, material)
    }

    /// Timing of one large frame (1M elements, 4M element nodes).
    /// `cargo test -p flem-io --lib perf_large_frame -- --ignored --nocapture`
    #[test]
    #[ignore = "timing; run by hand"]
    fn perf_large_frame() {
        use std::time::Instant;
        let dir = tempfile::tempdir_in(".").unwrap();
        let path = dir.path().join("big.h5");
        let (en, junction, reference, material) = grid_mesh(1000, 1000);
        let mesh = MeshData {
            element_nodes: &en,
            junction: &junction,
            reference_position: &reference,
            material: &material,
            extra: &[],
        };
        let t = Instant::now();
        let mut writer = H5Writer::create(&path, &header(), &mesh).unwrap();
        println!(
            "create (mesh of 4M element nodes): {:.3} s",
            t.elapsed().as_secs_f64()
        );
        let nn = junction.len();
        let ne = material.len();
        let displacement: Vec<f64> = (0..2 * nn).map(|i| 1e-3 * (i as f64).sin()).collect();
        let position: Vec<f64> = reference
            .iter()
            .zip(&displacement)
            .map(|(a, b)| a + b)
            .collect();
        let velocity = displacement.clone();
        let stress: Vec<f64> = (0..4 * ne).map(|i| i as f64).collect();
        let group: Vec<u32> = (0..nn as u32).collect();
        let separated = vec![0u8; nn];
        let plastic = vec![0.0; ne];
        let fields = [
            Field::node("position", 2, FieldValues::F64(&position)),
            Field::node("displacement", 2, FieldValues::F64(&displacement)),
            Field::node("velocity", 2, FieldValues::F64(&velocity)),
            Field::cell("stress", 4, FieldValues::F64(&stress)),
            Field::node("group", 1, FieldValues::U32(&group)),
            Field::node("separated", 1, FieldValues::U8(&separated)),
            Field::cell("plastic_strain", 1, FieldValues::F64(&plastic)),
        ];
        let payload: usize = fields
            .iter()
            .map(|f| f.values.len() * f.values.value_type().size())
            .sum();
        for k in 0..3 {
            let frame = FrameData {
                time: k as f64,
                step: k,
                stage: 0,
                stage_name: "load",
                fields: &fields,
                attrs: &[],
            };
            let t = Instant::now();
            writer.write_frame(&frame).unwrap();
            let s = t.elapsed().as_secs_f64();
            println!(
                "frame {k}: {:.3} s for {:.0} MB ({:.0} MB/s)",
                s,
                payload as f64 / 1e6,
                payload as f64 / 1e6 / s
            );
        }
        writer.close().unwrap();
        let t = Instant::now();
        let reader = H5Reader::open(&path).unwrap();
        let frame = reader.frame(2).unwrap();
        println!("read one frame: {:.3} s", t.elapsed().as_secs_f64());
        assert_eq!(frame.f64_field("position").unwrap().len(), 2 * nn);
        println!(
            "file size: {:.0} MB",
            std::fs::metadata(&path).unwrap().len() as f64 / 1e6
        );
    }

    /// Per-frame cost against the number of frames already written.
    /// `cargo test -p flem-io --lib perf_many_frames -- --ignored --nocapture`
    ///
    /// Environment: `FLEM_PERF_FRAMES` (default 200) frames per run,
    /// `FLEM_PERF_ONLY_FAST` to run only the no-fsync, no-XDMF variant,
    /// `FLEM_PERF_KEEP=path.h5` to keep the file (and its `.xdmf`).
    #[test]
    #[ignore = "timing; run by hand"]
    fn perf_many_frames() {
        use std::time::Instant;
        let n_frames: u64 = std::env::var("FLEM_PERF_FRAMES")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(200);
        for (sync, xdmf) in [
            (true, XdmfUpdate::EveryFrame),
            (false, XdmfUpdate::EveryFrame),
            (false, XdmfUpdate::Never),
        ] {
            if std::env::var("FLEM_PERF_ONLY_FAST").is_ok() && (sync || xdmf != XdmfUpdate::Never) {
                continue;
            }
            let dir = tempfile::tempdir_in(".").unwrap();
            let path = dir.path().join("many.h5");
            let (en, junction, reference, material) = grid_mesh(20, 20);
            let mesh = MeshData {
                element_nodes: &en,
                junction: &junction,
                reference_position: &reference,
                material: &material,
                extra: &[],
            };
            let options = WriterOptions {
                sync_each_frame: sync,
                xdmf,
                ..WriterOptions::default()
            };
            let mut writer =
                H5Writer::create_with_options(&path, &header(), &mesh, options).unwrap();
            let mut times = Vec::new();
            let mut sizes = Vec::new();
            for k in 0..n_frames {
                let f = SampleFrame::new(k, &reference);
                let fields = f.fields();
                let t = Instant::now();
                writer
                    .append_series("history/k", FieldValues::F64(&[k as f64]))
                    .unwrap();
                writer.write_frame(&f.data(&fields)).unwrap();
                times.push(t.elapsed().as_secs_f64());
                sizes.push(std::fs::metadata(&path).unwrap().len());
            }
            writer.close().unwrap();
            let n = times.len();
            let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64 * 1e3;
            println!(
                "sync={sync} xdmf={xdmf:?}: {n} frames of 1600 element nodes: first 10 {:.2} ms/frame, \
                 last 10 {:.2} ms/frame, all {:.2} ms/frame; file grows {:.1} kB/frame first 10, \
                 {:.1} kB/frame last 10, total {:.1} MB",
                mean(&times[..10]),
                mean(&times[n - 10..]),
                mean(&times),
                (sizes[10] - sizes[0]) as f64 / 10.0 / 1e3,
                (sizes[n - 1] - sizes[n - 11]) as f64 / 10.0 / 1e3,
                sizes[n - 1] as f64 / 1e6
            );
            let reader = H5Reader::open(&path).unwrap();
            assert_eq!(reader.frame_count(), n_frames);
            if std::env::var("FLEM_PERF_KEEP").is_ok() {
                let keep = PathBuf::from(std::env::var("FLEM_PERF_KEEP").unwrap());
                std::fs::copy(&path, &keep).unwrap();
                let xdmf = crate::output::xdmf::xdmf_path_for(&path);
                if xdmf.exists() {
                    let text = std::fs::read_to_string(&xdmf).unwrap();
                    let name = keep.file_name().unwrap().to_str().unwrap();
                    std::fs::write(
                        crate::output::xdmf::xdmf_path_for(&keep),
                        text.replace("many.h5:", &format!("{name}:")),
                    )
                    .unwrap();
                }
            }
        }
    }

    /// Keeps a writer open on `$FLEM_HOLD_OPEN` for 6 s after two frames, to
    /// try readers (h5py, meshio) against a running writer by hand.
    #[test]
    #[ignore = "manual concurrency check"]
    fn hold_writer_open() {
        let path = PathBuf::from(std::env::var("FLEM_HOLD_OPEN").expect("set FLEM_HOLD_OPEN"));
        let mesh = SampleMesh::new();
        let mut writer = H5Writer::create(&path, &header(), &mesh.data(&[])).unwrap();
        for k in 0..2 {
            let f = SampleFrame::new(k, &mesh.reference_position);
            let fields = f.fields();
            writer.write_frame(&f.data(&fields)).unwrap();
        }
        std::thread::sleep(std::time::Duration::from_secs(6));
        writer.close().unwrap();
    }

    #[test]
    fn a_file_being_written_is_not_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.h5");
        let mesh = SampleMesh::new();
        let mut first =
            H5Writer::create_with_options(&path, &header(), &mesh.data(&[]), no_xdmf()).unwrap();
        let f = SampleFrame::new(0, &mesh.reference_position);
        first.write_frame(&f.data(&f.fields())).unwrap();
        let err = H5Writer::create(&path, &header(), &mesh.data(&[])).unwrap_err();
        assert!(
            err.to_string().contains("being written by another process"),
            "{err}"
        );
        assert_eq!(H5Reader::open(&path).unwrap().frame_count(), 1);
        first.close().unwrap();
        // Once closed, it may be replaced.
        H5Writer::create(&path, &header(), &mesh.data(&[]))
            .unwrap()
            .close()
            .unwrap();
        assert_eq!(H5Reader::open(&path).unwrap().frame_count(), 0);
    }

    /// Fills a small filesystem (`$FLEM_SMALL_FS`, e.g. a 2 MB tmpfs) and
    /// checks that the failing frame is reported, the file keeps every
    /// committed frame and the writer carries on once space is freed.
    #[test]
    #[ignore = "needs a small filesystem in $FLEM_SMALL_FS"]
    fn disk_full_loses_only_the_frame_in_progress() {
        let dir = PathBuf::from(std::env::var("FLEM_SMALL_FS").expect("set FLEM_SMALL_FS"));
        let path = dir.join("full.h5");
        let ballast = dir.join("ballast");
        let (en, junction, reference, material) = grid_mesh(10, 10);
        let mesh = MeshData {
            element_nodes: &en,
            junction: &junction,
            reference_position: &reference,
            material: &material,
            extra: &[],
        };
        let mut writer = H5Writer::create(&path, &header(), &mesh).unwrap();
        // After 3 frames, ballast fills the filesystem but for ~150 kB, so
        // that a frame soon fails.
        let mut k = 0;
        let err = loop {
            let f = SampleFrame::new(k, &reference);
            let fields = f.fields();
            match writer.write_frame(&f.data(&fields)) {
                Ok(_) => k += 1,
                // The frame is committed, only the .xdmf index could not be rewritten
                // (the disk may fill up on either): go on to the first lost frame.
                Err(OutputError::Xdmf { .. }) => k += 1,
                Err(e) => break e,
            }
            if k == 3 {
                let mut size = 0usize;
                let chunk = vec![0u8; 64 * 1024];
                let mut b = std::fs::File::create(&ballast).unwrap();
                while b.write_all(&chunk).is_ok() {
                    size += chunk.len();
                }
                drop(b);
                // Give back a little so a few more frames fit.
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(&ballast)
                    .unwrap();
                f.set_len((size.saturating_sub(150_000)) as u64).unwrap();
            }
            assert!(k < 1000, "the filesystem never filled up");
        };
        let msg = err.to_string();
        println!("{msg}");
        assert!(
            matches!(err, OutputError::WriteFrame { frame, .. } if frame == k),
            "{err:?}"
        );
        assert!(msg.contains(&format!("cannot write frame {k} to")), "{msg}");
        assert!(
            msg.contains("os error 28") || msg.contains("No space"),
            "{msg}"
        );
        assert_eq!(writer.frames_written(), k);
        assert_eq!(H5Reader::open(&path).unwrap().frame_count(), k);
        // With space back, the same writer goes on with the same index.
        std::fs::remove_file(&ballast).unwrap();
        let f = SampleFrame::new(k, &reference);
        let fields = f.fields();
        assert_eq!(writer.write_frame(&f.data(&fields)).unwrap(), k);
        writer.close().unwrap();
        let reader = H5Reader::open(&path).unwrap();
        assert_eq!(reader.frame_count(), k + 1);
        reader.frame(k).unwrap();
        println!("{} frames committed before the disk filled", k);
        // Leave the small filesystem empty for the next test that fills it.
        drop(reader);
        std::fs::remove_file(&path).unwrap();
        let _ = std::fs::remove_file(xdmf::xdmf_path_for(&path));
    }

    /// The child side of [`sigkill_loses_at_most_the_frame_in_progress`]:
    /// writes frames to `$FLEM_KILL_TARGET` until killed.
    #[test]
    #[ignore = "run as a child process by sigkill_loses_at_most_the_frame_in_progress"]
    fn kill_target_writer() {
        let Ok(path) = std::env::var("FLEM_KILL_TARGET") else {
            return;
        };
        let mesh = SampleMesh::new();
        let mut writer = H5Writer::create(Path::new(&path), &header(), &mesh.data(&[])).unwrap();
        for k in 0..1_000_000 {
            let f = SampleFrame::new(k, &mesh.reference_position);
            let fields = f.fields();
            writer.write_frame(&f.data(&fields)).unwrap();
            writer
                .append_series("history/k", FieldValues::U32(&[k as u32]))
                .unwrap();
        }
    }

    /// Kills a writer process with SIGKILL at varying moments; the file must
    /// always open and hold only complete, correct frames.
    #[cfg(unix)]
    #[test]
    fn sigkill_loses_at_most_the_frame_in_progress() {
        let dir = tempfile::tempdir().unwrap();
        let exe = std::env::current_exe().unwrap();
        let mesh = SampleMesh::new();
        for (round, delay_ms) in [0u64, 10, 40, 120].into_iter().enumerate() {
            let path = dir.path().join(format!("killed{round}.h5"));
            let mut child = std::process::Command::new(&exe)
                .args([
                    "--ignored",
                    "--exact",
                    "output::h5::tests::kill_target_writer",
                    "--test-threads=1",
                ])
                .env("FLEM_KILL_TARGET", &path)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .unwrap();
            let start = std::time::Instant::now();
            loop {
                if let Ok(r) = H5Reader::open(&path) {
                    if r.frame_count() >= 2 {
                        break;
                    }
                }
                assert!(start.elapsed().as_secs() < 60, "the writer never started");
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            std::thread::sleep(std::time::Duration::from_millis(delay_ms));
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();

            let reader = H5Reader::open(&path).unwrap();
            let n = reader.frame_count();
            assert!(n >= 2, "round {round}: {n} frames");
            println!("round {round}: killed after {n} frames");
            assert_eq!(reader.frame_times().unwrap().len() as u64, n);
            for k in [0, n / 2, n - 1] {
                let frame = reader.frame(k).unwrap();
                let expected = SampleFrame::new(k, &mesh.reference_position);
                assert_eq!(
                    bits(frame.f64_field("position").unwrap()),
                    bits(&expected.position)
                );
                assert_eq!(frame.time, expected.time);
            }
            // The series is published with the frame after it was appended.
            let series = reader.series("history/k").unwrap();
            assert!(series.rows() as u64 + 1 >= n, "round {round}");
        }
    }
}
