/* test_predict.c — the prediction API against a real daemon and a real SQLite file: the three modes,
 * cache hits after a solve, canonicalisation, interpolation inside a precomputed map, batch, single-flight,
 * 202 + job polling, cancel, 503 on a full queue, first-start seeding. Coarse mesh throughout. */
#include <math.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "harness.h"
#include "svc.h"

#define CU30 "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The invariants every prediction document must satisfy: eta by Eq. 4 from the rebound velocity, the
 * verdict from eta and the threshold, probabilities and coverage in range. Returns NULL or what failed. */
static const char *check_prediction(const cJSON *j, double velocity_m_s)
{
    static char why[256];
    double eta = svc_num(j, "eta"), vr = svc_num(j, "rebound_velocity_m_s"), th = svc_num(j, "eta_threshold");
    double p = svc_num(j, "deposition_probability"), cov = svc_num(j, "coverage_pct");
    if (!(eta >= -0.01 && eta <= 1.0)) return "eta outside [0, 1]";
    if (fabs(th - 0.8) > 1e-12) return "PA6 threshold is not 0.8";
    if (strcmp(svc_str(j, "verdict"), eta > th ? "deposit" : "rebound")) return "verdict disagrees with eta";
    double eta_from_vr = (velocity_m_s * velocity_m_s - vr * vr) / (velocity_m_s * velocity_m_s);
    if (fabs(eta_from_vr - eta) > 1e-6) {
        snprintf(why, sizeof why, "eta %.9f is not (V^2 - Vr^2)/V^2 = %.9f", eta, eta_from_vr);
        return why;
    }
    if (!(p >= 0 && p <= 1)) return "deposition_probability outside [0, 1]";
    if (!(cov >= 0 && cov <= 100)) return "coverage_pct outside [0, 100]";
    if (!cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(j, "model"))) return "no model";
    if (!cJSON_IsArray(cJSON_GetObjectItemCaseSensitive(j, "warnings"))) return "no warnings array";
    if (!cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(j, "details"))) return "no details";
    return NULL;
}

PD_TEST(api_predict, miss_then_hit_and_the_three_modes)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");

    /* cached mode on an empty cache: 404 problem, no solve */
    long st = svc_post(&d, "/v1/predict", CU30 ",\"mode\":\"cached\"}", 0, &r, &j);
    PD_EXPECT_INT(st, 404, "cached mode on an empty cache");
    PD_EXPECT(strstr(r.content_type, "application/problem+json"), "404 content type %s", r.content_type);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* auto: a miss, solved while the request waits */
    st = svc_post(&d, "/v1/predict", CU30 ",\"wait_s\":60}", 0, &r, &j);
    PD_EXPECT_INT(st, 200, "auto miss within the wait");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "solver"), "first answer source: %s", r.body);
    const char *bad = check_prediction(j, 300);
    PD_EXPECT(!bad, "%s: %s", bad ? bad : "", r.body);
    double eta = svc_num(j, "eta");
    const cJSON *model = cJSON_GetObjectItemCaseSensitive(j, "model");
    PD_EXPECT(!strcmp(svc_str(model, "mesh"), "coarse") && !strcmp(svc_str(model, "material_set"), "pa6") &&
                  svc_num(model, "friction") == 0.25 && !strcmp(svc_str(model, "method"), "ale") &&
                  cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(model, "failure_strain")),
              "model: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* the same query again: from the cache, same numbers */
    st = svc_post(&d, "/v1/predict", CU30 "}", 0, &r, &j);
    PD_EXPECT_INT(st, 200, "second query");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "cache"), "second answer source: %s", r.body);
    PD_EXPECT_NEAR(svc_num(j, "eta"), eta, 0, "cached eta equals the solved one");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* canonicalisation: 8.962 g/cm3 and 30.04 um round to the same key (0.01 g/cm3, 0.1 um, 1 m/s) */
    st = svc_post(&d, "/v1/predict",
                  "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8.962},\"diameter_um\":30.04,"
                  "\"velocity_m_s\":300.3,\"mode\":\"cached\"}",
                  0, &r, &j);
    PD_EXPECT_INT(st, 200, "rounded query in cached mode");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "cache"), "rounded query source: %s", r.body);
    PD_EXPECT_NEAR(svc_num(j, "eta"), eta, 0, "rounded query eta");
    const cJSON *in = cJSON_GetObjectItemCaseSensitive(j, "inputs");
    PD_EXPECT_NEAR(svc_num(in, "diameter_um"), 30.0, 1e-12, "canonical diameter echoed");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* exact mode on a cached point: the cache, no new solve */
    st = svc_post(&d, "/v1/predict", CU30 ",\"mode\":\"exact\"}", 0, &r, &j);
    PD_EXPECT_INT(st, 200, "exact mode, cached");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "cache"), "exact source: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_total"), 1, 0, "solves after one miss and three hits");
    PD_EXPECT(svc_metric(&d, "polydep_cache_hits_total") >= 3, "cache hits counted");

    /* a density outside the paper's map gets a warning */
    st = svc_post(&d, "/v1/predict",
                  "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"W\"},\"diameter_um\":20,\"velocity_m_s\":300,"
                  "\"mode\":\"exact\",\"wait_s\":60}",
                  0, &r, &j);
    PD_EXPECT_INT(st, 200, "tungsten, exact");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "solver"), "tungsten source: %s", r.body);
    PD_EXPECT(strstr(r.body, "density outside 2.95-10.95") != NULL, "extrapolation warning: %s", r.body);
    bad = check_prediction(j, 300);
    PD_EXPECT(!bad, "%s: %s", bad ? bad : "", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

/* Precompute a 2 x 2 map at 300 m/s through POST /v1/maps, then: a point inside is interpolated,
 * exactly the bilinear value of the four corners read back from GET /v1/maps; batch answers in order. */
PD_TEST(api_predict, interpolation_inside_a_map_and_batch)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    const char *grid = "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[6,8],"
                       "\"diameters_um\":[20,30]}";
    long st = svc_post(&d, "/v1/maps", grid, 0, &r, &j);
    PD_EXPECT_INT(st, 401, "POST /v1/maps without the token");
    PD_EXPECT(strstr(r.body, "\"field\":\"Authorization\""), "401 names the header: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/maps", grid, 1, &r, &j);
    PD_EXPECT_INT(st, 202, "POST /v1/maps with the token");
    PD_EXPECT(!strncmp(r.location, "/v1/jobs/", 9), "map job Location: '%s'", r.location);
    PD_EXPECT_NEAR(svc_num(j, "total"), 4, 0, "map points");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(&d, loc, 60 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && svc_num(j, "done") == 4, "map job: %s",
              j ? cJSON_PrintUnformatted(j) : "no answer");
    cJSON_Delete(j);

    st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=300&format=json", &r, &j);
    PD_EXPECT_INT(st, 200, "GET map");
    PD_EXPECT_NEAR(svc_num(j, "missing"), 0, 0, "map cells missing");
    const cJSON *eta = cJSON_GetObjectItemCaseSensitive(j, "eta");
    double e[2][2]; /* [diameter][density] */
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++)
            e[a][b] = cJSON_GetArrayItem(cJSON_GetArrayItem(eta, a), b)->valuedouble;
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* density 7 (t = 0.5), diameter 22.5 (t = 0.25) */
    const char *mid = "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":7},\"diameter_um\":22.5,"
                      "\"velocity_m_s\":300,\"mode\":\"cached\"}";
    st = svc_post(&d, "/v1/predict", mid, 0, &r, &j);
    PD_EXPECT_INT(st, 200, "interpolated point in cached mode");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "interpolated"), "source: %s", r.body);
    double want = 0.75 * (0.5 * e[0][0] + 0.5 * e[0][1]) + 0.25 * (0.5 * e[1][0] + 0.5 * e[1][1]);
    PD_EXPECT_NEAR(svc_num(j, "eta"), want, 1e-9, "bilinear eta from the four corners");
    const cJSON *ip = cJSON_GetObjectItemCaseSensitive(j, "interpolation");
    double lo = fmin(fmin(e[0][0], e[0][1]), fmin(e[1][0], e[1][1]));
    double hi = fmax(fmax(e[0][0], e[0][1]), fmax(e[1][0], e[1][1]));
    PD_EXPECT_NEAR(svc_num(ip, "corners"), 4, 0, "corners used");
    PD_EXPECT_NEAR(svc_num(ip, "error_estimate"), 0.5 * (hi - lo), 1e-12, "error estimate");
    const char *bad = check_prediction(j, 300);
    PD_EXPECT(!bad, "%s: %s", bad ? bad : "", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* outside the map: cached mode cannot answer */
    st = svc_post(&d, "/v1/predict",
                  "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":9},\"diameter_um\":25,"
                  "\"velocity_m_s\":300,\"mode\":\"cached\"}",
                  0, &r, &j);
    PD_EXPECT_INT(st, 404, "outside the map in cached mode");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* batch: a corner (cache), the middle (interpolated), a bad query (422 naming the field), a miss (202) */
    const char *batch =
        "{\"queries\":["
        "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":6},\"diameter_um\":20,\"velocity_m_s\":300},"
        "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":7},\"diameter_um\":22.5,\"velocity_m_s\":300},"
        "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":7},\"diameter_um\":-1,\"velocity_m_s\":300},"
        "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":4},\"diameter_um\":40,\"velocity_m_s\":250}]}";
    st = svc_post(&d, "/v1/predict/batch", batch, 0, &r, &j);
    PD_EXPECT_INT(st, 200, "batch");
    const cJSON *res = cJSON_GetObjectItemCaseSensitive(j, "results");
    PD_EXPECT_INT(cJSON_GetArraySize(res), 4, "batch results");
    const cJSON *r0 = cJSON_GetArrayItem(res, 0), *r1 = cJSON_GetArrayItem(res, 1), *r2 = cJSON_GetArrayItem(res, 2),
                *r3 = cJSON_GetArrayItem(res, 3);
    PD_EXPECT(svc_num(r0, "status") == 200 && !strcmp(svc_str(r0, "source"), "cache"), "batch[0]: %s", r.body);
    PD_EXPECT_NEAR(svc_num(r0, "eta"), e[0][0], 0, "batch[0] eta is the corner's");
    PD_EXPECT(svc_num(r1, "status") == 200 && !strcmp(svc_str(r1, "source"), "interpolated"), "batch[1]: %s", r.body);
    const cJSON *p2 = cJSON_GetObjectItemCaseSensitive(r2, "problem");
    PD_EXPECT(svc_num(r2, "status") == 422 && !strcmp(svc_str(p2, "field"), "queries[2].diameter_um"), "batch[2]: %s",
              r.body);
    PD_EXPECT(svc_num(r3, "status") == 202 && strlen(svc_str(r3, "job_id")) == 32, "batch[3]: %s", r.body);
    char job3[128];
    snprintf(job3, sizeof job3, "%s", svc_str(r3, "location"));
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(&d, job3, 60 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done"), "batch miss job: %s", j ? cJSON_PrintUnformatted(j) : "none");
    PD_EXPECT(!strcmp(svc_str(j, "kind"), "batch"), "the batch's job: %s", j ? cJSON_PrintUnformatted(j) : "none");
    const cJSON *item = cJSON_GetArrayItem(
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "result"), "results"), 0);
    PD_EXPECT(svc_num(item, "index") == 3 && svc_num(item, "status") == 200, "the job lists batch item 3");
    bad = check_prediction(item, 250);
    PD_EXPECT(!bad, "batch miss job result: %s", bad ? bad : "");
    cJSON_Delete(j);

    /* the SVG map: one rect per cell, the threshold contour path, no missing marks */
    st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=300&format=svg", &r, NULL);
    PD_EXPECT_INT(st, 200, "SVG map");
    PD_EXPECT(strstr(r.content_type, "image/svg+xml") && strstr(r.body, "<svg") && !strstr(r.body, "missing</title>"),
              "SVG: %.200s", r.body);
    pd_http_reply_free(&r);
    st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=400&format=csv", &r, NULL);
    PD_EXPECT_INT(st, 200, "CSV map at a velocity with nothing cached");
    PD_EXPECT(strstr(r.body, ",missing") != NULL, "missing cells marked: %.200s", r.body);
    pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

typedef struct {
    const pd_test_daemon *d;
    long status;
    char source[32];
    double eta;
} sf_arg;

static void *sf_client(void *p)
{
    sf_arg *a = p;
    pd_http_reply r;
    cJSON *j = NULL;
    a->status = svc_post(a->d, "/v1/predict",
                         "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Sn\"},\"diameter_um\":25,"
                         "\"velocity_m_s\":350,\"wait_s\":60}",
                         0, &r, &j);
    snprintf(a->source, sizeof a->source, "%s", svc_str(j, "source"));
    a->eta = svc_num(j, "eta");
    cJSON_Delete(j);
    pd_http_reply_free(&r);
    return NULL;
}

PD_TEST(api_predict, eight_identical_misses_make_one_solve)
{
    pd_test_daemon d;
    const char *extra[] = {"--workers", "2", NULL};
    PD_EXPECT(svc_start(&d, 0, extra) == 0, "daemon did not start");
    pthread_t th[8];
    sf_arg a[8];
    for (int i = 0; i < 8; i++) {
        a[i] = (sf_arg){&d, 0, "", 0};
        pthread_create(&th[i], NULL, sf_client, &a[i]);
    }
    for (int i = 0; i < 8; i++)
        pthread_join(th[i], NULL);
    int from_solver = 0;
    for (int i = 0; i < 8; i++) {
        PD_EXPECT_INT(a[i].status, 200, "each of the eight answered");
        PD_EXPECT_NEAR(a[i].eta, a[0].eta, 0, "all eight got the same eta");
        from_solver += !strcmp(a[i].source, "solver");
    }
    double solves = svc_metric(&d, "polydep_solves_total");
    double joins = svc_metric(&d, "polydep_singleflight_joins_total");
    double hits = svc_metric(&d, "polydep_cache_hits_total");
    PD_EXPECT_NEAR(solves, 1, 0, "solves for eight identical concurrent misses");
    PD_EXPECT_NEAR(joins + hits, 7, 0, "the other seven joined the flight (or, late, hit the cache)");
    pd_test_note(t, "single-flight: 8 requests -> %g solve, %g joins, %g cache hits, %d answered by the solve", solves,
                 joins, hits, from_solver);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

PD_TEST(api_predict, wait_limit_gives_202_then_the_job_answers)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    /* wait_s 0.05: a coarse solve takes longer, so the connection is resumed by the timer with a 202 */
    long st = svc_post(&d, "/v1/predict",
                       "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Al\"},\"diameter_um\":40,"
                       "\"velocity_m_s\":400,\"wait_s\":0.05}",
                       0, &r, &j);
    PD_EXPECT_INT(st, 202, "short wait");
    PD_EXPECT(!strncmp(r.location, "/v1/jobs/", 9) && strlen(r.location) == 9 + 32, "Location: '%s'", r.location);
    PD_EXPECT(atoi(r.retry_after) >= 1, "Retry-After: '%s'", r.retry_after);
    PD_EXPECT(!strcmp(svc_str(j, "location"), r.location), "body location matches the header: %s", r.body);
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(&d, loc, 60 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && svc_num(j, "progress") == 1, "job: %s",
              j ? cJSON_PrintUnformatted(j) : "none");
    const cJSON *res = cJSON_GetObjectItemCaseSensitive(j, "result");
    const char *bad = check_prediction(res, 400);
    PD_EXPECT(!bad, "job result: %s", bad ? bad : "");
    double eta = svc_num(res, "eta");
    cJSON_Delete(j);
    /* and the point is now cached */
    st = svc_post(&d, "/v1/predict",
                  "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Al\"},\"diameter_um\":40,\"velocity_m_s\":400,"
                  "\"mode\":\"cached\"}",
                  0, &r, &j);
    PD_EXPECT_INT(st, 200, "cached after the job");
    PD_EXPECT_NEAR(svc_num(j, "eta"), eta, 0, "same eta as the job's result");
    cJSON_Delete(j), pd_http_reply_free(&r);
    /* an unknown job id: 404 */
    st = svc_get(&d, "/v1/jobs/00000000000000000000000000000000", &r, NULL);
    PD_EXPECT_INT(st, 404, "unknown job");
    pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

/* One worker and a queue of one: the first miss runs, the second waits, the next is refused with 503;
 * the waiting one is canceled before it runs and is never solved. */
PD_TEST(api_predict, full_queue_503_and_cancel)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    const char *extra[] = {"--workers", "1", "--queue-limit", "1", NULL};
    PD_EXPECT(svc_start(&d, 0, extra) == 0, "daemon did not start");
    const char *q[4] = {"{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":3},\"diameter_um\":45,\"velocity_m_s\":"
                        "410,\"wait_s\":0}",
                        "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":4},\"diameter_um\":45,\"velocity_m_s\":"
                        "410,\"wait_s\":0}",
                        "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":5},\"diameter_um\":45,\"velocity_m_s\":"
                        "410,\"wait_s\":0}",
                        "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":6},\"diameter_um\":45,\"velocity_m_s\":"
                        "410,\"wait_s\":0}"};
    long st = svc_post(&d, "/v1/predict", q[0], 0, &r, &j);
    PD_EXPECT_INT(st, 202, "first miss accepted");
    char first[256];
    snprintf(first, sizeof first, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    for (int i = 0; i < 100 && svc_metric(&d, "polydep_solves_running") < 1; i++)
        svc_sleep_ms(20);
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_running"), 1, 0, "the first miss is running");
    st = svc_post(&d, "/v1/predict", q[1], 0, &r, &j);
    PD_EXPECT_INT(st, 202, "second miss queued");
    char second[256];
    snprintf(second, sizeof second, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/predict", q[2], 0, &r, &j);
    PD_EXPECT_INT(st, 503, "third miss with the queue full");
    PD_EXPECT(atoi(r.retry_after) >= 1, "503 Retry-After: '%s'", r.retry_after);
    PD_EXPECT(strstr(r.content_type, "application/problem+json") && svc_num(j, "status") == 503, "503 problem: %s",
              r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_queue_rejected_total"), 1, 0, "rejections counted");

    /* cancel the queued one: no token needed for a point job (its id is the capability) */
    st = svc_delete(&d, second, 0, &r, &j);
    PD_EXPECT_INT(st, 200, "DELETE the queued job");
    PD_EXPECT(!strcmp(svc_str(j, "state"), "canceled"), "after DELETE: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_delete(&d, second, 0, &r, NULL);
    PD_EXPECT_INT(st, 409, "DELETE again");
    pd_http_reply_free(&r);
    /* room again: the fourth is accepted */
    st = svc_post(&d, "/v1/predict", q[3], 0, &r, &j);
    PD_EXPECT_INT(st, 202, "fourth miss after the cancel");
    char fourth[256];
    snprintf(fourth, sizeof fourth, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    cJSON *a = svc_poll_job(&d, first, 60 * svc_slow()), *b = svc_poll_job(&d, fourth, 60 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(a, "state"), "done") && !strcmp(svc_str(b, "state"), "done"), "first and fourth done");
    cJSON_Delete(a), cJSON_Delete(b);
    j = svc_poll_job(&d, second, 1);
    PD_EXPECT(!strcmp(svc_str(j, "state"), "canceled"), "the canceled job stays canceled");
    cJSON_Delete(j);
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_total"), 2, 0, "the canceled point was never solved");
    PD_EXPECT(pd_daemon_alive(&d), "daemon alive");
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

/* First start seeds the material set and queues the paper's PA6 map (3 x 9 x 9) at background priority;
 * an interactive query goes ahead of it. */
PD_TEST(api_predict, first_start_seeds_and_queues_the_paper_map)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    const char *extra[] = {"--precompute", "--workers", "1", NULL};
    PD_EXPECT(svc_start(&d, 0, extra) == 0, "daemon did not start");
    double t0 = now_s();
    long st = svc_post(&d, "/v1/predict",
                       "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":7.5},\"diameter_um\":33,"
                       "\"velocity_m_s\":321,\"wait_s\":60}",
                       0, &r, &j);
    double dt = now_s() - t0;
    PD_EXPECT_INT(st, 200, "interactive query during the precompute");
    cJSON_Delete(j), pd_http_reply_free(&r);
    /* at most the map solve already running plus our own: never behind the 243-point map */
    double solves = svc_metric(&d, "polydep_solves_total");
    PD_EXPECT(solves <= 3, "solves finished when the interactive answer came: %g", solves);
    pd_test_note(t, "interactive answer during the map precompute after %.2f s (%g solves done)", dt, solves);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");

    sqlite3 *db = NULL;
    sqlite3_stmt *s = NULL;
    PD_EXPECT(sqlite3_open(d.db_path, &db) == SQLITE_OK, "open db");
    sqlite3_prepare_v2(db,
                       "SELECT total, priority, state, (SELECT COUNT(*) FROM material_sets WHERE id = 'pa6') "
                       "FROM jobs WHERE kind = 'map'",
                       -1, &s, NULL);
    int row = sqlite3_step(s) == SQLITE_ROW;
    long total = row ? sqlite3_column_int64(s, 0) : -1, prio = row ? sqlite3_column_int64(s, 1) : -1,
         sets = row ? sqlite3_column_int64(s, 3) : -1;
    char state[16];
    snprintf(state, sizeof state, "%s", row ? (const char *)sqlite3_column_text(s, 2) : "");
    sqlite3_finalize(s);
    sqlite3_close(db);
    PD_EXPECT_INT(total, 243, "points of the seeded map job");
    PD_EXPECT_INT(prio, 1, "background priority");
    PD_EXPECT(!strcmp(state, "queued") || !strcmp(state, "running"), "map job still pending after stop: %s", state);
    PD_EXPECT_INT(sets, 1, "material set seeded");
    pd_daemon_cleanup(&d);
}
