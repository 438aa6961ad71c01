//! Time-history output: an HDF5 file holding the mesh and one group per saved
//! frame, plus an XDMF 3 index beside it so ParaView and meshio can open the
//! run as a time series.
//!
//! The modules here know nothing of the solver's types: they take plain
//! slices ([`MeshData`], [`FrameData`], [`Field`]) and hand back owned arrays
//! ([`Mesh`], [`Frame`], [`FieldArray`]). Everything is in SI units (m, s, Pa,
//! kg/m³), as the solver computes it.
//!
//! * [`H5Writer`] creates the file and appends frames and series, one durable
//!   commit per frame.
//! * [`H5Reader`] reads it back (`flem info`, `flem plot`, restart, tests).
//! * [`write_xdmf`] writes the `.xdmf` index (also kept up to date by the
//!   writer after each frame when [`WriterOptions::xdmf`] is set).
//!
//! # File layout, format version 1
//!
//! ```text
//! /                                   root group
//!   @format          = "flem"         string
//!   @format_version  = 1              i64
//!   @flem_version    = "0.1.0"        string, the writing program's version
//!   @scenario        = "..."          string, the resolved scenario text
//!   mesh/
//!     element_nodes       u32 [n_elements, 4]       element node ids of each
//!                                                    element, counter-clockwise
//!                                                    (element e owns 4e..4e+3)
//!     junction            u32 [n_element_nodes]      initial mesh point of
//!                                                    each element node
//!     reference_position  f64 [n_element_nodes, 2]   m
//!     material            u32 [n_elements]           material index
//!     <extra>             any extra mesh array ([`MeshData::extra`])
//!   frames/
//!     000000/                         one group per frame, 6-digit index from 0
//!       @time        f64   s
//!       @step        u64   solver step of the frame
//!       @stage       u32   stage index
//!       @stage_name  string
//!       @<extra>     extra attributes ([`FrameData::attrs`], e.g. n_contacts)
//!       position      f64 [n_element_nodes, 2]   m (current configuration)
//!       displacement  f64 [n_element_nodes, 2]   m
//!       velocity      f64 [n_element_nodes, 2]   m/s
//!       stress        f64 [n_elements, 4]        Pa: sxx, syy, sxy, szz
//!       <extra>       any extra field ([`Field`]), e.g. group, separated,
//!                     plastic_state, plastic_strain, contacts
//!     000001/ ...
//!   time   f64 [n_frames]   chunked, unlimited: the time of each frame
//!   step   u64 [n_frames]   chunked, unlimited: the step of each frame
//!   <series>                chunked, unlimited 1-D datasets appended with
//!                           [`H5Writer::append_series`], e.g.
//!                           /separation/time, /history/<name>
//! ```
//!
//! Every field dataset has shape `[rows, components]`, or `[rows]` when it has
//! one component; rows are element nodes for [`Center::Node`], elements for
//! [`Center::Cell`], and free for [`Center::Other`] (tables). Each field
//! dataset carries a string attribute `center` = `"node"`, `"cell"` or
//! `"other"`, which the reader and [`XdmfDescription::from_reader`] use.
//! Number types: f64 little-endian IEEE, u32, u8, i64.
//!
//! The number of frames is the length of `/time`; `/frames/NNNNNN` for every
//! index below it exists, since each frame group and its `/time` and `/step`
//! entries are published by one commit.
//!
//! # Durability
//!
//! The writer keeps one read-write `hdf5-pure` session open for the whole run
//! and commits once per frame. A commit appends the new frame's data and
//! metadata at the end of the file and repoints the superblock last, so a
//! crash, `SIGKILL` or full disk at any moment leaves the file as it was after
//! the previous commit: at most the frame in progress is lost. With
//! [`WriterOptions::sync_each_frame`] (the default) each commit also `fsync`s
//! its data before the repoint and the repoint after it (a few `fsync`s per
//! frame), so committed frames survive a power loss too. Without it nothing is
//! `fsync`ed until [`H5Writer::close`]: committed frames still survive a crash
//! or kill of the process (their bytes are in the OS page cache), but a power
//! loss or kernel crash during the run can leave the file unreadable, since
//! the disk may then hold the repointed superblock without the data it points
//! at. Keep the default unless the output is scratch.
//!
//! Values passed to [`H5Writer::append_series`] are buffered and published by
//! the next commit (the next frame, [`H5Writer::flush`] or
//! [`H5Writer::close`]).
//!
//! # Reading a file that is being written
//!
//! The writer holds an exclusive advisory lock (`flock`) on the file for the
//! whole run; [`H5Writer::create`] refuses to replace a file another writer
//! holds. [`H5Reader`] takes no lock and reads the frames committed when it
//! was opened ([`H5Reader::refresh`] picks up newer ones). The reference HDF5
//! library (h5py, ParaView) takes a shared lock when it opens a file, which
//! fails while a run is writing it: set `HDF5_USE_FILE_LOCKING=FALSE` in the
//! environment (h5py: `h5py.File(path, "r", locking=False)`) to look at a
//! running output. Such a reader sees a consistent file as of some commit;
//! the writer later reuses the space its commits free (old copies of the
//! root, `/frames`, `/time`, `/step` and series), so reopen rather than keep
//! a reader open across many frames.
//!
//! # Cost per frame
//!
//! A frame's data is written once, contiguously: a frame of 4 M element nodes
//! (252 MB with the standard fields plus three extra ones) takes about 1.6 to
//! 2.2 s on the development machine, whose disk does ~220 MB/s with `fsync`.
//!
//! On top of that, every commit in `hdf5-pure` 0.47 that rebuilds a group
//! other than the root (here `/frames`, which gains a link per frame) or
//! relocates a dataset header (the appends to `/time`, `/step` and series)
//! walks the whole link graph once, parsing every object header in the file
//! (`count_incoming_hard_links`). The fixed cost per frame therefore grows
//! with the number of objects already written (about 10 per frame): with
//! small frames it went from 0.7 ms for the first frames to ~30 ms at frame
//! 1000 and ~90 ms at frame 2000. Large runs with many thousands of frames
//! pay this; putting the frame groups directly under the root would avoid the
//! walk (the root is exempt), at the price of a different layout.
//!
//! # XDMF
//!
//! See [`xdmf`] for what the `.xdmf` index contains and which readers it was
//! checked against. With [`XdmfUpdate::EveryFrame`] (the default) the index,
//! about 2 kB per frame, is rewritten after each frame: 2 MB at frame 1000,
//! 20 MB at frame 10 000. For very long runs [`XdmfUpdate::OnClose`] writes
//! it once at the end, and [`write_xdmf`] rebuilds it from the `.h5` file at
//! any time.

mod error;
mod guard;
pub mod h5;
pub mod xdmf;

use std::collections::BTreeMap;

pub use error::OutputError;
pub use h5::{H5Reader, H5Writer, WriterOptions, XdmfUpdate, MAX_CHUNK_ELEMENTS};
pub use xdmf::{write_xdmf, XdmfDescription, XdmfField, XdmfFrame};

/// Value of the root attribute `format`.
pub const FORMAT_NAME: &str = "flem";

/// Layout version written to the root attribute `format_version`; the reader
/// refuses files with a newer one.
pub const FORMAT_VERSION: i64 = 1;

/// Names of the four fields every frame must carry.
pub const STANDARD_FIELDS: [&str; 4] = ["position", "displacement", "velocity", "stress"];

/// Where a field lives, which fixes its number of rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Center {
    /// One row per element node (`n_elements * 4` rows).
    Node,
    /// One row per element.
    Cell,
    /// Any number of rows (a table, e.g. the active contacts); written to the
    /// HDF5 file but not listed in the XDMF index.
    Other,
}

impl Center {
    /// The string stored in a field dataset's `center` attribute.
    pub fn as_str(self) -> &'static str {
        match self {
            Center::Node => "node",
            Center::Cell => "cell",
            Center::Other => "other",
        }
    }

    /// Parses the string stored in a field dataset's `center` attribute.
    pub fn parse(s: &str) -> Option<Center> {
        match s {
            "node" => Some(Center::Node),
            "cell" => Some(Center::Cell),
            "other" => Some(Center::Other),
            _ => None,
        }
    }
}

/// Element type of a stored array.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ValueType {
    /// 64-bit IEEE float.
    F64,
    /// 32-bit unsigned integer.
    U32,
    /// 8-bit unsigned integer (flags, small states).
    U8,
    /// 64-bit signed integer.
    I64,
}

impl ValueType {
    /// Short lowercase name, as used in error messages (`"f64"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            ValueType::F64 => "f64",
            ValueType::U32 => "u32",
            ValueType::U8 => "u8",
            ValueType::I64 => "i64",
        }
    }

    /// Size of one element in bytes.
    pub fn size(self) -> usize {
        match self {
            ValueType::F64 | ValueType::I64 => 8,
            ValueType::U32 => 4,
            ValueType::U8 => 1,
        }
    }
}

/// Borrowed values of a field or series, flat and row-major.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FieldValues<'a> {
    /// 64-bit floats.
    F64(&'a [f64]),
    /// 32-bit unsigned integers.
    U32(&'a [u32]),
    /// 8-bit unsigned integers.
    U8(&'a [u8]),
    /// 64-bit signed integers.
    I64(&'a [i64]),
}

impl FieldValues<'_> {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            FieldValues::F64(v) => v.len(),
            FieldValues::U32(v) => v.len(),
            FieldValues::U8(v) => v.len(),
            FieldValues::I64(v) => v.len(),
        }
    }

    /// Whether there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Element type of the values.
    pub fn value_type(&self) -> ValueType {
        match self {
            FieldValues::F64(_) => ValueType::F64,
            FieldValues::U32(_) => ValueType::U32,
            FieldValues::U8(_) => ValueType::U8,
            FieldValues::I64(_) => ValueType::I64,
        }
    }

    /// Copies the values into an owned [`ArrayData`].
    pub fn to_owned_data(&self) -> ArrayData {
        match self {
            FieldValues::F64(v) => ArrayData::F64(v.to_vec()),
            FieldValues::U32(v) => ArrayData::U32(v.to_vec()),
            FieldValues::U8(v) => ArrayData::U8(v.to_vec()),
            FieldValues::I64(v) => ArrayData::I64(v.to_vec()),
        }
    }
}

/// One named array of a frame (or an extra mesh array), borrowed from the
/// caller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field<'a> {
    /// Dataset name: ASCII letters, digits, `_` and `-`, not starting with a
    /// digit or `-`.
    pub name: &'a str,
    /// Where the field lives, which fixes its number of rows.
    pub center: Center,
    /// Values per row (1 for a scalar, 2 for an XY vector, 4 for stress, the
    /// number of columns of a table). At least 1.
    pub components: usize,
    /// Flat row-major values: `rows * components` of them.
    pub values: FieldValues<'a>,
}

impl<'a> Field<'a> {
    /// A node-centred field (one row per element node).
    pub fn node(name: &'a str, components: usize, values: FieldValues<'a>) -> Self {
        Field {
            name,
            center: Center::Node,
            components,
            values,
        }
    }

    /// A cell-centred field (one row per element).
    pub fn cell(name: &'a str, components: usize, values: FieldValues<'a>) -> Self {
        Field {
            name,
            center: Center::Cell,
            components,
            values,
        }
    }

    /// A table with any number of rows (not listed in the XDMF index).
    pub fn other(name: &'a str, components: usize, values: FieldValues<'a>) -> Self {
        Field {
            name,
            center: Center::Other,
            components,
            values,
        }
    }
}

/// A scalar attribute value (extra frame attributes such as `n_contacts`).
#[derive(Clone, Debug, PartialEq)]
pub enum AttrScalar {
    /// 64-bit float.
    F64(f64),
    /// 64-bit signed integer.
    I64(i64),
    /// 64-bit unsigned integer.
    U64(u64),
    /// UTF-8 string.
    Str(String),
}

impl AttrScalar {
    /// The value as f64 when it is numeric (integers are converted).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            AttrScalar::F64(v) => Some(*v),
            AttrScalar::I64(v) => Some(*v as f64),
            AttrScalar::U64(v) => Some(*v as f64),
            AttrScalar::Str(_) => None,
        }
    }

    /// The value as i64 when it is an integer that fits.
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            AttrScalar::I64(v) => Some(*v),
            AttrScalar::U64(v) => i64::try_from(*v).ok(),
            _ => None,
        }
    }

    /// The value as a string slice when it is a string.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            AttrScalar::Str(s) => Some(s),
            _ => None,
        }
    }
}

/// Metadata written to the root group when the file is created.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FileHeader {
    /// Version of the program writing the file (root attribute `flem_version`).
    pub flem_version: String,
    /// The resolved scenario text (root attribute `scenario`).
    pub scenario: String,
}

/// The mesh written once at creation, borrowed from the caller.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeshData<'a> {
    /// Element node ids of each element, 4 per element, counter-clockwise
    /// (`n_elements * 4` values).
    pub element_nodes: &'a [u32],
    /// Initial mesh point of each element node (`n_element_nodes` values).
    pub junction: &'a [u32],
    /// Reference position of each element node, x then y, m
    /// (`n_element_nodes * 2` values).
    pub reference_position: &'a [f64],
    /// Material index of each element (`n_elements` values).
    pub material: &'a [u32],
    /// Extra mesh arrays, written under `/mesh/<name>` (Node, Cell or Other
    /// centred like frame fields).
    pub extra: &'a [Field<'a>],
}

impl MeshData<'_> {
    /// Number of elements (`material.len()`).
    pub fn n_elements(&self) -> usize {
        self.material.len()
    }

    /// Number of element nodes (`junction.len()`).
    pub fn n_element_nodes(&self) -> usize {
        self.junction.len()
    }
}

/// One frame to write, borrowed from the caller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameData<'a> {
    /// Simulated time, s. Finite and not smaller than the previous frame's.
    pub time: f64,
    /// Solver step of the frame.
    pub step: u64,
    /// Stage index.
    pub stage: u32,
    /// Stage name.
    pub stage_name: &'a str,
    /// All fields: the four standard ones ([`STANDARD_FIELDS`]: `position`,
    /// `displacement`, `velocity` as Node f64 with 2 components, `stress` as
    /// Cell f64 with 4) and any extra ones.
    pub fields: &'a [Field<'a>],
    /// Extra scalar attributes of the frame group (e.g. `n_contacts`); names
    /// must differ from `time`, `step`, `stage` and `stage_name`.
    pub attrs: &'a [(&'a str, AttrScalar)],
}

/// Owned values of a stored array, flat and row-major.
#[derive(Clone, Debug, PartialEq)]
pub enum ArrayData {
    /// 64-bit floats.
    F64(Vec<f64>),
    /// 32-bit unsigned integers.
    U32(Vec<u32>),
    /// 8-bit unsigned integers.
    U8(Vec<u8>),
    /// 64-bit signed integers.
    I64(Vec<i64>),
}

impl ArrayData {
    /// Number of values.
    pub fn len(&self) -> usize {
        self.as_values().len()
    }

    /// Whether there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Element type of the values.
    pub fn value_type(&self) -> ValueType {
        self.as_values().value_type()
    }

    /// Borrows the values.
    pub fn as_values(&self) -> FieldValues<'_> {
        match self {
            ArrayData::F64(v) => FieldValues::F64(v),
            ArrayData::U32(v) => FieldValues::U32(v),
            ArrayData::U8(v) => FieldValues::U8(v),
            ArrayData::I64(v) => FieldValues::I64(v),
        }
    }

    /// The values when they are f64.
    pub fn as_f64(&self) -> Option<&[f64]> {
        match self {
            ArrayData::F64(v) => Some(v),
            _ => None,
        }
    }

    /// The values when they are u32.
    pub fn as_u32(&self) -> Option<&[u32]> {
        match self {
            ArrayData::U32(v) => Some(v),
            _ => None,
        }
    }

    /// The values when they are u8.
    pub fn as_u8(&self) -> Option<&[u8]> {
        match self {
            ArrayData::U8(v) => Some(v),
            _ => None,
        }
    }

    /// The values when they are i64.
    pub fn as_i64(&self) -> Option<&[i64]> {
        match self {
            ArrayData::I64(v) => Some(v),
            _ => None,
        }
    }

    /// All values converted to f64 (exact for u32 and u8; i64 beyond 2^53
    /// rounds).
    pub fn to_f64_vec(&self) -> Vec<f64> {
        match self {
            ArrayData::F64(v) => v.clone(),
            ArrayData::U32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            ArrayData::U8(v) => v.iter().map(|&x| f64::from(x)).collect(),
            ArrayData::I64(v) => v.iter().map(|&x| x as f64).collect(),
        }
    }
}

/// An owned array read back from the file.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldArray {
    /// Dataset name.
    pub name: String,
    /// Where the field lives (from its `center` attribute; `Other` if absent).
    pub center: Center,
    /// Dataset shape: `[rows]` or `[rows, components]`.
    pub shape: Vec<u64>,
    /// Flat row-major values.
    pub data: ArrayData,
}

impl FieldArray {
    /// Number of rows (first dimension).
    pub fn rows(&self) -> usize {
        self.shape.first().map_or(0, |&r| r as usize)
    }

    /// Values per row (1 for a 1-D dataset).
    pub fn components(&self) -> usize {
        self.shape
            .get(1..)
            .map_or(1, |d| d.iter().product::<u64>() as usize)
    }

    /// The array as a [`Field`] to write again (copying a file).
    pub fn as_field(&self) -> Field<'_> {
        Field {
            name: &self.name,
            center: self.center,
            components: self.components(),
            values: self.data.as_values(),
        }
    }
}

/// The root attributes of a file, read back.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StoredHeader {
    /// Always [`FORMAT_NAME`] for a file the reader accepted.
    pub format: String,
    /// Layout version, at most [`FORMAT_VERSION`].
    pub format_version: i64,
    /// Version of the program that wrote the file.
    pub flem_version: String,
    /// The resolved scenario text.
    pub scenario: String,
}

/// The mesh, read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Element node ids, 4 per element.
    pub element_nodes: Vec<u32>,
    /// Initial mesh point of each element node.
    pub junction: Vec<u32>,
    /// Reference position of each element node, x then y, m.
    pub reference_position: Vec<f64>,
    /// Material index of each element.
    pub material: Vec<u32>,
    /// Extra mesh arrays by name.
    pub extra: BTreeMap<String, FieldArray>,
}

impl Mesh {
    /// Number of elements.
    pub fn n_elements(&self) -> usize {
        self.material.len()
    }

    /// Number of element nodes.
    pub fn n_element_nodes(&self) -> usize {
        self.junction.len()
    }

    /// Borrows the mesh as [`MeshData`] (e.g. to write it to a new file).
    pub fn as_data(&self) -> MeshData<'_> {
        MeshData {
            element_nodes: &self.element_nodes,
            junction: &self.junction,
            reference_position: &self.reference_position,
            material: &self.material,
            extra: &[],
        }
    }
}

/// One frame, read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Frame index (0-based).
    pub index: u64,
    /// Simulated time, s.
    pub time: f64,
    /// Solver step.
    pub step: u64,
    /// Stage index.
    pub stage: u32,
    /// Stage name.
    pub stage_name: String,
    /// Extra attributes of the frame group (everything except time, step,
    /// stage and stage_name).
    pub attrs: BTreeMap<String, AttrScalar>,
    /// All fields of the frame by name, standard ones included.
    pub fields: BTreeMap<String, FieldArray>,
}

impl Frame {
    /// A field by name.
    pub fn field(&self, name: &str) -> Option<&FieldArray> {
        self.fields.get(name)
    }

    /// The values of an f64 field by name.
    pub fn f64_field(&self, name: &str) -> Option<&[f64]> {
        self.fields.get(name).and_then(|f| f.data.as_f64())
    }
}

/// Sample data shared by the tests of the output modules.
#[cfg(test)]
pub(crate) mod test_support {
    use super::{AttrScalar, Field, FieldValues, FileHeader, FrameData, MeshData};

    /// Two unit squares side by side, 8 element nodes on 6 junctions.
    pub(crate) struct SampleMesh {
        pub element_nodes: Vec<u32>,
        pub junction: Vec<u32>,
        pub reference_position: Vec<f64>,
        pub material: Vec<u32>,
        pub density: Vec<f64>,
    }

    impl SampleMesh {
        pub(crate) fn new() -> Self {
            let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
            let mut reference_position = Vec::new();
            for e in 0..2 {
                for c in corners {
                    reference_position.push(c[0] + f64::from(e));
                    reference_position.push(c[1]);
                }
            }
            SampleMesh {
                element_nodes: (0..8).collect(),
                junction: vec![0, 1, 4, 3, 1, 2, 5, 4],
                reference_position,
                material: vec![0, 1],
                density: vec![2650.0, 1800.5],
            }
        }

        pub(crate) fn data<'a>(&'a self, extra: &'a [Field<'a>]) -> MeshData<'a> {
            MeshData {
                element_nodes: &self.element_nodes,
                junction: &self.junction,
                reference_position: &self.reference_position,
                material: &self.material,
                extra,
            }
        }
    }

    pub(crate) fn header() -> FileHeader {
        FileHeader {
            flem_version: "0.1.0-test".into(),
            scenario: "[model]\nname = \"two blocks\" # ü, <&>\n".into(),
        }
    }

    /// Owned arrays of one sample frame, for `n_element_nodes` element nodes.
    pub(crate) struct SampleFrame {
        pub time: f64,
        pub step: u64,
        pub stage: u32,
        pub stage_name: String,
        pub position: Vec<f64>,
        pub displacement: Vec<f64>,
        pub velocity: Vec<f64>,
        pub stress: Vec<f64>,
        pub group: Vec<u32>,
        pub separated: Vec<u8>,
        pub plastic_strain: Vec<f64>,
        pub contacts: Vec<f64>,
        pub attrs: Vec<(&'static str, AttrScalar)>,
    }

    impl SampleFrame {
        /// Frame `k` of a run on a mesh with `n_element_nodes` element nodes
        /// (4 per element) and the given reference positions.
        pub(crate) fn new(k: u64, reference_position: &[f64]) -> Self {
            let nn = reference_position.len() / 2;
            let ne = nn / 4;
            let kf = k as f64;
            let displacement: Vec<f64> = (0..2 * nn)
                .map(|i| 1e-3 * kf * (i as f64 * 0.37).sin() + 1e-17 * i as f64)
                .collect();
            let position = reference_position
                .iter()
                .zip(&displacement)
                .map(|(x, u)| x + u)
                .collect();
            let mut velocity: Vec<f64> = (0..2 * nn).map(|i| 0.1 / (1.0 + i as f64 + kf)).collect();
            velocity[0] = -0.0;
            let stress = (0..4 * ne)
                .map(|i| -1.0e5 * (i as f64 + 1.0) * (kf + 0.5))
                .collect();
            let mut plastic_strain: Vec<f64> = (0..ne).map(|e| 1e-4 * (e as f64) * kf).collect();
            plastic_strain[0] = f64::MIN_POSITIVE / 8.0; // subnormal
            let n_contacts = (k % 3) as usize; // 0, 1, 2 rows
            let contacts = (0..3 * n_contacts).map(|i| i as f64 + 0.25).collect();
            SampleFrame {
                time: 0.5 * kf,
                step: 100 * k,
                stage: u32::from(k >= 2),
                stage_name: if k >= 2 {
                    "load".into()
                } else {
                    "gravity".into()
                },
                position,
                displacement,
                velocity,
                stress,
                group: (0..nn as u32).map(|i| i / 4 + k as u32).collect(),
                separated: (0..nn)
                    .map(|i| u8::from((i + k as usize).is_multiple_of(2)))
                    .collect(),
                plastic_strain,
                contacts,
                attrs: vec![
                    ("n_contacts", AttrScalar::U64(n_contacts as u64)),
                    ("energy", AttrScalar::F64(-1.5 * kf)),
                    ("note", AttrScalar::Str(format!("frame {k}"))),
                ],
            }
        }

        pub(crate) fn fields(&self) -> Vec<Field<'_>> {
            vec![
                Field::node("position", 2, FieldValues::F64(&self.position)),
                Field::node("displacement", 2, FieldValues::F64(&self.displacement)),
                Field::node("velocity", 2, FieldValues::F64(&self.velocity)),
                Field::cell("stress", 4, FieldValues::F64(&self.stress)),
                Field::node("group", 1, FieldValues::U32(&self.group)),
                Field::node("separated", 1, FieldValues::U8(&self.separated)),
                Field::cell("plastic_strain", 1, FieldValues::F64(&self.plastic_strain)),
                Field::other("contacts", 3, FieldValues::F64(&self.contacts)),
            ]
        }

        pub(crate) fn data<'a>(&'a self, fields: &'a [Field<'a>]) -> FrameData<'a> {
            FrameData {
                time: self.time,
                step: self.step,
                stage: self.stage,
                stage_name: &self.stage_name,
                fields,
                attrs: &self.attrs,
            }
        }
    }
}
