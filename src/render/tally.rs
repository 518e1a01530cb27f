//! What pass 1 counts: the depth planes (with their footprint windows), the
//! plane-crossing sums per quantity, plane and band, and the energy budget.

use crate::scene::ir;

/// Depth planes at which crossings are tallied.
#[derive(Clone, Debug, Default)]
pub struct Planes {
    /// Depths, m (≥ 0), non-decreasing (a depth repeats when several
    /// radiometers with their own footprints ask for it).
    pub depths: Vec<f64>,
    /// Per plane, the square it tallies over; empty (or None) = the whole
    /// propagation area, exact in a horizontally homogeneous scene.
    pub windows: Vec<Option<Window>>,
}

impl Planes {
    /// Planes over the whole area.
    pub fn global(depths: Vec<f64>) -> Planes {
        Planes {
            depths,
            windows: Vec::new(),
        }
    }
    pub(crate) fn window(&self, p: usize) -> Option<&Window> {
        self.windows.get(p).and_then(Option::as_ref)
    }
}

/// A horizontal square a plane tallies over: a radiometer's footprint.
#[derive(Clone, Copy, Debug)]
pub struct Window {
    /// Centre relative to the propagation area's centre, m.
    pub center: [f64; 2],
    /// Half the side, m.
    pub half: f64,
    /// Area of the propagation square over the window's: each photon stands
    /// for area/N of the incident flux, so a crossing inside the window
    /// counts this much towards the window's mean irradiance.
    pub gain: f64,
    /// Half the propagation area's side (positions are periodic).
    pub period_half: f64,
}

impl Window {
    /// The weight a crossing at area-relative (x, y) adds: `gain` inside, 0 outside.
    pub(crate) fn weight(&self, x: f64, y: f64) -> f64 {
        let dx = wrap(x - self.center[0], self.period_half);
        let dy = wrap(y - self.center[1], self.period_half);
        if dx.abs() <= self.half && dy.abs() <= self.half {
            self.gain
        } else {
            0.0
        }
    }
}

/// Per-plane, per-band sums of the per-photon tallies and their squares.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// [quantity][plane][band]: Σ x_i and Σ x_i² over photons.
    pub sum: Vec<Vec<Vec<f64>>>,
    pub sum_sq: Vec<Vec<Vec<f64>>>,
}

/// Quantities tallied at each plane, in this order.
pub const TALLIED: [ir::Quantity; 5] = [
    ir::Quantity::Ed,
    ir::Quantity::Eu,
    ir::Quantity::Eod,
    ir::Quantity::Eou,
    ir::Quantity::Lu,
];

impl Tally {
    pub(crate) fn new(planes: usize, bands: usize) -> Tally {
        let z = vec![vec![vec![0.0; bands]; planes]; TALLIED.len()];
        Tally {
            sum: z.clone(),
            sum_sq: z,
        }
    }
    pub(crate) fn add(&mut self, o: &Tally) {
        for q in 0..self.sum.len() {
            for p in 0..self.sum[q].len() {
                for b in 0..self.sum[q][p].len() {
                    self.sum[q][p][b] += o.sum[q][p][b];
                    self.sum_sq[q][p][b] += o.sum_sq[q][p][b];
                }
            }
        }
    }
}

/// Where the photons' energy went, as fractions of photons shot.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Budget {
    pub shot: u64,
    /// Left through the surface upward (reflected + emerging).
    pub escaped_up: u64,
    pub absorbed_water: u64,
    pub absorbed_bottom: u64,
    /// Absorbed by an object.
    pub absorbed_objects: u64,
    /// Went below the deepest slab of an unbounded column (> 1e5 m).
    pub lost_below: u64,
    /// Stopped after MAX_EVENTS interactions.
    pub lost_events: u64,
    /// Met a wave facet hidden from it, or left a facet toward the wrong side
    /// (multiple facet bounces are not modelled); zero on a flat surface.
    pub masked: u64,
    /// Total interactions (surface, scattering, absorption, bottom).
    pub interactions: u64,
    /// Scattering events (= photons a map would store).
    pub scattered: u64,
    /// Per band: photons shot in the band.
    pub shot_per_band: Vec<u64>,
}

impl Budget {
    pub(crate) fn add(&mut self, o: &Budget) {
        self.shot += o.shot;
        self.escaped_up += o.escaped_up;
        self.absorbed_water += o.absorbed_water;
        self.absorbed_bottom += o.absorbed_bottom;
        self.absorbed_objects += o.absorbed_objects;
        self.lost_below += o.lost_below;
        self.lost_events += o.lost_events;
        self.masked += o.masked;
        self.interactions += o.interactions;
        self.scattered += o.scattered;
        if self.shot_per_band.len() < o.shot_per_band.len() {
            self.shot_per_band.resize(o.shot_per_band.len(), 0);
        }
        for (a, b) in self.shot_per_band.iter_mut().zip(&o.shot_per_band) {
            *a += b;
        }
    }
}

/// `x` wrapped into [−half, half) (periodic area of side 2·half).
pub(crate) fn wrap(x: f64, half: f64) -> f64 {
    if x.abs() <= half {
        x
    } else {
        (x + half).rem_euclid(2.0 * half) - half
    }
}
