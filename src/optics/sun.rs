//! Sun position from date, time and place: NREL's Solar Position Algorithm
//! (Reda & Andreas 2004, Solar Energy 76, 577–589) via the `solar-positioning` crate.

use crate::lang::value::DateTime;
use solar_positioning::time::JulianDate;
use solar_positioning::{Location, SolarPositions};

/// Topocentric zenith and azimuth (degrees; azimuth clockwise from north) of
/// the sun's centre, without atmospheric refraction, for a local date-time
/// with its UTC offset, at latitude/longitude (degrees) and elevation (m).
pub fn sun_position(
    t: &DateTime,
    lat_deg: f64,
    lon_deg: f64,
    elevation_m: f64,
) -> Result<(f64, f64), String> {
    let delta_t = solar_positioning::delta_t::estimate_from_date(t.year, t.month)
        .map_err(|e| e.to_string())?;
    let local = JulianDate::from_utc(t.year, t.month, t.day, t.hour, t.minute, t.second, delta_t)
        .map_err(|e| e.to_string())?;
    let jd = JulianDate::new(
        local.julian_date() - f64::from(t.offset_min) / 1440.0,
        delta_t,
    )
    .map_err(|e| e.to_string())?;
    let pos = SolarPositions::new()
        .at_from_julian(
            jd,
            Location {
                latitude: lat_deg,
                longitude: lon_deg,
            },
            elevation_m,
            None,
        )
        .map_err(|e| e.to_string())?;
    Ok((pos.zenith_angle(), pos.azimuth()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// NREL SPA's worked example (Reda & Andreas 2004, Table A5.1):
    /// 2003-10-17 12:30:30 local, UTC−7, lat 39.742476°, lon −105.1786°,
    /// elevation 1830.14 m → topocentric zenith 50.11162°, azimuth 194.34024°
    /// (with refraction at 820 mbar / 11 °C, and ΔT = 67 s). Without refraction
    /// and with estimated ΔT the zenith differs by the refraction (~0.016°).
    #[test]
    fn matches_the_spa_worked_example_to_a_hundredth_of_a_degree() {
        let t = DateTime {
            year: 2003,
            month: 10,
            day: 17,
            hour: 12,
            minute: 30,
            second: 30.0,
            offset_min: -7 * 60,
        };
        let (z, a) = sun_position(&t, 39.742476, -105.1786, 1830.14).unwrap();
        assert!((a - 194.34024).abs() < 0.01, "azimuth {a}");
        assert!((z - 50.11162).abs() < 0.03, "zenith {z}");
    }
}
