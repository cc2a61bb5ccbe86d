/* calibrate.h — fit chosen TNM parameters to uniaxial stress-strain data at several rates with GSL's
 * nonlinear least squares (gsl_multifit_nlinear, trust region Levenberg-Marquardt, finite-difference
 * Jacobian), honouring bounds by a bounded reparametrisation:
 *   every fitted parameter p = lo + (hi - lo) s(z) (linear, when lo = 0) or ln p = ln lo + (ln hi - ln lo) s(z)
 *   with s the logistic function, so lo <= p <= hi for any z; and mu_Bf <= mu_Bi, tau_hat_A <= tau_hat_B
 *   hold by construction (the partner's current value caps the bound).
 * Residuals are relative, (sigma_model - sigma_data) / |sigma_data| times the point weight; optionally
 * a small-strain Young's modulus target. The model curves are computed with the uniaxial-stress driver
 * (tnm_driver.h), isothermal, from the virgin state, one monotonic ramp per (rate, sign) curve.
 * The library does not touch GSL's error handler; the caller (a main) turns it off. */
#ifndef PD_CALIBRATE_H
#define PD_CALIBRATE_H
#include <stddef.h>
#include "polydep/status.h"
#include "polydep/tnm.h"

typedef enum pd_calib_param {
    PD_CAL_MU_A,
    PD_CAL_LAMBDA_LOCK,
    PD_CAL_KAPPA,
    PD_CAL_TAU_HAT_A,
    PD_CAL_A,
    PD_CAL_M_A,
    PD_CAL_MU_BI,
    PD_CAL_MU_BF,
    PD_CAL_BETA,
    PD_CAL_TAU_HAT_B,
    PD_CAL_M_B,
    PD_CAL_MU_C,
    PD_CAL_Q,
    PD_CAL_N_PARAMS
} pd_calib_param;

/* The material-file names ("mu_a", "tau_hat_b", ...). */
const char *pd_calib_param_name(pd_calib_param k);
pd_status pd_calib_param_from_name(const char *name, pd_calib_param *k, pd_error *err);
double pd_calib_param_get(const pd_tnm_params *p, pd_calib_param k);
void pd_calib_param_set(pd_tnm_params *p, pd_calib_param k, double v);

/* One data point: true stress (compression < 0) at a true strain, or, when strain_lo != strain_hi, the
 * peak (largest |stress|) over that strain window, in uniaxial stress at constant true strain rate. */
typedef struct pd_calib_point {
    double rate_per_s;
    double strain_lo, strain_hi;
    double stress_pa;
    double weight; /* 0 is taken as 1 */
} pd_calib_point;

typedef struct pd_calib_options {
    int fit[PD_CAL_N_PARAMS];   /* 1: fit this parameter */
    double lo[PD_CAL_N_PARAMS]; /* bounds; lo = hi = 0: default (start / 20 .. start * 20, */
    double hi[PD_CAL_N_PARAMS]; /*   m in 1..100, lambda_lock 1.05..20, a and q 0..2) */
    double modulus_target_pa;   /* small-strain Young's modulus target (0: none) */
    double modulus_weight;      /* its weight (0: 1) */
    double max_dstrain;         /* simulation strain step (0: 1e-3) */
    int max_iter;               /* 0: 200 */
} pd_calib_options;

#define PD_CALIB_MAX_CURVES 32

typedef struct pd_calib_curve {
    double rate_per_s;
    int sign; /* -1 compression, +1 tension */
    int n_points;
    double r2;        /* 1 - SS_res / SS_tot over the curve's points (NaN if < 2 points or no spread) */
    double worst_rel; /* max |model - data| / |data| */
    double worst_abs_pa;
} pd_calib_curve;

typedef struct pd_calib_result {
    pd_tnm_params fitted;
    int n_curves;
    pd_calib_curve curve[PD_CALIB_MAX_CURVES];
    double r2_all; /* over all points */
    double worst_rel_all;
    double modulus_pa; /* small-strain Young's modulus of the fitted set */
    int iterations;
    int converged;               /* 0: stopped at max_iter or without progress (the result is still the best found) */
    double cost_start, cost_end; /* half the sum of squared residuals */
} pd_calib_result;

/* Model values at the data points (model_pa[n]) for parameters p. */
pd_status pd_calib_predict(const pd_tnm_params *p, const pd_calib_point *pts, size_t n, double max_dstrain,
                           double *model_pa, pd_error *err);

/* Fit. model_pa (n, may be NULL) receives the fitted model's values at the points. */
pd_status pd_calibrate(const pd_tnm_params *start, const pd_calib_point *pts, size_t n, const pd_calib_options *opt,
                       pd_calib_result *res, double *model_pa, pd_error *err);

#endif
