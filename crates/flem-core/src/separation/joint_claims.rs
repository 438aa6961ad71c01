//! One joint per element under the softening trigger, within one check: the points that
//! fire in the same check are evaluated on the same grouping, so two of them can claim
//! the same fresh element for two joints (the two edges of a band one element thick).
//! Events that carry an existing joint on ([`JointRole::Continues`]) keep their claims;
//! an event that starts a joint is dropped when an element it needs was claimed by an
//! event before it (in that order, then event order), and is evaluated again at the
//! next check, where its element's joint is visible.

use super::physics::{joint_role, node_criterion, Cause, JointRole, SeparationEvent};
use crate::model::{Model, State};

/// Whether event `ev` was fired by the softening trigger, whether it carries a joint
/// on, and the fresh elements it claims (appended to `fresh`).
fn claims(
    model: &Model,
    state: &State,
    ev: &SeparationEvent,
    fresh: &mut Vec<u32>,
) -> (bool, bool) {
    let members = model.groups.members_of(ev.group as usize);
    let by_softening = ev.cause == Cause::Shear
        && node_criterion(model, state, members[0] as usize).is_some_and(|c| c.softened.is_some());
    if !by_softening {
        return (false, false);
    }
    let mut continues = false;
    for &en in members {
        let en = en as usize;
        if !node_criterion(model, state, en).is_some_and(|c| c.softened.is_some_and(|s| s.opens)) {
            continue;
        }
        match joint_role(model, en / 4, en % 4) {
            JointRole::Continues => continues = true,
            JointRole::Opens => fresh.push((en / 4) as u32),
            JointRole::Closed => {}
        }
    }
    (true, continues)
}

/// Drops from `events` (in check order) the softening events that would give an element
/// a second joint in this check; `scratch` is reused.
pub(crate) fn keep_one_joint_per_element(
    model: &Model,
    state: &State,
    events: &mut Vec<SeparationEvent>,
    scratch: &mut ClaimScratch,
) {
    let ClaimScratch { claimed, fresh } = scratch;
    claimed.clear();
    // First the events that carry a joint on: theirs are the claims.
    for ev in events.iter() {
        fresh.clear();
        if let (true, true) = claims(model, state, ev, fresh) {
            claimed.extend_from_slice(fresh);
        }
    }
    events.retain(|ev| {
        fresh.clear();
        match claims(model, state, ev, fresh) {
            (false, _) | (true, true) => true,
            (true, false) => {
                if fresh.iter().any(|e| claimed.contains(e)) {
                    false
                } else {
                    claimed.extend_from_slice(fresh);
                    true
                }
            }
        }
    });
}

/// Reusable lists of [`keep_one_joint_per_element`].
#[derive(Debug, Default, Clone)]
pub(crate) struct ClaimScratch {
    claimed: Vec<u32>,
    fresh: Vec<u32>,
}
