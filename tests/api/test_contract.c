/* test_contract.c — the API as a client written from schema/openapi.json sees it: every limit the document
 * states is the server's limit, batches of the documented size fit, problems follow RFC 9457 and RFC 9110.
 * (Response bodies are validated against the document by tests/contract/conform.mjs over everything the
 * API tests receive.) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "deploy_util.h"
#include "harness.h"
#include "svc.h"

/* The repository's OpenAPI document (the daemon serves the same bytes, embedded at build time). */
static cJSON *load_openapi(const pd_test_daemon *d)
{
    pd_http_reply r;
    cJSON *j = NULL;
    if (svc_get(d, "/openapi.json", &r, &j) != 200) j = NULL;
    pd_http_reply_free(&r);
    return j;
}

static const cJSON *schema_of(const cJSON *doc, const char *name)
{
    const cJSON *c = cJSON_GetObjectItemCaseSensitive(doc, "components");
    return cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(c, "schemas"), name);
}

/* A valid query in mode cached (no solve is ever queued) with member `parent`.`name` set to text (a JSON
 * value); parent "" is the query itself. Each parent object starts from values valid on their own. */
static void query_with(char *buf, size_t n, const char *parent, const char *name, const char *text)
{
    char psd[160] = "", process[200] = "", spray[160] = "", top[160] = "";
    int is_psd = !strcmp(parent, "psd"), is_proc = !strcmp(parent, "process"), is_spray = !strcmp(parent, "spray");
    /* psd: the other members so that only the one under test can be wrong on its own (at d90_um's minimum
     * d50_um is then wrong, which names d50_um, not the member under test) */
    const char *others = !strcmp(name, "d10_um")   ? "\"d50_um\":30,\"d90_um\":199,"
                         : !strcmp(name, "d90_um") ? "\"d10_um\":1,\"d50_um\":1,"
                         : !strcmp(name, "d50_um") ? "\"gsd\":1.3,"
                         : !strcmp(name, "gsd")    ? "\"d50_um\":30,"
                         : !strcmp(name, "powder") ? ""
                                                   : "\"d50_um\":30,\"gsd\":1.3,";
    if (is_psd) snprintf(psd, sizeof psd, ",\"psd\":{%s\"%s\":%s}", others, name, text);
    if (is_proc) snprintf(process, sizeof process, ",\"process\":{\"%s\":%s}", name, text);
    if (is_spray) snprintf(spray, sizeof spray, ",\"spray\":{\"%s\":%s}", name, text);
    if (!parent[0]) snprintf(top, sizeof top, ",\"%s\":%s", name, text);
    const char *diam = is_psd || (!parent[0] && !strcmp(name, "diameter_um")) ? "" : ",\"diameter_um\":30";
    const char *vel = is_proc || (!parent[0] && !strcmp(name, "velocity_m_s")) ? "" : ",\"velocity_m_s\":300";
    snprintf(buf, n, "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8.96}%s%s%s%s%s%s,\"mode\":\"cached\"}",
             diam, vel, psd, process, spray, top);
    if (!parent[0] && !strcmp(name, "mode")) /* the mode itself is the member under test */
        snprintf(buf, n,
                 "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8.96},\"diameter_um\":30,"
                 "\"velocity_m_s\":300,\"mode\":%s}",
                 text);
}

/* POST the query; 1 when the answer is a 422 naming field, 0 otherwise (any other answer, or a 422 about
 * something else). */
static int refused_naming(const pd_test_daemon *d, const char *body, const char *field, char *seen, size_t n)
{
    pd_http_reply r;
    cJSON *j = NULL;
    long st = svc_post(d, "/v1/predict", body, 0, &r, &j);
    int named = st == 422 && !strcmp(svc_str(j, "field"), field);
    snprintf(seen, n, "%ld %s", st, r.body ? r.body : "");
    cJSON_Delete(j);
    pd_http_reply_free(&r);
    return named;
}

/* Every numeric bound and enum of Query and its nested objects, sent to the server: at a closed bound the
 * value is accepted (no 422 naming it), past it (or at an open bound) it is refused naming the member. */
PD_TEST(api_contract, every_schema_limit_is_the_servers)
{
    pd_test_daemon d;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    cJSON *doc = load_openapi(&d);
    PD_EXPECT(doc != NULL, "GET /openapi.json");
    static const char *const parents[][2] = {
        {"", "Query"}, {"psd", "Psd"}, {"process", "Process"}, {"spray", "Spray"}, {"particle", "Particle"}};
    char body[1024], seen[512], field[96], text[64];
    int checked = 0;
    for (size_t k = 0; k < sizeof parents / sizeof parents[0]; k++) {
        const cJSON *props = cJSON_GetObjectItemCaseSensitive(schema_of(doc, parents[k][1]), "properties");
        PD_EXPECT(props != NULL, "schema %s has properties", parents[k][1]);
        for (const cJSON *p = props->child; p; p = p->next) {
            const char *parent = parents[k][0];
            snprintf(field, sizeof field, "%s%s%s", parent, parent[0] ? "." : "", p->string);
            if (!strcmp(parent, "particle")) continue; /* below: the particle object is built differently */
            const cJSON *type = cJSON_GetObjectItemCaseSensitive(p, "type");
            int is_int = cJSON_IsString(type) && !strcmp(type->valuestring, "integer");
            const char *bounds[] = {"minimum", "maximum", "exclusiveMinimum"};
            for (int b = 0; b < 3; b++) {
                const cJSON *lim = cJSON_GetObjectItemCaseSensitive(p, bounds[b]);
                if (!cJSON_IsNumber(lim)) continue;
                double x = lim->valuedouble, step = is_int ? 1 : fmax(1e-6, 1e-6 * fabs(x));
                double past = b == 1 ? x + step : x - step;
                /* at the bound: accepted unless the bound is open */
                snprintf(text, sizeof text, "%.17g", x);
                query_with(body, sizeof body, parent, p->string, text);
                if (b == 2)
                    PD_EXPECT(refused_naming(&d, body, field, seen, sizeof seen),
                              "%s = %s (open bound) refused naming "
                              "%s; got %.300s",
                              field, text, field, seen);
                else
                    PD_EXPECT(!refused_naming(&d, body, field, seen, sizeof seen),
                              "%s = %s (the schema's %s) accepted; "
                              "got %.300s",
                              field, text, bounds[b], seen);
                snprintf(text, sizeof text, "%.17g", past);
                query_with(body, sizeof body, parent, p->string, text);
                if (b != 2)
                    PD_EXPECT(refused_naming(&d, body, field, seen, sizeof seen),
                              "%s = %s (past the schema's %s) "
                              "refused naming %s; got %.300s",
                              field, text, bounds[b], field, seen);
                checked++;
            }
            const cJSON *en = cJSON_GetObjectItemCaseSensitive(p, "enum");
            for (const cJSON *e = en ? en->child : NULL; e; e = e->next) {
                snprintf(text, sizeof text, "\"%s\"", e->valuestring);
                query_with(body, sizeof body, parent, p->string, text);
                PD_EXPECT(!refused_naming(&d, body, field, seen, sizeof seen),
                          "%s = %s (in the schema's enum) "
                          "accepted; got %.300s",
                          field, text, seen);
                checked++;
            }
            if (en) {
                query_with(body, sizeof body, parent, p->string, "\"not-in-the-enum\"");
                PD_EXPECT(refused_naming(&d, body, field, seen, sizeof seen),
                          "%s outside the enum refused naming it; got "
                          "%.300s",
                          field, seen);
            }
        }
    }
    /* particle: density bounds and the preset enum */
    const cJSON *pp = cJSON_GetObjectItemCaseSensitive(schema_of(doc, "Particle"), "properties");
    const cJSON *rho = cJSON_GetObjectItemCaseSensitive(pp, "density_g_cm3");
    double lim[2] = {svc_num(rho, "minimum"), svc_num(rho, "maximum")};
    for (int b = 0; b < 2; b++) {
        double in = lim[b], out = b ? lim[b] + 1e-6 : lim[b] - 1e-6;
        snprintf(body, sizeof body,
                 "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":%.17g},\"diameter_um\":30,"
                 "\"velocity_m_s\":300,\"mode\":\"cached\"}",
                 in);
        PD_EXPECT(!refused_naming(&d, body, "particle.density_g_cm3", seen, sizeof seen), "density %g accepted: %.300s",
                  in, seen);
        snprintf(body, sizeof body,
                 "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":%.17g},\"diameter_um\":30,"
                 "\"velocity_m_s\":300,\"mode\":\"cached\"}",
                 out);
        PD_EXPECT(refused_naming(&d, body, "particle.density_g_cm3", seen, sizeof seen), "density %g refused: %.300s",
                  out, seen);
        checked += 2;
    }
    const cJSON *mats = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(pp, "material"), "enum");
    for (const cJSON *e = mats ? mats->child : NULL; e; e = e->next) {
        snprintf(body, sizeof body,
                 "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"%s\"},\"diameter_um\":30,"
                 "\"velocity_m_s\":300,\"mode\":\"cached\"}",
                 e->valuestring);
        PD_EXPECT(!refused_naming(&d, body, "particle.material", seen, sizeof seen), "preset %s accepted: %.300s",
                  e->valuestring, seen);
        checked++;
    }
    /* the batch size */
    const cJSON *br = cJSON_GetObjectItemCaseSensitive(schema_of(doc, "BatchRequest"), "properties");
    double batch_max = svc_num(cJSON_GetObjectItemCaseSensitive(br, "queries"), "maxItems");
    PD_EXPECT(batch_max == 1000, "BatchRequest.queries.maxItems is the documented 1000, got %g", batch_max);
    pd_test_note(t, "%d schema bounds and enum values checked against the server", checked);
    cJSON_Delete(doc);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

/* {"queries":[q, q, ...]} with n copies of q. malloc'd. */
static char *batch_of(size_t n, const char *q)
{
    size_t len = strlen(q), cap = 16 + n * (len + 1);
    char *b = malloc(cap), *w = b;
    if (!b) return NULL;
    w += sprintf(w, "{\"queries\":[");
    for (size_t i = 0; i < n; i++) {
        memcpy(w, q, len);
        w += len;
        *w++ = i + 1 < n ? ',' : ']';
    }
    strcpy(w, "}");
    return b;
}

/* The documented 1000 queries fit the body limit even when each carries a powder, spray settings and a
 * dose (about 330 bytes); 1001 are refused as the schema says, 422 naming queries, not 413. */
PD_TEST(api_contract, a_batch_of_1000_fits_and_1001_is_422)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    const char *q = "{\"substrate\":\"pa6\",\"particle\":{\"density_g_cm3\":8.96},\"diameter_um\":30.5,"
                    "\"velocity_m_s\":300,\"mode\":\"cached\"}";
    char *b = batch_of(1000, q);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict/batch", b, 0, &r, &j), 200, "1000 minimal queries");
    PD_EXPECT_INT(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "results")), 1000, "1000 results");
    cJSON_Delete(j), pd_http_reply_free(&r), free(b);
    b = batch_of(1001, q);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict/batch", b, 0, &r, &j), 422, "1001 queries");
    PD_EXPECT(!strcmp(svc_str(j, "field"), "queries"), "422 names queries: %.300s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r), free(b);
    const char *big = "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"psd\":{\"d10_um\":22,\"d50_um\":32,"
                      "\"d90_um\":41,\"nodes\":5},\"process\":{\"gas\":\"nitrogen\",\"pressure_mpa\":0.7,"
                      "\"temperature_c\":25,\"nozzle\":\"generic-low-pressure\",\"standoff_mm\":30},\"spray\":{"
                      "\"feed_g_min\":1,\"traverse_mm_s\":0.1,\"spot_width_mm\":5,\"passes\":1},\"mode\":\"cached\","
                      "\"wait_s\":10}";
    b = batch_of(1000, big);
    long st = svc_post(&d, "/v1/predict/batch", b, 0, &r, &j);
    PD_EXPECT(st == 200, "1000 queries of %zu bytes (%zu in all): expected 200, got %ld %.200s", strlen(big), strlen(b),
              st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r), free(b);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

/* The dose an answer reports by default (the paper's spray: 1 g/min over 0.1 mm/s x 5 mm, so
 * (1/60 g/s) / (0.5 mm2/s) = 33 333 g/m2) is accepted when a client sends it back. */
PD_TEST(api_contract, the_default_dose_is_accepted_back)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    double dose = (1.0 / 60.0) / (0.1 * 5.0) * 1e6; /* g/s per mm2/s -> g/m2 */
    char body[256];
    snprintf(body, sizeof body,
             "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,"
             "\"velocity_m_s\":300,\"mode\":\"cached\",\"powder_mass_g_m2\":%.17g}",
             dose);
    long st = svc_post(&d, "/v1/predict", body, 0, &r, &j);
    PD_EXPECT(st != 422, "powder_mass_g_m2 %.1f (the default) accepted: got %ld %.300s", dose, st, r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

/* RFC 9110 sec. 15.5.6: a 405 lists the allowed methods in Allow; RFC 9457 sec. 4.2.1: an about:blank
 * problem's title is the status phrase, in batch items too. */
PD_TEST(api_contract, problems_follow_rfc_9110_and_9457)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    PD_EXPECT_INT(pd_http(&d, "PUT", "/v1/predict", "{}", 2, NULL, &r), 0, "PUT /v1/predict");
    PD_EXPECT_INT(r.status, 405, "PUT /v1/predict");
    PD_EXPECT(!strcmp(r.allow, "POST"), "Allow: POST, got '%s'", r.allow);
    pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_http(&d, "POST", "/v1/jobs/0123456789abcdef0123456789abcdef", "{}", 2, NULL, &r), 0, "POST job");
    PD_EXPECT_INT(r.status, 405, "POST /v1/jobs/{id}");
    PD_EXPECT(!strcmp(r.allow, "GET, HEAD, DELETE"), "Allow: GET, HEAD, DELETE, got '%s'", r.allow);
    pd_http_reply_free(&r);

    PD_EXPECT_INT(svc_post(&d, "/v1/predict",
                           "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},"
                           "\"diameter_um\":31,\"velocity_m_s\":301,\"mode\":\"cached\"}",
                           0, &r, &j),
                  404, "cached miss");
    PD_EXPECT(!strcmp(svc_str(j, "title"), "Not Found") && !strcmp(svc_str(j, "type"), "about:blank"),
              "about:blank with the phrase as title: %.300s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(
        svc_post(&d, "/v1/predict/batch",
                 "{\"queries\":[{\"substrate\":\"pa6\",\"particle\":{\"material\":"
                 "\"Cu\"},\"diameter_um\":31,\"velocity_m_s\":301,\"mode\":\"cached\"},{\"substrate\":\"pa6\"}]}",
                 0, &r, &j),
        200, "batch");
    const cJSON *res = cJSON_GetObjectItemCaseSensitive(j, "results");
    const char *want[] = {"Not Found", "Unprocessable Content"};
    for (int i = 0; i < 2; i++) {
        const cJSON *p = cJSON_GetObjectItemCaseSensitive(cJSON_GetArrayItem(res, i), "problem");
        PD_EXPECT(!strcmp(svc_str(p, "title"), want[i]), "item %d problem title %s: %.400s", i, want[i], r.body);
    }
    PD_EXPECT(!strcmp(svc_str(cJSON_GetObjectItemCaseSensitive(cJSON_GetArrayItem(res, 1), "problem"), "field"),
                      "queries[1].particle"),
              "the item's field stays precise: %.400s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

static int has_provisional_warning(const cJSON *doc)
{
    const cJSON *w = cJSON_GetObjectItemCaseSensitive(doc, "warnings");
    for (const cJSON *s = w ? w->child : NULL; s; s = s->next)
        if (cJSON_IsString(s) && strncmp(s->valuestring, "PROVISIONAL material data", 25) == 0) return 1;
    return 0;
}

/* The shipped PA6 set is provisional (its version says so): every answer computed with it says so, a single
 * size, a powder, a batch item, a map. */
PD_TEST(api_contract, answers_from_a_provisional_set_say_so)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    PD_EXPECT_INT(svc_get(&d, "/v1/materials/pa6", &r, &j), 200, "GET /v1/materials/pa6");
    PD_EXPECT(strstr(svc_str(j, "version"), "provisional") != NULL, "the shipped pa6 set is provisional: %.200s",
              r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    const char *one = "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,"
                      "\"velocity_m_s\":300,\"mode\":\"exact\",\"wait_s\":60}";
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", one, 0, &r, &j), 200, "a solve");
    PD_EXPECT(has_provisional_warning(j), "a single-size answer warns: %.600s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    const char *powder = "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"psd\":{\"d50_um\":30,"
                         "\"gsd\":1.01,\"nodes\":1},\"velocity_m_s\":300,\"mode\":\"cached\"}";
    PD_EXPECT_INT(svc_post(&d, "/v1/predict", powder, 0, &r, &j), 200, "a powder from the cache");
    PD_EXPECT(has_provisional_warning(j), "a powder answer warns: %.600s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    char batch[512];
    snprintf(batch, sizeof batch, "{\"queries\":[%s]}", one);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict/batch", batch, 0, &r, &j), 200, "a batch");
    PD_EXPECT(has_provisional_warning(cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(j, "results"), 0)),
              "a batch item warns: %.600s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_get(&d, "/v1/maps/pa6?velocity_m_s=300", &r, &j), 200, "a map");
    PD_EXPECT(has_provisional_warning(j), "a map warns: %.600s", r.body);
    cJSON_Delete(j), pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

/* /metrics: each status code the server sends is its own label value (401, 403, 405, 409, 415 were "other"),
 * the latency histogram has a route label, process_* and build info are there, jobs are gauged, and
 * Prometheus's own checker (promtool check metrics) finds nothing to complain about. */
PD_TEST(api_contract, metrics_label_every_status_and_pass_promtool)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    PD_EXPECT(svc_start(&d, 0, NULL) == 0, "daemon did not start");
    /* 401 (no token), 415 (form body), 405 (PUT), 409 (cancel a finished job), 404 */
    PD_EXPECT_INT(svc_post(&d, "/v1/maps", "{}", 0, &r, &j), 401, "POST /v1/maps without a token");
    cJSON_Delete(j), pd_http_reply_free(&r);
    const char *const form[] = {"Content-Type: application/x-www-form-urlencoded", NULL};
    PD_EXPECT_INT(pd_http(&d, "POST", "/v1/predict", "a=b", 3, form, &r), 0, "form POST");
    PD_EXPECT_INT(r.status, 415, "form body");
    pd_http_reply_free(&r);
    PD_EXPECT_INT(pd_http(&d, "PUT", "/v1/predict", "{}", 2, NULL, &r), 0, "PUT");
    pd_http_reply_free(&r);
    PD_EXPECT_INT(svc_post(&d, "/v1/predict",
                           "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},"
                           "\"diameter_um\":30,\"velocity_m_s\":300,\"wait_s\":0}",
                           0, &r, &j),
                  202, "a queued solve");
    char loc[256];
    snprintf(loc, sizeof loc, "%s", r.location);
    cJSON_Delete(j), pd_http_reply_free(&r);
    cJSON *job = svc_poll_job(&d, loc, 60 * svc_slow());
    PD_EXPECT(job && !strcmp(svc_str(job, "state"), "done"), "the job finishes");
    cJSON_Delete(job);
    PD_EXPECT_INT(svc_delete(&d, loc, 0, &r, &j), 409, "cancel a finished job");
    cJSON_Delete(j), pd_http_reply_free(&r);

    PD_EXPECT_INT(svc_get(&d, "/metrics", &r, NULL), 200, "GET /metrics");
    const char *want[] = {"polydep_http_requests_total{route=\"/v1/maps\",code=\"401\"} 1\n",
                          "polydep_http_requests_total{route=\"/v1/predict\",code=\"415\"} 1\n",
                          "polydep_http_requests_total{route=\"/v1/predict\",code=\"405\"} 1\n",
                          "polydep_http_requests_total{route=\"/v1/jobs/{id}\",code=\"409\"} 1\n",
                          "polydep_http_request_duration_seconds_count{route=\"/v1/predict\"} 3\n",
                          "polydep_http_request_duration_seconds_bucket{route=\"/v1/maps\",le=\"+Inf\"} 1\n",
                          "\nprocess_resident_memory_bytes ",
                          "\nprocess_cpu_seconds_total ",
                          "\nprocess_open_fds ",
                          "\nprocess_max_fds ",
                          "\nprocess_start_time_seconds ",
                          "\npolydep_build_info{version=\"",
                          "\npolydep_jobs{kind=\"point\",state=\"queued\"} 0\n",
                          "\npolydep_jobs{kind=\"map\",state=\"running\"} 0\n"};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
        PD_EXPECT(strstr(r.body, want[i]) != NULL, "/metrics has %s", want[i]);
    PD_EXPECT(strstr(r.body, "code=\"other\"") == NULL, "no status is lumped into \"other\"");
    char path[600], cmd[1400];
    snprintf(path, sizeof path, "%s/metrics.txt", d.dir);
    FILE *f = fopen(path, "w");
    PD_EXPECT(f != NULL, "write %s", path);
    fwrite(r.body, 1, r.len, f);
    fclose(f);
    pd_http_reply_free(&r);
    PD_EXPECT(system("command -v promtool >/dev/null 2>&1") == 0,
              "promtool not found: 'make deps' installs Debian's prometheus package");
    snprintf(cmd, sizeof cmd, "promtool check metrics < '%s' > '%s.out' 2>&1", path, path);
    int rc = system(cmd);
    char out_path[700];
    snprintf(out_path, sizeof out_path, "%s.out", path);
    char *out = pd_read_file(out_path);
    PD_EXPECT(rc == 0 && (!out || !out[0]), "promtool check metrics: exit %d, %.600s", rc, out ? out : "");
    free(out);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}

/* A planner's batch: every miss goes into ONE job (the answer's "job" and Location name it, each queued item
 * is a 202 naming it), whose result lists the items by their index once done; items that do not fit the
 * interactive queue are refused with 503 and retry_after_s. */
PD_TEST(api_contract, a_batch_s_misses_are_one_job_and_refused_items_say_when_to_retry)
{
    pd_test_daemon d;
    pd_http_reply r;
    cJSON *j = NULL;
    const char *const extra[] = {"--queue-limit", "3", NULL};
    PD_EXPECT(svc_start(&d, 0, extra) == 0, "daemon did not start");
    char body[2048] = "{\"queries\":[";
    for (int i = 0; i < 5; i++) { /* five distinct misses: three fit the queue of 3 */
        size_t n = strlen(body);
        snprintf(body + n, sizeof body - n,
                 "%s{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":%d,\"velocity_m_s\":310}",
                 i ? "," : "", 20 + i);
    }
    strcat(body, ",{\"substrate\":\"pa6\"}]}");
    PD_EXPECT_INT(svc_post(&d, "/v1/predict/batch", body, 0, &r, &j), 200, "batch");
    const cJSON *res = cJSON_GetObjectItemCaseSensitive(j, "results");
    const cJSON *job = cJSON_GetObjectItemCaseSensitive(j, "job");
    char id[40], loc[128];
    snprintf(id, sizeof id, "%s", svc_str(job, "job_id"));
    snprintf(loc, sizeof loc, "%s", svc_str(job, "location"));
    PD_EXPECT(strlen(id) == 32 && !strcmp(r.location, loc), "one job named in the body and Location: %.400s", r.body);
    int queued = 0, refused = 0;
    for (int i = 0; i < 5; i++) {
        const cJSON *it = cJSON_GetArrayItem(res, i);
        if (svc_num(it, "status") == 202) {
            PD_EXPECT(!strcmp(svc_str(it, "job_id"), id), "item %d names the batch's job: %.300s", i, r.body);
            queued++;
        } else {
            PD_EXPECT(svc_num(it, "status") == 503 && svc_num(it, "retry_after_s") >= 1,
                      "item %d refused with "
                      "retry_after_s: %.600s",
                      i, r.body);
            refused++;
        }
    }
    PD_EXPECT(queued == 3 && refused == 2, "3 queued (the queue's room), 2 refused: %d, %d", queued, refused);
    PD_EXPECT(svc_num(cJSON_GetArrayItem(res, 5), "status") == 422, "the bad item is a 422");
    cJSON_Delete(j), pd_http_reply_free(&r);
    j = svc_poll_job(&d, loc, 120 * svc_slow());
    PD_EXPECT(j && !strcmp(svc_str(j, "state"), "done") && !strcmp(svc_str(j, "kind"), "batch") &&
                  svc_num(j, "total") == 3,
              "the batch job is done with 3 points: %s", j ? cJSON_PrintUnformatted(j) : "none");
    const cJSON *items = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "result"), "results");
    PD_EXPECT_INT(cJSON_GetArraySize(items), 3, "the result lists the 3 queued items");
    for (int i = 0; i < 3; i++) {
        const cJSON *it = cJSON_GetArrayItem(items, i);
        PD_EXPECT(svc_num(it, "index") == i && svc_num(it, "status") == 200 && svc_num(it, "eta") > 0,
                  "item %d answered: %s", i, cJSON_PrintUnformatted(it));
        const cJSON *in = cJSON_GetObjectItemCaseSensitive(it, "inputs");
        PD_EXPECT(svc_num(in, "diameter_um") == 20 + i, "item %d is the query at %d um", i, 20 + i);
    }
    cJSON_Delete(j);
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "clean stop");
    pd_daemon_cleanup(&d);
}
