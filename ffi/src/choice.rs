//! K-way answers and queries on a posterior (best-of-K and rankings, Plackett–Luce; the
//! core's `reward::choice` and `query::choice`): add a K-way answer or a demonstration, score
//! a K-way query, choose its K options greedily from a candidate set, and choose a batch of
//! pairs at once.

use crate::check::{finite_fields, input, output, Out};
use crate::posterior::{consim_posterior_t, read, with_posterior};
use crate::status::consim_status_t::{self, *};
use consim_core::query::{self, ChoiceKind};
use consim_core::reward::MAX_CHOICE;

/// Largest number of options K of a K-way answer or query.
pub const CONSIM_CHOICE_MAX_OPTIONS: usize = 8;
/// Largest K of a ranking query's information (`K!` answer orders, exact).
pub const CONSIM_RANKING_MAX_OPTIONS: usize = 5;
/// K-way query kind: "which is best?" (K answers).
pub const CONSIM_CHOICE_BEST_OF: u32 = 0;
/// K-way query kind: "rank them" (K! answers, K ≤ `CONSIM_RANKING_MAX_OPTIONS`).
pub const CONSIM_CHOICE_RANKING: u32 = 1;

/// Largest number of pairs b of a batch (`consim_posterior_batch_pairs`,
/// `consim_posterior_dpp_pairs`, `consim_learner_batch_from_candidates`).
pub const CONSIM_BATCH_MAX_PAIRS: usize = 8;
/// Batch rule: greedy by the joint information of the batch's answers
/// (`consim_posterior_batch_pairs`).
pub const CONSIM_BATCH_GREEDY: u32 = 0;
/// Batch rule: the DPP's greedy MAP with APReL's settings (`consim_posterior_dpp_pairs` with
/// pool 64, gamma 1, bandwidth 0 = automatic).
pub const CONSIM_BATCH_DPP: u32 = 1;

const _: () = assert!(
    CONSIM_CHOICE_MAX_OPTIONS == MAX_CHOICE
        && CONSIM_RANKING_MAX_OPTIONS == query::MAX_RANKING_OPTIONS
        && CONSIM_BATCH_MAX_PAIRS == query::MAX_JOINT_SEGMENTS
);

/// The core choice kind of a `CONSIM_CHOICE_*` value; `CONSIM_STATUS_UNKNOWN_ENUM` otherwise.
pub(crate) fn kind_of(kind: u32) -> Result<ChoiceKind, consim_status_t> {
    match kind {
        CONSIM_CHOICE_BEST_OF => Ok(ChoiceKind::BestOf),
        CONSIM_CHOICE_RANKING => Ok(ChoiceKind::Ranking),
        _ => Err(CONSIM_STATUS_UNKNOWN_ENUM),
    }
}

/// The core batch rule of a `CONSIM_BATCH_*` value; `CONSIM_STATUS_UNKNOWN_ENUM` otherwise.
pub(crate) fn batch_rule_of(method: u32) -> Result<query::BatchRule, consim_status_t> {
    match method {
        CONSIM_BATCH_GREEDY => Ok(query::BatchRule::Greedy),
        CONSIM_BATCH_DPP => Ok(query::BatchRule::Dpp(query::DppConfig::aprel())),
        _ => Err(CONSIM_STATUS_UNKNOWN_ENUM),
    }
}

/// Updates the posterior with a K-way answer: `features` holds the K options' feature totals
/// Φ_1..Φ_K row-major (`features_len == k·dim`, `2 ≤ k ≤ CONSIM_CHOICE_MAX_OPTIONS`), `order`
/// the options ranked best first (`order_len` distinct indices below k: 1 for "which is
/// best?", k − 1 or k for a full ranking). Likelihood: Plackett–Luce with the posterior's β
/// (each stage a softmax over the remaining options); it uses `Σ_i (k − 1 − i)` evidence
/// rows (28 for a full ranking of 8). A k = 2 answer is exactly `consim_posterior_add_answer`
/// with ψ = Φ_1 − Φ_2.
///
/// Errors (the posterior is then unchanged, bit for bit): `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`features_len != k·dim`), `CONSIM_STATUS_NON_FINITE`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (k < 2, `order_len` 0 or above k, an index ≥ k or
/// repeated, two equal options compared, a difference of norm above 10^6, k > 2 with
/// `delta > 0`), `CONSIM_STATUS_CAPACITY_EXCEEDED` (k above 8, or the rows do not fit).
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `features` valid for `features_len` floats;
/// `order` for `order_len` `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_add_choice(
    posterior: *mut consim_posterior_t,
    features: *const f32,
    features_len: usize,
    k: usize,
    order: *const u32,
    order_len: usize,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let features = tri!(unsafe { input(features, features_len) });
    // SAFETY: as above.
    let order = tri!(unsafe { input(order, order_len) });
    if k > CONSIM_CHOICE_MAX_OPTIONS || order_len > CONSIM_CHOICE_MAX_OPTIONS {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    let mut idx = [0usize; CONSIM_CHOICE_MAX_OPTIONS];
    for (o, &v) in idx.iter_mut().zip(order) {
        *o = v as usize;
    }
    // SAFETY: forwarded.
    tri!(unsafe {
        with_posterior(posterior, |p| {
            if Some(features.len()) != k.checked_mul(p.config().dim) {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            p.update_choice(features, idx.get(..order_len).unwrap_or(&[]), None)
                .map_err(consim_status_t::from)
        })
    });
    CONSIM_STATUS_OK
}

/// Information gain (nats) of showing the k options `features` (row-major, `features_len ==
/// k·dim`) and asking `kind` (`CONSIM_CHOICE_*`): best-of-k is exact over its k answers
/// (`2 ≤ k ≤ 8`), a ranking exact over its k! orders (`2 ≤ k ≤ 5`). Written to `*out`.
/// Cost: M·k·(dim + 1) multiply-adds (best-of-k), M·k!·k² (ranking).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_UNKNOWN_ENUM`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH`, `CONSIM_STATUS_NON_FINITE`,
/// `CONSIM_STATUS_INVALID_ARGUMENT` (k < 2, an option of norm above 5·10^5),
/// `CONSIM_STATUS_CAPACITY_EXCEEDED` (k above the kind's maximum).
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `features` valid for `features_len` floats;
/// `out` for one float.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_choice_information(
    posterior: *mut consim_posterior_t,
    features: *const f32,
    features_len: usize,
    k: usize,
    kind: u32,
    out: *mut f32,
) -> consim_status_t {
    let kind = tri!(kind_of(kind));
    // SAFETY: forwarded.
    let features = tri!(unsafe { input(features, features_len) });
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out) });
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        read(posterior, |p| {
            if Some(features.len()) != k.checked_mul(p.config().dim) {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            query::choice_information(&p.sample_set()?, features, kind)
                .map_err(consim_status_t::from)
        })
    });
    out.write(v);
    CONSIM_STATUS_OK
}

/// Greedy choice of a k-way query (`k = out_len`, `2 ≤ k ≤ n`) from `n` candidate feature
/// vectors (row-major, `features_len == n·dim`, `2 ≤ n ≤ 1024`): the best pair by
/// information gain, then each further option maximising the information of `kind`
/// (`CONSIM_CHOICE_*`). Writes the indices in the order picked to `out_indices[0..k]` and
/// the information of the set to `*out_value` (may be NULL). Cost: n(n−1)/2 pair
/// evaluations plus Σ_{s=2}^{k−1} (n − s) evaluations of s + 1 options.
///
/// Errors: as `consim_posterior_choice_information` and `consim_posterior_best_pair`;
/// `CONSIM_STATUS_INVALID_ARGUMENT` for k < 2 or k > n. Nothing is written on error.
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `features` valid for `features_len` floats;
/// `out_indices` for writing `out_len` `uint32_t`; `out_value` NULL or one float.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_posterior_greedy_choice(
    posterior: *mut consim_posterior_t,
    features: *const f32,
    features_len: usize,
    n: usize,
    kind: u32,
    out_indices: *mut u32,
    out_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    let kind = tri!(kind_of(kind));
    // SAFETY: forwarded.
    let features = tri!(unsafe { input(features, features_len) });
    // SAFETY: forwarded.
    let oi = tri!(unsafe { output(out_indices, out_len) });
    // SAFETY: forwarded (NULL allowed).
    let ov = tri!(unsafe { Out::optional(out_value) });
    if out_len > CONSIM_CHOICE_MAX_OPTIONS {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    let mut chosen = [0usize; CONSIM_CHOICE_MAX_OPTIONS];
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        read(posterior, |p| {
            if Some(features.len()) != n.checked_mul(p.config().dim) {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            let c = chosen.get_mut(..out_len).unwrap_or(&mut []);
            query::greedy_choice(&p.sample_set()?, features, kind, c).map_err(consim_status_t::from)
        })
    });
    for (o, &c) in oi.iter_mut().zip(chosen.iter()) {
        *o = c as u32;
    }
    if let Some(o) = ov {
        o.write(v);
    }
    CONSIM_STATUS_OK
}

/// Updates the posterior with a demonstration (APReL's `Demonstration`): the user drove the
/// trajectory with feature totals `demo` (`demo_len == dim`) and preferred it to each of the
/// `n` alternatives `alternatives` (row-major, `alternatives_len == n·dim`, `1 ≤ n ≤ 7`;
/// the caller's or sampled trajectories) with its own rationality `beta_d` (`0 < β_D ≤
/// 1000`): P(demo | w) = e^{β_D w·Φ_demo} / Σ_{j ∈ {demo} ∪ alternatives} e^{β_D w·Φ_j}.
/// Uses n evidence rows.
///
/// Errors (the posterior is then unchanged, bit for bit): `CONSIM_STATUS_NULL_POINTER`,
/// `CONSIM_STATUS_MISALIGNED`, `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`,
/// `CONSIM_STATUS_DIMENSION_MISMATCH` (`demo_len != dim`, `alternatives_len` not a positive
/// multiple of dim), `CONSIM_STATUS_NON_FINITE`, `CONSIM_STATUS_INVALID_ARGUMENT` (β_D out
/// of range or NaN, an alternative equal to the demonstration, a difference of norm above
/// 10^6 after scaling by β_D/β, n > 1 with `delta > 0`), `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// (n > 7, or the rows do not fit).
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `demo` valid for `demo_len` floats,
/// `alternatives` for `alternatives_len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_posterior_add_demonstration(
    posterior: *mut consim_posterior_t,
    demo: *const f32,
    demo_len: usize,
    alternatives: *const f32,
    alternatives_len: usize,
    beta_d: f32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let demo = tri!(unsafe { input(demo, demo_len) });
    // SAFETY: as above.
    let alts = tri!(unsafe { input(alternatives, alternatives_len) });
    // SAFETY: forwarded.
    tri!(unsafe {
        with_posterior(posterior, |p| {
            p.update_demonstration(demo, alts, beta_d, None)
                .map_err(consim_status_t::from)
        })
    });
    CONSIM_STATUS_OK
}

/// Batch selection: `b = out_len` pairs (`1 ≤ b ≤ 8`) of the `n` candidate feature vectors
/// (row-major, `features_len == n·dim`, `2 ≤ n ≤ 1024`, each norm ≤ 5·10^5), chosen greedily
/// by the joint information of all the batch's answers (eq. 5.12; within 1 − 1/e of the best
/// b-set), scoring at most `max_pairs` pairs per step (spread as in
/// `consim_posterior_best_pair_capped`). Writes the pairs to `out_first[0..b]` /
/// `out_second[0..b]` (first < second; ask "τ_first or τ_second?") and the batch's joint
/// information to `*out_value` (may be NULL). Cost: b steps of at most min(max_pairs,
/// n(n−1)/2) joint evaluations of ≤ b queries (M·s·(dim+1) multiply-adds and M·2^s
/// products each).
///
/// Errors: as `consim_posterior_best_pair_capped` (no enum); `CONSIM_STATUS_INVALID_ARGUMENT`
/// for b = 0, `max_pairs == 0` or fewer than b pairs scored; `CONSIM_STATUS_CAPACITY_EXCEEDED`
/// for b > 8. Nothing is written on error.
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `features` valid for `features_len` floats;
/// `out_first`/`out_second` for writing `out_len` `uint32_t`; `out_value` NULL or one float.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_posterior_batch_pairs(
    posterior: *mut consim_posterior_t,
    features: *const f32,
    features_len: usize,
    n: usize,
    max_pairs: usize,
    out_first: *mut u32,
    out_second: *mut u32,
    out_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    unsafe {
        choose_pairs(
            posterior,
            (features, features_len, n),
            (out_first, out_second, out_len, out_value),
            |set, f, first, second| query::batch_pairs(set, f, max_pairs, first, second),
        )
    }
}

/// The shared body of the batch selections: checks the pointers, runs `choose` on the
/// posterior's samples with `b = out_len` output slots, writes the pairs and the value.
///
/// # Safety
/// As `consim_posterior_batch_pairs`.
unsafe fn choose_pairs(
    posterior: *mut consim_posterior_t,
    (features, features_len, n): (*const f32, usize, usize),
    (out_first, out_second, out_len, out_value): (*mut u32, *mut u32, usize, *mut f32),
    choose: impl FnOnce(
        &consim_core::reward::SampleSet<'_>,
        &[f32],
        &mut [usize],
        &mut [usize],
    ) -> consim_core::Result<f32>,
) -> consim_status_t {
    // SAFETY: forwarded.
    let features = tri!(unsafe { input(features, features_len) });
    // SAFETY: forwarded.
    let o1 = tri!(unsafe { output(out_first, out_len) });
    // SAFETY: forwarded.
    let o2 = tri!(unsafe { output(out_second, out_len) });
    // SAFETY: forwarded (NULL allowed).
    let ov = tri!(unsafe { Out::optional(out_value) });
    if out_len > query::MAX_JOINT_SEGMENTS {
        return CONSIM_STATUS_CAPACITY_EXCEEDED;
    }
    let mut f = [0usize; query::MAX_JOINT_SEGMENTS];
    let mut s = [0usize; query::MAX_JOINT_SEGMENTS];
    // SAFETY: forwarded.
    let v = tri!(unsafe {
        read(posterior, |p| {
            if Some(features.len()) != n.checked_mul(p.config().dim) {
                return Err(CONSIM_STATUS_DIMENSION_MISMATCH);
            }
            let b = out_len.min(query::MAX_JOINT_SEGMENTS);
            choose(&p.sample_set()?, features, &mut f[..b], &mut s[..b])
                .map_err(consim_status_t::from)
        })
    });
    for ((a, b), (&x, &y)) in o1.iter_mut().zip(o2.iter_mut()).zip(f.iter().zip(&s)) {
        *a = x as u32;
        *b = y as u32;
    }
    if let Some(o) = ov {
        o.write(v);
    }
    CONSIM_STATUS_OK
}

/// DPP batch selection (Bıyık et al. 2019; APReL's `dpp`): `b = out_len` pairs (`1 ≤ b ≤ 8`,
/// `b ≤ pool`) of the `n` candidate feature vectors (row-major, `features_len == n·dim`,
/// `2 ≤ n ≤ 1024`, each norm ≤ 5·10^5) that are informative and diverse: the greedy MAP of
/// a determinantal point process with kernel L_ab = q_a^{γ/2} S(ψ_a, ψ_b) q_b^{γ/2}, q the
/// information gain (nats) and S the sign-invariant similarity
/// cosh(x·y/R²)/sqrt(cosh(‖x‖²/R²) cosh(‖y‖²/R²)) of the queries ψ = Φ_i − Φ_j, over the
/// `pool` (1..=64) most informative of at most `max_pairs` scored pairs (spread as in
/// `consim_posterior_best_pair_capped`). `gamma` (0..=16; APReL 1) weighs information
/// against diversity; `bandwidth` R in feature units (≥ 10^-3), or 0 for the mean
/// sign-invariant distance min(‖x − y‖, ‖x + y‖) over the pool. Writes the pairs in the
/// order picked to `out_first[0..b]` / `out_second[0..b]` (first < second) and the batch's
/// joint information (nats, as `consim_posterior_batch_pairs`) to `*out_value` (may be
/// NULL). Cost: min(max_pairs, n(n−1)/2) information gains, ≤ pool comparisons each, then b
/// greedy steps of pool·(s·dim + s²) multiply-adds; stack under 1.5 KB.
///
/// Errors: as `consim_posterior_best_pair_capped` (no enum); `CONSIM_STATUS_NON_FINITE` (NaN
/// `gamma` or `bandwidth`); `CONSIM_STATUS_INVALID_ARGUMENT` for b = 0, `max_pairs == 0`,
/// fewer than b pairs scored, `pool` outside 1..=64 or below b, `gamma` or `bandwidth` out of
/// range; `CONSIM_STATUS_CAPACITY_EXCEEDED` for b > 8. Nothing is written on error.
///
/// # Safety
/// `posterior` as for `consim_posterior_deinit`; `features` valid for `features_len` floats;
/// `out_first`/`out_second` for writing `out_len` `uint32_t`; `out_value` NULL or one float.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn consim_posterior_dpp_pairs(
    posterior: *mut consim_posterior_t,
    features: *const f32,
    features_len: usize,
    n: usize,
    max_pairs: usize,
    pool: u32,
    gamma: f32,
    bandwidth: f32,
    out_first: *mut u32,
    out_second: *mut u32,
    out_len: usize,
    out_value: *mut f32,
) -> consim_status_t {
    tri!(finite_fields(&[gamma, bandwidth]));
    let cfg = query::DppConfig {
        pool: pool as usize,
        gamma,
        bandwidth,
    };
    // SAFETY: forwarded from this function's contract.
    unsafe {
        choose_pairs(
            posterior,
            (features, features_len, n),
            (out_first, out_second, out_len, out_value),
            |set, f, first, second| query::dpp_pairs(set, f, max_pairs, &cfg, first, second),
        )
    }
}
