/* policy.c: the policy network of thesis chapter 4 (an MLP with tanh squashing into the
 * action box) through the C API, checked against independent computations:
 *   - CONSIM_POLICY_FOOTPRINT / CONSIM_POLICY_SAVE_BYTES equal the functions on a grid of
 *     shapes, and the embedded 5-32-32-2 policy lives in a static array;
 *   - the saved bytes follow docs/policy-format.md (parsed here: magic, version, sizes,
 *     bounds, input scaling, weights, a CRC-32 computed here), and consim_policy_act equals
 *     a forward pass in double over the scaling and weights read from them, also after a
 *     non-identity input scaling is loaded;
 *   - save then load into a policy of another seed gives bit-identical actions;
 *   - bad input (NaN state, wrong lengths, a corrupt, truncated, wrong-version or
 *     other-shape blob, a bad configuration) gives an error and leaves outputs and the
 *     policy's memory byte-for-byte unchanged. */
#include <math.h>
#include <string.h>

#include "check.h"

#define D 5
#define U 2
#define W 32
#define L 2

static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POLICY_FOOTPRINT(D, U, W, L)];
} mem_a, mem_b, mem_c;
static unsigned char blob[CONSIM_POLICY_SAVE_BYTES(D, U, W, L)];
static unsigned char bad[CONSIM_POLICY_SAVE_BYTES(D, U, W, L)];

static uint32_t crc32(const unsigned char *p, size_t n) {
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        c ^= p[i];
        for (k = 0; k < 8; k++) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static uint32_t word(const unsigned char *b, size_t i) {
    return (uint32_t)b[4 * i] | ((uint32_t)b[4 * i + 1] << 8) | ((uint32_t)b[4 * i + 2] << 16) |
           ((uint32_t)b[4 * i + 3] << 24);
}

static void put_word(unsigned char *b, size_t i, uint32_t v) {
    b[4 * i] = (unsigned char)(v & 0xFFu);
    b[4 * i + 1] = (unsigned char)((v >> 8) & 0xFFu);
    b[4 * i + 2] = (unsigned char)((v >> 16) & 0xFFu);
    b[4 * i + 3] = (unsigned char)(v >> 24);
}

static float fword(const unsigned char *b, size_t i) {
    uint32_t w = word(b, i);
    float f;
    memcpy(&f, &w, sizeof f);
    return f;
}

static void reseal(unsigned char *b, size_t n) { put_word(b, n / 4 - 1, crc32(b, n - 4)); }

/* Forward pass in double over the saved scaling and weights (layout: inputs s = (x - m)/sd,
 * per layer weights input-major, W[i*m + j] from input i to output j, then the m biases;
 * ReLU hidden, tanh squashing). */
static void reference_act(const unsigned char *b, const float *x, double *u) {
    double cur[W], next[W];
    size_t pos = 11 + 2 * U + 2 * D, i, j, l;
    size_t dims[L + 2] = {D, W, W, U};
    for (i = 0; i < D; i++)
        cur[i] = ((double)x[i] - fword(b, 11 + 2 * U + i)) / fword(b, 11 + 2 * U + D + i);
    for (l = 0; l <= L; l++) {
        size_t n = dims[l], m = dims[l + 1];
        for (j = 0; j < m; j++) {
            double s = fword(b, pos + n * m + j);
            for (i = 0; i < n; i++) s += cur[i] * fword(b, pos + i * m + j);
            next[j] = (l < L && s < 0.0) ? 0.0 : s;
        }
        pos += (n + 1) * m;
        for (j = 0; j < m; j++) cur[j] = next[j];
    }
    for (j = 0; j < U; j++) {
        double lo = fword(b, 11 + j), hi = fword(b, 11 + U + j);
        u[j] = 0.5 * (hi + lo) + 0.5 * (hi - lo) * tanh(cur[j]);
    }
}

int main(void) {
    consim_policy_config_t cfg, other;
    consim_policy_t *pa = NULL, *pb = NULL, *pc = NULL;
    size_t bytes = 0, n = 0, written = 0;
    float x[D] = {0.3f, -1.2f, 0.05f, 7.5f, 0.0f};
    float ua[U], ub[U], keep[U];
    double ref[U];
    unsigned char before[sizeof mem_b.bytes];
    unsigned g, j;
    const unsigned grid[][4] = {{5, 2, 32, 2}, {5, 2, 200, 2}, {3, 1, 7, 0}, {7, 3, 9, 1},
                                {32, 16, 5, 4}, {1, 1, 1, 3}};

    /* Footprint macros against the functions. */
    for (g = 0; g < sizeof grid / sizeof grid[0]; g++) {
        CHECK_STATUS(consim_policy_config_default(grid[g][0], grid[g][1], grid[g][2], grid[g][3],
                                                  &cfg),
                     CONSIM_STATUS_OK);
        CHECK_STATUS(consim_policy_footprint(&cfg, &bytes), CONSIM_STATUS_OK);
        CHECK(bytes == CONSIM_POLICY_FOOTPRINT(grid[g][0], grid[g][1], grid[g][2], grid[g][3]));
    }
    printf("CONSIM_POLICY_FOOTPRINT equals consim_policy_footprint on %u shapes\n", g);

    CHECK_STATUS(consim_policy_config_default(D, U, W, L, &cfg), CONSIM_STATUS_OK);
    cfg.action_low[0] = -0.5f; /* steering, rad */
    cfg.action_high[0] = 0.5f;
    cfg.action_low[1] = -3.0f; /* acceleration, m/s^2 */
    cfg.action_high[1] = 2.0f;
    cfg.seed = 7;
    CHECK_STATUS(consim_policy_init(mem_a.bytes, sizeof mem_a.bytes, &cfg, &pa),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_save_size(pa, &n), CONSIM_STATUS_OK);
    CHECK(n == sizeof blob);
    CHECK_STATUS(consim_policy_save(pa, blob, sizeof blob - 1, &written),
                 CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK_STATUS(consim_policy_save(pa, blob, sizeof blob, &written), CONSIM_STATUS_OK);
    CHECK(written == sizeof blob);

    /* The documented layout. */
    CHECK(memcmp(blob, "CSPL", 4) == 0);
    CHECK(word(blob, 1) == 1u && word(blob, 2) == (uint32_t)sizeof blob);
    CHECK(word(blob, 3) == D && word(blob, 4) == L && word(blob, 5) == W && word(blob, 6) == W);
    CHECK(word(blob, 7) == 0u && word(blob, 8) == 0u && word(blob, 9) == U);
    CHECK(word(blob, 10) == (uint32_t)((D + 1) * W + (W + 1) * W + (W + 1) * U));
    CHECK(sizeof blob == 4 * (12 + 2 * U + 2 * D + word(blob, 10)));
    CHECK(fword(blob, 11) == -0.5f && fword(blob, 12) == -3.0f);
    CHECK(fword(blob, 13) == 0.5f && fword(blob, 14) == 2.0f);
    for (j = 0; j < D; j++) CHECK(fword(blob, 15 + j) == 0.0f && fword(blob, 15 + D + j) == 1.0f);
    CHECK(word(blob, sizeof blob / 4 - 1) == crc32(blob, sizeof blob - 4));

    /* The action against the double forward pass, for a few states. */
    for (g = 0; g < 4; g++) {
        x[0] = 0.3f * (float)g - 0.4f;
        x[3] = 2.0f + 3.0f * (float)g;
        CHECK_STATUS(consim_policy_act(pa, x, D, ua, U), CONSIM_STATUS_OK);
        reference_act(blob, x, ref);
        for (j = 0; j < U; j++) {
            CHECK(fabs(ua[j] - ref[j]) < 1e-5 * (1.0 + fabs(ref[j])));
            CHECK(ua[j] >= cfg.action_low[j] && ua[j] <= cfg.action_high[j]);
        }
    }
    printf("consim_policy_act equals a double forward pass over the saved weights (4 states)\n");

    /* Save -> load into a policy of another seed: the same bits. */
    cfg.seed = 8;
    CHECK_STATUS(consim_policy_init(mem_b.bytes, sizeof mem_b.bytes, &cfg, &pb),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_act(pb, x, D, ub, U), CONSIM_STATUS_OK);
    CHECK(memcmp(ua, ub, sizeof ua) != 0);
    memcpy(before, mem_b.bytes, sizeof before);

    /* Bad blobs: an error, the policy's memory unchanged. */
    memcpy(bad, blob, sizeof blob);
    bad[200] ^= 0x10u; /* a weight, CRC not rewritten */
    CHECK_STATUS(consim_policy_load(pb, bad, sizeof bad), CONSIM_STATUS_INVALID_ARGUMENT);
    memcpy(bad, blob, sizeof blob);
    put_word(bad, 1, 2u); /* version 2, CRC rewritten */
    reseal(bad, sizeof bad);
    CHECK_STATUS(consim_policy_load(pb, bad, sizeof bad), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_policy_load(pb, blob, sizeof blob - 4), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_policy_load(pb, blob, 16), CONSIM_STATUS_BUFFER_TOO_SMALL);
    memcpy(bad, blob, sizeof blob);
    put_word(bad, 30, 0x7FC00000u); /* a NaN weight */
    reseal(bad, sizeof bad);
    CHECK_STATUS(consim_policy_load(pb, bad, sizeof bad), CONSIM_STATUS_NON_FINITE);
    memcpy(bad, blob, sizeof blob);
    put_word(bad, 11, 0x40000000u); /* lower steering bound 2 > upper 0.5 */
    reseal(bad, sizeof bad);
    CHECK_STATUS(consim_policy_load(pb, bad, sizeof bad), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_policy_load(pb, NULL, sizeof blob), CONSIM_STATUS_NULL_POINTER);
    /* Another shape: a 5-16-2 policy's blob. */
    CHECK_STATUS(consim_policy_config_default(D, U, 16, 1, &other), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_init(mem_c.bytes, sizeof mem_c.bytes, &other, &pc),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_save(pc, bad, sizeof bad, &written), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_load(pb, bad, written), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_policy_load(pc, blob, sizeof blob), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK(memcmp(before, mem_b.bytes, sizeof before) == 0);
    printf("corrupt, re-versioned, truncated, NaN, bad-bound and other-shape blobs rejected, "
           "policy unchanged\n");

    CHECK_STATUS(consim_policy_load(pb, blob, sizeof blob), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_act(pb, x, D, ub, U), CONSIM_STATUS_OK);
    CHECK(memcmp(ua, ub, sizeof ua) == 0);
    printf("saved and loaded into a policy of another seed: bit-identical actions\n");

    /* A non-identity input scaling (offset 5 m, scale 2.5 on the fourth input; a zero scale
     * is refused). */
    memcpy(bad, blob, sizeof blob);
    put_word(bad, 15 + D + 3, 0u);
    reseal(bad, sizeof bad);
    CHECK_STATUS(consim_policy_load(pb, bad, sizeof bad), CONSIM_STATUS_INVALID_ARGUMENT);
    put_word(bad, 15 + 3, 0x40A00000u);     /* 5.0 */
    put_word(bad, 15 + D + 3, 0x40200000u); /* 2.5 */
    reseal(bad, sizeof bad);
    CHECK_STATUS(consim_policy_load(pb, bad, sizeof bad), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_act(pb, x, D, ub, U), CONSIM_STATUS_OK);
    reference_act(bad, x, ref);
    for (j = 0; j < U; j++) CHECK(fabs(ub[j] - ref[j]) < 1e-5 * (1.0 + fabs(ref[j])));
    CHECK(memcmp(ua, ub, sizeof ua) != 0);
    printf("a loaded input scaling is applied: consim_policy_act equals the double pass\n");

    /* Bad states and lengths: an error, the output untouched. */
    memcpy(keep, ub, sizeof keep);
    x[2] = NAN;
    CHECK_STATUS(consim_policy_act(pb, x, D, ub, U), CONSIM_STATUS_NON_FINITE);
    x[2] = INFINITY;
    CHECK_STATUS(consim_policy_act(pb, x, D, ub, U), CONSIM_STATUS_NON_FINITE);
    x[2] = 0.0f;
    CHECK_STATUS(consim_policy_act(pb, x, D - 1, ub, U), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_policy_act(pb, x, D, ub, U + 1), CONSIM_STATUS_DIMENSION_MISMATCH);
    CHECK_STATUS(consim_policy_act(pb, NULL, D, ub, U), CONSIM_STATUS_NULL_POINTER);
    CHECK(memcmp(keep, ub, sizeof keep) == 0);

    /* Bad configurations. */
    other = cfg;
    other.depth = 5;
    CHECK_STATUS(consim_policy_footprint(&other, &bytes), CONSIM_STATUS_CAPACITY_EXCEEDED);
    other = cfg;
    other.action_dim = CONSIM_POLICY_MAX_ACTION + 1;
    CHECK_STATUS(consim_policy_footprint(&other, &bytes), CONSIM_STATUS_CAPACITY_EXCEEDED);
    other = cfg;
    other.action_high[1] = other.action_low[1];
    CHECK_STATUS(consim_policy_footprint(&other, &bytes), CONSIM_STATUS_INVALID_ARGUMENT);
    other = cfg;
    other.action_low[0] = NAN;
    CHECK_STATUS(consim_policy_footprint(&other, &bytes), CONSIM_STATUS_NON_FINITE);
    other = cfg;
    other.state_dim = 0;
    CHECK_STATUS(consim_policy_footprint(&other, &bytes), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_policy_init(mem_c.bytes, sizeof mem_c.bytes - 8, &cfg, &pc),
                 CONSIM_STATUS_BUFFER_TOO_SMALL);

    CHECK_STATUS(consim_policy_deinit(pa), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_deinit(pb), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_deinit(pc), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_policy_act(pa, x, D, ua, U), CONSIM_STATUS_INVALID_HANDLE);
    CHECK_STATUS(consim_policy_deinit(pa), CONSIM_STATUS_INVALID_HANDLE);
    printf("policy: %d passed, %d failed\n", checks - failures, failures);
    return failures != 0;
}
