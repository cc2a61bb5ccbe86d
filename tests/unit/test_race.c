/* test_race.c — concurrency of the worker pool, its single-flight table and the SQLite cache, written to
 * be run under ThreadSanitizer (make tsan) as well as in the normal suites (docs/security.md:
 * "Use TSan for the worker pool and single-flight map").
 *
 * A fake solve stands in for the impact solver: it counts calls, notices two solves of one key at the same
 * time, and holds every solve at a gate until the test opens it, so the test decides what is in flight. */
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <sqlite3.h>
#include "cache.h"
#include "harness.h"
#include "metrics.h"
#include "pool.h"

#define N_KEYS 20
#define N_THREADS 8

typedef struct fake {
    atomic_int calls;
    atomic_int running[N_KEYS];
    atomic_int overlap; /* two solves of one key at once: single-flight broken */
    atomic_int canceled;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int open;
} fake;

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static pd_status fake_solve(void *ctx, const pd_cache_key *k, int threads, int (*progress)(void *, double), void *pctx,
                            pd_cache_result *out, pd_error *err)
{
    fake *f = ctx;
    (void)threads;
    int i = (int)(k->velocity_m_s - 300) % N_KEYS;
    atomic_fetch_add(&f->calls, 1);
    if (atomic_fetch_add(&f->running[i], 1) > 0) atomic_store(&f->overlap, 1);
    pd_status rc = PD_OK;
    for (;;) { /* wait at the gate, asking the pool whether to stop */
        pthread_mutex_lock(&f->mu);
        int open = f->open;
        pthread_mutex_unlock(&f->mu);
        if (open) break;
        if (progress(pctx, 0.5)) {
            atomic_fetch_add(&f->canceled, 1);
            rc = pd_fail(err, PD_ECANCELED, "fake solve canceled");
            break;
        }
        sleep_ms(2);
    }
    atomic_fetch_sub(&f->running[i], 1);
    if (rc) return rc;
    memset(out, 0, sizeof *out);
    out->eta = 1e-3 * (double)k->velocity_m_s; /* a function of the key, checked below */
    snprintf(out->end_reason, sizeof out->end_reason, "separated");
    out->energy_json = malloc(3);
    if (!out->energy_json) return pd_fail(err, PD_ENOMEM, "oom");
    memcpy(out->energy_json, "{}", 3);
    return PD_OK;
}

static void gate(fake *f, int open)
{
    pthread_mutex_lock(&f->mu);
    f->open = open;
    pthread_mutex_unlock(&f->mu);
}

static void key_of(int i, pd_cache_key *k)
{
    pd_error err;
    pd_cache_key_make("pa6", "1", "race-test", "coarse", 8960, 30e-6, 300.0 + i, k, &err);
}

typedef struct submitter {
    pd_pool *pool;
    int id;
    int queued, joined, other;
    char job_ids[2 * N_KEYS][PD_JOB_ID_LEN + 1];
    pthread_barrier_t *start;
    const char *db;
} submitter;

static void *submit_main(void *arg)
{
    submitter *s = arg;
    pd_cache *c = NULL; /* the caller's connection, for the job rows (as an HTTP thread's) */
    pd_error oerr = {{0}};
    if (pd_cache_open(s->db, &c, &oerr)) s->other += 2 * N_KEYS;
    pthread_barrier_wait(s->start);
    for (int n = 0; c && n < 2 * N_KEYS; n++) {
        pd_point_submit pt;
        pd_error err = {{0}};
        memset(&pt, 0, sizeof pt);
        key_of((n * 7 + s->id * 3) % N_KEYS, &pt.key); /* every key twice, in a different order per thread */
        if (pd_pool_submit(s->pool, c, &pt, 1, NULL, 0, &err) != PD_OK)
            s->other++;
        else if (pt.outcome == PD_SUBMIT_QUEUED)
            s->queued++;
        else if (pt.outcome == PD_SUBMIT_JOINED)
            s->joined++;
        else
            s->other++;
        snprintf(s->job_ids[n], sizeof s->job_ids[n], "%s", pt.job_id);
    }
    pd_cache_close(c);
    return NULL;
}

static int make_db(char *dir, size_t n, char *db_path, size_t m)
{
    snprintf(dir, n, "/tmp/pd-test-race-XXXXXX");
    if (!mkdtemp(dir)) return -1;
    snprintf(db_path, m, "%s/race.db", dir);
    return 0;
}

static void rm_dir(const char *dir)
{
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "cannot remove %s\n", dir);
}

/* a pool of `workers` on db with solve(ctx), metrics into m (initialised here); lending as the daemon's default */
static pd_status start_pool(const char *db, int workers, pd_solve_fn solve, void *ctx, pd_metrics *m, pd_pool **pool,
                            pd_error *err)
{
    pd_metrics_init(m);
    pd_pool_config cfg = {db, workers, 10000, solve, ctx, m, NULL, 0, 0};
    return pd_pool_start(&cfg, pool, err);
}

PD_TEST(race, single_flight_under_concurrent_identical_submits)
{
    char dir[64], db[128];
    PD_EXPECT(make_db(dir, sizeof dir, db, sizeof db) == 0, "mkdtemp");
    static fake f;
    memset(&f, 0, sizeof f);
    pthread_mutex_init(&f.mu, NULL);
    pthread_cond_init(&f.cv, NULL);
    static pd_metrics m;
    pd_pool *pool = NULL;
    pd_error err = {{0}};
    PD_EXPECT(start_pool(db, 3, fake_solve, &f, &m, &pool, &err) == PD_OK, "pool start: %s", err.msg);

    /* Eight threads submit the same twenty keys twice each while every solve is held at the gate. */
    pthread_barrier_t start;
    pthread_barrier_init(&start, NULL, N_THREADS);
    static submitter subs[N_THREADS];
    pthread_t th[N_THREADS];
    for (int i = 0; i < N_THREADS; i++) {
        memset(&subs[i], 0, sizeof subs[i]);
        subs[i].pool = pool;
        subs[i].id = i;
        subs[i].start = &start;
        subs[i].db = db;
        pthread_create(&th[i], NULL, submit_main, &subs[i]);
    }
    int queued = 0, joined = 0, other = 0;
    for (int i = 0; i < N_THREADS; i++) {
        pthread_join(th[i], NULL);
        queued += subs[i].queued, joined += subs[i].joined, other += subs[i].other;
    }
    pthread_barrier_destroy(&start);
    PD_EXPECT_INT(other, 0, "submits neither queued nor joined");
    PD_EXPECT_INT(queued, N_KEYS, "flights created (one per distinct key)");
    PD_EXPECT_INT(joined, N_THREADS * 2 * N_KEYS - N_KEYS, "submits that joined a flight in flight");
    /* one job per submit (each requester's own handle, issue 15: D4), one flight per key: all ids differ */
    for (int i = 0; i < N_THREADS; i++)
        for (int n = 0; n < 2 * N_KEYS; n++) {
            PD_EXPECT(pd_job_id_valid(subs[i].job_ids[n]), "thread %d submit %d: no job id", i, n);
            for (int i2 = 0; i2 <= i; i2++)
                for (int n2 = 0; n2 < (i2 == i ? n : 2 * N_KEYS); n2++)
                    PD_EXPECT(strcmp(subs[i].job_ids[n], subs[i2].job_ids[n2]) != 0, "job id %s given twice",
                              subs[i].job_ids[n]);
        }

    gate(&f, 1);
    /* all twenty solved and stored, with the key's value */
    pd_cache *c = NULL;
    PD_EXPECT(pd_cache_open(db, &c, &err) == PD_OK, "cache open: %s", err.msg);
    int stored = 0;
    for (int w = 0; w < 2000 && stored < N_KEYS; w++) {
        stored = 0;
        for (int k = 0; k < N_KEYS; k++) {
            pd_cache_key key;
            pd_cache_result r;
            int found = 0;
            key_of(k, &key);
            if (pd_cache_get(c, &key, &r, &found, &err) == PD_OK && found) {
                stored++;
                PD_EXPECT_NEAR(r.eta, 1e-3 * (300 + k), 1e-12, "stored eta");
                pd_cache_result_free(&r);
            }
        }
        if (stored < N_KEYS) sleep_ms(10);
    }
    pd_cache_close(c);
    PD_EXPECT_INT(stored, N_KEYS, "keys stored");
    PD_EXPECT_INT(atomic_load(&f.calls), N_KEYS, "solves (single-flight: one per key)");
    PD_EXPECT_INT(atomic_load(&f.overlap), 0, "two solves of one key at the same time");
    PD_EXPECT_INT((long)atomic_load(&m.singleflight_joins), N_THREADS * 2 * N_KEYS - N_KEYS, "metrics joins");
    pd_pool_shutdown(pool);
    pd_pool_free(pool);
    rm_dir(dir);
}

typedef struct canceller {
    pd_pool *pool;
    char (*ids)[PD_JOB_ID_LEN + 1];
    int from, to;
    fake *f;
} canceller;

static void *cancel_main(void *arg)
{
    canceller *c = arg;
    for (int i = c->from; i < c->to; i++) {
        pd_error err;
        pd_pool_cancel(c->pool, c->ids[i], &err); /* PD_ENOTFOUND when already finished: fine */
        pd_job_row row;
        double progress;
        memset(&row, 0, sizeof row);
        pd_pool_job_live(c->pool, c->ids[i], &row, &progress);
        if (i == (c->from + c->to) / 2) gate(c->f, 1); /* solves finish while others are canceled */
    }
    return NULL;
}

PD_TEST(race, cancel_finish_and_shutdown_at_once)
{
    char dir[64], db[128];
    PD_EXPECT(make_db(dir, sizeof dir, db, sizeof db) == 0, "mkdtemp");
    static fake f;
    memset(&f, 0, sizeof f);
    pthread_mutex_init(&f.mu, NULL);
    pthread_cond_init(&f.cv, NULL);
    static pd_metrics m;
    pd_pool *pool = NULL;
    pd_error err = {{0}};
    PD_EXPECT(start_pool(db, 3, fake_solve, &f, &m, &pool, &err) == PD_OK, "pool start: %s", err.msg);
    static char ids[N_KEYS][PD_JOB_ID_LEN + 1];
    pd_cache *wc = NULL;
    PD_EXPECT(pd_cache_open(db, &wc, &err) == PD_OK, "cache open: %s", err.msg);
    for (int k = 0; k < N_KEYS; k++) {
        pd_point_submit pt;
        memset(&pt, 0, sizeof pt);
        key_of(k, &pt.key);
        if (pd_pool_submit(pool, wc, &pt, 1, NULL, 0, &err) != PD_OK || pt.outcome != PD_SUBMIT_QUEUED)
            pd_cache_close(wc);
        PD_EXPECT(pt.outcome == PD_SUBMIT_QUEUED, "submit %d", k);
        snprintf(ids[k], sizeof ids[k], "%s", pt.job_id);
    }
    pd_cache_close(wc);
    sleep_ms(20); /* let the three workers pick up their first solves */
    canceller cs[2] = {{pool, ids, 0, N_KEYS / 2, &f}, {pool, ids, N_KEYS / 2, N_KEYS, &f}};
    pthread_t th[2];
    for (int i = 0; i < 2; i++)
        pthread_create(&th[i], NULL, cancel_main, &cs[i]);
    /* and a shutdown racing the cancellers */
    sleep_ms(5);
    pd_pool_shutdown(pool);
    for (int i = 0; i < 2; i++)
        pthread_join(th[i], NULL);
    pd_pool_shutdown(pool); /* twice is allowed */
    pd_pool_free(pool);
    PD_EXPECT(atomic_load(&f.calls) <= N_KEYS, "solves: %d", atomic_load(&f.calls));
    PD_EXPECT_INT(atomic_load(&f.overlap), 0, "two solves of one key at the same time");
    pd_test_note(t, "%d solves started, %d canceled inside the solve", atomic_load(&f.calls), atomic_load(&f.canceled));
    rm_dir(dir);
}

/* A solve per key held at its own gate, recording the threads the pool gave it. */
typedef struct lend_fake {
    pthread_mutex_t mu;
    int open[8], threads[8], started[8];
} lend_fake;

static pd_status lend_solve(void *ctx, const pd_cache_key *k, int threads, int (*progress)(void *, double), void *pctx,
                            pd_cache_result *out, pd_error *err)
{
    lend_fake *f = ctx;
    int i = (int)(k->velocity_m_s - 300) % 8;
    pthread_mutex_lock(&f->mu);
    f->threads[i] = threads;
    f->started[i] = 1;
    pthread_mutex_unlock(&f->mu);
    for (;;) {
        pthread_mutex_lock(&f->mu);
        int open = f->open[i];
        pthread_mutex_unlock(&f->mu);
        if (open) break;
        if (progress(pctx, 0.5)) return pd_fail(err, PD_ECANCELED, "canceled");
        sleep_ms(2);
    }
    memset(out, 0, sizeof *out);
    out->eta = 0.5;
    snprintf(out->end_reason, sizeof out->end_reason, "separated");
    out->energy_json = malloc(3);
    if (!out->energy_json) return pd_fail(err, PD_ENOMEM, "oom");
    memcpy(out->energy_json, "{}", 3);
    return PD_OK;
}

/* threads and started of key i, 0 until its solve began (waits up to 5 s for it to) */
static int lend_threads(lend_fake *f, int i, int wait)
{
    for (int w = 0; w < (wait ? 2500 : 1); w++) {
        pthread_mutex_lock(&f->mu);
        int st = f->started[i], th = f->threads[i];
        pthread_mutex_unlock(&f->mu);
        if (st) return th;
        if (wait) sleep_ms(2);
    }
    return 0;
}

static void lend_open(lend_fake *f, int i)
{
    pthread_mutex_lock(&f->mu);
    f->open[i] = 1;
    pthread_mutex_unlock(&f->mu);
}

/* pool.h solve_threads: an interactive solve on an idle pool runs on every worker's core and holds them (a
 * second miss waits for it); one taken while another solve runs (here two map points) gets one thread. */
PD_TEST(race, an_idle_pool_lends_its_workers_to_one_interactive_solve)
{
    char dir[64], db[128];
    PD_EXPECT(make_db(dir, sizeof dir, db, sizeof db) == 0, "mkdtemp");
    static lend_fake f;
    memset(&f, 0, sizeof f);
    pthread_mutex_init(&f.mu, NULL);
    static pd_metrics m;
    pd_pool *pool = NULL;
    pd_error err = {{0}};
    PD_EXPECT(start_pool(db, 2, lend_solve, &f, &m, &pool, &err) == PD_OK, "pool start: %s", err.msg);
    pd_cache *c = NULL;
    PD_EXPECT(pd_cache_open(db, &c, &err) == PD_OK, "cache open: %s", err.msg);
    pd_point_submit pt[2];
    memset(pt, 0, sizeof pt);
    key_of(0, &pt[0].key);
    key_of(1, &pt[1].key);
    PD_EXPECT(pd_pool_submit(pool, c, &pt[0], 1, NULL, 0, &err) == PD_OK, "submit 0: %s", err.msg);
    PD_EXPECT_INT(lend_threads(&f, 0, 1), 2, "threads of a miss on an idle pool of 2 workers");
    PD_EXPECT_INT(atomic_load(&m.solve_threads_lent), 1, "cores lent while it runs");
    PD_EXPECT(pd_pool_submit(pool, c, &pt[1], 1, NULL, 0, &err) == PD_OK, "submit 1: %s", err.msg);
    sleep_ms(100);
    PD_EXPECT_INT(lend_threads(&f, 1, 0), 0, "a second miss started on the lent core");
    lend_open(&f, 0);
    PD_EXPECT_INT(lend_threads(&f, 1, 1), 2, "threads of the second miss, the pool idle again when it starts");
    lend_open(&f, 1);

    /* busy: two map points run (background: they never borrow), then a miss waits for a free worker and runs
     * on one thread beside the other point */
    pd_cache_key keys[2];
    key_of(2, &keys[0]);
    key_of(3, &keys[1]);
    char map_id[PD_JOB_ID_LEN + 1];
    PD_EXPECT(pd_pool_submit_map(pool, c, keys, 2, "{}", map_id, &err) == PD_OK, "map: %s", err.msg);
    PD_EXPECT(lend_threads(&f, 2, 1) == 1 && lend_threads(&f, 3, 1) == 1, "map points on one thread each: %d %d",
              lend_threads(&f, 2, 0), lend_threads(&f, 3, 0));
    pd_point_submit p4;
    memset(&p4, 0, sizeof p4);
    key_of(4, &p4.key);
    PD_EXPECT(pd_pool_submit(pool, c, &p4, 1, NULL, 0, &err) == PD_OK, "submit 4: %s", err.msg);
    lend_open(&f, 2);
    PD_EXPECT_INT(lend_threads(&f, 4, 1), 1, "threads of a miss beside a running solve");
    PD_EXPECT_INT(atomic_load(&m.solve_threads_lent), 0, "cores lent beside a running solve");
    lend_open(&f, 3);
    lend_open(&f, 4);
    PD_EXPECT_INT((long)atomic_load(&m.solves_multithreaded), 2, "solves on more than one thread");
    pd_cache_close(c);
    pd_pool_shutdown(pool);
    pd_pool_free(pool);
    rm_dir(dir);
}

typedef struct writer {
    const char *db;
    int id, failed;
    char msg[256];
} writer;

static void *writer_main(void *arg)
{
    writer *w = arg;
    pd_cache *c = NULL;
    pd_error err = {{0}};
    if (pd_cache_open(w->db, &c, &err) != PD_OK) {
        w->failed++;
        snprintf(w->msg, sizeof w->msg, "%s", err.msg);
        return NULL;
    }
    for (int i = 0; i < 40; i++) {
        pd_cache_key k;
        pd_cache_result r, got;
        int found = 0;
        memset(&r, 0, sizeof r);
        pd_cache_key_make("pa6", "1", "race-test", "coarse", 1000.0 + 10 * i, 30e-6, 300.0 + w->id, &k, &err);
        r.eta = w->id + 1e-3 * i;
        snprintf(r.end_reason, sizeof r.end_reason, "separated");
        r.energy_json = (char *)"{}";
        if (pd_cache_put(c, &k, &r, &err) != PD_OK) {
            w->failed++;
            snprintf(w->msg, sizeof w->msg, "%s", err.msg);
        }
        /* read another writer's row (present or not) */
        pd_cache_key_make("pa6", "1", "race-test", "coarse", 1000.0 + 10 * i, 30e-6, 300.0 + (w->id + 1) % 4, &k, &err);
        if (pd_cache_get(c, &k, &got, &found, &err) != PD_OK) {
            w->failed++;
            snprintf(w->msg, sizeof w->msg, "%s", err.msg);
        } else if (found) {
            pd_cache_result_free(&got);
        }
    }
    pd_cache_close(c);
    return NULL;
}

PD_TEST(race, cache_connections_write_one_file_at_once)
{
    char dir[64], db[128];
    PD_EXPECT(make_db(dir, sizeof dir, db, sizeof db) == 0, "mkdtemp");
    pd_cache *c = NULL;
    pd_error err = {{0}};
    PD_EXPECT(pd_cache_open(db, &c, &err) == PD_OK, "create: %s", err.msg); /* migrate once first */
    writer w[4];
    pthread_t th[4];
    for (int i = 0; i < 4; i++) {
        memset(&w[i], 0, sizeof w[i]);
        w[i].db = db;
        w[i].id = i;
        pthread_create(&th[i], NULL, writer_main, &w[i]);
    }
    for (int i = 0; i < 4; i++)
        pthread_join(th[i], NULL);
    for (int i = 0; i < 4; i++)
        PD_EXPECT(w[i].failed == 0, "writer %d: %d failures (%s)", i, w[i].failed, w[i].msg);
    sqlite3_stmt *st = NULL;
    sqlite3_prepare_v2(pd_cache_db(c), "SELECT COUNT(*) FROM results", -1, &st, NULL);
    long rows = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int64(st, 0) : -1;
    sqlite3_finalize(st);
    pd_cache_close(c);
    PD_EXPECT_INT(rows, 160, "rows after four writers of forty");
    rm_dir(dir);
}
