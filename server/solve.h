/* solve.h — the one place the server calls the impact solver: a cache key in, a cache result out. */
#ifndef PD_SOLVE_H
#define PD_SOLVE_H
#include "cache.h"

/* A pd_solve_fn (pool.h); solver_ctx is the pd_server. Uses the key's canonical (rounded) inputs, so
 * the stored result belongs exactly to its key. */
pd_status pd_solve_point(void *solver_ctx, const pd_cache_key *k, int (*progress)(void *, double), void *progress_ctx,
                         pd_cache_result *out, pd_error *err);

/* The Coulomb friction coefficient the solves use (reported in every prediction's model). */
double pd_solve_friction(void);

#endif
