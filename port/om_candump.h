/**
 * @file om_candump.h
 * @brief can-utils candump log lines: `(1700000000.123456) can0 123#0011223344556677`.
 *
 * ID: 3 hex digits = 11-bit, 8 hex digits = 29-bit (bit 0x20000000 marks an error frame, as
 * candump writes them). Data: up to 8 hex byte pairs (optional '.' separators) after '#';
 * `#R` (optionally `#R<dlc>`) is an RTR frame; `##<flags><data>` is CAN FD (flagged, not decoded).
 * More than 8 classic data bytes are reported as dlc > 8 so the decoder can drop and count them.
 */
#ifndef OM_CANDUMP_H
#define OM_CANDUMP_H

#include "om_can.h"

#ifdef __cplusplus
extern "C" {
#endif

/**
 * @brief Parses one line (no LF needed; trailing CR/space ignored).
 * @param t_us  timestamp in microseconds mod 2^32 (seconds * 1e6 + fraction, exact)
 * @param why   short reason on error
 * @return OM_OK, OM_PARTIAL (blank or '#' comment line: no frame), OM_E_FRAME (malformed), OM_E_ARG
 */
om_status om_candump_parse_line(const char *line, size_t len, om_can_frame *f, uint32_t *t_us,
                                const char **why) OM_WARN_UNUSED;

/** @brief Writes a frame as a candump line (with LF, NUL-terminated) for tests and tools.
 *  @return characters written (without NUL), 0 if cap is too small (needs <= 64). */
size_t om_candump_format(const om_can_frame *f, uint32_t sec, uint32_t usec, const char *iface, char *out,
                         size_t cap);

#ifdef __cplusplus
}
#endif
#endif /* OM_CANDUMP_H */
