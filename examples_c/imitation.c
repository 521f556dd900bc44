/* imitation.c: the expert distribution (thesis eq. 4.7) and the Gaussian KL of the imitation
 * cost (eq. 4.9) through the C API, checked against direct computations:
 *   - consim_expert_stats_compute on demonstrations with a known mean and spread, against a
 *     two-pass computation in double, with the covariance floor on the diagonal;
 *   - consim_imitation_kl: identical Gaussians give 0, the 1-D case by hand, the gradient
 *     against central differences of the KL itself;
 *   - bad input (NaN, fewer than two demonstrations, wrong lengths, NULL, a dimension beyond
 *     CONSIM_IMITATION_MAX_DIM, a singular covariance) gives an error and writes nothing;
 *   - a short imitation loop (Algorithm 3, consim_imitation_learn) on overtaking in a tiny
 *     configuration (H = 12, K = 8, model 7-16-16-10, policy 5-8-8-2, 3 iterations; it runs
 *     under valgrind): the KL per iteration is printed; the last report's KL is recomputed
 *     here by driving the final policy (consim_policy_act) in the same ConSim episodes and
 *     summing consim_imitation_kl over the steps; a second run from the same seed gives the
 *     same bits; bad settings change nothing. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"

#define N 6
#define T 4
#define D 3


/* The imitation loop, tiny: overtaking cut to LH steps. */
#define LH 12
#define LD 5
#define LN 6
#define LE 3
#define LIT 3
#define LCAP 400

static float g_demos[LN * (LH + 1) * LD];
static float g_em[(LH + 1) * LD], g_ec[(LH + 1) * LD * LD];
static float g_ep[LE * (LH + 1) * LD], g_pm[(LH + 1) * LD], g_pc[(LH + 1) * LD * LD];
static union {
  uint64_t align;
  unsigned char bytes[CONSIM_WORLD_FOOTPRINT];
} g_world_mem;
static union {
  uint64_t align;
  unsigned char bytes[CONSIM_BNN_FOOTPRINT(LD, 2, 16, 2, LCAP, 32, 8)];
} g_bnn_mem;
static union {
  uint64_t align;
  unsigned char bytes[CONSIM_POLICY_FOOTPRINT(LD, 2, 8, 2)];
} g_pol_mem;
static unsigned char g_saved[2][CONSIM_POLICY_SAVE_BYTES(LD, 2, 8, 2)];

/* One run of the loop from fresh objects; returns 0 on a library error. */
static int run_loop(consim_imitation_report_t *rep, unsigned char *saved, consim_world_t **ow,
                    consim_policy_t **op) {
  consim_world_config_t wc;
  consim_expert_config_t ex;
  consim_bnn_config_t bc;
  consim_rollout_config_t rc;
  consim_policy_config_t pc;
  consim_imitation_config_t ic;
  consim_world_t *w = NULL;
  consim_bnn_t *bnn = NULL;
  consim_rollout_t *ro = NULL;
  consim_policy_t *pol = NULL;
  size_t bytes = 0, floats = 0, written = 0, i;
  uint32_t early = 0;
  float m[LD], sd[LD];
  void *ro_mem;
  float *work;
  int a;
  consim_status_t s;

  memset(&wc, 0, sizeof wc);
  wc.scenario = CONSIM_SCENARIO_OVERTAKING;
  wc.horizon = LH;
  if (consim_world_init(g_world_mem.bytes, sizeof g_world_mem.bytes, &wc, 1, &w) !=
          CONSIM_STATUS_OK ||
      consim_expert_default_config(CONSIM_SCENARIO_OVERTAKING, &ex) != CONSIM_STATUS_OK)
    return 0;
  ex.accel_noise = 0.3f;
  CHECK_STATUS(consim_imitation_demonstrate(w, &ex, LN, 100, g_demos, sizeof g_demos / 4, &early),
               CONSIM_STATUS_OK);
  CHECK_STATUS(consim_expert_stats_compute(g_demos, sizeof g_demos / 4, LN, LH + 1, LD, 1e-3f,
                                           g_em, sizeof g_em / 4, g_ec, sizeof g_ec / 4),
               CONSIM_STATUS_OK);
  /* The policy's input scaling: pooled mean and spread of the demonstrations. */
  for (a = 0; a < LD; a++) {
    double mu = 0.0, v = 0.0;
    for (i = 0; i < LN * (LH + 1); i++) mu += g_demos[i * LD + (size_t)a];
    mu /= LN * (LH + 1);
    for (i = 0; i < LN * (LH + 1); i++)
      v += (g_demos[i * LD + (size_t)a] - mu) * (g_demos[i * LD + (size_t)a] - mu);
    v = sqrt(v / (LN * (LH + 1)));
    m[a] = (float)mu;
    sd[a] = (float)(v > 0.1 ? v : 0.1);
  }
  if (consim_bnn_config_default(LD, 2, 16, 2, LCAP, &bc) != CONSIM_STATUS_OK) return 0;
  bc.batch = 32;
  bc.max_samples = 8;
  bc.seed = 3;
  rc.particles = 8;
  rc.horizon = LH;
  rc.policy_depth = 2;
  rc.policy_hidden[0] = rc.policy_hidden[1] = rc.policy_hidden[2] = rc.policy_hidden[3] = 8;
  rc.policy_dropout = 0.0f;
  rc.jitter = 1e-6f;
  rc.jitter_tries = 6;
  rc.seed = 4;
  if (consim_bnn_init(g_bnn_mem.bytes, sizeof g_bnn_mem.bytes, &bc, &bnn) != CONSIM_STATUS_OK ||
      consim_rollout_footprint(&bc, &rc, &bytes) != CONSIM_STATUS_OK)
    return 0;
  ro_mem = malloc(bytes);
  if (ro_mem == NULL || consim_rollout_init(ro_mem, bytes, &bc, &rc, &ro) != CONSIM_STATUS_OK)
    return 0;
  if (consim_policy_config_default(LD, 2, 8, 2, &pc) != CONSIM_STATUS_OK ||
      consim_policy_init(g_pol_mem.bytes, sizeof g_pol_mem.bytes, &pc, &pol) != CONSIM_STATUS_OK)
    return 0;
  CHECK_STATUS(consim_policy_set_input_scale(pol, m, sd, LD), CONSIM_STATUS_OK);
  if (consim_imitation_config_default(LIT, &ic) != CONSIM_STATUS_OK) return 0;
  ic.random_episodes = 4;
  ic.train_steps = 40;
  ic.policy_iterations = 4;
  ic.eval_episodes = LE;
  ic.tape_segment = 4; /* checkpointing: 3 segments of 4 steps */
  ic.seed = 9;
  CHECK_STATUS(consim_imitation_work_floats(ro, pol, &ic, &floats), CONSIM_STATUS_OK);
  work = (float *)malloc(floats * sizeof(float));
  if (work == NULL) return 0;
  /* Bad settings and sizes: an error, nothing changed (the policy's bytes compared). */
  {
    unsigned char before[sizeof g_pol_mem.bytes];
    consim_imitation_config_t bad = ic;
    memcpy(before, g_pol_mem.bytes, sizeof before);
    bad.learning_rate = NAN;
    CHECK_STATUS(consim_imitation_learn(w, bnn, ro, pol, g_em, sizeof g_em / 4, g_ec,
                                        sizeof g_ec / 4, &bad, work, floats, rep, LIT + 1),
                 CONSIM_STATUS_NON_FINITE);
    bad = ic;
    bad.eval_episodes = 1;
    CHECK_STATUS(consim_imitation_learn(w, bnn, ro, pol, g_em, sizeof g_em / 4, g_ec,
                                        sizeof g_ec / 4, &bad, work, floats, rep, LIT + 1),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_imitation_learn(w, bnn, ro, pol, g_em, sizeof g_em / 4 - 1, g_ec,
                                        sizeof g_ec / 4, &ic, work, floats, rep, LIT + 1),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_imitation_learn(w, bnn, ro, pol, g_em, sizeof g_em / 4, g_ec,
                                        sizeof g_ec / 4, &ic, work, floats, rep, LIT),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_imitation_learn(w, bnn, ro, pol, g_em, sizeof g_em / 4, g_ec,
                                        sizeof g_ec / 4, &ic, work, floats - 1, rep, LIT + 1),
                 CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK(memcmp(before, g_pol_mem.bytes, sizeof before) == 0);
  }
  s = consim_imitation_learn(w, bnn, ro, pol, g_em, sizeof g_em / 4, g_ec, sizeof g_ec / 4, &ic,
                             work, floats, rep, LIT + 1);
  CHECK_STATUS(s, CONSIM_STATUS_OK);
  CHECK_STATUS(consim_policy_save(pol, saved, sizeof g_saved[0], &written), CONSIM_STATUS_OK);
  free(work);
  CHECK_STATUS(consim_rollout_deinit(ro), CONSIM_STATUS_OK);
  free(ro_mem);
  CHECK_STATUS(consim_bnn_deinit(bnn), CONSIM_STATUS_OK);
  *ow = w;
  *op = pol;
  return s == CONSIM_STATUS_OK;
}

static void imitation_loop(void) {
  consim_imitation_report_t rep[2][LIT + 1];
  consim_world_t *w = NULL;
  consim_policy_t *pol = NULL;
  size_t it, ep, t, n;
  uint32_t done;
  double kl_sum = 0.0;
  float obs[CONSIM_OBSERVATION_MAX], u[2];
  if (!run_loop(rep[0], g_saved[0], &w, &pol)) {
    CHECK(0);
    return;
  }
  for (it = 0; it <= LIT; it++) {
    printf("imitation loop, iteration %u: KL(env) %.1f  KL(model) %.1f  position error %.2f m  "
           "completed %u/%d  collided %u  transitions %u%s\n",
           (unsigned)it, (double)rep[0][it].kl_env, (double)rep[0][it].kl_model,
           (double)rep[0][it].position_error, (unsigned)rep[0][it].completed, LE,
           (unsigned)rep[0][it].collided, (unsigned)rep[0][it].transitions,
           rep[0][it].optimisation_failed ? " (optimisation failed)" : "");
    CHECK(isfinite(rep[0][it].kl_env) && rep[0][it].kl_env >= 0.0f);
    CHECK(rep[0][it].completed + rep[0][it].collided <= LE);
    if (it > 0) CHECK(rep[0][it].transitions >= rep[0][it - 1].transitions);
  }
  /* The last report's KL, recomputed: the final policy in the same LE episodes (world seeds
   * seed + 2000000 + LIT·LE + ep), their moments, and the KL summed over steps 0..H. */
  for (ep = 0; ep < LE; ep++) {
    float *row = g_ep + ep * (LH + 1) * LD;
    CHECK_STATUS(consim_world_reset(w, 9u + 2000000u + LIT * LE + ep), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_observation(w, obs, CONSIM_OBSERVATION_MAX, &n), CONSIM_STATUS_OK);
    done = 0;
    for (t = 0; t <= LH; t++) {
      if (t > 0 && !done) {
        CHECK_STATUS(consim_policy_act(pol, obs, LD, u, 2), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_world_step(w, u, 2, obs, CONSIM_OBSERVATION_MAX, &n, &done),
                     CONSIM_STATUS_OK);
      }
      memcpy(row + t * LD, obs, LD * sizeof(float));
    }
  }
  CHECK_STATUS(consim_expert_stats_compute(g_ep, sizeof g_ep / 4, LE, LH + 1, LD, 1e-3f, g_pm,
                                           sizeof g_pm / 4, g_pc, sizeof g_pc / 4),
               CONSIM_STATUS_OK);
  for (t = 0; t <= LH; t++) {
    float kl = 0.0f;
    CHECK_STATUS(consim_imitation_kl(g_em + t * LD, g_ec + t * LD * LD, g_pm + t * LD,
                                     g_pc + t * LD * LD, LD, &kl, NULL, 0, NULL, 0),
                 CONSIM_STATUS_OK);
    kl_sum += kl;
  }
  CHECK(fabs(kl_sum - rep[0][LIT].kl_env) <= 1e-3 * (1.0 + kl_sum));
  printf("last KL(env) %.3f recomputed through consim_policy_act and consim_imitation_kl: %.3f\n",
         (double)rep[0][LIT].kl_env, kl_sum);
  CHECK_STATUS(consim_world_deinit(w), CONSIM_STATUS_OK);
  CHECK_STATUS(consim_policy_deinit(pol), CONSIM_STATUS_OK);
  /* Same seed, same bits. */
  if (run_loop(rep[1], g_saved[1], &w, &pol)) {
    CHECK(memcmp(rep[0], rep[1], sizeof rep[0]) == 0);
    CHECK(memcmp(g_saved[0], g_saved[1], sizeof g_saved[0]) == 0);
    printf("a second run from the same seed: the same reports and policy, bit for bit\n");
    CHECK_STATUS(consim_world_deinit(w), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_deinit(pol), CONSIM_STATUS_OK);
  } else {
    CHECK(0);
  }
}

int main(void) {
  float states[N * T * D];
  float means[T * D], covs[T * D * D];
  int i, t, a, b;
  /* Demonstration i, step t, dimension a: 100 t + 10 a + a deterministic spread. */
  for (i = 0; i < N; i++)
    for (t = 0; t < T; t++)
      for (a = 0; a < D; a++)
        states[(i * T + t) * D + a] =
            100.0f * (float)t + 10.0f * (float)a + 0.5f * (float)((i * 7 + a * 3 + t) % 5);
  CHECK_STATUS(consim_expert_stats_compute(states, N * T * D, N, T, D, 0.01f, means, T * D,
                                           covs, T * D * D),
               CONSIM_STATUS_OK);
  for (t = 0; t < T; t++) {
    double m[D];
    for (a = 0; a < D; a++) {
      m[a] = 0.0;
      for (i = 0; i < N; i++) m[a] += states[(i * T + t) * D + a] / (double)N;
      CHECK(fabs(means[t * D + a] - m[a]) < 1e-3);
    }
    for (a = 0; a < D; a++)
      for (b = 0; b < D; b++) {
        double s = 0.0;
        for (i = 0; i < N; i++)
          s += (states[(i * T + t) * D + a] - m[a]) * (states[(i * T + t) * D + b] - m[b]);
        s = s / (N - 1) + (a == b ? 0.01 : 0.0);
        CHECK(fabs(covs[(t * D + a) * D + b] - s) < 1e-3);
      }
  }
  printf("expert statistics: %d steps of %d demonstrations match a two-pass computation\n", T,
         N);

  /* Bad input: nothing written. */
  {
    float keep[T * D];
    memcpy(keep, means, sizeof keep);
    states[5] = NAN;
    CHECK_STATUS(consim_expert_stats_compute(states, N * T * D, N, T, D, 0.0f, means, T * D,
                                             covs, T * D * D),
                 CONSIM_STATUS_NON_FINITE);
    states[5] = 1.0f;
    CHECK_STATUS(consim_expert_stats_compute(states, T * D, 1, T, D, 0.0f, means, T * D, covs,
                                             T * D * D),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_expert_stats_compute(states, N * T * D - 1, N, T, D, 0.0f, means,
                                             T * D, covs, T * D * D),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_expert_stats_compute(NULL, N * T * D, N, T, D, 0.0f, means, T * D, covs,
                                             T * D * D),
                 CONSIM_STATUS_NULL_POINTER);
    CHECK(memcmp(keep, means, sizeof keep) == 0);
  }

  /* KL of identical Gaussians is 0. */
  {
    float kl = -1.0f, gm[D], gs[D * D];
    CHECK_STATUS(consim_imitation_kl(means, covs, means, covs, D, &kl, gm, D, gs, D * D),
                 CONSIM_STATUS_OK);
    CHECK(fabsf(kl) < 1e-4f);
    printf("KL of identical Gaussians: %g\n", (double)kl);
  }
  /* 1-D by hand: KL(N(0, 1) || N(1, 4)) = ln 2 - 1/4; dKL/dmu1 = 1/4, dKL/dvar1 = 1/16. */
  {
    float m0 = 0.0f, s0 = 1.0f, m1 = 1.0f, s1 = 4.0f, kl, gm, gs;
    CHECK_STATUS(consim_imitation_kl(&m0, &s0, &m1, &s1, 1, &kl, &gm, 1, &gs, 1),
                 CONSIM_STATUS_OK);
    CHECK(fabs(kl - (log(2.0) - 0.25)) < 1e-6);
    CHECK(fabsf(gm - 0.25f) < 1e-6f && fabsf(gs - 0.0625f) < 1e-6f);
    printf("KL(N(0,1) || N(1,4)) = %.6f (by hand %.6f)\n", (double)kl, log(2.0) - 0.25);
  }
  /* Gradient against central differences (step 0 against step 1 of the statistics). */
  {
    float kl, gm[D], gs[D * D], mu1[D], c1[D * D];
    float *m0 = means, *c0 = covs;
    memcpy(mu1, means + D, sizeof mu1);
    memcpy(c1, covs + D * D, sizeof c1);
    for (a = 0; a < D; a++) mu1[a] -= 99.0f; /* near the expert, so the KL is moderate */
    CHECK_STATUS(consim_imitation_kl(m0, c0, mu1, c1, D, &kl, gm, D, gs, D * D),
                 CONSIM_STATUS_OK);
    for (a = 0; a < D; a++) {
      float h = 1e-2f, kp, km, save = mu1[a];
      mu1[a] = save + h;
      CHECK_STATUS(consim_imitation_kl(m0, c0, mu1, c1, D, &kp, NULL, 0, NULL, 0), CONSIM_STATUS_OK);
      mu1[a] = save - h;
      CHECK_STATUS(consim_imitation_kl(m0, c0, mu1, c1, D, &km, NULL, 0, NULL, 0), CONSIM_STATUS_OK);
      mu1[a] = save;
      CHECK(fabsf((kp - km) / (2.0f * h) - gm[a]) < 2e-2f * (1.0f + fabsf(gm[a])));
    }
    for (a = 0; a < D; a++) {
      float h = 1e-3f, kp, km, save = c1[a * D + a];
      c1[a * D + a] = save + h;
      CHECK_STATUS(consim_imitation_kl(m0, c0, mu1, c1, D, &kp, NULL, 0, NULL, 0), CONSIM_STATUS_OK);
      c1[a * D + a] = save - h;
      CHECK_STATUS(consim_imitation_kl(m0, c0, mu1, c1, D, &km, NULL, 0, NULL, 0), CONSIM_STATUS_OK);
      c1[a * D + a] = save;
      CHECK(fabsf((kp - km) / (2.0f * h) - gs[a * D + a]) <
            5e-2f * (1.0f + fabsf(gs[a * D + a])));
    }
    printf("KL %.4f; its gradient matches central differences\n", (double)kl);
  }
  /* Bad input for the KL. */
  {
    float kl = 7.0f, gm[D], sing[D * D], big[9 * 9], bm[9];
    memset(sing, 0, sizeof sing);
    memset(big, 0, sizeof big);
    memset(bm, 0, sizeof bm);
    CHECK_STATUS(consim_imitation_kl(means, covs, means, sing, D, &kl, NULL, 0, NULL, 0),
                 CONSIM_STATUS_NOT_POSITIVE_DEFINITE);
    CHECK_STATUS(consim_imitation_kl(bm, big, bm, big, 9, &kl, NULL, 0, NULL, 0),
                 CONSIM_STATUS_CAPACITY_EXCEEDED);
    CHECK_STATUS(consim_imitation_kl(means, covs, means, covs, 0, &kl, NULL, 0, NULL, 0),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_imitation_kl(means, covs, means, covs, D, &kl, gm, D - 1, NULL, 0),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_imitation_kl(means, covs, means, covs, D, NULL, NULL, 0, NULL, 0),
                 CONSIM_STATUS_NULL_POINTER);
    CHECK(kl == 7.0f);
  }
  imitation_loop();
  printf("%d passed, %d failed\n", checks - failures, failures);
  return failures ? 1 : 0;
}
