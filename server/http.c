/* http.c — libmicrohttpd glue: body collection with a limit, responses, problem documents, logging.
 *
 * MHD calls the access handler once after the headers, once per body piece and once at the end
 * (the libmicrohttpd manual, MHD_AccessHandlerCallback). We collect the body ourselves (JSON, not form data, so no
 * PostProcessor), stop copying past the limit and answer 413 at the end, and dispatch to routes.c only when the whole
 * request is in. Handlers never block: a solve goes to the worker pool. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>
#include "clock.h"
#include "budget.h"
#include "http.h"
#include "logfmt.h"

/* Bytes past the body limit read and discarded before the 413 (see pd_http_access): a client that sends its
 * whole body before reading gets the answer instead of a reset; longer bodies are cut off at once. */
#define PD_HTTP_DISCARD_MAX (4u * 1024u * 1024u)

/* The pool's waiter callbacks (waiter.h). The daemon runs with MHD_ALLOW_SUSPEND_RESUME; MHD_resume_connection
 * may be called from any thread, and the pool wakes without holding its own lock, so it never inverts lock
 * order with libmicrohttpd's. */
static void waiter_suspend(void *conn)
{
    MHD_suspend_connection(conn);
}

static void waiter_wake(void *conn)
{
    MHD_resume_connection(conn);
}

pd_waiter *pd_http_waiter(pd_request *req, pd_waiter *w)
{
    w->suspend = waiter_suspend;
    w->wake = waiter_wake;
    w->ctx = req->conn;
    return w;
}

enum MHD_Result pd_http_send(pd_request *req, unsigned status, const char *content_type, const char *body, size_t len)
{
    struct MHD_Response *resp = MHD_create_response_from_buffer(len, (void *)body, MHD_RESPMEM_MUST_COPY);
    if (!resp) return MHD_NO;
    if (req->close_conn) MHD_add_response_header(resp, MHD_HTTP_HEADER_CONNECTION, "close");
    MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, content_type);
    MHD_add_response_header(resp, "Cache-Control", req->cache_control ? req->cache_control : "no-store");
    if (req->location[0]) MHD_add_response_header(resp, MHD_HTTP_HEADER_LOCATION, req->location);
    if (req->retry_after[0]) MHD_add_response_header(resp, MHD_HTTP_HEADER_RETRY_AFTER, req->retry_after);
    if (req->allow[0]) MHD_add_response_header(resp, MHD_HTTP_HEADER_ALLOW, req->allow);
    if (req->www_authenticate)
        MHD_add_response_header(resp, MHD_HTTP_HEADER_WWW_AUTHENTICATE, "Bearer realm=\"polydep\"");
    if (!req->status) /* once per request, when its answer is queued (deterministic for clients) */
        pd_metrics_request(req->site->metrics, pd_metrics_route(req->method, req->url), status,
                           pd_clock_monotonic_s() - req->start_s);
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

const char *pd_http_status_title(unsigned status)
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
    case 414:
        return "URI Too Long";
    case 415:
        return "Unsupported Media Type";
    case 422:
        return "Unprocessable Content";
    case 429:
        return "Too Many Requests";
    case 500:
        return "Internal Server Error";
    case 501:
        return "Not Implemented";
    case 503:
        return "Service Unavailable";
    case 507:
        return "Insufficient Storage";
    default:
        return "Error";
    }
}

/* A string member from text that may echo the client (a member name, the path): invalid UTF-8 becomes
 * U+FFFD, so the document stays JSON (RFC 8259 8.1). */
static void add_text(cJSON *o, const char *name, const char *text)
{
    char *clean = pd_utf8_sanitize(text);
    if (clean) cJSON_AddStringToObject(o, name, clean);
    free(clean);
}

enum MHD_Result pd_http_problem(pd_request *req, unsigned status, const char *title, const char *field,
                                const char *detail)
{
    double retry_s = 0;
    if (pd_budget_refused(&retry_s)) status = 429; /* whatever failed, it failed because the budget was spent */
    if (status == 429 && !req->retry_after[0])
        snprintf(req->retry_after, sizeof req->retry_after, "%d", (int)ceil(retry_s > 1 ? retry_s : 1));
    cJSON *p = cJSON_CreateObject();
    if (p) {
        cJSON_AddStringToObject(p, "type", "about:blank");
        add_text(p, "title", title ? title : pd_http_status_title(status));
        cJSON_AddNumberToObject(p, "status", status);
        if (detail) add_text(p, "detail", detail);
        if (field) add_text(p, "field", field);
        if (req->url) add_text(p, "instance", req->url);
    }
    char *text = p ? cJSON_PrintUnformatted(p) : NULL;
    cJSON_Delete(p);
    if (!text) { /* out of memory: a minimal document that still is one */
        char min[160];
        int n = snprintf(min, sizeof min, "{\"type\":\"about:blank\",\"title\":\"%s\",\"status\":%u}",
                         pd_http_status_title(status), status);
        return pd_http_send(req, status, "application/problem+json", min, (size_t)n);
    }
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

pd_status pd_http_args_check(pd_request *req, const char *const *allowed, const char **bad_name)
{
    args_walk w = {allowed, NULL, {0}, 0};
    MHD_get_connection_values(req->conn, MHD_GET_ARGUMENT_KIND, check_arg, &w);
    *bad_name = w.bad;
    return w.bad ? PD_EINVAL : PD_OK;
}

/* The body limit of a route: a batch carries up to PD_BATCH_MAX queries, everything else one document. */
static unsigned body_limit_for(const pd_http_site *site, const char *url)
{
    return strcmp(url, "/v1/predict/batch") == 0 ? site->batch_body_limit : site->body_limit;
}

void *pd_http_uri_log(void *cls, const char *uri, struct MHD_Connection *conn)
{
    pd_request *req = calloc(1, sizeof *req);
    (void)cls;
    (void)conn;
    if (!req) return NULL; /* pd_http_access allocates it then */
    req->start_s = pd_clock_monotonic_s();
    /* %00 decodes to a NUL that would cut the path or a value short ("/healthz%00x" is "/healthz"). */
    req->uri_nul = strstr(uri, "%00") != NULL;
    char *q = strchr(uri, '?');
    if (q) {
        int n = 1;
        for (const char *c = q + 1; *c; c++)
            n += *c == '&';
        if (n > PD_HTTP_ARGS_MAX) {
            /* libmicrohttpd parses the arguments out of this buffer (its own read buffer, writable) after
             * this callback returns: ending the query here leaves it nothing to parse, so the connection's
             * memory is not exhausted and pd_http_access can answer 414. */
            req->uri_args = n;
            q[1] = '\0';
        }
    }
    return req;
}

typedef struct framing {
    int n_length, n_coding, bad_name, bad_length;
    const char *coding;
} framing;

static enum MHD_Result framing_header(void *cls, enum MHD_ValueKind kind, const char *key, const char *value)
{
    framing *f = cls;
    (void)kind;
    if (!key[0] || strpbrk(key, " \t")) f->bad_name = 1; /* "Transfer-Encoding : chunked" */
    if (strcasecmp(key, MHD_HTTP_HEADER_CONTENT_LENGTH) == 0) {
        f->n_length++;
        if (!value || !value[0] || value[strspn(value, "0123456789")]) f->bad_length = 1;
    }
    if (strcasecmp(key, MHD_HTTP_HEADER_TRANSFER_ENCODING) == 0) {
        f->n_coding++;
        f->coding = value;
    }
    return MHD_YES;
}

/* RFC 9112 section 6: message framing that a proxy in front could read differently from libmicrohttpd
 * (request smuggling). 0 when fine, else the status to answer (and close with) and a detail. */
static unsigned framing_check(struct MHD_Connection *conn, const char **detail)
{
    framing f = {0, 0, 0, 0, NULL};
    MHD_get_connection_values(conn, MHD_HEADER_KIND, framing_header, &f);
    if (f.bad_name) return *detail = "a header name is empty or holds white space (RFC 9112 5.1)", 400;
    if (f.n_length > 1) return *detail = "more than one Content-Length header (RFC 9112 6.3)", 400;
    if (f.bad_length) return *detail = "Content-Length is not a decimal number (RFC 9112 6.3)", 400;
    if (f.n_coding && f.n_length)
        return *detail = "both Transfer-Encoding and Content-Length are given (RFC 9112 6.1)", 400;
    if (f.n_coding > 1) return *detail = "more than one Transfer-Encoding header; only chunked is supported", 501;
    if (f.n_coding) {
        const char *v = f.coding ? f.coding + strspn(f.coding, " \t") : "";
        size_t len = strlen(v);
        while (len && (v[len - 1] == ' ' || v[len - 1] == '\t'))
            len--;
        if (len != strlen("chunked") || strncasecmp(v, "chunked", len) != 0)
            return *detail = "Transfer-Encoding other than chunked is not supported (RFC 9112 6.1)", 501;
    }
    return 0;
}

enum MHD_Result pd_http_access(void *cls, struct MHD_Connection *conn, const char *url, const char *method,
                               const char *version, const char *upload_data, size_t *upload_data_size, void **req_cls)
{
    const pd_http_site *site = cls;
    pd_request *req = *req_cls;
    (void)version;
    if (!req || !req->conn) { /* first call: headers only (req comes from pd_http_uri_log, if it could) */
        if (!req) {
            req = calloc(1, sizeof *req);
            if (!req) return MHD_NO;
            req->start_s = pd_clock_monotonic_s();
        }
        req->srv = site->srv;
        req->site = site;
        req->conn = conn;
        req->method = method;
        req->url = url;
        *req_cls = req;
        const char *detail = NULL;
        unsigned bad = framing_check(conn, &detail);
        if (bad || req->uri_nul || req->uri_args) {
            char msg[96];
            req->close_conn = 1;
            if (bad) return pd_http_problem(req, bad, NULL, NULL, detail);
            if (req->uri_nul) return pd_http_problem(req, 400, NULL, NULL, "the request target holds %00 (a NUL byte)");
            snprintf(msg, sizeof msg, "%d query arguments; at most %d are accepted", req->uri_args, PD_HTTP_ARGS_MAX);
            return pd_http_problem(req, 414, NULL, NULL, msg);
        }
        /* A declared length past the limit: answered 413 and the connection closed. A client that waits
         * for "100 Continue" has sent nothing yet and gets it now; one that sends its body first has its
         * body read and discarded (up to PD_HTTP_DISCARD_MAX) and gets it at the end, so it reads the 413
         * instead of a reset on a half-sent body. Longer bodies are cut off at once (issue 8). */
        const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
        unsigned long long declared = cl ? strtoull(cl, NULL, 10) : 0;
        unsigned limit = body_limit_for(site, url);
        if (declared > limit) {
            const char *expect = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_EXPECT);
            req->body_too_large = 1;
            req->close_conn = 1;
            if (expect || declared > PD_HTTP_DISCARD_MAX) {
                char msg[192];
                snprintf(msg, sizeof msg, "request body exceeds the limit of %u bytes on %.96s", limit, url);
                return pd_http_problem(req, 413, NULL, "body", msg);
            }
        }
        return MHD_YES;
    }
    if (*upload_data_size) { /* a body piece */
        size_t n = *upload_data_size;
        *upload_data_size = 0;
        if (req->body_too_large || req->body_len + n > body_limit_for(site, req->url)) {
            if (!req->body_too_large) {
                req->body_too_large = 1;
                req->close_conn = 1;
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
    enum MHD_Result r;
    if (req->on_resume) { /* resumed after a suspend: answer now */
        enum MHD_Result (*fn)(pd_request *) = req->on_resume;
        req->on_resume = NULL;
        pd_budget_scope_enter(site->budget, conn);
        r = fn(req);
        pd_budget_scope_leave();
        return r;
    }
    if (req->status) return MHD_YES; /* already answered */
    if (req->body_too_large) {
        char detail[192];
        req->close_conn = 1;
        snprintf(detail, sizeof detail, "request body exceeds the limit of %u bytes on %.96s",
                 body_limit_for(site, req->url), req->url);
        return pd_http_problem(req, 413, NULL, "body", detail);
    }
    pd_budget_scope_enter(site->budget, conn);
    r = site->dispatch(req);
    pd_budget_scope_leave();
    return r;
}

void pd_http_completed(void *cls, struct MHD_Connection *conn, void **req_cls, enum MHD_RequestTerminationCode toe)
{
    pd_request *req = *req_cls;
    (void)cls;
    (void)conn;
    if (!req) return;
    double ms = 1e3 * (pd_clock_monotonic_s() - req->start_s);
    if (req->cleanup) req->cleanup(req);
    /* One structured line per request (logfmt), on stderr for the journal; every value quoted and escaped
     * (a path is the client's text: "/nope%0alevel=error" must not start a line of its own). */
    char m[40], u[600], src[40];
    fprintf(stderr, "level=info msg=request method=%s path=%s status=%u duration_ms=%.3f source=%s%s\n",
            pd_logfmt_quote(m, sizeof m, req->method), pd_logfmt_quote(u, sizeof u, req->url), req->status, ms,
            pd_logfmt_quote(src, sizeof src, req->source),
            toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? "" : " aborted=1");
    free(req->body);
    free(req);
    *req_cls = NULL;
}
