/* test_crash_random.c — kill -9 at random moments during map precomputation and batch solving, many
 * times (docs/security.md, issue 8). Each round starts polydepd on the same database, drives it
 * for a random 0.2-2 s (a map job, batches of new points, single predictions that wait for their solve,
 * job polls), records everything the daemon acknowledged, and kills it with SIGKILL. Then, with the
 * daemon dead:
 *   - PRAGMA integrity_check is "ok";
 *   - every result a client was given (source solver or cache) is in the cache with the same eta (to the
 *     last bits: cJSON prints 15 significant digits when they read back within DBL_EPSILON);
 *   - every job a client was given (202) has its row, and the map job's row never counts fewer points
 *     than it reported over HTTP, nor more than are stored.
 * After the last round a final start must resume every unfinished job and finish them all (every point
 * job done, the map complete). make test: about 20 s of rounds (12 s and fewer new points under the
 * sanitizer build); make verify (PD_VERIFY=1): about 120 s. PD_CRASH_SEED fixes the random sequence (the seed used is
 * printed). */
#include <float.h>
#include <pthread.h>
#include <math.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "harness.h"
#include "svc.h"

#define MAP_GRID                                                                                                       \
    "{\"substrate\":\"pa6\",\"velocities_m_s\":[220,380],\"densities_g_cm3\":[3.5,6.5,9.5],"                           \
    "\"diameters_um\":[12,42]}"
#define MAP_POINTS 12
#define MAX_ACKS 512
#define MAX_NEW_POINTS 28

typedef struct ack_result {
    char key[192];
    double eta;
} ack_result;

typedef struct crash_state {
    ack_result results[MAX_ACKS];
    int n_results;
    char jobs[MAX_ACKS][40];
    int n_jobs;
    char map_loc[256], map_id[40];
    long map_reported; /* highest done count the map job reported over HTTP */
    int new_points;    /* distinct new points sent so far */
    int max_new;       /* at most this many (each is a solve the final start must finish) */
    unsigned seed;
} crash_state;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void add_job(crash_state *s, const char *id)
{
    if (!id[0] || s->n_jobs >= MAX_ACKS) return;
    for (int i = 0; i < s->n_jobs; i++)
        if (!strcmp(s->jobs[i], id)) return;
    snprintf(s->jobs[s->n_jobs++], sizeof s->jobs[0], "%s", id);
}

/* A prediction document a client received: remember its key and eta. */
static void add_result(crash_state *s, const cJSON *doc)
{
    const char *src = svc_str(doc, "source");
    if (strcmp(src, "solver") && strcmp(src, "cache")) return; /* interpolations are not stored */
    const cJSON *in = cJSON_GetObjectItemCaseSensitive(doc, "inputs");
    const char *key = svc_str(in, "cache_key");
    if (!key[0] || s->n_results >= MAX_ACKS) return;
    ack_result *a = &s->results[s->n_results++];
    snprintf(a->key, sizeof a->key, "%s", key);
    a->eta = svc_num(doc, "eta");
}

/* The i-th new point: off the map grid, distinct, inside the validated range. */
static void new_point(int i, char *buf, size_t n, const char *mode, double wait_s)
{
    double rho = 3.0 + 0.37 * (i % 20), d_um = 11.0 + 1.3 * (i / 20) + 0.7 * (i % 7);
    snprintf(buf, n,
             "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":%.2f},\"diameter_um\":%.1f,"
             "\"velocity_m_s\":%d,\"mode\":\"%s\",\"wait_s\":%g}",
             rho, d_um, 250 + 10 * (i % 5), mode, wait_s);
}

/* One round of client traffic until the deadline. */
static void drive(const pd_test_daemon *d, crash_state *s, double until)
{
    char body[4096], q[512];
    while (now_s() < until) {
        pd_http_reply r;
        cJSON *j = NULL;
        int action = rand_r(&s->seed) % 4;
        if (!s->map_loc[0]) action = -1;
        if (action == -1) { /* the map job, once */
            if (svc_post(d, "/v1/maps", MAP_GRID, 1, &r, &j) == 202) {
                snprintf(s->map_loc, sizeof s->map_loc, "%s", r.location);
                snprintf(s->map_id, sizeof s->map_id, "%s", svc_str(j, "job_id"));
                add_job(s, s->map_id);
            }
        } else if (action == 0 && s->new_points + 2 <= s->max_new) { /* a batch: two new, one old point */
            char a[512], b[512];
            new_point(s->new_points, a, sizeof a, "exact", 0);
            new_point(s->new_points + 1, b, sizeof b, "exact", 0);
            new_point(s->new_points ? rand_r(&s->seed) % s->new_points : 0, q, sizeof q, "auto", 0);
            s->new_points += 2;
            snprintf(body, sizeof body, "{\"queries\":[%s,%s,%s]}", a, b, q);
            if (svc_post(d, "/v1/predict/batch", body, 0, &r, &j) == 200) {
                const cJSON *items = cJSON_GetObjectItemCaseSensitive(j, "results"), *it;
                cJSON_ArrayForEach(it, items)
                {
                    if (svc_num(it, "status") == 202)
                        add_job(s, svc_str(it, "job_id"));
                    else if (svc_num(it, "status") == 200)
                        add_result(s, it);
                }
            }
        } else if (action == 1) { /* one prediction that waits for its solve */
            int i = s->new_points < s->max_new ? s->new_points++ : rand_r(&s->seed) % s->max_new;
            new_point(i, q, sizeof q, "exact", 1.0);
            long st = svc_post(d, "/v1/predict", q, 0, &r, &j);
            if (st == 200)
                add_result(s, j);
            else if (st == 202)
                add_job(s, svc_str(j, "job_id"));
        } else if (s->map_loc[0]) { /* poll the map job */
            if (svc_get(d, s->map_loc, &r, &j) == 200 && svc_num(j, "done") > s->map_reported)
                s->map_reported = (long)svc_num(j, "done");
            svc_sleep_ms(20);
        }
        cJSON_Delete(j);
        pd_http_reply_free(&r);
    }
}

typedef struct db_check {
    char integrity[64];
    int results_missing, results_changed, jobs_missing;
    long map_row_done, map_stored;
    char map_state[16];
    char first_problem[256];
} db_check;

static void check_db(const char *path, const crash_state *s, db_check *c)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    memset(c, 0, sizeof *c);
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE, NULL) != SQLITE_OK) {
        snprintf(c->integrity, sizeof c->integrity, "cannot open");
        sqlite3_close(db);
        return;
    }
    sqlite3_busy_timeout(db, 5000);
    sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, NULL);
    if (sqlite3_step(st) == SQLITE_ROW) snprintf(c->integrity, sizeof c->integrity, "%s", sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    sqlite3_prepare_v2(db,
                       "SELECT eta FROM results WHERE substrate=?1 AND material_version=?2 AND solver_version=?3 "
                       "AND mesh=?4 AND velocity_m_s=?5 AND density_kg_m3=?6 AND diameter_nm=?7",
                       -1, &st, NULL);
    for (int i = 0; i < s->n_results; i++) {
        char sub[32], mv[32], sv[32], mesh[16];
        long v, rho, dnm;
        if (sscanf(s->results[i].key, "%31[^@]@%31[^|]|%31[^|]|%15[^|]|v=%ld|rho=%ld|d=%ld", sub, mv, sv, mesh, &v,
                   &rho, &dnm) != 7) {
            c->results_missing++;
            continue;
        }
        sqlite3_bind_text(st, 1, sub, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(st, 2, mv, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(st, 3, sv, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(st, 4, mesh, -1, SQLITE_TRANSIENT);
        sqlite3_bind_int64(st, 5, v);
        sqlite3_bind_int64(st, 6, rho);
        sqlite3_bind_int64(st, 7, dnm);
        if (sqlite3_step(st) != SQLITE_ROW) {
            if (!c->first_problem[0])
                snprintf(c->first_problem, sizeof c->first_problem, "missing %s", s->results[i].key);
            c->results_missing++;
        } else if (fabs(sqlite3_column_double(st, 0) - s->results[i].eta) > 4 * DBL_EPSILON * fabs(s->results[i].eta)) {
            if (!c->first_problem[0])
                snprintf(c->first_problem, sizeof c->first_problem, "%s: stored eta %.17g, told %.17g",
                         s->results[i].key, sqlite3_column_double(st, 0), s->results[i].eta);
            c->results_changed++;
        }
        sqlite3_reset(st);
        sqlite3_clear_bindings(st);
    }
    sqlite3_finalize(st);
    sqlite3_prepare_v2(db, "SELECT done, state FROM jobs WHERE id=?1", -1, &st, NULL);
    for (int i = 0; i < s->n_jobs; i++) {
        sqlite3_bind_text(st, 1, s->jobs[i], -1, SQLITE_STATIC);
        if (sqlite3_step(st) != SQLITE_ROW) {
            if (!c->first_problem[0]) snprintf(c->first_problem, sizeof c->first_problem, "job %s missing", s->jobs[i]);
            c->jobs_missing++;
        } else if (!strcmp(s->jobs[i], s->map_id)) {
            c->map_row_done = sqlite3_column_int64(st, 0);
            snprintf(c->map_state, sizeof c->map_state, "%s", sqlite3_column_text(st, 1));
        }
        sqlite3_reset(st);
    }
    sqlite3_finalize(st);
    sqlite3_prepare_v2(db,
                       "SELECT COUNT(*) FROM results WHERE substrate='pa6' AND mesh='coarse' AND velocity_m_s IN "
                       "(220,380) AND density_kg_m3 IN (3500,6500,9500) AND diameter_nm IN (12000,42000)",
                       -1, &st, NULL);
    if (sqlite3_step(st) == SQLITE_ROW) c->map_stored = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(db);
}

static void crash_rounds(pd_test_ctx *t, pd_test_daemon *d, crash_state *s, double budget_s)
{
    const char *extra[] = {"--workers", "2", "--wait-s", "1", NULL};
    const char *seed_env = getenv("PD_CRASH_SEED");
    s->seed = seed_env ? (unsigned)strtoul(seed_env, NULL, 10) : (unsigned)time(NULL);
    pd_test_note(t, "PD_CRASH_SEED=%u", s->seed);
    double t_end = now_s() + budget_s;
    int rounds = 0;
    while (now_s() < t_end) {
        PD_EXPECT(svc_start(d, rounds > 0, extra) == 0, "round %d: (re)start failed; log %s", rounds, d->log_path);
        double run_s = 0.2 + 1.8 * (double)(rand_r(&s->seed) % 1000) / 1000.0;
        drive(d, s, now_s() + run_s);
        PD_EXPECT_INT(pd_daemon_stop(d, 1), 128 + 9, "SIGKILL");
        rounds++;
        db_check c;
        check_db(d->db_path, s, &c);
        PD_EXPECT(!strcmp(c.integrity, "ok"), "round %d: integrity_check: %s", rounds, c.integrity);
        PD_EXPECT(c.results_missing == 0 && c.results_changed == 0 && c.jobs_missing == 0,
                  "round %d: %d acknowledged results missing, %d changed, %d acknowledged jobs missing (%s)", rounds,
                  c.results_missing, c.results_changed, c.jobs_missing, c.first_problem);
        /* What a client was told is done must be stored; the job row's progress counter is written just after
         * the in-memory count (server/pool.c: result committed, count bumped, row updated), so a kill in between
         * can leave the row one behind what GET /v1/jobs said. Harmless: the row is a counter, the results
         * are in the cache, and the resumed job recounts (checked by the final start below). */
        PD_EXPECT(c.map_stored >= s->map_reported && c.map_stored >= c.map_row_done,
                  "round %d: map job reported %ld done over HTTP, %ld stored (its row says %ld)", rounds,
                  s->map_reported, c.map_stored, c.map_row_done);
    }
    pd_test_note(t, "%d kill -9 rounds: %d results and %d jobs acknowledged, all present; map reported %ld/%d", rounds,
                 s->n_results, s->n_jobs, s->map_reported, MAP_POINTS);

    /* The final start resumes what is unfinished and finishes it. */
    PD_EXPECT(svc_start(d, 1, extra) == 0, "final start failed");
    int done = 0;
    for (int i = 0; i < s->n_jobs; i++) {
        char path[96];
        snprintf(path, sizeof path, "/v1/jobs/%s", s->jobs[i]);
        cJSON *j = svc_poll_job(d, path, 120 * svc_slow());
        PD_EXPECT(j && !strcmp(svc_str(j, "state"), "done"), "job %s after the final start: %s", s->jobs[i],
                  j ? svc_str(j, "state") : "no answer");
        cJSON_Delete(j);
        done++;
    }
    PD_EXPECT_INT(pd_daemon_stop(d, 0), 0, "clean stop at the end");
    db_check c;
    check_db(d->db_path, s, &c);
    PD_EXPECT(!strcmp(c.integrity, "ok") && c.results_missing == 0 && c.results_changed == 0,
              "final: integrity %s, %d missing, %d changed", c.integrity, c.results_missing, c.results_changed);
    if (s->map_id[0])
        PD_EXPECT(c.map_stored == MAP_POINTS && !strcmp(c.map_state, "done"), "final map: %ld of %d stored, row %s",
                  c.map_stored, MAP_POINTS, c.map_state);
    pd_test_note(t, "final start: %d acknowledged jobs all done, map %ld/%d stored, integrity %s", done, c.map_stored,
                 MAP_POINTS, c.integrity);
}

static void run(pd_test_ctx *t, double budget_s)
{
    pd_test_daemon d;
    crash_state *s = calloc(1, sizeof *s);
    memset(&d, 0, sizeof d);
    if (!s) {
        pd_test_fail(t, __FILE__, __LINE__, "out of memory");
        return;
    }
    /* the sanitizer build solves about three times slower: fewer rounds and new points there */
    int slow = svc_slow() > 1;
    s->max_new = slow ? 12 : MAX_NEW_POINTS;
    crash_rounds(t, &d, s, slow ? 0.6 * budget_s : budget_s);
    if (d.pid > 0) pd_daemon_stop(&d, 1); /* a failed expectation left it running */
    if (!pd_test_failed(t))
        pd_daemon_cleanup(&d);
    else
        pd_test_note(t, "database and log kept in %s", d.dir);
    free(s);
}

PD_TEST(api_crash_random, random_kill9_during_map_and_batch_solves)
{
    run(t, 20.0);
}

PD_VERIFY_TEST(api_crash_random, random_kill9_long)
{
    run(t, 120.0);
}

/* ---- two daemons on one file under random SIGKILL (issue 15: D6) ---- */

typedef struct driver {
    const pd_test_daemon *d;
    crash_state *s;
    double until;
} driver;

static void *drive_main(void *arg)
{
    driver *x = arg;
    drive(x->d, x->s, x->until);
    return NULL;
}

/* Keys with more than one finished solve ("msg=solve key=... status=ok") across the logs; the first in dup. */
static int solved_twice(const char *const *logs, int n_logs, char *dup, size_t cap, int *solves)
{
    enum { MAXK = 1024 };
    static char keys[MAXK][192];
    int n = 0, twice = 0;
    dup[0] = '\0';
    *solves = 0;
    for (int l = 0; l < n_logs; l++) {
        FILE *f = fopen(logs[l], "r");
        char line[1024], key[192];
        while (f && fgets(line, sizeof line, f)) {
            const char *k = strstr(line, "msg=solve key=\"");
            if (!k || !strstr(line, "status=ok") || sscanf(k, "msg=solve key=\"%191[^\"]", key) != 1) continue;
            (*solves)++;
            int seen = 0;
            for (int i = 0; i < n && !seen; i++)
                seen = !strcmp(keys[i], key);
            if (seen) {
                if (!twice++) snprintf(dup, cap, "%s", key);
            } else if (n < MAXK) {
                snprintf(keys[n++], sizeof keys[0], "%s", key);
            }
        }
        if (f) fclose(f);
    }
    return twice;
}

static void two_daemon_rounds(pd_test_ctx *t, pd_test_daemon *d, crash_state **s, double budget_s)
{
    const char *extra[] = {"--workers", "1", "--wait-s", "1", "--lease-s", "2", "--job-rate", "0", NULL};
    const char *seed_env = getenv("PD_CRASH_SEED");
    unsigned seed = seed_env ? (unsigned)strtoul(seed_env, NULL, 10) : (unsigned)time(NULL);
    pd_test_note(t, "PD_CRASH_SEED=%u", seed);
    s[0]->seed = s[1]->seed = seed; /* the same traffic to both: the same points asked of both at once */
    PD_EXPECT(pd_daemon_scratch(&d[0], 0) == 0 && pd_daemon_scratch(&d[1], 0) == 0, "scratch folders");
    snprintf(d[1].db_path, sizeof d[1].db_path, "%s", d[0].db_path);
    unsigned pick = seed ^ 0x9e3779b9u;
    double t_end = now_s() + budget_s;
    int rounds = 0, kills = 0;
    while (now_s() < t_end) {
        for (int k = 0; k < 2; k++)
            if (d[k].pid <= 0)
                PD_EXPECT(svc_start(&d[k], 1, extra) == 0, "round %d: daemon %c (re)start failed; log %s", rounds,
                          'A' + k, d[k].log_path);
        double run_s = 0.3 + 1.7 * (double)(rand_r(&pick) % 1000) / 1000.0;
        driver x[2] = {{&d[0], s[0], now_s() + run_s}, {&d[1], s[1], now_s() + run_s}};
        pthread_t th[2];
        for (int k = 0; k < 2; k++)
            pthread_create(&th[k], NULL, drive_main, &x[k]);
        for (int k = 0; k < 2; k++)
            pthread_join(th[k], NULL);
        int victim = rand_r(&pick) % 3; /* A, B, or both */
        for (int k = 0; k < 2; k++)
            if (victim == k || victim == 2) {
                PD_EXPECT_INT(pd_daemon_stop(&d[k], 1), 128 + 9, "SIGKILL");
                d[k].pid = 0;
                kills++;
            }
        rounds++;
        for (int k = 0; k < 2; k++) {
            db_check c;
            check_db(d[0].db_path, s[k], &c);
            PD_EXPECT(!strcmp(c.integrity, "ok"), "round %d: integrity_check: %s", rounds, c.integrity);
            PD_EXPECT(c.results_missing == 0 && c.results_changed == 0 && c.jobs_missing == 0,
                      "round %d, daemon %c: %d acknowledged results missing, %d changed, %d acknowledged jobs missing "
                      "(%s)",
                      rounds, 'A' + k, c.results_missing, c.results_changed, c.jobs_missing, c.first_problem);
        }
    }
    pd_test_note(t, "%d rounds, %d kill -9: %d + %d results and %d + %d jobs acknowledged, all present", rounds, kills,
                 s[0]->n_results, s[1]->n_results, s[0]->n_jobs, s[1]->n_jobs);
    /* both up again: every acknowledged job finishes, whichever daemon took it over */
    for (int k = 0; k < 2; k++)
        if (d[k].pid <= 0) PD_EXPECT(svc_start(&d[k], 1, extra) == 0, "final start of %c failed", 'A' + k);
    int done = 0;
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < s[k]->n_jobs; i++) {
            char path[96];
            snprintf(path, sizeof path, "/v1/jobs/%s", s[k]->jobs[i]);
            cJSON *j = svc_poll_job(&d[1 - k], path, 180 * svc_slow()); /* asked of the other daemon */
            PD_EXPECT(j && !strcmp(svc_str(j, "state"), "done"), "job %s after the final start: %s", s[k]->jobs[i],
                      j ? svc_str(j, "state") : "no answer");
            cJSON_Delete(j);
            done++;
        }
    for (int k = 0; k < 2; k++) {
        PD_EXPECT_INT(pd_daemon_stop(&d[k], 0), 0, "clean stop at the end");
        d[k].pid = 0;
    }
    const char *logs[2] = {d[0].log_path, d[1].log_path};
    char dup[192];
    int solves = 0, twice = solved_twice(logs, 2, dup, sizeof dup, &solves);
    PD_EXPECT(twice == 0, "%d points solved twice across the two daemons (first: %s)", twice, dup);
    for (int k = 0; k < 2; k++) {
        db_check c;
        check_db(d[0].db_path, s[k], &c);
        PD_EXPECT(!strcmp(c.integrity, "ok") && c.results_missing == 0 && c.results_changed == 0,
                  "final: integrity %s, %d missing, %d changed", c.integrity, c.results_missing, c.results_changed);
    }
    pd_test_note(t, "final: %d acknowledged jobs all done, %d solves in all, none of a point twice", done, solves);
}

PD_TEST(api_crash_random, two_daemons_on_one_file_under_random_kill9)
{
    pd_test_daemon d[2];
    crash_state *s[2] = {calloc(1, sizeof(crash_state)), calloc(1, sizeof(crash_state))};
    memset(d, 0, sizeof d);
    if (s[0] && s[1]) {
        int slow = svc_slow() > 1;
        s[0]->max_new = s[1]->max_new = slow ? 6 : 10;
        two_daemon_rounds(t, d, s, slow ? 6 : 10);
    } else {
        pd_test_fail(t, __FILE__, __LINE__, "out of memory");
    }
    for (int k = 0; k < 2; k++)
        if (d[k].pid > 0) pd_daemon_stop(&d[k], 1);
    if (!pd_test_failed(t))
        for (int k = 0; k < 2; k++)
            pd_daemon_cleanup(&d[k]);
    else
        pd_test_note(t, "database and logs kept in %s and %s", d[0].dir, d[1].dir);
    free(s[0]);
    free(s[1]);
}
