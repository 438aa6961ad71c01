//! Circular arcs: the curved sides of mapped blocks.

use std::f64::consts::PI;

/// A circular arc from `center + radius * (cos a, sin a)` at `a = start` to
/// `a = start + sweep` (counter-clockwise where `sweep > 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Arc {
    pub(crate) center: [f64; 2],
    pub(crate) radius: f64,
    pub(crate) start: f64,
    pub(crate) sweep: f64,
}

impl Arc {
    /// The shorter arc of radius `|signed_radius|` from `p` to `q`. A block lists its
    /// corners counter-clockwise, so its inside is on the left of each side: a positive
    /// radius bulges the side out of the block (the centre is on the inside), a negative
    /// one into it.
    ///
    /// # Errors
    /// The reason, when the radius is shorter than half the chord (no circle of that
    /// radius passes through both ends) or the ends coincide.
    pub(crate) fn through(p: [f64; 2], q: [f64; 2], signed_radius: f64) -> Result<Arc, String> {
        let d = [q[0] - p[0], q[1] - p[1]];
        let chord = d[0].hypot(d[1]);
        let radius = signed_radius.abs();
        if !(chord > 0.0) {
            return Err("the arc's two ends are the same point".into());
        }
        if !(radius.is_finite() && radius >= 0.5 * chord) {
            return Err(format!(
                "radius {radius} cannot join ends {chord} apart: it must be at least half \
                 the distance between them ({}), or 0 for a straight side",
                0.5 * chord
            ));
        }
        // Distance from the chord's midpoint to the centre, along the inward normal.
        let rise = (radius * radius - 0.25 * chord * chord).max(0.0).sqrt();
        let inward = [-d[1] / chord, d[0] / chord];
        let side = signed_radius.signum();
        let center = [
            0.5 * (p[0] + q[0]) + side * rise * inward[0],
            0.5 * (p[1] + q[1]) + side * rise * inward[1],
        ];
        let start = (p[1] - center[1]).atan2(p[0] - center[0]);
        let end = (q[1] - center[1]).atan2(q[0] - center[0]);
        // Outward bulge (centre inside): the arc turns counter-clockwise about it.
        let mut sweep = end - start;
        if side > 0.0 && sweep <= 0.0 {
            sweep += 2.0 * PI;
        } else if side < 0.0 && sweep >= 0.0 {
            sweep -= 2.0 * PI;
        }
        Ok(Arc {
            center,
            radius,
            start,
            sweep,
        })
    }

    /// The point at fraction `t` of the arc's length.
    pub(crate) fn point(&self, t: f64) -> [f64; 2] {
        let a = self.start + t * self.sweep;
        [
            self.center[0] + self.radius * a.cos(),
            self.center[1] + self.radius * a.sin(),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_positive_radius_bulges_out_of_a_counter_clockwise_block() {
        // The bottom side of a block above it, bulging down, and the other way.
        let out = Arc::through([0.0, 0.0], [2.0, 0.0], 2.0).unwrap();
        assert!(out.point(0.5)[1] < 0.0);
        let inward = Arc::through([0.0, 0.0], [2.0, 0.0], -2.0).unwrap();
        assert!(inward.point(0.5)[1] > 0.0);
        for arc in [out, inward] {
            for t in [0.0, 0.3, 1.0] {
                let p = arc.point(t);
                let r = (p[0] - arc.center[0]).hypot(p[1] - arc.center[1]);
                approx::assert_relative_eq!(r, 2.0, max_relative = 1e-15);
            }
            let q = arc.point(1.0);
            assert!((q[0] - 2.0).abs() < 1e-15 && q[1].abs() < 1e-15, "{q:?}");
            // The shorter arc: a sixth of the circle.
            approx::assert_relative_eq!(arc.sweep.abs(), PI / 3.0, max_relative = 1e-14);
        }
    }

    #[test]
    fn a_half_circle_is_the_shortest_radius() {
        let arc = Arc::through([0.0, 0.0], [2.0, 0.0], 1.0).unwrap();
        approx::assert_relative_eq!(arc.sweep, PI, max_relative = 1e-15);
        assert!(arc.point(0.5)[1] < -0.999);
        let e = Arc::through([0.0, 0.0], [2.0, 0.0], 0.99).unwrap_err();
        assert!(e.contains("at least half") && e.contains("0.99"), "{e}");
    }
}
