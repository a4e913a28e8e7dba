/* test_port_omb.c - OpenMotion binary frames: CRC, encoder/decoder round trip, split invariance,
 * resynchronisation and counters. */
#include <stdlib.h>
#include <string.h>

#include "om_omb.h"
#include "openmotion/om_math.h"
#include "om_test.h"

#define MAXS 600
typedef struct {
    om_port_sample s[MAXS];
    om_port_attitude a[MAXS];
    int ns, na;
    om_port_stats st;
} result;

/* feeds buf in chunks: chunk <= 0 means pseudo-random sizes 1..97 from seed -chunk */
static void decode(const uint8_t *buf, size_t n, long chunk, result *r)
{
    om_omb_dec d;
    om_omb_config cfg = OM_OMB_CONFIG_DEFAULT;
    unsigned seed = (unsigned)(chunk <= 0 ? -chunk + 1 : 1);
    size_t i = 0;
    memset(r, 0, sizeof *r);
    cfg.scale[0] = OM_R(0.001);
    if (om_omb_init(&d, &cfg) != OM_OK) return;
    while (i < n) {
        size_t c = chunk > 0 ? (size_t)chunk : (size_t)(1 + (seed = seed * 1103515245u + 12345u) / 65536u % 97u);
        if (c > n - i) c = n - i;
        while (c > 0) {
            size_t k = om_omb_push(&d, buf + i, c);
            int e;
            om_port_sample s;
            om_port_attitude a;
            i += k;
            c -= k;
            while ((e = om_omb_pop(&d, &s, &a)) != OM_OMB_NONE) {
                if (e == OM_OMB_SAMPLE && r->ns < MAXS) r->s[r->ns++] = s;
                if (e == OM_OMB_ATTITUDE && r->na < MAXS) r->a[r->na++] = a;
            }
        }
    }
    r->st = d.st;
}

static int same(const result *a, const result *b)
{
    int i;
    if (a->ns != b->ns || a->na != b->na) return 0;
    if (memcmp(&a->st, &b->st, sizeof a->st) != 0) return 0;
    for (i = 0; i < a->ns; i++)
        if (memcmp(&a->s[i], &b->s[i], sizeof a->s[i]) != 0) return 0;
    for (i = 0; i < a->na; i++)
        if (memcmp(&a->a[i], &b->a[i], sizeof a->a[i]) != 0) return 0;
    return 1;
}

static om_imu_sample mk(int i)
{
    om_imu_sample s;
    memset(&s, 0, sizeof s);
    s.t_us = 1000000u + (uint32_t)i * 3500u;
    s.has = (uint8_t)(i % 5 == 0 ? 0x03 : 0x07);
    s.gyro_rad_s = om_v3(OM_R(0.01) * (om_real)i, OM_R(-0.5), OM_R(1.25));
    s.acc_m_s2 = om_v3(OM_R(0.1), OM_R(-0.2), OM_R(9.81));
    s.mag_ut = om_v3(OM_R(20.0), OM_R(-3.0), OM_R(40.0) + (om_real)i);
    return s;
}

static size_t frame(int i, uint8_t *out)
{
    om_imu_sample s = mk(i);
    return om_omb_encode_imu(&s, (uint8_t)i, out, OM_OMB_MAX_FRAME);
}

static void test_omb_crc16_check_value(void)
{
    const uint8_t s[] = "123456789";
    OM_CHECK(om_crc16_ccitt(0xFFFFu, s, 9) == 0x29B1u); /* CRC-16/CCITT-FALSE catalogue check */
}

static void test_omb_worked_example_matches_docs(void)
{
    /* docs/protocol.md: t = 1000 us, has gyro+acc, seq 7, gyro (0, 0, 1) rad/s, acc (0, 0, 9.80665) */
    static const uint8_t want[] = {0xA5, 0x4F, 0x01, 0x1E, 0x01, 0xE8, 0x03, 0x00, 0x00, 0x03, 0x07,
                                   0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80,
                                   0x3F, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0A, 0xE8,
                                   0x1C, 0x41, 0xE2, 0x75};
    uint8_t buf[OM_OMB_MAX_FRAME];
    om_imu_sample s;
    size_t n;
    memset(&s, 0, sizeof s);
    s.t_us = 1000;
    s.has = OM_HAS_GYRO | OM_HAS_ACC;
    s.gyro_rad_s = om_v3(OM_R(0.0), OM_R(0.0), OM_R(1.0));
    s.acc_m_s2 = om_v3(OM_R(0.0), OM_R(0.0), OM_R(9.80665));
    n = om_omb_encode_imu(&s, 7, buf, sizeof buf);
    /* expected bytes (CRC included) computed independently with a bitwise CRC in Python */
    OM_CHECK(n == sizeof want);
    OM_CHECK(memcmp(buf, want, sizeof want) == 0);
}

static void test_omb_round_trip_is_bit_exact(void)
{
    uint8_t buf[OM_OMB_MAX_FRAME];
    result r;
    om_imu_sample in = mk(3), out;
    size_t n = om_omb_encode_imu(&in, 3, buf, sizeof buf);
    decode(buf, n, 1, &r);
    OM_CHECK(r.ns == 1 && r.st.frames == 1 && r.st.bytes_skipped == 0);
    OM_CHECK(om_port_to_imu(&r.s[0], &out) == OM_OK);
    OM_CHECK(out.t_us == in.t_us && out.has == in.has && r.s[0].seq == 3);
    /* float32 on the wire: exact in the float build, float-rounded in the double build */
    OM_CHECK(out.gyro_rad_s.x == (om_real)(float)in.gyro_rad_s.x);
    OM_CHECK(out.mag_ut.z == (om_real)(float)in.mag_ut.z);
    OM_CHECK(out.acc_m_s2.z == (om_real)(float)in.acc_m_s2.z);
}

static void test_omb_raw_path_keeps_counts_and_scale_frame(void)
{
    uint8_t buf[4 * OM_OMB_MAX_FRAME];
    om_port_sample s;
    om_real sc[3] = {OM_R(0.001), OM_R(0.002), OM_R(0.1)};
    result r;
    size_t n;
    om_port_sample_clear(&s);
    s.t_us = 42;
    s.seq = 9;
    om_port_sample_set_raw(&s, OM_PORT_GYRO, -32768, 32767, 5, OM_R(0.0));
    om_port_sample_set_raw(&s, OM_PORT_MAG, 100, -100, 70000, OM_R(0.0)); /* 70000 saturates */
    /* raw sample before any scale: gyro has the config scale (0.001), mag has none -> dropped */
    n = om_omb_encode_raw(&s, buf, sizeof buf);
    decode(buf, n, 1, &r);
    OM_CHECK(r.ns == 0 && r.st.bad_payload == 1 && r.st.frames == 1);
    n = om_omb_encode_scale(sc, buf, sizeof buf);
    n += om_omb_encode_raw(&s, buf + n, sizeof buf - n);
    decode(buf, n, 1, &r);
    OM_CHECK(r.ns == 1);
    OM_CHECK(r.s[0].raw == (OM_HAS_GYRO | OM_HAS_MAG) && r.s[0].has == (OM_HAS_GYRO | OM_HAS_MAG));
    OM_CHECK(r.s[0].counts[0][0] == -32768 && r.s[0].counts[0][1] == 32767 && r.s[0].counts[0][2] == 5);
    OM_CHECK(r.s[0].counts[2][2] == 32767 && r.s[0].counts[2][1] == -100);
    /* scales travel as float32 in the scale frame */
    OM_CHECK(r.s[0].scale[0] == (om_real)(float)OM_R(0.001) && r.s[0].scale[2] == (om_real)(float)OM_R(0.1));
    OM_CHECK(r.s[0].seq == 9 && r.s[0].t_us == 42);
}

static void test_omb_attitude_frame(void)
{
    uint8_t buf[OM_OMB_MAX_FRAME];
    result r;
    om_quat q = om_q(OM_R(0.5), OM_R(-0.5), OM_R(0.5), OM_R(0.5));
    size_t n = om_omb_encode_attitude(77, q, OM_FRAME_ENU, 3, buf, sizeof buf);
    OM_CHECK(n == 29);
    decode(buf, n, 1, &r);
    OM_CHECK(r.na == 1 && r.ns == 0 && r.a[0].t_us == 77 && r.a[0].frame == OM_FRAME_ENU && r.a[0].flags == 3);
    OM_CHECK(om_quat_angle(r.a[0].q, q) == OM_R(0.0));
    OM_CHECK(om_omb_encode_attitude(77, q, 0, 0, buf, 28) == 0); /* cap too small: nothing */
}

/* stream: frames with garbage, corrupted copies and impossible headers between them */
static size_t build_stream(uint8_t *buf, size_t cap, int nframes, int *n_corrupt, int *n_badlen, size_t *garbage)
{
    size_t o = 0;
    unsigned seed = 7;
    int i;
    *n_corrupt = *n_badlen = 0;
    *garbage = 0;
    for (i = 0; i < nframes && o + 4 * OM_OMB_MAX_FRAME < cap; i++) {
        uint8_t f[OM_OMB_MAX_FRAME];
        size_t n = frame(i, f), g, k;
        seed = seed * 1103515245u + 12345u;
        if (i % 7 == 3) { /* garbage without the sync byte */
            g = 1 + seed / 65536u % 23u;
            for (k = 0; k < g; k++) buf[o++] = (uint8_t)(0x30u + (k * 37u) % 0x50u);
            *garbage += g;
        }
        if (i % 11 == 5) { /* corrupted copy: payload byte flipped -> CRC error, then rescan */
            memcpy(buf + o, f, n);
            buf[o + 12] ^= 0x40u;
            o += n;
            (*n_corrupt)++;
        }
        if (i % 13 == 6) { /* impossible length 0xFF: rejected at once, without waiting */
            buf[o++] = OM_OMB_SYNC0;
            buf[o++] = OM_OMB_SYNC1;
            buf[o++] = OM_OMB_VERSION;
            buf[o++] = 0xFF;
            (*n_badlen)++;
        }
        memcpy(buf + o, f, n);
        o += n;
    }
    return o;
}

static void test_omb_split_invariance_and_counters(void)
{
    static uint8_t buf[200 * 4 * OM_OMB_MAX_FRAME];
    static result r1, r2, r3, r4;
    int nc, nb, i;
    size_t garbage;
    size_t n = build_stream(buf, sizeof buf, 300, &nc, &nb, &garbage);
    decode(buf, n, 1, &r1);
    decode(buf, n, (long)n, &r2);
    decode(buf, n, -5, &r3);
    decode(buf, n, 64, &r4);
    OM_CHECK(same(&r1, &r2));
    OM_CHECK(same(&r1, &r3));
    OM_CHECK(same(&r1, &r4));
    OM_CHECK(r1.ns == 300);
    OM_CHECK(r1.st.frames == 300 && r1.st.samples == 300);
    OM_CHECK(r1.st.crc_errors == (uint32_t)nc);
    OM_CHECK(r1.st.bad_length == (uint32_t)nb);
    OM_CHECK(r1.st.seq_gaps == 0);
    /* every sample is the one sent, in order */
    for (i = 0; i < r1.ns; i++) OM_CHECK(r1.s[i].t_us == mk(i).t_us && r1.s[i].seq == (uint8_t)i);
    /* skipped bytes: all garbage, plus the whole corrupted copy and 4-byte bad headers (each
     * rescanned one byte at a time, since no valid frame starts inside them) */
    OM_CHECK(r1.st.bytes_skipped >= (uint32_t)garbage + (uint32_t)(4 * nb));
}

static void test_omb_every_split_offset_of_a_frame(void)
{
    uint8_t two[2 * OM_OMB_MAX_FRAME];
    size_t n = frame(1, two), cut;
    n += frame(2, two + n);
    for (cut = 0; cut <= n; cut++) {
        om_omb_dec d;
        om_port_sample s;
        int got = 0;
        if (om_omb_init(&d, NULL) != OM_OK) break;
        (void)om_omb_push(&d, two, cut);
        while (om_omb_pop(&d, &s, NULL) == OM_OMB_SAMPLE) got++;
        if (cut < n) (void)om_omb_push(&d, two + cut, n - cut);
        while (om_omb_pop(&d, &s, NULL) == OM_OMB_SAMPLE) got++;
        OM_CHECK(got == 2);
        OM_CHECK(d.st.bytes_skipped == 0);
    }
}

static void test_omb_zero_length_and_truncated_frames_do_not_stall(void)
{
    /* a zero-length frame of an unknown type is valid (skipped); a zero-length sample frame is
     * impossible (rejected at once); a truncated frame followed by a good one costs only itself */
    uint8_t buf[4 * OM_OMB_MAX_FRAME];
    uint8_t z[7] = {OM_OMB_SYNC0, OM_OMB_SYNC1, OM_OMB_VERSION, 0x00, 0x7E, 0, 0};
    uint8_t zs[5] = {OM_OMB_SYNC0, OM_OMB_SYNC1, OM_OMB_VERSION, 0x00, OM_OMB_T_SAMPLE_F32};
    uint16_t crc = om_crc16_ccitt(0xFFFFu, z + 2, 3);
    size_t o = 0, n;
    result r;
    om_port_put_u16le(z + 5, crc);
    memcpy(buf + o, z, 7);
    o += 7;
    memcpy(buf + o, zs, 5);
    o += 5;
    n = frame(1, buf + o);
    o += n - 9; /* truncated */
    o += frame(2, buf + o);
    decode(buf, o, 1, &r);
    OM_CHECK(r.ns == 1 && r.s[0].t_us == mk(2).t_us);
    OM_CHECK(r.st.unknown == 1);
    OM_CHECK(r.st.bad_length >= 1);
}

static void test_omb_garbage_never_overflows(void)
{
    /* random bytes (with many sync bytes) of every chunk size: no crash, every byte accounted */
    static uint8_t buf[20000];
    unsigned seed = 99;
    size_t i;
    result r;
    for (i = 0; i < sizeof buf; i++) {
        seed = seed * 1103515245u + 12345u;
        buf[i] = (seed >> 16) % 4u == 0 ? OM_OMB_SYNC0 : (uint8_t)(seed >> 20);
    }
    decode(buf, sizeof buf, -3, &r);
    /* a false accept needs sync1, version, a legal length and a 1-in-65536 CRC: none expected
     * here, so every byte but the (at most one frame long) undecided tail is skipped */
    OM_CHECK(r.st.frames == 0);
    OM_CHECK(r.st.bytes_skipped >= sizeof buf - OM_OMB_MAX_FRAME);
    OM_CHECK(r.st.bytes_skipped <= sizeof buf);
    OM_CHECK(r.st.bad_length > 0);
}

static void test_omb_rejects_bad_config(void)
{
    om_omb_dec d;
    om_omb_config c = OM_OMB_CONFIG_DEFAULT;
    c.scale[1] = OM_R(-1.0);
    OM_CHECK(om_omb_init(&d, &c) == OM_E_ARG);
    OM_CHECK(om_omb_init(NULL, NULL) == OM_E_ARG);
    OM_CHECK(om_omb_push(NULL, NULL, 3) == 0);
    OM_CHECK(om_omb_pop(NULL, NULL, NULL) == OM_OMB_NONE);
}

int main(void)
{
    OM_RUN(test_omb_crc16_check_value);
    OM_RUN(test_omb_worked_example_matches_docs);
    OM_RUN(test_omb_round_trip_is_bit_exact);
    OM_RUN(test_omb_raw_path_keeps_counts_and_scale_frame);
    OM_RUN(test_omb_attitude_frame);
    OM_RUN(test_omb_split_invariance_and_counters);
    OM_RUN(test_omb_every_split_offset_of_a_frame);
    OM_RUN(test_omb_zero_length_and_truncated_frames_do_not_stall);
    OM_RUN(test_omb_garbage_never_overflows);
    OM_RUN(test_omb_rejects_bad_config);
    OM_TEST_END("test_port_omb");
}
