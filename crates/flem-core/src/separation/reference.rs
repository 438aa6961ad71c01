//! The reference separation check: every node group evaluated with the physics
//! functions, one after the other, in id order, with no clock, budget or kept list. It
//! is the definition the scheduled check ([`super::check_separation_with`], which a run
//! takes) must reproduce event for event and bit for bit, and the tests' oracle.

use super::joint_claims::{keep_one_joint_per_element, ClaimScratch};
use super::physics::SeparationEvent;
use super::physics::{element_flagged, event, group_criterion, trigger, trigger_stress};
use crate::model::{Model, State};

/// Whether group `g` is a candidate: an element node of it belongs to a flagged element
/// ([`element_flagged`]: yielded, or of a material with bond values of its own).
pub(crate) fn is_candidate(model: &Model, state: &State, g: usize) -> bool {
    model
        .groups
        .members_of(g)
        .iter()
        .any(|&en| element_flagged(model, state, en as usize / 4))
}

/// Finds the groups that separate now, in id order: every candidate group whose eq. 4
/// stress reaches its criterion (see [`crate::separation`]). `out` is cleared first.
/// Slow (every group, one thread): a run uses [`super::check_separation_with`].
pub fn check_separation(model: &Model, state: &State, out: &mut Vec<SeparationEvent>) {
    out.clear();
    for g in 0..model.groups.len() {
        if !is_candidate(model, state, g) {
            continue;
        }
        let Some(cr) = group_criterion(model, state, g) else {
            continue;
        };
        if let Some(cause) = trigger(&cr, &trigger_stress(model, state, g)) {
            out.extend(event(model, state, g, cause));
        }
    }
    keep_one_joint_per_element(model, state, out, &mut ClaimScratch::default());
}
