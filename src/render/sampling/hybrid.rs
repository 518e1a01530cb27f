//! The hybrid stratified + Latin-hypercube unit-square sampler.
//!
//! Goodenough et al. draw their unit-square samples from "a hybrid of
//! stratified and Latin-hypercube sampling", more uniform than either alone.
//! Correlated multi-jittered sampling (A. Kensler, "Correlated Multi-Jittered
//! Sampling", Pixar Technical Memo 13-01, 2013), building on multi-jittered
//! sampling (Chiu, Shirley & Wang, "Multi-jittered sampling", Graphics Gems
//! IV, 1994), is exactly that hybrid: the `N` points of a pattern are
//! stratified on an `m × n` grid (one point per coarse cell, `m·n ≥ N`) *and*
//! each 1-D projection is Latin (one point per each of the `m·n` fine strata
//! along x and along y). "Correlated" means the sub-cell offsets are shared by
//! whole rows/columns (one permutation per axis instead of one per row), which
//! lowers discrepancy further.
//!
//! Any count works, not only squares. With `m = ⌊√N⌋` columns and
//! `R = ⌊N/m⌋` full rows, the `m·R` points of the full block are a correlated
//! multi-jittered pattern on the block `[0,1) × [0, m·R/N)`, and the
//! remaining `c = N − m·R < m` points form a last row of height `c/N`, cut
//! into `c` cells and Latin along both axes within it. Every point thus owns
//! a cell of area exactly `1/N` (a true equal-area stratification), and each
//! 1-D projection is the union of two Latin sets, off by at most about two
//! points anywhere. (Kensler's own treatment of non-square counts, taking the
//! first N cells of an `m × ⌈N/m⌉` grid, leaves a partly empty last row of
//! full height: for N = 1000 that alone costs D* ≈ 0.02, more than the whole
//! discrepancy of this layout.)
//!
//! Index-addressable: sample `i` of pattern `p` is computed on its own from
//! `(i, N, p)` with hash-based permutations, so photon `i` never needs the
//! other samples and the result does not depend on threads.

use crate::render::rng::{bits_to_unit_f64, hash3, mix64};

/// Sample `i` (0-based) of the `n`-point hybrid pattern number `pattern`, a
/// point of the unit square [0, 1)².
///
/// Clamping (no panic): `n == 0` is treated as `n == 1`, and `i` is taken
/// modulo `n`, so any index returns a valid point of the pattern.
pub fn hybrid_2d(i: u32, n: u32, pattern: u64) -> [f64; 2] {
    let layout = Layout::new(n);
    let i = i % layout.n;
    let p = pattern_key(pattern);
    // Randomise which pattern slot sample i takes (Kensler's first permute):
    // the set of N points is fixed by the pattern, the order is shuffled.
    let s = permute(i, layout.n, p ^ 0x5163_3E2D);
    let jx = bits_to_unit_f64(hash3(pattern, s as u64, 0x967A_889B));
    let jy = bits_to_unit_f64(hash3(pattern, s as u64, 0x368C_C8B7));
    let (m, rows) = (layout.m, layout.rows);
    let [x, y] = if s < m * rows {
        let col = s % m;
        let row = s / m;
        // One permutation per axis, shared across rows / columns (the
        // "correlated" choice): coarse column and fine y offset from `col`,
        // fine x offset from `row`.
        let sx = permute(col, m, p.wrapping_mul(0x68BC_21EB) ^ 0x9E37_79B9);
        let sy = permute(row, rows, p.wrapping_mul(0x02E5_BE93) ^ 0x85EB_CA6B);
        let (mf, rf) = (m as f64, rows as f64);
        [
            (sx as f64 + (sy as f64 + jx) / rf) / mf,
            (row as f64 + (sx as f64 + jy) / mf) / rf * layout.block_height,
        ]
    } else {
        // Partial last row: cell t in x, a permuted stratum in y (Latin).
        let t = s - m * rows;
        let c = layout.n - m * rows;
        let ty = permute(t, c, p.wrapping_mul(0x2C1B_3C6D) ^ 0x297A_2D39);
        let cf = c as f64;
        [
            (t as f64 + jx) / cf,
            layout.block_height + (1.0 - layout.block_height) * (ty as f64 + jy) / cf,
        ]
    };
    // Guard against rounding up to exactly 1.0.
    [x.min(ONE_MINUS_EPS), y.min(ONE_MINUS_EPS)]
}

/// The cell layout shared by [`hybrid_2d`] and [`jittered_2d`].
#[derive(Clone, Copy, Debug)]
struct Layout {
    n: u32,
    m: u32,
    rows: u32,
    /// Height of the full `m × rows` block, `m·rows/N`.
    block_height: f64,
}

impl Layout {
    fn new(n: u32) -> Self {
        let n = n.max(1);
        let m = isqrt(n).max(1);
        let rows = n / m;
        Layout {
            n,
            m,
            rows,
            block_height: (m as f64 * rows as f64) / n as f64,
        }
    }
}

/// Largest double below 1.
const ONE_MINUS_EPS: f64 = 1.0 - f64::EPSILON / 2.0;

/// The layout the hybrid pattern uses for `n` samples: `(m, R, c)` =
/// columns, full rows, points in the partial last row (`m·R + c = n`).
pub fn hybrid_grid(n: u32) -> (u32, u32, u32) {
    let l = Layout::new(n);
    (l.m, l.rows, l.n - l.m * l.rows)
}

fn pattern_key(pattern: u64) -> u32 {
    let h = mix64(pattern ^ 0xA511_E9B3_63D8_3595);
    (h ^ (h >> 32)) as u32
}

/// Integer square root (⌊√n⌋), exact for all `u32`.
fn isqrt(n: u32) -> u32 {
    let mut r = (n as f64).sqrt() as u32;
    while (r as u64) * (r as u64) > n as u64 {
        r -= 1;
    }
    while ((r + 1) as u64) * ((r + 1) as u64) <= n as u64 {
        r += 1;
    }
    r
}

/// A pseudo-random permutation of `0..len` evaluated pointwise: element `i`
/// of the permutation keyed by `key` (Kensler 2013, §3: a bijective hash on
/// the next power of two, with cycle-walking to stay below `len`). Every
/// step is invertible on the low `k` bits (xor with a constant, multiply by
/// an odd constant, xor-shift right of the masked value), so the walk
/// terminates and the map is a bijection. `len == 0` returns 0.
pub fn permute(i: u32, len: u32, key: u32) -> u32 {
    if len <= 1 {
        return 0;
    }
    let mut w = len - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    let p = key;
    let mut i = i & w;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xE170_893D);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_EB3F);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | p >> 27);
        i = i.wrapping_mul(0x6935_FA69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74DC_B303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9E50_1CC3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xC860_A3DF);
        i &= w;
        i ^= i >> 5;
        if i < len {
            break;
        }
    }
    ((i as u64 + p as u64) % len as u64) as u32
}

/// Plain jittered stratified sampling on the same equal-area cells (one
/// uniform point per cell): the baseline the hybrid must beat or match.
/// Exposed for benchmarks and tests.
pub fn jittered_2d(i: u32, n: u32, pattern: u64) -> [f64; 2] {
    let l = Layout::new(n);
    let i = i % l.n;
    let jx = bits_to_unit_f64(hash3(pattern, i as u64, 1));
    let jy = bits_to_unit_f64(hash3(pattern, i as u64, 2));
    let [x, y] = if i < l.m * l.rows {
        let (col, row) = (i % l.m, i / l.m);
        [
            (col as f64 + jx) / l.m as f64,
            (row as f64 + jy) / l.rows as f64 * l.block_height,
        ]
    } else {
        let t = i - l.m * l.rows;
        let c = (l.n - l.m * l.rows) as f64;
        [
            (t as f64 + jx) / c,
            l.block_height + (1.0 - l.block_height) * jy,
        ]
    };
    [x.min(ONE_MINUS_EPS), y.min(ONE_MINUS_EPS)]
}

/// Mean exact star discrepancy of the three samplers over patterns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SamplerDiscrepancy {
    /// Points per pattern.
    pub n: u32,
    /// Patterns averaged.
    pub patterns: u64,
    /// Hybrid (correlated multi-jittered) sampler.
    pub hybrid: f64,
    /// Jittered stratified sampler on the same cells.
    pub jittered: f64,
    /// Independent uniform points.
    pub random: f64,
}

/// Mean star discrepancy of [`hybrid_2d`], [`jittered_2d`] and independent
/// random points over `patterns` patterns (numbered 1000, 1001, …) of `n`
/// points. O(patterns · n²): keep n ≤ a few thousand. For `shoal bench`.
pub fn compare_samplers(n: u32, patterns: u64) -> SamplerDiscrepancy {
    use crate::render::rng::Rng;
    use crate::render::sampling::discrepancy::star_discrepancy_2d;
    let n = n.max(1);
    let patterns = patterns.max(1);
    let mean = |f: &dyn Fn(u32, u64) -> [f64; 2]| {
        (0..patterns)
            .map(|s| {
                let pts: Vec<[f64; 2]> = (0..n).map(|i| f(i, 1000 + s)).collect();
                star_discrepancy_2d(&pts)
            })
            .sum::<f64>()
            / patterns as f64
    };
    SamplerDiscrepancy {
        n,
        patterns,
        hybrid: mean(&|i, s| hybrid_2d(i, n, s)),
        jittered: mean(&|i, s| jittered_2d(i, n, s)),
        random: mean(&|i, s| Rng::new(s, i as u64).next_2d()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_bijection() {
        for len in [1u32, 2, 3, 5, 16, 17, 100, 255, 256, 1000, 2047] {
            for key in [0u32, 1, 0xDEAD_BEEF, 12345] {
                let mut seen = vec![false; len as usize];
                for i in 0..len {
                    let j = permute(i, len, key);
                    assert!(j < len);
                    assert!(!seen[j as usize], "len {len} key {key}: {j} twice");
                    seen[j as usize] = true;
                }
            }
        }
    }

    #[test]
    fn stratified_and_latin() {
        for n in [1u32, 2, 3, 7, 16, 64, 99, 100, 250, 256, 1000, 1021] {
            for pattern in [0u64, 1, 99] {
                let (m, rows, c) = hybrid_grid(n);
                assert_eq!(m * rows + c, n);
                assert!(c < m);
                let h = (m * rows) as f64 / n as f64;
                let pts: Vec<[f64; 2]> = (0..n).map(|i| hybrid_2d(i, n, pattern)).collect();
                // One point per equal-area cell.
                let mut cell = vec![0u32; n as usize];
                let (mut fx, mut fy) = (
                    vec![0u32; (m * rows) as usize],
                    vec![0u32; (m * rows) as usize],
                );
                let (mut gx, mut gy) = (vec![0u32; c as usize], vec![0u32; c as usize]);
                for p in &pts {
                    assert!((0.0..1.0).contains(&p[0]) && (0.0..1.0).contains(&p[1]));
                    if p[1] < h {
                        let cx = (p[0] * m as f64) as u32;
                        let cy = (p[1] / h * rows as f64) as u32;
                        cell[(cy * m + cx) as usize] += 1;
                        // Latin within the block: m·R fine strata per axis.
                        fx[(p[0] * (m * rows) as f64) as usize] += 1;
                        fy[(p[1] / h * (m * rows) as f64) as usize] += 1;
                    } else {
                        let t = (p[0] * c as f64) as u32;
                        cell[(m * rows + t) as usize] += 1;
                        gx[t as usize] += 1;
                        gy[((p[1] - h) / (1.0 - h) * c as f64) as usize] += 1;
                    }
                }
                assert!(cell.iter().all(|&k| k == 1), "n {n}: cells {cell:?}");
                for v in [&fx, &fy, &gx, &gy] {
                    assert!(v.iter().all(|&k| k == 1), "n {n}: not Latin");
                }
            }
        }
    }

    #[test]
    fn clamps_degenerate_arguments() {
        let a = hybrid_2d(0, 0, 3);
        assert!((0.0..1.0).contains(&a[0]) && (0.0..1.0).contains(&a[1]));
        assert_eq!(hybrid_2d(5, 4, 3), hybrid_2d(1, 4, 3));
        let _ = hybrid_2d(u32::MAX, u32::MAX, u64::MAX);
    }

    #[test]
    fn hybrid_beats_random_and_matches_jittered() {
        for n in [16u32, 64, 100, 256, 1000, 997] {
            let d = compare_samplers(n, 8);
            let (hybrid, jitter, random) = (d.hybrid, d.jittered, d.random);
            eprintln!("n={n}: D* hybrid {hybrid:.5} jittered {jitter:.5} random {random:.5}");
            assert!(
                hybrid < 0.6 * random,
                "n {n}: hybrid {hybrid} random {random}"
            );
            // "At least as low as jittered, within noise": allow 5 %.
            assert!(
                hybrid <= 1.05 * jitter,
                "n {n}: hybrid {hybrid} jittered {jitter}"
            );
        }
    }
}
