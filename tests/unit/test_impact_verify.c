/* test_impact_verify.c — heavy verification of the impact solver (make verify; docs/impact.md 5, 6):
 * mesh convergence, domain size, the seed paper's Table 3 and Table 4 cases and Fig. 5 trends on the TNM PA6
 * set, for both methods (ALE, the default, and the paper's erosion). Measured figures are printed as notes;
 * the paper's statements are compared, not tuned to. */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include "harness.h"
#include "polydep/impact.h"
#include "polydep/tnm.h"

static pd_impact_method method_now = PD_METHOD_ALE; /* set by each test before its runs (one thread) */
static double failure_now = 1.0;                    /* erosion's failure strain, likewise */

static pd_status run_case(double rho_g_cm3, double d_um, double v, pd_mesh_level level, double width_radii,
                          pd_impact_result *r)
{
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    pd_impact_input in;
    pd_impact_input_defaults(&in);
    in.particle_density_kg_m3 = 1000 * rho_g_cm3;
    in.particle_diameter_m = 1e-6 * d_um;
    in.velocity_m_s = v;
    in.tnm = &p;
    in.substrate_density_kg_m3 = 1140;
    in.mesh = level;
    in.method = method_now;
    in.failure_strain = failure_now;
    in.width_radii = width_radii;
    if (width_radii != 5 || method_now == PD_METHOD_EROSION) in.depth_radii = width_radii;
    pd_error err;
    pd_status rc = pd_impact_run(&in, r, &err);
    if (rc) printf("    run failed: %s\n", err.msg);
    return rc;
}

PD_VERIFY_TEST(impact_verify, mesh_convergence_cu30_on_pa6)
{
    for (int mth = 0; mth < 2; mth++) {
        method_now = mth == 0 ? PD_METHOD_ALE : PD_METHOD_EROSION;
        pd_test_note(t, "method %s:", pd_impact_method_str(method_now));
        static const double v[3] = {200, 300, 400};
        static const pd_mesh_level lv[3] = {PD_MESH_COARSE, PD_MESH_STANDARD, PD_MESH_FINE};
        double eta[3][3];
        for (int j = 0; j < 3; j++)
            for (int i = 0; i < 3; i++) {
                pd_impact_result r;
                PD_EXPECT(run_case(8.96, 30, v[i], lv[j], 5, &r) == PD_OK, "run");
                eta[j][i] = r.eta;
                pd_test_note(t,
                             "%-8s h = R/%.0f  %3.0f m/s: eta %.4f (%s)  depth %.2f um  AE/IE %.2f %%  drift %.2e  "
                             "%ld el, %ld eroded, %ld steps, %.2f s",
                             pd_mesh_level_str(lv[j]), 15e-6 / r.h_contact_m, v[i], r.eta, pd_impact_end_str(r.end),
                             r.max_penetration_m * 1e6, 100 * r.artificial_over_internal, r.energy_drift_frac,
                             r.elements, r.eroded_elements, r.steps, r.wall_time_s);
                PD_EXPECT_NEAR(r.energy_drift_frac, 0, 0.01, "energy drift / KE0");
                pd_impact_result_free(&r);
            }
        for (int i = 0; i < 3; i++)
            pd_test_note(t, "%3.0f m/s: |eta_coarse - eta_fine| = %.4f, |eta_standard - eta_fine| = %.4f", v[i],
                         fabs(eta[0][i] - eta[2][i]), fabs(eta[1][i] - eta[2][i]));
        for (int j = 0; j < 3; j++)
            PD_EXPECT(eta[j][0] < eta[j][1] && eta[j][1] < eta[j][2], "eta rises with velocity on the %s mesh",
                      pd_mesh_level_str(lv[j]));
        if (method_now == PD_METHOD_ALE)
            for (int i = 0; i < 3; i++)
                PD_EXPECT(fabs(eta[1][i] - eta[2][i]) <= 0.01, "ALE: |standard - fine| <= 0.01 at %.0f m/s", v[i]);
    }
}

/* issue 12: the 3 x 3 x 3 sub-grid of the paper's map (density 2.95/6.95/10.95, diameter 10/30/50 um,
 * 200/300/400 m/s) under ALE on standard and fine meshes: |standard - fine| <= 0.01 everywhere, eta monotone in
 * velocity and size (the paper's Fig. 5), density reported */
PD_VERIFY_TEST(impact_verify, ale_subgrid_standard_versus_fine)
{
    method_now = PD_METHOD_ALE;
    static const double rho[3] = {2.95, 6.95, 10.95}, dia[3] = {10, 30, 50}, v[3] = {200, 300, 400};
    double es[3][3][3], ef[3][3][3], worst = 0;
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            for (int c = 0; c < 3; c++) {
                pd_impact_result r;
                PD_EXPECT(run_case(rho[a], dia[b], v[c], PD_MESH_STANDARD, 5, &r) == PD_OK, "standard run");
                es[a][b][c] = r.eta;
                pd_impact_result_free(&r);
                PD_EXPECT(run_case(rho[a], dia[b], v[c], PD_MESH_FINE, 5, &r) == PD_OK, "fine run");
                ef[a][b][c] = r.eta;
                pd_impact_result_free(&r);
                double d = fabs(es[a][b][c] - ef[a][b][c]);
                worst = fmax(worst, d);
                pd_test_note(t, "%.2f g/cm3 %2.0f um %3.0f m/s: standard %.4f fine %.4f |diff| %.4f", rho[a], dia[b],
                             v[c], es[a][b][c], ef[a][b][c], d);
                PD_EXPECT(d <= 0.01, "|standard - fine| <= 0.01 (got %.4f)", d);
            }
    int bad_v = 0, bad_d = 0, bad_rho = 0;
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            for (int c = 0; c < 3; c++) {
                if (c < 2 && !(ef[a][b][c + 1] > ef[a][b][c])) bad_v++;
                if (b < 2 && !(ef[a][b + 1][c] > ef[a][b][c])) bad_d++;
                if (a < 2 && !(ef[a + 1][b][c] > ef[a][b][c])) bad_rho++;
            }
    pd_test_note(t,
                 "largest |standard - fine| %.4f; non-increasing neighbours (fine): %d of 18 in velocity, %d of 18 in "
                 "diameter, %d of 18 in density",
                 worst, bad_v, bad_d, bad_rho);
    PD_EXPECT(bad_v == 0 && bad_d == 0, "eta rises with velocity and size everywhere");
}

PD_VERIFY_TEST(impact_verify, domain_5r_versus_10r)
{
    method_now = PD_METHOD_ALE;
    static const double v[2] = {300, 400};
    for (int i = 0; i < 2; i++) {
        pd_impact_result a, b;
        PD_EXPECT(run_case(8.96, 30, v[i], PD_MESH_STANDARD, 5, &a) == PD_OK, "5R run");
        PD_EXPECT(run_case(8.96, 30, v[i], PD_MESH_STANDARD, 10, &b) == PD_OK, "10R run");
        pd_test_note(t,
                     "Cu 30 um %3.0f m/s standard: eta 5R %.4f (%ld el, %.2f s), 10R %.4f (%ld el, %.2f s), "
                     "difference %.4f",
                     v[i], a.eta, a.elements, a.wall_time_s, b.eta, b.elements, b.wall_time_s, b.eta - a.eta);
        double d = fabs(b.eta - a.eta);
        pd_impact_result_free(&a);
        pd_impact_result_free(&b);
        PD_EXPECT(d < 0.05, "5R and 10R domains should agree within 0.05 in eta (got %.4f)", d);
    }
}

/* seed paper Table 3: Cu 30 um at 400 m/s, failure strain 0.6 / 1.0 / 1.4 (coarse); ALE has no deletion, so
 * its answer is one number whatever the failure strain (as the paper's eta = 1 / 1 / 1) */
PD_VERIFY_TEST(impact_verify, paper_table3_both_methods)
{
    static const double fs[3] = {0.6, 1.0, 1.4};
    for (int mth = 0; mth < 2; mth++) {
        method_now = mth == 0 ? PD_METHOD_ALE : PD_METHOD_EROSION;
        double cpu_ref = 0;
        for (int i = 0; i < 3; i++) {
            pd_impact_result r;
            failure_now = fs[i];
            PD_EXPECT(run_case(8.96, 30, 400, PD_MESH_COARSE, 5, &r) == PD_OK, "run");
            if (i == 0) cpu_ref = r.wall_time_s;
            pd_test_note(
                t,
                "%-7s failure strain %.1f: eta %.4f (%s), AE/IE %.2f %%, %ld deleted, remap %.2e KE0, %ld steps, "
                "time ratio %.2f",
                pd_impact_method_str(method_now), fs[i], r.eta, pd_impact_end_str(r.end),
                100 * r.artificial_over_internal, r.eroded_elements, r.remap_over_ke0, r.steps,
                r.wall_time_s / cpu_ref);
            pd_impact_result_free(&r);
        }
    }
}

/* seed paper Table 4 (data/paper_table4_coverage.csv) at the Table 1 sizes (paper_table1_powders.csv) */
PD_VERIFY_TEST(impact_verify, paper_table4_cases)
{
    for (int mth = 0; mth < 2; mth++) {
        method_now = mth == 0 ? PD_METHOD_ALE : PD_METHOD_EROSION;
        pd_test_note(t, "method %s:", pd_impact_method_str(method_now));
        static const struct {
            const char *name;
            double rho, d10, d50, d90;
            double lo[3], hi[3]; /* the paper's eta statements at 200, 300, 400 m/s */
        } pw[2] = {{"Sn", 7.3, 1.5, 6.5, 15, {0, 0.8, 0.8}, {0.8, 0.8, 1}},
                   {"Cu", 8.96, 22, 32, 41, {0, 0.85, 0.85}, {0.8, 0.85, 1}}};
        static const double v[3] = {200, 300, 400};
        int agree = 0, total = 0;
        for (int k = 0; k < 2; k++) {
            double eta50[3];
            for (int i = 0; i < 3; i++) {
                double e[3], d[3] = {pw[k].d10, pw[k].d50, pw[k].d90};
                for (int s = 0; s < 3; s++) {
                    pd_impact_result r;
                    PD_EXPECT(run_case(pw[k].rho, d[s], v[i], PD_MESH_STANDARD, 5, &r) == PD_OK, "run");
                    e[s] = r.eta;
                    PD_EXPECT_NEAR(r.energy_drift_frac, 0, 0.01, "energy drift / KE0");
                    pd_impact_result_free(&r);
                }
                eta50[i] = e[1];
                /* "0.8" and "0.85" statements are read as +- 0.05 */
                double lo = pw[k].lo[i], hi = pw[k].hi[i];
                if (lo == hi) {
                    lo -= 0.05;
                    hi += 0.05;
                }
                int ok = e[1] >= lo && e[1] <= hi;
                agree += ok;
                total++;
                pd_test_note(t,
                             "%s %3.0f m/s: eta(D10 %.1f um) %.3f  eta(D50 %.1f um) %.3f  eta(D90 %.1f um) %.3f; paper "
                             "%s%.2f..%.2f -> %s",
                             pw[k].name, v[i], pw[k].d10, e[0], pw[k].d50, e[1], pw[k].d90, e[2],
                             pw[k].lo[i] == pw[k].hi[i] ? "~" : "", pw[k].lo[i], pw[k].hi[i],
                             ok ? "agrees" : "DISAGREES");
            }
            PD_EXPECT(eta50[0] < eta50[1] && eta50[1] < eta50[2], "%s: eta rises with velocity", pw[k].name);
        }
        pd_test_note(t, "Table 4 (%s): %d of %d D50 statements reproduced", pd_impact_method_str(method_now), agree,
                     total);
    }
}

/* velocity where eta crosses the paper's 0.8 deposition threshold, against the paper's ~300 m/s */
PD_VERIFY_TEST(impact_verify, deposition_threshold_velocity)
{
    for (int mth = 0; mth < 2; mth++) {
        method_now = mth == 0 ? PD_METHOD_ALE : PD_METHOD_EROSION;
        static const struct {
            const char *name;
            double rho, d50;
        } pw[2] = {{"Sn", 7.3, 6.5}, {"Cu", 8.96, 32}};
        for (int k = 0; k < 2; k++) {
            double vp = 0, ep = 0, vth = NAN;
            for (double v = 200; v <= 600 + 1e-9; v += 50) {
                pd_impact_result r;
                PD_EXPECT(run_case(pw[k].rho, pw[k].d50, v, PD_MESH_STANDARD, 5, &r) == PD_OK, "run");
                double e = r.eta;
                pd_impact_result_free(&r);
                if (vp > 0 && ep < 0.8 && e >= 0.8) {
                    vth = vp + (0.8 - ep) * (v - vp) / (e - ep);
                    break;
                }
                vp = v;
                ep = e;
            }
            pd_test_note(t,
                         "%s, %s D50 %.1f um: eta = 0.8 at %.0f m/s (paper: about 300 m/s, between 200 and 300 for Cu)",
                         pd_impact_method_str(method_now), pw[k].name, pw[k].d50, vth);
        }
    }
}

/* seed paper Fig. 5: eta rises with size and velocity over density 2.95-10.95 g/cm3, diameter 10-50 um */
PD_VERIFY_TEST(impact_verify, paper_fig5_trends)
{
    method_now = PD_METHOD_EROSION; /* the ALE sub-grid is ale_subgrid_standard_versus_fine */
    static const double rho[3] = {2.95, 6.95, 10.95}, dia[3] = {10, 30, 50}, v[3] = {200, 300, 400};
    double eta[3][3][3];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            for (int c = 0; c < 3; c++) {
                pd_impact_result r;
                PD_EXPECT(run_case(rho[a], dia[b], v[c], PD_MESH_COARSE, 5, &r) == PD_OK, "run");
                eta[a][b][c] = r.eta;
                pd_impact_result_free(&r);
            }
    int bad_v = 0, bad_d = 0, bad_rho = 0;
    for (int c = 0; c < 3; c++) {
        pd_test_note(t, "%3.0f m/s (coarse), rows diameter 10/30/50 um, columns density 2.95/6.95/10.95:", v[c]);
        for (int b = 0; b < 3; b++)
            pd_test_note(t, "    d %2.0f um: %.3f %.3f %.3f", dia[b], eta[0][b][c], eta[1][b][c], eta[2][b][c]);
    }
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            for (int c = 0; c < 3; c++) {
                if (c < 2 && !(eta[a][b][c + 1] > eta[a][b][c])) bad_v++;
                if (b < 2 && !(eta[a][b + 1][c] > eta[a][b][c])) bad_d++;
                if (a < 2 && !(eta[a + 1][b][c] > eta[a][b][c])) bad_rho++;
            }
    pd_test_note(t, "non-increasing neighbours: %d of 18 in velocity, %d of 18 in diameter, %d of 18 in density", bad_v,
                 bad_d, bad_rho);
    PD_EXPECT(bad_v == 0, "eta rises with velocity everywhere (%d exceptions)", bad_v);
    PD_EXPECT(bad_d == 0, "eta rises with diameter everywhere (%d exceptions)", bad_d);
}

/* issue 12, the paper's full map under ALE (9 densities 2.95..10.95 g/cm3 x 9 diameters 10..50 um x 200 / 300 /
 * 400 m/s) on the standard and the fine mesh, 2 threads: the largest |standard - fine| (<= 0.01 asserted), every
 * pair of neighbours where eta does not rise with velocity or size (asserted none) or density (reported), and
 * the ends by kind (only separated or embedded asserted). tests/bench/map_compare.py does the same from two
 * `polydep map` databases (docs/impact.md section 6). */
enum { MAP_NV = 3, MAP_NRHO = 9, MAP_ND = 9, MAP_N = MAP_NV * MAP_NRHO * MAP_ND };

typedef struct map_job {
    pthread_mutex_t lock;
    int next;             /* next of the 2 MAP_N runs (standard first, then fine) */
    double eta[2][MAP_N]; /* NaN where a run failed */
    pd_impact_end end[2][MAP_N];
    int failed;
} map_job;

static void map_point(int i, double *rho_g_cm3, double *d_um, double *v)
{
    *v = 200 + 100 * (i % MAP_NV);
    *d_um = 10 + 5 * ((i / MAP_NV) % MAP_ND);
    *rho_g_cm3 = 2.95 + (i / (MAP_NV * MAP_ND));
}

static void *map_worker(void *arg)
{
    map_job *j = arg;
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    for (;;) {
        pthread_mutex_lock(&j->lock);
        int k = j->next++;
        pthread_mutex_unlock(&j->lock);
        if (k >= 2 * MAP_N) return NULL;
        int level = k / MAP_N, i = k % MAP_N;
        double rho, d, v;
        map_point(i, &rho, &d, &v);
        pd_impact_input in;
        pd_impact_input_defaults(&in);
        in.particle_density_kg_m3 = 1000 * rho;
        in.particle_diameter_m = 1e-6 * d;
        in.velocity_m_s = v;
        in.tnm = &p;
        in.substrate_density_kg_m3 = 1140;
        in.mesh = level ? PD_MESH_FINE : PD_MESH_STANDARD;
        pd_impact_result r;
        pd_error err;
        pd_status rc = pd_impact_run(&in, &r, &err);
        pthread_mutex_lock(&j->lock);
        j->eta[level][i] = rc ? NAN : r.eta;
        j->end[level][i] = rc ? PD_END_UNFINISHED : r.end;
        if (rc) {
            j->failed++;
            printf("    %s %.2f g/cm3 %.0f um %.0f m/s failed: %s\n", pd_mesh_level_str(in.mesh), rho, d, v, err.msg);
        }
        pthread_mutex_unlock(&j->lock);
        if (!rc) pd_impact_result_free(&r);
    }
}

PD_VERIFY_TEST(impact_verify, ale_paper_map_standard_versus_fine)
{
    static map_job j; /* 8 kB of results: not on the stack */
    memset(&j, 0, sizeof j);
    pthread_mutex_init(&j.lock, NULL);
    pthread_t th[2];
    int started = 0;
    for (int k = 0; k < 2; k++)
        started += pthread_create(&th[k], NULL, map_worker, &j) == 0;
    PD_EXPECT(started == 2, "2 threads");
    for (int k = 0; k < started; k++)
        pthread_join(th[k], NULL);
    pthread_mutex_destroy(&j.lock);
    PD_EXPECT_INT(j.failed, 0, "failed runs");
    static const char *lv[2] = {"standard", "fine"};
    double worst = 0;
    int worst_i = 0;
    for (int i = 0; i < MAP_N; i++) {
        double dd = fabs(j.eta[0][i] - j.eta[1][i]);
        if (dd > worst) {
            worst = dd;
            worst_i = i;
        }
    }
    double rho, d, v;
    map_point(worst_i, &rho, &d, &v);
    pd_test_note(t, "largest |standard - fine| %.4f at %.2f g/cm3 %.0f um %.0f m/s (%.4f / %.4f)", worst, rho, d, v,
                 j.eta[0][worst_i], j.eta[1][worst_i]);
    PD_EXPECT(worst <= 0.01, "|standard - fine| <= 0.01 over the map (got %.4f)", worst);
    for (int level = 0; level < 2; level++) {
        int ends[5] = {0}, bad[3] = {0}, pairs[3] = {0};
        static const int stride[3] = {1, MAP_NV, MAP_NV * MAP_ND}, count[3] = {MAP_NV, MAP_ND, MAP_NRHO};
        static const char *axis[3] = {"velocity", "diameter", "density"};
        for (int i = 0; i < MAP_N; i++) {
            ends[j.end[level][i]]++;
            for (int a = 0; a < 3; a++) {
                if ((i / stride[a]) % count[a] == count[a] - 1) continue;
                pairs[a]++;
                if (j.eta[level][i + stride[a]] > j.eta[level][i]) continue;
                bad[a]++;
                map_point(i, &rho, &d, &v);
                if (a < 2)
                    pd_test_note(t, "%s: eta does not rise with %s at %.2f g/cm3 %.0f um %.0f m/s: %.4f -> %.4f",
                                 lv[level], axis[a], rho, d, v, j.eta[level][i], j.eta[level][i + stride[a]]);
            }
        }
        pd_test_note(t,
                     "%s: ends separated %d, embedded %d, time_limit %d, perforated %d, unfinished %d (failures "
                     "counted as unfinished); eta not rising in %d of %d velocity, %d of %d diameter, %d of %d "
                     "density neighbour pairs",
                     lv[level], ends[PD_END_SEPARATED], ends[PD_END_EMBEDDED], ends[PD_END_TIME_LIMIT],
                     ends[PD_END_PERFORATED], ends[PD_END_UNFINISHED], bad[0], pairs[0], bad[1], pairs[1], bad[2],
                     pairs[2]);
        PD_EXPECT(bad[0] == 0 && bad[1] == 0, "%s: eta rises with velocity and size everywhere", lv[level]);
        PD_EXPECT(ends[PD_END_SEPARATED] + ends[PD_END_EMBEDDED] == MAP_N, "%s: every run ends separated or embedded",
                  lv[level]);
    }
}
