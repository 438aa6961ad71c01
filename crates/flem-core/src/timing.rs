//! Where the wall-clock time of a run goes: one accumulator per stage of the step (and
//! per pass between steps), off unless asked for, so an untimed run reads no clock.

use std::time::{Duration, Instant};

/// A timed part of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Strain rates, stresses and corner forces of every element.
    ElementPass,
    /// Gather of the junctions' forces, damping, conditions and the central-difference
    /// update (eqs. 1-3).
    Integration,
    /// Pressures and nodal forces.
    ExternalLoads,
    /// Edge-to-node contact forces.
    Contact,
    /// The separation check between steps, and where points separate the regrouping
    /// and the observer's record of the events.
    Separation,
    /// The direct solve of an implicit equilibrium stage.
    ImplicitSolve,
    /// Frames, monitors, progress and checkpoints (timed by the driver of the run).
    Output,
}

impl Phase {
    /// Every phase, in the order of the step.
    pub const ALL: [Phase; 7] = [
        Phase::ElementPass,
        Phase::Integration,
        Phase::ExternalLoads,
        Phase::Contact,
        Phase::Separation,
        Phase::ImplicitSolve,
        Phase::Output,
    ];

    /// Name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Phase::ElementPass => "element pass",
            Phase::Integration => "gather and integration",
            Phase::ExternalLoads => "external loads",
            Phase::Contact => "contact",
            Phase::Separation => "separation check",
            Phase::ImplicitSolve => "implicit solve",
            Phase::Output => "output",
        }
    }
}

/// Wall-clock time summed per [`Phase`]. Disabled (the default) it never reads the clock.
#[derive(Debug, Clone, Default)]
pub struct PhaseTimes {
    enabled: bool,
    total: [Duration; Phase::ALL.len()],
}

impl PhaseTimes {
    /// Accumulators, reading the clock only when `enabled`.
    pub fn new(enabled: bool) -> Self {
        PhaseTimes {
            enabled,
            ..PhaseTimes::default()
        }
    }

    /// Starts or stops reading the clock; the times so far stay.
    pub fn set_enabled(&mut self, enabled: bool) {
        self.enabled = enabled;
    }

    /// Whether the clock is read.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// The start of a timed part (`None` when disabled).
    #[inline]
    pub fn start(&self) -> Option<Instant> {
        self.enabled.then(Instant::now)
    }

    /// Adds the time since `since` to `phase` and returns now, the start of the next
    /// part (one clock read per part).
    #[inline]
    pub fn lap(&mut self, phase: Phase, since: Option<Instant>) -> Option<Instant> {
        let since = since?;
        let now = Instant::now();
        self.total[phase as usize] += now - since;
        Some(now)
    }

    /// The time of `phase` so far.
    pub fn get(&self, phase: Phase) -> Duration {
        self.total[phase as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disabled_times_stay_zero_and_enabled_ones_add_up() {
        let mut off = PhaseTimes::new(false);
        assert!(off.start().is_none());
        let started = off.start();
        assert!(off.lap(Phase::Contact, started).is_none());
        assert!(Phase::ALL.iter().all(|&p| off.get(p) == Duration::ZERO));

        let mut on = PhaseTimes::new(true);
        let t0 = on.start().unwrap();
        std::thread::sleep(Duration::from_millis(2));
        let t1 = on.lap(Phase::Contact, Some(t0)).unwrap();
        on.lap(Phase::Output, Some(t1));
        assert_eq!(on.get(Phase::Contact), t1 - t0);
        assert!(on.get(Phase::Contact) >= Duration::from_millis(2));
        assert_eq!(on.get(Phase::ElementPass), Duration::ZERO);
    }

    #[test]
    fn every_phase_has_its_own_slot_and_name() {
        for (i, p) in Phase::ALL.iter().enumerate() {
            assert_eq!(*p as usize, i);
        }
        let mut names: Vec<_> = Phase::ALL.iter().map(|p| p.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Phase::ALL.len());
    }
}
