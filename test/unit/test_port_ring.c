/* test_port_ring.c - SPSC byte ring (port/mcu/om_ring.c) and the example firmware loop
 * (port/mcu/om_fw_example.c) run on the host with the two integrator functions stubbed. */
#include <string.h>

#include "mcu/om_fw_example.c"
#include "mcu/om_ring.c"
#include "openmotion/om_math.h"
#include "om_test.h"

/* ---- integrator stubs: capture transmitted bytes ---- */
static uint8_t s_tx[65536];
static size_t s_ntx;
void om_fw_uart_send(const uint8_t *p, size_t n)
{
    if (n > sizeof s_tx - s_ntx) n = sizeof s_tx - s_ntx;
    memcpy(s_tx + s_ntx, p, n);
    s_ntx += n;
}
uint32_t om_fw_time_us(void) { return 0; }

static void test_ring_fifo_order_wrap_and_overflow_count(void)
{
    uint8_t mem[16], out[32];
    om_ring r;
    uint32_t i, total = 0;
    OM_CHECK(om_ring_init(&r, mem, 12) == OM_E_ARG); /* not a power of two */
    OM_CHECK(om_ring_init(&r, mem, 16) == OM_OK);
    for (i = 0; i < 1000; i++) { /* wrap many times, interleaved */
        uint8_t b[5] = {(uint8_t)i, (uint8_t)(i + 1), (uint8_t)(i + 2), (uint8_t)(i + 3), (uint8_t)(i + 4)};
        size_t n, k;
        OM_CHECK(om_ring_write(&r, b, 5) == 5);
        n = om_ring_read(&r, out, 5);
        OM_CHECK(n == 5);
        for (k = 0; k < n; k++) OM_CHECK(out[k] == (uint8_t)(i + k));
        total += (uint32_t)n;
    }
    OM_CHECK(total == 5000 && om_ring_count(&r) == 0);
    OM_CHECK(om_ring_write(&r, mem, 16) == 16);
    OM_CHECK(om_ring_put(&r, 1) == 0 && om_ring_overflows(&r) == 1);
    OM_CHECK(om_ring_write(&r, out, 4) == 0 && om_ring_overflows(&r) == 5);
    OM_CHECK(om_ring_count(&r) == 16 && om_ring_read(&r, out, 32) == 16);
}

static void test_ring_counters_survive_uint32_wrap(void)
{
    uint8_t mem[8], out[8];
    om_ring r;
    OM_CHECK(om_ring_init(&r, mem, 8) == OM_OK);
    r.head = r.tail = 0xFFFFFFFEu; /* as after 4 GiB of traffic */
    OM_CHECK(om_ring_write(&r, (const uint8_t *)"abcdefgh", 8) == 8);
    OM_CHECK(om_ring_count(&r) == 8 && om_ring_put(&r, 'x') == 0);
    OM_CHECK(om_ring_read(&r, out, 8) == 8 && memcmp(out, "abcdefgh", 8) == 0);
}

static void test_fw_loop_turns_sample_frames_into_attitude_frames(void)
{
    om_omb_dec host;
    om_port_sample ps;
    om_port_attitude a;
    int i, n_att = 0, ev;
    unsigned filtered = 0;
    s_ntx = 0;
    OM_CHECK(om_fw_init() == OM_OK);
    for (i = 0; i < 200; i++) {
        om_imu_sample s;
        uint8_t f[OM_OMB_MAX_FRAME];
        size_t n, k;
        memset(&s, 0, sizeof s);
        s.t_us = 1000u + (uint32_t)i * 5000u;
        s.has = OM_HAS_GYRO | OM_HAS_ACC | OM_HAS_MAG;
        s.gyro_rad_s = om_v3(OM_R(0.0), OM_R(0.0), OM_R(0.0));
        s.acc_m_s2 = om_v3(OM_R(0.0), OM_R(0.0), OM_R(-9.81)); /* NED at rest, level */
        s.mag_ut = om_v3(OM_R(20.0), OM_R(0.0), OM_R(40.0));
        n = om_omb_encode_imu(&s, (uint8_t)i, f, sizeof f);
        for (k = 0; k < n; k++) om_fw_uart_rx_isr(f[k]); /* as the UART interrupt would */
        if (i % 3 == 0) om_fw_uart_rx_isr(0x00);      /* line noise */
        if (i % 4 == 0) filtered += om_fw_poll();      /* main loop runs less often than the ISR */
    }
    filtered += om_fw_poll();
    OM_CHECK(filtered == 200);
    OM_CHECK(om_ring_overflows(&s_rx) == 0);
    /* the host decodes what the firmware sent: one attitude per sample, level and north */
    OM_CHECK(om_omb_init(&host, NULL) == OM_OK);
    {
        size_t used = 0;
        while (used < s_ntx) {
            used += om_omb_push(&host, s_tx + used, s_ntx - used);
            while ((ev = om_omb_pop(&host, &ps, &a)) != OM_OMB_NONE)
                if (ev == OM_OMB_ATTITUDE) {
                    n_att++;
                    /* level, heading north: identity in NED (few-degree tolerance: any filter) */
                    OM_CHECK_LE(om_quat_angle(a.q, om_quat_identity()), 0.05);
                }
        }
    }
    OM_CHECK(n_att == 200 && host.st.crc_errors == 0 && host.st.bytes_skipped == 0);
}

int main(void)
{
    OM_RUN(test_ring_fifo_order_wrap_and_overflow_count);
    OM_RUN(test_ring_counters_survive_uint32_wrap);
    OM_RUN(test_fw_loop_turns_sample_frames_into_attitude_frames);
    OM_TEST_END("test_port_ring");
}
