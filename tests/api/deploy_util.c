/* deploy_util.c — small helpers shared by the deployment tests (deploy_util.h). */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include "deploy_util.h"
#include "harness.h"

const char *pd_src_path(const char *rel, char *buf, size_t size)
{
    if (access(rel, R_OK) == 0) {
        snprintf(buf, size, "%s", rel);
        return buf;
    }
    char bin[4096];
    pd_test_bin("..", bin, sizeof bin); /* <build dir>/.. is the source root */
    snprintf(buf, size, "%s/%s", bin, rel);
    return buf;
}

char *pd_read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    size_t cap = 4096, len = 0;
    char *s = malloc(cap);
    while (s) {
        size_t n = fread(s + len, 1, cap - len - 1, f);
        len += n;
        if (n == 0) break;
        if (cap - len < 2) {
            char *g = realloc(s, cap * 2);
            if (!g) {
                free(s);
                s = NULL;
                break;
            }
            s = g;
            cap *= 2;
        }
    }
    fclose(f);
    if (s) s[len] = '\0';
    return s;
}

int pd_write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (!f) return -1;
    size_t n = strlen(text);
    int ok = fwrite(text, 1, n, f) == n;
    return (fclose(f) == 0 && ok) ? 0 : -1;
}

char *pd_replace_all(char *s, const char *from, const char *to, int *count)
{
    size_t lf = strlen(from), lt = strlen(to);
    int n = 0;
    for (const char *p = s; (p = strstr(p, from)) != NULL; p += lf)
        n++;
    if (count) *count = n;
    char *out = malloc(strlen(s) + (size_t)n * (lt > lf ? lt - lf : 0) + 1);
    if (!out) {
        free(s);
        return NULL;
    }
    char *w = out;
    const char *r = s, *hit;
    while ((hit = strstr(r, from)) != NULL) {
        memcpy(w, r, (size_t)(hit - r));
        w += hit - r;
        memcpy(w, to, lt);
        w += lt;
        r = hit + lf;
    }
    strcpy(w, r);
    free(s);
    return out;
}

int pd_run_capture(const char *cmd, char **out)
{
    char full[8192];
    snprintf(full, sizeof full, "(%s) 2>&1", cmd);
    *out = NULL;
    FILE *p = popen(full, "r");
    if (!p) return -1;
    size_t cap = 4096, len = 0;
    char *s = malloc(cap);
    size_t n;
    char chunk[1024];
    while ((n = fread(chunk, 1, sizeof chunk, p)) > 0) {
        if (s && len + n + 1 > cap) {
            while (len + n + 1 > cap)
                cap *= 2;
            char *g = realloc(s, cap);
            if (!g) free(s);
            s = g;
        }
        if (s) {
            memcpy(s + len, chunk, n);
            len += n;
        }
    }
    if (s) s[len] = '\0';
    *out = s;
    int st = pclose(p);
    if (st == -1) return -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

int pd_free_port(void)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return 0;
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof sa;
    int port = 0;
    if (bind(fd, (struct sockaddr *)&sa, sizeof sa) == 0 && getsockname(fd, (struct sockaddr *)&sa, &len) == 0)
        port = ntohs(sa.sin_port);
    close(fd);
    return port;
}

long long pd_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

void pd_sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

long pd_recv_timeout(int fd, char *buf, size_t size, int timeout_ms)
{
    struct pollfd p = {fd, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) return -1;
    ssize_t n = recv(fd, buf, size - 1, 0);
    if (n < 0) return -1;
    buf[n] = '\0';
    return (long)n;
}
