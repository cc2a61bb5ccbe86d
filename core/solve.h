/* solve.h — the one place the daemon and the CLI call the impact solver: a cache key in, a cache result
 * out. */
#ifndef PD_SOLVE_H
#define PD_SOLVE_H
#include "cache.h"
#include "polydep/impact.h"
#include "substrates.h"

/* The solver model version of a method, the cache key's solver_version: PD_SOLVER_MODEL_BASE "-ale"
 * (= PD_SOLVER_MODEL_VERSION) or PD_SOLVER_MODEL_BASE "-erosion". The method is part of the version, so an
 * erosion result is never served for an ALE query or the reverse, and the ALE rows cached before the
 * method was a choice keep their key (docs/service.md, Cache). */
const char *pd_solve_model_version(pd_impact_method m);
/* The method a solver version names; PD_ENOTFOUND (err says which versions this build knows) when it is
 * not one of this build's (a row of another solver version is never solved or served). */
pd_status pd_solve_version_method(const char *solver_version, pd_impact_method *m, pd_error *err);
/* The failure strain a solve of method m on sub uses: the substrate's (element deletion, the seed paper's
 * method) under erosion; 0 (no deletion) under ALE. */
double pd_solve_failure_strain(const pd_substrate *sub, pd_impact_method m);

/* The cache key of one impact on sub by method m: the substrate's material version, the method's model
 * version (pd_solve_model_version) and the mesh level (coarse, standard, fine), so a key made by
 * `polydep map` is the daemon's key for the same point. */
pd_status pd_solve_key(const pd_substrate *sub, pd_impact_method m, const char *mesh, double density_kg_m3,
                       double diameter_m, double velocity_m_s, pd_cache_key *k, pd_error *err);

/* Samples of the energy history stored with a solved result (cache.h history_json). */
#define PD_SOLVE_HISTORY_SAMPLES 250

/* A pd_solve_fn (the daemon's pool); solver_ctx is the const pd_substrates * the key's substrate is found
 * in. Uses the key's canonical (rounded) inputs and the method its solver version names, so the stored
 * result belongs exactly to its key. Fills out->history_json too (the energy history and the final crater
 * profile). */
pd_status pd_solve_point(void *solver_ctx, const pd_cache_key *k, int (*progress)(void *, double), void *progress_ctx,
                         pd_cache_result *out, pd_error *err);

/* The Coulomb friction coefficient the solves use (reported in every prediction's model). */
double pd_solve_friction(void);

#endif
