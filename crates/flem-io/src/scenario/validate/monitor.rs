//! `[[monitor]]`: histories sampled during the run.

use std::collections::HashMap;
use std::path::PathBuf;

use super::{line_column, set_ref, Checker, Result};
use crate::scenario::schema::{MonitorTable, S};
use crate::scenario::spec::{MonitorQuantity, MonitorSpec, MonitorTarget, MonitorTargetKind};

/// Default sampling interval of a monitor, in steps.
pub const DEFAULT_MONITOR_EVERY_STEPS: u64 = 10;

impl Checker<'_> {
    pub(super) fn monitors(&self, tables: &[S<MonitorTable>]) -> Result<Vec<MonitorSpec>> {
        self.names(tables.iter().map(|t| &t.get_ref().name), "monitor")?;
        let mut csv_first: HashMap<&str, usize> = HashMap::new();
        for t in tables {
            if let Some(csv) = &t.get_ref().csv {
                let path = csv.get_ref().as_str();
                if let Some(&first) = csv_first.get(path) {
                    let (line, _) = line_column(self.src.text, first);
                    return Err(self
                        .src
                        .invalid(
                            csv.span(),
                            format!("another monitor already writes `{path}` (on line {line})"),
                        )
                        .with_help("give every monitor its own CSV file"));
                }
                csv_first.insert(path, csv.span().start);
            }
        }
        tables.iter().map(|t| self.monitor(t)).collect()
    }

    fn monitor(&self, table: &S<MonitorTable>) -> Result<MonitorSpec> {
        let t = table.get_ref();
        let name = t.name.get_ref();
        if !crate::output::names::valid_name(name) {
            return Err(self
                .src
                .invalid(
                    t.name.span(),
                    format!(
                        "`{name}` cannot name a history: it must start with a letter or `_` \
                         and have only letters, digits, `_` and `-`, at most 64 characters"
                    ),
                )
                .with_help("e.g. name = \"top_displacement\""));
        }
        let quantity = *t.quantity.get_ref();
        let qname = quantity.file_name();
        let kind = quantity.target_kind();
        let context = self.src.at(&table.span()).context;

        // The target: none for whole-model quantities, exactly one of the allowed keys
        // otherwise.
        let target = match kind {
            MonitorTargetKind::Model => {
                let why = format!("`{qname}` is a whole-model quantity");
                let help = "remove it (the quantity has no target, component or reduce)";
                self.reject(&t.nodes, "nodes", &why, help)?;
                self.reject(&t.elements, "elements", &why, help)?;
                self.reject(&t.point, "point", &why, help)?;
                self.reject(&t.component, "component", &why, help)?;
                self.reject(&t.reduce, "reduce", &why, help)?;
                MonitorTarget::Model
            }
            MonitorTargetKind::Points | MonitorTargetKind::Elements => {
                let (set_key, other_key, other) = if kind == MonitorTargetKind::Points {
                    ("nodes", "elements", &t.elements)
                } else {
                    ("elements", "nodes", &t.nodes)
                };
                let what = if kind == MonitorTargetKind::Points {
                    "a node set"
                } else {
                    "an element set"
                };
                self.reject(
                    other,
                    other_key,
                    &format!("`{qname}` is sampled on {what} or at a point"),
                    &format!("use {set_key} = \"...\" ({what}) or point = [x, y]"),
                )?;
                let set = if kind == MonitorTargetKind::Points {
                    &t.nodes
                } else {
                    &t.elements
                };
                match (set, &t.point) {
                    (Some(_), Some(p)) => {
                        return Err(self
                            .src
                            .error(
                                p.span(),
                                format!(
                                    "`{set_key}` and `point` are exclusive in {context}: \
                                     give one target"
                                ),
                            )
                            .with_help(format!("remove `point` or `{set_key}`")));
                    }
                    (Some(s), None) => {
                        if kind == MonitorTargetKind::Points {
                            MonitorTarget::Nodes(set_ref(s))
                        } else {
                            MonitorTarget::Elements(set_ref(s))
                        }
                    }
                    (None, Some(p)) => MonitorTarget::Point {
                        at: self.finite_array(p)?,
                        span: p.span(),
                    },
                    (None, None) => {
                        return Err(self
                            .src
                            .error(
                                table.span(),
                                format!(
                                    "missing target in {context}: `{qname}` needs \
                                     `{set_key}` ({what}) or `point`"
                                ),
                            )
                            .with_help(format!("add {set_key} = \"...\" or point = [x, y]")));
                    }
                }
            }
        };

        let allowed = quantity.components();
        let expected = allowed
            .iter()
            .map(|c| format!("\"{}\"", c.file_name()))
            .collect::<Vec<_>>()
            .join(", ");
        let component = match (&t.component, allowed.is_empty()) {
            (_, true) => None,
            (Some(c), false) => {
                let c_value = *c.get_ref();
                if !allowed.contains(&c_value) {
                    return Err(self
                        .src
                        .invalid(
                            c.span(),
                            format!(
                                "`{}` is not a component of `{qname}` (expected one of: \
                                 {expected})",
                                c_value.file_name()
                            ),
                        )
                        .with_help(component_help(quantity)));
                }
                Some(c_value)
            }
            (None, false) => {
                return Err(self
                    .src
                    .error(
                        table.span(),
                        format!(
                            "missing key `component` in {context}: `{qname}` needs one of \
                             {expected}"
                        ),
                    )
                    .with_help(format!("add component = \"{}\"", allowed[0].file_name())));
            }
        };
        let reduce = t
            .reduce
            .as_ref()
            .map_or(quantity.default_reduce(), |r| *r.get_ref());
        let every_steps = match &t.every_steps {
            None => DEFAULT_MONITOR_EVERY_STEPS,
            Some(n) if *n.get_ref() >= 1 => *n.get_ref(),
            Some(n) => {
                return Err(self.src.invalid(n.span(), "must be at least 1, got 0"));
            }
        };
        let csv = match &t.csv {
            None => None,
            Some(c) if c.get_ref().trim().is_empty() => {
                return Err(self
                    .src
                    .invalid(c.span(), "the file name is empty")
                    .with_help("omit `csv` to write the history only to the output file"));
            }
            Some(c) => Some(PathBuf::from(c.get_ref())),
        };
        Ok(MonitorSpec {
            name: name.clone(),
            quantity,
            target,
            component,
            reduce,
            every_steps,
            csv,
        })
    }
}

fn component_help(quantity: MonitorQuantity) -> &'static str {
    match quantity {
        MonitorQuantity::Stress => {
            "stress components: xx, yy, xy, zz (tension positive), mises (von Mises), mean \
             ((sxx + syy + szz) / 3)"
        }
        _ => "vector components: x, y, magnitude",
    }
}
