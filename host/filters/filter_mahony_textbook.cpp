// filter_mahony_textbook.cpp - registers "mahony-textbook": the plain textbook 9D Mahony
// update (host/bench/mahony_textbook.c), the speed yardstick of `make bench`. Not an
// estimator to use: no bias handling beyond its integral term, no rejection, identity start.
#include <memory>

#include "filters/filter.hpp"
extern "C" {
#include "bench/mahony_textbook.h"
}

namespace {

struct TextbookParams {
    om_real kp = 0.5f;  // the textbook's twoKpDef / 2
    om_real ki = 0.0f;  // the textbook's twoKiDef / 2
};

std::vector<om::ParamDef> tb_params(TextbookParams &p)
{
    return {om::param_real("kp", &p.kp, "proportional gain (textbook default 0.5)"),
            om::param_real("ki", &p.ki, "integral gain (textbook default 0)")};
}

class MahonyTextbook : public om::Filter {
public:
    om_mahony_textbook m_{};
    om_frame frame_ = OM_FRAME_NED;
    bool use_mag_ = true;
    uint32_t t_prev_ = 0;
    bool have_t_ = false;

    om_status update(const om_imu_sample &s) override
    {
        float dt = 0.0f;
        if (have_t_) {
            dt = static_cast<float>(s.t_us - t_prev_) * 1e-6f;
            if (dt > 1.0f) dt = 0.0f;
        }
        t_prev_ = s.t_us;
        have_t_ = true;
        om_vec3 g = s.gyro_rad_s, a = s.acc_m_s2, m = use_mag_ ? s.mag_ut : om_v3(0, 0, 0);
        om_mahony_textbook_update(&m_, static_cast<float>(g.x), static_cast<float>(g.y), static_cast<float>(g.z),
                                  static_cast<float>(a.x), static_cast<float>(a.y), static_cast<float>(a.z),
                                  static_cast<float>(m.x), static_cast<float>(m.y), static_cast<float>(m.z), dt);
        return OM_OK;
    }
    om_quat quat() const override
    {
        // the textbook's earth frame is x = magnetic north, z = up (NWU): 180 deg about x to NED
        om_quat q_nwu = om_q(static_cast<om_real>(m_.q0), static_cast<om_real>(m_.q1),
                             static_cast<om_real>(m_.q2), static_cast<om_real>(m_.q3));
        om_quat q_ned = om_quat_mul(om_q(0, 1, 0, 0), q_nwu);
        return om_quat_from_ned(q_ned, frame_);
    }
};

std::string tb_help()
{
    TextbookParams p;
    return om::describe_params(tb_params(p));
}

std::unique_ptr<om::Filter> make_tb(const om::FilterOptions &o, std::string &err)
{
    TextbookParams p;
    if (!om::apply_params(o, tb_params(p), err)) return nullptr;
    std::unique_ptr<MahonyTextbook> f(new MahonyTextbook());
    om_mahony_textbook_init(&f->m_, static_cast<float>(p.kp), static_cast<float>(p.ki));
    f->frame_ = o.frame;
    f->use_mag_ = o.use_mag;
    if (o.has_q0) {
        om_quat q = om_quat_mul(om_q(0, 1, 0, 0), om_quat_to_ned(o.q0, o.frame));  // NED -> NWU
        f->m_.q0 = static_cast<float>(q.w);
        f->m_.q1 = static_cast<float>(q.x);
        f->m_.q2 = static_cast<float>(q.y);
        f->m_.q3 = static_cast<float>(q.z);
    }
    return f;
}

}  // namespace

OM_REGISTER_FILTER("mahony-textbook", "speed yardstick only: plain textbook 9D Mahony update (no rejection)",
                   tb_help(), make_tb);
