/* fuzz_http_request.c — libFuzzer target: raw bytes as an HTTP request to the real request path.
 *
 * One polydepd server (pd_server_start: libmicrohttpd, routes, validation, cache, workers) runs inside
 * the fuzzer process on a loopback port with its own SQLite file; each input is written to a fresh TCP
 * connection, the write side is shut, and the answer is read to the end. This covers URL and
 * query-string handling (MHD's parser and ours: routes, path parameters, pd_http_arg, number arguments),
 * headers, bodies (Content-Length and chunked) and every handler the bytes reach, under ASan/UBSan. The
 * check besides "no crash": whatever comes back is an HTTP/1.x response, and the server still answers
 * /healthz afterwards (checked every 256 inputs). Run with -close_fd_mask=2 to mute the request log. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>
#include "routes.h"
#include "server.h"

#define CHECK(c)                                                                                                       \
    do {                                                                                                               \
        if (!(c)) __builtin_trap();                                                                                    \
    } while (0)

static pd_server srv;
static int port;

static void stop_server(void)
{
    pd_server_stop(&srv);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    static char dir[] = "/tmp/pd-fuzz-http-XXXXXX";
    pd_server_config cfg;
    pd_error err = {{0}};
    signal(SIGPIPE, SIG_IGN);
    if (!mkdtemp(dir)) return 0;
    pd_server_config_defaults(&cfg);
    cfg.port = 0;
    cfg.workers = 1;
    cfg.http_threads = 1;
    cfg.conn_timeout_s = 2;
    snprintf(cfg.db_path, sizeof cfg.db_path, "%s/polydep.db", dir);
    cfg.no_precompute = 1; /* no background solves; no token either, so write endpoints refuse (403) */
    snprintf(cfg.mesh, sizeof cfg.mesh, "coarse");
    cfg.dispatch = pd_routes_dispatch;
    if (pd_server_start(&srv, &cfg, &err) != PD_OK) {
        fprintf(stderr, "fuzz_http_request: cannot start the server: %s\n", err.msg);
        abort();
    }
    port = srv.port;
    atexit(stop_server);
    return 0;
}

static const char *find_header(const char *s, const char *name)
{
    size_t n = strlen(name);
    for (; *s; s++)
        if (strncasecmp(s, name, n) == 0) return s;
    return NULL;
}

/* Send data on a new connection, read the reply (up to cap bytes kept) until EOF or 2 s of silence. */
static size_t roundtrip(const uint8_t *data, size_t size, char *reply, size_t cap)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return 0;
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    /* An incomplete request is never answered, and MHD 0.9.75 keeps a half-closed connection with a
     * partial request line until its inactivity timeout: wait 25 ms for the first bytes, then reset. */
    struct timeval tv = {0, 25000};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    struct linger lg = {1, 0};
    setsockopt(fd, SOL_SOCKET, SO_LINGER, &lg, sizeof lg);
    setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        close(fd);
        return 0;
    }
    size_t off = 0;
    while (off < size) {
        ssize_t w = send(fd, data + off, size - off, MSG_NOSIGNAL);
        if (w <= 0) break;
        off += (size_t)w;
    }
    shutdown(fd, SHUT_WR);
    /* MHD keeps a keep-alive connection open after a half-close until its inactivity timeout, so read
     * one response: the headers, then Content-Length bytes (chunked or unknown: until EOF or silence). */
    size_t got = 0, kept = 0;
    char buf[8192];
    long want = -1;
    for (;;) {
        ssize_t r = recv(fd, buf + got, sizeof buf - 1 - got, 0);
        if (r <= 0) break;
        got += (size_t)r;
        buf[got] = '\0';
        char *end = strstr(buf, "\r\n\r\n");
        if (end && want < 0) {
            const char *cl = find_header(buf, "\r\nContent-Length:");
            want = cl && cl < end ? (long)(end + 4 - buf) + strtol(cl + 17, NULL, 10) : 0;
            if (!cl || cl > end) want = (long)sizeof buf; /* chunked: until EOF or 25 ms of silence */
        }
        if ((want >= 0 && (long)got >= want) || got >= sizeof buf - 1) break;
    }
    kept = got < cap ? got : cap;
    memcpy(reply, buf, kept);
    close(fd);
    return kept;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static unsigned long runs;
    char reply[64];
    if (!port) return 0;
    struct timeval t0, t1;
    gettimeofday(&t0, NULL);
    size_t n = roundtrip(data, size, reply, sizeof reply);
    gettimeofday(&t1, NULL);
    double ms = 1e3 * (double)(t1.tv_sec - t0.tv_sec) + 1e-3 * (double)(t1.tv_usec - t0.tv_usec);
    if (getenv("PD_FUZZ_TRACE") && ms > 20)
        dprintf(1, "slow %.1f ms: %.*s\n", ms, (int)(size < 60 ? size : 60), (const char *)data);
    if (n >= 8) CHECK(memcmp(reply, "HTTP/1.", 7) == 0);
    if (++runs % 256 == 0) {
        static const char health[] = "GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
        n = roundtrip((const uint8_t *)health, sizeof health - 1, reply, sizeof reply);
        CHECK(n >= 12 && memcmp(reply, "HTTP/1.1 200", 12) == 0);
    }
    return 0;
}
