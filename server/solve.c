/* solve.c — cache key to pd_impact_run (include/polydep/impact.h) and back.
 * The impact solver is being written on branch impact; until it is merged this build has no solver and
 * every miss fails with a message saying so (no made-up numbers). */
#include "server.h"
#include "solve.h"

pd_status pd_solve_point(void *solver_ctx, const pd_cache_key *k, int (*progress)(void *, double),
                         void *progress_ctx, pd_cache_result *out, pd_error *err)
{
    (void)solver_ctx;
    (void)k;
    (void)progress;
    (void)progress_ctx;
    (void)out;
    return pd_fail(err, PD_EINTERNAL, "the impact solver is not part of this build yet");
}

double pd_solve_friction(void)
{
    return 0.25; /* the paper's value; pd_impact_input_defaults() once the solver is merged */
}
