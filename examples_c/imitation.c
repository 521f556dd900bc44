/* imitation.c: the expert distribution (thesis eq. 4.7) and the Gaussian KL of the imitation
 * cost (eq. 4.9) through the C API, checked against direct computations:
 *   - consim_expert_stats_compute on demonstrations with a known mean and spread, against a
 *     two-pass computation in double, with the covariance floor on the diagonal;
 *   - consim_imitation_kl: identical Gaussians give 0, the 1-D case by hand, the gradient
 *     against central differences of the KL itself;
 *   - bad input (NaN, fewer than two demonstrations, wrong lengths, NULL, a dimension beyond
 *     CONSIM_IMITATION_MAX_DIM, a singular covariance) gives an error and writes nothing. */
#include <math.h>
#include <string.h>

#include "check.h"

#define N 6
#define T 4
#define D 3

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
  printf("%d passed, %d failed\n", checks - failures, failures);
  return failures ? 1 : 0;
}
