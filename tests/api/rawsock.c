/* rawsock.c — raw TCP helpers for the API tests (rawsock.h). */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>
#include "rawsock.h"

double raw_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int raw_connect_from(const char *src, int port)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return -1;
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    inet_pton(AF_INET, src, &a.sin_addr);
    if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        close(fd);
        return -1;
    }
    a.sin_port = htons((uint16_t)port);
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

int raw_send_all(int fd, const char *p, size_t n)
{
    while (n) {
        ssize_t w = send(fd, p, n, MSG_NOSIGNAL);
        if (w <= 0) return -1;
        p += w;
        n -= (size_t)w;
    }
    return 0;
}

int raw_read_to_close(int fd, double timeout_s, char *buf, size_t cap)
{
    size_t got = 0;
    double end = raw_now_s() + timeout_s;
    buf[0] = '\0';
    for (;;) {
        int left_ms = (int)(1e3 * (end - raw_now_s()));
        if (left_ms <= 0) return 0;
        struct pollfd pf = {fd, POLLIN, 0};
        if (poll(&pf, 1, left_ms) <= 0) continue;
        char tmp[8192];
        ssize_t r = recv(fd, tmp, sizeof tmp, 0);
        if (r <= 0) return 1;
        size_t keep = got + 1 < cap ? (cap - 1 - got < (size_t)r ? cap - 1 - got : (size_t)r) : 0;
        memcpy(buf + got, tmp, keep);
        got += keep;
        buf[got] = '\0';
    }
}

int raw_exchange(int port, const char *req, size_t n, double timeout_s, char *buf, size_t cap, int *closed,
                 double *secs)
{
    double t0 = raw_now_s();
    int status = -1, fd = raw_connect_from("127.0.0.1", port);
    buf[0] = '\0';
    if (fd < 0) return -1;
    raw_send_all(fd, req, n);
    int c = raw_read_to_close(fd, timeout_s, buf, cap);
    close(fd);
    if (closed) *closed = c;
    if (secs) *secs = raw_now_s() - t0;
    if (sscanf(buf, "HTTP/1.%*d %d", &status) != 1) status = -1;
    return status;
}
