//! The geometry of a structured block and its map from the unit square: bilinear for
//! straight sides, transfinite (Coons) where sides are circular arcs, polar for a ring
//! sector.

use std::f64::consts::PI;

use super::arc::Arc;
use super::polygon_area;

/// Geometry of a region. Its corners are counter-clockwise; side `k` runs from corner
/// `k` to corner `k + 1`, and the parameter `xi` runs along side 0, `eta` along side 1.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Axis-aligned rectangle.
    Rectangle {
        /// Lower-left corner `[x, y]`, metres.
        origin: [f64; 2],
        /// `[width, height]`, metres, both positive.
        size: [f64; 2],
    },
    /// Four-sided region with straight sides, meshed by bilinear (transfinite) mapping.
    Quad {
        /// Corners, counter-clockwise. Divisions `nx` run along corner 0 -> 1, `ny`
        /// along corner 1 -> 2.
        corners: [[f64; 2]; 4],
    },
    /// Four-sided region whose sides may be circular arcs, meshed by transfinite
    /// (Coons) mapping; the points of an arc side lie on the arc.
    CurvedQuad {
        /// Corners, counter-clockwise, as for [`Shape::Quad`].
        corners: [[f64; 2]; 4],
        /// Per side `k` (corner `k` -> `k + 1`): 0 for a straight side, else the arc's
        /// radius, metres: positive bulges out of the region, negative into it (the
        /// shorter arc through the two corners). At least half the side's chord.
        radii: [f64; 4],
    },
    /// Ring sector (a quarter annulus, for example) about `center`: side 0 is the
    /// straight side at the start angle (inner to outer radius), side 1 the outer arc,
    /// side 2 the straight side at the end angle, side 3 the inner arc. Divisions run
    /// radially (along side 0) and around (along side 1).
    RingSector {
        /// Centre `[x, y]`, metres.
        center: [f64; 2],
        /// `[inner, outer]` radius, metres, `0 < inner < outer`.
        radii: [f64; 2],
        /// `[start, end]` angle, radians, counter-clockwise from +x, with
        /// `0 < end - start < 2 pi`.
        angles: [f64; 2],
    },
}

/// Names of the sides of a ring sector, in side order, beside the generic
/// [`SIDE_NAMES`](super::SIDE_NAMES).
pub const RING_SECTOR_SIDE_NAMES: [&str; 4] = ["start", "outer", "end", "inner"];

impl Shape {
    /// The four corners, counter-clockwise, starting at the "bottom-left" one.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        match *self {
            Shape::Rectangle { origin: o, size: s } => [
                o,
                [o[0] + s[0], o[1]],
                [o[0] + s[0], o[1] + s[1]],
                [o[0], o[1] + s[1]],
            ],
            Shape::Quad { corners } | Shape::CurvedQuad { corners, .. } => corners,
            Shape::RingSector {
                center,
                radii: [r0, r1],
                angles: [a0, a1],
            } => [
                polar(center, r0, a0),
                polar(center, r1, a0),
                polar(center, r1, a1),
                polar(center, r0, a1),
            ],
        }
    }

    /// Signed area of the corner polygon (positive when counter-clockwise), m².
    pub fn signed_area(&self) -> f64 {
        polygon_area(&self.corners())
    }

    /// Names the region's sides get besides `bottom`, `right`, `top`, `left`.
    pub fn side_aliases(&self) -> Option<[&'static str; 4]> {
        match self {
            Shape::RingSector { .. } => Some(RING_SECTOR_SIDE_NAMES),
            _ => None,
        }
    }

    /// The map from the unit square, after checking what only the curved shapes need
    /// (radii, angles, arcs that can join their corners).
    pub(crate) fn mapping(&self) -> Result<Mapping, String> {
        match *self {
            Shape::Rectangle { .. } | Shape::Quad { .. } => Ok(Mapping::Bilinear(self.corners())),
            Shape::CurvedQuad { corners, radii } => {
                let mut sides = [Side::Straight; 4];
                for k in 0..4 {
                    let r = radii[k];
                    if !r.is_finite() {
                        return Err(format!("the radius of side {k} must be finite, got {r}"));
                    }
                    if r != 0.0 {
                        let arc =
                            Arc::through(corners[k], corners[(k + 1) % 4], r).map_err(|why| {
                                format!("side {k} (corner {k} -> {}): {why}", (k + 1) % 4)
                            })?;
                        sides[k] = Side::Arc(arc);
                    }
                }
                Ok(Mapping::Coons { corners, sides })
            }
            Shape::RingSector {
                center,
                radii: [r0, r1],
                angles: [a0, a1],
            } => {
                if !(center.iter().all(|v| v.is_finite()) && r1.is_finite()) {
                    return Err("the centre and radii must be finite".into());
                }
                if !(r0 > 0.0 && r1 > r0) {
                    return Err(format!(
                        "radii must be 0 < inner < outer, got [{r0}, {r1}] (an inner radius \
                         of 0 would collapse the elements at the centre)"
                    ));
                }
                let sweep = a1 - a0;
                if !(sweep > 0.0 && sweep < 2.0 * PI) {
                    return Err(format!(
                        "the end angle must exceed the start angle by more than 0 and less \
                         than 360 degrees, got [{}, {}] degrees",
                        a0.to_degrees(),
                        a1.to_degrees()
                    ));
                }
                Ok(Mapping::Polar {
                    center,
                    radii: [r0, r1],
                    angles: [a0, a1],
                })
            }
        }
    }
}

/// One side of a [`Shape::CurvedQuad`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Side {
    Straight,
    Arc(Arc),
}

/// A shape's map from the unit square `(xi, eta)`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Mapping {
    Bilinear([[f64; 2]; 4]),
    Coons {
        corners: [[f64; 2]; 4],
        sides: [Side; 4],
    },
    Polar {
        center: [f64; 2],
        radii: [f64; 2],
        angles: [f64; 2],
    },
}

impl Mapping {
    /// The point at `(xi, eta)` of the unit square. Points with a parameter at 0 or 1
    /// are put on the side itself (on the arc, or at the corner exactly), not
    /// interpolated, so that they lie on it up to the rounding of one sine and cosine.
    pub(crate) fn point(&self, xi: f64, eta: f64) -> [f64; 2] {
        match self {
            Mapping::Bilinear(c) => bilinear(c, xi, eta),
            Mapping::Coons { corners: c, sides } => {
                let side = |k: usize, t: f64| side_point(c, sides, k, t);
                if eta == 0.0 {
                    return side(0, xi);
                }
                if xi == 1.0 {
                    return side(1, eta);
                }
                if eta == 1.0 {
                    return side(2, 1.0 - xi);
                }
                if xi == 0.0 {
                    return side(3, 1.0 - eta);
                }
                // X = (1-eta) S0(xi) + eta S2(1-xi) + (1-xi) S3(1-eta) + xi S1(eta)
                //     - bilinear(corners): each side enters once, the corners' double
                //     count is taken off.
                let (b, r, t, l) = (
                    side(0, xi),
                    side(1, eta),
                    side(2, 1.0 - xi),
                    side(3, 1.0 - eta),
                );
                let corner = bilinear(c, xi, eta);
                let mut p = [0.0; 2];
                for d in 0..2 {
                    p[d] =
                        (1.0 - eta) * b[d] + eta * t[d] + (1.0 - xi) * l[d] + xi * r[d] - corner[d];
                }
                p
            }
            Mapping::Polar {
                center,
                radii: [r0, r1],
                angles: [a0, a1],
            } => polar(*center, lerp(*r0, *r1, xi), lerp(*a0, *a1, eta)),
        }
    }
}

/// Point at fraction `t` along side `k` (from corner `k` to `k + 1`): the corners
/// exactly at the ends.
fn side_point(c: &[[f64; 2]; 4], sides: &[Side; 4], k: usize, t: f64) -> [f64; 2] {
    let (p, q) = (c[k], c[(k + 1) % 4]);
    if t == 0.0 {
        return p;
    }
    if t == 1.0 {
        return q;
    }
    match &sides[k] {
        Side::Straight => [lerp(p[0], q[0], t), lerp(p[1], q[1], t)],
        Side::Arc(arc) => arc.point(t),
    }
}

/// `a + t (b - a)`, exactly `b` at `t = 1`.
fn lerp(a: f64, b: f64, t: f64) -> f64 {
    if t == 1.0 {
        b
    } else {
        a + t * (b - a)
    }
}

fn polar(center: [f64; 2], r: f64, a: f64) -> [f64; 2] {
    [center[0] + r * a.cos(), center[1] + r * a.sin()]
}

/// Bilinear map of the unit square onto the quadrilateral `c`.
fn bilinear(c: &[[f64; 2]; 4], xi: f64, eta: f64) -> [f64; 2] {
    let w = [
        (1.0 - xi) * (1.0 - eta),
        xi * (1.0 - eta),
        xi * eta,
        (1.0 - xi) * eta,
    ];
    let mut p = [0.0; 2];
    for (wk, ck) in w.iter().zip(c) {
        p[0] += wk * ck[0];
        p[1] += wk * ck[1];
    }
    p
}
