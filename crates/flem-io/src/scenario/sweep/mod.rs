//! `[sweep]`: a parameter study over one scenario file, and its cases.
//!
//! ```toml
//! [sweep]
//! mode = "product"                  # "product" (default): every combination; "zip": i-th with i-th
//! folder = "slope.sweep"            # optional: where the cases go (default <scenario stem>.sweep)
//!
//! [[sweep.parameter]]
//! key = "material.soil.cohesion"    # dotted path of a key written in the scenario
//! values = [5.0e3, 1.0e4, 2.0e4]
//!
//! [[sweep.parameter]]
//! key = "material.soil.friction"
//! values = [25.0, 30.0]
//! ```
//!
//! [`Sweep::from_str`] reads the table and checks every key against the scenario (the
//! key must be written there, so that a misspelt path is an error, not a new key);
//! [`Sweep::case_text`] is the scenario text of one case: the values put in with
//! `toml_edit` (comments and layout kept), the `[sweep]` table removed, `[output] file`
//! pointing into the case's folder and a relative `[mesh] file` still finding its mesh;
//! [`Sweep::case_scenario`] validates that text like any scenario, with errors that name
//! the case and its values. Key paths are those of the `schema` section "Sweeps".

mod edit;
#[cfg(test)]
mod tests;

use std::ops::Range;
use std::path::{Component, Path, PathBuf};

use toml_edit::{Document, DocumentMut, Item, Table, Value};

use super::error::{ScenarioError, Src};
use super::Scenario;

/// How the parameters' value lists combine into cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepMode {
    /// Every combination; the first parameter varies slowest (nested loops in the order
    /// written).
    Product,
    /// Case i takes the i-th value of every list (all lists of one length).
    Zip,
}

/// One swept key and its values.
#[derive(Debug, Clone)]
pub struct SweepParameter {
    /// Dotted key path, as written in `key`.
    pub key: String,
    values: Vec<Value>,
}

impl SweepParameter {
    /// Number of values.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether there are no values (never, once read).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

/// A parameter's value in one case.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseValue {
    /// Dotted key path.
    pub key: String,
    /// The value as written in the sweep (TOML text).
    pub text: String,
    /// The value.
    pub value: toml::Value,
}

/// One case of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCase {
    /// 0-based index (`--case N`, `SLURM_ARRAY_TASK_ID`).
    pub index: usize,
    /// The values of the case, in the order of the parameters.
    pub values: Vec<CaseValue>,
    /// The case's folder (scenario, output, summary, log).
    pub folder: PathBuf,
}

impl SweepCase {
    /// `key = value, key = value`.
    pub fn describe(&self) -> String {
        self.values
            .iter()
            .map(|v| format!("{} = {}", v.key, v.text))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A scenario's `[sweep]`, with the scenario document the cases are made from.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The scenario file, as given.
    pub file: PathBuf,
    /// How the values combine.
    pub mode: SweepMode,
    /// The swept keys, in the order written.
    pub parameters: Vec<SweepParameter>,
    /// Folder of the cases (`folder`, relative to the scenario's folder; default
    /// `<scenario stem>.sweep`).
    pub folder: PathBuf,
    /// `folder` as written (relative or absolute), to point back at the scenario's
    /// folder from a case.
    folder_written: PathBuf,
    /// The scenario without its `[sweep]` table.
    doc: DocumentMut,
    /// Number of cases.
    count: usize,
}

/// File name of a case's resolved scenario inside its folder.
pub const CASE_SCENARIO: &str = "scenario.toml";

const SWEEP_KEYS: &[&str] = &["mode", "folder", "parameter"];
const PARAMETER_KEYS: &[&str] = &["key", "values"];

impl Sweep {
    /// Reads the `[sweep]` of the scenario file at `path`; `None` when it has none.
    ///
    /// # Errors
    /// The file cannot be read, or any [`Sweep::from_str`] error.
    pub fn from_path(path: &Path) -> Result<Option<Sweep>, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::unlocated(path, format!("cannot read the scenario file: {e}"))
        })?;
        Sweep::from_str(&text, path)
    }

    /// Reads the `[sweep]` of scenario text; `None` when it has none, or when the text is
    /// not TOML (the scenario's own parse reports that).
    ///
    /// # Errors
    /// A located error for unknown keys, a bad `mode`, missing or empty `values`, zipped
    /// lists of unequal lengths, and a `key` that is not written in the scenario.
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(text: &str, path: &Path) -> Result<Option<Sweep>, ScenarioError> {
        let Ok(parsed) = Document::parse(text) else {
            return Ok(None);
        };
        let src = Src::new(path, text);
        let Some((sweep_key, sweep)) = parsed.as_table().get_key_value("sweep") else {
            return Ok(None);
        };
        let at = |span: Option<Range<usize>>| span.or(sweep_key.span()).unwrap_or(0..0);
        let Some(table) = sweep.as_table() else {
            return Err(src
                .error(at(sweep.span()), "`sweep` must be a table")
                .with_help("write it as a [sweep] section with [[sweep.parameter]] tables"));
        };
        check_keys(&src, table, SWEEP_KEYS, "[sweep]", &at)?;
        let mode = read_mode(&src, table, &at)?;
        let stem = path
            .file_stem()
            .map_or("scenario".into(), |s| s.to_string_lossy().into_owned());
        let folder_written = match table.get("folder") {
            None => PathBuf::from(format!("{stem}.sweep")),
            Some(item) => match item.as_str() {
                Some(s) if !s.is_empty() => PathBuf::from(s),
                _ => {
                    return Err(src.error(
                        at(item.span()),
                        "invalid `folder` in [sweep]: expected a non-empty string (a path)",
                    ))
                }
            },
        };
        let base = path.parent().unwrap_or(Path::new(""));
        let folder = base.join(&folder_written);

        let mut doc = parsed.clone().into_mut();
        doc.remove("sweep");
        let parameters = read_parameters(&src, table, &mut doc, &at)?;
        let count = case_count(&src, table, mode, &parameters, &at)?;
        Ok(Some(Sweep {
            file: path.to_path_buf(),
            mode,
            parameters,
            folder,
            folder_written,
            doc,
            count,
        }))
    }

    /// Number of cases.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether there are no cases (never, once read).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Every case, in index order.
    pub fn cases(&self) -> Vec<SweepCase> {
        (0..self.count).filter_map(|i| self.case(i)).collect()
    }

    /// Case `index`, or `None` past the last.
    pub fn case(&self, index: usize) -> Option<SweepCase> {
        if index >= self.count {
            return None;
        }
        let values = self
            .value_indices(index)
            .into_iter()
            .zip(&self.parameters)
            .map(|(k, p)| {
                let v = &p.values[k];
                let text = v.to_string().trim().to_string();
                CaseValue {
                    key: p.key.clone(),
                    value: plain_value(&text),
                    text,
                }
            })
            .collect();
        Some(SweepCase {
            index,
            values,
            folder: self.case_folder(index),
        })
    }

    /// For case `index`, the index into each parameter's values.
    fn value_indices(&self, index: usize) -> Vec<usize> {
        match self.mode {
            SweepMode::Zip => vec![index; self.parameters.len()],
            SweepMode::Product => {
                // Mixed radix with the last parameter as the fastest digit.
                let mut rest = index;
                let mut out = vec![0; self.parameters.len()];
                for (slot, p) in out.iter_mut().zip(&self.parameters).rev() {
                    *slot = rest % p.len();
                    rest /= p.len();
                }
                out
            }
        }
    }

    /// Folder of case `index`: `<folder>/case-0003` (at least 4 digits, all cases the
    /// same width so that they sort).
    pub fn case_folder(&self, index: usize) -> PathBuf {
        let width = self.count.saturating_sub(1).to_string().len().max(4);
        self.folder.join(format!("case-{index:0width$}"))
    }

    /// Path of the resolved scenario of case `index`.
    pub fn case_scenario_path(&self, index: usize) -> PathBuf {
        self.case_folder(index).join(CASE_SCENARIO)
    }

    /// The scenario text of case `index` (a panic past the last case): the values put
    /// in, no `[sweep]`, the output in the case's folder, a header comment saying what
    /// the case is.
    pub fn case_text(&self, index: usize) -> String {
        let case = self.case(index).expect("case index below the count");
        let mut doc = self.doc.clone();
        for (k, p) in self.value_indices(index).into_iter().zip(&self.parameters) {
            let slot = edit::value_at(&mut doc, &p.key).expect("checked when read");
            edit::replace(slot, &p.values[k]);
        }
        self.point_output_here(&mut doc);
        self.keep_mesh_file(&mut doc);
        let mut out = format!(
            "# flem sweep: case {index} of {} ({}) of {}\n",
            self.count,
            match self.mode {
                SweepMode::Product => "product",
                SweepMode::Zip => "zip",
            },
            self.file.display()
        );
        for v in &case.values {
            out.push_str(&format!("#   {} = {}\n", v.key, v.text));
        }
        out.push_str(
            "# Written by `flem run --case`: change the sweep in the scenario, not here.\n\n",
        );
        out.push_str(doc.to_string().trim_start());
        out
    }

    /// The checked scenario of case `index` and its text.
    ///
    /// # Errors
    /// The scenario's error for the case's text (file: the case's `scenario.toml`),
    /// its message starting with `sweep case N (key = value, ...)`.
    pub fn case_scenario(&self, index: usize) -> Result<(String, Scenario), ScenarioError> {
        let case = self.case(index).ok_or_else(|| {
            ScenarioError::unlocated(
                &self.file,
                format!(
                    "there is no sweep case {index}: the sweep has {} cases (0 to {})",
                    self.count,
                    self.count.saturating_sub(1)
                ),
            )
        })?;
        let text = self.case_text(index);
        match Scenario::from_str(&text, &self.case_scenario_path(index)) {
            Ok(s) => Ok((text, s)),
            Err(mut e) => {
                e.message = format!("sweep case {index} ({}): {}", case.describe(), e.message);
                Err(e)
            }
        }
    }

    /// `[output] file = "<scenario stem>.h5"`, beside the case's scenario: every case
    /// writes into its own folder, whatever the scenario says.
    fn point_output_here(&self, doc: &mut DocumentMut) {
        let stem = self
            .file
            .file_stem()
            .map_or("scenario".into(), |s| s.to_string_lossy().into_owned());
        let file = Value::from(format!("{stem}.h5"));
        if !doc.contains_key("output") {
            doc.insert("output", Item::Table(Table::new()));
        }
        let Some(output) = doc["output"].as_table_like_mut() else {
            return; // not a table: the case's validation reports it
        };
        match output.get_mut("file") {
            Some(Item::Value(old)) => edit::replace(old, &file),
            _ => {
                output.insert("file", Item::Value(file));
            }
        }
    }

    /// A relative `[mesh] file` is relative to the scenario's folder: from the case's
    /// folder it is `../../mesh.msh` (or an absolute path where the folder of the cases
    /// is not below the scenario's).
    fn keep_mesh_file(&self, doc: &mut DocumentMut) {
        let Some(Item::Value(old)) = doc
            .get_mut("mesh")
            .and_then(|m| m.as_table_like_mut())
            .and_then(|m| m.get_mut("file"))
        else {
            return;
        };
        let Some(written) = old.as_str().map(PathBuf::from) else {
            return;
        };
        if written.is_absolute() {
            return;
        }
        let below = self
            .folder_written
            .components()
            .all(|c| matches!(c, Component::Normal(_)));
        let new = if below {
            let depth = self.folder_written.components().count() + 1;
            let mut p = PathBuf::new();
            for _ in 0..depth {
                p.push("..");
            }
            p.join(&written)
        } else {
            let base = self.file.parent().unwrap_or(Path::new(""));
            std::path::absolute(base.join(&written)).unwrap_or(base.join(&written))
        };
        edit::replace(old, &Value::from(new.to_string_lossy().replace('\\', "/")));
    }
}

/// Unknown keys of a sweep table are errors naming the allowed ones.
fn check_keys(
    src: &Src<'_>,
    table: &Table,
    allowed: &[&str],
    context: &str,
    at: &dyn Fn(Option<Range<usize>>) -> Range<usize>,
) -> Result<(), ScenarioError> {
    for (key, _) in table.iter() {
        if !allowed.contains(&key) {
            let span = table.key(key).and_then(|k| k.span());
            let err = src.error(
                at(span),
                format!(
                    "unknown key `{key}` in {context} (expected one of: {})",
                    allowed.join(", ")
                ),
            );
            return Err(
                match super::suggest::did_you_mean(key, allowed.iter().copied()) {
                    Some(help) => err.with_help(help),
                    None => err,
                },
            );
        }
    }
    Ok(())
}

fn read_mode(
    src: &Src<'_>,
    table: &Table,
    at: &dyn Fn(Option<Range<usize>>) -> Range<usize>,
) -> Result<SweepMode, ScenarioError> {
    let Some(item) = table.get("mode") else {
        return Ok(SweepMode::Product);
    };
    match item.as_str() {
        Some("product") => Ok(SweepMode::Product),
        Some("zip") => Ok(SweepMode::Zip),
        other => {
            let found = other.map_or("a value that is not a string".to_string(), |s| {
                format!("\"{s}\"")
            });
            Err(src
                .error(
                    at(item.span()),
                    format!(
                        "invalid value {found} for `mode` in [sweep] (expected one of: \
                         \"product\", \"zip\")"
                    ),
                )
                .with_help(
                    "\"product\" runs every combination of the values, \"zip\" the i-th \
                     value of every parameter together",
                ))
        }
    }
}

fn read_parameters(
    src: &Src<'_>,
    table: &Table,
    doc: &mut DocumentMut,
    at: &dyn Fn(Option<Range<usize>>) -> Range<usize>,
) -> Result<Vec<SweepParameter>, ScenarioError> {
    let help = "add a [[sweep.parameter]] with key = \"material.NAME.KEY\" and values = [...]";
    let Some(item) = table.get("parameter") else {
        return Err(src
            .error(at(table.span()), "missing [[sweep.parameter]] in [sweep]")
            .with_help(help));
    };
    let Some(tables) = item.as_array_of_tables() else {
        return Err(src
            .error(
                at(item.span()),
                "`parameter` in [sweep] must be an array of tables",
            )
            .with_help(help));
    };
    let mut out: Vec<SweepParameter> = Vec::new();
    for (i, t) in tables.iter().enumerate() {
        let context = format!("[[sweep.parameter]] #{}", i + 1);
        let here = |span: Option<Range<usize>>| at(span.or(t.span()));
        check_keys(src, t, PARAMETER_KEYS, &context, &here)?;
        let Some(key_item) = t.get("key") else {
            return Err(src
                .error(here(None), format!("missing key `key` in {context}"))
                .with_help("add key = \"material.NAME.KEY\" (a dotted path of the scenario)"));
        };
        let key_span = here(key_item.span());
        let Some(key) = key_item.as_str() else {
            return Err(src.error(
                key_span,
                format!("wrong type for `key` in {context}: expected a string"),
            ));
        };
        if key == "sweep" || key.starts_with("sweep.") {
            return Err(src.error(
                key_span,
                format!("`key` in {context} cannot sweep the [sweep] table"),
            ));
        }
        if out.iter().any(|p| p.key == key) {
            return Err(src.error(
                key_span,
                format!("`{key}` is swept twice ({context} repeats an earlier parameter)"),
            ));
        }
        if let Err(why) = edit::value_at(doc, key) {
            return Err(src
                .error(
                    key_span,
                    format!("sweep key `{key}` in {context} is not in the scenario: {why}"),
                )
                .with_help(
                    "a swept key must be written in the scenario (write it with its default \
                     value); [[material]], [[stage]] and the other arrays of tables take a \
                     `name` or a 0-based index, e.g. material.soil.cohesion, boundary.2.fix",
                ));
        }
        let Some(values_item) = t.get("values") else {
            return Err(src
                .error(here(None), format!("missing key `values` in {context}"))
                .with_help("add values = [...] (the values the key takes)"));
        };
        let values_span = here(values_item.span());
        let Some(array) = values_item.as_array() else {
            return Err(src.error(
                values_span,
                format!("wrong type for `values` in {context}: expected an array"),
            ));
        };
        if array.is_empty() {
            return Err(src.error(values_span, format!("`values` in {context} is empty")));
        }
        let values = array
            .iter()
            .map(|v| {
                // Re-read from the text as written: a value of the parsed document
                // refers to the source for its text and would print in a default form.
                let written = v
                    .span()
                    .and_then(|span| src.text.get(span))
                    .and_then(|t| t.parse::<Value>().ok());
                let mut v = written.unwrap_or_else(|| v.clone());
                v.decor_mut().clear();
                if let Value::Array(a) = &mut v {
                    a.fmt();
                }
                v
            })
            .collect();
        out.push(SweepParameter {
            key: key.to_string(),
            values,
        });
    }
    if out.is_empty() {
        return Err(src
            .error(at(item.span()), "[sweep] has no [[sweep.parameter]]")
            .with_help(help));
    }
    Ok(out)
}

fn case_count(
    src: &Src<'_>,
    table: &Table,
    mode: SweepMode,
    parameters: &[SweepParameter],
    at: &dyn Fn(Option<Range<usize>>) -> Range<usize>,
) -> Result<usize, ScenarioError> {
    match mode {
        SweepMode::Product => Ok(parameters.iter().map(SweepParameter::len).product()),
        SweepMode::Zip => {
            let n = parameters[0].len();
            let tables = table
                .get("parameter")
                .and_then(Item::as_array_of_tables)
                .expect("read before");
            for (i, p) in parameters.iter().enumerate().skip(1) {
                if p.len() != n {
                    let span = tables
                        .get(i)
                        .and_then(|t| t.get("values"))
                        .and_then(Item::span);
                    return Err(src
                        .error(
                            at(span),
                            format!(
                                "mode = \"zip\" needs value lists of one length: `{}` has {} \
                                 values, `{}` has {n}",
                                p.key,
                                p.len(),
                                parameters[0].key
                            ),
                        )
                        .with_help(
                            "give every parameter as many values, or use mode = \"product\"",
                        ));
                }
            }
            Ok(n)
        }
    }
}

/// The plain value of TOML value text (as written in the sweep, so it parses).
fn plain_value(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}
