/* jobs.c — job rows (jobs.h). Statements are prepared per call: jobs are written once per accepted job and
 * once per finished point, far less often than the cache is read. */
#include <errno.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <unistd.h>
#include <sqlite3.h>
#include <cjson/cJSON.h>
#include "jobs.h"
#include "jsonutil.h"

/* Unix seconds with a fraction, in SQL (unixepoch('subsec') needs SQLite 3.42; Debian 12 has 3.40). */
#define NOW_S "((julianday('now') - 2440587.5) * 86400.0)"

static const char *const state_names[] = {"queued", "running", "done", "failed", "canceled"};

const char *pd_job_state_str(pd_job_state s)
{
    return (unsigned)s < 5 ? state_names[s] : "unknown";
}

static const char *const kind_names[PD_JOB_KINDS] = {"point", "map", "query"};

const char *pd_job_kind_str(pd_job_kind k)
{
    return (unsigned)k < PD_JOB_KINDS ? kind_names[k] : "unknown";
}

static pd_job_kind kind_parse(const char *s)
{
    for (int i = 0; i < PD_JOB_KINDS; i++)
        if (s && strcmp(s, kind_names[i]) == 0) return (pd_job_kind)i;
    return PD_JOB_POINT; /* the table's CHECK allows no other */
}

static pd_job_state state_parse(const char *s)
{
    for (int i = 0; i < 5; i++)
        if (s && strcmp(s, state_names[i]) == 0) return (pd_job_state)i;
    return PD_JOB_FAILED;
}

pd_status pd_job_new_id(char id[PD_JOB_ID_LEN + 1], pd_error *err)
{
    unsigned char raw[PD_JOB_ID_LEN / 2];
    size_t got = 0;
    while (got < sizeof raw) {
        ssize_t n = getrandom(raw + got, sizeof raw - got, 0);
        if (n <= 0) return pd_fail(err, PD_EIO, "no random bytes for a job id");
        got += (size_t)n;
    }
    for (size_t i = 0; i < sizeof raw; i++)
        snprintf(id + 2 * i, 3, "%02x", raw[i]);
    id[PD_JOB_ID_LEN] = '\0';
    return PD_OK;
}

int pd_job_id_valid(const char *id)
{
    if (strlen(id) != PD_JOB_ID_LEN) return 0;
    for (const char *c = id; *c; c++)
        if (!((*c >= '0' && *c <= '9') || (*c >= 'a' && *c <= 'f'))) return 0;
    return 1;
}

static pd_status prepare(sqlite3 *db, const char *sql, sqlite3_stmt **st, pd_error *err)
{
    if (sqlite3_prepare_v2(db, sql, -1, st, NULL) == SQLITE_OK) return PD_OK;
    return pd_fail(err, PD_EIO, "cannot prepare job statement: %s", sqlite3_errmsg(db));
}

static pd_status step_done(sqlite3 *db, sqlite3_stmt *st, const char *what, pd_error *err)
{
    int s = sqlite3_step(st);
    sqlite3_finalize(st);
    if (s == SQLITE_DONE) return PD_OK;
    return pd_fail(err, PD_EIO, "%s failed: %s", what, sqlite3_errmsg(db));
}

pd_status pd_job_insert(pd_cache *c, const pd_job_row *row, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    pd_status rc =
        prepare(db,
                "INSERT INTO jobs(id, kind, priority, state, spec, total, done, failed, owner, lease_until, grid) "
                "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, NULLIF(?9, ''), "
                "(julianday('now') - 2440587.5) * 86400.0 + ?10, "
                /* the grid of a map job (migration 006), NULL for point and query jobs */
                "CASE WHEN ?2 = 'map' "
                "AND (json_type(?5, '$.velocities_m_s') = 'array' OR json_extract(?5, '$.process') IS NOT NULL) "
                "THEN json_array(json_extract(?5, '$.key.substrate'), json_extract(?5, '$.key.material_version'), "
                "json_extract(?5, '$.key.solver_version'), json_extract(?5, '$.key.mesh'), "
                "json_extract(?5, '$.process')) END)",
                &st, err);
    if (rc) return rc;
    sqlite3_bind_text(st, 1, row->id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, pd_job_kind_str(row->kind), -1, SQLITE_STATIC);
    sqlite3_bind_int(st, 3, row->priority);
    sqlite3_bind_text(st, 4, pd_job_state_str(row->state), -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 5, row->spec ? row->spec : "{}", -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 6, row->total);
    sqlite3_bind_int64(st, 7, row->done);
    sqlite3_bind_int64(st, 8, row->failed);
    sqlite3_bind_text(st, 9, row->owner, -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 10, row->lease_s);
    return step_done(db, st, "job insert", err);
}

pd_status pd_job_progress(pd_cache *c, const char *id, long done, long failed, pd_job_state state, const char *error,
                          pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    pd_status rc = prepare(db,
                           "UPDATE jobs SET done = MAX(done, ?2), failed = MAX(failed, ?3), "
                           "state = CASE WHEN state IN ('done', 'failed', 'canceled') THEN state ELSE ?4 END, "
                           "error = COALESCE(?5, error), "
                           "updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?1",
                           &st, err);
    if (rc) return rc;
    sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 2, done);
    sqlite3_bind_int64(st, 3, failed);
    sqlite3_bind_text(st, 4, pd_job_state_str(state), -1, SQLITE_STATIC);
    if (error && *error)
        sqlite3_bind_text(st, 5, error, -1, SQLITE_STATIC);
    else
        sqlite3_bind_null(st, 5);
    return step_done(db, st, "job update", err);
}

pd_status pd_job_cancel(pd_cache *c, const char *id, int *changed, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    pd_status rc = prepare(db,
                           "UPDATE jobs SET state = 'canceled', updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') "
                           "WHERE id = ?1 AND state NOT IN ('done', 'failed', 'canceled')",
                           &st, err);
    if (rc) return rc;
    sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    *changed = 0;
    if ((rc = step_done(db, st, "job cancel", err))) return rc;
    *changed = sqlite3_changes(db) > 0;
    return PD_OK;
}

#define ROW_COLS "id, kind, priority, state, spec, total, done, failed, error, created_at, updated_at"

static pd_status read_row(sqlite3_stmt *st, pd_job_row *r, pd_error *err)
{
    memset(r, 0, sizeof *r);
    snprintf(r->id, sizeof r->id, "%s", (const char *)sqlite3_column_text(st, 0));
    r->kind = kind_parse((const char *)sqlite3_column_text(st, 1));
    r->priority = sqlite3_column_int(st, 2);
    r->state = state_parse((const char *)sqlite3_column_text(st, 3));
    const char *spec = (const char *)sqlite3_column_text(st, 4);
    r->spec = strdup(spec ? spec : "{}");
    r->total = (long)sqlite3_column_int64(st, 5);
    r->done = (long)sqlite3_column_int64(st, 6);
    r->failed = (long)sqlite3_column_int64(st, 7);
    const char *e = (const char *)sqlite3_column_text(st, 8);
    snprintf(r->error, sizeof r->error, "%s", e ? e : "");
    const char *ca = (const char *)sqlite3_column_text(st, 9), *ua = (const char *)sqlite3_column_text(st, 10);
    snprintf(r->created_at, sizeof r->created_at, "%s", ca ? ca : "");
    snprintf(r->updated_at, sizeof r->updated_at, "%s", ua ? ua : "");
    return r->spec ? PD_OK : pd_fail(err, PD_ENOMEM, "out of memory reading a job");
}

pd_status pd_job_get(pd_cache *c, const char *id, pd_job_row *row, int *found, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *found = 0;
    pd_status rc = prepare(db, "SELECT " ROW_COLS " FROM jobs WHERE id = ?1", &st, err);
    if (rc) return rc;
    sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    int s = sqlite3_step(st);
    if (s == SQLITE_ROW) {
        rc = read_row(st, row, err);
        *found = rc == PD_OK;
    } else if (s != SQLITE_DONE) {
        rc = pd_fail(err, PD_EIO, "job lookup failed: %s", sqlite3_errmsg(db));
    }
    sqlite3_finalize(st);
    return rc;
}

/* Step st to the end, reading every row into *rows (grown as needed; *n of them); finalizes st. */
static pd_status collect_rows(sqlite3 *db, sqlite3_stmt *st, pd_job_row **rows, size_t *n, const char *what,
                              pd_error *err)
{
    size_t cap = 0;
    pd_status rc = PD_OK;
    int s;
    while ((s = sqlite3_step(st)) == SQLITE_ROW) {
        if (*n == cap) {
            size_t ncap = cap ? 2 * cap : 16;
            pd_job_row *grown = realloc(*rows, ncap * sizeof **rows);
            if (!grown) {
                rc = pd_fail(err, PD_ENOMEM, "out of memory: %s", what);
                break;
            }
            *rows = grown;
            cap = ncap;
        }
        if ((rc = read_row(st, &(*rows)[*n], err))) break;
        (*n)++;
    }
    if (rc == PD_OK && s != SQLITE_DONE) rc = pd_fail(err, PD_EIO, "%s failed: %s", what, sqlite3_errmsg(db));
    sqlite3_finalize(st);
    return rc;
}

pd_status pd_job_unfinished(pd_cache *c, pd_job_row **rows, size_t *n, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *rows = NULL;
    *n = 0;
    pd_status rc = prepare(db,
                           "SELECT " ROW_COLS " FROM jobs WHERE state IN ('queued', 'running') "
                           "ORDER BY priority, created_at",
                           &st, err);
    if (rc) return rc;
    return collect_rows(db, st, rows, n, "job listing", err);
}

static size_t axis_from(const cJSON *a, long *out)
{
    size_t n = 0;
    for (const cJSON *v = cJSON_IsArray(a) ? a->child : NULL; v && n < PD_JOB_AXIS_MAX; v = v->next)
        if (cJSON_IsNumber(v)) {
            size_t j = n++;
            for (; j > 0 && out[j - 1] > (long)v->valuedouble; j--)
                out[j] = out[j - 1]; /* insertion: ascending */
            out[j] = (long)v->valuedouble;
        }
    return n;
}

pd_status pd_job_map_grids(pd_cache *c, const pd_cache_key *like, pd_map_axes **grids, size_t *n, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *grids = NULL;
    *n = 0;
    pd_status rc = prepare(db,
                           /* the index jobs_by_grid (migration 006); a velocity grid's process is NULL */
                           "SELECT spec FROM jobs WHERE grid = json_array(?1, ?2, ?3, ?4, NULL) "
                           "AND json_type(spec, '$.velocities_m_s') = 'array' "
                           "ORDER BY created_at DESC, rowid DESC LIMIT 16", /* PD_JOB_GRIDS_MAX */
                           &st, err);
    if (rc) return rc;
    sqlite3_bind_text(st, 1, like->substrate, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, like->material_version, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, like->solver_version, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 4, like->mesh, -1, SQLITE_STATIC);
    int s;
    while ((s = sqlite3_step(st)) == SQLITE_ROW) {
        const char *text = (const char *)sqlite3_column_text(st, 0);
        cJSON *spec = text ? cJSON_Parse(text) : NULL;
        if (!spec) continue; /* a spec that does not parse names no grid */
        if (!*grids && !(*grids = calloc(PD_JOB_GRIDS_MAX, sizeof **grids))) {
            cJSON_Delete(spec);
            rc = pd_fail(err, PD_ENOMEM, "out of memory reading the map grids");
            break;
        }
        pd_map_axes *g = &(*grids)[*n];
        g->nv = axis_from(cJSON_GetObjectItemCaseSensitive(spec, "velocities_m_s"), g->velocity_m_s);
        g->nr = axis_from(cJSON_GetObjectItemCaseSensitive(spec, "densities_kg_m3"), g->density_kg_m3);
        g->nd = axis_from(cJSON_GetObjectItemCaseSensitive(spec, "diameters_nm"), g->diameter_nm);
        cJSON_Delete(spec);
        if (g->nv && g->nr && g->nd && *n < PD_JOB_GRIDS_MAX) (*n)++;
    }
    if (rc == PD_OK && s != SQLITE_DONE) rc = pd_fail(err, PD_EIO, "map grid lookup failed: %s", sqlite3_errmsg(db));
    sqlite3_finalize(st);
    if (rc || !*n) {
        free(*grids);
        *grids = NULL;
        *n = 0;
    }
    return rc;
}

pd_status pd_job_counts(pd_cache *c, long queued[PD_JOB_KINDS], long running[PD_JOB_KINDS], pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    for (int k = 0; k < PD_JOB_KINDS; k++)
        queued[k] = running[k] = 0;
    pd_status rc = prepare(db,
                           "SELECT kind, state = 'running', count(*) FROM jobs "
                           "WHERE state IN ('queued', 'running') GROUP BY 1, 2",
                           &st, err);
    if (rc) return rc;
    int s;
    while ((s = sqlite3_step(st)) == SQLITE_ROW) {
        pd_job_kind kind = kind_parse((const char *)sqlite3_column_text(st, 0));
        int run = sqlite3_column_int(st, 1) != 0;
        (run ? running : queued)[kind] = (long)sqlite3_column_int64(st, 2);
    }
    if (s != SQLITE_DONE) rc = pd_fail(err, PD_EIO, "job count failed: %s", sqlite3_errmsg(db));
    sqlite3_finalize(st);
    return rc;
}

void pd_job_row_free(pd_job_row *row)
{
    if (!row) return;
    free(row->spec);
    row->spec = NULL;
}

static pd_status key_ids(const cJSON *key, pd_cache_key *k, pd_error *err)
{
    const char *names[4] = {"substrate", "material_version", "solver_version", "mesh"};
    char *dst[4] = {k->substrate, k->material_version, k->solver_version, k->mesh};
    size_t size[4] = {sizeof k->substrate, sizeof k->material_version, sizeof k->solver_version, sizeof k->mesh};
    memset(k, 0, sizeof *k);
    for (int i = 0; i < 4; i++) {
        const cJSON *v = cJSON_GetObjectItemCaseSensitive(key, names[i]);
        if (!cJSON_IsString(v) || strlen(v->valuestring) >= size[i])
            return pd_fail(err, PD_EINVAL, "job spec: key.%s missing", names[i]);
        memcpy(dst[i], v->valuestring, strlen(v->valuestring) + 1);
    }
    return PD_OK;
}

static long num(const cJSON *obj, const char *name)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(obj, name);
    return cJSON_IsNumber(v) ? (long)v->valuedouble : -1;
}

pd_status pd_job_spec_keys(const char *spec_json, pd_cache_key **keys, size_t *n, pd_error *err)
{
    pd_status rc = PD_OK;
    *keys = NULL;
    *n = 0;
    cJSON *spec = cJSON_Parse(spec_json ? spec_json : "");
    const cJSON *key = cJSON_GetObjectItemCaseSensitive(spec, "key");
    pd_cache_key k;
    if (!spec || !cJSON_IsObject(key)) {
        rc = pd_fail(err, PD_EINVAL, "job spec is not a JSON object with a key");
        goto out;
    }
    if ((rc = key_ids(key, &k, err))) goto out;
    const cJSON *vs = cJSON_GetObjectItemCaseSensitive(spec, "velocities_m_s");
    const cJSON *pts = cJSON_GetObjectItemCaseSensitive(spec, "points");
    if (cJSON_IsArray(
            pts)) { /* a query job (one interactive query): [[velocity_m_s, density_kg_m3, diameter_nm], ...] */
        size_t np = (size_t)cJSON_GetArraySize(pts);
        if (!np || !(*keys = malloc(np * sizeof **keys))) {
            rc = pd_fail(err, np ? PD_ENOMEM : PD_EINVAL, np ? "out of memory" : "job spec: no points");
            goto out;
        }
        for (const cJSON *pt = pts->child; pt; pt = pt->next) {
            int ok = cJSON_IsArray(pt) && cJSON_GetArraySize(pt) == 3;
            k.velocity_m_s = ok ? (long)cJSON_GetArrayItem(pt, 0)->valuedouble : 0;
            k.density_kg_m3 = ok ? (long)cJSON_GetArrayItem(pt, 1)->valuedouble : 0;
            k.diameter_nm = ok ? (long)cJSON_GetArrayItem(pt, 2)->valuedouble : 0;
            if (k.velocity_m_s <= 0 || k.density_kg_m3 <= 0 || k.diameter_nm <= 0) {
                free(*keys);
                *keys = NULL;
                *n = 0;
                rc = pd_fail(err, PD_EINVAL, "job spec: a point is not [velocity, density, diameter]");
                goto out;
            }
            (*keys)[(*n)++] = k;
        }
        goto out;
    }
    if (!vs) { /* a point */
        k.velocity_m_s = num(key, "velocity_m_s");
        k.density_kg_m3 = num(key, "density_kg_m3");
        k.diameter_nm = num(key, "diameter_nm");
        if (k.velocity_m_s <= 0 || k.density_kg_m3 <= 0 || k.diameter_nm <= 0) {
            rc = pd_fail(err, PD_EINVAL, "job spec: key values missing");
            goto out;
        }
        if (!(*keys = malloc(sizeof **keys))) {
            rc = pd_fail(err, PD_ENOMEM, "out of memory");
            goto out;
        }
        (*keys)[0] = k;
        *n = 1;
        goto out;
    }
    const cJSON *rs = cJSON_GetObjectItemCaseSensitive(spec, "densities_kg_m3");
    const cJSON *ds = cJSON_GetObjectItemCaseSensitive(spec, "diameters_nm");
    size_t nv = (size_t)cJSON_GetArraySize(vs), nr = (size_t)cJSON_GetArraySize(rs),
           nd = (size_t)cJSON_GetArraySize(ds);
    if (!cJSON_IsArray(vs) || !cJSON_IsArray(rs) || !cJSON_IsArray(ds) || !nv || !nr || !nd) {
        rc = pd_fail(err, PD_EINVAL, "job spec: grid axes missing");
        goto out;
    }
    if (!(*keys = malloc(nv * nr * nd * sizeof **keys))) {
        rc = pd_fail(err, PD_ENOMEM, "out of memory");
        goto out;
    }
    for (const cJSON *v = vs->child; v; v = v->next)
        for (const cJSON *r = rs->child; r; r = r->next)
            for (const cJSON *d = ds->child; d; d = d->next) {
                k.velocity_m_s = (long)v->valuedouble;
                k.density_kg_m3 = (long)r->valuedouble;
                k.diameter_nm = (long)d->valuedouble;
                (*keys)[(*n)++] = k;
            }
out:
    cJSON_Delete(spec);
    return rc;
}

static cJSON *long_array(const long *v, size_t n)
{
    cJSON *a = cJSON_CreateArray();
    for (size_t i = 0; a && i < n; i++)
        pd_json_add(a, NULL, cJSON_CreateNumber((double)v[i]));
    return a;
}

char *pd_job_map_spec(const pd_cache_key *like, const long *velocity_m_s, size_t nv, const long *density_kg_m3,
                      size_t nr, const long *diameter_nm, size_t nd)
{
    cJSON *spec = cJSON_CreateObject(), *key = cJSON_AddObjectToObject(spec, "key");
    if (!key) {
        cJSON_Delete(spec);
        return NULL;
    }
    cJSON_AddStringToObject(key, "substrate", like->substrate);
    cJSON_AddStringToObject(key, "material_version", like->material_version);
    cJSON_AddStringToObject(key, "solver_version", like->solver_version);
    cJSON_AddStringToObject(key, "mesh", like->mesh);
    pd_json_add(spec, "velocities_m_s", long_array(velocity_m_s, nv));
    pd_json_add(spec, "densities_kg_m3", long_array(density_kg_m3, nr));
    pd_json_add(spec, "diameters_nm", long_array(diameter_nm, nd));
    char *text = cJSON_PrintUnformatted(spec);
    cJSON_Delete(spec);
    return text;
}

pd_status pd_job_latest_map_spec(pd_cache *c, const pd_cache_key *like, long velocity_m_s, const char *process,
                                 char **spec, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *spec = NULL;
#define LATEST_MAP_SQL(match, order)                                                                                   \
    "SELECT spec FROM jobs WHERE grid = json_array(?1, ?2, ?3, ?4, ?6) AND state != 'canceled' " match                 \
    " ORDER BY " order "created_at DESC, rowid DESC LIMIT 1"
    /* the index jobs_by_grid (migration 006): only this grid's jobs are read, not every map and powder row. A
     * velocity grid is found when its velocities bracket velocity_m_s (interpolation between two planes), one
     * holding it exactly first. */
    pd_status rc = prepare(
        db,
        process ? LATEST_MAP_SQL("", "")
                : LATEST_MAP_SQL("AND EXISTS (SELECT 1 FROM json_each(spec, '$.velocities_m_s') WHERE value <= ?5) "
                                 "AND EXISTS (SELECT 1 FROM json_each(spec, '$.velocities_m_s') WHERE value >= ?5)",
                                 "EXISTS (SELECT 1 FROM json_each(spec, '$.velocities_m_s') WHERE value = ?5) "
                                 "DESC, "),
        &st, err);
#undef LATEST_MAP_SQL
    if (rc) return rc;
    sqlite3_bind_text(st, 1, like->substrate, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, like->material_version, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, like->solver_version, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 4, like->mesh, -1, SQLITE_STATIC);
    if (process)
        sqlite3_bind_text(st, 6, process, -1, SQLITE_STATIC);
    else
        sqlite3_bind_int64(st, 5, velocity_m_s); /* ?6 unbound: NULL, as json_array stores a missing process */
    int s = sqlite3_step(st);
    if (s == SQLITE_ROW) {
        const char *t = (const char *)sqlite3_column_text(st, 0);
        if (!(*spec = strdup(t ? t : "{}"))) rc = pd_fail(err, PD_ENOMEM, "out of memory");
    } else if (s != SQLITE_DONE) {
        rc = pd_fail(err, PD_EIO, "map job lookup failed: %s", sqlite3_errmsg(db));
    }
    sqlite3_finalize(st);
    return rc;
}

pd_status pd_job_sweep(pd_cache *c, double max_age_s, long max_final, long *deleted, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *deleted = 0;
    /* Final point and query jobs (grid NULL: map grids stay, GET /v1/maps reads them) older than max_age_s,
     * or beyond the max_final newest; at most 5000 rows a statement, so a write lock is held briefly. */
    pd_status rc =
        prepare(db,
                "DELETE FROM jobs WHERE rowid IN (SELECT rowid FROM jobs WHERE grid IS NULL "
                "AND state IN ('done', 'failed', 'canceled') AND (created_at < strftime('%Y-%m-%dT%H:%M:%fZ', "
                "'now', '-' || ?1 || ' seconds') OR created_at < (SELECT created_at FROM jobs "
                "WHERE grid IS NULL AND state IN ('done', 'failed', 'canceled') ORDER BY created_at DESC "
                "LIMIT 1 OFFSET ?2)) LIMIT 5000)",
                &st, err);
    if (rc) return rc;
    sqlite3_bind_double(st, 1, max_age_s);
    sqlite3_bind_int64(st, 2, max_final > 1 ? max_final - 1 : 0); /* OFFSET: the max_final-th newest */
    for (int round = 0; round < 100; round++) {
        sqlite3_reset(st);
        int s = sqlite3_step(st);
        if (s != SQLITE_DONE) {
            rc = pd_fail(err, PD_EIO, "job retention sweep failed: %s", sqlite3_errmsg(db));
            break;
        }
        int n = sqlite3_changes(db);
        *deleted += n;
        if (n < 5000) break;
    }
    sqlite3_finalize(st);
    /* claims left by a daemon that died and whose keys nobody asked for again */
    if (rc == PD_OK &&
        sqlite3_exec(db, "DELETE FROM claims WHERE lease_until < " NOW_S " - 3600", NULL, NULL, NULL) != SQLITE_OK)
        rc = pd_fail(err, PD_EIO, "claims sweep failed: %s", sqlite3_errmsg(db));
    return rc;
}

/* ---- several daemons on one file ---- */

static char instance_id[64];

static void make_instance_id(void)
{
    char host[32] = "host";
    unsigned char r[4] = {0};
    gethostname(host, sizeof host - 1);
    host[strcspn(host, ":")] = '\0';
    if (getrandom(r, sizeof r, 0) != (ssize_t)sizeof r) memset(r, 0, sizeof r);
    snprintf(instance_id, sizeof instance_id, "%.31s:%ld:%02x%02x%02x%02x", host, (long)getpid(), r[0], r[1], r[2],
             r[3]);
}

const char *pd_job_instance_id(void)
{
    static pthread_once_t once = PTHREAD_ONCE_INIT;
    pthread_once(&once, make_instance_id);
    return instance_id;
}

/* SQL pd_owner_gone(owner): 1 when owner names a process on this host that no longer exists (it was killed:
 * its jobs and claims can be taken at once instead of after its lease), or an earlier life of this pid. */
static void owner_gone(sqlite3_context *ctx, int argc, sqlite3_value **argv)
{
    (void)argc;
    const char *o = (const char *)sqlite3_value_text(argv[0]);
    char host[32] = "host";
    gethostname(host, sizeof host - 1);
    host[strcspn(host, ":")] = '\0';
    size_t n = strlen(host);
    int gone = 0;
    if (o && strncmp(o, host, n) == 0 && o[n] == ':' && strcmp(o, pd_job_instance_id()) != 0) {
        long pid = strtol(o + n + 1, NULL, 10);
        gone = pid > 0 && (pid == (long)getpid() || (kill((pid_t)pid, 0) != 0 && errno == ESRCH));
    }
    sqlite3_result_int(ctx, gone);
}

static pd_status with_owner_gone(sqlite3 *db, pd_error *err)
{
    if (sqlite3_create_function(db, "pd_owner_gone", 1, SQLITE_UTF8, NULL, owner_gone, NULL, NULL) != SQLITE_OK)
        return pd_fail(err, PD_EIO, "cannot register pd_owner_gone: %s", sqlite3_errmsg(db));
    return PD_OK;
}

/* sql prepared with ?1 bound to owner and ?2 to a number of seconds: the shape of the lease statements. */
static pd_status prepare_owner_s(sqlite3 *db, const char *sql, const char *owner, double s, sqlite3_stmt **st,
                                 pd_error *err)
{
    pd_status rc = prepare(db, sql, st, err);
    if (rc) return rc;
    sqlite3_bind_text(*st, 1, owner, -1, SQLITE_STATIC);
    sqlite3_bind_double(*st, 2, s);
    return PD_OK;
}

pd_status pd_job_claim_orphans(pd_cache *c, const char *owner, double lease_s, pd_job_row **rows, size_t *n,
                               pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *rows = NULL;
    *n = 0;
    pd_status rc = with_owner_gone(db, err);
    if (rc ||
        (rc = prepare_owner_s(db,
                              "UPDATE jobs SET owner = ?1, lease_until = " NOW_S " + ?2 WHERE state IN "
                              "('queued', 'running') AND (owner IS NULL OR lease_until IS NULL OR lease_until < " NOW_S
                              " OR pd_owner_gone(owner)) RETURNING " ROW_COLS,
                              owner, lease_s, &st, err)))
        return rc;
    return collect_rows(db, st, rows, n, "claiming jobs", err);
}

pd_status pd_job_owned_stale(pd_cache *c, const char *owner, double idle_s, pd_job_row **rows, size_t *n, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *rows = NULL;
    *n = 0;
    pd_status rc = prepare_owner_s(db,
                                   "SELECT " ROW_COLS " FROM jobs WHERE owner = ?1 AND state IN ('queued', 'running') "
                                   "AND updated_at < strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-' || ?2 || ' seconds')",
                                   owner, idle_s, &st, err);
    return rc ? rc : collect_rows(db, st, rows, n, "listing this instance's idle jobs", err);
}

pd_status pd_job_leases_renew(pd_cache *c, const char *owner, double lease_s, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    pd_status rc = prepare_owner_s(db,
                                   "UPDATE jobs SET lease_until = " NOW_S " + ?2 WHERE owner = ?1 "
                                   "AND state IN ('queued', 'running')",
                                   owner, lease_s, &st, err);
    if (rc || (rc = step_done(db, st, "lease renewal", err))) return rc;
    /* the keys owner is solving now: a solve that outlasts the lease stays owner's, not solved twice */
    rc = prepare_owner_s(db, "UPDATE claims SET lease_until = " NOW_S " + ?2 WHERE owner = ?1", owner, lease_s, &st,
                         err);
    return rc ? rc : step_done(db, st, "claim renewal", err);
}

pd_status pd_job_canceled_for(pd_cache *c, const char *owner, char (*ids)[PD_JOB_ID_LEN + 1], size_t max, size_t *n,
                              pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *n = 0;
    /* a canceled job keeps its lease until its owner has seen the cancel; then the lease is cleared */
    pd_status rc = prepare(db,
                           "UPDATE jobs SET lease_until = NULL WHERE rowid IN (SELECT rowid FROM jobs WHERE owner = ?1 "
                           "AND state = 'canceled' AND lease_until IS NOT NULL LIMIT ?2) RETURNING id",
                           &st, err);
    if (rc) return rc;
    sqlite3_bind_text(st, 1, owner, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 2, (sqlite3_int64)max);
    int s;
    while ((s = sqlite3_step(st)) == SQLITE_ROW)
        if (*n < max) snprintf(ids[(*n)++], PD_JOB_ID_LEN + 1, "%s", (const char *)sqlite3_column_text(st, 0));
    if (s != SQLITE_DONE) rc = pd_fail(err, PD_EIO, "cancel lookup failed: %s", sqlite3_errmsg(db));
    sqlite3_finalize(st);
    return rc;
}

pd_status pd_job_claim_point(pd_cache *c, const char *key, const char *owner, double lease_s, int *mine, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *mine = 0;
    pd_status rc = with_owner_gone(db, err);
    if (rc) return rc;
    rc = prepare(db,
                 "INSERT INTO claims(key, owner, lease_until) VALUES (?1, ?2, " NOW_S " + ?3) "
                 "ON CONFLICT(key) DO UPDATE SET owner = excluded.owner, lease_until = excluded.lease_until "
                 "WHERE claims.owner = excluded.owner OR claims.lease_until < " NOW_S " OR pd_owner_gone(claims.owner) "
                 "RETURNING owner",
                 &st, err);
    if (rc) return rc;
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, owner, -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 3, lease_s);
    int s = sqlite3_step(st);
    if (s == SQLITE_ROW) *mine = 1; /* a row comes back only when the insert or the update happened */
    while (s == SQLITE_ROW)
        s = sqlite3_step(st);
    if (s != SQLITE_DONE) rc = pd_fail(err, PD_EIO, "claiming %s failed: %s", key, sqlite3_errmsg(db));
    sqlite3_finalize(st);
    if (rc) *mine = 0;
    return rc;
}

pd_status pd_job_release_point(pd_cache *c, const char *key, const char *owner, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    pd_status rc = prepare(db, "DELETE FROM claims WHERE key = ?1 AND owner = ?2", &st, err);
    if (rc) return rc;
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, owner, -1, SQLITE_STATIC);
    return step_done(db, st, "claim release", err);
}
