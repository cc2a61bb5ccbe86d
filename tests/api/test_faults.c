/* test_faults.c — hostile-but-valid use and faults from outside the process (issue 15): request framing a
 * proxy could read differently (D7), log injection (D8), too many query arguments (D9), problem documents
 * that echo bytes that are not UTF-8 (D15), input that cJSON takes but RFC 8259 does not (D16), the 413 for
 * a declared oversized body (D19) and spray settings whose dose is absurd (D14). Raw sockets, so exactly
 * what the client would see is checked, including whether the connection was closed. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "harness.h"
#include "logfmt.h"
#include "rawsock.h"
#include "svc.h"

static int start(pd_test_ctx *t, pd_test_daemon *d)
{
    memset(d, 0, sizeof *d);
    if (svc_start(d, 0, NULL) == 0) return 0;
    pd_test_fail(t, __FILE__, __LINE__, "polydepd did not start (log in %s)", d->log_path);
    return -1;
}

static int count(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = hay; (p = strstr(p, needle)); p += strlen(needle))
        n++;
    return n;
}

static void framing(pd_test_ctx *t, pd_test_daemon *d)
{
    static const struct {
        const char *what, *req;
        int status;
    } cases[] = {
        {"two Content-Length headers",
         "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 2\r\n"
         "Content-Length: 40\r\n\r\n{}GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n",
         400},
        {"Content-Length and Transfer-Encoding",
         "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 5\r\n"
         "Transfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n",
         400},
        {"'Transfer-Encoding : chunked' (space before the colon)",
         "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nTransfer-Encoding : chunked\r\n"
         "\r\n2\r\n{}\r\n0\r\n\r\n",
         400},
        {"Transfer-Encoding: gzip, chunked",
         "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nTransfer-Encoding: gzip, "
         "chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n",
         501},
    };
    if (start(t, d)) return;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char buf[4096];
        int closed = 0;
        double secs = 0;
        int st = raw_exchange(d->port, cases[i].req, strlen(cases[i].req), 3, buf, sizeof buf, &closed, &secs);
        PD_EXPECT(st == cases[i].status, "%s: expected %d, got %d: %.200s", cases[i].what, cases[i].status, st, buf);
        PD_EXPECT(closed && secs < 1.5, "%s: the connection stayed open %.2f s after the answer", cases[i].what, secs);
        PD_EXPECT(count(buf, "HTTP/1.1 ") == 1,
                  "%s: %d answers on one connection (the rest of the body was read as "
                  "another request)",
                  cases[i].what, count(buf, "HTTP/1.1 "));
        PD_EXPECT(strstr(buf, "application/problem+json"), "%s: no problem document", cases[i].what);
    }
}

PD_TEST(api_faults, smuggling_framing_refused_400_501_and_closed)
{
    pd_test_daemon d;
    framing(t, &d);
    svc_finish(t, &d);
}

static void injection(pd_test_ctx *t, pd_test_daemon *d)
{
    static const char req[] =
        "GET /nope%0alevel=error%20msg=FORGED%22%0d HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
    char buf[4096];
    if (start(t, d)) return;
    PD_EXPECT_INT(raw_exchange(d->port, req, sizeof req - 1, 3, buf, sizeof buf, NULL, NULL), 404, "GET /nope...");
    svc_sleep_ms(200); /* the log line is written when MHD reports the request completed */
    FILE *f = fopen(d->log_path, "r");
    PD_EXPECT(f != NULL, "cannot read %s", d->log_path);
    char line[2048];
    int forged = 0, escaped = 0;
    while (fgets(line, sizeof line, f)) {
        forged += strncmp(line, "level=error msg=FORGED", 22) == 0;
        escaped += strstr(line, "path=\"/nope\\nlevel=error msg=FORGED\\\"\\r\"") != NULL;
    }
    fclose(f);
    PD_EXPECT_INT(forged, 0, "log lines forged through the request path");
    PD_EXPECT_INT(escaped, 1, "request lines with the path escaped (\\n, \\\", \\r) inside one quoted value");
}

PD_TEST(api_faults, request_path_cannot_forge_log_lines)
{
    pd_test_daemon d;
    injection(t, &d);
    svc_finish(t, &d);
}

static void many_args(pd_test_ctx *t, pd_test_daemon *d)
{
    size_t cap = 64 * 1024;
    char *req = malloc(cap), buf[2048];
    PD_EXPECT(req != NULL, "out of memory");
    if (start(t, d)) {
        free(req);
        return;
    }
    size_t n = (size_t)snprintf(req, cap, "GET /v1/materials?");
    for (int i = 0; i < 963; i++)
        n += (size_t)snprintf(req + n, cap - n, "%sa%d=1", i ? "&" : "", i);
    n += (size_t)snprintf(req + n, cap - n, " HTTP/1.1\r\nHost: x\r\n\r\n");
    int closed = 0;
    double secs = 0;
    int st = raw_exchange(d->port, req, n, 5, buf, sizeof buf, &closed, &secs);
    free(req);
    PD_EXPECT(st == 414 || st == 431, "963 query arguments: expected 414 or 431, got %d after %.2f s", st, secs);
    PD_EXPECT(closed && secs < 1.5, "963 query arguments: answered and closed after %.2f s (closed %d)", secs, closed);
    /* the ordinary number still works */
    static const char ok[] = "GET /healthz?a=1&b=2 HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
    PD_EXPECT_INT(raw_exchange(d->port, ok, sizeof ok - 1, 3, buf, sizeof buf, NULL, NULL), 200, "two arguments");
}

PD_TEST(api_faults, hundreds_of_query_arguments_get_414_at_once)
{
    pd_test_daemon d;
    many_args(t, &d);
    svc_finish(t, &d);
}

/* The body of a raw reply (after the blank line). */
static const char *reply_body(const char *buf)
{
    const char *b = strstr(buf, "\r\n\r\n");
    return b ? b + 4 : "";
}

static void utf8_problems(pd_test_ctx *t, pd_test_daemon *d)
{
    char buf[4096], req[512];
    if (start(t, d)) return;
    static const char path_req[] = "GET /v1/nope%c3%28%ff HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
    PD_EXPECT_INT(raw_exchange(d->port, path_req, sizeof path_req - 1, 3, buf, sizeof buf, NULL, NULL), 404,
                  "GET of a path that is not UTF-8");
    const char *body = reply_body(buf);
    size_t bad = 0;
    PD_EXPECT(pd_utf8_valid(body, strlen(body), &bad), "404 problem document is not UTF-8 at byte %zu: %s", bad, body);
    PD_EXPECT(strstr(body, "\"instance\":\"/v1/nope\xef\xbf\xbd(\xef\xbf\xbd\""), "bad bytes not U+FFFD: %s", body);
    static const char member[] = "{\"\xc3\x28\xff\":1}";
    int n = snprintf(req, sizeof req,
                     "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: %zu\r\n"
                     "Connection: close\r\n\r\n%s",
                     sizeof member - 1, member);
    int st = raw_exchange(d->port, req, (size_t)n, 3, buf, sizeof buf, NULL, NULL);
    PD_EXPECT(st == 400 || st == 422, "a member name that is not UTF-8: got %d", st);
    body = reply_body(buf);
    PD_EXPECT(pd_utf8_valid(body, strlen(body), &bad), "%d problem document is not UTF-8 at byte %zu: %s", st, bad,
              body);
}

PD_TEST(api_faults, problem_documents_stay_utf8_when_input_is_not)
{
    pd_test_daemon d;
    utf8_problems(t, &d);
    svc_finish(t, &d);
}

static void strict(pd_test_ctx *t, pd_test_daemon *d)
{
    static const char *const bodies[] = {
        "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":030,\"velocity_m_s\":300}",
        "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30.,\"velocity_m_s\":300}",
        "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":-01,\"velocity_m_s\":300}",
        "{\"substrate\":\"pa6\\u0000evil\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300}",
        "{\"substrate\\u0000x\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300}",
    };
    pd_http_reply r;
    if (start(t, d)) return;
    for (size_t i = 0; i < sizeof bodies / sizeof bodies[0]; i++) {
        long st = svc_post(d, "/v1/predict", bodies[i], 0, &r, NULL);
        PD_EXPECT(st == 400, "%s: expected 400, got %ld: %s", bodies[i], st, r.body ? r.body : "");
        pd_http_reply_free(&r);
    }
    /* the same numbers written as JSON numbers are fine (mode cached: no solve needed to tell) */
    long st = svc_post(d, "/v1/predict",
                       "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30.0,"
                       "\"velocity_m_s\":3e2,\"mode\":\"cached\"}",
                       0, &r, NULL);
    PD_EXPECT(st != 400 && st != 422, "a valid body refused with %ld: %s", st, r.body ? r.body : "");
    pd_http_reply_free(&r);
    char buf[2048];
    static const char nul[] = "GET /v1/materials/pa6%00evil HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
    PD_EXPECT_INT(raw_exchange(d->port, nul, sizeof nul - 1, 3, buf, sizeof buf, NULL, NULL), 400,
                  "a NUL (%00) in the path");
    static const char argnul[] = "GET /v1/maps/pa6?format=json%00x HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
    PD_EXPECT_INT(raw_exchange(d->port, argnul, sizeof argnul - 1, 3, buf, sizeof buf, NULL, NULL), 400,
                  "a NUL (%00) in a query argument");
}

PD_TEST(api_faults, leading_zeros_bare_points_and_nul_escapes_are_refused)
{
    pd_test_daemon d;
    strict(t, &d);
    svc_finish(t, &d);
}

static void big_body(pd_test_ctx *t, pd_test_daemon *d)
{
    size_t big = 2u << 20, piece = 64u << 10;
    char *body = malloc(big), head[256], buf[4096];
    PD_EXPECT(body != NULL, "out of memory");
    memset(body, 'x', big);
    if (start(t, d)) {
        free(body);
        return;
    }
    /* a client that sends its whole body before reading (no Expect: 100-continue), three times */
    for (int k = 0; k < 3; k++) {
        int fd = raw_connect_from("127.0.0.1", d->port);
        PD_EXPECT(fd >= 0, "connect");
        int n = snprintf(head, sizeof head,
                         "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                         "Content-Length: %zu\r\n\r\n",
                         big);
        int failed = raw_send_all(fd, head, (size_t)n);
        size_t sent = 0;
        while (!failed && sent < big) {
            failed = raw_send_all(fd, body + sent, piece);
            if (!failed) sent += piece;
            svc_sleep_ms(1);
        }
        int closed = raw_read_to_close(fd, 5, buf, sizeof buf);
        close(fd);
        int st = -1;
        sscanf(buf, "HTTP/1.%*d %d", &st);
        if (failed) free(body);
        PD_EXPECT(!failed,
                  "try %d: the connection broke after %zu KiB of the 2 MiB body (the client never reads "
                  "its answer)",
                  k, sent >> 10);
        PD_EXPECT(st == 413 && closed, "try %d: expected 413 then close, got %d (closed %d)", k, st, closed);
    }
    free(body);
    /* a client that waits for 100 Continue gets the 413 at once and sends nothing */
    static const char expect[] = "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                                 "Content-Length: 2097152\r\nExpect: 100-continue\r\n\r\n";
    int closed = 0;
    double secs = 0;
    PD_EXPECT_INT(raw_exchange(d->port, expect, sizeof expect - 1, 3, buf, sizeof buf, &closed, &secs), 413,
                  "Expect: 100-continue with 2 MiB declared");
    PD_EXPECT(closed && secs < 1.5, "the 413 to an Expect client took %.2f s (closed %d)", secs, closed);
}

PD_TEST(api_faults, declared_oversized_body_gets_a_413_the_client_can_read)
{
    pd_test_daemon d;
    big_body(t, &d);
    svc_finish(t, &d);
}

static void spray_bounds(pd_test_ctx *t, pd_test_daemon *d)
{
    static const struct {
        const char *spray, *field;
    } cases[] = {
        {"{\"passes\":10000,\"feed_g_min\":1000,\"traverse_mm_s\":1e-300,\"spot_width_mm\":1e-300}",
         "spray.traverse_mm_s"},
        {"{\"traverse_mm_s\":1,\"spot_width_mm\":1e-300}", "spray.spot_width_mm"},
        {"{\"passes\":10000,\"feed_g_min\":1000,\"traverse_mm_s\":1,\"spot_width_mm\":1}", "spray"},
    };
    char body[512];
    pd_http_reply r;
    cJSON *j = NULL;
    if (start(t, d)) return;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        snprintf(body, sizeof body,
                 "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":300,"
                 "\"mode\":\"cached\",\"spray\":%s}",
                 cases[i].spray);
        long st = svc_post(d, "/v1/predict", body, 0, &r, &j);
        const char *field = svc_str(j, "field");
        int ok = st == 422 && strcmp(field, cases[i].field) == 0;
        cJSON_Delete(j);
        if (!ok) pd_test_note(t, "%s", r.body ? r.body : "");
        pd_http_reply_free(&r);
        PD_EXPECT(ok, "spray %s: expected 422 on %s, got %ld on '%s'", cases[i].spray, cases[i].field, st, field);
    }
}

PD_TEST(api_faults, spray_settings_with_an_absurd_dose_are_refused)
{
    pd_test_daemon d;
    spray_bounds(t, &d);
    svc_finish(t, &d);
}

/* A cached predict (no process) from src over a raw socket: status, *secs the time. */
static int cached_predict_from(const char *src, int port, double *secs)
{
    static const char body[] = "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":20,"
                               "\"velocity_m_s\":300,\"mode\":\"cached\"}";
    char req[512], buf[4096];
    int n = snprintf(req, sizeof req,
                     "POST /v1/predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: %zu\r\n"
                     "Connection: close\r\n\r\n%s",
                     sizeof body - 1, body);
    double t0 = raw_now_s();
    int fd = raw_connect_from(src, port), st = -1;
    if (fd < 0) return -1;
    if (raw_send_all(fd, req, (size_t)n) == 0) raw_read_to_close(fd, 5, buf, sizeof buf);
    close(fd);
    if (sscanf(buf, "HTTP/1.%*d %d", &st) != 1) st = -1;
    *secs = raw_now_s() - t0;
    return st;
}

static void budget(pd_test_ctx *t, pd_test_daemon *d)
{
    const char *extra[] = {"--client-budget", "5", NULL}; /* 5 nozzle solves a second, bursts of 20 */
    char body[400];
    pd_http_reply r;
    cJSON *j = NULL;
    memset(d, 0, sizeof *d);
    PD_EXPECT(svc_start(d, 0, extra) == 0, "polydepd did not start (log in %s)", d->log_path);
    /* 1. settings closer than the documented resolution share one nozzle solve: 30 queries 1e-7 MPa apart
     * cost what one does and are never refused; the answer echoes the setting used (3 MPa) */
    double misses0 = svc_metric(d, "polydep_memo_misses_total{memo=\"nozzle\"}");
    for (int i = 0; i < 30; i++) {
        snprintf(body, sizeof body,
                 "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":20,\"mode\":\"cached\","
                 "\"process\":{\"gas\":\"nitrogen\",\"pressure_mpa\":%.7f}}",
                 3.0 + 1e-7 * i);
        long st = svc_post(d, "/v1/predict", body, 0, &r, &j);
        int ok = st != 429 && st != 422 && st != 400 && st != 500;
        if (i == 0 && ok) {
            const cJSON *used = cJSON_GetObjectItemCaseSensitive(j, "process");
            if (st == 200) PD_EXPECT(svc_num(used, "pressure_mpa") == 3.0, "setting used: %.300s", r.body);
        }
        cJSON_Delete(j);
        if (!ok) pd_test_note(t, "%s", r.body ? r.body : "");
        pd_http_reply_free(&r);
        PD_EXPECT(ok, "query %d (pressure 3 MPa + %d e-7): %ld", i, i, st);
    }
    double misses1 = svc_metric(d, "polydep_memo_misses_total{memo=\"nozzle\"}");
    PD_EXPECT(misses1 - misses0 <= 2, "nozzle memo misses for 30 settings within 1 kPa: %.0f", misses1 - misses0);
    /* 2. settings that really differ spend the budget: 429 + Retry-After once the burst is gone ... */
    int refused = 0, served = 0;
    for (int i = 1; i <= 60 && !refused; i++) {
        snprintf(body, sizeof body,
                 "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":20,\"mode\":\"cached\","
                 "\"process\":{\"gas\":\"nitrogen\",\"pressure_mpa\":%.3f}}",
                 3.0 + 0.01 * i);
        long st = svc_post(d, "/v1/predict", body, 0, &r, NULL);
        if (st == 429) {
            refused = 1;
            PD_EXPECT(atoi(r.retry_after) >= 1, "429 without Retry-After: '%s'", r.retry_after);
            PD_EXPECT(strstr(r.body, "budget"), "429 body: %s", r.body);
        } else {
            served++;
        }
        pd_http_reply_free(&r);
    }
    PD_EXPECT(refused, "60 distinct settings at a budget of 5/s (burst 20) were all served");
    PD_EXPECT(served >= 8, "only %d distinct settings served before the 429 (burst 20)", served);
    /* ... while cached answers stay fast, for this address and another */
    double secs = 0;
    PD_EXPECT_INT(cached_predict_from("127.0.0.1", d->port, &secs), 404,
                  "cached predict (not cached: 404) from the client over budget");
    PD_EXPECT(secs < 1.0 * svc_slow(), "cached predict took %.3f s", secs);
    PD_EXPECT_INT(cached_predict_from("127.0.0.2", d->port, &secs), 404, "cached predict from another address");
    PD_EXPECT(secs < 1.0 * svc_slow(), "cached predict from another address took %.3f s", secs);
    /* 3. a batch is charged per item: 500 items (50 units) at 5/s, burst 20, is refused at once */
    size_t cap = 200 * 500 + 64;
    char *batch = malloc(cap);
    PD_EXPECT(batch != NULL, "out of memory");
    size_t n = (size_t)snprintf(batch, cap, "{\"queries\":[");
    for (int i = 0; i < 500; i++)
        n += (size_t)snprintf(batch + n, cap - n,
                              "%s{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},"
                              "\"diameter_um\":20,\"velocity_m_s\":300,\"mode\":\"cached\"}",
                              i ? "," : "");
    snprintf(batch + n, cap - n, "]}");
    long st = svc_post(d, "/v1/predict/batch", batch, 0, &r, NULL);
    free(batch);
    pd_http_reply_free(&r);
    PD_EXPECT_INT(st, 429, "a 500-item batch over the budget");
}

PD_TEST(api_faults, spray_settings_are_quantised_and_new_ones_spend_a_client_budget)
{
    pd_test_daemon d;
    budget(t, &d);
    svc_finish(t, &d);
}
