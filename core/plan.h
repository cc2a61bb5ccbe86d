/* plan.h — one prediction query's way to its answer: query -> nodes -> keys -> lookup -> misses.
 *
 * A point query is a plan of one node of weight 1 at its diameter and velocity. A powder query's nodes are
 * the n equal-mass slices of its size distribution (psd.h pd_psd_nodes, docs/coverage.md section 5), each
 * weighted by its mass fraction, at the impact velocity its spray settings give it (nozzle.h, one solve per
 * node and one at the D50) or at the query's velocity. A node that impacts within the solver's velocity range
 * has a cache key (solve.h pd_solve_key, the diameter clamped to the solver's range); one below it is taken as
 * not depositing (eta 0) and has none. pd_plan_lookup reads every key not yet had (lookup.h: an exact hit or
 * an interpolation); pd_plan_keys lists the distinct keys, which the daemon hands to its pool; the document is
 * render.h's. Nothing here knows HTTP: what the plan needs of its host (the mesh, the memoised nozzle model,
 * the counted lookup) comes in a pd_plan_env. */
#ifndef PD_PLAN_H
#define PD_PLAN_H
#include <stddef.h>
#include "cache.h"
#include "lookup.h"
#include "query.h"
#include "substrates.h"
#include "polydep/nozzle.h"
#include "polydep/psd.h"

typedef enum pd_plan_kind {
    PD_PLAN_POINT, /* one node of weight 1: the point query's document (render.h) */
    PD_PLAN_POWDER /* psd, process or spray: the distribution's document */
} pd_plan_kind;

/* The nozzle model (nozzle.h pd_nozzle_solve's contract), e.g. memoised and charged to a client's budget. */
typedef pd_status (*pd_plan_nozzle_fn)(void *ctx, const pd_nozzle_input *in, pd_nozzle_result *out, pd_error *err);
/* One point's lookup (lookup.h pd_lookup_point's contract), e.g. counted in the daemon's metrics. */
typedef pd_status (*pd_plan_lookup_fn)(void *ctx, pd_cache *c, const pd_cache_key *k, int allow_interpolation,
                                       pd_cache_result *r, pd_source *source, pd_interp *ip, pd_error *err);

/* What a plan is made in. */
typedef struct pd_plan_env {
    char mesh[16];            /* the mesh level of the keys (coarse, standard, fine) */
    int default_method;       /* pd_impact_method of a query that names none */
    pd_plan_nozzle_fn nozzle; /* NULL: pd_nozzle_solve */
    void *nozzle_ctx;
    pd_plan_lookup_fn lookup; /* NULL: pd_lookup_point */
    void *lookup_ctx;
} pd_plan_env;

typedef struct pd_plan {
    pd_plan_kind kind;
    pd_plan_env env;
    pd_powder_query pq; /* the query; q.method resolved (the env's default when it named none) */
    const pd_substrate *sub;
    double rho_kg_m3;
    pd_psd psd; /* a powder's distribution (a point: none) */
    pd_psd_fit_info fit;
    double paper_rho_kg_m3;                 /* the Table 1 powder's density, 0 otherwise */
    size_t n;                               /* nodes, 1..PD_POWDER_NODES_MAX */
    pd_psd_node nodes[PD_POWDER_NODES_MAX]; /* diameter, slice bounds; weight = mass_fraction (sum 1) */
    double v_m_s[PD_POWDER_NODES_MAX];      /* impact velocity at each node */
    double d_key_m[PD_POWDER_NODES_MAX];    /* the diameter its eta is taken at (clamped to the solver's range) */
    int solvable[PD_POWDER_NODES_MAX];      /* 0: impact below the solver's velocity range: eta taken as 0 */
    pd_cache_key key[PD_POWDER_NODES_MAX];  /* a solvable node's key */
    double d50_m, v_d50_m_s;                /* the mass median and the velocity there */
    pd_nozzle_result noz_d50;               /* the nozzle model at the D50 (q.has_process) */
    unsigned noz_warn;                      /* the nozzle solves' warnings, or-ed */
    /* what the lookups found */
    int have[PD_POWDER_NODES_MAX];
    int was_missing[PD_POWDER_NODES_MAX]; /* missing once: a later exact hit was solved for this query */
    double eta[PD_POWDER_NODES_MAX], eta_err[PD_POWDER_NODES_MAX];
    pd_source source[PD_POWDER_NODES_MAX];
    /* a point's answer, whole, for its document (kind PD_PLAN_POINT once have[0]; pd_plan_free frees it) */
    pd_cache_result result;
    pd_interp interp;
} pd_plan;

/* Make the plan of pq (validated) on sub: its nodes, velocities and keys. A point query (no psd, process or
 * spray) is one node of weight 1. pq->q.method < 0 takes env->default_method. On failure *field names the
 * query member at fault ("psd", "psd.nodes", "process", "process.pressure_mpa", "diameter_um", "body") and err
 * says why; a nozzle model that refused (env->nozzle's status, e.g. PD_ECANCELED) is returned as it is,
 * anything else as PD_EINVAL. */
pd_status pd_plan_make(const pd_plan_env *env, const pd_powder_query *pq, const pd_substrate *sub, pd_plan *pl,
                       const char **field, pd_error *err);

/* Look up on c every node not yet had; *missing: how many are still missing. A point found in the cache after
 * it was missing once is reported as solved (PD_SOURCE_SOLVER). A database failure is an error (lookup.h: a
 * cached point is never reported absent): the first one is returned, and its node counts as missing. */
pd_status pd_plan_lookup(pd_plan *pl, pd_cache *c, size_t *missing, pd_error *err);

/* Every node of key k has its result r, solved for this query (the pool's outcome). The plan takes r (a point
 * keeps it for its document; else it is freed); *r is emptied. */
void pd_plan_solved(pd_plan *pl, const pd_cache_key *k, pd_cache_result *r);

/* The distinct keys of the solvable nodes into keys[0..PD_POWDER_NODES_MAX): what a job for the plan holds
 * (a cached key counts as done at once). Returns how many; 0 when no node impacts in the solver's range. */
size_t pd_plan_keys(const pd_plan *pl, pd_cache_key *keys);

/* Where the plan's answer came from: solver when any node was solved for it, else interpolated when any was
 * interpolated, else cache (a point: its node's source). */
pd_source pd_plan_source(const pd_plan *pl);

/* The plan's first solvable key's solver version (the method, damage included), or the query method's. */
const char *pd_plan_solver_version(const pd_plan *pl);

void pd_plan_free(pd_plan *pl);

#endif
