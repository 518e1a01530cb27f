//! A phase function given as a table of (scattering angle, value), e.g. Petzold's
//! (1972) average-particle function.
//!
//! Interpolation is log-log between the points, in the variable t = 1 − cos ψ:
//! between two points the function is the power law f(t) = fₐ (t/tₐ)^k through
//! them. Near the forward peak, where it matters, t ≈ ψ²/2, so this is the same
//! power law as log-log interpolation in ψ (ψ^{2k}); the gain of using t is that
//! ∫ f dΩ = 2π ∫ f dt is then closed-form per segment and so is its inverse, which
//! makes both the normalisation and the importance sampling exact: the density of
//! `sample` is exactly `eval`, with no inverse-CDF table to approximate it.
//!
//! Below the first angle (if it is above 0°) the power law through the first two
//! points is extended to 0° (as Mobley 1994, *Light and Water*, §3.8, does for
//! Petzold's data below 0.1°); it must be integrable (exponent in t above −1,
//! i.e. shallower than ψ⁻²) or the table is rejected. Above the last angle (if it
//! is below 180°) the last value is held constant. A segment with a zero value at
//! either end (or starting at t = 0) is interpolated linearly in t instead.
//! The table is renormalised so that ∫ β̃ dΩ = 1 (tables are rarely normalised to
//! better than 1 %: Petzold integrates to 0.993).

use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
enum Shape {
    /// f(t) = f_ref (t / t_ref)^k.
    Power { t_ref: f64, f_ref: f64, k: f64 },
    /// f(t) = fa + slope (t − ta).
    Linear { fa: f64, slope: f64 },
}

#[derive(Clone, Debug, PartialEq)]
struct Segment {
    ta: f64,
    tb: f64,
    shape: Shape,
}

/// (r^m − 1)/m, → ln r as m → 0, accurate for all m.
fn lambda(ln_r: f64, m: f64) -> f64 {
    let x = m * ln_r;
    if x.abs() < 1e-12 {
        ln_r * (1.0 + 0.5 * x)
    } else {
        x.exp_m1() / m
    }
}

impl Segment {
    fn value(&self, t: f64) -> f64 {
        match self.shape {
            Shape::Power { t_ref, f_ref, k } => f_ref * (k * (t / t_ref).ln()).exp(),
            Shape::Linear { fa, slope } => (fa + slope * (t - self.ta)).max(0.0),
        }
    }

    /// ∫_{ta}^{t} f dt'.
    fn mass_to(&self, t: f64) -> f64 {
        let t = t.clamp(self.ta, self.tb);
        match self.shape {
            Shape::Power { k, .. } => {
                let m = k + 1.0;
                if self.ta > 0.0 {
                    let fa = self.value(self.ta);
                    fa * self.ta * lambda((t / self.ta).ln(), m)
                } else if t > 0.0 {
                    self.value(t) * t / m
                } else {
                    0.0
                }
            }
            Shape::Linear { fa, slope } => {
                let tau = t - self.ta;
                fa * tau + 0.5 * slope * tau * tau
            }
        }
    }

    /// t in [ta, tb] with ∫_{ta}^{t} f = r.
    fn invert(&self, r: f64) -> f64 {
        let t = match self.shape {
            Shape::Power { t_ref, f_ref, k } => {
                let m = k + 1.0;
                if self.ta > 0.0 {
                    let fa = self.value(self.ta);
                    let y = r / (fa * self.ta);
                    let my = m * y;
                    let ln_ratio = if my.abs() < 1e-12 {
                        y * (1.0 - 0.5 * my)
                    } else {
                        my.ln_1p() / m
                    };
                    self.ta * ln_ratio.exp()
                } else {
                    // f_ref t_ref (t/t_ref)^m / m = r
                    let z = r * m / (f_ref * t_ref);
                    if z <= 0.0 {
                        0.0
                    } else {
                        t_ref * (z.ln() / m).exp()
                    }
                }
            }
            Shape::Linear { fa, slope } => {
                let disc = (fa * fa + 2.0 * slope * r).max(0.0);
                let den = fa + disc.sqrt();
                if den > 0.0 {
                    self.ta + 2.0 * r / den
                } else {
                    self.ta
                }
            }
        };
        if t.is_finite() {
            t.clamp(self.ta, self.tb)
        } else {
            self.tb
        }
    }

    /// ∫_{ta}^{tb} t f dt.
    fn first_moment(&self) -> f64 {
        match self.shape {
            Shape::Power { k, .. } => {
                if self.ta > 0.0 {
                    let fa = self.value(self.ta);
                    fa * self.ta * self.ta * lambda((self.tb / self.ta).ln(), k + 2.0)
                } else {
                    self.value(self.tb) * self.tb * self.tb / (k + 2.0)
                }
            }
            Shape::Linear { fa, slope } => {
                let l = self.tb - self.ta;
                self.ta * fa * l + (self.ta * slope + fa) * l * l / 2.0 + slope * l * l * l / 3.0
            }
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Tabulated {
    pub name: String,
    segs: Vec<Segment>,
    /// cum[i] = ∫₀^{segs[i].ta} f dt (unnormalised); cum[len] = total.
    cum: Vec<f64>,
    /// 1 / (2π total): turns the table's f into a normalised β̃.
    scale: f64,
    pub mean_cosine: f64,
    pub backscatter: f64,
}

impl Tabulated {
    pub fn new(name: &str, angles_deg: &[f64], values: &[f64]) -> Result<Self, String> {
        let err = |m: String| Err(format!("tabulated phase function '{name}': {m}"));
        if angles_deg.len() != values.len() {
            return err(format!(
                "{} angles but {} values",
                angles_deg.len(),
                values.len()
            ));
        }
        if angles_deg.len() < 2 {
            return err("needs at least two points".into());
        }
        for (i, (&a, &v)) in angles_deg.iter().zip(values).enumerate() {
            if !a.is_finite() || !(0.0..=180.0).contains(&a) {
                return err(format!("angle {a} is outside [0°, 180°]"));
            }
            if !v.is_finite() || v < 0.0 {
                return err(format!(
                    "value {v} at {a}° is not a finite non-negative number"
                ));
            }
            if i > 0 && a <= angles_deg[i - 1] {
                return err("angles must be strictly increasing".into());
            }
        }
        if values.iter().all(|&v| v == 0.0) {
            return err("all values are zero".into());
        }
        // t = 1 − cos ψ = 2 sin²(ψ/2), accurate at small angles.
        let ts: Vec<f64> = angles_deg
            .iter()
            .map(|a| {
                let h = (0.5 * a.to_radians()).sin();
                (2.0 * h * h).min(2.0)
            })
            .collect();
        let mut segs = Vec::new();
        let (t0, f0) = (ts[0], values[0]);
        if t0 > 0.0 {
            let (t1, f1) = (ts[1], values[1]);
            if f0 > 0.0 && f1 > 0.0 {
                let k = (f1 / f0).ln() / (t1 / t0).ln();
                if k + 1.0 <= 1e-9 {
                    return err(format!(
                        "the power-law extrapolation to 0° through the first two points (∝ ψ^{:.3}) is not integrable",
                        2.0 * k
                    ));
                }
                segs.push(Segment {
                    ta: 0.0,
                    tb: t0,
                    shape: Shape::Power {
                        t_ref: t0,
                        f_ref: f0,
                        k,
                    },
                });
            } else {
                segs.push(Segment {
                    ta: 0.0,
                    tb: t0,
                    shape: Shape::Linear { fa: f0, slope: 0.0 },
                });
            }
        }
        for i in 0..ts.len() - 1 {
            let (ta, tb, fa, fb) = (ts[i], ts[i + 1], values[i], values[i + 1]);
            if tb <= ta {
                continue; // two angles closer than f64 resolves in t
            }
            let shape = if ta > 0.0 && fa > 0.0 && fb > 0.0 {
                Shape::Power {
                    t_ref: ta,
                    f_ref: fa,
                    k: (fb / fa).ln() / (tb / ta).ln(),
                }
            } else {
                Shape::Linear {
                    fa,
                    slope: (fb - fa) / (tb - ta),
                }
            };
            segs.push(Segment { ta, tb, shape });
        }
        let (tl, fl) = (ts[ts.len() - 1], values[values.len() - 1]);
        if tl < 2.0 {
            segs.push(Segment {
                ta: tl,
                tb: 2.0,
                shape: Shape::Linear { fa: fl, slope: 0.0 },
            });
        }
        let mut cum = Vec::with_capacity(segs.len() + 1);
        let mut acc = 0.0;
        let mut moment = 0.0;
        for s in &segs {
            cum.push(acc);
            acc += s.mass_to(s.tb);
            moment += s.first_moment();
        }
        cum.push(acc);
        if !(acc > 0.0 && acc.is_finite()) {
            return err("the table has no finite positive integral".into());
        }
        // Mass at t ≥ 1 (ψ ≥ 90°).
        let mut fwd = 0.0;
        for s in &segs {
            if s.tb <= 1.0 {
                fwd += s.mass_to(s.tb);
            } else if s.ta < 1.0 {
                fwd += s.mass_to(1.0);
            }
        }
        Ok(Tabulated {
            name: name.to_string(),
            segs,
            cum,
            scale: 1.0 / (2.0 * PI * acc),
            mean_cosine: (1.0 - moment / acc).clamp(-1.0, 1.0),
            backscatter: ((acc - fwd) / acc).clamp(0.0, 1.0),
        })
    }

    fn segment_of(&self, t: f64) -> usize {
        self.segs
            .partition_point(|s| s.tb < t)
            .min(self.segs.len() - 1)
    }

    pub fn eval_t(&self, t: f64) -> f64 {
        let t = t.min(2.0);
        self.segs[self.segment_of(t)].value(t) * self.scale
    }

    pub fn cdf_t(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return 0.0;
        }
        let t = t.min(2.0);
        let i = self.segment_of(t);
        let total = self.cum[self.segs.len()];
        ((self.cum[i] + self.segs[i].mass_to(t)) / total).clamp(0.0, 1.0)
    }

    pub fn sample_t(&self, u: f64) -> f64 {
        let total = self.cum[self.segs.len()];
        let r = u * total;
        // Last segment whose start mass is ≤ r and that has positive mass.
        let mut i = self
            .cum
            .partition_point(|&c| c <= r)
            .saturating_sub(1)
            .min(self.segs.len() - 1);
        while i > 0 && self.cum[i + 1] <= self.cum[i] {
            i -= 1; // skip zero-mass segments (only reachable at u = 1)
        }
        self.segs[i].invert(r - self.cum[i])
    }
}
