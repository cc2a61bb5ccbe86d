/* test_tnm_fast.c — the fast elementary functions of the TNM update (docs/tnm.md sec. 2.1) against the libm
 * functions they replace, and the fast update against the reference path (exact_functions = 1) at the
 * material point and in the impact solver, with the error bounds docs/tnm.md states. */
#include <math.h>
#include <pthread.h>
#include <string.h>
#include "harness.h"
#include "polydep/impact.h"
#include "polydep/tnm.h"

/* Largest relative difference of fn(x) fast vs libm over n points of [lo, hi]. */
static double worst_rel(pd_tnm_fn fn, double lo, double hi, int n, double *where)
{
    double worst = 0;
    for (int i = 0; i <= n; i++) {
        double x = lo + (hi - lo) * i / n;
        double a = pd_tnm_elementary(fn, x, 0), b = pd_tnm_elementary(fn, x, 1);
        double e = b == 0 ? fabs(a) : fabs(a - b) / fabs(b);
        if (e > worst) {
            worst = e;
            *where = x;
        }
    }
    return worst;
}

PD_TEST(tnm_fast, tan_continued_fraction_within_stated_bound)
{
    double at = 0, e = worst_rel(PD_TNM_FN_TAN, 0.0, 1.3341, 200000, &at);
    pd_test_note(t, "tan: max relative difference to libm %.2e at x = %.4f", e, at);
    PD_EXPECT(e < 2e-15, "tan by the continued fraction off by %.2e (stated < 2e-15)", e);
    /* the inverse Langevin built on it, over the whole range */
    double worst = 0;
    for (int i = 0; i < 100000; i++) {
        double y = i / 100000.0, a = pd_tnm_inv_langevin(y), b = pd_tnm_inv_langevin_libm(y);
        if (fabs(a - b) / b > worst) worst = fabs(a - b) / b;
    }
    pd_test_note(t, "inverse Langevin: max relative difference to the libm form %.2e", worst);
    PD_EXPECT(worst < 2e-15, "L^-1 off by %.2e", worst);
}

PD_TEST(tnm_fast, series_exp_log_and_j_power_within_stated_bounds)
{
    double at = 0;
    double e_exp = worst_rel(PD_TNM_FN_EXP, -0.0156, 0.0156, 100000, &at);
    pd_test_note(t, "exp series: %.2e at %.4f", e_exp, at);
    PD_EXPECT(e_exp < 4e-16, "exp series off by %.2e (stated < 4e-16)", e_exp);
    /* ln near 1: absolute error (ln 1 = 0) */
    double e_log = 0;
    for (int i = 0; i <= 100000; i++) {
        double r = 1.0 - 0.0156 + 0.0312 * i / 100000;
        double d = fabs(pd_tnm_elementary(PD_TNM_FN_LOG_NEAR1, r, 0) - log(r));
        if (d > e_log) e_log = d;
    }
    pd_test_note(t, "ln series: max absolute error %.2e", e_log);
    PD_EXPECT(e_log < 1e-17, "ln series off by %.2e (stated < 1e-17 absolute)", e_log);
    double e_j = worst_rel(PD_TNM_FN_J_M23, 1.0 - 0.0156, 1.0 + 0.0156, 100000, &at);
    pd_test_note(t, "J^(-2/3) series: %.2e at %.4f", e_j, at);
    PD_EXPECT(e_j < 2e-15, "J^(-2/3) off by %.2e (stated < 2e-15)", e_j);
    /* the longer series to u^17 on 1/64 <= |J - 1| < 1/8 */
    double e_j2 = worst_rel(PD_TNM_FN_J_M23, 1.0 - 0.1249, 1.0 + 0.1249, 100000, &at);
    pd_test_note(t, "J^(-2/3) series to u^17: %.2e at %.4f", e_j2, at);
    PD_EXPECT(e_j2 < 2e-15, "J^(-2/3) on |J - 1| < 1/8 off by %.2e (stated < 2e-15)", e_j2);
    /* outside the series ranges the fast forms are the libm calls */
    PD_EXPECT_NEAR(pd_tnm_elementary(PD_TNM_FN_EXP, 0.5, 0), exp(0.5), 0, "exp(0.5) is libm's");
    PD_EXPECT_NEAR(pd_tnm_elementary(PD_TNM_FN_J_M23, 0.8, 0), pow(0.8, -2.0 / 3.0), 1e-15, "J = 0.8");
    PD_EXPECT_NEAR(pd_tnm_elementary(PD_TNM_FN_J_M23, 0.88, 0), pow(0.88, -2.0 / 3.0), 2e-15, "J = 0.88");
}

/* The chain factor c = L^-1(y)/y and dc3 = (dc/dy)/(3y) as the update evaluates them, from y^2 without a square
 * root (docs/tnm.md sec. 2.1), against the libm form through y = sqrt(y^2), over 0 < y < the switch point 0.839
 * and a little past it (where both are the same code): rounding only (dc3 from y = 0.2). The value at y -> 0 is the
 * closed form C1 C2 + C3 of Bergstrom's approximation, its derivative (2/3) C1 C2^3 / 3. */
PD_TEST(tnm_fast, chain_factor_without_square_root_matches_the_libm_form)
{
    double wc = 0, wd = 0, at = 0;
    for (int i = 1; i <= 100000; i++) {
        double y = 0.9 * i / 100000, y2 = y * y;
        double c = pd_tnm_elementary(PD_TNM_FN_CHAIN_C, y2, 0), cr = pd_tnm_elementary(PD_TNM_FN_CHAIN_C, y2, 1);
        double d = pd_tnm_elementary(PD_TNM_FN_CHAIN_DC3, y2, 0), dr = pd_tnm_elementary(PD_TNM_FN_CHAIN_DC3, y2, 1);
        if (fabs(c - cr) / cr > wc) wc = fabs(c - cr) / cr;
        if (y >= 0.2 && fabs(d - dr) / dr > wd) {
            wd = fabs(d - dr) / dr;
            at = y;
        }
    }
    pd_test_note(t, "chain factor: c within %.2e, dc3 within %.2e relative (at y = %.3f)", wc, wd, at);
    PD_EXPECT(wc < 4e-15, "c off by %.2e relative (stated < 4e-15)", wc);
    /* dc3 is a difference in the libm form (L^-1'(y) - L^-1(y)/y): its rounding grows as 1/y^2 at small y, so
     * it is compared from y = 0.2 (the update has y >= 1 / lambda_L, lambda_L <= 5) */
    PD_EXPECT(wd < 1e-13, "dc3 off by %.2e relative (stated < 1e-13)", wd);
    double c1c2 = 1.31435 * 1.59;
    PD_EXPECT_NEAR(pd_tnm_elementary(PD_TNM_FN_CHAIN_C, 1e-16, 0), c1c2 + 0.911249, 1e-13, "c at y -> 0");
    PD_EXPECT_NEAR(pd_tnm_elementary(PD_TNM_FN_CHAIN_DC3, 1e-16, 0), 2.0 / 9.0 * c1c2 * 1.59 * 1.59, 1e-13,
                   "dc3 at y -> 0");
}

/* Impact-like block deformation at step i of a cycle with amplitude amp (as tests/bench/tnm.c). */
static void cycle_f(long i, double amp, double f[9])
{
    double ph = 2.0 * M_PI * (double)(i % 400) / 400.0;
    double ez = -0.2 * amp * (1.0 - cos(ph)), g = 0.15 * amp * sin(ph), er = -0.36 * ez;
    memset(f, 0, 9 * sizeof *f);
    f[0] = exp(er);
    f[1] = g;
    f[4] = exp(ez);
    f[8] = exp(er);
}

/* The fast update against the reference over dt 1e-12 .. 1e-3 s (every regime: elastic, fast path, explicit
 * small-flow return, full Newton) and two amplitudes: stress within 1e-7 of the largest stress of the run
 * (docs/tnm.md sec. 2.1: the explicit small-flow return is O(x^2) ~ 1e-8 of tau), Fv within 1e-8. */
PD_TEST(tnm_fast, update_matches_the_reference_path)
{
    static const double dts[4] = {1e-12, 1e-10, 1e-7, 1e-3};
    double worst_s = 0, worst_fv = 0, worst_d = 0;
    for (int set = 0; set < 2; set++)
        for (int k = 0; k < 4; k++)
            for (int a = 0; a < 2; a++) {
                pd_tnm_params p, q;
                if (set == 0)
                    pd_tnm_params_pa6_provisional(&p);
                else
                    pd_tnm_params_uhmwpe(&p);
                q = p;
                q.exact_functions = 1;
                pd_tnm_state s, r;
                pd_tnm_state_init(&p, &s);
                pd_tnm_state_init(&q, &r);
                double smax = 0, ds = 0, dfv = 0;
                for (long i = 1; i <= 800; i++) {
                    double f[9], sig[9], sig_r[9];
                    cycle_f(i, a ? 1.0 : 0.05, f);
                    PD_EXPECT(pd_tnm_update_axi(&p, f, dts[k], &s, sig) == PD_OK, "fast update");
                    PD_EXPECT(pd_tnm_update_axi(&q, f, dts[k], &r, sig_r) == PD_OK, "reference update");
                    for (int c = 0; c < 9; c++) {
                        if (fabs(sig_r[c]) > smax) smax = fabs(sig_r[c]);
                        if (fabs(sig[c] - sig_r[c]) > ds) ds = fabs(sig[c] - sig_r[c]);
                        if (fabs(s.fv_a[c] - r.fv_a[c]) > dfv) dfv = fabs(s.fv_a[c] - r.fv_a[c]);
                        if (fabs(s.fv_b[c] - r.fv_b[c]) > dfv) dfv = fabs(s.fv_b[c] - r.fv_b[c]);
                    }
                }
                double dd = fabs(s.dissipated_j_m3 - r.dissipated_j_m3) / (fabs(r.dissipated_j_m3) + 1e-300);
                if (ds / smax > worst_s) worst_s = ds / smax;
                if (dfv > worst_fv) worst_fv = dfv;
                if (r.dissipated_j_m3 > 1e-6 * smax && dd > worst_d) worst_d = dd;
                PD_EXPECT(ds < 1e-7 * smax, "%s dt %g amp %d: stress off by %.2e of max", set ? "uhmwpe" : "pa6",
                          dts[k], a, ds / smax);
                PD_EXPECT(dfv < 1e-8, "Fv off by %.2e", dfv);
            }
    pd_test_note(t, "fast vs reference: stress %.2e of max, Fv %.2e, dissipation %.2e relative", worst_s, worst_fv,
                 worst_d);
    PD_EXPECT(worst_d < 1e-5, "dissipation off by %.2e", worst_d);
}

/* The same through the full 3x3 path (rotated out of the block form). */
/* The free energy on the fast path (G differences by a Taylor series near the rest stretch, else as the log
 * of a ratio of cos^2, docs/tnm.md sec. 2.1) against the libm form on the same states, from rest to near
 * locking (chain stretch up to ~1.5 of lambda_L 1.7): relative agreement 1e-9 or better. */
PD_TEST(tnm_fast, free_energy_matches_the_reference)
{
    pd_tnm_params p, q;
    pd_tnm_params_pa6_provisional(&p);
    q = p;
    q.exact_functions = 1;
    pd_tnm_state s;
    pd_tnm_state_init(&p, &s);
    double worst = 0, wmax = 0;
    for (long i = 1; i <= 1600; i++) {
        double f[9], sig[9];
        cycle_f(i, 3.0, f);
        PD_EXPECT(pd_tnm_update_axi(&p, f, 1e-9, &s, sig) == PD_OK, "update");
        double a = pd_tnm_free_energy_j_m3(&p, &s, f), b = pd_tnm_free_energy_j_m3(&q, &s, f);
        if (b > wmax) wmax = b;
        double e = fabs(a - b) / (fabs(b) + 1.0);
        if (e > worst) worst = e;
    }
    pd_test_note(t, "free energy fast vs reference: %.2e relative (largest %.3g J/m^3)", worst, wmax);
    PD_EXPECT(wmax > 1e6, "the path reached %g J/m^3 only", wmax);
    PD_EXPECT(worst < 1e-9, "free energy off by %.2e relative", worst);
}

PD_TEST(tnm_fast, full_path_matches_the_reference_path)
{
    pd_tnm_params p, q;
    pd_tnm_params_pa6_provisional(&p);
    q = p;
    q.exact_functions = 1;
    double c = cos(0.4), s_ = sin(0.4), rot[9] = {c, 0, -s_, 0, 1, 0, s_, 0, c};
    pd_tnm_state s, r;
    pd_tnm_state_init(&p, &s);
    pd_tnm_state_init(&q, &r);
    double smax = 0, ds = 0;
    for (long i = 1; i <= 800; i++) {
        double f[9], fq[9], sig[9], sig_r[9];
        cycle_f(i, 1.0, f);
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                fq[3 * a + b] = rot[3 * a] * f[b] + rot[3 * a + 1] * f[3 + b] + rot[3 * a + 2] * f[6 + b];
        PD_EXPECT(pd_tnm_update(&p, fq, 1e-9, &s, sig) == PD_OK, "fast");
        PD_EXPECT(pd_tnm_update(&q, fq, 1e-9, &r, sig_r) == PD_OK, "reference");
        for (int k = 0; k < 9; k++) {
            if (fabs(sig_r[k]) > smax) smax = fabs(sig_r[k]);
            if (fabs(sig[k] - sig_r[k]) > ds) ds = fabs(sig[k] - sig_r[k]);
        }
    }
    pd_test_note(t, "full path: stress off by %.2e of max", ds / smax);
    PD_EXPECT(smax > 1e7 && ds < 1e-7 * smax, "stress off by %.2e of max %g", ds / smax, smax);
}

/* eta of a few impacts (coarse mesh) with the fast and the reference TNM functions: |d eta| <= 1e-3, the
 * tolerance of the 27-point grid check against the solver before the change (tests/bench/vs_baseline.sh). */
PD_TEST(tnm_fast, impact_eta_matches_the_reference_path)
{
    static const double cases[3][3] = {{8.96, 30, 300}, {2.95, 10, 200}, {10.95, 50, 400}};
    double worst = 0;
    for (int k = 0; k < 3; k++) {
        double eta[2];
        for (int ex = 0; ex < 2; ex++) {
            pd_tnm_params p;
            pd_tnm_params_pa6_provisional(&p);
            p.exact_functions = ex;
            pd_impact_input in;
            pd_impact_input_defaults(&in);
            in.particle_density_kg_m3 = 1000 * cases[k][0];
            in.particle_diameter_m = 1e-6 * cases[k][1];
            in.velocity_m_s = cases[k][2];
            in.tnm = &p;
            in.substrate_density_kg_m3 = 1140;
            in.mesh = PD_MESH_COARSE;
            pd_impact_result res;
            pd_error err;
            PD_EXPECT(pd_impact_run(&in, &res, &err) == PD_OK, "impact run: %s", err.msg);
            eta[ex] = res.eta;
            pd_impact_result_free(&res);
        }
        double d = fabs(eta[0] - eta[1]);
        if (d > worst) worst = d;
        PD_EXPECT(d <= 1e-3, "case %d: eta %.6f fast vs %.6f reference", k, eta[0], eta[1]);
    }
    pd_test_note(t, "largest |d eta| fast vs reference over 3 coarse impacts: %.2e", worst);
}

/* The wave speed from the I1* the axisymmetric update keeps in the state equals the one recomputed from Fv
 * (kept values dropped), along a flowing cycle; a different F than the update's is recomputed. */
PD_TEST(tnm_fast, wave_speed_from_kept_invariants)
{
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    pd_tnm_state s;
    pd_tnm_state_init(&p, &s);
    double worst = 0, cmin = INFINITY, cmax = 0;
    for (long i = 1; i <= 1600; i++) {
        double f[9], sig[9];
        cycle_f(i, 3.0, f);
        PD_EXPECT(pd_tnm_update_axi(&p, f, 1e-9, &s, sig) == PD_OK, "update");
        PD_EXPECT(s.i1_a >= 3.0 * (1 - 1e-12) && s.i1_b >= 3.0 * (1 - 1e-12), "I1* kept: %g %g", s.i1_a, s.i1_b);
        pd_tnm_state r = s;
        r.i1_a = r.i1_b = 0;
        double a = pd_tnm_wave_speed_m_s(&p, &s, f, 1140), b = pd_tnm_wave_speed_m_s(&p, &r, f, 1140);
        if (fabs(a - b) / b > worst) worst = fabs(a - b) / b;
        if (b < cmin) cmin = b;
        if (b > cmax) cmax = b;
        double g[9];
        memcpy(g, f, sizeof g);
        g[4] *= 1.01; /* not the F of the update: the kept values must not be used */
        double c = pd_tnm_wave_speed_m_s(&p, &s, g, 1140), d = pd_tnm_wave_speed_m_s(&p, &r, g, 1140);
        PD_EXPECT(c == d, "another F: %.17g vs recomputed %.17g", c, d);
    }
    pd_test_note(t, "wave speed from kept I1*: %.2e relative (%.0f..%.0f m/s)", worst, cmin, cmax);
    PD_EXPECT(cmax > 1.05 * cmin, "the path did not stiffen: %g..%g m/s", cmin, cmax);
    PD_EXPECT(worst < 1e-12, "kept vs recomputed wave speed off by %.2e", worst);
}

/* The per-thread cache of parameter-derived values starts empty in a new thread: the first updates there
 * (PA6, q = 0, a value an empty cache also holds) must match the reference path. */
typedef struct fresh_run {
    double worst, smax;
    int rc;
} fresh_run;

static void *fresh_thread(void *arg)
{
    fresh_run *fr = arg;
    pd_tnm_params p, q;
    pd_tnm_params_pa6_provisional(&p);
    q = p;
    q.exact_functions = 1;
    pd_tnm_state s, r;
    pd_tnm_state_init(&p, &s);
    pd_tnm_state_init(&q, &r);
    for (long i = 1; i <= 50; i++) {
        double f[9], sig[9], sig_r[9];
        cycle_f(i, 1.0, f);
        if (pd_tnm_update_axi(&p, f, 1e-9, &s, sig) || pd_tnm_update_axi(&q, f, 1e-9, &r, sig_r)) fr->rc = 1;
        for (int k = 0; k < 9; k++) {
            if (fabs(sig_r[k]) > fr->smax) fr->smax = fabs(sig_r[k]);
            if (fabs(sig[k] - sig_r[k]) > fr->worst) fr->worst = fabs(sig[k] - sig_r[k]);
        }
    }
    return NULL;
}

PD_TEST(tnm_fast, fresh_thread_matches_the_reference)
{
    fresh_run fr = {0, 0, 0};
    pthread_t th;
    PD_EXPECT(pthread_create(&th, NULL, fresh_thread, &fr) == 0, "thread");
    pthread_join(th, NULL);
    PD_EXPECT(fr.rc == 0, "an update failed");
    PD_EXPECT(fr.smax > 1e6 && fr.worst < 1e-7 * fr.smax, "stress off by %.2e of max %g", fr.worst / fr.smax, fr.smax);
}
