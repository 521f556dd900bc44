/* reward_policy.c: driving from a learned reward (thesis section 6.2.3) through the C API,
 * consim_imitation_optimise_reward, on overtaking in a configuration small enough for valgrind
 * (H = 12 steps, K = 8 particles, model 7-16-16-10 trained on the scripted expert's and random
 * transitions, policy 5-8-8-2, 6 Adam steps, tape segment 4). Checked:
 *   - the returned cost J of the final policy is recomputed here from the rollout's particles
 *     (consim_rollout_particles) with consim_features_step: J = -(1/K) sum_k sum_t S_t w.phi_t,
 *     S_t = prod_{s<t} (1 - phi_col(x_s)) with the collision termination, S_t = 1 without;
 *   - the costs per step are finite;
 *   - a second run from the same policy and rollout gives the same bits;
 *   - bad input (unknown termination, NaN weights, wrong lengths, NULL, a short work buffer)
 *     gives its error status and leaves the policy's bytes unchanged. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"

#define H 12
#define D 5
#define K 8
#define CAP 400
#define STEPS 6

static union {
  uint64_t align;
  unsigned char bytes[CONSIM_WORLD_FOOTPRINT];
} g_world_mem;
static union {
  uint64_t align;
  unsigned char bytes[CONSIM_BNN_FOOTPRINT(D, 2, 16, 2, CAP, 32, 8)];
} g_bnn_mem;
static union {
  uint64_t align;
  unsigned char bytes[CONSIM_POLICY_FOOTPRINT(D, 2, 8, 2)];
} g_pol_mem, g_pol_start;

static consim_world_config_t g_wc;
static float g_npc[(H + 1) * 4];
static float g_particles[(H + 1) * K * D];
static const float W[CONSIM_FEATURES] = {-0.4f, 0.6f, -0.65f, 0.15f, -0.15f};

/* J = -(1/K) sum_k sum_{t=1..H} S_t w.phi(x_t^k, npc_t) from the rollout's particles, in
 * double; `ends` selects the collision termination. Returns NAN on a library error. */
static double cost_of_particles(consim_rollout_t *ro, int ends) {
  double j = 0.0;
  size_t k, t;
  float u0[2] = {0.0f, 0.0f};
  if (consim_rollout_particles(ro, g_particles, sizeof g_particles / 4) != CONSIM_STATUS_OK)
    return NAN;
  for (k = 0; k < K; k++) {
    double alive = 1.0;
    for (t = 1; t <= H; t++) {
      float phi[CONSIM_FEATURES];
      double r = 0.0;
      int f;
      if (consim_features_step(&g_wc, g_particles + (t * K + k) * D, 4, u0, 2, g_npc + t * 4, 4, phi,
                               CONSIM_FEATURES) != CONSIM_STATUS_OK)
        return NAN;
      for (f = 0; f < CONSIM_FEATURES; f++) r += (double)W[f] * (double)phi[f];
      j -= alive * r / K;
      if (ends) alive *= 1.0 - (double)phi[4];
    }
  }
  return j;
}

int main(void) {
  consim_expert_config_t ex;
  consim_bnn_config_t bc;
  consim_rollout_config_t rc;
  consim_policy_config_t pc;
  consim_imitation_config_t ic;
  consim_world_t *w = NULL;
  consim_bnn_t *bnn = NULL;
  consim_rollout_t *ro = NULL;
  consim_policy_t *pol = NULL;
  float ego[H * 4], acts[H * 2], npc_rec[H * 4], obs[CONSIM_OBSERVATION_MAX];
  float x[H * D], xn[H * D], m0[D], c0[D * D], sc_m[D], sc_s[D];
  float costs[2][STEPS], j[2] = {0.0f, 0.0f}, loss = 0.0f;
  size_t steps = 0, bytes = 0, floats = 0, n = 0, i, t;
  unsigned char *ro_mem, *ro_start;
  float *work;
  uint32_t done = 0;
  unsigned rnd = 12345u;
  int run, a;
  double recomputed;

  /* The world (overtaking, no start jitter: the NPC's recorded path is the one it drives). */
  memset(&g_wc, 0, sizeof g_wc);
  g_wc.scenario = CONSIM_SCENARIO_OVERTAKING;
  g_wc.horizon = H;
  g_wc.flags = CONSIM_WORLD_NO_JITTER;
  /* [x, y, θ, v, d_npc]: the NPC keeps y = 0, a constant input the model could not scale. */
  g_wc.observation = CONSIM_OBSERVATION_NPC_DISTANCE;
  CHECK_STATUS(consim_world_init(g_world_mem.bytes, sizeof g_world_mem.bytes, &g_wc, 1, &w),
               CONSIM_STATUS_OK);
  CHECK_STATUS(consim_expert_default_config(CONSIM_SCENARIO_OVERTAKING, &ex), CONSIM_STATUS_OK);
  if (w == NULL) return 1;
  /* The NPC's path under the scripted expert, steps 0..H, and the expert's transitions. */
  CHECK_STATUS(consim_world_reset(w, 0), CONSIM_STATUS_OK);
  CHECK_STATUS(consim_world_observation(w, obs, CONSIM_OBSERVATION_MAX, &n), CONSIM_STATUS_OK);
  CHECK(n == D);
  memcpy(m0, obs, sizeof m0);
  CHECK_STATUS(consim_world_state(w, ego, 4, g_npc, 4), CONSIM_STATUS_OK);
  CHECK_STATUS(consim_world_run_expert(w, &ex, 0, ego, sizeof ego / 4, acts, sizeof acts / 4,
                                       npc_rec, sizeof npc_rec / 4, &steps),
               CONSIM_STATUS_OK);
  CHECK(steps == H);
  memcpy(g_npc + 4, npc_rec, sizeof npc_rec);
  /* The expert's transitions: its actions replayed from the same start. */
  CHECK_STATUS(consim_world_reset(w, 0), CONSIM_STATUS_OK);
  for (t = 0; t < H; t++) {
    memcpy(x + t * D, t == 0 ? m0 : xn + (t - 1) * D, D * sizeof(float));
    CHECK_STATUS(consim_world_step(w, acts + 2 * t, 2, obs, CONSIM_OBSERVATION_MAX, &n, &done),
                 CONSIM_STATUS_OK);
    memcpy(xn + t * D, obs, D * sizeof(float));
  }
  if (consim_bnn_config_default(D, 2, 16, 2, CAP, &bc) != CONSIM_STATUS_OK) return 1;
  bc.batch = 32;
  bc.max_samples = 8;
  bc.seed = 3;
  CHECK_STATUS(consim_bnn_init(g_bnn_mem.bytes, sizeof g_bnn_mem.bytes, &bc, &bnn),
               CONSIM_STATUS_OK);
  if (bnn == NULL) return 1;
  CHECK_STATUS(consim_bnn_add_transitions(bnn, x, sizeof x / 4, acts, sizeof acts / 4, xn,
                                          sizeof xn / 4),
               CONSIM_STATUS_OK);
  /* Random actions (an LCG) for three more episodes. */
  for (run = 0; run < 3; run++) {
    CHECK_STATUS(consim_world_reset(w, 10u + (unsigned)run), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_observation(w, obs, CONSIM_OBSERVATION_MAX, &n), CONSIM_STATUS_OK);
    done = 0;
    for (t = 0; t < H && !done; t++) {
      float u[2], before[CONSIM_OBSERVATION_MAX];
      for (a = 0; a < 2; a++) {
        rnd = rnd * 1103515245u + 12345u;
        u[a] = ((float)((rnd >> 8) & 0xffffu) / 65535.0f - 0.5f) * (a == 0 ? 0.8f : 5.0f);
      }
      memcpy(before, obs, sizeof before);
      CHECK_STATUS(consim_world_step(w, u, 2, obs, CONSIM_OBSERVATION_MAX, &n, &done),
                   CONSIM_STATUS_OK);
      CHECK_STATUS(consim_bnn_add_transitions(bnn, before, D, u, 2, obs, D), CONSIM_STATUS_OK);
    }
  }
  CHECK_STATUS(consim_bnn_train(bnn, 600, &loss), CONSIM_STATUS_OK);
  printf("model trained on %d expert and random transitions: loss %.3f\n", H, (double)loss);

  memset(&rc, 0, sizeof rc);
  rc.particles = K;
  rc.horizon = H;
  rc.policy_depth = 2;
  rc.policy_hidden[0] = rc.policy_hidden[1] = rc.policy_hidden[2] = rc.policy_hidden[3] = 8;
  rc.policy_dropout = 0.0f;
  rc.jitter = 1e-6f;
  rc.jitter_tries = 6;
  rc.seed = 4;
  CHECK_STATUS(consim_rollout_footprint(&bc, &rc, &bytes), CONSIM_STATUS_OK);
  ro_mem = (unsigned char *)malloc(bytes);
  ro_start = (unsigned char *)malloc(bytes);
  if (ro_mem == NULL || ro_start == NULL) return 1;
  CHECK_STATUS(consim_rollout_init(ro_mem, bytes, &bc, &rc, &ro), CONSIM_STATUS_OK);
  CHECK_STATUS(consim_policy_config_default(D, 2, 8, 2, &pc), CONSIM_STATUS_OK);
  pc.action_low[0] = -0.785398f;
  pc.action_high[0] = 0.785398f;
  pc.action_low[1] = -5.0f;
  pc.action_high[1] = 5.0f;
  pc.seed = 9;
  CHECK_STATUS(consim_policy_init(g_pol_mem.bytes, sizeof g_pol_mem.bytes, &pc, &pol),
               CONSIM_STATUS_OK);
  if (ro == NULL || pol == NULL) return 1;
  for (a = 0; a < D; a++) {
    sc_m[a] = m0[a];
    sc_s[a] = a == 0 ? 10.0f : 1.0f;
  }
  CHECK_STATUS(consim_policy_set_input_scale(pol, sc_m, sc_s, D), CONSIM_STATUS_OK);
  memset(c0, 0, sizeof c0);
  for (a = 0; a < D; a++) c0[a * D + a] = 1e-2f;
  CHECK_STATUS(consim_imitation_config_default(1, &ic), CONSIM_STATUS_OK);
  ic.policy_iterations = STEPS;
  ic.learning_rate = 1e-2f;
  ic.tape_segment = 4;
  CHECK_STATUS(consim_imitation_optimise_reward_work_floats(ro, pol, &ic, &floats),
               CONSIM_STATUS_OK);
  work = (float *)malloc(floats * sizeof(float));
  if (work == NULL) return 1;
  printf("work buffer: %lu floats\n", (unsigned long)floats);

  /* Bad input: its status, nothing changed. */
  {
    float nan_w[CONSIM_FEATURES], keep = 7.0f;
    consim_imitation_config_t bad = ic;
    memcpy(nan_w, W, sizeof nan_w);
    nan_w[2] = NAN;
    memcpy(g_pol_start.bytes, g_pol_mem.bytes, sizeof g_pol_mem.bytes);
    /* The rollout's header holds padding the library leaves undefined (valgrind): its bytes
     * are restored below but not compared. */
    memcpy(ro_start, ro_mem, bytes);
#define OPT(wv, wl, nl, term, cfg, wk, cs, cl, out)                                            \
  consim_imitation_optimise_reward(w, bnn, ro, pol, wv, wl, g_npc, nl, m0, D, c0, D * D, term, \
                                   cfg, wk, work == (wk) ? floats : floats - 1, cs, cl, out)
    CHECK_STATUS(OPT(W, CONSIM_FEATURES, (H + 1) * 4, 7, &ic, work, NULL, 0, &keep),
                 CONSIM_STATUS_UNKNOWN_ENUM);
    CHECK_STATUS(OPT(nan_w, CONSIM_FEATURES, (H + 1) * 4, CONSIM_TERMINATION_COLLISION, &ic, work,
                     NULL, 0, &keep),
                 CONSIM_STATUS_NON_FINITE);
    CHECK_STATUS(OPT(W, CONSIM_FEATURES - 1, (H + 1) * 4, CONSIM_TERMINATION_COLLISION, &ic, work,
                     NULL, 0, &keep),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(OPT(W, CONSIM_FEATURES, (H + 1) * 4 - 1, CONSIM_TERMINATION_COLLISION, &ic, work,
                     NULL, 0, &keep),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(OPT(W, CONSIM_FEATURES, (H + 1) * 4, CONSIM_TERMINATION_COLLISION, &ic, work,
                     costs[0], STEPS - 1, &keep),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(OPT(NULL, CONSIM_FEATURES, (H + 1) * 4, CONSIM_TERMINATION_COLLISION, &ic, work,
                     NULL, 0, &keep),
                 CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(OPT(W, CONSIM_FEATURES, (H + 1) * 4, CONSIM_TERMINATION_COLLISION, &ic, work,
                     NULL, 0, NULL),
                 CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(OPT(W, CONSIM_FEATURES, (H + 1) * 4, CONSIM_TERMINATION_COLLISION, &ic,
                     work + 1, NULL, 0, &keep),
                 CONSIM_STATUS_BUFFER_TOO_SMALL);
    bad.learning_rate = NAN;
    CHECK_STATUS(OPT(W, CONSIM_FEATURES, (H + 1) * 4, CONSIM_TERMINATION_COLLISION, &bad, work,
                     NULL, 0, &keep),
                 CONSIM_STATUS_NON_FINITE);
    bad = ic;
    bad.policy_iterations = 0;
    CHECK_STATUS(OPT(W, CONSIM_FEATURES, (H + 1) * 4, CONSIM_TERMINATION_COLLISION, &bad, work,
                     NULL, 0, &keep),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK(keep == 7.0f);
    CHECK(memcmp(g_pol_start.bytes, g_pol_mem.bytes, sizeof g_pol_mem.bytes) == 0);
    printf("bad input: its status, the policy unchanged byte for byte\n");
  }

  for (run = 0; run < 2; run++) {
    /* Both runs start from the same policy and rollout bytes. */
    memcpy(g_pol_mem.bytes, g_pol_start.bytes, sizeof g_pol_mem.bytes);
    memcpy(ro_mem, ro_start, bytes);
    CHECK_STATUS(consim_imitation_optimise_reward(
                     w, bnn, ro, pol, W, CONSIM_FEATURES, g_npc, (H + 1) * 4, m0, D, c0, D * D,
                     CONSIM_TERMINATION_COLLISION, &ic, work, floats, costs[run], STEPS, &j[run]),
                 CONSIM_STATUS_OK);
  }
  for (i = 0; i < STEPS; i++) {
    printf("step %lu: J %.4f\n", (unsigned long)i, (double)costs[0][i]);
    CHECK(isfinite(costs[0][i]));
  }
  recomputed = cost_of_particles(ro, 1);
  printf("final J %.6f; recomputed from the particles with consim_features_step: %.6f "
         "(without termination %.6f)\n",
         (double)j[0], recomputed, cost_of_particles(ro, 0));
  CHECK(fabs(recomputed - j[0]) <= 1e-4 * (1.0 + fabs(recomputed)));
  CHECK(memcmp(costs[0], costs[1], sizeof costs[0]) == 0 && j[0] == j[1]);
  printf("a second run from the same start: the same costs and cost, bit for bit\n");

  free(work);
  CHECK_STATUS(consim_rollout_deinit(ro), CONSIM_STATUS_OK);
  free(ro_mem);
  free(ro_start);
  CHECK_STATUS(consim_policy_deinit(pol), CONSIM_STATUS_OK);
  CHECK_STATUS(consim_bnn_deinit(bnn), CONSIM_STATUS_OK);
  CHECK_STATUS(consim_world_deinit(w), CONSIM_STATUS_OK);
  printf("%d passed, %d failed\n", checks - failures, failures);
  return failures ? 1 : 0;
}
