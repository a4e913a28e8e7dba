/**
 * @file om_can.h
 * @brief CAN input: frame type, signal mapping (default and text mapping files), sample decoder.
 *
 * Default mapping (om_can_map_default): frame ID base+0 gyro, base+1 acc, base+2 mag; each
 * carries three int16 little-endian values x, y, z at bytes 0..5 and a uint8 sequence counter at
 * byte 6 (DLC >= 7); scales (SI units per count) come from the config.
 *
 * Mapping file (om_can_map_parse_line), one value or xyz triple per line, '#' comments:
 *   ID  SENSOR  AXES  OFFSET  TYPE  SCALE  ENDIAN
 *   0x100 gyro xyz 0 i16 0.0010652644 le    # x at 0, y at 2, z at 4
 *   0x100 seq  -   6 u8  1            le    # optional sequence counter of this frame
 *   0x18FF0102x acc x 0 i16 0.001 be        # trailing 'x' (or ID > 0x7FF): 29-bit extended ID
 * SENSOR gyro|acc|mag|seq; AXES x|y|z|xyz (xyz = three consecutive values); TYPE
 * i8|u8|i16|u16|i32|f32; SCALE in rad/s, m/s^2 or uT per count; ENDIAN le|be.
 *
 * Sample assembly: frames with a sequence counter are grouped by counter value; a group is
 * emitted when every mapped sensor has arrived or a frame with another counter value arrives.
 * Frames without a counter: a sample is emitted at each gyro frame with the latest acc/mag
 * received since the previous sample. Error, RTR and FD frames, DLC > 8 and frames shorter than
 * their mapping are dropped and counted (stats.dropped; DLC > 8 also in stats.bad_length).
 */
#ifndef OM_CAN_H
#define OM_CAN_H

#include "om_port.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OM_CAN_F_EXT 0x01u /**< 29-bit identifier */
#define OM_CAN_F_RTR 0x02u /**< remote transmission request */
#define OM_CAN_F_ERR 0x04u /**< error frame */
#define OM_CAN_F_FD  0x08u /**< CAN FD frame (not decoded) */

/** One received CAN frame. dlc is as received (a broken source may report > 8); at most 8
 *  data bytes are stored. */
typedef struct om_can_frame {
    uint32_t id;
    uint8_t flags;
    uint8_t dlc;
    uint8_t data[8];
} om_can_frame;

#define OM_CAN_SEQ 3 /**< om_can_field.sensor value of a sequence counter */
enum { OM_CAN_I8, OM_CAN_U8, OM_CAN_I16, OM_CAN_U16, OM_CAN_I32, OM_CAN_F32 };

/** One mapped value. */
typedef struct om_can_field {
    uint32_t id;
    uint8_t ext;     /**< 1 = 29-bit ID */
    uint8_t sensor;  /**< OM_PORT_GYRO/ACC/MAG or OM_CAN_SEQ */
    uint8_t axis;    /**< 0..2 */
    uint8_t offset;  /**< first byte */
    uint8_t type;    /**< OM_CAN_I8 ... */
    uint8_t big_endian;
    om_real scale;   /**< SI units per count (seq: ignored) */
} om_can_field;

#define OM_CAN_MAP_MAX 32
typedef struct om_can_map {
    om_can_field f[OM_CAN_MAP_MAX];
    uint8_t n;
} om_can_map;

/** @brief Empty mapping. */
void om_can_map_clear(om_can_map *m);
/** @brief The documented default mapping (IDs base..base+2, 11-bit unless base > 0x7FF).
 *  @param scale SI units per count for gyro, acc, mag. @return OM_OK or OM_E_ARG */
om_status om_can_map_default(om_can_map *m, uint32_t base_id, const om_real scale[OM_PORT_NSENS]) OM_WARN_UNUSED;
/** @brief Adds one mapping-file line (comments/blank lines are accepted and ignored).
 *  @param why set to a short constant reason on error
 *  @return OM_OK, OM_E_FRAME (syntax), OM_E_RANGE (value out of range / map full), OM_E_ARG */
om_status om_can_map_parse_line(om_can_map *m, const char *line, size_t len, const char **why) OM_WARN_UNUSED;
/** @brief Checks a complete mapping: gyro present, each sensor's three axes in one frame ID,
 *  bytes within 8. @return OM_OK or OM_E_ARG with why set */
om_status om_can_map_check(const om_can_map *m, const char **why) OM_WARN_UNUSED;

/** Decoder state (caller-owned; members private). */
typedef struct om_can_dec {
    om_can_map map;
    uint8_t mapped;      /* OM_HAS_* bits of the sensors the map provides */
    om_port_sample pend; /* group being assembled */
    uint8_t pend_seq, pend_has_seq;
    uint8_t last_seq, have_last_seq;
    om_port_sample out[2];
    uint8_t nout;
    om_port_stats st;
} om_can_dec;

/** @brief Initialises with a mapping (copied; checked). @return OM_OK or OM_E_ARG */
om_status om_can_init(om_can_dec *d, const om_can_map *m) OM_WARN_UNUSED;
/** @brief Feeds one frame received at t_us (tsrc says whose clock). Call om_can_pop() until it
 *  returns 0 before the next push. */
void om_can_push(om_can_dec *d, const om_can_frame *f, uint32_t t_us, uint8_t tsrc);
/** @brief Next complete sample. @return 1 (s filled) or 0 */
int om_can_pop(om_can_dec *d, om_port_sample *s);
/** @brief End of input: emits the group being assembled, if any (then pop). */
void om_can_flush(om_can_dec *d);
const om_port_stats *om_can_stats(const om_can_dec *d);

#ifdef __cplusplus
}
#endif
#endif /* OM_CAN_H */
