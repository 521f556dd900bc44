/* road: a road described by the caller (consim_road_t) and the reward features on it.
 *
 * Describes, piece by piece, the roads of two thesis scenarios (overtaking: two straight
 * lanes; roundabout: entry lane, two ring lanes, exit lane, island, outer borders and kerb)
 * with the documented dimensions (lane width 4 m, roads from x = -50 to 500 m, ring radius
 * 20 m, arms 100 m), lets the scenario's scripted expert drive one episode, and checks that
 * the features on the described road equal those of the scenario preset bit for bit (per step
 * and summed). Then checks that bad descriptions (NaN points, zero-length pieces, too many
 * pieces or lanes, unknown kinds, NULL) return their documented status and change nothing.
 * Exits 0 only if every check passes. */
#include "consim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"

#define H 148

typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_WORLD_FOOTPRINT];
} world_mem_t;

typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_ROAD_FOOTPRINT];
} road_mem_t;

static world_mem_t world_mem;
static road_mem_t road_mem, road_mem2, road_mem3;
static float states[H * 4], actions[H * 2], npc[H * 4];
static float phi_preset[H * CONSIM_FEATURES], phi_road[H * CONSIM_FEATURES];

static const float PI_F = 3.14159265358979323846f;

static consim_road_piece_t line(float x0, float y0, float x1, float y1) {
    consim_road_piece_t p;
    memset(&p, 0, sizeof p);
    p.kind = CONSIM_ROAD_PIECE_LINE;
    p.x0 = x0;
    p.y0 = y0;
    p.x1 = x1;
    p.y1 = y1;
    return p;
}

static consim_road_piece_t arc(float cx, float cy, float radius, float start, float sweep) {
    consim_road_piece_t p;
    memset(&p, 0, sizeof p);
    p.kind = CONSIM_ROAD_PIECE_ARC;
    p.x0 = cx;
    p.y0 = cy;
    p.radius = radius;
    p.start = start;
    p.sweep = sweep;
    return p;
}

static consim_road_path_t path1(consim_road_piece_t a) {
    consim_road_path_t p;
    memset(&p, 0, sizeof p);
    p.n_pieces = 1;
    p.pieces[0] = a;
    return p;
}

static consim_road_path_t path3(consim_road_piece_t a, consim_road_piece_t b, consim_road_piece_t c) {
    consim_road_path_t p = path1(a);
    p.n_pieces = 3;
    p.pieces[1] = b;
    p.pieces[2] = c;
    return p;
}

static consim_road_path_t circle(float radius, float start) {
    consim_road_path_t p = path1(arc(0.0f, 0.0f, radius, start, 0.0f));
    p.pieces[0].kind = CONSIM_ROAD_PIECE_CIRCLE;
    return p;
}

/* Overtaking: lanes y = 0 and 4 from x = -50 to 500; borders y = -2 (eastward) and 6
 * (westward). */
static void overtaking(consim_road_config_t *c) {
    memset(c, 0, sizeof *c);
    c->lane_width = 4.0f;
    c->speed_limit = 15.0f;
    c->n_lanes = 2;
    c->lanes[0] = path1(line(-50.0f, 0.0f, 500.0f, 0.0f));
    c->lanes[1] = path1(line(-50.0f, 4.0f, 500.0f, 4.0f));
    c->n_borders = 2;
    c->borders[0] = path1(line(-50.0f, -2.0f, 500.0f, -2.0f));
    c->borders[1] = path1(line(500.0f, 6.0f, -50.0f, 6.0f));
}

/* Roundabout, R = 20, w = 4: ring lanes at radius 20 and 16 (counter-clockwise from
 * (0, -R)), entry lane y = -20 from x = -100 to 0, exit lane y = 20 back to x = -100; the
 * island border (radius 14), the outer border (radius 22) with its two straight kerbs, and the
 * kerb between entry and exit roads, which meets the outer circle at x = -sqrt(22^2 - 18^2). */
static void roundabout(consim_road_config_t *c) {
    float r = 20.0f, h = 2.0f, ro = r + h;
    float xk = -sqrtf(ro * ro - (r - h) * (r - h));
    float ak = atan2f(-(r - h), xk);
    memset(c, 0, sizeof *c);
    c->lane_width = 4.0f;
    c->speed_limit = 10.0f;
    c->n_lanes = 4;
    c->lanes[0] = path1(line(-100.0f, -r, 0.0f, -r));
    c->lanes[1] = circle(r, -0.5f * PI_F);
    c->lanes[2] = circle(r - 4.0f, -0.5f * PI_F);
    c->lanes[3] = path1(line(0.0f, r, -100.0f, r));
    c->n_borders = 3;
    c->borders[0] = circle(r - 4.0f - h, 0.0f);
    c->borders[1] = path3(line(-100.0f, -ro, 0.0f, -ro), arc(0.0f, 0.0f, ro, -0.5f * PI_F, PI_F),
                          line(0.0f, ro, -100.0f, ro));
    c->borders[2] = path3(line(-100.0f, r - h, xk, r - h),
                          arc(0.0f, 0.0f, ro, -ak, 2.0f * ak + 2.0f * PI_F),
                          line(xk, -(r - h), -100.0f, -(r - h)));
}

static void compare(uint32_t scenario, void (*describe)(consim_road_config_t *)) {
    consim_world_config_t wc;
    consim_expert_config_t ex;
    consim_road_config_t rc;
    consim_world_t *w = NULL;
    consim_road_t *road = NULL;
    size_t n = 0;
    float sum_preset[CONSIM_FEATURES], sum_road[CONSIM_FEATURES];
    memset(&wc, 0, sizeof wc);
    wc.scenario = scenario;
    CHECK_STATUS(consim_world_init(world_mem.bytes, sizeof world_mem.bytes, &wc, 3, &w),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_expert_default_config(scenario, &ex), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_world_run_expert(w, &ex, 3, states, H * 4, actions, H * 2, npc, H * 4, &n),
                 CONSIM_STATUS_OK);
    CHECK(n == H);
    describe(&rc);
    CHECK_STATUS(consim_road_init(road_mem.bytes, sizeof road_mem.bytes, &rc, &road),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_features_per_step(&wc, states, H * 4, actions, H * 2, npc, H * 4, H,
                                          phi_preset, H * CONSIM_FEATURES),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_road_features_per_step(road, states, H * 4, actions, H * 2, npc, H * 4,
                                               H, phi_road, H * CONSIM_FEATURES),
                 CONSIM_STATUS_OK);
    CHECK(memcmp(phi_preset, phi_road, sizeof phi_road) == 0);
    CHECK_STATUS(consim_features_sum(&wc, states, H * 4, actions, H * 2, npc, H * 4, H, 10, 90,
                                     sum_preset, CONSIM_FEATURES),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_road_features_sum(road, states, H * 4, actions, H * 2, npc, H * 4, H, 10,
                                          90, sum_road, CONSIM_FEATURES),
                 CONSIM_STATUS_OK);
    CHECK(memcmp(sum_preset, sum_road, sizeof sum_road) == 0);
    CHECK_STATUS(consim_road_features_step(road, states + 4 * 40, 4, actions + 2 * 40, 2, npc + 4 * 40, 4,
                                           sum_road, CONSIM_FEATURES),
                 CONSIM_STATUS_OK);
    CHECK(memcmp(sum_road, phi_preset + 40 * CONSIM_FEATURES, sizeof sum_road) == 0);
    printf("road: scenario %u described by the caller: %d steps, features equal bit for bit "
           "(phi[40] = %.4f %.4f %.4f %.4f %.4f)\n",
           (unsigned)scenario, (int)n, (double)sum_road[0], (double)sum_road[1],
           (double)sum_road[2], (double)sum_road[3], (double)sum_road[4]);
    CHECK_STATUS(consim_road_deinit(road), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_road_features_sum(road, states, H * 4, actions, H * 2, npc, H * 4, H, 0,
                                          H, sum_road, CONSIM_FEATURES),
                 CONSIM_STATUS_INVALID_HANDLE);
    CHECK_STATUS(consim_world_deinit(w), CONSIM_STATUS_OK);
}

static void bad_input(void) {
    consim_road_config_t rc, c;
    consim_road_t *road = NULL, *keep = NULL;
    size_t bytes = 0;
    float out[CONSIM_FEATURES] = {7, 7, 7, 7, 7}, good[CONSIM_FEATURES], again[CONSIM_FEATURES];
    float nan = (float)NAN;
    road_mem_t before;
    overtaking(&rc);
    CHECK_STATUS(consim_road_footprint(&bytes), CONSIM_STATUS_OK);
    CHECK(bytes == CONSIM_ROAD_FOOTPRINT);
    CHECK_STATUS(consim_road_init(road_mem2.bytes, sizeof road_mem2.bytes, &rc, &keep),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_road_features_step(keep, states + 8, 4, actions + 4, 2, npc + 8, 4, good, CONSIM_FEATURES),
                 CONSIM_STATUS_OK);
    /* Failed inits go to memory the library never wrote: it must stay exactly as filled. */
    memset(&road_mem3, 0x5A, sizeof road_mem3);
    memcpy(&before, &road_mem3, sizeof before);
    /* Every bad description fails and leaves the memory and the handle untouched. */
    c = rc;
    c.lanes[1].pieces[0].y0 = nan;
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, &c, &road),
                 CONSIM_STATUS_NON_FINITE);
    c = rc;
    c.lanes[0].pieces[0].x1 = c.lanes[0].pieces[0].x0; /* zero length */
    c.lanes[0].pieces[0].y1 = c.lanes[0].pieces[0].y0;
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, &c, &road),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    c = rc;
    c.lanes[0].n_pieces = CONSIM_ROAD_MAX_PIECES + 1;
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, &c, &road),
                 CONSIM_STATUS_CAPACITY_EXCEEDED);
    c = rc;
    c.n_lanes = CONSIM_ROAD_MAX_LANES + 1;
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, &c, &road),
                 CONSIM_STATUS_CAPACITY_EXCEEDED);
    c = rc;
    c.n_borders = 0;
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, &c, &road),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    c = rc;
    c.lanes[0].n_pieces = 0;
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, &c, &road),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    c = rc;
    c.borders[0].pieces[0].kind = 9;
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, &c, &road),
                 CONSIM_STATUS_UNKNOWN_ENUM);
    c = rc;
    c.lane_width = 0.0f;
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, &c, &road),
                 CONSIM_STATUS_INVALID_ARGUMENT);
    c = rc;
    c.speed_limit = nan;
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, &c, &road),
                 CONSIM_STATUS_NON_FINITE);
    CHECK_STATUS(consim_road_init(road_mem3.bytes, sizeof road_mem3.bytes, NULL, &road),
                 CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_road_init(NULL, sizeof road_mem3.bytes, &rc, &road),
                 CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_road_init(road_mem3.bytes, 16, &rc, &road),
                 CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK(road == NULL);
    CHECK(memcmp(&before, &road_mem3, sizeof before) == 0);
    /* Bad inputs to the features: status, output untouched, the road as it was. */
    states[1] = nan;
    CHECK_STATUS(consim_road_features_step(keep, states, 4, actions, 2, npc, 4, out, CONSIM_FEATURES),
                 CONSIM_STATUS_NON_FINITE);
    CHECK_STATUS(consim_road_features_sum(keep, states, H * 4, actions, H * 2, npc, H * 4, H, 0,
                                          H, out, CONSIM_FEATURES),
                 CONSIM_STATUS_NON_FINITE);
    CHECK_STATUS(consim_road_features_sum(keep, states, 3, actions, H * 2, npc, H * 4, H, 0, H, out, CONSIM_FEATURES),
                 CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK_STATUS(consim_road_features_step(NULL, states, 4, actions, 2, npc, 4, out, CONSIM_FEATURES),
                 CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_road_features_step(keep, NULL, 4, actions, 2, npc, 4, out, CONSIM_FEATURES),
                 CONSIM_STATUS_NULL_POINTER);
    CHECK(out[0] == 7.0f && out[4] == 7.0f);
    CHECK_STATUS(consim_road_features_step(keep, states + 8, 4, actions + 4, 2, npc + 8, 4, again, CONSIM_FEATURES),
                 CONSIM_STATUS_OK);
    CHECK(memcmp(good, again, sizeof good) == 0);
    CHECK_STATUS(consim_road_deinit(keep), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_road_deinit(keep), CONSIM_STATUS_INVALID_HANDLE);
}

int main(void) {
    compare(CONSIM_SCENARIO_OVERTAKING, overtaking);
    compare(CONSIM_SCENARIO_ROUNDABOUT, roundabout);
    bad_input();
    printf("road: %d passed, %d failed\n", checks - failures, failures);
    return failures == 0 ? 0 : 1;
}
