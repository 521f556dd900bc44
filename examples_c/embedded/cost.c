/* cost: footprint and one-step prediction of an embedded BNN configuration on the MCU.
 *
 * Dynamics model 7-32-32-10 (state D = 5, action U = 2, two hidden layers of 32, mean and
 * bounded log-std per output; thesis section 4.2), dataset capacity 64, and a K = 32 particle
 * rollout (policy 5-32-32-2, H = 25; Algorithm 2). Prints the footprints from
 * consim_bnn_footprint / consim_rollout_footprint (they equal the CONSIM_*_FOOTPRINT macros)
 * and runs ONE one-step prediction with one dropout sample (consim_bnn_predict), the call whose
 * instructions scripts/mcu-cost.sh counts under QEMU (entry of consim_bnn_predict to its
 * return), and ONE action of the embedded policy 5-32-32-2 (consim_policy_act, counted by
 * CONSIM_COST_FN=consim_policy_act scripts/mcu-cost.sh). Inputs are exact dyadic values; the
 * model and the policy are untrained (initialised weights): the cost of a call does not
 * depend on the weights' values.
 * Exit status 0 on success, 1 on a library error. */
#include "consim.h"

#include <stdio.h>
#include <string.h>

#define D 5u
#define U 2u
#define N 64u

/* The defaults of consim_bnn_config_default: batch 100, 64 prediction samples. */
static uint64_t g_bnn_mem[CONSIM_BNN_FOOTPRINT(D, U, 32u, 2u, N, 100u, 64u) / 8u + 1u];
static uint64_t g_rng_mem[(CONSIM_RNG_FOOTPRINT + 7u) / 8u];
static uint64_t g_policy_mem[CONSIM_POLICY_FOOTPRINT(D, U, 32u, 2u) / 8u + 1u];

static int ok(consim_status_t s, const char *what)
{
    if (s != CONSIM_STATUS_OK) {
        printf("cost: %s failed: %s\n", what, consim_status_str(s));
        return 0;
    }
    return 1;
}

int main(void)
{
    static float x[N * D], u[N * U], xn[N * D];
    static const float xq[D] = {0.5f, 0.25f, -0.25f, 0.125f, 1.0f}, uq[U] = {0.5f, -0.25f};
    consim_bnn_config_t mc;
    consim_rollout_config_t rc;
    consim_bnn_t *bnn = NULL;
    consim_rng_t *rng = NULL;
    size_t bytes = 0, rbytes = 0, i, j;
    float mean[D], var[D];
    for (i = 0; i < N; i++) {
        for (j = 0; j < U; j++) u[i * U + j] = (float)((int)((i * 7u + j) % 5u) - 2) / 4.0f;
        for (j = 0; j < D; j++) {
            x[i * D + j] = (float)((int)((i * 3u + j * 5u) % 9u) - 4) / 8.0f;
            xn[i * D + j] = x[i * D + j] + (float)((int)((i + 2u * j) % 5u) - 2) / 16.0f;
        }
    }
    if (!ok(consim_bnn_config_default(D, U, 32u, 2u, N, &mc), "consim_bnn_config_default") ||
        !ok(consim_bnn_footprint(&mc, &bytes), "consim_bnn_footprint")) {
        return 1;
    }
    rc.particles = 32u;
    rc.horizon = 25u;
    rc.policy_depth = 2u;
    rc.policy_hidden[0] = rc.policy_hidden[1] = 32u;
    rc.policy_hidden[2] = rc.policy_hidden[3] = 0u;
    rc.policy_dropout = 0.0f;
    rc.jitter = 9.5367431640625e-07f;
    rc.jitter_tries = 6u;
    rc.seed = 2u;
    if (!ok(consim_rollout_footprint(&mc, &rc, &rbytes), "consim_rollout_footprint")) return 1;
    printf("# cost: model 7-32-32-10, capacity %u: footprint %lu B\n", N, (unsigned long)bytes);
    printf("# cost: rollout K=32 H=25 policy 5-32-32-2: footprint %lu B\n", (unsigned long)rbytes);
    if (bytes > sizeof g_bnn_mem) {
        printf("cost: footprint above the static buffer\n");
        return 1;
    }
    if (!ok(consim_bnn_init(g_bnn_mem, sizeof g_bnn_mem, &mc, &bnn), "consim_bnn_init") ||
        !ok(consim_bnn_add_transitions(bnn, x, N * D, u, N * U, xn, N * D), "add_transitions") ||
        !ok(consim_rng_init(g_rng_mem, CONSIM_RNG_FOOTPRINT, 1u, 33u, &rng), "consim_rng_init")) {
        return 1;
    }
    /* The measured call: one-step prediction, one dropout sample. */
    if (!ok(consim_bnn_predict(bnn, xq, D, uq, U, 1u, rng, mean, D, var, D), "consim_bnn_predict")) {
        return 1;
    }
    printf("# cost: predict mean bits");
    for (i = 0; i < D; i++) {
        uint32_t b;
        memcpy(&b, &mean[i], sizeof b);
        printf(" %08lx", (unsigned long)b);
    }
    printf("\n");
    {
        consim_policy_config_t pc;
        consim_policy_t *pol = NULL;
        float a[U];
        if (!ok(consim_policy_config_default(D, U, 32u, 2u, &pc), "consim_policy_config_default") ||
            !ok(consim_policy_footprint(&pc, &bytes), "consim_policy_footprint") ||
            !ok(consim_policy_init(g_policy_mem, sizeof g_policy_mem, &pc, &pol), "consim_policy_init")) {
            return 1;
        }
        printf("# cost: policy 5-32-32-2: footprint %lu B, saved %lu B\n", (unsigned long)bytes,
               (unsigned long)CONSIM_POLICY_SAVE_BYTES(D, U, 32u, 2u));
        /* The second measured call: one deterministic action. */
        if (!ok(consim_policy_act(pol, xq, D, a, U), "consim_policy_act")) return 1;
        if (consim_policy_deinit(pol) != CONSIM_STATUS_OK) return 1;
    }
    if (consim_rng_deinit(rng) != CONSIM_STATUS_OK) return 1;
    if (consim_bnn_deinit(bnn) != CONSIM_STATUS_OK) return 1;
    return 0;
}
