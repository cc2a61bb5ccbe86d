/* critvel_api.h — POST /v1/critical-velocity and GET /v1/window/{substrate}: the impact velocity at which
 * eta first reaches the substrate's threshold, and the window of deposition over diameter, found by the
 * lowest-crossing search of include/polydep/critvel.h over eta(v) from the cache and map interpolation
 * (docs/critical-velocity.md sec. 5). No solve is queued: where eta(v) is neither cached nor interpolable
 * the answer says so (404) and names what to precompute. */
#ifndef PD_CRITVEL_API_H
#define PD_CRITVEL_API_H
#include "http.h"

enum MHD_Result pd_critvel_post(pd_request *req);
enum MHD_Result pd_window_get(pd_request *req);

#endif
