/* cost_posterior: the Cortex-M4F cost of posterior updates (issue 15), counted by
 * scripts/mcu-cost-posterior.sh under QEMU.
 *
 * Reference posterior d = 5, M = 512 samples, 256 stored answers (CONSIM_POSTERIOR_FOOTPRINT),
 * seed 7; ANSWERS answers of a noiseless user with w = (0.5, -0.25, 0.75, 0, -0.125) to
 * exact dyadic queries, all through the ONE call site of consim_posterior_add_answer in the
 * loop below (the script counts the instructions of each call, entry to return). After each
 * answer it prints the effective sample size (a jump back towards M marks a resampling
 * update: systematic resampling and Metropolis rejuvenation, which draws the normals).
 * Exit status 0 on success, 1 on a library error. */
#include "consim.h"

#include <stdio.h>
#include <string.h>

#define D 5u
#define M 512u
#define CAP 256u
#define ANSWERS 12u

static uint64_t g_post_mem[(CONSIM_POSTERIOR_FOOTPRINT(D, M, CAP) + 7u) / 8u];

int main(void)
{
    static const float w[D] = {0.5f, -0.25f, 0.75f, 0.0f, -0.125f};
    consim_posterior_config_t cfg;
    consim_posterior_t *post = NULL;
    consim_status_t s;
    float psi[D], ess = 0.0f, dotw;
    size_t evidence = 0;
    unsigned i, j;
    if (consim_posterior_config_default(D, M, CAP, &cfg) != CONSIM_STATUS_OK ||
        consim_posterior_init(g_post_mem, sizeof g_post_mem, &cfg, 7u, &post) != CONSIM_STATUS_OK) {
        printf("cost_posterior: init failed\n");
        return 1;
    }
    for (i = 0; i < ANSWERS; i++) {
        dotw = 0.0f;
        for (j = 0; j < D; j++) {
            psi[j] = (float)((int)((i * 7u + j * 3u + 1u) % 9u) - 4) / 4.0f;
            dotw += psi[j] * w[j]; /* exact: dyadic values with few bits */
        }
        s = consim_posterior_add_answer(post, psi, D, dotw >= 0.0f ? 1 : -1);
        if (s != CONSIM_STATUS_OK || consim_posterior_stats(post, &ess, &evidence) != CONSIM_STATUS_OK) {
            printf("cost_posterior: answer %u: %s\n", i, consim_status_str(s));
            return 1;
        }
        printf("# cost_posterior: answer %u ess %lu evidence %lu\n", i, (unsigned long)ess,
               (unsigned long)evidence);
    }
    (void)consim_posterior_deinit(post);
    return 0;
}
