/* jobs.h — job records in the jobs table (schema/migrations/003_jobs.sql, 008): accepted work that survives a
 * restart. A 'point' job is one solve behind a 202; a 'map' job precomputes a grid (background priority); a
 * 'query' job holds the points of one interactive query (a powder query, a batch's misses, a critical-velocity
 * search; its spec names which in "kind" and lists "points"). The in-memory side
 * (queues, single-flight, progress) is pool.c; this file only reads and writes rows, with bound
 * parameters on the caller's connection. */
#ifndef PD_JOBS_H
#define PD_JOBS_H
#include <stddef.h>
#include "cache.h"

#define PD_JOB_ID_LEN 32 /* hex characters; 128 random bits, so an id is also a capability */

typedef enum pd_job_kind { PD_JOB_POINT, PD_JOB_MAP, PD_JOB_QUERY } pd_job_kind;
#define PD_JOB_KINDS 3
typedef enum pd_job_state { PD_JOB_QUEUED, PD_JOB_RUNNING, PD_JOB_DONE, PD_JOB_FAILED, PD_JOB_CANCELED } pd_job_state;

typedef struct pd_job_row {
    char id[PD_JOB_ID_LEN + 1];
    pd_job_kind kind;
    int priority; /* 0 interactive, 1 background */
    pd_job_state state;
    char *spec; /* JSON, malloc'd */
    long total, done, failed;
    char error[256];
    char created_at[32], updated_at[32];
    char owner[64]; /* insert: the instance that owns the job (pd_job_instance_id), "" = none */
    double lease_s; /* insert: the owner's lease, from now */
} pd_job_row;

/* A fresh random id (getrandom). */
pd_status pd_job_new_id(char id[PD_JOB_ID_LEN + 1], pd_error *err);
int pd_job_id_valid(const char *id);

pd_status pd_job_insert(pd_cache *c, const pd_job_row *row, pd_error *err);
/* Raise done/failed to at least the given counts and set the state unless the row is already final
 * (done, failed, canceled) — so out-of-order writers never move a job backwards. */
pd_status pd_job_progress(pd_cache *c, const char *id, long done, long failed, pd_job_state state, const char *error,
                          pd_error *err);
/* Mark canceled unless final; *changed = 0 when the row was final already (nothing written). */
pd_status pd_job_cancel(pd_cache *c, const char *id, int *changed, pd_error *err);
/* *found = 1 and *row filled (free with pd_job_row_free). */
pd_status pd_job_get(pd_cache *c, const char *id, pd_job_row *row, int *found, pd_error *err);
/* Unfinished jobs (queued or running), oldest first; *rows malloc'd, free each and the array. */
pd_status pd_job_unfinished(pd_cache *c, pd_job_row **rows, size_t *n, pd_error *err);
void pd_job_row_free(pd_job_row *row);

/* The cache keys a job's spec names: one for a point job ({"key":{...}}), the grid for a map job
 * ({"key":{substrate, versions, mesh}, "velocities_m_s":[..], "densities_kg_m3":[..], "diameters_nm":[..]},
 * velocity outermost, diameter innermost), the points of a query job ({"key":{substrate, versions, mesh},
 * "points":[[velocity_m_s, density_kg_m3, diameter_nm], ..]}). *keys malloc'd. */
pd_status pd_job_spec_keys(const char *spec_json, pd_cache_key **keys, size_t *n, pd_error *err);
/* The spec of a map job over the grid (integers in the cache's units); malloc'd JSON text. */
char *pd_job_map_spec(const pd_cache_key *like, const long *velocity_m_s, size_t nv, const long *density_kg_m3,
                      size_t nr, const long *diameter_nm, size_t nd); /* free with cJSON_free */

/* The spec of the newest map job whose key matches like (substrate, versions, mesh) and whose grid has
 * velocity_m_s or brackets it between two of its velocity planes (process NULL; one that has it first), or that was
 * asked for those process settings (pd_query_process_tag); *spec NULL when there is none (else malloc'd). */
pd_status pd_job_latest_map_spec(pd_cache *c, const pd_cache_key *like, long velocity_m_s, const char *process,
                                 char **spec, pd_error *err);

/* The axes of a precomputed velocity grid (a map job without process settings), in the cache's units. */
#define PD_JOB_AXIS_MAX 64
#define PD_JOB_GRIDS_MAX 16
typedef struct pd_map_axes {
    size_t nv, nr, nd;
    long velocity_m_s[PD_JOB_AXIS_MAX], density_kg_m3[PD_JOB_AXIS_MAX], diameter_nm[PD_JOB_AXIS_MAX]; /* ascending */
} pd_map_axes;

/* The velocity grids that were asked for with like's substrate, versions and mesh (map jobs, newest first, at
 * most PD_JOB_GRIDS_MAX): the boxes interpolation may use. *n is 0 when there is none; *grids malloc'd (free it)
 * when *n > 0. */
pd_status pd_job_map_grids(pd_cache *c, const pd_cache_key *like, pd_map_axes **grids, size_t *n, pd_error *err);

/* Jobs still to finish, for /metrics: queued[kind] and running[kind] for each pd_job_kind. */
pd_status pd_job_counts(pd_cache *c, long queued[PD_JOB_KINDS], long running[PD_JOB_KINDS], pd_error *err);
/* ---- several daemons on one file (migration 007, issue 15: D6) ---- */

/* This process's instance id, "host:pid:random" (fixed for the life of the process). */
const char *pd_job_instance_id(void);
/* This instance's unfinished rows not written for idle_s seconds (*rows as pd_job_unfinished): the lease
 * thread requeues those no live job backs, so a row its owner forgot is not renewed forever unfinished. */
pd_status pd_job_owned_stale(pd_cache *c, const char *owner, double idle_s, pd_job_row **rows, size_t *n,
                             pd_error *err);
/* Take over the unfinished jobs (queued, running) that nobody holds: no owner, a lease past its end, or an
 * owner process on this host that is gone. One statement, so two instances never both take a job. *rows
 * as pd_job_unfinished. */
pd_status pd_job_claim_orphans(pd_cache *c, const char *owner, double lease_s, pd_job_row **rows, size_t *n,
                               pd_error *err);
/* Extend the leases of owner's unfinished jobs and of its point claims (the keys it is solving). */
pd_status pd_job_leases_renew(pd_cache *c, const char *owner, double lease_s, pd_error *err);
/* Owner's jobs canceled (by any instance) since the last call: their ids into ids (at most max), *n. */
pd_status pd_job_canceled_for(pd_cache *c, const char *owner, char (*ids)[PD_JOB_ID_LEN + 1], size_t max, size_t *n,
                              pd_error *err);
/* Claim the solve of key for owner: *mine = 1 when it is owner's now (it was free, expired, its holder gone,
 * or owner's already), 0 when another live instance is solving it. */
pd_status pd_job_claim_point(pd_cache *c, const char *key, const char *owner, double lease_s, int *mine, pd_error *err);
/* Give the claim back (the result is stored, or the solve stopped). */
pd_status pd_job_release_point(pd_cache *c, const char *key, const char *owner, pd_error *err);

/* Retention: delete final point and query jobs (not map grids) created more than max_age_s ago or beyond the
 * max_final newest final ones; *deleted rows. */
pd_status pd_job_sweep(pd_cache *c, double max_age_s, long max_final, long *deleted, pd_error *err);

const char *pd_job_state_str(pd_job_state s);
const char *pd_job_kind_str(pd_job_kind k);

#endif
