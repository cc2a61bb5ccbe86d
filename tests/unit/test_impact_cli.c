/* test_impact_cli.c — `polydep impact` end to end: the JSON summary and the CSV history. */
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include "harness.h"

static char *slurp(FILE *f)
{
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    if (!buf) return NULL;
    size_t got;
    while ((got = fread(buf + n, 1, cap - n - 1, f)) > 0) {
        n += got;
        if (n + 1 >= cap) break;
    }
    buf[n] = 0;
    return buf;
}

/* the JSON printed by a command that exits 0, or NULL (status in *status) */
static cJSON *run_json(const char *cmd, int *status)
{
    FILE *p = popen(cmd, "r");
    if (!p) return NULL;
    char *out = slurp(p);
    *status = pclose(p);
    cJSON *j = out && *status == 0 ? cJSON_Parse(out) : NULL;
    free(out);
    return j;
}

PD_TEST(impact_cli, elastic_case_prints_json_and_history)
{
    char bin[4096], cmd[8192], csv[] = "/tmp/pd_impact_cli_XXXXXX";
    int fd = mkstemp(csv);
    PD_EXPECT(fd >= 0, "temp file");
    fclose(fdopen(fd, "w"));
    snprintf(cmd, sizeof cmd,
             "%s impact --substrate elastic --youngs-gpa 3 --poisson 0.4 --substrate-density 1.3 --density 7.8 "
             "--diameter 20 --velocity 10 --mesh coarse --failure-strain 0 --friction 0 --history %s",
             pd_test_bin("polydep", bin, sizeof bin), csv);
    int status = -1;
    cJSON *j = run_json(cmd, &status);
    PD_EXPECT(j != NULL, "polydep impact prints JSON and exits 0 (status %d)", status);
    const cJSON *eta = cJSON_GetObjectItem(j, "eta"), *end = cJSON_GetObjectItem(j, "end");
    const cJSON *pen = cJSON_GetObjectItem(j, "max_penetration_um");
    int ok = cJSON_IsNumber(eta) && cJSON_IsString(end) && cJSON_IsNumber(pen);
    double e = ok ? eta->valuedouble : -1, d = ok ? pen->valuedouble : -1;
    int separated = ok && strcmp(end->valuestring, "separated") == 0;
    /* ALE (the default) deletes nothing: the failure strain it used is none */
    int no_deletion = cJSON_IsNull(cJSON_GetObjectItem(j, "failure_strain"));
    cJSON_Delete(j);
    PD_EXPECT(no_deletion, "failure_strain is null under ALE");
    PD_EXPECT(ok, "eta, end and max_penetration_um present");
    PD_EXPECT(separated, "an elastic impact ends separated");
    PD_EXPECT(e >= 0 && e < 0.1, "elastic eta %.4f is small", e);
    PD_EXPECT_REL(d, 0.5934, 0.05, "Hertz indentation in um (coarse mesh)");
    FILE *h = fopen(csv, "r");
    PD_EXPECT(h != NULL, "history file");
    char line[1024];
    int lines = 0, header = 0;
    while (fgets(line, sizeof line, h)) {
        if (lines == 0) header = strncmp(line, "t_s,kinetic_particle_j", 22) == 0;
        lines++;
    }
    fclose(h);
    remove(csv);
    PD_EXPECT(header, "CSV header");
    PD_EXPECT(lines > 20, "history has samples (%d lines)", lines);
}

PD_TEST(impact_cli, unknown_substrate_is_a_usage_error)
{
    char bin[4096], cmd[8192];
    snprintf(cmd, sizeof cmd, "%s impact --substrate nosuch --density 8.96 --diameter 30 --velocity 300 2>/dev/null",
             pd_test_bin("polydep", bin, sizeof bin));
    int status = system(cmd);
    PD_EXPECT(WIFEXITED(status) && WEXITSTATUS(status) == 2, "exit status 2, got %d", status);
}

/* issue 12: a perforated block is answered verdict "invalid" with eta null and a warning, never "deposit" */
PD_TEST(impact_cli, perforated_block_is_invalid_not_deposit)
{
    char bin[4096], cmd[8192];
    snprintf(cmd, sizeof cmd, "%s impact --density 8.96 --diameter 30 --velocity 1200 --mesh coarse --method erosion",
             pd_test_bin("polydep", bin, sizeof bin));
    int status = -1;
    cJSON *j = run_json(cmd, &status);
    PD_EXPECT(j != NULL, "polydep impact prints JSON and exits 0 (status %d)", status);
    const cJSON *eta = cJSON_GetObjectItem(j, "eta"), *verdict = cJSON_GetObjectItem(j, "verdict");
    const cJSON *end = cJSON_GetObjectItem(j, "end"), *warn = cJSON_GetObjectItem(j, "warning");
    const cJSON *method = cJSON_GetObjectItem(j, "method"), *fs = cJSON_GetObjectItem(j, "failure_strain");
    PD_EXPECT(cJSON_IsNumber(fs) && fs->valuedouble == 1.0, "erosion prints the deletion strain it used (pa6: 1.0)");
    int ok = cJSON_IsNull(eta) && cJSON_IsString(verdict) && strcmp(verdict->valuestring, "invalid") == 0 &&
             cJSON_IsString(end) && strcmp(end->valuestring, "perforated") == 0 && cJSON_IsString(warn) &&
             strstr(warn->valuestring, "--depth-radii") != NULL && cJSON_IsString(method) &&
             strcmp(method->valuestring, "erosion") == 0;
    cJSON_Delete(j);
    PD_EXPECT(ok, "eta null, verdict invalid, end perforated, a warning naming --depth-radii, method erosion");
}
