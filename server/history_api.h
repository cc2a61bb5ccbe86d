/* history_api.h — GET /v1/results/{id}/history: the stored energy history and final crater profile of one
 * solved result (cache.h history_json), as JSON or CSV (?format=csv or Accept: text/csv; ?part=energy|crater
 * picks the CSV's table). {id} is the result_id a predict answer carries (pd_cache_result_id). 404 for an
 * unknown id and for a result solved before histories were stored. docs/service.md "Result histories". */
#ifndef PD_HISTORY_API_H
#define PD_HISTORY_API_H
#include "http.h"

enum MHD_Result pd_history_get(pd_request *req);

#endif
