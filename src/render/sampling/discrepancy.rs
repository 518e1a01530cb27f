//! Exact 2-D star discrepancy, the yardstick for unit-square samplers.
//!
//! Why exact: the claim "the hybrid sampler is more uniform than jittered or
//! random sampling" is only testable with a measure that is not itself noisy.
//! The star discrepancy
//! `D*(P) = sup_{x,y ∈ \[0, 1\]} | #{p ∈ P : p ∈ [0,x)×[0,y)} / N − x·y |`
//! attains its supremum on the grid of point coordinates (plus 1), using open
//! boxes for the "too few points" side and closed boxes for the "too many"
//! side (Niederreiter, *Random Number Generation and Quasi-Monte Carlo
//! Methods*, SIAM 1992, §2.1; the O(N²) sweep is the classical one, e.g.
//! Bundschuh & Zhu 1993). This implementation is O(N²): fine for the
//! N ≤ ~4000 used in tests and benchmarks.

/// Exact star discrepancy of a point set in \[0, 1\]². Returns 0 for an empty
/// set; coordinates outside \[0, 1\] are clamped (documented, no panic).
pub fn star_discrepancy_2d(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    if n == 0 {
        return 0.0;
    }
    let clamp = |v: f64| if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    let mut pts: Vec<[f64; 2]> = points.iter().map(|p| [clamp(p[0]), clamp(p[1])]).collect();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]));
    // Candidate y values: every point's y, and 1.
    let mut ys: Vec<f64> = pts.iter().map(|p| p[1]).collect();
    ys.push(1.0);
    ys.sort_by(|a, b| a.total_cmp(b));
    ys.dedup();

    let inv_n = 1.0 / n as f64;
    let mut best = 0.0f64;
    // `open_ys`: sorted y values of points with x strictly below the current x.
    let mut open_ys: Vec<f64> = Vec::with_capacity(n);
    let mut k = 0;
    // Candidate x values: distinct point x's, then 1.
    let mut xs: Vec<f64> = pts.iter().map(|p| p[0]).collect();
    xs.push(1.0);
    xs.dedup();
    for &x in &xs {
        // Points with px < x are in open_ys already. Closed set adds px == x.
        let mut closed_ys = open_ys.clone();
        let mut j = k;
        while j < n && pts[j][0] <= x {
            let pos = closed_ys.partition_point(|&v| v < pts[j][1]);
            closed_ys.insert(pos, pts[j][1]);
            j += 1;
        }
        // Sweep the candidate ys with two pointers.
        let (mut io, mut ic) = (0usize, 0usize);
        for &y in &ys {
            while io < open_ys.len() && open_ys[io] < y {
                io += 1;
            }
            while ic < closed_ys.len() && closed_ys[ic] <= y {
                ic += 1;
            }
            let area = x * y;
            best = best.max(area - io as f64 * inv_n);
            best = best.max(ic as f64 * inv_n - area);
        }
        open_ys = closed_ys;
        k = j;
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_point_closed_form() {
        // One point at (a, b): D* = max(1 − (1−a)(1−b)… ) — by hand:
        // open boxes give sup x·y with the point excluded: max(a·1, 1·b, ...)
        // → max(a, b) (box [0,a)×[0,1) or [0,1)×[0,b)); closed boxes give
        // 1 − a·b. So D* = max(a, b, 1 − a·b).
        for (a, b) in [(0.5, 0.5), (0.2, 0.9), (0.9, 0.1), (0.0, 0.0)] {
            let d = star_discrepancy_2d(&[[a, b]]);
            let expect = f64::max(f64::max(a, b), 1.0 - a * b);
            assert!((d - expect).abs() < 1e-12, "({a},{b}): {d} vs {expect}");
        }
    }

    #[test]
    fn matches_brute_force_on_fine_grid() {
        // Independent check: evaluate the local discrepancy on a fine grid of
        // boxes (a lower bound that converges to D* from below), and on the
        // point-coordinate grid by brute-force counting.
        let pts: Vec<[f64; 2]> = (0..37)
            .map(|i| {
                let u = crate::render::rng::hash3(4, i, 0);
                let v = crate::render::rng::hash3(4, i, 1);
                [
                    crate::render::rng::bits_to_unit_f64(u),
                    crate::render::rng::bits_to_unit_f64(v),
                ]
            })
            .collect();
        let d = star_discrepancy_2d(&pts);
        let mut cand_x: Vec<f64> = pts.iter().map(|p| p[0]).collect();
        cand_x.push(1.0);
        let mut cand_y: Vec<f64> = pts.iter().map(|p| p[1]).collect();
        cand_y.push(1.0);
        let n = pts.len() as f64;
        let mut brute = 0.0f64;
        for &x in &cand_x {
            for &y in &cand_y {
                let open = pts.iter().filter(|p| p[0] < x && p[1] < y).count() as f64;
                let closed = pts.iter().filter(|p| p[0] <= x && p[1] <= y).count() as f64;
                brute = brute.max(x * y - open / n).max(closed / n - x * y);
            }
        }
        assert!((d - brute).abs() < 1e-12, "{d} vs {brute}");
        let mut grid = 0.0f64;
        for i in 0..=400 {
            for j in 0..=400 {
                let (x, y) = (i as f64 / 400.0, j as f64 / 400.0);
                let c = pts.iter().filter(|p| p[0] < x && p[1] < y).count() as f64;
                grid = grid.max((c / n - x * y).abs());
            }
        }
        assert!(
            grid <= d + 1e-12 && grid > d - 0.01,
            "grid {grid} exact {d}"
        );
    }
}
