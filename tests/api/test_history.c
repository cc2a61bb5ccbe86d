/* test_history.c — GET /v1/results/{id}/history against a real daemon: a solve stores its energy history
 * and final crater profile with its result; the predict answer names the id; JSON and CSV (by ?format and
 * by Accept) agree; unknown ids and results stored before histories existed are 404. Coarse mesh. */
#include <math.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"
#include "svc.h"

#define PI 3.141592653589793

static int count_lines(const char *s)
{
    int n = 0;
    for (; s && *s; s++)
        n += *s == '\n';
    return n;
}

/* One result row as a store before schema 8 would have left it: in results, none in result_history. */
static int insert_old_result(const char *db_path, const char *material_version, const char *solver_version)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    int ok = sqlite3_open(db_path, &db) == SQLITE_OK && sqlite3_busy_timeout(db, 5000) == SQLITE_OK &&
             sqlite3_prepare_v2(db,
                                "INSERT INTO results(substrate, material_version, solver_version, mesh, velocity_m_s, "
                                "density_kg_m3, diameter_nm, eta, rebound_velocity_m_s, end_reason, max_penetration_m, "
                                "crater_radius_m, eroded_volume_m3, contact_time_s, energy_drift_frac, "
                                "artificial_over_internal, wall_time_s, steps, energy_json) VALUES ('pa6', ?1, ?2, "
                                "'coarse', 250, 8960, 30000, 0.75, 125, 'separated', 1e-5, 1e-5, 0, 1e-7, 0.001, "
                                "0.01, 1, 100, '{}')",
                                -1, &st, NULL) == SQLITE_OK;
    if (ok) {
        sqlite3_bind_text(st, 1, material_version, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 2, solver_version, -1, SQLITE_STATIC);
        ok = sqlite3_step(st) == SQLITE_DONE;
    }
    sqlite3_finalize(st);
    sqlite3_close(db);
    return ok ? 0 : -1;
}

PD_TEST(api_history, a_solve_stores_its_energy_history_and_crater)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    const double rho = 8960, dia = 30e-6, v = 300;
    PD_EXPECT_INT(svc_post(&d, "/v1/predict",
                           "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8.96},\"diameter_um\":30,"
                           "\"velocity_m_s\":300,\"mode\":\"exact\",\"wait_s\":60}",
                           0, &r, &j),
                  200, "a solve");
    char id[32], path[96];
    snprintf(id, sizeof id, "%s", svc_str(j, "result_id"));
    double vr = svc_num(j, "rebound_velocity_m_s");
    double pen = svc_num(cJSON_GetObjectItemCaseSensitive(j, "details"), "max_penetration_m");
    PD_EXPECT(strlen(id) == 16 && strspn(id, "0123456789abcdef") == 16, "result_id is 16 hex digits: %.300s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    snprintf(path, sizeof path, "/v1/results/%s/history", id);
    PD_EXPECT_INT(svc_get(&d, path, &r, &j), 200, "GET the history");
    PD_EXPECT(!strcmp(svc_str(j, "result_id"), id), "the answer names its id");
    const cJSON *en = cJSON_GetObjectItemCaseSensitive(j, "energy");
    const cJSON *ts = cJSON_GetObjectItemCaseSensitive(en, "t_s");
    const cJSON *kp = cJSON_GetObjectItemCaseSensitive(en, "kinetic_particle_j");
    const cJSON *tot = cJSON_GetObjectItemCaseSensitive(en, "total_j");
    int n = cJSON_GetArraySize(ts);
    PD_EXPECT(n >= 50 && n <= 250, "a few hundred samples at most (downsampled from 1/2000 of the time limit): %d", n);
    PD_EXPECT(cJSON_GetArraySize(kp) == n && cJSON_GetArraySize(tot) == n, "columns of equal length");
    /* closed forms: KE0 = 1/2 (4/3 pi R^3 rho) V^2 at the start, 1/2 M Vr^2 at the end (seed paper Eq. 4's Vr) */
    const double M = 4.0 / 3.0 * PI * pow(0.5 * dia, 3) * rho, ke0 = 0.5 * M * v * v;
    PD_EXPECT_NEAR(cJSON_GetArrayItem(kp, 0)->valuedouble / ke0, 1, 0.01, "initial kinetic energy of the particle");
    PD_EXPECT_NEAR(cJSON_GetArrayItem(kp, n - 1)->valuedouble / ke0, vr * vr / (v * v), 0.01,
                   "final kinetic energy = 1/2 M Vr^2");
    double tprev = -1, worst = 0;
    for (int i = 0; i < n; i++) {
        double ti = cJSON_GetArrayItem(ts, i)->valuedouble;
        PD_EXPECT(ti > tprev, "time increases at sample %d", i);
        tprev = ti;
        double d_tot = fabs(cJSON_GetArrayItem(tot, i)->valuedouble - ke0) / ke0;
        if (d_tot > worst) worst = d_tot;
    }
    PD_EXPECT(worst <= 0.0101, "total energy within the solver's 1 %% guard of KE0 everywhere: %.4f", worst);

    const cJSON *cr = cJSON_GetObjectItemCaseSensitive(j, "crater_profile");
    const cJSON *rr = cJSON_GetObjectItemCaseSensitive(cr, "r_m"), *zz = cJSON_GetObjectItemCaseSensitive(cr, "z_m");
    int nc = cJSON_GetArraySize(rr);
    PD_EXPECT(nc >= 10 && cJSON_GetArraySize(zz) == nc, "a crater profile of %d nodes", nc);
    double zmin = 0, rprev = -1;
    for (int i = 0; i < nc; i++) {
        double ri = cJSON_GetArrayItem(rr, i)->valuedouble, zi = cJSON_GetArrayItem(zz, i)->valuedouble;
        PD_EXPECT(ri >= rprev, "r from the axis outwards at node %d", i);
        rprev = ri;
        if (zi < zmin) zmin = zi;
    }
    PD_EXPECT_NEAR(cJSON_GetArrayItem(rr, 0)->valuedouble, 0, 1e-12, "the profile starts on the axis");
    /* the crater recovers elastically after the deepest instant: 0 < depth <= max penetration */
    PD_EXPECT(-zmin > 0.2 * pen && -zmin <= pen * 1.001, "crater depth %.3g m against max penetration %.3g m", -zmin,
              pen);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* CSV: ?format=csv and Accept: text/csv, one header and n rows; the crater table with nc rows */
    char csv_path[128];
    snprintf(csv_path, sizeof csv_path, "%s?format=csv", path);
    PD_EXPECT_INT(svc_get(&d, csv_path, &r, NULL), 200, "CSV");
    PD_EXPECT(strstr(r.content_type, "text/csv") != NULL, "CSV content type %s", r.content_type);
    PD_EXPECT(strncmp(r.body, "t_s,kinetic_particle_j,", 23) == 0, "CSV header: %.80s", r.body);
    PD_EXPECT_INT(count_lines(r.body), n + 1, "CSV rows");
    pd_http_reply_free(&r);
    const char *const acc[] = {"Accept: text/csv", NULL};
    PD_EXPECT(pd_http(&d, "GET", path, NULL, 0, acc, &r) == 0 && r.status == 200 && strstr(r.content_type, "text/csv"),
              "Accept: text/csv gives CSV: %ld %s", r.status, r.content_type);
    PD_EXPECT_INT(count_lines(r.body), n + 1, "CSV rows by Accept");
    pd_http_reply_free(&r);
    snprintf(csv_path, sizeof csv_path, "%s?format=csv&part=crater", path);
    PD_EXPECT_INT(svc_get(&d, csv_path, &r, NULL), 200, "crater CSV");
    PD_EXPECT(strncmp(r.body, "r_m,z_m\n", 8) == 0, "crater CSV header: %.40s", r.body);
    PD_EXPECT_INT(count_lines(r.body), nc + 1, "crater CSV rows");
    pd_http_reply_free(&r);
    snprintf(csv_path, sizeof csv_path, "%s?format=svg", path);
    PD_EXPECT_INT(svc_get(&d, csv_path, &r, &j), 400, "an unknown format");
    cJSON_Delete(j), pd_http_reply_free(&r);
    svc_finish(t, &d);
}

PD_TEST(api_history, unknown_ids_and_results_without_history_are_404)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    PD_EXPECT_INT(svc_get(&d, "/v1/results/0123456789abcdef/history", &r, &j), 404, "an unknown id");
    PD_EXPECT(strstr(svc_str(j, "detail"), "solved before histories were stored") != NULL, "detail: %.300s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/results/not-an-id/history", &r, &j), 404, "a malformed id");
    PD_EXPECT(strstr(svc_str(j, "detail"), "16 hex digits") != NULL, "detail: %.300s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/results/0123456789abcdef", &r, &j), 404, "no resource without /history");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* a result stored before histories existed: the answer has a result_id, its history is 404 */
    char mv[64] = "", sv[64] = "";
    PD_EXPECT_INT(svc_get(&d, "/v1/materials/pa6", &r, &j), 200, "material set");
    snprintf(mv, sizeof mv, "%s", svc_str(j, "version"));
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/version", &r, &j), 200, "version");
    snprintf(sv, sizeof sv, "%s", svc_str(j, "solver_model_version"));
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT(insert_old_result(d.db_path, mv, sv) == 0, "insert an old-style result");
    PD_EXPECT_INT(svc_post(&d, "/v1/predict",
                           "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8.96},\"diameter_um\":30,"
                           "\"velocity_m_s\":250,\"mode\":\"cached\"}",
                           0, &r, &j),
                  200, "the old result from the cache");
    char path[96];
    snprintf(path, sizeof path, "/v1/results/%s/history", svc_str(j, "result_id"));
    PD_EXPECT(strlen(path) == strlen("/v1/results//history") + 16, "the old result has an id: %.300s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, path, &r, &j), 404, "no history for an old result");
    cJSON_Delete(j), pd_http_reply_free(&r);
    svc_finish(t, &d);
}
