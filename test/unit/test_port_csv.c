/* test_port_csv.c - CSV line decoder: exact time, missing readings, checksums, overlong lines,
 * split invariance and counters. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "om_csvdec.h"
#include "om_test.h"

#define MAXS 3000
typedef struct {
    om_port_sample s[MAXS];
    int ns;
    om_port_stats st;
} result;

static void decode(const char *buf, size_t n, long chunk, result *r)
{
    static om_csv_dec d;
    unsigned seed = (unsigned)(chunk <= 0 ? -chunk + 1 : 1);
    size_t i = 0;
    om_port_sample s;
    memset(r, 0, sizeof *r);
    if (om_csv_init(&d) != OM_OK) return;
    while (i < n) {
        size_t c = chunk > 0 ? (size_t)chunk : (size_t)(1 + (seed = seed * 1103515245u + 12345u) / 65536u % 301u);
        if (c > n - i) c = n - i;
        while (c > 0) {
            size_t k = om_csv_push(&d, (const uint8_t *)buf + i, c);
            i += k;
            c -= k;
            while (om_csv_pop(&d, &s))
                if (r->ns < MAXS) r->s[r->ns++] = s;
        }
    }
    if (om_csv_finish(&d, &s) && r->ns < MAXS) r->s[r->ns++] = s;
    r->st = d.st;
}

static void test_csv_time_is_exact_microseconds(void)
{
    uint32_t t;
    OM_CHECK(om_csv_parse_time_us("0.0035", 6, &t) == OM_OK && t == 3500u);
    OM_CHECK(om_csv_parse_time_us("1234.567891", 11, &t) == OM_OK && t == 1234567891u);
    OM_CHECK(om_csv_parse_time_us("12", 2, &t) == OM_OK && t == 12000000u);
    OM_CHECK(om_csv_parse_time_us("1.5e-3", 6, &t) == OM_OK && t == 1500u);
    OM_CHECK(om_csv_parse_time_us("0.0000005", 9, &t) == OM_OK && t == 1u); /* half away from zero */
    OM_CHECK(om_csv_parse_time_us("-0.000001", 9, &t) == OM_OK && t == 0xFFFFFFFFu);
    OM_CHECK(om_csv_parse_time_us("5000", 4, &t) == OM_OK && t == (uint32_t)(5000000000ull & 0xFFFFFFFFu));
    OM_CHECK(om_csv_parse_time_us("1.2.3", 5, &t) == OM_E_FRAME);
    OM_CHECK(om_csv_parse_time_us("", 0, &t) == OM_E_FRAME);
    OM_CHECK(om_csv_parse_time_us("1e", 2, &t) == OM_E_FRAME);
    OM_CHECK(om_csv_parse_time_us("abc", 3, &t) == OM_E_FRAME);
}

static void test_csv_line_fields_and_missing_readings(void)
{
    om_port_sample s;
    const char *l1 = "0.5,0.1,0.2,0.3,1,2,9.81,20,0,-40";
    const char *l2 = "0.5, 0.1 ,0.2,0.3,,,,nan,NaN,nan";
    const char *l3 = "0.5,0.1,0.2,0.3,1,2,9.81"; /* 6D */
    OM_CHECK(om_csv_parse_line(l1, strlen(l1), &s) == OM_OK);
    OM_CHECK(s.has == 7 && s.raw == 0 && s.t_us == 500000u);
    OM_CHECK(s.si[OM_PORT_GYRO][0] == (om_real)strtod("0.1", NULL));
    OM_CHECK(s.si[OM_PORT_MAG][2] == OM_R(-40.0));
    OM_CHECK(om_csv_parse_line(l2, strlen(l2), &s) == OM_OK && s.has == OM_HAS_GYRO);
    OM_CHECK(s.si[OM_PORT_GYRO][0] == (om_real)strtod("0.1", NULL));
    OM_CHECK(om_csv_parse_line(l3, strlen(l3), &s) == OM_OK && s.has == (OM_HAS_GYRO | OM_HAS_ACC));
    OM_CHECK(om_csv_parse_line("t,gx,gy,gz,ax,ay,az", 19, &s) == OM_PARTIAL);
    OM_CHECK(om_csv_parse_line("# comment", 9, &s) == OM_PARTIAL);
    OM_CHECK(om_csv_parse_line("0.5,1,2,3,4,5,6,7", 17, &s) == OM_E_FRAME);        /* 8 fields */
    OM_CHECK(om_csv_parse_line("0.5,1,2,x,4,5,6", 15, &s) == OM_E_FRAME);          /* not a number */
    OM_CHECK(om_csv_parse_line("0.5,1,2,inf,4,5,6", 17, &s) == OM_E_FRAME);        /* as the log reader */
    OM_CHECK(om_csv_parse_line("0.5,1,2,3", 9, &s) == OM_E_FRAME);
}

static void test_csv_checksum_optional_and_checked(void)
{
    om_port_sample s;
    char line[80];
    unsigned x = 0;
    size_t i;
    const char *body = "1.0,0,0,0,0,0,9.8";
    for (i = 0; body[i]; i++) x ^= (unsigned char)body[i];
    snprintf(line, sizeof line, "%s*%02X", body, x);
    OM_CHECK(om_csv_parse_line(line, strlen(line), &s) == OM_OK && s.t_us == 1000000u);
    snprintf(line, sizeof line, "%s*%02X", body, x ^ 1u);
    OM_CHECK(om_csv_parse_line(line, strlen(line), &s) == OM_E_INPUT);
}

static size_t build_stream(char *buf, size_t cap, int n, int *nbad, int *ncrc, int *nlong)
{
    size_t o = 0;
    int i;
    *nbad = *ncrc = *nlong = 0;
    o += (size_t)snprintf(buf + o, cap - o, "t,gx,gy,gz,ax,ay,az,mx,my,mz\r\n");
    for (i = 0; i < n && o + 800 < cap; i++) {
        char body[160];
        unsigned x = 0;
        size_t k;
        int m = snprintf(body, sizeof body, "%d.%06d,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g", i / 200,
                         (i % 200) * 5000, 0.001 * i, -0.5, 0.25, 0.1, 0.2, 9.8, 20.0 + i, 1.0, -40.0);
        if (i % 17 == 3) { /* garbage line */
            o += (size_t)snprintf(buf + o, cap - o, "ERR sensor timeout %d\n", i);
            (*nbad)++;
        }
        if (i % 23 == 5) { /* overlong line, rejected without waiting for its end */
            for (k = 0; k < 300; k++) buf[o++] = 'z';
            buf[o++] = '\n';
            (*nlong)++;
        }
        if (i % 19 == 7) { /* bad checksum */
            for (k = 0; body[k]; k++) x ^= (unsigned char)body[k];
            o += (size_t)snprintf(buf + o, cap - o, "%s*%02X\n", body, (x ^ 0x5Au) & 0xFFu);
            (*ncrc)++;
            x = 0;
        }
        if (i % 5 == 0) {
            for (k = 0; body[k]; k++) x ^= (unsigned char)body[k];
            o += (size_t)snprintf(buf + o, cap - o, "%s*%02X\r\n", body, x);
        } else {
            memcpy(buf + o, body, (size_t)m);
            o += (size_t)m;
            buf[o++] = '\n';
        }
    }
    /* last line without LF: decoded by om_csv_finish */
    o += (size_t)snprintf(buf + o, cap - o, "99.5,1,2,3,4,5,6");
    return o;
}

static void test_csv_split_invariance_and_counters(void)
{
    static char buf[2000 * 200];
    static result r1, r2, r3;
    int nb, nc, nl, i;
    size_t n = build_stream(buf, sizeof buf, 1500, &nb, &nc, &nl);
    decode(buf, n, 1, &r1);
    decode(buf, n, (long)n, &r2);
    decode(buf, n, -9, &r3);
    OM_CHECK(r1.ns == 1501 && r2.ns == 1501 && r3.ns == 1501);
    OM_CHECK(memcmp(&r1.st, &r2.st, sizeof r1.st) == 0 && memcmp(&r1.st, &r3.st, sizeof r1.st) == 0);
    for (i = 0; i < r1.ns && i < r2.ns && i < r3.ns; i++) {
        OM_CHECK(memcmp(&r1.s[i], &r2.s[i], sizeof r1.s[i]) == 0);
        OM_CHECK(memcmp(&r1.s[i], &r3.s[i], sizeof r1.s[i]) == 0);
    }
    OM_CHECK(r1.s[1500].t_us == 99500000u && r1.s[1500].has == 3);
    OM_CHECK(r1.s[7].t_us == 35000u);
    OM_CHECK(r1.st.bad_payload == (uint32_t)nb);
    OM_CHECK(r1.st.crc_errors == (uint32_t)nc);
    OM_CHECK(r1.st.bad_length == (uint32_t)nl);
    OM_CHECK(r1.st.unknown == 1); /* the header */
    OM_CHECK(r1.st.frames == 1501);
}

static void test_csv_line_at_the_length_limit(void)
{
    static char buf[2 * OM_CSV_LINE_MAX + 64];
    result r;
    size_t o = 0, k;
    /* 255 characters + LF is accepted (padded with spaces), 256 is rejected */
    const char *body = "1,0,0,0,0,0,9.8";
    memcpy(buf, body, strlen(body));
    o = strlen(body);
    for (k = o; k < OM_CSV_LINE_MAX - 1; k++) buf[o++] = ' ';
    buf[o++] = '\n';
    memcpy(buf + o, body, strlen(body));
    o += strlen(body);
    for (k = strlen(body); k < OM_CSV_LINE_MAX; k++) buf[o++] = ' ';
    buf[o++] = '\n';
    decode(buf, o, 1, &r);
    OM_CHECK(r.ns == 1 && r.st.bad_length == 1);
    decode(buf, o, (long)o, &r);
    OM_CHECK(r.ns == 1 && r.st.bad_length == 1);
}

/* a spreadsheet's export starts with a UTF-8 byte order mark: the header behind it is still a
   header (not a malformed line), and a data line behind one still decodes, checksum included */
static void test_csv_byte_order_mark(void)
{
    static const char text[] = "\xEF\xBB\xBFt,gx,gy,gz,ax,ay,az\n1,0,0,0,0,0,9.8\n";
    static const char data[] = "\xEF\xBB\xBF" "2,0,0,0,0,0,9.8*";
    char line[64];
    unsigned x = 0;
    size_t i;
    om_port_sample s;
    result r;
    decode(text, sizeof text - 1, 1, &r);
    OM_CHECK(r.ns == 1 && r.st.unknown == 1 && r.st.bad_payload == 0 && r.st.bytes_skipped == 0);
    OM_CHECK(r.ns == 1 && r.s[0].t_us == 1000000u);
    for (i = 3; i + 1 < sizeof data - 1; i++) x ^= (unsigned char)data[i];
    (void)snprintf(line, sizeof line, "%s%02X", data, x);
    OM_CHECK(om_csv_parse_line(line, strlen(line), &s) == OM_OK && s.t_us == 2000000u);
}

int main(void)
{
    OM_RUN(test_csv_time_is_exact_microseconds);
    OM_RUN(test_csv_line_fields_and_missing_readings);
    OM_RUN(test_csv_checksum_optional_and_checked);
    OM_RUN(test_csv_split_invariance_and_counters);
    OM_RUN(test_csv_line_at_the_length_limit);
    OM_RUN(test_csv_byte_order_mark);
    OM_TEST_END("test_port_csv");
}
