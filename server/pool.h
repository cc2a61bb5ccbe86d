/* pool.h — the solver worker pool: bounded queues, single-flight, jobs in memory, waiting requests.
 *
 * A "flight" is one solve of one cache key. Identical in-flight keys share one flight (Go's
 * golang.org/x/sync/singleflight). Flights wait in three queues: interactive (prediction misses, bounded: a full
 * queue is refused, the caller answers 503), background (map precomputation, bounded only by the map
 * size limit) and finer (a map's grid at the next finer mesh level); a worker takes interactive first, then
 * background, then finer, and a more urgent job for a key that waits in a lower queue moves it up. Each flight counts
 * towards the jobs linked to it (its point job, the map jobs whose grid holds it); a job's progress is written to the
 * jobs table after the result is in the cache, so a job never reports a point done that is not stored.
 *
 * HTTP threads never block on a solve: a request that wants to wait registers a pd_waiter (waiter.h), whose
 * suspend and wake callbacks the HTTP layer implements; the pool suspends it when it links it, and the
 * worker (on completion), the timer thread (at the wait limit), a cancel or shutdown wakes it. The pool
 * knows no HTTP. The pieces: single-flight (flight.h), the waiters (waiter.h), and the threads, queues and
 * live jobs (pool.c).
 * One mutex guards all of this, and no SQLite call is made under it (issue 15: D1): job rows are written
 * before the lock is taken, on the caller's connection, whose busy timeout bounds the wait (short on HTTP
 * threads), and a point is acknowledged only once its row is committed (D2).
 *
 * Every request that queues or joins a point gets a job of its own (D4): its id is that requester's
 * handle. Canceling it drops that interest only; the flight is canceled when no job and no waiter needs
 * it any more. */
#ifndef PD_POOL_H
#define PD_POOL_H
#include <stddef.h>
#include "cache.h"
#include "jobs.h"
#include "metrics.h"
#include "waiter.h"

typedef struct pd_pool pd_pool;

/* The solve: fill out for key k on `threads` threads (1..PD_TEAM_MAX; the result must not depend on it: the
 * cache key has no thread count). progress(ctx, fraction) returns non-zero to cancel. */
typedef pd_status (*pd_solve_fn)(void *solver_ctx, const pd_cache_key *k, int threads, int (*progress)(void *, double),
                                 void *progress_ctx, pd_cache_result *out, pd_error *err);

typedef struct pd_pool_config {
    const char *db_path;
    int workers;
    size_t queue_limit; /* interactive flights waiting at most */
    pd_solve_fn solve;
    void *solver_ctx;
    pd_metrics *metrics;
    /* Several daemons on one file (issue 15: D6): jobs carry this instance as owner with a lease of lease_s
     * (renewed every lease_s / 3 by the pool's lease thread, which also takes over jobs whose owner is gone
     * and applies cancels written by other instances); a solve is claimed per key first, so no key is
     * solved by two instances. NULL / 0: pd_job_instance_id(), 30 s. */
    const char *owner;
    double lease_s;
    /* An interactive solve that a worker takes while every other worker is idle and every queue empty borrows
     * the idle workers' cores: it runs on up to solve_threads threads (0: one per worker; 1: never borrow), and
     * until it returns the pool counts those cores busy, so no other solve starts on them (queued work waits
     * for it; nothing is dropped). */
    int solve_threads;
} pd_pool_config;

/* What a finished (or timed-out) wait saw. */
typedef struct pd_flight_outcome {
    pd_job_state state;     /* done, failed, canceled, or queued/running when the wait timed out */
    pd_cache_result result; /* when done; free with pd_cache_result_free */
    char job_id[PD_JOB_ID_LEN + 1];
    char error[256];
    double progress;
} pd_flight_outcome;

/* One point to submit (predict miss). query_json is stored in the job's spec (may be NULL). */
typedef struct pd_point_submit {
    pd_cache_key key;
    const char *query_json;
    /* results: */
    enum {
        PD_SUBMIT_QUEUED,
        PD_SUBMIT_JOINED,
        PD_SUBMIT_FULL,
        PD_SUBMIT_STOPPING,
        PD_SUBMIT_ERROR,
        PD_SUBMIT_UNSTORED /* the job row could not be committed (busy past the timeout, disk full): nothing queued */
    } outcome;
    char job_id[PD_JOB_ID_LEN + 1]; /* this requester's own job */
    int disk_full;                  /* PD_SUBMIT_UNSTORED because the disk is full (507) */
    char error[256];                /* PD_SUBMIT_UNSTORED: SQLite's message */
} pd_point_submit;

pd_status pd_pool_start(const pd_pool_config *cfg, pd_pool **out, pd_error *err);
/* Refuse new work, wake every waiter with PD_WAIT_SHUTDOWN, cancel running solves (their jobs stay
 * queued in the database and resume on the next start), join the threads. Safe to call twice. */
void pd_pool_shutdown(pd_pool *p);
/* Number of waiters linked and not yet finished (shutdown waits for them to be answered). */
int pd_pool_waiters(pd_pool *p);
void pd_pool_free(pd_pool *p);

/* Queue misses (HTTP thread). Writes a point job per point (one transaction on c, outside the lock), then
 * creates flights or joins flights already in flight. When w is non-NULL (n must be 1; its suspend and wake
 * set) and the point is queued or joined, the waiter is linked and suspended before the pool lock is
 * released; wait_s bounds the wait. */
pd_status pd_pool_submit(pd_pool *p, pd_cache *c, pd_point_submit *pts, size_t n, pd_waiter *w, double wait_s,
                         pd_error *err);
/* After the waiter was woken: what happened, and drop the waiter's reference. */
void pd_pool_waiter_finish(pd_pool *p, pd_waiter *w, pd_flight_outcome *out);
/* Drop a waiter that never got to finish (request torn down). */
void pd_pool_waiter_abandon(pd_pool *p, pd_waiter *w);

/* Start a map job over these keys (all of one substrate and mesh). Cached keys count as done at once.
 * The job row is written on c (the caller's connection) before anything is queued, outside the pool lock;
 * PD_EIO when it cannot be (busy past c's timeout, disk full): nothing is queued. */
pd_status pd_pool_submit_map(pd_pool *p, pd_cache *c, const pd_cache_key *keys, size_t n, const char *spec_json,
                             char job_id[PD_JOB_ID_LEN + 1], pd_error *err);

/* The same for the grid of a map job at the next finer mesh level (issue 16, 3a): job priority 2, a queue a
 * worker takes only when the interactive and background queues are empty. */
pd_status pd_pool_submit_finer_map(pd_pool *p, pd_cache *c, const pd_cache_key *keys, size_t n, const char *spec_json,
                                   char job_id[PD_JOB_ID_LEN + 1], pd_error *err);

/* A query job: the points answering one interactive query (a powder: several diameters and velocities; a
 * batch's misses; a critical-velocity search): like a map job (spec_json names the keys, as "points") but of
 * kind 'query' and at interactive priority, bounded by the interactive queue (*full = 1 and an error when the new
 * flights do not fit). Flights already in flight are shared (single-flight); cached keys count as done at once. */
pd_status pd_pool_submit_group(pd_pool *p, pd_cache *c, const pd_cache_key *keys, size_t n, const char *spec_json,
                               char job_id[PD_JOB_ID_LEN + 1], int *full, pd_error *err);
/* Wait (suspending w, up to wait_s) for the flight of key k, if one is queued or running: 1 when the
 * waiter was linked (finish it with pd_pool_waiter_finish after the wake), 0 when there is none. */
int pd_pool_wait_key(pd_pool *p, const pd_cache_key *k, pd_waiter *w, double wait_s);

/* Requeue the unfinished jobs found in the database (at start, before serving). */
pd_status pd_pool_resume_jobs(pd_pool *p, pd_cache *c, size_t *resumed, pd_error *err);

/* Live state of a job still in memory: 1 and *row overlaid (state, done, failed, progress) if active. */
int pd_pool_job_live(pd_pool *p, const char *id, pd_job_row *row, double *progress);

/* 1 when job id's work is complete here (done or failed in memory) while its row may not say so yet: a
 * cancel then is too late (call under pd_db_write_lock, which the row's writer holds). */
int pd_pool_job_complete(pd_pool *p, const char *id);
/* Cancel in memory (the caller marks the row canceled first): the job's waiters are answered, queued
 * flights that no other job or waiter needs are dropped, running ones asked to stop. No SQLite I/O.
 * PD_ENOTFOUND if the job is not active in memory (it may be finished). */
pd_status pd_pool_cancel(pd_pool *p, const char *id, pd_error *err);

#endif
