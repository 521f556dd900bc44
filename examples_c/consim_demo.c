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
 * For one seed it prints m (goodness, eq. 6.1) and the alignment cos(E[w], w_true) of each
 * method per iteration, then the queries and answers each needed to reach m >= 0.9; with
 * --seeds N it runs seeds S..S+N-1 and prints the means and standard errors over the seeds.
 * The table is printed once every run is done; while running, a progress line goes to stderr
 * only when stderr is a terminal (it is cleared before the table).
 *
 * The loop itself (query choice or synthesis, segmentation, what to ask, the update) is the
 * library's consim_learner_t, one per method; this program makes the candidate sets, plays
 * the user and prints. The Rust runner core/examples/experiment/active.rs does the same with
 * the same random streams; `--bits` prints the curves as hex float bits, which
 * tests/tests/experiment_c_equals_rust.rs compares with the Rust output.
 *
 * --csv FILE: the curves of one seed go to FILE; with --seeds N > 1 seed s goes to FILE with
 * ".seed<s>" inserted before its extension (m.csv -> m.seed3.csv; out -> out.seed3). Each
 * file is written whole or not at all: before anything runs the target must be a non-empty name in
 * an existing folder and, if it exists, a regular file (a FIFO, device or directory is
 * refused); the curves go to a temporary file created exclusively (mkstemp) in the target's
 * folder, which is flushed to disk (fsync) and then renamed over the target.
 *
 * Usage: consim_demo --help (the options and the defaults; tests/tests/demo_cli.rs checks the
 * defaults it prints against the ones it uses and against scripts/run.sh).
 * Without arguments it makes a short smoke run (overtaking, candidate set, 6 iterations,
 * 64 samples, 6 candidates: seconds even under valgrind, which the Makefile's checks run);
 * scripts/run.sh passes the full configuration (synthesised queries, 40 iterations).
 * Exit status 0 on success, 2 on bad input or a library error (nothing is left at --csv). */
#define _POSIX_C_SOURCE 200809L
#include "consim.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define DIM CONSIM_FEATURES
#define MAX_STEPS 512
#define CAPACITY 1024u
#define CAND_STREAM 40u
#define DT 0.1f
#define N_METHODS 3
#define SYNTH_HORIZON 148u
#define MAX_COUNT 100000L
/* Defaults of the no-argument run (printed by --help). */
#define DEFAULT_ITERATIONS 6L
#define DEFAULT_SAMPLES 64L
#define DEFAULT_CANDIDATES 6L
#define DEFAULT_SEED 0L
#define DEFAULT_SEEDS 1L
#define MAX_CANDIDATES 64L
/* What scripts/run.sh passes (printed by --help; tests/tests/demo_cli.rs checks it is). */
#define RUN_SH_ARGS "--queries synth --iterations 40 --samples 256 --candidates 16 --user-gamma 1"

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
    long iterations, samples, candidates, seeds;
    uint64_t seed;
    int bits, synth;
    float user_gamma;
    const char *csv;
} options_t;

/* The curves of one seed: per iteration 0..iterations and method, m, alignment, answers. */
typedef struct {
    float *m, *al;
    size_t *answers;
} curves_t;

/* One --csv target: the final name and the exclusive temporary file in its folder. */
typedef struct {
    char *final_name, *tmp_name;
    FILE *f;
} csv_out_t;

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

/* A decimal integer in [min, MAX_COUNT]: digits only (no sign, no leading space, no trailing
 * characters), no overflow. */
static int parse_count(const char *flag, const char *v, long min, long *out) {
    char *end = NULL;
    long n;
    if (v == NULL) {
        fprintf(stderr, "consim_demo: %s needs a value\n", flag);
        return 0;
    }
    if (v[0] < '0' || v[0] > '9') {
        fprintf(stderr, "consim_demo: %s: not a decimal integer: '%s'\n", flag, v);
        return 0;
    }
    errno = 0;
    n = strtol(v, &end, 10);
    if (*end != '\0') {
        fprintf(stderr, "consim_demo: %s: not a decimal integer: '%s'\n", flag, v);
        return 0;
    }
    if (errno == ERANGE || n < min || n > MAX_COUNT) {
        fprintf(stderr, "consim_demo: %s: must be in [%ld, %ld], got '%s'\n", flag, min, MAX_COUNT, v);
        return 0;
    }
    *out = n;
    return 1;
}

static void usage(FILE *to) {
    fprintf(to,
            "usage: consim_demo [--scenario NAME] [--iterations N] [--seed S] [--seeds N] [--samples M]\n"
            "                   [--candidates N] [--queries candidates|synth] [--acquisition ig|vr]\n"
            "                   [--segmentation joint|thesis] [--user-gamma G] [--csv FILE] [--bits]\n"
            "  --scenario      overtaking (default), four_lanes, merge, intersection, roundabout\n"
            "  --iterations N  queries per method (default %ld)\n"
            "  --seed S        first seed of the user, posteriors and queries (default %ld)\n"
            "  --seeds N       run seeds S..S+N-1; print means and standard errors (default %ld)\n"
            "  --samples M     posterior particles (default %ld)\n"
            "  --candidates N  candidate trajectories per query, 2..%ld, with --queries candidates\n"
            "                  (default %ld)\n"
            "  --queries       candidates (default): best pair of expert trajectories;\n"
            "                  synth: L-BFGS synthesis (thesis section 5.4)\n"
            "  --acquisition   ig: information gain (default); vr: volume removal\n"
            "  --segmentation  joint: common segments valid on both (default); thesis: thesis rule\n"
            "  --user-gamma G  user's myopic discount per step, in (0, 1]; 1 (default): judges summed\n"
            "                  features\n"
            "  --csv FILE      also write the curves to FILE (one seed), or one file per seed with\n"
            "                  .seed<s> before the extension (m.csv -> m.seed3.csv); each written\n"
            "                  whole or not at all; FILE must be a regular file or not exist\n"
            "  --bits          machine-readable output (IEEE bit patterns, one seed), for the C = Rust\n"
            "                  test\n"
            "Integers are plain decimal digits. scripts/run.sh overrides the defaults with\n"
            "  " RUN_SH_ARGS "\n",
            DEFAULT_ITERATIONS, DEFAULT_SEED, DEFAULT_SEEDS, DEFAULT_SAMPLES, MAX_CANDIDATES,
            DEFAULT_CANDIDATES);
}

static int parse(int argc, char **argv, options_t *o) {
    int i;
    o->scenario = CONSIM_SCENARIO_OVERTAKING;
    o->acquisition = CONSIM_ACQUISITION_INFORMATION_GAIN;
    o->mode = CONSIM_SEGMENT_MODE_JOINT;
    o->iterations = DEFAULT_ITERATIONS;
    o->samples = DEFAULT_SAMPLES;
    o->candidates = DEFAULT_CANDIDATES;
    o->seed = (uint64_t)DEFAULT_SEED;
    o->seeds = DEFAULT_SEEDS;
    o->bits = 0;
    o->synth = 0;
    o->user_gamma = 1.0f;
    o->csv = NULL;
    for (i = 1; i < argc; i++) {
        const char *f = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        long n = 0;
        if (strcmp(f, "--help") == 0 || strcmp(f, "-h") == 0) {
            usage(stdout);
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
            if (o->candidates > MAX_CANDIDATES) {
                fprintf(stderr, "consim_demo: --candidates: at most %ld\n", MAX_CANDIDATES);
                return 0;
            }
        } else if (strcmp(f, "--seed") == 0) {
            if (!parse_count(f, v, 0, &n)) return 0;
            o->seed = (uint64_t)n;
        } else if (strcmp(f, "--seeds") == 0) {
            if (!parse_count(f, v, 1, &o->seeds)) return 0;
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
            int plain = v != NULL && ((v[0] >= '0' && v[0] <= '9') || v[0] == '.');
            float g = plain ? strtof(v, &end) : 0.0f;
            if (!plain || end == v || *end != '\0' || !(g > 0.0f && g <= 1.0f)) {
                fprintf(stderr, "consim_demo: --user-gamma: must be a number in (0, 1], got '%s'\n", v ? v : "");
                return 0;
            }
            o->user_gamma = g;
        } else if (strcmp(f, "--csv") == 0) {
            if (v == NULL || v[0] == '\0') {
                fprintf(stderr, "consim_demo: --csv needs a file name\n");
                return 0;
            }
            o->csv = v;
        } else {
            fprintf(stderr, "consim_demo: unknown argument '%s'\n", f);
            usage(stderr);
            return 0;
        }
    }
    if (o->bits && o->seeds != 1) {
        fprintf(stderr, "consim_demo: --bits prints one seed: use --seeds 1\n");
        return 0;
    }
    if (o->seed > (uint64_t)MAX_COUNT - (uint64_t)(o->seeds - 1)) {
        fprintf(stderr, "consim_demo: --seed + --seeds - 1 must be at most %ld\n", MAX_COUNT);
        return 0;
    }
    return 1;
}

/* --csv: the target of seed `seed` (module comment: FILE, or FILE with .seed<s> before its
 * extension when several seeds run); NULL when out of memory. */
static char *csv_name(const char *path, int several, uint64_t seed) {
    const char *slash = strrchr(path, '/'), *base = slash != NULL ? slash + 1 : path;
    const char *dot = strrchr(base, '.');
    size_t len = strlen(path) + 32, stem;
    char *out = (char *)malloc(len);
    if (out == NULL) return NULL;
    if (!several) {
        snprintf(out, len, "%s", path);
        return out;
    }
    stem = dot != NULL && dot != base ? (size_t)(dot - path) : strlen(path);
    snprintf(out, len, "%.*s.seed%lu%s", (int)stem, path, (unsigned long)seed, path + stem);
    return out;
}

/* Checks a --csv target before anything runs and creates its temporary file exclusively in
 * the target's folder (mkstemp: O_CREAT | O_EXCL, a random name; nothing planted there is
 * followed). Returns 1, or 0 with a message. */
static int csv_open(csv_out_t *c, const char *name) {
    const char *slash = strrchr(name, '/');
    size_t dir_len = slash != NULL ? (size_t)(slash - name) + 1 : 0, len;
    struct stat st;
    int fd;
    c->final_name = NULL;
    c->f = NULL;
    c->tmp_name = NULL;
    if (name[0] == '\0' || name[strlen(name) - 1] == '/') {
        fprintf(stderr, "consim_demo: --csv '%s': not a file name\n", name);
        return 0;
    }
    if (stat(name, &st) == 0 && !S_ISREG(st.st_mode)) {
        fprintf(stderr, "consim_demo: --csv '%s': exists and is not a regular file\n", name);
        return 0;
    }
    len = strlen(name) + 16;
    c->final_name = (char *)malloc(strlen(name) + 1);
    c->tmp_name = (char *)malloc(len);
    if (c->final_name == NULL || c->tmp_name == NULL) {
        fprintf(stderr, "consim_demo: out of memory\n");
        return 0;
    }
    strcpy(c->final_name, name);
    snprintf(c->tmp_name, len, "%.*s.%s.XXXXXX", (int)dir_len, name, name + dir_len);
    fd = mkstemp(c->tmp_name);
    if (fd < 0) {
        fprintf(stderr, "consim_demo: cannot write --csv '%s' (%s)\n", name, strerror(errno));
        free(c->tmp_name);
        c->tmp_name = NULL;
        return 0;
    }
    /* mkstemp makes the file 0600; give it the mode fopen would (0666 less the umask). */
    {
        mode_t mask = umask(0);
        umask(mask);
        if (fchmod(fd, (mode_t)0666 & ~mask) != 0) {
            close(fd);
            return 0;
        }
    }
    c->f = fdopen(fd, "w");
    if (c->f == NULL) {
        close(fd);
        return 0;
    }
    fprintf(c->f, "scenario,seed,method,iteration,m,alignment,answers\n");
    return 1;
}

/* Flushes the temporary file to disk, checks the target again and renames the file over it. */
static int csv_commit(csv_out_t *c) {
    struct stat st;
    int bad = fflush(c->f) != 0 || fsync(fileno(c->f)) != 0;
    bad = fclose(c->f) != 0 || bad;
    c->f = NULL;
    if (!bad && stat(c->final_name, &st) == 0 && !S_ISREG(st.st_mode)) {
        fprintf(stderr, "consim_demo: --csv '%s': became a non-regular file\n", c->final_name);
        return 0;
    }
    if (bad || rename(c->tmp_name, c->final_name) != 0) {
        fprintf(stderr, "consim_demo: cannot write --csv '%s'\n", c->final_name);
        return 0;
    }
    free(c->tmp_name);
    c->tmp_name = NULL;
    return 1;
}

/* Closes and removes a temporary file that was not committed; frees the names. */
static void csv_discard(csv_out_t *c) {
    if (c->f != NULL) fclose(c->f);
    if (c->tmp_name != NULL) remove(c->tmp_name);
    free(c->tmp_name);
    free(c->final_name);
    c->f = NULL;
    c->tmp_name = NULL;
    c->final_name = NULL;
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
                                MAX_STEPS * 4, n, 0, n, t->phi_sum, CONSIM_FEATURES));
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

/* Progress on stderr, only when it is a terminal (`progress_on`); cleared by progress_clear. */
static int progress_on;
static void progress(uint64_t seed, long s, long seeds, long it, long iterations) {
    if (progress_on) {
        fprintf(stderr, "\rconsim_demo: seed %lu (%ld/%ld), iteration %ld/%ld ", (unsigned long)seed, s + 1, seeds,
                it, iterations);
        fflush(stderr);
    }
}
static void progress_clear(void) {
    if (progress_on) fprintf(stderr, "\r%79s\r", "");
}

/* Buffers shared by the seeds: the candidate set and its packed arrays. */
typedef struct {
    traj_t *cand;
    float *ps, *pa, *pf;
    uint32_t *lengths;
} buffers_t;

/* One seed of the experiment: three learners and users, `iterations` queries each; fills the
 * curves of `seed` and writes them to `csv` (if not NULL). Returns 0 on success, 2 on a
 * library error, 1 if a handle did not de-initialise. */
static int run_seed(const options_t *o, uint64_t seed, long index, const buffers_t *b, curves_t *c, FILE *csv) {
    consim_world_config_t wc;
    consim_expert_config_t base;
    consim_learner_config_t lc;
    consim_user_config_t uc;
    consim_world_t *world = NULL;
    consim_rng_t *rng = NULL;
    consim_learner_t *learner[N_METHODS] = {NULL, NULL, NULL};
    consim_user_t *user[N_METHODS] = {NULL, NULL, NULL};
    unsigned char *learner_mem[N_METHODS] = {NULL, NULL, NULL};
    size_t bytes = 0, ls = 0, la = 0, lf = 0;
    int k, status = 2;
    long it;

    memset(&wc, 0, sizeof wc);
    wc.scenario = o->scenario;
    wc.dt = DT;
    TRY(consim_expert_default_config(o->scenario, &base));
    TRY(consim_world_init(world_mem.bytes, sizeof world_mem.bytes, &wc, 0, &world));
    TRY(consim_rng_init(rng_mem.bytes, sizeof rng_mem.bytes, seed, CAND_STREAM, &rng));
    for (k = 0; k < N_METHODS; k++) {
        TRY(consim_learner_config_default((uint32_t)k, o->scenario, &lc));
        lc.acquisition = o->acquisition;
        lc.segmentation.mode = o->mode;
        lc.posterior.samples = (uint32_t)o->samples;
        lc.posterior.evidence_capacity = CAPACITY;
        lc.seed = seed * 4u + (uint64_t)k + 1u;
        lc.synthesis.horizon = o->synth ? SYNTH_HORIZON : 0u;
        lc.max_steps = MAX_STEPS;
        lc.max_candidates = (uint32_t)o->candidates;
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
        uc.myopic_gamma = o->user_gamma;
        uc.skip = 0;
        uc.skip_threshold = 0.0f;
        TRY(consim_user_init(user_mem[k].bytes, sizeof user_mem[k].bytes, &uc, W_TRUE, DIM, seed * 4u + 3u,
                             &user[k]));
    }
    for (it = 0; it <= o->iterations; it++) {
        uint32_t ws = 0;
        if (it > 0 && o->synth) {
            TRY(consim_rng_next_u32(rng, &ws));
        } else if (it > 0) {
            if (!candidates(&wc, world, rng, &base, b->cand, o->candidates)) goto fail;
            pack(b->cand, o->candidates, b->ps, b->pa, b->pf, b->lengths, &ls, &la, &lf);
        }
        for (k = 0; k < N_METHODS; k++) {
            consim_learner_query_t q;
            size_t at = (size_t)it * N_METHODS + (size_t)k;
            if (it > 0 && !iterate(learner[k], user[k], o, world, ws, k, b->ps, ls, b->pa, la, b->pf, lf, b->lengths))
                goto fail;
            TRY(consim_learner_goodness(learner[k], W_TRUE, DIM, &c->m[at], &c->al[at]));
            TRY(consim_learner_query(learner[k], &q));
            c->answers[at] = q.answers;
            if (csv != NULL) {
                fprintf(csv, "%s,%lu,%s,%ld,%.9g,%.9g,%lu\n", SCENARIOS[o->scenario], (unsigned long)seed,
                        METHODS[k], it, (double)c->m[at], (double)c->al[at], (unsigned long)q.answers);
            }
        }
        progress(seed, index, o->seeds, it, o->iterations);
    }
    status = 0;
fail:
    for (k = 0; k < N_METHODS; k++) {
        /* A handle that no longer de-initialises is a bug: fail the run. */
        if (learner[k] != NULL && consim_learner_deinit(learner[k]) != CONSIM_STATUS_OK && status == 0) status = 1;
        if (user[k] != NULL && consim_user_deinit(user[k]) != CONSIM_STATUS_OK && status == 0) status = 1;
        free(learner_mem[k]);
    }
    if (rng != NULL && consim_rng_deinit(rng) != CONSIM_STATUS_OK && status == 0) status = 1;
    if (world != NULL && consim_world_deinit(world) != CONSIM_STATUS_OK && status == 0) status = 1;
    return status;
}

/* First iteration at which method k of curves c reaches m >= 0.9, or -1. */
static long reached(const curves_t *c, long iterations, int k) {
    long it;
    for (it = 0; it <= iterations; it++) {
        if (c->m[(size_t)it * N_METHODS + (size_t)k] >= 0.9f) return it;
    }
    return -1;
}

/* Mean and standard error (sample standard deviation / sqrt(n); 0 for n = 1) of x[0..n) with
 * stride `stride`, in double. */
static void mean_se(const float *x, size_t stride, long n, double *mean, double *se) {
    double s = 0.0, ss = 0.0;
    long i;
    for (i = 0; i < n; i++) s += (double)x[(size_t)i * stride];
    *mean = s / (double)n;
    for (i = 0; i < n; i++) {
        double d = (double)x[(size_t)i * stride] - *mean;
        ss += d * d;
    }
    *se = n > 1 ? sqrt(ss / (double)(n - 1) / (double)n) : 0.0;
}

static void print_header(const options_t *o) {
    printf("consim_demo: scenario %s, seed %lu", SCENARIOS[o->scenario], (unsigned long)o->seed);
    if (o->seeds > 1) printf("..%lu (%ld seeds)", (unsigned long)(o->seed + (uint64_t)o->seeds - 1u), o->seeds);
    printf(", %ld iterations, %ld samples, %ld candidates, acquisition %s, segmentation %s, queries %s, "
           "user gamma %.3g\n",
           o->iterations, o->samples, o->candidates,
           o->acquisition == CONSIM_ACQUISITION_INFORMATION_GAIN ? "information gain" : "volume removal",
           o->mode == CONSIM_SEGMENT_MODE_JOINT ? "joint" : "thesis rule",
           o->synth ? "synthesised (L-BFGS)" : "from the candidate set", (double)o->user_gamma);
    printf("w_true = [%.2f %.2f %.2f %.2f %.2f] (border, lane, speed, heading, collision)\n", (double)W_TRUE[0],
           (double)W_TRUE[1], (double)W_TRUE[2], (double)W_TRUE[3], (double)W_TRUE[4]);
}

/* The table of one seed: m and alignment per iteration, then the queries to m >= 0.9. */
static void print_one(const options_t *o, const curves_t *c) {
    long it;
    int k;
    print_header(o);
    printf("%4s | %-18s | %-18s | %-18s\n", "it", "whole: m   align", "every: m   align", "selective: m align");
    for (it = 0; it <= o->iterations; it++) {
        const size_t at = (size_t)it * N_METHODS;
        printf("%4ld | %+.3f  %+.3f     | %+.3f  %+.3f     | %+.3f  %+.3f\n", it, (double)c->m[at],
               (double)c->al[at], (double)c->m[at + 1], (double)c->al[at + 1], (double)c->m[at + 2],
               (double)c->al[at + 2]);
    }
    printf("queries (and answers) to reach m >= 0.9:\n");
    for (k = 0; k < N_METHODS; k++) {
        long r = reached(c, o->iterations, k);
        const size_t last = (size_t)o->iterations * N_METHODS + (size_t)k;
        if (r >= 0) {
            printf("  %-9s %3ld queries, %4lu answers\n", METHODS[k], r,
                   (unsigned long)c->answers[(size_t)r * N_METHODS + (size_t)k]);
        } else {
            printf("  %-9s not reached in %ld queries (%lu answers), final m = %+.3f\n", METHODS[k], o->iterations,
                   (unsigned long)c->answers[last], (double)c->m[last]);
        }
    }
}

/* The table of several seeds (all curves in `all`, seed after seed): per iteration the mean
 * m and its standard error per method, then the mean queries to m >= 0.9 over the seeds
 * that reached it. */
static void print_means(const options_t *o, const curves_t *all) {
    const size_t per_seed = (size_t)(o->iterations + 1) * N_METHODS;
    float *q = (float *)malloc(sizeof(float) * (size_t)o->seeds);
    long it, s;
    int k;
    print_header(o);
    printf("mean m +/- standard error over %ld seeds\n", o->seeds);
    printf("%4s | %-18s | %-18s | %-18s\n", "it", "whole", "every", "selective");
    for (it = 0; it <= o->iterations; it++) {
        printf("%4ld", it);
        for (k = 0; k < N_METHODS; k++) {
            double mean, se;
            mean_se(&all->m[(size_t)it * N_METHODS + (size_t)k], per_seed, o->seeds, &mean, &se);
            printf(" | %+.4f +/- %.4f", mean, se);
        }
        printf("\n");
    }
    printf("queries to reach m >= 0.9 (mean +/- standard error over the seeds that reach it):\n");
    for (k = 0; k < N_METHODS; k++) {
        long n = 0;
        for (s = 0; s < o->seeds && q != NULL; s++) {
            curves_t c;
            long r;
            c.m = &all->m[(size_t)s * per_seed];
            r = reached(&c, o->iterations, k);
            if (r >= 0) q[n++] = (float)r;
        }
        if (n > 0) {
            double mean, se;
            mean_se(q, 1, n, &mean, &se);
            printf("  %-9s %6.2f +/- %.2f queries (%ld of %ld seeds)\n", METHODS[k], mean, se, n, o->seeds);
        } else {
            printf("  %-9s not reached in %ld queries (0 of %ld seeds)\n", METHODS[k], o->iterations, o->seeds);
        }
    }
    free(q);
}

int main(int argc, char **argv) {
    options_t o;
    buffers_t b;
    curves_t all;
    csv_out_t *csv = NULL;
    size_t per_seed;
    int status = 2;
    long s, it;
    int k;

    if (!parse(argc, argv, &o)) return 2;
    per_seed = (size_t)(o.iterations + 1) * N_METHODS;
    memset(&b, 0, sizeof b);
    b.cand = (traj_t *)malloc(sizeof(traj_t) * (size_t)o.candidates);
    b.ps = (float *)malloc(sizeof(float) * 4u * MAX_STEPS * (size_t)o.candidates);
    b.pa = (float *)malloc(sizeof(float) * 2u * MAX_STEPS * (size_t)o.candidates);
    b.pf = (float *)malloc(sizeof(float) * DIM * MAX_STEPS * (size_t)o.candidates);
    b.lengths = (uint32_t *)malloc(sizeof(uint32_t) * (size_t)o.candidates);
    all.m = (float *)malloc(sizeof(float) * per_seed * (size_t)o.seeds);
    all.al = (float *)malloc(sizeof(float) * per_seed * (size_t)o.seeds);
    all.answers = (size_t *)malloc(sizeof(size_t) * per_seed * (size_t)o.seeds);
    csv = (csv_out_t *)calloc((size_t)o.seeds, sizeof(csv_out_t));
    if (b.cand == NULL || b.ps == NULL || b.pa == NULL || b.pf == NULL || b.lengths == NULL || all.m == NULL ||
        all.al == NULL || all.answers == NULL || csv == NULL) {
        fprintf(stderr, "consim_demo: out of memory\n");
        goto done;
    }
    /* Every --csv target is checked, and its temporary file created, before anything runs. */
    for (s = 0; s < o.seeds && o.csv != NULL; s++) {
        char *name = csv_name(o.csv, o.seeds > 1, o.seed + (uint64_t)s);
        int opened = name != NULL && csv_open(&csv[s], name);
        free(name);
        if (!opened) goto done;
    }
    progress_on = !o.bits && isatty(STDERR_FILENO);
    for (s = 0; s < o.seeds; s++) {
        curves_t c;
        c.m = &all.m[(size_t)s * per_seed];
        c.al = &all.al[(size_t)s * per_seed];
        c.answers = &all.answers[(size_t)s * per_seed];
        status = run_seed(&o, o.seed + (uint64_t)s, s, &b, &c, o.csv != NULL ? csv[s].f : NULL);
        if (status != 0) break;
    }
    progress_clear();
    if (status != 0) goto done;
    for (s = 0; s < o.seeds && o.csv != NULL; s++) {
        if (!csv_commit(&csv[s])) {
            status = 2;
            goto done;
        }
    }
    if (o.bits) {
        for (it = 0; it <= o.iterations; it++) {
            for (k = 0; k < N_METHODS; k++) {
                const size_t at = (size_t)it * N_METHODS + (size_t)k;
                printf("%ld %s %08x %08x %lu\n", it, METHODS[k], bits_of(all.m[at]), bits_of(all.al[at]),
                       (unsigned long)all.answers[at]);
            }
        }
    } else if (o.seeds == 1) {
        print_one(&o, &all);
    } else {
        print_means(&o, &all);
    }
done:
    for (s = 0; s < o.seeds && csv != NULL; s++) csv_discard(&csv[s]);
    free(csv);
    free(b.cand);
    free(b.ps);
    free(b.pa);
    free(b.pf);
    free(b.lengths);
    free(all.m);
    free(all.al);
    free(all.answers);
    return status;
}
