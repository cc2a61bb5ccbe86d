/* test_calibrate.c — calibration recovers known TNM parameters from curves generated with them, honours
 * the bounds (mu_Bf <= mu_Bi, tau_hat_A <= tau_hat_B) and reports R^2 and worst errors per curve. */
#include <gsl/gsl_errno.h>
#include <math.h>
#include <string.h>
#include "harness.h"
#include "polydep/calibrate.h"

PD_TEST(calibrate, recovers_known_parameters)
{
    gsl_set_error_handler_off();
    pd_tnm_params truth;
    pd_tnm_params_pa6_provisional(&truth);
    truth.m_b = 40; /* inside its default bounds 1..100 (the shipped set sits on 100) */
    static const double rates[3] = {1e-3, 1.0, 1e3}, strains[5] = {-0.02, -0.05, -0.1, -0.2, -0.4};
    pd_calib_point pts[16];
    size_t n = 0;
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 5; k++)
            pts[n++] = (pd_calib_point){.rate_per_s = rates[r], .strain_lo = strains[k], .strain_hi = strains[k]};
    /* one peak-window point: the largest |stress| between 5 % and 10 % at 1e3 /s */
    pts[n++] = (pd_calib_point){.rate_per_s = 1e3, .strain_lo = -0.1, .strain_hi = -0.05};
    double model[16];
    pd_error err;
    PD_EXPECT(pd_calib_predict(&truth, pts, n, 2e-3, model, &err) == PD_OK, "%s", err.msg);
    for (size_t i = 0; i < n; i++)
        pts[i].stress_pa = model[i];
    PD_EXPECT(fabs(model[n - 1]) >= fabs(model[11]) && fabs(model[n - 1]) >= fabs(model[12]), "peak >= window ends");

    pd_tnm_params start = truth;
    start.tau_hat_a_pa *= 1.3;
    start.tau_hat_b_pa *= 0.8;
    start.m_b = 35;
    start.mu_c_pa *= 1.5;
    pd_calib_options opt = {.max_dstrain = 2e-3};
    opt.fit[PD_CAL_TAU_HAT_A] = opt.fit[PD_CAL_TAU_HAT_B] = opt.fit[PD_CAL_M_B] = opt.fit[PD_CAL_MU_C] = 1;
    pd_calib_result res;
    PD_EXPECT(pd_calibrate(&start, pts, n, &opt, &res, NULL, &err) == PD_OK, "%s", err.msg);
    pd_test_note(t, "%d iterations, cost %.3g -> %.3g, R2 %.8f, worst %.2e", res.iterations, res.cost_start,
                 res.cost_end, res.r2_all, res.worst_rel_all);
    PD_EXPECT_REL(res.fitted.tau_hat_a_pa, truth.tau_hat_a_pa, 0.01, "tau_hat_a recovered");
    PD_EXPECT_REL(res.fitted.tau_hat_b_pa, truth.tau_hat_b_pa, 0.01, "tau_hat_b recovered");
    PD_EXPECT_REL(res.fitted.m_b, truth.m_b, 0.01, "m_b recovered");
    PD_EXPECT_REL(res.fitted.mu_c_pa, truth.mu_c_pa, 0.01, "mu_c recovered");
    PD_EXPECT_INT(res.n_curves, 3, "three curves (one per rate)");
    for (int c = 0; c < res.n_curves; c++) {
        PD_EXPECT(res.curve[c].r2 > 0.99999, "curve %d R2 %g", c, res.curve[c].r2);
        PD_EXPECT(res.curve[c].worst_rel < 1e-3, "curve %d worst error %g", c, res.curve[c].worst_rel);
    }
    PD_EXPECT_NEAR(res.fitted.mu_a_pa, truth.mu_a_pa, 0, "unfitted parameters unchanged");
}

PD_TEST(calibrate, bounds_and_modulus_target)
{
    gsl_set_error_handler_off();
    pd_tnm_params truth;
    pd_tnm_params_pa6_provisional(&truth);
    pd_calib_point pts[4] = {
        {.rate_per_s = 1e-3, .strain_lo = -0.05, .strain_hi = -0.05},
        {.rate_per_s = 1e-3, .strain_lo = -0.2, .strain_hi = -0.2},
        {.rate_per_s = 1e3, .strain_lo = -0.05, .strain_hi = -0.05},
        {.rate_per_s = 1e3, .strain_lo = -0.2, .strain_hi = -0.2},
    };
    double model[4];
    pd_error err;
    PD_EXPECT(pd_calib_predict(&truth, pts, 4, 2e-3, model, &err) == PD_OK, "%s", err.msg);
    /* data demanding a much larger tau_A and mu_Bf than the partners allow */
    for (int i = 0; i < 4; i++)
        pts[i].stress_pa = 3.0 * model[i];
    pd_calib_options opt = {.max_dstrain = 2e-3, .max_iter = 15, .modulus_target_pa = 2.5e9, .modulus_weight = 1};
    opt.fit[PD_CAL_TAU_HAT_A] = opt.fit[PD_CAL_MU_BF] = opt.fit[PD_CAL_MU_A] = 1;
    pd_calib_result res;
    PD_EXPECT(pd_calibrate(&truth, pts, 4, &opt, &res, NULL, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(res.fitted.tau_hat_a_pa <= res.fitted.tau_hat_b_pa, "tau_hat_a %g <= tau_hat_b %g",
              res.fitted.tau_hat_a_pa, res.fitted.tau_hat_b_pa);
    PD_EXPECT(res.fitted.mu_bf_pa <= res.fitted.mu_bi_pa, "mu_bf %g <= mu_bi %g", res.fitted.mu_bf_pa,
              res.fitted.mu_bi_pa);
    PD_EXPECT(res.fitted.mu_a_pa >= truth.mu_a_pa / 20 && res.fitted.mu_a_pa <= truth.mu_a_pa * 20, "mu_a in its box");
    PD_EXPECT(pd_tnm_params_check(&res.fitted, &err) == PD_OK, "fitted set valid: %s", err.msg);
    pd_calib_options none = {0};
    PD_EXPECT(pd_calibrate(&truth, pts, 4, &none, &res, NULL, &err) == PD_EINVAL, "nothing to fit refused");
    pts[0].stress_pa = -pts[0].stress_pa;
    PD_EXPECT(pd_calibrate(&truth, pts, 4, &opt, &res, NULL, &err) == PD_EINVAL && strstr(err.msg, "opposite sign"),
              "sign mismatch refused: %s", err.msg);
}

#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>
#include "materials.h"

/* The CLI: T6 UHMWPE numbers at two rates as data, start from a perturbed set, recover Table 1's
 * tau_hat_B and m_B, and write a valid material file whose provenance names the command and the fit. */
PD_TEST(calibrate, cli_writes_a_material_with_provenance)
{
    char bin[512], data[] = "/tmp/pd-test-cal-XXXXXX", start[] = "/tmp/pd-test-cal-start-XXXXXX",
                   out[] = "/tmp/pd-test-cal-out-XXXXXX", cmd[2048];
    PD_EXPECT(pd_test_bin("polydep", bin, sizeof bin) != NULL, "polydep binary");
    int fd = mkstemp(data);
    FILE *fp = fdopen(fd, "w");
    fprintf(fp, "# tnm.md T6, UHMWPE, compression positive\nstrain_rate_per_s,true_strain,true_stress_MPa\n"
                "1e-2,0.05,21.86\n1e-2,0.1,25.98\n1e-2,0.2,29.15\n1e-2,0.5,38.07\n"
                "1e3,0.05,25.69\n1e3,0.1,33.57\n1e3,0.2,47.86\n1e3,0.5,56.94\n");
    fclose(fp);
    pd_material_set m;
    pd_error err;
    PD_EXPECT(pd_material_load_embedded("uhmwpe", &m, &err) == PD_OK, "%s", err.msg);
    m.tnm.tau_hat_b_pa = 28e6;
    m.tnm.m_b = 14;
    char *txt = pd_material_format(&m, "{\"summary\": \"perturbed start\"}", &err);
    pd_material_free(&m);
    fd = mkstemp(start);
    fp = fdopen(fd, "w");
    fputs(txt, fp);
    fclose(fp);
    free(txt);
    close(mkstemp(out));
    snprintf(cmd, sizeof cmd,
             "%s calibrate --start %s --data %s --compression --fit tau_hat_b,m_b --step 1e-3 --id uhmwpe_fit "
             "--version 9.9 --summary 'T6 numbers' --note data_status=test --out %s >/dev/null 2>&1",
             bin, start, data, out);
    int rc = system(cmd);
    pd_status lr = pd_material_load_file(out, &m, &err);
    /* the same curves as engineering values (compression positive): e = 1 - exp(-eps), s = sigma exp(eps) */
    static const double tr[8][3] = {{1e-2, 0.05, 21.86}, {1e-2, 0.1, 25.98}, {1e-2, 0.2, 29.15}, {1e-2, 0.5, 38.07},
                                    {1e3, 0.05, 25.69},  {1e3, 0.1, 33.57},  {1e3, 0.2, 47.86},  {1e3, 0.5, 56.94}};
    fp = fopen(data, "w");
    fprintf(fp, "strain_rate_per_s,eng_strain,eng_stress_MPa\n");
    for (int i = 0; i < 8; i++)
        fprintf(fp, "%g,%.17g,%.17g\n", tr[i][0], 1 - exp(-tr[i][1]), tr[i][2] * exp(tr[i][1]));
    fclose(fp);
    char out2[] = "/tmp/pd-test-cal-out2-XXXXXX", cmd2[2048];
    close(mkstemp(out2));
    snprintf(cmd2, sizeof cmd2,
             "%s calibrate --start %s --data %s --compression --engineering --fit tau_hat_b,m_b --step 1e-3 --out %s "
             ">/dev/null 2>&1",
             bin, start, data, out2);
    int rc2 = system(cmd2);
    pd_material_set m2;
    pd_status lr2 = pd_material_load_file(out2, &m2, &err);
    unlink(data);
    unlink(start);
    unlink(out);
    unlink(out2);
    PD_EXPECT(rc == 0, "%s failed", cmd);
    PD_EXPECT(lr == PD_OK, "written file loads: %s", err.msg);
    PD_EXPECT(rc2 == 0 && lr2 == PD_OK, "%s failed", cmd2);
    PD_EXPECT_REL(m2.tnm.tau_hat_b_pa, m.tnm.tau_hat_b_pa, 1e-6, "engineering input converted to the same fit");
    pd_material_free(&m2);
    PD_EXPECT_REL(m.tnm.tau_hat_b_pa, 20.1e6, 0.03, "tau_hat_b back near Table 1");
    PD_EXPECT_REL(m.tnm.m_b, 20, 0.05, "m_b back near Table 1");
    PD_EXPECT(strcmp(m.id, "uhmwpe_fit") == 0 && strcmp(m.version, "9.9") == 0, "identity options");
    PD_EXPECT(strstr(m.json, "\"command\"") && strstr(m.json, "calibrate --start"), "provenance has the command");
    PD_EXPECT(strstr(m.json, "\"r2\"") && strstr(m.json, "worst_error_percent"), "provenance has the fit figures");
    PD_EXPECT(strstr(m.json, "\"data_status\":\t\"test\"") || strstr(m.json, "\"data_status\": \"test\""),
              "notes are kept");
    pd_material_free(&m);
}

/* The shipped pa6 set: it meets the provisional targets as its provenance says (worst error 2.6 %), has
 * the measured scalars, and stays finite in impact-like compression (to the deletion strain, huge rate). */
PD_TEST(calibrate, shipped_pa6_meets_its_provenance)
{
    pd_material_set m;
    pd_error err;
    PD_EXPECT(pd_material_load_embedded("pa6", &m, &err) == PD_OK, "%s", err.msg);
    static const struct {
        double rate, lo, hi, mpa;
    } tg[13] = {{1e-3, 0.07, 0.10, 90}, {1e-3, 0.2, 0.2, 88}, {1e-3, 0.5, 0.5, 100},  {1e-3, 0.8, 0.8, 125},
                {1e-1, 0.07, 0.10, 98}, {1e-1, 0.2, 0.2, 95}, {1e-1, 0.5, 0.5, 105},  {1e3, 0.05, 0.08, 145},
                {1e3, 0.2, 0.2, 135},   {1e3, 0.4, 0.4, 130}, {5e3, 0.05, 0.08, 158}, {5e3, 0.2, 0.2, 145},
                {5e3, 0.4, 0.4, 138}};
    pd_calib_point pts[13];
    double model[13], worst = 0;
    for (int i = 0; i < 13; i++)
        pts[i] = (pd_calib_point){
            .rate_per_s = tg[i].rate, .strain_lo = -tg[i].hi, .strain_hi = -tg[i].lo, .stress_pa = -tg[i].mpa * 1e6};
    PD_EXPECT(pd_calib_predict(&m.tnm, pts, 13, 1e-3, model, &err) == PD_OK, "%s", err.msg);
    for (int i = 0; i < 13; i++)
        worst = fmax(worst, fabs(model[i] / pts[i].stress_pa - 1));
    pd_test_note(t, "pa6 vs provisional targets: worst error %.2f %%", 100 * worst);
    PD_EXPECT(worst < 0.03, "worst error %.2f %% (provenance: 2.61 %%)", 100 * worst);
    double g = pd_tnm_shear_modulus_pa(&m.tnm), k = pd_tnm_bulk_modulus_pa(&m.tnm);
    PD_EXPECT_REL(9 * k * g / (3 * k + g), 3e9, 0.01, "E0 near 3 GPa");
    PD_EXPECT_REL(k, 5.9e9, 1e-9, "K_tot 5.9 GPa");
    double cl = pd_tnm_wave_speed_m_s(&m.tnm, NULL, NULL, m.density_kg_m3);
    PD_EXPECT(cl > 2400 && cl < 2700, "c_L %g m/s near 2600", cl);
    PD_EXPECT(m.tnm.mu_bf_pa <= m.tnm.mu_bi_pa && m.tnm.tau_hat_a_pa <= m.tnm.tau_hat_b_pa, "PolyUMod bounds");
    /* impact-like: compression to the deletion strain at 1e9 /s in 0.05 steps, and simple shear */
    pd_tnm_state s;
    pd_tnm_state_init(&m.tnm, &s);
    for (int i = 1; i <= 20; i++) {
        double e = -0.05 * i, f[9] = {exp(-0.45 * e), 0, 0, 0, exp(e), 0, 0, 0, exp(-0.45 * e)}, sig[9];
        PD_EXPECT(pd_tnm_update_axi(&m.tnm, f, 0.05 / 1e9, &s, sig) == PD_OK, "compression step %d", i);
        PD_EXPECT(isfinite(sig[4]) && fabs(sig[4]) < 5e9, "finite stress %g", sig[4]);
    }
    pd_tnm_state_init(&m.tnm, &s);
    for (int i = 1; i <= 35; i++) {
        double f[9] = {1, 0.05 * i, 0, 0, 1, 0, 0, 0, 1}, sig[9]; /* shear to gamma 1.75 (von Mises ~1) */
        PD_EXPECT(pd_tnm_update_axi(&m.tnm, f, 0.05 / 1e7, &s, sig) == PD_OK, "shear step %d", i);
        PD_EXPECT(isfinite(sig[1]) && fabs(sig[1]) < 5e9, "finite shear stress %g", sig[1]);
    }
    pd_material_free(&m);
}

/* Points on curves of a known set, stresses off by +-3 % alternately (a misfit with a known size). */
static size_t noisy_points(const pd_tnm_params *truth, pd_calib_point *pts, double noise, pd_error *err)
{
    static const double rates[2] = {1e-3, 1e3}, strains[5] = {-0.02, -0.05, -0.1, -0.2, -0.4};
    size_t n = 0;
    for (int r = 0; r < 2; r++)
        for (int k = 0; k < 5; k++)
            pts[n++] = (pd_calib_point){.rate_per_s = rates[r], .strain_lo = strains[k], .strain_hi = strains[k]};
    double model[10];
    if (pd_calib_predict(truth, pts, n, 2e-3, model, err)) return 0;
    for (size_t i = 0; i < n; i++)
        pts[i].stress_pa = model[i] * (1.0 + (i % 2 ? noise : -noise));
    return n;
}

PD_TEST(calibrate, covariance_scales_as_least_squares)
{
    gsl_set_error_handler_off();
    pd_tnm_params truth;
    pd_tnm_params_pa6_provisional(&truth);
    truth.m_b = 40;
    pd_calib_point pts[20];
    pd_error err;
    size_t n = noisy_points(&truth, pts, 0.03, &err);
    PD_EXPECT(n == 10, "%s", err.msg);
    pd_calib_options opt = {.max_dstrain = 2e-3};
    opt.fit[PD_CAL_TAU_HAT_A] = opt.fit[PD_CAL_TAU_HAT_B] = opt.fit[PD_CAL_MU_C] = 1;
    pd_calib_covar a, b, d;
    PD_EXPECT(pd_calib_covariance(&truth, &truth, pts, n, &opt, &a, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT_INT(a.np, 3, "three free unknowns");
    PD_EXPECT_INT(a.dof, 7, "10 residuals - 3 unknowns");
    /* residuals are exactly +-0.03/(1 -+ 0.03) at the truth: s^2 = sum r^2 / 7 */
    double ss = 0;
    for (size_t i = 0; i < n; i++) {
        double r = 1.0 / (1.0 + (i % 2 ? 0.03 : -0.03)) - 1.0;
        ss += r * r;
    }
    PD_EXPECT_REL(a.s2, ss / 7, 1e-6, "residual variance");
    for (int i = 0; i < 3; i++) {
        PD_EXPECT(a.cov[i][i] > 0, "variance %d positive: %g", i, a.cov[i][i]);
        for (int j = 0; j < 3; j++)
            PD_EXPECT_NEAR(a.cov[i][j], a.cov[j][i], 1e-12 * fabs(a.cov[i][i]), "symmetric");
    }
    /* all weights doubled: s^2 x 4, (J^T J)^-1 / 4, the covariance unchanged */
    for (size_t i = 0; i < n; i++)
        pts[i].weight = 2;
    PD_EXPECT(pd_calib_covariance(&truth, &truth, pts, n, &opt, &b, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT_REL(b.s2, 4 * a.s2, 1e-9, "s^2 with doubled weights");
    for (int i = 0; i < 3; i++)
        PD_EXPECT_REL(b.cov[i][i], a.cov[i][i], 1e-6, "covariance independent of weights");
    /* every point twice: J^T J doubles, s^2 = 2 S / (2n - p): covariance x (n - p) / (2n - p) = 7/17 */
    for (size_t i = 0; i < n; i++) {
        pts[i].weight = 1;
        pts[n + i] = pts[i];
    }
    PD_EXPECT(pd_calib_covariance(&truth, &truth, pts, 2 * n, &opt, &d, &err) == PD_OK, "%s", err.msg);
    for (int i = 0; i < 3; i++)
        PD_EXPECT_REL(d.cov[i][i], a.cov[i][i] * 7.0 / 17.0, 1e-6, "duplicated data");
    pd_test_note(t, "relative sd: tau_hat_a %.3g, tau_hat_b %.3g, mu_c %.3g", a.rel_sd[PD_CAL_TAU_HAT_A],
                 a.rel_sd[PD_CAL_TAU_HAT_B], a.rel_sd[PD_CAL_MU_C]);
}

PD_TEST(calibrate, covariance_holds_parameters_on_bounds)
{
    gsl_set_error_handler_off();
    pd_tnm_params truth;
    pd_tnm_params_pa6_provisional(&truth);
    pd_calib_point pts[10];
    pd_error err;
    size_t n = noisy_points(&truth, pts, 0.02, &err);
    PD_EXPECT(n == 10, "%s", err.msg);
    pd_calib_options opt = {.max_dstrain = 2e-3};
    opt.fit[PD_CAL_MU_C] = opt.fit[PD_CAL_M_B] = 1;
    opt.lo[PD_CAL_M_B] = truth.m_b; /* m_b exactly on its lower bound */
    opt.hi[PD_CAL_M_B] = 10 * truth.m_b;
    pd_calib_covar cv;
    PD_EXPECT(pd_calib_covariance(&truth, &truth, pts, n, &opt, &cv, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(cv.on_bound[PD_CAL_M_B] && !cv.on_bound[PD_CAL_MU_C] && cv.np == 1 && cv.idx[0] == PD_CAL_MU_C,
              "m_b held on its bound, mu_c free (np %d)", cv.np);
    PD_EXPECT(cv.rel_sd[PD_CAL_M_B] == 0 && cv.rel_sd[PD_CAL_MU_C] > 0, "sd of the held parameter is 0");
}

PD_TEST(calibrate, ensemble_draws_the_covariance)
{
    pd_calib_covar cv;
    memset(&cv, 0, sizeof cv);
    cv.np = 2;
    cv.z[0] = 1.0, cv.z[1] = -2.0;
    cv.cov[0][0] = 1.0, cv.cov[0][1] = cv.cov[1][0] = 0.6, cv.cov[1][1] = 2.0;
    enum { N = 20000 };
    static double z[2 * N];
    pd_error err;
    PD_EXPECT(pd_calib_draw_z(&cv, N, 16, z, &err) == PD_OK, "%s", err.msg);
    double m0 = 0, m1 = 0, c00 = 0, c01 = 0, c11 = 0;
    for (int i = 0; i < N; i++)
        m0 += z[2 * i] / N, m1 += z[2 * i + 1] / N;
    for (int i = 0; i < N; i++) {
        double a = z[2 * i] - m0, b = z[2 * i + 1] - m1;
        c00 += a * a / (N - 1), c01 += a * b / (N - 1), c11 += b * b / (N - 1);
    }
    /* sampling error of a variance ~ sqrt(2/N) = 1 %: 5 % is > 4 sigma */
    PD_EXPECT_NEAR(m0, 1.0, 0.05, "mean 0");
    PD_EXPECT_NEAR(m1, -2.0, 0.05, "mean 1");
    PD_EXPECT_REL(c00, 1.0, 0.05, "var 0");
    PD_EXPECT_REL(c01, 0.6, 0.08, "cov 01");
    PD_EXPECT_REL(c11, 2.0, 0.05, "var 1");
    double again[4];
    PD_EXPECT(pd_calib_draw_z(&cv, 2, 16, again, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(again[0] == z[0] && again[3] == z[3], "the same seed gives the same members");
}

PD_TEST(calibrate, ensemble_members_honour_bounds)
{
    gsl_set_error_handler_off();
    pd_tnm_params truth;
    pd_tnm_params_pa6_provisional(&truth);
    truth.m_b = 40;
    pd_calib_options opt = {.max_dstrain = 2e-3};
    opt.fit[PD_CAL_MU_BI] = opt.fit[PD_CAL_MU_BF] = opt.fit[PD_CAL_MU_C] = 1;
    pd_calib_covar cv;
    memset(&cv, 0, sizeof cv);
    cv.np = 3; /* mu_bi, mu_bf, mu_c in the fit's order, very wide in z */
    cv.idx[0] = PD_CAL_MU_BI, cv.idx[1] = PD_CAL_MU_BF, cv.idx[2] = PD_CAL_MU_C;
    for (int i = 0; i < 3; i++)
        cv.cov[i][i] = 25.0;
    pd_tnm_params m[64];
    pd_error err;
    PD_EXPECT(pd_calib_ensemble(&truth, &truth, &opt, &cv, 64, 7, m, &err) == PD_OK, "%s", err.msg);
    int differ = 0;
    for (int i = 0; i < 64; i++) {
        PD_EXPECT(m[i].mu_bf_pa <= m[i].mu_bi_pa, "member %d: mu_bf %g > mu_bi %g", i, m[i].mu_bf_pa, m[i].mu_bi_pa);
        PD_EXPECT(m[i].mu_c_pa >= truth.mu_c_pa / 20 * (1 - 1e-12) && m[i].mu_c_pa <= truth.mu_c_pa * 20 * (1 + 1e-12),
                  "member %d: mu_c %g outside start/20..start*20", i, m[i].mu_c_pa);
        PD_EXPECT(m[i].mu_a_pa == truth.mu_a_pa, "unfitted parameters kept");
        differ += m[i].mu_c_pa != m[0].mu_c_pa;
    }
    PD_EXPECT(differ > 50, "members differ (%d of 63)", differ);
}
