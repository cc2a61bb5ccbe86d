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
/* ALE with the regularised damage variable (impact.h damage_strain, its default damage energy): the key's
 * solver version becomes PD_SOLVER_MODEL_BASE "-ale-damage" and the strain to 0.01 ("...-ale-damage1.40"), a
 * model of its own. pd_solve_key_set_damage rewrites an ALE key so (PD_EINVAL outside (0, 100));
 * pd_solve_version_damage_strain reads the strain back (0: a version without damage). */
pd_status pd_solve_key_set_damage(pd_cache_key *k, double damage_strain, pd_error *err);
double pd_solve_version_damage_strain(const char *solver_version);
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
 * in; threads (1..PD_TEAM_MAX) is the impact's team (pd_impact_input.threads: the same answer bit for bit on
 * any number). Uses the key's canonical (rounded) inputs and the method its solver version names, so the stored
 * result belongs exactly to its key. Fills out->history_json too (the energy history and the final crater
 * profile). A run that ends perforated or unfinished is a result (PD_OK) with eta NaN and that end_reason
 * (cache.h), not an error. */
pd_status pd_solve_point(void *solver_ctx, const pd_cache_key *k, int threads, int (*progress)(void *, double),
                         void *progress_ctx, pd_cache_result *out, pd_error *err);

/* The substrate block depth, in particle radii, that a solve of k on sub uses (the solver's automatic depth,
 * pd_impact_default_depth_radii: the daemon never sets one); NaN when k is not this build's. */
double pd_solve_depth_radii(const pd_substrate *sub, const pd_cache_key *k);

/* The Coulomb friction coefficient the solves use (reported in every prediction's model). */
double pd_solve_friction(void);

#endif
