/* Corrupted objects (issue 14, item 5): a posterior after answers and a trained BNN model,
 * every byte of their header changed in turn (xor 0xFF and xor 0x01), then methods called.
 * Checks: no call writes past the object's footprint (guard bytes after it stay intact; the
 * sanitizer and valgrind builds of `make check` also catch any out-of-bounds access); a
 * change of the tag, seal or recorded length (the first CONSIM_SLOT_PREFIX bytes) gives
 * CONSIM_STATUS_INVALID_HANDLE or CONSIM_STATUS_CORRUPT; every status is a documented one.
 * The header is restored after each case. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "consim.h"

#define SLOT_PREFIX 16 /* tag, seal, recorded arena length */
#define GUARD 4096
#define GUARD_BYTE 0xA5

#define P_DIM 3
#define P_SAMPLES 16
#define P_CAP 8
#define P_BYTES CONSIM_POSTERIOR_FOOTPRINT(P_DIM, P_SAMPLES, P_CAP)
#define B_BYTES CONSIM_BNN_FOOTPRINT(2, 1, 8, 1, 16, 4, 4)

static union {
    uint64_t align;
    unsigned char bytes[P_BYTES + GUARD];
} g_post;
static union {
    uint64_t align;
    unsigned char bytes[B_BYTES + GUARD];
} g_bnn;
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT];
} g_rng_mem;
static unsigned char g_clean[B_BYTES > P_BYTES ? B_BYTES : P_BYTES];
static consim_rng_t *g_rng;

static int guard_intact(const unsigned char *p)
{
    size_t i;
    for (i = 0; i < GUARD; i++) {
        if (p[i] != GUARD_BYTE) {
            return 0;
        }
    }
    return 1;
}

static int documented(consim_status_t s)
{
    return s <= CONSIM_STATUS_OK && s >= CONSIM_STATUS_CORRUPT;
}

static consim_status_t use_posterior(consim_posterior_t *p)
{
    const float psi[P_DIM] = {0.3f, -0.2f, 0.1f};
    float mean[P_DIM];
    consim_status_t a = consim_posterior_add_answer(p, psi, P_DIM, CONSIM_ANSWER_PREFER_A);
    consim_status_t m = consim_posterior_mean(p, 0, mean, P_DIM);
    CHECK(documented(a) && documented(m));
    return a != CONSIM_STATUS_OK ? a : m;
}

static const float X[8] = {0.0f, 1.0f, 0.5f, -0.5f, 1.0f, 0.0f, -1.0f, 2.0f};
static const float U[4] = {0.1f, -0.2f, 0.3f, 0.0f};
static const float XN[8] = {0.1f, 0.9f, 0.3f, -0.3f, 1.3f, -0.3f, -1.0f, 2.0f};

static consim_status_t use_bnn(consim_bnn_t *b)
{
    float loss = 0.0f, m[2], v[2];
    consim_status_t s[3];
    size_t i;
    s[0] = consim_bnn_add_transitions(b, X, 8, U, 4, XN, 8);
    s[1] = consim_bnn_train(b, 1, &loss);
    s[2] = consim_bnn_predict(b, X, 2, U, 1, 2, g_rng, m, 2, v, 2);
    for (i = 0; i < 3; i++) {
        CHECK(documented(s[i]));
        if (s[i] != CONSIM_STATUS_OK) {
            return s[i];
        }
    }
    return CONSIM_STATUS_OK;
}

/* Flips every header byte of the object at mem (footprint len, header header_len) in turn. */
static void corrupt_each_byte(unsigned char *mem, size_t len, size_t header_len, int is_bnn,
                              const char *what)
{
    size_t i, rejected = 0, cases = 0;
    int f;
    static const unsigned char flips[2] = {0xFFu, 0x01u};
    memcpy(g_clean, mem, len);
    for (i = 0; i < header_len; i++) {
        for (f = 0; f < 2; f++) {
            consim_status_t s;
            mem[i] ^= flips[f];
            s = is_bnn ? use_bnn((consim_bnn_t *)(void *)mem)
                       : use_posterior((consim_posterior_t *)(void *)mem);
            CHECK(guard_intact(mem + len));
            if (i < SLOT_PREFIX) {
                CHECK(s == CONSIM_STATUS_INVALID_HANDLE || s == CONSIM_STATUS_CORRUPT);
            }
            rejected += (s == CONSIM_STATUS_INVALID_HANDLE || s == CONSIM_STATUS_CORRUPT);
            cases++;
            memcpy(mem, g_clean, len);
        }
    }
    printf("%s: %lu corrupted headers, %lu rejected (INVALID_HANDLE/CORRUPT), no write past "
           "the object\n",
           what, (unsigned long)cases, (unsigned long)rejected);
}

int main(void)
{
    consim_posterior_config_t pc;
    consim_bnn_config_t bc;
    consim_posterior_t *post = NULL;
    consim_bnn_t *bnn = NULL;
    float loss = 0.0f;
    size_t n = 0;

    memset(g_post.bytes, GUARD_BYTE, sizeof g_post.bytes);
    memset(g_bnn.bytes, GUARD_BYTE, sizeof g_bnn.bytes);
    CHECK_STATUS(consim_rng_init(g_rng_mem.bytes, sizeof g_rng_mem.bytes, 1, 0, &g_rng),
                 CONSIM_STATUS_OK);

    CHECK_STATUS(consim_posterior_config_default(P_DIM, P_SAMPLES, P_CAP, &pc), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_footprint(&pc, &n), CONSIM_STATUS_OK);
    CHECK(n == P_BYTES);
    CHECK_STATUS(consim_posterior_init(g_post.bytes, P_BYTES, &pc, 7, &post), CONSIM_STATUS_OK);
    CHECK_STATUS(use_posterior(post), CONSIM_STATUS_OK);
    corrupt_each_byte(g_post.bytes, P_BYTES, CONSIM_POSTERIOR_HEADER_BYTES, 0, "posterior");
    CHECK_STATUS(use_posterior(post), CONSIM_STATUS_OK);

    CHECK_STATUS(consim_bnn_config_default(2, 1, 8, 1, 16, &bc), CONSIM_STATUS_OK);
    bc.batch = 4;
    bc.max_samples = 4;
    CHECK_STATUS(consim_bnn_footprint(&bc, &n), CONSIM_STATUS_OK);
    CHECK(n == B_BYTES);
    CHECK_STATUS(consim_bnn_init(g_bnn.bytes, B_BYTES, &bc, &bnn), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_bnn_add_transitions(bnn, X, 8, U, 4, XN, 8), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_bnn_train(bnn, 3, &loss), CONSIM_STATUS_OK);
    corrupt_each_byte(g_bnn.bytes, B_BYTES, CONSIM_BNN_HEADER_BYTES, 1, "bnn");

    CHECK_STATUS(consim_bnn_deinit(bnn), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_deinit(post), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_deinit(g_rng), CONSIM_STATUS_OK);
    printf("corrupt: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
