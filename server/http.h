/* http.h — the glue between libmicrohttpd and polydepd's routes: request bodies with a size limit,
 * JSON and RFC 9457 problem responses, one structured log line per request. */
#ifndef PD_HTTP_H
#define PD_HTTP_H
#include <stddef.h>
#include <cjson/cJSON.h>
#include <microhttpd.h>
#include "budget.h"
#include "metrics.h"
#include "waiter.h"

struct pd_server;
struct pd_request;

/* What the HTTP layer needs of the daemon, filled by the life cycle (server.c) and handed to libmicrohttpd as
 * the closure of its callbacks: where an answer is counted, the per-client budget, the body limits and the
 * handler of a complete request. */
typedef struct pd_http_site {
    struct pd_server *srv;     /* handed on to the handlers as pd_request.srv */
    pd_metrics *metrics;       /* every answer counted once (pd_metrics_request) */
    pd_budget *budget;         /* the handlers run inside the client's budget scope (budget.h) */
    unsigned body_limit;       /* request body limit in bytes */
    unsigned batch_body_limit; /* POST /v1/predict/batch's */
    enum MHD_Result (*dispatch)(struct pd_request *req);
} pd_http_site;

/* One request, alive from its first header callback until MHD reports it completed. */
typedef struct pd_request {
    struct pd_server *srv;
    const pd_http_site *site;
    struct MHD_Connection *conn;
    const char *method; /* owned by MHD */
    const char *url;    /* owned by MHD */
    char *body;         /* NUL-terminated; NULL when the request had none */
    size_t body_len;
    int body_too_large; /* the body passed the configured limit; it was discarded */
    int close_conn;     /* answer with Connection: close (refused framing, 413, 414) */
    int uri_nul;        /* the raw request target holds %00 (seen by pd_http_uri_log) */
    int uri_args;       /* query arguments counted in the raw target when over PD_HTTP_ARGS_MAX, else 0 */
    double start_s;     /* monotonic clock at the first callback */
    unsigned status;    /* status queued, for the log line */
    const char *source; /* "cache", "interpolated", "solver", ... for the log line; may stay NULL */
    /* Extra response headers, added by pd_http_send when set. */
    char location[128];
    char retry_after[16];
    char allow[64];            /* Allow of a 405 (RFC 9110 sec. 10.2.1) */
    int www_authenticate;      /* add WWW-Authenticate: Bearer */
    const char *cache_control; /* Cache-Control of the answer; NULL: no-store (deploy/nginx.conf caches the rest) */
    /* A handler that suspended the connection sets on_resume; MHD calls back after the resume and
     * on_resume queues the answer. cleanup (may be NULL) runs when the request ends, answered or not. */
    enum MHD_Result (*on_resume)(struct pd_request *req);
    void (*cleanup)(struct pd_request *req);
    void *ctx;
} pd_request;

/* Queue a response with this body (copied), content type and status. Returns an MHD result. */
enum MHD_Result pd_http_send(pd_request *req, unsigned status, const char *content_type, const char *body, size_t len);

/* Queue a JSON response; takes ownership of json (deleted). */
enum MHD_Result pd_http_send_json(pd_request *req, unsigned status, cJSON *json);

/* Queue an application/problem+json response (RFC 9457) of type about:blank, whose title is the status
 * phrase (pd_http_status_title) when title is NULL. field names the offending input ("diameter_um",
 * "body"), or NULL. detail says what was expected and what came. */
enum MHD_Result pd_http_problem(pd_request *req, unsigned status, const char *title, const char *field,
                                const char *detail);

/* The RFC 9110 reason phrase of an HTTP status ("Unprocessable Content"); "Error" for one we never send. */
const char *pd_http_status_title(unsigned status);

/* Query arguments accepted at most (no route takes more than a dozen); more get 414 before MHD parses
 * them (libmicrohttpd 0.9.75 runs out of connection memory at ~960 and then holds the connection). */
#define PD_HTTP_ARGS_MAX 64

/* The MHD callbacks, for pd_server_start, each with a pd_http_site as cls. pd_http_uri_log
 * (MHD_OPTION_URI_LOG_CALLBACK) sees the raw request target before libmicrohttpd decodes it and creates the pd_request.
 */
void *pd_http_uri_log(void *cls, const char *uri, struct MHD_Connection *conn);
enum MHD_Result pd_http_access(void *cls, struct MHD_Connection *conn, const char *url, const char *method,
                               const char *version, const char *upload_data, size_t *upload_data_size, void **req_cls);
void pd_http_completed(void *cls, struct MHD_Connection *conn, void **req_cls, enum MHD_RequestTerminationCode toe);

/* 1 when the request's Content-Type is application/json (parameters such as charset allowed). */
int pd_http_is_json(pd_request *req);

/* The value of query-string argument name, or NULL. */
const char *pd_http_arg(pd_request *req, const char *name);
/* PD_OK when every query-string argument is in allowed (NULL-terminated) and given once; else PD_EINVAL with
 * *bad_name set (static storage per request is not needed: it points into MHD's copy). */
pd_status pd_http_args_check(pd_request *req, const char *const *allowed, const char **bad_name);

/* w made the pool's handle on req (waiter.h): its suspend and wake suspend and resume req's connection; the
 * handler sets req->on_resume first, which answers once the connection is resumed. Returns w. */
pd_waiter *pd_http_waiter(pd_request *req, pd_waiter *w);

#endif
