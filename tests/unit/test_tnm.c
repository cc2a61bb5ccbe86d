/* test_tnm.c — the Three Network Model at a material point against the checks of research/tnm.md sec. 5
 * (T1..T17): closed forms, invariants and the independent reference numbers tabulated there. */
#include <math.h>
#include <string.h>
#include "harness.h"
#include "polydep/tnm.h"
#include "polydep/tnm_driver.h"

#define MPA 1e6

/* ---- helpers ---- */

/* Uniaxial stress at constant true strain rate from the current point to strain `to` in steps of de,
 * recording sigma_zz (MPa) at the strains in at[] (n_at of them, in the order they are reached). */
static int ramp(const pd_tnm_params *p, pd_tnm_point *pt, double to, double rate, double de, const double *at,
                double *out, int n_at)
{
    pd_error err;
    double from = pt->ax_log_strain;
    long n = lround(fabs(to - from) / de);
    double step = (to - from) / n;
    int k = 0;
    for (long i = 1; i <= n; i++) {
        double ax = from + i * step;
        if (pd_tnm_uniaxial_step(p, pt, ax, fabs(step) / rate, &err)) return -1;
        while (k < n_at && fabs(ax - at[k]) < 0.5 * fabs(step))
            out[k++] = pt->sigma_pa[4] / MPA;
    }
    return k == n_at ? 0 : -1;
}

static double det3(const double a[9])
{
    return a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) + a[2] * (a[3] * a[7] - a[4] * a[6]);
}

static void mul3(const double a[9], const double b[9], double r[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

static void transpose3(const double a[9], double r[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[3 * j + i] = a[3 * i + j];
}

/* Rotation by angle phi about the unit axis n (Rodrigues). */
static void rotation(double phi, double nx, double ny, double nz, double q[9])
{
    double l = sqrt(nx * nx + ny * ny + nz * nz), c = cos(phi), s = sin(phi);
    nx /= l;
    ny /= l;
    nz /= l;
    double n[3] = {nx, ny, nz};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            q[3 * i + j] = (i == j ? c : 0.0) + (1 - c) * n[i] * n[j];
    q[1] -= s * nz;
    q[2] += s * ny;
    q[3] += s * nz;
    q[5] -= s * nx;
    q[6] -= s * ny;
    q[7] += s * nx;
}

/* A general 3x3 deformation (stretch, shear, volume change) at time fraction t of a load cycle. */
static void general_f(double t, double f[9])
{
    f[0] = 1.0 + 0.25 * sin(2 * M_PI * t);
    f[1] = 0.30 * sin(M_PI * t);
    f[2] = 0.05 * t;
    f[3] = -0.10 * sin(3 * M_PI * t);
    f[4] = 1.0 - 0.30 * sin(M_PI * t);
    f[5] = 0.12 * t * (1 - t);
    f[6] = 0.02 * t;
    f[7] = -0.08 * sin(2 * M_PI * t);
    f[8] = 1.0 + 0.10 * sin(M_PI * t);
}

static double max_abs_diff(const double *a, const double *b, int n)
{
    double m = 0;
    for (int i = 0; i < n; i++)
        if (fabs(a[i] - b[i]) > m) m = fabs(a[i] - b[i]);
    return m;
}

/* Closed-form hyperelastic sum (no flow): eight-chain A, B (mu_Bi), C with the q term, bulk terms,
 * written independently of solver/tnm.c from tnm.md sec. 1.2-1.4 (per-network kappa). */
static void hyperelastic_sum(const pd_tnm_params *p, const double f[9], double sig[9])
{
    double J = det3(f), ft[9], b[9], bb[9];
    transpose3(f, ft);
    mul3(f, ft, b);
    for (int i = 0; i < 9; i++)
        b[i] *= pow(J, -2.0 / 3.0);
    mul3(b, b, bb);
    double i1 = b[0] + b[4] + b[8], i2 = 0.5 * (i1 * i1 - (bb[0] + bb[4] + bb[8]));
    double lam = sqrt(i1 / 3.0), l0 = pd_tnm_inv_langevin(1.0 / p->lambda_lock);
    double r = pd_tnm_inv_langevin(lam / p->lambda_lock) / l0;
    double muab = p->mu_a_pa + p->mu_bi_pa, muc = p->mu_c_pa / (1 + p->q);
    for (int i = 0; i < 9; i++) {
        double d = (i % 4 == 0) ? 1.0 : 0.0;
        sig[i] = (muab + muc) * r / (J * lam) * (b[i] - i1 / 3 * d) +
                 muc * p->q / J * (i1 * b[i] - bb[i] - 2.0 / 3.0 * i2 * d) + 3 * p->kappa_pa * (J - 1) * d;
    }
}

/* ---- T1 ---- */
PD_TEST(tnm, stress_free_reference)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    pd_tnm_state s;
    pd_tnm_state_init(&p, &s);
    double f[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, sig[9];
    for (int k = 0; k < 3; k++) {
        PD_EXPECT(pd_tnm_update(&p, f, 1e-3, &s, sig) == PD_OK, "update at F = I");
        for (int i = 0; i < 9; i++)
            PD_EXPECT_NEAR(sig[i], 0.0, 1e-6, "sigma(F = I), Pa");
        PD_EXPECT(pd_tnm_update_axi(&p, f, 1e-3, &s, sig) == PD_OK, "axi update at F = I");
        for (int i = 0; i < 9; i++)
            PD_EXPECT_NEAR(sig[i], 0.0, 1e-6, "axi sigma(F = I), Pa");
    }
    PD_EXPECT_NEAR(s.dissipated_j_m3, 0.0, 1e-12, "no dissipation at F = I");
    PD_EXPECT_NEAR(s.mu_b_pa, p.mu_bi_pa, 1e-6, "mu_B unchanged");
}

/* ---- T2: secant at 1e-5, 1e7/s; E0 = 9 K0 G0 / (3 K0 + G0), nu0 ---- */
PD_TEST(tnm, small_strain_moduli)
{
    const double e_want[3] = {1495.1, 1494.2, 1468.0}, nu_want[3] = {0.4862, 0.4852, 0.4592};
    const pd_tnm_kappa_mode modes[3] = {PD_TNM_KAPPA_PER_NETWORK, PD_TNM_KAPPA_PAPER, PD_TNM_KAPPA_TOTAL};
    for (int m = 0; m < 3; m++) {
        pd_tnm_params p;
        pd_tnm_params_uhmwpe(&p);
        p.kappa_mode = modes[m];
        pd_tnm_point pt;
        pd_tnm_point_init(&p, &pt);
        pd_error err;
        PD_EXPECT(pd_tnm_uniaxial_step(&p, &pt, -1e-5, 1e-5 / 1e7, &err) == PD_OK, "%s", err.msg);
        double e = pt.sigma_pa[4] / -1e-5 / MPA, nu = -pt.lat_log_strain / pt.ax_log_strain;
        PD_EXPECT_REL(e, e_want[m], 2e-4, "secant E0 (MPa), tnm.md T2");
        PD_EXPECT_NEAR(nu, nu_want[m], 3e-4, "nu0, tnm.md T2");
        double g0 = pd_tnm_shear_modulus_pa(&p), k0 = pd_tnm_bulk_modulus_pa(&p);
        PD_EXPECT_REL(g0, 503e6, 1e-12, "G0 = mu_A + mu_Bi + mu_C");
        PD_EXPECT_REL(e * MPA, 9 * k0 * g0 / (3 * k0 + g0), 2e-4, "E0 = 9KG/(3K+G)");
    }
}

/* ---- T4: flow off -> closed-form hyperelastic sum, Fv = I ---- */
PD_TEST(tnm, no_flow_degeneracy)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    p.tau_hat_a_pa = p.tau_hat_b_pa = 1e30;
    pd_tnm_state s, sa;
    pd_tnm_state_init(&p, &s);
    pd_tnm_state_init(&p, &sa);
    const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int i = 1; i <= 200; i++) {
        double tf = i <= 100 ? i / 100.0 : 1.0, f[9], sig[9], want[9];
        general_f(tf, f); /* ramp, then hold */
        PD_EXPECT(pd_tnm_update(&p, f, 0.1, &s, sig) == PD_OK, "update");
        hyperelastic_sum(&p, f, want);
        for (int k = 0; k < 9; k++)
            PD_EXPECT_NEAR(sig[k], want[k], 1e-10 * 1e9 + 1e-10 * fabs(want[k]), "sigma");
        PD_EXPECT(max_abs_diff(s.fv_a, eye, 9) < 1e-12 && max_abs_diff(s.fv_b, eye, 9) < 1e-12, "Fv stays I");
        /* axisymmetric path on a block deformation */
        double fa[9] = {f[0], f[1], 0, f[3], f[4], 0, 0, 0, f[8]};
        PD_EXPECT(pd_tnm_update_axi(&p, fa, 0.1, &sa, sig) == PD_OK, "axi update");
        hyperelastic_sum(&p, fa, want);
        for (int k = 0; k < 9; k++)
            PD_EXPECT_NEAR(sig[k], want[k], 1e-10 * 1e9 + 1e-10 * fabs(want[k]), "axi sigma");
    }
    PD_EXPECT_NEAR(s.dissipated_j_m3, 0.0, 1e-9, "no dissipation without flow");
}

/* ---- T5: det Fv = 1 to 1e-10 at every increment, large increments, high rate ---- */
PD_TEST(tnm, det_fv_is_one)
{
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    pd_tnm_state s, sa;
    pd_tnm_state_init(&p, &s);
    pd_tnm_state_init(&p, &sa);
    double worst = 0;
    for (int i = 1; i <= 20000; i++) {
        double tf = (i % 400) / 400.0, f[9], sig[9];
        general_f(tf, f);
        PD_EXPECT(pd_tnm_update(&p, f, 1e-9, &s, sig) == PD_OK, "update %d", i);
        double fa[9] = {f[0], f[1], 0, f[3], f[4], 0, 0, 0, f[8]};
        PD_EXPECT(pd_tnm_update_axi(&p, fa, 1e-9, &sa, sig) == PD_OK, "axi update %d", i);
        double d[4] = {det3(s.fv_a), det3(s.fv_b), det3(sa.fv_a), det3(sa.fv_b)};
        for (int k = 0; k < 4; k++) {
            if (fabs(d[k] - 1) > worst) worst = fabs(d[k] - 1);
            PD_EXPECT_NEAR(d[k], 1.0, 1e-10, "det Fv");
        }
    }
    pd_test_note(t, "max |det Fv - 1| over 20000 steps x 4: %.2e", worst);
}

/* ---- T6: UHMWPE compression rate sweep to -1.0 (tnm.md sec. 5 T6), within 1 % at every point ---- */
PD_TEST(tnm, uhmwpe_rate_sweep)
{
    static const double rates[7] = {1e-3, 1e-2, 1e-1, 1e1, 1e3, 1e5, 1e7};
    static const double at[7] = {-0.01, -0.02, -0.05, -0.1, -0.2, -0.5, -1.0};
    static const double want[7][7] = {
        {-10.77, -15.28, -20.87, -23.49, -26.57, -35.47, -56.68},
        {-11.26, -15.81, -21.86, -25.98, -29.15, -38.07, -59.31},
        {-11.80, -16.42, -22.51, -28.66, -32.06, -41.00, -62.28},
        {-13.12, -17.89, -23.90, -32.05, -39.02, -48.01, -69.40},
        {-14.58, -19.80, -25.69, -33.57, -47.86, -56.94, -78.45},
        {-14.88, -22.33, -28.03, -35.40, -56.77, -68.32, -90.00},
        {-14.88, -25.71, -31.15, -37.77, -59.84, -82.91, -104.80},
    };
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    double worst = 0;
    for (int r = 0; r < 7; r++) {
        pd_tnm_point pt;
        pd_tnm_point_init(&p, &pt);
        double got[7];
        PD_EXPECT(ramp(&p, &pt, -1.0, rates[r], 1e-4, at, got, 7) == 0, "ramp at %g /s", rates[r]);
        for (int k = 0; k < 7; k++) {
            double e = fabs(got[k] - want[r][k]) / fabs(want[r][k]);
            if (e > worst) worst = e;
            PD_EXPECT_REL(got[k], want[r][k], 0.01, "T6 sigma (MPa)");
        }
    }
    pd_test_note(t, "T6 worst relative error over 49 points: %.3f %%", 100 * worst);
}

/* ---- T8: pressure dependence at 0.01 /s ---- */
PD_TEST(tnm, pressure_dependence)
{
    static const double at_t[3] = {0.05, 0.1, 0.2}, at_c[3] = {-0.05, -0.1, -0.2};
    static const double tens[3] = {22.362, 25.824, 29.450}, comp[3] = {-21.856, -25.981, -29.153};
    static const double comp0[3] = {-21.612, -25.581, -28.690};
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    double g[3], g0[3];
    pd_tnm_point pt;
    pd_tnm_point_init(&p, &pt);
    PD_EXPECT(ramp(&p, &pt, 0.2, 1e-2, 1e-4, at_t, g, 3) == 0, "tension ramp");
    for (int k = 0; k < 3; k++)
        PD_EXPECT_REL(g[k], tens[k], 0.003, "T8 tension (MPa)");
    pd_tnm_point_init(&p, &pt);
    PD_EXPECT(ramp(&p, &pt, -0.2, 1e-2, 1e-4, at_c, g, 3) == 0, "compression ramp");
    for (int k = 0; k < 3; k++)
        PD_EXPECT_REL(g[k], comp[k], 0.003, "T8 compression, a = 0.073 (MPa)");
    p.a_pressure = 0;
    pd_tnm_point_init(&p, &pt);
    PD_EXPECT(ramp(&p, &pt, -0.2, 1e-2, 1e-4, at_c, g0, 3) == 0, "compression ramp a = 0");
    for (int k = 0; k < 3; k++)
        PD_EXPECT_REL(g0[k], comp0[k], 0.003, "T8 compression, a = 0 (MPa)");
    pd_tnm_point_init(&p, &pt);
    PD_EXPECT(ramp(&p, &pt, 0.2, 1e-2, 1e-4, at_t, g0, 3) == 0, "tension ramp a = 0");
    pd_tnm_params_uhmwpe(&p);
    pd_tnm_point_init(&p, &pt);
    PD_EXPECT(ramp(&p, &pt, 0.2, 1e-2, 1e-4, at_t, g, 3) == 0, "tension ramp");
    for (int k = 0; k < 3; k++)
        PD_EXPECT_REL(g0[k], g[k], 1e-12, "tension independent of a (R(p) = 0)");
}

/* ---- T9: dissipation never negative, and stress power = delta psi + dissipation ---- */
PD_TEST(tnm, dissipation_nonnegative_and_balance)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    pd_tnm_state s;
    pd_tnm_state_init(&p, &s);
    double f[9], fprev[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, sig[9], sprev[9] = {0}, work = 0;
    const int n = 20000;
    for (int i = 1; i <= n; i++) {
        double tf = (double)i / n;
        general_f(tf, f);
        double d0 = s.dissipated_j_m3;
        PD_EXPECT(pd_tnm_update(&p, f, 1e-3, &s, sig) == PD_OK, "update");
        PD_EXPECT(s.dissipated_j_m3 - d0 >= 0.0, "dissipation of step %d is negative: %g", i, s.dissipated_j_m3 - d0);
        /* per reference volume: J sigma : D dt = P : dF, trapezoid with P = J sigma F^-T */
        double fi[9], pm[9], pp[9], gi[9];
        /* F^-T by cofactors */
        fi[0] = f[4] * f[8] - f[5] * f[7];
        fi[1] = f[5] * f[6] - f[3] * f[8];
        fi[2] = f[3] * f[7] - f[4] * f[6];
        fi[3] = f[2] * f[7] - f[1] * f[8];
        fi[4] = f[0] * f[8] - f[2] * f[6];
        fi[5] = f[1] * f[6] - f[0] * f[7];
        fi[6] = f[1] * f[5] - f[2] * f[4];
        fi[7] = f[2] * f[3] - f[0] * f[5];
        fi[8] = f[0] * f[4] - f[1] * f[3];
        const double *g = fprev;
        gi[0] = g[4] * g[8] - g[5] * g[7];
        gi[1] = g[5] * g[6] - g[3] * g[8];
        gi[2] = g[3] * g[7] - g[4] * g[6];
        gi[3] = g[2] * g[7] - g[1] * g[8];
        gi[4] = g[0] * g[8] - g[2] * g[6];
        gi[5] = g[1] * g[6] - g[0] * g[7];
        gi[6] = g[1] * g[5] - g[2] * g[4];
        gi[7] = g[2] * g[3] - g[0] * g[5];
        gi[8] = g[0] * g[4] - g[1] * g[3];
        /* cofactor matrix = J F^-T, so P = sigma * cof(F) */
        mul3(sig, fi, pp);
        mul3(sprev, gi, pm);
        for (int k = 0; k < 9; k++)
            work += 0.5 * (pp[k] + pm[k]) * (f[k] - fprev[k]);
        memcpy(fprev, f, sizeof fprev);
        memcpy(sprev, sig, sizeof sprev);
    }
    double psi = pd_tnm_free_energy_j_m3(&p, &s, f);
    double bal = work - psi - s.dissipated_j_m3;
    pd_test_note(t, "work %.4g, psi %.4g, dissipation %.4g J/m^3; imbalance %.2e of the work", work, psi,
                 s.dissipated_j_m3, bal / work);
    PD_EXPECT(s.dissipated_j_m3 > 0.1 * work, "the cycle must dissipate (%g of %g)", s.dissipated_j_m3, work);
    PD_EXPECT_NEAR(bal, 0.0, 0.005 * work, "stress work - psi - dissipation (J/m^3)");
}

/* ---- T10: relaxation after compression to -0.05 at 0.01 /s ---- */
PD_TEST(tnm, stress_relaxation)
{
    static const double times[6] = {0, 1, 10, 100, 1000, 1e4};
    static const double want[6] = {-21.856, -20.961, -19.972, -18.243, -16.368, -14.661};
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    pd_tnm_point pt;
    pd_tnm_point_init(&p, &pt);
    double at = -0.05, g;
    pd_error err;
    PD_EXPECT(ramp(&p, &pt, -0.05, 1e-2, 1e-4, &at, &g, 1) == 0, "ramp");
    PD_EXPECT_REL(g, want[0], 0.003, "T10 sigma at the start of the hold (MPa)");
    /* hold: steps growing geometrically, 400 per decade from 1e-4 s, landing on the tabulated times */
    double tt = 0, prev = g;
    int k = 1;
    for (int d = -4; d < 4; d++)
        for (int i = 0; i < 400; i++) {
            double t1 = pow(10.0, d + (i + 1) / 400.0);
            PD_EXPECT(pd_tnm_uniaxial_step(&p, &pt, -0.05, t1 - tt, &err) == PD_OK, "%s", err.msg);
            tt = t1;
            double sg = pt.sigma_pa[4] / MPA;
            PD_EXPECT(sg >= prev - 1e-9, "relaxation must be monotone (%g after %g)", sg, prev);
            prev = sg;
            if (k < 6 && fabs(tt - times[k]) < 1e-9 * times[k]) {
                PD_EXPECT_REL(sg, want[k], 0.005, "T10 sigma during the hold (MPa)");
                k++;
            }
        }
    PD_EXPECT_INT(k, 6, "all hold times reached");
    PD_EXPECT(prev < 0, "no overshoot through zero");
}

/* ---- T11: unloading and recovery ---- */
PD_TEST(tnm, unloading_and_recovery)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    pd_tnm_point pt;
    pd_tnm_point_init(&p, &pt);
    pd_error err;
    double at = -0.2, g;
    PD_EXPECT(ramp(&p, &pt, -0.2, 1e-2, 1e-4, &at, &g, 1) == 0, "ramp");
    PD_EXPECT_REL(g, -29.153, 0.003, "T11 sigma at -0.2 (MPa)");
    /* unload at 0.01 /s until the axial stress crosses zero */
    double de = 1e-4, zero = 0;
    for (int i = 0; i < 5000; i++) {
        double s0 = pt.sigma_pa[4], x0 = pt.ax_log_strain;
        PD_EXPECT(pd_tnm_uniaxial_step(&p, &pt, x0 + de, de / 1e-2, &err) == PD_OK, "%s", err.msg);
        if (pt.sigma_pa[4] >= 0) {
            zero = x0 + de * (-s0) / (pt.sigma_pa[4] - s0);
            break;
        }
    }
    PD_EXPECT_NEAR(zero, -0.1147, 5e-4, "T11 strain at zero stress on unloading");
    /* back to exactly zero stress, then hold at zero axial stress */
    PD_EXPECT(pd_tnm_uniaxial_stress_step(&p, &pt, 0.0, 1e-6, &err) == PD_OK, "%s", err.msg);
    static const double times[4] = {10, 100, 1000, 1e4}, want[4] = {-0.1121, -0.1110, -0.1101, -0.1092};
    double tt = 0;
    int k = 0;
    for (int d = -3; d < 4; d++)
        for (int i = 0; i < 100; i++) {
            double t1 = pow(10.0, d + (i + 1) / 100.0);
            PD_EXPECT(pd_tnm_uniaxial_stress_step(&p, &pt, 0.0, t1 - tt, &err) == PD_OK, "%s", err.msg);
            tt = t1;
            if (k < 4 && fabs(tt - times[k]) < 1e-9 * times[k]) {
                PD_EXPECT_NEAR(pt.ax_log_strain, want[k], 5e-4, "T11 residual strain during recovery");
                k++;
            }
        }
    PD_EXPECT_INT(k, 4, "all recovery times reached");
}

/* ---- T12: the book example, both bulk conventions ---- */
PD_TEST(tnm, book_example)
{
    static const double at[5] = {0.01, 0.02, 0.05, 0.1, 0.2};
    static const double want[2][5] = {{9.784, 13.342, 21.692, 26.847, 30.210}, {9.632, 13.161, 21.477, 26.790, 30.148}};
    static const double zero_want[2] = {0.1181, 0.1172}, end_want[2] = {-20.313, -20.098};
    for (int m = 0; m < 2; m++) {
        pd_tnm_params p;
        pd_tnm_params_book_example(&p);
        if (m == 1) p.kappa_mode = PD_TNM_KAPPA_TOTAL;
        pd_tnm_point pt;
        pd_tnm_point_init(&p, &pt);
        double g[5];
        PD_EXPECT(ramp(&p, &pt, 0.2, 0.02, 2e-5, at, g, 5) == 0, "load");
        for (int k = 0; k < 5; k++)
            PD_EXPECT_REL(g[k], want[m][k], 0.003, "T12 sigma on loading (MPa)");
        /* unload to 0 in 10 s, locate the zero crossing */
        pd_error err;
        double de = 2e-5, zero = -1;
        for (int i = 1; i <= 10000; i++) {
            double s0 = pt.sigma_pa[4], x0 = pt.ax_log_strain, x1 = 0.2 - i * de;
            PD_EXPECT(pd_tnm_uniaxial_step(&p, &pt, x1, de / 0.02, &err) == PD_OK, "%s", err.msg);
            if (zero < 0 && pt.sigma_pa[4] <= 0) zero = x0 + (x1 - x0) * s0 / (s0 - pt.sigma_pa[4]);
        }
        PD_EXPECT_NEAR(zero, zero_want[m], 5e-4, "T12 strain at zero stress on unloading");
        PD_EXPECT_REL(pt.sigma_pa[4] / MPA, end_want[m], 0.003, "T12 sigma back at zero strain (MPa)");
        if (m == 0) PD_EXPECT_REL(pt.state.mu_b_pa / MPA, 50.77, 0.002, "T12 mu_B at the end (MPa)");
    }
}

/* ---- T13: objectivity: Q F gives Q sigma Q^T and the same Fv, for fixed and for rotating Q ---- */
PD_TEST(tnm, objectivity)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    for (int deg = 0; deg <= 180; deg += 30) {
        double q[9], qt[9];
        rotation(deg * M_PI / 180, 1, 2, 3, q);
        transpose3(q, qt);
        pd_tnm_state s, sq;
        pd_tnm_state_init(&p, &s);
        pd_tnm_state_init(&p, &sq);
        for (int i = 1; i <= 100; i++) {
            double f[9], qf[9], sig[9], sq_[9], rot[9], tmp[9];
            general_f(i / 100.0, f);
            /* deg == 0 case: a rotation that changes every step by large angles */
            if (deg == 0) {
                rotation(0.7 * i, 0.3, -1, 0.5, q);
                transpose3(q, qt);
            }
            mul3(q, f, qf);
            PD_EXPECT(pd_tnm_update(&p, f, 1e-2, &s, sig) == PD_OK, "update");
            PD_EXPECT(pd_tnm_update(&p, qf, 1e-2, &sq, sq_) == PD_OK, "rotated update");
            mul3(q, sig, tmp);
            mul3(tmp, qt, rot);
            double scale = 1e-9 * 1e8;
            PD_EXPECT(max_abs_diff(sq_, rot, 9) < scale, "sigma(QF) = Q sigma Q^T at %d deg (diff %g Pa)", deg,
                      max_abs_diff(sq_, rot, 9));
            PD_EXPECT(max_abs_diff(s.fv_a, sq.fv_a, 9) < 1e-9 && max_abs_diff(s.fv_b, sq.fv_b, 9) < 1e-9,
                      "Fv unchanged by a superposed rotation (%d deg)", deg);
        }
    }
}

/* ---- T14: isotropy: F R (rotated reference) from the virgin state gives the same sigma ---- */
PD_TEST(tnm, isotropy)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    for (int deg = 30; deg <= 180; deg += 30) {
        double r[9];
        rotation(deg * M_PI / 180, -2, 1, 1, r);
        pd_tnm_state s, sr;
        pd_tnm_state_init(&p, &s);
        pd_tnm_state_init(&p, &sr);
        for (int i = 1; i <= 100; i++) {
            double f[9], fr[9], sig[9], sig_r[9];
            general_f(i / 100.0, f);
            mul3(f, r, fr);
            PD_EXPECT(pd_tnm_update(&p, f, 1e-2, &s, sig) == PD_OK, "update");
            PD_EXPECT(pd_tnm_update(&p, fr, 1e-2, &sr, sig_r) == PD_OK, "update FR");
            PD_EXPECT(max_abs_diff(sig, sig_r, 9) < 0.1, "sigma(FR) = sigma(F) at %d deg (diff %g Pa)", deg,
                      max_abs_diff(sig, sig_r, 9));
        }
    }
}

/* ---- the axisymmetric path equals the full path on block deformations ---- */
PD_TEST(tnm, axi_equals_full)
{
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    p.a_pressure = 0.05;
    p.q = 0.2;
    pd_tnm_state s, sa;
    pd_tnm_state_init(&p, &s);
    pd_tnm_state_init(&p, &sa);
    for (int i = 1; i <= 400; i++) {
        double f[9], sig[9], sig_a[9];
        general_f(i / 400.0, f);
        double fa[9] = {f[0], f[1], 0, f[3], f[4], 0, 0, 0, f[8]};
        PD_EXPECT(pd_tnm_update(&p, fa, 1e-8, &s, sig) == PD_OK, "full update");
        PD_EXPECT(pd_tnm_update_axi(&p, fa, 1e-8, &sa, sig_a) == PD_OK, "axi update");
        PD_EXPECT(max_abs_diff(sig, sig_a, 9) < 1e-8 * 1e9, "axi sigma = full sigma (diff %g Pa)",
                  max_abs_diff(sig, sig_a, 9));
        PD_EXPECT(max_abs_diff(s.fv_a, sa.fv_a, 9) < 1e-9, "axi Fv_A = full Fv_A");
    }
    PD_EXPECT_REL(sa.dissipated_j_m3, s.dissipated_j_m3, 1e-8, "same dissipation");
}

/* ---- the same with small strains, where the negligible-flow fast paths take the steps ---- */
PD_TEST(tnm, axi_equals_full_fast_paths)
{
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    pd_tnm_state s, sa;
    pd_tnm_state_init(&p, &s);
    pd_tnm_state_init(&p, &sa);
    double smax = 0;
    for (int i = 1; i <= 4000; i++) {
        double ph = 2 * M_PI * (i % 1000) / 1000.0, amp = i <= 2000 ? 0.005 : 0.05;
        double ez = -0.2 * amp * (1 - cos(ph)), g = 0.15 * amp * sin(ph), er = -0.36 * ez;
        double f[9] = {exp(er), g, 0, 0, exp(ez), 0, 0, 0, exp(er)}, sig[9], sig_a[9];
        PD_EXPECT(pd_tnm_update(&p, f, 1e-7, &s, sig) == PD_OK, "full update");
        PD_EXPECT(pd_tnm_update_axi(&p, f, 1e-7, &sa, sig_a) == PD_OK, "axi update");
        PD_EXPECT(max_abs_diff(sig, sig_a, 9) < 1e-2, "axi sigma = full sigma (diff %g Pa)",
                  max_abs_diff(sig, sig_a, 9));
        PD_EXPECT(max_abs_diff(s.fv_a, sa.fv_a, 9) < 1e-11, "axi Fv_A = full Fv_A");
        if (fabs(sig[4]) > smax) smax = fabs(sig[4]);
    }
    PD_EXPECT(smax > 1e7, "the path reaches flow (max |sigma_zz| %g)", smax);
    PD_EXPECT(s.dissipated_j_m3 > 0, "and dissipates");
    PD_EXPECT_REL(sa.dissipated_j_m3, s.dissipated_j_m3, 1e-9, "same dissipation");
}

/* ---- T15: implicit update stable and within 1 % of converged at increments up to 0.05 ---- */
PD_TEST(tnm, large_step_stability)
{
    static const double rates[5] = {1e-3, 1, 1e3, 1e7, 1e9};
    static const double at[4] = {-0.05, -0.1, -0.3, -0.5};
    for (int set = 0; set < 2; set++) {
        pd_tnm_params p;
        if (set == 0)
            pd_tnm_params_uhmwpe(&p);
        else
            pd_tnm_params_pa6_provisional(&p);
        double worst = 0;
        for (int r = 0; r < 5; r++) {
            double ref[4], got[4];
            pd_tnm_point pt;
            pd_tnm_point_init(&p, &pt);
            PD_EXPECT(ramp(&p, &pt, -0.5, rates[r], 2e-4, at, ref, 4) == 0, "reference ramp");
            pd_tnm_point_init(&p, &pt);
            PD_EXPECT(ramp(&p, &pt, -0.5, rates[r], 0.05, at, got, 4) == 0, "ramp with 0.05 steps at %g /s", rates[r]);
            for (int k = 0; k < 4; k++) {
                PD_EXPECT(isfinite(got[k]), "finite");
                double e = fabs(got[k] - ref[k]) / fabs(ref[k]);
                if (e > worst) worst = e;
                PD_EXPECT_REL(got[k], ref[k], 0.01, "sigma with 0.05 steps vs converged (MPa)");
            }
        }
        pd_test_note(t, "%s: worst error with 0.05 strain steps, 1e-3..1e9 /s: %.2f %%", set ? "pa6" : "uhmwpe",
                     100 * worst);
    }
}

/* ---- T16: steady-flow rate sensitivity 10^(1/m) per decade for a single network ---- */
PD_TEST(tnm, rate_sensitivity_per_decade)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    p.mu_c_pa = 0;
    p.mu_bi_pa = p.mu_bf_pa = 0;
    p.a_pressure = 0;
    double prev = 0, at = -0.6;
    for (int d = 0; d < 4; d++) {
        double rate = pow(10.0, d - 1), g;
        pd_tnm_point pt;
        pd_tnm_point_init(&p, &pt);
        PD_EXPECT(ramp(&p, &pt, -0.6, rate, 1e-4, &at, &g, 1) == 0, "ramp");
        if (d > 0) PD_EXPECT_REL(g / prev, pow(10.0, 1.0 / p.m_a), 2e-4, "flow stress ratio per decade");
        /* steady flow: sigma = sqrt(3/2) tau_hat (sqrt(3/2) rate / gamma_dot0)^(1/m) (tnm.md sec. 1.9) */
        PD_EXPECT_REL(-g * MPA, sqrt(1.5) * p.tau_hat_a_pa * pow(sqrt(1.5) * rate, 1.0 / p.m_a), 2e-3,
                      "saturated flow stress");
        prev = g;
    }
}

/* ---- T17: inverse Langevin approximation within its stated error (0.085 %) ---- */
static double langevin(double x)
{
    return x < 1e-6 ? x / 3.0 : 1.0 / tanh(x) - 1.0 / x;
}

PD_TEST(tnm, inverse_langevin_accuracy)
{
    double worst = 0, where = 0;
    for (int i = 1; i < 20000; i++) {
        double y = i / 20000.0, x = 3 * y;
        /* Newton (safeguarded) on L(x) = y */
        double lo = 0, hi = 1e9;
        for (int it = 0; it < 200; it++) {
            double fx = langevin(x) - y, sh = 1.0 / sinh(x);
            if (fx > 0)
                hi = x;
            else
                lo = x;
            double d = 1.0 / (x * x) - sh * sh, xn = x - fx / d;
            if (!(xn > lo && xn < hi)) xn = 0.5 * (lo + (hi < 1e8 ? hi : 2 * lo + 1));
            if (fabs(xn - x) < 1e-15 * x) break;
            x = xn;
        }
        double e = fabs(pd_tnm_inv_langevin(y) - x) / x;
        if (e > worst) {
            worst = e;
            where = y;
        }
    }
    pd_test_note(t, "max relative error %.4f %% at y = %.3f", 100 * worst, where);
    PD_EXPECT(worst < 0.00086, "max relative error %.4f %% exceeds the stated 0.085 %%", 100 * worst);
    PD_EXPECT(worst > 0.0004, "error %.4f %% is not that of the stated approximation", 100 * worst);
}

/* ---- bad input is refused, not propagated ---- */
PD_TEST(tnm, bad_input)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    pd_error err;
    PD_EXPECT(pd_tnm_params_check(&p, &err) == PD_OK, "uhmwpe valid");
    pd_tnm_params_pa6_provisional(&p);
    PD_EXPECT(pd_tnm_params_check(&p, &err) == PD_OK, "pa6 valid");
    p.mu_bf_pa = 2 * p.mu_bi_pa;
    PD_EXPECT(pd_tnm_params_check(&p, &err) == PD_EINVAL && strstr(err.msg, "mu_bf_pa"), "mu_bf > mu_bi: %s", err.msg);
    pd_tnm_params_uhmwpe(&p);
    p.lambda_lock = 1.0;
    PD_EXPECT(pd_tnm_params_check(&p, &err) == PD_EINVAL && strstr(err.msg, "lambda_lock"), "%s", err.msg);
    pd_tnm_params_uhmwpe(&p);
    pd_tnm_state s;
    pd_tnm_state_init(&p, &s);
    double f[9] = {1, 0, 0, 0, -1, 0, 0, 0, 1}, sig[9];
    PD_EXPECT(pd_tnm_update(&p, f, 1e-3, &s, sig) == PD_ENUMERIC, "det F < 0 refused");
    f[4] = NAN;
    PD_EXPECT(pd_tnm_update_axi(&p, f, 1e-3, &s, sig) == PD_ENUMERIC, "NaN refused");
    PD_EXPECT_NEAR(s.mu_b_pa, p.mu_bi_pa, 0, "state untouched on failure");
}

/* ---- wave speed: initial value in closed form, stiffer when locked ---- */
PD_TEST(tnm, wave_speed)
{
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    double c0 = pd_tnm_wave_speed_m_s(&p, NULL, NULL, 1140);
    double g0 = p.mu_a_pa + p.mu_bi_pa + p.mu_c_pa;
    PD_EXPECT_REL(c0, sqrt((5.9e9 + 4.0 / 3.0 * g0) / 1140), 1e-9, "c_L at rest");
    PD_EXPECT(c0 > 2400 && c0 < 2700, "PA6 provisional c_L %g near 2600 m/s", c0);
    pd_tnm_state s;
    pd_tnm_state_init(&p, &s);
    double f[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    PD_EXPECT_REL(pd_tnm_wave_speed_m_s(&p, &s, f, 1140), c0, 1e-9, "c_L at F = I");
    double fl[9] = {1.6, 0, 0, 0, 1 / (1.6 * 1.6), 0, 0, 0, 1.6};
    PD_EXPECT(pd_tnm_wave_speed_m_s(&p, &s, fl, 1140) > c0, "stretched chains stiffen");
}

/* ---- temperature factors (tnm.md sec. 1.7): off by default; when on, f_theta scales the moduli and
 * g_theta = (theta/theta0)^n the flow rates ---- */
PD_TEST(tnm, temperature_factors_switch)
{
    pd_tnm_params p, q;
    pd_tnm_params_uhmwpe(&p);
    PD_EXPECT_INT(p.temperature_factors, 0, "off by default");
    q = p;
    q.temperature_factors = 1;
    q.theta0_k = 296;
    q.temperature_k = 346;
    q.theta_hat_k = -100; /* f = 1 + 50 / -100 = 0.5 */
    q.n_temp = 0;
    PD_EXPECT_REL(pd_tnm_shear_modulus_pa(&q), 0.5 * pd_tnm_shear_modulus_pa(&p), 1e-12, "G0 halves");
    /* off again: the same temperature data change nothing */
    pd_tnm_params r = q;
    r.temperature_factors = 0;
    PD_EXPECT_REL(pd_tnm_shear_modulus_pa(&r), pd_tnm_shear_modulus_pa(&p), 1e-12, "switch off ignores theta");
    /* g_theta: single network in steady flow; (theta/theta0)^n = 10 is worth one decade of rate */
    pd_tnm_params s1 = p;
    s1.mu_c_pa = 0;
    s1.mu_bi_pa = s1.mu_bf_pa = 0;
    s1.a_pressure = 0;
    pd_tnm_params s2 = s1;
    s2.temperature_factors = 1;
    s2.theta0_k = 300;
    s2.temperature_k = 600;
    s2.theta_hat_k = 0; /* no modulus change */
    s2.n_temp = log(10.0) / log(2.0);
    double at = -0.6, g1, g2;
    pd_tnm_point pt;
    pd_tnm_point_init(&s1, &pt);
    PD_EXPECT(ramp(&s1, &pt, -0.6, 1.0, 1e-4, &at, &g1, 1) == 0, "ramp");
    pd_tnm_point_init(&s2, &pt);
    PD_EXPECT(ramp(&s2, &pt, -0.6, 1.0, 1e-4, &at, &g2, 1) == 0, "ramp hot");
    PD_EXPECT_REL(g1 / g2, pow(10.0, 1.0 / s1.m_a), 2e-4, "a tenfold flow rate lowers the flow stress by 10^(1/m)");
}
