/* bnn: the BNN dynamics model and particle rollouts through the C ABI.
 *
 * Collects transitions of the ConSim overtaking scenario through the C API (consim_world_*:
 * ego state x, y, heading, speed; action steering, acceleration; dt 0.1 s), alternating
 * scripted-expert and random-action episodes, trains a consim_bnn_t on them, and checks:
 *  - the one-step prediction error on held-out episodes is well below (< 0.5x) the
 *    constant-velocity baseline;
 *  - a particle rollout (consim_rollout_t) under a constant-action policy follows ConSim
 *    driven by the same action (mean path printed side by side);
 *  - bad input returns the documented status and changes nothing.
 * Exits 0 only if every check passes. */
#include "consim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"

#define D 4
#define U 2
#define EPISODES 12
#define HORIZON 148
#define N_TRAIN (EPISODES * HORIZON)
#define TEST_EPISODES 3
#define K 64
#define H 30
#define DT 0.1f

typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT];
} rng_mem_t;

typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_WORLD_FOOTPRINT];
} world_mem_t;

static void *aligned_block(size_t n) {
    /* malloc returns memory aligned for any standard type (>= 8 bytes = CONSIM_ALIGN). */
    return malloc(n);
}

/* One ConSim overtaking episode (reset with `seed`) as transitions appended to xs/us/xn at
 * `*n`: driven by the scripted expert if `expert` is non-zero, else by uniform random actions
 * (steering within +-0.15 rad, acceleration within +-2.5 m/s^2) drawn from `rng`. */
static void episode(consim_world_t *w, const consim_expert_config_t *ex, int expert,
                    uint64_t seed, consim_rng_t *rng, float *xs, float *us, float *xn, size_t *n,
                    size_t cap) {
    static float states[HORIZON * D], actions[HORIZON * U], npc[HORIZON * D];
    float start[D], npc0[D];
    size_t steps = 0, i;
    CHECK_STATUS(consim_world_reset(w, seed), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_state(w, start, 4, npc0, 4), CONSIM_STATUS_OK);
    if (expert) {
        CHECK_STATUS(consim_world_run_expert(w, ex, seed, states, HORIZON * D, actions,
                                             HORIZON * U, npc, HORIZON * D, &steps),
                     CONSIM_STATUS_OK);
    } else {
        float r[HORIZON * U];
        CHECK_STATUS(consim_rng_fill_uniform(rng, r, HORIZON * U), CONSIM_STATUS_OK);
        for (i = 0; i < HORIZON; i++) {
            actions[i * U] = 0.3f * r[i * U] - 0.15f;
            actions[i * U + 1] = 5.0f * r[i * U + 1] - 2.5f;
        }
        CHECK_STATUS(consim_world_rollout(w, actions, HORIZON * U, HORIZON, states, HORIZON * D,
                                          npc, HORIZON * D, &steps),
                     CONSIM_STATUS_OK);
    }
    for (i = 0; i < steps && *n < cap; i++, (*n)++) {
        memcpy(&xs[*n * D], i == 0 ? start : &states[(i - 1) * D], D * sizeof(float));
        memcpy(&us[*n * U], &actions[i * U], U * sizeof(float));
        memcpy(&xn[*n * D], &states[i * D], D * sizeof(float));
    }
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
    CHECK(bytes == CONSIM_BNN_FOOTPRINT(D, U, 64, 2, N_TRAIN, 64, 32));
    /* The macro equals the function over a grid of configurations (all hidden widths equal). */
    {
        static const unsigned grid[][7] = {
            {1, 1, 1, 0, 1, 1, 1},      {4, 2, 64, 2, 1776, 64, 32}, {7, 2, 32, 2, 500, 32, 64},
            {5, 2, 200, 2, 1000, 100, 64}, {3, 1, 8, 2, 16, 8, 4},     {32, 16, 1024, 4, 3, 4096, 1},
            {6, 3, 5, 1, 10, 7, 9},     {2, 1, 3, 3, 100, 1, 200},   {9, 4, 2, 0, 50, 20, 30},
        };
        for (size_t g = 0; g < sizeof grid / sizeof grid[0]; g++) {
            consim_bnn_config_t c;
            size_t fb = 0;
            CHECK_STATUS(consim_bnn_config_default(grid[g][0], grid[g][1], grid[g][2], grid[g][3],
                                                   grid[g][4], &c),
                         CONSIM_STATUS_OK);
            c.batch = grid[g][5];
            c.max_samples = grid[g][6];
            CHECK_STATUS(consim_bnn_footprint(&c, &fb), CONSIM_STATUS_OK);
            CHECK(fb == CONSIM_BNN_FOOTPRINT(grid[g][0], grid[g][1], grid[g][2], grid[g][3],
                                             grid[g][4], grid[g][5], grid[g][6]));
        }
        printf("CONSIM_BNN_FOOTPRINT equals consim_bnn_footprint on %zu configurations\n",
               sizeof grid / sizeof grid[0]);
    }
    void *mem = aligned_block(bytes);
    consim_bnn_t *bnn = NULL;
    CHECK_STATUS(consim_bnn_init(mem, bytes - 8, &cfg, &bnn), CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK(bnn == NULL);
    CHECK_STATUS(consim_bnn_init(mem, bytes, &cfg, &bnn), CONSIM_STATUS_OK);

    /* Uniform numbers from the library's own seeded stream. */
    rng_mem_t rng_mem;
    consim_rng_t *rng = NULL;
    CHECK_STATUS(consim_rng_init(rng_mem.bytes, sizeof rng_mem.bytes, 7, 32, &rng), CONSIM_STATUS_OK);

    /* ConSim overtaking: alternate expert and random-action episodes. */
    world_mem_t wmem;
    consim_world_t *w = NULL;
    consim_world_config_t wc;
    consim_expert_config_t ex;
    memset(&wc, 0, sizeof wc);
    wc.scenario = CONSIM_SCENARIO_OVERTAKING;
    wc.dt = DT;
    CHECK_STATUS(consim_expert_default_config(CONSIM_SCENARIO_OVERTAKING, &ex), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_init(wmem.bytes, sizeof wmem.bytes, &wc, 0, &w), CONSIM_STATUS_OK);
    static float xs[N_TRAIN * D], us[N_TRAIN * U], xn[N_TRAIN * D];
    size_t n_train = 0;
    for (int e = 0; e < EPISODES; e++) {
        episode(w, &ex, e % 2 == 0, (uint64_t)e, rng, xs, us, xn, &n_train, N_TRAIN);
    }
    printf("collected %zu ConSim overtaking transitions (%d episodes, expert and random)\n",
           n_train, EPISODES);
    CHECK(n_train > N_TRAIN / 2);
    CHECK_STATUS(consim_bnn_add_transitions(bnn, xs, n_train * D, us, n_train * U, xn,
                                            n_train * D),
                 CONSIM_STATUS_OK);
    size_t len = 0;
    CHECK_STATUS(consim_bnn_len(bnn, &len), CONSIM_STATUS_OK);
    CHECK(len == n_train);
    /* Per-dimension standard deviation of the training state changes (error units). */
    double sd[D];
    for (int j = 0; j < D; j++) {
        double m = 0.0, q = 0.0;
        for (size_t i = 0; i < n_train; i++) m += xn[i * D + j] - xs[i * D + j];
        m /= (double)n_train;
        for (size_t i = 0; i < n_train; i++) {
            double e = xn[i * D + j] - xs[i * D + j] - m;
            q += e * e;
        }
        sd[j] = sqrt(q / (double)n_train) + 1e-6;
    }
    float loss0 = 0.0f, loss = 0.0f;
    CHECK_STATUS(consim_bnn_train(bnn, 1, &loss0), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_bnn_train(bnn, 2000, &loss), CONSIM_STATUS_OK);
    printf("training objective: %.3f after 1 step, %.3f after 2001 steps\n", loss0, loss);
    CHECK(loss < loss0);

    /* One-step error on held-out episodes (other seeds) vs the constant-velocity baseline,
     * per dimension in units of the training state changes' standard deviation. */
    rng_mem_t prng_mem;
    consim_rng_t *prng = NULL;
    CHECK_STATUS(consim_rng_init(prng_mem.bytes, sizeof prng_mem.bytes, 8, 33, &prng), CONSIM_STATUS_OK);
    static float txs[TEST_EPISODES * HORIZON * D], tus[TEST_EPISODES * HORIZON * U],
        txn[TEST_EPISODES * HORIZON * D];
    size_t n_test = 0;
    for (int e = 0; e < TEST_EPISODES; e++) {
        episode(w, &ex, e % 2 == 0, 1000u + (uint64_t)e, rng, txs, tus, txn, &n_test,
                TEST_EPISODES * HORIZON);
    }
    double se_model = 0.0, se_cv = 0.0;
    for (size_t i = 0; i < n_test; i++) {
        const float *s = &txs[i * D], *u = &tus[i * U], *nx = &txn[i * D];
        float m[D], v[D];
        CHECK_STATUS(consim_bnn_predict(bnn, s, D, u, U, 32, prng, m, D, v, D), CONSIM_STATUS_OK);
        float cv[D] = {s[3] * cosf(s[2]) * DT, s[3] * sinf(s[2]) * DT, 0.0f, 0.0f};
        for (int j = 0; j < D; j++) {
            double t = (double)nx[j] - (double)s[j];
            se_model += (m[j] - t) * (m[j] - t) / (sd[j] * sd[j]);
            se_cv += (cv[j] - t) * (cv[j] - t) / (sd[j] * sd[j]);
        }
    }
    double rmse_model = sqrt(se_model / (double)n_test), rmse_cv = sqrt(se_cv / (double)n_test);
    printf("one-step RMSE over %zu held-out ConSim transitions (units of std(dx)): model %.4f, "
           "constant velocity %.4f\n",
           n_test, rmse_model, rmse_cv);
    CHECK(rmse_model < 0.5 * rmse_cv);

    /* Rollout: policy 4-16-2 with zero weights, so u = mid + half*tanh(bias) (steering,
     * acceleration); compared with ConSim driven by that constant action. */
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
    pp[(D + 1) * 16 + 16 * U + 0] = 0.1f; /* bias of the steering output */
    pp[(D + 1) * 16 + 16 * U + 1] = 0.4f; /* bias of the acceleration output */
    const float lo[U] = {-0.15f, -2.5f}, hi[U] = {0.15f, 2.5f};
    float u_const[H * U];
    for (int t = 0; t < H; t++) {
        for (int j = 0; j < U; j++) {
            u_const[t * U + j] = 0.5f * (hi[j] + lo[j]) +
                                 0.5f * (hi[j] - lo[j]) * tanhf(pp[(D + 1) * 16 + 16 * U + j]);
        }
    }
    float m0[D], npc0[D];
    CHECK_STATUS(consim_world_reset(w, 2000), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_state(w, m0, 4, npc0, 4), CONSIM_STATUS_OK);
    static float sim[H * D], sim_npc[H * D];
    size_t sim_steps = 0;
    CHECK_STATUS(consim_world_rollout(w, u_const, H * U, H, sim, H * D, sim_npc, H * D,
                                      &sim_steps),
                 CONSIM_STATUS_OK);
    CHECK(sim_steps == H);
    float s0[D * D];
    memset(s0, 0, sizeof s0);
    for (int j = 0; j < D; j++) s0[j * D + j] = 1e-3f;
    static float means[(H + 1) * D], covs[(H + 1) * D * D];
    CHECK_STATUS(consim_rollout_run(ro, bnn, pp, NP, lo, hi, U, m0, D, s0, D * D, means,
                                    (H + 1) * D, covs, (H + 1) * D * D),
                 CONSIM_STATUS_OK);
    printf("step   rollout mean (x, y, heading, v)        ConSim                      std(x)\n");
    double max_pos_err = 0.0;
    for (int t = 0; t <= H; t++) {
        const float *truth = t == 0 ? m0 : &sim[(t - 1) * D];
        if (t % 5 == 0) {
            printf("%4d  %7.3f %7.3f %6.3f %6.3f   %7.3f %7.3f %6.3f %6.3f   %.3f\n", t,
                   means[t * D], means[t * D + 1], means[t * D + 2], means[t * D + 3], truth[0],
                   truth[1], truth[2], truth[3], sqrt(covs[t * D * D]));
        }
        double e = hypot(means[t * D] - truth[0], means[t * D + 1] - truth[1]);
        if (e > max_pos_err) max_pos_err = e;
    }
    printf("largest position error of the rollout mean over %d steps (%.1f s): %.3f m\n", H,
           H * DT, max_pos_err);
    CHECK(max_pos_err < 3.0);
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
    CHECK(len == n_train);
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
    CHECK_STATUS(consim_world_deinit(w), CONSIM_STATUS_OK);
    free(rmem);
    free(mem);
    printf("bnn: %d checks, %d failed\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
