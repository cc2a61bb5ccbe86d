/* svc.c — service API test helpers (svc.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <errno.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>
#include "harness.h"
#include "svc.h"

void svc_sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

double svc_slow(void)
{
    return getenv("PD_TEST_SANITIZER") ? 3.0 : 1.0;
}

int svc_start(pd_test_daemon *d, int keep_dir, const char *const *extra)
{
    char tok[600];
    const char *args[32];
    int n = 0;
    if (pd_daemon_scratch(d, keep_dir)) return -1;
    snprintf(tok, sizeof tok, "%s/token", d->dir);
    FILE *f = fopen(tok, "w");
    if (!f) return -1;
    fprintf(f, "%s\n", PD_TEST_TOKEN);
    fclose(f);
    args[n++] = "--mesh";
    args[n++] = "coarse";
    args[n++] = "--token-file";
    args[n++] = tok;
    int precompute = 0, finer = 0;
    for (int i = 0; extra && extra[i] && n < 30; i++) {
        if (strcmp(extra[i], "--precompute") == 0) {
            precompute = 1;
            continue;
        }
        if (strcmp(extra[i], "--finer-precompute") == 0) {
            finer = 1;
            continue;
        }
        args[n++] = extra[i];
    }
    if (!precompute) args[n++] = "--no-precompute";
    if (!finer) args[n++] = "--no-finer-precompute";
    args[n] = NULL;
    return pd_daemon_start(d, 1, args);
}

static long finish(long rc, pd_http_reply *r, cJSON **json)
{
    if (json) *json = r->body ? cJSON_Parse(r->body) : NULL;
    return rc == 0 ? r->status : -1;
}

long svc_post(const pd_test_daemon *d, const char *path, const char *body, int auth, pd_http_reply *r, cJSON **json)
{
    const char *h[] = {"Content-Type: application/json", auth ? "Authorization: Bearer " PD_TEST_TOKEN : NULL, NULL};
    return finish(pd_http(d, "POST", path, body, strlen(body), h, r), r, json);
}

long svc_get(const pd_test_daemon *d, const char *path, pd_http_reply *r, cJSON **json)
{
    return finish(pd_http(d, "GET", path, NULL, 0, NULL, r), r, json);
}

long svc_delete(const pd_test_daemon *d, const char *path, int auth, pd_http_reply *r, cJSON **json)
{
    const char *h[] = {auth ? "Authorization: Bearer " PD_TEST_TOKEN : "X-None: 1", NULL};
    return finish(pd_http(d, "DELETE", path, NULL, 0, h, r), r, json);
}

double svc_metric(const pd_test_daemon *d, const char *name)
{
    pd_http_reply r;
    double v = -1;
    if (pd_http(d, "GET", "/metrics", NULL, 0, NULL, &r) == 0 && r.status == 200) {
        size_t n = strlen(name);
        for (char *line = r.body; line && *line;) {
            char *nl = strchr(line, '\n');
            if (strncmp(line, name, n) == 0 && line[n] == ' ') {
                v = strtod(line + n + 1, NULL);
                break;
            }
            line = nl ? nl + 1 : NULL;
        }
    }
    pd_http_reply_free(&r);
    return v;
}

double svc_num(const cJSON *obj, const char *name)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(obj, name);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

const char *svc_str(const cJSON *obj, const char *name)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(obj, name);
    return cJSON_IsString(v) ? v->valuestring : "";
}

cJSON *svc_poll_job(const pd_test_daemon *d, const char *path, double timeout_s)
{
    cJSON *doc = NULL;
    for (double waited = 0; waited <= timeout_s; waited += 0.1) {
        pd_http_reply r;
        cJSON_Delete(doc);
        doc = NULL;
        svc_get(d, path, &r, &doc);
        pd_http_reply_free(&r);
        const char *st = svc_str(doc, "state");
        if (!strcmp(st, "done") || !strcmp(st, "failed") || !strcmp(st, "canceled")) return doc;
        svc_sleep_ms(100);
    }
    return doc;
}

void svc_finish(pd_test_ctx *t, pd_test_daemon *d)
{
    if (d->pid > 0) pd_daemon_stop(d, 1);
    d->pid = 0;
    if (!d->dir[0]) return;
    if (pd_test_failed(t))
        pd_test_note(t, "log kept in %s", d->log_path);
    else
        pd_daemon_cleanup(d);
}

int svc_small_disk(pd_test_daemon *d, char *mnt, size_t n, char *why, size_t wn)
{
    memset(d, 0, sizeof *d);
    if (geteuid() != 0) {
        snprintf(why, wn, "mounting a small tmpfs needs root");
        return 1;
    }
    if (pd_daemon_scratch(d, 0)) {
        snprintf(why, wn, "no scratch folder");
        return 1;
    }
    snprintf(mnt, n, "%.200s/mnt", d->dir);
    if (mkdir(mnt, 0700) != 0 || mount("tmpfs", mnt, "tmpfs", 0, "size=2m") != 0) {
        snprintf(why, wn, "cannot mount a tmpfs (%s)", strerror(errno));
        pd_daemon_cleanup(d);
        return 1;
    }
    snprintf(d->db_path, sizeof d->db_path, "%.200s/polydep.db", mnt);
    return 0;
}

void svc_small_disk_release(pd_test_ctx *t, pd_test_daemon *d, const char *mnt)
{
    if (d->pid > 0) pd_daemon_stop(d, 1);
    d->pid = 0;
    umount2(mnt, MNT_DETACH);
    svc_finish(t, d);
}
