/* scenarios: drive each ConSim scenario with its scripted expert through the C API.
 *
 * For every scenario and several seeds: create the world in a static buffer, let the expert
 * drive one episode (H = 148 steps), check that it never collides and reaches the goal, that
 * recorded states match a replay of the recorded actions, that the features of the whole
 * trajectory equal the sum of two segments, and that bad inputs return their documented
 * status and change nothing. Prints one summary line per scenario. Exits 0 only if every
 * check passes. */
#include "consim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"

#define H 148
#define SEEDS 10

typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_WORLD_FOOTPRINT];
} world_mem_t;

static world_mem_t mem_a, mem_b;
static float states[H * 4], actions[H * 2], npc[H * 4];
static float states2[H * 4], npc2[H * 4];

static const char *names[] = {"overtaking", "four_lanes", "merge", "intersection", "roundabout"};

static void run_scenario(uint32_t id) {
    consim_world_config_t cfg;
    consim_expert_config_t ex;
    consim_world_t *w = NULL, *r = NULL;
    size_t n = 0, n2 = 0, obs_len = 0;
    uint32_t t = 0, collided = 1, completed = 0, done = 0;
    float obs[CONSIM_OBSERVATION_MAX], phi[CONSIM_FEATURES], a[CONSIM_FEATURES], b[CONSIM_FEATURES];
    float start[4], start_npc[4], end_state[4], mean_speed = 0.0f;
    double min_gap = 1e9;
    int completed_runs = 0, collisions = 0, k, s;
    uint64_t seed;

    memset(&cfg, 0, sizeof cfg);
    cfg.scenario = id;
    CHECK_STATUS(consim_expert_default_config(id, &ex), CONSIM_STATUS_OK);
    CHECK(ex.target_speed > 0.0f);
    CHECK_STATUS(consim_world_init(mem_a.bytes, sizeof mem_a.bytes, &cfg, 0, &w), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_init(mem_b.bytes, sizeof mem_b.bytes, &cfg, 0, &r), CONSIM_STATUS_OK);
    if (w == NULL || r == NULL) {
        return;
    }
    for (seed = 0; seed < SEEDS; seed++) {
        CHECK_STATUS(consim_world_reset(w, seed), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_world_reset(r, seed), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_world_state(w, start, 4, start_npc, 4), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_world_run_expert(w, &ex, seed, states, H * 4, actions, H * 2, npc,
                                             H * 4, &n),
                     CONSIM_STATUS_OK);
        CHECK(n == H);
        CHECK_STATUS(consim_world_status(w, &t, &collided, &completed), CONSIM_STATUS_OK);
        CHECK(t == H);
        CHECK(collided == 0);
        CHECK(completed == 1);
        collisions += (int)collided;
        completed_runs += (int)completed;
        for (k = 0; k < (int)n; k++) {
            double dx = states[4 * k] - npc[4 * k], dy = states[4 * k + 1] - npc[4 * k + 1];
            double d = sqrt(dx * dx + dy * dy);
            if (d < min_gap) {
                min_gap = d;
            }
            mean_speed += states[4 * k + 3] / (float)(n * SEEDS);
        }
        /* Replaying the recorded actions gives the recorded states, bit for bit. */
        CHECK_STATUS(consim_world_rollout(r, actions, H * 2, H, states2, H * 4, npc2, H * 4, &n2),
                     CONSIM_STATUS_OK);
        CHECK(n2 == n);
        CHECK(memcmp(states, states2, sizeof states) == 0);
        CHECK(memcmp(npc, npc2, sizeof npc) == 0);
        /* Episode over: further steps and runs are refused. */
        CHECK_STATUS(consim_world_step(w, actions, 2, obs, CONSIM_OBSERVATION_MAX, &obs_len, &done),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        /* Phi over the trajectory = Phi over [0, 50) + Phi over [50, H). */
        CHECK_STATUS(consim_features_sum(&cfg, states, H * 4, actions, H * 2, npc, H * 4, n, 0, n, phi, CONSIM_FEATURES),
                     CONSIM_STATUS_OK);
        CHECK_STATUS(consim_features_sum(&cfg, states, H * 4, actions, H * 2, npc, H * 4, n, 0, 50, a, CONSIM_FEATURES),
                     CONSIM_STATUS_OK);
        CHECK_STATUS(consim_features_sum(&cfg, states, H * 4, actions, H * 2, npc, H * 4, n, 50, n, b, CONSIM_FEATURES),
                     CONSIM_STATUS_OK);
        for (k = 0; k < CONSIM_FEATURES; k++) {
            CHECK(isfinite(phi[k]));
            CHECK(fabsf(phi[k] - (a[k] + b[k])) <= 1e-3f * (1.0f + fabsf(phi[k])));
        }
        CHECK(phi[3] > 0.8f * H); /* heading aligned with the road most of the time */
    }
    CHECK_STATUS(consim_world_state(w, end_state, 4, NULL, 0), CONSIM_STATUS_OK);

    /* Bad inputs: documented status, nothing changes. */
    {
        float before[4], after[4], nan_action[2] = {NAN, 0.0f}, ok_action[2] = {0.0f, 0.0f};
        float obs_short[4] = {7.0f, 7.0f, 7.0f, 7.0f};
        consim_world_config_t bad = cfg;
        consim_world_t *none = NULL;
        CHECK_STATUS(consim_world_reset(w, 123), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_world_state(w, before, 4, NULL, 0), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_world_step(w, nan_action, 2, obs, CONSIM_OBSERVATION_MAX, &obs_len, &done),
                     CONSIM_STATUS_NON_FINITE);
        CHECK_STATUS(consim_world_step(w, ok_action, 2, obs_short, 4, &obs_len, &done),
                     CONSIM_STATUS_BUFFER_TOO_SMALL);
        CHECK(obs_short[0] == 7.0f);
        /* ABI 4: fixed-size arrays come with their lengths; a wrong one writes nothing. */
        CHECK_STATUS(consim_world_step(w, ok_action, 1, obs_short, 4, &obs_len, &done),
                     CONSIM_STATUS_DIMENSION_MISMATCH);
        CHECK_STATUS(consim_world_state(w, obs_short, 3, NULL, 0), CONSIM_STATUS_DIMENSION_MISMATCH);
        CHECK_STATUS(consim_world_state(w, after, 4, obs_short, 5), CONSIM_STATUS_DIMENSION_MISMATCH);
        CHECK(obs_short[0] == 7.0f && obs_short[3] == 7.0f);
        {
            float out[CONSIM_FEATURES + 1] = {7.0f, 7.0f, 7.0f, 7.0f, 7.0f, 7.0f};
            CHECK_STATUS(consim_features_step(&cfg, before, 4, ok_action, 2, before, 4, out, CONSIM_FEATURES + 1),
                         CONSIM_STATUS_DIMENSION_MISMATCH);
            CHECK_STATUS(consim_features_step(&cfg, before, 3, ok_action, 2, before, 4, out, CONSIM_FEATURES),
                         CONSIM_STATUS_DIMENSION_MISMATCH);
            CHECK(out[0] == 7.0f && out[CONSIM_FEATURES] == 7.0f);
        }
        CHECK_STATUS(consim_world_run_expert(w, &ex, 1, states, H * 4 - 4, actions, H * 2, npc, H * 4, &n),
                     CONSIM_STATUS_BUFFER_TOO_SMALL);
        CHECK_STATUS(consim_world_rollout(w, actions, H * 2, 0, states, H * 4, npc, H * 4, &n),
                     CONSIM_STATUS_EMPTY);
        CHECK_STATUS(consim_world_state(w, after, 4, NULL, 0), CONSIM_STATUS_OK);
        CHECK(memcmp(before, after, sizeof before) == 0);
        bad.scenario = 5;
        CHECK_STATUS(consim_world_init(mem_b.bytes, sizeof mem_b.bytes, &bad, 0, &none),
                     CONSIM_STATUS_UNKNOWN_ENUM);
        CHECK(none == NULL);
        CHECK_STATUS(consim_features_sum(&cfg, states, H * 4, actions, H * 2, npc, H * 4, 0, 0, 0, phi, CONSIM_FEATURES),
                     CONSIM_STATUS_EMPTY);
        CHECK_STATUS(consim_features_sum(&cfg, states, H * 4 - 1, actions, H * 2, npc, H * 4, H, 0, H, phi, CONSIM_FEATURES),
                     CONSIM_STATUS_BUFFER_TOO_SMALL);
        /* One step works, and gives an observation of the documented length. */
        CHECK_STATUS(consim_world_step(w, ok_action, 2, obs, CONSIM_OBSERVATION_MAX, &obs_len, &done),
                     CONSIM_STATUS_OK);
        CHECK(obs_len == (id == CONSIM_SCENARIO_INTERSECTION ? 6u : 5u));
        CHECK(done == 0);
    }
    s = (int)id;
    printf("%-12s seeds %d: completed %d, collisions %d, min centre distance %.2f m, mean speed "
           "%.2f m/s, end (%.1f, %.1f), Phi = [%.2f %.2f %.2f %.2f %.2f]\n",
           names[s], SEEDS, completed_runs, collisions, min_gap, mean_speed, end_state[0],
           end_state[1], phi[0], phi[1], phi[2], phi[3], phi[4]);
    CHECK_STATUS(consim_world_deinit(w), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_deinit(r), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_reset(w, 0), CONSIM_STATUS_INVALID_HANDLE);
}

int main(void) {
    size_t fp = 0;
    uint32_t id;
    CHECK_STATUS(consim_world_footprint(&fp), CONSIM_STATUS_OK);
    CHECK(fp == CONSIM_WORLD_FOOTPRINT);
    for (id = 0; id < 5; id++) {
        run_scenario(id);
    }
    printf("scenarios: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
