// filter_cgo.cpp - registers "cgo": the explicit complementary filter (om_cgo.h).
#include <cstdio>
#include <memory>

#include "filters/filter.hpp"
extern "C" {
#include "openmotion/om_cgo.h"
}

namespace {

std::vector<om::ParamDef> cgo_params(om_cgo_config &c)
{
    return {
        om::param_real("kp", &c.kp_rad_s, "proportional gain k_P, rad/s"),
        om::param_real("ki", &c.ki_rad_s2, "bias integral gain k_I before any rest, rad/s^2"),
        om::param_real("ki_rest", &c.ki_rest_rad_s2, "k_I once the bias was measured at rest, rad/s^2"),
        om::param_real("k_acc", &c.k_acc, "weight of the gravity direction in omega_mes"),
        om::param_real("k_mag", &c.k_mag, "weight of the horizontal magnetic direction"),
        om::param_real("kp_boost", &c.kp_boost, "gain factor while converging"),
        om::param_real("gravity", &c.gravity_m_s2, "gravity magnitude, m/s^2"),
        om::param_real("acc_gate", &c.acc_gate_m_s2, "readings with ||a| - g| above are not used, m/s^2"),
        om::param_real("mag_gate", &c.mag_gate, "max field deviation from the reference, relative"),
        om::param_real("mag_tau", &c.mag_tau_s, "reference field learning time constant, s"),
        om::param_real("rest_gyro", &c.rest_gyro_rad_s, "rest: |gyro - bias| below, rad/s"),
        om::param_real("rest_acc", &c.rest_acc_m_s2, "rest: ||a| - g| below, m/s^2"),
        om::param_real("rest_min", &c.rest_min_s, "rest declared after, s"),
        om::param_real("rest_tau", &c.rest_tau_s, "bias learning time constant at rest, s"),
        om::param_real("bias_gate", &c.bias_gate_m_s2, "integrator learns below this implied linear acc, m/s^2"),
        om::param_real("bias_max", &c.bias_max_rad_s, "bias clamp per axis, rad/s"),
        om::param_real("max_dt", &c.max_dt_s, "largest accepted time step, s"),
        om::param_real("acc_tau", &c.acc_tau_s, "earth-frame low-pass of the specific force, s (0: raw)"),
    };
}

class CgoFilter : public om::Filter {
public:
    // the library keeps a pointer to cfg_: it lives as long as this object
    om_cgo_config cfg_ = OM_CGO_CONFIG_DEFAULT;
    om::SensorRates rates_;  // its base: the parameters as given
    om_cgo f_{};

    om_status update(const om_imu_sample &s) override
    {
        // multi-rate input: the gains set for the sensor rates seen so far (the library reads
        // its config at every update)
        om_cgo_config c;
        if (rates_.regain(s, &c)) cfg_ = c;
        return om_cgo_update(&f_, &s);
    }
    om_quat quat() const override { return om_cgo_get_quat(&f_); }
    om_vec3 bias() const override { return om_cgo_get_bias(&f_); }
    std::string stats() const override
    {
        om_cgo_stats st = om_cgo_get_stats(&f_);
        char b[160];
        std::snprintf(b, sizeof b, "cgo: %u samples refused, %u acc readings rejected, %u mag readings rejected",
                      static_cast<unsigned>(st.input_rejected), static_cast<unsigned>(st.acc_rejected),
                      static_cast<unsigned>(st.mag_rejected));
        return b;
    }
};

std::string cgo_help()
{
    om_cgo_config c = OM_CGO_CONFIG_DEFAULT;
    return om::describe_params(cgo_params(c));
}

std::unique_ptr<om::Filter> make_cgo(const om::FilterOptions &o, std::string &err)
{
    std::unique_ptr<CgoFilter> f(new CgoFilter());
    f->cfg_.frame = o.frame;
    f->cfg_.use_mag = o.use_mag ? 1 : 0;
    if (!om::apply_params(o, cgo_params(f->cfg_), err)) return nullptr;
    f->rates_.base = f->cfg_;
    if (om_cgo_init(&f->f_, &f->cfg_) != OM_OK) {
        err = "cgo: invalid parameter value (gains >= 0, kp_boost >= 1, gates/times > 0)";
        return nullptr;
    }
    if (o.has_q0 && om_cgo_set_quat(&f->f_, o.q0) != OM_OK) {
        err = "cgo: invalid --q0";
        return nullptr;
    }
    return f;
}

}  // namespace

OM_REGISTER_FILTER("cgo", "explicit complementary filter with gyro bias (Mahony 2008), gated, rest-aware",
                   cgo_help(), make_cgo);
