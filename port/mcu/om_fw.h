/**
 * @file om_fw.h
 * @brief Example firmware loop: UART bytes in -> decoder -> attitude filter -> attitude frames out.
 *
 * Wiring for an integrator:
 *  - call om_fw_uart_rx_isr(byte) from the UART receive interrupt (it only fills a ring);
 *  - provide the two hardware functions below;
 *  - call om_fw_init() once, then om_fw_poll() from the main loop (or just om_fw_run()).
 * Input: OpenMotion binary sample frames (docs/protocol.md) by default, or, built with
 * -DOM_FW_INPUT_WITMOTION=1, a WitMotion IMU wired to the UART. Output: one OpenMotion
 * attitude frame (type 0x10) per sample. The filter is the CGO filter when om_cgo.h is
 * available (default), behind fw_filter_*() so another one is a three-line change.
 */
#ifndef OM_FW_H
#define OM_FW_H

#include <stddef.h>
#include <stdint.h>

#include "openmotion/om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- provided by the integrator (hardware access) ---- */
/** Transmits n bytes on the host link (blocking or queued; it may drop when busy). */
void om_fw_uart_send(const uint8_t *p, size_t n);
/** Microseconds from a free-running timer (for WitMotion input without 0x50 time packets). */
uint32_t om_fw_time_us(void);

/* ---- provided by the example ---- */
/** UART receive interrupt hook: stores one byte (drops and counts it when the ring is full). */
void om_fw_uart_rx_isr(uint8_t byte);
/** @return OM_OK or an error from the filter/decoder configuration */
om_status om_fw_init(void) OM_WARN_UNUSED;
/** Processes everything received so far. @return samples filtered in this call */
unsigned om_fw_poll(void);
/** init + poll forever (never returns unless init fails). */
om_status om_fw_run(void);

#ifdef __cplusplus
}
#endif
#endif /* OM_FW_H */
