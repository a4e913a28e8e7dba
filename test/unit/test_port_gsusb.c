/* test_port_gsusb.c - gs_usb protocol logic on byte-exact device replies and frames: setup requests, BT_CONST and
 * DEVICE_CONFIG replies of a candleLight, bit timing, gs_host_frame decode/encode. */
#include <string.h>

#include "om_gsusb.h"
#include "om_test.h"

/* BT_CONST reply bytes as a candleLight (STM32F072, 48 MHz CAN clock) sends them, laid out from
 * the candleLight_fw source values (no hardware here to capture from): feature LISTEN_ONLY |
 * LOOP_BACK | TRIPLE_SAMPLE | ONE_SHOT | HW_TIMESTAMP (0x1F), fclk 48000000, tseg1 1..16,
 * tseg2 1..8, sjw 4, brp 1..1024 step 1 */
static const uint8_t BT_CONST_REPLY[40] = {0x1F, 0, 0, 0, 0x00, 0x6C, 0xDC, 0x02, 1, 0, 0, 0, 16, 0, 0, 0,
                                           1,    0, 0, 0, 8,    0,    0,    0,    4, 0, 0, 0, 1,  0, 0, 0,
                                           0x00, 4, 0, 0, 1,    0,    0,    0};
static const uint8_t DEVCONF_REPLY[12] = {0, 0, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0};

static void test_gs_setup_requests_match_linux_driver(void)
{
    om_gs_ctrl c;
    om_gs_bittiming bt = {1, 4, 1, 1, 6};
    om_gs_req_host_format(&c, 0);
    OM_CHECK(c.bm_request_type == 0x41 && c.b_request == 0 && c.w_value == 1 && c.w_index == 0 && c.w_length == 4);
    OM_CHECK(c.data[0] == 0xEF && c.data[1] == 0xBE && c.data[2] == 0 && c.data[3] == 0);
    om_gs_req_device_config(&c, 0);
    OM_CHECK(c.bm_request_type == 0xC1 && c.b_request == 5 && c.w_length == 12);
    om_gs_req_bt_const(&c, 0);
    OM_CHECK(c.bm_request_type == 0xC1 && c.b_request == 4 && c.w_value == 0 && c.w_length == 40);
    om_gs_req_bittiming(&c, 0, &bt);
    OM_CHECK(c.bm_request_type == 0x41 && c.b_request == 1 && c.w_length == 20);
    OM_CHECK(c.data[0] == 1 && c.data[4] == 4 && c.data[8] == 1 && c.data[12] == 1 && c.data[16] == 6);
    om_gs_req_mode(&c, 0, OM_GS_MODE_START, OM_GS_MODE_HW_TIMESTAMP);
    OM_CHECK(c.bm_request_type == 0x41 && c.b_request == 2 && c.w_length == 8 && c.data[0] == 1 && c.data[4] == 0x10);
}

static void test_gs_parse_replies(void)
{
    om_gs_bt_const b;
    om_gs_device_config d;
    OM_CHECK(om_gs_parse_bt_const(BT_CONST_REPLY, sizeof BT_CONST_REPLY, &b) == OM_OK);
    OM_CHECK(b.fclk_can == 48000000u && b.tseg1_max == 16 && b.tseg2_max == 8 && b.brp_max == 1024 && b.sjw_max == 4);
    OM_CHECK(om_gs_parse_bt_const(BT_CONST_REPLY, 39, &b) == OM_E_FRAME);
    OM_CHECK(om_gs_parse_device_config(DEVCONF_REPLY, 12, &d) == OM_OK && d.icount == 0 && d.sw_version == 2);
    OM_CHECK(om_gs_parse_device_config(DEVCONF_REPLY, 11, &d) == OM_E_FRAME);
}

static void test_gs_bittiming_exact_rates(void)
{
    om_gs_bt_const b;
    om_gs_bittiming t;
    static const uint32_t rates[] = {10000, 20000, 50000, 100000, 125000, 250000, 500000, 800000, 1000000};
    size_t i;
    OM_CHECK(om_gs_parse_bt_const(BT_CONST_REPLY, sizeof BT_CONST_REPLY, &b) == OM_OK);
    for (i = 0; i < sizeof rates / sizeof rates[0]; i++) {
        uint32_t nq, sp_permille;
        OM_CHECK(om_gs_bittiming_calc(&b, rates[i], &t) == OM_OK);
        nq = 1 + t.prop_seg + t.phase_seg1 + t.phase_seg2;
        /* the bit rate is exact: fclk = brp * nq * rate */
        OM_CHECK((uint64_t)t.brp * nq * rates[i] == b.fclk_can);
        OM_CHECK(t.prop_seg + t.phase_seg1 >= b.tseg1_min && t.prop_seg + t.phase_seg1 <= b.tseg1_max);
        OM_CHECK(t.phase_seg2 >= b.tseg2_min && t.phase_seg2 <= b.tseg2_max && t.sjw <= b.sjw_max);
        /* sample point within one quantum of 87.5 % */
        sp_permille = 1000u * (1 + t.prop_seg + t.phase_seg1) / nq;
        OM_CHECK_LE(sp_permille > 875 ? sp_permille - 875 : 875 - sp_permille, 1000u / nq + 1);
    }
    OM_CHECK(om_gs_bittiming_calc(&b, 0, &t) == OM_E_ARG);
    OM_CHECK(om_gs_bittiming_calc(&b, 47, &t) == OM_E_RANGE || om_gs_bittiming_calc(&b, 47, &t) == OM_OK);
    OM_CHECK(om_gs_bittiming_calc(&b, 7000001, &t) == OM_E_RANGE);
}

static void test_gs_frame_decode_device_layout(void)
{
    /* RX frame in the layout of the bulk IN endpoint with hardware timestamps enabled:
     * echo 0xFFFFFFFF, id 0x101, dlc 8, channel 0, data 00 00 D5 03 00 00 07 00, ts 0x00012345 */
    static const uint8_t rx[24] = {0xFF, 0xFF, 0xFF, 0xFF, 0x01, 0x01, 0, 0, 8, 0, 0, 0,
                                   0x00, 0x00, 0xD5, 0x03, 0x00, 0x00, 0x07, 0x00, 0x45, 0x23, 0x01, 0x00};
    static const uint8_t ext_rtr[20] = {0xFF, 0xFF, 0xFF, 0xFF, 0x01, 0x00, 0xFF, 0xD8, 0, 0, 0, 0,
                                        0,    0,    0,    0,    0,    0,    0,    0};
    om_can_frame f;
    uint32_t echo, ts;
    int has_ts;
    OM_CHECK(om_gs_frame_decode(rx, sizeof rx, &f, &echo, &ts, &has_ts) == OM_OK);
    OM_CHECK(echo == OM_GS_ECHO_RX && f.id == 0x101 && f.dlc == 8 && f.flags == 0 && f.data[2] == 0xD5);
    OM_CHECK(has_ts == 1 && ts == 0x12345u);
    OM_CHECK(om_gs_frame_decode(rx, 20, &f, &echo, &ts, &has_ts) == OM_OK && has_ts == 0);
    OM_CHECK(om_gs_frame_decode(rx, 19, &f, &echo, &ts, &has_ts) == OM_E_FRAME);
    /* can_id 0xD8FF0001: EFF | RTR | id 0x18FF0001 */
    OM_CHECK(om_gs_frame_decode(ext_rtr, sizeof ext_rtr, &f, &echo, &ts, &has_ts) == OM_OK);
    OM_CHECK(f.id == 0x18FF0001u && (f.flags & OM_CAN_F_EXT) && (f.flags & OM_CAN_F_RTR));
}

static void test_gs_frame_encode_round_trip(void)
{
    om_can_frame f, g;
    uint8_t b[24];
    uint32_t echo;
    memset(&f, 0, sizeof f);
    f.id = 0x1ABCDEF;
    f.flags = OM_CAN_F_EXT;
    f.dlc = 3;
    f.data[0] = 9;
    OM_CHECK(om_gs_frame_encode(&f, 5, 0, b, sizeof b) == 20);
    OM_CHECK(b[7] == 0x81 && b[4] == 0xEF); /* EFF bit set, LE id */
    OM_CHECK(om_gs_frame_decode(b, 20, &g, &echo, NULL, NULL) == OM_OK);
    OM_CHECK(echo == 5 && g.id == f.id && g.flags == f.flags && g.dlc == 3 && g.data[0] == 9);
    f.dlc = 9;
    OM_CHECK(om_gs_frame_encode(&f, 5, 0, b, sizeof b) == 0);
}

/* found by fuzz_gsusb: a hostile BT_CONST (prescaler step that wraps, segment limits that
 * overflow) must be refused, not divide by zero */
static void test_gs_bittiming_rejects_insane_limits(void)
{
    om_gs_bt_const b;
    om_gs_bittiming t;
    OM_CHECK(om_gs_parse_bt_const(BT_CONST_REPLY, sizeof BT_CONST_REPLY, &b) == OM_OK);
    b.brp_inc = 0xFFFFFFFFu;
    b.brp_max = 0xFFFFFFFFu;
    /* only brp 1 is visited (96 quanta at 500 kbit/s: more than the 25 allowed) */
    OM_CHECK(om_gs_bittiming_calc(&b, 500000, &t) == OM_E_RANGE);
    OM_CHECK(om_gs_parse_bt_const(BT_CONST_REPLY, sizeof BT_CONST_REPLY, &b) == OM_OK);
    b.tseg1_min = 0xFFFFFFFFu;
    OM_CHECK(om_gs_bittiming_calc(&b, 500000, &t) == OM_E_ARG);
    OM_CHECK(om_gs_parse_bt_const(BT_CONST_REPLY, sizeof BT_CONST_REPLY, &b) == OM_OK);
    b.tseg1_min = 0;
    b.tseg2_min = 0;
    b.fclk_can = 3000000;
    OM_CHECK(om_gs_bittiming_calc(&b, 1000000, &t) == OM_E_RANGE); /* 3 quanta per bit: too few */
}

int main(void)
{
    OM_RUN(test_gs_setup_requests_match_linux_driver);
    OM_RUN(test_gs_parse_replies);
    OM_RUN(test_gs_bittiming_exact_rates);
    OM_RUN(test_gs_frame_decode_device_layout);
    OM_RUN(test_gs_frame_encode_round_trip);
    OM_RUN(test_gs_bittiming_rejects_insane_limits);
    OM_TEST_END("test_port_gsusb");
}
