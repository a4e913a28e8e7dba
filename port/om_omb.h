/**
 * @file om_omb.h
 * @brief OpenMotion binary frames ("OMB"): encoder and stream decoder (spec: docs/protocol.md).
 *
 * Frame: A5 4F | version 01 | length L (0..64) | type | payload (L bytes) | CRC-16 (LE)
 * CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection) over version, length, type
 * and payload. Types: 0x01 sample float32, 0x02 sample int16 counts, 0x03 scales,
 * 0x10 attitude. Unknown types with a good CRC are skipped (counted in stats.unknown).
 *
 * Decoding is push/pop, any chunking gives the same result:
 * @code
 *   while (n) { size_t k = om_omb_push(&d, p, n); p += k; n -= k;
 *               int e; while ((e = om_omb_pop(&d, &s, &a)) != OM_OMB_NONE) use(e, &s, &a); }
 * @endcode
 */
#ifndef OM_OMB_H
#define OM_OMB_H

#include "om_port.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OM_OMB_SYNC0 0xA5u
#define OM_OMB_SYNC1 0x4Fu
#define OM_OMB_VERSION 0x01u
#define OM_OMB_HEADER 5u        /**< sync0 sync1 version length type */
#define OM_OMB_MAX_PAYLOAD 64u
#define OM_OMB_MAX_FRAME (OM_OMB_HEADER + OM_OMB_MAX_PAYLOAD + 2u) /**< 71 bytes */

#define OM_OMB_T_SAMPLE_F32 0x01u /**< u32 t_us, u8 has, u8 seq, 3 x f32 per present sensor */
#define OM_OMB_T_SAMPLE_I16 0x02u /**< u32 t_us, u8 has, u8 seq, 3 x i16 per present sensor */
#define OM_OMB_T_SCALE      0x03u /**< 3 x f32: gyro rad/s, acc m/s^2, mag uT per count */
#define OM_OMB_T_ATTITUDE   0x10u /**< u32 t_us, u8 frame, u8 flags, 4 x f32 (w, x, y, z) */

/** om_omb_pop() results. */
#define OM_OMB_NONE 0
#define OM_OMB_SAMPLE 1
#define OM_OMB_ATTITUDE 2

/** Decoder configuration. */
typedef struct om_omb_config {
    /** SI units per count for int16 samples until a scale frame arrives (0 = unknown: such
     *  samples are dropped and counted in stats.bad_payload). gyro rad/s, acc m/s^2, mag uT. */
    om_real scale[OM_PORT_NSENS];
} om_omb_config;
#define OM_OMB_CONFIG_DEFAULT {{OM_R(0.0), OM_R(0.0), OM_R(0.0)}}

#define OM_OMB_BUF 256u
/** Decoder state (caller-owned; members private). */
typedef struct om_omb_dec {
    om_omb_config cfg;
    om_real scale[OM_PORT_NSENS];
    uint8_t buf[OM_OMB_BUF];
    uint16_t start, end;
    uint8_t last_seq, have_seq;
    om_port_stats st;
} om_omb_dec;

/** @brief Initialises the decoder. @return OM_OK, OM_E_ARG (null, negative/non-finite scale) */
om_status om_omb_init(om_omb_dec *d, const om_omb_config *cfg) OM_WARN_UNUSED;
/** @brief Forgets buffered bytes and learned scales; keeps config and counters. */
void om_omb_reset(om_omb_dec *d);
/** @brief Buffers up to n bytes; returns how many were taken (0 only when n == 0 or the buffer
 *  holds a complete frame not yet popped). */
size_t om_omb_push(om_omb_dec *d, const uint8_t *data, size_t n);
/** @brief Decodes the next message from buffered bytes.
 *  @return OM_OMB_SAMPLE (s filled), OM_OMB_ATTITUDE (a filled) or OM_OMB_NONE (push more). */
int om_omb_pop(om_omb_dec *d, om_port_sample *s, om_port_attitude *a);
/** @brief Counters. */
const om_port_stats *om_omb_stats(const om_omb_dec *d);

/** @brief CRC-16/CCITT-FALSE of n bytes, continuing from crc (start with 0xFFFF). */
uint16_t om_crc16_ccitt(uint16_t crc, const uint8_t *p, size_t n);

/* ---- encoder: each returns the frame length written, or 0 if cap is too small ---- */
/** Sample in SI floats (float32 on the wire), sensors per s->has. */
size_t om_omb_encode_imu(const om_imu_sample *s, uint8_t seq, uint8_t *buf, size_t cap);
/** Sample as int16 counts (raw sensors of s; counts saturate to int16); sensors without a raw
 *  reading are not sent. */
size_t om_omb_encode_raw(const om_port_sample *s, uint8_t *buf, size_t cap);
/** Scale frame: SI units per count for gyro, acc, mag. */
size_t om_omb_encode_scale(const om_real scale[OM_PORT_NSENS], uint8_t *buf, size_t cap);
/** Attitude frame. */
size_t om_omb_encode_attitude(uint32_t t_us, om_quat q, uint8_t frame, uint8_t flags, uint8_t *buf,
                              size_t cap);

#ifdef __cplusplus
}
#endif
#endif /* OM_OMB_H */
