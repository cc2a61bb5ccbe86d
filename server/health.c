/* health.c — storage probes (health.h). */
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <time.h>
#include <unistd.h>
#include "logfmt.h"
#include "cache.h"
#include "db.h"
#include "health.h"
#include "jobs.h"

struct pd_health {
    char db_path[1024], wal_path[1040], probe_path[1040], dir[1024];
    double interval_s;
    double retention_s, last_sweep_s;
    long retention_max;
    struct stat db_st, wal_st;
    int have_wal;
    int sticky; /* quick_check failed or the WAL was lost: stays unready until restart */
    atomic_int ok;
    pthread_mutex_t mu; /* guards reason, stop; held for no I/O */
    pthread_cond_t cv;
    char reason[512];
    int stop;
    pthread_t thread;
    int started;
};

static void set_state(pd_health *h, int ok, const char *reason)
{
    pthread_mutex_lock(&h->mu);
    int was = atomic_load(&h->ok);
    if (!ok || !h->sticky) {
        atomic_store(&h->ok, ok);
        snprintf(h->reason, sizeof h->reason, "%s", ok ? "" : reason);
    }
    pthread_mutex_unlock(&h->mu);
    if (was != ok && (!ok || !h->sticky))
        fprintf(stderr, "level=%s msg=%s reason=%s\n", ok ? "info" : "error", ok ? "storage_ok" : "storage_failing",
                PD_LOGQ(ok ? "probes pass again" : reason));
}

static int same_file(const struct stat *a, const struct stat *b)
{
    return a->st_dev == b->st_dev && a->st_ino == b->st_ino;
}

/* One round of probes: 0 with *why empty when all pass. */
static void probe(pd_health *h, char *why, size_t n)
{
    struct stat st;
    struct statvfs vfs;
    why[0] = '\0';
    if (stat(h->db_path, &st) != 0 || !same_file(&st, &h->db_st)) {
        h->sticky = 1;
        snprintf(why, n, "the database file %.200s was removed or replaced under the running daemon; restart it",
                 h->db_path);
        return;
    }
    if (stat(h->wal_path, &st) != 0) {
        if (h->have_wal) {
            h->sticky = 1;
            snprintf(why, n,
                     "the write-ahead log %.200s was removed under the running daemon: commits since then are in an "
                     "unlinked file and would be lost on a crash; restart it",
                     h->wal_path);
            return;
        }
    } else if (!h->have_wal) {
        h->wal_st = st;
        h->have_wal = 1;
    } else if (!same_file(&st, &h->wal_st)) {
        h->sticky = 1;
        snprintf(why, n, "the write-ahead log %.200s was replaced under the running daemon; restart it", h->wal_path);
        return;
    }
    if (statvfs(h->dir, &vfs) == 0 && (unsigned long long)vfs.f_bavail * vfs.f_frsize < PD_HEALTH_FREE_MIN) {
        snprintf(why, n, "only %llu KiB free on the file system of %.200s (at least %u KiB needed)",
                 (unsigned long long)vfs.f_bavail * vfs.f_frsize / 1024, h->db_path, PD_HEALTH_FREE_MIN / 1024);
        return;
    }
    char block[4096];
    memset(block, 'p', sizeof block);
    int fd = open(h->probe_path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    int e = fd < 0 ? errno : 0;
    if (fd >= 0) {
        if (write(fd, block, sizeof block) != (ssize_t)sizeof block || fsync(fd) != 0) e = errno ? errno : EIO;
        close(fd);
        unlink(h->probe_path);
    }
    if (e) snprintf(why, n, "cannot write beside the database (%.200s): %s", h->probe_path, strerror(e));
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Job retention on a connection of its own, opened per sweep (a sweep is rare). */
static void sweep(pd_health *h)
{
    pd_cache *c = NULL;
    pd_error e;
    long deleted = 0;
    pd_status rc = pd_cache_open(h->db_path, &c, &e);
    if (rc == PD_OK) {
        pd_db_write_lock(-1);
        rc = pd_job_sweep(c, h->retention_s, h->retention_max, &deleted, &e);
        pd_db_write_unlock();
    }
    if (rc)
        fprintf(stderr, "level=warn msg=job_retention error=%s\n", PD_LOGQ(e.msg));
    else if (deleted)
        fprintf(stderr, "level=info msg=job_retention deleted=%ld\n", deleted);
    pd_cache_close(c);
}

static void *health_main(void *arg)
{
    pd_health *h = arg;
    char why[512];
    pthread_mutex_lock(&h->mu);
    while (!h->stop) {
        struct timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        long ns = ts.tv_nsec + (long)(1e9 * (h->interval_s - (double)(long)h->interval_s));
        ts.tv_sec += (time_t)h->interval_s + ns / 1000000000L;
        ts.tv_nsec = ns % 1000000000L;
        pthread_cond_timedwait(&h->cv, &h->mu, &ts);
        if (h->stop) break;
        pthread_mutex_unlock(&h->mu);
        probe(h, why, sizeof why);
        set_state(h, why[0] == '\0', why);
        double period = 10 * h->interval_s < 60 ? 10 * h->interval_s : 60;
        if (h->retention_s > 0 && mono_s() - h->last_sweep_s >= period) {
            h->last_sweep_s = mono_s();
            if (!why[0]) sweep(h);
        }
        pthread_mutex_lock(&h->mu);
    }
    pthread_mutex_unlock(&h->mu);
    return NULL;
}

pd_status pd_health_start(const char *db_path, double interval_s, double retention_s, long retention_max,
                          pd_health **out, pd_error *err)
{
    *out = NULL;
    pd_health *h = calloc(1, sizeof *h);
    if (!h) return pd_fail(err, PD_ENOMEM, "out of memory starting the storage probes");
    snprintf(h->db_path, sizeof h->db_path, "%s", db_path);
    snprintf(h->wal_path, sizeof h->wal_path, "%s-wal", db_path);
    snprintf(h->probe_path, sizeof h->probe_path, "%s-probe", db_path);
    snprintf(h->dir, sizeof h->dir, "%s", db_path);
    char *slash = strrchr(h->dir, '/');
    if (slash)
        slash[slash == h->dir] = '\0';
    else
        snprintf(h->dir, sizeof h->dir, ".");
    h->interval_s = interval_s > 0 ? interval_s : 1.0;
    h->retention_s = retention_s;
    h->retention_max = retention_max;
    h->last_sweep_s = mono_s();
    pthread_mutex_init(&h->mu, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&h->cv, &ca);
    pthread_condattr_destroy(&ca);
    if (stat(db_path, &h->db_st) != 0) {
        pd_health_stop(h);
        return pd_fail(err, PD_EIO, "cannot stat the database %s: %s", db_path, strerror(errno));
    }
    char why[512];
    pd_db_quick_check(db_path, why, sizeof why);
    if (why[0]) {
        set_state(h, 0, why);
        h->sticky = 1;
    } else {
        probe(h, why, sizeof why);
        atomic_store(&h->ok, 1);
        if (why[0]) set_state(h, 0, why);
    }
    if (pthread_create(&h->thread, NULL, health_main, h)) {
        pd_health_stop(h);
        return pd_fail(err, PD_EINTERNAL, "cannot start the storage probe thread");
    }
    h->started = 1;
    *out = h;
    return PD_OK;
}

int pd_health_ok(pd_health *h, char *reason, size_t n)
{
    if (!h) return 1;
    int ok = atomic_load(&h->ok);
    if (!ok && reason && n) {
        pthread_mutex_lock(&h->mu);
        snprintf(reason, n, "%s", h->reason);
        pthread_mutex_unlock(&h->mu);
    }
    return ok;
}

void pd_health_stop(pd_health *h)
{
    if (!h) return;
    if (h->started) {
        pthread_mutex_lock(&h->mu);
        h->stop = 1;
        pthread_cond_signal(&h->cv);
        pthread_mutex_unlock(&h->mu);
        pthread_join(h->thread, NULL);
    }
    pthread_cond_destroy(&h->cv);
    pthread_mutex_destroy(&h->mu);
    free(h);
}
