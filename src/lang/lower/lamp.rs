//! `lamp NAME { .. }`: an artificial light, checked and lowered to
//! [`ir::Lamp`] (docs/language.md, "Lamps").
//!
//! A lamp stands at `position`, or rides on a camera (`on = "diver"`, with
//! an `offset` in the camera's frame: right, up, forward) and then aims
//! along its view unless told otherwise. Its strength is the spectral
//! intensity on the beam's axis (`intensity`, W/sr/nm) or its spectral
//! power over all directions (`power`, W/nm); the beam pattern comes from
//! `std.lamps` (`spot(..)`, `tabulated(..)`), isotropic when absent.

use super::{DEG, Fields, Lower, schema};
use crate::lang::ast::Block;
use crate::lang::diagnostics::{Diagnostic, suggest};
use crate::lang::span::Span;
use crate::lang::units::Dim;
use crate::lang::value::{RecField, Value};
use crate::scene::ir;

/// Radius of a lamp that does not give one, m: a torch's or floodlight's
/// head, small beside the distances light travels in water.
pub const DEFAULT_RADIUS_M: f64 = 0.05;

impl Lower<'_, '_> {
    /// Lowers one `lamp` block; `sensors` are the scene's sensors (for `on`).
    pub(super) fn lamp(
        &mut self,
        b: &Block,
        bands: &ir::Bands,
        sensors: &[ir::Sensor],
        bottom: Option<&ir::Bottom>,
    ) -> Option<ir::Lamp> {
        let name = b.name.as_ref()?.name.clone();
        let rec = self.body_record(b)?;
        let what = format!("lamp `{name}`");
        let mut f = Fields::new(rec, what.clone(), &schema::LAMP);
        let frame = self.lamp_mount(&mut f, &what, sensors);
        let beam = self.lamp_beam(&mut f);
        let strength = self.lamp_strength(&mut f, &what, bands);
        let radius = self.lamp_radius(&mut f);
        self.finish(f);
        let ((position, aim, on), beam, strength, radius) = (frame?, beam?, strength?, radius?);
        if !self.in_world(&position, b.keyword_span, "the lamp") {
            return None;
        }
        let intensity = match strength {
            Strength::Intensity(i) => i,
            Strength::Power(p) => {
                let omega = beam.solid_angle();
                p.iter().map(|x| x / omega).collect()
            }
        };
        if position[2].abs() < radius {
            self.err(
                Diagnostic::error(
                    "shoal::lamp::at_surface",
                    format!(
                        "{what} is {} m from the water surface, within its radius {radius} m",
                        position[2].abs()
                    ),
                    b.keyword_span,
                    "straddles the surface",
                )
                .with_help("put the lamp above the water (z > radius) or under it (z < −radius)"),
            );
            return None;
        }
        if let Some(bot) = bottom {
            let floor = bot
                .bathymetry
                .as_ref()
                .map_or(bot.depth_m, |g| g.depth_at(position[0], position[1]));
            if -position[2] + radius > floor {
                self.err(
                    Diagnostic::error(
                        "shoal::lamp::below_floor",
                        format!(
                            "{what} reaches {} m deep, below the sea floor ({floor:.3} m deep there)",
                            -position[2] + radius
                        ),
                        b.keyword_span,
                        "in the floor",
                    )
                    .with_help(format!(
                        "put its centre at least its radius ({radius} m) above the floor"
                    )),
                );
                return None;
            }
        }
        Some(ir::Lamp {
            name,
            position_m: [position[0], position[1], position[2]],
            aim,
            radius_m: radius,
            beam,
            intensity,
            on,
            src: self.src(b.span),
        })
    }

    /// Where the lamp is and where it points: (position, unit aim, camera).
    fn lamp_mount(
        &mut self,
        f: &mut Fields,
        what: &str,
        sensors: &[ir::Sensor],
    ) -> Option<(Vec<f64>, [f64; 3], Option<String>)> {
        let has = |f: &Fields, n: &str| f.rec.fields.contains_key(n);
        let mut mount = None;
        if let Some(on) = f.get("on") {
            let Value::Text(cam) = &on.value else {
                self.type_err(
                    &on,
                    "on",
                    "the name of a camera, as text (`on = \"diver\"`)",
                );
                return None;
            };
            let Some(frame) = camera_frame(sensors, cam) else {
                let cams: Vec<&str> = sensors
                    .iter()
                    .filter(|s| matches!(s, ir::Sensor::Camera { .. }))
                    .map(ir::Sensor::name)
                    .collect();
                let mut d = Diagnostic::error(
                    "shoal::lamp::unknown_camera",
                    format!("{what} rides on `{cam}`, which is not a camera of this scene"),
                    on.value_span,
                    "no such camera",
                );
                d = match suggest(cam, cams.iter().copied()) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None if cams.is_empty() => {
                        d.with_help("the scene has no camera: give the lamp a `position`")
                    }
                    None => d.with_help(format!("the cameras are: {}", cams.join(", "))),
                };
                self.err(d);
                return None;
            };
            if let Some(p) = f.rec.fields.get("position").cloned() {
                f.used.insert("position");
                self.err(
                    Diagnostic::error(
                        "shoal::field::conflict",
                        format!("{what} has both `on` and `position`"),
                        p.name_span,
                        "conflicts",
                    )
                    .with_label(on.name_span, "rides on a camera here")
                    .with_help("place a lamp on a camera with `offset = [right, up, forward] m`"),
                );
                return None;
            }
            let offset = if has(f, "offset") {
                self.vector(f, "offset", 3, Dim::LENGTH)?
            } else {
                vec![0.0; 3]
            };
            let [eye, right, up, fwd] = frame;
            let p: Vec<f64> = (0..3)
                .map(|k| eye[k] + offset[0] * right[k] + offset[1] * up[k] + offset[2] * fwd[k])
                .collect();
            mount = Some((p, fwd, Some(cam.clone()), on.name_span));
        } else if let Some(o) = f.rec.fields.get("offset").cloned() {
            f.used.extend(["offset", "position"]);
            self.err(
                Diagnostic::error(
                    "shoal::field::conflict",
                    format!("{what} has an `offset` but rides on no camera"),
                    o.name_span,
                    "offset from what?",
                )
                .with_help("`offset` places a lamp in a camera's frame: add `on = \"CAMERA\"`, or give `position`"),
            );
            return None;
        }
        let (position, default_aim, on, span) = match mount {
            Some(m) => m,
            None => {
                let Some(field) = f.rec.fields.get("position").cloned() else {
                    f.used.insert("position");
                    self.missing(
                        f,
                        "position",
                        "e.g. `position = [0, 0, -3] m` (z up: negative under water), or `on = \"CAMERA\"`",
                    );
                    return None;
                };
                let p = self.vector(f, "position", 3, Dim::LENGTH)?;
                (p, [0.0, 0.0, -1.0], None, field.name_span)
            }
        };
        let aim = self.lamp_aim(f, what, &position, default_aim, span)?;
        Some((position, aim, on))
    }

    /// The beam's axis: `aim` (a direction), `aim_at` (a point), or the
    /// default (a camera's view; straight down for a free lamp).
    fn lamp_aim(
        &mut self,
        f: &mut Fields,
        what: &str,
        position: &[f64],
        default: [f64; 3],
        span: Span,
    ) -> Option<[f64; 3]> {
        let (aim, at) = (
            f.rec.fields.get("aim").cloned(),
            f.rec.fields.get("aim_at").cloned(),
        );
        let (v, vspan) = match (aim, at) {
            (Some(a), Some(t)) => {
                f.used.extend(["aim", "aim_at"]);
                self.err(
                    Diagnostic::error(
                        "shoal::field::conflict",
                        format!("{what} has both `aim` and `aim_at`"),
                        t.name_span,
                        "conflicts",
                    )
                    .with_label(a.name_span, "aimed here"),
                );
                return None;
            }
            (Some(a), None) => (self.vector(f, "aim", 3, Dim::NONE)?, a.value_span),
            (None, Some(t)) => {
                let p = self.vector(f, "aim_at", 3, Dim::LENGTH)?;
                ((0..3).map(|k| p[k] - position[k]).collect(), t.value_span)
            }
            (None, None) => (default.to_vec(), span),
        };
        let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(len > 1e-12 && len.is_finite()) {
            self.err(
                Diagnostic::error(
                    "shoal::lamp::aim",
                    format!("{what} has no direction to aim in"),
                    vspan,
                    "a zero vector",
                )
                .with_help("`aim = (0, 1, -0.5)` is a direction; `aim_at = (x, y, z)` a point other than the lamp's"),
            );
            return None;
        }
        Some([v[0] / len, v[1] / len, v[2] / len])
    }

    /// The beam pattern: a `std.lamps` record, isotropic when absent.
    fn lamp_beam(&mut self, f: &mut Fields) -> Option<ir::Beam> {
        let Some(field) = f.get("beam") else {
            return Some(ir::Beam::Isotropic);
        };
        let Value::Record(r) = &field.value else {
            self.type_err(
                &field,
                "beam",
                "a beam pattern such as `lamps.spot(cone = 20 deg)`",
            );
            return None;
        };
        let angle = |r: &crate::lang::value::Record, k: &str| match r.fields.get(k) {
            Some(RecField {
                value: Value::Num(v, d),
                ..
            }) if *d == Dim::ANGLE => Some(*v * DEG),
            _ => None,
        };
        match r.kind_name() {
            "spot_beam" => {
                let cone = angle(r, "cone")?;
                let falloff = angle(r, "falloff").unwrap_or(0.0);
                if !(cone + falloff > 0.0 && cone >= 0.0 && falloff >= 0.0) {
                    self.err(
                        Diagnostic::error(
                            "shoal::range::value",
                            format!("a spot beam needs a width: cone {cone}° and falloff {falloff}° leave no light"),
                            field.value_span,
                            "out of range",
                        )
                        .with_help("`cone` is the half angle of full intensity, e.g. `spot(cone = 20 deg, falloff = 5 deg)`"),
                    );
                    return None;
                }
                Some(if cone >= 180.0 {
                    ir::Beam::Isotropic
                } else {
                    ir::Beam::Spot {
                        cone_deg: cone,
                        falloff_deg: falloff,
                    }
                })
            }
            "tabulated_beam" => self.tabulated_beam(r, field.value_span),
            other => {
                let d = Diagnostic::error(
                    "shoal::type::mismatch",
                    format!("`beam` must be a beam pattern, found `{other}`"),
                    field.value_span,
                    "not a beam",
                )
                .with_help("use `lamps.spot(..)`, `lamps.tabulated(..)` or `lamps.isotropic` (import std.lamps)");
                self.err(d);
                None
            }
        }
    }

    /// `tabulated(angle = [..] deg, relative = [..])`: increasing angles
    /// from 0° to at most 180°, relative intensities ≥ 0, not all zero.
    fn tabulated_beam(&mut self, r: &crate::lang::value::Record, span: Span) -> Option<ir::Beam> {
        // `[0 deg, 10 deg]`, or `(0, 10)`-style vectors of one unit.
        let list = |k: &str, dim: Dim| match r.fields.get(k).map(|f| &f.value) {
            Some(Value::Vector(v, d)) if *d == dim => Some(v.clone()),
            Some(Value::Num(v, d)) if *d == dim => Some(vec![*v]),
            Some(Value::List(xs)) => xs
                .iter()
                .map(|(x, _)| match x {
                    Value::Num(v, d) if *d == dim => Some(*v),
                    _ => None,
                })
                .collect(),
            _ => None,
        };
        let (Some(angles), Some(relative)) =
            (list("angle", Dim::ANGLE), list("relative", Dim::NONE))
        else {
            self.err(
                Diagnostic::error(
                    "shoal::type::mismatch",
                    "a tabulated beam needs `angle` as a list of angles and `relative` as a list of numbers",
                    span,
                    "not a table",
                )
                .with_help("e.g. `lamps.tabulated(angle = [0 deg, 10 deg, 20 deg, 30 deg], relative = [1, 0.8, 0.3, 0])`"),
            );
            return None;
        };
        let angle_deg: Vec<f64> = angles.iter().map(|a| a * DEG).collect();
        let problem = if angle_deg.len() != relative.len() {
            Some(format!(
                "{} angles but {} relative intensities",
                angle_deg.len(),
                relative.len()
            ))
        } else if angle_deg.len() < 2 {
            Some("at least two points are needed".to_string())
        } else if angle_deg[0] != 0.0 {
            Some(format!(
                "the first angle must be 0° (the axis), found {}°",
                angle_deg[0]
            ))
        } else if angle_deg.windows(2).any(|w| w[1] <= w[0])
            || angle_deg[angle_deg.len() - 1] > 180.0
        {
            Some("the angles must increase, up to 180° at most".to_string())
        } else if relative.iter().any(|x| !(*x >= 0.0 && x.is_finite())) {
            Some("relative intensities must be finite and ≥ 0".to_string())
        } else if relative.iter().all(|x| *x == 0.0) {
            Some("every relative intensity is zero".to_string())
        } else {
            None
        };
        if let Some(p) = problem {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!("tabulated beam: {p}"),
                span,
                "this table",
            ));
            return None;
        }
        Some(ir::Beam::Tabulated {
            angle_deg,
            relative,
        })
    }

    /// `intensity` (W/sr/nm on the axis) or `power` (W/nm in all
    /// directions): exactly one, ≥ 0 in every band.
    fn lamp_strength(&mut self, f: &mut Fields, what: &str, bands: &ir::Bands) -> Option<Strength> {
        let has = |n: &str| f.rec.fields.contains_key(n);
        let (values, span, kind) = match (has("intensity"), has("power")) {
            (true, true) => {
                let (i, p) = (
                    f.rec.fields["intensity"].clone(),
                    f.rec.fields["power"].clone(),
                );
                f.used.extend(["intensity", "power"]);
                self.err(
                    Diagnostic::error(
                        "shoal::field::conflict",
                        format!("{what} has both `intensity` and `power`"),
                        p.name_span,
                        "conflicts",
                    )
                    .with_label(i.name_span, "intensity given here")
                    .with_help("give one: `intensity` on the beam's axis (W/sr/nm) or `power` over all directions (W/nm)"),
                );
                return None;
            }
            (true, false) => {
                let span = f.rec.fields["intensity"].value_span;
                (
                    self.field_spectrum(f, "intensity", 1e9, bands)?,
                    span,
                    "intensity",
                )
            }
            (false, true) => {
                let span = f.rec.fields["power"].value_span;
                (self.field_spectrum(f, "power", 1e9, bands)?, span, "power")
            }
            (false, false) => {
                self.missing(
                    f,
                    "intensity",
                    "e.g. `intensity = 0.05 W/sr/nm * lamps.blackbody(3200 K)` or `power = 0.02 W/nm`",
                );
                return None;
            }
        };
        if let Some(k) = values.iter().position(|x| !(*x >= 0.0)) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                format!("the lamp's {kind} is negative at {} nm", bands.center_nm[k]),
                span,
                "negative",
            ));
            return None;
        }
        Some(match kind {
            "intensity" => Strength::Intensity(values),
            _ => Strength::Power(values),
        })
    }

    /// `radius`, > 0 and at most 10 m.
    fn lamp_radius(&mut self, f: &mut Fields) -> Option<f64> {
        if !f.rec.fields.contains_key("radius") {
            return Some(DEFAULT_RADIUS_M);
        }
        self.field_quantity(f, "radius").map(|r| r.0)
    }
}

/// How strong a lamp is, as written.
enum Strength {
    /// On the axis, W sr⁻¹ nm⁻¹ per band.
    Intensity(Vec<f64>),
    /// Over all directions, W nm⁻¹ per band.
    Power(Vec<f64>),
}

/// The eye and unit right, up and forward vectors of the camera `name`.
fn camera_frame(sensors: &[ir::Sensor], name: &str) -> Option<[[f64; 3]; 4]> {
    let cam = sensors
        .iter()
        .find(|s| matches!(s, ir::Sensor::Camera { .. }) && s.name() == name)?;
    Some(cam.camera_axes()?.map(|v| v.to_array()))
}
