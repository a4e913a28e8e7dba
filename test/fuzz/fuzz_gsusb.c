/* fuzz_gsusb.c - gs_usb reply parsers, bit timing and gs_host_frame decode/encode round trip. */
#include "fuzz_common.h"
#include "om_gsusb.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    om_gs_bt_const b;
    om_gs_device_config dc;
    om_gs_bittiming t;
    om_can_frame f, g;
    uint32_t echo, ts;
    int has_ts;
    if (om_gs_parse_bt_const(data, size, &b) == OM_OK) {
        uint32_t rate = size >= 44 ? om_port_get_u32le(data + 40) : 500000u;
        if (om_gs_bittiming_calc(&b, rate, &t) == OM_OK) {
            FUZZ_REQUIRE((uint64_t)t.brp * (1u + t.prop_seg + t.phase_seg1 + t.phase_seg2) * rate == b.fclk_can);
        }
    }
    (void)om_gs_parse_device_config(data, size, &dc);
    if (om_gs_frame_decode(data, size, &f, &echo, &ts, &has_ts) == OM_OK && f.dlc <= 8u && !(f.flags & OM_CAN_F_FD)) {
        uint8_t buf[OM_GS_FRAME_SIZE];
        FUZZ_REQUIRE(om_gs_frame_encode(&f, echo, 0, buf, sizeof buf) == OM_GS_FRAME_SIZE);
        FUZZ_REQUIRE(om_gs_frame_decode(buf, sizeof buf, &g, &echo, NULL, NULL) == OM_OK);
        FUZZ_REQUIRE(g.id == f.id && g.dlc == f.dlc && (g.flags & ~OM_CAN_F_ERR) == (f.flags & ~OM_CAN_F_ERR));
    }
    return 0;
}
