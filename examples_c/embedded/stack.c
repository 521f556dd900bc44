/* SPDX-License-Identifier: MIT
 * Stack high-water of every group of entry points on the firmware (issue 14): one
 * representative call per group, each run right after painting the stack below the caller's
 * stack pointer (startup.c's bits_stack_paint / bits_stack_used), printed as
 *   # stack <group> <bytes>
 * scripts/firmware.sh compares each line with the committed budget table
 * examples_c/embedded/budget.txt (one row per group, one column per measure and target).
 * Every object lives in static memory, so only the calls themselves use the stack. Each call
 * is checked to return CONSIM_STATUS_OK (a failing call would measure an early exit).
 * Sizes are small enough for the Cortex-M3 board's 64 KiB of RAM; the stack-hungry parts of
 * the calls do not depend on them (fixed-size locals). Each call's instruction count at these
 * sizes (run under QEMU -icount shift=0; startup.c's bits_icount_*) is printed as
 *   # instr <group> <instructions>
 * and budgeted in the same table (datasheet.c measures the learner's calls at full size). */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "consim.h"

void bits_stack_paint(void);
unsigned long bits_stack_used(void);
void bits_icount_start(void);
unsigned long bits_icount_stop(void);

#define DIM 5
#define SAMPLES 32
#define CAPACITY 16
#define STEPS 24
#define SYN_H 10
#define BNN_D 4
#define BNN_U 2
#define BNN_W 16
#define BNN_N 8
#define RO_K 8
#define RO_H 4
#define KW_K CONSIM_CHOICE_MAX_OPTIONS /* K-way options: the largest */
#define KW_T 4                         /* steps per option (below the learner's max_steps) */
#define CH_K 3 /* options of the synthesised best-of-K query (APReL's best-of-3) */

static int g_failures;
static const char *g_group;

static void expect_ok(consim_status_t s, const char *what)
{
    if (s != CONSIM_STATUS_OK) {
        printf("FAIL %s: %s: %s\n", g_group, what, consim_status_str(s));
        g_failures++;
    }
}

static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, SAMPLES, CAPACITY)];
} g_post_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_WORLD_FOOTPRINT];
} g_world_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT];
} g_rng_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POLICY_FOOTPRINT(5, 2, 32, 2)];
} g_policy_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_WORLD_FOOTPRINT];
} g_world2_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_ROAD_FOOTPRINT];
} g_road_mem;
/* A learner synthesising pairs of SYN_H steps (segment-aware selective method: the
 * joint-information objective over LEARNER_CUTS frozen segments). Its memory overlays the
 * synthesis workspace, the model and the rollout (the M3 board's 64 KiB of RAM): it is
 * built right before its case, the last (learner_prepare). */
#define LEARNER_CUTS 2
static union {
    uint64_t align;
    struct {
        float syn_work[CONSIM_SYNTHESIS_WORK_FLOATS(SYN_H)];
        union {
            uint64_t align;
            unsigned char bytes[CONSIM_BNN_FOOTPRINT(BNN_D, BNN_U, BNN_W, 1, BNN_N, BNN_N, BNN_N)];
        } bnn;
        union {
            uint64_t align;
            unsigned char bytes[5632]; /* the rollout's footprint is 5408 B (checked in setup) */
        } ro;
    } s;
    unsigned char learner[CONSIM_LEARNER_FOOTPRINT(DIM, SAMPLES, CAPACITY, SYN_H, 2, SYN_H, 2)];
    /* The best-of-CH_K synthesis (its case runs after the model's and the rollout's). */
    float choice_work[CONSIM_CHOICE_SYNTHESIS_WORK_FLOATS(CH_K, SYN_H)];
} g_shared;
#define g_syn_work g_shared.s.syn_work
#define g_bnn_mem g_shared.s.bnn
#define g_ro_mem g_shared.s.ro
/* A road with every lane and border used, each of the most pieces (built in setup). */
static consim_road_config_t g_road_cfg;

static consim_posterior_t *g_post;
static consim_world_t *g_world;
static consim_rng_t *g_rng;
static consim_bnn_t *g_bnn;
static consim_rollout_t *g_ro;
static consim_policy_t *g_policy;
static consim_learner_t *g_learner;
static consim_road_t *g_road;
static consim_world_config_t g_wcfg;

/* Two trajectories of the world (states [x, y, θ, v] per step), actions and NPC states. */
static float g_states[2][STEPS * 4];
static float g_actions[2][STEPS * 2];
static float g_npc[2][STEPS * 4];
static float g_feats[4 * DIM];
static float g_psis[3 * DIM];
static uint32_t g_seg_work[CONSIM_SEGMENT_WORK_LEN(STEPS, 2)];
static float g_syn_states[2][(SYN_H + 1) * 4];
static float g_syn_controls[2][SYN_H * 2];
static float g_syn_phi[2][SYN_H * 5];
#if defined(__ARM_FP)
static float g_ch_states[CH_K * (SYN_H + 1) * 4];
static float g_ch_controls[CH_K * SYN_H * 2];
static float g_ch_phi[CH_K * SYN_H * 5];
/* The workspace of the learner's best-of-CH_K synthesis (not overlaid: the learner lives in
 * the shared memory while it runs). */
static float g_learner_choice_work[CONSIM_LEARNER_CHOICE_WORK_FLOATS(CH_K, SYN_H)];
#endif
/* KW_K options of KW_T steps for the learner's K-way calls, packed as for
 * consim_learner_answer_choice (distinct feature totals; built in setup). */
static float g_kw_states[KW_K * KW_T * 4];
static float g_kw_actions[KW_K * KW_T * 2];
static float g_kw_features[KW_K * KW_T * DIM];
static uint32_t g_kw_lengths[KW_K];

/* Path of CONSIM_ROAD_MAX_PIECES collinear segments along y from x = -50 to 400 m. */
static void straight_path(consim_road_path_t *p, float y, int westward)
{
    uint32_t k;
    memset(p, 0, sizeof *p);
    p->n_pieces = CONSIM_ROAD_MAX_PIECES;
    for (k = 0; k < CONSIM_ROAD_MAX_PIECES; k++) {
        float a = -50.0f + 150.0f * (float)k, b = a + 150.0f;
        consim_road_piece_t *q = &p->pieces[k];
        q->kind = CONSIM_ROAD_PIECE_LINE;
        q->x0 = westward ? 350.0f - a : a;
        q->x1 = westward ? 350.0f - b : b;
        q->y0 = y;
        q->y1 = y;
    }
}

static void setup(void)
{
    consim_posterior_config_t pc;
    consim_expert_config_t ex;
    consim_bnn_config_t bc;
    consim_rollout_config_t rc;
    consim_policy_config_t pol;
    size_t i, n = 0;
    float x[BNN_N * BNN_D], u[BNN_N * BNN_U], xn[BNN_N * BNN_D], loss = 0.0f;

    g_group = "setup";
    memset(&g_road_cfg, 0, sizeof g_road_cfg);
    g_road_cfg.lane_width = 4.0f;
    g_road_cfg.speed_limit = 15.0f;
    g_road_cfg.n_lanes = CONSIM_ROAD_MAX_LANES;
    g_road_cfg.n_borders = CONSIM_ROAD_MAX_BORDERS;
    for (i = 0; i < CONSIM_ROAD_MAX_LANES; i++) {
        straight_path(&g_road_cfg.lanes[i], 4.0f * (float)i, 0);
    }
    for (i = 0; i < CONSIM_ROAD_MAX_BORDERS; i++) {
        straight_path(&g_road_cfg.borders[i], -2.0f + 8.0f * (float)i, (int)(i % 2));
    }
    expect_ok(consim_posterior_config_default(DIM, SAMPLES, CAPACITY, &pc), "posterior config");
    expect_ok(consim_posterior_init(g_post_mem.bytes, sizeof g_post_mem.bytes, &pc, 1, &g_post),
              "posterior init");
    memset(&g_wcfg, 0, sizeof g_wcfg);
    g_wcfg.scenario = CONSIM_SCENARIO_OVERTAKING;
    g_wcfg.horizon = STEPS;
    expect_ok(consim_world_init(g_world_mem.bytes, sizeof g_world_mem.bytes, &g_wcfg, 2, &g_world),
              "world init");
    expect_ok(consim_expert_default_config(CONSIM_SCENARIO_OVERTAKING, &ex), "expert config");
    for (i = 0; i < 2; i++) {
        expect_ok(consim_world_reset(g_world, 3 + i), "world reset");
        expect_ok(consim_world_run_expert(g_world, &ex, 7 + i, g_states[i], STEPS * 4, g_actions[i],
                                          STEPS * 2, g_npc[i], STEPS * 4, &n),
                  "expert");
    }
    for (i = 0; i < 4 * DIM; i++) {
        g_feats[i] = 0.1f * (float)((i * 7) % 11) - 0.5f;
    }
    for (i = 0; i < 3 * DIM; i++) {
        g_psis[i] = 0.2f * (float)((i * 5) % 7) - 0.6f;
    }
    expect_ok(consim_rng_init(g_rng_mem.bytes, sizeof g_rng_mem.bytes, 9, 0, &g_rng), "rng init");
    expect_ok(consim_bnn_config_default(BNN_D, BNN_U, BNN_W, 1, BNN_N, &bc), "bnn config");
    bc.batch = BNN_N;
    bc.max_samples = BNN_N;
    expect_ok(consim_bnn_init(g_bnn_mem.bytes, sizeof g_bnn_mem.bytes, &bc, &g_bnn), "bnn init");
    for (i = 0; i < BNN_N * BNN_D; i++) {
        x[i] = 0.1f * (float)(i % 5);
        xn[i] = x[i] + 0.01f * (float)(i % 3);
    }
    for (i = 0; i < BNN_N * BNN_U; i++) {
        u[i] = 0.05f * (float)(i % 4);
    }
    expect_ok(consim_bnn_add_transitions(g_bnn, x, BNN_N * BNN_D, u, BNN_N * BNN_U, xn,
                                         BNN_N * BNN_D),
              "bnn data");
    expect_ok(consim_bnn_train(g_bnn, 3, &loss), "bnn train");
    memset(&rc, 0, sizeof rc);
    rc.particles = RO_K;
    rc.horizon = RO_H;
    rc.jitter = 1e-6f;
    rc.jitter_tries = 3;
    rc.seed = 4;
    expect_ok(consim_rollout_footprint(&bc, &rc, &n), "rollout footprint");
    if (n > sizeof g_ro_mem.bytes) {
        printf("FAIL setup: rollout needs %lu bytes\n", (unsigned long)n);
        g_failures++;
        return;
    }
    expect_ok(consim_rollout_init(g_ro_mem.bytes, sizeof g_ro_mem.bytes, &bc, &rc, &g_ro),
              "rollout init");
    expect_ok(consim_policy_config_default(5, 2, 32, 2, &pol), "policy config");
    expect_ok(consim_policy_init(g_policy_mem.bytes, sizeof g_policy_mem.bytes, &pol, &g_policy),
              "policy init");
}

/* Builds the learner over the shared memory (the synthesis, model and rollout cases are
 * done). */
static void learner_prepare(void)
{
    consim_posterior_config_t pc;
    expect_ok(consim_posterior_config_default(DIM, SAMPLES, CAPACITY, &pc), "posterior config");
    {
        consim_learner_config_t lc;
        expect_ok(consim_learner_config_default(CONSIM_LEARNER_METHOD_SELECTIVE,
                                                CONSIM_SCENARIO_OVERTAKING, &lc),
                  "learner config");
        lc.selective_pair = CONSIM_SELECTIVE_PAIR_JOINT_INFORMATION;
        lc.selective_cuts = LEARNER_CUTS;
        lc.posterior = pc;
        lc.max_steps = SYN_H;
        lc.max_candidates = 2;
        lc.segmentation.min_length = 2;
        lc.segmentation.max_segments = 4;
        lc.synthesis.horizon = SYN_H;
        lc.synthesis.intervals = 2;
        lc.synthesis.starts = 1;
        lc.synthesis.evaluations = 4;
        expect_ok(consim_learner_init(g_shared.learner, sizeof g_shared.learner, &lc, &g_learner),
                  "learner init");
    }
}

/* Options i = 0..KW_K-1: straight at 8 m/s, per-step features that differ by option. */
static void k_way_prepare(void)
{
    uint32_t i, t, f;
    for (i = 0; i < KW_K; i++) {
        g_kw_lengths[i] = KW_T;
        for (t = 0; t < KW_T; t++) {
            float *st = &g_kw_states[(i * KW_T + t) * 4];
            st[0] = 0.8f * (float)t;
            st[1] = 0.0f;
            st[2] = 0.0f;
            st[3] = 8.0f;
            g_kw_actions[(i * KW_T + t) * 2] = 0.0f;
            g_kw_actions[(i * KW_T + t) * 2 + 1] = 0.1f;
            for (f = 0; f < DIM; f++) {
                g_kw_features[(i * KW_T + t) * DIM + f] =
                    0.05f * (float)((i * 3u + f * 5u + t) % 11u) - 0.25f;
            }
        }
    }
}

static void posterior_update(void)
{
    expect_ok(consim_posterior_add_answer(g_post, g_psis, DIM, CONSIM_ANSWER_PREFER_A), "answer");
}

static void segment_with(uint32_t mode)
{
    consim_segment_config_t c;
    uint32_t ends[STEPS];
    size_t k = 0;
    float eps[3] = {0.0f, 0.0f, 0.0f};
    memset(&c, 0, sizeof c);
    c.epsilon[CONSIM_ATTRIBUTE_SPEED] = 1.0f;
    c.epsilon[CONSIM_ATTRIBUTE_HEADING] = 0.03f;
    c.epsilon[CONSIM_ATTRIBUTE_CURVATURE] = -1.0f;
    c.curvature_min_speed = CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED;
    c.min_length = 2;
    c.max_segments = 4; /* relaxation by bisection: the deepest path */
    c.mode = mode;
    expect_ok(consim_segment_pair(g_states[0], g_states[1], STEPS, 0.1f, &c, g_seg_work,
                                  sizeof g_seg_work / sizeof g_seg_work[0], ends, STEPS, &k, eps, 3),
              "segment pair");
}

static void segmentation(void)
{
    segment_with(CONSIM_SEGMENT_MODE_JOINT);
}

static void segmentation_thesis_rule(void)
{
    segment_with(CONSIM_SEGMENT_MODE_THESIS_RULE);
}

static void best_segment(void)
{
    uint32_t idx = 0;
    float v = 0.0f;
    expect_ok(consim_posterior_best_segment(g_post, g_psis, 3 * DIM, 3, &idx, &v), "best segment");
}

static void best_pair(void)
{
    uint32_t a = 0, b = 0;
    expect_ok(consim_posterior_best_pair_capped(g_post, g_feats, 4 * DIM, 4,
                                                CONSIM_ACQUISITION_INFORMATION_GAIN, 4, &a, &b,
                                                NULL),
              "best pair");
}

static void world_step(void)
{
    float action[2] = {0.0f, 0.5f}, obs[CONSIM_OBSERVATION_MAX];
    size_t n = 0;
    uint32_t done = 0;
    expect_ok(consim_world_reset(g_world, 5), "reset");
    expect_ok(consim_world_step(g_world, action, 2, obs, CONSIM_OBSERVATION_MAX, &n, &done), "step");
}

static void world_init(void)
{
    /* Intersection: the preset with the most paths (4 borders, 6 lanes). */
    consim_world_config_t c;
    consim_world_t *w = NULL;
    memset(&c, 0, sizeof c);
    c.scenario = CONSIM_SCENARIO_INTERSECTION;
    expect_ok(consim_world_init(g_world2_mem.bytes, sizeof g_world2_mem.bytes, &c, 3, &w), "world init");
    if (w != NULL) {
        expect_ok(consim_world_deinit(w), "world deinit");
    }
}

static void road_init(void)
{
    consim_road_t *r = NULL;
    expect_ok(consim_road_init(g_road_mem.bytes, sizeof g_road_mem.bytes, &g_road_cfg, &r), "road init");
    if (r != NULL) {
        expect_ok(consim_road_deinit(r), "road deinit");
    }
}

static void features(void)
{
    float phi[5];
    expect_ok(consim_features_sum(&g_wcfg, g_states[0], STEPS * 4, g_actions[0], STEPS * 2,
                                  g_npc[0], STEPS * 4, STEPS, 0, STEPS, phi, CONSIM_FEATURES),
              "features sum");
}

/* One synthesis with `objective` (two segments for the joint information). */
static void synthesize(uint32_t objective)
{
    consim_synthesis_config_t c;
    float psi[5], value = 0.0f;
    expect_ok(consim_synthesis_config_default(CONSIM_SCENARIO_OVERTAKING, &c), "config");
    c.horizon = SYN_H;
    c.intervals = 2;
    c.starts = 1;
    c.evaluations = 4;
    c.objective = objective;
    c.segments = 2;
    c.segment_ends[0] = SYN_H / 2;
    c.segment_ends[1] = SYN_H;
    expect_ok(consim_query_synthesize(&c, g_post, g_syn_work,
                                      sizeof g_syn_work / sizeof g_syn_work[0], g_syn_states[0],
                                      g_syn_states[1], (SYN_H + 1) * 4, g_syn_controls[0],
                                      g_syn_controls[1], SYN_H * 2, g_syn_phi[0], g_syn_phi[1],
                                      SYN_H * 5, psi, CONSIM_FEATURES, &value),
              "synthesize");
}

static void synthesis(void)
{
    synthesize(CONSIM_ACQUISITION_INFORMATION_GAIN);
}

static void synthesis_volume_removal(void)
{
    synthesize(CONSIM_ACQUISITION_VOLUME_REMOVAL);
}

static void synthesis_joint_information(void)
{
    synthesize(CONSIM_ACQUISITION_JOINT_INFORMATION);
}

#if defined(__ARM_FP)
/* One synthesis of a best-of-CH_K query (information gain), as `synthesis` with CH_K
 * trajectories. */
static void synthesis_choice(void)
{
    consim_synthesis_config_t c;
    float totals[CH_K * 5], value = 0.0f;
    expect_ok(consim_synthesis_config_default(CONSIM_SCENARIO_OVERTAKING, &c), "config");
    c.horizon = SYN_H;
    c.intervals = 2;
    c.starts = 1;
    c.evaluations = 4;
    expect_ok(consim_query_synthesize_choice(
                  &c, g_post, CH_K, g_shared.choice_work,
                  sizeof g_shared.choice_work / sizeof g_shared.choice_work[0], g_ch_states,
                  CH_K * (SYN_H + 1) * 4, g_ch_controls, CH_K * SYN_H * 2, g_ch_phi,
                  CH_K * SYN_H * 5, totals, CH_K * 5, &value),
              "synthesize choice");
}
#endif

static void learner_synthesized(void)
{
    expect_ok(consim_learner_next_query_synthesized(g_learner, g_world, 5), "learner synthesis");
}

#if defined(__ARM_FP)
/* The learner's best-of-CH_K synthesis (consim_learner_next_choice_synthesized), its
 * options in the packed post-step form, no NPC. */
static void learner_choice_synthesized(void)
{
    float value = 0.0f;
    expect_ok(consim_learner_next_choice_synthesized(
                  g_learner, g_world, 6, CH_K, g_learner_choice_work,
                  sizeof g_learner_choice_work / sizeof g_learner_choice_work[0], g_ch_states,
                  CH_K * SYN_H * 4, g_ch_controls, CH_K * SYN_H * 2, g_ch_phi, CH_K * SYN_H * 5,
                  NULL, 0, &value),
              "learner choice synthesis");
}
#endif

/* The two best of KW_K options: 7 + 6 evidence rows, the most that the learner's CAPACITY
 * rows hold (a full ranking would be 28). */
#define KW_ORDER 2
static void learner_answer_choice(void)
{
    static const uint32_t order[KW_ORDER] = {3u, 0u};
    expect_ok(consim_learner_answer_choice(g_learner, g_kw_states, sizeof g_kw_states / sizeof g_kw_states[0],
                                           g_kw_actions, sizeof g_kw_actions / sizeof g_kw_actions[0],
                                           g_kw_features, sizeof g_kw_features / sizeof g_kw_features[0],
                                           g_kw_lengths, KW_K, order, KW_ORDER),
              "learner answer choice");
}

/* A demonstration against KW_K - 1 alternatives (7 rows: the store folds the K-way answer
 * first). */
static void learner_demonstrate(void)
{
    expect_ok(consim_learner_demonstrate(g_learner, g_kw_states, sizeof g_kw_states / sizeof g_kw_states[0],
                                         g_kw_actions, sizeof g_kw_actions / sizeof g_kw_actions[0],
                                         g_kw_features, sizeof g_kw_features / sizeof g_kw_features[0],
                                         g_kw_lengths, KW_K, 2.0f),
              "learner demonstrate");
}

static void bnn_predict(void)
{
    float x[BNN_D] = {0.1f, 0.2f, 0.0f, 0.3f}, u[BNN_U] = {0.0f, 0.1f}, m[BNN_D], v[BNN_D];
    expect_ok(consim_bnn_predict(g_bnn, x, BNN_D, u, BNN_U, 4, g_rng, m, BNN_D, v, BNN_D),
              "predict");
}

static void rollout(void)
{
    /* Linear policy D -> U: (D + 1)·U parameters. */
    static float params[(BNN_D + 1) * BNN_U];
    static float means[(RO_H + 1) * BNN_D], covs[(RO_H + 1) * BNN_D * BNN_D];
    float lo[BNN_U] = {-1.0f, -1.0f}, hi[BNN_U] = {1.0f, 1.0f};
    float m0[BNN_D] = {0.0f, 0.0f, 0.0f, 1.0f};
    float c0[BNN_D * BNN_D] = {0.01f, 0, 0, 0, 0, 0.01f, 0, 0, 0, 0, 0.01f, 0, 0, 0, 0, 0.01f};
    expect_ok(consim_rollout_run(g_ro, g_bnn, params, (BNN_D + 1) * BNN_U, lo, hi, BNN_U, m0,
                                 BNN_D, c0, BNN_D * BNN_D, means, (RO_H + 1) * BNN_D, covs,
                                 (RO_H + 1) * BNN_D * BNN_D),
              "rollout run");
}

static void policy_act(void)
{
    /* The embedded policy 5-32-32-2 (thesis chapter 4): one deterministic action. */
    float x[5] = {0.25f, -0.5f, 0.125f, 1.0f, -0.25f}, u[2];
    expect_ok(consim_policy_act(g_policy, x, 5, u, 2), "policy act");
}

/* The segmented K-way question on the KW_K options (their common segmentation, the
 * selective segment; consim_learner_choice_segment). */
static void learner_choice_segment(void)
{
    static uint32_t work[CONSIM_SEGMENT_WORK_LEN(KW_T, 2)];
    uint32_t ends[KW_T], segments = 0, chosen = 0;
    float information = 0.0f;
    expect_ok(consim_learner_choice_segment(g_learner, g_kw_states, sizeof g_kw_states / sizeof g_kw_states[0],
                                            g_kw_actions, sizeof g_kw_actions / sizeof g_kw_actions[0],
                                            g_kw_features, sizeof g_kw_features / sizeof g_kw_features[0],
                                            g_kw_lengths, KW_K, work, sizeof work / sizeof work[0], ends,
                                            KW_T, &segments, &chosen, &information),
              "learner choice segment");
}

/* Option 0 as a demonstration against the most sampled alternatives
 * (CONSIM_CHOICE_MAX_OPTIONS - 1), drawn from the world's state. */
#define DS_N (CONSIM_CHOICE_MAX_OPTIONS - 1)
static void learner_demonstrate_sampled(void)
{
    static float st[DS_N * KW_T * 4], ctl[DS_N * KW_T * 2], phi[DS_N * KW_T * 5];
    expect_ok(consim_learner_demonstrate_sampled(g_learner, g_world, 9, DS_N, g_kw_states, KW_T * 4,
                                                 g_kw_actions, KW_T * 2, g_kw_features, KW_T * DIM,
                                                 KW_T, 2.0f, st, sizeof st / sizeof st[0], ctl,
                                                 sizeof ctl / sizeof ctl[0], phi,
                                                 sizeof phi / sizeof phi[0], NULL, 0),
              "learner demonstrate sampled");
}

/* A best-of-2 query and a one-pair greedy batch from the first two options (the stack
 * learner's max_candidates is 2). */
static void learner_choice_from_candidates(void)
{
    uint32_t idx[2];
    float value = 0.0f;
    expect_ok(consim_learner_choice_from_candidates(g_learner, g_kw_states, 2 * KW_T * 4, g_kw_actions,
                                                    2 * KW_T * 2, g_kw_features, 2 * KW_T * DIM,
                                                    g_kw_lengths, 2, CONSIM_CHOICE_BEST_OF, idx, 2,
                                                    &value),
              "learner choice from candidates");
}

static void learner_batch_from_candidates(void)
{
    uint32_t first[1], second[1];
    float value = 0.0f;
    expect_ok(consim_learner_batch_from_candidates(g_learner, g_kw_states, 2 * KW_T * 4, g_kw_actions,
                                                   2 * KW_T * 2, g_kw_features, 2 * KW_T * DIM,
                                                   g_kw_lengths, 2, CONSIM_BATCH_GREEDY, first,
                                                   second, 1, &value),
              "learner batch from candidates");
}

/* The batch of pair queries by the DPP (pool 64, gamma 1, automatic bandwidth) from the
 * first two options: the DPP's pool and the batch's joint information. */
static void learner_batch_dpp(void)
{
    uint32_t first[1], second[1];
    float value = 0.0f;
    expect_ok(consim_learner_batch_from_candidates(g_learner, g_kw_states, 2 * KW_T * 4, g_kw_actions,
                                                   2 * KW_T * 2, g_kw_features, 2 * KW_T * DIM,
                                                   g_kw_lengths, 2, CONSIM_BATCH_DPP, first,
                                                   second, 1, &value),
              "learner batch dpp");
}

/* A pair query from the first two options (opens the query: segmentation, best segment). */
static void learner_next_query_from_candidates(void)
{
    uint32_t a = 0, b = 0;
    expect_ok(consim_learner_next_query_from_candidates(g_learner, g_kw_states, 2 * KW_T * 4,
                                                        g_kw_actions, 2 * KW_T * 2, g_kw_features,
                                                        2 * KW_T * DIM, g_kw_lengths, 2, &a, &b),
              "learner next query from candidates");
}

/* The learner's read-outs of the open query and of its posterior, then "can't tell". */
static void learner_read(void)
{
    static float st[KW_T * 4], ac[KW_T * 2], ft[KW_T * DIM], npc[KW_T * 4];
    consim_learner_query_t q;
    uint32_t ends[KW_T], start = 0, end = 0, skipped = 0;
    float psi[DIM], mean[DIM], cov[DIM * DIM], w[DIM] = {0.5f, -0.5f, 0.5f, -0.25f, 0.25f};
    float m = 0.0f, alignment = 0.0f, info = 0.0f;
    size_t n = 0, k = 0;
    expect_ok(consim_learner_query(g_learner, &q), "query");
    expect_ok(consim_learner_question(g_learner, 0, &start, &end, psi, DIM), "question");
    expect_ok(consim_learner_segment_ends(g_learner, ends, KW_T, &k), "segment ends");
    expect_ok(consim_learner_trajectory(g_learner, 0, st, KW_T * 4, ac, KW_T * 2, ft, KW_T * DIM, &n),
              "trajectory");
    expect_ok(consim_learner_npc(g_learner, npc, KW_T * 4, &n), "npc");
    expect_ok(consim_learner_mean(g_learner, mean, DIM), "mean");
    expect_ok(consim_learner_covariance(g_learner, cov, DIM * DIM), "covariance");
    expect_ok(consim_learner_goodness(g_learner, w, DIM, &m, &alignment), "goodness");
    expect_ok(consim_learner_information(g_learner, &info), "information");
    expect_ok(consim_learner_skip(g_learner, &skipped), "skip");
}

/* The posterior's batch of 3 pairs of the 4 candidates of g_feats (all 6 pairs scored):
 * greedy joint information, then the DPP (pool 64, gamma 1, automatic bandwidth). */
static void posterior_batch_pairs(void)
{
    uint32_t first[3], second[3];
    float value = 0.0f;
    expect_ok(consim_posterior_batch_pairs(g_post, g_feats, 4 * DIM, 4, 6, first, second, 3, &value),
              "batch pairs");
}

static void posterior_dpp_pairs(void)
{
    uint32_t first[3], second[3];
    float value = 0.0f;
    expect_ok(consim_posterior_dpp_pairs(g_post, g_feats, 4 * DIM, 4, 6, 64, 1.0f, 0.0f, first,
                                         second, 3, &value),
              "dpp pairs");
}

/* Best-of-3 of the 4 candidates, chosen greedily. */
static void posterior_greedy_choice(void)
{
    uint32_t idx[3];
    float value = 0.0f;
    expect_ok(consim_posterior_greedy_choice(g_post, g_feats, 4 * DIM, 4, CONSIM_CHOICE_BEST_OF, idx,
                                             3, &value),
              "greedy choice");
}

/* The joint-information acquisition of one query (its 2 KiB of arrays). */
static void posterior_acquisition(void)
{
    float v = 0.0f;
    expect_ok(consim_posterior_acquisition(g_post, CONSIM_ACQUISITION_JOINT_INFORMATION, g_psis, DIM,
                                           &v),
              "acquisition");
}

static void posterior_joint_information(void)
{
    float v = 0.0f;
    expect_ok(consim_posterior_joint_information(g_post, g_psis, 3 * DIM, 3, &v), "joint information");
}

static void posterior_greedy_segments(void)
{
    uint32_t idx[2];
    float v = 0.0f;
    expect_ok(consim_posterior_greedy_segments(g_post, g_psis, 3 * DIM, 3, idx, 2, &v),
              "greedy segments");
}

/* The other information measures: per segment, of a best-of-3 query, the gradient of the
 * information gain, and the predictive probability of an answer. */
static void posterior_information(void)
{
    float out[3], grad[DIM], v = 0.0f;
    expect_ok(consim_posterior_segment_information(g_post, g_psis, 3 * DIM, 3, out, 3),
              "segment information");
    expect_ok(consim_posterior_choice_information(g_post, g_feats, 3 * DIM, 3, CONSIM_CHOICE_BEST_OF,
                                                  &v),
              "choice information");
    expect_ok(consim_posterior_information_gain_gradient(g_post, g_psis, DIM, grad, DIM, &v),
              "information gain gradient");
    expect_ok(consim_posterior_predictive(g_post, g_psis, DIM, CONSIM_ANSWER_PREFER_A, &v), "predictive");
}

/* Evidence of every other kind: 3 pair answers, a ranking of 3 (3 rows) and a demonstration
 * against 3 alternatives (3 rows; the posterior holds CAPACITY rows). */
static void posterior_evidence(void)
{
    static const int32_t answers[3] = {CONSIM_ANSWER_PREFER_A, CONSIM_ANSWER_PREFER_B,
                                       CONSIM_ANSWER_PREFER_A};
    static const uint32_t order[3] = {2u, 0u, 1u};
    expect_ok(consim_posterior_add_answers(g_post, g_psis, 3 * DIM, answers, 3), "answers");
    expect_ok(consim_posterior_add_choice(g_post, g_feats, 3 * DIM, 3, order, 3), "choice");
    expect_ok(consim_posterior_add_demonstration(g_post, g_feats, DIM, g_feats + DIM, 3 * DIM, 2.0f),
              "demonstration");
}

/* The posterior's read-outs. */
static void posterior_read(void)
{
    static float samples[SAMPLES * DIM], weights[SAMPLES];
    float mean[DIM], cov[DIM * DIM], w[DIM] = {0.5f, -0.5f, 0.5f, -0.25f, 0.25f};
    float ess = 0.0f, g = 0.0f, a = 0.0f;
    size_t evidence = 0;
    expect_ok(consim_posterior_mean(g_post, 1, mean, DIM), "mean");
    expect_ok(consim_posterior_covariance(g_post, cov, DIM * DIM), "covariance");
    expect_ok(consim_posterior_stats(g_post, &ess, &evidence), "stats");
    expect_ok(consim_posterior_goodness(g_post, w, DIM, &g, &a), "goodness");
    expect_ok(consim_posterior_samples(g_post, samples, SAMPLES * DIM), "samples");
    expect_ok(consim_posterior_weights(g_post, weights, SAMPLES), "weights");
}

/* The per-step features of the 24-step trajectory and of its first step. */
static void features_per_step(void)
{
    static float phi[STEPS * 5];
    float one[5];
    expect_ok(consim_features_per_step(&g_wcfg, g_states[0], STEPS * 4, g_actions[0], STEPS * 2,
                                       g_npc[0], STEPS * 4, STEPS, phi, STEPS * 5),
              "features per step");
    expect_ok(consim_features_step(&g_wcfg, g_states[0], 4, g_actions[0], 2, g_npc[0], 4, one, 5),
              "features step");
}

static void road_prepare(void)
{
    expect_ok(consim_road_init(g_road_mem.bytes, sizeof g_road_mem.bytes, &g_road_cfg, &g_road),
              "road init");
}

/* The features on the road of every lane and border (road_prepare). */
static void road_features(void)
{
    static float phi[STEPS * 5];
    float one[5];
    expect_ok(consim_road_features_per_step(g_road, g_states[0], STEPS * 4, g_actions[0], STEPS * 2,
                                            g_npc[0], STEPS * 4, STEPS, phi, STEPS * 5),
              "road features per step");
    expect_ok(consim_road_features_sum(g_road, g_states[0], STEPS * 4, g_actions[0], STEPS * 2,
                                       g_npc[0], STEPS * 4, STEPS, 0, STEPS, one, 5),
              "road features sum");
    expect_ok(consim_road_features_step(g_road, g_states[0], 4, g_actions[0], 2, g_npc[0], 4, one, 5),
              "road features step");
}

/* The world's read-outs, an expert's episode and a rollout of the actions it took. */
static void world_read(void)
{
    float obs[CONSIM_OBSERVATION_MAX], ego[4], npc[4];
    size_t n = 0;
    uint32_t t = 0, collided = 0, completed = 0;
    expect_ok(consim_world_reset(g_world, 5), "reset");
    expect_ok(consim_world_observation(g_world, obs, CONSIM_OBSERVATION_MAX, &n), "observation");
    expect_ok(consim_world_state(g_world, ego, 4, npc, 4), "state");
    expect_ok(consim_world_status(g_world, &t, &collided, &completed), "status");
}

static void world_run_expert(void)
{
    static float st[STEPS * 4], ac[STEPS * 2], npc[STEPS * 4];
    consim_expert_config_t ex;
    size_t n = 0;
    expect_ok(consim_expert_default_config(CONSIM_SCENARIO_OVERTAKING, &ex), "expert config");
    expect_ok(consim_world_reset(g_world, 3), "reset");
    expect_ok(consim_world_run_expert(g_world, &ex, 7, st, STEPS * 4, ac, STEPS * 2, npc, STEPS * 4, &n),
              "run expert");
}

static void world_rollout(void)
{
    static float st[STEPS * 4], npc[STEPS * 4];
    size_t n = 0;
    expect_ok(consim_world_reset(g_world, 3), "reset");
    expect_ok(consim_world_rollout(g_world, g_actions[0], STEPS * 2, STEPS, st, STEPS * 4, npc,
                                   STEPS * 4, &n),
              "rollout");
}

/* A simulated user (its memory in static storage) answering a query three ways. */
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_USER_FOOTPRINT];
} g_user_mem;
static void user(void)
{
    consim_user_config_t c;
    consim_user_t *u = NULL;
    const float w[DIM] = {0.5f, -0.5f, 0.5f, -0.25f, 0.25f};
    int32_t answer = 0;
    memset(&c, 0, sizeof c);
    c.beta = 1.0f;
    c.myopic_gamma = 1.0f;
    expect_ok(consim_user_init(g_user_mem.bytes, sizeof g_user_mem.bytes, &c, w, DIM, 3, &u), "user init");
    if (u == NULL) {
        return;
    }
    expect_ok(consim_user_answer(u, g_psis, DIM, &answer), "answer");
    expect_ok(consim_user_respond(u, g_feats, DIM, g_feats + DIM, DIM, &answer), "respond");
    expect_ok(consim_user_answer_steps(u, g_kw_features, g_kw_features + KW_T * DIM, KW_T * DIM, &answer),
              "answer steps");
    expect_ok(consim_user_deinit(u), "user deinit");
}

/* Segment totals, a pair's segment queries and the invalid-segment count of a cut into two. */
static void segment_helpers(void)
{
    static const uint32_t ends[2] = {STEPS / 2, STEPS};
    static float phi_a[STEPS * 5], phi_b[STEPS * 5];
    float out[2 * 5];
    size_t count = 0;
    consim_segment_config_t c;
    memset(&c, 0, sizeof c);
    c.epsilon[CONSIM_ATTRIBUTE_SPEED] = 1.0f;
    c.epsilon[CONSIM_ATTRIBUTE_HEADING] = 0.03f;
    c.epsilon[CONSIM_ATTRIBUTE_CURVATURE] = -1.0f;
    c.curvature_min_speed = CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED;
    c.min_length = 2;
    c.max_segments = 4;
    expect_ok(consim_segment_features(ends, 2, phi_a, STEPS, 5, out, 2 * 5), "segment features");
    expect_ok(consim_segment_psi(ends, 2, phi_a, phi_b, STEPS, 5, out, 2 * 5), "segment psi");
    expect_ok(consim_segment_count_invalid(g_states[0], STEPS, 0.1f, &c, ends, 2, &count),
              "count invalid");
}

/* The policy saved to a buffer and loaded back. */
static void policy_save_load(void)
{
    static uint8_t buf[CONSIM_POLICY_FOOTPRINT(5, 2, 32, 2)];
    size_t n = 0;
    expect_ok(consim_policy_save(g_policy, buf, sizeof buf, &n), "policy save");
    expect_ok(consim_policy_load(g_policy, buf, n), "policy load");
}

/* Two demonstrations of the overtaking expert over the world's horizon (thesis section 4.5;
 * the world is not changed), then their expert distribution (eq. 4.7) and the KL divergence of
 * the imitation cost (eq. 4.9) between two of its steps. */
static float g_demo[2 * (STEPS + 1) * CONSIM_OBSERVATION_MAX];
static size_t g_demo_dim;
static void imitation_demonstrate(void)
{
    float obs[CONSIM_OBSERVATION_MAX];
    consim_expert_config_t ex;
    uint32_t early = 0;
    expect_ok(consim_world_observation(g_world, obs, CONSIM_OBSERVATION_MAX, &g_demo_dim), "observation");
    expect_ok(consim_expert_default_config(CONSIM_SCENARIO_OVERTAKING, &ex), "expert config");
    expect_ok(consim_imitation_demonstrate(g_world, &ex, 2, 3, g_demo, 2 * (STEPS + 1) * g_demo_dim,
                                           &early),
              "demonstrate");
}

static void imitation_statistics(void)
{
    static float means[(STEPS + 1) * CONSIM_OBSERVATION_MAX];
    static float covs[(STEPS + 1) * CONSIM_OBSERVATION_MAX * CONSIM_OBSERVATION_MAX];
    float kl = 0.0f, gm[CONSIM_OBSERVATION_MAX], gc[CONSIM_OBSERVATION_MAX * CONSIM_OBSERVATION_MAX];
    size_t d = g_demo_dim;
    expect_ok(consim_expert_stats_compute(g_demo, 2 * (STEPS + 1) * d, 2, STEPS + 1, (uint32_t)d, 1e-3f,
                                          means, (STEPS + 1) * d, covs, (STEPS + 1) * d * d),
              "expert stats");
    expect_ok(consim_imitation_kl(means, covs, means + d, covs + d * d, (uint32_t)d, &kl, gm, d, gc,
                                  d * d),
              "kl");
}

/* The imitation loop (thesis Algorithm 3) and the policy's optimisation on a learned reward,
 * tiny: overtaking cut to IM_H steps, a model 5-16-16-5 of IM_CAP transitions, 8 particles,
 * a policy 5-8-8-2; one iteration of each stage (im_prepare builds the objects). */
#define IM_H 4
#define IM_D 5
#define IM_CAP 64
#define IM_WORK 16384
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_BNN_FOOTPRINT(IM_D, 2, 16, 2, IM_CAP, 8, 8)];
} g_im_bnn_mem;
static union {
    uint64_t align;
    unsigned char bytes[32768];
} g_im_ro_mem;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POLICY_FOOTPRINT(IM_D, 2, 8, 2)];
} g_im_pol_mem;
static float g_im_work[IM_WORK];
static float g_im_demos[2 * (IM_H + 1) * IM_D];
static float g_im_means[(IM_H + 1) * IM_D], g_im_covs[(IM_H + 1) * IM_D * IM_D];
static consim_world_t *g_im_world;
static consim_bnn_t *g_im_bnn;
static consim_rollout_t *g_im_ro;
static consim_policy_t *g_im_pol;
static consim_imitation_config_t g_im_cfg;

static void im_prepare(void)
{
    consim_world_config_t wc;
    consim_expert_config_t ex;
    consim_bnn_config_t bc;
    consim_rollout_config_t rc;
    consim_policy_config_t pc;
    size_t bytes = 0, floats = 0;
    uint32_t early = 0;
    memset(&wc, 0, sizeof wc);
    wc.scenario = CONSIM_SCENARIO_OVERTAKING;
    wc.horizon = IM_H;
    expect_ok(consim_world_init(g_world2_mem.bytes, sizeof g_world2_mem.bytes, &wc, 1, &g_im_world),
              "world init");
    expect_ok(consim_expert_default_config(CONSIM_SCENARIO_OVERTAKING, &ex), "expert config");
    ex.accel_noise = 0.3f;
    expect_ok(consim_imitation_demonstrate(g_im_world, &ex, 2, 100, g_im_demos,
                                           sizeof g_im_demos / sizeof g_im_demos[0], &early),
              "demonstrate");
    expect_ok(consim_expert_stats_compute(g_im_demos, sizeof g_im_demos / sizeof g_im_demos[0], 2,
                                          IM_H + 1, IM_D, 1e-3f, g_im_means,
                                          sizeof g_im_means / sizeof g_im_means[0], g_im_covs,
                                          sizeof g_im_covs / sizeof g_im_covs[0]),
              "expert stats");
    expect_ok(consim_bnn_config_default(IM_D, 2, 16, 2, IM_CAP, &bc), "bnn config");
    bc.batch = 8;
    bc.max_samples = 8;
    bc.seed = 3;
    memset(&rc, 0, sizeof rc);
    rc.particles = 8;
    rc.horizon = IM_H;
    rc.policy_depth = 2;
    rc.policy_hidden[0] = rc.policy_hidden[1] = rc.policy_hidden[2] = rc.policy_hidden[3] = 8;
    rc.jitter = 1e-6f;
    rc.jitter_tries = 6;
    rc.seed = 4;
    expect_ok(consim_bnn_init(g_im_bnn_mem.bytes, sizeof g_im_bnn_mem.bytes, &bc, &g_im_bnn), "bnn init");
    expect_ok(consim_rollout_footprint(&bc, &rc, &bytes), "rollout footprint");
    if (bytes > sizeof g_im_ro_mem.bytes) {
        printf("FAIL %s: rollout needs %lu bytes\n", g_group, (unsigned long)bytes);
        g_failures++;
        return;
    }
    expect_ok(consim_rollout_init(g_im_ro_mem.bytes, sizeof g_im_ro_mem.bytes, &bc, &rc, &g_im_ro),
              "rollout init");
    expect_ok(consim_policy_config_default(IM_D, 2, 8, 2, &pc), "policy config");
    expect_ok(consim_policy_init(g_im_pol_mem.bytes, sizeof g_im_pol_mem.bytes, &pc, &g_im_pol),
              "policy init");
    expect_ok(consim_imitation_config_default(1, &g_im_cfg), "imitation config");
    g_im_cfg.random_episodes = 1;
    g_im_cfg.train_steps = 2;
    g_im_cfg.policy_iterations = 1;
    g_im_cfg.eval_episodes = 2;
    g_im_cfg.tape_segment = 2;
    g_im_cfg.seed = 9;
    expect_ok(consim_imitation_work_floats(g_im_ro, g_im_pol, &g_im_cfg, &floats), "work floats");
    if (floats > IM_WORK) {
        printf("FAIL %s: imitation needs %lu floats\n", g_group, (unsigned long)floats);
        g_failures++;
    }
    expect_ok(consim_imitation_optimise_reward_work_floats(g_im_ro, g_im_pol, &g_im_cfg, &floats),
              "optimise work floats");
    if (floats > IM_WORK) {
        printf("FAIL %s: the reward optimisation needs %lu floats\n", g_group, (unsigned long)floats);
        g_failures++;
    }
}

static void imitation_learn(void)
{
    consim_imitation_report_t rep[2];
    expect_ok(consim_imitation_learn(g_im_world, g_im_bnn, g_im_ro, g_im_pol, g_im_means,
                                     sizeof g_im_means / sizeof g_im_means[0], g_im_covs,
                                     sizeof g_im_covs / sizeof g_im_covs[0], &g_im_cfg, g_im_work,
                                     IM_WORK, rep, 2),
              "imitation learn");
}

static void imitation_optimise_reward(void)
{
    static const float w[5] = {-1.0f, -0.5f, 0.2f, -0.3f, -2.0f};
    float npc[(IM_H + 1) * 4], m0[IM_D], c0[IM_D * IM_D], cost = 0.0f;
    size_t i;
    for (i = 0; i < IM_H + 1; i++) {
        npc[i * 4] = 30.0f + 1.0f * (float)i;
        npc[i * 4 + 1] = 0.0f;
        npc[i * 4 + 2] = 0.0f;
        npc[i * 4 + 3] = 10.0f;
    }
    memset(c0, 0, sizeof c0);
    for (i = 0; i < IM_D; i++) {
        m0[i] = g_im_means[i];
        c0[i * IM_D + i] = 0.01f;
    }
    expect_ok(consim_imitation_optimise_reward(g_im_world, g_im_bnn, g_im_ro, g_im_pol, w, 5, npc,
                                               (IM_H + 1) * 4, m0, IM_D, c0, IM_D * IM_D,
                                               CONSIM_TERMINATION_COLLISION, &g_im_cfg, g_im_work,
                                               IM_WORK, NULL, 0, &cost),
              "imitation optimise reward");
}

/* One case: its group, an optional preparation (not measured) and the measured call. */
static const struct {
    const char *group;
    void (*prepare)(void);
    void (*run)(void);
} CASES[] = {
    {"posterior_update", NULL, posterior_update},
    {"segmentation", NULL, segmentation},
    {"segmentation_thesis_rule", NULL, segmentation_thesis_rule},
    {"best_segment", NULL, best_segment},
    {"best_pair", NULL, best_pair},
    {"world_step", NULL, world_step},
    {"world_init", NULL, world_init},
    {"road_init", NULL, road_init},
    {"features", NULL, features},
    {"synthesis", NULL, synthesis},
    {"synthesis_volume_removal", NULL, synthesis_volume_removal},
    {"synthesis_joint_information", NULL, synthesis_joint_information},
    {"bnn_predict", NULL, bnn_predict},
    {"rollout", NULL, rollout},
    {"policy_act", NULL, policy_act},
#if defined(__ARM_FP)
    /* M4F only: with every other group the M3 board's 256 KiB of flash cannot also hold the
     * K-way synthesis (+29 KB: its L-BFGS over 164 variables and the best-of-K gradient).
     * Its workspace overlays the model and the rollout (not used after their cases). */
    {"synthesis_choice", NULL, synthesis_choice},
#endif
    /* Last (with the K-way calls on the same learner): its memory overlays the synthesis
     * workspace, the model and the rollout. */
    {"learner_synthesized", learner_prepare, learner_synthesized},
#if defined(__ARM_FP)
    /* M4F only, as synthesis_choice (the same K-way search). */
    {"learner_choice_synthesized", NULL, learner_choice_synthesized},
#endif
    {"learner_answer_choice", k_way_prepare, learner_answer_choice},
    {"learner_demonstrate", NULL, learner_demonstrate},
    {"learner_choice_segment", NULL, learner_choice_segment},
    {"learner_demonstrate_sampled", NULL, learner_demonstrate_sampled},
    {"learner_choice_from_candidates", NULL, learner_choice_from_candidates},
    {"learner_batch_from_candidates", NULL, learner_batch_from_candidates},
    {"learner_batch_dpp", NULL, learner_batch_dpp},
    {"learner_next_query_from_candidates", NULL, learner_next_query_from_candidates},
    {"learner_read", NULL, learner_read},
    {"posterior_batch_pairs", NULL, posterior_batch_pairs},
    {"posterior_dpp_pairs", NULL, posterior_dpp_pairs},
    {"posterior_greedy_choice", NULL, posterior_greedy_choice},
    {"posterior_acquisition", NULL, posterior_acquisition},
    {"posterior_joint_information", NULL, posterior_joint_information},
    {"posterior_greedy_segments", NULL, posterior_greedy_segments},
    {"posterior_information", NULL, posterior_information},
    {"posterior_evidence", NULL, posterior_evidence},
    {"posterior_read", NULL, posterior_read},
    {"features_per_step", NULL, features_per_step},
    {"road_features", road_prepare, road_features},
    {"world_read", NULL, world_read},
    {"world_run_expert", NULL, world_run_expert},
    {"world_rollout", NULL, world_rollout},
    {"user", NULL, user},
    {"segment_helpers", NULL, segment_helpers},
    {"policy_save_load", NULL, policy_save_load},
    {"imitation_demonstrate", NULL, imitation_demonstrate},
    {"imitation_statistics", NULL, imitation_statistics},
    {"imitation_learn", im_prepare, imitation_learn},
    {"imitation_optimise_reward", NULL, imitation_optimise_reward},
};

int main(void)
{
    size_t i;
    unsigned long used[sizeof CASES / sizeof CASES[0]], instr[sizeof CASES / sizeof CASES[0]];
    setup();
    for (i = 0; i < sizeof CASES / sizeof CASES[0]; i++) {
        g_group = CASES[i].group;
        if (CASES[i].prepare != NULL) {
            CASES[i].prepare();
        }
        bits_stack_paint();
        bits_icount_start();
        CASES[i].run();
        instr[i] = bits_icount_stop();
        used[i] = bits_stack_used();
    }
    for (i = 0; i < sizeof CASES / sizeof CASES[0]; i++) {
        printf("# stack %s %lu\n", CASES[i].group, used[i]);
        printf("# instr %s %lu\n", CASES[i].group, instr[i]);
    }
    printf("# stack-table: %d failures\n", g_failures);
    return g_failures == 0 ? 0 : 1;
}
