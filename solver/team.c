/* team.c — a fixed team of worker threads over index chunks (team.h): a generation counter starts a run, an
 * atomic counter hands out the chunks, a count of busy workers tells the caller when the run is over. A run is
 * one time step's element loop (about 0.2-0.5 ms on two threads), short next to a sleeping thread's wake-up on a
 * virtual machine, so both sides spin on the atomics for a bounded time (SPIN_NS, 1 ms: longer than a step, so a
 * solve's workers do not sleep between its steps) before they block on the mutex and condition variables; a team
 * left idle (the solve over) sleeps after that time. */
#include "polydep/team.h"
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>

struct pd_team {
    int threads;
    pthread_t tid[PD_TEAM_MAX];
    pthread_mutex_t lock;
    pthread_cond_t start, done;
    atomic_ulong generation; /* moves once per run (under lock); workers wait for it to change */
    atomic_int busy;         /* workers still in the current run */
    atomic_int quit;
    /* the current run */
    size_t n, chunk;
    pd_team_fn fn;
    void *ctx;
    atomic_size_t next; /* first index of the next chunk to hand out */
};

typedef struct team_arg {
    pd_team *t;
    int slot;
} team_arg;

/* How long a waiting side spins before it blocks, checked by the clock every SPIN_CHECK pauses: a bound in time,
 * since a pause instruction takes from a few to some 150 cycles depending on the processor. */
enum { SPIN_NS = 1000000, SPIN_CHECK = 64 };

static inline void spin_pause(void)
{
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
}

static long long mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* The two conditions the sides wait for: a worker, a new run (the generation moved from `seen`) or quit; the
 * caller, the end of its run (no worker busy). */
static int run_started(const pd_team *t, unsigned long seen)
{
    return atomic_load_explicit(&t->generation, memory_order_acquire) != seen ||
           atomic_load_explicit(&t->quit, memory_order_relaxed);
}

static int run_over(const pd_team *t, unsigned long unused)
{
    (void)unused;
    return atomic_load_explicit(&t->busy, memory_order_acquire) == 0;
}

/* Spin until ready(t, arg); 1 once it holds, 0 if SPIN_NS ran out first. */
static int spin_until(const pd_team *t, int (*ready)(const pd_team *, unsigned long), unsigned long arg)
{
    long long end = mono_ns() + SPIN_NS;
    for (int i = 1;; i++) {
        if (ready(t, arg)) return 1;
        spin_pause();
        if (i % SPIN_CHECK == 0 && mono_ns() > end) return 0;
    }
}

static void run_chunks(pd_team *t, int slot)
{
    for (;;) {
        size_t b = atomic_fetch_add_explicit(&t->next, t->chunk, memory_order_relaxed);
        if (b >= t->n) return;
        size_t e = b + t->chunk < t->n ? b + t->chunk : t->n;
        t->fn(t->ctx, b, e, slot);
    }
}

static void *team_worker(void *arg)
{
    team_arg a = *(team_arg *)arg;
    free(arg);
    pd_team *t = a.t;
    unsigned long seen = 0;
    for (;;) {
        if (!spin_until(t, run_started, seen)) {
            pthread_mutex_lock(&t->lock);
            while (!atomic_load(&t->quit) && atomic_load(&t->generation) == seen)
                pthread_cond_wait(&t->start, &t->lock);
            pthread_mutex_unlock(&t->lock);
        }
        if (atomic_load(&t->quit)) break;
        /* acquire: the run's n, chunk, fn and ctx were written before the generation moved */
        seen = atomic_load_explicit(&t->generation, memory_order_acquire);
        run_chunks(t, a.slot);
        /* release: this worker's results are visible to the caller that sees busy reach 0 */
        if (atomic_fetch_sub_explicit(&t->busy, 1, memory_order_acq_rel) == 1) {
            pthread_mutex_lock(&t->lock); /* the caller checks busy under the lock before it waits */
            pthread_cond_signal(&t->done);
            pthread_mutex_unlock(&t->lock);
        }
    }
    return NULL;
}

pd_status pd_team_create(int threads, pd_team **out, pd_error *err)
{
    *out = NULL;
    if (threads < 1 || threads > PD_TEAM_MAX)
        return pd_fail(err, PD_EINVAL, "team: threads must be 1..%d, got %d", PD_TEAM_MAX, threads);
    pd_team *t = calloc(1, sizeof *t);
    if (!t) return pd_fail(err, PD_ENOMEM, "team: out of memory");
    t->threads = 1;
    pthread_mutex_init(&t->lock, NULL);
    pthread_cond_init(&t->start, NULL);
    pthread_cond_init(&t->done, NULL);
    atomic_init(&t->next, 0);
    atomic_init(&t->generation, 0);
    atomic_init(&t->busy, 0);
    atomic_init(&t->quit, 0);
    for (int i = 1; i < threads; i++) {
        team_arg *a = malloc(sizeof *a);
        if (!a) {
            pd_team_destroy(t);
            return pd_fail(err, PD_ENOMEM, "team: out of memory for thread %d", i);
        }
        a->t = t;
        a->slot = i;
        if (pthread_create(&t->tid[i], NULL, team_worker, a)) {
            free(a);
            pd_team_destroy(t);
            return pd_fail(err, PD_ENOMEM, "team: could not start thread %d of %d", i + 1, threads);
        }
        t->threads++;
    }
    *out = t;
    return PD_OK;
}

void pd_team_destroy(pd_team *t)
{
    if (!t) return;
    pthread_mutex_lock(&t->lock);
    atomic_store(&t->quit, 1);
    pthread_cond_broadcast(&t->start);
    pthread_mutex_unlock(&t->lock);
    for (int i = 1; i < t->threads; i++)
        pthread_join(t->tid[i], NULL);
    pthread_cond_destroy(&t->start);
    pthread_cond_destroy(&t->done);
    pthread_mutex_destroy(&t->lock);
    free(t);
}

int pd_team_threads(const pd_team *t)
{
    return t ? t->threads : 1;
}

void pd_team_run(pd_team *t, size_t n, size_t chunk, pd_team_fn fn, void *ctx)
{
    if (!n) return;
    if (!t || t->threads == 1 || n <= chunk) {
        fn(ctx, 0, n, 0);
        return;
    }
    t->n = n; /* no worker reads these until the generation moves */
    t->chunk = chunk ? chunk : 1;
    t->fn = fn;
    t->ctx = ctx;
    atomic_store_explicit(&t->next, 0, memory_order_relaxed);
    atomic_store_explicit(&t->busy, t->threads - 1, memory_order_relaxed);
    pthread_mutex_lock(&t->lock); /* a worker about to block checks the generation under the lock */
    atomic_fetch_add_explicit(&t->generation, 1, memory_order_release);
    pthread_cond_broadcast(&t->start);
    pthread_mutex_unlock(&t->lock);
    run_chunks(t, 0);
    if (spin_until(t, run_over, 0)) return;
    pthread_mutex_lock(&t->lock);
    while (atomic_load_explicit(&t->busy, memory_order_acquire) > 0)
        pthread_cond_wait(&t->done, &t->lock);
    pthread_mutex_unlock(&t->lock);
}
