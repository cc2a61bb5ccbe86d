/* db.h — the SQLite file: open a connection (WAL, busy timeout, foreign keys) and migrate the schema.
 * One connection per thread; never share a sqlite3* between threads. */
#ifndef PD_DB_H
#define PD_DB_H
#include <sqlite3.h>
#include "polydep/status.h"

/* Open (creating if needed) the database at path with WAL journaling and a busy timeout.
 * Does not migrate; call pd_db_migrate once at start-up. */
pd_status pd_db_open(const char *path, sqlite3 **out, pd_error *err);

/* Apply every embedded schema/migrations/NNN_*.sql whose NNN exceeds PRAGMA user_version, each in its
 * own BEGIN IMMEDIATE transaction. *version_out (may be NULL) gets the resulting user_version. */
pd_status pd_db_migrate(sqlite3 *db, int *version_out, pd_error *err);

/* The highest migration number compiled into this binary. */
int pd_db_schema_version(void);

void pd_db_close(sqlite3 *db);

#endif
