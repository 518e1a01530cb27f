//! What a scene edit changed: hashes of the parts of the scene graph that
//! feed pass 1 (the light field) and of each sensor.
//!
//! Source spans (`src`) are left out of every hash, so an edit that only
//! moves text (a comment, a blank line) changes nothing.

use crate::output::report::sha256_hex;
use crate::scene::ir;
use crate::scene::plan::Plan;
use serde_json::Value;
use std::collections::BTreeMap;

/// Hashes of one compiled scene.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneKeys {
    /// Per light input (`bands`, each light kind present — `sun`, `moon`,
    /// `sky`, `lamp` —, `surface`, `medium`, `bottom`, `objects`, `render`,
    /// `tally_depths`, `radiometer_views`, `tally_windows`, `plan`), its
    /// hash.
    pub light_parts: BTreeMap<&'static str, String>,
    /// One hash of all light inputs: the light field's cache key.
    pub light: String,
    /// One hash of what the photon map (and floor map, beam index) depends
    /// on: the light inputs less what only pass 1 tallies (radiometer
    /// depths, views and the radiometers' own square). Where it matches and
    /// `light` does not, pass 1 alone runs again.
    pub maps: String,
    /// Per sensor name, the hash of its definition.
    pub sensors: BTreeMap<String, String>,
}

/// What changed between two compiles.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Change {
    /// The first compile of a session.
    First,
    /// Nothing the renderer reads.
    Nothing,
    /// Only sensors (added, removed or edited; names listed): the light field is reused.
    Sensors(Vec<String>),
    /// Light inputs (listed): pass 1 and the photon map are rebuilt.
    Light(Vec<&'static str>),
}

impl std::fmt::Display for Change {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Change::First => write!(f, "first render"),
            Change::Nothing => write!(f, "nothing the renderer reads changed"),
            Change::Sensors(s) => write!(f, "sensors changed: {}", s.join(", ")),
            Change::Light(p) => write!(f, "light inputs changed: {}", p.join(", ")),
        }
    }
}

/// Drops every `src` key (source spans) from a JSON value.
fn strip_src(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.remove("src");
            m.values_mut().for_each(strip_src);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_src),
        _ => {}
    }
}

fn hash_of<T: serde::Serialize>(x: &T) -> String {
    let mut v = serde_json::to_value(x).unwrap_or(Value::Null);
    strip_src(&mut v);
    sha256_hex(v.to_string().as_bytes())
}

/// The depths pass 1 tallies: every radiometer depth (the bottom's is
/// covered by `bottom`).
fn tally_depths(scene: &ir::Scene) -> Vec<f64> {
    let mut d: Vec<f64> = scene
        .sensors
        .iter()
        .filter_map(|s| match s {
            ir::Sensor::Radiometer { depths_m, .. } => Some(depths_m.clone()),
            _ => None,
        })
        .flatten()
        .collect();
    d.sort_by(f64::total_cmp);
    d.dedup();
    d
}

/// Where the radiometers' tallies are windowed: in a scene that varies
/// across the water each radiometer's planes count only its footprint
/// square, so its place and footprint are what pass 1 tallies (moving one
/// reused the old square's values before this was keyed). Elsewhere the
/// planes span the area and the place does not matter.
fn tally_windows(scene: &ir::Scene, varies: bool) -> Vec<([f64; 2], Option<f64>)> {
    if !varies {
        return Vec::new();
    }
    scene
        .sensors
        .iter()
        .filter_map(|s| match s {
            ir::Sensor::Radiometer {
                at_m, footprint_m, ..
            } => Some((*at_m, *footprint_m)),
            _ => None,
        })
        .collect()
}

/// What of the plan the light field depends on: which passes are enabled
/// (a camera added to a radiometer-only scene needs a photon map) and the
/// propagation area (its centre only where the scene varies across the
/// water: in a horizontally homogeneous scene the light field is the same
/// everywhere, so a square shot elsewhere serves as well).
fn plan_key(plan: &Plan, varies: bool) -> Value {
    let flags: Vec<(&str, bool)> = plan
        .passes
        .iter()
        .map(|p| (p.name.name(), p.enabled))
        .collect();
    let mut key = maps_plan_key(plan, varies);
    key["passes"] = serde_json::json!(flags);
    // Where the radiometers' own pass 1 shoots (it moves with them).
    key["radiometer_area"] = serde_json::to_value(&plan.radiometer_area).unwrap_or(Value::Null);
    key
}

/// What of the plan the photon map depends on: [`plan_key`] without the
/// radiometers' pass and square.
fn maps_plan_key(plan: &Plan, varies: bool) -> Value {
    let flags: Vec<(&str, bool)> = plan
        .passes
        .iter()
        .filter(|p| p.name != crate::scene::plan::Pass::Radiometers)
        .map(|p| (p.name.name(), p.enabled))
        .collect();
    let a = &plan.propagation_area;
    serde_json::json!({
        "passes": flags,
        "bands_simulated": plan.bands_simulated,
        "area_side_m": a.side_m,
        "periodic": a.periodic,
        "center_m": if varies { serde_json::json!(a.center_m) } else { Value::Null },
    })
}

/// Computes the keys of a scene under its plan.
pub fn keys(scene: &ir::Scene, plan: &Plan) -> SceneKeys {
    let mut parts = BTreeMap::new();
    parts.insert("bands", hash_of(&scene.bands));
    // One part per kind of light present, named by its block (`sun`,
    // `moon`, `sky`, `lamp`): a new light kind needs no key of its own.
    let mut lights: BTreeMap<&'static str, Vec<&ir::Light>> = BTreeMap::new();
    for l in &scene.lights {
        lights.entry(l.kind()).or_default().push(l);
    }
    for (kind, group) in lights {
        parts.insert(kind, hash_of(&group));
    }
    parts.insert("surface", hash_of(&scene.surface));
    parts.insert("medium", hash_of(&scene.medium));
    parts.insert("bottom", hash_of(&scene.bottom));
    // An object's `mesh_sha256` is the hash of the bytes this compile read:
    // an edit of the mesh file (watched) changes it.
    parts.insert("objects", hash_of(&scene.objects));
    parts.insert("render", hash_of(&scene.render));
    parts.insert("tally_depths", hash_of(&tally_depths(scene)));
    // Pass 1 estimates Lw toward each radiometer's view.
    parts.insert(
        "radiometer_views",
        hash_of(&crate::render::radiometer_views(scene)),
    );
    // Pass 1 adds the expected upward crossings only where Eu or Eou is read.
    parts.insert(
        "upwelling_read",
        hash_of(&crate::render::light_field::reads_upwelling(scene)),
    );
    let varies = crate::render::inhomogeneous(scene);
    parts.insert("tally_windows", hash_of(&tally_windows(scene, varies)));
    parts.insert("plan", hash_of(&plan_key(plan, varies)));
    let light = sha256_hex(serde_json::to_string(&parts).unwrap_or_default().as_bytes());
    let mut map_parts = parts.clone();
    map_parts.remove("tally_depths");
    map_parts.remove("radiometer_views");
    map_parts.remove("tally_windows");
    map_parts.remove("upwelling_read");
    map_parts.insert("plan", hash_of(&maps_plan_key(plan, varies)));
    let maps = sha256_hex(
        serde_json::to_string(&map_parts)
            .unwrap_or_default()
            .as_bytes(),
    );
    let sensors = scene
        .sensors
        .iter()
        .map(|s| (s.name().to_string(), hash_of(s)))
        .collect();
    SceneKeys {
        light_parts: parts,
        light,
        maps,
        sensors,
    }
}

/// Classifies the change from `old` (None: first compile) to `new`.
pub fn classify(old: Option<&SceneKeys>, new: &SceneKeys) -> Change {
    let Some(old) = old else {
        return Change::First;
    };
    if old.light != new.light {
        // Parts added, edited or removed (a light kind that is gone).
        let mut parts: Vec<&'static str> = new
            .light_parts
            .iter()
            .filter(|(k, v)| old.light_parts.get(*k) != Some(v))
            .map(|(k, _)| *k)
            .collect();
        parts.extend(
            old.light_parts
                .keys()
                .filter(|k| !new.light_parts.contains_key(*k)),
        );
        parts.sort_unstable();
        return Change::Light(parts);
    }
    let mut names: Vec<String> = new
        .sensors
        .iter()
        .filter(|(k, v)| old.sensors.get(*k) != Some(v))
        .map(|(k, _)| k.clone())
        .collect();
    names.extend(
        old.sensors
            .keys()
            .filter(|k| !new.sensors.contains_key(*k))
            .map(|k| format!("{k} (removed)")),
    );
    if names.is_empty() {
        Change::Nothing
    } else {
        Change::Sensors(names)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = "import std.water\nbands 550 nm\n// comment\nsun { zenith = 10 deg irradiance = 1 W/m^2/nm }\nmedium m { base = water.slab(a = A, b = 0.2 /m) }\nsensor p = radiometer { depths = [1 m, 2 m] measure = [Ed, Lu] }\nsensor c = camera { position = (0 m, 0 m, 10 m) look_at = (0 m, 0 m, 0 m) up = (0, 1, 0) fov = FOV resolution = 8 x 8 }\n";

    fn k(a: &str, fov: &str, extra: &str) -> SceneKeys {
        let src = format!("{extra}{}", SCENE.replace("A", a).replace("FOV", fov));
        let s = crate::scene::compile_for_test(&src);
        keys(&s, &s.plan())
    }

    #[test]
    fn sensor_edit_is_a_sensor_change() {
        let a = k("0.1 /m", "20 deg", "");
        let b = k("0.1 /m", "25 deg", "");
        assert_eq!(classify(Some(&a), &b), Change::Sensors(vec!["c".into()]));
    }

    #[test]
    fn medium_edit_is_a_light_change() {
        let a = k("0.1 /m", "20 deg", "");
        let b = k("0.2 /m", "20 deg", "");
        assert_eq!(classify(Some(&a), &b), Change::Light(vec!["medium"]));
    }

    /// Each light kind is its own part, found from the scene's lights: a
    /// lamp added, and then the sun removed, are named as such.
    #[test]
    fn lights_are_keyed_by_kind() {
        let a = k("0.1 /m", "20 deg", "");
        let lamp = "lamp t { position = (0 m, 0 m, -1 m) intensity = 1 W/sr/nm }\n";
        let b = k("0.1 /m", "20 deg", lamp);
        let Change::Light(parts) = classify(Some(&a), &b) else {
            panic!("a lamp is a light change");
        };
        assert!(
            parts.contains(&"lamp") && !parts.contains(&"sun"),
            "{parts:?}"
        );
        let src = format!(
            "{lamp}{}",
            SCENE.replace("A", "0.1 /m").replace("FOV", "20 deg")
        )
        .replace("sun { zenith = 10 deg irradiance = 1 W/m^2/nm }\n", "");
        let s = crate::scene::compile_for_test(&src);
        let Change::Light(parts) = classify(Some(&b), &keys(&s, &s.plan())) else {
            panic!("removing the sun is a light change");
        };
        assert!(
            parts.contains(&"sun") && !parts.contains(&"lamp"),
            "{parts:?}"
        );
    }

    #[test]
    fn moved_text_changes_nothing() {
        let a = k("0.1 /m", "20 deg", "");
        let b = k("0.1 /m", "20 deg", "// a new comment shifts every span\n\n");
        assert_eq!(classify(Some(&a), &b), Change::Nothing);
        assert_eq!(classify(None, &b), Change::First);
    }

    #[test]
    fn a_radiometer_view_is_a_light_change() {
        let a = k("0.1 /m", "20 deg", "");
        let src = SCENE
            .replace("A", "0.1 /m")
            .replace("FOV", "20 deg")
            .replace(
                "measure = [Ed, Lu] }",
                "measure = [Ed, Lu] view = (30 deg, 90 deg) }",
            );
        let s = crate::scene::compile_for_test(&src);
        let b = keys(&s, &s.plan());
        assert_eq!(
            classify(Some(&a), &b),
            Change::Light(vec!["radiometer_views"])
        );
    }

    #[test]
    fn reading_eu_is_a_light_change() {
        let a = k("0.1 /m", "20 deg", "");
        let src = SCENE
            .replace("A", "0.1 /m")
            .replace("FOV", "20 deg")
            .replace("measure = [Ed, Lu]", "measure = [Ed, Eu, Lu]");
        let s = crate::scene::compile_for_test(&src);
        let b = keys(&s, &s.plan());
        assert_eq!(
            classify(Some(&a), &b),
            Change::Light(vec!["upwelling_read"])
        );
    }

    #[test]
    fn radiometer_depths_are_a_light_change() {
        let a = k("0.1 /m", "20 deg", "");
        let src = SCENE
            .replace("A", "0.1 /m")
            .replace("FOV", "20 deg")
            .replace("[1 m, 2 m]", "[1 m, 3 m]");
        let s = crate::scene::compile_for_test(&src);
        let b = keys(&s, &s.plan());
        assert_eq!(classify(Some(&a), &b), Change::Light(vec!["tally_depths"]));
    }
}
