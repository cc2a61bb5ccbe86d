/* powder.h — predictions for a powder and spray settings (issue 6, API part): "psd" in place of
 * diameter_um, "process" in place of velocity_m_s, "spray" for the dose. A query becomes several
 * (diameter, velocity) points — the nodes of the size distribution (psd.h) at the velocities the nozzle
 * model gives them (nozzle.h) — each looked up in the cache / interpolated like a point query; the
 * missing ones are queued together as one interactive job on the existing pool (single-flight with
 * every other query), and the answer integrates eta -> P over the distribution (coverage.h).
 * docs/service.md "Powders and spray settings". */
#ifndef PD_POWDER_H
#define PD_POWDER_H
#include <cjson/cJSON.h>
#include "cache.h"
#include "http.h"
#include "validate.h"
#include "polydep/nozzle.h"
#include "polydep/psd.h"

struct pd_server;

#define PD_POWDER_NODES_DEFAULT 5 /* odd: the middle node is the mass median D50 */
#define PD_POWDER_NODES_MAX 16

typedef enum pd_powder_size {
    PD_POWDER_ONE_SIZE,  /* diameter_um */
    PD_POWDER_QUANTILES, /* psd {d10_um, d50_um, d90_um} */
    PD_POWDER_GSD,       /* psd {d50_um, gsd} */
    PD_POWDER_PAPER      /* psd {powder: "Sn" | "Cu"}: the paper's Table 1 */
} pd_powder_size;

/* A validated powder query: the base query and the three objects, SI-free (units as in the API). */
typedef struct pd_powder_query {
    pd_query q;
    pd_powder_size size;
    double d10_um, d50_um, d90_um, gsd;
    char powder[8];
    int nodes;
    /* process (q.has_process): defaults are the paper's LPCS settings */
    char gas[16], nozzle[32];
    double pressure_mpa, temperature_c, standoff_mm;
    /* spray (q.has_spray): defaults are pd_spray_default's */
    double feed_g_min, traverse_mm_s, spot_width_mm;
    int passes;
} pd_powder_query;

/* Check the psd, process and spray members of obj (the base query q already validated by
 * pd_validate_query); prefix as there. PD_OK, or PD_EINVAL with *p naming the field ("psd.d90_um"). Pure. */
pd_status pd_powder_validate(const cJSON *obj, const char *prefix, const pd_query *q, pd_powder_query *pq,
                             pd_problem *p);

/* The size distribution of pq (one size, D50 + gsd, D10/D50/D90, or a Table 1 powder); fit and paper_rho_kg_m3
 * (the Table 1 powder's density) may be NULL and are set only where they apply. */
pd_status pd_powder_psd(const pd_powder_query *pq, pd_psd *psd, pd_psd_fit_info *fit, double *paper_rho_kg_m3,
                        pd_error *err);

/* The "process" object alone (maps.c): PD_OK, or PD_EINVAL with *p naming "PREFIXprocess.FIELD". */
pd_status pd_powder_process_validate(const cJSON *v, const char *prefix, pd_powder_query *pq, pd_problem *p);
/* The nozzle model for pq's process at one (density, diameter), through the server's nozzle memo. */
pd_status pd_powder_nozzle(struct pd_server *srv, const pd_powder_query *pq, double rho_kg_m3, double d_m,
                           pd_nozzle_result *out, pd_error *err);
/* A canonical text of pq's process settings (memo keys, job specs); snprintf's return. */
int pd_powder_process_tag(const pd_powder_query *pq, char *buf, size_t n);
/* The settings members of a "process" block (gas, pressure, temperature, nozzle, stand-off) into pr. */
void pd_powder_process_settings_json(cJSON *pr, const pd_powder_query *pq);

/* POST /v1/predict for a query with psd/process/spray (obj: the request body, q: its base query). */
enum MHD_Result pd_powder_post(pd_request *req, const cJSON *obj, const pd_query *q);

/* One item of POST /v1/predict/batch: the answer with "status" 200, or a problem; or NULL with the points to
 * solve in keys[0..*n_keys) (at most PD_POWDER_NODES_MAX), which the batch's one job takes. c is the caller's
 * cache connection. */
cJSON *pd_powder_batch_item(struct pd_server *srv, pd_cache *c, const cJSON *obj, const pd_query *q, const char *prefix,
                            pd_cache_key *keys, size_t *n_keys);

/* The rendered answer of a finished powder job, from the cache; NULL if a point is missing. */
cJSON *pd_powder_job_result(struct pd_server *srv, pd_cache *c, const char *spec_json);
/* The answer to one powder query (a request body's object) from the cache, as a finished job gives it; NULL if
 * a point is missing. */
cJSON *pd_powder_query_result(struct pd_server *srv, pd_cache *c, const cJSON *obj);

#endif
