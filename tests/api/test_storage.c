/* test_storage.c — storage failing under a running daemon (issue 15: D12, D17). Readiness must follow the
 * storage: a write-ahead log deleted from outside, a full file system (a 2 MiB tmpfs, when the tests run as
 * root; else skipped with a note) and a corrupt table found by PRAGMA quick_check at start each make
 * GET /readyz answer 503 with the reason, while /healthz (the process is alive) stays 200. */
#include <errno.h>
#include <fcntl.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>
#include "db.h"
#include "harness.h"
#include "svc.h"

static const char *const fast_probe[] = {"--probe-interval-s", "0.1", NULL};

/* Poll /readyz until its status is want or timeout_s passes; the last status, the reason in why. */
static long readyz_until(const pd_test_daemon *d, long want, double timeout_s, char *why, size_t n)
{
    long st = -1;
    why[0] = '\0';
    for (double waited = 0; waited <= timeout_s; waited += 0.05) {
        pd_http_reply r;
        cJSON *j = NULL;
        st = svc_get(d, "/readyz", &r, &j);
        snprintf(why, n, "%s", svc_str(j, "reason"));
        cJSON_Delete(j);
        pd_http_reply_free(&r);
        if (st == want) break;
        svc_sleep_ms(50);
    }
    return st;
}

static void wal_removed(pd_test_ctx *t, pd_test_daemon *d)
{
    char wal[600], why[600];
    PD_EXPECT(svc_start(d, 0, fast_probe) == 0, "polydepd did not start (log in %s)", d->log_path);
    PD_EXPECT_INT(readyz_until(d, 200, 2, why, sizeof why), 200, "ready after start");
    snprintf(wal, sizeof wal, "%s-wal", d->db_path);
    PD_EXPECT(unlink(wal) == 0, "cannot remove %s: %s", wal, strerror(errno));
    PD_EXPECT_INT(readyz_until(d, 503, 3 * svc_slow(), why, sizeof why), 503, "/readyz after the WAL was removed");
    PD_EXPECT(strstr(why, "write-ahead log"), "the reason does not name the WAL: '%s'", why);
    pd_http_reply r;
    PD_EXPECT_INT(svc_get(d, "/healthz", &r, NULL), 200, "/healthz (alive) with the WAL gone");
    pd_http_reply_free(&r);
}

PD_TEST(api_storage, wal_removed_under_the_daemon_makes_it_unready)
{
    pd_test_daemon d;
    memset(&d, 0, sizeof d);
    wal_removed(t, &d);
    svc_finish(t, &d);
}

static void full_disk(pd_test_ctx *t, pd_test_daemon *d, const char *mnt)
{
    char fill[700], why[600];
    PD_EXPECT(svc_start(d, 1, fast_probe) == 0, "polydepd did not start on the tmpfs (log in %s)", d->log_path);
    PD_EXPECT_INT(readyz_until(d, 200, 2, why, sizeof why), 200, "ready on an empty 2 MiB tmpfs");
    snprintf(fill, sizeof fill, "%s/fill", mnt);
    int fd = open(fill, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    PD_EXPECT(fd >= 0, "cannot create %s", fill);
    char block[4096];
    memset(block, 'f', sizeof block);
    while (write(fd, block, sizeof block) > 0) {
    }
    close(fd);
    PD_EXPECT_INT(readyz_until(d, 503, 3 * svc_slow(), why, sizeof why), 503, "/readyz on a full disk");
    PD_EXPECT(strstr(why, "free") || strstr(why, "space"), "the reason does not say the disk is full: '%s'", why);
    unlink(fill);
    PD_EXPECT_INT(readyz_until(d, 200, 3 * svc_slow(), why, sizeof why), 200, "/readyz once space is back");
}

PD_TEST(api_storage, full_disk_makes_it_unready_until_space_is_back)
{
    pd_test_daemon d;
    char mnt[300], why[128];
    if (svc_small_disk(&d, mnt, sizeof mnt, why, sizeof why)) {
        pd_test_note(t, "skipped: %s", why);
        return;
    }
    full_disk(t, &d, mnt);
    svc_small_disk_release(t, &d, mnt);
}

/* Overwrite the root page of table name in the (checkpointed, closed) database at path with garbage. */
static int corrupt_table(const char *path, const char *name)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    long root = 0, page = 0;
    if (sqlite3_open(path, &db) != SQLITE_OK) return -1;
    if (sqlite3_prepare_v2(db, "SELECT rootpage FROM sqlite_schema WHERE name = ?1", -1, &st, NULL) == SQLITE_OK) {
        sqlite3_bind_text(st, 1, name, -1, SQLITE_STATIC);
        if (sqlite3_step(st) == SQLITE_ROW) root = sqlite3_column_int64(st, 0);
    }
    sqlite3_finalize(st);
    if (sqlite3_prepare_v2(db, "PRAGMA page_size", -1, &st, NULL) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
        page = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_exec(db, "PRAGMA wal_checkpoint(TRUNCATE)", NULL, NULL, NULL);
    sqlite3_close(db);
    if (root < 2 || page < 512) return -1;
    int fd = open(path, O_WRONLY);
    if (fd < 0) return -1;
    char *junk = malloc((size_t)page);
    if (!junk) return close(fd), -1;
    memset(junk, 0xa5, (size_t)page);
    ssize_t w = pwrite(fd, junk, (size_t)page, (off_t)((root - 1) * page));
    free(junk);
    close(fd);
    return w == page ? 0 : -1;
}

static void corrupt(pd_test_ctx *t, pd_test_daemon *d)
{
    char why[600];
    PD_EXPECT(svc_start(d, 0, fast_probe) == 0, "polydepd did not start (log in %s)", d->log_path);
    PD_EXPECT_INT(pd_daemon_stop(d, 0), 0, "exit status after SIGTERM");
    PD_EXPECT(corrupt_table(d->db_path, "results") == 0, "cannot corrupt the results table of %s", d->db_path);
    PD_EXPECT(svc_start(d, 1, fast_probe) == 0, "polydepd did not start on the corrupt file (log in %s)", d->log_path);
    PD_EXPECT_INT(readyz_until(d, 503, 2, why, sizeof why), 503, "/readyz with a corrupt results table");
    PD_EXPECT(strstr(why, "quick_check"), "the reason does not name quick_check: '%s'", why);
}

PD_TEST(api_storage, corrupt_table_found_at_start_makes_it_unready)
{
    pd_test_daemon d;
    memset(&d, 0, sizeof d);
    corrupt(t, &d);
    svc_finish(t, &d);
}

/* D18: the durability the docs promise is the one the connections are opened with. */
PD_TEST(api_storage, synchronous_setting_matches_the_docs)
{
    static const char *const docs[] = {"docs/security.md", "docs/service.md"};
    char dir[] = "/tmp/pd-sync-XXXXXX", path[64];
    PD_EXPECT(mkdtemp(dir) != NULL, "scratch folder");
    snprintf(path, sizeof path, "%s/s.db", dir);
    sqlite3 *db = NULL;
    pd_error err;
    PD_EXPECT(pd_db_open(path, &db, &err) == PD_OK, "pd_db_open: %s", err.msg);
    sqlite3_stmt *st = NULL;
    int level = -1;
    if (sqlite3_prepare_v2(db, "PRAGMA synchronous", -1, &st, NULL) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
        level = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    pd_db_close(db);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0) pd_test_note(t, "could not remove %s", dir);
    PD_EXPECT_INT(level, 2, "PRAGMA synchronous of pd_db_open's connection (2 = FULL)");
    for (int i = 0; i < 2; i++) {
        FILE *f = fopen(docs[i], "r");
        PD_EXPECT(f != NULL, "cannot read %s (run from the repository root)", docs[i]);
        char line[4096];
        int full = 0, other = 0;
        while (fgets(line, sizeof line, f)) {
            full += strstr(line, "synchronous=FULL") != NULL;
            other += strstr(line, "synchronous=NORMAL") != NULL || strstr(line, "synchronous=OFF") != NULL;
        }
        fclose(f);
        PD_EXPECT(full > 0 && other == 0, "%s: synchronous=FULL named %d times, another level %d times", docs[i], full,
                  other);
    }
}
