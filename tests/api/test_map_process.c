/* test_map_process.c — maps from spray settings (issue 6): POST /v1/maps with "process" on a 2 x 2 grid
 * precomputes each cell at its own nozzle velocity; GET /v1/maps/{substrate} with the same settings as
 * query parameters returns those cells, each velocity equal to pd_nozzle_solve at the cell's (density,
 * diameter) and each eta equal to a point query at that velocity; bad settings, a psd, and both a velocity
 * and settings are 422s naming the parameter. Real daemon, coarse mesh, --no-precompute, 4 solved points. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "daemon.h"
#include "harness.h"
#include "polydep/nozzle.h"
#include "svc.h"

#define PROC_Q "gas=air&pressure_mpa=0.7&temperature_c=25&nozzle=generic-low-pressure&standoff_mm=30"
#define PROC_J                                                                                                         \
    "{\"gas\":\"air\",\"pressure_mpa\":0.7,\"temperature_c\":25,\"nozzle\":\"generic-low-pressure\","                  \
    "\"standoff_mm\":30}"

static void expect_problem(pd_test_ctx *t, const pd_test_daemon *d, const char *method, const char *path,
                           const char *body, long status, const char *field)
{
    pd_http_reply r;
    cJSON *j = NULL;
    long st = strcmp(method, "GET") == 0 ? svc_get(d, path, &r, &j) : svc_post(d, path, body, 1, &r, &j);
    PD_EXPECT_INT(st, status, body ? body : path);
    PD_EXPECT(!strcmp(svc_str(j, "field"), field), "%s: field '%s', want '%s'", body ? body : path, svc_str(j, "field"),
              field);
    cJSON_Delete(j), pd_http_reply_free(&r);
}

PD_TEST(api_map_process, post_then_get_cells_at_nozzle_velocities)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    const char *post = "{\"substrate\":\"pa6\",\"process\":" PROC_J ",\"densities_g_cm3\":[8.96,4.5],"
                       "\"diameters_um\":[20,30]}";
    PD_EXPECT_INT(svc_post(&d, "/v1/maps", post, 1, &r, &j), 202, "POST /v1/maps with process");
    PD_EXPECT_INT(svc_num(j, "total"), 4, "4 points queued");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(&d, loc, 180 * svc_slow());
    PD_EXPECT(!strcmp(svc_str(j, "state"), "done"), "map job: %s", j ? cJSON_PrintUnformatted(j) : "no answer");
    cJSON_Delete(j);

    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?" PROC_Q, &r, &j), 200, "GET map with process");
    PD_EXPECT_INT(svc_num(j, "missing"), 0, "complete map");
    PD_EXPECT_INT(svc_num(j, "points"), 4, "the POSTed 2 x 2 grid");
    const cJSON *pr = cJSON_GetObjectItemCaseSensitive(j, "process");
    PD_EXPECT(!strcmp(svc_str(pr, "gas"), "air") && svc_num(pr, "pressure_mpa") == 0.7, "process block");
    PD_EXPECT(cJSON_IsArray(cJSON_GetObjectItemCaseSensitive(j, "warnings")), "warnings array");
    const cJSON *rs = cJSON_GetObjectItemCaseSensitive(j, "densities_g_cm3");
    const cJSON *ds = cJSON_GetObjectItemCaseSensitive(j, "diameters_um");
    const cJSON *eta = cJSON_GetObjectItemCaseSensitive(j, "eta");
    const cJSON *vel = cJSON_GetObjectItemCaseSensitive(j, "velocity_m_s");
    PD_EXPECT(cJSON_GetArraySize(rs) == 2 && cJSON_GetArraySize(ds) == 2 && cJSON_IsArray(vel), "axes and grid");
    for (int jd = 0; jd < cJSON_GetArraySize(ds); jd++)
        for (int ir = 0; ir < cJSON_GetArraySize(rs); ir++) {
            double rho = cJSON_GetArrayItem(rs, ir)->valuedouble, dia = cJSON_GetArrayItem(ds, jd)->valuedouble;
            double v = cJSON_GetArrayItem(cJSON_GetArrayItem(vel, jd), ir)->valuedouble;
            const cJSON *e = cJSON_GetArrayItem(cJSON_GetArrayItem(eta, jd), ir);
            pd_nozzle_input in;
            pd_nozzle_result nr;
            pd_error err;
            pd_nozzle_input_default(&in); /* air, 0.7 MPa, 25 C, generic-low-pressure, 30 mm */
            in.particle_density_kg_m3 = 1e3 * rho;
            in.particle_diameter_m = 1e-6 * dia;
            PD_EXPECT(pd_nozzle_solve(&in, &nr, &err) == PD_OK, "%s", err.msg);
            PD_EXPECT_REL(v, nr.impact_velocity_m_s, 1e-9, "cell velocity = pd_nozzle_solve");
            PD_EXPECT(v >= 200 && v <= 1500, "cell velocity %g in the solver's range", v);
            char body[256];
            snprintf(body, sizeof body,
                     "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":%.17g},\"diameter_um\":%.17g,"
                     "\"velocity_m_s\":%.17g,\"mode\":\"cached\"}",
                     rho, dia, v);
            pd_http_reply r2;
            cJSON *p = NULL;
            PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r2, &p), 200, body);
            PD_EXPECT(cJSON_IsNumber(e), "cell eta is a number");
            PD_EXPECT_REL(e->valuedouble, svc_num(p, "eta"), 1e-12, "cell eta = point query at its velocity");
            cJSON_Delete(p), pd_http_reply_free(&r2);
        }
    cJSON_Delete(j), pd_http_reply_free(&r);

    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?" PROC_Q "&format=csv", &r, NULL), 200, "GET csv");
    PD_EXPECT(r.body && strstr(r.body, "velocity_m_s") && !strstr(r.body, "missing"), "csv: %s", r.body);
    pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?" PROC_Q "&format=svg", &r, NULL), 200, "GET svg");
    PD_EXPECT(r.body && strstr(r.body, "with air at 0.7 MPa, 25 C, generic-low-pressure, 30 mm stand-off"),
              "svg title names the settings");
    pd_http_reply_free(&r);
    /* other settings: another memo key and another grid (none asked: the paper's, all missing) */
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?" PROC_Q "&format=csv", &r, NULL), 200, "GET csv again");
    pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?gas=helium&pressure_mpa=0.7", &r, &j), 200, "GET other settings");
    PD_EXPECT_INT(svc_num(j, "points"), 81, "no job for these settings: the paper's grid");
    PD_EXPECT(svc_num(j, "missing") > 0, "helium cells are not computed");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* strict validation */
    expect_problem(t, &d, "GET", "/v1/maps/pa6?velocity_m_s=300&" PROC_Q, NULL, 422, "velocity_m_s");
    expect_problem(t, &d, "GET", "/v1/maps/pa6?gas=argon", NULL, 422, "gas");
    expect_problem(t, &d, "GET", "/v1/maps/pa6?nozzle=mine", NULL, 422, "nozzle");
    expect_problem(t, &d, "GET", "/v1/maps/pa6?pressure_mpa=-1", NULL, 422, "pressure_mpa");
    expect_problem(t, &d, "GET", "/v1/maps/pa6?temperature_c=5000", NULL, 422, "temperature_c");
    expect_problem(t, &d, "GET", "/v1/maps/pa6?standoff_mm=abc", NULL, 400, "standoff_mm");
    expect_problem(t, &d, "POST", "/v1/maps",
                   "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"process\":" PROC_J
                   ",\"densities_g_cm3\":[8.96],\"diameters_um\":[20]}",
                   422, "process");
    expect_problem(t, &d, "POST", "/v1/maps",
                   "{\"substrate\":\"pa6\",\"process\":{\"pressure_mpa\":\"high\"},\"densities_g_cm3\":[8.96],"
                   "\"diameters_um\":[20]}",
                   422, "process.pressure_mpa");
    expect_problem(t, &d, "POST", "/v1/maps",
                   "{\"substrate\":\"pa6\",\"process\":{\"fuel\":1},\"densities_g_cm3\":[8.96],\"diameters_um\":[20]}",
                   422, "process.fuel");
    expect_problem(t, &d, "POST", "/v1/maps",
                   "{\"substrate\":\"pa6\",\"process\":" PROC_J ",\"psd\":{\"d50_um\":30,\"gsd\":1.5},"
                   "\"densities_g_cm3\":[8.96],\"diameters_um\":[20]}",
                   422, "psd");
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}
