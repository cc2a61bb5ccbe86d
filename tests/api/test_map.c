/* test_map.c — sharded precompute end to end with the real binaries and the real solver (coarse mesh, a
 * 4-point grid): `polydep map` in one run on 3 threads and in 3 shards on one thread each, `polydep merge` of
 * the shards, and the rows compared bit for bit (every column but the wall time and the insertion time); refused merges
 * create nothing. */
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "daemon.h"
#include "deploy_util.h"
#include "harness.h"

#define GRID "v=250,350;d=20;rho=8.96,2.7"

/* Every row of a cache file, doubles in hex (%a, exact), in key order; NULL on error. *rows counts. */
static char *dump_rows(const char *path, int *rows)
{
    static const char q[] =
        "SELECT substrate, material_version, solver_version, mesh, velocity_m_s, density_kg_m3, diameter_nm, eta, "
        "rebound_velocity_m_s, end_reason, max_penetration_m, crater_radius_m, eroded_volume_m3, contact_time_s, "
        "energy_drift_frac, artificial_over_internal, steps, energy_json FROM results ORDER BY 1, 2, 3, 4, 5, 6, 7";
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    *rows = 0;
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) != SQLITE_OK ||
        sqlite3_prepare_v2(db, q, -1, &st, NULL) != SQLITE_OK) {
        sqlite3_close(db);
        return NULL;
    }
    size_t cap = 1 << 16, len = 0;
    char *out = calloc(1, cap);
    while (out && sqlite3_step(st) == SQLITE_ROW) {
        for (int c = 0; c < sqlite3_column_count(st); c++) {
            char cell[2048];
            int type = sqlite3_column_type(st, c);
            if (type == SQLITE_FLOAT)
                snprintf(cell, sizeof cell, "%a|", sqlite3_column_double(st, c));
            else if (type == SQLITE_INTEGER)
                snprintf(cell, sizeof cell, "%lld|", (long long)sqlite3_column_int64(st, c));
            else
                snprintf(cell, sizeof cell, "%s|", (const char *)sqlite3_column_text(st, c));
            size_t n = strlen(cell);
            if (len + n + 2 > cap) break;
            memcpy(out + len, cell, n);
            len += n;
        }
        out[len++] = '\n';
        (*rows)++;
    }
    sqlite3_finalize(st);
    sqlite3_close(db);
    return out;
}

static int run(const char *cmd, char **out)
{
    int rc = pd_run_capture(cmd, out);
    if (!*out) *out = strdup("");
    return rc;
}

static void shards_equal_one_run(pd_test_ctx *t, const char *dir)
{
    char bin[4096], cmd[8192], path[600];
    char *out = NULL;
    pd_test_bin("polydep", bin, sizeof bin);

    /* One run over the whole grid on 3 worker threads, progress on stderr. */
    snprintf(cmd, sizeof cmd, "'%s' map --substrate pa6 --grid '%s' --mesh coarse --threads 3 --out '%s/one.db'", bin,
             GRID, dir);
    long long t0 = pd_now_ms();
    int rc = run(cmd, &out);
    double one_s = 1e-3 * (double)(pd_now_ms() - t0);
    PD_EXPECT(rc == 0, "map (one run) exit %d: %s", rc, out);
    PD_EXPECT(strstr(out, "map: 4/4 points (100.0%)") && strstr(out, "4 points, 4 solved") &&
                  strstr(out, "(3 threads)"),
              "no progress or summary on stderr: %s", out);
    free(out);

    /* Three shards of 2, 1 and 1 points. */
    static const int sizes[3] = {2, 1, 1};
    t0 = pd_now_ms();
    for (int i = 0; i < 3; i++) {
        snprintf(cmd, sizeof cmd,
                 "'%s' map --substrate pa6 --grid '%s' --mesh coarse --shard %d/3 --threads 1 --out '%s/shard-%d.db'",
                 bin, GRID, i, dir, i);
        rc = run(cmd, &out);
        char want[64];
        snprintf(want, sizeof want, "shard %d/3: %d points, %d solved", i, sizes[i], sizes[i]);
        PD_EXPECT(rc == 0 && strstr(out, want), "shard %d: exit %d, wanted '%s': %s", i, rc, want, out);
        free(out);
    }
    pd_test_note(t, "4 coarse points: one run %.2f s, 3 shards in turn %.2f s", one_s,
                 1e-3 * (double)(pd_now_ms() - t0));

    /* A shard run again resumes: nothing left to solve. */
    snprintf(cmd, sizeof cmd,
             "'%s' map --substrate pa6 --grid '%s' --mesh coarse --shard 0/3 --out '%s/shard-0.db' --quiet", bin, GRID,
             dir);
    rc = run(cmd, &out);
    PD_EXPECT(rc == 0 && strstr(out, "2 points, 0 solved, 2 already"), "rerun of shard 0: %s", out);
    free(out);

    snprintf(cmd, sizeof cmd, "'%s' merge '%s'/shard-*.db --into '%s/merged.db'", bin, dir, dir);
    rc = run(cmd, &out);
    PD_EXPECT(rc == 0 && strstr(out, "3 shard(s), 4 rows: 4 added"), "merge: exit %d: %s", rc, out);
    free(out);

    int n_one = 0, n_merged = 0;
    snprintf(path, sizeof path, "%s/one.db", dir);
    char *a = dump_rows(path, &n_one);
    snprintf(path, sizeof path, "%s/merged.db", dir);
    char *b = dump_rows(path, &n_merged);
    int same = a && b && strcmp(a, b) == 0;
    if (!same || n_one != 4)
        pd_test_fail(t, __FILE__, __LINE__, "rows differ (%d vs %d):\none run:\n%s\nmerged:\n%s", n_one, n_merged,
                     a ? a : "(unreadable)", b ? b : "(unreadable)");
    free(b);
    if (!same || n_one != 4) {
        free(a);
        return;
    }

    /* Merging again, and merging the one-run file over it, change nothing. */
    snprintf(cmd, sizeof cmd, "'%s' merge '%s'/shard-*.db '%s/one.db' --into '%s/merged.db'", bin, dir, dir, dir);
    rc = run(cmd, &out);
    PD_EXPECT(rc == 0 && strstr(out, "8 rows: 0 added, 8 already present, 0 conflicting"), "second merge: %s", out);
    free(out);
    b = dump_rows(path, &n_merged);
    same = b && strcmp(a, b) == 0;
    free(b);
    free(a);
    PD_EXPECT(same, "the second merge changed rows");

    /* A shard from another solver version or material set version is refused, and nothing of the good
     * shard next to it is written. */
    static const char *const tamper[] = {"UPDATE results SET solver_version = 'pd-impact-0.0'",
                                         "UPDATE results SET material_version = 'not-this-one'"};
    for (int i = 0; i < 2; i++) {
        snprintf(path, sizeof path, "%s/bad-%d.db", dir, i);
        snprintf(cmd, sizeof cmd, "cp '%s/shard-0.db' '%s' && sqlite3 '%s' \"%s\"", dir, path, path, tamper[i]);
        rc = run(cmd, &out);
        PD_EXPECT(rc == 0, "tampering with a shard copy failed: %s", out);
        free(out);
        snprintf(cmd, sizeof cmd, "'%s' merge '%s/shard-1.db' '%s' --into '%s/refused-%d.db'", bin, dir, path, dir, i);
        rc = run(cmd, &out);
        PD_EXPECT(rc == 1 && strstr(out, "nothing merged") &&
                      strstr(out, i == 0 ? "solver model pd-impact-0.0" : "version not-this-one"),
                  "merge of a %s shard: exit %d: %s", i == 0 ? "foreign-solver" : "foreign-material", rc, out);
        free(out);
        snprintf(path, sizeof path, "%s/refused-%d.db", dir, i);
        PD_EXPECT(access(path, F_OK) != 0, "a refused merge created its target %s", path);
    }
}

PD_TEST(api_map, map_shards_merge_to_one_run)
{
    char dir[] = "/tmp/pd-test-XXXXXX", cmd[64];
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    shards_equal_one_run(t, dir);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (!getenv("PD_TEST_KEEP") && system(cmd) != 0) pd_test_note(t, "cleanup of %s failed", dir);
}

/* The rows `polydep map` writes are the daemon's own cache: two points of the paper's map solved by the
 * CLI show up, and only they, in GET /v1/maps/pa6 of a daemon started on that file with the same mesh. */
static void rows_served(pd_test_ctx *t, pd_test_daemon *d)
{
    char bin[4096], cmd[8192];
    char *out = NULL;
    pd_test_bin("polydep", bin, sizeof bin);
    snprintf(cmd, sizeof cmd,
             "'%s' map --substrate pa6 --grid 'v=300;d=10;rho=2.95,10.95' --mesh coarse --quiet --out '%s'", bin,
             d->db_path);
    int rc = run(cmd, &out);
    PD_EXPECT(rc == 0 && strstr(out, "2 points, 2 solved"), "map: exit %d: %s", rc, out);
    free(out);
    static const char *const args[] = {"--mesh", "coarse", "--no-precompute", "--no-finer-precompute", NULL};
    PD_EXPECT(pd_daemon_start(d, 1, args) == 0, "polydepd did not start on the map file");
    pd_http_reply r;
    PD_EXPECT(pd_http(d, "GET", "/v1/maps/pa6?velocity_m_s=300", NULL, 0, NULL, &r) == 0 && r.status == 200,
              "GET /v1/maps/pa6: %ld %s", r.status, r.body);
    /* eta[i_diameter][i_density] over the paper's 9 x 9 grid: row 0 (10 um) has values at densities 0 and 8. */
    const char *eta = strstr(r.body, "\"eta\":[[");
    double first = -1, last = -1;
    int nulls = 0;
    if (eta) {
        const char *p = eta + 8;
        first = strtod(p, NULL);
        for (int i = 0; i < 8 && p; i++) {
            p = strchr(p, ',');
            if (p) p++;
            if (p && i < 7) nulls += strncmp(p, "null", 4) == 0;
        }
        last = p ? strtod(p, NULL) : -1;
    }
    int n_null = 0;
    for (const char *p = r.body; (p = strstr(p, "null")) != NULL; p += 4)
        n_null++;
    pd_test_note(t, "map row 10 um: eta(2.95 g/cm3) = %.4f, eta(10.95 g/cm3) = %.4f", first, last);
    pd_http_reply_free(&r);
    PD_EXPECT(first > 0 && first < 1 && last > 0 && last < 1, "the two solved cells are not in the map");
    PD_EXPECT_INT(nulls, 7, "null cells between them in row 0");
    PD_EXPECT_INT(n_null, 81 - 2 + 1, "null cells in the map (79, plus the word in \"layout\")");
}

PD_TEST(api_map, map_rows_are_the_daemons_cache)
{
    pd_test_daemon d;
    memset(&d, 0, sizeof d);
    snprintf(d.dir, sizeof d.dir, "/tmp/pd-test-XXXXXX");
    PD_EXPECT(mkdtemp(d.dir) != NULL, "mkdtemp");
    snprintf(d.db_path, sizeof d.db_path, "%s/polydep.db", d.dir);
    snprintf(d.log_path, sizeof d.log_path, "%s/polydepd.log", d.dir);
    rows_served(t, &d);
    pd_daemon_stop(&d, 0);
    pd_daemon_cleanup(&d);
}
