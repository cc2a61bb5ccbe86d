/* test_cli_contract.c — the CLI as a user meets it: an unknown option is called unknown, a failing run writes
 * nothing to stdout, every JSON-printing subcommand prints the same style, and `polydep impact` carries the
 * warnings the API gives for the same point. Runs the built binary. */
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>
#include "harness.h"

/* Run "polydep ARGS" with stdout and stderr captured separately; the exit status. */
static int run(const char *args, char *out, size_t out_n, char *err, size_t err_n)
{
    char bin[4096], cmd[8192], ef[] = "/tmp/pd_cli_contract_XXXXXX";
    int fd = mkstemp(ef);
    if (fd < 0) return -1;
    snprintf(cmd, sizeof cmd, "%s %s 2>%s", pd_test_bin("polydep", bin, sizeof bin), args, ef);
    FILE *p = popen(cmd, "r");
    size_t n = p ? fread(out, 1, out_n - 1, p) : 0;
    out[n] = '\0';
    int st = p ? pclose(p) : -1;
    FILE *e = fdopen(fd, "r");
    n = e ? fread(err, 1, err_n - 1, e) : 0;
    err[n] = '\0';
    if (e) fclose(e);
    unlink(ef);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

PD_TEST(cli_contract, an_unknown_option_is_called_unknown_in_every_subcommand)
{
    static const char *const cmds[] = {
        "impact",           "stress-strain --material pa6", "nozzle", "coverage", "calibrate", "eta-interval", "merge",
        "critical-velocity"};
    char out[4096], err[4096], args[256];
    for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++) {
        snprintf(args, sizeof args, "%s --no-such-option", cmds[i]); /* last: no value follows */
        int st = run(args, out, sizeof out, err, sizeof err);
        PD_EXPECT(st == 2 && strstr(err, "unknown option '--no-such-option'"), "polydep %s: exit %d, stderr: %s", args,
                  st, err);
    }
}

PD_TEST(cli_contract, a_failing_stress_strain_writes_nothing_to_stdout)
{
    char out[4096], err[4096];
    int st = run("stress-strain --material pa6 --rate 1e3 --strain 5", out, sizeof out, err, sizeof err);
    PD_EXPECT(st == 1 && out[0] == '\0', "exit %d (want 1) and stdout '%.200s' (want empty)", st, out);
    PD_EXPECT(strstr(err, "within -3..3") != NULL, "the reason on stderr: %s", err);
}

/* One JSON style: the pretty form pd_cli_print_json writes (an object opened on its own line, members on
 * their own lines, tab-indented), for impact as for nozzle. And impact's warnings are the API's sentences. */
PD_TEST(cli_contract, impact_json_has_the_house_style_and_the_api_warnings)
{
    static char out[65536], err[4096], out2[65536];
    int st = run("impact --density 8.96 --diameter 30 --velocity 450 --mesh coarse", out, sizeof out, err, sizeof err);
    PD_EXPECT(st == 0, "impact exit %d: %s", st, err);
    st =
        run("nozzle --gas air --pressure-mpa 0.7 --temperature-c 25 --diameter 30", out2, sizeof out2, err, sizeof err);
    PD_EXPECT(st == 0, "nozzle exit %d: %s", st, err);
    PD_EXPECT(!strncmp(out, "{\n\t\"", 4) && !strncmp(out2, "{\n\t\"", 4), "same style: impact '%.20s', nozzle '%.20s'",
              out, out2);
    cJSON *j = cJSON_Parse(out);
    PD_EXPECT(j != NULL, "impact prints JSON");
    const cJSON *w = cJSON_GetObjectItemCaseSensitive(j, "warnings");
    int provisional = 0, velocity = 0;
    for (const cJSON *s = w ? w->child : NULL; s; s = s->next) {
        provisional |= !strncmp(s->valuestring, "PROVISIONAL material data: the pa6 set", 38);
        velocity |= !strcmp(s->valuestring, "velocity outside 200-400 m/s, the range the paper's maps cover: "
                                            "extrapolation");
    }
    cJSON_Delete(j);
    PD_EXPECT(provisional && velocity, "impact's warnings: the provisional set and the extrapolation: %.600s", out);
}

/* --ensemble and --ensemble-dir (docs/tnm.md) are options of calibrate: missing the others, the complaint is
 * about those, not an unknown option. */
PD_TEST(cli_contract, calibrate_knows_its_ensemble_options)
{
    char out[4096], err[8192];
    int st = run("calibrate --ensemble 3 --ensemble-dir /nonexistent", out, sizeof out, err, sizeof err);
    PD_EXPECT(st == 2 && strstr(err, "--start, --data, --fit and --out are required") && !strstr(err, "unknown"),
              "exit %d, stderr: %s", st, err);
}
