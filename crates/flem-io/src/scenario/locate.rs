//! Maps a byte offset of a scenario text to the key it belongs to.

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// Where an offset lies in the document.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Location {
    /// Full dotted path, e.g. `material[0].young` or `curve[1].points[2][0]`.
    pub key: String,
    /// The innermost key with the indices after it, e.g. `young` or `points[2][0]`;
    /// empty when the offset is on a table header.
    pub leaf: String,
    /// The table it belongs to, for messages: `[time]`, `[[material]] "soil"`,
    /// `[[boundary]] #2`, or `the top-level table`.
    pub context: String,
}

#[derive(Debug, Clone)]
enum Seg {
    Key(String),
    Index(usize),
}

/// Locates byte offset `pos` in `text` (an empty [`Location`] if `text` does not parse).
pub(crate) fn locate(text: &str, pos: usize) -> Location {
    let Ok(root) = DeTable::parse(text) else {
        return Location::default();
    };
    let mut path = Vec::new();
    let on_key = search_table(root.get_ref(), pos, &mut path) == Some(Hit::Key);
    describe(root.get_ref(), &path, on_key)
}

fn contains(span: &std::ops::Range<usize>, pos: usize) -> bool {
    span.contains(&pos) || (span.is_empty() && span.start == pos)
}

/// What the offset was found on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Hit {
    /// A key (e.g. an unknown key).
    Key,
    /// A value or a table header.
    Value,
}

fn search_table(t: &DeTable<'_>, pos: usize, path: &mut Vec<Seg>) -> Option<Hit> {
    for (k, v) in t.iter() {
        path.push(Seg::Key(k.get_ref().to_string()));
        if contains(&k.span(), pos) {
            return Some(Hit::Key);
        }
        if let Some(hit) = search_value(v, pos, path) {
            return Some(hit);
        }
        path.pop();
    }
    None
}

fn search_value(v: &Spanned<DeValue<'_>>, pos: usize, path: &mut Vec<Seg>) -> Option<Hit> {
    match v.get_ref() {
        DeValue::Table(t) => {
            if let Some(hit) = search_table(t, pos, path) {
                return Some(hit);
            }
        }
        DeValue::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                if let Some(hit) = search_value(e, pos, path) {
                    return Some(hit);
                }
                path.pop();
            }
        }
        _ => {}
    }
    contains(&v.span(), pos).then_some(Hit::Value)
}

/// Key path and context of `path`; with `on_key` the context is the table holding the
/// last key, even when that key names a table.
fn describe(root: &DeTable<'_>, path: &[Seg], on_key: bool) -> Location {
    let mut key = String::new();
    let mut leaf = String::new();
    let mut table_keys: Vec<String> = Vec::new();
    let mut context = "the top-level table".to_string();
    let mut table: Option<&DeTable<'_>> = Some(root);
    let mut array: Option<&[Spanned<DeValue<'_>>]> = None;
    for (depth, seg) in path.iter().enumerate() {
        let last_key = on_key && depth + 1 == path.len();
        let node = match seg {
            Seg::Key(k) => {
                if !key.is_empty() {
                    key.push('.');
                }
                key.push_str(k);
                leaf = k.clone();
                table_keys.push(k.clone());
                table.and_then(|t| t.get(k.as_str()))
            }
            Seg::Index(i) => {
                key.push_str(&format!("[{i}]"));
                leaf.push_str(&format!("[{i}]"));
                array.and_then(|a| a.get(*i))
            }
        };
        table = None;
        array = None;
        match node.map(|n| n.get_ref()) {
            Some(DeValue::Table(_)) if last_key => {}
            Some(DeValue::Table(t)) => {
                table = Some(t);
                leaf.clear();
                let header = table_keys.join(".");
                context = match seg {
                    Seg::Index(i) => {
                        let name = t.get("name").and_then(|n| n.get_ref().as_str());
                        match name {
                            Some(name) => format!("[[{header}]] \"{name}\""),
                            None => format!("[[{header}]] #{}", i + 1),
                        }
                    }
                    Seg::Key(_) => format!("[{header}]"),
                };
            }
            Some(DeValue::Array(a)) => array = Some(&a[..]),
            _ => {}
        }
    }
    Location { key, leaf, context }
}
