//! Checks of `[[material]]`, `[[curve]]` and `[[boundary]]`.

use super::{components, set_ref, Checker, Refs, Result};
use crate::scenario::schema::{BoundaryTable, CurveTable, MaterialTable, S};
use crate::scenario::spec::{BoundarySpec, CurveSpec, MaterialModel, MaterialSpec, VelocitySpec};

impl Checker<'_> {
    pub(super) fn materials(&self, tables: &[S<MaterialTable>]) -> Result<Vec<MaterialSpec>> {
        tables
            .iter()
            .map(|m| match m.get_ref() {
                MaterialTable::Elastic(e) => {
                    let density = self.positive(&e.density, " (kg/m^3)")?;
                    let young = self.positive(&e.young, " (Pa)")?;
                    let poisson = self.finite(&e.poisson)?;
                    if !(poisson > -1.0 && poisson < 0.5) {
                        return Err(self
                            .src
                            .invalid(
                                e.poisson.span(),
                                format!("must be greater than -1 and less than 0.5, got {poisson}"),
                            )
                            .with_help(
                                "0.5 is the incompressible limit (infinite bulk modulus); use \
                                 e.g. 0.49 for a nearly incompressible material",
                            ));
                    }
                    Ok(MaterialSpec {
                        name: e.name.get_ref().clone(),
                        density,
                        model: MaterialModel::Elastic { young, poisson },
                    })
                }
            })
            .collect()
    }

    pub(super) fn curve(&self, c: &CurveTable) -> Result<CurveSpec> {
        let points = c.points.get_ref();
        if points.len() < 2 {
            return Err(self
                .src
                .invalid(
                    c.points.span(),
                    format!("a curve needs at least 2 points, got {}", points.len()),
                )
                .with_help("write points = [[t0, f0], [t1, f1], ...] with increasing times t"));
        }
        let mut out = Vec::with_capacity(points.len());
        for p in points {
            let p_val = self.finite_array(p)?;
            if let Some(prev) = out.last().map(|q: &[f64; 2]| q[0]) {
                if p_val[0] <= prev {
                    return Err(self.src.invalid(
                        p.span(),
                        format!(
                            "times must increase strictly, but {} follows {prev}",
                            p_val[0]
                        ),
                    ));
                }
            }
            out.push(p_val);
        }
        Ok(CurveSpec {
            name: c.name.get_ref().clone(),
            points: out,
        })
    }

    pub(super) fn boundary(&self, t: &S<BoundaryTable>, refs: &Refs<'_>) -> Result<BoundarySpec> {
        let b = t.get_ref();
        let fix = components(b.fix.as_ref());
        let velocity = match (&b.velocity, &b.velocity_components) {
            (None, None) => {
                if let Some(c) = &b.curve {
                    return Err(self
                        .src
                        .invalid(
                            c.span(),
                            "the curve scales `velocity`, but no velocity is given",
                        )
                        .with_help("add velocity and velocity_components, or remove curve"));
                }
                None
            }
            (Some(v), None) => {
                return Err(self
                    .src
                    .invalid(v.span(), "`velocity` needs `velocity_components`")
                    .with_help("add velocity_components = \"x\", \"y\" or \"xy\" (the components it prescribes)"));
            }
            (None, Some(c)) => {
                return Err(self
                    .src
                    .invalid(c.span(), "`velocity_components` without `velocity`")
                    .with_help("add velocity = [vx, vy], or remove velocity_components"));
            }
            (Some(v), Some(c)) => {
                let comps = components(Some(c));
                if (comps.x && fix.x) || (comps.y && fix.y) {
                    return Err(self
                        .src
                        .invalid(c.span(), "it overlaps `fix`: a component cannot be both fixed and prescribed")
                        .with_help("a fixed component is a prescribed zero velocity: remove it from `fix` or from `velocity_components`"));
                }
                Some(VelocitySpec {
                    value: self.finite_array(v)?,
                    components: comps,
                    curve: self.curve_ref(&b.curve, refs)?,
                })
            }
        };
        if fix.is_empty() && velocity.is_none() {
            let ctx = self.src.at(&t.span()).context;
            return Err(self
                .src
                .error(
                    t.span(),
                    format!("{ctx} neither fixes nor prescribes anything"),
                )
                .with_help(
                    "add fix = \"x\", \"y\" or \"xy\", or velocity with velocity_components",
                ));
        }
        Ok(BoundarySpec {
            nodes: set_ref(&b.nodes),
            elements: b.elements.as_ref().map(set_ref),
            fix,
            velocity,
            stages: self.stage_refs(&b.stages, refs)?,
        })
    }
}
