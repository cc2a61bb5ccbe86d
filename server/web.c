/* web.c — serve the page for process engineers: the files under server/web/ are compiled in by
 * schema/embed.sh, so the daemon needs no install path and the page works offline. The page itself talks
 * to the same JSON API as any other client (docs/web.md). */
#include <stdio.h>
#include <string.h>
#include "embedded.h"
#include "web.h"

typedef struct {
    const char *url;  /* request path */
    const char *file; /* embedded path */
    const char *type; /* Content-Type */
} pd_web_asset;

static const pd_web_asset assets[] = {
    {"/", "server/web/index.html", "text/html; charset=utf-8"},
    {"/index.html", "server/web/index.html", "text/html; charset=utf-8"},
    {"/app.js", "server/web/app.js", "text/javascript; charset=utf-8"},
    {"/critvel.js", "server/web/critvel.js", "text/javascript; charset=utf-8"},
    {"/history.js", "server/web/history.js", "text/javascript; charset=utf-8"},
    {"/style.css", "server/web/style.css", "text/css; charset=utf-8"},
};

/* A weak validator from the content: FNV-1a over the bytes. The files change only with the binary. */
static void etag_of(const pd_embedded_file *f, char *out, size_t cap)
{
    unsigned long long h = 1469598103934665603ULL;
    for (size_t i = 0; i < f->size; i++) {
        h ^= f->data[i];
        h *= 1099511628211ULL;
    }
    snprintf(out, cap, "\"%016llx\"", h);
}

enum MHD_Result pd_web_get(pd_request *req)
{
    const pd_web_asset *a = NULL;
    for (size_t i = 0; i < sizeof assets / sizeof assets[0]; i++)
        if (strcmp(assets[i].url, req->url) == 0) a = &assets[i];
    const pd_embedded_file *f = a ? pd_embedded_find(a->file) : NULL;
    if (!f) {
        char detail[160];
        snprintf(detail, sizeof detail, "no page at %.120s", req->url);
        return pd_http_problem(req, 404, NULL, NULL, detail);
    }
    char etag[24];
    etag_of(f, etag, sizeof etag);
    const char *inm = MHD_lookup_connection_value(req->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_IF_NONE_MATCH);
    int not_modified = inm && strcmp(inm, etag) == 0;
    /* The embedded bytes live as long as the process: no copy. */
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(not_modified ? 0 : f->size, (void *)f->data, MHD_RESPMEM_PERSISTENT);
    if (!resp) return MHD_NO;
    MHD_add_response_header(resp, MHD_HTTP_HEADER_CONTENT_TYPE, a->type);
    MHD_add_response_header(resp, MHD_HTTP_HEADER_ETAG, etag);
    MHD_add_response_header(resp, MHD_HTTP_HEADER_CACHE_CONTROL, "no-cache");
    MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(resp, "Referrer-Policy", "no-referrer");
    MHD_add_response_header(resp, "Content-Security-Policy",
                            "default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'; "
                            "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'");
    req->status = not_modified ? 304 : 200;
    enum MHD_Result r = MHD_queue_response(req->conn, req->status, resp);
    MHD_destroy_response(resp);
    return r;
}
