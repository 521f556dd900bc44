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
 *                  equal frozen segments (CONSIM_ACQUISITION_JOINT_INFORMATION).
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
 * The loop itself (query choice or synthesis, segmentation, what to ask, the update) is the
 * library's consim_learner_t, one per method; this program makes the candidate sets, plays
 * the user and prints. The Rust runner core/examples/experiment/active.rs does the same with
 * the same random streams; `--bits` prints the curves as hex float bits, which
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
#define CAPACITY 1024u
#define CAND_STREAM 40u
#define DT 0.1f
#define N_METHODS 3
#define SYNTH_HORIZON 148u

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
/* Per-step features of the open query's trajectories (for the myopic user). */
static float phi_a[MAX_STEPS * DIM], phi_b[MAX_STEPS * DIM];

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

/* The user's answer on steps [s, e) of the open query with difference psi (as `answer` in
 * active.rs): on psi unless the user is myopic and both trajectories have the same length
 * (then on the per-step features of the range, phi_a and phi_b). */
static int answer(consim_user_t *user, float gamma, size_t na, size_t nb, size_t s, size_t e, const float *psi,
                  int32_t *out) {
    if (gamma < 1.0f && na == nb && s < e) {
        TRY(consim_user_answer_steps(user, &phi_a[s * DIM], &phi_b[s * DIM], (e - s) * DIM, out));
    } else {
        TRY(consim_user_answer(user, psi, DIM, out));
    }
    return 1;
fail:
    return 0;
}

/* Packs the candidate set one trajectory after the other (consim_learner_next_query_from_
 * candidates' layout). */
static void pack(const traj_t *c, long n, float *states, float *actions, float *features, uint32_t *lengths,
                 size_t *len_s, size_t *len_a, size_t *len_f) {
    size_t s = 0;
    long i;
    for (i = 0; i < n; i++) {
        memcpy(&states[s * 4], c[i].states, c[i].n * 4 * sizeof(float));
        memcpy(&actions[s * 2], c[i].actions, c[i].n * 2 * sizeof(float));
        memcpy(&features[s * DIM], c[i].phi_steps, c[i].n * DIM * sizeof(float));
        lengths[i] = (uint32_t)c[i].n;
        s += c[i].n;
    }
    *len_s = s * 4;
    *len_a = s * 2;
    *len_f = s * DIM;
}

/* One method's iteration: the learner's next query, the user's answers, the update. */
static int iterate(consim_learner_t *l, consim_user_t *user, const options_t *o, consim_world_t *w, uint32_t ws,
                   int k, const float *ps, size_t ls, const float *pa, size_t la, const float *pf, size_t lf,
                   const uint32_t *lengths) {
    consim_learner_query_t q;
    int32_t ans[CONSIM_LEARNER_MAX_SEGMENTS];
    float psi[DIM];
    size_t na = 0, nb = 0;
    uint32_t i, s, e, ia, ib;
    if (o->synth) {
        TRY(consim_world_reset(w, ws));
        TRY(consim_learner_next_query_synthesized(l, w, (uint64_t)ws * 3u + (uint64_t)k));
    } else {
        TRY(consim_learner_next_query_from_candidates(l, ps, ls, pa, la, pf, lf, lengths, (size_t)o->candidates, &ia,
                                                      &ib));
    }
    TRY(consim_learner_query(l, &q));
    TRY(consim_learner_trajectory(l, 0, NULL, 0, NULL, 0, phi_a, MAX_STEPS * DIM, &na));
    TRY(consim_learner_trajectory(l, 1, NULL, 0, NULL, 0, phi_b, MAX_STEPS * DIM, &nb));
    for (i = 0; i < q.questions; i++) {
        TRY(consim_learner_question(l, i, &s, &e, psi, DIM));
        if (!answer(user, o->user_gamma, na, nb, s, e, psi, &ans[i])) goto fail;
    }
    TRY(consim_learner_answer(l, ans, q.questions));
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
    consim_learner_config_t lc;
    consim_user_config_t uc;
    consim_world_t *world = NULL;
    consim_rng_t *rng = NULL;
    consim_learner_t *learner[N_METHODS] = {NULL, NULL, NULL};
    consim_user_t *user[N_METHODS] = {NULL, NULL, NULL};
    unsigned char *learner_mem[N_METHODS] = {NULL, NULL, NULL};
    traj_t *cand = NULL;
    float *curve_m = NULL, *ps = NULL, *pa = NULL, *pf = NULL;
    uint32_t *lengths = NULL;
    size_t *curve_answers = NULL;
    size_t bytes = 0, ls = 0, la = 0, lf = 0;
    FILE *csv = NULL;
    char *tmp_name = NULL;
    int k, status = 2;
    long it;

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

    cand = (traj_t *)malloc(sizeof(traj_t) * (size_t)o.candidates);
    ps = (float *)malloc(sizeof(float) * 4u * MAX_STEPS * (size_t)o.candidates);
    pa = (float *)malloc(sizeof(float) * 2u * MAX_STEPS * (size_t)o.candidates);
    pf = (float *)malloc(sizeof(float) * DIM * MAX_STEPS * (size_t)o.candidates);
    lengths = (uint32_t *)malloc(sizeof(uint32_t) * (size_t)o.candidates);
    curve_m = (float *)malloc(sizeof(float) * N_METHODS * (size_t)(o.iterations + 1));
    curve_answers = (size_t *)malloc(sizeof(size_t) * N_METHODS * (size_t)(o.iterations + 1));
    if (cand == NULL || ps == NULL || pa == NULL || pf == NULL || lengths == NULL || curve_m == NULL ||
        curve_answers == NULL) {
        fprintf(stderr, "consim_demo: out of memory\n");
        goto fail;
    }
    TRY(consim_expert_default_config(o.scenario, &base));
    TRY(consim_world_init(world_mem.bytes, sizeof world_mem.bytes, &wc, 0, &world));
    TRY(consim_rng_init(rng_mem.bytes, sizeof rng_mem.bytes, o.seed, CAND_STREAM, &rng));
    for (k = 0; k < N_METHODS; k++) {
        TRY(consim_learner_config_default((uint32_t)k, o.scenario, &lc));
        lc.acquisition = o.acquisition;
        lc.segmentation.mode = o.mode;
        lc.posterior.samples = (uint32_t)o.samples;
        lc.posterior.evidence_capacity = CAPACITY;
        lc.seed = o.seed * 4u + (uint64_t)k + 1u;
        lc.synthesis.horizon = o.synth ? SYNTH_HORIZON : 0u;
        lc.max_steps = MAX_STEPS;
        lc.max_candidates = (uint32_t)o.candidates;
        TRY(consim_learner_footprint(&lc, &bytes));
        learner_mem[k] = (unsigned char *)malloc(bytes);
        if (learner_mem[k] == NULL) {
            fprintf(stderr, "consim_demo: out of memory\n");
            goto fail;
        }
        TRY(consim_learner_init(learner_mem[k], bytes, &lc, &learner[k]));
        uc.beta = lc.posterior.beta;
        uc.deterministic = 0;
        uc.mistake_rate = 0.0f;
        uc.equal_threshold = 0.0f;
        uc.myopic_gamma = o.user_gamma;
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
            pack(cand, o.candidates, ps, pa, pf, lengths, &ls, &la, &lf);
        }
        for (k = 0; k < N_METHODS; k++) {
            consim_learner_query_t q;
            if (it > 0 && !iterate(learner[k], user[k], &o, world, ws, k, ps, ls, pa, la, pf, lf, lengths)) goto fail;
            TRY(consim_learner_goodness(learner[k], W_TRUE, DIM, &m[k], &al[k]));
            TRY(consim_learner_query(learner[k], &q));
            curve_m[it * N_METHODS + k] = m[k];
            curve_answers[it * N_METHODS + k] = q.answers;
            if (o.bits) {
                printf("%ld %s %08x %08x %lu\n", it, METHODS[k], bits_of(m[k]), bits_of(al[k]),
                       (unsigned long)q.answers);
            }
            if (csv != NULL) {
                fprintf(csv, "%s,%lu,%s,%ld,%.9g,%.9g,%lu\n", SCENARIOS[o.scenario], (unsigned long)o.seed,
                        METHODS[k], it, (double)m[k], (double)al[k], (unsigned long)q.answers);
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
                       o.iterations, (unsigned long)curve_answers[o.iterations * N_METHODS + k],
                       (double)curve_m[o.iterations * N_METHODS + k]);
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
        if (learner[k] != NULL && consim_learner_deinit(learner[k]) != CONSIM_STATUS_OK) status = 1;
        if (user[k] != NULL && consim_user_deinit(user[k]) != CONSIM_STATUS_OK) status = 1;
        free(learner_mem[k]);
    }
    if (rng != NULL && consim_rng_deinit(rng) != CONSIM_STATUS_OK) status = 1;
    if (world != NULL && consim_world_deinit(world) != CONSIM_STATUS_OK) status = 1;
    free(tmp_name);
    free(cand);
    free(ps);
    free(pa);
    free(pf);
    free(lengths);
    free(curve_m);
    free(curve_answers);
    return status;
}
