/* server.c — polydepd's life cycle: migrate and seed the database, resume unfinished jobs, start the
 * solver pool and libmicrohttpd; stop in this order (answer the suspended
 * requests, stop the workers, stop MHD, close SQLite). No MHD_quiesce_daemon: with the epoll thread pool of
 * libmicrohttpd 0.9.75 it can abort the process ("Failed to remove listen FD from epoll set") when a worker
 * has already taken the listen socket out of its epoll set; readiness goes to 503 instead. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include "clock.h"
#include "db.h"
#include "http.h"
#include "validate.h"
#include "meta.h"
#include "notify.h"
#include "polydep/version.h"
#include "server.h"
#include "solve.h"

void pd_server_config_defaults(pd_server_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    snprintf(cfg->listen_addr, sizeof cfg->listen_addr, "127.0.0.1");
    cfg->port = 8080;
    snprintf(cfg->db_path, sizeof cfg->db_path, "var/polydep.db");
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    cfg->workers = cores > 0 ? (int)cores : 2;
    cfg->http_threads = 2;
    cfg->body_limit = 64 * 1024;
    cfg->batch_body_limit = PD_BATCH_MAX * 1024; /* 1000 queries of up to 1 KiB: psd, process and spray */
    cfg->conn_limit = 2048;
    cfg->per_ip_limit = 0; /* loopback clients (tests, nginx) open many; set for exposed ports */
    cfg->conn_timeout_s = 30;
    cfg->queue_limit = 256;
    cfg->default_wait_s = 10;
    cfg->probe_interval_s = 1.0;
    cfg->http_busy_ms = 100;
    cfg->lease_s = 30;
    cfg->client_budget_per_s = 100;
    cfg->job_rate_per_s = 20;
    cfg->job_retention_s = 86400;
    cfg->job_retention_max = 100000;
    snprintf(cfg->mesh, sizeof cfg->mesh, "standard");
    cfg->method = PD_METHOD_ALE;
}

pd_cache *pd_server_cache(pd_server *srv, pd_error *err)
{
    pd_cache *c = NULL;
    pthread_mutex_lock(&srv->caches.mu);
    if (srv->caches.n_free > 0) c = srv->caches.free[--srv->caches.n_free];
    pthread_mutex_unlock(&srv->caches.mu);
    if (!c && pd_cache_open(srv->cfg.db_path, &c, err)) return NULL;
    /* HTTP threads wait at most http_busy_ms for another writer (issue 15: D1; reads never wait in WAL), and
     * not at all for half a second after a wait ran out: while another process holds the write lock, misses get
     * their 503 at once instead of each holding an HTTP thread for the timeout. */
    long long now_ms = (long long)(1e3 * pd_clock_monotonic_s());
    if (c) pd_cache_busy_timeout(c, now_ms < atomic_load(&srv->writer_busy_until_ms) ? 0 : srv->cfg.http_busy_ms);
    return c;
}

void pd_server_cache_return(pd_server *srv, pd_cache *c)
{
    if (!c) return;
    if (pd_cache_busy(c)) /* its last call waited out another writer */
        atomic_store(&srv->writer_busy_until_ms, (long long)(1e3 * pd_clock_monotonic_s()) + 500);
    pthread_mutex_lock(&srv->caches.mu);
    if (srv->caches.n_free < (int)(sizeof srv->caches.free / sizeof srv->caches.free[0])) {
        srv->caches.free[srv->caches.n_free++] = c;
        c = NULL;
    }
    pthread_mutex_unlock(&srv->caches.mu);
    pd_cache_close(c); /* more connections than the stack holds: close the extra one */
}

pd_status pd_server_data_generation(pd_server *srv, pd_cache *c, uint64_t *gen, pd_error *err)
{
    int changed = 1;
    pd_status rc = pd_cache_changed(c, &changed, err);
    if (changed) atomic_fetch_add(&srv->data_generation, 1);
    *gen = atomic_load(&srv->data_generation);
    return rc;
}

pd_status pd_server_key(const pd_server *srv, const pd_substrate *sub, int method, double density_kg_m3,
                        double diameter_m, double velocity_m_s, pd_cache_key *k, pd_error *err)
{
    pd_impact_method m = (pd_impact_method)(method < 0 ? srv->cfg.method : method);
    return pd_solve_key(sub, m, srv->cfg.mesh, density_kg_m3, diameter_m, velocity_m_s, k, err);
}

pd_status pd_server_lookup(pd_server *srv, pd_cache *c, const pd_cache_key *k, int allow_interpolation,
                           pd_cache_result *r, pd_source *source, pd_interp *ip, pd_error *err)
{
    pd_status rc = pd_lookup_point(c, k, allow_interpolation, r, source, ip, err);
    if (rc) return rc;
    atomic_fetch_add(*source == PD_SOURCE_CACHE          ? &srv->metrics.cache_hits
                     : *source == PD_SOURCE_INTERPOLATED ? &srv->metrics.cache_interpolated
                                                         : &srv->metrics.cache_misses,
                     1);
    return PD_OK;
}

int pd_server_storage_refuses(pd_server *srv, char *why, size_t n)
{
    char reason[512];
    if (pd_health_ok(srv->health, reason, sizeof reason)) return 0;
    static const char prefix[] = "the storage is failing: ";
    if (n == 0) return 1;
    size_t at = sizeof prefix - 1 < n - 1 ? sizeof prefix - 1 : n - 1; /* a longer reason is cut */
    memcpy(why, prefix, at);
    size_t rest = strnlen(reason, n - 1 - at);
    memcpy(why + at, reason, rest);
    why[at + rest] = '\0';
    return 1;
}

/* Record the material sets; on the first start (no 'seeded' row in meta) also run cfg.first_start. */
static pd_status seed(pd_server *srv, pd_cache *c, pd_error *err)
{
    int seeded = 0;
    pd_status rc = pd_meta_seeded(c, &seeded, err);
    for (size_t i = 0; rc == PD_OK && i < srv->substrates.n; i++) {
        const pd_substrate *s = &srv->substrates.v[i];
        rc = pd_meta_record_material_set(c, s->id, s->version, s->json, err);
    }
    if (rc || seeded) return rc;
    if (srv->cfg.first_start && (rc = srv->cfg.first_start(srv, c, err))) return rc;
    return pd_meta_mark_seeded(c, err);
}

pd_status pd_server_start(pd_server *srv, const pd_server_config *cfg, pd_error *err)
{
    pd_status rc;
    memset(srv, 0, sizeof *srv);
    atomic_init(&srv->data_generation, 1);
    srv->cfg = *cfg;
    if (!cfg->dispatch) return pd_fail(err, PD_EINVAL, "no request handler given (pd_server_config.dispatch)");
    pd_metrics_init(&srv->metrics);
    pthread_mutex_init(&srv->caches.mu, NULL);
    srv->caches_init = 1;

    if ((rc = pd_db_migrate_path(cfg->db_path, &srv->schema_version, err))) return rc;
    if ((rc = pd_substrates_load(&srv->substrates, err))) return rc;
    if ((rc = pd_budget_create(cfg->client_budget_per_s, 4 * cfg->client_budget_per_s, &srv->budget, err)) ||
        (rc = pd_budget_create(cfg->job_rate_per_s, 5 * cfg->job_rate_per_s, &srv->job_budget, err)))
        return rc;
    if ((rc = pd_memo_create(256, 8u << 20, &srv->map_memo, err)) ||
        (rc = pd_memo_create(4096, 2u << 20, &srv->nozzle_memo, err)))
        return rc;

    pd_pool_config pc = {cfg->db_path,  cfg->workers,         cfg->queue_limit, pd_solve_point,    &srv->substrates,
                         &srv->metrics, pd_job_instance_id(), cfg->lease_s,     cfg->solve_threads};
    if ((rc = pd_pool_start(&pc, &srv->pool, err))) return rc;
    pd_cache *c = pd_server_cache(srv, err);
    if (!c) return PD_EIO;
    size_t resumed = 0;
    rc = pd_pool_resume_jobs(srv->pool, c, &resumed, err);
    if (rc == PD_OK) rc = seed(srv, c, err);
    pd_server_cache_return(srv, c);
    if (rc) return rc;
    if (resumed) fprintf(stderr, "level=info msg=jobs_resumed count=%zu\n", resumed);
    if ((rc = pd_health_start(cfg->db_path, cfg->probe_interval_s, cfg->job_retention_s, cfg->job_retention_max,
                              &srv->health, err)))
        return rc;

    struct sockaddr_in addr;
    memset(&addr, 0, sizeof addr);
    addr.sin_family = AF_INET;
    addr.sin_port = htons((uint16_t)cfg->port);
    if (inet_pton(AF_INET, cfg->listen_addr, &addr.sin_addr) != 1)
        return pd_fail(err, PD_EINVAL, "--listen address '%s' is not an IPv4 address", cfg->listen_addr);

    unsigned flags = MHD_USE_EPOLL_INTERNAL_THREAD | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_ERROR_LOG;
    srv->site = (pd_http_site){srv, &srv->metrics, srv->budget, cfg->body_limit, cfg->batch_body_limit, cfg->dispatch};
    srv->httpd = MHD_start_daemon(
        flags, (uint16_t)cfg->port, NULL, NULL, pd_http_access, &srv->site, MHD_OPTION_SOCK_ADDR, &addr,
        MHD_OPTION_THREAD_POOL_SIZE, (unsigned)cfg->http_threads, MHD_OPTION_CONNECTION_LIMIT, cfg->conn_limit,
        MHD_OPTION_PER_IP_CONNECTION_LIMIT, cfg->per_ip_limit, MHD_OPTION_CONNECTION_TIMEOUT, cfg->conn_timeout_s,
        MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)(64 * 1024), MHD_OPTION_NOTIFY_COMPLETED, pd_http_completed,
        &srv->site, MHD_OPTION_URI_LOG_CALLBACK, pd_http_uri_log, &srv->site, MHD_OPTION_END);
    if (!srv->httpd)
        return pd_fail(err, PD_EIO, "cannot listen on %s:%d (in use, or not permitted)", cfg->listen_addr, cfg->port);
    const union MHD_DaemonInfo *info = MHD_get_daemon_info(srv->httpd, MHD_DAEMON_INFO_BIND_PORT);
    srv->port = info ? (int)info->port : cfg->port;
    atomic_store(&srv->ready, 1);
    return pd_watchdog_start_from_env(cfg->listen_addr, srv->port, &srv->watchdog, err);
}

void pd_server_stop(pd_server *srv)
{
    atomic_store(&srv->ready, 0);
    pd_watchdog_stop(srv->watchdog);
    srv->watchdog = NULL;
    if (srv->httpd) {
        /* answer the suspended requests (503), give MHD a moment to send them */
        pd_pool_shutdown(srv->pool);
        for (int i = 0; i < 200 && srv->pool && pd_pool_waiters(srv->pool) > 0; i++) {
            struct timespec ts = {0, 10 * 1000000L};
            nanosleep(&ts, NULL);
        }
        MHD_stop_daemon(srv->httpd);
    }
    srv->httpd = NULL;
    pd_pool_free(srv->pool);
    srv->pool = NULL;
    pd_health_stop(srv->health);
    srv->health = NULL;
    pd_budget_free(srv->budget);
    pd_budget_free(srv->job_budget);
    srv->budget = srv->job_budget = NULL;
    if (srv->caches_init) {
        for (int i = 0; i < srv->caches.n_free; i++)
            pd_cache_close(srv->caches.free[i]);
        srv->caches.n_free = 0;
        pthread_mutex_destroy(&srv->caches.mu);
        srv->caches_init = 0;
    }
    pd_memo_free(srv->map_memo);
    pd_memo_free(srv->nozzle_memo);
    srv->map_memo = srv->nozzle_memo = NULL;
    pd_substrates_free(&srv->substrates);
}
