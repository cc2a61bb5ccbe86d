/* budget.c — per-client token buckets (budget.h). */
#include <arpa/inet.h>
#include <math.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include "clock.h"
#include "budget.h"

#define SLOTS 1024
#define PROBE 8

typedef struct bucket {
    char client[INET6_ADDRSTRLEN];
    double tokens, t_s;
} bucket;

struct pd_budget {
    double rate, burst;
    pthread_mutex_t mu; /* held for arithmetic only */
    bucket slot[SLOTS];
};

pd_status pd_budget_create(double rate_per_s, double burst, pd_budget **out, pd_error *err)
{
    pd_budget *b = calloc(1, sizeof *b);
    *out = NULL;
    if (!b) return pd_fail(err, PD_ENOMEM, "out of memory creating the client budget");
    b->rate = rate_per_s;
    b->burst = burst > 1 ? burst : 1;
    pthread_mutex_init(&b->mu, NULL);
    *out = b;
    return PD_OK;
}

void pd_budget_free(pd_budget *b)
{
    if (!b) return;
    pthread_mutex_destroy(&b->mu);
    free(b);
}

static unsigned hash(const char *s)
{
    unsigned h = 2166136261u; /* FNV-1a */
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 16777619u;
    return h;
}

int pd_budget_take(pd_budget *b, const char *client, double cost, double *retry_s)
{
    if (!b || b->rate <= 0) return 0;
    double now = pd_clock_monotonic_s();
    unsigned h = hash(client);
    pthread_mutex_lock(&b->mu);
    bucket *k = NULL, *oldest = NULL;
    for (unsigned i = 0; i < PROBE && !k; i++) {
        bucket *s = &b->slot[(h + i) % SLOTS];
        if (strcmp(s->client, client) == 0)
            k = s;
        else if (!oldest || s->t_s < oldest->t_s)
            oldest = s;
    }
    if (!k) { /* a new client takes the least recently charged slot of its probe window, full */
        k = oldest;
        snprintf(k->client, sizeof k->client, "%s", client);
        k->tokens = b->burst;
        k->t_s = now;
    }
    k->tokens = fmin(b->burst, k->tokens + (now - k->t_s) * b->rate);
    k->t_s = now;
    int ok = k->tokens >= cost;
    if (ok)
        k->tokens -= cost;
    else if (retry_s)
        *retry_s = (cost - k->tokens) / b->rate;
    pthread_mutex_unlock(&b->mu);
    return ok ? 0 : -1;
}

typedef struct scope {
    pd_budget *b;
    struct MHD_Connection *conn;
    int refused;
    double retry_s;
} scope;

static _Thread_local scope cur;

void pd_budget_scope_enter(pd_budget *b, struct MHD_Connection *conn)
{
    cur.b = b;
    cur.conn = conn;
    cur.refused = 0;
    cur.retry_s = 0;
}

void pd_budget_scope_leave(void)
{
    cur.b = NULL;
    cur.conn = NULL;
    cur.refused = 0; /* a later request on this thread, answered outside a scope, was never refused */
}

int pd_budget_charge(double cost)
{
    return pd_budget_charge_to(cur.b, cost);
}

int pd_budget_charge_to(pd_budget *b, double cost)
{
    if (cur.refused) return -1;
    if (!b || !cur.conn || b->rate <= 0) return 0;
    char client[INET6_ADDRSTRLEN] = "?";
    const union MHD_ConnectionInfo *ci = MHD_get_connection_info(cur.conn, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
    const struct sockaddr *sa = ci ? ci->client_addr : NULL;
    if (sa && sa->sa_family == AF_INET)
        inet_ntop(AF_INET, &((const struct sockaddr_in *)(const void *)sa)->sin_addr, client, sizeof client);
    else if (sa && sa->sa_family == AF_INET6)
        inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)(const void *)sa)->sin6_addr, client, sizeof client);
    if (pd_budget_take(b, client, cost, &cur.retry_s) == 0) return 0;
    cur.refused = 1;
    return -1;
}

int pd_budget_refused(double *retry_s)
{
    if (!cur.conn) return 0; /* outside a handler's scope */
    if (cur.refused && retry_s) *retry_s = cur.retry_s;
    return cur.refused;
}
