/* test_interp.c — interpolation takes its box from the grids that were precomputed (the map jobs' axes),
 * never from whatever else is in the cache, and interpolates between a map's velocity planes: a point query,
 * a map GET between two planes, and a spray-settings map all answer from the precomputed grid, before and
 * after an unrelated point is solved. (The reproduction of issue 14 sec. 1.) */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "harness.h"
#include "svc.h"

/* eta of a cached-mode query at (rho, d, v): 1 and *eta, *corners, *v_lo, *v_hi filled when interpolated. */
static int cached_eta(const pd_test_daemon *d, double rho, double dia, double v, double *eta, double *v_lo,
                      double *v_hi, char *seen, size_t n)
{
    char body[256];
    pd_http_reply r;
    cJSON *j = NULL;
    snprintf(body, sizeof body,
             "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":%g},\"diameter_um\":%g,\"velocity_m_s\":%g,"
             "\"mode\":\"cached\"}",
             rho, dia, v);
    long st = svc_post(d, "/v1/predict", body, 0, &r, &j);
    snprintf(seen, n, "%ld %.300s", st, r.body);
    int ok = st == 200 && !strcmp(svc_str(j, "source"), "interpolated");
    const cJSON *cell = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "interpolation"), "cell");
    *eta = svc_num(j, "eta");
    *v_lo = svc_num(cell, "velocity_lo_m_s");
    *v_hi = svc_num(cell, "velocity_hi_m_s");
    cJSON_Delete(j);
    pd_http_reply_free(&r);
    return ok;
}

/* interpolated and missing counts of a map GET */
static long map_counts(const pd_test_daemon *d, const char *path, double *interpolated, double *missing, char *seen,
                       size_t n)
{
    pd_http_reply r;
    cJSON *j = NULL;
    long st = svc_get(d, path, &r, &j);
    snprintf(seen, n, "%ld %.300s", st, r.body);
    *interpolated = svc_num(j, "interpolated");
    *missing = svc_num(j, "missing");
    cJSON_Delete(j);
    pd_http_reply_free(&r);
    return st;
}

PD_TEST(api_interp, box_from_the_precomputed_grid_survives_an_unrelated_point)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    char seen[512];
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    /* 2 densities x 2 diameters x 3 velocities, on the paper's axes (so the spray-settings map, whose cells
     * lie on the paper's grid, has four cells inside it) */
    const char *grid = "{\"substrate\":\"pa6\",\"velocities_m_s\":[200,300,400],\"densities_g_cm3\":[7.95,8.95],"
                       "\"diameters_um\":[25,30]}";
    PD_EXPECT_INT(svc_post(&d, "/v1/maps", grid, 1, &r, &j), 202, "POST /v1/maps");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(&d, loc, 120 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done") && svc_num(j, "done") == 12, "map job: %s",
              j ? cJSON_PrintUnformatted(j) : "no answer");
    cJSON_Delete(j);

    double eta0, eta1, lo, hi, interp, missing;
    PD_EXPECT(cached_eta(&d, 8.5, 27, 273, &eta0, &lo, &hi, seen, sizeof seen),
              "(8.5 g/cm3, 27 um, 273 m/s) interpolated inside the grid: %s", seen);
    PD_EXPECT(lo == 200 && hi == 300, "between the 200 and 300 m/s planes, got %g-%g", lo, hi);
    const char *process = "/v1/maps/pa6?gas=air&pressure_mpa=0.7&temperature_c=25&nozzle=generic-low-pressure"
                          "&standoff_mm=30&format=json";
    PD_EXPECT_INT(map_counts(&d, "/v1/maps/pa6?velocity_m_s=273&format=json", &interp, &missing, seen, sizeof seen),
                  200, "map at 273 m/s");
    PD_EXPECT(interp == 4, "the map at 273 m/s has the grid's 4 cells interpolated between planes: %s", seen);
    double p_interp;
    PD_EXPECT_INT(map_counts(&d, process, &p_interp, &missing, seen, sizeof seen), 200, "spray-settings map");
    PD_EXPECT(p_interp == 4, "the spray-settings map interpolates the grid's 4 cells: %s", seen);

    /* an unrelated point: 3 g/cm3, 12 um, 250 m/s */
    PD_EXPECT_INT(svc_post(&d, "/v1/predict",
                           "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":3},\"diameter_um\":12,"
                           "\"velocity_m_s\":250,\"mode\":\"exact\",\"wait_s\":60}",
                           0, &r, &j),
                  200, "the unrelated solve");
    cJSON_Delete(j), pd_http_reply_free(&r);

    PD_EXPECT(cached_eta(&d, 8.5, 27, 273, &eta1, &lo, &hi, seen, sizeof seen),
              "after an unrelated point the same query is still interpolated: %s", seen);
    PD_EXPECT(eta1 == eta0 && lo == 200 && hi == 300, "same box and eta (%.9g vs %.9g, %g-%g)", eta1, eta0, lo, hi);
    PD_EXPECT_INT(map_counts(&d, "/v1/maps/pa6?velocity_m_s=273&format=json", &interp, &missing, seen, sizeof seen),
                  200, "map at 273 m/s again");
    PD_EXPECT(interp == 4, "still 4 interpolated cells at 273 m/s: %s", seen);
    PD_EXPECT_INT(map_counts(&d, process, &p_interp, &missing, seen, sizeof seen), 200, "spray-settings map again");
    PD_EXPECT(p_interp == 4, "the spray-settings map still interpolates 4 cells: %s", seen);
    /* outside every precomputed grid: no interpolation, whatever the cache holds around it */
    PD_EXPECT(!cached_eta(&d, 5, 20, 240, &eta1, &lo, &hi, seen, sizeof seen), "outside the grid: %s", seen);
    PD_EXPECT(!strncmp(seen, "404", 3), "outside the grid a cached query is 404: %s", seen);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}
