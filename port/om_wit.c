/* om_wit.c - WitMotion standard protocol decoder. */
#include "om_wit.h"

static int scale_ok(om_real s) { return s == s && s > OM_R(0.0) && s - s == OM_R(0.0); }

om_status om_wit_init(om_wit_dec *d, const om_wit_config *cfg)
{
    om_wit_config def = OM_WIT_CONFIG_DEFAULT;
    if (!d) return OM_E_ARG;
    if (!cfg) cfg = &def;
    if (!scale_ok(cfg->acc_scale) || !scale_ok(cfg->gyro_scale) || !scale_ok(cfg->mag_scale)) return OM_E_ARG;
    memset(d, 0, sizeof *d);
    d->cfg = *cfg;
    return OM_OK;
}

void om_wit_reset(om_wit_dec *d)
{
    if (!d) return;
    d->start = d->end = 0;
    d->acc_new = d->mag_new = d->have_time = 0;
}

const om_port_stats *om_wit_stats(const om_wit_dec *d) { return d ? &d->st : NULL; }

void om_wit_encode(uint8_t type, const uint8_t data[8], uint8_t out[OM_WIT_PACKET])
{
    unsigned sum, i;
    out[0] = OM_WIT_HEAD;
    out[1] = type;
    memcpy(out + 2, data, 8);
    for (sum = 0, i = 0; i < 10; i++) sum += out[i];
    out[10] = (uint8_t)(sum & 0xFFu);
}

size_t om_wit_push(om_wit_dec *d, const uint8_t *data, size_t n, uint32_t now_us)
{
    if (!d || !data || n == 0) return 0;
    n = om_port_window_push(d->buf, &d->start, &d->end, OM_WIT_BUF, data, n);
    d->now_us = now_us;
    return n;
}

/* days from 2000-01-01 (proleptic Gregorian), civil-from-days inverse (H. Hinnant) */
static uint32_t days_since_2000(unsigned y, unsigned m, unsigned dd)
{
    unsigned yy = m <= 2 ? y - 1 : y;                 /* y >= 2000, so no underflow */
    unsigned era = yy / 400, yoe = yy - era * 400;
    unsigned mp = m > 2 ? m - 3 : m + 9;
    unsigned doy = (153 * mp + 2) / 5 + dd - 1;
    unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return (uint32_t)(era * 146097u + doe) - 730425u; /* 730425 = days(0000-03-01 .. 2000-01-01) */
}

om_status om_wit_time_us(const uint8_t data[8], uint32_t *t_us)
{
    unsigned yy = data[0], mo = data[1], dd = data[2], hh = data[3], mi = data[4], ss = data[5];
    unsigned ms = om_port_get_u16le(data + 6);
    uint64_t t;
    if (!t_us) return OM_E_ARG;
    if (yy > 99 || mo < 1 || mo > 12 || dd < 1 || dd > 31 || hh > 23 || mi > 59 || ss > 59 || ms > 999)
        return OM_E_RANGE;
    t = (uint64_t)days_since_2000(2000u + yy, mo, dd);
    t = ((t * 24u + hh) * 60u + mi) * 60u + ss;
    t = (t * 1000u + ms) * 1000u;
    *t_us = (uint32_t)(t & 0xFFFFFFFFu);
    return OM_OK;
}

static void skip(om_wit_dec *d, size_t k)
{
    d->start = (uint16_t)(d->start + k);
    om_port_inc(&d->st.bytes_skipped, (uint32_t)k);
}

static void xyz(const uint8_t *p, int32_t v[3])
{
    v[0] = om_port_s16(om_port_get_u16le(p));
    v[1] = om_port_s16(om_port_get_u16le(p + 2));
    v[2] = om_port_s16(om_port_get_u16le(p + 4));
}

int om_wit_pop(om_wit_dec *d, om_port_sample *s)
{
    if (!d) return 0;
    for (;;) {
        const uint8_t *p = d->buf + d->start;
        size_t n = (size_t)(d->end - d->start), i;
        unsigned sum;
        if (n == 0) return 0;
        if (p[0] != OM_WIT_HEAD) {
            for (i = 1; i < n && p[i] != OM_WIT_HEAD; i++) {
            }
            skip(d, i);
            continue;
        }
        if (n < 2) return 0;
        if (p[1] < 0x50u || p[1] > 0x5Fu) { /* not a WitMotion packet type: reject at once */
            om_port_inc(&d->st.bad_length, 1);
            skip(d, 1);
            continue;
        }
        if (n < OM_WIT_PACKET) return 0;
        for (sum = 0, i = 0; i < 10; i++) sum += p[i];
        if ((uint8_t)(sum & 0xFFu) != p[10]) {
            om_port_inc(&d->st.crc_errors, 1);
            skip(d, 1);
            continue;
        }
        om_port_inc(&d->st.frames, 1);
        d->start = (uint16_t)(d->start + OM_WIT_PACKET);
        switch (p[1]) {
        case 0x50: {
            uint32_t t;
            if (om_wit_time_us(p + 2, &t) != OM_OK) {
                om_port_inc(&d->st.bad_payload, 1);
                break;
            }
            d->t_sensor_us = t;
            d->have_time = 1;
            break;
        }
        case 0x51:
            xyz(p + 2, d->acc);
            d->acc_new = 1;
            break;
        case 0x54:
            xyz(p + 2, d->mag);
            d->mag_new = 1;
            break;
        case 0x52: {
            int32_t g[3];
            xyz(p + 2, g);
            if (!s) break;
            om_port_sample_clear(s);
            s->t_us = d->have_time ? d->t_sensor_us : d->now_us;
            s->tsrc = (uint8_t)(d->have_time ? OM_PORT_T_SENSOR : OM_PORT_T_HOST);
            om_port_sample_set_raw(s, OM_PORT_GYRO, g[0], g[1], g[2], d->cfg.gyro_scale);
            if (d->acc_new)
                om_port_sample_set_raw(s, OM_PORT_ACC, d->acc[0], d->acc[1], d->acc[2], d->cfg.acc_scale);
            if (d->mag_new)
                om_port_sample_set_raw(s, OM_PORT_MAG, d->mag[0], d->mag[1], d->mag[2], d->cfg.mag_scale);
            d->acc_new = d->mag_new = 0;
            om_port_inc(&d->st.samples, 1);
            return 1;
        }
        default:
            om_port_inc(&d->st.unknown, 1);
            break;
        }
    }
}
