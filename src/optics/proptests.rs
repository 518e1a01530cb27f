//! Property tests: no model panics or returns an out-of-range value for any
//! input, including NaN and infinities.

use crate::optics::{fresnel, phase, sky, water, waves};
use crate::scene::ir;
use glam::DVec3;
use proptest::prelude::*;

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        -10.0f64..10.0,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(1.0),
        Just(-1.0),
        any::<f64>(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn phase_functions_never_escape_their_range(u in any_f64(), c in any_f64(), g in -0.9999f64..0.9999, bb in 1e-6f64..0.45) {
        for p in [
            ir::Phase::HenyeyGreenstein { g },
            ir::Phase::FournierForand { bb_ratio: bb },
            ir::Phase::Rayleigh,
            ir::Phase::TwoTermHg { alpha: 0.5, g1: g, g2: -g / 2.0 },
        ] {
            let f = phase::PhaseFunction::new(&p).unwrap();
            let s = f.sample_cos(u);
            prop_assert!((-1.0..=1.0).contains(&s));
            let v = f.eval(c);
            prop_assert!(v.is_finite() && v >= 0.0);
            let t = f.cdf_t(c);
            prop_assert!((0.0..=1.0).contains(&t));
        }
    }

    #[test]
    fn fournier_forand_backscatter_is_its_parameter(bb in 1e-6f64..0.45) {
        let f = phase::PhaseFunction::new(&ir::Phase::FournierForand { bb_ratio: bb }).unwrap();
        prop_assert!((f.backscatter_fraction() / bb - 1.0).abs() < 1e-9);
        prop_assert!(f.mean_cosine().is_finite());
    }

    #[test]
    fn scatter_direction_is_unit(x in any_f64(), y in any_f64(), z in any_f64(), c in any_f64(), phi in any_f64()) {
        let d = phase::scatter_direction(DVec3::new(x, y, z), c, phi);
        prop_assert!((d.length() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn fresnel_stays_in_zero_one(c in any_f64(), n1 in any_f64(), n2 in any_f64()) {
        let r = fresnel::reflectance(c, n1, n2);
        prop_assert!((0.0..=1.0).contains(&r));
        prop_assert!((r + fresnel::transmittance(c, n1, n2) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn interpolation_never_extrapolates(x in any_f64()) {
        let xs = [1.0, 2.0, 4.0];
        let ys = [3.0, -1.0, 5.0];
        match water::interp_linear(&xs, &ys, x) {
            Ok(v) => prop_assert!((1.0..=4.0).contains(&x) && (-1.0..=5.0).contains(&v)),
            Err(e) => prop_assert!(!(1.0..=4.0).contains(&x) && e.min == 1.0 && e.max == 4.0),
        }
    }

    #[test]
    fn microfacets_are_finite(u1 in any_f64(), u2 in any_f64(), s2 in 0.0f64..0.5, th in 0.0f64..std::f64::consts::PI) {
        let m = waves::sample_normal(u1, u2, s2);
        prop_assert!((m.length() - 1.0).abs() < 1e-9 && m.z > 0.0);
        let wi = DVec3::new(th.sin(), 0.0, th.cos());
        let f = waves::sample_facet(wi, u1, u2, s2, 1.0, 1.34);
        prop_assert!(f.weight.is_finite() && f.weight >= 0.0);
        prop_assert!((0.0..=1.0).contains(&f.reflectance));
        let b = waves::bsdf(wi, -wi, s2, 1.0, 1.34);
        prop_assert!(b.is_finite() && b >= 0.0);
    }

    #[test]
    fn sky_quads_are_found(x in any_f64(), y in any_f64(), z in 0.0f64..1.0) {
        let d = sky::SkyDome::new(&ir::SkyModel::Uniform, 3, 5, 0.0, 0.0).unwrap();
        if let Some(i) = d.quad_of(DVec3::new(x, y, z)) {
            prop_assert!(i < 15);
        }
    }
}
