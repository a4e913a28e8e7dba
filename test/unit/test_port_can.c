/* test_port_can.c - CAN mapping (default and file), decoder grouping and drop counters, candump
 * line parsing and writing. */
#include <string.h>

#include "om_candump.h"
#include "om_test.h"

static const om_real SC[3] = {OM_R(0.001), OM_R(0.01), OM_R(0.1)};

static om_can_frame fr(uint32_t id, int x, int y, int z, int seq, uint8_t dlc)
{
    om_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.dlc = dlc;
    om_port_put_u16le(f.data, (uint16_t)(x & 0xFFFF));
    om_port_put_u16le(f.data + 2, (uint16_t)(y & 0xFFFF));
    om_port_put_u16le(f.data + 4, (uint16_t)(z & 0xFFFF));
    f.data[6] = (uint8_t)seq;
    return f;
}

static void test_can_default_mapping_groups_by_sequence(void)
{
    om_can_map m;
    om_can_dec d;
    om_port_sample s;
    om_can_frame f;
    int i, got = 0;
    OM_CHECK(om_can_map_default(&m, 0x100, SC) == OM_OK);
    OM_CHECK(om_can_init(&d, &m) == OM_OK);
    for (i = 0; i < 10; i++) {
        f = fr(0x101, 0, 0, 981, i, 8); /* acc first, then mag, then gyro: any order works */
        om_can_push(&d, &f, (uint32_t)i * 1000u, OM_PORT_T_HOST);
        OM_CHECK(!om_can_pop(&d, &s));
        f = fr(0x102, 200, 0, -400, i, 7);
        om_can_push(&d, &f, (uint32_t)i * 1000u + 10u, OM_PORT_T_HOST);
        OM_CHECK(!om_can_pop(&d, &s));
        f = fr(0x100, -5, i, 32767, i, 8);
        om_can_push(&d, &f, (uint32_t)i * 1000u + 20u, OM_PORT_T_HOST);
        if (om_can_pop(&d, &s)) { /* complete group: emitted at once */
            got++;
            OM_CHECK(s.has == 7 && s.raw == 7);
            OM_CHECK(s.counts[OM_PORT_GYRO][0] == -5 && s.counts[OM_PORT_GYRO][1] == i);
            OM_CHECK(s.counts[OM_PORT_GYRO][2] == 32767 && s.counts[OM_PORT_MAG][2] == -400);
            OM_CHECK(s.scale[OM_PORT_ACC] == SC[1] && s.t_us == (uint32_t)i * 1000u && s.seq == (uint8_t)i);
        }
    }
    OM_CHECK(got == 10 && d.st.frames == 30 && d.st.samples == 10 && d.st.seq_gaps == 0);
}

static void test_can_multirate_group_closes_on_next_sequence(void)
{
    om_can_map m;
    om_can_dec d;
    om_port_sample s;
    om_can_frame f;
    OM_CHECK(om_can_map_default(&m, 0x100, SC) == OM_OK);
    OM_CHECK(om_can_init(&d, &m) == OM_OK);
    f = fr(0x100, 1, 2, 3, 5, 8); /* gyro only in cycle 5 (mag comes at a lower rate) */
    om_can_push(&d, &f, 100, OM_PORT_T_HOST);
    f = fr(0x101, 0, 0, 981, 5, 8);
    om_can_push(&d, &f, 110, OM_PORT_T_HOST);
    OM_CHECK(!om_can_pop(&d, &s));
    f = fr(0x100, 4, 5, 6, 7, 8); /* cycle 7: closes 5 (gyro+acc) and shows a gap (6 lost) */
    om_can_push(&d, &f, 200, OM_PORT_T_HOST);
    OM_CHECK(om_can_pop(&d, &s) && s.has == 3 && s.counts[0][0] == 1 && s.t_us == 100);
    OM_CHECK(!om_can_pop(&d, &s));
    om_can_flush(&d);
    OM_CHECK(om_can_pop(&d, &s) && s.has == 1 && s.counts[0][0] == 4);
    OM_CHECK(d.st.seq_gaps == 1);
}

static void test_can_drops_and_counts_bad_frames(void)
{
    om_can_map m;
    om_can_dec d;
    om_port_sample s;
    om_can_frame f;
    OM_CHECK(om_can_map_default(&m, 0x100, SC) == OM_OK);
    OM_CHECK(om_can_init(&d, &m) == OM_OK);
    f = fr(0x100, 1, 2, 3, 0, 9); /* DLC above 8 */
    om_can_push(&d, &f, 0, 0);
    f = fr(0x100, 1, 2, 3, 0, 6); /* short: the counter is at byte 6 */
    om_can_push(&d, &f, 0, 0);
    f = fr(0x100, 1, 2, 3, 0, 8);
    f.flags = OM_CAN_F_RTR;
    om_can_push(&d, &f, 0, 0);
    f.flags = OM_CAN_F_ERR;
    om_can_push(&d, &f, 0, 0);
    f.flags = OM_CAN_F_EXT; /* extended 0x100 is another frame */
    om_can_push(&d, &f, 0, 0);
    f = fr(0x200, 1, 2, 3, 0, 8); /* not mapped */
    om_can_push(&d, &f, 0, 0);
    f = fr(0x100, 1, 2, 3, 0, 0xFF);
    om_can_push(&d, &f, 0, 0);
    om_can_flush(&d);
    OM_CHECK(!om_can_pop(&d, &s));
    OM_CHECK(d.st.dropped == 5 && d.st.bad_length == 2 && d.st.unknown == 2 && d.st.frames == 0);
}

static om_status map_text(om_can_map *m, const char *text, int *bad_line, const char **why)
{
    int ln = 0;
    om_can_map_clear(m);
    *bad_line = 0;
    while (*text) {
        const char *e = strchr(text, '\n');
        size_t n = e ? (size_t)(e - text) : strlen(text);
        om_status st;
        ln++;
        st = om_can_map_parse_line(m, text, n, why);
        if (st != OM_OK) {
            *bad_line = ln;
            return st;
        }
        text += n + (e ? 1 : 0);
    }
    return om_can_map_check(m, why);
}

static void test_can_mapping_file_other_device(void)
{
    /* a device with gyro+acc x,y in one frame (big-endian int16), acc z and mag in others,
     * f32 magnetometer in uT, 29-bit IDs, no sequence counter */
    const char *txt = "# example device\n"
                      "0x18FF0001 gyro xyz 0 i16 0.01 be\n"
                      "0x18FF0002 acc xyz 0 i16 0.001 be   # acc\n"
                      "\n"
                      "0x18FF0003 mag x 0 f32 1 le\n"
                      "0x18FF0003 mag y 4 f32 1 le\n"
                      "0x0FFx mag z 0 i8 0.5 le\n";
    om_can_map m;
    int bad;
    const char *why = "";
    om_status st = map_text(&m, txt, &bad, &why);
    /* mag z in a different frame ID: rejected by the check */
    OM_CHECK(st == OM_E_ARG && bad == 0);
    txt = "0x18FF0001 gyro xyz 0 i16 0.01 be\n"
          "0x18FF0002 acc xyz 0 i16 0.001 be\n"
          "0x18FF0003 mag x 0 f32 1 le\n"
          "0x18FF0003 mag y 4 f32 1 le\n"
          "0x18FF0004 mag z 0 f32 1 le\n";
    OM_CHECK(map_text(&m, txt, &bad, &why) == OM_E_ARG);
    txt = "0x18FF0001 gyro xyz 0 i16 0.01 be\n"
          "0x18FF0002 acc xyz 0 i16 0.001 be\n"
          "0x18FF0002 seq - 6 u8 1 le\n";
    OM_CHECK(map_text(&m, txt, &bad, &why) == OM_OK);
    {
        om_can_dec d;
        om_port_sample s;
        om_can_frame f;
        memset(&f, 0, sizeof f);
        OM_CHECK(om_can_init(&d, &m) == OM_OK);
        f.id = 0x18FF0002;
        f.flags = OM_CAN_F_EXT;
        f.dlc = 7;
        f.data[0] = 0x03; /* 0x03E8 = 1000 big-endian */
        f.data[1] = 0xE8;
        f.data[4] = 0xFF; /* -1 */
        f.data[5] = 0xFF;
        f.data[6] = 1;
        om_can_push(&d, &f, 5, 0); /* acc has a counter, gyro has none */
        memset(&f, 0, sizeof f);
        f.id = 0x18FF0001;
        f.flags = OM_CAN_F_EXT;
        f.dlc = 6;
        f.data[1] = 100;
        om_can_push(&d, &f, 9, 0);
        OM_CHECK(om_can_pop(&d, &s) && s.has == OM_HAS_ACC && s.counts[OM_PORT_ACC][0] == 1000 &&
                 s.counts[OM_PORT_ACC][2] == -1);
        OM_CHECK(om_can_pop(&d, &s) && s.has == OM_HAS_GYRO && s.counts[0][0] == 100 && s.t_us == 9);
    }
}

static void test_can_mapping_syntax_errors_are_reported(void)
{
    om_can_map m;
    const char *why = "";
    om_can_map_clear(&m);
    OM_CHECK(om_can_map_parse_line(&m, "0x100 gyro xyz 4 i16 0.1 le", 27, &why) == OM_E_RANGE); /* past byte 7 */
    OM_CHECK(om_can_map_parse_line(&m, "0x100 gyr xyz 0 i16 0.1 le", 26, &why) == OM_E_FRAME && why[0]);
    OM_CHECK(om_can_map_parse_line(&m, "0x100 gyro xyz 0 i16 0 le", 25, &why) == OM_E_FRAME);
    OM_CHECK(om_can_map_parse_line(&m, "0x100 gyro xyz 0 i16 0.1 me", 27, &why) == OM_E_FRAME);
    OM_CHECK(om_can_map_parse_line(&m, "0x100 gyro xyz 0 i16", 20, &why) == OM_E_FRAME);
    OM_CHECK(om_can_map_parse_line(&m, "0x100 gyro xyz 0 i16 0.1 le", 27, &why) == OM_OK);
    OM_CHECK(om_can_map_parse_line(&m, "0x100 gyro x 0 i16 0.1 le", 25, &why) == OM_E_RANGE); /* twice */
    OM_CHECK(om_can_map_check(&m, &why) == OM_OK && m.n == 3);
    om_can_map_clear(&m);
    OM_CHECK(om_can_map_check(&m, &why) == OM_E_ARG); /* no gyro */
}

static void test_candump_lines(void)
{
    om_can_frame f;
    uint32_t t;
    const char *why;
    const char *l = "(1700000000.123456) can0 123#0011223344556677";
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_OK);
    OM_CHECK(f.id == 0x123 && f.dlc == 8 && f.flags == 0 && f.data[0] == 0x00 && f.data[7] == 0x77);
    OM_CHECK(t == (uint32_t)((1700000000ull * 1000000ull + 123456ull) & 0xFFFFFFFFu));
    l = "(1.5) vcan1 18FF0001#DEAD\r";
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_OK);
    OM_CHECK(f.id == 0x18FF0001 && (f.flags & OM_CAN_F_EXT) && f.dlc == 2 && f.data[1] == 0xAD && t == 1500000u);
    l = "(1.000001) can0 20000080#0000000000000000"; /* error frame */
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_OK && (f.flags & OM_CAN_F_ERR));
    l = "(1.0) can0 123#R";
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_OK && (f.flags & OM_CAN_F_RTR));
    l = "(1.0) can0 123##1001122";
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_OK && (f.flags & OM_CAN_F_FD));
    l = "(1.0) can0 123#001122334455667788"; /* 9 bytes: reported as dlc 9, dropped by the decoder */
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_OK && f.dlc == 9);
    l = "(1.0) can0 123#00.11.22";
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_OK && f.dlc == 3 && f.data[2] == 0x22);
    OM_CHECK(om_candump_parse_line("", 0, &f, &t, &why) == OM_PARTIAL);
    l = "(1.0) can0 1234#00";
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_E_FRAME && why[0]);
    l = "(1.0) can0 800#00";
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_E_FRAME);
    l = "(1.0) can0 123#0";
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_E_FRAME);
    l = "1.0 can0 123#00";
    OM_CHECK(om_candump_parse_line(l, strlen(l), &f, &t, &why) == OM_E_FRAME);
}

static void test_candump_format_round_trip(void)
{
    om_can_frame f = fr(0x1AB, -1, 2, 3, 4, 7), g;
    char line[80];
    uint32_t t;
    const char *why;
    size_t n = om_candump_format(&f, 1700000000u, 42u, "can0", line, sizeof line);
    OM_CHECK(n > 0 && strcmp(line, "(1700000000.000042) can0 1AB#FFFF0200030004\n") == 0);
    OM_CHECK(om_candump_parse_line(line, n - 1, &g, &t, &why) == OM_OK);
    OM_CHECK(g.id == f.id && g.dlc == 7 && memcmp(g.data, f.data, 7) == 0);
}

int main(void)
{
    OM_RUN(test_can_default_mapping_groups_by_sequence);
    OM_RUN(test_can_multirate_group_closes_on_next_sequence);
    OM_RUN(test_can_drops_and_counts_bad_frames);
    OM_RUN(test_can_mapping_file_other_device);
    OM_RUN(test_can_mapping_syntax_errors_are_reported);
    OM_RUN(test_candump_lines);
    OM_RUN(test_candump_format_round_trip);
    OM_TEST_END("test_port_can");
}
