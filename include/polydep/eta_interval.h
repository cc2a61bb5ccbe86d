/* eta_interval.h — an interval around a computed eta, from named, computed parts, and the three-way
 * verdict it allows (docs/critical-velocity.md sec. 4).
 *
 * Parts (each optional; an answer names the ones it has):
 *   discretisation  |eta(next finer mesh level) - eta|, where both levels are solved;
 *   material        the lowest and highest eta of the ensemble members (parameter sets drawn from the
 *                   calibration's covariance, calibrate.h), solved at the same point;
 *   interpolation   the interpolation's own error estimate, where the answer is interpolated.
 * Combination: on each side the half-widths add in quadrature, as independent contributions with unit
 * sensitivity (JCGM 100:2008 "Guide to the expression of uncertainty in measurement", sec. 5.1.2):
 *   below = sqrt(d^2 + max(eta - m_lo, 0)^2 + i^2),  above = sqrt(d^2 + max(m_hi - eta, 0)^2 + i^2),
 * and the interval [eta - below, eta + above] clipped to [0, 1] (eta is a fraction of kinetic energy).
 * With 19 members the material range alone is a distribution-free 90 % range for the eta of one more set
 * drawn from the same law (order statistics: P(X in [X_(1), X_(N)]) = (N - 1)/(N + 1)).
 * With no part the interval is [eta, eta] and the verdict and probability are exactly the point ones. */
#ifndef PD_ETA_INTERVAL_H
#define PD_ETA_INTERVAL_H
#include "polydep/status.h"

/* 19 members: min..max is a 90 % range (see above); each member is one solve per point. */
#define PD_ETA_ENSEMBLE_MEMBERS 19
/* The seed of the ensemble's draws, fixed so a member is the same parameter set on every run. */
#define PD_ETA_ENSEMBLE_SEED 16ul

typedef struct pd_eta_parts {
    int has_discretisation;
    double discretisation; /* |eta_finer - eta| >= 0 */
    int has_material;
    double material_lo, material_hi; /* min and max eta of the members */
    int has_interpolation;
    double interpolation; /* half-width >= 0 */
} pd_eta_parts;

typedef enum pd_eta_verdict { PD_VERDICT_REBOUND, PD_VERDICT_DEPOSIT, PD_VERDICT_BORDERLINE } pd_eta_verdict;

/* [*lo, *hi] around eta from the parts. PD_EINVAL for a non-finite eta, a negative half-width or
 * material_lo > material_hi. */
pd_status pd_eta_interval(double eta, const pd_eta_parts *parts, double *lo, double *hi, pd_error *err);

/* deposit when the whole interval lies above the threshold (lo > threshold, as the point verdict
 * eta > threshold), rebound when it lies at or below it (hi <= threshold), borderline otherwise. */
pd_eta_verdict pd_eta_verdict_of(double lo, double hi, double threshold);
const char *pd_eta_verdict_str(pd_eta_verdict v); /* "deposit", "rebound", "borderline" */

/* The standard deviation the interval adds to the scatter of impacts: the half-width on the side of
 * the threshold divided by 1.645 (a two-sided 90 % normal range). 0 without parts. The deposition
 * probability Phi((eta - eta_c) / sqrt(w^2 + s^2)) then widens with the interval and equals the point
 * probability when s = 0. */
double pd_eta_interval_sd(double eta, double lo, double hi, double threshold);

#endif
