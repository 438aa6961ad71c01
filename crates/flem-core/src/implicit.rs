//! Implicit start: a direct sparse solve of linear elastic equilibrium, used by
//! equilibrium stages with [`EquilibriumMethod::Implicit`](crate::stage::EquilibriumMethod)
//! instead of many damped explicit steps.
//!
//! # Operator
//!
//! The system matrix is assembled from [`element_stiffness`], the 8x8 stiffness obtained by
//! probing the explicit kernel itself ([`strain_increments`],
//! the elastic increment and [`nodal_forces`](crate::element::nodal_forces)), evaluated on
//! the current configuration (`State::corners`). So the direct solve and the explicit
//! relaxation discretise the same equations: same mixed-discretisation quadrilateral, same
//! two overlays, same lumped gravity.
//!
//! # Unknowns
//!
//! The unknowns are the displacement increments of the node **groups** (two per group:
//! `model.nodes.group[4e + k]` is the group of corner `k` of element `e`), numbered in
//! group order, x before y. A degree of freedom whose condition is not
//! [`DofKind::Free`] (fixed, or a prescribed velocity) is held: its increment is zero and
//! it is eliminated from the system. The right-hand side is the unbalanced force of each
//! free degree of freedom: the sum of its members' `State::force` (element forces of the
//! current stresses plus external loads, refreshed with [`Solver::prepare`]) plus
//! `mass * gravity`. The element force is `-K u`, so `K du = f` brings it to zero.
//!
//! # Solver
//!
//! The upper triangle of `K` is assembled as triplets, elements in id order (each element
//! fills its own 36 slots, so the parallel assembly is deterministic), and faer builds the
//! compressed-column matrix, summing duplicates in that fixed order. faer's sparse
//! Cholesky `L L^T` factorises it after its default fill-reducing ordering (approximate
//! minimum degree, AMD) and picks the simplicial or the supernodal kernel from the flop
//! count. No dense matrix is formed. By default the numeric factorisation and the solves
//! run with `faer::Par::Seq`: the result is then independent of the rayon thread count
//! (faer's parallel supernodal kernels are not guaranteed to sum in the same order for
//! every thread count). [`ImplicitOptions::par`] can ask for the rayon pool.
//!
//! `K` is symmetric positive definite once supports prevent every rigid motion. Before
//! factorising, each connected part of the mesh (elements joined through shared groups)
//! is checked to have held degrees of freedom that stop both translations and the
//! rotation; after factorising, a pivot far below its diagonal flags a remaining
//! mechanism (e.g. two parts joined at a single point). Both give
//! [`CoreError::Implicit`].
//!
//! # Update and corrections
//!
//! The displacement increment moves the groups (`x += du`), velocities are set to zero and
//! the stresses are updated with [`StressUpdate`]:
//!
//! - [`StressUpdate::Kernel`] (the default) applies `du` as one step of the explicit
//!   kernel ([`update_element`]: strains on the mid-step configuration, Hughes-Winget
//!   rotation). The stress measure then matches what explicit relaxation accumulates
//!   (its many small steps integrate the same rate equation), so the two agree to second
//!   order in the strain, not just to first order.
//! - [`StressUpdate::SmallStrain`] adds `D de` with the strain increments of `du` on the
//!   configuration before the solve, exactly the linear operator of `K` (small-strain
//!   theory: with no corrections, the result is the linear elastic solution).
//!
//! Forces are then recomputed on the new configuration. Since `K` is the stiffness of the
//! configuration before the step, the unbalanced force left is of the order of the strain
//! times the stress (zero only for special cases such as uniaxial strain). Unless
//! [`ImplicitOptions::max_corrections`] is 0, the same factorisation is reused for
//! corrections (modified Newton: solve `K dc = f_unbalanced`, update, recompute forces)
//! until the unbalanced-force ratio is below [`ImplicitOptions::tolerance`], stops
//! decreasing, or the correction count is reached. Each correction costs one pair of
//! triangular solves and one force pass; it converges by a factor of about the strain per
//! correction. Positions, velocities and stresses change only when the whole solve
//! succeeds (the forces of the state given are refreshed first in any case); reactions
//! are set to the support forces of the solved state.
//!
//! Only linear elastic materials are accepted.

use std::time::Instant;

use crate::chunked::{for_each_chunk_mut, map_chunks_mut};
use crate::element::{
    element_stiffness, strain_increments, triangle_geometry, update_element, Stress,
};
use crate::error::{CoreError, Result};
use crate::model::{DofKind, Model, State};
use crate::par::{Par, ELEMENT_CHUNK};
use crate::stage::measure_unbalanced_ratio;
use crate::step::Solver;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltError, LltRegularization};
use faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{CreationError, FaerError, SparseColMat, Triplet};
use faer::{Conj, MatMut, Side};

/// Index type of the sparse matrices (faer `I`). `u32` halves the index memory; a model
/// too large for it is reported as an error, not truncated.
type Ix = u32;

/// Upper-triangle entries of one element's 8x8 stiffness (diagonal included).
const PAIRS: usize = 36;

/// A pivot `L_jj^2` below this fraction of its diagonal `K_jj` marks a singular
/// stiffness. The Jacobi-scaled smallest eigenvalue of a supported mesh is of the order
/// of `(h / length)^2`, far above this for any mesh that fits in memory, while the
/// pivot of a mechanism is round-off.
const PIVOT_TOLERANCE: f64 = 1e-11;

/// How the stresses take up the solved displacement increment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StressUpdate {
    /// One step of the explicit kernel ([`update_element`]): strain on the mid-step
    /// configuration and objective (Hughes-Winget) rotation. Matches explicit relaxation
    /// to second order in the strain.
    #[default]
    Kernel,
    /// `stress += D de`, with the strain increments of the configuration before the solve
    /// (the operator of [`element_stiffness`]; small-strain theory).
    SmallStrain,
}

/// Settings of [`solve_elastic_equilibrium_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplicitOptions {
    /// Stress update of each increment.
    pub stress_update: StressUpdate,
    /// Largest number of corrections with the same factorisation after the first solve
    /// (0: the plain linear solve).
    pub max_corrections: u32,
    /// Unbalanced-force ratio ([`measure_unbalanced_ratio`]) at which corrections stop.
    pub tolerance: f64,
    /// Parallelism of the factorisation and the solves. [`Par::Seq`] (the default) gives
    /// the same bits for any thread count; [`Par::Rayon`] uses the current rayon pool and
    /// may change the last bits with the thread count.
    pub par: Par,
    /// Parallelism of the element passes (assembly, stress update and forces), which
    /// give the same bits either way (default [`Par::Rayon`]).
    pub passes: Par,
}

impl Default for ImplicitOptions {
    fn default() -> Self {
        ImplicitOptions {
            stress_update: StressUpdate::Kernel,
            max_corrections: 10,
            tolerance: 1e-10,
            par: Par::Seq,
            passes: Par::Rayon,
        }
    }
}

/// Wall-clock times of the phases of one implicit solve, in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImplicitTimings {
    /// Support checks, element stiffnesses, triplets and the compressed-column matrix.
    pub assemble: f64,
    /// Ordering (AMD) and symbolic factorisation.
    pub symbolic: f64,
    /// Numeric Cholesky factorisation.
    pub numeric: f64,
    /// Triangular solves, stress updates and force passes (first solve and corrections).
    pub solve: f64,
}

/// What an implicit solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImplicitReport {
    /// Free (solved) degrees of freedom.
    pub n_free: usize,
    /// Held degrees of freedom (eliminated).
    pub n_held: usize,
    /// Stored entries of the upper triangle of `K`.
    pub matrix_nnz: usize,
    /// Stored values of the Cholesky factor (supernodal blocks included).
    pub factor_nnz: usize,
    /// Memory of the numeric factor's values, in bytes.
    pub factor_bytes: usize,
    /// Whether faer chose its supernodal kernel (else simplicial).
    pub supernodal: bool,
    /// Corrections taken after the first solve.
    pub corrections: u32,
    /// Unbalanced-force ratio before the solve.
    pub initial_ratio: f64,
    /// Unbalanced-force ratio of the solved state.
    pub final_ratio: f64,
    /// Largest displacement increment magnitude of a group, in metres.
    pub max_increment: f64,
    /// Phase times.
    pub timings: ImplicitTimings,
}

/// Solves linear elastic equilibrium of the current state directly and moves the state
/// there (positions, stresses, zero velocities, forces and reactions), with the default
/// [`ImplicitOptions`]: kernel stress update, corrections to an unbalanced ratio of
/// 1e-10, sequential factorisation (the result does not depend on the thread count);
/// `passes` runs the element passes.
///
/// Has the signature of [`ImplicitSolve`](crate::stage::ImplicitSolve), for the stage
/// runner. See the [module docs](self) for the method.
///
/// # Errors
/// [`CoreError::Implicit`] if an element's material is not linear elastic, if the supports
/// do not prevent rigid motion (singular stiffness), if the solved displacement inverts an
/// element, or if the factorisation runs out of memory or index range; positions,
/// velocities and stresses are then unchanged. [`CoreError::InvertedElement`] if the state given is already inverted.
pub fn solve_elastic_equilibrium(model: &Model, state: &mut State, passes: Par) -> Result<()> {
    let options = ImplicitOptions {
        passes,
        ..ImplicitOptions::default()
    };
    solve_elastic_equilibrium_with(model, state, &options).map(|_| ())
}

/// [`solve_elastic_equilibrium`] with explicit options; returns what the solve did.
///
/// # Errors
/// As [`solve_elastic_equilibrium`].
pub fn solve_elastic_equilibrium_with(
    model: &Model,
    state: &mut State,
    options: &ImplicitOptions,
) -> Result<ImplicitReport> {
    let t0 = Instant::now();
    check_materials(model)?;
    let mut solver = Solver::new(model, options.passes);
    solver.prepare(model, state)?;

    let mut report = ImplicitReport {
        initial_ratio: measure_unbalanced_ratio(model, state),
        ..ImplicitReport::default()
    };
    let dofs = DofMap::new(model);
    report.n_free = dofs.n_free;
    report.n_held = 2 * model.groups.len() - dofs.n_free;
    if dofs.n_free == 0 {
        // Nothing can move: the state is already the solution.
        state.reset_velocity();
        set_reactions(model, state);
        report.final_ratio = measure_unbalanced_ratio(model, state);
        return Ok(report);
    }
    check_supports(model, state, &dofs)?;

    let k = assemble(model, state, &dofs, options.passes)?;
    report.matrix_nnz = k.compute_nnz();
    let k_diag = upper_diagonal(&k);
    report.timings.assemble = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let symbolic = factorize_symbolic_cholesky(
        k.symbolic(),
        Side::Upper,
        SymmetricOrdering::Amd,
        CholeskySymbolicParams::default(),
    )
    .map_err(|e| faer_error("the symbolic factorisation", e))?;
    report.supernodal = matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_));
    report.factor_nnz = symbolic.len_val();
    report.factor_bytes = symbolic.len_val() * std::mem::size_of::<f64>();
    report.timings.symbolic = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    let par = faer_par(options.par);
    let mut values = Vec::new();
    values.try_reserve_exact(symbolic.len_val()).map_err(|_| {
        CoreError::Implicit(format!(
            "out of memory for the Cholesky factor ({} values, {:.2} GB) of {} unknowns; \
             use explicit relaxation for a model this large",
            symbolic.len_val(),
            report.factor_bytes as f64 / 1e9,
            dofs.n_free
        ))
    })?;
    values.resize(symbolic.len_val(), 0.0f64);
    {
        let mut mem = MemBuffer::try_new(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|_| faer_error("the numeric factorisation", FaerError::OutOfMemory))?;
        symbolic
            .factorize_numeric_llt(
                &mut values,
                k.as_ref(),
                Side::Upper,
                LltRegularization::default(),
                par,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|LltError::NonPositivePivot { index }| {
                singular_pivot(model, &dofs, &symbolic, index, None)
            })?;
    }
    drop(k);
    check_pivots(model, &dofs, &symbolic, &values, &k_diag)?;
    drop(k_diag);
    report.timings.numeric = t2.elapsed().as_secs_f64();

    let t3 = Instant::now();
    let llt = LltRef::new(&symbolic, &values);
    let mut solve_mem = MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(1, par))
        .map_err(|_| faer_error("the triangular solves", FaerError::OutOfMemory))?;
    let mut rhs = vec![0.0; dofs.n_free];
    let mut solve = |state: &State, du: &mut Vec<[f64; 2]>| {
        unbalanced_force(model, state, &dofs, &mut rhs);
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut rhs, dofs.n_free, 1),
            par,
            MemStack::new(&mut solve_mem),
        );
        dofs.scatter(&rhs, du);
    };

    let mut du = vec![[0.0; 2]; model.groups.len()];
    let mut total = vec![[0.0; 2]; model.groups.len()];
    solve(state, &mut du);
    let mut trial = state.clone();
    apply_increment(model, &mut trial, &du, options)?;
    solver.prepare(model, &mut trial)?;
    accumulate(&mut total, &du);
    let mut ratio = measure_unbalanced_ratio(model, &trial);
    while report.corrections < options.max_corrections && ratio > options.tolerance {
        solve(&trial, &mut du);
        let mut next = trial.clone();
        if apply_increment(model, &mut next, &du, options).is_err()
            || solver.prepare(model, &mut next).is_err()
        {
            // A correction that inverts an element cannot improve the state.
            break;
        }
        let next_ratio = measure_unbalanced_ratio(model, &next);
        if next_ratio.is_nan() || next_ratio >= ratio {
            // Round-off floor (or no convergence): keep the better state.
            break;
        }
        accumulate(&mut total, &du);
        trial = next;
        report.corrections += 1;
        let stalled = next_ratio > 0.5 * ratio;
        ratio = next_ratio;
        if stalled {
            break;
        }
    }
    trial.reset_velocity();
    set_reactions(model, &mut trial);
    *state = trial;
    report.final_ratio = ratio;
    report.max_increment = total
        .iter()
        .map(|d| (d[0] * d[0] + d[1] * d[1]).sqrt())
        .fold(0.0, f64::max);
    report.timings.solve = t3.elapsed().as_secs_f64();
    Ok(report)
}

fn check_materials(model: &Model) -> Result<()> {
    for (e, &m) in model.element_material.iter().enumerate() {
        let material = model.materials.get(m as usize).ok_or_else(|| {
            CoreError::Implicit(format!(
                "element {e} uses material {m}, which does not exist"
            ))
        })?;
        if !material.is_linear_elastic() {
            return Err(CoreError::Implicit(format!(
                "element {e} has a non-elastic material (material {m}): implicit equilibrium needs linear \
                 elastic materials; use method = \"explicit\""
            )));
        }
    }
    Ok(())
}

fn faer_par(par: Par) -> faer::Par {
    match par {
        Par::Seq => faer::Par::Seq,
        Par::Rayon => faer::Par::rayon(0),
    }
}

fn faer_error(phase: &str, e: FaerError) -> CoreError {
    CoreError::Implicit(match e {
        FaerError::IndexOverflow => format!(
            "{phase} exceeds the 32-bit index range of the sparse solver; \
             use explicit relaxation for a model this large"
        ),
        FaerError::OutOfMemory => {
            format!("out of memory in {phase}; use explicit relaxation for a model this large")
        }
        _ => format!("{phase} failed: {e:?}"),
    })
}

/// Numbering of the free degrees of freedom: group order, x before y.
struct DofMap {
    /// Equation of dof `2g + d`, or -1 if held.
    equation: Vec<i32>,
    /// Dof `2g + d` of each equation.
    dof: Vec<u32>,
    n_free: usize,
}

impl DofMap {
    fn new(model: &Model) -> Self {
        let n = 2 * model.groups.len();
        let mut equation = vec![-1i32; n];
        let mut dof = Vec::with_capacity(n);
        for (g, c) in model.groups.dof.iter().enumerate() {
            for d in 0..2 {
                if c.kind[d] == DofKind::Free {
                    equation[2 * g + d] = dof.len() as i32;
                    dof.push((2 * g + d) as u32);
                }
            }
        }
        let n_free = dof.len();
        DofMap {
            equation,
            dof,
            n_free,
        }
    }

    fn scatter(&self, x: &[f64], out: &mut [[f64; 2]]) {
        for o in out.iter_mut() {
            *o = [0.0; 2];
        }
        for (i, &d) in self.dof.iter().enumerate() {
            out[d as usize / 2][d as usize % 2] = x[i];
        }
    }

    fn describe(&self, model: &Model, equation: usize) -> String {
        let d = self.dof[equation] as usize;
        let g = d / 2;
        let first = model.groups.members_of(g)[0];
        format!(
            "junction {} ({}), element node {first}",
            model.nodes.junction[first as usize],
            if d.is_multiple_of(2) { "x" } else { "y" }
        )
    }
}

/// Unbalanced force of every free dof: members' forces plus gravity.
fn unbalanced_force(model: &Model, state: &State, dofs: &DofMap, out: &mut [f64]) {
    for (i, &d) in dofs.dof.iter().enumerate() {
        let (g, c) = (d as usize / 2, d as usize % 2);
        let mut f = model.groups.mass[g] * model.gravity[c];
        for &en in model.groups.members_of(g) {
            f += state.force[en as usize][c];
        }
        out[i] = f;
    }
}

/// Reactions: what the conditions add to hold each held dof in equilibrium.
fn set_reactions(model: &Model, state: &mut State) {
    for g in 0..model.groups.len() {
        let mass = model.groups.mass[g];
        let mut f = [mass * model.gravity[0], mass * model.gravity[1]];
        for &en in model.groups.members_of(g) {
            let fe = state.force[en as usize];
            f[0] += fe[0];
            f[1] += fe[1];
        }
        for (d, (r, kind)) in state.reaction[g]
            .iter_mut()
            .zip(model.groups.dof[g].kind)
            .enumerate()
        {
            *r = if kind == DofKind::Free { 0.0 } else { -f[d] };
        }
    }
}

fn accumulate(total: &mut [[f64; 2]], du: &[[f64; 2]]) {
    for (t, d) in total.iter_mut().zip(du) {
        t[0] += d[0];
        t[1] += d[1];
    }
}

/// Checks that every connected part of the mesh has held dofs that stop its rigid
/// motions (x, y, rotation): the held dofs' rigid-mode components must have rank 3.
fn check_supports(model: &Model, state: &State, dofs: &DofMap) -> Result<()> {
    let n_groups = model.groups.len();
    // Union-find over groups; elements join their four corners.
    let mut parent: Vec<u32> = (0..n_groups as u32).collect();
    fn find(parent: &mut [u32], mut a: u32) -> u32 {
        while parent[a as usize] != a {
            let p = parent[parent[a as usize] as usize];
            parent[a as usize] = p;
            a = p;
        }
        a
    }
    for e in 0..model.n_elements() {
        let g = &model.nodes.group[4 * e..4 * e + 4];
        let r0 = find(&mut parent, g[0]);
        for &gk in &g[1..] {
            let rk = find(&mut parent, gk);
            if rk != r0 {
                // Smaller id as root keeps the structure deterministic.
                let (lo, hi) = if rk < r0 { (rk, r0) } else { (r0, rk) };
                parent[hi as usize] = lo;
            }
        }
    }
    // Dense part ids, by first group.
    let mut part = vec![u32::MAX; n_groups];
    let mut n_parts = 0usize;
    for g in 0..n_groups {
        let r = find(&mut parent, g as u32) as usize;
        if part[r] == u32::MAX {
            part[r] = n_parts as u32;
            n_parts += 1;
        }
        part[g] = part[r];
    }
    #[derive(Clone, Copy, Default)]
    struct Part {
        count: f64,
        sum: [f64; 2],
        extent: f64,
        gram: [[f64; 3]; 3],
        held: [bool; 2],
        first_element: Option<usize>,
        n_elements: usize,
    }
    let mut parts = vec![Part::default(); n_parts];
    for g in 0..n_groups {
        let p = &mut parts[part[g] as usize];
        let x = state.motion[g].x;
        p.count += 1.0;
        p.sum[0] += x[0];
        p.sum[1] += x[1];
    }
    let centre = |p: &Part| [p.sum[0] / p.count, p.sum[1] / p.count];
    for g in 0..n_groups {
        let p = &mut parts[part[g] as usize];
        let c = centre(p);
        let x = state.motion[g].x;
        p.extent = p.extent.max((x[0] - c[0]).hypot(x[1] - c[1]));
    }
    for g in 0..n_groups {
        let p = &mut parts[part[g] as usize];
        let c = centre(p);
        let x = state.motion[g].x;
        let scale = if p.extent > 0.0 { 1.0 / p.extent } else { 1.0 };
        for d in 0..2 {
            if dofs.equation[2 * g + d] >= 0 {
                continue;
            }
            p.held[d] = true;
            // Rigid modes at this dof: x-translation, y-translation, rotation about the
            // centre (scaled by the part's size).
            let r = if d == 0 {
                [1.0, 0.0, -(x[1] - c[1]) * scale]
            } else {
                [0.0, 1.0, (x[0] - c[0]) * scale]
            };
            for i in 0..3 {
                for j in 0..3 {
                    p.gram[i][j] += r[i] * r[j];
                }
            }
        }
    }
    for e in 0..model.n_elements() {
        let p = &mut parts[part[model.nodes.group[4 * e] as usize] as usize];
        p.first_element.get_or_insert(e);
        p.n_elements += 1;
    }
    for p in &parts {
        if rank3(&p.gram) == 3 {
            continue;
        }
        let what = if !p.held[0] && !p.held[1] {
            "has no supports".to_string()
        } else if !p.held[0] {
            "is free to move in x".to_string()
        } else if !p.held[1] {
            "is free to move in y".to_string()
        } else {
            "is free to rotate (its supports act along one line through one point)".to_string()
        };
        let e = p.first_element.unwrap_or(0);
        return Err(CoreError::Implicit(format!(
            "the stiffness is singular: the model needs supports that prevent rigid motion \
             (the part of the mesh that holds element {e}, {} elements, {what})",
            p.n_elements
        )));
    }
    Ok(())
}

/// Numerical rank of a symmetric positive semi-definite 3x3 matrix (pivoted Cholesky
/// with a relative threshold).
fn rank3(a: &[[f64; 3]; 3]) -> usize {
    let mut a = *a;
    let scale = (0..3).map(|i| a[i][i]).fold(0.0, f64::max);
    if scale.is_nan() || scale <= 0.0 {
        return 0;
    }
    let mut used = [false; 3];
    let mut rank = 0;
    for _ in 0..3 {
        let Some(p) = (0..3)
            .filter(|&i| !used[i])
            .max_by(|&i, &j| a[i][i].total_cmp(&a[j][j]))
        else {
            break;
        };
        let pivot = a[p][p];
        if pivot.is_nan() || pivot <= 1e-9 * scale {
            break;
        }
        used[p] = true;
        rank += 1;
        let row = a[p];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] -= row[i] * row[j] / pivot;
            }
        }
    }
    rank
}

/// The upper triangle of the stiffness of the free dofs, from the element stiffnesses on
/// the current configuration.
fn assemble(
    model: &Model,
    state: &State,
    dofs: &DofMap,
    par: Par,
) -> Result<SparseColMat<Ix, f64>> {
    let n_el = model.n_elements();
    let n_triplets = PAIRS * n_el;
    if dofs.n_free > i32::MAX as usize || n_triplets > i32::MAX as usize {
        return Err(faer_error("the assembly", FaerError::IndexOverflow));
    }
    let mut triplets: Vec<Triplet<i32, i32, f64>> = Vec::new();
    triplets
        .try_reserve_exact(n_triplets)
        .map_err(|_| faer_error("the assembly", FaerError::OutOfMemory))?;
    triplets.resize(n_triplets, Triplet::new(-1, -1, 0.0));
    let fill = |chunk: usize, out: &mut [Triplet<i32, i32, f64>]| {
        let e0 = chunk * ELEMENT_CHUNK;
        for (i, slots) in out.chunks_exact_mut(PAIRS).enumerate() {
            let e = e0 + i;
            let x = state.corners(model, e);
            let c = &model.constants[model.element_material[e] as usize];
            let k = element_stiffness(&x, c);
            let g = &model.nodes.group[4 * e..4 * e + 4];
            let eq = |a: usize| dofs.equation[2 * g[a / 2] as usize + a % 2];
            let mut s = 0;
            // `a`, `b` are element dofs: they index `k` both ways and the equations.
            #[allow(clippy::needless_range_loop)]
            for a in 0..8 {
                let ra = eq(a);
                for b in a..8 {
                    let rb = eq(b);
                    slots[s] = if ra < 0 || rb < 0 {
                        Triplet::new(-1, -1, 0.0)
                    } else {
                        let mut v = if a == b {
                            k[a][a]
                        } else {
                            0.5 * (k[a][b] + k[b][a])
                        };
                        if a != b && ra == rb {
                            // Two corners in one group: both mirrored entries land on
                            // the diagonal.
                            v *= 2.0;
                        }
                        Triplet::new(ra.min(rb), ra.max(rb), v)
                    };
                    s += 1;
                }
            }
        }
    };
    for_each_chunk_mut(par, &mut triplets, PAIRS * ELEMENT_CHUNK, fill);
    SparseColMat::<Ix, f64>::try_new_from_nonnegative_triplets(dofs.n_free, dofs.n_free, &triplets)
        .map_err(|e| match e {
            CreationError::Generic(e) => faer_error("the assembly", e),
            CreationError::OutOfBounds { row, col } => CoreError::Implicit(format!(
                "internal error: stiffness entry ({row}, {col}) out of range"
            )),
        })
}

/// Diagonal of an upper-triangular compressed-column matrix.
fn upper_diagonal(k: &SparseColMat<Ix, f64>) -> Vec<f64> {
    let (col_ptr, row_idx, val) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
    (0..k.ncols())
        .map(|c| {
            (col_ptr[c] as usize..col_ptr[c + 1] as usize)
                .rev()
                .find(|&p| row_idx[p] as usize == c)
                .map_or(0.0, |p| val[p])
        })
        .collect()
}

/// Checks every pivot `L_jj^2` against the diagonal `K_jj` of the same unknown.
fn check_pivots(
    model: &Model,
    dofs: &DofMap,
    symbolic: &SymbolicCholesky<Ix>,
    values: &[f64],
    k_diag: &[f64],
) -> Result<()> {
    let perm = symbolic.perm().map(|p| p.arrays().0);
    let original = |j: usize| perm.map_or(j, |p| p[j] as usize);
    let mut worst: Option<(usize, f64)> = None;
    let mut visit = |j: usize, l: f64| {
        let ratio = l * l / k_diag[original(j)];
        if (ratio.is_nan() || ratio < PIVOT_TOLERANCE) && worst.is_none_or(|(_, w)| ratio < w) {
            worst = Some((j, ratio));
        }
    };
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            let col_ptr = s.col_ptr();
            for j in 0..s.ncols() {
                // The diagonal is the first stored entry of each column of L.
                visit(j, values[col_ptr[j] as usize]);
            }
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let l = SupernodalLltRef::new(s, values);
            for sn in 0..s.n_supernodes() {
                let node = l.supernode(sn);
                let start = node.start();
                let m = node.val();
                for k in 0..m.ncols() {
                    visit(start + k, m[(k, k)]);
                }
            }
        }
    }
    match worst {
        Some((j, ratio)) => Err(singular_pivot(model, dofs, symbolic, j, Some(ratio))),
        None => Ok(()),
    }
}

fn singular_pivot(
    model: &Model,
    dofs: &DofMap,
    symbolic: &SymbolicCholesky<Ix>,
    j: usize,
    ratio: Option<f64>,
) -> CoreError {
    let eq = symbolic.perm().map_or(j, |p| p.arrays().0[j] as usize);
    let size = match ratio {
        Some(r) => format!("pivot {r:.1e} of its diagonal"),
        None => "non-positive pivot".to_string(),
    };
    CoreError::Implicit(format!(
        "the stiffness is singular: the model needs supports that prevent rigid motion; part of it can \
         move without straining (a mechanism, e.g. parts joined at a single point) near {} ({size})",
        dofs.describe(model, eq.min(dofs.n_free.saturating_sub(1)))
    ))
}

/// Moves the groups by `du` and updates the stresses; forces are left for `prepare`.
fn apply_increment(
    model: &Model,
    state: &mut State,
    du: &[[f64; 2]],
    options: &ImplicitOptions,
) -> Result<()> {
    let update = options.stress_update;
    let motion = &state.motion;
    let groups = &model.nodes.group;
    let element =
        |e: usize, stress: &mut [Stress; 4]| -> std::result::Result<(), (usize, u8, f64)> {
            let g = &groups[4 * e..4 * e + 4];
            let mut x0 = [[0.0; 2]; 4];
            let mut d = [[0.0; 2]; 4];
            let mut x1 = [[0.0; 2]; 4];
            for k in 0..4 {
                x0[k] = motion[g[k] as usize].x;
                d[k] = du[g[k] as usize];
                x1[k] = [x0[k][0] + d[k][0], x0[k][1] + d[k][1]];
            }
            let c = &model.constants[model.element_material[e] as usize];
            match update {
                // Linear elastic only (checked on entry): no point state to carry.
                StressUpdate::Kernel => update_element(
                    &x1,
                    &d,
                    1.0,
                    stress,
                    &mut [crate::mohr_coulomb::PointState::default(); 4],
                    &mut [0; 4],
                    &crate::material::MaterialKernel::Elastic(*c),
                )
                .map(|_| ())
                .map_err(|inv| (e, inv.triangle, inv.area)),
                StressUpdate::SmallStrain => {
                    let (de, _) = strain_increments(&triangle_geometry(&x0), &d);
                    for t in 0..4 {
                        let ds = c.elastic_increment(de[t]);
                        for (s, v) in stress[t].iter_mut().zip(ds) {
                            *s += v;
                        }
                    }
                    let g1 = triangle_geometry(&x1);
                    match (0..4).find(|&t| g1.area2[t].is_nan() || g1.area2[t] <= 0.0) {
                        Some(t) => Err((e, t as u8, 0.5 * g1.area2[t])),
                        None => Ok(()),
                    }
                }
            }
        };
    let first_fault = |ci: usize, chunk: &mut [[Stress; 4]]| {
        let mut first = None;
        for (i, s) in chunk.iter_mut().enumerate() {
            if let Err(f) = element(ci * ELEMENT_CHUNK + i, s) {
                first.get_or_insert(f);
            }
        }
        first
    };
    let fault = map_chunks_mut(
        options.passes,
        &mut state.stress,
        ELEMENT_CHUNK,
        first_fault,
    )
    .into_iter()
    .flatten()
    .next();
    if let Some((e, t, area)) = fault {
        return Err(CoreError::Implicit(format!(
            "the solved displacement inverts element {e} (sub-triangle {t} has area {area:.3e} m^2): the elastic \
             displacements are too large for the mesh; check the stiffness and the loads, or use explicit relaxation"
        )));
    }
    for (m, d) in state.motion.iter_mut().zip(du) {
        m.x[0] += d[0];
        m.x[1] += d[1];
    }
    Ok(())
}
