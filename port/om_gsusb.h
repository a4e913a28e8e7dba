/**
 * @file om_gsusb.h
 * @brief gs_usb protocol logic (candleLight / CANable USB-to-CAN adapters), no USB calls.
 *
 * Device setup is a sequence of vendor control requests on interface 0 (the Linux gs_usb
 * driver's order): HOST_FORMAT (byte order 0x0000beef), DEVICE_CONFIG (channel count),
 * BT_CONST (clock and bit-timing limits of a channel), BITTIMING (computed here from a bit
 * rate), MODE (start). Received frames arrive on bulk IN endpoint 0x81 as gs_host_frame:
 *   u32 echo_id (0xFFFFFFFF = received frame), u32 can_id (bit 31 EFF, 30 RTR, 29 ERR),
 *   u8 can_dlc, u8 channel, u8 flags (bit 0 RX overflow, bit 1 FD), u8 reserved, u8 data[8],
 *   [u32 timestamp_us when the HW_TIMESTAMP mode flag is set]  -- all little-endian, 20/24 bytes.
 * The back end (port/host/om_usb_gs.c) only moves these bytes with libusb.
 */
#ifndef OM_GSUSB_H
#define OM_GSUSB_H

#include "om_can.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OM_GS_BREQ_HOST_FORMAT 0u
#define OM_GS_BREQ_BITTIMING 1u
#define OM_GS_BREQ_MODE 2u
#define OM_GS_BREQ_BERR 3u
#define OM_GS_BREQ_BT_CONST 4u
#define OM_GS_BREQ_DEVICE_CONFIG 5u

#define OM_GS_MODE_RESET 0u
#define OM_GS_MODE_START 1u
#define OM_GS_MODE_LISTEN_ONLY 0x1u   /* mode flags */
#define OM_GS_MODE_HW_TIMESTAMP 0x10u
#define OM_GS_FEAT_HW_TIMESTAMP 0x10u /* bt_const.feature */

#define OM_GS_EP_IN 0x81u
#define OM_GS_EP_OUT 0x02u
#define OM_GS_FRAME_SIZE 20u
#define OM_GS_FRAME_SIZE_TS 24u
#define OM_GS_ECHO_RX 0xFFFFFFFFu

/** One control transfer, ready for libusb_control_transfer(). */
typedef struct om_gs_ctrl {
    uint8_t bm_request_type; /**< 0x41 vendor|interface|OUT, 0xC1 vendor|interface|IN */
    uint8_t b_request;
    uint16_t w_value;
    uint16_t w_index;
    uint16_t w_length;
    uint8_t data[40]; /**< OUT payload, or room for the IN reply */
} om_gs_ctrl;

typedef struct om_gs_bt_const {
    uint32_t feature, fclk_can, tseg1_min, tseg1_max, tseg2_min, tseg2_max, sjw_max, brp_min, brp_max, brp_inc;
} om_gs_bt_const;

typedef struct om_gs_bittiming {
    uint32_t prop_seg, phase_seg1, phase_seg2, sjw, brp;
} om_gs_bittiming;

typedef struct om_gs_device_config {
    uint8_t icount; /**< number of CAN channels - 1 */
    uint32_t sw_version, hw_version;
} om_gs_device_config;

void om_gs_req_host_format(om_gs_ctrl *c, uint16_t interface_no);
void om_gs_req_device_config(om_gs_ctrl *c, uint16_t interface_no);
void om_gs_req_bt_const(om_gs_ctrl *c, uint16_t channel);
void om_gs_req_bittiming(om_gs_ctrl *c, uint16_t channel, const om_gs_bittiming *bt);
void om_gs_req_mode(om_gs_ctrl *c, uint16_t channel, uint32_t mode, uint32_t flags);

/** @brief Parses a BT_CONST reply (>= 40 bytes). @return OM_OK or OM_E_FRAME */
om_status om_gs_parse_bt_const(const uint8_t *d, size_t n, om_gs_bt_const *out) OM_WARN_UNUSED;
/** @brief Parses a DEVICE_CONFIG reply (>= 12 bytes). @return OM_OK or OM_E_FRAME */
om_status om_gs_parse_device_config(const uint8_t *d, size_t n, om_gs_device_config *out) OM_WARN_UNUSED;
/**
 * @brief Bit timing for a bit rate: among the prescalers that divide exactly, the one whose
 *        sample point is closest to 87.5 % (CiA 301) within the limits; sjw 1.
 * @return OM_OK, OM_E_RANGE (no exact setting), OM_E_ARG
 */
om_status om_gs_bittiming_calc(const om_gs_bt_const *c, uint32_t bitrate, om_gs_bittiming *out) OM_WARN_UNUSED;

/**
 * @brief Decodes one gs_host_frame (20 bytes, or 24 with a hardware timestamp).
 * @param echo_id OM_GS_ECHO_RX for a received frame, else the echo of one we sent
 * @param ts_us   hardware timestamp (0 without); @param has_ts 1 when n >= 24
 * @return OM_OK, OM_E_FRAME (short buffer), OM_E_ARG. f->dlc is as received (may be > 8); an FD
 *         frame is flagged OM_CAN_F_FD (dropped by the decoder).
 */
om_status om_gs_frame_decode(const uint8_t *buf, size_t n, om_can_frame *f, uint32_t *echo_id, uint32_t *ts_us,
                             int *has_ts) OM_WARN_UNUSED;
/** @brief Encodes a gs_host_frame (20 bytes) for sending. @return bytes written or 0. */
size_t om_gs_frame_encode(const om_can_frame *f, uint32_t echo_id, uint8_t channel, uint8_t *buf, size_t cap);

#ifdef __cplusplus
}
#endif
#endif /* OM_GSUSB_H */
