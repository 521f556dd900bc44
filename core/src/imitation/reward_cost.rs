//! Driving from a learned reward (thesis section 6.2.3): the policy optimiser of Algorithm 3
//! with the cost `J(θ) = −Σ_{t=1..H} (1/K) Σ_k w·φ(x_t^{(k)}, npc_t)` — minus the expected
//! reward of the rollout's resampled particles, `w` e.g. the posterior mean of a reward
//! learnt from preference answers ([`crate::learn::Learner::mean`]) and `φ` the per-step
//! features of section 6.2 ([`Features`]) on the scenario's road.
//!
//! **State.** The first four state dimensions are the ego's `[x, y, θ, v]` (every
//! [`crate::sim::Observation`]); the others (the NPC's coordinates) are not used. The NPC
//! state at step `t` is the caller's `npc` row `t` — the scripted NPC's trajectory from the
//! scenario's start (the overtaking observation `[x, y, θ, v, y_npc]` lacks the NPC's `x`,
//! so it cannot come from the particle). This holds while the NPC does not react to the ego
//! (its IDM leader is then the road, not the ego).
//!
//! **Gradient.** The particles are `x_k = μ_t + L_t z_k`, `Σ_t = L_t L_tᵀ` (the rollout's
//! resampling; its reported covariance includes any jitter it added), so with
//! `g_k = −(1/K) (∂φ/∂x(x_k))ᵀ w` ([`Features::gradient`], the active road branch):
//! `∂J/∂μ_t = Σ_k g_k`, `L̄_t = lower(Σ_k g_k z_kᵀ)` with `z_k = L_t⁻¹(x_k − μ_t)`, and
//! `∂J/∂Σ_t` the Cholesky adjoint of `L̄_t` ([`cholesky_backward`]). Step 0 does not depend
//! on the policy and is left out.

use super::optimise::RolloutCost;
use crate::bnn::model::carve;
use crate::error::ensure_finite;
use crate::features::{Features, FEATURES};
use crate::math::linalg;
use crate::rollout::tape::cholesky_backward;
use crate::rollout::Rollout;
use crate::sim::vehicle::{Action, State, STATE_DIM};
use crate::{Error, Result};

/// The five thesis features do not depend on the action ([`Features::phi`]).
const NO_ACTION: Action = Action::new(0.0, 0.0);

/// Minus the expected learned reward of a particle rollout (module docs).
#[derive(Clone, Copy, Debug)]
pub struct RewardCost<'a> {
    features: &'a Features,
    w: [f32; FEATURES],
    npc: &'a [f32],
    steps: usize,
}

impl<'a> RewardCost<'a> {
    /// The cost of reward weights `w` on `features`' road, with the NPC's states
    /// `[x, y, θ, v]` of steps `0..steps` in `npc` (`steps × 4`); `steps = H + 1`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `steps == 0`; [`Error::DimensionMismatch`] for a
    /// wrong `npc` length; [`Error::NonFinite`] for NaN/∞ in `w` or `npc`.
    pub fn new(
        features: &'a Features,
        w: [f32; FEATURES],
        npc: &'a [f32],
        steps: usize,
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
            features,
            w,
            npc,
            steps,
        })
    }

    /// `J` for the particles `(steps × K × D)` resampled from the moments `means`
    /// (`steps × D`) and `covs` (`steps × D²`); with `grad`, `∂J/∂μ_t`, `∂J/∂Σ_t` in the same
    /// layouts (step 0 zero). `work`: `4 D²` floats. Steps and particles are summed in order.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `k == 0` or `d < 4`; [`Error::DimensionMismatch`] /
    /// [`Error::BufferTooSmall`] for wrong lengths; [`Error::NonFinite`] for NaN/∞ particles
    /// or a non-finite result; [`Error::NotPositiveDefinite`] if a covariance does not
    /// factor (gradient only).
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
        if k == 0 || d < STATE_DIM {
            return Err(Error::InvalidArgument);
        }
        let (n, dd) = (self.steps, d * d);
        if means.len() != n * d || covs.len() != n * dd || particles.len() != n * k * d {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(particles)?;
        let w = work.get_mut(..4 * dd).ok_or(Error::BufferTooSmall)?;
        let (l, r) = carve(w, dd)?;
        let (lbar, r) = carve(r, dd)?;
        let (w1, w2) = carve(r, dd)?;
        let mut grad = grad;
        if let Some((gm, gs)) = grad.as_mut() {
            if gm.len() != n * d || gs.len() != n * dd {
                return Err(Error::DimensionMismatch);
            }
            gm.iter_mut().chain(gs.iter_mut()).for_each(|v| *v = 0.0);
        }
        let inv_k = 1.0 / k as f32;
        let mut j = 0.0f32;
        for t in 1..n {
            let npc = self.state(self.npc, t, STATE_DIM);
            let xs = particles.get(t * k * d..(t + 1) * k * d).unwrap_or(&[]);
            let Some((gm, gs)) = grad.as_mut() else {
                for x in xs.chunks_exact(d.max(1)) {
                    let phi = self.features.phi(&self.state(x, 0, d), &NO_ACTION, &npc)?;
                    j -= inv_k * dot(&self.w, &phi);
                }
                continue;
            };
            let mu = means.get(t * d..(t + 1) * d).unwrap_or(&[]);
            let cov = covs.get(t * dd..(t + 1) * dd).unwrap_or(&[]);
            linalg::cholesky(cov, d, l)?;
            lbar.iter_mut().for_each(|v| *v = 0.0);
            let gm_t = gm.get_mut(t * d..(t + 1) * d).unwrap_or(&mut []);
            for x in xs.chunks_exact(d.max(1)) {
                let (phi, jac) = self
                    .features
                    .gradient(&self.state(x, 0, d), &NO_ACTION, &npc)?;
                j -= inv_k * dot(&self.w, &phi);
                // g = −(1/K) Jᵀ w over the ego dimensions.
                let mut g = [0.0f32; crate::bnn::model::MAX_STATE];
                for (f, row) in jac.iter().enumerate() {
                    let wf = self.w.get(f).copied().unwrap_or(0.0);
                    for (gi, jv) in g.iter_mut().zip(row) {
                        *gi -= inv_k * wf * jv;
                    }
                }
                let mut z = [0.0f32; crate::bnn::model::MAX_STATE];
                let zv = z.get_mut(..d).ok_or(Error::DimensionMismatch)?;
                for ((o, a), b) in zv.iter_mut().zip(x).zip(mu) {
                    *o = a - b;
                }
                linalg::solve_lower(l, d, zv)?;
                for (i, gi) in g.iter().take(d).enumerate() {
                    if let Some(o) = gm_t.get_mut(i) {
                        *o += gi;
                    }
                    for (jj, zj) in zv.iter().take(i + 1).enumerate() {
                        if let Some(o) = lbar.get_mut(i * d + jj) {
                            *o += gi * zj;
                        }
                    }
                }
            }
            let gs_t = gs.get_mut(t * dd..(t + 1) * dd).unwrap_or(&mut []);
            cholesky_backward(l, lbar, d, w1, w2, gs_t)?;
        }
        if !j.is_finite() {
            return Err(Error::NonFinite);
        }
        if let Some((gm, gs)) = grad {
            ensure_finite(gm)?;
            ensure_finite(gs)?;
        }
        Ok(j)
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

impl RolloutCost for RewardCost<'_> {
    fn of_rollout(
        &self,
        rollout: &Rollout,
        grad: Option<(&mut [f32], &mut [f32])>,
        work: &mut [f32],
    ) -> Result<f32> {
        let c = rollout.config();
        self.evaluate(
            rollout.means()?,
            rollout.covariances()?,
            rollout.particles()?,
            c.particles,
            c.state_dim(),
            grad,
            work,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    /// Particles `μ + L z` of fixed `z` for one step (`t = 1`) of a 5-D state.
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

    /// ∂J/∂μ and ∂J/∂Σ against central differences of `J(μ, Σ)` with the same `z` (f64
    /// differences of f32 evaluations), on overtaking beside the NPC.
    #[test]
    fn gradient_matches_finite_differences_of_the_moments() {
        let sc = Scenario::Overtaking.config();
        let f = Features::new(&sc).unwrap();
        let w = [-0.4f32, 0.6, -0.65, 0.15, -0.15];
        let npc = [0.0f32, 0.0, 0.0, 0.0, 30.0, 0.0, 0.0, 10.0];
        let cost = RewardCost::new(&f, w, &npc, 2).unwrap();
        let mu1 = [24.0f32, 1.2, 0.05, 11.0, 0.0];
        let mut cov1 = [0.0f32; 25];
        for i in 0..5 {
            cov1[i * 5 + i] = [1.0, 0.3, 0.01, 0.5, 0.2][i];
        }
        cov1[1] = 0.1;
        cov1[5] = 0.1;
        cov1[2 * 5 + 1] = 0.01;
        cov1[5 + 2] = 0.01;
        let z: Vec<[f32; 5]> = (0..6)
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
            .collect();
        let eval = |mu: &[f32], cov: &[f32], grad: Option<(&mut [f32], &mut [f32])>| {
            let mut means = vec![0.0f32; 10];
            let mut covs = vec![0.0f32; 50];
            means[5..].copy_from_slice(mu);
            covs[..25].copy_from_slice(&cov1);
            covs[25..].copy_from_slice(cov);
            let mut p = particles(&[0.0; 5], &cov1, &z);
            p.extend(particles(mu, cov, &z));
            let mut work = vec![0.0; 100];
            cost.evaluate(&means, &covs, &p, 6, 5, grad, &mut work)
                .unwrap()
        };
        let (mut gm, mut gs) = (vec![0.0f32; 10], vec![0.0f32; 50]);
        let j = eval(&mu1, &cov1, Some((&mut gm, &mut gs)));
        assert_eq!(j, eval(&mu1, &cov1, None));
        assert!(gm[..5].iter().chain(&gs[..25]).all(|v| *v == 0.0));
        let h = 1e-3f32;
        for i in 0..5 {
            let (mut a, mut b) = (mu1, mu1);
            a[i] += h;
            b[i] -= h;
            let fd =
                (eval(&a, &cov1, None) as f64 - eval(&b, &cov1, None) as f64) / (2.0 * h as f64);
            let g = gm[5 + i] as f64;
            assert!(
                (fd - g).abs() <= 2e-2 * g.abs().max(1e-2),
                "μ_{i}: {g} vs {fd}"
            );
        }
        // Σ: a symmetric perturbation of (i, j) moves Σ_ij and Σ_ji, so the difference is
        // ∂J/∂Σ_ij + ∂J/∂Σ_ji (the diagonal once).
        for i in 0..5 {
            for jj in 0..=i {
                let (mut a, mut b) = (cov1, cov1);
                for (m, s) in [(&mut a, h), (&mut b, -h)] {
                    m[i * 5 + jj] += s;
                    if i != jj {
                        m[jj * 5 + i] += s;
                    }
                }
                let fd =
                    (eval(&mu1, &a, None) as f64 - eval(&mu1, &b, None) as f64) / (2.0 * h as f64);
                let mut g = gs[25 + i * 5 + jj] as f64;
                if i != jj {
                    g += gs[25 + jj * 5 + i] as f64;
                }
                assert!(
                    (fd - g).abs() <= 2e-2 * g.abs().max(5e-2),
                    "Σ_{i}{jj}: {g} vs {fd}"
                );
            }
        }
        // The NPC's dimension (5th) carries no reward.
        assert_eq!(gm[9], 0.0);
    }

    #[test]
    fn bad_input_is_rejected() {
        let sc = Scenario::Overtaking.config();
        let f = Features::new(&sc).unwrap();
        let w = [0.1f32; FEATURES];
        let npc = [0.0f32; 8];
        assert_eq!(
            RewardCost::new(&f, w, &npc, 3).err(),
            Some(Error::DimensionMismatch)
        );
        assert_eq!(
            RewardCost::new(&f, w, &npc, 0).err(),
            Some(Error::InvalidArgument)
        );
        let mut nan = w;
        nan[2] = f32::NAN;
        assert_eq!(
            RewardCost::new(&f, nan, &npc, 2).err(),
            Some(Error::NonFinite)
        );
        let c = RewardCost::new(&f, w, &npc, 2).unwrap();
        let mut p = vec![0.0f32; 2 * 3 * 5];
        p[17] = f32::INFINITY;
        let mut work = vec![0.0; 100];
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
                &mut work[..10]
            ),
            Err(Error::BufferTooSmall)
        );
    }
}
