/* http.c — libmicrohttpd glue: body collection with a limit, responses, problem documents, logging.
 *
 * MHD calls the access handler once after the headers, once per body piece and once at the end
 * (research/service.md 1.2). We collect the body ourselves (JSON, not form data, so no PostProcessor),
 * stop copying past the limit and answer 413 at the end, and dispatch to routes.c only when the whole
 * request is in. Handlers never block: a solve goes to the worker pool. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>
#include "http.h"
#include "routes.h"
#include "server.h"

/* Bytes past the body limit read and discarded before the connection is closed (see pd_http_access). */
#define PD_HTTP_DISCARD_MAX (1024u * 1024u)

double pd_monotonic_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

enum MHD_Result pd_http_send(pd_request *req, unsigned status, const char *content_type, const char *body, size_t len)
{
    struct MHD_Response *resp = MHD_create_response_from_buffer(len, (void *)body, MHD_RESPMEM_MUST_COPY);
    if (!resp) return MHD_NO;
    MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, content_type);
    MHD_add_response_header(resp, "Cache-Control", req->cache_control ? req->cache_control : "no-store");
    if (req->location[0]) MHD_add_response_header(resp, MHD_HTTP_HEADER_LOCATION, req->location);
    if (req->retry_after[0]) MHD_add_response_header(resp, MHD_HTTP_HEADER_RETRY_AFTER, req->retry_after);
    if (req->www_authenticate)
        MHD_add_response_header(resp, MHD_HTTP_HEADER_WWW_AUTHENTICATE, "Bearer realm=\"polydep\"");
    if (!req->status) /* once per request, when its answer is queued (deterministic for clients) */
        pd_metrics_request(&req->srv->metrics, pd_metrics_route(req->method, req->url), status,
                           pd_monotonic_s() - req->start_s);
    req->status = status;
    enum MHD_Result r = MHD_queue_response(req->conn, status, resp);
    MHD_destroy_response(resp);
    return r;
}

enum MHD_Result pd_http_send_json(pd_request *req, unsigned status, cJSON *json)
{
    char *text = json ? cJSON_PrintUnformatted(json) : NULL;
    cJSON_Delete(json);
    if (!text) {
        static const char oom[] = "{\"type\":\"about:blank\",\"title\":\"Internal Server Error\","
                                  "\"status\":500,\"detail\":\"out of memory\"}";
        return pd_http_send(req, 500, "application/problem+json", oom, sizeof oom - 1);
    }
    enum MHD_Result r = pd_http_send(req, status, "application/json", text, strlen(text));
    cJSON_free(text);
    return r;
}

static const char *status_title(unsigned status)
{
    switch (status) {
    case 400:
        return "Bad Request";
    case 401:
        return "Unauthorized";
    case 403:
        return "Forbidden";
    case 404:
        return "Not Found";
    case 405:
        return "Method Not Allowed";
    case 409:
        return "Conflict";
    case 413:
        return "Content Too Large";
    case 415:
        return "Unsupported Media Type";
    case 422:
        return "Unprocessable Content";
    case 429:
        return "Too Many Requests";
    case 500:
        return "Internal Server Error";
    case 503:
        return "Service Unavailable";
    default:
        return "Error";
    }
}

enum MHD_Result pd_http_problem(pd_request *req, unsigned status, const char *title, const char *field,
                                const char *detail)
{
    cJSON *p = cJSON_CreateObject();
    if (p) {
        cJSON_AddStringToObject(p, "type", "about:blank");
        cJSON_AddStringToObject(p, "title", title ? title : status_title(status));
        cJSON_AddNumberToObject(p, "status", status);
        if (detail) cJSON_AddStringToObject(p, "detail", detail);
        if (field) cJSON_AddStringToObject(p, "field", field);
        if (req->url) cJSON_AddStringToObject(p, "instance", req->url);
    }
    char *text = p ? cJSON_PrintUnformatted(p) : NULL;
    cJSON_Delete(p);
    if (!text) return pd_http_send(req, status, "application/problem+json", "{}", 2);
    enum MHD_Result r = pd_http_send(req, status, "application/problem+json", text, strlen(text));
    cJSON_free(text);
    return r;
}

int pd_http_is_json(pd_request *req)
{
    const char *ct = MHD_lookup_connection_value(req->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE);
    if (!ct) return 0;
    while (*ct == ' ')
        ct++;
    size_t n = strlen("application/json");
    return strncasecmp(ct, "application/json", n) == 0 && (ct[n] == '\0' || ct[n] == ';' || ct[n] == ' ');
}

const char *pd_http_arg(pd_request *req, const char *name)
{
    return MHD_lookup_connection_value(req->conn, MHD_GET_ARGUMENT_KIND, name);
}

typedef struct {
    const char *const *allowed;
    const char *bad;
    const char *seen[8];
    int n_seen;
} args_walk;

static enum MHD_Result check_arg(void *cls, enum MHD_ValueKind kind, const char *key, const char *value)
{
    args_walk *w = cls;
    (void)kind;
    (void)value;
    int ok = 0;
    for (int i = 0; w->allowed[i]; i++)
        if (strcmp(key, w->allowed[i]) == 0) ok = 1;
    for (int i = 0; ok && i < w->n_seen; i++)
        if (strcmp(key, w->seen[i]) == 0) ok = 0;
    if (!ok || w->n_seen == 8) {
        w->bad = key;
        return MHD_NO;
    }
    w->seen[w->n_seen++] = key;
    return MHD_YES;
}

int pd_http_args_check(pd_request *req, const char *const *allowed, const char **bad_name)
{
    args_walk w = {allowed, NULL, {0}, 0};
    MHD_get_connection_values(req->conn, MHD_GET_ARGUMENT_KIND, check_arg, &w);
    *bad_name = w.bad;
    return w.bad ? -1 : 0;
}

enum MHD_Result pd_http_access(void *cls, struct MHD_Connection *conn, const char *url, const char *method,
                               const char *version, const char *upload_data, size_t *upload_data_size, void **req_cls)
{
    pd_server *srv = cls;
    pd_request *req = *req_cls;
    (void)version;
    if (!req) { /* first call: headers only */
        req = calloc(1, sizeof *req);
        if (!req) return MHD_NO;
        req->srv = srv;
        req->conn = conn;
        req->method = method;
        req->url = url;
        req->start_s = pd_monotonic_s();
        *req_cls = req;
        /* A declared length past the limit gets its 413 now, before any of the body is read; MHD then
         * closes the connection instead of reading the rest (issue 8: endless bodies). */
        const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
        if (cl && strtoull(cl, NULL, 10) > srv->cfg.body_limit) {
            char detail[128];
            req->body_too_large = 1;
            snprintf(detail, sizeof detail, "request body exceeds the limit of %u bytes", srv->cfg.body_limit);
            return pd_http_problem(req, 413, NULL, "body", detail);
        }
        return MHD_YES;
    }
    if (*upload_data_size) { /* a body piece */
        size_t n = *upload_data_size;
        *upload_data_size = 0;
        if (req->body_too_large || req->body_len + n > srv->cfg.body_limit) {
            if (!req->body_too_large) {
                req->body_too_large = 1;
                free(req->body);
                req->body = NULL;
                req->body_len = 0;
            }
            /* body_len now counts discarded bytes: a body without a length (chunked) that goes on past
             * the limit by more than PD_HTTP_DISCARD_MAX is cut off by closing the connection. */
            req->body_len += n;
            return req->body_len > PD_HTTP_DISCARD_MAX ? MHD_NO : MHD_YES;
        }
        char *grown = realloc(req->body, req->body_len + n + 1);
        if (!grown) return MHD_NO;
        memcpy(grown + req->body_len, upload_data, n);
        req->body = grown;
        req->body_len += n;
        req->body[req->body_len] = '\0';
        return MHD_YES;
    }
    if (req->on_resume) { /* resumed after a suspend: answer now */
        enum MHD_Result (*fn)(pd_request *) = req->on_resume;
        req->on_resume = NULL;
        return fn(req);
    }
    if (req->status) return MHD_YES; /* already answered */
    if (req->body_too_large) {
        char detail[128];
        snprintf(detail, sizeof detail, "request body exceeds the limit of %u bytes", srv->cfg.body_limit);
        return pd_http_problem(req, 413, NULL, "body", detail);
    }
    return pd_routes_dispatch(req);
}

void pd_http_completed(void *cls, struct MHD_Connection *conn, void **req_cls, enum MHD_RequestTerminationCode toe)
{
    pd_request *req = *req_cls;
    (void)cls;
    (void)conn;
    if (!req) return;
    double ms = 1e3 * (pd_monotonic_s() - req->start_s);
    if (req->cleanup) req->cleanup(req);
    /* One structured line per request (logfmt), on stderr for the journal. */
    fprintf(stderr, "level=info msg=request method=%s path=\"%s\" status=%u duration_ms=%.3f source=%s%s\n",
            req->method ? req->method : "-", req->url ? req->url : "-", req->status, ms,
            req->source ? req->source : "-", toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? "" : " aborted=1");
    free(req->body);
    free(req);
    *req_cls = NULL;
}
