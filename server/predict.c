/* predict.c — the prediction routes (predict.h).
 *
 * auto:   exact cache hit, else trilinear interpolation when every surrounding cached point is there and
 *         the cell is no larger than a map cell (lookup.h), else a solve;
 * cached: exact hit or interpolation, never a solve (404 when neither);
 * exact:  exact hit or a solve.
 * A solve is queued in the worker pool; the connection is suspended until the result or wait_s, then
 * answered 200 or 202 + Location: /v1/jobs/{id}. A full queue answers 503 + Retry-After. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "answer_interval.h"
#include "polydep/coverage.h"
#include "polydep/version.h"
#include "answer.h"
#include "powder.h"
#include "predict.h"
#include "server.h"
#include "solve.h"
#include "warnings.h"
#include "jsonutil.h"

/* ---- rendering ---- */

cJSON *pd_predict_query_json(const pd_query *q)
{
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "substrate", q->substrate);
    cJSON *p = cJSON_AddObjectToObject(j, "particle");
    if (q->particle[0])
        cJSON_AddStringToObject(p, "material", q->particle);
    else
        cJSON_AddNumberToObject(p, "density_g_cm3", q->density_g_cm3);
    cJSON_AddNumberToObject(j, "diameter_um", q->diameter_um);
    cJSON_AddNumberToObject(j, "velocity_m_s", q->velocity_m_s);
    cJSON_AddStringToObject(j, "mode", pd_mode_str(q->mode));
    if (q->method >= 0) cJSON_AddStringToObject(j, "method", pd_impact_method_str((pd_impact_method)q->method));
    if (q->failure_strain > 0) cJSON_AddNumberToObject(j, "failure_strain", q->failure_strain);
    if (q->powder_mass_g_m2 > 0) cJSON_AddNumberToObject(j, "powder_mass_g_m2", q->powder_mass_g_m2);
    return j;
}

cJSON *pd_predict_render(pd_server *srv, const pd_query *q, const pd_substrate *sub, const pd_cache_key *k,
                         const pd_cache_result *r, pd_source source, const pd_interp *ip)
{
    cJSON *j = cJSON_CreateObject();
    if (!j) return NULL;
    double eta = r->eta;
    int has_eta = pd_cache_result_has_eta(r); /* 0: perforated or unfinished, verdict "invalid" */
    double rho = pd_cache_key_density_kg_m3(k), d = pd_cache_key_diameter_m(k);
    double v = (double)k->velocity_m_s;
    cJSON *warnings = cJSON_CreateArray();
    if (sub->trust_warning[0]) pd_warnings_add_text(warnings, sub->trust_warning);
    if (!has_eta) pd_answer_add_no_eta_warning(warnings, sub, k, r);

    /* Deposition probability and coverage: include/polydep/coverage.h (branch coating), the paper's
     * Table 4 calibration, one particle size. */
    pd_coverage_model cm;
    pd_coverage_model_default(&cm);
    cm.eta_threshold = sub->eta_threshold;
    /* the interval widens the probability's width (answer_interval.h; unchanged without a part) */
    pd_answer_parts cached;
    pd_error perr = {{0}};
    if (!ip) { /* an exact result: the finer mesh's and the ensemble members' results, when cached */
        pd_cache *pc = pd_server_cache(srv, &perr);
        if (!pc || pd_answer_parts_lookup(pc, k, &cached, &perr)) {
            memset(&cached, 0, sizeof cached);
            cached.unread = 1;
        }
        pd_server_cache_return(srv, pc);
    }
    cJSON *ivj = cJSON_CreateObject();
    if (!ivj || (has_eta && pd_answer_add_interval(ivj, eta, sub->eta_threshold, ip ? ip->error_estimate : -1.0,
                                                   ip ? NULL : &cached, &cm))) {
        cJSON_Delete(ivj);
        cJSON_Delete(j);
        cJSON_Delete(warnings);
        return NULL;
    }
    double p_dep = has_eta ? pd_coverage_probability(&cm, eta) : 0;
    double mass_kg_m2 = 0;
    pd_error err;
    if (q->powder_mass_g_m2 > 0) {
        mass_kg_m2 = 1e-3 * q->powder_mass_g_m2;
    } else {
        pd_spray spray;
        pd_spray_default(&spray);
        if (pd_spray_mass_per_area(&spray, &mass_kg_m2, &err)) mass_kg_m2 = 0;
    }
    pd_psd_node node = {d, d, d, 1, 1, 1};
    pd_coverage_input cin = {rho, d, &node, 1, &p_dep, &v, mass_kg_m2};
    pd_coverage_result cov;
    int have_cov = has_eta && pd_coverage_predict(&cm, &cin, &cov, &err) == PD_OK;

    pd_json_add(j, "eta", has_eta ? cJSON_CreateNumber(eta) : cJSON_CreateNull());
    cJSON_AddStringToObject(j, "verdict", !has_eta ? "invalid" : eta > sub->eta_threshold ? "deposit" : "rebound");
    cJSON_AddNumberToObject(j, "eta_threshold", sub->eta_threshold);
    pd_json_move_members(j, ivj);
    pd_json_add(j, "deposition_probability", has_eta ? cJSON_CreateNumber(p_dep) : cJSON_CreateNull());
    if (have_cov)
        cJSON_AddNumberToObject(j, "coverage_pct", 100 * cov.coverage);
    else
        cJSON_AddNullToObject(j, "coverage_pct");
    cJSON_AddNumberToObject(j, "rebound_velocity_m_s", r->rebound_velocity_m_s);
    cJSON_AddStringToObject(j, "source", pd_source_str(source));
    if (!ip) { /* a solved result: its stored history is at /v1/results/{result_id}/history */
        char rid[PD_CACHE_RESULT_ID_LEN];
        pd_cache_result_id(k, rid);
        cJSON_AddStringToObject(j, "result_id", rid);
    }

    cJSON *in = cJSON_AddObjectToObject(j, "inputs");
    cJSON_AddStringToObject(in, "substrate", sub->id);
    cJSON *part = cJSON_AddObjectToObject(in, "particle");
    if (q->particle[0]) cJSON_AddStringToObject(part, "material", q->particle);
    cJSON_AddNumberToObject(part, "density_g_cm3", 1e-3 * rho);
    cJSON_AddNumberToObject(in, "diameter_um", 1e6 * d);
    cJSON_AddNumberToObject(in, "velocity_m_s", v);
    cJSON_AddNumberToObject(in, "powder_mass_g_m2", 1e3 * mass_kg_m2);
    char key[PD_CACHE_KEY_MAX];
    pd_cache_key_str(k, key, sizeof key);
    cJSON_AddStringToObject(in, "cache_key", key);

    pd_json_add(j, "model", pd_answer_model(sub, k->solver_version, k->mesh));

    if (ip) {
        cJSON *ij = cJSON_AddObjectToObject(j, "interpolation");
        cJSON_AddStringToObject(ij, "method", "trilinear in velocity, density, diameter");
        cJSON_AddNumberToObject(ij, "corners", ip->corners);
        cJSON_AddNumberToObject(ij, "error_estimate", ip->error_estimate);
        cJSON *box = cJSON_AddObjectToObject(ij, "cell");
        cJSON_AddNumberToObject(box, "velocity_lo_m_s", (double)ip->box.velocity_lo);
        cJSON_AddNumberToObject(box, "velocity_hi_m_s", (double)ip->box.velocity_hi);
        cJSON_AddNumberToObject(box, "density_lo_g_cm3", 1e-3 * (double)ip->box.density_lo);
        cJSON_AddNumberToObject(box, "density_hi_g_cm3", 1e-3 * (double)ip->box.density_hi);
        cJSON_AddNumberToObject(box, "diameter_lo_um", 1e-3 * (double)ip->box.diameter_lo);
        cJSON_AddNumberToObject(box, "diameter_hi_um", 1e-3 * (double)ip->box.diameter_hi);
        if (fabs(eta - sub->eta_threshold) < ip->error_estimate) pd_warnings_add(warnings, PD_WARN_VERDICT_UNCERTAIN);
    }
    pd_warnings_add_map_range(warnings, 1e-3 * rho, 1e6 * d, 1e6 * d, v, v, 0);
    if (r->energy_drift_frac > 0.05) pd_warnings_add(warnings, PD_WARN_ENERGY_DRIFT);
    if (strcmp(r->end_reason, "time_limit") == 0) pd_warnings_add(warnings, PD_WARN_TIME_LIMIT);
    if (have_cov) pd_warnings_add_bits(warnings, "coverage", cov.warnings, PD_COV_WARN_COUNT, pd_coverage_warning_str);
    pd_json_add(j, "warnings", warnings);

    cJSON *det = cJSON_AddObjectToObject(j, "details");
    cJSON_AddStringToObject(det, "end", r->end_reason);
    cJSON_AddNumberToObject(det, "max_penetration_m", r->max_penetration_m);
    cJSON_AddNumberToObject(det, "crater_radius_m", r->crater_radius_m);
    cJSON_AddNumberToObject(det, "eroded_volume_m3", r->eroded_volume_m3);
    cJSON_AddNumberToObject(det, "contact_time_s", r->contact_time_s);
    if (!ip) {
        cJSON_AddNumberToObject(det, "energy_drift_frac", r->energy_drift_frac);
        cJSON_AddNumberToObject(det, "artificial_over_internal", r->artificial_over_internal);
        cJSON *energy = cJSON_Parse(r->energy_json ? r->energy_json : "{}");
        pd_json_add(det, "energy_j", energy ? energy : cJSON_CreateObject());
        cJSON_AddNumberToObject(det, "wall_time_s", r->wall_time_s);
        cJSON_AddNumberToObject(det, "steps", (double)r->steps);
    }
    return j;
}

/* ---- shared request steps ---- */

typedef struct predict_ctx {
    pd_waiter waiter;
    pd_query q;
    const pd_substrate *sub;
    pd_cache_key key;
} predict_ctx;

static void predict_cleanup(pd_request *req)
{
    predict_ctx *ctx = req->ctx;
    if (!ctx) return;
    pd_pool_waiter_abandon(req->srv->pool, &ctx->waiter);
    free(ctx);
    req->ctx = NULL;
}

/* A validated query to its substrate, its method (q->method resolved: the daemon's when not given) and key,
 * or a problem. */
static int resolve(const pd_server *srv, pd_query *q, const char *prefix, const pd_substrate **sub, pd_cache_key *k,
                   pd_problem *p)
{
    *sub = pd_substrates_find(&srv->substrates, q->substrate);
    if (!*sub) {
        p->status = 422;
        snprintf(p->field, sizeof p->field, "%ssubstrate", prefix);
        snprintf(p->detail, sizeof p->detail, "unknown substrate '%s'; GET /v1/materials lists them", q->substrate);
        return -1;
    }
    if (pd_validate_model(q, srv->cfg.method, (*sub)->failure_strain, prefix, p)) return -1;
    pd_error err;
    if (pd_server_key(srv, *sub, q->method, 1e3 * q->density_g_cm3, 1e-6 * q->diameter_um, q->velocity_m_s, k, &err)) {
        p->status = 422;
        snprintf(p->field, sizeof p->field, "%sbody", prefix);
        snprintf(p->detail, sizeof p->detail, "%s", err.msg);
        return -1;
    }
    return 0;
}

/* ---- POST /v1/predict ---- */

static enum MHD_Result predict_resumed(pd_request *req)
{
    predict_ctx *ctx = req->ctx;
    pd_wait_state how = ctx->waiter.state;
    pd_flight_outcome o;
    pd_pool_waiter_finish(req->srv->pool, &ctx->waiter, &o);
    enum MHD_Result r;
    if (how == PD_WAIT_SHUTDOWN) {
        char detail[160];
        snprintf(req->retry_after, sizeof req->retry_after, "5");
        snprintf(req->location, sizeof req->location, "/v1/jobs/%s", o.job_id);
        snprintf(detail, sizeof detail, "the server is shutting down; job %s resumes after the restart", o.job_id);
        r = pd_http_problem(req, 503, NULL, NULL, detail);
    } else if (o.state == PD_JOB_DONE) {
        req->source = "solver";
        r = pd_http_send_json(
            req, 200, pd_predict_render(req->srv, &ctx->q, ctx->sub, &ctx->key, &o.result, PD_SOURCE_SOLVER, NULL));
    } else if (o.state == PD_JOB_FAILED) {
        char detail[320];
        snprintf(detail, sizeof detail, "the solver failed: %s", o.error);
        r = pd_http_problem(req, 500, NULL, NULL, detail);
    } else if (o.state == PD_JOB_CANCELED) {
        r = pd_http_problem(req, 409, NULL, NULL, "the job was canceled (DELETE /v1/jobs/{id})");
    } else {
        r = pd_answer_accepted(req, o.job_id, pd_job_state_str(o.state), o.progress);
    }
    pd_cache_result_free(&o.result);
    return r;
}

enum MHD_Result pd_predict_post(pd_request *req)
{
    pd_server *srv = req->srv;
    pd_problem p;
    pd_error err = {{0}};
    if (!pd_http_is_json(req)) return pd_http_problem(req, 415, NULL, "Content-Type", "send application/json");
    cJSON *root = pd_validate_parse(req->body, req->body_len, &p);
    if (!root) return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    pd_query q;
    if (pd_validate_query(root, "", &q, &p)) {
        cJSON_Delete(root);
        return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    }
    if (q.has_psd || q.has_process || q.has_spray) { /* a powder, spray settings or a dose: powder.c */
        enum MHD_Result answer = pd_powder_post(req, root, &q);
        cJSON_Delete(root);
        return answer;
    }
    cJSON_Delete(root);
    predict_ctx *ctx = calloc(1, sizeof *ctx);
    if (!ctx) return pd_http_problem(req, 500, NULL, NULL, "out of memory");
    req->ctx = ctx;
    req->cleanup = predict_cleanup;
    ctx->q = q;
    if (resolve(srv, &ctx->q, "", &ctx->sub, &ctx->key, &p))
        return pd_http_problem(req, p.status, NULL, p.field, p.detail);

    pd_cache *c = pd_server_cache(srv, &err);
    if (!c) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    pd_cache_result r;
    pd_interp ip;
    pd_source source;
    pd_status lrc = pd_server_lookup(srv, c, &ctx->key, ctx->q.mode != PD_MODE_EXACT, &r, &source, &ip, &err);
    pd_server_cache_return(srv, c);
    if (lrc) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    if (source != PD_SOURCE_NONE) {
        req->source = pd_source_str(source);
        cJSON *doc = pd_predict_render(srv, &ctx->q, ctx->sub, &ctx->key, &r, source,
                                       source == PD_SOURCE_INTERPOLATED ? &ip : NULL);
        pd_cache_result_free(&r);
        return pd_http_send_json(req, 200, doc);
    }
    if (ctx->q.mode == PD_MODE_CACHED) {
        req->source = "miss";
        return pd_http_problem(req, 404, NULL, NULL,
                               "this point is not in the cache and cannot be interpolated; use mode \"auto\" or "
                               "\"exact\" to solve it");
    }

    double wait_s = ctx->q.wait_s >= 0 ? ctx->q.wait_s : srv->cfg.default_wait_s;
    cJSON *qj = pd_predict_query_json(&ctx->q);
    char *query_json = qj ? cJSON_PrintUnformatted(qj) : NULL;
    cJSON_Delete(qj);
    pd_point_submit s;
    memset(&s, 0, sizeof s);
    s.key = ctx->key;
    s.query_json = query_json;
    if (pd_budget_charge_to(srv->job_budget, 1)) {
        cJSON_free(query_json);
        return pd_http_problem(req, 429, NULL, NULL,
                               "this client creates jobs faster than the server allows "
                               "(--job-rate); retry after Retry-After seconds");
    }
    char why[400];
    if (pd_server_storage_refuses(srv, why, sizeof why)) { /* acknowledge nothing the storage may lose */
        cJSON_free(query_json);
        return pd_answer_unstored(req, 0, why);
    }
    pd_cache *wc = pd_server_cache(srv, &err);
    if (!wc) {
        cJSON_free(query_json);
        return pd_http_problem(req, 500, NULL, NULL, err.msg);
    }
    if (wait_s > 0) req->on_resume = predict_resumed; /* set before the pool may suspend the connection */
    pd_pool_submit(srv->pool, wc, &s, 1, wait_s > 0 ? pd_http_waiter(req, &ctx->waiter) : NULL, wait_s, &err);
    pd_server_cache_return(srv, wc);
    cJSON_free(query_json);
    req->source = "miss";
    switch (s.outcome) {
    case PD_SUBMIT_QUEUED:
    case PD_SUBMIT_JOINED:
        if (wait_s > 0) return MHD_YES; /* suspended; predict_resumed answers */
        return pd_answer_accepted(req, s.job_id, "queued", 0);
    case PD_SUBMIT_FULL:
        req->on_resume = NULL;
        return pd_answer_full(req);
    case PD_SUBMIT_STOPPING:
        req->on_resume = NULL;
        snprintf(req->retry_after, sizeof req->retry_after, "5");
        return pd_http_problem(req, 503, NULL, NULL, "the server is shutting down");
    case PD_SUBMIT_UNSTORED:
        req->on_resume = NULL;
        return pd_answer_unstored(req, s.disk_full, s.error);
    default:
        req->on_resume = NULL;
        return pd_http_problem(req, 500, NULL, NULL, err.msg);
    }
}

/* ---- POST /v1/predict/batch ---- */

/* The misses of one batch: their keys (the batch job's points) and, per accepted item, its index and query. */
typedef struct batch_misses {
    pd_cache_key *keys;
    size_t n_keys, cap_keys;
    cJSON *items; /* [{"index": i, "query": {...}}] for the job's spec */
} batch_misses;

static int misses_add(batch_misses *m, const pd_cache_key *k, size_t n)
{
    if (m->n_keys + n > m->cap_keys) {
        size_t cap = 2 * (m->cap_keys + n);
        pd_cache_key *g = realloc(m->keys, cap * sizeof *g);
        if (!g) return -1;
        m->keys = g;
        m->cap_keys = cap;
    }
    memcpy(m->keys + m->n_keys, k, n * sizeof *k);
    m->n_keys += n;
    return 0;
}

/* The batch job's spec: {"kind":"batch","key":{substrate, versions, mesh},"points":[[v, rho, d], ...],
 * "items":[{"index", "query"}]} (the points in the form pd_job_spec_keys reads, so the job resumes). */
static char *batch_spec(const batch_misses *m)
{
    cJSON *spec = cJSON_CreateObject();
    cJSON_AddStringToObject(spec, "kind", "batch");
    cJSON *key = cJSON_AddObjectToObject(spec, "key");
    cJSON_AddStringToObject(key, "substrate", m->keys[0].substrate);
    cJSON_AddStringToObject(key, "material_version", m->keys[0].material_version);
    cJSON_AddStringToObject(key, "solver_version", m->keys[0].solver_version);
    cJSON_AddStringToObject(key, "mesh", m->keys[0].mesh);
    cJSON *pts = cJSON_AddArrayToObject(spec, "points");
    for (size_t i = 0; pts && i < m->n_keys; i++) {
        cJSON *pt = cJSON_CreateArray();
        pd_json_add(pt, NULL, cJSON_CreateNumber((double)m->keys[i].velocity_m_s));
        pd_json_add(pt, NULL, cJSON_CreateNumber((double)m->keys[i].density_kg_m3));
        pd_json_add(pt, NULL, cJSON_CreateNumber((double)m->keys[i].diameter_nm));
        pd_json_add(pts, NULL, pt);
    }
    pd_json_add(spec, "items", cJSON_Duplicate(m->items, 1));
    char *text = cJSON_PrintUnformatted(spec);
    cJSON_Delete(spec);
    return text;
}

/* A batch answers what it can at once (hits, interpolations, problems) and puts every miss into ONE job
 * (pd_pool_submit_group): each queued item is a 202 naming that job, whose result lists the items once done
 * (pd_predict_batch_job_result), and the answer names it in "job" and Location. Items that do not fit the
 * interactive queue are refused with 503 and retry_after_s. A batch's points share one substrate's set: an
 * item on another substrate than the first miss's is queued in a job of its own batch later (503). */
enum MHD_Result pd_predict_batch(pd_request *req)
{
    pd_server *srv = req->srv;
    pd_problem p;
    pd_error err = {{0}};
    size_t n = 0;
    if (!pd_http_is_json(req)) return pd_http_problem(req, 415, NULL, "Content-Type", "send application/json");
    cJSON *root = pd_validate_parse(req->body, req->body_len, &p);
    if (!root) return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    const cJSON *arr = pd_validate_batch(root, &n, &p);
    if (!arr) {
        cJSON_Delete(root);
        return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    }
    if (pd_budget_charge(PD_BUDGET_BATCH_ITEM * (double)n)) { /* rendering n items on this thread (budget.h) */
        cJSON_Delete(root);
        return pd_http_problem(req, 429, NULL, NULL,
                               "this client's budget for work on the HTTP threads is spent; "
                               "retry after Retry-After seconds, or send smaller batches");
    }
    cJSON **items = calloc(n, sizeof *items);
    unsigned char *queued = calloc(n, 1);
    batch_misses m = {NULL, 0, 0, cJSON_CreateArray()};
    pd_cache *c = items && queued && m.items ? pd_server_cache(srv, &err) : NULL;
    if (!c) {
        free(items), free(queued), cJSON_Delete(m.items);
        cJSON_Delete(root);
        return pd_http_problem(req, 500, NULL, NULL, err.msg[0] ? err.msg : "out of memory");
    }
    /* room in the interactive queue now; a miss item goes into the job while its points fit */
    long room = (long)srv->cfg.queue_limit - (long)atomic_load(&srv->metrics.queue_interactive);
    size_t i = 0;
    for (const cJSON *e = arr->child; e; e = e->next, i++) {
        char prefix[32];
        pd_query q;
        const pd_substrate *sub;
        pd_cache_key k[PD_POWDER_NODES_MAX];
        size_t nk = 0;
        snprintf(prefix, sizeof prefix, "queries[%zu].", i);
        if (pd_validate_query(e, prefix, &q, &p)) {
            items[i] = pd_answer_item_problem(p.status, p.field, p.detail);
            continue;
        }
        if (q.has_psd || q.has_process || q.has_spray) {
            items[i] = pd_powder_batch_item(srv, c, e, &q, prefix, k, &nk);
            if (items[i]) continue;
        } else if (resolve(srv, &q, prefix, &sub, &k[0], &p)) {
            items[i] = pd_answer_item_problem(p.status, p.field, p.detail);
            continue;
        } else {
            pd_cache_result r;
            pd_interp ip;
            pd_source source;
            if (pd_server_lookup(srv, c, &k[0], q.mode != PD_MODE_EXACT, &r, &source, &ip, &err)) {
                items[i] = pd_answer_item_problem(500, NULL, err.msg);
                continue;
            }
            if (source != PD_SOURCE_NONE) {
                items[i] =
                    pd_predict_render(srv, &q, sub, &k[0], &r, source, source == PD_SOURCE_INTERPOLATED ? &ip : NULL);
                cJSON_AddNumberToObject(items[i], "status", 200);
                pd_cache_result_free(&r);
                continue;
            }
            if (q.mode == PD_MODE_CACHED) {
                items[i] = pd_answer_item_problem(404, NULL, "not in the cache and cannot be interpolated");
                continue;
            }
            nk = 1;
        }
        int same_set = !m.n_keys || (strcmp(m.keys[0].substrate, k[0].substrate) == 0 &&
                                     strcmp(m.keys[0].material_version, k[0].material_version) == 0 &&
                                     strcmp(m.keys[0].solver_version, k[0].solver_version) == 0);
        if ((long)nk > room || !same_set) {
            items[i] = pd_answer_item_problem(503, NULL,
                                              same_set ? "the solver queue is full; send this query again later"
                                                       : "a batch's solves share one substrate and method: send this "
                                                         "query again in a batch of its own");
            cJSON_AddNumberToObject(items[i], "retry_after_s", pd_answer_retry_after_s(srv));
            continue;
        }
        cJSON *it = cJSON_CreateObject();
        cJSON *qd = cJSON_Duplicate(e, 1);
        if (qd) cJSON_DeleteItemFromObjectCaseSensitive(qd, "wait_s");
        /* the method the key was made with, so the job's result is read back under it whatever the default */
        if (qd && !cJSON_GetObjectItemCaseSensitive(qd, "method"))
            cJSON_AddStringToObject(
                qd, "method", pd_impact_method_str((pd_impact_method)(q.method >= 0 ? q.method : srv->cfg.method)));
        if (!it || !qd || misses_add(&m, k, nk)) {
            cJSON_Delete(it), cJSON_Delete(qd);
            items[i] = pd_answer_item_problem(500, NULL, "out of memory");
            continue;
        }
        cJSON_AddNumberToObject(it, "index", (double)i);
        pd_json_add(it, "query", qd);
        pd_json_add(m.items, NULL, it);
        room -= (long)nk;
        queued[i] = 1;
    }
    cJSON_Delete(root);
    char job_id[PD_JOB_ID_LEN + 1] = "";
    char why[400] = "";
    int full = 0, disk_full = 0;
    unsigned refused = 0; /* 429: the client's job-creation rate is spent; 503: the storage refuses writes */
    pd_status rc = PD_OK;
    if (m.n_keys && pd_budget_charge_to(srv->job_budget, 1)) { /* the batch's misses are one job */
        refused = 429;
    } else if (m.n_keys && pd_server_storage_refuses(srv, why, sizeof why)) { /* acknowledge nothing it may lose */
        refused = 503;
    } else if (m.n_keys) {
        char *spec = batch_spec(&m);
        rc = spec ? pd_pool_submit_group(srv->pool, c, m.keys, m.n_keys, spec, job_id, &full, &err)
                  : pd_fail(&err, PD_ENOMEM, "out of memory");
        cJSON_free(spec);
        if (rc == PD_EIO) disk_full = pd_cache_disk_full(c);
    }
    pd_server_cache_return(srv, c);
    int queued_ok = m.n_keys && !refused && rc == PD_OK;
    cJSON *doc = cJSON_CreateObject();
    if (queued_ok) {
        snprintf(req->location, sizeof req->location, "/v1/jobs/%s", job_id);
        cJSON *job = cJSON_AddObjectToObject(doc, "job");
        cJSON_AddStringToObject(job, "job_id", job_id);
        cJSON_AddStringToObject(job, "location", req->location);
        cJSON_AddNumberToObject(job, "points", (double)m.n_keys);
    }
    cJSON *results = cJSON_AddArrayToObject(doc, "results");
    for (i = 0; i < n; i++) {
        if (queued[i] && queued_ok) {
            items[i] = pd_answer_accepted_doc(job_id, "queued", 0);
            cJSON_AddNumberToObject(items[i], "status", 202);
        } else if (queued[i] && refused == 429) {
            items[i] = pd_answer_item_problem(429, NULL,
                                              "this client creates jobs faster than the server allows "
                                              "(--job-rate)");
        } else if (queued[i] && (refused == 503 || rc == PD_EIO)) {
            char detail[512];
            snprintf(detail, sizeof detail, "the job could not be stored, so nothing was queued (%.300s); retry later",
                     refused ? why : err.msg);
            items[i] = pd_answer_item_problem(disk_full ? 507 : 503, NULL, detail);
            cJSON_AddNumberToObject(items[i], "retry_after_s", pd_answer_retry_after_s(srv));
        } else if (queued[i]) {
            items[i] = pd_answer_item_problem(full || rc == PD_ECANCELED ? 503 : 500, NULL,
                                              full ? "the solver queue is full; send this query again later"
                                              : rc == PD_ECANCELED ? "the server is shutting down"
                                                                   : err.msg);
            if (full) cJSON_AddNumberToObject(items[i], "retry_after_s", pd_answer_retry_after_s(srv));
        }
        pd_json_add(results, NULL, items[i] ? items[i] : pd_answer_item_problem(500, NULL, "out of memory"));
    }
    free(items), free(queued), free(m.keys), cJSON_Delete(m.items);
    req->source = "batch";
    return pd_http_send_json(req, 200, doc);
}

cJSON *pd_predict_batch_job_result(pd_server *srv, pd_cache *c, const char *spec_json)
{
    cJSON *spec = cJSON_Parse(spec_json ? spec_json : "");
    const cJSON *its = cJSON_GetObjectItemCaseSensitive(spec, "items");
    cJSON *out = cJSON_CreateObject(), *results = cJSON_AddArrayToObject(out, "results");
    pd_error err = {{0}};
    for (const cJSON *it = cJSON_IsArray(its) ? its->child : NULL; results && it; it = it->next) {
        const cJSON *obj = cJSON_GetObjectItemCaseSensitive(it, "query");
        double index = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(it, "index"));
        pd_query q;
        pd_problem p;
        const pd_substrate *sub;
        pd_cache_key k;
        cJSON *item = NULL;
        if (pd_validate_query(obj, "", &q, &p) == 0) {
            if (q.has_psd || q.has_process || q.has_spray) {
                item = pd_powder_query_result(srv, c, obj);
            } else if (resolve(srv, &q, "", &sub, &k, &p) == 0) {
                pd_cache_result r;
                pd_interp ip;
                pd_source source;
                if (pd_server_lookup(srv, c, &k, q.mode != PD_MODE_EXACT, &r, &source, &ip, &err) == PD_OK &&
                    source != PD_SOURCE_NONE) {
                    item =
                        pd_predict_render(srv, &q, sub, &k, &r, source == PD_SOURCE_CACHE ? PD_SOURCE_SOLVER : source,
                                          source == PD_SOURCE_INTERPOLATED ? &ip : NULL);
                    pd_cache_result_free(&r);
                }
            }
        }
        if (item)
            cJSON_AddNumberToObject(item, "status", 200);
        else
            item = pd_answer_item_problem(500, NULL, "the solve of this query failed or was canceled");
        cJSON_AddNumberToObject(item, "index", index);
        pd_json_add(results, NULL, item);
    }
    cJSON_Delete(spec);
    return out;
}
