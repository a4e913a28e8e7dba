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

#include <stddef.h>
#include <string.h>

#define NMAX_QUEST 16

/* ---- QUEST core ---------------------------------------------------------------------- */

/* Size: a -Os build (OM_SMALL) takes the rolled-up forms of a few blocks below (same
 * equations, float-rounding-level differences); -O2 keeps the written-out ones. */
#if defined(__OPTIMIZE_SIZE__)
#define OM_SMALL 1
#else
#define OM_SMALL 0
#endif
/* OM_SIZE_NOINLINE, and at -O2 always inlined (GCC would keep a copy the size of mat_vec
 * out of line, with call overhead on the hot path) */
#if !OM_SMALL && (defined(__GNUC__) || defined(__clang__))
#define HOT_INLINE inline __attribute__((always_inline))
#else
#define HOT_INLINE OM_SIZE_NOINLINE
#endif

/* y = M v for the 3x3 matrix at m with row stride si and column stride sj (si = 3, sj = 1:
 * M v of a row-major matrix; si = 1, sj = 3: M^T v). One copy at -Os, inlined at -O2. */
static HOT_INLINE om_vec3 mat_vec(const om_real *m, int si, int sj, om_vec3 v)
{
    return om_v3(m[0] * v.x + m[sj] * v.y + m[2 * sj] * v.z,
                 m[si] * v.x + m[si + sj] * v.y + m[si + 2 * sj] * v.z,
                 m[2 * si] * v.x + m[2 * si + sj] * v.y + m[2 * si + 2 * sj] * v.z);
}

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

/* Terms of B in the earth frame turned 180 deg about axis `axis` (-1: not turned): with
 * r' = T r, T = diag(+-1) keeping that axis, B' = B T negates the columns j != axis, and the
 * solution there is q' = t (x) q, t = (0, e_axis) (Shuster's sequential rotations). */
static void terms_from_b(const om_mat3 *bm, int axis, om_request_terms *t)
{
    om_real(*s)[3] = t->s;
    om_real b[3][3];
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            b[i][j] = (axis < 0 || j == axis) ? bm->m[i][j] : -bm->m[i][j];
        }
    }
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            s[i][j] = b[i][j] + b[j][i];
        }
    }
    t->sigma = b[0][0] + b[1][1] + b[2][2];
    t->z = om_v3(b[1][2] - b[2][1], b[2][0] - b[0][2], b[0][1] - b[1][0]);
    /* kappa = tr adj(S), Delta = det S */
    t->kappa = (s[1][1] * s[2][2] - s[1][2] * s[1][2]) + (s[0][0] * s[2][2] - s[0][2] * s[0][2]) +
               (s[0][0] * s[1][1] - s[0][1] * s[0][1]);
    t->delta = s[0][0] * (s[1][1] * s[2][2] - s[1][2] * s[2][1]) - s[0][1] * (s[1][0] * s[2][2] - s[1][2] * s[2][0]) +
               s[0][2] * (s[1][0] * s[2][1] - s[1][1] * s[2][0]);
    t->sz = mat_vec(&s[0][0], 3, 1, t->z);
}

/* Newton-Raphson on lambda^4 - (a+b) lambda^2 - c lambda + (ab + c sigma - d) = 0 from lam0.
 * Returns 0 when it converged to a finite root. */
static int quest_newton(const om_request_terms *t, om_real lam0, int max_iter, om_real *lam_out)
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
static om_quat quest_vector(const om_request_terms *t, om_real lam)
{
    om_real alpha = lam * lam - t->sigma * t->sigma + t->kappa;
    om_real beta = lam - t->sigma;
    om_real gamma = (lam + t->sigma) * alpha - t->delta;
    om_vec3 ssz = mat_vec(&t->s[0][0], 3, 1, t->sz);
    om_vec3 x = om_v3_add(om_v3_add(om_v3_scale(t->z, alpha), om_v3_scale(t->sz, beta)), ssz);
    return om_q(gamma, x.x, x.y, x.z);
}

/* Packed storage of a symmetric 4x4 matrix: element (i, j) at sym4[i][j] (10 values) */
static const uint8_t sym4[4][4] = {{0, 1, 2, 3}, {1, 4, 5, 6}, {2, 5, 7, 8}, {3, 6, 8, 9}};

/* Davenport's K (paper eq. 14) of the terms, in the paper's vector-first order, packed:
 * K = [[S - sigma I, z], [z^T, sigma]] */
static void k_of_terms(const om_request_terms *t, om_real k[10])
{
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = i; j < 3; j++) {
            k[sym4[i][j]] = t->s[i][j] - (i == j ? t->sigma : OM_R(0.0));
        }
    }
    k[3] = t->z.x;
    k[6] = t->z.y;
    k[8] = t->z.z;
    k[9] = t->sigma;
}

void om_request_k_from_b(const om_mat3 *b, om_real k[4][4])
{
    om_request_terms t;
    om_real kp[10];
    int i, j;
    terms_from_b(b, -1, &t);
    k_of_terms(&t, kp);
    /* scalar-first: index 0 is the paper's 3 */
    for (i = 0; i < 4; i++) {
        for (j = 0; j < 4; j++) {
            k[i][j] = kp[sym4[(i + 3) & 3][(j + 3) & 3]];
        }
    }
}

/* The robust fallback when Newton does not converge (a near-multiple top root): K's
 * eigenvalues lie in [-1, 1] (normalised weights), so M = K + I is positive semi-definite
 * with K's eigenvectors; repeated squaring M <- M^2 / tr(M^2) is the power method with 2^10
 * steps (eigenvalue ratio r -> r^1024), after which M is the projector onto the top
 * eigenvector(s), trace 1, and tr(K M) is K's largest eigenvalue (NaN or 0 when M vanishes
 * or is not finite). K of any turned frame will do (similar matrices). Symmetric matrices
 * packed (sym4): 80 bytes of stack. */
static OM_NOINLINE om_real top_lambda(const om_request_terms *t)
{
    om_real m[10], p[10];
    om_real tr = OM_R(0.0);
    int i, j, l, it;
    k_of_terms(t, m);
    for (i = 0; i < 4; i++) {
        m[sym4[i][i]] += OM_R(1.0);
    }
    for (it = 0; it < 10; it++) {
        tr = OM_R(0.0);
        for (i = 0; i < 4; i++) {
            for (j = i; j < 4; j++) {
                om_real acc = OM_R(0.0);
                for (l = 0; l < 4; l++) {
                    acc += m[sym4[i][l]] * m[sym4[l][j]];
                }
                p[sym4[i][j]] = acc;
            }
            tr += p[sym4[i][i]];
        }
        if (!(tr > OM_R(0.0)) || !om_isfinite(tr)) {
            return tr - tr;
        }
        for (i = 0; i < 10; i++) {
            m[i] = p[i] / tr;
        }
    }
    k_of_terms(t, p);
    tr = OM_R(0.0);
    for (i = 0; i < 4; i++) {
        for (j = 0; j < 4; j++) {
            tr += p[sym4[i][j]] * m[sym4[i][j]];
        }
    }
    return tr;
}

#if OM_SMALL
/* Size build: the same steps as below with the candidate vector as an array c (w, x, y, z)
 * of the turned frame: then unturn, normalisation and the sign are one loop, since
 * t^-1 (x) c is a signed permutation, component k = +-c[k ^ (a + 1)] (see unturn). */
static om_real frame_vector(const om_mat3 *b, int axis, om_real lam, om_request_terms *t, om_real c[4])
{
    om_quat v;
    if (b != NULL) {
        terms_from_b(b, axis, t);
    }
    v = quest_vector(t, lam);
    c[0] = v.w;
    c[1] = v.x;
    c[2] = v.y;
    c[3] = v.z;
    return om_quat_dot(v, v);
}

static int quest_solve_b(const om_mat3 *b, om_real lam0, int max_iter, om_quat *q_io, om_real *lam_out, int *axis,
                         om_request_terms *t)
{
    /* negative components of t^-1 (x) c per turn a + 1 (bit k: component k) */
    static const uint8_t unturn_neg[4] = {0x0u, 0xau, 0x6u, 0xcu};
    om_real lam, n2, c[4], u[4], k;
    int a = *axis, fallback = 0, i;
    const om_real degen2 = OM_REAL_IS_DOUBLE ? OM_R(1e-24) : OM_R(1e-8);

    terms_from_b(b, a, t);
    if (quest_newton(t, lam0, max_iter, &lam) != 0) {
        lam = top_lambda(t);
        if (!om_isfinite(lam)) {
            return -1;
        }
        fallback = 1;
    }
    n2 = frame_vector(NULL, a, lam, t, c);
    for (i = -1; i < 3 && !(n2 >= degen2); i++) {
        if (i != *axis) {
            a = i;
            n2 = frame_vector(b, a, lam, t, c);
        }
    }
    if (c[0] * c[0] < OM_R(0.1) * n2) {
        int best = 0;
        for (i = 1; i < 4; i++) {
            if (c[i ^ (a + 1)] * c[i ^ (a + 1)] > c[best ^ (a + 1)] * c[best ^ (a + 1)]) {
                best = i;
            }
        }
        if (best - 1 != a) {
            a = best - 1;
            n2 = frame_vector(b, a, lam, t, c);
        }
    }
    if (!(n2 >= degen2) || !om_isfinite(n2)) {
        return -1;
    }
    fallback |= a != *axis ? 2 : 0;
    *axis = a;
    k = OM_R(1.0) / om_sqrt(n2);
    for (i = 0; i < 4; i++) {
        u[i] = ((unturn_neg[a + 1] >> i) & 1u) != 0u ? -c[i ^ (a + 1)] : c[i ^ (a + 1)];
    }
    if (u[0] * q_io->w + u[1] * q_io->x + u[2] * q_io->y + u[3] * q_io->z < OM_R(0.0)) {
        k = -k;
    }
    *q_io = om_q(u[0] * k, u[1] * k, u[2] * k, u[3] * k);
    *lam_out = lam;
    return fallback;
}
#else
/* Shuster's vector for lambda in the frame turned about `axis` (b == NULL: *t holds that
 * frame's terms already), and its squared norm */
static om_quat frame_vector(const om_mat3 *b, int axis, om_real lam, om_request_terms *t, om_real *n2)
{
    om_quat v;
    if (b != NULL) {
        terms_from_b(b, axis, t);
    }
    v = quest_vector(t, lam);
    *n2 = om_quat_dot(v, v);
    return v;
}

/* q = t^-1 (x) q' with t^-1 = (0, -e_axis): the solution in the untouched frame */
static om_quat unturn(om_quat v, int axis)
{
    switch (axis) {
    case 0: return om_q(v.x, -v.w, v.z, -v.y);
    case 1: return om_q(v.y, -v.z, -v.w, v.x);
    case 2: return om_q(v.z, v.y, -v.x, -v.w);
    default: return v;
    }
}

/* Largest-eigenvalue quaternion of K(B), B with weights summing to ~1.
 * *axis (in/out): the earth-frame 180 deg turn the solution is computed in (-1 none, 0..2 about
 * x, y, z). Shuster's method of sequential rotations: near 180 deg gamma -> 0 and x -> 0
 * together, so the problem is solved in a frame turned 180 deg about the axis that makes
 * gamma largest. A recursive filter keeps the turn while it works and re-chooses it only
 * when the attitude in the turned frame approaches 180 deg again.
 * rc: -1 degenerate, else bit 0: lambda via the squaring fallback, bit 1: the turn changed.
 * *q_io (in: the sign reference, out: the solution with that sign), *lam_out and *axis are
 * written only on success. */
static int quest_solve_b(const om_mat3 *b, om_real lam0, int max_iter, om_quat *q_io, om_real *lam_out, int *axis,
                         om_request_terms *t)
{
    om_real lam, n2;
    om_quat v;
    int a = *axis, fallback = 0, i;
    /* below this the eigenvector is not determined: |(gamma, x)| is a product of eigen-gaps;
     * float rounding of x and gamma is ~1e-7 of O(1) terms */
    const om_real degen2 = OM_REAL_IS_DOUBLE ? OM_R(1e-24) : OM_R(1e-8);

    /* lambda is the same in every turned frame (K' = T K T^T is similar to K): solve for it in
     * the frame in use, whose terms also give the eigenvector */
    terms_from_b(b, a, t);
    if (quest_newton(t, lam0, max_iter, &lam) != 0) {
        lam = top_lambda(t);
        if (!om_isfinite(lam)) {
            return -1;
        }
        fallback = 1;
    }
    v = frame_vector(NULL, a, lam, t, &n2);
    /* exactly 180 deg in the frame in use: the first frame where the vector is determined */
    for (i = -1; i < 3 && !(n2 >= degen2); i++) {
        if (i != *axis) {
            a = i;
            v = frame_vector(b, a, lam, t, &n2);
        }
    }
    /* w^2 < 0.1 |v|^2: more than ~140 deg from the frame in use: turn to the frame where the
     * scalar part is largest. In the frame turned about axis i the scalar part is -q_i of the
     * solution q in the untouched frame, so the choice is the largest component of q; q_k is
     * +-v_(k xor (a+1)) (see unturn). (Degenerate and non-finite n2 fall through to the test
     * below.) */
    if (v.w * v.w < OM_R(0.1) * n2) {
        om_real c[4];
        int best = 0;
        c[0] = v.w; c[1] = v.x; c[2] = v.y; c[3] = v.z;
        for (i = 1; i < 4; i++) {
            if (c[i ^ (a + 1)] * c[i ^ (a + 1)] > c[best ^ (a + 1)] * c[best ^ (a + 1)]) {
                best = i;
            }
        }
        if (best - 1 != a) {
            a = best - 1;
            v = frame_vector(b, a, lam, t, &n2);
        }
    }
    if (!(n2 >= degen2) || !om_isfinite(n2)) {
        return -1;
    }
    fallback |= a != *axis ? 2 : 0;
    *axis = a;
    v = unit_q(unturn(v, a)); /* n2 >= degen2, finite */
    *q_io = om_quat_dot(v, *q_io) < OM_R(0.0) ? om_q(-v.w, -v.x, -v.y, -v.z) : v;
    *lam_out = lam;
    return fallback;
}

#endif

om_status om_quest_solve(const om_vec3 *b, const om_vec3 *r, const om_real *w, int n, om_quat *q, om_real *lambda_out)
{
    om_mat3 bm;
    om_request_terms t;
    om_quat qs;
    om_real wsum = OM_R(0.0), lam;
    int i, j, axis = -1;
    if (b == NULL || r == NULL || w == NULL || q == NULL || n < 1 || n > NMAX_QUEST) {
        return OM_E_ARG;
    }
    for (i = 0; i < n; i++) {
        if (!om_isfinite(w[i]) || !(w[i] > OM_R(0.0))) {
            return OM_E_ARG;
        }
        wsum += w[i];
    }
    memset(&bm, 0, sizeof(bm));
    for (i = 0; i < n; i++) {
        /* a_i b_i r_i^T of the unit vectors: one scale w_i / (wsum |b_i| |r_i|); a NaN/Inf
         * component, overflow or a zero vector makes the norm product non-finite or 0 */
        om_real p = norm_above(b[i], OM_R(0.0)) * norm_above(r[i], OM_R(0.0));
        om_vec3 bu;
        om_real ra[3];
        if (!(p > OM_R(0.0)) || !om_isfinite(p)) {
            return OM_E_DEGENERATE;
        }
        bu = om_v3_scale(b[i], w[i] / (wsum * p));
        ra[0] = r[i].x; ra[1] = r[i].y; ra[2] = r[i].z;
        for (j = 0; j < 3; j++) {
            bm.m[0][j] += bu.x * ra[j];
            bm.m[1][j] += bu.y * ra[j];
            bm.m[2][j] += bu.z * ra[j];
        }
    }
    qs = om_quat_identity(); /* sign reference: w >= 0 */
    if (quest_solve_b(&bm, OM_R(1.0), 20, &qs, &lam, &axis, &t) < 0) {
        return OM_E_DEGENERATE;
    }
    *q = qs;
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
    CFG_R(solve_fraction, 0 | 2),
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
    memset(&f->b, 0, sizeof(*f) - offsetof(om_request, b));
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

/* B of an attitude alone: the three earth axes observed exactly, weight 1 in total.
 * r: rows = the earth axes (north, east, down) in the sensor frame; b_i = r row i, r_i = e_i,
 * a_i = 1/3: B = R^T / 3. */
static void seed_b(om_request *f, const om_mat3 *r)
{
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            f->b.m[i][j] = r->m[j][i] * (OM_R(1.0) / OM_R(3.0));
        }
    }
    f->m = OM_R(1.0);
    f->lam_ub = OM_R(1.0);
    f->since = OM_R(0.0);
    f->acc_e = om_v3(OM_R(0.0), OM_R(0.0), -OM_GRAVITY_M_S2);
    f->run_s = OM_R(0.0);
    f->initialised = 1u;
}

om_status om_request_set_quat(om_request *f, om_quat q)
{
    om_mat3 r;
    /* |q| > 0.5; any NaN/Inf component makes |q|^2 non-finite */
    om_real n2 = om_quat_dot(q, q);
    if (f == NULL || !(n2 > OM_R(0.25)) || !om_isfinite(n2)) {
        return OM_E_ARG;
    }
    q = om_quat_to_ned(unit_q(q), f->cfg.frame);
    r = mat_of_unit(q);
    seed_b(f, &r);
    f->q = q;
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
        om_vec3 c = mat_vec(&rd.m[0][0], 1, 3, om_v3(b->m[0][j], b->m[1][j], b->m[2][j]));
        b->m[0][j] = k * c.x;
        b->m[1][j] = k * c.y;
        b->m[2][j] = k * c.z;
    }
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
    f->k_lp = dt / (c->acc_lp_tau_s + dt);
    f->k_field = dt / (c->field_tau_s + dt);
    f->k_bias = dt / (c->bias_tau_s + dt);
}

/* Solve K(B) (QUEST) and take the result as the estimate. Newton starts at the tracked
 * upper bound of the largest eigenvalue (see lam_ub in om_request_update), from where it
 * descends monotonically onto the largest root, in 1-2 iterations. */
static OM_NOINLINE int solve(om_request *f, uint32_t *flags)
{
    int rc = quest_solve_b(&f->b, f->lam_ub, f->cfg.newton_max_iter, &f->q, &f->lam_ub, &f->axis, &f->terms);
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

/* a reading not used: flag it and count it */
static void drop(uint32_t *flags, uint32_t flag, uint32_t *counter)
{
    *flags |= flag;
    count(counter);
}

om_status om_request_update(om_request *f, const om_imu_sample *s)
{
    const om_request_config *c;
    om_real dt = OM_R(0.0), an = OM_R(0.0), mn = OM_R(0.0), ne = OM_R(0.0), t;
    om_real w_mag, wa, dm, hw, mnew, ka, kb;
    om_vec3 down_b, w, down_est, cn, cd;
    om_mat3 rq;
    om_quat dq;
    uint32_t dus = 0u, flags = 0u;
    int acc_valid = 0, acc_ok = 0, mag_ok = 0, heading_added = 0, init;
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
            acc_valid = 1;
            /* with the earth-frame low-pass the gate applies to the low-passed vector below */
            if (c->acc_lp_tau_s <= OM_R(0.0) && om_fabs(an - OM_GRAVITY_M_S2) > c->acc_gate_m_s2) {
                drop(&flags, OM_REQUEST_GATE_ACC, &f->stats.acc_gated);
            } else {
                acc_ok = 1;
            }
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
        acc_ok = 1;
        dt = OM_R(0.0);
        f->q = om_quat_identity();
    }

    /* ---- propagation of the estimate: q <- q (x) dq (B follows in the blend below) */
    w = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    if ((s->has & OM_HAS_GYRO) != 0u) {
        w = om_v3_sub(s->gyro_rad_s, f->bias);
        /* optional bias learning at rest: REQUEST has no bias state, so average the gyro
         * while the device is demonstrably still (small rate, |a| ~ g) */
        if (c->estimate_bias) {
            if (om_v3_dot(w, w) < c->rest_gyro_rad_s * c->rest_gyro_rad_s && acc_valid &&
                om_fabs(an - OM_GRAVITY_M_S2) < c->rest_acc_m_s2) {
                f->rest_s += dt;
                if (f->rest_s >= c->rest_time_s) {
                    om_vec3 nbias = axpy(f->bias, f->k_bias, w);
                    om_real mb = c->max_bias_rad_s;
                    f->bias = om_v3(clamp(nbias.x, -mb, mb), clamp(nbias.y, -mb, mb), clamp(nbias.z, -mb, mb));
                    flags |= OM_REQUEST_AT_REST;
                }
            } else {
                f->rest_s = OM_R(0.0);
            }
        }
    }
    dq = om_quat_from_rotvec(om_v3_scale(w, dt));
    f->q = unit_q(om_quat_mul(f->q, dq)); /* both unit: |q dq| = 1 to rounding */
    /* the propagated attitude as a matrix: its rows are the earth axes in the sensor frame */
    rq = mat_of_unit(f->q);
    down_est = row(&rq, 2);

    /* ---- gravity: raw, or the low-pass of R a in the earth frame, where the linear
     * acceleration of a device that does not travel far averages out and gravity stays
     * (as VQF does) */
    down_b = down_est;
    if (acc_valid) {
        om_vec3 v = s->acc_m_s2;
        t = an;
        if (c->acc_lp_tau_s > OM_R(0.0) && !init) {
            f->acc_e = axpy(f->acc_e, f->k_lp,
                           om_v3_sub(mat_vec(&rq.m[0][0], 3, 1, v), f->acc_e));
            ne = norm_above(f->acc_e, OM_R(0.0));
            if (acc_ok && om_fabs(ne - OM_GRAVITY_M_S2) > c->acc_gate_m_s2) {
                /* sustained acceleration survives the low-pass: do not take it for gravity */
                acc_ok = 0;
                drop(&flags, OM_REQUEST_GATE_ACC, &f->stats.acc_gated);
            }
            if (ne > OM_R(1e-3)) {
                /* down in the sensor frame = R^T (-acc_e) / |acc_e| (R orthonormal) */
                v = mat_vec(&rq.m[0][0], 1, 3, f->acc_e);
                t = ne;
            }
        }
        if (acc_ok) {
            down_b = om_v3_scale(v, OM_R(-1.0) / t);
        }
    }

    /* ---- new observations. Each step adds one tilt and one heading observation; where the
     * measurement is missing or untrusted, the gyro-propagated estimate's own axis stands in
     * (a "hold" pseudo-observation), so the memory never decays onto a single direction and
     * K stays well conditioned. All tilt observations pair with earth down and all heading
     * ones with north, so the new profile matrix dB has two non-zero columns: cn (north) and
     * cd (down), each the weighted sum of its sensor vectors. */
    /* convergence phase: full heading trust at first, ramping down to weight_mag */
    if (f->run_s < c->init_s) {
        f->run_s += dt;
        w_mag += (OM_R(1.0) - c->weight_mag) * clamp(OM_R(1.0) - f->run_s / c->init_s, OM_R(0.0), OM_R(1.0));
    }
    if (init) {
        w_mag = OM_R(1.0);
    }
    /* tilt: the measured vertical (down_b) with weight w_acc, the held one with 1 - w_acc, so
     * that the tilt time constant is memory_s / w_acc; total weight 1 (without a measured
     * vertical down_b is the held one: wa = 0 gives it exactly) */
    wa = acc_ok ? c->weight_acc : OM_R(0.0);
    cd = axpy(om_v3_scale(down_est, OM_R(1.0) - wa), wa, down_b);
    dm = OM_R(1.0);
    cn = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    if (mag_ok) {
        om_vec3 hm = level(s->mag_ut, down_b, &t);
        om_real sd = t / mn; /* sin(dip) measured */
        om_real hs = OM_R(1.0) - sd * sd;
        if (!(hs > OM_R(0.01))) {
            /* field (almost) vertical: no heading information */
            drop(&flags, OM_REQUEST_REJECT_MAG, &f->stats.mag_rejected);
        } else if (f->have_field && (om_fabs(mn - f->field_ut) > c->mag_gate_rel * f->field_ut ||
                                     om_fabs(sd - f->dip_sin) > c->mag_dip_gate_rad)) {
            /* (dip gate on sin(dip): within 1% of the angle gate for |dip| < 70 deg) */
            drop(&flags, OM_REQUEST_GATE_MAG, &f->stats.mag_gated);
        } else {
            /* heading only: the levelled field (|m - (m.d) d| = |m| sqrt(hs)) pairs with north */
            cn = om_v3_scale(hm, w_mag / (mn * om_sqrt(hs)));
            dm += w_mag;
            heading_added = 1;
            if (!f->have_field) {
                f->field_ut = mn;
                f->dip_sin = sd;
                f->have_field = 1u;
            } else if (acc_ok) {
                f->field_ut += (mn - f->field_ut) * f->k_field;
                f->dip_sin += (sd - f->dip_sin) * f->k_field;
            }
        }
    }
    /* heading: likewise the measured one with w_mag and the held one (the estimate's north,
     * levelled) with 1 - w_mag (heading time constant memory_s / w_mag); 6D and rejected
     * fields hold it fully */
    hw = heading_added ? OM_R(1.0) - w_mag : OM_R(1.0);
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
    if (init) {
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
    if (init || f->since >= c->solve_fraction) {
        if (solve(f, &flags) != 0) {
            if (init) {
                return OM_E_NODATA;
            }
        } else if (init) {
            /* the memory starts as the attitude alone (three axes, weight 1), as set_quat does */
            rq = mat_of_unit(f->q);
            seed_b(f, &rq);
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
