/**
 * @file om_port.h
 * @brief Port layer: the sample model shared by every stream decoder, and decoder counters.
 *
 * A port sample carries a timestamp and, per sensor (gyro, acc, mag), either a new reading
 * or none (multi-rate sensors). A reading is either floats in SI units or raw integer counts
 * with a per-sensor scale (SI units per count). The raw path keeps the counts untouched, so
 * firmware and calibration can work on exact integers; om_port_to_imu() converts once,
 * si = (om_real)count * scale.
 *
 * Portable C99, no heap, no pointer casts: decoders assemble multi-byte fields with shifts
 * (om_port_get_u16le & co. below) and floats through memcpy.
 */
#ifndef OM_PORT_H
#define OM_PORT_H

#include <stdint.h>
#include <string.h>

#include "openmotion/om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Sensor index in om_port_sample arrays. */
enum { OM_PORT_GYRO = 0, OM_PORT_ACC = 1, OM_PORT_MAG = 2, OM_PORT_NSENS = 3 };

/** om_port_sample.tsrc: where the timestamp came from. */
#define OM_PORT_T_SENSOR 0u /**< the device's own clock (frame field, WitMotion 0x50, log line) */
#define OM_PORT_T_HOST   1u /**< the receiver's clock at the byte/frame that completed the sample */

/** One decoded IMU sample. */
typedef struct om_port_sample {
    uint32_t t_us;     /**< timestamp, microseconds, wraps mod 2^32 */
    uint8_t has;       /**< OM_HAS_* bits: sensors with a new reading */
    uint8_t raw;       /**< OM_HAS_* bits: sensors whose reading is in `counts` (else in `si`) */
    uint8_t tsrc;      /**< OM_PORT_T_SENSOR or OM_PORT_T_HOST */
    uint8_t seq;       /**< sequence counter when the protocol has one, else 0 */
    int32_t counts[OM_PORT_NSENS][3]; /**< raw readings (valid where `raw` and `has` bits are set) */
    om_real scale[OM_PORT_NSENS];     /**< SI units per count: rad/s, m/s^2, uT (raw readings) */
    om_real si[OM_PORT_NSENS][3];     /**< SI readings (valid where `has` is set and `raw` is clear) */
} om_port_sample;

/** Attitude record (OpenMotion binary frames can carry attitude from firmware). */
typedef struct om_port_attitude {
    uint32_t t_us;  /**< timestamp, microseconds */
    om_quat q;      /**< sensor-to-earth, Hamilton, scalar first */
    uint8_t frame;  /**< OM_FRAME_NED or OM_FRAME_ENU */
    uint8_t flags;  /**< filter flags (implementation defined, passed through) */
} om_port_attitude;

/** Counters every decoder keeps (saturating at UINT32_MAX). */
typedef struct om_port_stats {
    uint32_t frames;        /**< valid frames / packets / lines accepted (checksum and length good) */
    uint32_t samples;       /**< samples emitted */
    uint32_t crc_errors;    /**< frames whose checksum did not match */
    uint32_t bytes_skipped; /**< bytes dropped while resynchronising (garbage, bad frames) */
    uint32_t bad_length;    /**< headers rejected at once for an impossible length/type */
    uint32_t unknown;       /**< valid frames of a type this decoder skips */
    uint32_t bad_payload;   /**< valid checksum but unusable content (e.g. non-numeric field) */
    uint32_t dropped;       /**< frames dropped for other reasons (CAN: DLC>8, RTR, error, short) */
    uint32_t seq_gaps;      /**< sequence counter jumps (lost frames), where the protocol has one */
} om_port_stats;

/** Clears a sample: no readings, scales 0, time 0. */
void om_port_sample_clear(om_port_sample *s);

/** Stores a raw reading (counts, SI units per count) for sensor `k` (OM_PORT_GYRO...). */
void om_port_sample_set_raw(om_port_sample *s, int k, int32_t x, int32_t y, int32_t z, om_real scale);

/** Stores an SI reading for sensor `k`. */
void om_port_sample_set_si(om_port_sample *s, int k, om_real x, om_real y, om_real z);

/**
 * @brief Appends bytes to a byte decoder's window buf[*start, *end) of capacity cap: the
 *        unread bytes are first moved to the front, then as many new bytes as fit are copied.
 * @return the bytes taken (0..n); the caller pushes the rest after pulling samples out
 */
size_t om_port_window_push(uint8_t *buf, uint16_t *start, uint16_t *end, size_t cap, const uint8_t *data, size_t n);

/**
 * @brief Converts a port sample into the filters' om_imu_sample (si = (om_real)count * scale).
 * @param in  decoded sample
 * @param out filled completely; sensors without a reading have zero vectors and a clear bit
 * @return OM_OK, or OM_E_ARG for a null pointer
 */
om_status om_port_to_imu(const om_port_sample *in, om_imu_sample *out) OM_WARN_UNUSED;

/* ---- helpers shared by the decoders (little/big endian fields, saturating counters) ---- */
static inline uint16_t om_port_get_u16le(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static inline uint16_t om_port_get_u16be(const uint8_t *p) { return (uint16_t)(p[1] | (p[0] << 8)); }
static inline uint32_t om_port_get_u32le(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static inline uint32_t om_port_get_u32be(const uint8_t *p)
{
    return (uint32_t)p[3] | ((uint32_t)p[2] << 8) | ((uint32_t)p[1] << 16) | ((uint32_t)p[0] << 24);
}
/** Two's complement reinterpretation without implementation-defined conversion. */
static inline int32_t om_port_s16(uint16_t u) { return u >= 0x8000u ? (int32_t)u - 65536 : (int32_t)u; }
static inline int32_t om_port_s8(uint8_t u) { return u >= 0x80u ? (int32_t)u - 256 : (int32_t)u; }
static inline int32_t om_port_s32(uint32_t u)
{
    return u >= 0x80000000u ? -(int32_t)(0xFFFFFFFFu - u) - 1 : (int32_t)u;
}
static inline float om_port_f32_from_bits(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}
static inline uint32_t om_port_f32_to_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}
static inline void om_port_put_u16le(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}
static inline void om_port_put_u32le(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}
static inline void om_port_inc(uint32_t *c, uint32_t n)
{
    *c = (*c > UINT32_MAX - n) ? UINT32_MAX : *c + n;
}

#ifdef __cplusplus
}
#endif
#endif /* OM_PORT_H */
