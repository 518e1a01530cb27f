//! `moon { .. }`: a zenith/azimuth/phase or an ephemeris position, the disk,
//! and its irradiance — measured (`irradiance`) or the labelled placeholder
//! reflection of the given `sunlight` (docs/language.md, "The moon").
//!
//! Why a placeholder at all: a night scene needs the moon's light, and the
//! project has no lunar reflectance data (the ROLO model would be the
//! measured one). The placeholder is a Lambert sphere of fixed geometric
//! albedo (`optics::moon::lunar_irradiance_factor_placeholder`); the
//! compiler warns wherever it is used, so no result rests on it unlabelled.

use super::*;
use crate::optics::moon;

impl Lower<'_, '_> {
    pub(super) fn moon(&mut self, b: &Block, bands: &ir::Bands) -> Option<ir::Moon> {
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`moon`", &schema::MOON);
        let place = self.moon_place(&mut f);
        let light = self.moon_light(&mut f, bands);
        let half = self.field_quantity(&mut f, "half_angle").map(|x| x.0 * DEG);
        let span = b.keyword_span;
        self.finish(f);
        let place = place?;
        let (given, placeholder) = light?;
        let irradiance: Vec<f64> = if placeholder {
            let k = moon::lunar_irradiance_factor_placeholder(
                place.phase_deg,
                place.distance_km,
                place.sun_distance_km,
            );
            self.ev.diags.push(
                Diagnostic::warning(
                    "shoal::moon::placeholder",
                    format!(
                        "the moon's irradiance is a placeholder: the sunlight reflected by a Lambert sphere of albedo {} ({:.3e} of it at phase {:.1}°), not a measured lunar irradiance",
                        moon::PLACEHOLDER_GEOMETRIC_ALBEDO,
                        k,
                        place.phase_deg
                    ),
                    span,
                    "placeholder irradiance",
                )
                .with_help("give a measured lunar spectrum as `irradiance = ..` instead of `sunlight`"),
            );
            given.iter().map(|e| e * k).collect()
        } else {
            given
        };
        if place.zenith_deg >= 90.0 {
            self.ev.diags.push(
                Diagnostic::warning(
                    "shoal::moon::below_horizon",
                    format!(
                        "the moon is below the horizon (zenith {:.2}°): no moon photons",
                        place.zenith_deg
                    ),
                    span,
                    "this moon",
                )
                .with_help("the sky and lamps (if any) still light the scene"),
            );
        }
        Some(ir::Moon {
            zenith_deg: place.zenith_deg,
            azimuth_deg: place.azimuth_deg.rem_euclid(360.0),
            half_angle_deg: half.unwrap_or(place.half_angle_deg),
            phase_angle_deg: place.phase_deg,
            irradiance,
            placeholder,
            origin: place.origin,
            src: self.src(span),
        })
    }

    /// Where the moon is and its phase: from `position = ephemeris(..)`, or
    /// from `zenith`, `azimuth` and `phase` at the mean Earth–Moon distance.
    fn moon_place(&mut self, f: &mut Fields) -> Option<MoonPlace> {
        if let Some(pos) = f.get("position") {
            for clash in ["zenith", "azimuth", "phase"] {
                if let Some(c) = f.rec.fields.get(clash) {
                    self.err(
                        Diagnostic::error(
                            "shoal::field::conflict",
                            format!("`moon` has both `position` and `{clash}`"),
                            c.name_span,
                            "conflicts",
                        )
                        .with_label(pos.name_span, "position given here")
                        .with_help("the ephemeris gives the moon's place and phase"),
                    );
                }
            }
            for n in ["zenith", "azimuth", "phase"] {
                f.used.insert(n);
            }
            return match &pos.value {
                Value::Record(r) if r.kind_name() == "ephemeris" => {
                    self.moon_ephemeris(r, pos.value_span)
                }
                _ => {
                    self.type_err(&pos, "position", "an `ephemeris(..)`");
                    None
                }
            };
        }
        if !f.has("zenith") {
            self.missing(
                f,
                "zenith",
                "give `zenith = 40 deg` (with `phase`) or `position = ephemeris(..)`",
            );
        }
        let z = self.field_quantity(f, "zenith");
        let a = self.field_quantity(f, "azimuth").map_or(0.0, |x| x.0);
        let phase = self.field_quantity(f, "phase").map_or(0.0, |x| x.0);
        let (z, _) = z?;
        Some(MoonPlace {
            zenith_deg: z * DEG,
            azimuth_deg: a * DEG,
            phase_deg: phase * DEG,
            half_angle_deg: (moon::MOON_RADIUS_KM / moon::MEAN_DISTANCE_KM)
                .asin()
                .to_degrees(),
            distance_km: moon::MEAN_DISTANCE_KM,
            sun_distance_km: moon::AU_KM,
            origin: format!("zenith angle, phase {:.1}°, mean distance", phase * DEG),
        })
    }

    fn moon_ephemeris(&mut self, r: &Record, span: Span) -> Option<MoonPlace> {
        let (t, utc, obs) = self.observer(r, span)?;
        let (lat, lon) = (obs.latitude_deg, obs.longitude_deg);
        match moon::moon_position(&utc, &obs, None) {
            Ok(p) => Some(MoonPlace {
                zenith_deg: p.zenith_deg,
                azimuth_deg: p.azimuth_deg,
                phase_deg: p.phase_angle_deg,
                half_angle_deg: p.angular_radius_deg,
                distance_km: p.distance_km,
                sun_distance_km: p.sun_distance_km,
                origin: format!(
                    "ephemeris (Meeus ch. 47) {t} lat {lat:.4}° lon {lon:.4}°, {:.0} km, phase {:.1}° ({:.0} % lit)",
                    p.distance_km,
                    p.phase_angle_deg,
                    100.0 * p.illuminated_fraction
                ),
            }),
            Err(e) => {
                self.err(Diagnostic::error(
                    "shoal::moon::ephemeris",
                    format!("cannot compute the moon's position: {e}"),
                    span,
                    "here",
                ));
                None
            }
        }
    }

    /// The moon's light: a measured `irradiance` (false) or the `sunlight`
    /// its placeholder reflects (true); exactly one must be given.
    fn moon_light(&mut self, f: &mut Fields, bands: &ir::Bands) -> Option<(Vec<f64>, bool)> {
        match (f.has("irradiance"), f.has("sunlight")) {
            (true, true) => {
                let (i, s) = (&f.rec.fields["irradiance"], &f.rec.fields["sunlight"]);
                let d = Diagnostic::error(
                    "shoal::field::conflict",
                    "`moon` has both `irradiance` and `sunlight`",
                    s.name_span,
                    "conflicts",
                )
                .with_label(i.name_span, "irradiance given here")
                .with_help(
                    "give a measured `irradiance`, or the `sunlight` that the placeholder reflects",
                );
                self.err(d);
                f.used.insert("irradiance");
                f.used.insert("sunlight");
                None
            }
            (false, false) => {
                self.missing(
                    f,
                    "sunlight",
                    "give `sunlight = std.solar.extraterrestrial` (a placeholder reflection) or a measured `irradiance`",
                );
                f.used.insert("irradiance");
                f.used.insert("sunlight");
                None
            }
            (true, false) => {
                f.used.insert("sunlight");
                let e = self.field_spectrum(f, "irradiance", 1e9, bands)?;
                self.moon_non_negative(&e, "irradiance", f.rec.span, bands)?;
                Some((e, false))
            }
            (false, true) => {
                f.used.insert("irradiance");
                let e = self.field_spectrum(f, "sunlight", 1e9, bands)?;
                self.moon_non_negative(&e, "sunlight", f.rec.span, bands)?;
                Some((e, true))
            }
        }
    }

    fn moon_non_negative(
        &mut self,
        e: &[f64],
        name: &str,
        span: Span,
        bands: &ir::Bands,
    ) -> Option<()> {
        match e.iter().position(|x| *x < 0.0) {
            Some(i) => {
                self.err(Diagnostic::error(
                    "shoal::range::value",
                    format!(
                        "the moon's `{name}` is negative at {} nm",
                        bands.center_nm[i]
                    ),
                    span,
                    "negative",
                ));
                None
            }
            None => Some(()),
        }
    }
}

/// The moon's place on the sky and what its brightness depends on.
struct MoonPlace {
    zenith_deg: f64,
    azimuth_deg: f64,
    phase_deg: f64,
    half_angle_deg: f64,
    distance_km: f64,
    sun_distance_km: f64,
    origin: String,
}
