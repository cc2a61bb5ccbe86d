/* test_alloc_torture.c — allocation failure on the request path (curl's torture idea, research/service.md
 * 6.2): for each kind of request, count the allocations it makes in the daemon, then repeat it once per
 * allocation N with the Nth failing. Every time the daemon must answer with the request's normal status or
 * 500/503 (or, when the failure hits before a request exists, close the connection), and stay alive; at
 * the end it must stop cleanly, and under the sanitizer build (build-asan/polydepd_torture) LeakSanitizer
 * turns any leak on those error paths into a non-zero exit status.
 *
 * The daemon is build/polydepd_torture: polydepd linked with -Wl,--wrap=malloc,... and
 * tests/alloc/failmalloc.c (also routes cJSON and SQLite through the counter); the test arms it through
 * the PD_ALLOC_CTL file and SIGUSR1/SIGUSR2. libmicrohttpd's own allocations are not covered.
 * make test fails every N up to 30 and about 30 more spread over the rest; PD_VERIFY=1 (make verify)
 * fails every N. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include "harness.h"
#include "svc.h"

typedef struct ctl {
    char path[256], out[264];
    pid_t pid;
} ctl;

static int ctl_wait(const ctl *c, const char *prefix, char *line, size_t n)
{
    for (int i = 0; i < 400; i++) { /* up to 2 s */
        FILE *f = fopen(c->out, "r");
        if (f) {
            int ok = fgets(line, (int)n, f) && strncmp(line, prefix, strlen(prefix)) == 0;
            fclose(f);
            if (ok) return 0;
        }
        struct timespec ts = {0, 5000000L};
        nanosleep(&ts, NULL);
    }
    return -1;
}

/* Arm: the nth allocation from now fails (0: count only). */
static int ctl_arm(const ctl *c, long nth)
{
    char want[48], line[96];
    FILE *f = fopen(c->path, "w");
    if (!f) return -1;
    fprintf(f, "%ld\n", nth);
    fclose(f);
    unlink(c->out);
    if (kill(c->pid, SIGUSR1)) return -1;
    snprintf(want, sizeof want, "armed %ld\n", nth);
    return ctl_wait(c, want, line, sizeof line);
}

/* Allocations since arming, and whether the armed failure fired. */
static int ctl_report(const ctl *c, long *count, int *fired)
{
    char line[96];
    unlink(c->out);
    if (kill(c->pid, SIGUSR2) || ctl_wait(c, "count ", line, sizeof line)) return -1;
    return sscanf(line, "count %ld fired %d", count, fired) == 2 ? 0 : -1;
}

typedef struct kind {
    const char *name, *method, *path, *body;
    int auth;
    long status; /* the answer without a failure */
} kind;

static long request(const pd_test_daemon *d, const kind *k, pd_http_reply *r)
{
    if (!strcmp(k->method, "POST")) return svc_post(d, k->path, k->body, k->auth, r, NULL);
    if (!strcmp(k->method, "DELETE")) return svc_delete(d, k->path, k->auth, r, NULL);
    return svc_get(d, k->path, r, NULL);
}

#define MAP "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[6,8],\"diameters_um\":[20,30]}"
#define Q(rho, d, mode)                                                                                                \
    "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":" #rho "},\"diameter_um\":" #d                             \
    ",\"velocity_m_s\":300,\"mode\":\"" mode "\"}"

static void torture(pd_test_ctx *t, pd_test_daemon *dp, char *dir)
{
    ctl c;
    pd_http_reply r;
    snprintf(c.path, sizeof c.path, "%s/ctl", dir);
    snprintf(c.out, sizeof c.out, "%s/ctl.out", dir);
    setenv("PD_ALLOC_CTL", c.path, 1);
    setenv("PD_TEST_DAEMON_BIN", "polydepd_torture", 1);
    int started = svc_start(dp, 0, NULL);
    unsetenv("PD_TEST_DAEMON_BIN");
    unsetenv("PD_ALLOC_CTL");
    PD_EXPECT(started == 0, "polydepd_torture did not start (make all builds it; log in %s)", dp->log_path);
    c.pid = dp->pid;

    /* A small real map to hit and interpolate in (4 coarse solves). */
    cJSON *j = NULL;
    PD_EXPECT_INT(svc_post(dp, "/v1/maps", MAP, 1, &r, &j), 202, "POST /v1/maps");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(dp, loc, 90 * svc_slow());
    PD_EXPECT(j && !strcmp(svc_str(j, "state"), "done"), "map job did not finish");
    cJSON_Delete(j);

    char job_path[300];
    snprintf(job_path, sizeof job_path, "%s", loc);
    const kind kinds[] = {
        {"predict cached hit", "POST", "/v1/predict", Q(8, 30, "cached"), 0, 200},
        {"predict interpolated", "POST", "/v1/predict", Q(7, 25, "auto"), 0, 200},
        {"predict cached miss", "POST", "/v1/predict", Q(9, 40, "cached"), 0, 404},
        {"predict invalid", "POST", "/v1/predict", "{\"substrate\":\"pa6\",\"diameter_um\":-1}", 0, 422},
        {"predict not JSON", "POST", "/v1/predict", "{\"substrate\":", 0, 400},
        {"batch of 3", "POST", "/v1/predict/batch",
         "{\"queries\":[" Q(8, 30, "cached") "," Q(6, 20, "cached") "," Q(7, 25, "auto") "]}", 0, 200},
        {"map json", "GET", "/v1/maps/pa6?velocity_m_s=300&format=json", NULL, 0, 200},
        {"map csv", "GET", "/v1/maps/pa6?velocity_m_s=300&format=csv", NULL, 0, 200},
        {"map svg", "GET", "/v1/maps/pa6?velocity_m_s=300&format=svg", NULL, 0, 200},
        {"map job (all cached)", "POST", "/v1/maps", MAP, 1, 202},
        {"job", "GET", job_path, NULL, 0, 200},
        {"materials", "GET", "/v1/materials", NULL, 0, 200},
        {"material", "GET", "/v1/materials/pa6", NULL, 0, 200},
        {"metrics", "GET", "/metrics", NULL, 0, 200},
        {"openapi", "GET", "/openapi.json", NULL, 0, 200},
    };
    long total_runs = 0, closed = 0, errors = 0, wrong = 0;
    const char *verify = getenv("PD_VERIFY");
    int full = verify && strcmp(verify, "0") != 0;
    char wrong_msg[4][160];
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++) {
        const kind *k = &kinds[i];
        long count = 0;
        int fired = 0;
        /* the request once unharmed (warms per-thread connections), then once counted */
        PD_EXPECT_INT(request(dp, k, &r), k->status, k->name);
        pd_http_reply_free(&r);
        PD_EXPECT(ctl_arm(&c, 0) == 0, "arming the counter failed (%s)", k->name);
        PD_EXPECT_INT(request(dp, k, &r), k->status, k->name);
        pd_http_reply_free(&r);
        PD_EXPECT(ctl_report(&c, &count, &fired) == 0, "no count report (%s)", k->name);
        /* make test: every N up to 30, then about 30 more spread over the rest; make verify: every N */
        long last = count + 2, stride = full || count <= 60 ? 1 : (count - 30) / 30 + 1;
        for (long n = 1; n <= last; n += n < 30 ? 1 : stride) {
            PD_EXPECT(ctl_arm(&c, n) == 0, "arming N=%ld failed (%s): daemon alive=%d", n, k->name,
                      pd_daemon_alive(dp));
            long st = request(dp, k, &r);
            pd_http_reply_free(&r);
            PD_EXPECT(ctl_report(&c, &count, &fired) == 0, "no report after N=%ld (%s)", n, k->name);
            PD_EXPECT(pd_daemon_alive(dp), "polydepd died when allocation %ld of '%s' failed", n, k->name);
            total_runs++;
            if (st < 0)
                closed++; /* connection closed: the failure hit before a request could be answered */
            else if (st == 500 || st == 503)
                errors++;
            else if (st != k->status) {
                if (wrong < 4)
                    snprintf(wrong_msg[wrong], sizeof wrong_msg[0], "'%s' with allocation %ld failing: status %ld",
                             k->name, n, st);
                wrong++;
            }
            if (!fired) break; /* the request made fewer than n allocations: done with this kind */
        }
        PD_EXPECT(ctl_arm(&c, 0) == 0, "disarm");
        PD_EXPECT_INT(request(dp, k, &r), k->status, "the same request afterwards, nothing failing");
        pd_http_reply_free(&r);
    }
    pd_test_note(t,
                 "%zu request kinds, %ld runs with one allocation failing: %ld answered 500/503, %ld closed, "
                 "the rest their normal status",
                 sizeof kinds / sizeof kinds[0], total_runs, errors, closed);
    for (long i = 0; i < wrong && i < 4; i++)
        pd_test_note(t, "wrong status: %s", wrong_msg[i]);
    PD_EXPECT(wrong == 0, "%ld runs answered neither their normal status nor 500/503", wrong);
    PD_EXPECT_INT(pd_daemon_stop(dp, 0), 0, "exit status after SIGTERM (non-zero under ASan: a leak; see the log)");
    pd_daemon_cleanup(dp);
}

PD_TEST(api_alloc_torture, every_failed_allocation_on_the_request_path_gives_500_or_503_and_no_leak)
{
    pd_test_daemon d;
    char dir[] = "/tmp/pd-test-alloc-XXXXXX";
    memset(&d, 0, sizeof d);
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    torture(t, &d, dir);
    if (d.pid > 0) { /* a failed expectation left it running */
        pd_daemon_stop(&d, 1);
        pd_daemon_cleanup(&d);
    }
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) pd_test_note(t, "could not remove %s", dir);
}
