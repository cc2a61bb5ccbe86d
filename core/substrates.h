/* substrates.h — the substrate material sets the server predicts for, loaded once at start from the
 * sets compiled into the binary (schema/materials/NAME.json, parsed by materials.c), with what the server
 * needs of each: id, version (part of every cache key), eta threshold, and the set itself for the solver
 * and for GET /v1/materials. */
#ifndef PD_SUBSTRATES_H
#define PD_SUBSTRATES_H
#include <stddef.h>
#include "polydep/status.h"
#include "polydep/tnm.h"

typedef struct pd_substrate {
    const char *id; /* "pa6" */
    const char *name;
    const char *version; /* material set version, part of the cache key */
    double density_kg_m3;
    double failure_strain; /* von Mises log strain for element deletion */
    double eta_threshold;  /* deposit when eta > this (0.8 for PA6) */
    const pd_tnm_params *tnm;
    const char *json; /* the set as JSON, for GET /v1/materials/{id} */
    /* A set whose version says "provisional" was fitted to data that are not measurements: every answer
     * computed with it carries trust_warning (empty otherwise). */
    int provisional;
    char trust_warning[320];
    void *set; /* the owning pd_material_set */
} pd_substrate;

typedef struct pd_substrates {
    pd_substrate *v;
    size_t n;
} pd_substrates;

pd_status pd_substrates_load(pd_substrates *s, pd_error *err);
/* One set from a file (materials.c's format), e.g. an ensemble member schema/calibration/pa6_ensemble/pa6_m01.json
 * for `polydep map`: its results are keyed by the file's id and version. */
pd_status pd_substrates_load_file(pd_substrates *s, const char *path, pd_error *err);
const pd_substrate *pd_substrates_find(const pd_substrates *s, const char *id);
void pd_substrates_free(pd_substrates *s);

#endif
