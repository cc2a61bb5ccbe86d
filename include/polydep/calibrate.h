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

/* ---- the fit's uncertainty: covariance and an ensemble of parameter sets (docs/tnm.md sec. 6) ----
 *
 * The covariance is that of the fit's own unknowns z (the bounded reparametrisation above) at a fitted
 * set: C = s^2 (J^T J)^-1 with J the Jacobian of the weighted relative residuals (the fit's forward
 * differences), s^2 = |r|^2 / (n - p) the residual variance (no measurement errors are given, so the
 * misfit stands in for them), and (J^T J)^-1 from gsl_multifit_nlinear_covar (rank-revealing QR; directions
 * the data do not determine get zero variance). A parameter that sits on one of its bounds (logistic within
 * PD_CALIB_ON_BOUND of 0 or 1, e.g. lambda_lock at 1.7 in the PA6 set) is held there: the data pushed it
 * against the bound, a normal law in z would not describe it. Bates & Watts, "Nonlinear Regression Analysis
 * and Its Applications" (1988) sec. 2.3 (linear approximation inference regions). */
#define PD_CALIB_ON_BOUND 1e-3

typedef struct pd_calib_covar {
    int np;                                       /* free unknowns (fitted, not on a bound) */
    int idx[PD_CAL_N_PARAMS];                     /* the parameter of each free unknown */
    int on_bound[PD_CAL_N_PARAMS];                /* per parameter: 1 fitted but held on its bound */
    double z[PD_CAL_N_PARAMS];                    /* the free unknowns at the fitted set */
    double cov[PD_CAL_N_PARAMS][PD_CAL_N_PARAMS]; /* covariance of z (np x np) */
    double s2;                                    /* residual variance */
    int dof;                                      /* residuals - free unknowns */
    double rel_sd[PD_CAL_N_PARAMS];               /* per parameter: sd of p / p (delta method), 0 if held */
} pd_calib_covar;

/* Covariance of the fit of `opt` (same start, points and options as pd_calibrate) at `fitted`. */
pd_status pd_calib_covariance(const pd_tnm_params *start, const pd_tnm_params *fitted, const pd_calib_point *pts,
                              size_t n, const pd_calib_options *opt, pd_calib_covar *cv, pd_error *err);

/* n_members draws z ~ N(cv->z, cv->cov) (gsl_rng mt19937 seeded with seed, so the same seed gives the same
 * members), into z_out[n_members * cv->np]. */
pd_status pd_calib_draw_z(const pd_calib_covar *cv, int n_members, unsigned long seed, double *z_out, pd_error *err);

/* The parameter sets of those draws (members[n_members]): `fitted` with each free unknown replaced,
 * through the same bounded map as the fit (so every member honours the bounds and mu_Bf <= mu_Bi,
 * tau_hat_A <= tau_hat_B). */
pd_status pd_calib_ensemble(const pd_tnm_params *start, const pd_tnm_params *fitted, const pd_calib_options *opt,
                            const pd_calib_covar *cv, int n_members, unsigned long seed, pd_tnm_params *members,
                            pd_error *err);

#endif
