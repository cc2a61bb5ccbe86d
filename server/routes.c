/* routes.c — the HTTP API's route table. Each handler validates its input and answers JSON or a
 * problem document; none blocks on a solve. */
#include <stdio.h>
#include <string.h>
#include "api.h"
#include "critvel_api.h"
#include "db.h"
#include "history_api.h"
#include "maps.h"
#include "predict.h"
#include "polydep/version.h"
#include "routes.h"
#include "server.h"
#include "version.h"
#include "web.h"

typedef enum MHD_Result (*pd_handler)(pd_request *req);

typedef struct {
    const char *method;
    const char *path; /* exact match; prefix 1: path + one non-empty segment ("{id}"); 2: path + "{id}/history" */
    pd_handler fn;
    int prefix;
} pd_route;

static enum MHD_Result get_healthz(pd_request *req)
{
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "status", "ok");
    return pd_http_send_json(req, 200, j);
}

static enum MHD_Result get_readyz(pd_request *req)
{
    /* ready: started and the storage probes pass (health.h); the answer never waits on SQLite */
    char why[512] = "";
    int started = atomic_load(&req->srv->ready);
    int storage = pd_health_ok(req->srv->health, why, sizeof why);
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "status", !started ? "starting" : storage ? "ready" : "unready");
    cJSON_AddNumberToObject(j, "schema_version", req->srv->schema_version);
    if (!storage) cJSON_AddStringToObject(j, "reason", why);
    return pd_http_send_json(req, started && storage ? 200 : 503, j);
}

static enum MHD_Result get_version(pd_request *req)
{
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "name", PD_NAME);
    cJSON_AddStringToObject(j, "version", PD_VERSION);
    cJSON_AddStringToObject(j, "git_revision", pd_git_revision());
    cJSON_AddStringToObject(j, "solver_model_version", PD_SOLVER_MODEL_VERSION);
    cJSON_AddNumberToObject(j, "schema_version", pd_db_schema_version());
    cJSON_AddStringToObject(j, "api_version", "v1");
    return pd_http_send_json(req, 200, j);
}

static const pd_route routes[] = {
    {"GET", "/healthz", get_healthz, 0},
    {"GET", "/readyz", get_readyz, 0},
    {"GET", "/v1/version", get_version, 0},
    {"GET", "/metrics", pd_api_metrics, 0},
    {"GET", "/openapi.json", pd_api_openapi, 0},
    {"POST", "/v1/predict", pd_predict_post, 0},
    {"POST", "/v1/predict/batch", pd_predict_batch, 0},
    {"GET", "/v1/jobs/", pd_api_job_get, 1},
    {"DELETE", "/v1/jobs/", pd_api_job_delete, 1},
    {"GET", "/v1/materials", pd_api_materials, 0},
    {"GET", "/v1/materials/", pd_api_material, 1},
    {"GET", "/v1/maps/", pd_maps_get, 1},
    {"POST", "/v1/maps", pd_maps_post, 0},
    {"POST", "/v1/critical-velocity", pd_critvel_post, 0},
    {"GET", "/v1/window/", pd_window_get, 1},
    {"GET", "/v1/results/", pd_history_get, 2},
    {"GET", "/", pd_web_get, 0},
    {"GET", "/index.html", pd_web_get, 0},
    {"GET", "/app.js", pd_web_get, 0},
    {"GET", "/critvel.js", pd_web_get, 0},
    {"GET", "/history.js", pd_web_get, 0},
    {"GET", "/style.css", pd_web_get, 0},
};

static int path_matches(const pd_route *r, const char *url)
{
    if (!r->prefix) return strcmp(r->path, url) == 0;
    size_t n = strlen(r->path);
    if (strncmp(r->path, url, n) != 0 || !url[n] || url[n] == '/') return 0;
    const char *slash = strchr(url + n, '/');
    return r->prefix == 1 ? !slash : slash && strcmp(slash, "/history") == 0;
}

enum MHD_Result pd_routes_dispatch(pd_request *req)
{
    int path_known = 0;
    char *allow = req->allow;
    for (size_t i = 0; i < sizeof routes / sizeof routes[0]; i++) {
        if (!path_matches(&routes[i], req->url)) continue;
        path_known = 1;
        if (strcmp(routes[i].method, req->method) == 0 ||
            (strcmp(req->method, "HEAD") == 0 && strcmp(routes[i].method, "GET") == 0))
            return routes[i].fn(req);
        size_t n = strlen(allow);
        snprintf(allow + n, sizeof req->allow - n, "%s%s%s", n ? ", " : "", routes[i].method,
                 strcmp(routes[i].method, "GET") == 0 ? ", HEAD" : "");
    }
    if (path_known) {
        char detail[128];
        snprintf(detail, sizeof detail, "%s is not allowed on %s; allowed: %s", req->method, req->url, allow);
        return pd_http_problem(req, 405, NULL, NULL, detail);
    }
    char detail[160];
    snprintf(detail, sizeof detail, "no resource at %.120s", req->url);
    return pd_http_problem(req, 404, NULL, NULL, detail);
}
