//! `shoal bench FILE`: throughput of pass 1 and of the photon map, the
//! figures the performance targets are stated in (docs/accuracy.md,
//! docs/architecture.md): photon interactions per second at one thread and
//! at all of them, with and without the expected upwelling crossings, and
//! k-nearest queries per second and bytes per photon of a 1 M-photon map.

use crate::render::{integrators::photon_pass, lights::Lights, medium, photon_map, tally};
use crate::scene::ir::Scene;

/// Times pass 1 on `scene` with `photons` photons and a synthetic 1 M-photon
/// map, handing each result line to `line` as it is measured.
pub fn run(scene: &Scene, photons: u64, mut line: impl FnMut(&str)) -> Result<(), String> {
    let lights = Lights::new(scene);
    let column = medium::Column::new(scene)?;
    let plan = scene.plan();
    let set = photon_pass::PassOneSettings {
        photons,
        seed: 1,
        planes: tally::Planes::global(vec![1.0, 5.0]),
        store_photons: false,
        store_surface: false,
        area_side: plan.propagation_area.side_m,
        area_center: plan.propagation_area.center_m,
        views: Vec::new(),
        importance: None,
        // Transport alone: the expected upwelling crossings are timed apart.
        expected_upwelling: false,
        follow_peak: true,
        lw_cone_deg: photon_pass::LW_TRUNCATION_DEG,
    };
    let mut rates = Vec::new();
    for threads in [1, rayon::current_num_threads()] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| format!("cannot start {threads} threads: {e}"))?;
        let t = std::time::Instant::now();
        let p1 = pool.install(|| photon_pass::trace(scene, &lights, &column, &set));
        let s = t.elapsed().as_secs_f64();
        let rate = p1.budget.interactions as f64 / s;
        line(&format!(
            "pass 1, {threads} thread(s): {photons} photons in {s:.2} s = {:.2} M photons/s, {:.2} M interactions/s",
            photons as f64 / s / 1e6,
            rate / 1e6
        ));
        rates.push(rate);
    }
    if rates.len() == 2 {
        line(&format!(
            "speed-up 1 → {} threads: {:.2}×",
            rayon::current_num_threads(),
            rates[1] / rates[0]
        ));
    }
    // The same with Eu and Eou from the expected crossings at both planes.
    let expected = photon_pass::PassOneSettings {
        expected_upwelling: true,
        ..set
    };
    let t = std::time::Instant::now();
    let p1 = photon_pass::trace(scene, &lights, &column, &expected);
    let s = t.elapsed().as_secs_f64();
    line(&format!(
        "pass 1 with the expected upwelling crossings, {} thread(s): {:.2} M interactions/s",
        rayon::current_num_threads(),
        p1.budget.interactions as f64 / s / 1e6
    ));
    let q = photon_map::bench_queries(1_000_000, 50, 20_000);
    line(&format!(
        "photon map, 1 M photons: build {:.2} s, {:.0} k-NN (k = 50) estimates/s and {:.0} two-step spectral estimates/s per thread, {:.1} bytes/photon",
        q.build_s, q.queries_per_s, q.spectral_queries_per_s, q.bytes_per_photon
    ));
    Ok(())
}
