/* queries: K-way queries and answers from C (best-of-K and rankings, Plackett–Luce).
 *
 * Two posteriors (d = 3, M = 256) with the same seed: a 2-way answer through
 * consim_posterior_add_choice must leave the first bit-identical to the second updated by
 * consim_posterior_add_answer with ψ = Φ_1 − Φ_2. Then: the information of a best-of-2 query
 * equals the pairwise information gain; best-of-3 information lies within [0, ln 3]; a ranking
 * of 3 carries at least as much as best-of-3 (its answer refines the top choice) and at most
 * ln 6; the greedy 3-tuple's reported information
 * equals consim_posterior_choice_information of the tuple. A 3-way ranking is added and the
 * evidence count grows by 3 rows; a demonstration preferred to 2 alternatives (β_D = 4) adds
 * 2 rows and moves the posterior mean towards the demonstration; a batch of 3 pairs by joint
 * information has the joint information it reports and at least the best pair's; a DPP batch
 * of 3 has the joint information it reports, and a DPP batch of 1 from a pool of 1 is the best pair. Bad input (K = 9, repeated index, wrong length, NaN,
 * unknown kind) returns a status and leaves the posterior bit-identical. With the unit-sphere
 * prior every sample keeps norm 1 and m = ‖E[w]‖ × alignment. Exits 0 only if
 * every check passes. */
#include "consim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define DIM 3
#define SAMPLES 256
#define CAPACITY 64
#define N_CAND 12

#include "check.h"

static union {
    uint64_t align;
    unsigned char bytes[CONSIM_POSTERIOR_FOOTPRINT(DIM, SAMPLES, CAPACITY)];
} mem_a, mem_b;

static union {
    uint64_t align;
    unsigned char bytes[CONSIM_RNG_FOOTPRINT];
} rng_mem;

static float before[SAMPLES * DIM];
static float after[SAMPLES * DIM];
static float wa[SAMPLES], wb[SAMPLES];

/* 1 if the two posteriors hold the same samples and weights, bit for bit. */
static int same_posteriors(consim_posterior_t *a, consim_posterior_t *b) {
    CHECK_STATUS(consim_posterior_samples(a, before, SAMPLES * DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_samples(b, after, SAMPLES * DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_weights(a, wa, SAMPLES), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_weights(b, wb, SAMPLES), CONSIM_STATUS_OK);
    return memcmp(before, after, sizeof before) == 0 && memcmp(wa, wb, sizeof wa) == 0;
}

int main(void) {
    consim_posterior_config_t cfg;
    consim_posterior_t *a = NULL, *b = NULL;
    consim_rng_t *rng = NULL;
    static float cand[N_CAND * DIM];
    float psi[DIM], pair_ig = 0.0f, best2 = 0.0f, best3 = 0.0f, rank3 = 0.0f, greedy = 0.0f;
    float tuple[3 * DIM], check_v = 0.0f, ess = 0.0f;
    uint32_t order2[1] = {1}, order3[3] = {2, 0, 1}, picked[3] = {0, 0, 0};
    size_t n_a = 0, n_b = 0, n_before = 0, i, k;
    int same;

    CHECK_STATUS(consim_rng_init(&rng_mem, sizeof rng_mem, 77, 32, &rng), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_rng_fill_normal(rng, cand, N_CAND * DIM), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_config_default(DIM, SAMPLES, CAPACITY, &cfg), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_init(&mem_a, sizeof mem_a, &cfg, 5, &a), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_init(&mem_b, sizeof mem_b, &cfg, 5, &b), CONSIM_STATUS_OK);
    if (failures) {
        fprintf(stderr, "setup failed\n");
        return 1;
    }

    /* K = 2 is the pairwise answer, bit for bit ("option 2 is best" = PREFER_B). */
    for (k = 0; k < DIM; k++) psi[k] = cand[k] - cand[DIM + k];
    CHECK_STATUS(consim_posterior_add_choice(a, cand, 2 * DIM, 2, order2, 1), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_add_answer(b, psi, DIM, CONSIM_ANSWER_PREFER_B), CONSIM_STATUS_OK);
    same = same_posteriors(a, b);
    CHECK(same);
    printf("2-way answer = pairwise answer (samples and weights), bit for bit: %s\n", same ? "yes" : "NO");

    /* Information of K-way queries. */
    CHECK_STATUS(consim_posterior_acquisition(a, CONSIM_ACQUISITION_INFORMATION_GAIN, psi, DIM, &pair_ig),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_choice_information(a, cand, 2 * DIM, 2, CONSIM_CHOICE_BEST_OF, &best2),
                 CONSIM_STATUS_OK);
    CHECK(fabsf(best2 - pair_ig) < 1e-5f);
    CHECK_STATUS(consim_posterior_choice_information(a, cand, 3 * DIM, 3, CONSIM_CHOICE_BEST_OF, &best3),
                 CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_choice_information(a, cand, 3 * DIM, 3, CONSIM_CHOICE_RANKING, &rank3),
                 CONSIM_STATUS_OK);
    CHECK(best3 >= 0.0f && best3 <= logf(3.0f) + 1e-6f);
    CHECK(rank3 + 1e-6f >= best3 && rank3 <= logf(6.0f) + 1e-6f);
    printf("information: pair %.4f = best-of-2 %.4f; best-of-3 %.4f <= ranking of 3 %.4f nats\n",
           pair_ig, best2, best3, rank3);

    /* Greedy 3-tuple from the candidates. */
    CHECK_STATUS(consim_posterior_greedy_choice(a, cand, N_CAND * DIM, N_CAND, CONSIM_CHOICE_BEST_OF,
                                                picked, 3, &greedy),
                 CONSIM_STATUS_OK);
    for (i = 0; i < 3; i++) {
        CHECK(picked[i] < N_CAND);
        for (k = 0; k < DIM; k++) tuple[i * DIM + k] = cand[picked[i] * DIM + k];
    }
    CHECK(picked[0] != picked[1] && picked[0] != picked[2] && picked[1] != picked[2]);
    CHECK_STATUS(consim_posterior_choice_information(a, tuple, 3 * DIM, 3, CONSIM_CHOICE_BEST_OF, &check_v),
                 CONSIM_STATUS_OK);
    CHECK(check_v == greedy);
    printf("greedy best-of-3 of %d candidates: (%u, %u, %u), %.4f nats\n", N_CAND, (unsigned)picked[0],
           (unsigned)picked[1], (unsigned)picked[2], greedy);

    /* A batch of 3 pairs by joint information: its value equals the joint information of the
     * three ψ, and is at least the best single pair's information gain. */
    {
        uint32_t bf[3], bs[3];
        float bv = 0.0f, joint = 0.0f, one = 0.0f, bpsi[3 * DIM];
        uint32_t i1 = 0, j1 = 0;
        CHECK_STATUS(consim_posterior_batch_pairs(a, cand, N_CAND * DIM, N_CAND, 1000, bf, bs, 3, &bv),
                     CONSIM_STATUS_OK);
        for (i = 0; i < 3; i++) {
            CHECK(bf[i] < bs[i] && bs[i] < N_CAND);
            for (k = 0; k < DIM; k++) bpsi[i * DIM + k] = cand[bf[i] * DIM + k] - cand[bs[i] * DIM + k];
        }
        CHECK_STATUS(consim_posterior_joint_information(a, bpsi, 3 * DIM, 3, &joint), CONSIM_STATUS_OK);
        CHECK(fabsf(joint - bv) < 1e-5f);
        CHECK_STATUS(consim_posterior_best_pair(a, cand, N_CAND * DIM, N_CAND, CONSIM_ACQUISITION_INFORMATION_GAIN,
                                                &i1, &j1, &one),
                     CONSIM_STATUS_OK);
        CHECK(bv + 1e-5f >= one);
        printf("batch of 3 pairs: (%u,%u) (%u,%u) (%u,%u), joint %.4f nats >= best pair %.4f\n", (unsigned)bf[0],
               (unsigned)bs[0], (unsigned)bf[1], (unsigned)bs[1], (unsigned)bf[2], (unsigned)bs[2], bv, one);
        CHECK_STATUS(consim_posterior_batch_pairs(a, cand, N_CAND * DIM, N_CAND, 1000, bf, bs, 9, &bv),
                     CONSIM_STATUS_CAPACITY_EXCEEDED);

        /* The DPP batch: 3 distinct pairs whose reported value is their joint information;
         * one pair from a pool of 1 is the best pair by information gain. */
        CHECK_STATUS(consim_posterior_dpp_pairs(a, cand, N_CAND * DIM, N_CAND, 1000, 16, 1.0f, 0.0f, bf, bs, 3, &bv),
                     CONSIM_STATUS_OK);
        for (i = 0; i < 3; i++) {
            CHECK(bf[i] < bs[i] && bs[i] < N_CAND);
            for (k = 0; k < DIM; k++) bpsi[i * DIM + k] = cand[bf[i] * DIM + k] - cand[bs[i] * DIM + k];
        }
        CHECK((bf[0] != bf[1] || bs[0] != bs[1]) && (bf[0] != bf[2] || bs[0] != bs[2]) &&
              (bf[1] != bf[2] || bs[1] != bs[2]));
        CHECK_STATUS(consim_posterior_joint_information(a, bpsi, 3 * DIM, 3, &joint), CONSIM_STATUS_OK);
        CHECK(fabsf(joint - bv) < 1e-5f);
        printf("DPP batch of 3 pairs: (%u,%u) (%u,%u) (%u,%u), joint %.4f nats\n", (unsigned)bf[0], (unsigned)bs[0],
               (unsigned)bf[1], (unsigned)bs[1], (unsigned)bf[2], (unsigned)bs[2], bv);
        CHECK_STATUS(consim_posterior_dpp_pairs(a, cand, N_CAND * DIM, N_CAND, 1000, 1, 1.0f, 0.0f, bf, bs, 1, &bv),
                     CONSIM_STATUS_OK);
        CHECK(bf[0] == i1 && bs[0] == j1 && fabsf(bv - one) < 1e-6f);
        CHECK_STATUS(consim_posterior_dpp_pairs(a, cand, N_CAND * DIM, N_CAND, 1000, 0, 1.0f, 0.0f, bf, bs, 1, &bv),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_posterior_dpp_pairs(a, cand, N_CAND * DIM, N_CAND, 1000, 2, 1.0f, 0.0f, bf, bs, 3, &bv),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_posterior_dpp_pairs(a, cand, N_CAND * DIM, N_CAND, 1000, 16, NAN, 0.0f, bf, bs, 3, &bv),
                     CONSIM_STATUS_NON_FINITE);
        CHECK_STATUS(consim_posterior_dpp_pairs(a, cand, N_CAND * DIM, N_CAND, 1000, 16, 1.0f, 0.0f, bf, bs, 9, &bv),
                     CONSIM_STATUS_CAPACITY_EXCEEDED);
    }

    /* A ranking of 3 stores 2 + 1 rows. */
    CHECK_STATUS(consim_posterior_stats(a, &ess, &n_a), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_add_choice(a, tuple, 3 * DIM, 3, order3, 3), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_stats(a, &ess, &n_b), CONSIM_STATUS_OK);
    CHECK(n_b == n_a + 3);

    /* A demonstration (the user's own driving, preferred to 2 alternatives, β_D = 4): 2 rows;
     * the posterior mean moves towards the demonstration's features. */
    {
        float demo[DIM] = {1.0f, 0.5f, -0.5f}, alts[2 * DIM] = {-1.0f, 0.0f, 0.5f, 0.0f, -1.0f, 0.0f};
        float mean0[DIM], mean1[DIM], dot0 = 0.0f, dot1 = 0.0f;
        CHECK_STATUS(consim_posterior_mean(a, 0, mean0, DIM), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_stats(a, &ess, &n_a), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_add_demonstration(a, demo, DIM, alts, 2 * DIM, 4.0f), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_stats(a, &ess, &n_b), CONSIM_STATUS_OK);
        CHECK(n_b == n_a + 2);
        CHECK_STATUS(consim_posterior_mean(a, 0, mean1, DIM), CONSIM_STATUS_OK);
        for (k = 0; k < DIM; k++) {
            dot0 += mean0[k] * (demo[k] - 0.5f * (alts[k] + alts[DIM + k]));
            dot1 += mean1[k] * (demo[k] - 0.5f * (alts[k] + alts[DIM + k]));
        }
        CHECK(dot1 > dot0);
        printf("demonstration: E[w]·(Φ_demo − mean Φ_alt) %.3f -> %.3f\n", dot0, dot1);
        CHECK_STATUS(consim_posterior_add_demonstration(a, demo, DIM - 1, alts, 2 * DIM, 4.0f),
                     CONSIM_STATUS_DIMENSION_MISMATCH);
        CHECK_STATUS(consim_posterior_add_demonstration(a, demo, DIM, alts, 2 * DIM, NAN),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_posterior_stats(a, &ess, &n_a), CONSIM_STATUS_OK);
        CHECK(n_a == n_b);
    }

    /* Bad input: a status, nothing changed. */
    {
        static float nine[9 * DIM];
        uint32_t rep[2] = {0, 0}, big[1] = {3}, nine_order[1] = {0};
        float nan3[3 * DIM];
        memcpy(nan3, tuple, sizeof nan3);
        nan3[4] = NAN;
        for (i = 0; i < 9 * DIM; i++) nine[i] = (float)i;
        CHECK_STATUS(consim_posterior_samples(a, before, SAMPLES * DIM), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_stats(a, &ess, &n_before), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_add_choice(a, nine, 9 * DIM, 9, nine_order, 1),
                     CONSIM_STATUS_CAPACITY_EXCEEDED);
        CHECK_STATUS(consim_posterior_add_choice(a, tuple, 3 * DIM, 3, rep, 2), CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_posterior_add_choice(a, tuple, 3 * DIM, 3, big, 1), CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_posterior_add_choice(a, tuple, 3 * DIM - 1, 3, order3, 1),
                     CONSIM_STATUS_DIMENSION_MISMATCH);
        CHECK_STATUS(consim_posterior_add_choice(a, nan3, 3 * DIM, 3, order3, 1), CONSIM_STATUS_NON_FINITE);
        CHECK_STATUS(consim_posterior_add_choice(a, NULL, 3 * DIM, 3, order3, 1), CONSIM_STATUS_NULL_POINTER);
        CHECK_STATUS(consim_posterior_choice_information(a, tuple, 3 * DIM, 3, 2, &check_v),
                     CONSIM_STATUS_UNKNOWN_ENUM);
        CHECK_STATUS(consim_posterior_choice_information(a, nine, 6 * DIM, 6, CONSIM_CHOICE_RANKING, &check_v),
                     CONSIM_STATUS_CAPACITY_EXCEEDED);
        CHECK_STATUS(consim_posterior_greedy_choice(a, cand, N_CAND * DIM, N_CAND, CONSIM_CHOICE_BEST_OF,
                                                    picked, 1, &greedy),
                     CONSIM_STATUS_INVALID_ARGUMENT);
        CHECK_STATUS(consim_posterior_samples(a, after, SAMPLES * DIM), CONSIM_STATUS_OK);
        CHECK_STATUS(consim_posterior_stats(a, &ess, &n_a), CONSIM_STATUS_OK);
        same = memcmp(before, after, sizeof before) == 0 && n_a == n_before;
        CHECK(same);
        printf("bad K-way input: statuses returned, posterior unchanged: %s\n", same ? "yes" : "NO");
    }

    /* The unit-sphere prior (APReL's): every sample has norm 1 before and after answers, the
     * goodness equals ‖E[w]‖ times the alignment, and an unknown prior code is refused. */
    CHECK_STATUS(consim_posterior_deinit(b), CONSIM_STATUS_OK);
    {
        consim_posterior_config_t sc = cfg;
        float w_true[DIM] = {0.48f, -0.64f, 0.6f}, mean[DIM], m = 0.0f, al = 0.0f, nm = 0.0f;
        float worst = 0.0f;
        size_t bytes = 0;
        int on_sphere;
        sc.prior = 2;
        CHECK_STATUS(consim_posterior_footprint(&sc, &bytes), CONSIM_STATUS_UNKNOWN_ENUM);
        sc.prior = CONSIM_PRIOR_UNIT_SPHERE;
        CHECK(cfg.prior == CONSIM_PRIOR_UNIT_BALL);
        CHECK_STATUS(consim_posterior_init(&mem_b, sizeof mem_b, &sc, 5, &b), CONSIM_STATUS_OK);
        for (i = 0; i < N_CAND - 1; i++) {
            float u = 0.0f;
            for (k = 0; k < DIM; k++) {
                psi[k] = cand[i * DIM + k] - cand[(i + 1) * DIM + k];
                u += w_true[k] * psi[k];
            }
            CHECK_STATUS(consim_posterior_add_answer(b, psi, DIM, u >= 0.0f ? CONSIM_ANSWER_PREFER_A
                                                                            : CONSIM_ANSWER_PREFER_B),
                         CONSIM_STATUS_OK);
        }
        CHECK_STATUS(consim_posterior_samples(b, after, SAMPLES * DIM), CONSIM_STATUS_OK);
        for (i = 0; i < SAMPLES; i++) {
            float n2 = 0.0f;
            for (k = 0; k < DIM; k++) n2 += after[i * DIM + k] * after[i * DIM + k];
            if (fabsf(n2 - 1.0f) > worst) worst = fabsf(n2 - 1.0f);
        }
        on_sphere = worst < 1e-5f;
        CHECK(on_sphere);
        CHECK_STATUS(consim_posterior_mean(b, 0, mean, DIM), CONSIM_STATUS_OK);
        for (k = 0; k < DIM; k++) nm += mean[k] * mean[k];
        nm = sqrtf(nm);
        CHECK_STATUS(consim_posterior_goodness(b, w_true, DIM, &m, &al), CONSIM_STATUS_OK);
        CHECK(fabsf(m - nm * al) < 1e-4f);
        CHECK(al > 0.5f);
        printf("sphere prior: samples on the sphere (max |‖w‖²−1| %.1e): %s; m %.4f = ‖E[w]‖ %.4f × alignment %.4f\n",
               worst, on_sphere ? "yes" : "NO", m, nm, al);
    }

    CHECK_STATUS(consim_posterior_deinit(a), CONSIM_STATUS_OK);
    CHECK_STATUS(consim_posterior_deinit(b), CONSIM_STATUS_OK);
    printf("queries: %d checks, %d failures\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
