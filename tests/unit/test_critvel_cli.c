/* test_critvel_cli.c — `polydep critical-velocity` and `polydep eta-interval` end to end: the critical
 * velocity of Cu 30 um on PA6 (coarse mesh) against direct impacts at v_cr - 10 and v_cr + 10 m/s (eta on
 * the right side of the threshold at each), the lowest inlet pressure against the nozzle model, and the
 * interval of one point containing its finer-mesh eta, and a powder's mass-fraction velocities against the
 * same command's critical velocity of its D50 and the rule that inverts F(v). */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include "cli_solve.h"
#include "harness.h"
#include "polydep/nozzle.h"

static cJSON *run_json(const char *args, int *status)
{
    char bin[4096], cmd[8192];
    snprintf(cmd, sizeof cmd, "%s %s", pd_test_bin("polydep", bin, sizeof bin), args);
    FILE *p = popen(cmd, "r");
    if (!p) return NULL;
    size_t cap = 1 << 20, n = 0, got;
    char *buf = malloc(cap);
    while (buf && (got = fread(buf + n, 1, cap - n - 1, p)) > 0)
        n += got;
    if (buf) buf[n] = 0;
    *status = pclose(p);
    cJSON *j = buf ? cJSON_Parse(buf) : NULL;
    free(buf);
    return j;
}

static double num(const cJSON *o, const char *name)
{
    const cJSON *v = cJSON_GetObjectItem(o, name);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

PD_TEST(critvel_cli, cu30_against_direct_impacts)
{
    int status = -1;
    cJSON *j = run_json("critical-velocity --substrate pa6 --density 8.96 --diameter 30 --mesh coarse "
                        "--gas air --temperature-c 25 --nozzle generic-low-pressure --standoff-mm 30",
                        &status);
    PD_EXPECT(j && status == 0, "polydep critical-velocity exit status %d, JSON %s", status, j ? "yes" : "no");
    double vc = num(j, "critical_velocity_m_s"), thr = num(j, "eta_threshold");
    const cJSON *b = cJSON_GetObjectItem(j, "bracket_m_s"), *lp = cJSON_GetObjectItem(j, "lowest_pressure");
    double blo = cJSON_GetArrayItem(b, 0) ? cJSON_GetArrayItem(b, 0)->valuedouble : NAN;
    double bhi = cJSON_GetArrayItem(b, 1) ? cJSON_GetArrayItem(b, 1)->valuedouble : NAN;
    double p_mpa = lp ? num(lp, "pressure_mpa") : NAN;
    int n_evals = cJSON_GetArraySize(cJSON_GetObjectItem(j, "evaluations"));
    cJSON_Delete(j);
    pd_test_note(t,
                 "Cu 30 um on PA6, coarse: v_cr %.1f m/s (bracket %.2f..%.2f, %d solves); lowest air pressure %.3f MPa",
                 vc, blo, bhi, n_evals, p_mpa);
    PD_EXPECT(thr == 0.8, "PA6 threshold 0.8, got %g", thr);
    PD_EXPECT(vc >= 150 && vc <= 400, "v_cr %g in the paper's bracket region", vc);
    PD_EXPECT(blo <= vc && vc <= bhi && bhi - blo <= 1.0, "bracket %g..%g of width <= 1 m/s holds v_cr", blo, bhi);
    /* direct impacts, not through the search */
    double e_lo, e_hi;
    pd_error err;
    PD_EXPECT(pd_cli_solve_eta("pa6", "coarse", 8960, 30e-6, vc - 10, &e_lo, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(pd_cli_solve_eta("pa6", "coarse", 8960, 30e-6, vc + 10, &e_hi, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(e_lo < thr, "eta %.4f at v_cr - 10 = %.1f m/s is below the threshold", e_lo, vc - 10);
    PD_EXPECT(e_hi > thr, "eta %.4f at v_cr + 10 = %.1f m/s is above the threshold", e_hi, vc + 10);
    /* the nozzle at the lowest pressure reaches v_cr, 1 kPa lower does not */
    pd_nozzle_input in;
    pd_nozzle_input_default(&in);
    pd_nozzle_result r;
    in.p0_pa = 1e6 * p_mpa + 1e3;
    PD_EXPECT(pd_nozzle_solve(&in, &r, &err) == PD_OK && r.impact_velocity_m_s >= vc, "%.1f m/s at %g MPa",
              r.impact_velocity_m_s, in.p0_pa / 1e6);
    in.p0_pa = 1e6 * p_mpa - 1e3;
    PD_EXPECT(pd_nozzle_solve(&in, &r, &err) == PD_OK && r.impact_velocity_m_s < vc, "%.1f m/s at %g MPa",
              r.impact_velocity_m_s, in.p0_pa / 1e6);
}

PD_TEST(critvel_cli, interval_contains_the_finer_mesh)
{
    int status = -1;
    cJSON *j =
        run_json("eta-interval --substrate pa6 --material Cu --diameter 30 --velocity 300 --mesh coarse", &status);
    PD_EXPECT(j && status == 0, "polydep eta-interval exit status %d", status);
    const cJSON *iv = cJSON_GetObjectItem(j, "eta_interval"), *parts = cJSON_GetObjectItem(j, "interval_parts");
    const cJSON *d = parts ? cJSON_GetObjectItem(parts, "discretisation") : NULL;
    double lo = cJSON_GetArrayItem(iv, 0) ? cJSON_GetArrayItem(iv, 0)->valuedouble : NAN;
    double hi = cJSON_GetArrayItem(iv, 1) ? cJSON_GetArrayItem(iv, 1)->valuedouble : NAN;
    double eta = num(j, "eta"), finer = d ? num(d, "eta_finer") : NAN;
    const cJSON *verdict = cJSON_GetObjectItem(j, "verdict");
    int deposit = cJSON_IsString(verdict) && !strcmp(verdict->valuestring, "deposit");
    cJSON_Delete(j);
    PD_EXPECT(lo <= eta && eta <= hi, "eta %g in its interval %g..%g", eta, lo, hi);
    PD_EXPECT(lo <= finer && finer <= hi, "the standard mesh's eta %g in the coarse interval %g..%g", finer, lo, hi);
    /* Cu 30 um at 300 m/s: eta about 0.91, far above 0.8 against an interval of a few hundredths */
    PD_EXPECT(deposit, "a point far above the threshold is a deposit, not borderline");
}

/* Cu, D50 30 um, sigma_g 1.08, three slices on the coarse mesh. The slice count is odd, so the middle slice is
 * the D50 and F(v_(2)) = 1/2 falls on it: v_50 is the critical velocity of a 30 um particle, which the same
 * command gives for --diameter 30 (to the searches' 1 m/s tolerance). v_90 is past the last slice's
 * (k - 1/2)/n = 5/6, so it is the highest of the three slices' critical velocities (critvel.h). */
PD_TEST(critvel_cli, powder_fractions_against_the_d50_and_the_slices)
{
    int status = -1;
    cJSON *j = run_json("critical-velocity --material Cu --d50=30 --gsd=1.08 --nodes=3 --mesh=coarse", &status);
    PD_EXPECT(j && status == 0, "polydep critical-velocity with a powder: exit status %d", status);
    const cJSON *fr = cJSON_GetObjectItem(j, "mass_fraction_velocities"), *sizes = cJSON_GetObjectItem(j, "sizes");
    PD_EXPECT(cJSON_GetArraySize(fr) == 2 && cJSON_GetArraySize(sizes) == 3, "two fractions, three slices");
    double v50 = num(cJSON_GetArrayItem(fr, 0), "velocity_m_s"), v90 = num(cJSON_GetArrayItem(fr, 1), "velocity_m_s");
    double vmax = -INFINITY, msum = 0;
    for (const cJSON *x = sizes ? sizes->child : NULL; x; x = x->next) {
        vmax = fmax(vmax, num(x, "critical_velocity_m_s"));
        msum += num(x, "mass_fraction");
    }
    PD_EXPECT_NEAR(num(cJSON_GetArrayItem(fr, 0), "mass_fraction"), 0.5, 1e-12, "the default fractions: 50 %%");
    PD_EXPECT_NEAR(msum, 1, 1e-9, "the slices hold all the mass");
    PD_EXPECT(cJSON_IsString(cJSON_GetObjectItem(j, "mass_fraction_method")), "the answer says how F(v) is made");
    cJSON_Delete(j);
    cJSON *one = run_json("critical-velocity --material Cu --diameter 30 --mesh coarse", &status);
    PD_EXPECT(one && status == 0, "the D50 alone: exit status %d", status);
    double vd50 = num(one, "critical_velocity_m_s");
    cJSON_Delete(one);
    pd_test_note(t, "Cu D50 30 um sigma_g 1.08, coarse: v_50 %.2f m/s (the D50 alone %.2f), v_90 %.2f m/s", v50, vd50,
                 v90);
    PD_EXPECT_NEAR(v50, vd50, 1.0, "v_50 of the powder is the D50's critical velocity");
    PD_EXPECT(v90 == vmax, "v_90 is the highest slice's critical velocity: %g, slices' highest %g", v90, vmax);
}

PD_TEST(critvel_cli, usage_errors)
{
    char bin[4096], cmd[8192];
    snprintf(cmd, sizeof cmd, "%s critical-velocity --density 8.96 2>/dev/null",
             pd_test_bin("polydep", bin, sizeof bin));
    int st = system(cmd);
    PD_EXPECT(WIFEXITED(st) && WEXITSTATUS(st) == 2, "no diameter: usage error 2, got %d", st);
    snprintf(cmd, sizeof cmd, "%s critical-velocity --material Xx --diameter 30 2>/dev/null",
             pd_test_bin("polydep", bin, sizeof bin));
    st = system(cmd);
    PD_EXPECT(WIFEXITED(st) && WEXITSTATUS(st) == 2, "unknown material: usage error 2, got %d", st);
    static const char *const powder_errors[][2] = {
        {"--material Cu --diameter 30 --powder Cu", "a diameter and a powder"},
        {"--material Cu --d50 30", "--d50 without --gsd"},
        {"--material Cu --powder Cu --mass-fractions 0.5,1", "a mass fraction of 1"},
        {"--powder Cu --upper", "a powder with --upper"},
        {"--material Cu --psd 20,30", "--psd with two diameters"},
    };
    for (size_t i = 0; i < sizeof powder_errors / sizeof powder_errors[0]; i++) {
        snprintf(cmd, sizeof cmd, "%s critical-velocity %s 2>/dev/null", pd_test_bin("polydep", bin, sizeof bin),
                 powder_errors[i][0]);
        st = system(cmd);
        PD_EXPECT(WIFEXITED(st) && WEXITSTATUS(st) == 2, "%s: usage error 2, got %d", powder_errors[i][1], st);
    }
}
