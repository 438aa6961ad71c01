//! placeholder
pub mod output;

pub mod mesh;
pub mod scenario;
pub mod model_build;
