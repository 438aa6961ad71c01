//! The scheduled separation check, the one a run takes ([`check_separation_with`]): it
//! decides WHICH groups to evaluate, never what an evaluation gives. Every evaluation
//! calls the functions of [`super::physics`]; the events are those of
//! [`super::reference::check_separation`], in the same order, bit for bit (tested at
//! every step of separating runs).
//!
//! What it keeps from call to call ([`CheckScratch`]): per group a budget, the stress
//! clock reading below which the group cannot fire ([`super::reach`]); the list of the
//! groups of the flagged elements ([`super::flagged_groups`]). Per call it takes one of
//! three branches ([`Branch`]): most groups flagged and due, every group in bands
//! ([`super::dense`]); most flagged, few due, each due group on its own; few flagged, the
//! due groups of the kept list.

use rayon::prelude::*;

use super::dense::dense_check;
use super::evaluate::{due, evaluate_group, UNFLAGGED};
use super::flagged_groups::FlaggedGroups;
use super::joint_claims::{keep_one_joint_per_element, ClaimScratch};
use super::physics::{constant_criterion, event, Cause, Criterion, SeparationEvent};
use crate::chunked::for_each_chunk_zip_mut;
use crate::model::{Model, State};
use crate::par::Par;
use crate::stress_clock::StressClock;

/// Reusable buffers of [`check_separation_with`] (kept for a stage, so the check does not
/// allocate once they have grown), and the groups' budgets.
#[derive(Debug, Default, Clone)]
pub struct CheckScratch {
    /// Per group (the dense and due branches) or per evaluated group (the marked branch):
    /// 0 none, else the `Cause` code.
    causes: Vec<u8>,
    /// Per evaluated group of the marked branch, in id order: the group, the `Cause` code
    /// and the new budget.
    results: Vec<(u32, u8, f64)>,
    /// The groups with a flagged element node, kept from call to call (the branch for
    /// few flagged elements).
    flagged_groups: FlaggedGroups,
    /// Per element node of a band's elements (dense check): its corner stress, in
    /// single precision.
    corner: Vec<[f32; 4]>,
    /// Per element of a band (dense check): [`super::evaluate::FLAGGED`] and its
    /// [`criterion code`](super::evaluate::NO_CONSTANT).
    info: Vec<u8>,
    /// Per material: its criterion when constant ([`constant_criterion`]).
    constant: Vec<Option<Criterion>>,
    /// Per group: the clock reading below which it cannot fire (the clock at its last
    /// evaluation plus its [`super::reach`]); `-inf`: evaluate it, `+inf`: it can never fire
    /// (it cannot separate, and only its own split could change that); NaN
    /// ([`UNFLAGGED`]): it had no flagged member when last looked at, and is looked at
    /// again at every call (a member may have yielded since).
    budget: Vec<f64>,
    /// The clock the budgets were set against.
    clock: Option<StressClock>,
    /// Groups evaluated by the last call.
    evaluated: usize,
    /// The branch the last call took.
    branch: Branch,
    /// Whether the last call was dense and set budgets.
    dense_budgets: bool,
    /// Dense calls left that set no budgets (see [`BUDGETLESS_DENSE`]).
    budgetless: u8,
    /// Whether the last call counted more flagged elements than the dense threshold.
    flagged_above: bool,
    /// The lists of [`keep_one_joint_per_element`].
    claims: ClaimScratch,
}

/// Dense calls without budgets after budgets set by a dense call did not spare the next
/// call the dense branch. Computing every evaluated group's reach is a good part of the
/// dense branch; where the stresses move faster than most groups' reach (every group due
/// at every step) that buys nothing, so the reach is taken only at every eighth dense
/// call there, to notice when the run calms down.
const BUDGETLESS_DENSE: u8 = 7;

impl CheckScratch {
    /// How many groups the last check evaluated (the others were not candidates, or
    /// were skipped within their budget).
    pub fn evaluated(&self) -> usize {
        self.evaluated
    }

    /// Forgets the budgets: call it after changing the stresses other than by the steps
    /// of the solver whose clock the checks get (the next check evaluates every
    /// candidate).
    pub fn stresses_changed(&mut self) {
        self.budget.clear();
        self.clock = None;
        self.dense_budgets = false;
        self.budgetless = 0;
    }

    /// The branch the last check took.
    #[cfg(test)]
    pub(crate) fn branch(&self) -> Branch {
        self.branch
    }
}

/// Which branch of [`check_separation_with`] ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Branch {
    /// Nothing to evaluate.
    #[default]
    None,
    /// Every group, in bands (most groups flagged and due).
    Dense,
    /// The due groups, found by looking at each (most groups flagged, few due).
    Due,
    /// The due groups with a flagged element, found in the kept list of the groups of
    /// the flagged elements (few flagged, or most groups unflagged; see
    /// [`MARKED_UNFLAGGED`]).
    Marked,
}

/// Above this fraction of flagged elements every group is a candidate and the corner
/// stresses of every element are computed once, in element order, before the groups sum
/// them (see the dense branch of [`check_separation_with`]). Below it the few candidates
/// compute their own (a pass over every element would cost more than they). The same
/// fraction of groups due (their budget spent, and not known to be [`UNFLAGGED`])
/// decides between the dense branch and evaluating only the due groups.
const DENSE_FRACTION: f64 = 0.125;

/// When the dense branch is not taken and more than this fraction of the groups is known
/// to be [`UNFLAGGED`], the due groups are found among the groups of the flagged
/// elements (a list kept from call to call, [`super::flagged_groups`]); otherwise by
/// looking at each due group's members, which costs a look at every unflagged group at
/// every call: where most groups are unflagged the kept list is the cheaper.
const MARKED_UNFLAGGED: f64 = 0.5;

/// The events of [`super::reference::check_separation`], found with reusable buffers and
/// the budgets of the groups (pass the clock of the solver that steps `state`,
/// [`crate::Solver::stress_clock`]; `None` evaluates every candidate). The criterion of
/// every candidate is evaluated in parallel (each writes only its own slot); the events
/// are then collected in candidate order, so the result does not depend on the thread
/// count. The budgets never change a decision: a group is skipped only while it cannot
/// fire ([`super::reach`]). `par` runs the passes (`Par::Seq`: on the calling thread;
/// the same result either way).
pub fn check_separation_with(
    model: &Model,
    state: &State,
    scratch: &mut CheckScratch,
    clock: Option<StressClock>,
    out: &mut Vec<SeparationEvent>,
    par: Par,
) {
    let CheckScratch {
        causes,
        results,
        flagged_groups,
        corner,
        info,
        constant,
        budget,
        clock: set_at,
        evaluated,
        branch,
        dense_budgets,
        budgetless,
        flagged_above,
        claims,
    } = scratch;
    out.clear();
    (*evaluated, *branch) = (0, Branch::None);
    let after_dense_budgets = std::mem::take(dense_budgets);
    // The budgets hold only against the clock they were set on, running forward.
    let holds = matches!((&clock, &*set_at), (Some(c), Some(at)) if c.continues(at));
    if !holds {
        budget.clear();
        flagged_groups.invalidate();
    }
    *set_at = clock;
    let now = clock.map(|c| c.total);
    let ng = model.groups.len();
    // Groups made by a separation since (and the first call) are due.
    budget.resize(ng, f64::NEG_INFINITY);
    let n_mat = model.materials.len();
    let mut flags = [(false, false); 16];
    let mut any = false;
    let small = n_mat <= flags.len();
    if small {
        for (m, f) in flags.iter_mut().enumerate().take(n_mat) {
            *f = model.separation_role(m);
            any |= f.0;
        }
        if !any {
            return;
        }
    }
    // An element is flagged when its material separates and it has yielded (or the
    // material has given bond values, checked everywhere).
    let is_flagged = |e: usize| {
        let m = model.element_material[e] as usize;
        let (enabled, always) = if small {
            flags[m]
        } else {
            model.separation_role(m)
        };
        // `&`, `|`: no branch on the (scattered) plastic state.
        enabled & (always | (state.plastic[e] != [0; 4]))
    };
    // Flagged elements, counted until the dense threshold is passed (the decision is the
    // same whatever the thread count: only the total matters); the count notes the
    // elements flagged since the last one for the kept list of their groups.
    let ne = model.n_elements();
    let threshold = (DENSE_FRACTION * ne as f64) as usize;
    // Where every material separates once yielded (the usual case) the count reads the
    // plastic states directly.
    let yielded = (0..n_mat)
        .all(|m| model.separation_role(m) == (true, false))
        .then_some(state.plastic.as_slice());
    // Due groups: all of them, and those not known to be unflagged (which choose the
    // branch: an unflagged group costs only a look at its members' flags). Needed only
    // above the dense threshold of flagged elements (below it the branch is `Marked`,
    // whatever the budgets), so counted before the flagged elements only where the last
    // call was above it (there nothing may be due, and the count of the flagged
    // elements is spared): an order of work, never a decision.
    let count = |(all, flagged): (usize, usize), &b: &f64| {
        let d = due(b, now);
        (all + d as usize, flagged + (d && !b.is_nan()) as usize)
    };
    let count_due = |budget: &[f64]| match par {
        Par::Seq => budget.iter().fold((0, 0), count),
        Par::Rayon => budget
            .par_iter()
            .with_min_len(1 << 14)
            .fold(|| (0usize, 0usize), count)
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1)),
    };
    let mut due_counts = None;
    if *flagged_above {
        let counts = count_due(budget);
        if counts.0 == 0 {
            return;
        }
        due_counts = Some(counts);
    }
    let flagged = flagged_groups.scan(ne, &is_flagged, yielded, threshold, par);
    *flagged_above = flagged > threshold;
    if flagged == 0 {
        return;
    }
    let (n_due, n_due_flagged) = match due_counts {
        Some(counts) => counts,
        None if flagged > threshold => {
            let counts = count_due(budget);
            if counts.0 == 0 {
                return;
            }
            counts
        }
        None => (0, 0), // not read: the branch is `Marked`
    };
    constant.clear();
    constant.extend((0..n_mat).map(|m| constant_criterion(model, m)));
    let constant = constant.as_slice();
    // The three branches; `causes` is per group for the first two, per candidate for the
    // third.
    let dense = flagged > threshold && n_due_flagged as f64 > DENSE_FRACTION * ng as f64;
    let unflagged = n_due - n_due_flagged;
    let per_group =
        dense || (flagged > threshold && (unflagged as f64) <= MARKED_UNFLAGGED * ng as f64);
    if dense {
        (*evaluated, *branch) = (n_due, Branch::Dense);
        if after_dense_budgets {
            *budgetless = BUDGETLESS_DENSE;
        }
        let now = if *budgetless > 0 {
            *budgetless -= 1;
            None
        } else {
            now
        };
        *dense_budgets = now.is_some();
        dense_check(
            model,
            state,
            causes,
            budget,
            corner,
            info,
            constant,
            &is_flagged,
            now,
            par,
        );
    } else if per_group {
        // Most groups hold a flagged element but few are due: only those are evaluated,
        // each on its own (an unflagged one only looked at).
        (*evaluated, *branch) = (n_due_flagged, Branch::Due);
        causes.clear();
        causes.resize(ng, 0);
        for_each_chunk_zip_mut(par, causes, 1, budget, 1024, |g, cause, b| {
            if due(*b, now) {
                (cause[0], *b) = evaluate_group(model, state, g, constant, &is_flagged, now)
                    .unwrap_or((0, UNFLAGGED));
            }
        });
    } else {
        // The due groups among those with a flagged element node (kept from call to
        // call, see `super::flagged_groups`), in id order.
        flagged_groups.finish_scan(flagged, &is_flagged, yielded, par);
        let listed = flagged_groups.groups(model, &is_flagged, par);
        // Found and evaluated in one parallel pass (the collection keeps the order).
        let budget_ro = &*budget;
        results.clear();
        let found = |&g: &u32| {
            due(budget_ro[g as usize], now).then(|| {
                let (c, b) = evaluate_group(model, state, g as usize, constant, &is_flagged, now)
                    .unwrap_or((0, UNFLAGGED));
                (g, c, b)
            })
        };
        match par {
            Par::Seq => results.extend(listed.iter().filter_map(found)),
            Par::Rayon => {
                results.par_extend(listed.par_iter().with_min_len(1024).filter_map(found))
            }
        }
        (*evaluated, *branch) = (results.len(), Branch::Marked);
        causes.clear();
        for &(g, c, b) in results.iter() {
            causes.push(c);
            budget[g as usize] = b;
        }
    }
    // Only the (rare) groups that separate are evaluated again, for their event.
    for (i, &code) in causes.iter().enumerate() {
        if code == 0 {
            continue;
        }
        let g = if per_group { i } else { results[i].0 as usize };
        out.extend(event(model, state, g, Cause::from_code(code)));
    }
    if !out.is_empty() {
        keep_one_joint_per_element(model, state, out, claims);
    }
}
