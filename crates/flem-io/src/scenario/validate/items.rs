//! Checks of `[[material]]`, `[[curve]]` and `[[boundary]]`.

use super::{components, set_ref, Checker, Refs, Result};
use crate::scenario::schema::{
    BoundaryTable, CurveTable, MaterialTable, MohrCoulombTable, SeparationTable, S,
};
use crate::scenario::spec::{
    BoundarySpec, CurveSpec, MaterialModel, MaterialSpec, SeparationModeSpec, SeparationSpec,
    SeparationTriggerSpec, SofteningSpec, VelocitySpec,
};

/// The largest tension cut-off, `c / tan(phi)` \[Pa\] (`phi` in degrees; infinite for
/// `phi = 0`).
fn max_tension(c: f64, phi_deg: f64) -> f64 {
    if phi_deg > 0.0 {
        c / phi_deg.to_radians().tan()
    } else {
        f64::INFINITY
    }
}

/// A number rounded to 6 significant digits, for messages.
fn short(x: f64) -> String {
    format!("{x:.5e}")
        .parse::<f64>()
        .map_or_else(|_| x.to_string(), |r| r.to_string())
}

impl Checker<'_> {
    pub(super) fn materials(&self, tables: &[S<MaterialTable>]) -> Result<Vec<MaterialSpec>> {
        tables
            .iter()
            .map(|m| match m.get_ref() {
                MaterialTable::Elastic(e) => {
                    let density = self.positive(&e.density, " (kg/m^3)")?;
                    let (young, poisson) = self.elasticity(&e.young, &e.poisson)?;
                    let separation = match &e.separation {
                        None => None,
                        Some(s) => self.elastic_separation(s)?,
                    };
                    Ok(MaterialSpec {
                        name: e.name.get_ref().clone(),
                        density,
                        model: MaterialModel::Elastic { young, poisson },
                        separation,
                    })
                }
                MaterialTable::MohrCoulomb(t) => self.mohr_coulomb(t),
            })
            .collect()
    }

    /// Young's modulus and Poisson's ratio.
    fn elasticity(&self, young: &S<f64>, poisson: &S<f64>) -> Result<(f64, f64)> {
        let young = self.positive(young, " (Pa)")?;
        let nu = self.finite(poisson)?;
        if !(nu > -1.0 && nu < 0.5) {
            return Err(self
                .src
                .invalid(
                    poisson.span(),
                    format!("must be greater than -1 and less than 0.5, got {nu}"),
                )
                .with_help(
                    "0.5 is the incompressible limit (infinite bulk modulus); use e.g. 0.49 \
                     for a nearly incompressible material",
                ));
        }
        Ok((young, nu))
    }

    fn mohr_coulomb(&self, t: &MohrCoulombTable) -> Result<MaterialSpec> {
        let density = self.positive(&t.density, " (kg/m^3)")?;
        let (young, poisson) = self.elasticity(&t.young, &t.poisson)?;
        let (cohesion, friction, tension) = self.strength(&t.cohesion, &t.friction, &t.tension)?;
        let dilation = match &t.dilation {
            None => 0.0,
            Some(d) => {
                let psi = self.finite(d)?;
                if psi < 0.0 {
                    return Err(self
                        .src
                        .invalid(d.span(), format!("must be >= 0 deg, got {psi} deg")));
                }
                if psi > friction {
                    return Err(self
                        .src
                        .invalid(
                            d.span(),
                            format!(
                                "dilation ({psi} deg) must not exceed friction ({friction} deg)"
                            ),
                        )
                        .with_help(
                            "dilation = friction is associated flow; sands and clays usually \
                             have a much smaller dilation (0 for no volume change)",
                        ));
                }
                psi
            }
        };
        let softening = match &t.softening {
            None => None,
            Some(s) => {
                let s = s.get_ref();
                let (rc, rphi, rt) = self.strength(&s.cohesion, &s.friction, &s.tension)?;
                let plastic_strain = self.positive(&s.plastic_strain, "")?;
                // The cut-off is interpolated between the two states: both must be
                // finite or both absent.
                let t0 = tension.unwrap_or(max_tension(cohesion, friction));
                let t1 = rt.unwrap_or(max_tension(rc, rphi));
                if t0.is_finite() != t1.is_finite() {
                    let at = s.tension.as_ref().unwrap_or(&s.friction);
                    return Err(self
                        .src
                        .invalid(
                            at.span(),
                            format!(
                                "with friction {friction} deg and residual friction {rphi} \
                                 deg, one state has a tension cut-off and the other none"
                            ),
                        )
                        .with_help(
                            "a friction angle of 0 has no default tension cut-off: give \
                             `tension` both in the material and in [material.softening], or \
                             in neither",
                        ));
                }
                Some(SofteningSpec {
                    cohesion: rc,
                    friction: rphi.to_radians(),
                    tension: rt,
                    plastic_strain,
                })
            }
        };
        let separation = match &t.separation {
            None => Some(SeparationSpec {
                cohesion: None,
                friction: None,
                tension: None,
                tolerance: 1e-3,
                mode: SeparationModeSpec::Full,
                trigger: SeparationTriggerSpec::Stress,
            }),
            Some(s) => {
                let spec = self.separation(s.get_ref())?;
                if let (Some(sp), None) = (&spec, &softening) {
                    if sp.trigger != SeparationTriggerSpec::Stress {
                        let at = s.get_ref().trigger.as_ref().map_or(s.span(), |t| t.span());
                        return Err(self
                            .src
                            .invalid(
                                at,
                                "the softening trigger needs [material.softening] (it fires \
                                 where a corner has softened to its residual strength)"
                                    .to_string(),
                            )
                            .with_help(
                                "add a [material.softening] table to this material, or write \
                                 `trigger = \"stress\"` (eq. 4, the default)",
                            ));
                    }
                }
                spec
            }
        };
        Ok(MaterialSpec {
            name: t.name.get_ref().clone(),
            density,
            separation,
            model: MaterialModel::MohrCoulomb {
                young,
                poisson,
                cohesion,
                friction: friction.to_radians(),
                dilation: dilation.to_radians(),
                tension,
                softening,
            },
        })
    }

    /// `[material.separation]` of an elastic material: it must give a strength (the
    /// element has none of its own), and a friction angle only with a cohesion (as
    /// [`flem_core::separation::SeparationParams::validate_elastic`]).
    fn elastic_separation(&self, t: &S<SeparationTable>) -> Result<Option<SeparationSpec>> {
        let Some(spec) = self.separation(t.get_ref())? else {
            return Ok(None);
        };
        let table = t.get_ref();
        if spec.trigger != SeparationTriggerSpec::Stress {
            let at = table.trigger.as_ref().map_or(t.span(), |t| t.span());
            return Err(self
                .src
                .invalid(
                    at,
                    "the softening trigger needs a Mohr-Coulomb material with \
                     [material.softening] (an elastic element never yields)"
                        .to_string(),
                )
                .with_help(
                    "remove `trigger`: an elastic material separates by its stress (eq. 4)",
                ));
        }
        match (spec.cohesion, spec.friction, spec.tension) {
            (None, None, None) => Err(self
                .src
                .error(
                    t.span(),
                    "[material.separation] of an elastic material gives no strength \
                     (an elastic element has none of its own to separate at)",
                )
                .with_help(
                    "add `tension = ...` (Pa; a tension cut-off, no shear failure) or \
                     `cohesion = ...` (Pa; with an optional `friction` and `tension`), or \
                     remove the table if the points should never separate",
                )),
            (None, Some(_), _) => Err(self
                .src
                .invalid(
                    table.friction.as_ref().map_or(t.span(), |f| f.span()),
                    "`friction` of an elastic material's separation needs a `cohesion`".to_string(),
                )
                .with_help(
                    "add `cohesion = ...` (Pa) to [material.separation]; write \
                     `cohesion = 0.0` for a cohesionless bond",
                )),
            _ => Ok(Some(spec)),
        }
    }

    /// `[material.separation]`; `None` when `enabled = false`.
    fn separation(&self, t: &SeparationTable) -> Result<Option<SeparationSpec>> {
        if t.enabled.as_ref().is_some_and(|e| !*e.get_ref()) {
            return Ok(None);
        }
        let cohesion = match &t.cohesion {
            None => None,
            Some(v) => {
                let c = self.finite(v)?;
                if c < 0.0 {
                    return Err(self
                        .src
                        .invalid(v.span(), format!("must be >= 0 Pa, got {c}")));
                }
                Some(c)
            }
        };
        let friction = match &t.friction {
            None => None,
            Some(v) => {
                let phi = self.finite(v)?;
                if !(0.0..90.0).contains(&phi) {
                    return Err(self
                        .src
                        .invalid(
                            v.span(),
                            format!("must be at least 0 deg and less than 90 deg, got {phi} deg"),
                        )
                        .with_help("the friction angle is in degrees"));
                }
                Some(phi.to_radians())
            }
        };
        let tension = match &t.tension {
            None => None,
            Some(v) => {
                let x = self.finite(v)?;
                if x < 0.0 {
                    return Err(self
                        .src
                        .invalid(v.span(), format!("must be >= 0 Pa, got {x}")));
                }
                Some(x)
            }
        };
        let tolerance = match &t.tolerance {
            None => 1e-3,
            Some(v) => {
                let x = self.finite(v)?;
                if !(0.0..1.0).contains(&x) {
                    return Err(self
                        .src
                        .invalid(v.span(), format!("must be >= 0 and < 1, got {x}"))
                        .with_help(
                            "the tolerance is relative to the strength; 1e-3 (the default) \
                             lets an averaged nodal stress on the yield surface separate",
                        ));
                }
                x
            }
        };
        let mode = match &t.mode {
            None => SeparationModeSpec::Full,
            Some(m) => match m.get_ref().as_str() {
                "full" => SeparationModeSpec::Full,
                "plane" => SeparationModeSpec::Plane,
                other => {
                    return Err(self
                        .src
                        .invalid(
                            m.span(),
                            format!("unknown separation mode `{other}` (expected \"full\" or \"plane\")"),
                        )
                        .with_help(
                            "\"full\" frees every element node of a failed point; \"plane\" \
                             splits it in two along the failure plane",
                        ));
                }
            },
        };
        let critical_strain = match &t.critical_strain {
            None => None,
            Some(v) => {
                let x = self.finite(v)?;
                if !(x > 0.0) {
                    return Err(self
                        .src
                        .invalid(v.span(), format!("must be > 0, got {x}"))
                        .with_help(
                            "the plastic shear strain of a corner at which its point \
                             separates; leave it out for the softening's `plastic_strain`",
                        ));
                }
                Some(x)
            }
        };
        let trigger = match t.trigger.as_ref().map(|m| (m, m.get_ref().as_str())) {
            None | Some((_, "stress")) => {
                if let Some(v) = &t.critical_strain {
                    return Err(self
                        .src
                        .invalid(
                            v.span(),
                            "`critical_strain` belongs to `trigger = \"softening\"`".to_string(),
                        )
                        .with_help("add `trigger = \"softening\"`, or remove `critical_strain`"));
                }
                SeparationTriggerSpec::Stress
            }
            Some((_, "softening")) => SeparationTriggerSpec::Softening { critical_strain },
            Some((m, _)) => {
                return Err(self
                    .src
                    .invalid(
                        m.span(),
                        format!(
                            "unknown separation trigger `{}` (expected \"stress\" or \"softening\")",
                            m.get_ref()
                        ),
                    )
                    .with_help(
                        "\"stress\" (the default) is eq. 4 on the averaged nodal stress; \
                         \"softening\" fires where an element corner has softened to its \
                         residual strength",
                    ));
            }
        };
        Ok(Some(SeparationSpec {
            cohesion,
            friction,
            tension,
            tolerance,
            mode,
            trigger,
        }))
    }

    /// Cohesion \[Pa\], friction \[deg\] and optional tension cut-off \[Pa\] of one state
    /// (initial or residual).
    fn strength(
        &self,
        cohesion: &S<f64>,
        friction: &S<f64>,
        tension: &Option<S<f64>>,
    ) -> Result<(f64, f64, Option<f64>)> {
        let c = self.finite(cohesion)?;
        if c < 0.0 {
            return Err(self
                .src
                .invalid(cohesion.span(), format!("must be >= 0 Pa, got {c}")));
        }
        let phi = self.finite(friction)?;
        if !(0.0..90.0).contains(&phi) {
            return Err(self
                .src
                .invalid(
                    friction.span(),
                    format!("must be at least 0 deg and less than 90 deg, got {phi} deg"),
                )
                .with_help("the friction angle is in degrees"));
        }
        if phi == 0.0 && c == 0.0 {
            return Err(self
                .src
                .invalid(
                    cohesion.span(),
                    "must be positive when friction is 0 (the material would have no strength)",
                )
                .with_help("give a cohesion > 0 or a friction angle > 0"));
        }
        let t = match tension {
            None => None,
            Some(v) => {
                let t = self.finite(v)?;
                if t < 0.0 {
                    return Err(self
                        .src
                        .invalid(v.span(), format!("must be >= 0 Pa, got {t}")));
                }
                let max = max_tension(c, phi);
                // Relative tolerance: c / tan(phi) written out in the file is rounded.
                if t > max * (1.0 + 1e-12) {
                    return Err(self
                        .src
                        .invalid(
                            v.span(),
                            format!(
                                "tension ({t} Pa) must not exceed cohesion / tan(friction) = \
                                 {} Pa (cohesion {c} Pa, friction {phi} deg)",
                                short(max)
                            ),
                        )
                        .with_help(
                            "the tension cut-off cannot lie beyond the apex of the \
                             Mohr-Coulomb cone; omit `tension` to use the apex",
                        ));
                }
                Some(t)
            }
        };
        Ok((c, phi, t))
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
