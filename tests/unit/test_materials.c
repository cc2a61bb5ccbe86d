/* test_materials.c — material sets as data: the embedded sets load and equal the solver's reference
 * parameters; malformed files are refused with a message naming the field; a set survives a
 * format -> parse round trip. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "harness.h"
#include "materials.h"
#include "polydep/tnm.h"

PD_TEST(materials, embedded_uhmwpe_equals_table1)
{
    pd_material_set m;
    pd_error err;
    PD_EXPECT(pd_material_load_embedded("uhmwpe", &m, &err) == PD_OK, "load uhmwpe: %s", err.msg);
    pd_tnm_params ref;
    pd_tnm_params_uhmwpe(&ref);
    PD_EXPECT(strcmp(m.id, "uhmwpe") == 0, "id %s", m.id);
    PD_EXPECT_NEAR(m.tnm.mu_a_pa, ref.mu_a_pa, 0, "mu_a");
    PD_EXPECT_NEAR(m.tnm.lambda_lock, ref.lambda_lock, 0, "lambda_lock");
    PD_EXPECT_NEAR(m.tnm.kappa_pa, ref.kappa_pa, 0, "kappa");
    PD_EXPECT_NEAR(m.tnm.tau_hat_a_pa, ref.tau_hat_a_pa, 0, "tau_hat_a");
    PD_EXPECT_NEAR(m.tnm.a_pressure, ref.a_pressure, 0, "a");
    PD_EXPECT_NEAR(m.tnm.m_a, ref.m_a, 0, "m_a");
    PD_EXPECT_NEAR(m.tnm.mu_bi_pa, ref.mu_bi_pa, 0, "mu_bi");
    PD_EXPECT_NEAR(m.tnm.mu_bf_pa, ref.mu_bf_pa, 0, "mu_bf");
    PD_EXPECT_NEAR(m.tnm.beta, ref.beta, 0, "beta");
    PD_EXPECT_NEAR(m.tnm.tau_hat_b_pa, ref.tau_hat_b_pa, 0, "tau_hat_b");
    PD_EXPECT_NEAR(m.tnm.m_b, ref.m_b, 0, "m_b");
    PD_EXPECT_NEAR(m.tnm.mu_c_pa, ref.mu_c_pa, 0, "mu_c");
    PD_EXPECT_NEAR(m.tnm.q, ref.q, 0, "q");
    PD_EXPECT_INT(m.tnm.kappa_mode, PD_TNM_KAPPA_PER_NETWORK, "kappa_mode");
    PD_EXPECT_INT(m.tnm.temperature_factors, 0, "temperature factors off");
    PD_EXPECT_NEAR(m.failure_strain, 1.0, 0, "failure strain");
    PD_EXPECT_NEAR(m.eta_threshold, 0.8, 0, "eta threshold");
    PD_EXPECT(m.json && strstr(m.json, "\"provenance\""), "the file text is kept");
    pd_material_free(&m);
}

PD_TEST(materials, embedded_pa6_is_sane)
{
    pd_material_set m;
    pd_error err;
    PD_EXPECT(pd_material_load_embedded("pa6", &m, &err) == PD_OK, "load pa6: %s", err.msg);
    PD_EXPECT_NEAR(m.density_kg_m3, 1140, 1e-9, "PA6 density");
    PD_EXPECT_NEAR(m.failure_strain, 1.0, 0, "failure strain");
    PD_EXPECT_NEAR(m.eta_threshold, 0.8, 0, "eta threshold");
    double k = pd_tnm_bulk_modulus_pa(&m.tnm);
    PD_EXPECT_REL(k, 5.9e9, 0.02, "PA6 bulk modulus near 5.9 GPa (c_L 2600 m/s)");
    PD_EXPECT(strstr(m.json, "NOT measured") || strstr(m.json, "not measured"),
              "provenance says the targets are not measured");
    pd_material_free(&m);
    char ids[8][32];
    size_t n = pd_material_list_embedded(ids, 8);
    int pa6 = 0, uh = 0;
    for (size_t i = 0; i < n && i < 8; i++) {
        pa6 |= !strcmp(ids[i], "pa6");
        uh |= !strcmp(ids[i], "uhmwpe");
    }
    PD_EXPECT(pa6 && uh, "pa6 and uhmwpe listed (%zu sets)", n);
    PD_EXPECT(pd_material_load_embedded("nylon", &m, &err) == PD_ENOTFOUND, "unknown id: not found");
    PD_EXPECT(pd_material_load_embedded("../x", &m, &err) == PD_ENOTFOUND, "path-like id refused");
}

/* Replace the first occurrence of `from` in the uhmwpe text by `to` and parse it. */
static pd_status mutate(const char *from, const char *to, pd_error *err)
{
    pd_material_set m;
    pd_error e;
    if (pd_material_load_embedded("uhmwpe", &m, &e)) return PD_EINTERNAL;
    char *p = strstr(m.json, from);
    if (!p) {
        pd_material_free(&m);
        return PD_EINTERNAL;
    }
    size_t a = (size_t)(p - m.json), n = strlen(m.json) + strlen(to) + 1;
    char *txt = malloc(n);
    memcpy(txt, m.json, a);
    strcpy(txt + a, to);
    strcat(txt, p + strlen(from));
    pd_material_set out;
    pd_status rc = pd_material_parse(txt, strlen(txt), &out, err);
    if (rc == PD_OK) pd_material_free(&out);
    free(txt);
    pd_material_free(&m);
    return rc;
}

PD_TEST(materials, bad_files_are_refused_naming_the_field)
{
    static const struct {
        const char *from, *to, *needle;
    } cases[] = {
        {"\"model\": \"tnm\",", "\"model\": \"tnm\", \"colour\": 1,", "unknown field colour"},
        {"\"q\": {", "\"qq\": 1, \"q\": {", "unknown field tnm.qq"},
        {"\"value\": 3.25, \"unit\": \"-\"", "\"value\": 3.25, \"unit\": \"-\", \"x\": 2", "tnm.lambda_lock.x"},
        {"\"density_kg_m3\": 935", "\"density_kg_m3\": \"935\"", "density_kg_m3 must be a number"},
        {"\"density_kg_m3\": 935", "\"density_kg_m3\": 1e999", "density_kg_m3 must be finite"},
        {"\"density_kg_m3\": 935", "\"density_kg_m3\": -5", "density_kg_m3 must be in"},
        {"\"mu_bf\": {\"value\": 79.1e6", "\"mu_bf\": {\"value\": 400e6", "mu_bf_pa"},
        {"\"lambda_lock\": {\"value\": 3.25", "\"lambda_lock\": {\"value\": 0.9", "tnm.lambda_lock.value"},
        {"\"unit\": \"Pa\"", "\"unit\": \"psi\"", "tnm.mu_a.unit"},
        {"\"kappa_mode\": \"per_network\"", "\"kappa_mode\": \"both\"", "tnm.kappa_mode"},
        {"\"temperature_factors\": false", "\"temperature_factors\": 0", "tnm.temperature_factors"},
        {"\"eta_threshold\": 0.8,", "", "missing field eta_threshold"},
        {"\"m_b\": {\"value\": 20, \"unit\": \"-\"},", "", "missing field tnm.m_b"},
        {"\"id\": \"uhmwpe\"", "\"id\": \"UHM WPE\"", "id must use"},
        {"\"model\": \"tnm\"", "\"model\": \"neo-hooke\"", "model must be"},
        {"\"summary\":", "\"sumary\":", "provenance.summary"},
        {"{\n  \"id\"", "[{\n  \"id\"", "not valid JSON"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        pd_error err = {{0}};
        pd_status rc = mutate(cases[i].from, cases[i].to, &err);
        PD_EXPECT(rc == PD_EINVAL, "case %zu (%s): expected refusal, got %d", i, cases[i].needle, (int)rc);
        PD_EXPECT(strstr(err.msg, cases[i].needle) != NULL, "case %zu: message '%s' should name '%s'", i, err.msg,
                  cases[i].needle);
    }
    /* MPa are converted at the edge */
    pd_material_set m;
    pd_error err;
    PD_EXPECT(pd_material_load_embedded("uhmwpe", &m, &err) == PD_OK, "%s", err.msg);
    char *p = strstr(m.json, "\"mu_a\": {\"value\": 200e6, \"unit\": \"Pa\"}");
    PD_EXPECT(p != NULL, "uhmwpe text has mu_a in Pa");
    pd_material_free(&m);
    PD_EXPECT(mutate("\"mu_a\": {\"value\": 200e6, \"unit\": \"Pa\"}", "\"mu_a\": {\"value\": 200, \"unit\": \"MPa\"}",
                     &err) == PD_OK,
              "mu_a in MPa accepted: %s", err.msg);
}

PD_TEST(materials, files_and_round_trip)
{
    pd_material_set m, back;
    pd_error err;
    PD_EXPECT(pd_material_load_embedded("uhmwpe", &m, &err) == PD_OK, "%s", err.msg);
    char *txt = pd_material_format(&m, "{\"summary\": \"round trip test\"}", &err);
    PD_EXPECT(txt != NULL, "format: %s", err.msg);
    char path[] = "/tmp/pd-test-material-XXXXXX";
    int fd = mkstemp(path);
    PD_EXPECT(fd >= 0, "mkstemp");
    FILE *fp = fdopen(fd, "w");
    fputs(txt, fp);
    fclose(fp);
    free(txt);
    pd_status rc = pd_material_load_any(path, &back, &err);
    unlink(path);
    PD_EXPECT(rc == PD_OK, "load the written file: %s", err.msg);
    PD_EXPECT(memcmp(&m.tnm, &back.tnm, sizeof m.tnm) == 0, "TNM parameters survive the round trip");
    PD_EXPECT_NEAR(back.density_kg_m3, m.density_kg_m3, 0, "density survives");
    pd_material_free(&back);
    pd_material_free(&m);
    PD_EXPECT(pd_material_load_file("/nonexistent/x.json", &m, &err) == PD_ENOTFOUND, "missing file");
    PD_EXPECT(strstr(err.msg, "/nonexistent/x.json") != NULL, "message names the file: %s", err.msg);
    PD_EXPECT(pd_material_load_any("pa6", &m, &err) == PD_OK, "an id loads the embedded set: %s", err.msg);
    pd_material_free(&m);
}

/* The solver's built-in PA6 (for code without a JSON loader) is the shipped pa6.json to 6 digits. */
PD_TEST(materials, builtin_pa6_equals_shipped)
{
    pd_material_set m;
    pd_error err;
    PD_EXPECT(pd_material_load_embedded("pa6", &m, &err) == PD_OK, "%s", err.msg);
    pd_tnm_params b;
    pd_tnm_params_pa6_provisional(&b);
    const double got[13] = {b.mu_a_pa,  b.lambda_lock, b.kappa_pa,     b.tau_hat_a_pa, b.a_pressure, b.m_a, b.mu_bi_pa,
                            b.mu_bf_pa, b.beta,        b.tau_hat_b_pa, b.m_b,          b.mu_c_pa,    b.q};
    const double want[13] = {m.tnm.mu_a_pa, m.tnm.lambda_lock, m.tnm.kappa_pa, m.tnm.tau_hat_a_pa, m.tnm.a_pressure,
                             m.tnm.m_a,     m.tnm.mu_bi_pa,    m.tnm.mu_bf_pa, m.tnm.beta,         m.tnm.tau_hat_b_pa,
                             m.tnm.m_b,     m.tnm.mu_c_pa,     m.tnm.q};
    for (int i = 0; i < 13; i++)
        PD_EXPECT_NEAR(got[i], want[i], 1e-5 * fabs(want[i]), "built-in pa6 parameter");
    PD_EXPECT_INT(b.kappa_mode, m.tnm.kappa_mode, "kappa_mode");
    pd_material_free(&m);
}
