// filter_request.cpp - "request": REQUEST (recursive QUEST) through the filter registry.
#include "filters/filter.hpp"
extern "C" {
#include "openmotion/om_request.h"
}

namespace {

std::vector<om::ParamDef> params(om_request_config &c)
{
    return {
        om::param_real("memory_s", &c.memory_s, "fading-memory time constant tau, s"),
        om::param_real("weight_acc", &c.weight_acc, "trust in the measured vertical (0,1]: tilt tau = memory_s/weight_acc"),
        om::param_real("weight_mag", &c.weight_mag, "trust in the measured heading (0,1]: heading tau = memory_s/weight_mag"),
        om::param_real("init_s", &c.init_s, "convergence phase: heading trust ramps 1 -> weight_mag, s"),
        om::param_real("acc_lp_tau_s", &c.acc_lp_tau_s, "earth-frame low-pass of the specific force, s (0 = off)"),
        om::param_real("acc_gate_m_s2", &c.acc_gate_m_s2, "gravity used while ||a|-g| <= gate, m/s^2"),
        om::param_real("mag_gate_rel", &c.mag_gate_rel, "field used while ||m|/B-1| <= gate"),
        om::param_real("mag_dip_gate_rad", &c.mag_dip_gate_rad, "... and |sin dip - learned| <= gate"),
        om::param_real("field_tau_s", &c.field_tau_s, "time constant learning |B| and dip, s"),
        om::param_real("heading_min", &c.heading_min_ut, "smallest usable horizontal field, uT"),
        om::param_real("field_relearn", &c.field_relearn_s,
                       "a steady disturbance this long (rest not counted) is the new field, s (0 = never)"),
        om::param_bool("estimate_bias", &c.estimate_bias, "learn the gyro bias at rest (0/1)"),
        om::param_real("rest_gyro_rad_s", &c.rest_gyro_rad_s, "rest: |gyro - bias| below, on its 0.1 s mean (each reading: 2x), rad/s"),
        om::param_real("rest_acc_m_s2", &c.rest_acc_m_s2, "rest: |R a - lowpass(R a)| below, on its 0.1 s mean (each reading: 2x), m/s^2"),
        om::param_real("rest_time_s", &c.rest_time_s, "rest must last this long, s"),
        om::param_real("bias_tau_s", &c.bias_tau_s, "bias: mean of the rest readings until this much rest, then EMA time constant, s"),
        om::param_real("max_bias_rad_s", &c.max_bias_rad_s, "bias clamp, rad/s"),
        om::param_real("max_dt_s", &c.max_dt_s, "larger time steps are refused, s"),
        om::param_int("newton_max_iter", &c.newton_max_iter, "QUEST Newton-Raphson iteration cap"),
        om::param_real("solve_fraction", &c.solve_fraction,
                       "QUEST solve once this fraction of the memory is new (0 = every sample)"),
    };
}

class RequestFilter : public om::Filter {
public:
    om_request f;
    om_status update(const om_imu_sample &s) override { return om_request_update(&f, &s); }
    om_quat quat() const override { return om_request_get_quat(&f); }
    om_vec3 bias() const override { return om_request_get_bias(&f); }
    std::string stats() const override
    {
        const om_request_stats *st = om_request_get_stats(&f);
        return "acc gated " + std::to_string(st->acc_gated) + ", acc rejected " + std::to_string(st->acc_rejected) +
               ", mag gated " + std::to_string(st->mag_gated) + ", mag rejected " + std::to_string(st->mag_rejected) +
               ", samples refused " + std::to_string(st->rejected_samples) + ", solver fallbacks " +
               std::to_string(st->fallbacks) + ", 180-deg rotations " + std::to_string(st->rotations);
    }
};

std::unique_ptr<om::Filter> make(const om::FilterOptions &o, std::string &err)
{
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    c.frame = o.frame;
    c.use_mag = o.use_mag ? 1 : 0;
    auto defs = params(c);
    if (!om::apply_params(o, defs, err)) return nullptr;
    auto f = std::make_unique<RequestFilter>();
    if (om_request_init(&f->f, &c) != OM_OK) {
        err = "request: invalid parameter value (see openmotion filters)";
        return nullptr;
    }
    if (o.has_q0 && om_request_set_quat(&f->f, o.q0) != OM_OK) {
        err = "request: invalid initial quaternion";
        return nullptr;
    }
    return f;
}

std::string help()
{
    om_request_config c = OM_REQUEST_CONFIG_DEFAULT;
    return om::describe_params(params(c));
}

}  // namespace

OM_REGISTER_FILTER("request", "REQUEST, recursive QUEST (Bar-Itzhack 1996), optional gyro bias at rest", help(), make);
