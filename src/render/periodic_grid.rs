//! A square grid of cells over the periodic propagation area, with the
//! smoothing kernel the caches on it share: each sample deposited into the
//! four cells around it (a tent one cell wide per axis), then binomial
//! [1 2 1]/4 passes along each axis, then read back by bilinear
//! interpolation between cell centres. The grid wraps as pass 1's area
//! does, so a kernel near one edge gathers from the other.
//!
//! Used by the cameras' in-scatter cache
//! ([`crate::render::integrators::inscatter`]) and the floor's
//! ([`crate::render::floor_cache`]).

/// Cells over the area: `n` × `n` of side `cell`, the first at `lo`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicGrid {
    /// Cells per side.
    pub n: usize,
    /// Cell side, m.
    pub cell: f64,
    /// The area's lower corner (x, y), m.
    pub lo: [f64; 2],
}

impl PeriodicGrid {
    /// A grid over the square of side `side` about `center` whose kernel of
    /// `passes` blur passes holds `k` samples at `per_m2` samples per m²,
    /// with `min_side..=max_side` cells per side.
    pub fn for_kernel(
        center: [f64; 2],
        side: f64,
        k: usize,
        per_m2: f64,
        passes: usize,
        sides: (usize, usize),
    ) -> PeriodicGrid {
        let width = (k.max(1) as f64 / (kernel_area_cells2(passes) * per_m2.max(1e-300))).sqrt();
        let n = if width.is_finite() && width > 0.0 {
            (side / width).round().clamp(1.0, 1e6) as usize
        } else {
            1
        };
        let n = n.clamp(sides.0.max(1), sides.1.max(sides.0).max(1));
        PeriodicGrid {
            n,
            cell: side / n as f64,
            lo: [center[0] - side / 2.0, center[1] - side / 2.0],
        }
    }

    /// The columns [x0, x1] and rows [y0, y1] about (x, y), wrapped, and
    /// the fractions [fx, fy] of the way from x0 to x1 and y0 to y1 (the
    /// bilinear weights of the second of each); `None` for a point that is
    /// not finite.
    pub fn corners(&self, x: f64, y: f64) -> Option<([usize; 2], [usize; 2], [f64; 2])> {
        let n = self.n;
        let gx = (x - self.lo[0]) / self.cell - 0.5;
        let gy = (y - self.lo[1]) / self.cell - 0.5;
        if !(gx.is_finite() && gy.is_finite()) {
            return None;
        }
        let (x0, y0) = (gx.floor(), gy.floor());
        let (fx, fy) = (gx - x0, gy - y0);
        let wrap = |i: f64| i.rem_euclid(n as f64) as usize % n;
        let (x0, y0) = (wrap(x0), wrap(y0));
        Some(([x0, (x0 + 1) % n], [y0, (y0 + 1) % n], [fx, fy]))
    }

    /// The four cells around (x, y) and their bilinear weights (summing to
    /// 1), wrapped; `None` for a point that is not finite.
    pub fn tent(&self, x: f64, y: f64) -> Option<([usize; 4], [f64; 4])> {
        let n = self.n;
        let ([x0, x1], [y0, y1], [fx, fy]) = self.corners(x, y)?;
        let c = |x: usize, y: usize| y * n + x;
        Some((
            [c(x0, y0), c(x1, y0), c(x0, y1), c(x1, y1)],
            [
                (1.0 - fx) * (1.0 - fy),
                fx * (1.0 - fy),
                (1.0 - fx) * fy,
                fx * fy,
            ],
        ))
    }

    /// The kernel's effective width, m: the side of the square that holds
    /// as many samples as the kernel does.
    pub fn kernel_width_m(&self, passes: usize) -> f64 {
        kernel_area_cells2(passes).sqrt() * self.cell
    }
}

/// The effective area (1/∫K²) of the kernel, in cells²: the sample's
/// deposit (a tent one cell wide per axis, variance 1/6), the binomial
/// passes (1/2 each) and the lookup's interpolation (1/6), taken as a
/// Gaussian of their summed variance σ²: 4πσ².
pub fn kernel_area_cells2(passes: usize) -> f64 {
    let var = 1.0 / 3.0 + passes as f64 / 2.0;
    4.0 * std::f64::consts::PI * var
}

/// `passes` binomial [1 2 1]/4 passes along each axis of an n × n periodic
/// grid of `ch` interleaved channels.
pub fn blur(v: &mut [f64], n: usize, ch: usize, passes: usize) {
    let mut line = vec![0.0; n * ch];
    for _ in 0..passes {
        for axis in 0..2 {
            for r in 0..n {
                let at = |i: usize| if axis == 0 { r * n + i } else { i * n + r };
                for i in 0..n {
                    let (a, b, c) = (at((i + n - 1) % n), at(i), at((i + 1) % n));
                    for k in 0..ch {
                        line[i * ch + k] =
                            0.25 * v[a * ch + k] + 0.5 * v[b * ch + k] + 0.25 * v[c * ch + k];
                    }
                }
                for i in 0..n {
                    let b = at(i);
                    v[b * ch..(b + 1) * ch].copy_from_slice(&line[i * ch..(i + 1) * ch]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_keeps_the_total() {
        let n = 7;
        let mut v: Vec<f64> = (0..n * n * 2).map(|i| (i % 5) as f64).collect();
        let before: f64 = v.iter().sum();
        blur(&mut v, n, 2, 3);
        assert!((v.iter().sum::<f64>() - before).abs() < 1e-9);
    }

    #[test]
    fn tents_sum_to_one_and_wrap() {
        let g = PeriodicGrid {
            n: 4,
            cell: 2.5,
            lo: [-5.0, -5.0],
        };
        for (x, y) in [(0.1, 0.2), (-4.9, 4.9), (17.0, -33.0)] {
            let (c, w) = g.tent(x, y).unwrap();
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(c.iter().all(|c| *c < 16));
        }
        // One period apart: the same cells and weights.
        let (a, b) = (g.tent(1.3, -2.2).unwrap(), g.tent(11.3, 7.8).unwrap());
        assert_eq!(a.0, b.0);
        assert!(a.1.iter().zip(&b.1).all(|(p, q)| (p - q).abs() < 1e-12));
        // At a cell's centre, all of it.
        let (c, w) = g.tent(-5.0 + 1.25, -5.0 + 3.75).unwrap();
        assert_eq!((c[0], w[0]), (4, 1.0));
        assert!(g.tent(f64::NAN, 0.0).is_none());
    }

    #[test]
    fn a_kernel_holds_k_samples() {
        let g = PeriodicGrid::for_kernel([0.0, 0.0], 100.0, 400, 4.0, 2, (1, 256));
        let held = kernel_area_cells2(2) * g.cell * g.cell * 4.0;
        assert!((held / 400.0 - 1.0).abs() < 0.2, "{held}");
        assert_eq!(g.n, (100.0 / g.cell).round() as usize);
        let one = PeriodicGrid::for_kernel([0.0, 0.0], 10.0, 10_000, 1.0, 2, (1, 256));
        assert_eq!(one.n, 1);
    }
}
