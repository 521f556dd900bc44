//! `consim_expert_stats_*` and `consim_imitation_*`: the expert distribution of thesis
//! eq. 4.7 from the caller's demonstrations and the Gaussian KL divergence of the imitation
//! cost eq. 4.9, with its gradient (stateless, on caller buffers; no allocation).

use crate::check::{input, optional_output, output, Out};
use crate::status::consim_status_t::{self, *};
use consim_core::imitation::cost::{gaussian_kl, kl_work_floats};
use consim_core::imitation::expert_moments;

/// Largest state dimension accepted by `consim_imitation_kl` (its scratch is on the stack:
/// `4·CONSIM_IMITATION_MAX_DIM²` floats = 1 KiB).
pub const CONSIM_IMITATION_MAX_DIM: usize = 8;

/// The expert distribution of thesis eq. 4.7: per step `t` the mean `μ_t = Σ_i x_t^i / n` and
/// the centred covariance `Σ_t = Σ_i (x_t^i − μ_t)(x_t^i − μ_t)ᵀ/(n − 1) + floor·I` of `n`
/// time-aligned demonstrations.
///
/// `states` holds `n × steps × dim` floats, demonstration-major (demonstration `i`, step `t`,
/// dimension `j` at `(i·steps + t)·dim + j`; state units, e.g. m, rad, m/s). `means`
/// receives `steps × dim` floats, `covs` `steps × dim × dim` (row-major, state units²).
/// `floor ≥ 0` (state units²) keeps a step where every demonstration agrees a proper
/// Gaussian. Ranges: `2 ≤ n ≤ 65536`, `1 ≤ steps ≤ 65537`, `1 ≤ dim ≤ 32`; the lengths are
/// element counts and must equal the products above.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`n < 2`, `steps` or `dim` zero, a floor outside
/// `[0, 1e16]`, a state beyond `±1e16`), `CONSIM_STATUS_CAPACITY_EXCEEDED` (`n`, `steps` or `dim` above its range),
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (a length differs from its product),
/// `CONSIM_STATUS_NON_FINITE` (NaN or ±inf in `states`). Outputs are written only on success.
///
/// # Safety
/// `states` valid for reading `states_len` floats; `means` and `covs` valid for writing
/// `means_len` / `covs_len` floats, not overlapping each other or `states`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_expert_stats_compute(
    states: *const f32,
    states_len: usize,
    n: u32,
    steps: u32,
    dim: u32,
    floor: f32,
    means: *mut f32,
    means_len: usize,
    covs: *mut f32,
    covs_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let states = tri!(unsafe { input(states, states_len) });
    // SAFETY: as above.
    let means = tri!(unsafe { output(means, means_len) });
    // SAFETY: as above.
    let covs = tri!(unsafe { output(covs, covs_len) });
    tri_core!(expert_moments(
        states,
        n as usize,
        steps as usize,
        dim as usize,
        floor,
        means,
        covs
    ));
    CONSIM_STATUS_OK
}

/// The Gaussian KL divergence of the imitation cost (thesis eq. 4.9, from the expert `0` to
/// the policy `1`, with the `−d` term that eq. 4.5 drops):
/// `KL(N0‖N1) = ½[tr(Σ1⁻¹Σ0) + (μ1 − μ0)ᵀΣ1⁻¹(μ1 − μ0) − d + ln|Σ1| − ln|Σ0|]`, written to
/// `*out_kl` (nats). If `grad_mu` / `grad_cov` are non-NULL, `∂KL/∂μ1` (`dim` floats) and
/// `∂KL/∂Σ1` (`dim²`, symmetric) are written to them.
///
/// Inputs: means `mu0`, `mu1` (`dim` floats), covariances `cov0`, `cov1` (`dim²` floats,
/// row-major, symmetric positive definite; only their lower triangles are factored).
/// Range: `1 ≤ dim ≤ CONSIM_IMITATION_MAX_DIM`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER` (an input or `out_kl`), `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (`dim == 0`), `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// (`dim > CONSIM_IMITATION_MAX_DIM`), `CONSIM_STATUS_DIMENSION_MISMATCH` (`grad_mu_len !=
/// dim` or `grad_cov_len != dim²` for a non-NULL gradient), `CONSIM_STATUS_NON_FINITE` (NaN
/// or ±inf in an input, or a result or gradient that overflows), `CONSIM_STATUS_NOT_POSITIVE_DEFINITE`
/// (a covariance does not factor). Outputs are written only on success.
///
/// # Safety
/// `mu0`, `mu1` valid for reading `dim` floats, `cov0`, `cov1` for `dim²`; `out_kl` valid
/// for writing one float; `grad_mu` / `grad_cov` NULL or valid for writing `grad_mu_len` /
/// `grad_cov_len` floats, not overlapping any other argument.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_imitation_kl(
    mu0: *const f32,
    cov0: *const f32,
    mu1: *const f32,
    cov1: *const f32,
    dim: u32,
    out_kl: *mut f32,
    grad_mu: *mut f32,
    grad_mu_len: usize,
    grad_cov: *mut f32,
    grad_cov_len: usize,
) -> consim_status_t {
    let d = dim as usize;
    if d > CONSIM_IMITATION_MAX_DIM {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    // SAFETY: forwarded from this function's contract (d ≤ 8, so d² cannot overflow).
    let mu0 = tri!(unsafe { input(mu0, d) });
    // SAFETY: as above.
    let mu1 = tri!(unsafe { input(mu1, d) });
    // SAFETY: as above.
    let cov0 = tri!(unsafe { input(cov0, d * d) });
    // SAFETY: as above.
    let cov1 = tri!(unsafe { input(cov1, d * d) });
    // SAFETY: as above.
    let out = tri!(unsafe { Out::new(out_kl) });
    // SAFETY: as above (NULL allowed).
    let gm = tri!(unsafe { optional_output(grad_mu, grad_mu_len) });
    // SAFETY: as above (NULL allowed).
    let gs = tri!(unsafe { optional_output(grad_cov, grad_cov_len) });
    if d == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    if gm.as_deref().is_some_and(|g| g.len() != d)
        || gs.as_deref().is_some_and(|g| g.len() != d * d)
    {
        return CONSIM_STATUS_DIMENSION_MISMATCH;
    }
    let mut work = [0.0f32; 4 * CONSIM_IMITATION_MAX_DIM * CONSIM_IMITATION_MAX_DIM];
    let mut g_mu = [0.0f32; CONSIM_IMITATION_MAX_DIM];
    let mut g_cov = [0.0f32; CONSIM_IMITATION_MAX_DIM * CONSIM_IMITATION_MAX_DIM];
    let (Some(w), Some(a), Some(b)) = (
        work.get_mut(..kl_work_floats(d)),
        g_mu.get_mut(..d),
        g_cov.get_mut(..d * d),
    ) else {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    };
    let kl = tri_core!(gaussian_kl(
        mu0,
        cov0,
        mu1,
        cov1,
        d,
        Some((&mut *a, &mut *b)),
        w
    ));
    out.write(kl);
    if let Some(g) = gm {
        g.iter_mut().zip(a.iter()).for_each(|(o, v)| *o = *v);
    }
    if let Some(g) = gs {
        g.iter_mut().zip(b.iter()).for_each(|(o, v)| *o = *v);
    }
    CONSIM_STATUS_OK
}
