/* budget.h — a per-client budget for the work HTTP threads do themselves (issue 15: D3).
 *
 * Cached answers are cheap, but a query with new spray settings runs nozzle ODE solves (about 1 ms each, 81
 * for a process map) and a 1000-item batch renders a megabyte, on the HTTP thread. Each client address has
 * a token bucket (rate units per second, up to burst): a nozzle solve that misses the memo costs 1 unit, a
 * batch item 0.1. A request whose charge is refused answers 429 + Retry-After, so one client varying its
 * settings cannot keep the HTTP threads busy for everyone's cached answers. Behind a proxy all clients share
 * the proxy's address: rate-limit there (deploy/nginx.conf limit_req).
 *
 * The HTTP layer opens a scope (the connection being served) around each handler call on its thread; the
 * code that does the work charges the scope without knowing about requests. */
#ifndef PD_BUDGET_H
#define PD_BUDGET_H
#include "polydep/status.h"

struct MHD_Connection;
typedef struct pd_budget pd_budget;

#define PD_BUDGET_NOZZLE_SOLVE 1.0
#define PD_BUDGET_BATCH_ITEM 0.1

/* rate_per_s <= 0: no limit (every charge granted). */
pd_status pd_budget_create(double rate_per_s, double burst, pd_budget **out, pd_error *err);
void pd_budget_free(pd_budget *b);

/* Take cost from client's bucket: 0 when granted, else -1 with *retry_s (seconds until it would be). */
int pd_budget_take(pd_budget *b, const char *client, double cost, double *retry_s);

void pd_budget_scope_enter(pd_budget *b, struct MHD_Connection *conn);
void pd_budget_scope_leave(void);
/* Charge this thread's request: 0 when granted or outside a scope, -1 when refused (then refused for the
 * rest of the request). */
int pd_budget_charge(double cost);
/* The same against another budget (the job creation rate). */
int pd_budget_charge_to(pd_budget *b, double cost);
/* 1 when this thread's request had a charge refused; *retry_s (may be NULL) says when to come back. */
int pd_budget_refused(double *retry_s);

#endif
