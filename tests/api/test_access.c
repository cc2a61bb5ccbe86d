/* test_access.c — access control (issue 8): the bearer token from the environment or a file, compared in
 * full (auth.c, constant-time pd_auth_equal), refusals for missing, wrong, shorter and longer tokens, map
 * jobs cancelled only with the token while a point job's id is its own capability; and a static check that
 * no SQL in server/ or solver/ is formatted from values (bound parameters only). */
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "auth.h"
#include "harness.h"
#include "svc.h"

#define ENV_TOKEN "env-token-abcdefghijklmnop"

PD_TEST(api_access, auth_equal_compares_whole_tokens)
{
    const char *tok = ENV_TOKEN;
    size_t n = strlen(tok);
    PD_EXPECT(pd_auth_equal(tok, n, tok, n), "equal tokens");
    PD_EXPECT(!pd_auth_equal(tok, n - 1, tok, n), "a prefix");
    PD_EXPECT(!pd_auth_equal("env-token-abcdefghijklmnopX", n + 1, tok, n), "one character more");
    PD_EXPECT(!pd_auth_equal("", 0, tok, n), "empty");
    char flip[64];
    for (size_t i = 0; i < n; i++) { /* any single differing byte, first to last */
        memcpy(flip, tok, n + 1);
        flip[i] ^= 0x01;
        PD_EXPECT(!pd_auth_equal(flip, n, tok, n), "byte %zu differs", i);
    }
}

static long post_map(const pd_test_daemon *d, const char *auth, pd_http_reply *r)
{
    const char *grid =
        "{\"substrate\":\"pa6\",\"velocities_m_s\":[333],\"densities_g_cm3\":[7.77],\"diameters_um\":[33]}";
    const char *h[] = {"Content-Type: application/json", auth, NULL};
    if (pd_http(d, "POST", "/v1/maps", grid, strlen(grid), auth ? h : NULL, r)) return -1;
    return r->status;
}

PD_TEST(api_access, token_from_the_environment_guards_maps_and_map_job_cancel)
{
    pd_test_daemon d;
    pd_http_reply r;
    const char *args[] = {"--mesh", "coarse", "--no-precompute", "--no-finer-precompute", NULL};
    setenv("POLYDEP_TOKEN", ENV_TOKEN, 1);
    int started = pd_daemon_start(&d, 0, args);
    unsetenv("POLYDEP_TOKEN");
    PD_EXPECT(started == 0, "daemon did not start with POLYDEP_TOKEN");
    static const char *const wrong[] = {NULL,
                                        "Authorization: Bearer " ENV_TOKEN "x",
                                        "Authorization: Bearer env-token-abcdefghijklmno",
                                        "Authorization: Bearer env-token-abcdefghijklmnoq",
                                        "Authorization: Basic ZW52LXRva2VuOmFiYw==",
                                        "Authorization: " ENV_TOKEN,
                                        "Authorization: Bearer"};
    for (size_t i = 0; i < sizeof wrong / sizeof wrong[0]; i++) {
        PD_EXPECT_INT(post_map(&d, wrong[i], &r), 401, wrong[i] ? wrong[i] : "no Authorization header");
        PD_EXPECT(strstr(r.content_type, "application/problem+json"), "401 is a problem document");
        pd_http_reply_free(&r);
    }
    PD_EXPECT_INT(post_map(&d, "Authorization: bearer " ENV_TOKEN, &r), 202, "the right token (scheme in lower case)");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    pd_http_reply_free(&r);
    /* cancelling the map job needs the token too */
    PD_EXPECT(pd_http(&d, "DELETE", loc, NULL, 0, NULL, &r) == 0, "DELETE map job: no response");
    PD_EXPECT_INT(r.status, 401, "DELETE of a map job without the token");
    pd_http_reply_free(&r);
    const char *ok[] = {"Authorization: Bearer " ENV_TOKEN, NULL};
    PD_EXPECT(pd_http(&d, "DELETE", loc, NULL, 0, ok, &r) == 0, "DELETE map job: no response");
    PD_EXPECT(r.status == 200 || r.status == 409, "DELETE of a map job with the token: %ld", r.status);
    pd_http_reply_free(&r);
    /* a point job's id is its capability: its owner cancels without a token */
    const char *q = "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":5.55},\"diameter_um\":44.4,"
                    "\"velocity_m_s\":321,\"mode\":\"exact\",\"wait_s\":0}";
    PD_EXPECT(pd_http(&d, "POST", "/v1/predict", q, strlen(q), NULL, &r) == 0, "predict: no response");
    PD_EXPECT_INT(r.status, 202, "a miss with wait_s 0");
    snprintf(loc, sizeof loc, "%s", r.location);
    pd_http_reply_free(&r);
    PD_EXPECT(pd_http(&d, "DELETE", loc, NULL, 0, NULL, &r) == 0, "DELETE point job: no response");
    PD_EXPECT(r.status == 200 || r.status == 409, "DELETE of a point job by its id, no token: %ld", r.status);
    pd_http_reply_free(&r);
    /* an unknown id of the right shape is simply not there */
    PD_EXPECT(pd_http(&d, "DELETE", "/v1/jobs/0123456789abcdef0123456789abcdef", NULL, 0, NULL, &r) == 0,
              "no response");
    PD_EXPECT_INT(r.status, 404, "DELETE of an unknown job");
    pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

PD_TEST(api_access, a_short_token_is_refused_at_start)
{
    pd_test_daemon d;
    char path[600];
    memset(&d, 0, sizeof d);
    snprintf(d.dir, sizeof d.dir, "/tmp/pd-test-XXXXXX");
    PD_EXPECT(mkdtemp(d.dir) != NULL, "mkdtemp");
    snprintf(d.db_path, sizeof d.db_path, "%s/polydep.db", d.dir);
    snprintf(d.log_path, sizeof d.log_path, "%s/polydepd.log", d.dir);
    snprintf(path, sizeof path, "%s/token", d.dir);
    FILE *f = fopen(path, "w");
    PD_EXPECT(f != NULL, "token file");
    fputs("short\n", f);
    fclose(f);
    const char *args[] = {"--token-file", path, NULL};
    PD_EXPECT(pd_daemon_start(&d, 1, args) != 0, "polydepd started with a 5-character token");
    setenv("POLYDEP_TOKEN", "short", 1);
    int st = pd_daemon_start(&d, 1, NULL);
    unsetenv("POLYDEP_TOKEN");
    PD_EXPECT(st != 0, "polydepd started with a 5-character POLYDEP_TOKEN");
    pd_daemon_cleanup(&d);
}

/* Every formatted string in solver/, core/, server/ and cli/ that looks like SQL. Allowed: the migration counter in
 * db.c ("PRAGMA user_version=%d", an integer from the binary; PRAGMA takes no parameters). */
PD_TEST(api_access, sql_is_never_formatted_from_values)
{
    static const char *const dirs[] = {"solver", "core", "server", "cli"};
    static const char *const sql_words[] = {"SELECT", "INSERT",  "UPDATE", "DELETE", "CREATE", "PRAGMA",
                                            "BEGIN",  "REPLACE", "DROP",   "ALTER",  "WHERE"};
    int files = 0, bad = 0;
    char first[1024] = "";
    for (size_t k = 0; k < sizeof dirs / sizeof dirs[0]; k++) {
        DIR *dir = opendir(dirs[k]);
        PD_EXPECT(dir != NULL, "cannot list %s/ (run from the repository root)", dirs[k]);
        struct dirent *e;
        while ((e = readdir(dir))) {
            size_t n = strlen(e->d_name);
            if (n < 3 || strcmp(e->d_name + n - 2, ".c")) continue;
            char path[300], line[4096];
            snprintf(path, sizeof path, "%s/%s", dirs[k], e->d_name);
            FILE *f = fopen(path, "r");
            if (!f) continue;
            files++;
            for (int ln = 1; fgets(line, sizeof line, f); ln++) {
                int fmt = strstr(line, "printf(") != NULL || strstr(line, "mprintf") != NULL;
                if (strstr(line, "sqlite3_mprintf") || strstr(line, "sqlite3_vmprintf") ||
                    strstr(line, "sqlite3_snprintf"))
                    fmt = 2;
                if (!fmt) continue;
                int sql = fmt == 2;
                for (size_t w = 0; w < sizeof sql_words / sizeof sql_words[0] && !sql; w++) {
                    char pat[32];
                    snprintf(pat, sizeof pat, "\"%s ", sql_words[w]);
                    sql = strstr(line, pat) != NULL;
                }
                if (!sql || strstr(line, "\"PRAGMA user_version=%d;\"")) continue;
                if (!bad) snprintf(first, sizeof first, "%s:%d: %.300s", path, ln, line);
                bad++;
            }
            fclose(f);
        }
        closedir(dir);
    }
    PD_EXPECT(files > 10, "only %d source files found", files);
    PD_EXPECT_INT(bad, 0, first[0] ? first : "formatted SQL");
}
