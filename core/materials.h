/* materials.h — substrate material parameter sets as data (schema/materials/ID.json): strict parsing into
 * the solver's pd_tnm_params, embedded sets, files, and writing a set back out (polydep calibrate).
 *
 * File format (docs/tnm.md): an object with exactly
 *   id (string, [a-z0-9_-], <= 31 chars), name, version (strings), model ("tnm"),
 *   density_kg_m3, failure_strain (von Mises true strain for element deletion; 0 = none),
 *   eta_threshold (numbers), tnm (object), provenance (object with at least "summary": string).
 * tnm holds each parameter as {"value": number, "unit": string}: stresses in Pa, kPa, MPa or GPa;
 * gamma_dot0 in 1/s; temperatures in K; dimensionless ones "-". Plus kappa_mode ("per_network", "paper",
 * "total") and temperature_factors (boolean). Unknown fields, wrong types, non-finite numbers and values
 * out of range are errors naming the field. */
#ifndef PD_MATERIALS_H
#define PD_MATERIALS_H
#include <stddef.h>
#include "polydep/status.h"
#include "polydep/tnm.h"

typedef struct pd_material_set {
    char id[32];
    char name[128];
    char version[32];
    double density_kg_m3;
    double failure_strain;
    double eta_threshold;
    pd_tnm_params tnm;
    char *json; /* the whole file text, for GET /v1/materials/{id} */
} pd_material_set;

pd_status pd_material_parse(const char *json, size_t len, pd_material_set *out, pd_error *err);

/* From the embedded schema/materials/ID.json (core/embedded.h); PD_ENOTFOUND if there is none. */
pd_status pd_material_load_embedded(const char *id, pd_material_set *out, pd_error *err);

pd_status pd_material_load_file(const char *path, pd_material_set *out, pd_error *err);

/* An id of an embedded set, or else a path to a JSON file (the CLI's --material). */
pd_status pd_material_load_any(const char *id_or_path, pd_material_set *out, pd_error *err);

void pd_material_free(pd_material_set *m);

/* The ids of the embedded sets (sorted by path), up to max of them; returns how many there are. */
size_t pd_material_list_embedded(char ids[][32], size_t max);

/* Write m (its fields, not m->json) as a material file, with provenance_json (a JSON object text)
 * as its provenance block. The result is malloc'ed text (free()), or NULL with err filled. */
char *pd_material_format(const pd_material_set *m, const char *provenance_json, pd_error *err);

#endif
