/* solve.h — the one place the daemon and the CLI call the impact solver: a cache key in, a cache result
 * out. */
#ifndef PD_SOLVE_H
#define PD_SOLVE_H
#include "cache.h"
#include "substrates.h"

/* The cache key of one impact on sub: the substrate's material version, this solver's model version
 * (PD_SOLVER_MODEL_VERSION) and the mesh level (coarse, standard, fine), so a key made by `polydep map`
 * is the daemon's key for the same point. */
pd_status pd_solve_key(const pd_substrate *sub, const char *mesh, double density_kg_m3, double diameter_m,
                       double velocity_m_s, pd_cache_key *k, pd_error *err);

/* Samples of the energy history stored with a solved result (cache.h history_json). */
#define PD_SOLVE_HISTORY_SAMPLES 250

/* A pd_solve_fn (the daemon's pool); solver_ctx is the const pd_substrates * the key's substrate is found
 * in. Uses the key's canonical (rounded) inputs, so the stored result belongs exactly to its key. Fills
 * out->history_json too (the energy history and the final crater profile). */
pd_status pd_solve_point(void *solver_ctx, const pd_cache_key *k, int (*progress)(void *, double), void *progress_ctx,
                         pd_cache_result *out, pd_error *err);

/* The Coulomb friction coefficient the solves use (reported in every prediction's model). */
double pd_solve_friction(void);

#endif
