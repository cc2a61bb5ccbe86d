/* render.h — the prediction documents, one renderer for every answer that carries one (POST /v1/predict, a
 * batch's items, a finished job's result): a point query's document and a powder query's, both from a plan
 * (plan.h) whose lookups are done, with the warnings of warnings.h and the eta interval of answer_interval.h.
 * The fields are schema/openapi.json's Prediction and PowderPrediction. No HTTP: the routes send what this
 * returns. */
#ifndef PD_RENDER_H
#define PD_RENDER_H
#include <cjson/cJSON.h>
#include "cache.h"
#include "lookup.h"
#include "plan.h"
#include "query.h"
#include "substrates.h"

/* The document of pl, every node had (pd_plan_lookup found them all, or pd_plan_solved gave them). c (may be
 * NULL: the interval then says its parts were not read) is the connection a point's exact answer reads the
 * interval parts on. NULL when out of memory. */
cJSON *pd_render_prediction(pd_cache *c, const pd_plan *pl);

/* A point query q's document answered by r (from the cache, interpolated or solved) at key k; ip is non-NULL
 * for PD_SOURCE_INTERPOLATED. An exact answer reads the interval parts the cache holds for k on c. */
cJSON *pd_render_point(pd_cache *c, const pd_query *q, const pd_substrate *sub, const pd_cache_key *k,
                       const pd_cache_result *r, pd_source source, const pd_interp *ip);

/* The "model" object of an answer on sub solved under solver_version (a key's: it names the method,
 * solve.h) on mesh: solver_version, method, material set and version, the failure strain the solves use
 * (null under ALE: no element deletion), under ALE with damage the strain where it starts (damage_strain),
 * friction, mesh, the coverage model. NULL when out of memory. */
cJSON *pd_render_model(const pd_substrate *sub, const char *solver_version, const char *mesh);

/* The warning of an answer whose run on key k ended without an eta (r perforated or unfinished, cache.h):
 * what happened, the block depth used, that the point is outside what the service can answer and what
 * would answer it. Appended to warnings (once). */
void pd_render_no_eta_warning(cJSON *warnings, const pd_substrate *sub, const pd_cache_key *k,
                              const pd_cache_result *r);

#endif
