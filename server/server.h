/* server.h — polydepd's own state, in one place (Redis-style), and its life cycle. */
#ifndef PD_SERVER_H
#define PD_SERVER_H
#include <pthread.h>
#include <stdatomic.h>
#include "budget.h"
#include "cache.h"
#include "health.h"
#include "http.h"
#include "lookup.h"
#include "memo.h"
#include "metrics.h"
#include "polydep/status.h"
#include "pool.h"
#include "substrates.h"

struct MHD_Daemon;
struct pd_watchdog;

typedef struct pd_server_config {
    char listen_addr[64];      /* IPv4 address to bind, default 127.0.0.1 */
    int port;                  /* default 8080; 0 picks a free port (see pd_server.port) */
    char db_path[1024];        /* default var/polydep.db */
    int http_threads;          /* libmicrohttpd thread-pool size (epoll) */
    int workers;               /* solver worker threads, default = cores */
    int solve_threads;         /* most threads of an interactive solve on an idle pool (pool.h); 0 = workers */
    unsigned body_limit;       /* request body limit in bytes (64 KiB) */
    unsigned batch_body_limit; /* POST /v1/predict/batch: PD_BATCH_MAX queries of 1 KiB (1000 KiB) */
    unsigned conn_limit;       /* simultaneous connections */
    unsigned per_ip_limit;     /* simultaneous connections per client address */
    unsigned conn_timeout_s;
    unsigned queue_limit;       /* interactive solves waiting at most; beyond: 503 */
    double default_wait_s;      /* how long POST /v1/predict waits for a solve when wait_s is not given */
    char mesh[16];              /* mesh level of the solves and of the cache keys: coarse, standard, fine */
    int method;                 /* pd_impact_method of a query that does not name one (PD_METHOD_ALE) */
    int no_precompute;          /* 1: do not queue the default PA6 map on first start */
    int no_finer_precompute;    /* 1: a map job does not queue its grid at the next finer mesh level */
    char token[256];            /* bearer token for write endpoints; "" = none configured (they refuse) */
    double probe_interval_s;    /* storage probes (health.h), default 1 s */
    double lease_s;             /* job and solve leases when several daemons share the file (pool.h), 30 s */
    int http_busy_ms;           /* how long an HTTP thread waits for another writer (100 ms), then 503 */
    double client_budget_per_s; /* work units a client address may spend on HTTP threads per second (budget.h);
                                 * 0 = no limit; bursts up to 4 s worth */
    double job_rate_per_s;  /* jobs (202s) a client address may create per second, bursts of 5 s worth; 0 = no limit */
    double job_retention_s; /* final point and powder jobs are deleted this long after creation (0 = kept) */
    long job_retention_max; /* ... and beyond this many final ones */
    /* What the daemon serves, set by the caller of pd_server_start (polydepd.c), so that the life cycle
     * knows neither the routes nor the maps: dispatch answers one complete request (routes.c); first_start
     * (may be NULL) queues the work of a first start, after the seeding records (maps.c: the paper's map). */
    enum MHD_Result (*dispatch)(pd_request *req);
    pd_status (*first_start)(struct pd_server *srv, pd_cache *c, pd_error *err);
} pd_server_config;

/* HTTP threads borrow cache connections from a small stack (one connection per thread at a time). */
typedef struct pd_cache_stack {
    pthread_mutex_t mu;
    pd_cache *free[64];
    int n_free;
} pd_cache_stack;

typedef struct pd_server {
    pd_server_config cfg;
    pd_http_site site; /* what http.c is told of this server (the closure of its callbacks) */
    struct MHD_Daemon *httpd;
    int port;           /* the port actually bound */
    atomic_int ready;   /* 1 once the database is migrated and the service can answer */
    int schema_version; /* PRAGMA user_version after migration */
    pd_metrics metrics;
    pd_substrates substrates;
    pd_pool *pool;
    pd_cache_stack caches;
    int caches_init;
    struct pd_watchdog *watchdog; /* systemd watchdog pinger (notify.h); NULL unless WatchdogSec= is set */
    pd_health *health;            /* storage probes: readiness follows them (health.h) */
    pd_budget *budget;            /* per-client work budget on the HTTP threads (budget.h) */
    pd_budget *job_budget;        /* per-client rate of job creation (budget.h) */
    /* Memos (memo.h). map_memo: rendered GET /v1/maps bodies, stamped with data_generation, which moves
     * whenever a borrowed connection sees the database changed (pd_server_data_generation). nozzle_memo:
     * pd_nozzle_solve results by their whole input (a pure function: stamp 0). */
    pd_memo *map_memo;
    pd_memo *nozzle_memo;
    atomic_uint_fast64_t data_generation;
    atomic_llong writer_busy_until_ms; /* monotonic ms: until then HTTP threads do not wait for the write lock */
} pd_server;

void pd_server_config_defaults(pd_server_config *cfg);

/* Migrate the database, seed it on first start, resume unfinished jobs, start the workers, then start
 * listening. On success the server answers requests. */
pd_status pd_server_start(pd_server *srv, const pd_server_config *cfg, pd_error *err);

/* Stop accepting, answer waiting requests, stop the workers, stop the HTTP daemon, close the database. */
void pd_server_stop(pd_server *srv);

/* Borrow a cache connection for this thread (opened on first use); give it back when done. */
pd_cache *pd_server_cache(pd_server *srv, pd_error *err);
void pd_server_cache_return(pd_server *srv, pd_cache *c);

/* The generation of the data as seen through c: moved on first when c sees the database changed since it
 * last looked (pd_cache_changed), so a value made from reads after this call and stamped with it is stale
 * once any later call returns another. Fails (and *gen is useless) when the check cannot run. */
pd_status pd_server_data_generation(pd_server *srv, pd_cache *c, uint64_t *gen, pd_error *err);

/* The key of a query for this server: its mesh, the substrate's version, the solver version of method (a
 * pd_impact_method; < 0: the daemon's default, cfg.method). */
pd_status pd_server_key(const pd_server *srv, const pd_substrate *sub, int method, double density_kg_m3,
                        double diameter_m, double velocity_m_s, pd_cache_key *k, pd_error *err);

/* 1 (and why) while the storage probes fail (health.h): no new job is acknowledged then. */
int pd_server_storage_refuses(pd_server *srv, char *why, size_t n);

/* pd_lookup_point (lookup.h) on c, counted in the metrics as a hit, an interpolation or a miss. */
pd_status pd_server_lookup(pd_server *srv, pd_cache *c, const pd_cache_key *k, int allow_interpolation,
                           pd_cache_result *r, pd_source *source, pd_interp *ip, pd_error *err);

#endif
