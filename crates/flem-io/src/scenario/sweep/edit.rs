//! Addressing a scenario key by its dotted sweep path and putting a value there.
//!
//! A path is a list of segments separated by `.`: a key of a table (`time.safety`); for
//! an array of tables (`[[material]]`, `[[stage]]`, `[[mesh.region]]`, ...) the `name`
//! of one of its tables or its 0-based index (`material.soil.cohesion`,
//! `boundary.2.velocity`); for an array value, the 0-based index of an entry
//! (`gravity.1`). The edit works on the `toml_edit` document so that the case's scenario
//! keeps the comments and layout of the original.

use toml_edit::{ArrayOfTables, DocumentMut, Item, Table, Value};

/// A place in the document while a path is followed.
enum Slot<'a> {
    Table(&'a mut Table),
    Tables(&'a mut ArrayOfTables),
    Value(&'a mut Value),
}

impl<'a> Slot<'a> {
    fn from_item(item: &'a mut Item) -> Option<Slot<'a>> {
        match item {
            Item::Table(t) => Some(Slot::Table(t)),
            Item::ArrayOfTables(a) => Some(Slot::Tables(a)),
            Item::Value(v) => Some(Slot::Value(v)),
            Item::None => None,
        }
    }
}

/// The value at `path` in `doc`, or why there is none (naming the segment that failed,
/// and what was there instead).
pub(super) fn value_at<'a>(doc: &'a mut DocumentMut, path: &str) -> Result<&'a mut Value, String> {
    let segments: Vec<&str> = path.split('.').collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err(format!(
            "`{path}` is not a key path (segments separated by single dots)"
        ));
    }
    let mut slot = Slot::Table(doc.as_table_mut());
    let mut walked = String::new();
    for seg in &segments {
        let here = if walked.is_empty() {
            "the top-level table".to_string()
        } else {
            format!("`{walked}`")
        };
        slot = step(slot, seg).map_err(|why| format!("{here} has no `{seg}`{why}"))?;
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(seg);
    }
    match slot {
        Slot::Value(v) if !v.is_inline_table() => Ok(v),
        _ => Err(format!(
            "`{path}` is a table, not a value: name one of its keys"
        )),
    }
}

/// One segment further, or the reason why not (appended to "X has no `seg`").
fn step<'a>(slot: Slot<'a>, seg: &str) -> Result<Slot<'a>, String> {
    match slot {
        Slot::Table(t) => {
            let keys = key_list(t.iter().map(|(k, _)| k));
            t.get_mut(seg)
                .and_then(Slot::from_item)
                .ok_or_else(|| format!(" (keys written there: {keys})"))
        }
        Slot::Tables(a) => {
            let names: Vec<Option<String>> = a.iter().map(table_name).collect();
            let i = pick(&names, seg)?;
            Ok(Slot::Table(a.get_mut(i).expect("index from the list")))
        }
        Slot::Value(Value::InlineTable(t)) => {
            let keys = key_list(t.iter().map(|(k, _)| k));
            t.get_mut(seg)
                .map(Slot::Value)
                .ok_or_else(|| format!(" (keys written there: {keys})"))
        }
        Slot::Value(Value::Array(a)) => {
            let names: Vec<Option<String>> = a
                .iter()
                .map(|v| {
                    v.as_inline_table()
                        .and_then(|t| t.get("name"))
                        .and_then(|n| n.as_str())
                        .map(str::to_string)
                })
                .collect();
            let i = pick(&names, seg)?;
            Ok(Slot::Value(a.get_mut(i).expect("index from the list")))
        }
        Slot::Value(_) => Err(": it is a plain value".to_string()),
    }
}

/// The `name` of a table of an array of tables.
fn table_name(t: &Table) -> Option<String> {
    t.get("name").and_then(Item::as_str).map(str::to_string)
}

/// The entry named `seg`, or the entry with index `seg`.
fn pick(names: &[Option<String>], seg: &str) -> Result<usize, String> {
    if let Some(i) = names.iter().position(|n| n.as_deref() == Some(seg)) {
        return Ok(i);
    }
    if let Ok(i) = seg.parse::<usize>() {
        if i < names.len() {
            return Ok(i);
        }
    }
    let n = names.len();
    let named: Vec<&str> = names.iter().flatten().map(String::as_str).collect();
    let named = if named.is_empty() {
        String::new()
    } else {
        format!("; names: {}", named.join(", "))
    };
    Err(format!(
        " (an array of {n} entries: give a name or an index from 0 to {}{named})",
        n.saturating_sub(1)
    ))
}

fn key_list<'k>(keys: impl Iterator<Item = &'k str>) -> String {
    let keys: Vec<&str> = keys.collect();
    if keys.is_empty() {
        "none".to_string()
    } else {
        keys.join(", ")
    }
}

/// Puts `new` in place of `old`, keeping the spaces and the comment around the old one.
pub(super) fn replace(old: &mut Value, new: &Value) {
    let decor = old.decor().clone();
    *old = new.clone();
    *old.decor_mut() = decor;
}
