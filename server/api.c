/* api.c — jobs, materials, metrics and the OpenAPI document (api.h). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "answer.h"
#include "api.h"
#include "db.h"
#include "auth.h"
#include "embedded.h"
#include "particles.h"
#include "predict.h"
#include "render.h"
#include "server.h"
#include "validate.h"
#include "warnings.h"
#include "jsonutil.h"

/* ---- jobs ---- */

/* The job's prediction, for a finished point job: key and query from its spec, result from the cache. */
static cJSON *point_result(pd_server *srv, pd_cache *c, const pd_job_row *row)
{
    pd_cache_key *keys = NULL;
    size_t n = 0;
    pd_error err;
    cJSON *out = NULL, *spec = NULL;
    if (pd_job_spec_keys(row->spec, &keys, &n, &err) || n != 1) goto done;
    const pd_substrate *sub = pd_substrates_find(&srv->substrates, keys[0].substrate);
    spec = cJSON_Parse(row->spec);
    pd_query q;
    pd_problem p;
    if (!sub || pd_validate_query(cJSON_GetObjectItemCaseSensitive(spec, "query"), "", &q, &p)) goto done;
    pd_cache_result r;
    int found = 0;
    if (pd_cache_get(c, &keys[0], &r, &found, &err) || !found) goto done;
    out = pd_render_point(c, &q, sub, &keys[0], &r, PD_SOURCE_SOLVER, NULL);
    pd_cache_result_free(&r);
done:
    cJSON_Delete(spec);
    free(keys);
    return out;
}

static cJSON *job_doc(pd_server *srv, pd_cache *c, pd_job_row *row)
{
    double progress = row->total ? (double)(row->done + row->failed) / (double)row->total : 0;
    pd_pool_job_live(srv->pool, row->id, row, &progress);
    cJSON *j = cJSON_CreateObject();
    char loc[96];
    snprintf(loc, sizeof loc, "/v1/jobs/%s", row->id);
    cJSON_AddStringToObject(j, "job_id", row->id);
    /* A query job says which query it answers in its spec (powder.c, predict.c's batch, critvel_api.c). */
    cJSON *spec = cJSON_Parse(row->spec);
    const cJSON *what = cJSON_GetObjectItemCaseSensitive(spec, "kind");
    const char *kind =
        row->kind == PD_JOB_QUERY && cJSON_IsString(what) ? what->valuestring : pd_job_kind_str(row->kind);
    int powder = strcmp(kind, "powder") == 0, batch = strcmp(kind, "batch") == 0;
    cJSON_AddStringToObject(j, "kind", kind);
    cJSON_AddStringToObject(j, "state", pd_job_state_str(row->state));
    cJSON_AddNumberToObject(j, "progress", progress);
    cJSON_AddNumberToObject(j, "total", (double)row->total);
    cJSON_AddNumberToObject(j, "done", (double)row->done);
    cJSON_AddNumberToObject(j, "failed", (double)row->failed);
    cJSON_AddStringToObject(j, "priority",
                            row->priority == 0   ? "interactive"
                            : row->priority == 1 ? "background"
                                                 : "finer");
    cJSON_AddStringToObject(j, "created_at", row->created_at);
    cJSON_AddStringToObject(j, "updated_at", row->updated_at);
    cJSON_AddStringToObject(j, "location", loc);
    if (row->error[0]) cJSON_AddStringToObject(j, "error", row->error);
    if (spec) pd_json_add(j, "spec", spec);
    if (batch && (row->state == PD_JOB_DONE || row->state == PD_JOB_FAILED)) {
        cJSON *r = pd_predict_batch_job_result(srv, c, row->spec);
        if (r) pd_json_add(j, "result", r);
    } else if ((row->kind == PD_JOB_POINT || powder) && row->state == PD_JOB_DONE) {
        cJSON *r = powder ? pd_predict_powder_job_result(srv, c, row->spec) : point_result(srv, c, row);
        if (r) pd_json_add(j, "result", r);
    }
    return j;
}

/* Look the job of the URL up; on failure an answer has been queued in *answer. */
static int find_job(pd_request *req, pd_cache **c, pd_job_row *row, enum MHD_Result *answer)
{
    const char *id = req->url + strlen("/v1/jobs/");
    pd_error err = {{0}};
    int found = 0;
    if (!pd_job_id_valid(id)) {
        *answer = pd_http_problem(req, 404, NULL, "id", "a job id is 32 hexadecimal characters");
        return 0;
    }
    if (!(*c = pd_server_cache(req->srv, &err)) || pd_job_get(*c, id, row, &found, &err)) {
        if (*c) pd_server_cache_return(req->srv, *c);
        *answer = pd_http_problem(req, 500, NULL, NULL, err.msg);
        return 0;
    }
    if (!found) {
        pd_server_cache_return(req->srv, *c);
        *answer = pd_http_problem(req, 404, NULL, "id", "no such job");
        return 0;
    }
    return 1;
}

enum MHD_Result pd_api_job_get(pd_request *req)
{
    pd_cache *c = NULL;
    pd_job_row row;
    enum MHD_Result answer;
    if (!find_job(req, &c, &row, &answer)) return answer;
    cJSON *doc = job_doc(req->srv, c, &row);
    pd_server_cache_return(req->srv, c);
    if (row.state == PD_JOB_QUEUED || row.state == PD_JOB_RUNNING)
        snprintf(req->retry_after, sizeof req->retry_after, "%d", pd_answer_retry_after_s(req->srv));
    pd_job_row_free(&row);
    return pd_http_send_json(req, 200, doc);
}

enum MHD_Result pd_api_job_delete(pd_request *req)
{
    pd_cache *c = NULL;
    pd_job_row row;
    pd_error err = {{0}};
    enum MHD_Result answer;
    if (!find_job(req, &c, &row, &answer)) return answer;
    /* A point job's id is its capability (128 random bits, known only to who queued it); a map job is
     * shared work started with the token, so canceling one needs the token too. A query job (a powder
     * query's, a batch's) is a capability like a point job. */
    if (row.kind == PD_JOB_MAP && !pd_auth_require(req, &answer)) goto out;
    if (row.state == PD_JOB_DONE || row.state == PD_JOB_FAILED || row.state == PD_JOB_CANCELED) {
        char detail[96];
        snprintf(detail, sizeof detail, "the job is already %s", pd_job_state_str(row.state));
        answer = pd_http_problem(req, 409, NULL, NULL, detail);
        goto out;
    }
    /* The row first (bounded by this connection's short busy timeout), then the solver (issue 15: D1, D2):
     * a 200 means the cancel is stored; when it cannot be, nothing changed and the client retries. */
    pd_status crc = PD_EIO;
    int complete = 0, changed = 0;
    if (pd_db_write_lock(2000) == 0) {
        /* Work that finished here but whose row is not written yet is final too: the worker writes it under
         * this lock, so refusing now keeps the row and the answer in agreement (409). So is a row that became
         * final since it was read above (the cancel changes nothing then). */
        complete = pd_pool_job_complete(req->srv->pool, row.id);
        crc = complete ? PD_OK : pd_job_cancel(c, row.id, &changed, &err);
        complete = complete || (crc == PD_OK && !changed);
        pd_db_write_unlock();
    } else {
        pd_fail(&err, PD_EIO, "the daemon's writers are backed up");
    }
    if (complete) {
        answer = pd_http_problem(req, 409, NULL, NULL, "the job is already finished");
        goto out;
    }
    if (crc) {
        snprintf(req->retry_after, sizeof req->retry_after, "2");
        answer = pd_http_problem(req, pd_cache_disk_full(c) ? 507 : 503, NULL, NULL, err.msg);
        goto out;
    }
    pd_status rc = pd_pool_cancel(req->srv->pool, row.id, &err);
    if (rc && rc != PD_ENOTFOUND) {
        answer = pd_http_problem(req, 500, NULL, NULL, err.msg);
        goto out;
    }
    pd_job_row_free(&row);
    int found = 0;
    if (pd_job_get(c, req->url + strlen("/v1/jobs/"), &row, &found, &err) || !found) {
        answer = pd_http_problem(req, 500, NULL, NULL, err.msg);
        pd_server_cache_return(req->srv, c);
        return answer;
    }
    fprintf(stderr, "level=info msg=job_canceled job=%s\n", row.id);
    answer = pd_http_send_json(req, 200, job_doc(req->srv, c, &row));
out:
    pd_server_cache_return(req->srv, c);
    pd_job_row_free(&row);
    return answer;
}

/* ---- materials ---- */

static cJSON *substrate_doc(const pd_substrate *s)
{
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "id", s->id);
    cJSON_AddStringToObject(j, "kind", "substrate");
    cJSON_AddStringToObject(j, "name", s->name);
    cJSON_AddStringToObject(j, "version", s->version);
    cJSON_AddNumberToObject(j, "density_kg_m3", s->density_kg_m3);
    cJSON_AddNumberToObject(j, "failure_strain", s->failure_strain);
    cJSON_AddNumberToObject(j, "eta_threshold", s->eta_threshold);
    cJSON *set = s->json ? cJSON_Parse(s->json) : NULL;
    pd_json_add(j, "parameter_set", set ? set : cJSON_CreateNull());
    return j;
}

static cJSON *particle_doc(const pd_particle *p)
{
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "id", p->id);
    cJSON_AddStringToObject(j, "kind", "particle");
    cJSON_AddStringToObject(j, "name", p->name);
    cJSON_AddNumberToObject(j, "density_g_cm3", p->density_g_cm3);
    cJSON_AddBoolToObject(j, "inside_paper_map", pd_warnings_density_in_map(p->density_g_cm3));
    cJSON_AddStringToObject(j, "source", p->source);
    return j;
}

enum MHD_Result pd_api_materials(pd_request *req)
{
    const pd_substrates *subs = &req->srv->substrates;
    cJSON *j = cJSON_CreateObject(), *sa = cJSON_AddArrayToObject(j, "substrates"),
          *pa = cJSON_AddArrayToObject(j, "particles");
    for (size_t i = 0; i < subs->n; i++)
        pd_json_add(sa, NULL, substrate_doc(&subs->v[i]));
    size_t n;
    const pd_particle *all = pd_particle_all(&n);
    for (size_t i = 0; i < n; i++)
        pd_json_add(pa, NULL, particle_doc(&all[i]));
    return pd_http_send_json(req, 200, j);
}

enum MHD_Result pd_api_material(pd_request *req)
{
    const char *id = req->url + strlen("/v1/materials/");
    const pd_substrate *s = pd_substrates_find(&req->srv->substrates, id);
    if (s) return pd_http_send_json(req, 200, substrate_doc(s));
    const pd_particle *p = pd_particle_find(id);
    if (p) return pd_http_send_json(req, 200, particle_doc(p));
    char detail[128];
    snprintf(detail, sizeof detail, "no substrate or particle '%.60s'", id);
    return pd_http_problem(req, 404, NULL, "id", detail);
}

/* ---- metrics, OpenAPI ---- */

/* text (*len bytes, malloc'd) with extra (n bytes) appended; NULL when out of memory (text freed). */
static char *append_text(char *text, size_t *len, const char *extra, size_t n)
{
    char *all = realloc(text, *len + n + 1);
    if (!all) {
        free(text);
        return NULL;
    }
    memcpy(all + *len, extra, n + 1);
    *len += n;
    return all;
}

/* The memos' counters (memo.h), appended to the metrics text; NULL when out of memory (text freed). */
static char *add_memo_metrics(pd_server *srv, char *text, size_t *len)
{
    pd_memo_stats ms[2];
    pd_memo_get_stats(srv->map_memo, &ms[0]);
    pd_memo_get_stats(srv->nozzle_memo, &ms[1]);
    static const char *const name[2] = {"maps", "nozzle"};
    char extra[1536];
    int n = snprintf(extra, sizeof extra, "%s",
                     "# HELP polydep_memo_hits_total Answers served from an in-memory memo (maps: rendered "
                     "GET /v1/maps bodies; nozzle: nozzle solutions).\n# TYPE polydep_memo_hits_total counter\n"
                     "# HELP polydep_memo_misses_total Memo lookups that found nothing current.\n"
                     "# TYPE polydep_memo_misses_total counter\n"
                     "# HELP polydep_memo_bytes Bytes held by a memo.\n# TYPE polydep_memo_bytes gauge\n");
    for (int i = 0; i < 2 && n > 0 && (size_t)n < sizeof extra; i++)
        n += snprintf(extra + n, sizeof extra - (size_t)n,
                      "polydep_memo_hits_total{memo=\"%s\"} %llu\npolydep_memo_misses_total{memo=\"%s\"} %llu\n"
                      "polydep_memo_bytes{memo=\"%s\"} %zu\n",
                      name[i], (unsigned long long)ms[i].hits, name[i], (unsigned long long)ms[i].misses, name[i],
                      ms[i].bytes);
    return n < 0 || (size_t)n >= sizeof extra ? text : append_text(text, len, extra, (size_t)n);
}

/* Jobs waiting and running, by kind, from the jobs table; NULL when out of memory (text freed). A database
 * error leaves the gauges out (the scrape still answers). */
static char *add_job_metrics(pd_server *srv, char *text, size_t *len)
{
    pd_error err = {{0}};
    long q[PD_JOB_KINDS], r[PD_JOB_KINDS];
    pd_cache *c = pd_server_cache(srv, &err);
    if (!c) return text;
    pd_status rc = pd_job_counts(c, q, r, &err);
    pd_server_cache_return(srv, c);
    if (rc) return text;
    char extra[800];
    int n = snprintf(
        extra, sizeof extra,
        "# HELP polydep_jobs Jobs not yet finished, by kind (point: one solve; map: a grid; query: the points "
        "of one powder, batch or critical-velocity query) and state.\n# TYPE polydep_jobs gauge\n"
        "polydep_jobs{kind=\"point\",state=\"queued\"} %ld\npolydep_jobs{kind=\"point\",state=\"running\"} %ld\n"
        "polydep_jobs{kind=\"map\",state=\"queued\"} %ld\npolydep_jobs{kind=\"map\",state=\"running\"} %ld\n"
        "polydep_jobs{kind=\"query\",state=\"queued\"} %ld\npolydep_jobs{kind=\"query\",state=\"running\"} %ld\n",
        q[PD_JOB_POINT], r[PD_JOB_POINT], q[PD_JOB_MAP], r[PD_JOB_MAP], q[PD_JOB_QUERY], r[PD_JOB_QUERY]);
    return n < 0 || (size_t)n >= sizeof extra ? text : append_text(text, len, extra, (size_t)n);
}

enum MHD_Result pd_api_metrics(pd_request *req)
{
    size_t len = 0;
    char *text = pd_metrics_render(&req->srv->metrics, &len);
    if (text) text = add_memo_metrics(req->srv, text, &len);
    if (text) text = add_job_metrics(req->srv, text, &len);
    if (!text) return pd_http_problem(req, 500, NULL, NULL, "out of memory");
    enum MHD_Result r = pd_http_send(req, 200, "text/plain; version=0.0.4; charset=utf-8", text, len);
    free(text);
    return r;
}

enum MHD_Result pd_api_openapi(pd_request *req)
{
    const pd_embedded_file *f = pd_embedded_find("schema/openapi.json");
    if (!f) return pd_http_problem(req, 404, NULL, NULL, "this build carries no OpenAPI document");
    return pd_http_send(req, 200, "application/json", (const char *)f->data, f->size);
}
