/* om_cgo.c - explicit complementary filter with gyro-bias estimate (CGO).
 *
 * Reference: R. Mahony, T. Hamel, J.-M. Pflimlin, "Nonlinear complementary filters on the
 * special orthogonal group", IEEE Trans. Automatic Control 53(5):1203-1218, 2008.
 * Its explicit complementary filter with bias correction, eq. (32) (vector measurements):
 *
 *     dR/dt  = R (Omega_y - b + k_P omega_mes)x         (attitude kinematics, sensor-to-earth R)
 *     db/dt  = -k_I omega_mes                           (bias integrator)
 *     omega_mes = sum_i k_i  v_i x vhat_i,  vhat_i = R^T v0_i
 *
 * with the quaternion form of the kinematics (the paper's section V-B, eq. (45):
 * qdot = 1/2 q (x) p(Omega_y - b + k_P omega_mes)). Everything here is in NED.
 *
 * Step by step, one call of om_cgo_update():
 *  1. Input checks (common rules): non-finite gyro or bad dt => sample refused.
 *  2. Rows of R(q): r1, r2, r3 = north, east, down expressed in the sensor frame
 *     (vhat_i = R^T e_i are exactly these rows), 15 multiplies, no trigonometry.
 *  3. Gravity: eq. (32)'s term v1 x vhat1 with v1 = a/|a| (measured "up"), vhat1 = -r3
 *     (predicted "up"), rotated into the earth frame: R (v1 x vhat1) = (R v1) x (0,0,-1)
 *     = (-a_e, a_n, 0)/|a| with (a_n, a_e, a_d) = R a the specific force in the estimated
 *     earth frame. Robustness to linear acceleration: the horizontal part (a_n, a_e) is
 *     low-passed IN THE EARTH FRAME (time constant acc_tau_s) before use, where the linear
 *     acceleration of any bounded motion averages to zero (its integral is the change of
 *     velocity), while in the sensor frame it would not; the same idea as VQF's inertial-
 *     frame filtering (Laidig & Seel 2023). The stored low-pass state is rotated with every
 *     correction the filter applies to its earth frame, so nothing is corrected twice, and
 *     |A| is taken as g. Readings with ||a| - g| > acc_gate (shocks, saturation) are not fed
 *     to the low-pass; gating ordinary motion would bias the average, so the gate is wide.
 *     The earth-frame error (ex, ey, 0) is mapped to the sensor frame as ex r1 + ey r2.
 *  4. Magnetometer, heading only: the reading in the estimated earth frame has components
 *     m_n = r1.m, m_e = r2.m, m_d = r3.m. Using in eq. (32) v2 = horizontal part of m
 *     (normalised) and vhat2 = r1 (north), v2 x vhat2 is parallel to r3, the vertical axis,
 *     with length sin(heading error) = -m_e/|m_h|, |m_h| = sqrt(m_n^2 + m_e^2). So
 *     e2 = (-m_e/|m_h|) r3: a rotation about the estimated vertical only, which cannot
 *     change the inclination. (Beyond 90 deg of heading error the sine is saturated to +-1.)
 *     Once a reference field is learned, |m_h| is replaced by the reference's horizontal
 *     part |ref_h|, which the gate keeps within mag_gate of it: the same direction, a gain
 *     within +-mag_gate of k_mag, and 1/|ref_h| is known before the reading arrives.
 *     Gate: (|m_h|, m_d) must lie within mag_gate |ref| of the learned reference field
 *     (ref_h, ref_v); the reference is first taken at a rest (rest_min_s still: the
 *     vertical is then the accelerometer's own, also after a start in motion; ungated until
 *     then), and learned with time constant mag_tau_s from readings used while the
 *     accelerometer is also trusted (the field's dip needs a good vertical).
 *  5. omega_mes = k_acc e1 + k_mag e2; bias integrator db = -k_I omega_mes dt (eq. 32),
 *     k_I = ki until a rest has measured the bias, ki_rest afterwards (only drift is left),
 *     fed only by trusted readings (not while converging, nor from samples whose implied
 *     linear acceleration |a + g r3| exceeds bias_gate: anti-windup), clamped to +-bias_max.
 *  6. Rest detection: |Omega_y - b| < rest_gyro and ||a| - g| < rest_acc for rest_min_s
 *     => at rest the true rate is zero, so the gyro reads the bias: b += (dt/rest_tau)
 *     (Omega_y - b), a first-order low-pass of the gyro (fast, exact bias learning).
 *  7. Propagation (eq. 45 integrated over dt with a constant rate), split in two so that
 *     this sample's readings are compared with the attitude at this sample's time:
 *     (a, done first) prediction qp = q (x) exp(theta/2), theta = (Omega_y - b) dt, exp by
 *     its series (|theta| <= 0.5 rad; beyond, a rare branch, of theta/2^k squared k times);
 *     steps 2-6 then use qp; (b) correction q = qp (x) exp(k_P omega_mes dt / 2) to first
 *     order, applied on the left with the earth-frame error, (1, w_e dt/2) (x) qp, which is
 *     the same product (q (x) (0, v) = (0, R v) (x) q) without mapping the error into the
 *     sensor frame; then one first-order renormalisation (|q|^2 is within ~1e-6 of 1).
 *
 * Initial convergence: after initialisation or set_quat the gains are multiplied by
 * kp_boost and raw readings are used (no low-pass), until one accelerometer reading agrees
 * with the estimate within ~3 deg; beyond 90 deg of error the correction is unit-length so
 * that even 180 deg converges in a few seconds. The heading gain stays boosted until the
 * heading error is below ~6 deg. The bias integrator is frozen meanwhile (anti-windup).
 *
 * Cost: this is a full-featured filter at about the cost of a textbook Mahony update, so
 * the common path is written for it: input checks are comparisons on squared norms (a NaN
 * or an infinity makes them fail, no isfinite() per component), gates compare squares,
 * sums are paired to shorten dependency chains, one square root (|m_h|) and two or three
 * divisions per update, rare cases (initialisation, convergence, rejections, saturation,
 * clamping) in separate branches. No atan2/acos/exp per update. Stack: a few dozen
 * scalars; no arrays. The fixed-point twin om_cgo_q31.c follows the same steps.
 */
#include "openmotion/om_cgo.h"

#include <stddef.h>
#include "openmotion/om_math.h"

/* private mode bits */
#define M_INIT     0x01u /* attitude valid */
#define M_TIME     0x02u /* t_prev_us valid */
#define M_CONV     0x04u /* converging: boosted gains, acc norm test only */
#define M_MAGREF   0x10u /* mag_ref_h/v valid */
#define M_MAGCONV  0x20u /* heading converging: boosted heading gain */
#define M_RESTED   0x40u /* the bias has been measured at rest at least once */
#define M_NOHEAD   0x08u /* started without a usable field: the next usable reading sets the heading */

/* converging ends when the accelerometer direction agrees within this chord (~3 deg) */
#define CONV_DONE_CHORD OM_R(0.05)

/* |gyro| above this (rad/s) is not a measurement: refused like a non-finite value */
#define GYRO_ABSURD_RAD_S OM_R(1e6)

static void count(uint16_t *c)
{
    if (*c < 0xFFFFu) {
        (*c)++;
    }
}

/* every om_real member of the config with its lower bound: GE0 >= 0, GT0 > 0, GE1 >= 1
   (all must be finite). One loop over a table instead of a chain of tests (flash) */
enum { GE0, GT0, GE1 };
static const struct cgo_check {
    uint8_t offset, kind;
} k_checks[] = {
    {offsetof(om_cgo_config, kp_rad_s), GE0},        {offsetof(om_cgo_config, ki_rad_s2), GE0},
    {offsetof(om_cgo_config, k_acc), GE0},           {offsetof(om_cgo_config, k_mag), GE0},
    {offsetof(om_cgo_config, kp_boost), GE1},        {offsetof(om_cgo_config, gravity_m_s2), GT0},
    {offsetof(om_cgo_config, acc_gate_m_s2), GT0},   {offsetof(om_cgo_config, acc_tau_s), GE0},
    {offsetof(om_cgo_config, mag_gate), GT0},        {offsetof(om_cgo_config, mag_tau_s), GT0},
    {offsetof(om_cgo_config, rest_gyro_rad_s), GE0}, {offsetof(om_cgo_config, rest_acc_m_s2), GE0},
    {offsetof(om_cgo_config, rest_min_s), GT0},      {offsetof(om_cgo_config, rest_tau_s), GT0},
    {offsetof(om_cgo_config, bias_max_rad_s), GT0},  {offsetof(om_cgo_config, max_dt_s), GT0},
    {offsetof(om_cgo_config, ki_rest_rad_s2), GE0},  {offsetof(om_cgo_config, bias_gate_m_s2), GT0},
};

om_status om_cgo_config_for_rates(om_cgo_config *c, om_real acc_every, om_real mag_every)
{
    /* [1, 1000]; NaN fails both */
    if (c == NULL || !(acc_every >= OM_R(1.0) && acc_every <= OM_R(1000.0)) ||
        !(mag_every >= OM_R(1.0) && mag_every <= OM_R(1000.0))) {
        return OM_E_ARG;
    }
    /* the correction kp omega_mes dt of a reading stands for the acc_every (mag_every) samples
     * until the next one; the low-passes advance by dt / tau per reading likewise */
    c->k_acc *= acc_every;
    c->acc_tau_s /= acc_every;
    c->k_mag *= mag_every;
    c->mag_tau_s /= mag_every;
    return OM_OK;
}

om_status om_cgo_init(om_cgo *f, const om_cgo_config *cfg)
{
    size_t i;
    if (f == NULL || cfg == NULL) {
        return OM_E_ARG;
    }
    if ((cfg->frame != OM_FRAME_NED && cfg->frame != OM_FRAME_ENU) || (cfg->use_mag != 0 && cfg->use_mag != 1)) {
        return OM_E_ARG;
    }
    for (i = 0; i < sizeof k_checks / sizeof k_checks[0]; i++) {
        om_real v = *(const om_real *)(const void *)((const char *)cfg + k_checks[i].offset);
        om_real lo = k_checks[i].kind == GE1 ? OM_R(1.0) : OM_R(0.0);
        /* NaN fails every comparison */
        if (!(v >= lo) || !om_isfinite(v) || (k_checks[i].kind == GT0 && !(v > lo))) {
            return OM_E_ARG;
        }
    }
    f->cfg = cfg;
    om_cgo_reset(f);
    return OM_OK;
}

void om_cgo_reset(om_cgo *f)
{
    if (f == NULL) {
        return;
    }
    f->q = om_quat_identity();
    f->bias = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    f->t_prev_us = 0u;
    f->mag_ref_h = OM_R(0.0);
    f->mag_ref_v = OM_R(0.0);
    f->rest_s = OM_R(0.0);
    f->acc_n = OM_R(0.0);
    f->acc_e = OM_R(0.0);
    f->stats.input_rejected = 0u;
    f->stats.acc_rejected = 0u;
    f->stats.mag_rejected = 0u;
    f->mode = 0u;
    f->flags = 0u;
}

om_status om_cgo_set_quat(om_cgo *f, om_quat q)
{
    om_real n2, k;
    if (f == NULL || f->cfg == NULL) {
        return OM_E_ARG;
    }
    /* a NaN or infinite component makes |q|^2 NaN or +inf: both fail */
    n2 = om_quat_dot(q, q);
    if (!(n2 > OM_R(1e-12)) || !om_isfinite(n2)) {
        return OM_E_ARG;
    }
    k = OM_R(1.0) / om_sqrt(n2);
    q.w *= k;
    q.x *= k;
    q.y *= k;
    q.z *= k;
    f->q = om_quat_to_ned(q, f->cfg->frame);
    f->mode = (uint8_t)(f->mode | M_INIT | M_CONV | M_MAGCONV);
    return OM_OK;
}

/* |v|^2 = n2 within (g - w, g + w), and never zero; NaN and +inf are outside */
static inline int in_band(om_real n2, om_real g, om_real w)
{
    om_real lo = g - w, hi = g + w;
    return n2 < hi * hi && n2 > (lo > OM_R(0.0) ? lo * lo : OM_R(1e-20));
}

/* a reading is usable when its squared norm is finite and non-zero: a NaN or infinite
   component makes the squared norm NaN or +inf (no isfinite() per component needed) */
static inline int reading_ok(om_real n2) { return n2 > OM_R(1e-20) && om_isfinite(n2); }

/* converging: raw readings are used; converged once one agrees within CONV_DONE_CHORD */
static uint8_t converging_acc(om_cgo *f, uint8_t mode, om_real an, om_real ae, om_real ad, om_real n2)
{
    om_real na = om_sqrt(n2);
    om_real ch = (an * an + ae * ae + (ad + na) * (ad + na)) / n2;
    f->acc_n = an;
    f->acc_e = ae;
    if (ch < CONV_DONE_CHORD * CONV_DONE_CHORD) {
        mode = (uint8_t)(mode & ~M_CONV);
    }
    return mode;
}

/* (ex, ey) scaled to unit length (the direction of the correction only) */
static void unit_error(om_real *ex, om_real *ey, om_real e2)
{
    if (e2 > OM_R(1e-12)) {
        om_real k = OM_R(1.0) / om_sqrt(e2);
        *ex *= k;
        *ey *= k;
    } else {
        *ex = OM_R(1.0);
    }
}

static om_status try_init(om_cgo *f, const om_imu_sample *s)
{
    const om_cgo_config *c = f->cfg;
    om_quat q;
    om_status st;
    uint8_t nohead = 0u;
    if (!(s->has & OM_HAS_ACC) || !reading_ok(om_v3_dot(s->acc_m_s2, s->acc_m_s2))) {
        return OM_E_NODATA;
    }
    if (c->use_mag && (s->has & OM_HAS_MAG) && reading_ok(om_v3_dot(s->mag_ut, s->mag_ut))) {
        st = om_quat_from_acc_mag(s->acc_m_s2, &s->mag_ut, &q);
    } else {
        /* tilt from gravity, the heading that of the sensor x axis: 6D, or 9D without a
           usable field yet (a magnetometer that starts late, or one withheld until an
           on-board calibration commits, which takes seconds of motion): the tilt is known
           now, and the first usable reading sets the heading (M_NOHEAD, take_heading()) */
        st = om_quat_from_acc_mag(s->acc_m_s2, NULL, &q);
        nohead = c->use_mag ? M_NOHEAD : 0u;
    }
    if (st != OM_OK && st != OM_PARTIAL) {
        return OM_E_NODATA;
    }
    f->q = q;
    f->t_prev_us = s->t_us;
    f->mode = (uint8_t)(f->mode | M_INIT | M_TIME | M_CONV | M_MAGCONV | nohead);
    f->flags = OM_CGO_INITIALISED | OM_CGO_CONVERGING;
    return OM_OK;
}

/* whole sample refused: state untouched */
static om_status refuse(om_cgo *f)
{
    f->flags = OM_CGO_INPUT_REJECTED;
    count(&f->stats.input_rejected);
    return OM_E_INPUT;
}

/* a reading that is not used: non-finite or zero (bad) or gated, counted */
static om_status not_used(om_cgo *f, om_real n2, uint16_t *counter, uint8_t bad_flag, uint8_t gated_flag)
{
    f->flags = (uint8_t)(f->flags | (reading_ok(n2) ? gated_flag : bad_flag));
    count(counter);
    return OM_PARTIAL;
}

/* first samples: initialise the attitude, or start the clock after set_quat. Not inlined:
   its call tree (om_quat_from_acc_mag) is the deepest, and inlined it would stack on top of
   the whole update's frame */
static OM_NOINLINE om_status start(om_cgo *f, const om_imu_sample *s)
{
    if (!(f->mode & M_INIT)) {
        return try_init(f, s);
    }
    f->t_prev_us = s->t_us;
    f->mode = (uint8_t)(f->mode | M_TIME);
    return OM_OK;
}

/* |gyro| above GYRO_ABSURD_RAD_S, NaN or infinite: a NaN or an infinity in any component
   makes the squared norm NaN or +inf, and both fail '<' (no isfinite() per component) */
static inline int gyro_bad(const om_imu_sample *s)
{
    om_real gx = s->gyro_rad_s.x, gy = s->gyro_rad_s.y, gz = s->gyro_rad_s.z;
    return (s->has & OM_HAS_GYRO) && !(gx * gx + gy * gy + gz * gz < GYRO_ABSURD_RAD_S * GYRO_ABSURD_RAD_S);
}

/* exp(theta/2) for a step of t^2 = |theta|^2 > 0.0025 rad^2 (rare): theta is halved until
   t^2 <= 0.25, where cos(t/2) and sin(t/2)/t by their series are within t^6/46080 <= 3e-7,
   and the half-step quaternion is squared back, (c, v)^2 = (c^2 - |v|^2, 2 c v) for a rotation
   about a fixed axis. No sin/cos: the filter links no trigonometry from libm. Out of line: it
   keeps the common path of step() short. */
static OM_NOINLINE void big_step(om_real *cs, om_real *tx, om_real *ty, om_real *tz, om_real t2)
{
    om_real c, sn, vx = *tx, vy = *ty, vz = *tz, v2;
    int k = 0;
    while (t2 > OM_R(0.25) && k < 40) { /* a finite step halves below 0.5 rad in < 40 steps */
        t2 *= OM_R(0.25);
        vx *= OM_R(0.5);
        vy *= OM_R(0.5);
        vz *= OM_R(0.5);
        k++;
    }
    c = OM_R(1.0) - t2 * (OM_R(0.125) - t2 * (OM_R(1.0) / OM_R(384.0)));
    sn = OM_R(0.5) - t2 * (OM_R(1.0) / OM_R(48.0) - t2 * (OM_R(1.0) / OM_R(3840.0)));
    vx *= sn;
    vy *= sn;
    vz *= sn;
    while (k-- > 0) {
        v2 = vx * vx + vy * vy + vz * vz;
        vx *= OM_R(2.0) * c;
        vy *= OM_R(2.0) * c;
        vz *= OM_R(2.0) * c;
        c = c * c - v2;
    }
    *cs = c;
    *tx = vx;
    *ty = vy;
    *tz = vz;
}

/* the update of an initialised, running filter. restrict: the sample never aliases the
   state, so the compiler may keep both in registers across the stores to the state (C would
   otherwise reload every sample field after them). Not inlined into om_cgo_update(), whose
   frame then stays small on the initialisation path (worst-case stack, see start()) */
static OM_NOINLINE om_status step(om_cgo *restrict f, const om_imu_sample *restrict s)
{
    const om_cgo_config *c;
    om_status ret = OM_OK;
    om_real dt, gx, gy, gz, ux = OM_R(0.0), uy = OM_R(0.0), uz = OM_R(0.0), kp_a, kp_m;
    om_real qw, qx, qy, qz, g;
    om_real r11, r12, r13, r21, r22, r23, r31, r32, r33;
    /* half rotation k_P omega_mes dt/2 of the correction in the EARTH frame (rad),
       bias-integrator input (sensor frame), earth-frame correction rate (rad/s) */
    om_real hx = OM_R(0.0), hy = OM_R(0.0), hz = OM_R(0.0), h;
    om_real ix = OM_R(0.0), iy = OM_R(0.0), iz = OM_R(0.0);
    int integ = 0; /* the bias integrator has an input (ix, iy, iz) */
    om_real acc_n2 = OM_R(-1.0); /* |a|^2 of a used accelerometer reading, -1: none */
    int acc_used = 0;
    uint32_t has;
    uint8_t mode;

    c = f->cfg;
    has = s->has;
    gx = s->gyro_rad_s.x;
    gy = s->gyro_rad_s.y;
    gz = s->gyro_rad_s.z;
    mode = f->mode;
    {
        uint32_t du = s->t_us - f->t_prev_us; /* modular: wraps are fine, backwards is huge */
        dt = (om_real)du * OM_R(1e-6);
        if (du == 0u || !(dt <= c->max_dt_s)) {
            if (has & OM_HAS_GYRO) {
                f->t_prev_us = s->t_us; /* timing restarts */
                return refuse(f);
            }
            dt = OM_R(0.0); /* correction-only sample with a bad clock: gates and flags only */
        }
    }

    kp_a = c->kp_rad_s;
    kp_m = kp_a;
    if (mode & (M_CONV | M_MAGCONV)) {
        kp_m *= c->kp_boost;
        if (mode & M_CONV) {
            kp_a = kp_m;
        }
    }

    /* 7a. prediction with the gyro first, so that the readings of this sample are compared
       with the attitude at this sample's time (not one step behind):
       qp = q (x) exp(theta / 2), theta = (Omega_y - b) dt */
    qw = f->q.w;
    qx = f->q.x;
    qy = f->q.y;
    qz = f->q.z;
    if (has & OM_HAS_GYRO) {
        om_real tx, ty, tz, t2, cs, sn, pw, px, py;
        ux = gx - f->bias.x;
        uy = gy - f->bias.y;
        uz = gz - f->bias.z;
        tx = ux * dt;
        ty = uy * dt;
        tz = uz * dt;
        t2 = tx * tx + ty * ty + tz * tz;
        if (t2 <= OM_R(0.0025)) {
            /* t <= 0.05 rad per step (14 rad/s at 286 Hz): two terms of the series,
               error < t^4/384 <= 1.7e-8, below float resolution */
            cs = OM_R(1.0) - OM_R(0.125) * t2;
            sn = OM_R(0.5) - (OM_R(1.0) / OM_R(48.0)) * t2;
            tx *= sn;
            ty *= sn;
            tz *= sn;
        } else {
            big_step(&cs, &tx, &ty, &tz, t2);
        }
        /* q (x) (cs, t): unit to ~3e-7, renormalised with the correction below */
        /* sums paired (a tree, not a chain): the update is latency-bound on the q -> q
           dependency, and C does not reassociate floating point for us */
        pw = (qw * cs - qx * tx) - (qy * ty + qz * tz);
        px = (qw * tx + qx * cs) + (qy * tz - qz * ty);
        py = (qw * ty + qy * cs) + (qz * tx - qx * tz);
        qz = (qw * tz + qz * cs) + (qx * ty - qy * tx);
        qw = pw;
        qx = px;
        qy = py;
    }

    /* 2. rows of R(qp): north (r1.), east (r2.), down (r3.) in the sensor frame */
    {
        /* diagonal in the four-square form (qp is unit to ~3e-7), two additions deep */
        om_real x2 = qx + qx, y2 = qy + qy, z2 = qz + qz;
        om_real ww = qw * qw, xx = qx * qx, yy = qy * qy, zz = qz * qz;
        om_real wpx = ww + xx, wmx = ww - xx, ypz = yy + zz, ymz = yy - zz;
        om_real xy = qx * y2, xz = qx * z2, yz = qy * z2, wx = qw * x2, wy = qw * y2, wz = qw * z2;
        r11 = wpx - ypz; r12 = xy - wz;  r13 = xz + wy;
        r21 = xy + wz;   r22 = wmx + ymz; r23 = yz - wx;
        r31 = xz - wy;   r32 = yz + wx;   r33 = wmx - ymz;
    }
    g = c->gravity_m_s2;
    h = OM_R(0.5) * dt;

    /* 3. gravity direction */
    if (has & OM_HAS_ACC) {
        om_real ax = s->acc_m_s2.x, ay = s->acc_m_s2.y, az = s->acc_m_s2.z;
        om_real n2 = ax * ax + ay * ay + az * az;
        /* ||a| - g| < gate  <=>  (g - gate)^2 < |a|^2 < (g + gate)^2 (no square root);
           NaN/inf fail the comparisons and are told apart from gating in not_used() */
        int use = in_band(n2, g, c->acc_gate_m_s2) || ((mode & M_CONV) && reading_ok(n2));
        if (!use) {
            /* bad or a shock: not fed to the low-pass, whose memory still corrects below */
            ret = not_used(f, n2, &f->stats.acc_rejected, OM_CGO_ACC_BAD, OM_CGO_ACC_GATED);
            if (reading_ok(n2)) {
                acc_n2 = n2; /* a shock still counts against rest; a bad reading is no reading */
            }
        } else {
            /* specific force in the estimated earth frame (NED; at rest (0, 0, -g)) */
            om_real an = (r11 * ax + r12 * ay) + r13 * az;
            om_real ae = (r21 * ax + r22 * ay) + r23 * az;
            om_real ad = (r31 * ax + r32 * ay) + r33 * az;
            om_real ex, ey, e2, k;
            acc_n2 = n2;
            if (mode & M_CONV) {
                mode = converging_acc(f, mode, an, ae, ad, n2);
            } else {
                /* first-order low-pass; dt/tau > 1 (including tau = 0: raw readings) is 1 */
                om_real al = dt / c->acc_tau_s;
                if (!(al < OM_R(1.0))) {
                    al = OM_R(1.0);
                }
                /* A + al (a - A) as (1 - al) A + al a: the old A is ready early */
                f->acc_n = (OM_R(1.0) - al) * f->acc_n + al * an;
                f->acc_e = (OM_R(1.0) - al) * f->acc_e + al * ae;
            }
            /* earth-frame error u x (0,0,-1) = (-A_e, A_n, 0)/g: eq. (32)'s v x vhat rotated
               into the earth frame, with the low-passed horizontal specific force A */
            k = OM_R(1.0) / g;
            ex = -f->acc_e * k;
            ey = f->acc_n * k;
            e2 = ex * ex + ey * ey;
            if (e2 > OM_R(1.0) || ((mode & M_CONV) && ad > OM_R(0.0))) {
                unit_error(&ex, &ey, e2); /* more than 90 deg off, or saturated */
            }
            k = kp_a * c->k_acc;
            hx = (k * h) * ex;
            hy = (k * h) * ey;
            /* R^T e_earth = ex r1 + ey r2 (sensor frame) */
            {
                om_real bx = ex * r11 + ey * r21, by = ex * r12 + ey * r22, bz = ex * r13 + ey * r23;
                /* implied linear acceleration a - g vhat1 = a + g r3 (sensor frame), whose
                   norm is that of its earth-frame image (a_n, a_e, a_d + g) */
                om_real ldn = ad + g, gate = c->bias_gate_m_s2;
                if (!(mode & M_CONV) && !(f->mode & M_CONV) && (an * an + ae * ae) + ldn * ldn < gate * gate) {
                    k = c->k_acc;
                    ix = k * bx;
                    iy = k * by;
                    iz = k * bz;
                    acc_used = 1;
                    integ = 1;
                }
            }
        }
    }

    /* 4. magnetometer: heading only */
    if ((has & OM_HAS_MAG) && c->use_mag && !(mode & M_NOHEAD)) { /* M_NOHEAD: take_heading() */
        om_real mx = s->mag_ut.x, my = s->mag_ut.y, mz = s->mag_ut.z;
        om_real mn = (r11 * mx + r12 * my) + r13 * mz;
        om_real me = (r21 * mx + r22 * my) + r23 * mz;
        om_real md = (r31 * mx + r32 * my) + r33 * mz;
        om_real h2 = mn * mn + me * me;
        /* usable: not vertical (a vertical field has no heading). This one comparison also
           refuses a zero reading (0 > 0), NaN (comparisons fail) and infinity (h2 is then
           inf or NaN, and inf > inf fails); not_used() tells bad from gated */
        int ok = h2 > OM_R(1e-6) * (h2 + md * md);
        /* 1/|ref_h| depends on nothing of this sample: it is ready long before m_e */
        om_real mh = OM_R(0.0), irh = (mode & M_MAGREF) ? OM_R(1.0) / f->mag_ref_h : OM_R(0.0);
        if (ok) {
            mh = om_sqrt(h2);
            if (!(mode & M_CONV)) {
                if (mode & M_MAGREF) {
                    om_real rh = f->mag_ref_h, rv = f->mag_ref_v;
                    om_real dh = mh - rh, dv = md - rv, gt = c->mag_gate;
                    ok = dh * dh + dv * dv <= (gt * gt) * (rh * rh + rv * rv);
                } else if (f->rest_s >= c->rest_min_s) {
                    /* the first reference is taken at rest, where the vertical the field is
                       levelled with is the accelerometer's own: a filter started in motion
                       (its first vertical off by the linear acceleration) would learn a
                       reference that gates out every later reading. Until then every
                       usable reading corrects, ungated (as while converging) */
                    f->mag_ref_h = mh;
                    f->mag_ref_v = md;
                    mode = (uint8_t)(mode | M_MAGREF);
                }
            }
        }
        if (ok) {
            om_real sn, k;
            if (irh > OM_R(0.0) && !(mode & M_CONV)) {
                /* sin(heading error) = -m_e/|m_h|, with |m_h| the learned horizontal field
                   (the gate holds the reading within mag_gate of it): the reciprocal was
                   formed at the start, so the correction does not wait for this sample's
                   square root and division (the longest dependency of the update) */
                sn = -me * irh; /* |sn| <= |m_h|/|ref_h| <= 1 + mag_gate |ref|/|ref_h| */
            } else {
                sn = -me / mh; /* converging (raw readings) or first reading (ref = m_h) */
            }
            if (mn < OM_R(0.0)) {
                sn = me > OM_R(0.0) ? OM_R(-1.0) : OM_R(1.0); /* beyond 90 deg: saturated */
            }
            k = kp_m * c->k_mag;
            hz = (k * h) * sn;
            if (mode & M_MAGCONV) {
                /* heading converged (1 deg), judged only once the vertical is right */
                if (!(mode & M_CONV) && mn > OM_R(0.0) && om_fabs(sn) < OM_R(0.0175)) {
                    mode = (uint8_t)(mode & ~M_MAGCONV);
                }
            } else if (!(mode & M_CONV)) {
                k = c->k_mag * sn;
                ix += k * r31;
                iy += k * r32;
                iz += k * r33;
                integ = 1;
            }
            if (acc_used) {
                om_real al = dt / c->mag_tau_s;
                if (!(al < OM_R(1.0))) {
                    al = OM_R(1.0);
                }
                f->mag_ref_h += al * (mh - f->mag_ref_h);
                f->mag_ref_v += al * (md - f->mag_ref_v);
            }
        } else {
            ret = not_used(f, mx * mx + my * my + mz * mz, &f->stats.mag_rejected, OM_CGO_MAG_BAD,
                           OM_CGO_MAG_GATED);
        }
    }

    /* 5. bias integrator, eq. (32): db/dt = -k_I omega_mes, clamped (anti-windup) */
    {
        om_real bx = f->bias.x, by = f->bias.y, bz = f->bias.z;
        int changed = 0;
        if (integ) {
            om_real ki = ((mode & M_RESTED) ? c->ki_rest_rad_s2 : c->ki_rad_s2) * dt;
            bx -= ki * ix;
            by -= ki * iy;
            bz -= ki * iz;
            changed = 1;
        }
        /* 6. rest: the gyro reads the bias */
        if (has & OM_HAS_GYRO) {
            om_real rg = c->rest_gyro_rad_s, rmin = c->rest_min_s;
            /* still: |Omega_y - b| < rest_gyro and (no acc reading or ||a| - g| < rest_acc) */
            if (ux * ux + uy * uy + uz * uz < rg * rg &&
                (acc_n2 < OM_R(0.0) || in_band(acc_n2, g, c->rest_acc_m_s2))) {
                /* the bias counts as measured after 3 rest_tau of learning (95 %) */
                om_real full = rmin + OM_R(3.0) * c->rest_tau_s;
                om_real rs = f->rest_s + dt;
                rs = rs > full ? full : rs;
                f->rest_s = rs;
                if (rs >= rmin) {
                    om_real al = dt / c->rest_tau_s;
                    if (!(al < OM_R(1.0))) {
                        al = OM_R(1.0);
                    }
                    bx += al * ux;
                    by += al * uy;
                    bz += al * uz;
                    changed = 1;
                    f->flags |= OM_CGO_REST;
                    if (rs >= full) {
                        mode = (uint8_t)(mode | M_RESTED);
                    }
                }
            } else if (f->rest_s > OM_R(0.0)) {
                /* a single outlier (noise spike) costs a quarter of rest_min_s instead of
                   the whole rest; real motion fails every sample and empties the timer */
                om_real rs = f->rest_s - OM_R(0.25) * rmin;
                f->rest_s = rs > OM_R(0.0) ? rs : OM_R(0.0);
            }
        }
        if (changed) {
            om_real bm = c->bias_max_rad_s;
            /* per-axis clamp; |b|^2 <= bm^2 implies every axis is inside, the usual case */
            if (!(bx * bx + by * by + bz * bz <= bm * bm)) {
                bx = om_clamp(bx, -bm, bm);
                by = om_clamp(by, -bm, bm);
                bz = om_clamp(bz, -bm, bm);
            }
            f->bias.x = bx;
            f->bias.y = by;
            f->bias.z = bz;
        }
    }

    /* 7b. correction: q <- qp (x) exp(k_P omega_mes dt / 2), first order (|k_P omega_mes dt|
       is small), then renormalisation */
    {
        /* applied on the left, in the earth frame: (1, h_e) (x) qp = qp (x) (1, R^T h_e)
           exactly (q (x) (0, v) = (0, R v) (x) q), so the sensor-frame omega_mes of eq. (32)
           never has to be formed for the attitude (only for the bias integrator) */
        om_real nw = (qw - hx * qx) - (hy * qy + hz * qz);
        om_real nx = (qx + hx * qw) + (hy * qz - hz * qy);
        om_real ny = (qy + hy * qw) + (hz * qx - hx * qz);
        om_real nz = (qz + hz * qw) + (hx * qy - hy * qx);
        /* |n|^2 = 1 + d with |d| ~ 1e-6 per step (series and first-order terms), so
           1/sqrt(n2) = (3 - n2)/2 + O(d^2): exact in float, without a square root or a
           division; the exact form is kept for an n2 off by more than 1e-2, which only a
           corrupted state produces */
        om_real n2 = (nw * nw + nx * nx) + (ny * ny + nz * nz);
        om_real k = OM_R(1.5) - OM_R(0.5) * n2;
        if (!(n2 > OM_R(0.99) && n2 < OM_R(1.01))) {
            k = n2 > OM_R(1e-12) ? OM_R(1.0) / om_sqrt(n2) : OM_R(0.0); /* NaN fails */
        }
        if (k > OM_R(0.0)) {
            f->q.w = nw * k;
            f->q.x = nx * k;
            f->q.y = ny * k;
            f->q.z = nz * k;
        }
    }
    {
        /* the correction rotated the estimated earth frame by w dt = 2 h_e: rotate the stored
           low-passed specific force A = (acc_n, acc_e, -g) with it (A += w dt x A), so that
           the same tilt is not corrected twice */
        om_real an = f->acc_n, ae = f->acc_e;
        f->acc_n = an - OM_R(2.0) * (g * hy + hz * ae);
        f->acc_e = ae + OM_R(2.0) * (g * hx + hz * an);
    }
    if (has & OM_HAS_GYRO) {
        f->t_prev_us = s->t_us;
    }
    f->mode = mode;
    if (mode & (M_CONV | M_MAGCONV)) {
        f->flags |= OM_CGO_CONVERGING;
    }
    return ret;
}

/* The heading of a start without a field (try_init, M_NOHEAD), from the first usable
   reading, after step() has run on the sample without it: TRIAD with the vertical of the
   estimate kept (gravity trusted; om_quat_from_acc_mag, which try_init links anyway),
   exactly, however far off. The earth-frame low-pass, referred to the old heading, starts
   again. Not inlined, and called from om_cgo_update(), not from step(): its call tree then
   does not stack on step()'s frame (worst-case stack, as start()). A field along the
   vertical gives no heading: the next reading is tried. */
static OM_NOINLINE void take_heading(om_cgo *f, const om_imu_sample *s)
{
    om_quat q = f->q, t;
    /* up in the sensor frame: minus the third row of R(q) (om_attobs_up(); written out here,
       because calling it links om_attobs into the CGO: +6 B of flash on Cortex-M4F, +80 B on
       RV32IMAC) */
    om_vec3 up = om_v3(OM_R(2.0) * (q.w * q.y - q.x * q.z), OM_R(-2.0) * (q.y * q.z + q.w * q.x),
                       OM_R(2.0) * (q.x * q.x + q.y * q.y) - OM_R(1.0));
    if ((s->has & OM_HAS_MAG) && reading_ok(om_v3_dot(s->mag_ut, s->mag_ut)) &&
        om_quat_from_acc_mag(up, &s->mag_ut, &t) == OM_OK) {
        f->q = t;
        f->acc_n = f->acc_e = OM_R(0.0);
        f->mode = (uint8_t)(f->mode & ~M_NOHEAD);
    }
}

/* step(), then take_heading() unless the sample was refused; a function of its own so that
   om_cgo_update() ends in tail calls and keeps no frame on the common path */
static OM_NOINLINE om_status step_take_heading(om_cgo *f, const om_imu_sample *s)
{
    om_status st = step(f, s);
    if (st != OM_E_INPUT) {
        take_heading(f, s);
    }
    return st;
}

om_status om_cgo_update(om_cgo *f, const om_imu_sample *s)
{
    if (f == NULL || s == NULL || f->cfg == NULL) {
        return OM_E_ARG;
    }
    f->flags = 0u;
    /* 1. whole-sample checks (state untouched on refusal) */
    if (gyro_bad(s)) {
        return refuse(f);
    }
    if ((f->mode & (M_INIT | M_TIME)) != (M_INIT | M_TIME)) {
        return start(f, s);
    }
    if (f->mode & M_NOHEAD) {
        return step_take_heading(f, s);
    }
    return step(f, s);
}

om_quat om_cgo_get_quat(const om_cgo *f)
{
    if (f == NULL || f->cfg == NULL) {
        return om_quat_identity();
    }
    return om_quat_from_ned(f->q, f->cfg->frame);
}

om_vec3 om_cgo_get_bias(const om_cgo *f)
{
    if (f == NULL) {
        return om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    }
    return f->bias;
}

uint32_t om_cgo_get_flags(const om_cgo *f) { return f == NULL ? 0u : (uint32_t)f->flags; }

om_cgo_stats om_cgo_get_stats(const om_cgo *f)
{
    om_cgo_stats z = {0u, 0u, 0u};
    return f == NULL ? z : f->stats;
}

int om_cgo_is_initialised(const om_cgo *f) { return f != NULL && (f->mode & M_INIT) != 0u; }
