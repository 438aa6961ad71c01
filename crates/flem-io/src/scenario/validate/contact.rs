//! `[contact]` and `[[contact.pair]]`.

use super::{Checker, Names, Result};
use crate::scenario::schema::{ContactPairTable, ContactTable, JointTable, S};
use crate::scenario::spec::{ContactLawSpec, ContactSpec};

/// The law keys of a `[contact]`, `[[contact.pair]]` or `[[mesh.joint]]` table.
pub(super) struct LawKeys<'a> {
    normal_stiffness: &'a Option<S<f64>>,
    shear_stiffness: &'a Option<S<f64>>,
    friction: &'a Option<S<f64>>,
    cohesion: &'a Option<S<f64>>,
    damping_ratio: &'a Option<S<f64>>,
}

/// `LawKeys` of each table type that has the law keys.
macro_rules! law_keys_of {
    ($($table:ty),*) => {$(
        impl<'a> From<&'a $table> for LawKeys<'a> {
            fn from(t: &'a $table) -> Self {
                LawKeys {
                    normal_stiffness: &t.normal_stiffness,
                    shear_stiffness: &t.shear_stiffness,
                    friction: &t.friction,
                    cohesion: &t.cohesion,
                    damping_ratio: &t.damping_ratio,
                }
            }
        }
    )*};
}

law_keys_of!(ContactTable, ContactPairTable, JointTable);

/// The law of a table that gives no key: default stiffnesses, no strength, no damping.
pub(super) const BARE_LAW: ContactLawSpec = ContactLawSpec {
    normal_stiffness: None,
    shear_stiffness: None,
    friction: 0.0,
    cohesion: 0.0,
    damping_ratio: 0.0,
};

impl Checker<'_> {
    pub(super) fn contact(
        &self,
        t: &ContactTable,
        materials: &Names,
    ) -> Result<Option<ContactSpec>> {
        if t.enabled.as_ref().is_some_and(|e| !*e.get_ref()) {
            return Ok(None);
        }
        let law = self.law(LawKeys::from(t), BARE_LAW)?;
        let mut pairs = Vec::new();
        for p in &t.pair {
            let p = p.get_ref();
            let [a, b] = &p.materials.get_ref().0;
            let (a, b) = (self.lookup(a, materials)?, self.lookup(b, materials)?);
            pairs.push((a, b, self.law(LawKeys::from(p), law)?));
        }
        let length = |v: &Option<S<f64>>| v.as_ref().map(|v| self.positive(v, " (m)")).transpose();
        Ok(Some(ContactSpec {
            law,
            pairs,
            margin: length(&t.margin)?,
            depth_limit: length(&t.depth_limit)?,
        }))
    }

    /// The law of `keys`, with `base` for the keys not given.
    pub(super) fn law(&self, keys: LawKeys<'_>, base: ContactLawSpec) -> Result<ContactLawSpec> {
        Ok(ContactLawSpec {
            normal_stiffness: match keys.normal_stiffness {
                Some(k) => Some(self.positive(k, " (Pa, N/m per m of thickness)")?),
                None => base.normal_stiffness,
            },
            shear_stiffness: match keys.shear_stiffness {
                Some(k) => Some(self.in_range(k, 0.0, true, f64::INFINITY, false)?),
                None => base.shear_stiffness,
            },
            friction: match keys.friction {
                Some(f) => self.in_range(f, 0.0, true, 90.0, false)?.to_radians(),
                None => base.friction,
            },
            cohesion: match keys.cohesion {
                Some(c) => self.in_range(c, 0.0, true, f64::INFINITY, false)?,
                None => base.cohesion,
            },
            damping_ratio: match keys.damping_ratio {
                Some(z) => self.in_range(z, 0.0, true, 1.0, false)?,
                None => base.damping_ratio,
            },
        })
    }
}
