//! The sun's position and disk for a date, time and place.
//!
//! Position: the NREL Solar Position Algorithm (I. Reda, A. Andreas, "Solar
//! position algorithm for solar radiation applications", Solar Energy 76,
//! 577–589, 2004; NREL/TP-560-34302), ±0.0003°, years −2000…6000, as implemented
//! by the `solar-positioning` crate (0.7): topocentric zenith and azimuth
//! (clockwise from north), with optional atmospheric refraction, plus the
//! Earth–Sun distance. ΔT = TT − UT1 is taken from the caller or estimated
//! (Espenak & Meeus polynomials, as in that crate).
//!
//! Disk: angular radius asin(R☉ / r), R☉ = 695 700 km (IAU 2015 Resolution B3
//! nominal solar radius), r the Earth–Sun distance (1 au = 149 597 870.7 km, IAU
//! 2012 Resolution B2) — 0.2665° at 1 au, 0.2620°–0.2710° over the year. Where no
//! distance is available, the mean [`MEAN_ANGULAR_RADIUS_DEG`] = 0.2666° (the mean
//! semi-diameter 16′ of the *Astronomical Almanac*'s low-precision sun, 959.63″ at
//! 1 au) can be used.

use solar_positioning::time::JulianDate;
use solar_positioning::{Location, RefractionCorrection, SolarPositions, delta_t};

/// Nominal solar radius, km (IAU 2015 Resolution B3).
pub const SOLAR_RADIUS_KM: f64 = 695_700.0;
/// Astronomical unit, km (IAU 2012 Resolution B2).
pub const AU_KM: f64 = 149_597_870.7;
/// Mean angular radius of the solar disk, degrees.
pub const MEAN_ANGULAR_RADIUS_DEG: f64 = 0.2666;

/// A UTC calendar date and time (proleptic Gregorian).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UtcDateTime {
    pub year: i32,
    pub month: u32,
    pub day: u32,
    pub hour: u32,
    pub minute: u32,
    /// Seconds, [0, 60).
    pub second: f64,
}

fn is_leap(y: i32) -> bool {
    (y % 4 == 0 && y % 100 != 0) || y % 400 == 0
}

impl UtcDateTime {
    /// Checks the calendar fields (month 1–12, day within the month, 0–23 h,
    /// 0–59 min, 0 ≤ s < 60).
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=12).contains(&self.month) {
            return Err(format!("month {} is not in 1–12", self.month));
        }
        let days = match self.month {
            2 if is_leap(self.year) => 29,
            2 => 28,
            4 | 6 | 9 | 11 => 30,
            _ => 31,
        };
        if self.day < 1 || self.day > days {
            return Err(format!(
                "day {} is not in 1–{days} for {:04}-{:02}",
                self.day, self.year, self.month
            ));
        }
        if self.hour > 23 || self.minute > 59 || !(0.0..60.0).contains(&self.second) {
            return Err(format!(
                "time {:02}:{:02}:{} is not a valid time of day",
                self.hour, self.minute, self.second
            ));
        }
        Ok(())
    }

    /// Julian Day (UT) of this instant (J. Meeus, *Astronomical Algorithms*, 2nd
    /// ed., 1998, Eq. 7.1, via the `solar-positioning` crate).
    pub fn julian_day(&self) -> Result<f64, String> {
        self.validate()?;
        JulianDate::from_utc(
            self.year,
            self.month,
            self.day,
            self.hour,
            self.minute,
            self.second,
            0.0,
        )
        .map(|j| j.julian_date())
        .map_err(|e| e.to_string())
    }

    /// ΔT = TT − UT1 in seconds estimated for this date (Espenak & Meeus).
    pub fn estimated_delta_t(&self) -> Result<f64, String> {
        delta_t::estimate_from_date(self.year, self.month).map_err(|e| e.to_string())
    }
}

/// Air at the observer, for the refraction correction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Atmosphere {
    /// Pressure, mbar (hPa).
    pub pressure_mbar: f64,
    /// Temperature, °C.
    pub temperature_c: f64,
}

impl Atmosphere {
    /// 1013.25 mbar, 15 °C.
    pub const STANDARD: Atmosphere = Atmosphere {
        pressure_mbar: 1013.25,
        temperature_c: 15.0,
    };
}

/// Where the sun is seen from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observer {
    /// Latitude, degrees north, [−90, 90].
    pub latitude_deg: f64,
    /// Longitude, degrees east, [−180, 180].
    pub longitude_deg: f64,
    /// Height above sea level, m.
    pub elevation_m: f64,
    /// None: geometric position (no refraction).
    pub atmosphere: Option<Atmosphere>,
}

/// The sun as seen by the observer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunPosition {
    /// Topocentric zenith angle of the disk centre, degrees (above 90: below the
    /// horizon).
    pub zenith_deg: f64,
    /// Azimuth, degrees clockwise from north, [0, 360).
    pub azimuth_deg: f64,
    /// Earth–Sun distance, au.
    pub distance_au: f64,
    /// Angular radius of the disk, degrees.
    pub angular_radius_deg: f64,
}

impl SunPosition {
    /// Elevation of the disk centre above the horizon, degrees.
    pub fn elevation_deg(&self) -> f64 {
        90.0 - self.zenith_deg
    }

    /// True when the whole disk is below the horizon (the upper limb's zenith
    /// angle exceeds 90°): no direct sunlight.
    pub fn is_below_horizon(&self) -> bool {
        self.zenith_deg - self.angular_radius_deg > 90.0
    }
}

/// Angular radius of the sun's disk, degrees, at Earth–Sun distance `distance_au`:
/// asin(R☉/r). A non-positive or non-finite distance gives the mean 0.2666°.
pub fn angular_radius_deg(distance_au: f64) -> f64 {
    if !(distance_au > 0.0) || !distance_au.is_finite() {
        return MEAN_ANGULAR_RADIUS_DEG;
    }
    (SOLAR_RADIUS_KM / (distance_au * AU_KM))
        .min(1.0)
        .asin()
        .to_degrees()
}

/// Sun position by NREL SPA. `delta_t_s`: TT − UT1 in seconds, None to estimate.
/// Errors for an invalid date, coordinates out of range, or an atmosphere the
/// refraction model rejects.
pub fn sun_position(
    t: &UtcDateTime,
    obs: &Observer,
    delta_t_s: Option<f64>,
) -> Result<SunPosition, String> {
    t.validate()?;
    let dt = match delta_t_s {
        Some(d) => d,
        None => t.estimated_delta_t()?,
    };
    let jd = JulianDate::from_utc(t.year, t.month, t.day, t.hour, t.minute, t.second, dt)
        .map_err(|e| e.to_string())?;
    let prepared = SolarPositions::new()
        .for_time_from_julian(jd)
        .map_err(|e| e.to_string())?;
    let refraction = match obs.atmosphere {
        Some(a) => Some(
            RefractionCorrection::new(a.pressure_mbar, a.temperature_c)
                .map_err(|e| e.to_string())?,
        ),
        None => None,
    };
    let loc = Location {
        latitude: obs.latitude_deg,
        longitude: obs.longitude_deg,
    };
    let p = prepared
        .at(loc, obs.elevation_m, refraction)
        .map_err(|e| e.to_string())?;
    let r = prepared.earth_radius_vector().unwrap_or(1.0);
    Ok(SunPosition {
        zenith_deg: p.zenith_angle(),
        azimuth_deg: p.azimuth(),
        distance_au: r,
        angular_radius_deg: angular_radius_deg(r),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// NREL SPA's published example (Reda & Andreas 2004, Table A5.1):
    /// 2003-10-17 12:30:30 local (UTC−7), 39.742476° N, 105.1786° W, 1830.14 m,
    /// 820 mbar, 11 °C, ΔT = 67 s → zenith 50.11162°, azimuth 194.34024°,
    /// R = 0.9965422974 au.
    #[test]
    fn nrel_spa_example() {
        let t = UtcDateTime {
            year: 2003,
            month: 10,
            day: 17,
            hour: 19,
            minute: 30,
            second: 30.0,
        };
        let obs = Observer {
            latitude_deg: 39.742476,
            longitude_deg: -105.1786,
            elevation_m: 1830.14,
            atmosphere: Some(Atmosphere {
                pressure_mbar: 820.0,
                temperature_c: 11.0,
            }),
        };
        let p = sun_position(&t, &obs, Some(67.0)).unwrap();
        assert!(
            (p.zenith_deg - 50.11162).abs() < 0.01,
            "zenith {}",
            p.zenith_deg
        );
        assert!(
            (p.azimuth_deg - 194.34024).abs() < 0.01,
            "azimuth {}",
            p.azimuth_deg
        );
        // In fact to the published precision.
        assert!((p.zenith_deg - 50.11162).abs() < 1e-4);
        assert!((p.azimuth_deg - 194.34024).abs() < 1e-4);
        assert!((p.distance_au - 0.996_542_297_4).abs() < 1e-7);
        assert!(!p.is_below_horizon());
        // Disk: asin(695700 / (0.99654 · 149597870.7)) = 0.26738°.
        assert!((p.angular_radius_deg - 0.267_38).abs() < 1e-4);
    }

    #[test]
    fn angular_radius_at_one_au_is_the_mean() {
        assert!((angular_radius_deg(1.0) - MEAN_ANGULAR_RADIUS_DEG).abs() < 2e-3);
        // Perihelion 0.9833 au, aphelion 1.0167 au.
        assert!((angular_radius_deg(0.9833) - 0.2710).abs() < 1e-3);
        assert!((angular_radius_deg(1.0167) - 0.2621).abs() < 1e-3);
        assert_eq!(angular_radius_deg(0.0), MEAN_ANGULAR_RADIUS_DEG);
    }

    #[test]
    fn night_is_below_the_horizon() {
        // Greenwich, midnight UTC at midsummer: the sun is ~15° below the horizon.
        let t = UtcDateTime {
            year: 2020,
            month: 6,
            day: 21,
            hour: 0,
            minute: 0,
            second: 0.0,
        };
        let obs = Observer {
            latitude_deg: 51.4779,
            longitude_deg: 0.0,
            elevation_m: 0.0,
            atmosphere: None,
        };
        let p = sun_position(&t, &obs, None).unwrap();
        assert!(
            p.is_below_horizon() && p.zenith_deg > 100.0,
            "{}",
            p.zenith_deg
        );
        // Local noon on the same day: elevation 90 − 51.48 + 23.44 ≈ 62°.
        let noon = UtcDateTime { hour: 12, ..t };
        let p = sun_position(&noon, &obs, None).unwrap();
        assert!(
            (p.elevation_deg() - 61.96).abs() < 0.1,
            "{}",
            p.elevation_deg()
        );
        assert!(!p.is_below_horizon());
        // A disk half set is not below the horizon.
        let half = SunPosition {
            zenith_deg: 90.2,
            azimuth_deg: 0.0,
            distance_au: 1.0,
            angular_radius_deg: 0.2666,
        };
        assert!(!half.is_below_horizon());
    }

    #[test]
    fn invalid_dates_and_places_are_errors() {
        let ok = UtcDateTime {
            year: 2021,
            month: 2,
            day: 28,
            hour: 1,
            minute: 2,
            second: 3.0,
        };
        let obs = Observer {
            latitude_deg: 0.0,
            longitude_deg: 0.0,
            elevation_m: 0.0,
            atmosphere: Some(Atmosphere::STANDARD),
        };
        assert!(sun_position(&ok, &obs, None).is_ok());
        assert!(sun_position(&UtcDateTime { day: 29, ..ok }, &obs, None).is_err());
        assert!(
            UtcDateTime {
                year: 2020,
                day: 29,
                ..ok
            }
            .validate()
            .is_ok()
        );
        assert!(sun_position(&UtcDateTime { month: 13, ..ok }, &obs, None).is_err());
        assert!(sun_position(&UtcDateTime { second: 60.0, ..ok }, &obs, None).is_err());
        let bad = Observer {
            latitude_deg: 91.0,
            ..obs
        };
        assert!(sun_position(&ok, &bad, None).is_err());
        let bad = Observer {
            atmosphere: Some(Atmosphere {
                pressure_mbar: -5.0,
                temperature_c: 0.0,
            }),
            ..obs
        };
        assert!(sun_position(&ok, &bad, None).is_err());
        // JD of the J2000.0 epoch, 2000-01-01 12:00 UT = 2451545.0 (Meeus).
        let j2000 = UtcDateTime {
            year: 2000,
            month: 1,
            day: 1,
            hour: 12,
            minute: 0,
            second: 0.0,
        };
        assert!((j2000.julian_day().unwrap() - 2_451_545.0).abs() < 1e-9);
    }
}
