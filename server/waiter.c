/* waiter.c — the pool's list of suspended requests (waiter.h). */
#include <string.h>
#include "flight.h"
#include "waiter.h"

void pd_waiter_link(pd_waiter **list, pd_waiter *w, struct pd_flight *f, double deadline_s)
{
    w->flight = f;
    f->n_waiters++;
    w->state = PD_WAIT_PENDING;
    w->canceled = 0;
    w->deadline_s = deadline_s;
    w->prev = NULL;
    w->next = *list;
    if (*list) (*list)->prev = w;
    *list = w;
    w->suspend(w->ctx);
}

void pd_waiter_unlink(pd_waiter **list, pd_waiter *w)
{
    if (w->flight) w->flight->n_waiters--;
    if (w->prev)
        w->prev->next = w->next;
    else
        *list = w->next;
    if (w->next) w->next->prev = w->prev;
    w->prev = w->next = NULL;
}

static void take(pd_waiter **list, pd_waiter *w, pd_wait_state st, pd_wake *out)
{
    w->state = st;
    pd_waiter_unlink(list, w);
    out->wake = w->wake;
    out->ctx = w->ctx;
}

size_t pd_waiter_take(pd_waiter **list, const struct pd_flight *f, const char *job_id, pd_wait_state st, pd_wake *out,
                      size_t max)
{
    size_t n = 0;
    for (pd_waiter *w = *list, *nx; w && n < max; w = nx) {
        nx = w->next;
        if (f && w->flight != f) continue;
        if (job_id && strcmp(w->job_id, job_id) != 0) continue;
        if (job_id) w->canceled = 1;
        take(list, w, st, &out[n++]);
    }
    return n;
}

size_t pd_waiter_expire(pd_waiter **list, double now_s, pd_wake *out, size_t max, double *next_s)
{
    size_t n = 0;
    for (pd_waiter *w = *list, *nx; w && n < max; w = nx) {
        nx = w->next;
        if (w->deadline_s <= now_s)
            take(list, w, PD_WAIT_TIMEOUT, &out[n++]);
        else if (w->deadline_s < *next_s)
            *next_s = w->deadline_s;
    }
    return n;
}

void pd_waiter_wake_all(const pd_wake *w, size_t n)
{
    for (size_t i = 0; i < n; i++)
        w[i].wake(w[i].ctx);
}
