/* powder.h — the powder members of a prediction query (issue 6, API part): "psd" in place of diameter_um,
 * "process" in place of velocity_m_s, "spray" for the dose, validated into a pd_powder_query (core/query.h);
 * and the nozzle model that turns the process settings into impact velocities, memoised on the server. The
 * plan of such a query (nodes, keys, lookups) is core/plan.h's, its document core/render.h's, its route
 * predict.c's. docs/service.md "Powders and spray settings". */
#ifndef PD_POWDER_H
#define PD_POWDER_H
#include <cjson/cJSON.h>
#include "query.h"
#include "validate.h"
#include "polydep/nozzle.h"

struct pd_server;

/* Check the psd, process and spray members of obj (the base query q already validated by
 * pd_validate_query); prefix as there. PD_OK, or PD_EINVAL with *p naming the field ("psd.d90_um"). Pure. */
pd_status pd_powder_validate(const cJSON *obj, const char *prefix, const pd_query *q, pd_powder_query *pq,
                             pd_problem *p);

/* The "process" object alone (maps.c): PD_OK, or PD_EINVAL with *p naming "PREFIXprocess.FIELD". */
pd_status pd_powder_process_validate(const cJSON *v, const char *prefix, pd_powder_query *pq, pd_problem *p);

/* pd_nozzle_solve through the server's memo (server: a struct pd_server *; a plan's pd_plan_nozzle_fn). A
 * solve not memoised yet is charged to the client's budget (budget.h): PD_ECANCELED when it is spent. */
pd_status pd_powder_nozzle_solve(void *server, const pd_nozzle_input *in, pd_nozzle_result *out, pd_error *err);
/* The nozzle model for pq's process at one (density, diameter), through the server's nozzle memo. */
pd_status pd_powder_nozzle(struct pd_server *srv, const pd_powder_query *pq, double rho_kg_m3, double d_m,
                           pd_nozzle_result *out, pd_error *err);

#endif
