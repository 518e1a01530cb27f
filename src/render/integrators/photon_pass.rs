//! Pass 1: forward Monte Carlo transport of photons from the lights through
//! the air/water surface and the layered water column to the bottom, with
//! the objects (in air and water) and a shaped floor as `geometry::Solids`.
//!
//! Photons are analog: each carries the same power (total flux through the
//! propagation area / photons shot, as in the source paper), is absorbed with
//! probability 1 − ω at each collision and by the bottom with probability
//! 1 − ρ. That is unbiased and keeps every stored photon's flux equal. Free
//! paths are sampled exactly through the stack of homogeneous slabs by
//! spending an exponential optical depth slab by slab.
//!
//! Along the way the tracer tallies, per photon, its crossings of the
//! radiometer depth planes (the exact plane-crossing estimators of Ed, Eu,
//! Eod, Eou and a collision estimate of the nadir Lu), the water-leaving
//! radiance toward each radiometer's view by next-event estimation (see
//! `water_leaving`), and the energy budget. Where the scene allows, Eu and
//! Eou come from each collision's expected upward crossings instead of the
//! counted ones (`upwelling`).
//!
//! For radiometer values deep down, a run may split photons at depth planes
//! and play roulette going up (`importance`): a photon and its copies are
//! walked one after another from a stack, their tallies summed as the shot
//! photon's, so the variance is still that of independent shots. The map's
//! photons are never split.
//!
//! Determinism: photon `i` draws from the counter-based stream (seed, i), and
//! photons are processed in fixed chunks whose partial sums are combined in
//! chunk order, so results are bit-identical at any thread count.

use crate::optics::phase::PhaseMixture;
use crate::optics::phase::scatter_direction;
use crate::render::control::Control;
use crate::render::geometry::SolidId;
use crate::render::importance::{self, DepthImportance};
use crate::render::integrators::march::Truncation;
use crate::render::lights::{Emitted, Emitter, Lights};
use crate::render::medium::optical_depth;
use crate::render::medium::{Column, Slab};
use crate::render::peak_path::truncated_optical_depth;
use crate::render::photon::StoredPhoton;
use crate::render::rng::Rng;
use crate::render::sampling::hemisphere::sample_cosine_hemisphere;
use crate::render::tally::{Budget, Planes, TALLIED, Tally, wrap};
use crate::render::upwelling::{self, UpwellingTables};
use crate::render::water_leaving::{Emission, Event, Paths, View, WaterLeaving};
use crate::scene::ir;
use glam::DVec3;
use rayon::prelude::*;

/// Photons per chunk of work (the unit of deterministic reduction).
pub const CHUNK: u64 = 4096;
/// A photon that has interacted this many times is stopped and counted as lost.
const MAX_EVENTS: u32 = 100_000;

/// Result of pass 1.
pub struct PassOne {
    pub tally: Tally,
    /// Above-surface tallies, `[row][band]` sums and squares: row 0 the
    /// upwelling irradiance Eu(0⁺), row 1 + v the water-leaving radiance
    /// toward view v of [`PassOneSettings::views`].
    pub above_sum: Vec<Vec<f64>>,
    pub above_sq: Vec<Vec<f64>>,
    pub budget: Budget,
    /// Photons stored at scattering events (for the photon map), if asked.
    pub stored: Vec<StoredPhoton>,
    /// Photons stored where they reach a shaped floor or an object
    /// (direction = the surface's normal, facing where they came from), if
    /// asked.
    pub surface: Vec<StoredPhoton>,
    /// The depth splitting the photons ran with, if any.
    pub importance: Option<DepthImportance>,
    /// Side of the square the photons were shot over, m (tallies per unit
    /// area scale with it: [`Lights::per_nm`]).
    pub area_side: f64,
}

/// What pass 1 must do.
#[derive(Clone)]
pub struct PassOneSettings {
    pub photons: u64,
    pub seed: u64,
    pub planes: Planes,
    pub store_photons: bool,
    /// Store arrivals on the floor (flat or shaped) and on objects, for
    /// their irradiance in pass 2. Only where the floor's light varies
    /// across it: a shaped floor, or any floor beside objects (which shade
    /// it); a flat floor alone gets the exact plane tally instead.
    pub store_surface: bool,
    /// Side of the square propagation area, m (periodic in x and y).
    pub area_side: f64,
    /// Centre of the propagation area; also the local origin of stored photons.
    pub area_center: [f64; 2],
    /// The sensors to estimate the water-leaving radiance for: directions
    /// toward them and, in scenes that vary across the water, the footprint
    /// each averages over.
    pub views: Vec<View>,
    /// Splitting and roulette at depth planes, for radiometer values deep in
    /// the water; None = analog photons.
    pub importance: Option<DepthImportance>,
    /// Eu and Eou by the expected crossings of each collision's next flight
    /// (see `upwelling`) where the scene allows; false = counted crossings.
    pub expected_upwelling: bool,
    /// The water-leaving estimate follows the capped-off forward peak as
    /// real scattering (exact); false = delta-M (see `water_leaving`).
    pub follow_peak: bool,
    /// The water-leaving estimate's truncation cone, degrees (see
    /// [`LW_TRUNCATION_DEG`]).
    pub lw_cone_deg: f64,
}

/// Forward-peak truncation angle of the nadir-radiance collision estimator,
/// degrees: as in the march (delta-M), a photon's weight toward the zenith
/// is capped at β̃(θt) inside the forward cone and the attenuation up to the
/// plane uses the extinction less the truncated fraction. Without it a
/// photon travelling almost straight up in water with a Petzold-like peak
/// (β̃ up to 10¹⁰ /sr) would carry an unbounded weight.
pub const LU_TRUNCATION_DEG: f64 = 20.0;

/// Forward-peak truncation angle of the water-leaving estimate when it
/// follows the capped-off peak (`water_leaving`), degrees. Exact at any
/// angle, wider is less noise for a few more legs per path, up to where
/// the peak turns paths sideways: on the validation slab 20° / 30° / 45°
/// gave relative errors 0.158 / 0.101 / 0.071 % for the same photons and
/// time, and at 60° a −0.5 % bias from paths whose legs would turn
/// sideways (docs/accuracy.md).
pub const LW_TRUNCATION_DEG: f64 = 30.0;

/// One chunk's partial sums: tallies, above-surface sums and squares, budget, stored photons.
type ChunkResult = (
    Tally,
    Vec<Vec<f64>>,
    Vec<Vec<f64>>,
    Budget,
    [Vec<StoredPhoton>; 2],
);

/// Runs pass 1.
pub fn trace(
    scene: &ir::Scene,
    lights: &Lights,
    column: &Column,
    set: &PassOneSettings,
) -> PassOne {
    trace_cancellable(scene, lights, column, set, Control::default())
        .expect("pass 1 without a cancel flag always finishes")
}

/// Runs pass 1, checking `ctl`'s stop flag before every chunk (None when
/// it was set: the partial sums are dropped) and counting photons done to
/// its progress sink. Without cancellation the result is bit-identical to
/// [`trace`].
pub fn trace_cancellable(
    scene: &ir::Scene,
    lights: &Lights,
    column: &Column,
    set: &PassOneSettings,
    ctl: Control,
) -> Option<PassOne> {
    let cancelled = || ctl.cancelled();
    let nb = scene.bands.len();
    let np = set.planes.depths.len();
    // Optical depth from the surface to each plane, per band (for the
    // nadir-radiance collision estimator).
    let trunc: Vec<Truncation> = column
        .slabs
        .iter()
        .map(|s| Truncation::new(&s.phase, LU_TRUNCATION_DEG.to_radians()))
        .collect();
    let plane_tau: Vec<Vec<f64>> = (0..nb)
        .map(|b| {
            set.planes
                .depths
                .iter()
                .map(|d| truncated_optical_depth(column, &trunc, *d, b))
                .collect()
        })
        .collect();
    let emitter = lights.emitter(set.area_side);
    // The water-leaving estimate's own cone (wider where it follows the
    // peak: less noise, still exact).
    let lw_trunc: Vec<Truncation> = column
        .slabs
        .iter()
        .map(|s| Truncation::new(&s.phase, set.lw_cone_deg.to_radians()))
        .collect();
    let lw = WaterLeaving::new(column, &set.views, &lw_trunc, set.follow_peak);
    let rows = 1 + lw.len();
    // Expected upwelling crossings: planes without windows, nothing in the
    // water to block a flight (see `upwelling`).
    let expect_up = set.expected_upwelling
        && np > 0
        && column.solids.is_empty()
        && set.planes.windows.iter().all(Option::is_none);
    let up_tables = expect_up.then(|| column.upwelling_tables());
    let full_plane_tau: Vec<Vec<f64>> = (0..nb)
        .map(|b| {
            set.planes
                .depths
                .iter()
                .map(|d| optical_depth(column, *d, b))
                .collect()
        })
        .collect();
    let slab_top_tau: Vec<Vec<f64>> = (0..nb)
        .map(|b| {
            column
                .slabs
                .iter()
                .map(|s| optical_depth(column, s.top, b))
                .collect()
        })
        .collect();
    let lu = Estimators {
        plane_tau: &plane_tau,
        trunc: &trunc,
        lw: &lw,
        up: up_tables.map(|tables| ExpectedUp {
            tables,
            plane_tau: &full_plane_tau,
            slab_top_tau: &slab_top_tau,
        }),
        lamps: lights
            .lamps()
            .filter(|l| l.in_water())
            .map(|l| {
                let (half, c) = (set.area_side / 2.0, set.area_center);
                let p = l.position - DVec3::new(c[0], c[1], 0.0);
                (DVec3::new(wrap(p.x, half), wrap(p.y, half), p.z), l.radius)
            })
            .collect(),
    };
    let chunks = set.photons.div_ceil(CHUNK);
    let results: Vec<ChunkResult> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut t = Tally::new(np, nb);
            let mut above = vec![vec![0.0; nb]; rows];
            let mut above_sq = vec![vec![0.0; nb]; rows];
            let mut budget = Budget {
                shot_per_band: vec![0; nb],
                ..Budget::default()
            };
            let mut stored = [Vec::new(), Vec::new()];
            if cancelled() {
                return (t, above, above_sq, budget, stored);
            }
            let mut local = PhotonTally::new(np, rows, lw.len());
            // The photon in the water and its split copies, reused.
            let mut stack = Vec::new();
            let end = ((c + 1) * CHUNK).min(set.photons);
            for i in c * CHUNK..end {
                local.clear();
                local.paths.reset(set.seed, i);
                let mut rng = Rng::new(set.seed, i);
                // The expected upward crossings draw from a stream of their
                // own (the photon's is unchanged); the water-leaving paths and
                // facets from another (`Paths`).
                let mut nee_rng = Rng::new(set.seed ^ 0x4C57_5EED_0000_0001, i);
                let mut out = Sinks {
                    pt: &mut local,
                    budget: &mut budget,
                    stored: &mut stored,
                };
                let band = trace_one(
                    &emitter,
                    (column, set, &lu),
                    (&mut rng, &mut nee_rng),
                    &mut out,
                    &mut stack,
                );
                budget.shot += 1;
                if let Some(b) = band {
                    budget.shot_per_band[b] += 1;
                    local.flush(&mut t, b);
                    for (k, v) in local.above.iter().enumerate() {
                        above[k][b] += v;
                        above_sq[k][b] += v * v;
                    }
                }
            }
            ctl.advance(end - c * CHUNK);
            (t, above, above_sq, budget, stored)
        })
        .collect();
    if cancelled() {
        return None;
    }
    let mut tally = Tally::new(np, nb);
    let mut above_sum = vec![vec![0.0; nb]; rows];
    let mut above_sq = vec![vec![0.0; nb]; rows];
    let mut budget = Budget {
        shot_per_band: vec![0; nb],
        ..Budget::default()
    };
    let mut stored = Vec::new();
    let mut surface = Vec::new();
    for (t, a, asq, b, [s, f]) in results {
        tally.add(&t);
        for k in 0..rows {
            for j in 0..nb {
                above_sum[k][j] += a[k][j];
                above_sq[k][j] += asq[k][j];
            }
        }
        budget.add(&b);
        stored.extend(s);
        surface.extend(f);
    }
    Some(PassOne {
        tally,
        above_sum,
        above_sq,
        budget,
        stored,
        surface,
        importance: set.importance.clone(),
        area_side: set.area_side,
    })
}

/// One photon's contributions, before they are added to the sums (so the
/// variance is that of per-photon totals, as the estimator requires).
struct PhotonTally {
    /// [quantity][plane]
    x: Vec<Vec<f64>>,
    /// Above-surface contributions: Eu, then Lw per view.
    above: Vec<f64>,
    touched: bool,
    /// The flight under way started at a collision whose expected upward
    /// crossings were added: its own are not counted.
    skip_up: bool,
    /// The photon's paths toward the water-leaving views.
    paths: Paths,
}

impl PhotonTally {
    fn new(planes: usize, above_rows: usize, views: usize) -> Self {
        PhotonTally {
            x: vec![vec![0.0; planes]; TALLIED.len()],
            above: vec![0.0; above_rows],
            touched: false,
            skip_up: false,
            paths: Paths::new(views),
        }
    }
    fn clear(&mut self) {
        if self.touched {
            for q in &mut self.x {
                q.iter_mut().for_each(|v| *v = 0.0);
            }
        }
        self.above.iter_mut().for_each(|v| *v = 0.0);
        self.touched = false;
    }
    /// A crossing of plane `p` with direction cosine `mu` (positive
    /// downward) by a photon of weight `w`.
    fn cross(&mut self, p: usize, mu: f64, w: f64) {
        if w == 0.0 || (mu <= 0.0 && self.skip_up) {
            return;
        }
        self.touched = true;
        let s = crate::render::tally::scalar_irradiance_weight(mu);
        if mu > 0.0 {
            self.x[0][p] += w;
            self.x[2][p] += w * s;
        } else {
            self.x[1][p] += w;
            self.x[3][p] += w * s;
        }
    }

    /// Crossings of every plane at depth 0 by a photon entering the water
    /// (or turned back into it) at area-relative `at`, each weighted by its
    /// plane's window.
    fn cross_surface(&mut self, planes: &Planes, mu: f64, w: f64, at: DVec3) {
        for p in 0..planes.depths.partition_point(|d| *d <= 0.0) {
            let g = planes.window(p).map_or(1.0, |win| win.weight(at.x, at.y));
            self.cross(p, mu, w * g);
        }
    }

    /// Adds the upward crossings of every plane above `depth` that the next
    /// flight of a collision in (slab, band) is expected to make: `mu_i` the
    /// arriving direction's upward cosine, `w` the weight times the albedo.
    /// Near the horizon (|μᵢ| below `upwelling::SAMPLED_BELOW`) a forward
    /// peak straddles it and G changes faster than the table's nodes: there
    /// the next flight's directions are drawn instead (`upwelling::SAMPLES`
    /// of them from `rng`), each adding its exact expected crossings.
    #[allow(clippy::too_many_arguments)]
    fn add_expected_up(
        &mut self,
        up: &ExpectedUp,
        col: &Column,
        planes: &Planes,
        (slab, band): (usize, usize),
        depth: f64,
        dir: DVec3,
        w: f64,
        rng: &mut Rng,
    ) {
        // Strictly above, as a flight from `depth` counts them.
        let above = planes.depths.partition_point(|d| *d < depth);
        if w == 0.0 || above == 0 {
            return;
        }
        self.touched = true;
        let s = &col.slabs[slab];
        let tau_here = up.slab_top_tau[band][slab] + s.c[band] * (depth - s.top);
        let dtau = |p: usize| (tau_here - up.plane_tau[band][p]).max(0.0);
        if dir.z.abs() < upwelling::SAMPLED_BELOW {
            let wk = w / upwelling::SAMPLES as f64;
            for _ in 0..upwelling::SAMPLES {
                let mu = scatter(&s.phase, band, dir, rng).z;
                if mu <= 0.0 {
                    continue;
                }
                let sw = crate::render::tally::scalar_irradiance_weight(mu);
                for p in 0..above {
                    let e = wk * (-dtau(p) / mu).exp();
                    self.x[1][p] += e;
                    self.x[3][p] += e * sw;
                }
            }
            return;
        }
        let at = up.tables.at(col, slab, band, dir.z);
        for p in 0..above {
            let (g, h) = at.eval(dtau(p));
            self.x[1][p] += w * g;
            self.x[3][p] += w * h;
        }
    }

    /// Adds to the nadir-radiance estimate of every plane above `depth` a
    /// source of strength `s` (per sr) at `depth`, attenuated up to each
    /// plane: `tau_planes[p]` and `tau_here` are optical depths from the
    /// surface in the photon's band.
    #[allow(clippy::too_many_arguments)]
    fn add_upward_source(
        &mut self,
        planes: &Planes,
        tau_planes: &[f64],
        depth: f64,
        tau_here: f64,
        s: f64,
        at: DVec3,
    ) {
        let above = planes.depths.partition_point(|&d| d <= depth);
        if above == 0 || s == 0.0 {
            return;
        }
        self.touched = true;
        for p in 0..above {
            // The nadir view from a plane's footprint sees the source only
            // when it lies under the footprint.
            let g = planes.window(p).map_or(1.0, |w| w.weight(at.x, at.y));
            self.x[4][p] += g * s * (tau_planes[p] - tau_here).exp();
        }
    }
    /// Adds the water-leaving radiance an event `at` sends toward every
    /// view (see `water_leaving`).
    fn add_water_leaving(&mut self, lw: &WaterLeaving, col: &Column, at: Event, emit: Emission) {
        lw.add(col, at, emit, &mut self.paths, &mut self.above[1..]);
    }

    fn flush(&self, t: &mut Tally, band: usize) {
        if !self.touched {
            return;
        }
        for q in 0..self.x.len() {
            for (p, &v) in self.x[q].iter().enumerate() {
                if v != 0.0 {
                    t.sum[q][p][band] += v;
                    t.sum_sq[q][p][band] += v * v;
                }
            }
        }
    }
}

/// What the collision estimators of one pass need, prepared once: the
/// truncated optical depth of each plane per band, the truncation per slab,
/// and the water-leaving views.
struct Estimators<'a> {
    plane_tau: &'a [Vec<f64>],
    trunc: &'a [Truncation],
    lw: &'a WaterLeaving,
    /// The expected-value estimator of Eu and Eou, where it applies.
    up: Option<ExpectedUp<'a>>,
    /// The lamps in the water, area-relative (wrapped) centres and radii.
    lamps: Vec<(DVec3, f64)>,
}

impl Estimators<'_> {
    /// Where a flight from area-relative `pos` along `dir` meets a lamp's
    /// body within `reach`, if it does.
    fn lamp_hit(&self, pos: DVec3, dir: DVec3, reach: f64) -> Option<f64> {
        self.lamps
            .iter()
            .filter_map(|&(c, r)| crate::render::lights::lamp::sphere_hit(c, r, pos, dir, reach))
            .min_by(f64::total_cmp)
    }
}

/// What the expected upwelling crossings need: the tables, and per band the
/// optical depth (untruncated) of each plane and of each slab's top.
struct ExpectedUp<'a> {
    tables: &'a UpwellingTables,
    plane_tau: &'a [Vec<f64>],
    slab_top_tau: &'a [Vec<f64>],
}

/// Tallies crossings of the planes strictly between depths `z0` and `z1`
/// (half-open, so a plane is counted once however the photon reaches it)
/// by a photon at `from` (depth `z0`) moving along `dir`.
#[allow(clippy::too_many_arguments)]
fn cross_planes(
    planes: &Planes,
    z0: f64,
    z1: f64,
    mu: f64,
    w: f64,
    from: DVec3,
    dir: DVec3,
    pt: &mut PhotonTally,
) {
    let d = &planes.depths;
    let range = if z1 > z0 {
        d.partition_point(|&x| x <= z0)..d.partition_point(|&x| x <= z1)
    } else if z1 < z0 {
        d.partition_point(|&x| x < z1)..d.partition_point(|&x| x < z0)
    } else {
        return;
    };
    for p in range {
        let g = planes.window(p).map_or(1.0, |win| {
            let s = (d[p] - z0) / mu;
            win.weight(from.x + dir.x * s, from.y + dir.y * s)
        });
        pt.cross(p, mu, w * g);
    }
}

/// What a photon's way to the water reads: the column, the pass's
/// settings, the area's centre (positions are relative to it) and the power
/// each photon carries.
#[derive(Clone, Copy)]
struct Entry<'a> {
    col: &'a Column,
    set: &'a PassOneSettings,
    origin: DVec3,
    flux: f64,
}

/// What one shot photon writes as it goes: its tallies, the energy budget
/// and the stored photons (volume, surfaces).
struct Sinks<'a> {
    pt: &'a mut PhotonTally,
    budget: &'a mut Budget,
    stored: &'a mut [Vec<StoredPhoton>; 2],
}

fn trace_one(
    emitter: &Emitter,
    (col, set, est): (&Column, &PassOneSettings, &Estimators),
    (rng, nee_rng): (&mut Rng, &mut Rng),
    out: &mut Sinks,
    stack: &mut Vec<InWater>,
) -> Option<usize> {
    let emitted = emitter.emit(rng)?;
    let band = emitted.band;
    let half = set.area_side / 2.0;
    // Positions are kept relative to the area's centre (so scenes far from
    // the world origin keep their precision) and wrapped periodically.
    let origin = DVec3::new(set.area_center[0], set.area_center[1], 0.0);
    let flux = emitter.photon_power(set.photons);
    let entry = Entry {
        col,
        set,
        origin,
        flux,
    };
    let start = match emitted.at {
        None => enter_water(emitted, &entry, rng, out),
        Some(at) => {
            let p = at - origin;
            let pos = DVec3::new(wrap(p.x, half), wrap(p.y, half), p.z);
            if pos.z < 0.0 {
                // A lamp under water: the walk starts on the lamp's surface,
                // straight from it (its direct light comes by next-event
                // estimation).
                let pos = pos + emitted.dir * emitted.radius;
                Some(InWater {
                    pos,
                    dir: emitted.dir,
                    depth: -pos.z,
                    weight: 1.0,
                    order: 0,
                    direct: true,
                    from_collision: false,
                })
            } else {
                lamp_into_water(emitted, pos, &entry, rng, out)
            }
        }
    };
    let Some(start) = start else {
        return Some(band);
    };
    let walk = Walk {
        col,
        set,
        est,
        band,
        n: col.n[band],
        half,
        origin,
        flux,
    };
    let mut copies_left = importance::MAX_COPIES;
    stack.clear();
    stack.push(start);
    while let Some(photon) = stack.pop() {
        walk.run(photon, (rng, nee_rng), out, (&mut *stack, &mut copies_left));
    }
    Some(band)
}

/// A sun or sky photon from its entry point on the surface, drawn uniform
/// over the area: past the objects above the water and through the
/// surface. None when it does not enter the water (absorbed by an object,
/// reflected to the sky, masked).
fn enter_water(emitted: Emitted, e: &Entry, rng: &mut Rng, out: &mut Sinks) -> Option<InWater> {
    let (col, set) = (e.col, e.set);
    let mut dir = emitted.dir;
    let band = emitted.band;
    // Straight from the sun's disk until something scatters or reflects it.
    let mut direct = emitted.from_sun;
    let half = set.area_side / 2.0;
    let mut pos = DVec3::new(
        (rng.next_f64() - 0.5) * set.area_side,
        (rng.next_f64() - 0.5) * set.area_side,
        0.0,
    );
    // Objects above the water first (a pier's deck shades the water).
    if col.solids.top_z > 0.0 {
        let leg = (pos, dir, band, direct);
        let (p, d) = air_leg(e, leg, None, rng, out)?;
        pos = DVec3::new(wrap(p.x, half), wrap(p.y, half), 0.0);
        // Reflected by an object: no longer the sun's direct beam.
        direct &= d == dir;
        dir = d;
    }
    cross_into_water(e, (pos, dir, band, direct), rng, out)
}

/// A photon of a lamp above the water, from the lamp at area-relative
/// `pos`: past the objects (stored on them straight from the lamp, whose
/// light on objects in the air comes by next-event estimation) and through
/// the surface. In the water it stays direct under a flat surface or
/// sub-grid waves, where the lamp's refracted light comes by next-event
/// estimation too ([`crate::render::lights::lamp::Lamp::reaches_water`]);
/// under a resolved wave field its light there comes from the photons.
fn lamp_into_water(
    emitted: Emitted,
    pos: DVec3,
    e: &Entry,
    rng: &mut Rng,
    out: &mut Sinks,
) -> Option<InWater> {
    let (col, set) = (e.col, e.set);
    let (mut dir, band) = (emitted.dir, emitted.band);
    let half = set.area_side / 2.0;
    let mut direct = crate::render::lights::lamp::through_surface(col);
    let at;
    if col.solids.top_z > 0.0 {
        let surface = if dir.z < 0.0 {
            pos + dir * (pos.z / -dir.z)
        } else {
            pos
        };
        let leg = (surface, dir, band, true);
        let (p, d) = air_leg(e, leg, Some(pos), rng, out)?;
        at = p;
        // Reflected by an object: no longer the lamp's direct light.
        direct &= d == dir;
        dir = d;
    } else if dir.z >= 0.0 {
        out.budget.escaped_up += 1;
        return None;
    } else {
        at = pos + dir * (pos.z / -dir.z);
    }
    let at = DVec3::new(wrap(at.x, half), wrap(at.y, half), 0.0);
    cross_into_water(e, (at, dir, band, direct), rng, out)
}

/// Air → water at area-relative `pos` on the mean surface: Fresnel
/// reflection back to the sky, or the refracted photon's walk start.
fn cross_into_water(
    e: &Entry,
    (pos, dir, band, direct): (DVec3, DVec3, usize, bool),
    rng: &mut Rng,
    out: &mut Sinks,
) -> Option<InWater> {
    let (col, set, origin) = (e.col, e.set, e.origin);
    let (pt, budget) = (&mut *out.pt, &mut *out.budget);
    budget.interactions += 1;
    let c = col.surface.cross(
        pos.x + origin.x,
        pos.y + origin.y,
        dir,
        col.n[band],
        rng.next_2d(),
    );
    let weight = c.weight;
    if weight <= 0.0 {
        budget.masked += 1;
        return None;
    }
    if rng.next_f64() < c.reflectance {
        if c.reflected.is_none() {
            budget.masked += 1;
            return None;
        }
        budget.escaped_up += 1;
        pt.above[0] += weight;
        return None;
    }
    let Some(down) = c.transmitted else {
        budget.masked += 1;
        return None;
    };
    // Entering water at depth 0 counts as a downward crossing of a plane at 0.
    pt.cross_surface(&set.planes, -down.z, weight, pos);
    Some(InWater {
        pos,
        dir: down,
        depth: 0.0,
        weight,
        order: 0,
        direct,
        from_collision: false,
    })
}

/// A photon in the water where its walk starts: just entered, or a copy
/// split off where it crossed an importance plane going down.
struct InWater {
    /// Area-relative position.
    pos: DVec3,
    dir: DVec3,
    depth: f64,
    weight: f64,
    /// Scattering events so far.
    order: u16,
    /// Straight from a light whose direct light next-event estimation
    /// adds (see [`crate::render::photon::DIRECT`]).
    direct: bool,
    /// Its flight started at a collision (see `PhotonTally::skip_up`).
    from_collision: bool,
}

/// What every walk of one shot photon shares: its band and what it knows
/// of the scene.
struct Walk<'a> {
    col: &'a Column,
    set: &'a PassOneSettings,
    est: &'a Estimators<'a>,
    band: usize,
    /// The water's refractive index in the band.
    n: f64,
    /// Half the propagation area's side.
    half: f64,
    /// The area's centre (positions are relative to it).
    origin: DVec3,
    /// Power of a photon of weight 1, W.
    flux: f64,
}

/// The new direction of a photon scattered by `mix` in `band`.
fn scatter(mix: &PhaseMixture, band: usize, dir: DVec3, rng: &mut Rng) -> DVec3 {
    let cos = mix.sample_cos(band, rng.next_f64(), rng.next_f64());
    let phi = std::f64::consts::TAU * rng.next_f64();
    scatter_direction(dir, cos, phi).normalize()
}

impl Walk<'_> {
    /// Follows `photon` through the water until it is absorbed, leaves or
    /// is lost, tallying as it goes; copies it splits into go on `stack`
    /// (at most `copies_left` more for this shot photon).
    fn run(
        &self,
        photon: InWater,
        (rng, nee_rng): (&mut Rng, &mut Rng),
        out: &mut Sinks,
        (stack, copies_left): (&mut Vec<InWater>, &mut u32),
    ) {
        let (pt, budget, stored) = (&mut *out.pt, &mut *out.budget, &mut *out.stored);
        let Walk {
            col,
            set,
            est,
            band,
            n,
            half,
            origin,
            flux,
        } = *self;
        let InWater {
            mut pos,
            mut dir,
            mut depth,
            mut weight,
            mut order,
            mut direct,
            mut from_collision,
        } = photon;
        let (plane_tau, trunc) = (est.plane_tau, est.trunc);
        let planes = &set.planes;
        let tau_planes = &plane_tau[band];
        let mut events = 0u32;
        loop {
            events += 1;
            if events > MAX_EVENTS {
                budget.lost_events += 1;
                return;
            }
            let mu = -dir.z; // positive downward
            pt.skip_up = from_collision && est.up.is_some();
            // Sample an optical depth and spend it slab by slab.
            let mut tau = -(1.0 - rng.next_f64()).ln();
            let mut i = col.slab_index(depth, mu > 0.0);
            let mut hit_boundary = None; // Some(true) bottom, Some(false) surface
            let mut floor_normal = DVec3::Z;
            let mut solid = SolidId::Bottom;
            let start = pos;
            let new_depth;
            loop {
                let Slab {
                    top,
                    bottom: bot,
                    c,
                    ..
                } = &col.slabs[i];
                let c = c[band];
                let (slab_bound, going_down) = if mu > 0.0 {
                    (*bot, true)
                } else {
                    (*top, false)
                };
                // An importance plane before the slab's edge ends the leg there.
                let split_plane = set
                    .importance
                    .as_ref()
                    .and_then(|imp| imp.next_plane(band, depth, going_down))
                    .filter(|z| {
                        if going_down {
                            *z < slab_bound
                        } else {
                            *z > slab_bound
                        }
                    });
                let bound = split_plane.unwrap_or(slab_bound);
                let dist_to_bound = if mu.abs() < 1e-12 {
                    f64::INFINITY
                } else {
                    (bound - depth) / mu
                };
                let tau_to_bound = if c > 0.0 {
                    c * dist_to_bound
                } else if dist_to_bound.is_finite() {
                    0.0
                } else {
                    f64::INFINITY
                };
                // A lamp's body absorbs what comes back to it (its light
                // leaves from its surface; the cameras and the reference
                // tracer see it opaque).
                if !est.lamps.is_empty() {
                    let leg = if tau < tau_to_bound {
                        tau / c
                    } else {
                        dist_to_bound
                    };
                    if let Some(t) = est.lamp_hit(pos, dir, leg) {
                        cross_planes(planes, depth, depth + t * mu, mu, weight, pos, dir, pt);
                        budget.absorbed_objects += 1;
                        return;
                    }
                }
                // A shaped floor or an object may cut this leg short.
                if !col.solids.is_empty() {
                    let leg = if tau < tau_to_bound {
                        tau / c
                    } else {
                        dist_to_bound
                    };
                    if let Some(h) = col.solids.hit(pos + origin, dir, leg) {
                        new_depth = depth + h.t * mu;
                        cross_planes(planes, depth, new_depth, mu, weight, pos, dir, pt);
                        pos += dir * h.t;
                        floor_normal = h.normal;
                        solid = h.solid;
                        hit_boundary = Some(true);
                        break;
                    }
                }
                if tau < tau_to_bound {
                    let s = tau / c;
                    new_depth = depth + s * mu;
                    pos += dir * s;
                    break;
                }
                tau -= tau_to_bound;
                if !dist_to_bound.is_finite() {
                    budget.lost_below += 1;
                    return;
                }
                let leg_start = pos;
                pos += dir * dist_to_bound;
                let next = if going_down { i + 1 } else { i.wrapping_sub(1) };
                cross_planes(planes, depth, bound, mu, weight, leg_start, dir, pt);
                depth = bound;
                if split_plane.is_some() {
                    // Down: two photons of half the weight go on (the copy
                    // with a fresh free path; both are memoryless). Up: one
                    // in two goes on at twice the weight.
                    if going_down && *copies_left > 0 {
                        weight /= 2.0;
                        *copies_left -= 1;
                        budget.split += 1;
                        stack.push(InWater {
                            pos,
                            dir,
                            depth,
                            weight,
                            order,
                            direct,
                            from_collision,
                        });
                    } else if !going_down {
                        if rng.next_f64() < 0.5 {
                            budget.rouletted += 1;
                            return;
                        }
                        weight *= 2.0;
                    }
                    continue;
                }
                if going_down
                    && (next >= col.slabs.len()
                        || col.bottom.as_ref().is_some_and(|b| bound >= b.0))
                {
                    hit_boundary = Some(true);
                    new_depth = bound;
                    break;
                }
                if !going_down && (i == 0 || bound <= 0.0) {
                    hit_boundary = Some(false);
                    new_depth = 0.0;
                    break;
                }
                i = next;
            }
            if hit_boundary.is_none() {
                // The last leg started at the last slab boundary crossed (or the
                // flight's start): recover it from the position.
                let from = pos - dir * ((new_depth - depth) / mu);
                let from = if mu.abs() < 1e-12 { start } else { from };
                cross_planes(planes, depth, new_depth, mu, weight, from, dir, pt);
            }
            depth = new_depth;
            pos.x = wrap(pos.x, half);
            pos.y = wrap(pos.y, half);
            pos.z = -depth;
            budget.interactions += 1;
            match hit_boundary {
                Some(true) => {
                    // Lambertian bottom or object (or the end of the column).
                    let rho = match (&col.bottom, solid) {
                        (_, SolidId::Object(_)) => col.solids.reflectance(solid, &[], band),
                        (Some((_, refl)), SolidId::Bottom) => refl[band],
                        (None, SolidId::Bottom) => {
                            budget.lost_below += 1;
                            return;
                        }
                    };
                    {
                        // Lambertian radiance ρE/π, E's estimate being this arrival
                        // (on a sloping floor the radiance is the same in every
                        // direction, so the nadir view sees it unchanged).
                        let s = weight * rho / std::f64::consts::PI;
                        let t = truncated_optical_depth(col, trunc, depth, band);
                        pt.add_upward_source(planes, tau_planes, depth, t, s, pos);
                        // Toward each view: intensity ρΦ cos/π about the normal.
                        let normal = floor_normal;
                        pt.add_water_leaving(
                            est.lw,
                            col,
                            Event::new(pos, origin, depth, band),
                            Emission::Lambertian {
                                radiance: s,
                                normal,
                            },
                        );
                    }
                    if set.store_surface {
                        let p = StoredPhoton::new(
                            pos + origin,
                            origin,
                            floor_normal,
                            flux * weight,
                            band as u16,
                        );
                        stored[1].push(if direct { p.with_direct() } else { p });
                    }
                    if rng.next_f64() >= rho {
                        if solid == SolidId::Bottom {
                            budget.absorbed_bottom += 1;
                        } else {
                            budget.absorbed_objects += 1;
                        }
                        return;
                    }
                    dir = sample_cosine_hemisphere(floor_normal, rng.next_2d());
                    direct = false;
                    // The floor's flights are counted, the nudge's crossing too.
                    from_collision = false;
                    pt.skip_up = false;
                    // Off the floor, so the next flight starts in the water.
                    let on_floor = depth;
                    pos += floor_normal * 1e-7;
                    depth = -pos.z;
                    // A plane at the floor's depth sees the reflected light
                    // leave: the nudge above must not step over it.
                    if dir.z > 0.0 && depth < on_floor {
                        let above = on_floor * (1.0 + 1e-12) + 1e-12;
                        cross_planes(planes, above, depth, -dir.z, weight, pos, dir, pt);
                    }
                }
                Some(false) => {
                    // Water → air; total internal reflection beyond the critical angle.
                    let c = col.surface.cross(
                        pos.x + origin.x,
                        pos.y + origin.y,
                        dir,
                        n,
                        rng.next_2d(),
                    );
                    weight *= c.weight;
                    if weight <= 0.0 {
                        budget.masked += 1;
                        return;
                    }
                    if rng.next_f64() < c.reflectance {
                        let Some(d) = c.reflected else {
                            budget.masked += 1;
                            return;
                        };
                        dir = d;
                        from_collision = false;
                        pt.cross_surface(planes, -dir.z, weight, pos);
                    } else {
                        if c.transmitted.is_none() {
                            budget.masked += 1;
                            return;
                        }
                        budget.escaped_up += 1;
                        pt.above[0] += weight;
                        return;
                    }
                }
                None => {
                    let Slab {
                        albedo: w,
                        phase: mix,
                        ..
                    } = &col.slabs[col.slab_index(depth, mu > 0.0)];
                    if let Some(up) = &est.up {
                        let slab = col.slab_index(depth, mu > 0.0);
                        let wa = weight * w[band];
                        let at = (slab, band);
                        pt.add_expected_up(up, col, planes, at, depth, dir, wa, nee_rng);
                    }
                    if rng.next_f64() >= w[band] {
                        budget.absorbed_water += 1;
                        return;
                    }
                    order = order.saturating_add(1);
                    budget.scattered += 1;
                    let slab = col.slab_index(depth, mu > 0.0);
                    // This event scatters power toward u with density β̃(dir·u)
                    // per sr, capped inside each estimate's truncation cone.
                    let emit = Emission::Scatter {
                        mix,
                        slab,
                        dir,
                        weight,
                    };
                    if planes.depths.first().is_some_and(|p| *p < depth) {
                        // Collision estimator of the nadir radiance.
                        let t = truncated_optical_depth(col, trunc, depth, band);
                        let s = emit.toward(DVec3::Z, band, trunc);
                        pt.add_upward_source(planes, tau_planes, depth, t, s, pos);
                    }
                    pt.add_water_leaving(est.lw, col, Event::new(pos, origin, depth, band), emit);
                    if set.store_photons {
                        let p = StoredPhoton::new(
                            pos + origin,
                            origin,
                            dir,
                            flux * weight,
                            band as u16,
                        )
                        .with_order(order);
                        stored[0].push(if direct { p.with_direct() } else { p });
                    }
                    direct = false;
                    from_collision = true;
                    dir = scatter(mix, band, dir, rng);
                }
            }
        }
    }
}

/// Bounces on objects above the water, for a photon from the sky along
/// `dir` that would reach the mean surface at area-relative `at`, or from a
/// lamp at area-relative `start` (`direct` when it comes straight from the
/// sun's disk or a lamp): where it meets the water (area-relative position
/// on z = 0, direction), or None when an object absorbed it or it went
/// back to the sky. Arrivals on objects are stored for their irradiance in
/// pass 2.
fn air_leg(
    e: &Entry,
    (at, mut dir, band, direct): (DVec3, DVec3, usize, bool),
    start: Option<DVec3>,
    rng: &mut Rng,
    out: &mut Sinks,
) -> Option<(DVec3, DVec3)> {
    let Entry {
        col,
        set,
        origin,
        flux,
    } = *e;
    let (budget, stored) = (&mut *out.budget, &mut *out.stored);
    let solids = &col.solids;
    let down = (-dir.z).max(1e-12);
    let (mut from, mut reach) = match start {
        // From the lamp to the water, or far enough to leave every object.
        Some(p) => (p + origin, if dir.z < 0.0 { p.z / down } else { 1e5 }),
        None => {
            // Just above the highest object, on the line to the surface point.
            let lift = (solids.top_z + 1e-3) / down;
            (at + origin - dir * lift, lift)
        }
    };
    for bounce in 0..16 {
        let Some(h) = solids.object_hit(from, dir, reach) else {
            if dir.z >= 0.0 {
                budget.escaped_up += 1;
                return None;
            }
            return Some((from + dir * (from.z / -dir.z) - origin, dir));
        };
        budget.interactions += 1;
        let p = from + dir * h.t;
        if set.store_surface {
            let s = StoredPhoton::new(p, origin, h.normal, flux, band as u16);
            stored[1].push(if direct && bounce == 0 {
                s.with_direct()
            } else {
                s
            });
        }
        if rng.next_f64() >= solids.reflectance(h.solid, &[], band) {
            budget.absorbed_objects += 1;
            return None;
        }
        dir = sample_cosine_hemisphere(h.normal, rng.next_2d());
        from = p + h.normal * 1e-6;
        // To the water (or far enough to leave every object when going up).
        reach = if dir.z < 0.0 {
            from.z.max(0.0) / -dir.z
        } else {
            1e5
        };
    }
    budget.lost_events += 1;
    None
}
