//! Linear (Airy) dispersion of surface gravity waves, ω² = g k tanh(k h)
//! (e.g. R. G. Dean, R. A. Dalrymple, *Water Wave Mechanics for Engineers and
//! Scientists*, World Scientific, 1991, Eq. 4.18); deep water (h = None or
//! k h > 20, where tanh = 1 to 1e-17) gives ω² = g k.

use super::spectrum::GRAVITY;

/// tanh(k h) and k h · sech²(k h), with the deep-water limit.
fn depth_terms(k: f64, depth_m: Option<f64>) -> (f64, f64) {
    match depth_m {
        Some(h) if h > 0.0 && h.is_finite() && k * h < 20.0 => {
            let kh = k * h;
            let th = kh.tanh();
            (th, kh * (1.0 - th * th))
        }
        _ => (1.0, 0.0),
    }
}

/// Angular frequency ω(k), rad/s, for wavenumber k (rad/m, clamped at 0) and
/// water depth h (m; None, non-positive or non-finite = deep).
pub fn omega(k: f64, depth_m: Option<f64>) -> f64 {
    let k = if k > 0.0 { k } else { 0.0 };
    let (th, _) = depth_terms(k, depth_m);
    (GRAVITY * k * th).sqrt()
}

/// Group velocity dω/dk, m/s: (g tanh kh + g kh sech² kh) / (2ω). At k = 0 the
/// shallow limit √(g h) (deep water: +∞ is returned as f64::INFINITY).
pub fn group_velocity(k: f64, depth_m: Option<f64>) -> f64 {
    let w = omega(k, depth_m);
    if w == 0.0 {
        return match depth_m {
            Some(h) if h > 0.0 && h.is_finite() => (GRAVITY * h).sqrt(),
            _ => f64::INFINITY,
        };
    }
    let (th, khs) = depth_terms(k, depth_m);
    GRAVITY * (th + khs) / (2.0 * w)
}

/// Wavenumber k(ω), rad/m, inverting the dispersion relation: the explicit
/// approximation of J. D. Fenton, W. D. McKee, "On calculating the lengths of
/// water waves", Coastal Eng. 14, 499–513 (1990) as a start, then Newton to
/// 1e-14. ω ≤ 0 or NaN gives 0.
pub fn wavenumber(omega: f64, depth_m: Option<f64>) -> f64 {
    if !(omega > 0.0) || !omega.is_finite() {
        return 0.0;
    }
    let k_deep = omega * omega / GRAVITY;
    let h = match depth_m {
        Some(h) if h > 0.0 && h.is_finite() => h,
        _ => return k_deep,
    };
    let kd_h = k_deep * h;
    let mut k = k_deep / (kd_h.powf(0.75)).tanh().powf(2.0 / 3.0);
    for _ in 0..50 {
        let (th, khs) = depth_terms(k, Some(h));
        let f = GRAVITY * k * th - omega * omega;
        let df = GRAVITY * (th + khs);
        let dk = f / df;
        k -= dk;
        if dk.abs() <= 1e-14 * k {
            break;
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deep_and_shallow_limits() {
        // Deep: ω² = g k, c_g = c/2.
        let k = 0.1;
        assert!((omega(k, None) - (GRAVITY * k).sqrt()).abs() < 1e-15);
        assert!((group_velocity(k, None) - 0.5 * (GRAVITY / k).sqrt()).abs() < 1e-12);
        assert_eq!(omega(k, Some(1e4)), omega(k, None));
        // Shallow (k h = 0.001): c = c_g = √(g h) to O((kh)²).
        let h = 1.0;
        let k = 0.001;
        let c = omega(k, Some(h)) / k;
        assert!((c / (GRAVITY * h).sqrt() - 1.0).abs() < 1e-6);
        assert!((group_velocity(k, Some(h)) / (GRAVITY * h).sqrt() - 1.0).abs() < 1e-6);
        assert!((group_velocity(0.0, Some(4.0)) - (GRAVITY * 4.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn inverse_dispersion_round_trips() {
        for h in [None, Some(0.5), Some(5.0), Some(50.0)] {
            for w in [0.05, 0.3, 1.0, 3.0, 10.0] {
                let k = wavenumber(w, h);
                assert!((omega(k, h) / w - 1.0).abs() < 1e-13, "h {h:?} ω {w}");
            }
        }
        // Group velocity is dω/dk (central differences).
        for h in [None, Some(3.0)] {
            let k = 0.4;
            let d = (omega(k + 1e-6, h) - omega(k - 1e-6, h)) / 2e-6;
            assert!((group_velocity(k, h) / d - 1.0).abs() < 1e-8);
        }
        assert_eq!(wavenumber(-1.0, None), 0.0);
    }
}
