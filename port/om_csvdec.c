/* om_csvdec.c - CSV text-line decoder. */
#include "om_csvdec.h"

#include <stdlib.h>

#if OM_REAL_IS_DOUBLE
#define STRTOR strtod
#else
#define STRTOR strtof
#endif

om_status om_csv_init(om_csv_dec *d)
{
    if (!d) return OM_E_ARG;
    memset(d, 0, sizeof *d);
    return OM_OK;
}

void om_csv_reset(om_csv_dec *d)
{
    if (!d) return;
    d->start = d->end = 0;
    d->discarding = 0;
}

const om_port_stats *om_csv_stats(const om_csv_dec *d) { return d ? &d->st : NULL; }

size_t om_csv_push(om_csv_dec *d, const uint8_t *data, size_t n)
{
    if (!d || !data || n == 0) return 0;
    n = om_port_window_push(d->buf, &d->start, &d->end, OM_CSV_BUF, data, n);
    return n;
}

static int is_space(char c) { return c == ' ' || c == '\t'; }
static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

om_status om_csv_parse_time_us(const char *p, size_t n, uint32_t *t_us)
{
    /* mantissa digits m, decimal exponent e: value = m * 10^e seconds; us = m * 10^(e+6) */
    uint64_t m = 0, us;
    int e = 0, neg = 0, digits = 0, sig = 0, ex = 0, exneg = 0, exd = 0;
    size_t i = 0;
    if (!p || !t_us) return OM_E_ARG;
    if (i < n && (p[i] == '+' || p[i] == '-')) neg = p[i++] == '-';
    for (; i < n && p[i] >= '0' && p[i] <= '9'; i++, digits++) {
        if (m == 0 && p[i] == '0') continue; /* leading zeros */
        if (sig >= 18) { e++; continue; }   /* beyond 18 significant digits: truncated */
        m = m * 10u + (uint64_t)(p[i] - '0');
        sig++;
    }
    if (i < n && p[i] == '.') {
        for (i++; i < n && p[i] >= '0' && p[i] <= '9'; i++, digits++) {
            if (m == 0 && p[i] == '0') { e--; continue; }
            if (sig >= 18) continue;
            m = m * 10u + (uint64_t)(p[i] - '0');
            sig++;
            e--;
        }
    }
    if (digits == 0) return OM_E_FRAME;
    if (i < n && (p[i] == 'e' || p[i] == 'E')) {
        i++;
        if (i < n && (p[i] == '+' || p[i] == '-')) exneg = p[i++] == '-';
        for (; i < n && p[i] >= '0' && p[i] <= '9'; i++, exd++)
            if (ex < 1000) ex = ex * 10 + (p[i] - '0');
        if (exd == 0) return OM_E_FRAME;
        e += exneg ? -ex : ex;
    }
    if (i != n) return OM_E_FRAME;
    e += 6;
    if (m == 0) {
        us = 0;
    } else if (e >= 0) {
        us = m;
        for (; e > 0; e--) {
            if (us > UINT64_MAX / 20u) return OM_E_FRAME; /* absurdly large time */
            us *= 10u;
        }
    } else {
        uint64_t q = m, r = 0, div;
        int k;
        if (e < -19) {
            us = 0;
        } else {
            for (div = 1, k = 0; k < -e; k++) div *= 10u;
            q = m / div;
            r = m % div;
            us = q + (r * 2u >= div ? 1u : 0u); /* half away from zero (llround) */
        }
    }
    if (neg) us = (uint64_t)0 - us;
    *t_us = (uint32_t)(us & 0xFFFFFFFFu);
    return OM_OK;
}

/* 1 number, 0 missing (empty / nan), -1 malformed (also inf, as the log reader) */
static int parse_num(const char *p, size_t n, om_real *v)
{
    char tmp[48];
    char *end = NULL;
    om_real x;
    if (n == 0) return 0;
    if (n >= sizeof tmp) return -1;
    if (n == 3 && (p[0] == 'n' || p[0] == 'N') && (p[1] == 'a' || p[1] == 'A') && (p[2] == 'n' || p[2] == 'N'))
        return 0;
    memcpy(tmp, p, n);
    tmp[n] = '\0';
    x = STRTOR(tmp, &end);
    if (end != tmp + n) return -1;
    if (x != x) return 0;
    if (x - x != OM_R(0.0)) return -1;
    *v = x;
    return 1;
}

om_status om_csv_parse_line(const char *line, size_t len, om_port_sample *s)
{
    size_t fs[10], fe[10], nf = 0, i, a, b, k;
    size_t body = len;
    if (!line || !s) return OM_E_ARG;
    /* a UTF-8 byte order mark (a spreadsheet's export starts with one) belongs to the text,
       not to the line: skipped before the header test and the checksum, as `fuse` does */
    if (len >= 3 && (unsigned char)line[0] == 0xEFu && (unsigned char)line[1] == 0xBBu &&
        (unsigned char)line[2] == 0xBFu) {
        line += 3;
        len -= 3;
        body = len;
    }
    while (body > 0 && (line[body - 1] == '\r' || is_space(line[body - 1]))) body--;
    for (a = 0; a < body && is_space(line[a]); a++) {
    }
    if (a == body || line[a] == '#') return OM_PARTIAL;
    /* optional "*HH" checksum: XOR of the characters before '*' */
    if (body >= 3 && line[body - 3] == '*') {
        int h = hexval(line[body - 2]), l = hexval(line[body - 1]);
        unsigned x = 0;
        if (h < 0 || l < 0) return OM_E_FRAME;
        for (i = 0; i < body - 3; i++) x ^= (unsigned char)line[i];
        if (x != (unsigned)(h * 16 + l)) return OM_E_INPUT;
        body -= 3;
    }
    /* split into at most 10 fields (more are ignored) */
    for (i = 0;;) {
        size_t j = i;
        while (j < body && line[j] != ',') j++;
        if (nf < 10) {
            a = i;
            b = j;
            while (a < b && is_space(line[a])) a++;
            while (b > a && is_space(line[b - 1])) b--;
            fs[nf] = a;
            fe[nf] = b;
        }
        nf++;
        if (j >= body) break;
        i = j + 1;
    }
    if (nf >= 1 && fe[0] - fs[0] == 1 && line[fs[0]] == 't') return OM_PARTIAL; /* header */
    if (nf < 7 || nf == 8 || nf == 9) return OM_E_FRAME;
    om_port_sample_clear(s);
    s->tsrc = OM_PORT_T_SENSOR;
    if (om_csv_parse_time_us(line + fs[0], fe[0] - fs[0], &s->t_us) != OM_OK) return OM_E_FRAME;
    for (k = 0; k < 3; k++) {
        om_real v[3];
        int got = 0, r, j;
        size_t f0 = 1 + 3 * k;
        if (f0 + 2 >= (nf < 10 ? nf : 10)) break; /* 6D line: no mag columns */
        for (j = 0; j < 3; j++) {
            r = parse_num(line + fs[f0 + (size_t)j], fe[f0 + (size_t)j] - fs[f0 + (size_t)j], &v[j]);
            if (r < 0) return OM_E_FRAME;
            got += r;
        }
        if (got == 3) om_port_sample_set_si(s, (int)k, v[0], v[1], v[2]);
    }
    return OM_OK;
}

static int line_done(om_csv_dec *d, const char *line, size_t len, size_t consumed, om_port_sample *s)
{
    om_port_sample tmp;
    om_status st = om_csv_parse_line(line, len, s ? s : &tmp);
    if (st == OM_OK) {
        om_port_inc(&d->st.frames, 1);
        om_port_inc(&d->st.samples, 1);
        return 1;
    }
    if (st == OM_PARTIAL) {
        size_t i;
        for (i = 0; i < len && (is_space(line[i]) || line[i] == '\r'); i++) {
        }
        if (i < len) om_port_inc(&d->st.unknown, 1); /* header or comment (blank lines are free) */
        return 0;
    }
    if (st == OM_E_INPUT) om_port_inc(&d->st.crc_errors, 1);
    else om_port_inc(&d->st.bad_payload, 1);
    om_port_inc(&d->st.bytes_skipped, (uint32_t)consumed);
    return 0;
}

int om_csv_pop(om_csv_dec *d, om_port_sample *s)
{
    if (!d) return 0;
    for (;;) {
        const uint8_t *p = d->buf + d->start;
        size_t n = (size_t)(d->end - d->start), i;
        for (i = 0; i < n && p[i] != '\n'; i++) {
        }
        if (i == n) { /* no complete line */
            if (d->discarding && n > 0) {
                om_port_inc(&d->st.bytes_skipped, (uint32_t)n);
                d->start = d->end;
            } else if (n >= OM_CSV_LINE_MAX) {
                om_port_inc(&d->st.bad_length, 1);
                om_port_inc(&d->st.bytes_skipped, (uint32_t)n);
                d->start = d->end;
                d->discarding = 1;
            }
            return 0;
        }
        d->start = (uint16_t)(d->start + i + 1);
        if (d->discarding) {
            om_port_inc(&d->st.bytes_skipped, (uint32_t)(i + 1));
            d->discarding = 0;
            continue;
        }
        if (i >= OM_CSV_LINE_MAX) {
            om_port_inc(&d->st.bad_length, 1);
            om_port_inc(&d->st.bytes_skipped, (uint32_t)(i + 1));
            continue;
        }
        {
            char line[OM_CSV_LINE_MAX];
            memcpy(line, p, i);
            if (line_done(d, line, i, i + 1, s)) return 1;
        }
    }
}

int om_csv_finish(om_csv_dec *d, om_port_sample *s)
{
    size_t n;
    if (!d) return 0;
    if (om_csv_pop(d, s)) return 1;
    n = (size_t)(d->end - d->start);
    if (n == 0 || d->discarding) {
        d->start = d->end;
        d->discarding = 0;
        return 0;
    }
    {
        char line[OM_CSV_LINE_MAX];
        memcpy(line, d->buf + d->start, n); /* n < OM_CSV_LINE_MAX after pop */
        d->start = d->end;
        return line_done(d, line, n, n, s);
    }
}
