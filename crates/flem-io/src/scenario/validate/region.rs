//! Checks of one `[[mesh.region]]`: its kind's keys, divisions, grading and geometry.

use super::{Checker, Names, Result};
use crate::mesh::{Shape, GLOBAL_SET_NAMES};
use crate::scenario::error::ScenarioError;
use crate::scenario::schema::{Fixed, RegionKind, RegionTable, S};
use crate::scenario::spec::RegionSpec;

impl Checker<'_> {
    pub(super) fn region(&self, table: &S<RegionTable>, materials: &Names) -> Result<RegionSpec> {
        let r = table.get_ref();
        let name = r.name.get_ref();
        if name.contains('.') || GLOBAL_SET_NAMES.contains(&name.as_str()) {
            return Err(self
                .src
                .invalid(
                    r.name.span(),
                    format!(
                        "`{name}` cannot name a region (no `.`, and not one of: {})",
                        GLOBAL_SET_NAMES.join(", ")
                    ),
                )
                .with_help("these names are used by the automatic sets; pick another"));
        }
        let material = self.lookup(&r.material, materials)?;
        let [nx, ny] = r.divisions.get_ref().0;
        if nx == 0 || ny == 0 {
            return Err(self.src.invalid(
                r.divisions.span(),
                format!("both must be at least 1, got [{nx}, {ny}]"),
            ));
        }
        let ratio = match &r.ratio {
            None => [1.0, 1.0],
            Some(v) => self.ratio(v, [nx, ny])?,
        };
        let shape = match r.kind.get_ref() {
            RegionKind::Rectangle => self.rectangle(r)?,
            RegionKind::Quad => self.quad(r)?,
            RegionKind::RingSector => self.ring_sector(r)?,
        };
        Ok(RegionSpec {
            name: name.clone(),
            shape,
            divisions: [nx, ny],
            ratio,
            material,
            span: table.span(),
        })
    }

    /// `ratio = [rx, ry]`: positive, and not so far from 1 that the divisions lose the
    /// smallest element.
    fn ratio(&self, v: &S<Fixed<f64, 2>>, divisions: [u32; 2]) -> Result<[f64; 2]> {
        let ratio = self.finite_array(v)?;
        for d in 0..2 {
            if let Err(why) = crate::mesh::check_ratio(divisions[d], ratio[d]) {
                let axis = ["x (side 0 -> 1)", "y (side 1 -> 2)"][d];
                return Err(self
                    .src
                    .invalid(v.span(), format!("entry {d}, along {axis}: {why}"))
                    .with_help(
                        "ratio = [rx, ry] gives each element's size over the previous one's \
                         along each direction; [1.0, 1.0] is uniform",
                    ));
            }
        }
        Ok(ratio)
    }

    /// An error for a key the region's kind needs and does not have.
    fn missing_key(&self, r: &RegionTable, key: &str, kind: &str, keys: &str) -> ScenarioError {
        let ctx = self.src.at(&r.kind.span()).context;
        self.src.error(
            r.kind.span(),
            format!("missing key `{key}` in {ctx}: a {kind} region needs {keys}"),
        )
    }

    fn rectangle(&self, r: &RegionTable) -> Result<Shape> {
        let why = "it is only for kind = \"quad\"";
        let help = "use origin and size for a rectangle, or set kind = \"quad\"";
        self.reject(&r.corners, "corners", why, help)?;
        self.reject(&r.arcs, "arcs", why, help)?;
        self.reject_ring_sector_keys(r, "rectangle")?;
        let keys = "origin = [x, y] and size = [width, height]";
        let origin = r
            .origin
            .as_ref()
            .ok_or_else(|| self.missing_key(r, "origin", "rectangle", keys))?;
        let size = r
            .size
            .as_ref()
            .ok_or_else(|| self.missing_key(r, "size", "rectangle", keys))?;
        let origin = self.finite_array(origin)?;
        let size_v = self.finite_array(size)?;
        if !(size_v[0] > 0.0 && size_v[1] > 0.0) {
            return Err(self.src.invalid(
                size.span(),
                format!(
                    "width and height must be positive, got [{}, {}]",
                    size_v[0], size_v[1]
                ),
            ));
        }
        Ok(Shape::Rectangle {
            origin,
            size: size_v,
        })
    }

    fn quad(&self, r: &RegionTable) -> Result<Shape> {
        let why = "it is only for kind = \"rectangle\"";
        let help = "give the four corners instead, or set kind = \"rectangle\"";
        self.reject(&r.origin, "origin", why, help)?;
        self.reject(&r.size, "size", why, help)?;
        self.reject_ring_sector_keys(r, "quad")?;
        let corners = r.corners.as_ref().ok_or_else(|| {
            self.missing_key(
                r,
                "corners",
                "quad",
                "corners = [[x0, y0], [x1, y1], [x2, y2], [x3, y3]]",
            )
        })?;
        let c = corners.get_ref().0.map(|p| p.0);
        if c.iter().flatten().any(|x| !x.is_finite()) {
            return Err(self
                .src
                .invalid(corners.span(), "all coordinates must be finite"));
        }
        let area = Shape::Quad { corners: c }.signed_area();
        if area <= 0.0 {
            let why = if area < 0.0 {
                format!("the corners are clockwise (signed area {area})")
            } else {
                "the corners enclose no area".to_string()
            };
            return Err(self
                .src
                .invalid(corners.span(), why)
                .with_help("list the four corners counter-clockwise"));
        }
        let Some(arcs) = &r.arcs else {
            return Ok(Shape::Quad { corners: c });
        };
        let radii = self.finite_array(arcs)?;
        if radii == [0.0; 4] {
            return Ok(Shape::Quad { corners: c });
        }
        let shape = Shape::CurvedQuad { corners: c, radii };
        if let Err(why) = shape.mapping() {
            return Err(self.src.invalid(arcs.span(), why).with_help(
                "arcs = [r0, r1, r2, r3] gives side k (corner k -> k + 1) a circular arc of \
                 that radius (0: straight; positive bulges out of the region, negative into \
                 it); the radius must be at least half the distance between the side's corners",
            ));
        }
        Ok(shape)
    }

    fn ring_sector(&self, r: &RegionTable) -> Result<Shape> {
        let why = "it is not a key of kind = \"ring-sector\"";
        let help = "a ring sector is given by center, radii and angles";
        self.reject(&r.origin, "origin", why, help)?;
        self.reject(&r.size, "size", why, help)?;
        self.reject(&r.corners, "corners", why, help)?;
        self.reject(&r.arcs, "arcs", why, help)?;
        let keys = "center = [x, y], radii = [inner, outer] and angles = [start, end] (degrees)";
        let center = r
            .center
            .as_ref()
            .ok_or_else(|| self.missing_key(r, "center", "ring-sector", keys))?;
        let radii = r
            .radii
            .as_ref()
            .ok_or_else(|| self.missing_key(r, "radii", "ring-sector", keys))?;
        let angles = r
            .angles
            .as_ref()
            .ok_or_else(|| self.missing_key(r, "angles", "ring-sector", keys))?;
        let center = self.finite_array(center)?;
        let radii_v = self.finite_array(radii)?;
        let angles_deg = self.finite_array(angles)?;
        if !(radii_v[0] > 0.0 && radii_v[1] > radii_v[0]) {
            return Err(self
                .src
                .invalid(
                    radii.span(),
                    format!(
                        "expected 0 < inner < outer, got [{}, {}]",
                        radii_v[0], radii_v[1]
                    ),
                )
                .with_help(
                    "radii = [inner, outer] in metres; an inner radius of 0 would collapse \
                     the elements at the centre",
                ));
        }
        let sweep = angles_deg[1] - angles_deg[0];
        if !(sweep > 0.0 && sweep < 360.0) {
            return Err(self
                .src
                .invalid(
                    angles.span(),
                    format!(
                        "the end angle must exceed the start angle by more than 0 and less \
                         than 360 degrees, got [{}, {}]",
                        angles_deg[0], angles_deg[1]
                    ),
                )
                .with_help(
                    "angles = [start, end] in degrees, counter-clockwise from +x; \
                     [0.0, 90.0] is a quarter ring",
                ));
        }
        Ok(Shape::RingSector {
            center,
            radii: radii_v,
            angles: angles_deg.map(f64::to_radians),
        })
    }

    fn reject_ring_sector_keys(&self, r: &RegionTable, kind: &str) -> Result<()> {
        let why = "it is only for kind = \"ring-sector\"";
        let help = format!("remove it, or set kind = \"ring-sector\" (a {kind} needs none)");
        self.reject(&r.center, "center", why, &help)?;
        self.reject(&r.radii, "radii", why, &help)?;
        self.reject(&r.angles, "angles", why, &help)
    }
}
