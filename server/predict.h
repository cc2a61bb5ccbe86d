/* predict.h — POST /v1/predict and /v1/predict/batch: canonicalise, look up, interpolate, or queue a
 * solve; and the one rendering of a prediction used by every route that returns one. */
#ifndef PD_PREDICT_H
#define PD_PREDICT_H
#include <cjson/cJSON.h>
#include "cache.h"
#include "http.h"
#include "lookup.h"
#include "substrates.h"
#include "validate.h"

struct pd_server;

enum MHD_Result pd_predict_post(pd_request *req);
enum MHD_Result pd_predict_batch(pd_request *req);

/* The prediction document for query q answered by r (from the cache, interpolated or solved); ip is
 * non-NULL for PD_SOURCE_INTERPOLATED. An exact answer reads the interval parts the cache holds for k
 * (answer_interval.h) on a connection of srv's. */
cJSON *pd_predict_render(struct pd_server *srv, const pd_query *q, const pd_substrate *sub, const pd_cache_key *k,
                         const pd_cache_result *r, pd_source source, const pd_interp *ip);

/* The query as JSON (what the jobs table keeps to render a point job's result later). */
cJSON *pd_predict_query_json(const pd_query *q);

/* The result of a finished batch job ({"kind":"batch"} spec): {"results":[...]} with one item per queued
 * query, its "index" in the batch and "status" 200 with the answer, or a problem. */
cJSON *pd_predict_batch_job_result(struct pd_server *srv, pd_cache *c, const char *spec_json);

#endif
