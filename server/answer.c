/* answer.c — the answers the query routes share (answer.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "answer.h"
#include "jsonutil.h"
#include "server.h"
#include "solve.h"
#include "warnings.h"

int pd_answer_retry_after_s(const pd_server *srv)
{
    const pd_metrics *m = &srv->metrics;
    unsigned long long n = 0;
    for (int b = 0; b <= m->solve_time.n; b++)
        n += atomic_load(&m->solve_time.counts[b]);
    double mean_s = n ? 1e-6 * (double)atomic_load(&m->solve_time.sum_us) / (double)n : 5.0;
    double depth = (double)atomic_load(&m->queue_interactive) + 1;
    double s = ceil(depth * mean_s / (srv->cfg.workers > 0 ? srv->cfg.workers : 1));
    return s < 1 ? 1 : s > 300 ? 300 : (int)s;
}

cJSON *pd_answer_accepted_doc(const char *job_id, const char *state, double progress)
{
    cJSON *j = cJSON_CreateObject();
    char loc[96];
    snprintf(loc, sizeof loc, "/v1/jobs/%s", job_id);
    cJSON_AddStringToObject(j, "job_id", job_id);
    cJSON_AddStringToObject(j, "state", state);
    cJSON_AddNumberToObject(j, "progress", progress);
    cJSON_AddStringToObject(j, "location", loc);
    return j;
}

enum MHD_Result pd_answer_accepted(pd_request *req, const char *job_id, const char *state, double progress)
{
    snprintf(req->location, sizeof req->location, "/v1/jobs/%s", job_id);
    snprintf(req->retry_after, sizeof req->retry_after, "%d", pd_answer_retry_after_s(req->srv));
    req->source = "queued";
    return pd_http_send_json(req, 202, pd_answer_accepted_doc(job_id, state, progress));
}

enum MHD_Result pd_answer_full(pd_request *req)
{
    snprintf(req->retry_after, sizeof req->retry_after, "%d", pd_answer_retry_after_s(req->srv));
    return pd_http_problem(req, 503, NULL, NULL, "the solver queue is full; retry later");
}

cJSON *pd_answer_item_problem(unsigned status, const char *field, const char *detail)
{
    cJSON *j = cJSON_CreateObject(), *p = cJSON_CreateObject();
    cJSON_AddNumberToObject(j, "status", status);
    cJSON_AddStringToObject(p, "type", "about:blank");
    cJSON_AddStringToObject(p, "title", pd_http_status_title(status));
    cJSON_AddNumberToObject(p, "status", status);
    if (field && *field) cJSON_AddStringToObject(p, "field", field);
    cJSON_AddStringToObject(p, "detail", detail);
    pd_json_add(j, "problem", p);
    return j;
}

enum MHD_Result pd_answer_unstored(pd_request *req, int disk_full, const char *why)
{
    char detail[400];
    snprintf(req->retry_after, sizeof req->retry_after, "%d", disk_full ? 30 : 2);
    snprintf(detail, sizeof detail, "the job could not be stored, so nothing was queued (%.300s); retry later", why);
    return pd_http_problem(req, disk_full ? 507 : 503, NULL, NULL, detail);
}
