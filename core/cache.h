/* cache.h — the SQLite eta cache: canonical keys, one result per key, lookups for maps and interpolation.
 *
 * A key is the canonical form of one impact: the substrate's material set and version, the solver model
 * version, the mesh level, and the inputs rounded to the stated resolutions and stored as integers in
 * SI units (velocity 1 m/s, density 10 kg/m3 = 0.01 g/cm3, diameter 100 nm = 0.1 um). Two queries that
 * round to the same key share one result; a change of solver or material version is a different key.
 * The schema is schema/migrations/002_results.sql, documented in docs/service.md.
 *
 * The store is this file and db.c (open, migrate), jobs.c (job rows), meta.c (metadata and seeding),
 * shard.c (merging files): together they hold every SQL statement of polydep.
 *
 * A pd_cache is one SQLite connection with its prepared statements: use it from one thread at a time.
 * polydepd opens one per worker thread and a small pool for the HTTP threads; `polydep map --shard`
 * and `polydep merge` open their own. */
#ifndef PD_CACHE_H
#define PD_CACHE_H
#include <stddef.h>
#include "polydep/status.h"

#define PD_CACHE_DENSITY_STEP_KG_M3 10 /* 0.01 g/cm3 */
#define PD_CACHE_DIAMETER_STEP_NM 100  /* 0.1 um */
#define PD_CACHE_VELOCITY_STEP_M_S 1
#define PD_CACHE_KEY_MAX 192 /* enough for pd_cache_key_str */

typedef struct pd_cache pd_cache;

typedef struct pd_cache_key {
    char substrate[32];        /* material set id, e.g. "pa6" */
    char material_version[32]; /* its version, e.g. "1" */
    char solver_version[32];   /* PD_SOLVER_MODEL_VERSION */
    char mesh[16];             /* "coarse", "standard", "fine" */
    long velocity_m_s;
    long density_kg_m3;
    long diameter_nm;
} pd_cache_key;

/* One solved point. energy_json is a JSON object (owned by the caller on put, malloc'd on get).
 * history_json (may be NULL) is the solve's energy history and final crater profile (core/solve.c writes it,
 * docs/service.md gives its form): pd_cache_put stores it in result_history in the same transaction as the
 * row; pd_cache_get and pd_cache_list leave it NULL (pd_cache_history_get reads it). */
typedef struct pd_cache_result {
    double eta;
    double rebound_velocity_m_s;
    char end_reason[16]; /* pd_impact_end_str: "separated", "embedded", "time_limit" (no eta: not stored) */
    double max_penetration_m;
    double crater_radius_m;
    double eroded_volume_m3;
    double contact_time_s;
    double energy_drift_frac;
    double artificial_over_internal;
    double wall_time_s;
    long steps;
    char *energy_json;
    char *history_json;
} pd_cache_result;

/* Open (creating and migrating if needed) the cache database at path, WAL, busy timeout, statements
 * prepared. */
pd_status pd_cache_open(const char *path, pd_cache **out, pd_error *err);
void pd_cache_close(pd_cache *c);
/* The underlying connection, for the store's other files only (db.c, jobs.c, meta.c, shard.c: every SQL
 * statement of polydep is in one of them and cache.c; make check holds the rest of the tree to that). */
typedef struct sqlite3 sqlite3;
sqlite3 *pd_cache_db(pd_cache *c);
/* How long calls on c wait for another writer's lock (issue 15: short on HTTP threads). */
void pd_cache_busy_timeout(pd_cache *c, int ms);
/* 1 when the last call on c failed because the disk is full (SQLITE_FULL), or gave up waiting for another
 * writer (SQLITE_BUSY). */
int pd_cache_disk_full(pd_cache *c);
int pd_cache_busy(pd_cache *c);

/* *changed = 1 when the database may differ from what this connection saw at its previous call (always on
 * the first): another connection committed (PRAGMA data_version) or this one wrote rows
 * (sqlite3_total_changes64). Cheap (no table is read): for memos of rendered answers (core/memo.h). */
pd_status pd_cache_changed(pd_cache *c, int *changed, pd_error *err);

/* Round SI inputs to the key's resolutions. Fails (PD_EINVAL) on non-finite or non-positive inputs or
 * identifiers that do not fit. */
pd_status pd_cache_key_make(const char *substrate, const char *material_version, const char *solver_version,
                            const char *mesh, double density_kg_m3, double diameter_m, double velocity_m_s,
                            pd_cache_key *out, pd_error *err);
/* The key as one string, "pa6@1|pd-impact-0.1|coarse|v=300|rho=8960|d=30000": the single-flight map's
 * key and the form shown to users. Returns the length written (truncated at n - 1). */
int pd_cache_key_str(const pd_cache_key *k, char *buf, size_t n);
/* The stable id of the result of k: the 64-bit FNV-1a hash of pd_cache_key_str as 16 lower-case hex digits
 * (the predict answer's result_id, GET /v1/results/{id}/history). */
#define PD_CACHE_RESULT_ID_LEN 17
void pd_cache_result_id(const pd_cache_key *k, char id[PD_CACHE_RESULT_ID_LEN]);
/* *found = 1, *key and *history_json (malloc'd, the caller frees) set when a history is stored under the id;
 * *found = 0 for an unknown id and for a result solved before histories were stored (schema 8). */
pd_status pd_cache_history_get(pd_cache *c, const char *result_id, pd_cache_key *key, char **history_json, int *found,
                               pd_error *err);
/* The key's inputs back in SI units. */
double pd_cache_key_density_kg_m3(const pd_cache_key *k);
double pd_cache_key_diameter_m(const pd_cache_key *k);

/* *found = 1 and *out filled when the key is cached (free out with pd_cache_result_free). */
pd_status pd_cache_get(pd_cache *c, const pd_cache_key *k, pd_cache_result *out, int *found, pd_error *err);
/* Store one result (UPSERT in its own BEGIN IMMEDIATE transaction; an existing row is replaced). */
pd_status pd_cache_put(pd_cache *c, const pd_cache_key *k, const pd_cache_result *r, pd_error *err);
void pd_cache_result_free(pd_cache_result *r);

/* Call fn for every cached row with the same substrate, versions and mesh as like (its numbers are
 * ignored), at velocity_m_s when >= 0 (else all velocities), ordered by velocity, density, diameter.
 * A non-zero return from fn stops the walk. */
typedef int (*pd_cache_row_fn)(void *ctx, const pd_cache_key *k, const pd_cache_result *r);
pd_status pd_cache_list(pd_cache *c, const pd_cache_key *like, long velocity_m_s, pd_cache_row_fn fn, void *ctx,
                        pd_error *err);

/* The box of an interpolation: on each axis the grid values at or below (lo) and at or above (hi) the key's
 * value, taken from a precomputed grid's axes (jobs.h, pd_job_map_grids), never from whatever the cache holds. */
typedef struct pd_cache_bracket {
    long velocity_lo, velocity_hi, density_lo, density_hi, diameter_lo, diameter_hi;
} pd_cache_bracket;

/* Run fn inside one BEGIN IMMEDIATE transaction on the cache connection (commit on PD_OK, else roll
 * back). For batched writes: `polydep merge`, job records. */
pd_status pd_cache_transaction(pd_cache *c, pd_status (*fn)(void *ctx, pd_error *err), void *ctx, pd_error *err);

#endif
