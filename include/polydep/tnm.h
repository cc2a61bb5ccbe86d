/* tnm.h — Bergström's Three Network Model (TNM) of a glassy/semicrystalline polymer at one material point.
 *
 * CONTRACT (fixed so the impact solver can be written against it; the owner of solver/tnm.c fills in the
 * parameter struct and may add functions, but keeps these names and meanings):
 *   - tensors are 3x3, row-major, double[9]; in the axisymmetric solver the axes are (r, z, theta), so
 *     index 0 = rr, 1 = rz, 3 = zr, 4 = zz, 8 = theta-theta and 2, 5, 6, 7 are zero;
 *   - units are SI (Pa, s, J/m^3);
 *   - pd_tnm_update advances the state from the previous step to the total deformation gradient f over
 *     dt_s, returns the Cauchy stress, and adds the viscoplastic dissipation of the step (per unit
 *     reference volume) to s->dissipated_j_m3;
 *   - pd_tnm_update_axi is the same operation for the block form above, cheaper.
 * Equations: research/tnm.md section 1; the implicit update: section 3. */
#ifndef PD_TNM_H
#define PD_TNM_H
#include "polydep/status.h"

typedef struct pd_tnm_params pd_tnm_params; /* defined below by the TNM module */

typedef struct pd_tnm_state {
    double fv_a[9];         /* viscoplastic part of F in network A, det = 1 */
    double fv_b[9];         /* viscoplastic part of F in network B, det = 1 */
    double mu_b_pa;         /* current shear modulus of network B (softens with A's flow) */
    double dissipated_j_m3; /* viscoplastic dissipation so far, per unit reference volume */
} pd_tnm_state;

/* Stress-free virgin state: Fv = I, mu_B = mu_Bi. */
void pd_tnm_state_init(const pd_tnm_params *p, pd_tnm_state *s);

/* Full 3x3 kinematics (rotations included). */
pd_status pd_tnm_update(const pd_tnm_params *p, const double f[9], double dt_s, pd_tnm_state *s,
                        double sigma_pa[9]);

/* Axisymmetric block form (see the contract above). */
pd_status pd_tnm_update_axi(const pd_tnm_params *p, const double f[9], double dt_s, pd_tnm_state *s,
                            double sigma_pa[9]);

/* Longitudinal wave speed sqrt((K + 4/3 G)/rho) for the stable time step, with G the current tangent
 * shear stiffness estimate at deformation f (NULL: the undeformed, initial value). */
double pd_tnm_wave_speed_m_s(const pd_tnm_params *p, const pd_tnm_state *s, const double f[9],
                             double density_kg_m3);

#endif
