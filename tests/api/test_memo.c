/* test_memo.c — polydepd's in-memory memos through the real API (core/memo.h): a repeated map GET is
 * served from the memo (polydep_memo_hits_total moves) with the very bytes of the rendered answer in
 * JSON, CSV and SVG; a new map job's grid, cells solved while it runs, and a row written by another
 * process straight into the SQLite file all show on the next GET (never a stale body); a repeated
 * powder + process query answers the same bytes with its nozzle solutions from the memo, and those are
 * still pd_nozzle_solve's. Coarse mesh, --no-precompute, 3 solved points in all. */
#include <math.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"
#include "polydep/nozzle.h"
#include "svc.h"

static double memo_hits(const pd_test_daemon *d, const char *memo)
{
    char name[96];
    snprintf(name, sizeof name, "polydep_memo_hits_total{memo=\"%s\"}", memo);
    return svc_metric(d, name);
}

/* Non-null cells of a map JSON document; -1 when it is not one. */
static int known_cells(const cJSON *map)
{
    const cJSON *eta = cJSON_GetObjectItemCaseSensitive(map, "eta"), *row, *cell;
    if (!cJSON_IsArray(eta)) return -1;
    int n = 0;
    cJSON_ArrayForEach(row, eta) cJSON_ArrayForEach(cell, row) n += cJSON_IsNumber(cell);
    return n;
}

PD_TEST(api_memo, map_get_is_memoised_byte_for_byte_and_never_stale)
{
    pd_test_daemon d;
    pd_http_reply r, r2;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    const char *grid1 = "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8.96],"
                        "\"diameters_um\":[20,30]}";
    PD_EXPECT_INT(svc_post(&d, "/v1/maps", grid1, 1, &r, &j), 202, "POST /v1/maps");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(&d, loc, 120 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done"), "map job: %s", j ? cJSON_PrintUnformatted(j) : "no answer");
    cJSON_Delete(j);

    /* the first GET renders, the second is the memo's: the same bytes, type and caching header */
    static const char *const fmt[3] = {"json", "csv", "svg"};
    static const char *const type[3] = {"application/json", "text/csv", "image/svg+xml"};
    double h0 = memo_hits(&d, "maps");
    PD_EXPECT(h0 >= 0, "polydep_memo_hits_total{memo=\"maps\"} in /metrics");
    for (int f = 0; f < 3; f++) {
        char path[128];
        snprintf(path, sizeof path, "/v1/maps/pa6?velocity_m_s=300&format=%s", fmt[f]);
        PD_EXPECT_INT(svc_get(&d, path, &r, NULL), 200, path);
        PD_EXPECT_INT(svc_get(&d, path, &r2, NULL), 200, path);
        PD_EXPECT(!strncmp(r.content_type, type[f], strlen(type[f])) && !strcmp(r.content_type, r2.content_type),
                  "%s: content types '%s', '%s'", fmt[f], r.content_type, r2.content_type);
        PD_EXPECT(r.len > 100 && r.len == r2.len && memcmp(r.body, r2.body, r.len) == 0,
                  "%s: the memo's body (%zu bytes) is the rendered one (%zu bytes)", fmt[f], r2.len, r.len);
        pd_http_reply_free(&r), pd_http_reply_free(&r2);
    }
    double h1 = memo_hits(&d, "maps");
    PD_EXPECT(h1 - h0 >= 3, "three repeat GETs served by the memo (hits %g -> %g)", h0, h1);
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?velocity_m_s=300", &r, &j), 200, "GET map json");
    PD_EXPECT_INT(svc_num(j, "missing"), 0, "complete map");
    PD_EXPECT_INT(known_cells(j), 2, "two cells");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* a new map job with a third diameter: its grid at once, then each cell as soon as the job counts it */
    const char *grid2 = "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8.96],"
                        "\"diameters_um\":[20,30,40]}";
    PD_EXPECT_INT(svc_post(&d, "/v1/maps", grid2, 1, &r, &j), 202, "POST the larger map");
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?velocity_m_s=300", &r, &j), 200, "GET the larger map");
    PD_EXPECT_INT(svc_num(j, "points"), 3, "the new job's grid is served, not the memoised 2-cell map");
    cJSON_Delete(j), pd_http_reply_free(&r);
    int steps = 0;
    for (double el = 0; el < 120 * svc_slow(); el += 0.1, steps++) {
        cJSON *job = NULL;
        PD_EXPECT_INT(svc_get(&d, loc, &r, &job), 200, "GET job");
        long done = lround(svc_num(job, "done"));
        int final = !strcmp(svc_str(job, "state"), "done");
        cJSON_Delete(job), pd_http_reply_free(&r);
        PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?velocity_m_s=300", &r, &j), 200, "GET map while it grows");
        int known = known_cells(j);
        PD_EXPECT(known >= done, "the job counts %ld points done but the map shows %d: a stale body", done, known);
        cJSON_Delete(j), pd_http_reply_free(&r);
        if (final) break;
        svc_sleep_ms(100);
    }
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?velocity_m_s=300&format=csv", &r, NULL), 200, "GET csv");
    PD_EXPECT(!strstr(r.body, "missing") && strstr(r.body, "8.96,40.0,300,"), "the solved cell in CSV: %s", r.body);
    pd_http_reply_free(&r);
    /* its value is the cache's: the same eta a cached point query answers */
    PD_EXPECT_INT(svc_post(&d, "/v1/predict",
                           "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":40,"
                           "\"velocity_m_s\":300,\"mode\":\"exact\"}",
                           0, &r, &j),
                  200, "cached point");
    double eta40 = svc_num(j, "eta");
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?velocity_m_s=300", &r, &j), 200, "GET map json");
    const cJSON *eta = cJSON_GetObjectItemCaseSensitive(j, "eta");
    PD_EXPECT_NEAR(cJSON_GetArrayItem(cJSON_GetArrayItem(eta, 2), 0)->valuedouble, eta40, 0, "eta[40 um][8.96]");
    cJSON_Delete(j), pd_http_reply_free(&r);
    pd_test_note(t, "%d polls while the 3-cell map grew", steps);

    /* another process writes the file (a merge, sqlite3): the next GET shows it */
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?velocity_m_s=300&format=csv", &r, NULL), 200, "GET csv (memoised)");
    pd_http_reply_free(&r);
    sqlite3 *db = NULL;
    PD_EXPECT(sqlite3_open(d.db_path, &db) == SQLITE_OK, "open %s", d.db_path);
    sqlite3_busy_timeout(db, 5000);
    int rc = sqlite3_exec(db,
                          "UPDATE results SET eta = 0.123456 WHERE velocity_m_s = 300 AND density_kg_m3 = 8960 "
                          "AND diameter_nm = 40000",
                          NULL, NULL, NULL);
    int changed = sqlite3_changes(db);
    sqlite3_close(db);
    PD_EXPECT(rc == SQLITE_OK && changed == 1, "external UPDATE (rc %d, %d rows)", rc, changed);
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?velocity_m_s=300&format=csv", &r, NULL), 200, "GET csv");
    PD_EXPECT(strstr(r.body, "8.96,40.0,300,0.123456,"), "the externally written eta is served: %s", r.body);
    pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

PD_TEST(api_memo, repeated_powder_query_answers_the_same_bytes)
{
    pd_test_daemon d;
    pd_http_reply r, r2;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    const char *body = "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"psd\":{\"d50_um\":30,\"gsd\":1.2,"
                       "\"nodes\":2},\"process\":{\"gas\":\"nitrogen\",\"pressure_mpa\":0.8,\"temperature_c\":100,"
                       "\"standoff_mm\":25},\"wait_s\":60}";
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r, &j), 200, "powder query, solved within the wait");
    cJSON_Delete(j), pd_http_reply_free(&r);
    double h0 = memo_hits(&d, "nozzle");
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r, &j), 200, "the same query, from the cache");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "cache"), "source %s", svc_str(j, "source"));
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r2, NULL), 200, "and again");
    PD_EXPECT(r.len == r2.len && memcmp(r.body, r2.body, r.len) == 0, "repeat answers differ:\n%s\n%s", r.body,
              r2.body);
    double h1 = memo_hits(&d, "nozzle");
    PD_EXPECT(h1 - h0 >= 6, "2 x (2 nodes + the D50) nozzle solutions from the memo (hits %g -> %g)", h0, h1);
    /* the memoised velocities are still the solver's */
    const cJSON *s0 = cJSON_GetArrayItem(
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "distribution"), "sizes"), 0);
    pd_nozzle_input in;
    pd_nozzle_result nr;
    pd_error err;
    pd_nozzle_input_default(&in);
    PD_EXPECT(pd_nozzle_gas_from_name("nitrogen", &in.gas, &err) == PD_OK, "%s", err.msg);
    in.p0_pa = 0.8e6;
    in.t0_k = 100 + 273.15;
    in.standoff_m = 0.025;
    in.particle_density_kg_m3 = 8960;
    in.particle_diameter_m = 1e-6 * svc_num(s0, "diameter_um");
    PD_EXPECT(pd_nozzle_solve(&in, &nr, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT_REL(svc_num(s0, "velocity_m_s"), nr.impact_velocity_m_s, 1e-9, "node 0 velocity = pd_nozzle_solve");
    cJSON_Delete(j), pd_http_reply_free(&r), pd_http_reply_free(&r2);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}
