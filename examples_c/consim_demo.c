/* consim_demo: the thesis' preference-learning experiment (chapter 6) through the C API.
 *
 * A simulated noisy-rational user (beta = 1) with hidden reward weights W_TRUE answers
 * queries; three learners run side by side, each with its own particle posterior:
 *   (a) whole:     one preference over the whole trajectories of the query pair;
 *   (b) every:     the pair is segmented (thesis section 5.2) and the user answers every
 *                  segment; one multiple-evidence update with K answers (eq. 5.12);
 *   (c) selective: only the most informative segment is asked (section 5.10), one answer;
 *                  with synthesised queries and information gain its pair is synthesised
 *                  for segment answers: the joint information (eq. 5.12) of SELECTIVE_CUTS
 *                  equal frozen segments (CONSIM_SYNTHESIS_JOINT_INFORMATION).
 * --user-gamma G < 1 makes the user the B-Pref myopic teacher: it judges per-step features
 * with discount G (consim_user_answer_steps), so early steps of a long trajectory count less
 * (the temporal credit-assignment problem of thesis section 5.5).
 * Queries (--queries): `candidates` (the default of the no-argument run) — per iteration N
 * trajectories of the scenario's expert with random styles, noise seeds and steering weaves,
 * all from the same start, and the pair with the largest acquisition (information gain or
 * volume removal) over all pairs; `synth` (what scripts/run.sh uses, as the thesis does) —
 * the pair synthesised per method by multi-start L-BFGS (consim_query_synthesize, thesis
 * section 5.4) from the start of a fresh world seed.
 * Per iteration it prints m (goodness, eq. 6.1) and the alignment cos(E[w], w_true) of each
 * method, then the queries and answers each needed to reach m >= 0.9.
 *
 * The loop is the same, operation by operation and stream by stream, as the Rust runner
 * core/examples/experiment/active.rs; `--bits` prints the curves as hex float bits, which
 * tests/tests/experiment_c_equals_rust.rs compares with the Rust output.
 *
 * Usage: consim_demo [--scenario NAME] [--iterations N] [--seed S] [--samples M]
 *          [--candidates N] [--queries candidates|synth] [--acquisition ig|vr]
 *          [--segmentation joint|thesis] [--user-gamma G] [--csv FILE] [--bits]
 * Without arguments it makes a short smoke run (overtaking, candidate set, 6 iterations,
 * 64 samples, 6 candidates: seconds even under valgrind, which the Makefile's checks run);
 * scripts/run.sh passes the full configuration (synthesised queries, 40 iterations).
 * Exit status 0 on success, 2 on bad input or a library error (nothing is left at --csv). */
#include "consim.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DIM CONSIM_FEATURES
#define MAX_STEPS 512
#define MAX_SEG 256
#define MIN_LENGTH 10u
#define MAX_SEGMENTS 8u
#define CAPACITY 1024u
#define CAND_STREAM 40u
#define DT 0.1f
#define N_METHODS 3
#define SYNTH_HORIZON 148u
#define SELECTIVE_CUTS 3u

static const float W_TRUE[DIM] = {-0.4f, 0.6f, -0.65f, 0.15f, -0.15f};
static const char *SCENARIOS[] = {"overtaking", "four_lanes", "merge", "intersection", "roundabout"};
static const char *METHODS[N_METHODS] = {"whole", "every", "selective"};

typedef struct {
    float states[MAX_STEPS * 4], actions[MAX_STEPS * 2], npc[MAX_STEPS * 4];
    float phi_steps[MAX_STEPS * DIM], phi_sum[DIM];
    size_t n;
} traj_t;

typedef struct {
    uint32_t scenario, acquisition, mode;
    long iterations, samples, candidates;
    uint64_t seed;
    int bits, synth;
    float user_gamma;
    const char *csv;
} options_t;

typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_WORLD_FOOTPRINT];
} world_mem_t;
typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_USER_FOOTPRINT];
} user_mem_t;
typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT];
} rng_mem_t;

static world_mem_t world_mem;
static user_mem_t user_mem[N_METHODS];
static rng_mem_t rng_mem;
static uint32_t work[CONSIM_SEGMENT_WORK_LEN(MAX_STEPS, MIN_LENGTH)];
static float raw[MAX_SEG * DIM], psis[MAX_SEG * DIM];
static uint32_t ends[MAX_SEG];
static traj_t syn_pair[2];

/* Reports a failed library call and returns 0. */
static int ok(consim_status_t s, const char *what) {
    if (s != CONSIM_STATUS_OK) {
        fprintf(stderr, "consim_demo: %s failed: %s\n", what, consim_status_str(s));
        return 0;
    }
    return 1;
}
#define TRY(expr) \
    do { if (!ok((expr), #expr)) goto fail; } while (0)

static int parse_count(const char *flag, const char *v, long min, long *out) {
    char *end = NULL;
    long n;
    if (v == NULL) {
        fprintf(stderr, "consim_demo: %s needs a value\n", flag);
        return 0;
    }
    n = strtol(v, &end, 10);
    if (end == v || *end != '\0') {
        fprintf(stderr, "consim_demo: %s: not an integer: '%s'\n", flag, v);
        return 0;
    }
    if (n < min || n > 100000) {
        fprintf(stderr, "consim_demo: %s: must be in [%ld, 100000], got %ld\n", flag, min, n);
        return 0;
    }
    *out = n;
    return 1;
}

static const char USAGE[] =
    "usage: consim_demo [--scenario NAME] [--iterations N] [--seed S] [--samples M]\n"
    "                   [--candidates N] [--queries candidates|synth] [--acquisition ig|vr]\n"
    "                   [--segmentation joint|thesis] [--user-gamma G] [--csv FILE] [--bits]\n"
    "  --scenario      overtaking (default), four_lanes, merge, intersection, roundabout\n"
    "  --iterations    queries per method\n"
    "  --seed          seed of the user, posteriors and queries\n"
    "  --samples       posterior particles M\n"
    "  --candidates    candidate trajectories per query (with --queries candidates)\n"
    "  --queries       candidates: best pair of expert trajectories; synth: L-BFGS synthesis\n"
    "  --acquisition   ig: information gain (default); vr: volume removal\n"
    "  --segmentation  joint: common segments valid on both (default); thesis: thesis rule\n"
"  --user-gamma G  user's myopic discount per step, in (0, 1]; 1 (default): judges summed features\n"
    "  --csv FILE      also write every curve to FILE (written whole, or not at all)\n"
    "  --bits          machine-readable output (IEEE bit patterns), for the C = Rust test\n";

static int parse(int argc, char **argv, options_t *o) {
    int i;
    o->scenario = CONSIM_SCENARIO_OVERTAKING;
    o->acquisition = CONSIM_ACQUISITION_INFORMATION_GAIN;
    o->mode = CONSIM_SEGMENT_MODE_JOINT;
    o->iterations = 6;
    o->samples = 64;
    o->candidates = 6;
    o->seed = 0;
    o->bits = 0;
    o->synth = 0;
    o->user_gamma = 1.0f;
    o->csv = NULL;
    for (i = 1; i < argc; i++) {
        const char *f = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        long n = 0;
        if (strcmp(f, "--help") == 0 || strcmp(f, "-h") == 0) {
            fputs(USAGE, stdout);
            exit(0);
        }
        if (strcmp(f, "--bits") == 0) {
            o->bits = 1;
            continue;
        }
        i++;
        if (strcmp(f, "--scenario") == 0) {
            uint32_t k;
            for (k = 0; k < 5; k++) {
                if (v != NULL && strcmp(v, SCENARIOS[k]) == 0) break;
            }
            if (k == 5) {
                fprintf(stderr,
                        "consim_demo: unknown scenario '%s' (overtaking, four_lanes, merge, "
                        "intersection, roundabout)\n", v ? v : "");
                return 0;
            }
            o->scenario = k;
        } else if (strcmp(f, "--iterations") == 0) {
            if (!parse_count(f, v, 1, &o->iterations)) return 0;
        } else if (strcmp(f, "--samples") == 0) {
            if (!parse_count(f, v, 2, &o->samples)) return 0;
        } else if (strcmp(f, "--candidates") == 0) {
            if (!parse_count(f, v, 2, &o->candidates)) return 0;
            if (o->candidates > 64) {
                fprintf(stderr, "consim_demo: --candidates: at most 64\n");
                return 0;
            }
        } else if (strcmp(f, "--seed") == 0) {
            if (!parse_count(f, v, 0, &n)) return 0;
            o->seed = (uint64_t)n;
        } else if (strcmp(f, "--queries") == 0) {
            if (v != NULL && strcmp(v, "candidates") == 0) {
                o->synth = 0;
                continue;
            }
            if (v != NULL && strcmp(v, "synth") == 0) {
                o->synth = 1;
                continue;
            }
            fprintf(stderr, "consim_demo: unknown query source '%s' (candidates, synth)\n", v ? v : "");
            return 0;
        } else if (strcmp(f, "--acquisition") == 0) {
            if (v != NULL && strcmp(v, "ig") == 0) o->acquisition = CONSIM_ACQUISITION_INFORMATION_GAIN;
            else if (v != NULL && strcmp(v, "vr") == 0) o->acquisition = CONSIM_ACQUISITION_VOLUME_REMOVAL;
            else {
                fprintf(stderr, "consim_demo: unknown acquisition '%s' (ig, vr)\n", v ? v : "");
                return 0;
            }
        } else if (strcmp(f, "--segmentation") == 0) {
            if (v != NULL && strcmp(v, "joint") == 0) o->mode = CONSIM_SEGMENT_MODE_JOINT;
            else if (v != NULL && strcmp(v, "thesis") == 0) o->mode = CONSIM_SEGMENT_MODE_THESIS_RULE;
            else {
                fprintf(stderr, "consim_demo: unknown segmentation '%s' (joint, thesis)\n", v ? v : "");
                return 0;
            }
        } else if (strcmp(f, "--user-gamma") == 0) {
            char *end = NULL;
            float g = v != NULL ? strtof(v, &end) : 0.0f;
            if (v == NULL || end == v || *end != '\0' || !(g > 0.0f && g <= 1.0f)) {
                fprintf(stderr, "consim_demo: --user-gamma: must be a number in (0, 1], got '%s'\n", v ? v : "");
                return 0;
            }
            o->user_gamma = g;
        } else if (strcmp(f, "--csv") == 0) {
            if (v == NULL) {
                fprintf(stderr, "consim_demo: --csv needs a file name\n");
                return 0;
            }
            o->csv = v;
        } else {
            fprintf(stderr, "consim_demo: unknown argument '%s'\n%s", f, USAGE);
            return 0;
        }
    }
    return 1;
}

/* Expert style of one candidate from uniforms u[0..6] (as style_of in active.rs). */
static void style_of(const consim_expert_config_t *base, const float *u, consim_expert_config_t *s) {
    *s = *base;
    s->target_speed = s->target_speed * (0.6f + 0.6f * u[0]);
    s->time_headway = 0.4f + 2.0f * u[1];
    s->lane_change_distance = 8.0f + 40.0f * u[2];
    s->return_gap = 4.0f + 20.0f * u[3];
    s->accel_noise = 1.0f * u[4];
    s->time_margin = 0.5f + 2.5f * u[5];
    s->merge_gap = 8.0f + 16.0f * u[5];
}

/* Draws the iteration's candidate set (as `candidates` in active.rs). */
static int candidates(const consim_world_config_t *wc, consim_world_t *w, consim_rng_t *rng,
                      const consim_expert_config_t *base, traj_t *c, long n_cand) {
    uint32_t ws = 0, es = 0;
    long i;
    TRY(consim_rng_next_u32(rng, &ws));
    for (i = 0; i < n_cand; i++) {
        float u[9];
        consim_expert_config_t st;
        traj_t *t = &c[i];
        size_t n = 0;
        TRY(consim_rng_fill_uniform(rng, u, 9));
        TRY(consim_rng_next_u32(rng, &es));
        style_of(base, u, &st);
        TRY(consim_world_reset(w, ws));
        TRY(consim_world_run_expert(w, &st, es, t->states, MAX_STEPS * 4, t->actions, MAX_STEPS * 2,
                                    t->npc, MAX_STEPS * 4, &n));
        if (u[6] >= 0.3f && 0.01f * u[7] > 0.0f) { /* weave: square-wave steering offset (weave_of, perturb) */
            float amp = 0.01f * u[7];
            size_t period = 10u + (size_t)(30.0f * u[8]), s, n2 = 0;
            for (s = 0; s < n; s++) {
                t->actions[2 * s] += ((s + period / 2) / period) % 2 == 0 ? amp : -amp;
            }
            TRY(consim_world_reset(w, ws));
            TRY(consim_world_rollout(w, t->actions, MAX_STEPS * 2, n, t->states, MAX_STEPS * 4, t->npc,
                                     MAX_STEPS * 4, &n2));
            n = n2;
        }
        t->n = n;
        TRY(consim_features_sum(wc, t->states, MAX_STEPS * 4, t->actions, MAX_STEPS * 2, t->npc,
                                MAX_STEPS * 4, n, 0, n, t->phi_sum));
        TRY(consim_features_per_step(wc, t->states, MAX_STEPS * 4, t->actions, MAX_STEPS * 2, t->npc,
                                     MAX_STEPS * 4, n, t->phi_steps, MAX_STEPS * DIM));
    }
    return 1;
fail:
    return 0;
}

/* The synthesis objective of method k for the acquisition (as `synthesis_objective` in
 * active.rs). */
static uint32_t synthesis_objective(int k, uint32_t acquisition) {
    if (acquisition == CONSIM_ACQUISITION_VOLUME_REMOVAL) return CONSIM_SYNTHESIS_VOLUME_REMOVAL;
    return k == 2 ? CONSIM_SYNTHESIS_JOINT_INFORMATION : CONSIM_SYNTHESIS_INFORMATION_GAIN;
}

/* Synthesises the query of one method (as `synthesised` in active.rs): from the start of
 * world seed ws, the objective maximised over both trajectories' controls by multi-start
 * L-BFGS (library defaults), into the two trajectories of pair[] (post-step states, per-step
 * features, Phi summed in step order). */
static float syn_work[CONSIM_SYNTHESIS_WORK_FLOATS(SYNTH_HORIZON)];
static float syn_states[2][(SYNTH_HORIZON + 1) * 4];
static int synthesised(uint32_t scenario, uint32_t objective, uint32_t ws, uint64_t seed, consim_posterior_t *post,
                       traj_t *pair) {
    consim_synthesis_config_t c;
    float psi[DIM], value = 0.0f;
    int k, f;
    size_t t;
    uint32_t i;
    TRY(consim_synthesis_config_default(scenario, &c));
    c.objective = objective;
    if (objective == CONSIM_SYNTHESIS_JOINT_INFORMATION) {
        c.segments = SELECTIVE_CUTS;
        for (i = 0; i < SELECTIVE_CUTS; i++) c.segment_ends[i] = SYNTH_HORIZON * (i + 1u) / SELECTIVE_CUTS;
    }
    c.seed = seed;
    c.horizon = SYNTH_HORIZON;
    c.world_seed = ws;
    TRY(consim_query_synthesize(&c, post, syn_work, CONSIM_SYNTHESIS_WORK_FLOATS(SYNTH_HORIZON), syn_states[0],
                                syn_states[1], (SYNTH_HORIZON + 1) * 4, pair[0].actions, pair[1].actions,
                                MAX_STEPS * 2, pair[0].phi_steps, pair[1].phi_steps, MAX_STEPS * DIM, psi, &value));
    for (k = 0; k < 2; k++) {
        pair[k].n = SYNTH_HORIZON;
        memcpy(pair[k].states, &syn_states[k][4], SYNTH_HORIZON * 4 * sizeof(float));
        for (f = 0; f < DIM; f++) pair[k].phi_sum[f] = 0.0f;
        for (t = 0; t < SYNTH_HORIZON; t++) {
            for (f = 0; f < DIM; f++) pair[k].phi_sum[f] += pair[k].phi_steps[t * DIM + f];
        }
    }
    return 1;
fail:
    return 0;
}

/* Segment features of the pair into psis (zero rows dropped) and the step range
 * [range_start[k], range_end[k]) of each kept segment; returns K, or -1 on error. */
static size_t range_start[MAX_SEG], range_end[MAX_SEG];
static long pair_segments(const traj_t *a, const traj_t *b, const consim_segment_config_t *sc,
                          size_t *n_ends) {
    size_t k, n_seg = 0;
    long kk = 0;
    if (a->n == b->n) {
        TRY(consim_segment_pair(a->states, b->states, a->n, DT, sc, work, consim_segment_work_len(a->n, MIN_LENGTH),
                                ends, MAX_SEG, &n_seg, NULL));
        TRY(consim_segment_psi(ends, n_seg, a->phi_steps, b->phi_steps, a->n, DIM, raw, MAX_SEG * DIM));
    } else {
        int f;
        n_seg = 1;
        ends[0] = (uint32_t)(a->n < b->n ? a->n : b->n);
        for (f = 0; f < DIM; f++) raw[f] = a->phi_sum[f] - b->phi_sum[f];
    }
    for (k = 0; k < n_seg; k++) {
        int f, nz = 0;
        for (f = 0; f < DIM; f++) nz |= raw[k * DIM + f] != 0.0f;
        if (nz) {
            memcpy(&psis[kk * DIM], &raw[k * DIM], DIM * sizeof(float));
            range_start[kk] = k == 0 ? 0 : ends[k - 1];
            range_end[kk] = ends[k];
            kk++;
        }
    }
    *n_ends = n_seg;
    return kk;
fail:
    return -1;
}

/* The user's answer on steps [s, e) of pair (a, b) with difference psi (as `answer` in
 * active.rs): on psi unless the user is myopic and both trajectories have the same length. */
static int answer(consim_user_t *user, float gamma, const traj_t *a, const traj_t *b, size_t s, size_t e,
                  const float *psi, int32_t *out) {
    if (gamma < 1.0f && a->n == b->n && s < e) {
        TRY(consim_user_answer_steps(user, &a->phi_steps[s * DIM], &b->phi_steps[s * DIM], (e - s) * DIM, out));
    } else {
        TRY(consim_user_answer(user, psi, DIM, out));
    }
    return 1;
fail:
    return 0;
}

static unsigned bits_of(float x) {
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return (unsigned)b;
}

int main(int argc, char **argv) {
    options_t o;
    consim_world_config_t wc;
    consim_expert_config_t base;
    consim_posterior_config_t pc;
    consim_user_config_t uc;
    consim_segment_config_t sc;
    consim_world_t *world = NULL;
    consim_rng_t *rng = NULL;
    consim_posterior_t *post[N_METHODS] = {NULL, NULL, NULL};
    consim_user_t *user[N_METHODS] = {NULL, NULL, NULL};
    unsigned char *post_mem[N_METHODS] = {NULL, NULL, NULL};
    traj_t *cand = NULL;
    float *feats = NULL, *curve_m = NULL;
    size_t *curve_answers = NULL;
    size_t bytes = 0, answers[N_METHODS] = {0, 0, 0};
    FILE *csv = NULL;
    char *tmp_name = NULL;
    int k, status = 2;
    long it, i;

    if (!parse(argc, argv, &o)) return 2;
    if (o.csv != NULL) {
        size_t len = strlen(o.csv) + 16;
        tmp_name = (char *)malloc(len);
        if (tmp_name == NULL) return 2;
        snprintf(tmp_name, len, "%s.tmp", o.csv);
        csv = fopen(tmp_name, "w");
        if (csv == NULL) {
            fprintf(stderr, "consim_demo: cannot write --csv '%s' (folder missing or not writable)\n", o.csv);
            free(tmp_name);
            return 2;
        }
        fprintf(csv, "scenario,seed,method,iteration,m,alignment,answers\n");
    }

    memset(&wc, 0, sizeof wc);
    wc.scenario = o.scenario;
    wc.dt = DT;
    sc.epsilon[CONSIM_ATTRIBUTE_SPEED] = 1.0f;
    sc.epsilon[CONSIM_ATTRIBUTE_HEADING] = 0.1f;
    sc.epsilon[CONSIM_ATTRIBUTE_CURVATURE] = -1.0f;
    sc.curvature_min_speed = CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED;
    sc.min_length = MIN_LENGTH;
    sc.max_segments = MAX_SEGMENTS;
    sc.mode = o.mode;

    cand = (traj_t *)malloc(sizeof(traj_t) * (size_t)o.candidates);
    feats = (float *)malloc(sizeof(float) * DIM * (size_t)o.candidates);
    curve_m = (float *)malloc(sizeof(float) * N_METHODS * (size_t)(o.iterations + 1));
    curve_answers = (size_t *)malloc(sizeof(size_t) * N_METHODS * (size_t)(o.iterations + 1));
    if (cand == NULL || feats == NULL || curve_m == NULL || curve_answers == NULL) {
        fprintf(stderr, "consim_demo: out of memory\n");
        goto fail;
    }
    TRY(consim_expert_default_config(o.scenario, &base));
    TRY(consim_world_init(world_mem.bytes, sizeof world_mem.bytes, &wc, 0, &world));
    TRY(consim_rng_init(rng_mem.bytes, sizeof rng_mem.bytes, o.seed, CAND_STREAM, &rng));
    TRY(consim_posterior_config_default(DIM, (uint32_t)o.samples, CAPACITY, &pc));
    TRY(consim_posterior_footprint(&pc, &bytes));
    uc.beta = pc.beta;
    uc.deterministic = 0;
    uc.mistake_rate = 0.0f;
    uc.equal_threshold = 0.0f;
    uc.myopic_gamma = o.user_gamma;
    for (k = 0; k < N_METHODS; k++) {
        post_mem[k] = (unsigned char *)malloc(bytes);
        if (post_mem[k] == NULL) {
            fprintf(stderr, "consim_demo: out of memory\n");
            goto fail;
        }
        TRY(consim_posterior_init(post_mem[k], bytes, &pc, o.seed * 4u + (uint64_t)k + 1u, &post[k]));
        TRY(consim_user_init(user_mem[k].bytes, sizeof user_mem[k].bytes, &uc, W_TRUE, DIM, o.seed * 4u + 3u,
                             &user[k]));
    }
    if (!o.bits) {
        printf("consim_demo: scenario %s, seed %lu, %ld iterations, %ld samples, %ld candidates, "
               "acquisition %s, segmentation %s, queries %s, user gamma %.3g\n",
               SCENARIOS[o.scenario], (unsigned long)o.seed, o.iterations, o.samples, o.candidates,
               o.acquisition == CONSIM_ACQUISITION_INFORMATION_GAIN ? "information gain" : "volume removal",
               o.mode == CONSIM_SEGMENT_MODE_JOINT ? "joint" : "thesis rule",
               o.synth ? "synthesised (L-BFGS)" : "from the candidate set", (double)o.user_gamma);
        printf("w_true = [%.2f %.2f %.2f %.2f %.2f] (border, lane, speed, heading, collision)\n",
               (double)W_TRUE[0], (double)W_TRUE[1], (double)W_TRUE[2], (double)W_TRUE[3], (double)W_TRUE[4]);
        printf("%4s | %-18s | %-18s | %-18s\n", "it", "whole: m   align", "every: m   align", "selective: m align");
    }
    for (it = 0; it <= o.iterations; it++) {
        float m[N_METHODS], al[N_METHODS];
        uint32_t ws = 0;
        if (it > 0 && o.synth) {
            TRY(consim_rng_next_u32(rng, &ws));
        } else if (it > 0) {
            if (!candidates(&wc, world, rng, &base, cand, o.candidates)) goto fail;
            for (i = 0; i < o.candidates; i++) memcpy(&feats[i * DIM], cand[i].phi_sum, sizeof cand[i].phi_sum);
        }
        for (k = 0; k < N_METHODS; k++) {
            if (it > 0) {
                uint32_t ia = 0, ib = 0;
                const traj_t *a, *b;
                if (o.synth) {
                    if (!synthesised(o.scenario, synthesis_objective(k, o.acquisition), ws, (uint64_t)ws * 3u + (uint64_t)k,
                                     post[k], syn_pair))
                        goto fail;
                    a = &syn_pair[0];
                    b = &syn_pair[1];
                } else {
                    TRY(consim_posterior_best_pair(post[k], feats, (size_t)o.candidates * DIM, (size_t)o.candidates,
                                                   o.acquisition, &ia, &ib, NULL));
                    a = &cand[ia];
                    b = &cand[ib];
                }
                if (k == 0) {
                    float psi[DIM];
                    int32_t ans = 0;
                    int f;
                    for (f = 0; f < DIM; f++) psi[f] = a->phi_sum[f] - b->phi_sum[f];
                    if (!answer(user[k], o.user_gamma, a, b, 0, a->n < b->n ? a->n : b->n, psi, &ans)) goto fail;
                    TRY(consim_posterior_add_answer(post[k], psi, DIM, ans));
                    answers[k] += 1;
                } else {
                    size_t n_ends = 0;
                    long kk = pair_segments(a, b, &sc, &n_ends), s;
                    if (kk < 0) goto fail;
                    if (kk > 0 && k == 1) {
                        int32_t ans[MAX_SEG];
                        for (s = 0; s < kk; s++) {
                            if (!answer(user[k], o.user_gamma, a, b, range_start[s], range_end[s], &psis[s * DIM],
                                        &ans[s]))
                                goto fail;
                        }
                        TRY(consim_posterior_add_answers(post[k], psis, (size_t)kk * DIM, ans, (size_t)kk));
                        answers[k] += (size_t)kk;
                    } else if (kk > 0) {
                        uint32_t best = 0;
                        int32_t ans = 0;
                        TRY(consim_posterior_best_segment(post[k], psis, (size_t)kk * DIM, (size_t)kk, &best, NULL));
                        if (!answer(user[k], o.user_gamma, a, b, range_start[best], range_end[best], &psis[best * DIM],
                                    &ans))
                            goto fail;
                        TRY(consim_posterior_add_answer(post[k], &psis[best * DIM], DIM, ans));
                        answers[k] += 1;
                    }
                }
            }
            TRY(consim_posterior_goodness(post[k], W_TRUE, DIM, &m[k], &al[k]));
            curve_m[it * N_METHODS + k] = m[k];
            curve_answers[it * N_METHODS + k] = answers[k];
            if (o.bits) {
                printf("%ld %s %08x %08x %lu\n", it, METHODS[k], bits_of(m[k]), bits_of(al[k]),
                       (unsigned long)answers[k]);
            }
            if (csv != NULL) {
                fprintf(csv, "%s,%lu,%s,%ld,%.9g,%.9g,%lu\n", SCENARIOS[o.scenario], (unsigned long)o.seed,
                        METHODS[k], it, (double)m[k], (double)al[k], (unsigned long)answers[k]);
            }
        }
        if (!o.bits) {
            printf("%4ld | %+.3f  %+.3f     | %+.3f  %+.3f     | %+.3f  %+.3f\n", it, (double)m[0], (double)al[0],
                   (double)m[1], (double)al[1], (double)m[2], (double)al[2]);
        }
        fprintf(stderr, "\rconsim_demo: iteration %ld/%ld", it, o.iterations);
    }
    fprintf(stderr, "\n");
    if (!o.bits) {
        printf("queries (and answers) to reach m >= 0.9:\n");
        for (k = 0; k < N_METHODS; k++) {
            for (it = 0; it <= o.iterations; it++) {
                if (curve_m[it * N_METHODS + k] >= 0.9f) break;
            }
            if (it <= o.iterations) {
                printf("  %-9s %3ld queries, %4lu answers\n", METHODS[k], it,
                       (unsigned long)curve_answers[it * N_METHODS + k]);
            } else {
                printf("  %-9s not reached in %ld queries (%lu answers), final m = %+.3f\n", METHODS[k],
                       o.iterations, (unsigned long)answers[k], (double)curve_m[o.iterations * N_METHODS + k]);
            }
        }
    }
    if (csv != NULL) {
        int bad = fclose(csv) != 0;
        csv = NULL;
        if (bad || rename(tmp_name, o.csv) != 0) {
            fprintf(stderr, "consim_demo: cannot write --csv '%s'\n", o.csv);
            goto fail;
        }
    }
    status = 0;
fail:
    if (csv != NULL) fclose(csv);
    if (status != 0 && tmp_name != NULL) remove(tmp_name);
    for (k = 0; k < N_METHODS; k++) {
        /* A handle that no longer de-initialises is a bug: fail the run. */
        if (post[k] != NULL && consim_posterior_deinit(post[k]) != CONSIM_STATUS_OK) status = 1;
        if (user[k] != NULL && consim_user_deinit(user[k]) != CONSIM_STATUS_OK) status = 1;
        free(post_mem[k]);
    }
    if (rng != NULL && consim_rng_deinit(rng) != CONSIM_STATUS_OK) status = 1;
    if (world != NULL && consim_world_deinit(world) != CONSIM_STATUS_OK) status = 1;
    free(tmp_name);
    free(cand);
    free(feats);
    free(curve_m);
    free(curve_answers);
    return status;
}
