/* test_solve_threads.c — an interactive miss on an idle daemon borrows the idle workers (pool.h solve_threads,
 * polydepd --solve-threads): it runs on two threads of a two-worker daemon and answers the same eta, bit for
 * bit, as a daemon that never borrows; a miss taken while a map's points keep the workers busy runs on one.
 * The thread count is read from /metrics (polydep_solves_multithreaded_total) and from the solve's log line.
 * Coarse mesh. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"
#include "svc.h"

#define CU30 "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300"

/* 1 when the daemon's log has a solve line with " threads=N" */
static int log_has_solve_threads(const pd_test_daemon *d, int n)
{
    FILE *f = fopen(d->log_path, "r");
    if (!f) return 0;
    char line[2048], want[32];
    snprintf(want, sizeof want, " threads=%d", n);
    int hit = 0;
    while (!hit && fgets(line, sizeof line, f))
        hit = strstr(line, "msg=solve ") && strstr(line, want);
    fclose(f);
    return hit;
}

/* eta of one auto miss of Cu 30 um at 300 m/s (solved while the request waits); NAN when it failed */
static double solved_eta(pd_test_daemon *d, pd_test_ctx *t)
{
    pd_http_reply r;
    cJSON *j = NULL;
    long st = svc_post(d, "/v1/predict", CU30 ",\"wait_s\":60}", 0, &r, &j);
    double eta = st == 200 && !strcmp(svc_str(j, "source"), "solver") ? svc_num(j, "eta") : NAN;
    if (eta != eta) pd_test_note(t, "predict: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    return eta;
}

PD_TEST(api_solve_threads, an_idle_daemon_solves_a_miss_on_two_threads_bit_identical_to_one)
{
    pd_test_daemon d2, d1;
    const char *two[] = {"--workers", "2", NULL}, *one[] = {"--workers", "2", "--solve-threads", "1", NULL};
    PD_EXPECT(svc_start(&d2, 0, two) == 0, "daemon (2 workers) did not start");
    double eta2 = solved_eta(&d2, t);
    PD_EXPECT(eta2 == eta2, "the idle daemon's miss was not solved");
    PD_EXPECT_NEAR(svc_metric(&d2, "polydep_solves_multithreaded_total"), 1, 0, "solves on 2 threads, idle daemon");
    PD_EXPECT(log_has_solve_threads(&d2, 2), "no solve line with threads=2 in %s", d2.log_path);
    PD_EXPECT_INT(pd_daemon_stop(&d2, 0), 0, "clean stop");
    pd_daemon_cleanup(&d2);

    PD_EXPECT(svc_start(&d1, 0, one) == 0, "daemon (--solve-threads 1) did not start");
    double eta1 = solved_eta(&d1, t);
    PD_EXPECT_NEAR(svc_metric(&d1, "polydep_solves_multithreaded_total"), 0, 0, "solves on 2 threads, never lending");
    PD_EXPECT(log_has_solve_threads(&d1, 1), "no solve line with threads=1 in %s", d1.log_path);
    /* the cache key has no thread count: the answer must not depend on it, to the last bit */
    PD_EXPECT(memcmp(&eta1, &eta2, sizeof eta1) == 0, "eta on 2 threads %.17g, on 1 thread %.17g", eta2, eta1);
    PD_EXPECT_INT(pd_daemon_stop(&d1, 0), 0, "clean stop");
    pd_daemon_cleanup(&d1);
}

PD_TEST(api_solve_threads, a_miss_beside_running_map_points_takes_one_thread)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    const char *two[] = {"--workers", "2", NULL};
    PD_EXPECT(svc_start(&d, 0, two) == 0, "daemon did not start");
    /* eight map points (background: they never borrow) keep both workers busy */
    const char *grid = "{\"substrate\":\"pa6\",\"velocities_m_s\":[250],\"densities_g_cm3\":[4,6,8,10],"
                       "\"diameters_um\":[20,40]}";
    PD_EXPECT_INT(svc_post(&d, "/v1/maps", grid, 1, &r, &j), 202, "POST /v1/maps");
    cJSON_Delete(j), pd_http_reply_free(&r);
    double running = 0;
    for (int i = 0; i < 500 && running < 2; i++) {
        running = svc_metric(&d, "polydep_solves_running");
        if (running < 2) svc_sleep_ms(10);
    }
    PD_EXPECT_NEAR(running, 2, 0, "map points running on both workers");
    double eta = solved_eta(&d, t);
    PD_EXPECT(eta == eta, "the miss was not solved");
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_multithreaded_total"), 0, 0, "solves on 2 threads, busy pool");
    PD_EXPECT(!log_has_solve_threads(&d, 2), "a solve took 2 threads beside the map (%s)", d.log_path);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}
