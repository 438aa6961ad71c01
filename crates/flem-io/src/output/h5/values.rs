//! Conversions between the output module's value types and `hdf5-pure`'s.

use hdf5_pure::{AttrValue, DatasetBuilder};

use crate::output::{ArrayData, AttrScalar, Field, FieldValues};

/// Configures a contiguous dataset for `field`: values, shape, `center`.
pub(super) fn field_dataset(b: &mut DatasetBuilder, field: &Field<'_>) {
    put_values(b, field.values);
    let rows = (field.values.len() / field.components.max(1)) as u64;
    if field.components == 1 {
        b.with_shape(&[rows]);
    } else {
        b.with_shape(&[rows, field.components as u64]);
    }
    b.set_attr("center", AttrValue::String(field.center.as_str().into()));
}

pub(super) fn put_values(b: &mut DatasetBuilder, values: FieldValues<'_>) {
    match values {
        FieldValues::F64(v) => b.with_f64_data(v),
        FieldValues::U32(v) => b.with_u32_data(v),
        FieldValues::U8(v) => b.with_u8_data(v),
        FieldValues::I64(v) => b.with_i64_data(v),
    };
}

pub(super) fn extend(buffer: &mut ArrayData, values: FieldValues<'_>) {
    match (buffer, values) {
        (ArrayData::F64(b), FieldValues::F64(v)) => b.extend_from_slice(v),
        (ArrayData::U32(b), FieldValues::U32(v)) => b.extend_from_slice(v),
        (ArrayData::U8(b), FieldValues::U8(v)) => b.extend_from_slice(v),
        (ArrayData::I64(b), FieldValues::I64(v)) => b.extend_from_slice(v),
        // The caller checked the types.
        _ => {}
    }
}

pub(super) fn attr_value(value: &AttrScalar) -> AttrValue {
    match value {
        AttrScalar::F64(v) => AttrValue::F64(*v),
        AttrScalar::I64(v) => AttrValue::I64(*v),
        AttrScalar::U64(v) => AttrValue::U64(*v),
        AttrScalar::Str(s) => AttrValue::String(s.clone()),
    }
}

pub(super) fn attr_scalar(value: &AttrValue) -> Option<AttrScalar> {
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
