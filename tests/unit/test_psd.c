/* test_psd.c — the log-normal fit recovers known parameters, the nodes carry exact fractions, and the
 * deposited fractions follow from P at the nodes (include/polydep/psd.h). */
#include <gsl/gsl_cdf.h>
#include <math.h>
#include "harness.h"
#include "polydep/psd.h"

/* Quantile of a known log-normal. */
static double lq(double mu, double sigma, double q)
{
    return exp(mu + sigma * gsl_cdf_ugaussian_Pinv(q));
}

PD_TEST(psd, fit_recovers_known_lognormal)
{
    const double mu = log(25e-6), sigma = 0.4;
    pd_psd p;
    pd_psd_fit_info info;
    pd_error e;
    PD_EXPECT(pd_psd_from_d10_d50_d90(lq(mu, sigma, 0.1), lq(mu, sigma, 0.5), lq(mu, sigma, 0.9), &p, &info, &e) ==
                  PD_OK,
              "fit: %s", e.msg);
    PD_EXPECT_NEAR(p.mu_ln_m, mu, 1e-9, "mu from D10/D50/D90");
    PD_EXPECT_NEAR(p.sigma_ln, sigma, 1e-9, "sigma from D10/D50/D90");
    PD_EXPECT_NEAR(info.rms_ln_misfit, 0, 1e-9, "misfit of exact quantiles");
    PD_EXPECT_INT(info.warnings, 0, "no warning for an exact log-normal");

    /* five quantiles given by number: the mass median lies 3 sigma^2 above the number median */
    const double q[5] = {0.05, 0.25, 0.5, 0.75, 0.95};
    double d[5];
    for (int i = 0; i < 5; i++)
        d[i] = lq(mu, 0.6, q[i]);
    PD_EXPECT(pd_psd_fit_quantiles(q, d, 5, PD_PSD_BY_NUMBER, &p, NULL, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(p.sigma_ln, 0.6, 1e-9, "sigma from number quantiles");
    PD_EXPECT_NEAR(p.mu_ln_m, mu + 3 * 0.36, 1e-9, "Hatch-Choate mass median");
    PD_EXPECT_REL(pd_psd_number_median_m(&p), 25e-6, 1e-9, "number median back");

    /* D10/D90 only define sigma = ln(D90/D10) / (2 * 1.28155) (research/coldspray.md section 5) */
    PD_EXPECT(pd_psd_from_d10_d50_d90(15e-6, 28e-6, 45e-6, &p, &info, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(p.sigma_ln, log(3.0) / (2 * 1.2815516), 1e-6, "sigma of 15/28/45 um");
    PD_EXPECT_NEAR(exp(p.mu_ln_m) * 1e6, cbrt(15.0 * 28.0 * 45.0), 1e-9,
                   "mass median = geometric mean of D10, D50, D90 (z sums to zero)");
}

PD_TEST(psd, median_gsd_and_moments)
{
    pd_psd p;
    pd_error e;
    PD_EXPECT(pd_psd_from_median_gsd(30e-6, 1.5, &p, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(p.sigma_ln, log(1.5), 1e-12, "sigma = ln gsd");
    PD_EXPECT_REL(pd_psd_quantile_m(&p, gsl_cdf_ugaussian_P(1.0)), 45e-6, 1e-9, "d84 = d50 gsd");
    PD_EXPECT_REL(pd_psd_sauter_m(&p), 30e-6 * exp(-0.5 * log(1.5) * log(1.5)), 1e-12, "d32");
    PD_EXPECT(pd_psd_from_median_gsd(30e-6, 0.9, &p, &e) == PD_EINVAL, "gsd < 1 accepted");
    PD_EXPECT(pd_psd_from_d10_d50_d90(30e-6, 20e-6, 40e-6, &p, NULL, &e) == PD_EINVAL, "D50 < D10 accepted");
}

PD_TEST(psd, paper_powders_fit_and_flags)
{
    /* Table 1: Sn 1.5/6.5/15 um is far from log-normal (sqrt(D10 D90) = 4.7 um, not 6.5), Cu is close */
    pd_psd p;
    pd_psd_fit_info info;
    pd_error e;
    PD_EXPECT(pd_psd_from_d10_d50_d90(1.5e-6, 6.5e-6, 15e-6, &p, &info, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(info.warnings & PD_PSD_WARN_NOT_LOGNORMAL, "Sn misfit %.3f not flagged", info.max_rel_misfit);
    pd_test_note(t, "Sn: mass median %.2f um, sigma_g %.2f, d32 %.2f um, misfit %.0f %%", exp(p.mu_ln_m) * 1e6,
                 exp(p.sigma_ln), pd_psd_sauter_m(&p) * 1e6, 100 * info.max_rel_misfit);
    PD_EXPECT(pd_psd_from_d10_d50_d90(22e-6, 32e-6, 41e-6, &p, &info, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(!(info.warnings & PD_PSD_WARN_NOT_LOGNORMAL), "Cu flagged, misfit %.3f", info.max_rel_misfit);
    pd_test_note(t, "Cu: mass median %.2f um, sigma_g %.3f, d32 %.2f um, misfit %.1f %%", exp(p.mu_ln_m) * 1e6,
                 exp(p.sigma_ln), pd_psd_sauter_m(&p) * 1e6, 100 * info.max_rel_misfit);
    double rho;
    PD_EXPECT(pd_psd_paper_powder("Cu", &p, &rho, NULL, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(rho, 8960, 1e-9, "Cu density");
    PD_EXPECT(pd_psd_paper_powder("W", &p, &rho, NULL, &e) == PD_ENOTFOUND, "unknown powder accepted");
}

PD_TEST(psd, nodes_carry_exact_fractions)
{
    pd_psd p = {log(20e-6), 0.5};
    pd_psd_node nd[PD_PSD_MAX_NODES];
    pd_error e;
    PD_EXPECT(pd_psd_nodes(&p, 10, nd, &e) == PD_OK, "%s", e.msg);
    double sm = 0, sa = 0, sn = 0, a_below = 0, n_below = 0;
    for (int i = 0; i < 10; i++) {
        sm += nd[i].mass_fraction;
        sa += nd[i].area_fraction;
        sn += nd[i].number_fraction;
        if (i < 5) {
            a_below += nd[i].area_fraction;
            n_below += nd[i].number_fraction;
        }
        PD_EXPECT(i == 0 || nd[i].diameter_m > nd[i - 1].diameter_m, "diameters not increasing");
        PD_EXPECT(nd[i].diameter_m >= nd[i].d_lo_m && nd[i].diameter_m <= nd[i].d_hi_m, "node %d outside its slice", i);
    }
    PD_EXPECT_NEAR(sm, 1, 1e-12, "mass fractions sum");
    PD_EXPECT_NEAR(sa, 1, 1e-12, "area fractions sum");
    PD_EXPECT_NEAR(sn, 1, 1e-12, "number fractions sum");
    /* below the mass median lie Phi(sigma) of the area and Phi(3 sigma) of the count */
    PD_EXPECT_NEAR(a_below, gsl_cdf_ugaussian_P(0.5), 1e-12, "area below d50");
    PD_EXPECT_NEAR(n_below, gsl_cdf_ugaussian_P(1.5), 1e-12, "number below d50");
    PD_EXPECT_REL(nd[4].d_hi_m, 20e-6, 1e-12, "slice bound at the median");
    /* one size: every node the same diameter */
    pd_psd one = {log(30e-6), 0};
    PD_EXPECT(pd_psd_nodes(&one, 3, nd, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_REL(nd[2].diameter_m, 30e-6, 1e-12, "single size");
    PD_EXPECT(pd_psd_nodes(&p, 0, nd, &e) == PD_EINVAL, "zero nodes accepted");
}

PD_TEST(psd, integrate_step_probability)
{
    /* P = 1 above d* = 25 um, 0 below: the deposited mass fraction tends to 1 - Phi(z*) */
    pd_psd p = {log(20e-6), 0.45};
    pd_psd_node nd[PD_PSD_MAX_NODES];
    double pr[PD_PSD_MAX_NODES];
    pd_error e;
    const size_t n = 64;
    PD_EXPECT(pd_psd_nodes(&p, n, nd, &e) == PD_OK, "%s", e.msg);
    for (size_t i = 0; i < n; i++)
        pr[i] = nd[i].diameter_m > 25e-6 ? 1.0 : 0.0;
    pd_psd_deposit dep;
    PD_EXPECT(pd_psd_integrate(nd, n, pr, &dep, &e) == PD_OK, "%s", e.msg);
    double zs = log(25.0 / 20.0) / 0.45;
    PD_EXPECT_NEAR(dep.mass_fraction, 1 - gsl_cdf_ugaussian_P(zs), 1.0 / n, "mass fraction");
    PD_EXPECT_NEAR(dep.area_fraction, 1 - gsl_cdf_ugaussian_P(zs + 0.45), 2.0 / n, "area fraction");
    PD_EXPECT_NEAR(dep.number_fraction, 1 - gsl_cdf_ugaussian_P(zs + 1.35), 2.0 / n, "number");
    PD_EXPECT(dep.number_fraction < dep.area_fraction && dep.area_fraction < dep.mass_fraction,
              "coarse sizes deposit: number < area < mass");
    PD_EXPECT(dep.deposit_d_min_m > 25e-6 && dep.deposit_d_max_m == nd[n - 1].diameter_m,
              "depositing size range %g..%g", dep.deposit_d_min_m, dep.deposit_d_max_m);
    pr[3] = 1.5;
    PD_EXPECT(pd_psd_integrate(nd, n, pr, &dep, &e) == PD_EINVAL, "P > 1 accepted");
}
