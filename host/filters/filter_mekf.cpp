// filter_mekf.cpp - registers "mekf": multiplicative EKF (Markley 2003), om_mekf.h.
#include <cstdio>
#include <memory>

#include "filters/filter.hpp"
extern "C" {
#include "openmotion/om_mekf.h"
}

namespace {

std::vector<om::ParamDef> mekf_params(om_mekf_config &c)
{
    return {
        om::param_real("sigma_v", &c.sigma_v_rad_s, "gyro angle random walk, rad/s/sqrt(Hz)"),
        om::param_real("sigma_u", &c.sigma_u_rad_s2, "gyro rate random walk, rad/s^2/sqrt(Hz)"),
        om::param_real("sigma_rel", &c.sigma_rel_sqrt_s, "rate-proportional gyro noise (scale errors), 1/sqrt(Hz)"),
        om::param_real("sigma_acc", &c.obs.sigma_acc_m_s2, "accelerometer noise std, m/s^2"),
        om::param_real("acc_tau", &c.acc_tau_s, "gyro-rotated accelerometer low-pass time constant, s (0 = raw)"),
        om::param_real("acc_adapt", &c.obs.acc_adapt, "adaptive R: variance added per (|a|-g)^2"),
        om::param_real("acc_gate", &c.obs.acc_gate_m_s2, "linear-acceleration gate on ||a|-g|, m/s^2"),
        om::param_real("gravity", &c.obs.gravity_m_s2, "gravity magnitude, m/s^2"),
        om::param_real("sigma_mag", &c.obs.sigma_mag_ut, "magnetometer noise std per reading at mag_noise_dt intervals, uT"),
        om::param_real("mag_noise_dt", &c.obs.mag_noise_dt_s,
                       "interval sigma_mag refers to, s: variance x mag_noise_dt/dt at other rates (0 = per reading)"),
        om::param_real("mag_norm_gate", &c.obs.mag_norm_gate, "gate on ||m|-B|/B"),
        om::param_real("mag_dip_gate", &c.obs.mag_dip_gate_rad, "gate on |dip - learned dip|, rad"),
        om::param_real("field_tau", &c.obs.field_tau_s, "field learning time constant, s"),
        om::param_real("field_confirm", &c.obs.field_confirm_s,
                       "a young field contradicted in dip alone this long is learned again, s (0 = never)"),
        om::param_real("heading_min", &c.obs.heading_min_ut, "smallest usable horizontal field, uT"),
        om::param_real("nis_acc", &c.nis_acc, "chi-square (2 dof) gate of the acc innovation, 0 = off"),
        om::param_real("nis_mag", &c.nis_mag, "chi-square (1 dof) gate of the heading innovation, 0 = off"),
        om::param_real("p0_att", &c.p0_att_rad, "initial attitude std, rad"),
        om::param_real("p0_bias", &c.p0_bias_rad_s, "initial bias std, rad/s"),
        om::param_real("max_dt", &c.max_dt_s, "largest accepted time step, s"),
        om::param_real("mag_holdoff", &c.mag_holdoff_s, "clean field needed after a disturbance, s"),
        om::param_real("field_relearn", &c.field_relearn_s, "a steady disturbance this long (rest not counted) is the new field, s (0 = never)"),
        om::param_real("mag_doubt_tau", &c.mag_doubt_tau_s,
                       "doubt: share of recent mag readings the gates refused, EMA time constant, s; a passed reading counts 1 - doubt (0 = off)"),
        om::param_real("rest_gyro", &c.rest_gyro_rad_s, "rest: |gyro - bias| below, rad/s (0 = no rest updates)"),
        om::param_real("rest_acc", &c.rest_acc_m_s2, "rest: |a - lowpass(a)| below, m/s^2"),
        om::param_real("rest_time", &c.rest_time_s, "rest declared after, s"),
        om::param_real("relevel", &c.relevel_rad, "large-error re-initialisation angle, rad"),
        om::param_real("relevel_time", &c.relevel_time_s, "... after persisting this long, s"),
    };
}

class MekfFilter : public om::Filter {
public:
    om_mekf_config cfg_ = OM_MEKF_CONFIG_DEFAULT;
    om_mekf f_{};

    om_status update(const om_imu_sample &s) override { return om_mekf_update(&f_, &s); }
    om_quat quat() const override { return om_mekf_get_quat(&f_); }
    om_vec3 bias() const override { return om_mekf_get_bias(&f_); }
    std::string stats() const override
    {
        om_mekf_stats st = om_mekf_get_stats(&f_);
        char b[320];
        std::snprintf(b, sizeof b,
                      "mekf: %u samples refused; acc: %u invalid, %u gated, %u nis; mag: %u invalid, %u norm, %u dip, "
                      "%u nis, %u degenerate; %u cov resets, %u relevels, %u rest updates",
                      unsigned(st.input_rejected), unsigned(st.obs.acc_invalid), unsigned(st.obs.acc_gated),
                      unsigned(st.obs.acc_nis), unsigned(st.obs.mag_invalid), unsigned(st.obs.mag_norm),
                      unsigned(st.obs.mag_dip), unsigned(st.obs.mag_nis), unsigned(st.obs.mag_degenerate),
                      unsigned(st.cov_resets), unsigned(st.relevels), unsigned(st.rest_updates));
        return b;
    }
};

std::string mekf_help()
{
    om_mekf_config c = OM_MEKF_CONFIG_DEFAULT;
    return om::describe_params(mekf_params(c));
}

std::unique_ptr<om::Filter> make_mekf(const om::FilterOptions &o, std::string &err)
{
    std::unique_ptr<MekfFilter> f(new MekfFilter());
    f->cfg_.frame = o.frame;
    f->cfg_.use_mag = o.use_mag ? 1 : 0;
    if (!om::apply_params(o, mekf_params(f->cfg_), err)) return nullptr;
    if (om_mekf_init(&f->f_, &f->cfg_) != OM_OK) {
        err = "mekf: invalid parameter value (sigmas/gates/times > 0, nis >= 0, relevel in (0, pi])";
        return nullptr;
    }
    if (o.has_q0 && om_mekf_set_quat(&f->f_, o.q0) != OM_OK) {
        err = "mekf: invalid --q0";
        return nullptr;
    }
    return f;
}

}  // namespace

OM_REGISTER_FILTER("mekf", "multiplicative EKF, attitude + gyro bias (Markley 2003), gated, heading-only mag",
                   mekf_help(), make_mekf);
