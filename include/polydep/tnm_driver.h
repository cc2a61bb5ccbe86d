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
    double sigma_pa[9];    /* Cauchy stress after the last step */
    double lat_ratio;      /* last d(lateral)/d(axial), the next step's initial guess */
} pd_tnm_point;

/* Virgin, stress-free point. */
void pd_tnm_point_init(const pd_tnm_params *p, pd_tnm_point *pt);

/* Advance to axial true strain ax_log_strain over dt_s, solving the lateral strain so that the lateral
 * stress vanishes (to 1e-10 of the bulk modulus). On failure pt is unchanged. */
pd_status pd_tnm_uniaxial_step(const pd_tnm_params *p, pd_tnm_point *pt, double ax_log_strain,
                               double dt_s, pd_error *err);

/* Advance over dt_s holding the axial true stress at sigma_zz_pa (zero lateral stress): the axial strain
 * is solved by a secant iteration (to 1e-10 of the bulk modulus). Used for recovery at zero stress. */
pd_status pd_tnm_uniaxial_stress_step(const pd_tnm_params *p, pd_tnm_point *pt, double sigma_zz_pa,
                                      double dt_s, pd_error *err);

#endif
