/* jobs.c — job rows (jobs.h). Statements are prepared per call: jobs are written once per accepted job and
 * once per finished point, far less often than the cache is read. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <cjson/cJSON.h>
#include "jobs.h"
#include "jsonutil.h"

static const char *const state_names[] = {"queued", "running", "done", "failed", "canceled"};

const char *pd_job_state_str(pd_job_state s)
{
    return (unsigned)s < 5 ? state_names[s] : "unknown";
}

const char *pd_job_kind_str(pd_job_kind k)
{
    return k == PD_JOB_MAP ? "map" : "point";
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
    pd_status rc = prepare(db,
                           "INSERT INTO jobs(id, kind, priority, state, spec, total, done, failed) "
                           "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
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

pd_status pd_job_cancel(pd_cache *c, const char *id, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    pd_status rc = prepare(db,
                           "UPDATE jobs SET state = 'canceled', updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') "
                           "WHERE id = ?1 AND state NOT IN ('done', 'failed', 'canceled')",
                           &st, err);
    if (rc) return rc;
    sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    return step_done(db, st, "job cancel", err);
}

#define ROW_COLS "id, kind, priority, state, spec, total, done, failed, error, created_at, updated_at"

static pd_status read_row(sqlite3_stmt *st, pd_job_row *r, pd_error *err)
{
    memset(r, 0, sizeof *r);
    snprintf(r->id, sizeof r->id, "%s", (const char *)sqlite3_column_text(st, 0));
    const char *kind = (const char *)sqlite3_column_text(st, 1);
    r->kind = kind && strcmp(kind, "map") == 0 ? PD_JOB_MAP : PD_JOB_POINT;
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

pd_status pd_job_unfinished(pd_cache *c, pd_job_row **rows, size_t *n, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st;
    *rows = NULL;
    *n = 0;
    size_t cap = 0;
    pd_status rc = prepare(db,
                           "SELECT " ROW_COLS " FROM jobs WHERE state IN ('queued', 'running') "
                           "ORDER BY priority, created_at",
                           &st, err);
    if (rc) return rc;
    int s;
    while ((s = sqlite3_step(st)) == SQLITE_ROW) {
        if (*n == cap) {
            size_t ncap = cap ? 2 * cap : 16;
            pd_job_row *grown = realloc(*rows, ncap * sizeof **rows);
            if (!grown) {
                rc = pd_fail(err, PD_ENOMEM, "out of memory loading jobs");
                break;
            }
            *rows = grown;
            cap = ncap;
        }
        if ((rc = read_row(st, &(*rows)[*n], err))) break;
        (*n)++;
    }
    if (rc == PD_OK && s != SQLITE_DONE) rc = pd_fail(err, PD_EIO, "job listing failed: %s", sqlite3_errmsg(db));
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
    if (cJSON_IsArray(pts)) { /* a group (one powder query): [[velocity_m_s, density_kg_m3, diameter_nm], ...] */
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
#define LATEST_MAP_SQL(match)                                                                                          \
    "SELECT spec FROM jobs WHERE kind = 'map' AND state != 'canceled' "                                                \
    "AND json_extract(spec, '$.key.substrate') = ?1 AND json_extract(spec, '$.key.material_version') = ?2 "            \
    "AND json_extract(spec, '$.key.solver_version') = ?3 AND json_extract(spec, '$.key.mesh') = ?4 " match             \
    " ORDER BY created_at DESC, rowid DESC LIMIT 1"
    pd_status rc =
        prepare(db,
                process ? LATEST_MAP_SQL("AND json_extract(spec, '$.process') = ?6")
                        : LATEST_MAP_SQL("AND json_extract(spec, '$.process') IS NULL AND EXISTS "
                                         "(SELECT 1 FROM json_each(spec, '$.velocities_m_s') WHERE value = ?5)"),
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
        sqlite3_bind_int64(st, 5, velocity_m_s);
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
