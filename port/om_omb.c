/* om_omb.c - OpenMotion binary frames: CRC-16, encoder, resynchronising stream decoder.
 * Wire format and worked example: docs/protocol.md. */
#include "om_omb.h"

/* CRC-16/CCITT-FALSE, 4-bit table (32 bytes of flash, two lookups per byte). */
static const uint16_t crc_nib[16] = {0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7,
                                     0x8108, 0x9129, 0xA14A, 0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF};

uint16_t om_crc16_ccitt(uint16_t crc, const uint8_t *p, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        crc = (uint16_t)((crc << 4) ^ crc_nib[((crc >> 12) ^ (p[i] >> 4)) & 0x0Fu]);
        crc = (uint16_t)((crc << 4) ^ crc_nib[((crc >> 12) ^ (p[i] & 0x0Fu)) & 0x0Fu]);
    }
    return crc;
}

static unsigned popcount3(unsigned has)
{
    return (has & 1u) + ((has >> 1) & 1u) + ((has >> 2) & 1u);
}

/* ---- encoder ------------------------------------------------------------ */
static size_t finish(uint8_t *buf, uint8_t type, size_t len)
{
    uint16_t crc;
    buf[0] = OM_OMB_SYNC0;
    buf[1] = OM_OMB_SYNC1;
    buf[2] = OM_OMB_VERSION;
    buf[3] = (uint8_t)len;
    buf[4] = type;
    crc = om_crc16_ccitt(0xFFFFu, buf + 2, 3u + len);
    om_port_put_u16le(buf + OM_OMB_HEADER + len, crc);
    return OM_OMB_HEADER + len + 2u;
}

static void put_f32(uint8_t *p, om_real v) { om_port_put_u32le(p, om_port_f32_to_bits((float)v)); }

size_t om_omb_encode_imu(const om_imu_sample *s, uint8_t seq, uint8_t *buf, size_t cap)
{
    unsigned has, k;
    size_t len, o;
    if (!s || !buf) return 0;
    has = s->has & 7u;
    len = 6u + 12u * popcount3(has);
    if (cap < OM_OMB_HEADER + len + 2u) return 0;
    om_port_put_u32le(buf + 5, s->t_us);
    buf[9] = (uint8_t)has;
    buf[10] = seq;
    o = 11;
    for (k = 0; k < 3; k++) {
        const om_vec3 *v = k == 0 ? &s->gyro_rad_s : k == 1 ? &s->acc_m_s2 : &s->mag_ut;
        if (!(has & (1u << k))) continue;
        put_f32(buf + o, v->x);
        put_f32(buf + o + 4, v->y);
        put_f32(buf + o + 8, v->z);
        o += 12;
    }
    return finish(buf, OM_OMB_T_SAMPLE_F32, len);
}

static uint16_t sat16(int32_t c)
{
    if (c > 32767) c = 32767;
    if (c < -32768) c = -32768;
    return (uint16_t)(c < 0 ? (uint32_t)(c + 65536) : (uint32_t)c);
}

size_t om_omb_encode_raw(const om_port_sample *s, uint8_t *buf, size_t cap)
{
    unsigned has, k, j;
    size_t len, o;
    if (!s || !buf) return 0;
    has = (unsigned)(s->has & s->raw) & 7u;
    len = 6u + 6u * popcount3(has);
    if (cap < OM_OMB_HEADER + len + 2u) return 0;
    om_port_put_u32le(buf + 5, s->t_us);
    buf[9] = (uint8_t)has;
    buf[10] = s->seq;
    o = 11;
    for (k = 0; k < 3; k++) {
        if (!(has & (1u << k))) continue;
        for (j = 0; j < 3; j++) om_port_put_u16le(buf + o + 2 * j, sat16(s->counts[k][j]));
        o += 6;
    }
    return finish(buf, OM_OMB_T_SAMPLE_I16, len);
}

size_t om_omb_encode_scale(const om_real scale[OM_PORT_NSENS], uint8_t *buf, size_t cap)
{
    if (!scale || !buf || cap < OM_OMB_HEADER + 12u + 2u) return 0;
    put_f32(buf + 5, scale[0]);
    put_f32(buf + 9, scale[1]);
    put_f32(buf + 13, scale[2]);
    return finish(buf, OM_OMB_T_SCALE, 12u);
}

size_t om_omb_encode_attitude(uint32_t t_us, om_quat q, uint8_t frame, uint8_t flags, uint8_t *buf, size_t cap)
{
    if (!buf || cap < OM_OMB_HEADER + 22u + 2u) return 0;
    om_port_put_u32le(buf + 5, t_us);
    buf[9] = frame;
    buf[10] = flags;
    put_f32(buf + 11, q.w);
    put_f32(buf + 15, q.x);
    put_f32(buf + 19, q.y);
    put_f32(buf + 23, q.z);
    return finish(buf, OM_OMB_T_ATTITUDE, 22u);
}

/* ---- decoder ------------------------------------------------------------ */
static int scale_ok(om_real s) { return s == s && s >= OM_R(0.0) && s - s == OM_R(0.0); }

om_status om_omb_init(om_omb_dec *d, const om_omb_config *cfg)
{
    om_omb_config def = OM_OMB_CONFIG_DEFAULT;
    int k;
    if (!d) return OM_E_ARG;
    if (!cfg) cfg = &def;
    for (k = 0; k < OM_PORT_NSENS; k++)
        if (!scale_ok(cfg->scale[k])) return OM_E_ARG;
    memset(d, 0, sizeof *d);
    d->cfg = *cfg;
    om_omb_reset(d);
    return OM_OK;
}

void om_omb_reset(om_omb_dec *d)
{
    int k;
    if (!d) return;
    d->start = d->end = 0;
    d->have_seq = 0;
    for (k = 0; k < OM_PORT_NSENS; k++) d->scale[k] = d->cfg.scale[k];
}

const om_port_stats *om_omb_stats(const om_omb_dec *d) { return d ? &d->st : NULL; }

size_t om_omb_push(om_omb_dec *d, const uint8_t *data, size_t n)
{
    if (!d || !data || n == 0) return 0;
    n = om_port_window_push(d->buf, &d->start, &d->end, OM_OMB_BUF, data, n);
    return n;
}

static void skip(om_omb_dec *d, size_t k)
{
    d->start = (uint16_t)(d->start + k);
    om_port_inc(&d->st.bytes_skipped, (uint32_t)k);
}

/* Payload length allowed for a type (has-dependent lengths are checked after the CRC). */
static int len_ok(uint8_t type, uint8_t len)
{
    switch (type) {
    case OM_OMB_T_SAMPLE_F32: return len >= 6u && (len - 6u) % 12u == 0 && len <= 6u + 36u;
    case OM_OMB_T_SAMPLE_I16: return len >= 6u && (len - 6u) % 6u == 0 && len <= 6u + 18u;
    case OM_OMB_T_SCALE: return len == 12u;
    case OM_OMB_T_ATTITUDE: return len == 22u;
    default: return len <= OM_OMB_MAX_PAYLOAD;
    }
}

static om_real get_f32(const uint8_t *p) { return (om_real)om_port_f32_from_bits(om_port_get_u32le(p)); }

static void seq_check(om_omb_dec *d, uint8_t seq)
{
    if (d->have_seq && seq != (uint8_t)(d->last_seq + 1u)) om_port_inc(&d->st.seq_gaps, 1);
    d->last_seq = seq;
    d->have_seq = 1;
}

/* Decodes a frame whose CRC is good; returns the event. */
static int decode(om_omb_dec *d, const uint8_t *p, uint8_t len, uint8_t type, om_port_sample *s,
                  om_port_attitude *a)
{
    const uint8_t *pl = p + OM_OMB_HEADER;
    unsigned has, k;
    size_t o = 6;
    switch (type) {
    case OM_OMB_T_SAMPLE_F32:
    case OM_OMB_T_SAMPLE_I16: {
        size_t per = type == OM_OMB_T_SAMPLE_F32 ? 12u : 6u;
        has = pl[4];
        if (has > 7u || 6u + per * popcount3(has) != len) {
            om_port_inc(&d->st.bad_payload, 1);
            return OM_OMB_NONE;
        }
        if (type == OM_OMB_T_SAMPLE_I16) {
            for (k = 0; k < 3; k++) {
                if ((has & (1u << k)) && !(d->scale[k] > OM_R(0.0))) {
                    om_port_inc(&d->st.bad_payload, 1); /* raw counts but no scale known yet */
                    return OM_OMB_NONE;
                }
            }
        }
        if (!s) return OM_OMB_NONE;
        om_port_sample_clear(s);
        s->t_us = om_port_get_u32le(pl);
        s->seq = pl[5];
        s->tsrc = OM_PORT_T_SENSOR;
        for (k = 0; k < 3; k++) {
            if (!(has & (1u << k))) continue;
            if (type == OM_OMB_T_SAMPLE_F32) {
                om_port_sample_set_si(s, (int)k, get_f32(pl + o), get_f32(pl + o + 4), get_f32(pl + o + 8));
            } else {
                om_port_sample_set_raw(s, (int)k, om_port_s16(om_port_get_u16le(pl + o)),
                                       om_port_s16(om_port_get_u16le(pl + o + 2)),
                                       om_port_s16(om_port_get_u16le(pl + o + 4)), d->scale[k]);
            }
            o += per;
        }
        seq_check(d, s->seq);
        om_port_inc(&d->st.samples, 1);
        return OM_OMB_SAMPLE;
    }
    case OM_OMB_T_SCALE:
        for (k = 0; k < 3; k++) {
            om_real v = get_f32(pl + 4 * k);
            if (!scale_ok(v)) {
                om_port_inc(&d->st.bad_payload, 1);
                return OM_OMB_NONE;
            }
        }
        for (k = 0; k < 3; k++) d->scale[k] = get_f32(pl + 4 * k);
        return OM_OMB_NONE;
    case OM_OMB_T_ATTITUDE:
        if (!a) return OM_OMB_NONE;
        a->t_us = om_port_get_u32le(pl);
        a->frame = pl[4];
        a->flags = pl[5];
        a->q.w = get_f32(pl + 6);
        a->q.x = get_f32(pl + 10);
        a->q.y = get_f32(pl + 14);
        a->q.z = get_f32(pl + 18);
        return OM_OMB_ATTITUDE;
    default:
        om_port_inc(&d->st.unknown, 1);
        return OM_OMB_NONE;
    }
}

int om_omb_pop(om_omb_dec *d, om_port_sample *s, om_port_attitude *a)
{
    if (!d) return OM_OMB_NONE;
    for (;;) {
        const uint8_t *p = d->buf + d->start;
        size_t n = (size_t)(d->end - d->start), i, total;
        uint8_t len, type;
        int ev;
        if (n == 0) return OM_OMB_NONE;
        if (p[0] != OM_OMB_SYNC0) {
            for (i = 1; i < n && p[i] != OM_OMB_SYNC0; i++) {
            }
            skip(d, i);
            continue;
        }
        if (n < 2) return OM_OMB_NONE;
        if (p[1] != OM_OMB_SYNC1) {
            skip(d, 1);
            continue;
        }
        /* header fields are checked as soon as each byte is there, so an impossible header
         * never makes us wait for a payload that is not coming */
        if (n >= 3 && p[2] != OM_OMB_VERSION) {
            om_port_inc(&d->st.bad_length, 1);
            skip(d, 1);
            continue;
        }
        if (n >= 4 && p[3] > OM_OMB_MAX_PAYLOAD) {
            om_port_inc(&d->st.bad_length, 1);
            skip(d, 1);
            continue;
        }
        if (n < OM_OMB_HEADER) return OM_OMB_NONE;
        len = p[3];
        type = p[4];
        if (!len_ok(type, len)) {
            om_port_inc(&d->st.bad_length, 1);
            skip(d, 1);
            continue;
        }
        total = OM_OMB_HEADER + len + 2u;
        if (n < total) return OM_OMB_NONE;
        if (om_crc16_ccitt(0xFFFFu, p + 2, 3u + len) != om_port_get_u16le(p + OM_OMB_HEADER + len)) {
            om_port_inc(&d->st.crc_errors, 1);
            skip(d, 1);
            continue;
        }
        om_port_inc(&d->st.frames, 1);
        ev = decode(d, p, len, type, s, a);
        d->start = (uint16_t)(d->start + total);
        if (ev != OM_OMB_NONE) return ev;
    }
}
