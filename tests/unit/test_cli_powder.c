/* test_cli_powder.c — `polydep coverage --solve MESH` takes eta per size from the impact solver: each
 * size's eta is what `polydep impact` gives at that size and velocity. Runs the built binary, coarse mesh. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"

static cJSON *run(const char *args)
{
    char bin[1024], cmd[2048];
    pd_test_bin("polydep", bin, sizeof bin);
    snprintf(cmd, sizeof cmd, "'%s' %s 2>/dev/null", bin, args);
    FILE *p = popen(cmd, "r");
    if (!p) return NULL;
    static char buf[1 << 16];
    size_t n = fread(buf, 1, sizeof buf - 1, p);
    buf[n] = '\0';
    return pclose(p) == 0 ? cJSON_Parse(buf) : NULL;
}

static double num(const cJSON *o, const char *name)
{
    const cJSON *x = cJSON_GetObjectItemCaseSensitive(o, name);
    return cJSON_IsNumber(x) ? x->valuedouble : NAN;
}

PD_TEST(cli_powder, coverage_solve_uses_the_impact_solver_per_size)
{
    cJSON *j = run("coverage --psd 22,32,41 --density 8.96 --velocity 300 --nodes 3 --solve coarse");
    PD_EXPECT(j != NULL, "polydep coverage --solve coarse failed");
    const cJSON *sizes = cJSON_GetObjectItemCaseSensitive(j, "sizes");
    PD_EXPECT_INT(cJSON_GetArraySize(sizes), 3, "sizes");
    for (int i = 0; i < 3; i++) {
        const cJSON *s = cJSON_GetArrayItem(sizes, i);
        char args[256];
        snprintf(args, sizeof args, "impact --mesh coarse --density 8.96 --diameter %.17g --velocity 300",
                 num(s, "diameter_um"));
        cJSON *im = run(args);
        PD_EXPECT(im != NULL, "polydep %s failed", args);
        PD_EXPECT_NEAR(num(s, "eta"), num(im, "eta"), 1e-6, "coverage --solve eta = polydep impact eta");
        cJSON_Delete(im);
    }
    cJSON_Delete(j);
}
