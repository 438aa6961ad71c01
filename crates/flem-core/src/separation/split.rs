//! The split of the node groups that separated: the grouping changes, between steps,
//! and nothing else (the element nodes keep their positions, velocities and stresses).

use super::physics::{plane_sides, SeparationEvent};
use crate::error::Result;
use crate::model::{Model, State};

/// Splits the groups of `events` (from [`super::check_separation_with`] or
/// [`super::check_separation`] on this very model and state), rebuilds the groups (masses from the members, conditions re-applied per
/// element node) and extends the motion: every new group starts with the position and
/// velocity of the group it came from. Call [`crate::Solver::resize`] afterwards.
pub fn apply_separation(
    model: &mut Model,
    state: &mut State,
    events: &[SeparationEvent],
) -> Result<()> {
    if events.is_empty() {
        return Ok(());
    }
    // New groups are pushed onto the motion as they are made, so that positions read
    // while later events are split stay valid (`model.groups` is the old grouping until
    // the rebuild; the members of an unsplit old group are unchanged).
    let mut next = model.groups.len() as u32;
    for ev in events {
        let g = ev.group as usize;
        let members = model.groups.members_of(g).to_vec();
        let mut new_group = |state: &mut State| {
            state.motion.push(state.motion[g]);
            state.reaction.push([0.0; 2]);
            next += 1;
            next - 1
        };
        match ev.normal {
            None => {
                for &en in &members[1..] {
                    let id = new_group(state);
                    model.nodes.group[en as usize] = id;
                }
            }
            Some(n) => {
                let sides: Vec<bool> = plane_sides(model, state, g, n).collect();
                let mut other = None;
                for (&en, &side) in members.iter().zip(&sides) {
                    if side != sides[0] {
                        let id = match other {
                            Some(id) => id,
                            None => {
                                let id = new_group(state);
                                other = Some(id);
                                id
                            }
                        };
                        model.nodes.group[en as usize] = id;
                    }
                }
            }
        }
    }
    model.rebuild_groups()
}
