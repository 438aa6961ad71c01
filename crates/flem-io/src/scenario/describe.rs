//! One line per material saying whether its points separate and at what strength, for
//! `flem check` and the header of `flem run`. Separation is on by default for
//! Mohr-Coulomb materials (the method's default), which surprises a user who wanted
//! plasticity only; this line says so and how to turn it off.

use super::spec::{
    MaterialModel, MaterialSpec, SeparationModeSpec, SeparationSpec, SeparationTriggerSpec,
};

/// A material's model and values, as a user wrote them (SI units, angles in degrees), for
/// `flem check` and the header of `flem run`.
pub fn material_summary(model: &MaterialModel) -> String {
    match *model {
        MaterialModel::Elastic { young, poisson } => {
            format!("elastic, E = {young:.4e} Pa, nu = {poisson}")
        }
        MaterialModel::MohrCoulomb {
            young,
            poisson,
            cohesion,
            friction,
            dilation,
            tension,
            softening,
        } => {
            let cut_off = match tension {
                Some(t) => format!("tension cut-off {t:.4e} Pa"),
                None if friction > 0.0 => format!(
                    "tension cut-off {:.4e} Pa (c / tan(phi))",
                    cohesion / friction.tan()
                ),
                None => "no tension cut-off".to_string(),
            };
            let mut line = format!(
                "Mohr-Coulomb, E = {young:.4e} Pa, nu = {poisson}, c = {cohesion:.4e} Pa, \
                 phi = {:.4} deg, dilation {:.4} deg, {cut_off}",
                friction.to_degrees(),
                dilation.to_degrees()
            );
            match softening {
                Some(s) => line.push_str(&format!(
                    "; softening to c = {:.4e} Pa, phi = {:.4} deg{} at a plastic shear strain \
                     of {:.4e}",
                    s.cohesion,
                    s.friction.to_degrees(),
                    s.tension
                        .map_or(String::new(), |t| format!(", tension cut-off {t:.4e} Pa")),
                    s.plastic_strain
                )),
                None => line.push_str("; perfectly plastic"),
            }
            line
        }
    }
}

/// What separates where, for one material: "points separate ... (mode full)", or why
/// they never do, with the key that changes it.
pub fn separation_summary(m: &MaterialSpec) -> String {
    match (&m.model, &m.separation) {
        (MaterialModel::Elastic { .. }, None) => {
            "points never separate (elastic, no [material.separation])".to_string()
        }
        (MaterialModel::MohrCoulomb { .. }, None) => {
            "points never separate ([material.separation] enabled = false)".to_string()
        }
        (
            MaterialModel::MohrCoulomb {
                softening: Some(soft),
                ..
            },
            Some(
                s @ SeparationSpec {
                    trigger: SeparationTriggerSpec::Softening { critical_strain },
                    ..
                },
            ),
        ) => format!(
            "points separate in shear where an element corner has reached the plastic shear \
             strain {:.4e}{} (softening trigger), in tension where the averaged nodal stress \
             reaches the tension cut-off ({}, tolerance {:e}); for plasticity only write \
             [material.separation] enabled = false",
            critical_strain.unwrap_or(soft.plastic_strain),
            if critical_strain.is_none() {
                " (the residual strain of the softening)"
            } else {
                ""
            },
            mode_name(s.mode),
            s.tolerance,
        ),
        (model, Some(s)) => format!(
            "points separate where the averaged nodal stress reaches {} ({}, tolerance {:e}); \
             {}",
            strength(model, s),
            mode_name(s.mode),
            s.tolerance,
            match model {
                MaterialModel::MohrCoulomb { .. } => {
                    "for plasticity only write [material.separation] enabled = false"
                }
                MaterialModel::Elastic { .. } => "set in [material.separation]",
            }
        ),
    }
}

/// The strength values of the criterion: the separation table's where given, else the
/// material's own (marked so). A cohesion or friction given without a tension caps the
/// cut-off at the criterion's apex `c / tan(phi)`, as the check does. An elastic
/// material has no values of its own ([`elastic_strength`]).
fn strength(model: &MaterialModel, s: &SeparationSpec) -> String {
    if let MaterialModel::Elastic { .. } = model {
        return elastic_strength(s);
    }
    let (own_c, own_phi, own_t, softens) = match *model {
        MaterialModel::MohrCoulomb {
            cohesion,
            friction,
            tension,
            softening,
            ..
        } => (
            Some(cohesion),
            Some(friction),
            tension.or_else(|| (friction > 0.0).then(|| cohesion / friction.tan())),
            softening.is_some(),
        ),
        MaterialModel::Elastic { .. } => (None, None, None, false),
    };
    let own = if softens {
        " (the material's, before softening)"
    } else {
        " (the material's)"
    };
    let mark = |given: bool| if given { "" } else { own };
    let c = s.cohesion.or(own_c);
    let phi = s.friction.or(own_phi);
    let apex = match (c, phi) {
        (Some(c), Some(phi)) if phi > 0.0 => Some(c / phi.tan()),
        _ => None,
    };
    let t = match s.tension {
        Some(t) => Some(t),
        None if s.cohesion.is_some() || s.friction.is_some() => match (own_t, apex) {
            (Some(o), Some(a)) => Some(o.min(a)),
            (o, a) => o.or(a),
        },
        None => own_t,
    };
    let mut parts = Vec::new();
    if let Some(c) = c {
        parts.push(format!("c = {c:.6e} Pa{}", mark(s.cohesion.is_some())));
    }
    if let Some(phi) = phi {
        parts.push(format!(
            "phi = {:.4} deg{}",
            phi.to_degrees(),
            mark(s.friction.is_some())
        ));
    }
    match t {
        Some(t) => parts.push(format!(
            "tension cut-off {t:.6e} Pa{}",
            mark(s.tension.is_some() || s.cohesion.is_some() || s.friction.is_some())
        )),
        None => parts.push("no tension cut-off".to_string()),
    }
    parts.join(", ")
}

/// The strength of an elastic material's criterion, built from the table alone as the
/// check builds it: no cohesion is no shear failure (a pure tension cut-off), the
/// friction defaults to 0 and the cut-off to `c / tan(phi)` (none for `phi = 0`).
fn elastic_strength(s: &SeparationSpec) -> String {
    let Some(c) = s.cohesion else {
        // Validation requires a tension where no cohesion is given.
        let t = s.tension.unwrap_or(f64::INFINITY);
        return format!("tension cut-off {t:.6e} Pa (no shear failure: no cohesion given)");
    };
    let phi = s.friction.unwrap_or(0.0);
    let mut parts = vec![
        format!("c = {c:.6e} Pa"),
        format!(
            "phi = {:.4} deg{}",
            phi.to_degrees(),
            if s.friction.is_some() {
                ""
            } else {
                " (default)"
            }
        ),
    ];
    match s.tension {
        Some(t) => parts.push(format!("tension cut-off {t:.6e} Pa")),
        None if phi > 0.0 => parts.push(format!(
            "tension cut-off {:.6e} Pa (c / tan(phi))",
            c / phi.tan()
        )),
        None => parts.push("no tension cut-off".to_string()),
    }
    parts.join(", ")
}

fn mode_name(mode: SeparationModeSpec) -> &'static str {
    match mode {
        SeparationModeSpec::Full => "mode full: every element node freed",
        SeparationModeSpec::Plane => "mode plane: split along the failure plane",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mohr_coulomb(separation: Option<SeparationSpec>) -> MaterialSpec {
        MaterialSpec {
            name: "sand".into(),
            density: 2000.0,
            model: MaterialModel::MohrCoulomb {
                young: 1e7,
                poisson: 0.3,
                cohesion: 1e4,
                friction: 30f64.to_radians(),
                dilation: 0.0,
                tension: None,
                softening: None,
            },
            separation,
        }
    }

    fn own() -> SeparationSpec {
        SeparationSpec {
            cohesion: None,
            friction: None,
            tension: None,
            tolerance: 1e-3,
            mode: SeparationModeSpec::Full,
            trigger: SeparationTriggerSpec::Stress,
        }
    }

    #[test]
    fn a_default_mohr_coulomb_material_says_it_separates_and_how_to_stop_it() {
        let line = separation_summary(&mohr_coulomb(Some(own())));
        // c / tan(30 deg) = 17320.5 Pa, the material's own cut-off.
        assert!(
            line.contains("c = 1.000000e4 Pa (the material's)"),
            "{line}"
        );
        assert!(
            line.contains("phi = 30.0000 deg (the material's)"),
            "{line}"
        );
        assert!(line.contains("tension cut-off 1.732051e4 Pa"), "{line}");
        assert!(line.contains("enabled = false"), "{line}");
    }

    #[test]
    fn a_material_is_described_by_its_values() {
        let line = material_summary(&MaterialModel::Elastic {
            young: 2e7,
            poisson: 0.3,
        });
        assert_eq!(line, "elastic, E = 2.0000e7 Pa, nu = 0.3");
        let mut m = mohr_coulomb(None).model;
        let line = material_summary(&m);
        assert!(
            line.starts_with(
                "Mohr-Coulomb, E = 1.0000e7 Pa, nu = 0.3, c = 1.0000e4 Pa, phi = 30.0000 deg"
            ),
            "{line}"
        );
        assert!(
            line.contains("1.7321e4 Pa (c / tan(phi)); perfectly plastic"),
            "{line}"
        );
        if let MaterialModel::MohrCoulomb { softening, .. } = &mut m {
            *softening = Some(super::super::spec::SofteningSpec {
                cohesion: 0.0,
                friction: 25f64.to_radians(),
                tension: None,
                plastic_strain: 0.04,
            });
        }
        let line = material_summary(&m);
        assert!(
            line.ends_with("softening to c = 0.0000e0 Pa, phi = 25.0000 deg at a plastic shear strain of 4.0000e-2"),
            "{line}"
        );
    }

    #[test]
    fn the_softening_trigger_says_its_critical_strain() {
        let mut m = mohr_coulomb(Some(SeparationSpec {
            trigger: SeparationTriggerSpec::Softening {
                critical_strain: None,
            },
            mode: SeparationModeSpec::Plane,
            ..own()
        }));
        if let MaterialModel::MohrCoulomb { softening, .. } = &mut m.model {
            *softening = Some(super::super::spec::SofteningSpec {
                cohesion: 0.0,
                friction: 30f64.to_radians(),
                tension: None,
                plastic_strain: 0.04,
            });
        }
        let line = separation_summary(&m);
        assert!(
            line.contains("plastic shear strain 4.0000e-2 (the residual strain"),
            "{line}"
        );
        assert!(
            line.contains("softening trigger") && line.contains("mode plane"),
            "{line}"
        );
        if let Some(s) = &mut m.separation {
            s.trigger = SeparationTriggerSpec::Softening {
                critical_strain: Some(0.01),
            };
        }
        let line = separation_summary(&m);
        assert!(
            line.contains("strain 1.0000e-2 (softening trigger)"),
            "{line}"
        );
    }

    #[test]
    fn a_given_cohesion_caps_the_cut_off_at_the_apex_of_its_criterion() {
        let s = SeparationSpec {
            cohesion: Some(2e3),
            ..own()
        };
        let line = separation_summary(&mohr_coulomb(Some(s)));
        // 2000 / tan(30 deg) = 3464.10 Pa < the material's 17320.5 Pa.
        assert!(line.contains("c = 2.000000e3 Pa,"), "{line}");
        assert!(line.contains("tension cut-off 3.464102e3 Pa"), "{line}");
    }

    #[test]
    fn switched_off_and_elastic_materials_say_they_never_separate() {
        assert!(separation_summary(&mohr_coulomb(None)).contains("never separate"));
        let elastic = MaterialSpec {
            model: MaterialModel::Elastic {
                young: 1e7,
                poisson: 0.3,
            },
            ..mohr_coulomb(None)
        };
        assert!(separation_summary(&elastic).contains("never separate (elastic"));
    }

    fn elastic(separation: SeparationSpec) -> MaterialSpec {
        MaterialSpec {
            model: MaterialModel::Elastic {
                young: 1e7,
                poisson: 0.3,
            },
            ..mohr_coulomb(Some(separation))
        }
    }

    #[test]
    fn an_elastic_tension_cut_off_says_it_has_no_shear_failure() {
        let line = separation_summary(&elastic(SeparationSpec {
            tension: Some(2e6),
            ..own()
        }));
        assert!(line.starts_with("points separate"), "{line}");
        assert!(
            line.contains(
                "reaches tension cut-off 2.000000e6 Pa (no shear failure: no cohesion given) ("
            ),
            "{line}"
        );
        assert!(!line.contains("the material's"), "{line}");
        assert!(line.contains("set in [material.separation]"), "{line}");
    }

    #[test]
    fn an_elastic_cohesion_takes_friction_0_or_its_apex_as_the_cut_off() {
        let line = separation_summary(&elastic(SeparationSpec {
            cohesion: Some(1e4),
            ..own()
        }));
        assert!(
            line.contains("c = 1.000000e4 Pa, phi = 0.0000 deg (default), no tension cut-off"),
            "{line}"
        );
        let line = separation_summary(&elastic(SeparationSpec {
            cohesion: Some(1e4),
            friction: Some(30f64.to_radians()),
            ..own()
        }));
        // 1e4 / tan(30 deg) = 17320.5 Pa.
        assert!(
            line.contains("phi = 30.0000 deg, tension cut-off 1.732051e4 Pa (c / tan(phi))"),
            "{line}"
        );
    }
}
