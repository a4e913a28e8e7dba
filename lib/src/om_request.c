/* om_request.c - REQUEST (Bar-Itzhack 1996): the recursive profile matrix B, solved by the
 * QUEST core of om_quest.c (notation there: B, S, z, K of the paper's eqs. 13-15).
 *
 * Propagation: with q_new = q_old (x) dq (body rotation over dt) every earlier observation
 * seen in the new sensor frame is R(dq)^T b, so B <- R(dq)^T B. Because K is linear in B,
 * this is exactly the REQUEST step K <- Phi K Phi^T with Phi = [dq]_R (right-multiplication
 * matrix); keeping the 3x3 B instead of the 4x4 K costs 27 multiplications instead of 128.
 * (test_request checks the equivalence numerically.)
 */
#include "openmotion/om_request.h"

#include "openmotion/om_math.h"

#include <stddef.h>

/* ---- helpers ---------------------------------------------------------------------------- */

/* Size: HOT_INLINE helpers are one out-of-line copy at -Os (OM_SIZE_NOINLINE) and always
 * inlined at -O2, where GCC would otherwise keep some out of line, with call overhead on the
 * hot path. */
#if !defined(__OPTIMIZE_SIZE__) && (defined(__GNUC__) || defined(__clang__))
#define HOT_INLINE inline __attribute__((always_inline))
#else
#define HOT_INLINE OM_SIZE_NOINLINE
#endif

#if !defined(__OPTIMIZE_SIZE__)
/* y = M v for the 3x3 matrix at m with row stride si and column stride sj (si = 3, sj = 1:
 * M v of a row-major matrix; si = 1, sj = 3: M^T v). -O2 only: -Os takes the row forms
 * (the same operations in the same order), smaller than a second copy of om_quest.c's. */
static HOT_INLINE om_vec3 mat_vec(const om_real *m, int si, int sj, om_vec3 v)
{
    return om_v3(m[0] * v.x + m[sj] * v.y + m[2 * sj] * v.z,
                 m[si] * v.x + m[si + sj] * v.y + m[si + 2 * sj] * v.z,
                 m[2 * si] * v.x + m[2 * si + sj] * v.y + m[2 * si + 2 * sj] * v.z);
}
#endif

/* q / |q| for a q known to be finite and far from zero (callers check or construct it so) */
static HOT_INLINE om_quat unit_q(om_quat q)
{
    om_real n = OM_R(1.0) / om_sqrt(om_quat_dot(q, q));
    return om_q(q.w * n, q.x * n, q.y * n, q.z * n);
}

/* |v| when |v|^2 is finite and above min2, else 0 (a NaN/Inf component, or overflow, makes
 * the square non-finite) */
static HOT_INLINE om_real norm_above(om_vec3 v, om_real min2)
{
    om_real n2 = om_v3_dot(v, v);
    return om_isfinite(n2) && n2 > min2 ? om_sqrt(n2) : OM_R(0.0);
}

/* ---- REQUEST filter -------------------------------------------------------------------- */

/* rotation matrix of a quaternion already unit to rounding (no renormalisation) */
static om_mat3 mat_of_unit(om_quat q)
{
    om_mat3 r;
    om_real xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
    om_real xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
    om_real wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
    r.m[0][0] = OM_R(1.0) - OM_R(2.0) * (yy + zz);
    r.m[0][1] = OM_R(2.0) * (xy - wz);
    r.m[0][2] = OM_R(2.0) * (xz + wy);
    r.m[1][0] = OM_R(2.0) * (xy + wz);
    r.m[1][1] = OM_R(1.0) - OM_R(2.0) * (xx + zz);
    r.m[1][2] = OM_R(2.0) * (yz - wx);
    r.m[2][0] = OM_R(2.0) * (xz - wy);
    r.m[2][1] = OM_R(2.0) * (yz + wx);
    r.m[2][2] = OM_R(1.0) - OM_R(2.0) * (xx + yy);
    return r;
}

/* Size: the small vector helpers below are one out-of-line copy each in a -Os build
 * (OM_SIZE_NOINLINE); -O2 inlines them. */

/* om_clamp, one copy */
static OM_SIZE_NOINLINE om_real clamp(om_real a, om_real lo, om_real hi) { return om_clamp(a, lo, hi); }

/* y + a x */
static om_vec3 axpy(om_vec3 y, om_real a, om_vec3 x)
{
    return om_v3(y.x + a * x.x, y.y + a * x.y, y.z + a * x.z);
}

/* x levelled against the unit vertical d: x - (x.d) d, and *xd = x.d */
static om_vec3 level(om_vec3 x, om_vec3 d, om_real *xd)
{
    *xd = om_v3_dot(x, d);
    return axpy(x, -*xd, d);
}

/* row i of a matrix (rows of the attitude matrix: the earth axes in the sensor frame) */
static om_vec3 row(const om_mat3 *m, int i)
{
    return om_v3(m->m[i][0], m->m[i][1], m->m[i][2]);
}

/* R v and R^T v */
static om_vec3 mat_v(const om_mat3 *m, om_vec3 v)
{
#if defined(__OPTIMIZE_SIZE__)
    return om_v3(om_v3_dot(row(m, 0), v), om_v3_dot(row(m, 1), v), om_v3_dot(row(m, 2), v));
#else
    return mat_vec(&m->m[0][0], 3, 1, v);
#endif
}

static om_vec3 mat_tvec(const om_mat3 *m, om_vec3 v)
{
#if defined(__OPTIMIZE_SIZE__)
    return axpy(axpy(om_v3_scale(row(m, 0), v.x), v.y, row(m, 1)), v.z, row(m, 2));
#else
    return mat_vec(&m->m[0][0], 1, 3, v);
#endif
}

/* Ranges of the om_real members, one byte each: the member's offset and a code: bit 0 the
 * lower bound 0 is exclusive (> 0, else >= 0), bits 1-2 the upper bound: none (+Inf passes),
 * <= 1, <= 10, < 1e4. NaN fails every test. */
#define CFG_R(member, code) {(uint8_t)offsetof(om_request_config, member), (uint8_t)(code)}
static const uint8_t cfg_ranges[][2] = {
    CFG_R(memory_s, 1 | 6),      CFG_R(weight_acc, 1 | 2),   CFG_R(weight_mag, 1 | 2),
    CFG_R(init_s, 0),            CFG_R(acc_lp_tau_s, 0),     CFG_R(acc_gate_m_s2, 1),
    CFG_R(mag_gate_rel, 1),      CFG_R(mag_dip_gate_rad, 1), CFG_R(field_tau_s, 1),
    CFG_R(rest_gyro_rad_s, 1),   CFG_R(rest_acc_m_s2, 1),    CFG_R(rest_time_s, 0),
    CFG_R(bias_tau_s, 1),        CFG_R(max_bias_rad_s, 0),   CFG_R(max_dt_s, 1 | 4),
    CFG_R(solve_fraction, 0 | 2), CFG_R(field_relearn_s, 0),  CFG_R(heading_min_ut, 0),
};

static int config_ok(const om_request_config *c)
{
    unsigned k;
    if ((unsigned)c->frame > 1u || (unsigned)c->use_mag > 1u || (unsigned)c->estimate_bias > 1u ||
        c->newton_max_iter < 1 || c->newton_max_iter > 100) {
        return 0;
    }
    for (k = 0; k < OM_COUNTOF(cfg_ranges); k++) {
        om_real v = *(const om_real *)(const void *)((const char *)c + cfg_ranges[k][0]);
        unsigned code = cfg_ranges[k][1], hi = code >> 1;
        if (!((code & 1u) ? v > OM_R(0.0) : v >= OM_R(0.0)) ||
            (hi != 0u && !(hi == 3u ? v < OM_R(1e4) : v <= (hi == 1u ? OM_R(1.0) : OM_R(10.0))))) {
            return 0;
        }
    }
    return 1;
}

void om_request_reset(om_request *f)
{
    if (f == NULL) {
        return;
    }
    /* every member after cfg zero (B, m, bias, counters, flags, timing) except the few set below */
    om_memset(&f->b, 0, sizeof(*f) - offsetof(om_request, b));
    f->q.w = OM_R(1.0);
    f->lam_ub = OM_R(1.0);
    f->acc_e.z = -OM_GRAVITY_M_S2;
    f->axis = -1;
    f->dus = 0xffffffffu; /* no period yet (never a valid one: dt <= max_dt_s) */
}

om_status om_request_init(om_request *f, const om_request_config *cfg)
{
    if (f == NULL || cfg == NULL || !config_ok(cfg)) {
        return OM_E_ARG;
    }
    f->cfg = *cfg;
    om_request_reset(f);
    return OM_OK;
}

static void count(uint32_t *c)
{
    if (*c != 0xffffffffu) {
        (*c)++;
    }
}

/* B <- k R(dq)^T B in place, column by column: column j of B is a sum of sensor vectors
 * (each paired with earth axis j), and each is seen in the new sensor frame as R(dq)^T b */
static OM_NOINLINE void rotate_scale_b(om_mat3 *b, om_quat dq, om_real k)
{
    om_mat3 rd = mat_of_unit(dq); /* |dq| = 1 to rounding by construction */
    int j;
    for (j = 0; j < 3; j++) {
#if defined(__OPTIMIZE_SIZE__)
        om_real x = b->m[0][j], y = b->m[1][j], z = b->m[2][j];
        int i;
        for (i = 0; i < 3; i++) {
            b->m[i][j] = k * (rd.m[0][i] * x + rd.m[1][i] * y + rd.m[2][i] * z);
        }
#else
        om_vec3 c = mat_tvec(&rd, om_v3(b->m[0][j], b->m[1][j], b->m[2][j]));
        b->m[0][j] = k * c.x;
        b->m[1][j] = k * c.y;
        b->m[2][j] = k * c.z;
#endif
    }
}

/* B of the attitude f->q alone: the three earth axes observed exactly, weight 1 in total.
 * b_i = the earth axis e_i seen in the sensor frame = R^T e_i, r_i = e_i, a_i = 1/3:
 * B = R^T / 3, i.e. B = I rotated and scaled as a propagation step does (rotate_scale_b;
 * the products with the zeros of I are exact, so this is R^T / 3 to the last bit) */
static void seed_b(om_request *f)
{
    om_memset(&f->b, 0, sizeof(f->b));
    f->b.m[0][0] = f->b.m[1][1] = f->b.m[2][2] = OM_R(1.0);
    rotate_scale_b(&f->b, f->q, OM_R(1.0) / OM_R(3.0));
    f->m = OM_R(1.0);
    f->lam_ub = OM_R(1.0);
    f->since = OM_R(0.0);
    f->run_s = OM_R(0.0);
    f->initialised = 1u;
}

om_status om_request_set_quat(om_request *f, om_quat q)
{
    /* |q| > 0.5; any NaN/Inf component makes |q|^2 non-finite */
    om_real n2 = om_quat_dot(q, q);
    if (f == NULL || !(n2 > OM_R(0.25)) || !om_isfinite(n2)) {
        return OM_E_ARG;
    }
    f->q = om_quat_to_ned(unit_q(q), f->cfg.frame);
    seed_b(f);
    /* the gravity low-pass was referred to the old attitude (at init it is still reset's) */
    f->acc_e = om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2);
    f->head_seen = 1u; /* the caller's heading */
    return OM_OK;
}

/* the sample-period-dependent coefficients, recomputed only when the period changes */
static void period_coefficients(om_request *f, uint32_t dus, om_real dt)
{
    const om_request_config *c = &f->cfg;
    f->dus = dus;
    /* rho = exp(-dt/tau) to first order; new observations enter with weight dt/tau so that
     * the memory is tau seconds whatever the sample rate */
    f->k_rho = c->memory_s / (c->memory_s + dt);
    f->k_new = dt / c->memory_s;
    f->k_rest = dt / (OM_STILL_LP_S + dt);
}

/* Solve K(B) (QUEST) and take the result as the estimate. Newton starts at the tracked
 * upper bound of the largest eigenvalue (see lam_ub in om_request_update), from where it
 * descends monotonically onto the largest root, in 1-2 iterations. */
#if defined(__OPTIMIZE_SIZE__)
#define SOLVE_NOINLINE /* -Os: inlined into its one caller, 26 bytes fewer */
#else
#define SOLVE_NOINLINE OM_NOINLINE
#endif
static SOLVE_NOINLINE int solve(om_request *f, uint32_t *flags)
{
    int rc = om_quest_solve_b(&f->b, f->lam_ub, f->cfg.newton_max_iter, &f->q, &f->lam_ub, &f->axis, &f->terms);
    if (rc < 0) {
        /* degenerate K (cannot happen with the hold observations): keep the propagated
         * estimate and try again at the next sample */
        return -1;
    }
    if ((rc & 1) != 0) {
        *flags |= OM_REQUEST_FALLBACK;
        count(&f->stats.fallbacks);
    }
    if ((rc & 2) != 0) {
        count(&f->stats.rotations);
    }
    f->since = OM_R(0.0);
    return 0;
}

/* the gyro step dq = exp(rv / 2): om_quat_from_rotvec at -O2 (series below 0.1 rad, no sin/cos
 * on the hot path). -Os: sin/cos at every angle (libm, outside the library's flash), the
 * same function to float rounding (the series' omitted terms are < 3e-11), 110 bytes fewer,
 * slower by a sinf and a cosf per sample. rv is finite (|gyro|^2 finite, dt <= max_dt_s). */
#if defined(__OPTIMIZE_SIZE__)
static om_quat rotvec_q(om_vec3 rv)
{
    om_real th = om_sqrt(om_v3_dot(rv, rv));
    om_real sk = th > OM_R(0.0) ? om_sin(OM_R(0.5) * th) / th : OM_R(0.5);
    return om_q(om_cos(OM_R(0.5) * th), rv.x * sk, rv.y * sk, rv.z * sk);
}
#else
#define rotvec_q om_quat_from_rotvec
#endif

/* Multi-rate input: the share of a sensor's reading in this step's observation, in units of
 * one step. A sensor read every n-th step carries the weight of the n steps since its last
 * reading (the time since it, at most max_dt_s, over this step's dt), so that the tilt and
 * heading time constants (memory_s / weight_*) and the low-passes are those of the config
 * whatever that sensor's rate; 1 at the full rate (exactly: dt / dt) and at init (dt = 0).
 * 0 when the sample has no (valid) reading of it: the time runs on in *gap_s. */
static OM_SIZE_NOINLINE om_real reading_share(om_real *gap_s, om_real dt, om_real max_dt, int present)
{
    om_real g = *gap_s + dt;
    if (g > max_dt) {
        g = max_dt;
    }
    *gap_s = present ? OM_R(0.0) : g;
    return !present ? OM_R(0.0) : dt > OM_R(0.0) ? g / dt : OM_R(1.0);
}

/* a reading not used: flag it and count it */
static void drop(uint32_t *flags, uint32_t flag, uint32_t *counter)
{
    *flags |= flag;
    count(counter);
}

/* the rest test (om_still) and the bias learning at rest (see "bias learning at rest" in
 * om_request_update), for the gyro reading g over dt; 1 while at rest */
static OM_NOINLINE int rest_step(om_request *f, const om_vec3 *g, om_real dt)
{
    const om_request_config *c = &f->cfg;
    om_real sum[3], pt = OM_R(0.0);
    int i, r = om_still_gyro(&f->still, g, &f->bias, dt, f->k_rest, c->rest_gyro_rad_s, c->rest_time_s, sum, &pt);
    if (r == 2) {
        const om_real bi[3] = {f->bias.x, f->bias.y, f->bias.z};
        om_real k = om_still_gain(&f->still, pt, c->bias_tau_s), b[3], mb = c->max_bias_rad_s;
        for (i = 0; i < 3; i++) {
            b[i] = clamp(bi[i] + k * (sum[i] - pt * bi[i]), -mb, mb);
        }
        f->bias = om_v3(b[0], b[1], b[2]);
    }
    return r != 0;
}

om_status om_request_update(om_request *f, const om_imu_sample *s)
{
    const om_request_config *c;
    om_real dt = OM_R(0.0), an = OM_R(0.0), mn = OM_R(0.0), ne = OM_R(0.0), t;
    om_real w_mag, wa, dm, hw, mnew, ka, kb, ra, rm;
    om_vec3 down_b, w, down_est, cn, cd;
    om_mat3 rq;
    om_quat dq;
    uint32_t dus = 0u, flags = 0u;
    int acc_valid = 0, acc_ok = 0, mag_ok = 0, heading_added = 0, init, reseed;
    const uint32_t partial = OM_REQUEST_REJECT_ACC | OM_REQUEST_GATE_ACC | OM_REQUEST_REJECT_MAG | OM_REQUEST_GATE_MAG;

    if (f == NULL || s == NULL) {
        return OM_E_ARG;
    }
    c = &f->cfg;
    w_mag = c->weight_mag;
    f->flags = 0u;
    count(&f->stats.updates);

    /* ---- time step and gyro: a bad one refuses the sample, the state is untouched */
    /* (any NaN/Inf component, or an absurd > 1e19 rad/s, makes the square non-finite) */
    if ((s->has & OM_HAS_GYRO) != 0u && !om_isfinite(om_v3_dot(s->gyro_rad_s, s->gyro_rad_s))) {
        f->flags = OM_REQUEST_REJECT_GYRO;
        count(&f->stats.rejected_samples);
        return OM_E_INPUT;
    }
    if (f->have_t) {
        dus = s->t_us - f->t_prev_us;
        dt = (om_real)dus * OM_R(1e-6);
        if (dus == 0u || dt > c->max_dt_s) {
            f->t_prev_us = s->t_us; /* timing restarts here */
            f->flags = OM_REQUEST_BAD_DT;
            count(&f->stats.rejected_samples);
            return OM_E_INPUT;
        }
    }
    f->t_prev_us = s->t_us;
    f->have_t = 1u;

    /* ---- readings: norms once (any NaN/Inf component, or overflow, makes the square non-finite) */
    if ((s->has & OM_HAS_ACC) != 0u) {
        an = norm_above(s->acc_m_s2, OM_R(1e-6));
        if (an == OM_R(0.0)) {
            drop(&flags, OM_REQUEST_REJECT_ACC, &f->stats.acc_rejected);
        } else {
            /* the gate applies to the earth-frame low-passed vector below, which is this
             * reading itself when acc_lp_tau_s = 0 (kl = 1) */
            acc_valid = 1;
            acc_ok = 1;
        }
    }
    if (c->use_mag && (s->has & OM_HAS_MAG) != 0u) {
        mn = norm_above(s->mag_ut, OM_R(1e-12));
        if (mn == OM_R(0.0)) {
            drop(&flags, OM_REQUEST_REJECT_MAG, &f->stats.mag_rejected);
        } else {
            mag_ok = 1;
        }
    }

    if (dus != f->dus) {
        period_coefficients(f, dus, dt);
    }
    /* ---- first attitude: the same step from the identity with no time elapsed, memory
     * replaced by this sample's observations (weight 1): down = the first reading (a gated,
     * accelerating but finite one still gives a usable tilt), north = the levelled field, or
     * without a usable one the levelled sensor x axis (ZYX yaw = 0; the hold observation of
     * the identity), or y x down when x is vertical (Wahba/TRIAD with gravity exact) */
    init = !f->initialised;
    if (init) {
        f->flags = flags;
        if (!acc_valid) {
            return OM_E_NODATA;
        }
        dt = OM_R(0.0);
        f->q = om_quat_identity();
        f->acc_gap_s = f->mag_gap_s = OM_R(0.0);
        if ((s->has & OM_HAS_GYRO) != 0u) {
            om_still_start(&f->still, &s->gyro_rad_s); /* the mean from the first reading */
        }
    }
    /* (an invalid reading is as if there were none; 6D: every step "reads" the heading and
     * none is used: held fully) */
    ra = reading_share(&f->acc_gap_s, dt, c->max_dt_s, acc_valid);
    rm = c->use_mag ? reading_share(&f->mag_gap_s, dt, c->max_dt_s, mag_ok) : OM_R(1.0);

    /* ---- propagation of the estimate: q <- q (x) dq (B follows in the blend below) */
    w = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    if ((s->has & OM_HAS_GYRO) != 0u) {
        w = om_v3_sub(s->gyro_rad_s, f->bias);
    }
    dq = rotvec_q(om_v3_scale(w, dt));
    f->q = unit_q(om_quat_mul(f->q, dq)); /* both unit: |q dq| = 1 to rounding */
    /* the propagated attitude as a matrix: its rows are the earth axes in the sensor frame */
    rq = mat_of_unit(f->q);
    down_est = row(&rq, 2);

    /* ---- gravity: the low-pass of R a in the earth frame, where the linear acceleration
     * of a device that does not travel far averages out and gravity stays (as VQF does);
     * acc_lp_tau_s = 0 makes it the raw reading (kl = 1), gated the same way. The first
     * sample takes the raw reading ungated: any finite tilt starts the filter */
    down_b = down_est;
    if (acc_valid) {
        om_vec3 v = s->acc_m_s2;
        t = an;
        if (!init) {
            /* over the time since the last reading (ra steps); 1 without the low-pass (tau = 0) */
            om_real ia = ra * dt, kl = c->acc_lp_tau_s > OM_R(0.0) ? ia / (c->acc_lp_tau_s + ia) : OM_R(1.0);
            om_vec3 da = om_v3_sub(mat_v(&rq, v), f->acc_e);
            om_still_acc(&f->still, da, ia, c->rest_acc_m_s2); /* the rest test's part (below) */
            f->acc_e = axpy(f->acc_e, kl, da);
            ne = norm_above(f->acc_e, OM_R(0.0));
            if (om_fabs(ne - OM_GRAVITY_M_S2) > c->acc_gate_m_s2) {
                /* sustained acceleration survives the low-pass: do not take it for gravity */
                acc_ok = 0;
                drop(&flags, OM_REQUEST_GATE_ACC, &f->stats.acc_gated);
            }
            if (ne > OM_R(1e-3)) {
                /* down in the sensor frame = R^T (-acc_e) / |acc_e| (R orthonormal) */
                v = mat_tvec(&rq, f->acc_e);
                t = ne;
            }
        }
        if (acc_ok) {
            down_b = om_v3_scale(v, OM_R(-1.0) / t);
        }
    }

    /* optional bias learning at rest: REQUEST has no bias state, so average the gyro while
     * the device is demonstrably still (om_still.h: small and steady rate, steady deviation
     * R a - acc_e of the accelerometer from the gravity low-pass, on 0.1 s means, in blocks
     * one block late). What each part fixed, measured here:
     * - The deviation from the low-pass, not ||a| - g| (the test until the sixteenth landing):
     *   an accelerometer whose scale puts |a| near g + rest_acc_m_s2 (BROAD trial 06) failed a
     *   reading often enough that the chance of rest_time_s without one fell with the rate.
     *   The deviation's steadiness, not its size (until the twentieth landing): with a bias not
     *   yet learned the tilt is off and moving after a motion (the low-pass and the tilt
     *   correction it feeds form a slow, lightly damped loop), and the deviation stayed above
     *   the threshold for seconds: simulated strong/mixed seed 3 12.1 deg, now 3.1. Against
     *   R a alone, or the reading in the sensor frame: worse (strong preset 2.71, 2.80 deg
     *   mean instead of 2.65), the same on BROAD.
     * - Short means, each reading within twice the threshold: the `strong` simulator preset's
     *   noise (0.017 rad/s and 0.35 m/s^2 per reading) broke every rest on single readings.
     * - The rate is the gyro less the bias learned so far, and no bias is learned before a
     *   rest, so rest_gyro_rad_s must admit an unlearned bias: 0.06 rad/s (3.4 deg/s). At
     *   0.035 a gyro with more than ~2 deg/s of bias was never at rest, its bias never
     *   learned, and REQUEST's 20 s heading memory turned every 0.01 rad/s of it into ~10 deg
     *   of heading lag.
     * - The mean of every block learned until bias_tau_s of rest, an exponential average
     *   after (om_still_gain): a fixed time constant learned half of a 2 s rest's bias.
     * - The drift test: a slow turn through zero rate is not a rest (test_request's polar
     *   run ended 73 deg off without it). The means' reference 0.2 s into the rest: at a
     *   start the gyro mean settling from its first reading failed the drift test (a 1 s
     *   start rest learned nothing in the worst of 8 noise draws).
     * - The block delay: the start of each motion was learned as bias (simulated `table1`
     *   slow trajectory 0.18 -> 2.84 deg without it).
     * A sample without an accelerometer reading takes the last one's verdict. */
    if ((s->has & OM_HAS_GYRO) != 0u && c->estimate_bias && rest_step(f, &s->gyro_rad_s, dt)) {
        flags |= OM_REQUEST_AT_REST;
    }

    /* ---- new observations. Each step adds one tilt and one heading observation; where the
     * measurement is missing or untrusted, the gyro-propagated estimate's own axis stands in
     * (a "hold" pseudo-observation), so the memory never decays onto a single direction and
     * K stays well conditioned. All tilt observations pair with earth down and all heading
     * ones with north, so the new profile matrix dB has two non-zero columns: cn (north) and
     * cd (down), each the weighted sum of its sensor vectors. */
    /* convergence phase: full heading trust at first, ramping down to weight_mag, from the
     * first heading observed (head_seen: at init, or the first usable field after a start
     * without one) */
    if (f->run_s < c->init_s && f->head_seen) {
        f->run_s += dt;
        w_mag += (OM_R(1.0) - c->weight_mag) * clamp(OM_R(1.0) - f->run_s / c->init_s, OM_R(0.0), OM_R(1.0));
    }
    if (init || (!f->head_seen && mag_ok)) {
        w_mag = OM_R(1.0); /* a first heading: the whole observation (reseed, below) */
    }
    /* tilt: the measured vertical (down_b) with weight w_acc, the held one with 1 - w_acc, so
     * that the tilt time constant is memory_s / w_acc; total weight 1 a step. Multi-rate
     * (reading_share): a reading carries w_acc ra, a step without one holds 1 - w_acc only.
     * Without a measured vertical down_b is the held one: a reading not used is held at its
     * weight */
    wa = c->weight_acc * ra;
    dm = OM_R(1.0) - c->weight_acc;
    cd = axpy(om_v3_scale(down_est, dm), wa, down_b);
    dm += wa;
    cn = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    if (mag_ok) {
        om_vec3 hm = level(s->mag_ut, down_b, &t);
        om_real sd = t / mn; /* sin(dip) measured */
        om_real hs = OM_R(1.0) - sd * sd;
        if (!(hs > OM_R(1e-6)) || mn * mn * hs < c->heading_min_ut * c->heading_min_ut) {
            /* field (almost) vertical: no heading information. The test is on the horizontal
             * field |m| sqrt(hs) in uT, as om_attobs_mag_heading's (the MEKF's): a relative
             * one (until the eighteenth landing hs > 0.01, |dip| < 84.3 deg) refused every
             * reading near the magnetic poles (dip 85 deg: 4.4 uT horizontal of 50), and
             * the heading was then never observed (simulated: 95-130 deg RMSE) */
            drop(&flags, OM_REQUEST_REJECT_MAG, &f->stats.mag_rejected);
        } else if (f->have_field && (om_fabs(mn - f->field_ut) > c->mag_gate_rel * f->field_ut ||
                                     om_fabs(sd - f->dip_sin) > c->mag_dip_gate_rad)) {
            /* (dip gate on sin(dip): within 1% of the angle gate for |dip| < 70 deg) */
            drop(&flags, OM_REQUEST_GATE_MAG, &f->stats.mag_gated);
            /* a lasting change of the field (om_request.h): steady since dist_t0_us, and not
             * at a rest (where every disturbance is steady), it is learned anew here */
            if ((flags & OM_REQUEST_AT_REST) != 0u || om_fabs(mn - f->dist_ut) > c->mag_gate_rel * f->dist_ut) {
                f->dist_ut = mn;
                f->dist_t0_us = s->t_us;
            } else if (c->field_relearn_s > OM_R(0.0) &&
                       (om_real)(uint32_t)(s->t_us - f->dist_t0_us) * OM_R(1e-6) > c->field_relearn_s) {
                f->field_ut = mn;
                f->dip_sin = sd;
                f->dist_ut = OM_R(0.0);
            }
        } else {
            f->dist_ut = OM_R(0.0);
            /* heading only: the levelled field (|m - (m.d) d| = |m| sqrt(hs)) pairs with north */
            cn = om_v3_scale(hm, w_mag * rm / (mn * om_sqrt(hs)));
            dm += w_mag * rm;
            heading_added = 1;
            if (!f->have_field) {
                /* the first field at a rest (with rest detection on): its dip is levelled
                 * with the accelerometer's own vertical then, also after a start in motion,
                 * whose first vertical is off by the linear acceleration and would give a
                 * field that gates out every later reading (ungated until then) */
                if (f->still.rest_s >= c->rest_time_s || !c->estimate_bias) {
                    f->field_ut = mn;
                    f->dip_sin = sd;
                    f->have_field = 1u;
                }
            } else if (acc_ok) {
                om_real im = rm * dt, kf = im / (c->field_tau_s + im); /* over the time since the last reading */
                f->field_ut += (mn - f->field_ut) * kf;
                f->dip_sin += (sd - f->dip_sin) * kf;
            }
        }
    }
    /* heading: likewise the measured one with w_mag and the held one (the estimate's north,
     * levelled) with 1 - w_mag (heading time constant memory_s / w_mag); 6D and rejected
     * fields hold it fully (a reading at its weight w_mag rm, multi-rate as the tilt) */
    hw = OM_R(1.0) - w_mag;
    if (!heading_added) {
        /* no heading observed yet (9D started without a usable field: a magnetometer that
         * starts late, or one withheld until an on-board calibration commits): held fully,
         * as 6D, the heading that of the start (the levelled sensor x axis) */
        hw += f->head_seen ? w_mag * rm : w_mag;
    }
    /* the first heading after a start without one: the memory is replaced by this sample's
     * observations, as at init, but with the tilt of the gravity low-pass (reseed) */
    reseed = init || (heading_added && !f->head_seen);
    f->head_seen |= (uint8_t)(heading_added | !c->use_mag);
    if (hw > OM_R(0.0)) {
        om_vec3 hn = level(row(&rq, 0), down_b, &t);
        om_real h2 = OM_R(1.0) - t * t;
        if (init && !(h2 > OM_R(0.01))) {
            hn = om_v3(down_b.z, OM_R(0.0), -down_b.x); /* y x down */
            h2 = om_v3_dot(hn, hn);
        }
        if (h2 > OM_R(0.01)) {
            cn = axpy(cn, hw / om_sqrt(h2), hn);
            dm += hw;
        }
    }

    /* ---- REQUEST step and fading-memory blend in one pass:
     * B <- ka R(dq)^T B + kb dB, i.e. K <- (rho m Phi K Phi^T + (dt/tau) dK) / (rho m + dm dt/tau)
     * (with q_new = q_old (x) dq every earlier observation seen in the new sensor frame is
     * R(dq)^T b; K is linear in B, so this is the paper's K <- Phi K Phi^T, Phi = [dq]_R) */
    if (reseed) {
        mnew = OM_R(1.0);
        ka = OM_R(0.0);
        kb = OM_R(1.0) / dm;
    } else {
        mnew = f->k_rho * f->m + dm * f->k_new;
        kb = OM_R(1.0) / mnew;
        ka = f->k_rho * f->m * kb;
        kb *= f->k_new;
    }
    rotate_scale_b(&f->b, dq, ka);
    f->b.m[0][0] += kb * cn.x; f->b.m[1][0] += kb * cn.y; f->b.m[2][0] += kb * cn.z;
    f->b.m[0][2] += kb * cd.x; f->b.m[1][2] += kb * cd.y; f->b.m[2][2] += kb * cd.z;
    f->m = mnew;
    /* lambda_max(ka K + kb dK) <= ka lambda_max(K) + kb dm (dK's weights sum to dm; the
     * propagation is a similarity): an upper bound to start Newton from */
    f->lam_ub = ka * f->lam_ub + kb * dm;
    /* fraction of the memory that is new since the last solve */
    f->since += kb * dm;

    /* ---- QUEST solve, once enough new observation weight has entered (solve_fraction; in
     * between, the estimate is the last solution propagated with the gyro) */
    if (reseed || f->since >= c->solve_fraction) {
        if (solve(f, &flags) != 0) {
            if (init) {
                return OM_E_NODATA;
            }
        } else if (reseed) {
            /* the memory starts as the attitude alone (three axes, weight 1), as set_quat
             * does; the gravity low-pass is kept (reset's at init) */
            seed_b(f);
        }
    }
    f->flags = flags;
    return (flags & partial) != 0u ? OM_PARTIAL : OM_OK;
}

om_quat om_request_get_quat(const om_request *f)
{
    if (f == NULL) {
        return om_quat_identity();
    }
    return om_quat_from_ned(f->q, f->cfg.frame);
}

om_vec3 om_request_get_bias(const om_request *f)
{
    return f == NULL ? om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)) : f->bias;
}

uint32_t om_request_get_flags(const om_request *f) { return f == NULL ? 0u : f->flags; }

const om_request_stats *om_request_get_stats(const om_request *f) { return f == NULL ? NULL : &f->stats; }
