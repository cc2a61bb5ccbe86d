/* daemon.h — test support: start the real polydepd on a free loopback port with its own SQLite file,
 * talk to it over HTTP (libcurl), stop it. Used by every API test. */
#ifndef PD_TEST_DAEMON_H
#define PD_TEST_DAEMON_H
#include <stddef.h>
#include <sys/types.h>

typedef struct pd_test_daemon {
    pid_t pid;
    int port;
    char dir[256]; /* scratch folder holding the database and the log */
    char db_path[512];
    char log_path[512];
} pd_test_daemon;

typedef struct pd_http_reply {
    long status;
    char *body; /* NUL-terminated, malloc'd */
    size_t len;
    char content_type[128];
    char location[256];
    char retry_after[32];
    char cache_status[32]; /* X-Cache-Status, set by nginx in front (tests/api/test_nginx.c) */
} pd_http_reply;

/* Start build/polydepd with a fresh database in a new temp folder (or reuse d->dir if already set and
 * keep_dir is non-zero), extra arguments NULL-terminated. Waits until /healthz answers. 0 on success. */
int pd_daemon_start(pd_test_daemon *d, int keep_dir, const char *const *extra_args);
/* A fresh scratch folder with the database and log paths in d (kept when keep_dir and d->dir is set). */
int pd_daemon_scratch(pd_test_daemon *d, int keep_dir);
/* SIGTERM and wait (SIGKILL with kill9). Returns the exit status, or -1 if it did not stop. */
int pd_daemon_stop(pd_test_daemon *d, int kill9);
/* Remove the scratch folder. */
void pd_daemon_cleanup(pd_test_daemon *d);
/* 1 while the process is alive. */
int pd_daemon_alive(pd_test_daemon *d);

/* Send one request; body may be NULL. headers is a NULL-terminated list of "Name: value" or NULL.
 * Returns 0 when a response came (any status), -1 on a transport error. Free with pd_http_reply_free. */
int pd_http(const pd_test_daemon *d, const char *method, const char *path, const char *body, size_t body_len,
            const char *const *headers, pd_http_reply *out);
void pd_http_reply_free(pd_http_reply *r);

#endif
