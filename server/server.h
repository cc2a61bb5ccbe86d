/* server.h — polydepd's own state, in one place (Redis-style), and its life cycle. */
#ifndef PD_SERVER_H
#define PD_SERVER_H
#include <stdatomic.h>
#include "polydep/status.h"

struct MHD_Daemon;
struct pd_watchdog;

typedef struct pd_server_config {
    char listen_addr[64];  /* IPv4 address to bind, default 127.0.0.1 */
    int port;              /* default 8080; 0 picks a free port (see pd_server.port) */
    char db_path[1024];    /* default var/polydep.db */
    int http_threads;      /* libmicrohttpd thread-pool size (epoll) */
    int workers;           /* solver worker threads, default = cores */
    unsigned body_limit;   /* request body limit in bytes (64 KiB) */
    unsigned conn_limit;   /* simultaneous connections */
    unsigned per_ip_limit; /* simultaneous connections per client address */
    unsigned conn_timeout_s;
} pd_server_config;

typedef struct pd_server {
    pd_server_config cfg;
    struct MHD_Daemon *httpd;
    int port;           /* the port actually bound */
    atomic_int ready;   /* 1 once the database is migrated and the service can answer */
    int schema_version; /* PRAGMA user_version after migration */
    struct pd_watchdog *watchdog; /* systemd watchdog pinger (notify.h); NULL unless WatchdogSec= is set */
} pd_server;

void pd_server_config_defaults(pd_server_config *cfg);

/* Migrate the database, then start listening. On success the server answers requests. */
pd_status pd_server_start(pd_server *srv, const pd_server_config *cfg, pd_error *err);

/* Stop accepting, finish or cancel in-flight work, stop the HTTP daemon, close the database. */
void pd_server_stop(pd_server *srv);

#endif
