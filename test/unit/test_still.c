/* test_still.c - om_still: the filters' rest test on short means (noise tolerance, spikes, the
 * drift test, accelerometer steadiness) and the block learning one block late, driven here as
 * a filter drives it: the bias is learned with om_still_gain's running mean. 100 Hz. */
#include "openmotion/om_still.h"
#include "openmotion/om_math.h"
#include "om_test.h"

#define DT OM_R(0.01)
#define REST_GYRO OM_R(0.06)
#define REST_ACC OM_R(0.5)
#define REST_TIME OM_R(0.5)
#define TAU OM_R(2.0)

static unsigned long long s_lcg = 7;
static double nrand(void) { return om_test_gauss(&s_lcg); }

/* a filter's use: test, and learn a handed block into *b (running mean, then EMA) */
typedef struct {
    om_still st;
    om_vec3 b;
    int rest_steps, learned_blocks;
} user_t;

static void user_start(user_t *u, om_vec3 g0)
{
    om_still_start(&u->st, &g0);
    u->b = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    u->rest_steps = u->learned_blocks = 0;
}

static void user_step(user_t *u, om_vec3 g, om_vec3 da)
{
    om_real sum[3], t = OM_R(0.0);
    int r;
    om_still_acc(&u->st, da, DT, REST_ACC);
    r = om_still_gyro(&u->st, &g, &u->b, DT, DT / (OM_STILL_LP_S + DT), REST_GYRO, REST_TIME, sum, &t);
    u->rest_steps += r != 0;
    if (r == 2) {
        om_real k = om_still_gain(&u->st, t, TAU);
        u->b = om_v3(u->b.x + k * (sum[0] - t * u->b.x), u->b.y + k * (sum[1] - t * u->b.y),
                     u->b.z + k * (sum[2] - t * u->b.z));
        u->learned_blocks++;
    }
}

static om_vec3 noisy(om_vec3 v, double sd)
{
    return om_v3(v.x + (om_real)(sd * nrand()), v.y + (om_real)(sd * nrand()), v.z + (om_real)(sd * nrand()));
}

/* A bias near the threshold (0.052 rad/s) through 0.01 rad/s and 0.2 m/s^2 of noise per reading
 * (the simulator's `strong` preset): single readings break a single-reading test every few
 * samples, the 0.1 s means do not. 3 s of rest learn the bias to the noise of its mean. */
static void test_still_learns_a_bias_through_noise(void)
{
    const om_vec3 bias = om_v3(OM_R(0.03), OM_R(-0.04), OM_R(0.012));
    const om_vec3 zero = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    user_t u;
    int k;
    user_start(&u, noisy(bias, 0.01));
    for (k = 0; k < 300; k++) {
        user_step(&u, noisy(bias, 0.01), noisy(zero, 0.2));
    }
    printf("  3 s noisy rest: %d of 300 samples at rest, %d blocks learned, bias %.2g rad/s off\n", u.rest_steps,
           u.learned_blocks, (double)om_v3_norm(om_v3_sub(u.b, bias)));
    OM_CHECK(u.rest_steps >= 240); /* all but the first rest_time (0.5 s) */
    OM_CHECK(u.learned_blocks >= 20); /* 2.5 s in blocks of 0.1 s (11 readings: 10 x 0.01f < 0.1f), less one */
    OM_CHECK_LE((double)om_v3_norm(om_v3_sub(u.b, bias)), 2e-3);
}

/* One reading beyond twice the threshold (a knock) ends the rest at once, and the block
 * being filled and the one before it, held back, are dropped with it; the rest then begins
 * again (the knock moved the 0.1 s mean by 0.02 rad/s only) and learns nothing for rest_time. */
static void test_still_spike_ends_the_rest_and_drops_the_held_blocks(void)
{
    const om_vec3 bias = om_v3(OM_R(0.01), OM_R(0.0), OM_R(0.0)), zero = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    user_t u;
    om_vec3 before;
    int k, learned;
    user_start(&u, bias);
    for (k = 0; k < 150; k++) {
        user_step(&u, bias, zero);
    }
    OM_CHECK(u.st.rest_s > OM_R(1.0));
    learned = u.learned_blocks;
    before = u.b;
    /* the spike reads a rate of 0.2 rad/s: then the rest would begin again */
    user_step(&u, om_v3(OM_R(0.21), OM_R(0.0), OM_R(0.0)), zero);
    OM_CHECK(u.st.rest_s == OM_R(0.0));
    OM_CHECK(u.st.blk_t == OM_R(0.0) && u.st.prev_t == OM_R(0.0));
    OM_CHECK(u.learned_blocks == learned);
    OM_CHECK(u.b.x == before.x && u.b.y == before.y && u.b.z == before.z);
    for (k = 0; k < 50; k++) {
        user_step(&u, bias, zero);
    }
    OM_CHECK(u.st.rest_s > OM_R(0.45) && u.learned_blocks == learned);
}

/* A slow turn whose rate ramps up through the threshold from zero (0.1 rad/s^2): every 0.1 s
 * mean is below rest_gyro for 0.6 s, and the size of the rate cannot tell it from a bias; the
 * drift test (the mean moves by more than OM_STILL_DRIFT from its value 0.2 s into the rest)
 * ends the "rest" before anything of it is learned. */
static void test_still_drift_test_refuses_a_slow_turn(void)
{
    const om_vec3 zero = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    user_t u;
    int k;
    user_start(&u, zero);
    for (k = 0; k < 300; k++) {
        om_real w = OM_R(0.1) * (om_real)k * DT;
        user_step(&u, om_v3(OM_R(0.0), OM_R(0.0), w), zero);
    }
    printf("  ramp 0.1 rad/s^2: %d samples at rest, %d blocks learned\n", u.rest_steps, u.learned_blocks);
    OM_CHECK(u.learned_blocks == 0);
    OM_CHECK(u.b.z == OM_R(0.0));
}

/* The accelerometer part is steadiness: a deviation from the filter's low-pass that is large
 * but constant (a low-pass still settling after a motion) is a rest; a jump of more than twice
 * rest_acc ends it at once, a drift of more than rest_acc from the value 0.2 s into the rest
 * ends it as it gets there. */
static void test_still_accelerometer_steadiness(void)
{
    const om_vec3 zero = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    user_t u;
    int k;
    user_start(&u, zero);
    for (k = 0; k < 200; k++) {
        user_step(&u, zero, om_v3(OM_R(1.5), OM_R(0.0), OM_R(0.0))); /* 3 times rest_acc, steady */
    }
    OM_CHECK(u.rest_steps >= 140);
    user_step(&u, zero, om_v3(OM_R(-0.5), OM_R(0.0), OM_R(0.0))); /* a jump of 2 m/s^2 */
    OM_CHECK(u.st.rest_s == OM_R(0.0) && u.st.acc_still == 0u);
    for (k = 0; k < 100; k++) {
        user_step(&u, zero, om_v3(OM_R(-0.5), OM_R(0.0), OM_R(0.0)));
    }
    OM_CHECK(u.st.rest_s > OM_R(0.5)); /* steady again: a rest */
    for (k = 0; k < 100; k++) { /* a drift of 1 m/s^2 per s: more than rest_acc after ~0.6 s */
        user_step(&u, zero, om_v3(OM_R(-0.5) + OM_R(1.0) * (om_real)k * DT, OM_R(0.0), OM_R(0.0)));
    }
    OM_CHECK(u.st.rest_s < OM_R(0.5));
}

/* The gain is the running mean's until tau seconds are learned, the exponential average's
 * after: 1/t for the first block, 1/(2t) for the second, ..., 1/(tau + t) from then on. */
static void test_still_gain_running_mean_then_ema(void)
{
    om_still st;
    const om_vec3 zero = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    om_still_start(&st, &zero);
    OM_CHECK_NEAR((double)om_still_gain(&st, OM_R(0.1), OM_R(0.3)), 10.0, 1e-4);
    OM_CHECK_NEAR((double)om_still_gain(&st, OM_R(0.1), OM_R(0.3)), 5.0, 1e-4);
    OM_CHECK_NEAR((double)om_still_gain(&st, OM_R(0.1), OM_R(0.3)), 1.0 / 0.3, 1e-4);
    OM_CHECK_NEAR((double)om_still_gain(&st, OM_R(0.1), OM_R(0.3)), 2.5, 1e-4);
    OM_CHECK_NEAR((double)om_still_gain(&st, OM_R(0.1), OM_R(0.3)), 2.5, 1e-4);
}

int main(void)
{
    OM_RUN(test_still_learns_a_bias_through_noise);
    OM_RUN(test_still_spike_ends_the_rest_and_drops_the_held_blocks);
    OM_RUN(test_still_drift_test_refuses_a_slow_turn);
    OM_RUN(test_still_accelerometer_steadiness);
    OM_RUN(test_still_gain_running_mean_then_ema);
    OM_TEST_END("test_still");
}
