//! `sun { .. }`: a zenith/azimuth or an ephemeris position, the disk and its irradiance.

use super::*;

impl Lower<'_, '_> {
    pub(super) fn sun(&mut self, b: &Block, bands: &ir::Bands) -> Option<ir::Sun> {
        let rec = self.body_record(b)?;
        let mut f = Fields::new(rec, "`sun`", &schema::SUN);
        // Every field is read (and the unknown ones reported) before a
        // failure returns.
        let place = if let Some(pos) = f.get("position") {
            for clash in ["zenith", "azimuth"] {
                if let Some(c) = f.rec.fields.get(clash) {
                    self.err(
                        Diagnostic::error(
                            "shoal::field::conflict",
                            format!("`sun` has both `position` and `{clash}`"),
                            c.name_span,
                            "conflicts",
                        )
                        .with_label(pos.name_span, "position given here"),
                    );
                }
            }
            f.used.insert("zenith");
            f.used.insert("azimuth");
            match &pos.value {
                Value::Record(r) if r.kind_name() == "ephemeris" => {
                    self.ephemeris(r, pos.value_span)
                }
                _ => {
                    self.type_err(&pos, "position", "an `ephemeris(..)`");
                    None
                }
            }
        } else {
            if !f.has("zenith") {
                self.missing(
                    &f,
                    "zenith",
                    "give `zenith = 30 deg` or `position = ephemeris(..)`",
                );
            }
            let z = self.field_quantity(&mut f, "zenith");
            let a = self.field_quantity(&mut f, "azimuth").map_or(0.0, |x| x.0);
            z.map(|(z, _)| {
                (
                    z * DEG,
                    a * DEG,
                    crate::optics::sun::MEAN_ANGULAR_RADIUS_DEG,
                    "zenith angle".to_string(),
                )
            })
        };
        let irradiance = self.field_spectrum(&mut f, "irradiance", 1e9, bands);
        // The sun's disk is ~0.27°; past 10° (the schema's bound) no halo
        // model holds.
        let half = self.field_quantity(&mut f, "half_angle").map(|x| x.0 * DEG);
        let span = b.keyword_span;
        self.finish(f);
        let (zenith, azimuth, disk, origin) = place?;
        let irradiance = irradiance?;
        if let Some(i) = irradiance.iter().position(|x| *x < 0.0) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!(
                    "the sun's irradiance is negative at {} nm",
                    bands.center_nm[i]
                ),
                span,
                "negative",
            ));
        }
        if zenith >= 90.0 {
            self.ev.diags.push(
                Diagnostic::warning(
                    "shoal::sun::below_horizon",
                    format!("the sun is below the horizon (zenith {zenith:.2}°): no sun photons"),
                    span,
                    "this sun",
                )
                .with_help("the sky (if any) still lights the scene"),
            );
        }
        Some(ir::Sun {
            zenith_deg: zenith,
            azimuth_deg: azimuth.rem_euclid(360.0),
            half_angle_deg: half.unwrap_or(disk),
            irradiance,
            origin,
            src: self.src(span),
        })
    }

    pub(super) fn ephemeris(&mut self, r: &Record, span: Span) -> Option<(f64, f64, f64, String)> {
        let (t, utc, obs) = self.observer(r, span)?;
        let (lat, lon) = (obs.latitude_deg, obs.longitude_deg);
        match crate::optics::sun::sun_position(&utc, &obs, None) {
            Ok(p) => Some((
                p.zenith_deg,
                p.azimuth_deg,
                p.angular_radius_deg,
                format!(
                    "ephemeris (NREL SPA) {t} lat {lat:.4}° lon {lon:.4}°, {:.5} au",
                    p.distance_au
                ),
            )),
            Err(e) => {
                self.err(Diagnostic::error(
                    "shoal::sun::ephemeris",
                    format!("cannot compute the sun position: {e}"),
                    span,
                    "here",
                ));
                None
            }
        }
    }

    /// The time and observer of an `ephemeris(..)` record (its builtin
    /// checked the domains), for the sun's and the moon's positions.
    pub(super) fn observer(
        &mut self,
        r: &Record,
        span: Span,
    ) -> Option<(
        DateTime,
        crate::optics::sun::UtcDateTime,
        crate::optics::sun::Observer,
    )> {
        let get = |n: &str| r.fields.get(n).map(|f| f.value.clone());
        let Some(Value::Date(t)) = get("time") else {
            return None;
        };
        let Some(Value::Num(lat, _)) = get("lat") else {
            return None;
        };
        let Some(Value::Num(lon, _)) = get("lon") else {
            return None;
        };
        let elev = match get("elevation") {
            Some(Value::Num(e, d)) if d == Dim::LENGTH => e,
            Some(_) => {
                self.err(Diagnostic::error(
                    "shoal::unit::mismatch",
                    "`elevation` must be a length",
                    span,
                    "not a length",
                ));
                return None;
            }
            None => 0.0,
        };
        let utc = t.to_utc();
        let obs = crate::optics::sun::Observer {
            latitude_deg: lat * DEG,
            longitude_deg: lon * DEG,
            elevation_m: elev,
            atmosphere: None,
        };
        Some((t, utc, obs))
    }
}
