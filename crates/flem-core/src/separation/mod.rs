//! Node separation (METHOD.md section 3): where the averaged nodal stress of a node group
//! reaches the separation criterion, the group splits, between steps.
//!
//! # Nodal stress
//!
//! The stress of element `e` at its corner `k` is the area-weighted mean of the stresses
//! of the three sub-triangles of `e` that contain corner `k` (each corner lies in three of
//! the four triangles of [`crate::element::TRIANGLES`]; the current areas weigh). The
//! stress of a node group is the plain mean of that corner stress over the group's
//! element nodes (eq. 4: every element meeting at the point counts once).
//!
//! The trigger reads the corner stresses rounded to single precision (a relative 6e-8,
//! far inside its tolerance) and sums them in double precision (the dense check keeps
//! every corner stress of a band, in half the memory). The plane of a split uses the
//! double-precision mean.
//!
//! # Criterion
//!
//! Per material a [`SeparationParams`]: cohesion `c`, friction angle `phi` and tension
//! cut-off `sigma_t`. For a Mohr-Coulomb material each is by default the element's own
//! value at the mean plastic shear strain of the three sub-triangles at the corner (so a
//! softened element separates at its softened strength); given values override them (a
//! weaker bond). With `c` or `phi` given but no `tension`, the cut-off is the element's,
//! capped at `c / tan(phi)` of the given values. An elastic material has no strength of
//! its own and separates only where its [`SeparationParams`] give one
//! ([`physics::elastic_bond`]): `c` (required unless a `tension` is given; none, i.e. no
//! shear failure, for a pure tension cut-off), `phi` (default 0) and `sigma_t` (the given
//! value, else `c / tan(phi)`, else none). For a group the criterion values are the
//! plain mean over its element nodes (like the stress); the tolerance and the mode are
//! those of the material of the group's first element node. A group separates only when
//! every one of its element nodes belongs to an element whose material separates
//! ([`crate::Model::separation_role`]) and it has at least two element nodes.
//!
//! With the ordered principal stresses `s1 <= s2 <= s3` (`szz` included, tension
//! positive) of the group stress, `tau = (s3 - s1)/2`, `s_m = (s1 + s3)/2` and the shear
//! strength `tau_f = c cos(phi) - s_m sin(phi)` (so `f_s = tau - tau_f`), the trigger
//! with the relative tolerance `tol` (default `1e-3`) is
//!
//! ```text
//! tension   s3 > 0  and  s3 >= (1 - tol) sigma_t          (checked first)
//! shear     tau > 0 and  tau >= (1 - tol) tau_f            (f_s >= -tol tau_f)
//! ```
//!
//! The elements' plasticity keeps every sub-triangle on or inside the yield surface, so
//! an average over them reaches the surface only to within round-off: the tolerance is
//! relative to the strength at that very mean stress. Beyond the apex (`tau_f <= 0`)
//! any shear separates. With `sigma_t = 0` any tensile nodal stress separates. The check
//! evaluates both conditions without a square root (squared bounds on the in-plane
//! radius; see [`physics`]): the same decisions, up to the rounding of a stress on the
//! boundary itself.
//!
//! # Modes
//!
//! [`SeparationMode::Full`] (the paper): every element node of the group becomes its own
//! group. [`SeparationMode::Plane`]: the group splits in two along a plane through the
//! point, each element node going to the side where its element's centroid lies
//! (`n . (centroid - x) >= 0` is the first side). The plane is normal to the largest
//! in-plane principal stress for tension; for shear it is one of the two Mohr-Coulomb
//! planes at `45 - phi/2` degrees from the most compressive in-plane principal
//! direction, the one whose direction is best aligned with the element edges meeting at
//! the point (largest `|cos|` to any edge; the first of `+-` on a tie). If the plane
//! leaves every element on one side, the group separates fully.
//!
//! # Cost and order
//!
//! Only groups with an element node in an element that has a sub-triangle that yielded
//! (plastic state not elastic), or in a material with given separation values (every
//! separating elastic material), are candidates. Groups are evaluated and split in id order; the part holding a group's
//! first element node keeps the group id, the other parts get new ids after the existing
//! ones, in event order, so ids stay dense and deterministic.
//!
//! # The parts
//!
//! - [`physics`]: eq. 4's corner and group stresses, the criterion and the split plane,
//!   one function each.
//! - [`reference`]: the check by definition, every candidate group evaluated with the
//!   physics ([`check_separation`]); the tests' oracle.
//! - [`schedule`] (with [`evaluate`], [`dense`], [`flagged_groups`] and [`reach`]): the
//!   check a run takes ([`check_separation_with`]). It decides only which groups to
//!   evaluate, evaluates them with the physics functions, and finds the reference's
//!   events in the same order, bit for bit.
//! - [`split`]: the new grouping ([`apply_separation`]).
//!
//! Once the solver's stress clock runs ([`crate::stress_clock`]), a group that did not
//! fire keeps a budget: the clock reading at its evaluation plus its reach, the stress
//! change it would need to fire ([`reach`]). It is not evaluated again until the clock
//! passes its budget. This never changes a decision (a test compares every step of
//! separating runs with the reference), and it makes the check cost the groups near their
//! trigger instead of every flagged one. Groups whose criterion softens are evaluated
//! every time (their strength moves with the plastic strain, which the clock does not
//! bound).

mod dense;
mod evaluate;
mod flagged_groups;
mod joint_claims;
pub mod physics;
pub(crate) mod reach;
pub mod reference;
mod schedule;
mod split;
#[cfg(test)]
mod tests;

pub use crate::separation_params::{
    SeparationMode, SeparationParams, SeparationTrigger, DEFAULT_TOLERANCE,
};
pub use crate::stress_clock::StressClock;
pub use physics::{
    corner_stress, group_stress, group_trigger, Cause, SeparationEvent, CORNER_TRIANGLES,
};
pub use reference::check_separation;
pub use schedule::{check_separation_with, CheckScratch};
pub use split::apply_separation;
