/* psd.h — powder particle-size distributions: a log-normal fitted to D10/D50/D90 (or any quantiles),
 * split into quadrature nodes, and the deposited fractions once the caller knows P at each node.
 *
 * The distribution is kept by MASS (= volume, what laser diffraction reports): ln d ~ N(mu, sigma^2)
 * for the mass-weighted diameter (research/coldspray.md section 5). The number- and area-weighted
 * distributions are the same log-normal shifted by -3 sigma^2 and -sigma^2 in ln d (Hatch-Choate).
 *
 * How a caller (the server) uses it — two steps, no callbacks:
 *   pd_psd_from_d10_d50_d90(...)          -> pd_psd (+ fit misfit, warning flags)
 *   pd_psd_nodes(&psd, n, nodes)          -> n diameters: "which diameters do I need eta at"
 *   ... caller finds velocity / eta / P = pd_coverage_probability(eta) at nodes[i].diameter_m ...
 *   pd_psd_integrate(nodes, n, p, &dep)   -> fractions of number, area and mass that deposit, and
 *                                            which sizes do
 * Units SI (metres). Re-entrant, no global state. */
#ifndef PD_PSD_H
#define PD_PSD_H
#include <stddef.h>
#include "polydep/status.h"

#define PD_PSD_MAX_NODES 64

/* Which population quantiles given to pd_psd_fit_quantiles describe. */
typedef enum pd_psd_basis {
    PD_PSD_BY_MASS = 0, /* volume/mass weighted (laser diffraction, the paper's Table 1) */
    PD_PSD_BY_NUMBER    /* number weighted (image analysis, counting) */
} pd_psd_basis;

typedef struct pd_psd {
    double mu_ln_m;  /* mean of ln(d / 1 m) of the MASS-weighted distribution */
    double sigma_ln; /* standard deviation of ln d (same for every weighting); 0: one size */
} pd_psd;

/* Warning flags of a fit (bit set). */
#define PD_PSD_WARN_NOT_LOGNORMAL 0x1u /* quantiles misfit a log-normal by more than 10 % in d */
#define PD_PSD_WARN_WIDE 0x2u          /* geometric standard deviation above 3 */

typedef struct pd_psd_fit_info {
    int n_points;
    double rms_ln_misfit;  /* rms of ln(d_given / d_fitted) over the quantiles */
    double max_rel_misfit; /* max |d_given / d_fitted - 1| */
    unsigned warnings;     /* PD_PSD_WARN_* */
} pd_psd_fit_info;

/* Least-squares fit (GSL) of ln d_q = mu + sigma z_q, z_q the standard-normal quantile of fraction[i]
 * (0 < fraction < 1, increasing diameters). n >= 2; with n == 2 the fit is exact. info may be NULL. */
pd_status pd_psd_fit_quantiles(const double *fraction, const double *diameter_m, size_t n, pd_psd_basis basis,
                               pd_psd *out, pd_psd_fit_info *info, pd_error *err);

/* The usual D10/D50/D90 triple, by mass. */
pd_status pd_psd_from_d10_d50_d90(double d10_m, double d50_m, double d90_m, pd_psd *out, pd_psd_fit_info *info,
                                  pd_error *err);

/* D50 (by mass) and geometric standard deviation sigma_g = d84/d50 >= 1 (1: one size). */
pd_status pd_psd_from_median_gsd(double d50_m, double gsd, pd_psd *out, pd_error *err);

/* The paper's Table 1 powders ("Sn", "Cu"): PSD fitted to D10/D50/D90 and density in kg/m3.
 * psd, density_kg_m3 and info may be NULL. */
pd_status pd_psd_paper_powder(const char *name, pd_psd *psd, double *density_kg_m3, pd_psd_fit_info *info,
                              pd_error *err);

/* Mass-weighted quantile, e.g. q = 0.5 for the mass median. */
double pd_psd_quantile_m(const pd_psd *psd, double q);
/* Sauter mean diameter d32 = 1 / E_mass[1/d]: the size whose projected area per mass equals the powder's. */
double pd_psd_sauter_m(const pd_psd *psd);
/* Number-weighted median exp(mu - 3 sigma^2). */
double pd_psd_number_median_m(const pd_psd *psd);

/* One quadrature node: an equal-mass slice of the distribution, represented by its mass median. */
typedef struct pd_psd_node {
    double diameter_m;      /* where the caller evaluates velocity / eta / P */
    double d_lo_m, d_hi_m;  /* slice bounds (0 and +inf at the ends) */
    double mass_fraction;   /* exact share of the powder mass in the slice (1/n) */
    double area_fraction;   /* exact share of the projected particle area (pi d^2 / 4 summed) */
    double number_fraction; /* exact share of the particle count */
} pd_psd_node;

/* Split into n equal-mass slices (1 <= n <= PD_PSD_MAX_NODES); sigma 0 gives n identical nodes.
 * The three fraction columns each sum to 1. */
pd_status pd_psd_nodes(const pd_psd *psd, size_t n, pd_psd_node *nodes, pd_error *err);

typedef struct pd_psd_deposit {
    double mass_fraction;   /* of the sprayed powder mass, expected to deposit */
    double number_fraction; /* of the particles */
    double area_fraction;   /* of the particles' projected area */
    /* Range of node diameters with P >= 0.5 ("these sizes deposit"); both 0 when none does. */
    double deposit_d_min_m, deposit_d_max_m;
} pd_psd_deposit;

/* Weight p_deposit[i] (deposition probability at nodes[i], 0..1) by the node fractions. */
pd_status pd_psd_integrate(const pd_psd_node *nodes, size_t n, const double *p_deposit, pd_psd_deposit *out,
                           pd_error *err);

#endif
