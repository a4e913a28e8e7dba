/* test_rng.c - om_rng: known answers of xoshiro128** and SplitMix64 seeding, determinism,
 * moments and distribution of the uniform and normal deviates. Statistics are accumulated in
 * double in the test; every tolerance is a multiple of the estimator's standard error. */
#include <string.h>
#include "openmotion/om_math.h"
#include "openmotion/om_rng.h"
#include "om_test.h"

/* reference outputs computed with an independent Python transcription of Blackman & Vigna's
   xoshiro128** 1.1 (state {1,2,3,4}) and of SplitMix64 (seed 0 gives 0xe220a8397b1dcdaf) */
static void test_rng_xoshiro_known_answer(void)
{
    static const uint32_t want[5] = {11520u, 0u, 5927040u, 70819200u, 2031721883u};
    om_rng r;
    int i;
    r.s[0] = 1u; r.s[1] = 2u; r.s[2] = 3u; r.s[3] = 4u;
    for (i = 0; i < 5; i++) {
        OM_CHECK(om_rng_u32(&r) == want[i]);
    }
}

static void test_rng_seed_known_answer(void)
{
    om_rng r;
    om_rng_seed(&r, 0);
    OM_CHECK(r.s[0] == 0x7b1dcdafu && r.s[1] == 0xe220a839u);
    OM_CHECK(om_rng_u32(&r) == 3737715805u);
    om_rng_seed(&r, 12345);
    OM_CHECK(om_rng_u32(&r) == 2314518269u);
    OM_CHECK(om_rng_u32(&r) == 2498321016u);
}

static void test_rng_same_seed_same_stream_other_seed_differs(void)
{
    om_rng a, b, c;
    int i, same = 1, diff = 0;
    om_rng_seed(&a, 42);
    om_rng_seed(&b, 42);
    om_rng_seed(&c, 43);
    for (i = 0; i < 1000; i++) {
        om_real na = om_rng_normal(&a), nb = om_rng_normal(&b);
        om_real ua = om_rng_uniform(&a), ub = om_rng_uniform(&b);
        if (!(na == nb && ua == ub)) same = 0;
        if (om_rng_u32(&c) != om_rng_u32(&a)) diff++;
        (void)om_rng_u32(&b);
    }
    OM_CHECK(same);
    OM_CHECK(diff > 990); /* two independent 32-bit streams collide with probability 2^-32 per draw */
}

static void test_rng_uniform_range_and_moments(void)
{
    om_rng r;
    const long n = 1000000;
    long i, bins[10] = {0};
    double s1 = 0, s2 = 0, chi2 = 0;
    int out = 0;
    om_rng_seed(&r, 7);
    for (i = 0; i < n; i++) {
        om_real u = om_rng_uniform(&r);
        double d = (double)u;
        if (!(u >= OM_R(0.0) && u < OM_R(1.0))) out++;
        s1 += d;
        s2 += d * d;
        bins[(int)(d * 10.0)]++;
    }
    OM_CHECK(out == 0);
    /* mean 1/2 with standard error sqrt(1/12 / n) = 2.9e-4: 5 sigma */
    OM_CHECK_NEAR(s1 / (double)n, 0.5, 5.0 * 2.9e-4);
    /* E[u^2] = 1/3, var(u^2) = 1/5 - 1/9 = 0.0889, standard error 3.0e-4: 5 sigma */
    OM_CHECK_NEAR(s2 / (double)n, 1.0 / 3.0, 5.0 * 3.0e-4);
    for (i = 0; i < 10; i++) {
        double e = (double)n / 10.0;
        chi2 += ((double)bins[i] - e) * ((double)bins[i] - e) / e;
    }
    /* chi-square with 9 degrees of freedom: P(chi2 > 33.7) = 1e-4 */
    OM_CHECK_LE(chi2, 33.7);
}

static double norm_cdf(double x) { return 0.5 * erfc(-x / sqrt(2.0)); }

static void test_rng_normal_moments_and_histogram(void)
{
    om_rng r;
    const long n = 1000000;
    long i, tail = 0, bins[34] = {0};
    double s1 = 0, s2 = 0, s3 = 0, s4 = 0, chi2 = 0;
    int bad = 0;
    om_rng_seed(&r, 2024);
    for (i = 0; i < n; i++) {
        om_real x = om_rng_normal(&r);
        double d = (double)x;
        int k;
        if (!om_isfinite(x)) bad++;
        s1 += d; s2 += d * d; s3 += d * d * d; s4 += d * d * d * d;
        if (fabs(d) > 3.442619855899) tail++;
        /* 32 bins of width 0.25 on [-4, 4] plus one open bin on each side */
        k = d < -4.0 ? 0 : (d >= 4.0 ? 33 : 1 + (int)floor((d + 4.0) * 4.0));
        if (k > 33) k = 33;
        bins[k]++;
    }
    OM_CHECK(bad == 0);
    /* standard errors for n = 1e6: mean 1e-3, E x^2 sqrt(2)e-3, E x^3 sqrt(15)e-3, E x^4 sqrt(96)e-3 */
    OM_CHECK_NEAR(s1 / (double)n, 0.0, 5.0 * 1.0e-3);
    OM_CHECK_NEAR(s2 / (double)n, 1.0, 5.0 * 1.42e-3);
    OM_CHECK_NEAR(s3 / (double)n, 0.0, 5.0 * 3.9e-3);
    OM_CHECK_NEAR(s4 / (double)n, 3.0, 5.0 * 9.8e-3);
    /* the ziggurat's tail branch (speed build): P(|x| > r) = 2 (1 - Phi(3.4426)) = 5.76e-4, i.e. 576 +- 24 */
    OM_CHECK_NEAR((double)tail, 576.0, 5.0 * 24.0);
    for (i = 0; i < 34; i++) {
        double lo = i == 0 ? -1e9 : -4.0 + 0.25 * (double)(i - 1);
        double hi = i == 33 ? 1e9 : -4.0 + 0.25 * (double)i;
        double e = (double)n * (norm_cdf(hi) - norm_cdf(lo));
        chi2 += ((double)bins[i] - e) * ((double)bins[i] - e) / e;
    }
    /* chi-square with 33 degrees of freedom: P(chi2 > 70) ~ 2e-4. A wrong layer table or wedge
       test shifts whole bins by far more than this. */
    OM_CHECK_LE(chi2, 70.0);
}

static void test_rng_normal_pairs_uncorrelated(void)
{
    om_rng r;
    const long n = 200000;
    long i;
    double sxy = 0;
    om_rng_seed(&r, 99);
    for (i = 0; i < n; i++) {
        double x = (double)om_rng_normal(&r), y = (double)om_rng_normal(&r);
        sxy += x * y;
    }
    /* lag-1 correlation, standard error 1/sqrt(n) = 2.2e-3 */
    OM_CHECK_NEAR(sxy / (double)n, 0.0, 5.0 * 2.24e-3);
}

/* The library built for size draws normals by the polar method, the speed build by the
   ziggurat (om_rng.c); the test is built with the same optimisation flags, so __OPTIMIZE_SIZE__
   tells which one to pin. Polar: each deviate is exactly u sqrt(-2 ln s / s) of the first pair
   (u, v) of 24-bit symmetric uniforms in the unit disc, replayed here on a copy of the state.
   Ziggurat: a deviate inside its layer's rectangle (97.2 %) consumes one 32-bit draw. */
static om_real sym24(om_rng *r)
{
    return ((om_real)(int32_t)(om_rng_u32(r) >> 8) - OM_R(8388607.5)) * OM_R(1.1920928955078125e-07);
}

static void test_rng_normal_is_the_documented_method(void)
{
    om_rng r, c;
    int i, n_one = 0, bad = 0;
    om_rng_seed(&r, 7);
    for (i = 0; i < 2000; i++) {
        om_real x;
        c = r;
        x = om_rng_normal(&r);
#if defined(__OPTIMIZE_SIZE__)
        {
            om_real u, v, s;
            do {
                u = sym24(&c);
                v = sym24(&c);
                s = u * u + v * v;
            } while (!(s < OM_R(1.0)));
            bad += !(x == u * om_sqrt(OM_R(-2.0) * om_log(s) / s)) || memcmp(&c, &r, sizeof(r)) != 0;
        }
#else
        (void)sym24;
        (void)x;
        (void)om_rng_u32(&c);
        n_one += memcmp(&c, &r, sizeof(r)) == 0;
#endif
    }
    OM_CHECK(bad == 0);
#if defined(__OPTIMIZE_SIZE__)
    (void)n_one;
#else
    /* one draw with probability (1/128) sum X[i+1]/X[i] = 0.9724 (the table's rectangles):
       1944.9 +- 7.3 of 2000; a generator consuming two draws per deviate gives 0 */
    OM_CHECK_NEAR((double)n_one, 1944.9, 5.0 * 7.3);
#endif
}

int main(void)
{
    OM_RUN(test_rng_xoshiro_known_answer);
    OM_RUN(test_rng_seed_known_answer);
    OM_RUN(test_rng_same_seed_same_stream_other_seed_differs);
    OM_RUN(test_rng_uniform_range_and_moments);
    OM_RUN(test_rng_normal_moments_and_histogram);
    OM_RUN(test_rng_normal_pairs_uncorrelated);
    OM_RUN(test_rng_normal_is_the_documented_method);
    OM_TEST_END("test_rng");
}
