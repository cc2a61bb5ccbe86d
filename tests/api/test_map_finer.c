/* test_map_finer.c — a map job queues its grid again at the next finer mesh level, below every other job
 * (issue 16, 3a; docs/service.md "The finer mesh level"): on a coarse-mesh daemon with one worker, a 2-point
 * map, then an interactive miss; the miss is answered before the finer job has finished its points, the
 * finer (standard-mesh) points are then solved and stored, and the predict answer's eta_interval names a
 * discretisation part whose half-width is |eta_standard - eta_coarse|. With --no-finer-precompute nothing
 * finer is queued; a kill -9 after the map's own points and a restart resume the finer job. Real daemon,
 * coarse mesh, one worker: 5 coarse and 4 standard solves in all. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "harness.h"
#include "svc.h"

#define MAP_2 "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8.96],\"diameters_um\":[20,30]}"
#define PT(d, extra)                                                                                                   \
    "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8.96},\"diameter_um\":" d ",\"velocity_m_s\":300" extra "}"

static cJSON *job(const pd_test_daemon *d, const char *loc)
{
    pd_http_reply r;
    cJSON *j = NULL;
    svc_get(d, loc, &r, &j);
    pd_http_reply_free(&r);
    return j;
}

/* the daemon of the finer-precompute tests: one worker, so the order is the queues' */
static const char *const finer_args[] = {"--finer-precompute", "--workers", "1", NULL};

/* What POST /v1/maps of MAP_2 answered: the map job and its finer job ("" where absent). */
typedef struct posted_map {
    char map_loc[256], map_id[64], finer_loc[256], finer_id[64], finer_mesh[16];
} posted_map;

/* Start d with args (NULL: svc_start's, no finer precompute) and POST MAP_2 to it: NULL and *m, or what
 * failed. */
static const char *start_with_map(pd_test_daemon *d, const char *const *args, posted_map *m)
{
    pd_http_reply r;
    cJSON *j = NULL;
    memset(m, 0, sizeof *m);
    if (svc_start(d, 0, args) != 0) return "daemon did not start";
    long st = svc_post(d, "/v1/maps", MAP_2, 1, &r, &j);
    const cJSON *fj = cJSON_GetObjectItemCaseSensitive(j, "finer_job");
    snprintf(m->map_loc, sizeof m->map_loc, "%s", r.location);
    snprintf(m->map_id, sizeof m->map_id, "%s", svc_str(j, "job_id"));
    snprintf(m->finer_loc, sizeof m->finer_loc, "%s", svc_str(fj, "location"));
    snprintf(m->finer_id, sizeof m->finer_id, "%s", svc_str(fj, "job_id"));
    snprintf(m->finer_mesh, sizeof m->finer_mesh, "%s", svc_str(fj, "mesh"));
    cJSON_Delete(j), pd_http_reply_free(&r);
    return st == 202 ? NULL : "POST /v1/maps did not answer 202";
}

PD_TEST(api_map_finer, map_queues_the_next_mesh_level_below_a_query)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    posted_map m;
    const char *why = start_with_map(&d, finer_args, &m);
    PD_EXPECT(!why, "%s", why);
    PD_EXPECT(!strcmp(m.finer_mesh, "standard"), "a standard-mesh finer job, got '%s'", m.finer_mesh);
    const char *map_loc = m.map_loc, *map_id = m.map_id, *finer_loc = m.finer_loc;

    /* an interactive miss while the map and its finer grid wait */
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", PT("40", ",\"wait_s\":0.05"), 0, &r, &j), 202, "a miss");
    char q_loc[256];
    snprintf(q_loc, sizeof q_loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = job(&d, finer_loc);
    PD_EXPECT(!strcmp(svc_str(j, "priority"), "finer") && !strcmp(svc_str(j, "kind"), "map"), "finer job listed: %s",
              j ? cJSON_PrintUnformatted(j) : "none");
    const cJSON *spec = cJSON_GetObjectItemCaseSensitive(j, "spec");
    PD_EXPECT(!strcmp(svc_str(cJSON_GetObjectItemCaseSensitive(spec, "key"), "mesh"), "standard") &&
                  !strcmp(svc_str(spec, "finer_of"), map_id),
              "finer spec names its mesh and its map");
    PD_EXPECT_INT(svc_num(j, "total"), 2, "the map's 2 points");
    cJSON_Delete(j);

    j = svc_poll_job(&d, q_loc, 120 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done"), "query job: %s", j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);
    j = job(&d, finer_loc);
    PD_EXPECT(svc_num(j, "done") < 2, "the query was answered before the finer grid's last point: %s",
              j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);

    j = svc_poll_job(&d, map_loc, 120 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done"), "map job: %s", j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);
    j = svc_poll_job(&d, finer_loc, 600 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && svc_num(j, "done") == 2, "finer job: %s",
              j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);

    /* the coarse answer now carries the discretisation part from the stored standard-mesh result */
    const char *pts[] = {PT("20", ",\"mode\":\"cached\""), PT("30", ",\"mode\":\"cached\"")};
    for (int i = 0; i < 2; i++) {
        PD_EXPECT_INT(svc_post(&d, "/v1/predict", pts[i], 0, &r, &j), 200, pts[i]);
        const cJSON *dp = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "eta_interval_parts"),
                                                           "discretisation");
        PD_EXPECT(dp != NULL, "a discretisation part: %s", r.body);
        double eta = svc_num(j, "eta"), fine = svc_num(dp, "eta_finer");
        PD_EXPECT(!strcmp(svc_str(dp, "mesh"), "coarse") && !strcmp(svc_str(dp, "finer_mesh"), "standard"),
                  "the levels: %s", r.body);
        PD_EXPECT(fine >= 0 && fine <= 1, "eta_finer %g in [0, 1]", fine);
        PD_EXPECT_NEAR(svc_num(dp, "half_width"), fabs(fine - eta), 1e-12, "half-width = |eta_standard - eta|");
        const cJSON *iv = cJSON_GetObjectItemCaseSensitive(j, "eta_interval");
        double lo = cJSON_GetArrayItem(iv, 0) ? cJSON_GetArrayItem(iv, 0)->valuedouble : NAN;
        double hi = cJSON_GetArrayItem(iv, 1) ? cJSON_GetArrayItem(iv, 1)->valuedouble : NAN;
        PD_EXPECT(lo <= fmin(eta, fine) + 1e-12 && hi >= fmax(eta, fine) - 1e-12,
                  "the interval [%g, %g] holds both levels' eta (%g, %g)", lo, hi, eta, fine);
        cJSON_Delete(j), pd_http_reply_free(&r);
    }
    svc_finish(t, &d);
}

PD_TEST(api_map_finer, off_queues_nothing_finer)
{
    pd_test_daemon d;
    posted_map m;
    const char *why = start_with_map(&d, NULL, &m); /* svc_start: --no-finer-precompute */
    PD_EXPECT(!why, "%s", why);
    PD_EXPECT(!m.finer_id[0] && !m.finer_loc[0], "no finer job, got '%s'", m.finer_id);
    double bg = svc_metric(&d, "polydep_queue_depth{priority=\"background\"}");
    PD_EXPECT(bg >= 0 && bg <= 2, "only the map's 2 points wait in the background (the finer queue counts there): %g",
              bg);
    svc_finish(t, &d);
}

PD_TEST(api_map_finer, a_restart_resumes_the_finer_job)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    posted_map m;
    const char *why = start_with_map(&d, finer_args, &m);
    PD_EXPECT(!why, "%s", why);
    PD_EXPECT(strlen(m.finer_id) == 32, "a finer job, got id '%s'", m.finer_id);
    const char *map_loc = m.map_loc, *finer_loc = m.finer_loc, *finer_id = m.finer_id;
    j = svc_poll_job(&d, map_loc, 120 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done"), "map job: %s", j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);
    /* the map's own points are done; its finer points (standard mesh) are solving or queued: kill -9 */
    j = job(&d, finer_loc);
    int unfinished = strcmp(svc_str(j, "state"), "done") != 0;
    cJSON_Delete(j);
    PD_EXPECT(pd_daemon_stop(&d, 1) == 128 + 9, "SIGKILL");
    if (!unfinished) pd_test_note(t, "the finer job finished before the kill: nothing to resume");
    PD_EXPECT(svc_start(&d, 1, finer_args) == 0, "restart failed");
    j = svc_poll_job(&d, finer_loc, 600 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && svc_num(j, "done") == 2 &&
                  !strcmp(svc_str(j, "priority"), "finer"),
              "finer job after the restart: %s", j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", PT("30", ",\"mode\":\"cached\""), 0, &r, &j), 200, "cached");
    PD_EXPECT(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "eta_interval_parts"),
                                               "discretisation") != NULL,
              "a discretisation part after the resume: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    FILE *f = unfinished ? fopen(d.log_path, "r") : NULL;
    char line[1024];
    int resumed = !unfinished;
    while (f && fgets(line, sizeof line, f))
        resumed |= strstr(line, "msg=job_resumed") && strstr(line, finer_id);
    if (f) fclose(f);
    PD_EXPECT(resumed, "the log shows the finer job resumed");
    svc_finish(t, &d);
}
