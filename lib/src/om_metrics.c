/* om_metrics.c - attitude error metrics. */
#include "openmotion/om_metrics.h"
#include "openmotion/om_math.h"

om_real om_metric_paper_eps(om_quat q_real, om_quat q_est, om_vec3 *dp_out)
{
    /* eq. 20, then eq. 21 on the w >= 0 representative so that |dp| is the short way round */
    om_quat dq = om_quat_canonical(om_quat_mul(om_quat_normalize(q_real), om_quat_conj(om_quat_normalize(q_est))));
    om_real k = OM_R(4.0) / (OM_R(1.0) + dq.w);
    om_vec3 dp = om_v3(dq.x * k, dq.y * k, dq.z * k);
    if (dp_out != NULL) {
        *dp_out = dp;
    }
    return om_sqrt(om_v3_dot(dp, dp) / OM_R(3.0)); /* eq. 22 */
}

om_broad_err om_metric_broad(om_quat q_est, om_quat q_ref)
{
    om_quat d = om_quat_mul(om_quat_normalize(q_est), om_quat_conj(om_quat_normalize(q_ref)));
    om_broad_err e;
    om_real aw = om_fabs(d.w), az = om_fabs(d.z);
    om_real vxy = om_sqrt(d.x * d.x + d.y * d.y);
    om_real v = om_sqrt(vxy * vxy + d.z * d.z);
    e.total_rad = OM_R(2.0) * om_atan2(v, aw);
    e.heading_rad = OM_R(2.0) * om_atan2(az, aw);
    e.inclination_rad = OM_R(2.0) * om_atan2(vxy, om_sqrt(aw * aw + az * az));
    return e;
}
