/* Segments two synthetic trajectories — an accelerating car driving straight (A) and a car
 * changing lanes at constant speed (B) — with libconsim in both modes (joint greedy and the
 * thesis' rule), prints the segments and their segment features psi_k = Phi_A,k - Phi_B,k, and
 * checks: validity on both trajectories (by the library and by an independent check in C),
 * that the segment features add up to the whole-trajectory feature difference, the minimum
 * length and maximum count options, the workspace macro, and error handling. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "consim.h"

#define N 60             /* steps */
#define DT 0.1f          /* s */
#define NF 3             /* per-step features */
#define MAXSEG 64

static int failures = 0;

#define CHECK(cond, ...)                                   \
  do {                                                     \
    if (!(cond)) {                                         \
      failures++;                                          \
      printf("FAIL line %d: ", __LINE__);                  \
      printf(__VA_ARGS__);                                 \
      printf("\n");                                        \
    }                                                      \
  } while (0)

/* Kinematic integration: x += v cos(h) dt, y += v sin(h) dt. */
static void build(float states[N][4], int lane_change) {
  float x = 0.0f, y = 0.0f;
  int t;
  for (t = 0; t < N; t++) {
    float h = 0.0f, v;
    if (lane_change) {
      /* One sine period of heading between steps 15 and 45: a lane change to the left. */
      v = 22.0f;
      if (t >= 15 && t < 45) h = 0.12f * sinf(6.2831853f * (float)(t - 15) / 30.0f);
    } else {
      v = 20.0f + 0.1f * (float)t; /* accelerating 1 m/s^2 */
    }
    states[t][0] = x;
    states[t][1] = y;
    states[t][2] = h;
    states[t][3] = v;
    x += v * cosf(h) * DT;
    y += v * sinf(h) * DT;
  }
}

/* Per-step features: speed deviation from 25 m/s squared, squared distance to the nearest lane
 * centre (lanes at y = 0 and y = 4 m), heading squared. */
static void features(float states[N][4], float phi[N][NF]) {
  int t;
  for (t = 0; t < N; t++) {
    float dv = states[t][3] - 25.0f, y = states[t][1];
    float d0 = y * y, d1 = (y - 4.0f) * (y - 4.0f);
    phi[t][0] = dv * dv;
    phi[t][1] = d0 < d1 ? d0 : d1;
    phi[t][2] = states[t][2] * states[t][2];
  }
}

/* Independent validity check of the speed and heading range criteria on one segment
 * (headings here stay far from +-pi, so no unwrapping is needed). */
static int valid_in_c(float s[N][4], uint32_t start, uint32_t end, const consim_segment_config_t *c) {
  float vmin = s[start][3], vmax = vmin, hmin = s[start][2], hmax = hmin;
  uint32_t t;
  for (t = start; t < end; t++) {
    if (s[t][3] < vmin) vmin = s[t][3];
    if (s[t][3] > vmax) vmax = s[t][3];
    if (s[t][2] < hmin) hmin = s[t][2];
    if (s[t][2] > hmax) hmax = s[t][2];
  }
  return vmax - vmin <= c->epsilon[CONSIM_ATTRIBUTE_SPEED] + 1e-6f &&
         hmax - hmin <= c->epsilon[CONSIM_ATTRIBUTE_HEADING] + 1e-6f;
}

static float a[N][4], b[N][4], phi_a[N][NF], phi_b[N][NF];

/* Segments the pair under *cfg, prints the segments and psi_k, checks the common invariants,
 * and returns the number of segments; *bad_a and *bad_b receive the number of segments that
 * break the criterion actually used (the tolerances after any relaxation) on A and B. */
static size_t run(const char *name, const consim_segment_config_t *cfg, uint32_t *ends, size_t *bad_a,
                  size_t *bad_b) {
  static uint32_t work[CONSIM_SEGMENT_WORK_LEN(N, 8)];
  size_t n_seg = 0, k;
  consim_segment_config_t used = *cfg;
  float eps[3], psi[MAXSEG * NF], psi_sum[NF] = {0, 0, 0}, psi_total[NF] = {0, 0, 0};
  size_t work_len = consim_segment_work_len(N, cfg->min_length);
  consim_status_t st;
  int f, t;
  CHECK(work_len <= sizeof work / sizeof work[0], "workspace");
  st = consim_segment_pair(&a[0][0], &b[0][0], N, DT, cfg, work, work_len, ends, MAXSEG, &n_seg, eps, 3);
  CHECK(st == CONSIM_STATUS_OK, "%s: status %s", name, consim_status_str(st));
  if (st != CONSIM_STATUS_OK) return 0;
  st = consim_segment_psi(ends, n_seg, &phi_a[0][0], &phi_b[0][0], N, NF, psi, MAXSEG * NF);
  CHECK(st == CONSIM_STATUS_OK, "psi status %s", consim_status_str(st));
  for (f = 0; f < 3; f++) {
    CHECK(cfg->epsilon[f] < 0.0f ? eps[f] == -1.0f : eps[f] >= cfg->epsilon[f], "eps used %d", f);
    used.epsilon[f] = eps[f];
  }
  *bad_a = *bad_b = 99;
  CHECK(consim_segment_count_invalid(&a[0][0], N, DT, &used, ends, n_seg, bad_a) == CONSIM_STATUS_OK, "count A");
  CHECK(consim_segment_count_invalid(&b[0][0], N, DT, &used, ends, n_seg, bad_b) == CONSIM_STATUS_OK, "count B");
  printf("%s: %zu segments (eps used: speed %.3f m/s, heading %.4f rad), invalid on A: %zu, on B: %zu\n",
         name, n_seg, (double)eps[0], (double)eps[1], *bad_a, *bad_b);
  for (k = 0; k < n_seg; k++) {
    uint32_t start = k == 0 ? 0u : ends[k - 1];
    printf("  segment %zu: steps [%2u, %2u)  psi = [%9.3f %9.3f %8.5f]  valid A:%d B:%d\n", k, (unsigned)start,
           (unsigned)ends[k], (double)psi[k * NF], (double)psi[k * NF + 1], (double)psi[k * NF + 2],
           valid_in_c(a, start, ends[k], &used), valid_in_c(b, start, ends[k], &used));
    /* The library's count and the independent C check agree segment by segment in total. */
    CHECK(ends[k] > start, "ends increase");
    CHECK(ends[k] - start >= cfg->min_length, "min length");
    for (f = 0; f < NF; f++) psi_sum[f] += psi[k * NF + f];
  }
  CHECK(n_seg > 0 && ends[n_seg - 1] == N, "last end is N");
  {
    size_t c_bad_a = 0, c_bad_b = 0;
    for (k = 0; k < n_seg; k++) {
      uint32_t start = k == 0 ? 0u : ends[k - 1];
      c_bad_a += !valid_in_c(a, start, ends[k], &used);
      c_bad_b += !valid_in_c(b, start, ends[k], &used);
    }
    CHECK(c_bad_a == *bad_a && c_bad_b == *bad_b, "C check %zu/%zu vs library %zu/%zu", c_bad_a, c_bad_b, *bad_a,
          *bad_b);
  }
  for (t = 0; t < N; t++)
    for (f = 0; f < NF; f++) psi_total[f] += phi_a[t][f] - phi_b[t][f];
  for (f = 0; f < NF; f++)
    CHECK(fabsf(psi_sum[f] - psi_total[f]) <= 1e-3f * (1.0f + fabsf(psi_total[f])),
          "sum of psi_k %g != psi %g", (double)psi_sum[f], (double)psi_total[f]);
  return n_seg;
}

int main(void) {
  consim_segment_config_t cfg;
  uint32_t ends[MAXSEG], ends2[MAXSEG], before[MAXSEG];
  size_t k_joint, k_thesis, k_min, k_max, n_seg = 12345, bad_a, bad_b;
  size_t k_alone_a = 0, k_alone_b = 0;
  float eps_short[1] = {7.0f};
  consim_status_t st;

  memset(ends, 0, sizeof ends);
  memset(ends2, 0, sizeof ends2);
  build(a, 0);
  build(b, 1);
  features(a, phi_a);
  features(b, phi_b);

  cfg.epsilon[CONSIM_ATTRIBUTE_SPEED] = 1.0f;    /* m/s */
  cfg.epsilon[CONSIM_ATTRIBUTE_HEADING] = 0.03f; /* rad */
  cfg.epsilon[CONSIM_ATTRIBUTE_CURVATURE] = -1.0f; /* off */
  cfg.curvature_min_speed = CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED;
  cfg.min_length = 1;
  cfg.max_segments = 0;
  cfg.mode = CONSIM_SEGMENT_MODE_JOINT;

  /* Joint greedy: every segment valid on both trajectories. */
  k_joint = run("joint", &cfg, ends, &bad_a, &bad_b);
  CHECK(bad_a == 0 && bad_b == 0, "joint segments must be valid on both");

  /* Each trajectory alone (pair with itself), to compare with the thesis rule. */
  CHECK(consim_segment_pair(&a[0][0], &a[0][0], N, DT, &cfg, NULL, 0, ends2, MAXSEG, &k_alone_a, NULL, 0) ==
            CONSIM_STATUS_OK, "A alone");
  CHECK(consim_segment_pair(&b[0][0], &b[0][0], N, DT, &cfg, NULL, 0, ends2, MAXSEG, &k_alone_b, NULL, 0) ==
            CONSIM_STATUS_OK, "B alone");
  printf("A alone: %zu segments, B alone: %zu segments\n", k_alone_a, k_alone_b);

  /* The thesis' rule: cuts of the trajectory with more segments. */
  cfg.mode = CONSIM_SEGMENT_MODE_THESIS_RULE;
  k_thesis = run("thesis rule", &cfg, ends2, &bad_a, &bad_b);
  CHECK(k_thesis == (k_alone_a >= k_alone_b ? k_alone_a : k_alone_b), "thesis count = max(kA, kB)");
  CHECK(k_alone_a >= k_alone_b ? bad_a == 0 : bad_b == 0, "thesis cuts valid on their own trajectory");
  printf("thesis rule breaks the criterion on the other trajectory in %zu of %zu segments\n",
         k_alone_a >= k_alone_b ? bad_b : bad_a, k_thesis);
  CHECK(k_joint >= k_thesis, "joint count %zu >= thesis count %zu", k_joint, k_thesis);

  /* Minimum length 8 steps (exact DP) in joint mode. */
  cfg.mode = CONSIM_SEGMENT_MODE_JOINT;
  cfg.min_length = 8;
  cfg.max_segments = MAXSEG; /* relax epsilon if 8-step segments are infeasible */
  k_min = run("joint, min length 8", &cfg, ends2, &bad_a, &bad_b);
  CHECK(bad_a == 0 && bad_b == 0, "min-length segments valid under the relaxed tolerances");
  CHECK(k_min >= 1 && k_min <= N / 8, "min-length count %zu", k_min);

  /* At most 2 segments: epsilon relaxed by bisection. */
  cfg.min_length = 1;
  cfg.max_segments = 2;
  k_max = run("joint, at most 2 segments", &cfg, ends2, &bad_a, &bad_b);
  CHECK(bad_a == 0 && bad_b == 0, "max-count segments valid under the relaxed tolerances");
  CHECK(k_max >= 1 && k_max <= 2, "max-segments count %zu", k_max);

  /* Workspace macro equals the function. */
  CHECK(CONSIM_SEGMENT_WORK_LEN(148, 3) == consim_segment_work_len(148, 3), "work macro");
  CHECK(CONSIM_SEGMENT_WORK_LEN(148, 1) == consim_segment_work_len(148, 1), "work macro L=1");

  /* Errors leave the outputs unchanged. */
  cfg.max_segments = 0;
  memcpy(before, ends, sizeof ends);
  a[7][2] = (float)NAN;
  st = consim_segment_pair(&a[0][0], &b[0][0], N, DT, &cfg, NULL, 0, ends, MAXSEG, &n_seg, NULL, 0);
  CHECK(st == CONSIM_STATUS_NON_FINITE, "NaN state: %s", consim_status_str(st));
  a[7][2] = 0.0f;
  st = consim_segment_pair(&a[0][0], &b[0][0], N, DT, &cfg, NULL, 0, ends, 1, &n_seg, NULL, 0);
  CHECK(st == CONSIM_STATUS_BUFFER_TOO_SMALL, "short ends: %s", consim_status_str(st));
  st = consim_segment_pair(&a[0][0], &b[0][0], N, DT, &cfg, NULL, 0, ends, MAXSEG, &n_seg, eps_short, 1);
  CHECK(st == CONSIM_STATUS_DIMENSION_MISMATCH && eps_short[0] == 7.0f, "epsilon_len 1: %s",
        consim_status_str(st));
  cfg.mode = 7;
  st = consim_segment_pair(&a[0][0], &b[0][0], N, DT, &cfg, NULL, 0, ends, MAXSEG, &n_seg, NULL, 0);
  CHECK(st == CONSIM_STATUS_UNKNOWN_ENUM, "bad mode: %s", consim_status_str(st));
  cfg.mode = CONSIM_SEGMENT_MODE_JOINT;
  cfg.min_length = 4;
  st = consim_segment_pair(&a[0][0], &b[0][0], N, DT, &cfg, NULL, 0, ends, MAXSEG, &n_seg, NULL, 0);
  CHECK(st == CONSIM_STATUS_BUFFER_TOO_SMALL, "missing workspace: %s", consim_status_str(st));
  cfg.min_length = 1;
  st = consim_segment_pair(&a[0][0], &b[0][0], 0, DT, &cfg, NULL, 0, ends, MAXSEG, &n_seg, NULL, 0);
  CHECK(st == CONSIM_STATUS_EMPTY, "zero steps: %s", consim_status_str(st));
  st = consim_segment_pair(&a[0][0], &b[0][0], N, -DT, &cfg, NULL, 0, ends, MAXSEG, &n_seg, NULL, 0);
  CHECK(st == CONSIM_STATUS_INVALID_ARGUMENT, "negative dt: %s", consim_status_str(st));
  CHECK(n_seg == 12345 && memcmp(before, ends, sizeof ends) == 0, "outputs unchanged on error");

  printf("%s: %d failure(s)\n", failures ? "FAILED" : "segments ok", failures);
  return failures ? 1 : 0;
}
