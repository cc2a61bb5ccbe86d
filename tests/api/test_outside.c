/* test_outside.c — another writer and other requesters (issue 15). D1: an outside connection holding the
 * write lock (as a second daemon or `polydep merge --into` does) must not freeze the daemon: /healthz and
 * cached answers stay fast, misses answer 503 + Retry-After after a short bounded wait and queue nothing.
 * D2: a full disk: no 202 for a job that is not stored. D4, D10, D11: every requester has its own job, a
 * DELETE cancels only that interest, a solve stops only when nobody needs it, and a canceled job's id is
 * never handed to anyone else. */
#include <errno.h>
#include <fcntl.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>
#include "harness.h"
#include "rawsock.h"
#include "svc.h"

#define CU "\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"}"
#define PD_TEST_ID 33 /* a job id and its NUL */

/* Open a connection and send one JSON POST without reading the answer; the socket, or -1. */
static int post_async(int port, const char *path, const char *body)
{
    char head[256];
    int fd = raw_connect_from("127.0.0.1", port);
    if (fd < 0) return -1;
    int n = snprintf(head, sizeof head,
                     "POST %s HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: %zu\r\n"
                     "Connection: close\r\n\r\n",
                     path, strlen(body));
    if (raw_send_all(fd, head, (size_t)n) || raw_send_all(fd, body, strlen(body))) {
        close(fd);
        return -1;
    }
    return fd;
}

/* Read the answer of post_async (closes fd): the status, the whole reply in buf. */
static int read_answer(int fd, double timeout_s, char *buf, size_t cap)
{
    int st = -1;
    raw_read_to_close(fd, timeout_s, buf, cap);
    close(fd);
    if (sscanf(buf, "HTTP/1.%*d %d", &st) != 1) st = -1;
    return st;
}

static double timed_get(const pd_test_daemon *d, const char *path, long *status)
{
    pd_http_reply r;
    double t0 = raw_now_s();
    *status = svc_get(d, path, &r, NULL);
    pd_http_reply_free(&r);
    return raw_now_s() - t0;
}

static void locked(pd_test_ctx *t, pd_test_daemon *d, sqlite3 **outside)
{
    const char *extra[] = {"--workers", "1", NULL};
    char buf[8192];
    pd_http_reply r;
    PD_EXPECT(svc_start(d, 0, extra) == 0, "polydepd did not start (log in %s)", d->log_path);
    static const char cached[] = "{" CU ",\"diameter_um\":20,\"velocity_m_s\":300,\"wait_s\":60}";
    PD_EXPECT_INT(svc_post(d, "/v1/predict", cached, 0, &r, NULL), 200, "a point solved before the lock");
    pd_http_reply_free(&r);
    /* another process takes the write lock and keeps it */
    PD_EXPECT(sqlite3_open(d->db_path, outside) == SQLITE_OK, "open %s from outside", d->db_path);
    PD_EXPECT(sqlite3_exec(*outside, "BEGIN IMMEDIATE", NULL, NULL, NULL) == SQLITE_OK, "outside BEGIN IMMEDIATE: %s",
              sqlite3_errmsg(*outside));
    double t0 = raw_now_s();
    char batch[2048] = "{\"queries\":[";
    for (int i = 0; i < 6; i++) {
        size_t n = strlen(batch);
        snprintf(batch + n, sizeof batch - n, "%s{" CU ",\"diameter_um\":%d,\"velocity_m_s\":310,\"wait_s\":0}",
                 i ? "," : "", 21 + i);
    }
    strcat(batch, "]}");
    int fb = post_async(d->port, "/v1/predict/batch", batch);
    int fs = post_async(d->port, "/v1/predict", "{" CU ",\"diameter_um\":31,\"velocity_m_s\":320,\"wait_s\":0}");
    PD_EXPECT(fb >= 0 && fs >= 0, "connect");
    long st = 0;
    double worst = 0;
    for (int i = 0; i < 5; i++) { /* health and cached answers never wait on the writer */
        double s = timed_get(d, "/healthz", &st);
        PD_EXPECT_INT(st, 200, "/healthz under an outside write lock");
        if (s > worst) worst = s;
        double t1 = raw_now_s();
        PD_EXPECT_INT(svc_post(d, "/v1/predict", cached, 0, &r, NULL), 200, "cached predict under the lock");
        pd_http_reply_free(&r);
        if (raw_now_s() - t1 > worst) worst = raw_now_s() - t1;
    }
    PD_EXPECT(worst < 0.5 * svc_slow(), "/healthz or a cached predict took %.3f s under the outside lock", worst);
    int ss = read_answer(fs, 5, buf, sizeof buf);
    PD_EXPECT(ss == 503 && strstr(buf, "Retry-After:"), "a miss under the lock: %d %.300s", ss, buf);
    int sb = read_answer(fb, 5, buf, sizeof buf);
    PD_EXPECT(sb == 200 && strstr(buf, "\"status\":503") && !strstr(buf, "\"status\":202"),
              "a 6-miss batch under the lock: %d %.400s", sb, buf);
    double took = raw_now_s() - t0;
    PD_EXPECT(took < 2.0 * svc_slow(), "the misses were answered after %.2f s", took);
    pd_test_note(t, "under an outside write lock: /healthz and cached predicts within %.1f ms, misses 503 in %.2f s",
                 1e3 * worst, took);
    sqlite3_exec(*outside, "ROLLBACK", NULL, NULL, NULL);
    sqlite3_close(*outside);
    *outside = NULL;
    /* the lock gone, the same miss is stored and acknowledged */
    PD_EXPECT_INT(
        svc_post(d, "/v1/predict", "{" CU ",\"diameter_um\":31,\"velocity_m_s\":320,\"wait_s\":0}", 0, &r, NULL), 202,
        "the miss after the lock");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(d, loc, &r, NULL), 200, "GET of the acknowledged job");
    pd_http_reply_free(&r);
}

PD_TEST(api_outside, held_write_lock_does_not_freeze_health_or_cached_answers)
{
    pd_test_daemon d;
    sqlite3 *outside = NULL;
    memset(&d, 0, sizeof d);
    locked(t, &d, &outside);
    if (outside) {
        sqlite3_exec(outside, "ROLLBACK", NULL, NULL, NULL);
        sqlite3_close(outside);
    }
    svc_finish(t, &d);
}

/* Every 202 of misses posted now must name a stored job; the counts of 202 and of 503/507. */
static void post_misses(pd_test_ctx *t, pd_test_daemon *d, int from, int n, int *acked, int *refused)
{
    for (int i = from; i < from + n; i++) {
        char body[256], loc[256];
        pd_http_reply r;
        snprintf(body, sizeof body, "{" CU ",\"diameter_um\":%d,\"velocity_m_s\":%d,\"wait_s\":0}", 11 + i % 40,
                 250 + i / 40);
        long st = svc_post(d, "/v1/predict", body, 0, &r, NULL);
        snprintf(loc, sizeof loc, "%s", r.location);
        pd_http_reply_free(&r);
        PD_EXPECT(st == 202 || st == 503 || st == 507 || st == 429, "miss %d on a full disk: %ld", i, st);
        if (st != 202) {
            (*refused)++;
            continue;
        }
        (*acked)++;
        long g = svc_get(d, loc, &r, NULL);
        pd_http_reply_free(&r);
        PD_EXPECT(g == 200, "miss %d was answered 202 but GET %s is %ld: acknowledged, not stored", i, loc, g);
    }
}

static void full_disk(pd_test_ctx *t, pd_test_daemon *d, const char *mnt)
{
    const char *extra[] = {"--probe-interval-s", "0.5", "--job-rate", "0", NULL};
    char fill[700];
    PD_EXPECT(svc_start(d, 1, extra) == 0, "polydepd did not start on the tmpfs (log in %s)", d->log_path);
    snprintf(fill, sizeof fill, "%s/fill", mnt);
    int fd = open(fill, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    PD_EXPECT(fd >= 0, "cannot create %s", fill);
    char block[4096];
    memset(block, 'f', sizeof block);
    while (write(fd, block, sizeof block) > 0) {
    }
    close(fd);
    int acked = 0, refused = 0;
    post_misses(t, d, 0, 40, &acked, &refused); /* at once, before the probe has looked */
    if (pd_test_failed(t)) return;
    svc_sleep_ms(1200); /* the probe has seen the disk full */
    int acked2 = 0, refused2 = 0;
    post_misses(t, d, 40, 20, &acked2, &refused2);
    if (pd_test_failed(t)) return;
    PD_EXPECT_INT(acked2, 0, "misses acknowledged once the probe saw the disk full");
    pd_test_note(t, "full disk: %d of 40 misses acknowledged (each stored), %d refused; then 0 of 20", acked, refused);
    unlink(fill);
}

PD_TEST(api_outside, full_disk_acknowledges_only_stored_jobs)
{
    pd_test_daemon d;
    char mnt[300], why[128];
    if (svc_small_disk(&d, mnt, sizeof mnt, why, sizeof why)) {
        pd_test_note(t, "skipped: %s", why);
        return;
    }
    full_disk(t, &d, mnt);
    svc_small_disk_release(t, &d, mnt);
}

/* The ids of the queued point jobs, read from outside; *n of at most max. */
static int queued_ids(const char *db_path, char (*ids)[PD_TEST_ID], int max)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    int n = 0;
    if (sqlite3_open_v2(db_path, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK &&
        sqlite3_prepare_v2(db, "SELECT id FROM jobs WHERE kind = 'point' AND state IN ('queued', 'running')", -1, &st,
                           NULL) == SQLITE_OK)
        while (n < max && sqlite3_step(st) == SQLITE_ROW)
            snprintf(ids[n++], PD_TEST_ID, "%s", (const char *)sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    sqlite3_close(db);
    return n;
}

/* D4 + D10: 100 requesters wait for one point; 99 of them cancel their own jobs: each of those 99 is answered
 * 409 at once, the solve goes on for the one left, who gets the result. */
static void interest(pd_test_ctx *t, pd_test_daemon *d)
{
    enum { N = 100 };
    /* the fine mesh: the solve must outlast 99 DELETEs on a loaded machine (a standard ALE solve, about 0.8 s
     * after issue 17, sometimes did not) */
    const char *extra[] = {"--workers", "1", "--job-rate", "0", "--mesh", "fine", NULL};
    static char ids[N][PD_TEST_ID], buf[8192];
    int fds[N];
    PD_EXPECT(svc_start(d, 0, extra) == 0, "polydepd did not start (log in %s)", d->log_path);
    static const char q[] = "{" CU ",\"diameter_um\":25,\"velocity_m_s\":330,\"wait_s\":60}";
    for (int i = 0; i < N; i++) {
        fds[i] = post_async(d->port, "/v1/predict", q);
        PD_EXPECT(fds[i] >= 0, "connect %d", i);
    }
    int n = 0;
    for (int k = 0; k < 100 && n < N; k++) { /* every requester's own job row */
        n = queued_ids(d->db_path, ids, N);
        if (n < N) svc_sleep_ms(50);
    }
    PD_EXPECT_INT(n, N, "queued point jobs for 100 requesters of one point (one job each)");
    /* the jobs of requesters 0..98: which connection holds which id is not known; cancel all but one id */
    double t0 = raw_now_s();
    for (int i = 0; i < N - 1; i++) {
        pd_http_reply r;
        char path[64];
        snprintf(path, sizeof path, "/v1/jobs/%.32s", ids[i]);
        long st = svc_delete(d, path, 0, &r, NULL);
        pd_http_reply_free(&r);
        PD_EXPECT(st == 200, "DELETE %s: %ld", path, st);
    }
    int canceled = 0, solved = 0, other = 0;
    for (int i = 0; i < N; i++) {
        int st = read_answer(fds[i], 120, buf, sizeof buf);
        if (st == 409)
            canceled++;
        else if (st == 200 && strstr(buf, "\"eta\""))
            solved++;
        else
            other++;
    }
    double took = raw_now_s() - t0;
    PD_EXPECT_INT(other, 0, "answers neither 409 nor the result");
    PD_EXPECT_INT(canceled, N - 1, "requesters answered 409 (their own job canceled)");
    PD_EXPECT_INT(solved, 1, "requesters answered with the result (the one whose job nobody canceled)");
    PD_EXPECT_NEAR(svc_metric(d, "polydep_solves_total"), 1, 0, "solves");
    PD_EXPECT_NEAR(svc_metric(d, "polydep_solves_canceled_total"), 0, 0,
                   "solves canceled (one requester still needed it)");
    pd_test_note(t, "100 waiters on one point, 99 cancels: 99 x 409, 1 x 200 after %.1f s, one solve", took);
}

PD_TEST(api_outside, a_cancel_drops_only_its_requesters_interest)
{
    pd_test_daemon d;
    memset(&d, 0, sizeof d);
    interest(t, &d);
    svc_finish(t, &d);
}

/* D11: a map needs a point; a requester of that point cancels its job; the next requester gets a new job,
 * which is not canceled, and the map still gets the point. */
static void map_shared(pd_test_ctx *t, pd_test_daemon *d)
{
    const char *extra[] = {"--workers", "1", "--job-rate", "0", NULL};
    pd_http_reply r;
    cJSON *j = NULL;
    char a[256], b[256], map[256];
    PD_EXPECT(svc_start(d, 0, extra) == 0, "polydepd did not start (log in %s)", d->log_path);
    PD_EXPECT_INT(svc_post(d, "/v1/maps",
                           "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8.96],"
                           "\"diameters_um\":[20,30,40]}",
                           1, &r, NULL),
                  202, "POST /v1/maps");
    snprintf(map, sizeof map, "%s", r.location);
    pd_http_reply_free(&r);
    static const char q[] = "{" CU ",\"diameter_um\":40,\"velocity_m_s\":300,\"wait_s\":0}";
    PD_EXPECT_INT(svc_post(d, "/v1/predict", q, 0, &r, NULL), 202, "a point the map needs");
    snprintf(a, sizeof a, "%s", r.location);
    pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_delete(d, a, 0, &r, NULL), 200, "cancel that requester's job");
    pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_post(d, "/v1/predict", q, 0, &r, NULL), 202, "the same point again");
    snprintf(b, sizeof b, "%s", r.location);
    pd_http_reply_free(&r);
    PD_EXPECT(strcmp(a, b) != 0, "the canceled job %s was handed to the next requester", a);
    PD_EXPECT_INT(svc_get(d, b, &r, &j), 200, "GET the new job");
    PD_EXPECT(strcmp(svc_str(j, "state"), "canceled") != 0, "the new job is canceled: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    cJSON *done = svc_poll_job(d, b, 120 * svc_slow());
    PD_EXPECT(done && !strcmp(svc_str(done, "state"), "done"), "the second requester's job did not finish");
    cJSON_Delete(done);
    done = svc_poll_job(d, map, 120 * svc_slow());
    PD_EXPECT(done && !strcmp(svc_str(done, "state"), "done") && svc_num(done, "done") == 3,
              "the map did not get its three points");
    cJSON_Delete(done);
    PD_EXPECT_NEAR(svc_metric(d, "polydep_solves_total"), 3, 0, "solves (one per map point)");
}

PD_TEST(api_outside, a_canceled_job_id_is_never_handed_to_the_next_requester)
{
    pd_test_daemon d;
    memset(&d, 0, sizeof d);
    map_shared(t, &d);
    svc_finish(t, &d);
}

/* D6: two daemons on one file share work: the same grid asked of both and its points asked of both are
 * solved once in all, and a DELETE sent to one reaches the requester waiting on the other. */
static void two(pd_test_ctx *t, pd_test_daemon *a, pd_test_daemon *b)
{
    /* the standard mesh: the last solve must outlast the cancel's way through B (a coarse solve takes 0.4 s) */
    const char *extra[] = {"--workers", "1", "--lease-s", "3", "--job-rate", "0", "--mesh", "standard", NULL};
    static const char grid[] = "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8.96],"
                               "\"diameters_um\":[14,18,22,26]}";
    char loc_a[256], loc_b[256], buf[8192];
    pd_http_reply r;
    PD_EXPECT(svc_start(a, 0, extra) == 0, "daemon A did not start (log in %s)", a->log_path);
    PD_EXPECT(pd_daemon_scratch(b, 0) == 0, "scratch folder for B");
    snprintf(b->db_path, sizeof b->db_path, "%s", a->db_path);
    PD_EXPECT(svc_start(b, 1, extra) == 0, "daemon B did not start on A's file (log in %s)", b->log_path);
    PD_EXPECT_INT(svc_post(a, "/v1/maps", grid, 1, &r, NULL), 202, "map on A");
    snprintf(loc_a, sizeof loc_a, "%s", r.location);
    pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_post(b, "/v1/maps", grid, 1, &r, NULL), 202, "the same map on B");
    snprintf(loc_b, sizeof loc_b, "%s", r.location);
    pd_http_reply_free(&r);
    for (int d = 14; d <= 26; d += 4) { /* and each point asked of B too */
        char q[256];
        snprintf(q, sizeof q, "{" CU ",\"diameter_um\":%d,\"velocity_m_s\":300,\"wait_s\":0}", d);
        long st = svc_post(b, "/v1/predict", q, 0, &r, NULL);
        pd_http_reply_free(&r);
        PD_EXPECT(st == 202 || st == 200, "point %d um on B: %ld", d, st);
    }
    cJSON *ja = svc_poll_job(b, loc_a, 180 * svc_slow()), *jb = svc_poll_job(a, loc_b, 180 * svc_slow());
    int ok = ja && jb && !strcmp(svc_str(ja, "state"), "done") && !strcmp(svc_str(jb, "state"), "done");
    cJSON_Delete(ja), cJSON_Delete(jb);
    PD_EXPECT(ok, "the two map jobs did not both finish");
    double sa = svc_metric(a, "polydep_solves_total"), sb = svc_metric(b, "polydep_solves_total");
    PD_EXPECT(sa + sb == 4, "solves: %g on A + %g on B for 4 distinct points", sa, sb);
    pd_test_note(t, "one grid and its points asked of two daemons: %g + %g solves", sa, sb);
    /* a requester waits on A; its job is canceled through B. A 50 um particle at 800 m/s runs to the time limit,
     * about 5 x the steps of the standard case, so the solve outlasts the cancel (35 um at 333 m/s on two borrowed
     * cores sometimes finished first) */
    int fd = post_async(a->port, "/v1/predict", "{" CU ",\"diameter_um\":50,\"velocity_m_s\":800,\"wait_s\":30}");
    PD_EXPECT(fd >= 0, "connect to A");
    char ids[4][PD_TEST_ID];
    int n = 0;
    for (int k = 0; k < 100 && n < 1; k++) {
        n = queued_ids(a->db_path, ids, 4);
        if (!n) svc_sleep_ms(50);
    }
    PD_EXPECT_INT(n, 1, "the waiting requester's job");
    char path[64];
    snprintf(path, sizeof path, "/v1/jobs/%.32s", ids[0]);
    double t0 = raw_now_s();
    PD_EXPECT_INT(svc_delete(b, path, 0, &r, NULL), 200, "DELETE through B");
    pd_http_reply_free(&r);
    int st = read_answer(fd, 20, buf, sizeof buf);
    double took = raw_now_s() - t0;
    PD_EXPECT(st == 409, "the requester on A after the cancel through B: %d after %.1f s", st, took);
    PD_EXPECT(took < 3.0 * svc_slow(), "the cancel reached A after %.1f s (lease 3 s: within a renewal)", took);
}

PD_TEST(api_outside, two_daemons_on_one_file_solve_once_and_cancel_reaches_the_owner)
{
    pd_test_daemon a, b;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    two(t, &a, &b);
    svc_finish(t, &b);
    svc_finish(t, &a);
}
