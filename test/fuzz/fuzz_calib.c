/* fuzz_calib.c - the three calibration solvers on arbitrary inputs: magnetometer TWOSTEP + ML
 * (om_magcal_solve), accelerometer multi-position (om_acccal_solve), gyroscope turns
 * (om_gyrocal_solve), plus the turn integrator. Degenerate clouds (all equal, planar, collinear,
 * two points), NaN/Inf/huge readings and ill-conditioned ellipsoids are where fits divide by
 * zero or take the square root of a negative; here every outcome must be one the API documents.
 *
 * Input layout: byte 0 chooses the true hard/soft iron (a diagonal gain in 0.5..2 per axis and
 * an offset up to +-100 raw units) and the accelerometer's (gain 0.9..1.1, offset +-1 m/s^2);
 * then records of 4 bytes: a selector below 0xF0 is a reading on the true ellipsoid in the
 * direction given by the next two bytes (a 256 x 256 grid of the sphere: duplicates, arcs and
 * planes are all reachable) with the fourth byte as radial noise; 0xF0..0xFF are hostile
 * (NaN, +-Inf, 0, FLT_MAX, 1e-30, the previous reading again, the opposite of it, and raw
 * float bits). The same readings, scaled to 9.81, are the accelerometer's pose means (the first
 * 40), and the first 24 give gyro turns (axis and sign from the selector, integral from the
 * direction: mislabelled turns included).
 *
 * Checks: status documented (never OM_E_ARG for valid arguments); on OM_OK the correction is
 * finite and passes om_calib_sensor_validate, and the reported residuals are finite and >= 0. */
#include <float.h>
#include <math.h>

#include "fuzz_common.h"
#include "openmotion/om_acccal.h"
#include "openmotion/om_gyrocal.h"
#include "openmotion/om_magcal.h"

#define NMAX 400

static float raw_float(const uint8_t *d)
{
    uint32_t u = (uint32_t)d[0] | (uint32_t)d[1] << 8 | (uint32_t)d[2] << 16 | (uint32_t)d[3] << 24;
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* n readings from the input (4 bytes each) on the ellipsoid raw = D u r + o */
static size_t readings(const uint8_t *d, size_t size, const float D[3], const float o[3], float r,
                       om_vec3 *out, uint8_t *sel)
{
    size_t n = 0, i;
    for (i = 0; i + 4 <= size && n < NMAX; i += 4) {
        uint8_t s = d[i];
        om_vec3 v;
        sel[n] = s;
        if (s < 0xF0u) {
            float az = (float)d[i + 1] * (6.2831853f / 256.0f), el = ((float)d[i + 2] - 127.5f) * (3.1415926f / 256.0f);
            float rr = r * (1.0f + ((float)d[i + 3] - 128.0f) * 0.0005f);
            v.x = D[0] * rr * cosf(el) * cosf(az) + o[0];
            v.y = D[1] * rr * cosf(el) * sinf(az) + o[1];
            v.z = D[2] * rr * sinf(el) + o[2];
        } else {
            switch (s & 0x0Fu) {
            case 0: v.x = NAN; v.y = 1.0f; v.z = 1.0f; break;
            case 1: v.x = INFINITY; v.y = 0.0f; v.z = 0.0f; break;
            case 2: v.x = 1.0f; v.y = -INFINITY; v.z = 1.0f; break;
            case 3: v.x = v.y = v.z = 0.0f; break;
            case 4: v.x = FLT_MAX; v.y = FLT_MAX; v.z = -FLT_MAX; break;
            case 5: v.x = v.y = v.z = 1e-30f; break;
            case 6: v = n ? out[n - 1] : (om_vec3){o[0], o[1], o[2]}; break;
            case 7:
                v = n ? out[n - 1] : (om_vec3){1.0f, 0.0f, 0.0f};
                v.x = 2.0f * o[0] - v.x; v.y = 2.0f * o[1] - v.y; v.z = 2.0f * o[2] - v.z;
                break;
            default:
                v.x = raw_float(d + i);
                v.y = (float)d[i + 2];
                v.z = (float)d[i + 3] - 128.0f;
                break;
            }
        }
        out[n++] = v;
    }
    return n;
}

static int finite_cal(const om_calib_sensor *c)
{
    int i, j;
    for (i = 0; i < 3; i++) {
        if (!isfinite(c->b[i])) return 0;
        for (j = 0; j < 3; j++)
            if (!isfinite(c->K[i][j])) return 0;
    }
    return 1;
}

static void check_ok(const om_calib_sensor *c)
{
    FUZZ_REQUIRE(finite_cal(c));
    FUZZ_REQUIRE(om_calib_sensor_validate(c) == OM_OK);
}

static int ge0(float x) { return isfinite(x) && x >= 0.0f; }

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static om_vec3 pts[NMAX], acc[NMAX];
    static uint8_t sel[NMAX];
    static om_magcal ws;
    om_gyrocal_turn turns[24];
    om_magcal_result mr;
    om_acccal_result ar;
    om_gyrocal_result gr;
    om_gyrocal_integrator it;
    om_status st;
    float D[3], o[3], Da[3], oa[3];
    size_t n, na, nt, i;
    uint8_t k;
    if (size < 1) return 0;
    k = data[0];
    for (i = 0; i < 3; i++) {
        unsigned b = (k >> (2 * i)) & 3u;
        D[i] = 0.5f + 0.5f * (float)b;              /* 0.5, 1, 1.5, 2 */
        o[i] = ((float)((k * (i + 3)) % 201) - 100.0f);
        Da[i] = 0.9f + 0.0667f * (float)b;
        oa[i] = ((float)((k * (i + 5)) % 21) - 10.0f) * 0.1f;
    }
    n = readings(data + 1, size - 1, D, o, 45.0f, pts, sel);
    na = readings(data + 1, size - 1, Da, oa, 9.81f, acc, sel);
    if (na > 40) na = 40;

    /* magnetometer: TWOSTEP then ML */
    st = om_magcal_solve(&ws, NULL, pts, n, &mr);
    FUZZ_REQUIRE(st == OM_OK || st == OM_E_NODATA || st == OM_E_DEGENERATE || st == OM_E_NUMERIC);
    if (st == OM_OK) {
        check_ok(&mr.cal);
        FUZZ_REQUIRE(ge0(mr.field) && mr.field > 0.0f && ge0(mr.residual_rms) && ge0(mr.residual_twostep));
        FUZZ_REQUIRE(mr.n_used + mr.n_rejected == n);
        {
            float rms, mean;
            om_status s2 = om_magcal_residual(&mr.cal, pts, n, mr.field, &rms, &mean);
            FUZZ_REQUIRE(s2 == OM_OK && ge0(rms) && ge0(mean));
        }
    }

    /* accelerometer: pose means */
    st = om_acccal_solve(NULL, acc, na, &ar);
    FUZZ_REQUIRE(st == OM_OK || st == OM_E_NODATA || st == OM_E_DEGENERATE || st == OM_E_NUMERIC);
    if (st == OM_OK) {
        check_ok(&ar.cal);
        FUZZ_REQUIRE(ge0(ar.residual_rms_m_s2) && ge0(ar.residual_max_m_s2));
    }

    /* gyroscope: turns, axis and sign from the selector, integral from the reading direction
       (scaled to one full turn), duration from the noise byte */
    nt = n < 24 ? n : 24;
    for (i = 0; i < nt; i++) {
        int ax = (int)(sel[i] % 3u), sg = (sel[i] & 8u) ? -1 : 1;
        float nn = sqrtf(pts[i].x * pts[i].x + pts[i].y * pts[i].y + pts[i].z * pts[i].z);
        float sc = (nn > 0.0f && isfinite(nn)) ? 0.05f / nn : 1.0f;
        turns[i].integral_rad.x = pts[i].x * sc;
        turns[i].integral_rad.y = pts[i].y * sc;
        turns[i].integral_rad.z = pts[i].z * sc;
        if (sel[i] < 0xF0u && !(sel[i] & 0x40u)) {
            /* a labelled turn: a full turn about its axis through the gains D, plus a
               misalignment-sized part from the reading; selectors with bit 6 set give
               mislabelled turns (the reading's direction only) */
            float *c = ax == 0 ? &turns[i].integral_rad.x : (ax == 1 ? &turns[i].integral_rad.y : &turns[i].integral_rad.z);
            *c += (float)sg * 6.2831853f * D[ax];
        }
        turns[i].duration_s = 1.0f + (float)(sel[i] & 7u);
        turns[i].axis = ax;
        turns[i].sign = sg;
    }
    st = om_gyrocal_solve(turns, nt, (om_vec3){0.001f, -0.002f, 0.0005f}, 6.2831853f, &gr);
    FUZZ_REQUIRE(st == OM_OK || st == OM_E_NODATA || st == OM_E_DEGENERATE || st == OM_E_NUMERIC);
    if (st == OM_OK) {
        check_ok(&gr.cal);
        FUZZ_REQUIRE(ge0(gr.residual_rad));
    }

    /* the turn integrator: finite in, finite out; the rest refused */
    om_gyrocal_integrator_reset(&it);
    for (i = 0; i < n; i++) {
        float dur;
        om_vec3 v;
        st = om_gyrocal_integrator_add(&it, pts[i], 0.001f * (float)(sel[i] & 15u));
        FUZZ_REQUIRE(st == OM_OK || st == OM_E_INPUT);
        v = om_gyrocal_integrator_get(&it, &dur);
        (void)v;
        FUZZ_REQUIRE(isfinite(dur) && dur >= 0.0f);
    }
    return 0;
}
