/* team.h — a fixed team of worker threads that runs one function over the chunks of an index range.
 *
 * For the element loop of one impact (fe.h, pd_fe_set_threads): the caller's thread works too, chunks are
 * taken in ascending order from a shared counter, and pd_team_run returns when every chunk is done. Which
 * thread runs a chunk varies from run to run, so a deterministic caller writes per-index results only and
 * combines them afterwards in index order. THREADS: one team is driven by one thread at a time. */
#ifndef PD_TEAM_H
#define PD_TEAM_H
#include <stddef.h>
#include "polydep/status.h"

#define PD_TEAM_MAX 16 /* threads of one team, the caller's included */

typedef struct pd_team pd_team;

/* Runs indices [begin, end) on behalf of worker slot `slot` (0 .. threads - 1; 0 is the caller's). */
typedef void (*pd_team_fn)(void *ctx, size_t begin, size_t end, int slot);

/* threads - 1 new threads (1 <= threads <= PD_TEAM_MAX; 1: no thread, pd_team_run calls fn in place). */
pd_status pd_team_create(int threads, pd_team **out, pd_error *err);
/* Stops and joins the workers; NULL is fine. */
void pd_team_destroy(pd_team *t);
int pd_team_threads(const pd_team *t);
/* fn over [0, n) in chunks of `chunk` indices (>= 1), spread over the team; returns when all are done. */
void pd_team_run(pd_team *t, size_t n, size_t chunk, pd_team_fn fn, void *ctx);

#endif
