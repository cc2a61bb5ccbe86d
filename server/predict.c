/* predict.c — the prediction routes (predict.h), point and powder queries alike.
 *
 * A query becomes a plan (core/plan.h): a point query one node, a powder its size slices. Every node is looked
 * up per mode:
 *   auto:   exact cache hit, else trilinear interpolation when every surrounding cached point is there and
 *           the cell is no larger than a map cell (lookup.h), else a solve;
 *   cached: exact hit or interpolation, never a solve (404 when a node has neither);
 *   exact:  exact hit or a solve.
 * Every node there: 200 with the document of core/render.h. Otherwise the plan's keys go to the pool, a point
 * as a point job (pd_pool_submit, its waiter linked at once), a powder as one interactive query job
 * (pd_pool_submit_group: single-flight with every other query and map); the connection is suspended on the
 * missing keys' flights one after the other until every node is there or wait_s has passed, then answered
 * 200, or 202 + Location: /v1/jobs/{id}, whose GET renders the same document from the cache once it is done.
 * A full queue answers 503 + Retry-After. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "clock.h"
#include "polydep/impact.h"
#include "answer.h"
#include "plan.h"
#include "powder.h"
#include "predict.h"
#include "render.h"
#include "server.h"
#include "jsonutil.h"

/* ---- a query's plan ---- */

static pd_status counted_lookup(void *srv, pd_cache *c, const pd_cache_key *k, int allow_interpolation,
                                pd_cache_result *r, pd_source *source, pd_interp *ip, pd_error *err)
{
    return pd_server_lookup(srv, c, k, allow_interpolation, r, source, ip, err);
}

/* The validated query q (of the request object obj) to its plan on this server: the powder members, the
 * substrate, the model (q.method resolved), the nodes and keys; or PD_EINVAL with *p naming the field (429 when
 * the client's budget refused a nozzle solve). */
static pd_status plan_query(pd_server *srv, const cJSON *obj, const pd_query *q, const char *prefix, pd_plan *pl,
                            pd_problem *p)
{
    pd_powder_query pq;
    if (pd_powder_validate(obj, prefix, q, &pq, p)) return PD_EINVAL;
    const pd_substrate *sub = pd_substrates_find(&srv->substrates, q->substrate);
    if (!sub)
        return pd_validate_fail(p, 422, prefix, "substrate", "unknown substrate '%s'; GET /v1/materials lists them",
                                q->substrate);
    if (pd_validate_model(&pq.q, srv->cfg.method, sub->failure_strain, prefix, p)) return PD_EINVAL;
    pd_plan_env env;
    memset(&env, 0, sizeof env);
    snprintf(env.mesh, sizeof env.mesh, "%s", srv->cfg.mesh);
    env.default_method = srv->cfg.method;
    env.nozzle = pd_powder_nozzle_solve;
    env.nozzle_ctx = srv;
    env.lookup = counted_lookup;
    env.lookup_ctx = srv;
    const char *field = "body";
    pd_error err = {{0}};
    if (pd_plan_make(&env, &pq, sub, pl, &field, &err))
        return pd_validate_fail(p, pd_budget_refused(NULL) ? 429 : 422, prefix, field, "%s", err.msg);
    return PD_OK;
}

/* The detail of a 404 in mode cached: what is missing. */
static void cached_miss_detail(const pd_plan *pl, size_t missing, int batch, char *buf, size_t n)
{
    if (pl->kind == PD_PLAN_POINT)
        snprintf(buf, n, "%s",
                 batch ? "not in the cache and cannot be interpolated"
                       : "this point is not in the cache and cannot be interpolated; use mode \"auto\" "
                         "or \"exact\" to solve it");
    else if (batch)
        snprintf(buf, n, "points of the powder are not in the cache and cannot be interpolated");
    else
        snprintf(buf, n,
                 "%zu of the powder's %zu points are not in the cache and cannot be interpolated; use mode \"auto\" "
                 "or \"exact\" to solve them",
                 missing, pl->n);
}

/* A request object's query as a job keeps it: without wait_s, with the method its keys were made with, so the
 * job's result is read back under it whatever the daemon's default. */
static cJSON *spec_query(const cJSON *obj, int method)
{
    cJSON *q = cJSON_Duplicate(obj, 1);
    if (q) cJSON_DeleteItemFromObjectCaseSensitive(q, "wait_s");
    if (q && !cJSON_GetObjectItemCaseSensitive(q, "method"))
        cJSON_AddStringToObject(q, "method", pd_impact_method_str((pd_impact_method)method));
    return q;
}

/* A query job's spec: {"kind": kind, "key": {substrate, versions, mesh}, "points": [[v, rho, d_nm], ...], name:
 * what} (the points in the form pd_job_spec_keys reads, so the job resumes). Takes what (NULL: null). */
static char *job_spec(const char *kind, const pd_cache_key *keys, size_t n, const char *name, cJSON *what)
{
    cJSON *spec = cJSON_CreateObject();
    cJSON_AddStringToObject(spec, "kind", kind);
    cJSON *key = cJSON_AddObjectToObject(spec, "key");
    cJSON_AddStringToObject(key, "substrate", keys[0].substrate);
    cJSON_AddStringToObject(key, "material_version", keys[0].material_version);
    cJSON_AddStringToObject(key, "solver_version", keys[0].solver_version);
    cJSON_AddStringToObject(key, "mesh", keys[0].mesh);
    cJSON *pts = cJSON_AddArrayToObject(spec, "points");
    for (size_t i = 0; pts && i < n; i++) {
        cJSON *pt = cJSON_CreateArray();
        pd_json_add(pt, NULL, cJSON_CreateNumber((double)keys[i].velocity_m_s));
        pd_json_add(pt, NULL, cJSON_CreateNumber((double)keys[i].density_kg_m3));
        pd_json_add(pt, NULL, cJSON_CreateNumber((double)keys[i].diameter_nm));
        pd_json_add(pts, NULL, pt);
    }
    pd_json_add(spec, name, what ? what : cJSON_CreateNull());
    char *text = cJSON_PrintUnformatted(spec);
    cJSON_Delete(spec);
    return text;
}

/* ---- POST /v1/predict ---- */

typedef struct query_ctx {
    pd_waiter waiter;
    pd_plan pl;
    size_t waiting;    /* the node whose key's flight the waiter waits for */
    double deadline_s; /* monotonic: the request waits no longer */
    char job_id[PD_JOB_ID_LEN + 1];
} query_ctx;

static void query_cleanup(pd_request *req)
{
    query_ctx *ctx = req->ctx;
    if (!ctx) return;
    pd_pool_waiter_abandon(req->srv->pool, &ctx->waiter);
    pd_plan_free(&ctx->pl);
    free(ctx);
    req->ctx = NULL;
}

/* 200 with the plan's document (every node there), rendered on c, which is given back. */
static enum MHD_Result answer_plan(pd_request *req, pd_cache *c)
{
    query_ctx *ctx = req->ctx;
    cJSON *doc = pd_render_prediction(c, &ctx->pl);
    pd_server_cache_return(req->srv, c);
    req->source = pd_source_str(pd_plan_source(&ctx->pl));
    return pd_http_send_json(req, 200, doc);
}

/* 202 with the job and its live state. */
static enum MHD_Result pending(pd_request *req)
{
    query_ctx *ctx = req->ctx;
    pd_job_row row;
    double progress = 0;
    memset(&row, 0, sizeof row);
    pd_pool_job_live(req->srv->pool, ctx->job_id, &row, &progress);
    return pd_answer_accepted(req, ctx->job_id, pd_job_state_str(row.state), progress);
}

/* The answer of a job that could not be queued: 503 (queue full, shutting down), 507/503 (not stored) or 500. */
static enum MHD_Result refused(pd_request *req, pd_status rc, int full, int disk_full, const char *why)
{
    if (full) return pd_answer_full(req);
    if (rc == PD_ECANCELED) {
        snprintf(req->retry_after, sizeof req->retry_after, "5");
        return pd_http_problem(req, 503, NULL, NULL, "the server is shutting down");
    }
    if (rc == PD_EIO) return pd_answer_unstored(req, disk_full, why);
    return pd_http_problem(req, 500, NULL, NULL, why);
}

static enum MHD_Result query_resumed(pd_request *req);

/* Every node there: 200. Time left: wait for the next missing node's flight. Else 202, or the job's end. */
static enum MHD_Result answer_or_wait(pd_request *req)
{
    query_ctx *ctx = req->ctx;
    pd_server *srv = req->srv;
    pd_error err = {{0}};
    size_t missing = 0;
    pd_cache *c = pd_server_cache(srv, &err);
    if (!c) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    if (pd_plan_lookup(&ctx->pl, c, &missing, &err)) {
        pd_server_cache_return(srv, c);
        return pd_http_problem(req, 500, NULL, NULL, err.msg);
    }
    if (!missing) return answer_plan(req, c);
    pd_server_cache_return(srv, c);
    double left = ctx->deadline_s - pd_clock_monotonic_s();
    if (left <= 0) return pending(req);
    for (size_t i = 0; i < ctx->pl.n; i++) {
        if (ctx->pl.have[i]) continue;
        ctx->waiting = i;
        req->on_resume = query_resumed; /* before the pool may suspend the connection */
        if (pd_pool_wait_key(srv->pool, &ctx->pl.key[i], pd_http_waiter(req, &ctx->waiter), left)) return MHD_YES;
        req->on_resume = NULL;
    }
    /* No missing node is in flight: it finished after the lookup, or the job ended without it. */
    if (!(c = pd_server_cache(srv, &err))) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    pd_job_row row;
    int found = 0;
    memset(&row, 0, sizeof row);
    pd_status rc = pd_plan_lookup(&ctx->pl, c, &missing, &err);
    if (rc == PD_OK && !missing) return answer_plan(req, c);
    if (rc == PD_OK) rc = pd_job_get(c, ctx->job_id, &row, &found, &err);
    pd_server_cache_return(srv, c);
    enum MHD_Result answer;
    if (rc)
        answer = pd_http_problem(req, 500, NULL, NULL, err.msg);
    else if (found && row.state == PD_JOB_CANCELED)
        answer = pd_http_problem(req, 409, NULL, NULL, "the job was canceled (DELETE /v1/jobs/{id})");
    else if (found && (row.state == PD_JOB_FAILED || row.state == PD_JOB_DONE))
        answer = pd_http_problem(req, 500, NULL, NULL, row.error[0] ? row.error : "a point could not be solved");
    else
        answer = pending(req);
    pd_job_row_free(&row);
    return answer;
}

/* The one resume path: the flight waited for ended (or the wait did). */
static enum MHD_Result query_resumed(pd_request *req)
{
    query_ctx *ctx = req->ctx;
    pd_wait_state how = ctx->waiter.state;
    pd_flight_outcome o;
    pd_pool_waiter_finish(req->srv->pool, &ctx->waiter, &o);
    enum MHD_Result r;
    if (how == PD_WAIT_SHUTDOWN) {
        char detail[160];
        snprintf(req->retry_after, sizeof req->retry_after, "5");
        snprintf(req->location, sizeof req->location, "/v1/jobs/%s", ctx->job_id);
        snprintf(detail, sizeof detail, "the server is shutting down; job %s resumes after the restart", ctx->job_id);
        r = pd_http_problem(req, 503, NULL, NULL, detail);
    } else if (o.state == PD_JOB_FAILED) {
        char detail[320];
        snprintf(detail, sizeof detail, "the solver failed: %s", o.error);
        r = pd_http_problem(req, 500, NULL, NULL, detail);
    } else if (o.state == PD_JOB_CANCELED) {
        r = pd_http_problem(req, 409, NULL, NULL, "the job was canceled (DELETE /v1/jobs/{id})");
    } else {
        if (o.state == PD_JOB_DONE) pd_plan_solved(&ctx->pl, &ctx->pl.key[ctx->waiting], &o.result);
        r = answer_or_wait(req); /* the rest, or 202 once the wait is over */
    }
    pd_cache_result_free(&o.result);
    return r;
}

/* Hand the plan's keys to the pool as the request's job (ctx->job_id): a point as a point job with the
 * waiter linked at once (wait_s > 0), a powder as one query job. An answer is queued in *answer when it could
 * not be; else *answer is MHD_YES when the connection is suspended, and 0 is returned on success. */
static int submit(pd_request *req, pd_cache *c, const cJSON *obj, double wait_s, enum MHD_Result *answer)
{
    query_ctx *ctx = req->ctx;
    pd_server *srv = req->srv;
    pd_error err = {{0}};
    pd_plan *pl = &ctx->pl;
    if (pl->kind == PD_PLAN_POINT) {
        cJSON *qj = pd_query_point_json(&pl->pq.q);
        char *query_json = qj ? cJSON_PrintUnformatted(qj) : NULL;
        cJSON_Delete(qj);
        pd_point_submit s;
        memset(&s, 0, sizeof s);
        s.key = pl->key[0];
        s.query_json = query_json;
        ctx->waiting = 0;
        if (wait_s > 0) req->on_resume = query_resumed; /* set before the pool may suspend the connection */
        pd_pool_submit(srv->pool, c, &s, 1, wait_s > 0 ? pd_http_waiter(req, &ctx->waiter) : NULL, wait_s, &err);
        cJSON_free(query_json);
        snprintf(ctx->job_id, sizeof ctx->job_id, "%s", s.job_id);
        if (s.outcome == PD_SUBMIT_QUEUED || s.outcome == PD_SUBMIT_JOINED) {
            *answer = MHD_YES; /* suspended when wait_s > 0: query_resumed answers */
            return wait_s > 0 ? 1 : 0;
        }
        req->on_resume = NULL;
        pd_status rc = s.outcome == PD_SUBMIT_STOPPING   ? PD_ECANCELED
                       : s.outcome == PD_SUBMIT_UNSTORED ? PD_EIO
                                                         : PD_EINTERNAL;
        *answer = refused(req, rc, s.outcome == PD_SUBMIT_FULL, s.disk_full,
                          s.outcome == PD_SUBMIT_UNSTORED ? s.error : err.msg);
        return 1;
    }
    pd_cache_key keys[PD_POWDER_NODES_MAX];
    size_t nk = pd_plan_keys(pl, keys);
    char *spec = job_spec("powder", keys, nk, "query", spec_query(obj, pl->pq.q.method));
    int full = 0;
    pd_status rc = spec ? pd_pool_submit_group(srv->pool, c, keys, nk, spec, ctx->job_id, &full, &err)
                        : pd_fail(&err, PD_ENOMEM, "out of memory");
    cJSON_free(spec);
    if (rc) {
        *answer = refused(req, rc, full, pd_cache_disk_full(c), err.msg);
        return 1;
    }
    return 0;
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
    query_ctx *ctx = NULL;
    enum MHD_Result answer;
    pd_cache *c = NULL;
    size_t missing = 0;
    if (pd_validate_query(root, "", &q, &p)) {
        answer = pd_http_problem(req, p.status, NULL, p.field, p.detail);
        goto done;
    }
    if (!(ctx = calloc(1, sizeof *ctx))) {
        answer = pd_http_problem(req, 500, NULL, NULL, "out of memory");
        goto done;
    }
    req->ctx = ctx;
    req->cleanup = query_cleanup;
    if (plan_query(srv, root, &q, "", &ctx->pl, &p)) {
        answer = pd_http_problem(req, p.status, NULL, p.field, p.detail);
        goto done;
    }
    if (!(c = pd_server_cache(srv, &err)) || pd_plan_lookup(&ctx->pl, c, &missing, &err)) {
        answer = pd_http_problem(req, 500, NULL, NULL, err.msg);
        goto done;
    }
    if (!missing) {
        answer = answer_plan(req, c);
        c = NULL;
        goto done;
    }
    req->source = "miss";
    if (ctx->pl.pq.q.mode == PD_MODE_CACHED) {
        char detail[200];
        cached_miss_detail(&ctx->pl, missing, 0, detail, sizeof detail);
        answer = pd_http_problem(req, 404, NULL, NULL, detail);
        goto done;
    }
    char why[400];
    if (pd_budget_charge_to(srv->job_budget, 1)) {
        answer = pd_http_problem(req, 429, NULL, NULL,
                                 "this client creates jobs faster than the server allows "
                                 "(--job-rate); retry after Retry-After seconds");
        goto done;
    }
    if (pd_server_storage_refuses(srv, why, sizeof why)) { /* acknowledge nothing the storage may lose */
        answer = pd_answer_unstored(req, 0, why);
        goto done;
    }
    double wait_s = ctx->pl.pq.q.wait_s >= 0 ? ctx->pl.pq.q.wait_s : srv->cfg.default_wait_s;
    ctx->deadline_s = pd_clock_monotonic_s() + wait_s;
    if (submit(req, c, root, wait_s, &answer)) goto done;
    pd_server_cache_return(srv, c);
    c = NULL;
    answer = answer_or_wait(req);
done:
    if (c) pd_server_cache_return(srv, c);
    cJSON_Delete(root);
    return answer;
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
    pd_plan *pl = calloc(1, sizeof *pl);
    batch_misses m = {NULL, 0, 0, cJSON_CreateArray()};
    pd_cache *c = items && queued && pl && m.items ? pd_server_cache(srv, &err) : NULL;
    if (!c) {
        free(items), free(queued), free(pl), cJSON_Delete(m.items);
        cJSON_Delete(root);
        return pd_http_problem(req, 500, NULL, NULL, err.msg[0] ? err.msg : "out of memory");
    }
    /* room in the interactive queue now; a miss item goes into the job while its points fit */
    long room = (long)srv->cfg.queue_limit - (long)atomic_load(&srv->metrics.queue_interactive);
    size_t i = 0;
    for (const cJSON *e = arr->child; e; e = e->next, i++) {
        char prefix[32];
        pd_query q;
        pd_cache_key k[PD_POWDER_NODES_MAX];
        size_t nk = 0, missing = 0;
        snprintf(prefix, sizeof prefix, "queries[%zu].", i);
        pd_plan_free(pl);
        if (pd_validate_query(e, prefix, &q, &p) || plan_query(srv, e, &q, prefix, pl, &p)) {
            items[i] = pd_answer_item_problem(p.status, p.field, p.detail);
            continue;
        }
        if (pd_plan_lookup(pl, c, &missing, &err)) {
            items[i] = pd_answer_item_problem(500, NULL, err.msg);
            continue;
        }
        if (!missing) {
            items[i] = pd_render_prediction(c, pl);
            cJSON_AddNumberToObject(items[i], "status", 200);
            continue;
        }
        if (pl->pq.q.mode == PD_MODE_CACHED) {
            char detail[200];
            cached_miss_detail(pl, missing, 1, detail, sizeof detail);
            items[i] = pd_answer_item_problem(404, NULL, detail);
            continue;
        }
        nk = pd_plan_keys(pl, k); /* the batch's one job solves them (and is charged to --job-rate once) */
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
        cJSON *qd = spec_query(e, pl->pq.q.method);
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
    pd_plan_free(pl);
    free(pl);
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
        char *spec = job_spec("batch", m.keys, m.n_keys, "items", cJSON_Duplicate(m.items, 1));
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

/* ---- the results of query jobs ---- */

/* The answer to one query (a request object) from the cache, as its finished job gives it: every node it
 * needed is solved for it; NULL if a node is missing. */
static cJSON *query_result(pd_server *srv, pd_cache *c, const cJSON *obj)
{
    pd_query q;
    pd_problem p;
    pd_error err = {{0}};
    size_t missing = 1;
    cJSON *out = NULL;
    pd_plan *pl = calloc(1, sizeof *pl);
    if (pl && obj && pd_validate_query(obj, "", &q, &p) == PD_OK && plan_query(srv, obj, &q, "", pl, &p) == PD_OK) {
        for (size_t i = 0; i < pl->n; i++)
            pl->was_missing[i] = 1; /* the job solved what was missing */
        if (pd_plan_lookup(pl, c, &missing, &err) == PD_OK && !missing) out = pd_render_prediction(c, pl);
    }
    if (pl) pd_plan_free(pl);
    free(pl);
    return out;
}

cJSON *pd_predict_powder_job_result(pd_server *srv, pd_cache *c, const char *spec_json)
{
    cJSON *spec = cJSON_Parse(spec_json ? spec_json : "");
    cJSON *out = query_result(srv, c, cJSON_GetObjectItemCaseSensitive(spec, "query"));
    cJSON_Delete(spec);
    return out;
}

cJSON *pd_predict_batch_job_result(pd_server *srv, pd_cache *c, const char *spec_json)
{
    cJSON *spec = cJSON_Parse(spec_json ? spec_json : "");
    const cJSON *its = cJSON_GetObjectItemCaseSensitive(spec, "items");
    cJSON *out = cJSON_CreateObject(), *results = cJSON_AddArrayToObject(out, "results");
    for (const cJSON *it = cJSON_IsArray(its) ? its->child : NULL; results && it; it = it->next) {
        double index = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(it, "index"));
        cJSON *item = query_result(srv, c, cJSON_GetObjectItemCaseSensitive(it, "query"));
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
