/* synthesize: query synthesis by trajectory optimisation through the C API (thesis 5.4).
 *
 * For every ConSim scenario: a prior posterior (dim 5, 100 samples) in a static buffer, one
 * synthesised query (5 control intervals, H = 148, 3 starts, 150 evaluations), printed as a
 * few states of both trajectories. Checks: the workspace macro equals the function; the
 * objective beats the zero-control query's (both trajectories equal, psi = 0) and equals the
 * posterior's information gain of the returned psi; psi = sum of the per-step features of A
 * minus B; every state finite, speeds in [0, 40] m/s, controls within the car's bounds; bad
 * inputs (NaN start bounds, inverted bounds, zero budget, posterior of dimension 4) return
 * their documented status and write nothing. Exits 0 only if every check passes. */
#include "consim.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "check.h"

#define H 148
#define DIM 5
#define SAMPLES 100
#define CAPACITY 16

static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, SAMPLES, CAPACITY)];
} post_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(4, SAMPLES, CAPACITY)];
} post4_mem;

static float work[CONSIM_SYNTHESIS_WORK_FLOATS(H)];
static float states[2][(H + 1) * 4];
static float controls[2][H * 2];
static float phi[2][H * 5];

static consim_status_t run_psi(const consim_synthesis_config_t *c, consim_posterior_t *p,
                               float *psi, size_t psi_len, float *value) {
    return consim_query_synthesize(c, p, work, sizeof work / sizeof work[0], states[0],
                                   states[1], (H + 1) * 4, controls[0], controls[1], H * 2,
                                   phi[0], phi[1], H * 5, psi, psi_len, value);
}

static consim_status_t run(const consim_synthesis_config_t *c, consim_posterior_t *p,
                           float *psi, float *value) {
    return run_psi(c, p, psi, CONSIM_FEATURES, value);
}

static void bad_input(consim_posterior_t *post, consim_posterior_t *post4) {
    consim_synthesis_config_t c;
    float psi[5] = {7, 7, 7, 7, 7};
    float value = 7.0f;
    float before = states[0][0];
    CHECK_STATUS(consim_synthesis_config_default(0, &c), CONSIM_STATUS_OK);
    c.optimize_start = 1;
    c.start_lower[0] = NAN;
    CHECK_STATUS(run(&c, post, psi, &value), CONSIM_STATUS_NON_FINITE);
    c.start_lower[0] = 1.0f;
    c.start_upper[0] = 0.0f;
    CHECK_STATUS(run(&c, post, psi, &value), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_synthesis_config_default(0, &c), CONSIM_STATUS_OK);
    c.control_lower[1] = 2.0f;
    c.control_upper[1] = -2.0f;
    CHECK_STATUS(run(&c, post, psi, &value), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_synthesis_config_default(0, &c), CONSIM_STATUS_OK);
    c.evaluations = 0;
    CHECK_STATUS(run(&c, post, psi, &value), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_synthesis_config_default(0, &c), CONSIM_STATUS_OK);
    c.objective = 99;
    CHECK_STATUS(run(&c, post, psi, &value), CONSIM_STATUS_UNKNOWN_ENUM);
    CHECK_STATUS(consim_synthesis_config_default(0, &c), CONSIM_STATUS_OK);
    CHECK_STATUS(run(&c, post4, psi, &value), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(run(&c, NULL, psi, &value), CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(run_psi(&c, post, psi, 4, &value), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK(value == 7.0f && psi[0] == 7.0f && states[0][0] == before);
}

int main(void) {
    consim_posterior_config_t pc;
    consim_posterior_t *post = NULL, *post4 = NULL;
    size_t floats = 0;
    uint32_t sc;
    CHECK_STATUS(consim_posterior_config_default(DIM, SAMPLES, CAPACITY, &pc), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_init(&post_mem, sizeof post_mem, &pc, 11, &post),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_config_default(4, SAMPLES, CAPACITY, &pc), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_init(&post4_mem, sizeof post4_mem, &pc, 11, &post4),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_synthesis_work_floats(H, &floats), CONSIM_STATUS_OK);
    CHECK(floats == CONSIM_SYNTHESIS_WORK_FLOATS(H));
    CHECK_STATUS(consim_synthesis_work_floats(CONSIM_SYNTHESIS_MAX_HORIZON + 1, &floats),
                 CONSIM_STATUS_CAPACITY_EXCEEDED);

    for (sc = 0; sc < 5; sc++) {
        consim_synthesis_config_t c;
        float psi[5], value = -1.0f, zero_psi[5] = {0, 0, 0, 0, 0}, zero = -1.0f, ig = -1.0f;
        int t, k, j, finite = 1, bounded = 1;
        CHECK_STATUS(consim_synthesis_config_default(sc, &c), CONSIM_STATUS_OK);
        c.seed = 100 + sc;
        c.world_seed = 3;
        CHECK_STATUS(run(&c, post, psi, &value), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_acquisition(post, CONSIM_ACQUISITION_INFORMATION_GAIN,
                                                  zero_psi, 5, &zero),
                     CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_acquisition(post, CONSIM_ACQUISITION_INFORMATION_GAIN,
                                                  psi, 5, &ig),
                     CONSIM_STATUS_OK);
        CHECK(value > zero);
        CHECK(fabsf(ig - value) < 1e-5f);
        for (j = 0; j < 5; j++) {
            float sum = 0.0f;
            for (t = 0; t < H; t++) {
                sum += phi[0][t * 5 + j] - phi[1][t * 5 + j];
            }
            CHECK(fabsf(sum - psi[j]) <= 1e-3f * (1.0f + fabsf(psi[j])));
        }
        for (k = 0; k < 2; k++) {
            for (t = 0; t <= H; t++) {
                for (j = 0; j < 4; j++) {
                    finite &= isfinite(states[k][t * 4 + j]) != 0;
                }
                bounded &= states[k][t * 4 + 3] >= 0.0f && states[k][t * 4 + 3] <= 40.0f;
            }
            for (t = 0; t < H; t++) {
                bounded &= fabsf(controls[k][t * 2]) <= c.control_upper[0];
                bounded &= fabsf(controls[k][t * 2 + 1]) <= c.control_upper[1];
            }
        }
        CHECK(finite);
        CHECK(bounded);
        printf("scenario %u: objective %.4f nats (zero-control query %.4f), psi = [%.2f %.2f "
               "%.2f %.2f %.2f]\n",
               sc, (double)value, (double)zero, (double)psi[0], (double)psi[1], (double)psi[2],
               (double)psi[3], (double)psi[4]);
        for (t = 0; t <= H; t += 37) {
            printf("  t=%3d  A (%7.2f, %6.2f, %5.2f rad, %5.2f m/s)  B (%7.2f, %6.2f, %5.2f rad, "
                   "%5.2f m/s)\n",
                   t, (double)states[0][t * 4], (double)states[0][t * 4 + 1],
                   (double)states[0][t * 4 + 2], (double)states[0][t * 4 + 3],
                   (double)states[1][t * 4], (double)states[1][t * 4 + 1],
                   (double)states[1][t * 4 + 2], (double)states[1][t * 4 + 3]);
        }
    }
    bad_input(post, post4);
    CHECK_STATUS(consim_posterior_deinit(post), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_deinit(post4), CONSIM_STATUS_OK);
    printf("synthesize: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
