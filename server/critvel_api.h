/* critvel_api.h — POST /v1/critical-velocity and GET /v1/window/{substrate}: the impact velocity at which
 * eta first reaches the substrate's threshold, and the window of deposition over diameter, found by the
 * lowest-crossing search of include/polydep/critvel.h over eta(v) from the cache and map interpolation
 * (docs/critical-velocity.md sec. 5). Where eta(v) is missing, POST in mode auto queues the solves it needs
 * as one job and answers 202 + Location: /v1/jobs/{id}; mode cached answers 404 naming what to precompute. */
#ifndef PD_CRITVEL_API_H
#define PD_CRITVEL_API_H
#include "http.h"

enum MHD_Result pd_critvel_post(pd_request *req);
enum MHD_Result pd_window_get(pd_request *req);

#endif
