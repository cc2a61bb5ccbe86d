/* metrics.h — counters and histograms for Prometheus /metrics (text format 0.0.4), kept by hand:
 * atomics for counters and gauges, fixed buckets for histograms (Prometheus text exposition format 0.0.4). */
#ifndef PD_METRICS_H
#define PD_METRICS_H
#include <stdatomic.h>
#include <stddef.h>

#define PD_METRICS_ROUTES 16
#define PD_METRICS_CODES 16 /* the status codes the server sends (metrics.c), and one for any other */
#define PD_METRICS_LAT_BUCKETS 14
#define PD_METRICS_SOLVE_BUCKETS 12

typedef struct pd_histogram {
    const double *bounds; /* upper bounds in seconds, ascending */
    int n;
    atomic_ullong counts[16]; /* per bucket (not cumulative); counts[n] is +Inf */
    atomic_ullong sum_us;
} pd_histogram;

typedef struct pd_metrics {
    /* requests_total{route, code}: route index (pd_metrics_route) x every status code the server sends */
    atomic_ullong requests_by_code[PD_METRICS_ROUTES][PD_METRICS_CODES];
    pd_histogram latency[PD_METRICS_ROUTES]; /* request duration by route */
    double start_time_unix_s;                /* process_start_time_seconds */
    pd_histogram solve_time;
    atomic_ullong cache_hits, cache_misses, cache_interpolated;
    atomic_ullong solves_total, solves_failed, solves_canceled, singleflight_joins, rejected_full;
    atomic_int solves_running;
    atomic_ullong solves_multithreaded; /* solves that borrowed idle workers' cores (pool.h, solve_threads) */
    atomic_int solve_threads_lent;      /* cores lent to a running solve now */
    atomic_int queue_interactive, queue_background;
} pd_metrics;

void pd_metrics_init(pd_metrics *m);
/* The route label index for a request path (a small fixed set, so labels stay bounded). */
int pd_metrics_route(const char *method, const char *path);
void pd_metrics_request(pd_metrics *m, int route, unsigned status, double seconds);
void pd_metrics_observe(pd_histogram *h, double seconds);
/* The exposition text (malloc'd, NUL-terminated), or NULL on OOM. */
char *pd_metrics_render(pd_metrics *m, size_t *len);

#endif
