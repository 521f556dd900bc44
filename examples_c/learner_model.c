/* learner_model: a learner with the grid user model of issue 17 (consim_learner_config_t.model
 * = CONSIM_LEARNER_MODEL_GAMMA: the user's discount γ unknown on {0.9, 0.95, 0.98, 0.99, 1})
 * against the exact posterior of the same model computed here, independently, in double.
 *
 * A 2-D reward, 14 pairs of 20-step trajectories with per-step features, answered by a
 * myopic rule (the sign of w_true·ψ_γ with γ = 0.9, ψ_γ the discounted feature difference).
 * The exact posterior: w on a square grid of the unit disc, the likelihood summed over the
 * five γ cells (σ(w·ψ_γ) per answer, β = 1), ψ_γ by Horner over each trajectory's steps.
 *
 * Checks: the learner's posterior mean (consim_learner_mean: the grid posterior's) and its γ
 * weights (consim_learner_model_weights) match the exact ones (0.03 and 0.02); the cells
 * outside the model are 0 and the weights sum to 1; the data discriminate (more weight on γ =
 * 0.9 than on 1); the grid model's footprint exceeds the summing one's by its documented
 * 4·(C·(5d + 1) + M·(d + 3 + K) + 2d²) bytes (K = 5 cells of γ, no candidates; within a
 * 16-byte row and the alignment); saved and
 * restored into fresh memory it gives the same mean bits and save bytes; unsupported uses
 * fail and change nothing: the deferred answer (INVALID_ARGUMENT), an unknown model
 * (UNKNOWN_ENUM), "about equal" answers (δ > 0: INVALID_ARGUMENT), cell weights of a summing
 * learner (INVALID_ARGUMENT), a short weights array (DIMENSION_MISMATCH). */
#include "check.h"

#include <math.h>
#include <string.h>

#define DIM 2u
#define STEPS 20u
#define PAIRS 14u
#define SAMPLES 256u
#define GRID_SAMPLES 2048u
#define CAPACITY 16u
#define GAMMAS 5u
#define MEM_BYTES (256u * 1024u)

typedef union {
    uint64_t align;
    unsigned char bytes[MEM_BYTES];
} mem_t;

static mem_t mem_a, mem_b, mem_s;
static unsigned char save_a[MEM_BYTES], save_b[MEM_BYTES];
static float states[2 * STEPS * 4], actions[2 * STEPS * 2];
static float features[PAIRS][2 * STEPS * DIM];
static int32_t answers[PAIRS];
static double psi[PAIRS][GAMMAS][DIM];
static const double GAMMA[GAMMAS] = {0.9, 0.95, 0.98, 0.99, 1.0};
static const double W_TRUE[DIM] = {0.6, -0.8};

/* A small linear congruential generator: uniform in [-1, 1). */
static uint32_t lcg_state = 12345u;
static double lcg(void) {
    lcg_state = lcg_state * 1664525u + 1013904223u;
    return (double)(lcg_state >> 8) / 8388608.0 - 1.0;
}

/* ψ_γ = Σ_t γ^(T−1−t) (φ_A(t) − φ_B(t)) by Horner in time order. */
static void discounted(const float *f, double gamma, double out[DIM]) {
    uint32_t t, d;
    for (d = 0; d < DIM; d++) out[d] = 0.0;
    for (t = 0; t < STEPS; t++)
        for (d = 0; d < DIM; d++)
            out[d] = gamma * out[d] + ((double)f[t * DIM + d] - (double)f[(STEPS + t) * DIM + d]);
}

static consim_learner_config_t config(uint32_t model) {
    consim_learner_config_t c;
    consim_status_t s = consim_learner_config_default(CONSIM_LEARNER_METHOD_WHOLE,
                                                      CONSIM_SCENARIO_OVERTAKING, &c);
    CHECK_STATUS(s, CONSIM_STATUS_OK);
    c.posterior.dim = DIM;
    c.posterior.samples = SAMPLES;
    c.posterior.evidence_capacity = CAPACITY;
    c.max_steps = STEPS;
    c.max_candidates = 0;
    c.synthesis.horizon = 0;
    c.seed = 7;
    c.model = model;
    c.model_samples = model == CONSIM_LEARNER_MODEL_SUMMING ? 0u : GRID_SAMPLES;
    return c;
}

static consim_learner_t *make(mem_t *m, const consim_learner_config_t *c) {
    consim_learner_t *l = NULL;
    CHECK_STATUS(consim_learner_init(m->bytes, sizeof m->bytes, c, &l), CONSIM_STATUS_OK);
    return l;
}

/* Feeds every pair and its answer; returns 0 on success. */
static int feed(consim_learner_t *l) {
    uint32_t q;
    for (q = 0; q < PAIRS; q++) {
        consim_learner_query_t info;
        consim_status_t s = consim_learner_next_query_from_pair(
            l, states, 2 * STEPS * 4, actions, 2 * STEPS * 2, features[q], 2 * STEPS * DIM, STEPS,
            STEPS);
        CHECK_STATUS(s, CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_query(l, &info), CONSIM_STATUS_OK);
        CHECK(info.ask == CONSIM_LEARNER_ASK_WHOLE && info.questions == 1);
        CHECK_STATUS(consim_learner_answer(l, &answers[q], 1), CONSIM_STATUS_OK);
    }
    return 0;
}

int main(void) {
    uint32_t q, t, g, d;
    consim_learner_config_t cg = config(CONSIM_LEARNER_MODEL_GAMMA);
    consim_learner_config_t cs = config(CONSIM_LEARNER_MODEL_SUMMING);
    consim_learner_config_t bad;
    consim_learner_t *la, *lb, *ls;
    size_t fg = 0, fs = 0, n_a = 0, n_b = 0, extra;
    float mean[DIM], mean_b[DIM], weights[CONSIM_LEARNER_MODEL_CELLS], before[DIM];
    double exact_mean[DIM] = {0.0, 0.0}, exact_g[GAMMAS] = {0, 0, 0, 0, 0}, z = 0.0;
    double wsum = 0.0, worst_g = 0.0;
    int i, j, k = 150;

    /* The data: straight trajectories (the states only feed the segmentation, unused by the
     * whole method), per-step features 0.2·U(-1, 1) plus A's biases, answers of the myopic
     * rule. */
    for (t = 0; t < 2 * STEPS; t++) {
        states[t * 4] = (float)(t % STEPS);
        states[t * 4 + 1] = 0.0f;
        states[t * 4 + 2] = 0.0f;
        states[t * 4 + 3] = 10.0f;
        actions[t * 2] = 0.0f;
        actions[t * 2 + 1] = 0.0f;
    }
    for (q = 0; q < PAIRS; q++) {
        /* A's early steps (0..14) lean one way, its last 5 steps another, so that the user
         * who discounts (γ = 0.9: the last steps count) and the summing one disagree. */
        double early[DIM], late[DIM];
        for (d = 0; d < DIM; d++) {
            early[d] = 0.4 * lcg();
            late[d] = 1.2 * lcg();
        }
        for (t = 0; t < 2 * STEPS; t++)
            for (d = 0; d < DIM; d++) {
                double bias = t >= STEPS ? 0.0 : (t < STEPS - 5u ? early[d] : late[d]);
                features[q][t * DIM + d] = (float)(0.2 * lcg() + bias);
            }
        for (g = 0; g < GAMMAS; g++) discounted(features[q], GAMMA[g], psi[q][g]);
        answers[q] = W_TRUE[0] * psi[q][0][0] + W_TRUE[1] * psi[q][0][1] >= 0.0 ? 1 : -1;
    }

    /* Footprints and the configuration checks (nothing is initialised on error). */
    CHECK_STATUS(consim_learner_footprint(&cg, &fg), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_footprint(&cs, &fs), CONSIM_STATUS_OK);
    extra = 4u * (CAPACITY * (5u * DIM + 1u) + GRID_SAMPLES * (DIM + 3u + 5u) + 2u * DIM * DIM);
    CHECK(fg <= MEM_BYTES);
    CHECK(fg >= fs + extra && fg <= fs + extra + 16u + CONSIM_ALIGN);
    bad = cg;
    bad.model = 7;
    CHECK_STATUS(consim_learner_footprint(&bad, &fg), CONSIM_STATUS_UNKNOWN_ENUM);
    bad = cg;
    bad.posterior.delta = 0.5f;
    CHECK_STATUS(consim_learner_footprint(&bad, &fg), CONSIM_STATUS_INVALID_ARGUMENT);

    la = make(&mem_a, &cg);
    ls = make(&mem_s, &cs);
    if (la == NULL || ls == NULL) return 1;
    CHECK_STATUS(consim_learner_model_weights(ls, weights, CONSIM_LEARNER_MODEL_CELLS),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_learner_model_weights(la, weights, 3), CONSIM_STATUS_DIMENSION_MISMATCH);
    /* The deferred answer is refused with a grid model; the learner does not change. */
    CHECK_STATUS(consim_learner_next_query_from_pair(la, states, 2 * STEPS * 4, actions,
                                                     2 * STEPS * 2, features[0],
                                                     2 * STEPS * DIM, STEPS, STEPS),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_mean(la, before, DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_save(la, save_a, sizeof save_a, &n_a), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_answer_deferred(la, &answers[0], 1),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_learner_save(la, save_b, sizeof save_b, &n_b), CONSIM_STATUS_OK);
    CHECK(n_a == n_b && memcmp(save_a, save_b, n_a) == 0);

    if (feed(la) != 0 || feed(ls) != 0) return 1;
    CHECK_STATUS(consim_learner_mean(la, mean, DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_model_weights(la, weights, CONSIM_LEARNER_MODEL_CELLS),
                 CONSIM_STATUS_OK);

    /* The exact posterior of the same model. */
    for (i = -k; i <= k; i++) {
        for (j = -k; j <= k; j++) {
            double w[DIM], lik[GAMMAS], tot = 0.0;
            w[0] = (double)i / k;
            w[1] = (double)j / k;
            if (w[0] * w[0] + w[1] * w[1] > 1.0) continue;
            for (g = 0; g < GAMMAS; g++) {
                double ll = 0.0;
                for (q = 0; q < PAIRS; q++) {
                    double u = (double)answers[q] * (w[0] * psi[q][g][0] + w[1] * psi[q][g][1]);
                    ll -= log1p(exp(-u));
                }
                lik[g] = exp(ll);
                tot += lik[g];
            }
            z += tot;
            for (d = 0; d < DIM; d++) exact_mean[d] += tot * w[d];
            for (g = 0; g < GAMMAS; g++) exact_g[g] += lik[g];
        }
    }
    for (d = 0; d < DIM; d++) {
        exact_mean[d] /= z;
        CHECK(fabs((double)mean[d] - exact_mean[d]) < 0.03);
    }
    for (g = 0; g < GAMMAS; g++) {
        uint32_t s;
        double got = 0.0;
        exact_g[g] /= z;
        for (s = 0; s < 5u; s++) {
            float v = weights[g * 5u + s];
            got += (double)v;
            wsum += (double)v;
            if (s != 1u) CHECK(v == 0.0f); /* γ alone: only the cells of multiplier 1 */
        }
        if (fabs(got - exact_g[g]) > worst_g) worst_g = fabs(got - exact_g[g]);
    }
    CHECK(worst_g < 0.02);
    CHECK(fabs(wsum - 1.0) < 1e-4);
    CHECK(exact_g[0] > exact_g[GAMMAS - 1]);
    printf("grid mean (%.4f, %.4f), exact (%.4f, %.4f); P(γ=0.9) %.3f exact %.3f, P(γ=1) %.3f "
           "exact %.3f; worst γ weight error %.4f\n",
           (double)mean[0], (double)mean[1], exact_mean[0], exact_mean[1],
           (double)weights[1], exact_g[0], (double)weights[21], exact_g[GAMMAS - 1], worst_g);
    {
        /* The summing learner saw the same answers: a different estimate. */
        float ms[DIM];
        CHECK_STATUS(consim_learner_mean(ls, ms, DIM), CONSIM_STATUS_OK);
        CHECK(ms[0] != mean[0] || ms[1] != mean[1]);
    }

    /* Saved and restored into fresh memory: the same estimate and save bytes. */
    CHECK_STATUS(consim_learner_save(la, save_a, sizeof save_a, &n_a), CONSIM_STATUS_OK);
    lb = make(&mem_b, &cg);
    if (lb == NULL) return 1;
    CHECK_STATUS(consim_learner_restore(lb, save_a, n_a), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_mean(lb, mean_b, DIM), CONSIM_STATUS_OK);
    CHECK(memcmp(mean, mean_b, sizeof mean) == 0);
    CHECK_STATUS(consim_learner_save(lb, save_b, sizeof save_b, &n_b), CONSIM_STATUS_OK);
    CHECK(n_a == n_b && memcmp(save_a, save_b, n_a) == 0);
    /* A summing learner refuses it (another configuration). */
    CHECK_STATUS(consim_learner_restore(ls, save_a, n_a), CONSIM_STATUS_DIMENSION_MISMATCH);

    CHECK_STATUS(consim_learner_deinit(la), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_deinit(lb), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_deinit(ls), CONSIM_STATUS_OK);
    printf("learner_model: %d passed, %d failed\n", checks - failures, failures);
    return failures != 0;
}
