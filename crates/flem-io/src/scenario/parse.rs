//! TOML text to the raw tables of [`schema`](super::schema), with readable errors.

use serde::Deserialize;
use toml::de::{DeTable, DeValue, Deserializer, ValueDeserializer};
use toml::Spanned;

use super::error::{ScenarioError, Src};
use super::schema::{ElasticTable, File, MaterialTable, MohrCoulombTable, MATERIAL_MODELS};
use super::suggest::{did_you_mean, list};

/// Top-level keys (for the "key written after a table header" hint).
const TOP_LEVEL_KEYS: &[&str] = &["title", "gravity"];

/// Parses the text into the raw tables.
pub(crate) fn parse_file(src: &Src<'_>) -> Result<File, ScenarioError> {
    let mut root = DeTable::parse(src.text).map_err(|e| toml_error(src, e))?;
    let materials = root.get_mut().remove("material");
    let mut file = File::deserialize(Deserializer::from(root)).map_err(|e| toml_error(src, e))?;
    if let Some(materials) = materials {
        file.material = parse_materials(src, materials)?;
    }
    Ok(file)
}

/// `[[material]]` tables: dispatch on `model`, then read the model's own table.
fn parse_materials(
    src: &Src<'_>,
    value: Spanned<DeValue<'_>>,
) -> Result<Vec<Spanned<MaterialTable>>, ScenarioError> {
    let not_tables = |span| {
        src.error(span, "`material` must be an array of tables")
            .with_help("write each material as its own [[material]] section")
    };
    let span = value.span();
    let DeValue::Array(items) = value.into_inner() else {
        return Err(not_tables(span));
    };
    let mut out = Vec::with_capacity(items.len());
    for item in items.iter() {
        let span = item.span();
        let DeValue::Table(table) = item.get_ref() else {
            return Err(not_tables(span));
        };
        let context = src.at(&span).context;
        let expected = list(MATERIAL_MODELS.iter().copied(), usize::MAX);
        let Some(model) = table.get("model") else {
            return Err(src
                .error(span, format!("missing key `model` in {context}"))
                .with_help(format!("add model = \"elastic\" (models: {expected})")));
        };
        let Some(name) = model.get_ref().as_str() else {
            return Err(src.error(
                model.span(),
                format!(
                    "wrong type for `model` in {context}: found {}, expected a string",
                    model.get_ref().type_str()
                ),
            ));
        };
        let material = match name {
            "elastic" => ElasticTable::deserialize(ValueDeserializer::from(item.clone()))
                .map(|t| MaterialTable::Elastic(Box::new(t)))
                .map_err(|e| plastic_key_hint(toml_error(src, e))),
            "mohr-coulomb" => MohrCoulombTable::deserialize(ValueDeserializer::from(item.clone()))
                .map(|t| MaterialTable::MohrCoulomb(Box::new(t)))
                .map_err(|e| toml_error(src, e)),
            other => {
                let err = src.error(
                    model.span(),
                    format!(
                        "unknown material model `{other}` for `model` in {context} \
                         (expected one of: {expected})"
                    ),
                );
                return Err(match did_you_mean(other, MATERIAL_MODELS.iter().copied()) {
                    Some(help) => err.with_help(help),
                    None => err,
                });
            }
        }?;
        out.push(Spanned::new(span, material));
    }
    Ok(out)
}

/// Keys of `model = "mohr-coulomb"` that `"elastic"` does not have.
const PLASTIC_KEYS: &[&str] = &[
    "cohesion",
    "friction",
    "dilation",
    "tension",
    "softening",
    "separation",
];

/// For an unknown plasticity key in an elastic material: say which model has it.
fn plastic_key_hint(err: ScenarioError) -> ScenarioError {
    let key = err
        .message
        .strip_prefix("unknown key `")
        .and_then(|rest| rest.split_once('`'))
        .map(|(key, _)| key.to_string());
    match key {
        Some(key) if PLASTIC_KEYS.contains(&key.as_str()) => err.with_help(format!(
            "`{key}` is a key of model = \"mohr-coulomb\"; an \"elastic\" material has only \
             name, model, density, young and poisson"
        )),
        _ => err,
    }
}

/// Turns a TOML / serde error into a located, readable one.
pub(crate) fn toml_error(src: &Src<'_>, err: toml::de::Error) -> ScenarioError {
    let span = err.span();
    let loc = span.as_ref().map(|s| src.at(s)).unwrap_or_default();
    let raw = err.message().trim().replace('\n', "; ");
    let raw = raw
        .strip_suffix(", expected nothing")
        .unwrap_or(&raw)
        .to_string();
    let ctx = if loc.context.is_empty() {
        "the file".to_string()
    } else {
        loc.context.clone()
    };
    let leaf = if loc.leaf.is_empty() {
        loc.key.clone()
    } else {
        loc.leaf.clone()
    };
    let mut help = None;
    let message = if let Some(rest) = raw.strip_prefix("unknown field ") {
        let (key, expected) = split_expected(rest);
        let key = unquote(&key);
        help = did_you_mean(&key, expected.iter().map(String::as_str));
        if TOP_LEVEL_KEYS.contains(&key.as_str()) && loc.context != "the top-level table" {
            help = Some(format!(
                "`{key}` is a top-level key, but in TOML every key after a [table] header \
                 belongs to that table: move it above the first [table] header"
            ));
        }
        format!(
            "unknown key `{key}` in {ctx} (expected one of: {})",
            expected.join(", ")
        )
    } else if let Some(rest) = raw.strip_prefix("missing field ") {
        let key = unquote(rest);
        help = Some(match key.as_str() {
            "mesh" => "add a [mesh] table with at least one [[mesh.region]]".to_string(),
            _ => format!("add `{key} = ...` to {ctx}"),
        });
        format!("missing key `{key}` in {ctx}")
    } else if let Some(rest) = raw.strip_prefix("unknown variant ") {
        let (value, expected) = split_expected(rest);
        help = did_you_mean(&unquote(&value), expected.iter().map(String::as_str));
        format!(
            "invalid value {value} for `{leaf}` in {ctx} (expected one of: {})",
            expected
                .iter()
                .map(|e| format!("\"{e}\""))
                .collect::<Vec<_>>()
                .join(", ")
        )
    } else if let Some(rest) = raw.strip_prefix("invalid type: ") {
        let (found, expected) = rest.split_once(", expected ").unwrap_or((rest, "?"));
        format!(
            "wrong type for `{leaf}` in {ctx}: found {}, expected {}",
            humanize_found(found),
            humanize_expected(expected)
        )
    } else if let Some(rest) = raw.strip_prefix("invalid value: ") {
        let (found, expected) = rest.split_once(", expected ").unwrap_or((rest, "?"));
        format!(
            "invalid value for `{leaf}` in {ctx}: found {}, expected {}",
            humanize_found(found),
            humanize_expected(expected)
        )
    } else if let Some(rest) = raw.strip_prefix("invalid length ") {
        let (found, expected) = rest.split_once(", expected ").unwrap_or((rest, "?"));
        format!(
            "wrong number of entries for `{leaf}` in {ctx}: found {found}, expected {}",
            humanize_expected(expected)
        )
    } else if loc.key.is_empty() {
        format!("TOML syntax error: {raw}")
    } else {
        format!("`{leaf}` in {ctx}: {raw}")
    };
    let err = src.error_with_key(span, loc.key, message);
    match help {
        Some(h) => err.with_help(h),
        None => err,
    }
}

/// Splits "`x`, expected one of `a`, `b`" into the quoted head and the names a, b.
fn split_expected(rest: &str) -> (String, Vec<String>) {
    let (head, tail) = rest.split_once(", ").unwrap_or((rest, ""));
    let tail = tail
        .strip_prefix("expected one of ")
        .or_else(|| tail.strip_prefix("expected "))
        .unwrap_or("");
    let expected = if tail.starts_with("there are no") {
        Vec::new()
    } else {
        tail.replace(" or ", ", ")
            .split(", ")
            .map(unquote)
            .filter(|s| !s.is_empty())
            .collect()
    };
    (head.to_string(), expected)
}

fn unquote(s: &str) -> String {
    s.trim().trim_matches('`').to_string()
}

/// serde's description of a found value, in TOML words.
fn humanize_found(found: &str) -> String {
    match found {
        "map" => "a table".into(),
        "sequence" => "an array".into(),
        f => f.replace("floating point", "number"),
    }
}

/// serde's description of an expected type, in TOML words.
fn humanize_expected(expected: &str) -> String {
    match expected {
        "f64" | "f32" => "a number".into(),
        "u8" | "u16" | "u32" | "u64" | "usize" => "a non-negative integer".into(),
        "i8" | "i16" | "i32" | "i64" | "isize" => "an integer".into(),
        "a boolean" => "true or false".into(),
        "a sequence" => "an array".into(),
        e if e.starts_with("struct ") => "a table".into(),
        e if e.starts_with("variant identifier") => "a string".into(),
        e => e.to_string(),
    }
}
