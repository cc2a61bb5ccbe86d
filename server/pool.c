/* pool.c — the solver worker pool (pool.h): threads, queues and live jobs; the single-flight table is
 * flight.c, the list of waiting requests waiter.c.
 *
 * State, all under p->mu:
 *   table     flights by key string (single-flight, flight.h), while queued or running;
 *   q[]       the interactive, background and finer-mesh FIFO queues of queued flights (taken in that order);
 *   jobs      jobs with flights still outstanding (the database holds every job; this is the live part);
 *   waiters   suspended requests with a deadline (one list, waiter.h; the timer thread scans it);
 *   running   workers inside a solve, lent the idle workers' cores a running solve borrowed (pool.h,
 *             solve_threads): a worker takes a flight only while running + lent < workers.
 * A flight is referenced by the table, by a running worker and by each waiter; it is freed at zero.
 * A job is referenced by its flight links; when the last link goes it has finished (or was canceled).
 *
 * Order of a finished solve: result into the cache (worker's own connection, committed), then under the
 * lock the flight leaves the table and its jobs count it, then the jobs' rows are written, then the
 * waiters are woken. So a done count in the jobs table never runs ahead of the cache. */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "clock.h"
#include "db.h"
#include "flight.h"
#include "logfmt.h"
#include "polydep/team.h"
#include "pool.h"

#define PD_POOL_WRITE_WAIT_MS 2000 /* an HTTP thread waits this long for the daemon's own writers at most */
/* Q_FINER: a map's grid at the next finer mesh level (job priority 2), below every other job. */
enum { Q_NONE, Q_INTERACTIVE, Q_BACKGROUND, Q_FINER, Q_COUNT };

typedef struct pd_job pd_job;

struct pd_job {
    pd_job *prev, *next; /* active list */
    char id[PD_JOB_ID_LEN + 1];
    pd_job_kind kind;
    pd_job_state state;
    long total, done, failed;
    int links; /* flights that still count towards this job */
    char error[256];
};

typedef struct queue {
    pd_flight *head, *tail;
    size_t n;
} queue;

typedef struct worker {
    pd_pool *pool;
    pthread_t thread;
    pd_cache *cache;
    int started;
    double claimed_s; /* when the running solve's claim was last renewed */
} worker;

struct pd_pool {
    pd_pool_config cfg;
    pthread_mutex_t mu;
    pthread_cond_t work_cv, timer_cv;
    pd_flight_table table;
    queue q[Q_COUNT];
    pd_job *jobs;
    pd_waiter *waiters;
    int waiter_refs; /* waiters suspended or resumed but not yet finished */
    worker *workers;
    int n_workers;
    pthread_t timer;
    int timer_started;
    pthread_t lease;
    int lease_started;
    pthread_cond_t lease_cv;
    pd_cache *lease_db; /* the lease thread's own connection (never used under mu) */
    int running;        /* workers from taking a flight to the end of its solve */
    int lent;           /* cores lent to the running solve that borrowed them (its threads beyond the first) */
    char owner[64];
    atomic_int stopping;
    int joined;
};

static void *lease_main(void *arg);

/* ---- small pieces (all called with p->mu held) ---- */

static double now_s(void)
{
    return pd_clock_monotonic_s();
}

static void table_remove(pd_pool *p, pd_flight *f)
{
    pd_flight_remove(&p->table, f);
}

static void gauges(pd_pool *p)
{
    if (!p->cfg.metrics) return;
    atomic_store(&p->cfg.metrics->queue_interactive, (int)p->q[Q_INTERACTIVE].n);
    atomic_store(&p->cfg.metrics->queue_background, (int)(p->q[Q_BACKGROUND].n + p->q[Q_FINER].n));
}

static void enqueue(pd_pool *p, pd_flight *f, int which)
{
    queue *q = &p->q[which];
    f->queue = which;
    f->qnext = NULL;
    f->qprev = q->tail;
    if (q->tail)
        q->tail->qnext = f;
    else
        q->head = f;
    q->tail = f;
    q->n++;
    gauges(p);
}

static void dequeue(pd_pool *p, pd_flight *f)
{
    if (f->queue == Q_NONE) return;
    queue *q = &p->q[f->queue];
    if (f->qprev)
        f->qprev->qnext = f->qnext;
    else
        q->head = f->qnext;
    if (f->qnext)
        f->qnext->qprev = f->qprev;
    else
        q->tail = f->qprev;
    q->n--;
    f->queue = Q_NONE;
    f->qprev = f->qnext = NULL;
    gauges(p);
}

static pd_job *job_find(pd_pool *p, const char *id)
{
    for (pd_job *j = p->jobs; j; j = j->next)
        if (strcmp(j->id, id) == 0) return j;
    return NULL;
}

static pd_job *job_new(pd_pool *p, const char *id, pd_job_kind kind, long total, long done)
{
    pd_job *j = calloc(1, sizeof *j);
    if (!j) return NULL;
    snprintf(j->id, sizeof j->id, "%s", id);
    j->kind = kind;
    j->state = PD_JOB_QUEUED;
    j->total = total;
    j->done = done;
    j->next = p->jobs;
    if (p->jobs) p->jobs->prev = j;
    p->jobs = j;
    return j;
}

static void job_release_link(pd_pool *p, pd_job *j)
{
    if (--j->links > 0) return;
    if (j->prev)
        j->prev->next = j->next;
    else
        p->jobs = j->next;
    if (j->next) j->next->prev = j->prev;
    free(j);
}

static int link_job(pd_flight *f, pd_job *j)
{
    pd_flight_job *l = malloc(sizeof *l);
    if (!l) return -1;
    l->job = j;
    l->next = f->jobs;
    f->jobs = l;
    j->links++;
    return 0;
}

/* Take up to PD_WAKE_BATCH pending waiters of f (any when NULL) or of job job_id (any when NULL) with state
 * st; their wakes into out, to run once the lock is released. */
static size_t take_waiters(pd_pool *p, const pd_flight *f, const char *job_id, pd_wait_state st, pd_wake *out)
{
    return pd_waiter_take(&p->waiters, f, job_id, st, out, PD_WAKE_BATCH);
}

/* ---- job rows written after a flight finishes ---- */

typedef struct snapshot {
    char id[PD_JOB_ID_LEN + 1];
    long done, failed;
    pd_job_state state;
    char error[256];
} snapshot;

static pd_job_state job_state_after(const pd_job *j)
{
    if (j->state == PD_JOB_CANCELED) return PD_JOB_CANCELED;
    if (j->done + j->failed < j->total) return PD_JOB_RUNNING;
    return j->done == 0 && j->failed > 0 ? PD_JOB_FAILED : PD_JOB_DONE;
}

/* Mark f finished with rc; count it in its jobs; return the snapshots to write (malloc'd, *n). */
static snapshot *flight_finish(pd_pool *p, pd_flight *f, pd_status rc, pd_cache_result *res, const char *msg, size_t *n)
{
    *n = 0;
    table_remove(p, f);
    if (rc == PD_ECANCELED && atomic_load(&p->stopping) && !atomic_load(&f->cancel)) {
        f->aborted = 1; /* shutdown, not a user's cancel: the jobs stay queued and resume next start */
        f->state = PD_JOB_QUEUED;
        snprintf(f->error, sizeof f->error, "the server is shutting down; the job resumes after restart");
        return NULL;
    }
    if (rc == PD_OK) {
        f->state = PD_JOB_DONE;
        f->result = *res;
        memset(res, 0, sizeof *res);
    } else {
        f->state = rc == PD_ECANCELED ? PD_JOB_CANCELED : PD_JOB_FAILED;
        snprintf(f->error, sizeof f->error, "%s", rc == PD_ECANCELED ? "canceled" : msg);
    }
    size_t cnt = 0;
    for (pd_flight_job *l = f->jobs; l; l = l->next)
        cnt++;
    snapshot *s = cnt ? calloc(cnt, sizeof *s) : NULL;
    for (pd_flight_job *l = f->jobs; l; l = l->next) {
        pd_job *j = l->job;
        if (j->state == PD_JOB_CANCELED) continue;
        if (f->state == PD_JOB_DONE)
            j->done++;
        else
            j->failed++;
        if (f->state == PD_JOB_FAILED && !j->error[0]) snprintf(j->error, sizeof j->error, "%s", f->error);
        j->state = job_state_after(j);
        if (s) {
            snprintf(s[*n].id, sizeof s[*n].id, "%s", j->id);
            s[*n].done = j->done;
            s[*n].failed = j->failed;
            s[*n].state = j->state;
            snprintf(s[*n].error, sizeof s[*n].error, "%s", j->error);
            (*n)++;
        }
    }
    return s;
}

static void drop_links(pd_pool *p, pd_flight *f)
{
    for (pd_flight_job *l = f->jobs, *nx; l; l = nx) {
        nx = l->next;
        job_release_link(p, l->job);
        free(l);
    }
    f->jobs = NULL;
}

/* ---- worker and timer threads ---- */

static int on_progress(void *ctx, double fraction)
{
    void **pair = ctx;
    pd_pool *p = pair[0];
    pd_flight *f = pair[1];
    worker *w = pair[2];
    if (isfinite(fraction)) atomic_store(&f->progress_pm, (int)(1000 * fmin(1, fmax(0, fraction))));
    if (now_s() - w->claimed_s > p->cfg.lease_s / 3) { /* a long solve keeps its claim (worker thread, no lock) */
        int mine = 0;
        pd_error e;
        w->claimed_s = now_s();
        pd_db_write_lock(-1);
        pd_job_claim_point(w->cache, f->key_str, p->owner, p->cfg.lease_s, &mine, &e);
        pd_db_write_unlock();
    }
    return atomic_load(&f->cancel) || atomic_load(&p->stopping);
}

/* Claim key f for this instance before solving it (D6). While another live instance holds it, wait for its
 * result to land in the cache (then *found), or for its claim to lapse. 0 when this worker may solve. */
static int claim_or_wait(worker *w, pd_flight *f, pd_cache_result *res, int *found)
{
    pd_pool *p = w->pool;
    pd_error e;
    for (int round = 0;; round++) {
        int mine = 0;
        pd_db_write_lock(-1);
        pd_status crc = pd_job_claim_point(w->cache, f->key_str, p->owner, p->cfg.lease_s, &mine, &e);
        pd_db_write_unlock();
        if (crc) {
            fprintf(stderr, "level=warn msg=claim key=%s error=%s\n", PD_LOGQ(f->key_str), PD_LOGQ(e.msg));
            mine = 1; /* the claims table is not writable now: solving twice beats not solving */
        }
        if (mine) {
            /* the last holder may have stored the result and let go just now: look once more */
            w->claimed_s = now_s();
            if (pd_cache_get(w->cache, &f->key, res, found, &e) == PD_OK && *found) {
                pd_db_write_lock(-1);
                pd_job_release_point(w->cache, f->key_str, p->owner, &e);
                pd_db_write_unlock();
            }
            return 0;
        }
        if (round == 0) fprintf(stderr, "level=info msg=claim_held key=%s by=another_instance\n", PD_LOGQ(f->key_str));
        struct timespec ts = {0, 200 * 1000000L};
        nanosleep(&ts, NULL);
        if (atomic_load(&f->cancel) || atomic_load(&p->stopping)) return -1;
        if (pd_cache_get(w->cache, &f->key, res, found, &e) == PD_OK && *found) return 0;
    }
}

typedef struct progress_ctx {
    pd_cache *c;
    const snapshot *snap;
    size_t n;
} progress_ctx;

static pd_status write_progress(void *arg, pd_error *err)
{
    progress_ctx *x = arg;
    for (size_t i = 0; i < x->n; i++) {
        const snapshot *s = &x->snap[i];
        pd_status rc = pd_job_progress(x->c, s->id, s->done, s->failed, s->state, s->error, err);
        if (rc) return rc;
        if (s->state == PD_JOB_DONE || s->state == PD_JOB_FAILED || s->done % 10 == 0)
            fprintf(stderr, "level=info msg=job_progress job=%s state=%s done=%ld failed=%ld\n", PD_LOGQ(s->id),
                    pd_job_state_str(s->state), s->done, s->failed);
    }
    return PD_OK;
}

/* The next flight to solve (interactive, then background, then finer), or NULL when none waits or every core
 * is taken (a borrowing solve holds the idle workers' cores). */
static pd_flight *next_flight(pd_pool *p)
{
    if (p->running + p->lent >= p->cfg.workers) return NULL;
    for (int q = Q_INTERACTIVE; q < Q_COUNT; q++)
        if (p->q[q].head) return p->q[q].head;
    return NULL;
}

/* Threads for flight f just taken from queue `from`: every worker's core when it is an interactive solve, no
 * other solve runs and nothing else waits (pool.h, solve_threads); else 1. */
static int solve_threads_for(const pd_pool *p, int from)
{
    if (from != Q_INTERACTIVE || p->running > 0 || p->lent > 0) return 1;
    for (int q = Q_INTERACTIVE; q < Q_COUNT; q++)
        if (p->q[q].head) return 1;
    int n = p->cfg.solve_threads < p->cfg.workers ? p->cfg.solve_threads : p->cfg.workers;
    return n < 1 ? 1 : n > PD_TEAM_MAX ? PD_TEAM_MAX : n;
}

static void *worker_main(void *arg)
{
    worker *w = arg;
    pd_pool *p = w->pool;
    pd_metrics *m = p->cfg.metrics;
    pthread_mutex_lock(&p->mu);
    for (;;) {
        pd_flight *f = NULL;
        while (!atomic_load(&p->stopping) && !(f = next_flight(p)))
            pthread_cond_wait(&p->work_cv, &p->mu);
        if (atomic_load(&p->stopping)) break;
        int from = f->queue;
        dequeue(p, f);
        int threads = solve_threads_for(p, from);
        p->running++;
        p->lent += threads - 1;
        if (m) atomic_store(&m->solve_threads_lent, p->lent);
        f->state = PD_JOB_RUNNING;
        f->refs++;
        pthread_mutex_unlock(&p->mu);

        pd_error err = {{0}};
        pd_cache_result res;
        memset(&res, 0, sizeof res);
        int found = 0;
        /* Someone may have stored this key since it was queued (another process, a merge). */
        pd_status rc = pd_cache_get(w->cache, &f->key, &res, &found, &err);
        int claimed = 0;
        if (rc == PD_OK && !found) {
            if (claim_or_wait(w, f, &res, &found))
                rc = pd_fail(&err, PD_ECANCELED, "canceled");
            else
                claimed = !found;
        }
        if (rc == PD_OK && !found) {
            void *pair[3] = {p, f, w};
            if (m) atomic_fetch_add(&m->solves_running, 1);
            double t0 = now_s();
            rc = p->cfg.solve(p->cfg.solver_ctx, &f->key, threads, on_progress, pair, &res, &err);
            double dt = now_s() - t0;
            if (m) {
                atomic_fetch_sub(&m->solves_running, 1);
                atomic_fetch_add(&m->solves_total, 1);
                if (threads > 1) atomic_fetch_add(&m->solves_multithreaded, 1);
                pd_metrics_observe(&m->solve_time, dt);
                if (rc == PD_ECANCELED)
                    atomic_fetch_add(&m->solves_canceled, 1);
                else if (rc)
                    atomic_fetch_add(&m->solves_failed, 1);
            }
            pd_db_write_lock(-1);
            if (rc == PD_OK) rc = pd_cache_put(w->cache, &f->key, &res, &err);
            free(res.history_json); /* stored with the row; the flight's waiters need only the result */
            res.history_json = NULL;
            pd_error e3;
            if (claimed) pd_job_release_point(w->cache, f->key_str, p->owner, &e3);
            pd_db_write_unlock();
            fprintf(stderr, "level=%s msg=solve key=%s status=%s wall_s=%.3f threads=%d%s%s\n", rc ? "warn" : "info",
                    PD_LOGQ(f->key_str), pd_status_str(rc), dt, threads, rc ? " error=" : "",
                    rc ? PD_LOGQ(err.msg) : "");
        }
        if (rc) pd_cache_result_free(&res);

        pthread_mutex_lock(&p->mu);
        /* the solve is over: its cores (and any it borrowed) take work again */
        p->running--;
        p->lent -= threads - 1;
        if (m) atomic_store(&m->solve_threads_lent, p->lent);
        if (threads > 1) pthread_cond_broadcast(&p->work_cv);
        size_t n_snap = 0;
        snapshot *snap = flight_finish(p, f, rc, &res, err.msg, &n_snap);
        pd_wake wakes[PD_WAKE_BATCH];
        size_t n_wakes = f->aborted ? 0 : take_waiters(p, f, NULL, PD_WAIT_DONE, wakes);
        pthread_mutex_unlock(&p->mu);

        /* one transaction for the rows of every job this point counts in (a popular point has many) */
        if (n_snap) {
            pd_error e2 = {{0}};
            progress_ctx x = {w->cache, snap, n_snap};
            pd_db_write_lock(-1);
            if (pd_cache_transaction(w->cache, write_progress, &x, &e2))
                fprintf(stderr, "level=error msg=job_write jobs=%zu error=%s\n", n_snap, PD_LOGQ(e2.msg));
            pd_db_write_unlock();
        }
        free(snap);
        pd_waiter_wake_all(wakes, n_wakes);

        pthread_mutex_lock(&p->mu);
        while (!f->aborted && (n_wakes = take_waiters(p, f, NULL, PD_WAIT_DONE, wakes)) > 0) { /* a full batch */
            pthread_mutex_unlock(&p->mu);
            pd_waiter_wake_all(wakes, n_wakes);
            pthread_mutex_lock(&p->mu);
        }
        drop_links(p, f);
        pd_flight_unref(f);
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

static void *timer_main(void *arg)
{
    pd_pool *p = arg;
    pthread_mutex_lock(&p->mu);
    while (!atomic_load(&p->stopping)) {
        double now = now_s(), next = now + 1.0;
        pd_wake wakes[PD_WAKE_BATCH];
        size_t n = pd_waiter_expire(&p->waiters, now, wakes, PD_WAKE_BATCH, &next);
        if (n) {
            pthread_mutex_unlock(&p->mu);
            pd_waiter_wake_all(wakes, n);
            pthread_mutex_lock(&p->mu);
            continue;
        }
        struct timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        double wait = next - now;
        ts.tv_sec += (time_t)wait;
        ts.tv_nsec += (long)((wait - floor(wait)) * 1e9);
        if (ts.tv_nsec >= 1000000000L) {
            ts.tv_sec++;
            ts.tv_nsec -= 1000000000L;
        }
        pthread_cond_timedwait(&p->timer_cv, &p->mu, &ts);
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

/* ---- life cycle ---- */

pd_status pd_pool_start(const pd_pool_config *cfg, pd_pool **out, pd_error *err)
{
    pd_status rc;
    *out = NULL;
    pd_pool *p = calloc(1, sizeof *p);
    if (!p) return pd_fail(err, PD_ENOMEM, "out of memory starting the worker pool");
    p->cfg = *cfg;
    snprintf(p->owner, sizeof p->owner, "%s", cfg->owner ? cfg->owner : pd_job_instance_id());
    if (!(p->cfg.lease_s > 0)) p->cfg.lease_s = 30;
    if (p->cfg.solve_threads <= 0) p->cfg.solve_threads = cfg->workers;
    p->cfg.owner = p->owner;
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->lease_cv, NULL);
    pthread_cond_init(&p->work_cv, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&p->timer_cv, &ca);
    pthread_condattr_destroy(&ca);
    *out = p; /* from here pd_pool_free cleans up */
    p->workers = calloc((size_t)cfg->workers, sizeof *p->workers);
    if (!p->workers) return pd_fail(err, PD_ENOMEM, "out of memory starting the worker pool");
    for (int i = 0; i < cfg->workers; i++) {
        worker *w = &p->workers[i];
        w->pool = p;
        if ((rc = pd_cache_open(cfg->db_path, &w->cache, err))) return rc;
    }
    /* Threads start only once every connection is open, so a failure above leaves no thread behind. */
    for (int i = 0; i < cfg->workers; i++) {
        if (pthread_create(&p->workers[i].thread, NULL, worker_main, &p->workers[i]))
            return pd_fail(err, PD_EINTERNAL, "cannot start solver thread %d", i);
        p->workers[i].started = 1;
        p->n_workers = i + 1;
    }
    if (pthread_create(&p->timer, NULL, timer_main, p)) return pd_fail(err, PD_EINTERNAL, "cannot start the timer");
    p->timer_started = 1;
    if ((rc = pd_cache_open(cfg->db_path, &p->lease_db, err))) return rc;
    if (pthread_create(&p->lease, NULL, lease_main, p))
        return pd_fail(err, PD_EINTERNAL, "cannot start the lease thread");
    p->lease_started = 1;
    return PD_OK;
}

void pd_pool_shutdown(pd_pool *p)
{
    if (!p || p->joined) return;
    pthread_mutex_lock(&p->mu);
    atomic_store(&p->stopping, 1);
    pd_wake wakes[PD_WAKE_BATCH];
    size_t n;
    pthread_cond_broadcast(&p->work_cv);
    pthread_cond_broadcast(&p->timer_cv);
    pthread_cond_broadcast(&p->lease_cv);
    while ((n = take_waiters(p, NULL, NULL, PD_WAIT_SHUTDOWN, wakes)) > 0) {
        pthread_mutex_unlock(&p->mu);
        pd_waiter_wake_all(wakes, n);
        pthread_mutex_lock(&p->mu);
    }
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < p->n_workers; i++)
        if (p->workers[i].started) pthread_join(p->workers[i].thread, NULL);
    if (p->timer_started) pthread_join(p->timer, NULL);
    if (p->lease_started) pthread_join(p->lease, NULL);
    p->joined = 1;
}

int pd_pool_waiters(pd_pool *p)
{
    pthread_mutex_lock(&p->mu);
    int n = p->waiter_refs;
    pthread_mutex_unlock(&p->mu);
    return n;
}

void pd_pool_free(pd_pool *p)
{
    if (!p) return;
    pd_pool_shutdown(p);
    for (int q = Q_INTERACTIVE; q < Q_COUNT; q++)
        while (p->q[q].head)
            dequeue(p, p->q[q].head);
    for (int i = 0; i < PD_FLIGHT_TABLE_SIZE; i++)
        while (p->table.slot[i]) {
            pd_flight *f = p->table.slot[i];
            drop_links(p, f);
            table_remove(p, f);
        }
    while (p->jobs) {
        pd_job *j = p->jobs;
        p->jobs = j->next;
        free(j);
    }
    for (int i = 0; p->workers && i < p->cfg.workers; i++)
        pd_cache_close(p->workers[i].cache);
    free(p->workers);
    pthread_cond_destroy(&p->work_cv);
    pthread_cond_destroy(&p->timer_cv);
    pthread_cond_destroy(&p->lease_cv);
    pd_cache_close(p->lease_db);
    pthread_mutex_destroy(&p->mu);
    free(p);
}

/* ---- submitting work ---- */

static char *point_spec(const pd_cache_key *k, const char *query_json)
{
    size_t n = strlen(query_json ? query_json : "null") + 512;
    char *s = malloc(n);
    if (!s) return NULL;
    snprintf(s, n,
             "{\"key\":{\"substrate\":\"%s\",\"material_version\":\"%s\",\"solver_version\":\"%s\","
             "\"mesh\":\"%s\",\"velocity_m_s\":%ld,\"density_kg_m3\":%ld,\"diameter_nm\":%ld},\"query\":%s}",
             k->substrate, k->material_version, k->solver_version, k->mesh, k->velocity_m_s, k->density_kg_m3,
             k->diameter_nm, query_json ? query_json : "null");
    return s;
}

/* The rows of the point jobs about to be linked (those with outcome PD_SUBMIT_QUEUED or _JOINED so far), in
 * one transaction on the caller's connection, outside the pool lock (issue 15: D1, D2). The caller's busy
 * timeout bounds the wait for another writer (an HTTP thread's is short, pd_server_cache): when the rows
 * cannot be stored, nothing is queued and the outcomes become PD_SUBMIT_UNSTORED. */
typedef struct store_ctx {
    pd_cache *c;
    pd_point_submit *pts;
    size_t n;
    const char *owner;
    double lease_s;
} store_ctx;

static int to_store(const pd_point_submit *s)
{
    return s->outcome == PD_SUBMIT_QUEUED || s->outcome == PD_SUBMIT_JOINED;
}

static pd_status insert_points(void *arg, pd_error *err)
{
    store_ctx *x = arg;
    for (size_t i = 0; i < x->n; i++) {
        pd_point_submit *s = &x->pts[i];
        if (!to_store(s)) continue;
        pd_job_row row;
        memset(&row, 0, sizeof row);
        pd_status rc = pd_job_new_id(s->job_id, err);
        if (rc) return rc;
        snprintf(row.id, sizeof row.id, "%s", s->job_id);
        row.kind = PD_JOB_POINT;
        row.state = PD_JOB_QUEUED;
        row.total = 1;
        snprintf(row.owner, sizeof row.owner, "%s", x->owner);
        row.lease_s = x->lease_s;
        if (!(row.spec = point_spec(&s->key, s->query_json))) return pd_fail(err, PD_ENOMEM, "out of memory");
        rc = pd_job_insert(x->c, &row, err);
        free(row.spec);
        if (rc) return rc;
    }
    return PD_OK;
}

static void store_points(pd_cache *c, pd_point_submit *pts, size_t n, const char *pool_owner, double lease_s)
{
    size_t todo = 0;
    for (size_t i = 0; i < n; i++)
        todo += to_store(&pts[i]);
    if (!todo) return;
    pd_error e = {{0}};
    pd_status rc = PD_EIO;
    int full = 0;
    if (pd_db_write_lock(PD_POOL_WRITE_WAIT_MS)) { /* this process's own writers: a long queue is overload */
        snprintf(e.msg, sizeof e.msg, "the daemon's writers are backed up");
    } else {
        store_ctx x = {c, pts, n, pool_owner, lease_s};
        rc = pd_cache_transaction(c, insert_points, &x, &e); /* one commit for a batch */
        full = rc && pd_cache_disk_full(c);
        pd_db_write_unlock();
    }
    if (rc == PD_OK) return;
    fprintf(stderr, "level=warn msg=job_insert points=%zu error=%s\n", todo, PD_LOGQ(e.msg));
    for (size_t i = 0; i < n; i++) {
        pd_point_submit *s = &pts[i];
        if (!to_store(s)) continue;
        s->outcome = PD_SUBMIT_UNSTORED;
        s->disk_full = full;
        s->job_id[0] = '\0';
        snprintf(s->error, sizeof s->error, "%s", e.msg);
    }
}

/* Link w to flight f (lock held) and suspend it before the lock is released, so no worker can wake it
 * first. The flight is referenced until pd_pool_waiter_finish. */
static void link_waiter(pd_pool *p, pd_flight *f, pd_waiter *w, double wait_s)
{
    f->refs++;
    p->waiter_refs++;
    pd_waiter_link(&p->waiters, w, f, now_s() + wait_s);
    pthread_cond_signal(&p->timer_cv);
}

pd_status pd_pool_submit(pd_pool *p, pd_cache *c, pd_point_submit *pts, size_t n, pd_waiter *w, double wait_s,
                         pd_error *err)
{
    pd_metrics *m = p->cfg.metrics;
    /* 1. Under the lock, no I/O: what each point would do (join a flight, queue a new one, or be refused). */
    pthread_mutex_lock(&p->mu);
    size_t fresh = 0;
    for (size_t i = 0; i < n; i++) {
        pd_point_submit *s = &pts[i];
        char ks[PD_CACHE_KEY_MAX];
        s->job_id[0] = '\0';
        s->error[0] = '\0';
        s->disk_full = 0;
        pd_cache_key_str(&s->key, ks, sizeof ks);
        if (atomic_load(&p->stopping)) {
            s->outcome = PD_SUBMIT_STOPPING;
        } else if (pd_flight_find(&p->table, ks)) {
            s->outcome = PD_SUBMIT_JOINED;
        } else if (p->q[Q_INTERACTIVE].n + fresh >= p->cfg.queue_limit) {
            s->outcome = PD_SUBMIT_FULL;
            if (m) atomic_fetch_add(&m->rejected_full, 1);
        } else {
            s->outcome = PD_SUBMIT_QUEUED;
            fresh++;
        }
    }
    pthread_mutex_unlock(&p->mu);
    /* 2. The job rows, outside the lock: a point is acknowledged only once its row is committed. */
    store_points(c, pts, n, p->owner, p->cfg.lease_s);
    /* 3. Under the lock again: each stored point gets its own job (its requester's handle: canceling it
     * drops only this interest), linked to the key's flight, new or shared. */
    pthread_mutex_lock(&p->mu);
    pd_flight *last = NULL;
    int queued_any = 0;
    for (size_t i = 0; i < n; i++) {
        pd_point_submit *s = &pts[i];
        char ks[PD_CACHE_KEY_MAX];
        last = NULL;
        if (s->outcome != PD_SUBMIT_QUEUED && s->outcome != PD_SUBMIT_JOINED) continue;
        if (atomic_load(&p->stopping)) { /* the row is stored: the job resumes after the restart */
            s->outcome = PD_SUBMIT_STOPPING;
            continue;
        }
        pd_cache_key_str(&s->key, ks, sizeof ks);
        pd_flight *f = pd_flight_find(&p->table, ks);
        if (f) {
            if ((f->queue == Q_BACKGROUND || f->queue == Q_FINER) && p->q[Q_INTERACTIVE].n < p->cfg.queue_limit) {
                dequeue(p, f); /* a person asked: ahead of the map */
                enqueue(p, f, Q_INTERACTIVE);
            }
            s->outcome = PD_SUBMIT_JOINED;
            if (m) atomic_fetch_add(&m->singleflight_joins, 1);
        } else if (!(f = pd_flight_new(&p->table, &s->key))) {
            s->outcome = PD_SUBMIT_ERROR;
            pd_fail(err, PD_ENOMEM, "out of memory queueing a solve");
            continue;
        } else {
            enqueue(p, f, Q_INTERACTIVE);
            s->outcome = PD_SUBMIT_QUEUED;
            queued_any = 1;
        }
        pd_job *j = job_new(p, s->job_id, PD_JOB_POINT, 1, 0);
        if (!j || link_job(f, j)) {
            if (j) {
                j->links = 1;
                job_release_link(p, j);
            }
            if (!f->jobs && !f->n_waiters && f->state == PD_JOB_QUEUED) {
                dequeue(p, f);
                table_remove(p, f);
            }
            s->outcome = PD_SUBMIT_ERROR;
            pd_fail(err, PD_ENOMEM, "out of memory queueing a job");
            continue;
        }
        last = f;
    }
    if (queued_any) pthread_cond_broadcast(&p->work_cv);
    if (w && n == 1 && last && wait_s > 0) {
        snprintf(w->job_id, sizeof w->job_id, "%s", pts[0].job_id);
        link_waiter(p, last, w, wait_s);
    }
    pthread_mutex_unlock(&p->mu);
    return PD_OK;
}

void pd_pool_waiter_finish(pd_pool *p, pd_waiter *w, pd_flight_outcome *out)
{
    memset(out, 0, sizeof *out);
    pthread_mutex_lock(&p->mu);
    pd_flight *f = w->flight;
    if (w->state == PD_WAIT_PENDING) pd_waiter_unlink(&p->waiters, w);
    if (f) {
        snprintf(out->job_id, sizeof out->job_id, "%s", w->job_id);
        out->state = w->canceled ? PD_JOB_CANCELED : f->state;
        out->progress = 1e-3 * atomic_load(&f->progress_pm);
        snprintf(out->error, sizeof out->error, "%s", f->error);
        if (out->state == PD_JOB_DONE) {
            out->result = f->result;
            out->result.energy_json = strdup(f->result.energy_json ? f->result.energy_json : "{}");
        }
        if (w->state == PD_WAIT_SHUTDOWN) {
            out->state = PD_JOB_QUEUED;
            snprintf(out->error, sizeof out->error, "the server is shutting down");
        }
        pd_flight_unref(f);
        p->waiter_refs--;
    }
    w->flight = NULL;
    pthread_mutex_unlock(&p->mu);
}

void pd_pool_waiter_abandon(pd_pool *p, pd_waiter *w)
{
    pd_flight_outcome o;
    if (!w->flight) return;
    pd_pool_waiter_finish(p, w, &o);
    pd_cache_result_free(&o.result);
}

/* Link the missing keys of a map job to flights (new ones in queue `which`; an interactive group also pulls
 * flights it shares out of the background queue, as a point submit does). */
static pd_status map_link(pd_pool *p, pd_job *j, const pd_cache_key *keys, const unsigned char *cached, size_t n,
                          int which, pd_error *err)
{
    for (size_t i = 0; i < n; i++) {
        if (cached[i]) continue;
        char ks[PD_CACHE_KEY_MAX];
        pd_cache_key_str(&keys[i], ks, sizeof ks);
        pd_flight *f = pd_flight_find(&p->table, ks);
        /* The same key twice in one group (a batch's exact and auto item on one point) is linked twice: the
         * job's total counts every entry, so each link counts one when the solve ends, or the job would stay
         * running one short of its total. */
        if (!f) {
            if (!(f = pd_flight_new(&p->table, &keys[i])))
                return pd_fail(err, PD_ENOMEM, "out of memory queueing a map");
            enqueue(p, f, which);
        } else if (f->queue != Q_NONE && which < f->queue) { /* the more urgent job pulls the shared flight up */
            dequeue(p, f);
            enqueue(p, f, which);
        }
        if (link_job(f, j)) return pd_fail(err, PD_ENOMEM, "out of memory queueing a map");
    }
    pthread_cond_broadcast(&p->work_cv);
    return PD_OK;
}

/* The queue of a job's priority (0 interactive, 1 background, 2 the finer mesh level). */
static int queue_of(int priority)
{
    return priority <= 0 ? Q_INTERACTIVE : priority == 1 ? Q_BACKGROUND : Q_FINER;
}

/* Which keys are cached already (c outside the lock). */
static pd_status plan(pd_cache *c, const pd_cache_key *keys, size_t n, unsigned char **cached, long *n_cached,
                      pd_error *err)
{
    *n_cached = 0;
    *cached = calloc(n ? n : 1, 1);
    if (!*cached) return pd_fail(err, PD_ENOMEM, "out of memory planning a map");
    for (size_t i = 0; i < n; i++) {
        pd_cache_result r;
        int found = 0;
        pd_status rc = pd_cache_get(c, &keys[i], &r, &found, err);
        if (rc) return rc;
        if (found) {
            (*cached)[i] = 1;
            (*n_cached)++;
            pd_cache_result_free(&r);
        }
    }
    return PD_OK;
}

/* A job over keys: at priority 1 or 2 a map job (background; 2 the finer mesh level's grid, below it), at 0 a
 * query job (interactive: the points answering one query, bounded by the queue). */
static pd_status submit_job(pd_pool *p, pd_cache *c, const pd_cache_key *keys, size_t n, const char *spec_json,
                            int priority, char job_id[PD_JOB_ID_LEN + 1], int *full, pd_error *err)
{
    unsigned char *cached = NULL;
    long n_cached = 0;
    if (full) *full = 0;
    pd_status rc = plan(c, keys, n, &cached, &n_cached, err);
    if (rc) goto out;
    if ((rc = pd_job_new_id(job_id, err))) goto out;
    pthread_mutex_lock(&p->mu);
    size_t fresh = 0; /* flights this group would add to the interactive queue */
    for (size_t i = 0; i < n; i++) {
        char ks[PD_CACHE_KEY_MAX];
        pd_cache_key_str(&keys[i], ks, sizeof ks);
        if (!cached[i] && !pd_flight_find(&p->table, ks)) fresh++;
    }
    if (atomic_load(&p->stopping)) {
        rc = pd_fail(err, PD_ECANCELED, "the server is shutting down");
    } else if (!priority && fresh && p->q[Q_INTERACTIVE].n + fresh > p->cfg.queue_limit) {
        if (full) *full = 1;
        if (p->cfg.metrics) atomic_fetch_add(&p->cfg.metrics->rejected_full, 1);
        rc = pd_fail(err, PD_ECANCELED, "the solver queue is full");
    }
    pthread_mutex_unlock(&p->mu);
    if (rc) goto out;
    /* The row first, outside the lock, on the caller's connection (issue 15: D1, D2): a failure (another
     * writer past the busy timeout, a full disk) answers an error and queues nothing. */
    pd_job_row row;
    memset(&row, 0, sizeof row);
    snprintf(row.id, sizeof row.id, "%s", job_id);
    row.kind = priority ? PD_JOB_MAP : PD_JOB_QUERY;
    row.priority = priority;
    row.state = (size_t)n_cached == n ? PD_JOB_DONE : PD_JOB_QUEUED;
    row.spec = (char *)spec_json;
    row.total = (long)n;
    row.done = n_cached;
    snprintf(row.owner, sizeof row.owner, "%s", p->owner);
    row.lease_s = p->cfg.lease_s;
    if (pd_db_write_lock(PD_POOL_WRITE_WAIT_MS)) {
        rc = pd_fail(err, PD_EIO, "the daemon's writers are backed up");
        goto out;
    }
    rc = pd_job_insert(c, &row, err);
    pd_db_write_unlock();
    if (rc) {
        fprintf(stderr, "level=warn msg=job_insert job=%s error=%s\n", PD_LOGQ(job_id), PD_LOGQ(err->msg));
        goto out;
    }
    if ((size_t)n_cached < n) {
        pthread_mutex_lock(&p->mu);
        pd_job *j = job_new(p, job_id, row.kind, (long)n, n_cached);
        if (!j)
            rc = pd_fail(err, PD_ENOMEM, "out of memory queueing a job");
        else {
            j->links = 1;
            rc = map_link(p, j, keys, cached, n, queue_of(priority), err);
            job_release_link(p, j);
        }
        pthread_mutex_unlock(&p->mu);
    }
out:
    free(cached);
    return rc;
}

pd_status pd_pool_submit_map(pd_pool *p, pd_cache *c, const pd_cache_key *keys, size_t n, const char *spec_json,
                             char job_id[PD_JOB_ID_LEN + 1], pd_error *err)
{
    return submit_job(p, c, keys, n, spec_json, 1, job_id, NULL, err);
}

pd_status pd_pool_submit_finer_map(pd_pool *p, pd_cache *c, const pd_cache_key *keys, size_t n, const char *spec_json,
                                   char job_id[PD_JOB_ID_LEN + 1], pd_error *err)
{
    return submit_job(p, c, keys, n, spec_json, 2, job_id, NULL, err);
}

pd_status pd_pool_submit_group(pd_pool *p, pd_cache *c, const pd_cache_key *keys, size_t n, const char *spec_json,
                               char job_id[PD_JOB_ID_LEN + 1], int *full, pd_error *err)
{
    return submit_job(p, c, keys, n, spec_json, 0, job_id, full, err);
}

int pd_pool_wait_key(pd_pool *p, const pd_cache_key *k, pd_waiter *w, double wait_s)
{
    char ks[PD_CACHE_KEY_MAX];
    pd_cache_key_str(k, ks, sizeof ks);
    pthread_mutex_lock(&p->mu);
    pd_flight *f = atomic_load(&p->stopping) || wait_s <= 0 ? NULL : pd_flight_find(&p->table, ks);
    if (f) link_waiter(p, f, w, wait_s);
    pthread_mutex_unlock(&p->mu);
    return f != NULL;
}

/* Queue the claimed rows' missing points (jobs already live here are left alone). */
static pd_status resume_rows(pd_pool *p, pd_cache *c, pd_job_row *rows, size_t n, size_t *resumed, pd_error *err)
{
    pd_status rc = PD_OK;
    for (size_t i = 0; rc == PD_OK && i < n; i++) {
        pd_cache_key *keys = NULL;
        size_t nk = 0;
        unsigned char *cached = NULL;
        long n_cached = 0;
        pd_error e2;
        if (pd_job_spec_keys(rows[i].spec, &keys, &nk, &e2) || nk == 0 || plan(c, keys, nk, &cached, &n_cached, &e2)) {
            fprintf(stderr, "level=error msg=job_resume job=%s error=%s\n", PD_LOGQ(rows[i].id), PD_LOGQ(e2.msg));
            pd_db_write_lock(-1);
            pd_job_progress(c, rows[i].id, rows[i].done, rows[i].failed, PD_JOB_FAILED, "cannot resume", &e2);
            pd_db_write_unlock();
        } else if ((size_t)n_cached == nk) {
            pd_db_write_lock(-1);
            rc = pd_job_progress(c, rows[i].id, n_cached, 0, PD_JOB_DONE, NULL, err);
            pd_db_write_unlock();
        } else {
            pthread_mutex_lock(&p->mu);
            if (job_find(p, rows[i].id)) { /* live here already (its lease had lapsed): nothing to resume */
                pthread_mutex_unlock(&p->mu);
                free(keys);
                free(cached);
                continue;
            }
            pd_job *j = job_new(p, rows[i].id, rows[i].kind, (long)nk, n_cached);
            if (!j)
                rc = pd_fail(err, PD_ENOMEM, "out of memory resuming jobs");
            else if (rows[i].kind == PD_JOB_POINT) {
                char ks[PD_CACHE_KEY_MAX];
                pd_cache_key_str(&keys[0], ks, sizeof ks);
                pd_flight *f = pd_flight_find(&p->table, ks);
                if (!f && (f = pd_flight_new(&p->table, &keys[0]))) enqueue(p, f, Q_INTERACTIVE);
                if (!f || link_job(f, j)) rc = pd_fail(err, PD_ENOMEM, "out of memory resuming jobs");

                pthread_cond_broadcast(&p->work_cv);
            } else {
                j->links = 1;
                rc = map_link(p, j, keys, cached, nk, queue_of(rows[i].priority), err);
                job_release_link(p, j);
            }
            pthread_mutex_unlock(&p->mu);
            fprintf(stderr, "level=info msg=job_resumed job=%s kind=%s total=%zu done=%ld\n", PD_LOGQ(rows[i].id),
                    pd_job_kind_str(rows[i].kind), nk, n_cached);
            (*resumed)++;
        }
        free(keys);
        free(cached);
    }
    return rc;
}

pd_status pd_pool_resume_jobs(pd_pool *p, pd_cache *c, size_t *resumed, pd_error *err)
{
    pd_job_row *rows = NULL;
    size_t n = 0;
    *resumed = 0;
    /* only what nobody holds: another live daemon on this file keeps its own jobs (D6) */
    pd_db_write_lock(-1);
    pd_status rc = pd_job_claim_orphans(c, p->owner, p->cfg.lease_s, &rows, &n, err);
    pd_db_write_unlock();
    if (rc == PD_OK) rc = resume_rows(p, c, rows, n, resumed, err);
    for (size_t i = 0; i < n; i++)
        pd_job_row_free(&rows[i]);
    free(rows);
    return rc;
}

/* The lease thread (D6), on its own connection and never under mu while it does I/O: every lease_s / 3 it
 * renews this instance's leases, applies cancels that another instance wrote into this instance's jobs, and
 * takes over the unfinished jobs of instances that are gone. */
static void *lease_main(void *arg)
{
    pd_pool *p = arg;
    pthread_mutex_lock(&p->mu);
    while (!atomic_load(&p->stopping)) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        double wait = p->cfg.lease_s / 3;
        ts.tv_sec += (time_t)wait;
        ts.tv_nsec += (long)((wait - floor(wait)) * 1e9);
        if (ts.tv_nsec >= 1000000000L) {
            ts.tv_sec++;
            ts.tv_nsec -= 1000000000L;
        }
        pthread_cond_timedwait(&p->lease_cv, &p->mu, &ts);
        if (atomic_load(&p->stopping)) break;
        pthread_mutex_unlock(&p->mu);
        pd_error e = {{0}};
        char ids[64][PD_JOB_ID_LEN + 1];
        size_t n_ids = 0, resumed = 0, n = 0;
        pd_job_row *rows = NULL;
        pd_db_write_lock(-1);
        pd_status r1 = pd_job_leases_renew(p->lease_db, p->owner, p->cfg.lease_s, &e);
        pd_status r2 = pd_job_canceled_for(p->lease_db, p->owner, ids, 64, &n_ids, &e);
        pd_status r3 = pd_job_claim_orphans(p->lease_db, p->owner, p->cfg.lease_s, &rows, &n, &e);
        pd_db_write_unlock();
        if (r1) fprintf(stderr, "level=warn msg=lease_renewal error=%s\n", PD_LOGQ(e.msg));
        if (r2 == PD_OK)
            for (size_t i = 0; i < n_ids; i++)
                if (pd_pool_cancel(p, ids[i], &e) == PD_OK)
                    fprintf(stderr, "level=info msg=job_canceled job=%s by=another_instance\n", PD_LOGQ(ids[i]));
        if (r3 == PD_OK && n) {
            resume_rows(p, p->lease_db, rows, n, &resumed, &e);
            fprintf(stderr, "level=info msg=jobs_taken_over count=%zu\n", resumed);
        }
        for (size_t i = 0; i < n; i++)
            pd_job_row_free(&rows[i]);
        free(rows);
        /* Rows this instance holds (and renews) that no live job backs and nobody has written for a lease:
         * a row whose last write failed, or any count that went astray, would stay unfinished for as long as
         * this daemon lives. Requeue them: cached points count as done (resume_rows leaves live jobs alone;
         * the idle time keeps off a row just inserted whose job is being linked). */
        rows = NULL;
        n = resumed = 0;
        pd_db_write_lock(-1);
        pd_status r4 = pd_job_owned_stale(p->lease_db, p->owner, p->cfg.lease_s, &rows, &n, &e);
        pd_db_write_unlock();
        size_t orphaned = 0; /* the rows no live job backs, moved to the front */
        pthread_mutex_lock(&p->mu);
        for (size_t i = 0; r4 == PD_OK && i < n; i++)
            if (!job_find(p, rows[i].id)) {
                pd_job_row tmp = rows[orphaned];
                rows[orphaned++] = rows[i];
                rows[i] = tmp;
            }
        pthread_mutex_unlock(&p->mu);
        if (orphaned) {
            fprintf(stderr, "level=warn msg=jobs_requeued count=%zu reason=no_live_job\n", orphaned);
            resume_rows(p, p->lease_db, rows, orphaned, &resumed, &e);
        }
        for (size_t i = 0; i < n; i++)
            pd_job_row_free(&rows[i]);
        free(rows);
        pthread_mutex_lock(&p->mu);
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

int pd_pool_job_live(pd_pool *p, const char *id, pd_job_row *row, double *progress)
{
    pthread_mutex_lock(&p->mu);
    pd_job *j = job_find(p, id);
    /* A final row (a cancel another instance wrote) is the answer as it stands. */
    if (j && (row->state == PD_JOB_DONE || row->state == PD_JOB_FAILED || row->state == PD_JOB_CANCELED)) j = NULL;
    if (j) {
        /* A job whose work is complete here but whose row is not written yet is still running to a client:
         * done or failed is shown only once the row says so, so a DELETE in between is refused like one after. */
        row->state = j->state == PD_JOB_DONE || j->state == PD_JOB_FAILED ? PD_JOB_RUNNING : j->state;
        row->done = j->done;
        row->failed = j->failed;
        row->total = j->total;
        *progress = j->total ? (double)(j->done + j->failed) / (double)j->total : 0;
        if (j->kind == PD_JOB_POINT && j->state == PD_JOB_QUEUED) *progress = 0;
        for (int h = 0; j->kind == PD_JOB_POINT && h < PD_FLIGHT_TABLE_SIZE; h++)
            for (pd_flight *f = p->table.slot[h]; f; f = f->hnext)
                if (pd_flight_has_job(f, j)) {
                    *progress = 1e-3 * atomic_load(&f->progress_pm);
                    if (f->state == PD_JOB_RUNNING) row->state = PD_JOB_RUNNING;
                }
        if (j->kind != PD_JOB_POINT && row->state == PD_JOB_QUEUED && j->done > 0) row->state = PD_JOB_RUNNING;
    }
    pthread_mutex_unlock(&p->mu);
    return j != NULL;
}

int pd_pool_job_complete(pd_pool *p, const char *id)
{
    pthread_mutex_lock(&p->mu);
    pd_job *j = job_find(p, id);
    int complete = j && (j->state == PD_JOB_DONE || j->state == PD_JOB_FAILED);
    pthread_mutex_unlock(&p->mu);
    return complete;
}

pd_status pd_pool_cancel(pd_pool *p, const char *id, pd_error *err)
{
    pd_wake wakes[PD_WAKE_BATCH];
    size_t n_wakes;
    pthread_mutex_lock(&p->mu);
    pd_job *j = job_find(p, id);
    if (!j) {
        pthread_mutex_unlock(&p->mu);
        return pd_fail(err, PD_ENOTFOUND, "job %s is not queued or running", id);
    }
    j->state = PD_JOB_CANCELED;
    /* The waiters that asked through this job get their answer now, all of them (a batch at a time, woken
     * outside the lock); waiters of other jobs on the same flights keep waiting. */
    while ((n_wakes = take_waiters(p, NULL, id, PD_WAIT_DONE, wakes)) > 0) {
        pthread_mutex_unlock(&p->mu);
        pd_waiter_wake_all(wakes, n_wakes);
        pthread_mutex_lock(&p->mu);
        if (!(j = job_find(p, id))) { /* finished meanwhile */
            pthread_mutex_unlock(&p->mu);
            return PD_OK;
        }
    }
    /* Hold the job while its links go, so it is freed once, at the end. */
    j->links++;
    for (int h = 0; h < PD_FLIGHT_TABLE_SIZE; h++) {
        for (pd_flight *f = p->table.slot[h], *nx; f; f = nx) {
            nx = f->hnext;
            if (!pd_flight_has_job(f, j)) continue;
            for (pd_flight_job **pl = &f->jobs; *pl;) /* every link: a key twice in a group has two */
                if ((*pl)->job == j) {
                    pd_flight_job *dead = *pl;
                    *pl = dead->next;
                    free(dead);
                    j->links--;
                } else {
                    pl = &(*pl)->next;
                }
            /* a solve stops only when nobody needs it: no other job and no waiter on its key */
            if (f->jobs || f->n_waiters) continue;
            if (f->state == PD_JOB_RUNNING) {
                atomic_store(&f->cancel, 1); /* the worker stops it at the next progress call */
                table_remove(p, f);
            } else {
                dequeue(p, f);
                f->state = PD_JOB_CANCELED;
                snprintf(f->error, sizeof f->error, "canceled");
                table_remove(p, f);
            }
        }
    }
    job_release_link(p, j);
    pthread_mutex_unlock(&p->mu);
    return PD_OK;
}
