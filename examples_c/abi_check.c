/* abi_check: the C ABI contract of libconsim, checked from C.
 *
 * Versions and header macros agree; every status has a message; the random stream object
 * follows the handle rules (footprint, init, use, deinit, invalid handles); the math helpers
 * give the documented values; every bad input returns its documented status and leaves
 * outputs untouched. Exits 0 only if every check passes. */
#include "consim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"

/* Object memory must be aligned to CONSIM_ALIGN (8): a union with uint64_t gives that in C99. */
typedef union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT + 16];
} rng_mem_t;

static void check_versions(void) {
    char want[32];
    snprintf(want, sizeof want, "%d.%d.%d", CONSIM_VERSION_MAJOR, CONSIM_VERSION_MINOR,
             CONSIM_VERSION_PATCH);
    CHECK(consim_version() != NULL);
    CHECK(strcmp(consim_version(), want) == 0);
    CHECK(consim_abi_version() == CONSIM_ABI_VERSION);
}

static void check_status_strings(void) {
    int code;
    const char *unknown = consim_status_str(12345);
    CHECK(unknown != NULL && strcmp(unknown, "unknown status") == 0);
    CHECK(strcmp(consim_status_str(CONSIM_STATUS_OK), "ok") == 0);
    for (code = CONSIM_STATUS_CORRUPT; code <= CONSIM_STATUS_OK; code++) {
        int other;
        const char *msg = consim_status_str(code);
        CHECK(msg != NULL && strlen(msg) > 1 && strcmp(msg, unknown) != 0);
        for (other = CONSIM_STATUS_CORRUPT; other < code; other++) {
            CHECK(strcmp(msg, consim_status_str(other)) != 0);
        }
    }
    CHECK(strcmp(consim_status_str(1), unknown) == 0);
    CHECK(strcmp(consim_status_str(CONSIM_STATUS_CORRUPT - 1), unknown) == 0);
}

static void check_rng(void) {
    static rng_mem_t mem_a, mem_b, mem_c, never_initialised;
    consim_rng_t *a = NULL, *b = NULL, *c = NULL, *sentinel_handle;
    size_t bytes = 0;
    uint32_t u = 0, v = 0, keep = 0xABCDEF01u;
    float buf[64], norm2 = 0.0f, sentinel = -7.0f;
    double mean = 0.0;
    int i, same = 0;

    CHECK_STATUS(consim_rng_footprint(&bytes), CONSIM_STATUS_OK);
    CHECK(bytes == CONSIM_RNG_FOOTPRINT);
    CHECK_STATUS(consim_rng_footprint(NULL), CONSIM_STATUS_NULL_POINTER);

    CHECK_STATUS(consim_rng_init(mem_a.bytes, sizeof mem_a.bytes, 42, 1, &a), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_init(mem_b.bytes, sizeof mem_b.bytes, 42, 1, &b), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_init(mem_c.bytes, sizeof mem_c.bytes, 42, 2, &c), CONSIM_STATUS_OK);
    CHECK(a == (consim_rng_t *)(void *)mem_a.bytes);
    for (i = 0; i < 100; i++) {
        CHECK_STATUS(consim_rng_next_u32(a, &u), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_rng_next_u32(b, &v), CONSIM_STATUS_OK);
        CHECK(u == v);
        CHECK_STATUS(consim_rng_next_u32(c, &v), CONSIM_STATUS_OK);
        same += (u == v);
    }
    CHECK(same < 3);
    /* Pinned first value of stream 1 of seed 42 (also pinned in the core's tests). */
    {
        static rng_mem_t m;
        consim_rng_t *r = NULL;
        CHECK_STATUS(consim_rng_init(m.bytes, sizeof m.bytes, 42, 1, &r), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_rng_next_u32(r, &u), CONSIM_STATUS_OK);
        CHECK(u == 0xe18a9b6eu);
        CHECK_STATUS(consim_rng_deinit(r), CONSIM_STATUS_OK);
    }

    CHECK_STATUS(consim_rng_fill_uniform(a, buf, 64), CONSIM_STATUS_OK);
    for (i = 0; i < 64; i++) CHECK(buf[i] >= 0.0f && buf[i] < 1.0f);
    CHECK_STATUS(consim_rng_fill_uniform(a, buf, 0), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_fill_normal(a, buf, 64), CONSIM_STATUS_OK);
    for (i = 0; i < 64; i++) mean += buf[i];
    mean /= 64.0;
    CHECK(fabs(mean) < 0.6);
    CHECK_STATUS(consim_rng_unit_ball(a, buf, 5), CONSIM_STATUS_OK);
    for (i = 0; i < 5; i++) norm2 += buf[i] * buf[i];
    CHECK(norm2 <= 1.0f + 1e-6f);

    /* Bad input: documented status, outputs and state untouched. */
    CHECK_STATUS(consim_rng_deinit(c), CONSIM_STATUS_OK);
    sentinel_handle = (consim_rng_t *)(void *)&keep;
    CHECK_STATUS(consim_rng_init(NULL, 64, 1, 0, &c), CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_rng_init(mem_c.bytes, sizeof mem_c.bytes, 1, 0, NULL), CONSIM_STATUS_NULL_POINTER);
    c = sentinel_handle;
    CHECK_STATUS(consim_rng_init(mem_c.bytes + 1, CONSIM_RNG_FOOTPRINT, 1, 0, &c), CONSIM_STATUS_MISALIGNED);
    CHECK_STATUS(consim_rng_init(mem_c.bytes, CONSIM_RNG_FOOTPRINT - 1, 1, 0, &c), CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK_STATUS(consim_rng_init(mem_c.bytes, 0, 1, 0, &c), CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK_STATUS(consim_rng_init(mem_c.bytes, sizeof mem_c.bytes, 1, 256, &c), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK(c == sentinel_handle);

    u = keep;
    CHECK_STATUS(consim_rng_next_u32(NULL, &u), CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_rng_next_u32(a, NULL), CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_rng_next_u32((consim_rng_t *)(void *)(mem_a.bytes + 4), &u), CONSIM_STATUS_MISALIGNED);
    CHECK_STATUS(consim_rng_next_u32((consim_rng_t *)(void *)never_initialised.bytes, &u), CONSIM_STATUS_INVALID_HANDLE);
    CHECK(u == keep);
    buf[0] = sentinel;
    CHECK_STATUS(consim_rng_fill_normal(a, (float *)(void *)((unsigned char *)buf + 1), 4), CONSIM_STATUS_MISALIGNED);
    CHECK_STATUS(consim_rng_fill_normal(a, NULL, 4), CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_rng_fill_uniform(a, buf, (size_t)-1), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK_STATUS(consim_rng_unit_ball(a, buf, 0), CONSIM_STATUS_INVALID_ARGUMENT);
    CHECK(buf[0] == sentinel);

    /* A failed call does not advance the stream: a and b stay in lock-step. */
    {
        uint32_t x = 0, y = 0;
        float tmp[64];
        CHECK_STATUS(consim_rng_fill_uniform(b, tmp, 64), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_rng_fill_normal(b, tmp, 64), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_rng_unit_ball(b, tmp, 5), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_rng_next_u32(a, &x), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_rng_next_u32(b, &y), CONSIM_STATUS_OK);
        CHECK(x == y);
    }

    /* Deinit: later use and a second deinit are caught. */
    CHECK_STATUS(consim_rng_deinit(a), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_next_u32(a, &u), CONSIM_STATUS_INVALID_HANDLE);
    CHECK_STATUS(consim_rng_deinit(a), CONSIM_STATUS_INVALID_HANDLE);
    CHECK_STATUS(consim_rng_deinit(NULL), CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_rng_deinit(b), CONSIM_STATUS_OK);
}

static void check_math(void) {
    const float a[3] = {1.0f, 2.0f, 3.0f}, b[3] = {4.0f, 5.0f, 6.0f};
    const float bad[3] = {1.0f, NAN, 3.0f};
    const float spd[4] = {4.0f, 2.0f, 2.0f, 5.0f};
    const float indefinite[4] = {1.0f, 2.0f, 2.0f, 1.0f};
    float out = -1.0f, l[4] = {-1.0f, -1.0f, -1.0f, -1.0f}, log_det = -1.0f;
    float big[17 * 17];
    const float lse_in[2] = {0.0f, 0.0f};
    const float with_neg_inf[2] = {0.0f, -INFINITY};

    CHECK_STATUS(consim_math_dot(a, b, 3, &out), CONSIM_STATUS_OK);
    CHECK(out == 32.0f);
    out = -1.0f;
    CHECK_STATUS(consim_math_dot(a, bad, 3, &out), CONSIM_STATUS_NON_FINITE);
    CHECK_STATUS(consim_math_dot(a, b, 0, &out), CONSIM_STATUS_EMPTY);
    CHECK_STATUS(consim_math_dot(NULL, b, 3, &out), CONSIM_STATUS_NULL_POINTER);
    CHECK_STATUS(consim_math_dot(a, b, 3, NULL), CONSIM_STATUS_NULL_POINTER);
    CHECK(out == -1.0f);

    CHECK_STATUS(consim_math_logsumexp(lse_in, 2, &out), CONSIM_STATUS_OK);
    CHECK(fabsf(out - logf(2.0f)) < 1e-6f);
    CHECK_STATUS(consim_math_logsumexp(with_neg_inf, 2, &out), CONSIM_STATUS_OK);
    CHECK(out == 0.0f);
    out = -1.0f;
    CHECK_STATUS(consim_math_logsumexp(bad, 3, &out), CONSIM_STATUS_NON_FINITE);
    CHECK_STATUS(consim_math_logsumexp(lse_in, 0, &out), CONSIM_STATUS_EMPTY);
    CHECK(out == -1.0f);

    CHECK_STATUS(consim_math_cholesky(spd, 4, 2, l, 4, &log_det), CONSIM_STATUS_OK);
    CHECK(l[0] == 2.0f && l[1] == 0.0f && l[2] == 1.0f && l[3] == 2.0f);
    CHECK(fabsf(log_det - logf(16.0f)) < 1e-6f);
    CHECK_STATUS(consim_math_cholesky(spd, 4, 2, l, 4, NULL), CONSIM_STATUS_OK);
    l[0] = -1.0f;
    log_det = -1.0f;
    CHECK_STATUS(consim_math_cholesky(indefinite, 4, 2, l, 4, &log_det), CONSIM_STATUS_NOT_POSITIVE_DEFINITE);
    CHECK_STATUS(consim_math_cholesky(spd, 3, 2, l, 4, &log_det), CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK_STATUS(consim_math_cholesky(spd, 4, 2, l, 3, &log_det), CONSIM_STATUS_BUFFER_TOO_SMALL);
    CHECK_STATUS(consim_math_cholesky(spd, 4, 0, l, 4, &log_det), CONSIM_STATUS_INVALID_ARGUMENT);
    memset(big, 0, sizeof big);
    CHECK_STATUS(consim_math_cholesky(big, 17 * 17, 17, big, 17 * 17, &log_det), CONSIM_STATUS_CAPACITY_EXCEEDED);
    CHECK_STATUS(consim_math_cholesky(NULL, 4, 2, l, 4, &log_det), CONSIM_STATUS_NULL_POINTER);
    CHECK(l[0] == -1.0f && log_det == -1.0f);
}

int main(void) {
    check_versions();
    check_status_strings();
    check_rng();
    check_math();
    printf("abi_check: libconsim %s (ABI %u): %d passed, %d failed\n", consim_version(),
           (unsigned)consim_abi_version(), checks - failures, failures);
    return failures == 0 ? 0 : 1;
}
