/* harness.c — registry and runner for the tests declared with PD_TEST (tests/harness.h). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <gsl/gsl_errno.h>
#include "harness.h"

#define PD_MAX_TESTS 2048

struct pd_test_ctx {
    int failed;
};

typedef struct {
    const char *suite, *name;
    pd_test_fn fn;
    int heavy;
} pd_test_entry;

static pd_test_entry registry[PD_MAX_TESTS];
static int n_registered;
static char self_dir[4096] = ".";

void pd_test_register(const char *suite, const char *name, pd_test_fn fn, int heavy)
{
    if (n_registered >= PD_MAX_TESTS) {
        fprintf(stderr, "harness: more than %d tests; raise PD_MAX_TESTS\n", PD_MAX_TESTS);
        return;
    }
    registry[n_registered++] = (pd_test_entry){suite, name, fn, heavy};
}

void pd_test_fail(pd_test_ctx *t, const char *file, int line, const char *fmt, ...)
{
    va_list ap;
    t->failed = 1;
    fprintf(stdout, "    %s:%d: ", file, line);
    va_start(ap, fmt);
    vfprintf(stdout, fmt, ap);
    va_end(ap);
    fputc('\n', stdout);
    fflush(stdout);
}

int pd_test_failed(const pd_test_ctx *t)
{
    return t->failed;
}

void pd_test_note(pd_test_ctx *t, const char *fmt, ...)
{
    va_list ap;
    (void)t;
    fputs("    note: ", stdout);
    va_start(ap, fmt);
    vfprintf(stdout, fmt, ap);
    va_end(ap);
    fputc('\n', stdout);
    fflush(stdout);
}

const char *pd_test_bin(const char *name, char *buf, unsigned long size)
{
    snprintf(buf, size, "%s/%s", self_dir, name);
    return buf;
}

static int cmp_entry(const void *a, const void *b)
{
    const pd_test_entry *x = a, *y = b;
    int c = strcmp(x->suite, y->suite);
    return c ? c : strcmp(x->name, y->name);
}

/* A filter is a prefix of "suite.name". */
static int matches(const pd_test_entry *e, const char *filter)
{
    char full[512];
    snprintf(full, sizeof full, "%s.%s", e->suite, e->name);
    return strncmp(full, filter, strlen(filter)) == 0;
}

static int selected(const pd_test_entry *e, int argc, char **argv)
{
    if (argc <= 1) return 1;
    for (int i = 1; i < argc; i++)
        if (matches(e, argv[i])) return 1;
    return 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    int passed = 0, failed = 0, skipped = 0;
    const char *verify = getenv("PD_VERIFY");
    int run_heavy = verify && strcmp(verify, "0") != 0;
    const char *slash = strrchr(argv[0], '/');
    if (slash) snprintf(self_dir, sizeof self_dir, "%.*s", (int)(slash - argv[0]), argv[0]);

    /* As in the daemon: GSL errors come back as return codes, never as an abort (STYLE.md). */
    gsl_set_error_handler_off();
    setvbuf(stdout, NULL, _IOLBF, 0);
    qsort(registry, (size_t)n_registered, sizeof registry[0], cmp_entry);
    /* A filter that selects nothing is a typo or a renamed suite, not a pass: refuse it. */
    for (int a = 1; a < argc; a++) {
        int hits = 0;
        for (int i = 0; i < n_registered && !hits; i++)
            hits = matches(&registry[i], argv[a]);
        if (!hits) {
            fprintf(stderr, "harness: no test matches '%s' (a filter is a prefix of suite.name); suites:", argv[a]);
            for (int i = 0; i < n_registered; i++)
                if (i == 0 || strcmp(registry[i].suite, registry[i - 1].suite))
                    fprintf(stderr, " %s", registry[i].suite);
            fputc('\n', stderr);
            return 2;
        }
    }
    for (int i = 0; i < n_registered; i++) {
        pd_test_entry *e = &registry[i];
        if (!selected(e, argc, argv)) continue;
        if (e->heavy && !run_heavy) {
            skipped++;
            continue;
        }
        pd_test_ctx ctx = {0};
        printf("run  %s.%s\n", e->suite, e->name);
        double t0 = now_s();
        e->fn(&ctx);
        double dt = now_s() - t0;
        printf("%s %s.%s (%.2f s)\n", ctx.failed ? "FAIL" : "ok  ", e->suite, e->name, dt);
        if (ctx.failed)
            failed++;
        else
            passed++;
    }
    if (skipped) printf("(%d heavy tests skipped; run them with make verify)\n", skipped);
    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
