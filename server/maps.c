/* maps.c — eta maps (maps.h). A map's grid is the one its newest map job asked for (the jobs table), or
 * the paper's 9 x 9 grid when no job covered that velocity; each cell is looked up in the cache and
 * cells not (yet) computed are marked missing: null in JSON, "missing" in CSV, grey and crossed in SVG; cells
 * whose run ended without an eta (perforated, unfinished) are invalid: null in JSON and listed in invalid_cells,
 * "invalid" in CSV, grey and crossed with their end in SVG.
 * Rendered bodies are memoised on the server (memo.h) under the data generation read before the cells, so
 * a repeat GET costs one connection borrow and a PRAGMA data_version; any commit makes the next GET render. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "answer.h"
#include "auth.h"
#include "maps.h"
#include "logfmt.h"
#include "polydep/impact.h"
#include "polydep/version.h"
#include "server.h"
#include "warnings.h"
#include "jsonutil.h"

#define MAX_AXIS PD_MAP_AXIS_MAX

void pd_maps_paper_grid(const char *substrate, pd_map_request *m)
{
    memset(m, 0, sizeof *m);
    snprintf(m->substrate, sizeof m->substrate, "%s", substrate);
    /* seed paper Fig. 5: density 2.95-10.95 g/cm3, diameter 10-50 um, at 200, 300 and 400 m/s */
    for (int i = 0; i < 9; i++) {
        m->density_g_cm3[i] = PD_PAPER_MAP_DENSITY_LO_G_CM3 + i;
        m->diameter_um[i] = PD_PAPER_MAP_DIAMETER_LO_UM + 5 * i;
    }
    m->n_density = m->n_diameter = 9;
    m->velocity_m_s[0] = 200, m->velocity_m_s[1] = 300, m->velocity_m_s[2] = 400;
    m->n_velocity = 3;
    m->method = -1; /* the daemon's */
}

/* Round an axis to the cache's integer units, dropping values that round together. */
static size_t canonical_axis(const double *x, size_t n, double to_units, long step, long *out)
{
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        long v = (long)llround(x[i] * to_units / (double)step) * step;
        int dup = 0;
        for (size_t j = 0; j < m; j++)
            dup |= out[j] == v;
        if (!dup) out[m++] = v;
    }
    return m;
}

/* One cell's impact velocity for process settings: the nozzle model at (density, diameter) through the
 * server's nozzle memo (powder.c). PD_EINVAL when the model fails or the velocity is beyond the solver. */
static pd_status cell_velocity(pd_server *srv, const pd_powder_query *proc, long rho_kg_m3, long d_nm, double *v_m_s,
                               unsigned *warnings, pd_error *err)
{
    pd_nozzle_result nr;
    if (pd_powder_nozzle(srv, proc, (double)rho_kg_m3, 1e-9 * (double)d_nm, &nr, err))
        return pd_fail(err, PD_EINVAL, "%s", err->msg);
    *v_m_s = nr.impact_velocity_m_s;
    *warnings |= nr.warnings;
    if (*v_m_s > PD_VELOCITY_MAX_M_S)
        return pd_fail(err, PD_EINVAL,
                       "the computed impact velocity at %.2f g/cm3, %.1f um is %.0f m/s, above the "
                       "solver's %.0f m/s",
                       1e-3 * (double)rho_kg_m3, 1e-3 * (double)d_nm, *v_m_s, PD_VELOCITY_MAX_M_S);
    return PD_OK;
}

static cJSON *long_json(const long *x, size_t n)
{
    cJSON *a = cJSON_CreateArray();
    for (size_t i = 0; a && i < n; i++)
        pd_json_add(a, NULL, cJSON_CreateNumber((double)x[i]));
    return a;
}

/* The mesh level after mesh (coarse -> standard -> fine), NULL after fine. */
static const char *next_mesh(const char *mesh)
{
    pd_mesh_level level;
    if (pd_mesh_level_parse(mesh, &level) || level == PD_MESH_FINE) return NULL;
    return pd_mesh_level_str((pd_mesh_level)(level + 1));
}

/* Queue the grid of map job `of` again at the next finer mesh level (issue 16, 3a; docs/service.md), at
 * priority 2: below every other job, so its solves wait until no query and no map's own point is queued.
 * Nothing after fine, nothing with --no-finer-precompute. A failure leaves the map job as it is (logged). */
static void queue_finer(pd_server *srv, pd_cache *c, const pd_cache_key *keys, size_t n, const char *spec,
                        const char *of, char finer_id[PD_JOB_ID_LEN + 1])
{
    finer_id[0] = '\0';
    const char *finer = n ? next_mesh(keys[0].mesh) : NULL;
    if (srv->cfg.no_finer_precompute || !finer) return;
    pd_cache_key *fk = malloc(n * sizeof *fk);
    cJSON *j = cJSON_Parse(spec);
    cJSON *key = cJSON_GetObjectItemCaseSensitive(j, "key");
    char *text = NULL;
    pd_error err = {{0}};
    pd_status rc = PD_ENOMEM;
    if (fk && key && cJSON_ReplaceItemInObjectCaseSensitive(key, "mesh", cJSON_CreateString(finer)) &&
        cJSON_AddStringToObject(j, "finer_of", of) && (text = cJSON_PrintUnformatted(j))) {
        for (size_t i = 0; i < n; i++) {
            fk[i] = keys[i];
            snprintf(fk[i].mesh, sizeof fk[i].mesh, "%s", finer);
        }
        rc = pd_pool_submit_finer_map(srv->pool, c, fk, n, text, finer_id, &err);
        if (rc == PD_OK)
            fprintf(stderr, "level=info msg=finer_queued job=%s of=%s mesh=%s points=%zu priority=finer\n", finer_id,
                    of, finer, n);
        else
            finer_id[0] = '\0';
    } else {
        snprintf(err.msg, sizeof err.msg, "out of memory");
    }
    if (rc) fprintf(stderr, "level=warn msg=finer_queue of=%s error=%s\n", of, PD_LOGQ(err.msg));
    cJSON_free(text);
    cJSON_Delete(j);
    free(fk);
}

/* A process map job: one point per cell at the cell's own velocity; the spec keeps the process tag (so a
 * GET with the same settings finds the grid) and the points (pd_job_spec_keys). */
static pd_status submit_process(pd_server *srv, pd_cache *c, const pd_substrate *sub, int method,
                                const pd_powder_query *proc, const long *r, size_t nr, const long *d, size_t nd,
                                char job_id[PD_JOB_ID_LEN + 1], char finer_id[PD_JOB_ID_LEN + 1], size_t *total,
                                pd_error *err)
{
    pd_cache_key like;
    pd_status rc = pd_server_key(srv, sub, method, 1e3, 1e-6, 1, &like, err);
    if (rc) return rc;
    char tag[256];
    pd_query_process_tag(proc, tag, sizeof tag);
    pd_cache_key *keys = malloc(nr * nd * sizeof *keys);
    cJSON *spec = cJSON_CreateObject(), *key = cJSON_AddObjectToObject(spec, "key");
    cJSON *pts = cJSON_AddArrayToObject(spec, "points");
    if (!keys || !key || !pts) {
        free(keys);
        cJSON_Delete(spec);
        return pd_fail(err, PD_ENOMEM, "out of memory queueing a map");
    }
    cJSON_AddStringToObject(key, "substrate", like.substrate);
    cJSON_AddStringToObject(key, "material_version", like.material_version);
    cJSON_AddStringToObject(key, "solver_version", like.solver_version);
    cJSON_AddStringToObject(key, "mesh", like.mesh);
    cJSON_AddStringToObject(spec, "process", tag);
    pd_json_add(spec, "densities_kg_m3", long_json(r, nr));
    pd_json_add(spec, "diameters_nm", long_json(d, nd));
    size_t k = 0;
    unsigned warnings = 0;
    for (size_t i = 0; rc == PD_OK && i < nr; i++)
        for (size_t j = 0; rc == PD_OK && j < nd; j++) {
            double v = 0;
            if ((rc = cell_velocity(srv, proc, r[i], d[j], &v, &warnings, err))) break;
            if (v < PD_VELOCITY_MIN_M_S) continue; /* no impact worth solving: eta 0 (docs/service.md) */
            if ((rc = pd_server_key(srv, sub, method, (double)r[i], 1e-9 * (double)d[j], v, &keys[k], err))) break;
            long pt[3] = {keys[k].velocity_m_s, r[i], d[j]};
            pd_json_add(pts, NULL, long_json(pt, 3));
            k++;
        }
    if (rc == PD_OK && k == 0)
        rc = pd_fail(err, PD_EINVAL, "with these settings no cell reaches %.0f m/s: there is nothing to compute",
                     PD_VELOCITY_MIN_M_S);
    char *text = rc == PD_OK ? cJSON_PrintUnformatted(spec) : NULL;
    cJSON_Delete(spec);
    if (rc == PD_OK && !text) rc = pd_fail(err, PD_ENOMEM, "out of memory queueing a map");
    if (rc == PD_OK) rc = pd_pool_submit_map(srv->pool, c, keys, k, text, job_id, err);
    if (rc == PD_OK) queue_finer(srv, c, keys, k, text, job_id, finer_id);
    *total = k;
    free(keys);
    cJSON_free(text);
    return rc;
}

pd_status pd_maps_submit(pd_server *srv, pd_cache *c, const pd_map_request *m, const pd_powder_query *proc,
                         char job_id[PD_JOB_ID_LEN + 1], char finer_id[PD_JOB_ID_LEN + 1], size_t *total, pd_error *err)
{
    finer_id[0] = '\0';
    const pd_substrate *sub = pd_substrates_find(&srv->substrates, m->substrate);
    if (!sub) return pd_fail(err, PD_ENOTFOUND, "unknown substrate '%s'", m->substrate);
    long v[MAX_AXIS], r[MAX_AXIS], d[MAX_AXIS];
    size_t nr = canonical_axis(m->density_g_cm3, m->n_density, 1e3, PD_CACHE_DENSITY_STEP_KG_M3, r);
    size_t nd = canonical_axis(m->diameter_um, m->n_diameter, 1e3, PD_CACHE_DIAMETER_STEP_NM, d);
    int method = m->method;
    if (proc) return submit_process(srv, c, sub, method, proc, r, nr, d, nd, job_id, finer_id, total, err);
    size_t nv = canonical_axis(m->velocity_m_s, m->n_velocity, 1, PD_CACHE_VELOCITY_STEP_M_S, v);
    pd_cache_key like;
    pd_status rc = pd_server_key(srv, sub, method, 1e3, 1e-6, 1, &like, err);
    if (rc) return rc;
    *total = nv * nr * nd;
    pd_cache_key *keys = malloc(*total * sizeof *keys);
    char *spec = pd_job_map_spec(&like, v, nv, r, nr, d, nd);
    if (!keys || !spec) {
        free(keys);
        cJSON_free(spec);
        return pd_fail(err, PD_ENOMEM, "out of memory queueing a map");
    }
    size_t k = 0;
    for (size_t i = 0; i < nv; i++)
        for (size_t j = 0; j < nr; j++)
            for (size_t l = 0; l < nd; l++) {
                keys[k] = like;
                keys[k].velocity_m_s = v[i];
                keys[k].density_kg_m3 = r[j];
                keys[k].diameter_nm = d[l];
                k++;
            }
    rc = pd_pool_submit_map(srv->pool, c, keys, k, spec, job_id, err);
    if (rc == PD_OK) queue_finer(srv, c, keys, k, spec, job_id, finer_id);
    free(keys);
    cJSON_free(spec);
    return rc;
}

pd_status pd_maps_first_start(pd_server *srv, pd_cache *c, pd_error *err)
{
    if (srv->cfg.no_precompute || !pd_substrates_find(&srv->substrates, "pa6")) return PD_OK;
    pd_map_request m;
    char id[PD_JOB_ID_LEN + 1], finer[PD_JOB_ID_LEN + 1];
    size_t total = 0;
    pd_maps_paper_grid("pa6", &m);
    pd_status rc = pd_maps_submit(srv, c, &m, NULL, id, finer, &total, err);
    if (rc) return rc;
    fprintf(stderr, "level=info msg=precompute_queued job=%s substrate=pa6 points=%zu priority=background\n", id,
            total);
    return PD_OK;
}

enum MHD_Result pd_maps_post(pd_request *req)
{
    enum MHD_Result answer;
    pd_problem p;
    pd_error err = {{0}};
    pd_map_request m;
    if (!pd_auth_require(req, &answer)) return answer;
    if (!pd_http_is_json(req)) return pd_http_problem(req, 415, NULL, "Content-Type", "send application/json");
    cJSON *root = pd_validate_parse(req->body, req->body_len, &p);
    if (!root) return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    int bad = pd_validate_map_request(root, &m, &p);
    pd_powder_query proc;
    if (!bad && m.has_process)
        bad = pd_powder_process_validate(cJSON_GetObjectItemCaseSensitive(root, "process"), "", &proc, &p);
    cJSON_Delete(root);
    if (bad) return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    if (!pd_substrates_find(&req->srv->substrates, m.substrate)) {
        char detail[128];
        snprintf(detail, sizeof detail, "unknown substrate '%s'; GET /v1/materials lists them", m.substrate);
        return pd_http_problem(req, 422, NULL, "substrate", detail);
    }
    char why[400];
    if (pd_server_storage_refuses(req->srv, why, sizeof why)) return pd_answer_unstored(req, 0, why);
    pd_cache *c = pd_server_cache(req->srv, &err);
    if (!c) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    char id[PD_JOB_ID_LEN + 1], finer[PD_JOB_ID_LEN + 1];
    size_t total = 0;
    pd_status rc = pd_maps_submit(req->srv, c, &m, m.has_process ? &proc : NULL, id, finer, &total, &err);
    int disk_full = rc == PD_EIO && pd_cache_disk_full(c);
    pd_server_cache_return(req->srv, c);
    if (rc == PD_EIO) return pd_answer_unstored(req, disk_full, err.msg);
    if (rc == PD_EINVAL) return pd_http_problem(req, 422, NULL, "process", err.msg);
    if (rc == PD_ECANCELED) {
        snprintf(req->retry_after, sizeof req->retry_after, "5");
        return pd_http_problem(req, 503, NULL, NULL, err.msg);
    }
    if (rc) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    fprintf(stderr, "level=info msg=map_job job=%s substrate=%s points=%zu\n", id, m.substrate, total);
    snprintf(req->location, sizeof req->location, "/v1/jobs/%s", id);
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "job_id", id);
    cJSON_AddStringToObject(j, "kind", "map");
    cJSON_AddNumberToObject(j, "total", (double)total);
    cJSON_AddStringToObject(j, "location", req->location);
    if (finer[0]) {
        char loc[96];
        snprintf(loc, sizeof loc, "/v1/jobs/%s", finer);
        cJSON *f = cJSON_AddObjectToObject(j, "finer_job");
        cJSON_AddStringToObject(f, "job_id", finer);
        cJSON_AddStringToObject(f, "mesh", next_mesh(req->srv->cfg.mesh));
        cJSON_AddStringToObject(f, "location", loc);
    }
    return pd_http_send_json(req, 202, j);
}

/* ---- reading a map ---- */

typedef struct grid {
    const pd_substrate *sub;
    int method; /* pd_impact_method: the query's, else the daemon's */
    pd_cache_key like;
    long velocity_m_s;
    /* process maps: the settings, their tag, each cell's velocity from the nozzle model, its warnings */
    int has_process;
    pd_powder_query proc;
    char tag[256];
    double v[MAX_AXIS][MAX_AXIS]; /* [density][diameter], m/s */
    unsigned noz_warn;
    size_t interpolated;
    size_t nr, nd;
    long r[MAX_AXIS], d[MAX_AXIS];       /* kg/m3, nm */
    double eta[MAX_AXIS][MAX_AXIS];      /* [density][diameter]; NAN = missing, or invalid when end[][] is set */
    const char *end[MAX_AXIS][MAX_AXIS]; /* a cached run without an eta: "perforated", "unfinished"; else NULL */
    size_t missing, invalid;
} grid;

static pd_status grid_axes(pd_cache *c, grid *g, pd_error *err)
{
    char *spec = NULL;
    pd_status rc = pd_job_latest_map_spec(c, &g->like, g->velocity_m_s, g->has_process ? g->tag : NULL, &spec, err);
    if (rc) return rc;
    cJSON *s = spec ? cJSON_Parse(spec) : NULL;
    free(spec);
    const cJSON *rs = cJSON_GetObjectItemCaseSensitive(s, "densities_kg_m3");
    const cJSON *ds = cJSON_GetObjectItemCaseSensitive(s, "diameters_nm");
    g->nr = g->nd = 0;
    if (cJSON_IsArray(rs) && cJSON_IsArray(ds)) {
        for (const cJSON *v = rs->child; v && g->nr < MAX_AXIS; v = v->next)
            g->r[g->nr++] = (long)v->valuedouble;
        for (const cJSON *v = ds->child; v && g->nd < MAX_AXIS; v = v->next)
            g->d[g->nd++] = (long)v->valuedouble;
    }
    cJSON_Delete(s);
    if (!g->nr || !g->nd) {
        pd_map_request paper;
        pd_maps_paper_grid(g->sub->id, &paper);
        g->nr = canonical_axis(paper.density_g_cm3, paper.n_density, 1e3, PD_CACHE_DENSITY_STEP_KG_M3, g->r);
        g->nd = canonical_axis(paper.diameter_um, paper.n_diameter, 1e3, PD_CACHE_DIAMETER_STEP_NM, g->d);
    }
    /* ascending, for the plot */
    for (size_t i = 1; i < g->nr; i++)
        for (size_t j = i; j > 0 && g->r[j - 1] > g->r[j]; j--) {
            long t = g->r[j];
            g->r[j] = g->r[j - 1];
            g->r[j - 1] = t;
        }
    for (size_t i = 1; i < g->nd; i++)
        for (size_t j = i; j > 0 && g->d[j - 1] > g->d[j]; j--) {
            long t = g->d[j];
            g->d[j] = g->d[j - 1];
            g->d[j - 1] = t;
        }
    return PD_OK;
}

/* Cell (i, j) from a found result: its eta, or (a run without one) its end, counted invalid. */
static void grid_cell(grid *g, size_t i, size_t j, const pd_cache_result *r)
{
    g->eta[i][j] = r->eta;
    g->end[i][j] = NULL;
    if (pd_cache_result_has_eta(r)) return;
    g->end[i][j] = strcmp(r->end_reason, "perforated") == 0 ? "perforated" : "unfinished";
    g->invalid++;
}

/* A process map's cells: each at its own velocity (the nozzle model), looked up like a point query in
 * mode auto (exact hit, else the point API's interpolation); below PD_VELOCITY_MIN_M_S eta is 0, as in a
 * powder query. PD_EINVAL when the nozzle model fails (err says why). */
static pd_status grid_fill_process(pd_server *srv, pd_cache *c, grid *g, pd_error *err)
{
    pd_status rc = PD_OK;
    for (size_t i = 0; rc == PD_OK && i < g->nr; i++)
        for (size_t j = 0; rc == PD_OK && j < g->nd; j++) {
            if ((rc = cell_velocity(srv, &g->proc, g->r[i], g->d[j], &g->v[i][j], &g->noz_warn, err))) break;
            if (g->v[i][j] < PD_VELOCITY_MIN_M_S) {
                g->eta[i][j] = 0;
                continue;
            }
            pd_cache_key k;
            if ((rc = pd_server_key(srv, g->sub, g->method, (double)g->r[i], 1e-9 * (double)g->d[j], g->v[i][j], &k,
                                    err)))
                break;
            pd_cache_result r;
            pd_interp ip;
            pd_source source;
            if (pd_server_lookup(srv, c, &k, 1 /* mode auto */, &r, &source, &ip, err))
                return pd_fail(err, PD_EIO, "%s", err->msg);
            if (source != PD_SOURCE_NONE) {
                grid_cell(g, i, j, &r);
                g->interpolated += source == PD_SOURCE_INTERPOLATED;
                pd_cache_result_free(&r);
            } else {
                g->eta[i][j] = NAN;
                g->missing++;
            }
        }
    return rc;
}

/* A velocity map's cells: exact hits, else interpolated between the velocity planes (and cells) of a
 * precomputed grid, as a point query in mode cached would be (a map at 273 m/s from the 200/300/400 m/s map). */
static pd_status grid_fill(pd_server *srv, pd_cache *c, grid *g, pd_error *err)
{
    pd_status rc = grid_axes(c, g, err);
    g->missing = g->invalid = 0;
    g->interpolated = 0;
    if (rc == PD_OK && g->has_process) return grid_fill_process(srv, c, g, err);
    for (size_t i = 0; rc == PD_OK && i < g->nr; i++)
        for (size_t j = 0; rc == PD_OK && j < g->nd; j++) {
            pd_cache_key k = g->like;
            k.velocity_m_s = g->velocity_m_s;
            k.density_kg_m3 = g->r[i];
            k.diameter_nm = g->d[j];
            pd_cache_result r;
            pd_interp ip;
            pd_source source = PD_SOURCE_NONE;
            rc = pd_server_lookup(srv, c, &k, 1, &r, &source, &ip, err);
            int found = rc == PD_OK && source != PD_SOURCE_NONE;
            g->interpolated += source == PD_SOURCE_INTERPOLATED;
            g->eta[i][j] = NAN;
            if (found) {
                grid_cell(g, i, j, &r);
                pd_cache_result_free(&r);
            } else {
                g->missing++;
            }
        }
    return rc;
}

static cJSON *grid_json(const grid *g)
{
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "substrate", g->sub->id);
    cJSON_AddStringToObject(j, "material_set_version", g->like.material_version);
    cJSON_AddStringToObject(j, "solver_version", g->like.solver_version);
    cJSON_AddStringToObject(j, "method", pd_impact_method_str((pd_impact_method)g->method));
    cJSON_AddStringToObject(j, "mesh", g->like.mesh);
    if (!g->has_process) cJSON_AddNumberToObject(j, "velocity_m_s", (double)g->velocity_m_s);
    cJSON_AddNumberToObject(j, "eta_threshold", g->sub->eta_threshold);
    cJSON *rs = cJSON_AddArrayToObject(j, "densities_g_cm3"), *ds = cJSON_AddArrayToObject(j, "diameters_um");
    for (size_t i = 0; i < g->nr; i++)
        pd_json_add(rs, NULL, cJSON_CreateNumber(1e-3 * (double)g->r[i]));
    for (size_t i = 0; i < g->nd; i++)
        pd_json_add(ds, NULL, cJSON_CreateNumber(1e-3 * (double)g->d[i]));
    cJSON *eta = cJSON_AddArrayToObject(j, "eta"); /* eta[diameter][density] */
    for (size_t jd = 0; jd < g->nd; jd++) {
        cJSON *row = cJSON_CreateArray();
        for (size_t ir = 0; ir < g->nr; ir++)
            pd_json_add(row, NULL, isnan(g->eta[ir][jd]) ? cJSON_CreateNull() : cJSON_CreateNumber(g->eta[ir][jd]));
        pd_json_add(eta, NULL, row);
    }
    cJSON_AddStringToObject(
        j, "layout", "eta[i_diameter][i_density]; null = not computed yet, or invalid (listed in invalid_cells)");
    cJSON_AddNumberToObject(j, "points", (double)(g->nr * g->nd));
    cJSON_AddNumberToObject(j, "missing", (double)g->missing);
    /* runs without an eta (perforated, unfinished): computed, and never interpolated through (lookup.h) */
    cJSON_AddNumberToObject(j, "invalid", (double)g->invalid);
    cJSON *inv = cJSON_AddArrayToObject(j, "invalid_cells");
    for (size_t jd = 0; inv && jd < g->nd; jd++)
        for (size_t ir = 0; ir < g->nr; ir++) {
            if (!g->end[ir][jd]) continue;
            cJSON *cell = cJSON_CreateObject();
            cJSON_AddNumberToObject(cell, "density_g_cm3", 1e-3 * (double)g->r[ir]);
            cJSON_AddNumberToObject(cell, "diameter_um", 1e-3 * (double)g->d[jd]);
            cJSON_AddStringToObject(cell, "end", g->end[ir][jd]);
            pd_json_add(inv, NULL, cell);
        }
    cJSON_AddNumberToObject(j, "interpolated", (double)g->interpolated);
    if (g->has_process) {
        cJSON *vs = cJSON_AddArrayToObject(j, "velocity_m_s"); /* velocity_m_s[diameter][density] */
        for (size_t jd = 0; jd < g->nd; jd++) {
            cJSON *row = cJSON_CreateArray();
            for (size_t ir = 0; ir < g->nr; ir++)
                pd_json_add(row, NULL, cJSON_CreateNumber(g->v[ir][jd]));
            pd_json_add(vs, NULL, row);
        }
        cJSON_AddStringToObject(j, "velocity_layout",
                                "velocity_m_s[i_diameter][i_density]: impact velocity from the nozzle model; eta is "
                                "taken at it rounded to the cache's velocity step (0 below the solver's range)");
        cJSON *pr = cJSON_AddObjectToObject(j, "process");
        if (pr) pd_query_process_json(pr, &g->proc);
    }
    cJSON *w = cJSON_AddArrayToObject(j, "warnings");
    if (w && g->sub->trust_warning[0]) pd_json_add(w, NULL, cJSON_CreateString(g->sub->trust_warning));
    if (g->has_process) {
        for (int b = 0; w && b < PD_NOZ_WARN_COUNT; b++)
            if (g->noz_warn & (1u << b)) {
                char text[256];
                snprintf(text, sizeof text, "nozzle: %s", pd_nozzle_warning_str(1u << b));
                pd_json_add(w, NULL, cJSON_CreateString(text));
            }
    }
    return j;
}

/* A growing text buffer. */
typedef struct sbuf {
    char *s;
    size_t len, cap;
    int oom;
} sbuf;

static void sb_put(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void sb_put(sbuf *b, const char *fmt, ...)
{
    while (!b->oom) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(b->s ? b->s + b->len : NULL, b->s ? b->cap - b->len : 0, fmt, ap);
        va_end(ap);
        if (n < 0)
            b->oom = 1;
        else if (b->s && (size_t)n < b->cap - b->len) {
            b->len += (size_t)n;
            return;
        } else {
            size_t cap = 2 * b->cap + (size_t)n + 256;
            char *g = realloc(b->s, cap);
            if (!g)
                b->oom = 1;
            else
                b->s = g, b->cap = cap;
        }
    }
}

static void grid_csv(const grid *g, sbuf *b)
{
    sb_put(b, "density_g_cm3,diameter_um,velocity_m_s,eta,verdict\n");
    for (size_t i = 0; i < g->nr; i++)
        for (size_t j = 0; j < g->nd; j++) {
            double e = g->eta[i][j];
            char v[32];
            if (g->has_process)
                snprintf(v, sizeof v, "%.3f", g->v[i][j]);
            else
                snprintf(v, sizeof v, "%ld", g->velocity_m_s);
            if (isnan(e))
                sb_put(b, "%.2f,%.1f,%s,,%s\n", 1e-3 * (double)g->r[i], 1e-3 * (double)g->d[j], v,
                       g->end[i][j] ? "invalid" : "missing");
            else
                sb_put(b, "%.2f,%.1f,%s,%.6f,%s\n", 1e-3 * (double)g->r[i], 1e-3 * (double)g->d[j], v, e,
                       e > g->sub->eta_threshold ? "deposit" : "rebound");
        }
}

/* A perceptual blue-green-yellow scale (viridis stops) for eta in [0, 1]. */
static void color(double t, int rgb[3])
{
    static const int stops[5][3] = {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
    t = fmin(1, fmax(0, t)) * 4;
    int i = (int)fmin(3, floor(t));
    double f = t - i;
    for (int c = 0; c < 3; c++)
        rgb[c] = (int)lround(stops[i][c] + f * (stops[i + 1][c] - stops[i][c]));
}

#define SVG_W 640
#define SVG_H 540
#define PX0 80 /* plot left */
#define PY0 50 /* plot top */
#define PW 440 /* plot width */
#define PH 400 /* plot height */

static void grid_svg(const grid *g, sbuf *b)
{
    double cw = (double)PW / (double)g->nr, ch = (double)PH / (double)g->nd;
    char at[200];
    if (g->has_process)
        snprintf(at, sizeof at, "with %s at %g MPa, %g C, %s, %g mm stand-off", g->proc.gas, g->proc.pressure_mpa,
                 g->proc.temperature_c, g->proc.nozzle, g->proc.standoff_mm);
    else
        snprintf(at, sizeof at, "at %ld m/s", g->velocity_m_s);
    sb_put(b,
           "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" viewBox=\"0 0 %d %d\" "
           "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n"
           "<text x=\"%d\" y=\"28\" font-size=\"15\">eta on %s %s (solver %s, %s mesh)</text>\n",
           SVG_W, SVG_H, SVG_W, SVG_H, PX0, g->sub->id, at, g->like.solver_version, g->like.mesh);
    for (size_t i = 0; i < g->nr; i++)
        for (size_t j = 0; j < g->nd; j++) {
            double x = PX0 + cw * (double)i, y = PY0 + PH - ch * (double)(j + 1), e = g->eta[i][j];
            if (isnan(e)) {
                sb_put(b,
                       "<g><title>%.2f g/cm3, %.1f um: %s</title><rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" "
                       "height=\"%.1f\" fill=\"#dddddd\" stroke=\"white\"/><path d=\"M%.1f %.1fL%.1f %.1fM%.1f %.1f"
                       "L%.1f %.1f\" stroke=\"#999999\"/></g>\n",
                       1e-3 * (double)g->r[i], 1e-3 * (double)g->d[j], g->end[i][j] ? g->end[i][j] : "missing", x, y,
                       cw, ch, x + 4, y + 4, x + cw - 4, y + ch - 4, x + cw - 4, y + 4, x + 4, y + ch - 4);
            } else {
                int c[3];
                color(e, c);
                sb_put(b,
                       "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"rgb(%d,%d,%d)\" "
                       "stroke=\"white\"><title>%.2f g/cm3, %.1f um: eta %.3f</title></rect>\n",
                       x, y, cw, ch, c[0], c[1], c[2], 1e-3 * (double)g->r[i], 1e-3 * (double)g->d[j], e);
            }
        }
    /* The threshold contour by marching squares between cell centres (only where all four are known). */
    double th = g->sub->eta_threshold;
    sb_put(b, "<path fill=\"none\" stroke=\"white\" stroke-width=\"2.5\" stroke-dasharray=\"6 3\" d=\"");
    for (size_t i = 0; i + 1 < g->nr; i++)
        for (size_t j = 0; j + 1 < g->nd; j++) {
            double v[4] = {g->eta[i][j], g->eta[i + 1][j], g->eta[i + 1][j + 1], g->eta[i][j + 1]};
            double cx[4] = {0, 1, 1, 0}, cy[4] = {0, 0, 1, 1};
            if (isnan(v[0]) || isnan(v[1]) || isnan(v[2]) || isnan(v[3])) continue;
            double px[4], py[4];
            int n = 0;
            for (int e = 0; e < 4; e++) {
                int a = e, bb = (e + 1) % 4;
                if ((v[a] > th) == (v[bb] > th)) continue;
                double t = (th - v[a]) / (v[bb] - v[a]);
                px[n] = PX0 + cw * ((double)i + 0.5 + cx[a] + t * (cx[bb] - cx[a]));
                py[n] = PY0 + PH - ch * ((double)j + 0.5 + cy[a] + t * (cy[bb] - cy[a]));
                n++;
            }
            for (int s = 0; s + 1 < n; s += 2)
                sb_put(b, "M%.1f %.1fL%.1f %.1f", px[s], py[s], px[s + 1], py[s + 1]);
        }
    sb_put(b, "\"/>\n");
    for (size_t i = 0; i < g->nr; i++)
        sb_put(b, "<text x=\"%.1f\" y=\"%d\" text-anchor=\"middle\">%.2f</text>\n", PX0 + cw * ((double)i + 0.5),
               PY0 + PH + 16, 1e-3 * (double)g->r[i]);
    for (size_t j = 0; j < g->nd; j++)
        sb_put(b, "<text x=\"%d\" y=\"%.1f\" text-anchor=\"end\">%.1f</text>\n", PX0 - 6,
               PY0 + PH - ch * ((double)j + 0.5) + 4, 1e-3 * (double)g->d[j]);
    sb_put(b,
           "<text x=\"%d\" y=\"%d\" text-anchor=\"middle\">particle density (g/cm3)</text>\n"
           "<text transform=\"translate(24 %d) rotate(-90)\" text-anchor=\"middle\">particle diameter (um)</text>\n",
           PX0 + PW / 2, PY0 + PH + 40, PY0 + PH / 2);
    for (int s = 0; s < 20; s++) {
        int c[3];
        color((s + 0.5) / 20.0, c);
        sb_put(b, "<rect x=\"%d\" y=\"%.1f\" width=\"18\" height=\"%.1f\" fill=\"rgb(%d,%d,%d)\"/>\n", PX0 + PW + 30,
               PY0 + PH - (s + 1) * PH / 20.0, PH / 20.0 + 0.5, c[0], c[1], c[2]);
    }
    for (int s = 0; s <= 4; s++)
        sb_put(b, "<text x=\"%d\" y=\"%.1f\">%.2f</text>\n", PX0 + PW + 54, PY0 + PH - s * PH / 4.0 + 4, s / 4.0);
    sb_put(b,
           "<line x1=\"%d\" x2=\"%d\" y1=\"%.1f\" y2=\"%.1f\" stroke=\"white\" stroke-width=\"2.5\" "
           "stroke-dasharray=\"6 3\"/><text x=\"%d\" y=\"%d\">dashed: eta = %.2f; grey: missing</text>\n</svg>\n",
           PX0 + PW + 28, PX0 + PW + 50, PY0 + PH - th * PH, PY0 + PH - th * PH, PX0, SVG_H - 12, th);
}

/* Send a rendered map. A complete map may be cached by a proxy for a minute (deploy/nginx.conf); a partial
 * one grows. */
static enum MHD_Result map_send(pd_request *req, int partial, const char *ctype, const char *body, size_t len)
{
    req->source = partial ? "cache-partial" : "cache";
    if (!partial) req->cache_control = "public, max-age=60";
    return pd_http_send(req, 200, ctype, body, len);
}

static const char *const process_args[] = {"gas", "pressure_mpa", "temperature_c", "nozzle", "standoff_mm", NULL};

/* The process query parameters as a "process" object, validated like POST's; *any = 1 when any is given.
 * PD_OK, or PD_EINVAL with *p naming the parameter (without the "process." prefix). */
static pd_status process_from_args(pd_request *req, pd_powder_query *pq, int *any, pd_problem *p)
{
    *any = 0;
    cJSON *o = cJSON_CreateObject();
    if (!o) return pd_validate_fail(p, 500, "", "", "out of memory");
    for (int i = 0; process_args[i]; i++) {
        const char *text = pd_http_arg(req, process_args[i]);
        if (!text) continue;
        *any = 1;
        double x = 0;
        if (strcmp(process_args[i], "gas") == 0 || strcmp(process_args[i], "nozzle") == 0) {
            pd_json_add(o, process_args[i], cJSON_CreateString(text));
        } else if (pd_validate_number_arg(process_args[i], text, -HUGE_VAL, HUGE_VAL, &x, p)) {
            cJSON_Delete(o);
            return PD_EINVAL;
        } else {
            pd_json_add(o, process_args[i], cJSON_CreateNumber(x));
        }
    }
    pd_status rc = *any ? pd_powder_process_validate(o, "", pq, p) : PD_OK;
    cJSON_Delete(o);
    if (rc) {
        size_t pre = strlen("process.");
        if (strncmp(p->field, "process.", pre) == 0) memmove(p->field, p->field + pre, strlen(p->field + pre) + 1);
    }
    return rc;
}

enum MHD_Result pd_maps_get(pd_request *req)
{
    static const char *const allowed[] = {"velocity_m_s", "format", "gas", "pressure_mpa", "temperature_c", "nozzle",
                                          "standoff_mm",  "method", NULL};
    const char *bad = NULL;
    pd_problem p;
    pd_error err = {{0}};
    const char *id = req->url + strlen("/v1/maps/");
    if (pd_http_args_check(req, allowed, &bad)) {
        char detail[320];
        snprintf(detail, sizeof detail,
                 "unknown or repeated query parameter '%.60s'; allowed: velocity_m_s or the process parameters gas, "
                 "pressure_mpa, temperature_c, nozzle, standoff_mm; method; format",
                 bad);
        return pd_http_problem(req, 400, NULL, bad, detail);
    }
    grid *g = calloc(1, sizeof *g);
    if (!g) return pd_http_problem(req, 500, NULL, NULL, "out of memory");
    enum MHD_Result answer;
    double v = 0;
    const char *format = pd_http_arg(req, "format");
    if (!format) format = "json";
    if (!(g->sub = pd_substrates_find(&req->srv->substrates, id))) {
        char detail[160];
        snprintf(detail, sizeof detail, "unknown substrate '%.60s'; GET /v1/materials lists them", id);
        answer = pd_http_problem(req, 404, NULL, "substrate", detail);
        goto out;
    }
    int proc = 0;
    if (process_from_args(req, &g->proc, &proc, &p)) {
        answer = pd_http_problem(req, p.status, NULL, p.field, p.detail);
        goto out;
    }
    g->has_process = proc;
    if (proc && pd_http_arg(req, "velocity_m_s")) {
        answer = pd_http_problem(req, 422, NULL, "velocity_m_s",
                                 "give either velocity_m_s or the process parameters (gas, pressure_mpa, "
                                 "temperature_c, nozzle, standoff_mm), not both");
        goto out;
    }
    if (proc)
        v = 1; /* the key's velocity is per cell; like carries the substrate, versions and mesh */
    else if (pd_validate_number_arg("velocity_m_s", pd_http_arg(req, "velocity_m_s"), PD_VELOCITY_MIN_M_S,
                                    PD_VELOCITY_MAX_M_S, &v, &p)) {
        answer = pd_http_problem(req, p.status, NULL, p.field, p.detail);
        goto out;
    }
    if (strcmp(format, "json") && strcmp(format, "csv") && strcmp(format, "svg")) {
        answer = pd_http_problem(req, 400, NULL, "format", "expected json, csv or svg");
        goto out;
    }
    g->method = req->srv->cfg.method;
    if (pd_validate_method_arg(pd_http_arg(req, "method"), &g->method, &p)) {
        answer = pd_http_problem(req, p.status, NULL, p.field, p.detail);
        goto out;
    }
    if (pd_server_key(req->srv, g->sub, g->method, 1e3, 1e-6, v, &g->like, &err)) {
        answer = pd_http_problem(req, 422, NULL, "velocity_m_s", err.msg);
        goto out;
    }
    g->velocity_m_s = g->like.velocity_m_s;
    const char *ctype = strcmp(format, "json") == 0  ? "application/json"
                        : strcmp(format, "csv") == 0 ? "text/csv; charset=utf-8"
                                                     : "image/svg+xml";
    /* The memo key: what the bytes depend on besides the data (substrate, versions, mesh and velocity in the
     * cache key; the format). The grid (newest map job) and the cells are data: the generation covers them. */
    char mkey[PD_CACHE_KEY_MAX + sizeof g->tag + 16];
    if (proc) pd_query_process_tag(&g->proc, g->tag, sizeof g->tag);
    int mkey_len = pd_cache_key_str(&g->like, mkey, PD_CACHE_KEY_MAX);
    mkey_len += snprintf(mkey + mkey_len, sizeof mkey - (size_t)mkey_len, "|%s|%s", proc ? g->tag : "-", format);
    pd_cache *c = pd_server_cache(req->srv, &err);
    if (!c) {
        answer = pd_http_problem(req, 500, NULL, NULL, err.msg);
        goto out;
    }
    /* The generation is read before the cells: a body rendered from older cells carries an older stamp. */
    uint64_t gen = 0;
    int memo_ok = pd_server_data_generation(req->srv, c, &gen, &err) == PD_OK;
    char *hit = NULL;
    size_t hit_len = 0;
    if (memo_ok && pd_memo_get(req->srv->map_memo, mkey, (size_t)mkey_len, gen, (void **)&hit, &hit_len)) {
        pd_server_cache_return(req->srv, c);
        answer = map_send(req, hit[0] == '1', ctype, hit + 1, hit_len - 1);
        free(hit);
        goto out;
    }
    pd_status rc = grid_fill(req->srv, c, g, &err);
    pd_server_cache_return(req->srv, c);
    if (rc == PD_EINVAL) {
        answer = pd_http_problem(req, 422, NULL, "process", err.msg);
        goto out;
    }
    if (rc) {
        answer = pd_http_problem(req, 500, NULL, NULL, err.msg);
        goto out;
    }
    sbuf b = {0};
    sb_put(&b, "%c", g->missing ? '1' : '0'); /* the memo's value: the partial flag, then the body */
    if (strcmp(format, "json") == 0) {
        cJSON *j = grid_json(g);
        char *text = j ? cJSON_PrintUnformatted(j) : NULL;
        cJSON_Delete(j);
        if (text)
            sb_put(&b, "%s", text);
        else
            b.oom = 1;
        cJSON_free(text);
    } else if (strcmp(format, "csv") == 0) {
        grid_csv(g, &b);
    } else {
        grid_svg(g, &b);
    }
    if (b.oom || !b.s) {
        answer = pd_http_problem(req, 500, NULL, NULL, "out of memory");
    } else {
        if (memo_ok) pd_memo_put(req->srv->map_memo, mkey, (size_t)mkey_len, gen, b.s, b.len);
        answer = map_send(req, g->missing > 0, ctype, b.s + 1, b.len - 1);
    }
    free(b.s);
out:
    free(g);
    return answer;
}
