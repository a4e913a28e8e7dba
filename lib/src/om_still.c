/* om_still.c - the filters' rest test on short means and bias learning in blocks one block
 * late (om_still.h says why each part is there). Components in loops over arrays: the
 * smallest code at -Os, and the operations (so the results) the same at every level. */
#include "openmotion/om_still.h"

void om_still_start(om_still *st, const om_vec3 *g)
{
    int i;
    for (i = 0; i < 3; i++) {
        st->da_m[i] = OM_R(0.0);
        st->da_ref[i] = OM_R(0.0);
        st->w_ref[i] = OM_R(0.0);
    }
    st->w_m[0] = g->x;
    st->w_m[1] = g->y;
    st->w_m[2] = g->z;
    st->rest_s = st->blk_t = st->prev_t = st->learned_s = OM_R(0.0);
    st->acc_still = 0u;
}

void om_still_acc(om_still *st, om_vec3 da, om_real ia, om_real rest_acc)
{
    const om_real d[3] = {da.x, da.y, da.z}, r2 = rest_acc * rest_acc;
    om_real k = ia / (OM_STILL_LP_S + ia), m2 = OM_R(0.0), d2 = OM_R(0.0);
    int i;
    for (i = 0; i < 3; i++) {
        st->da_m[i] += k * (d[i] - st->da_m[i]);
        if (st->rest_s < OM_STILL_REF_S) {
            st->da_ref[i] = st->da_m[i];
        }
        m2 += (st->da_m[i] - st->da_ref[i]) * (st->da_m[i] - st->da_ref[i]);
        d2 += (d[i] - st->da_ref[i]) * (d[i] - st->da_ref[i]);
    }
    st->acc_still = m2 < r2 && d2 < (OM_STILL_SPIKE * OM_STILL_SPIKE) * r2;
}

int om_still_gyro(om_still *st, const om_vec3 *g, const om_vec3 *b, om_real dt, om_real k, om_real rest_gyro,
                  om_real rest_time, om_real sum[3], om_real *t)
{
    const om_real gy[3] = {g->x, g->y, g->z}, bi[3] = {b->x, b->y, b->z};
    om_real m2 = OM_R(0.0), d2 = OM_R(0.0), w2 = OM_R(0.0), g2 = rest_gyro * rest_gyro;
    int i, begins = st->rest_s < OM_STILL_REF_S, learn = 0;
    for (i = 0; i < 3; i++) {
        om_real m = st->w_m[i] += k * (gy[i] - st->w_m[i]);
        if (begins) {
            st->w_ref[i] = m;
        }
        m2 += (m - bi[i]) * (m - bi[i]);
        d2 += (m - st->w_ref[i]) * (m - st->w_ref[i]);
        w2 += (gy[i] - bi[i]) * (gy[i] - bi[i]);
    }
    if (!(m2 < g2 && w2 < (OM_STILL_SPIKE * OM_STILL_SPIKE) * g2 && st->acc_still &&
          d2 < OM_STILL_DRIFT * OM_STILL_DRIFT)) {
        /* no rest: the readings of the last one not learned yet are its end, dropped */
        st->rest_s = st->blk_t = st->prev_t = OM_R(0.0);
        return 0;
    }
    st->rest_s += dt;
    if (st->rest_s < rest_time) {
        return 0;
    }
    /* into the block being filled (a new block starts from zero) */
    for (i = 0; i < 3; i++) {
        st->blk_sum[i] = (st->blk_t > OM_R(0.0) ? st->blk_sum[i] : OM_R(0.0)) + dt * gy[i];
    }
    st->blk_t += dt;
    if (st->blk_t >= OM_STILL_BLOCK_S) {
        /* the block is full: the one before it is learned */
        *t = st->prev_t;
        learn = st->prev_t > OM_R(0.0);
        for (i = 0; i < 3; i++) {
            sum[i] = st->prev_sum[i];
            st->prev_sum[i] = st->blk_sum[i];
        }
        st->prev_t = st->blk_t;
        st->blk_t = OM_R(0.0);
    }
    return 1 + learn;
}

om_real om_still_gain(om_still *st, om_real t, om_real tau)
{
    /* b += (t / T)(sum / t - b), T the rest time learned so far (the mean of all), or tau + t
     * once that is reached (the exponential average) */
    if (st->learned_s < tau) {
        st->learned_s += t;
        return OM_R(1.0) / st->learned_s;
    }
    return OM_R(1.0) / (tau + t);
}
