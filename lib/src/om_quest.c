/* om_quest.c - QUEST (Shuster & Oh 1981): Wahba's problem through Davenport's K, solved by
 * Newton-Raphson on the characteristic polynomial, Shuster's eigenvector formula and his
 * sequential rotations near 180 deg; the one-shot solver om_quest_solve and the core REQUEST
 * (om_request.c) runs on its recursive profile matrix.
 *
 * Notation (Bar-Itzhack 1996 section 4.2.3, Shuster's): B = sum_i a_i b_i r_i^T with b_i the
 * sensor vector and r_i the earth vector, both unit; sigma = tr B, S = B + B^T,
 * z = sum_i a_i b_i x r_i = (B23 - B32, B31 - B13, B12 - B21)   (eq. 15);
 * K = [[S - sigma I, z], [z^T, sigma]] in the paper's vector-first order (eq. 14). The
 * paper's vector-first q_bar = (v, w) of K's top eigenvector is the Hamilton scalar-first
 * sensor-to-earth q = (w, v) of this library (see om_quat_to_paper), so no sign flips.
 */
#include "openmotion/om_quest.h"

#include "openmotion/om_math.h"

#include <string.h>

#define NMAX_QUEST 16

/* Size: a -Os build (OM_SMALL) takes the rolled-up forms of a few blocks below (same
 * equations, float-rounding-level differences); -O2 keeps the written-out ones. */
#if defined(__OPTIMIZE_SIZE__)
#define OM_SMALL 1
#else
#define OM_SMALL 0
#endif
/* HOT_INLINE: one out-of-line copy at -Os (OM_SIZE_NOINLINE), always inlined at -O2 (GCC
 * would keep a copy the size of mat_vec out of line, with call overhead) */
#if !OM_SMALL && (defined(__GNUC__) || defined(__clang__))
#define HOT_INLINE inline __attribute__((always_inline))
#else
#define HOT_INLINE OM_SIZE_NOINLINE
#endif

/* M v of the row-major 3x3 matrix at m */
static HOT_INLINE om_vec3 mat_vec(const om_real *m, om_vec3 v)
{
    return om_v3(m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
                 m[6] * v.x + m[7] * v.y + m[8] * v.z);
}

#if !OM_SMALL
/* q / |q| for a q known to be finite and far from zero (callers check or construct it so) */
static HOT_INLINE om_quat unit_q(om_quat q)
{
    om_real n = OM_R(1.0) / om_sqrt(om_quat_dot(q, q));
    return om_q(q.w * n, q.x * n, q.y * n, q.z * n);
}
#endif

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
static void terms_from_b(const om_mat3 *bm, int axis, om_quest_terms *t)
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
    t->sz = mat_vec(&s[0][0], t->z);
}

/* Newton-Raphson on lambda^4 - (a+b) lambda^2 - c lambda + (ab + c sigma - d) = 0 from lam0.
 * Returns 0 when it converged to a finite root. */
static int quest_newton(const om_quest_terms *t, om_real lam0, int max_iter, om_real *lam_out)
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
static om_quat quest_vector(const om_quest_terms *t, om_real lam)
{
    om_real alpha = lam * lam - t->sigma * t->sigma + t->kappa;
    om_real beta = lam - t->sigma;
    om_real gamma = (lam + t->sigma) * alpha - t->delta;
    om_vec3 ssz = mat_vec(&t->s[0][0], t->sz);
    om_vec3 x = om_v3_add(om_v3_add(om_v3_scale(t->z, alpha), om_v3_scale(t->sz, beta)), ssz);
    return om_q(gamma, x.x, x.y, x.z);
}

/* Davenport's K (paper eq. 14) of the terms, in the paper's vector-first order:
 * K = [[S - sigma I, z], [z^T, sigma]] (exactly symmetric, as S is) */
static void k_full(const om_quest_terms *t, om_real k[4][4])
{
    int i, j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            k[i][j] = t->s[i][j] - (i == j ? t->sigma : OM_R(0.0));
        }
    }
    k[0][3] = k[3][0] = t->z.x;
    k[1][3] = k[3][1] = t->z.y;
    k[2][3] = k[3][2] = t->z.z;
    k[3][3] = t->sigma;
}

void om_quest_k_from_b(const om_mat3 *b, om_real k[4][4])
{
    om_quest_terms t;
    om_real kv[4][4];
    int i, j;
    terms_from_b(b, -1, &t);
    k_full(&t, kv);
    /* scalar-first: index 0 is the paper's 3 */
    for (i = 0; i < 4; i++) {
        for (j = 0; j < 4; j++) {
            k[i][j] = kv[(i + 3) & 3][(j + 3) & 3];
        }
    }
}


/* The robust fallback when Newton does not converge (a near-multiple top root): K's
 * eigenvalues lie in [-1, 1] (normalised weights), so M = K + I is positive semi-definite
 * with K's eigenvectors; repeated squaring M <- M^2 / tr(M^2) is the power method with 2^10
 * steps (eigenvalue ratio r -> r^1024), after which M is the projector onto the top
 * eigenvector(s), trace 1, and tr(K M) is K's largest eigenvalue (NaN or 0 when M vanishes
 * or is not finite). K of any turned frame will do (similar matrices). Full 4x4 storage
 * (plain loops, 128 bytes of stack); the products stay exactly symmetric (the same terms in
 * the same order for (i, j) and (j, i)). */
static OM_NOINLINE om_real top_lambda(const om_quest_terms *t)
{
    om_real m[4][4], p[4][4];
    om_real tr = OM_R(0.0);
    int i, j, l, it;
    k_full(t, m);
    for (i = 0; i < 4; i++) {
        m[i][i] += OM_R(1.0);
    }
    for (it = 0; it < 10; it++) {
        tr = OM_R(0.0);
        for (i = 0; i < 4; i++) {
            for (j = 0; j < 4; j++) {
                om_real acc = OM_R(0.0);
                for (l = 0; l < 4; l++) {
                    acc += m[i][l] * m[l][j];
                }
                p[i][j] = acc;
            }
            tr += p[i][i];
        }
        if (!(tr > OM_R(0.0)) || !om_isfinite(tr)) {
            return tr - tr;
        }
        for (i = 0; i < 4; i++) {
            for (j = 0; j < 4; j++) {
                m[i][j] = p[i][j] / tr;
            }
        }
    }
    k_full(t, p);
    tr = OM_R(0.0);
    for (i = 0; i < 4; i++) {
        for (j = 0; j < 4; j++) {
            tr += p[i][j] * m[i][j];
        }
    }
    return tr;
}

/* Both forms of om_quest_solve_b below share these two steps, inlined into each (the same
 * code as written out in place). */
#if defined(__GNUC__) || defined(__clang__)
#define SHARED_INLINE inline __attribute__((always_inline))
#else
#define SHARED_INLINE inline
#endif

/* lambda is the same in every turned frame (K' = T K T^T is similar to K): solve for it in
 * the frame about `axis`, whose terms (*t) also give the eigenvector. Newton on the
 * characteristic polynomial; when it fails, the squaring fallback, and *fallback = 1.
 * @return 0, or -1 when there is no finite lambda */
static SHARED_INLINE int solve_lambda(const om_mat3 *b, int axis, om_real lam0, int max_iter, om_quest_terms *t,
                                      om_real *lam, int *fallback)
{
    terms_from_b(b, axis, t);
    if (quest_newton(t, lam0, max_iter, lam) != 0) {
        *lam = top_lambda(t);
        if (!om_isfinite(*lam)) {
            return -1;
        }
        *fallback = 1;
    }
    return 0;
}

/* The turn whose frame has the largest scalar part: in the frame turned about axis i the
 * scalar part is -q_i of the solution q in the untouched frame, so the choice is the largest
 * component of q; q_k is +-c[k xor (a+1)] for Shuster's vector c in the frame about a. */
static SHARED_INLINE int best_turn(const om_real c[4], int a)
{
    int best = 0, i;
    for (i = 1; i < 4; i++) {
        if (c[i ^ (a + 1)] * c[i ^ (a + 1)] > c[best ^ (a + 1)] * c[best ^ (a + 1)]) {
            best = i;
        }
    }
    return best - 1;
}

#if OM_SMALL
/* Size build: the same steps as below with the candidate vector as an array c (w, x, y, z)
 * of the turned frame: then unturn, normalisation and the sign are one loop, since
 * t^-1 (x) c is a signed permutation, component k = +-c[k ^ (a + 1)] (see unturn). */
static om_real frame_vector(const om_mat3 *b, int axis, om_real lam, om_quest_terms *t, om_real c[4])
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

int om_quest_solve_b(const om_mat3 *b, om_real lam0, int max_iter, om_quat *q_io, om_real *lam_out, int *axis,
                     om_quest_terms *t)
{
    /* negative components of t^-1 (x) c per turn a + 1 (bit k: component k) */
    static const uint8_t unturn_neg[4] = {0x0u, 0xau, 0x6u, 0xcu};
    om_real lam, n2, c[4], u[4], k;
    int a = *axis, fallback = 0, i;
    const om_real degen2 = OM_REAL_IS_DOUBLE ? OM_R(1e-24) : OM_R(1e-8);

    if (solve_lambda(b, a, lam0, max_iter, t, &lam, &fallback) != 0) {
        return -1;
    }
    n2 = frame_vector(NULL, a, lam, t, c);
    for (i = -1; i < 3 && !(n2 >= degen2); i++) {
        if (i != *axis) {
            a = i;
            n2 = frame_vector(b, a, lam, t, c);
        }
    }
    if (c[0] * c[0] < OM_R(0.1) * n2) {
        int best = best_turn(c, a);
        if (best != a) {
            a = best;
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
static om_quat frame_vector(const om_mat3 *b, int axis, om_real lam, om_quest_terms *t, om_real *n2)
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
int om_quest_solve_b(const om_mat3 *b, om_real lam0, int max_iter, om_quat *q_io, om_real *lam_out, int *axis,
                     om_quest_terms *t)
{
    om_real lam, n2;
    om_quat v;
    int a = *axis, fallback = 0, i;
    /* below this the eigenvector is not determined: |(gamma, x)| is a product of eigen-gaps;
     * float rounding of x and gamma is ~1e-7 of O(1) terms */
    const om_real degen2 = OM_REAL_IS_DOUBLE ? OM_R(1e-24) : OM_R(1e-8);

    /* lambda in the frame in use (solve_lambda) */
    if (solve_lambda(b, a, lam0, max_iter, t, &lam, &fallback) != 0) {
        return -1;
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
     * scalar part is largest (best_turn; see unturn). (Degenerate and non-finite n2 fall
     * through to the test below.) */
    if (v.w * v.w < OM_R(0.1) * n2) {
        const om_real c[4] = {v.w, v.x, v.y, v.z};
        int best = best_turn(c, a);
        if (best != a) {
            a = best;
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
    om_quest_terms t;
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
    if (om_quest_solve_b(&bm, OM_R(1.0), 20, &qs, &lam, &axis, &t) < 0) {
        return OM_E_DEGENERATE;
    }
    *q = qs;
    if (lambda_out != NULL) {
        *lambda_out = lam;
    }
    return OM_OK;
}
