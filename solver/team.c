/* team.c — a fixed team of worker threads over index chunks (team.h): a generation counter under one mutex
 * starts a run, an atomic counter hands out the chunks, the last worker out signals the caller. */
#include "polydep/team.h"
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>

struct pd_team {
    int threads;
    pthread_t tid[PD_TEAM_MAX];
    pthread_mutex_t lock;
    pthread_cond_t start, done;
    unsigned long generation; /* moves once per run; workers wait for it to change */
    int busy;                 /* workers still in the current run */
    int quit;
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
    pthread_mutex_lock(&t->lock);
    for (;;) {
        while (!t->quit && t->generation == seen)
            pthread_cond_wait(&t->start, &t->lock);
        if (t->quit) break;
        seen = t->generation;
        pthread_mutex_unlock(&t->lock);
        run_chunks(t, a.slot);
        pthread_mutex_lock(&t->lock);
        if (--t->busy == 0) pthread_cond_signal(&t->done);
    }
    pthread_mutex_unlock(&t->lock);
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
    t->quit = 1;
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
    pthread_mutex_lock(&t->lock);
    t->n = n;
    t->chunk = chunk ? chunk : 1;
    t->fn = fn;
    t->ctx = ctx;
    atomic_store_explicit(&t->next, 0, memory_order_relaxed);
    t->busy = t->threads - 1;
    t->generation++;
    pthread_cond_broadcast(&t->start);
    pthread_mutex_unlock(&t->lock);
    run_chunks(t, 0);
    pthread_mutex_lock(&t->lock);
    while (t->busy > 0)
        pthread_cond_wait(&t->done, &t->lock);
    pthread_mutex_unlock(&t->lock);
}
