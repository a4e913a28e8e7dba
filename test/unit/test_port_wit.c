/* test_port_wit.c - WitMotion decoder: scaling, sample assembly at 0x52, timestamps, split
 * invariance, resynchronisation and counters. */
#include <string.h>

#include "om_wit.h"
#include "om_test.h"

#define MAXS 2000
typedef struct {
    om_port_sample s[MAXS];
    int ns;
    om_port_stats st;
} result;

static void decode(const uint8_t *buf, size_t n, long chunk, result *r)
{
    static om_wit_dec d;
    unsigned seed = (unsigned)(chunk <= 0 ? -chunk + 1 : 1);
    size_t i = 0;
    memset(r, 0, sizeof *r);
    if (om_wit_init(&d, NULL) != OM_OK) return;
    while (i < n) {
        size_t c = chunk > 0 ? (size_t)chunk : (size_t)(1 + (seed = seed * 1103515245u + 12345u) / 65536u % 37u);
        if (c > n - i) c = n - i;
        while (c > 0) {
            /* host time = offset of the chunk, so the host-time path is split-dependent only
             * through which chunk completes a packet: tests with host time use chunk == 1 */
            size_t k = om_wit_push(&d, buf + i, c, (uint32_t)(i + c));
            om_port_sample s;
            i += k;
            c -= k;
            while (om_wit_pop(&d, &s))
                if (r->ns < MAXS) r->s[r->ns++] = s;
        }
    }
    r->st = d.st;
}

static size_t pkt(uint8_t *o, uint8_t type, int a, int b, int c, int d)
{
    uint8_t data[8];
    om_port_put_u16le(data, (uint16_t)(a & 0xFFFF));
    om_port_put_u16le(data + 2, (uint16_t)(b & 0xFFFF));
    om_port_put_u16le(data + 4, (uint16_t)(c & 0xFFFF));
    om_port_put_u16le(data + 6, (uint16_t)(d & 0xFFFF));
    om_wit_encode(type, data, o);
    return OM_WIT_PACKET;
}

static size_t tpkt(uint8_t *o, unsigned ms_total)
{
    uint8_t data[8];
    unsigned ms = ms_total % 1000u, s = ms_total / 1000u;
    data[0] = 24;
    data[1] = 5;
    data[2] = 17;
    data[3] = (uint8_t)(12 + s / 3600u);
    data[4] = (uint8_t)(s / 60u % 60u);
    data[5] = (uint8_t)(s % 60u);
    om_port_put_u16le(data + 6, (uint16_t)ms);
    om_wit_encode(0x50, data, o);
    return OM_WIT_PACKET;
}

static void test_wit_checksum_is_low_byte_of_sum(void)
{
    uint8_t o[11];
    /* datasheet example: 55 51 ... checksum = sum of the 10 first bytes & 0xFF */
    size_t n = pkt(o, 0x51, 0x0102, 0, 0x0800, 0x0BB8);
    unsigned sum = 0, i;
    for (i = 0; i < 10; i++) sum += o[i];
    OM_CHECK(n == 11 && o[10] == (uint8_t)sum);
    OM_CHECK(o[0] == 0x55 && o[1] == 0x51 && o[2] == 0x02 && o[3] == 0x01);
}

static void test_wit_sample_at_gyro_with_latest_acc_mag(void)
{
    uint8_t buf[200];
    size_t o = 0;
    result r;
    o += pkt(buf + o, 0x51, 0, 0, 2048, 0);      /* 1 g on z */
    o += pkt(buf + o, 0x51, 100, 0, 2048, 0);    /* newer acc replaces it */
    o += pkt(buf + o, 0x54, 10, -20, 30, 0);
    o += pkt(buf + o, 0x53, 1, 2, 3, 4);         /* angle: skipped */
    o += pkt(buf + o, 0x52, 16384, -16384, 0, 0); /* +-1000 deg/s */
    o += pkt(buf + o, 0x52, 1, 2, 3, 0);          /* nothing new: gyro only */
    decode(buf, o, 1, &r);
    OM_CHECK(r.ns == 2);
    OM_CHECK(r.s[0].has == (OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG) && r.s[0].raw == r.s[0].has);
    OM_CHECK(r.s[0].counts[OM_PORT_ACC][0] == 100 && r.s[0].counts[OM_PORT_ACC][2] == 2048);
    OM_CHECK(r.s[0].counts[OM_PORT_MAG][1] == -20);
    OM_CHECK(r.s[0].counts[OM_PORT_GYRO][1] == -16384);
    OM_CHECK(r.s[1].has == OM_HAS_GYRO);
    OM_CHECK(r.st.unknown == 1 && r.st.frames == 6 && r.st.samples == 2);
    {
        om_imu_sample s;
        OM_CHECK(om_port_to_imu(&r.s[0], &s) == OM_OK);
        /* 2048 counts = 1 g exactly (2048/32768*16); the scale product is one rounding */
        OM_CHECK_NEAR(s.acc_m_s2.z, 9.80665, 1e-5);
        OM_CHECK_NEAR(s.gyro_rad_s.x, 1000.0 * 3.14159265358979 / 180.0, 1e-4);
        OM_CHECK(s.acc_m_s2.z == (om_real)2048 * OM_WIT_ACC_SCALE);
    }
}

static void test_wit_time_packets_give_sensor_time(void)
{
    uint8_t buf[200];
    size_t o = 0;
    result r;
    uint32_t t0;
    o += pkt(buf + o, 0x52, 1, 1, 1, 0); /* before any time packet: host time */
    o += tpkt(buf + o, 1500);
    o += pkt(buf + o, 0x52, 1, 1, 1, 0);
    o += tpkt(buf + o, 1505);
    o += pkt(buf + o, 0x52, 1, 1, 1, 0);
    decode(buf, o, 1, &r);
    OM_CHECK(r.ns == 3);
    OM_CHECK(r.s[0].tsrc == OM_PORT_T_HOST && r.s[0].t_us == 11u); /* host time = bytes fed */
    OM_CHECK(r.s[1].tsrc == OM_PORT_T_SENSOR && r.s[2].tsrc == OM_PORT_T_SENSOR);
    OM_CHECK(r.s[2].t_us - r.s[1].t_us == 5000u);
    {
        uint8_t d[8] = {0, 1, 1, 0, 0, 0, 0, 0}; /* 2000-01-01 00:00:00.000 = 0 */
        OM_CHECK(om_wit_time_us(d, &t0) == OM_OK && t0 == 0);
        d[2] = 2; /* one day later */
        OM_CHECK(om_wit_time_us(d, &t0) == OM_OK && t0 == (uint32_t)(86400000000ull & 0xFFFFFFFFu));
        d[1] = 13;
        OM_CHECK(om_wit_time_us(d, &t0) == OM_E_RANGE);
    }
}

static void test_wit_midnight_is_a_normal_step(void)
{
    /* 23:59:59.999 -> next day 00:00:00.004 is +5 ms mod 2^32 */
    uint8_t a[8] = {24, 12, 31, 23, 59, 59, 0xE7, 0x03}, b[8] = {25, 1, 1, 0, 0, 0, 4, 0};
    uint32_t ta, tb;
    OM_CHECK(om_wit_time_us(a, &ta) == OM_OK && om_wit_time_us(b, &tb) == OM_OK);
    OM_CHECK(tb - ta == 5000u);
}

static size_t build_stream(uint8_t *buf, size_t cap, int n, int *ncorrupt, int *nbadtype, size_t *garbage)
{
    size_t o = 0;
    int i;
    *ncorrupt = *nbadtype = 0;
    *garbage = 0;
    for (i = 0; i < n && o + 120 < cap; i++) {
        if (i % 9 == 4) {
            size_t g = (size_t)(1 + i % 13), k;
            for (k = 0; k < g; k++) buf[o++] = (uint8_t)(0x60u + k); /* no 0x55 */
            *garbage += g;
        }
        if (i % 10 == 7) { /* corrupted checksum */
            o += pkt(buf + o, 0x52, 7, 7, 7, 0);
            buf[o - 1] ^= 0x01u;
            (*ncorrupt)++;
        }
        if (i % 12 == 2) { /* head byte with an impossible type */
            buf[o++] = 0x55;
            buf[o++] = 0x10;
            (*nbadtype)++;
        }
        o += tpkt(buf + o, (unsigned)(i * 5));
        o += pkt(buf + o, 0x51, i, -i, 2048, 0);
        if (i % 3 == 0) o += pkt(buf + o, 0x54, 100 + i, 0, -100, 0);
        o += pkt(buf + o, 0x52, i * 3, 0, -i, 0);
    }
    return o;
}

static void test_wit_split_invariance_and_counters(void)
{
    static uint8_t buf[120 * 1000];
    static result r1, r2, r3;
    int nc, nb, i;
    size_t g;
    size_t n = build_stream(buf, sizeof buf, 1000, &nc, &nb, &g);
    decode(buf, n, 1, &r1);
    decode(buf, n, (long)n, &r2);
    decode(buf, n, -11, &r3);
    OM_CHECK(r1.ns == 1000 && r2.ns == 1000 && r3.ns == 1000);
    for (i = 0; i < r1.ns; i++) {
        /* sensor time everywhere, so all three decodings agree exactly */
        OM_CHECK(memcmp(&r1.s[i], &r2.s[i], sizeof r1.s[i]) == 0);
        OM_CHECK(memcmp(&r1.s[i], &r3.s[i], sizeof r1.s[i]) == 0);
        OM_CHECK(r1.s[i].counts[OM_PORT_GYRO][0] == i * 3);
        OM_CHECK(((r1.s[i].has & OM_HAS_MAG) != 0) == (i % 3 == 0));
        if (i > 0) OM_CHECK(r1.s[i].t_us - r1.s[i - 1].t_us == 5000u);
    }
    OM_CHECK(memcmp(&r1.st, &r2.st, sizeof r1.st) == 0 && memcmp(&r1.st, &r3.st, sizeof r1.st) == 0);
    OM_CHECK(r1.st.crc_errors >= (uint32_t)nc);
    OM_CHECK(r1.st.bad_length >= (uint32_t)nb);
    OM_CHECK(r1.st.bytes_skipped >= (uint32_t)g + 11u * (uint32_t)nc + 2u * (uint32_t)nb);
}

static void test_wit_every_split_offset(void)
{
    uint8_t buf[64];
    size_t n = 0, cut;
    n += pkt(buf + n, 0x51, 1, 2, 3, 0);
    n += pkt(buf + n, 0x52, 4, 5, 6, 0);
    n += pkt(buf + n, 0x52, 7, 8, 9, 0);
    for (cut = 0; cut <= n; cut++) {
        om_wit_dec d;
        om_port_sample s;
        int got = 0;
        if (om_wit_init(&d, NULL) != OM_OK) break;
        (void)om_wit_push(&d, buf, cut, 0);
        while (om_wit_pop(&d, &s)) got++;
        if (cut < n) (void)om_wit_push(&d, buf + cut, n - cut, 0);
        while (om_wit_pop(&d, &s)) got++;
        OM_CHECK(got == 2 && d.st.bytes_skipped == 0 && d.st.frames == 3);
    }
}

static void test_wit_truncated_packet_costs_only_itself(void)
{
    uint8_t buf[64];
    size_t n = 0;
    result r;
    n += pkt(buf + n, 0x52, 4, 5, 6, 0);
    n -= 4; /* truncated */
    n += pkt(buf + n, 0x52, 7, 8, 9, 0);
    decode(buf, n, 1, &r);
    OM_CHECK(r.ns == 1 && r.s[0].counts[0][0] == 7);
    OM_CHECK(r.st.bytes_skipped == 7 && r.st.crc_errors >= 1);
}

static void test_wit_rejects_bad_config(void)
{
    om_wit_dec d;
    om_wit_config c = OM_WIT_CONFIG_DEFAULT;
    c.mag_scale = OM_R(0.0);
    OM_CHECK(om_wit_init(&d, &c) == OM_E_ARG);
    OM_CHECK(om_wit_init(NULL, NULL) == OM_E_ARG);
}

int main(void)
{
    OM_RUN(test_wit_checksum_is_low_byte_of_sum);
    OM_RUN(test_wit_sample_at_gyro_with_latest_acc_mag);
    OM_RUN(test_wit_time_packets_give_sensor_time);
    OM_RUN(test_wit_midnight_is_a_normal_step);
    OM_RUN(test_wit_split_invariance_and_counters);
    OM_RUN(test_wit_every_split_offset);
    OM_RUN(test_wit_truncated_packet_costs_only_itself);
    OM_RUN(test_wit_rejects_bad_config);
    OM_TEST_END("test_port_wit");
}
