/* test_hostile.c — slow and hostile clients over raw sockets (issue 8): slowloris partial requests, huge
 * headers, endless bodies (declared and chunked) and many connections from one address are cut off by the
 * configured limits (--per-ip-limit, --conn-timeout-s, the 64 KiB connection memory and body limits),
 * while a client from another address (127.0.0.2: all of 127/8 is loopback) is served throughout.
 * docs/security.md. */
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>
#include "harness.h"
#include "rawsock.h"
#include "svc.h"

/* One GET /healthz from src with Connection: close; the status, or -1. *secs gets the wall time. */
static int healthz_from(const char *src, int port, double *secs)
{
    double t0 = raw_now_s();
    int fd = raw_connect_from(src, port);
    if (fd < 0) return -1;
    static const char req[] = "GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
    char buf[256];
    int status = -1;
    if (raw_send_all(fd, req, sizeof req - 1) == 0 && raw_read_to_close(fd, 5, buf, sizeof buf) &&
        sscanf(buf, "HTTP/1.%*d %d", &status) != 1)
        status = -1;
    close(fd);
    if (secs) *secs = raw_now_s() - t0;
    return status;
}

static void hostile(pd_test_ctx *t, pd_test_daemon *dp)
{
    pd_test_daemon d;
    const char *extra[] = {"--per-ip-limit", "8", "--conn-timeout-s", "2", NULL};
    int started = svc_start(dp, 0, extra);
    d = *dp;
    PD_EXPECT(started == 0, "polydepd did not start (log in %s)", d.log_path);
    char buf[4096];
    double secs = 0, worst = 0;

    /* 1. Slowloris: three idle partial requests and three that trickle a header a byte at a time. */
    int idle[3], trickle[3];
    static const char partial[] = "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ";
    for (int i = 0; i < 3; i++) {
        idle[i] = raw_connect_from("127.0.0.1", d.port);
        trickle[i] = raw_connect_from("127.0.0.1", d.port);
        PD_EXPECT(idle[i] >= 0 && trickle[i] >= 0, "slowloris connect %d failed", i);
        PD_EXPECT(raw_send_all(idle[i], partial, sizeof partial - 1) == 0, "idle partial send");
        PD_EXPECT(raw_send_all(trickle[i], partial, sizeof partial - 1) == 0, "trickle partial send");
    }
    /* 2. Crowding one address: more connections from 127.0.0.1, each proven accepted by one keep-alive
     * request, until one is refused (closed unanswered); with the six above at most eight may be accepted.
     * (The start-up health check's connection may still count for a moment, so the refusal can come early.) */
    int fill[4], n_fill = 0, refused = 0;
    static const char keep[] = "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n";
    while (n_fill < 4 && !refused) {
        int f = raw_connect_from("127.0.0.1", d.port);
        PD_EXPECT(f >= 0, "filler connect failed");
        double t0 = raw_now_s();
        struct pollfd pf = {f, POLLIN, 0};
        ssize_t got = 0;
        if (raw_send_all(f, keep, sizeof keep - 1) == 0 && poll(&pf, 1, (int)(3000 * svc_slow())) == 1)
            got = recv(f, buf, sizeof buf - 1, 0);
        if (got > 0) {
            fill[n_fill++] = f;
            continue;
        }
        refused = 1;
        PD_EXPECT(raw_now_s() - t0 < 1.0 * svc_slow(), "the refused connection took %.2f s to close", raw_now_s() - t0);
        close(f);
    }
    PD_EXPECT(refused, "%d more connections from 127.0.0.1 accepted beyond the six slow ones, --per-ip-limit 8",
              n_fill);
    PD_EXPECT(6 + n_fill <= 8, "%d connections from 127.0.0.1 accepted, --per-ip-limit 8", 6 + n_fill);
    /* ... while a client from another address is served promptly, during 3 s of trickling. */
    double t_end = raw_now_s() + 3.0;
    int served = 0;
    while (raw_now_s() < t_end) {
        for (int i = 0; i < 3; i++)
            raw_send_all(trickle[i], "a", 1);
        int st = healthz_from("127.0.0.2", d.port, &secs);
        PD_EXPECT_INT(st, 200, "GET /healthz from 127.0.0.2 during the slowloris");
        if (secs > worst) worst = secs;
        served++;
        svc_sleep_ms(250);
    }
    PD_EXPECT(worst < 1.0 * svc_slow(), "the other client waited %.3f s for /healthz", worst);
    pd_test_note(t, "slowloris: %d requests from 127.0.0.2 served, slowest %.1f ms", served, 1e3 * worst);

    /* 3. The idle partial requests (and the idle fillers) were closed by the 2 s inactivity timeout. */
    for (int i = 0; i < 3; i++) {
        PD_EXPECT(raw_read_to_close(idle[i], 3, buf, sizeof buf) == 1, "idle partial request %d still open after 5 s",
                  i);
        close(idle[i]);
    }
    for (int i = 0; i < n_fill; i++) {
        PD_EXPECT(raw_read_to_close(fill[i], 1, buf, sizeof buf) == 1, "idle keep-alive filler %d still open", i);
        close(fill[i]);
    }
    /* Trickling under the inactivity timeout is not cut by MHD 0.9.75 (no header deadline; docs/security.md):
     * it only occupies its slots within the per-IP limit. Record what happened. */
    int trickle_open = 0;
    for (int i = 0; i < 3; i++) {
        trickle_open += raw_read_to_close(trickle[i], 0.05, buf, sizeof buf) == 0;
        close(trickle[i]);
    }
    pd_test_note(t, "trickling slowloris connections still open after 3 s: %d of 3 (bounded by --per-ip-limit)",
                 trickle_open);

    /* 4. A huge header and a flood of headers: 431 from the 64 KiB connection memory limit. */
    size_t big = 100 * 1024;
    char *req = malloc(big + 256);
    PD_EXPECT(req != NULL, "out of memory");
    int n = snprintf(req, 256, "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: ");
    memset(req + n, 'a', big);
    memcpy(req + n + big, "\r\n\r\n", 4);
    int fd = raw_connect_from("127.0.0.1", d.port);
    PD_EXPECT(fd >= 0, "connect");
    raw_send_all(fd, req, (size_t)n + big + 4); /* may fail half way: the server closes early */
    raw_read_to_close(fd, 3, buf, sizeof buf);
    close(fd);
    int status = 0;
    sscanf(buf, "HTTP/1.%*d %d", &status);
    PD_EXPECT_INT(status, 431, "a 100 KiB header");
    size_t len = (size_t)snprintf(req, 64, "GET /healthz HTTP/1.1\r\nHost: x\r\n");
    while (len + 16 < big)
        len += (size_t)snprintf(req + len, 16, "X-%zu: y\r\n", len);
    memcpy(req + len, "\r\n", 2);
    fd = raw_connect_from("127.0.0.1", d.port);
    raw_send_all(fd, req, len + 2);
    raw_read_to_close(fd, 3, buf, sizeof buf);
    close(fd);
    status = 0;
    sscanf(buf, "HTTP/1.%*d %d", &status);
    PD_EXPECT_INT(status, 431, "thousands of small headers");

    /* 5. Endless bodies: a declared terabyte gets 413 before the body is read, and the connection is
     * closed; an endless chunked body is cut off after at most the body limit plus 1 MiB. */
    memset(req, 'x', big);
    static const char *const heads[2] = {
        "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: "
        "1000000000000\r\n\r\n",
        "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n"};
    for (int k = 0; k < 2; k++) {
        fd = raw_connect_from("127.0.0.1", d.port);
        PD_EXPECT(fd >= 0 && raw_send_all(fd, heads[k], strlen(heads[k])) == 0, "endless body %d: connect/send", k);
        size_t sent = 0, cap = 64u << 20;
        double t0 = raw_now_s();
        while (sent < cap && raw_now_s() - t0 < 10) {
            char chunk_head[16];
            int h = snprintf(chunk_head, sizeof chunk_head, "%zx\r\n", big);
            if (k == 1 && raw_send_all(fd, chunk_head, (size_t)h)) break;
            if (raw_send_all(fd, req, big)) break;
            if (k == 1 && raw_send_all(fd, "\r\n", 2)) break;
            sent += big;
        }
        raw_read_to_close(fd, 2, buf, sizeof buf);
        close(fd);
        PD_EXPECT(sent < cap, "endless body %s: the server read %zu MiB without closing",
                  k ? "(chunked)" : "(declared)", sent >> 20);
        if (k == 0) {
            status = 0;
            sscanf(buf, "HTTP/1.%*d %d", &status);
            PD_EXPECT_INT(status, 413, "declared terabyte body");
        }
        pd_test_note(t, "endless %s body: cut off after %zu KiB sent", k ? "chunked" : "declared", sent >> 10);
    }
    free(req);

    /* 6. Still alive, and serving the address that misbehaved. */
    PD_EXPECT_INT(healthz_from("127.0.0.1", d.port, NULL), 200, "GET /healthz from 127.0.0.1 afterwards");
    PD_EXPECT(pd_daemon_alive(dp), "polydepd died");
    PD_EXPECT_INT(pd_daemon_stop(dp, 0), 0, "exit status after SIGTERM");
    pd_daemon_cleanup(dp);
}

PD_TEST(api_hostile, slow_huge_endless_and_crowding_clients_are_cut_off_others_served)
{
    pd_test_daemon d;
    memset(&d, 0, sizeof d);
    hostile(t, &d);
    if (d.pid > 0) { /* a failed expectation left it running */
        pd_daemon_stop(&d, 1);
        pd_test_note(t, "log kept in %s", d.log_path);
    }
}
