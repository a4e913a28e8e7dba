/* fuzz_filters.c - every estimator fed the same arbitrary sample stream: the brief's "a filter
 * fed NaN, zero vectors or a bad time step rejects that sample and keeps a valid state",
 * checked on inputs no hand-written test thought of.
 *
 * The input bytes are a sequence of samples. Per sample: one byte of OM_HAS_* bits, one byte
 * of time step, then one selector byte per vector component (gyro, acc, mag). A selector
 * below 0xF0 is a plausible value (a reading near rest plus an offset of up to +-6 rad/s,
 * +-24 m/s^2, +-120 uT); 0xF0..0xFF are the hostile ones: NaN, +-Inf, 0, -0, +-1e30, FLT_MAX,
 * the smallest subnormal, 1e-30, and raw float bits taken from the next four input bytes.
 * Time steps: 0, backwards, beyond max_dt, a 2^32 wrap, or 0.1..25 ms.
 *
 * After every update of every filter (CGO, CGO-Q31 on the same sample in fixed point, MEKF,
 * USQUE, PF with 16 particles, REQUEST) and of the on-line magnetometer calibration:
 * - the status is one the API documents for a valid call (never OM_E_ARG);
 * - the attitude is finite and unit to 1e-3, the gyro bias finite;
 * - a refused sample (OM_E_INPUT) or an aborted step (OM_E_NUMERIC) leaves attitude and bias
 *   bit for bit as they were.
 * Any violation aborts (libFuzzer keeps the input). */
#include <float.h>
#include <math.h>

#include "fuzz_common.h"
#include "openmotion/om_cgo.h"
#include "openmotion/om_cgo_q31.h"
#include "openmotion/om_maglag.h"
#include "openmotion/om_magonline.h"
#include "openmotion/om_mekf.h"
#include "openmotion/om_pf.h"
#include "openmotion/om_request.h"
#include "openmotion/om_usque.h"

#define PF_N 16u

typedef struct {
    const uint8_t *d;
    size_t n, i;
} reader;

static int take(reader *r, uint8_t *b)
{
    if (r->i >= r->n) return 0;
    *b = r->d[r->i++];
    return 1;
}

/* one component: `rest` is its value at rest, `step` the offset per selector unit */
static int value(reader *r, float rest, float step, om_real *res)
{
    uint8_t b;
    float v, *out = &v;
    if (!take(r, &b)) return 0;
    if (b < 0xF0u) {
        *res = (om_real)(rest + step * (float)((int)b - 120));
        return 1;
    }
    switch (b & 0x0Fu) {
    case 0: *out = NAN; break;
    case 1: *out = INFINITY; break;
    case 2: *out = -INFINITY; break;
    case 3: *out = 0.0f; break;
    case 4: *out = -0.0f; break;
    case 5: *out = 1e30f; break;
    case 6: *out = -1e30f; break;
    case 7: *out = FLT_MAX; break;
    case 8: *out = 1e-45f; break; /* smallest subnormal */
    case 9: *out = 1e-30f; break;
    default: {                    /* raw bits: any float, signalling NaNs included */
        uint8_t by[4] = {0, 0, 0, 0};
        uint32_t u;
        (void)(take(r, &by[0]) && take(r, &by[1]) && take(r, &by[2]) && take(r, &by[3]));
        u = (uint32_t)by[0] | (uint32_t)by[1] << 8 | (uint32_t)by[2] << 16 | (uint32_t)by[3] << 24;
        memcpy(out, &u, sizeof *out);
        break;
    }
    }
    *res = (om_real)v; /* the double build gets the float values: the hostile ones are the same */
    return 1;
}

static int vec(reader *r, const float rest[3], float step, om_vec3 *v)
{
    return value(r, rest[0], step, &v->x) && value(r, rest[1], step, &v->y) && value(r, rest[2], step, &v->z);
}

static int next_sample(reader *r, om_imu_sample *s)
{
    static const float g_rest[3] = {0.01f, -0.02f, 0.005f}, a_rest[3] = {0.0f, 0.0f, 9.81f},
                       m_rest[3] = {20.0f, 0.0f, -42.0f};
    uint8_t has, dt;
    if (!take(r, &has) || !take(r, &dt)) return 0;
    s->has = (uint8_t)(has & 7u);
    switch (dt) {
    case 0: break;                                 /* same timestamp */
    case 1: s->t_us -= 1000u; break;               /* backwards */
    case 2: s->t_us += 2000000u; break;            /* beyond every max_dt */
    case 3: s->t_us += 0xFFFFFFF0u; break;         /* modular wrap (16 us back) */
    default: s->t_us += (uint32_t)dt * 100u; break; /* 0.4 .. 25.5 ms */
    }
    return vec(r, g_rest, 0.05f, &s->gyro_rad_s) && vec(r, a_rest, 0.2f, &s->acc_m_s2) &&
           vec(r, m_rest, 1.0f, &s->mag_ut);
}

static int status_ok(om_status st)
{
    return st == OM_OK || st == OM_PARTIAL || st == OM_E_INPUT || st == OM_E_NODATA || st == OM_E_NUMERIC;
}

static void check_state(om_quat q, om_vec3 b)
{
    double n2 = (double)(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    FUZZ_REQUIRE(isfinite(n2) && fabs(n2 - 1.0) < 1e-3);
    FUZZ_REQUIRE(isfinite(b.x) && isfinite(b.y) && isfinite(b.z));
}

/* refused or aborted: nothing of the estimate may have moved */
static void check_kept(om_status st, om_quat q0, om_vec3 b0, om_quat q1, om_vec3 b1)
{
    if (st == OM_E_INPUT || st == OM_E_NUMERIC) {
        FUZZ_REQUIRE(memcmp(&q0, &q1, sizeof q0) == 0 && memcmp(&b0, &b1, sizeof b0) == 0);
    }
}

#define STEP(NAME, F, S)                                                  \
    do {                                                                  \
        om_quat q0_ = NAME##_get_quat(F), q1_;                            \
        om_vec3 b0_ = NAME##_get_bias(F), b1_;                            \
        om_status st_ = NAME##_update(F, S);                              \
        FUZZ_REQUIRE(status_ok(st_));                                     \
        q1_ = NAME##_get_quat(F);                                         \
        b1_ = NAME##_get_bias(F);                                         \
        check_state(q1_, b1_);                                            \
        check_kept(st_, q0_, b0_, q1_, b1_);                              \
    } while (0)

/* the float sample in the fixed-point filter's formats, saturated (what om_calib_q31_apply
   does with counts); non-finite values become the saturation limit or 0, as a decoder would */
static int32_t to_q(om_real v, float scale)
{
    float x = (float)v * scale;
    if (!(x == x)) return 0;
    if (x >= 2147483520.0f) return INT32_MAX;
    if (x <= -2147483648.0f) return INT32_MIN;
    return (int32_t)x;
}

static void fixed_step(om_cgo_q31 *f, const om_imu_sample *s)
{
    om_imu_sample_q31 q;
    om_quat_q30 a, b;
    om_status st;
    int64_t n2;
    q.t_us = s->t_us;
    q.has = s->has;
    q.gyro_q24[0] = to_q(s->gyro_rad_s.x, 16777216.0f);
    q.gyro_q24[1] = to_q(s->gyro_rad_s.y, 16777216.0f);
    q.gyro_q24[2] = to_q(s->gyro_rad_s.z, 16777216.0f);
    q.acc_q16[0] = to_q(s->acc_m_s2.x, 65536.0f);
    q.acc_q16[1] = to_q(s->acc_m_s2.y, 65536.0f);
    q.acc_q16[2] = to_q(s->acc_m_s2.z, 65536.0f);
    q.mag_q16[0] = to_q(s->mag_ut.x, 65536.0f);
    q.mag_q16[1] = to_q(s->mag_ut.y, 65536.0f);
    q.mag_q16[2] = to_q(s->mag_ut.z, 65536.0f);
    om_cgo_q31_get_quat(f, &a);
    st = om_cgo_q31_update(f, &q);
    FUZZ_REQUIRE(status_ok(st));
    om_cgo_q31_get_quat(f, &b);
    /* |q|^2 in Q60: unit within 1e-3 */
    n2 = (int64_t)b.w * b.w + (int64_t)b.x * b.x + (int64_t)b.y * b.y + (int64_t)b.z * b.z;
    FUZZ_REQUIRE(n2 > (int64_t)(0.999 * 1152921504606846976.0) && n2 < (int64_t)(1.001 * 1152921504606846976.0));
    if (st == OM_E_INPUT) {
        FUZZ_REQUIRE(memcmp(&a, &b, sizeof a) == 0);
    }
}

static void magonline_step(om_magonline *m, const om_imu_sample *s)
{
    om_calib_sensor cal;
    om_status st;
    int i, j;
    if (!(s->has & OM_HAS_MAG)) return;
    st = om_magonline_update(m, s->mag_ut);
    FUZZ_REQUIRE(st != OM_E_ARG);
    if (om_magonline_get(m, &cal) == OM_OK) {
        for (i = 0; i < 3; i++) {
            FUZZ_REQUIRE(isfinite(cal.b[i]));
            for (j = 0; j < 3; j++) FUZZ_REQUIRE(isfinite(cal.K[i][j]));
        }
    }
}

/* the magnetometer-latency stage: the estimate stays finite and bounded, a finite reading
   stays finite, any other is passed on bit for bit (the filter behind it refuses it) */
static void maglag_step(om_maglag *l, const om_imu_sample *s, om_imu_sample *out)
{
    *out = *s;
    FUZZ_REQUIRE(om_maglag_update(l, out) == OM_OK);
    FUZZ_REQUIRE(isfinite(om_maglag_get(l)) && fabs((double)om_maglag_get(l)) <= (double)l->cfg.max_lag_s);
    FUZZ_REQUIRE(isfinite(l->sez) && isfinite(l->szz) && isfinite(l->see));
    if (s->has & OM_HAS_MAG) {
        if (isfinite(s->mag_ut.x) && isfinite(s->mag_ut.y) && isfinite(s->mag_ut.z)) {
            FUZZ_REQUIRE(isfinite(out->mag_ut.x) && isfinite(out->mag_ut.y) && isfinite(out->mag_ut.z));
        } else {
            FUZZ_REQUIRE(memcmp(&s->mag_ut, &out->mag_ut, sizeof s->mag_ut) == 0);
        }
    }
    FUZZ_REQUIRE(memcmp(&s->gyro_rad_s, &out->gyro_rad_s, sizeof s->gyro_rad_s) == 0);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const om_cgo_config cgo_cfg = OM_CGO_CONFIG_DEFAULT;
    static const om_cgo_q31_config cgoq_cfg = OM_CGO_Q31_CONFIG_DEFAULT;
    static const om_mekf_config mekf_cfg = OM_MEKF_CONFIG_DEFAULT;
    static const om_usque_config usque_cfg = OM_USQUE_CONFIG_DEFAULT;
    static const om_pf_config pf_cfg = OM_PF_CONFIG_DEFAULT;
    static const om_request_config request_cfg = OM_REQUEST_CONFIG_DEFAULT;
    static const om_magonline_config mo_cfg = OM_MAGONLINE_CONFIG_DEFAULT;
    static om_cgo cgo;
    static om_cgo_q31 cgoq;
    static om_mekf mekf;
    static om_usque usque;
    static om_pf pf;
    static om_pf_particle part[PF_N];
    static om_request request;
    static om_magonline mo;
    static const om_maglag_config ml_cfg = OM_MAGLAG_CONFIG_DEFAULT;
    static om_maglag ml;
    static om_mekf mekf_ml;
    reader r = {data, size, 0};
    om_imu_sample s, c;

    FUZZ_REQUIRE(om_cgo_init(&cgo, &cgo_cfg) == OM_OK);
    FUZZ_REQUIRE(om_cgo_q31_init(&cgoq, &cgoq_cfg) == OM_OK);
    FUZZ_REQUIRE(om_mekf_init(&mekf, &mekf_cfg) == OM_OK);
    FUZZ_REQUIRE(om_usque_init(&usque, &usque_cfg) == OM_OK);
    FUZZ_REQUIRE(om_pf_init(&pf, &pf_cfg, part, PF_N) == OM_OK);
    FUZZ_REQUIRE(om_request_init(&request, &request_cfg) == OM_OK);
    FUZZ_REQUIRE(om_magonline_init(&mo, &mo_cfg) == OM_OK);
    FUZZ_REQUIRE(om_maglag_init(&ml, &ml_cfg) == OM_OK);
    FUZZ_REQUIRE(om_mekf_init(&mekf_ml, &mekf_cfg) == OM_OK);
    memset(&s, 0, sizeof s);
    s.t_us = 1000000u;
    while (next_sample(&r, &s)) {
        STEP(om_cgo, &cgo, &s);
        STEP(om_mekf, &mekf, &s);
        STEP(om_usque, &usque, &s);
        STEP(om_pf, &pf, &s);
        STEP(om_request, &request, &s);
        fixed_step(&cgoq, &s);
        magonline_step(&mo, &s);
        maglag_step(&ml, &s, &c); /* the CLI's pipeline: latency stage, then a filter */
        STEP(om_mekf, &mekf_ml, &c);
    }
    return 0;
}
