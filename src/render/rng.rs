//! Counter-based random streams.
//!
//! Why counter-based: a renderer that shoots photon `i` on whichever thread
//! happens to be free must still give bit-identical output for a given seed,
//! whatever the thread count or the scheduling. A sequential generator shared
//! between work items cannot give that; seeding one generator per item is
//! fiddly and costs a warm-up. Here every random number is a pure function
//! `hash(seed, stream, counter)`: a work item (photon index, pixel index, ...)
//! owns its stream, and its `n`-th draw is the same no matter who draws it or
//! when. [`Rng`] is only a cursor over that function.
//!
//! The hash: the stream key is derived from `(seed, stream)` by two rounds of
//! the SplitMix64 finaliser (Steele, Lea & Flood 2014, "Fast splittable
//! pseudorandom number generators", OOPSLA; constants of Stafford's "Mix13"),
//! and each output mixes the counter with two independent 64-bit keys
//! (`mix(mix(counter ^ k_a) + k_b)`). Unlike plain SplitMix64 (output =
//! `mix(key + counter·γ)`), two streams are then not shifted copies of one
//! sequence, so long streams with nearby keys cannot overlap. It is a
//! statistical hash, not a cryptographic one; the tests check uniformity and
//! stream independence.

/// The 64-bit golden-ratio increment (2^64 / φ, odd) used by SplitMix64.
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64 finaliser ("Mix13" constants): a bijection on `u64` with full
/// avalanche, so neighbouring inputs give unrelated outputs.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of `(seed, stream, counter)` to 64 uniformly distributed bits.
///
/// This is the whole generator: [`Rng`] just walks `counter`. Exposed so
/// callers that need one value (e.g. a per-pixel jitter) need not build a
/// cursor.
#[inline]
pub fn hash3(seed: u64, stream: u64, counter: u64) -> u64 {
    let (ka, kb) = stream_keys(seed, stream);
    draw(ka, kb, counter)
}

#[inline]
fn stream_keys(seed: u64, stream: u64) -> (u64, u64) {
    let s = mix64(seed ^ 0x5851_F42D_4C95_7F2D);
    let ka = mix64(s ^ mix64(stream.wrapping_mul(GOLDEN_GAMMA) ^ 0x2545_F491_4F6C_DD1D));
    let kb = mix64(ka.wrapping_add(GOLDEN_GAMMA) ^ s.rotate_left(29));
    (ka, kb)
}

#[inline]
fn draw(ka: u64, kb: u64, counter: u64) -> u64 {
    mix64(mix64(counter ^ ka).wrapping_add(kb))
}

/// Converts 64 random bits to a double in [0, 1) using the top 53 bits, so
/// every representable value k·2⁻⁵³ is equally likely and 1.0 never occurs.
#[inline]
pub fn bits_to_unit_f64(bits: u64) -> f64 {
    (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A cursor over one random stream: draw `n` of stream `stream` under seed
/// `seed` is `hash3(seed, stream, n)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    ka: u64,
    kb: u64,
    counter: u64,
}

impl Rng {
    /// The stream `stream` (e.g. a photon or pixel index) of the generator
    /// seeded by `seed`, positioned at its first draw.
    pub fn new(seed: u64, stream: u64) -> Self {
        let (ka, kb) = stream_keys(seed, stream);
        Rng { ka, kb, counter: 0 }
    }

    /// Same stream, positioned at draw number `counter` (random access: draw
    /// `n` can be recomputed without the `n − 1` before it).
    pub fn with_counter(seed: u64, stream: u64, counter: u64) -> Self {
        let mut r = Self::new(seed, stream);
        r.counter = counter;
        r
    }

    /// Index of the next draw.
    pub fn counter(&self) -> u64 {
        self.counter
    }

    /// 64 uniformly distributed random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let v = draw(self.ka, self.kb, self.counter);
        self.counter = self.counter.wrapping_add(1);
        v
    }

    /// A double uniform in [0, 1) (53-bit resolution; never 1.0).
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        bits_to_unit_f64(self.next_u64())
    }

    /// Two independent uniforms in [0, 1), a unit-square sample.
    #[inline]
    pub fn next_2d(&mut self) -> [f64; 2] {
        [self.next_f64(), self.next_f64()]
    }

    /// An integer uniform in `0..n` without modulo bias (Lemire's
    /// multiply-and-reject, "Fast random integer generation in an interval",
    /// ACM TOMACS 2019). Returns 0 for `n == 0` (documented clamp, no panic).
    pub fn next_below(&mut self, n: u64) -> u64 {
        if n == 0 {
            return 0;
        }
        let threshold = n.wrapping_neg() % n;
        loop {
            let m = (self.next_u64() as u128) * (n as u128);
            if (m as u64) >= threshold {
                return (m >> 64) as u64;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// χ² statistic of counts against equal expected counts.
    fn chi2(counts: &[u64], total: u64) -> f64 {
        let e = total as f64 / counts.len() as f64;
        counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum()
    }

    #[test]
    fn uniform_chi_square_1e5() {
        // 100 bins → 99 degrees of freedom: mean 99, sd √198 ≈ 14.1. The
        // bound 160 is ≈ 4.3 sd (p ≈ 1e-5), fixed seeds so no flakiness.
        for (seed, stream) in [(1u64, 0u64), (2, 7), (0xDEAD_BEEF, 123_456_789)] {
            let mut r = Rng::new(seed, stream);
            let mut counts = [0u64; 100];
            let n = 100_000u64;
            for _ in 0..n {
                let u = r.next_f64();
                assert!((0.0..1.0).contains(&u));
                counts[(u * 100.0) as usize] += 1;
            }
            let x = chi2(&counts, n);
            assert!(x < 160.0, "chi2 {x} for seed {seed} stream {stream}");
            // Too good a fit is also a failure (lower 1e-5 tail ≈ 50).
            assert!(x > 50.0, "chi2 {x} suspiciously small");
        }
    }

    #[test]
    fn each_bit_is_balanced() {
        let mut r = Rng::new(42, 0);
        let n = 100_000;
        let mut ones = [0u32; 64];
        for _ in 0..n {
            let v = r.next_u64();
            for (b, o) in ones.iter_mut().enumerate() {
                *o += ((v >> b) & 1) as u32;
            }
        }
        // Binomial(n, 1/2): sd = √n/2 ≈ 158; allow 5 sd.
        for (b, &o) in ones.iter().enumerate() {
            assert!(
                (o as f64 - n as f64 / 2.0).abs() < 5.0 * 158.2,
                "bit {b}: {o}"
            );
        }
    }

    fn correlation(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len() as f64;
        let ma = a.iter().sum::<f64>() / n;
        let mb = b.iter().sum::<f64>() / n;
        let mut sab = 0.0;
        let mut saa = 0.0;
        let mut sbb = 0.0;
        for (x, y) in a.iter().zip(b) {
            sab += (x - ma) * (y - mb);
            saa += (x - ma).powi(2);
            sbb += (y - mb).powi(2);
        }
        sab / (saa * sbb).sqrt()
    }

    #[test]
    fn distinct_streams_are_uncorrelated() {
        // Pearson r of independent uniforms has sd 1/√n; allow 5/√n.
        let n = 100_000;
        let tol = 5.0 / (n as f64).sqrt();
        let draws = |seed, stream, skip| {
            let mut r = Rng::with_counter(seed, stream, skip);
            (0..n).map(|_| r.next_f64()).collect::<Vec<_>>()
        };
        let s0 = draws(9, 0, 0);
        for (seed, stream, skip) in [(9, 1, 0), (9, 2, 0), (9, 1, 1), (10, 0, 0), (9, 1 << 32, 0)] {
            let s = draws(seed, stream, skip);
            let c = correlation(&s0, &s);
            assert!(c.abs() < tol, "corr {c} vs ({seed},{stream},{skip})");
        }
        // Same index across many adjacent streams (photon i, draw 0): the
        // sequence over streams must itself look uniform and serially uncorrelated.
        let across: Vec<f64> = (0..n as u64).map(|s| Rng::new(3, s).next_f64()).collect();
        let c = correlation(&across[..n - 1], &across[1..]);
        assert!(c.abs() < tol, "lag-1 across streams {c}");
        let mut counts = [0u64; 100];
        for u in &across {
            counts[(u * 100.0) as usize] += 1;
        }
        assert!(chi2(&counts, n as u64) < 160.0);
    }

    #[test]
    fn random_access_matches_sequential() {
        let mut r = Rng::new(5, 77);
        let seq: Vec<u64> = (0..10).map(|_| r.next_u64()).collect();
        for (i, &v) in seq.iter().enumerate() {
            assert_eq!(hash3(5, 77, i as u64), v);
            assert_eq!(Rng::with_counter(5, 77, i as u64).next_u64(), v);
        }
    }

    #[test]
    fn next_below_is_uniform_and_in_range() {
        let mut r = Rng::new(11, 3);
        let mut counts = [0u64; 7];
        for _ in 0..70_000 {
            let v = r.next_below(7);
            counts[v as usize] += 1;
        }
        // 6 dof: p = 1e-5 at ≈ 33.
        assert!(chi2(&counts, 70_000) < 33.0);
        assert_eq!(r.next_below(0), 0);
        assert_eq!(r.next_below(1), 0);
    }
}
