/* query.c — pure functions over a prediction query (query.h). */
#include <stdio.h>
#include <string.h>
#include "polydep/coverage.h"
#include "polydep/impact.h"
#include "query.h"

const char *pd_mode_str(pd_mode m)
{
    return m == PD_MODE_CACHED ? "cached" : m == PD_MODE_EXACT ? "exact" : "auto";
}

int pd_query_is_powder(const pd_query *q)
{
    return q->has_psd || q->has_process || q->has_spray;
}

void pd_query_powder(const pd_query *q, pd_powder_query *pq)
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
}

pd_status pd_query_psd(const pd_powder_query *pq, pd_psd *psd, pd_psd_fit_info *fit, double *paper_rho_kg_m3,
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

void pd_query_nozzle_input(const pd_powder_query *pq, double rho_kg_m3, double d_m, pd_nozzle_input *in)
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

int pd_query_process_tag(const pd_powder_query *pq, char *buf, size_t n)
{
    return snprintf(buf, n, "gas=%s;pressure_mpa=%.17g;temperature_c=%.17g;nozzle=%s;standoff_mm=%.17g", pq->gas,
                    pq->pressure_mpa, pq->temperature_c, pq->nozzle, pq->standoff_mm);
}

void pd_query_process_json(cJSON *pr, const pd_powder_query *pq)
{
    cJSON_AddStringToObject(pr, "gas", pq->gas);
    cJSON_AddNumberToObject(pr, "pressure_mpa", pq->pressure_mpa);
    cJSON_AddStringToObject(pr, "pressure_basis", "absolute stagnation pressure at the nozzle inlet");
    cJSON_AddNumberToObject(pr, "temperature_c", pq->temperature_c);
    cJSON_AddStringToObject(pr, "nozzle", pq->nozzle);
    cJSON_AddStringToObject(pr, "nozzle_note", "GENERIC preset, not a vendor's drawing (include/polydep/nozzle.h)");
    cJSON_AddNumberToObject(pr, "standoff_mm", pq->standoff_mm);
}

cJSON *pd_query_point_json(const pd_query *q)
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
