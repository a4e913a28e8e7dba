/* om_gyrocal.c - gyroscope scale factors and misalignments from opposite turns
 * (Zhang et al. 2009), bias from the rests. */
#include "openmotion/om_gyrocal.h"
#include "openmotion/om_math.h"

void om_gyrocal_integrator_reset(om_gyrocal_integrator *it)
{
    if (!it) return;
    it->sum = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    it->comp = it->sum;
    it->duration_s = OM_R(0.0);
}

static void kahan(om_real *s, om_real *c, om_real x)
{
    om_real y = x - *c, t = *s + y;
    *c = (t - *s) - y;
    *s = t;
}

om_status om_gyrocal_integrator_add(om_gyrocal_integrator *it, om_vec3 raw_rad_s, om_real dt_s)
{
    if (!it) return OM_E_ARG;
    if (!om_v3_isfinite(raw_rad_s) || !(dt_s > OM_R(0.0)) || !om_isfinite(dt_s)) return OM_E_INPUT;
    kahan(&it->sum.x, &it->comp.x, raw_rad_s.x * dt_s);
    kahan(&it->sum.y, &it->comp.y, raw_rad_s.y * dt_s);
    kahan(&it->sum.z, &it->comp.z, raw_rad_s.z * dt_s);
    it->duration_s += dt_s;
    return OM_OK;
}

om_vec3 om_gyrocal_integrator_get(const om_gyrocal_integrator *it, om_real *duration_s)
{
    if (!it) return om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    if (duration_s) *duration_s = it->duration_s;
    return it->sum;
}

static om_vec3 debias(const om_gyrocal_turn *t, om_vec3 bias)
{
    return om_v3_sub(t->integral_rad, om_v3_scale(bias, t->duration_s));
}

/* a usable turn: finite, labelled, and its bias-free integral within a factor TURN_BAND of the
 * nominal angle. No gyro's gain is off by 4x, so anything outside is not a turn of that angle
 * (a glitch, a saturated or wrapped integrator); finite but huge ones would otherwise cancel
 * in the per-axis sums (FLT_MAX + -FLT_MAX = 0) and corrupt the fit without a trace (found by
 * fuzz_calib). */
#define TURN_BAND OM_R(4.0)
static int turn_ok(const om_gyrocal_turn *t, om_vec3 bias, om_real angle, om_vec3 *v)
{
    om_real n2, lo = angle / TURN_BAND, hi = angle * TURN_BAND;
    if (!om_v3_isfinite(t->integral_rad) || !om_isfinite(t->duration_s) || !(t->duration_s > OM_R(0.0)) ||
        t->axis < 0 || t->axis > 2 || (t->sign != 1 && t->sign != -1))
        return 0;
    *v = debias(t, bias); /* the bias-free integral, for the caller too */
    n2 = om_v3_dot(*v, *v); /* NaN/inf (overflow) fail both tests */
    return n2 >= lo * lo && n2 <= hi * hi;
}

om_status om_gyrocal_solve(const om_gyrocal_turn *turns, size_t n, om_vec3 bias, om_real angle_rad,
                           om_gyrocal_result *res)
{
    /* per axis: mean bias-free integral of the + turns and of the - turns */
    om_vec3 vp[3], vm[3];
    int np[3] = { 0, 0, 0 }, nm[3] = { 0, 0, 0 }, i, j, k;
    om_real D[3][3], Di[3][3], Kinv[3][3], ss = OM_R(0.0);
    size_t t, used = 0;
    if ((!turns && n) || !res || !om_v3_isfinite(bias) || !(angle_rad > OM_R(0.0)) || !om_isfinite(angle_rad))
        return OM_E_ARG;
    for (i = 0; i < (int)sizeof(*res); i++) ((unsigned char *)res)[i] = 0;
    om_calib_sensor_identity(&res->cal);
    for (i = 0; i < 3; i++) vp[i] = vm[i] = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
    for (t = 0; t < n; t++) {
        const om_gyrocal_turn *tr = &turns[t];
        om_vec3 v;
        if (!turn_ok(tr, bias, angle_rad, &v)) continue;
        if (tr->sign > 0) {
            vp[tr->axis] = om_v3_add(vp[tr->axis], v);
            np[tr->axis]++;
        } else {
            vm[tr->axis] = om_v3_add(vm[tr->axis], v);
            nm[tr->axis]++;
        }
    }
    for (i = 0; i < 3; i++) {
        if (!np[i]) res->missing |= 1u << (2 * i);
        if (!nm[i]) res->missing |= 1u << (2 * i + 1);
        res->pairs[i] = np[i] < nm[i] ? np[i] : nm[i];
    }
    if (res->missing) return OM_E_NODATA;
    /* D's column e: mean(+) - mean(-) = K^-1 2 theta e  =>  K^-1 = D / (2 theta) */
    for (i = 0; i < 3; i++) {
        om_vec3 a = om_v3_scale(vp[i], OM_R(1.0) / (om_real)np[i]);
        om_vec3 b = om_v3_scale(vm[i], OM_R(1.0) / (om_real)nm[i]);
        om_vec3 d = om_v3_scale(om_v3_sub(a, b), OM_R(0.5) / angle_rad);
        D[0][i] = d.x;
        D[1][i] = d.y;
        D[2][i] = d.z;
    }
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) Kinv[i][j] = D[i][j];
    if (om_calib_mat3_inv(&Kinv[0][0], &Di[0][0]) != OM_OK) return OM_E_DEGENERATE;
    /* the turn axes must be the gyro's axes up to a few percent: a diagonal-dominant K^-1 */
    for (i = 0; i < 3; i++) {
        om_real off = OM_R(0.0);
        for (j = 0; j < 3; j++)
            if (j != i) off += om_fabs(Kinv[i][j]) + om_fabs(Kinv[j][i]);
        if (!(Kinv[i][i] > off)) return OM_E_DEGENERATE;
    }
    for (i = 0; i < 3; i++) {
        res->cal.b[0] = bias.x;
        res->cal.b[1] = bias.y;
        res->cal.b[2] = bias.z;
        for (j = 0; j < 3; j++) {
            res->cal.K[i][j] = Di[i][j];
            res->misalign_rad[i][j] = (i == j) ? OM_R(0.0) : Kinv[i][j] / Kinv[i][i];
        }
        res->scale[i] = Kinv[i][i];
    }
    /* residual: each turn's corrected integral against its nominal rotation vector */
    for (t = 0; t < n; t++) {
        const om_gyrocal_turn *tr = &turns[t];
        om_vec3 v, c;
        om_real e[3];
        if (!turn_ok(tr, bias, angle_rad, &v)) continue;
        c = om_v3(Di[0][0] * v.x + Di[0][1] * v.y + Di[0][2] * v.z, Di[1][0] * v.x + Di[1][1] * v.y + Di[1][2] * v.z,
                  Di[2][0] * v.x + Di[2][1] * v.y + Di[2][2] * v.z);
        e[0] = c.x;
        e[1] = c.y;
        e[2] = c.z;
        e[tr->axis] -= (om_real)tr->sign * angle_rad;
        for (k = 0; k < 3; k++) ss += e[k] * e[k];
        used++;
    }
    res->residual_rad = om_sqrt(ss / (om_real)used);
    return OM_OK;
}
