/* test_fuzz_regress.c — inputs the fuzzers once crashed on (tests/fuzz/regress/TARGET/), as unit tests on
 * the shipped interfaces. tests/fuzz/run.sh also replays them through the fuzz targets first.
 *   calib_csv: a data row with "nan" or an overflowing number was taken into the fit as a non-finite
 *   value; `polydep calibrate` must refuse the file naming the line. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include "harness.h"

static int run_calibrate(const char *data, char *err, size_t n)
{
    char bin[4096], cmd[8192];
    pd_test_bin("polydep", bin, sizeof bin);
    snprintf(cmd, sizeof cmd, "'%s' calibrate --start pa6 --data '%s' --fit mu_a --out /dev/null 2>&1", bin, data);
    FILE *p = popen(cmd, "r");
    if (!p) return -1;
    size_t got = fread(err, 1, n - 1, p);
    err[got] = '\0';
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

PD_TEST(fuzz_regress, calibration_csv_with_non_finite_numbers_is_refused)
{
    static const char *const files[] = {"tests/fuzz/regress/calib_csv/nan_strain.csv",
                                        "tests/fuzz/regress/calib_csv/overflow_rate.csv"};
    char out[2048];
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        int st = run_calibrate(files[i], out, sizeof out);
        PD_EXPECT(st != 0 && st != -1, "%s: polydep calibrate exit status %d (expected a refusal): %s", files[i], st,
                  out);
        PD_EXPECT(strstr(out, "line 2") != NULL, "%s: the refusal names the line: %s", files[i], out);
    }
}
