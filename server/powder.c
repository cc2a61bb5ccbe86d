/* powder.c — the powder members of a prediction query and their nozzle model (powder.h).
 *
 * The psd, process and spray objects of a query, checked strictly (422 naming the member), and the nozzle
 * model through the server's memo (srv->nozzle_memo, keyed by the solver's whole input) within the client's
 * budget. What a powder query becomes (nodes, velocities, keys) is core/plan.h's; its document core/render.h's;
 * its route predict.c's. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "polydep/coverage.h"
#include "polydep/nozzle.h"
#include "polydep/psd.h"
#include "powder.h"
#include "server.h"

/* What the API accepts (outside: 422); the solver's velocity range is core/query.h's. */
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
    pd_query_powder(q, pq);
    if (!prefix) prefix = "";
    if (q->has_psd && validate_psd(member(obj, "psd"), prefix, pq, p)) return PD_EINVAL;
    if (q->has_process && validate_process(member(obj, "process"), prefix, pq, p)) return PD_EINVAL;
    if (q->has_spray && validate_spray(member(obj, "spray"), prefix, pq, p)) return PD_EINVAL;
    return PD_OK;
}

/* ---- the spray settings' nozzle model ---- */

/* pd_nozzle_solve through the server's memo: the solver is pure, so its whole input is the key. The key is
 * built field by field into a zeroed struct (no padding or bytes past a name's NUL differ between equal
 * inputs); a failed solve is not memoised. */
typedef struct nozzle_memo_key {
    int gas;
    char nozzle[32];
    double p0_pa, t0_k, ambient_pa, throat_d_m, exit_d_m, divergent_len_m, p0_min_pa, p0_max_pa, t0_max_k;
    double standoff_m, particle_density_kg_m3, particle_diameter_m, injection_velocity_m_s;
} nozzle_memo_key;

pd_status pd_powder_nozzle_solve(void *server, const pd_nozzle_input *in, pd_nozzle_result *out, pd_error *err)
{
    pd_server *srv = server;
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
    pd_query_nozzle_input(pq, rho_kg_m3, d_m, &in);
    return pd_powder_nozzle_solve(srv, &in, out, err);
}

pd_status pd_powder_process_validate(const cJSON *v, const char *prefix, pd_powder_query *pq, pd_problem *p)
{
    return validate_process(v, prefix ? prefix : "", pq, p);
}
