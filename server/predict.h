/* predict.h — POST /v1/predict and /v1/predict/batch, point and powder queries alike: validate, make the
 * query's plan (core/plan.h), look its keys up, hand the misses to the pool, and send the document of
 * core/render.h; and the results of the jobs those routes create. */
#ifndef PD_PREDICT_H
#define PD_PREDICT_H
#include <cjson/cJSON.h>
#include "cache.h"
#include "http.h"

struct pd_server;

enum MHD_Result pd_predict_post(pd_request *req);
enum MHD_Result pd_predict_batch(pd_request *req);

/* The answer to the query of a finished powder job ({"kind":"powder"} spec, its "query"), from the cache;
 * NULL if a point is missing. */
cJSON *pd_predict_powder_job_result(struct pd_server *srv, pd_cache *c, const char *spec_json);

/* The result of a finished batch job ({"kind":"batch"} spec): {"results":[...]} with one item per queued
 * query, its "index" in the batch and "status" 200 with the answer, or a problem. */
cJSON *pd_predict_batch_job_result(struct pd_server *srv, pd_cache *c, const char *spec_json);

#endif
