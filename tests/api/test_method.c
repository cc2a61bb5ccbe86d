/* test_method.c — the method (ale, erosion) as part of the cache key and of the API, against a real daemon:
 * the same point cached under both methods is two rows, each served to its own method only; the model of
 * every answer names the method and the failure strain used (the substrate's under erosion, none under
 * ALE); a bad method or a failure strain the method cannot honour is a 422 naming the field; polydepd
 * --method sets the default; an erosion solve is stored under its own key. The seeded etas are arbitrary
 * distinct values (0.9 ALE, 0.7 erosion) so that serving one method's row for the other shows. */
#include <math.h>
#include <sqlite3.h>
#include <stdio.h>
#include <string.h>
#include "cache.h"
#include "harness.h"
#include "materials.h"
#include "polydep/impact.h"
#include "polydep/version.h"
#include "seed.h"
#include "solve.h"
#include "svc.h"

#define ETA_ALE 0.9
#define ETA_EROSION 0.7
#define ETA_DAMAGE 0.8 /* ALE with damage from a log strain of 1.4 */
#define CU30 "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30"

/* One fake row of method m (under ALE with damage from damage_strain when > 0) at (rho, 30 um, v): eta and Vr
 * consistent by Eq. 4. */
static int put_row_damage(pd_cache *c, const char *material_version, pd_impact_method m, double damage_strain,
                          double rho_kg_m3, double v, double eta, pd_error *err)
{
    pd_cache_key k;
    pd_cache_result r;
    memset(&r, 0, sizeof r);
    r.eta = eta;
    r.rebound_velocity_m_s = v * sqrt(1 - eta);
    snprintf(r.end_reason, sizeof r.end_reason, "separated");
    r.max_penetration_m = 5e-6;
    r.energy_json = "{}";
    return pd_cache_key_make("pa6", material_version, pd_solve_model_version(m), "coarse", rho_kg_m3, 30e-6, v, &k,
                             err) ||
                   (damage_strain > 0 && pd_solve_key_set_damage(&k, damage_strain, err)) ||
                   pd_cache_put(c, &k, &r, err)
               ? -1
               : 0;
}

static int put_row(pd_cache *c, const char *material_version, pd_impact_method m, double rho_kg_m3, double v,
                   double eta, pd_error *err)
{
    return put_row_damage(c, material_version, m, 0, rho_kg_m3, v, eta, err);
}

/* Cu (8.96 g/cm3) at 300 m/s under both methods, 250 m/s under ALE only; 8.95 g/cm3 (a cell of the paper's
 * map) at 300 m/s under both. *failure_strain: the set's. */
static int seed(const char *db, double *failure_strain, pd_error *err)
{
    pd_material_set m;
    memset(&m, 0, sizeof m);
    if (pd_material_load_embedded("pa6", &m, err)) return -1;
    *failure_strain = m.failure_strain;
    pd_cache *c = NULL;
    int rc = pd_cache_open(db, &c, err) || put_row(c, m.version, PD_METHOD_ALE, 8960, 300, ETA_ALE, err) ||
                     put_row(c, m.version, PD_METHOD_ALE, 8950, 300, ETA_ALE, err) ||
                     put_row(c, m.version, PD_METHOD_EROSION, 8960, 300, ETA_EROSION, err) ||
                     put_row(c, m.version, PD_METHOD_EROSION, 8950, 300, ETA_EROSION, err) ||
                     put_row_damage(c, m.version, PD_METHOD_ALE, 1.4, 8960, 300, ETA_DAMAGE, err) ||
                     put_row(c, m.version, PD_METHOD_ALE, 8960, 250, 0.85, err)
                 ? -1
                 : 0;
    pd_cache_close(c);
    pd_material_free(&m);
    return rc;
}

static const char *start_seeded(pd_test_daemon *d, const char *const *extra, double *fs, pd_error *err)
{
    memset(d, 0, sizeof *d);
    err->msg[0] = '\0';
    if (pd_daemon_scratch(d, 0)) return "scratch folder";
    if (seed(d->db_path, fs, err)) return "seeding the cache";
    return svc_start(d, 1, extra) ? "daemon did not start" : NULL;
}

/* The problem's field of a 422 answer, or "". */
static const char *field_of(const cJSON *j)
{
    return svc_str(j, "field");
}

PD_TEST(api_method, each_method_is_served_its_own_rows)
{
    pd_test_daemon d;
    pd_error err;
    double fs = 0;
    const char *why = start_seeded(&d, NULL, &fs, &err);
    PD_EXPECT(!why, "%s: %s", why, err.msg);
    pd_http_reply r;
    cJSON *j = NULL;

    /* no method: the daemon's default, ALE; the model says so and names no failure strain */
    long st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":300,\"mode\":\"cached\"}", 0, &r, &j);
    PD_EXPECT(st == 200 && j, "default method: %ld %s", st, r.body);
    PD_EXPECT_NEAR(svc_num(j, "eta"), ETA_ALE, 1e-12, "the ALE row");
    const cJSON *model = cJSON_GetObjectItemCaseSensitive(j, "model");
    PD_EXPECT(!strcmp(svc_str(model, "method"), "ale") &&
                  !strcmp(svc_str(model, "solver_version"), PD_SOLVER_MODEL_VERSION) &&
                  cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(model, "failure_strain")),
              "ALE model: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* erosion: its own row, the substrate's failure strain */
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":300,\"mode\":\"cached\",\"method\":\"erosion\"}", 0, &r,
                  &j);
    PD_EXPECT(st == 200 && j, "erosion: %ld %s", st, r.body);
    PD_EXPECT_NEAR(svc_num(j, "eta"), ETA_EROSION, 1e-12, "the erosion row");
    model = cJSON_GetObjectItemCaseSensitive(j, "model");
    PD_EXPECT(!strcmp(svc_str(model, "method"), "erosion") &&
                  strcmp(svc_str(model, "solver_version"), PD_SOLVER_MODEL_VERSION) != 0 &&
                  svc_num(model, "failure_strain") == fs,
              "erosion model (failure strain %g): %s", fs, r.body);
    PD_EXPECT(strstr(svc_str(cJSON_GetObjectItemCaseSensitive(j, "inputs"), "cache_key"), "erosion") != NULL,
              "the cache key names the method: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* 250 m/s is cached under ALE only: never served to erosion */
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":250,\"mode\":\"cached\",\"method\":\"erosion\"}", 0, &r,
                  &j);
    PD_EXPECT_INT(st, 404, "erosion at 250 m/s has no row of its own");
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":250,\"mode\":\"cached\",\"method\":\"ale\"}", 0, &r, &j);
    PD_EXPECT(st == 200 && svc_num(j, "eta") == 0.85, "ALE at 250 m/s: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* a batch mixes methods, each item its own row */
    st = svc_post(&d, "/v1/predict/batch",
                  "{\"queries\":[" CU30 ",\"velocity_m_s\":300,\"mode\":\"cached\",\"method\":\"erosion\"}," CU30
                  ",\"velocity_m_s\":300,\"mode\":\"cached\"}," CU30
                  ",\"velocity_m_s\":300,\"mode\":\"cached\",\"method\":\"euler\"}]}",
                  0, &r, &j);
    const cJSON *res = cJSON_GetObjectItemCaseSensitive(j, "results");
    PD_EXPECT(st == 200 && cJSON_GetArraySize(res) == 3, "batch: %ld %s", st, r.body);
    PD_EXPECT_NEAR(svc_num(cJSON_GetArrayItem(res, 0), "eta"), ETA_EROSION, 1e-12, "batch item 0, erosion");
    PD_EXPECT_NEAR(svc_num(cJSON_GetArrayItem(res, 1), "eta"), ETA_ALE, 1e-12, "batch item 1, default");
    const cJSON *bad = cJSON_GetArrayItem(res, 2);
    PD_EXPECT(svc_num(bad, "status") == 422 &&
                  !strcmp(svc_str(cJSON_GetObjectItemCaseSensitive(bad, "problem"), "field"), "queries[2].method"),
              "batch item 2, a bad method: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* a bad method is a 422 naming the field, wherever it is given */
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":300,\"method\":\"lagrange\"}", 0, &r, &j);
    PD_EXPECT(st == 422 && !strcmp(field_of(j), "method"), "predict, bad method: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":300,\"method\":1}", 0, &r, &j);
    PD_EXPECT(st == 422 && !strcmp(field_of(j), "method"), "predict, method a number: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/predict",
                  "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"psd\":{\"d50_um\":30,\"gsd\":1.5},"
                  "\"velocity_m_s\":300,\"method\":\"ALE\"}",
                  0, &r, &j);
    PD_EXPECT(st == 422 && !strcmp(field_of(j), "method"), "powder, bad method: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/critical-velocity", CU30 ",\"method\":\"x\"}", 0, &r, &j);
    PD_EXPECT(st == 422 && !strcmp(field_of(j), "method"), "critical velocity, bad method: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/maps",
                  "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8.96],\"diameters_um\":[30],"
                  "\"method\":\"x\"}",
                  1, &r, &j);
    PD_EXPECT(st == 422 && !strcmp(field_of(j), "method"), "map request, bad method: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=300&method=x", &r, &j);
    PD_EXPECT(st == 422 && !strcmp(field_of(j), "method"), "GET map, bad method: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_get(&d, "/v1/window/pa6?material=Cu&method=x", &r, &j);
    PD_EXPECT(st == 422 && !strcmp(field_of(j), "method"), "window, bad method: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* failure_strain: under erosion only the substrate's own */
    /* under ALE a failure strain starts the regularised damage: a model of its own, never the plain ALE row */
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":300,\"mode\":\"cached\",\"failure_strain\":1.4}", 0, &r,
                  &j);
    model = cJSON_GetObjectItemCaseSensitive(j, "model");
    PD_EXPECT(st == 200 && svc_num(j, "eta") == ETA_DAMAGE && !strcmp(svc_str(model, "method"), "ale") &&
                  svc_num(model, "damage_strain") == 1.4 &&
                  cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(model, "failure_strain")) &&
                  strstr(svc_str(model, "solver_version"), "-ale-damage1.40"),
              "ALE with damage from 1.4, its own row: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":300,\"mode\":\"cached\",\"failure_strain\":1.2}", 0, &r,
                  &j);
    PD_EXPECT_INT(st, 404, "ALE with damage from 1.2 has no row (not the plain ALE one, not 1.4's)");
    cJSON_Delete(j), pd_http_reply_free(&r);
    char body[256];
    snprintf(body, sizeof body,
             CU30 ",\"velocity_m_s\":300,\"mode\":\"cached\",\"method\":\"erosion\",\"failure_strain\":%.17g}", fs);
    st = svc_post(&d, "/v1/predict", body, 0, &r, &j);
    PD_EXPECT(st == 200 && svc_num(j, "eta") == ETA_EROSION, "erosion with its own failure strain: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    snprintf(body, sizeof body,
             CU30 ",\"velocity_m_s\":300,\"mode\":\"cached\",\"method\":\"erosion\",\"failure_strain\":%.17g}",
             0.6 * fs);
    st = svc_post(&d, "/v1/predict", body, 0, &r, &j);
    PD_EXPECT(st == 422 && !strcmp(field_of(j), "failure_strain"), "erosion with another failure strain: %ld %s", st,
              r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* a map at 300 m/s reads its method's rows: the cell at 30 um (row 4), 8.95 g/cm3 (column 6) */
    st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=300&method=erosion", &r, &j);
    const cJSON *eta = cJSON_GetObjectItemCaseSensitive(j, "eta");
    PD_EXPECT(st == 200 && !strcmp(svc_str(j, "method"), "erosion") &&
                  cJSON_GetArrayItem(cJSON_GetArrayItem(eta, 4), 6)->valuedouble == ETA_EROSION,
              "erosion map: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=300", &r, &j);
    eta = cJSON_GetObjectItemCaseSensitive(j, "eta");
    PD_EXPECT(st == 200 && !strcmp(svc_str(j, "method"), "ale") &&
                  cJSON_GetArrayItem(cJSON_GetArrayItem(eta, 4), 6)->valuedouble == ETA_ALE,
              "default map: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    svc_finish(t, &d);
}

PD_TEST(api_method, polydepd_method_sets_the_default)
{
    pd_test_daemon d;
    pd_error err;
    double fs = 0;
    static const char *const extra[] = {"--method", "erosion", NULL};
    const char *why = start_seeded(&d, extra, &fs, &err);
    PD_EXPECT(!why, "%s: %s", why, err.msg);
    pd_http_reply r;
    cJSON *j = NULL;
    long st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":300,\"mode\":\"cached\"}", 0, &r, &j);
    PD_EXPECT(st == 200 && svc_num(j, "eta") == ETA_EROSION &&
                  !strcmp(svc_str(cJSON_GetObjectItemCaseSensitive(j, "model"), "method"), "erosion"),
              "default erosion: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":300,\"mode\":\"cached\",\"method\":\"ale\"}", 0, &r, &j);
    PD_EXPECT(st == 200 && svc_num(j, "eta") == ETA_ALE, "a query's method overrides the default: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    svc_finish(t, &d);
}

/* The rows of db under solver version v. */
static int rows_of(const char *db, const char *v)
{
    sqlite3 *s = NULL;
    sqlite3_stmt *st = NULL;
    int n = -1;
    if (sqlite3_open_v2(db, &s, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK &&
        sqlite3_prepare_v2(s, "SELECT COUNT(*) FROM results WHERE solver_version = ?1", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_bind_text(st, 1, v, -1, SQLITE_STATIC) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
        n = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(s);
    return n;
}

/* A real erosion solve (coarse, about a second): stored under the erosion key, served to erosion, not to ALE. */
PD_TEST(api_method, an_erosion_solve_is_stored_under_its_own_key)
{
    pd_test_daemon d;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    pd_http_reply r;
    cJSON *j = NULL;
    const char *q = CU30 ",\"velocity_m_s\":320,\"method\":\"erosion\",\"wait_s\":60}";
    long st = svc_post(&d, "/v1/predict", q, 0, &r, &j);
    PD_EXPECT(st == 200 && !strcmp(svc_str(j, "source"), "solver"), "erosion solve: %ld %s", st, r.body);
    double eta = svc_num(j, "eta");
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(rows_of(d.db_path, pd_solve_model_version(PD_METHOD_EROSION)), 1, "one erosion row");
    PD_EXPECT_INT(rows_of(d.db_path, PD_SOLVER_MODEL_VERSION), 0, "no ALE row");
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":320,\"method\":\"erosion\",\"mode\":\"cached\"}", 0, &r,
                  &j);
    PD_EXPECT(st == 200 && !strcmp(svc_str(j, "source"), "cache") && svc_num(j, "eta") == eta,
              "erosion again, from the cache: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":320,\"mode\":\"cached\"}", 0, &r, &j);
    PD_EXPECT_INT(st, 404, "the erosion row is not served to ALE");
    cJSON_Delete(j), pd_http_reply_free(&r);
    /* ALE with damage from a log strain of 1.0 (the solver's damage_strain): solved and stored under its key */
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":320,\"failure_strain\":1.0,\"wait_s\":60}", 0, &r, &j);
    PD_EXPECT(st == 200 && !strcmp(svc_str(j, "source"), "solver") &&
                  svc_num(cJSON_GetObjectItemCaseSensitive(j, "model"), "damage_strain") == 1.0,
              "ALE with damage solve: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(rows_of(d.db_path, PD_SOLVER_MODEL_BASE "-ale-damage1.00"), 1, "one ALE-with-damage row");
    PD_EXPECT_INT(rows_of(d.db_path, PD_SOLVER_MODEL_VERSION), 0, "still no plain ALE row");
    svc_finish(t, &d);
}

/* A perforated run at 400 m/s and an honest one at 300 m/s (8.95 g/cm3, 30 um, ALE), inside a done map job
 * over both velocities: the 400 m/s point answers verdict invalid with eta null, its end and a warning; 350
 * m/s is not interpolated through it; the map lists the cell as invalid. */
static int seed_perforated(const char *db, pd_error *err)
{
    pd_material_set m;
    memset(&m, 0, sizeof m);
    if (pd_material_load_embedded("pa6", &m, err)) return -1;
    pd_cache *c = NULL;
    int rc = pd_cache_open(db, &c, err) || put_row(c, m.version, PD_METHOD_ALE, 8950, 300, ETA_ALE, err) ? -1 : 0;
    pd_cache_key k, like;
    pd_cache_result r;
    memset(&r, 0, sizeof r);
    r.eta = NAN;
    snprintf(r.end_reason, sizeof r.end_reason, "perforated");
    r.max_penetration_m = 4 * 15e-6; /* 4 radii */
    r.energy_json = "{}";
    static const long vs[2] = {300, 400}, rs[1] = {8950}, ds[1] = {30000};
    if (!rc && (pd_cache_key_make("pa6", m.version, PD_SOLVER_MODEL_VERSION, "coarse", 8950, 30e-6, 400, &k, err) ||
                pd_cache_put(c, &k, &r, err) ||
                pd_cache_key_make("pa6", m.version, PD_SOLVER_MODEL_VERSION, "coarse", 8950, 30e-6, 300, &like, err) ||
                seed_done_map_job(c, &like, vs, 2, rs, 1, ds, 1, err)))
        rc = -1;
    pd_cache_close(c);
    pd_material_free(&m);
    return rc;
}

#define RHO895 "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8.95},\"diameter_um\":30"

PD_TEST(api_method, a_perforated_run_is_answered_invalid_and_never_interpolated)
{
    pd_test_daemon d;
    pd_error err = {{0}};
    memset(&d, 0, sizeof d);
    PD_EXPECT(pd_daemon_scratch(&d, 0) == 0 && seed_perforated(d.db_path, &err) == 0, "seeding: %s", err.msg);
    PD_EXPECT(svc_start(&d, 1, NULL) == 0, "daemon did not start");
    pd_http_reply r;
    cJSON *j = NULL;
    long st = svc_post(&d, "/v1/predict", RHO895 ",\"velocity_m_s\":400,\"mode\":\"cached\"}", 0, &r, &j);
    PD_EXPECT(st == 200 && j, "perforated point: %ld %s", st, r.body);
    PD_EXPECT(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(j, "eta")) && !strcmp(svc_str(j, "verdict"), "invalid") &&
                  cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(j, "deposition_probability")),
              "eta null, verdict invalid: %s", r.body);
    PD_EXPECT(!strcmp(svc_str(cJSON_GetObjectItemCaseSensitive(j, "details"), "end"), "perforated"),
              "the end named: %s", r.body);
    PD_EXPECT(strstr(r.body, "no eta: the run ended perforated") && strstr(r.body, "4.0 particle radii deep") &&
                  strstr(r.body, "--depth-radii"),
              "the warning says why, how deep and what to do: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* between the honest 300 m/s corner and the perforated one: not interpolated */
    st = svc_post(&d, "/v1/predict", RHO895 ",\"velocity_m_s\":350,\"mode\":\"cached\"}", 0, &r, &j);
    PD_EXPECT_INT(st, 404, "350 m/s is not interpolated through the perforated corner");
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/predict", RHO895 ",\"velocity_m_s\":300,\"mode\":\"cached\"}", 0, &r, &j);
    PD_EXPECT(st == 200 && !strcmp(svc_str(j, "verdict"), "deposit"), "the honest corner: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* the map: the cell is invalid at 400 m/s, missing (not interpolated) at 350 m/s */
    st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=400", &r, &j);
    const cJSON *cells = cJSON_GetObjectItemCaseSensitive(j, "invalid_cells");
    PD_EXPECT(
        st == 200 && svc_num(j, "invalid") == 1 && svc_num(j, "missing") == 0 &&
            !strcmp(svc_str(cJSON_GetArrayItem(cells, 0), "end"), "perforated") &&
            cJSON_IsNull(cJSON_GetArrayItem(cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(j, "eta"), 0), 0)),
        "map at 400 m/s: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=350", &r, &j);
    PD_EXPECT(st == 200 && svc_num(j, "missing") == 1 && svc_num(j, "interpolated") == 0, "map at 350 m/s: %ld %s", st,
              r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_get(&d, "/v1/maps/pa6?velocity_m_s=400&format=csv", &r, NULL);
    PD_EXPECT(st == 200 && strstr(r.body, "8.95,30.0,400,,invalid"), "CSV: %s", r.body);
    pd_http_reply_free(&r);
    svc_finish(t, &d);
}

/* A real perforating run (erosion, coarse mesh, Cu 30 um at 1200 m/s through the 5 R block; about a second):
 * solved, stored and answered invalid, then the same from the cache. */
PD_TEST(api_method, a_real_perforation_is_stored_and_answered_invalid)
{
    pd_test_daemon d;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    pd_http_reply r;
    cJSON *j = NULL;
    const char *q = CU30 ",\"velocity_m_s\":1200,\"method\":\"erosion\",\"mode\":\"exact\",\"wait_s\":60}";
    long st = svc_post(&d, "/v1/predict", q, 0, &r, &j);
    PD_EXPECT(st == 200 && !strcmp(svc_str(j, "source"), "solver") && !strcmp(svc_str(j, "verdict"), "invalid") &&
                  !strcmp(svc_str(cJSON_GetObjectItemCaseSensitive(j, "details"), "end"), "perforated") &&
                  strstr(r.body, "block 5.0 radii deep"),
              "perforating solve: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(rows_of(d.db_path, pd_solve_model_version(PD_METHOD_EROSION)), 1, "the run is stored");
    st = svc_post(&d, "/v1/predict", CU30 ",\"velocity_m_s\":1200,\"method\":\"erosion\",\"mode\":\"cached\"}", 0, &r,
                  &j);
    PD_EXPECT(st == 200 && !strcmp(svc_str(j, "source"), "cache") && !strcmp(svc_str(j, "verdict"), "invalid"),
              "from the cache: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    svc_finish(t, &d);
}
