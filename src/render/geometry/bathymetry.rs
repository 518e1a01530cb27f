//! The sea floor as a height field: depth D(x, y) bilinear between the grid's
//! cell centres (ir::Bathymetry), water wherever depth < D.
//!
//! Ray intersection steps along the ray in half-cell strides, only over the
//! part of the ray whose depth lies within the grid's [min, max] depth, and
//! bisects the first stride at whose end the ray is below the floor. Half a
//! cell is short enough that a bilinear patch (quadratic along any line)
//! cannot be entered and left within one stride except by a grazing ray that
//! clips a crest, whose miss changes nothing measurable.

use crate::scene::ir::Bathymetry;
use glam::DVec3;

/// A bathymetry grid prepared for intersection.
#[derive(Clone, Debug)]
pub struct Floor {
    grid: Bathymetry,
    min_depth: f64,
    max_depth: f64,
    /// Stride along the horizontal, m.
    stride: f64,
}

impl Floor {
    /// Prepares a grid (validated by the compiler: finite, positive depths).
    pub fn new(grid: &Bathymetry) -> Floor {
        let (lo, hi) = grid
            .depths_m
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), d| (a.min(*d), b.max(*d)));
        Floor {
            stride: 0.5 * grid.cell_m[0].min(grid.cell_m[1]),
            grid: grid.clone(),
            min_depth: lo,
            max_depth: hi,
        }
    }

    /// The shallowest and deepest points, m.
    pub fn depth_range(&self) -> (f64, f64) {
        (self.min_depth, self.max_depth)
    }

    /// Floor depth at scene (x, y), m.
    pub fn depth_at(&self, x: f64, y: f64) -> f64 {
        self.grid.depth_at(x, y)
    }

    /// Unit normal of the floor at (x, y), pointing up into the water.
    pub fn normal_at(&self, x: f64, y: f64) -> DVec3 {
        let g = &self.grid;
        let [nx, ny] = g.size;
        // Cell index, position in the cell, and whether (x, y) is inside the
        // grid's span of centres along that axis (beyond it the edge values
        // continue, so the slope is zero).
        let cell = |c: f64, o: f64, h: f64, n: usize| {
            let f = (c - o) / h;
            let inside = n > 1 && f >= 0.0 && f <= (n - 1) as f64;
            let f = f.clamp(0.0, (n - 1) as f64);
            let i = (f as usize).min(n.saturating_sub(2));
            (i, f - i as f64, inside)
        };
        let (i, u, in_x) = cell(x, g.origin_m[0], g.cell_m[0], nx);
        let (j, v, in_y) = cell(y, g.origin_m[1], g.cell_m[1], ny);
        let at = |i: usize, j: usize| g.depths_m[j.min(ny - 1) * nx + i.min(nx - 1)];
        let dddx = if in_x {
            ((1.0 - v) * (at(i + 1, j) - at(i, j)) + v * (at(i + 1, j + 1) - at(i, j + 1)))
                / g.cell_m[0]
        } else {
            0.0
        };
        let dddy = if in_y {
            ((1.0 - u) * (at(i, j + 1) - at(i, j)) + u * (at(i + 1, j + 1) - at(i + 1, j)))
                / g.cell_m[1]
        } else {
            0.0
        };
        // Water is where z + D(x, y) > 0; the gradient of that points into it.
        DVec3::new(dddx, dddy, 1.0).normalize()
    }

    /// Signed distance-like test: depth of the point below the floor (> 0 in
    /// the sand, < 0 in the water), m.
    fn below(&self, p: DVec3) -> f64 {
        -p.z - self.depth_at(p.x, p.y)
    }

    /// The first point where the ray `origin + t·dir` (unit `dir`, origin in
    /// the water) meets the floor with 0 < t ≤ t_max: (t, upward normal).
    pub fn intersect(&self, origin: DVec3, dir: DVec3, t_max: f64) -> Option<(f64, DVec3)> {
        // Clip to the depths the floor occupies: depth(t) = −origin.z − t·dir.z.
        let d0 = -origin.z;
        let rate = -dir.z;
        let (mut t0, mut t1) = (0.0f64, t_max);
        if rate.abs() < 1e-15 {
            if d0 < self.min_depth {
                return None;
            }
        } else {
            let ta = (self.min_depth - d0) / rate;
            let tb = (self.max_depth - d0) / rate;
            let (lo, hi) = if ta < tb { (ta, tb) } else { (tb, ta) };
            t0 = t0.max(lo);
            t1 = t1.min(hi);
        }
        if !(t1 >= t0) || !t1.is_finite() {
            return None;
        }
        let horiz = (dir.x * dir.x + dir.y * dir.y).sqrt();
        let dt = if horiz > 1e-12 {
            self.stride / horiz
        } else {
            f64::INFINITY
        };
        if self.below(origin + dir * t0) >= 0.0 {
            // Starts (or enters the floor's depth range) in the sand.
            return (t0 > 0.0).then(|| {
                (
                    t0,
                    self.normal_at(origin.x + dir.x * t0, origin.y + dir.y * t0),
                )
            });
        }
        let mut a = t0;
        while a < t1 {
            let b = (a + dt).min(t1);
            if self.below(origin + dir * b) >= 0.0 {
                return Some(self.refine(origin, dir, a, b));
            }
            a = b;
        }
        None
    }

    /// Bisects [a, b] (water at a, sand at b) to the crossing.
    fn refine(&self, origin: DVec3, dir: DVec3, mut a: f64, mut b: f64) -> (f64, DVec3) {
        for _ in 0..60 {
            if b - a <= 1e-10 * b.max(1.0) {
                break;
            }
            let m = 0.5 * (a + b);
            if self.below(origin + dir * m) >= 0.0 {
                b = m;
            } else {
                a = m;
            }
        }
        let p = origin + dir * a;
        (a, self.normal_at(p.x, p.y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plane sloping in x: D = 2 + 0.5·x over x in [0, 20] (cell 1 m).
    fn ramp() -> Floor {
        let (nx, ny) = (21, 3);
        let depths = (0..ny)
            .flat_map(|_| (0..nx).map(|i| 2.0 + 0.5 * i as f64))
            .collect();
        Floor::new(&Bathymetry {
            file: "ramp".into(),
            origin_m: [0.0, 0.0],
            cell_m: [1.0, 1.0],
            size: [nx, ny],
            depths_m: depths,
        })
    }

    #[test]
    fn vertical_and_oblique_rays_hit_the_sloping_plane_exactly() {
        let f = ramp();
        let (t, n) = f
            .intersect(DVec3::new(4.0, 1.0, -1.0), -DVec3::Z, 100.0)
            .unwrap();
        assert!((t - 3.0).abs() < 1e-8, "{t}");
        let want = DVec3::new(0.5, 0.0, 1.0).normalize();
        assert!((n - want).length() < 1e-12, "{n}");
        // Oblique: from (0, 1, 0) along (1, 0, -1)/√2; depth s/√2 meets
        // D = 2 + 0.5 s/√2 at s/√2 = 4.
        let d = DVec3::new(1.0, 0.0, -1.0).normalize();
        let (t, _) = f.intersect(DVec3::new(0.0, 1.0, 0.0), d, 100.0).unwrap();
        assert!((t - 4.0 * 2f64.sqrt()).abs() < 1e-8, "{t}");
        // Too short, upward, and horizontal above the shallowest point: no hit.
        assert!(
            f.intersect(DVec3::new(4.0, 1.0, -1.0), -DVec3::Z, 2.9)
                .is_none()
        );
        assert!(
            f.intersect(DVec3::new(4.0, 1.0, -1.0), DVec3::Z, 100.0)
                .is_none()
        );
        assert!(
            f.intersect(DVec3::new(4.0, 1.0, -1.0), DVec3::X, 100.0)
                .is_none()
        );
        // Horizontal at 5 m depth from x = 10 (7 m deep) up the slope to x = 6.
        let (t, _) = f
            .intersect(DVec3::new(10.0, 1.0, -5.0), -DVec3::X, 100.0)
            .unwrap();
        assert!((t - 4.0).abs() < 1e-8, "{t}");
    }

    #[test]
    fn random_rays_agree_with_dense_sampling() {
        // A bumpy grid: every hit is on the floor, and no sample before it is
        // below the floor (checked on a 1 mm raster along the ray).
        let (nx, ny) = (12, 12);
        let depths: Vec<f64> = (0..nx * ny)
            .map(|k| 3.0 + 2.0 * ((k % nx) as f64 * 0.9).sin() * ((k / nx) as f64 * 0.7).cos())
            .map(|d: f64| d.max(0.5))
            .collect();
        let f = Floor::new(&Bathymetry {
            file: "bumps".into(),
            origin_m: [0.0, 0.0],
            cell_m: [1.0, 1.0],
            size: [nx, ny],
            depths_m: depths,
        });
        let mut rng = crate::render::rng::Rng::new(3, 0);
        let mut hits = 0;
        for _ in 0..300 {
            let o = DVec3::new(rng.next_f64() * 11.0, rng.next_f64() * 11.0, -0.2);
            let d = DVec3::new(
                rng.next_f64() - 0.5,
                rng.next_f64() - 0.5,
                -rng.next_f64() * 0.6,
            )
            .normalize();
            if let Some((t, n)) = f.intersect(o, d, 30.0) {
                hits += 1;
                let p = o + d * t;
                assert!((-p.z - f.depth_at(p.x, p.y)).abs() < 1e-6);
                assert!(n.z > 0.0 && (n.length() - 1.0).abs() < 1e-12);
                let mut s = 0.0;
                while s < t - 0.01 {
                    assert!(
                        f.below(o + d * s) < 1e-9,
                        "missed an earlier crossing at {s} < {t}"
                    );
                    s += 0.001;
                }
            }
        }
        assert!(hits > 200, "{hits}");
    }
}
