/* test_jobs.c — the jobs table (core/jobs.h): migration 009 gives the points of one interactive query a job
 * kind of its own ('query'), moving the powder, batch and critical-velocity rows that earlier schemas stored
 * as 'map' at interactive priority; map grids and point jobs stay what they were. A cancel reports
 * whether it changed the row. */
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "cache.h"
#include "db.h"
#include "embedded.h"
#include "harness.h"
#include "jobs.h"

/* The database at path as migrations 001..last left it (what a daemon of that schema wrote). */
static int schema_up_to(const char *path, int last)
{
    sqlite3 *db = NULL;
    if (sqlite3_open(path, &db) != SQLITE_OK) return -1;
    int rc = 0;
    for (int v = 1; rc == 0 && v <= last; v++) {
        const pd_embedded_file *mig = NULL;
        for (const pd_embedded_file *f = pd_embedded_files; f->path; f++) {
            char want[32];
            snprintf(want, sizeof want, "schema/migrations/%03d_", v);
            if (strncmp(f->path, want, strlen(want)) == 0) mig = f;
        }
        if (!mig || sqlite3_exec(db, (const char *)mig->data, NULL, NULL, NULL) != SQLITE_OK) rc = -1;
    }
    char pragma[48];
    snprintf(pragma, sizeof pragma, "PRAGMA user_version=%d", last);
    if (rc == 0 && sqlite3_exec(db, pragma, NULL, NULL, NULL) != SQLITE_OK) rc = -1;
    sqlite3_close(db);
    return rc;
}

static int exec_sql(const char *path, const char *sql)
{
    sqlite3 *db = NULL;
    int rc = sqlite3_open(path, &db) == SQLITE_OK && sqlite3_exec(db, sql, NULL, NULL, NULL) == SQLITE_OK ? 0 : -1;
    sqlite3_close(db);
    return rc;
}

/* Column what (SQL over the row) of job id as stored, in buf ("" when there is no such row, "NULL" for NULL). */
static const char *stored(const char *path, const char *what, const char *id, char *buf, size_t n)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    char sql[128];
    snprintf(sql, sizeof sql, "SELECT %s FROM jobs WHERE id = ?1", what);
    buf[0] = '\0';
    if (sqlite3_open(path, &db) == SQLITE_OK && sqlite3_prepare_v2(db, sql, -1, &st, NULL) == SQLITE_OK) {
        sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
        if (sqlite3_step(st) == SQLITE_ROW) {
            const char *t = (const char *)sqlite3_column_text(st, 0);
            snprintf(buf, n, "%s", t ? t : "NULL");
        }
    }
    sqlite3_finalize(st);
    sqlite3_close(db);
    return buf;
}

#define KEY_IDS                                                                                                        \
    "\"key\":{\"substrate\":\"pa6\",\"material_version\":\"1\",\"solver_version\":\"s1\",\"mesh\":\"coarse\"}"

PD_TEST(jobs, migration_009_moves_interactive_point_groups_to_kind_query)
{
    char dir[] = "/tmp/pd-jobs-XXXXXX", path[64];
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    snprintf(path, sizeof path, "%s/j.db", dir);
    PD_EXPECT(schema_up_to(path, 7) == 0, "the schema of migrations 001-007 could not be made");
    /* Rows as a daemon of schema 7 stored them: the three interactive groups as 'map' at priority 0. */
    PD_EXPECT(exec_sql(path, "INSERT INTO jobs(id, kind, priority, state, spec, total, done, grid) VALUES "
                             "('powder', 'map', 0, 'done', '{\"kind\":\"powder\"," KEY_IDS
                             ",\"points\":[[300,8960,30000]],\"query\":{}}', 1, 1, NULL), "
                             "('batch', 'map', 0, 'queued', '{\"kind\":\"batch\"," KEY_IDS
                             ",\"points\":[[300,8960,30000],[310,8960,30000]],\"items\":[]}', 2, 0, NULL), "
                             "('critvel', 'map', 0, 'running', '{\"kind\":\"critical-velocity\"," KEY_IDS
                             ",\"points\":[[200,8960,30000]]}', 1, 0, NULL), "
                             "('grid', 'map', 1, 'done', '{" KEY_IDS
                             ",\"velocities_m_s\":[300],\"densities_kg_m3\":[8960],\"diameters_nm\":[30000]}', 1, 1, "
                             "json_array('pa6', '1', 's1', 'coarse', NULL)), "
                             "('point', 'point', 0, 'queued', '{\"key\":{}}', 1, 0, NULL)") == 0,
              "insert the schema-7 rows");
    PD_EXPECT(exec_sql(path, "UPDATE jobs SET created_at = '2020-01-01T00:00:00.000Z' WHERE id = 'powder'") == 0,
              "date the powder row");

    pd_cache *c = NULL;
    pd_error err = {{0}};
    PD_EXPECT(pd_cache_open(path, &c, &err) == PD_OK, "open (migrates to %d): %s", pd_db_schema_version(), err.msg);
    char kind[64];
    PD_EXPECT(!strcmp(stored(path, "kind", "powder", kind, sizeof kind), "query"), "powder row: kind '%s'", kind);
    PD_EXPECT(!strcmp(stored(path, "kind", "batch", kind, sizeof kind), "query"), "batch row: kind '%s'", kind);
    PD_EXPECT(!strcmp(stored(path, "kind", "critvel", kind, sizeof kind), "query"), "critvel row: kind '%s'", kind);
    PD_EXPECT(!strcmp(stored(path, "kind", "grid", kind, sizeof kind), "map"), "grid row: kind '%s'", kind);
    PD_EXPECT(!strcmp(stored(path, "kind", "point", kind, sizeof kind), "point"), "point row: kind '%s'", kind);

    pd_job_row row;
    int found = 0;
    PD_EXPECT(pd_job_get(c, "batch", &row, &found, &err) == PD_OK && found, "get batch: %s", err.msg);
    int kind_ok = row.kind == PD_JOB_QUERY && row.priority == 0 && row.total == 2 && strstr(row.spec, "\"items\"");
    pd_job_row_free(&row);
    PD_EXPECT(kind_ok, "the batch row keeps its priority, total and spec and reads as PD_JOB_QUERY");
    /* The spec still names the query's points (a restart resumes the job from them). */
    pd_cache_key *keys = NULL;
    size_t nk = 0;
    PD_EXPECT(pd_job_get(c, "batch", &row, &found, &err) == PD_OK && found, "get batch again");
    pd_status krc = pd_job_spec_keys(row.spec, &keys, &nk, &err);
    pd_job_row_free(&row);
    PD_EXPECT(krc == PD_OK && nk == 2 && keys[1].velocity_m_s == 310, "the batch's keys: %zu (%s)", nk, err.msg);
    free(keys);

    /* The grid index came through: the map grid is still found, and it is the only one. */
    pd_cache_key like;
    PD_EXPECT(pd_cache_key_make("pa6", "1", "s1", "coarse", 8960, 30e-6, 300, &like, &err) == PD_OK, "key");
    pd_map_axes *grids = NULL;
    size_t ng = 0;
    PD_EXPECT(pd_job_map_grids(c, &like, &grids, &ng, &err) == PD_OK && ng == 1, "map grids after 009: %zu", ng);
    free(grids);

    /* Unfinished jobs by kind, as /metrics shows them: the batch queued, the critical-velocity search running
     * (both queries), the point queued, no map. */
    long q[PD_JOB_KINDS], r[PD_JOB_KINDS];
    PD_EXPECT(pd_job_counts(c, q, r, &err) == PD_OK, "counts: %s", err.msg);
    PD_EXPECT(q[PD_JOB_QUERY] == 1 && r[PD_JOB_QUERY] == 1 && q[PD_JOB_POINT] == 1 && q[PD_JOB_MAP] == 0 &&
                  r[PD_JOB_MAP] == 0,
              "counts: query %ld/%ld, point %ld, map %ld/%ld", q[PD_JOB_QUERY], r[PD_JOB_QUERY], q[PD_JOB_POINT],
              q[PD_JOB_MAP], r[PD_JOB_MAP]);

    /* A new query job is stored as 'query' with no grid, so retention may delete it once final. */
    pd_job_row nr;
    memset(&nr, 0, sizeof nr);
    snprintf(nr.id, sizeof nr.id, "fresh");
    nr.kind = PD_JOB_QUERY;
    nr.state = PD_JOB_DONE;
    nr.spec = "{\"kind\":\"powder\"," KEY_IDS ",\"velocities_m_s\":[300],\"points\":[[300,8960,30000]]}";
    nr.total = nr.done = 1;
    PD_EXPECT(pd_job_insert(c, &nr, &err) == PD_OK, "insert a query job: %s", err.msg);
    PD_EXPECT(!strcmp(stored(path, "kind", "fresh", kind, sizeof kind), "query"), "fresh row: kind '%s'", kind);
    PD_EXPECT(!strcmp(stored(path, "grid", "fresh", kind, sizeof kind), "NULL"), "fresh row: grid '%s'", kind);
    long deleted = 0;
    PD_EXPECT(pd_job_sweep(c, 1e9, 1, &deleted, &err) == PD_OK, "sweep: %s", err.msg);
    /* kept: the newest final job with no grid; the map grid is never swept */
    PD_EXPECT_INT(deleted, 1, "final query jobs swept beyond the newest one (the powder row)");
    PD_EXPECT(!strcmp(stored(path, "kind", "grid", kind, sizeof kind), "map"), "the grid survives the sweep");

    pd_cache_close(c);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    PD_EXPECT(system(cmd) == 0, "cleanup");
}

/* A cancel changes only an unfinished row and says so: DELETE /v1/jobs/{id} answers 409 when the row turned
 * final between reading it and canceling it (server/api.c), instead of 200 for a finished job. */
PD_TEST(jobs, cancel_changes_only_an_unfinished_row_and_says_so)
{
    char dir[] = "/tmp/pd-jobs-XXXXXX", path[64];
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    snprintf(path, sizeof path, "%s/j.db", dir);
    pd_cache *c = NULL;
    pd_error err = {{0}};
    PD_EXPECT(pd_cache_open(path, &c, &err) == PD_OK, "open: %s", err.msg);
    const char *ids[2] = {"running", "finished"};
    for (int i = 0; i < 2; i++) {
        pd_job_row r;
        memset(&r, 0, sizeof r);
        snprintf(r.id, sizeof r.id, "%s", ids[i]);
        r.kind = PD_JOB_QUERY;
        r.state = i ? PD_JOB_DONE : PD_JOB_RUNNING;
        r.spec = "{\"kind\":\"batch\"," KEY_IDS ",\"points\":[[300,8960,30000]],\"items\":[]}";
        r.total = 1;
        r.done = i;
        PD_EXPECT(pd_job_insert(c, &r, &err) == PD_OK, "insert %s: %s", ids[i], err.msg);
    }
    int changed = -1;
    char state[32];
    PD_EXPECT(pd_job_cancel(c, "running", &changed, &err) == PD_OK, "cancel the running row: %s", err.msg);
    PD_EXPECT_INT(changed, 1, "the running row was changed");
    PD_EXPECT(!strcmp(stored(path, "state", "running", state, sizeof state), "canceled"), "running row: %s", state);
    PD_EXPECT(pd_job_cancel(c, "finished", &changed, &err) == PD_OK, "cancel the done row: %s", err.msg);
    PD_EXPECT_INT(changed, 0, "the done row was left alone");
    PD_EXPECT(!strcmp(stored(path, "state", "finished", state, sizeof state), "done"), "done row: %s", state);
    PD_EXPECT(pd_job_cancel(c, "running", &changed, &err) == PD_OK && changed == 0, "a second cancel changes nothing");
    pd_cache_close(c);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    PD_EXPECT(system(cmd) == 0, "cleanup");
}
