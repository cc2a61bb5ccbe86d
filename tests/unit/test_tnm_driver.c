/* test_tnm_driver.c — the material-point driver and `polydep stress-strain`: programs (ramp, hold,
 * unload, recovery) against tnm.md T10/T11, strain paths against the uniaxial driver, the CLI's CSV. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>
#include "harness.h"
#include "polydep/tnm_driver.h"

typedef struct {
    pd_tnm_sample s[20000];
    int n;
} rec;

static int record(void *ctx, const pd_tnm_sample *s)
{
    rec *r = ctx;
    if (r->n < 20000) r->s[r->n++] = *s;
    return 0;
}

PD_TEST(tnm_driver, program_unload_and_recovery)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    pd_tnm_program prog = {.rate_per_s = 1e-2, .strain_to = -0.2, .unload = 1, .recover_s = 1e4, .max_dstrain = 1e-4};
    rec *r = calloc(1, sizeof *r);
    pd_error err;
    PD_EXPECT(pd_tnm_run_uniaxial(&p, &prog, record, r, &err) == PD_OK, "%s", err.msg);
    int peak = 0;
    for (int i = 0; i < r->n; i++)
        if (r->s[i].strain_zz <= -0.2 + 1e-12) {
            peak = i;
            break;
        }
    PD_EXPECT_REL(r->s[peak].sigma_zz_pa / 1e6, -29.153, 0.003, "T11 stress at -0.2");
    /* the first sample at zero stress ends the unloading */
    int z = -1;
    for (int i = peak; i < r->n; i++)
        if (fabs(r->s[i].sigma_zz_pa) <= 1e-10 * pd_tnm_bulk_modulus_pa(&p)) {
            z = i;
            break;
        }
    PD_EXPECT(z > 0, "zero stress reached");
    PD_EXPECT_NEAR(r->s[z].strain_zz, -0.1147, 5e-4, "T11 strain at zero stress on unloading");
    const pd_tnm_sample *end = &r->s[r->n - 1];
    PD_EXPECT_NEAR(end->time_s - r->s[z].time_s, 1e4, 1e-6, "recovery lasted 1e4 s");
    PD_EXPECT_NEAR(end->strain_zz, -0.1092, 5e-4, "T11 residual strain after 1e4 s at zero stress");
    /* the driver's tolerance: 1e-10 of the bulk modulus (1.8 Pa here) */
    PD_EXPECT_NEAR(end->sigma_zz_pa, 0.0, 1e-10 * pd_tnm_bulk_modulus_pa(&p), "zero stress during recovery");
    PD_EXPECT(fabs(end->sigma_rr_pa) <= 1e-10 * pd_tnm_bulk_modulus_pa(&p), "zero lateral stress");
    free(r);
}

PD_TEST(tnm_driver, program_hold_relaxes)
{
    pd_tnm_params p;
    pd_tnm_params_uhmwpe(&p);
    pd_tnm_program prog = {
        .rate_per_s = 1e-2, .strain_to = -0.05, .hold_s = 1e4, .max_dstrain = 1e-4, .hold_steps_per_decade = 400};
    rec *r = calloc(1, sizeof *r);
    pd_error err;
    PD_EXPECT(pd_tnm_run_uniaxial(&p, &prog, record, r, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT_REL(r->s[r->n - 1].sigma_zz_pa / 1e6, -14.661, 0.005, "T10 stress after 1e4 s hold");
    PD_EXPECT(pd_tnm_run_uniaxial(&p, &(pd_tnm_program){.rate_per_s = 0, .strain_to = -0.1}, NULL, NULL, &err) ==
                  PD_EINVAL,
              "zero rate refused");
    PD_EXPECT(strstr(err.msg, "rate") != NULL, "message names the rate: %s", err.msg);
    free(r);
}

PD_TEST(tnm_driver, paths_match_the_uniaxial_driver)
{
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    /* compression at 1e3 /s to -0.3 then back to -0.1, as a path and as ramps */
    double tp[3] = {0, 3e-4, 5e-4}, eps[9] = {0, 0, 0, 0, -0.3, 0, 0, -0.1, 0};
    rec *a = calloc(1, sizeof *a), *b = calloc(1, sizeof *b);
    pd_error err;
    PD_EXPECT(pd_tnm_run_path(&p, tp, eps, 3, 1, 1e-4, record, a, &err) == PD_OK, "%s", err.msg);
    pd_tnm_point pt;
    pd_tnm_point_init(&p, &pt);
    for (int i = 1; i <= 3000; i++)
        PD_EXPECT(pd_tnm_uniaxial_step(&p, &pt, -1e-4 * i, 1e-7, &err) == PD_OK, "%s", err.msg);
    for (int i = 1; i <= 2000; i++)
        PD_EXPECT(pd_tnm_uniaxial_step(&p, &pt, -0.3 + 1e-4 * i, 1e-7, &err) == PD_OK, "%s", err.msg);
    const pd_tnm_sample *e = &a->s[a->n - 1];
    PD_EXPECT_REL(e->sigma_zz_pa, pt.sigma_pa[4], 1e-9, "path = ramps");
    /* feed the lateral strains back as a fully prescribed path: same axial stress, zero lateral stress */
    int n = a->n;
    double *t2 = malloc(n * sizeof *t2), *e2 = malloc(3 * n * sizeof *e2);
    for (int i = 0; i < n; i++) {
        t2[i] = a->s[i].time_s;
        e2[3 * i] = e2[3 * i + 2] = a->s[i].strain_rr;
        e2[3 * i + 1] = a->s[i].strain_zz;
    }
    PD_EXPECT(pd_tnm_run_path(&p, t2, e2, n, 0, 1e-4, record, b, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT_REL(b->s[b->n - 1].sigma_zz_pa, e->sigma_zz_pa, 1e-6, "prescribed path reproduces the axial stress");
    PD_EXPECT(fabs(b->s[b->n - 1].sigma_rr_pa) < 1e-5 * fabs(e->sigma_zz_pa), "and the zero lateral stress");
    double bad_t[2] = {1, 0.5};
    PD_EXPECT(pd_tnm_run_path(&p, bad_t, eps, 2, 1, 0, NULL, NULL, &err) == PD_EINVAL, "decreasing time refused");
    free(t2);
    free(e2);
    free(a);
    free(b);
}

PD_TEST(tnm_driver, cli_stress_strain_csv)
{
    char bin[512], out[] = "/tmp/pd-test-ss-XXXXXX", cmd[1200];
    PD_EXPECT(pd_test_bin("polydep", bin, sizeof bin) != NULL, "polydep binary");
    int fd = mkstemp(out);
    PD_EXPECT(fd >= 0, "mkstemp");
    close(fd);
    snprintf(cmd, sizeof cmd,
             "%s stress-strain --material uhmwpe --rate 1e-2 --strain -0.2 --unload --step 1e-4 --out %s", bin, out);
    PD_EXPECT(system(cmd) == 0, "%s failed", cmd);
    FILE *fp = fopen(out, "r");
    PD_EXPECT(fp != NULL, "output file");
    char line[512];
    int rows = 0, header = 0;
    double s_min = 0, last_s = 1, last_e = 0;
    while (fgets(line, sizeof line, fp)) {
        if (line[0] == '#') continue;
        if (!header) {
            header = strncmp(line, "time_s,true_strain,true_stress_mpa,", 35) == 0;
            continue;
        }
        double tt, e, s;
        if (sscanf(line, "%lf,%lf,%lf", &tt, &e, &s) == 3) {
            rows++;
            if (s < s_min) s_min = s;
            last_s = s;
            last_e = e;
        }
    }
    fclose(fp);
    unlink(out);
    PD_EXPECT(header, "CSV header");
    PD_EXPECT(rows > 2000, "rows: %d", rows);
    PD_EXPECT_REL(s_min, -29.153, 0.003, "most compressive stress (MPa)");
    PD_EXPECT_NEAR(last_s, 0.0, 1e-5, "ends at zero stress");
    PD_EXPECT_NEAR(last_e, -0.1147, 5e-4, "at the T11 strain");
    snprintf(cmd, sizeof cmd, "%s stress-strain --material nosuch --rate 1 --strain -0.1 >/dev/null 2>&1", bin);
    PD_EXPECT(system(cmd) != 0, "unknown material fails");
    snprintf(cmd, sizeof cmd, "%s stress-strain --rate 1 >/dev/null 2>&1", bin);
    PD_EXPECT(WEXITSTATUS(system(cmd)) == 2, "missing options: usage error");
}
