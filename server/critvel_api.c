/* critvel_api.c — critical velocity and window of deposition from the cache (critvel_api.h).
 *
 * eta(v) at a velocity is what a point query in mode "cached" answers: an exact hit or the trilinear
 * interpolation of predict.c, or off every precomputed grid the linear interpolant along velocity between
 * the search's own cached samples (between_samples). The search (critvel.h) samples the velocities the paper measured,
 * 200 to 400 m/s, every 50 m/s, then narrows the bracket with Brent's method to the cache's 1 m/s resolution. The
 * interval of the critical velocity spans the critical velocities at the cached density x diameter corners around the
 * query (corner_interval), so it holds what any of its neighbours would give. The window's upper limit is the lowest
 * velocity at which the crater gets deeper than the particle diameter (the particle sinks below the original surface),
 * searched the same way over the cached penetrations. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "answer.h"
#include "critvel_api.h"
#include "critvel_doc.h"
#include "jsonutil.h"
#include "maps.h"
#include "particles.h"
#include "polydep/critvel.h"
#include "pool.h"
#include "powder.h"
#include "predict.h"
#include "render.h"
#include "server.h"
#include "solve.h"
#include "validate.h"

#define SEARCH_LO_M_S 200.0 /* the velocities of the paper's maps and Table 4 */
#define SEARCH_HI_M_S 400.0
#define SEARCH_STEP_M_S 50.0
#define SEARCH_TOL_M_S 1.0 /* the cache key's velocity resolution */

typedef struct lookup {
    pd_server *srv;
    pd_cache *c;
    const pd_substrate *sub;
    int method; /* pd_impact_method (resolved) */
    double density_kg_m3, diameter_m;
    int depth;           /* 0: eta; 1: max penetration / diameter */
    int n, interpolated; /* evaluations, of which interpolated */
    int db_failed;
} lookup;

/* The response at v from the exact cache entry only: 1 and *y, 0 on a miss, -1 on a database failure. */
static int exact_response(lookup *l, double v, double *y, pd_error *err)
{
    pd_cache_key k;
    pd_cache_result r;
    pd_interp ip;
    pd_source source = PD_SOURCE_NONE;
    if (pd_server_key(l->srv, l->sub, l->method, l->density_kg_m3, l->diameter_m, v, &k, err)) return 0;
    if (pd_server_lookup(l->srv, l->c, &k, 0, &r, &source, &ip, err)) return -1;
    if (source == PD_SOURCE_NONE) return 0;
    int has_eta = pd_cache_result_has_eta(&r);
    *y = l->depth ? r.max_penetration_m / l->diameter_m : r.eta;
    pd_cache_result_free(&r);
    return has_eta; /* a run without an eta is no sample to interpolate between */
}

/* Off every precomputed grid: the linear interpolant along velocity between the search's own samples
 * (SEARCH_LO_M_S..SEARCH_HI_M_S every SEARCH_STEP_M_S, what solve_samples queues), when both are cached
 * exactly at the query's density and diameter. 1 and *y, 0 when not both are there, -1 on a database failure. */
static int between_samples(lookup *l, double v, double *y, pd_error *err)
{
    if (v < SEARCH_LO_M_S || v > SEARCH_HI_M_S) return 0;
    double v0 = SEARCH_LO_M_S + SEARCH_STEP_M_S * floor((v - SEARCH_LO_M_S) / SEARCH_STEP_M_S);
    if (v0 >= SEARCH_HI_M_S) v0 = SEARCH_HI_M_S - SEARCH_STEP_M_S;
    double v1 = v0 + SEARCH_STEP_M_S, y0, y1;
    int a = exact_response(l, v0, &y0, err);
    if (a <= 0) return a;
    int b = exact_response(l, v1, &y1, err);
    if (b <= 0) return b;
    *y = y0 + (y1 - y0) * (v - v0) / (v1 - v0);
    return 1;
}

static pd_status cached_response(void *ctx, double v, double *y, pd_error *err)
{
    lookup *l = ctx;
    pd_cache_key k;
    pd_status rc = pd_server_key(l->srv, l->sub, l->method, l->density_kg_m3, l->diameter_m, v, &k, err);
    if (rc) return rc;
    pd_cache_result r;
    pd_interp ip;
    pd_source source = PD_SOURCE_NONE;
    if (pd_server_lookup(l->srv, l->c, &k, 1, &r, &source, &ip, err)) {
        l->db_failed = 1;
        return PD_EIO;
    }
    if (source == PD_SOURCE_NONE) {
        int got = between_samples(l, v, y, err);
        if (got < 0) {
            l->db_failed = 1;
            return PD_EIO;
        }
        if (got) {
            l->n++;
            l->interpolated++;
            return PD_OK;
        }
    }
    if (source == PD_SOURCE_NONE)
        return pd_fail(err, PD_ENOTFOUND,
                       "eta at %ld m/s, %.2f g/cm3, %.1f um is neither cached nor interpolable on the %s mesh; "
                       "precompute the map (POST /v1/maps, velocities 200, 300, 400) or use polydep critical-velocity",
                       k.velocity_m_s, 1e-3 * l->density_kg_m3, 1e6 * l->diameter_m, k.mesh);
    int interp = source == PD_SOURCE_INTERPOLATED;
    if (!pd_cache_result_has_eta(&r)) {
        char end[16];
        snprintf(end, sizeof end, "%s", r.end_reason);
        pd_cache_result_free(&r);
        return pd_fail(err, PD_ENUMERIC,
                       "the run at %ld m/s, %.2f g/cm3, %.1f um ended %s: no eta there, so no critical velocity can be "
                       "searched through it (the point is outside what the model answers on its block)",
                       k.velocity_m_s, 1e-3 * l->density_kg_m3, 1e6 * l->diameter_m, end);
    }
    *y = l->depth ? r.max_penetration_m / l->diameter_m : r.eta;
    l->n++;
    l->interpolated += interp;
    pd_cache_result_free(&r);
    return PD_OK;
}

/* The interpolation part of the critical velocity's interval: the critical velocities at the cached
 * (density, diameter) corners of the cell around the query (each searched along velocity alone), with
 * the query's own bracket. On a grid point the corners are the point and the interval is the bracket. */
static void corner_interval(const lookup *l, const pd_critvel_options *o, const pd_critvel_result *r, double *lo,
                            double *hi, int *corners)
{
    *lo = r->bracket_lo;
    *hi = r->bracket_hi;
    *corners = 0;
    pd_cache_key k;
    pd_cache_result at;
    pd_source source = PD_SOURCE_NONE;
    pd_interp ip;
    pd_error err;
    /* the cell comes from the precomputed grid around the crossing (pd_lookup_point's box), as for a query */
    if (pd_server_key(l->srv, l->sub, l->method, l->density_kg_m3, l->diameter_m, r->x_crit, &k, &err) ||
        pd_lookup_point(l->c, &k, 1, &at, &source, &ip, &err))
        return;
    if (source != PD_SOURCE_NONE) pd_cache_result_free(&at);
    pd_cache_bracket b = ip.box;
    if (source != PD_SOURCE_INTERPOLATED || b.density_lo < 0 || b.density_hi < 0 || b.diameter_lo < 0 ||
        b.diameter_hi < 0)
        return;
    for (int ir = 0; ir < 2; ir++)
        for (int id = 0; id < 2; id++) {
            if ((ir && b.density_hi == b.density_lo) || (id && b.diameter_hi == b.diameter_lo)) continue;
            lookup cl = *l;
            cl.density_kg_m3 = (double)(ir ? b.density_hi : b.density_lo);
            cl.diameter_m = 1e-9 * (double)(id ? b.diameter_hi : b.diameter_lo);
            pd_critvel_result cr;
            if (pd_critvel_find(cached_response, &cl, l->sub->eta_threshold, o, &cr, &err) ||
                cr.outcome != PD_CRITVEL_FOUND)
                continue;
            *lo = fmin(*lo, cr.bracket_lo);
            *hi = fmax(*hi, cr.bracket_hi);
            (*corners)++;
        }
}

/* One diameter: critical velocity (and with upper, the window's upper limit) as JSON, or NULL with *status
 * and err set (404: eta(v) not available; 500: database). */
static cJSON *one(pd_server *srv, pd_cache *c, const pd_substrate *sub, int method, double rho_kg_m3, double d_m,
                  int upper, unsigned *status, pd_error *err)
{
    lookup l = {.srv = srv, .c = c, .sub = sub, .method = method, .density_kg_m3 = rho_kg_m3, .diameter_m = d_m};
    pd_critvel_options o = {
        .x_lo = SEARCH_LO_M_S, .x_hi = SEARCH_HI_M_S, .step = SEARCH_STEP_M_S, .tol = SEARCH_TOL_M_S};
    pd_critvel_result r;
    pd_status rc = pd_critvel_find(cached_response, &l, sub->eta_threshold, &o, &r, err);
    if (rc) {
        *status = l.db_failed ? 500 : rc == PD_ENOTFOUND ? 404 : 422;
        return NULL;
    }
    cJSON *j = cJSON_CreateObject(), *w = cJSON_CreateArray();
    cJSON_AddNumberToObject(j, "diameter_um", 1e6 * d_m);
    cJSON_AddStringToObject(j, "outcome", pd_critvel_outcome_str(r.outcome));
    char msg[200];
    if (r.outcome == PD_CRITVEL_FOUND) {
        cJSON_AddNumberToObject(j, "critical_velocity_m_s", r.x_crit);
        pd_json_add_pair(j, "bracket_m_s", r.bracket_lo, r.bracket_hi);
        double lo, hi;
        int corners;
        corner_interval(&l, &o, &r, &lo, &hi, &corners);
        pd_json_add_pair(j, "interval_m_s", lo, hi);
        cJSON *ip = cJSON_AddObjectToObject(j, "interval_parts");
        cJSON_AddStringToObject(ip, "interpolation",
                                "critical velocities at the cached density x diameter corners around the query");
        cJSON_AddNumberToObject(ip, "corners", corners);
        cJSON_AddStringToObject(ip, "not_computed", "discretisation, material (polydep critical-velocity --interval)");
    } else {
        cJSON_AddNullToObject(j, "critical_velocity_m_s");
        snprintf(
            msg, sizeof msg,
            r.outcome == PD_CRITVEL_BELOW_RANGE
                ? "eta already exceeds the threshold at %.0f m/s: the critical velocity lies below the validated range"
                : "eta stays below the threshold up to %.0f m/s: no crossing in the validated range",
            r.outcome == PD_CRITVEL_BELOW_RANGE ? SEARCH_LO_M_S : SEARCH_HI_M_S);
        pd_json_add(w, NULL, cJSON_CreateString(msg));
    }
    cJSON_AddStringToObject(j, "source", l.interpolated ? "interpolated" : "cache");
    cJSON *ev = cJSON_AddArrayToObject(j, "evaluations");
    for (int i = 0; i < r.n_evals; i++) {
        cJSON *e = cJSON_CreateObject();
        cJSON_AddNumberToObject(e, "velocity_m_s", r.x[i]);
        cJSON_AddNumberToObject(e, "eta", r.y[i]);
        pd_json_add(ev, NULL, e);
    }
    if (upper) {
        lookup u = l;
        u.depth = 1;
        u.n = u.interpolated = 0;
        pd_critvel_options uo = o;
        if (r.outcome == PD_CRITVEL_FOUND) uo.x_lo = fmin(r.bracket_hi, SEARCH_HI_M_S - SEARCH_TOL_M_S);
        pd_critvel_result ur;
        cJSON *k = cJSON_AddObjectToObject(j, "upper_limit");
        cJSON_AddStringToObject(k, "criterion",
                                "crater deeper than the particle diameter (particle below the surface)");
        if (r.outcome == PD_CRITVEL_ABOVE_RANGE) {
            cJSON_AddStringToObject(k, "outcome", "not_searched");
            cJSON_AddNullToObject(k, "velocity_m_s");
        } else if ((rc = pd_critvel_find(cached_response, &u, 1.0, &uo, &ur, err))) {
            cJSON_Delete(j);
            cJSON_Delete(w);
            *status = u.db_failed ? 500 : rc == PD_ENOTFOUND ? 404 : 422;
            return NULL;
        } else {
            cJSON_AddStringToObject(k, "outcome", pd_critvel_outcome_str(ur.outcome));
            if (ur.outcome == PD_CRITVEL_FOUND)
                cJSON_AddNumberToObject(k, "velocity_m_s", ur.x_crit);
            else if (ur.outcome == PD_CRITVEL_BELOW_RANGE)
                cJSON_AddNumberToObject(k, "velocity_m_s", uo.x_lo);
            else
                cJSON_AddNullToObject(k, "velocity_m_s");
        }
    }
    pd_json_add(j, "warnings", w);
    return j;
}

static void model_json(cJSON *j, pd_server *srv, const pd_substrate *sub, int method)
{
    cJSON *m = pd_render_model(sub, pd_solve_model_version((pd_impact_method)method), srv->cfg.mesh);
    cJSON_AddStringToObject(m, "eta_from", "cache and map interpolation");
    pd_json_add(j, "model", m); /* last: a failed add deletes m */
    cJSON_AddNumberToObject(j, "eta_threshold", sub->eta_threshold);
    pd_json_add_pair(j, "searched_m_s", SEARCH_LO_M_S, SEARCH_HI_M_S);
}

/* Mode auto, eta(v) not available: queue the search's samples at the query's own density and each of its nd
 * diameters (SEARCH_LO_M_S..SEARCH_HI_M_S every SEARCH_STEP_M_S) as one interactive group job, like a powder's
 * points (pd_pool_submit_group: shared with every other query and map), and answer 202 + the job; once it is
 * done the same POST answers from the cache (the points between the samples by interpolation along velocity). */
static enum MHD_Result solve_samples(pd_request *req, pd_cache *c, const pd_substrate *sub, int method,
                                     double rho_kg_m3, const double *d_m, size_t nd)
{
    enum { PER = 5, MAXK = PER * PD_POWDER_NODES_MAX }; /* 200, 250, 300, 350, 400 per diameter */
    pd_cache_key keys[MAXK];
    pd_error err = {{0}};
    size_t N = 0;
    for (size_t id = 0; id < nd && N + PER <= MAXK; id++)
        for (int i = 0; i < PER; i++, N++)
            if (pd_server_key(req->srv, sub, method, rho_kg_m3, d_m[id], SEARCH_LO_M_S + i * SEARCH_STEP_M_S, &keys[N],
                              &err)) {
                pd_server_cache_return(req->srv, c);
                return pd_http_problem(req, 422, NULL, "body", err.msg);
            }
    cJSON *spec = cJSON_CreateObject(), *key = cJSON_AddObjectToObject(spec, "key");
    cJSON_AddStringToObject(spec, "kind", "critical-velocity");
    cJSON_AddStringToObject(key, "substrate", keys[0].substrate);
    cJSON_AddStringToObject(key, "material_version", keys[0].material_version);
    cJSON_AddStringToObject(key, "solver_version", keys[0].solver_version);
    cJSON_AddStringToObject(key, "mesh", keys[0].mesh);
    cJSON *pts = cJSON_AddArrayToObject(spec, "points");
    int lost = !pts; /* out of memory: no spec rather than one with points missing */
    for (size_t i = 0; i < N; i++) {
        cJSON *pt = cJSON_CreateArray();
        lost |= pd_json_add(pt, NULL, cJSON_CreateNumber((double)keys[i].velocity_m_s)) |
                pd_json_add(pt, NULL, cJSON_CreateNumber((double)keys[i].density_kg_m3)) |
                pd_json_add(pt, NULL, cJSON_CreateNumber((double)keys[i].diameter_nm));
        lost |= pd_json_add(pts, NULL, pt);
    }
    char *text = lost ? NULL : cJSON_PrintUnformatted(spec);
    cJSON_Delete(spec);
    char job_id[PD_JOB_ID_LEN + 1] = "";
    int full = 0;
    pd_status rc = text ? pd_pool_submit_group(req->srv->pool, c, keys, N, text, job_id, &full, &err)
                        : pd_fail(&err, PD_ENOMEM, "out of memory");
    cJSON_free(text);
    int disk_full = rc ? pd_cache_disk_full(c) : 0;
    pd_server_cache_return(req->srv, c);
    req->source = "miss";
    if (rc) {
        if (full) return pd_answer_full(req);
        if (rc == PD_ECANCELED) {
            snprintf(req->retry_after, sizeof req->retry_after, "5");
            return pd_http_problem(req, 503, NULL, NULL, "the server is shutting down");
        }
        if (rc == PD_EIO) return pd_answer_unstored(req, disk_full, err.msg);
        return pd_http_problem(req, 500, NULL, NULL, err.msg);
    }
    return pd_answer_accepted(req, job_id, "queued", 0.0);
}

/* ---- a powder: the velocities at which given mass fractions deposit ---- */

#define MF_MAX PD_CRITVEL_FRACTIONS_MAX

/* eta at v for a node of the powder: the lookup l at the node's diameter. */
static pd_status cached_size_response(void *ctx, double diameter_m, double v, double *y, pd_error *err)
{
    lookup *l = ctx;
    l->diameter_m = diameter_m;
    return cached_response(l, v, y, err);
}

/* "mass_fractions": [q, ...] (0 < q < 1, at most MF_MAX, increasing) into q; absent: 50 % and 90 %. Removed from
 * root (the point-query validator does not know it). PD_OK, or PD_EINVAL with *p. */
static pd_status take_fractions(cJSON *root, double *q, size_t *nq, pd_problem *p)
{
    cJSON *a = cJSON_DetachItemFromObjectCaseSensitive(root, "mass_fractions");
    pd_status rc = PD_OK;
    *nq = 0;
    if (!a) {
        q[0] = 0.5, q[1] = 0.9, *nq = 2;
    } else if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) < 1 || cJSON_GetArraySize(a) > MF_MAX) {
        rc = pd_validate_fail(p, 422, "", "mass_fractions", "expected an array of 1 to %d fractions in (0, 1)", MF_MAX);
    } else {
        for (const cJSON *x = a->child; x && !rc; x = x->next) {
            char field[48];
            snprintf(field, sizeof field, "mass_fractions[%zu]", *nq);
            rc = pd_validate_number(x, "", field, 0, 1, 1, &q[*nq], p);
            if (!rc && q[*nq] >= 1)
                rc = pd_validate_fail(p, 422, "", field, "a mass fraction below 1 (0.9: 90 %%), got %g", q[*nq]);
            if (!rc) (*nq)++;
        }
    }
    cJSON_Delete(a);
    return rc;
}

/* ---- POST /v1/critical-velocity ---- */

enum MHD_Result pd_critvel_post(pd_request *req)
{
    pd_problem p;
    memset(&p, 0, sizeof p);
    if (!req->body)
        return pd_http_problem(req, 400, NULL, "body", "expected a JSON object: {substrate, particle, diameter_um}");
    cJSON *root = pd_validate_parse(req->body, req->body_len, &p);
    if (!root) return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    static const char *const not_here[] = {"velocity_m_s", "process", "spray", "powder_mass_g_m2", NULL};
    for (int i = 0; cJSON_IsObject(root) && not_here[i]; i++)
        if (cJSON_GetObjectItemCaseSensitive(root, not_here[i])) {
            char detail[200];
            snprintf(detail, sizeof detail,
                     "%s is not an input here: the critical velocity is searched over velocity, for one diameter "
                     "or a psd",
                     not_here[i]);
            cJSON_Delete(root);
            return pd_http_problem(req, 422, NULL, not_here[i], detail);
        }
    double fractions[MF_MAX];
    size_t nq = 0;
    const cJSON *psd_in = cJSON_IsObject(root) ? cJSON_GetObjectItemCaseSensitive(root, "psd") : NULL;
    if (cJSON_IsObject(root) && take_fractions(root, fractions, &nq, &p)) {
        cJSON_Delete(root);
        return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    }
    /* the point-query validator, with a velocity that the search replaces */
    if (cJSON_IsObject(root)) cJSON_AddNumberToObject(root, "velocity_m_s", 300);
    pd_query q;
    pd_powder_query pq;
    int bad = pd_validate_query(root, "", &q, &p);
    if (!bad && q.has_psd) bad = pd_powder_validate(root, "", &q, &pq, &p);
    int nodes_given = psd_in && cJSON_GetObjectItemCaseSensitive(psd_in, "nodes") != NULL;
    cJSON_Delete(root);
    if (!bad && q.failure_strain >= 0)
        return pd_http_problem(
            req, 422, NULL, "failure_strain",
            "failure_strain is not an input here: the search reads the plain methods' rows (erosion deletes "
            "at the substrate's failure strain; ALE with damage is for point and powder queries)");
    if (bad) return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    if (q.mode == PD_MODE_EXACT)
        return pd_http_problem(req, 422, NULL, "mode",
                               "mode exact (solves) is not available here yet: the search reads the cache and map "
                               "interpolation (auto, cached); polydep critical-velocity solves directly");
    const pd_substrate *sub = pd_substrates_find(&req->srv->substrates, q.substrate);
    if (!sub) {
        char detail[160];
        snprintf(detail, sizeof detail, "unknown substrate '%.60s'; GET /v1/materials lists them", q.substrate);
        return pd_http_problem(req, 422, NULL, "substrate", detail);
    }
    if (q.method < 0) q.method = req->srv->cfg.method;
    pd_error err = {{0}};
    pd_cache *c = pd_server_cache(req->srv, &err);
    if (!c) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    unsigned status = 0;
    const double rho = 1e3 * q.density_g_cm3;
    double d_m[PD_POWDER_NODES_MAX] = {1e-6 * q.diameter_um};
    size_t nd = 1;
    pd_psd psd;
    pd_psd_node nodes[PD_POWDER_NODES_MAX];
    pd_critvel_powder_result pr;
    cJSON *j;
    int interpolated = 0;
    if (q.has_psd) {
        nd = nodes_given ? (size_t)pq.nodes : PD_CRITVEL_POWDER_NODES;
        if (pd_query_psd(&pq, &psd, NULL, NULL, &err) || pd_psd_nodes(&psd, nd, nodes, &err)) {
            pd_server_cache_return(req->srv, c);
            return pd_http_problem(req, 422, NULL, "psd", err.msg);
        }
        for (size_t i = 0; i < nd; i++)
            d_m[i] = nodes[i].diameter_m;
        lookup l = {.srv = req->srv, .c = c, .sub = sub, .method = q.method, .density_kg_m3 = rho};
        pd_critvel_options o = {
            .x_lo = SEARCH_LO_M_S, .x_hi = SEARCH_HI_M_S, .step = SEARCH_STEP_M_S, .tol = SEARCH_TOL_M_S};
        pd_status rc =
            pd_critvel_powder(cached_size_response, &l, sub->eta_threshold, &o, nodes, nd, fractions, nq, &pr, &err);
        status = !rc ? 0 : l.db_failed ? 500 : rc == PD_ENOTFOUND ? 404 : 422;
        interpolated = l.interpolated > 0;
        j = rc ? NULL : cJSON_CreateObject();
        if (!rc && !j) status = 500, pd_fail(&err, PD_ENOMEM, "out of memory");
    } else {
        j = one(req->srv, c, sub, q.method, rho, d_m[0], 0, &status, &err);
    }
    if (!j && status == 404 && q.mode == PD_MODE_AUTO) return solve_samples(req, c, sub, q.method, rho, d_m, nd);
    pd_server_cache_return(req->srv, c);
    if (!j)
        return pd_http_problem(req, status, NULL, status == 404 ? (q.has_psd ? "psd" : "diameter_um") : NULL, err.msg);
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddStringToObject(doc, "substrate", sub->id);
    cJSON *part = cJSON_AddObjectToObject(doc, "particle");
    if (q.particle[0]) cJSON_AddStringToObject(part, "material", q.particle);
    cJSON_AddNumberToObject(part, "density_g_cm3", q.density_g_cm3);
    model_json(doc, req->srv, sub, q.method);
    if (q.has_psd && pd_critvel_doc_powder(doc, &psd, nodes, &pr, &err)) {
        cJSON_Delete(doc);
        cJSON_Delete(j);
        return pd_http_problem(req, 500, NULL, NULL, err.msg);
    }
    if (q.has_psd) {
        cJSON_AddStringToObject(doc, "source", interpolated ? "interpolated" : "cache");
        pd_json_add(doc, "warnings", cJSON_CreateArray());
    }
    pd_json_move_members(doc, j);
    req->source = "cache";
    return pd_http_send_json(req, 200, doc);
}

/* ---- GET /v1/window/{substrate} ---- */

#define WIN_MAX 16

typedef struct window {
    size_t n;
    double d_um[WIN_MAX], vcr[WIN_MAX], lo[WIN_MAX], hi[WIN_MAX], up[WIN_MAX]; /* NAN: none */
    int below[WIN_MAX];                                                        /* v_cr below the range */
} window;

static double num_or_nan(const cJSON *o, const char *name)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

static void window_from_json(const cJSON *rows, window *w)
{
    w->n = 0;
    for (const cJSON *r = rows ? rows->child : NULL; r && w->n < WIN_MAX; r = r->next) {
        size_t i = w->n++;
        w->d_um[i] = num_or_nan(r, "diameter_um");
        w->vcr[i] = num_or_nan(r, "critical_velocity_m_s");
        const cJSON *iv = cJSON_GetObjectItemCaseSensitive(r, "interval_m_s");
        w->lo[i] = iv ? cJSON_GetArrayItem(iv, 0)->valuedouble : NAN;
        w->hi[i] = iv ? cJSON_GetArrayItem(iv, 1)->valuedouble : NAN;
        const cJSON *u = cJSON_GetObjectItemCaseSensitive(r, "upper_limit");
        w->up[i] = u ? num_or_nan(u, "velocity_m_s") : NAN;
        const cJSON *oc = cJSON_GetObjectItemCaseSensitive(r, "outcome");
        w->below[i] = cJSON_IsString(oc) && strcmp(oc->valuestring, "below_range") == 0;
    }
}

static void window_csv(FILE *f, const window *w)
{
    fprintf(f, "diameter_um,critical_velocity_m_s,interval_lo_m_s,interval_hi_m_s,upper_limit_m_s\n");
    for (size_t i = 0; i < w->n; i++) {
        fprintf(f, "%.1f", w->d_um[i]);
        const double cell[4] = {w->vcr[i], w->lo[i], w->hi[i], w->up[i]};
        for (int k = 0; k < 4; k++)
            if (isnan(cell[k]))
                fprintf(f, ",");
            else
                fprintf(f, ",%.1f", cell[k]);
        fprintf(f, "\n");
    }
}

/* Velocity (m/s) against diameter (um): the window between v_cr and the upper limit (or the top of the
 * searched range) shaded, v_cr with its interval as bars, the searched range dashed. */
static void window_svg(FILE *f, const window *w, const char *title)
{
    const double X0 = 80, Y0 = 50, W = 480, H = 360, VLO = 150, VHI = 450, DLO = 5, DHI = 55;
#define SX(d) (X0 + ((d)-DLO) / (DHI - DLO) * W)
#define SY(v) (Y0 + H - ((v)-VLO) / (VHI - VLO) * H)
    fprintf(f,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"640\" height=\"480\" viewBox=\"0 0 640 480\" "
            "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n"
            "<text x=\"%g\" y=\"28\" font-size=\"15\">%s</text>\n"
            "<rect x=\"%g\" y=\"%g\" width=\"%g\" height=\"%g\" fill=\"none\" stroke=\"#444\"/>\n",
            X0, title, X0, Y0, W, H);
    /* the window: a polygon over the diameters where v_cr is known */
    fprintf(f, "<path class=\"window\" fill=\"#9fd89f\" fill-opacity=\"0.6\" d=\"");
    int started = 0;
    for (size_t i = 0; i < w->n; i++) {
        double v = w->below[i] ? SEARCH_LO_M_S : w->vcr[i];
        if (isnan(v)) continue;
        fprintf(f, "%c%.1f %.1f", started ? 'L' : 'M', SX(w->d_um[i]), SY(v));
        started = 1;
    }
    for (size_t i = w->n; i-- > 0;) {
        double v = w->below[i] ? SEARCH_LO_M_S : w->vcr[i];
        if (isnan(v)) continue;
        fprintf(f, "L%.1f %.1f", SX(w->d_um[i]), SY(isnan(w->up[i]) ? SEARCH_HI_M_S : w->up[i]));
    }
    fprintf(f, "%s\"/>\n", started ? "Z" : "");
    for (size_t i = 0; i < w->n; i++) {
        if (isnan(w->vcr[i])) continue;
        fprintf(f,
                "<g class=\"vcr\"><title>%.1f um: v_cr %.0f m/s</title><circle cx=\"%.1f\" cy=\"%.1f\" r=\"4\" "
                "fill=\"#1a5fb4\"/>",
                w->d_um[i], w->vcr[i], SX(w->d_um[i]), SY(w->vcr[i]));
        if (!isnan(w->lo[i]))
            fprintf(f, "<path d=\"M%.1f %.1fL%.1f %.1f\" stroke=\"#1a5fb4\"/>", SX(w->d_um[i]), SY(w->lo[i]),
                    SX(w->d_um[i]), SY(w->hi[i]));
        fprintf(f, "</g>\n");
        if (!isnan(w->up[i]))
            fprintf(f,
                    "<g class=\"upper\"><title>%.1f um: upper limit %.0f m/s</title><rect x=\"%.1f\" y=\"%.1f\" "
                    "width=\"8\" height=\"8\" fill=\"#c01c28\"/></g>\n",
                    w->d_um[i], w->up[i], SX(w->d_um[i]) - 4, SY(w->up[i]) - 4);
    }
    for (int k = 0; k < 2; k++)
        fprintf(f, "<path d=\"M%g %.1fL%g %.1f\" stroke=\"#888\" stroke-dasharray=\"5 4\"/>\n", X0,
                SY(k ? SEARCH_HI_M_S : SEARCH_LO_M_S), X0 + W, SY(k ? SEARCH_HI_M_S : SEARCH_LO_M_S));
    for (double v = 150; v <= 450; v += 50)
        fprintf(f, "<text x=\"%g\" y=\"%.1f\" text-anchor=\"end\">%.0f</text>\n", X0 - 6, SY(v) + 4, v);
    for (double d = 10; d <= 50; d += 10)
        fprintf(f, "<text x=\"%.1f\" y=\"%g\" text-anchor=\"middle\">%.0f</text>\n", SX(d), Y0 + H + 16, d);
    fprintf(f,
            "<text x=\"%g\" y=\"%g\" text-anchor=\"middle\">particle diameter (um)</text>\n"
            "<text transform=\"translate(24 %g) rotate(-90)\" text-anchor=\"middle\">impact velocity (m/s)</text>\n"
            "<text x=\"%g\" y=\"470\">green: deposits (v_cr to the upper limit or the searched range); dots: v_cr "
            "with interval; squares: crater deeper than the diameter; dashed: searched range</text>\n</svg>\n",
            X0 + W / 2, Y0 + H + 38, Y0 + H / 2, X0 - 60);
#undef SX
#undef SY
}

enum MHD_Result pd_window_get(pd_request *req)
{
    static const char *const allowed[] = {"material", "density_g_cm3", "method", "format", NULL};
    const char *bad = NULL, *id = req->url + strlen("/v1/window/");
    if (pd_http_args_check(req, allowed, &bad)) {
        char detail[200];
        snprintf(detail, sizeof detail,
                 "unknown or repeated query parameter '%.60s'; allowed: material or "
                 "density_g_cm3, method, format",
                 bad);
        return pd_http_problem(req, 400, NULL, bad, detail);
    }
    const pd_substrate *sub = pd_substrates_find(&req->srv->substrates, id);
    if (!sub) {
        char detail[160];
        snprintf(detail, sizeof detail, "unknown substrate '%.60s'; GET /v1/materials lists them", id);
        return pd_http_problem(req, 404, NULL, "substrate", detail);
    }
    const char *mat = pd_http_arg(req, "material"), *dens = pd_http_arg(req, "density_g_cm3");
    const char *format = pd_http_arg(req, "format");
    if (!format) format = "json";
    if (strcmp(format, "json") && strcmp(format, "csv") && strcmp(format, "svg"))
        return pd_http_problem(req, 400, NULL, "format", "expected json, csv or svg");
    if (!!mat == !!dens)
        return pd_http_problem(req, 422, NULL, "material",
                               "give the particle as material (Cu, Sn, ...) or density_g_cm3");
    double rho_g_cm3 = 0;
    const pd_particle *part = mat ? pd_particle_find(mat) : NULL;
    pd_problem p;
    if (mat && !part) {
        char detail[160];
        snprintf(detail, sizeof detail, "unknown particle material '%.40s'; GET /v1/materials lists the presets", mat);
        return pd_http_problem(req, 422, NULL, "material", detail);
    }
    if (part)
        rho_g_cm3 = part->density_g_cm3;
    else if (pd_validate_number_arg("density_g_cm3", dens, PD_DENSITY_MIN_G_CM3, PD_DENSITY_MAX_G_CM3, &rho_g_cm3, &p))
        return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    int method = req->srv->cfg.method;
    if (pd_validate_method_arg(pd_http_arg(req, "method"), &method, &p))
        return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    pd_map_request grid;
    pd_maps_paper_grid(sub->id, &grid);
    pd_error err = {{0}};
    pd_cache *c = pd_server_cache(req->srv, &err);
    if (!c) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddStringToObject(doc, "substrate", sub->id);
    cJSON *pj = cJSON_AddObjectToObject(doc, "particle");
    if (part) cJSON_AddStringToObject(pj, "material", part->id);
    cJSON_AddNumberToObject(pj, "density_g_cm3", rho_g_cm3);
    model_json(doc, req->srv, sub, method);
    cJSON *rows = cJSON_AddArrayToObject(doc, "window");
    size_t missing = 0;
    for (size_t i = 0; i < grid.n_diameter && i < WIN_MAX; i++) {
        unsigned status = 0;
        cJSON *row = one(req->srv, c, sub, method, 1e3 * rho_g_cm3, 1e-6 * grid.diameter_um[i], 1, &status, &err);
        if (!row && status == 500) {
            pd_server_cache_return(req->srv, c);
            cJSON_Delete(doc);
            return pd_http_problem(req, 500, NULL, NULL, err.msg);
        }
        if (!row) {
            /* not cached around this diameter: the row says so, the others stand */
            missing++;
            row = cJSON_CreateObject();
            cJSON_AddNumberToObject(row, "diameter_um", grid.diameter_um[i]);
            cJSON_AddStringToObject(row, "outcome", "missing");
            cJSON_AddNullToObject(row, "critical_velocity_m_s");
            cJSON *w = cJSON_AddArrayToObject(row, "warnings");
            pd_json_add(w, NULL, cJSON_CreateString(err.msg));
        }
        pd_json_add(rows, NULL, row);
    }
    pd_server_cache_return(req->srv, c);
    cJSON_AddNumberToObject(doc, "missing", (double)missing);
    req->source = missing ? "cache-partial" : "cache";
    if (!strcmp(format, "json")) return pd_http_send_json(req, 200, doc);
    window w;
    window_from_json(rows, &w);
    char title[160];
    snprintf(title, sizeof title, "window of deposition: %s%s%.2f g/cm3 on %s", part ? part->id : "", part ? ", " : "",
             rho_g_cm3, sub->id);
    cJSON_Delete(doc);
    char *body = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&body, &len);
    if (!f) return pd_http_problem(req, 500, NULL, NULL, "out of memory");
    if (!strcmp(format, "csv"))
        window_csv(f, &w);
    else
        window_svg(f, &w, title);
    if (fclose(f) != 0 || !body) {
        free(body);
        return pd_http_problem(req, 500, NULL, NULL, "out of memory");
    }
    enum MHD_Result a =
        pd_http_send(req, 200, strcmp(format, "csv") ? "image/svg+xml" : "text/csv; charset=utf-8", body, len);
    free(body);
    return a;
}
