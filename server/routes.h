/* routes.h — the HTTP API: one handler per route, dispatched on method and path. */
#ifndef PD_ROUTES_H
#define PD_ROUTES_H
#include "http.h"

/* Answer a fully received request (body collected). Always queues a response or suspends. */
enum MHD_Result pd_routes_dispatch(pd_request *req);

#endif
