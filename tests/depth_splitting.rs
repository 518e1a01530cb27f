//! Splitting and Russian roulette at depth planes (src/render/importance.rs):
//! unbiased against analog photons where both converge, exact for a pure
//! absorber twenty optical depths down, against adding-doubling where analog
//! photons cannot reach, and what it is for: every requested value at the
//! target.

mod pass_one;

use pass_one::{importance, pass, slab};
use shoal::render::integrators::photon_pass::PassOne;
use shoal::render::{RenderOptions, render};

const QUANTITIES: [&str; 5] = ["Ed", "Eu", "Eod", "Eou", "Lu"];

/// Quantity `q` at `plane` in the slab's one band, per photon shot.
fn value(p: &PassOne, q: usize, plane: usize) -> (f64, f64) {
    pass_one::value(p, q, plane, 0)
}

/// Where analog photons converge too (ω₀ = 0.5, down to 6 optical depths),
/// split ones with the expected upwelling crossings read the same values of
/// every quantity at every plane as analog ones with counted crossings,
/// within 4σ of the two runs' errors together, and their errors at depth
/// are smaller per photon shot.
#[test]
fn split_photons_agree_with_analog_ones_where_both_converge() {
    let scene = slab(&[
        ("a", "0.5 /m"),
        ("b", "0.5 /m"),
        ("depths", "[0 m, 1 m, 3 m, 6 m]"),
    ]);
    let imp = importance(&scene, 6.0);
    assert!(imp.worth_it() && imp.deepest_target() < 0.05, "{imp:?}");
    let analog = pass(&scene, 2_000_000, 1, None, false);
    let split = pass(&scene, 300_000, 2, Some(imp), true);
    assert!(split.budget.split > split.budget.shot, "{:?}", split.budget);
    assert!(split.budget.rouletted > 0);
    for (q, name) in QUANTITIES.iter().enumerate() {
        for plane in 0..4 {
            let (a, sa) = value(&analog, q, plane);
            let (s, ss) = value(&split, q, plane);
            let sigma = sa.hypot(ss);
            eprintln!(
                "{name} plane {plane}: split {s:.4e} ± {:.2} %, analog {a:.4e} ± {:.2} %",
                100.0 * ss / s,
                100.0 * sa / a
            );
            assert!(
                (s - a).abs() <= 4.0 * sigma,
                "{name} plane {plane}: split {s} vs analog {a} (σ {sigma})"
            );
        }
        // At 6 m, error² × photons: what the windows buy per photon shot.
        let (a, sa) = value(&analog, q, 3);
        let (s, ss) = value(&split, q, 3);
        let per_shot = |v: f64, se: f64, n: f64| (se / v).powi(2) * n;
        assert!(
            per_shot(s, ss, 3e5) < 0.5 * per_shot(a, sa, 2e6),
            "{name}: split {:.3} %, analog {:.3} %",
            100.0 * ss / s,
            100.0 * sa / a
        );
    }
}

/// A pure absorber under a flat surface: every photon goes straight down at
/// the refracted angle, so Ed(z) = Ed(0) e^(−a z/μw) exactly, 20 optical
/// depths down (1e-10) where no analog photon of a million arrives. The
/// copies' halved weights must make that up exactly, within the run's
/// standard error; Eod = Ed/μw follows.
#[test]
fn a_pure_absorber_keeps_beer_lambert_twenty_optical_depths_down() {
    let scene = slab(&[
        ("a", "1 /m"),
        ("b", "0 /m"),
        ("depths", "[0 m, 5 m, 10 m, 20 m]"),
    ]);
    let n = scene.surface.n_water[0];
    let sin_w = 30f64.to_radians().sin() / n;
    let mu_w = (1.0 - sin_w * sin_w).sqrt();
    let imp = importance(&scene, 20.0);
    let split = pass(&scene, 20_000, 3, Some(imp), true);
    let (e0, _) = value(&split, 0, 0);
    for (plane, z) in [(1, 5.0), (2, 10.0), (3, 20.0)] {
        let (ed, se) = value(&split, 0, plane);
        let want = e0 * (-z / mu_w).exp();
        assert!(se < 0.05 * want, "z={z}: σ {} of {ed}", se / ed);
        assert!(
            (ed - want).abs() <= 4.0 * se,
            "z={z}: Ed {ed} ± {se} vs Beer–Lambert {want}"
        );
        let (eod, _) = value(&split, 2, plane);
        // (The sun's disk spreads the directions by ~1e-3 in μ.)
        assert!(
            (eod * mu_w / ed - 1.0).abs() < 1e-4,
            "Eod {eod} vs Ed/μw: {}",
            eod * mu_w / ed
        );
    }
    let analog = pass(&scene, 1_000_000, 3, None, false);
    assert_eq!(value(&analog, 0, 3).0, 0.0, "analog photons reach 20 m");
}

/// The deep rows of validation/adding_doubling.csv (Prahl's adding-doubling,
/// tools/adding_doubling_reference.py; shares no code with Shoal): a slab of
/// τ = 10 and 20 (c = 1 /m), HG(0.9), n = 1, black bottom, sun overhead. Its
/// transmittance T is Ed at the bottom over the incident: 2.3e-4 to 4.3e-8,
/// where analog photons of a few hundred thousand bring 0 to 50 arrivals.
/// Split photons must match within 4σ plus the table's own quadrature
/// uncertainty (8 against 16 points, relative).
#[test]
fn deep_transmittance_matches_adding_doubling() {
    let text = std::fs::read_to_string("validation/adding_doubling.csv").unwrap();
    let deep: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("albedo"))
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap())
                .collect::<Vec<f64>>()
        })
        .filter(|v| v[3] == 1.0 && v[5] < 1e-3)
        .collect();
    assert_eq!(deep.len(), 3, "the table's deep rows");
    for v in deep {
        let (albedo, tau, g, t_ad, quad) = (v[0], v[1], v[2], v[5], v[9]);
        let depth = format!("{tau} m");
        let scene = slab(&[
            ("a", &format!("{} /m", 1.0 - albedo)),
            ("b", &format!("{albedo} /m")),
            ("phase", &format!("hg({g})")),
            ("n", "1.0"),
            ("sun_zenith", "0 deg"),
            ("depth", &depth),
            ("depths", &format!("[0 m, {depth}]")),
        ]);
        let split = pass(&scene, 100_000, 4, Some(importance(&scene, tau)), true);
        let (e0, _) = value(&split, 0, 0);
        let (ed, se) = value(&split, 0, 1);
        let (t, st) = (ed / e0, se / e0);
        eprintln!(
            "ω₀ {albedo} τ {tau}: T {t:.4e} ± {:.2} % vs adding-doubling {t_ad:.4e} ({:+.2} %)",
            100.0 * st / t,
            100.0 * (t / t_ad - 1.0)
        );
        assert!(st < 0.03 * t, "σ {} too wide to judge", st / t);
        assert!(
            (t - t_ad).abs() <= 4.0 * st + quad * t_ad,
            "ω₀ {albedo} τ {tau}: T {t} ± {st} vs adding-doubling {t_ad}"
        );
    }
}

/// What splitting is for: at draft (5 %, cap 2 M photons) the same water to
/// 20 m leaves values unconverged without it, and meets the target on every
/// requested value with it, the faint rule then judging each value against
/// the light at its own depth.
#[test]
fn with_splitting_every_requested_value_meets_the_target() {
    let scene = slab(&[
        ("a", "0.8 /m"),
        ("b", "0.2 /m"),
        ("sun_zenith", "60 deg"),
        ("depths", "[0 m, 5 m, 10 m, 20 m]"),
    ]);
    let run = |splitting| {
        let opts = RenderOptions {
            quality: Some(shoal::scene::ir::Quality::Draft),
            stored_photons: Some(20_000),
            splitting: Some(splitting),
            ..RenderOptions::default()
        };
        render(&scene, &opts).unwrap()
    };
    let off = run(false);
    let t = off.target.as_ref().unwrap();
    assert!(!t.missed.is_empty(), "{t:?}");
    assert!(t.missed.iter().any(|m| m.depth_m == 20.0), "{t:?}");
    let on = run(true);
    let t = on.target.as_ref().unwrap();
    assert!(!t.capped && t.missed.is_empty(), "{t:?}");
    let r = &on.radiometers[0];
    for q in QUANTITIES {
        for (v, e) in r.quantities[q].iter().zip(&r.stderr[q]) {
            assert!(
                v[0] > 0.0 && e[0] <= 0.05 * 1.15 * v[0],
                "{q}: {v:?} ± {e:?}"
            );
        }
    }
}
