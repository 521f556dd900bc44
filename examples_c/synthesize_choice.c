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
 * status and write nothing.
 *
 * The learner's entry (consim_learner_next_choice_synthesized, H = 60, on a world handle):
 * the workspace macro equals consim_learner_choice_work_floats; K = 2 gives the learner's
 * own synthesised pair (consim_learner_next_query_synthesized: trajectories, features and
 * NPC) bit for bit and its information; after two answers (the learner's and a twin
 * posterior's, same seed and configuration, checked by equal means) the K = 3 value is the
 * best-of-3 information recomputed in double from the returned features and the twin's
 * samples, and the options are consim_query_synthesize_choice's on the twin, bit for bit;
 * the learner's saved bytes do not change on success nor on any bad input (K = 1, K = 9, a
 * short workspace or buffer, NULL world), which writes nothing; the answer goes back in
 * through consim_learner_answer_choice. The segmented question (consim_learner_choice_segment):
 * for K = 2 a selective learner's segments, asked segment and information bit for bit; for
 * K = 3 valid ends, the asked segment the most informative in double (the twin's samples),
 * its information the reported one, the learner unchanged, bad input refused with nothing
 * written, and its answer taken by consim_learner_answer_choice. A demonstration against
 * sampled alternatives (consim_learner_demonstrate_sampled): bad input refused with nothing
 * written and the learner unchanged; the alternatives' features consim_features_step's of
 * their written states bit for bit, their controls in the box; the learner bit for bit the
 * one restored from before and fed the same trajectories through consim_learner_demonstrate.
 * Exits 0 only if every check passes. */
#include "consim.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "check.h"

#define H 60
#define KMAX 4 /* also the learner's LK = 3 below */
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

#define LH 60
#define LK 3

static union {
    uint64_t align;
    unsigned char bytes[1u << 19];
} learner_mem, selective_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_WORLD_FOOTPRINT];
} world_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, SAMPLES, CAPACITY)];
} twin_mem;
static float lwork[CONSIM_LEARNER_CHOICE_WORK_FLOATS(LK, LH)];
static float lstates[LK * LH * 4], lcontrols[LK * LH * 2], lphi[LK * LH * 5], lnpc[LH * 4];
static uint8_t saved[1u << 18], saved_after[1u << 18];
static uint32_t seg_work[CONSIM_SEGMENT_WORK_LEN(LH, 10)];
static float part_s[LK * LH * 4], part_u[LK * LH * 2], part_f[LK * LH * 5];

static consim_status_t learner_run(consim_learner_t *l, consim_world_t *w, uint64_t seed, size_t k,
                                   size_t work_len, size_t states_len, float *value) {
    return consim_learner_next_choice_synthesized(l, w, seed, k, lwork, work_len, lstates,
                                                  states_len, lcontrols, k * LH * 2, lphi,
                                                  k * LH * 5, lnpc, LH * 4, value);
}

/* The learner's saved bytes into `buf`; returns their length. */
static size_t save_into(consim_learner_t *l, uint8_t *buf) {
    size_t n = 0, written = 0;
    CHECK_STATUS(consim_learner_save_size(l, &n), CONSIM_STATUS_OK);
    CHECK(n <= sizeof saved);
    CHECK_STATUS(consim_learner_save(l, buf, sizeof saved, &written), CONSIM_STATUS_OK);
    CHECK(written == n);
    return written;
}

#define NALT 4
static float alt_s[NALT * LH * 4], alt_u[NALT * LH * 2], alt_f[NALT * LH * 5], alt_npc[LH * 4];
static float all_s[(NALT + 1) * LH * 4], all_u[(NALT + 1) * LH * 2], all_f[(NALT + 1) * LH * 5];

/* consim_learner_demonstrate_sampled with option 0 of the last synthesised query (lstates,
 * lcontrols, lphi) as the demonstration, seed 11. */
static consim_status_t sampled(consim_learner_t *l, consim_world_t *w, size_t n, float beta_d,
                               size_t phi_len) {
    return consim_learner_demonstrate_sampled(l, w, 11, n, lstates, LH * 4, lcontrols, LH * 2,
                                              lphi, LH * 5, LH, beta_d, alt_s, NALT * LH * 4,
                                              alt_u, NALT * LH * 2, alt_f, phi_len, alt_npc,
                                              LH * 4);
}

/* A demonstration against NALT sampled alternatives: bad input changes nothing and writes
 * nothing; on success every alternative's features are consim_features_step's of its written
 * states, controls and NPC states (bit for bit), its controls lie in the synthesis' box, and
 * the learner is bit for bit (saved bytes) the learner restored from before and fed the
 * demonstration and the written alternatives through consim_learner_demonstrate. */
static void sampled_demonstration(consim_learner_t *l, consim_world_t *w,
                                  const consim_world_config_t *wc,
                                  const consim_learner_config_t *lc) {
    consim_learner_t *twin = NULL;
    uint32_t lengths[NALT + 1];
    size_t len0, len1, a, t, j;
    int same = 1, bounded = 1, untouched = 1;
    float phi_t[5];
    for (j = 0; j < NALT * LH * 5; j++) {
        alt_f[j] = 7.0f;
    }
    alt_s[0] = 7.0f;
    len0 = save_into(l, saved);
    CHECK_STATUS(sampled(l, w, 8, 1.0f, NALT * LH * 5), CONSIM_STATUS_CAPACITY_EXCEEDED);
    CHECK_STATUS(sampled(l, w, 0, 1.0f, NALT * LH * 5), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(sampled(l, w, NALT, (float)NAN, NALT * LH * 5), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(sampled(l, w, NALT, 0.0f, NALT * LH * 5), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(sampled(l, w, NALT, 1.0f, NALT * LH * 5 - 1), CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK_STATUS(sampled(l, NULL, NALT, 1.0f, NALT * LH * 5), CONSIM_STATUS_NULL_POINTER);
    for (j = 0; j < NALT * LH * 5; j++) {
        untouched &= alt_f[j] == 7.0f;
    }
    CHECK(untouched && alt_s[0] == 7.0f);
    len1 = save_into(l, saved_after);
    CHECK(len0 == len1 && memcmp(saved, saved_after, len0) == 0);

    CHECK_STATUS(sampled(l, w, NALT, 2.0f, NALT * LH * 5), CONSIM_STATUS_OK);
    for (a = 0; a < NALT; a++) {
        for (t = 0; t < LH; t++) {
            size_t r = a * LH + t;
            CHECK_STATUS(consim_features_step(wc, alt_s + r * 4, 4, alt_u + r * 2, 2,
                                              alt_npc + t * 4, 4, phi_t, 5),
                         CONSIM_STATUS_OK);
            same &= memcmp(phi_t, alt_f + r * 5, sizeof phi_t) == 0;
            for (j = 0; j < 2; j++) {
                bounded &= alt_u[r * 2 + j] >= lc->synthesis.control_lower[j] &&
                           alt_u[r * 2 + j] <= lc->synthesis.control_upper[j];
            }
        }
    }
    CHECK(same);
    CHECK(bounded);
    /* By hand: the learner from before, fed the same trajectories. */
    memcpy(all_s, lstates, LH * 4 * sizeof(float));
    memcpy(all_u, lcontrols, LH * 2 * sizeof(float));
    memcpy(all_f, lphi, LH * 5 * sizeof(float));
    memcpy(all_s + LH * 4, alt_s, sizeof alt_s);
    memcpy(all_u + LH * 2, alt_u, sizeof alt_u);
    memcpy(all_f + LH * 5, alt_f, sizeof alt_f);
    for (a = 0; a <= NALT; a++) {
        lengths[a] = LH;
    }
    CHECK_STATUS(consim_learner_init(selective_mem.bytes, sizeof selective_mem.bytes, lc, &twin),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_restore(twin, saved, len0), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_demonstrate(twin, all_s, sizeof all_s / sizeof(float), all_u,
                                            sizeof all_u / sizeof(float), all_f,
                                            sizeof all_f / sizeof(float), lengths, NALT + 1, 2.0f),
                 CONSIM_STATUS_OK);
    len0 = save_into(l, saved);
    len1 = save_into(twin, saved_after);
    CHECK(len0 == len1 && memcmp(saved, saved_after, len0) == 0);
    CHECK_STATUS(consim_learner_deinit(twin), CONSIM_STATUS_OK);
    printf("learner demonstration against %d sampled alternatives: their features recomputed "
           "bit for bit, the learner fed them by hand bit for bit\n",
           NALT);
}

static void learner_choice(void) {
    consim_learner_config_t lc;
    consim_world_config_t wc;
    consim_posterior_t *twin = NULL;
    consim_learner_t *l = NULL;
    consim_world_t *w = NULL;
    consim_learner_query_t q;
    float value = -1.0f, info = -1.0f, m1[DIM], m2[DIM], totals[LK * 5], twin_value = -1.0f;
    static float traj_s[LH * 4], traj_u[LH * 2], traj_f[LH * 5], npc2[LH * 4];
    uint32_t lengths[LK] = {LH, LH, LH}, best = 1;
    size_t bytes = 0, floats = 0, n = 0, o, t, j, len0, len1;
    int same = 1;
    double ig;
    CHECK_STATUS(consim_learner_config_default(CONSIM_LEARNER_METHOD_WHOLE,
                                               CONSIM_SCENARIO_OVERTAKING, &lc),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_config_default(DIM, SAMPLES, CAPACITY, &lc.posterior),
                 CONSIM_STATUS_OK);
    lc.synthesis.horizon = LH;
    lc.synthesis.intervals = 4;
    lc.synthesis.evaluations = 60;
    lc.max_steps = 64;
    lc.seed = 21;
    CHECK_STATUS(consim_learner_footprint(&lc, &bytes), CONSIM_STATUS_OK);
    CHECK(bytes <= sizeof learner_mem.bytes);
    CHECK_STATUS(consim_learner_init(learner_mem.bytes, sizeof learner_mem.bytes, &lc, &l),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_init(&twin_mem, sizeof twin_mem, &lc.posterior, lc.seed, &twin),
                 CONSIM_STATUS_OK);
    memset(&wc, 0, sizeof wc);
    wc.scenario = CONSIM_SCENARIO_OVERTAKING;
    CHECK_STATUS(consim_world_init(world_mem.bytes, sizeof world_mem.bytes, &wc, 0, &w),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_reset(w, 3), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_choice_work_floats(l, LK, &floats), CONSIM_STATUS_OK);
    CHECK(floats == CONSIM_LEARNER_CHOICE_WORK_FLOATS(LK, LH));
    CHECK_STATUS(consim_learner_choice_work_floats(l, 9, &floats),
                 CONSIM_STATUS_CAPACITY_EXCEEDED);
    CHECK_STATUS(consim_learner_choice_work_floats(l, 1, &floats), CONSIM_STATUS_INVALID_ARGUMENT);

    /* K = 2: the learner's own pair synthesis, bit for bit; the learner does not change. */
    len0 = save_into(l, saved);
    CHECK_STATUS(learner_run(l, w, 7, 2, sizeof lwork / sizeof(float), 2 * LH * 4, &value),
                 CONSIM_STATUS_OK);
    len1 = save_into(l, saved_after);
    CHECK(len0 == len1 && memcmp(saved, saved_after, len0) == 0);
    CHECK_STATUS(consim_learner_next_query_synthesized(l, w, 7), CONSIM_STATUS_OK);
    for (o = 0; o < 2; o++) {
        CHECK_STATUS(consim_learner_trajectory(l, (uint32_t)o, traj_s, LH * 4, traj_u, LH * 2,
                                               traj_f, LH * 5, &n),
                     CONSIM_STATUS_OK);
        CHECK(n == LH);
        same &= memcmp(traj_s, lstates + o * LH * 4, sizeof traj_s) == 0;
        same &= memcmp(traj_u, lcontrols + o * LH * 2, sizeof traj_u) == 0;
        same &= memcmp(traj_f, lphi + o * LH * 5, sizeof traj_f) == 0;
    }
    CHECK_STATUS(consim_learner_npc(l, npc2, LH * 4, &n), CONSIM_STATUS_OK);
    same &= n == LH && memcmp(npc2, lnpc, sizeof npc2) == 0;
    CHECK(same);
    CHECK_STATUS(consim_learner_information(l, &info), CONSIM_STATUS_OK);
    CHECK(memcmp(&info, &value, sizeof info) == 0);
    printf("learner K = 2: its synthesised pair bit for bit (%.5f nats)\n", (double)value);
    /* The segmented question about the two options: a selective learner's on that pair. */
    {
        consim_learner_config_t sc = lc;
        consim_learner_t *sel = NULL;
        uint32_t ends[64], sel_ends[64], segs = 0, chosen = 0, two[2] = {LH, LH};
        float si = -1.0f, pi = -2.0f;
        sc.method = CONSIM_LEARNER_METHOD_SELECTIVE;
        CHECK_STATUS(consim_learner_init(selective_mem.bytes, sizeof selective_mem.bytes, &sc, &sel),
                     CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_choice_segment(l, lstates, 2 * LH * 4, lcontrols, 2 * LH * 2,
                                                   lphi, 2 * LH * 5, two, 2, seg_work,
                                                   sizeof seg_work / sizeof seg_work[0], ends, 64,
                                                   &segs, &chosen, &si),
                     CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_next_query_from_pair(sel, lstates, 2 * LH * 4, lcontrols,
                                                         2 * LH * 2, lphi, 2 * LH * 5, LH, LH),
                     CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_query(sel, &q), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_segment_ends(sel, sel_ends, 64, &n), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_information(sel, &pi), CONSIM_STATUS_OK);
        CHECK(q.ask == CONSIM_LEARNER_ASK_SEGMENT && q.chosen == chosen && n == segs);
        CHECK(memcmp(ends, sel_ends, segs * sizeof ends[0]) == 0);
        CHECK(memcmp(&si, &pi, sizeof si) == 0);
        CHECK_STATUS(consim_learner_deinit(sel), CONSIM_STATUS_OK);
        printf("learner K = 2 segments: the selective pair's %u segments, segment %u, %.5f nats\n",
               segs, chosen, (double)si);
    }

    /* Two answers, the same to the learner (its pair) and the twin posterior (the pair's
     * totals as a best-of-2 answer). */
    for (j = 0; j < 2; j++) {
        float tot[10];
        int32_t a = j == 0 ? 1 : -1;
        uint32_t first = j == 0 ? 0u : 1u;
        for (o = 0; o < 2; o++) {
            CHECK_STATUS(consim_learner_trajectory(l, (uint32_t)o, NULL, 0, NULL, 0, traj_f,
                                                   LH * 5, &n),
                         CONSIM_STATUS_OK);
            for (t = 0; t < 5; t++) {
                float s = 0.0f;
                size_t u;
                for (u = 0; u < LH; u++) {
                    s += traj_f[u * 5 + t];
                }
                tot[o * 5 + t] = s;
            }
        }
        CHECK_STATUS(consim_learner_answer(l, &a, 1), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_add_choice(twin, tot, 10, 2, &first, 1), CONSIM_STATUS_OK);
        if (j == 0) {
            CHECK_STATUS(consim_learner_next_query_synthesized(l, w, 8), CONSIM_STATUS_OK);
        }
    }
    CHECK_STATUS(consim_learner_mean(l, m1, DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_mean(twin, 0, m2, DIM), CONSIM_STATUS_OK);
    CHECK(memcmp(m1, m2, sizeof m1) == 0);

    /* K = 3: the value is the best-of-3 information of the returned features in double. */
    CHECK_STATUS(learner_run(l, w, 9, LK, sizeof lwork / sizeof(float), LK * LH * 4, &value),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_samples(twin, samples, SAMPLES * DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_weights(twin, weights, SAMPLES), CONSIM_STATUS_OK);
    for (o = 0; o < LK; o++) {
        for (j = 0; j < 5; j++) {
            double s = 0.0;
            for (t = 0; t < LH; t++) {
                s += (double)lphi[(o * LH + t) * 5 + j];
            }
            totals[o * 5 + j] = (float)s;
        }
    }
    ig = information(totals, LK, (double)lc.posterior.beta);
    CHECK(fabs(ig - (double)value) < 1e-4);
    CHECK(value > 0.0f && (double)value <= log(3.0) + 1e-6);
    /* The same query as consim_query_synthesize_choice on the twin posterior. */
    {
        consim_synthesis_config_t c = lc.synthesis;
        float tt[LK * 5];
        c.objective = CONSIM_ACQUISITION_INFORMATION_GAIN;
        c.seed = 9;
        c.world_seed = 3;
        CHECK_STATUS(consim_query_synthesize_choice(&c, twin, LK, work, sizeof work / sizeof(float),
                                                    states, LK * (LH + 1) * 4, controls,
                                                    LK * LH * 2, phi, LK * LH * 5, tt, LK * 5,
                                                    &twin_value),
                     CONSIM_STATUS_OK);
        CHECK(memcmp(&twin_value, &value, sizeof value) == 0);
        same = 1;
        for (o = 0; o < LK; o++) {
            same &= memcmp(states + o * (LH + 1) * 4 + 4, lstates + o * LH * 4,
                           LH * 4 * sizeof(float)) == 0;
        }
        CHECK(same);
        CHECK(memcmp(phi, lphi, sizeof lphi) == 0);
        CHECK(memcmp(controls, lcontrols, sizeof lcontrols) == 0);
    }
    printf("learner K = 3: best-of-3 information %.5f nats (double %.5f), the posterior "
           "entry's query bit for bit\n",
           (double)value, ig);

    /* The segmented K = 3 question: the chosen segment is the most informative in double. */
    {
        uint32_t ends[64], segs = 0, chosen = 0, part_len[LK], one = 0;
        float si = -1.0f, seg_tot[LK * 5];
        double infos[64], best_info = -1.0;
        size_t s0 = 0, s1, seg;
        len0 = save_into(l, saved);
        CHECK_STATUS(consim_learner_choice_segment(l, lstates, LK * LH * 4, lcontrols,
                                                   LK * LH * 2, lphi, LK * LH * 5, lengths, LK,
                                                   seg_work, sizeof seg_work / sizeof seg_work[0],
                                                   ends, 64, &segs, &chosen, &si),
                     CONSIM_STATUS_OK);
        len1 = save_into(l, saved_after);
        CHECK(len0 == len1 && memcmp(saved, saved_after, len0) == 0);
        CHECK(segs >= 1 && segs <= 64 && chosen < segs && ends[segs - 1] == LH);
        for (seg = 0; seg < segs; seg++) {
            CHECK(ends[seg] > (seg == 0 ? 0u : ends[seg - 1]));
            s1 = ends[seg];
            for (o = 0; o < LK; o++) {
                for (j = 0; j < 5; j++) {
                    double sum = 0.0;
                    for (t = s0; t < s1; t++) {
                        sum += (double)lphi[(o * LH + t) * 5 + j];
                    }
                    seg_tot[o * 5 + j] = (float)sum;
                }
            }
            infos[seg] = information(seg_tot, LK, (double)lc.posterior.beta);
            best_info = infos[seg] > best_info ? infos[seg] : best_info;
            s0 = s1;
        }
        CHECK(fabs(infos[chosen] - (double)si) < 1e-4);
        CHECK(infos[chosen] >= best_info - 1e-4);
        /* The answer about that segment: each option's steps [start, end), packed. */
        s0 = chosen == 0 ? 0u : ends[chosen - 1];
        s1 = ends[chosen];
        for (o = 0; o < LK; o++) {
            memcpy(part_s + o * (s1 - s0) * 4, lstates + (o * LH + s0) * 4,
                   (s1 - s0) * 4 * sizeof(float));
            memcpy(part_u + o * (s1 - s0) * 2, lcontrols + (o * LH + s0) * 2,
                   (s1 - s0) * 2 * sizeof(float));
            memcpy(part_f + o * (s1 - s0) * 5, lphi + (o * LH + s0) * 5,
                   (s1 - s0) * 5 * sizeof(float));
            part_len[o] = (uint32_t)(s1 - s0);
        }
        /* Bad input: nothing written, the learner unchanged. */
        {
            uint32_t e7[64], s7 = 7, c7 = 7;
            float i7 = 7.0f;
            size_t wl = sizeof seg_work / sizeof seg_work[0];
            memset(e7, 0, sizeof e7);
            CHECK_STATUS(consim_learner_choice_segment(l, lstates, LK * LH * 4, lcontrols,
                                                       LK * LH * 2, lphi, LK * LH * 5, lengths,
                                                       1, seg_work, wl, e7, 64, &s7, &c7, &i7),
                         CONSIM_STATUS_INVALID_ARGUMENT);
            CHECK_STATUS(consim_learner_choice_segment(l, lstates, LK * LH * 4, lcontrols,
                                                       LK * LH * 2, lphi, LK * LH * 5, lengths,
                                                       9, seg_work, wl, e7, 64, &s7, &c7, &i7),
                         CONSIM_STATUS_CAPACITY_EXCEEDED);
            CHECK_STATUS(consim_learner_choice_segment(l, lstates, LK * LH * 4, lcontrols,
                                                       LK * LH * 2, lphi, LK * LH * 5 - 1,
                                                       lengths, LK, seg_work, wl, e7, 64, &s7,
                                                       &c7, &i7),
                         CONSIM_STATUS_DIMENSION_MISMATCH);
            CHECK_STATUS(consim_learner_choice_segment(l, lstates, LK * LH * 4, lcontrols,
                                                       LK * LH * 2, lphi, LK * LH * 5, lengths,
                                                       LK, seg_work, 3, e7, 64, &s7, &c7, &i7),
                         CONSIM_STATUS_BUFFER_TOO_SMALL);
            if (segs > 1) {
                CHECK_STATUS(consim_learner_choice_segment(l, lstates, LK * LH * 4, lcontrols,
                                                           LK * LH * 2, lphi, LK * LH * 5,
                                                           lengths, LK, seg_work, wl, e7,
                                                           segs - 1, &s7, &c7, &i7),
                             CONSIM_STATUS_BUFFER_TOO_SMALL);
            }
            CHECK_STATUS(consim_learner_choice_segment(l, lstates, LK * LH * 4, lcontrols,
                                                       LK * LH * 2, lphi, LK * LH * 5, lengths,
                                                       LK, seg_work, wl, e7, 64, NULL, &c7, &i7),
                         CONSIM_STATUS_NULL_POINTER);
            CHECK(s7 == 7 && c7 == 7 && i7 == 7.0f && e7[0] == 0);
            len1 = save_into(l, saved_after);
            CHECK(len0 == len1 && memcmp(saved, saved_after, len0) == 0);
        }
        one = 0;
        CHECK_STATUS(consim_learner_answer_choice(l, part_s, LK * (s1 - s0) * 4, part_u,
                                                  LK * (s1 - s0) * 2, part_f, LK * (s1 - s0) * 5,
                                                  part_len, LK, &one, 1),
                     CONSIM_STATUS_OK);
        printf("learner K = 3 segments: %u common segments, segment %u (steps %u..%u) most "
               "informative, %.5f nats (double %.5f)\n",
               segs, chosen, (unsigned)s0, (unsigned)s1, (double)si, infos[chosen]);
    }

    /* Bad input: nothing written, the learner's bytes unchanged. */
    len0 = save_into(l, saved);
    {
        float v = 7.0f, before = lstates[0], s0 = lphi[0];
        size_t wl = sizeof lwork / sizeof(float);
        lstates[0] = 7.0f;
        CHECK_STATUS(learner_run(l, w, 9, 1, wl, LK * LH * 4, &v), CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(learner_run(l, w, 9, 9, wl, LK * LH * 4, &v),
                     CONSIM_STATUS_CAPACITY_EXCEEDED);
        CHECK_STATUS(learner_run(l, w, 9, LK, CONSIM_LEARNER_CHOICE_WORK_FLOATS(LK, LH) - 1,
                                 LK * LH * 4, &v),
                     CONSIM_STATUS_BUFFER_TOO_SMALL);
        CHECK_STATUS(learner_run(l, w, 9, LK, wl, LK * LH * 4 - 1, &v),
                     CONSIM_STATUS_BUFFER_TOO_SMALL);
        CHECK_STATUS(consim_learner_next_choice_synthesized(l, w, 9, LK, lwork, wl, lstates,
                                                            LK * LH * 4, lcontrols, LK * LH * 2,
                                                            lphi, LK * LH * 5, lnpc, LH * 4 - 1,
                                                            &v),
                     CONSIM_STATUS_BUFFER_TOO_SMALL);
        CHECK_STATUS(learner_run(l, NULL, 9, LK, wl, LK * LH * 4, &v), CONSIM_STATUS_NULL_POINTER);
        CHECK(v == 7.0f && lstates[0] == 7.0f && lphi[0] == s0);
        lstates[0] = before;
    }
    len1 = save_into(l, saved_after);
    CHECK(len0 == len1 && memcmp(saved, saved_after, len0) == 0);

    /* The answer goes back in: option 1 is best. */
    CHECK_STATUS(consim_learner_answer_choice(l, lstates, LK * LH * 4, lcontrols, LK * LH * 2,
                                              lphi, LK * LH * 5, lengths, LK, &best, 1),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_query(l, &q), CONSIM_STATUS_OK);
    CHECK(q.answers == 4);
    sampled_demonstration(l, w, &wc, &lc);
    CHECK_STATUS(consim_learner_query(l, &q), CONSIM_STATUS_OK);
    CHECK(q.answers == 5);
    CHECK_STATUS(consim_world_deinit(w), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_deinit(l), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_deinit(twin), CONSIM_STATUS_OK);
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
    learner_choice();
    CHECK_STATUS(consim_posterior_deinit(post), CONSIM_STATUS_OK);
    printf("synthesize_choice: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
