//! The dense branch of the scheduled check ([`super::schedule`]): most groups are
//! candidates and due, so every group is evaluated, in bands of consecutive groups, the
//! corner stresses of a band's elements computed once in element order (with the
//! arithmetic of [`super::physics::corner_stress`], the same bits) before the groups sum
//! them.

use rayon::prelude::*;

use super::evaluate::{
    constant_mean, group_criterion_with, outcome, FLAGGED, NO_CONSTANT, UNFLAGGED,
};
use super::physics::{corner_stresses, mean_of, stored, Criterion};
use crate::chunked::for_each_chunk_zip_mut;
use crate::element::triangle_geometry;
use crate::model::{Model, State};
use crate::par::Par;

/// Groups per band of the dense check. Each band costs two parallel passes, each ending
/// in a join that waits for the slowest thread, and a band without a flagged element is
/// skipped: larger bands pay fewer joins, smaller ones keep their scratch (about 4 MB
/// here) in cache and skip more of a partly yielding model (see `benches/README.md`,
/// "Separation split").
pub(super) const DENSE_BAND: usize = 65536;

/// The dense branch of [`super::check_separation_with`]: most groups are candidates and
/// due, so all are taken, each checks its own members, in bands of consecutive groups. Per band,
/// one parallel pass in element order writes the corner stress of every element node of
/// the band's elements (each element's geometry and stresses read once, in memory order,
/// instead of once per corner in group order), then the band's groups sum 32 bytes per
/// element node. Bands bound the scratch (see [`DENSE_BAND`]). Elements shared by two
/// bands are computed twice (the same values); a mesh numbered without locality makes a
/// band's element range large, which costs time and scratch, never correctness.
#[allow(clippy::too_many_arguments)]
pub(super) fn dense_check(
    model: &Model,
    state: &State,
    causes: &mut Vec<u8>,
    budget: &mut [f64],
    corner: &mut Vec<[f32; 4]>,
    info: &mut Vec<u8>,
    constant: &[Option<Criterion>],
    is_flagged: &(impl Fn(usize) -> bool + Sync),
    now: Option<f64>,
    par: Par,
) {
    let ng = model.groups.len();
    causes.clear();
    causes.resize(ng, 0);
    let gs = &model.groups;
    let bands = causes
        .chunks_mut(DENSE_BAND)
        .zip(budget.chunks_mut(DENSE_BAND));
    for (b, (band, band_budget)) in bands.enumerate() {
        let g0 = b * DENSE_BAND;
        let ms = &gs.members[gs.start[g0] as usize..gs.start[g0 + band.len()] as usize];
        let span = |(lo, hi): (u32, u32), &en: &u32| (lo.min(en / 4), hi.max(en / 4));
        let (lo, hi) = match par {
            Par::Seq => ms.iter().fold((u32::MAX, 0), span),
            Par::Rayon => ms
                .par_iter()
                .with_min_len(1 << 16)
                .fold(|| (u32::MAX, 0), span)
                .reduce(|| (u32::MAX, 0), |a, b| (a.0.min(b.0), a.1.max(b.1))),
        };
        if lo > hi {
            continue; // no members (the causes stay 0)
        }
        let (lo, n) = (lo as usize, (hi - lo) as usize + 1);
        // A band whose elements have none flagged has no candidate (its causes stay 0):
        // a yielding zone that fills some bands costs only those.
        let any_flagged = match par {
            Par::Seq => (lo..lo + n).any(is_flagged),
            Par::Rayon => (lo..lo + n).into_par_iter().any(is_flagged),
        };
        if !any_flagged {
            band_budget.fill(UNFLAGGED);
            continue;
        }
        // Grown to the largest band, then reused: no allocation once grown.
        if corner.len() < 4 * n {
            corner.resize(4 * n, [0.0; 4]);
            info.resize(n, 0);
        }
        // The criterion code of each material: its index when its criterion is constant
        // (and the index fits), else `NO_CONSTANT`.
        let material_code = |m: usize| match constant.get(m) {
            Some(Some(_)) if m < NO_CONSTANT as usize => m as u8,
            _ => NO_CONSTANT,
        };
        let element = |i: usize, c: &mut [[f32; 4]], f: &mut u8| {
            let e = lo + i;
            *f = material_code(model.element_material[e] as usize)
                | if is_flagged(e) { FLAGGED } else { 0 };
            let area2 = triangle_geometry(&state.corners(model, e)).area2;
            let cs = corner_stresses(&area2, &state.stress[e]);
            for (dst, src) in c.iter_mut().zip(cs) {
                *dst = stored(src);
            }
        };
        for_each_chunk_zip_mut(par, &mut corner[..4 * n], 4, &mut info[..n], 256, element);
        let (corner, info) = (&corner[..4 * n], &info[..n]);
        let group = |i: usize, cause: &mut [u8], budget: &mut f64| {
            let cause = &mut cause[0];
            let g = g0 + i;
            let members = gs.members_of(g);
            *cause = 0;
            if members.len() < 2 {
                *budget = f64::INFINITY; // a lone element node cannot separate
                return;
            }
            // One pass over the members: whether one is flagged, whether all share
            // one constant criterion, the sum of `trigger_stress` in its order
            // (the same result) and the largest component (for the budget).
            let code_of = |en: u32| info[en as usize / 4 - lo] & !FLAGGED;
            let code0 = code_of(members[0]);
            let (mut any, mut same) = (0u8, true);
            let mut s = [0.0; 4];
            let mut scale = [0.0f32; 4];
            for &en in members {
                let code = info[en as usize / 4 - lo];
                any |= code;
                same &= code & !FLAGGED == code0;
                let c = corner[en as usize - 4 * lo];
                for k in 0..4 {
                    s[k] += f64::from(c[k]);
                    scale[k] = scale[k].max(c[k].abs());
                }
            }
            if any & FLAGGED == 0 {
                *budget = UNFLAGGED;
                return;
            }
            // [`group_criterion_with`], without its reads when every member shares
            // one constant criterion.
            let cr = if same && code0 != NO_CONSTANT {
                constant[code0 as usize].map(|cr| (cr, true))
            } else {
                // A point between materials: the mean of their constant criteria,
                // else the criterion per element node.
                constant_mean(members, code_of, constant)
                    .map(|cr| (cr, true))
                    .or_else(|| group_criterion_with(model, state, g, constant))
            };
            let scale = scale[0].max(scale[1]).max(scale[2].max(scale[3]));
            let mean = mean_of(s, members.len());
            (*cause, *budget) = outcome(cr, &mean, f64::from(scale), now);
        };
        for_each_chunk_zip_mut(par, band, 1, band_budget, 256, group);
    }
}
