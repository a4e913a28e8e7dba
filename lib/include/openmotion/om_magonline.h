/**
 * @file om_magonline.h
 * @brief Recursive on-board magnetometer calibration from normal use (no procedure): hard
 *        iron, and soft iron once the orientations cover enough of the sphere, with a
 *        quality measure and safeguards against transient disturbances.
 *
 * Memory: a fixed set of OM_MAGONLINE_BUCKETS direction buckets (a cube map of the corrected
 * field direction, 6 faces x 4 x 4 cells). Each bucket keeps a running mean of the raw
 * readings that fell in it: plain mean for the first cfg.bucket_n readings, then an
 * exponential mean with weight 1/bucket_n (slow forgetting: old data fades, one transient
 * reading moves a bucket by 1/bucket_n of its error at most).
 *
 * Fits (every cfg.fit_every accepted readings, on the bucket means):
 * - coverage >= cfg.min_coverage_hard: hard iron only, a linear sphere fit in the space of
 *   the current soft-iron matrix (|K (h - b)|^2 = F^2, linear in K b and F^2 - |K b|^2);
 * - coverage >= cfg.min_coverage_soft and all six cube faces visited: hard and soft iron by
 *   om_magcal_solve() (TWOSTEP + maximum likelihood) on the bucket means.
 * A bucket whose residual under the candidate exceeds cfg.outlier_rel x F is emptied and the
 * fit is redone once (a bucket spoiled by a disturbance is forgotten).
 *
 * Commit rule (quality): a candidate replaces the committed calibration only if, on the
 * current bucket means, its relative residual RMS(|K (h - b)| - F) / F is lower than the
 * committed one's by the factor (1 - cfg.improve); so data that a disturbance corrupted (and
 * that fits worse) can never displace a better calibration.
 *
 * A candidate must also explain the data (relative residual <= cfg.max_resid_rel) and its
 * own view of the data must cover cfg.min_coverage_hard of the sphere (directions taken
 * about the candidate's centre, so that a small cap of data cannot pass for coverage).
 *
 * Gate: once a calibration is committed, a reading whose |K (h - b)| deviates from F by more
 * than cfg.gate_rel x F is not learned from (a magnet nearby, a motor current) and is
 * counted; om_magonline_apply() still corrects it (the filter's own disturbance gate decides).
 * cfg.relearn_n consecutive gated readings are no longer a transient: the iron changed, and
 * learning restarts (buckets cleared, gate off until the next commit).
 *
 * Firmware loop:
 * @code
 *   st = om_magonline_update(&mc, s.mag_ut);     // raw reading, when OM_HAS_MAG
 *   st = om_magonline_apply(&mc, &s);           // corrected, or mag withheld until calibrated
 *   st = om_cgo_update(&att, &s);
 * @endcode
 */
#ifndef OM_MAGONLINE_H
#define OM_MAGONLINE_H

#include "om_types.h"
#include "om_calib.h"
#include "om_magcal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define OM_MAGONLINE_CELLS 4
#define OM_MAGONLINE_BUCKETS (6 * OM_MAGONLINE_CELLS * OM_MAGONLINE_CELLS)

typedef struct om_magonline_config {
    om_real bucket_n;          /**< readings averaged per bucket before exponential forgetting, >= 1. Default 32 */
    om_real min_coverage_hard; /**< fraction of buckets needed for a hard-iron fit. Default 0.15 */
    om_real min_coverage_soft; /**< fraction needed for a soft-iron fit (plus all 6 faces). Default 0.4 */
    om_real gate_rel;          /**< learn only readings with ||K(h-b)| - F| <= gate_rel F. Default 0.15 */
    om_real outlier_rel;       /**< bucket residual that empties the bucket at fit time, x F. Default 0.1 */
    om_real improve;           /**< relative residual improvement needed to commit. Default 0.05 */
    uint32_t fit_every;        /**< accepted readings between fit attempts, >= 1. Default 100 */
    om_real max_resid_rel;     /**< a candidate with RMS(|K(h-b)| - F) / F above this is refused. Default 0.05 */
    om_real min_field;         /**< plausible |corrected| range, raw unit (uT: the earth's field is 22-67 uT
                                    anywhere); fits outside are refused, and before the first commit
                                    readings within min_field / 2 of the running centre are not
                                    bucketed (their direction is noise). Default 10 */
    om_real max_field;         /**< see min_field. Default 200 */
    uint32_t relearn_n;        /**< this many consecutive gated readings mean the sensor's iron changed
                                    (e.g. a magnet attached): buckets are cleared and learning restarts
                                    without the gate, the old correction stays applied meanwhile. Default 3000 */
    int pass_uncalibrated;     /**< 1: om_magonline_apply() passes raw readings before the first
                                    commit; 0: it withholds them (filter runs 6D). Default 0 */
} om_magonline_config;

#define OM_MAGONLINE_CONFIG_DEFAULT \
    { OM_R(32.0), OM_R(0.15), OM_R(0.4), OM_R(0.15), OM_R(0.1), OM_R(0.05), 100u, OM_R(0.05), OM_R(10.0), OM_R(200.0), 3000u, 0 }

/** Quality of the committed calibration. */
typedef struct om_magonline_quality {
    int committed;            /**< 0 none yet, 1 hard iron, 2 hard + soft iron */
    om_real coverage;         /**< fraction of buckets filled now (0..1) */
    int faces;                /**< cube faces visited now (0..6) */
    om_real residual_rel;     /**< committed calibration's RMS(|K(h-b)| - F) / F on the buckets now */
    om_real field;            /**< F, raw unit */
    uint32_t accepted, gated, rejected, fits, commits, relearns;
} om_magonline_quality;

/** State (private; caller-owned: 4232 B in float on 32-bit targets, see `make size`). It
 *  holds every temporary of the fits too (the refit's matrices, the candidate, the solver's
 *  workspace), so that om_magonline_update() runs in a small bounded stack (<= 512 B on
 *  Cortex-M4F through its whole call graph, the refit included; `make size`). */
typedef struct om_magonline {
    /* scalars and small members first: short offsets from the state pointer (smaller code) */
    om_magonline_config cfg;
    om_calib_sensor cal;       /* committed */
    om_real field;
    int committed;
    int gating;                /* gate readings on the committed calibration (off while relearning) */
    uint32_t gated_run;        /* consecutive gated readings */
    om_vec3 center;            /* bucketing centre before a commit: running mean of raw */
    om_real center_n;
    uint32_t since_fit, accepted, gated, rejected, fits, commits, relearns;
    om_calib_sensor cand;      /* the fit's candidate */
    om_magcal_config mcfg;     /* the soft-iron solve's settings */
    om_vec3 pts[OM_MAGONLINE_BUCKETS];
    om_real cnt[OM_MAGONLINE_BUCKETS];
    om_vec3 tmp[OM_MAGONLINE_BUCKETS];  /* the filled buckets, compacted for om_magcal; rebucketing scratch */
    om_real tcnt[OM_MAGONLINE_BUCKETS]; /* scratch: rebucketing, candidate coverage, hard-iron normal equations */
    om_magcal_result res;      /* the soft-iron solve's result */
    om_magcal ws;
} om_magonline;

/** @return OM_OK, OM_E_ARG (bad config). */
om_status om_magonline_init(om_magonline *m, const om_magonline_config *cfg) OM_WARN_UNUSED;
/** Forget everything (keeps the configuration). */
void om_magonline_reset(om_magonline *m);
/**
 * Learn from one raw reading.
 * @return OM_OK (learned; a fit may have run), OM_PARTIAL (gated: inconsistent with the
 *         committed calibration, not learned), OM_E_INPUT (non-finite, zero, or |raw| >= 1e6,
 *         a fault rather than a field), OM_E_ARG.
 */
om_status om_magonline_update(om_magonline *m, om_vec3 raw) OM_WARN_UNUSED;
/** Committed correction. @return OM_OK, OM_E_NODATA (nothing committed yet; *cal = identity). */
om_status om_magonline_get(const om_magonline *m, om_calib_sensor *cal) OM_WARN_UNUSED;
/** Seed a committed calibration (e.g. from flash or a batch calibration), with the field F
 *  it normalises to. @return OM_OK, OM_E_ARG, OM_E_RANGE (invalid correction). */
om_status om_magonline_set(om_magonline *m, const om_calib_sensor *cal, om_real field) OM_WARN_UNUSED;
/** Correct s->mag_ut in place with the committed calibration (if OM_HAS_MAG). Before the
 *  first commit the reading is passed raw or withheld (OM_HAS_MAG cleared), per
 *  cfg.pass_uncalibrated. @return OM_OK, OM_E_NODATA (not calibrated yet), OM_E_ARG. */
om_status om_magonline_apply(const om_magonline *m, om_imu_sample *s) OM_WARN_UNUSED;
void om_magonline_get_quality(const om_magonline *m, om_magonline_quality *q);

#ifdef __cplusplus
}
#endif
#endif /* OM_MAGONLINE_H */
