/* learner: the consim_learner_t life cycle of a vehicle — an active preference-learning loop
 * with a simulated user, saved after every answer into two flash "slots" with a sequence
 * number (power-loss safe: write the payload, then its sequence number; on start-up restore
 * the valid slot with the highest number), a power loss, and a restore that continues with
 * the same bits as the learner that never stopped; and a real-time twin that answers with
 * consim_learner_answer_deferred and runs the rejuvenation in slices (consim_learner_work).
 *
 * Checks: CONSIM_LEARNER_FOOTPRINT equals consim_learner_footprint; the restored learner
 * asks the same queries and ends with bit-identical means and save bytes; a torn write
 * (the newest slot corrupted) is rejected by restore and the older slot is used; restore
 * of a corrupt buffer leaves the learner unchanged (its saved bytes; tests/tests/learner_ffi.rs
 * compares the raw object memory); the real-time twin, its slices run to completion after
 * every answer, ends bit-identical to the learner answered in one call, and its mean is
 * finite between slices. K-way answers (a ranking, best of 4, a pair) and a demonstration
 * through the learner give the bits of the posterior-level calls (consim_posterior_add_choice,
 * _add_answer, _add_demonstration) on the options' feature totals, survive save and restore,
 * and bad ones (repeated index, k = 9, NaN beta_d, wrong lengths) change nothing. K-way
 * queries from the candidates (consim_learner_choice_from_candidates, best of 3 and a ranking
 * of 4) are consim_posterior_greedy_choice's on their totals bit for bit, leave the learner's
 * saved bytes unchanged, and bad ones (unknown kind, k = 9, n = 1, wrong lengths) write
 * nothing. Batches of pairs from the candidates (consim_learner_batch_from_candidates, greedy
 * and DPP) are consim_posterior_batch_pairs' and _dpp_pairs' (APReL settings, all pairs) on
 * their totals bit for bit, leave the saved bytes unchanged, and bad ones (unknown method,
 * b = 0, b = 9, n = 1, wrong lengths) write nothing. */
#include "check.h"

#include <math.h>
#include <string.h>

#define DIM CONSIM_FEATURES
#define SAMPLES 64u
#define CAPACITY 256u
#define STEPS 32u
#define N_CAND 6u
#define MIN_LENGTH 3u
#define ITERATIONS 20
#define POWER_LOSS 10
#define SLOT_BYTES 65536u
#define WORK_BUDGET 100u /* rejuvenation moves per slice (R·M = 10 · 64 = 640 per resampling) */

#define LEARNER_BYTES CONSIM_LEARNER_FOOTPRINT(DIM, SAMPLES, CAPACITY, STEPS, N_CAND, 0u, MIN_LENGTH)

typedef union {
    uint64_t align;
    unsigned char bytes[LEARNER_BYTES];
} learner_mem_t;
typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_USER_FOOTPRINT];
} user_mem_t;
typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT];
} rng_mem_t;

/* A flash slot: payload first, then the sequence number that makes it valid. */
typedef struct {
    uint32_t seq;
    uint32_t len;
    unsigned char data[SLOT_BYTES];
} slot_t;

static learner_mem_t mem_a, mem_b, mem_c, mem_d, mem_e, mem_f;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, SAMPLES, CAPACITY)];
} post_mem;
static user_mem_t user_mem;
static rng_mem_t rng_mem;
static slot_t slots[2];
static unsigned char save_a[SLOT_BYTES], save_b[SLOT_BYTES];
static float states[N_CAND * STEPS * 4], actions[N_CAND * STEPS * 2], features[N_CAND * STEPS * DIM];
static uint32_t lengths[N_CAND];
static const float W_TRUE[DIM] = {-0.4f, 0.6f, -0.65f, 0.15f, -0.15f};

/* Candidate set: N_CAND trajectories of STEPS steps at 8 m/s with a heading bump on steps
 * 8..20 and uniform per-step features in [-0.5, 0.5). */
static int make_candidates(consim_rng_t *rng) {
    uint32_t i, t, f;
    for (i = 0; i < N_CAND; i++) {
        float turn = 0.0f, u[DIM];
        CHECK_STATUS(consim_rng_fill_uniform(rng, &turn, 1), CONSIM_STATUS_OK);
        lengths[i] = STEPS;
        for (t = 0; t < STEPS; t++) {
            float *s = &states[(i * STEPS + t) * 4];
            s[0] = 0.8f * (float)t;
            s[1] = 0.0f;
            s[2] = (t >= 8 && t < 20) ? 0.4f * turn - 0.2f : 0.0f;
            s[3] = 8.0f;
            actions[(i * STEPS + t) * 2] = 0.0f;
            actions[(i * STEPS + t) * 2 + 1] = 0.1f;
            CHECK_STATUS(consim_rng_fill_uniform(rng, u, DIM), CONSIM_STATUS_OK);
            for (f = 0; f < DIM; f++) features[(i * STEPS + t) * DIM + f] = u[f] - 0.5f;
        }
    }
    return failures == 0;
}

/* K-way answers and a demonstration through learner e against posterior p (module comment). */
static void k_way(consim_learner_t *e, consim_posterior_t *p, consim_learner_t *r) {
    static const uint32_t rank3[3] = {2u, 0u, 1u}, best[1] = {1u}, rep[2] = {1u, 1u};
    float tot[N_CAND * DIM], psi[DIM], ml[DIM], mp[DIM];
    static unsigned char s1[SLOT_BYTES], s2[SLOT_BYTES];
    size_t n1 = 0, n2 = 0;
    const size_t S = STEPS * 4u, U = STEPS * 2u, F = STEPS * DIM;
    uint32_t i, t, f;
    for (i = 0; i < N_CAND * DIM; i++) tot[i] = 0.0f;
    for (i = 0; i < N_CAND; i++)
        for (t = 0; t < STEPS; t++)
            for (f = 0; f < DIM; f++) tot[i * DIM + f] += features[(i * STEPS + t) * DIM + f];
    /* Candidates 0..2 ranked 2 > 0 > 1; best of candidates 2..5 is the second (3). */
    CHECK_STATUS(consim_learner_answer_choice(e, states, 3 * S, actions, 3 * U, features, 3 * F, lengths, 3, rank3, 3),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_add_choice(p, tot, 3 * DIM, 3, rank3, 3), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_answer_choice(e, states + 2 * S, 4 * S, actions + 2 * U, 4 * U, features + 2 * F,
                                              4 * F, lengths, 4, best, 1),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_add_choice(p, tot + 2 * DIM, 4 * DIM, 4, best, 1), CONSIM_STATUS_OK);
    /* k = 2, "the first is better": the pairwise answer +1 to psi = Phi_4 - Phi_5. */
    CHECK_STATUS(consim_learner_answer_choice(e, states + 4 * S, 2 * S, actions + 4 * U, 2 * U, features + 4 * F,
                                              2 * F, lengths, 2, rank3 + 1, 1),
                 CONSIM_STATUS_OK);
    for (f = 0; f < DIM; f++) psi[f] = tot[4 * DIM + f] - tot[5 * DIM + f];
    CHECK_STATUS(consim_posterior_add_answer(p, psi, DIM, CONSIM_ANSWER_PREFER_A), CONSIM_STATUS_OK);
    /* Candidate 3 demonstrated against 4 and 5 with beta_D = 4. */
    CHECK_STATUS(consim_learner_demonstrate(e, states + 3 * S, 3 * S, actions + 3 * U, 3 * U, features + 3 * F, 3 * F,
                                            lengths, 3, 4.0f),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_add_demonstration(p, tot + 3 * DIM, DIM, tot + 4 * DIM, 2 * DIM, 4.0f),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_mean(e, ml, DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_mean(p, 0, mp, DIM), CONSIM_STATUS_OK);
    CHECK(memcmp(ml, mp, sizeof ml) == 0);
    /* A best-of-3 and a ranking-of-4 query from the candidates: the posterior's greedy choice
     * on their totals, bit for bit; the learner unchanged; bad input writes nothing. */
    {
        uint32_t ci[4] = {99u, 99u, 99u, 99u}, pi[4], k;
        float cv = -1.0f, pv = -2.0f;
        CHECK_STATUS(consim_learner_save(e, s1, SLOT_BYTES, &n1), CONSIM_STATUS_OK);
        for (k = 3; k <= 4; k++) {
            uint32_t kind = k == 3 ? CONSIM_CHOICE_BEST_OF : CONSIM_CHOICE_RANKING;
            CHECK_STATUS(consim_learner_choice_from_candidates(e, states, N_CAND * S, actions, N_CAND * U, features,
                                                               N_CAND * F, lengths, N_CAND, kind, ci, k, &cv),
                         CONSIM_STATUS_OK);
            CHECK_STATUS(consim_posterior_greedy_choice(p, tot, N_CAND * DIM, N_CAND, kind, pi, k, &pv),
                         CONSIM_STATUS_OK);
            CHECK(memcmp(ci, pi, k * sizeof ci[0]) == 0 && memcmp(&cv, &pv, sizeof cv) == 0);
        }
        ci[0] = 99u;
        cv = -1.0f;
        CHECK_STATUS(consim_learner_choice_from_candidates(e, states, N_CAND * S, actions, N_CAND * U, features,
                                                           N_CAND * F, lengths, N_CAND, 7u, ci, 3, &cv),
                     CONSIM_STATUS_UNKNOWN_ENUM);
        CHECK_STATUS(consim_learner_choice_from_candidates(e, states, N_CAND * S, actions, N_CAND * U, features,
                                                           N_CAND * F, lengths, N_CAND, CONSIM_CHOICE_BEST_OF, ci, 9,
                                                           &cv),
                     CONSIM_STATUS_CAPACITY_EXCEEDED);
        CHECK_STATUS(consim_learner_choice_from_candidates(e, states, S, actions, U, features, F, lengths, 1,
                                                           CONSIM_CHOICE_BEST_OF, ci, 2, &cv),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_learner_choice_from_candidates(e, states, N_CAND * S - 4, actions, N_CAND * U, features,
                                                           N_CAND * F, lengths, N_CAND, CONSIM_CHOICE_BEST_OF, ci, 3,
                                                           &cv),
                     CONSIM_STATUS_DIMENSION_MISMATCH);
        CHECK(ci[0] == 99u && cv == -1.0f);
        CHECK_STATUS(consim_learner_save(e, s2, SLOT_BYTES, &n2), CONSIM_STATUS_OK);
        CHECK(n1 == n2 && memcmp(s1, s2, n1) == 0);
        printf("learner: best-of-3 and ranking-of-4 queries from the candidates are the posterior's greedy choice\n");
    }
    /* Batches of 3 pairs from the candidates, greedy and DPP: the posterior's batch functions on
     * their totals over all pairs, bit for bit; the learner unchanged; bad input writes nothing. */
    {
        uint32_t c1[3] = {99u, 99u, 99u}, c2[3] = {99u, 99u, 99u}, p1[3], p2[3], m;
        float cv = -1.0f, pv = -2.0f;
        const size_t all = N_CAND * (N_CAND - 1) / 2;
        CHECK_STATUS(consim_learner_save(e, s1, SLOT_BYTES, &n1), CONSIM_STATUS_OK);
        for (m = CONSIM_BATCH_GREEDY; m <= CONSIM_BATCH_DPP; m++) {
            CHECK_STATUS(consim_learner_batch_from_candidates(e, states, N_CAND * S, actions, N_CAND * U, features,
                                                              N_CAND * F, lengths, N_CAND, m, c1, c2, 3, &cv),
                         CONSIM_STATUS_OK);
            if (m == CONSIM_BATCH_GREEDY) {
                CHECK_STATUS(consim_posterior_batch_pairs(p, tot, N_CAND * DIM, N_CAND, all, p1, p2, 3, &pv),
                             CONSIM_STATUS_OK);
            } else {
                CHECK_STATUS(consim_posterior_dpp_pairs(p, tot, N_CAND * DIM, N_CAND, all, 64u, 1.0f, 0.0f, p1, p2, 3,
                                                        &pv),
                             CONSIM_STATUS_OK);
            }
            CHECK(memcmp(c1, p1, sizeof c1) == 0 && memcmp(c2, p2, sizeof c2) == 0);
            CHECK(memcmp(&cv, &pv, sizeof cv) == 0 && cv > 0.0f);
        }
        c1[0] = c2[0] = 99u;
        cv = -1.0f;
        CHECK_STATUS(consim_learner_batch_from_candidates(e, states, N_CAND * S, actions, N_CAND * U, features,
                                                          N_CAND * F, lengths, N_CAND, 7u, c1, c2, 3, &cv),
                     CONSIM_STATUS_UNKNOWN_ENUM);
        CHECK_STATUS(consim_learner_batch_from_candidates(e, states, N_CAND * S, actions, N_CAND * U, features,
                                                          N_CAND * F, lengths, N_CAND, CONSIM_BATCH_GREEDY, c1, c2, 0,
                                                          &cv),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_learner_batch_from_candidates(e, states, N_CAND * S, actions, N_CAND * U, features,
                                                          N_CAND * F, lengths, N_CAND, CONSIM_BATCH_DPP, c1, c2,
                                                          CONSIM_BATCH_MAX_PAIRS + 1, &cv),
                     CONSIM_STATUS_CAPACITY_EXCEEDED);
        CHECK_STATUS(consim_learner_batch_from_candidates(e, states, S, actions, U, features, F, lengths, 1,
                                                          CONSIM_BATCH_GREEDY, c1, c2, 1, &cv),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_learner_batch_from_candidates(e, states, N_CAND * S - 4, actions, N_CAND * U, features,
                                                          N_CAND * F, lengths, N_CAND, CONSIM_BATCH_GREEDY, c1, c2, 3,
                                                          &cv),
                     CONSIM_STATUS_DIMENSION_MISMATCH);
        CHECK(c1[0] == 99u && c2[0] == 99u && cv == -1.0f);
        CHECK_STATUS(consim_learner_save(e, s2, SLOT_BYTES, &n2), CONSIM_STATUS_OK);
        CHECK(n1 == n2 && memcmp(s1, s2, n1) == 0);
        printf("learner: greedy and DPP batches of 3 pairs from the candidates are the posterior's batches\n");
    }
    /* Bad K-way input changes nothing. */
    CHECK_STATUS(consim_learner_save(e, s1, SLOT_BYTES, &n1), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_answer_choice(e, states, 3 * S, actions, 3 * U, features, 3 * F, lengths, 3, rep, 2),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_learner_answer_choice(e, states, 3 * S, actions, 3 * U, features, 3 * F, lengths, 9, best, 1),
                 CONSIM_STATUS_CAPACITY_EXCEEDED);
    CHECK_STATUS(consim_learner_answer_choice(e, states, 3 * S - 4, actions, 3 * U, features, 3 * F, lengths, 3, best, 1),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_learner_answer_choice(e, NULL, 3 * S, actions, 3 * U, features, 3 * F, lengths, 3, best, 1),
                 CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_learner_demonstrate(e, states, 3 * S, actions, 3 * U, features, 3 * F, lengths, 3, NAN),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_learner_demonstrate(e, states, S, actions, U, features, F, lengths, 1, 1.0f),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_learner_save(e, s2, SLOT_BYTES, &n2), CONSIM_STATUS_OK);
    CHECK(n1 == n2 && memcmp(s1, s2, n1) == 0);
    /* The K-way evidence is saved and restored: both continue with the same bits. */
    CHECK_STATUS(consim_learner_restore(r, s1, n1), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_answer_choice(e, states, 3 * S, actions, 3 * U, features, 3 * F, lengths, 3, best, 1),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_answer_choice(r, states, 3 * S, actions, 3 * U, features, 3 * F, lengths, 3, best, 1),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_save(e, s1, SLOT_BYTES, &n1), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_save(r, s2, SLOT_BYTES, &n2), CONSIM_STATUS_OK);
    CHECK(n1 == n2 && memcmp(s1, s2, n1) == 0);
    printf("learner: K-way answers and a demonstration equal the posterior-level calls, saved and restored\n");
}

/* Opens the next query on the candidate set. */
static consim_status_t next_query(consim_learner_t *l) {
    uint32_t a = 0, b = 0;
    return consim_learner_next_query_from_candidates(l, states, sizeof states / sizeof states[0], actions,
                                                     sizeof actions / sizeof actions[0], features,
                                                     sizeof features / sizeof features[0], lengths, N_CAND, &a, &b);
}

/* The user's answers to the open query of l. */
static uint32_t user_answers(consim_learner_t *l, consim_user_t *user, int32_t *ans) {
    consim_learner_query_t q;
    float psi[DIM];
    uint32_t i, s, e;
    CHECK_STATUS(consim_learner_query(l, &q), CONSIM_STATUS_OK);
    for (i = 0; i < q.questions; i++) {
        CHECK_STATUS(consim_learner_question(l, i, &s, &e, psi, DIM), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_user_answer(user, psi, DIM, &ans[i]), CONSIM_STATUS_OK);
    }
    return q.questions;
}

/* Saves l into the slot after the newest one (payload, then sequence number). */
static void save_to_flash(consim_learner_t *l, uint32_t seq) {
    slot_t *slot = &slots[seq % 2u];
    size_t n = 0;
    slot->seq = 0; /* invalid while the payload is written */
    CHECK_STATUS(consim_learner_save(l, slot->data, SLOT_BYTES, &n), CONSIM_STATUS_OK);
    slot->len = (uint32_t)n;
    slot->seq = seq;
}

/* Restores l from the valid slot with the highest sequence number; returns that number
 * (0 if neither slot restores). */
static uint32_t restore_from_flash(consim_learner_t *l) {
    int newest = slots[1].seq > slots[0].seq ? 1 : 0, k;
    for (k = 0; k < 2; k++) {
        const slot_t *s = &slots[k == 0 ? newest : 1 - newest];
        if (s->seq != 0 && consim_learner_restore(l, s->data, s->len) == CONSIM_STATUS_OK) return s->seq;
    }
    return 0;
}

/* B-Pref's skip teacher (issue 20): "can't tell" exactly when both returns are at most the
 * threshold (recomputed here in double), otherwise the answer a non-skipping twin of the same
 * seed gives; the answer's random numbers are drawn either way, so the two users' streams stay
 * aligned. Bad input leaves the user's bytes unchanged. */
static user_mem_t skip_mem, twin_mem;
static void skip_teacher(void) {
    consim_user_config_t uc;
    consim_user_t *s = NULL, *t = NULL;
    float fa[DIM], fb[DIM], psi[DIM];
    unsigned char before[CONSIM_USER_FOOTPRINT];
    const float threshold = 0.1f;
    uint32_t rnd = 12345u, skipped = 0, answered = 0;
    int i, k;
    memset(&uc, 0, sizeof uc);
    uc.beta = 1.0f;
    uc.myopic_gamma = 1.0f;
    uc.skip = 2;
    CHECK_STATUS(consim_user_init(skip_mem.bytes, sizeof skip_mem.bytes, &uc, W_TRUE, DIM, 9, &s),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    uc.skip = 1;
    uc.skip_threshold = NAN;
    CHECK_STATUS(consim_user_init(skip_mem.bytes, sizeof skip_mem.bytes, &uc, W_TRUE, DIM, 9, &s),
                 CONSIM_STATUS_NON_FINITE);
    uc.skip_threshold = threshold;
    CHECK_STATUS(consim_user_init(skip_mem.bytes, sizeof skip_mem.bytes, &uc, W_TRUE, DIM, 9, &s),
                 CONSIM_STATUS_OK);
    uc.skip = 0;
    CHECK_STATUS(consim_user_init(twin_mem.bytes, sizeof twin_mem.bytes, &uc, W_TRUE, DIM, 9, &t),
                 CONSIM_STATUS_OK);
    if (s == NULL || t == NULL) return;
    for (k = 0; k < 200; k++) {
        int32_t got = 99, want = 99;
        double ra = 0.0, rb = 0.0;
        for (i = 0; i < DIM; i++) {
            rnd = rnd * 1103515245u + 12345u;
            fa[i] = ((float)((rnd >> 8) & 0xffffu) / 65535.0f - 0.5f);
            rnd = rnd * 1103515245u + 12345u;
            fb[i] = ((float)((rnd >> 8) & 0xffffu) / 65535.0f - 0.5f);
            psi[i] = fa[i] - fb[i];
            ra += (double)W_TRUE[i] * fa[i];
            rb += (double)W_TRUE[i] * fb[i];
        }
        CHECK_STATUS(consim_user_respond(s, fa, DIM, fb, DIM, &got), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_user_answer(t, psi, DIM, &want), CONSIM_STATUS_OK);
        /* Away from the threshold (float vs double rounding), the skip rule by hand. */
        if (fabs((ra > rb ? ra : rb) - threshold) > 1e-5) {
            CHECK((got == CONSIM_ANSWER_CANT_TELL) == ((ra > rb ? ra : rb) <= threshold));
        }
        if (got == CONSIM_ANSWER_CANT_TELL) {
            skipped++;
        } else {
            CHECK(got == want);
            answered++;
        }
    }
    CHECK(skipped > 20 && answered > 20);
    memcpy(before, skip_mem.bytes, sizeof before);
    CHECK_STATUS(consim_user_respond(s, fa, DIM - 1, fb, DIM, NULL), CONSIM_STATUS_NULL_POINTER);
    {
        int32_t got = 99;
        CHECK_STATUS(consim_user_respond(s, fa, DIM - 1, fb, DIM, &got), CONSIM_STATUS_DIMENSION_MISMATCH);
        fa[0] = NAN;
        CHECK_STATUS(consim_user_respond(s, fa, DIM, fb, DIM, &got), CONSIM_STATUS_NON_FINITE);
        CHECK(got == 99);
    }
    CHECK(memcmp(before, skip_mem.bytes, sizeof before) == 0);
    CHECK_STATUS(consim_user_deinit(s), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_user_deinit(t), CONSIM_STATUS_OK);
}

static consim_learner_t *init(learner_mem_t *mem, const consim_learner_config_t *c) {
    consim_learner_t *l = NULL;
    CHECK_STATUS(consim_learner_init(mem->bytes, sizeof mem->bytes, c, &l), CONSIM_STATUS_OK);
    return l;
}

int main(void) {
    consim_learner_config_t c;
    consim_user_config_t uc;
    consim_learner_t *a = NULL, *b = NULL, *t = NULL, *d = NULL;
    consim_user_t *user = NULL;
    consim_rng_t *rng = NULL;
    size_t bytes = 0, max_save = 0, na = 0, nb = 0;
    float mean_a[DIM], mean_b[DIM];
    int32_t ans[CONSIM_LEARNER_MAX_SEGMENTS];
    int it;
    uint32_t k, seq = 0, restored, left = 0, slice, sliced = 0;

    CHECK_STATUS(consim_learner_config_default(CONSIM_LEARNER_METHOD_EVERY, CONSIM_SCENARIO_OVERTAKING, &c),
                 CONSIM_STATUS_OK);
    c.posterior.samples = SAMPLES;
    c.posterior.evidence_capacity = CAPACITY;
    c.max_steps = STEPS;
    c.max_candidates = N_CAND;
    c.synthesis.horizon = 0;
    c.segmentation.min_length = MIN_LENGTH;
    c.seed = 7;
    CHECK_STATUS(consim_learner_footprint(&c, &bytes), CONSIM_STATUS_OK);
    CHECK(bytes == LEARNER_BYTES);
    {
        /* With synthesis (horizon > 0): the work and the optimiser's state are included. */
        consim_learner_config_t cs = c;
        size_t with_synthesis = 0;
        cs.synthesis.horizon = 20;
        CHECK_STATUS(consim_learner_footprint(&cs, &with_synthesis), CONSIM_STATUS_OK);
        CHECK(with_synthesis == CONSIM_LEARNER_FOOTPRINT(DIM, SAMPLES, CAPACITY, STEPS, N_CAND, 20u, MIN_LENGTH));
        CHECK(with_synthesis >= bytes + 4u * CONSIM_LEARNER_SYNTHESIS_SCRATCH_FLOATS);
    }
    CHECK_STATUS(consim_learner_max_save_size(&c, &max_save), CONSIM_STATUS_OK);
    CHECK(max_save <= SLOT_BYTES);
    a = init(&mem_a, &c);
    d = init(&mem_d, &c);
    memset(&uc, 0, sizeof uc);
    uc.beta = 1.0f;
    uc.myopic_gamma = 1.0f;
    uc.skip = 0;
    uc.skip_threshold = 0.0f;
    CHECK_STATUS(consim_user_init(user_mem.bytes, sizeof user_mem.bytes, &uc, W_TRUE, DIM, 3, &user),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_init(rng_mem.bytes, sizeof rng_mem.bytes, 5, 40, &rng), CONSIM_STATUS_OK);
    if (failures) goto done;

    /* Out of order: no query to answer yet; the object is unchanged. */
    for (k = 0; k < CONSIM_LEARNER_MAX_SEGMENTS; k++) ans[k] = CONSIM_ANSWER_PREFER_A;
    CHECK_STATUS(consim_learner_save(a, save_a, SLOT_BYTES, &na), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_answer(a, ans, 1), CONSIM_STATUS_EMPTY);
    CHECK_STATUS(consim_learner_skip(a, NULL), CONSIM_STATUS_EMPTY);
    CHECK_STATUS(consim_learner_save(a, save_b, SLOT_BYTES, &nb), CONSIM_STATUS_OK);
    CHECK(na == nb && memcmp(save_a, save_b, na) == 0);

    for (it = 0; it < ITERATIONS; it++) {
        if (!make_candidates(rng)) goto done;
        if (it == POWER_LOSS) {
            /* Power loss: the newest slot's write was torn (a flipped byte); a fresh learner
             * in other memory restores the older slot, then catches up one iteration. */
            uint32_t keep = seq;
            slots[seq % 2u].data[100] ^= 0x10;
            b = init(&mem_b, &c);
            restored = restore_from_flash(b);
            CHECK(restored == keep - 1u);
            slots[seq % 2u].data[100] ^= 0x10;
            restored = restore_from_flash(b);
            CHECK(restored == keep);
        }
        CHECK_STATUS(next_query(a), CONSIM_STATUS_OK);
        k = user_answers(a, user, ans);
        if (b != NULL) {
            CHECK_STATUS(next_query(b), CONSIM_STATUS_OK);
            CHECK_STATUS(consim_learner_trajectory(a, 0, NULL, 0, NULL, 0, NULL, 0, &na), CONSIM_STATUS_OK);
            CHECK_STATUS(consim_learner_trajectory(b, 0, NULL, 0, NULL, 0, NULL, 0, &nb), CONSIM_STATUS_OK);
            CHECK(na == nb);
            CHECK_STATUS(consim_learner_answer(b, ans, k), CONSIM_STATUS_OK);
        }
        CHECK_STATUS(consim_learner_answer(a, ans, k), CONSIM_STATUS_OK);
        /* The real-time twin: a cheap answer, then the rejuvenation in bounded slices. */
        CHECK_STATUS(next_query(d), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_answer_deferred(d, ans, k), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_work(d, 0, &left), CONSIM_STATUS_OK);
        for (slice = 0; left > 0 && slice < 2u * SAMPLES * 10u; slice++) {
            float m[DIM];
            CHECK_STATUS(consim_learner_mean(d, m, DIM), CONSIM_STATUS_OK);
            CHECK(m[0] == m[0] && m[0] - m[0] == 0.0f);
            CHECK_STATUS(consim_learner_work(d, WORK_BUDGET, &left), CONSIM_STATUS_OK);
            sliced++;
        }
        CHECK(left == 0);
        save_to_flash(a, ++seq);
        if (failures) goto done;
    }
    /* The restored learner continued with the same bits. */
    CHECK_STATUS(consim_learner_mean(a, mean_a, DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_mean(b, mean_b, DIM), CONSIM_STATUS_OK);
    CHECK(memcmp(mean_a, mean_b, sizeof mean_a) == 0);
    CHECK_STATUS(consim_learner_save(a, save_a, SLOT_BYTES, &na), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_learner_save(b, save_b, SLOT_BYTES, &nb), CONSIM_STATUS_OK);
    CHECK(na == nb && memcmp(save_a, save_b, na) == 0);
    CHECK_STATUS(consim_learner_save(d, save_b, SLOT_BYTES, &nb), CONSIM_STATUS_OK);
    CHECK(na == nb && memcmp(save_a, save_b, na) == 0);
    CHECK(sliced > 0);
    CHECK_STATUS(consim_learner_work(d, 1, NULL), CONSIM_STATUS_NULL_POINTER);
    printf("learner: real-time twin bit-identical after %u work slices of %u moves\n", (unsigned)sliced,
           (unsigned)WORK_BUDGET);
    {
        float m = 0.0f;
        CHECK_STATUS(consim_learner_goodness(a, W_TRUE, DIM, &m, NULL), CONSIM_STATUS_OK);
        CHECK(m > 0.5f);
        printf("learner: %d queries, m = %.3f, save %lu bytes (at most %lu)\n", ITERATIONS, (double)m,
               (unsigned long)na, (unsigned long)max_save);
    }
    /* "Can't tell": the open query is closed and counted, the posterior is unchanged. */
    {
        float before[DIM], after[DIM];
        uint32_t skipped = 0;
        CHECK_STATUS(next_query(a), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_mean(a, before, DIM), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_learner_skip(a, &skipped), CONSIM_STATUS_OK);
        CHECK(skipped == 1u);
        CHECK_STATUS(consim_learner_mean(a, after, DIM), CONSIM_STATUS_OK);
        CHECK(memcmp(before, after, sizeof before) == 0);
        CHECK_STATUS(consim_learner_answer(a, ans, 1), CONSIM_STATUS_EMPTY);
        CHECK_STATUS(consim_learner_skip(a, &skipped), CONSIM_STATUS_EMPTY);
        CHECK(skipped == 1u);
        printf("learner: can't tell closes the query, posterior unchanged\n");
    }
    {
        consim_posterior_t *p = NULL;
        consim_learner_t *e = init(&mem_e, &c), *r = init(&mem_f, &c);
        CHECK_STATUS(consim_posterior_init(post_mem.bytes, sizeof post_mem.bytes, &c.posterior, c.seed, &p),
                     CONSIM_STATUS_OK);
        if (e != NULL && r != NULL && p != NULL) k_way(e, p, r);
        if (e != NULL) CHECK_STATUS(consim_learner_deinit(e), CONSIM_STATUS_OK);
        if (r != NULL) CHECK_STATUS(consim_learner_deinit(r), CONSIM_STATUS_OK);
        if (p != NULL) CHECK_STATUS(consim_posterior_deinit(p), CONSIM_STATUS_OK);
    }
    skip_teacher();
    /* A corrupt buffer leaves a learner byte for byte unchanged. */
    t = init(&mem_c, &c);
    CHECK_STATUS(consim_learner_save(t, save_b, SLOT_BYTES, &nb), CONSIM_STATUS_OK);
    save_a[na / 2] ^= 1;
    CHECK_STATUS(consim_learner_restore(t, save_a, na), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_learner_restore(t, save_a, na - 4), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_learner_save(t, save_a, SLOT_BYTES, &na), CONSIM_STATUS_OK);
    CHECK(na == nb && memcmp(save_a, save_b, na) == 0);
done:
    if (a != NULL) CHECK_STATUS(consim_learner_deinit(a), CONSIM_STATUS_OK);
    if (b != NULL) CHECK_STATUS(consim_learner_deinit(b), CONSIM_STATUS_OK);
    if (t != NULL) CHECK_STATUS(consim_learner_deinit(t), CONSIM_STATUS_OK);
    if (d != NULL) CHECK_STATUS(consim_learner_deinit(d), CONSIM_STATUS_OK);
    if (user != NULL) CHECK_STATUS(consim_user_deinit(user), CONSIM_STATUS_OK);
    if (rng != NULL) CHECK_STATUS(consim_rng_deinit(rng), CONSIM_STATUS_OK);
    printf("learner: %d passed, %d failed\n", checks - failures, failures);
    return failures != 0;
}
