/* critvel.h — "what do I need to make it stick?": the lowest value of a control variable (impact
 * velocity, inlet pressure) at which a response (eta, penetration, impact velocity) first reaches a
 * threshold, by bracketing and Brent's method (gsl_root_fsolver_brent), over a response given as a
 * callback, so the same search runs on cached values, interpolated values or direct solves.
 *
 * Method (docs/critical-velocity.md). The response is sampled upward from x_lo in steps of step until
 * it first reaches the threshold (y(x) >= threshold); the last sample below and the first at or above
 * form the bracket, which Brent's method (Brent 1973, "Algorithms for Minimization without
 * Derivatives", ch. 4; GSL's gsl_root_fsolver_brent) then narrows to tol. Nothing assumes smoothness:
 * on a step (element deletion makes eta jump) Brent converges to the step and the bracket that is left
 * is reported as the interval [bracket_lo, bracket_hi], inside which the crossing lies. Only the lowest
 * crossing is searched; the samples above it are not taken (a response that falls again above it, e.g.
 * eta past perforation, is the window's upper limit, searched as a separate crossing).
 *
 * Every evaluation is kept (x, y) in call order, so an answer can show the values it rests on.
 * Units: whatever the callback uses (m/s, Pa); SI at the library's edges. Re-entrant, no global state;
 * the library does not touch GSL's error handler (the callback never hands GSL a non-finite value). */
#ifndef PD_CRITVEL_H
#define PD_CRITVEL_H
#include <stddef.h>
#include "polydep/status.h"
#include "polydep/nozzle.h"
#include "polydep/psd.h"

/* The response at x (eta at a velocity, impact velocity at a pressure ...). A non-OK status stops the
 * search and is returned with its message. */
typedef pd_status (*pd_critvel_fn)(void *ctx, double x, double *y, pd_error *err);

typedef struct pd_critvel_options {
    double x_lo, x_hi; /* search range; the sampling starts at x_lo */
    double step;       /* sampling step (> 0); the last sample is x_hi */
    double tol;        /* Brent stops when the bracket is narrower than this (> 0) */
    int max_evals;     /* cap on evaluations, <= PD_CRITVEL_MAX_EVALS (0: the cap) */
} pd_critvel_options;

#define PD_CRITVEL_MAX_EVALS 64

typedef enum pd_critvel_outcome {
    PD_CRITVEL_FOUND,       /* a crossing inside the range: bracket_lo < x_crit <= bracket_hi */
    PD_CRITVEL_BELOW_RANGE, /* the response already reaches the threshold at x_lo */
    PD_CRITVEL_ABOVE_RANGE  /* the response stays below the threshold up to x_hi */
} pd_critvel_outcome;

typedef struct pd_critvel_result {
    pd_critvel_outcome outcome;
    double x_crit;                 /* FOUND: Brent's estimate; else NaN */
    double bracket_lo, bracket_hi; /* FOUND: y(lo) < threshold <= y(hi), hi - lo <= tol (or the cap hit) */
    double y_lo, y_hi;             /* the responses at the bracket's ends */
    double sample_lo, sample_hi;   /* FOUND: the sampling bracket (one step wide) before Brent */
    double sample_y_lo, sample_y_hi;
    int n_evals;
    double x[PD_CRITVEL_MAX_EVALS], y[PD_CRITVEL_MAX_EVALS]; /* every evaluation in call order */
} pd_critvel_result;

/* "found", "below_range", "above_range". */
const char *pd_critvel_outcome_str(pd_critvel_outcome o);

/* Lowest x in [x_lo, x_hi] at which fn(x) >= threshold. PD_EINVAL for a bad range, step or tol;
 * the callback's status when it fails. */
pd_status pd_critvel_find(pd_critvel_fn fn, void *ctx, double threshold, const pd_critvel_options *opt,
                          pd_critvel_result *res, pd_error *err);

/* Interval of the critical value from an interval of the response at it: the crossing moves by
 * dy / slope, with the slope the secant of the samples around the bracket (docs/critical-velocity.md
 * sec. 3). y_half_lo/hi >= 0 are how far the response may lie below/above its value; *x_lo_out <=
 * x_crit <= *x_hi_out. An upper response bound moves the crossing down. PD_EINVAL without a FOUND
 * result or a non-positive slope. */
pd_status pd_critvel_interval(const pd_critvel_result *res, double y_half_lo, double y_half_hi, double *x_lo_out,
                              double *x_hi_out, pd_error *err);

/* The lowest inlet stagnation pressure (Pa, absolute) at which the nozzle model (nozzle.h) gives the
 * particle of `in` (gas, temperature, geometry, stand-off, particle; in->p0_pa is ignored) an impact
 * velocity of at least velocity_m_s, searched over [p_lo_pa, p_hi_pa] in steps of step_pa to within
 * tol_pa. res->x are pressures, res->y impact velocities. */
pd_status pd_critvel_pressure(const pd_nozzle_input *in, double velocity_m_s, double p_lo_pa, double p_hi_pa,
                              double step_pa, double tol_pa, pd_critvel_result *res, pd_error *err);

/* ---- a powder: the velocities at which given mass fractions deposit (docs/critical-velocity.md sec. 5) ----
 *
 * The mass fraction that deposits at v, F(v), is the mass share of the sizes whose response reaches the
 * threshold at v. Each of the n equal-mass nodes of a size distribution (psd.h: node k is the mass median of
 * its slice) gets its critical velocity by pd_critvel_find over fn at its diameter; with them sorted ascending,
 * F(v_(k)) = (k - 1/2) / n exactly when the critical velocity changes monotonically with size (the sizes that
 * deposit at v_(k) are then those on one side of node k's median), and F is taken linear between the node
 * velocities. F is monotone, so the velocity of a fraction q is its inverse: v_q = v_(k) + (t - k)(v_(k+1) -
 * v_(k)) with t = q n + 1/2, k = floor(t); outside [1/(2n), 1 - 1/(2n)] the end node's velocity. A node whose
 * crossing lies outside the searched range makes the fractions that rest on it BELOW_RANGE / ABOVE_RANGE. */

#define PD_CRITVEL_FRACTIONS_MAX 8
#define PD_CRITVEL_POWDER_NODES 9 /* the default: odd, so the middle node is the D50 and v_50 falls on it */

/* The response at velocity x for a particle of diameter_m (eta from the cache, from solves ...). */
typedef pd_status (*pd_critvel_size_fn)(void *ctx, double diameter_m, double x, double *y, pd_error *err);

typedef struct pd_critvel_powder_result {
    size_t n_nodes, n_fractions;
    pd_critvel_outcome node_outcome[PD_PSD_MAX_NODES];
    double node_x_crit[PD_PSD_MAX_NODES]; /* FOUND: the node's critical value; else NaN */
    int node_evals[PD_PSD_MAX_NODES];     /* the evaluations of each node's search */
    double fraction[PD_CRITVEL_FRACTIONS_MAX];
    pd_critvel_outcome fraction_outcome[PD_CRITVEL_FRACTIONS_MAX];
    double fraction_x[PD_CRITVEL_FRACTIONS_MAX]; /* FOUND: v_q; else NaN */
} pd_critvel_powder_result;

/* The critical value of each of nodes[0..n) (1 <= n <= PD_PSD_MAX_NODES) by pd_critvel_find(fn at the node's
 * diameter, threshold, opt), then the value at which each mass fraction q[0..nq) (0 < q < 1, 1 <= nq <=
 * PD_CRITVEL_FRACTIONS_MAX) deposits, as above. PD_EINVAL for bad n, nq or q; the search's status when a
 * node's search fails (res then holds nothing). */
pd_status pd_critvel_powder(pd_critvel_size_fn fn, void *ctx, double threshold, const pd_critvel_options *opt,
                            const pd_psd_node *nodes, size_t n, const double *q, size_t nq,
                            pd_critvel_powder_result *res, pd_error *err);

#endif
