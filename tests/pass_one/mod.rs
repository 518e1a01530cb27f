//! The validation slab with its params set, and pass 1 run on it directly:
//! shared by the accuracy, reference and estimator tests. Each test file
//! uses what it needs of this module.
#![allow(dead_code)]

use shoal::render::importance::DepthImportance;
use shoal::render::integrators::photon_pass::{self, PassOne};
use shoal::render::{lights::Lights, medium::Column, tally};
use shoal::scene::ir::{self, Scene};
use std::path::Path;

/// lang_examples/validation/slab.shoal with its params set to `pairs`.
pub fn slab(pairs: &[(&str, &str)]) -> Scene {
    let sets: Vec<(String, String)> = pairs
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    let c = shoal::compile_file(Path::new("lang_examples/validation/slab.shoal"), &sets);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}

/// Pass 1 settings over a 10 m square, tallying at `depths`.
fn settings(photons: u64, seed: u64, depths: Vec<f64>) -> photon_pass::PassOneSettings {
    photon_pass::PassOneSettings {
        photons,
        seed,
        planes: tally::Planes::global(depths),
        store_photons: false,
        store_surface: false,
        area_side: 10.0,
        area_center: [0.0, 0.0],
        views: Vec::new(),
        importance: None,
        expected_upwelling: false,
        follow_peak: true,
        lw_cone_deg: photon_pass::LW_TRUNCATION_DEG,
    }
}

/// Pass 1 over the scene's own radiometer planes: analog photons with
/// counted crossings (`importance` None, `expected` false) is the estimator
/// every other is checked against.
pub fn pass(
    scene: &Scene,
    photons: u64,
    seed: u64,
    importance: Option<DepthImportance>,
    expected: bool,
) -> PassOne {
    let lights = Lights::new(scene);
    let column = Column::new(scene).unwrap();
    let depths = match &scene.sensors[0] {
        ir::Sensor::Radiometer { depths_m, .. } => depths_m.clone(),
        _ => unreachable!("the slab's sensor is a radiometer"),
    };
    let set = photon_pass::PassOneSettings {
        importance,
        expected_upwelling: expected,
        follow_peak: true,
        lw_cone_deg: photon_pass::LW_TRUNCATION_DEG,
        ..settings(photons, seed, depths)
    };
    photon_pass::trace(scene, &lights, &column, &set)
}

/// The importance from an analog pilot of 50 000 photons (its own seed)
/// down to `deepest` m, as a target-driven render makes it.
pub fn importance(scene: &Scene, deepest: f64) -> DepthImportance {
    let lights = Lights::new(scene);
    let column = Column::new(scene).unwrap();
    let grid = DepthImportance::grid(deepest);
    let set = settings(50_000, 99, grid.clone());
    let pilot = photon_pass::trace(scene, &lights, &column, &set);
    DepthImportance::from_pilot(&pilot, &grid, &column)
}

/// Quantity `q` (index into `tally::TALLIED`) at `plane` in `band`, per
/// photon shot: mean and standard error.
pub fn value(p: &PassOne, q: usize, plane: usize, band: usize) -> (f64, f64) {
    let (s, s2) = (p.tally.sum[q][plane][band], p.tally.sum_sq[q][plane][band]);
    let n = p.budget.shot as f64;
    let mean = s / n;
    let var = (s2 / n - mean * mean).max(0.0) * n / (n - 1.0);
    (mean, (var / n).sqrt())
}
