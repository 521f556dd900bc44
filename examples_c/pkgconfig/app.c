/* C99 use of libconsim, built by examples_c/pkgconfig/Makefile against the installed
 * pkg-config file: a posterior over reward weights in static memory sized by
 * CONSIM_POSTERIOR_FOOTPRINT, one preference answer, and its mean E[w] checked against the
 * weighted sum of its samples computed here. Exits non-zero on failure. */
#include <consim.h>
#include <stdio.h>

#define DIM 5u
#define SAMPLES 64u
#define CAPACITY 8u

static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, SAMPLES, CAPACITY)];
} mem;
static float samples[SAMPLES * DIM], weights[SAMPLES];

int main(void) {
    const float psi[DIM] = {1.0f, -0.5f, 0.0f, 0.25f, 0.0f}; /* Φ(τ_A) − Φ(τ_B) */
    consim_posterior_config_t cfg;
    consim_posterior_t *post = NULL;
    size_t bytes = 0;
    float mean[DIM];
    unsigned i, m;
    if (consim_abi_version() != CONSIM_ABI_VERSION) return 1;
    if (consim_posterior_config_default(DIM, SAMPLES, CAPACITY, &cfg) != CONSIM_STATUS_OK ||
        consim_posterior_footprint(&cfg, &bytes) != CONSIM_STATUS_OK || bytes != sizeof mem.bytes ||
        consim_posterior_init(mem.bytes, sizeof mem.bytes, &cfg, 7, &post) != CONSIM_STATUS_OK ||
        consim_posterior_add_answer(post, psi, DIM, CONSIM_ANSWER_PREFER_A) != CONSIM_STATUS_OK ||
        consim_posterior_mean(post, 0, mean, DIM) != CONSIM_STATUS_OK ||
        consim_posterior_samples(post, samples, SAMPLES * DIM) != CONSIM_STATUS_OK ||
        consim_posterior_weights(post, weights, SAMPLES) != CONSIM_STATUS_OK) {
        fprintf(stderr, "pkgconfig app: a call failed (footprint %zu bytes)\n", bytes);
        return 1;
    }
    for (i = 0; i < DIM; i++) {
        double sum = 0.0, diff;
        for (m = 0; m < SAMPLES; m++) sum += (double)weights[m] * (double)samples[m * DIM + i];
        diff = sum - (double)mean[i];
        if (diff > 1e-5 || diff < -1e-5) {
            fprintf(stderr, "E[w]_%u = %g, but sum of pi_m w_m = %g\n", i, (double)mean[i], sum);
            return 1;
        }
    }
    printf("libconsim %s: posterior in %zu static bytes, E[w] = (%.3f, %.3f, %.3f, %.3f, %.3f)\n",
           consim_version(), bytes, (double)mean[0], (double)mean[1], (double)mean[2],
           (double)mean[3], (double)mean[4]);
    return consim_posterior_deinit(post) == CONSIM_STATUS_OK ? 0 : 1;
}
