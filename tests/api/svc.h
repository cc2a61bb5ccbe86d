/* svc.h — helpers for the service API tests: JSON requests, metrics, job polling. */
#ifndef PD_TEST_SVC_H
#define PD_TEST_SVC_H
#include <cjson/cJSON.h>
#include "daemon.h"

#define PD_TEST_TOKEN "test-token-0123456789abcdef"

/* Start a daemon for service tests: coarse mesh, no default precompute and no finer-level precompute
 * (unless extra holds "--precompute" or "--finer-precompute"), token configured, plus extra arguments
 * (NULL-terminated, may be NULL). keep_dir as in pd_daemon_start. */
int svc_start(pd_test_daemon *d, int keep_dir, const char *const *extra);

/* POST a JSON body (with the bearer token when auth is non-zero); *json gets the parsed body (NULL if
 * it is not JSON). Returns the HTTP status, -1 on transport error. */
long svc_post(const pd_test_daemon *d, const char *path, const char *body, int auth, pd_http_reply *r, cJSON **json);
long svc_get(const pd_test_daemon *d, const char *path, pd_http_reply *r, cJSON **json);
long svc_delete(const pd_test_daemon *d, const char *path, int auth, pd_http_reply *r, cJSON **json);

/* The value of the first /metrics sample whose line starts with name_and_labels, or -1. */
double svc_metric(const pd_test_daemon *d, const char *name_and_labels);

/* Poll GET path until the job's state is final or timeout_s passes; the last document (caller deletes). */
cJSON *svc_poll_job(const pd_test_daemon *d, const char *path, double timeout_s);

double svc_num(const cJSON *obj, const char *name);      /* NAN when absent */
const char *svc_str(const cJSON *obj, const char *name); /* "" when absent */
void svc_sleep_ms(int ms);
/* A wall-clock budget factor: 3 under the sanitizer build (PD_TEST_SANITIZER), else 1. */
double svc_slow(void);

struct pd_test_ctx;
/* Stop d (SIGKILL); remove its folder, or keep it (noted) when the test failed. */
void svc_finish(struct pd_test_ctx *t, pd_test_daemon *d);
/* A scratch folder for d whose database lies on a fresh 2 MiB tmpfs mounted at mnt (n bytes): 0 when
 * mounted; 1 when that cannot be done here (not root, mount refused), with why (wn bytes). */
int svc_small_disk(pd_test_daemon *d, char *mnt, size_t n, char *why, size_t wn);
/* Stop d, unmount mnt, and remove or keep the folder as svc_finish. */
void svc_small_disk_release(struct pd_test_ctx *t, pd_test_daemon *d, const char *mnt);

#endif
