/* segment_query: the segment-wise preference step of the thesis (sections 5.7-5.10) on ConSim
 * trajectories, through the C API only.
 *
 * Two expert trajectories of the overtaking scenario (a cautious and a hurried driving style)
 * are segmented jointly (speed and heading range criteria); for every segment it prints the
 * steps, psi_k = Phi_A,k - Phi_B,k and the information gain of asking about it under the prior
 * posterior; it picks the most informative segment (smart segment query, 5.10), lets a
 * simulated user answer every segment, and applies the K answers as one multiple-evidence
 * update (eq. 5.12). Checks: the psi_k add up to the whole psi, 0 <= I_k <= ln 2, the chosen
 * segment is the argmax, the joint information is within its bounds, and the posterior holds
 * K answers afterwards. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"

#define DIM CONSIM_FEATURES
#define MAX_STEPS 200
#define MAX_SEG 8
#define MIN_LENGTH 10u
#define SAMPLES 512u
#define CAPACITY 64u
#define DT 0.1f

typedef struct {
    float states[MAX_STEPS * 4], actions[MAX_STEPS * 2], npc[MAX_STEPS * 4];
    float phi[MAX_STEPS * DIM], total[DIM];
    size_t n;
} traj_t;

typedef union { uint64_t align; unsigned char bytes[CONSIM_WORLD_FOOTPRINT]; } world_mem_t;
typedef union { uint64_t align; unsigned char bytes[CONSIM_USER_FOOTPRINT]; } user_mem_t;
typedef union { uint64_t align; unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, SAMPLES, CAPACITY)]; } post_mem_t;

static world_mem_t world_mem;
static user_mem_t user_mem;
static post_mem_t post_mem;
static traj_t traj[2];
static uint32_t work[CONSIM_SEGMENT_WORK_LEN(MAX_STEPS, MIN_LENGTH)];

static const float W_TRUE[DIM] = {-0.4f, 0.6f, -0.65f, 0.15f, -0.15f};

static void drive(const consim_world_config_t *wc, consim_world_t *w, const consim_expert_config_t *style,
                  uint32_t seed, traj_t *t) {
    CHECK_STATUS(consim_world_reset(w, 7), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_run_expert(w, style, seed, t->states, MAX_STEPS * 4, t->actions, MAX_STEPS * 2,
                                         t->npc, MAX_STEPS * 4, &t->n),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_features_per_step(wc, t->states, MAX_STEPS * 4, t->actions, MAX_STEPS * 2, t->npc,
                                          MAX_STEPS * 4, t->n, t->phi, MAX_STEPS * DIM),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_features_sum(wc, t->states, MAX_STEPS * 4, t->actions, MAX_STEPS * 2, t->npc,
                                     MAX_STEPS * 4, t->n, 0, t->n, t->total, CONSIM_FEATURES),
                 CONSIM_STATUS_OK);
}

int main(void) {
    consim_world_config_t wc;
    consim_expert_config_t cautious, hurried;
    consim_segment_config_t sc;
    consim_posterior_config_t pc;
    consim_user_config_t uc;
    consim_world_t *world = NULL;
    consim_posterior_t *post = NULL;
    consim_user_t *user = NULL;
    uint32_t ends[MAX_SEG], best = 0;
    size_t n_seg = 0, k, f, evidence = 0;
    float psis[MAX_SEG * DIM], info[MAX_SEG], best_value = 0.0f, joint = 0.0f, eps_used[3] = {0.0f, 0.0f, 0.0f};
    float m_before = 0.0f, m_after = 0.0f, ess = 0.0f, sum_info = 0.0f, max_info = 0.0f;
    int32_t answers[MAX_SEG];

    for (k = 0; k < MAX_SEG; k++) answers[k] = 1;
    memset(&wc, 0, sizeof wc);
    wc.scenario = CONSIM_SCENARIO_OVERTAKING;
    wc.dt = DT;
    CHECK_STATUS(consim_world_init(world_mem.bytes, sizeof world_mem.bytes, &wc, 0, &world), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_expert_default_config(CONSIM_SCENARIO_OVERTAKING, &cautious), CONSIM_STATUS_OK);
    hurried = cautious;
    cautious.target_speed *= 0.7f;
    cautious.lane_change_distance = 40.0f;
    hurried.target_speed *= 1.15f;
    hurried.lane_change_distance = 10.0f;
    drive(&wc, world, &cautious, 1, &traj[0]);
    drive(&wc, world, &hurried, 2, &traj[1]);
    if (failures != 0 || traj[0].n != traj[1].n || traj[0].n == 0) {
        fprintf(stderr, "segment_query: rollouts failed or differ in length (%lu, %lu)\n",
                (unsigned long)traj[0].n, (unsigned long)traj[1].n);
        return 1;
    }

    sc.epsilon[CONSIM_ATTRIBUTE_SPEED] = 1.0f;
    sc.epsilon[CONSIM_ATTRIBUTE_HEADING] = 0.1f;
    sc.epsilon[CONSIM_ATTRIBUTE_CURVATURE] = -1.0f;
    sc.curvature_min_speed = CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED;
    sc.min_length = MIN_LENGTH;
    sc.max_segments = MAX_SEG;
    sc.mode = CONSIM_SEGMENT_MODE_JOINT;
    CHECK_STATUS(consim_segment_pair(traj[0].states, traj[1].states, traj[0].n, DT, &sc, work,
                                     consim_segment_work_len(traj[0].n, MIN_LENGTH), ends, MAX_SEG, &n_seg,
                                     eps_used, 3),
                 CONSIM_STATUS_OK);
    CHECK(n_seg >= 1 && n_seg <= MAX_SEG);
    CHECK_STATUS(consim_segment_psi(ends, n_seg, traj[0].phi, traj[1].phi, traj[0].n, DIM, psis, MAX_SEG * DIM),
                 CONSIM_STATUS_OK);
    /* The segment features add up to the whole-trajectory feature difference. */
    for (f = 0; f < DIM; f++) {
        float s = 0.0f, whole = traj[0].total[f] - traj[1].total[f];
        for (k = 0; k < n_seg; k++) s += psis[k * DIM + f];
        CHECK(fabsf(s - whole) <= 1e-3f * (1.0f + fabsf(whole)));
    }

    CHECK_STATUS(consim_posterior_config_default(DIM, SAMPLES, CAPACITY, &pc), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_init(post_mem.bytes, sizeof post_mem.bytes, &pc, 11, &post), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_segment_information(post, psis, n_seg * DIM, n_seg, info, MAX_SEG),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_best_segment(post, psis, n_seg * DIM, n_seg, &best, &best_value),
                 CONSIM_STATUS_OK);
    printf("segment_query: overtaking, %lu steps, %lu joint segments (speed range <= %.2f m/s)\n",
           (unsigned long)traj[0].n, (unsigned long)n_seg, (double)eps_used[CONSIM_ATTRIBUTE_SPEED]);
    printf("  k  steps      psi_k (border lane speed heading collision)         I_k [nats]\n");
    for (k = 0; k < n_seg; k++) {
        uint32_t start = k == 0 ? 0u : ends[k - 1];
        const float *p = &psis[k * DIM];
        printf("%3lu  %3u-%-3u  %+8.3f %+8.3f %+8.3f %+8.3f %+8.3f   %.4f%s\n", (unsigned long)k,
               (unsigned)start, (unsigned)ends[k], (double)p[0], (double)p[1], (double)p[2], (double)p[3],
               (double)p[4], (double)info[k], k == best ? "  <- asked (smart segment query)" : "");
        CHECK(info[k] >= 0.0f && info[k] <= 0.6931472f + 1e-6f);
        CHECK(info[k] <= best_value);
        sum_info += info[k];
        if (info[k] > max_info) max_info = info[k];
    }
    CHECK(best < n_seg && info[best] == best_value);
    if (n_seg <= 8) {
        CHECK_STATUS(consim_posterior_joint_information(post, psis, n_seg * DIM, n_seg, &joint), CONSIM_STATUS_OK);
        printf("joint information of all %lu answers: %.4f nats (max_k I_k %.4f, sum %.4f)\n",
               (unsigned long)n_seg, (double)joint, (double)max_info, (double)sum_info);
        CHECK(joint >= max_info - 1e-4f && joint <= sum_info + 1e-4f);
        CHECK(joint <= (float)n_seg * 0.6931472f + 1e-4f && joint <= logf((float)SAMPLES) + 1e-4f);
    }

    /* The simulated user answers every segment; the K answers are one update (eq. 5.12). */
    uc.beta = pc.beta;
    uc.deterministic = 0;
    uc.mistake_rate = 0.0f;
    uc.equal_threshold = 0.0f;
    uc.myopic_gamma = 1.0f;
    uc.skip = 0;
    uc.skip_threshold = 0.0f;
    CHECK_STATUS(consim_user_init(user_mem.bytes, sizeof user_mem.bytes, &uc, W_TRUE, DIM, 5, &user),
                 CONSIM_STATUS_OK);
    for (k = 0; k < n_seg; k++) CHECK_STATUS(consim_user_answer(user, &psis[k * DIM], DIM, &answers[k]), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_goodness(post, W_TRUE, DIM, &m_before, NULL), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_add_answers(post, psis, n_seg * DIM, answers, n_seg), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_goodness(post, W_TRUE, DIM, &m_after, NULL), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_stats(post, &ess, &evidence), CONSIM_STATUS_OK);
    printf("answers:");
    for (k = 0; k < n_seg; k++) printf(" %s", answers[k] > 0 ? "A" : "B");
    printf("\ngoodness m: %.3f before, %.3f after the %lu answers (ESS %.1f of %u)\n", (double)m_before,
           (double)m_after, (unsigned long)n_seg, (double)ess, (unsigned)SAMPLES);
    CHECK(evidence == n_seg);
    CHECK(ess > 0.0f && ess <= (float)SAMPLES + 0.5f);

    /* Bad input: a wrong answer count is rejected and the posterior keeps its evidence. */
    CHECK_STATUS(consim_posterior_add_answers(post, psis, n_seg * DIM, answers, n_seg + 1),
                 CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_posterior_stats(post, &ess, &evidence), CONSIM_STATUS_OK);
    CHECK(evidence == n_seg);

    CHECK_STATUS(consim_user_deinit(user), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_deinit(post), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_deinit(world), CONSIM_STATUS_OK);
    printf("segment_query: %d passed, %d failed\n", checks - failures, failures);
    return failures == 0 ? 0 : 1;
}
