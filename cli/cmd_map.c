/* cmd_map.c — `polydep map`: solve the points of a map's grid, or every Nth of them (--shard i/N), into a
 * SQLite cache file, with a progress bar on stderr (docs/deploy.md section 4). The keys are the daemon's
 * (pd_solve_key: the substrate's material version, the method's solver version, the mesh level), so a merged
 * file is a cache polydepd serves from directly. Points already in --out are skipped: a preempted or
 * retried shard resumes. Keys and solving are the daemon's own (solve.h); rows go through the cache
 * (cache.h). The points are solved by a pool of worker threads (one per online processor unless --threads):
 * each point is an independent, deterministic solve, so the rows are those of one thread; the cache file is
 * read and written under one lock (solving, seconds a point, runs outside it). */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include "cache.h"
#include "cli_args.h"
#include "commands.h"
#include "grid.h"
#include "particles.h"
#include "polydep/impact.h"
#include "solve.h"
#include "substrates.h"

#define MAP_THREADS_MAX 256

typedef struct {
    long done, total, skipped, failed;
    double t0_s, drawn_s;
    int tty;
    FILE *out;
    double running; /* sum over the workers of the part of their current point done */
} progress_bar;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void fmt_duration(double s, char *buf, size_t n)
{
    long t = (long)(s + 0.5);
    if (t >= 3600)
        snprintf(buf, n, "%ldh%02ldm", t / 3600, t / 60 % 60);
    else if (t >= 60)
        snprintf(buf, n, "%ldm%02lds", t / 60, t % 60);
    else
        snprintf(buf, n, "%lds", t);
}

/* Draw the bar: in place on a terminal, else one line per finished point (job logs). fraction is the
 * part of the current point done (0 when between points). */
static void bar_draw(progress_bar *b, double fraction, int point_finished)
{
    if (!b->out || (!b->tty && !point_finished)) return;
    double t = now_s();
    if (!point_finished && t - b->drawn_s < 0.2) return; /* at most 5 redraws a second */
    b->drawn_s = t;
    double done = (double)b->done + fraction + b->running, el = t - b->t0_s;
    double pct = b->total ? 100.0 * done / (double)b->total : 100.0;
    char elapsed[32], left[32] = "?";
    fmt_duration(el, elapsed, sizeof elapsed);
    long solved = b->done - b->skipped;
    if (done >= (double)b->total) {
        snprintf(left, sizeof left, "0s");
    } else if (solved > 0 || fraction + b->running > 0) {
        double per_point = el / ((double)solved + fraction + b->running);
        fmt_duration(per_point * ((double)b->total - done), left, sizeof left);
    }
    if (b->tty) {
        char bar[31];
        int fill = (int)(30.0 * pct / 100.0);
        for (int i = 0; i < 30; i++)
            bar[i] = i < fill ? '#' : '.';
        bar[30] = '\0';
        fprintf(b->out, "\r[%s] %ld/%ld points %5.1f%%  elapsed %s  left ~%s   ", bar, b->done, b->total, pct, elapsed,
                left);
        if (b->done == b->total && point_finished) fputc('\n', b->out);
    } else {
        fprintf(b->out, "map: %ld/%ld points (%.1f%%), elapsed %s, left ~%s\n", b->done, b->total, pct, elapsed, left);
    }
    fflush(b->out);
}

/* The shared state of the worker pool; lock guards everything below it. */
typedef struct map_run {
    pthread_mutex_t lock;
    const pd_grid *g;
    const pd_substrates *subs;
    const pd_substrate *sub;
    const char *mesh_name;
    pd_impact_method method;
    pd_cache *cache;
    long next, total, count; /* next point index to claim; the shard's stride */
    int stop;                /* the file failed: claim no more points */
    progress_bar bar;
} map_run;

typedef struct map_worker {
    map_run *run;
    double fraction; /* of the point being solved */
    pthread_t th;
} map_worker;

static int on_progress(void *ctx, double fraction)
{
    map_worker *w = ctx;
    map_run *r = w->run;
    pthread_mutex_lock(&r->lock);
    r->bar.running += fraction - w->fraction;
    w->fraction = fraction;
    bar_draw(&r->bar, 0, 0);
    pthread_mutex_unlock(&r->lock);
    return 0;
}

/* One worker: claim a point, look it up, solve it outside the lock, store it. */
static void *map_worker_main(void *arg)
{
    map_worker *w = arg;
    map_run *r = w->run;
    for (;;) {
        pthread_mutex_lock(&r->lock);
        long k = r->next;
        if (r->stop || k >= r->total) {
            pthread_mutex_unlock(&r->lock);
            return NULL;
        }
        r->next += r->count;
        pd_grid_point pt;
        pd_cache_key key;
        pd_cache_result res;
        pd_error err = {{0}};
        int found = 0;
        memset(&key, 0, sizeof key);
        pd_grid_point_at(r->g, k, &pt);
        pd_status rc =
            pd_solve_key(r->sub, r->method, r->mesh_name, pt.density_kg_m3, pt.diameter_m, pt.velocity_m_s, &key, &err);
        if (!rc) rc = pd_cache_get(r->cache, &key, &res, &found, &err);
        pthread_mutex_unlock(&r->lock);
        int solved = 0;
        if (!rc && found) {
            pd_cache_result_free(&res);
        } else if (!rc) {
            rc = pd_solve_point((void *)r->subs, &key, 1, on_progress, w, &res, &err);
            solved = !rc;
        }
        pthread_mutex_lock(&r->lock);
        if (solved) {
            rc = pd_cache_put(r->cache, &key, &res, &err);
            pd_cache_result_free(&res);
        }
        if (!rc && found) r->bar.skipped++;
        if (rc) {
            char ks[PD_CACHE_KEY_MAX] = "";
            pd_cache_key_str(&key, ks, sizeof ks);
            fprintf(stderr, "%spolydep map: point %ld (%s): %s\n", r->bar.tty ? "\n" : "", k, ks, err.msg);
            r->bar.failed++;
            if (rc == PD_EIO || rc == PD_ENOMEM) r->stop = 1; /* the file, not the point: stop */
        }
        r->bar.running -= w->fraction;
        w->fraction = 0;
        r->bar.done++;
        bar_draw(&r->bar, 0, 1);
        pthread_mutex_unlock(&r->lock);
    }
}

/* Default worker count: the online processors (at least 1, at most MAP_THREADS_MAX). */
static int default_threads(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n < 1 ? 1 : (n > MAP_THREADS_MAX ? MAP_THREADS_MAX : (int)n);
}

static double preset_density_kg_m3(const char *id)
{
    const pd_particle *p = pd_particle_find(id);
    return p ? 1000.0 * p->density_g_cm3 : -1.0;
}

static const char synopsis[] =
    "usage: polydep map --substrate ID|FILE --grid SPEC --out FILE.db [--mesh LEVEL] [--method M]\n"
    "                   [--shard i/N] [--threads N] [--dry-run] [--quiet]\n"
    "  Give the --mesh level the daemon runs (polydepd --mesh), so that its lookups find the points.\n";

int pd_cmd_map(int argc, char **argv)
{
    const char *substrate = NULL, *spec = NULL, *shard = "0/1", *out = NULL;
    pd_impact_method method = PD_METHOD_ALE;
    pd_mesh_level level = PD_MESH_STANDARD;
    int dry = 0, quiet = 0, threads = default_threads();
    char threads_help[96];
    snprintf(threads_help, sizeof threads_help, "solve N points at a time (default: one per online processor, here %d)",
             threads);
    const pd_cli_opt opts[] = {
        pd_cli_row_substrate(&substrate),
        {.name = "--grid",
         .kind = PD_CLI_TEXT,
         .dst = &spec,
         .unit = "SPEC",
         .help = "axes separated by ';': v= velocities (m/s), d= diameters (um), and\np= particle presets "
                 "(Cu,Al,...) or rho= densities (g/cm3); each a list\na,b,c or a range start:stop:step (stop "
                 "included).\nExample: 'v=200:1000:25;d=10:50:5;p=Cu,Sn'"},
        {.name = "--shard",
         .kind = PD_CLI_TEXT,
         .dst = &shard,
         .unit = "i/N",
         .help = "solve only the points k with k % N == i (default 0/1: all)"},
        pd_cli_row_mesh(&level),
        pd_cli_row_method(&method),
        {.name = "--out",
         .kind = PD_CLI_TEXT,
         .dst = &out,
         .unit = "FILE",
         .help = "SQLite cache file (created; points already in it are skipped)"},
        {.name = "--threads",
         .kind = PD_CLI_INT,
         .dst = &threads,
         .lo = 1,
         .hi = MAP_THREADS_MAX,
         .unit = "N",
         .help = threads_help},
        {.name = "--dry-run",
         .kind = PD_CLI_FLAG,
         .dst = &dry,
         .help = "print how many points this shard has and exit"},
        {.name = "--quiet", .kind = PD_CLI_FLAG, .dst = &quiet, .help = "no progress bar"},
        {0},
    };
    int prc = pd_cli_parse("map", opts, argc, argv);
    if (prc < 0) pd_cli_usage(stdout, synopsis, opts, NULL);
    if (prc) return prc < 0 ? 0 : prc;
    if (!substrate || !spec || (!out && !dry)) {
        fprintf(stderr, "polydep map: --substrate, --grid and --out are required\n");
        pd_cli_usage(stderr, synopsis, opts, NULL);
        return 2;
    }
    pd_error err = {{0}};
    pd_grid g;
    long index = 0, count = 1;
    if (pd_grid_shard_parse(shard, &index, &count, &err) || pd_grid_parse(spec, &g, &err)) {
        fprintf(stderr, "polydep map: %s\n", err.msg);
        return 2;
    }
    int status = 1;
    pd_cache *cache = NULL;
    pd_substrates subs;
    memset(&subs, 0, sizeof subs);
    const char *mesh_name = pd_mesh_level_str(level);
    if (pd_grid_resolve(&g, preset_density_kg_m3, &err)) {
        fprintf(stderr, "polydep map: %s\n", err.msg);
        status = 2;
        goto done;
    }
    long total = pd_grid_count(&g), mine = pd_grid_shard_size(&g, index, count);
    /* an id of a built-in set, or a set's file (an ensemble member: docs/critical-velocity.md sec. 4) */
    int is_file = strchr(substrate, '/') || strstr(substrate, ".json");
    if (is_file ? pd_substrates_load_file(&subs, substrate, &err) : pd_substrates_load(&subs, &err)) {
        fprintf(stderr, "polydep map: %s\n", err.msg);
        goto done;
    }
    const pd_substrate *sub = is_file ? &subs.v[0] : pd_substrates_find(&subs, substrate);
    if (!sub) {
        fprintf(stderr, "polydep map: unknown substrate '%s'\n", substrate);
        status = 2;
        goto done;
    }
    if (dry) {
        printf("shard %ld/%ld: %ld of %ld points, substrate %s (material set %s), mesh %s, method %s\n", index, count,
               mine, total, sub->id, sub->version, mesh_name, pd_impact_method_str(method));
        status = 0;
        goto done;
    }
    if (pd_cache_open(out, &cache, &err)) {
        fprintf(stderr, "polydep map: %s\n", err.msg);
        goto done;
    }
    map_run run;
    memset(&run, 0, sizeof run);
    pthread_mutex_init(&run.lock, NULL);
    run.g = &g;
    run.subs = &subs;
    run.sub = sub;
    run.mesh_name = mesh_name;
    run.method = method;
    run.cache = cache;
    run.next = index;
    run.total = total;
    run.count = count;
    run.bar = (progress_bar){0, mine, 0, 0, now_s(), 0, isatty(STDERR_FILENO), quiet ? NULL : stderr, 0};
    if (threads > mine) threads = mine > 0 ? (int)mine : 1;
    map_worker *ws = calloc((size_t)threads, sizeof *ws);
    int started = 0;
    if (!ws) {
        fprintf(stderr, "polydep map: out of memory for %d workers\n", threads);
    } else {
        for (; started < threads; started++) {
            ws[started].run = &run;
            if (pthread_create(&ws[started].th, NULL, map_worker_main, &ws[started])) break;
        }
        if (started == 0) fprintf(stderr, "polydep map: cannot start a worker thread\n");
        for (int i = 0; i < started; i++)
            pthread_join(ws[i].th, NULL);
    }
    free(ws);
    pthread_mutex_destroy(&run.lock);
    progress_bar *bar = &run.bar;
    fprintf(stderr, "polydep map: shard %ld/%ld: %ld points, %ld solved, %ld already in %s, %ld failed (%d threads)\n",
            index, count, mine, bar->done - bar->skipped - bar->failed, bar->skipped, out, bar->failed, started);
    status = bar->failed || bar->done != mine ? 1 : 0;
done:
    pd_cache_close(cache);
    pd_substrates_free(&subs);
    pd_grid_free(&g);
    return status;
}
