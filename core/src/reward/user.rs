//! Simulated users for experiments and tests (thesis section 6.1: a hidden `w_true` answers
//! the queries; the B-Pref "scripted teacher" zoo of Lee et al. 2021).
//!
//! A user has hidden weights `w_true` and answers a query `ψ = Φ(τ_A) − Φ(τ_B)` from the
//! utility difference `u = w_true·ψ`:
//! 1. "equal" teacher: if `|u| < equal_threshold` the answer is "about equal";
//! 2. otherwise noisy-rational: τ_A with probability `σ(β·u)` (eq. 5.7 with the true weights),
//!    or the deterministic sign of `u` (`u ≥ 0` ⇒ τ_A) if `deterministic`;
//! 3. "mistake" teacher: the answer is flipped with probability `mistake_rate`.
//!
//! With per-step features ([`SimulatedUser::answer_steps`]) the "myopic" teacher discounts
//! early steps: `u = Σ_t γ^{T−1−t} w_true·(φ_A(t) − φ_B(t))`.
//!
//! The "skip" teacher (B-Pref `teacher_thres_skip`) needs both trajectories' returns
//! `R_A = w_true·Φ_A`, `R_B = w_true·Φ_B`: it says "can't tell" (no answer, no evidence) when
//! both are at most `skip_threshold`, i.e. `max(R_A, R_B) ≤ threshold`
//! ([`SimulatedUser::skips`], [`SimulatedUser::respond`]). B-Pref sets the threshold relative
//! to the average segment return; here it is in return units (feature·weight).
//!
//! The zoo of B-Pref in these terms: *oracle* [`UserConfig::oracle`]; *stochastic* (noisy,
//! Bradley–Terry with β) [`UserConfig::noisy`]; *mistake* `mistake_rate = ε`; *skip*
//! `skip_threshold`; *equal* `equal_threshold`; *myopic* `myopic_gamma`.
//!
//! Every answer draws exactly two uniforms, so the stream stays aligned.

use super::answer::Answer;
use super::{check_beta, check_psi, MAX_DIM};
use crate::math::kernel::dot;
use crate::math::special::sigmoid;
use crate::rng::{Rng, StreamId};
use crate::{Error, Result};
use core::mem::size_of;

/// Behaviour of a [`SimulatedUser`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UserConfig {
    /// Rationality `β` of the noisy-rational answer (`0 < β ≤ MAX_BETA`; ignored if
    /// `deterministic`).
    pub beta: f32,
    /// Answer the sign of `u` instead of sampling.
    pub deterministic: bool,
    /// Probability of flipping the answer, `[0, 1]` (B-Pref "mistake", ε = 0.1 there).
    pub mistake_rate: f32,
    /// "About equal" below this `|u|` (feature·weight units), `≥ 0`; 0 = never.
    pub equal_threshold: f32,
    /// Myopic discount `γ ∈ (0, 1]` of [`SimulatedUser::answer_steps`] (B-Pref 0.9); 1 = none.
    pub myopic_gamma: f32,
    /// "Can't tell" when both returns are at most this (return units, finite, or `−∞` =
    /// never, the default; B-Pref skip teacher, [`SimulatedUser::respond`]).
    pub skip_threshold: f32,
}

impl UserConfig {
    /// The thesis' user: noisy-rational with `β`, no mistakes, strict answers, no discount.
    pub const fn noisy(beta: f32) -> Self {
        UserConfig {
            beta,
            deterministic: false,
            mistake_rate: 0.0,
            equal_threshold: 0.0,
            myopic_gamma: 1.0,
            skip_threshold: f32::NEG_INFINITY,
        }
    }

    /// A perfect user: the sign of `w_true·ψ`.
    pub const fn oracle() -> Self {
        UserConfig {
            beta: 1.0,
            deterministic: true,
            mistake_rate: 0.0,
            equal_threshold: 0.0,
            myopic_gamma: 1.0,
            skip_threshold: f32::NEG_INFINITY,
        }
    }

    /// Checks the documented ranges.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for any value out of range (NaN included).
    pub fn validate(&self) -> Result<()> {
        check_beta(self.beta)?;
        let ok = (0.0..=1.0).contains(&self.mistake_rate)
            && self.equal_threshold >= 0.0
            && self.equal_threshold.is_finite()
            && self.myopic_gamma > 0.0
            && self.myopic_gamma <= 1.0
            && (self.skip_threshold.is_finite() || self.skip_threshold == f32::NEG_INFINITY);
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }
}

/// A simulated user with hidden weights `w_true` (see the module documentation).
///
/// Laid out without padding bytes (the dimension a `u32`, the behaviour a [`Behaviour`]), so
/// equal users are byte-equal in caller memory (issue 14, item 4; checked at compile time).
#[derive(Clone, Debug, PartialEq)]
pub struct SimulatedUser {
    w: [f32; MAX_DIM],
    dim: u32,
    cfg: Behaviour,
    rng: Rng,
}

/// A [`UserConfig`] as a user keeps it: the same fields, with the three bytes after the flag
/// that would otherwise be padding made explicit (always zero).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Behaviour {
    beta: f32,
    mistake_rate: f32,
    equal_threshold: f32,
    myopic_gamma: f32,
    skip_threshold: f32,
    deterministic: bool,
    pad: [u8; 3],
}

impl From<UserConfig> for Behaviour {
    fn from(c: UserConfig) -> Behaviour {
        Behaviour {
            beta: c.beta,
            mistake_rate: c.mistake_rate,
            equal_threshold: c.equal_threshold,
            myopic_gamma: c.myopic_gamma,
            skip_threshold: c.skip_threshold,
            deterministic: c.deterministic,
            pad: [0; 3],
        }
    }
}

// No padding byte: each size is the sum of its fields' sizes.
const _: () = assert!(
    size_of::<Behaviour>() == 5 * size_of::<f32>() + size_of::<bool>() + size_of::<[u8; 3]>()
);
const _: () = assert!(
    size_of::<SimulatedUser>()
        == size_of::<[f32; MAX_DIM]>()
            + size_of::<u32>()
            + size_of::<Behaviour>()
            + size_of::<Rng>()
);

impl SimulatedUser {
    /// A user with weights `w_true` (any non-zero finite vector of length `1..=MAX_DIM`),
    /// behaviour `cfg`, answering from stream `USER` of `seed`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] (bad config, length out of range, zero `w_true`),
    /// [`Error::NonFinite`] (NaN/±∞ in `w_true`).
    pub fn new(w_true: &[f32], cfg: UserConfig, seed: u64) -> Result<Self> {
        cfg.validate()?;
        let d = w_true.len();
        if d == 0 || d > MAX_DIM {
            return Err(Error::InvalidArgument);
        }
        crate::error::ensure_finite(w_true)?;
        if w_true.iter().all(|&v| v == 0.0) {
            return Err(Error::InvalidArgument);
        }
        let mut w = [0.0f32; MAX_DIM];
        for (x, &y) in w.iter_mut().zip(w_true) {
            *x = y;
        }
        Ok(SimulatedUser {
            w,
            // d ≤ MAX_DIM (checked above).
            dim: d as u32,
            cfg: Behaviour::from(cfg),
            rng: Rng::stream(seed, StreamId::USER),
        })
    }

    /// The hidden weights.
    pub fn w_true(&self) -> &[f32] {
        self.w.get(..self.dim()).unwrap_or(&[])
    }

    /// The behaviour.
    pub fn config(&self) -> UserConfig {
        let b = &self.cfg;
        UserConfig {
            beta: b.beta,
            deterministic: b.deterministic,
            mistake_rate: b.mistake_rate,
            equal_threshold: b.equal_threshold,
            myopic_gamma: b.myopic_gamma,
            skip_threshold: b.skip_threshold,
        }
    }

    /// Length of `w_true`.
    fn dim(&self) -> usize {
        self.dim as usize
    }

    /// Probability that the next answer to `ψ` is "τ_A" (before nothing is drawn), including
    /// mistakes; 0 in the "about equal" zone.
    ///
    /// # Errors
    /// As [`check_psi`] (zero allowed).
    pub fn probability_prefer_a(&self, psi: &[f32]) -> Result<f32> {
        check_psi(psi, self.dim(), true)?;
        Ok(self.p_a(dot(self.w_true(), psi)))
    }

    fn p_a(&self, u: f32) -> f32 {
        if self.cfg.equal_threshold > 0.0 && u.abs() < self.cfg.equal_threshold {
            return 0.0;
        }
        let p = if self.cfg.deterministic {
            if u >= 0.0 {
                1.0
            } else {
                0.0
            }
        } else {
            sigmoid(self.cfg.beta * u)
        };
        let e = self.cfg.mistake_rate;
        p * (1.0 - e) + (1.0 - p) * e
    }

    fn decide(&mut self, u: f32) -> Answer {
        let x = self.rng.uniform();
        let y = self.rng.uniform();
        if self.cfg.equal_threshold > 0.0 && u.abs() < self.cfg.equal_threshold {
            return Answer::AboutEqual;
        }
        let a = if self.cfg.deterministic {
            if u >= 0.0 {
                Answer::PreferA
            } else {
                Answer::PreferB
            }
        } else if x < sigmoid(self.cfg.beta * u) {
            Answer::PreferA
        } else {
            Answer::PreferB
        };
        if y < self.cfg.mistake_rate {
            a.flipped()
        } else {
            a
        }
    }

    /// Answers the query `ψ = Φ(τ_A) − Φ(τ_B)`.
    ///
    /// # Errors
    /// As [`check_psi`] (zero allowed: then `u = 0`). Nothing is drawn on error.
    pub fn answer(&mut self, psi: &[f32]) -> Result<Answer> {
        check_psi(psi, self.dim(), true)?;
        let u = dot(self.w_true(), psi);
        Ok(self.decide(u))
    }

    /// Whether the skip teacher says "can't tell" to the pair with feature totals `phi_a`,
    /// `phi_b`: `max(w_true·Φ_A, w_true·Φ_B) ≤ skip_threshold` (never with `−∞`).
    /// Draws nothing.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] (lengths), [`Error::NonFinite`] (NaN/±∞ in the features
    /// or a non-finite return).
    pub fn skips(&self, phi_a: &[f32], phi_b: &[f32]) -> Result<bool> {
        if phi_a.len() != self.dim() || phi_b.len() != self.dim() {
            return Err(Error::DimensionMismatch);
        }
        crate::error::ensure_finite(phi_a)?;
        crate::error::ensure_finite(phi_b)?;
        let (ra, rb) = (dot(self.w_true(), phi_a), dot(self.w_true(), phi_b));
        if !(ra.is_finite() && rb.is_finite()) {
            return Err(Error::NonFinite);
        }
        Ok(ra.max(rb) <= self.cfg.skip_threshold)
    }

    /// The whole teacher on a pair with feature totals `phi_a`, `phi_b`: `None` ("can't
    /// tell") if it [`SimulatedUser::skips`], else the answer to `ψ = Φ_A − Φ_B`
    /// ([`SimulatedUser::answer`]). Draws the answer's two uniforms either way (the stream
    /// stays aligned).
    ///
    /// # Errors
    /// As [`SimulatedUser::skips`] and [`check_psi`] on `ψ` (zero allowed). Nothing is drawn
    /// on error.
    pub fn respond(&mut self, phi_a: &[f32], phi_b: &[f32]) -> Result<Option<Answer>> {
        let skip = self.skips(phi_a, phi_b)?;
        let mut psi = [0.0f32; MAX_DIM];
        let psi = psi.get_mut(..self.dim()).ok_or(Error::DimensionMismatch)?;
        for ((p, &a), &b) in psi.iter_mut().zip(phi_a).zip(phi_b) {
            *p = a - b;
        }
        check_psi(psi, self.dim(), true)?;
        let a = self.decide(dot(self.w_true(), psi));
        Ok(if skip { None } else { Some(a) })
    }

    /// Answers `K = out.len()` segment queries `ψ_1..ψ_K` (row-major in `psis`)
    /// independently (section 5.8: a `K`-bit answer).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `psis.len() == K·d`; as [`check_psi`] for each.
    /// Nothing is drawn or written on error.
    pub fn answer_many(&mut self, psis: &[f32], out: &mut [Answer]) -> Result<()> {
        if out.len().checked_mul(self.dim()) != Some(psis.len()) {
            return Err(Error::DimensionMismatch);
        }
        for psi in psis.chunks_exact(self.dim().max(1)) {
            check_psi(psi, self.dim(), true)?;
        }
        for (o, psi) in out.iter_mut().zip(psis.chunks_exact(self.dim().max(1))) {
            let u = dot(self.w_true(), psi);
            *o = self.decide(u);
        }
        Ok(())
    }

    /// Answers from per-step features of both trajectories (`T × d` row-major each, same
    /// `T ≥ 1`), with the myopic discount `u = Σ_t γ^{T−1−t} w_true·(φ_A(t) − φ_B(t))`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] (lengths), [`Error::InvalidArgument`] (`T = 0`),
    /// [`Error::NonFinite`]. Nothing is drawn on error.
    pub fn answer_steps(&mut self, phi_a: &[f32], phi_b: &[f32]) -> Result<Answer> {
        let d = self.dim();
        if phi_a.len() != phi_b.len() || phi_a.len() % d.max(1) != 0 {
            return Err(Error::DimensionMismatch);
        }
        if phi_a.is_empty() {
            return Err(Error::InvalidArgument);
        }
        crate::error::ensure_finite(phi_a)?;
        crate::error::ensure_finite(phi_b)?;
        // Horner form in time order: u ← γ·u + w·(φ_A(t) − φ_B(t)).
        let mut u = 0.0f32;
        for (a, b) in phi_a
            .chunks_exact(d.max(1))
            .zip(phi_b.chunks_exact(d.max(1)))
        {
            u = self.cfg.myopic_gamma * u + (dot(self.w_true(), a) - dot(self.w_true(), b));
        }
        if !u.is_finite() {
            return Err(Error::NonFinite);
        }
        Ok(self.decide(u))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frequencies_match_the_model() {
        let w = [0.6f32, -0.8];
        let psi = [1.0f32, 0.5]; // u = 0.2
        for cfg in [
            UserConfig::noisy(2.0),
            UserConfig {
                mistake_rate: 0.2,
                ..UserConfig::noisy(5.0)
            },
            UserConfig {
                mistake_rate: 0.1,
                ..UserConfig::oracle()
            },
        ] {
            let mut u = SimulatedUser::new(&w, cfg, 3).unwrap();
            let want = u.probability_prefer_a(&psi).unwrap() as f64;
            let n = 40_000;
            let a = (0..n)
                .filter(|_| u.answer(&psi).unwrap() == Answer::PreferA)
                .count() as f64
                / n as f64;
            let sd = (want * (1.0 - want) / n as f64).sqrt();
            assert!((a - want).abs() < 5.0 * sd + 1e-9, "{cfg:?}: {a} vs {want}");
        }
        // Closed forms of the model.
        let u = SimulatedUser::new(&w, UserConfig::noisy(2.0), 0).unwrap();
        let p = u.probability_prefer_a(&psi).unwrap() as f64;
        assert!((p - 1.0 / (1.0 + (-0.4f64).exp())).abs() < 1e-6);
    }

    #[test]
    fn skip_teacher_follows_its_definition() {
        // R_A = w·Φ_A, R_B = w·Φ_B with w = (1, 0): skip iff max(R_A, R_B) ≤ t.
        let w = [1.0f32, 0.0];
        let cfg = UserConfig {
            skip_threshold: -1.0,
            ..UserConfig::oracle()
        };
        let mut u = SimulatedUser::new(&w, cfg, 2).unwrap();
        let mut never = SimulatedUser::new(&w, UserConfig::oracle(), 2).unwrap();
        let mut r = Rng::from_seed(8);
        for _ in 0..500 {
            let a = [r.uniform_in(-3.0, 1.0), r.uniform_in(-5.0, 5.0)];
            let b = [r.uniform_in(-3.0, 1.0), r.uniform_in(-5.0, 5.0)];
            let want_skip = a[0].max(b[0]) <= -1.0;
            assert_eq!(u.skips(&a, &b).unwrap(), want_skip);
            let got = u.respond(&a, &b).unwrap();
            let psi = [a[0] - b[0], a[1] - b[1]];
            let sign = if psi[0] >= 0.0 {
                Answer::PreferA
            } else {
                Answer::PreferB
            };
            assert_eq!(got, (!want_skip).then_some(sign));
            // The teacher without a threshold never skips and gives the same answers.
            assert_eq!(never.respond(&a, &b).unwrap(), Some(sign));
        }
        // The stream stays aligned through skips: the same draws as a user that never skips.
        assert_eq!(u.rng, never.rng);
        let before = u.clone();
        assert_eq!(
            u.respond(&[1.0], &[0.0, 0.0]),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            u.respond(&[f32::NAN, 0.0], &[0.0, 0.0]),
            Err(Error::NonFinite)
        );
        assert_eq!(u, before);
        let bad = UserConfig {
            skip_threshold: f32::INFINITY,
            ..UserConfig::oracle()
        };
        assert_eq!(bad.validate(), Err(Error::InvalidArgument));
    }

    #[test]
    fn oracle_equal_threshold_and_myopic() {
        let w = [1.0f32, 0.0];
        let mut o = SimulatedUser::new(&w, UserConfig::oracle(), 1).unwrap();
        assert_eq!(o.answer(&[0.3, 9.0]).unwrap(), Answer::PreferA);
        assert_eq!(o.answer(&[-0.3, 9.0]).unwrap(), Answer::PreferB);
        let mut e = SimulatedUser::new(
            &w,
            UserConfig {
                equal_threshold: 0.5,
                ..UserConfig::oracle()
            },
            1,
        )
        .unwrap();
        assert_eq!(e.answer(&[0.3, 0.0]).unwrap(), Answer::AboutEqual);
        assert_eq!(e.answer(&[0.7, 0.0]).unwrap(), Answer::PreferA);
        // Myopic: A better early (+1 at t=0), worse late (−0.6 at t=1).
        // γ = 1: u = 0.4 > 0 → A; γ = 0.5: u = 0.5·1 − 0.6 < 0 → B.
        let pa = [1.0f32, 0.0, 0.0, 0.0];
        let pb = [0.0f32, 0.0, 0.6, 0.0];
        assert_eq!(o.answer_steps(&pa, &pb).unwrap(), Answer::PreferA);
        let mut m = SimulatedUser::new(
            &w,
            UserConfig {
                myopic_gamma: 0.5,
                ..UserConfig::oracle()
            },
            1,
        )
        .unwrap();
        assert_eq!(m.answer_steps(&pa, &pb).unwrap(), Answer::PreferB);
        // Bad input leaves the stream untouched.
        let before = m.clone();
        assert_eq!(m.answer(&[f32::NAN, 0.0]), Err(Error::NonFinite));
        assert_eq!(m.answer(&[1.0]), Err(Error::DimensionMismatch));
        assert_eq!(m.answer_steps(&pa, &pb[..2]), Err(Error::DimensionMismatch));
        assert_eq!(m, before);
        assert_eq!(
            SimulatedUser::new(&[0.0, 0.0], UserConfig::oracle(), 0),
            Err(Error::InvalidArgument)
        );
        assert!(SimulatedUser::new(
            &w,
            UserConfig {
                mistake_rate: 1.5,
                ..UserConfig::oracle()
            },
            0
        )
        .is_err());
    }
}
