/* substrates.c — load the embedded substrate sets (substrates.h).
 * The material-set parser (server/materials.h) is being written on branch tnm; until it is merged this
 * build knows no substrate and every prediction answers 422 "unknown substrate". */
#include <string.h>
#include "substrates.h"

pd_status pd_substrates_load(pd_substrates *s, pd_error *err)
{
    (void)err;
    s->v = NULL;
    s->n = 0;
    return PD_OK;
}

const pd_substrate *pd_substrates_find(const pd_substrates *s, const char *id)
{
    for (size_t i = 0; i < s->n; i++)
        if (strcmp(s->v[i].id, id) == 0) return &s->v[i];
    return NULL;
}

void pd_substrates_free(pd_substrates *s)
{
    s->v = NULL;
    s->n = 0;
}
