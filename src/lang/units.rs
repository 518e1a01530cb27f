//! The unit system: a dimension algebra over base dimensions, the table of
//! unit names, and conversion of written units to canonical SI values.
//!
//! Angles are a dimension of their own (so `sin(30 m)` is an error and a phase
//! function, 1/sr = 1/rad², is not confused with an attenuation, 1/m). Every
//! value is held in canonical units — m, kg, s, K, rad — and converted back to
//! the scene graph's display units only at lowering.

use std::fmt;

/// Number of base dimensions.
pub const NDIM: usize = 5;
const BASE_NAMES: [&str; NDIM] = ["m", "kg", "s", "K", "rad"];

/// Exponents of (length, mass, time, temperature, angle).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, PartialOrd, Ord)]
pub struct Dim(pub [i8; NDIM]);

/// The largest exponent of a base dimension in any quantity (`m^12` is
/// allowed, `m^99` is not): far beyond physics, well inside `i8`.
pub const MAX_EXPONENT: i32 = 24;

impl Dim {
    pub const NONE: Dim = Dim([0; NDIM]);
    pub const LENGTH: Dim = Dim([1, 0, 0, 0, 0]);
    pub const MASS: Dim = Dim([0, 1, 0, 0, 0]);
    pub const TIME: Dim = Dim([0, 0, 1, 0, 0]);
    pub const TEMPERATURE: Dim = Dim([0, 0, 0, 1, 0]);
    pub const ANGLE: Dim = Dim([0, 0, 0, 0, 1]);
    /// Solid angle: sr = rad².
    pub const SOLID_ANGLE: Dim = Dim([0, 0, 0, 0, 2]);
    /// 1/m: absorption, scattering, attenuation.
    pub const PER_LENGTH: Dim = Dim([-1, 0, 0, 0, 0]);
    /// kg/m³: concentration.
    pub const CONCENTRATION: Dim = Dim([-3, 1, 0, 0, 0]);
    /// m/s.
    pub const SPEED: Dim = Dim([1, 0, -1, 0, 0]);
    /// W = kg m² s⁻³.
    pub const POWER: Dim = Dim([2, 1, -3, 0, 0]);
    /// 1/sr: a phase function.
    pub const PER_SR: Dim = Dim([0, 0, 0, 0, -2]);

    /// Spectral irradiance W m⁻² m⁻¹ (canonical form of W/m²/nm).
    pub const SPECTRAL_IRRADIANCE: Dim = Dim([-1, 1, -3, 0, 0]);
    /// Spectral intensity W sr⁻¹ m⁻¹ (canonical form of W/sr/nm).
    pub const SPECTRAL_INTENSITY: Dim = Dim([1, 1, -3, 0, -2]);
    /// Spectral power W m⁻¹ (canonical form of W/nm).
    pub const SPECTRAL_POWER: Dim = Dim([1, 1, -3, 0, 0]);

    /// Spectral irradiance W m⁻² m⁻¹ (canonical form of W/m²/nm).
    pub fn spectral_irradiance() -> Dim {
        Dim::SPECTRAL_IRRADIANCE
    }
    /// Spectral radiance W m⁻² sr⁻¹ m⁻¹.
    pub fn spectral_radiance() -> Dim {
        Dim::spectral_irradiance().div(Dim::SOLID_ANGLE)
    }
    /// Product.
    #[allow(clippy::should_implement_trait)] // a plain method keeps call sites explicit about dimensions
    pub fn mul(self, o: Dim) -> Dim {
        let mut r = self.0;
        for (a, b) in r.iter_mut().zip(o.0) {
            *a = a.saturating_add(b);
        }
        Dim(r)
    }
    /// Quotient.
    #[allow(clippy::should_implement_trait)]
    pub fn div(self, o: Dim) -> Dim {
        self.mul(o.powi(-1))
    }
    /// Integer power.
    pub fn powi(self, n: i32) -> Dim {
        let mut r = self.0;
        for a in r.iter_mut() {
            *a = (*a as i32)
                .saturating_mul(n)
                .clamp(i8::MIN as i32, i8::MAX as i32) as i8;
        }
        Dim(r)
    }
    /// True when every exponent lies within ±[`MAX_EXPONENT`]. Arithmetic
    /// saturates rather than wraps, so a dimension that ran away stays out of
    /// this range and is refused instead of coming back as a wrong unit.
    pub fn in_range(self) -> bool {
        self.0
            .iter()
            .all(|e| (e.unsigned_abs() as i32) <= MAX_EXPONENT)
    }
    /// True when dimensionless.
    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }
    /// Dimensionless or a plain angle (radians are a ratio): allowed in `sin`, `exp`.
    pub fn is_angle_or_none(self) -> bool {
        self == Dim::NONE || self == Dim::ANGLE
    }
}

impl fmt::Display for Dim {
    /// Writes the dimension in the units a user would expect: `1/m`, `m/s`,
    /// `W/m^2/sr/nm`-like forms are written from the base units, e.g. `kg/m^3`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(name) = named_dim(*self) {
            return f.write_str(name);
        }
        let mut num = Vec::new();
        let mut den = Vec::new();
        for (i, &e) in self.0.iter().enumerate() {
            let n = BASE_NAMES[i];
            let (list, e) = if e > 0 { (&mut num, e) } else { (&mut den, -e) };
            match e {
                0 => {}
                1 => list.push(n.to_string()),
                _ => list.push(format!("{n}^{e}")),
            }
        }
        if num.is_empty() && den.is_empty() {
            return f.write_str("1 (dimensionless)");
        }
        let mut s = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("·")
        };
        for d in den {
            s.push('/');
            s.push_str(&d);
        }
        f.write_str(&s)
    }
}

/// Friendly names for dimensions with a recognisable SI unit.
fn named_dim(d: Dim) -> Option<&'static str> {
    Some(match d.0 {
        [0, 0, 0, 0, 0] => "1 (dimensionless)",
        [2, 1, -3, 0, 0] => "W",
        [0, 1, -3, 0, 0] => "W/m^2",
        [-1, 1, -3, 0, 0] => "W/m^2/m (spectral irradiance)",
        [-1, 1, -3, 0, -2] => "W/m^2/sr/m (spectral radiance)",
        [0, 1, -3, 0, -2] => "W/m^2/sr",
        [1, 1, -3, 0, 0] => "W/m (spectral power, e.g. W/nm)",
        [1, 1, -3, 0, -2] => "W/sr/m (spectral intensity, e.g. W/sr/nm)",
        [0, 0, 0, 0, 2] => "sr",
        [0, 0, 0, 0, -2] => "1/sr",
        [0, 0, 0, 0, 1] => "an angle (deg or rad)",
        _ => return None,
    })
}

/// A unit: scale to canonical SI, dimension, and an additive offset (only
/// for temperatures on the Celsius scale).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub scale: f64,
    pub dim: Dim,
    pub offset: f64,
}

impl Unit {
    const fn new(scale: f64, dim: Dim) -> Unit {
        Unit {
            scale,
            dim,
            offset: 0.0,
        }
    }
}

const W: Dim = Dim::POWER;
const DEG: f64 = std::f64::consts::PI / 180.0;

/// The unit names the language knows.
pub const UNITS: &[(&str, Unit)] = &[
    ("nm", Unit::new(1e-9, Dim::LENGTH)),
    ("um", Unit::new(1e-6, Dim::LENGTH)),
    ("µm", Unit::new(1e-6, Dim::LENGTH)),
    ("μm", Unit::new(1e-6, Dim::LENGTH)),
    ("mm", Unit::new(1e-3, Dim::LENGTH)),
    ("cm", Unit::new(1e-2, Dim::LENGTH)),
    ("m", Unit::new(1.0, Dim::LENGTH)),
    ("km", Unit::new(1e3, Dim::LENGTH)),
    ("ug", Unit::new(1e-9, Dim::MASS)),
    ("µg", Unit::new(1e-9, Dim::MASS)),
    ("μg", Unit::new(1e-9, Dim::MASS)),
    ("mg", Unit::new(1e-6, Dim::MASS)),
    ("g", Unit::new(1e-3, Dim::MASS)),
    ("kg", Unit::new(1.0, Dim::MASS)),
    ("ms", Unit::new(1e-3, Dim::TIME)),
    ("s", Unit::new(1.0, Dim::TIME)),
    ("min", Unit::new(60.0, Dim::TIME)),
    ("h", Unit::new(3600.0, Dim::TIME)),
    ("Hz", Unit::new(1.0, Dim([0, 0, -1, 0, 0]))),
    ("uW", Unit::new(1e-6, W)),
    ("µW", Unit::new(1e-6, W)),
    ("μW", Unit::new(1e-6, W)),
    ("mW", Unit::new(1e-3, W)),
    ("W", Unit::new(1.0, W)),
    ("kW", Unit::new(1e3, W)),
    ("J", Unit::new(1.0, Dim([2, 1, -2, 0, 0]))),
    ("rad", Unit::new(1.0, Dim::ANGLE)),
    ("mrad", Unit::new(1e-3, Dim::ANGLE)),
    ("deg", Unit::new(DEG, Dim::ANGLE)),
    ("°", Unit::new(DEG, Dim::ANGLE)),
    ("sr", Unit::new(1.0, Dim::SOLID_ANGLE)),
    ("K", Unit::new(1.0, Dim::TEMPERATURE)),
    (
        "degC",
        Unit {
            scale: 1.0,
            dim: Dim::TEMPERATURE,
            offset: 273.15,
        },
    ),
    ("L", Unit::new(1e-3, Dim([3, 0, 0, 0, 0]))),
    ("%", Unit::new(1e-2, Dim::NONE)),
    ("psu", Unit::new(1e-3, Dim::NONE)),
    ("‰", Unit::new(1e-3, Dim::NONE)),
];

/// Looks a unit name up.
pub fn lookup(name: &str) -> Option<Unit> {
    UNITS.iter().find(|(n, _)| *n == name).map(|(_, u)| *u)
}

/// All unit names (for suggestions).
pub fn names() -> impl Iterator<Item = &'static str> {
    UNITS.iter().map(|(n, _)| *n)
}

/// Why a written unit could not be converted.
#[derive(Clone, Debug, PartialEq)]
pub enum UnitError {
    /// A name that is not a unit; index of the factor.
    Unknown(usize),
    /// degC combined with other factors or raised to a power.
    AffineInCompound(usize),
    /// An exponent beyond ±[`MAX_EXPONENT`]; index of the factor.
    Exponent(usize),
}

/// Combines written factors (name, exponent) into one unit. `1` stands for
/// no factor (as in `1/m`).
pub fn combine(factors: &[(String, i32)]) -> Result<Unit, UnitError> {
    let mut scale = 1.0;
    let mut dim = Dim::NONE;
    let mut offset = 0.0;
    for (i, (name, exp)) in factors.iter().enumerate() {
        if name == "1" {
            continue;
        }
        if exp.unsigned_abs() > MAX_EXPONENT as u32 {
            return Err(UnitError::Exponent(i));
        }
        let u = lookup(name).ok_or(UnitError::Unknown(i))?;
        if u.offset != 0.0 {
            if factors.len() != 1 || *exp != 1 {
                return Err(UnitError::AffineInCompound(i));
            }
            offset = u.offset;
        }
        scale *= u.scale.powi(*exp);
        dim = dim.mul(u.dim.powi(*exp));
    }
    if !dim.in_range() {
        return Err(UnitError::Exponent(factors.len() - 1));
    }
    Ok(Unit { scale, dim, offset })
}

/// Converts a value written in `unit` to canonical SI.
pub fn to_canonical(value: f64, unit: Unit) -> f64 {
    value * unit.scale + unit.offset
}

#[cfg(test)]
mod tests {
    use super::*;

    fn u(f: &[(&str, i32)]) -> Unit {
        combine(
            &f.iter()
                .map(|(n, e)| (n.to_string(), *e))
                .collect::<Vec<_>>(),
        )
        .unwrap()
    }

    /// The spectral dimensions written as constants (for the block schemas)
    /// are the products of the base dimensions they stand for.
    #[test]
    fn spectral_constants_are_their_products() {
        let m = Dim::LENGTH;
        assert_eq!(Dim::SPECTRAL_IRRADIANCE, Dim::POWER.div(m.powi(3)));
        assert_eq!(
            Dim::SPECTRAL_INTENSITY,
            Dim::POWER.div(m).div(Dim::SOLID_ANGLE)
        );
        assert_eq!(Dim::SPECTRAL_POWER, Dim::POWER.div(m));
        assert_eq!(
            u(&[("W", 1), ("sr", -1), ("nm", -1)]).dim,
            Dim::SPECTRAL_INTENSITY
        );
    }

    #[test]
    fn compound_units_have_the_right_dimension_and_scale() {
        let sr = u(&[("W", 1), ("m", -2), ("sr", -1), ("nm", -1)]);
        assert_eq!(sr.dim, Dim::spectral_radiance());
        assert!((sr.scale - 1e9).abs() < 1e-3);
        let conc = u(&[("mg", 1), ("m", -3)]);
        assert_eq!(conc.dim, Dim::CONCENTRATION);
        assert!((conc.scale - 1e-6).abs() < 1e-18);
        assert_eq!(u(&[("m", 1), ("s", -1)]).dim, Dim::SPEED);
        assert_eq!(u(&[("1", 1), ("m", -1)]).dim, Dim::PER_LENGTH);
    }

    #[test]
    fn celsius_is_affine_and_only_alone() {
        let c = u(&[("degC", 1)]);
        assert_eq!(to_canonical(20.0, c), 293.15);
        assert!(combine(&[("degC".into(), 1), ("m".into(), -1)]).is_err());
    }

    #[test]
    fn display_names_common_dimensions() {
        assert_eq!(Dim::PER_LENGTH.to_string(), "1/m");
        assert_eq!(Dim::SPEED.to_string(), "m/s");
        assert_eq!(Dim::CONCENTRATION.to_string(), "kg/m^3");
    }
}
