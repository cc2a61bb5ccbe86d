/* test_coverage.c — deposition probability and area coverage (include/polydep/coverage.h): P is 0.5 at
 * the threshold and rises with eta; coverage rises with dose and P and falls when the same mass comes
 * in larger or denser particles; the erosion-free limit is DESIGN.md's 1 - exp(-Lambda P); Table 4 of
 * the seed paper is reproduced; the compiled-in constants are what the fit gives. */
#include <math.h>
#include <string.h>
#include "harness.h"
#include "polydep/coverage.h"
#include "polydep/nozzle.h"
#include "polydep/psd.h"

/* Coverage of one powder with one eta and one velocity at every node. */
static int cover(const pd_coverage_model *m, double rho, const pd_psd *psd, double eta, double v, double mass,
                 pd_coverage_result *r)
{
    pd_psd_node nd[16];
    double p[16], vel[16];
    if (pd_psd_nodes(psd, 16, nd, NULL)) return -1;
    for (int i = 0; i < 16; i++) {
        p[i] = pd_coverage_probability(m, eta);
        vel[i] = v;
    }
    pd_coverage_input in = {rho, pd_psd_sauter_m(psd), nd, 16, p, vel, mass};
    return pd_coverage_predict(m, &in, r, NULL) == PD_OK ? 0 : -1;
}

static double paper_dose(void)
{
    pd_spray s;
    double m = 0;
    pd_spray_default(&s);
    pd_spray_mass_per_area(&s, &m, NULL);
    return m;
}

PD_TEST(coverage, probability_half_at_threshold_and_rising)
{
    pd_coverage_model m;
    pd_coverage_model_default(&m);
    PD_EXPECT_NEAR(pd_coverage_probability(&m, 0.8), 0.5, 1e-12, "P at eta_c");
    double prev = 0;
    for (double eta = 0; eta <= 1.0001; eta += 0.01) {
        double p = pd_coverage_probability(&m, eta);
        PD_EXPECT(p >= prev && p >= 0 && p <= 1, "P(%.2f) = %g not rising from %g", eta, p, prev);
        prev = p;
    }
    /* one width above the threshold: Phi(1) */
    PD_EXPECT_NEAR(pd_coverage_probability(&m, 0.8 + m.eta_width), 0.841344746, 1e-8, "P(eta_c+w)");
}

PD_TEST(coverage, spray_dose_closed_form)
{
    pd_spray s = {2e-3 / 60, 5e-3, 4e-3, 3};
    double m;
    pd_error e;
    PD_EXPECT(pd_spray_mass_per_area(&s, &m, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_REL(m, 3 * (2e-3 / 60) / (5e-3 * 4e-3), 1e-12, "passes feed / (v w)");
    pd_spray_default(&s);
    PD_EXPECT_NEAR(s.traverse_m_s, 1e-4, 1e-15, "paper traverse 0.1 mm/s");
    s.traverse_m_s = 0;
    PD_EXPECT(pd_spray_mass_per_area(&s, &m, &e) == PD_EINVAL, "zero traverse accepted");
}

PD_TEST(coverage, erosion_off_is_design_poisson_form)
{
    /* G_e = 0 (no erosion): C = 1 - exp(-Lambda P), Lambda = (3/2) M_A / (rho d) for one size */
    pd_coverage_model m = {0.8, 0.05, 0};
    pd_psd one = {log(20e-6), 0};
    pd_coverage_result r;
    double eta = 0.83, mass = 0.05;
    PD_EXPECT(cover(&m, 8960, &one, eta, 300, mass, &r) == 0, "predict failed");
    double lambda = 1.5 * mass / (8960 * 20e-6);
    PD_EXPECT_REL(r.projected_area_ratio, lambda, 1e-12, "Lambda");
    PD_EXPECT_NEAR(r.coverage, 1 - exp(-lambda * pd_coverage_probability(&m, eta)), 1e-12, "1 - exp(-Lambda P)");
}

PD_TEST(coverage, monotone_in_dose_probability_size_density)
{
    pd_coverage_model m;
    pd_coverage_model_default(&m);
    pd_psd psd = {log(25e-6), 0.3};
    pd_coverage_result r;
    double prev = -1;
    /* more dose covers more (below and into saturation) */
    for (double mass = 0; mass < 2.0; mass += 0.02) {
        PD_EXPECT(cover(&m, 8000, &psd, 0.85, 300, mass, &r) == 0, "predict failed");
        PD_EXPECT(r.coverage >= prev, "coverage fell with dose at %g kg/m2: %g < %g", mass, r.coverage, prev);
        prev = r.coverage;
    }
    /* higher P covers more, at a low and at a saturating dose */
    const double doses[2] = {0.02, 30};
    for (int k = 0; k < 2; k++) {
        prev = -1;
        for (double eta = 0.6; eta <= 1.0; eta += 0.01) {
            PD_EXPECT(cover(&m, 8000, &psd, eta, 300, doses[k], &r) == 0, "predict failed");
            PD_EXPECT(r.coverage >= prev, "coverage fell with eta at %.2f (dose %g): %g < %g", eta, doses[k],
                      r.coverage, prev);
            prev = r.coverage;
        }
    }
    /* the same mass in larger or denser particles covers less (same eta, velocity, dose) */
    pd_coverage_result small, large, light, dense;
    pd_psd big = {log(50e-6), 0.3};
    PD_EXPECT(cover(&m, 8000, &psd, 0.85, 300, 0.05, &small) == 0, "predict");
    PD_EXPECT(cover(&m, 8000, &big, 0.85, 300, 0.05, &large) == 0, "predict");
    PD_EXPECT(large.coverage < small.coverage, "larger particles covered more: %g >= %g", large.coverage,
              small.coverage);
    PD_EXPECT(cover(&m, 4000, &psd, 0.85, 300, 0.05, &light) == 0, "predict");
    PD_EXPECT(cover(&m, 12000, &psd, 0.85, 300, 0.05, &dense) == 0, "predict");
    PD_EXPECT(dense.coverage < light.coverage, "denser particles covered more: %g >= %g", dense.coverage,
              light.coverage);
    PD_EXPECT(cover(&m, 8000, &psd, 0.85, 300, 30, &small) == 0, "predict");
    PD_EXPECT(cover(&m, 8000, &big, 0.85, 300, 30, &large) == 0, "predict");
    PD_EXPECT(large.coverage < small.coverage, "saturated: larger covered more: %g >= %g", large.coverage,
              small.coverage);
}

/* Table 4 of the seed paper, copied here from ../shared/data/paper_table4_coverage.csv and Table 1. */
static const struct {
    const char *powder;
    double d10, d50, d90, rho, v, eta, cov;
    int kind; /* 0 value, 1 "<" bound (eta < 0.7 from the text), 2 "100 %" with eta "> bound" */
} table4[] = {
    {"Sn", 1.5, 6.5, 15, 7310, 200, 0.70, 0.02, 1}, {"Sn", 1.5, 6.5, 15, 7310, 300, 0.80, 0.2953, 0},
    {"Sn", 1.5, 6.5, 15, 7310, 400, 0.80, 1.00, 2}, {"Cu", 22, 32, 41, 8960, 200, 0.70, 0.01, 1},
    {"Cu", 22, 32, 41, 8960, 300, 0.85, 0.2535, 0}, {"Cu", 22, 32, 41, 8960, 400, 0.85, 1.00, 2},
};

/* Tolerance stated in docs/coverage.md: the two 300 m/s rows within 0.5 percentage points, the 200 m/s
 * rows under their bounds, and the 400 m/s rows reachable (99 % coverage) with eta above the paper's
 * lower bound but below 1. */
PD_TEST(coverage, table4_reproduced)
{
    pd_coverage_model m;
    pd_coverage_model_default(&m);
    double mass = paper_dose();
    for (size_t i = 0; i < sizeof table4 / sizeof table4[0]; i++) {
        pd_psd psd;
        pd_coverage_result r;
        PD_EXPECT(pd_psd_from_d10_d50_d90(table4[i].d10 * 1e-6, table4[i].d50 * 1e-6, table4[i].d90 * 1e-6, &psd, NULL,
                                          NULL) == PD_OK,
                  "psd");
        if (table4[i].kind == 2) {
            pd_psd_node nd[16];
            double vel[16];
            PD_EXPECT(pd_psd_nodes(&psd, 16, nd, NULL) == PD_OK, "nodes");
            for (int k = 0; k < 16; k++)
                vel[k] = table4[i].v;
            pd_coverage_input in = {table4[i].rho, pd_psd_sauter_m(&psd), nd, 16, NULL, vel, mass};
            double eta99;
            pd_error e;
            PD_EXPECT(pd_coverage_eta_for(&m, &in, 0.99, &eta99, &e) == PD_OK, "%s", e.msg);
            pd_test_note(t, "%s %.0f m/s: 99 %% coverage needs eta >= %.3f (paper: > %.2f)", table4[i].powder,
                         table4[i].v, eta99, table4[i].eta);
            PD_EXPECT(eta99 > table4[i].eta && eta99 < 1.0, "%s 400 m/s: eta for 99 %% = %g", table4[i].powder, eta99);
            continue;
        }
        PD_EXPECT(cover(&m, table4[i].rho, &psd, table4[i].eta, table4[i].v, mass, &r) == 0, "predict");
        pd_test_note(t, "%s %.0f m/s eta %.2f: coverage %.2f %% (paper %s%.2f %%)", table4[i].powder, table4[i].v,
                     table4[i].eta, 100 * r.coverage, table4[i].kind ? "<" : "", 100 * table4[i].cov);
        if (table4[i].kind == 0)
            PD_EXPECT_NEAR(r.coverage, table4[i].cov, 0.005, "Table 4 coverage at 300 m/s");
        else
            PD_EXPECT(r.coverage < table4[i].cov, "%s 200 m/s: %g not below %g", table4[i].powder, r.coverage,
                      table4[i].cov);
        PD_EXPECT(!(r.warnings & PD_COV_WARN_DOSE), "paper dose not saturating");
    }
}

PD_TEST(coverage, calibration_gives_default_constants)
{
    pd_coverage_case cases[8];
    size_t n = pd_coverage_paper_cases(cases, 8);
    PD_EXPECT_INT(n, 4, "paper cases");
    pd_coverage_model start = {0.8, 0.1, 1000};
    pd_coverage_fit fit;
    pd_error e;
    PD_EXPECT(pd_coverage_calibrate(cases, n, paper_dose(), &start, &fit, &e) == PD_OK, "%s", e.msg);
    pd_test_note(t, "w = %.5f, G_e = %.2f J/m2, rms residual %.2g, %d iterations", fit.model.eta_width,
                 fit.model.erosion_energy_j_m2, fit.rms_residual, fit.iterations);
    PD_EXPECT_REL(fit.model.eta_width, PD_COVERAGE_ETA_WIDTH, 2e-3, "fitted w vs compiled-in");
    PD_EXPECT_REL(fit.model.erosion_energy_j_m2, PD_COVERAGE_EROSION_J_M2, 2e-3, "fitted G_e vs compiled-in");
    PD_EXPECT(fit.rms_residual < 1e-6, "rms residual %g", fit.rms_residual);
}

PD_TEST(coverage, eta_for_inverts_predict_and_warns)
{
    pd_coverage_model m;
    pd_coverage_model_default(&m);
    pd_psd psd = {log(20e-6), 0.2};
    pd_psd_node nd[8];
    double vel[8], p[8];
    PD_EXPECT(pd_psd_nodes(&psd, 8, nd, NULL) == PD_OK, "nodes");
    for (int i = 0; i < 8; i++)
        vel[i] = 350;
    pd_coverage_input in = {8000, pd_psd_sauter_m(&psd), nd, 8, NULL, vel, 0.3};
    double eta;
    pd_error e;
    PD_EXPECT(pd_coverage_eta_for(&m, &in, 0.4, &eta, &e) == PD_OK, "%s", e.msg);
    for (int i = 0; i < 8; i++)
        p[i] = pd_coverage_probability(&m, eta);
    in.p_deposit = p;
    pd_coverage_result r;
    PD_EXPECT(pd_coverage_predict(&m, &in, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(r.coverage, 0.4, 1e-6, "coverage at the inverted eta");
    /* unreachable target: tiny dose */
    in.mass_per_area_kg_m2 = 1e-4;
    PD_EXPECT(pd_coverage_eta_for(&m, &in, 0.9, &eta, &e) == PD_ENOTFOUND, "unreachable found");
    /* outside the calibrated ranges: warnings, not silence */
    for (int i = 0; i < 8; i++)
        vel[i] = 600;
    in.density_kg_m3 = 2700;
    PD_EXPECT(pd_coverage_predict(&m, &in, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r.warnings & PD_COV_WARN_VELOCITY, "600 m/s not flagged");
    PD_EXPECT(r.warnings & PD_COV_WARN_DENSITY, "2.7 g/cm3 not flagged");
    PD_EXPECT(r.warnings & PD_COV_WARN_DOSE, "unsaturated dose not flagged");
    PD_EXPECT(strstr(pd_coverage_warning_str(PD_COV_WARN_VELOCITY), "200..400") != NULL, "warning text");
}

/* Table 5 of the seed paper (../shared/data/paper_table5_literature.csv) is COMPARED, not fitted: for
 * each row the velocity comes from the nozzle model (generic low-pressure nozzle, air, 25 C, 30 mm)
 * at the stated pressure, or from the stated velocity; the powder is its D50 with sigma_g = 1.5
 * (assumed; only D50 is given); the dose is the paper's default. The note gives the eta our coverage
 * model needs for the stated coverage beside the eta the paper read from its maps. The rows with 100 %
 * coverage must be reachable with eta <= 1 at a velocity the nozzle gives; the ref-46 row is reported,
 * not asserted (see docs/coverage.md). */
PD_TEST(coverage, table5_comparison)
{
    static const struct {
        const char *src, *powder;
        double d50_um, rho, p_mpa, v_m_s, cov;
        const char *eta_text;
    } rows[] = {
        {"seed paper", "Cu", 32, 8960, 0.7, 0, 1.00, ">0.85"},
        {"seed paper", "Sn", 6.5, 7310, 0.7, 0, 1.00, ">0.8"},
        {"ref 46 (PA6)", "Cu", 5, 8960, 0.5, 0, 0.2205, "<0.7"},
        {"ref 47 (GFRP)", "Sn", 17, 7310, 0.7, 0, 1.00, ">0.9"},
        {"ref 10 (PA6)", "Sn", 14, 7310, 0, 400, 1.00, ">0.9"},
    };
    pd_coverage_model m;
    pd_coverage_model_default(&m);
    double mass = paper_dose();
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
        pd_psd psd;
        pd_psd_node nd[10];
        double vel[10];
        pd_error e;
        PD_EXPECT(pd_psd_from_median_gsd(rows[i].d50_um * 1e-6, 1.5, &psd, &e) == PD_OK, "%s", e.msg);
        PD_EXPECT(pd_psd_nodes(&psd, 10, nd, &e) == PD_OK, "%s", e.msg);
        double v50 = rows[i].v_m_s;
        for (int k = 0; k < 10; k++) {
            if (rows[i].p_mpa > 0) {
                pd_nozzle_input in;
                pd_nozzle_result r;
                pd_nozzle_input_default(&in);
                in.p0_pa = rows[i].p_mpa * 1e6;
                in.particle_density_kg_m3 = rows[i].rho;
                in.particle_diameter_m = nd[k].diameter_m;
                PD_EXPECT(pd_nozzle_solve(&in, &r, &e) == PD_OK, "%s", e.msg);
                vel[k] = r.impact_velocity_m_s;
            } else {
                vel[k] = rows[i].v_m_s;
            }
        }
        if (rows[i].p_mpa > 0) v50 = 0.5 * (vel[4] + vel[5]);
        pd_coverage_input in = {rows[i].rho, pd_psd_sauter_m(&psd), nd, 10, NULL, vel, mass};
        double target = rows[i].cov >= 1 ? 0.99 : rows[i].cov, eta;
        PD_EXPECT(pd_coverage_eta_for(&m, &in, target, &eta, &e) == PD_OK, "%s: %s", rows[i].src, e.msg);
        pd_test_note(t,
                     "%-13s %s D50 %4.1f um, V(D50) %3.0f m/s, coverage %5.1f %%: model needs eta "
                     "%.3f, paper eta %s",
                     rows[i].src, rows[i].powder, rows[i].d50_um, v50, 100 * rows[i].cov, eta, rows[i].eta_text);
        if (rows[i].cov >= 1) PD_EXPECT(eta < 1.0, "%s: 99 %% coverage needs eta %g", rows[i].src, eta);
    }
}
