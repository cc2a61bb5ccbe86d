/* plan.c — query -> nodes -> keys -> lookup -> misses (plan.h). */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "plan.h"
#include "solve.h"

static pd_status nozzle(const pd_plan *pl, double d_m, pd_nozzle_result *out, pd_error *err)
{
    pd_nozzle_input in;
    pd_query_nozzle_input(&pl->pq, pl->rho_kg_m3, d_m, &in);
    return pl->env.nozzle ? pl->env.nozzle(pl->env.nozzle_ctx, &in, out, err) : pd_nozzle_solve(&in, out, err);
}

static pd_status fail_at(const char **field, const char *name, pd_status rc)
{
    *field = name;
    return rc == PD_ECANCELED ? rc : PD_EINVAL;
}

/* The nodes of a powder: the equal-mass slices of its distribution (docs/coverage.md section 5). */
static pd_status powder_nodes(pd_plan *pl, const char **field, pd_error *err)
{
    const pd_powder_query *pq = &pl->pq;
    pd_status rc = pd_query_psd(pq, &pl->psd, &pl->fit, &pl->paper_rho_kg_m3, err);
    if (rc) return fail_at(field, pq->size == PD_POWDER_ONE_SIZE ? "diameter_um" : "psd", rc);
    pl->n = pq->size == PD_POWDER_ONE_SIZE ? 1 : (size_t)pq->nodes;
    if ((rc = pd_psd_nodes(&pl->psd, pl->n, pl->nodes, err))) return fail_at(field, "psd.nodes", rc);
    pl->d50_m = pd_psd_quantile_m(&pl->psd, 0.5);
    if (pq->size == PD_POWDER_ONE_SIZE) pl->d50_m = pl->nodes[0].diameter_m = 1e-6 * pq->q.diameter_um;
    return PD_OK;
}

pd_status pd_plan_make(const pd_plan_env *env, const pd_powder_query *pq, const pd_substrate *sub, pd_plan *pl,
                       const char **field, pd_error *err)
{
    memset(pl, 0, sizeof *pl);
    pl->kind = pd_query_is_powder(&pq->q) ? PD_PLAN_POWDER : PD_PLAN_POINT;
    pl->env = *env;
    pl->pq = *pq;
    pl->sub = sub;
    pd_query *q = &pl->pq.q;
    if (q->method < 0) q->method = env->default_method;
    pl->rho_kg_m3 = 1e3 * q->density_g_cm3;
    pd_status rc;
    if (pl->kind == PD_PLAN_POINT) { /* one node of weight 1 */
        double d = 1e-6 * q->diameter_um;
        pl->n = 1;
        pl->nodes[0] = (pd_psd_node){d, d, d, 1, 1, 1};
        pl->d50_m = d;
    } else if ((rc = powder_nodes(pl, field, err))) {
        return rc;
    }

    pl->v_d50_m_s = q->velocity_m_s;
    if (q->has_process) { /* docs/coverage.md section 5: one nozzle solve per node, and one at the D50 */
        if ((rc = nozzle(pl, pl->d50_m, &pl->noz_d50, err))) return fail_at(field, "process.pressure_mpa", rc);
        pl->v_d50_m_s = pl->noz_d50.impact_velocity_m_s;
        pl->noz_warn |= pl->noz_d50.warnings;
    }
    for (size_t i = 0; i < pl->n; i++) {
        double d = pl->nodes[i].diameter_m;
        pl->v_m_s[i] = q->velocity_m_s;
        if (q->has_process) {
            pd_nozzle_result nr;
            if ((rc = nozzle(pl, d, &nr, err))) return fail_at(field, "process", rc);
            pl->v_m_s[i] = nr.impact_velocity_m_s;
            pl->noz_warn |= nr.warnings;
        }
        if (pl->v_m_s[i] > PD_VELOCITY_MAX_M_S) {
            pd_fail(err, PD_EINVAL, "the computed impact velocity is above 1500 m/s, beyond the solver");
            return fail_at(field, "process", PD_EINVAL);
        }
        pl->d_key_m[i] = fmin(1e-6 * PD_DIAMETER_MAX_UM, fmax(1e-6 * PD_DIAMETER_MIN_UM, d));
        pl->solvable[i] = pl->v_m_s[i] >= PD_VELOCITY_MIN_M_S;
        pl->source[i] = PD_SOURCE_NONE;
        if (!pl->solvable[i]) continue;
        /* under ALE a failure strain is where the regularised damage starts: a model (key) of its own */
        if (pd_solve_key(sub, (pd_impact_method)q->method, env->mesh, pl->rho_kg_m3, pl->d_key_m[i], pl->v_m_s[i],
                         &pl->key[i], err) ||
            (q->method == PD_METHOD_ALE && q->failure_strain > 0 &&
             pd_solve_key_set_damage(&pl->key[i], q->failure_strain, err)))
            return fail_at(field, "body", PD_EINVAL);
    }
    return PD_OK;
}

static void point_keep(pd_plan *pl, pd_cache_result *r)
{
    pd_cache_result_free(&pl->result);
    pl->result = *r;
    memset(r, 0, sizeof *r);
}

pd_status pd_plan_lookup(pd_plan *pl, pd_cache *c, size_t *missing, pd_error *err)
{
    pd_status first = PD_OK;
    *missing = 0;
    for (size_t i = 0; i < pl->n; i++) {
        if (pl->have[i]) continue;
        if (!pl->solvable[i]) { /* no impact worth solving: nothing deposits */
            pl->have[i] = 1;
            pl->eta[i] = 0;
            continue;
        }
        pd_cache_result r;
        pd_interp ip;
        pd_source source = PD_SOURCE_NONE;
        pd_error e = {{0}};
        int allow = pl->pq.q.mode != PD_MODE_EXACT;
        pd_status rc = pl->env.lookup ? pl->env.lookup(pl->env.lookup_ctx, c, &pl->key[i], allow, &r, &source, &ip, &e)
                                      : pd_lookup_point(c, &pl->key[i], allow, &r, &source, &ip, &e);
        if (rc && !first) {
            first = rc;
            if (err) *err = e;
        }
        if (rc == PD_OK && source != PD_SOURCE_NONE) {
            pl->have[i] = 1;
            pl->eta[i] = r.eta;
            pl->eta_err[i] = source == PD_SOURCE_INTERPOLATED ? ip.error_estimate : 0;
            pl->source[i] = pl->was_missing[i] && source == PD_SOURCE_CACHE ? PD_SOURCE_SOLVER : source;
            if (pl->kind == PD_PLAN_POINT) {
                pl->interp = ip;
                point_keep(pl, &r);
            }
            pd_cache_result_free(&r);
        } else {
            pl->was_missing[i] = 1;
            (*missing)++;
        }
    }
    return first;
}

static int same_point(const pd_cache_key *a, const pd_cache_key *b)
{
    return a->velocity_m_s == b->velocity_m_s && a->diameter_nm == b->diameter_nm &&
           a->density_kg_m3 == b->density_kg_m3;
}

void pd_plan_solved(pd_plan *pl, const pd_cache_key *k, pd_cache_result *r)
{
    for (size_t i = 0; i < pl->n; i++) {
        if (!pl->solvable[i] || pl->have[i] || !same_point(&pl->key[i], k)) continue;
        pl->have[i] = pl->was_missing[i] = 1;
        pl->eta[i] = r->eta;
        pl->eta_err[i] = 0;
        pl->source[i] = PD_SOURCE_SOLVER;
        if (pl->kind == PD_PLAN_POINT) point_keep(pl, r);
    }
    pd_cache_result_free(r);
    memset(r, 0, sizeof *r);
}

size_t pd_plan_keys(const pd_plan *pl, pd_cache_key *keys)
{
    size_t n = 0;
    for (size_t i = 0; i < pl->n; i++) {
        if (!pl->solvable[i]) continue;
        int dup = 0;
        for (size_t j = 0; j < n && !dup; j++)
            dup = same_point(&keys[j], &pl->key[i]);
        if (!dup) keys[n++] = pl->key[i];
    }
    return n;
}

pd_source pd_plan_source(const pd_plan *pl)
{
    int solved = 0, interp = 0;
    for (size_t i = 0; i < pl->n; i++) {
        solved += pl->source[i] == PD_SOURCE_SOLVER;
        interp += pl->source[i] == PD_SOURCE_INTERPOLATED;
    }
    return solved ? PD_SOURCE_SOLVER : interp ? PD_SOURCE_INTERPOLATED : PD_SOURCE_CACHE;
}

const char *pd_plan_solver_version(const pd_plan *pl)
{
    for (size_t i = 0; i < pl->n; i++)
        if (pl->solvable[i]) return pl->key[i].solver_version;
    return pd_solve_model_version((pd_impact_method)pl->pq.q.method);
}

void pd_plan_free(pd_plan *pl)
{
    pd_cache_result_free(&pl->result);
    memset(&pl->result, 0, sizeof pl->result);
}
