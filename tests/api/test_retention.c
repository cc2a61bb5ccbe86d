/* test_retention.c — the jobs table stays bounded under create-then-cancel (issue 15: D5): a client creates
 * jobs at most at --job-rate (then 429 + Retry-After), final point jobs go after --job-retention-s or beyond
 * --job-retention-max while map grids stay, and GET /v1/maps finds its grid through the jobs_by_grid index
 * however many powder rows there are. */
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"
#include "svc.h"

/* SELECT count(*) ... on the daemon's file from outside; -1 on error. */
static long count_rows(const char *db_path, const char *sql)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    long n = -1;
    if (sqlite3_open_v2(db_path, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK &&
        sqlite3_prepare_v2(db, sql, -1, &st, NULL) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
        n = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(db);
    return n;
}

/* A miss that answers 202 at once (wait_s 0); the job path in loc. Returns the status. */
static long miss(const pd_test_daemon *d, int i, char *loc, size_t n)
{
    char body[300];
    pd_http_reply r;
    snprintf(body, sizeof body,
             "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":%d,\"velocity_m_s\":%d,"
             "\"wait_s\":0}",
             11 + i % 30, 250 + i / 30);
    long st = svc_post(d, "/v1/predict", body, 0, &r, NULL);
    snprintf(loc, n, "%s", r.location);
    if (st == 429 && atoi(r.retry_after) < 1) st = -429; /* a 429 must say when */
    pd_http_reply_free(&r);
    return st;
}

static void rate(pd_test_ctx *t, pd_test_daemon *d)
{
    const char *extra[] = {"--job-rate", "2", "--workers", "1", NULL}; /* bursts of 10 */
    char loc[256];
    pd_http_reply r;
    PD_EXPECT(svc_start(d, 0, extra) == 0, "polydepd did not start (log in %s)", d->log_path);
    int accepted = 0, refused = 0;
    for (int i = 0; i < 40 && !refused; i++) {
        long st = miss(d, i, loc, sizeof loc);
        PD_EXPECT(st == 202 || st == 429, "miss %d: %ld (a 429 without Retry-After is -429)", i, st);
        if (st == 429) {
            refused = 1;
            break;
        }
        accepted++;
        svc_delete(d, loc, 0, &r, NULL); /* create then cancel */
        pd_http_reply_free(&r);
    }
    PD_EXPECT(refused, "40 create-then-cancel rounds at --job-rate 2 were all accepted");
    PD_EXPECT(accepted >= 8 && accepted <= 13, "%d jobs accepted before the 429 (burst 10)", accepted);
    long rows = count_rows(d->db_path, "SELECT count(*) FROM jobs WHERE kind = 'point'");
    PD_EXPECT(rows == accepted, "point job rows %ld, accepted %d", rows, accepted);
}

PD_TEST(api_retention, job_creation_is_rate_limited_per_client)
{
    pd_test_daemon d;
    memset(&d, 0, sizeof d);
    rate(t, &d);
    svc_finish(t, &d);
}

static void retention(pd_test_ctx *t, pd_test_daemon *d, const char *const *extra, long want_left)
{
    char loc[256];
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(d, 0, extra) == 0, "polydepd did not start (log in %s)", d->log_path);
    PD_EXPECT_INT(
        svc_post(d, "/v1/maps",
                 "{\"substrate\":\"pa6\",\"velocities_m_s\":[333],\"densities_g_cm3\":[7.77],\"diameters_um\":[33]}", 1,
                 &r, &j),
        202, "POST /v1/maps");
    char map_loc[256];
    snprintf(map_loc, sizeof map_loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    svc_delete(d, map_loc, 1, &r, NULL); /* a final map grid: kept */
    pd_http_reply_free(&r);
    for (int i = 0; i < 6; i++) {
        PD_EXPECT_INT(miss(d, i, loc, sizeof loc), 202, "miss");
        PD_EXPECT_INT(svc_delete(d, loc, 0, &r, NULL), 200, "cancel");
        pd_http_reply_free(&r);
        svc_sleep_ms(20); /* distinct created_at */
    }
    long left = -1;
    for (int k = 0; k < 60; k++) { /* sweeps run every 10 probe intervals (1 s here) */
        left = count_rows(d->db_path, "SELECT count(*) FROM jobs WHERE kind = 'point'");
        if (left == want_left) break;
        svc_sleep_ms(100);
    }
    PD_EXPECT(left == want_left, "final point jobs left after the sweep: %ld, expected %ld", left, want_left);
    PD_EXPECT(count_rows(d->db_path, "SELECT count(*) FROM jobs WHERE grid IS NOT NULL") == 1,
              "the map grid's job is gone");
}

PD_TEST(api_retention, final_jobs_are_deleted_after_the_retention_age)
{
    pd_test_daemon d;
    const char *extra[] = {"--job-retention-s", "1", "--probe-interval-s", "0.1", NULL};
    memset(&d, 0, sizeof d);
    retention(t, &d, extra, 0);
    svc_finish(t, &d);
}

PD_TEST(api_retention, final_jobs_beyond_the_retention_count_are_deleted)
{
    pd_test_daemon d;
    const char *extra[] = {"--job-retention-max", "3", "--probe-interval-s", "0.1", NULL};
    memset(&d, 0, sizeof d);
    retention(t, &d, extra, 3);
    svc_finish(t, &d);
}

static void grid_index(pd_test_ctx *t, pd_test_daemon *d)
{
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(d, 0, NULL) == 0, "polydepd did not start (log in %s)", d->log_path);
    PD_EXPECT_INT(
        svc_post(d, "/v1/maps",
                 "{\"substrate\":\"pa6\",\"velocities_m_s\":[333],\"densities_g_cm3\":[7.77],\"diameters_um\":[33]}", 1,
                 &r, &j),
        202, "POST /v1/maps");
    cJSON_Delete(j), pd_http_reply_free(&r);
    /* 3000 powder-query jobs (kind 'map', no grid) written from outside, newer than the grid */
    sqlite3 *db = NULL;
    PD_EXPECT(sqlite3_open(d->db_path, &db) == SQLITE_OK, "open %s", d->db_path);
    sqlite3_busy_timeout(db, 5000);
    int rc =
        sqlite3_exec(db,
                     "WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < 3000) "
                     "INSERT INTO jobs(id, kind, priority, state, spec, total) SELECT printf('%032x', i), 'map', 0, "
                     "'done', '{\"kind\":\"powder\",\"key\":{\"substrate\":\"pa6\"},\"points\":[]}', 1 FROM n",
                     NULL, NULL, NULL);
    PD_EXPECT(rc == SQLITE_OK, "insert powder rows: %s", sqlite3_errmsg(db));
    /* the lookup GET /v1/maps makes (core/jobs.c) is answered from the index, not a scan of the rows */
    sqlite3_stmt *st = NULL;
    char plan[1024] = "";
    rc = sqlite3_prepare_v2(db,
                            "EXPLAIN QUERY PLAN SELECT spec FROM jobs WHERE grid = json_array(?1, ?2, ?3, ?4, ?6) AND "
                            "state != 'canceled' ORDER BY created_at DESC, rowid DESC LIMIT 1",
                            -1, &st, NULL);
    while (rc == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW) {
        size_t n = strlen(plan);
        snprintf(plan + n, sizeof plan - n, "%s; ", (const char *)sqlite3_column_text(st, 3));
    }
    sqlite3_finalize(st);
    long grids = 0;
    if (sqlite3_prepare_v2(db, "SELECT count(*) FROM jobs WHERE grid IS NOT NULL", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
        grids = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(db);
    PD_EXPECT(strstr(plan, "USING INDEX jobs_by_grid"), "query plan: %s", plan);
    PD_EXPECT_INT(grids, 1, "rows with a grid (the powder rows have none)");
    PD_EXPECT_INT(svc_get(d, "/v1/maps/pa6?velocity_m_s=333", &r, &j), 200, "GET /v1/maps/pa6?velocity_m_s=333");
    const cJSON *dia = cJSON_GetObjectItemCaseSensitive(j, "diameters_um");
    PD_EXPECT(cJSON_GetArraySize(dia) == 1 && cJSON_GetArrayItem(dia, 0)->valuedouble == 33,
              "the grid of the map job (33 um): %.300s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
}

PD_TEST(api_retention, maps_find_their_grid_by_index_among_thousands_of_powder_jobs)
{
    pd_test_daemon d;
    memset(&d, 0, sizeof d);
    grid_index(t, &d);
    svc_finish(t, &d);
}
