/* validate.h — strict input: JSON request bodies to typed queries, or a problem naming the field.
 *
 * cJSON is lenient (duplicate keys, case-insensitive lookups, 1e999 as infinity), so the checks are ours: the body must
 * be one JSON object, every member known, of the right type, finite, in its physical range, and not repeated. Pure
 * functions: no I/O, no server state, so the fuzz targets can call them directly. */
#ifndef PD_VALIDATE_H
#define PD_VALIDATE_H
#include <stddef.h>
#include <cjson/cJSON.h>
#include "polydep/status.h"
#include "query.h"

/* What went wrong, for an RFC 9457 problem document: status 400 (not JSON), 422 (JSON, but not a valid
 * query), field the JSON path of the offending member ("particle.density_g_cm3", "queries[3]"). The
 * validators return pd_status like every layer: PD_OK, or PD_EINVAL with *p filled; the route turns *p into
 * the problem document (pd_http_problem), the one place an HTTP status is made. */
typedef struct pd_problem {
    unsigned status;
    char field[96];
    char detail[256];
} pd_problem;

/* The query types and their ranges are core/query.h's (what the plan and the renderer read). */
#define PD_BATCH_MAX 1000
#define PD_MAP_AXIS_MAX 64
#define PD_MAP_POINTS_MAX 4096

typedef struct pd_map_request {
    char substrate[32];
    size_t n_velocity, n_density, n_diameter;
    double velocity_m_s[PD_MAP_AXIS_MAX];
    double density_g_cm3[PD_MAP_AXIS_MAX];
    double diameter_um[PD_MAP_AXIS_MAX];
    /* "process" given in place of velocities_m_s (then n_velocity is 1): maps.c validates it with
     * pd_powder_process_validate, as the settings need the nozzle presets */
    unsigned char has_process;
    int method; /* pd_impact_method; -1: not given (the daemon's default) */
} pd_map_request;

/* Parse body (len bytes, body[len] == '\0') as JSON. NULL with *p filled when it is not exactly one JSON
 * value (400), or when memory ran out while parsing (500). The caller deletes the result. */
cJSON *pd_validate_parse(const char *body, size_t len, pd_problem *p);

/* One prediction query object; prefix is prepended to field names ("queries[3]." or ""). */
pd_status pd_validate_query(const cJSON *obj, const char *prefix, pd_query *q, pd_problem *p);

/* {"queries": [ ... ]}: the array (borrowed from root) and its size, or NULL with *p filled. */
const cJSON *pd_validate_batch(const cJSON *root, size_t *n, pd_problem *p);

/* A map precompute request (POST /v1/maps). */
pd_status pd_validate_map_request(const cJSON *root, pd_map_request *m, pd_problem *p);

/* The model a query asks for, once its substrate is known: q->method resolved (-1: default_method) and
 * q->failure_strain checked against it. Erosion deletes at the substrate's failure strain (substrate_failure
 * _strain), so a given one must be that (else PD_EINVAL, 422 naming prefix "failure_strain"); ALE has no
 * element deletion, so a given one is where its regularised damage starts (the caller's key: core/solve.h
 * pd_solve_key_set_damage). */
pd_status pd_validate_model(pd_query *q, int default_method, double substrate_failure_strain, const char *prefix,
                            pd_problem *p);

/* "ale" or "erosion" at v (a JSON string) into *method; PD_EINVAL with *p filled (422 naming field). */
pd_status pd_validate_method(const cJSON *v, const char *prefix, const char *field, int *method, pd_problem *p);

/* A query-string method ("ale", "erosion"); NULL text leaves *method as it is. PD_EINVAL: 422 naming
 * "method". */
pd_status pd_validate_method_arg(const char *text, int *method, pd_problem *p);

/* A query-string number: strict decimal, finite, in [lo, hi]. */
pd_status pd_validate_number_arg(const char *name, const char *text, double lo, double hi, double *out, pd_problem *p);

/* The building blocks, for other strict validators (powder.c). prefix is prepended to field ("psd.").
 * Each returns PD_OK, or PD_EINVAL with *p filled (status 422; pd_validate_fail: the status given). */
pd_status pd_validate_fail(pd_problem *p, unsigned status, const char *prefix, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
/* Every member of obj is one of known (NULL-terminated) and appears once. */
pd_status pd_validate_members(const cJSON *obj, const char *prefix, const char *const *known, pd_problem *p);
/* A finite number in [lo, hi] ((lo, hi] when lo_open). */
pd_status pd_validate_number(const cJSON *v, const char *prefix, const char *field, double lo, double hi, int lo_open,
                             double *out, pd_problem *p);
/* An identifier: 1..n-1 letters, digits, '_' or '-'. */
pd_status pd_validate_id(const cJSON *v, const char *prefix, const char *field, char *dst, size_t n, pd_problem *p);
const char *pd_validate_type_name(const cJSON *v);

#endif
