// filter_cgo_q.cpp - registers "cgo-q": the fixed-point CGO (om_cgo_q31.h), fed the way
// firmware feeds it. Two input paths (--param counts=0|1):
//   counts=0 (default): the log's floats become the filter's fixed-point sample directly
//         (gyro Q24 rad/s, acc/mag Q16, rounded to nearest), as firmware that receives
//         calibrated SI readings from a smart sensor (or a host link) would. This is lossless
//         at the 1e-7 level, so on the shared data cgo-q is compared with cgo on equal terms.
//   counts=1: each reading becomes int16 sensor counts (rounded, saturated) of a MEMS IMU
//         with the given count sizes (gyro_lsb_dps, acc_lsb, mag_lsb), then om_calib_q31_apply()
//         (identity calibration, scales folded in) makes the Q sample: the raw-register path.
//         Re-quantising already-calibrated float data adds its own error (about 0.1-0.4 deg
//         of difference from cgo on BROAD, whose readings are K (counts - b) floats).
// --param values are the float CGO's (same names, units and defaults: OM_CGO_CONFIG_DEFAULT)
// converted to fixed point once, by om_cgo_q31_config_from_real().
#include <cmath>
#include <cstdio>
#include <memory>

#include "filters/filter.hpp"
extern "C" {
#include "openmotion/om_calib_q31.h"
#include "openmotion/om_cgo.h"      // first: enables om_cgo_q31_config_from_real()
#include "openmotion/om_cgo_q31.h"
}

namespace {


struct RealCfg {
    om_cgo_config c = OM_CGO_CONFIG_DEFAULT;          // the float CGO's parameters and defaults
    int counts = 0;
    om_real gyro_lsb_dps = OM_R(0.061);               // +-2000 dps class (16.4 LSB per deg/s)
    om_real acc_lsb = OM_R(4.78840332e-3);            // +-16 g: 16 g / 32768
    om_real mag_lsb = OM_R(0.15);                     // AK8963/AK09916 class, uT
};

// the float CGO's --param list (same names, units, defaults), plus the input-path options
std::vector<om::ParamDef> params(RealCfg &r)
{
    om_cgo_config &c = r.c;
    return {
        om::param_real("kp", &c.kp_rad_s, "proportional gain k_P, rad/s"),
        om::param_real("ki", &c.ki_rad_s2, "bias integral gain k_I before any rest, rad/s^2"),
        om::param_real("ki_rest", &c.ki_rest_rad_s2, "k_I once the bias was measured at rest, rad/s^2"),
        om::param_real("k_acc", &c.k_acc, "weight of the gravity direction in omega_mes"),
        om::param_real("k_mag", &c.k_mag, "weight of the horizontal magnetic direction"),
        om::param_real("kp_boost", &c.kp_boost, "gain factor while converging"),
        om::param_real("gravity", &c.gravity_m_s2, "gravity magnitude, m/s^2"),
        om::param_real("acc_gate", &c.acc_gate_m_s2, "readings with ||a| - g| above are not used, m/s^2"),
        om::param_real("bias_gate", &c.bias_gate_m_s2, "integrator learns below this implied linear acc, m/s^2"),
        om::param_real("mag_gate", &c.mag_gate, "max field deviation from the reference, relative"),
        om::param_real("mag_tau", &c.mag_tau_s, "reference field learning time constant, s"),
        om::param_real("rest_gyro", &c.rest_gyro_rad_s, "rest: |gyro - bias| below, rad/s"),
        om::param_real("rest_acc", &c.rest_acc_m_s2, "rest: ||a| - g| below, m/s^2"),
        om::param_real("rest_min", &c.rest_min_s, "rest declared after, s"),
        om::param_real("rest_tau", &c.rest_tau_s, "bias learning time constant at rest, s"),
        om::param_real("bias_max", &c.bias_max_rad_s, "bias clamp per axis, rad/s (< 1)"),
        om::param_real("max_dt", &c.max_dt_s, "largest accepted time step, s (<= 1)"),
        om::param_real("acc_tau", &c.acc_tau_s, "earth-frame low-pass of the specific force, s (0: raw)"),
        om::param_bool("counts", &r.counts, "1: feed int16 sensor counts through om_calib_q31 (raw path)"),
        om::param_real("gyro_lsb_dps", &r.gyro_lsb_dps, "counts=1: gyro count size, deg/s"),
        om::param_real("acc_lsb", &r.acc_lsb, "counts=1: accelerometer count size, m/s^2"),
        om::param_real("mag_lsb", &r.mag_lsb, "counts=1: magnetometer count size, uT"),
    };
}

int32_t qin(om_real v, double scale)
{
    double c = std::nearbyint(static_cast<double>(v) * scale);
    if (c > 2147483647.0) c = 2147483647.0;
    if (c < -2147483648.0) c = -2147483648.0;
    return static_cast<int32_t>(c);
}

int16_t counts(om_real v, double lsb)
{
    double c = std::nearbyint(static_cast<double>(v) / lsb);
    if (c > 32767.0) c = 32767.0;
    if (c < -32768.0) c = -32768.0;
    return static_cast<int16_t>(c);
}

class CgoQFilter : public om::Filter {
public:
    om_cgo_q31_config cfg_ = OM_CGO_Q31_CONFIG_DEFAULT;  // the library keeps a pointer to it
    om::SensorRates rates_;  // its base: the float parameters as given
    om_calib_q31 cal_{};
    om_cgo_q31 f_{};
    bool counts_ = false;
    double gl_ = 0, al_ = 0, ml_ = 0;

    om_status update(const om_imu_sample &s) override
    {
        // multi-rate input, as cgo: the gains set for the sensor rates seen so far, converted
        // to fixed point (a ratio out of its range keeps the previous ones)
        om_cgo_config c;
        om_cgo_q31_config qc;
        if (rates_.regain(s, &c) && om_cgo_q31_config_from_real(&c, &qc) == OM_OK) cfg_ = qc;
        om_imu_raw raw{};
        om_imu_sample_q31 q{};
        raw.t_us = s.t_us;
        raw.has = s.has;
        // a non-finite value cannot come out of a sensor register: that reading is absent
        if (!(std::isfinite(s.gyro_rad_s.x) && std::isfinite(s.gyro_rad_s.y) && std::isfinite(s.gyro_rad_s.z)))
            raw.has = static_cast<uint8_t>(raw.has & ~OM_HAS_GYRO);
        if (!(std::isfinite(s.acc_m_s2.x) && std::isfinite(s.acc_m_s2.y) && std::isfinite(s.acc_m_s2.z)))
            raw.has = static_cast<uint8_t>(raw.has & ~OM_HAS_ACC);
        if (!(std::isfinite(s.mag_ut.x) && std::isfinite(s.mag_ut.y) && std::isfinite(s.mag_ut.z)))
            raw.has = static_cast<uint8_t>(raw.has & ~OM_HAS_MAG);
        if (!counts_) {
            q.t_us = raw.t_us;
            q.has = raw.has;
            const double g = 16777216.0, a = 65536.0;
            if (q.has & OM_HAS_GYRO) {
                q.gyro_q24[0] = qin(s.gyro_rad_s.x, g); q.gyro_q24[1] = qin(s.gyro_rad_s.y, g); q.gyro_q24[2] = qin(s.gyro_rad_s.z, g);
            }
            if (q.has & OM_HAS_ACC) {
                q.acc_q16[0] = qin(s.acc_m_s2.x, a); q.acc_q16[1] = qin(s.acc_m_s2.y, a); q.acc_q16[2] = qin(s.acc_m_s2.z, a);
            }
            if (q.has & OM_HAS_MAG) {
                q.mag_q16[0] = qin(s.mag_ut.x, a); q.mag_q16[1] = qin(s.mag_ut.y, a); q.mag_q16[2] = qin(s.mag_ut.z, a);
            }
            return om_cgo_q31_update(&f_, &q);
        }
        if (raw.has & OM_HAS_GYRO) {
            raw.gyro[0] = counts(s.gyro_rad_s.x, gl_);
            raw.gyro[1] = counts(s.gyro_rad_s.y, gl_);
            raw.gyro[2] = counts(s.gyro_rad_s.z, gl_);
        }
        if (raw.has & OM_HAS_ACC) {
            raw.acc[0] = counts(s.acc_m_s2.x, al_);
            raw.acc[1] = counts(s.acc_m_s2.y, al_);
            raw.acc[2] = counts(s.acc_m_s2.z, al_);
        }
        if (raw.has & OM_HAS_MAG) {
            raw.mag[0] = counts(s.mag_ut.x, ml_);
            raw.mag[1] = counts(s.mag_ut.y, ml_);
            raw.mag[2] = counts(s.mag_ut.z, ml_);
        }
        if (om_calib_q31_apply(&cal_, &raw, &q) != OM_OK) return OM_E_ARG;
        return om_cgo_q31_update(&f_, &q);
    }
    om_quat quat() const override
    {
        om_quat_q30 q;
        om_cgo_q31_get_quat(&f_, &q);
        const om_real k = OM_R(1.0) / OM_R(1073741824.0);
        return om_q(static_cast<om_real>(q.w) * k, static_cast<om_real>(q.x) * k, static_cast<om_real>(q.y) * k,
                    static_cast<om_real>(q.z) * k);
    }
    om_vec3 bias() const override
    {
        int32_t b[3];
        om_cgo_q31_get_bias(&f_, b);
        const om_real k = OM_R(1.0) / OM_R(2147483648.0);
        return om_v3(static_cast<om_real>(b[0]) * k, static_cast<om_real>(b[1]) * k, static_cast<om_real>(b[2]) * k);
    }
    std::string stats() const override
    {
        om_cgo_q31_stats st = om_cgo_q31_get_stats(&f_);
        char b[160];
        std::snprintf(b, sizeof b, "cgo-q: %u samples refused, %u acc readings rejected, %u mag readings rejected",
                      static_cast<unsigned>(st.input_rejected), static_cast<unsigned>(st.acc_rejected),
                      static_cast<unsigned>(st.mag_rejected));
        return b;
    }
};

std::string help()
{
    RealCfg c;
    return om::describe_params(params(c));
}

std::unique_ptr<om::Filter> make(const om::FilterOptions &o, std::string &err)
{
    std::unique_ptr<CgoQFilter> f(new CgoQFilter());
    RealCfg r;
    if (!om::apply_params(o, params(r), err)) return nullptr;
    r.c.frame = o.frame;
    r.c.use_mag = o.use_mag ? 1 : 0;
    f->rates_.base = r.c;
    if (om_cgo_q31_config_from_real(&r.c, &f->cfg_) != OM_OK || om_cgo_q31_init(&f->f_, &f->cfg_) != OM_OK) {
        err = "cgo-q: parameter out of the fixed-point range (gains 0..127, kp_boost >= 1, bias_max < 1, "
              "times 1 ms..4000 s, max_dt <= 1 s)";
        return nullptr;
    }
    if (!(r.gyro_lsb_dps > 0) || !(r.acc_lsb > 0) || !(r.mag_lsb > 0)) {
        err = "cgo-q: count sizes must be > 0";
        return nullptr;
    }
    f->counts_ = r.counts != 0;
    f->gl_ = static_cast<double>(r.gyro_lsb_dps) * 3.14159265358979323846 / 180.0;
    f->al_ = static_cast<double>(r.acc_lsb);
    f->ml_ = static_cast<double>(r.mag_lsb);
    const om_real id[3][3] = {{OM_R(1.0), OM_R(0.0), OM_R(0.0)}, {OM_R(0.0), OM_R(1.0), OM_R(0.0)}, {OM_R(0.0), OM_R(0.0), OM_R(1.0)}};
    const om_real zero[3] = {OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    if (om_calib_q31_sensor_from_real(zero, id, static_cast<om_real>(f->gl_), OM_CALIB_Q31_GYRO_FRAC, &f->cal_.gyro) != OM_OK ||
        om_calib_q31_sensor_from_real(zero, id, static_cast<om_real>(f->al_), OM_CALIB_Q31_ACC_FRAC, &f->cal_.acc) != OM_OK ||
        om_calib_q31_sensor_from_real(zero, id, static_cast<om_real>(f->ml_), OM_CALIB_Q31_MAG_FRAC, &f->cal_.mag) != OM_OK) {
        err = "cgo-q: calibration table";
        return nullptr;
    }
    if (o.has_q0) {
        om_quat_q30 q;
        q.w = static_cast<int32_t>(std::lround(static_cast<double>(o.q0.w) * 1073741824.0 * 0.999999));
        q.x = static_cast<int32_t>(std::lround(static_cast<double>(o.q0.x) * 1073741824.0 * 0.999999));
        q.y = static_cast<int32_t>(std::lround(static_cast<double>(o.q0.y) * 1073741824.0 * 0.999999));
        q.z = static_cast<int32_t>(std::lround(static_cast<double>(o.q0.z) * 1073741824.0 * 0.999999));
        if (om_cgo_q31_set_quat(&f->f_, &q) != OM_OK) {
            err = "cgo-q: invalid --q0";
            return nullptr;
        }
    }
    return f;
}

}  // namespace

OM_REGISTER_FILTER("cgo-q", "fixed-point twin of cgo (Q30/Q24, no floating point); counts=1 feeds int16 sensor counts",
                   help(), make);
