/* http.h — the glue between libmicrohttpd and polydepd's routes: request bodies with a size limit,
 * JSON and RFC 9457 problem responses, one structured log line per request. */
#ifndef PD_HTTP_H
#define PD_HTTP_H
#include <stddef.h>
#include <cjson/cJSON.h>
#include <microhttpd.h>

struct pd_server;

/* One request, alive from its first header callback until MHD reports it completed. */
typedef struct pd_request {
    struct pd_server *srv;
    struct MHD_Connection *conn;
    const char *method; /* owned by MHD */
    const char *url;    /* owned by MHD */
    char *body;         /* NUL-terminated; NULL when the request had none */
    size_t body_len;
    int body_too_large; /* the body passed the configured limit; it was discarded */
    double start_s;     /* monotonic clock at the first callback */
    unsigned status;    /* status queued, for the log line */
    const char *source; /* "cache", "interpolated", "solver", ... for the log line; may stay NULL */
} pd_request;

/* Queue a response with this body (copied), content type and status. Returns an MHD result. */
enum MHD_Result pd_http_send(pd_request *req, unsigned status, const char *content_type,
                             const char *body, size_t len);

/* Queue a JSON response; takes ownership of json (deleted). */
enum MHD_Result pd_http_send_json(pd_request *req, unsigned status, cJSON *json);

/* Queue an application/problem+json response (RFC 9457). field names the offending input ("diameter_um",
 * "body"), or NULL. detail says what was expected and what came. */
enum MHD_Result pd_http_problem(pd_request *req, unsigned status, const char *title, const char *field,
                                const char *detail);

/* The MHD callbacks, for pd_server_start. */
enum MHD_Result pd_http_access(void *cls, struct MHD_Connection *conn, const char *url,
                               const char *method, const char *version, const char *upload_data,
                               size_t *upload_data_size, void **req_cls);
void pd_http_completed(void *cls, struct MHD_Connection *conn, void **req_cls,
                       enum MHD_RequestTerminationCode toe);

double pd_monotonic_s(void);

#endif
