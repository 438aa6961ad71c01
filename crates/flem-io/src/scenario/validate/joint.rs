//! `[[mesh.joint]]`: the curve a joint runs along and its contact law (the checks that
//! need the mesh, that the curve exists and lies on element edges, are in `build`).

use super::contact::{LawKeys, BARE_LAW};
use super::{set_ref, Checker, Result};
use crate::scenario::schema::{JointTable, S};
use crate::scenario::spec::{JointPath, JointSpec};

impl Checker<'_> {
    pub(super) fn joints(&self, joints: &[S<JointTable>]) -> Result<Vec<JointSpec>> {
        joints.iter().map(|j| self.joint(j)).collect()
    }

    fn joint(&self, table: &S<JointTable>) -> Result<JointSpec> {
        let j = table.get_ref();
        let name = j.name.get_ref();
        let path = match (&j.curve, &j.line) {
            (Some(curve), None) => JointPath::Curve(set_ref(curve)),
            (None, Some(line)) => {
                let [a, b] = line.get_ref().0.map(|p| p.0);
                if !a.iter().chain(&b).all(|x| x.is_finite()) {
                    return Err(self
                        .src
                        .invalid(line.span(), "all coordinates must be finite"));
                }
                if a == b {
                    return Err(self
                        .src
                        .invalid(line.span(), "the two end points are the same point")
                        .with_help("give the joint's two end points, [[x0, y0], [x1, y1]]"));
                }
                JointPath::Line {
                    ends: [a, b],
                    span: line.span(),
                }
            }
            (curve, _) => {
                let both = curve.is_some();
                let span = if both { table.span() } else { j.name.span() };
                let what = if both {
                    "both `curve` and `line`"
                } else {
                    "neither `curve` nor `line`"
                };
                return Err(self
                    .src
                    .error(span, format!("[[mesh.joint]] `{name}` has {what}"))
                    .with_help(
                        "give one: curve = \"name\" (a Gmsh physical curve or an edge set), \
                         or line = [[x0, y0], [x1, y1]] (its end points)",
                    ));
            }
        };
        Ok(JointSpec {
            name: name.clone(),
            span: j.name.span(),
            path,
            law: self.law(LawKeys::from(j), BARE_LAW)?,
        })
    }
}
