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
 *     Gate: (|m_h|, m_d) must lie within mag_gate |ref| of the learned reference field
 *     (ref_h, ref_v); the reference is learned with time constant mag_tau_s from readings
 *     used while the accelerometer is also trusted (the field's dip needs a good vertical).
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
 *     its 4th-order series (|theta| <= 0.5 rad; exact sin/cos beyond, a rare branch);
 *     steps 2-6 then use qp; (b) correction q = qp (x) exp(k_P omega_mes dt / 2) to first
 *     order, then one renormalisation.
 *
 * Initial convergence: after initialisation or set_quat the gains are multiplied by
 * kp_boost and raw readings are used (no low-pass), until one accelerometer reading agrees
 * with the estimate within ~3 deg; beyond 90 deg of error the correction is unit-length so
 * that even 180 deg converges in a few seconds. The heading gain stays boosted until the
 * heading error is below ~6 deg. The bias integrator is frozen meanwhile (anti-windup).
 *
 * Fixed point: every per-update operation is a multiply-add, a comparison, a square root
 * (|a|, |m_h|, |q|) or a reciprocal; no atan2/acos/exp per update. Stack: a few dozen
 * scalars; no arrays.
 */
#include "openmotion/om_cgo.h"
#include "openmotion/om_math.h"

/* private mode bits */
#define M_INIT     0x01u /* attitude valid */
#define M_TIME     0x02u /* t_prev_us valid */
#define M_CONV     0x04u /* converging: boosted gains, acc norm test only */
#define M_MAGREF   0x10u /* mag_ref_h/v valid */
#define M_MAGCONV  0x20u /* heading converging: boosted heading gain */
#define M_RESTED   0x40u /* the bias has been measured at rest at least once */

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

static int pos_finite(om_real v) { return om_isfinite(v) && v > OM_R(0.0); }
static int nonneg_finite(om_real v) { return om_isfinite(v) && v >= OM_R(0.0); }

om_status om_cgo_init(om_cgo *f, const om_cgo_config *cfg)
{
    if (f == NULL || cfg == NULL) {
        return OM_E_ARG;
    }
    if ((cfg->frame != OM_FRAME_NED && cfg->frame != OM_FRAME_ENU) || (cfg->use_mag != 0 && cfg->use_mag != 1) ||
        !nonneg_finite(cfg->kp_rad_s) || !nonneg_finite(cfg->ki_rad_s2) || !nonneg_finite(cfg->k_acc) ||
        !nonneg_finite(cfg->k_mag) || !(om_isfinite(cfg->kp_boost) && cfg->kp_boost >= OM_R(1.0)) ||
        !pos_finite(cfg->gravity_m_s2) || !pos_finite(cfg->acc_gate_m_s2) ||
        !pos_finite(cfg->mag_gate) || !pos_finite(cfg->mag_tau_s) || !nonneg_finite(cfg->rest_gyro_rad_s) ||
        !nonneg_finite(cfg->rest_acc_m_s2) || !pos_finite(cfg->rest_min_s) || !pos_finite(cfg->rest_tau_s) ||
        !pos_finite(cfg->bias_max_rad_s) || !pos_finite(cfg->max_dt_s) || !nonneg_finite(cfg->ki_rest_rad_s2) || !pos_finite(cfg->bias_gate_m_s2) || !nonneg_finite(cfg->acc_tau_s)) {
        return OM_E_ARG;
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
    om_real n2;
    if (f == NULL || f->cfg == NULL || !om_quat_isfinite(q)) {
        return OM_E_ARG;
    }
    n2 = om_quat_dot(q, q);
    if (!om_isfinite(n2) || !(n2 > OM_R(1e-12))) {
        return OM_E_ARG;
    }
    f->q = om_quat_to_ned(om_quat_normalize(q), f->cfg->frame);
    f->mode = (uint8_t)(f->mode | M_INIT | M_CONV | M_MAGCONV);
    return OM_OK;
}

/* |v|^2 = n2 within (g - w, g + w) */
static inline int in_band(om_real n2, om_real g, om_real w)
{
    om_real lo = g - w, hi = g + w;
    return n2 < hi * hi && (lo <= OM_R(0.0) || n2 > lo * lo);
}

/* a reading is usable when finite with a finite, non-zero squared norm */
static inline int reading_ok(om_vec3 v, om_real *n2)
{
    if (!om_v3_isfinite(v)) {
        return 0;
    }
    *n2 = om_v3_dot(v, v);
    return om_isfinite(*n2) && *n2 > OM_R(1e-20);
}

static om_status try_init(om_cgo *f, const om_imu_sample *s)
{
    const om_cgo_config *c = f->cfg;
    om_real n2;
    om_quat q;
    om_status st;
    if (!(s->has & OM_HAS_ACC) || !reading_ok(s->acc_m_s2, &n2)) {
        return OM_E_NODATA;
    }
    if (c->use_mag) {
        if (!(s->has & OM_HAS_MAG) || !reading_ok(s->mag_ut, &n2)) {
            return OM_E_NODATA;
        }
        st = om_quat_from_acc_mag(s->acc_m_s2, &s->mag_ut, &q);
    } else {
        st = om_quat_from_acc_mag(s->acc_m_s2, NULL, &q);
    }
    if (st != OM_OK && st != OM_PARTIAL) {
        return OM_E_NODATA;
    }
    f->q = q;
    f->t_prev_us = s->t_us;
    f->mode = (uint8_t)(f->mode | M_INIT | M_TIME | M_CONV | M_MAGCONV);
    f->flags = OM_CGO_INITIALISED | OM_CGO_CONVERGING;
    return OM_OK;
}

om_status om_cgo_update(om_cgo *f, const om_imu_sample *s)
{
    const om_cgo_config *c;
    om_status ret = OM_OK;
    om_vec3 r1, r2, r3, w, corr, integ;
    om_real dt = OM_R(0.0), qw, qx, qy, qz, kp_a, kp_m;
    int acc_still = 1; /* ||a| - g| < rest_acc, or no acc reading in this sample */
    om_real ecorr_x = OM_R(0.0), ecorr_y = OM_R(0.0), ecorr_z = OM_R(0.0);
    int has_g, acc_used = 0;
    uint8_t mode;
    om_quat qp;

    if (f == NULL || s == NULL || f->cfg == NULL) {
        return OM_E_ARG;
    }
    c = f->cfg;
    f->flags = 0u;
    has_g = (s->has & OM_HAS_GYRO) != 0u;
    w = s->gyro_rad_s;

    /* 1. whole-sample checks: state untouched on refusal */
    if (has_g && (!om_v3_isfinite(w) || !(om_fabs(w.x) < GYRO_ABSURD_RAD_S) || !(om_fabs(w.y) < GYRO_ABSURD_RAD_S) ||
                  !(om_fabs(w.z) < GYRO_ABSURD_RAD_S))) {
        f->flags = OM_CGO_INPUT_REJECTED;
        count(&f->stats.input_rejected);
        return OM_E_INPUT;
    }
    if (!(f->mode & M_INIT)) {
        return try_init(f, s);
    }
    if (!(f->mode & M_TIME)) {
        /* attitude given by set_quat: this sample starts the clock */
        f->t_prev_us = s->t_us;
        f->mode = (uint8_t)(f->mode | M_TIME);
        return OM_OK;
    }
    {
        uint32_t du = s->t_us - f->t_prev_us; /* modular: wraps are fine, backwards is huge */
        om_real d = (om_real)du * OM_R(1e-6);
        int bad = (du == 0u) || !(d <= c->max_dt_s);
        if (has_g) {
            if (bad) {
                f->t_prev_us = s->t_us; /* timing restarts */
                f->flags = OM_CGO_INPUT_REJECTED;
                count(&f->stats.input_rejected);
                return OM_E_INPUT;
            }
            dt = d;
        } else if (!bad) {
            dt = d; /* correction-only sample: no propagation, the clock is not advanced */
        }
    }

    mode = f->mode;
    kp_a = c->kp_rad_s * ((mode & M_CONV) ? c->kp_boost : OM_R(1.0));
    kp_m = c->kp_rad_s * ((mode & (M_CONV | M_MAGCONV)) ? c->kp_boost : OM_R(1.0));

    /* 7a. prediction with the gyro first, so that the readings of this sample are compared
       with the attitude at this sample's time (not one step behind):
       qp = q (x) exp(theta / 2), theta = (Omega_y - b) dt */
    qp = f->q;
    if (has_g) {
        om_vec3 th = om_v3_scale(om_v3_sub(w, f->bias), dt);
        om_real t2 = om_v3_dot(th, th);
        om_quat dq;
        if (t2 <= OM_R(0.25)) {
            /* cos(t/2) and sin(t/2)/t by their series: error < t^6/46080 <= 3e-7 */
            om_real cs = OM_R(1.0) - t2 * (OM_R(0.125) - t2 * (OM_R(1.0) / OM_R(384.0)));
            om_real sn = OM_R(0.5) - t2 * (OM_R(1.0) / OM_R(48.0) - t2 * (OM_R(1.0) / OM_R(3840.0)));
            dq = om_q(cs, th.x * sn, th.y * sn, th.z * sn);
        } else {
            dq = om_quat_from_rotvec(th);
        }
        qp = om_quat_mul(qp, dq); /* unit to ~3e-7; renormalised with the correction below */
    }

    /* 2. rows of R(qp): north, east, down in the sensor frame */
    qw = qp.w; qx = qp.x; qy = qp.y; qz = qp.z;
    r1 = om_v3(OM_R(1.0) - OM_R(2.0) * (qy * qy + qz * qz), OM_R(2.0) * (qx * qy - qw * qz),
               OM_R(2.0) * (qx * qz + qw * qy));
    r2 = om_v3(OM_R(2.0) * (qx * qy + qw * qz), OM_R(1.0) - OM_R(2.0) * (qx * qx + qz * qz),
               OM_R(2.0) * (qy * qz - qw * qx));
    r3 = om_v3(OM_R(2.0) * (qx * qz - qw * qy), OM_R(2.0) * (qy * qz + qw * qx),
               OM_R(1.0) - OM_R(2.0) * (qx * qx + qy * qy));
    corr = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    integ = corr;

    /* 3. gravity direction */
    if (s->has & OM_HAS_ACC) {
        om_vec3 a = s->acc_m_s2;
        om_real n2;
        if (!reading_ok(a, &n2)) {
            f->flags |= OM_CGO_ACC_BAD;
            count(&f->stats.acc_rejected);
            ret = OM_PARTIAL;
        } else {
            om_real g = c->gravity_m_s2;
            /* ||a| - g| < gate  <=>  (g - gate)^2 < |a|^2 < (g + gate)^2 (no square root) */
            int use = in_band(n2, g, c->acc_gate_m_s2) || (mode & M_CONV);
            acc_still = in_band(n2, g, c->rest_acc_m_s2);
            /* specific force in the estimated earth frame (NED; at rest (0, 0, -g)) */
            om_real an = om_v3_dot(r1, a), ae = om_v3_dot(r2, a), ad = om_v3_dot(r3, a);
            om_real ex, ey, e2, k;
            if (!use) {
                /* a shock: not fed to the low-pass, whose memory still corrects below */
                f->flags |= OM_CGO_ACC_GATED;
                count(&f->stats.acc_rejected);
                ret = OM_PARTIAL;
            } else if (mode & M_CONV) {
                /* converged once the reading agrees within CONV_DONE_CHORD */
                om_real na = om_sqrt(n2);
                om_real ch = (an * an + ae * ae + (ad + na) * (ad + na)) / n2;
                f->acc_n = an;
                f->acc_e = ae;
                if (ch < CONV_DONE_CHORD * CONV_DONE_CHORD) {
                    mode = (uint8_t)(mode & ~M_CONV);
                }
            } else {
                om_real al = c->acc_tau_s > OM_R(0.0) ? om_clamp(dt / c->acc_tau_s, OM_R(0.0), OM_R(1.0))
                                                      : OM_R(1.0);
                f->acc_n += al * (an - f->acc_n);
                f->acc_e += al * (ae - f->acc_e);
            }
            /* earth-frame error u x (0,0,-1) = (-A_e, A_n, 0)/g: eq. (32)'s v x vhat rotated
               into the earth frame, with the low-passed horizontal specific force A */
            k = OM_R(1.0) / g;
            ex = -f->acc_e * k;
            ey = f->acc_n * k;
            e2 = ex * ex + ey * ey;
            if (((mode & M_CONV) && ad > OM_R(0.0)) || e2 > OM_R(1.0)) {
                /* more than 90 deg off, or saturated: unit-length correction */
                if (e2 > OM_R(1e-12)) {
                    k = OM_R(1.0) / om_sqrt(e2);
                    ex *= k;
                    ey *= k;
                } else {
                    ex = OM_R(1.0);
                }
            }
            ecorr_x = kp_a * c->k_acc * ex;
            ecorr_y = kp_a * c->k_acc * ey;
            {
                om_vec3 e = om_v3_add(om_v3_scale(r1, ex), om_v3_scale(r2, ey)); /* R^T e_earth */
                corr = om_v3_scale(e, kp_a * c->k_acc);
                /* implied linear acceleration a - g vhat1 = a + g r3 (sensor frame) */
                om_vec3 lin = om_v3_add(a, om_v3_scale(r3, g));
                if (use && !(mode & M_CONV) && !(f->mode & M_CONV) &&
                    om_v3_dot(lin, lin) < c->bias_gate_m_s2 * c->bias_gate_m_s2) {
                    integ = om_v3_scale(e, c->k_acc);
                    acc_used = 1;
                }
            }
        }
    }

    /* 4. magnetometer: heading only */
    if (c->use_mag && (s->has & OM_HAS_MAG)) {
        om_vec3 m = s->mag_ut;
        om_real n2;
        if (!reading_ok(m, &n2)) {
            f->flags |= OM_CGO_MAG_BAD;
            count(&f->stats.mag_rejected);
            ret = OM_PARTIAL;
        } else {
            om_real mn = om_v3_dot(r1, m), me = om_v3_dot(r2, m), md = om_v3_dot(r3, m);
            om_real h2 = mn * mn + me * me;
            int ok = h2 > OM_R(1e-6) * n2; /* a vertical field has no heading information */
            om_real mh = OM_R(0.0);
            if (ok) {
                mh = om_sqrt(h2);
                if (!(mode & M_CONV)) {
                    if (!(mode & M_MAGREF)) {
                        f->mag_ref_h = mh;
                        f->mag_ref_v = md;
                        mode = (uint8_t)(mode | M_MAGREF);
                    } else {
                        om_real dh = mh - f->mag_ref_h, dv = md - f->mag_ref_v;
                        om_real r2n = f->mag_ref_h * f->mag_ref_h + f->mag_ref_v * f->mag_ref_v;
                        ok = dh * dh + dv * dv <= c->mag_gate * c->mag_gate * r2n;
                    }
                }
            }
            if (ok) {
                om_real sn = -me / mh; /* sin(heading error) */
                if (mn < OM_R(0.0)) {
                    sn = me > OM_R(0.0) ? OM_R(-1.0) : OM_R(1.0);
                }
                corr = om_v3_add(corr, om_v3_scale(r3, kp_m * c->k_mag * sn));
                ecorr_z = kp_m * c->k_mag * sn;
                if (mode & M_MAGCONV) {
                    /* heading converged (1 deg), judged only once the vertical is right */
                    if (!(mode & M_CONV) && mn > OM_R(0.0) && om_fabs(sn) < OM_R(0.0175)) {
                        mode = (uint8_t)(mode & ~M_MAGCONV);
                    }
                } else if (!(mode & M_CONV)) {
                    integ = om_v3_add(integ, om_v3_scale(r3, c->k_mag * sn));
                }
                if (acc_used) {
                    om_real al = om_clamp(dt / c->mag_tau_s, OM_R(0.0), OM_R(1.0));
                    f->mag_ref_h += al * (mh - f->mag_ref_h);
                    f->mag_ref_v += al * (md - f->mag_ref_v);
                }
            } else {
                f->flags |= OM_CGO_MAG_GATED;
                count(&f->stats.mag_rejected);
                ret = OM_PARTIAL;
            }
        }
    }

    /* 5. bias integrator, eq. (32): db/dt = -k_I omega_mes, clamped (anti-windup) */
    {
        om_real bm = c->bias_max_rad_s;
        om_real ki = (mode & M_RESTED) ? c->ki_rest_rad_s2 : c->ki_rad_s2;
        om_vec3 b = om_v3_sub(f->bias, om_v3_scale(integ, ki * dt));
        /* 6. rest: the gyro reads the bias */
        if (has_g) {
            om_vec3 u = om_v3_sub(w, f->bias);
            int still = om_v3_dot(u, u) < c->rest_gyro_rad_s * c->rest_gyro_rad_s &&
                        acc_still;
            /* the bias counts as measured after 3 rest_tau of learning (95 %) */
            om_real full = c->rest_min_s + OM_R(3.0) * c->rest_tau_s;
            /* a single outlier (noise spike) costs a quarter of rest_min_s instead of the
               whole rest; real motion fails every sample and empties the timer at once */
            f->rest_s = om_clamp(still ? f->rest_s + dt : f->rest_s - OM_R(0.25) * c->rest_min_s, OM_R(0.0), full);
            if (still && f->rest_s >= c->rest_min_s) {
                om_real al = om_clamp(dt / c->rest_tau_s, OM_R(0.0), OM_R(1.0));
                b = om_v3_add(b, om_v3_scale(u, al));
                f->flags |= OM_CGO_REST;
                if (f->rest_s >= full) {
                    mode = (uint8_t)(mode | M_RESTED);
                }
            }
        }
        b.x = om_clamp(b.x, -bm, bm);
        b.y = om_clamp(b.y, -bm, bm);
        b.z = om_clamp(b.z, -bm, bm);
        f->bias = b;
    }

    /* 7b. correction: q <- q (x) exp(k_P omega_mes dt / 2), first order (|k_P omega_mes dt|
       is small), then renormalisation */
    {
        om_vec3 h = om_v3_scale(corr, OM_R(0.5) * dt);
        om_quat p = qp;
        om_quat qn = om_q(p.w - p.x * h.x - p.y * h.y - p.z * h.z, p.x + p.w * h.x + p.y * h.z - p.z * h.y,
                          p.y + p.w * h.y - p.x * h.z + p.z * h.x, p.z + p.w * h.z + p.x * h.y - p.y * h.x);
        om_real n2 = om_quat_dot(qn, qn);
        if (om_isfinite(n2) && n2 > OM_R(1e-12)) {
            om_real k = OM_R(1.0) / om_sqrt(n2);
            f->q = om_q(qn.w * k, qn.x * k, qn.y * k, qn.z * k);
        }
    }
    {
        /* the correction rotated the estimated earth frame by w = ecorr dt: rotate the stored
           low-passed specific force A = (acc_n, acc_e, -g) with it (A += w x A), so that the
           same tilt is not corrected twice */
        om_real g = c->gravity_m_s2, an = f->acc_n, ae = f->acc_e;
        f->acc_n = an - (g * ecorr_y + ecorr_z * ae) * dt;
        f->acc_e = ae + (g * ecorr_x + ecorr_z * an) * dt;
    }
    if (has_g) {
        f->t_prev_us = s->t_us;
    }
    f->mode = mode;
    if (mode & (M_CONV | M_MAGCONV)) {
        f->flags |= OM_CGO_CONVERGING;
    }
    return ret;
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
