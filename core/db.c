/* db.c — SQLite connection set-up and migrations by PRAGMA user_version (sqlite.org/pragma.html).
 *
 * Migrations are the files schema/migrations/NNN_name.sql compiled into the binary (schema/embed.sh).
 * They are applied in ascending NNN; each runs in one BEGIN IMMEDIATE transaction that also sets
 * user_version, so a crash leaves the file at either the old or the new version, never between. */
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sqlite3.h>
#include "db.h"
#include "embedded.h"

#define MIGRATION_PREFIX "schema/migrations/"

pd_status pd_db_open(const char *path, sqlite3 **out, pd_error *err)
{
    sqlite3 *db = NULL;
    char *msg = NULL;
    *out = NULL;
    int rc = sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc != SQLITE_OK) {
        pd_fail(err, PD_EIO, "cannot open database %s: %s", path, db ? sqlite3_errmsg(db) : "out of memory");
        sqlite3_close(db);
        return PD_EIO;
    }
    sqlite3_busy_timeout(db, 5000);
    /* WAL lets readers run beside the one writer; synchronous=FULL (Debian's default) keeps every
     * committed result across power loss. */
    rc =
        sqlite3_exec(db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL; PRAGMA foreign_keys=ON;", NULL, NULL, &msg);
    if (rc != SQLITE_OK) {
        pd_fail(err, PD_EIO, "cannot configure database %s: %s", path, msg ? msg : sqlite3_errmsg(db));
        sqlite3_free(msg);
        sqlite3_close(db);
        return PD_EIO;
    }
    *out = db;
    return PD_OK;
}

void pd_db_close(sqlite3 *db)
{
    sqlite3_close(db);
}

/* The number NNN of an embedded migration path, or -1 if the path is not a migration. */
static int migration_number(const char *path)
{
    size_t n = strlen(MIGRATION_PREFIX);
    if (strncmp(path, MIGRATION_PREFIX, n) != 0) return -1;
    const char *p = path + n;
    if (p[0] < '0' || p[0] > '9') return -1;
    size_t len = strlen(p);
    if (len < 5 || strcmp(p + len - 4, ".sql") != 0) return -1;
    return atoi(p);
}

int pd_db_schema_version(void)
{
    int max = 0;
    for (const pd_embedded_file *f = pd_embedded_files; f->path; f++) {
        int v = migration_number(f->path);
        if (v > max) max = v;
    }
    return max;
}

static pd_status user_version(sqlite3 *db, int *v, pd_error *err)
{
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, NULL) != SQLITE_OK)
        return pd_fail(err, PD_EIO, "cannot read user_version: %s", sqlite3_errmsg(db));
    *v = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : 0;
    sqlite3_finalize(st);
    return PD_OK;
}

pd_status pd_db_migrate(sqlite3 *db, int *version_out, pd_error *err)
{
    int current = 0;
    pd_status rc = user_version(db, &current, err);
    if (rc) return rc;
    int target = pd_db_schema_version();
    if (current > target)
        return pd_fail(err, PD_EINVAL, "database schema version %d is newer than this binary's %d; upgrade polydep",
                       current, target);
    for (int v = current + 1; v <= target; v++) {
        const pd_embedded_file *mig = NULL;
        for (const pd_embedded_file *f = pd_embedded_files; f->path; f++)
            if (migration_number(f->path) == v) mig = f;
        if (!mig) return pd_fail(err, PD_EINTERNAL, "migration %03d is missing from the build", v);
        char *msg = NULL;
        char pragma[64];
        snprintf(pragma, sizeof pragma, "PRAGMA user_version=%d;", v);
        if (sqlite3_exec(db, "BEGIN IMMEDIATE;", NULL, NULL, &msg) != SQLITE_OK ||
            sqlite3_exec(db, (const char *)mig->data, NULL, NULL, &msg) != SQLITE_OK ||
            sqlite3_exec(db, pragma, NULL, NULL, &msg) != SQLITE_OK ||
            sqlite3_exec(db, "COMMIT;", NULL, NULL, &msg) != SQLITE_OK) {
            pd_fail(err, PD_EIO, "migration %s failed: %s", mig->path, msg ? msg : sqlite3_errmsg(db));
            sqlite3_free(msg);
            sqlite3_exec(db, "ROLLBACK;", NULL, NULL, NULL);
            return PD_EIO;
        }
    }
    if (version_out) *version_out = target;
    return PD_OK;
}

static pthread_mutex_t write_mu = PTHREAD_MUTEX_INITIALIZER;

int pd_db_write_lock(int timeout_ms)
{
    if (timeout_ms < 0) return pthread_mutex_lock(&write_mu) == 0 ? 0 : -1;
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    ts.tv_sec += timeout_ms / 1000;
    ts.tv_nsec += (long)(timeout_ms % 1000) * 1000000L;
    if (ts.tv_nsec >= 1000000000L) {
        ts.tv_sec++;
        ts.tv_nsec -= 1000000000L;
    }
    return pthread_mutex_timedlock(&write_mu, &ts) == 0 ? 0 : -1;
}

void pd_db_write_unlock(void)
{
    pthread_mutex_unlock(&write_mu);
}

pd_status pd_db_quick_check(const char *path, char *why, size_t n)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    pd_status rc = PD_OK;
    why[0] = '\0';
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) != SQLITE_OK ||
        sqlite3_prepare_v2(db, "PRAGMA quick_check(1)", -1, &st, NULL) != SQLITE_OK) {
        snprintf(why, n, "the integrity check (PRAGMA quick_check) cannot run: %s",
                 db ? sqlite3_errmsg(db) : "out of memory");
        rc = PD_EIO;
    } else {
        sqlite3_busy_timeout(db, 5000);
        int s = sqlite3_step(st);
        const char *res = s == SQLITE_ROW ? (const char *)sqlite3_column_text(st, 0) : NULL;
        if (!res || strcmp(res, "ok") != 0)
            snprintf(why, n,
                     "the integrity check (PRAGMA quick_check) failed: %s; restore the database from a "
                     "backup or rebuild it",
                     res ? res : sqlite3_errmsg(db));
    }
    sqlite3_finalize(st);
    sqlite3_close(db);
    return rc;
}

pd_status pd_db_migrate_path(const char *path, int *version_out, pd_error *err)
{
    sqlite3 *db = NULL;
    pd_status rc = pd_db_open(path, &db, err);
    if (rc == PD_OK) rc = pd_db_migrate(db, version_out, err);
    pd_db_close(db);
    return rc;
}
