/**
 * @file om_rng.h
 * @brief Small deterministic, seedable pseudo-random generator for the library's Monte-Carlo
 *        filters (the particle filter): 32-bit draws, uniform om_real in [0, 1), standard normal.
 *
 * Generator: xoshiro128** 1.1 (D. Blackman, S. Vigna, "Scrambled linear pseudorandom number
 * generators", ACM TOMS 47(4), 2021). 128-bit state, period 2^128 - 1, 32-bit output; it passes
 * BigCrush and PractRand (to the sizes its authors tested) and uses only 32-bit shifts, rotations and
 * one multiply-by-constant family, so it is cheap on a Cortex-M. The seed is expanded with SplitMix64
 * (Steele, Lea, Flood 2014), which never yields the forbidden all-zero state. It is NOT a
 * cryptographic generator.
 *
 * Normal deviates: the ziggurat method with 128 layers (Marsaglia & Tsang 2000) in Doornik's
 * form (2005, "An improved ziggurat method to generate normal random samples"): the layer index and
 * the uniform come from disjoint bits of one 32-bit draw (no index/value correlation), the tail
 * (|x| > 3.4426) is sampled exactly by Marsaglia's 1964 exponential method. 97.2 % of calls
 * cost one 32-bit draw and a multiply. The uniform inside uses 24 bits, so in the float build the
 * normal's resolution is 2^-23 of the layer width (about 1e-7 near 0).
 * Built for size (-Os, __OPTIMIZE_SIZE__): the polar method of Marsaglia & Bray (1964) instead,
 * exact too, about 700 bytes less flash on a Cortex-M4F (no 516-byte layer table), but a
 * log, a square root and a division per deviate (2.55 32-bit draws on average) and a different
 * stream from the speed build's for the same seed.
 *
 * Uniform: 24 random bits times 2^-24 in the float build (every float in [0, 1) with that spacing),
 * 32 bits times 2^-32 in the double build; never returns 1.
 *
 * Same seed => same stream on every platform and in both om_real builds (the 32-bit stream is
 * integer arithmetic; the float and double builds' deviates differ only by rounding); the normal
 * deviates of a size build and a speed build differ (see above), the 32-bit and uniform ones do not.
 * State: 16 bytes, caller-owned, no globals.
 */
#ifndef OM_RNG_H
#define OM_RNG_H

#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Generator state (private): xoshiro128** words. */
typedef struct om_rng {
    uint32_t s[4];
} om_rng;

/** @brief Seed the generator (any 64-bit value, 0 included) via SplitMix64. */
void om_rng_seed(om_rng *r, uint64_t seed);
/** @brief Next 32 uniformly distributed bits (xoshiro128**). */
uint32_t om_rng_u32(om_rng *r);
/** @brief Uniform deviate in [0, 1). */
om_real om_rng_uniform(om_rng *r);
/** @brief Standard normal deviate N(0, 1) (ziggurat; polar method in size builds). */
om_real om_rng_normal(om_rng *r);
/** @brief n standard normal deviates into out[0..n-1]; the same stream as n om_rng_normal calls. */
void om_rng_normal_n(om_rng *r, om_real *out, size_t n);

#ifdef __cplusplus
}
#endif
#endif /* OM_RNG_H */
