/* daemon.c — start/stop a real polydepd for the API tests and speak HTTP to it with libcurl. */
#include <curl/curl.h>
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include "daemon.h"
#include "harness.h"

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

int pd_daemon_scratch(pd_test_daemon *d, int keep_dir)
{
    if (!keep_dir || !d->dir[0]) {
        memset(d, 0, sizeof *d);
        snprintf(d->dir, sizeof d->dir, "/tmp/pd-test-XXXXXX");
        if (!mkdtemp(d->dir)) return -1;
        snprintf(d->db_path, sizeof d->db_path, "%s/polydep.db", d->dir);
        snprintf(d->log_path, sizeof d->log_path, "%s/polydepd.log", d->dir);
    }
    return 0;
}

int pd_daemon_start(pd_test_daemon *d, int keep_dir, const char *const *extra_args)
{
    char bin[4096], port_file[600];
    if (pd_daemon_scratch(d, keep_dir)) return -1;
    snprintf(port_file, sizeof port_file, "%s/port", d->dir);
    unlink(port_file);
    /* PD_TEST_DAEMON_BIN names another binary next to run_tests (polydepd_torture for test_alloc_torture). */
    const char *name = getenv("PD_TEST_DAEMON_BIN");
    pd_test_bin(name && *name ? name : "polydepd", bin, sizeof bin);

    const char *argv[64];
    int n = 0;
    argv[n++] = bin;
    argv[n++] = "--listen";
    argv[n++] = "127.0.0.1:0";
    argv[n++] = "--db";
    argv[n++] = d->db_path;
    argv[n++] = "--port-file";
    argv[n++] = port_file;
    for (int i = 0; extra_args && extra_args[i] && n < 62; i++)
        argv[n++] = extra_args[i];
    argv[n] = NULL;

    pid_t pid = fork();
    if (pid < 0) return -1;
    if (pid == 0) {
        /* the daemon must not hold the test runner's output pipe, and dies with the test runner */
        FILE *log = freopen(d->log_path, "a", stderr);
        FILE *out = freopen("/dev/null", "w", stdout);
        (void)log;
        (void)out;
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        execv(bin, (char *const *)argv);
        _exit(127);
    }
    d->pid = pid;
    for (int i = 0; i < 300; i++) { /* up to 15 s (sanitizer builds start slowly) */
        FILE *f = fopen(port_file, "r");
        if (f) {
            int port = 0;
            if (fscanf(f, "%d", &port) == 1 && port > 0) d->port = port;
            fclose(f);
            if (d->port) {
                pd_http_reply r;
                if (pd_http(d, "GET", "/healthz", NULL, 0, NULL, &r) == 0 && r.status == 200) {
                    pd_http_reply_free(&r);
                    return 0;
                }
                pd_http_reply_free(&r);
            }
        }
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid) {
            d->pid = 0;
            return -1;
        }
        sleep_ms(50);
    }
    pd_daemon_stop(d, 1);
    return -1;
}

int pd_daemon_alive(pd_test_daemon *d)
{
    int st;
    if (d->pid <= 0) return 0;
    if (waitpid(d->pid, &st, WNOHANG) == d->pid) {
        d->pid = 0;
        return 0;
    }
    return 1;
}

int pd_daemon_stop(pd_test_daemon *d, int kill9)
{
    int st = 0;
    if (d->pid <= 0) return -1;
    kill(d->pid, kill9 ? SIGKILL : SIGTERM);
    for (int i = 0; i < 400; i++) { /* up to 20 s */
        pid_t r = waitpid(d->pid, &st, WNOHANG);
        if (r == d->pid) {
            d->pid = 0;
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        }
        if (r < 0 && errno != EINTR) break;
        sleep_ms(50);
    }
    kill(d->pid, SIGKILL);
    waitpid(d->pid, &st, 0);
    d->pid = 0;
    return -1;
}

void pd_daemon_cleanup(pd_test_daemon *d)
{
    char cmd[600];
    if (!d->dir[0] || strncmp(d->dir, "/tmp/pd-test-", 13) != 0) return;
    if (getenv("PD_TEST_KEEP")) return;
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", d->dir);
    if (system(cmd) != 0) fprintf(stderr, "cleanup of %s failed\n", d->dir);
    d->dir[0] = '\0';
}

static size_t on_body(char *data, size_t size, size_t nmemb, void *userp)
{
    pd_http_reply *r = userp;
    size_t n = size * nmemb;
    char *grown = realloc(r->body, r->len + n + 1);
    if (!grown) return 0;
    memcpy(grown + r->len, data, n);
    r->body = grown;
    r->len += n;
    r->body[r->len] = '\0';
    return n;
}

static void copy_header_value(const char *line, size_t n, char *dst, size_t dst_size)
{
    const char *v = memchr(line, ':', n);
    if (!v) return;
    v++;
    while (v < line + n && (*v == ' ' || *v == '\t'))
        v++;
    size_t len = (size_t)(line + n - v);
    while (len && (v[len - 1] == '\r' || v[len - 1] == '\n'))
        len--;
    if (len >= dst_size) len = dst_size - 1;
    memcpy(dst, v, len);
    dst[len] = '\0';
}

static size_t on_header(char *data, size_t size, size_t nmemb, void *userp)
{
    pd_http_reply *r = userp;
    size_t n = size * nmemb;
    if (n > 13 && strncasecmp(data, "content-type:", 13) == 0)
        copy_header_value(data, n, r->content_type, sizeof r->content_type);
    else if (n > 9 && strncasecmp(data, "location:", 9) == 0)
        copy_header_value(data, n, r->location, sizeof r->location);
    else if (n > 12 && strncasecmp(data, "retry-after:", 12) == 0)
        copy_header_value(data, n, r->retry_after, sizeof r->retry_after);
    else if (n > 15 && strncasecmp(data, "x-cache-status:", 15) == 0)
        copy_header_value(data, n, r->cache_status, sizeof r->cache_status);
    return n;
}

int pd_http(const pd_test_daemon *d, const char *method, const char *path, const char *body, size_t body_len,
            const char *const *headers, pd_http_reply *out)
{
    char url[1024];
    memset(out, 0, sizeof *out);
    CURL *c = curl_easy_init();
    if (!c) return -1;
    struct curl_slist *hl = NULL;
    for (int i = 0; headers && headers[i]; i++)
        hl = curl_slist_append(hl, headers[i]);
    if (body && !headers) hl = curl_slist_append(hl, "Content-Type: application/json");
    hl = curl_slist_append(hl, "Expect:");
    snprintf(url, sizeof url, "http://127.0.0.1:%d%s", d->port, path);
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
    if (strcmp(method, "HEAD") == 0) curl_easy_setopt(c, CURLOPT_NOBODY, 1L);
    if (body) {
        curl_easy_setopt(c, CURLOPT_POSTFIELDS, body);
        curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)body_len);
    }
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, hl);
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_body);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, out);
    curl_easy_setopt(c, CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(c, CURLOPT_HEADERDATA, out);
    curl_easy_setopt(c, CURLOPT_TIMEOUT, 120L);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    CURLcode rc = curl_easy_perform(c);
    if (rc == CURLE_OK) curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &out->status);
    curl_slist_free_all(hl);
    curl_easy_cleanup(c);
    if (!out->body) out->body = calloc(1, 1);
    return rc == CURLE_OK ? 0 : -1;
}

void pd_http_reply_free(pd_http_reply *r)
{
    free(r->body);
    r->body = NULL;
}
