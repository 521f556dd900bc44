//! Driving from a learned reward (thesis section 6.2.3): the policy optimiser of Algorithm 3
//! ("the same method as described in 4.4") with the cost minus the expected learned return
//! of the rollout's resampled particles, `w` e.g. the posterior mean of a reward learnt from
//! preference answers ([`crate::learn::Learner::mean`]) and `φ` the per-step features of
//! section 6.2 ([`Features`]) on the scenario's road:
//!
//! `J(θ) = −(1/K) Σ_k Σ_{t=1..H} S_t^{(k)} w·φ(x_t^{(k)}, npc_t)`.
//!
//! **Termination** ([`Termination`]). In ConSim an episode ends at a collision, and the
//! return the policies are compared on (section 6.2.3's "optimize the reward function")
//! is the reward summed until the episode ends; the model's particle rollout never ends.
//! With [`Termination::Collision`] each particle is still running at step `t` with the
//! probability `S_t = Π_{s<t} (1 − φ_col(x_s))`, the thesis' own collision feature (feature
//! 5 of section 6.2: the NPC's Gaussian in the ego's heading frame, 1 when the centres
//! coincide, 0.25 at the boxes' contact distance) read as the per-step probability that the
//! episode ends in a collision; no new constant. [`Termination::None`] (`S_t = 1`) is the
//! plain expected reward of the un-ended rollout, kept for comparison: on it a policy that
//! drives *through* the NPC pays the collision weight for a few steps only.
//!
//! **State.** The first four state dimensions are the ego's `[x, y, θ, v]` (every
//! [`crate::sim::Observation`]); the others (the NPC's coordinates) are not used. The NPC
//! state at step `t` is the caller's `npc` row `t` — the scripted NPC's trajectory from the
//! scenario's start (the overtaking observation `[x, y, θ, v, y_npc]` lacks the NPC's `x`,
//! so it cannot come from the particle). This holds while the NPC does not react to the ego
//! (its IDM leader is then the road, not the ego).
//!
//! **Gradient.** Per particle the return-to-go `G_t = r_t + (1 − h_t) G_{t+1}`, `G_{H+1} = 0`
//! (`r_t = w·φ_t`, `h_t` the hazard: `φ_col` or 0) gives `J = −(1/K) Σ_k G_1^{(k)}` and
//! `g_t = ∂J/∂x_t = −(1/K) S_t (∂r_t/∂x − G_{t+1} ∂h_t/∂x)` ([`Features::gradient`], the
//! active road branch). The particles are `x = μ_t + L_t z`, `Σ_t = L_t L_tᵀ` (the rollout's
//! resampling; its reported covariance includes any jitter it added), so `∂J/∂μ_t = Σ_k g`,
//! `L̄_t = lower(Σ_k g zᵀ)` with `z = L_t⁻¹(x − μ_t)`, and `∂J/∂Σ_t` the Cholesky adjoint of
//! `L̄_t` ([`cholesky_backward`]). Step 0 does not depend on the policy and is left out.

use crate::bnn::model::{carve, MAX_STATE};
use crate::error::ensure_finite;
use crate::features::{FeatureMap, Features, COLLISION, FEATURES};
use crate::math::{copy_prefix, linalg};
use crate::road::Road;
use crate::rollout::tape::cholesky_backward;
use crate::sim::vehicle::{Action, State, STATE_DIM};
use crate::{Error, Result};

/// The five thesis features do not depend on the action ([`Features::phi`]).
const NO_ACTION: Action = Action::new(0.0, 0.0);

/// Whether a predicted particle's return ends at a collision (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Termination {
    /// `S_t = 1`: the reward of every step counts (the un-ended model rollout).
    None,
    /// `S_t = Π_{s<t} (1 − φ_col(x_s))`: ConSim's episode end at a collision, smoothed by
    /// the collision feature.
    Collision,
}

impl Termination {
    /// The per-step hazard `h` of features `phi` and whether it depends on the state.
    fn hazard(self, phi: &[f32; FEATURES]) -> (f32, bool) {
        match self {
            Termination::None => (0.0, false),
            Termination::Collision => (phi[COLLISION].clamp(0.0, 1.0), true),
        }
    }
}

/// Minus the expected learned return of a particle rollout (module docs).
#[derive(Clone, Copy, Debug)]
pub struct RewardCost<'a> {
    road: &'a Road,
    map: FeatureMap,
    w: [f32; FEATURES],
    npc: &'a [f32],
    steps: usize,
    termination: Termination,
}

impl<'a> RewardCost<'a> {
    /// The cost of reward weights `w` on `features`' road, with the NPC's states
    /// `[x, y, θ, v]` of steps `0..steps` in `npc` (`steps × 4`); `steps = H + 1`:
    /// [`RewardCost::on_road`] with the features' road and map.
    ///
    /// # Errors
    /// As [`RewardCost::on_road`].
    pub fn new(
        features: &'a Features,
        w: [f32; FEATURES],
        npc: &'a [f32],
        steps: usize,
        termination: Termination,
    ) -> Result<Self> {
        RewardCost::on_road(features.road(), *features.map(), w, npc, steps, termination)
    }

    /// The cost of reward weights `w` of the feature map `map` on a borrowed `road` (e.g. a
    /// world's own: no ~1.9 KB copy of a road on the stack), with the NPC's states
    /// `[x, y, θ, v]` of steps `0..steps` in `npc` (`steps × 4`); `steps = H + 1`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `steps == 0`; [`Error::DimensionMismatch`] for a
    /// wrong `npc` length; [`Error::NonFinite`] for NaN/∞ in `w` or `npc`.
    pub fn on_road(
        road: &'a Road,
        map: FeatureMap,
        w: [f32; FEATURES],
        npc: &'a [f32],
        steps: usize,
        termination: Termination,
    ) -> Result<Self> {
        if steps == 0 {
            return Err(Error::InvalidArgument);
        }
        if Some(npc.len()) != steps.checked_mul(STATE_DIM) {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(&w)?;
        ensure_finite(npc)?;
        Ok(RewardCost {
            road,
            map,
            w,
            npc,
            steps,
            termination,
        })
    }

    /// Work floats of [`RewardCost::evaluate`] for state dimension `d` and `steps` steps:
    /// `4 D² + steps + 1` (two Cholesky factors, the adjoint's scratch, one particle's
    /// return-to-go).
    pub const fn work_floats(d: usize, steps: usize) -> usize {
        4 * d * d + steps + 1
    }

    /// `J` for the particles `(steps × K × D)` resampled from the moments `means`
    /// (`steps × D`) and `covs` (`steps × D²`); with `grad`, `∂J/∂μ_t`, `∂J/∂Σ_t` in the same
    /// layouts (step 0 zero). `work`: [`RewardCost::work_floats`] floats. Particles are
    /// summed in order, each particle's steps backwards (its return-to-go); bounded work:
    /// three feature evaluations and two Cholesky solves per particle and step.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `k == 0`, `d < 4` or `d` above the model's largest
    /// state; [`Error::DimensionMismatch`] / [`Error::BufferTooSmall`] for wrong lengths;
    /// [`Error::NonFinite`] for NaN/∞ particles or a non-finite result;
    /// [`Error::NotPositiveDefinite`] if a covariance does not factor (gradient only).
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &self,
        means: &[f32],
        covs: &[f32],
        particles: &[f32],
        k: usize,
        d: usize,
        grad: Option<(&mut [f32], &mut [f32])>,
        work: &mut [f32],
    ) -> Result<f32> {
        if k == 0 || !(STATE_DIM..=MAX_STATE).contains(&d) {
            return Err(Error::InvalidArgument);
        }
        let (n, dd) = (self.steps, d * d);
        if means.len() != n * d || covs.len() != n * dd || particles.len() != n * k * d {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(particles)?;
        let w = work
            .get_mut(..RewardCost::work_floats(d, n))
            .ok_or(Error::BufferTooSmall)?;
        let (l, r) = carve(w, dd)?;
        let (lbar, r) = carve(r, dd)?;
        let (w1, r) = carve(r, dd)?;
        let (w2, to_go) = carve(r, dd)?;
        let mut grad = grad;
        if let Some((gm, gs)) = grad.as_mut() {
            if gm.len() != n * d || gs.len() != n * dd {
                return Err(Error::DimensionMismatch);
            }
            gm.iter_mut().chain(gs.iter_mut()).for_each(|v| *v = 0.0);
        }
        let inv_k = 1.0 / k as f32;
        let mut j = 0.0f32;
        for p in 0..k {
            let x_at = |t: usize| particles.get((t * k + p) * d..(t * k + p + 1) * d);
            // Return-to-go G_t, t = H..1 (to_go[t]; to_go[n] = G_{H+1} = 0).
            to_go.iter_mut().for_each(|v| *v = 0.0);
            for t in (1..n).rev() {
                let x = x_at(t).ok_or(Error::DimensionMismatch)?;
                let phi = self.phi(x, t)?;
                let (h, _) = self.termination.hazard(&phi);
                let next = to_go.get(t + 1).copied().unwrap_or(0.0);
                if let Some(o) = to_go.get_mut(t) {
                    *o = dot(&self.w, &phi) + (1.0 - h) * next;
                }
            }
            j -= inv_k * to_go.get(1).copied().unwrap_or(0.0);
            let Some((gm, gs)) = grad.as_mut() else {
                continue;
            };
            // g_t = −(1/K) S_t (∂r_t/∂x − G_{t+1} ∂h_t/∂x), accumulated into ∂J/∂μ_t and
            // L̄_t (held in ∂J/∂Σ_t's rows until every particle is in).
            let mut alive = 1.0f32;
            for t in 1..n {
                let x = x_at(t).ok_or(Error::DimensionMismatch)?;
                let (phi, jac) = self.map.gradient(
                    self.road,
                    &self.state(x, 0, d),
                    &NO_ACTION,
                    &self.npc_at(t),
                )?;
                let (h, depends) = self.termination.hazard(&phi);
                let next = to_go.get(t + 1).copied().unwrap_or(0.0);
                let mut g = [0.0f32; MAX_STATE];
                for (f, row) in jac.iter().enumerate() {
                    let mut c = self.w.get(f).copied().unwrap_or(0.0);
                    if depends && f == COLLISION {
                        c -= next;
                    }
                    for (gi, jv) in g.iter_mut().zip(row) {
                        *gi -= inv_k * alive * c * jv;
                    }
                }
                alive *= 1.0 - h;
                let mu = means
                    .get(t * d..(t + 1) * d)
                    .ok_or(Error::DimensionMismatch)?;
                let cov = covs
                    .get(t * dd..(t + 1) * dd)
                    .ok_or(Error::DimensionMismatch)?;
                linalg::cholesky(cov, d, l)?;
                let mut z = [0.0f32; MAX_STATE];
                let zv = z.get_mut(..d).ok_or(Error::DimensionMismatch)?;
                for ((o, a), b) in zv.iter_mut().zip(x).zip(mu) {
                    *o = a - b;
                }
                linalg::solve_lower(l, d, zv)?;
                let gm_t = gm.get_mut(t * d..(t + 1) * d).unwrap_or(&mut []);
                let lb_t = gs.get_mut(t * dd..(t + 1) * dd).unwrap_or(&mut []);
                for (i, gi) in g.iter().take(d).enumerate() {
                    if let Some(o) = gm_t.get_mut(i) {
                        *o += gi;
                    }
                    for (jj, zj) in zv.iter().take(i + 1).enumerate() {
                        if let Some(o) = lb_t.get_mut(i * d + jj) {
                            *o += gi * zj;
                        }
                    }
                }
            }
        }
        if !j.is_finite() {
            return Err(Error::NonFinite);
        }
        if let Some((gm, gs)) = grad {
            for t in 1..n {
                let cov = covs
                    .get(t * dd..(t + 1) * dd)
                    .ok_or(Error::DimensionMismatch)?;
                let gs_t = gs
                    .get_mut(t * dd..(t + 1) * dd)
                    .ok_or(Error::DimensionMismatch)?;
                // Both are `dd` floats (carved and sliced above).
                copy_prefix(lbar, gs_t);
                linalg::cholesky(cov, d, l)?;
                cholesky_backward(l, lbar, d, w1, w2, gs_t)?;
            }
            ensure_finite(gm)?;
            ensure_finite(gs)?;
        }
        Ok(j)
    }

    /// φ of the particle `x` (its ego dimensions) beside the NPC of step `t`.
    fn phi(&self, x: &[f32], t: usize) -> Result<[f32; FEATURES]> {
        let d = x.len();
        self.map
            .phi(self.road, &self.state(x, 0, d), &NO_ACTION, &self.npc_at(t))
    }

    /// The NPC's state at step `t`.
    fn npc_at(&self, t: usize) -> State {
        self.state(self.npc, t, STATE_DIM)
    }

    /// The ego (or NPC) state in the first four floats of row `t` of `rows` (`stride` wide).
    fn state(&self, rows: &[f32], t: usize, stride: usize) -> State {
        let at = |i: usize| rows.get(t * stride + i).copied().unwrap_or(0.0);
        State::new(at(0), at(1), at(2), at(3))
    }
}

fn dot(a: &[f32; FEATURES], b: &[f32; FEATURES]) -> f32 {
    let mut s = 0.0f32;
    for (x, y) in a.iter().zip(b) {
        s += x * y;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    /// Particles `μ + L z` of fixed `z` for one step of a 5-D state.
    fn particles(mu: &[f32], cov: &[f32], z: &[[f32; 5]]) -> Vec<f32> {
        let d = 5;
        let mut l = vec![0.0; 25];
        linalg::cholesky(cov, d, &mut l).unwrap();
        let mut out = vec![0.0; 5 * z.len()];
        for (o, zk) in out.chunks_exact_mut(d.max(1)).zip(z) {
            linalg::lower_mul(&l, d, zk, o).unwrap();
            for (a, m) in o.iter_mut().zip(mu) {
                *a += m;
            }
        }
        out
    }

    const W: [f32; FEATURES] = [-0.4, 0.6, -0.65, 0.15, -0.15];

    fn zs() -> Vec<[f32; 5]> {
        (0..6)
            .map(|k| {
                let s = k as f32;
                [
                    (0.7 * s).sin(),
                    (1.3 * s + 0.2).cos(),
                    (0.4 * s - 1.0).sin(),
                    (2.1 * s).cos() * 0.8,
                    (0.9 * s).sin(),
                ]
            })
            .collect()
    }

    fn cov1() -> [f32; 25] {
        let mut c = [0.0f32; 25];
        for i in 0..5 {
            c[i * 5 + i] = [1.0, 0.3, 0.01, 0.5, 0.2][i];
        }
        c[1] = 0.1;
        c[5] = 0.1;
        c[2 * 5 + 1] = 0.01;
        c[5 + 2] = 0.01;
        c
    }

    /// Three steps on overtaking: step 0 (ignored), step 1 (moments varied) right behind the
    /// NPC so the collision hazard is large, step 2 (fixed particles) whose reward the
    /// hazard of step 1 discounts. The NPC is at (30, 0) then (31, 0).
    struct Setup {
        f: Features,
        npc: [f32; 12],
        later: Vec<f32>,
    }

    impl Setup {
        fn new() -> Setup {
            let f = Features::new(&Scenario::Overtaking.config()).unwrap();
            let npc = [
                0.0, 0.0, 0.0, 0.0, 30.0, 0.0, 0.0, 10.0, 31.0, 0.0, 0.0, 10.0,
            ];
            let later = particles(&[28.0, 0.8, 0.02, 12.0, 0.0], &cov1(), &zs());
            Setup { f, npc, later }
        }

        fn eval(
            &self,
            term: Termination,
            mu: &[f32],
            cov: &[f32],
            grad: Option<(&mut [f32], &mut [f32])>,
        ) -> f32 {
            let cost = RewardCost::new(&self.f, W, &self.npc, 3, term).unwrap();
            let mut means = vec![0.0f32; 15];
            let mut covs = vec![0.0f32; 75];
            means[5..10].copy_from_slice(mu);
            covs[..25].copy_from_slice(&cov1());
            covs[25..50].copy_from_slice(cov);
            covs[50..].copy_from_slice(&cov1());
            let mut p = particles(&[0.0; 5], &cov1(), &zs());
            p.extend(particles(mu, cov, &zs()));
            p.extend(&self.later);
            let mut work = vec![0.0; RewardCost::work_floats(5, 3)];
            cost.evaluate(&means, &covs, &p, 6, 5, grad, &mut work)
                .unwrap()
        }
    }

    const MU1: [f32; 5] = [25.0, 0.6, 0.05, 11.0, 0.0];

    /// `J` against a direct sum in f64: `−(1/K) Σ_k Σ_t Π_{s<t}(1 − φ_col) w·φ_t`, and the
    /// plain expected reward without termination.
    #[test]
    fn cost_is_the_survival_weighted_expected_reward() {
        let s = Setup::new();
        let mut p1 = particles(&MU1, &cov1(), &zs());
        p1.extend(&s.later);
        let (mut plain, mut ended) = (0.0f64, 0.0f64);
        for k in 0..6 {
            let mut alive = 1.0f64;
            for t in 1..3 {
                let x = &p1[((t - 1) * 6 + k) * 5..][..4];
                let n = &s.npc[t * 4..t * 4 + 4];
                let phi =
                    s.f.phi(
                        &State::new(x[0], x[1], x[2], x[3]),
                        &NO_ACTION,
                        &State::new(n[0], n[1], n[2], n[3]),
                    )
                    .unwrap();
                let r: f64 = phi.iter().zip(W).map(|(a, b)| (*a as f64) * b as f64).sum();
                plain -= r / 6.0;
                ended -= alive * r / 6.0;
                alive *= 1.0 - phi[COLLISION] as f64;
            }
        }
        let c = cov1();
        let jn = s.eval(Termination::None, &MU1, &c, None) as f64;
        let jc = s.eval(Termination::Collision, &MU1, &c, None) as f64;
        assert!((jn - plain).abs() <= 1e-5 * plain.abs(), "{jn} vs {plain}");
        assert!((jc - ended).abs() <= 1e-5 * ended.abs(), "{jc} vs {ended}");
        // The hazard is felt: step 1 is within a car length of the NPC.
        assert!(jc > jn + 0.05, "{jc} vs {jn}");
    }

    /// ∂J/∂μ and ∂J/∂Σ against central differences of `J(μ, Σ)` with the same `z` (f64
    /// differences of f32 evaluations), with and without termination.
    #[test]
    fn gradient_matches_finite_differences_of_the_moments() {
        let s = Setup::new();
        let c1 = cov1();
        for term in [Termination::None, Termination::Collision] {
            let (mut gm, mut gs) = (vec![0.0f32; 15], vec![0.0f32; 75]);
            let j = s.eval(term, &MU1, &c1, Some((&mut gm, &mut gs)));
            assert_eq!(j, s.eval(term, &MU1, &c1, None));
            assert!(gm[..5].iter().chain(&gs[..25]).all(|v| *v == 0.0));
            let h = 1e-3f32;
            for i in 0..5 {
                let (mut a, mut b) = (MU1, MU1);
                a[i] += h;
                b[i] -= h;
                let fd = (s.eval(term, &a, &c1, None) as f64 - s.eval(term, &b, &c1, None) as f64)
                    / (2.0 * h as f64);
                let g = gm[5 + i] as f64;
                assert!(
                    (fd - g).abs() <= 2e-2 * g.abs().max(1e-2),
                    "{term:?} μ_{i}: {g} vs {fd}"
                );
            }
            // Σ: a symmetric perturbation of (i, j) moves Σ_ij and Σ_ji, so the difference
            // is ∂J/∂Σ_ij + ∂J/∂Σ_ji (the diagonal once).
            for i in 0..5 {
                for jj in 0..=i {
                    let (mut a, mut b) = (c1, c1);
                    for (m, e) in [(&mut a, h), (&mut b, -h)] {
                        m[i * 5 + jj] += e;
                        if i != jj {
                            m[jj * 5 + i] += e;
                        }
                    }
                    let fd = (s.eval(term, &MU1, &a, None) as f64
                        - s.eval(term, &MU1, &b, None) as f64)
                        / (2.0 * h as f64);
                    let mut g = gs[25 + i * 5 + jj] as f64;
                    if i != jj {
                        g += gs[25 + jj * 5 + i] as f64;
                    }
                    assert!(
                        (fd - g).abs() <= 2e-2 * g.abs().max(5e-2),
                        "{term:?} Σ_{i}{jj}: {g} vs {fd}"
                    );
                }
            }
            // The NPC's dimension (5th) carries no reward.
            assert_eq!(gm[9], 0.0);
        }
    }

    #[test]
    fn bad_input_is_rejected() {
        let sc = Scenario::Overtaking.config();
        let f = Features::new(&sc).unwrap();
        let w = [0.1f32; FEATURES];
        let npc = [0.0f32; 8];
        let t = Termination::Collision;
        assert_eq!(
            RewardCost::new(&f, w, &npc, 3, t).err(),
            Some(Error::DimensionMismatch)
        );
        assert_eq!(
            RewardCost::new(&f, w, &npc, 0, t).err(),
            Some(Error::InvalidArgument)
        );
        let mut nan = w;
        nan[2] = f32::NAN;
        assert_eq!(
            RewardCost::new(&f, nan, &npc, 2, t).err(),
            Some(Error::NonFinite)
        );
        let c = RewardCost::new(&f, w, &npc, 2, t).unwrap();
        let mut p = vec![0.0f32; 2 * 3 * 5];
        p[17] = f32::INFINITY;
        let mut work = vec![0.0; 110];
        assert_eq!(
            c.evaluate(&[0.0; 10], &[0.0; 50], &p, 3, 5, None, &mut work),
            Err(Error::NonFinite)
        );
        assert_eq!(
            c.evaluate(&[0.0; 10], &[0.0; 50], &p[..20], 3, 5, None, &mut work),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            c.evaluate(
                &[0.0; 8],
                &[0.0; 32],
                &[0.0; 24],
                3,
                4,
                None,
                &mut work[..RewardCost::work_floats(4, 2) - 1]
            ),
            Err(Error::BufferTooSmall)
        );
    }
}
