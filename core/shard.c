/* shard.c — check shard files and merge them into one cache database (shard.h). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <sqlite3.h>
#include "shard.h"

int pd_shard_same_result(const pd_cache_result *a, const pd_cache_result *b)
{
    return a->eta == b->eta && a->rebound_velocity_m_s == b->rebound_velocity_m_s &&
           strcmp(a->end_reason, b->end_reason) == 0 && a->max_penetration_m == b->max_penetration_m &&
           a->crater_radius_m == b->crater_radius_m && a->eroded_volume_m3 == b->eroded_volume_m3 &&
           a->contact_time_s == b->contact_time_s && a->energy_drift_frac == b->energy_drift_frac &&
           a->artificial_over_internal == b->artificial_over_internal && a->steps == b->steps &&
           strcmp(a->energy_json ? a->energy_json : "", b->energy_json ? b->energy_json : "") == 0;
}

/* The distinct (substrate, material version, solver version, mesh) of a shard, with their row counts. */
typedef struct {
    pd_cache_key like;
    long rows;
} combo;

static pd_status list_combos(pd_cache *c, const char *path, combo **out, size_t *n, pd_error *err)
{
    static const char q[] = "SELECT substrate, material_version, solver_version, mesh, COUNT(*) FROM results "
                            "GROUP BY 1, 2, 3, 4 ORDER BY 1, 2, 3, 4";
    sqlite3_stmt *st = NULL;
    *out = NULL;
    *n = 0;
    if (sqlite3_prepare_v2(pd_cache_db(c), q, -1, &st, NULL) != SQLITE_OK)
        return pd_fail(err, PD_EIO, "%s: cannot read its results: %s", path, sqlite3_errmsg(pd_cache_db(c)));
    pd_status rc = PD_OK;
    size_t cap = 0;
    int s;
    while ((s = sqlite3_step(st)) == SQLITE_ROW) {
        if (*n == cap) {
            cap = cap ? 2 * cap : 8;
            combo *g = realloc(*out, cap * sizeof *g);
            if (!g) {
                rc = pd_fail(err, PD_ENOMEM, "out of memory reading %s", path);
                break;
            }
            *out = g;
        }
        combo *k = &(*out)[*n];
        memset(k, 0, sizeof *k);
        const char *cols[4];
        for (int i = 0; i < 4; i++)
            cols[i] = (const char *)sqlite3_column_text(st, i);
        snprintf(k->like.substrate, sizeof k->like.substrate, "%s", cols[0] ? cols[0] : "");
        snprintf(k->like.material_version, sizeof k->like.material_version, "%s", cols[1] ? cols[1] : "");
        snprintf(k->like.solver_version, sizeof k->like.solver_version, "%s", cols[2] ? cols[2] : "");
        snprintf(k->like.mesh, sizeof k->like.mesh, "%s", cols[3] ? cols[3] : "");
        k->rows = (long)sqlite3_column_int64(st, 4);
        (*n)++;
    }
    if (!rc && s != SQLITE_DONE) rc = pd_fail(err, PD_EIO, "%s: %s", path, sqlite3_errmsg(pd_cache_db(c)));
    sqlite3_finalize(st);
    if (rc) {
        free(*out);
        *out = NULL;
        *n = 0;
    }
    return rc;
}

static pd_status check_combos(const char *path, const combo *k, size_t n, const char *const *solver_versions,
                              pd_material_version_fn mv, void *mv_ctx, long *rows, pd_error *err)
{
    *rows = 0;
    for (size_t i = 0; i < n; i++) {
        int ours = 0;
        for (size_t j = 0; solver_versions[j]; j++)
            ours |= strcmp(k[i].like.solver_version, solver_versions[j]) == 0;
        if (!ours)
            return pd_fail(err, PD_EINVAL,
                           "%s: %ld rows from solver model %s, this binary is %s%s; merge them with that version", path,
                           k[i].rows, k[i].like.solver_version, solver_versions[0],
                           solver_versions[0] && solver_versions[1] ? " (and its other methods)" : "");
        const char *want = mv(mv_ctx, k[i].like.substrate);
        if (!want)
            return pd_fail(err, PD_EINVAL, "%s: substrate '%s' is not a material set of this binary", path,
                           k[i].like.substrate);
        if (strcmp(want, k[i].like.material_version) != 0)
            return pd_fail(err, PD_EINVAL, "%s: %ld rows for %s material set version %s, this binary has version %s",
                           path, k[i].rows, k[i].like.substrate, k[i].like.material_version, want);
        *rows += k[i].rows;
    }
    return PD_OK;
}

pd_status pd_shard_verify(const char *path, const char *const *solver_versions, pd_material_version_fn mv, void *mv_ctx,
                          long *rows, pd_error *err)
{
    if (access(path, R_OK) != 0)
        return pd_fail(err, PD_ENOTFOUND, "cannot read shard '%s' (a pattern that matched nothing?)", path);
    pd_cache *c = NULL;
    combo *k = NULL;
    size_t n = 0;
    pd_status rc = pd_cache_open(path, &c, err);
    if (!rc) rc = list_combos(c, path, &k, &n, err);
    if (!rc) rc = check_combos(path, k, n, solver_versions, mv, mv_ctx, rows, err);
    free(k);
    pd_cache_close(c);
    return rc;
}

typedef struct {
    pd_cache *into;
    pd_merge_stats *st;
    pd_status rc;
    pd_error *err;
} row_ctx;

static int merge_row(void *ctx, const pd_cache_key *k, const pd_cache_result *r)
{
    row_ctx *m = ctx;
    pd_cache_result old;
    int found = 0;
    m->st->rows++;
    if ((m->rc = pd_cache_get(m->into, k, &old, &found, m->err))) return 1;
    if (found) {
        if (pd_shard_same_result(&old, r)) {
            m->st->kept++;
        } else {
            char key[PD_CACHE_KEY_MAX];
            pd_cache_key_str(k, key, sizeof key);
            fprintf(stderr, "polydep merge: %s differs from the stored result; keeping the stored one\n", key);
            m->st->conflicts++;
        }
        pd_cache_result_free(&old);
        return 0;
    }
    if ((m->rc = pd_cache_put(m->into, k, r, m->err))) return 1;
    m->st->added++;
    return 0;
}

typedef struct {
    pd_cache *into;
    char *const *paths;
    int n;
    pd_merge_stats *st;
} merge_ctx;

static pd_status merge_all(void *ctx, pd_error *err)
{
    merge_ctx *a = ctx;
    for (int i = 0; i < a->n; i++) {
        pd_cache *shard = NULL;
        combo *k = NULL;
        size_t n = 0;
        row_ctx rc_ctx = {a->into, a->st, PD_OK, err};
        pd_status rc = pd_cache_open(a->paths[i], &shard, err);
        if (!rc) rc = list_combos(shard, a->paths[i], &k, &n, err);
        for (size_t c = 0; !rc && c < n; c++) {
            rc = pd_cache_list(shard, &k[c].like, -1, merge_row, &rc_ctx, err);
            if (!rc) rc = rc_ctx.rc;
        }
        free(k);
        pd_cache_close(shard);
        if (rc) return rc;
    }
    return PD_OK;
}

pd_status pd_shard_merge(pd_cache *into, char *const *paths, int n, const char *const *solver_versions,
                         pd_material_version_fn mv, void *mv_ctx, pd_merge_stats *stats, pd_error *err)
{
    memset(stats, 0, sizeof *stats);
    for (int i = 0; i < n; i++) {
        long rows = 0;
        pd_status rc = pd_shard_verify(paths[i], solver_versions, mv, mv_ctx, &rows, err);
        if (rc) return rc;
    }
    merge_ctx m = {into, paths, n, stats};
    pd_status rc = pd_cache_transaction(into, merge_all, &m, err);
    if (rc) memset(stats, 0, sizeof *stats);
    return rc;
}
