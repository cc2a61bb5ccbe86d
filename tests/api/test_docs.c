/* test_docs.c — the self-description endpoints: OpenAPI 3.1 document, materials with particle presets,
 * Prometheus text format. */
#include <string.h>
#include "harness.h"
#include "svc.h"

PD_TEST(api_docs, openapi_materials_and_metrics)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");

    PD_EXPECT_INT(svc_get(&d, "/openapi.json", &r, &j), 200, "GET /openapi.json");
    PD_EXPECT(!strcmp(svc_str(j, "openapi"), "3.1.0"), "openapi version: %.100s", r.body);
    const cJSON *paths = cJSON_GetObjectItemCaseSensitive(j, "paths");
    const char *want[] = {"/v1/predict", "/v1/predict/batch", "/v1/jobs/{id}", "/v1/maps/{substrate}",
                          "/v1/maps",    "/v1/materials",     "/metrics"};
    for (int i = 0; i < 7; i++)
        PD_EXPECT(cJSON_GetObjectItemCaseSensitive(paths, want[i]) != NULL, "OpenAPI documents %s", want[i]);
    cJSON_Delete(j), pd_http_reply_free(&r);

    PD_EXPECT_INT(svc_get(&d, "/v1/materials", &r, &j), 200, "GET /v1/materials");
    const cJSON *parts = cJSON_GetObjectItemCaseSensitive(j, "particles");
    PD_EXPECT_INT(cJSON_GetArraySize(parts), 10, "particle presets");
    const char *ids[] = {"Cu", "Sn", "Al", "Zn", "Ni", "Ti", "Ag", "Fe", "W", "Mg"};
    for (int i = 0; i < 10; i++) {
        int found = 0;
        for (const cJSON *p = parts->child; p; p = p->next)
            if (!strcmp(svc_str(p, "id"), ids[i]) && svc_num(p, "density_g_cm3") > 1 && svc_str(p, "source")[0])
                found = 1;
        PD_EXPECT(found, "preset %s with a density and a source", ids[i]);
    }
    const cJSON *subs = cJSON_GetObjectItemCaseSensitive(j, "substrates");
    PD_EXPECT(cJSON_GetArraySize(subs) >= 1 && !strcmp(svc_str(subs->child, "id"), "pa6") &&
                  svc_num(subs->child, "eta_threshold") == 0.8,
              "PA6 substrate: %.300s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    /* the paper's values: Cu 8.96, Sn 7.31 g/cm3 (Table 1) */
    PD_EXPECT_INT(svc_get(&d, "/v1/materials/Cu", &r, &j), 200, "GET /v1/materials/Cu");
    PD_EXPECT_NEAR(svc_num(j, "density_g_cm3"), 8.96, 0, "Cu density");
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/materials/Sn", &r, &j), 200, "GET /v1/materials/Sn");
    PD_EXPECT_NEAR(svc_num(j, "density_g_cm3"), 7.31, 0, "Sn density");
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/materials/pa6", &r, &j), 200, "GET /v1/materials/pa6");
    PD_EXPECT(cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(j, "parameter_set")), "pa6 parameter set: %.200s",
              r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);

    PD_EXPECT_INT(svc_get(&d, "/metrics", &r, NULL), 200, "GET /metrics");
    PD_EXPECT(strstr(r.content_type, "text/plain") && strstr(r.content_type, "version=0.0.4"), "type %s",
              r.content_type);
    PD_EXPECT(strstr(r.body, "# TYPE polydep_http_request_duration_seconds histogram\n") &&
                  strstr(r.body, "polydep_http_request_duration_seconds_bucket{le=\"+Inf\"} ") &&
                  strstr(r.body, "polydep_http_requests_total{route=\"/v1/materials/{id}\",code=\"200\"} 3\n") &&
                  strstr(r.body, "polydep_queue_depth{priority=\"background\"} 0\n"),
              "metrics text: %.600s", r.body);
    pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}
