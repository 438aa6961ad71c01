//! The plain types the writer, the reader and the XDMF index exchange with
//! their callers: borrowed inputs ([`MeshData`], [`FrameData`], [`Field`]) and
//! owned arrays read back ([`Mesh`], [`Frame`], [`FieldArray`]).

use std::collections::BTreeMap;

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
