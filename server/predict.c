/* predict.c — the prediction routes (predict.h).
 *
 * auto:   exact cache hit, else trilinear interpolation when every surrounding cached point is there and
 *         the cell is no larger than a map cell (INTERP_MAX_*), else a solve;
 * cached: exact hit or interpolation, never a solve (404 when neither);
 * exact:  exact hit or a solve.
 * A solve is queued in the worker pool; the connection is suspended until the result or wait_s, then
 * answered 200 or 202 + Location: /v1/jobs/{id}. A full queue answers 503 + Retry-After. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "polydep/coverage.h"
#include "polydep/version.h"
#include "powder.h"
#include "predict.h"
#include "server.h"
#include "solve.h"
#include "jsonutil.h"

/* The largest cell interpolated across (the default map's spacing is 1 g/cm3, 5 um, 100 m/s). */
#define INTERP_MAX_DENSITY_KG_M3 2500
#define INTERP_MAX_DIAMETER_NM 10000
#define INTERP_MAX_VELOCITY_M_S 100

/* The range of the paper's Fig. 5 maps, which the solver was validated against. */
#define MAP_DENSITY_LO 2.95
#define MAP_DENSITY_HI 10.95
#define MAP_DIAMETER_LO 10.0
#define MAP_DIAMETER_HI 50.0
#define MAP_VELOCITY_LO 200.0
#define MAP_VELOCITY_HI 400.0

/* ---- interpolation ---- */

static double lerp_t(long x, long lo, long hi)
{
    return hi > lo ? (double)(x - lo) / (double)(hi - lo) : 0.0;
}

/* Trilinear interpolation in (velocity, density, diameter) over the cached box around k. 1 when done. */
static int interpolate(pd_cache *c, const pd_cache_key *k, pd_cache_result *out, pd_interp *ip, pd_error *err)
{
    pd_cache_bracket b;
    if (pd_cache_bracket_find(c, k, &b, err)) return 0;
    if (b.velocity_lo < 0 || b.velocity_hi < 0 || b.density_lo < 0 || b.density_hi < 0 || b.diameter_lo < 0 ||
        b.diameter_hi < 0)
        return 0;
    if (b.velocity_hi - b.velocity_lo > INTERP_MAX_VELOCITY_M_S ||
        b.density_hi - b.density_lo > INTERP_MAX_DENSITY_KG_M3 ||
        b.diameter_hi - b.diameter_lo > INTERP_MAX_DIAMETER_NM)
        return 0;
    double tv = lerp_t(k->velocity_m_s, b.velocity_lo, b.velocity_hi);
    double tr = lerp_t(k->density_kg_m3, b.density_lo, b.density_hi);
    double td = lerp_t(k->diameter_nm, b.diameter_lo, b.diameter_hi);
    double eta = 0, pen = 0, crater = 0, contact = 0, eroded = 0, lo = INFINITY, hi = -INFINITY;
    int corners = 0;
    for (int iv = 0; iv < 2; iv++)
        for (int ir = 0; ir < 2; ir++)
            for (int id = 0; id < 2; id++) {
                double w = (iv ? tv : 1 - tv) * (ir ? tr : 1 - tr) * (id ? td : 1 - td);
                /* a degenerate axis has lo == hi: visit it once */
                if ((iv && b.velocity_hi == b.velocity_lo) || (ir && b.density_hi == b.density_lo) ||
                    (id && b.diameter_hi == b.diameter_lo))
                    continue;
                pd_cache_key ck = *k;
                ck.velocity_m_s = iv ? b.velocity_hi : b.velocity_lo;
                ck.density_kg_m3 = ir ? b.density_hi : b.density_lo;
                ck.diameter_nm = id ? b.diameter_hi : b.diameter_lo;
                pd_cache_result r;
                int found = 0;
                if (pd_cache_get(c, &ck, &r, &found, err) || !found) return 0;
                eta += w * r.eta;
                pen += w * r.max_penetration_m;
                crater += w * r.crater_radius_m;
                contact += w * r.contact_time_s;
                eroded += w * r.eroded_volume_m3;
                lo = fmin(lo, r.eta);
                hi = fmax(hi, r.eta);
                corners++;
                pd_cache_result_free(&r);
            }
    if (corners < 2) return 0; /* a single point is an exact hit, handled before */
    memset(out, 0, sizeof *out);
    out->eta = eta;
    /* Vr from eta and the query's velocity, by the paper's Eq. 4 */
    out->rebound_velocity_m_s = (double)k->velocity_m_s * sqrt(fmax(0, 1 - eta));
    snprintf(out->end_reason, sizeof out->end_reason, "interpolated");
    out->max_penetration_m = pen;
    out->crater_radius_m = crater;
    out->contact_time_s = contact;
    out->eroded_volume_m3 = eroded;
    out->energy_json = strdup("{}");
    if (!out->energy_json) return 0;
    ip->corners = corners;
    ip->error_estimate = 0.5 * (hi - lo);
    ip->box = b;
    return 1;
}

/* ---- rendering ---- */

static void warn(cJSON *warnings, const char *text)
{
    pd_json_add(warnings, NULL, cJSON_CreateString(text));
}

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
    if (q->powder_mass_g_m2 > 0) cJSON_AddNumberToObject(j, "powder_mass_g_m2", q->powder_mass_g_m2);
    return j;
}

cJSON *pd_predict_render(const pd_server *srv, const pd_query *q, const pd_substrate *sub, const pd_cache_key *k,
                         const pd_cache_result *r, const char *source, const pd_interp *ip)
{
    cJSON *j = cJSON_CreateObject();
    (void)srv;
    if (!j) return NULL;
    double eta = r->eta;
    double rho = pd_cache_key_density_kg_m3(k), d = pd_cache_key_diameter_m(k);
    double v = (double)k->velocity_m_s;
    cJSON *warnings = cJSON_CreateArray();

    /* Deposition probability and coverage: include/polydep/coverage.h (branch coating), the paper's
     * Table 4 calibration, one particle size. */
    pd_coverage_model cm;
    pd_coverage_model_default(&cm);
    cm.eta_threshold = sub->eta_threshold;
    double p_dep = pd_coverage_probability(&cm, eta);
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
    int have_cov = pd_coverage_predict(&cm, &cin, &cov, &err) == PD_OK;

    cJSON_AddNumberToObject(j, "eta", eta);
    cJSON_AddStringToObject(j, "verdict", eta > sub->eta_threshold ? "deposit" : "rebound");
    cJSON_AddNumberToObject(j, "eta_threshold", sub->eta_threshold);
    cJSON_AddNumberToObject(j, "deposition_probability", p_dep);
    if (have_cov)
        cJSON_AddNumberToObject(j, "coverage_pct", 100 * cov.coverage);
    else
        cJSON_AddNullToObject(j, "coverage_pct");
    cJSON_AddNumberToObject(j, "rebound_velocity_m_s", r->rebound_velocity_m_s);
    cJSON_AddStringToObject(j, "source", source);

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

    cJSON *model = cJSON_AddObjectToObject(j, "model");
    cJSON_AddStringToObject(model, "solver_version", k->solver_version);
    cJSON_AddStringToObject(model, "material_set", sub->id);
    cJSON_AddStringToObject(model, "material_set_version", sub->version);
    cJSON_AddNumberToObject(model, "failure_strain", sub->failure_strain);
    cJSON_AddNumberToObject(model, "friction", pd_solve_friction());
    cJSON_AddStringToObject(model, "mesh", k->mesh);
    cJSON_AddStringToObject(model, "coverage_model", "include/polydep/coverage.h, Table 4 fit");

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
        if (fabs(eta - sub->eta_threshold) < ip->error_estimate)
            warn(warnings, "eta is within the interpolation error of the threshold: the verdict is uncertain; "
                           "use mode \"exact\"");
    }
    if (1e-3 * rho < MAP_DENSITY_LO || 1e-3 * rho > MAP_DENSITY_HI)
        warn(warnings, "density outside 2.95-10.95 g/cm3, the range the paper's maps cover: extrapolation");
    if (1e6 * d < MAP_DIAMETER_LO || 1e6 * d > MAP_DIAMETER_HI)
        warn(warnings, "diameter outside 10-50 um, the range the paper's maps cover: extrapolation");
    if (v < MAP_VELOCITY_LO || v > MAP_VELOCITY_HI)
        warn(warnings, "velocity outside 200-400 m/s, the range the paper's maps cover: extrapolation");
    if (r->energy_drift_frac > 0.05) warn(warnings, "the solve's total energy drifted by more than 5 %");
    if (have_cov)
        for (unsigned b = 0; b < PD_COV_WARN_COUNT; b++)
            if (cov.warnings & (1u << b)) {
                char text[200];
                snprintf(text, sizeof text, "coverage: %s", pd_coverage_warning_str(1u << b));
                warn(warnings, text);
            }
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

int pd_predict_retry_after_s(const pd_server *srv)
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

/* A validated query to its substrate and key, or a problem. */
static int resolve(const pd_server *srv, const pd_query *q, const char *prefix, const pd_substrate **sub,
                   pd_cache_key *k, pd_problem *p)
{
    *sub = pd_substrates_find(&srv->substrates, q->substrate);
    if (!*sub) {
        p->status = 422;
        snprintf(p->field, sizeof p->field, "%ssubstrate", prefix);
        snprintf(p->detail, sizeof p->detail, "unknown substrate '%s'; GET /v1/materials lists them", q->substrate);
        return -1;
    }
    pd_error err;
    if (pd_server_key(srv, *sub, 1e3 * q->density_g_cm3, 1e-6 * q->diameter_um, q->velocity_m_s, k, &err)) {
        p->status = 422;
        snprintf(p->field, sizeof p->field, "%sbody", prefix);
        snprintf(p->detail, sizeof p->detail, "%s", err.msg);
        return -1;
    }
    return 0;
}

/* Exact hit, or interpolation when the mode allows. 1 with *r and *source filled; -1 when the database
 * failed (out of memory, I/O): an error, not a miss, so a cached point is never reported absent or re-solved. */
int pd_predict_lookup(pd_server *srv, pd_cache *c, const pd_query *q, const pd_cache_key *k, pd_cache_result *r,
                      const char **source, pd_interp *ip, pd_error *err)
{
    int found = 0;
    err->msg[0] = '\0';
    if (pd_cache_get(c, k, r, &found, err) != PD_OK) return -1;
    if (found) {
        atomic_fetch_add(&srv->metrics.cache_hits, 1);
        *source = "cache";
        return 1;
    }
    if (q->mode != PD_MODE_EXACT && interpolate(c, k, r, ip, err)) {
        atomic_fetch_add(&srv->metrics.cache_interpolated, 1);
        *source = "interpolated";
        return 1;
    }
    if (err->msg[0]) return -1; /* interpolate() stopped on a database error */
    atomic_fetch_add(&srv->metrics.cache_misses, 1);
    return 0;
}

cJSON *pd_predict_accepted_doc(const char *job_id, const char *state, double progress)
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

enum MHD_Result pd_predict_send_accepted(pd_request *req, const char *job_id, const char *state, double progress)
{
    snprintf(req->location, sizeof req->location, "/v1/jobs/%s", job_id);
    snprintf(req->retry_after, sizeof req->retry_after, "%d", pd_predict_retry_after_s(req->srv));
    req->source = "queued";
    return pd_http_send_json(req, 202, pd_predict_accepted_doc(job_id, state, progress));
}

enum MHD_Result pd_predict_send_full(pd_request *req)
{
    snprintf(req->retry_after, sizeof req->retry_after, "%d", pd_predict_retry_after_s(req->srv));
    return pd_http_problem(req, 503, NULL, NULL, "the solver queue is full; retry later");
}

enum MHD_Result pd_predict_send_unstored(pd_request *req, int disk_full, const char *why)
{
    char detail[400];
    snprintf(req->retry_after, sizeof req->retry_after, "%d", disk_full ? 30 : 2);
    snprintf(detail, sizeof detail, "the job could not be stored, so nothing was queued (%.300s); retry later", why);
    return pd_http_problem(req, disk_full ? 507 : 503, NULL, NULL, detail);
}

int pd_predict_storage_refuses(pd_server *srv, char *why, size_t n)
{
    char reason[512];
    if (pd_health_ok(srv->health, reason, sizeof reason)) return 0;
    snprintf(why, n, "the storage is failing: %.300s", reason);
    return 1;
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
        r = pd_http_send_json(req, 200,
                              pd_predict_render(req->srv, &ctx->q, ctx->sub, &ctx->key, &o.result, "solver", NULL));
    } else if (o.state == PD_JOB_FAILED) {
        char detail[320];
        snprintf(detail, sizeof detail, "the solver failed: %s", o.error);
        r = pd_http_problem(req, 500, "Solver Failed", NULL, detail);
    } else if (o.state == PD_JOB_CANCELED) {
        r = pd_http_problem(req, 409, NULL, NULL, "the job was canceled (DELETE /v1/jobs/{id})");
    } else {
        r = pd_predict_send_accepted(req, o.job_id, pd_job_state_str(o.state), o.progress);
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
    const char *source = NULL;
    int hit = pd_predict_lookup(srv, c, &ctx->q, &ctx->key, &r, &source, &ip, &err);
    pd_server_cache_return(srv, c);
    if (hit < 0) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    if (hit) {
        req->source = source;
        cJSON *doc = pd_predict_render(srv, &ctx->q, ctx->sub, &ctx->key, &r, source,
                                       strcmp(source, "interpolated") == 0 ? &ip : NULL);
        pd_cache_result_free(&r);
        return pd_http_send_json(req, 200, doc);
    }
    if (ctx->q.mode == PD_MODE_CACHED) {
        req->source = "miss";
        return pd_http_problem(req, 404, "Not Cached", NULL,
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
    if (pd_predict_storage_refuses(srv, why, sizeof why)) { /* acknowledge nothing the storage may lose */
        cJSON_free(query_json);
        return pd_predict_send_unstored(req, 0, why);
    }
    pd_cache *wc = pd_server_cache(srv, &err);
    if (!wc) {
        cJSON_free(query_json);
        return pd_http_problem(req, 500, NULL, NULL, err.msg);
    }
    if (wait_s > 0) req->on_resume = predict_resumed; /* set before the pool may suspend the connection */
    pd_pool_submit(srv->pool, wc, &s, 1, wait_s > 0 ? &ctx->waiter : NULL, req->conn, wait_s, &err);
    pd_server_cache_return(srv, wc);
    cJSON_free(query_json);
    req->source = "miss";
    switch (s.outcome) {
    case PD_SUBMIT_QUEUED:
    case PD_SUBMIT_JOINED:
        if (wait_s > 0) return MHD_YES; /* suspended; predict_resumed answers */
        return pd_predict_send_accepted(req, s.job_id, "queued", 0);
    case PD_SUBMIT_FULL:
        req->on_resume = NULL;
        return pd_predict_send_full(req);
    case PD_SUBMIT_STOPPING:
        req->on_resume = NULL;
        snprintf(req->retry_after, sizeof req->retry_after, "5");
        return pd_http_problem(req, 503, NULL, NULL, "the server is shutting down");
    case PD_SUBMIT_UNSTORED:
        req->on_resume = NULL;
        return pd_predict_send_unstored(req, s.disk_full, s.error);
    default:
        req->on_resume = NULL;
        return pd_http_problem(req, 500, NULL, NULL, err.msg);
    }
}

/* ---- POST /v1/predict/batch ---- */

cJSON *pd_predict_item_problem(unsigned status, const char *field, const char *detail)
{
    cJSON *j = cJSON_CreateObject(), *p = cJSON_CreateObject();
    cJSON_AddNumberToObject(j, "status", status);
    cJSON_AddStringToObject(p, "type", "about:blank");
    cJSON_AddNumberToObject(p, "status", status);
    if (field && *field) cJSON_AddStringToObject(p, "field", field);
    cJSON_AddStringToObject(p, "detail", detail);
    pd_json_add(j, "problem", p);
    return j;
}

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
    pd_point_submit *subs = calloc(n, sizeof *subs);
    size_t *sub_index = calloc(n, sizeof *sub_index);
    char **qjson = calloc(n, sizeof *qjson);
    pd_cache *c = items && subs && sub_index && qjson ? pd_server_cache(srv, &err) : NULL;
    if (!c) {
        free(items), free(subs), free(sub_index), free(qjson);
        cJSON_Delete(root);
        return pd_http_problem(req, 500, NULL, NULL, err.msg[0] ? err.msg : "out of memory");
    }
    size_t n_sub = 0, i = 0;
    for (const cJSON *e = arr->child; e; e = e->next, i++) {
        char prefix[32];
        pd_query q;
        const pd_substrate *sub;
        pd_cache_key k;
        snprintf(prefix, sizeof prefix, "queries[%zu].", i);
        if (pd_validate_query(e, prefix, &q, &p)) {
            items[i] = pd_predict_item_problem(p.status, p.field, p.detail);
            continue;
        }
        if (q.has_psd || q.has_process || q.has_spray) {
            items[i] = pd_powder_batch_item(srv, c, e, &q, prefix);
            continue;
        }
        if (resolve(srv, &q, prefix, &sub, &k, &p)) {
            items[i] = pd_predict_item_problem(p.status, p.field, p.detail);
            continue;
        }
        pd_cache_result r;
        pd_interp ip;
        const char *source;
        int hit = pd_predict_lookup(srv, c, &q, &k, &r, &source, &ip, &err);
        if (hit < 0) {
            items[i] = pd_predict_item_problem(500, NULL, err.msg);
        } else if (hit) {
            items[i] =
                pd_predict_render(srv, &q, sub, &k, &r, source, strcmp(source, "interpolated") == 0 ? &ip : NULL);
            cJSON_AddNumberToObject(items[i], "status", 200);
            pd_cache_result_free(&r);
        } else if (q.mode == PD_MODE_CACHED) {
            items[i] = pd_predict_item_problem(404, NULL, "not in the cache and cannot be interpolated");
        } else if (pd_budget_charge_to(srv->job_budget, 1)) {
            items[i] = pd_predict_item_problem(429, NULL,
                                               "this client creates jobs faster than the server allows "
                                               "(--job-rate)");
        } else {
            cJSON *qj = pd_predict_query_json(&q);
            qjson[n_sub] = qj ? cJSON_PrintUnformatted(qj) : NULL;
            cJSON_Delete(qj);
            subs[n_sub].key = k;
            subs[n_sub].query_json = qjson[n_sub];
            sub_index[n_sub++] = i;
        }
    }
    cJSON_Delete(root);
    char why[400] = "";
    if (n_sub && pd_predict_storage_refuses(srv, why, sizeof why)) /* acknowledge nothing the storage may lose */
        for (size_t s = 0; s < n_sub; s++) {
            subs[s].outcome = PD_SUBMIT_UNSTORED;
            snprintf(subs[s].error, sizeof subs[s].error, "%s", why);
        }
    else if (n_sub)
        pd_pool_submit(srv->pool, c, subs, n_sub, NULL, NULL, 0, &err);
    pd_server_cache_return(srv, c);
    for (size_t s = 0; s < n_sub; s++) {
        size_t at = sub_index[s];
        switch (subs[s].outcome) {
        case PD_SUBMIT_QUEUED:
        case PD_SUBMIT_JOINED:
            items[at] = pd_predict_accepted_doc(subs[s].job_id, "queued", 0);
            cJSON_AddNumberToObject(items[at], "status", 202);
            break;
        case PD_SUBMIT_FULL:
            items[at] = pd_predict_item_problem(503, NULL, "the solver queue is full; retry later");
            break;
        case PD_SUBMIT_STOPPING:
            items[at] = pd_predict_item_problem(503, NULL, "the server is shutting down");
            break;
        case PD_SUBMIT_UNSTORED: {
            char detail[400];
            snprintf(detail, sizeof detail, "the job could not be stored, so nothing was queued (%.300s); retry later",
                     subs[s].error);
            items[at] = pd_predict_item_problem(subs[s].disk_full ? 507 : 503, NULL, detail);
            break;
        }
        default:
            items[at] = pd_predict_item_problem(500, NULL, err.msg);
            break;
        }
        cJSON_free(qjson[s]);
    }
    cJSON *doc = cJSON_CreateObject(), *results = cJSON_AddArrayToObject(doc, "results");
    for (i = 0; i < n; i++)
        pd_json_add(results, NULL, items[i] ? items[i] : pd_predict_item_problem(500, NULL, "out of memory"));
    free(items), free(subs), free(sub_index), free(qjson);
    req->source = "batch";
    return pd_http_send_json(req, 200, doc);
}
