//! The moon's position, disk and phase (a moonlit scene's second disk source).
//!
//! Position: J. Meeus, *Astronomical Algorithms*, 2nd ed., Willmann-Bell, 1998,
//! ch. 47 (after the ELP-2000/82 theory of Chapront-Touzé & Chapront), truncated:
//! all 60 terms of Table 47.A (longitude, distance) and the 30 largest of
//! Table 47.B (latitude), with the additive A₁/A₂/A₃ terms. Meeus quotes 10″ in
//! longitude and 4″ in latitude for the full tables; the truncation adds < 0.003°
//! in latitude. Nutation and obliquity: ch. 22 (low-accuracy nutation, 0.5″);
//! sidereal time: Eq. 12.4; then topocentric coordinates by subtracting the
//! observer's geocentric position (IAU 1976 ellipsoid, a = 6378.14 km,
//! f = 1/298.257, Meeus ch. 11) and alt-azimuth (Eqs. 13.5–13.6), with optional
//! refraction by Sæmundsson's formula (Eq. 16.4).
//!
//! Phase: the Sun's low-precision position (Meeus ch. 25, 0.01°) gives the
//! geocentric elongation ψ (Eq. 48.2) and the phase angle i (Eq. 48.3), with
//! illuminated fraction k = (1 + cos i)/2 (Eq. 48.1).
//!
//! Irradiance: **no lunar irradiance data exist in this project**, so
//! [`lunar_irradiance_factor_placeholder`] is a labelled placeholder (a Lambert
//! sphere of fixed geometric albedo), not a model of the Moon's reflectance.

use crate::optics::sun::{Atmosphere, Observer, UtcDateTime};
use std::f64::consts::PI;

/// Mean lunar radius, km (IAU).
pub const MOON_RADIUS_KM: f64 = 1737.4;
/// Equatorial radius of the Earth, km (IAU 1976, as used by Meeus).
pub const EARTH_RADIUS_KM: f64 = 6378.14;
/// Earth flattening (IAU 1976).
const EARTH_FLATTENING: f64 = 1.0 / 298.257;
/// Astronomical unit, km.
pub const AU_KM: f64 = 149_597_870.7;
/// Mean Earth–Moon centre distance, km: the constant term of Δ in Meeus
/// ch. 47 (used where a scene gives the moon's place without a date).
pub const MEAN_DISTANCE_KM: f64 = 385_000.56;

fn sin_d(x: f64) -> f64 {
    x.to_radians().sin()
}
fn cos_d(x: f64) -> f64 {
    x.to_radians().cos()
}
fn wrap360(x: f64) -> f64 {
    x.rem_euclid(360.0)
}

/// Meeus Table 47.A: multiples of D, M, M′, F; Σl coefficient (1e-6 °), Σr
/// coefficient (1e-3 km).
#[rustfmt::skip]
const TABLE_47A: [(i8, i8, i8, i8, i32, i32); 60] = [
    (0, 0, 1, 0, 6288774, -20905355), (2, 0, -1, 0, 1274027, -3699111),
    (2, 0, 0, 0, 658314, -2955968), (0, 0, 2, 0, 213618, -569925),
    (0, 1, 0, 0, -185116, 48888), (0, 0, 0, 2, -114332, -3149),
    (2, 0, -2, 0, 58793, 246158), (2, -1, -1, 0, 57066, -152138),
    (2, 0, 1, 0, 53322, -170733), (2, -1, 0, 0, 45758, -204586),
    (0, 1, -1, 0, -40923, -129620), (1, 0, 0, 0, -34720, 108743),
    (0, 1, 1, 0, -30383, 104755), (2, 0, 0, -2, 15327, 10321),
    (0, 0, 1, 2, -12528, 0), (0, 0, 1, -2, 10980, 79661),
    (4, 0, -1, 0, 10675, -34782), (0, 0, 3, 0, 10034, -23210),
    (4, 0, -2, 0, 8548, -21636), (2, 1, -1, 0, -7888, 24208),
    (2, 1, 0, 0, -6766, 30824), (1, 0, -1, 0, -5163, -8379),
    (1, 1, 0, 0, 4987, -16675), (2, -1, 1, 0, 4036, -12831),
    (2, 0, 2, 0, 3994, -10445), (4, 0, 0, 0, 3861, -11650),
    (2, 0, -3, 0, 3665, 14403), (0, 1, -2, 0, -2689, -7003),
    (2, 0, -1, 2, -2602, 0), (2, -1, -2, 0, 2390, 10056),
    (1, 0, 1, 0, -2348, 6322), (2, -2, 0, 0, 2236, -9884),
    (0, 1, 2, 0, -2120, 5751), (0, 2, 0, 0, -2069, 0),
    (2, -2, -1, 0, 2048, -4950), (2, 0, 1, -2, -1773, 4130),
    (2, 0, 0, 2, -1595, 0), (4, -1, -1, 0, 1215, -3958),
    (0, 0, 2, 2, -1110, 0), (3, 0, -1, 0, -892, 3258),
    (2, 1, 1, 0, -810, 2616), (4, -1, -2, 0, 759, -1897),
    (0, 2, -1, 0, -713, -2117), (2, 2, -1, 0, -700, 2354),
    (2, 1, -2, 0, 691, 0), (2, -1, 0, -2, 596, 0),
    (4, 0, 1, 0, 549, -1423), (0, 0, 4, 0, 537, -1117),
    (4, -1, 0, 0, 520, -1571), (1, 0, -2, 0, -487, -1739),
    (2, 1, 0, -2, -399, 0), (0, 0, 2, -2, -381, -4421),
    (1, 1, 1, 0, 351, 0), (3, 0, -2, 0, -340, 0),
    (4, 0, -3, 0, 330, 0), (2, -1, 2, 0, 327, 0),
    (0, 2, 1, 0, -323, 1165), (1, 1, -1, 0, 299, 0),
    (2, 0, 3, 0, 294, 0), (2, 0, -1, -2, 0, 8752),
];

/// Meeus Table 47.B, the 30 largest terms: multiples of D, M, M′, F; Σb
/// coefficient (1e-6 °).
#[rustfmt::skip]
const TABLE_47B: [(i8, i8, i8, i8, i32); 30] = [
    (0, 0, 0, 1, 5128122), (0, 0, 1, 1, 280602), (0, 0, 1, -1, 277693),
    (2, 0, 0, -1, 173237), (2, 0, -1, 1, 55413), (2, 0, -1, -1, 46271),
    (2, 0, 0, 1, 32573), (0, 0, 2, 1, 17198), (2, 0, 1, -1, 9266),
    (0, 0, 2, -1, 8822), (2, -1, 0, -1, 8216), (2, 0, -2, -1, 4324),
    (2, 0, 1, 1, 4200), (2, 1, 0, -1, -3359), (2, -1, -1, 1, 2463),
    (2, -1, 0, 1, 2211), (2, -1, -1, -1, 2065), (0, 1, -1, -1, -1870),
    (4, 0, -1, -1, 1828), (0, 1, 0, 1, -1794), (0, 0, 0, 3, -1749),
    (0, 1, -1, 1, -1565), (1, 0, 0, 1, -1491), (0, 1, 1, 1, -1475),
    (0, 1, 1, -1, -1410), (0, 1, 0, -1, -1344), (1, 0, 0, -1, -1335),
    (0, 0, 3, 1, 1107), (4, 0, 0, -1, 1021), (4, 0, -1, 1, 833),
];

/// Geocentric ecliptic position of the Moon, mean equinox of date.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoonEcliptic {
    /// Geometric longitude λ, degrees [0, 360).
    pub longitude_deg: f64,
    /// Latitude β, degrees.
    pub latitude_deg: f64,
    /// Earth–Moon centre distance Δ, km.
    pub distance_km: f64,
}

/// Meeus ch. 47 at Julian Ephemeris Day `jde` (truncated as the module says).
pub fn moon_ecliptic(jde: f64) -> MoonEcliptic {
    let t = (jde - 2_451_545.0) / 36_525.0;
    let (t2, t3, t4) = (t * t, t * t * t, t * t * t * t);
    let lp = 218.316_447_7 + 481_267.881_234_21 * t - 0.001_578_6 * t2 + t3 / 538_841.0
        - t4 / 65_194_000.0;
    let d = 297.850_192_1 + 445_267.111_403_4 * t - 0.001_881_9 * t2 + t3 / 545_868.0
        - t4 / 113_065_000.0;
    let m = 357.529_109_2 + 35_999.050_290_9 * t - 0.000_153_6 * t2 + t3 / 24_490_000.0;
    let mp = 134.963_396_4 + 477_198.867_505_5 * t + 0.008_741_4 * t2 + t3 / 69_699.0
        - t4 / 14_712_000.0;
    let f = 93.272_095_0 + 483_202.017_523_3 * t - 0.003_653_9 * t2 - t3 / 3_526_000.0
        + t4 / 863_310_000.0;
    let a1 = 119.75 + 131.849 * t;
    let a2 = 53.09 + 479_264.290 * t;
    let a3 = 313.45 + 481_266.484 * t;
    let e = 1.0 - 0.002_516 * t - 0.000_007_4 * t2;
    let efac = |mm: i8| match mm.abs() {
        1 => e,
        2 => e * e,
        _ => 1.0,
    };
    let arg = |cd: i8, cm: i8, cmp: i8, cf: i8| {
        (cd as f64 * d + cm as f64 * m + cmp as f64 * mp + cf as f64 * f).to_radians()
    };
    let (mut sl, mut sr, mut sb) = (0.0, 0.0, 0.0);
    for &(cd, cm, cmp, cf, l, r) in TABLE_47A.iter() {
        let a = arg(cd, cm, cmp, cf);
        sl += l as f64 * efac(cm) * a.sin();
        sr += r as f64 * efac(cm) * a.cos();
    }
    for &(cd, cm, cmp, cf, b) in TABLE_47B.iter() {
        sb += b as f64 * efac(cm) * arg(cd, cm, cmp, cf).sin();
    }
    sl += 3958.0 * sin_d(a1) + 1962.0 * sin_d(lp - f) + 318.0 * sin_d(a2);
    sb += -2235.0 * sin_d(lp)
        + 382.0 * sin_d(a3)
        + 175.0 * sin_d(a1 - f)
        + 175.0 * sin_d(a1 + f)
        + 127.0 * sin_d(lp - mp)
        - 115.0 * sin_d(lp + mp);
    MoonEcliptic {
        longitude_deg: wrap360(lp + sl / 1e6),
        latitude_deg: sb / 1e6,
        distance_km: MEAN_DISTANCE_KM + sr / 1e3,
    }
}

/// Nutation in longitude Δψ and obliquity Δε, and the true obliquity ε, in
/// degrees (Meeus ch. 22, the 0.5″ low-accuracy series, Eq. 22.2).
pub fn nutation_obliquity(jde: f64) -> (f64, f64, f64) {
    let t = (jde - 2_451_545.0) / 36_525.0;
    let om = 125.044_52 - 1_934.136_261 * t;
    let l = 280.466_5 + 36_000.769_8 * t;
    let lp = 218.316_5 + 481_267.881_3 * t;
    let dpsi = (-17.20 * sin_d(om) - 1.32 * sin_d(2.0 * l) - 0.23 * sin_d(2.0 * lp)
        + 0.21 * sin_d(2.0 * om))
        / 3600.0;
    let deps = (9.20 * cos_d(om) + 0.57 * cos_d(2.0 * l) + 0.10 * cos_d(2.0 * lp)
        - 0.09 * cos_d(2.0 * om))
        / 3600.0;
    let eps0 = 23.0 + 26.0 / 60.0 + 21.448 / 3600.0
        - (46.8150 * t + 0.00059 * t * t - 0.001813 * t * t * t) / 3600.0;
    (dpsi, deps, eps0 + deps)
}

/// Mean sidereal time at Greenwich, degrees, for Julian Day `jd` (UT)
/// (Meeus Eq. 12.4).
pub fn mean_sidereal_time_deg(jd: f64) -> f64 {
    let t = (jd - 2_451_545.0) / 36_525.0;
    wrap360(
        280.460_618_37 + 360.985_647_366_29 * (jd - 2_451_545.0) + 0.000_387_933 * t * t
            - t * t * t / 38_710_000.0,
    )
}

/// Ecliptic (λ, β) → equatorial (α, δ), degrees (Meeus Eqs. 13.3–13.4).
pub fn ecliptic_to_equatorial(lon_deg: f64, lat_deg: f64, eps_deg: f64) -> (f64, f64) {
    let (l, b, e) = (
        lon_deg.to_radians(),
        lat_deg.to_radians(),
        eps_deg.to_radians(),
    );
    let ra = (l.sin() * e.cos() - b.tan() * e.sin()).atan2(l.cos());
    let dec = (b.sin() * e.cos() + b.cos() * e.sin() * l.sin())
        .clamp(-1.0, 1.0)
        .asin();
    (wrap360(ra.to_degrees()), dec.to_degrees())
}

/// Hour angle H, declination δ and latitude φ → (altitude, azimuth clockwise
/// from north), degrees (Meeus Eqs. 13.5–13.6; his azimuth from south + 180°).
pub fn alt_az(hour_angle_deg: f64, dec_deg: f64, lat_deg: f64) -> (f64, f64) {
    let (h, d, p) = (
        hour_angle_deg.to_radians(),
        dec_deg.to_radians(),
        lat_deg.to_radians(),
    );
    let az_south = h.sin().atan2(h.cos() * p.sin() - d.tan() * p.cos());
    let alt = (p.sin() * d.sin() + p.cos() * d.cos() * h.cos())
        .clamp(-1.0, 1.0)
        .asin();
    (alt.to_degrees(), wrap360(az_south.to_degrees() + 180.0))
}

/// Sun's apparent geocentric longitude (degrees, of date) and distance (km),
/// Meeus ch. 25 low precision (0.01°).
pub fn sun_low_precision(jde: f64) -> (f64, f64) {
    let t = (jde - 2_451_545.0) / 36_525.0;
    let l0 = 280.466_46 + 36_000.769_83 * t + 0.000_303_2 * t * t;
    let m = 357.529_11 + 35_999.050_29 * t - 0.000_153_7 * t * t;
    let e = 0.016_708_634 - 0.000_042_037 * t - 0.000_000_126_7 * t * t;
    let c = (1.914_602 - 0.004_817 * t - 0.000_014 * t * t) * sin_d(m)
        + (0.019_993 - 0.000_101 * t) * sin_d(2.0 * m)
        + 0.000_289 * sin_d(3.0 * m);
    let nu = m + c;
    let r_au = 1.000_001_018 * (1.0 - e * e) / (1.0 + e * cos_d(nu));
    let om = 125.04 - 1_934.136 * t;
    (
        wrap360(l0 + c - 0.005_69 - 0.004_78 * sin_d(om)),
        r_au * AU_KM,
    )
}

/// Phase angle i (degrees, 0 = full) from the Moon's geocentric (λ, β, Δ) and
/// the Sun's (λ₀, R): cos ψ = cos β cos(λ − λ₀), tan i = R sin ψ/(Δ − R cos ψ)
/// (Meeus Eqs. 48.2–48.3).
pub fn phase_angle_deg(moon: &MoonEcliptic, sun_lon_deg: f64, sun_dist_km: f64) -> f64 {
    let cpsi =
        (cos_d(moon.latitude_deg) * cos_d(moon.longitude_deg - sun_lon_deg)).clamp(-1.0, 1.0);
    let psi = cpsi.acos();
    (sun_dist_km * psi.sin())
        .atan2(moon.distance_km - sun_dist_km * cpsi)
        .to_degrees()
}

/// The Moon as seen by an observer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoonPosition {
    /// Topocentric zenith angle, degrees (apparent if an atmosphere was given).
    pub zenith_deg: f64,
    /// Azimuth, degrees clockwise from north.
    pub azimuth_deg: f64,
    /// Topocentric distance, km.
    pub distance_km: f64,
    /// Angular radius of the disk, degrees: asin(R☾/distance).
    pub angular_radius_deg: f64,
    /// Phase angle i, degrees (0 full, 180 new).
    pub phase_angle_deg: f64,
    /// Illuminated fraction of the disk, (1 + cos i)/2.
    pub illuminated_fraction: f64,
    /// Sun–Earth distance at the time, km (for the irradiance scaling).
    pub sun_distance_km: f64,
}

impl MoonPosition {
    /// True when the whole disk is below the horizon.
    pub fn is_below_horizon(&self) -> bool {
        self.zenith_deg - self.angular_radius_deg > 90.0
    }
}

/// Sæmundsson's refraction (Meeus Eq. 16.4), arcmin → degrees, for a true
/// altitude h (degrees), scaled by P/1010 · 283/(273 + T).
fn refraction_deg(h: f64, atm: &Atmosphere) -> f64 {
    if h < -1.0 {
        return 0.0;
    }
    let r = 1.02 / ((h + 10.3 / (h + 5.11)).to_radians()).tan();
    r / 60.0 * (atm.pressure_mbar / 1010.0) * (283.0 / (273.0 + atm.temperature_c))
}

/// Topocentric position and phase of the Moon. `delta_t_s`: TT − UT1 in
/// seconds, None to estimate. Errors for an invalid date or coordinates.
pub fn moon_position(
    t: &UtcDateTime,
    obs: &Observer,
    delta_t_s: Option<f64>,
) -> Result<MoonPosition, String> {
    if !(-90.0..=90.0).contains(&obs.latitude_deg) {
        return Err(format!("latitude {} is not in [−90, 90]", obs.latitude_deg));
    }
    if !(-180.0..=180.0).contains(&obs.longitude_deg) {
        return Err(format!(
            "longitude {} is not in [−180, 180]",
            obs.longitude_deg
        ));
    }
    if !obs.elevation_m.is_finite() {
        return Err("observer elevation must be finite".into());
    }
    let jd = t.julian_day()?;
    let dt = match delta_t_s {
        Some(d) if d.is_finite() => d,
        Some(d) => return Err(format!("ΔT = {d} s must be finite")),
        None => t.estimated_delta_t()?,
    };
    let jde = jd + dt / 86_400.0;
    let moon = moon_ecliptic(jde);
    let (dpsi, _deps, eps) = nutation_obliquity(jde);
    let (ra, dec) = ecliptic_to_equatorial(moon.longitude_deg + dpsi, moon.latitude_deg, eps);
    // Geocentric equatorial vectors (km) of the Moon and the observer.
    let theta = mean_sidereal_time_deg(jd) + dpsi * cos_d(eps) + obs.longitude_deg;
    let mv = [
        moon.distance_km * cos_d(dec) * cos_d(ra),
        moon.distance_km * cos_d(dec) * sin_d(ra),
        moon.distance_km * sin_d(dec),
    ];
    let b_over_a = 1.0 - EARTH_FLATTENING;
    let phi = obs.latitude_deg.to_radians();
    let u = (b_over_a * phi.tan()).atan();
    let hr = obs.elevation_m / 1000.0 / EARTH_RADIUS_KM;
    let rho_sin = b_over_a * u.sin() + hr * phi.sin();
    let rho_cos = u.cos() + hr * phi.cos();
    let ov = [
        EARTH_RADIUS_KM * rho_cos * cos_d(theta),
        EARTH_RADIUS_KM * rho_cos * sin_d(theta),
        EARTH_RADIUS_KM * rho_sin,
    ];
    let tv = [mv[0] - ov[0], mv[1] - ov[1], mv[2] - ov[2]];
    let dist = (tv[0] * tv[0] + tv[1] * tv[1] + tv[2] * tv[2]).sqrt();
    let ra_t = tv[1].atan2(tv[0]).to_degrees();
    let dec_t = (tv[2] / dist).clamp(-1.0, 1.0).asin().to_degrees();
    let (mut alt, az) = alt_az(theta - ra_t, dec_t, obs.latitude_deg);
    if let Some(atm) = &obs.atmosphere {
        alt += refraction_deg(alt, atm);
    }
    let (sun_lon, sun_dist) = sun_low_precision(jde);
    let i = phase_angle_deg(&moon, sun_lon, sun_dist);
    Ok(MoonPosition {
        zenith_deg: 90.0 - alt,
        azimuth_deg: az,
        distance_km: dist,
        angular_radius_deg: (MOON_RADIUS_KM / dist).asin().to_degrees(),
        phase_angle_deg: i,
        illuminated_fraction: (1.0 + cos_d(i)) / 2.0,
        sun_distance_km: sun_dist,
    })
}

/// Geometric albedo used by the placeholder (visual geometric albedo of the
/// Moon, ≈ 0.12; e.g. Allen's *Astrophysical Quantities*).
pub const PLACEHOLDER_GEOMETRIC_ALBEDO: f64 = 0.12;

/// **PLACEHOLDER — not a lunar irradiance model.** No lunar reflectance or
/// irradiance data exist in this project. This returns the ratio of lunar to
/// solar (1 au) irradiance for a Lambert sphere of geometric albedo
/// [`PLACEHOLDER_GEOMETRIC_ALBEDO`], spectrally flat:
///
///   E☾/E☉(1 au) = p (R☾/Δ)² Φ(i) (1 au / r)²,  Φ(i) = (sin i + (π − i) cos i)/π,
///
/// (≈ 2.4e-6 at full moon, the right order for the Moon's ~0.25 lx against the
/// Sun's ~1e5 lx) with i the phase angle, Δ the Earth–Moon and r the Sun–Earth
/// distance. The real Moon is not Lambertian (opposition surge, limb darkening)
/// and its albedo varies from ~0.07 (UV) to ~0.2 (NIR); replace this with a
/// measured model (e.g. ROLO, H. H. Kieffer, T. C. Stone, Astron. J. 129,
/// 2887–2901, 2005) when data are available. Scenes using it must be labelled
/// as using a placeholder.
pub fn lunar_irradiance_factor_placeholder(
    phase_angle_deg: f64,
    moon_distance_km: f64,
    sun_distance_km: f64,
) -> f64 {
    if !(moon_distance_km > 0.0 && sun_distance_km > 0.0 && phase_angle_deg.is_finite()) {
        return 0.0;
    }
    let i = phase_angle_deg.abs().min(180.0).to_radians();
    let phi = (i.sin() + (PI - i) * i.cos()) / PI;
    let r = AU_KM / sun_distance_km;
    PLACEHOLDER_GEOMETRIC_ALBEDO
        * (MOON_RADIUS_KM / moon_distance_km).powi(2)
        * phi.max(0.0)
        * r
        * r
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Meeus Example 47.a: 1992 April 12, 0h TD (JDE 2448724.5):
    /// λ = 133.162655°, β = −3.229126°, Δ = 368409.7 km; apparent λ = 133.167265°,
    /// ε = 23.440636°, α = 134.688470°, δ = 13.768368°.
    #[test]
    fn meeus_example_47a() {
        let jde = 2_448_724.5;
        let m = moon_ecliptic(jde);
        assert!(
            (m.longitude_deg - 133.162_655).abs() < 0.001,
            "λ {}",
            m.longitude_deg
        );
        assert!(
            (m.latitude_deg + 3.229_126).abs() < 0.003,
            "β {}",
            m.latitude_deg
        );
        assert!(
            (m.distance_km - 368_409.7).abs() < 1.0,
            "Δ {}",
            m.distance_km
        );
        let (dpsi, _, eps) = nutation_obliquity(jde);
        assert!((m.longitude_deg + dpsi - 133.167_265).abs() < 0.001);
        assert!((eps - 23.440_636).abs() < 1e-4, "ε {eps}");
        let (ra, dec) = ecliptic_to_equatorial(m.longitude_deg + dpsi, m.latitude_deg, eps);
        assert!((ra - 134.688_470).abs() < 0.003, "α {ra}");
        assert!((dec - 13.768_368).abs() < 0.003, "δ {dec}");
    }

    /// Meeus Example 48.a (same instant): i = 69.0756°, k = 0.6786.
    #[test]
    fn meeus_example_48a_phase() {
        let jde = 2_448_724.5;
        let m = moon_ecliptic(jde);
        let (ls, rs) = sun_low_precision(jde);
        let i = phase_angle_deg(&m, ls, rs);
        assert!((i - 69.0756).abs() < 0.02, "i {i}");
        let k = (1.0 + cos_d(i)) / 2.0;
        assert!((k - 0.6786).abs() < 2e-4, "k {k}");
    }

    /// Meeus Example 12.a: 1987 April 10, 0h UT: θ₀ = 13h10m46.3668s.
    #[test]
    fn meeus_example_12a_sidereal_time() {
        let th = mean_sidereal_time_deg(2_446_895.5);
        let e = (13.0 + 10.0 / 60.0 + 46.3668 / 3600.0) * 15.0;
        assert!((th - e).abs() < 1e-6, "{th} vs {e}");
    }

    /// Meeus Example 13.b: Venus from the US Naval Observatory, 1987 April 10
    /// 19h21m UT: H = 64.352133°, δ = −6.719892°, φ = 38.921389° →
    /// A = 68.0337° (from south), h = 15.1249°.
    #[test]
    fn meeus_example_13b_alt_az() {
        let (alt, az) = alt_az(64.352_133, -6.719_892, 38.921_389);
        assert!((alt - 15.1249).abs() < 1e-4, "h {alt}");
        assert!((az - (68.0337 + 180.0)).abs() < 1e-4, "A {az}");
    }

    #[test]
    fn topocentric_parallax_lowers_the_moon() {
        // Observer on the equator at Greenwich, 1992-04-12 0h UT: compare the
        // topocentric altitude with the geocentric one from the same α, δ.
        let t = UtcDateTime {
            year: 1992,
            month: 4,
            day: 12,
            hour: 0,
            minute: 0,
            second: 0.0,
        };
        let obs = Observer {
            latitude_deg: 0.0,
            longitude_deg: 0.0,
            elevation_m: 0.0,
            atmosphere: None,
        };
        let p = moon_position(&t, &obs, Some(59.0)).unwrap();
        let jd = t.julian_day().unwrap();
        let jde = jd + 59.0 / 86_400.0;
        let m = moon_ecliptic(jde);
        let (dpsi, _, eps) = nutation_obliquity(jde);
        let (ra, dec) = ecliptic_to_equatorial(m.longitude_deg + dpsi, m.latitude_deg, eps);
        let theta = mean_sidereal_time_deg(jd) + dpsi * cos_d(eps);
        let (alt_geo, _) = alt_az(theta - ra, dec, 0.0);
        let alt_topo = 90.0 - p.zenith_deg;
        // Parallax in altitude ≈ π cos h, π = asin(a/Δ) ≈ 0.99°.
        let par = (EARTH_RADIUS_KM / m.distance_km).asin().to_degrees();
        let expect = par * cos_d(alt_geo);
        assert!(
            ((alt_geo - alt_topo) - expect).abs() < 0.01,
            "{alt_geo} {alt_topo} {expect}"
        );
        assert!((p.angular_radius_deg - 0.27).abs() < 0.01);
        // Same instant as Example 48.a: 0.6786 illuminated.
        assert!((p.illuminated_fraction - 0.6786).abs() < 1e-3);
    }

    #[test]
    fn placeholder_has_the_right_order_of_magnitude() {
        // Full moon at mean distance: 0.12 (1737.4/384400)² = 2.45e-6.
        let f = lunar_irradiance_factor_placeholder(0.0, 384_400.0, AU_KM);
        assert!((f - 0.12 * (1737.4f64 / 384_400.0).powi(2)).abs() < 1e-12);
        assert!(lunar_irradiance_factor_placeholder(180.0, 384_400.0, AU_KM) < 1e-20);
        // Lambert-sphere half phase: Φ(90°) = 1/π.
        let h = lunar_irradiance_factor_placeholder(90.0, 384_400.0, AU_KM);
        assert!((h / f - 1.0 / PI).abs() < 1e-12);
        assert_eq!(lunar_irradiance_factor_placeholder(0.0, 0.0, AU_KM), 0.0);
    }

    #[test]
    fn invalid_inputs_are_errors() {
        let t = UtcDateTime {
            year: 2024,
            month: 2,
            day: 30,
            hour: 0,
            minute: 0,
            second: 0.0,
        };
        let obs = Observer {
            latitude_deg: 10.0,
            longitude_deg: 10.0,
            elevation_m: 0.0,
            atmosphere: None,
        };
        assert!(moon_position(&t, &obs, None).is_err());
        let t = UtcDateTime { day: 29, ..t };
        assert!(moon_position(&t, &obs, None).is_ok());
        let bad = Observer {
            latitude_deg: 100.0,
            ..obs
        };
        assert!(moon_position(&t, &bad, None).is_err());
        assert!(moon_position(&t, &obs, Some(f64::NAN)).is_err());
    }
}
