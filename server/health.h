/* health.h — is the storage under the daemon still able to keep what it acknowledges? (issue 15: D12, D17)
 *
 * A thread probes every interval, without holding any lock an HTTP thread takes:
 *   - the database file and its write-ahead log are the files the daemon opened (same device and inode;
 *     a WAL deleted under the daemon means every later commit goes to an unlinked file and is lost on a
 *     crash);
 *   - a 4 KiB write + fsync of a scratch file beside the database succeeds (a full disk, a read-only or
 *     failing file system), and statvfs reports at least PD_HEALTH_FREE_MIN bytes free;
 * and at start PRAGMA quick_check must answer ok (a corrupt table would make every request touching it
 * fail). While a probe fails the daemon is unready (GET /readyz 503 with the reason) and refuses new solves
 * (503 + Retry-After): it acknowledges nothing it may not keep. A probe that passes again makes it ready,
 * except after quick_check failed or the WAL was lost, which need a restart.
 * The thread also deletes old final jobs (retention, issue 15: D5). */
#ifndef PD_HEALTH_H
#define PD_HEALTH_H
#include <stddef.h>
#include "polydep/status.h"

#define PD_HEALTH_FREE_MIN (256u * 1024u)

typedef struct pd_health pd_health;

/* Run quick_check on db_path, take the first probe, start the thread (probing every interval_s). The same
 * thread applies the job retention (pd_job_sweep: final jobs older than retention_s or beyond the
 * retention_max newest) every min(60 s, 10 intervals), on its own connection. */
pd_status pd_health_start(const char *db_path, double interval_s, double retention_s, long retention_max,
                          pd_health **out, pd_error *err);
/* 1 while storage passes; else 0 with the reason in reason (n bytes; may be NULL). NULL h: 1. */
int pd_health_ok(pd_health *h, char *reason, size_t n);
void pd_health_stop(pd_health *h);

#endif
