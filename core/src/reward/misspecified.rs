//! A posterior that survives a misspecified user (issue 17 item 6; beyond the thesis).
//!
//! The thesis' likelihood `σ(I·β·w·ψ)` (eq. 5.7) assumes that the user compares the *summed*
//! features `Φ = Σ_t φ_t` (eq. 5.3) with a known rationality `β`. A myopic user (B-Pref's
//! teacher) compares discounted features instead, and when the model is wrong a confident
//! posterior gets worse with more answers. This module keeps both as unknowns on small fixed
//! grids and marginalises them:
//! - discount `γ ∈` [`GAMMAS`], the features of a trajectory being
//!   `Φ_γ = Σ_{t<T} γ^{T−1−t} φ_t` (Horner in time order, as the simulated user judges, so the
//!   last step counts fully; `γ = 1` is the thesis' `Φ`), and `ψ_γ = Φ_γ(τ_A) − Φ_γ(τ_B)`;
//! - rationality `β_c = β·s` with `s ∈` [`BETA_SCALES`] (`β` the configured base).
//!
//! With the cells `c = (γ, s)` equally likely a priori, the posterior over `w` is the mixture
//! `p(w | D) ∝ 1_{‖w‖≤1} Σ_c Π_i σ(I_i·β_c·w·ψ_{γ,i})` and each cell's posterior weight is
//! `P(c | D) = E_{w|D}[P(c | w, D)]` with `P(c | w, D) ∝ Π_i σ(I_i β_c w·ψ_{γ,i})` (log-sum-exp
//! over the cells in the fixed order `γ`-major, `s`-minor). It is kept as `M` weighted
//! particles (resample-move, as [`super::posterior`]): after each answer every particle's
//! weight is multiplied by the ratio of its new and old mixture likelihoods; when the effective
//! sample size falls below `M/2` the particles are resampled (systematic) and rejuvenated by
//! [`REJUVENATION_STEPS`] Metropolis steps on the mixture target.
//!
//! **Footprint** (const generics `D` dimension, `CAP` answers, `M` particles):
//! `4·(CAP·(G·D + 1) + M·(D + 3)) + 72` bytes (plus up to 4 bytes of padding) with `G = 5`
//! gamma cells ([`GridPosterior::BYTES`]); the evidence keeps the `G` discounted differences of
//! every answer. All other work lives on a stack of at most `2·D² + 3·D + CELLS` floats
//! (covariance, its factor, the mean, a proposal, normals, cell log-likelihoods; 2.3 KB for
//! `D = 16`).
//!
//! **Cost**: one mixture log-likelihood is `n·G` dot products of length `D` and `n·CELLS`
//! log-sigmoids (`n` stored answers); an update evaluates it `M` times, plus `M·R` times when it
//! rejuvenates.
//!
//! **Determinism**: the MCMC and resampling streams are seeded xoshiro streams
//! (`StreamId::MCMC`, `StreamId::RESAMPLE`), every Metropolis step draws `D` normals and one
//! uniform, every sum runs in a fixed order.

use super::answer::Answer;
use super::posterior::{normalise, systematic_resample};
use super::{check_beta, check_psi, metrics};
use crate::math::kernel::dot;
use crate::math::linalg::cholesky_jittered;
use crate::math::log::log;
use crate::math::special::{log_sigmoid, logsumexp};
use crate::rng::{Rng, StreamId};
use crate::{Error, Result};
use libm::sqrtf;

/// The discount grid of the user model (B-Pref's teacher uses 0.9; 1 is the summing user).
pub const GAMMAS: [f32; GAMMA_CELLS] = [0.9, 0.95, 0.98, 0.99, 1.0];
/// Number of discount cells `G`.
pub const GAMMA_CELLS: usize = 5;
/// The rationality multipliers `s` of the grid (`β_c = s·β`).
pub const BETA_SCALES: [f32; BETA_CELLS] = [0.5, 1.0, 2.0, 4.0, 8.0];
/// Number of rationality cells.
pub const BETA_CELLS: usize = 5;
/// Number of cells `G × BETA_CELLS` of the grid, `γ`-major.
pub const CELLS: usize = GAMMA_CELLS * BETA_CELLS;
/// Metropolis steps per particle after each resampling.
pub const REJUVENATION_STEPS: u32 = 10;
/// Standard deviation of the isotropic fallback proposal of the rejuvenation (units of `w`).
pub const STEP_FLOOR: f32 = 0.01;

/// Discounted features `Φ_γ = Σ_{t<T} γ^{T−1−t} φ_t` of `T = steps.len()/dim` per-step
/// feature rows (row-major), written to `out` (`dim` floats); Horner form in time order,
/// `u ← γ·u + φ_t`, as `SimulatedUser::answer_steps` judges. `γ = 1` gives the thesis' sum
/// (eq. 5.3). Cost `T·dim` multiply-adds.
///
/// # Errors
/// [`Error::InvalidArgument`] for `dim == 0`, `γ` outside `(0, 1]` (NaN included);
/// [`Error::DimensionMismatch`] unless `out.len() == dim` and `steps.len()` is a multiple of
/// `dim`; [`Error::NonFinite`] for NaN/±∞ in `steps`. `out` is not written on error.
pub fn discounted_features(steps: &[f32], dim: usize, gamma: f32, out: &mut [f32]) -> Result<()> {
    if dim == 0 || !(gamma > 0.0 && gamma <= 1.0) {
        return Err(Error::InvalidArgument);
    }
    if out.len() != dim || steps.len() % dim != 0 {
        return Err(Error::DimensionMismatch);
    }
    crate::error::ensure_finite(steps)?;
    out.iter_mut().for_each(|v| *v = 0.0);
    for row in steps.chunks_exact(dim) {
        for (u, &p) in out.iter_mut().zip(row) {
            *u = gamma * *u + p;
        }
    }
    Ok(())
}

/// The grid-marginalised particle posterior (module documentation). Build it in place with
/// [`GridPosterior::ZEROED`] (for example in a `static`) and [`GridPosterior::init`].
#[derive(Clone, Debug)]
pub struct GridPosterior<const D: usize, const CAP: usize, const M: usize> {
    psi: [[[f32; D]; GAMMA_CELLS]; CAP],
    codes: [f32; CAP],
    len: usize,
    samples: [[f32; D]; M],
    loglik: [f32; M],
    logw: [f32; M],
    weights: [f32; M],
    beta: f32,
    mcmc: [u8; 16],
    resample: [u8; 16],
    ready: bool,
    cells: [bool; CELLS],
}

impl<const D: usize, const CAP: usize, const M: usize> GridPosterior<D, CAP, M> {
    /// An uninitialised posterior (every call but [`GridPosterior::init`] fails on it).
    pub const ZEROED: Self = GridPosterior {
        psi: [[[0.0; D]; GAMMA_CELLS]; CAP],
        codes: [0.0; CAP],
        len: 0,
        samples: [[0.0; D]; M],
        loglik: [0.0; M],
        logw: [0.0; M],
        weights: [0.0; M],
        beta: 1.0,
        mcmc: [0; 16],
        resample: [0; 16],
        ready: false,
        cells: [false; CELLS],
    };

    /// Footprint in bytes (module documentation).
    pub const BYTES: usize = core::mem::size_of::<Self>();

    /// (Re)initialises in place: `M` particles uniform in the unit ball (`StreamId::PRIOR` of
    /// `seed`), equal weights, no evidence, base rationality `beta`, every cell of the grid.
    ///
    /// # Errors
    /// As [`GridPosterior::init_cells`].
    pub fn init(&mut self, beta: f32, seed: u64) -> Result<()> {
        self.init_cells(beta, seed, [true; CELLS])
    }

    /// [`GridPosterior::init`] with only the cells `c` with `cells[c]` in the model (equally
    /// likely a priori; the others have prior 0): for example `γ` alone (the cells of `s = 1`)
    /// or `β` alone (the cells of `γ = 1`).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `D` is 0 or above [`super::MAX_DIM`], `M < 2`, `CAP == 0`,
    /// no cell is selected, or `beta` fails [`check_beta`] (nothing is written then).
    pub fn init_cells(&mut self, beta: f32, seed: u64, cells: [bool; CELLS]) -> Result<()> {
        if D == 0 || D > super::MAX_DIM || M < 2 || CAP == 0 || !cells.contains(&true) {
            return Err(Error::InvalidArgument);
        }
        check_beta(beta)?;
        let mut prior = Rng::stream(seed, StreamId::PRIOR);
        for w in self.samples.iter_mut() {
            prior.unit_ball(w)?;
        }
        self.loglik = [0.0; M];
        self.logw = [0.0; M];
        self.weights = [1.0 / M as f32; M];
        self.len = 0;
        self.beta = beta;
        self.mcmc = Rng::stream(seed, StreamId::MCMC).state();
        self.resample = Rng::stream(seed, StreamId::RESAMPLE).state();
        self.cells = cells;
        self.ready = true;
        Ok(())
    }

    /// Number of stored answers.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` before any answer.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The particles, row-major `M × D`.
    pub fn samples(&self) -> &[f32] {
        self.samples.as_flattened()
    }

    /// The normalised particle weights.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// `ln Π_i σ(I_i β_c w·ψ_{γ,i})` of every cell `c` (`γ`-major) at `w`, summed in answer
    /// order, written to `out`; `−∞` for a cell left out by [`GridPosterior::init_cells`].
    pub fn cell_log_likelihoods(&self, w: &[f32; D], out: &mut [f32; CELLS]) {
        *out = [0.0; CELLS];
        let stored = self.psi.iter().zip(&self.codes).take(self.len);
        for (rows, &code) in stored {
            for (row, cells) in rows.iter().zip(out.chunks_exact_mut(BETA_CELLS)) {
                let z = code * self.beta * dot(w, row);
                for (o, &s) in cells.iter_mut().zip(&BETA_SCALES) {
                    *o += log_sigmoid(s * z);
                }
            }
        }
        for (o, &on) in out.iter_mut().zip(&self.cells) {
            if !on {
                *o = f32::NEG_INFINITY;
            }
        }
    }

    /// The mixture log-likelihood `ln Σ_c Π_i σ(·)` at `w` (up to the constant `ln CELLS`).
    pub fn log_likelihood(&self, w: &[f32; D]) -> f32 {
        let mut cells = [0.0f32; CELLS];
        self.cell_log_likelihoods(w, &mut cells);
        logsumexp(&cells)
    }

    /// Adds one answer given its `G` discounted feature differences `ψ_γ` (row-major
    /// `G × D`, in the order of [`GAMMAS`]) and updates the particles (module documentation).
    ///
    /// # Errors
    /// As [`GridPosterior::update_many`].
    pub fn update(&mut self, psis: &[f32], answer: Answer) -> Result<()> {
        self.update_many(psis, &[answer])
    }

    /// Adds `K = answers.len()` answers (a `K`-segment answer, eq. 5.12), answer `k` with its
    /// `G` discounted differences at `psis[k·G·D..(k+1)·G·D]`, then reweights the particles
    /// once (and resample-moves if the effective sample size fell below `M/2`).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] before [`GridPosterior::init`], for no answer, an "about
    /// equal" answer (strict model only), or an answer whose `ψ_γ` are all zero or one above
    /// `MAX_PSI_NORM`; [`Error::DimensionMismatch`] unless `psis.len() == K·G·D`;
    /// [`Error::NonFinite`]; [`Error::CapacityExceeded`] if the `K` answers do not fit in
    /// `CAP`. Nothing changes on error.
    pub fn update_many(&mut self, psis: &[f32], answers: &[Answer]) -> Result<()> {
        let per = GAMMA_CELLS * D;
        if !self.ready || answers.is_empty() || answers.contains(&Answer::AboutEqual) {
            return Err(Error::InvalidArgument);
        }
        if answers.len().checked_mul(per) != Some(psis.len()) {
            return Err(Error::DimensionMismatch);
        }
        for one in psis.chunks_exact(per) {
            for row in one.chunks_exact(D) {
                check_psi(row, D, true)?;
            }
            if one.iter().all(|&v| v == 0.0) {
                return Err(Error::InvalidArgument);
            }
        }
        if answers.len() > CAP - self.len {
            return Err(Error::CapacityExceeded);
        }
        let first = self.len;
        let slots = self.psi.iter_mut().zip(self.codes.iter_mut()).skip(first);
        for ((slot, code), (one, a)) in slots.zip(psis.chunks_exact(per).zip(answers)) {
            for (dst, &src) in slot.as_flattened_mut().iter_mut().zip(one) {
                *dst = src;
            }
            *code = a.sign();
        }
        self.len += answers.len();
        for m in 0..M {
            let ll = self.log_likelihood(&self.samples[m]);
            self.logw[m] += ll - self.loglik[m];
            self.loglik[m] = ll;
        }
        let ess = normalise(&mut self.logw, &mut self.weights);
        if ess < M as f32 / 2.0 {
            self.resample_move();
        }
        Ok(())
    }

    /// Systematic resampling, then [`REJUVENATION_STEPS`] Metropolis steps per particle with
    /// the proposal `w' = w + (2.38/√D)·L z`, `L Lᵀ` the weighted particle covariance (plus
    /// [`super::posterior::PROPOSAL_FLOOR`]·I) before resampling, as [`super::posterior`];
    /// an isotropic step of [`STEP_FLOOR`] if it cannot be factored.
    fn resample_move(&mut self) {
        let mut cov = [[0.0f32; D]; D];
        let mut chol = [[0.0f32; D]; D];
        let factored = metrics::covariance(
            self.samples.as_flattened(),
            &self.weights,
            D,
            cov.as_flattened_mut(),
        )
        .is_ok()
            && {
                for (i, row) in cov.iter_mut().enumerate() {
                    if let Some(v) = row.get_mut(i) {
                        *v += super::posterior::PROPOSAL_FLOOR;
                    }
                }
                cholesky_jittered(cov.as_flattened(), D, 1.0e-6, 4, chol.as_flattened_mut()).is_ok()
            };
        let scale = 2.38 / sqrtf(D as f32);
        let mut rs = Rng::from_state(self.resample);
        systematic_resample(
            self.samples.as_flattened_mut(),
            &mut self.loglik,
            &mut self.weights,
            D,
            &mut rs,
        );
        self.resample = rs.state();
        self.logw = [0.0; M];
        let mut rng = Rng::from_state(self.mcmc);
        for m in 0..M {
            for _ in 0..REJUVENATION_STEPS {
                let mut z = [0.0f32; D];
                rng.fill_normal(&mut z);
                let u = rng.uniform_open0();
                let mut prop = self.samples[m];
                if factored {
                    for (x, row) in prop.iter_mut().zip(&chol) {
                        *x += scale * dot(row, &z);
                    }
                } else {
                    for (x, &zi) in prop.iter_mut().zip(&z) {
                        *x += STEP_FLOOR * zi;
                    }
                }
                if dot(&prop, &prop) > 1.0 {
                    continue;
                }
                let ll = self.log_likelihood(&prop);
                if log(u) < ll - self.loglik[m] {
                    self.samples[m] = prop;
                    self.loglik[m] = ll;
                }
            }
        }
        self.mcmc = rng.state();
    }

    /// Posterior mean of `w` into `out` (`D` floats).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] before [`GridPosterior::init`]; as
    /// [`metrics::weighted_mean`].
    pub fn mean(&self, out: &mut [f32]) -> Result<()> {
        if !self.ready {
            return Err(Error::InvalidArgument);
        }
        metrics::weighted_mean(self.samples.as_flattened(), &self.weights, D, out)
    }

    /// Posterior weights `P(c | D)` of the cells (`γ`-major, module documentation), averaged
    /// over the particles; they sum to 1.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] before [`GridPosterior::init`].
    pub fn cell_weights(&self, out: &mut [f32; CELLS]) -> Result<()> {
        if !self.ready {
            return Err(Error::InvalidArgument);
        }
        *out = [0.0; CELLS];
        let mut cells = [0.0f32; CELLS];
        for (w, &p) in self.samples.iter().zip(&self.weights) {
            self.cell_log_likelihoods(w, &mut cells);
            let lse = logsumexp(&cells);
            for (o, &l) in out.iter_mut().zip(&cells) {
                *o += p * crate::math::exp::exp(l - lse);
            }
        }
        Ok(())
    }

    /// Goodness `m` (thesis eq. 6.1) of the particles against `w_true`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] before [`GridPosterior::init`]; as [`metrics::goodness`].
    pub fn goodness(&self, w_true: &[f32]) -> Result<f32> {
        if !self.ready {
            return Err(Error::InvalidArgument);
        }
        metrics::goodness(self.samples.as_flattened(), &self.weights, D, w_true)
    }

    /// Alignment `cos(E[w], w_true)` of the particles.
    ///
    /// # Errors
    /// As [`GridPosterior::goodness`].
    pub fn alignment(&self, w_true: &[f32]) -> Result<f32> {
        if !self.ready {
            return Err(Error::InvalidArgument);
        }
        metrics::alignment(self.samples.as_flattened(), &self.weights, D, w_true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: usize = 30;

    /// Per-step features of `n` answers (2-D, two trajectories of `T` steps each) and the
    /// answers of a myopic user (γ = 0.9, rationality 2·base) with hidden `w_true`.
    fn data(n: usize, seed: u64) -> (Vec<[f32; GAMMA_CELLS * 2]>, Vec<Answer>) {
        let mut rng = Rng::from_seed(seed);
        let w_true = [0.6f32, -0.8];
        let (mut psis, mut answers) = (vec![], vec![]);
        for _ in 0..n {
            let a: Vec<f32> = (0..2 * T).map(|_| 0.3 * rng.normal()).collect();
            let b: Vec<f32> = (0..2 * T).map(|_| 0.3 * rng.normal()).collect();
            let mut psi = [0.0f32; GAMMA_CELLS * 2];
            for (g, row) in GAMMAS.iter().zip(psi.chunks_exact_mut(2)) {
                let (mut fa, mut fb) = ([0.0f32; 2], [0.0f32; 2]);
                discounted_features(&a, 2, *g, &mut fa).unwrap();
                discounted_features(&b, 2, *g, &mut fb).unwrap();
                row[0] = fa[0] - fb[0];
                row[1] = fa[1] - fb[1];
            }
            let z = 2.0 * (w_true[0] * psi[0] + w_true[1] * psi[1]);
            let p = 1.0 / (1.0 + (-z).exp());
            answers.push(if rng.uniform() < p {
                Answer::PreferA
            } else {
                Answer::PreferB
            });
            psis.push(psi);
        }
        (psis, answers)
    }

    #[test]
    fn discounted_features_match_the_power_sum() {
        let steps: Vec<f32> = (0..12).map(|i| (i as f32 * 0.7).sin()).collect();
        for g in [0.5f32, 0.9, 1.0] {
            let mut out = [0.0f32; 3];
            discounted_features(&steps, 3, g, &mut out).unwrap();
            for (f, &o) in out.iter().enumerate() {
                let want: f64 = (0..4)
                    .map(|t| (g as f64).powi(3 - t as i32) * steps[3 * t + f] as f64)
                    .sum();
                assert!((o as f64 - want).abs() < 1e-5, "γ={g} f={f}");
            }
        }
        let mut out = [7.0f32; 3];
        assert_eq!(
            discounted_features(&steps, 3, 0.0, &mut out),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            discounted_features(&steps[..11], 3, 0.9, &mut out),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(out, [7.0; 3]);
    }

    #[test]
    fn bad_answers_change_nothing() {
        // The documented footprint: 4·(CAP·(G·D + 1) + M·(D + 3)) + 72 bytes.
        assert_eq!(
            GridPosterior::<2, 2, 64>::BYTES,
            4 * (2 * (GAMMA_CELLS * 2 + 1) + 64 * (2 + 3)) + 72
        );
        let mut p = Box::new(GridPosterior::<2, 2, 64>::ZEROED);
        let psi = [0.5f32; GAMMA_CELLS * 2];
        assert_eq!(p.update(&psi, Answer::PreferA), Err(Error::InvalidArgument));
        p.init(1.0, 3).unwrap();
        let before = p.clone();
        let mut nan = psi;
        nan[3] = f32::NAN;
        assert_eq!(p.update(&nan, Answer::PreferA), Err(Error::NonFinite));
        assert_eq!(
            p.update(&psi[..9], Answer::PreferA),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            p.update(&[0.0; GAMMA_CELLS * 2], Answer::PreferA),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            p.update(&psi, Answer::AboutEqual),
            Err(Error::InvalidArgument)
        );
        assert_eq!(format!("{before:?}"), format!("{p:?}"));
        p.update(&psi, Answer::PreferA).unwrap();
        p.update(&psi, Answer::PreferB).unwrap();
        let full = p.clone();
        assert_eq!(
            p.update(&psi, Answer::PreferA),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(format!("{full:?}"), format!("{p:?}"));
    }

    /// With only the cell (γ = 1, s = 1) the model is the thesis' summing likelihood
    /// (eq. 5.7 over the store, [`super::super::evidence::EvidenceView::log_likelihood`]) and
    /// the other cells get weight 0.
    #[test]
    fn one_cell_is_the_summing_model() {
        let (psis, answers) = data(6, 2);
        let mut p = Box::new(GridPosterior::<2, 8, 64>::ZEROED);
        let mut only = [false; CELLS];
        only[CELLS - BETA_CELLS + 1] = true;
        assert_eq!(
            p.init_cells(1.5, 1, [false; CELLS]),
            Err(Error::InvalidArgument)
        );
        p.init_cells(1.5, 1, only).unwrap();
        for (psi, &a) in psis.iter().zip(&answers) {
            p.update(psi, a).unwrap();
        }
        let sum_rows: Vec<f32> = psis.iter().flat_map(|r| r[8..10].to_vec()).collect();
        let codes: Vec<f32> = answers.iter().map(|a| a.code() as f32).collect();
        let view = super::super::evidence::EvidenceView::new(2, &sum_rows, &codes).unwrap();
        for w in [[0.3f32, -0.2], [-0.5, 0.5], [0.0, 0.9]] {
            let want = view.log_likelihood(&w, 1.5, 0.0);
            assert!((p.log_likelihood(&w) - want).abs() <= 1e-5 * want.abs().max(1.0));
        }
        let mut cells = [0.0f32; CELLS];
        p.cell_weights(&mut cells).unwrap();
        for (c, &x) in cells.iter().enumerate() {
            if only[c] {
                assert!((x - 1.0).abs() < 1e-5, "cell {c}: {x}");
            } else {
                assert_eq!(x, 0.0, "cell {c}");
            }
        }
    }

    /// The particle posterior against the exact posterior of the same model on a grid of the
    /// unit disc (2-D `w`, every `(γ, s)` cell enumerated, `f64`): the mean, the marginal
    /// weights of the discounts and of the rationalities, and all 25 cell weights.
    #[test]
    fn matches_the_exact_posterior_on_a_grid() {
        const N: usize = 20;
        let (psis, answers) = data(N, 11);
        let mut p = Box::new(GridPosterior::<2, N, 4096>::ZEROED);
        p.init(1.0, 5).unwrap();
        // The first answers as one 8-answer batch, the others one by one.
        let batch: Vec<f32> = psis[..8].iter().flatten().copied().collect();
        p.update_many(&batch, &answers[..8]).unwrap();
        for (psi, &a) in psis.iter().zip(&answers).skip(8) {
            p.update(psi, a).unwrap();
        }
        let (mut mean, mut cells) = ([0.0f32; 2], [0.0f32; CELLS]);
        p.mean(&mut mean).unwrap();
        p.cell_weights(&mut cells).unwrap();
        // Exact: w on a square grid of spacing h inside the disc, cell log-likelihoods in f64.
        let k = 300i32;
        let h = 1.0 / k as f64;
        let (mut z, mut zm, mut zc) = (0.0f64, [0.0f64; 2], [0.0f64; CELLS]);
        for i in -k..=k {
            for j in -k..=k {
                let w = [i as f64 * h, j as f64 * h];
                if w[0] * w[0] + w[1] * w[1] > 1.0 {
                    continue;
                }
                let mut l = [0.0f64; CELLS];
                for (psi, a) in psis.iter().zip(&answers) {
                    for g in 0..GAMMA_CELLS {
                        let u = a.sign() as f64
                            * (w[0] * psi[2 * g] as f64 + w[1] * psi[2 * g + 1] as f64);
                        for (b, &s) in BETA_SCALES.iter().enumerate() {
                            l[g * BETA_CELLS + b] -= (1.0 + (-(s as f64) * u).exp()).ln();
                        }
                    }
                }
                let lik: Vec<f64> = l.iter().map(|x| x.exp()).collect();
                let tot: f64 = lik.iter().sum();
                z += tot;
                zm[0] += tot * w[0];
                zm[1] += tot * w[1];
                for (c, &x) in zc.iter_mut().zip(&lik) {
                    *c += x;
                }
            }
        }
        let exact_mean = [zm[0] / z, zm[1] / z];
        let exact_cells: Vec<f64> = zc.iter().map(|c| c / z).collect();
        for f in 0..2 {
            assert!(
                (mean[f] as f64 - exact_mean[f]).abs() < 0.02,
                "mean {mean:?} exact {exact_mean:?}"
            );
        }
        let mut worst = 0.0f64;
        for (c, &e) in cells.iter().zip(&exact_cells) {
            worst = worst.max((*c as f64 - e).abs());
        }
        assert!(worst < 0.01, "cells {cells:?} exact {exact_cells:?}");
        for g in 0..GAMMA_CELLS {
            let got: f32 = cells[g * BETA_CELLS..(g + 1) * BETA_CELLS].iter().sum();
            let want: f64 = exact_cells[g * BETA_CELLS..(g + 1) * BETA_CELLS]
                .iter()
                .sum();
            assert!(
                (got as f64 - want).abs() < 0.015,
                "γ cell {g}: {got} vs {want}"
            );
        }
        for b in 0..BETA_CELLS {
            let got: f32 = (0..GAMMA_CELLS).map(|g| cells[g * BETA_CELLS + b]).sum();
            let want: f64 = (0..GAMMA_CELLS)
                .map(|g| exact_cells[g * BETA_CELLS + b])
                .sum();
            assert!(
                (got as f64 - want).abs() < 0.015,
                "β cell {b}: {got} vs {want}"
            );
        }
        // The data were made by γ = 0.9 at 2× base rationality: the exact posterior must put
        // more weight on γ = 0.9 than on γ = 1 (else the test would not discriminate).
        let g_first: f64 = exact_cells[..BETA_CELLS].iter().sum();
        let g_last: f64 = exact_cells[CELLS - BETA_CELLS..].iter().sum();
        eprintln!("mean {mean:?} exact {exact_mean:?}; γ=0.9 {g_first:.3} γ=1 {g_last:.3}; worst cell error {worst:.4}");
        assert!(g_first > g_last);
    }
}
