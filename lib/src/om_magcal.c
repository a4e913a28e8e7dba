/* om_magcal.c - magnetometer hard/soft-iron calibration: TWOSTEP-style centred least-squares
 * ellipsoid (Gebre-Egziabher et al. 2001), then maximum-likelihood refinement by Newton
 * steps with analytic gradient and Hessian and an Armijo line search (the scheme of
 * Vasconcelos et al. 2011, IEEE TAES 47(2), section IV). */
#include "openmotion/om_magcal.h"
#include "openmotion/om_math.h"

/* Parameters in normalised coordinates x = (raw - c0) / s0:
 * th = [b0 b1 b2 | K00 K11 K22 K01 K02 K12], K symmetric, model |K (x - b)| = 1.
 * Stack: every array beyond a 3x3 lives in the caller's om_magcal (ws), and the solve is
 * split into out-of-line phases so that their frames are not stacked on one another. */
#define NP 9
#define CHUNK 256 /* partial sums per chunk keep float accumulation error ~ sqrt(n) eps */
/* packed index of the upper-triangle entry (a, m), m >= a, of an NP x NP matrix (45 entries) */
#define UT(a, m) ((a) * NP - (a) * ((a) - 1) / 2 + (m) - (a))

static void th_to_K(const om_real *th, om_real K[3][3])
{
    K[0][0] = th[3]; K[1][1] = th[4]; K[2][2] = th[5];
    K[0][1] = K[1][0] = th[6];
    K[0][2] = K[2][0] = th[7];
    K[1][2] = K[2][1] = th[8];
}

static int sample_ok(const om_vec3 *v) { return om_v3_isfinite(*v); }

/* H[a][m] += P[UT(a, m)] over the upper triangle, P cleared (a chunk's partial sums) */
static void flush_ut(om_real *H, om_real *P)
{
    int a, m, k = 0;
    for (a = 0; a < NP; a++)
        for (m = a; m < NP; m++, k++) {
            H[a * NP + m] += P[k];
            P[k] = OM_R(0.0);
        }
}

/* lower triangle from the upper one */
static void symmetrise(om_real *H)
{
    int a, m;
    for (a = 0; a < NP; a++)
        for (m = 0; m < a; m++) H[a * NP + m] = H[m * NP + a];
}

/* cost f = 1/2 sum r^2 over the normalised cloud; if g (and H) are given, also the
 * gradient and the exact Hessian:
 *   r = |y| - 1, y = K d, d = x - b, u = y / |y|
 *   dr/db_a = -(K u)_a, dr/dk_m = u^T E_m d                (E_m: symmetric basis matrix)
 *   d2r = (J^T J - grad r grad r^T) / |y| + C,  C_{b_a,k_m} = -u^T E_m e_a,  J = dy/dth
 *   H = sum grad r grad r^T + r d2r
 * Scratch in ws: Hc, gc (chunk sums), J, gr (per reading). */
static OM_NOINLINE om_real eval_cost(om_magcal *ws, const om_vec3 *raw, size_t n, const om_real *th,
                                     om_real *g, om_real *H)
{
    om_real K[3][3], f = OM_R(0.0), fc = OM_R(0.0);
    om_real *gc = ws->gc, *Hc = ws->Hc, *gr = ws->gr;
    om_real(*J)[NP] = ws->J;
    size_t i, cnt = 0;
    int a, m;
    th_to_K(th, K);
    if (g) {
        for (a = 0; a < NP; a++) g[a] = gc[a] = OM_R(0.0);
    }
    if (H) {
        for (a = 0; a < NP * NP; a++) H[a] = OM_R(0.0);
        for (a = 0; a < UT(NP - 1, NP - 1) + 1; a++) Hc[a] = OM_R(0.0);
    }
    for (i = 0; i < n; i++) {
        om_real x[3], d[3], y[3], rho, r, u[3];
        int c;
        if (!sample_ok(&raw[i])) continue;
        x[0] = (raw[i].x - ws->c0[0]) / ws->s0;
        x[1] = (raw[i].y - ws->c0[1]) / ws->s0;
        x[2] = (raw[i].z - ws->c0[2]) / ws->s0;
        for (c = 0; c < 3; c++) d[c] = x[c] - th[c];
        for (c = 0; c < 3; c++) y[c] = K[c][0] * d[0] + K[c][1] * d[1] + K[c][2] * d[2];
        rho = om_sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
        if (!(rho > OM_R(1e-12))) rho = OM_R(1e-12);
        r = rho - OM_R(1.0);
        fc += OM_R(0.5) * r * r;
        if (g) {
            for (c = 0; c < 3; c++) u[c] = y[c] / rho;
            /* J = [-K | dy/dk]: y_c = sum K_cj d_j with K_01 = K_10 = k01 etc. */
            for (c = 0; c < 3; c++) {
                for (a = 0; a < 3; a++) J[c][a] = -K[c][a];
                for (a = 3; a < NP; a++) J[c][a] = OM_R(0.0);
            }
            J[0][3] = d[0]; J[1][4] = d[1]; J[2][5] = d[2];
            J[0][6] = d[1]; J[1][6] = d[0];
            J[0][7] = d[2]; J[2][7] = d[0];
            J[1][8] = d[2]; J[2][8] = d[1];
            for (a = 0; a < NP; a++) {
                gr[a] = u[0] * J[0][a] + u[1] * J[1][a] + u[2] * J[2][a];
                gc[a] += r * gr[a];
            }
            if (H) {
                om_real w1 = OM_R(1.0) - r / rho, w2 = r / rho, *hp = Hc;
                for (a = 0; a < NP; a++) {
                    for (m = a; m < NP; m++) {
                        om_real jj = J[0][a] * J[0][m] + J[1][a] * J[1][m] + J[2][a] * J[2][m];
                        *hp++ += w1 * gr[a] * gr[m] + w2 * jj;
                    }
                }
                /* C: b_a with k_m, -u^T E_m e_a */
                for (a = 0; a < 3; a++) {
                    Hc[UT(a, 3 + a)] -= r * u[a];            /* diagonal k_a */
                }
                Hc[UT(0, 6)] -= r * u[1]; Hc[UT(1, 6)] -= r * u[0]; /* k01 */
                Hc[UT(0, 7)] -= r * u[2]; Hc[UT(2, 7)] -= r * u[0]; /* k02 */
                Hc[UT(1, 8)] -= r * u[2]; Hc[UT(2, 8)] -= r * u[1]; /* k12 */
            }
        }
        if (++cnt == CHUNK) {
            f += fc;
            fc = OM_R(0.0);
            if (g)
                for (a = 0; a < NP; a++) { g[a] += gc[a]; gc[a] = OM_R(0.0); }
            if (H) flush_ut(H, Hc);
            cnt = 0;
        }
    }
    f += fc;
    if (g)
        for (a = 0; a < NP; a++) g[a] += gc[a];
    if (H) {
        flush_ut(H, Hc);
        symmetrise(H);
    }
    return f;
}

/* centred algebraic ellipsoid (TWOSTEP's first step): with the cloud centred on its
 * centroid (inside the ellipsoid), x^T A x + p^T x = 1 is linear in the 9 unknowns;
 * then b = -A^-1 p / 2, K = sqrt(A / (1 + b^T A b)). Result in ws->th.
 * Scratch in ws: normal matrix in H (Cholesky in place), chunk sums in Hc and gc, regressors
 * in gr, right-hand side in g, solution in step; then A in trial, A^-1 in g, sqrt(A) in gc
 * (its eigenvectors in J). */
static OM_NOINLINE om_status twostep(om_magcal *ws, const om_vec3 *raw, size_t n)
{
    om_real *N = ws->H, *Nc = ws->Hc, *y = ws->g, *yc = ws->gc, *v = ws->step;
    om_real *A = ws->trial, *Ai = ws->g, *S = ws->gc, *th = ws->th, *ph = ws->gr, *b = ws->th, k;
    size_t i, cnt = 0;
    int a, m, c;
    om_status st;
    for (a = 0; a < NP * NP; a++) N[a] = OM_R(0.0);
    for (a = 0; a < UT(NP - 1, NP - 1) + 1; a++) Nc[a] = OM_R(0.0);
    for (a = 0; a < NP; a++) y[a] = yc[a] = OM_R(0.0);
    for (i = 0; i < n; i++) {
        om_real x0, x1, x2, *np = Nc;
        if (!sample_ok(&raw[i])) continue;
        x0 = (raw[i].x - ws->c0[0]) / ws->s0;
        x1 = (raw[i].y - ws->c0[1]) / ws->s0;
        x2 = (raw[i].z - ws->c0[2]) / ws->s0;
        ph[0] = x0 * x0; ph[1] = x1 * x1; ph[2] = x2 * x2;
        ph[3] = OM_R(2.0) * x0 * x1; ph[4] = OM_R(2.0) * x0 * x2; ph[5] = OM_R(2.0) * x1 * x2;
        ph[6] = x0; ph[7] = x1; ph[8] = x2;
        for (a = 0; a < NP; a++) {
            yc[a] += ph[a];
            for (m = a; m < NP; m++) *np++ += ph[a] * ph[m];
        }
        if (++cnt == CHUNK) {
            flush_ut(N, Nc);
            for (a = 0; a < NP; a++) { y[a] += yc[a]; yc[a] = OM_R(0.0); }
            cnt = 0;
        }
    }
    flush_ut(N, Nc);
    for (a = 0; a < NP; a++) y[a] += yc[a];
    symmetrise(N);
    st = om_calib_spd_solve_inplace(NP, N, y, v);
    if (st != OM_OK) return OM_E_DEGENERATE;
    A[0] = v[0]; A[4] = v[1]; A[8] = v[2];
    A[1] = A[3] = v[3];
    A[2] = A[6] = v[4];
    A[5] = A[7] = v[5];
    if (om_calib_mat3_inv(A, Ai) != OM_OK) return OM_E_NUMERIC;
    for (c = 0; c < 3; c++) b[c] = OM_R(-0.5) * (Ai[c * 3 + 0] * v[6] + Ai[c * 3 + 1] * v[7] + Ai[c * 3 + 2] * v[8]);
    k = OM_R(1.0);
    for (a = 0; a < 3; a++)
        for (m = 0; m < 3; m++) k += b[a] * A[a * 3 + m] * b[m];
    if (!(k > OM_R(0.0))) return OM_E_NUMERIC;
    for (a = 0; a < 9; a++) A[a] /= k;
    /* A is symmetric by construction: om_calib_sym3_sqrt()'s symmetrisation would be exact */
    if (om_calib_sym3_sqrt_inplace(A, &ws->J[0][0], S, NULL) != OM_OK) return OM_E_NUMERIC; /* not an ellipsoid */
    /* th[0..2] = b already */
    th[3] = S[0]; th[4] = S[4]; th[5] = S[8];
    th[6] = S[1]; th[7] = S[2]; th[8] = S[5];
    return OM_OK;
}

/* K in ws->trial (spent by then) */
static void to_result(om_magcal *ws, const om_real *th, om_real field_cfg, om_calib_sensor *cal,
                      om_real *field)
{
    om_real(*K)[3] = (om_real(*)[3])ws->trial, det, F;
    int i, j;
    th_to_K(th, K);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) K[i][j] /= ws->s0;
    det = K[0][0] * (K[1][1] * K[2][2] - K[1][2] * K[2][1]) - K[0][1] * (K[1][0] * K[2][2] - K[1][2] * K[2][0]) +
          K[0][2] * (K[1][0] * K[2][1] - K[1][1] * K[2][0]);
    if (field_cfg > OM_R(0.0))
        F = field_cfg;
    else
        F = om_exp(-om_log(om_fabs(det)) / OM_R(3.0)); /* det(F K) = 1 */
    for (i = 0; i < 3; i++) {
        cal->b[i] = ws->c0[i] + ws->s0 * th[i];
        for (j = 0; j < 3; j++) cal->K[i][j] = F * K[i][j];
    }
    *field = F;
}

om_status om_magcal_residual(const om_calib_sensor *cal, const om_vec3 *raw, size_t n, om_real field,
                             om_real *rms, om_real *mean)
{
    om_real s = OM_R(0.0), sm = OM_R(0.0), sc = OM_R(0.0), smc = OM_R(0.0);
    size_t i, used = 0, cnt = 0;
    if (!cal || !raw || !rms || !mean) return OM_E_ARG;
    for (i = 0; i < n; i++) {
        om_vec3 c;
        om_real e, nn;
        if (!sample_ok(&raw[i])) continue;
        c = om_calib_sensor_apply(cal, raw[i]);
        nn = om_v3_norm(c);
        e = nn - field;
        sc += e * e;
        smc += nn;
        used++;
        if (++cnt == CHUNK) { s += sc; sm += smc; sc = smc = OM_R(0.0); cnt = 0; }
    }
    s += sc;
    sm += smc;
    if (!used) return OM_E_NODATA;
    *rms = om_sqrt(s / (om_real)used);
    *mean = sm / (om_real)used;
    return OM_OK;
}

/* centroid c0, RMS radius s0 and the spread ratio of the cloud (two passes, so that float
 * keeps its precision); res->n_used / n_rejected / spread_ratio set */
static OM_NOINLINE om_status prepare(om_magcal *ws, const om_magcal_config *cfg, const om_vec3 *raw, size_t n,
                                     om_magcal_result *res)
{
    om_real cov[9], ev[3];
    size_t i, used = 0;
    int a, m;
    ws->c0[0] = ws->c0[1] = ws->c0[2] = OM_R(0.0);
    for (i = 0; i < n; i++) {
        if (!sample_ok(&raw[i])) continue;
        used++;
    }
    res->n_used = (uint32_t)used;
    res->n_rejected = (uint32_t)(n - used);
    if (used < 12) return OM_E_NODATA;
    {
        /* a first reading as the shift removes most of the offset before summing */
        om_vec3 ref = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0)), acc = ref;
        for (i = 0; i < n; i++)
            if (sample_ok(&raw[i])) { ref = raw[i]; break; }
        for (i = 0; i < n; i++)
            if (sample_ok(&raw[i])) acc = om_v3_add(acc, om_v3_sub(raw[i], ref));
        acc = om_v3_scale(acc, OM_R(1.0) / (om_real)used);
        ws->c0[0] = ref.x + acc.x;
        ws->c0[1] = ref.y + acc.y;
        ws->c0[2] = ref.z + acc.z;
    }
    for (a = 0; a < 9; a++) cov[a] = OM_R(0.0);
    for (i = 0; i < n; i++) {
        om_real d[3];
        if (!sample_ok(&raw[i])) continue;
        d[0] = raw[i].x - ws->c0[0];
        d[1] = raw[i].y - ws->c0[1];
        d[2] = raw[i].z - ws->c0[2];
        for (a = 0; a < 3; a++)
            for (m = 0; m < 3; m++) cov[a * 3 + m] += d[a] * d[m];
    }
    for (a = 0; a < 9; a++) cov[a] /= (om_real)used;
    ws->s0 = om_sqrt(cov[0] + cov[4] + cov[8]);
    if (!(ws->s0 > OM_R(0.0)) || !om_isfinite(ws->s0)) {
        res->spread_ratio = OM_R(0.0);
        return OM_E_DEGENERATE;
    }
    if (om_calib_sym_eig_inplace(3, cov, ev, NULL) != OM_OK) return OM_E_NUMERIC;
    res->spread_ratio = ev[2] > OM_R(0.0) ? om_sqrt(om_clamp(ev[0], OM_R(0.0), ev[2]) / ev[2]) : OM_R(0.0);
    if (res->spread_ratio < cfg->min_spread) return OM_E_DEGENERATE;
    return OM_OK;
}

/* ML refinement of ws->th from its cost f: Newton with Armijo backtracking, gradient step
 * when H is not PD */
static OM_NOINLINE void refine(om_magcal *ws, const om_magcal_config *cfg, const om_vec3 *raw, size_t n,
                                  om_real f, om_magcal_result *res)
{
    om_real tol = OM_REAL_EPS * OM_R(64.0);
    int a, it;
    for (it = 0; cfg->refine && it < cfg->max_iter; it++) {
        om_real gd = OM_R(0.0), alpha = OM_R(1.0), fn = f, smax = OM_R(0.0), hmax = OM_R(0.0);
        int newton = 1, k, accepted = 0;
        f = eval_cost(ws, raw, n, ws->th, ws->g, ws->H);
        /* the Cholesky below overwrites H's diagonal: the gradient step's scale first */
        for (a = 0; a < NP; a++)
            if (ws->H[a * NP + a] > hmax) hmax = ws->H[a * NP + a];
        for (a = 0; a < NP; a++) ws->g[a] = -ws->g[a];
        if (om_calib_spd_solve_inplace(NP, ws->H, ws->g, ws->step) != OM_OK) newton = 0;
        for (a = 0; a < NP; a++) ws->g[a] = -ws->g[a];
        if (newton) {
            for (a = 0; a < NP; a++) gd += ws->g[a] * ws->step[a];
            if (!(gd < OM_R(0.0))) newton = 0;
        }
        if (!newton) {
            if (!(hmax > OM_R(0.0))) hmax = (om_real)res->n_used;
            gd = OM_R(0.0);
            for (a = 0; a < NP; a++) {
                ws->step[a] = -ws->g[a] / hmax;
                gd += ws->g[a] * ws->step[a];
            }
        }
        if (!(gd < OM_R(0.0))) { res->converged = 1; break; } /* zero gradient */
        for (k = 0; k < 40; k++) {
            for (a = 0; a < NP; a++) ws->trial[a] = ws->th[a] + alpha * ws->step[a];
            fn = eval_cost(ws, raw, n, ws->trial, NULL, NULL);
            if (om_isfinite(fn) && fn <= f + OM_R(1e-4) * alpha * gd) { accepted = 1; break; }
            alpha *= OM_R(0.5);
        }
        if (!accepted) { res->converged = 1; break; } /* no decrease at this precision */
        for (a = 0; a < NP; a++) {
            om_real s = om_fabs(alpha * ws->step[a]);
            if (s > smax) smax = s;
            ws->th[a] = ws->trial[a];
        }
        f = fn;
        res->iterations++;
        if (newton) res->newton_steps++;
        else res->gradient_steps++;
        if (smax < tol) { res->converged = 1; break; }
    }
    if (!cfg->refine) res->converged = 1;
}

/* the refined K must stay positive definite (a reflection would fit |.| equally): the test
 * of om_calib_sym3_sqrt() (K is symmetric by construction, so its symmetrisation is exact)
 * on its eigenvalues alone; then the Hessian's condition number, and the result */
static OM_NOINLINE om_status finish(om_magcal *ws, const om_magcal_config *cfg, const om_vec3 *raw, size_t n,
                                    om_magcal_result *res)
{
    om_real *K = ws->trial, *ev = ws->step, f;
    th_to_K(ws->th, (om_real(*)[3])K);
    if (om_calib_sym_eig_inplace(3, K, ev, NULL) != OM_OK || !(ev[0] > ev[2] * OM_REAL_EPS * OM_R(16.0)) ||
        !(ev[0] > OM_R(0.0)))
        return OM_E_NUMERIC;
    f = eval_cost(ws, raw, n, ws->th, ws->g, ws->H);
    if (om_calib_sym_eig_inplace(NP, ws->H, ev, NULL) == OM_OK && ev[0] > OM_R(0.0))
        res->cond = ev[NP - 1] / ev[0];
    else
        res->cond = OM_R(1.0) / OM_REAL_EPS;
    to_result(ws, ws->th, cfg->field, &res->cal, &res->field);
    res->residual_rms = res->field * om_sqrt(OM_R(2.0) * f / (om_real)res->n_used);
    res->residual_twostep *= res->field;
    {
        om_real s2 = OM_R(2.0) * f / (om_real)res->n_used;
        s2 = s2 > OM_R(1e-30) ? s2 : OM_R(1e-30);
        /* per sample: 1/2 log(2 pi s^2) + 1/2, in the normalised unit */
        res->nll = OM_R(0.5) * om_log(OM_R(2.0) * OM_PI * s2) + OM_R(0.5);
    }
    return OM_OK;
}

om_status om_magcal_solve(om_magcal *ws, const om_magcal_config *cfg_in, const om_vec3 *raw, size_t n,
                          om_magcal_result *res)
{
    static const om_magcal_config dflt = OM_MAGCAL_CONFIG_DEFAULT;
    const om_magcal_config *cfg = cfg_in ? cfg_in : &dflt; /* read only: no copy on the stack */
    om_real f;
    int a;
    om_status st;
    if (!ws || !raw || !res) return OM_E_ARG;
    if (!(cfg->field >= OM_R(0.0)) || !om_isfinite(cfg->field) || cfg->max_iter < 1 || cfg->max_iter > 500 ||
        !(cfg->min_spread >= OM_R(0.0)) || !(cfg->min_spread < OM_R(1.0)))
        return OM_E_ARG;
    for (a = 0; a < (int)sizeof(*res); a++) ((unsigned char *)res)[a] = 0;
    om_calib_sensor_identity(&res->cal);
    st = prepare(ws, cfg, raw, n, res);
    if (st != OM_OK) return st;
    st = twostep(ws, raw, n);
    if (st != OM_OK) return st;
    f = eval_cost(ws, raw, n, ws->th, NULL, NULL);
    res->residual_twostep = om_sqrt(OM_R(2.0) * f / (om_real)res->n_used);
    refine(ws, cfg, raw, n, f, res);
    return finish(ws, cfg, raw, n, res);
}
