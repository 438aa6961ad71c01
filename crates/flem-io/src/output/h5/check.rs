//! Checks of the caller's mesh and frame arrays before anything is written.

use std::collections::BTreeSet;

use crate::output::names::valid_name;
use crate::output::{Center, Field, MeshData};

/// Checks names, uniqueness and sizes of `fields` (Node: n_element_nodes
/// rows, Cell: n_elements rows, Other: a whole number of rows).
pub(super) fn check_fields(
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
pub(super) fn check_mesh(mesh: &MeshData<'_>) -> Result<(usize, usize), String> {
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
