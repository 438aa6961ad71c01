//! Scenario files: the TOML input format, its parsing and its checks.
//!
//! [`Scenario::from_path`] / [`Scenario::from_str`] read a file, check everything that
//! can be checked without a mesh, and resolve names of materials, curves and stages to
//! indices. [`Scenario::build_mesh`] then generates the [`Mesh`](crate::mesh::Mesh) and
//! checks the sets. Every error is a [`ScenarioError`] with file, line, column and key.
//!
//! The format is described in [`schema`]; the resolved form is [`Scenario`].

// `ScenarioError` deliberately carries the whole source text, the span and the help so
// that a front end can render it (miette) without further context; errors are the cold
// path, so its size does not matter.
#![allow(clippy::result_large_err)]

mod build;
mod describe;
mod error;
mod joint_faces;
mod locate;
mod parse;
pub mod schema;
mod spec;
mod suggest;
pub mod sweep;
mod validate;

use std::path::Path;

pub use describe::{material_summary, separation_summary};
pub use error::ScenarioError;
pub use spec::*;
pub use validate::{
    DEFAULT_EVERY_STEPS, DEFAULT_LOCAL_DAMPING_EQUILIBRIUM, DEFAULT_MAX_STEPS,
    DEFAULT_MONITOR_EVERY_STEPS, DEFAULT_SAFETY, DEFAULT_TOLERANCE,
};

use error::Src;

impl Scenario {
    /// Reads and checks the scenario file at `path`.
    ///
    /// # Errors
    /// The file cannot be read, or any [`Scenario::from_str`] error.
    pub fn from_path(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::unlocated(path, format!("cannot read the scenario file: {e}"))
        })?;
        Scenario::from_str(&text, path)
    }

    /// Parses and checks scenario text; `path` is used in messages and as the base of
    /// relative output paths.
    ///
    /// # Errors
    /// TOML syntax, unknown keys, wrong types, and semantic errors (see [`schema`]).
    pub fn from_str(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        let src = Src::new(path, text);
        let file = parse::parse_file(&src)?;
        validate::resolve(&src, file)
    }
}

#[cfg(test)]
mod tests;
