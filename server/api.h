/* api.h — the smaller route handlers: jobs, materials, metrics, the OpenAPI document. */
#ifndef PD_API_H
#define PD_API_H
#include "http.h"

enum MHD_Result pd_api_job_get(pd_request *req);    /* GET /v1/jobs/{id} */
enum MHD_Result pd_api_job_delete(pd_request *req); /* DELETE /v1/jobs/{id} */
enum MHD_Result pd_api_materials(pd_request *req);  /* GET /v1/materials */
enum MHD_Result pd_api_material(pd_request *req);   /* GET /v1/materials/{id} */
enum MHD_Result pd_api_metrics(pd_request *req);    /* GET /metrics */
enum MHD_Result pd_api_openapi(pd_request *req);    /* GET /openapi.json */

#endif
