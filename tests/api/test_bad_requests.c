/* test_bad_requests.c — a table of malformed, mistyped, out-of-range, oversized and unauthorised requests:
 * each gets its status and an application/problem+json document naming the field; the daemon stays up. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"
#include "svc.h"

typedef struct bad_case {
    const char *method, *path, *content_type, *body;
    long status;
    const char *field; /* expected "field" member, NULL: none required */
} bad_case;

#define P "/v1/predict"
#define OKQ "\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300"
#define JSON "application/json"

static const bad_case cases[] = {
    {"POST", P, JSON, "", 400, "body"},
    {"POST", P, JSON, "{", 400, "body"},
    {"POST", P, JSON, "{\"substrate\":\"pa6\",}", 400, "body"},
    {"POST", P, JSON, "[1] x", 400, "body"},
    {"POST", P, JSON, "NaN", 400, "body"},
    {"POST", P, JSON, "{" OKQ "} {}", 400, "body"},
    {"POST", P, "text/plain", "{" OKQ "}", 415, "Content-Type"},
    {"POST", P, NULL, "{" OKQ "}", 415, "Content-Type"},
    {"POST", P, JSON, "[]", 422, NULL},
    {"POST", P, JSON, "42", 422, NULL},
    {"POST", P, JSON, "{" OKQ ",\"colour\":\"red\"}", 422, "colour"},
    {"POST", P, JSON, "{" OKQ ",\"diameter_um\":31}", 422, "diameter_um"},
    {"POST", P, JSON, "{\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300}", 422, "substrate"},
    {"POST", P, JSON,
     "{\"substrate\":\"abs\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300}", 422,
     "substrate"},
    {"POST", P, JSON, "{\"substrate\":7,\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300}",
     422, "substrate"},
    {"POST", P, JSON, "{\"substrate\":\"pa6\",\"diameter_um\":30,\"velocity_m_s\":300}", 422, "particle"},
    {"POST", P, JSON, "{\"substrate\":\"pa6\",\"particle\":\"Cu\",\"diameter_um\":30,\"velocity_m_s\":300}", 422,
     "particle"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Unobtainium\"},\"diameter_um\":30,\"velocity_m_s\":300}", 422,
     "particle.material"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\",\"density_g_cm3\":8},\"diameter_um\":30,"
     "\"velocity_m_s\":300}",
     422, "particle"},
    {"POST", P, JSON, "{\"substrate\":\"pa6\",\"particle\":{},\"diameter_um\":30,\"velocity_m_s\":300}", 422,
     "particle"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":-8},\"diameter_um\":30,\"velocity_m_s\":300}", 422,
     "particle.density_g_cm3"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":\"8\"},\"diameter_um\":30,\"velocity_m_s\":300}", 422,
     "particle.density_g_cm3"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8,\"rho\":1},\"diameter_um\":30,"
     "\"velocity_m_s\":300}",
     422, "particle.rho"},
    {"POST", P, JSON, "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"velocity_m_s\":300}", 422,
     "diameter_um"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":0,\"velocity_m_s\":300}", 422,
     "diameter_um"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":1e999,\"velocity_m_s\":300}", 422,
     "diameter_um"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":null,\"velocity_m_s\":300}", 422,
     "diameter_um"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":\"fast\"}", 422,
     "velocity_m_s"},
    {"POST", P, JSON,
     "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":5000}", 422,
     "velocity_m_s"},
    {"POST", P, JSON, "{" OKQ ",\"mode\":\"fastest\"}", 422, "mode"},
    {"POST", P, JSON, "{" OKQ ",\"mode\":1}", 422, "mode"},
    {"POST", P, JSON, "{" OKQ ",\"wait_s\":-1}", 422, "wait_s"},
    {"POST", P, JSON, "{" OKQ ",\"wait_s\":3600}", 422, "wait_s"},
    {"POST", P, JSON, "{" OKQ ",\"powder_mass_g_m2\":0}", 422, "powder_mass_g_m2"},
    {"POST", P, JSON, "{" OKQ ",\"Substrate\":\"pa6\"}", 422, "Substrate"},
    {"POST", "/v1/predict/batch", JSON, "{\"queries\":[]}", 422, "queries"},
    {"POST", "/v1/predict/batch", JSON, "{\"queries\":{}}", 422, "queries"},
    {"POST", "/v1/predict/batch", JSON, "{\"query\":[]}", 422, "query"},
    {"POST", "/v1/predict/batch", JSON, "[]", 422, "body"},
    {"GET", "/v1/predict", NULL, NULL, 405, NULL},
    {"PUT", "/v1/predict", JSON, "{}", 405, NULL},
    {"GET", "/v1/jobs/not-a-job-id", NULL, NULL, 404, "id"},
    {"GET", "/v1/jobs/ffffffffffffffffffffffffffffffff", NULL, NULL, 404, "id"},
    {"DELETE", "/v1/jobs/ffffffffffffffffffffffffffffffff", NULL, NULL, 404, "id"},
    {"GET", "/v1/maps/pa6", NULL, NULL, 400, "velocity_m_s"},
    {"GET", "/v1/maps/pa6?velocity_m_s=abc", NULL, NULL, 400, "velocity_m_s"},
    {"GET", "/v1/maps/pa6?velocity_m_s=1e9", NULL, NULL, 422, "velocity_m_s"},
    {"GET", "/v1/maps/pa6?velocity_m_s=300&format=png", NULL, NULL, 400, "format"},
    {"GET", "/v1/maps/pa6?velocity_m_s=300&zoom=2", NULL, NULL, 400, "zoom"},
    {"GET", "/v1/maps/pa6?velocity_m_s=300&velocity_m_s=400", NULL, NULL, 400, "velocity_m_s"},
    {"GET", "/v1/maps/peek?velocity_m_s=300", NULL, NULL, 404, "substrate"},
    {"GET", "/v1/materials/Kryptonite", NULL, NULL, 404, "id"},
    {"POST", "/v1/maps", JSON, "{\"substrate\":\"pa6\"}", 401, "Authorization"},
    {"GET", "/v1/nothing/here", NULL, NULL, 404, NULL},
};

/* Authorised but invalid map requests (token sent). */
static const bad_case auth_cases[] = {
    {"POST", "/v1/maps", JSON, "{\"substrate\":\"pa6\"}", 422, "velocities_m_s"},
    {"POST", "/v1/maps", JSON,
     "{\"substrate\":\"pa6\",\"velocities_m_s\":[300,300],\"densities_g_cm3\":[8],\"diameters_um\":[30]}", 422,
     "velocities_m_s[1]"},
    {"POST", "/v1/maps", JSON,
     "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8],\"diameters_um\":[300]}", 422,
     "diameters_um[0]"},
    {"POST", "/v1/maps", JSON,
     "{\"substrate\":\"nope\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8],\"diameters_um\":[30]}", 422,
     "substrate"},
};

static int run_case(pd_test_ctx *t, const pd_test_daemon *d, const bad_case *c, int auth, int i)
{
    pd_http_reply r;
    char ct[128];
    const char *h[3] = {NULL, NULL, NULL};
    int n = 0;
    if (c->content_type) {
        snprintf(ct, sizeof ct, "Content-Type: %s", c->content_type);
        h[n++] = ct;
    } else if (c->body) {
        h[n++] = "Content-Type:"; /* curl: remove its default */
    }
    if (auth) h[n++] = "Authorization: Bearer " PD_TEST_TOKEN;
    if (!n) h[n++] = "X-Test: 1";
    if (pd_http(d, c->method, c->path, c->body, c->body ? strlen(c->body) : 0, h, &r) != 0) {
        pd_test_fail(t, __FILE__, __LINE__, "case %d (%s %s): no response", i, c->method, c->path);
        return -1;
    }
    cJSON *j = cJSON_Parse(r.body);
    const char *why = NULL;
    if (r.status != c->status)
        why = "status";
    else if (!strstr(r.content_type, "application/problem+json"))
        why = "content type";
    else if (!j || svc_num(j, "status") != (double)c->status || !svc_str(j, "title")[0])
        why = "problem document";
    else if (c->field && strcmp(svc_str(j, "field"), c->field))
        why = "field";
    if (why)
        pd_test_fail(t, __FILE__, __LINE__, "case %d (%s %s %.60s): %s wrong: want %ld field %s, got %ld %s", i,
                     c->method, c->path, c->body ? c->body : "", why, c->status, c->field ? c->field : "-", r.status,
                     r.body);
    cJSON_Delete(j);
    pd_http_reply_free(&r);
    return why ? -1 : 0;
}

PD_TEST(api_bad_requests, table_of_bad_requests_gets_problems_naming_the_field)
{
    pd_test_daemon d;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    size_t n = sizeof cases / sizeof cases[0], na = sizeof auth_cases / sizeof auth_cases[0];
    PD_EXPECT(n + na >= 30, "at least 30 cases");
    for (size_t i = 0; i < n; i++)
        if (run_case(t, &d, &cases[i], 0, (int)i)) return;
    for (size_t i = 0; i < na; i++)
        if (run_case(t, &d, &auth_cases[i], 1, (int)(n + i))) return;

    /* 413: a body over 64 KiB */
    size_t big = 70 * 1024;
    char *body = malloc(big + 1);
    PD_EXPECT(body != NULL, "malloc");
    memset(body, ' ', big);
    body[0] = '{';
    body[big - 1] = '}';
    body[big] = '\0';
    bad_case c413 = {"POST", P, JSON, body, 413, "body"};
    int bad = run_case(t, &d, &c413, 0, (int)(n + na));
    free(body);
    if (bad) return;
    /* NUL byte inside the body */
    pd_http_reply r;
    const char *h[] = {"Content-Type: application/json", NULL};
    PD_EXPECT(pd_http(&d, "POST", P, "{\"a\":\0}", 7, h, &r) == 0, "NUL body: no response");
    PD_EXPECT_INT(r.status, 400, "NUL byte in the body");
    pd_http_reply_free(&r);
    /* a token configured but the wrong one: 401 with WWW-Authenticate */
    const char *wrong[] = {"Content-Type: application/json", "Authorization: Bearer test-token-0123456789abcdeX", NULL};
    PD_EXPECT(pd_http(&d, "POST", "/v1/maps", "{}", 2, wrong, &r) == 0, "wrong token: no response");
    PD_EXPECT_INT(r.status, 401, "wrong token");
    pd_http_reply_free(&r);
    pd_test_note(t, "%zu bad requests, each answered with its problem document", n + na + 3);

    PD_EXPECT(pd_daemon_alive(&d), "daemon alive after the bad requests");
    PD_EXPECT(pd_http(&d, "GET", "/healthz", NULL, 0, NULL, &r) == 0 && r.status == 200, "healthz afterwards");
    pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    /* no stack traces or crashes in the log for user error */
    FILE *f = fopen(d.log_path, "r");
    char line[1024];
    int sus = 0;
    while (f && fgets(line, sizeof line, f))
        if (strstr(line, "ERROR: AddressSanitizer") || strstr(line, "runtime error") || strstr(line, "#0 0x")) sus++;
    if (f) fclose(f);
    PD_EXPECT_INT(sus, 0, "sanitizer reports or stack traces in the daemon log");
    pd_daemon_cleanup(&d);
}

PD_TEST(api_bad_requests, write_endpoints_refuse_without_a_configured_token)
{
    pd_test_daemon d;
    pd_http_reply r;
    const char *args[] = {"--mesh", "coarse", "--no-precompute", "--no-finer-precompute", NULL};
    PD_EXPECT(pd_daemon_start(&d, 0, args) == 0, "daemon did not start");
    const char *h[] = {"Content-Type: application/json", "Authorization: Bearer anything-at-all-12345", NULL};
    const char *grid = "{\"substrate\":\"pa6\",\"velocities_m_s\":[300],\"densities_g_cm3\":[8],\"diameters_um\":[30]}";
    PD_EXPECT(pd_http(&d, "POST", "/v1/maps", grid, strlen(grid), h, &r) == 0, "no response");
    PD_EXPECT_INT(r.status, 403, "POST /v1/maps with no token configured");
    PD_EXPECT(strstr(r.content_type, "application/problem+json"), "403 problem");
    pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}
