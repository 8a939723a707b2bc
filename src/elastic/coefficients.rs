//! The six coefficients of the H² elastic metric and their named presets.
//!
//! `G_q(h, h) = a0 ∫|h|² + ∫ a1 |dh_m|² + b1 |dh_+|² + c1 |dh_⊥|² + d1 |dh_0|² + a2 ∫|Δ_q h|²`
//! (Su, Bauer, Preston, Laga & Klassen, "Shape analysis of surfaces using general elastic
//! metrics", JMIV 2020; Hartman, Sukurdeep, Klassen, Charon & Bauer, "Elastic shape analysis of
//! surfaces with second-order Sobolev metrics: a comprehensive numerical framework", IJCV 2023),
//! in the split form of docs/elastic.md: `a0` the L² term, `a1` shearing (trace-free symmetric
//! part of `dh`), `b1` stretching (its trace), `c1` the normal part (turning the surface),
//! `d1` the antisymmetric part (rotation within the tangent plane), `a2` the Laplacian term.
//!
//! In JSON (options files, Python's keywords) the coefficients are any of: a preset's name
//! (`"bend"`), the text `"a0,a1,b1,c1,d1,a2"`, six numbers `[a0, a1, b1, c1, d1, a2]`, or an
//! object of any subset of the six names, the others taking the default (`stretch`) preset's
//! values; they are written as the object.

use crate::options::OptionError;
use serde::{Deserialize, Serialize};

crate::named_enum! {
    /// A named choice of the six H² coefficients `(a0, a1, b1, c1, d1, a2)`.
    pub enum Preset: "coefficients", default Stretch {
        /// (1, 1, 10, 0.1, 0, 0): changing area costs 10, shearing 1 and turning the surface 0.1,
        /// so limbs rotate instead of shrinking (the default; first-order, see docs/elastic.md
        /// for why no Laplacian term).
        Stretch = "stretch",
        /// (1, 10, 10, 0.01, 0, 1): stretching and shearing cost a thousand times what turning
        /// does, with the Laplacian term (second order).
        SecondOrder = "second-order",
        /// (0.01, 1, 1, 10, 1, 1): turning the normal costs more than stretching; paths stay
        /// closer to the straight line.
        Bend = "bend",
        /// (1, 1, 1, 0.1, 0, 0): first-order terms only, no Laplacian (the cheapest to solve).
        FirstOrder = "first-order",
        /// (1, 1, 1, 1, 1, 0): L² plus the full Dirichlet energy of the velocity.
        H1 = "h1",
    }
}

/// The coefficients `(a0, a1, b1, c1, d1, a2)` of the H² metric, each finite and ≥ 0, with
/// `a0 > 0` (without it the interior shapes of a path could translate at no cost). Default: the
/// `stretch` preset ([`Preset::default`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Coefficients {
    /// L² term.
    pub a0: f64,
    /// Shearing: the trace-free symmetric part of `dh`.
    pub a1: f64,
    /// Stretching: the trace part of `dh` (change of area).
    pub b1: f64,
    /// The normal part of `dh` (turning of the surface).
    pub c1: f64,
    /// The antisymmetric part of `dh` (rotation within the tangent plane).
    pub d1: f64,
    /// The Laplacian (second-order) term.
    pub a2: f64,
}

impl Default for Coefficients {
    fn default() -> Self {
        Preset::default().coefficients()
    }
}

impl Preset {
    /// The preset's coefficients.
    pub fn coefficients(self) -> Coefficients {
        let c = match self {
            Preset::Stretch => [1.0, 1.0, 10.0, 0.1, 0.0, 0.0],
            Preset::SecondOrder => [1.0, 10.0, 10.0, 0.01, 0.0, 1.0],
            Preset::Bend => [0.01, 1.0, 1.0, 10.0, 1.0, 1.0],
            Preset::FirstOrder => [1.0, 1.0, 1.0, 0.1, 0.0, 0.0],
            Preset::H1 => [1.0, 1.0, 1.0, 1.0, 1.0, 0.0],
        };
        Coefficients::from_array(c)
    }
}

impl Coefficients {
    /// From `[a0, a1, b1, c1, d1, a2]` (not checked; see [`Coefficients::validate`]).
    pub fn from_array(c: [f64; 6]) -> Self {
        Coefficients {
            a0: c[0],
            a1: c[1],
            b1: c[2],
            c1: c[3],
            d1: c[4],
            a2: c[5],
        }
    }

    /// `[a0, a1, b1, c1, d1, a2]`.
    pub(crate) fn to_array(self) -> [f64; 6] {
        [self.a0, self.a1, self.b1, self.c1, self.d1, self.a2]
    }

    /// Checks every coefficient finite and ≥ 0, and `a0 > 0`.
    pub fn validate(&self) -> Result<(), super::ElasticError> {
        Ok(self.check()?)
    }

    /// [`Coefficients::validate`] as the option's own error.
    fn check(&self) -> Result<(), OptionError> {
        let c = self.to_array();
        if c.iter().any(|x| !(x.is_finite() && *x >= 0.0)) || self.a0 <= 0.0 {
            return Err(OptionError::new(
                "coefficients",
                self.to_string(),
                "six finite coefficients a0,a1,b1,c1,d1,a2, all >= 0 and a0 > 0",
            ));
        }
        Ok(())
    }

    /// Parses a preset name or six comma-separated numbers `a0,a1,b1,c1,d1,a2`.
    pub fn parse(s: &str) -> Result<Self, OptionError> {
        if let Ok(p) = s.parse::<Preset>() {
            return Ok(p.coefficients());
        }
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let bad = || {
            OptionError::new(
                "coefficients",
                s,
                format!(
                    "expected a preset ({}) or six numbers a0,a1,b1,c1,d1,a2",
                    Preset::ALL
                        .iter()
                        .map(|p| p.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        };
        if parts.len() != 6 {
            return Err(bad());
        }
        let mut c = [0.0; 6];
        for (x, p) in c.iter_mut().zip(&parts) {
            *x = p.parse().map_err(|_| bad())?;
        }
        let c = Coefficients::from_array(c);
        c.check()?;
        Ok(c)
    }

    /// The preset these coefficients equal, if any.
    pub fn preset(&self) -> Option<Preset> {
        Preset::ALL
            .iter()
            .copied()
            .find(|p| p.coefficients() == *self)
    }
}

/// The object form of [`Coefficients`] in JSON: any subset of the six names, the others from the
/// default preset.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Fields {
    a0: f64,
    a1: f64,
    b1: f64,
    c1: f64,
    d1: f64,
    a2: f64,
}

impl Default for Fields {
    fn default() -> Self {
        let Coefficients {
            a0,
            a1,
            b1,
            c1,
            d1,
            a2,
        } = Coefficients::default();
        Fields {
            a0,
            a1,
            b1,
            c1,
            d1,
            a2,
        }
    }
}

/// Reads a preset's name or `"a0,a1,b1,c1,d1,a2"` ([`Coefficients::parse`]), six numbers, or an
/// object of the six names (see the module documentation); each form is then checked as
/// [`Coefficients::validate`] does.
impl<'de> Deserialize<'de> for Coefficients {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Coefficients;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(
                    "a preset name, \"a0,a1,b1,c1,d1,a2\", six numbers or an object of a0, a1, b1, c1, d1, a2",
                )
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Coefficients, E> {
                Coefficients::parse(s).map_err(E::custom)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Coefficients, A::Error> {
                use serde::de::Error;
                let mut c = [0.0; 6];
                for (i, x) in c.iter_mut().enumerate() {
                    *x = seq
                        .next_element()?
                        .ok_or_else(|| A::Error::invalid_length(i, &"six numbers"))?;
                }
                if seq.next_element::<f64>()?.is_some() {
                    return Err(A::Error::invalid_length(7, &"six numbers"));
                }
                let c = Coefficients::from_array(c);
                c.check().map_err(A::Error::custom)?;
                Ok(c)
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<Coefficients, A::Error> {
                use serde::de::Error;
                let f = Fields::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                let c = Coefficients::from_array([f.a0, f.a1, f.b1, f.c1, f.d1, f.a2]);
                c.check().map_err(A::Error::custom)?;
                Ok(c)
            }
        }
        d.deserialize_any(Visitor)
    }
}

impl std::fmt::Display for Coefficients {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = self.to_array();
        write!(f, "{},{},{},{},{},{}", c[0], c[1], c[2], c[3], c[4], c[5])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_parse_print_and_check() {
        for p in Preset::ALL {
            let c = Coefficients::parse(&p.to_string()).unwrap();
            assert_eq!(c, p.coefficients());
            assert!(c.validate().is_ok());
            assert_eq!(Coefficients::parse(&c.to_string()).unwrap(), c);
            assert_eq!(c.preset(), Some(*p));
        }
        assert_eq!(Coefficients::default(), Preset::Stretch.coefficients());
        let c = Coefficients::parse("1, 2,3,4,5,6").unwrap();
        assert_eq!(c.to_array(), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(c.preset(), None);
        for bad in [
            "",
            "1,2,3",
            "1,2,3,4,5,x",
            "0,1,1,1,1,1",
            "1,-1,1,1,1,1",
            "1,1,1,1,1,inf",
        ] {
            let e = Coefficients::parse(bad).unwrap_err();
            assert_eq!(e.option, "coefficients", "{bad}");
        }
    }
}
