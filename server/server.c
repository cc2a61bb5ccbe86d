/* server.c — polydepd's life cycle: migrate the database, start libmicrohttpd, stop cleanly. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>
#include "db.h"
#include "http.h"
#include "notify.h"
#include "server.h"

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
    cfg->conn_limit = 2048;
    cfg->per_ip_limit = 0; /* loopback clients (tests, nginx) open many; set for exposed ports */
    cfg->conn_timeout_s = 30;
}

pd_status pd_server_start(pd_server *srv, const pd_server_config *cfg, pd_error *err)
{
    sqlite3 *db = NULL;
    pd_status rc;
    memset(srv, 0, sizeof *srv);
    srv->cfg = *cfg;

    if ((rc = pd_db_open(cfg->db_path, &db, err))) return rc;
    rc = pd_db_migrate(db, &srv->schema_version, err);
    pd_db_close(db);
    if (rc) return rc;

    struct sockaddr_in addr;
    memset(&addr, 0, sizeof addr);
    addr.sin_family = AF_INET;
    addr.sin_port = htons((uint16_t)cfg->port);
    if (inet_pton(AF_INET, cfg->listen_addr, &addr.sin_addr) != 1)
        return pd_fail(err, PD_EINVAL, "--listen address '%s' is not an IPv4 address", cfg->listen_addr);

    unsigned flags = MHD_USE_EPOLL_INTERNAL_THREAD | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_ERROR_LOG;
    srv->httpd = MHD_start_daemon(
        flags, (uint16_t)cfg->port, NULL, NULL, pd_http_access, srv, MHD_OPTION_SOCK_ADDR, &addr,
        MHD_OPTION_THREAD_POOL_SIZE, (unsigned)cfg->http_threads, MHD_OPTION_CONNECTION_LIMIT,
        cfg->conn_limit, MHD_OPTION_PER_IP_CONNECTION_LIMIT, cfg->per_ip_limit,
        MHD_OPTION_CONNECTION_TIMEOUT, cfg->conn_timeout_s, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
        (size_t)(64 * 1024), MHD_OPTION_NOTIFY_COMPLETED, pd_http_completed, srv, MHD_OPTION_END);
    if (!srv->httpd)
        return pd_fail(err, PD_EIO, "cannot listen on %s:%d (in use, or not permitted)", cfg->listen_addr,
                       cfg->port);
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
    if (srv->httpd) MHD_stop_daemon(srv->httpd);
    srv->httpd = NULL;
}
