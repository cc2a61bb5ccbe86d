/* flight.h — the pool's single-flight table (Go's golang.org/x/sync/singleflight): one flight per cache key
 * while it is queued or running, so identical queries share one solve. Internal to the pool (pool.c,
 * waiter.c); the caller holds the pool's lock for every call.
 *
 * A flight is referenced by the table, by a running worker and by each waiter (waiter.h); it is freed when
 * the last reference goes. Its list of jobs names the jobs (pool.c) that count it. */
#ifndef PD_FLIGHT_H
#define PD_FLIGHT_H
#include <stdatomic.h>
#include "cache.h"
#include "jobs.h"

#define PD_FLIGHT_TABLE_SIZE 4096 /* hash chains; flights in flight at once are at most the queues' size */

struct pd_job;

/* One link from a flight to a job that counts it. */
typedef struct pd_flight_job {
    struct pd_job *job;
    struct pd_flight_job *next;
} pd_flight_job;

typedef struct pd_flight {
    struct pd_flight *hnext; /* table chain */
    struct pd_flight *qprev, *qnext;
    int queue; /* which queue of the pool while queued, 0 when none */
    char key_str[PD_CACHE_KEY_MAX];
    pd_cache_key key;
    pd_job_state state;
    int refs;
    int in_table;
    pd_flight_job *jobs;
    int n_waiters; /* pending waiters linked to this flight (waiter.c keeps the count) */
    atomic_int cancel;
    atomic_int progress_pm; /* permille of the solve done */
    int aborted;            /* stopped by shutdown: its jobs stay queued */
    pd_cache_result result; /* when done */
    char error[256];
} pd_flight;

typedef struct pd_flight_table {
    pd_flight *slot[PD_FLIGHT_TABLE_SIZE];
} pd_flight_table;

/* The flight of key_str (pd_cache_key_str), or NULL. */
pd_flight *pd_flight_find(pd_flight_table *t, const char *key_str);
/* A new queued flight for k in the table (the table's reference); NULL when out of memory. */
pd_flight *pd_flight_new(pd_flight_table *t, const pd_cache_key *k);
/* Drop one reference; the last frees the flight, its job links and its result. */
void pd_flight_unref(pd_flight *f);
/* Take f out of the table (new submits make a new flight) and drop the table's reference. */
void pd_flight_remove(pd_flight_table *t, pd_flight *f);
/* 1 when job j counts flight f. */
int pd_flight_has_job(const pd_flight *f, const struct pd_job *j);

#endif
