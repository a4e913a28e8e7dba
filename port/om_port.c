/* om_port.c - sample model helpers. */
#include "om_port.h"

void om_port_sample_clear(om_port_sample *s)
{
    if (!s) return;
    memset(s, 0, sizeof *s);
}

void om_port_sample_set_raw(om_port_sample *s, int k, int32_t x, int32_t y, int32_t z, om_real scale)
{
    if (!s || k < 0 || k >= OM_PORT_NSENS) return;
    s->counts[k][0] = x;
    s->counts[k][1] = y;
    s->counts[k][2] = z;
    s->scale[k] = scale;
    s->has = (uint8_t)(s->has | (1u << k));
    s->raw = (uint8_t)(s->raw | (1u << k));
}

void om_port_sample_set_si(om_port_sample *s, int k, om_real x, om_real y, om_real z)
{
    if (!s || k < 0 || k >= OM_PORT_NSENS) return;
    s->si[k][0] = x;
    s->si[k][1] = y;
    s->si[k][2] = z;
    s->has = (uint8_t)(s->has | (1u << k));
    s->raw = (uint8_t)(s->raw & ~(1u << k));
}

static om_vec3 reading(const om_port_sample *s, int k)
{
    om_vec3 v;
    if (s->raw & (1u << k)) {
        v.x = (om_real)s->counts[k][0] * s->scale[k];
        v.y = (om_real)s->counts[k][1] * s->scale[k];
        v.z = (om_real)s->counts[k][2] * s->scale[k];
    } else {
        v.x = s->si[k][0];
        v.y = s->si[k][1];
        v.z = s->si[k][2];
    }
    return v;
}

size_t om_port_window_push(uint8_t *buf, uint16_t *start, uint16_t *end, size_t cap, const uint8_t *data, size_t n)
{
    size_t room;
    if (*start > 0) {
        memmove(buf, buf + *start, (size_t)(*end - *start));
        *end = (uint16_t)(*end - *start);
        *start = 0;
    }
    room = cap - *end;
    if (n > room) n = room;
    memcpy(buf + *end, data, n);
    *end = (uint16_t)(*end + n);
    return n;
}

om_status om_port_to_imu(const om_port_sample *in, om_imu_sample *out)
{
    om_vec3 zero = {OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    if (!in || !out) return OM_E_ARG;
    out->t_us = in->t_us;
    out->has = (uint8_t)(in->has & (OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG));
    out->gyro_rad_s = (in->has & OM_HAS_GYRO) ? reading(in, OM_PORT_GYRO) : zero;
    out->acc_m_s2 = (in->has & OM_HAS_ACC) ? reading(in, OM_PORT_ACC) : zero;
    out->mag_ut = (in->has & OM_HAS_MAG) ? reading(in, OM_PORT_MAG) : zero;
    return OM_OK;
}
