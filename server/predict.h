/* predict.h — POST /v1/predict and /v1/predict/batch: canonicalise, look up, interpolate, or queue a
 * solve; and the one rendering of a prediction used by every route that returns one. */
#ifndef PD_PREDICT_H
#define PD_PREDICT_H
#include <cjson/cJSON.h>
#include "cache.h"
#include "http.h"
#include "substrates.h"
#include "validate.h"

struct pd_server;

/* How an interpolated answer was made: trilinear over the cached corners around the query. */
typedef struct pd_interp {
    int corners;           /* distinct cached points used (2, 4 or 8) */
    double error_estimate; /* half the spread of the corner etas: how far eta may be off */
    pd_cache_bracket box;
} pd_interp;

enum MHD_Result pd_predict_post(pd_request *req);
enum MHD_Result pd_predict_batch(pd_request *req);

/* The prediction document for query q answered by r (source "cache", "interpolated", "solver");
 * ip is non-NULL for "interpolated". */
cJSON *pd_predict_render(const struct pd_server *srv, const pd_query *q, const pd_substrate *sub, const pd_cache_key *k,
                         const pd_cache_result *r, const char *source, const pd_interp *ip);

/* The query as JSON (what the jobs table keeps to render a point job's result later). */
cJSON *pd_predict_query_json(const pd_query *q);

/* Exact hit, or interpolation when q's mode allows (counted in the metrics). 1 with *r (free it) and *source
 * filled, ip filled when *source is "interpolated"; 0 on a miss; -1 on a database error (err says which). */
int pd_predict_lookup(struct pd_server *srv, pd_cache *c, const pd_query *q, const pd_cache_key *k, pd_cache_result *r,
                      const char **source, pd_interp *ip, pd_error *err);

/* The 202 document {job_id, state, progress, location}, and the answer with Location and Retry-After. */
cJSON *pd_predict_accepted_doc(const char *job_id, const char *state, double progress);
enum MHD_Result pd_predict_send_accepted(pd_request *req, const char *job_id, const char *state, double progress);
/* 503 + Retry-After: the interactive queue is full. */
enum MHD_Result pd_predict_send_full(pd_request *req);
/* A job that could not be stored (issue 15: D2): 507 when the disk is full, else 503; Retry-After; why says
 * what SQLite or the storage probe reported. */
enum MHD_Result pd_predict_send_unstored(pd_request *req, int disk_full, const char *why);
/* 1 (and why) while the storage probes fail (health.h): no new job is acknowledged then. */
int pd_predict_storage_refuses(struct pd_server *srv, char *why, size_t n);
/* One failed item of a batch: {"status": s, "problem": {...}}. */
cJSON *pd_predict_item_problem(unsigned status, const char *field, const char *detail);

/* Seconds a client should wait before retrying, from queue depth and mean solve time. */
int pd_predict_retry_after_s(const struct pd_server *srv);

#endif
