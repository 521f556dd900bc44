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
//! [`UserModel`] says which cells `c = (γ, s)` are in the model (γ alone, β alone, both).
//! With them equally likely a priori, the posterior over `w` is the mixture
//! `p(w | D) ∝ 1_{‖w‖≤1} Σ_c Π_i σ(I_i·β_c·w·ψ_{γ,i})` and each cell's posterior weight is
//! `P(c | D) = E_{w|D}[P(c | w, D)]` with `P(c | w, D) ∝ Π_i σ(I_i β_c w·ψ_{γ,i})` (log-sum-exp
//! over the cells in the fixed order `γ`-major, `s`-minor). It is kept as `M` weighted
//! particles (resample-move, as [`super::posterior`]): after each answer every particle's
//! weight is multiplied by the ratio of its new and old mixture likelihoods; when the effective
//! sample size falls below `M/2` the particles are resampled (systematic) and rejuvenated by
//! [`REJUVENATION_STEPS`] Metropolis steps on the mixture target.
//!
//! **Memory**: a caller arena of [`GridConfig::floats_needed`]
//! `= C·(G·d + 1) + M·(d + 3) + 2·d² + M·K` floats (`C` answers, `G = 5` discounts: the `G`
//! discounted differences and the code of every answer; samples, log-likelihoods,
//! log-weights, weights; the proposal covariance and its factor; the `K` cell posteriors
//! `P(c | w_m, D)` of every particle, scratch of [`GridPosterior::answer_model`], `K` the
//! model's cells [`UserModel::cell_count`]) and a small [`GridState`]
//! (configuration, answer count, two random streams). The stack holds at most a few
//! `d`-vectors and the `CELLS` cell log-likelihoods (< 0.3 KB).
//!
//! **Cost**: one mixture log-likelihood is `n·G` dot products of length `d` and `n·CELLS`
//! log-sigmoids (`n` stored answers); an update evaluates it `M` times, plus `M·R` times when it
//! rejuvenates.
//!
//! **Determinism**: the MCMC and resampling streams are seeded xoshiro streams
//! (`StreamId::MCMC`, `StreamId::RESAMPLE`), every Metropolis step draws `d` normals and one
//! uniform, every sum runs in a fixed order.
//!
//! **Failure atomicity**: every check runs before anything is written; a failed call leaves
//! the state and the arena bit-identical.

use super::answer::Answer;
use super::posterior::{normalise, systematic_resample};
use super::{check_beta, check_psi, metrics, SampleSet, MAX_DIM, MAX_EVIDENCE, MAX_SAMPLES};
use crate::math::kernel::dot;
use crate::math::linalg::cholesky_jittered;
use crate::math::log::log;
use crate::math::special::{log_sigmoid, logsumexp};
use crate::math::take_front;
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

/// One discount of the grid [`GAMMAS`]: the `γ` a [`UserModel::KnownGamma`] learner knows.
/// A field-less enum, so that [`UserModel`] is one fully initialised byte (a `usize` index
/// would leave the other variants' payload bytes uninitialised, which valgrind reports on
/// every branch over the model) and an index outside the grid cannot be written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GammaCell {
    /// `γ = 0.9`.
    G090,
    /// `γ = 0.95`.
    G095,
    /// `γ = 0.98`.
    G098,
    /// `γ = 0.99`.
    G099,
    /// `γ = 1` (the summing user's features).
    G100,
}

impl GammaCell {
    /// Every cell, in the order of [`GAMMAS`].
    pub const ALL: [GammaCell; GAMMA_CELLS] = [
        GammaCell::G090,
        GammaCell::G095,
        GammaCell::G098,
        GammaCell::G099,
        GammaCell::G100,
    ];

    /// The index `g` of the cell in [`GAMMAS`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The discount `GAMMAS[g]`.
    pub const fn gamma(self) -> f32 {
        GAMMAS[self as usize]
    }
}

/// The user model a learner assumes (issue 17 item 6): the thesis' summing user, or the
/// discount `γ` and/or the rationality multiplier `s` as unknowns on the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UserModel {
    /// The thesis (eq. 5.7 on `Φ = Σ_t φ_t`, `β` known): no grid (the default).
    Summing,
    /// `γ ∈` [`GAMMAS`] unknown, `β` known (the cells of `s = 1`).
    Gamma,
    /// `s ∈` [`BETA_SCALES`] unknown, summed features (the cells of `γ = 1`).
    Beta,
    /// Both unknown: all [`CELLS`] cells.
    GammaBeta,
    /// The discount known, `γ_g` of the cell `g`, and `β` known: the single cell
    /// `(γ_g, s = 1)`, the likelihood `σ(I·β·w·ψ_{γ_g})` of the user's own model (the oracle
    /// bound of a γ model). Rust only: it has no C id.
    KnownGamma(GammaCell),
}

impl UserModel {
    /// The model with C id `id` (`consim_learner_config_t.model`: 0 summing, 1 γ, 2 β,
    /// 3 both); [`UserModel::KnownGamma`] has none.
    pub const fn from_u32(id: u32) -> Option<UserModel> {
        match id {
            0 => Some(UserModel::Summing),
            1 => Some(UserModel::Gamma),
            2 => Some(UserModel::Beta),
            3 => Some(UserModel::GammaBeta),
            _ => None,
        }
    }

    /// The id of [`UserModel::from_u32`]; `4 + g` for [`UserModel::KnownGamma`]`(g)` (a
    /// word of the saved learner's configuration only).
    pub const fn code(self) -> u32 {
        match self {
            UserModel::Summing => 0,
            UserModel::Gamma => 1,
            UserModel::Beta => 2,
            UserModel::GammaBeta => 3,
            UserModel::KnownGamma(g) => 4 + g.index() as u32,
        }
    }

    /// The model that knows the discount `gamma` exactly, if it is one of [`GAMMAS`].
    pub fn known_gamma(gamma: f32) -> Option<UserModel> {
        GammaCell::ALL
            .into_iter()
            .find(|g| g.gamma() == gamma)
            .map(UserModel::KnownGamma)
    }

    /// Short name: `summing`, `grid-gamma`, `grid-beta`, `grid`, `known-gamma=γ`.
    pub const fn name(self) -> &'static str {
        match self {
            UserModel::Summing => "summing",
            UserModel::Gamma => "grid-gamma",
            UserModel::Beta => "grid-beta",
            UserModel::GammaBeta => "grid",
            UserModel::KnownGamma(GammaCell::G090) => "known-gamma=0.9",
            UserModel::KnownGamma(GammaCell::G095) => "known-gamma=0.95",
            UserModel::KnownGamma(GammaCell::G098) => "known-gamma=0.98",
            UserModel::KnownGamma(GammaCell::G099) => "known-gamma=0.99",
            UserModel::KnownGamma(GammaCell::G100) => "known-gamma=1",
        }
    }

    /// Number of cells `K` of the model (5 for γ or β alone, [`CELLS`] for both, 1 for a
    /// known γ, 0 for [`UserModel::Summing`]).
    pub const fn cell_count(self) -> usize {
        match self {
            UserModel::Summing => 0,
            UserModel::Gamma => GAMMA_CELLS,
            UserModel::Beta => BETA_CELLS,
            UserModel::GammaBeta => CELLS,
            UserModel::KnownGamma(_) => 1,
        }
    }

    /// The cells of the model (`γ`-major), `None` for [`UserModel::Summing`].
    pub fn cells(self) -> Option<[bool; CELLS]> {
        let mut c = [false; CELLS];
        for (i, x) in c.iter_mut().enumerate() {
            let (g, b) = (i / BETA_CELLS, i % BETA_CELLS);
            let unit = BETA_SCALES.get(b) == Some(&1.0);
            *x = match self {
                UserModel::Summing => return None,
                UserModel::GammaBeta => true,
                UserModel::Gamma => unit,
                UserModel::Beta => g + 1 == GAMMA_CELLS,
                UserModel::KnownGamma(k) => unit && g == k.index(),
            };
        }
        Some(c)
    }
}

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
    for row in steps.chunks_exact(dim.max(1)) {
        for (u, &p) in out.iter_mut().zip(row) {
            *u = gamma * *u + p;
        }
    }
    Ok(())
}

/// `ψ_γ = Φ_γ(a) − Φ_γ(b)` ([`discounted_features`] of both per-step feature arrays, each
/// discounted from its own last step) into `out` (`dim ≤ MAX_DIM` floats).
///
/// # Errors
/// As [`discounted_features`]; [`Error::InvalidArgument`] for `dim > MAX_DIM`.
pub fn discounted_difference(
    a: &[f32],
    b: &[f32],
    dim: usize,
    gamma: f32,
    out: &mut [f32],
) -> Result<()> {
    let mut fb = [0.0f32; MAX_DIM];
    let fb = fb.get_mut(..dim).ok_or(Error::InvalidArgument)?;
    discounted_features(b, dim, gamma, fb)?;
    let mut fa = [0.0f32; MAX_DIM];
    let fa = fa.get_mut(..dim).ok_or(Error::InvalidArgument)?;
    discounted_features(a, dim, gamma, fa)?;
    if out.len() != dim {
        return Err(Error::DimensionMismatch);
    }
    for ((o, x), y) in out.iter_mut().zip(fa.iter()).zip(fb.iter()) {
        *o = x - y;
    }
    Ok(())
}

/// Configuration of a [`GridPosterior`]: the sizes that fix its footprint and the base
/// rationality.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridConfig {
    /// The cells (not [`UserModel::Summing`]).
    pub model: UserModel,
    /// Feature dimension `d`, `1..=MAX_DIM`.
    pub dim: usize,
    /// Particles `M`, `2..=MAX_SAMPLES`.
    pub samples: usize,
    /// Answers it can store `C`, `1..=MAX_EVIDENCE`.
    pub capacity: usize,
    /// Base rationality `β` (eq. 5.7), `0 < β ≤ MAX_BETA`.
    pub beta: f32,
}

impl GridConfig {
    /// Checks every documented range.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a value out of range or [`UserModel::Summing`] (the
    /// model without cells);
    /// [`Error::CapacityExceeded`] if the footprint overflows.
    pub fn validate(&self) -> Result<()> {
        let ok = self.model.cells().is_some()
            && (1..=MAX_DIM).contains(&self.dim)
            && (2..=MAX_SAMPLES).contains(&self.samples)
            && (1..=MAX_EVIDENCE).contains(&self.capacity);
        if !ok {
            return Err(Error::InvalidArgument);
        }
        check_beta(self.beta)?;
        if Self::floats_for(self.model, self.dim, self.samples, self.capacity).is_none() {
            return Err(Error::CapacityExceeded);
        }
        Ok(())
    }

    /// `C·(G·d + 1) + M·(d + 3 + K) + 2·d²` floats (module documentation; `K` the cells of
    /// `model`), `None` on overflow.
    pub const fn floats_for(
        model: UserModel,
        dim: usize,
        samples: usize,
        capacity: usize,
    ) -> Option<usize> {
        if dim > MAX_DIM {
            return None;
        }
        let (Some(a), Some(b)) = (
            capacity.checked_mul(GAMMA_CELLS * dim + 1),
            samples.checked_mul(dim + 3 + model.cell_count()),
        ) else {
            return None;
        };
        match a.checked_add(b) {
            Some(ab) => ab.checked_add(2 * dim * dim),
            None => None,
        }
    }

    /// Floats of arena ([`GridConfig::floats_for`]); 0 if it overflows (such a
    /// configuration fails [`GridConfig::validate`]).
    pub const fn floats_needed(&self) -> usize {
        match Self::floats_for(self.model, self.dim, self.samples, self.capacity) {
            Some(v) => v,
            None => 0,
        }
    }
}

/// The scalar state of a [`GridPosterior`] (`Clone`: kept by value in a learner's state).
#[derive(Clone, Debug, PartialEq)]
pub struct GridState {
    cfg: GridConfig,
    len: usize,
    mcmc: [u8; 16],
    resample: [u8; 16],
}

impl GridState {
    /// The configuration.
    pub fn config(&self) -> &GridConfig {
        &self.cfg
    }

    /// Number of stored answers.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` before any answer.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The states of the MCMC and resampling streams (for save and restore).
    pub fn stream_states(&self) -> [[u8; 16]; 2] {
        [self.mcmc, self.resample]
    }

    /// A state from saved parts (the inverse of the accessors).
    ///
    /// # Errors
    /// As [`GridConfig::validate`]; [`Error::CapacityExceeded`] if `len` exceeds the capacity.
    pub fn from_parts(cfg: GridConfig, len: usize, streams: [[u8; 16]; 2]) -> Result<GridState> {
        cfg.validate()?;
        if len > cfg.capacity {
            return Err(Error::CapacityExceeded);
        }
        let [mcmc, resample] = streams;
        Ok(GridState {
            cfg,
            len,
            mcmc,
            resample,
        })
    }
}

/// The arena regions of a [`GridPosterior`].
struct Parts<'b> {
    psi: &'b mut [f32],
    codes: &'b mut [f32],
    samples: &'b mut [f32],
    loglik: &'b mut [f32],
    logw: &'b mut [f32],
    weights: &'b mut [f32],
    cov: &'b mut [f32],
    chol: &'b mut [f32],
    cell_post: &'b mut [f32],
}

fn split<'b>(cfg: &GridConfig, arena: &'b mut [f32]) -> Result<Parts<'b>> {
    let (d, m, c) = (cfg.dim, cfg.samples, cfg.capacity);
    let mut rest = arena;
    Ok(Parts {
        psi: take_front(&mut rest, c * GAMMA_CELLS * d)?,
        codes: take_front(&mut rest, c)?,
        samples: take_front(&mut rest, m * d)?,
        loglik: take_front(&mut rest, m)?,
        logw: take_front(&mut rest, m)?,
        weights: take_front(&mut rest, m)?,
        cov: take_front(&mut rest, d * d)?,
        chol: take_front(&mut rest, d * d)?,
        cell_post: take_front(&mut rest, m * cfg.model.cell_count())?,
    })
}

/// `ln Π_i σ(I_i β_c w·ψ_{γ,i})` of every cell (`γ`-major) at `w` over the stored answers
/// (`psi`: `G·d` floats per answer, `codes`: `±1`), summed in answer order; `−∞` for a cell
/// outside `cells`.
fn cell_log_likelihoods(
    psi: &[f32],
    codes: &[f32],
    d: usize,
    beta: f32,
    cells: &[bool; CELLS],
    w: &[f32],
    out: &mut [f32; CELLS],
) {
    *out = [0.0; CELLS];
    for (rows, &code) in psi.chunks_exact((GAMMA_CELLS * d).max(1)).zip(codes) {
        for (row, cs) in rows
            .chunks_exact(d.max(1))
            .zip(out.chunks_exact_mut(BETA_CELLS))
        {
            let z = code * beta * dot(w, row);
            for (o, &s) in cs.iter_mut().zip(&BETA_SCALES) {
                *o += log_sigmoid(s * z);
            }
        }
    }
    for (o, &on) in out.iter_mut().zip(cells) {
        if !on {
            *o = f32::NEG_INFINITY;
        }
    }
}

/// The answer model of a [`GridPosterior`] for the next query
/// ([`GridPosterior::answer_model`]): its particles and, per particle, the posterior
/// `q_mc = P(c | w_m, D)` of the model's `K` cells. An answer `I` to a query with discounted
/// differences `ψ_γ` is predicted as `P(I | w_m) = Σ_c q_mc σ(I·s_c·β·w_m·ψ_{γ_c})`: the
/// unknown `γ` and `β` marginalised under the posterior.
#[derive(Clone, Copy, Debug)]
pub struct AnswerModel<'a> {
    set: SampleSet<'a>,
    cell_post: &'a [f32],
    cells: [(usize, f32); CELLS],
    count: usize,
}

impl<'a> AnswerModel<'a> {
    /// The particles `w_m`, their weights `π_m`, `d` and the base `β`.
    pub fn set(&self) -> &SampleSet<'a> {
        &self.set
    }

    /// The model's cells in `γ`-major order: the index into [`GAMMAS`] and the multiplier
    /// `s` of `β` ([`BETA_SCALES`]) of each.
    pub fn cells(&self) -> &[(usize, f32)] {
        self.cells.get(..self.count).unwrap_or(&[])
    }

    /// The cell posteriors, row-major `M × K` (row `m` sums to 1 up to rounding).
    pub fn cell_posteriors(&self) -> &'a [f32] {
        self.cell_post
    }
}

/// The grid-marginalised particle posterior (module documentation) over a caller arena.
#[derive(Debug)]
pub struct GridPosterior<'a> {
    st: GridState,
    cells: [bool; CELLS],
    arena: &'a mut [f32],
}

impl<'a> GridPosterior<'a> {
    /// A new posterior over `arena` (at least [`GridConfig::floats_needed`] floats): `M`
    /// particles uniform in the unit ball (`StreamId::PRIOR` of `seed`), equal weights, no
    /// evidence; the cells of `cfg.model` equally likely a priori.
    ///
    /// # Errors
    /// As [`GridConfig::validate`]; [`Error::BufferTooSmall`] if the arena is too short.
    /// Nothing is written on error.
    pub fn new(cfg: GridConfig, arena: &'a mut [f32], seed: u64) -> Result<Self> {
        cfg.validate()?;
        let cells = cfg.model.cells().ok_or(Error::InvalidArgument)?;
        if arena.len() < cfg.floats_needed() {
            return Err(Error::BufferTooSmall);
        }
        let p = split(&cfg, arena)?;
        let mut prior = Rng::stream(seed, StreamId::PRIOR);
        for w in p.samples.chunks_exact_mut(cfg.dim.max(1)) {
            prior.unit_ball(w)?;
        }
        let inv = 1.0 / cfg.samples as f32;
        p.weights.iter_mut().for_each(|v| *v = inv);
        for r in [p.psi, p.codes, p.loglik, p.logw, p.cov, p.chol, p.cell_post] {
            r.iter_mut().for_each(|v| *v = 0.0);
        }
        let st = GridState {
            cfg,
            len: 0,
            mcmc: Rng::stream(seed, StreamId::MCMC).state(),
            resample: Rng::stream(seed, StreamId::RESAMPLE).state(),
        };
        Ok(GridPosterior { st, cells, arena })
    }

    /// Re-attaches an arena to a saved state (no re-initialisation): the arena must be the
    /// one the state was built with (or a bit-copy).
    ///
    /// # Errors
    /// As [`GridConfig::validate`]; [`Error::BufferTooSmall`]; [`Error::CapacityExceeded`] if
    /// the answer count exceeds the capacity.
    pub fn attach(state: GridState, arena: &'a mut [f32]) -> Result<Self> {
        state.cfg.validate()?;
        let cells = state.cfg.model.cells().ok_or(Error::InvalidArgument)?;
        if arena.len() < state.cfg.floats_needed() {
            return Err(Error::BufferTooSmall);
        }
        if state.len > state.cfg.capacity {
            return Err(Error::CapacityExceeded);
        }
        Ok(GridPosterior {
            st: state,
            cells,
            arena,
        })
    }

    /// Only the cells `c` with `cells[c]` (tests: a single cell is the summing model).
    #[cfg(test)]
    pub(crate) fn with_cells(mut self, cells: [bool; CELLS]) -> Self {
        self.cells = cells;
        self
    }

    /// The scalar state.
    pub fn state(&self) -> &GridState {
        &self.st
    }

    /// Gives back the scalar state, releasing the arena.
    pub fn into_state(self) -> GridState {
        self.st
    }

    /// Offset of the particle part (samples, log-likelihoods, log-weights, weights).
    fn particles_at(&self) -> usize {
        let c = &self.st.cfg;
        c.capacity * (GAMMA_CELLS * c.dim + 1)
    }

    fn region(&self, start: usize, len: usize) -> &[f32] {
        self.arena.get(start..start + len).unwrap_or(&[])
    }

    /// The parts of the arena that carry state, in arena order: the `G·d` differences of the
    /// stored answers, their codes, then the particles (samples, log-likelihoods, log-weights,
    /// weights; `M·(d + 3)` floats). The unused evidence slots and the covariance scratch are
    /// left out (for save and restore).
    pub(crate) fn saved(&self) -> [&[f32]; 3] {
        let c = &self.st.cfg;
        let (d, n, m) = (c.dim, self.st.len, c.samples);
        [
            self.region(0, n * GAMMA_CELLS * d),
            self.region(c.capacity * GAMMA_CELLS * d, n),
            self.region(self.particles_at(), m * (d + 3)),
        ]
    }

    /// Overwrites the parts of [`GridPosterior::saved`] (for `state`'s answer count) with
    /// successive `next()` values, then the state (restore; the caller has validated both).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `state` has this configuration;
    /// [`Error::CapacityExceeded`] for a count above the capacity. Nothing changes then.
    pub(crate) fn overwrite(
        &mut self,
        state: GridState,
        mut next: impl FnMut() -> f32,
    ) -> Result<()> {
        if state.cfg != self.st.cfg {
            return Err(Error::DimensionMismatch);
        }
        if state.len > state.cfg.capacity {
            return Err(Error::CapacityExceeded);
        }
        let (d, n) = (state.cfg.dim, state.len);
        let p = split(&state.cfg, self.arena)?;
        for r in [
            p.psi.get_mut(..n * GAMMA_CELLS * d).unwrap_or(&mut []),
            p.codes.get_mut(..n).unwrap_or(&mut []),
            p.samples,
            p.loglik,
            p.logw,
            p.weights,
        ] {
            r.iter_mut().for_each(|v| *v = next());
        }
        self.st = state;
        Ok(())
    }

    /// Number of stored answers.
    pub fn len(&self) -> usize {
        self.st.len
    }

    /// `true` before any answer.
    pub fn is_empty(&self) -> bool {
        self.st.len == 0
    }

    /// The particles, row-major `M × d`.
    pub fn samples(&self) -> &[f32] {
        let c = &self.st.cfg;
        self.region(self.particles_at(), c.samples * c.dim)
    }

    /// The normalised particle weights.
    pub fn weights(&self) -> &[f32] {
        let c = &self.st.cfg;
        self.region(self.particles_at() + c.samples * (c.dim + 2), c.samples)
    }

    /// `ln Π_i σ(I_i β_c w·ψ_{γ,i})` of every cell `c` (`γ`-major) at `w` (`d` floats),
    /// summed in answer order, written to `out`; `−∞` for a cell outside the model.
    pub fn cell_log_likelihoods(&self, w: &[f32], out: &mut [f32; CELLS]) {
        let c = &self.st.cfg;
        let (d, n) = (c.dim, self.st.len);
        let psi = self.region(0, n * GAMMA_CELLS * d);
        let codes = self.region(c.capacity * GAMMA_CELLS * d, n);
        cell_log_likelihoods(psi, codes, d, c.beta, &self.cells, w, out);
    }

    /// The mixture log-likelihood `ln Σ_c Π_i σ(·)` at `w` (up to the constant `ln CELLS`).
    pub fn log_likelihood(&self, w: &[f32]) -> f32 {
        let mut cells = [0.0f32; CELLS];
        self.cell_log_likelihoods(w, &mut cells);
        logsumexp(&cells)
    }

    /// Adds one answer given its `G` discounted feature differences `ψ_γ` (row-major
    /// `G × d`, in the order of [`GAMMAS`]) and updates the particles (module documentation).
    ///
    /// # Errors
    /// As [`GridPosterior::update_many`].
    pub fn update(&mut self, psis: &[f32], answer: Answer) -> Result<()> {
        self.update_many(psis, &[answer])
    }

    /// Adds `K = answers.len()` answers (a `K`-segment answer, eq. 5.12), answer `k` with its
    /// `G` discounted differences at `psis[k·G·d..(k+1)·G·d]`, then reweights the particles
    /// once (and resample-moves if the effective sample size fell below `M/2`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `psis.len() == K·G·d`; as
    /// [`GridPosterior::check`]. Nothing changes on error.
    pub fn update_many(&mut self, psis: &[f32], answers: &[Answer]) -> Result<()> {
        let per = GAMMA_CELLS * self.st.cfg.dim;
        if answers.len().checked_mul(per) != Some(psis.len()) {
            return Err(Error::DimensionMismatch);
        }
        let rows = |k: usize, g: usize, out: &mut [f32]| -> Result<()> {
            let src = psis
                .get(k * per + g * out.len()..k * per + (g + 1) * out.len())
                .ok_or(Error::DimensionMismatch)?;
            crate::math::copy_prefix(out, src);
            Ok(())
        };
        self.check(answers, &rows)?;
        self.absorb(answers, &rows)
    }

    /// Adds `K = answers.len()` answers given the per-step features of both trajectories
    /// over each answer's steps: `steps(k) = (φ_A rows, φ_B rows)` (row-major, `d` per step),
    /// from which the `G` differences `ψ_γ` ([`discounted_difference`]) are computed and
    /// stored. Then as [`GridPosterior::update_many`].
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `steps(k)` is `None`; as [`discounted_difference`]
    /// and [`GridPosterior::check`]. Nothing changes on error.
    pub fn update_steps<'s>(
        &mut self,
        answers: &[Answer],
        steps: impl Fn(usize) -> Option<(&'s [f32], &'s [f32])>,
    ) -> Result<()> {
        let rows = Self::steps_rows(&steps);
        self.check(answers, &rows)?;
        self.absorb(answers, &rows)
    }

    /// The checks of [`GridPosterior::update_steps`] alone (nothing is written): a caller
    /// that updates another posterior with the same answers checks both first.
    ///
    /// # Errors
    /// As [`GridPosterior::update_steps`].
    pub fn check_steps<'s>(
        &self,
        answers: &[Answer],
        steps: impl Fn(usize) -> Option<(&'s [f32], &'s [f32])>,
    ) -> Result<()> {
        self.check(answers, &Self::steps_rows(&steps))
    }

    /// Row writer of the differences `ψ_γ` of answer `k` from its per-step features.
    fn steps_rows<'s, 'f>(
        steps: &'f impl Fn(usize) -> Option<(&'s [f32], &'s [f32])>,
    ) -> impl Fn(usize, usize, &mut [f32]) -> Result<()> + 'f {
        move |k: usize, g: usize, out: &mut [f32]| {
            let (a, b) = steps(k).ok_or(Error::DimensionMismatch)?;
            let gamma = *GAMMAS.get(g).ok_or(Error::InvalidArgument)?;
            discounted_difference(a, b, out.len(), gamma, out)
        }
    }

    /// Checks `K` answers whose rows `rows(k, g, out)` writes (`d` floats): at least one
    /// answer, strict answers only, room for `K` more, every `ψ_γ` finite with norm at most
    /// `MAX_PSI_NORM`, and not all `G` rows of an answer zero.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for no answer, an "about equal" answer, an answer whose
    /// `ψ_γ` are all zero or one above `MAX_PSI_NORM`; [`Error::NonFinite`];
    /// [`Error::CapacityExceeded`] if the `K` answers do not fit; as `rows`.
    fn check(
        &self,
        answers: &[Answer],
        rows: &impl Fn(usize, usize, &mut [f32]) -> Result<()>,
    ) -> Result<()> {
        let d = self.st.cfg.dim;
        if answers.is_empty() || answers.contains(&Answer::AboutEqual) {
            return Err(Error::InvalidArgument);
        }
        if answers.len() > self.st.cfg.capacity.saturating_sub(self.st.len) {
            return Err(Error::CapacityExceeded);
        }
        let mut tmp = [0.0f32; MAX_DIM];
        let tmp = tmp.get_mut(..d).ok_or(Error::InvalidArgument)?;
        for k in 0..answers.len() {
            let mut any = false;
            for g in 0..GAMMA_CELLS {
                rows(k, g, tmp)?;
                check_psi(tmp, d, true)?;
                any |= tmp.iter().any(|&v| v != 0.0);
            }
            if !any {
                return Err(Error::InvalidArgument);
            }
        }
        Ok(())
    }

    /// Stores checked answers and reweights (resample-moves when the ESS falls below `M/2`).
    fn absorb(
        &mut self,
        answers: &[Answer],
        rows: &impl Fn(usize, usize, &mut [f32]) -> Result<()>,
    ) -> Result<()> {
        let cfg = self.st.cfg;
        let (d, first) = (cfg.dim, self.st.len);
        {
            let p = split(&cfg, self.arena)?;
            let slots = p.psi.chunks_exact_mut((GAMMA_CELLS * d).max(1)).skip(first);
            let codes = p.codes.iter_mut().skip(first);
            for (k, ((slot, code), a)) in slots.zip(codes).zip(answers).enumerate() {
                for (g, row) in slot.chunks_exact_mut(d.max(1)).enumerate() {
                    rows(k, g, row)?;
                }
                *code = a.sign();
            }
        }
        self.st.len += answers.len();
        let mut w = [0.0f32; MAX_DIM];
        let w = w.get_mut(..d).ok_or(Error::InvalidArgument)?;
        for m in 0..cfg.samples {
            crate::math::copy_prefix(w, self.samples().get(m * d..(m + 1) * d).unwrap_or(&[]));
            let ll = self.log_likelihood(w);
            let p = split(&cfg, self.arena)?;
            if let (Some(lw), Some(l)) = (p.logw.get_mut(m), p.loglik.get_mut(m)) {
                *lw += ll - *l;
                *l = ll;
            }
        }
        let p = split(&cfg, self.arena)?;
        let ess = normalise(p.logw, p.weights);
        if ess < cfg.samples as f32 / 2.0 {
            self.resample_move()?;
        }
        Ok(())
    }

    /// Systematic resampling, then [`REJUVENATION_STEPS`] Metropolis steps per particle with
    /// the proposal `w' = w + (2.38/√d)·L z`, `L Lᵀ` the weighted particle covariance (plus
    /// [`super::posterior::PROPOSAL_FLOOR`]·I) before resampling, as [`super::posterior`];
    /// an isotropic step of [`STEP_FLOOR`] if it cannot be factored.
    fn resample_move(&mut self) -> Result<()> {
        let cfg = self.st.cfg;
        let d = cfg.dim;
        let factored = {
            let p = split(&cfg, self.arena)?;
            metrics::covariance(p.samples, p.weights, d, p.cov).is_ok() && {
                for i in 0..d {
                    if let Some(v) = p.cov.get_mut(i * d + i) {
                        *v += super::posterior::PROPOSAL_FLOOR;
                    }
                }
                cholesky_jittered(p.cov, d, 1.0e-6, 4, p.chol).is_ok()
            }
        };
        let scale = 2.38 / sqrtf(d as f32);
        {
            let p = split(&cfg, self.arena)?;
            let mut rs = Rng::from_state(self.st.resample);
            systematic_resample(p.samples, p.loglik, p.weights, d, &mut rs);
            self.st.resample = rs.state();
            p.logw.iter_mut().for_each(|v| *v = 0.0);
        }
        let mut rng = Rng::from_state(self.st.mcmc);
        let (mut cur, mut z, mut prop) = ([0.0f32; MAX_DIM], [0.0f32; MAX_DIM], [0.0f32; MAX_DIM]);
        let (Some(cur), Some(z), Some(prop)) =
            (cur.get_mut(..d), z.get_mut(..d), prop.get_mut(..d))
        else {
            return Err(Error::InvalidArgument);
        };
        for m in 0..cfg.samples {
            crate::math::copy_prefix(cur, self.samples().get(m * d..(m + 1) * d).unwrap_or(&[]));
            let mut ll = self
                .region(self.particles_at() + cfg.samples * d + m, 1)
                .first()
                .copied()
                .unwrap_or(0.0);
            for _ in 0..REJUVENATION_STEPS {
                rng.fill_normal(z);
                let u = rng.uniform_open0();
                crate::math::copy_prefix(prop, cur);
                if factored {
                    let chol =
                        self.region(self.particles_at() + cfg.samples * (d + 3) + d * d, d * d);
                    for (x, row) in prop.iter_mut().zip(chol.chunks_exact(d.max(1))) {
                        *x += scale * dot(row, z);
                    }
                } else {
                    for (x, &zi) in prop.iter_mut().zip(z.iter()) {
                        *x += STEP_FLOOR * zi;
                    }
                }
                if dot(prop, prop) > 1.0 {
                    continue;
                }
                let lp = self.log_likelihood(prop);
                if log(u) < lp - ll {
                    crate::math::copy_prefix(cur, prop);
                    ll = lp;
                }
            }
            let p = split(&cfg, self.arena)?;
            if let Some(dst) = p.samples.get_mut(m * d..(m + 1) * d) {
                crate::math::copy_prefix(dst, cur);
            }
            if let Some(l) = p.loglik.get_mut(m) {
                *l = ll;
            }
        }
        self.st.mcmc = rng.state();
        Ok(())
    }

    /// The predicted answer model of the next query (for a grid-aware acquisition,
    /// [`crate::query::misspecified`]): the particles `w_m` with their weights `π_m` and,
    /// per particle, the posterior of the model's cells given `w_m` and the answers,
    /// `q_mc = P(c | w_m, D) = Π_i σ(I_i β_c w_m·ψ_{γ_c,i}) / Σ_c' Π_i σ(I_i β_c' w_m·ψ_{γ_c',i})`
    /// (the cells equally likely a priori), so that the joint posterior is
    /// `p(w, c | D) ≈ Σ_m π_m δ(w − w_m) q_mc`. The `q_mc` are written to the arena's
    /// cell-posterior scratch (`M·K` floats; nothing else changes).
    ///
    /// Cost: one [`GridPosterior::cell_log_likelihoods`] per particle (`M·n·G` dot products
    /// and `M·n·CELLS` log-sigmoids for `n` stored answers) and `M·CELLS` exponentials.
    ///
    /// # Errors
    /// As [`SampleSet::new`] (not in practice: the particles are finite and their weights
    /// normalised).
    pub fn answer_model(&mut self) -> Result<AnswerModel<'_>> {
        let cfg = self.st.cfg;
        let (d, m) = (cfg.dim, cfg.samples);
        let mut list = [(0usize, 0.0f32); CELLS];
        let mut k = 0usize;
        for (i, &on) in self.cells.iter().enumerate() {
            let scale = BETA_SCALES.get(i % BETA_CELLS).copied().unwrap_or(1.0);
            if let (true, Some(slot)) = (on, list.get_mut(k)) {
                *slot = (i / BETA_CELLS, scale);
                k += 1;
            }
        }
        let at = self.particles_at() + m * (d + 3) + 2 * d * d;
        if k == 0 || k > cfg.model.cell_count() {
            return Err(Error::InvalidArgument);
        }
        let mut w = [0.0f32; MAX_DIM];
        let w = w.get_mut(..d).ok_or(Error::InvalidArgument)?;
        let mut ll = [0.0f32; CELLS];
        for j in 0..m {
            crate::math::copy_prefix(w, self.samples().get(j * d..(j + 1) * d).unwrap_or(&[]));
            self.cell_log_likelihoods(w, &mut ll);
            let lse = logsumexp(&ll);
            let row = self
                .arena
                .get_mut(at + j * k..at + (j + 1) * k)
                .ok_or(Error::BufferTooSmall)?;
            let on = ll.iter().zip(&self.cells).filter(|(_, &c)| c);
            for (q, (&l, _)) in row.iter_mut().zip(on) {
                *q = if lse.is_finite() {
                    crate::math::exp::exp(l - lse)
                } else {
                    1.0 / k as f32
                };
            }
        }
        let set = SampleSet::new(self.samples(), self.weights(), d, cfg.beta)?;
        Ok(AnswerModel {
            set,
            cell_post: self.region(at, m * k),
            cells: list,
            count: k,
        })
    }

    /// Posterior mean of `w` into `out` (`d` floats).
    ///
    /// # Errors
    /// As [`metrics::weighted_mean`].
    pub fn mean(&self, out: &mut [f32]) -> Result<()> {
        metrics::weighted_mean(self.samples(), self.weights(), self.st.cfg.dim, out)
    }

    /// Posterior covariance of `w`, row-major `d × d` into `out`.
    ///
    /// # Errors
    /// As [`metrics::covariance`].
    pub fn covariance(&self, out: &mut [f32]) -> Result<()> {
        metrics::covariance(self.samples(), self.weights(), self.st.cfg.dim, out)
    }

    /// Posterior weights `P(c | D)` of the cells (`γ`-major, module documentation), averaged
    /// over the particles; they sum to 1 (0 for the cells outside the model).
    pub fn cell_weights(&self, out: &mut [f32; CELLS]) {
        *out = [0.0; CELLS];
        let d = self.st.cfg.dim;
        let mut cells = [0.0f32; CELLS];
        for (w, &p) in self.samples().chunks_exact(d.max(1)).zip(self.weights()) {
            self.cell_log_likelihoods(w, &mut cells);
            let lse = logsumexp(&cells);
            for (o, &l) in out.iter_mut().zip(&cells) {
                *o += p * crate::math::exp::exp(l - lse);
            }
        }
    }

    /// Goodness `m` (thesis eq. 6.1) of the particles against `w_true`.
    ///
    /// # Errors
    /// As [`metrics::goodness`].
    pub fn goodness(&self, w_true: &[f32]) -> Result<f32> {
        metrics::goodness(self.samples(), self.weights(), self.st.cfg.dim, w_true)
    }

    /// Alignment `cos(E[w], w_true)` of the particles.
    ///
    /// # Errors
    /// As [`metrics::alignment`].
    pub fn alignment(&self, w_true: &[f32]) -> Result<f32> {
        metrics::alignment(self.samples(), self.weights(), self.st.cfg.dim, w_true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec;
    use std::vec::Vec;

    const T: usize = 30;

    fn config(model: UserModel, m: usize, cap: usize, beta: f32) -> GridConfig {
        GridConfig {
            model,
            dim: 2,
            samples: m,
            capacity: cap,
            beta,
        }
    }

    /// Per-step features of `n` answers (2-D, two trajectories of `T` steps each), their `G`
    /// discounted differences and the answers of a myopic user (γ = 0.9, rationality
    /// 2·base) with hidden `w_true`.
    #[allow(clippy::type_complexity)]
    fn data(
        n: usize,
        seed: u64,
    ) -> (
        Vec<(Vec<f32>, Vec<f32>)>,
        Vec<[f32; GAMMA_CELLS * 2]>,
        Vec<Answer>,
    ) {
        let mut rng = Rng::from_seed(seed);
        let w_true = [0.6f32, -0.8];
        let (mut steps, mut psis, mut answers) = (vec![], vec![], vec![]);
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
            steps.push((a, b));
        }
        (steps, psis, answers)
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
    fn models_select_their_cells() {
        assert_eq!(UserModel::Summing.cells(), None);
        let count = |m: UserModel| m.cells().unwrap().iter().filter(|&&c| c).count();
        assert_eq!(count(UserModel::GammaBeta), CELLS);
        assert_eq!(count(UserModel::Gamma), GAMMA_CELLS);
        assert_eq!(count(UserModel::Beta), BETA_CELLS);
        // γ alone: s = 1 (index 1) in every γ row; β alone: the γ = 1 row.
        let g = UserModel::Gamma.cells().unwrap();
        assert!((0..GAMMA_CELLS).all(|r| g[r * BETA_CELLS + 1]));
        let b = UserModel::Beta.cells().unwrap();
        assert!((0..BETA_CELLS).all(|s| b[CELLS - BETA_CELLS + s]));
        for id in 0..4 {
            assert_eq!(UserModel::from_u32(id).unwrap().code(), id);
        }
        assert_eq!(UserModel::from_u32(4), None);
        // A known γ: the single cell (γ_g, s = 1); no C id; outside the grid no cells.
        for (g, &gamma) in GAMMAS.iter().enumerate() {
            let m = UserModel::known_gamma(gamma).unwrap();
            assert_eq!(m, UserModel::KnownGamma(GammaCell::ALL[g]));
            assert_eq!((count(m), m.cell_count()), (1, 1));
            assert!(m.cells().unwrap()[g * BETA_CELLS + 1]);
            assert_eq!(m.code(), 4 + g as u32);
            assert_eq!(UserModel::from_u32(m.code()), None);
            assert!(m.name().ends_with(&std::format!("={gamma}")));
        }
        assert_eq!(UserModel::known_gamma(0.97), None);
        // One fully initialised byte (see `GammaCell`).
        assert_eq!(core::mem::size_of::<UserModel>(), 1);
    }

    /// A known γ is the γ model restricted to its cell: the same particles, weights and
    /// likelihood bit for bit as [`UserModel::Gamma`] with only the cell `(γ, s = 1)`, and
    /// all of the cell weight on it.
    #[test]
    fn known_gamma_is_the_gamma_model_on_one_cell() {
        let (_, psis, answers) = data(16, 9);
        let known = config(UserModel::KnownGamma(GammaCell::G099), 64, 16, 1.0);
        let gamma = config(UserModel::Gamma, 64, 16, 1.0);
        assert_eq!(
            known.floats_needed(),
            16 * (GAMMA_CELLS * 2 + 1) + 64 * (2 + 3 + 1) + 8
        );
        let (mut x, mut y) = (
            vec![0.0f32; known.floats_needed()],
            vec![0.0f32; gamma.floats_needed()],
        );
        let mut only = [false; CELLS];
        only[3 * BETA_CELLS + 1] = true;
        let mut p = GridPosterior::new(known, &mut x, 6).unwrap();
        let mut q = GridPosterior::new(gamma, &mut y, 6)
            .unwrap()
            .with_cells(only);
        for (psi, &a) in psis.iter().zip(&answers) {
            p.update(psi, a).unwrap();
            q.update(psi, a).unwrap();
        }
        let bits = |s: &[f32]| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(p.samples()), bits(q.samples()));
        assert_eq!(bits(p.weights()), bits(q.weights()));
        let mut cells = [0.0f32; CELLS];
        p.cell_weights(&mut cells);
        assert!((cells[3 * BETA_CELLS + 1] - 1.0).abs() < 1e-5);
        assert_eq!(cells.iter().filter(|&&c| c != 0.0).count(), 1);
        let am = p.answer_model().unwrap();
        assert_eq!(am.cells(), &[(3, 1.0)]);
        assert!(am.cell_posteriors().iter().all(|&c| c == 1.0));
    }

    #[test]
    fn bad_answers_change_nothing() {
        let cfg = config(UserModel::GammaBeta, 64, 2, 1.0);
        // The documented footprint: C·(G·d + 1) + M·(d + 3 + K) + 2·d² floats.
        assert_eq!(
            cfg.floats_needed(),
            2 * (GAMMA_CELLS * 2 + 1) + 64 * (2 + 3 + CELLS) + 8
        );
        let gamma = GridConfig {
            model: UserModel::Gamma,
            ..cfg
        };
        assert_eq!(
            gamma.floats_needed(),
            2 * (GAMMA_CELLS * 2 + 1) + 64 * (2 + 3 + GAMMA_CELLS) + 8
        );
        let mut short = vec![0.0f32; cfg.floats_needed() - 1];
        assert!(matches!(
            GridPosterior::new(cfg, &mut short, 3),
            Err(Error::BufferTooSmall)
        ));
        assert!(short.iter().all(|&v| v == 0.0));
        let summing = GridConfig {
            model: UserModel::Summing,
            ..cfg
        };
        assert_eq!(summing.validate(), Err(Error::InvalidArgument));
        let mut arena = vec![0.0f32; cfg.floats_needed()];
        let mut p = GridPosterior::new(cfg, &mut arena, 3).unwrap();
        let psi = [0.5f32; GAMMA_CELLS * 2];
        let before = (p.state().clone(), p.arena.to_vec());
        let unchanged = |p: &GridPosterior<'_>| {
            assert_eq!(p.state(), &before.0);
            assert_eq!(
                p.arena.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                before.1.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
        };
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
        assert_eq!(p.update_many(&[], &[]), Err(Error::InvalidArgument));
        let (a, b) = (vec![1.0f32; 6], vec![0.5f32; 5]);
        assert_eq!(
            p.update_steps(&[Answer::PreferA], |_| Some((&a[..], &b[..]))),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            p.update_steps(&[Answer::PreferA], |_| None),
            Err(Error::DimensionMismatch)
        );
        unchanged(&p);
        p.update(&psi, Answer::PreferA).unwrap();
        p.update(&psi, Answer::PreferB).unwrap();
        let full = (p.state().clone(), p.samples().to_vec());
        assert_eq!(
            p.update(&psi, Answer::PreferA),
            Err(Error::CapacityExceeded)
        );
        assert_eq!((p.state().clone(), p.samples().to_vec()), full);
    }

    /// Per-step features through [`GridPosterior::update_steps`] give the bits of their
    /// discounted differences through [`GridPosterior::update_many`].
    #[test]
    fn steps_equal_their_discounted_differences() {
        let (steps, psis, answers) = data(12, 4);
        let cfg = config(UserModel::Gamma, 128, 12, 1.0);
        let (mut x, mut y) = (
            vec![0.0f32; cfg.floats_needed()],
            vec![0.0f32; cfg.floats_needed()],
        );
        let mut p = GridPosterior::new(cfg, &mut x, 8).unwrap();
        let mut q = GridPosterior::new(cfg, &mut y, 8).unwrap();
        for k in (0..12).step_by(3) {
            let batch: Vec<f32> = psis[k..k + 3].iter().flatten().copied().collect();
            p.update_many(&batch, &answers[k..k + 3]).unwrap();
            let pick = |j: usize| steps.get(k + j).map(|(a, b)| (&a[..], &b[..]));
            q.check_steps(&answers[k..k + 3], pick).unwrap();
            q.update_steps(&answers[k..k + 3], pick).unwrap();
        }
        assert_eq!(p.state(), q.state());
        let bits = |s: &[f32]| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(p.arena), bits(q.arena));
    }

    /// With only the cell (γ = 1, s = 1) the model is the thesis' summing likelihood
    /// (eq. 5.7 over the store, [`super::super::evidence::EvidenceView::log_likelihood`]) and
    /// the other cells get weight 0.
    #[test]
    fn one_cell_is_the_summing_model() {
        let (_, psis, answers) = data(6, 2);
        let cfg = config(UserModel::GammaBeta, 64, 8, 1.5);
        let mut arena = vec![0.0f32; cfg.floats_needed()];
        let mut only = [false; CELLS];
        only[CELLS - BETA_CELLS + 1] = true;
        let mut p = GridPosterior::new(cfg, &mut arena, 1)
            .unwrap()
            .with_cells(only);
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
        p.cell_weights(&mut cells);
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
    /// weights of the discounts and of the rationalities, and all 25 cell weights; and for γ
    /// alone ([`UserModel::Gamma`]) the mean and the five γ weights.
    #[test]
    fn matches_the_exact_posterior_on_a_grid() {
        const N: usize = 20;
        let (_, psis, answers) = data(N, 11);
        for model in [UserModel::GammaBeta, UserModel::Gamma] {
            let on = model.cells().unwrap();
            let cfg = config(model, 4096, N, 1.0);
            let mut arena = vec![0.0f32; cfg.floats_needed()];
            let mut p = GridPosterior::new(cfg, &mut arena, 5).unwrap();
            // The first answers as one 8-answer batch, the others one by one.
            let batch: Vec<f32> = psis[..8].iter().flatten().copied().collect();
            p.update_many(&batch, &answers[..8]).unwrap();
            for (psi, &a) in psis.iter().zip(&answers).skip(8) {
                p.update(psi, a).unwrap();
            }
            let (mut mean, mut cells) = ([0.0f32; 2], [0.0f32; CELLS]);
            p.mean(&mut mean).unwrap();
            p.cell_weights(&mut cells);
            // Exact: w on a square grid of spacing h inside the disc, cell log-likelihoods in
            // f64.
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
                    let lik: Vec<f64> = l
                        .iter()
                        .zip(&on)
                        .map(|(x, &c)| if c { x.exp() } else { 0.0 })
                        .collect();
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
                    "{model:?}: mean {mean:?} exact {exact_mean:?}"
                );
            }
            let mut worst = 0.0f64;
            for (c, &e) in cells.iter().zip(&exact_cells) {
                worst = worst.max((*c as f64 - e).abs());
            }
            assert!(
                worst < 0.01,
                "{model:?}: cells {cells:?} exact {exact_cells:?}"
            );
            for g in 0..GAMMA_CELLS {
                let got: f32 = cells[g * BETA_CELLS..(g + 1) * BETA_CELLS].iter().sum();
                let want: f64 = exact_cells[g * BETA_CELLS..(g + 1) * BETA_CELLS]
                    .iter()
                    .sum();
                assert!(
                    (got as f64 - want).abs() < 0.015,
                    "{model:?}: γ cell {g}: {got} vs {want}"
                );
            }
            for b in 0..BETA_CELLS {
                let got: f32 = (0..GAMMA_CELLS).map(|g| cells[g * BETA_CELLS + b]).sum();
                let want: f64 = (0..GAMMA_CELLS)
                    .map(|g| exact_cells[g * BETA_CELLS + b])
                    .sum();
                assert!(
                    (got as f64 - want).abs() < 0.015,
                    "{model:?}: β cell {b}: {got} vs {want}"
                );
            }
            // The data were made by γ = 0.9 at 2× base rationality: the exact posterior must
            // put more weight on γ = 0.9 than on γ = 1 (else the test would not discriminate).
            let g_first: f64 = exact_cells[..BETA_CELLS].iter().sum();
            let g_last: f64 = exact_cells[CELLS - BETA_CELLS..].iter().sum();
            eprintln!("{model:?}: mean {mean:?} exact {exact_mean:?}; γ=0.9 {g_first:.3} γ=1 {g_last:.3}; worst cell error {worst:.4}");
            assert!(g_first > g_last);
        }
    }
}
