/* answer.c — the answers the query routes share (answer.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "answer.h"
#include "jsonutil.h"
#include "server.h"
#include "solve.h"
#include "warnings.h"

void pd_answer_add_no_eta_warning(cJSON *warnings, const pd_substrate *sub, const pd_cache_key *k,
                                  const pd_cache_result *r)
{
    char text[600];
    pd_impact_method m = PD_METHOD_ALE;
    pd_error err;
    if (pd_solve_version_method(k->solver_version, &m, &err)) m = PD_METHOD_ALE;
    double depth = pd_solve_depth_radii(sub, k), d_m = pd_cache_key_diameter_m(k);
    double pen_radii = r->max_penetration_m / (0.5 * d_m);
    int perforated = strcmp(r->end_reason, "perforated") == 0;
    /* docs/impact.md section 5: the block's bottom is a contact surface, so a run that reaches it (or is still
     * going down at the time limit) answers for the block, not for the substrate */
    snprintf(text, sizeof text,
             "no eta: the run ended %s (%s, %.1f particle radii deep in a block %.1f radii deep, the depth the "
             "service uses for this point): it says nothing about deposition, so the verdict is invalid. The point "
             "is outside what the service can answer (its block depth is automatic); polydep impact --method %s "
             "--depth-radii %.0f%s runs it on a block twice as deep",
             r->end_reason,
             perforated ? "the particle came within one radius of the block's bottom"
                        : "the particle was still moving into the substrate at the time limit",
             pen_radii, depth, pd_impact_method_str(m), ceil(2 * (isnan(depth) ? 5 : depth)),
             perforated ? "" : " --time-limit 16");
    pd_warnings_add_text(warnings, text);
}

cJSON *pd_answer_model(const pd_substrate *sub, const char *solver_version, const char *mesh)
{
    cJSON *model = cJSON_CreateObject();
    pd_impact_method m = PD_METHOD_ALE;
    pd_error err;
    int known = pd_solve_version_method(solver_version, &m, &err) == PD_OK;
    cJSON_AddStringToObject(model, "solver_version", solver_version);
    if (known) cJSON_AddStringToObject(model, "method", pd_impact_method_str(m));
    cJSON_AddStringToObject(model, "material_set", sub->id);
    cJSON_AddStringToObject(model, "material_set_version", sub->version);
    double fs = pd_solve_failure_strain(sub, m), damage = pd_solve_version_damage_strain(solver_version);
    if (known && fs > 0)
        cJSON_AddNumberToObject(model, "failure_strain", fs);
    else
        cJSON_AddNullToObject(model, "failure_strain");
    if (damage > 0) cJSON_AddNumberToObject(model, "damage_strain", damage); /* ALE's regularised damage */
    cJSON_AddNumberToObject(model, "friction", pd_solve_friction());
    cJSON_AddStringToObject(model, "mesh", mesh);
    cJSON_AddStringToObject(model, "coverage_model", "include/polydep/coverage.h, Table 4 fit");
    return model;
}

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
