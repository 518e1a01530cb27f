//! Tests of the phase functions against analytic results, published values and
//! independent numerical integration (Simpson in ln t / ln s, never the models'
//! own CDFs or tables).

use super::*;
use crate::optics::testutil::{Rng, chi2, chi2_limit, simpson};

const TWO_PI: f64 = 2.0 * PI;

/// Petzold (1972) average-particle table from the stdlib data module: the
/// numeric rows between `{` and `}`.
fn petzold() -> (Vec<f64>, Vec<f64>) {
    let text = include_str!("../../../stdlib/data/petzold_1972.shoal");
    let mut inside = false;
    let (mut a, mut v) = (Vec::new(), Vec::new());
    for line in text.lines() {
        if line.contains('{') {
            inside = true;
            continue;
        }
        if line.contains('}') {
            break;
        }
        if inside {
            let nums: Vec<f64> = line
                .split_whitespace()
                .filter_map(|s| s.parse().ok())
                .collect();
            if nums.len() == 2 {
                a.push(nums[0]);
                v.push(nums[1]);
            }
        }
    }
    (a, v)
}

fn petzold_phase() -> PhaseFunction {
    let (angles_deg, values) = petzold();
    assert_eq!(angles_deg.len(), 55);
    PhaseFunction::new(&ir::Phase::Tabulated {
        name: "petzold".into(),
        angles_deg,
        values,
    })
    .unwrap()
}

fn hg(g: f64) -> PhaseFunction {
    PhaseFunction::new(&ir::Phase::HenyeyGreenstein { g }).unwrap()
}

fn ff(bb: f64) -> PhaseFunction {
    PhaseFunction::new(&ir::Phase::FournierForand { bb_ratio: bb }).unwrap()
}

/// Scattering-angle nodes (degrees) of the tables among the variants, so that
/// the quadrature below never straddles a node (where the interpolant has kinks).
fn breaks_of(name: &str) -> Vec<f64> {
    let deg: Vec<f64> = match name {
        "petzold" => petzold().0,
        "synthetic table" => SYNTH_ANGLES.to_vec(),
        _ => vec![],
    };
    deg.iter()
        .map(|a| {
            let h = (0.5 * a.to_radians()).sin();
            2.0 * h * h
        })
        .collect()
}

const SYNTH_ANGLES: [f64; 7] = [0.0, 5.0, 30.0, 60.0, 90.0, 120.0, 170.0];

fn variants() -> Vec<(String, PhaseFunction)> {
    let mut v = vec![
        ("isotropic".to_string(), PhaseFunction::isotropic()),
        (
            "water".into(),
            PhaseFunction::new(&ir::Phase::Water).unwrap(),
        ),
        (
            "rayleigh".into(),
            PhaseFunction::new(&ir::Phase::Rayleigh).unwrap(),
        ),
        (
            "tthg".into(),
            PhaseFunction::new(&ir::Phase::TwoTermHg {
                alpha: 0.9,
                g1: 0.95,
                g2: -0.3,
            })
            .unwrap(),
        ),
        ("petzold".into(), petzold_phase()),
        (
            // A table starting at 0°, with zeros and a gap to 180°.
            "synthetic table".into(),
            PhaseFunction::new(&ir::Phase::Tabulated {
                name: "synthetic".into(),
                angles_deg: SYNTH_ANGLES.to_vec(),
                values: vec![10.0, 4.0, 0.0, 0.0, 0.3, 0.2, 0.5],
            })
            .unwrap(),
        ),
    ];
    for g in [0.0, 0.3, 0.9, 0.999, 0.9999, -0.5, -0.9999] {
        v.push((format!("hg {g}"), hg(g)));
    }
    for bb in [0.001, 0.0183, 0.05, 0.2] {
        v.push((format!("ff {bb}"), ff(bb)));
    }
    v
}

/// β̃ as a density in t (per unit t): 2π β̃.
fn dens_t(p: &PhaseFunction, t: f64) -> f64 {
    TWO_PI * p.eval_t(t)
}

/// β̃ near the back direction, by s = 1 + cos ψ.
fn dens_s(p: &PhaseFunction, s: f64) -> f64 {
    TWO_PI * p.eval(s - 1.0)
}

/// Simpson in ln x over [a, b] (a > 0), split at the breakpoints `br`, with
/// steps of at most 0.005 in ln x.
fn piecewise_ln(f: &dyn Fn(f64) -> f64, a: f64, b: f64, br: &[f64]) -> f64 {
    let mut pts: Vec<f64> = vec![a.ln()];
    let mut inner: Vec<f64> = br
        .iter()
        .filter(|&&x| x > a && x < b)
        .map(|x| x.ln())
        .collect();
    inner.sort_by(f64::total_cmp);
    pts.extend(inner);
    pts.push(b.ln());
    pts.windows(2)
        .map(|w| {
            let n = (((w[1] - w[0]) / 0.005).ceil() as usize).max(16);
            simpson(|x| f(x.exp()) * x.exp(), w[0], w[1], n)
        })
        .sum()
}

/// ∫ 2πβ̃ w(cos ψ) dt over forward t ∈ [a, b] (a > 0).
fn mass_t(p: &PhaseFunction, a: f64, b: f64, br: &[f64], w: &dyn Fn(f64) -> f64) -> f64 {
    piecewise_ln(&|t| dens_t(p, t) * w(1.0 - t), a, b, br)
}

/// ∫ over backward s = 1 + cos ψ ∈ [a, b] (a > 0); `br` are breakpoints in t.
fn mass_s(p: &PhaseFunction, a: f64, b: f64, br: &[f64], w: &dyn Fn(f64) -> f64) -> f64 {
    let brs: Vec<f64> = br.iter().map(|t| 2.0 - t).collect();
    piecewise_ln(&|s| dens_s(p, s) * w(s - 1.0), a, b, &brs)
}

/// Mass in t ∈ [0, t0] below the quadrature range, from the local power law.
fn tail_t(p: &PhaseFunction, t0: f64) -> f64 {
    let (f1, f2) = (dens_t(p, t0), dens_t(p, 2.0 * t0));
    let k = (f2 / f1).ln() / 2f64.ln();
    assert!(k > -1.0, "non-integrable forward peak");
    f1 * t0 / (k + 1.0)
}

const T_LO: f64 = 1e-40;
const S_LO: f64 = 1e-16;

/// ∫ β̃ w(cos ψ) dΩ over the sphere, independently of the model's CDF.
fn sphere_integral(p: &PhaseFunction, br: &[f64], w: &dyn Fn(f64) -> f64) -> f64 {
    let fwd = mass_t(p, T_LO, 1.0, br, w) + tail_t(p, T_LO) * w(1.0);
    let back = mass_s(p, S_LO, 1.0, br, w) + dens_s(p, 0.0) * S_LO * w(-1.0);
    fwd + back
}

#[test]
fn every_variant_is_normalised() {
    for (name, p) in variants() {
        let total = sphere_integral(&p, &breaks_of(&name), &|_| 1.0);
        assert!((total - 1.0).abs() < 1e-6, "{name}: ∫β̃dΩ = {total}");
    }
}

#[test]
fn rayleigh_and_water_match_closed_forms() {
    let r = PhaseFunction::new(&ir::Phase::Rayleigh).unwrap();
    let w = PhaseFunction::new(&ir::Phase::Water).unwrap();
    for c in [-1.0, -0.3, 0.0, 0.5, 1.0] {
        let ray = 3.0 / (16.0 * PI) * (1.0 + c * c);
        assert!((r.eval(c) - ray).abs() < 1e-15);
        let wat = (1.0 + 0.835 * c * c) / (4.0 * PI * (1.0 + 0.835 / 3.0));
        assert!((w.eval(c) - wat).abs() < 1e-15);
    }
    let iso = PhaseFunction::isotropic();
    assert!((iso.eval(0.3) - 1.0 / (4.0 * PI)).abs() < 1e-16);
}

#[test]
fn hg_matches_closed_form_and_is_stable() {
    for g in [0.0, 0.5, -0.7, 0.9999] {
        let p = hg(g);
        for c in [-1.0, -0.5, 0.0, 0.7, 1.0] {
            let e = (1.0 - g * g) / (4.0 * PI * (1.0 + g * g - 2.0 * g * c).powf(1.5));
            // The textbook form loses ~1e-8 to cancellation at g → 1, c = 1.
            assert!((p.eval(c) / e - 1.0).abs() < 1e-7, "g {g} c {c}");
        }
    }
}

#[test]
fn cdfs_agree_with_numerical_integration_of_eval() {
    for (name, p) in variants() {
        let br = breaks_of(&name);
        for t in [1e-9, 1e-5, 1e-3, 0.02, 0.3, 1.0, 1.7] {
            let num = mass_t(&p, T_LO, t, &br, &|_| 1.0) + tail_t(&p, T_LO);
            let cdf = p.cdf_t(t);
            assert!(
                (num - cdf).abs() < 2e-7,
                "{name} t {t}: ∫ = {num}, cdf = {cdf}"
            );
        }
        assert_eq!(p.cdf_t(0.0), 0.0);
        assert!((p.cdf_t(2.0) - 1.0).abs() < 1e-12, "{name}");
    }
}

#[test]
fn backscatter_fraction_and_mean_cosine_agree_with_quadrature() {
    for (name, p) in variants() {
        let br = breaks_of(&name);
        let bb = mass_s(&p, S_LO, 1.0, &br, &|_| 1.0) + dens_s(&p, 0.0) * S_LO;
        assert!(
            (bb - p.backscatter_fraction()).abs() < 2e-7,
            "{name}: bb numeric {bb} vs {}",
            p.backscatter_fraction()
        );
        let g = sphere_integral(&p, &br, &|c| c);
        assert!(
            (g - p.mean_cosine()).abs() < 2e-6,
            "{name}: <cos> numeric {g} vs {}",
            p.mean_cosine()
        );
        assert!(p.mean_cosine().is_finite() && p.backscatter_fraction().is_finite());
    }
}

#[test]
fn hg_mean_cosine_is_g_even_near_the_limits() {
    for g in [0.0, 0.5, 0.999, 0.9999, -0.9, -0.9999] {
        let p = hg(g);
        assert_eq!(p.mean_cosine(), g);
        let num = sphere_integral(&p, &[], &|c| c);
        assert!((num - g).abs() < 1e-6, "g = {g}: ∫cosψ β̃ dΩ = {num}");
        // Analytic HG backscatter at g = 0 is 1/2.
        assert!(!p.backscatter_fraction().is_nan());
    }
    assert!((hg(0.0).backscatter_fraction() - 0.5).abs() < 1e-15);
    // Monte Carlo mean of the samples.
    let mut rng = Rng(7);
    for g in [0.9999, -0.9999, 0.3] {
        let p = hg(g);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let c = p.sample_cos(rng.uniform());
            assert!(!c.is_nan());
            s += c;
            s2 += c * c;
        }
        let mean = s / n as f64;
        let sd = ((s2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
        assert!(
            (mean - g).abs() < 5.0 * sd + 1e-9,
            "g {g}: MC mean {mean} ± {sd}"
        );
    }
}

#[test]
fn petzold_backscatter_fraction_is_mobleys() {
    let p = petzold_phase();
    let bb = p.backscatter_fraction();
    eprintln!("Petzold: bb/b = {bb}, <cos> = {}", p.mean_cosine());
    assert!((0.018..=0.019).contains(&bb), "Petzold bb/b = {bb}");
    // Mobley (1994) quotes 0.0183 (data/README: 0.0183 with log-log in ψ).
    assert!((bb - 0.0183).abs() < 2e-4, "{bb}");
}

#[test]
fn fournier_forand_backscatter_equals_its_parameter() {
    for bb in [1e-5, 1e-4, 0.001, 0.01, 0.0183, 0.05, 0.1, 0.3, 0.45] {
        let p = ff(bb);
        assert!(
            (p.backscatter_fraction() / bb - 1.0).abs() < 1e-9,
            "bb {bb}: {}",
            p.backscatter_fraction()
        );
        let num = mass_s(&p, S_LO, 1.0, &[], &|_| 1.0);
        assert!((num / bb - 1.0).abs() < 1e-6, "bb {bb}: numeric {num}");
    }
}

#[test]
fn fournier_forand_parameters_match_mobleys_table() {
    // Ocean Optics Web Book, "The Fournier–Forand phase function", Table 1
    // (Mobley): bb/b → (n, μ); and Mobley et al. 2002: n = 1.10, μ = 3.5835 for
    // Petzold's 0.0183.
    for (bb, n, mu) in [
        (0.0001, 1.021, 3.0742),
        (0.001, 1.040, 3.2010),
        (0.01, 1.08, 3.483),
        (0.0183, 1.10, 3.5835),
        (0.1, 1.175, 4.065),
    ] {
        let (m, nn) = ff(bb).fournier_forand_parameters().unwrap();
        assert!((nn - n).abs() < 0.006, "bb {bb}: n = {nn} (table {n})");
        assert!((m - mu).abs() < 0.03, "bb {bb}: μ = {m} (table {mu})");
    }
}

#[test]
fn fournier_forand_is_smooth_across_its_removable_singularity() {
    for bb in [0.001, 0.0183, 0.2] {
        let p = ff(bb);
        let (_, n) = p.fournier_forand_parameters().unwrap();
        let t_star = 2.0 * 3.0 * (n - 1.0) * (n - 1.0) / 4.0; // δ = 1
        let f = |t: f64| p.eval_t(t);
        // Quadratic through three points outside the window predicts the inside.
        let (a, b, c) = (t_star * 0.99, t_star, t_star * 1.01);
        let (fa, fc) = (f(a), f(c));
        for x in [t_star * (1.0 - 3e-5), t_star, t_star * (1.0 + 1e-5)] {
            let lin = fa + (fc - fa) * (x - a) / (c - a);
            assert!((f(x) / lin - 1.0).abs() < 1e-3, "bb {bb}: kink at δ = 1");
        }
        assert!(f(b).is_finite() && f(b) > 0.0);
        // dF/dt = 2π β̃ (central differences), also across δ = 1.
        for t in [t_star * 0.5, t_star * (1.0 + 2e-5), t_star * 3.0, 0.5, 1.5] {
            let h = t * 1e-5;
            let d = (p.cdf_t(t + h) - p.cdf_t(t - h)) / (2.0 * h);
            assert!((d / dens_t(&p, t) - 1.0).abs() < 1e-5, "bb {bb} t {t}");
        }
    }
}

/// Sampled-angle histogram against bin probabilities from quadrature of eval.
fn chi2_of_sampling(p: &PhaseFunction, br: &[f64], n: usize, seed: u64) -> (f64, usize) {
    // Forward bins in t: [0, 1e-12], then half-decades up to 1; backward bins in
    // s = 2 − t mirrored; ordered by increasing ψ.
    let mut edges: Vec<f64> = vec![0.0, 1e-12];
    for i in 1..=24 {
        edges.push(10f64.powf(-12.0 + 0.5 * i as f64));
    }
    let nb = edges.len() - 1;
    let mut probs = Vec::new();
    for i in 0..nb {
        let (a, b) = (edges[i], edges[i + 1]);
        probs.push(if a == 0.0 {
            mass_t(p, T_LO, b, br, &|_| 1.0) + tail_t(p, T_LO)
        } else {
            mass_t(p, a, b, br, &|_| 1.0)
        });
    }
    for i in (0..nb).rev() {
        let (a, b) = (edges[i], edges[i + 1]);
        probs.push(if a == 0.0 {
            mass_s(p, 1e-30, b, br, &|_| 1.0)
        } else {
            mass_s(p, a, b, br, &|_| 1.0)
        });
    }
    let total: f64 = probs.iter().sum();
    assert!(
        (total - 1.0).abs() < 1e-6,
        "bin probabilities sum to {total}"
    );
    let mut counts = vec![0.0; 2 * nb];
    let mut rng = Rng(seed);
    for _ in 0..n {
        let t = p.sample_t(rng.uniform());
        assert!((0.0..=2.0).contains(&t));
        let k = if t <= 1.0 {
            edges.partition_point(|&e| e < t).clamp(1, nb) - 1
        } else {
            let s = 2.0 - t;
            let j = edges.partition_point(|&e| e < s).clamp(1, nb) - 1;
            2 * nb - 1 - j
        };
        counts[k] += 1.0;
    }
    chi2(&counts, &probs, n as f64, 20.0)
}

#[test]
fn sampling_density_matches_eval_chi2() {
    for (i, (name, p)) in variants().into_iter().enumerate() {
        let (chi, df) = chi2_of_sampling(&p, &breaks_of(&name), 200_000, 1000 + i as u64);
        eprintln!(
            "χ² {name}: {chi:.1} / {df} dof (limit {:.1})",
            chi2_limit(df)
        );
        assert!(df >= 3, "{name}: too few bins");
        assert!(chi < chi2_limit(df), "{name}: χ² = {chi:.1} for {df} dof");
    }
}

#[test]
fn chi2_test_detects_a_wrong_sampler() {
    // Power check: samples of HG(0.9) judged against HG(0.88) must fail.
    let truth = hg(0.9);
    let other = hg(0.88);
    let mut rng = Rng(3);
    let n = 200_000;
    let mut counts = vec![0.0; 40];
    for _ in 0..n {
        let c = truth.sample_cos(rng.uniform());
        let k = (((1.0 - c) / 2.0) * 40.0).floor().clamp(0.0, 39.0) as usize;
        counts[k] += 1.0;
    }
    let probs: Vec<f64> = (0..40)
        .map(|k| {
            let (a, b) = (2.0 * k as f64 / 40.0, 2.0 * (k + 1) as f64 / 40.0);
            other.cdf_t(b) - other.cdf_t(a)
        })
        .collect();
    let (chi, df) = chi2(&counts, &probs, n as f64, 20.0);
    assert!(
        chi > chi2_limit(df),
        "χ² = {chi} did not detect g 0.9 vs 0.88"
    );
}

#[test]
fn samples_stay_in_range_for_extreme_u() {
    let us = [
        0.0,
        1e-300,
        1e-17,
        1e-9,
        0.5,
        1.0 - 1e-16,
        1.0,
        -0.5,
        2.0,
        f64::NAN,
        f64::INFINITY,
    ];
    for (name, p) in variants() {
        for &u in &us {
            let c = p.sample_cos(u);
            assert!((-1.0..=1.0).contains(&c), "{name}: u {u} → {c}");
            let t = p.sample_t(u);
            assert!((0.0..=2.0).contains(&t), "{name}: u {u} → t {t}");
        }
        assert!(
            (p.sample_cos(0.0) - 1.0).abs() < 1e-6,
            "{name}: u=0 not forward"
        );
        assert!(
            (p.sample_cos(1.0) + 1.0).abs() < 1e-6,
            "{name}: u=1 not backward"
        );
        for c in [-1.0, 1.0, 0.0, f64::NAN, 3.0] {
            let v = p.eval(c);
            assert!(v.is_finite() && v >= 0.0, "{name}: eval({c}) = {v}");
        }
    }
}

#[test]
fn invalid_parameters_are_errors() {
    for g in [1.0, -1.0, 1.5, f64::NAN] {
        assert!(PhaseFunction::new(&ir::Phase::HenyeyGreenstein { g }).is_err());
    }
    assert!(
        PhaseFunction::new(&ir::Phase::TwoTermHg {
            alpha: 1.2,
            g1: 0.5,
            g2: 0.1
        })
        .is_err()
    );
    for bb in [0.0, -0.1, 0.6, f64::NAN] {
        assert!(PhaseFunction::new(&ir::Phase::FournierForand { bb_ratio: bb }).is_err());
    }
    let bad = |a: Vec<f64>, v: Vec<f64>| {
        PhaseFunction::new(&ir::Phase::Tabulated {
            name: "bad".into(),
            angles_deg: a,
            values: v,
        })
        .is_err()
    };
    assert!(bad(vec![0.0], vec![1.0]));
    assert!(bad(vec![0.0, 10.0], vec![1.0]));
    assert!(bad(vec![10.0, 5.0], vec![1.0, 1.0]));
    assert!(bad(vec![0.0, 190.0], vec![1.0, 1.0]));
    assert!(bad(vec![0.0, 90.0], vec![0.0, 0.0]));
    assert!(bad(vec![0.0, 90.0], vec![1.0, -1.0]));
    // ψ^-2.2 near 0 is not integrable over solid angle.
    assert!(bad(vec![1.0, 2.0, 180.0], vec![1.0, 2f64.powf(-2.2), 1e-4]));
}

#[test]
fn two_term_hg_edges_of_alpha() {
    for alpha in [0.0, 1.0] {
        let p = PhaseFunction::new(&ir::Phase::TwoTermHg {
            alpha,
            g1: 0.8,
            g2: -0.4,
        })
        .unwrap();
        let g = if alpha == 1.0 { 0.8 } else { -0.4 };
        assert!((p.mean_cosine() - g).abs() < 1e-15);
        for u in [0.0, 0.3, 1.0] {
            assert!((p.sample_cos(u) - hg(g).sample_cos(u)).abs() < 1e-12);
        }
    }
}

#[test]
fn scatter_direction_keeps_the_angle_for_any_direction() {
    let mut rng = Rng(11);
    let mut dirs = vec![
        DVec3::Z,
        -DVec3::Z,
        DVec3::X,
        -DVec3::Y,
        DVec3::new(1e-300, 0.0, -1.0),
        DVec3::new(0.0, 1e-9, -1.0),
        DVec3::new(3.0, -4.0, 12.0), // not normalised
    ];
    for _ in 0..200 {
        let z = 2.0 * rng.uniform() - 1.0;
        let ph = TWO_PI * rng.uniform();
        let r = (1.0 - z * z).sqrt();
        dirs.push(DVec3::new(r * ph.cos(), r * ph.sin(), z));
    }
    for d in dirs {
        let dn = d.normalize();
        let (e1, e2) = orthonormal_basis(dn);
        assert!(e1.dot(dn).abs() < 1e-12 && e2.dot(dn).abs() < 1e-12 && e1.dot(e2).abs() < 1e-12);
        assert!((e1.length() - 1.0).abs() < 1e-12 && (e2.length() - 1.0).abs() < 1e-12);
        for c in [-1.0, -0.3, 0.0, 0.6, 0.999_999, 1.0] {
            let phi = TWO_PI * rng.uniform();
            let o = scatter_direction(d, c, phi);
            assert!((o.length() - 1.0).abs() < 1e-12);
            assert!(
                (o.dot(dn) - c).abs() < 1e-12,
                "dir {d:?} cos {c}: {}",
                o.dot(dn)
            );
            // The azimuth is the angle in the (e1, e2) plane.
            if c.abs() < 0.99 {
                let ang = o.dot(e2).atan2(o.dot(e1));
                let diff = (ang - phi).rem_euclid(TWO_PI);
                assert!(diff.min(TWO_PI - diff) < 1e-9);
            }
        }
    }
    let o = scatter_direction(DVec3::ZERO, 0.5, 1.0);
    assert!((o.z - 0.5).abs() < 1e-12);
    let o = scatter_direction(DVec3::new(f64::NAN, 0.0, 1.0), 2.0, f64::NAN);
    assert!((o.length() - 1.0).abs() < 1e-12);
}

#[test]
fn mixture_weights_eval_and_sampling() {
    let comps = vec![hg(0.9), PhaseFunction::new(&ir::Phase::Rayleigh).unwrap()];
    // Band 0: b = (0.3, 0.7); band 1: no scattering; band 2: only Rayleigh.
    let b = vec![vec![0.3, 0.0, 0.0], vec![0.7, 0.0, 2.0]];
    let m = PhaseMixture::from_scattering(comps.clone(), &b).unwrap();
    assert_eq!(m.bands(), 3);
    assert!((m.weights(0)[0] - 0.3).abs() < 1e-15);
    assert_eq!(m.weights(1), &[0.0, 0.0]);
    for c in [-1.0, 0.0, 0.5, 1.0] {
        let e = 0.3 * comps[0].eval(c) + 0.7 * comps[1].eval(c);
        assert!((m.eval(0, c) - e).abs() < 1e-14);
        assert_eq!(m.eval(1, c), 0.0);
        assert!((m.eval(2, c) - comps[1].eval(c)).abs() < 1e-15);
        assert_eq!(m.eval(99, c), 0.0);
    }
    assert!(
        (m.backscatter_fraction(0) - (0.3 * comps[0].backscatter_fraction() + 0.35)).abs() < 1e-14
    );
    // χ² of the mixture's samples against its density (via 20 bins in cos ψ).
    let mut rng = Rng(5);
    let n = 200_000;
    let mut counts = vec![0.0; 20];
    for _ in 0..n {
        let c = m.sample_cos(0, rng.uniform(), rng.uniform());
        let k = (((1.0 - c) / 2.0) * 20.0).floor().clamp(0.0, 19.0) as usize;
        counts[k] += 1.0;
    }
    let probs: Vec<f64> = (0..20)
        .map(|k| {
            let (a, b) = (2.0 * k as f64 / 20.0, 2.0 * (k + 1) as f64 / 20.0);
            // ∫ over t ∈ [a, b] of 2π β̃_mix, by Simpson in ln t.
            let lo = if a == 0.0 { 1e-30 } else { a };
            simpson(
                |x| TWO_PI * m.eval_t(0, x.exp()) * x.exp(),
                lo.ln(),
                b.ln(),
                4000,
            )
        })
        .collect();
    let (chi, df) = chi2(&counts, &probs, n as f64, 20.0);
    assert!(chi < chi2_limit(df), "mixture χ² {chi} / {df}");
    // No scattering: still a valid cosine.
    for u in [0.0, 0.5, 1.0] {
        let c = m.sample_cos(1, 0.5, u);
        assert!((-1.0..=1.0).contains(&c));
    }
    // Validation.
    assert!(PhaseMixture::new(comps.clone(), vec![vec![0.5, 0.4]]).is_err());
    assert!(PhaseMixture::new(comps.clone(), vec![vec![0.5]]).is_err());
    assert!(PhaseMixture::new(comps.clone(), vec![vec![1.5, -0.5]]).is_err());
    assert!(PhaseMixture::from_scattering(comps, &[vec![1.0]]).is_err());
}

#[test]
fn mixture_from_ir_scatterers() {
    let s = vec![
        ir::Scatterer {
            name: "water".into(),
            phase: ir::Phase::Water,
            b: vec![0.002, 0.001],
        },
        ir::Scatterer {
            name: "silt".into(),
            phase: ir::Phase::FournierForand { bb_ratio: 0.02 },
            b: vec![0.198, 0.0],
        },
    ];
    let m = PhaseMixture::from_scatterers(&s).unwrap();
    assert!((m.weights(0)[0] - 0.01).abs() < 1e-15);
    assert_eq!(m.weights(1), &[1.0, 0.0]);
    let bad = vec![ir::Scatterer {
        name: "x".into(),
        phase: ir::Phase::HenyeyGreenstein { g: 2.0 },
        b: vec![1.0],
    }];
    assert!(
        PhaseMixture::from_scatterers(&bad)
            .unwrap_err()
            .contains('x')
    );
}
