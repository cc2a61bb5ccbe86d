/* db.h — the SQLite file: open a connection (WAL, busy timeout, foreign keys) and migrate the schema.
 * One connection per thread; never share a sqlite3* between threads. */
#ifndef PD_DB_H
#define PD_DB_H
#include "polydep/status.h"

typedef struct sqlite3 sqlite3;

/* Open the database at path, apply the migrations (pd_db_migrate) and close it: what a process does once
 * before it serves (polydepd, and polydepd --migrate-only). *version_out (may be NULL) as below. */
pd_status pd_db_migrate_path(const char *path, int *version_out, pd_error *err);

/* Open (creating if needed) the database at path with WAL journaling and a busy timeout.
 * Does not migrate; call pd_db_migrate once at start-up. */
pd_status pd_db_open(const char *path, sqlite3 **out, pd_error *err);

/* Apply every embedded schema/migrations/NNN_*.sql whose NNN exceeds PRAGMA user_version, each in its
 * own BEGIN IMMEDIATE transaction. *version_out (may be NULL) gets the resulting user_version. */
pd_status pd_db_migrate(sqlite3 *db, int *version_out, pd_error *err);

/* The highest migration number compiled into this binary. */
int pd_db_schema_version(void);

void pd_db_close(sqlite3 *db);

/* PRAGMA quick_check on a read-only connection of its own: PD_OK with why "" when the file is sound, else
 * PD_OK with what is wrong in why (n bytes); an error only when the check cannot run at all (also in why). */
pd_status pd_db_quick_check(const char *path, char *why, size_t n);

/* One writer at a time inside this process (issue 15: D1): our own threads queue here, briefly, so that
 * SQLite's busy timeout only ever waits for other processes (another daemon, polydep merge, sqlite3).
 * Wait at most timeout_ms (< 0: as long as it takes); 0 when held, -1 when the wait ran out. Hold it for
 * SQL only: never while taking another lock. (Process-wide by nature, as SQLite's own file locks are.) */
int pd_db_write_lock(int timeout_ms);
void pd_db_write_unlock(void);

#endif
