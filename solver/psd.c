/* psd.c — log-normal powder size distributions (include/polydep/psd.h).
 *
 * Method. A log-normal by mass has ln d ~ N(mu, sigma^2). Its quantiles lie on the line
 * ln d_q = mu + sigma z_q with z_q = Phi^-1(q), so D10/D50/D90 are fitted by linear least squares in
 * (z, ln d) (research/coldspray.md section 5, "linearised CDF fit"). Weighting a log-normal by d^k
 * shifts it by k sigma^2 in ln d: number = mass / d^3 (shift -3 sigma^2), projected area = mass / d
 * (shift -sigma^2). Nodes are n equal-mass slices; every fraction of a slice is an exact normal-CDF
 * difference, so only P inside a slice is approximated (by P at the slice's mass median). */
#include <math.h>
#include <string.h>
#include <gsl/gsl_cdf.h>
#include <gsl/gsl_fit.h>
#include "polydep/psd.h"

#define PSD_MAX_FIT_POINTS 32

pd_status pd_psd_fit_quantiles(const double *fraction, const double *diameter_m, size_t n, pd_psd_basis basis,
                               pd_psd *out, pd_psd_fit_info *info, pd_error *err)
{
    double z[PSD_MAX_FIT_POINTS], y[PSD_MAX_FIT_POINTS];
    if (!fraction || !diameter_m || !out) return pd_fail(err, PD_EINVAL, "psd: NULL argument");
    if (n < 2 || n > PSD_MAX_FIT_POINTS)
        return pd_fail(err, PD_EINVAL, "psd: need 2..%d quantiles, got %zu", PSD_MAX_FIT_POINTS, n);
    for (size_t i = 0; i < n; i++) {
        if (!(fraction[i] > 0 && fraction[i] < 1))
            return pd_fail(err, PD_EINVAL, "psd: quantile fraction must be in (0,1), got %g", fraction[i]);
        if (!(diameter_m[i] > 0 && isfinite(diameter_m[i])))
            return pd_fail(err, PD_EINVAL, "psd: diameters must be positive, got %g m", diameter_m[i]);
        if (i > 0 && !(fraction[i] > fraction[i - 1] && diameter_m[i] >= diameter_m[i - 1]))
            return pd_fail(err, PD_EINVAL,
                           "psd: quantiles must increase (D10 <= D50 <= D90), got %g um at %g "
                           "after %g um at %g",
                           diameter_m[i] * 1e6, fraction[i], diameter_m[i - 1] * 1e6, fraction[i - 1]);
        z[i] = gsl_cdf_ugaussian_Pinv(fraction[i]);
        y[i] = log(diameter_m[i]);
    }
    double c0, c1, cov00, cov01, cov11, sumsq;
    if (gsl_fit_linear(z, 1, y, 1, n, &c0, &c1, &cov00, &cov01, &cov11, &sumsq) != 0 || !isfinite(c0) || !isfinite(c1))
        return pd_fail(err, PD_ENUMERIC, "psd: log-normal fit failed");
    if (c1 < 0) c1 = 0; /* all diameters equal up to rounding */
    out->sigma_ln = c1;
    /* research/coldspray.md section 5: number median = mass median * exp(-3 sigma^2) */
    out->mu_ln_m = basis == PD_PSD_BY_NUMBER ? c0 + 3 * c1 * c1 : c0;
    if (info) {
        double ss = 0, mx = 0;
        for (size_t i = 0; i < n; i++) {
            double r = y[i] - (c0 + c1 * z[i]);
            ss += r * r;
            if (fabs(expm1(r)) > mx) mx = fabs(expm1(r));
        }
        info->n_points = (int)n;
        info->rms_ln_misfit = sqrt(ss / (double)n);
        info->max_rel_misfit = mx;
        info->warnings = 0;
        if (mx > 0.10) info->warnings |= PD_PSD_WARN_NOT_LOGNORMAL;
        if (exp(c1) > 3.0) info->warnings |= PD_PSD_WARN_WIDE;
    }
    return PD_OK;
}

pd_status pd_psd_from_d10_d50_d90(double d10_m, double d50_m, double d90_m, pd_psd *out, pd_psd_fit_info *info,
                                  pd_error *err)
{
    const double q[3] = {0.1, 0.5, 0.9};
    const double d[3] = {d10_m, d50_m, d90_m};
    return pd_psd_fit_quantiles(q, d, 3, PD_PSD_BY_MASS, out, info, err);
}

pd_status pd_psd_from_median_gsd(double d50_m, double gsd, pd_psd *out, pd_error *err)
{
    if (!out) return pd_fail(err, PD_EINVAL, "psd: NULL argument");
    if (!(d50_m > 0 && isfinite(d50_m))) return pd_fail(err, PD_EINVAL, "psd: d50 must be positive, got %g m", d50_m);
    if (!(gsd >= 1 && gsd < 20))
        return pd_fail(err, PD_EINVAL, "psd: geometric standard deviation must be in [1,20), got %g", gsd);
    out->mu_ln_m = log(d50_m);
    out->sigma_ln = log(gsd);
    return PD_OK;
}

/* The seed paper's Table 1 (../shared/data/paper_table1_powders.csv), sizes in um, density g/cm3. */
static const struct {
    const char *name;
    double d10_um, d50_um, d90_um, density_g_cm3;
} paper_powders[] = {
    {"Sn", 1.5, 6.5, 15, 7.31},
    {"Cu", 22, 32, 41, 8.96},
};

pd_status pd_psd_paper_powder(const char *name, pd_psd *psd, double *density_kg_m3, pd_psd_fit_info *info,
                              pd_error *err)
{
    for (size_t i = 0; i < sizeof paper_powders / sizeof paper_powders[0]; i++) {
        if (name && strcmp(name, paper_powders[i].name) == 0) {
            if (density_kg_m3) *density_kg_m3 = paper_powders[i].density_g_cm3 * 1000.0;
            pd_psd tmp;
            return pd_psd_from_d10_d50_d90(paper_powders[i].d10_um * 1e-6, paper_powders[i].d50_um * 1e-6,
                                           paper_powders[i].d90_um * 1e-6, psd ? psd : &tmp, info, err);
        }
    }
    return pd_fail(err, PD_ENOTFOUND, "psd: no paper powder '%s' (known: Sn, Cu)", name ? name : "(null)");
}

double pd_psd_quantile_m(const pd_psd *psd, double q)
{
    return exp(psd->mu_ln_m + psd->sigma_ln * gsl_cdf_ugaussian_Pinv(q));
}

double pd_psd_sauter_m(const pd_psd *psd)
{
    /* E_mass[1/d] = exp(-mu + sigma^2 / 2) */
    return exp(psd->mu_ln_m - 0.5 * psd->sigma_ln * psd->sigma_ln);
}

double pd_psd_number_median_m(const pd_psd *psd)
{
    return exp(psd->mu_ln_m - 3 * psd->sigma_ln * psd->sigma_ln);
}

/* Phi(z + shift) with the infinities of the end slices handled. */
static double cdf_shift(double z, double shift)
{
    if (isinf(z)) return z > 0 ? 1.0 : 0.0;
    return gsl_cdf_ugaussian_P(z + shift);
}

pd_status pd_psd_nodes(const pd_psd *psd, size_t n, pd_psd_node *nodes, pd_error *err)
{
    if (!psd || !nodes) return pd_fail(err, PD_EINVAL, "psd: NULL argument");
    if (n < 1 || n > PD_PSD_MAX_NODES)
        return pd_fail(err, PD_EINVAL, "psd: node count must be 1..%d, got %zu", PD_PSD_MAX_NODES, n);
    if (!(psd->sigma_ln >= 0 && isfinite(psd->sigma_ln) && isfinite(psd->mu_ln_m)))
        return pd_fail(err, PD_EINVAL, "psd: invalid distribution (sigma %g)", psd->sigma_ln);
    const double s = psd->sigma_ln;
    for (size_t i = 0; i < n; i++) {
        double zlo = i == 0 ? -INFINITY : gsl_cdf_ugaussian_Pinv((double)i / (double)n);
        double zhi = i == n - 1 ? INFINITY : gsl_cdf_ugaussian_Pinv((double)(i + 1) / (double)n);
        double zmid = gsl_cdf_ugaussian_Pinv(((double)i + 0.5) / (double)n);
        pd_psd_node *nd = &nodes[i];
        nd->mass_fraction = 1.0 / (double)n;
        if (s == 0) {
            nd->diameter_m = nd->d_lo_m = nd->d_hi_m = exp(psd->mu_ln_m);
            nd->area_fraction = nd->number_fraction = 1.0 / (double)n;
            continue;
        }
        nd->diameter_m = exp(psd->mu_ln_m + s * zmid);
        nd->d_lo_m = isinf(zlo) ? 0.0 : exp(psd->mu_ln_m + s * zlo);
        nd->d_hi_m = isinf(zhi) ? INFINITY : exp(psd->mu_ln_m + s * zhi);
        /* research/coldspray.md section 5 (Hatch-Choate): area ~ mass/d, number ~ mass/d^3 */
        nd->area_fraction = cdf_shift(zhi, s) - cdf_shift(zlo, s);
        nd->number_fraction = cdf_shift(zhi, 3 * s) - cdf_shift(zlo, 3 * s);
    }
    return PD_OK;
}

pd_status pd_psd_integrate(const pd_psd_node *nodes, size_t n, const double *p_deposit, pd_psd_deposit *out,
                           pd_error *err)
{
    if (!nodes || !p_deposit || !out) return pd_fail(err, PD_EINVAL, "psd: NULL argument");
    if (n < 1 || n > PD_PSD_MAX_NODES)
        return pd_fail(err, PD_EINVAL, "psd: node count must be 1..%d, got %zu", PD_PSD_MAX_NODES, n);
    memset(out, 0, sizeof *out);
    for (size_t i = 0; i < n; i++) {
        double p = p_deposit[i];
        if (!(p >= 0 && p <= 1))
            return pd_fail(err, PD_EINVAL,
                           "psd: deposition probability at node %zu must be in "
                           "[0,1], got %g",
                           i, p);
        out->mass_fraction += p * nodes[i].mass_fraction;
        out->area_fraction += p * nodes[i].area_fraction;
        out->number_fraction += p * nodes[i].number_fraction;
        if (p >= 0.5) {
            double d = nodes[i].diameter_m;
            if (out->deposit_d_max_m == 0 || d < out->deposit_d_min_m) out->deposit_d_min_m = d;
            if (d > out->deposit_d_max_m) out->deposit_d_max_m = d;
        }
    }
    return PD_OK;
}
