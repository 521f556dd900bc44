/* SPDX-License-Identifier: MIT
 * The data sheet of the learner's real-time calls (issue 15): a vehicle's reward learner at
 * d = 5, M = DS_SAMPLES particles, 256 stored answers, 148-step pairs (the overtaking
 * demo's configuration: selective method, segmentation at least 10 steps / at most 8
 * segments), fed 256 queries by a deterministic user. Every call is measured on the board:
 * its instruction count (startup.c's bits_icount_*: SysTick under QEMU -icount shift=0) and
 * its painted-stack high-water; the worst over the run of each group is printed as
 *   # instr <group> <instructions>
 *   # stack <group> <bytes>
 * and scripts/firmware.sh checks both against examples_c/embedded/budget.txt. The groups:
 *   next_query_mM     consim_learner_next_query_from_pair: store the pair, segment it
 *                     (dynamic programme, bisection on the tolerances), best segment
 *   segment_pair_mM   consim_segment_pair alone on the same pair (the part of next_query)
 *   answer_mM         consim_learner_answer_deferred: reweight, resample when the ESS is low
 *   work_move_mM      one rejuvenation move (a slice of WORK_BUDGET moves divided by
 *                     WORK_BUDGET; the worst slice, at the most stored answers)
 *   update_choice_mM  the aim of issue 15: the worst answer + the worst segment choice
 *                     (printed, and budgeted like any group)
 *   save_mM, restore_mM  consim_learner_save / consim_learner_restore at 256 answers
 *   best_pair_mM      consim_posterior_best_pair over PAIR_CANDIDATES = 16 candidates (120
 *                     pairs, information gain) on a posterior of M prior particles (the
 *                     cost does not depend on the answers: M samples per pair either way)
 * It also prints the learner's RAM (footprint) and the fraction of resampling updates, and
 * checks the results: every status OK, the work runs to completion after every answer, the
 * restored learner saves the same bytes, and the learned mean points towards the user's w;
 * the FNV-1a hash of the final save is printed for firmware.sh to compare across boards. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "consim.h"

void bits_stack_paint(void);
unsigned long bits_stack_used(void);
void bits_icount_start(void);
unsigned long bits_icount_stop(void);

#ifndef DS_SAMPLES
#define DS_SAMPLES 512u
#endif
#define DIM CONSIM_FEATURES
#define CAPACITY 256u
#ifndef DS_QUERIES
#define DS_QUERIES 256u
#endif
#define QUERIES DS_QUERIES
#define STEPS 148u
#define MIN_LENGTH 10u
#define WORK_BUDGET 64u
#define PAIR_CANDIDATES 16u
#define SAVE_BYTES (2u * (DS_SAMPLES * 40u + 8192u)) /* two saves: one to restore, one to compare */

#define LEARNER_BYTES CONSIM_LEARNER_FOOTPRINT(DIM, DS_SAMPLES, CAPACITY, STEPS, 2u, 0u, MIN_LENGTH)

static union {
    uint64_t align;
    unsigned char bytes[LEARNER_BYTES];
} g_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT];
} g_rng_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, DS_SAMPLES, 1u)];
} g_post_mem;
static float g_candidates[PAIR_CANDIDATES * DIM];
static float g_states[2 * STEPS * 4], g_actions[2 * STEPS * 2], g_features[2 * STEPS * DIM];
static unsigned char g_save[SAVE_BYTES];
static const float W_TRUE[DIM] = {0.5f, -0.6f, 0.3f, 0.4f, -0.38f};

static int g_failures;

static void expect_ok(consim_status_t s, const char *what)
{
    if (s != CONSIM_STATUS_OK) {
        printf("FAIL datasheet: %s: %s\n", what, consim_status_str(s));
        g_failures++;
    }
}

/* Worst instruction count and stack of one group. */
typedef struct {
    const char *name;
    unsigned long instr, stack;
} group_t;

enum { NEXT_QUERY, SEGMENT, ANSWER, WORK_MOVE, SAVE, RESTORE, BEST_PAIR, GROUPS };
static group_t g_groups[GROUPS] = {
    {"next_query", 0, 0}, {"segment_pair", 0, 0}, {"answer", 0, 0},    {"work_move", 0, 0},
    {"save", 0, 0},       {"restore", 0, 0},      {"best_pair", 0, 0},
};
static uint32_t g_seg_work[CONSIM_SEGMENT_WORK_LEN(STEPS, MIN_LENGTH)], g_ends[STEPS];

/* Starts a measured call (paint first: painting is not counted). */
static void begin(void)
{
    bits_stack_paint();
    bits_icount_start();
}

/* Ends a measured call of group g (instructions divided by per, for per-move figures). */
static unsigned long end(int g, unsigned long per)
{
    unsigned long n = bits_icount_stop(), st = bits_stack_used();
    if (n != (unsigned long)-1) n = (n + per / 2u) / per;
    if (n > g_groups[g].instr) g_groups[g].instr = n;
    if (st > g_groups[g].stack) g_groups[g].stack = st;
    return n;
}

/* Query pair i: two 148-step drives at 8-14 m/s, each with a lane change (a heading bump of
 * random size and time), and random per-step features. */
static void make_pair(consim_rng_t *rng)
{
    uint32_t k, t, f;
    for (k = 0; k < 2u; k++) {
        float u[4], x = 0.0f, y = 0.0f;
        expect_ok(consim_rng_fill_uniform(rng, u, 4), "rng");
        for (t = 0; t < STEPS; t++) {
            float *s = &g_states[(k * STEPS + t) * 4];
            float start = 20.0f + 60.0f * u[0], len = 20.0f + 30.0f * u[1];
            float h = 0.0f, v = 8.0f + 6.0f * u[2] + 0.05f * (float)t * (u[3] - 0.5f);
            float ph = ((float)t - start) / len;
            if (ph > 0.0f && ph < 1.0f) h = 2.4f * (u[3] - 0.5f) * (ph < 0.5f ? ph : 1.0f - ph);
            x += v * 0.1f * (1.0f - 0.5f * h * h);
            y += v * 0.1f * h;
            s[0] = x;
            s[1] = y;
            s[2] = h;
            s[3] = v;
            g_actions[(k * STEPS + t) * 2] = 0.0f;
            g_actions[(k * STEPS + t) * 2 + 1] = 0.1f;
        }
        for (t = 0; t < STEPS; t++) {
            float phi[DIM];
            expect_ok(consim_rng_fill_uniform(rng, phi, DIM), "rng");
            for (f = 0; f < DIM; f++) g_features[(k * STEPS + t) * DIM + f] = 0.1f * (phi[f] - 0.5f);
        }
    }
}

int main(void)
{
    consim_learner_config_t c;
    consim_learner_t *l = NULL;
    consim_rng_t *rng = NULL;
    size_t bytes = 0, n = 0, n2 = 0;
    uint32_t q, left = 0, slice, resampling = 0, k;
    unsigned long worst_choice = 0, answer_cost, choice_cost;
    float mean[DIM], dot = 0.0f;
    int g;

    expect_ok(consim_learner_config_default(CONSIM_LEARNER_METHOD_SELECTIVE, CONSIM_SCENARIO_OVERTAKING, &c),
              "config");
    c.posterior.samples = DS_SAMPLES;
    c.posterior.evidence_capacity = CAPACITY;
    c.max_steps = STEPS;
    c.max_candidates = 2u;
    c.synthesis.horizon = 0u;
    c.segmentation.min_length = MIN_LENGTH;
    expect_ok(consim_learner_footprint(&c, &bytes), "footprint");
    if (bytes != LEARNER_BYTES) {
        printf("FAIL datasheet: footprint %lu != macro %lu\n", (unsigned long)bytes, (unsigned long)LEARNER_BYTES);
        g_failures++;
    }
    expect_ok(consim_learner_init(g_mem.bytes, sizeof g_mem.bytes, &c, &l), "init");
    expect_ok(consim_rng_init(g_rng_mem.bytes, sizeof g_rng_mem.bytes, 11, 40, &rng), "rng init");
    if (g_failures) return 1;
    for (q = 0; q < QUERIES && !g_failures; q++) {
        consim_learner_query_t info;
        int32_t ans[CONSIM_LEARNER_MAX_SEGMENTS];
        make_pair(rng);
        begin();
        expect_ok(consim_learner_next_query_from_pair(l, g_states, 2 * STEPS * 4, g_actions, 2 * STEPS * 2, g_features,
                                                      2 * STEPS * DIM, STEPS, STEPS),
                  "next_query_from_pair");
        choice_cost = end(NEXT_QUERY, 1);
        {
            size_t segs = 0;
            float relax[3] = {0.0f, 0.0f, 0.0f};
            begin();
            expect_ok(consim_segment_pair(g_states, g_states + STEPS * 4, STEPS, c.dt, &c.segmentation, g_seg_work,
                                          sizeof g_seg_work / sizeof g_seg_work[0], g_ends, STEPS, &segs, relax, 3),
                      "segment_pair");
            end(SEGMENT, 1);
        }
        expect_ok(consim_learner_query(l, &info), "query");
        for (k = 0; k < info.questions && k < CONSIM_LEARNER_MAX_SEGMENTS; k++) {
            float psi[DIM], z = 0.0f;
            uint32_t s, e, f;
            expect_ok(consim_learner_question(l, k, &s, &e, psi, DIM), "question");
            for (f = 0; f < DIM; f++) z += W_TRUE[f] * psi[f];
            ans[k] = z >= 0.0f ? CONSIM_ANSWER_PREFER_A : CONSIM_ANSWER_PREFER_B;
        }
        begin();
        expect_ok(consim_learner_answer_deferred(l, ans, info.questions), "answer_deferred");
        answer_cost = end(ANSWER, 1);
        if (answer_cost + choice_cost > worst_choice) worst_choice = answer_cost + choice_cost;
        expect_ok(consim_learner_work(l, 0, &left), "work 0");
        resampling += left > 0u;
        for (slice = 0; left > 0u && slice < 10u * DS_SAMPLES; slice++) {
            /* Full slices only (the per-move cost grows with the stored answers). */
            begin();
            expect_ok(consim_learner_work(l, WORK_BUDGET, &left), "work");
            if (left > 0u) end(WORK_MOVE, WORK_BUDGET);
        }
        if (left != 0u) {
            printf("FAIL datasheet: work not complete after query %u\n", (unsigned)q);
            g_failures++;
        }
    }
    begin();
    expect_ok(consim_learner_save(l, g_save, sizeof g_save, &n), "save");
    end(SAVE, 1);
    begin();
    expect_ok(consim_learner_restore(l, g_save, n), "restore");
    end(RESTORE, 1);
    expect_ok(consim_learner_save(l, g_save + n, sizeof g_save - n, &n2), "save 2");
    if (n2 != n || memcmp(g_save, g_save + n, n) != 0) {
        printf("FAIL datasheet: restored learner saves other bytes\n");
        g_failures++;
    }
    expect_ok(consim_learner_mean(l, mean, DIM), "mean");
    for (k = 0; k < DIM; k++) dot += mean[k] * W_TRUE[k];
    if (!(dot > 0.0f)) {
        printf("FAIL datasheet: E[w]·w_true = %g is not positive\n", (double)dot);
        g_failures++;
    }
    {
        /* The candidate-pair choice: 16 candidates' feature totals (norm below 1). */
        consim_posterior_config_t pc;
        consim_posterior_t *post = NULL;
        uint32_t first = 0, second = 0;
        float score = 0.0f;
        expect_ok(consim_posterior_config_default(DIM, DS_SAMPLES, 1u, &pc), "posterior config");
        expect_ok(consim_posterior_init(g_post_mem.bytes, sizeof g_post_mem.bytes, &pc, 3, &post), "posterior init");
        expect_ok(consim_rng_fill_uniform(rng, g_candidates, PAIR_CANDIDATES * DIM), "rng");
        for (k = 0; k < PAIR_CANDIDATES * DIM; k++) g_candidates[k] = 0.8f * (g_candidates[k] - 0.5f);
        if (post != NULL) {
            begin();
            expect_ok(consim_posterior_best_pair(post, g_candidates, PAIR_CANDIDATES * DIM, PAIR_CANDIDATES,
                                                 CONSIM_ACQUISITION_INFORMATION_GAIN, &first, &second, &score),
                      "best pair");
            end(BEST_PAIR, 1);
            if (!(first < second && second < PAIR_CANDIDATES && score > 0.0f)) {
                printf("FAIL datasheet: best pair (%u, %u) score %g\n", (unsigned)first, (unsigned)second,
                       (double)score);
                g_failures++;
            }
            expect_ok(consim_posterior_deinit(post), "posterior deinit");
        }
    }
    if (g_groups[WORK_MOVE].instr == 0) {
        printf("FAIL datasheet: no rejuvenation slice measured\n");
        g_failures++;
    }
    printf("# datasheet: M = %u, %u answers, learner %lu B of RAM, save %lu B, %u of %u answers resampled\n",
           (unsigned)DS_SAMPLES, (unsigned)QUERIES, (unsigned long)bytes, (unsigned long)n, (unsigned)resampling,
           (unsigned)QUERIES);
    {
        /* The bits of the whole run (FNV-1a of the final save, which holds every particle,
         * weight and stream state): scripts/firmware.sh compares the M4F's with the M3's. */
        uint32_t h = 2166136261u;
        size_t i;
        for (i = 0; i < n; i++) h = (h ^ g_save[i]) * 16777619u;
        printf("# bits datasheet_m%u save_fnv1a 0x%08lx\n", (unsigned)DS_SAMPLES, (unsigned long)h);
    }
    printf("# ram learner_m%u %lu\n", (unsigned)DS_SAMPLES, (unsigned long)bytes);
    for (g = 0; g < GROUPS; g++) {
        printf("# instr %s_m%u %lu\n", g_groups[g].name, (unsigned)DS_SAMPLES, g_groups[g].instr);
        printf("# stack %s_m%u %lu\n", g_groups[g].name, (unsigned)DS_SAMPLES, g_groups[g].stack);
    }
    printf("# instr update_choice_m%u %lu\n", (unsigned)DS_SAMPLES, worst_choice);
    expect_ok(consim_learner_deinit(l), "deinit");
    expect_ok(consim_rng_deinit(rng), "rng deinit");
    printf("# datasheet: %s\n", g_failures ? "FAILED" : "ok");
    return g_failures != 0;
}
