//! Choosing the photon count for a target error.
//!
//! The plane-crossing estimators are means of independent per-photon
//! totals, so their standard error falls as 1/√N. A short pilot run gives
//! each radiometer value's relative standard error at N₀ photons; the count
//! that meets the target for the worst value is N₀·(e₀/target)², clamped.
//! Quality presets are such targets (docs/accuracy.md measures them).

use crate::render::importance::DEEPEST;
use crate::render::integrators::photon_pass::PassOne;
use crate::render::tally::TALLIED;
use crate::scene::ir;
use serde::Serialize;

/// Photons in the pilot run.
pub const PILOT_PHOTONS: u64 = 50_000;

/// Values fainter than this fraction of Ed(0⁺) in their band do not count
/// toward the worst error (the "where Ed ≥ 1e-3·Ed(0⁺)").
pub const FAINT: f64 = 1e-3;

/// Nor do values that are themselves below this fraction of Ed(0⁺) (an
/// irradiance, or π × a radiance): in a strongly absorbing band the upwelling
/// light can be 10⁻⁵ of the incident, and chasing 1 % on it would cost
/// hundreds of millions of photons for a value no instrument resolves.
pub const FAINT_VALUE: f64 = 1e-4;

/// What a target-driven run chose and achieved (written to report.json).
#[derive(Clone, Debug, Serialize)]
pub struct TargetReport {
    /// Requested relative standard error of every radiometer value.
    pub target: f64,
    pub pilot_photons: u64,
    pub pilot_error: f64,
    /// Photons chosen for pass 1.
    pub photons: u64,
    /// True when the cap stopped the count short of the target.
    pub capped: bool,
    /// Worst relative standard error of the final run.
    pub achieved: f64,
    /// Requested values that do not reach the target, and why (the target
    /// leaves out faint values, and the cap can stop short of it).
    pub missed: Vec<Missed>,
    /// Splitting at depth planes, when the pilot found the light asked for
    /// far below the incident.
    pub splitting: Option<Splitting>,
}

/// What the depth splitting did (see `render::importance`).
#[derive(Clone, Debug, Serialize)]
pub struct Splitting {
    /// Photons of the analog pilot the importance was read from.
    pub importance_pilot_photons: u64,
    /// The lowest target weight, at the deepest plane asked for: how far
    /// below the incident the planes follow the light.
    pub deepest_target_weight: f64,
    /// Splitting planes, summed over the bands.
    pub planes: usize,
    /// Copies made and photons lost at roulette in the final run.
    pub copies: u64,
    pub rouletted: u64,
}

/// A requested radiometer value that misses the target error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Missed {
    pub quantity: String,
    pub depth_m: f64,
    pub band_nm: f64,
    /// Relative standard error; None where no photon reached the value.
    pub relative_error: Option<f64>,
    pub reason: MissReason,
}

/// Why a value misses the target.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MissReason {
    /// Ed there is below FAINT·Ed(0⁺), or the value below FAINT_VALUE·Ed(0⁺)
    /// (with depth splitting: Ed below DEEPEST·Ed(0⁺), or the value
    /// below FAINT_VALUE·Ed at its depth): the photon count was not chosen
    /// for it.
    Faint,
    /// No photon reached it.
    NoPhotons,
    /// It counted toward the target, but the photon cap stopped short.
    Capped,
}

impl MissReason {
    fn words(self) -> &'static str {
        match self {
            MissReason::Faint => "too faint to count toward the target",
            MissReason::NoPhotons => "no photon reached it",
            MissReason::Capped => "the photon cap stopped short",
        }
    }
}

/// Every value at the `planes` radiometers asked for (depths `depths_m`)
/// whose relative standard error exceeds `target`, with its reason. Below
/// the cap (`capped` false) every counted value met the target by
/// construction, up to the pilot's noise: one just over it is not listed.
#[allow(clippy::too_many_arguments)]
pub fn missed_values(
    p1: &PassOne,
    planes: &[usize],
    depths_m: &[f64],
    measured: &[ir::Quantity],
    lights: &crate::render::lights::Lights,
    bands_nm: &[f64],
    target: f64,
    capped: bool,
) -> Vec<Missed> {
    let mut out = Vec::new();
    for v in value_errors(p1, planes, measured, lights) {
        let (relative_error, reason) = match v.relative {
            // Exactly zero is no error where nothing can arrive: upwelling
            // light in clear water over a black bottom is zero at every
            // depth. A zero where the same quantity reads light at another
            // depth is a value no photon reached.
            None if !v.lit_elsewhere => continue,
            None => (None, MissReason::NoPhotons),
            Some(e) if e <= target => continue,
            Some(e) if v.faint => (Some(e), MissReason::Faint),
            Some(_) if !capped => continue,
            Some(e) => (Some(e), MissReason::Capped),
        };
        out.push(Missed {
            quantity: v.quantity.name().to_string(),
            depth_m: depths_m.get(v.plane).copied().unwrap_or(f64::NAN),
            band_nm: bands_nm.get(v.band).copied().unwrap_or(f64::NAN),
            relative_error,
            reason,
        });
    }
    out
}

/// One line naming how many values miss the target and the worst of them.
pub fn missed_warning(target: f64, missed: &[Missed], requested: usize) -> Option<String> {
    let worst = missed.iter().max_by(|a, b| {
        let k = |m: &Missed| m.relative_error.unwrap_or(f64::INFINITY);
        k(a).total_cmp(&k(b))
    })?;
    let err = worst
        .relative_error
        .map_or("no estimate".to_string(), |e| format!("{:.1} %", e * 100.0));
    Some(format!(
        "target error {:.2} %: {} of {requested} requested radiometer values miss it (worst: {} at {} m, {} nm, {err}: {}); report.json lists them under target_error.missed",
        target * 100.0,
        missed.len(),
        worst.quantity,
        worst.depth_m,
        worst.band_nm,
        worst.reason.words()
    ))
}

/// One radiometer value's standing against the target.
struct ValueError {
    quantity: ir::Quantity,
    plane: usize,
    band: usize,
    /// se/mean; None where the value is zero.
    relative: Option<f64>,
    /// Too faint to count toward the target (see [`FAINT`], [`FAINT_VALUE`]).
    faint: bool,
    /// Whether the same quantity reads light at some plane in this band.
    lit_elsewhere: bool,
}

/// Every tallied value in `measured` at the `planes` radiometers asked for,
/// in every band the sources light.
fn value_errors<'a>(
    p1: &'a PassOne,
    planes: &'a [usize],
    measured: &'a [ir::Quantity],
    lights: &'a crate::render::lights::Lights,
) -> impl Iterator<Item = ValueError> + 'a {
    // Shared by the nested closures of the returned iterator.
    let ed_above: std::rc::Rc<[f64]> = lights.reference_irradiance(p1.area_side).into();
    let side = p1.area_side;
    let deep = p1.importance.is_some();
    let n = p1.budget.shot.max(1) as f64;
    let t = &p1.tally;
    TALLIED
        .iter()
        .enumerate()
        .filter(|(_, q)| measured.contains(q))
        .flat_map(move |(q, quantity)| {
            let ed_above = ed_above.clone();
            planes
                .iter()
                .filter(move |p| **p < t.sum[q].len())
                .flat_map(move |&p| {
                    let ed_above = ed_above.clone();
                    let lit = ed_above.clone();
                    (0..t.sum[q][p].len())
                        .filter(move |b| lit[*b] > 0.0)
                        .map(move |b| {
                            let mean = t.sum[q][p][b] / n;
                            let ed = lights.per_nm(b, side) * t.sum[0][p][b] / n;
                            let value = lights.per_nm(b, side) * mean;
                            let as_irradiance = if *quantity == ir::Quantity::Lu {
                                std::f64::consts::PI * value
                            } else {
                                value
                            };
                            let (_, se) = crate::render::sensors::radiometer::mean_err(
                                t.sum[q][p][b],
                                t.sum_sq[q][p][b],
                                n,
                            );
                            // Weight windows carry photons as deep as the
                            // light goes: then only values faint beside
                            // the light at their own depth, or below any
                            // radiometer, are left out.
                            let faint = if deep {
                                ed < DEEPEST * ed_above[b] || as_irradiance < FAINT_VALUE * ed
                            } else {
                                ed < FAINT * ed_above[b]
                                    || as_irradiance < FAINT_VALUE * ed_above[b]
                            };
                            ValueError {
                                quantity: *quantity,
                                plane: p,
                                band: b,
                                relative: (mean > 0.0).then(|| se / mean),
                                faint,
                                lit_elsewhere: t.sum[q].iter().any(|plane| plane[b] > 0.0),
                            }
                        })
                })
        })
}

/// The worst relative standard error over the tallied quantities in
/// `measured`, at the `planes` radiometers asked for and every band where
/// Ed ≥ FAINT·Ed(0⁺), for values ≥ FAINT_VALUE·Ed(0⁺). A value that is
/// exactly zero (Eu over a black bottom, say) has no relative error and
/// does not count.
pub fn worst_relative_error(
    p1: &PassOne,
    planes: &[usize],
    measured: &[ir::Quantity],
    lights: &crate::render::lights::Lights,
) -> f64 {
    value_errors(p1, planes, measured, lights)
        .filter(|v| !v.faint)
        .filter_map(|v| v.relative)
        .fold(0.0, f64::max)
}

/// Photons needed to bring `pilot_error` (at `pilot` photons) down to
/// `target`, clamped to [pilot, cap]; and whether the cap applied.
pub fn photons_for(pilot: u64, pilot_error: f64, target: f64, cap: u64) -> (u64, bool) {
    if !(pilot_error > 0.0) || !(target > 0.0) {
        return (pilot, false);
    }
    // Aim 10 % below the target: the pilot's own error estimate is noisy.
    let n = pilot as f64 * (pilot_error / (0.9 * target)).powi(2);
    if n > cap as f64 {
        (cap, true)
    } else {
        ((n.ceil() as u64).max(pilot), false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn photon_count_scales_with_the_square_of_the_error_ratio() {
        assert_eq!(
            photons_for(50_000, 0.09, 0.01, u64::MAX),
            (5_000_000, false)
        );
        assert_eq!(photons_for(50_000, 0.1, 0.01, 1_000_000), (1_000_000, true));
        // Already better than the target: the pilot count stands.
        assert_eq!(photons_for(50_000, 0.001, 0.01, u64::MAX), (50_000, false));
        assert_eq!(photons_for(50_000, 0.0, 0.01, u64::MAX), (50_000, false));
    }
}
