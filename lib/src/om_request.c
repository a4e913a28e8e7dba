/* om_request.c - REQUEST (Bar-Itzhack 1996) and QUEST (Shuster & Oh 1981).
 *
 * Notation (paper section 4.2.3, Shuster's): B = sum_i a_i b_i r_i^T with b_i the sensor
 * vector and r_i the earth vector, both unit; sigma = tr B, S = B + B^T,
 * z = sum_i a_i b_i x r_i = (B23 - B32, B31 - B13, B12 - B21)   (eq. 15);
 * K = [[S - sigma I, z], [z^T, sigma]] in the paper's vector-first order (eq. 14). The
 * paper's vector-first q_bar = (v, w) of K's top eigenvector is the Hamilton scalar-first
 * sensor-to-earth q = (w, v) of this library (see om_quat_to_paper), so no sign flips.
 *
 * Propagation: with q_new = q_old (x) dq (body rotation over dt) every earlier observation
 * seen in the new sensor frame is R(dq)^T b, so B <- R(dq)^T B. Because K is linear in B,
 * this is exactly the REQUEST step K <- Phi K Phi^T with Phi = [dq]_R (right-multiplication
 * matrix); keeping the 3x3 B instead of the 4x4 K costs 27 multiplications instead of 128.
 * (test_request checks the equivalence numerically.)
 */
#include "openmotion/om_request.h"

#include "openmotion/om_math.h"

#define NMAX_QUEST 16

/* ---- QUEST core ---------------------------------------------------------------------- */

/* Quantities of Shuster's characteristic polynomial for one profile matrix */
typedef struct quest_terms {
    om_real sigma, kappa, delta;
    om_real s[3][3];
    om_vec3 z, sz;
} quest_terms;

static void terms_from_b(om_real b[3][3], quest_terms *t)
{
    om_real(*s)[3] = t->s;
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            s[i][j] = b[i][j] + b[j][i];
        }
    }
    t->sigma = b[0][0] + b[1][1] + b[2][2];
    t->z = om_v3(b[1][2] - b[2][1], b[2][0] - b[0][2], b[0][1] - b[1][0]);
    t->kappa = (s[1][1] * s[2][2] - s[1][2] * s[1][2]) + (s[0][0] * s[2][2] - s[0][2] * s[0][2]) +
               (s[0][0] * s[1][1] - s[0][1] * s[0][1]);
    t->delta = s[0][0] * (s[1][1] * s[2][2] - s[1][2] * s[2][1]) - s[0][1] * (s[1][0] * s[2][2] - s[1][2] * s[2][0]) +
               s[0][2] * (s[1][0] * s[2][1] - s[1][1] * s[2][0]);
    t->sz = om_v3(s[0][0] * t->z.x + s[0][1] * t->z.y + s[0][2] * t->z.z,
                  s[1][0] * t->z.x + s[1][1] * t->z.y + s[1][2] * t->z.z,
                  s[2][0] * t->z.x + s[2][1] * t->z.y + s[2][2] * t->z.z);
}

/* Newton-Raphson on lambda^4 - (a+b) lambda^2 - c lambda + (ab + c sigma - d) = 0 from lam0.
 * Returns 0 when it converged to a finite root. */
static int quest_newton(const quest_terms *t, om_real lam0, int max_iter, om_real *lam_out)
{
    om_real zz = om_v3_dot(t->z, t->z);
    om_real a = t->sigma * t->sigma - t->kappa;
    om_real bb = t->sigma * t->sigma + zz;
    om_real c = t->delta + om_v3_dot(t->z, t->sz);
    om_real d = om_v3_dot(t->sz, t->sz);
    om_real k0 = a * bb + c * t->sigma - d;
    om_real lam = lam0;
    const om_real tol = OM_REAL_IS_DOUBLE ? OM_R(1e-12) : OM_R(1e-6);
    int i;
    for (i = 0; i < max_iter; i++) {
        om_real l2 = lam * lam;
        om_real f = (l2 - (a + bb)) * l2 - c * lam + k0;
        om_real fp = OM_R(4.0) * l2 * lam - OM_R(2.0) * (a + bb) * lam - c;
        om_real step;
        if (!(om_fabs(fp) > OM_R(1e-12))) {
            return -1;
        }
        step = f / fp;
        lam -= step;
        if (!om_isfinite(lam)) {
            return -1;
        }
        if (om_fabs(step) <= tol * (OM_R(1.0) + om_fabs(lam))) {
            *lam_out = lam;
            return 0;
        }
    }
    return -1;
}

/* Shuster's optimal quaternion for a given lambda: x = (alpha I + beta S + S^2) z,
 * gamma = (lambda + sigma) alpha - Delta; q_bar = (x, gamma). Unnormalised. */
static om_quat quest_vector(const quest_terms *t, om_real lam)
{
    om_real alpha = lam * lam - t->sigma * t->sigma + t->kappa;
    om_real beta = lam - t->sigma;
    om_real gamma = (lam + t->sigma) * alpha - t->delta;
    const om_real(*s)[3] = t->s;
    om_vec3 ssz = om_v3(s[0][0] * t->sz.x + s[0][1] * t->sz.y + s[0][2] * t->sz.z,
                        s[1][0] * t->sz.x + s[1][1] * t->sz.y + s[1][2] * t->sz.z,
                        s[2][0] * t->sz.x + s[2][1] * t->sz.y + s[2][2] * t->sz.z);
    om_vec3 x = om_v3_add(om_v3_add(om_v3_scale(t->z, alpha), om_v3_scale(t->sz, beta)), ssz);
    return om_q(gamma, x.x, x.y, x.z);
}

/* Cyclic Jacobi eigen-solver for the symmetric 4x4 K: the robust fallback. Returns the
 * eigenvector of the largest eigenvalue (scalar-first order) and the eigenvalue. */
static om_quat jacobi_top(om_real k[4][4], om_real *lam_out)
{
    om_real v[4][4];
    int i, j, p, q, sweep;
    for (i = 0; i < 4; i++) {
        for (j = 0; j < 4; j++) {
            v[i][j] = i == j ? OM_R(1.0) : OM_R(0.0);
        }
    }
    for (sweep = 0; sweep < 12; sweep++) {
        om_real off = OM_R(0.0);
        for (p = 0; p < 4; p++) {
            for (q = p + 1; q < 4; q++) {
                off += k[p][q] * k[p][q];
            }
        }
        if (!(off > OM_R(1e-30))) {
            break;
        }
        for (p = 0; p < 4; p++) {
            for (q = p + 1; q < 4; q++) {
                om_real theta, tt, c, s;
                if (om_fabs(k[p][q]) < OM_R(1e-30)) {
                    continue;
                }
                theta = (k[q][q] - k[p][p]) / (OM_R(2.0) * k[p][q]);
                tt = (theta >= OM_R(0.0) ? OM_R(1.0) : OM_R(-1.0)) / (om_fabs(theta) + om_sqrt(theta * theta + OM_R(1.0)));
                c = OM_R(1.0) / om_sqrt(tt * tt + OM_R(1.0));
                s = tt * c;
                for (i = 0; i < 4; i++) {
                    om_real kip = k[i][p], kiq = k[i][q];
                    k[i][p] = c * kip - s * kiq;
                    k[i][q] = s * kip + c * kiq;
                }
                for (i = 0; i < 4; i++) {
                    om_real kpi = k[p][i], kqi = k[q][i];
                    k[p][i] = c * kpi - s * kqi;
                    k[q][i] = s * kpi + c * kqi;
                }
                for (i = 0; i < 4; i++) {
                    om_real vip = v[i][p], viq = v[i][q];
                    v[i][p] = c * vip - s * viq;
                    v[i][q] = s * vip + c * viq;
                }
            }
        }
    }
    j = 0;
    for (i = 1; i < 4; i++) {
        if (k[i][i] > k[j][j]) {
            j = i;
        }
    }
    *lam_out = k[j][j];
    return om_q(v[0][j], v[1][j], v[2][j], v[3][j]);
}

static void k_from_b(om_real b[3][3], om_real k[4][4])
{
    quest_terms t;
    int i, j;
    terms_from_b(b, &t);
    k[0][0] = t.sigma;
    k[0][1] = k[1][0] = t.z.x;
    k[0][2] = k[2][0] = t.z.y;
    k[0][3] = k[3][0] = t.z.z;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            k[i + 1][j + 1] = t.s[i][j] - (i == j ? t.sigma : OM_R(0.0));
        }
    }
}

void om_request_k_from_b(const om_mat3 *b, om_real k[4][4])
{
    om_real bb[3][3];
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            bb[i][j] = b->m[i][j];
        }
    }
    k_from_b(bb, k);
}

/* Rotating the earth frame by 180 deg about axis i (r' = T_i r) negates B's columns j != i.
 * The solution q' = t_i (x) q, t_i = (0, e_i). */
static void rotate_b(om_real b[3][3], int axis, om_real out[3][3])
{
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            out[i][j] = j == axis ? b[i][j] : -b[i][j];
        }
    }
}

static om_quat unrotate(om_quat qp, int axis)
{
    om_quat ti = om_q(OM_R(0.0), axis == 0 ? OM_R(-1.0) : OM_R(0.0), axis == 1 ? OM_R(-1.0) : OM_R(0.0),
                      axis == 2 ? OM_R(-1.0) : OM_R(0.0));
    return om_quat_mul(ti, qp);
}

/* Largest-eigenvalue quaternion of K(B), B with weights summing to ~1.
 * *axis (in/out): the earth-frame 180 deg turn the solution is computed in (-1 none, 0..2 about
 * x, y, z). Shuster's method of sequential rotations: near 180 deg gamma -> 0 and x -> 0
 * together, so the problem is solved in a frame turned 180 deg about the axis that makes
 * gamma largest. A recursive filter keeps the turn while it works (one solve per step) and
 * re-chooses it only when the attitude in the turned frame approaches 180 deg again.
 * rc: 0 ok, 1 ok via the Jacobi fallback (lambda only), -1 degenerate; *switched = 1 when
 * the turn changed. */
static int quest_solve_b(om_real b[3][3], om_real lam0, int max_iter, om_quat *q_out, om_real *lam_out, int *axis,
                         int *switched)
{
    quest_terms t;
    om_real lam;
    om_quat v;
    om_real n2, ratio;
    om_real br[3][3];
    int fallback = 0;
    /* below this the eigenvector is not determined: |(gamma, x)| is a product of eigen-gaps;
     * float rounding of x and gamma is ~1e-7 of O(1) terms */
    const om_real degen = OM_REAL_IS_DOUBLE ? OM_R(1e-12) : OM_R(1e-4);

    *switched = 0;
    /* lambda is the same in every turned frame (K' = T K T^T is similar to K): solve for it in
     * the frame in use, whose terms also give the eigenvector */
    if (*axis >= 0) {
        rotate_b(b, *axis, br);
        terms_from_b(br, &t);
    } else {
        terms_from_b(b, &t);
    }
    if (quest_newton(&t, lam0, max_iter, &lam) != 0) {
        om_real k[4][4];
        k_from_b(b, k);
        (void)jacobi_top(k, &lam);
        if (!om_isfinite(lam)) {
            return -1;
        }
        fallback = 1;
    }
    v = quest_vector(&t, lam);
    n2 = om_quat_dot(v, v);
    ratio = n2 > OM_R(0.0) ? v.w * v.w / n2 : OM_R(0.0);
    /* w^2 < 0.1: more than ~140 deg from the frame in use: pick the best of the four frames */
    if (ratio < OM_R(0.1) || n2 < degen * degen) {
        int a, best_axis = *axis;
        om_quat best = v;
        om_real best_n2 = n2, best_ratio = ratio;
        for (a = -1; a < 3; a++) {
            quest_terms tr;
            om_quat vr;
            om_real nr2, rr;
            if (a == *axis) {
                continue;
            }
            if (a >= 0) {
                rotate_b(b, a, br);
                terms_from_b(br, &tr);
            } else {
                terms_from_b(b, &tr);
            }
            vr = quest_vector(&tr, lam);
            nr2 = om_quat_dot(vr, vr);
            rr = nr2 > OM_R(0.0) ? vr.w * vr.w / nr2 : OM_R(0.0);
            if (nr2 > degen * degen && (rr > best_ratio || best_n2 < degen * degen)) {
                best_ratio = rr;
                best_axis = a;
                best = vr;
                best_n2 = nr2;
            }
        }
        if (best_axis != *axis) {
            *switched = 1;
            *axis = best_axis;
        }
        v = best;
        n2 = best_n2;
    }
    if (!(n2 >= degen * degen) || !om_isfinite(n2)) {
        return -1;
    }
    v = om_quat_normalize(v);
    if (*axis >= 0) {
        v = unrotate(v, *axis);
    }
    *q_out = om_quat_canonical(v);
    *lam_out = lam;
    return fallback;
}

om_status om_quest_solve(const om_vec3 *b, const om_vec3 *r, const om_real *w, int n, om_quat *q, om_real *lambda_out)
{
    om_real bm[3][3] = {{OM_R(0.0)}};
    om_real wsum = OM_R(0.0), lam;
    int i, axis = -1, sw, rc;
    if (b == NULL || r == NULL || w == NULL || q == NULL || n < 1 || n > NMAX_QUEST) {
        return OM_E_ARG;
    }
    for (i = 0; i < n; i++) {
        if (!om_isfinite(w[i]) || !(w[i] > OM_R(0.0))) {
            return OM_E_ARG;
        }
        wsum += w[i];
    }
    for (i = 0; i < n; i++) {
        om_vec3 bu, ru;
        om_real a = w[i] / wsum;
        if (om_v3_normalize(b[i], OM_R(0.0), &bu) != OM_OK || om_v3_normalize(r[i], OM_R(0.0), &ru) != OM_OK) {
            return OM_E_DEGENERATE;
        }
        bm[0][0] += a * bu.x * ru.x; bm[0][1] += a * bu.x * ru.y; bm[0][2] += a * bu.x * ru.z;
        bm[1][0] += a * bu.y * ru.x; bm[1][1] += a * bu.y * ru.y; bm[1][2] += a * bu.y * ru.z;
        bm[2][0] += a * bu.z * ru.x; bm[2][1] += a * bu.z * ru.y; bm[2][2] += a * bu.z * ru.z;
    }
    rc = quest_solve_b(bm, OM_R(1.0), 20, q, &lam, &axis, &sw);
    if (rc < 0) {
        return OM_E_DEGENERATE;
    }
    if (lambda_out != NULL) {
        *lambda_out = lam;
    }
    return OM_OK;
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

static int config_ok(const om_request_config *c)
{
    return (c->frame == OM_FRAME_NED || c->frame == OM_FRAME_ENU) && (c->use_mag == 0 || c->use_mag == 1) &&
           c->memory_s > OM_R(0.0) && c->memory_s < OM_R(1e4) && c->weight_acc > OM_R(0.0) && c->weight_acc <= OM_R(1.0) &&
           c->weight_mag > OM_R(0.0) && c->weight_mag <= OM_R(1.0) && c->acc_lp_tau_s >= OM_R(0.0) && c->init_s >= OM_R(0.0) && c->acc_gate_m_s2 > OM_R(0.0) &&
           c->mag_gate_rel > OM_R(0.0) && c->mag_dip_gate_rad > OM_R(0.0) && c->field_tau_s > OM_R(0.0) &&
           (c->estimate_bias == 0 || c->estimate_bias == 1) && c->rest_gyro_rad_s > OM_R(0.0) &&
           c->rest_acc_m_s2 > OM_R(0.0) && c->rest_time_s >= OM_R(0.0) && c->bias_tau_s > OM_R(0.0) &&
           c->max_bias_rad_s >= OM_R(0.0) && c->max_dt_s > OM_R(0.0) && c->max_dt_s <= OM_R(10.0) &&
           c->newton_max_iter >= 1 && c->newton_max_iter <= 100;
}

void om_request_reset(om_request *f)
{
    om_request_config c;
    int i, j;
    if (f == NULL) {
        return;
    }
    c = f->cfg;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            f->b[i][j] = OM_R(0.0);
        }
    }
    f->cfg = c;
    f->m = OM_R(0.0);
    f->q = om_quat_identity();
    f->lambda = OM_R(1.0);
    f->bias = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    f->acc_e = om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2);
    f->rest_s = OM_R(0.0);
    f->run_s = OM_R(0.0);
    f->field_ut = OM_R(0.0);
    f->dip_sin = OM_R(0.0);
    f->t_prev_us = 0u;
    f->initialised = 0u;
    f->have_t = 0u;
    f->have_field = 0u;
    f->axis = -1;
    f->flags = 0u;
    f->stats.updates = f->stats.rejected_samples = f->stats.acc_rejected = f->stats.acc_gated = 0u;
    f->stats.mag_rejected = f->stats.mag_gated = f->stats.fallbacks = f->stats.rotations = 0u;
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

/* B of an attitude alone: the three earth axes observed exactly, weight 1 in total */
static void seed_b(om_request *f, om_quat q_ned)
{
    om_mat3 r = om_quat_to_mat(q_ned);
    int i, j;
    /* b_i = R^T e_i, r_i = e_i, a_i = 1/3: B = R^T / 3 */
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            f->b[i][j] = r.m[j][i] / OM_R(3.0);
        }
    }
    f->m = OM_R(1.0);
    f->lambda = OM_R(1.0);
    f->acc_e = om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2);
    f->run_s = OM_R(0.0);
    f->q = om_quat_canonical(q_ned);
    f->initialised = 1u;
}

om_status om_request_set_quat(om_request *f, om_quat q)
{
    if (f == NULL || !om_quat_isfinite(q) || !(om_quat_norm(q) > OM_R(0.5))) {
        return OM_E_ARG;
    }
    seed_b(f, om_quat_to_ned(om_quat_normalize(q), f->cfg.frame));
    return OM_OK;
}

static void add_obs(om_real db[3][3], om_real *dm, om_vec3 bu, om_vec3 ru, om_real a)
{
    db[0][0] += a * bu.x * ru.x; db[0][1] += a * bu.x * ru.y; db[0][2] += a * bu.x * ru.z;
    db[1][0] += a * bu.y * ru.x; db[1][1] += a * bu.y * ru.y; db[1][2] += a * bu.y * ru.z;
    db[2][0] += a * bu.z * ru.x; db[2][1] += a * bu.z * ru.y; db[2][2] += a * bu.z * ru.z;
    *dm += a;
}

static void count(uint32_t *c)
{
    if (*c != 0xffffffffu) {
        (*c)++;
    }
}

om_status om_request_update(om_request *f, const om_imu_sample *s)
{
    const om_request_config *c;
    om_real dt = OM_R(0.0);
    om_real db[3][3] = {{OM_R(0.0)}};
    om_real dm = OM_R(0.0);
    om_vec3 acc_down, mag_u;
    om_mat3 rq;
    om_real w_mag = f == NULL ? OM_R(0.0) : f->cfg.weight_mag;
    int acc_ok = 0, mag_ok = 0, partial = 0;
    uint32_t flags = 0u;

    if (f == NULL || s == NULL) {
        return OM_E_ARG;
    }
    c = &f->cfg;
    f->flags = 0u;
    count(&f->stats.updates);

    /* ---- time step and gyro: a bad one refuses the sample, the state is untouched */
    if ((s->has & OM_HAS_GYRO) != 0u && !om_v3_isfinite(s->gyro_rad_s)) {
        f->flags = OM_REQUEST_REJECT_GYRO;
        count(&f->stats.rejected_samples);
        return OM_E_INPUT;
    }
    if (f->have_t) {
        uint32_t dus = s->t_us - f->t_prev_us;
        dt = (om_real)dus * OM_R(1e-6);
        if (dus == 0u || dt > c->max_dt_s) {
            f->t_prev_us = s->t_us; /* timing restarts here */
            f->flags = OM_REQUEST_BAD_DT;
            count(&f->stats.rejected_samples);
            return OM_E_INPUT;
        }
    }

    /* ---- readings */
    if ((s->has & OM_HAS_ACC) != 0u) {
        om_real an;
        if (om_v3_normalize(om_v3_scale(s->acc_m_s2, OM_R(-1.0)), OM_R(1e-3), &acc_down) != OM_OK) {
            flags |= OM_REQUEST_REJECT_ACC;
            count(&f->stats.acc_rejected);
            partial = 1;
        } else {
            /* with the earth-frame low-pass the gate applies to the low-passed vector below */
            an = om_v3_norm(s->acc_m_s2);
            if (c->acc_lp_tau_s <= OM_R(0.0) && om_fabs(an - OM_GRAVITY_M_S2) > c->acc_gate_m_s2) {
                flags |= OM_REQUEST_GATE_ACC;
                count(&f->stats.acc_gated);
                partial = 1;
            } else {
                acc_ok = 1;
            }
        }
    }
    if (c->use_mag && (s->has & OM_HAS_MAG) != 0u) {
        if (om_v3_normalize(s->mag_ut, OM_R(1e-6), &mag_u) != OM_OK) {
            flags |= OM_REQUEST_REJECT_MAG;
            count(&f->stats.mag_rejected);
            partial = 1;
        } else {
            mag_ok = 1;
        }
    }

    /* ---- first attitude */
    if (!f->initialised) {
        om_quat q0;
        om_vec3 mm;
        om_status st;
        /* a gated (accelerating) but finite reading still gives a usable first tilt */
        if ((s->has & OM_HAS_ACC) == 0u || (flags & OM_REQUEST_REJECT_ACC) != 0u) {
            f->flags = flags;
            f->have_t = 1u;
            f->t_prev_us = s->t_us;
            return OM_E_NODATA;
        }
        mm = s->mag_ut;
        st = om_quat_from_acc_mag(s->acc_m_s2, mag_ok ? &mm : NULL, &q0);
        if (st != OM_OK && st != OM_PARTIAL) {
            f->flags = flags;
            f->t_prev_us = s->t_us;
            f->have_t = 1u;
            return OM_E_NODATA;
        }
        seed_b(f, q0);
        f->have_t = 1u;
        f->t_prev_us = s->t_us;
        f->flags = flags;
        return partial ? OM_PARTIAL : OM_OK;
    }
    f->t_prev_us = s->t_us;
    f->have_t = 1u;

    /* ---- propagation: B <- R(dq)^T B (= Phi K Phi^T), and the estimate with it */
    if ((s->has & OM_HAS_GYRO) != 0u && dt > OM_R(0.0)) {
        om_vec3 w = om_v3_sub(s->gyro_rad_s, f->bias);
        om_quat dq = om_quat_from_rotvec(om_v3_scale(w, dt));
        om_mat3 rd = mat_of_unit(dq); /* |dq| = 1 to rounding by construction */
        om_real nb[3][3];
        int i, j;
        for (i = 0; i < 3; i++) {
            for (j = 0; j < 3; j++) {
                nb[i][j] = rd.m[0][i] * f->b[0][j] + rd.m[1][i] * f->b[1][j] + rd.m[2][i] * f->b[2][j];
            }
        }
        for (i = 0; i < 3; i++) {
            for (j = 0; j < 3; j++) {
                f->b[i][j] = nb[i][j];
            }
        }
        f->q = om_quat_normalize(om_quat_mul(f->q, dq));

        /* optional bias learning at rest: REQUEST has no bias state, so average the gyro
         * while the device is demonstrably still (small rate, |a| ~ g) */
        if (c->estimate_bias) {
            om_real wn = om_v3_norm(w);
            int still = wn < c->rest_gyro_rad_s && (s->has & OM_HAS_ACC) != 0u &&
                        !(flags & OM_REQUEST_REJECT_ACC) &&
                        om_fabs(om_v3_norm(s->acc_m_s2) - OM_GRAVITY_M_S2) < c->rest_acc_m_s2;
            if (still) {
                f->rest_s += dt;
                if (f->rest_s >= c->rest_time_s) {
                    om_real k = dt / (c->bias_tau_s + dt);
                    om_vec3 nbias = om_v3_add(f->bias, om_v3_scale(om_v3_sub(s->gyro_rad_s, f->bias), k));
                    nbias.x = om_clamp(nbias.x, -c->max_bias_rad_s, c->max_bias_rad_s);
                    nbias.y = om_clamp(nbias.y, -c->max_bias_rad_s, c->max_bias_rad_s);
                    nbias.z = om_clamp(nbias.z, -c->max_bias_rad_s, c->max_bias_rad_s);
                    f->bias = nbias;
                    flags |= OM_REQUEST_AT_REST;
                }
            } else {
                f->rest_s = OM_R(0.0);
            }
        }
    }

    /* the propagated attitude as a matrix: its rows are the earth axes in the sensor frame */
    rq = mat_of_unit(f->q); /* f->q is normalised wherever it is written */

    /* ---- gravity in the earth frame: low-pass R a there, where the linear acceleration of a
     * device that does not travel far averages out and gravity stays (as VQF does) */
    if ((s->has & OM_HAS_ACC) != 0u && !(flags & OM_REQUEST_REJECT_ACC) && c->acc_lp_tau_s > OM_R(0.0)) {
        om_vec3 ae = om_mat3_mul_vec(&rq, s->acc_m_s2);
        om_real k = dt / (c->acc_lp_tau_s + dt);
        om_vec3 d;
        f->acc_e = om_v3_add(f->acc_e, om_v3_scale(om_v3_sub(ae, f->acc_e), k));
        if (acc_ok && om_fabs(om_v3_norm(f->acc_e) - OM_GRAVITY_M_S2) > c->acc_gate_m_s2) {
            /* sustained acceleration survives the low-pass: do not take it for gravity */
            acc_ok = 0;
            flags |= OM_REQUEST_GATE_ACC;
            count(&f->stats.acc_gated);
            partial = 1;
        }
        /* down in the sensor frame = R^T (-acc_e) / |acc_e| */
        om_vec3 dn = om_v3(-(rq.m[0][0] * f->acc_e.x + rq.m[1][0] * f->acc_e.y + rq.m[2][0] * f->acc_e.z),
                           -(rq.m[0][1] * f->acc_e.x + rq.m[1][1] * f->acc_e.y + rq.m[2][1] * f->acc_e.z),
                           -(rq.m[0][2] * f->acc_e.x + rq.m[1][2] * f->acc_e.y + rq.m[2][2] * f->acc_e.z));
        if (acc_ok && om_v3_normalize(dn, OM_R(1e-3), &d) == OM_OK) {
            acc_down = d;
        }
    }

    /* ---- new observations. Each step adds one tilt and one heading observation; where the
     * measurement is missing or untrusted, the gyro-propagated estimate's own axis stands in
     * (a "hold" pseudo-observation), so the memory never decays onto a single direction and
     * K stays well conditioned. */
    /* convergence phase: full heading trust at first, ramping down to weight_mag */
    if (f->run_s < c->init_s) {
        f->run_s += dt;
        w_mag = c->weight_mag + (OM_R(1.0) - c->weight_mag) * om_clamp(OM_R(1.0) - f->run_s / c->init_s, OM_R(0.0), OM_R(1.0));
    }
    {
        om_vec3 down_est = om_v3(rq.m[2][0], rq.m[2][1], rq.m[2][2]);
        om_vec3 down_b = acc_ok ? acc_down : down_est;
        int heading_added = 0;
        /* tilt: the measured vertical with weight w_acc, the held one with 1 - w_acc, so that
         * the tilt time constant is memory_s / w_acc */
        if (acc_ok) {
            add_obs(db, &dm, acc_down, om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0)), c->weight_acc);
        }
        if (!acc_ok || c->weight_acc < OM_R(1.0)) {
            add_obs(db, &dm, down_est, om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0)),
                    acc_ok ? OM_R(1.0) - c->weight_acc : OM_R(1.0));
        }
        if (mag_ok) {
            om_real sd = om_v3_dot(mag_u, down_b); /* sin(dip) measured */
            om_real mn = om_v3_norm(s->mag_ut);
            om_vec3 h;
            om_real hs = OM_R(1.0) - sd * sd;
            if (!(hs > OM_R(0.01))) {
                /* field (almost) vertical: no heading information */
                flags |= OM_REQUEST_REJECT_MAG;
                count(&f->stats.mag_rejected);
                partial = 1;
            } else if (f->have_field &&
                       (om_fabs(mn / f->field_ut - OM_R(1.0)) > c->mag_gate_rel ||
                        om_fabs(sd - f->dip_sin) > c->mag_dip_gate_rad)) {
                /* (dip gate on sin(dip): within 1% of the angle gate for |dip| < 70 deg) */
                flags |= OM_REQUEST_GATE_MAG;
                count(&f->stats.mag_gated);
                partial = 1;
            } else if (om_v3_normalize(om_v3_sub(mag_u, om_v3_scale(down_b, sd)), OM_R(0.0), &h) == OM_OK) {
                /* heading only: the levelled field pairs with magnetic north */
                add_obs(db, &dm, h, om_v3(OM_R(1.0), OM_R(0.0), OM_R(0.0)), w_mag);
                heading_added = 1;
                if (!f->have_field) {
                    f->field_ut = mn;
                    f->dip_sin = sd;
                    f->have_field = 1u;
                } else if (acc_ok) {
                    om_real k = dt / (c->field_tau_s + dt);
                    f->field_ut += (mn - f->field_ut) * k;
                    f->dip_sin += (sd - f->dip_sin) * k;
                }
            }
        }
        /* heading: likewise the measured one with w_mag and the held one with 1 - w_mag
         * (heading time constant memory_s / w_mag); 6D and rejected fields hold it fully */
        if (!heading_added || w_mag < OM_R(1.0)) {
            om_vec3 nb_ = om_v3(rq.m[0][0], rq.m[0][1], rq.m[0][2]);
            om_vec3 h;
            if (om_v3_normalize(om_v3_sub(nb_, om_v3_scale(down_b, om_v3_dot(nb_, down_b))), OM_R(0.1), &h) == OM_OK) {
                add_obs(db, &dm, h, om_v3(OM_R(1.0), OM_R(0.0), OM_R(0.0)),
                        heading_added ? OM_R(1.0) - w_mag : OM_R(1.0));
            }
        }
    }

    /* ---- fading-memory blend and QUEST solve: K <- (rho m K + dK) / (rho m + dm) */
    if (dm > OM_R(0.0) && dt > OM_R(0.0)) {
        /* rho = exp(-dt/tau) to first order; new observations enter with weight dt/tau so that
         * the memory is tau seconds whatever the sample rate */
        om_real rho = c->memory_s / (c->memory_s + dt);
        om_real mnew = rho * f->m + dm * dt / c->memory_s;
        om_real ka = rho * f->m / mnew, kb = (dt / c->memory_s) / mnew;
        om_real save[3][3];
        om_quat qn;
        om_real lam;
        int i, j, rot = 0, rc, axis = f->axis;
        for (i = 0; i < 3; i++) {
            for (j = 0; j < 3; j++) {
                save[i][j] = f->b[i][j];
                f->b[i][j] = ka * f->b[i][j] + kb * db[i][j];
            }
        }
        /* start at the upper bound sum(a_i) = 1: Newton then descends monotonically onto the
         * largest root (Shuster); a warm start below it could land on a smaller root */
        rc = quest_solve_b(f->b, OM_R(1.0), c->newton_max_iter, &qn, &lam, &axis, &rot);
        f->axis = (int8_t)axis;
        if (rc < 0) {
            /* degenerate K (cannot happen with gravity + heading): keep the propagated state */
            for (i = 0; i < 3; i++) {
                for (j = 0; j < 3; j++) {
                    f->b[i][j] = save[i][j];
                }
            }
        } else {
            if (rc == 1) {
                flags |= OM_REQUEST_FALLBACK;
                count(&f->stats.fallbacks);
            }
            if (rot) {
                count(&f->stats.rotations);
            }
            f->m = mnew;
            f->lambda = lam;
            f->q = om_quat_dot(qn, f->q) < OM_R(0.0) ? om_q(-qn.w, -qn.x, -qn.y, -qn.z) : qn;
        }
    }
    f->flags = flags;
    return partial ? OM_PARTIAL : OM_OK;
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
