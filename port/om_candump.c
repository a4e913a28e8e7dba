/* om_candump.c - candump log line parser and writer. */
#include "om_candump.h"

static int hexd(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

static om_status bad(const char **why, const char *w)
{
    if (why) *why = w;
    return OM_E_FRAME;
}

om_status om_candump_parse_line(const char *line, size_t len, om_can_frame *f, uint32_t *t_us, const char **why)
{
    size_t i = 0, j;
    uint64_t sec = 0, us = 0;
    unsigned nfrac = 0, nid = 0, nbytes = 0;
    uint32_t id = 0;
    if (why) *why = "";
    if (!line || !f || !t_us) return OM_E_ARG;
    while (len > 0 && (line[len - 1] == '\r' || line[len - 1] == ' ' || line[len - 1] == '\t')) len--;
    while (i < len && (line[i] == ' ' || line[i] == '\t')) i++;
    if (i == len || line[i] == '#') return OM_PARTIAL;
    memset(f, 0, sizeof *f);
    if (line[i] != '(') return bad(why, "expected '(' timestamp");
    for (i++, j = 0; i < len && line[i] >= '0' && line[i] <= '9'; i++, j++) {
        if (j >= 15) return bad(why, "timestamp too long");
        sec = sec * 10u + (uint64_t)(line[i] - '0');
    }
    if (j == 0 || i >= len || line[i] != '.') return bad(why, "timestamp must be SECONDS.FRACTION");
    for (i++; i < len && line[i] >= '0' && line[i] <= '9'; i++, nfrac++) {
        if (nfrac < 6) us = us * 10u + (uint64_t)(line[i] - '0');
    }
    if (nfrac == 0) return bad(why, "timestamp must be SECONDS.FRACTION");
    for (; nfrac < 6; nfrac++) us *= 10u;
    if (i >= len || line[i] != ')') return bad(why, "expected ')' after the timestamp");
    i++;
    *t_us = (uint32_t)((sec * 1000000u + us) & 0xFFFFFFFFu);
    if (i >= len || (line[i] != ' ' && line[i] != '\t')) return bad(why, "expected interface name");
    while (i < len && (line[i] == ' ' || line[i] == '\t')) i++;
    j = i;
    while (i < len && line[i] != ' ' && line[i] != '\t') i++;
    if (i == j) return bad(why, "expected interface name");
    while (i < len && (line[i] == ' ' || line[i] == '\t')) i++;
    for (; i < len && hexd(line[i]) >= 0; i++, nid++) {
        if (nid >= 8) return bad(why, "CAN ID too long");
        id = (id << 4) | (uint32_t)hexd(line[i]);
    }
    if (i >= len || line[i] != '#') return bad(why, "expected ID#DATA");
    if (nid == 3) {
        if (id > 0x7FFu) return bad(why, "11-bit ID above 0x7FF");
    } else if (nid == 8) {
        if (id & 0x20000000u) f->flags |= OM_CAN_F_ERR;
        f->flags |= OM_CAN_F_EXT;
        id &= 0x1FFFFFFFu;
    } else {
        return bad(why, "CAN ID must have 3 or 8 hex digits");
    }
    f->id = id;
    i++;
    if (i < len && line[i] == '#') { /* CAN FD: ##<flags><data> */
        f->flags |= OM_CAN_F_FD;
        i++;
        if (i >= len || hexd(line[i]) < 0) return bad(why, "CAN FD frame without flags digit");
        i++;
    } else if (i < len && (line[i] == 'R' || line[i] == 'r')) {
        f->flags |= OM_CAN_F_RTR;
        i++;
        if (i < len && hexd(line[i]) >= 0) {
            f->dlc = (uint8_t)hexd(line[i]);
            i++;
        }
        if (i != len) return bad(why, "junk after RTR");
        return OM_OK;
    }
    while (i < len) {
        int h, l;
        if (line[i] == '.') {
            i++;
            continue;
        }
        if (i + 1 >= len) return bad(why, "odd number of data hex digits");
        h = hexd(line[i]);
        l = hexd(line[i + 1]);
        if (h < 0 || l < 0) return bad(why, "data must be hex byte pairs");
        if (nbytes < 8) f->data[nbytes] = (uint8_t)(h * 16 + l);
        if (nbytes >= 64) return bad(why, "more than 64 data bytes");
        nbytes++;
        i += 2;
    }
    f->dlc = (uint8_t)nbytes;
    return OM_OK;
}

static size_t put_dec(char *o, uint32_t v, unsigned width)
{
    char t[12];
    size_t n = 0, k;
    do {
        t[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v && n < sizeof t);
    while (n < width && n < sizeof t) t[n++] = '0';
    for (k = 0; k < n; k++) o[k] = t[n - 1 - k];
    return n;
}

size_t om_candump_format(const om_can_frame *f, uint32_t sec, uint32_t usec, const char *iface, char *out,
                         size_t cap)
{
    static const char hx[] = "0123456789ABCDEF";
    size_t o = 0, k, nid;
    uint32_t id;
    if (!f || !iface || !out || cap < 64 || strlen(iface) > 15 || usec > 999999u) return 0;
    out[o++] = '(';
    o += put_dec(out + o, sec, 10);
    out[o++] = '.';
    o += put_dec(out + o, usec, 6);
    out[o++] = ')';
    out[o++] = ' ';
    memcpy(out + o, iface, strlen(iface));
    o += strlen(iface);
    out[o++] = ' ';
    id = f->id;
    nid = 3;
    if (f->flags & (OM_CAN_F_EXT | OM_CAN_F_ERR)) {
        nid = 8;
        id = (id & 0x1FFFFFFFu) | ((f->flags & OM_CAN_F_ERR) ? 0x20000000u : 0u);
    }
    for (k = 0; k < nid; k++) out[o++] = hx[(id >> (4 * (nid - 1 - k))) & 0xFu];
    out[o++] = '#';
    if (f->flags & OM_CAN_F_RTR) {
        out[o++] = 'R';
    } else {
        for (k = 0; k < f->dlc && k < 8; k++) {
            out[o++] = hx[f->data[k] >> 4];
            out[o++] = hx[f->data[k] & 0xFu];
        }
    }
    out[o++] = '\n';
    out[o] = '\0';
    return o;
}
