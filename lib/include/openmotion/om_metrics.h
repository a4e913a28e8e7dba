/**
 * @file om_metrics.h
 * @brief Attitude error metrics: the paper's MRP error (eqs. 20-23) and BROAD's
 *        total / heading / inclination errors. Per-sample functions; averaging over a
 *        trial is the caller's (the host accumulates in double).
 */
#ifndef OM_METRICS_H
#define OM_METRICS_H

#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/**
 * The paper's error, eqs. 20-22: dq = q_real (x) q_est^-1, dp = 4 dq_vec / (1 + dq_w)
 * (of the dq_w >= 0 representative), eps = RMS(dp) = sqrt(|dp|^2 / 3), rad.
 * @param dp_out optional (NULL): the error MRP vector dp.
 */
om_real om_metric_paper_eps(om_quat q_real, om_quat q_est, om_vec3 *dp_out);

/** BROAD's errors, rad, both quaternions sensor-to-earth in the same earth frame with z
 *  vertical (ENU or NED): d = e (x) r^-1, total = 2 acos|d_w|, heading = 2 atan|d_z/d_w|,
 *  inclination = 2 acos sqrt(d_w^2 + d_z^2); evaluated in atan2 form for precision. */
typedef struct om_broad_err {
    om_real total_rad;
    om_real heading_rad;
    om_real inclination_rad;
} om_broad_err;

om_broad_err om_metric_broad(om_quat q_est, om_quat q_ref);

#ifdef __cplusplus
}
#endif
#endif /* OM_METRICS_H */
