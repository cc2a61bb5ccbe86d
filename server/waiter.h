/* waiter.h — a request waiting for a flight of the worker pool (pool.h), as the pool sees it: a deadline, a
 * state, the job it asked through, and two callbacks that the HTTP layer implements (http.h: pd_http_waiter
 * suspends and resumes the libmicrohttpd connection). The pool knows nothing else of the request.
 *
 * Contract: the pool calls suspend(ctx) once, with its lock held, before the call that linked the waiter
 * returns, so no worker can wake it first; it calls wake(ctx) once, without its lock, from a worker (the
 * flight finished), the timer thread (the deadline passed), a cancel or shutdown. After the wake the request
 * calls pd_pool_waiter_finish (or pd_pool_waiter_abandon when it is torn down), which drops the pool's hold.
 *
 * The list functions below keep the pool's list of pending waiters; the caller holds the pool's lock. */
#ifndef PD_WAITER_H
#define PD_WAITER_H
#include <stddef.h>
#include "jobs.h"

struct pd_flight;

typedef enum pd_wait_state { PD_WAIT_PENDING, PD_WAIT_DONE, PD_WAIT_TIMEOUT, PD_WAIT_SHUTDOWN } pd_wait_state;

/* Lives inside the request; the pool links it while pending. */
typedef struct pd_waiter {
    struct pd_waiter *prev, *next;
    struct pd_flight *flight;       /* referenced until pd_pool_waiter_finish */
    char job_id[PD_JOB_ID_LEN + 1]; /* the requester's own job ("" when waiting on a key) */
    int canceled;                   /* woken because that job was canceled */
    void (*suspend)(void *ctx);     /* set by the HTTP layer (pd_http_waiter) */
    void (*wake)(void *ctx);
    void *ctx;
    double deadline_s; /* monotonic clock (clock.h) */
    pd_wait_state state;
} pd_waiter;

/* A wake to run once the lock is released (taken under the lock: the waiter may be gone after it). */
typedef struct pd_wake {
    void (*wake)(void *ctx);
    void *ctx;
} pd_wake;

/* Wakes taken at most per pass; the pool loops, releasing its lock between passes. */
#define PD_WAKE_BATCH 64

/* Put w at the head of *list, waiting for f until deadline_s, and suspend it. */
void pd_waiter_link(pd_waiter **list, pd_waiter *w, struct pd_flight *f, double deadline_s);
void pd_waiter_unlink(pd_waiter **list, pd_waiter *w);
/* Unlink up to max pending waiters of flight f (any flight when NULL) and of job job_id (any when NULL; the
 * waiters taken are marked canceled) with state st; their wakes into out. Returns how many. */
size_t pd_waiter_take(pd_waiter **list, const struct pd_flight *f, const char *job_id, pd_wait_state st, pd_wake *out,
                      size_t max);
/* Unlink up to max waiters whose deadline is at or before now_s (state PD_WAIT_TIMEOUT), their wakes into
 * out; *next_s is lowered to the earliest deadline still pending. */
size_t pd_waiter_expire(pd_waiter **list, double now_s, pd_wake *out, size_t max, double *next_s);
/* Run the wakes (without the pool's lock: the HTTP layer takes its own). */
void pd_waiter_wake_all(const pd_wake *w, size_t n);

#endif
