/* test_nginx.c — the shipped deploy/nginx.conf, run by Debian's nginx on loopback in front of two real
 * daemons: requests are spread over both, a daemon going down fails no request the other can serve,
 * oversized bodies stop at nginx, and map GETs are answered from nginx's cache. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include "daemon.h"
#include "deploy_util.h"
#include "harness.h"

/* The deployment tests need no solves: no background map on first start. */
static const char *const quiet_daemon[] = {"--no-precompute", "--no-finer-precompute", NULL};

typedef struct {
    pid_t pid;
    int port;
    char dir[64];
    char access_log[128];
} pd_nginx;

/* Write deploy/nginx.conf into a fresh prefix with its ports and paths pointed at the test's, start
 * `nginx -g 'daemon off;'` and wait until GET /healthz through it answers 200. 0 on success; on failure
 * why holds the reason. */
static int nginx_start(pd_nginx *n, int port_a, int port_b, char *why, size_t why_size)
{
    char src[4096], conf[160], errlog[160], buf[256];
    memset(n, 0, sizeof *n);
    char *out = NULL;
    if (pd_run_capture("command -v nginx || test -x /usr/sbin/nginx", &out) != 0) {
        snprintf(why, why_size, "nginx is not installed (make deps installs Debian's nginx)");
        free(out);
        return -1;
    }
    free(out);
    const char *bin = access("/usr/sbin/nginx", X_OK) == 0 ? "/usr/sbin/nginx" : "nginx";
    snprintf(n->dir, sizeof n->dir, "/tmp/pd-test-nginx-XXXXXX");
    if (!mkdtemp(n->dir) || chmod(n->dir, 0755) != 0) { /* the workers (www-data) walk into it */
        snprintf(why, why_size, "mkdtemp failed");
        return -1;
    }
    char *text = pd_read_file(pd_src_path("deploy/nginx.conf", src, sizeof src));
    if (!text) {
        snprintf(why, why_size, "cannot read deploy/nginx.conf");
        return -1;
    }
    n->port = pd_free_port();
    snprintf(n->access_log, sizeof n->access_log, "%s/access.log", n->dir);
    char to[9][160];
    const char *from[9] = {"pid /run/nginx.pid;", "/var/log/nginx/error.log", "/var/log/nginx/polydep.access.log",
                           "/var/lib/nginx/body", "/var/lib/nginx/proxy",     "/var/cache/nginx/polydep",
                           "listen 80;",          "server 127.0.0.1:8081 ",   "server 127.0.0.1:8082 "};
    snprintf(to[0], sizeof to[0], "pid %s/nginx.pid;", n->dir);
    snprintf(to[1], sizeof to[1], "%s/error.log", n->dir);
    snprintf(to[2], sizeof to[2], "%s", n->access_log);
    snprintf(to[3], sizeof to[3], "%s/body", n->dir);
    snprintf(to[4], sizeof to[4], "%s/proxy", n->dir);
    snprintf(to[5], sizeof to[5], "%s/cache", n->dir);
    snprintf(to[6], sizeof to[6], "listen 127.0.0.1:%d;", n->port);
    snprintf(to[7], sizeof to[7], "server 127.0.0.1:%d ", port_a);
    snprintf(to[8], sizeof to[8], "server 127.0.0.1:%d ", port_b);
    for (int i = 0; i < 9 && text; i++) {
        int count = 0;
        text = pd_replace_all(text, from[i], to[i], &count);
        if (text && count != 1) {
            snprintf(why, why_size, "deploy/nginx.conf: expected '%s' once, found it %d times (update the test)",
                     from[i], count);
            free(text);
            return -1;
        }
    }
    snprintf(conf, sizeof conf, "%s/nginx.conf", n->dir);
    snprintf(errlog, sizeof errlog, "%s/error.log", n->dir);
    if (!text || pd_write_file(conf, text) != 0) {
        free(text);
        snprintf(why, why_size, "cannot write %s", conf);
        return -1;
    }
    free(text);

    char prefix[80];
    snprintf(prefix, sizeof prefix, "%s/", n->dir);
    pid_t pid = fork();
    if (pid < 0) return -1;
    if (pid == 0) {
        FILE *log = freopen(errlog, "a", stderr);
        (void)log;
        execlp(bin, bin, "-p", prefix, "-c", conf, "-e", errlog, "-g", "daemon off;", (char *)NULL);
        _exit(127);
    }
    n->pid = pid;
    pd_test_daemon probe = {.port = n->port};
    for (int i = 0; i < 200; i++) { /* 10 s */
        pd_http_reply r;
        if (pd_http(&probe, "GET", "/healthz", NULL, 0, NULL, &r) == 0 && r.status == 200) {
            pd_http_reply_free(&r);
            return 0;
        }
        pd_http_reply_free(&r);
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid) {
            n->pid = 0;
            char *e = pd_read_file(errlog);
            snprintf(buf, sizeof buf, "%.200s", e ? e : "");
            free(e);
            snprintf(why, why_size, "nginx exited at start: %s", buf);
            return -1;
        }
        pd_sleep_ms(50);
    }
    snprintf(why, why_size, "nginx did not answer /healthz on port %d within 10 s", n->port);
    return -1;
}

static void nginx_stop(pd_nginx *n)
{
    if (n->pid > 0) {
        int st;
        kill(n->pid, SIGTERM);
        for (int i = 0; i < 200 && waitpid(n->pid, &st, WNOHANG) != n->pid; i++)
            pd_sleep_ms(50);
        if (kill(n->pid, 0) == 0) {
            kill(n->pid, SIGKILL);
            waitpid(n->pid, &st, 0);
        }
        n->pid = 0;
    }
    if (n->dir[0] && strncmp(n->dir, "/tmp/pd-test-nginx-", 19) == 0 && !getenv("PD_TEST_KEEP")) {
        char cmd[128];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", n->dir);
        if (system(cmd) != 0) fprintf(stderr, "cleanup of %s failed\n", n->dir);
    }
}

typedef pd_http_reply reply;

/* One request through nginx on port, with one extra header line or none. */
static int request_h(int port, const char *method, const char *path, const char *body, size_t body_len,
                     const char *header, reply *r)
{
    pd_test_daemon front = {.port = port};
    const char *const headers[] = {"Content-Type: application/json", header, NULL};
    return pd_http(&front, method, path, body, body_len, headers, r);
}

static int request(int port, const char *method, const char *path, const char *body, size_t body_len, reply *r)
{
    return request_h(port, method, path, body, body_len, NULL, r);
}

/* From nginx's access log: how many requests for path the daemon on port finally served (the last
 * address in $upstream_addr), and how many were retried after a failed first try on port_failed. */
static void count_upstreams(const char *log_path, const char *path, int port, int port_failed, int *served,
                            int *retried)
{
    char want_last[64], want_retry[96], match[160];
    snprintf(want_last, sizeof want_last, "127.0.0.1:%d\"", port);
    snprintf(want_retry, sizeof want_retry, "upstream=\"127.0.0.1:%d, 127.0.0.1:%d\"", port_failed, port);
    snprintf(match, sizeof match, "\"GET %s ", path);
    *served = *retried = 0;
    pd_sleep_ms(200); /* nginx logs after it has sent the response */
    char *log = pd_read_file(log_path);
    for (char *line = log; line && *line;) {
        char *eol = strchr(line, '\n');
        if (eol) *eol = '\0';
        char *up = strstr(line, "upstream=\"");
        if (up && strstr(line, match)) {
            char *close = strchr(up + 10, '"');
            if (close && (size_t)(close + 1 - up) >= strlen(want_last) &&
                strncmp(close + 1 - strlen(want_last), want_last, strlen(want_last)) == 0)
                (*served)++;
            if (strstr(line, want_retry)) (*retried)++;
        }
        line = eol ? eol + 1 : line + strlen(line);
    }
    free(log);
}

/* Two daemons and nginx in front; the test body runs between start and a cleanup that always happens
 * (a failed expectation returns from the body, not past the cleanup). */
typedef struct {
    pd_test_daemon a, b;
    pd_nginx ng;
} pd_front;

static void spread_failover_buffering(pd_test_ctx *t, pd_front *f)
{
    pd_test_daemon a = f->a, b = f->b; /* ports only; the processes are stopped through f */
    pd_nginx ng = f->ng;
    reply r;

    /* 20 independent requests: all answered, both daemons take a share. */
    int ok = 0;
    for (int i = 0; i < 20; i++) {
        if (request(ng.port, "GET", "/v1/version", NULL, 0, &r) == 0 && r.status == 200 && strstr(r.body, "solver"))
            ok++;
        pd_http_reply_free(&r);
    }
    int on_a, on_b, retried;
    count_upstreams(ng.access_log, "/v1/version", a.port, b.port, &on_a, &retried);
    count_upstreams(ng.access_log, "/v1/version", b.port, a.port, &on_b, &retried);
    pd_test_note(t, "20 GETs through nginx: %d on daemon A, %d on daemon B", on_a, on_b);
    PD_EXPECT_INT(ok, 20, "GET /v1/version answered 200 through nginx");
    PD_EXPECT_INT(on_a + on_b, 20, "requests logged with an upstream");
    PD_EXPECT(on_a >= 5 && on_b >= 5, "requests not spread: A %d, B %d", on_a, on_b);

    /* Bodies over the daemons' 64 KiB limit stop at nginx (413) and never reach a daemon. */
    size_t big = 100 * 1024;
    char *body = malloc(big);
    PD_EXPECT(body != NULL, "malloc");
    memset(body, ' ', big);
    body[0] = '{';
    body[big - 1] = '}';
    int rc = request(ng.port, "POST", "/v1/version", body, big, &r);
    free(body);
    long big_status = r.status;
    pd_http_reply_free(&r);
    PD_EXPECT(rc == 0 && big_status == 413, "100 KiB body: expected 413 from nginx, got %ld", big_status);

    /* Daemon A dies (SIGKILL, no goodbye): every request still succeeds, now all on B; the first one that
     * tried A was retried on B by nginx. */
    pd_daemon_stop(&f->a, 1);
    ok = 0;
    for (int i = 0; i < 20; i++) {
        if (request(ng.port, "GET", "/v1/version", NULL, 0, &r) == 0 && r.status == 200) ok++;
        pd_http_reply_free(&r);
    }
    int on_b2;
    count_upstreams(ng.access_log, "/v1/version", b.port, a.port, &on_b2, &retried);
    pd_test_note(t, "after A was killed: %d/20 answered, %d more on B, %d retried from A to B", ok, on_b2 - on_b,
                 retried);
    PD_EXPECT_INT(ok, 20, "requests answered 200 after daemon A was killed");
    PD_EXPECT_INT(on_b2 - on_b, 20, "requests served by B after A died");
    PD_EXPECT(retried >= 1, "no request shows nginx's retry from A to B in the access log");

    /* Control: with both daemons gone nginx cannot answer, so the 200s above were the daemons'. */
    pd_daemon_stop(&f->b, 1);
    rc = request(ng.port, "GET", "/v1/version", NULL, 0, &r);
    long none_status = r.status;
    pd_http_reply_free(&r);
    PD_EXPECT(rc == 0 && none_status == 502, "with no daemon up: expected 502, got %ld", none_status);
}

/* shared_db: B serves A's database file (as polydepd@.service instances do); args for both daemons. */
static int front_start(pd_test_ctx *t, pd_front *f, int shared_db, const char *const *args)
{
    char why[400] = "";
    memset(f, 0, sizeof *f);
    int rc = pd_daemon_start(&f->a, 0, args);
    if (!rc && shared_db) {
        f->b = f->a; /* same folder and database file; the folder is A's to clean up */
        f->b.pid = 0;
        f->b.port = 0;
        rc = pd_daemon_start(&f->b, 1, args);
        f->b.dir[0] = '\0';
    } else if (!rc) {
        rc = pd_daemon_start(&f->b, 0, args);
    }
    if (rc) {
        pd_test_fail(t, __FILE__, __LINE__, "a daemon did not start (logs in /tmp/pd-test-*)");
        return -1;
    }
    if (nginx_start(&f->ng, f->a.port, f->b.port, why, sizeof why)) {
        pd_test_fail(t, __FILE__, __LINE__, "%s", why);
        return -1;
    }
    return 0;
}

static void front_stop(pd_front *f)
{
    nginx_stop(&f->ng);
    pd_daemon_stop(&f->a, 0);
    pd_daemon_stop(&f->b, 0);
    pd_daemon_cleanup(&f->a);
    pd_daemon_cleanup(&f->b);
}

PD_TEST(api_nginx, nginx_spreads_fails_over_and_buffers)
{
    pd_front f;
    if (front_start(t, &f, 0, quiet_daemon) == 0) spread_failover_buffering(t, &f);
    front_stop(&f);
}

/* A map document with a point not computed yet (eta null; the "layout" text also says "null"). */
static int has_null_cell(const char *body)
{
    return strstr(body, "[null") || strstr(body, ",null");
}

/* Map GETs through nginx, with both daemons on one database (polydepd@.service style) solving on the
 * coarse mesh: a map still being filled is never cached (the daemon says no-store); a complete one is
 * fetched from a daemon once and then answered by nginx (X-Cache-Status HIT), also after both daemons
 * are gone. */
static void map_cache(pd_test_ctx *t, pd_front *f, const char *auth)
{
    reply r;
    static const char body[] =
        "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8.96,2.7],\"diameters_um\":[20]}";
    int rc = request_h(f->ng.port, "POST", "/v1/maps", body, sizeof body - 1, auth, &r);
    char job[160] = "";
    const char *loc = strstr(r.body, "\"location\":\"");
    if (loc) sscanf(loc + 12, "%159[^\"]", job);
    long post_status = r.status;
    pd_http_reply_free(&r);
    PD_EXPECT(rc == 0 && post_status == 202 && job[0] == '/', "POST /v1/maps through nginx: %ld, job '%s'", post_status,
              job);

    /* While the job runs the map is partial and every GET goes to a daemon (MISS, not stored); the first
     * complete answer is fetched once more (MISS) and stored; after it nginx answers (HIT). 60 s at most. */
    int partial_gets = 0, partial_misses = 0, complete = 0;
    char first[4096] = "", first_cache[32] = "";
    for (long long t0 = pd_now_ms(); !complete && pd_now_ms() - t0 < 60000;) {
        rc = request(f->ng.port, "GET", "/v1/maps/pa6?velocity_m_s=300", NULL, 0, &r);
        if (rc == 0 && r.status == 200 && has_null_cell(r.body)) {
            partial_gets++;
            partial_misses += strcmp(r.cache_status, "MISS") == 0;
        } else if (rc == 0 && r.status == 200) {
            complete = 1;
            snprintf(first, sizeof first, "%s", r.body);
            snprintf(first_cache, sizeof first_cache, "%s", r.cache_status);
        }
        pd_http_reply_free(&r);
        if (!complete) pd_sleep_ms(100);
    }
    PD_EXPECT(complete, "the map was not complete within 60 s");
    PD_EXPECT(partial_misses == partial_gets, "a partial map was answered from nginx's cache (%d of %d MISS)",
              partial_misses, partial_gets);
    PD_EXPECT(strcmp(first_cache, "MISS") == 0, "first complete map: X-Cache-Status '%s'", first_cache);
    int job_done = 0; /* the job row follows the last result within moments */
    for (long long t0 = pd_now_ms(); !job_done && pd_now_ms() - t0 < 10000; pd_sleep_ms(job_done ? 0 : 50)) {
        rc = request(f->ng.port, "GET", job, NULL, 0, &r);
        job_done = rc == 0 && strstr(r.body, "\"state\":\"done\"") != NULL;
        pd_http_reply_free(&r);
    }
    PD_EXPECT(job_done, "map complete but job %s not done within 10 s", job);
    for (int i = 0; i < 2; i++) {
        rc = request(f->ng.port, "GET", "/v1/maps/pa6?velocity_m_s=300", NULL, 0, &r);
        int ok = rc == 0 && r.status == 200 && strcmp(first, r.body) == 0 && strcmp(r.cache_status, "HIT") == 0;
        char cache[32];
        snprintf(cache, sizeof cache, "%s", r.cache_status);
        pd_http_reply_free(&r);
        PD_EXPECT(ok, "GET %d after the complete map: status %ld, X-Cache-Status '%s'", i + 2, r.status, cache);
    }
    int on_a, on_b, retried;
    count_upstreams(f->ng.access_log, "/v1/maps/pa6?velocity_m_s=300", f->a.port, f->b.port, &on_a, &retried);
    count_upstreams(f->ng.access_log, "/v1/maps/pa6?velocity_m_s=300", f->b.port, f->a.port, &on_b, &retried);
    pd_test_note(t, "map GETs: %d partial (all MISS), then MISS, HIT, HIT; %d reached a daemon", partial_gets,
                 on_a + on_b);
    PD_EXPECT_INT(on_a + on_b, partial_gets + 1, "map GETs that reached a daemon");

    /* Both daemons gone: nginx still answers the cached map, and nothing else. */
    pd_daemon_stop(&f->a, 1);
    pd_daemon_stop(&f->b, 1);
    rc = request(f->ng.port, "GET", "/v1/maps/pa6?velocity_m_s=300", NULL, 0, &r);
    int cached_ok = rc == 0 && r.status == 200 && strcmp(r.body, first) == 0 && strcmp(r.cache_status, "HIT") == 0;
    long st = r.status;
    pd_http_reply_free(&r);
    PD_EXPECT(cached_ok, "with no daemon up the cached map was not served (status %ld)", st);
    rc = request(f->ng.port, "GET", "/v1/version", NULL, 0, &r);
    st = r.status;
    pd_http_reply_free(&r);
    PD_EXPECT(rc == 0 && st == 502, "with no daemon up /v1/version: expected 502, got %ld", st);
}

PD_TEST(api_nginx, nginx_caches_complete_map_gets)
{
    char dir[] = "/tmp/pd-test-XXXXXX", token_file[64];
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    snprintf(token_file, sizeof token_file, "%s/token", dir);
    const char *token = "test-token-0123456789abcdef";
    PD_EXPECT(pd_write_file(token_file, token) == 0, "write token");
    const char *const args[] = {"--no-precompute",
                                "--no-finer-precompute",
                                "--mesh",
                                "coarse",
                                "--workers",
                                "1",
                                "--token-file",
                                token_file,
                                NULL};
    char auth[80];
    snprintf(auth, sizeof auth, "Authorization: Bearer %s", token);
    pd_front f;
    if (front_start(t, &f, 1, args) == 0) map_cache(t, &f, auth);
    front_stop(&f);
    unlink(token_file);
    rmdir(dir);
}
