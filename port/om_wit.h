/**
 * @file om_wit.h
 * @brief WitMotion standard protocol decoder (WT901-class serial IMUs).
 *
 * 11-byte packets: 0x55, type, 8 data bytes (four int16 little-endian), checksum = low byte of
 * the sum of the first 10 bytes. Types: 0x51 acceleration (value/32768*16 g), 0x52 angular rate
 * (value/32768*2000 deg/s), 0x54 magnetic field (raw counts, cfg.mag_scale uT per count), 0x50
 * time (YY MM DD hh mm ss ms16); other types 0x53..0x5F are skipped (stats.unknown).
 * A sample is emitted at each valid 0x52 packet, with the latest acceleration and magnetic field
 * received since the previous sample (nothing new = no reading). Timestamp: the latest 0x50 time
 * once one has been received, else the host receive time passed to om_wit_push().
 * Readings are raw counts with per-sensor scales (om_port_sample.raw), converted exactly once.
 */
#ifndef OM_WIT_H
#define OM_WIT_H

#include "om_port.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OM_WIT_PACKET 11u
#define OM_WIT_HEAD 0x55u

/** Scales, SI units per count. */
typedef struct om_wit_config {
    om_real acc_scale;  /**< m/s^2 per count, default 16 g / 32768 */
    om_real gyro_scale; /**< rad/s per count, default 2000 deg/s / 32768 */
    om_real mag_scale;  /**< uT per count, default 1 (the filters use the direction only) */
} om_wit_config;
#define OM_WIT_ACC_SCALE (OM_R(16.0) * OM_GRAVITY_M_S2 / OM_R(32768.0))
#define OM_WIT_GYRO_SCALE (OM_R(2000.0) * OM_DEG2RAD / OM_R(32768.0))
#define OM_WIT_CONFIG_DEFAULT {OM_WIT_ACC_SCALE, OM_WIT_GYRO_SCALE, OM_R(1.0)}

#define OM_WIT_BUF 128u
/** Decoder state (caller-owned; members private). */
typedef struct om_wit_dec {
    om_wit_config cfg;
    uint8_t buf[OM_WIT_BUF];
    uint16_t start, end;
    int32_t acc[3], mag[3];
    uint8_t acc_new, mag_new, have_time;
    uint32_t t_sensor_us, now_us;
    om_port_stats st;
} om_wit_dec;

/** @brief Initialises. @return OM_OK, OM_E_ARG (null, scale not finite and > 0) */
om_status om_wit_init(om_wit_dec *d, const om_wit_config *cfg) OM_WARN_UNUSED;
/** @brief Forgets buffered bytes, pending readings and the sensor clock; keeps counters. */
void om_wit_reset(om_wit_dec *d);
/** @brief Buffers up to n bytes received at host time now_us; returns bytes taken. */
size_t om_wit_push(om_wit_dec *d, const uint8_t *data, size_t n, uint32_t now_us);
/** @brief Decodes buffered packets up to the next sample. @return 1 (s filled) or 0 (push more). */
int om_wit_pop(om_wit_dec *d, om_port_sample *s);
const om_port_stats *om_wit_stats(const om_wit_dec *d);

/** @brief Time packet payload (8 bytes) to microseconds since 2000-01-01 mod 2^32.
 *  @return OM_OK or OM_E_RANGE for an impossible date/time. */
om_status om_wit_time_us(const uint8_t data[8], uint32_t *t_us) OM_WARN_UNUSED;

/** @brief Builds one packet (checksum included) into out[11]: for tests and simulators. */
void om_wit_encode(uint8_t type, const uint8_t data[8], uint8_t out[OM_WIT_PACKET]);

#ifdef __cplusplus
}
#endif
#endif /* OM_WIT_H */
