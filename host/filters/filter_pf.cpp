// filter_pf.cpp - "pf": the particle filter (Cheng & Crassidis 2010 local-error bootstrap filter)
// through the filter registry. The adapter owns the particle buffer (default N = OM_PF_DEFAULT_N).
#include "filters/filter.hpp"
extern "C" {
#include "openmotion/om_pf.h"
}

namespace {

struct PfParams {
    om_pf_config c = OM_PF_CONFIG_DEFAULT;
    int n = static_cast<int>(OM_PF_DEFAULT_N);
    int seed = 1;
};

std::vector<om::ParamDef> params(PfParams &p)
{
    om_pf_config &c = p.c;
    return {
        om::param_int("n", &p.n, "number of particles (28 bytes each in the float build)"),
        om::param_int("seed", &p.seed, "random stream seed"),
        om::param_real("gyro_noise", &c.gyro_noise_rad_s_rthz, "angle random walk density, rad/s/sqrt(Hz)"),
        om::param_real("bias_rw", &c.bias_rw_rad_s2_rthz, "bias random walk density, rad/s^2/sqrt(Hz)"),
        om::param_real("gyro_scale_noise", &c.gyro_scale_noise_rthz, "rate-proportional noise k |omega|, 1/sqrt(Hz)"),
        om::param_real("sigma_att0", &c.sigma_att0_rad, "initial attitude spread, rad"),
        om::param_real("sigma_bias0", &c.sigma_bias0_rad_s, "initial bias spread, rad/s"),
        om::param_real("sigma_reinit", &c.sigma_reinit_rad, "attitude spread of a re-initialised cloud, rad"),
        om::param_real("resample_frac", &c.resample_frac, "resample when N_eff < frac * N"),
        om::param_real("roughen_h", &c.roughen_h, "Liu-West kernel bandwidth about the body vertical (heading), [0, 1)"),
        om::param_real("roughen_tilt_h", &c.roughen_tilt_h, "Liu-West kernel bandwidth in the tilt plane, [0, 1)"),
        om::param_real("reinit_loglik", &c.reinit_loglik, "re-initialise when the best log-likelihood is below"),
        om::param_real("acc_nis_gate", &c.acc_nis_gate, "2-dof chi-square gate on gravity (0 = off)"),
        om::param_real("mag_nis_gate", &c.mag_nis_gate, "1-dof chi-square gate on heading (0 = off)"),
        om::param_real("nis_lockout_s", &c.nis_lockout_s, "innovation rejections this long => gate bypassed, s"),
        om::param_real("mag_outlier_prob", &c.mag_outlier_prob, "heading likelihood (1-eps) N + eps U: eps"),
        om::param_real("mag_relearn_s", &c.mag_relearn_s, "a steady field disturbance this long (rest not counted) is the new field, s (0 = never)"),
        om::param_real("acc_lp_tau_s", &c.acc_lp_tau_s, "earth-frame low-pass of the specific force, s (0 = raw)"),
        om::param_real("rest_gyro", &c.rest_gyro_rad_s, "rest: |gyro - bias| below on its 0.1 s mean, twice on each reading, rad/s (0 = off)"),
        om::param_real("rest_acc", &c.rest_acc_m_s2, "rest: a - lowpass(a) steady within, m/s^2"),
        om::param_real("rest_time_s", &c.rest_time_s, "rest must last this long, s"),
        om::param_real("rest_sigma", &c.rest_sigma_rad_s_rthz, "zero-rate likelihood at rest, per reading against the last learned block mean z: z = b + N(0, sigma^2/dt), rad/s/sqrt(Hz)"),
        om::param_real("max_dt_s", &c.max_dt_s, "larger time steps are refused, s"),
        om::param_real("sigma_acc", &c.obs.sigma_acc_m_s2, "accelerometer noise per axis, m/s^2"),
        om::param_real("acc_adapt", &c.obs.acc_adapt, "adaptive-R factor on (|a|-g)^2"),
        om::param_real("acc_gate", &c.obs.acc_gate_m_s2, "gravity used while ||a|-g| <= gate, m/s^2"),
        om::param_real("sigma_mag", &c.obs.sigma_mag_ut, "magnetometer noise per axis and reading (at mag_noise_dt intervals), uT"),
        om::param_real("mag_noise_dt", &c.obs.mag_noise_dt_s,
                       "interval sigma_mag refers to, s: variance x mag_noise_dt/dt at other rates (0 = per reading)"),
        om::param_real("mag_norm_gate", &c.obs.mag_norm_gate, "field used while ||m|-B|/B <= gate"),
        om::param_real("mag_dip_gate", &c.obs.mag_dip_gate_rad, "... and |dip - learned dip| <= gate, rad"),
        om::param_real("field_tau_s", &c.obs.field_tau_s, "time constant learning |B| and dip, s"),
        om::param_real("field_confirm", &c.obs.field_confirm_s,
                       "a young field contradicted in dip alone this long is learned again, s (0 = never)"),
        om::param_real("gravity", &c.obs.gravity_m_s2, "local gravity, m/s^2"),
    };
}

class PfFilter : public om::Filter {
public:
    om_pf f;
    std::vector<om_pf_particle> buf;
    om_status update(const om_imu_sample &s) override { return om_pf_update(&f, &s); }
    om_quat quat() const override { return om_pf_get_quat(&f); }
    om_vec3 bias() const override { return om_pf_get_bias(&f); }
    std::string stats() const override
    {
        om_pf_stats st = om_pf_get_stats(&f);
        return "N " + std::to_string(buf.size()) + ", resamples " + std::to_string(st.resamples) + ", reinits " +
               std::to_string(st.reinits) + ", acc invalid " + std::to_string(st.obs.acc_invalid) + ", acc gated " +
               std::to_string(st.obs.acc_gated) + ", acc nis " + std::to_string(st.obs.acc_nis) + ", mag invalid " +
               std::to_string(st.obs.mag_invalid) + ", mag norm " + std::to_string(st.obs.mag_norm) + ", mag dip " +
               std::to_string(st.obs.mag_dip) + ", mag nis " + std::to_string(st.obs.mag_nis) +
               ", samples refused " + std::to_string(st.input_rejected);
    }
};

std::unique_ptr<om::Filter> make(const om::FilterOptions &o, std::string &err)
{
    PfParams p;
    p.c.frame = o.frame;
    p.c.use_mag = o.use_mag ? 1 : 0;
    auto defs = params(p);
    if (!om::apply_params(o, defs, err)) return nullptr;
    if (p.n < static_cast<int>(OM_PF_MIN_N) || p.n > static_cast<int>(OM_PF_MAX_N)) {
        err = "pf: n must be in " + std::to_string(OM_PF_MIN_N) + ".." + std::to_string(OM_PF_MAX_N);
        return nullptr;
    }
    if (p.seed < 0) {
        err = "pf: seed must be >= 0";
        return nullptr;
    }
    p.c.seed = static_cast<uint32_t>(p.seed);
    auto f = std::make_unique<PfFilter>();
    f->buf.resize(static_cast<size_t>(p.n));
    if (om_pf_init(&f->f, &p.c, f->buf.data(), f->buf.size()) != OM_OK) {
        err = "pf: invalid parameter value (see openmotion filters)";
        return nullptr;
    }
    if (o.has_q0 && o.q0_yaw_modes > 1) {
        // modes R_z(2 pi j / K) (x) q0, the turn about the earth vertical (z in NED and ENU)
        if (o.q0_yaw_modes > static_cast<int>(OM_PF_MAX_MODES)) {
            err = "pf: at most " + std::to_string(OM_PF_MAX_MODES) + " initial modes";
            return nullptr;
        }
        std::vector<om_quat> m;
        for (int j = 0; j < o.q0_yaw_modes; j++) {
            om_real a = static_cast<om_real>(2.0 * 3.14159265358979323846 * j / o.q0_yaw_modes);
            m.push_back(om_quat_mul(om_quat_from_rotvec(om_v3(0, 0, a)), o.q0));
        }
        if (om_pf_set_modes(&f->f, m.data(), m.size()) != OM_OK) {
            err = "pf: invalid initial quaternion";
            return nullptr;
        }
    } else if (o.has_q0 && om_pf_set_quat(&f->f, o.q0) != OM_OK) {
        err = "pf: invalid initial quaternion";
        return nullptr;
    }
    return f;
}

std::string help()
{
    PfParams p;
    return om::describe_params(params(p));
}

}  // namespace

OM_REGISTER_FILTER("pf", "particle filter, GRP local error + gyro bias (Cheng & Crassidis 2010)", help(), make);
