/* test_crash.c — kill -9 during a map precompute, twice, restarting each time: the database passes
 * PRAGMA integrity_check, every point a job reported done (over HTTP and in its row) is in the cache,
 * and the job resumes and finishes (docs/security.md). */
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"
#include "svc.h"

#define GRID "{\"substrate\":\"pa6\",\"velocities_m_s\":[250,350],\"densities_g_cm3\":[4,6,8],\"diameters_um\":[15,25]}"

typedef struct db_state {
    char integrity[64];
    long job_done, results;
    char job_state[16];
} db_state;

static int read_db(const char *path, const char *job_id, db_state *s)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    memset(s, 0, sizeof *s);
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE, NULL) != SQLITE_OK) return -1;
    sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, NULL);
    if (sqlite3_step(st) == SQLITE_ROW) snprintf(s->integrity, sizeof s->integrity, "%s", sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    sqlite3_prepare_v2(db, "SELECT done, state FROM jobs WHERE id = ?1", -1, &st, NULL);
    sqlite3_bind_text(st, 1, job_id, -1, SQLITE_STATIC);
    if (sqlite3_step(st) == SQLITE_ROW) {
        s->job_done = sqlite3_column_int64(st, 0);
        snprintf(s->job_state, sizeof s->job_state, "%s", sqlite3_column_text(st, 1));
    }
    sqlite3_finalize(st);
    sqlite3_prepare_v2(db,
                       "SELECT COUNT(*) FROM results WHERE substrate = 'pa6' AND mesh = 'coarse' "
                       "AND velocity_m_s IN (250, 350) AND density_kg_m3 IN (4000, 6000, 8000) "
                       "AND diameter_nm IN (15000, 25000)",
                       -1, &st, NULL);
    if (sqlite3_step(st) == SQLITE_ROW) s->results = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(db);
    return 0;
}

/* Poll the job over HTTP until it reports at least min_done points. The last reported done count. */
static long wait_done(const pd_test_daemon *d, const char *loc, long min_done, double timeout_s)
{
    long done = -1;
    for (double w = 0; w < timeout_s; w += 0.05) {
        pd_http_reply r;
        cJSON *j = NULL;
        if (svc_get(d, loc, &r, &j) == 200) done = (long)svc_num(j, "done");
        cJSON_Delete(j);
        pd_http_reply_free(&r);
        if (done >= min_done) break;
        svc_sleep_ms(50);
    }
    return done;
}

PD_TEST(api_crash, kill9_during_map_precompute_then_resume)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    const char *extra[] = {"--workers", "2", NULL};
    PD_EXPECT(svc_start(&d, 0, extra) == 0, "daemon did not start");
    long st = svc_post(&d, "/v1/maps", GRID, 1, &r, &j);
    PD_EXPECT_INT(st, 202, "map job accepted");
    char loc[256], id[64];
    snprintf(loc, sizeof loc, "%s", r.location);
    snprintf(id, sizeof id, "%s", svc_str(j, "job_id"));
    cJSON_Delete(j), pd_http_reply_free(&r);

    long kill_at[2] = {2, 6};
    for (int round = 0; round < 2; round++) {
        long reported = wait_done(&d, loc, kill_at[round], 60 * svc_slow());
        PD_EXPECT(reported >= kill_at[round], "round %d: job reported %ld done, wanted %ld", round, reported,
                  kill_at[round]);
        PD_EXPECT(pd_daemon_stop(&d, 1) == 128 + 9, "round %d: SIGKILL", round);
        db_state s;
        PD_EXPECT(read_db(d.db_path, id, &s) == 0, "open the database after the kill");
        PD_EXPECT(!strcmp(s.integrity, "ok"), "round %d: integrity_check says '%s'", round, s.integrity);
        PD_EXPECT(s.results >= reported, "round %d: %ld results stored, %ld reported done over HTTP", round, s.results,
                  reported);
        PD_EXPECT(s.results >= s.job_done, "round %d: %ld results stored, job row says %ld done", round, s.results,
                  s.job_done);
        PD_EXPECT(strcmp(s.job_state, "done") != 0 || s.results == 12, "round %d: job row done early", round);
        pd_test_note(t, "kill %d: reported done %ld, row done %ld, stored %ld of 12, integrity %s", round + 1, reported,
                     s.job_done, s.results, s.integrity);
        if (!strcmp(s.job_state, "done")) break; /* finished before the kill: nothing to resume */
        PD_EXPECT(svc_start(&d, 1, extra) == 0, "round %d: restart failed", round);
    }
    if (pd_daemon_alive(&d)) {
        j = svc_poll_job(&d, loc, 90 * svc_slow());
        PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && svc_num(j, "done") == 12, "resumed job: %s",
                  j ? cJSON_PrintUnformatted(j) : "none");
        cJSON_Delete(j);
        st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=350", &r, &j);
        PD_EXPECT_INT(st, 200, "map after the resume");
        PD_EXPECT_NEAR(svc_num(j, "missing"), 0, 0, "missing cells at 350 m/s");
        PD_EXPECT_NEAR(svc_num(j, "points"), 6, 0, "cells at 350 m/s");
        cJSON_Delete(j), pd_http_reply_free(&r);
        PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    }
    db_state s;
    PD_EXPECT(read_db(d.db_path, id, &s) == 0, "open the database at the end");
    PD_EXPECT(!strcmp(s.integrity, "ok") && s.results == 12 && s.job_done == 12 && !strcmp(s.job_state, "done"),
              "final: integrity %s, %ld results, row done %ld state %s", s.integrity, s.results, s.job_done,
              s.job_state);
    FILE *f = fopen(d.log_path, "r");
    char line[1024];
    int resumed = 0;
    while (f && fgets(line, sizeof line, f))
        resumed += strstr(line, "msg=job_resumed") != NULL;
    if (f) fclose(f);
    PD_EXPECT(resumed >= 1, "the log shows the job resumed");
    pd_daemon_cleanup(&d);
}

typedef struct {
    const pd_test_daemon *d;
    long status;
    char location[256], retry_after[32];
} waiting_client;

static void *wait_for_solve(void *p)
{
    waiting_client *c = p;
    pd_http_reply r;
    c->status = svc_post(c->d, "/v1/predict",
                         "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Ni\"},\"diameter_um\":48,"
                         "\"velocity_m_s\":390,\"wait_s\":60}",
                         0, &r, NULL);
    snprintf(c->location, sizeof c->location, "%s", r.location);
    snprintf(c->retry_after, sizeof c->retry_after, "%s", r.retry_after);
    pd_http_reply_free(&r);
    return NULL;
}

/* SIGTERM while a request waits on a running solve: the request gets 503 + Retry-After + the job's
 * Location, the daemon exits 0, and after the restart the accepted job resumes and finishes. */
PD_TEST(api_crash, sigterm_answers_waiters_and_the_job_resumes)
{
    pd_test_daemon d;
    const char *extra[] = {"--workers", "1", NULL};
    PD_EXPECT(svc_start(&d, 0, extra) == 0, "daemon did not start");
    waiting_client c = {&d, 0, "", ""};
    pthread_t th;
    pthread_create(&th, NULL, wait_for_solve, &c);
    for (int i = 0; i < 200 && svc_metric(&d, "polydep_solves_running") < 1; i++)
        svc_sleep_ms(10);
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_running"), 1, 0, "the solve is running");
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "exit status after SIGTERM with a waiting request");
    pthread_join(th, NULL);
    PD_EXPECT_INT(c.status, 503, "the waiting request's answer");
    PD_EXPECT(atoi(c.retry_after) >= 1 && !strncmp(c.location, "/v1/jobs/", 9),
              "503 headers: Retry-After '%s', "
              "Location '%s'",
              c.retry_after, c.location);
    PD_EXPECT(svc_start(&d, 1, extra) == 0, "restart failed");
    cJSON *j = svc_poll_job(&d, c.location, 60 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && cJSON_GetObjectItemCaseSensitive(j, "result"),
              "the job after the restart: %s", j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

/* A batch whose exact and auto item ask one uncached point holds that key twice in its query job (total 2):
 * the job must count both entries and finish, when it is first run and when a new daemon takes the row
 * over from a dead owner whose lease has run out (the row running at 0 of 2, the point's result gone);
 * and a row its live owner forgot is requeued, not renewed forever. */
#define TWICE_POINT                                                                                                    \
    "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":5.3},\"diameter_um\":21,\"velocity_m_s\":310"
#define TWICE_BATCH "{\"queries\":[" TWICE_POINT ",\"mode\":\"exact\"}," TWICE_POINT ",\"mode\":\"auto\"}]}"

static int sql(const char *path, const char *text)
{
    sqlite3 *db = NULL;
    int rc = sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE, NULL);
    if (rc == SQLITE_OK) sqlite3_busy_timeout(db, 5000), rc = sqlite3_exec(db, text, NULL, NULL, NULL);
    sqlite3_close(db);
    return rc;
}

PD_TEST(api_crash, query_job_with_a_key_twice_finishes_and_resumes_after_a_dead_owner)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    const char *extra[] = {"--workers", "1", "--lease-s", "2", NULL};
    PD_EXPECT(svc_start(&d, 0, extra) == 0, "daemon did not start");
    PD_EXPECT_INT(svc_post(&d, "/v1/predict/batch", TWICE_BATCH, 0, &r, &j), 200, "the batch");
    const cJSON *job = cJSON_GetObjectItemCaseSensitive(j, "job");
    char loc[128], id[64];
    snprintf(loc, sizeof loc, "%s", svc_str(job, "location"));
    snprintf(id, sizeof id, "%s", svc_str(job, "job_id"));
    PD_EXPECT_NEAR(svc_num(job, "points"), 2, 0, "points of the batch's job (the key twice)");
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(&d, loc, 60 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && svc_num(j, "done") == 2 && svc_num(j, "total") == 2,
              "the job as first run: %s", j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);
    PD_EXPECT_INT(pd_daemon_stop(&d, 1), 128 + 9, "SIGKILL");

    /* the row as an instance elsewhere left it, killed mid-solve: running, lease run out, result not stored */
    char text[1024];
    snprintf(text, sizeof text,
             "UPDATE jobs SET state = 'running', done = 0, failed = 0, owner = 'elsewhere:1:00000000', "
             "lease_until = 0 WHERE id = '%s'; DELETE FROM results WHERE velocity_m_s = 310 AND "
             "density_kg_m3 = 5300 AND diameter_nm = 21000; DELETE FROM claims;",
             id);
    PD_EXPECT_INT(sql(d.db_path, text), SQLITE_OK, "rewind the job row");
    PD_EXPECT(svc_start(&d, 1, extra) == 0, "restart failed");
    j = svc_poll_job(&d, loc, 60 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && svc_num(j, "done") == 2 && svc_num(j, "total") == 2,
              "the job taken over from the dead owner: %s", j ? cJSON_PrintUnformatted(j) : "none");
    const cJSON *res = cJSON_GetObjectItemCaseSensitive(j, "result");
    PD_EXPECT(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(res, "results")) == 2,
              "the batch job lists its two items: %s", j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);

    /* A row its live owner has forgotten (running, no live job, not written for a lease) is requeued by
     * the owner's lease thread, not renewed forever: every point is cached, so it is done at once. */
    snprintf(text, sizeof text,
             "UPDATE jobs SET state = 'running', done = 0, updated_at = '2000-01-01T00:00:00.000Z' WHERE id = '%s'",
             id);
    PD_EXPECT_INT(sql(d.db_path, text), SQLITE_OK, "rewind the job row under its live owner");
    j = svc_poll_job(&d, loc, 10 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && svc_num(j, "done") == 2,
              "the forgotten row after a few lease periods: %s", j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    d.pid = 0;
    svc_finish(t, &d);
}
