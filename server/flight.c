/* flight.c — the single-flight table (flight.h). */
#include <stdlib.h>
#include <string.h>
#include "flight.h"

static unsigned hash(const char *s)
{
    unsigned h = 2166136261u; /* FNV-1a */
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 16777619u;
    return h % PD_FLIGHT_TABLE_SIZE;
}

pd_flight *pd_flight_find(pd_flight_table *t, const char *key_str)
{
    for (pd_flight *f = t->slot[hash(key_str)]; f; f = f->hnext)
        if (strcmp(f->key_str, key_str) == 0) return f;
    return NULL;
}

pd_flight *pd_flight_new(pd_flight_table *t, const pd_cache_key *k)
{
    pd_flight *f = calloc(1, sizeof *f);
    if (!f) return NULL;
    f->key = *k;
    pd_cache_key_str(k, f->key_str, sizeof f->key_str);
    f->state = PD_JOB_QUEUED;
    f->refs = 1; /* the table's */
    f->in_table = 1;
    unsigned h = hash(f->key_str);
    f->hnext = t->slot[h];
    t->slot[h] = f;
    return f;
}

void pd_flight_unref(pd_flight *f)
{
    if (--f->refs > 0) return;
    for (pd_flight_job *l = f->jobs, *n; l; l = n) {
        n = l->next;
        free(l);
    }
    pd_cache_result_free(&f->result);
    free(f);
}

void pd_flight_remove(pd_flight_table *t, pd_flight *f)
{
    if (!f->in_table) return;
    for (pd_flight **pp = &t->slot[hash(f->key_str)]; *pp; pp = &(*pp)->hnext)
        if (*pp == f) {
            *pp = f->hnext;
            break;
        }
    f->in_table = 0;
    pd_flight_unref(f);
}

int pd_flight_has_job(const pd_flight *f, const struct pd_job *j)
{
    for (const pd_flight_job *l = f->jobs; l; l = l->next)
        if (l->job == j) return 1;
    return 0;
}
