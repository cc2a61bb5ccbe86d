/* substrates.c — load the substrate sets (substrates.h): every set compiled into the binary
 * (schema/materials/ID.json), parsed strictly by core/materials.c. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "materials.h"
#include "substrates.h"
#include "warnings.h"

#define MAX_SETS 16

/* p from the loaded set m, which p then owns. */
static void fill(pd_substrate *p, pd_material_set *m)
{
    p->id = m->id;
    p->name = m->name;
    p->version = m->version;
    p->density_kg_m3 = m->density_kg_m3;
    p->failure_strain = m->failure_strain;
    p->eta_threshold = m->eta_threshold;
    p->tnm = &m->tnm;
    p->json = m->json;
    p->set = m;
    p->provisional = pd_warnings_material(m->id, m->version, p->trust_warning, sizeof p->trust_warning)[0] != '\0';
}

pd_status pd_substrates_load(pd_substrates *s, pd_error *err)
{
    char ids[MAX_SETS][32];
    size_t n = pd_material_list_embedded(ids, MAX_SETS);
    if (n > MAX_SETS) n = MAX_SETS;
    s->n = 0;
    s->v = calloc(n ? n : 1, sizeof *s->v);
    if (!s->v) return pd_fail(err, PD_ENOMEM, "out of memory loading the substrates");
    for (size_t i = 0; i < n; i++) {
        pd_material_set *m = calloc(1, sizeof *m);
        if (!m) {
            pd_substrates_free(s);
            return pd_fail(err, PD_ENOMEM, "out of memory loading the substrates");
        }
        pd_status rc = pd_material_load_embedded(ids[i], m, err);
        if (rc) {
            free(m);
            pd_substrates_free(s);
            return rc;
        }
        fill(&s->v[s->n++], m);
    }
    return PD_OK;
}

pd_status pd_substrates_load_file(pd_substrates *s, const char *path, pd_error *err)
{
    memset(s, 0, sizeof *s);
    pd_material_set *m = calloc(1, sizeof *m);
    s->v = calloc(1, sizeof *s->v);
    if (!m || !s->v) {
        free(m);
        free(s->v);
        s->v = NULL;
        return pd_fail(err, PD_ENOMEM, "out of memory loading %s", path);
    }
    pd_status rc = pd_material_load_file(path, m, err);
    if (rc) {
        free(m);
        free(s->v);
        s->v = NULL;
        return rc;
    }
    fill(&s->v[0], m);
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
    for (size_t i = 0; i < s->n; i++) {
        pd_material_free(s->v[i].set);
        free(s->v[i].set);
    }
    free(s->v);
    s->v = NULL;
    s->n = 0;
}
