/* bnn: the BNN dynamics model and particle rollouts through the C ABI.
 *
 * Generates transitions of a kinematic bicycle car (state x, y, heading, speed; action
 * acceleration, steering; dt 0.1 s) in C, trains a consim_bnn_t on them, and checks:
 *  - the one-step prediction error on fresh transitions is well below (< 0.5x) the
 *    constant-velocity baseline;
 *  - a particle rollout (consim_rollout_t) under a constant-action policy follows the car
 *    simulated in C (mean path printed side by side);
 *  - bad input returns the documented status and changes nothing.
 * (Data from the ConSim simulator itself is pending: the synthetic car stands in for it.)
 * Exits 0 only if every check passes. */
#include "consim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;
static int checks = 0;

#define CHECK(cond)                                                                  \
    do {                                                                             \
        checks++;                                                                    \
        if (!(cond)) {                                                               \
            failures++;                                                              \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
        }                                                                            \
    } while (0)

#define CHECK_STATUS(expr, want)                                                     \
    do {                                                                             \
        consim_status_t got_ = (expr);                                               \
        checks++;                                                                    \
        if (got_ != (want)) {                                                        \
            failures++;                                                              \
            fprintf(stderr, "%s:%d: %s returned %d (%s), want %d\n", __FILE__, __LINE__, \
                    #expr, (int)got_, consim_status_str(got_), (int)(want));          \
        }                                                                            \
    } while (0)

#define D 4
#define U 2
#define N_TRAIN 1500
#define N_TEST 200
#define K 64
#define H 30
#define DT 0.1f

static void car_step(const float *s, const float *u, float *out) {
    float beta = atanf(0.5f * tanf(u[1]));
    out[0] = s[0] + s[3] * cosf(s[2] + beta) * DT;
    out[1] = s[1] + s[3] * sinf(s[2] + beta) * DT;
    out[2] = s[2] + s[3] * sinf(beta) / 2.5f * DT;
    out[3] = s[3] + u[0] * DT;
}

/* A random state/action from uniforms r[0..6). */
static void random_sa(const float *r, float *s, float *u) {
    s[0] = -20.0f + 40.0f * r[0];
    s[1] = -6.0f + 12.0f * r[1];
    s[2] = -0.5f + 1.0f * r[2];
    s[3] = 2.0f + 13.0f * r[3];
    u[0] = -3.0f + 6.0f * r[4];
    u[1] = -0.3f + 0.6f * r[5];
}

typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT];
} rng_mem_t;

static void *aligned_block(size_t n) {
    /* malloc returns memory aligned for any standard type (>= 8 bytes = CONSIM_ALIGN). */
    return malloc(n);
}

int main(void) {
    consim_bnn_config_t cfg;
    CHECK_STATUS(consim_bnn_config_default(D, U, 64, 2, N_TRAIN, &cfg), CONSIM_STATUS_OK);
    cfg.batch = 64;
    cfg.max_samples = 32;
    cfg.learning_rate = 3e-3f;
    cfg.seed = 2;
    size_t bytes = 0;
    CHECK_STATUS(consim_bnn_footprint(&cfg, &bytes), CONSIM_STATUS_OK);
    printf("bnn %u-64-64-%u with %d transitions: footprint %zu bytes\n", D + U, 2 * D, N_TRAIN,
           bytes);
    void *mem = aligned_block(bytes);
    consim_bnn_t *bnn = NULL;
    CHECK_STATUS(consim_bnn_init(mem, bytes - 8, &cfg, &bnn), CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK(bnn == NULL);
    CHECK_STATUS(consim_bnn_init(mem, bytes, &cfg, &bnn), CONSIM_STATUS_OK);

    /* Uniform numbers from the library's own seeded stream. */
    rng_mem_t rng_mem;
    consim_rng_t *rng = NULL;
    CHECK_STATUS(consim_rng_init(rng_mem.bytes, sizeof rng_mem.bytes, 7, 32, &rng), CONSIM_STATUS_OK);

    static float xs[N_TRAIN * D], us[N_TRAIN * U], xn[N_TRAIN * D];
    for (int i = 0; i < N_TRAIN; i++) {
        float r[6];
        CHECK_STATUS(consim_rng_fill_uniform(rng, r, 6), CONSIM_STATUS_OK);
        random_sa(r, &xs[i * D], &us[i * U]);
        car_step(&xs[i * D], &us[i * U], &xn[i * D]);
    }
    CHECK_STATUS(consim_bnn_add_transitions(bnn, xs, N_TRAIN * D, us, N_TRAIN * U, xn,
                                            N_TRAIN * D),
                 CONSIM_STATUS_OK);
    size_t len = 0;
    CHECK_STATUS(consim_bnn_len(bnn, &len), CONSIM_STATUS_OK);
    CHECK(len == N_TRAIN);
    float loss0 = 0.0f, loss = 0.0f;
    CHECK_STATUS(consim_bnn_train(bnn, 1, &loss0), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_bnn_train(bnn, 2000, &loss), CONSIM_STATUS_OK);
    printf("training objective: %.3f after 1 step, %.3f after 2001 steps\n", loss0, loss);
    CHECK(loss < loss0);

    /* One-step error on fresh transitions vs the constant-velocity baseline. */
    rng_mem_t prng_mem;
    consim_rng_t *prng = NULL;
    CHECK_STATUS(consim_rng_init(prng_mem.bytes, sizeof prng_mem.bytes, 8, 33, &prng), CONSIM_STATUS_OK);
    double se_model = 0.0, se_cv = 0.0;
    for (int i = 0; i < N_TEST; i++) {
        float r[6], s[D], u[U], nx[D], m[D], v[D];
        CHECK_STATUS(consim_rng_fill_uniform(rng, r, 6), CONSIM_STATUS_OK);
        random_sa(r, s, u);
        car_step(s, u, nx);
        CHECK_STATUS(consim_bnn_predict(bnn, s, D, u, U, 32, prng, m, D, v, D), CONSIM_STATUS_OK);
        float cv[D] = {s[3] * cosf(s[2]) * DT, s[3] * sinf(s[2]) * DT, 0.0f, 0.0f};
        for (int j = 0; j < D; j++) {
            double t = (double)nx[j] - (double)s[j];
            se_model += (m[j] - t) * (m[j] - t);
            se_cv += (cv[j] - t) * (cv[j] - t);
        }
    }
    double rmse_model = sqrt(se_model / N_TEST), rmse_cv = sqrt(se_cv / N_TEST);
    printf("one-step RMSE over %d fresh transitions: model %.4f, constant velocity %.4f\n", N_TEST,
           rmse_model, rmse_cv);
    CHECK(rmse_model < 0.5 * rmse_cv);

    /* Rollout: policy 4-16-2 with zero weights, so u = mid + half*tanh(bias). */
    consim_rollout_config_t rc;
    memset(&rc, 0, sizeof rc);
    rc.particles = K;
    rc.horizon = H;
    rc.policy_depth = 1;
    rc.policy_hidden[0] = 16;
    rc.policy_dropout = 0.0f;
    rc.jitter = 1e-6f;
    rc.jitter_tries = 6;
    rc.seed = 11;
    size_t rbytes = 0;
    CHECK_STATUS(consim_rollout_footprint(&cfg, &rc, &rbytes), CONSIM_STATUS_OK);
    printf("rollout K=%d H=%d: footprint %zu bytes\n", K, H, rbytes);
    void *rmem = aligned_block(rbytes);
    consim_rollout_t *ro = NULL;
    CHECK_STATUS(consim_rollout_init(rmem, rbytes, &cfg, &rc, &ro), CONSIM_STATUS_OK);
    enum { NP = (D + 1) * 16 + (16 + 1) * U };
    float pp[NP];
    memset(pp, 0, sizeof pp);
    pp[(D + 1) * 16 + 16 * U + 0] = 0.3f; /* bias of the acceleration output */
    pp[(D + 1) * 16 + 16 * U + 1] = 0.2f; /* bias of the steering output */
    const float lo[U] = {-3.0f, -0.3f}, hi[U] = {3.0f, 0.3f};
    float u_const[U];
    for (int j = 0; j < U; j++) {
        u_const[j] = 0.5f * (hi[j] + lo[j]) + 0.5f * (hi[j] - lo[j]) * tanhf(pp[(D + 1) * 16 + 16 * U + j]);
    }
    const float m0[D] = {0.0f, 0.0f, 0.0f, 8.0f};
    float s0[D * D];
    memset(s0, 0, sizeof s0);
    for (int j = 0; j < D; j++) s0[j * D + j] = 1e-3f;
    static float means[(H + 1) * D], covs[(H + 1) * D * D];
    CHECK_STATUS(consim_rollout_run(ro, bnn, pp, NP, lo, hi, U, m0, D, s0, D * D, means,
                                    (H + 1) * D, covs, (H + 1) * D * D),
                 CONSIM_STATUS_OK);
    float truth[D];
    memcpy(truth, m0, sizeof truth);
    printf("step   rollout mean (x, y, heading, v)        car simulated in C          std(x)\n");
    double max_pos_err = 0.0;
    for (int t = 0; t <= H; t++) {
        if (t % 5 == 0) {
            printf("%4d  %7.3f %7.3f %6.3f %6.3f   %7.3f %7.3f %6.3f %6.3f   %.3f\n", t,
                   means[t * D], means[t * D + 1], means[t * D + 2], means[t * D + 3], truth[0],
                   truth[1], truth[2], truth[3], sqrt(covs[t * D * D]));
        }
        double e = hypot(means[t * D] - truth[0], means[t * D + 1] - truth[1]);
        if (e > max_pos_err) max_pos_err = e;
        float nx[D];
        car_step(truth, u_const, nx);
        memcpy(truth, nx, sizeof truth);
    }
    printf("largest position error of the rollout mean over %d steps: %.3f m\n", H, max_pos_err);
    CHECK(max_pos_err < 1.5);
    static float parts[(H + 1) * K * D];
    CHECK_STATUS(consim_rollout_particles(ro, parts, (H + 1) * K * D), CONSIM_STATUS_OK);
    /* The particles' sample mean at the last step equals the reported mean. */
    for (int j = 0; j < D; j++) {
        double s = 0.0;
        for (int k = 0; k < K; k++) s += parts[(H * K + k) * D + j];
        CHECK(fabs(s / K - means[H * D + j]) < 1e-3 * (1.0 + fabs(means[H * D + j])));
    }

    /* Bad input: documented status, nothing changes. */
    float nan_x[D] = {0.0f, NAN, 0.0f, 1.0f}, zero_u[U] = {0.0f, 0.0f};
    CHECK_STATUS(consim_bnn_add_transitions(bnn, nan_x, D, zero_u, U, nan_x, D),
                 CONSIM_STATUS_NON_FINITE);
    CHECK_STATUS(consim_bnn_len(bnn, &len), CONSIM_STATUS_OK);
    CHECK(len == N_TRAIN);
    float m[D] = {5, 5, 5, 5}, v[D] = {5, 5, 5, 5};
    CHECK_STATUS(consim_bnn_predict(bnn, m0, D, zero_u, U, 33, prng, m, D, v, D),
                 CONSIM_STATUS_CAPACITY_EXCEEDED);
    CHECK_STATUS(consim_bnn_predict(bnn, m0, D, zero_u, U, 0, prng, m, D, v, D),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK(m[0] == 5.0f && v[3] == 5.0f);
    float bad_cov[D * D];
    memcpy(bad_cov, s0, sizeof bad_cov);
    bad_cov[0] = -1.0f;
    float means2[(H + 1) * D];
    memcpy(means2, means, sizeof means2);
    CHECK_STATUS(consim_rollout_run(ro, bnn, pp, NP, lo, hi, U, m0, D, bad_cov, D * D, means2,
                                    (H + 1) * D, covs, (H + 1) * D * D),
                 CONSIM_STATUS_NOT_POSITIVE_DEFINITE);
    CHECK(memcmp(means2, means, sizeof means2) == 0);
    CHECK_STATUS(consim_rollout_run(ro, bnn, pp, NP - 1, lo, hi, U, m0, D, s0, D * D, means2,
                                    (H + 1) * D, covs, (H + 1) * D * D),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    consim_rollout_config_t big = rc;
    big.particles = 70000;
    CHECK_STATUS(consim_rollout_footprint(&cfg, &big, &rbytes), CONSIM_STATUS_CAPACITY_EXCEEDED);
    consim_bnn_config_t wide = cfg;
    wide.hidden[0] = 5000;
    CHECK_STATUS(consim_bnn_footprint(&wide, &bytes), CONSIM_STATUS_CAPACITY_EXCEEDED);
    CHECK_STATUS(consim_bnn_train((consim_bnn_t *)(void *)ro, 1, &loss),
                 CONSIM_STATUS_INVALID_HANDLE);

    CHECK_STATUS(consim_rollout_deinit(ro), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rollout_deinit(ro), CONSIM_STATUS_INVALID_HANDLE);
    CHECK_STATUS(consim_bnn_deinit(bnn), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_bnn_train(bnn, 1, &loss), CONSIM_STATUS_INVALID_HANDLE);
    CHECK_STATUS(consim_rng_deinit(rng), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_deinit(prng), CONSIM_STATUS_OK);
    free(rmem);
    free(mem);
    printf("bnn: %d checks, %d failed\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
