/* check.h: the tiny test harness shared by the C programs under examples_c/.
 *
 * CHECK(cond) and CHECK_STATUS(expr, want) count checks and failures and print every failed
 * check with its file and line; each program ends by printing "N passed, M failed" and
 * returning non-zero if anything failed. Also asserts at compile time that consim_status_t is
 * 4 bytes (C11 _Static_assert, C++ static_assert, or a negative-array typedef in C99). */
#ifndef CONSIM_EXAMPLES_CHECK_H
#define CONSIM_EXAMPLES_CHECK_H

#include <stdio.h>

#include "consim.h"

#if defined(__cplusplus)
static_assert(sizeof(consim_status_t) == 4, "consim_status_t must be 4 bytes");
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
_Static_assert(sizeof(consim_status_t) == 4, "consim_status_t must be 4 bytes");
#else
typedef char consim_status_t_is_4_bytes[(sizeof(consim_status_t) == 4) ? 1 : -1];
#endif

static int failures = 0;
static int checks = 0;

#define CHECK(cond)                                                                    \
    do {                                                                               \
        checks++;                                                                      \
        if (!(cond)) {                                                                 \
            failures++;                                                                \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);   \
        }                                                                              \
    } while (0)

#define CHECK_STATUS(expr, want)                                                       \
    do {                                                                               \
        consim_status_t got_ = (expr);                                                 \
        checks++;                                                                      \
        if (got_ != (want)) {                                                          \
            failures++;                                                                \
            fprintf(stderr, "%s:%d: %s returned %d (%s), want %d\n", __FILE__, __LINE__, \
                    #expr, (int)got_, consim_status_str(got_), (int)(want));           \
        }                                                                              \
    } while (0)

#endif /* CONSIM_EXAMPLES_CHECK_H */
