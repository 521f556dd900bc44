/* SPDX-License-Identifier: MIT */
/*
 * bits.c: a fixed computation through the libconsim C API, printed as IEEE-754 bit patterns.
 *
 * The same source is compiled for the host (x86_64, against target/release/libconsim.a) and
 * as Cortex-M firmware (examples_c/embedded/, run under QEMU with semihosting). Every value
 * line has the form
 *
 *     <group>.<name>[<index>] 0x<8 hex digits>
 *
 * (the index is left out for scalars): floats are printed as their IEEE-754 binary32 bits,
 * integers and status codes as their 32-bit two's complement. Lines starting with '#' are
 * comments (stack figures of the firmware build). scripts/firmware.sh diffs the value lines of
 * the host run and of the firmware runs with examples_c/bits.expected, and
 * tests/tests/bits_golden.rs recomputes that file through consim-core alone: host Rust, host
 * C and firmware C must agree bit for bit.
 *
 * To add a computation: write a `static void case_x(const char *group, long arg)` that calls
 * the C API and records results with put_f32 / put_f32s / put_u32 / put_status, append it to
 * BITS_CASES at the bottom, and append the same values to tests/tests/bits_golden.rs and
 * examples_c/bits.expected. A case must only use exact C arithmetic on its inputs (integers,
 * int-to-float conversions, scaling by powers of two), so that the C compiler (which may fuse
 * a*b+c into an FMA on Cortex-M4F) cannot change a bit; everything else is the library's job.
 *
 * Exit status: 0 if every call that should succeed did, 1 otherwise (each failure is reported
 * on stderr). Values are collected first and printed at the end, and large buffers are
 * static, so the stack probe of the firmware build measures the library calls, not printf or
 * this program's arrays.
 */
#include "consim.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

/* _Static_assert is C11; GCC and Clang accept it in C99 as an extension (marked, so that
 * -pedantic stays quiet); C++ spells it static_assert. */
#if defined(__cplusplus)
#define BITS_STATIC_ASSERT(cond, msg) static_assert(cond, msg)
#elif defined(__GNUC__)
#define BITS_STATIC_ASSERT(cond, msg) __extension__ _Static_assert(cond, msg)
#else
#define BITS_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#endif
BITS_STATIC_ASSERT(sizeof(consim_status_t) == 4, "consim_status_t must be 4 bytes everywhere");
BITS_STATIC_ASSERT(sizeof(float) == 4, "float must be IEEE-754 binary32");

/* The seed of every stream used here (fixed: the golden file depends on it). */
#define BITS_SEED 0x5EEDC0DE20260001ULL
/* Stream used to derive matrix and vector inputs (free for callers: >= 32). */
#define BITS_INPUT_STREAM 40u

#define BITS_MAX_VALUES 1024

struct bits_value {
    const char *group;
    const char *name;
    long index; /* < 0: scalar */
    uint32_t bits;
};

static struct bits_value g_values[BITS_MAX_VALUES];
static size_t g_count;
static int g_failures;

static void put_u32(const char *group, const char *name, long index, uint32_t bits)
{
    if (g_count >= BITS_MAX_VALUES) {
        fprintf(stderr, "bits: more than %d values, raise BITS_MAX_VALUES\n", BITS_MAX_VALUES);
        g_failures++;
        return;
    }
    g_values[g_count].group = group;
    g_values[g_count].name = name;
    g_values[g_count].index = index;
    g_values[g_count].bits = bits;
    g_count++;
}

static void put_f32(const char *group, const char *name, long index, float v)
{
    uint32_t b;
    memcpy(&b, &v, sizeof b);
    put_u32(group, name, index, b);
}

static void put_f32s(const char *group, const char *name, const float *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        put_f32(group, name, (long)i, v[i]);
    }
}

static void put_status(const char *group, const char *name, consim_status_t s)
{
    put_u32(group, name, -1, (uint32_t)s);
}

/* Records a failure if `s` is not OK; returns non-zero on success. */
static int ok(consim_status_t s, const char *group, const char *what)
{
    if (s != CONSIM_STATUS_OK) {
        fprintf(stderr, "bits: %s: %s failed: %ld (%s)\n", group, what, (long)s,
                consim_status_str(s));
        g_failures++;
        return 0;
    }
    return 1;
}

/* Object memory, aligned to CONSIM_ALIGN (8) through uint64_t. */
static uint64_t g_rng_mem[(CONSIM_RNG_FOOTPRINT + 7) / 8 + 1];

static consim_rng_t *open_rng(const char *group, uint32_t stream)
{
    consim_rng_t *rng = NULL;
    if (!ok(consim_rng_init(g_rng_mem, CONSIM_RNG_FOOTPRINT, BITS_SEED, stream, &rng), group,
            "consim_rng_init")) {
        return NULL;
    }
    return rng;
}

static void close_rng(const char *group, consim_rng_t *rng)
{
    (void)ok(consim_rng_deinit(rng), group, "consim_rng_deinit");
}

/* An exact input value k/scale with k uniform in [-half_range, half_range] (scale a power
 * of two). */
static float dyadic(consim_rng_t *rng, uint32_t half_range, float scale)
{
    uint32_t u = 0;
    (void)ok(consim_rng_next_u32(rng, &u), "input", "consim_rng_next_u32");
    return (float)((int32_t)(u % (2u * half_range + 1u)) - (int32_t)half_range) / scale;
}

/* ABI facts that must agree between targets (DESIGN.md section 4, pitfall P11). */
static void case_abi(const char *group, long arg)
{
    size_t fp = 0;
    (void)arg;
    put_u32(group, "abi_version", -1, consim_abi_version());
    put_u32(group, "status_size", -1, (uint32_t)sizeof(consim_status_t));
    if (ok(consim_rng_footprint(&fp), group, "consim_rng_footprint")) {
        put_u32(group, "rng_footprint", -1, (uint32_t)fp);
    }
    put_u32(group, "rng_footprint_macro", -1, (uint32_t)CONSIM_RNG_FOOTPRINT);
}

/* Random stream `arg` of BITS_SEED: raw bits, uniforms, normals, unit-ball points. */
static void case_rng(const char *group, long arg)
{
    static const size_t dims[4] = {1, 2, 3, 8};
    uint32_t u[8];
    float f[9];
    size_t i;
    consim_rng_t *rng = open_rng(group, (uint32_t)arg);
    if (rng == NULL) {
        return;
    }
    for (i = 0; i < 8; i++) {
        if (!ok(consim_rng_next_u32(rng, &u[i]), group, "consim_rng_next_u32")) {
            return;
        }
        put_u32(group, "u32", (long)i, u[i]);
    }
    if (ok(consim_rng_fill_uniform(rng, f, 8), group, "consim_rng_fill_uniform")) {
        put_f32s(group, "uniform", f, 8);
    }
    if (ok(consim_rng_fill_normal(rng, f, 9), group, "consim_rng_fill_normal")) {
        put_f32s(group, "normal", f, 9);
    }
    for (i = 0; i < 4; i++) {
        static const char *const names[4] = {"ball1", "ball2", "ball3", "ball8"};
        if (ok(consim_rng_unit_ball(rng, f, dims[i]), group, "consim_rng_unit_ball")) {
            put_f32s(group, names[i], f, dims[i]);
        }
    }
    close_rng(group, rng);
}

/* 4096 normals of stream `arg` (the polar method: rejections, the core's f32 logarithm,
 * tails): an FNV-1a hash of their bit patterns (integer arithmetic only), the smallest and
 * the largest. */
static void case_normals(const char *group, long arg)
{
    static float f[256];
    uint32_t hash = 2166136261u, b;
    float lo = 0.0f, hi = 0.0f;
    size_t i, k;
    consim_rng_t *rng = open_rng(group, (uint32_t)arg);
    if (rng == NULL) {
        return;
    }
    for (k = 0; k < 16; k++) {
        if (!ok(consim_rng_fill_normal(rng, f, 256), group, "consim_rng_fill_normal")) {
            break;
        }
        for (i = 0; i < 256; i++) {
            memcpy(&b, &f[i], sizeof b);
            hash = (hash ^ b) * 16777619u;
            lo = f[i] < lo ? f[i] : lo;
            hi = f[i] > hi ? f[i] : hi;
        }
    }
    put_u32(group, "fnv1a", -1, hash);
    put_f32(group, "min", -1, lo);
    put_f32(group, "max", -1, hi);
    close_rng(group, rng);
}

/* Dot products (8-lane fixed order): exact dyadic inputs, uniforms, normals; lengths that
 * are not multiples of 8. */
static void case_dot(const char *group, long arg)
{
    static float a[100], b[100];
    float d = 0.0f;
    size_t i;
    consim_rng_t *rng = open_rng(group, BITS_INPUT_STREAM);
    (void)arg;
    if (rng == NULL) {
        return;
    }
    for (i = 0; i < 37; i++) {
        a[i] = dyadic(rng, 1000u, 64.0f);
        b[i] = dyadic(rng, 1000u, 64.0f);
    }
    if (ok(consim_math_dot(a, b, 37, &d), group, "consim_math_dot")) {
        put_f32(group, "dyadic37", -1, d);
    }
    if (ok(consim_rng_fill_uniform(rng, a, 37), group, "fill_uniform") &&
        ok(consim_rng_fill_uniform(rng, b, 37), group, "fill_uniform") &&
        ok(consim_math_dot(a, b, 37, &d), group, "consim_math_dot")) {
        put_f32(group, "uniform37", -1, d);
    }
    if (ok(consim_rng_fill_normal(rng, a, 100), group, "fill_normal") &&
        ok(consim_rng_fill_normal(rng, b, 100), group, "fill_normal")) {
        static const size_t lens[5] = {1, 7, 8, 9, 100};
        static const char *const names[5] = {"normal1", "normal7", "normal8", "normal9",
                                             "normal100"};
        for (i = 0; i < 5; i++) {
            if (ok(consim_math_dot(a, b, lens[i], &d), group, "consim_math_dot")) {
                put_f32(group, names[i], -1, d);
            }
        }
    }
    close_rng(group, rng);
}

/* Log-sum-exp: normals, wide dyadic values (tests the max shift), -inf entries. */
static void case_logsumexp(const char *group, long arg)
{
    float x[21], r = 0.0f;
    size_t i;
    consim_rng_t *rng = open_rng(group, BITS_INPUT_STREAM + 1u);
    (void)arg;
    if (rng == NULL) {
        return;
    }
    if (ok(consim_rng_fill_normal(rng, x, 21), group, "fill_normal") &&
        ok(consim_math_logsumexp(x, 21, &r), group, "consim_math_logsumexp")) {
        put_f32(group, "normal21", -1, r);
    }
    for (i = 0; i < 13; i++) {
        x[i] = dyadic(rng, 1000u, 8.0f);
    }
    if (ok(consim_math_logsumexp(x, 13, &r), group, "consim_math_logsumexp")) {
        put_f32(group, "wide13", -1, r);
    }
    x[0] = -INFINITY;
    x[1] = 1.5f;
    x[2] = -INFINITY;
    if (ok(consim_math_logsumexp(x, 3, &r), group, "consim_math_logsumexp")) {
        put_f32(group, "neginf3", -1, r);
    }
    x[1] = -INFINITY;
    if (ok(consim_math_logsumexp(x, 3, &r), group, "consim_math_logsumexp")) {
        put_f32(group, "allneginf3", -1, r);
    }
    close_rng(group, rng);
}

/* A = B Bᵀ + n I with B entries k/8, |k| <= 8: every entry exact in binary32. */
static void spd_matrix(consim_rng_t *rng, size_t n, float *a)
{
    static float bm[CONSIM_MATH_MAX_N * CONSIM_MATH_MAX_N];
    size_t i, j, k;
    for (i = 0; i < n * n; i++) {
        bm[i] = dyadic(rng, 8u, 8.0f);
    }
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            float s = (i == j) ? (float)n : 0.0f;
            for (k = 0; k < n; k++) {
                s += bm[i * n + k] * bm[j * n + k];
            }
            a[i * n + j] = s;
        }
    }
}

/* Cholesky factor and log-determinant of fixed SPD matrices (orders 6 and 16). */
static void case_cholesky(const char *group, long arg)
{
    static float a[CONSIM_MATH_MAX_N * CONSIM_MATH_MAX_N];
    static float l[CONSIM_MATH_MAX_N * CONSIM_MATH_MAX_N];
    float ld = 0.0f;
    size_t i;
    consim_rng_t *rng = open_rng(group, BITS_INPUT_STREAM + 2u);
    (void)arg;
    if (rng == NULL) {
        return;
    }
    spd_matrix(rng, 6, a);
    if (ok(consim_math_cholesky(a, 36, 6, l, 36, &ld), group, "consim_math_cholesky")) {
        put_f32s(group, "l6", l, 36);
        put_f32(group, "logdet6", -1, ld);
    }
    spd_matrix(rng, 16, a);
    if (ok(consim_math_cholesky(a, 256, 16, l, 256, &ld), group, "consim_math_cholesky")) {
        for (i = 0; i < 16; i++) {
            put_f32(group, "l16diag", (long)i, l[i * 16 + i]);
        }
        put_f32(group, "l16last", -1, l[255]);
        put_f32(group, "logdet16", -1, ld);
    }
    close_rng(group, rng);
}

/* Error paths: the documented status codes, identical on every target. */
static void case_status(const char *group, long arg)
{
    static const float indefinite[4] = {1.0f, 2.0f, 2.0f, 1.0f};
    float v[4] = {1.0f, 2.0f, 3.0f, 4.0f}, out = 0.0f, l[4];
    uint32_t u = 0;
    consim_rng_t *rng = NULL;
    (void)arg;
    put_status(group, "dot_len0", consim_math_dot(v, v, 0, &out));
    put_status(group, "dot_null", consim_math_dot(NULL, v, 4, &out));
    v[2] = NAN;
    put_status(group, "dot_nan", consim_math_dot(v, v, 4, &out));
    put_status(group, "lse_nan", consim_math_logsumexp(v, 4, &out));
    put_status(group, "chol_indefinite", consim_math_cholesky(indefinite, 4, 2, l, 4, NULL));
    put_status(group, "chol_n17", consim_math_cholesky(indefinite, 4, 17, l, 4, NULL));
    put_status(group, "rng_stream256",
               consim_rng_init(g_rng_mem, sizeof g_rng_mem, BITS_SEED, 256u, &rng));
    put_status(group, "rng_misaligned",
               consim_rng_init((unsigned char *)g_rng_mem + 4, CONSIM_RNG_FOOTPRINT, BITS_SEED,
                               0u, &rng));
    put_status(group, "rng_too_small",
               consim_rng_init(g_rng_mem, CONSIM_RNG_FOOTPRINT - 1, BITS_SEED, 0u, &rng));
    rng = open_rng(group, 0u);
    if (rng != NULL) {
        close_rng(group, rng);
        put_status(group, "rng_after_deinit", consim_rng_next_u32(rng, &u));
        put_status(group, "rng_double_deinit", consim_rng_deinit(rng));
    }
    put_f32(group, "out_untouched", -1, out);
}

/* A small BNN dynamics model end to end (issue 8): D = 3, U = 1, dynamics 4-8-8-6 from a
 * fixed seed, 16 exact transitions, 5 Adam steps, one 4-sample prediction, and a rollout of
 * K = 5 particles for H = 3 steps under a fixed 3-4-1 policy. */
#define BITS_BNN_D 3u
#define BITS_BNN_N 16u
#define BITS_BNN_K 5u
#define BITS_BNN_H 3u
#define BITS_BNN_POLICY_PARAMS ((BITS_BNN_D + 1u) * 4u + (4u + 1u) * 1u)
static uint64_t g_bnn_mem[8192 / 8];
static uint64_t g_rollout_mem[4096 / 8];

/* The configurations of case_bnn (shared with tests/tests/bits_golden.rs by value). */
static int bnn_configs(const char *group, consim_bnn_config_t *mc, consim_rollout_config_t *rc)
{
    if (!ok(consim_bnn_config_default(BITS_BNN_D, 1u, 8u, 2u, BITS_BNN_N, mc), group,
            "consim_bnn_config_default")) {
        return 0;
    }
    mc->batch = 8u;
    mc->max_samples = 4u;
    mc->learning_rate = 0.0078125f; /* 2^-7 */
    mc->seed = BITS_SEED;
    rc->particles = BITS_BNN_K;
    rc->horizon = BITS_BNN_H;
    rc->policy_depth = 1u;
    rc->policy_hidden[0] = 4u;
    rc->policy_hidden[1] = rc->policy_hidden[2] = rc->policy_hidden[3] = 0u;
    rc->policy_dropout = 0.125f;
    rc->jitter = 9.5367431640625e-07f; /* 2^-20 */
    rc->jitter_tries = 6u;
    rc->seed = BITS_SEED + 1u;
    return 1;
}

static void case_bnn(const char *group, long arg)
{
    static float x[BITS_BNN_N * BITS_BNN_D], u[BITS_BNN_N], xn[BITS_BNN_N * BITS_BNN_D];
    static float pp[BITS_BNN_POLICY_PARAMS];
    static float means[(BITS_BNN_H + 1u) * BITS_BNN_D];
    static float covs[(BITS_BNN_H + 1u) * BITS_BNN_D * BITS_BNN_D];
    static const float lo[1] = {-1.0f}, hi[1] = {1.0f};
    static const float m0[BITS_BNN_D] = {0.25f, -0.5f, 0.125f};
    static const float s0[BITS_BNN_D * BITS_BNN_D] = {0.015625f, 0.0f, 0.0f, 0.0f, 0.015625f,
                                                      0.0f,      0.0f, 0.0f, 0.03125f};
    static const float xq[BITS_BNN_D] = {0.5f, 0.25f, -0.25f}, uq[1] = {0.5f};
    consim_bnn_config_t mc;
    consim_rollout_config_t rc;
    consim_bnn_t *bnn = NULL;
    consim_rollout_t *ro = NULL;
    consim_rng_t *rng;
    size_t bytes = 0, i, j;
    float loss = 0.0f, mean[BITS_BNN_D], var[BITS_BNN_D];
    (void)arg;
    if (!bnn_configs(group, &mc, &rc)) {
        return;
    }
    /* Exact inputs: dyadic values from index patterns (no arithmetic that could round). */
    for (i = 0; i < BITS_BNN_N; i++) {
        u[i] = (float)((int)((i * 7u) % 5u) - 2) / 4.0f;
        for (j = 0; j < BITS_BNN_D; j++) {
            x[i * BITS_BNN_D + j] = (float)((int)((i * 3u + j * 5u) % 9u) - 4) / 8.0f;
            xn[i * BITS_BNN_D + j] =
                x[i * BITS_BNN_D + j] + (float)((int)((i + 2u * j) % 5u) - 2) / 16.0f;
        }
    }
    for (i = 0; i < BITS_BNN_POLICY_PARAMS; i++) {
        pp[i] = (float)((int)((i * 5u) % 9u) - 4) / 16.0f;
    }
    if (!ok(consim_bnn_footprint(&mc, &bytes), group, "consim_bnn_footprint")) {
        return;
    }
    put_u32(group, "footprint", -1, (uint32_t)bytes);
    if (bytes > sizeof g_bnn_mem) {
        fprintf(stderr, "bits: %s: model footprint %lu above the static buffer\n", group,
                (unsigned long)bytes);
        g_failures++;
        return;
    }
    if (!ok(consim_bnn_init(g_bnn_mem, sizeof g_bnn_mem, &mc, &bnn), group, "consim_bnn_init") ||
        !ok(consim_bnn_add_transitions(bnn, x, BITS_BNN_N * BITS_BNN_D, u, BITS_BNN_N, xn,
                                       BITS_BNN_N * BITS_BNN_D),
            group, "consim_bnn_add_transitions") ||
        !ok(consim_bnn_train(bnn, 5u, &loss), group, "consim_bnn_train")) {
        return;
    }
    put_f32(group, "loss", -1, loss);
    rng = open_rng(group, BITS_INPUT_STREAM + 3u);
    if (rng == NULL) {
        return;
    }
    if (ok(consim_bnn_predict(bnn, xq, BITS_BNN_D, uq, 1u, 4u, rng, mean, BITS_BNN_D, var,
                              BITS_BNN_D),
           group, "consim_bnn_predict")) {
        put_f32s(group, "pred_mean", mean, BITS_BNN_D);
        put_f32s(group, "pred_var", var, BITS_BNN_D);
    }
    close_rng(group, rng);
    if (!ok(consim_rollout_footprint(&mc, &rc, &bytes), group, "consim_rollout_footprint")) {
        return;
    }
    put_u32(group, "rollout_footprint", -1, (uint32_t)bytes);
    if (bytes > sizeof g_rollout_mem) {
        fprintf(stderr, "bits: %s: rollout footprint %lu above the static buffer\n", group,
                (unsigned long)bytes);
        g_failures++;
        return;
    }
    if (ok(consim_rollout_init(g_rollout_mem, sizeof g_rollout_mem, &mc, &rc, &ro), group,
           "consim_rollout_init") &&
        ok(consim_rollout_run(ro, bnn, pp, BITS_BNN_POLICY_PARAMS, lo, hi, 1u, m0, BITS_BNN_D,
                              s0, BITS_BNN_D * BITS_BNN_D, means, (BITS_BNN_H + 1u) * BITS_BNN_D,
                              covs, (BITS_BNN_H + 1u) * BITS_BNN_D * BITS_BNN_D),
           group, "consim_rollout_run")) {
        put_f32s(group, "ro_means", means, (BITS_BNN_H + 1u) * BITS_BNN_D);
        put_f32s(group, "ro_covs", covs, (BITS_BNN_H + 1u) * BITS_BNN_D * BITS_BNN_D);
    }
    if (ro != NULL) {
        (void)ok(consim_rollout_deinit(ro), group, "consim_rollout_deinit");
    }
    (void)ok(consim_bnn_deinit(bnn), group, "consim_bnn_deinit");
}

/* ---- learner: a state saved on the host, restored and continued on every target ------- */
#include "learner_saved.h"

#define BITS_LEARNER_STEPS 8u
static uint64_t g_learner_mem[CONSIM_LEARNER_FOOTPRINT(5u, 16u, 16u, BITS_LEARNER_STEPS, 2u, 0u, 3u) / 8u + 1u];
static float g_lp_states[2u * BITS_LEARNER_STEPS * 4u], g_lp_actions[2u * BITS_LEARNER_STEPS * 2u],
    g_lp_features[2u * BITS_LEARNER_STEPS * 5u];
static int32_t g_lp_answers[CONSIM_LEARNER_MAX_SEGMENTS];

/* The pair of query q (as learner_pair in tests/tests/bits_golden.rs; exact values). */
static void learner_pair(uint32_t q)
{
    uint32_t k, t, j;
    for (k = 0; k < 2u; k++) {
        for (t = 0; t < BITS_LEARNER_STEPS; t++) {
            float *st = &g_lp_states[(k * BITS_LEARNER_STEPS + t) * 4u];
            st[0] = (float)t;
            st[1] = 0.0f;
            st[2] = (k == 0u && t >= 3u && t < 6u) ? (float)(q % 4u) / 8.0f : 0.0f;
            st[3] = 8.0f;
            g_lp_actions[(k * BITS_LEARNER_STEPS + t) * 2u] = 0.0f;
            g_lp_actions[(k * BITS_LEARNER_STEPS + t) * 2u + 1u] = 0.0f;
            for (j = 0; j < 5u; j++) {
                int32_t v = k == 0u ? (int32_t)((t * 5u + j + q) % 9u) - 4 : (int32_t)((t + 2u * j + q) % 7u) - 3;
                g_lp_features[(k * BITS_LEARNER_STEPS + t) * 5u + j] = (float)v / 16.0f;
            }
        }
    }
}

/* Answers the open query: question i of query q gets +1 if (i + q) is even. */
static int learner_answer(consim_learner_t *l, const char *group, uint32_t q, uint32_t *questions)
{
    consim_learner_query_t lq;
    uint32_t i;
    if (!ok(consim_learner_query(l, &lq), group, "consim_learner_query")) return 0;
    for (i = 0; i < lq.questions; i++) g_lp_answers[i] = (i + q) % 2u == 0u ? 1 : -1;
    *questions = lq.questions;
    return ok(consim_learner_answer(l, g_lp_answers, lq.questions), group, "consim_learner_answer");
}

static void case_learner(const char *group, long arg)
{
    consim_learner_config_t c;
    consim_learner_t *l = NULL;
    consim_learner_query_t lq;
    uint32_t n = 0;
    float info = 0.0f, mean[5], m = 0.0f;
    static const float w[5] = {0.5f, -0.5f, 0.5f, -0.5f, 0.5f};
    size_t len = 0;
    (void)arg;
    if (!ok(consim_learner_config_default(CONSIM_LEARNER_METHOD_EVERY, CONSIM_SCENARIO_OVERTAKING, &c), group,
            "consim_learner_config_default"))
        return;
    c.posterior.samples = 16u;
    c.posterior.evidence_capacity = 16u;
    c.max_steps = BITS_LEARNER_STEPS;
    c.max_candidates = 2u;
    c.synthesis.horizon = 0u;
    c.segmentation.min_length = 3u;
    c.seed = 11u;
    if (!ok(consim_learner_init(g_learner_mem, sizeof g_learner_mem, &c, &l), group, "consim_learner_init")) return;
    if (ok(consim_learner_restore(l, LEARNER_SAVED, LEARNER_SAVED_LEN), group, "consim_learner_restore") &&
        ok(consim_learner_query(l, &lq), group, "consim_learner_query") &&
        ok(consim_learner_information(l, &info), group, "consim_learner_information")) {
        put_u32(group, "questions", -1, lq.questions);
        put_f32(group, "information", -1, info);
        learner_pair(21u);
        if (learner_answer(l, group, 20u, &n) &&
            ok(consim_learner_next_query_from_pair(l, g_lp_states, sizeof g_lp_states / sizeof g_lp_states[0],
                                                   g_lp_actions, sizeof g_lp_actions / sizeof g_lp_actions[0],
                                                   g_lp_features, sizeof g_lp_features / sizeof g_lp_features[0],
                                                   BITS_LEARNER_STEPS, BITS_LEARNER_STEPS),
               group, "consim_learner_next_query_from_pair") &&
            learner_answer(l, group, 21u, &n) && ok(consim_learner_mean(l, mean, 5), group, "consim_learner_mean") &&
            ok(consim_learner_goodness(l, w, 5, &m, NULL), group, "consim_learner_goodness") &&
            ok(consim_learner_save_size(l, &len), group, "consim_learner_save_size")) {
            put_u32(group, "questions21", -1, n);
            put_f32s(group, "mean", mean, 5);
            put_f32(group, "goodness", -1, m);
            put_u32(group, "save_len", -1, (uint32_t)len);
        }
    }
    (void)ok(consim_learner_deinit(l), group, "consim_learner_deinit");
}

/* The embedded policy 5-32-32-2 (thesis chapter 4's MLP with tanh squashing into the action
 * box): initial weights from seed 7, the actions for four fixed dyadic states, the saved
 * length and the saved blob's CRC-32 (its last word: a digest of every weight). */
#define BITS_POLICY_D 5u
#define BITS_POLICY_U 2u
static uint64_t g_policy_mem[CONSIM_POLICY_FOOTPRINT(BITS_POLICY_D, BITS_POLICY_U, 32u, 2u) / 8u + 1u];
static unsigned char g_policy_blob[CONSIM_POLICY_SAVE_BYTES(BITS_POLICY_D, BITS_POLICY_U, 32u, 2u)];

static void case_policy(const char *group, long arg)
{
    consim_policy_config_t c;
    consim_policy_t *p = NULL;
    float x[BITS_POLICY_D], u[4u * BITS_POLICY_U];
    size_t len = 0, k;
    (void)arg;
    if (!ok(consim_policy_config_default(BITS_POLICY_D, BITS_POLICY_U, 32u, 2u, &c), group,
            "consim_policy_config_default"))
        return;
    c.action_low[0] = -0.5f;
    c.action_high[0] = 0.5f;
    c.action_low[1] = -3.0f;
    c.action_high[1] = 2.0f;
    c.seed = 7u;
    if (!ok(consim_policy_init(g_policy_mem, sizeof g_policy_mem, &c, &p), group, "consim_policy_init")) return;
    for (k = 0; k < 4u; k++) {
        /* Exact in binary32 (dyadic), whatever the compiler fuses. */
        x[0] = (float)k * 0.25f - 0.5f;
        x[1] = 1.5f - (float)k * 0.125f;
        x[2] = (float)k * 0.0625f;
        x[3] = 1.0f + 0.5f * (float)k;
        x[4] = -0.5f;
        if (!ok(consim_policy_act(p, x, BITS_POLICY_D, u + k * BITS_POLICY_U, BITS_POLICY_U), group,
                "consim_policy_act"))
            return;
    }
    if (ok(consim_policy_save(p, g_policy_blob, sizeof g_policy_blob, &len), group, "consim_policy_save") &&
        len == sizeof g_policy_blob) {
        put_f32s(group, "actions", u, 4u * BITS_POLICY_U);
        put_u32(group, "save_len", -1, (uint32_t)len);
        put_u32(group, "crc", -1,
                (uint32_t)g_policy_blob[len - 4] | ((uint32_t)g_policy_blob[len - 3] << 8) |
                    ((uint32_t)g_policy_blob[len - 2] << 16) | ((uint32_t)g_policy_blob[len - 1] << 24));
    }
    (void)ok(consim_policy_deinit(p), group, "consim_policy_deinit");
}

/* The table of computations, run in order. Append new cases at the end. */
static const struct bits_case {
    const char *group;
    void (*run)(const char *group, long arg);
    long arg;
} BITS_CASES[] = {
    {"abi", case_abi, 0},
    {"rng0", case_rng, 0},
    {"rng3", case_rng, 3},
    {"rng32", case_rng, 32},
    {"rng255", case_rng, 255},
    {"dot", case_dot, 0},
    {"lse", case_logsumexp, 0},
    {"chol", case_cholesky, 0},
    {"status", case_status, 0},
    {"bnn", case_bnn, 0},
    {"learner", case_learner, 0},
    {"normals", case_normals, 41},
    {"policy", case_policy, 0},
};

#define BITS_NCASES (sizeof BITS_CASES / sizeof BITS_CASES[0])

#ifdef BITS_STACK_PROBE
/* Provided by the firmware startup (examples_c/embedded/startup.c): paints the stack below
 * the caller's stack pointer, and returns the bytes below it that were written since. */
void bits_stack_paint(void);
unsigned long bits_stack_used(void);
static unsigned long g_stack[BITS_NCASES];
#endif

int main(void)
{
    size_t i;
    for (i = 0; i < BITS_NCASES; i++) {
#ifdef BITS_STACK_PROBE
        bits_stack_paint();
        BITS_CASES[i].run(BITS_CASES[i].group, BITS_CASES[i].arg);
        g_stack[i] = bits_stack_used();
#else
        BITS_CASES[i].run(BITS_CASES[i].group, BITS_CASES[i].arg);
#endif
    }
    for (i = 0; i < g_count; i++) {
        const struct bits_value *v = &g_values[i];
        if (v->index < 0) {
            printf("%s.%s 0x%08lx\n", v->group, v->name, (unsigned long)v->bits);
        } else {
            printf("%s.%s[%ld] 0x%08lx\n", v->group, v->name, v->index, (unsigned long)v->bits);
        }
    }
#ifdef BITS_STACK_PROBE
    for (i = 0; i < BITS_NCASES; i++) {
        printf("# stack %s %lu\n", BITS_CASES[i].group, g_stack[i]);
    }
#endif
    printf("# bits: %lu values, %d failures\n", (unsigned long)g_count, g_failures);
    return g_failures == 0 ? 0 : 1;
}
