/* coverage.h — from single-impact eta to what an engineer measures: deposition probability and the
 * area coverage of the first layer on the polymer, for a powder (psd.h nodes) and a spray dose.
 *
 * Model (docs/coverage.md has the derivation, the fit and its limits):
 *   P(eta)  = Phi((eta - eta_c) / w)                       deposition probability, 0.5 at eta_c
 *   dC/dm   = a (1 - C) - b C                              m: sprayed powder mass per area, kg/m2
 *   a       = 3/(2 rho d32) * sum_i P_i area_fraction_i    projected area of depositing particles per kg
 *   b       = sum_i (1 - P_i) mass_fraction_i V_i^2 / (2 G_e)   area eroded per kg by rebounding particles
 *   C(M_A)  = a/(a+b) * (1 - exp(-(a+b) M_A)),   M_A = passes * feed / (traverse * spot width)
 * With erosion off (G_e = 0 here, meaning infinite) this is DESIGN.md's C = 1 - exp(-Lambda P),
 * Lambda = (3/2) M_A / (rho d). w and G_e are calibrated to the seed paper's Table 4.
 * Units SI. Re-entrant, no global state. */
#ifndef PD_COVERAGE_H
#define PD_COVERAGE_H
#include <stddef.h>
#include "polydep/psd.h"
#include "polydep/status.h"

/* Calibrated constants (Table 4 fit, docs/coverage.md). */
#define PD_COVERAGE_ETA_THRESHOLD 0.8  /* the paper's eta_c */
#define PD_COVERAGE_ETA_WIDTH 0.04012  /* w, fitted */
#define PD_COVERAGE_EROSION_J_M2 323.4 /* G_e, fitted */

typedef struct pd_coverage_model {
    double eta_threshold;       /* eta_c: P = 0.5 here */
    double eta_width;           /* w > 0: standard deviation of the scatter of eta between impacts */
    double erosion_energy_j_m2; /* G_e: rebounding kinetic energy per area of deposit knocked off;
                                  0 switches erosion off */
} pd_coverage_model;

/* The calibrated model (the constants above). */
void pd_coverage_model_default(pd_coverage_model *m);

/* P(eta) for one particle. */
double pd_coverage_probability(const pd_coverage_model *m, double eta);

/* Spray settings that set the dose. */
typedef struct pd_spray {
    double feed_rate_kg_s; /* powder mass flow through the nozzle */
    double traverse_m_s;   /* nozzle speed over the substrate */
    double spot_width_m;   /* width of the sprayed track (footprint taken as top-hat) */
    int passes;            /* passes over the same track */
} pd_spray;

/* The paper's experiment: 0.1 mm/s traverse (paper section 2); feed rate and spot width are not
 * reported and are assumed (1 g/min, 5 mm; docs/coverage.md); one pass. */
void pd_spray_default(pd_spray *s);
/* M_A = passes * feed / (traverse * spot width), kg/m2. */
pd_status pd_spray_mass_per_area(const pd_spray *s, double *kg_m2, pd_error *err);

/* Warning flags (bit set); pd_coverage_warning_str gives the sentence. */
#define PD_COV_WARN_VELOCITY 0x1u /* a node velocity outside 200..400 m/s (calibrated range) */
#define PD_COV_WARN_DENSITY 0x2u  /* density outside 6.5..10 g/cm3 (calibrated: 7.31, 8.96) */
#define PD_COV_WARN_SIZE 0x4u     /* Sauter diameter outside 3..35 um (calibrated: 3.5, 31) */
#define PD_COV_WARN_DOSE 0x8u     /* below saturation: dose dependence is the model's, not fitted */
#define PD_COV_WARN_MODEL 0x10u   /* model constants differ from the calibrated ones */
#define PD_COV_WARN_COUNT 5
const char *pd_coverage_warning_str(unsigned flag);

typedef struct pd_coverage_input {
    double density_kg_m3;
    double sauter_diameter_m; /* pd_psd_sauter_m(psd), or the diameter for one size */
    const pd_psd_node *nodes; /* pd_psd_nodes(); one node {d, 1, 1, 1} for one size */
    size_t n_nodes;
    const double *p_deposit;    /* P at each node (pd_coverage_probability of its eta) */
    const double *velocity_m_s; /* impact velocity at each node */
    double mass_per_area_kg_m2; /* pd_spray_mass_per_area() */
} pd_coverage_input;

typedef struct pd_coverage_result {
    double coverage;              /* area fraction covered, 0..1 */
    double saturation_coverage;   /* a / (a + b): the limit of a large dose */
    double projected_area_ratio;  /* Lambda = 3 M_A / (2 rho d32): all sprayed particles' area per area */
    double deposit_area_m2_kg;    /* a */
    double erosion_area_m2_kg;    /* b */
    double saturation_mass_kg_m2; /* dose for 99 % of saturation: ln(100) / (a + b) */
    unsigned warnings;            /* PD_COV_WARN_* */
} pd_coverage_result;

pd_status pd_coverage_predict(const pd_coverage_model *m, const pd_coverage_input *in, pd_coverage_result *out,
                              pd_error *err);

/* The eta (the same at every node) for which pd_coverage_predict gives target coverage, by root
 * finding (GSL Brent) on P. in->p_deposit is ignored. PD_ENOTFOUND when the target is out of reach
 * at this dose even with P = 1. */
pd_status pd_coverage_eta_for(const pd_coverage_model *m, const pd_coverage_input *in, double target_coverage,
                              double *eta, pd_error *err);

/* One calibration case: a powder sprayed at one velocity, with the paper's eta for it. */
typedef struct pd_coverage_case {
    const char *label;
    double density_kg_m3;
    pd_psd psd;
    double velocity_m_s;
    double eta;         /* the paper's own statement (same at every size) */
    double coverage;    /* measured, 0..1 */
    int is_upper_bound; /* 1: the paper gives "< coverage"; enters as a one-sided residual */
} pd_coverage_case;

/* The seed paper's Table 4 rows usable for a fit (Sn, Cu at 200 and 300 m/s; 200 m/s with the text's
 * "eta < 0.7" as eta = 0.7 and coverage as an upper bound). Fills up to max cases; returns count. */
size_t pd_coverage_paper_cases(pd_coverage_case *cases, size_t max);

typedef struct pd_coverage_fit {
    pd_coverage_model model;
    double residual[16]; /* model - measured coverage per case (one-sided for bounds), fraction */
    double coverage[16]; /* model coverage per case */
    size_t n;
    double rms_residual;
    int iterations;
} pd_coverage_fit;

/* Fit eta_width and erosion_energy_j_m2 (nonlinear least squares, GSL multifit_nlinear) to cases at
 * dose mass_per_area_kg_m2, eta_threshold held at start->eta_threshold. n <= 16. */
pd_status pd_coverage_calibrate(const pd_coverage_case *cases, size_t n, double mass_per_area_kg_m2,
                                const pd_coverage_model *start, pd_coverage_fit *fit, pd_error *err);

#endif
