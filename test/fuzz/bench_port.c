/* bench_port.c - `make bench`: throughput of each port decoder in MB/s (and samples/s), on
 * synthetic streams of valid frames with 5 % garbage, fed in 4096-byte chunks as from read().
 * Lives beside the fuzz drivers (it drives the same decoders); speed is measured here, never
 * asserted in tests. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "om_candump.h"
#include "om_csvdec.h"
#include "om_gsusb.h"
#include "om_omb.h"
#include "om_wit.h"

#define BUF_BYTES (8u << 20)
static uint8_t g_buf[BUF_BYTES + 256];

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static uint32_t g_seed = 1;
static uint8_t rnd(void)
{
    g_seed = g_seed * 1103515245u + 12345u;
    return (uint8_t)(g_seed >> 16);
}

static void report(const char *name, size_t bytes, unsigned long samples, double dt)
{
    printf("  %-28s %8.1f MB/s  %10.0f samples/s  (%lu samples, %.1f MB)\n", name, (double)bytes / dt / 1e6,
           (double)samples / dt, samples, (double)bytes / 1e6);
}

static size_t fill_omb(void)
{
    size_t o = 0;
    uint32_t i = 0;
    while (o + 200 < BUF_BYTES) {
        om_imu_sample s;
        memset(&s, 0, sizeof s);
        s.t_us = i * 3500u;
        s.has = 7;
        s.gyro_rad_s.x = (om_real)i;
        s.acc_m_s2.z = OM_R(9.81);
        o += om_omb_encode_imu(&s, (uint8_t)i, g_buf + o, 200);
        if (i++ % 20 == 0) {
            size_t k, n = 1 + rnd() % 10u;
            for (k = 0; k < n; k++) g_buf[o++] = rnd();
        }
    }
    return o;
}

static void bench_omb(int passes)
{
    size_t n = fill_omb(), i;
    unsigned long samples = 0;
    int p;
    double t0 = now_s();
    for (p = 0; p < passes; p++) {
        om_omb_dec d;
        if (om_omb_init(&d, NULL) != OM_OK) return;
        for (i = 0; i < n;) {
            size_t c = n - i < 4096 ? n - i : 4096, k;
            while (c) {
                om_port_sample s;
                om_port_attitude a;
                k = om_omb_push(&d, g_buf + i, c);
                i += k;
                c -= k;
                while (om_omb_pop(&d, &s, &a) != OM_OMB_NONE) samples++;
            }
        }
    }
    report("om (binary frames, 47 B)", n * (size_t)passes, samples, now_s() - t0);
}

static size_t fill_wit(void)
{
    size_t o = 0;
    uint32_t i = 0;
    while (o + 100 < BUF_BYTES) {
        uint8_t d[8] = {(uint8_t)i, 0, 0, 8, 0, 0, 0, 0};
        om_wit_encode(0x51, d, g_buf + o);
        om_wit_encode(0x52, d, g_buf + o + 11);
        om_wit_encode(0x54, d, g_buf + o + 22);
        o += 33;
        if (i++ % 20 == 0) {
            size_t k, n = 1 + rnd() % 10u;
            for (k = 0; k < n; k++) g_buf[o++] = rnd();
        }
    }
    return o;
}

static void bench_wit(int passes)
{
    size_t n = fill_wit(), i;
    unsigned long samples = 0;
    int p;
    double t0 = now_s();
    for (p = 0; p < passes; p++) {
        static om_wit_dec d;
        if (om_wit_init(&d, NULL) != OM_OK) return;
        for (i = 0; i < n;) {
            size_t c = n - i < 4096 ? n - i : 4096, k;
            while (c) {
                om_port_sample s;
                k = om_wit_push(&d, g_buf + i, c, 0);
                i += k;
                c -= k;
                while (om_wit_pop(&d, &s)) samples++;
            }
        }
    }
    report("witmotion (11 B packets)", n * (size_t)passes, samples, now_s() - t0);
}

static size_t fill_csv(void)
{
    size_t o = 0;
    uint32_t i = 0;
    while (o + 200 < BUF_BYTES) {
        int m = snprintf((char *)g_buf + o, 200, "%u.%06u,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g\n", i / 285u,
                         (i % 285u) * 3500u, 0.001 * (double)i, -0.02, 0.03, 0.1, -0.2, 9.81, 20.5, -3.25, 40.125);
        o += (size_t)m;
        if (i++ % 20 == 0) o += (size_t)snprintf((char *)g_buf + o, 40, "garbage %u\n", i);
    }
    return o;
}

static void bench_csv(int passes)
{
    size_t n = fill_csv(), i;
    unsigned long samples = 0;
    int p;
    double t0 = now_s();
    for (p = 0; p < passes; p++) {
        static om_csv_dec d;
        if (om_csv_init(&d) != OM_OK) return;
        for (i = 0; i < n;) {
            size_t c = n - i < 4096 ? n - i : 4096, k;
            while (c) {
                om_port_sample s;
                k = om_csv_push(&d, g_buf + i, c);
                i += k;
                c -= k;
                while (om_csv_pop(&d, &s)) samples++;
            }
        }
    }
    report("csv (text lines, ~75 B)", n * (size_t)passes, samples, now_s() - t0);
}

static size_t fill_candump(void)
{
    size_t o = 0;
    uint32_t i = 0;
    char line[80];
    while (o + 200 < BUF_BYTES) {
        int k;
        for (k = 0; k < 3; k++) {
            om_can_frame f;
            size_t m;
            memset(&f, 0, sizeof f);
            f.id = 0x100u + (uint32_t)k;
            f.dlc = 8;
            f.data[0] = (uint8_t)i;
            f.data[6] = (uint8_t)i;
            m = om_candump_format(&f, 1700000000u + i / 285u, (i % 285u) * 3500u, "can0", line, sizeof line);
            memcpy(g_buf + o, line, m);
            o += m;
        }
        i++;
    }
    return o;
}

static void bench_candump(int passes)
{
    size_t n = fill_candump(), i;
    unsigned long samples = 0;
    int p;
    om_real sc[3] = {OM_R(0.001), OM_R(0.01), OM_R(0.1)};
    om_can_map map;
    double t0;
    if (om_can_map_default(&map, 0x100, sc) != OM_OK) return;
    t0 = now_s();
    for (p = 0; p < passes; p++) {
        static om_can_dec d;
        if (om_can_init(&d, &map) != OM_OK) return;
        for (i = 0; i < n;) {
            size_t e = i;
            om_can_frame f;
            uint32_t t;
            const char *why;
            om_port_sample s;
            while (e < n && g_buf[e] != '\n') e++;
            if (om_candump_parse_line((const char *)g_buf + i, e - i, &f, &t, &why) == OM_OK) {
                om_can_push(&d, &f, t, OM_PORT_T_HOST);
                while (om_can_pop(&d, &s)) samples++;
            }
            i = e + 1;
        }
    }
    report("candump lines + CAN decoder", n * (size_t)passes, samples, now_s() - t0);
}

static void bench_gsusb(int passes)
{
    size_t n = 0, i;
    unsigned long samples = 0;
    int p;
    om_real sc[3] = {OM_R(0.001), OM_R(0.01), OM_R(0.1)};
    om_can_map map;
    double t0;
    uint32_t k = 0;
    while (n + OM_GS_FRAME_SIZE <= BUF_BYTES) {
        om_can_frame f;
        memset(&f, 0, sizeof f);
        f.id = 0x100u + k % 3u;
        f.dlc = 8;
        f.data[6] = (uint8_t)(k / 3u);
        n += om_gs_frame_encode(&f, OM_GS_ECHO_RX, 0, g_buf + n, OM_GS_FRAME_SIZE);
        k++;
    }
    if (om_can_map_default(&map, 0x100, sc) != OM_OK) return;
    t0 = now_s();
    for (p = 0; p < passes; p++) {
        static om_can_dec d;
        if (om_can_init(&d, &map) != OM_OK) return;
        for (i = 0; i + OM_GS_FRAME_SIZE <= n; i += OM_GS_FRAME_SIZE) {
            om_can_frame f;
            uint32_t echo;
            om_port_sample s;
            if (om_gs_frame_decode(g_buf + i, OM_GS_FRAME_SIZE, &f, &echo, NULL, NULL) != OM_OK) continue;
            om_can_push(&d, &f, 0, OM_PORT_T_HOST);
            while (om_can_pop(&d, &s)) samples++;
        }
    }
    report("gs_usb frames + CAN decoder", n * (size_t)passes, samples, now_s() - t0);
}

int main(void)
{
    int passes = 5;
    printf("== port decoders: throughput (8 MB streams x %d passes, 4096-byte chunks)\n", passes);
    bench_omb(passes);
    bench_wit(passes);
    bench_csv(passes);
    bench_candump(passes);
    bench_gsusb(passes);
    return 0;
}
