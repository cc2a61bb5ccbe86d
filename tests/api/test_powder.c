/* test_powder.c — powders and spray settings through the real API (server/powder.c, issue 6): a PSD query
 * (202 job, its result, then the same query from the cache) whose fractions and coverage are the psd and
 * coverage modules' integration of the per-size etas it returns; a process query whose velocities are
 * the nozzle module's; the spray dose moving coverage the right way; bad psd/process/spray fields
 * answered 422 naming the field. Coarse mesh, --no-precompute, few nodes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"
#include "polydep/coverage.h"
#include "polydep/nozzle.h"
#include "polydep/psd.h"
#include "svc.h"

#define CU "\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"}"
#define CU_RHO 8960.0

static const cJSON *get(const cJSON *o, const char *name)
{
    return cJSON_GetObjectItemCaseSensitive(o, name);
}

static int has_warning(const cJSON *doc, const char *needle)
{
    const cJSON *w;
    cJSON_ArrayForEach(w, get(doc, "warnings")) if (cJSON_IsString(w) && strstr(w->valuestring, needle)) return 1;
    return 0;
}

/* Recompute the distribution results of doc from its own per-size etas with the solver modules, as
 * docs/coverage.md section 5 says a server does; NULL when they agree, else what differs. */
static const char *check_integration(const cJSON *doc, const pd_psd *psd, size_t n, double rho,
                                     double mass_per_area_kg_m2)
{
    static char why[256];
    const cJSON *dist = get(doc, "distribution"), *sizes = get(dist, "sizes");
    if ((size_t)cJSON_GetArraySize(sizes) != n) return "wrong number of sizes";
    pd_psd_node nodes[PD_PSD_MAX_NODES];
    static pd_error err;
    if (pd_psd_nodes(psd, n, nodes, &err)) return err.msg;
    pd_coverage_model cm;
    pd_coverage_model_default(&cm);
    double p[PD_PSD_MAX_NODES], v[PD_PSD_MAX_NODES];
    for (size_t i = 0; i < n; i++) {
        const cJSON *s = cJSON_GetArrayItem(sizes, (int)i);
        if (fabs(svc_num(s, "diameter_um") - 1e6 * nodes[i].diameter_m) > 1e-9) return "node diameter";
        if (fabs(svc_num(s, "mass_fraction") - nodes[i].mass_fraction) > 1e-12) return "node mass fraction";
        p[i] = pd_coverage_probability(&cm, svc_num(s, "eta"));
        v[i] = svc_num(s, "velocity_m_s");
        if (fabs(svc_num(s, "deposition_probability") - p[i]) > 1e-12) return "per-size P is not P(eta)";
    }
    pd_psd_deposit dep;
    if (pd_psd_integrate(nodes, n, p, &dep, &err)) return err.msg;
    if (fabs(svc_num(dist, "mass_fraction_deposited") - dep.mass_fraction) > 1e-12) return "mass fraction";
    if (fabs(svc_num(dist, "number_fraction_deposited") - dep.number_fraction) > 1e-12) return "number fraction";
    if (fabs(svc_num(dist, "area_fraction_deposited") - dep.area_fraction) > 1e-12) return "area fraction";
    pd_coverage_input ci = {
        rho, n == 1 ? nodes[0].diameter_m : pd_psd_sauter_m(psd), nodes, n, p, v, mass_per_area_kg_m2};
    pd_coverage_result cr;
    if (pd_coverage_predict(&cm, &ci, &cr, &err)) return err.msg;
    if (fabs(svc_num(doc, "coverage_pct") - 100 * cr.coverage) > 1e-9) {
        snprintf(why, sizeof why, "coverage %.9g %%, the coverage module gives %.9g %%", svc_num(doc, "coverage_pct"),
                 100 * cr.coverage);
        return why;
    }
    return NULL;
}

PD_TEST(api_powder, psd_query_job_then_cache_integrates_per_size_etas)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    const char *q = "{" CU ",\"psd\":{\"d10_um\":22,\"d50_um\":32,\"d90_um\":41,\"nodes\":3},\"velocity_m_s\":300";
    char body[512];

    /* cached mode on an empty cache: 404, nothing queued */
    snprintf(body, sizeof body, "%s,\"mode\":\"cached\"}", q);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r, &j), 404, "cached mode, empty cache");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* wait_s 0: a 202 with one job for the three points */
    snprintf(body, sizeof body, "%s,\"wait_s\":0}", q);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r, &j), 202, "PSD miss with wait_s 0");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    PD_EXPECT(!strncmp(loc, "/v1/jobs/", 9), "Location: '%s'", loc);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* a point query for the D50 node (mass median 30.675 um -> key 30.7 um) shares the powder's flight or
     * its cached result: no second solve of that key (checked by the solve count below) */
    PD_EXPECT_INT(
        svc_post(&d, "/v1/predict", "{" CU ",\"diameter_um\":30.675,\"velocity_m_s\":300,\"wait_s\":60}", 0, &r, &j),
        200, "the D50 node as a point query while the powder's job runs");
    cJSON_Delete(j), pd_http_reply_free(&r);

    j = svc_poll_job(&d, loc, 60 * svc_slow());
    PD_EXPECT(j && !strcmp(svc_str(j, "state"), "done"), "job: %s", j ? cJSON_PrintUnformatted(j) : "none");
    PD_EXPECT(!strcmp(svc_str(j, "kind"), "powder") && svc_num(j, "total") == 3 && svc_num(j, "done") == 3,
              "job kind/total/done: %s", svc_str(j, "kind"));
    PD_EXPECT(!strcmp(svc_str(j, "priority"), "interactive"), "job priority %s", svc_str(j, "priority"));
    cJSON *job_result = cJSON_DetachItemFromObjectCaseSensitive(j, "result");
    cJSON_Delete(j);
    PD_EXPECT(job_result != NULL, "the done job carries the rendered answer");
    PD_EXPECT(!strcmp(svc_str(job_result, "source"), "solver"), "job result source %s", svc_str(job_result, "source"));
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_total"), 3, 0, "one solve per node");

    /* the same query again: 200 at once from the cache, the job's numbers */
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r, &j), 200, "same PSD query after the job");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "cache"), "source %s", svc_str(j, "source"));
    PD_EXPECT_NEAR(svc_num(j, "coverage_pct"), svc_num(job_result, "coverage_pct"), 0, "coverage as in the job");
    PD_EXPECT_NEAR(svc_num(get(j, "distribution"), "mass_fraction_deposited"),
                   svc_num(get(job_result, "distribution"), "mass_fraction_deposited"), 0,
                   "mass fraction as in the job");
    cJSON_Delete(job_result);

    /* the numbers are the psd/coverage modules' integration of the per-size etas returned */
    pd_psd psd;
    pd_psd_fit_info fi;
    pd_error err;
    PD_EXPECT(pd_psd_from_d10_d50_d90(22e-6, 32e-6, 41e-6, &psd, &fi, &err) == PD_OK, "%s", err.msg);
    pd_spray sp;
    double m_a;
    pd_spray_default(&sp);
    PD_EXPECT(pd_spray_mass_per_area(&sp, &m_a, &err) == PD_OK, "%s", err.msg);
    const char *bad = check_integration(j, &psd, 3, CU_RHO, m_a);
    PD_EXPECT(!bad, "%s: %s", bad ? bad : "", r.body);
    const cJSON *sizes = get(get(j, "distribution"), "sizes");
    const cJSON *mid = cJSON_GetArrayItem(sizes, 1);
    PD_EXPECT_NEAR(svc_num(j, "eta"), svc_num(mid, "eta"), 0, "top-level eta is the D50 node's (odd n)");
    PD_EXPECT_NEAR(svc_num(j, "velocity_m_s"), 300, 0, "velocity at the D50");
    PD_EXPECT(strcmp(svc_str(j, "verdict"), svc_num(j, "eta") > 0.8 ? "deposit" : "rebound") == 0, "verdict");
    for (int i = 0; i < 3; i++) {
        double e = svc_num(cJSON_GetArrayItem(sizes, i), "eta");
        PD_EXPECT(e >= -0.01 && e <= 1, "eta of size %d is %g", i, e);
    }
    PD_EXPECT(has_warning(j, "number_fraction_deposited"), "coarse-node warning: %s", r.body);

    /* the powder shares the cache with point queries: the D50 node as a point, cached mode */
    char point[256];
    snprintf(point, sizeof point, "{" CU ",\"diameter_um\":%.6f,\"velocity_m_s\":300,\"mode\":\"cached\"}",
             svc_num(mid, "diameter_um"));
    double eta_mid = svc_num(mid, "eta");
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", point, 0, &r, &j), 200, "the D50 node as a point query");
    PD_EXPECT_NEAR(svc_num(j, "eta"), eta_mid, 0, "the point's eta is the node's");
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* batch: the cached powder at once, a bad one naming its field */
    char batch[1024];
    snprintf(batch, sizeof batch,
             "{\"queries\":[%s},{" CU ",\"psd\":{\"d10_um\":22,\"d50_um\":32,\"d90_um\":30},\"velocity_m_s\":300}]}",
             q);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict/batch", batch, 0, &r, &j), 200, "batch");
    const cJSON *res = get(j, "results");
    PD_EXPECT(svc_num(cJSON_GetArrayItem(res, 0), "status") == 200 &&
                  !strcmp(svc_str(cJSON_GetArrayItem(res, 0), "source"), "cache"),
              "batch[0]: %s", r.body);
    const cJSON *p1 = get(cJSON_GetArrayItem(res, 1), "problem");
    PD_EXPECT(svc_num(cJSON_GetArrayItem(res, 1), "status") == 422 &&
                  !strcmp(svc_str(p1, "field"), "queries[1].psd.d90_um"),
              "batch[1]: %s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_total"), 3, 0, "no further solves");

    /* the wait runs out before five solves are done: 202 with the job, which then finishes */
    const char *q5 = "{" CU ",\"psd\":{\"d10_um\":22,\"d50_um\":32,\"d90_um\":41,\"nodes\":5},\"velocity_m_s\":250,"
                     "\"wait_s\":0.2}";
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", q5, 0, &r, &j), 202, "five points cannot be solved in 0.2 s");
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(&d, loc, 60 * svc_slow());
    PD_EXPECT(j && !strcmp(svc_str(j, "state"), "done") && svc_num(j, "total") == 5, "five-point job: %s",
              j ? cJSON_PrintUnformatted(j) : "none");
    cJSON_Delete(j);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", q5, 0, &r, &j), 200, "the five-point query after its job");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "cache"), "source %s", svc_str(j, "source"));
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_total"), 8, 0, "3 + 5 solves in all");
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

static double nozzle_velocity(double d_m, double p0_pa, pd_nozzle_result *nr)
{
    pd_nozzle_input in;
    pd_error err;
    pd_nozzle_input_default(&in);
    in.p0_pa = p0_pa;
    in.t0_k = 298.15;
    in.standoff_m = 0.030;
    in.particle_density_kg_m3 = CU_RHO;
    in.particle_diameter_m = d_m;
    if (pd_nozzle_solve(&in, nr, &err)) return NAN;
    return nr->impact_velocity_m_s;
}

PD_TEST(api_powder, process_velocities_are_the_nozzle_module_s)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    const char *body =
        "{" CU ",\"psd\":{\"d50_um\":30,\"gsd\":1.3,\"nodes\":3},\"process\":{\"gas\":\"air\","
        "\"pressure_mpa\":0.7,\"temperature_c\":25,\"nozzle\":\"generic-low-pressure\",\"standoff_mm\":30},"
        "\"wait_s\":60}";
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r, &j), 200, "PSD + process, solved within the wait");
    PD_EXPECT(!strcmp(svc_str(j, "source"), "solver"), "source %s", svc_str(j, "source"));
    pd_nozzle_result nr;
    double v50 = nozzle_velocity(30e-6, 0.7e6, &nr);
    PD_EXPECT_REL(svc_num(j, "velocity_m_s"), v50, 1e-9, "velocity at the D50 = pd_nozzle_solve at 30 um");
    PD_EXPECT_REL(svc_num(get(j, "process"), "jet_velocity_m_s"), nr.jet_velocity_m_s, 1e-9, "jet velocity");
    pd_psd psd;
    pd_psd_node nodes[3];
    pd_error err;
    PD_EXPECT(pd_psd_from_median_gsd(30e-6, 1.3, &psd, &err) == PD_OK && pd_psd_nodes(&psd, 3, nodes, &err) == PD_OK,
              "%s", err.msg);
    const cJSON *sizes = get(get(j, "distribution"), "sizes");
    double vprev = INFINITY;
    for (int i = 0; i < 3; i++) {
        const cJSON *s = cJSON_GetArrayItem(sizes, i);
        double want = nozzle_velocity(nodes[i].diameter_m, 0.7e6, &nr);
        PD_EXPECT_REL(svc_num(s, "velocity_m_s"), want, 1e-9, "per-size velocity = pd_nozzle_solve at the node");
        PD_EXPECT(want < vprev, "larger Cu particles are slower (%g after %g m/s)", want, vprev);
        vprev = want;
        /* its eta was solved at that velocity, rounded to the cache's 1 m/s */
        char key[64];
        snprintf(key, sizeof key, "v=%ld|", lround(want));
        PD_EXPECT(strstr(svc_str(s, "cache_key"), key), "cache key %s has %s", svc_str(s, "cache_key"), key);
    }
    pd_spray sp;
    double m_a;
    pd_spray_default(&sp);
    pd_spray_mass_per_area(&sp, &m_a, &err);
    const char *bad = check_integration(j, &psd, 3, CU_RHO, m_a);
    PD_EXPECT(!bad, "%s: %s", bad ? bad : "", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    /* outside the preset's checked 0.4-1.0 MPa: answered, with the nozzle's warning */
    body = "{" CU ",\"diameter_um\":30,\"process\":{\"pressure_mpa\":1.3},\"wait_s\":60}";
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r, &j), 200, "1.3 MPa on the low-pressure preset");
    PD_EXPECT(has_warning(j, "nozzle: "), "nozzle warning: %s", r.body);
    PD_EXPECT_REL(svc_num(j, "velocity_m_s"), nozzle_velocity(30e-6, 1.3e6, &nr), 1e-9, "velocity at 1.3 MPa");
    PD_EXPECT(svc_num(j, "velocity_m_s") > v50, "higher pressure, faster particle");
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

PD_TEST(api_powder, spray_dose_raises_coverage)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    /* one size, one velocity: one solve, then every dose is a cache hit */
    const char *base = "{" CU ",\"diameter_um\":30,\"velocity_m_s\":350,\"wait_s\":60";
    double prev = -1, prev_dose = 0;
    const char *sprays[] = {
        "\"spray\":{\"feed_g_min\":0.1,\"traverse_mm_s\":100,\"spot_width_mm\":5}",
        "\"spray\":{\"feed_g_min\":0.1,\"traverse_mm_s\":100,\"spot_width_mm\":5,\"passes\":10}",
        "\"spray\":{\"feed_g_min\":1,\"traverse_mm_s\":100,\"spot_width_mm\":5,\"passes\":10}",
        "\"spray\":{}", /* the paper's default dose, far into saturation: no lower */
    };
    for (int i = 0; i < 4; i++) {
        char body[512];
        snprintf(body, sizeof body, "%s,%s}", base, sprays[i]);
        PD_EXPECT_INT(svc_post(&d, "/v1/predict", body, 0, &r, &j), 200, sprays[i]);
        const cJSON *sp = get(j, "spray");
        double feed = svc_num(sp, "feed_g_min") / 60e3, trav = 1e-3 * svc_num(sp, "traverse_mm_s"),
               spot = 1e-3 * svc_num(sp, "spot_width_mm"), passes = svc_num(sp, "passes");
        double dose_g_m2 = 1e3 * passes * feed / (trav * spot);
        PD_EXPECT_REL(svc_num(sp, "powder_mass_g_m2"), dose_g_m2, 1e-12, "M_A = passes feed / (traverse spot)");
        PD_EXPECT(dose_g_m2 > prev_dose, "doses increase");
        double cov = svc_num(j, "coverage_pct");
        PD_EXPECT(i == 3 ? cov >= prev - 1e-9 : cov > prev,
                  "coverage %.9g %% at %g g/m2 is not above %.9g %% at %g g/m2", cov, dose_g_m2, prev, prev_dose);
        if (i == 0) PD_EXPECT(has_warning(j, "coverage: "), "low dose carries the dose warning: %s", r.body);
        pd_psd psd;
        pd_error err;
        pd_psd_from_median_gsd(30e-6, 1.0, &psd, &err);
        const char *bad = check_integration(j, &psd, 1, CU_RHO, 1e-3 * dose_g_m2);
        PD_EXPECT(!bad, "%s: %s", bad ? bad : "", r.body);
        prev = cov, prev_dose = dose_g_m2;
        cJSON_Delete(j), pd_http_reply_free(&r);
    }
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_total"), 1, 0, "one solve for four doses");
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

PD_TEST(api_powder, bad_psd_process_spray_fields_are_named)
{
    pd_test_daemon d;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    static const struct {
        const char *body_tail; /* after CU, */
        long status;
        const char *field;
    } cases[] = {
        {"\"psd\":{\"d10_um\":22,\"d50_um\":32,\"d90_um\":30},\"velocity_m_s\":300}", 422, "psd.d90_um"},
        {"\"psd\":{\"d10_um\":35,\"d50_um\":32,\"d90_um\":41},\"velocity_m_s\":300}", 422, "psd.d50_um"},
        {"\"psd\":{\"d10_um\":22,\"d50_um\":32},\"velocity_m_s\":300}", 422, "psd.d90_um"},
        {"\"psd\":{\"d50_um\":32,\"d90_um\":41},\"velocity_m_s\":300}", 422, "psd.d10_um"},
        {"\"psd\":{\"d10_um\":22,\"d90_um\":41},\"velocity_m_s\":300}", 422, "psd.d50_um"},
        {"\"psd\":{\"d50_um\":32,\"gsd\":0.9},\"velocity_m_s\":300}", 422, "psd.gsd"},
        {"\"psd\":{\"d50_um\":32,\"gsd\":1.2,\"d10_um\":20},\"velocity_m_s\":300}", 422, "psd.gsd"},
        {"\"psd\":{\"d50_um\":\"32\"},\"velocity_m_s\":300}", 422, "psd.d50_um"},
        {"\"psd\":{\"d50_um\":500,\"gsd\":1.2},\"velocity_m_s\":300}", 422, "psd.d50_um"},
        {"\"psd\":{\"d50_um\":32,\"gsd\":1.2,\"nodes\":2.5},\"velocity_m_s\":300}", 422, "psd.nodes"},
        {"\"psd\":{\"d50_um\":32,\"gsd\":1.2,\"nodes\":0},\"velocity_m_s\":300}", 422, "psd.nodes"},
        {"\"psd\":{\"d50_um\":32,\"size\":1},\"velocity_m_s\":300}", 422, "psd.size"},
        {"\"psd\":{\"powder\":\"Zn\"},\"velocity_m_s\":300}", 422, "psd.powder"},
        {"\"psd\":{\"powder\":\"Cu\",\"d50_um\":30},\"velocity_m_s\":300}", 422, "psd.powder"},
        {"\"psd\":[22,32,41],\"velocity_m_s\":300}", 422, "psd"},
        {"\"psd\":{\"d50_um\":32,\"gsd\":1.2},\"diameter_um\":30,\"velocity_m_s\":300}", 422, "psd"},
        {"\"diameter_um\":30,\"process\":{\"gas\":\"argon\"}}", 422, "process.gas"},
        {"\"diameter_um\":30,\"process\":{\"gas\":7}}", 422, "process.gas"},
        {"\"diameter_um\":30,\"process\":{\"nozzle\":\"kinetiks-4000\"}}", 422, "process.nozzle"},
        {"\"diameter_um\":30,\"process\":{\"pressure_mpa\":0}}", 422, "process.pressure_mpa"},
        {"\"diameter_um\":30,\"process\":{\"pressure_mpa\":0.15}}", 422, "process.pressure_mpa"}, /* unchoked */
        {"\"diameter_um\":30,\"process\":{\"temperature_c\":5000}}", 422, "process.temperature_c"},
        {"\"diameter_um\":30,\"process\":{\"standoff_mm\":-1}}", 422, "process.standoff_mm"},
        {"\"diameter_um\":30,\"process\":{\"throat_mm\":2}}", 422, "process.throat_mm"},
        {"\"diameter_um\":30,\"process\":\"air\"}", 422, "process"},
        {"\"diameter_um\":30,\"process\":{},\"velocity_m_s\":300}", 422, "process"},
        {"\"diameter_um\":30,\"velocity_m_s\":300,\"spray\":{\"passes\":1.5}}", 422, "spray.passes"},
        {"\"diameter_um\":30,\"velocity_m_s\":300,\"spray\":{\"passes\":0}}", 422, "spray.passes"},
        {"\"diameter_um\":30,\"velocity_m_s\":300,\"spray\":{\"feed_g_min\":0}}", 422, "spray.feed_g_min"},
        {"\"diameter_um\":30,\"velocity_m_s\":300,\"spray\":{\"traverse_mm_s\":-3}}", 422, "spray.traverse_mm_s"},
        {"\"diameter_um\":30,\"velocity_m_s\":300,\"spray\":{\"spot_width_mm\":1e999}}", 422, "spray.spot_width_mm"},
        {"\"diameter_um\":30,\"velocity_m_s\":300,\"spray\":{\"nozzle\":1}}", 422, "spray.nozzle"},
        {"\"diameter_um\":30,\"velocity_m_s\":300,\"spray\":{},\"powder_mass_g_m2\":5}", 422, "spray"},
        {"\"psd\":{\"d50_um\":32,\"gsd\":1.2}}", 422, "velocity_m_s"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char body[512];
        pd_http_reply r;
        cJSON *j = NULL;
        snprintf(body, sizeof body, "{" CU ",%s", cases[i].body_tail);
        long st = svc_post(&d, "/v1/predict", body, 0, &r, &j);
        PD_EXPECT(st == cases[i].status, "%s: status %ld, expected %ld: %s", body, st, cases[i].status, r.body);
        PD_EXPECT(strstr(r.content_type, "application/problem+json"), "%s: content type %s", body, r.content_type);
        if (st == 422)
            PD_EXPECT(!strcmp(svc_str(j, "field"), cases[i].field), "%s: field '%s', expected '%s'", body,
                      svc_str(j, "field"), cases[i].field);
        cJSON_Delete(j), pd_http_reply_free(&r);
    }
    PD_EXPECT(pd_daemon_alive(&d), "the daemon is alive after the bad requests");
    PD_EXPECT_NEAR(svc_metric(&d, "polydep_solves_total"), 0, 0, "no bad request reached the solver");
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}
