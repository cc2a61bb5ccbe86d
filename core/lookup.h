/* lookup.h — one point of a query against the store: an exact cache hit, else (when allowed) trilinear
 * interpolation over the cached cell around it, else a miss. Every answer of the daemon that reads eta from
 * the cache (point and powder queries, maps) goes through pd_lookup_point, so they agree on what is known.
 *
 * Interpolation is used only inside a precomputed velocity grid (a map job, jobs.h pd_job_map_grids): the
 * cell of its axes around the key, every corner cached with an eta (a perforated or unfinished corner is
 * never interpolated through), no larger than a map cell (PD_LOOKUP_INTERP_MAX_*). An exact hit on such a
 * point is returned as it is: eta NaN (cache.h), which the answers render as verdict "invalid".
 * A sparse cache is solved, not guessed, and an unrelated cached point never changes the corners used. */
#ifndef PD_LOOKUP_H
#define PD_LOOKUP_H
#include "cache.h"

/* The largest cell interpolated across (the default map's spacing is 1 g/cm3, 5 um, 100 m/s). */
#define PD_LOOKUP_INTERP_MAX_DENSITY_KG_M3 2500
#define PD_LOOKUP_INTERP_MAX_DIAMETER_NM 10000
#define PD_LOOKUP_INTERP_MAX_VELOCITY_M_S 100

/* Where a value of eta came from. */
typedef enum pd_source {
    PD_SOURCE_NONE,         /* not known (a miss, or a point not worth solving) */
    PD_SOURCE_CACHE,        /* an exact cached result */
    PD_SOURCE_INTERPOLATED, /* interpolated from cached neighbours (pd_interp says how) */
    PD_SOURCE_SOLVER        /* solved for this query (a miss that a solve answered) */
} pd_source;

/* "none", "cache", "interpolated", "solver": the names the API reports. */
const char *pd_source_str(pd_source s);

/* How an interpolated answer was made: trilinear over the cached corners around the query. */
typedef struct pd_interp {
    int corners;           /* distinct cached points used (2, 4 or 8) */
    double error_estimate; /* half the spread of the corner etas: how far eta may be off */
    pd_cache_bracket box;
} pd_interp;

/* Look k up. *source = PD_SOURCE_CACHE (exact) or PD_SOURCE_INTERPOLATED (allow_interpolation, *ip filled)
 * with *r filled (free it with pd_cache_result_free), or PD_SOURCE_NONE on a miss. A database failure is an
 * error (PD_EIO, PD_ENOMEM; err says which), never a miss, so a cached point is never reported absent. */
pd_status pd_lookup_point(pd_cache *c, const pd_cache_key *k, int allow_interpolation, pd_cache_result *r,
                          pd_source *source, pd_interp *ip, pd_error *err);

#endif
