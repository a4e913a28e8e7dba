/* om_gsusb.c - gs_usb control requests, bit timing and gs_host_frame layout. */
#include "om_gsusb.h"

#define RT_OUT 0x41u /* USB_DIR_OUT | USB_TYPE_VENDOR | USB_RECIP_INTERFACE */
#define RT_IN 0xC1u  /* USB_DIR_IN  | USB_TYPE_VENDOR | USB_RECIP_INTERFACE */
#define CAN_EFF 0x80000000u
#define CAN_RTR 0x40000000u
#define CAN_ERR 0x20000000u

static void ctrl(om_gs_ctrl *c, uint8_t rt, uint8_t req, uint16_t val, uint16_t idx, uint16_t len)
{
    memset(c, 0, sizeof *c);
    c->bm_request_type = rt;
    c->b_request = req;
    c->w_value = val;
    c->w_index = idx;
    c->w_length = len;
}

void om_gs_req_host_format(om_gs_ctrl *c, uint16_t interface_no)
{
    if (!c) return;
    ctrl(c, RT_OUT, OM_GS_BREQ_HOST_FORMAT, 1, interface_no, 4);
    om_port_put_u32le(c->data, 0x0000BEEFu);
}

void om_gs_req_device_config(om_gs_ctrl *c, uint16_t interface_no)
{
    if (c) ctrl(c, RT_IN, OM_GS_BREQ_DEVICE_CONFIG, 1, interface_no, 12);
}

void om_gs_req_bt_const(om_gs_ctrl *c, uint16_t channel)
{
    if (c) ctrl(c, RT_IN, OM_GS_BREQ_BT_CONST, channel, 0, 40);
}

void om_gs_req_bittiming(om_gs_ctrl *c, uint16_t channel, const om_gs_bittiming *bt)
{
    if (!c || !bt) return;
    ctrl(c, RT_OUT, OM_GS_BREQ_BITTIMING, channel, 0, 20);
    om_port_put_u32le(c->data, bt->prop_seg);
    om_port_put_u32le(c->data + 4, bt->phase_seg1);
    om_port_put_u32le(c->data + 8, bt->phase_seg2);
    om_port_put_u32le(c->data + 12, bt->sjw);
    om_port_put_u32le(c->data + 16, bt->brp);
}

void om_gs_req_mode(om_gs_ctrl *c, uint16_t channel, uint32_t mode, uint32_t flags)
{
    if (!c) return;
    ctrl(c, RT_OUT, OM_GS_BREQ_MODE, channel, 0, 8);
    om_port_put_u32le(c->data, mode);
    om_port_put_u32le(c->data + 4, flags);
}

om_status om_gs_parse_bt_const(const uint8_t *d, size_t n, om_gs_bt_const *o)
{
    if (!d || !o) return OM_E_ARG;
    if (n < 40) return OM_E_FRAME;
    o->feature = om_port_get_u32le(d);
    o->fclk_can = om_port_get_u32le(d + 4);
    o->tseg1_min = om_port_get_u32le(d + 8);
    o->tseg1_max = om_port_get_u32le(d + 12);
    o->tseg2_min = om_port_get_u32le(d + 16);
    o->tseg2_max = om_port_get_u32le(d + 20);
    o->sjw_max = om_port_get_u32le(d + 24);
    o->brp_min = om_port_get_u32le(d + 28);
    o->brp_max = om_port_get_u32le(d + 32);
    o->brp_inc = om_port_get_u32le(d + 36);
    return OM_OK;
}

om_status om_gs_parse_device_config(const uint8_t *d, size_t n, om_gs_device_config *o)
{
    if (!d || !o) return OM_E_ARG;
    if (n < 12) return OM_E_FRAME;
    o->icount = d[3];
    o->sw_version = om_port_get_u32le(d + 4);
    o->hw_version = om_port_get_u32le(d + 8);
    return OM_OK;
}

om_status om_gs_bittiming_calc(const om_gs_bt_const *c, uint32_t bitrate, om_gs_bittiming *out)
{
    uint32_t brp, inc, best_err = 0xFFFFFFFFu;
    om_gs_bittiming best = {0, 0, 0, 0, 0};
    if (!c || !out || bitrate == 0 || c->fclk_can == 0 || c->brp_min == 0) return OM_E_ARG;
    /* a device reply is input: limits must be sane before they enter any arithmetic */
    if (c->tseg1_min > c->tseg1_max || c->tseg2_min > c->tseg2_max || c->tseg1_max > 1024u ||
        c->tseg2_max > 1024u || c->brp_min > c->brp_max)
        return OM_E_ARG;
    inc = c->brp_inc ? c->brp_inc : 1u;
    if (inc > 1024u) inc = 1024u; /* brp stays <= 2048: no wrap to 0 */
    /* every prescaler that divides exactly; keep the one whose sample point is closest to
     * 87.5 % (CiA 301), the smallest prescaler (most quanta) on ties */
    for (brp = c->brp_min; brp <= c->brp_max && brp <= 1024u; brp += inc) {
        uint64_t div = (uint64_t)brp * bitrate;
        uint32_t nq, tseg1, tseg2, sp, err;
        if (c->fclk_can % div != 0) continue;
        nq = (uint32_t)(c->fclk_can / div); /* time quanta per bit = 1 (sync) + tseg1 + tseg2 */
        if (nq < 4u || nq < 1u + c->tseg1_min + c->tseg2_min || nq > 1u + c->tseg1_max + c->tseg2_max) continue;
        tseg1 = (nq * 7u + 4u) / 8u - 1u;
        if (tseg1 < c->tseg1_min) tseg1 = c->tseg1_min;
        if (tseg1 > c->tseg1_max) tseg1 = c->tseg1_max;
        tseg2 = nq - 1u - tseg1;
        if (tseg2 < c->tseg2_min) {
            tseg2 = c->tseg2_min;
            tseg1 = nq - 1u - tseg2;
        }
        if (tseg2 > c->tseg2_max) {
            tseg2 = c->tseg2_max;
            tseg1 = nq - 1u - tseg2;
        }
        if (tseg1 < c->tseg1_min || tseg1 > c->tseg1_max || tseg1 < 2u) continue;
        sp = 10000u * (1u + tseg1) / nq;
        err = sp > 8750u ? sp - 8750u : 8750u - sp;
        if (err < best_err) {
            best_err = err;
            best.prop_seg = 1;
            best.phase_seg1 = tseg1 - 1u;
            best.phase_seg2 = tseg2;
            best.sjw = c->sjw_max >= 1u ? 1u : c->sjw_max;
            best.brp = brp;
        }
    }
    if (best.brp == 0) return OM_E_RANGE;
    *out = best;
    return OM_OK;
}

om_status om_gs_frame_decode(const uint8_t *b, size_t n, om_can_frame *f, uint32_t *echo_id, uint32_t *ts_us,
                             int *has_ts)
{
    uint32_t id;
    if (!b || !f) return OM_E_ARG;
    if (n < OM_GS_FRAME_SIZE) return OM_E_FRAME;
    memset(f, 0, sizeof *f);
    if (echo_id) *echo_id = om_port_get_u32le(b);
    id = om_port_get_u32le(b + 4);
    f->flags = (uint8_t)(((id & CAN_EFF) ? OM_CAN_F_EXT : 0u) | ((id & CAN_RTR) ? OM_CAN_F_RTR : 0u) |
                         ((id & CAN_ERR) ? OM_CAN_F_ERR : 0u) |
                         ((b[10] & 0x02u) ? OM_CAN_F_FD : 0u));
    f->id = (id & CAN_EFF) ? (id & 0x1FFFFFFFu) : (id & 0x7FFu);
    f->dlc = b[8];
    memcpy(f->data, b + 12, 8);
    if (n >= OM_GS_FRAME_SIZE_TS) {
        if (ts_us) *ts_us = om_port_get_u32le(b + 20);
        if (has_ts) *has_ts = 1;
    } else {
        if (ts_us) *ts_us = 0;
        if (has_ts) *has_ts = 0;
    }
    return OM_OK;
}

size_t om_gs_frame_encode(const om_can_frame *f, uint32_t echo_id, uint8_t channel, uint8_t *b, size_t cap)
{
    uint32_t id;
    if (!f || !b || cap < OM_GS_FRAME_SIZE || f->dlc > 8u) return 0;
    id = (f->flags & OM_CAN_F_EXT) ? ((f->id & 0x1FFFFFFFu) | CAN_EFF) : (f->id & 0x7FFu);
    if (f->flags & OM_CAN_F_RTR) id |= CAN_RTR;
    om_port_put_u32le(b, echo_id);
    om_port_put_u32le(b + 4, id);
    b[8] = f->dlc;
    b[9] = channel;
    b[10] = 0;
    b[11] = 0;
    memcpy(b + 12, f->data, 8);
    return OM_GS_FRAME_SIZE;
}
