/* metrics.c — Prometheus text exposition of pd_metrics (metrics.h). Route labels come from a fixed table
 * so a scanner probing random paths cannot grow the label set. */
#include <dirent.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>
#include "metrics.h"
#include "polydep/version.h"
#include "version.h"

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
/* Every status the server answers with (schema/openapi.json); 0: any other. */
static const unsigned codes[PD_METRICS_CODES] = {200, 202, 400, 401, 403, 404, 405, 409,
                                                 413, 415, 422, 431, 500, 503, 0,   0};
#define N_CODES 14

void pd_metrics_init(pd_metrics *m)
{
    memset(m, 0, sizeof *m);
    for (int r = 0; r < PD_METRICS_ROUTES; r++) {
        m->latency[r].bounds = latency_bounds;
        m->latency[r].n = (int)(sizeof latency_bounds / sizeof latency_bounds[0]);
    }
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    m->start_time_unix_s = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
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
    int c = N_CODES;
    for (int i = 0; i < N_CODES; i++)
        if (codes[i] == status) c = i;
    atomic_fetch_add(&m->requests_by_code[route][c], 1);
    pd_metrics_observe(&m->latency[route], seconds);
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

/* One histogram's samples; label is "" or `route="/v1/predict",` (a trailing comma, before le). */
static void histogram_samples(out_t *o, const char *name, const char *label, pd_histogram *h)
{
    unsigned long long cum = 0;
    size_t ll = strlen(label);
    for (int b = 0; b < h->n; b++) {
        cum += atomic_load(&h->counts[b]);
        put(o, "%s_bucket{%sle=\"%g\"} %llu\n", name, label, h->bounds[b], cum);
    }
    cum += atomic_load(&h->counts[h->n]);
    put(o, "%s_bucket{%sle=\"+Inf\"} %llu\n", name, label, cum);
    /* _sum and _count carry the same labels without le (and without the trailing comma) */
    put(o, "%s_sum%s%.*s%s %.6f\n%s_count%s%.*s%s %llu\n", name, ll ? "{" : "", ll ? (int)ll - 1 : 0, label,
        ll ? "}" : "", 1e-6 * (double)atomic_load(&h->sum_us), name, ll ? "{" : "", ll ? (int)ll - 1 : 0, label,
        ll ? "}" : "", cum);
}

static void histogram(out_t *o, const char *name, const char *help, pd_histogram *h)
{
    put(o, "# HELP %s %s\n# TYPE %s histogram\n", name, help, name);
    histogram_samples(o, name, "", h);
}

/* process_* as the Prometheus client libraries export them (Linux /proc). A value that cannot be read is
 * left out rather than reported as 0. */
static void process_metrics(out_t *o, double start_time_unix_s)
{
    long page = sysconf(_SC_PAGESIZE), tick = sysconf(_SC_CLK_TCK);
    FILE *f = fopen("/proc/self/statm", "r");
    unsigned long vm_pages = 0, rss_pages = 0;
    if (f) {
        if (fscanf(f, "%lu %lu", &vm_pages, &rss_pages) == 2 && page > 0) {
            put(o,
                "# HELP process_resident_memory_bytes Resident memory size in bytes.\n"
                "# TYPE process_resident_memory_bytes gauge\nprocess_resident_memory_bytes %lu\n",
                rss_pages * (unsigned long)page);
            put(o,
                "# HELP process_virtual_memory_bytes Virtual memory size in bytes.\n"
                "# TYPE process_virtual_memory_bytes gauge\nprocess_virtual_memory_bytes %lu\n",
                vm_pages * (unsigned long)page);
        }
        fclose(f);
    }
    f = fopen("/proc/self/stat", "r");
    if (f) {
        char buf[1024];
        size_t n = fread(buf, 1, sizeof buf - 1, f);
        buf[n] = '\0';
        fclose(f);
        /* fields after the command name (which may hold spaces, so from the last ')'): state is field 3,
         * utime and stime fields 14 and 15 */
        const char *p = strrchr(buf, ')');
        unsigned long ut = 0, stt = 0;
        if (p && tick > 0 && sscanf(p + 1, " %*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &ut, &stt) == 2)
            put(o,
                "# HELP process_cpu_seconds_total Total user and system CPU time spent in seconds.\n"
                "# TYPE process_cpu_seconds_total counter\nprocess_cpu_seconds_total %.2f\n",
                (double)(ut + stt) / (double)tick);
    }
    DIR *d = opendir("/proc/self/fd");
    if (d) {
        long fds = 0;
        for (struct dirent *e = readdir(d); e; e = readdir(d))
            if (e->d_name[0] != '.') fds++;
        closedir(d);
        put(o,
            "# HELP process_open_fds Number of open file descriptors.\n# TYPE process_open_fds gauge\n"
            "process_open_fds %ld\n",
            fds - 1); /* less the one opendir holds */
    }
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY)
        put(o,
            "# HELP process_max_fds Maximum number of open file descriptors.\n# TYPE process_max_fds gauge\n"
            "process_max_fds %llu\n",
            (unsigned long long)rl.rlim_cur);
    put(o,
        "# HELP process_start_time_seconds Start time of the process since unix epoch in seconds.\n"
        "# TYPE process_start_time_seconds gauge\nprocess_start_time_seconds %.3f\n",
        start_time_unix_s);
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
        for (int c = 0; c <= N_CODES; c++) {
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
    put(&o, "# HELP polydep_http_request_duration_seconds Time from first byte to response queued, by route.\n"
            "# TYPE polydep_http_request_duration_seconds histogram\n");
    for (int r = 0; r < PD_METRICS_ROUTES; r++) {
        if (!route_names[r]) continue;
        char label[64];
        snprintf(label, sizeof label, "route=\"%s\",", route_names[r]);
        histogram_samples(&o, "polydep_http_request_duration_seconds", label, &m->latency[r]);
    }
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
    counter(&o, "polydep_solves_multithreaded_total",
            "Impact solves run on more than one thread (an interactive miss on an idle pool).",
            atomic_load(&m->solves_multithreaded));
    gauge(&o, "polydep_solve_threads_lent", "Idle workers' cores lent to the running solve now.",
          atomic_load(&m->solve_threads_lent));
    put(&o,
        "# HELP polydep_queue_depth Solves waiting for a worker, by priority.\n"
        "# TYPE polydep_queue_depth gauge\n"
        "polydep_queue_depth{priority=\"interactive\"} %d\npolydep_queue_depth{priority=\"background\"} %d\n",
        atomic_load(&m->queue_interactive), atomic_load(&m->queue_background));
    histogram(&o, "polydep_solve_duration_seconds", "Wall time of one impact solve.", &m->solve_time);
    put(&o,
        "# HELP polydep_build_info The build: release, git revision, solver model version (value 1).\n"
        "# TYPE polydep_build_info gauge\n"
        "polydep_build_info{version=\"%s\",git_revision=\"%s\",solver_model_version=\"%s\"} 1\n",
        PD_VERSION, pd_git_revision(), PD_SOLVER_MODEL_VERSION);
    process_metrics(&o, m->start_time_unix_s);
    if (o.oom) {
        free(o.buf);
        return NULL;
    }
    *len = o.len;
    return o.buf;
}
