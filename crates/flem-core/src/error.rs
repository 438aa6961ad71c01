//! Errors of the continuum engine. Every variant names the entity, the step and the
//! time, so that a user can find the place in the output.

use thiserror::Error;

/// What went wrong while building or stepping a model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// An element's area (or one of its sub-triangles') became zero or negative.
    #[error(
        "element {element} inverted at step {step}, t = {time:.6e} s (sub-triangle {triangle} has area {area:.3e} m^2); \
         the mesh is too distorted: use a smaller time step, a finer mesh, or less aggressive loading"
    )]
    InvertedElement {
        /// Element id.
        element: u32,
        /// Sub-triangle index (0..4) that turned inside out.
        triangle: u8,
        /// Its signed area [m^2].
        area: f64,
        /// Step at which it was found.
        step: u64,
        /// Time [s].
        time: f64,
    },
    /// A velocity, position or force became NaN or infinite.
    #[error(
        "non-finite motion at junction group {group} (element node {element_node}) at step {step}, t = {time:.6e} s; \
         the run is numerically unstable: check the time step (dt) against the critical one and the material values"
    )]
    NonFinite {
        /// Node group id.
        group: u32,
        /// One element node of that group.
        element_node: u32,
        /// Step.
        step: u64,
        /// Time [s].
        time: f64,
    },
    /// A given time step is above the stable limit.
    #[error(
        "time step dt = {dt:.6e} s is above the critical time step {critical:.6e} s (smallest in element {element}); \
         use dt <= {critical:.6e} or dt = \"auto\""
    )]
    UnstableTimeStep {
        /// The time step asked for [s].
        dt: f64,
        /// The critical time step [s].
        critical: f64,
        /// The element that limits it.
        element: u32,
    },
    /// The model itself is inconsistent (found while building it).
    #[error("invalid model: {0}")]
    InvalidModel(String),
    /// Two conditions act on the same degree of freedom of one node group.
    #[error(
        "conflicting conditions on junction {junction} ({component}): {first} and {second}; \
         give each degree of freedom of a point one condition only"
    )]
    ConflictingConstraint {
        /// Mesh point (initial junction) id.
        junction: u32,
        /// "x" or "y".
        component: &'static str,
        /// Description of the first condition.
        first: String,
        /// Description of the second condition.
        second: String,
    },
    /// The contact stage failed (inconsistent input to flem-contact).
    #[error("contact: {0}")]
    Contact(String),
    /// A given time step is above the stable limit of the contact springs.
    #[error(
        "time step dt = {dt:.6e} s is above the critical time step of the contact springs {critical:.6e} s \
         (stiffness {stiffness:.3e} Pa on the lightest element node); use dt <= {critical:.6e}, dt = \"auto\", \
         or softer contact (normal_stiffness, shear_stiffness)"
    )]
    UnstableContactTimeStep {
        /// The time step asked for [s].
        dt: f64,
        /// The contact critical time step [s].
        critical: f64,
        /// The largest contact stiffness [Pa].
        stiffness: f64,
    },
    /// A factor-of-safety search cannot start (see [`crate::fos`]).
    #[error("factor of safety: {0}")]
    Fos(String),
    /// The implicit solver cannot be used or failed.
    #[error("implicit solve failed: {0}")]
    Implicit(String),
}

/// Result alias for the engine.
pub type Result<T> = std::result::Result<T, CoreError>;
