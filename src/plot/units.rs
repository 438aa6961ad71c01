//! Axis labels of a history plot: the history's name with the unit of what its monitor
//! measures, read from the scenario text stored in the output file.

use flem::io::output::H5Reader;
use flem::io::scenario::{MonitorQuantity, Scenario};

/// The unit of a monitor quantity as an axis label shows it (`[m]`, `[N/m]`, ...);
/// counts and ratios say what they are instead.
fn unit(quantity: MonitorQuantity) -> &'static str {
    match quantity {
        MonitorQuantity::Displacement => "[m]",
        MonitorQuantity::Velocity => "[m/s]",
        MonitorQuantity::Stress => "[Pa]",
        // Plane strain: forces and energies are per unit thickness.
        MonitorQuantity::Reaction => "[N/m]",
        MonitorQuantity::KineticEnergy => "[J/m]",
        MonitorQuantity::UnbalancedRatio => "[-]",
        MonitorQuantity::Contacts | MonitorQuantity::Separations => "(count)",
    }
}

/// Labels the axes of the histories of one file.
pub(crate) struct AxisLabels {
    /// `(history name, quantity)` of every `[[monitor]]` of the stored scenario (empty
    /// when the file stores no scenario, or one this version cannot read).
    monitors: Vec<(String, MonitorQuantity)>,
}

impl AxisLabels {
    /// The monitors of the scenario stored in `reader`'s file.
    pub(crate) fn new(reader: &H5Reader) -> AxisLabels {
        let text = &reader.header().scenario;
        // Histories written without a scenario (or by another version of the format)
        // keep their bare names.
        let monitors = Scenario::from_str(text, reader.path())
            .map(|s| {
                s.monitors
                    .into_iter()
                    .map(|m| (m.name, m.quantity))
                    .collect()
            })
            .unwrap_or_default();
        AxisLabels { monitors }
    }

    /// `name [unit]` for a history, `time [s]` and `step` for the sample clocks.
    pub(crate) fn label(&self, name: &str) -> String {
        match name {
            "time" => "time [s]".into(),
            "step" => "step".into(),
            _ => match self.monitors.iter().find(|(n, _)| n == name) {
                Some((_, q)) => format!("{name} {}", unit(*q)),
                None => name.to_string(),
            },
        }
    }
}
