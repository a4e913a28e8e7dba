/**
 * @file om_quest.h
 * @brief QUEST (Shuster & Oh 1981): attitude from weighted vector pairs (Wahba's problem).
 *
 * Davenport's K (Bar-Itzhack 1996 eqs. 13-15) of the attitude profile matrix B; its largest
 * eigenvalue by Newton-Raphson on the characteristic polynomial (capped, with a
 * repeated-squaring power method as fallback), the eigenvector by Shuster's formula, and
 * Shuster's sequential rotations near 180 deg. om_quest_solve is the one-shot solver;
 * om_quest_solve_b the core that REQUEST (om_request.h) runs on its recursive B.
 * A size build (-Os) runs the same method on K itself: the polynomial from tr K^k, Shuster's
 * vector of each turned frame as a column of adj(lambda I - K) (see om_quest.c).
 */
#ifndef OM_QUEST_H
#define OM_QUEST_H

#include "om_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** QUEST solver scratch (private): Shuster's characteristic-polynomial terms of one profile
 *  matrix. In the state, not on the stack, to bound the stack of an update. */
typedef struct om_quest_terms {
    om_real s[3][3];      /* S = B + B^T */
    om_vec3 z, sz;        /* z (paper eq. 15), S z */
    om_real sigma, kappa, delta; /* tr B, tr adj S, det S */
} om_quest_terms;

/**
 * One-shot QUEST: the attitude R (sensor-to-earth) best mapping b_i onto r_i in Wahba's
 * weighted least-squares sense. Vectors need not be unit (they are normalised); weights > 0.
 * @param n number of pairs (1..16)
 * @return OM_OK; OM_E_DEGENERATE for fewer than two independent directions (a single pair,
 *         parallel vectors), or a zero/non-finite vector; OM_E_ARG.
 * @param lambda_out optional: the largest eigenvalue of K (normalised weights: <= 1)
 */
om_status om_quest_solve(const om_vec3 *b, const om_vec3 *r, const om_real *w, int n, om_quat *q,
                         om_real *lambda_out) OM_WARN_UNUSED;

/** Davenport's K (paper eq. 14) of a profile matrix B, in scalar-first order: g(q) = q^T K q
 *  for q = (w, x, y, z) Hamilton sensor-to-earth. Exposed for tests and the reference. */
void om_quest_k_from_b(const om_mat3 *b, om_real k[4][4]);

/**
 * QUEST on a profile matrix B whose weights sum to ~1 (REQUEST's core).
 * @param lam0 Newton start (an upper bound of the largest eigenvalue: 1 for normalised weights)
 * @param max_iter Newton iteration cap
 * @param q_io in: the sign reference; out: the unit solution with that sign (on success)
 * @param lam_out the largest eigenvalue (on success)
 * @param axis in/out: the earth-frame 180 deg turn the solution is computed in (-1 none, 0..2
 *        about x, y, z); kept while it works, re-chosen near 180 deg in the turned frame
 * @param t solver scratch (not used by the size build, which keeps K on the stack)
 * @return -1 degenerate (nothing written); else bit 0: lambda from the squaring fallback,
 *         bit 1: the turn changed
 */
int om_quest_solve_b(const om_mat3 *b, om_real lam0, int max_iter, om_quat *q_io, om_real *lam_out, int *axis,
                     om_quest_terms *t);

#ifdef __cplusplus
}
#endif
#endif /* OM_QUEST_H */
