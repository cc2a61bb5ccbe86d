/* metrics.c — Prometheus text exposition of pd_metrics (metrics.h). Route labels come from a fixed table
 * so a scanner probing random paths cannot grow the label set. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "metrics.h"

static const double latency_bounds[] = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};
static const double solve_bounds[] = {0.1, 0.25, 0.5, 1, 2.5, 5, 10, 25, 50, 100, 250, 500};
static const char *const route_names[PD_METRICS_ROUTES] = {"other",
                                                           "/healthz",
                                                           "/readyz",
                                                           "/metrics",
                                                           "/openapi.json",
                                                           "/v1/version",
                                                           "/v1/predict",
                                                           "/v1/predict/batch",
                                                           "/v1/jobs/{id}",
                                                           "/v1/maps",
                                                           "/v1/maps/{substrate}",
                                                           "/v1/materials",
                                                           "/v1/materials/{id}"};
static const unsigned codes[8] = {200, 202, 400, 404, 413, 422, 503, 0}; /* 0: any other */

void pd_metrics_init(pd_metrics *m)
{
    memset(m, 0, sizeof *m);
    m->latency.bounds = latency_bounds;
    m->latency.n = (int)(sizeof latency_bounds / sizeof latency_bounds[0]);
    m->solve_time.bounds = solve_bounds;
    m->solve_time.n = (int)(sizeof solve_bounds / sizeof solve_bounds[0]);
}

int pd_metrics_route(const char *method, const char *path)
{
    (void)method;
    if (strncmp(path, "/v1/jobs/", 9) == 0) return 8;
    if (strncmp(path, "/v1/maps/", 9) == 0) return 10;
    if (strncmp(path, "/v1/materials/", 14) == 0) return 12;
    for (int i = 1; i < PD_METRICS_ROUTES && route_names[i]; i++)
        if (strcmp(path, route_names[i]) == 0) return i;
    return 0;
}

void pd_metrics_observe(pd_histogram *h, double seconds)
{
    int b = 0;
    while (b < h->n && seconds > h->bounds[b])
        b++;
    atomic_fetch_add(&h->counts[b], 1);
    atomic_fetch_add(&h->sum_us, (unsigned long long)(seconds * 1e6));
}

void pd_metrics_request(pd_metrics *m, int route, unsigned status, double seconds)
{
    if (route < 0 || route >= PD_METRICS_ROUTES) route = 0;
    int c = 7;
    for (int i = 0; i < 7; i++)
        if (codes[i] == status) c = i;
    atomic_fetch_add(&m->requests_by_code[route][c], 1);
    pd_metrics_observe(&m->latency, seconds);
}

typedef struct {
    char *buf;
    size_t len, cap;
    int oom;
} out_t;

static void put(out_t *o, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(out_t *o, const char *fmt, ...)
{
    if (o->oom) return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(o->buf + o->len, o->cap - o->len, fmt, ap);
        va_end(ap);
        if (n < 0) {
            o->oom = 1;
            return;
        }
        if ((size_t)n < o->cap - o->len) {
            o->len += (size_t)n;
            return;
        }
        size_t ncap = 2 * o->cap + (size_t)n;
        char *g = realloc(o->buf, ncap);
        if (!g) {
            o->oom = 1;
            return;
        }
        o->buf = g;
        o->cap = ncap;
    }
}

static void histogram(out_t *o, const char *name, const char *help, pd_histogram *h)
{
    unsigned long long cum = 0;
    put(o, "# HELP %s %s\n# TYPE %s histogram\n", name, help, name);
    for (int b = 0; b < h->n; b++) {
        cum += atomic_load(&h->counts[b]);
        put(o, "%s_bucket{le=\"%g\"} %llu\n", name, h->bounds[b], cum);
    }
    cum += atomic_load(&h->counts[h->n]);
    put(o, "%s_bucket{le=\"+Inf\"} %llu\n%s_sum %.6f\n%s_count %llu\n", name, cum, name,
        1e-6 * (double)atomic_load(&h->sum_us), name, cum);
}

static void counter(out_t *o, const char *name, const char *help, unsigned long long v)
{
    put(o, "# HELP %s %s\n# TYPE %s counter\n%s %llu\n", name, help, name, name, v);
}

static void gauge(out_t *o, const char *name, const char *help, long v)
{
    put(o, "# HELP %s %s\n# TYPE %s gauge\n%s %ld\n", name, help, name, name, v);
}

char *pd_metrics_render(pd_metrics *m, size_t *len)
{
    out_t o = {malloc(4096), 0, 4096, 0};
    if (!o.buf) return NULL;
    put(&o, "# HELP polydep_http_requests_total HTTP requests answered, by route and status code.\n"
            "# TYPE polydep_http_requests_total counter\n");
    for (int r = 0; r < PD_METRICS_ROUTES; r++) {
        if (!route_names[r]) continue;
        for (int c = 0; c < 8; c++) {
            unsigned long long v = atomic_load(&m->requests_by_code[r][c]);
            if (!v) continue;
            char code[16];
            if (codes[c])
                snprintf(code, sizeof code, "%u", codes[c]);
            else
                snprintf(code, sizeof code, "other");
            put(&o, "polydep_http_requests_total{route=\"%s\",code=\"%s\"} %llu\n", route_names[r], code, v);
        }
    }
    histogram(&o, "polydep_http_request_duration_seconds", "Time from first byte to response queued.", &m->latency);
    counter(&o, "polydep_cache_hits_total", "Predictions answered from an exact cache entry.",
            atomic_load(&m->cache_hits));
    counter(&o, "polydep_cache_interpolated_total", "Predictions answered by interpolation in a cached map.",
            atomic_load(&m->cache_interpolated));
    counter(&o, "polydep_cache_misses_total", "Predictions that needed the solver (or were refused in cached mode).",
            atomic_load(&m->cache_misses));
    counter(&o, "polydep_solves_total", "Impact solves finished (successfully or not).", atomic_load(&m->solves_total));
    counter(&o, "polydep_solves_failed_total", "Impact solves that failed.", atomic_load(&m->solves_failed));
    counter(&o, "polydep_solves_canceled_total", "Impact solves canceled before finishing.",
            atomic_load(&m->solves_canceled));
    counter(&o, "polydep_singleflight_joins_total", "Misses that joined an identical solve already in flight.",
            atomic_load(&m->singleflight_joins));
    counter(&o, "polydep_queue_rejected_total", "Misses refused with 503 because the queue was full.",
            atomic_load(&m->rejected_full));
    gauge(&o, "polydep_solves_running", "Impact solves running now.", atomic_load(&m->solves_running));
    put(&o,
        "# HELP polydep_queue_depth Solves waiting for a worker, by priority.\n"
        "# TYPE polydep_queue_depth gauge\n"
        "polydep_queue_depth{priority=\"interactive\"} %d\npolydep_queue_depth{priority=\"background\"} %d\n",
        atomic_load(&m->queue_interactive), atomic_load(&m->queue_background));
    histogram(&o, "polydep_solve_duration_seconds", "Wall time of one impact solve.", &m->solve_time);
    if (o.oom) {
        free(o.buf);
        return NULL;
    }
    *len = o.len;
    return o.buf;
}
