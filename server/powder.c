/* powder.c — predictions for powders and spray settings (powder.h).
 *
 * A query is planned into points, exactly the calls of docs/coverage.md section 5:
 *   psd        -> log-normal fit (pd_psd_from_*) -> n equal-mass nodes (pd_psd_nodes);
 *   process    -> pd_nozzle_solve per node (and once at the D50) -> impact velocity per node
 *                 (memoised on the server by the solver's whole input: srv->nozzle_memo);
 *   each node  -> a cache key (rho, d_i, v_i), looked up / interpolated per mode (lookup.h);
 *   eta_i      -> P_i = pd_coverage_probability -> pd_psd_integrate (fractions) and pd_coverage_predict.
 * All points there: 200 at once. Otherwise the missing keys go to the pool as one interactive job
 * (pd_pool_submit_group: single-flight with every other query and map); the request waits up to wait_s
 * on those flights one after the other, then answers 200, or 202 with the job, whose GET renders this
 * same answer from the cache once it is done. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "clock.h"
#include "polydep/coverage.h"
#include "polydep/nozzle.h"
#include "polydep/psd.h"
#include "polydep/version.h"
#include "answer.h"
#include "powder.h"
#include "server.h"
#include "solve.h"
#include "warnings.h"
#include "jsonutil.h"

/* What the API accepts (outside: 422); the solver's velocity range is validate.h's. */
#define PRESSURE_MAX_MPA 10.0
#define TEMPERATURE_MIN_C (-50.0)
#define TEMPERATURE_MAX_C 1000.0
#define STANDOFF_MAX_MM 500.0
#define GSD_MAX 4.0
#define FEED_MAX_G_MIN 1000.0
#define TRAVERSE_MIN_MM_S 0.01 /* a tenth of the paper's 0.1 mm/s; slower would be a stationary gun */
#define TRAVERSE_MAX_MM_S 10000.0
#define SPOT_MIN_MM 0.1 /* a jet narrower than the particles' scatter is not a spray */
#define SPOT_MAX_MM 1000.0
#define SPRAY_DOSE_MAX_G_M2 1e7
#define PASSES_MAX 10000
#define PRESSURE_STEP_MPA 1e-3
#define TEMPERATURE_STEP_C 0.1
#define STANDOFF_STEP_MM 0.1

/* x to the nearest multiple of step */
static double quantise(double x, double step)
{
    return step * round(x / step);
}

/* ---- validation ---- */

static pd_status integer_in(const cJSON *v, const char *pre, const char *field, int lo, int hi, int *out, pd_problem *p)
{
    double x;
    if (pd_validate_number(v, pre, field, lo, hi, 0, &x, p)) return PD_EINVAL;
    if (x != floor(x)) return pd_validate_fail(p, 422, pre, field, "expected an integer, got %g", x);
    *out = (int)x;
    return PD_OK;
}

pd_status pd_powder_psd(const pd_powder_query *pq, pd_psd *psd, pd_psd_fit_info *fit, double *paper_rho_kg_m3,
                        pd_error *err)
{
    switch (pq->size) {
    case PD_POWDER_ONE_SIZE:
        return pd_psd_from_median_gsd(1e-6 * pq->q.diameter_um, 1.0, psd, err);
    case PD_POWDER_GSD:
        return pd_psd_from_median_gsd(1e-6 * pq->d50_um, pq->gsd, psd, err);
    case PD_POWDER_QUANTILES:
        return pd_psd_from_d10_d50_d90(1e-6 * pq->d10_um, 1e-6 * pq->d50_um, 1e-6 * pq->d90_um, psd, fit, err);
    case PD_POWDER_PAPER:
        return pd_psd_paper_powder(pq->powder, psd, paper_rho_kg_m3, fit, err);
    }
    return pd_fail(err, PD_EINVAL, "unknown powder size form %d", (int)pq->size);
}

static const cJSON *member(const cJSON *o, const char *name)
{
    return cJSON_GetObjectItemCaseSensitive(o, name);
}

static pd_status validate_psd(const cJSON *v, const char *prefix, pd_powder_query *pq, pd_problem *p)
{
    static const char *const known[] = {"d10_um", "d50_um", "d90_um", "gsd", "powder", "nodes", NULL};
    char pre[96];
    snprintf(pre, sizeof pre, "%spsd.", prefix);
    if (!cJSON_IsObject(v))
        return pd_validate_fail(p, 422, prefix, "psd", "expected an object, got %s", pd_validate_type_name(v));
    if (pd_validate_members(v, pre, known, p)) return PD_EINVAL;
    const cJSON *d10 = member(v, "d10_um"), *d50 = member(v, "d50_um"), *d90 = member(v, "d90_um");
    const cJSON *gsd = member(v, "gsd"), *powder = member(v, "powder"), *nodes = member(v, "nodes");
    pq->nodes = PD_POWDER_NODES_DEFAULT;
    if (nodes && integer_in(nodes, pre, "nodes", 1, PD_POWDER_NODES_MAX, &pq->nodes, p)) return PD_EINVAL;
    if (powder) {
        if (d10 || d50 || d90 || gsd)
            return pd_validate_fail(p, 422, pre, "powder", "give a Table 1 powder or its sizes, not both");
        if (pd_validate_id(powder, pre, "powder", pq->powder, sizeof pq->powder, p)) return PD_EINVAL;
        pd_error err;
        if (pd_psd_paper_powder(pq->powder, NULL, NULL, NULL, &err))
            return pd_validate_fail(p, 422, pre, "powder",
                                    "unknown powder '%s'; the paper's Table 1 has \"Sn\" and \"Cu\"", pq->powder);
        pq->size = PD_POWDER_PAPER;
        return PD_OK;
    }
    if (!d50) return pd_validate_fail(p, 422, pre, "d50_um", "required: the mass median diameter in micrometres");
    if (pd_validate_number(d50, pre, "d50_um", PD_DIAMETER_MIN_UM, PD_DIAMETER_MAX_UM, 0, &pq->d50_um, p))
        return PD_EINVAL;
    if (gsd) {
        if (d10 || d90) return pd_validate_fail(p, 422, pre, "gsd", "give d10_um and d90_um, or gsd, not both");
        if (pd_validate_number(gsd, pre, "gsd", 1.0, GSD_MAX, 0, &pq->gsd, p)) return PD_EINVAL;
        pq->size = PD_POWDER_GSD;
        return PD_OK;
    }
    if (!d10) return pd_validate_fail(p, 422, pre, "d10_um", "required with d50_um and d90_um (or give gsd)");
    if (!d90) return pd_validate_fail(p, 422, pre, "d90_um", "required with d10_um and d50_um (or give gsd)");
    if (pd_validate_number(d10, pre, "d10_um", PD_DIAMETER_MIN_UM, PD_DIAMETER_MAX_UM, 0, &pq->d10_um, p) ||
        pd_validate_number(d90, pre, "d90_um", PD_DIAMETER_MIN_UM, PD_DIAMETER_MAX_UM, 0, &pq->d90_um, p))
        return PD_EINVAL;
    if (!(pq->d10_um < pq->d50_um))
        return pd_validate_fail(p, 422, pre, "d50_um", "must be above d10_um (%g), got %g", pq->d10_um, pq->d50_um);
    if (!(pq->d50_um < pq->d90_um))
        return pd_validate_fail(p, 422, pre, "d90_um", "must be above d50_um (%g), got %g", pq->d50_um, pq->d90_um);
    pq->size = PD_POWDER_QUANTILES;
    return PD_OK;
}

static pd_status validate_process(const cJSON *v, const char *prefix, pd_powder_query *pq, pd_problem *p)
{
    static const char *const known[] = {"gas", "pressure_mpa", "temperature_c", "nozzle", "standoff_mm", NULL};
    char pre[96];
    snprintf(pre, sizeof pre, "%sprocess.", prefix);
    if (!cJSON_IsObject(v))
        return pd_validate_fail(p, 422, prefix, "process", "expected an object, got %s", pd_validate_type_name(v));
    if (pd_validate_members(v, pre, known, p)) return PD_EINVAL;
    pd_nozzle_input def;
    pd_nozzle_input_default(&def);
    snprintf(pq->gas, sizeof pq->gas, "%s", pd_nozzle_gas_name(def.gas));
    snprintf(pq->nozzle, sizeof pq->nozzle, "%s", def.geometry.name);
    pq->pressure_mpa = 1e-6 * def.p0_pa;
    pq->temperature_c = def.t0_k - 273.15;
    pq->standoff_mm = 1e3 * def.standoff_m;
    const cJSON *m;
    pd_error err;
    if ((m = member(v, "gas"))) {
        pd_gas g;
        if (pd_validate_id(m, pre, "gas", pq->gas, sizeof pq->gas, p)) return PD_EINVAL;
        if (pd_nozzle_gas_from_name(pq->gas, &g, &err))
            return pd_validate_fail(p, 422, pre, "gas", "unknown gas '%s'; known: air, nitrogen, helium", pq->gas);
    }
    if ((m = member(v, "nozzle"))) {
        pd_nozzle_geometry g;
        if (pd_validate_id(m, pre, "nozzle", pq->nozzle, sizeof pq->nozzle, p)) return PD_EINVAL;
        if (pd_nozzle_preset(pq->nozzle, &g, &err))
            return pd_validate_fail(p, 422, pre, "nozzle",
                                    "unknown nozzle '%s'; presets: generic-low-pressure, generic-high-pressure",
                                    pq->nozzle);
    }
    if ((m = member(v, "pressure_mpa")) &&
        pd_validate_number(m, pre, "pressure_mpa", 0, PRESSURE_MAX_MPA, 1, &pq->pressure_mpa, p))
        return PD_EINVAL;
    if ((m = member(v, "temperature_c")) &&
        pd_validate_number(m, pre, "temperature_c", TEMPERATURE_MIN_C, TEMPERATURE_MAX_C, 0, &pq->temperature_c, p))
        return PD_EINVAL;
    if ((m = member(v, "standoff_mm")) &&
        pd_validate_number(m, pre, "standoff_mm", 0, STANDOFF_MAX_MM, 0, &pq->standoff_mm, p))
        return PD_EINVAL;
    /* Settings are taken at 1 kPa, 0.1 C and 0.1 mm (finer than any gauge on a spray cell): settings closer
     * than that share one nozzle solve through the memo (issue 15: D3), and the answer echoes what was used. */
    pq->pressure_mpa = fmax(PRESSURE_STEP_MPA, quantise(pq->pressure_mpa, PRESSURE_STEP_MPA));
    pq->temperature_c = quantise(pq->temperature_c, TEMPERATURE_STEP_C);
    pq->standoff_mm = quantise(pq->standoff_mm, STANDOFF_STEP_MM);
    return PD_OK;
}

static pd_status validate_spray(const cJSON *v, const char *prefix, pd_powder_query *pq, pd_problem *p)
{
    static const char *const known[] = {"feed_g_min", "traverse_mm_s", "spot_width_mm", "passes", NULL};
    char pre[96];
    snprintf(pre, sizeof pre, "%sspray.", prefix);
    if (!cJSON_IsObject(v))
        return pd_validate_fail(p, 422, prefix, "spray", "expected an object, got %s", pd_validate_type_name(v));
    if (pd_validate_members(v, pre, known, p)) return PD_EINVAL;
    const cJSON *m;
    if ((m = member(v, "feed_g_min")) &&
        pd_validate_number(m, pre, "feed_g_min", 0, FEED_MAX_G_MIN, 1, &pq->feed_g_min, p))
        return PD_EINVAL;
    if ((m = member(v, "traverse_mm_s")) &&
        pd_validate_number(m, pre, "traverse_mm_s", TRAVERSE_MIN_MM_S, TRAVERSE_MAX_MM_S, 0, &pq->traverse_mm_s, p))
        return PD_EINVAL;
    if ((m = member(v, "spot_width_mm")) &&
        pd_validate_number(m, pre, "spot_width_mm", SPOT_MIN_MM, SPOT_MAX_MM, 0, &pq->spot_width_mm, p))
        return PD_EINVAL;
    if ((m = member(v, "passes")) && integer_in(m, pre, "passes", 1, PASSES_MAX, &pq->passes, p)) return PD_EINVAL;
    /* the dose these settings give (docs/coverage.md: passes x feed / (traverse x spot width)), bounded at
     * 10 t/m2 (a metre of copper; coverage saturates at grams per m2): the paper's own settings give 33 kg/m2 */
    double g_m2 = (double)pq->passes * (pq->feed_g_min / 60.0) / (1e-3 * pq->traverse_mm_s * 1e-3 * pq->spot_width_mm);
    if (!(g_m2 <= SPRAY_DOSE_MAX_G_M2))
        return pd_validate_fail(p, 422, prefix, "spray",
                                "these settings put %.3g g/m2 of powder on the track, above the %g g/m2 accepted; "
                                "fewer passes, less feed, a faster traverse or a wider spot",
                                g_m2, SPRAY_DOSE_MAX_G_M2);
    return PD_OK;
}

pd_status pd_powder_validate(const cJSON *obj, const char *prefix, const pd_query *q, pd_powder_query *pq,
                             pd_problem *p)
{
    memset(pq, 0, sizeof *pq);
    pq->q = *q;
    pq->size = PD_POWDER_ONE_SIZE;
    pq->nodes = 1;
    pd_spray sp;
    pd_spray_default(&sp);
    pq->feed_g_min = 60e3 * sp.feed_rate_kg_s;
    pq->traverse_mm_s = 1e3 * sp.traverse_m_s;
    pq->spot_width_mm = 1e3 * sp.spot_width_m;
    pq->passes = sp.passes;
    if (!prefix) prefix = "";
    if (q->has_psd && validate_psd(member(obj, "psd"), prefix, pq, p)) return PD_EINVAL;
    if (q->has_process && validate_process(member(obj, "process"), prefix, pq, p)) return PD_EINVAL;
    if (q->has_spray && validate_spray(member(obj, "spray"), prefix, pq, p)) return PD_EINVAL;
    return PD_OK;
}

/* ---- the plan: nodes, velocities, keys ---- */

typedef struct plan {
    pd_powder_query pq;
    const pd_substrate *sub;
    double rho_kg_m3;
    pd_psd psd;
    pd_psd_fit_info fit;
    double paper_rho_kg_m3; /* the Table 1 powder's density, 0 otherwise */
    size_t n;
    pd_psd_node nodes[PD_POWDER_NODES_MAX];
    double v_m_s[PD_POWDER_NODES_MAX];   /* impact velocity at each node */
    double d_key_m[PD_POWDER_NODES_MAX]; /* the diameter its eta is taken at (clamped to the solver's range) */
    int solvable[PD_POWDER_NODES_MAX];   /* 0: impact below the solver's velocity range: eta taken as 0 */
    pd_cache_key key[PD_POWDER_NODES_MAX];
    double d50_m, v_d50_m_s;
    pd_nozzle_result noz_d50;
    unsigned noz_warn;
    /* lookup state */
    int have[PD_POWDER_NODES_MAX];
    int was_missing[PD_POWDER_NODES_MAX];
    double eta[PD_POWDER_NODES_MAX], eta_err[PD_POWDER_NODES_MAX];
    pd_source source[PD_POWDER_NODES_MAX];
} plan;

/* 422 (429 when the client's budget refused) naming field; PD_EINVAL like the validators. */
static pd_status plan_fail(pd_problem *p, const char *prefix, const char *field, const char *msg)
{
    return pd_validate_fail(p, pd_budget_refused(NULL) ? 429 : 422, prefix, field, "%s", msg);
}

static void process_input(const pd_powder_query *pq, double rho_kg_m3, double d_m, pd_nozzle_input *in)
{
    pd_error err;
    pd_nozzle_input_default(in);
    pd_nozzle_gas_from_name(pq->gas, &in->gas, &err);
    pd_nozzle_preset(pq->nozzle, &in->geometry, &err);
    in->p0_pa = 1e6 * pq->pressure_mpa;
    in->t0_k = pq->temperature_c + 273.15;
    in->standoff_m = 1e-3 * pq->standoff_mm;
    in->particle_density_kg_m3 = rho_kg_m3;
    in->particle_diameter_m = d_m;
}

static void nozzle_input(const plan *pl, double d_m, pd_nozzle_input *in)
{
    process_input(&pl->pq, pl->rho_kg_m3, d_m, in);
}

/* pd_nozzle_solve through the server's memo: the solver is pure, so its whole input is the key. The key is
 * built field by field into a zeroed struct (no padding or bytes past a name's NUL differ between equal
 * inputs); a failed solve is not memoised. */
typedef struct nozzle_memo_key {
    int gas;
    char nozzle[32];
    double p0_pa, t0_k, ambient_pa, throat_d_m, exit_d_m, divergent_len_m, p0_min_pa, p0_max_pa, t0_max_k;
    double standoff_m, particle_density_kg_m3, particle_diameter_m, injection_velocity_m_s;
} nozzle_memo_key;

static pd_status nozzle_solve(pd_server *srv, const pd_nozzle_input *in, pd_nozzle_result *out, pd_error *err)
{
    nozzle_memo_key k;
    memset(&k, 0, sizeof k);
    k.gas = (int)in->gas;
    snprintf(k.nozzle, sizeof k.nozzle, "%s", in->geometry.name);
    k.p0_pa = in->p0_pa, k.t0_k = in->t0_k, k.ambient_pa = in->ambient_pa;
    k.throat_d_m = in->geometry.throat_d_m, k.exit_d_m = in->geometry.exit_d_m;
    k.divergent_len_m = in->geometry.divergent_len_m;
    k.p0_min_pa = in->geometry.p0_min_pa, k.p0_max_pa = in->geometry.p0_max_pa, k.t0_max_k = in->geometry.t0_max_k;
    k.standoff_m = in->standoff_m, k.particle_density_kg_m3 = in->particle_density_kg_m3;
    k.particle_diameter_m = in->particle_diameter_m, k.injection_velocity_m_s = in->injection_velocity_m_s;
    if (pd_memo_get_into(srv->nozzle_memo, &k, sizeof k, 0, out, sizeof *out)) return PD_OK;
    if (pd_budget_charge(PD_BUDGET_NOZZLE_SOLVE))
        return pd_fail(err, PD_ECANCELED,
                       "this client's budget for new spray-setting computations is spent; retry "
                       "after Retry-After seconds, or reuse settings already computed");
    pd_status rc = pd_nozzle_solve(in, out, err);
    if (rc == PD_OK) pd_memo_put(srv->nozzle_memo, &k, sizeof k, 0, out, sizeof *out);
    return rc;
}

pd_status pd_powder_nozzle(pd_server *srv, const pd_powder_query *pq, double rho_kg_m3, double d_m,
                           pd_nozzle_result *out, pd_error *err)
{
    pd_nozzle_input in;
    process_input(pq, rho_kg_m3, d_m, &in);
    return nozzle_solve(srv, &in, out, err);
}

pd_status pd_powder_process_validate(const cJSON *v, const char *prefix, pd_powder_query *pq, pd_problem *p)
{
    return validate_process(v, prefix ? prefix : "", pq, p);
}

int pd_powder_process_tag(const pd_powder_query *pq, char *buf, size_t n)
{
    return snprintf(buf, n, "gas=%s;pressure_mpa=%.17g;temperature_c=%.17g;nozzle=%s;standoff_mm=%.17g", pq->gas,
                    pq->pressure_mpa, pq->temperature_c, pq->nozzle, pq->standoff_mm);
}

void pd_powder_process_settings_json(cJSON *pr, const pd_powder_query *pq)
{
    cJSON_AddStringToObject(pr, "gas", pq->gas);
    cJSON_AddNumberToObject(pr, "pressure_mpa", pq->pressure_mpa);
    cJSON_AddStringToObject(pr, "pressure_basis", "absolute stagnation pressure at the nozzle inlet");
    cJSON_AddNumberToObject(pr, "temperature_c", pq->temperature_c);
    cJSON_AddStringToObject(pr, "nozzle", pq->nozzle);
    cJSON_AddStringToObject(pr, "nozzle_note", "GENERIC preset, not a vendor's drawing (include/polydep/nozzle.h)");
    cJSON_AddNumberToObject(pr, "standoff_mm", pq->standoff_mm);
}

static pd_status plan_make(pd_server *srv, const pd_powder_query *pq, const char *prefix, plan *pl, pd_problem *p)
{
    memset(pl, 0, sizeof *pl);
    pl->pq = *pq;
    pl->sub = pd_substrates_find(&srv->substrates, pq->q.substrate);
    if (!pl->sub) {
        p->status = 422;
        snprintf(p->field, sizeof p->field, "%ssubstrate", prefix);
        snprintf(p->detail, sizeof p->detail, "unknown substrate '%s'; GET /v1/materials lists them", pq->q.substrate);
        return PD_EINVAL;
    }
    if (pd_validate_model(&pl->pq.q, srv->cfg.method, pl->sub->failure_strain, prefix, p)) return -1;
    pl->rho_kg_m3 = 1e3 * pq->q.density_g_cm3;
    pd_error err = {{0}};
    pd_status rc = pd_powder_psd(pq, &pl->psd, &pl->fit, &pl->paper_rho_kg_m3, &err);
    if (rc) return plan_fail(p, prefix, pq->size == PD_POWDER_ONE_SIZE ? "diameter_um" : "psd", err.msg);
    pl->n = pq->size == PD_POWDER_ONE_SIZE ? 1 : (size_t)pq->nodes;
    if (pd_psd_nodes(&pl->psd, pl->n, pl->nodes, &err)) return plan_fail(p, prefix, "psd.nodes", err.msg);
    pl->d50_m = pd_psd_quantile_m(&pl->psd, 0.5);
    if (pq->size == PD_POWDER_ONE_SIZE) pl->d50_m = pl->nodes[0].diameter_m = 1e-6 * pq->q.diameter_um;

    pl->v_d50_m_s = pq->q.velocity_m_s;
    if (pq->q.has_process) { /* docs/coverage.md section 5: one nozzle solve per node, and one at the D50 */
        pd_nozzle_input in;
        nozzle_input(pl, pl->d50_m, &in);
        if (nozzle_solve(srv, &in, &pl->noz_d50, &err)) return plan_fail(p, prefix, "process.pressure_mpa", err.msg);
        pl->v_d50_m_s = pl->noz_d50.impact_velocity_m_s;
        pl->noz_warn |= pl->noz_d50.warnings;
    }
    for (size_t i = 0; i < pl->n; i++) {
        double d = pl->nodes[i].diameter_m;
        pl->v_m_s[i] = pq->q.velocity_m_s;
        if (pq->q.has_process) {
            pd_nozzle_input in;
            pd_nozzle_result nr;
            nozzle_input(pl, d, &in);
            if (nozzle_solve(srv, &in, &nr, &err)) return plan_fail(p, prefix, "process", err.msg);
            pl->v_m_s[i] = nr.impact_velocity_m_s;
            pl->noz_warn |= nr.warnings;
        }
        if (pl->v_m_s[i] > PD_VELOCITY_MAX_M_S)
            return plan_fail(p, prefix, "process", "the computed impact velocity is above 1500 m/s, beyond the solver");
        pl->d_key_m[i] = fmin(1e-6 * PD_DIAMETER_MAX_UM, fmax(1e-6 * PD_DIAMETER_MIN_UM, d));
        pl->solvable[i] = pl->v_m_s[i] >= PD_VELOCITY_MIN_M_S;
        pl->source[i] = PD_SOURCE_NONE;
        if (!pl->solvable[i]) continue;
        if (pd_server_key(srv, pl->sub, pl->pq.q.method, pl->rho_kg_m3, pl->d_key_m[i], pl->v_m_s[i], &pl->key[i],
                          &err))
            return plan_fail(p, prefix, "body", err.msg);
    }
    return PD_OK;
}

/* Look up every point not yet had; the number still missing. */
static size_t plan_lookup(pd_server *srv, pd_cache *c, plan *pl)
{
    size_t missing = 0;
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
        pd_error err;
        /* a database error counts as missing: the point is solved again rather than reported absent */
        if (pd_server_lookup(srv, c, &pl->key[i], pl->pq.q.mode != PD_MODE_EXACT, &r, &source, &ip, &err) == PD_OK &&
            source != PD_SOURCE_NONE) {
            pl->have[i] = 1;
            pl->eta[i] = r.eta;
            pl->eta_err[i] = source == PD_SOURCE_INTERPOLATED ? ip.error_estimate : 0;
            pl->source[i] = pl->was_missing[i] && source == PD_SOURCE_CACHE ? PD_SOURCE_SOLVER : source;
            pd_cache_result_free(&r);
        } else {
            pl->was_missing[i] = 1;
            missing++;
        }
    }
    return missing;
}

/* The distinct keys of the solvable points (for the job); *n of them, into keys[PD_POWDER_NODES_MAX]. */
static size_t plan_keys(const plan *pl, pd_cache_key *keys)
{
    size_t n = 0;
    for (size_t i = 0; i < pl->n; i++) {
        if (!pl->solvable[i]) continue;
        int dup = 0;
        for (size_t j = 0; j < n; j++)
            if (keys[j].velocity_m_s == pl->key[i].velocity_m_s && keys[j].diameter_nm == pl->key[i].diameter_nm &&
                keys[j].density_kg_m3 == pl->key[i].density_kg_m3)
                dup = 1;
        if (!dup) keys[n++] = pl->key[i];
    }
    return n;
}

/* {"kind":"powder","key":{ids},"points":[[v, rho, d_nm], ...],"query":obj}: what the job table keeps. */
static char *plan_spec(const plan *pl, const cJSON *obj, const pd_cache_key *keys, size_t n)
{
    cJSON *spec = cJSON_CreateObject();
    cJSON_AddStringToObject(spec, "kind", "powder");
    cJSON *key = cJSON_AddObjectToObject(spec, "key");
    cJSON_AddStringToObject(key, "substrate", keys[0].substrate);
    cJSON_AddStringToObject(key, "material_version", keys[0].material_version);
    cJSON_AddStringToObject(key, "solver_version", keys[0].solver_version);
    cJSON_AddStringToObject(key, "mesh", keys[0].mesh);
    cJSON *pts = cJSON_AddArrayToObject(spec, "points");
    for (size_t i = 0; i < n; i++) {
        cJSON *pt = cJSON_CreateArray();
        cJSON_AddItemToArray(pt, cJSON_CreateNumber((double)keys[i].velocity_m_s));
        cJSON_AddItemToArray(pt, cJSON_CreateNumber((double)keys[i].density_kg_m3));
        cJSON_AddItemToArray(pt, cJSON_CreateNumber((double)keys[i].diameter_nm));
        cJSON_AddItemToArray(pts, pt);
    }
    cJSON *q = cJSON_Duplicate(obj, 1);
    if (q) cJSON_DeleteItemFromObjectCaseSensitive(q, "wait_s");
    /* the method the keys were made with, so the job's result is read back under it whatever the default */
    if (q && !cJSON_GetObjectItemCaseSensitive(q, "method"))
        cJSON_AddStringToObject(q, "method", pd_impact_method_str((pd_impact_method)pl->pq.q.method));
    cJSON_AddItemToObject(spec, "query", q ? q : cJSON_CreateNull());
    char *text = cJSON_PrintUnformatted(spec);
    cJSON_Delete(spec);
    return text;
}

/* ---- rendering ---- */

static const char *psd_warning_str(unsigned bit)
{
    return bit == PD_PSD_WARN_NOT_LOGNORMAL ? "the quantiles misfit a log-normal by more than 10 %"
                                            : "geometric standard deviation above 3: a very wide powder";
}

/* eta at the D50: the middle node for odd n, else linear in ln d between the nodes around it. */
static double eta_at(const plan *pl, double d_m)
{
    if (pl->n == 1 || d_m <= pl->nodes[0].diameter_m) return pl->eta[0];
    for (size_t i = 1; i < pl->n; i++)
        if (d_m <= pl->nodes[i].diameter_m) {
            double t =
                log(d_m / pl->nodes[i - 1].diameter_m) / log(pl->nodes[i].diameter_m / pl->nodes[i - 1].diameter_m);
            return (1 - t) * pl->eta[i - 1] + t * pl->eta[i];
        }
    return pl->eta[pl->n - 1];
}

static cJSON *plan_render(pd_server *srv, const plan *pl)
{
    const pd_substrate *sub = pl->sub;
    const pd_powder_query *pq = &pl->pq;
    pd_error err;
    cJSON *j = cJSON_CreateObject(), *warnings = cJSON_CreateArray();
    if (sub->trust_warning[0]) pd_warnings_add_text(warnings, sub->trust_warning);
    pd_coverage_model cm;
    pd_coverage_model_default(&cm);
    cm.eta_threshold = sub->eta_threshold;
    double p[PD_POWDER_NODES_MAX];
    size_t no_eta = 0; /* slices whose run ended perforated or unfinished: no eta, counted as not depositing */
    for (size_t i = 0; i < pl->n; i++) {
        no_eta += isnan(pl->eta[i]);
        p[i] = isnan(pl->eta[i]) ? 0 : pd_coverage_probability(&cm, pl->eta[i]);
    }
    pd_psd_deposit dep;
    memset(&dep, 0, sizeof dep);
    pd_psd_integrate(pl->nodes, pl->n, p, &dep, &err);

    /* the dose: spray, powder_mass_g_m2, or the paper's default spray */
    pd_spray sp;
    pd_spray_default(&sp);
    sp.feed_rate_kg_s = pq->feed_g_min / 60e3;
    sp.traverse_m_s = 1e-3 * pq->traverse_mm_s;
    sp.spot_width_m = 1e-3 * pq->spot_width_mm;
    sp.passes = pq->passes;
    double m_a = 0;
    if (pq->q.powder_mass_g_m2 > 0)
        m_a = 1e-3 * pq->q.powder_mass_g_m2;
    else if (pd_spray_mass_per_area(&sp, &m_a, &err))
        m_a = 0;
    double d32 = pq->size == PD_POWDER_ONE_SIZE ? pl->nodes[0].diameter_m : pd_psd_sauter_m(&pl->psd);
    pd_coverage_input ci = {pl->rho_kg_m3, d32, pl->nodes, pl->n, p, pl->v_m_s, m_a};
    pd_coverage_result cr;
    int have_cov = pd_coverage_predict(&cm, &ci, &cr, &err) == PD_OK;
    char why_no_cov[300] = "";
    if (!have_cov) snprintf(why_no_cov, sizeof why_no_cov, "coverage not computed: %s", err.msg);

    double eta50 = eta_at(pl, pl->d50_m), v50 = pl->v_d50_m_s;
    pd_json_add(j, "eta", isnan(eta50) ? cJSON_CreateNull() : cJSON_CreateNumber(eta50));
    /* a powder with a slice of unknown eta has no honest verdict (docs/service.md) */
    cJSON_AddStringToObject(j, "verdict", no_eta ? "invalid" : eta50 > sub->eta_threshold ? "deposit" : "rebound");
    cJSON_AddNumberToObject(j, "eta_threshold", sub->eta_threshold);
    pd_json_add(j, "deposition_probability",
                isnan(eta50) ? cJSON_CreateNull() : cJSON_CreateNumber(pd_coverage_probability(&cm, eta50)));
    if (no_eta) {
        char t[300];
        snprintf(t, sizeof t,
                 "%zu of %zu size slices have no eta (their runs ended perforated or unfinished: outside what the "
                 "model answers on its block, see their cache_key with POST /v1/predict): the verdict is invalid, "
                 "and the fractions deposited and the coverage count those slices as not depositing",
                 no_eta, pl->n);
        pd_warnings_add_text(warnings, t);
    }
    if (have_cov)
        cJSON_AddNumberToObject(j, "coverage_pct", 100 * cr.coverage);
    else
        cJSON_AddNullToObject(j, "coverage_pct");
    cJSON_AddNumberToObject(j, "rebound_velocity_m_s", isnan(eta50) ? 0 : v50 * sqrt(fmax(0, 1 - eta50)));
    cJSON_AddNumberToObject(j, "velocity_m_s", v50);
    int solved = 0, interp = 0, cached = 0;
    for (size_t i = 0; i < pl->n; i++) {
        solved += pl->source[i] == PD_SOURCE_SOLVER;
        interp += pl->source[i] == PD_SOURCE_INTERPOLATED;
        cached += pl->source[i] == PD_SOURCE_CACHE;
    }
    cJSON_AddStringToObject(j, "source",
                            pd_source_str(solved   ? PD_SOURCE_SOLVER
                                          : interp ? PD_SOURCE_INTERPOLATED
                                                   : PD_SOURCE_CACHE));

    cJSON *dist = cJSON_AddObjectToObject(j, "distribution");
    cJSON_AddStringToObject(dist, "basis", "by mass (log-normal), n equal-mass slices, each at its mass median");
    cJSON_AddNumberToObject(dist, "nodes", (double)pl->n);
    cJSON_AddNumberToObject(dist, "mass_median_um", 1e6 * pl->d50_m);
    cJSON_AddNumberToObject(dist, "gsd", exp(pl->psd.sigma_ln));
    cJSON_AddNumberToObject(dist, "sauter_um", 1e6 * d32);
    cJSON_AddNumberToObject(dist, "number_median_um", 1e6 * pd_psd_number_median_m(&pl->psd));
    if (pq->size == PD_POWDER_QUANTILES || pq->size == PD_POWDER_PAPER) {
        cJSON_AddNumberToObject(dist, "fit_max_rel_misfit", pl->fit.max_rel_misfit);
        cJSON_AddNumberToObject(dist, "fitted_d10_um", 1e6 * pd_psd_quantile_m(&pl->psd, 0.1));
        cJSON_AddNumberToObject(dist, "fitted_d90_um", 1e6 * pd_psd_quantile_m(&pl->psd, 0.9));
    }
    cJSON_AddNumberToObject(dist, "mass_fraction_deposited", dep.mass_fraction);
    cJSON_AddNumberToObject(dist, "number_fraction_deposited", dep.number_fraction);
    cJSON_AddNumberToObject(dist, "area_fraction_deposited", dep.area_fraction);
    if (dep.deposit_d_max_m > 0) {
        cJSON_AddNumberToObject(dist, "deposit_d_min_um", 1e6 * dep.deposit_d_min_m);
        cJSON_AddNumberToObject(dist, "deposit_d_max_um", 1e6 * dep.deposit_d_max_m);
    } else {
        cJSON_AddNullToObject(dist, "deposit_d_min_um");
        cJSON_AddNullToObject(dist, "deposit_d_max_um");
    }
    cJSON *sizes = cJSON_AddArrayToObject(dist, "sizes");
    double d_lo = INFINITY, d_hi = 0, v_lo = INFINITY, v_hi = 0, err_max = 0;
    for (size_t i = 0; i < pl->n; i++) {
        cJSON *s = cJSON_CreateObject();
        const pd_psd_node *nd = &pl->nodes[i];
        cJSON_AddNumberToObject(s, "diameter_um", 1e6 * nd->diameter_m);
        cJSON_AddNumberToObject(s, "d_lo_um", 1e6 * nd->d_lo_m);
        if (isfinite(nd->d_hi_m))
            cJSON_AddNumberToObject(s, "d_hi_um", 1e6 * nd->d_hi_m);
        else
            cJSON_AddNullToObject(s, "d_hi_um");
        cJSON_AddNumberToObject(s, "mass_fraction", nd->mass_fraction);
        cJSON_AddNumberToObject(s, "number_fraction", nd->number_fraction);
        cJSON_AddNumberToObject(s, "area_fraction", nd->area_fraction);
        cJSON_AddNumberToObject(s, "velocity_m_s", pl->v_m_s[i]);
        int slice_eta = !isnan(pl->eta[i]);
        pd_json_add(s, "eta", slice_eta ? cJSON_CreateNumber(pl->eta[i]) : cJSON_CreateNull());
        pd_json_add(s, "deposition_probability", slice_eta ? cJSON_CreateNumber(p[i]) : cJSON_CreateNull());
        cJSON_AddStringToObject(s, "verdict",
                                !slice_eta                        ? "invalid"
                                : pl->eta[i] > sub->eta_threshold ? "deposit"
                                                                  : "rebound");
        cJSON_AddStringToObject(s, "source", pd_source_str(pl->source[i]));
        if (pl->solvable[i]) {
            char key[PD_CACHE_KEY_MAX];
            pd_cache_key_str(&pl->key[i], key, sizeof key);
            cJSON_AddStringToObject(s, "cache_key", key);
        }
        cJSON_AddItemToArray(sizes, s);
        d_lo = fmin(d_lo, nd->diameter_m), d_hi = fmax(d_hi, nd->diameter_m);
        if (pl->solvable[i]) v_lo = fmin(v_lo, pl->v_m_s[i]), v_hi = fmax(v_hi, pl->v_m_s[i]);
        err_max = fmax(err_max, pl->eta_err[i]);
        if (pl->d_key_m[i] != nd->diameter_m) {
            char t[200];
            snprintf(t, sizeof t, "the %.3g um size slice is outside the solver's 1-200 um: its eta is taken at %g um",
                     1e6 * nd->diameter_m, 1e6 * pl->d_key_m[i]);
            pd_warnings_add_text(warnings, t);
        }
        if (!pl->solvable[i]) {
            char t[200];
            snprintf(t, sizeof t,
                     "the %.3g um size slice impacts at %.0f m/s, below the solver's 50 m/s: taken as "
                     "not depositing (eta 0)",
                     1e6 * nd->diameter_m, pl->v_m_s[i]);
            pd_warnings_add_text(warnings, t);
        }
    }

    if (pq->q.has_process) {
        cJSON *pr = cJSON_AddObjectToObject(j, "process");
        pd_powder_process_settings_json(pr, pq);
        cJSON_AddNumberToObject(pr, "mass_flow_g_s", 1e3 * pl->noz_d50.mass_flow_kg_s);
        cJSON_AddNumberToObject(pr, "exit_mach", pl->noz_d50.exit_mach);
        cJSON_AddNumberToObject(pr, "jet_velocity_m_s", pl->noz_d50.jet_velocity_m_s);
        cJSON_AddNumberToObject(pr, "velocity_m_s", v50);
        cJSON_AddNumberToObject(pr, "velocity_d50_m_s", v50);
        cJSON_AddNumberToObject(pr, "particle_exit_velocity_d50_m_s", pl->noz_d50.particle_exit_velocity_m_s);
    }
    cJSON *spj = cJSON_AddObjectToObject(j, "spray");
    if (pq->q.powder_mass_g_m2 > 0) {
        cJSON_AddStringToObject(spj, "dose_from", "powder_mass_g_m2");
    } else {
        cJSON_AddStringToObject(spj, "dose_from", pq->q.has_spray ? "spray" : "default (the paper's experiment)");
        cJSON_AddNumberToObject(spj, "feed_g_min", pq->feed_g_min);
        cJSON_AddNumberToObject(spj, "traverse_mm_s", pq->traverse_mm_s);
        cJSON_AddNumberToObject(spj, "spot_width_mm", pq->spot_width_mm);
        cJSON_AddNumberToObject(spj, "passes", pq->passes);
    }
    cJSON_AddNumberToObject(spj, "powder_mass_g_m2", 1e3 * m_a);
    if (have_cov) {
        cJSON_AddNumberToObject(spj, "saturation_coverage_pct", 100 * cr.saturation_coverage);
        cJSON_AddNumberToObject(spj, "saturation_mass_g_m2", 1e3 * cr.saturation_mass_kg_m2);
        cJSON_AddNumberToObject(spj, "projected_area_ratio", cr.projected_area_ratio);
    }

    cJSON *in = cJSON_AddObjectToObject(j, "inputs");
    cJSON_AddStringToObject(in, "substrate", sub->id);
    cJSON *part = cJSON_AddObjectToObject(in, "particle");
    if (pq->q.particle[0]) cJSON_AddStringToObject(part, "material", pq->q.particle);
    cJSON_AddNumberToObject(part, "density_g_cm3", pq->q.density_g_cm3);
    if (pq->size == PD_POWDER_ONE_SIZE) {
        cJSON_AddNumberToObject(in, "diameter_um", pq->q.diameter_um);
    } else {
        cJSON *ps = cJSON_AddObjectToObject(in, "psd");
        if (pq->size == PD_POWDER_PAPER) cJSON_AddStringToObject(ps, "powder", pq->powder);
        if (pq->size == PD_POWDER_QUANTILES) cJSON_AddNumberToObject(ps, "d10_um", pq->d10_um);
        cJSON_AddNumberToObject(ps, "d50_um", pq->size == PD_POWDER_PAPER ? 1e6 * pl->d50_m : pq->d50_um);
        if (pq->size == PD_POWDER_QUANTILES) cJSON_AddNumberToObject(ps, "d90_um", pq->d90_um);
        if (pq->size == PD_POWDER_GSD) cJSON_AddNumberToObject(ps, "gsd", pq->gsd);
        cJSON_AddNumberToObject(ps, "nodes", (double)pl->n);
    }
    if (!pq->q.has_process) cJSON_AddNumberToObject(in, "velocity_m_s", pq->q.velocity_m_s);
    cJSON_AddStringToObject(in, "mode", pd_mode_str(pq->q.mode));

    cJSON *model = pd_answer_model(sub, pd_solve_model_version((pd_impact_method)pq->q.method), srv->cfg.mesh);
    cJSON_AddStringToObject(model, "velocity_model",
                            pq->q.has_process ? "include/polydep/nozzle.h (quasi-1-D isentropic, Henderson drag)"
                                              : "given velocity_m_s, the same for every size");
    pd_json_add(j, "model", model); /* last: a failed add deletes model */

    /* everything outside a validated range says so */
    if (pl->fit.warnings) pd_warnings_add_bits(warnings, "powder", pl->fit.warnings, 2, psd_warning_str);
    if (pq->size == PD_POWDER_GSD && pq->gsd > 3) pd_warnings_add(warnings, PD_WARN_PSD_WIDE);
    if (pl->paper_rho_kg_m3 > 0 && fabs(pl->paper_rho_kg_m3 - pl->rho_kg_m3) > 0.01 * pl->paper_rho_kg_m3)
        pd_warnings_add(warnings, PD_WARN_PSD_OTHER_METAL);
    pd_warnings_add_bits(warnings, "nozzle", pl->noz_warn, PD_NOZ_WARN_COUNT, pd_nozzle_warning_str);
    if (have_cov)
        pd_warnings_add_bits(warnings, "coverage", cr.warnings, PD_COV_WARN_COUNT, pd_coverage_warning_str);
    else
        pd_warnings_add_text(warnings, why_no_cov);
    pd_warnings_add_map_range(warnings, pq->q.density_g_cm3, 1e6 * d_lo, 1e6 * d_hi, v_lo, v_hi, 1);
    if (interp && fabs(eta50 - sub->eta_threshold) < err_max) pd_warnings_add(warnings, PD_WARN_VERDICT_UNCERTAIN);
    if (pl->n > 1 && pl->n < 9) pd_warnings_add(warnings, PD_WARN_FEW_NODES);
    cJSON_AddItemToObject(j, "warnings", warnings);

    cJSON *det = cJSON_AddObjectToObject(j, "details");
    cJSON_AddNumberToObject(det, "points", (double)pl->n);
    cJSON_AddNumberToObject(det, "from_cache", cached);
    cJSON_AddNumberToObject(det, "interpolated", interp);
    cJSON_AddNumberToObject(det, "solved", solved);
    cJSON_AddNumberToObject(det, "not_impacting", (double)(pl->n - (size_t)(cached + interp + solved)));
    cJSON_AddNumberToObject(det, "max_interpolation_error", err_max);
    return j;
}

/* ---- POST /v1/predict ---- */

typedef struct powder_ctx {
    pd_waiter waiter;
    plan pl;
    double deadline_s;
    char job_id[PD_JOB_ID_LEN + 1];
} powder_ctx;

static void powder_cleanup(pd_request *req)
{
    powder_ctx *ctx = req->ctx;
    if (!ctx) return;
    pd_pool_waiter_abandon(req->srv->pool, &ctx->waiter);
    free(ctx);
    req->ctx = NULL;
}

static enum MHD_Result powder_resumed(pd_request *req);

/* 202 with the job and its live state. */
static enum MHD_Result pending(pd_request *req, const powder_ctx *ctx)
{
    pd_job_row row;
    double progress = 0;
    memset(&row, 0, sizeof row);
    pd_pool_job_live(req->srv->pool, ctx->job_id, &row, &progress);
    return pd_answer_accepted(req, ctx->job_id, pd_job_state_str(row.state), progress);
}

/* Every point there: 200. Time left: wait for the next missing point's flight. Else 202, or the job's end. */
static enum MHD_Result answer_or_wait(pd_request *req, pd_cache *c)
{
    powder_ctx *ctx = req->ctx;
    pd_server *srv = req->srv;
    size_t missing = plan_lookup(srv, c, &ctx->pl);
    pd_server_cache_return(srv, c);
    if (!missing) {
        req->source = "solver";
        return pd_http_send_json(req, 200, plan_render(srv, &ctx->pl));
    }
    double left = ctx->deadline_s - pd_clock_monotonic_s();
    if (left <= 0) return pending(req, ctx);
    for (size_t i = 0; i < ctx->pl.n; i++) {
        if (ctx->pl.have[i]) continue;
        req->on_resume = powder_resumed; /* before the pool may suspend the connection */
        if (pd_pool_wait_key(srv->pool, &ctx->pl.key[i], pd_http_waiter(req, &ctx->waiter), left)) return MHD_YES;
        req->on_resume = NULL;
    }
    /* No missing point is in flight: it finished after the lookup, or the job ended without it. */
    pd_error err = {{0}};
    if (!(c = pd_server_cache(srv, &err))) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    missing = plan_lookup(srv, c, &ctx->pl);
    pd_job_row row;
    int found = 0;
    memset(&row, 0, sizeof row);
    pd_status rc = missing ? pd_job_get(c, ctx->job_id, &row, &found, &err) : PD_OK;
    pd_server_cache_return(srv, c);
    if (!missing) {
        req->source = "solver";
        return pd_http_send_json(req, 200, plan_render(srv, &ctx->pl));
    }
    enum MHD_Result answer;
    if (rc == PD_OK && found && row.state == PD_JOB_CANCELED)
        answer = pd_http_problem(req, 409, NULL, NULL, "the job was canceled (DELETE /v1/jobs/{id})");
    else if (rc == PD_OK && found && (row.state == PD_JOB_FAILED || row.state == PD_JOB_DONE))
        answer = pd_http_problem(req, 500, NULL, NULL,
                                 row.error[0] ? row.error : "a point of the powder could not be solved");
    else
        answer = pending(req, ctx);
    pd_job_row_free(&row);
    return answer;
}

static enum MHD_Result powder_resumed(pd_request *req)
{
    powder_ctx *ctx = req->ctx;
    pd_wait_state how = ctx->waiter.state;
    pd_flight_outcome o;
    pd_pool_waiter_finish(req->srv->pool, &ctx->waiter, &o);
    pd_cache_result_free(&o.result);
    if (how == PD_WAIT_SHUTDOWN) {
        snprintf(req->retry_after, sizeof req->retry_after, "5");
        return pd_http_problem(req, 503, NULL, NULL, "the server is shutting down; the job resumes after restart");
    }
    pd_error err = {{0}};
    pd_cache *c = pd_server_cache(req->srv, &err);
    if (!c) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    return answer_or_wait(req, c);
}

enum MHD_Result pd_powder_post(pd_request *req, const cJSON *obj, const pd_query *q)
{
    pd_server *srv = req->srv;
    pd_problem p;
    pd_error err = {{0}};
    pd_powder_query pq;
    if (pd_powder_validate(obj, "", q, &pq, &p)) return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    powder_ctx *ctx = calloc(1, sizeof *ctx);
    if (!ctx) return pd_http_problem(req, 500, NULL, NULL, "out of memory");
    req->ctx = ctx;
    req->cleanup = powder_cleanup;
    if (plan_make(srv, &pq, "", &ctx->pl, &p)) return pd_http_problem(req, p.status, NULL, p.field, p.detail);
    pd_cache *c = pd_server_cache(srv, &err);
    if (!c) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    size_t missing = plan_lookup(srv, c, &ctx->pl);
    if (!missing) {
        pd_server_cache_return(srv, c);
        req->source = "cache";
        return pd_http_send_json(req, 200, plan_render(srv, &ctx->pl));
    }
    if (pq.q.mode == PD_MODE_CACHED) {
        pd_server_cache_return(srv, c);
        req->source = "miss";
        char detail[200];
        snprintf(detail, sizeof detail,
                 "%zu of the powder's %zu points are not in the cache and cannot be interpolated; use mode \"auto\" "
                 "or \"exact\" to solve them",
                 missing, ctx->pl.n);
        return pd_http_problem(req, 404, NULL, NULL, detail);
    }
    if (pd_budget_charge_to(srv->job_budget, 1)) {
        pd_server_cache_return(srv, c);
        return pd_http_problem(req, 429, NULL, NULL,
                               "this client creates jobs faster than the server allows "
                               "(--job-rate); retry after Retry-After seconds");
    }
    char why[400];
    if (pd_server_storage_refuses(srv, why, sizeof why)) {
        pd_server_cache_return(srv, c);
        return pd_answer_unstored(req, 0, why);
    }
    pd_cache_key keys[PD_POWDER_NODES_MAX];
    size_t nk = plan_keys(&ctx->pl, keys);
    char *spec = plan_spec(&ctx->pl, obj, keys, nk);
    int full = 0;
    pd_status rc = spec ? pd_pool_submit_group(srv->pool, c, keys, nk, spec, ctx->job_id, &full, &err)
                        : pd_fail(&err, PD_ENOMEM, "out of memory");
    cJSON_free(spec);
    req->source = "miss";
    if (rc) {
        int disk_full = pd_cache_disk_full(c);
        pd_server_cache_return(srv, c);
        if (full) return pd_answer_full(req);
        if (rc == PD_ECANCELED) {
            snprintf(req->retry_after, sizeof req->retry_after, "5");
            return pd_http_problem(req, 503, NULL, NULL, "the server is shutting down");
        }
        if (rc == PD_EIO) return pd_answer_unstored(req, disk_full, err.msg);
        return pd_http_problem(req, 500, NULL, NULL, err.msg);
    }
    double wait_s = pq.q.wait_s >= 0 ? pq.q.wait_s : srv->cfg.default_wait_s;
    ctx->deadline_s = pd_clock_monotonic_s() + wait_s;
    return answer_or_wait(req, c);
}

/* ---- batch and jobs ---- */

cJSON *pd_powder_batch_item(pd_server *srv, pd_cache *c, const cJSON *obj, const pd_query *q, const char *prefix,
                            pd_cache_key *keys, size_t *n_keys)
{
    pd_problem p;
    pd_powder_query pq;
    plan *pl = calloc(1, sizeof *pl);
    cJSON *item = NULL;
    *n_keys = 0;
    if (!pl) return pd_answer_item_problem(500, NULL, "out of memory");
    if (pd_powder_validate(obj, prefix, q, &pq, &p) || plan_make(srv, &pq, prefix, pl, &p)) {
        item = pd_answer_item_problem(p.status, p.field, p.detail);
    } else if (plan_lookup(srv, c, pl) == 0) {
        item = plan_render(srv, pl);
        cJSON_AddNumberToObject(item, "status", 200);
    } else if (pq.q.mode == PD_MODE_CACHED) {
        item =
            pd_answer_item_problem(404, NULL, "points of the powder are not in the cache and cannot be interpolated");
    } else {
        *n_keys = plan_keys(pl, keys); /* the batch's one job solves them (and is charged to --job-rate once) */
    }
    free(pl);
    return item;
}

cJSON *pd_powder_query_result(pd_server *srv, pd_cache *c, const cJSON *obj)
{
    pd_query q;
    pd_powder_query pq;
    pd_problem p;
    cJSON *out = NULL;
    plan *pl = calloc(1, sizeof *pl);
    if (pl && obj && pd_validate_query(obj, "", &q, &p) == 0 && pd_powder_validate(obj, "", &q, &pq, &p) == 0 &&
        plan_make(srv, &pq, "", pl, &p) == 0) {
        for (size_t i = 0; i < pl->n; i++)
            pl->was_missing[i] = 1; /* the job solved what was missing */
        if (plan_lookup(srv, c, pl) == 0) out = plan_render(srv, pl);
    }
    free(pl);
    return out;
}

cJSON *pd_powder_job_result(pd_server *srv, pd_cache *c, const char *spec_json)
{
    cJSON *spec = cJSON_Parse(spec_json ? spec_json : "");
    cJSON *out = pd_powder_query_result(srv, c, cJSON_GetObjectItemCaseSensitive(spec, "query"));
    cJSON_Delete(spec);
    return out;
}
