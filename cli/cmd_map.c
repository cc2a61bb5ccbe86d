/* cmd_map.c — `polydep map`: solve the points of a map's grid, or every Nth of them (--shard i/N), into a
 * SQLite cache file, with a progress bar on stderr (docs/deploy.md section 4). The keys are the daemon's
 * (pd_solve_key: the substrate's material version, this solver's version, the mesh level), so a merged
 * file is a cache polydepd serves from directly. Points already in --out are skipped: a preempted or
 * retried shard resumes. Keys and solving are the daemon's own (solve.h); rows go through the cache
 * (cache.h). */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include "cache.h"
#include "commands.h"
#include "grid.h"
#include "particles.h"
#include "polydep/impact.h"
#include "solve.h"
#include "substrates.h"

typedef struct {
    long done, total, skipped, failed;
    double t0_s, drawn_s;
    int tty;
    FILE *out;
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
    double done = (double)b->done + fraction, el = t - b->t0_s;
    double pct = b->total ? 100.0 * done / (double)b->total : 100.0;
    char elapsed[32], left[32] = "?";
    fmt_duration(el, elapsed, sizeof elapsed);
    long solved = b->done - b->skipped;
    if (done >= (double)b->total) {
        snprintf(left, sizeof left, "0s");
    } else if (solved > 0 || fraction > 0) {
        double per_point = el / ((double)solved + fraction);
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

static int on_progress(void *ctx, double fraction)
{
    bar_draw(ctx, fraction, 0);
    return 0;
}

static double preset_density_kg_m3(const char *id)
{
    const pd_particle *p = pd_particle_find(id);
    return p ? 1000.0 * p->density_g_cm3 : -1.0;
}

static void usage(FILE *out)
{
    fprintf(out, "usage: polydep map --substrate ID --grid SPEC --out FILE.db [--mesh LEVEL] [--shard i/N]\n"
                 "                   [--dry-run] [--quiet]\n"
                 "  --grid SPEC   axes separated by ';': v= velocities (m/s), d= diameters (um), and p= particle\n"
                 "                presets (Cu,Al,...) or rho= densities (g/cm3); each a list a,b,c or a range\n"
                 "                start:stop:step (stop included). Example: 'v=200:1000:25;d=10:50:5;p=Cu,Sn'\n"
                 "  --shard i/N   solve only the points k with k %% N == i (default 0/1: all)\n"
                 "  --mesh LEVEL  coarse, standard (default) or fine; use the daemon's level\n"
                 "  --out FILE    SQLite cache file (created; points already in it are skipped)\n"
                 "  --dry-run     print how many points this shard has and exit\n"
                 "  --quiet       no progress bar\n");
}

int pd_cmd_map(int argc, char **argv)
{
    static const struct option opts[] = {{"substrate", required_argument, NULL, 's'},
                                         {"grid", required_argument, NULL, 'g'},
                                         {"mesh", required_argument, NULL, 'm'},
                                         {"shard", required_argument, NULL, 'n'},
                                         {"out", required_argument, NULL, 'o'},
                                         {"dry-run", no_argument, NULL, 'd'},
                                         {"quiet", no_argument, NULL, 'q'},
                                         {"help", no_argument, NULL, 'h'},
                                         {NULL, 0, NULL, 0}};
    const char *substrate = NULL, *spec = NULL, *mesh = "standard", *shard = "0/1", *out = NULL;
    int dry = 0, quiet = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 's':
            substrate = optarg;
            break;
        case 'g':
            spec = optarg;
            break;
        case 'm':
            mesh = optarg;
            break;
        case 'n':
            shard = optarg;
            break;
        case 'o':
            out = optarg;
            break;
        case 'd':
            dry = 1;
            break;
        case 'q':
            quiet = 1;
            break;
        case 'h':
            usage(stdout);
            return 0;
        default:
            usage(stderr);
            return 2;
        }
    }
    if (!substrate || !spec || (!out && !dry) || optind < argc) {
        fprintf(stderr, "polydep map: --substrate, --grid and --out are required\n");
        usage(stderr);
        return 2;
    }
    pd_error err = {{0}};
    pd_grid g;
    long index = 0, count = 1;
    pd_mesh_level level;
    if (pd_mesh_level_parse(mesh, &level)) {
        fprintf(stderr, "polydep map: --mesh wants coarse, standard or fine, got '%s'\n", mesh);
        return 2;
    }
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
    if (pd_substrates_load(&subs, &err)) {
        fprintf(stderr, "polydep map: %s\n", err.msg);
        goto done;
    }
    const pd_substrate *sub = pd_substrates_find(&subs, substrate);
    if (!sub) {
        fprintf(stderr, "polydep map: unknown substrate '%s'\n", substrate);
        status = 2;
        goto done;
    }
    if (dry) {
        printf("shard %ld/%ld: %ld of %ld points, substrate %s (material set %s), mesh %s\n", index, count, mine, total,
               sub->id, sub->version, mesh_name);
        status = 0;
        goto done;
    }
    if (pd_cache_open(out, &cache, &err)) {
        fprintf(stderr, "polydep map: %s\n", err.msg);
        goto done;
    }
    progress_bar bar = {0, mine, 0, 0, now_s(), 0, isatty(STDERR_FILENO), quiet ? NULL : stderr};
    for (long k = index; k < total; k += count) {
        pd_grid_point pt;
        pd_cache_key key;
        pd_cache_result res;
        int found = 0;
        memset(&key, 0, sizeof key);
        pd_grid_point_at(&g, k, &pt);
        pd_status rc = pd_solve_key(sub, mesh_name, pt.density_kg_m3, pt.diameter_m, pt.velocity_m_s, &key, &err);
        if (!rc) rc = pd_cache_get(cache, &key, &res, &found, &err);
        if (!rc && found) {
            pd_cache_result_free(&res);
            bar.skipped++;
        } else if (!rc) {
            rc = pd_solve_point(&subs, &key, on_progress, &bar, &res, &err);
            if (!rc) rc = pd_cache_put(cache, &key, &res, &err);
            if (!rc) pd_cache_result_free(&res);
        }
        if (rc) {
            char ks[PD_CACHE_KEY_MAX] = "";
            pd_cache_key_str(&key, ks, sizeof ks);
            fprintf(stderr, "%spolydep map: point %ld (%s): %s\n", bar.tty ? "\n" : "", k, ks, err.msg);
            bar.failed++;
            if (rc == PD_EIO || rc == PD_ENOMEM) break; /* the file, not the point: stop */
        }
        bar.done++;
        bar_draw(&bar, 0, 1);
    }
    fprintf(stderr, "polydep map: shard %ld/%ld: %ld points, %ld solved, %ld already in %s, %ld failed\n", index, count,
            mine, bar.done - bar.skipped - bar.failed, bar.skipped, out, bar.failed);
    status = bar.failed || bar.done != mine ? 1 : 0;
done:
    pd_cache_close(cache);
    pd_substrates_free(&subs);
    pd_grid_free(&g);
    return status;
}
