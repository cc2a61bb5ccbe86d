/* substrates.c — load the substrate sets (substrates.h).
 *
 * INTERIM: the material-set files and their parser (schema/materials/NAME.json, server/materials.h) are being
 * written on branch tnm. Until they are merged the one substrate is PA6 with the TNM module's own
 * provisional parameter set (pd_tnm_params_pa6_provisional, include/polydep/tnm.h: "NOT a calibration"),
 * dry PA6 density 1.14 g/cm3 (research/tnm.md 2.4), the paper's failure strain 1.0 and threshold 0.8.
 * Its version "provisional" keys its cache rows, so results from the real set never mix with these. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "substrates.h"

typedef struct owned_set {
    pd_tnm_params tnm;
    char json[2048];
} owned_set;

pd_status pd_substrates_load(pd_substrates *s, pd_error *err)
{
    s->v = calloc(1, sizeof *s->v);
    owned_set *o = calloc(1, sizeof *o);
    if (!s->v || !o) {
        free(s->v);
        free(o);
        s->v = NULL;
        return pd_fail(err, PD_ENOMEM, "out of memory loading the substrates");
    }
    pd_tnm_params_pa6_provisional(&o->tnm);
    const pd_tnm_params *t = &o->tnm;
    snprintf(o->json, sizeof o->json,
             "{\"id\":\"pa6\",\"name\":\"polyamide 6 (dry)\",\"version\":\"provisional\","
             "\"provenance\":\"include/polydep/tnm.h pd_tnm_params_pa6_provisional: research/tnm.md sec. 2.5 "
             "recipe with the pa6_data.md targets by hand; not a calibration\","
             "\"density_kg_m3\":1140,\"failure_strain\":1.0,\"eta_threshold\":0.8,"
             "\"tnm\":{\"mu_a_pa\":%.6g,\"lambda_lock\":%.6g,\"kappa_pa\":%.6g,\"tau_hat_a_pa\":%.6g,"
             "\"a_pressure\":%.6g,\"m_a\":%.6g,\"mu_bi_pa\":%.6g,\"mu_bf_pa\":%.6g,\"beta\":%.6g,"
             "\"tau_hat_b_pa\":%.6g,\"m_b\":%.6g,\"mu_c_pa\":%.6g,\"q\":%.6g,\"gamma_dot0_per_s\":%.6g}}",
             t->mu_a_pa, t->lambda_lock, t->kappa_pa, t->tau_hat_a_pa, t->a_pressure, t->m_a, t->mu_bi_pa,
             t->mu_bf_pa, t->beta, t->tau_hat_b_pa, t->m_b, t->mu_c_pa, t->q, t->gamma_dot0_per_s);
    pd_substrate *p = &s->v[0];
    p->id = "pa6";
    p->name = "polyamide 6 (dry)";
    p->version = "provisional";
    p->density_kg_m3 = 1140;
    p->failure_strain = 1.0;
    p->eta_threshold = 0.8;
    p->tnm = &o->tnm;
    p->json = o->json;
    p->set = o;
    s->n = 1;
    return PD_OK;
}

const pd_substrate *pd_substrates_find(const pd_substrates *s, const char *id)
{
    for (size_t i = 0; i < s->n; i++)
        if (strcmp(s->v[i].id, id) == 0) return &s->v[i];
    return NULL;
}

void pd_substrates_free(pd_substrates *s)
{
    for (size_t i = 0; i < s->n; i++) free(s->v[i].set);
    free(s->v);
    s->v = NULL;
    s->n = 0;
}
