/* solve.c — cache key to pd_impact_run (include/polydep/impact.h) and back. The solver gets the key's
 * canonical (rounded) inputs, so a stored result belongs exactly to its key. */
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>
#include "polydep/impact.h"
#include "polydep/version.h"
#include "jsonutil.h"
#include "solve.h"

const char *pd_solve_model_version(pd_impact_method m)
{
    return m == PD_METHOD_EROSION ? PD_SOLVER_MODEL_BASE "-erosion" : PD_SOLVER_MODEL_BASE "-ale";
}

/* ALE with the regularised damage (impact.h damage_strain): PD_SOLVER_MODEL_BASE DAMAGE_TAG and the strain */
#define DAMAGE_TAG "-ale-damage"

double pd_solve_version_damage_strain(const char *solver_version)
{
    static const char prefix[] = PD_SOLVER_MODEL_BASE DAMAGE_TAG;
    if (!solver_version || strncmp(solver_version, prefix, sizeof prefix - 1) != 0) return 0;
    char *end = NULL;
    double x = strtod(solver_version + sizeof prefix - 1, &end);
    return end && *end == '\0' && isfinite(x) && x > 0 ? x : 0;
}

pd_status pd_solve_key_set_damage(pd_cache_key *k, double damage_strain, pd_error *err)
{
    double x = 0.01 * round(100 * damage_strain); /* the key's resolution: 0.01 */
    if (!isfinite(damage_strain) || !(x > 0) || x >= 100)
        return pd_fail(err, PD_EINVAL, "damage strain must be in (0, 100), got %g", damage_strain);
    int w = snprintf(k->solver_version, sizeof k->solver_version, "%s%.2f", PD_SOLVER_MODEL_BASE DAMAGE_TAG, x);
    if (w < 0 || (size_t)w >= sizeof k->solver_version)
        return pd_fail(err, PD_EINVAL, "damage strain %g does not fit the cache key", damage_strain);
    return PD_OK;
}

pd_status pd_solve_version_method(const char *solver_version, pd_impact_method *m, pd_error *err)
{
    if (pd_solve_version_damage_strain(solver_version) > 0) {
        *m = PD_METHOD_ALE;
        return PD_OK;
    }
    static const pd_impact_method all[] = {PD_METHOD_ALE, PD_METHOD_EROSION};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++)
        if (solver_version && strcmp(solver_version, pd_solve_model_version(all[i])) == 0) {
            *m = all[i];
            return PD_OK;
        }
    return pd_fail(err, PD_ENOTFOUND, "solver version '%s' is not this build's (%s or %s)",
                   solver_version ? solver_version : "", pd_solve_model_version(PD_METHOD_ALE),
                   pd_solve_model_version(PD_METHOD_EROSION));
}

double pd_solve_failure_strain(const pd_substrate *sub, pd_impact_method m)
{
    return m == PD_METHOD_EROSION ? sub->failure_strain : 0.0;
}

pd_status pd_solve_key(const pd_substrate *sub, pd_impact_method m, const char *mesh, double density_kg_m3,
                       double diameter_m, double velocity_m_s, pd_cache_key *k, pd_error *err)
{
    return pd_cache_key_make(sub->id, sub->version, pd_solve_model_version(m), mesh, density_kg_m3, diameter_m,
                             velocity_m_s, k, err);
}

/* The final energies as JSON text for the cache row (jsonutil.h). */
static char *energy_json(const pd_impact_energy *e)
{
    cJSON *j = pd_json_impact_energy(e);
    char *text = j ? cJSON_PrintUnformatted(j) : NULL;
    cJSON_Delete(j);
    return text;
}

/* x to 6 significant digits: the stored history's precision (plots, not restarts) */
static double sig6(double x)
{
    char b[32];
    snprintf(b, sizeof b, "%.6g", x);
    return strtod(b, NULL);
}

/* Append x (6 digits) to the array named name in obj, creating it. */
static int add_sample(cJSON *obj, const char *name, double x)
{
    cJSON *a = cJSON_GetObjectItemCaseSensitive(obj, name);
    if (!a && pd_json_add(obj, name, a = cJSON_CreateArray())) return -1;
    return pd_json_add(a, NULL, cJSON_CreateNumber(sig6(x)));
}

/* The solve's history as stored (cache.h history_json, docs/service.md "Result histories"): the energy
 * account at at most PD_SOLVE_HISTORY_SAMPLES instants (every k-th sample of the solver's 1/2000 of the time
 * limit, and the last) as columns, and the final crater profile. NULL when out of memory. */
static char *history_json(const pd_impact_result *r)
{
    cJSON *j = cJSON_CreateObject();
    cJSON *en = j ? cJSON_AddObjectToObject(j, "energy") : NULL;
    cJSON *cr = j ? cJSON_AddObjectToObject(j, "crater_profile") : NULL;
    int bad = !en || !cr;
    size_t stride = (r->n_history + PD_SOLVE_HISTORY_SAMPLES - 2) / (PD_SOLVE_HISTORY_SAMPLES - 1);
    if (stride < 1) stride = 1;
    double t_last = -1;
    for (size_t i = 0; !bad && i < r->n_history; i++) {
        if (i % stride && i + 1 != r->n_history) continue;
        const pd_impact_energy *e = &r->history[i];
        if (sig6(e->t_s) <= t_last) continue; /* the end's sample can repeat the last step's */
        t_last = sig6(e->t_s);
        const struct {
            const char *name;
            double v;
        } col[] = {{"t_s", e->t_s},
                   {"kinetic_particle_j", e->kinetic_particle_j},
                   {"kinetic_substrate_j", e->kinetic_substrate_j},
                   {"strain_j", e->strain_j},
                   {"plastic_j", e->plastic_j},
                   {"artificial_j", e->artificial_j},
                   {"viscous_j", e->viscous_j},
                   {"friction_j", e->friction_j},
                   {"contact_j", e->contact_j},
                   {"remap_j", e->remap_j},
                   {"damage_j", e->damage_j},
                   {"total_j", e->total_j}};
        for (size_t c = 0; !bad && c < sizeof col / sizeof col[0]; c++)
            bad = add_sample(en, col[c].name, col[c].v);
    }
    for (size_t i = 0; !bad && i < r->n_crater; i++)
        bad = add_sample(cr, "r_m", r->crater_r_m[i]) || add_sample(cr, "z_m", r->crater_z_m[i]);
    char *text = bad ? NULL : cJSON_PrintUnformatted(j);
    cJSON_Delete(j);
    return text;
}

/* The solver input of key k on sub: the key's canonical inputs, method and mesh, the substrate's set. */
static pd_status solve_input(const pd_substrate *sub, const pd_cache_key *k, pd_impact_input *in, pd_error *err)
{
    pd_impact_input_defaults(in);
    pd_status rc = pd_solve_version_method(k->solver_version, &in->method, err);
    if (rc) return rc;
    rc = pd_mesh_level_parse(k->mesh, &in->mesh);
    if (rc) return pd_fail(err, rc, "unknown mesh level '%s'", k->mesh);
    in->particle_density_kg_m3 = pd_cache_key_density_kg_m3(k);
    in->particle_diameter_m = pd_cache_key_diameter_m(k);
    in->velocity_m_s = (double)k->velocity_m_s;
    in->tnm = sub->tnm;
    in->substrate_density_kg_m3 = sub->density_kg_m3;
    in->failure_strain = pd_solve_failure_strain(sub, in->method);
    in->damage_strain = pd_solve_version_damage_strain(k->solver_version); /* 0: none */
    return PD_OK;
}

double pd_solve_depth_radii(const pd_substrate *sub, const pd_cache_key *k)
{
    pd_impact_input in;
    pd_error err;
    return solve_input(sub, k, &in, &err) ? NAN : pd_impact_default_depth_radii(&in);
}

pd_status pd_solve_point(void *solver_ctx, const pd_cache_key *k, int threads, int (*progress)(void *, double),
                         void *progress_ctx, pd_cache_result *out, pd_error *err)
{
    const pd_substrates *subs = solver_ctx;
    const pd_substrate *sub = pd_substrates_find(subs, k->substrate);
    if (!sub || strcmp(sub->version, k->material_version) != 0)
        return pd_fail(err, PD_ENOTFOUND, "substrate %s version %s is not loaded", k->substrate, k->material_version);
    pd_impact_input in;
    pd_status rc = solve_input(sub, k, &in, err);
    if (rc) return rc;
    in.progress = progress;
    in.progress_ctx = progress_ctx;
    in.threads = threads;
    in.keep_history = 1; /* stored with the result (history_json) */
    pd_impact_result r;
    memset(&r, 0, sizeof r);
    if ((rc = pd_impact_run(&in, &r, err))) {
        pd_impact_result_free(&r);
        return rc;
    }
    /* perforated or unfinished: eta NaN, stored as such (cache.h) and answered with verdict "invalid", never
     * interpolated through (docs/impact.md section 5, docs/service.md) */
    memset(out, 0, sizeof *out);
    out->eta = r.eta;
    out->rebound_velocity_m_s = r.rebound_velocity_m_s;
    snprintf(out->end_reason, sizeof out->end_reason, "%s", pd_impact_end_str(r.end));
    out->max_penetration_m = r.max_penetration_m;
    out->crater_radius_m = r.crater_radius_m;
    out->eroded_volume_m3 = r.eroded_volume_m3;
    out->contact_time_s = r.contact_time_s;
    out->energy_drift_frac = r.energy_drift_frac;
    out->artificial_over_internal = r.artificial_over_internal;
    out->wall_time_s = r.wall_time_s;
    out->steps = r.steps;
    char *ej = energy_json(&r.energy_final), *hj = history_json(&r);
    out->energy_json = ej ? strdup(ej) : NULL;
    out->history_json = hj ? strdup(hj) : NULL;
    cJSON_free(ej);
    cJSON_free(hj);
    pd_impact_result_free(&r);
    if (!out->energy_json || !out->history_json) {
        pd_cache_result_free(out);
        return pd_fail(err, PD_ENOMEM, "out of memory storing a result");
    }
    return PD_OK;
}

double pd_solve_friction(void)
{
    pd_impact_input in;
    pd_impact_input_defaults(&in);
    return in.friction;
}
