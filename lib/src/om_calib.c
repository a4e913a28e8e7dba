/* om_calib.c - corrected = K (raw - b) in front of the filters, and the small dense
 * linear algebra shared by the calibration solvers. */
#include "openmotion/om_calib.h"
#include "openmotion/om_math.h"

void om_calib_sensor_identity(om_calib_sensor *c)
{
    int i, j;
    if (!c) return;
    for (i = 0; i < 3; i++) {
        c->b[i] = OM_R(0.0);
        for (j = 0; j < 3; j++) c->K[i][j] = (i == j) ? OM_R(1.0) : OM_R(0.0);
    }
}

void om_calib_identity(om_calib *c)
{
    if (!c) return;
    om_calib_sensor_identity(&c->acc);
    om_calib_sensor_identity(&c->gyro);
    om_calib_sensor_identity(&c->mag);
}

static om_real det3(const om_real *A)
{
    return A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) +
           A[2] * (A[3] * A[7] - A[4] * A[6]);
}

om_status om_calib_mat3_inv(const om_real *A, om_real *inv)
{
    om_real d, s = OM_R(0.0), r[9], sc;
    int i;
    if (!A || !inv) return OM_E_ARG;
    for (i = 0; i < 9; i++) {
        if (!om_isfinite(A[i])) return OM_E_RANGE;
        s += A[i] * A[i];
    }
    d = det3(A);
    /* singular at working precision: |det| <= 64 eps |A|_F^3 (a rounded exactly singular
     * matrix lands within a few eps |A|^3 of zero) */
    sc = s * om_sqrt(s) * OM_REAL_EPS * OM_R(64.0);
    if (!(om_fabs(d) > sc) || !om_isfinite(d)) return OM_E_RANGE;
    r[0] = (A[4] * A[8] - A[5] * A[7]) / d;
    r[1] = (A[2] * A[7] - A[1] * A[8]) / d;
    r[2] = (A[1] * A[5] - A[2] * A[4]) / d;
    r[3] = (A[5] * A[6] - A[3] * A[8]) / d;
    r[4] = (A[0] * A[8] - A[2] * A[6]) / d;
    r[5] = (A[2] * A[3] - A[0] * A[5]) / d;
    r[6] = (A[3] * A[7] - A[4] * A[6]) / d;
    r[7] = (A[1] * A[6] - A[0] * A[7]) / d;
    r[8] = (A[0] * A[4] - A[1] * A[3]) / d;
    for (i = 0; i < 9; i++) inv[i] = r[i];
    return OM_OK;
}

om_status om_calib_sensor_validate(const om_calib_sensor *c)
{
    om_real inv[9];
    int i;
    if (!c) return OM_E_ARG;
    for (i = 0; i < 3; i++)
        if (!om_isfinite(c->b[i])) return OM_E_RANGE;
    return om_calib_mat3_inv(&c->K[0][0], inv);
}

om_status om_calib_validate(const om_calib *c)
{
    om_status st;
    if (!c) return OM_E_ARG;
    if ((st = om_calib_sensor_validate(&c->acc)) != OM_OK) return st;
    if ((st = om_calib_sensor_validate(&c->gyro)) != OM_OK) return st;
    return om_calib_sensor_validate(&c->mag);
}

om_vec3 om_calib_sensor_apply(const om_calib_sensor *c, om_vec3 raw)
{
    om_real d0 = raw.x - c->b[0], d1 = raw.y - c->b[1], d2 = raw.z - c->b[2];
    return om_v3(c->K[0][0] * d0 + c->K[0][1] * d1 + c->K[0][2] * d2,
                 c->K[1][0] * d0 + c->K[1][1] * d1 + c->K[1][2] * d2,
                 c->K[2][0] * d0 + c->K[2][1] * d1 + c->K[2][2] * d2);
}

om_status om_calib_sensor_unapply(const om_calib_sensor *c, om_vec3 corrected, om_vec3 *raw)
{
    om_real inv[9];
    om_status st;
    if (!c || !raw) return OM_E_ARG;
    st = om_calib_mat3_inv(&c->K[0][0], inv);
    if (st != OM_OK) return st;
    raw->x = inv[0] * corrected.x + inv[1] * corrected.y + inv[2] * corrected.z + c->b[0];
    raw->y = inv[3] * corrected.x + inv[4] * corrected.y + inv[5] * corrected.z + c->b[1];
    raw->z = inv[6] * corrected.x + inv[7] * corrected.y + inv[8] * corrected.z + c->b[2];
    return OM_OK;
}

om_status om_calib_apply(const om_calib *c, om_imu_sample *s)
{
    if (!c || !s) return OM_E_ARG;
    if (s->has & OM_HAS_GYRO) s->gyro_rad_s = om_calib_sensor_apply(&c->gyro, s->gyro_rad_s);
    if (s->has & OM_HAS_ACC) s->acc_m_s2 = om_calib_sensor_apply(&c->acc, s->acc_m_s2);
    if (s->has & OM_HAS_MAG) s->mag_ut = om_calib_sensor_apply(&c->mag, s->mag_ut);
    return OM_OK;
}

/* ---- dense helpers ---------------------------------------------------------- */

om_status om_calib_spd_solve_inplace(int n, om_real *A, const om_real *y, om_real *x)
{
    om_real dmax = OM_R(0.0);
    int i, j, k;
    if (!A || !y || !x || n < 1 || n > OM_CALIB_NMAX) return OM_E_ARG;
    for (i = 0; i < n; i++) {
        om_real d = A[i * n + i];
        if (!om_isfinite(d)) return OM_E_NUMERIC;
        if (d > dmax) dmax = d;
    }
    if (!(dmax > OM_R(0.0))) return OM_E_NUMERIC;
    /* Cholesky, row by row into A's lower triangle: A[i][j] (j <= i) is read once, just
     * before L[i][j] replaces it, and every L it needs is already in place */
    for (i = 0; i < n; i++) {
        for (j = 0; j <= i; j++) {
            om_real s = A[i * n + j];
            for (k = 0; k < j; k++) s -= A[i * n + k] * A[j * n + k];
            if (i == j) {
                /* pivot floor relative to the largest diagonal: a pivot this small means
                 * the direction is not determined at this precision */
                if (!(s > dmax * OM_REAL_EPS * OM_R(16.0)) || !om_isfinite(s)) return OM_E_NUMERIC;
                A[i * n + i] = om_sqrt(s);
            } else {
                A[i * n + j] = s / A[j * n + j];
            }
        }
    }
    /* L z = y into x (x[i] written after y[i] is read: x may alias y), then L^T x = z in place */
    for (i = 0; i < n; i++) {
        om_real s = y[i];
        for (k = 0; k < i; k++) s -= A[i * n + k] * x[k];
        x[i] = s / A[i * n + i];
    }
    for (i = n - 1; i >= 0; i--) {
        om_real s = x[i];
        for (k = i + 1; k < n; k++) s -= A[k * n + i] * x[k];
        x[i] = s / A[i * n + i];
    }
    for (i = 0; i < n; i++)
        if (!om_isfinite(x[i])) return OM_E_NUMERIC;
    return OM_OK;
}

om_status om_calib_spd_solve(int n, const om_real *A, const om_real *y, om_real *x)
{
    om_real L[OM_CALIB_NMAX * OM_CALIB_NMAX];
    int i;
    if (!A || !y || !x || n < 1 || n > OM_CALIB_NMAX) return OM_E_ARG;
    for (i = 0; i < n * n; i++) L[i] = A[i];
    return om_calib_spd_solve_inplace(n, L, y, x);
}

/* Givens rotation of two strided vectors: x <- c x - s y, y <- s x + c y (one out-of-line
 * copy for the three updates of a Jacobi step: a small leaf frame, one body of code) */
static OM_NOINLINE void rotate(om_real *x, om_real *y, int stride, int n, om_real c, om_real s)
{
    int i;
    for (i = 0; i < n; i++, x += stride, y += stride) {
        om_real xi = *x, yi = *y;
        *x = c * xi - s * yi;
        *y = s * xi + c * yi;
    }
}

om_status om_calib_sym_eig_inplace(int n, om_real *a, om_real *eval, om_real *v)
{
    int i, j, p, q, sweep;
    if (!a || !eval || n < 1 || n > OM_CALIB_NMAX) return OM_E_ARG;
    for (i = 0; i < n * n; i++) {
        if (!om_isfinite(a[i])) return OM_E_NUMERIC;
        if (v) v[i] = OM_R(0.0);
    }
    if (v)
        for (i = 0; i < n; i++) v[i * n + i] = OM_R(1.0);
    for (sweep = 0; sweep < 60; sweep++) {
        om_real off = OM_R(0.0), diag = OM_R(0.0);
        for (p = 0; p < n; p++) {
            diag += a[p * n + p] * a[p * n + p];
            for (q = p + 1; q < n; q++) off += a[p * n + q] * a[p * n + q];
        }
        if (!(off > diag * OM_REAL_EPS * OM_REAL_EPS)) break;
        for (p = 0; p < n; p++) {
            for (q = p + 1; q < n; q++) {
                om_real apq = a[p * n + q], theta, t, c, s;
                if (apq == OM_R(0.0)) continue;
                theta = (a[q * n + q] - a[p * n + p]) / (OM_R(2.0) * apq);
                t = (theta >= OM_R(0.0) ? OM_R(1.0) : OM_R(-1.0)) /
                    (om_fabs(theta) + om_sqrt(theta * theta + OM_R(1.0)));
                c = OM_R(1.0) / om_sqrt(t * t + OM_R(1.0));
                s = t * c;
                rotate(a + p, a + q, n, n, c, s);         /* columns p, q of a */
                rotate(a + p * n, a + q * n, 1, n, c, s); /* rows p, q of a */
                if (v) rotate(v + p, v + q, n, n, c, s);  /* columns p, q of v */
            }
        }
        if (sweep == 59) return OM_E_NUMERIC;
    }
    /* sort ascending (selection sort, columns of v follow) */
    for (i = 0; i < n; i++) eval[i] = a[i * n + i];
    for (i = 0; i < n; i++) {
        int m = i;
        for (j = i + 1; j < n; j++)
            if (eval[j] < eval[m]) m = j;
        if (m != i) {
            om_real t = eval[i];
            eval[i] = eval[m];
            eval[m] = t;
            if (v)
                for (j = 0; j < n; j++) {
                    t = v[j * n + i];
                    v[j * n + i] = v[j * n + m];
                    v[j * n + m] = t;
                }
        }
    }
    return OM_OK;
}

om_status om_calib_sym_eig(int n, const om_real *A, om_real *eval, om_real *V)
{
    om_real a[OM_CALIB_NMAX * OM_CALIB_NMAX];
    int i;
    if (!A || !eval || n < 1 || n > OM_CALIB_NMAX) return OM_E_ARG;
    for (i = 0; i < n * n; i++) a[i] = A[i];
    return om_calib_sym_eig_inplace(n, a, eval, V);
}

om_status om_calib_sym3_sqrt_inplace(om_real *A, om_real *V, om_real *S, om_real *Sinv)
{
    om_real r[3], *ri = A; /* A is spent once the eigensolver has run */
    int i, j, k;
    om_status st;
    if (!A || !V) return OM_E_ARG;
    st = om_calib_sym_eig_inplace(3, A, r, V);
    if (st != OM_OK) return st;
    if (!(r[0] > r[2] * OM_REAL_EPS * OM_R(16.0)) || !(r[0] > OM_R(0.0))) return OM_E_NUMERIC;
    for (k = 0; k < 3; k++) {
        r[k] = om_sqrt(r[k]); /* eigenvalue -> its square root, in place */
        ri[k] = OM_R(1.0) / r[k];
    }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            om_real s = OM_R(0.0), si = OM_R(0.0);
            for (k = 0; k < 3; k++) {
                s += V[i * 3 + k] * r[k] * V[j * 3 + k];
                si += V[i * 3 + k] * ri[k] * V[j * 3 + k];
            }
            if (S) S[i * 3 + j] = s;
            if (Sinv) Sinv[i * 3 + j] = si;
        }
    return OM_OK;
}

om_status om_calib_sym3_sqrt(const om_real *A, om_real *S, om_real *Sinv)
{
    om_real a[9], V[9];
    int i, j;
    if (!A) return OM_E_ARG;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) a[i * 3 + j] = OM_R(0.5) * (A[i * 3 + j] + A[j * 3 + i]);
    return om_calib_sym3_sqrt_inplace(a, V, S, Sinv);
}
