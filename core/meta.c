/* meta.c — the meta and material_sets tables (meta.h), with bound parameters on the caller's connection. */
#include <sqlite3.h>
#include "meta.h"

pd_status pd_meta_seeded(pd_cache *c, int *seeded, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st = NULL;
    *seeded = 0;
    if (sqlite3_prepare_v2(db, "SELECT 1 FROM meta WHERE key = 'seeded'", -1, &st, NULL) != SQLITE_OK)
        return pd_fail(err, PD_EIO, "cannot read meta: %s", sqlite3_errmsg(db));
    *seeded = sqlite3_step(st) == SQLITE_ROW;
    sqlite3_finalize(st);
    return PD_OK;
}

pd_status pd_meta_mark_seeded(pd_cache *c, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    if (sqlite3_exec(db, "INSERT OR IGNORE INTO meta(key, value) VALUES ('seeded', strftime('%Y-%m-%dT%H:%M:%SZ'))",
                     NULL, NULL, NULL) != SQLITE_OK)
        return pd_fail(err, PD_EIO, "cannot record the seeding: %s", sqlite3_errmsg(db));
    return PD_OK;
}

pd_status pd_meta_record_material_set(pd_cache *c, const char *id, const char *version, const char *json, pd_error *err)
{
    sqlite3 *db = pd_cache_db(c);
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db, "INSERT OR IGNORE INTO material_sets(id, version, json) VALUES (?1, ?2, ?3)", -1, &st,
                           NULL) != SQLITE_OK)
        return pd_fail(err, PD_EIO, "cannot seed material sets: %s", sqlite3_errmsg(db));
    sqlite3_bind_text(st, 1, id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, version, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, json ? json : "{}", -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) return pd_fail(err, PD_EIO, "cannot seed material sets: %s", sqlite3_errmsg(db));
    return PD_OK;
}
