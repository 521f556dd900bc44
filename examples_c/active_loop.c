/* active_loop: active preference learning against a simulated user, entirely from C.
 *
 * A posterior over reward weights (d = 5, M = 512, 256 answers: the reference configuration)
 * lives in a static array sized by CONSIM_POSTERIOR_FOOTPRINT. Each iteration picks the pair
 * of 40 fixed candidate trajectories (feature vectors) with the largest information gain,
 * asks a simulated noisy-rational user with hidden weights w_true, and updates the
 * posterior. It prints the goodness m (thesis eq. 6.1) per iteration and checks that m rises;
 * it also checks the footprint macro against the function and that bad input leaves the
 * posterior bit-identical. Exits 0 only if every check passes. */
#include "consim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define DIM 5
#define SAMPLES 512
#define CAPACITY 256
#define N_CAND 40
#define ITERS 30

#include "check.h"

/* Object memory aligned to CONSIM_ALIGN (8) through a union with uint64_t. */
static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, SAMPLES, CAPACITY)];
} post_mem;

static union {
    uint64_t align;
    unsigned char bytes[CONSIM_USER_FOOTPRINT];
} user_mem;

static union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT];
} rng_mem;

static float samples_before[SAMPLES * DIM];
static float samples_after[SAMPLES * DIM];

static void check_footprints(void) {
    static const uint32_t sizes[][3] = {{1, 2, 1}, {2, 100, 10}, {5, 512, 256}, {16, 1000, 64}, {7, 3, 65536}};
    size_t i;
    for (i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        consim_posterior_config_t cfg;
        size_t bytes = 0;
        CHECK_STATUS(consim_posterior_config_default(sizes[i][0], sizes[i][1], sizes[i][2], &cfg),
                     CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_footprint(&cfg, &bytes), CONSIM_STATUS_OK);
        CHECK(bytes == CONSIM_POSTERIOR_FOOTPRINT(sizes[i][0], sizes[i][1], sizes[i][2]));
    }
    CHECK(CONSIM_POSTERIOR_FOOTPRINT(5, 512, 256) == CONSIM_POSTERIOR_REFERENCE_FOOTPRINT);
    CHECK(CONSIM_POSTERIOR_REFERENCE_FOOTPRINT <= 64u * 1024u);
    printf("footprint of the reference posterior (d=5, M=512, 256 answers): %u bytes\n",
           (unsigned)CONSIM_POSTERIOR_REFERENCE_FOOTPRINT);
}

int main(void) {
    static const float w_true[DIM] = {0.164f, -0.098f, 0.872f, -0.436f, -0.115f};
    static float features[N_CAND * DIM];
    consim_posterior_config_t cfg;
    consim_user_config_t ucfg;
    consim_posterior_t *post = NULL;
    consim_user_t *user = NULL;
    consim_rng_t *rng = NULL;
    float m_first = 0.0f, m_last = 0.0f, early = 0.0f, late = 0.0f;
    int it;

    check_footprints();

    CHECK_STATUS(consim_rng_init(&rng_mem, sizeof rng_mem, 2024, 32, &rng), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_fill_normal(rng, features, N_CAND * DIM), CONSIM_STATUS_OK);

    CHECK_STATUS(consim_posterior_config_default(DIM, SAMPLES, CAPACITY, &cfg), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_init(&post_mem, sizeof post_mem, &cfg, 7, &post), CONSIM_STATUS_OK);

    ucfg.beta = 5.0f;
    ucfg.deterministic = 0;
    ucfg.mistake_rate = 0.0f;
    ucfg.equal_threshold = 0.0f;
    ucfg.myopic_gamma = 1.0f;
    ucfg.skip = 0;
    ucfg.skip_threshold = 0.0f;
    CHECK_STATUS(consim_user_init(&user_mem, sizeof user_mem, &ucfg, w_true, DIM, 11, &user),
                 CONSIM_STATUS_OK);
    if (failures) {
        fprintf(stderr, "setup failed\n");
        return 1;
    }

    CHECK_STATUS(consim_posterior_goodness(post, w_true, DIM, &m_first, NULL), CONSIM_STATUS_OK);
    printf("iteration  0: m = %+.3f (prior)\n", m_first);
    for (it = 1; it <= ITERS; it++) {
        uint32_t i = 0, j = 0;
        float score = 0.0f, m = 0.0f, align = 0.0f, psi[DIM];
        int32_t answer = 0;
        int k;
        CHECK_STATUS(consim_posterior_best_pair(post, features, N_CAND * DIM, N_CAND,
                                                CONSIM_ACQUISITION_INFORMATION_GAIN, &i, &j, &score),
                     CONSIM_STATUS_OK);
        CHECK(i < j && j < N_CAND);
        CHECK(score >= 0.0f && score <= 0.6932f);
        for (k = 0; k < DIM; k++) {
            psi[k] = features[i * DIM + k] - features[j * DIM + k];
        }
        CHECK_STATUS(consim_user_answer(user, psi, DIM, &answer), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_add_answer(post, psi, DIM, answer), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_goodness(post, w_true, DIM, &m, &align), CONSIM_STATUS_OK);
        printf("iteration %2d: pair (%2u,%2u) info %.3f nats, answer %+d, m = %+.3f, alignment %+.3f\n",
               it, (unsigned)i, (unsigned)j, score, (int)answer, m, align);
        if (it <= 5) early += m / 5.0f;
        if (it > ITERS - 5) late += m / 5.0f;
        m_last = m;
    }
    CHECK(fabsf(m_first) < 0.1f);
    CHECK(m_last > 0.8f);
    CHECK(late > early + 0.1f);
    printf("m: prior %+.3f, first five %+.3f, last five %+.3f, final %+.3f\n", m_first, early, late,
           m_last);

    /* Bad input: nothing changes, bit for bit. */
    {
        float bad[DIM] = {1.0f, 0.0f, 0.0f, 0.0f, 0.0f};
        size_t n_before = 0, n_after = 0;
        float ess_before = 0.0f, ess_after = 0.0f;
        CHECK_STATUS(consim_posterior_samples(post, samples_before, SAMPLES * DIM), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_stats(post, &ess_before, &n_before), CONSIM_STATUS_OK);
        bad[1] = NAN;
        CHECK_STATUS(consim_posterior_add_answer(post, bad, DIM, CONSIM_ANSWER_PREFER_A),
                     CONSIM_STATUS_NON_FINITE);
        bad[1] = INFINITY;
        CHECK_STATUS(consim_posterior_add_answer(post, bad, DIM, CONSIM_ANSWER_PREFER_A),
                     CONSIM_STATUS_NON_FINITE);
        bad[1] = 0.0f;
        CHECK_STATUS(consim_posterior_add_answer(post, bad, DIM, 2), CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_posterior_add_answer(post, bad, DIM, CONSIM_ANSWER_ABOUT_EQUAL),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_posterior_add_answer(post, bad, DIM - 1, CONSIM_ANSWER_PREFER_A),
                     CONSIM_STATUS_DIMENSION_MISMATCH);
        bad[0] = 0.0f;
        CHECK_STATUS(consim_posterior_add_answer(post, bad, DIM, CONSIM_ANSWER_PREFER_A),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_posterior_add_answer(NULL, bad, DIM, CONSIM_ANSWER_PREFER_A),
                     CONSIM_STATUS_NULL_POINTER);
        CHECK_STATUS(consim_posterior_best_pair(post, features, N_CAND * DIM, N_CAND, 9, NULL, NULL, NULL),
                     CONSIM_STATUS_UNKNOWN_ENUM);
        CHECK_STATUS(consim_posterior_samples(post, samples_after, SAMPLES * DIM), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_stats(post, &ess_after, &n_after), CONSIM_STATUS_OK);
        CHECK(memcmp(samples_before, samples_after, sizeof samples_before) == 0);
        CHECK(n_before == (size_t)ITERS && n_after == n_before);
        CHECK(memcmp(&ess_before, &ess_after, sizeof ess_before) == 0);
        CHECK_STATUS(consim_posterior_samples(post, samples_after, SAMPLES * DIM - 1),
                     CONSIM_STATUS_BUFFER_TOO_SMALL);
    }

    CHECK_STATUS(consim_posterior_deinit(post), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_deinit(post), CONSIM_STATUS_INVALID_HANDLE);
    CHECK_STATUS(consim_user_deinit(user), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_deinit(rng), CONSIM_STATUS_OK);

    printf("active_loop: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
