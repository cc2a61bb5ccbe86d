/* polydepd.c — the HTTP daemon's main: options, signals, start, wait, clean stop. */
#include <getopt.h>
#include <gsl/gsl_errno.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "logfmt.h"
#include "auth.h"
#include "db.h"
#include "maps.h"
#include "notify.h"
#include "polydep/impact.h"
#include "polydep/team.h"
#include "polydep/version.h"
#include "routes.h"
#include "server.h"

static void usage(FILE *out)
{
    fprintf(out,
            "usage: polydepd [--listen ADDR:PORT] [--db PATH] [--workers N] [--solve-threads N] [--http-threads N]\n"
            "                [--port-file PATH] [--migrate-only] [--mesh LEVEL] [--method M] [--queue-limit N]\n"
            "                [--wait-s S] [--token-file PATH] [--no-precompute] [--no-finer-precompute]\n"
            "                [--per-ip-limit N]\n"
            "  --listen ADDR:PORT  address to serve on (default 127.0.0.1:8080; port 0 picks a free one)\n"
            "  --db PATH           SQLite file, created and migrated on start (default var/polydep.db)\n"
            "  --workers N         solver threads (default: number of cores)\n"
            "  --solve-threads N   an interactive miss taken while every other worker is idle and nothing is\n"
            "                      queued runs on up to N threads, borrowing the idle workers (counted busy\n"
            "                      until it returns; the answer is bit-identical); 1: never (default: workers)\n"
            "  --http-threads N    libmicrohttpd thread pool size (default 2)\n"
            "  --port-file PATH    write the bound port there once listening (for tests)\n"
            "  --migrate-only      create/migrate the database and exit\n"
            "  --mesh LEVEL        solver mesh: coarse, standard (default) or fine; part of every cache key\n"
            "  --method M          method of a query that names none: ale (default) or erosion; part of every\n"
            "                      cache key (a query's \"method\" overrides it)\n"
            "  --queue-limit N     interactive solves waiting at most, beyond that 503 (default 256)\n"
            "  --wait-s S          how long POST /v1/predict waits for a solve by default (10; 0..60)\n"
            "  --token-file PATH   bearer token for POST /v1/maps and map-job cancel (or env POLYDEP_TOKEN);\n"
            "                      without one those endpoints refuse\n"
            "  --no-precompute     do not queue the paper's PA6 map on first start\n"
            "  --no-finer-precompute  do not queue a map's grid again at the next finer mesh level (coarse to\n"
            "                      standard, standard to fine) below every other job\n"
            "  --conn-limit N      simultaneous connections (default 2048)\n"
            "  --per-ip-limit N    simultaneous connections per client address (default 0 = no limit;\n"
            "                      set it on exposed ports; nginx and loopback load tests come from one address)\n"
            "  --conn-timeout-s S  close a connection idle this long (default 30; 1..3600)\n"
            "  --client-budget N   work a client address may do on the HTTP threads per second, in nozzle solves\n"
            "                      (a batch item is 0.1); beyond it 429 + Retry-After (default 100; 0 = no limit)\n"
            "  --job-rate N        jobs (202 answers) a client address may create per second, bursts of 5 s\n"
            "                      worth; beyond it 429 + Retry-After (default 20; 0 = no limit)\n"
            "  --job-retention-s S finished point and powder jobs are deleted S after creation (default 86400;\n"
            "                      0 = kept); map grids are kept\n"
            "  --job-retention-max N  ... and beyond the N newest finished ones (default 100000)\n"
            "  --lease-s S         several daemons on one file: a job or a solve whose owner stops renewing for S\n"
            "                      is taken over (default 30; a killed owner on this host at once)\n"
            "  --probe-interval-s S  check the storage this often (default 1): the WAL and database are the\n"
            "                      files opened, a write beside them succeeds; else /readyz is 503\n");
}

static int parse_listen(const char *arg, pd_server_config *cfg)
{
    const char *colon = strrchr(arg, ':');
    if (!colon || colon == arg || (size_t)(colon - arg) >= sizeof cfg->listen_addr) return -1;
    char *end = NULL;
    long port = strtol(colon + 1, &end, 10);
    if (!*(colon + 1) || *end || port < 0 || port > 65535) return -1;
    memcpy(cfg->listen_addr, arg, (size_t)(colon - arg));
    cfg->listen_addr[colon - arg] = '\0';
    cfg->port = (int)port;
    return 0;
}

/* The real-valued options: name, range, unit, where they go. */
typedef struct real_option {
    int c;
    const char *name, *unit;
    double lo, hi;
} real_option;

static const real_option real_options[] = {
    {'L', "lease-s", "seconds", 1, 3600},
    {'J', "job-rate", "jobs per second", 0, 1e6},
    {'R', "job-retention-s", "seconds", 0, 3.2e8},
    {'X', "job-retention-max", "jobs", 0, 1e9},
    {'B', "client-budget", "units per second", 0, 1e6},
    {'P', "probe-interval-s", "seconds", 0.05, 600},
};

static int parse_real_option(int c, const char *arg, pd_server_config *cfg)
{
    for (size_t i = 0; i < sizeof real_options / sizeof real_options[0]; i++) {
        const real_option *o = &real_options[i];
        if (o->c != c) continue;
        char *end = NULL;
        double v = strtod(arg, &end);
        if (!*arg || *end || !(v >= o->lo && v <= o->hi)) {
            fprintf(stderr, "polydepd: --%s wants %g..%g %s, got '%s'\n", o->name, o->lo, o->hi, o->unit, arg);
            return -1;
        }
        if (c == 'L') cfg->lease_s = v;
        if (c == 'J') cfg->job_rate_per_s = v;
        if (c == 'R') cfg->job_retention_s = v;
        if (c == 'X') cfg->job_retention_max = (long)v;
        if (c == 'B') cfg->client_budget_per_s = v;
        if (c == 'P') cfg->probe_interval_s = v;
        return 0;
    }
    return -1;
}

static int parse_count(const char *arg, int lo, int hi, int *out)
{
    char *end = NULL;
    long v = strtol(arg, &end, 10);
    if (!*arg || *end || v < lo || v > hi) return -1;
    *out = (int)v;
    return 0;
}

int main(int argc, char **argv)
{
    pd_server_config cfg;
    pd_server srv;
    pd_error err = {{0}};
    const char *port_file = NULL;
    int migrate_only = 0;
    pd_server_config_defaults(&cfg);

    static const struct option opts[] = {{"listen", required_argument, NULL, 'l'},
                                         {"db", required_argument, NULL, 'd'},
                                         {"workers", required_argument, NULL, 'w'},
                                         {"solve-threads", required_argument, NULL, 's'},
                                         {"http-threads", required_argument, NULL, 't'},
                                         {"port-file", required_argument, NULL, 'p'},
                                         {"migrate-only", no_argument, NULL, 'm'},
                                         {"mesh", required_argument, NULL, 'M'},
                                         {"method", required_argument, NULL, 'e'},
                                         {"queue-limit", required_argument, NULL, 'q'},
                                         {"wait-s", required_argument, NULL, 'W'},
                                         {"token-file", required_argument, NULL, 'T'},
                                         {"no-precompute", no_argument, NULL, 'n'},
                                         {"no-finer-precompute", no_argument, NULL, 'F'},
                                         {"conn-limit", required_argument, NULL, 'C'},
                                         {"per-ip-limit", required_argument, NULL, 'I'},
                                         {"conn-timeout-s", required_argument, NULL, 'O'},
                                         {"probe-interval-s", required_argument, NULL, 'P'},
                                         {"client-budget", required_argument, NULL, 'B'},
                                         {"job-rate", required_argument, NULL, 'J'},
                                         {"lease-s", required_argument, NULL, 'L'},
                                         {"job-retention-s", required_argument, NULL, 'R'},
                                         {"job-retention-max", required_argument, NULL, 'X'},
                                         {"help", no_argument, NULL, 'h'},
                                         {"version", no_argument, NULL, 'V'},
                                         {NULL, 0, NULL, 0}};
    int c;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'l':
            if (parse_listen(optarg, &cfg)) {
                fprintf(stderr, "polydepd: --listen wants ADDR:PORT, e.g. 127.0.0.1:8080, got '%s'\n", optarg);
                return 2;
            }
            break;
        case 'd':
            if (strlen(optarg) >= sizeof cfg.db_path) {
                fprintf(stderr, "polydepd: --db path too long\n");
                return 2;
            }
            snprintf(cfg.db_path, sizeof cfg.db_path, "%s", optarg);
            break;
        case 'w':
            if (parse_count(optarg, 1, 256, &cfg.workers)) {
                fprintf(stderr, "polydepd: --workers wants 1..256, got '%s'\n", optarg);
                return 2;
            }
            break;
        case 's':
            if (parse_count(optarg, 1, PD_TEAM_MAX, &cfg.solve_threads)) {
                fprintf(stderr, "polydepd: --solve-threads wants 1..%d, got '%s'\n", PD_TEAM_MAX, optarg);
                return 2;
            }
            break;
        case 't':
            if (parse_count(optarg, 1, 64, &cfg.http_threads)) {
                fprintf(stderr, "polydepd: --http-threads wants 1..64, got '%s'\n", optarg);
                return 2;
            }
            break;
        case 'p':
            port_file = optarg;
            break;
        case 'm':
            migrate_only = 1;
            break;
        case 'M':
            if (strcmp(optarg, "coarse") && strcmp(optarg, "standard") && strcmp(optarg, "fine")) {
                fprintf(stderr, "polydepd: --mesh wants coarse, standard or fine, got '%s'\n", optarg);
                return 2;
            }
            snprintf(cfg.mesh, sizeof cfg.mesh, "%s", optarg);
            break;
        case 'e': {
            pd_impact_method m;
            if (pd_impact_method_parse(optarg, &m)) {
                fprintf(stderr, "polydepd: --method wants ale or erosion, got '%s'\n", optarg);
                return 2;
            }
            cfg.method = (int)m;
            break;
        }
        case 'q': {
            int q = 0;
            if (parse_count(optarg, 1, 100000, &q)) {
                fprintf(stderr, "polydepd: --queue-limit wants 1..100000, got '%s'\n", optarg);
                return 2;
            }
            cfg.queue_limit = (unsigned)q;
            break;
        }
        case 'W': {
            char *end = NULL;
            double w = strtod(optarg, &end);
            if (!*optarg || *end || !(w >= 0 && w <= 60)) {
                fprintf(stderr, "polydepd: --wait-s wants 0..60 seconds, got '%s'\n", optarg);
                return 2;
            }
            cfg.default_wait_s = w;
            break;
        }
        case 'T':
            if (pd_auth_token_load(optarg, cfg.token, sizeof cfg.token, &err)) {
                fprintf(stderr, "polydepd: %s\n", err.msg);
                return 2;
            }
            break;
        case 'n':
            cfg.no_precompute = 1;
            break;
        case 'F':
            cfg.no_finer_precompute = 1;
            break;
        case 'L':
        case 'J':
        case 'R':
        case 'X':
        case 'B':
        case 'P': /* real-valued settings (issue 15), one table */
            if (parse_real_option(c, optarg, &cfg)) return 2;
            break;
        case 'C':
        case 'I':
        case 'O': { /* connection limits (issue 8): --conn-limit, --per-ip-limit, --conn-timeout-s */
            int v = 0, lo = c == 'I' ? 0 : 1, hi = c == 'O' ? 3600 : 1000000;
            if (parse_count(optarg, lo, hi, &v)) {
                fprintf(stderr, "polydepd: --%s wants %d..%d, got '%s'\n",
                        c == 'C'   ? "conn-limit"
                        : c == 'I' ? "per-ip-limit"
                                   : "conn-timeout-s",
                        lo, hi, optarg);
                return 2;
            }
            *(c == 'C' ? &cfg.conn_limit : c == 'I' ? &cfg.per_ip_limit : &cfg.conn_timeout_s) = (unsigned)v;
            break;
        }
        case 'h':
            usage(stdout);
            return 0;
        case 'V':
            printf("%s %s (solver %s)\n", PD_NAME, PD_VERSION, PD_SOLVER_MODEL_VERSION);
            return 0;
        default:
            usage(stderr);
            return 2;
        }
    }
    if (optind < argc) {
        fprintf(stderr, "polydepd: unexpected argument '%s'\n", argv[optind]);
        usage(stderr);
        return 2;
    }

    if (migrate_only) {
        int v = 0;
        if (pd_db_migrate_path(cfg.db_path, &v, &err)) {
            fprintf(stderr, "polydepd: %s\n", err.msg);
            return 1;
        }
        fprintf(stderr, "level=info msg=migrated db=%s schema_version=%d\n", PD_LOGQ(cfg.db_path), v);
        return 0;
    }

    const char *env_token = getenv("POLYDEP_TOKEN");
    if (!cfg.token[0] && env_token && *env_token) {
        if (strlen(env_token) < 16 || strlen(env_token) >= sizeof cfg.token) {
            fprintf(stderr, "polydepd: POLYDEP_TOKEN must be 16 to %zu characters\n", sizeof cfg.token - 1);
            return 2;
        }
        snprintf(cfg.token, sizeof cfg.token, "%s", env_token);
    }
    /* GSL's default handler aborts the process; turn it off before any thread starts (GSL manual,
     * "Error Handling") — the solver checks every return code. */
    gsl_set_error_handler_off();

    /* Block the stop signals in every thread; main waits for them with sigwait. */
    sigset_t stop;
    sigemptyset(&stop);
    sigaddset(&stop, SIGINT);
    sigaddset(&stop, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop, NULL);
    signal(SIGPIPE, SIG_IGN);

    cfg.dispatch = pd_routes_dispatch;
    cfg.first_start = pd_maps_first_start;
    if (pd_server_start(&srv, &cfg, &err)) {
        fprintf(stderr, "polydepd: %s\n", err.msg);
        pd_server_stop(&srv);
        return 1;
    }
    fprintf(stderr,
            "level=info msg=listening addr=%s port=%d db=%s schema_version=%d workers=%d mesh=%s queue_limit=%u "
            "token=%s substrates=%zu\n",
            cfg.listen_addr, srv.port, PD_LOGQ(cfg.db_path), srv.schema_version, cfg.workers, cfg.mesh, cfg.queue_limit,
            cfg.token[0] ? "configured" : "none", srv.substrates.n);
    if (port_file) {
        FILE *f = fopen(port_file, "w");
        if (f) {
            fprintf(f, "%d\n", srv.port);
            fclose(f);
        }
    }
    /* Type=notify: ready once migrated and listening (a no-op outside systemd). */
    if (pd_notify("READY=1\nSTATUS=serving", &err))
        fprintf(stderr, "level=warn msg=notify error=%s\n", PD_LOGQ(err.msg));
    int sig = 0;
    sigwait(&stop, &sig);
    fprintf(stderr, "level=info msg=stopping signal=%s\n", sig == SIGINT ? "SIGINT" : "SIGTERM");
    if (pd_notify("STOPPING=1", &err)) fprintf(stderr, "level=warn msg=notify error=%s\n", PD_LOGQ(err.msg));
    pd_server_stop(&srv);
    fprintf(stderr, "level=info msg=stopped\n");
    return 0;
}
