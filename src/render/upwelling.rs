//! Expected-value estimator of the upwelling plane crossings (Eu, Eou).
//!
//! Eu and Eou count photons crossing a plane going up. In absorbing or
//! forward-scattering water few do: in ω₀ = 0.2 water with HG(0.9) a
//! collision survives one time in five and sends the photon up one time in
//! fifty, so these two quantities set the photon count of every target-driven
//! run (docs/accuracy.md, "Deep values"). At each collision pass 1 adds
//! instead what the next flight is expected to add: for a photon of weight w
//! arriving with direction cosine μᵢ (upward positive), Δτ optical depths
//! below a plane,
//!
//!   Eu  += w ω G(μᵢ, Δτ),   G = ∫_{μ>0} β̃(cos Θ) e^(−Δτ/μ) dΩ,
//!   Eou += w ω H(μᵢ, Δτ),   H = the same with the crossing weight s(μ),
//!
//! and the actual upward crossings of flights that start at collisions are
//! not counted. That is the conditional expectation of what it replaces, so
//! it is unbiased; neither the absorption nor the direction draw adds noise
//! any more. s(μ) is the crossing tally's own (1/μ with the grazing rule),
//! so both estimate the same Eou. Flights from the surface and the bottom
//! keep their counted crossings.
//!
//! G and H are tabulated per phase-function component (a mixture's are the
//! weighted sums), on μᵢ × Δτ nodes: the scattering angle by the
//! component's own inverse CDF at midpoints (so a forward peak of 10¹⁰ /sr
//! is integrated as surely as the backward lobe), the azimuth by midpoints
//! shifted by the golden ratio from one angle to the next, outgoing cosines
//! binned with their centroids; read back
//! by bilinear interpolation of the logarithm (within 0.1 % of a Monte
//! Carlo integral of the definition for HG(0.9) and Fournier–Forand, tested).
//! Within 0.1 of the horizon a forward peak makes G step faster than the
//! nodes, and there the next flight's directions are drawn instead.
//!
//! Only where every crossing of a plane counts alike: no footprint windows,
//! no objects or shaped floor in the way (the plan's homogeneous scenes).

use crate::optics::phase::PhaseFunction;
use crate::render::medium::Column;
use crate::render::tally::scalar_irradiance_weight;

/// Nodes of the incoming direction cosine, uniform on [−1, 1].
const MU_NODES: usize = 129;
/// Nodes of Δτ, quadratic on [0, TAU_MAX] (dense near the plane, where
/// the grazing flights make G and H vary fastest: ≤ 0.5 % interpolation
/// error below Δτ = 0.1, where a plane gets a few % of its light).
const TAU_NODES: usize = 96;
/// Beyond this optical depth the next flight's crossings count for nothing
/// (e^(−30) ≈ 1e-13).
pub const TAU_MAX: f64 = 30.0;
/// Scattering angles per node, placed by the inverse CDF.
const ANGLES: usize = 2048;
/// Azimuths per scattering angle.
const AZIMUTHS: usize = 64;
/// Arriving within this of the horizon (|μᵢ|), a forward peak straddles it
/// and G steps from its back to its front lobe within a node or two (for
/// Petzold's peak, within a fraction of one): pass 1 draws the next
/// flight's directions there instead of reading the table.
pub const SAMPLED_BELOW: f64 = 0.1;
/// Directions drawn per collision there.
pub const SAMPLES: usize = 4;
/// Bins of the outgoing cosine on (0, 1] (a multiple of 10, so that the
/// grazing rule's step at 0.1 falls on a bin edge).
const BINS: usize = 1000;

/// ln G and ln H of one phase function, [μᵢ node][Δτ node].
struct Table {
    ln_g: Vec<f64>,
    ln_h: Vec<f64>,
}

/// The tables of every distinct phase-function component of a column.
pub struct UpwellingTables {
    tables: Vec<Table>,
    /// Per slab, the table of each of its mixture's components.
    slab_tables: Vec<Vec<usize>>,
}

fn tau_node(k: usize) -> f64 {
    let f = k as f64 / (TAU_NODES - 1) as f64;
    TAU_MAX * f * f
}

fn mu_node(i: usize) -> f64 {
    -1.0 + 2.0 * i as f64 / (MU_NODES - 1) as f64
}

impl Table {
    fn build(phase: &PhaseFunction) -> Table {
        // Each scattering angle's azimuths are a midpoint grid shifted by
        // the golden ratio's multiples, so that the hemisphere's edge and
        // the grazing rule's step at μ = 0.1 do not fall alike for every
        // angle (with one grid a photon arriving horizontally would see the
        // same few azimuths cross them for all 2048 angles).
        let golden = (5f64.sqrt() - 1.0) / 2.0;
        let angles: Vec<(f64, f64, Vec<f64>)> = (0..ANGLES)
            .map(|k| {
                let c = phase.sample_cos((k as f64 + 0.5) / ANGLES as f64);
                let shift = (k as f64 * golden).fract();
                let cos_phi = (0..AZIMUTHS)
                    .map(|j| (std::f64::consts::TAU * (j as f64 + shift) / AZIMUTHS as f64).cos())
                    .collect();
                (c, (1.0 - c * c).max(0.0).sqrt(), cos_phi)
            })
            .collect();
        let mass = 1.0 / (ANGLES * AZIMUTHS) as f64;
        let mut ln_g = Vec::with_capacity(MU_NODES * TAU_NODES);
        let mut ln_h = Vec::with_capacity(MU_NODES * TAU_NODES);
        for i in 0..MU_NODES {
            let mu_i = mu_node(i);
            let sin_i = (1.0 - mu_i * mu_i).max(0.0).sqrt();
            // Per bin of the outgoing cosine: mass, first moment, and mass
            // times the crossing weight.
            let mut m = vec![0.0; BINS];
            let mut mom = vec![0.0; BINS];
            let mut ms = vec![0.0; BINS];
            for (c, s, cos_phi) in &angles {
                let (c, s) = (*c, *s);
                for cp in cos_phi {
                    let mu = mu_i * c + sin_i * s * cp;
                    if mu > 0.0 {
                        let b = ((mu * BINS as f64) as usize).min(BINS - 1);
                        m[b] += mass;
                        mom[b] += mass * mu;
                        ms[b] += mass * scalar_irradiance_weight(mu);
                    }
                }
            }
            let bins: Vec<(f64, f64, f64)> = (0..BINS)
                .filter(|b| m[*b] > 0.0)
                .map(|b| (m[b], mom[b] / m[b], ms[b]))
                .collect();
            for k in 0..TAU_NODES {
                let tau = tau_node(k);
                let (mut g, mut h) = (0.0, 0.0);
                for &(m, mu, ms) in &bins {
                    let e = (-tau / mu).exp();
                    g += m * e;
                    h += ms * e;
                }
                ln_g.push(g.max(1e-300).ln());
                ln_h.push(h.max(1e-300).ln());
            }
        }
        Table { ln_g, ln_h }
    }

    /// (G, H) at (μᵢ, Δτ), 0 ≤ Δτ < TAU_MAX.
    #[cfg(test)]
    fn eval(&self, mu_i: f64, tau: f64) -> (f64, f64) {
        self.eval_at(mu_coords(mu_i), tau)
    }

    /// (G, H) at Δτ on the row `(i, fx)` of [`mu_coords`].
    fn eval_at(&self, (i, fx): (usize, f64), tau: f64) -> (f64, f64) {
        let y = (tau.max(0.0) / TAU_MAX).sqrt() * (TAU_NODES - 1) as f64;
        let k = (y as usize).min(TAU_NODES - 2);
        // Bilinear in (μᵢ, Δτ), the Δτ weight from the quadratic spacing.
        let (t0, t1) = (tau_node(k), tau_node(k + 1));
        let fy = ((tau - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let at = |v: &[f64]| {
            let a = v[i * TAU_NODES + k] * (1.0 - fy) + v[i * TAU_NODES + k + 1] * fy;
            let b = v[(i + 1) * TAU_NODES + k] * (1.0 - fy) + v[(i + 1) * TAU_NODES + k + 1] * fy;
            (a * (1.0 - fx) + b * fx).exp()
        };
        (at(&self.ln_g), at(&self.ln_h))
    }
}

/// The μᵢ node below `mu_i` and the fraction of the way to the next.
fn mu_coords(mu_i: f64) -> (usize, f64) {
    let x = ((mu_i.clamp(-1.0, 1.0) + 1.0) / 2.0) * (MU_NODES - 1) as f64;
    let i = (x as usize).min(MU_NODES - 2);
    (i, x - i as f64)
}

/// One collision's view of the tables: its mixture's components with their
/// weights, and its arriving direction's place among the nodes.
pub(crate) struct AtCollision<'a> {
    weights: &'a [f64],
    tables: &'a [usize],
    all: &'a [Table],
    mu: (usize, f64),
}

impl AtCollision<'_> {
    /// (G, H) for a plane `tau` optical depths above the collision.
    pub(crate) fn eval(&self, tau: f64) -> (f64, f64) {
        if tau >= TAU_MAX {
            return (0.0, 0.0);
        }
        self.weights
            .iter()
            .zip(self.tables)
            .filter(|(w, _)| **w > 0.0)
            .fold((0.0, 0.0), |(g, h), (w, t)| {
                let (a, b) = self.all[*t].eval_at(self.mu, tau);
                (g + w * a, h + w * b)
            })
    }
}

impl UpwellingTables {
    /// The tables for every slab's phase mixture (one per distinct
    /// component, shared across slabs and bands).
    pub fn new(col: &Column) -> UpwellingTables {
        let mut distinct: Vec<&PhaseFunction> = Vec::new();
        let slab_tables = col
            .slabs
            .iter()
            .map(|s| {
                s.phase
                    .components()
                    .iter()
                    .map(|c| match distinct.iter().position(|d| *d == c) {
                        Some(k) => k,
                        None => {
                            distinct.push(c);
                            distinct.len() - 1
                        }
                    })
                    .collect()
            })
            .collect();
        use rayon::prelude::*;
        let tables = distinct.par_iter().map(|p| Table::build(p)).collect();
        UpwellingTables {
            tables,
            slab_tables,
        }
    }

    /// The tables as a collision in slab `slab`, band `band`, arriving with
    /// upward direction cosine `mu_i`, sees them.
    pub(crate) fn at<'a>(
        &'a self,
        col: &'a Column,
        slab: usize,
        band: usize,
        mu_i: f64,
    ) -> AtCollision<'a> {
        AtCollision {
            weights: col.slabs[slab].phase.weights(band),
            tables: &self.slab_tables[slab],
            all: &self.tables,
            mu: mu_coords(mu_i),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::ir;

    fn phase(p: ir::Phase) -> PhaseFunction {
        PhaseFunction::new(&p).unwrap()
    }

    /// Isotropic scattering: G(μᵢ, Δτ) = ½ ∫₀¹ e^(−Δτ/μ) dμ = ½ E₂(Δτ), and
    /// H = ½ ∫ e^(−Δτ/μ) s(μ) dμ (s the grazing-rule weight), for any μᵢ;
    /// at Δτ = 0, G = ½ (half the photons go up).
    #[test]
    fn isotropic_tables_are_exponential_integrals() {
        let t = Table::build(&phase(ir::Phase::Isotropic));
        let quad = |tau: f64, weight: &dyn Fn(f64) -> f64| {
            let n = 200_000;
            (0..n)
                .map(|k| {
                    let mu = (k as f64 + 0.5) / n as f64;
                    (-tau / mu).exp() * weight(mu)
                })
                .sum::<f64>()
                / n as f64
                / 2.0
        };
        for mu_i in [-0.9, -0.3, 0.0, 0.45, 1.0] {
            for tau in [0.0, 0.004, 0.05, 0.7, 3.0, 12.0, 29.0] {
                let (g, h) = t.eval(mu_i, tau);
                let (eg, eh) = (quad(tau, &|_| 1.0), quad(tau, &scalar_irradiance_weight));
                // Interpolation near the plane, where G and H have a log
                // singularity in slope; the quadrature elsewhere.
                let tol = if tau > 0.0 && tau < 0.1 { 6e-3 } else { 2e-3 };
                assert!(
                    (g / eg - 1.0).abs() < tol,
                    "μ {mu_i} τ {tau}: G {g} vs {eg}"
                );
                assert!(
                    (h / eh - 1.0).abs() < tol,
                    "μ {mu_i} τ {tau}: H {h} vs {eh}"
                );
            }
        }
    }

    /// Each table against a plain Monte Carlo integral of its definition
    /// (directions drawn from the phase function, 2 M per point), for
    /// forward-peaked HG(0.9) and Petzold-like FF, over arriving directions
    /// and optical depths, within 4σ of the Monte Carlo plus 0.1 %.
    #[test]
    fn tables_match_a_monte_carlo_integral_of_their_definition() {
        use crate::render::rng::Rng;
        for p in [
            phase(ir::Phase::HenyeyGreenstein { g: 0.9 }),
            phase(ir::Phase::FournierForand { bb_ratio: 0.018 }),
        ] {
            let t = Table::build(&p);
            for (k, (mu_i, tau)) in [
                (-0.8, 0.3),
                (-0.3, 1.0),
                (0.2, 0.5),
                (0.55, 2.5),
                (0.9, 6.0),
            ]
            .into_iter()
            .enumerate()
            {
                let n = 2_000_000;
                let mut rng = Rng::new(5, k as u64);
                let sin_i = (1.0f64 - mu_i * mu_i).sqrt();
                let (mut sg, mut sg2, mut sh, mut sh2) = (0.0, 0.0, 0.0, 0.0);
                for _ in 0..n {
                    let c = p.sample_cos(rng.next_f64());
                    let phi = std::f64::consts::TAU * rng.next_f64();
                    let mu = mu_i * c + sin_i * (1.0 - c * c).max(0.0).sqrt() * phi.cos();
                    if mu > 0.0 {
                        let g = (-tau / mu).exp();
                        let h = g * scalar_irradiance_weight(mu);
                        sg += g;
                        sg2 += g * g;
                        sh += h;
                        sh2 += h * h;
                    }
                }
                let nf = n as f64;
                let (mg, mh) = (sg / nf, sh / nf);
                let (eg, eh) = (
                    ((sg2 / nf - mg * mg) / nf).sqrt(),
                    ((sh2 / nf - mh * mh) / nf).sqrt(),
                );
                let (g, h) = t.eval(mu_i, tau);
                assert!(
                    (g - mg).abs() <= 4.0 * eg + 1e-3 * mg,
                    "{p:?} μ {mu_i} τ {tau}: G {g} vs {mg} ± {eg}"
                );
                assert!(
                    (h - mh).abs() <= 4.0 * eh + 1e-3 * mh,
                    "{p:?} μ {mu_i} τ {tau}: H {h} vs {mh} ± {eh}"
                );
            }
        }
    }

    /// A forward-peaked HG(0.9): at Δτ = 0, G is the fraction scattered into
    /// the upper hemisphere, which for a photon going straight up is 1 − B
    /// (B the backscatter fraction) and straight down B; and with the peak
    /// along the flight, G at depth follows e^(−Δτ/μᵢ) for μᵢ near 1.
    #[test]
    fn a_forward_peak_is_integrated_where_it_points() {
        let p = phase(ir::Phase::HenyeyGreenstein { g: 0.9 });
        let b = p.backscatter_fraction();
        let t = Table::build(&p);
        let (up, _) = t.eval(1.0, 0.0);
        let (down, _) = t.eval(-1.0, 0.0);
        assert!((up - (1.0 - b)).abs() < 2e-3, "{up} vs {}", 1.0 - b);
        assert!((down - b).abs() < 2e-3 * b.max(0.1), "{down} vs {b}");
        let (g, _) = t.eval(1.0, 2.0);
        let direct = (1.0 - b) * (-2.0f64).exp();
        // Spread about μ = 1 can only lengthen paths: a little below.
        assert!(g < direct && g > 0.8 * direct, "{g} vs {direct}");
    }
}
