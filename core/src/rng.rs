//! Seeded random streams.
//!
//! All randomness in the core comes from [`Rng`], a xoshiro128++ generator (32-bit words, fast
//! on Cortex-M, bit-identical on every target). One `u64` seed is split into named,
//! independent streams ([`StreamId`]): stream `k` is the seed's generator advanced by `k`
//! jumps of 2⁶⁴ steps, so two streams never overlap within 2⁶⁴ draws. Each purpose (prior
//! samples, MCMC proposals, resampling, simulated users, …) draws from its own stream, so
//! changing how many numbers one purpose consumes never shifts another's.
//!
//! Samplers, all in single precision (no `f64`, no trigonometry on the hot path; the same
//! bits on x86-64, Cortex-M4F and Cortex-M3): uniform `[0, 1)` with 24 random bits, uniform
//! on `(−1, 1)` with 24, standard normal by Marsaglia's polar method with the core's own `f32`
//! logarithm (bounded: at most [`POLAR_TRIES`] pairs, then one Box–Muller draw), uniform in
//! the unit ball (direction from normals, radius `u^{1/d}`), and integers below `n` by a
//! widening multiply.

use crate::math::{log::log, trig::cos};
use crate::{Error, Result};
use libm::{powf, sqrtf};
use rand_xoshiro::rand_core::{Rng as _, SeedableRng};
use rand_xoshiro::Xoshiro128PlusPlus;

/// Largest stream index: bounds the cost of [`Rng::stream`] to 255 jumps.
pub const MAX_STREAM: u32 = 255;

/// Candidate pairs the polar method draws before it falls back to one Box–Muller draw: all
/// `POLAR_TRIES` fall outside the unit disc with probability `(1 − π/4)^16 ≈ 2·10⁻¹¹`.
pub const POLAR_TRIES: usize = 16;

/// The name of an independent random stream derived from one seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct StreamId(pub u32);

impl StreamId {
    /// Samples of the prior over reward weights.
    pub const PRIOR: StreamId = StreamId(0);
    /// Metropolis proposals and acceptance draws.
    pub const MCMC: StreamId = StreamId(1);
    /// Systematic resampling offsets.
    pub const RESAMPLE: StreamId = StreamId(2);
    /// Simulated users' noisy answers.
    pub const USER: StreamId = StreamId(3);
    /// Simulator start states and NPC variation.
    pub const SIM: StreamId = StreamId(4);
    /// Noise injected into scripted experts' actions.
    pub const EXPERT: StreamId = StreamId(5);
    /// Query synthesis: random starts and candidate draws.
    pub const QUERY: StreamId = StreamId(6);
    /// Neural-network weight initialisation.
    pub const BNN_INIT: StreamId = StreamId(7);
    /// Mini-batch selection and dropout masks during training.
    pub const BNN_TRAIN: StreamId = StreamId(8);
    /// Fixed random numbers of particle rollouts (PEGASUS).
    pub const ROLLOUT: StreamId = StreamId(9);
    /// Random actions when collecting simulator transitions for the dynamics model.
    pub const BNN_COLLECT: StreamId = StreamId(10);
    /// Initial policy weights of the imitation loop (thesis Algorithm 3).
    pub const IMITATION: StreamId = StreamId(11);
    /// Controls of a demonstration's sampled alternatives (`query::sample_alternatives`).
    pub const ALTERNATIVES: StreamId = StreamId(12);
    /// First index free for callers' own streams.
    pub const USER_DEFINED: StreamId = StreamId(32);
}

/// A deterministic random stream (xoshiro128++).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    inner: Xoshiro128PlusPlus,
}

// No padding byte (issue 14, item 4): four 32-bit words of state.
const _: () = assert!(size_of::<Rng>() == 4 * size_of::<u32>());

impl Rng {
    /// The generator seeded from `seed` (through SplitMix64), i.e. stream 0.
    pub fn from_seed(seed: u64) -> Rng {
        Rng {
            inner: Xoshiro128PlusPlus::seed_from_u64(seed),
        }
    }

    /// Stream `id` of `seed`: stream 0 advanced by `id` jumps of 2⁶⁴ steps. Indices above
    /// [`MAX_STREAM`] are reduced modulo `MAX_STREAM + 1` so the cost stays bounded.
    pub fn stream(seed: u64, id: StreamId) -> Rng {
        let mut r = Rng::from_seed(seed);
        for _ in 0..(id.0 % (MAX_STREAM + 1)) {
            r.inner.jump();
        }
        r
    }

    /// The generator's state as 16 little-endian bytes (for save and restore: a generator
    /// rebuilt by [`Rng::from_state`] continues the same stream bit for bit).
    pub fn state(&self) -> [u8; 16] {
        self.inner.state()
    }

    /// The generator with state `state` (as [`Rng::state`] wrote it). The all-zero state,
    /// which no seeded generator reaches, gives the stream of `from_seed(0)`.
    pub fn from_state(state: [u8; 16]) -> Rng {
        Rng {
            inner: Xoshiro128PlusPlus::from_seed(state),
        }
    }

    /// Next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        self.inner.next_u32()
    }

    /// Uniform on `[0, 1)`, a multiple of 2⁻²⁴ (all values exactly representable in `f32`).
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Uniform on `(0, 1]`, a multiple of 2⁻²⁴: safe to take the logarithm of.
    #[inline]
    pub fn uniform_open0(&mut self) -> f32 {
        ((self.next_u32() >> 8) + 1) as f32 * (1.0 / 16_777_216.0)
    }

    /// Uniform on `[−1, 1)`, a multiple of 2⁻²³ (all values exactly representable in `f32`).
    #[inline]
    pub fn uniform_symmetric(&mut self) -> f32 {
        ((self.next_u32() >> 8) as i32 - (1 << 23)) as f32 * (1.0 / 8_388_608.0)
    }

    /// Uniform on `[lo, hi)`; returns `lo` when `hi <= lo`.
    #[inline]
    pub fn uniform_in(&mut self, lo: f32, hi: f32) -> f32 {
        let u = self.uniform();
        if hi > lo {
            lo + (hi - lo) * u
        } else {
            lo
        }
    }

    /// Integer uniform on `0..n` by a widening multiply (bias at most `n / 2³²`); 0 if `n == 0`.
    #[inline]
    pub fn below(&mut self, n: u32) -> u32 {
        ((self.next_u32() as u64 * n as u64) >> 32) as u32
    }

    /// Standard normal by Marsaglia's polar method: a point `(u, v)` uniform in the square
    /// `[−1, 1)²` (2⁻²³ grid) is kept if `0 < s = u² + v² < 1` (probability `π/4`), and then
    /// `u·√(−2 ln s / s)` is normal (one of the pair; the other is dropped so the generator
    /// state is all there is). `ln` is the core's `f32` kernel ([`crate::math::log`]); no
    /// `f64`, no trigonometry. Bounded work: after [`POLAR_TRIES`] rejected pairs (probability
    /// 2·10⁻¹¹) one Box–Muller draw `√(−2 ln u₁)·cos(2π u₂)` with the core's `f32` cosine
    /// (exact in law too, so the fallback adds no bias). `|x| ≤ 8` (the smallest `s` is
    /// 2⁻⁴⁶). Expected cost: 2.55 words of 32 bits, one `ln`, one square root, one division.
    #[inline]
    pub fn normal(&mut self) -> f32 {
        for _ in 0..POLAR_TRIES {
            let u = self.uniform_symmetric();
            let v = self.uniform_symmetric();
            let s = u * u + v * v;
            if s < 1.0 && s > 0.0 {
                return u * sqrtf(-2.0 * log(s) / s);
            }
        }
        self.box_muller()
    }

    /// The polar method's fallback: one Box–Muller draw with the core's `f32` kernels.
    fn box_muller(&mut self) -> f32 {
        let u1 = self.uniform_open0();
        let u2 = self.uniform();
        sqrtf(-2.0 * log(u1)) * cos(core::f32::consts::TAU * u2)
    }

    /// Fills `out` with independent standard normals.
    pub fn fill_normal(&mut self, out: &mut [f32]) {
        for v in out.iter_mut() {
            *v = self.normal();
        }
    }

    /// A point uniform in the closed unit ball of dimension `out.len()`: a Gaussian direction
    /// scaled to radius `u^{1/d}` (so `P(|w| ≤ r) = r^d`). This is the prior of the thesis
    /// (section 5.3: uniform over `‖w‖ ≤ 1`).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `out` is empty (nothing is drawn then).
    pub fn unit_ball(&mut self, out: &mut [f32]) -> Result<()> {
        let norm2 = self.gaussian_direction(out)?;
        let r = powf(self.uniform(), 1.0 / out.len() as f32);
        let scale = r / sqrtf(norm2);
        for v in out.iter_mut() {
            *v *= scale;
        }
        Ok(())
    }

    /// A point uniform on the unit sphere `‖w‖ = 1` of dimension `out.len()` (APReL's prior):
    /// a Gaussian vector divided by its norm (the draws of [`Rng::unit_ball`] without the
    /// radius).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `out` is empty (nothing is drawn then).
    pub fn unit_sphere(&mut self, out: &mut [f32]) -> Result<()> {
        let norm2 = self.gaussian_direction(out)?;
        let scale = 1.0 / sqrtf(norm2);
        for v in out.iter_mut() {
            *v *= scale;
        }
        Ok(())
    }

    /// Fills `out` with a Gaussian vector of positive finite squared norm (returned): at most
    /// 4 tries (a zero norm has probability ~0), then the first axis (bounded worst case).
    fn gaussian_direction(&mut self, out: &mut [f32]) -> Result<f32> {
        if out.is_empty() {
            return Err(Error::InvalidArgument);
        }
        let mut norm2 = 0.0f32;
        for _ in 0..4 {
            self.fill_normal(out);
            norm2 = crate::math::kernel::dot(out, out);
            if norm2 > 1e-30 && norm2.is_finite() {
                return Ok(norm2);
            }
        }
        if !(norm2 > 1e-30 && norm2.is_finite()) {
            out.iter_mut().for_each(|v| *v = 0.0);
            if let Some(v) = out.first_mut() {
                *v = 1.0;
            }
            norm2 = 1.0;
        }
        Ok(norm2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_bits_and_streams_differ() {
        let mut a = Rng::stream(7, StreamId::MCMC);
        let mut b = Rng::stream(7, StreamId::MCMC);
        let mut c = Rng::stream(7, StreamId::PRIOR);
        let mut equal_to_c = 0;
        for _ in 0..1000 {
            let x = a.next_u32();
            assert_eq!(x, b.next_u32());
            if x == c.next_u32() {
                equal_to_c += 1;
            }
        }
        assert!(equal_to_c < 3);
        // Stream 0 is the plain seeded generator.
        assert_eq!(Rng::stream(9, StreamId(0)), Rng::from_seed(9));
        // Indices wrap to keep the cost bounded.
        assert_eq!(Rng::stream(9, StreamId(MAX_STREAM + 1)), Rng::from_seed(9));
    }

    /// Independent reference: SplitMix64 seeding (as rand_core's `seed_from_u64`) and the
    /// xoshiro128++ step of Blackman & Vigna, written out here.
    fn reference_xoshiro128pp(seed: u64, n: usize) -> Vec<u32> {
        let mut sm = seed;
        let mut words = [0u32; 4];
        for pair in words.chunks_mut(2) {
            sm = sm.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = sm;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            pair[0] = z as u32;
            pair[1] = (z >> 32) as u32;
        }
        let mut s = words;
        (0..n)
            .map(|_| {
                let out = s[0].wrapping_add(s[3]).rotate_left(7).wrapping_add(s[0]);
                let t = s[1] << 9;
                s[2] ^= s[0];
                s[3] ^= s[1];
                s[1] ^= s[2];
                s[0] ^= s[3];
                s[2] ^= t;
                s[3] = s[3].rotate_left(11);
                out
            })
            .collect()
    }

    #[test]
    fn golden_first_draws() {
        // Pinned bit patterns: a change here changes every downstream result.
        let mut r = Rng::from_seed(42);
        let got: Vec<u32> = (0..4).map(|_| r.next_u32()).collect();
        assert_eq!(got, [0x9d9452c1, 0x6909d440, 0x6148a68f, 0x54829a5b]);
        assert_eq!(reference_xoshiro128pp(42, 64), {
            let mut r = Rng::from_seed(42);
            (0..64).map(|_| r.next_u32()).collect::<Vec<_>>()
        });
        assert_eq!(Rng::from_seed(42).normal().to_bits(), 0x3fe03245);
        assert_eq!(Rng::stream(42, StreamId::MCMC).next_u32(), 0xe18a9b6e);
    }

    #[test]
    fn uniform_range_and_moments() {
        let mut r = Rng::from_seed(1);
        let n = 200_000;
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            let v = r.uniform_open0();
            assert!(v > 0.0 && v <= 1.0);
            s += u as f64;
            s2 += (u as f64) * (u as f64);
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "var {var}");
        assert_eq!(r.uniform_in(3.0, 3.0), 3.0);
        assert_eq!(r.below(0), 0);
        for _ in 0..1000 {
            assert!(r.below(7) < 7);
        }
    }

    /// Φ(x), the exact standard normal CDF (f64 `erfc`, an independent implementation).
    fn normal_cdf(x: f64) -> f64 {
        0.5 * libm::erfc(-x / core::f64::consts::SQRT_2)
    }

    /// Checks `n` draws against N(0, 1): mean, variance, skewness and excess kurtosis each
    /// within 5 standard errors (√(1/n), √(2/n), √(6/n), √(24/n)), the Kolmogorov–Smirnov
    /// distance below the 0.1 % critical value 1.95/√n, and the tail counts beyond 2, 3 and
    /// 4 within 5 binomial standard deviations of n·2(1 − Φ(t)).
    fn check_standard_normal(mut draw: impl FnMut() -> f32, n: usize) {
        let mut xs: Vec<f64> = (0..n).map(|_| draw() as f64).collect();
        assert!(xs.iter().all(|x| x.is_finite() && x.abs() <= 8.0));
        let nf = n as f64;
        let mean = xs.iter().sum::<f64>() / nf;
        let central = |k: i32| xs.iter().map(|x| (x - mean).powi(k)).sum::<f64>() / nf;
        let var = central(2);
        let skew = central(3) / var.powf(1.5);
        let kurt = central(4) / (var * var) - 3.0;
        for (what, got, want, se) in [
            ("mean", mean, 0.0, (1.0 / nf).sqrt()),
            ("variance", var, 1.0, (2.0 / nf).sqrt()),
            ("skewness", skew, 0.0, (6.0 / nf).sqrt()),
            ("excess kurtosis", kurt, 0.0, (24.0 / nf).sqrt()),
        ] {
            assert!(
                (got - want).abs() <= 5.0 * se,
                "{what} {got} (want {want} ± 5·{se})"
            );
        }
        for t in [2.0f64, 3.0, 4.0] {
            let p = 2.0 * (1.0 - normal_cdf(t));
            let count = xs.iter().filter(|x| x.abs() > t).count() as f64;
            let sd = (nf * p * (1.0 - p)).sqrt();
            assert!(
                (count - nf * p).abs() <= 5.0 * sd,
                "|x| > {t}: {count} (want {})",
                nf * p
            );
        }
        xs.sort_by(f64::total_cmp);
        let d = xs
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let f = normal_cdf(x);
                (f - i as f64 / nf).max((i + 1) as f64 / nf - f)
            })
            .fold(0.0f64, f64::max);
        assert!(d < 1.95 / nf.sqrt(), "KS distance {d}");
    }

    #[test]
    fn normal_matches_the_standard_normal() {
        let mut r = Rng::from_seed(2);
        check_standard_normal(|| r.normal(), 1_000_000);
    }

    #[test]
    fn box_muller_fallback_matches_the_standard_normal() {
        let mut r = Rng::from_seed(5);
        check_standard_normal(|| r.box_muller(), 1_000_000);
    }

    #[test]
    fn normal_is_the_polar_transform_of_the_first_pair_inside_the_disc() {
        // Independent re-derivation of the draws from the raw words (f64 arithmetic): the
        // first pair with 0 < s < 1, then u·sqrt(-2 ln s / s), within 4 f32 ulps.
        let mut r = Rng::from_seed(11);
        let mut words = r.clone();
        for _ in 0..10_000 {
            let x = r.normal() as f64;
            let want = loop {
                let u = ((words.next_u32() >> 8) as f64 - 8_388_608.0) / 8_388_608.0;
                let v = ((words.next_u32() >> 8) as f64 - 8_388_608.0) / 8_388_608.0;
                let s = ((u * u) as f32 + (v * v) as f32) as f64;
                if s < 1.0 && s > 0.0 {
                    break u * (-2.0 * s.ln() / s).sqrt();
                }
            };
            assert!((x - want).abs() <= 4.0 * f32::EPSILON as f64 * want.abs().max(1e-30));
        }
        assert_eq!(r, words);
    }

    #[test]
    fn symmetric_uniform_range_and_moments() {
        let mut r = Rng::from_seed(4);
        let n = 200_000;
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let u = r.uniform_symmetric();
            assert!((-1.0..1.0).contains(&u) && (u * 8_388_608.0).fract() == 0.0);
            s += u as f64;
            s2 += (u as f64) * (u as f64);
        }
        let (mean, var) = (s / n as f64, s2 / n as f64);
        assert!(
            mean.abs() < 5.0 * (1.0 / (3.0 * n as f64)).sqrt(),
            "mean {mean}"
        );
        assert!((var - 1.0 / 3.0).abs() < 0.003, "var {var}");
    }

    #[test]
    fn unit_ball_radius_law_and_second_moment() {
        // P(|w| ≤ r) = r^d and E[w wᵀ] = I/(d+2).
        let d = 5;
        let n = 100_000;
        let mut r = Rng::from_seed(3);
        let mut w = [0.0f32; 5];
        let mut below_half = 0usize;
        let mut second = [[0.0f64; 5]; 5];
        for _ in 0..n {
            r.unit_ball(&mut w).unwrap();
            let norm = crate::math::kernel::dot(&w, &w).sqrt();
            assert!(norm <= 1.0 + 1e-6);
            if norm <= 0.5 {
                below_half += 1;
            }
            for i in 0..d {
                for j in 0..d {
                    second[i][j] += (w[i] * w[j]) as f64;
                }
            }
        }
        let frac = below_half as f64 / n as f64;
        assert!((frac - 0.5f64.powi(5)).abs() < 0.003, "frac {frac}");
        for i in 0..d {
            for j in 0..d {
                let m = second[i][j] / n as f64;
                let want = if i == j { 1.0 / (d as f64 + 2.0) } else { 0.0 };
                assert!((m - want).abs() < 0.004, "({i},{j}) {m}");
            }
        }
        assert_eq!(r.unit_ball(&mut []), Err(Error::InvalidArgument));
    }
}
