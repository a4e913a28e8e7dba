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

#define NMAX_QUEST 16

/* Size: a -Os build (OM_SMALL) solves on K itself (the one 4x4 mat-vec recursion of
 * Cayley-Hamilton: power sums, the adjugate column, see om_quest_solve_b there): the same
 * method (Newton on the same characteristic polynomial, the same eigenvector and frame
 * choice), float-rounding-level differences; -O2 keeps Shuster's written-out terms. Newton's
 * iteration (newton_root) is shared by both. */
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
/* SHARED_INLINE: a step both forms (size build and -O2) share, inlined into each (the same
 * code as written out in place) */
#if defined(__GNUC__) || defined(__clang__)
#define SHARED_INLINE inline __attribute__((always_inline))
#else
#define SHARED_INLINE inline
#endif

#if !OM_SMALL
/* M v of the row-major 3x3 matrix at m */
static HOT_INLINE om_vec3 mat_vec(const om_real *m, om_vec3 v)
{
    return om_v3(m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
                 m[6] * v.x + m[7] * v.y + m[8] * v.z);
}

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

#if !OM_SMALL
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

#endif

/* Newton-Raphson on the characteristic polynomial lambda^4 - apb lambda^2 - c lambda + k0 = 0
 * (Shuster's apb = a + b, c, k0 = ab + c sigma - d) from lam0; both forms.
 * Returns 0 when it converged to a finite root. */
static SHARED_INLINE int newton_root(om_real apb, om_real c, om_real k0, om_real lam0, int max_iter,
                                     om_real *lam_out)
{
    om_real lam = lam0;
    const om_real tol = OM_REAL_IS_DOUBLE ? OM_R(1e-12) : OM_R(1e-6);
    int i;
    for (i = 0; i < max_iter; i++) {
        om_real l2 = lam * lam;
        om_real f = (l2 - apb) * l2 - c * lam + k0;
        om_real fp = OM_R(4.0) * l2 * lam - OM_R(2.0) * apb * lam - c;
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

#if !OM_SMALL
/* Shuster's coefficients of the terms: a = sigma^2 - kappa, b = sigma^2 + z.z, c = Delta + z.Sz,
 * d = |Sz|^2 */
static int quest_newton(const om_quest_terms *t, om_real lam0, int max_iter, om_real *lam_out)
{
    om_real zz = om_v3_dot(t->z, t->z);
    om_real a = t->sigma * t->sigma - t->kappa;
    om_real bb = t->sigma * t->sigma + zz;
    om_real c = t->delta + om_v3_dot(t->z, t->sz);
    om_real d = om_v3_dot(t->sz, t->sz);
    om_real k0 = a * bb + c * t->sigma - d;
    return newton_root(a + bb, c, k0, lam0, max_iter, lam_out);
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

#endif

#if OM_SMALL
/* Size build: Davenport's K straight from B, scalar-first: K00 = sigma, K0i = Ki0 = z_i,
 * Kij = B_ij + B_ji - sigma delta_ij (the same sums as terms_from_b and k_full, unturned) */
static void k_of_b(const om_mat3 *b, om_real k[4][4])
{
    om_real sigma = b->m[0][0] + b->m[1][1] + b->m[2][2];
    int i, j;
    k[0][0] = sigma;
    for (i = 0; i < 3; i++) {
        int i1 = i == 2 ? 0 : i + 1, i2 = i == 0 ? 2 : i - 1;
        k[0][i + 1] = k[i + 1][0] = b->m[i1][i2] - b->m[i2][i1];
        for (j = 0; j < 3; j++) {
            k[i + 1][j + 1] = b->m[i][j] + b->m[j][i] - (i == j ? sigma : OM_R(0.0));
        }
    }
}

void om_quest_k_from_b(const om_mat3 *b, om_real k[4][4]) { k_of_b(b, k); }
#else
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
#endif


/* The robust fallback when Newton does not converge (a near-multiple top root): K's
 * eigenvalues lie in [-1, 1] (normalised weights), so M = K + I is positive semi-definite
 * with K's eigenvectors; repeated squaring M <- M^2 / tr(M^2) is the power method with 2^10
 * steps (eigenvalue ratio r -> r^1024), after which M is the projector onto the top
 * eigenvector(s), trace 1, and tr(K M) is K's largest eigenvalue (NaN or 0 when M vanishes
 * or is not finite). K of any turned frame will do (similar matrices). Full 4x4 storage
 * (plain loops, 128 bytes of stack); the products stay exactly symmetric (the same terms in
 * the same order for (i, j) and (j, i)). */
#if OM_SMALL
/* size build: v <- A v for a 4x4 A (every 4x4 product of the size-build solver) */
static void mv4(om_real a[4][4], om_real v[4])
{
    om_real t[4];
    int i, l;
    for (i = 0; i < 4; i++) {
        t[i] = OM_R(0.0);
        for (l = 0; l < 4; l++) {
            t[i] += a[i][l] * v[l];
        }
    }
    om_memcpy(v, t, sizeof(t));
}

/* size build: the same on K(B) in k (scalar-first), which it overwrites (64 bytes of stack
 * fewer); M^2 row by row, M p_j with p_j = row j of M (M symmetric: the same products in the
 * same order for (i, j) and (j, i)) */
static OM_NOINLINE om_real top_lambda(const om_mat3 *b, om_real m[4][4])
{
    om_real p[4][4], tr = OM_R(0.0);
    int i, j, it;
    for (i = 0; i < 4; i++) {
        m[i][i] += OM_R(1.0);
    }
    for (it = 0; it < 10; it++) {
        tr = OM_R(0.0);
        for (j = 0; j < 4; j++) {
            om_memcpy(p[j], m[j], sizeof(p[j]));
            mv4(m, p[j]);
            tr += p[j][j];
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
    k_of_b(b, p);
    tr = OM_R(0.0);
    for (i = 0; i < 4; i++) {
        for (j = 0; j < 4; j++) {
            tr += p[i][j] * m[i][j];
        }
    }
    return tr;
}
#else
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
#endif

#if !OM_SMALL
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

/* (-O2 form; the size build chooses by the adjugate's diagonal.) The turn whose frame has the
 * largest scalar part: in the frame turned about axis i the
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
#endif

#if OM_SMALL
/* Size build: the same method on K itself (scalar-first), without recomputing the terms per
 * frame. With p(l) = det(l I - K) = l^4 + c2 l^2 + c1 l + c0 (tr K = 0), Cayley-Hamilton gives
 * adj(l I - K) = l^3 I + l^2 M2 + l M3 + M4, M2 = K, M3 = K M2 + c2 I, M4 = K M3 + c1 I; at
 * l = lambda_max it is prod_j (lambda_max - l_j) q q^T, so column i is q scaled by q_i: column 0
 * is Shuster's vector (x, gamma) of the untouched frame, column i the one of the frame turned
 * about axis i - 1, unturned (Shuster's sequential rotations as a choice of column; the same
 * tests pick it as below). The coefficients by Newton's identities from the power sums
 * p_k = tr K^k: c2 = -p2 / 2, c1 = -p3 / 3, c0 = -(p4 + c2 p2) / 4. */

/* column col of adj(lam I - K) into v, by Horner on the mat-vec recursion (c = -c1, -c2);
 * returns |v|^2 */
static om_real adj_column(om_real k[4][4], const om_real c[2], om_real lam, int col, om_real v[4])
{
    om_real m[4], n2 = OM_R(0.0);
    int s, i;
    for (i = 0; i < 4; i++) {
        m[i] = v[i] = i == col ? OM_R(1.0) : OM_R(0.0);
    }
    for (s = 2; s >= 0; s--) { /* M2 = K M1 (c3 = 0), then + c2 I, + c1 I */
        mv4(k, m);
        if (s < 2) {
            m[col] -= c[s];
        }
        n2 = OM_R(0.0);
        for (i = 0; i < 4; i++) {
            v[i] = lam * v[i] + m[i];
            n2 += v[i] * v[i];
        }
    }
    return n2;
}

int om_quest_solve_b(const om_mat3 *b, om_real lam0, int max_iter, om_quat *q_io, om_real *lam_out, int *axis,
                     om_quest_terms *t)
{
    om_real k[4][4], c[2], v[4], u[4], p2 = OM_R(0.0), p3 = OM_R(0.0), p4 = OM_R(0.0), lam, lr, n2, s;
    int i, j, col = *axis + 1, fallback = 0;
    const om_real degen2 = OM_REAL_IS_DOUBLE ? OM_R(1e-24) : OM_R(1e-8);
    (void)t;
    k_of_b(b, k);
    /* p_k = sum_i e_i^T K^k e_i: with u = K e_i (row i, K symmetric) and w = K u,
     * p2 = sum u.u, p3 = sum u.w, p4 = sum w.w */
    for (i = 0; i < 4; i++) {
        om_memcpy(v, k[i], sizeof(v));
        mv4(k, v);
        for (j = 0; j < 4; j++) {
            p2 += k[i][j] * k[i][j];
            p3 += k[i][j] * v[j];
            p4 += v[j] * v[j];
        }
    }
    /* c[1] = -c2 (Newton's apb), c[0] = -c1 (Newton's c), k0 = c0 */
    c[1] = OM_R(0.5) * p2;
    c[0] = p3 * (OM_R(1.0) / OM_R(3.0));
    if (newton_root(c[1], c[0], OM_R(-0.25) * (p4 - c[1] * p2), lam0, max_iter, &lam) != 0) {
        lam = top_lambda(b, k);
        if (!om_isfinite(lam)) {
            return -1;
        }
        fallback = 1;
        k_of_b(b, k);
    }
    lr = lam;
    n2 = adj_column(k, c, lam, col, v);
    /* the columns at the Rayleigh quotient v^T K v / |v|^2 of this one, when it is determined:
     * lambda to second order in the vector's error, where Newton's root carries the rounding
     * of the polynomial (power sums); in float the eigenvector comes ~10x closer to the
     * q-method's. The returned lambda stays Newton's (an upper bound, where REQUEST's next
     * Newton starts). */
    if (n2 >= degen2) {
        om_memcpy(u, v, sizeof(u));
        mv4(k, u);
        s = OM_R(0.0);
        for (i = 0; i < 4; i++) {
            s += u[i] * v[i];
        }
        lr = s / n2;
        n2 = adj_column(k, c, lr, col, v);
    }
    /* the column not determined (exactly 180 deg in the frame in use: it vanishes), or
     * q_col^2 <= 0.1 (more than ~140 deg from that frame): the frame of the largest q_i^2, i.e.
     * the largest diagonal entry of adj(lam I - K) (prod_j (lam - l_j) q_i^2) */
    if (!(n2 >= degen2) || !(v[col] * v[col] > OM_R(0.1) * n2)) {
        om_real dmax = OM_R(0.0);
        for (i = 0; i < 4; i++) {
            (void)adj_column(k, c, lr, i, v);
            if (v[i] > dmax) {
                dmax = v[i];
                col = i;
            }
        }
        n2 = adj_column(k, c, lr, col, v);
    }
    if (!(n2 >= degen2) || !om_isfinite(n2)) {
        return -1;
    }
    fallback |= col != *axis + 1 ? 2 : 0;
    *axis = col - 1;
    s = OM_R(1.0) / om_sqrt(n2);
    if (v[0] * q_io->w + v[1] * q_io->x + v[2] * q_io->y + v[3] * q_io->z < OM_R(0.0)) {
        s = -s;
    }
    *q_io = om_q(v[0] * s, v[1] * s, v[2] * s, v[3] * s);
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
    om_memset(&bm, 0, sizeof(bm));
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
