/**
 * @file om_csvdec.h
 * @brief CSV text-line decoder: `t,gx,gy,gz,ax,ay,az[,mx,my,mz]` as an Arduino sketch prints it.
 *
 * Units as in the project's log: s, rad/s, m/s^2, uT. Lines end with LF (a CR before it is
 * ignored). 7 fields (6D) or 10 and more (extra fields ignored). An empty field or `nan` in a
 * sensor column = that sensor has no new reading. Optional NMEA-style checksum `*HH` at the end
 * of the line (XOR of every character before '*'): when present it must match (stats.crc_errors).
 * A header line (first field `t`) and `#` comments are skipped (stats.unknown).
 * Resynchronisation is per line: a malformed line is dropped whole (its bytes count in
 * stats.bytes_skipped), a line longer than OM_CSV_LINE_MAX is rejected as soon as it is too long
 * (stats.bad_length) and skipped up to the next LF. Time is parsed exactly to microseconds;
 * readings use strtof (float build) / strtod (double build) so they are bit-identical to
 * `openmotion fuse` reading the same text.
 */
#ifndef OM_CSVDEC_H
#define OM_CSVDEC_H

#include "om_port.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OM_CSV_LINE_MAX 256u
#define OM_CSV_BUF 512u

/** Decoder state (caller-owned; members private). */
typedef struct om_csv_dec {
    uint8_t buf[OM_CSV_BUF];
    uint16_t start, end;
    uint8_t discarding; /**< inside an overlong line: drop up to the next LF */
    om_port_stats st;
} om_csv_dec;

/** @brief Initialises. @return OM_OK or OM_E_ARG */
om_status om_csv_init(om_csv_dec *d) OM_WARN_UNUSED;
/** @brief Forgets buffered bytes; keeps counters. */
void om_csv_reset(om_csv_dec *d);
/** @brief Buffers up to n bytes; returns bytes taken. */
size_t om_csv_push(om_csv_dec *d, const uint8_t *data, size_t n);
/** @brief Decodes buffered lines up to the next sample. @return 1 (s filled) or 0 (push more). */
int om_csv_pop(om_csv_dec *d, om_port_sample *s);
/** @brief End of stream: a last line without LF is decoded. @return 1 (s filled) or 0. */
int om_csv_finish(om_csv_dec *d, om_port_sample *s);
const om_port_stats *om_csv_stats(const om_csv_dec *d);

/**
 * @brief Parses one line (no LF) into a sample.
 * @return OM_OK (sample), OM_PARTIAL (header/comment/blank: no sample), OM_E_FRAME (malformed),
 *         OM_E_INPUT (checksum mismatch), OM_E_ARG (null)
 */
om_status om_csv_parse_line(const char *line, size_t len, om_port_sample *s) OM_WARN_UNUSED;

/** @brief Decimal seconds ("12.3456", "-1", "1.5e-3") to microseconds, rounded half away from
 *  zero, wrapped mod 2^32. @return OM_OK or OM_E_FRAME */
om_status om_csv_parse_time_us(const char *p, size_t n, uint32_t *t_us) OM_WARN_UNUSED;

#ifdef __cplusplus
}
#endif
#endif /* OM_CSVDEC_H */
