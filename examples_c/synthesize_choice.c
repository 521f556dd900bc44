/* synthesize_choice: synthesis of a best-of-K query (K trajectories) through the C API
 * (thesis 5.4 with K options; APReL's best-of-K query).
 *
 * A prior posterior (dim 5, 100 samples) in a static buffer; for K = 3 and 4 in two
 * scenarios, one synthesised K-way query (4 control intervals, H = 60, 3 starts, 60
 * evaluations). Checks: the workspace macro equals the function; every option starts at the
 * same state and its states are finite with speeds in [0, 40] m/s and controls within the
 * bounds; the returned totals are the sums of the per-step features; the reported value is
 * the best-of-K information recomputed here in double from the returned totals and the
 * posterior's samples, weights and beta (I = H(mean P) - mean H(P), P = softmax(beta w.Phi)),
 * and it is also consim_posterior_choice_information's; it lies in (0, ln K]; K = 2 gives
 * consim_query_synthesize's trajectories bit for bit; bad inputs (K = 1, K = 9, volume
 * removal, totals_len not 5K, a short workspace or buffer, NULL) return their documented
 * status and write nothing. Exits 0 only if every check passes. */
#include "consim.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "check.h"

#define H 60
#define KMAX 4
#define DIM 5
#define SAMPLES 100
#define CAPACITY 16

static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, SAMPLES, CAPACITY)];
} post_mem;

static float work[CONSIM_CHOICE_SYNTHESIS_WORK_FLOATS(KMAX, H)];
static float pair_work[CONSIM_SYNTHESIS_WORK_FLOATS(H)];
static float states[KMAX * (H + 1) * 4];
static float controls[KMAX * H * 2];
static float phi[KMAX * H * 5];
static float pair_states[2][(H + 1) * 4];
static float pair_controls[2][H * 2];
static float pair_phi[2][H * 5];
static float samples[SAMPLES * DIM];
static float weights[SAMPLES];

static consim_status_t run(const consim_synthesis_config_t *c, consim_posterior_t *p, size_t k,
                           size_t work_len, float *totals, size_t totals_len, float *value) {
    return consim_query_synthesize_choice(c, p, k, work, work_len, states, k * (H + 1) * 4,
                                          controls, k * H * 2, phi, k * H * 5, totals,
                                          totals_len, value);
}

/* Best-of-K information of the options `totals` (k rows of 5) in double. */
static double information(const float *totals, size_t k, double beta) {
    double pbar[KMAX] = {0}, cond = 0.0, total = 0.0, h = 0.0;
    size_t m, c, j;
    for (m = 0; m < SAMPLES; m++) {
        double s[KMAX], mx = -1e300, z = 0.0;
        for (c = 0; c < k; c++) {
            s[c] = 0.0;
            for (j = 0; j < DIM; j++) {
                s[c] += beta * (double)samples[m * DIM + j] * (double)totals[c * DIM + j];
            }
            mx = s[c] > mx ? s[c] : mx;
        }
        for (c = 0; c < k; c++) {
            z += exp(s[c] - mx);
        }
        for (c = 0; c < k; c++) {
            double lp = s[c] - mx - log(z);
            pbar[c] += (double)weights[m] * exp(lp);
            cond -= (double)weights[m] * exp(lp) * lp;
        }
        total += (double)weights[m];
    }
    for (c = 0; c < k; c++) {
        double q = pbar[c] / total;
        h -= q > 0.0 ? q * log(q) : 0.0;
    }
    return h - cond / total;
}

static void two_options_are_the_pair(consim_posterior_t *post) {
    consim_synthesis_config_t c;
    float psi[5], pair_value = -1.0f, value = -1.0f, totals[10];
    CHECK_STATUS(consim_synthesis_config_default(1, &c), CONSIM_STATUS_OK);
    c.horizon = H;
    c.intervals = 4;
    c.evaluations = 60;
    c.seed = 9;
    c.world_seed = 3;
    CHECK_STATUS(consim_query_synthesize(&c, post, pair_work, sizeof pair_work / sizeof(float),
                                         pair_states[0], pair_states[1], (H + 1) * 4,
                                         pair_controls[0], pair_controls[1], H * 2, pair_phi[0],
                                         pair_phi[1], H * 5, psi, 5, &pair_value),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(run(&c, post, 2, sizeof work / sizeof(float), totals, 10, &value),
                 CONSIM_STATUS_OK);
    CHECK(memcmp(&value, &pair_value, sizeof value) == 0);
    CHECK(memcmp(states, pair_states[0], sizeof pair_states[0]) == 0);
    CHECK(memcmp(states + (H + 1) * 4, pair_states[1], sizeof pair_states[1]) == 0);
    CHECK(memcmp(controls, pair_controls, sizeof pair_controls) == 0);
    CHECK(memcmp(phi, pair_phi, sizeof pair_phi) == 0);
    printf("K = 2: the pair synthesis bit for bit (%.5f nats)\n", (double)pair_value);
}

static void bad_input(consim_posterior_t *post) {
    consim_synthesis_config_t c;
    float totals[45], value = 7.0f, before = states[0];
    size_t n = sizeof work / sizeof(float), j;
    for (j = 0; j < 45; j++) {
        totals[j] = 7.0f;
    }
    CHECK_STATUS(consim_synthesis_config_default(0, &c), CONSIM_STATUS_OK);
    c.horizon = H;
    CHECK_STATUS(run(&c, post, 1, n, totals, 5, &value), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(run(&c, post, 9, n, totals, 45, &value), CONSIM_STATUS_CAPACITY_EXCEEDED);
    CHECK_STATUS(run(&c, post, 3, n, totals, 14, &value), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(run(&c, post, 3, CONSIM_CHOICE_SYNTHESIS_WORK_FLOATS(3, H) - 1, totals, 15,
                     &value),
                 CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK_STATUS(consim_query_synthesize_choice(&c, post, 3, work, n, states, 3 * (H + 1) * 4,
                                                controls, 3 * H * 2, phi, 3 * H * 5 - 1, totals,
                                                15, &value),
                 CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK_STATUS(run(&c, NULL, 3, n, totals, 15, &value), CONSIM_STATUS_NULL_POINTER);
    c.objective = CONSIM_ACQUISITION_VOLUME_REMOVAL;
    CHECK_STATUS(run(&c, post, 3, n, totals, 15, &value), CONSIM_STATUS_INVALID_ARGUMENT);
    c.objective = 99;
    CHECK_STATUS(run(&c, post, 3, n, totals, 15, &value), CONSIM_STATUS_UNKNOWN_ENUM);
    c.objective = CONSIM_ACQUISITION_INFORMATION_GAIN;
    c.control_upper[0] = NAN;
    CHECK_STATUS(run(&c, post, 3, n, totals, 15, &value), CONSIM_STATUS_NON_FINITE);
    CHECK(value == 7.0f && totals[0] == 7.0f && totals[14] == 7.0f && states[0] == before);
    CHECK_STATUS(consim_choice_synthesis_work_floats(3, 0, &n), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_choice_synthesis_work_floats(1, H, &n), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_choice_synthesis_work_floats(9, H, &n), CONSIM_STATUS_CAPACITY_EXCEEDED);
    CHECK_STATUS(consim_choice_synthesis_work_floats(3, CONSIM_SYNTHESIS_MAX_HORIZON + 1, &n),
                 CONSIM_STATUS_CAPACITY_EXCEEDED);
}

int main(void) {
    consim_posterior_config_t pc;
    consim_posterior_t *post = NULL;
    size_t floats = 0, k;
    uint32_t sc;
    CHECK_STATUS(consim_posterior_config_default(DIM, SAMPLES, CAPACITY, &pc), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_init(&post_mem, sizeof post_mem, &pc, 11, &post),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_samples(post, samples, SAMPLES * DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_weights(post, weights, SAMPLES), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_choice_synthesis_work_floats(KMAX, H, &floats), CONSIM_STATUS_OK);
    CHECK(floats == CONSIM_CHOICE_SYNTHESIS_WORK_FLOATS(KMAX, H));
    CHECK_STATUS(consim_choice_synthesis_work_floats(3, 148, &floats), CONSIM_STATUS_OK);
    CHECK(floats == CONSIM_CHOICE_SYNTHESIS_WORK_FLOATS(3, 148));

    for (sc = 0; sc < 2; sc++) {
        for (k = 3; k <= KMAX; k++) {
            consim_synthesis_config_t c;
            float totals[KMAX * 5], value = -1.0f, lib = -1.0f;
            double ig;
            size_t o, t, j;
            int same_start = 1, finite = 1, bounded = 1, sums = 1;
            CHECK_STATUS(consim_synthesis_config_default(sc, &c), CONSIM_STATUS_OK);
            c.horizon = H;
            c.intervals = 4;
            c.evaluations = 60;
            c.seed = 40 + sc;
            c.world_seed = 3;
            CHECK_STATUS(run(&c, post, k, sizeof work / sizeof(float), totals, 5 * k, &value),
                         CONSIM_STATUS_OK);
            for (o = 0; o < k; o++) {
                const float *st = states + o * (H + 1) * 4;
                for (j = 0; j < 4; j++) {
                    same_start &= st[j] == states[j];
                }
                for (t = 0; t <= H; t++) {
                    for (j = 0; j < 4; j++) {
                        finite &= isfinite(st[t * 4 + j]) != 0;
                    }
                    bounded &= st[t * 4 + 3] >= 0.0f && st[t * 4 + 3] <= 40.0f;
                }
                for (t = 0; t < H; t++) {
                    bounded &= fabsf(controls[(o * H + t) * 2]) <= c.control_upper[0];
                    bounded &= fabsf(controls[(o * H + t) * 2 + 1]) <= c.control_upper[1];
                }
                for (j = 0; j < 5; j++) {
                    double sum = 0.0;
                    for (t = 0; t < H; t++) {
                        sum += (double)phi[(o * H + t) * 5 + j];
                    }
                    sums &= fabs(sum - (double)totals[o * 5 + j]) <=
                            1e-3 * (1.0 + fabs((double)totals[o * 5 + j]));
                }
            }
            CHECK(same_start);
            CHECK(finite);
            CHECK(bounded);
            CHECK(sums);
            ig = information(totals, k, (double)pc.beta);
            CHECK(fabs(ig - (double)value) < 1e-4);
            CHECK(value > 0.0f && (double)value <= log((double)k) + 1e-6);
            CHECK_STATUS(consim_posterior_choice_information(post, totals, 5 * k, k,
                                                             CONSIM_CHOICE_BEST_OF, &lib),
                         CONSIM_STATUS_OK);
            CHECK(fabsf(lib - value) < 1e-5f);
            printf("scenario %u, K = %u: best-of-K information %.5f nats (double %.5f, ln K "
                   "%.4f)\n",
                   sc, (unsigned)k, (double)value, ig, log((double)k));
        }
    }
    two_options_are_the_pair(post);
    bad_input(post);
    CHECK_STATUS(consim_posterior_deinit(post), CONSIM_STATUS_OK);
    printf("synthesize_choice: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
