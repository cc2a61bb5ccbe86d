/* answer_interval.c — the eta interval of a prediction answer (answer_interval.h): the parts the cache holds
 * (docs/critical-velocity.md sec. 4); the discretisation and material parts by solves are `polydep eta-interval`. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "answer_interval.h"
#include "jsonutil.h"
#include "polydep/impact.h"

pd_status pd_answer_parts_lookup(pd_cache *c, const pd_cache_key *k, pd_answer_parts *out, pd_error *err)
{
    memset(out, 0, sizeof *out);
    snprintf(out->mesh, sizeof out->mesh, "%s", k->mesh);
    pd_mesh_level level;
    pd_cache_result r;
    int found = 0;
    pd_status rc;
    if (pd_mesh_level_parse(k->mesh, &level) == PD_OK && level != PD_MESH_FINE) {
        pd_cache_key fk = *k;
        snprintf(fk.mesh, sizeof fk.mesh, "%s", pd_mesh_level_str((pd_mesh_level)(level + 1)));
        snprintf(out->finer_mesh, sizeof out->finer_mesh, "%s", fk.mesh);
        if ((rc = pd_cache_get(c, &fk, &r, &found, err))) return rc;
        if (found) {
            out->has_finer = 1;
            out->eta_finer = r.eta;
            pd_cache_result_free(&r);
        }
    }
    for (int m = 1; m <= PD_ETA_ENSEMBLE_MEMBERS; m++) {
        pd_cache_key mk = *k;
        int n = snprintf(mk.material_version, sizeof mk.material_version, "%s+m%02d", k->material_version, m);
        if (n < 0 || (size_t)n >= sizeof mk.material_version) break; /* a version too long for a member key */
        if ((rc = pd_cache_get(c, &mk, &r, &found, err))) return rc;
        if (!found) continue;
        if (!out->members_cached || r.eta < out->member_lo) out->member_lo = r.eta;
        if (!out->members_cached || r.eta > out->member_hi) out->member_hi = r.eta;
        out->members_cached++;
        pd_cache_result_free(&r);
    }
    return PD_OK;
}

/* Add the words of a missing part to the list. */
static int add_missing(cJSON *missing, const char *text)
{
    return pd_json_add(missing, NULL, cJSON_CreateString(text));
}

pd_status pd_answer_add_interval(cJSON *answer, double eta, double threshold, double interp_error,
                                 const pd_answer_parts *cached, pd_coverage_model *cm)
{
    pd_eta_parts parts = {0};
    if (interp_error >= 0) {
        parts.has_interpolation = 1;
        parts.interpolation = interp_error;
    }
    if (cached && cached->has_finer) {
        parts.has_discretisation = 1;
        parts.discretisation = fabs(cached->eta_finer - eta);
    }
    if (cached && cached->members_cached == PD_ETA_ENSEMBLE_MEMBERS) {
        parts.has_material = 1;
        parts.material_lo = cached->member_lo;
        parts.material_hi = cached->member_hi;
    }
    double lo = eta, hi = eta;
    pd_error err;
    if (pd_eta_interval(eta, &parts, &lo, &hi, &err)) lo = hi = eta;
    double s = pd_eta_interval_sd(eta, lo, hi, threshold);
    cm->eta_width = sqrt(cm->eta_width * cm->eta_width + s * s);
    cJSON *iv = cJSON_CreateArray(), *p = cJSON_CreateObject(), *missing = cJSON_CreateArray();
    int bad = !iv || !p || !missing;
    bad |= pd_json_add(iv, NULL, cJSON_CreateNumber(lo)) | pd_json_add(iv, NULL, cJSON_CreateNumber(hi));
    char text[256];
    if (parts.has_interpolation)
        bad |= pd_json_add(p, "interpolation", cJSON_CreateNumber(parts.interpolation));
    else
        bad |= add_missing(missing, "interpolation (not interpolated)");
    if (parts.has_discretisation) {
        cJSON *d = cJSON_CreateObject();
        bad |= pd_json_add(p, "discretisation", d);
        bad |= !cJSON_AddNumberToObject(d, "half_width", parts.discretisation) ||
               !cJSON_AddStringToObject(d, "mesh", cached->mesh) ||
               !cJSON_AddStringToObject(d, "finer_mesh", cached->finer_mesh) ||
               !cJSON_AddNumberToObject(d, "eta_finer", cached->eta_finer);
    } else {
        if (!cached)
            snprintf(text, sizeof text, "discretisation (an interpolated answer; polydep eta-interval solves it)");
        else if (cached->unread)
            snprintf(text, sizeof text, "discretisation (the cache could not be read for it)");
        else if (!cached->finer_mesh[0])
            snprintf(text, sizeof text, "discretisation (%s is the finest mesh level)", cached->mesh);
        else
            snprintf(text, sizeof text,
                     "discretisation (no %s-mesh result cached for this point; a map job over it queues that level "
                     "below every other job, or polydep map --mesh %s fills it)",
                     cached->finer_mesh, cached->finer_mesh);
        bad |= add_missing(missing, text);
    }
    if (parts.has_material) {
        cJSON *m = cJSON_CreateObject();
        bad |= pd_json_add(p, "material", m);
        bad |= !cJSON_AddNumberToObject(m, "eta_lo", parts.material_lo) ||
               !cJSON_AddNumberToObject(m, "eta_hi", parts.material_hi) ||
               !cJSON_AddNumberToObject(m, "members", PD_ETA_ENSEMBLE_MEMBERS);
    } else {
        if (!cached)
            snprintf(text, sizeof text, "material (an interpolated answer; polydep eta-interval --ensemble solves it)");
        else if (cached->unread)
            snprintf(text, sizeof text, "material (the cache could not be read for it)");
        else
            snprintf(text, sizeof text,
                     "material (%d of %d ensemble members cached for this point, all are needed; polydep map "
                     "--substrate of each member set fills them)",
                     cached->members_cached, PD_ETA_ENSEMBLE_MEMBERS);
        bad |= add_missing(missing, text);
    }
    bad |= pd_json_add(p, "not_computed", missing);
    bad |= pd_json_add(answer, "eta_interval", iv);
    bad |= pd_json_add(answer, "interval_verdict",
                       cJSON_CreateString(pd_eta_verdict_str(pd_eta_verdict_of(lo, hi, threshold))));
    bad |= pd_json_add(answer, "eta_interval_parts", p);
    return bad ? PD_ENOMEM : PD_OK;
}
