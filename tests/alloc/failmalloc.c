/* failmalloc.c — allocation-failure injection for the torture build of polydepd (build/polydepd_torture).
 *
 * curl's torture mode (research/service.md 6.2): count the allocations a request makes, then repeat the
 * request once per allocation, failing each in turn. The daemon is linked with
 * -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=strdup,--wrap=strndup, so every call from our own
 * code lands here without a call site being edited; cJSON (cJSON_InitHooks) and SQLite
 * (SQLITE_CONFIG_MALLOC) are routed through the same counter from a constructor. libmicrohttpd and libc
 * internals allocate directly and are not covered.
 *
 * Control, from the test (tests/api/test_alloc_torture.c), through the file named by PD_ALLOC_CTL:
 *   write "N" to it and send SIGUSR1: from now, the Nth allocation fails (0 disarms); the counter restarts.
 *   The handler answers "armed N" in PD_ALLOC_CTL.out.
 *   send SIGUSR2: the handler writes "count C fired F" (allocations since arming, 1 if the failure fired)
 *   to PD_ALLOC_CTL.out.
 * The handlers use only open/read/write/close and atomics (async-signal-safe). Without PD_ALLOC_CTL the
 * wrappers only pass through. This file is test code: it is linked into polydepd_torture only. */
#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t n);
char *__real_strdup(const char *s);
char *__real_strndup(const char *s, size_t n);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t n, size_t size);
void *__wrap_realloc(void *p, size_t n);
char *__wrap_strdup(const char *s);
char *__wrap_strndup(const char *s, size_t n);

static atomic_long fail_at; /* countdown; the allocation that takes it from 1 to 0 fails; <= 0: off */
static atomic_long counted; /* allocations since arming */
static atomic_int fired;    /* the armed failure happened */
static char ctl_path[512], out_path[520];

/* 1 when this allocation must fail. */
static int should_fail(void)
{
    atomic_fetch_add(&counted, 1);
    if (atomic_load(&fail_at) <= 0) return 0;
    if (atomic_fetch_sub(&fail_at, 1) == 1) {
        atomic_store(&fired, 1);
        return 1;
    }
    return 0;
}

void *__wrap_malloc(size_t n)
{
    if (should_fail()) {
        errno = ENOMEM;
        return NULL;
    }
    return __real_malloc(n);
}

void *__wrap_calloc(size_t n, size_t size)
{
    if (should_fail()) {
        errno = ENOMEM;
        return NULL;
    }
    return __real_calloc(n, size);
}

void *__wrap_realloc(void *p, size_t n)
{
    if (should_fail()) {
        errno = ENOMEM;
        return NULL; /* p stays valid, as with a real failure */
    }
    return __real_realloc(p, n);
}

char *__wrap_strdup(const char *s)
{
    if (should_fail()) {
        errno = ENOMEM;
        return NULL;
    }
    return __real_strdup(s);
}

char *__wrap_strndup(const char *s, size_t n)
{
    if (should_fail()) {
        errno = ENOMEM;
        return NULL;
    }
    return __real_strndup(s, n);
}

/* ---- SQLite's allocator on the same counter: 16-byte header keeps the size and the alignment ---- */
static void *sq_malloc(int n)
{
    if (n <= 0 || should_fail()) return NULL;
    long long *p = __real_malloc((size_t)n + 16);
    if (!p) return NULL;
    p[0] = n;
    return p + 2;
}
static void sq_free(void *p)
{
    if (p) free((long long *)p - 2);
}
static void *sq_realloc(void *p, int n)
{
    if (!p) return sq_malloc(n);
    if (n <= 0 || should_fail()) return NULL;
    long long *q = __real_realloc((long long *)p - 2, (size_t)n + 16);
    if (!q) return NULL;
    q[0] = n;
    return q + 2;
}
static int sq_size(void *p)
{
    return p ? (int)((long long *)p)[-2] : 0;
}
static int sq_roundup(int n)
{
    return (n + 7) & ~7;
}
static int sq_init(void *ctx)
{
    (void)ctx;
    return SQLITE_OK;
}
static void sq_shutdown(void *ctx)
{
    (void)ctx;
}

/* ---- control ---- */
static void put_num(char *buf, size_t *len, long v)
{
    char tmp[24];
    int n = 0;
    if (v < 0) {
        buf[(*len)++] = '-';
        v = -v;
    }
    do
        tmp[n++] = (char)('0' + v % 10);
    while ((v /= 10) && n < 23);
    while (n)
        buf[(*len)++] = tmp[--n];
}

static void write_out(const char *text, size_t len)
{
    int fd = open(out_path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd < 0) return;
    ssize_t w = write(fd, text, len);
    (void)w;
    close(fd);
}

static void on_arm(int sig)
{
    (void)sig;
    int saved = errno;
    char buf[32];
    long n = 0;
    int fd = open(ctl_path, O_RDONLY);
    if (fd >= 0) {
        ssize_t r = read(fd, buf, sizeof buf - 1);
        close(fd);
        for (ssize_t i = 0; i < r && buf[i] >= '0' && buf[i] <= '9'; i++)
            n = 10 * n + (buf[i] - '0');
    }
    atomic_store(&fail_at, 0);
    atomic_store(&counted, 0);
    atomic_store(&fired, 0);
    atomic_store(&fail_at, n);
    char out[48] = "armed ";
    size_t len = 6;
    put_num(out, &len, n);
    out[len++] = '\n';
    write_out(out, len);
    errno = saved;
}

static void on_report(int sig)
{
    (void)sig;
    int saved = errno;
    char out[64] = "count ";
    size_t len = 6;
    put_num(out, &len, atomic_load(&counted));
    memcpy(out + len, " fired ", 7);
    len += 7;
    put_num(out, &len, atomic_load(&fired));
    out[len++] = '\n';
    write_out(out, len);
    errno = saved;
}

static void *hook_malloc(size_t n)
{
    return __wrap_malloc(n);
}

__attribute__((constructor)) static void failmalloc_init(void)
{
    const char *ctl = getenv("PD_ALLOC_CTL");
    cJSON_Hooks hooks = {hook_malloc, free};
    cJSON_InitHooks(&hooks);
    static const sqlite3_mem_methods mem = {sq_malloc,  sq_free, sq_realloc,  sq_size,
                                            sq_roundup, sq_init, sq_shutdown, NULL};
    sqlite3_config(SQLITE_CONFIG_MALLOC, &mem);
    if (!ctl || strlen(ctl) >= sizeof ctl_path) return;
    memcpy(ctl_path, ctl, strlen(ctl) + 1);
    memcpy(out_path, ctl, strlen(ctl));
    memcpy(out_path + strlen(ctl), ".out", 5);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_flags = SA_RESTART;
    sa.sa_handler = on_arm;
    sigaction(SIGUSR1, &sa, NULL);
    sa.sa_handler = on_report;
    sigaction(SIGUSR2, &sa, NULL);
}
