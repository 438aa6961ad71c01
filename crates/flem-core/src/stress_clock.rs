//! The stress clock: how far any corner stress of a separating material may have moved
//! over the steps of one solver. This module is the whole interface between the element
//! pass and the separation check's schedule: the element pass bounds each element's
//! corner-stress change ([`crate::element::update_element_with_drift`]) and reports one
//! [`ChunkDrift`] per element chunk; [`ClockKeeper::finish_step`] adds the step's largest
//! bound to the clock; the check reads the clock as a [`StressClock`] and skips the groups
//! that cannot have reached their trigger since it last evaluated them
//! ([`crate::separation::reach`]).
//!
//! The bound has a cost in the element pass, so the clock starts only once the check has
//! work to skip: after a step that leaves more than [`CLOCK_FRACTION`] of the elements
//! flagged for the check (yielded, or of a material with given bond values). Then it runs
//! for the solver's life. Only the steps change stresses within a stage; anything else
//! that writes them needs a fresh [`crate::separation::CheckScratch`] (as each stage
//! takes).

use std::sync::atomic::{AtomicU64, Ordering};

/// The clock starts once more than this fraction of the elements is flagged for the
/// separation check.
pub(crate) const CLOCK_FRACTION: f64 = 1.0 / 64.0;

/// The clock of a [`crate::Solver`]: the sum over its steps of the largest bound on a
/// corner-stress change [Pa]. Budgets set against one clock hold only for the same
/// solver and while the clock runs forward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressClock {
    /// Which solver's clock this is.
    pub(crate) source: u64,
    /// The running sum [Pa] (infinite once a step met a stress that is not finite).
    pub(crate) total: f64,
}

impl StressClock {
    /// A source id no other solver of this process has.
    pub(crate) fn new_source() -> u64 {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        NEXT.fetch_add(1, Ordering::Relaxed)
    }

    /// Whether budgets set at `earlier` still hold at this clock.
    pub(crate) fn continues(&self, earlier: &StressClock) -> bool {
        self.source == earlier.source && self.total >= earlier.total
    }

    /// The running sum [Pa].
    pub fn total(&self) -> f64 {
        self.total
    }
}

/// What one element chunk of the element pass reports to the clock.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ChunkDrift {
    /// The largest corner-stress change bound [Pa] (while the clock runs).
    pub(crate) bound: f64,
    /// Elements flagged for the separation check (until the clock runs).
    pub(crate) flagged: u32,
}

/// The clock of one solver, and per material what the element pass needs to fill it.
#[derive(Debug)]
pub(crate) struct ClockKeeper {
    /// Per material: whether its elements can separate (the element pass bounds the
    /// corner-stress changes of those only: the separation check reads no other), and
    /// whether they are flagged for the check wherever they are
    /// ([`crate::Model::separation_role`]).
    roles: Vec<(bool, bool)>,
    /// Whether the clock runs.
    runs: bool,
    /// The sum over the steps taken since the clock started of the largest bound.
    total: f64,
    /// Tells this clock from any other's.
    source: u64,
}

impl ClockKeeper {
    /// A clock that has not started.
    pub(crate) fn new() -> Self {
        ClockKeeper {
            roles: Vec::new(),
            runs: false,
            total: 0.0,
            source: StressClock::new_source(),
        }
    }

    /// Sets the materials' roles (after the model changed).
    pub(crate) fn set_roles(&mut self, roles: impl IntoIterator<Item = (bool, bool)>) {
        self.roles.clear();
        self.roles.extend(roles);
    }

    /// Per material: whether it separates, and whether it is flagged everywhere.
    pub(crate) fn roles(&self) -> &[(bool, bool)] {
        &self.roles
    }

    /// Whether the element pass must bound the corner-stress changes.
    pub(crate) fn runs(&self) -> bool {
        self.runs
    }

    /// Ends a step of the element pass over `n_elements` elements, from its chunks'
    /// reports: the clock advances by the largest bound (the same for any thread count),
    /// or, until it runs, starts for the next steps if enough elements are flagged.
    pub(crate) fn finish_step(&mut self, chunks: &[ChunkDrift], n_elements: usize) {
        if self.runs {
            self.total += chunks.iter().fold(0.0f64, |a, d| a.max(d.bound));
        } else {
            let flagged: u64 = chunks.iter().map(|d| u64::from(d.flagged)).sum();
            self.runs = flagged as f64 > CLOCK_FRACTION * n_elements as f64;
        }
    }

    /// The clock, once it runs.
    pub(crate) fn reading(&self) -> Option<StressClock> {
        self.runs.then_some(StressClock {
            source: self.source,
            total: self.total,
        })
    }
}
