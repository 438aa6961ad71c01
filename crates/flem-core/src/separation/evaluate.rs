//! One group's evaluation as the scheduled check makes it ([`super::schedule`],
//! [`super::dense`]): the criterion, shortened where the materials' criteria are
//! constant (the same bits as [`group_criterion`]), and what the evaluation gives, the
//! trigger's cause and the group's new budget ([`super::reach`]).

use super::physics::{corner_mean, group_criterion, mean_criterion, stored, trigger, Criterion};
use super::reach::reach;
use crate::element::Stress;
use crate::model::{Model, State};

/// Per-element byte of the dense check: the element is flagged.
pub(super) const FLAGGED: u8 = 0x80;
/// Per-element byte of the dense check: its material has no constant criterion (or an
/// index of 127 or more); otherwise the low bits are the material index.
pub(super) const NO_CONSTANT: u8 = 0x7f;

/// [`group_criterion`], taking the materials' constant criteria where every element node
/// of the group is of a perfectly plastic material: the constant itself when they share
/// one material (the mean of equal values is that value), else the mean of the members'
/// constants with the arithmetic of [`group_criterion`] (the same bits). This skips the
/// per-node work, the larger part of an evaluation, also at the points between
/// materials. With it, whether the criterion is constant (a budget then holds).
#[inline]
pub(super) fn group_criterion_with(
    model: &Model,
    state: &State,
    g: usize,
    constant: &[Option<Criterion>],
) -> Option<(Criterion, bool)> {
    let members = model.groups.members_of(g);
    if members.len() < 2 {
        return None;
    }
    let of = |en: u32| model.element_material[en as usize / 4] as usize;
    let m0 = of(members[0]);
    if let Some(Some(cr)) = constant.get(m0) {
        if members.iter().all(|&en| of(en) == m0) {
            return Some((*cr, true));
        }
        let each = members
            .iter()
            .map(|&en| constant.get(of(en)).copied().flatten());
        if let Some(cr) = mean_criterion(each, members.len()) {
            return Some((cr, true));
        }
    }
    group_criterion(model, state, g).map(|cr| (cr, false))
}

/// [`mean_criterion`] of the constant criteria of `members` (each of the material its
/// code names), or `None` if one has no constant criterion. Not inlined: it serves only
/// the points between materials, and inlined it slows the dense pass of the others.
#[inline(never)]
pub(super) fn constant_mean(
    members: &[u32],
    code_of: impl Fn(u32) -> u8,
    constant: &[Option<Criterion>],
) -> Option<Criterion> {
    let each = members.iter().map(|&en| match code_of(en) {
        NO_CONSTANT => None,
        code => constant[code as usize],
    });
    mean_criterion(each, members.len())
}

/// The budget of a group that had no flagged member when last looked at: due at every
/// call (`due` is true for NaN), but not counted among the due groups that choose the
/// dense branch: a model yielding through a small part of its elements has most of its
/// groups unflagged, and counted as due they would send every call to the dense branch
/// (every group's corners) where the budgets leave few groups to evaluate.
pub(super) const UNFLAGGED: f64 = f64::NAN;

/// What one evaluation of a group gives: the `Cause` code of the trigger (0 none) and its
/// new budget (the clock now plus the [`reach`]; none without a clock).
#[inline(always)]
pub(super) fn outcome(
    cr: Option<(Criterion, bool)>,
    mean: &Stress,
    scale: f64,
    now: Option<f64>,
) -> (u8, f64) {
    let Some((cr, constant)) = cr else {
        return (0, f64::INFINITY);
    };
    match trigger(&cr, mean) {
        Some(c) => (c as u8, f64::NEG_INFINITY),
        // A criterion that changes with the plastic strain has no budget, nor has any
        // group without a clock.
        None => match now {
            Some(t) if constant => (0, t + reach(&cr, mean, scale)),
            _ => (0, f64::NEG_INFINITY),
        },
    }
}

/// Whether a group with this budget must be evaluated at clock `now` (without a clock
/// every group is).
#[inline(always)]
pub(super) fn due(budget: f64, now: Option<f64>) -> bool {
    !(budget > now.unwrap_or(f64::INFINITY))
}

/// Evaluates group `g` on its own (the sparse paths): whether a member is flagged, its
/// criterion, [`super::physics::trigger_stress`] and the budget.
pub(super) fn evaluate_group(
    model: &Model,
    state: &State,
    g: usize,
    constant: &[Option<Criterion>],
    is_flagged: &(impl Fn(usize) -> bool + Sync),
    now: Option<f64>,
) -> Option<(u8, f64)> {
    let members = model.groups.members_of(g);
    if members.len() < 2 {
        return Some((0, f64::INFINITY));
    }
    if !members.iter().any(|&en| is_flagged(en as usize / 4)) {
        return None;
    }
    let cr = group_criterion_with(model, state, g, constant);
    if cr.is_none() {
        return Some((0, f64::INFINITY));
    }
    let mut scale = 0.0f32;
    let mean = corner_mean(model, state, g, |c| {
        let st = stored(c);
        for v in st {
            scale = scale.max(v.abs());
        }
        st.map(f64::from)
    });
    Some(outcome(cr, &mean, f64::from(scale), now))
}
