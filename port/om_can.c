/* om_can.c - CAN signal mapping, mapping-file parser and sample decoder. */
#include "om_can.h"

#include <stdlib.h>

#if OM_REAL_IS_DOUBLE
#define STRTOR strtod
#else
#define STRTOR strtof
#endif

static unsigned type_size(uint8_t t)
{
    switch (t) {
    case OM_CAN_I8:
    case OM_CAN_U8: return 1;
    case OM_CAN_I16:
    case OM_CAN_U16: return 2;
    default: return 4;
    }
}

void om_can_map_clear(om_can_map *m)
{
    if (m) memset(m, 0, sizeof *m);
}

static int finite_nonzero(om_real s) { return s == s && s - s == OM_R(0.0) && s != OM_R(0.0); }

static om_status add(om_can_map *m, uint32_t id, uint8_t ext, uint8_t sensor, uint8_t axis, uint8_t off,
                     uint8_t type, uint8_t be, om_real scale, const char **why)
{
    unsigned i;
    for (i = 0; i < m->n; i++) {
        const om_can_field *f = &m->f[i];
        if (f->id == id && f->ext == ext && f->sensor == sensor && (sensor == OM_CAN_SEQ || f->axis == axis)) {
            if (why) *why = "value mapped twice";
            return OM_E_RANGE;
        }
    }
    if (m->n >= OM_CAN_MAP_MAX) {
        if (why) *why = "too many mapped values";
        return OM_E_RANGE;
    }
    m->f[m->n].id = id;
    m->f[m->n].ext = ext;
    m->f[m->n].sensor = sensor;
    m->f[m->n].axis = axis;
    m->f[m->n].offset = off;
    m->f[m->n].type = type;
    m->f[m->n].big_endian = be;
    m->f[m->n].scale = scale;
    m->n++;
    return OM_OK;
}

om_status om_can_map_default(om_can_map *m, uint32_t base_id, const om_real scale[OM_PORT_NSENS])
{
    uint8_t k, a, ext;
    if (!m || !scale || base_id > 0x1FFFFFFDu) return OM_E_ARG;
    for (k = 0; k < 3; k++)
        if (!finite_nonzero(scale[k])) return OM_E_ARG;
    ext = (uint8_t)(base_id + 2u > 0x7FFu);
    om_can_map_clear(m);
    for (k = 0; k < 3; k++) {
        for (a = 0; a < 3; a++)
            if (add(m, base_id + k, ext, k, a, (uint8_t)(2 * a), OM_CAN_I16, 0, scale[k], NULL) != OM_OK)
                return OM_E_ARG;
        if (add(m, base_id + k, ext, OM_CAN_SEQ, 0, 6, OM_CAN_U8, 0, OM_R(1.0), NULL) != OM_OK) return OM_E_ARG;
    }
    return OM_OK;
}

/* ---- mapping-file parser ------------------------------------------------ */
static int tok_eq(const char *t, size_t n, const char *s)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (s[i] == '\0' || t[i] != s[i]) return 0;
    return s[n] == '\0';
}

static int parse_uint(const char *t, size_t n, uint32_t *v, int *ext)
{
    uint64_t x = 0;
    size_t i = 0;
    int base = 10, nd = 0;
    *ext = 0;
    if (n > 0 && (t[n - 1] == 'x' || t[n - 1] == 'X') && n > 2) { /* "0x123x": extended */
        *ext = 1;
        n--;
    }
    if (n > 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X')) {
        base = 16;
        i = 2;
    }
    for (; i < n; i++, nd++) {
        int d;
        char c = t[i];
        if (c >= '0' && c <= '9') d = c - '0';
        else if (base == 16 && c >= 'a' && c <= 'f') d = c - 'a' + 10;
        else if (base == 16 && c >= 'A' && c <= 'F') d = c - 'A' + 10;
        else return 0;
        x = x * (uint64_t)base + (uint64_t)d;
        if (x > 0xFFFFFFFFu) return 0;
    }
    if (nd == 0) return 0;
    *v = (uint32_t)x;
    return 1;
}

om_status om_can_map_parse_line(om_can_map *m, const char *line, size_t len, const char **why)
{
    const char *tok[8];
    size_t tl[8], nt = 0, i = 0;
    uint32_t id, off;
    int ext;
    uint8_t sensor, axis0, naxes, type, be;
    om_real scale;
    if (!m || !line) return OM_E_ARG;
    if (why) *why = "";
    while (i < len) {
        size_t j;
        while (i < len && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) i++;
        if (i >= len || line[i] == '#') break;
        for (j = i; j < len && line[j] != ' ' && line[j] != '\t' && line[j] != '\r' && line[j] != '#'; j++) {
        }
        if (nt >= 7) {
            if (why) *why = "too many fields (want: ID SENSOR AXES OFFSET TYPE SCALE ENDIAN)";
            return OM_E_FRAME;
        }
        tok[nt] = line + i;
        tl[nt] = j - i;
        nt++;
        i = j;
    }
    if (nt == 0) return OM_OK;
    if (nt != 7) {
        if (why) *why = "expected 7 fields: ID SENSOR AXES OFFSET TYPE SCALE ENDIAN";
        return OM_E_FRAME;
    }
    if (!parse_uint(tok[0], tl[0], &id, &ext) || id > 0x1FFFFFFFu) {
        if (why) *why = "bad CAN ID (hex 0x... or decimal, <= 0x1FFFFFFF)";
        return OM_E_FRAME;
    }
    if (id > 0x7FFu) ext = 1;
    if (tok_eq(tok[1], tl[1], "gyro")) sensor = OM_PORT_GYRO;
    else if (tok_eq(tok[1], tl[1], "acc")) sensor = OM_PORT_ACC;
    else if (tok_eq(tok[1], tl[1], "mag")) sensor = OM_PORT_MAG;
    else if (tok_eq(tok[1], tl[1], "seq")) sensor = OM_CAN_SEQ;
    else {
        if (why) *why = "sensor must be gyro, acc, mag or seq";
        return OM_E_FRAME;
    }
    naxes = 1;
    if (tok_eq(tok[2], tl[2], "x")) axis0 = 0;
    else if (tok_eq(tok[2], tl[2], "y")) axis0 = 1;
    else if (tok_eq(tok[2], tl[2], "z")) axis0 = 2;
    else if (tok_eq(tok[2], tl[2], "xyz")) {
        axis0 = 0;
        naxes = 3;
    } else if (sensor == OM_CAN_SEQ && tok_eq(tok[2], tl[2], "-")) axis0 = 0;
    else {
        if (why) *why = "axes must be x, y, z or xyz (seq: -)";
        return OM_E_FRAME;
    }
    if (sensor == OM_CAN_SEQ) naxes = 1;
    if (!parse_uint(tok[3], tl[3], &off, &ext) || off > 7u) {
        if (why) *why = "offset must be a byte index 0..7";
        return OM_E_FRAME;
    }
    if (id > 0x7FFu || (tl[0] > 2 && (tok[0][tl[0] - 1] == 'x' || tok[0][tl[0] - 1] == 'X'))) ext = 1;
    else ext = 0;
    if (tok_eq(tok[4], tl[4], "i8")) type = OM_CAN_I8;
    else if (tok_eq(tok[4], tl[4], "u8")) type = OM_CAN_U8;
    else if (tok_eq(tok[4], tl[4], "i16")) type = OM_CAN_I16;
    else if (tok_eq(tok[4], tl[4], "u16")) type = OM_CAN_U16;
    else if (tok_eq(tok[4], tl[4], "i32")) type = OM_CAN_I32;
    else if (tok_eq(tok[4], tl[4], "f32")) type = OM_CAN_F32;
    else {
        if (why) *why = "type must be i8, u8, i16, u16, i32 or f32";
        return OM_E_FRAME;
    }
    if (sensor == OM_CAN_SEQ && type != OM_CAN_U8 && type != OM_CAN_U16) {
        if (why) *why = "a sequence counter is u8 or u16";
        return OM_E_FRAME;
    }
    {
        char tmp[48];
        char *end = NULL;
        if (tl[5] == 0 || tl[5] >= sizeof tmp) {
            if (why) *why = "bad scale";
            return OM_E_FRAME;
        }
        memcpy(tmp, tok[5], tl[5]);
        tmp[tl[5]] = '\0';
        scale = STRTOR(tmp, &end);
        if (end != tmp + tl[5] || !finite_nonzero(scale)) {
            if (why) *why = "scale must be a finite non-zero number (SI units per count)";
            return OM_E_FRAME;
        }
    }
    if (tok_eq(tok[6], tl[6], "le")) be = 0;
    else if (tok_eq(tok[6], tl[6], "be")) be = 1;
    else {
        if (why) *why = "endianness must be le or be";
        return OM_E_FRAME;
    }
    if (off + type_size(type) * naxes > 8u) {
        if (why) *why = "value extends past byte 7";
        return OM_E_RANGE;
    }
    for (i = 0; i < naxes; i++) {
        om_status st = add(m, id, (uint8_t)ext, sensor, (uint8_t)(axis0 + i), (uint8_t)(off + type_size(type) * i),
                           type, be, scale, why);
        if (st != OM_OK) return st;
    }
    return OM_OK;
}

om_status om_can_map_check(const om_can_map *m, const char **why)
{
    unsigned k, a, i, j;
    if (why) *why = "";
    if (!m) return OM_E_ARG;
    for (k = 0; k < 3; k++) {
        int have[3] = {0, 0, 0}, any = 0;
        uint32_t id = 0;
        uint8_t ext = 0;
        for (i = 0; i < m->n; i++) {
            const om_can_field *f = &m->f[i];
            if (f->sensor != k) continue;
            if (!any) {
                id = f->id;
                ext = f->ext;
                any = 1;
            } else if (f->id != id || f->ext != ext) {
                if (why) *why = "a sensor's three axes must be in one frame ID";
                return OM_E_ARG;
            }
            have[f->axis] = 1;
        }
        if (!any && k == OM_PORT_GYRO) {
            if (why) *why = "the mapping has no gyro";
            return OM_E_ARG;
        }
        for (a = 0; a < 3 && any; a++) {
            if (!have[a]) {
                if (why) *why = "a mapped sensor needs x, y and z";
                return OM_E_ARG;
            }
        }
    }
    for (i = 0; i < m->n; i++) {
        const om_can_field *f = &m->f[i];
        if (f->offset + type_size(f->type) > 8u || f->axis > 2u || f->sensor > OM_CAN_SEQ || f->type > OM_CAN_F32) {
            if (why) *why = "field out of range";
            return OM_E_ARG;
        }
        if (f->sensor == OM_CAN_SEQ) {
            for (j = i + 1; j < m->n; j++) {
                if (m->f[j].sensor == OM_CAN_SEQ && m->f[j].id == f->id && m->f[j].ext == f->ext) {
                    if (why) *why = "two sequence counters in one frame";
                    return OM_E_ARG;
                }
            }
        }
    }
    return OM_OK;
}

/* ---- decoder ------------------------------------------------------------ */
const om_port_stats *om_can_stats(const om_can_dec *d) { return d ? &d->st : NULL; }

om_status om_can_init(om_can_dec *d, const om_can_map *m)
{
    unsigned i;
    if (!d || !m) return OM_E_ARG;
    if (om_can_map_check(m, NULL) != OM_OK) return OM_E_ARG;
    memset(d, 0, sizeof *d);
    d->map = *m;
    for (i = 0; i < m->n; i++)
        if (m->f[i].sensor < 3) d->mapped = (uint8_t)(d->mapped | (1u << m->f[i].sensor));
    return OM_OK;
}

static uint32_t get_bits(const uint8_t *p, unsigned size, int be)
{
    uint32_t v = 0;
    unsigned i;
    for (i = 0; i < size; i++) v |= (uint32_t)p[be ? size - 1 - i : i] << (8 * i);
    return v;
}

static int32_t to_int(uint32_t u, uint8_t type)
{
    switch (type) {
    case OM_CAN_I8: return om_port_s8((uint8_t)u);
    case OM_CAN_I16: return om_port_s16((uint16_t)u);
    case OM_CAN_I32: return om_port_s32(u);
    default: return (int32_t)u; /* u8 / u16 */
    }
}

static void emit(om_can_dec *d)
{
    if (d->pend.has == 0) return;
    if (d->nout >= 2) {
        om_port_inc(&d->st.dropped, 1); /* caller did not pop */
    } else {
        d->out[d->nout++] = d->pend;
        om_port_inc(&d->st.samples, 1);
    }
    om_port_sample_clear(&d->pend);
    d->pend_has_seq = 0;
}

void om_can_push(om_can_dec *d, const om_can_frame *f, uint32_t t_us, uint8_t tsrc)
{
    unsigned i, need = 0, k, a;
    uint8_t sensors = 0, has_seq = 0, seq = 0;
    int32_t cnt[3][3];
    om_real val[3][3];
    uint8_t israw[3] = {1, 1, 1};
    om_real sc[3] = {OM_R(0.0), OM_R(0.0), OM_R(0.0)};
    int any = 0;
    if (!d || !f) return;
    memset(cnt, 0, sizeof cnt);
    memset(val, 0, sizeof val);
    if (f->flags & (OM_CAN_F_ERR | OM_CAN_F_RTR | OM_CAN_F_FD)) {
        om_port_inc(&d->st.dropped, 1);
        return;
    }
    if (f->dlc > 8u) {
        om_port_inc(&d->st.bad_length, 1);
        om_port_inc(&d->st.dropped, 1);
        return;
    }
    for (i = 0; i < d->map.n; i++) {
        const om_can_field *m = &d->map.f[i];
        if (m->id != f->id || m->ext != (uint8_t)((f->flags & OM_CAN_F_EXT) ? 1u : 0u)) continue;
        any = 1;
        if (m->offset + type_size(m->type) > need) need = m->offset + type_size(m->type);
    }
    if (!any) {
        om_port_inc(&d->st.unknown, 1);
        return;
    }
    if (f->dlc < need) {
        om_port_inc(&d->st.dropped, 1); /* short frame */
        return;
    }
    om_port_inc(&d->st.frames, 1);
    for (i = 0; i < d->map.n; i++) {
        const om_can_field *m = &d->map.f[i];
        uint32_t u;
        if (m->id != f->id || m->ext != (uint8_t)((f->flags & OM_CAN_F_EXT) ? 1u : 0u)) continue;
        u = get_bits(f->data + m->offset, type_size(m->type), m->big_endian);
        if (m->sensor == OM_CAN_SEQ) {
            has_seq = 1;
            seq = (uint8_t)(u & 0xFFu);
            continue;
        }
        k = m->sensor;
        a = m->axis;
        sensors = (uint8_t)(sensors | (1u << k));
        if (m->type == OM_CAN_F32) {
            israw[k] = 0;
            val[k][a] = (om_real)om_port_f32_from_bits(u) * m->scale;
            cnt[k][a] = 0;
        } else {
            cnt[k][a] = to_int(u, m->type);
            val[k][a] = (om_real)cnt[k][a] * m->scale;
            if (sc[k] != OM_R(0.0) && sc[k] != m->scale) israw[k] = 0;
        }
        sc[k] = m->scale;
    }
    if (d->pend.has && (has_seq != d->pend_has_seq || (has_seq && seq != d->pend_seq))) emit(d);
    if (d->pend.has == 0) {
        d->pend.t_us = t_us;
        d->pend.tsrc = tsrc;
        d->pend_seq = seq;
        d->pend_has_seq = has_seq;
        d->pend.seq = seq;
        if (has_seq) {
            if (d->have_last_seq && seq != (uint8_t)(d->last_seq + 1u)) om_port_inc(&d->st.seq_gaps, 1);
            d->last_seq = seq;
            d->have_last_seq = 1;
        }
    }
    for (k = 0; k < 3; k++) {
        if (!(sensors & (1u << k))) continue;
        if (israw[k]) om_port_sample_set_raw(&d->pend, (int)k, cnt[k][0], cnt[k][1], cnt[k][2], sc[k]);
        else om_port_sample_set_si(&d->pend, (int)k, val[k][0], val[k][1], val[k][2]);
    }
    if (has_seq) {
        if ((d->pend.has & d->mapped) == d->mapped) emit(d);
    } else if (sensors & OM_HAS_GYRO) {
        d->pend.t_us = t_us; /* no counter: the gyro frame is the sample's time */
        d->pend.tsrc = tsrc;
        emit(d);
    }
}

int om_can_pop(om_can_dec *d, om_port_sample *s)
{
    if (!d || d->nout == 0) return 0;
    if (s) *s = d->out[0];
    d->out[0] = d->out[1];
    d->nout--;
    return 1;
}

void om_can_flush(om_can_dec *d)
{
    if (d) emit(d);
}
