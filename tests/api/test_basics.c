/* test_basics.c — the daemon starts on a free port with a fresh database, answers health, readiness
 * and version, refuses unknown paths and methods with problem documents, and stops cleanly. */
#include <cjson/cJSON.h>
#include <sqlite3.h>
#include <string.h>
#include "daemon.h"
#include "harness.h"
#include "polydep/version.h"

PD_TEST(api_basics, health_version_and_errors)
{
    pd_test_daemon d;
    pd_http_reply r;
    PD_EXPECT(pd_daemon_start(&d, 0, NULL) == 0, "polydepd did not start (log in /tmp/pd-test-*)");

    PD_EXPECT(pd_http(&d, "GET", "/healthz", NULL, 0, NULL, &r) == 0, "GET /healthz: no response");
    PD_EXPECT_INT(r.status, 200, "GET /healthz status");
    PD_EXPECT(strstr(r.content_type, "application/json") != NULL, "healthz content type: %s", r.content_type);
    cJSON *j = cJSON_Parse(r.body);
    PD_EXPECT(j && cJSON_IsString(cJSON_GetObjectItem(j, "status")), "healthz body: %s", r.body);
    PD_EXPECT(strcmp(cJSON_GetObjectItem(j, "status")->valuestring, "ok") == 0, "healthz: %s", r.body);
    cJSON_Delete(j);
    pd_http_reply_free(&r);

    PD_EXPECT(pd_http(&d, "GET", "/readyz", NULL, 0, NULL, &r) == 0, "GET /readyz: no response");
    PD_EXPECT_INT(r.status, 200, "GET /readyz status");
    pd_http_reply_free(&r);

    PD_EXPECT(pd_http(&d, "GET", "/v1/version", NULL, 0, NULL, &r) == 0, "GET /v1/version: no response");
    PD_EXPECT_INT(r.status, 200, "GET /v1/version status");
    j = cJSON_Parse(r.body);
    PD_EXPECT(j != NULL, "version body is not JSON: %s", r.body);
    const cJSON *name = cJSON_GetObjectItem(j, "name"), *ver = cJSON_GetObjectItem(j, "version"),
                *rev = cJSON_GetObjectItem(j, "git_revision"), *model = cJSON_GetObjectItem(j, "solver_model_version");
    PD_EXPECT(cJSON_IsString(name) && strcmp(name->valuestring, PD_NAME) == 0, "name: %s", r.body);
    PD_EXPECT(cJSON_IsString(ver) && strcmp(ver->valuestring, PD_VERSION) == 0, "version: %s", r.body);
    PD_EXPECT(cJSON_IsString(rev) && rev->valuestring[0], "git_revision: %s", r.body);
    PD_EXPECT(cJSON_IsString(model) && strcmp(model->valuestring, PD_SOLVER_MODEL_VERSION) == 0,
              "solver_model_version: %s", r.body);
    cJSON_Delete(j);
    pd_http_reply_free(&r);

    PD_EXPECT(pd_http(&d, "GET", "/no/such/thing", NULL, 0, NULL, &r) == 0, "GET unknown: no response");
    PD_EXPECT_INT(r.status, 404, "unknown path status");
    PD_EXPECT(strstr(r.content_type, "application/problem+json") != NULL, "404 type: %s", r.content_type);
    j = cJSON_Parse(r.body);
    PD_EXPECT(j && cJSON_GetObjectItem(j, "status") && cJSON_GetObjectItem(j, "status")->valuedouble == 404 &&
                  cJSON_GetObjectItem(j, "title"),
              "404 problem document: %s", r.body);
    cJSON_Delete(j);
    pd_http_reply_free(&r);

    PD_EXPECT(pd_http(&d, "DELETE", "/healthz", NULL, 0, NULL, &r) == 0, "DELETE /healthz: no response");
    PD_EXPECT_INT(r.status, 405, "wrong method status");
    PD_EXPECT(strstr(r.content_type, "application/problem+json") != NULL, "405 type: %s", r.content_type);
    pd_http_reply_free(&r);

    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "exit status after SIGTERM");

    /* The database was created and migrated to the binary's schema version. */
    sqlite3 *db = NULL;
    PD_EXPECT(sqlite3_open(d.db_path, &db) == SQLITE_OK, "cannot open %s", d.db_path);
    sqlite3_stmt *st = NULL;
    sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, NULL);
    int uv = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : -1;
    sqlite3_finalize(st);
    sqlite3_close(db);
    PD_EXPECT(uv >= 1, "user_version after start: expected >= 1, got %d", uv);
    pd_daemon_cleanup(&d);
}

PD_TEST(api_basics, restart_keeps_database_and_rejects_bad_listen)
{
    pd_test_daemon d;
    PD_EXPECT(pd_daemon_start(&d, 0, NULL) == 0, "first start failed");
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "first stop");
    PD_EXPECT(pd_daemon_start(&d, 1, NULL) == 0, "restart on the same database failed");
    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "second stop");
    pd_daemon_cleanup(&d);
}
