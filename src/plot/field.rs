//! Per-element values to colour a frame with: a stored cell field, a component of one,
//! a quantity derived from the stress, or a node field averaged over each element's
//! four element nodes.

use flem::io::output::{Center, H5Reader, Mesh, XdmfField};
use flem::FlemError;

/// Names and colours of the `plastic_state` codes (0..=3).
pub(crate) const PLASTIC_STATES: [&str; 4] =
    ["elastic", "shear now", "tension now", "yielded in the past"];

/// What each element is coloured by.
pub(crate) enum ElementValues {
    /// A continuous quantity, one value per element.
    Scalar {
        /// One value per element.
        values: Vec<f64>,
        /// What the values are, with the unit, e.g. "max shear stress [Pa]".
        label: String,
    },
    /// `plastic_state` codes, one per element.
    Categorical {
        /// One code per element.
        codes: Vec<u8>,
        /// Name of each code.
        names: &'static [&'static str],
    },
}

/// Quantities computed from `stress` ([sxx, syy, sxy, szz]) when the frame holds no
/// field of that name.
const DERIVED: [(&str, &str); 3] = [
    ("shear", "max shear stress [Pa]"),
    ("mises", "von Mises stress [Pa]"),
    ("pressure", "mean pressure -(sxx+syy+szz)/3 [Pa]"),
];

const STRESS_COMPONENTS: [&str; 4] = ["xx", "yy", "xy", "zz"];

/// The values of `name` (or the default field) for frame `index`. The second value is
/// a note for the title when the default had to fall back.
pub(crate) fn element_values(
    reader: &H5Reader,
    index: u64,
    mesh: &Mesh,
    name: Option<&str>,
) -> Result<(ElementValues, Option<String>), FlemError> {
    let infos = reader.frame_field_info(index)?;
    let find = |n: &str| infos.iter().find(|f| f.name == n);
    let Some(name) = name else {
        // Default: the plastic state where anything has yielded, else the max shear.
        let mut note = None;
        if find("plastic_state").is_some_and(|f| f.center == Center::Cell) {
            let codes = plastic_codes(reader, index, mesh)?;
            if codes.iter().any(|&c| c != 0) {
                return Ok((
                    ElementValues::Categorical {
                        codes,
                        names: &PLASTIC_STATES,
                    },
                    None,
                ));
            }
            note = Some("no element has yielded".to_string());
        }
        return Ok((derived(reader, index, "shear")?, note));
    };

    let (base, component) = match name.split_once('.') {
        Some((b, c)) => (b, Some(c)),
        None => (name, None),
    };
    if base == "plastic_state" && component.is_none() && find(base).is_some() {
        let codes = plastic_codes(reader, index, mesh)?;
        return Ok((
            ElementValues::Categorical {
                codes,
                names: &PLASTIC_STATES,
            },
            None,
        ));
    }
    let Some(info) = find(base) else {
        if component.is_none() && DERIVED.iter().any(|(d, _)| *d == base) {
            return Ok((derived(reader, index, base)?, None));
        }
        return Err(unknown_field(reader, index, name, &infos));
    };
    if info.center == Center::Other {
        return Err(FlemError::Usage(format!(
            "field `{base}` of {} is a table, not per element or element node; choose one of: {}",
            reader.path().display(),
            field_choices(&infos)
        )));
    }
    let column = component_column(info, component).ok_or_else(|| {
        FlemError::Usage(format!(
            "field `{base}` has {} components; name one: {}",
            info.components,
            component_names(info).join(", ")
        ))
    })?;
    let array = reader.frame_field(index, base)?;
    let data = array.data.to_f64_vec();
    let k = info.components;
    let row_value = |row: usize| -> f64 {
        let r = &data[row * k..row * k + k];
        match column {
            Column::Index(c) => r[c],
            Column::Magnitude => r.iter().map(|v| v * v).sum::<f64>().sqrt(),
        }
    };
    let rows = data.len() / k.max(1);
    let values: Vec<f64> = match info.center {
        Center::Cell => (0..rows).map(row_value).collect(),
        _ => mesh
            .element_nodes
            .chunks_exact(4)
            .map(|en| en.iter().map(|&n| row_value(n as usize)).sum::<f64>() / 4.0)
            .collect(),
    };
    if values.len() != mesh.n_elements() {
        return Err(FlemError::Usage(format!(
            "field `{base}` of frame {index} in {} has {rows} rows, which fits neither the \
             {} elements nor the {} element nodes",
            reader.path().display(),
            mesh.n_elements(),
            mesh.n_element_nodes()
        )));
    }
    let mut label = match (component, column) {
        (None | Some("magnitude" | "mag"), Column::Magnitude) => format!("|{base}|"),
        (Some(c), _) => format!("{base}.{c}"),
        (None, _) => base.to_string(),
    };
    if info.center == Center::Node {
        label.push_str(" (element mean)");
    }
    let unit = unit_of(base);
    if !unit.is_empty() {
        label.push_str(&format!(" [{unit}]"));
    }
    Ok((ElementValues::Scalar { values, label }, None))
}

#[derive(Clone, Copy)]
enum Column {
    Index(usize),
    Magnitude,
}

fn component_column(info: &XdmfField, component: Option<&str>) -> Option<Column> {
    let k = info.components;
    match component {
        None if k == 1 => Some(Column::Index(0)),
        None if k == 2 => Some(Column::Magnitude),
        None => None,
        Some("magnitude" | "mag") if k == 2 || k == 3 => Some(Column::Magnitude),
        Some(c) => {
            if info.name == "stress" {
                if let Some(i) = STRESS_COMPONENTS.iter().position(|s| *s == c) {
                    return Some(Column::Index(i));
                }
            }
            if k == 2 || k == 3 {
                if let Some(i) = ["x", "y", "z"][..k].iter().position(|s| *s == c) {
                    return Some(Column::Index(i));
                }
            }
            c.parse::<usize>()
                .ok()
                .filter(|&i| i < k)
                .map(Column::Index)
        }
    }
}

fn component_names(info: &XdmfField) -> Vec<String> {
    let n = &info.name;
    let k = info.components;
    if k == 1 {
        return vec![n.clone()];
    }
    let mut out: Vec<String> = if n == "stress" && k == 4 {
        STRESS_COMPONENTS
            .iter()
            .map(|c| format!("{n}.{c}"))
            .collect()
    } else if k <= 3 {
        ["x", "y", "z"][..k]
            .iter()
            .map(|c| format!("{n}.{c}"))
            .collect()
    } else {
        (0..k).map(|i| format!("{n}.{i}")).collect()
    };
    if k <= 3 {
        out.push(format!("{n}.magnitude"));
    }
    out
}

/// Every name `--field` accepts for this frame.
fn field_choices(infos: &[XdmfField]) -> String {
    let mut names = Vec::new();
    for info in infos.iter().filter(|f| f.center != Center::Other) {
        names.extend(component_names(info));
    }
    if infos.iter().any(|f| f.name == "stress") {
        names.extend(DERIVED.iter().map(|(d, _)| d.to_string()));
    }
    names.join(", ")
}

fn unknown_field(reader: &H5Reader, index: u64, name: &str, infos: &[XdmfField]) -> FlemError {
    FlemError::Usage(format!(
        "frame {index} of {} has no field `{name}`; choose one of: {}",
        reader.path().display(),
        field_choices(infos)
    ))
}

fn unit_of(base: &str) -> &'static str {
    match base {
        "stress" => "Pa",
        "position" | "displacement" => "m",
        "velocity" => "m/s",
        _ => "",
    }
}

fn plastic_codes(reader: &H5Reader, index: u64, mesh: &Mesh) -> Result<Vec<u8>, FlemError> {
    let array = reader.frame_field(index, "plastic_state")?;
    let codes: Vec<u8> = array
        .data
        .to_f64_vec()
        .into_iter()
        .map(|v| {
            if (0.0..=255.0).contains(&v) {
                v as u8
            } else {
                255
            }
        })
        .collect();
    if codes.len() != mesh.n_elements() {
        return Err(FlemError::Usage(format!(
            "`plastic_state` of frame {index} in {} has {} values for {} elements",
            reader.path().display(),
            codes.len(),
            mesh.n_elements()
        )));
    }
    Ok(codes)
}

/// A quantity computed from the element stresses [sxx, syy, sxy, szz].
fn derived(reader: &H5Reader, index: u64, which: &str) -> Result<ElementValues, FlemError> {
    let stress = reader.frame_field(index, "stress")?;
    let Some(s) = stress.data.as_f64() else {
        return Err(FlemError::Usage(format!(
            "`stress` of frame {index} in {} is not f64",
            reader.path().display()
        )));
    };
    let f: fn(&[f64]) -> f64 = match which {
        "shear" => |s| (((s[0] - s[1]) / 2.0).powi(2) + s[2] * s[2]).sqrt(),
        "mises" => |s| {
            let (xx, yy, xy, zz) = (s[0], s[1], s[2], s[3]);
            (0.5 * ((xx - yy).powi(2) + (yy - zz).powi(2) + (zz - xx).powi(2)) + 3.0 * xy * xy)
                .sqrt()
        },
        _ => |s| -(s[0] + s[1] + s[3]) / 3.0,
    };
    let label = DERIVED
        .iter()
        .find(|(d, _)| *d == which)
        .map_or(which, |(_, l)| l)
        .to_string();
    Ok(ElementValues::Scalar {
        values: s.chunks_exact(4).map(f).collect(),
        label,
    })
}
