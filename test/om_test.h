/* om_test.h - the project's minimal unit-test harness (C99, host and bare metal).
 *
 * Each test file defines static void test_*(void) functions and a main() that calls
 * OM_RUN(test_x) for each and ends with OM_TEST_END(). The closing line is
 * "<file>: N passed, N failed[, N skipped]"; tools/run_tests.sh sums them. */
#ifndef OM_TEST_H
#define OM_TEST_H

#include <stdio.h>
#include <math.h>

static int om_t_pass, om_t_fail, om_t_skip, om_t_cur_fail, om_t_cur_skip;

/* a standard normal deviate from the 64-bit LCG state *s (Box-Muller on two draws; Knuth's
 * MMIX constants): the tests' own noise, the same sequence on every platform */
static inline double om_test_gauss(unsigned long long *s)
{
    double u1, u2;
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    u1 = ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    u2 = ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
    return sqrt(-2 * log(u1)) * cos(6.283185307179586 * u2);
}

#define OM_CHECK(cond)                                                             \
    do {                                                                           \
        if (!(cond)) {                                                             \
            printf("  FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond);               \
            om_t_cur_fail = 1;                                                     \
        }                                                                          \
    } while (0)

/* |a - b| <= tol, printed on failure; arguments are converted to double */
#define OM_CHECK_NEAR(a, b, tol)                                                   \
    do {                                                                           \
        double om_a_ = (double)(a), om_b_ = (double)(b), om_tol_ = (double)(tol);  \
        if (!(fabs(om_a_ - om_b_) <= om_tol_)) {                                   \
            printf("  FAIL %s:%d: %s = %.9g, %s = %.9g, tol %.3g\n", __FILE__,     \
                   __LINE__, #a, om_a_, #b, om_b_, om_tol_);                       \
            om_t_cur_fail = 1;                                                     \
        }                                                                          \
    } while (0)

/* a <= b, printed on failure */
#define OM_CHECK_LE(a, b)                                                          \
    do {                                                                           \
        double om_a_ = (double)(a), om_b_ = (double)(b);                           \
        if (!(om_a_ <= om_b_)) {                                                   \
            printf("  FAIL %s:%d: %s = %.9g > %s = %.9g\n", __FILE__, __LINE__,    \
                   #a, om_a_, #b, om_b_);                                          \
            om_t_cur_fail = 1;                                                     \
        }                                                                          \
    } while (0)

/* mark the running test skipped (e.g. the shared recordings are absent), with a reason */
#define OM_SKIP(why)                                                               \
    do {                                                                           \
        printf("  SKIP %s\n", why);                                                \
        om_t_cur_skip = 1;                                                         \
        return;                                                                    \
    } while (0)

#define OM_RUN(fn)                                                                 \
    do {                                                                           \
        om_t_cur_fail = 0;                                                         \
        om_t_cur_skip = 0;                                                         \
        fn();                                                                      \
        if (om_t_cur_fail) {                                                       \
            om_t_fail++;                                                           \
            printf("FAIL %s\n", #fn);                                              \
        } else if (om_t_cur_skip) {                                                \
            om_t_skip++;                                                           \
        } else {                                                                   \
            om_t_pass++;                                                           \
        }                                                                          \
    } while (0)

#define OM_TEST_END(name)                                                          \
    do {                                                                           \
        if (om_t_skip) {                                                           \
            printf("%s: %d passed, %d failed, %d skipped\n", name, om_t_pass,      \
                   om_t_fail, om_t_skip);                                          \
        } else {                                                                   \
            printf("%s: %d passed, %d failed\n", name, om_t_pass, om_t_fail);      \
        }                                                                          \
        return om_t_fail ? 1 : 0;                                                  \
    } while (0)

#endif /* OM_TEST_H */
