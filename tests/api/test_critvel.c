/* test_critvel.c — POST /v1/critical-velocity and GET /v1/window/{substrate} against a real daemon
 * over a cache seeded with a closed-form eta(v, d) = 0.6 + 0.0015 (v - 200) + 0.002 (d_um - 30) and
 * penetration / diameter = 0.3 + 0.004 (v - 200), so the critical velocity is 200 + (0.2 - 0.002 (d - 30))
 * / 0.0015 m/s (333.3 at 30 um) and the crater passes the diameter at 375 m/s; both are linear in v, so
 * the cache's trilinear interpolation reproduces them exactly. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "cache.h"
#include "cli_solve.h"
#include "harness.h"
#include "materials.h"
#include "polydep/coverage.h"
#include "polydep/version.h"
#include "seed.h"
#include "svc.h"

static double eta_of(double v, double d_um)
{
    return 0.6 + 0.0015 * (v - 200) + 0.002 * (d_um - 30);
}
static double vcr_of(double d_um)
{
    return 200 + (0.2 - 0.002 * (d_um - 30)) / 0.0015;
}

static int seed(const char *db, pd_error *err)
{
    pd_material_set m;
    memset(&m, 0, sizeof m);
    if (pd_material_load_embedded("pa6", &m, err)) return -1;
    pd_cache *c = NULL;
    int rc = pd_cache_open(db, &c, err) ? -1 : 0;
    static const double rho[2] = {8.95, 9.95}, d[3] = {25, 30, 35}, v[3] = {200, 300, 400};
    for (int i = 0; !rc && i < 2; i++)
        for (int j = 0; !rc && j < 3; j++)
            for (int k = 0; !rc && k < 3; k++) {
                pd_cache_key key;
                pd_cache_result r;
                memset(&r, 0, sizeof r);
                r.eta = eta_of(v[k], d[j]);
                r.rebound_velocity_m_s = v[k] * sqrt(1 - r.eta);
                snprintf(r.end_reason, sizeof r.end_reason, "separated");
                r.max_penetration_m = 1e-6 * d[j] * (0.3 + 0.004 * (v[k] - 200));
                r.energy_json = "{}";
                rc = pd_cache_key_make("pa6", m.version, PD_SOLVER_MODEL_VERSION, "coarse", 1e3 * rho[i], 1e-6 * d[j],
                                       v[k], &key, err) ||
                             pd_cache_put(c, &key, &r, err)
                         ? -1
                         : 0;
            }
    /* the seeded points as a precomputed grid (a done map job over their axes), the only box the store
     * interpolates in (jobs.h pd_job_map_grids) */
    static const long vs[3] = {200, 300, 400}, rs[2] = {8950, 9950}, ds[3] = {25000, 30000, 35000};
    pd_cache_key like;
    if (!rc && (pd_cache_key_make("pa6", m.version, PD_SOLVER_MODEL_VERSION, "coarse", 8950, 25e-6, 200, &like, err) ||
                seed_done_map_job(c, &like, vs, 3, rs, 2, ds, 3, err)))
        rc = -1;
    pd_cache_close(c);
    pd_material_free(&m);
    return rc;
}

/* A daemon over a fresh database seeded by seed(); NULL, or what failed. */
static const char *start_seeded(pd_test_daemon *d, pd_error *err)
{
    memset(d, 0, sizeof *d);
    err->msg[0] = '\0';
    if (pd_daemon_scratch(d, 0)) return "scratch folder";
    if (seed(d->db_path, err)) return "seeding the cache";
    return svc_start(d, 1, NULL) ? "daemon did not start" : NULL;
}

static double item(const cJSON *o, const char *name, int i)
{
    const cJSON *a = cJSON_GetObjectItemCaseSensitive(o, name), *x = a ? cJSON_GetArrayItem(a, i) : NULL;
    return cJSON_IsNumber(x) ? x->valuedouble : NAN;
}

PD_TEST(api_critvel, critical_velocity_and_window_from_the_cache)
{
    pd_test_daemon d;
    pd_error err;
    const char *why = start_seeded(&d, &err);
    PD_EXPECT(!why, "%s: %s", why, err.msg);
    pd_http_reply r;
    cJSON *j = NULL;

    /* on a grid point (9.95 g/cm3, 30 um): the crossing of the interpolant along v */
    long st = svc_post(&d, "/v1/critical-velocity",
                       "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":9.95},\"diameter_um\":30}", 0, &r, &j);
    PD_EXPECT(st == 200 && j, "POST /v1/critical-velocity: %ld %s", st, r.body);
    double vc = svc_num(j, "critical_velocity_m_s");
    PD_EXPECT_NEAR(vc, vcr_of(30), 1.0, "v_cr at 30 um (1 m/s key resolution)");
    PD_EXPECT(item(j, "bracket_m_s", 0) <= vcr_of(30) && vcr_of(30) <= item(j, "bracket_m_s", 1),
              "the bracket holds the exact crossing");
    PD_EXPECT(!strcmp(svc_str(j, "outcome"), "found") && svc_num(j, "eta_threshold") == 0.8, "outcome, threshold");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* Cu 8.96 g/cm3, 32 um: interpolated in density and diameter; the interval spans the corners' v_cr */
    st = svc_post(&d, "/v1/critical-velocity",
                  "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":32}", 0, &r, &j);
    PD_EXPECT(st == 200 && j, "Cu 32 um: %ld %s", st, r.body);
    PD_EXPECT_NEAR(svc_num(j, "critical_velocity_m_s"), vcr_of(32), 1.0, "v_cr at 32 um");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "interpolated"), "source %s", svc_str(j, "source"));
    PD_EXPECT_NEAR(item(j, "interval_m_s", 0), vcr_of(35), 1.0, "interval from the 35 um corner");
    PD_EXPECT_NEAR(item(j, "interval_m_s", 1), vcr_of(30), 1.0, "interval to the 30 um corner");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* nothing cached around 12 um: mode cached answers 404 naming what to precompute */
    st = svc_post(&d, "/v1/critical-velocity",
                  "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":12,\"mode\":\"cached\"}",
                  0, &r, &j);
    PD_EXPECT(st == 404 && strstr(r.body, "POST /v1/maps"), "uncached: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    st = svc_post(&d, "/v1/critical-velocity",
                  "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300}",
                  0, &r, &j);
    PD_EXPECT(st == 422 && strstr(r.body, "velocity_m_s"), "velocity given: %ld %s", st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* the window over the paper's diameters: 25, 30, 35 um known, the others missing */
    st = svc_get(&d, "/v1/window/pa6?density_g_cm3=9.95", &r, &j);
    PD_EXPECT(st == 200 && j, "GET /v1/window: %ld %s", st, r.body);
    const cJSON *rows = cJSON_GetObjectItemCaseSensitive(j, "window");
    int known = 0;
    for (const cJSON *row = rows ? rows->child : NULL; row; row = row->next) {
        double dd = svc_num(row, "diameter_um"), v = svc_num(row, "critical_velocity_m_s");
        if (dd == 25 || dd == 30 || dd == 35) {
            PD_EXPECT_NEAR(v, vcr_of(dd), 1.0, "window v_cr");
            const cJSON *up = cJSON_GetObjectItemCaseSensitive(row, "upper_limit");
            PD_EXPECT_NEAR(svc_num(up, "velocity_m_s"), 375.0, 1.0, "crater as deep as the diameter at 375 m/s");
            known++;
        } else {
            PD_EXPECT(!strcmp(svc_str(row, "outcome"), "missing"), "%g um is not cached: %s", dd,
                      svc_str(row, "outcome"));
        }
    }
    PD_EXPECT_INT(known, 3, "three diameters cached");
    PD_EXPECT_INT((int)svc_num(j, "missing"), 6, "six diameters missing");
    cJSON_Delete(j), pd_http_reply_free(&r);

    st = svc_get(&d, "/v1/window/pa6?density_g_cm3=9.95&format=csv", &r, NULL);
    PD_EXPECT(st == 200 && strstr(r.content_type, "text/csv") && strstr(r.body, "\n30.0,333.") &&
                  strstr(r.body, ",375."),
              "CSV: %s", r.body);
    pd_http_reply_free(&r);
    st = svc_get(&d, "/v1/window/pa6?density_g_cm3=9.95&format=svg", &r, NULL);
    PD_EXPECT(st == 200 && strstr(r.content_type, "image/svg+xml") && strstr(r.body, "<svg") &&
                  strstr(r.body, "class=\"window\"") && strstr(r.body, "30.0 um: v_cr 33") &&
                  strstr(r.body, "upper limit 375 m/s"),
              "SVG: %.300s", r.body);
    pd_http_reply_free(&r);
    st = svc_get(&d, "/v1/window/pa6?material=Xx", &r, NULL);
    PD_EXPECT_INT(st, 422, "unknown material");
    pd_http_reply_free(&r);
    st = svc_get(&d, "/v1/window/nope?material=Cu", &r, NULL);
    PD_EXPECT_INT(st, 404, "unknown substrate");
    pd_http_reply_free(&r);
    pd_daemon_stop(&d, 0);
    pd_daemon_cleanup(&d);
}

/* Every prediction answer carries eta_interval and interval_verdict: a cached point has a point interval and
 * the point verdict and probability; an interpolated one the interpolation's error estimate (half the spread
 * of its corners), borderline when that straddles the threshold, and a probability pulled towards 0.5. */
PD_TEST(api_critvel, prediction_interval_and_borderline)
{
    pd_test_daemon d;
    pd_error err;
    const char *why = start_seeded(&d, &err);
    PD_EXPECT(!why, "%s: %s", why, err.msg);
    pd_coverage_model cm;
    pd_coverage_model_default(&cm);
    static const struct {
        double v, eta, lo, hi;
        const char *verdict, *interval_verdict;
    } cases[] = {
        {400, 0.9, 0.9, 0.9, "deposit", "deposit"},         /* a cached point */
        {250, 0.675, 0.6, 0.75, "rebound", "rebound"},      /* interpolated, far below */
        {320, 0.78, 0.705, 0.855, "rebound", "borderline"}, /* interpolated, straddles 0.8 */
    };
    for (int i = 0; i < 3; i++) {
        char body[256];
        snprintf(body, sizeof body,
                 "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":9.95},\"diameter_um\":30,"
                 "\"velocity_m_s\":%g,\"mode\":\"cached\"}",
                 cases[i].v);
        pd_http_reply r;
        cJSON *j = NULL;
        long st = svc_post(&d, "/v1/predict", body, 0, &r, &j);
        PD_EXPECT(st == 200 && j, "predict at %g m/s: %ld %s", cases[i].v, st, r.body);
        PD_EXPECT_NEAR(svc_num(j, "eta"), cases[i].eta, 1e-9, "eta");
        PD_EXPECT_NEAR(item(j, "eta_interval", 0), cases[i].lo, 1e-9, "interval low end");
        PD_EXPECT_NEAR(item(j, "eta_interval", 1), cases[i].hi, 1e-9, "interval high end");
        PD_EXPECT(!strcmp(svc_str(j, "verdict"), cases[i].verdict), "verdict %s", svc_str(j, "verdict"));
        PD_EXPECT(!strcmp(svc_str(j, "interval_verdict"), cases[i].interval_verdict), "interval_verdict %s at %g m/s",
                  svc_str(j, "interval_verdict"), cases[i].v);
        double p = svc_num(j, "deposition_probability"), p_point = pd_coverage_probability(&cm, cases[i].eta);
        if (i == 0)
            PD_EXPECT_NEAR(p, p_point, 1e-12, "a point interval keeps the point probability");
        else
            PD_EXPECT(fabs(p - 0.5) < fabs(p_point - 0.5), "P %g nearer 0.5 than the point P %g", p, p_point);
        cJSON_Delete(j), pd_http_reply_free(&r);
    }
    pd_daemon_stop(&d, 0);
    pd_daemon_cleanup(&d);
}

/* The discretisation offset of the standard-mesh result at seeded point i: a fixed pseudo-random draw in
 * [-0.03, 0.03] (a linear congruential generator, Numerical Recipes' constants), the same on every run. */
static double finer_offset(int i)
{
    unsigned long x = 16u + 7919u * (unsigned long)i;
    for (int k = 0; k < 3; k++)
        x = (1664525ul * x + 1013904223ul) & 0xfffffffful;
    return 0.06 * ((double)x / 4294967296.0) - 0.03;
}

/* Store eta at (rho g/cm3, d um, v m/s) under the given material version and mesh. */
static int put_eta(pd_cache *c, const char *version, const char *mesh, double rho, double d, double v, double eta,
                   pd_error *err)
{
    pd_cache_key key;
    pd_cache_result r;
    memset(&r, 0, sizeof r);
    r.eta = eta;
    r.rebound_velocity_m_s = v * sqrt(1 - eta);
    snprintf(r.end_reason, sizeof r.end_reason, "separated");
    r.energy_json = "{}";
    return pd_cache_key_make("pa6", version, PD_SOLVER_MODEL_VERSION, mesh, 1e3 * rho, 1e-6 * d, v, &key, err) ||
                   pd_cache_put(c, &key, &r, err)
               ? -1
               : 0;
}

/* Over the closed-form cache of seed() (coarse, the daemon's mesh): the standard mesh's result at the
 * 9.95 g/cm3 points (eta + finer_offset), all 19 ensemble members at 9.95 g/cm3, 30 um, 400 m/s (eta 0.9 +
 * 0.01 (m - 10) / 9: 0.89..0.91) and 200 m/s (0.6 + the same), and 7 members at 300 m/s. */
static int seed_parts(const char *db, pd_error *err)
{
    pd_material_set m;
    memset(&m, 0, sizeof m);
    if (pd_material_load_embedded("pa6", &m, err)) return -1;
    pd_cache *c = NULL;
    int rc = pd_cache_open(db, &c, err) ? -1 : 0;
    static const double d[3] = {25, 30, 35}, v[3] = {200, 300, 400};
    for (int j = 0; !rc && j < 3; j++)
        for (int k = 0; !rc && k < 3; k++)
            rc = put_eta(c, m.version, "standard", 9.95, d[j], v[k], eta_of(v[k], d[j]) + finer_offset(3 * j + k), err);
    char mv[64];
    for (int i = 1; !rc && i <= PD_ETA_ENSEMBLE_MEMBERS; i++) {
        snprintf(mv, sizeof mv, "%s+m%02d", m.version, i);
        double dm = 0.01 * (i - 10) / 9.0;
        rc = put_eta(c, mv, "coarse", 9.95, 30, 400, 0.9 + dm, err) ||
             put_eta(c, mv, "coarse", 9.95, 30, 200, 0.6 + dm, err) ||
             (i <= 7 && put_eta(c, mv, "coarse", 9.95, 30, 300, eta_of(300, 30) + dm, err));
    }
    pd_cache_close(c);
    pd_material_free(&m);
    return rc;
}

/* predict at (9.95 g/cm3, d, v) in mode cached; the document (caller deletes) or NULL. */
static cJSON *predict_cached(pd_test_daemon *d, double d_um, double v)
{
    char body[256];
    snprintf(body, sizeof body,
             "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":9.95},\"diameter_um\":%g,\"velocity_m_s\":%g,"
             "\"mode\":\"cached\"}",
             d_um, v);
    pd_http_reply r;
    cJSON *j = NULL;
    long st = svc_post(d, "/v1/predict", body, 0, &r, &j);
    pd_http_reply_free(&r);
    if (st != 200) {
        cJSON_Delete(j);
        return NULL;
    }
    return j;
}

/* The daemon's own parts (answer_interval.h): where the standard mesh's result is cached the interval holds
 * it and names the part; where all 19 members are cached the material part is their range, in closed form
 * (eta_interval.h); with 7 of 19 it is left out and said so; points far from the threshold are never
 * borderline. */
PD_TEST(api_critvel, interval_parts_from_the_finer_mesh_and_the_members_in_the_cache)
{
    pd_test_daemon d;
    pd_error err;
    const char *why = start_seeded(&d, &err);
    PD_EXPECT(!why, "%s: %s", why, err.msg);
    pd_daemon_stop(&d, 0);
    PD_EXPECT(seed_parts(d.db_path, &err) == 0, "seeding the parts: %s", err.msg);
    PD_EXPECT(svc_start(&d, 1, NULL) == 0, "daemon did not restart");
    static const double ds[3] = {25, 30, 35}, vs[3] = {200, 300, 400};
    for (int j = 0; j < 3; j++)
        for (int k = 0; k < 3; k++) {
            cJSON *a = predict_cached(&d, ds[j], vs[k]);
            PD_EXPECT(a != NULL, "predict at %g um, %g m/s", ds[j], vs[k]);
            if (!a) continue;
            double eta = eta_of(vs[k], ds[j]), fine = eta + finer_offset(3 * j + k);
            const cJSON *dp = cJSON_GetObjectItemCaseSensitive(
                cJSON_GetObjectItemCaseSensitive(a, "eta_interval_parts"), "discretisation");
            PD_EXPECT(!strcmp(svc_str(dp, "finer_mesh"), "standard") && !strcmp(svc_str(dp, "mesh"), "coarse"),
                      "the part names its meshes at %g um, %g m/s", ds[j], vs[k]);
            PD_EXPECT_NEAR(svc_num(dp, "half_width"), fabs(fine - eta), 1e-9, "discretisation half-width");
            PD_EXPECT(item(a, "eta_interval", 0) <= fine + 1e-12 && fine <= item(a, "eta_interval", 1) + 1e-12,
                      "[%g, %g] holds the standard mesh's eta %g at %g um, %g m/s", item(a, "eta_interval", 0),
                      item(a, "eta_interval", 1), fine, ds[j], vs[k]);
            cJSON_Delete(a);
        }
    /* 30 um, 400 m/s: eta 0.9, finer 0.9 + f, members 0.89..0.91 -> below = above = sqrt(f^2 + 0.01^2) */
    cJSON *a = predict_cached(&d, 30, 400);
    double f = finer_offset(3 * 1 + 2), h = sqrt(f * f + 1e-4);
    PD_EXPECT(a != NULL, "predict at 400 m/s");
    const cJSON *mp =
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(a, "eta_interval_parts"), "material");
    PD_EXPECT(svc_num(mp, "members") == 19, "the material part from 19 members");
    PD_EXPECT_NEAR(svc_num(mp, "eta_lo"), 0.89, 1e-12, "members' lowest eta");
    PD_EXPECT_NEAR(svc_num(mp, "eta_hi"), 0.91, 1e-12, "members' highest eta");
    PD_EXPECT_NEAR(item(a, "eta_interval", 0), 0.9 - h, 1e-9, "low end in quadrature");
    PD_EXPECT_NEAR(item(a, "eta_interval", 1), 0.9 + h, 1e-9, "high end in quadrature");
    PD_EXPECT(!strcmp(svc_str(a, "interval_verdict"), "deposit"), "0.1 above the threshold: deposit, not borderline");
    cJSON_Delete(a);
    a = predict_cached(&d, 30, 200);
    PD_EXPECT(a && !strcmp(svc_str(a, "interval_verdict"), "rebound"), "0.2 below the threshold: rebound");
    cJSON_Delete(a);
    /* 7 of 19 members at 300 m/s: no material part, and the answer says how many are cached */
    a = predict_cached(&d, 30, 300);
    const cJSON *parts = cJSON_GetObjectItemCaseSensitive(a, "eta_interval_parts");
    char *missing = cJSON_PrintUnformatted(cJSON_GetObjectItemCaseSensitive(parts, "not_computed"));
    PD_EXPECT(a && !cJSON_GetObjectItemCaseSensitive(parts, "material") && missing &&
                  strstr(missing, "7 of 19 ensemble members cached"),
              "partial ensemble left out: %s", missing ? missing : "(none)");
    cJSON_free(missing);
    cJSON_Delete(a);
    /* 8.95 g/cm3 has no standard-mesh result: the part is named as not computed */
    char body[200];
    snprintf(body, sizeof body,
             "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8.95},\"diameter_um\":30,"
             "\"velocity_m_s\":300,\"mode\":\"cached\"}");
    pd_http_reply r;
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r, &a), 200, "predict at 8.95 g/cm3");
    PD_EXPECT(strstr(r.body, "no standard-mesh result cached for this point") != NULL, "the answer says why: %.600s",
              r.body);
    PD_EXPECT_NEAR(item(a, "eta_interval", 0), item(a, "eta_interval", 1), 0, "no part: a point interval");
    cJSON_Delete(a), pd_http_reply_free(&r);
    pd_daemon_stop(&d, 0);
    pd_daemon_cleanup(&d);
}

/* A powder: the velocity at which a mass fraction q deposits. With eta(v, d) of seed(), the sizes that
 * deposit at v are those above d*(v) = 30 + (0.2 - 0.0015 (v - 200)) / 0.002 um, so for a log-normal by mass
 * (D50 30 um, sigma_g 1.08) F(v) = 1 - Phi(ln(d*(v) / 30) / ln 1.08) and v_q = v_cr(30 * 1.08^z), z the
 * standard-normal quantile of 1 - q (z(0.1) = -1.2815516, z(0.5) = 0, z(0.75) = 0.6744898). */
PD_TEST(api_critvel, powder_mass_fraction_velocities_against_the_closed_form)
{
    pd_test_daemon d;
    pd_error err;
    const char *why = start_seeded(&d, &err);
    PD_EXPECT(!why, "%s: %s", why, err.msg);
    pd_http_reply r;
    cJSON *j = NULL;
    const char *powder =
        "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":9.95},\"psd\":{\"d50_um\":30,\"gsd\":1.08}";
    char body[320];
    snprintf(body, sizeof body, "%s}", powder);
    long st = svc_post(&d, "/v1/critical-velocity", body, 0, &r, &j);
    PD_EXPECT(st == 200 && j, "POST with a psd: %ld %.400s", st, r.body);
    const cJSON *fr = cJSON_GetObjectItemCaseSensitive(j, "mass_fraction_velocities");
    PD_EXPECT(cJSON_GetArraySize(fr) == 2, "default fractions 50 %% and 90 %%");
    static const double q[2] = {0.5, 0.9}, z[2] = {0, -1.2815516};
    for (int i = 0; i < 2; i++) {
        const cJSON *row = cJSON_GetArrayItem(fr, i);
        double want = vcr_of(30 * pow(1.08, z[i]));
        PD_EXPECT_NEAR(svc_num(row, "mass_fraction"), q[i], 1e-12, "the fraction asked for");
        PD_EXPECT(!strcmp(svc_str(row, "outcome"), "found"), "outcome %s", svc_str(row, "outcome"));
        /* 1 m/s key resolution, and F linear between the nine size slices' velocities (0.2 m/s at 90 %) */
        PD_EXPECT_NEAR(svc_num(row, "velocity_m_s"), want, 1.5, "v at the fraction of the mass");
    }
    const cJSON *sizes = cJSON_GetObjectItemCaseSensitive(j, "sizes");
    double msum = 0;
    PD_EXPECT(cJSON_GetArraySize(sizes) == 9, "nine size slices by default");
    for (const cJSON *s = sizes ? sizes->child : NULL; s; s = s->next) {
        msum += svc_num(s, "mass_fraction");
        PD_EXPECT_NEAR(svc_num(s, "critical_velocity_m_s"), vcr_of(svc_num(s, "diameter_um")), 1.5,
                       "v_cr of a slice (keys: 1 m/s, 0.1 um)");
    }
    PD_EXPECT_NEAR(msum, 1, 1e-9, "the slices hold all the mass");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* given fractions; a fraction out of (0, 1) is refused naming it */
    snprintf(body, sizeof body, "%s,\"mass_fractions\":[0.25],\"mode\":\"cached\"}", powder);
    st = svc_post(&d, "/v1/critical-velocity", body, 0, &r, &j);
    PD_EXPECT(st == 200, "given fractions: %ld %.300s", st, r.body);
    PD_EXPECT_NEAR(
        svc_num(cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(j, "mass_fraction_velocities"), 0), "velocity_m_s"),
        vcr_of(30 * pow(1.08, 0.6744898)), 1.5, "v at 25 %% of the mass");
    cJSON_Delete(j), pd_http_reply_free(&r);
    snprintf(body, sizeof body, "%s,\"mass_fractions\":[0.5,1.2]}", powder);
    PD_EXPECT_INT(svc_post(&d, "/v1/critical-velocity", body, 0, &r, &j), 422, "a fraction of 1.2");
    PD_EXPECT(!strcmp(svc_str(j, "field"), "mass_fractions[1]"), "field %s", svc_str(j, "field"));
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* off the seeded sizes: cached is 404 naming the psd; auto queues five samples per slice as one job */
    const char *far = "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":5},\"psd\":{\"d50_um\":12,\"gsd\":1.2,"
                      "\"nodes\":3}";
    snprintf(body, sizeof body, "%s,\"mode\":\"cached\"}", far);
    PD_EXPECT_INT(svc_post(&d, "/v1/critical-velocity", body, 0, &r, &j), 404, "an uncached powder in mode cached");
    PD_EXPECT(!strcmp(svc_str(j, "field"), "psd"), "field %s", svc_str(j, "field"));
    cJSON_Delete(j), pd_http_reply_free(&r);
    snprintf(body, sizeof body, "%s}", far);
    PD_EXPECT_INT(svc_post(&d, "/v1/critical-velocity", body, 0, &r, &j), 202, "an uncached powder in mode auto");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, loc, &r, &j), 200, "the job");
    PD_EXPECT_NEAR(svc_num(j, "total"), 15, 0, "five samples for each of three slices");
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT(svc_delete(&d, loc, 0, &r, &j) >= 200, "cancel");
    cJSON_Delete(j), pd_http_reply_free(&r);
    pd_daemon_stop(&d, 0);
    pd_daemon_cleanup(&d);
}

/* Mode auto on an empty cache: the search's five samples (200..400 m/s at the query's own density and
 * diameter) are queued as one job (202 + Location); once it is done the same POST answers, and direct
 * impacts at v_cr -+ 10 m/s lie on either side of the threshold. Real solves, coarse mesh. */
PD_TEST(api_critvel, misses_are_solved_through_a_job)
{
    pd_test_daemon d;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    static const char body[] = "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30}";
    pd_http_reply r;
    cJSON *j = NULL;
    long st = svc_post(&d, "/v1/critical-velocity", body, 0, &r, &j);
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    PD_EXPECT(st == 202 && !strncmp(loc, "/v1/jobs/", 9), "miss: %ld, Location %s, %s", st, loc, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    cJSON *job = svc_poll_job(&d, loc, 120 * svc_slow());
    PD_EXPECT(job && !strcmp(svc_str(job, "state"), "done"), "job state %s", job ? svc_str(job, "state") : "?");
    cJSON_Delete(job);
    st = svc_post(&d, "/v1/critical-velocity", body, 0, &r, &j);
    PD_EXPECT(st == 200 && j, "after the job: %ld %s", st, r.body);
    double vc = svc_num(j, "critical_velocity_m_s");
    cJSON_Delete(j), pd_http_reply_free(&r);
    pd_test_note(t, "Cu 30 um, coarse, from 5 cached samples: v_cr %.1f m/s", vc);
    PD_EXPECT(vc > 200 && vc < 400, "v_cr %g inside the searched range", vc);
    double e_lo, e_hi;
    pd_error err;
    PD_EXPECT(pd_cli_solve_eta("pa6", "coarse", 8960, 30e-6, vc - 10, &e_lo, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(pd_cli_solve_eta("pa6", "coarse", 8960, 30e-6, vc + 10, &e_hi, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(e_lo < 0.8 && e_hi > 0.8, "direct eta %.4f at v_cr - 10 and %.4f at v_cr + 10", e_lo, e_hi);
    pd_daemon_stop(&d, 0);
    pd_daemon_cleanup(&d);
}
