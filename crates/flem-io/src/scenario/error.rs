//! [`ScenarioError`]: every problem with a scenario file, located by file, line and column.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use super::locate::{locate, Location};

/// An error in a scenario file (syntax, type, or meaning), or a failure to read it.
///
/// `Display` gives one compiler-style line, `file:line:column: message`, followed by a
/// `help:` line when there is a suggestion. `span` and `source` let a front end (miette)
/// draw the offending text.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The scenario file, as given to [`Scenario::from_path`](super::Scenario::from_path)
    /// or [`Scenario::from_str`](super::Scenario::from_str).
    pub file: PathBuf,
    /// 1-based line of the offending text; 0 when the error has no position (e.g. the
    /// file could not be read).
    pub line: usize,
    /// 1-based column (in characters) of the offending text; 0 without position.
    pub column: usize,
    /// Dotted path of the offending key, e.g. `material[0].young` (empty when unknown).
    pub key: String,
    /// What is wrong, naming the key and its table.
    pub message: String,
    /// How to fix it, when there is something useful to say.
    pub help: Option<String>,
    /// Byte range of the offending text in `source`.
    pub span: Option<Range<usize>>,
    /// The whole scenario text (empty when the file could not be read).
    pub source: String,
}

impl ScenarioError {
    /// An error without position (reading the file failed, ...).
    pub(crate) fn unlocated(file: &Path, message: String) -> Self {
        ScenarioError {
            file: file.to_path_buf(),
            line: 0,
            column: 0,
            key: String::new(),
            message,
            help: None,
            span: None,
            source: String::new(),
        }
    }

    /// Adds (or replaces) the help line.
    pub(crate) fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file.display(),
                self.line,
                self.column,
                self.message
            )?;
        } else {
            write!(f, "{}: {}", self.file.display(), self.message)?;
        }
        if let Some(help) = &self.help {
            write!(f, "\n  help: {help}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ScenarioError {}

/// The scenario text with its file name: turns byte spans into located errors.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Src<'a> {
    pub path: &'a Path,
    pub text: &'a str,
}

impl<'a> Src<'a> {
    pub fn new(path: &'a Path, text: &'a str) -> Self {
        Src { path, text }
    }

    /// Where `span` is in the document: key path and table description.
    pub fn at(&self, span: &Range<usize>) -> Location {
        locate(self.text, span.start)
    }

    /// An error at `span`; `key` is taken from the document structure.
    pub fn error(&self, span: Range<usize>, message: impl Into<String>) -> ScenarioError {
        let key = self.at(&span).key;
        self.error_with_key(Some(span), key, message.into())
    }

    /// An error at `span` with a known key path.
    pub fn error_with_key(
        &self,
        span: Option<Range<usize>>,
        key: String,
        message: String,
    ) -> ScenarioError {
        let (line, column) = match &span {
            Some(s) => line_column(self.text, s.start),
            None => (1, 1),
        };
        ScenarioError {
            file: self.path.to_path_buf(),
            line,
            column,
            key,
            message,
            help: None,
            span,
            source: self.text.to_owned(),
        }
    }

    /// "invalid `leaf` in context: reason".
    pub fn invalid(&self, span: Range<usize>, reason: impl fmt::Display) -> ScenarioError {
        let loc = self.at(&span);
        self.error(
            span,
            format!("invalid `{}` in {}: {reason}", loc.leaf, loc.context),
        )
    }
}

/// 1-based line and column (in characters) of byte offset `pos`.
pub(crate) fn line_column(text: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(text.len());
    let before = text.as_bytes()[..pos]
        .iter()
        .filter(|&&b| b == b'\n')
        .count();
    let line_start = text.as_bytes()[..pos]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let column = match text.get(line_start..pos) {
        Some(s) => s.chars().count(),
        None => pos - line_start,
    };
    (before + 1, column + 1)
}
