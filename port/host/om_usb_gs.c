/* om_usb_gs.c - gs_usb (candleLight/CANable) back end over libusb-1.0. The protocol bytes come
 * from port/om_gsusb.c; this file only performs the transfers. */
#define _DEFAULT_SOURCE 1
#include "host/om_hostio.h"

#include <stdio.h>
#include <string.h>

#include <libusb-1.0/libusb.h>

#include "om_gsusb.h"

static int xfer(libusb_device_handle *h, om_gs_ctrl *c)
{
    return libusb_control_transfer(h, c->bm_request_type, c->b_request, c->w_value, c->w_index, c->data,
                                   c->w_length, 1000);
}

int om_usb_gs_open(om_usb_gs *u, uint16_t vid, uint16_t pid, uint32_t bitrate, char *err, size_t errlen)
{
    libusb_context *ctx = NULL;
    libusb_device_handle *h;
    om_gs_ctrl c;
    om_gs_bt_const btc;
    om_gs_bittiming bt;
    om_gs_device_config dc;
    int r;
    if (!u) return OM_E_ARG;
    memset(u, 0, sizeof *u);
    r = libusb_init(&ctx);
    if (r != 0) {
        snprintf(err, errlen, "USB: libusb_init failed: %s (no USB support in this environment?)",
                 libusb_strerror((enum libusb_error)r));
        return OM_E_IO;
    }
    h = libusb_open_device_with_vid_pid(ctx, vid, pid);
    if (!h) {
        snprintf(err, errlen,
                 "USB: no device %04x:%04x found (is the adapter plugged in, and do you have permission "
                 "to open it? candleLight/CANable gs_usb adapters are 1d50:606f)",
                 vid, pid);
        libusb_exit(ctx);
        return OM_E_IO;
    }
    u->ctx = ctx;
    u->handle = h;
    libusb_set_auto_detach_kernel_driver(h, 1);
    r = libusb_claim_interface(h, 0);
    if (r != 0) {
        snprintf(err, errlen, "USB: %04x:%04x: cannot claim interface 0: %s", vid, pid,
                 libusb_strerror((enum libusb_error)r));
        om_usb_gs_close(u);
        return OM_E_IO;
    }
    u->claimed = 1;
    om_gs_req_host_format(&c, 0);
    if (xfer(h, &c) < 0) { /* newer firmware may stall this request; not fatal */
    }
    om_gs_req_device_config(&c, 0);
    r = xfer(h, &c);
    if (r < 0 || om_gs_parse_device_config(c.data, (size_t)r, &dc) != OM_OK) {
        snprintf(err, errlen, "USB: %04x:%04x does not answer gs_usb DEVICE_CONFIG: not a gs_usb adapter?", vid, pid);
        om_usb_gs_close(u);
        return OM_E_IO;
    }
    om_gs_req_bt_const(&c, 0);
    r = xfer(h, &c);
    if (r < 0 || om_gs_parse_bt_const(c.data, (size_t)r, &btc) != OM_OK) {
        snprintf(err, errlen, "USB: %04x:%04x: BT_CONST request failed", vid, pid);
        om_usb_gs_close(u);
        return OM_E_IO;
    }
    if (om_gs_bittiming_calc(&btc, bitrate, &bt) != OM_OK) {
        snprintf(err, errlen, "USB: bit rate %u not reachable with the adapter's %u Hz CAN clock", bitrate,
                 btc.fclk_can);
        om_usb_gs_close(u);
        return OM_E_IO;
    }
    om_gs_req_bittiming(&c, 0, &bt);
    if (xfer(h, &c) < 0) {
        snprintf(err, errlen, "USB: BITTIMING request failed");
        om_usb_gs_close(u);
        return OM_E_IO;
    }
    u->hw_ts = (btc.feature & OM_GS_FEAT_HW_TIMESTAMP) ? 1 : 0;
    om_gs_req_mode(&c, 0, OM_GS_MODE_START, u->hw_ts ? OM_GS_MODE_HW_TIMESTAMP : 0u);
    if (xfer(h, &c) < 0) {
        snprintf(err, errlen, "USB: MODE start request failed");
        om_usb_gs_close(u);
        return OM_E_IO;
    }
    return OM_OK;
}

int om_usb_gs_read(om_usb_gs *u, om_can_frame *f, int timeout_ms, char *err, size_t errlen)
{
    uint8_t buf[64];
    int got = 0, r;
    uint32_t echo = 0;
    if (!u || !u->handle || !f) return OM_E_ARG;
    r = libusb_bulk_transfer((libusb_device_handle *)u->handle, OM_GS_EP_IN, buf, (int)sizeof buf, &got,
                             (unsigned)timeout_ms);
    if (r == LIBUSB_ERROR_TIMEOUT || r == LIBUSB_ERROR_INTERRUPTED) return 0;
    if (r != 0) {
        snprintf(err, errlen, "USB: device disconnected or failed (%s)", libusb_strerror((enum libusb_error)r));
        return OM_E_IO;
    }
    if (om_gs_frame_decode(buf, (size_t)got, f, &echo, NULL, NULL) != OM_OK) {
        memset(f, 0, sizeof *f);
        f->dlc = 0xFF; /* short transfer: counted as an impossible frame by the decoder */
        return 1;
    }
    if (echo != OM_GS_ECHO_RX) return 0; /* echo of a frame we sent: not input */
    return 1;
}

void om_usb_gs_close(om_usb_gs *u)
{
    if (!u) return;
    if (u->handle) {
        om_gs_ctrl c;
        libusb_device_handle *h = (libusb_device_handle *)u->handle;
        if (u->claimed) {
            om_gs_req_mode(&c, 0, OM_GS_MODE_RESET, 0);
            (void)xfer(h, &c);
            libusb_release_interface(h, 0);
        }
        libusb_close(h);
    }
    if (u->ctx) libusb_exit((libusb_context *)u->ctx);
    memset(u, 0, sizeof *u);
}
