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
 *   - pd_tnm_update_axi is the same operation for the block form above, cheaper;
 *   - a state is created by pd_tnm_state_init and then only changed by the update functions.
 * Equations: docs/tnm.md; the implicit update: section 3. */
#ifndef PD_TNM_H
#define PD_TNM_H
#include "polydep/status.h"

typedef struct pd_tnm_params pd_tnm_params; /* defined below by the TNM module */

/* Where the bulk term kappa (J - 1) I goes (docs/tnm.md). All networks share J.
 *   PER_NETWORK: kappa in A, B and C (Bergstrom's book code, S1): total bulk modulus 3 kappa. Default.
 *   PAPER:       kappa in A and B, kappa / (1 + q) in C (the 2010 paper as coded by S2): (2 + 1/(1+q)) kappa.
 *   TOTAL:       kappa is the total bulk modulus; each network carries kappa / 3, so a network's own
 *                pressure (used in the flow resistance) is a third of the total pressure. */
typedef enum pd_tnm_kappa_mode {
    PD_TNM_KAPPA_PER_NETWORK = 0,
    PD_TNM_KAPPA_PAPER = 1,
    PD_TNM_KAPPA_TOTAL = 2
} pd_tnm_kappa_mode;

/* All TNM parameters, SI units (docs/tnm.md for the meanings). */
struct pd_tnm_params {
    double mu_a_pa;          /* initial shear modulus of network A */
    double lambda_lock;      /* locking chain stretch lambda_L (> 1), all networks */
    double kappa_pa;         /* bulk modulus parameter, see kappa_mode */
    double tau_hat_a_pa;     /* flow resistance of A */
    double a_pressure;       /* pressure dependence of the flow resistance (-) */
    double m_a;              /* flow exponent of A */
    double mu_bi_pa;         /* initial shear modulus of B */
    double mu_bf_pa;         /* final (fully softened) shear modulus of B, <= mu_bi_pa */
    double beta;             /* softening rate of mu_B with A's accumulated flow (-) */
    double tau_hat_b_pa;     /* flow resistance of B */
    double m_b;              /* flow exponent of B */
    double mu_c_pa;          /* shear modulus of network C */
    double q;                /* relative I2 contribution in network C (-) */
    double gamma_dot0_per_s; /* reference flow rate (1/s; the book errata) */
    pd_tnm_kappa_mode kappa_mode;
    /* Temperature factors (docs/tnm.md, tag [L]): off unless temperature_factors != 0.
     * Then mu_N *= max(0.01, 1 + (theta - theta0)/theta_hat) (theta_hat = 0: factor 1) and the flow
     * rates *= (theta/theta0)^n_temp. The material point is at temperature_k. */
    int temperature_factors;
    double temperature_k;
    double theta0_k;
    double theta_hat_k;
    double n_temp;
    /* Numerics, not physics: 0 (default) evaluates tan, exp, log and J^(-2/3) in the update by the fast
     * forms of docs/tnm.md sec. 2.1 (each within a few ulp of libm on its range); 1 calls libm everywhere,
     * the reference the fast forms are tested against. Results agree to ~1e-12 relative. */
    int exact_functions;
};

typedef struct pd_tnm_state {
    double fv_a[9];         /* viscoplastic part of F in network A, det = 1 */
    double fv_b[9];         /* viscoplastic part of F in network B, det = 1 */
    double mu_b_pa;         /* current shear modulus of network B (softens with A's flow) */
    double dissipated_j_m3; /* viscoplastic dissipation so far, per unit reference volume */
    double f_prev[9];       /* total F at the end of the last update (I initially): large increments
                             * are split into sub-steps interpolated in C = F^T F (objective) */
    double i1_a, i1_b;      /* I1* of A's and B's elastic parts at f_prev, kept by the axisymmetric update
                             * for pd_tnm_wave_speed_m_s; 0: not known (pd_tnm_state_init, the full path) */
} pd_tnm_state;

/* Stress-free virgin state: Fv = I, mu_B = mu_Bi. */
void pd_tnm_state_init(const pd_tnm_params *p, pd_tnm_state *s);

/* Full 3x3 kinematics (rotations included). */
pd_status pd_tnm_update(const pd_tnm_params *p, const double f[9], double dt_s, pd_tnm_state *s, double sigma_pa[9]);

/* Axisymmetric block form (see the contract above). */
pd_status pd_tnm_update_axi(const pd_tnm_params *p, const double f[9], double dt_s, pd_tnm_state *s,
                            double sigma_pa[9]);

/* Parameter sets. UHMWPE: Bergstrom & Bischoff 2010 Table 1 (docs/tnm.md). Book example:
 * sec. 2.2 (not a real material). PA6 provisional: the shipped schema/materials/pa6.json to 6 digits
 * (fitted by `polydep calibrate` to PROVISIONAL targets, not measured curves; docs/tnm.md). */
void pd_tnm_params_uhmwpe(pd_tnm_params *p);
void pd_tnm_params_book_example(pd_tnm_params *p);
void pd_tnm_params_pa6_provisional(pd_tnm_params *p);

/* Check ranges (positivity, lambda_lock > 1, mu_bf <= mu_bi, finite); the message names the field. */
pd_status pd_tnm_params_check(const pd_tnm_params *p, pd_error *err);

/* Initial (small-strain) moduli: G0 = mu_A + mu_Bi + mu_C (times the temperature factor), K0 = total
 * bulk modulus for the kappa convention. */
double pd_tnm_shear_modulus_pa(const pd_tnm_params *p);
double pd_tnm_bulk_modulus_pa(const pd_tnm_params *p);

/* Helmholtz free energy per unit reference volume at total deformation f and state s (elastic parts of
 * A and B, C, volumetric), consistent with the stress. */
double pd_tnm_free_energy_j_m3(const pd_tnm_params *p, const pd_tnm_state *s, const double f[9]);

/* The inverse Langevin approximation used throughout (Bergstrom's, docs/tnm.md, max
 * relative error 0.085 %), for 0 <= y < 1 (clamped at 1 - 1e-9), with tan by a continued fraction
 * (docs/tnm.md sec. 2.1); _libm: the same with libm's tan. */
double pd_tnm_inv_langevin(double y);
double pd_tnm_inv_langevin_libm(double y);

/* The fast elementary functions of the update (docs/tnm.md sec. 2.1), exposed so that tests can hold
 * them against libm: exact = 0 the fast form, 1 the libm call it replaces.
 *   TAN: tan x, 0 <= x <= 1.3341; EXP: e^x; LOG_NEAR1: ln x; J_M23: x^(-2/3);
 *   CHAIN_C: the eight-chain factor L^-1(y) / y at x = y^2 (lambda_L = 1); CHAIN_DC3: its derivative
 *   d(L^-1(y) / y)/dy / (3 y), both as the update evaluates them. */
typedef enum pd_tnm_fn {
    PD_TNM_FN_TAN,
    PD_TNM_FN_EXP,
    PD_TNM_FN_LOG_NEAR1,
    PD_TNM_FN_J_M23,
    PD_TNM_FN_CHAIN_C,
    PD_TNM_FN_CHAIN_DC3
} pd_tnm_fn;
double pd_tnm_elementary(pd_tnm_fn fn, double x, int exact);

/* Longitudinal wave speed sqrt((K + 4/3 G)/rho) for the stable time step, with G the current tangent
 * shear stiffness estimate at deformation f (NULL: the undeformed, initial value). */
double pd_tnm_wave_speed_m_s(const pd_tnm_params *p, const pd_tnm_state *s, const double f[9], double density_kg_m3);

#endif
