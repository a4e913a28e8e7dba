/* om_acccal.c - accelerometer multi-position least squares (Freescale/NXP AN4399 style):
 * |K (a_i - b)| = g at every static pose, Gauss-Newton with backtracking. */
#include "openmotion/om_acccal.h"
#include "openmotion/om_math.h"

#define NT 9 /* full parameter vector th = [b0 b1 b2 | Kxx Kyy Kzz Kxy Kxz Kyz] */

static void th_to_K(const om_real *th, om_real K[3][3])
{
    K[0][0] = th[3]; K[1][1] = th[4]; K[2][2] = th[5];
    K[0][1] = K[1][0] = th[6];
    K[0][2] = K[2][0] = th[7];
    K[1][2] = K[2][1] = th[8];
}

/* free-parameter count and the map from free parameter j to th: dth = sum_j q_j T[:, j] */
static int model_map(int model, om_real T[NT][NT])
{
    int i, j, p;
    for (i = 0; i < NT; i++)
        for (j = 0; j < NT; j++) T[i][j] = OM_R(0.0);
    for (i = 0; i < 3; i++) T[i][i] = OM_R(1.0);
    if (model == OM_ACCCAL_GAIN) {
        T[3][3] = T[4][3] = T[5][3] = OM_R(1.0);
        p = 4;
    } else if (model == OM_ACCCAL_DIAG) {
        for (i = 3; i < 6; i++) T[i][i] = OM_R(1.0);
        p = 6;
    } else {
        for (i = 3; i < NT; i++) T[i][i] = OM_R(1.0);
        p = 9;
    }
    return p;
}

/* residual r = |K (a - b)| - g and its gradient with respect to th */
static om_real resid(const om_real *th, om_vec3 a, om_real g, om_real *grad)
{
    om_real K[3][3], d[3], y[3], rho, u[3];
    int c;
    th_to_K(th, K);
    d[0] = a.x - th[0]; d[1] = a.y - th[1]; d[2] = a.z - th[2];
    for (c = 0; c < 3; c++) y[c] = K[c][0] * d[0] + K[c][1] * d[1] + K[c][2] * d[2];
    rho = om_sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
    if (!(rho > OM_R(1e-12))) rho = OM_R(1e-12);
    if (grad) {
        for (c = 0; c < 3; c++) u[c] = y[c] / rho;
        for (c = 0; c < 3; c++) grad[c] = -(K[0][c] * u[0] + K[1][c] * u[1] + K[2][c] * u[2]);
        grad[3] = u[0] * d[0];
        grad[4] = u[1] * d[1];
        grad[5] = u[2] * d[2];
        grad[6] = u[0] * d[1] + u[1] * d[0];
        grad[7] = u[0] * d[2] + u[2] * d[0];
        grad[8] = u[1] * d[2] + u[2] * d[1];
    }
    return rho - g;
}

/* normal equations of the free parameters: N = Jq^T Jq, y = -Jq^T r, cost = 1/2 sum r^2 */
static om_real normal_eq(const om_real *th, const om_vec3 *a, size_t n, om_real g, om_real T[NT][NT], int p,
                         om_real *N, om_real *y)
{
    om_real cost = OM_R(0.0);
    size_t i;
    int j, k, l;
    for (j = 0; j < p * p; j++) N[j] = OM_R(0.0);
    for (j = 0; j < p; j++) y[j] = OM_R(0.0);
    for (i = 0; i < n; i++) {
        om_real gr[NT], jq[NT], r;
        if (!om_v3_isfinite(a[i])) continue;
        r = resid(th, a[i], g, gr);
        cost += OM_R(0.5) * r * r;
        for (j = 0; j < p; j++) {
            jq[j] = OM_R(0.0);
            for (l = 0; l < NT; l++) jq[j] += gr[l] * T[l][j];
        }
        for (j = 0; j < p; j++) {
            y[j] -= jq[j] * r;
            for (k = 0; k < p; k++) N[j * p + k] += jq[j] * jq[k];
        }
    }
    return cost;
}

static om_real cost_of(const om_real *th, const om_vec3 *a, size_t n, om_real g)
{
    om_real c = OM_R(0.0);
    size_t i;
    for (i = 0; i < n; i++) {
        om_real r;
        if (!om_v3_isfinite(a[i])) continue;
        r = resid(th, a[i], g, NULL);
        c += OM_R(0.5) * r * r;
    }
    return c;
}

/* condition number of N in natural units: a bias change and a K change of g x its value
 * move the corrected reading by the same amount, so K's columns are scaled by 1/g (a
 * per-column Jacobi scaling would blow up the numerically tiny columns of unexcited
 * parameters into O(1) noise); eigenvectors in V */
static om_real scaled_cond(int p, const om_real *N, om_real g, om_real *ev, om_real *V)
{
    om_real S[NT * NT], dg[NT];
    int j, k;
    for (j = 0; j < p; j++) dg[j] = j < 3 ? OM_R(1.0) : OM_R(1.0) / g;
    for (j = 0; j < p; j++)
        for (k = 0; k < p; k++) S[j * p + k] = N[j * p + k] * dg[j] * dg[k];
    if (om_calib_sym_eig(p, S, ev, V) != OM_OK) return OM_R(1.0) / OM_REAL_EPS;
    if (!(ev[0] > ev[p - 1] * OM_REAL_EPS)) return OM_R(1.0) / OM_REAL_EPS;
    return ev[p - 1] / ev[0];
}

static om_status fit_model(const om_acccal_config *cfg, const om_vec3 *a, size_t n, int model, om_real *th,
                           om_real *cond, int *iters)
{
    om_real T[NT][NT], N[NT * NT], y[NT], q[NT], ev[NT], trial[NT], cost, mean = OM_R(0.0);
    int p = model_map(model, T), it, j, l, used = 0;
    size_t i;
    for (i = 0; i < n; i++)
        if (om_v3_isfinite(a[i])) { mean += om_v3_norm(a[i]); used++; }
    mean /= (om_real)used;
    for (j = 0; j < NT; j++) th[j] = OM_R(0.0);
    th[3] = th[4] = th[5] = mean > OM_R(0.0) ? cfg->g_m_s2 / mean : OM_R(1.0);
    *iters = 0;
    for (it = 0; it < cfg->max_iter; it++) {
        om_real step = OM_R(0.0), alpha = OM_R(1.0), c2 = OM_R(0.0);
        int ok = 0, k;
        cost = normal_eq(th, a, n, cfg->g_m_s2, T, p, N, y);
        /* a tiny Levenberg term keeps an exactly determined system solvable */
        for (j = 0; j < p; j++) N[j * p + j] *= OM_R(1.0) + OM_REAL_EPS * OM_R(4.0);
        if (om_calib_spd_solve(p, N, y, q) != OM_OK) return OM_E_DEGENERATE;
        for (k = 0; k < 30; k++) {
            for (l = 0; l < NT; l++) {
                om_real dl = OM_R(0.0);
                for (j = 0; j < p; j++) dl += T[l][j] * q[j];
                trial[l] = th[l] + alpha * dl;
            }
            c2 = cost_of(trial, a, n, cfg->g_m_s2);
            if (om_isfinite(c2) && c2 <= cost) { ok = 1; break; }
            alpha *= OM_R(0.5);
        }
        if (!ok) break; /* no decrease at this precision: converged */
        for (l = 0; l < NT; l++) {
            om_real s = om_fabs(trial[l] - th[l]);
            if (s > step) step = s;
            th[l] = trial[l];
        }
        (*iters)++;
        if (step < OM_REAL_EPS * OM_R(16.0) || c2 == OM_R(0.0)) break;
    }
    (void)normal_eq(th, a, n, cfg->g_m_s2, T, p, N, y);
    *cond = scaled_cond(p, N, cfg->g_m_s2, ev, NULL);
    return OM_OK;
}

om_status om_acccal_solve(const om_acccal_config *cfg_in, const om_vec3 *means, size_t n, om_acccal_result *res)
{
    om_acccal_config cfg = OM_ACCCAL_CONFIG_DEFAULT;
    om_real th[NT], cond = OM_R(0.0), T[NT][NT], N[NT * NT], y[NT], ev[NT], V[NT * NT];
    size_t i;
    int used = 0, model, iters = 0, j, k;
    om_status st = OM_E_DEGENERATE;
    if (!means || !res) return OM_E_ARG;
    if (cfg_in) cfg = *cfg_in;
    if (!(cfg.g_m_s2 > OM_R(0.0)) || !om_isfinite(cfg.g_m_s2) || cfg.max_iter < 1 || cfg.max_iter > 200 ||
        !(cfg.max_cond > OM_R(1.0)) ||
        (cfg.model != OM_ACCCAL_AUTO && cfg.model != OM_ACCCAL_GAIN && cfg.model != OM_ACCCAL_DIAG &&
         cfg.model != OM_ACCCAL_SYM))
        return OM_E_ARG;
    for (j = 0; j < (int)sizeof(*res); j++) ((unsigned char *)res)[j] = 0;
    om_calib_sensor_identity(&res->cal);
    for (i = 0; i < n; i++)
        if (om_v3_isfinite(means[i]) && om_v3_norm(means[i]) > OM_R(0.0)) used++;
    res->n_poses = used;
    if (used < 4 || (cfg.model != OM_ACCCAL_AUTO && used < cfg.model)) return OM_E_NODATA;

    if (cfg.model != OM_ACCCAL_AUTO) {
        model = cfg.model;
        st = fit_model(&cfg, means, n, model, th, &cond, &iters);
        if (st == OM_OK && cond > cfg.max_cond) st = OM_E_DEGENERATE;
    } else {
        static const int order[3] = { OM_ACCCAL_SYM, OM_ACCCAL_DIAG, OM_ACCCAL_GAIN };
        model = OM_ACCCAL_GAIN;
        for (k = 0; k < 3; k++) {
            if (used < order[k]) continue;
            model = order[k];
            st = fit_model(&cfg, means, n, model, th, &cond, &iters);
            if (st == OM_OK && cond <= cfg.max_cond) break;
            st = OM_E_DEGENERATE;
        }
    }
    res->model = model;
    res->cond = cond;
    res->iterations = iters;
    /* what the poses determine: the full SYM model's normal matrix at this solution */
    (void)model_map(OM_ACCCAL_SYM, T);
    if (st == OM_OK) {
        (void)normal_eq(th, means, n, cfg.g_m_s2, T, NT, N, y);
        res->cond_sym = scaled_cond(NT, N, cfg.g_m_s2, ev, V);
        for (k = 0; k < NT; k++) {
            if (ev[k] * cfg.max_cond >= ev[NT - 1] && ev[k] > OM_R(0.0)) continue;
            for (j = 0; j < NT; j++)
                if (om_fabs(V[j * NT + k]) > OM_R(0.2)) res->undetermined |= 1u << j;
        }
    } else {
        res->cond_sym = OM_R(1.0) / OM_REAL_EPS;
        res->undetermined = 0x1ffu;
        return st;
    }
    {
        om_real ss = OM_R(0.0), mx = OM_R(0.0);
        th_to_K(th, res->cal.K);
        res->cal.b[0] = th[0];
        res->cal.b[1] = th[1];
        res->cal.b[2] = th[2];
        for (i = 0; i < n; i++) {
            om_real r;
            if (!om_v3_isfinite(means[i])) continue;
            r = resid(th, means[i], cfg.g_m_s2, NULL);
            ss += r * r;
            if (om_fabs(r) > mx) mx = om_fabs(r);
        }
        res->residual_rms_m_s2 = om_sqrt(ss / (om_real)used);
        res->residual_max_m_s2 = mx;
        res->dof = used - model;
        if (om_calib_sensor_validate(&res->cal) != OM_OK) return OM_E_NUMERIC;
    }
    return OM_OK;
}
