//! The stable time step of the explicit scheme.

use rayon::prelude::*;

use crate::contact::contact_critical_dt;
use crate::element::element_critical_dt;
use crate::error::{CoreError, Result};
use crate::model::{Model, State};
use crate::par::Par;

/// Critical time step [s] of the model in its current configuration and the element
/// that sets it: `min_e 2 / omega_max(e)` over the elements' own stiffness and lumped
/// masses (see [`element_critical_dt`]). The minimum is taken with ties broken by the
/// lowest element id, so it does not depend on the thread count.
pub fn critical_time_step(model: &Model, state: &State, par: Par) -> (f64, u32) {
    let element_dt = |e: usize| {
        let x = state.corners(model, e);
        let mat = model.element_material[e] as usize;
        let dt = element_critical_dt(
            &x,
            &model.constants[mat],
            model.materials[mat].elastic().density,
        );
        (dt, e as u32)
    };
    let none = (f64::INFINITY, u32::MAX);
    let n = model.n_elements();
    match par {
        Par::Seq => (0..n).map(element_dt).fold(none, smaller_step),
        Par::Rayon => (0..n)
            .into_par_iter()
            .map(element_dt)
            .reduce(|| none, smaller_step),
    }
}

/// The smaller of two `(dt, element)`, the lower element on a tie.
fn smaller_step(a: (f64, u32), b: (f64, u32)) -> (f64, u32) {
    if b.0 < a.0 || (b.0 == a.0 && b.1 < a.1) {
        b
    } else {
        a
    }
}

/// How the time step is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStepChoice {
    /// A given step [s]; an error if above the critical one.
    Fixed(f64),
    /// This fraction of the critical step.
    Auto {
        /// Safety fraction in (0, 1].
        safety: f64,
    },
}

/// Resolves the time step: a fixed `dt` above the critical step is an error giving both.
pub fn choose_time_step(
    model: &Model,
    state: &State,
    choice: TimeStepChoice,
    par: Par,
) -> Result<f64> {
    let (critical, element) = critical_time_step(model, state, par);
    if let (Some(contact), Some(config)) = (contact_critical_dt(model), model.contact.as_ref()) {
        let combined = with_contact(critical, contact);
        return match choice {
            TimeStepChoice::Fixed(dt) if dt > combined => Err(CoreError::UnstableContactTimeStep {
                dt,
                critical: combined,
                stiffness: config.max_stiffness(),
            }),
            TimeStepChoice::Fixed(dt) => Ok(dt),
            TimeStepChoice::Auto { safety } => Ok(safety * combined),
        };
    }
    match choice {
        TimeStepChoice::Fixed(dt) if dt > critical => Err(CoreError::UnstableTimeStep {
            dt,
            critical,
            element,
        }),
        TimeStepChoice::Fixed(dt) => Ok(dt),
        TimeStepChoice::Auto { safety } => Ok(safety * critical),
    }
}

/// The critical step of an element node held by its element (bound `element`) and by a
/// contact spring (bound `contact`) at once: the two stiffnesses act in parallel on the
/// same mass, `omega^2 = omega_e^2 + omega_c^2`, so `dt = (dt_e^-2 + dt_c^-2)^(-1/2)`. (The
/// plain minimum of the two let two blocks colliding at 0.8 of it gain energy.)
pub fn with_contact(element: f64, contact: f64) -> f64 {
    1.0 / (element.powi(-2) + contact.powi(-2)).sqrt()
}
