/* test_cli_coverage.c — `polydep nozzle` and `polydep coverage` print JSON that carries the solver's
 * answers: the paper's Sn 300 m/s case gives Table 4's 29.53 %, a PSD query gives per-size results and
 * deposited fractions, and out-of-range settings come back as warnings. Runs the built binary. */
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"

/* Run `polydep ARGS` and parse its stdout; NULL on failure. */
static cJSON *run_json(const char *args, int *exit_status)
{
    char bin[1024], cmd[2048];
    pd_test_bin("polydep", bin, sizeof bin);
    snprintf(cmd, sizeof cmd, "'%s' %s 2>/dev/null", bin, args);
    FILE *p = popen(cmd, "r");
    if (!p) return NULL;
    static char buf[1 << 16];
    size_t n = fread(buf, 1, sizeof buf - 1, p);
    buf[n] = '\0';
    int st = pclose(p);
    if (exit_status) *exit_status = st;
    return cJSON_Parse(buf);
}

static double num(const cJSON *o, const char *a, const char *b)
{
    const cJSON *x = cJSON_GetObjectItemCaseSensitive(o, a);
    if (b) x = cJSON_GetObjectItemCaseSensitive(x, b);
    return cJSON_IsNumber(x) ? x->valuedouble : -1e300;
}

PD_TEST(cli_coverage, coverage_paper_case_and_psd_query)
{
    int st;
    cJSON *j = run_json("coverage --powder Sn --eta 0.8 --velocity 300", &st);
    PD_EXPECT(j && st == 0, "polydep coverage failed (status %d)", st);
    PD_EXPECT_NEAR(num(j, "coverage", "coverage_pct"), 29.53, 0.01, "Sn 300 m/s coverage");
    PD_EXPECT_NEAR(num(j, "deposit", "mass_fraction"), 0.5, 1e-9, "P = 0.5 at eta_c");
    cJSON_Delete(j);

    j = run_json("coverage --psd 22,32,41 --density 8.96 --eta 0.85 --pressure-mpa 0.6 --nodes 5", &st);
    PD_EXPECT(j && st == 0, "PSD query failed (status %d)", st);
    const cJSON *sizes = cJSON_GetObjectItemCaseSensitive(j, "sizes");
    PD_EXPECT_INT(cJSON_GetArraySize(sizes), 5, "one entry per node");
    double prev_v = 1e9;
    const cJSON *s;
    cJSON_ArrayForEach(s, sizes)
    {
        double v = num(s, "velocity_m_s", NULL);
        PD_EXPECT(v > 200 && v < 400 && v < prev_v, "node velocity %g (previous %g)", v, prev_v);
        prev_v = v;
    }
    PD_EXPECT(num(j, "coverage", "coverage_pct") > 0, "coverage present");
    cJSON_Delete(j);

    j = run_json("nozzle --gas air --pressure-mpa 0.7 --temperature-c 25 --nozzle generic-low-pressure "
                 "--standoff-mm 30 --diameter 30 --density 8.96",
                 &st);
    PD_EXPECT(j && st == 0, "polydep nozzle failed (status %d)", st);
    PD_EXPECT_NEAR(num(j, "gas_flow", "jet_velocity_m_s"), 504, 2, "fully expanded jet at 25 C");
    const cJSON *w = cJSON_GetObjectItemCaseSensitive(j, "warnings");
    PD_EXPECT(cJSON_IsArray(w) && cJSON_GetArraySize(w) == 0, "paper settings warned");
    cJSON_Delete(j);

    j = run_json("nozzle --pressure-mpa 3 --diameter 3", &st);
    PD_EXPECT(j && st == 0, "polydep nozzle (out of range) failed (status %d)", st);
    w = cJSON_GetObjectItemCaseSensitive(j, "warnings");
    PD_EXPECT(cJSON_GetArraySize(w) >= 2, "3 MPa on the low-pressure nozzle, 3 um: %d warnings", cJSON_GetArraySize(w));
    cJSON_Delete(j);

    j = run_json("coverage --eta 1.5", &st);
    PD_EXPECT(j == NULL && st != 0, "eta 1.5 accepted");
}
