/* cache.c — the SQLite eta cache (cache.h). Statements are prepared once per connection and reset after
 * every use so no read transaction stays open; writes run in BEGIN IMMEDIATE so a busy writer waits for
 * the busy timeout instead of failing on a lock upgrade (sqlite.org/lang_transaction.html). Every statement binds
 * its values; no SQL is built from input. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sqlite3.h>
#include "cache.h"
#include "db.h"

enum { ST_GET, ST_PUT, ST_LIST_V, ST_LIST_ALL, ST_DATA_VERSION, ST_HIST_PUT, ST_HIST_GET, ST_COUNT };

#define KEY_WHERE "substrate=?1 AND material_version=?2 AND solver_version=?3 AND mesh=?4"
#define RESULT_COLS                                                                                                    \
    "eta, rebound_velocity_m_s, end_reason, max_penetration_m, crater_radius_m, eroded_volume_m3, "                    \
    "contact_time_s, energy_drift_frac, artificial_over_internal, wall_time_s, steps, energy_json"

static const char *const sql[ST_COUNT] = {
    [ST_GET] = "SELECT " RESULT_COLS " FROM results WHERE " KEY_WHERE
               " AND velocity_m_s=?5 AND density_kg_m3=?6 AND diameter_nm=?7",
    [ST_PUT] = "INSERT INTO results(substrate, material_version, solver_version, mesh, velocity_m_s, "
               "density_kg_m3, diameter_nm, " RESULT_COLS ") VALUES (?1,?2,?3,?4,?5,?6,?7,?8,?9,?10,?11,"
               "?12,?13,?14,?15,?16,?17,?18,?19) ON CONFLICT DO UPDATE SET eta=excluded.eta, "
               "rebound_velocity_m_s=excluded.rebound_velocity_m_s, end_reason=excluded.end_reason, "
               "max_penetration_m=excluded.max_penetration_m, crater_radius_m=excluded.crater_radius_m, "
               "eroded_volume_m3=excluded.eroded_volume_m3, contact_time_s=excluded.contact_time_s, "
               "energy_drift_frac=excluded.energy_drift_frac, "
               "artificial_over_internal=excluded.artificial_over_internal, "
               "wall_time_s=excluded.wall_time_s, steps=excluded.steps, energy_json=excluded.energy_json",
    [ST_LIST_V] = "SELECT velocity_m_s, density_kg_m3, diameter_nm, " RESULT_COLS " FROM results WHERE " KEY_WHERE
                  " AND velocity_m_s=?5 ORDER BY velocity_m_s, density_kg_m3, diameter_nm",
    [ST_LIST_ALL] = "SELECT velocity_m_s, density_kg_m3, diameter_nm, " RESULT_COLS " FROM results WHERE " KEY_WHERE
                    " ORDER BY velocity_m_s, density_kg_m3, diameter_nm",
    [ST_DATA_VERSION] = "PRAGMA data_version",
    [ST_HIST_PUT] = "INSERT INTO result_history(substrate, material_version, solver_version, mesh, velocity_m_s, "
                    "density_kg_m3, diameter_nm, result_id, history_json) VALUES (?1,?2,?3,?4,?5,?6,?7,?8,?9) "
                    "ON CONFLICT DO UPDATE SET result_id=excluded.result_id, history_json=excluded.history_json",
    [ST_HIST_GET] = ("SELECT substrate, material_version, solver_version, mesh, velocity_m_s, density_kg_m3, "
                     "diameter_nm, history_json FROM result_history WHERE result_id=?1"),
};

struct pd_cache {
    sqlite3 *db;
    sqlite3_stmt *st[ST_COUNT];
    int seen;                    /* pd_cache_changed has run once */
    long long data_version;      /* PRAGMA data_version at its last call: others' commits */
    sqlite3_int64 total_changes; /* sqlite3_total_changes64 at its last call: this connection's writes */
};

pd_status pd_cache_open(const char *path, pd_cache **out, pd_error *err)
{
    pd_status rc;
    *out = NULL;
    pd_cache *c = calloc(1, sizeof *c);
    if (!c) return pd_fail(err, PD_ENOMEM, "out of memory opening the cache");
    if ((rc = pd_db_open(path, &c->db, err)) || (rc = pd_db_migrate(c->db, NULL, err))) goto fail;
    for (int i = 0; i < ST_COUNT; i++) {
        if (sqlite3_prepare_v3(c->db, sql[i], -1, SQLITE_PREPARE_PERSISTENT, &c->st[i], NULL) != SQLITE_OK) {
            rc = pd_fail(err, PD_EIO, "cannot prepare cache statement %d: %s", i, sqlite3_errmsg(c->db));
            goto fail;
        }
    }
    *out = c;
    return PD_OK;
fail:
    pd_cache_close(c);
    return rc;
}

void pd_cache_close(pd_cache *c)
{
    if (!c) return;
    for (int i = 0; i < ST_COUNT; i++)
        sqlite3_finalize(c->st[i]);
    pd_db_close(c->db);
    free(c);
}

sqlite3 *pd_cache_db(pd_cache *c)
{
    return c->db;
}

pd_status pd_cache_changed(pd_cache *c, int *changed, pd_error *err)
{
    sqlite3_stmt *st = c->st[ST_DATA_VERSION];
    *changed = 1;
    int s = sqlite3_step(st);
    long long v = s == SQLITE_ROW ? sqlite3_column_int64(st, 0) : 0;
    sqlite3_reset(st);
    if (s != SQLITE_ROW) return pd_fail(err, PD_EIO, "cannot read the data version: %s", sqlite3_errmsg(c->db));
    sqlite3_int64 n = sqlite3_total_changes64(c->db);
    *changed = !c->seen || v != c->data_version || n != c->total_changes;
    c->seen = 1;
    c->data_version = v;
    c->total_changes = n;
    return PD_OK;
}

static pd_status copy_id(char *dst, size_t n, const char *src, const char *what, pd_error *err)
{
    if (!src || !src[0] || strlen(src) >= n) return pd_fail(err, PD_EINVAL, "cache key: %s is empty or too long", what);
    memcpy(dst, src, strlen(src) + 1);
    return PD_OK;
}

/* Round x to the nearest multiple of step (x > 0), as an integer. */
static long round_to(double x, long step)
{
    return (long)llround(x / (double)step) * step;
}

pd_status pd_cache_key_make(const char *substrate, const char *material_version, const char *solver_version,
                            const char *mesh, double density_kg_m3, double diameter_m, double velocity_m_s,
                            pd_cache_key *out, pd_error *err)
{
    pd_status rc;
    memset(out, 0, sizeof *out);
    if ((rc = copy_id(out->substrate, sizeof out->substrate, substrate, "substrate", err)) ||
        (rc =
             copy_id(out->material_version, sizeof out->material_version, material_version, "material version", err)) ||
        (rc = copy_id(out->solver_version, sizeof out->solver_version, solver_version, "solver version", err)) ||
        (rc = copy_id(out->mesh, sizeof out->mesh, mesh, "mesh", err)))
        return rc;
    if (!isfinite(density_kg_m3) || !isfinite(diameter_m) || !isfinite(velocity_m_s) || density_kg_m3 <= 0 ||
        diameter_m <= 0 || velocity_m_s <= 0 || density_kg_m3 > 1e6 || diameter_m > 1 || velocity_m_s > 1e5)
        return pd_fail(err, PD_EINVAL, "cache key: inputs must be finite and positive");
    out->density_kg_m3 = round_to(density_kg_m3, PD_CACHE_DENSITY_STEP_KG_M3);
    out->diameter_nm = round_to(diameter_m * 1e9, PD_CACHE_DIAMETER_STEP_NM);
    out->velocity_m_s = round_to(velocity_m_s, PD_CACHE_VELOCITY_STEP_M_S);
    if (out->density_kg_m3 <= 0 || out->diameter_nm <= 0 || out->velocity_m_s <= 0)
        return pd_fail(err, PD_EINVAL, "cache key: inputs round to zero");
    return PD_OK;
}

int pd_cache_key_str(const pd_cache_key *k, char *buf, size_t n)
{
    int w = snprintf(buf, n, "%s@%s|%s|%s|v=%ld|rho=%ld|d=%ld", k->substrate, k->material_version, k->solver_version,
                     k->mesh, k->velocity_m_s, k->density_kg_m3, k->diameter_nm);
    return w < 0 ? 0 : (w >= (int)n ? (int)n - 1 : w);
}

void pd_cache_result_id(const pd_cache_key *k, char id[PD_CACHE_RESULT_ID_LEN])
{
    char ks[PD_CACHE_KEY_MAX];
    int n = pd_cache_key_str(k, ks, sizeof ks);
    /* FNV-1a, 64 bit (Fowler, Noll, Vo; IETF draft-eastlake-fnv) */
    unsigned long long h = 14695981039346656037ull;
    for (int i = 0; i < n; i++) {
        h ^= (unsigned char)ks[i];
        h *= 1099511628211ull;
    }
    snprintf(id, PD_CACHE_RESULT_ID_LEN, "%016llx", h);
}

double pd_cache_key_density_kg_m3(const pd_cache_key *k)
{
    return (double)k->density_kg_m3;
}

double pd_cache_key_diameter_m(const pd_cache_key *k)
{
    return 1e-9 * (double)k->diameter_nm;
}

static void bind_ids(sqlite3_stmt *st, const pd_cache_key *k)
{
    sqlite3_bind_text(st, 1, k->substrate, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, k->material_version, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, k->solver_version, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 4, k->mesh, -1, SQLITE_STATIC);
}

static void done_with(sqlite3_stmt *st)
{
    sqlite3_reset(st);
    sqlite3_clear_bindings(st);
}

/* Read the RESULT_COLS starting at column first. */
static pd_status read_result(sqlite3_stmt *st, int first, pd_cache_result *r, pd_error *err)
{
    memset(r, 0, sizeof *r);
    r->eta = sqlite3_column_double(st, first + 0);
    r->rebound_velocity_m_s = sqlite3_column_double(st, first + 1);
    const unsigned char *end = sqlite3_column_text(st, first + 2);
    snprintf(r->end_reason, sizeof r->end_reason, "%s", end ? (const char *)end : "");
    if (pd_cache_end_has_no_eta(r->end_reason)) r->eta = NAN; /* the column holds PD_CACHE_ETA_NONE */
    r->max_penetration_m = sqlite3_column_double(st, first + 3);
    r->crater_radius_m = sqlite3_column_double(st, first + 4);
    r->eroded_volume_m3 = sqlite3_column_double(st, first + 5);
    r->contact_time_s = sqlite3_column_double(st, first + 6);
    r->energy_drift_frac = sqlite3_column_double(st, first + 7);
    r->artificial_over_internal = sqlite3_column_double(st, first + 8);
    r->wall_time_s = sqlite3_column_double(st, first + 9);
    r->steps = (long)sqlite3_column_int64(st, first + 10);
    const unsigned char *ej = sqlite3_column_text(st, first + 11);
    r->energy_json = strdup(ej ? (const char *)ej : "{}");
    if (!r->energy_json) return pd_fail(err, PD_ENOMEM, "out of memory reading the cache");
    return PD_OK;
}

int pd_cache_end_has_no_eta(const char *end_reason)
{
    return strcmp(end_reason, "perforated") == 0 || strcmp(end_reason, "unfinished") == 0;
}

int pd_cache_result_has_eta(const pd_cache_result *r)
{
    return !isnan(r->eta);
}

void pd_cache_result_free(pd_cache_result *r)
{
    if (!r) return;
    free(r->energy_json);
    free(r->history_json);
    r->energy_json = r->history_json = NULL;
}

pd_status pd_cache_get(pd_cache *c, const pd_cache_key *k, pd_cache_result *out, int *found, pd_error *err)
{
    sqlite3_stmt *st = c->st[ST_GET];
    pd_status rc = PD_OK;
    *found = 0;
    bind_ids(st, k);
    sqlite3_bind_int64(st, 5, k->velocity_m_s);
    sqlite3_bind_int64(st, 6, k->density_kg_m3);
    sqlite3_bind_int64(st, 7, k->diameter_nm);
    int s = sqlite3_step(st);
    if (s == SQLITE_ROW) {
        rc = read_result(st, 0, out, err);
        *found = rc == PD_OK;
    } else if (s != SQLITE_DONE) {
        rc = pd_fail(err, PD_EIO, "cache lookup failed: %s", sqlite3_errmsg(c->db));
    }
    done_with(st);
    return rc;
}

static pd_status exec(pd_cache *c, const char *what, pd_error *err)
{
    char *msg = NULL;
    if (sqlite3_exec(c->db, what, NULL, NULL, &msg) == SQLITE_OK) return PD_OK;
    pd_fail(err, PD_EIO, "%s failed: %s", what, msg ? msg : sqlite3_errmsg(c->db));
    sqlite3_free(msg);
    return PD_EIO;
}

pd_status pd_cache_put(pd_cache *c, const pd_cache_key *k, const pd_cache_result *r, pd_error *err)
{
    sqlite3_stmt *st = c->st[ST_PUT];
    int own_tx = sqlite3_get_autocommit(c->db);
    pd_status rc;
    int no_eta = pd_cache_end_has_no_eta(r->end_reason);
    if (isnan(r->eta) != no_eta)
        return pd_fail(err, PD_EINVAL,
                       "cache write: eta %g with end '%s' (only perforated and unfinished runs have none)", r->eta,
                       r->end_reason);
    if (own_tx && (rc = exec(c, "BEGIN IMMEDIATE", err))) return rc;
    bind_ids(st, k);
    sqlite3_bind_int64(st, 5, k->velocity_m_s);
    sqlite3_bind_int64(st, 6, k->density_kg_m3);
    sqlite3_bind_int64(st, 7, k->diameter_nm);
    sqlite3_bind_double(st, 8, no_eta ? PD_CACHE_ETA_NONE : r->eta);
    sqlite3_bind_double(st, 9, r->rebound_velocity_m_s);
    sqlite3_bind_text(st, 10, r->end_reason, -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 11, r->max_penetration_m);
    sqlite3_bind_double(st, 12, r->crater_radius_m);
    sqlite3_bind_double(st, 13, r->eroded_volume_m3);
    sqlite3_bind_double(st, 14, r->contact_time_s);
    sqlite3_bind_double(st, 15, r->energy_drift_frac);
    sqlite3_bind_double(st, 16, r->artificial_over_internal);
    sqlite3_bind_double(st, 17, r->wall_time_s);
    sqlite3_bind_int64(st, 18, r->steps);
    sqlite3_bind_text(st, 19, r->energy_json ? r->energy_json : "{}", -1, SQLITE_STATIC);
    int s = sqlite3_step(st);
    done_with(st);
    if (s == SQLITE_DONE && r->history_json) { /* the history in the same transaction as its result */
        char id[PD_CACHE_RESULT_ID_LEN];
        pd_cache_result_id(k, id);
        st = c->st[ST_HIST_PUT];
        bind_ids(st, k);
        sqlite3_bind_int64(st, 5, k->velocity_m_s);
        sqlite3_bind_int64(st, 6, k->density_kg_m3);
        sqlite3_bind_int64(st, 7, k->diameter_nm);
        sqlite3_bind_text(st, 8, id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 9, r->history_json, -1, SQLITE_STATIC);
        s = sqlite3_step(st);
        done_with(st);
    }
    if (s != SQLITE_DONE) {
        rc = pd_fail(err, PD_EIO, "cache write failed: %s", sqlite3_errmsg(c->db));
        if (own_tx) sqlite3_exec(c->db, "ROLLBACK", NULL, NULL, NULL);
        return rc;
    }
    return own_tx ? exec(c, "COMMIT", err) : PD_OK;
}

pd_status pd_cache_history_get(pd_cache *c, const char *result_id, pd_cache_key *key, char **history_json, int *found,
                               pd_error *err)
{
    sqlite3_stmt *st = c->st[ST_HIST_GET];
    pd_status rc = PD_OK;
    *found = 0;
    *history_json = NULL;
    memset(key, 0, sizeof *key);
    sqlite3_bind_text(st, 1, result_id, -1, SQLITE_STATIC);
    int s = sqlite3_step(st);
    if (s == SQLITE_ROW) {
        const char *ids[4];
        for (int i = 0; i < 4; i++)
            ids[i] = (const char *)sqlite3_column_text(st, i);
        rc = pd_cache_key_make(ids[0], ids[1], ids[2], ids[3], 1000, 1e-6, 1, key, err); /* numbers set below */
        key->velocity_m_s = (long)sqlite3_column_int64(st, 4);
        key->density_kg_m3 = (long)sqlite3_column_int64(st, 5);
        key->diameter_nm = (long)sqlite3_column_int64(st, 6);
        const unsigned char *h = sqlite3_column_text(st, 7);
        if (rc == PD_OK && !(*history_json = strdup(h ? (const char *)h : "{}")))
            rc = pd_fail(err, PD_ENOMEM, "out of memory reading a result history");
        *found = rc == PD_OK;
    } else if (s != SQLITE_DONE) {
        rc = pd_fail(err, PD_EIO, "history lookup failed: %s", sqlite3_errmsg(c->db));
    }
    done_with(st);
    return rc;
}

pd_status pd_cache_list(pd_cache *c, const pd_cache_key *like, long velocity_m_s, pd_cache_row_fn fn, void *ctx,
                        pd_error *err)
{
    sqlite3_stmt *st = c->st[velocity_m_s >= 0 ? ST_LIST_V : ST_LIST_ALL];
    pd_status rc = PD_OK;
    pd_cache_key k = *like;
    bind_ids(st, like);
    if (velocity_m_s >= 0) sqlite3_bind_int64(st, 5, velocity_m_s);
    int s;
    while ((s = sqlite3_step(st)) == SQLITE_ROW) {
        pd_cache_result r;
        k.velocity_m_s = (long)sqlite3_column_int64(st, 0);
        k.density_kg_m3 = (long)sqlite3_column_int64(st, 1);
        k.diameter_nm = (long)sqlite3_column_int64(st, 2);
        if ((rc = read_result(st, 3, &r, err))) break;
        int stop = fn(ctx, &k, &r);
        pd_cache_result_free(&r);
        if (stop) break;
    }
    if (rc == PD_OK && s != SQLITE_ROW && s != SQLITE_DONE)
        rc = pd_fail(err, PD_EIO, "cache listing failed: %s", sqlite3_errmsg(c->db));
    done_with(st);
    return rc;
}

pd_status pd_cache_transaction(pd_cache *c, pd_status (*fn)(void *ctx, pd_error *err), void *ctx, pd_error *err)
{
    pd_status rc = exec(c, "BEGIN IMMEDIATE", err);
    if (rc) return rc;
    rc = fn(ctx, err);
    if (rc == PD_OK) rc = exec(c, "COMMIT", err);
    if (rc) sqlite3_exec(c->db, "ROLLBACK", NULL, NULL, NULL);
    return rc;
}

void pd_cache_busy_timeout(pd_cache *c, int ms)
{
    sqlite3_busy_timeout(c->db, ms);
}

int pd_cache_disk_full(pd_cache *c)
{
    return (sqlite3_errcode(c->db) & 0xff) == SQLITE_FULL;
}

int pd_cache_busy(pd_cache *c)
{
    return (sqlite3_errcode(c->db) & 0xff) == SQLITE_BUSY;
}
