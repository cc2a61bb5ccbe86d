/* notify.c — sd_notify(3) by hand: one datagram per state to $NOTIFY_SOCKET, and a watchdog thread that
 * pings only while the daemon's HTTP side answers its own health probe (notify.h). */
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>
#include "logfmt.h"
#include "notify.h"

pd_status pd_notify_to(const char *socket_addr, const char *state, pd_error *err)
{
    struct sockaddr_un sa;
    size_t n = strlen(socket_addr);
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    if (n < 2 || n >= sizeof sa.sun_path || (socket_addr[0] != '/' && socket_addr[0] != '@'))
        return pd_fail(err, PD_EINVAL, "NOTIFY_SOCKET '%.100s' is neither an absolute path nor @abstract", socket_addr);
    memcpy(sa.sun_path, socket_addr, n);
    if (sa.sun_path[0] == '@') sa.sun_path[0] = '\0'; /* abstract namespace: no trailing NUL counted */
    socklen_t len = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + n + (socket_addr[0] == '/'));

    int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return pd_fail(err, PD_EIO, "notify: socket(AF_UNIX): %s", strerror(errno));
    ssize_t sent = sendto(fd, state, strlen(state), MSG_NOSIGNAL, (const struct sockaddr *)&sa, len);
    int e = errno;
    close(fd);
    if (sent < 0 || (size_t)sent != strlen(state))
        return pd_fail(err, PD_EIO, "notify: cannot send '%s' to %.100s: %s", state, socket_addr,
                       sent < 0 ? strerror(e) : "short write");
    return PD_OK;
}

pd_status pd_notify(const char *state, pd_error *err)
{
    const char *sock = getenv("NOTIFY_SOCKET");
    if (!sock || !*sock) return PD_OK;
    return pd_notify_to(sock, state, err);
}

static long long now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

/* Wait until fd is ready for events or the deadline passes. 0 when ready. */
static int wait_fd(int fd, short events, long long deadline_ms)
{
    for (;;) {
        long long left = deadline_ms - now_ms();
        if (left <= 0) return -1;
        struct pollfd p = {fd, events, 0};
        int r = poll(&p, 1, (int)left);
        if (r > 0) return 0;
        if (r < 0 && errno != EINTR) return -1;
    }
}

pd_status pd_watchdog_probe(const char *addr, int port, int timeout_ms, pd_error *err)
{
    static const char req[] = "GET /healthz HTTP/1.0\r\nHost: localhost\r\nUser-Agent: polydepd-watchdog\r\n\r\n";
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons((uint16_t)port);
    if (strcmp(addr, "0.0.0.0") == 0) addr = "127.0.0.1";
    if (inet_pton(AF_INET, addr, &sa.sin_addr) != 1)
        return pd_fail(err, PD_EINVAL, "watchdog: '%s' is not an IPv4 address", addr);

    long long deadline = now_ms() + timeout_ms;
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0) return pd_fail(err, PD_EIO, "watchdog: socket: %s", strerror(errno));
    pd_status rc = PD_EIO;
    const char *what = "connect";
    if (connect(fd, (const struct sockaddr *)&sa, sizeof sa) < 0) {
        int so = 0;
        socklen_t sl = sizeof so;
        if (errno != EINPROGRESS || wait_fd(fd, POLLOUT, deadline) || getsockopt(fd, SOL_SOCKET, SO_ERROR, &so, &sl) ||
            so)
            goto out;
    }
    what = "send";
    for (size_t off = 0; off < sizeof req - 1;) {
        if (wait_fd(fd, POLLOUT, deadline)) goto out;
        ssize_t w = send(fd, req + off, sizeof req - 1 - off, MSG_NOSIGNAL);
        if (w < 0 && errno != EAGAIN && errno != EINTR) goto out;
        if (w > 0) off += (size_t)w;
    }
    what = "read the status line";
    char line[32];
    size_t got = 0;
    while (got < 12) { /* "HTTP/1.1 200" */
        if (wait_fd(fd, POLLIN, deadline)) goto out;
        ssize_t r = recv(fd, line + got, sizeof line - 1 - got, 0);
        if (r == 0) goto out;
        if (r < 0 && errno != EAGAIN && errno != EINTR) goto out;
        if (r > 0) got += (size_t)r;
    }
    line[got] = '\0';
    what = "get 200";
    if (strncmp(line, "HTTP/1.", 7) == 0 && strncmp(line + 8, " 200", 4) == 0) rc = PD_OK;
out:
    close(fd);
    if (rc)
        return pd_fail(err, rc, "watchdog: GET /healthz on %s:%d did not %s within %d ms", addr, port, what,
                       timeout_ms);
    return PD_OK;
}

struct pd_watchdog {
    pthread_t thread;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int stop;
    atomic_long pings;
    long long period_ms;
    char socket_addr[128];
    char addr[64];
    int port;
};

static void *watchdog_main(void *arg)
{
    pd_watchdog *wd = arg;
    int failing = 0;
    int timeout_ms = (int)(wd->period_ms / 2 < 50 ? 50 : wd->period_ms / 2 > 5000 ? 5000 : wd->period_ms / 2);
    pthread_mutex_lock(&wd->mu);
    while (!wd->stop) {
        pthread_mutex_unlock(&wd->mu);
        pd_error e = {{0}};
        pd_status rc = pd_watchdog_probe(wd->addr, wd->port, timeout_ms, &e);
        if (!rc) rc = pd_notify_to(wd->socket_addr, "WATCHDOG=1", &e);
        if (!rc) atomic_fetch_add(&wd->pings, 1);
        if (rc && !failing) fprintf(stderr, "level=warn msg=watchdog_not_pinging detail=%s\n", PD_LOGQ(e.msg));
        if (!rc && failing) fprintf(stderr, "level=info msg=watchdog_pinging_again\n");
        failing = rc != PD_OK;

        struct timespec until;
        clock_gettime(CLOCK_MONOTONIC, &until);
        until.tv_sec += (time_t)(wd->period_ms / 1000);
        until.tv_nsec += (long)(wd->period_ms % 1000) * 1000000L;
        if (until.tv_nsec >= 1000000000L) {
            until.tv_sec++;
            until.tv_nsec -= 1000000000L;
        }
        pthread_mutex_lock(&wd->mu);
        while (!wd->stop && pthread_cond_timedwait(&wd->cv, &wd->mu, &until) != ETIMEDOUT) {
        }
    }
    pthread_mutex_unlock(&wd->mu);
    return NULL;
}

pd_status pd_watchdog_start(const char *socket_addr, long long interval_us, const char *addr, int port,
                            pd_watchdog **out, pd_error *err)
{
    *out = NULL;
    if (interval_us < 2000)
        return pd_fail(err, PD_EINVAL, "watchdog interval %lld us is too short (at least 2000)", interval_us);
    if (strlen(socket_addr) >= sizeof((pd_watchdog *)0)->socket_addr || strlen(addr) >= sizeof((pd_watchdog *)0)->addr)
        return pd_fail(err, PD_EINVAL, "watchdog: socket or listen address too long");
    pd_watchdog *wd = calloc(1, sizeof *wd);
    if (!wd) return pd_fail(err, PD_ENOMEM, "watchdog: out of memory");
    snprintf(wd->socket_addr, sizeof wd->socket_addr, "%s", socket_addr);
    snprintf(wd->addr, sizeof wd->addr, "%s", addr);
    wd->port = port;
    wd->period_ms = interval_us / 2000; /* ping twice per interval, as sd_watchdog_enabled(3) advises */
    atomic_init(&wd->pings, 0);

    pthread_condattr_t ca;
    int ok = pthread_condattr_init(&ca) == 0;
    ok = ok && pthread_condattr_setclock(&ca, CLOCK_MONOTONIC) == 0;
    ok = ok && pthread_cond_init(&wd->cv, &ca) == 0;
    pthread_condattr_destroy(&ca);
    if (!ok) {
        free(wd);
        return pd_fail(err, PD_EIO, "watchdog: cannot set up its condition variable");
    }
    pthread_mutex_init(&wd->mu, NULL);
    if (pthread_create(&wd->thread, NULL, watchdog_main, wd) != 0) {
        pthread_cond_destroy(&wd->cv);
        pthread_mutex_destroy(&wd->mu);
        free(wd);
        return pd_fail(err, PD_EIO, "watchdog: cannot start its thread");
    }
    *out = wd;
    return PD_OK;
}

pd_status pd_watchdog_start_from_env(const char *addr, int port, pd_watchdog **out, pd_error *err)
{
    *out = NULL;
    const char *sock = getenv("NOTIFY_SOCKET"), *usec = getenv("WATCHDOG_USEC"), *pid = getenv("WATCHDOG_PID");
    if (!sock || !*sock || !usec || !*usec) return PD_OK;
    char *end = NULL;
    if (pid && *pid) {
        long p = strtol(pid, &end, 10);
        if (*end || p != (long)getpid()) return PD_OK; /* meant for another process */
    }
    long long us = strtoll(usec, &end, 10);
    if (*end || us <= 0) return pd_fail(err, PD_EINVAL, "WATCHDOG_USEC='%.40s' is not a positive integer", usec);
    return pd_watchdog_start(sock, us, addr, port, out, err);
}

long pd_watchdog_pings(const pd_watchdog *wd)
{
    return wd ? atomic_load(&wd->pings) : 0;
}

void pd_watchdog_stop(pd_watchdog *wd)
{
    if (!wd) return;
    pthread_mutex_lock(&wd->mu);
    wd->stop = 1;
    pthread_cond_signal(&wd->cv);
    pthread_mutex_unlock(&wd->mu);
    pthread_join(wd->thread, NULL);
    pthread_cond_destroy(&wd->cv);
    pthread_mutex_destroy(&wd->mu);
    free(wd);
}
