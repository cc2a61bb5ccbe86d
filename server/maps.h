/* maps.h — eta maps over density x diameter at one velocity (the paper's Fig. 5): read them from the
 * cache as JSON, CSV or SVG, and start precomputing a grid as a background job. */
#ifndef PD_MAPS_H
#define PD_MAPS_H
#include "cache.h"
#include "http.h"
#include "jobs.h"
#include "powder.h"
#include "validate.h"

struct pd_server;

enum MHD_Result pd_maps_get(pd_request *req);  /* GET /v1/maps/{substrate} */
enum MHD_Result pd_maps_post(pd_request *req); /* POST /v1/maps (bearer token) */

/* The paper's grid for substrate: density 2.95-10.95 g/cm3 (9), diameter 10-50 um (9), 200/300/400 m/s. */
void pd_maps_paper_grid(const char *substrate, pd_map_request *m);

/* polydepd's first start (pd_server_config.first_start): queue the paper's PA6 map at background priority,
 * unless --no-precompute or there is no pa6 material set. */
pd_status pd_maps_first_start(struct pd_server *srv, pd_cache *c, pd_error *err);

/* Queue a map job for m (validated), and (unless --no-finer-precompute or the mesh is fine) the same grid at
 * the next finer mesh level below every other job: its id into finer_id, "" when none was queued. c: the caller's
 * connection. proc: NULL for m's velocities, or the validated process settings (m->has_process) that give each cell its
 * impact velocity (the nozzle model); cells the particle does not reach at PD_VELOCITY_MIN_M_S are not queued.
 * PD_EINVAL when the nozzle model fails or a cell's velocity is above the solver's range (err says which). */
pd_status pd_maps_submit(struct pd_server *srv, pd_cache *c, const pd_map_request *m, const pd_powder_query *proc,
                         char job_id[PD_JOB_ID_LEN + 1], char finer_id[PD_JOB_ID_LEN + 1], size_t *total,
                         pd_error *err);

#endif
