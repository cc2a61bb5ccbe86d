/* tnm_driver.h — a TNM material point under uniaxial stress (tension or compression along z, zero
 * lateral stress) or under a prescribed principal strain path: the engine of `polydep stress-strain`,
 * of `polydep calibrate` and of the TNM tests. Axes (r, z, theta) as in tnm.h; SI units; true
 * (logarithmic) strains. */
#ifndef PD_TNM_DRIVER_H
#define PD_TNM_DRIVER_H
#include "polydep/status.h"
#include "polydep/tnm.h"

/* A uniaxial material point: the TNM state plus the kinematics it has reached. */
typedef struct pd_tnm_point {
    pd_tnm_state state;
    double ax_log_strain;  /* axial true strain (z) */
    double lat_log_strain; /* lateral true strain (r = theta) */
    double time_s;
    double sigma_pa[9]; /* Cauchy stress after the last step */
    double lat_ratio;   /* last d(lateral)/d(axial), the next step's initial guess */
} pd_tnm_point;

/* Virgin, stress-free point. */
void pd_tnm_point_init(const pd_tnm_params *p, pd_tnm_point *pt);

/* Advance to axial true strain ax_log_strain over dt_s, solving the lateral strain so that the lateral
 * stress vanishes (to 1e-10 of the bulk modulus). On failure pt is unchanged. */
pd_status pd_tnm_uniaxial_step(const pd_tnm_params *p, pd_tnm_point *pt, double ax_log_strain, double dt_s,
                               pd_error *err);

/* Advance over dt_s holding the axial true stress at sigma_zz_pa (zero lateral stress): the axial strain
 * is solved by a secant iteration (to 1e-10 of the bulk modulus). Used for recovery at zero stress. */
pd_status pd_tnm_uniaxial_stress_step(const pd_tnm_params *p, pd_tnm_point *pt, double sigma_zz_pa, double dt_s,
                                      pd_error *err);

/* One recorded state of a driven material point (SI; compression negative). */
typedef struct pd_tnm_sample {
    double time_s;
    double strain_zz, strain_rr;     /* axial and lateral true strains (rr = theta-theta) */
    double sigma_zz_pa, sigma_rr_pa; /* axial and lateral true stress */
    double mu_b_pa;                  /* current shear modulus of network B */
    double dissipated_j_m3;          /* viscoplastic dissipation so far */
    double fv_a_zz, fv_b_zz;         /* axial viscoplastic stretch of networks A and B */
} pd_tnm_sample;

/* Called after every step; a non-zero return stops the run with PD_ECANCELED. */
typedef int (*pd_tnm_sample_fn)(void *ctx, const pd_tnm_sample *s);

/* A uniaxial-stress test program: ramp at constant true strain rate to strain_to (tension > 0,
 * compression < 0), then hold the strain for hold_s (relaxation; 0: none), then unload at the same
 * rate to zero axial stress (unload != 0), then hold at zero stress for recover_s (recovery; 0: none).
 * Ramps take steps of at most max_dstrain (0: 2e-4); holds take hold_steps_per_decade (0: 100)
 * geometrically growing time steps per decade, from 1e-6 of the hold time. */
typedef struct pd_tnm_program {
    double rate_per_s;
    double strain_to;
    double hold_s;
    int unload;
    double recover_s;
    double max_dstrain;
    int hold_steps_per_decade;
} pd_tnm_program;

pd_status pd_tnm_run_uniaxial(const pd_tnm_params *p, const pd_tnm_program *prog, pd_tnm_sample_fn fn, void *ctx,
                              pd_error *err);

/* A strain path through n points (t[i], eps[3i..3i+2] = principal true strains rr, zz, theta-theta),
 * starting from the virgin state at the first point (which must be time 0 and zero strain, or is
 * prepended as such). uniaxial != 0: only eps_zz is prescribed, the lateral strains are solved for
 * zero lateral stress; otherwise all three are prescribed (F diagonal). Between points the strains
 * are interpolated linearly in time, in steps of at most max_dstrain (0: 2e-4). */
pd_status pd_tnm_run_path(const pd_tnm_params *p, const double *t, const double *eps, size_t n, int uniaxial,
                          double max_dstrain, pd_tnm_sample_fn fn, void *ctx, pd_error *err);

#endif
