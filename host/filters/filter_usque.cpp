// filter_usque.cpp - registers "usque" (om_usque.h, Crassidis & Markley 2003) with the host.
#include <cstdio>
#include <string>

#include "filters/filter.hpp"
extern "C" {
#include "openmotion/om_usque.h"
}

namespace {

std::vector<om::ParamDef> usque_params(om_usque_config &c)
{
    return {
        om::param_real("sigma_v", &c.sigma_v_rad_s, "gyro angle random walk, rad/s/sqrt(Hz)"),
        om::param_real("sigma_u", &c.sigma_u_rad_s2, "gyro rate random walk, rad/s^2/sqrt(Hz)"),
        om::param_real("sigma_rel", &c.sigma_rel_sqrt_s, "rate-proportional gyro noise, 1/sqrt(Hz)"),
        om::param_real("acc_tau", &c.acc_tau_s, "gyro-rotated accelerometer low-pass time constant, s (0 raw)"),
        om::param_real("sigma_acc", &c.obs.sigma_acc_m_s2, "accelerometer noise per reading, m/s^2"),
        om::param_real("acc_adapt", &c.obs.acc_adapt, "adaptive-R factor on (|a|-g)^2"),
        om::param_real("acc_gate", &c.obs.acc_gate_m_s2, "reject acc when ||a| - g| exceeds this, m/s^2"),
        om::param_real("sigma_mag", &c.obs.sigma_mag_ut, "magnetometer noise per reading at mag_noise_dt intervals, uT"),
        om::param_real("mag_noise_dt", &c.obs.mag_noise_dt_s,
                       "interval sigma_mag refers to, s: variance x mag_noise_dt/dt at other rates (0 = per reading)"),
        om::param_real("mag_norm_gate", &c.obs.mag_norm_gate, "reject mag when ||m|/|B| - 1| exceeds this"),
        om::param_real("mag_dip_gate", &c.obs.mag_dip_gate_rad, "reject mag when |dip - dip_ref| exceeds this, rad"),
        om::param_real("field_tau", &c.obs.field_tau_s, "time constant of the field learning, s"),
        om::param_real("field_confirm", &c.obs.field_confirm_s,
                       "a young field contradicted in dip alone this long is learned again, s (0 = never)"),
        om::param_real("heading_min", &c.obs.heading_min_ut, "smallest usable horizontal field, uT"),
        om::param_real("nis_acc", &c.nis_acc, "gravity innovation chi-square threshold (2 dof)"),
        om::param_real("nis_mag", &c.nis_mag, "heading innovation chi-square threshold (1 dof)"),
        om::param_real("a", &c.grp_a, "GRP parameter a, [0, 1]"),
        om::param_real("f", &c.grp_f, "GRP parameter f (0: 2(a+1))"),
        om::param_real("lambda", &c.lambda, "unscented scaling lambda (>= 0)"),
        om::param_real("p0_att", &c.p0_att_rad, "initial attitude sigma, rad"),
        om::param_real("p0_bias", &c.p0_bias_rad_s, "initial gyro bias sigma, rad/s"),
        om::param_real("max_dt", &c.max_dt_s, "largest accepted time step, s"),
        om::param_real("mag_holdoff", &c.mag_holdoff_s, "clean field needed after a disturbance, s"),
        om::param_real("field_relearn", &c.field_relearn_s, "a steady disturbance this long (rest not counted) is the new field, s (0 = never)"),
        om::param_real("mag_doubt_tau", &c.mag_doubt_tau_s,
                       "doubt: share of recent mag readings the gates refused, EMA time constant, s; a passed reading counts 1 - doubt (0 = off)"),
        om::param_real("rest_gyro", &c.rest_gyro_rad_s, "rest: |w - b| below this, rad/s (0 off)"),
        om::param_real("rest_acc", &c.rest_acc_m_s2, "rest: |a - lowpass(a)| below this, m/s^2"),
        om::param_real("rest_time", &c.rest_time_s, "rest: both hold this long, s"),
        om::param_real("recover_s", &c.recover_s, "innovation-only rejection longer than this re-opens P, s"),
        om::param_real("recover_att", &c.recover_att_rad, "attitude sigma of the re-opened covariance, rad"),
    };
}

std::string usque_param_help()
{
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    return om::describe_params(usque_params(c));
}

class UsqueFilter : public om::Filter {
public:
    om_usque f_;
    om_status update(const om_imu_sample &s) override { return om_usque_update(&f_, &s); }
    om_quat quat() const override { return om_usque_get_quat(&f_); }
    om_vec3 bias() const override { return om_usque_get_bias(&f_); }
    std::string stats() const override
    {
        om_usque_stats st;
        om_usque_get_stats(&f_, &st);
        char b[400];
        std::snprintf(b, sizeof b,
                      "updates=%u input_rejected=%u acc_invalid=%u acc_gated=%u acc_nis=%u mag_invalid=%u "
                      "mag_norm=%u mag_dip=%u mag_nis=%u mag_degenerate=%u numeric_fail=%u cov_resets=%u "
                      "recoveries=%u rest_updates=%u",
                      st.updates, st.input_rejected, st.obs.acc_invalid, st.obs.acc_gated, st.obs.acc_nis,
                      st.obs.mag_invalid, st.obs.mag_norm, st.obs.mag_dip, st.obs.mag_nis, st.obs.mag_degenerate,
                      st.numeric_fail, st.cov_resets, st.recoveries, st.rest_updates);
        return b;
    }
};

std::unique_ptr<om::Filter> make_usque(const om::FilterOptions &o, std::string &err)
{
    om_usque_config c = OM_USQUE_CONFIG_DEFAULT;
    c.frame = o.frame;
    c.use_mag = o.use_mag ? 1 : 0;
    if (!om::apply_params(o, usque_params(c), err)) return nullptr;
    std::unique_ptr<UsqueFilter> f(new UsqueFilter());
    if (om_usque_init(&f->f_, &c) != OM_OK) {
        err = "usque: invalid configuration (see --param ranges in `openmotion filters`)";
        return nullptr;
    }
    if (o.has_q0 && om_usque_set_quat(&f->f_, o.q0) != OM_OK) {
        err = "usque: invalid --q0";
        return nullptr;
    }
    return f;
}

}  // namespace

OM_REGISTER_FILTER("usque", "USQUE unscented quaternion estimator (Crassidis & Markley 2003), GRP error + gyro bias",
                   usque_param_help(), make_usque);
