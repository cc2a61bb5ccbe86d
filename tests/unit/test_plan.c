/* test_plan.c — the query plan (core/plan.h): a point query is one node of weight 1 at its own key; a powder's
 * nodes are equal-mass slices whose weights sum to 1 with the mass median in the middle; nodes that share a key
 * (sizes clamped to the solver's range) give it once; a node that impacts below the solver's range has no key
 * and counts as not depositing; a refused nozzle model is reported as refused; a node missing once and then
 * found is reported as solved, and a solve's result reaches every node of its key. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "cache.h"
#include "harness.h"
#include "plan.h"
#include "solve.h"
#include "substrates.h"

static void point_query(pd_query *q)
{
    memset(q, 0, sizeof *q);
    snprintf(q->substrate, sizeof q->substrate, "pa6");
    snprintf(q->particle, sizeof q->particle, "Cu");
    q->density_g_cm3 = 8.96;
    q->diameter_um = 30;
    q->velocity_m_s = 300;
    q->mode = PD_MODE_AUTO;
    q->wait_s = -1;
    q->method = -1;
    q->failure_strain = -1;
}

static void gsd_powder(pd_powder_query *pq, double d50_um, double gsd, int nodes)
{
    pd_query q;
    point_query(&q);
    q.has_psd = 1;
    pd_query_powder(&q, pq);
    pq->size = PD_POWDER_GSD;
    pq->d50_um = d50_um;
    pq->gsd = gsd;
    pq->nodes = nodes;
}

/* What every test starts from: the substrates, pa6, a plan env (coarse mesh, ALE by default), a plan, and a
 * cache in a scratch directory when asked. */
typedef struct fixture {
    pd_substrates subs;
    const pd_substrate *sub;
    pd_plan_env env;
    pd_plan *pl;
    pd_cache *c;
    char dir[32], path[64];
} fixture;

static pd_status fixture_open(fixture *fx, int with_cache, pd_error *err)
{
    memset(fx, 0, sizeof *fx);
    snprintf(fx->env.mesh, sizeof fx->env.mesh, "coarse");
    fx->env.default_method = PD_METHOD_ALE;
    pd_status rc = pd_substrates_load(&fx->subs, err);
    if (rc) return rc;
    if (!(fx->sub = pd_substrates_find(&fx->subs, "pa6"))) return pd_fail(err, PD_ENOTFOUND, "no substrate pa6");
    if (!(fx->pl = calloc(1, sizeof *fx->pl))) return pd_fail(err, PD_ENOMEM, "out of memory");
    if (!with_cache) return PD_OK;
    snprintf(fx->dir, sizeof fx->dir, "/tmp/pd-plan-XXXXXX");
    if (!mkdtemp(fx->dir)) return pd_fail(err, PD_EIO, "mkdtemp");
    snprintf(fx->path, sizeof fx->path, "%s/c.db", fx->dir);
    return pd_cache_open(fx->path, &fx->c, err);
}

static void fixture_close(fixture *fx)
{
    if (fx->pl) pd_plan_free(fx->pl);
    free(fx->pl);
    if (fx->c) {
        pd_cache_close(fx->c);
        unlink(fx->path);
        rmdir(fx->dir);
    }
    pd_substrates_free(&fx->subs);
}

/* A nozzle model that gives 300 m/s below 20 um and 40 m/s (under the solver's 50 m/s) above. */
static pd_status two_speed_nozzle(void *ctx, const pd_nozzle_input *in, pd_nozzle_result *out, pd_error *err)
{
    (void)ctx, (void)err;
    memset(out, 0, sizeof *out);
    out->impact_velocity_m_s = in->particle_diameter_m < 20e-6 ? 300 : 40;
    return PD_OK;
}

static pd_status refusing_nozzle(void *ctx, const pd_nozzle_input *in, pd_nozzle_result *out, pd_error *err)
{
    (void)ctx, (void)in, (void)out;
    return pd_fail(err, PD_ECANCELED, "budget spent");
}

/* The plan of a D50 20 um, GSD 2 powder of 5 nodes sprayed with process settings, under nozzle model fn. */
static pd_status sprayed_powder(fixture *fx, pd_plan_nozzle_fn fn, const char **field, pd_error *err)
{
    pd_powder_query pq;
    gsd_powder(&pq, 20, 2.0, 5);
    pq.q.has_process = 1;
    fx->env.nozzle = fn;
    return pd_plan_make(&fx->env, &pq, fx->sub, fx->pl, field, err);
}

PD_TEST(plan, a_point_is_one_node_of_weight_one_at_its_own_key)
{
    fixture fx;
    pd_error err = {{0}};
    PD_EXPECT(fixture_open(&fx, 0, &err) == PD_OK, "set-up: %s", err.msg);
    pd_query q;
    point_query(&q);
    pd_powder_query pq;
    pd_query_powder(&q, &pq);
    pd_plan *pl = fx.pl;
    const char *field = NULL;
    PD_EXPECT(pd_plan_make(&fx.env, &pq, fx.sub, pl, &field, &err) == PD_OK, "plan: %s", err.msg);
    PD_EXPECT_INT(pl->kind, PD_PLAN_POINT, "a query without psd, process or spray is a point");
    PD_EXPECT_INT(pl->n, 1, "one node");
    PD_EXPECT_NEAR(pl->nodes[0].mass_fraction, 1.0, 0, "its weight");
    PD_EXPECT_NEAR(pl->nodes[0].diameter_m, 30e-6, 1e-18, "at the query's diameter");
    PD_EXPECT_NEAR(pl->v_m_s[0], 300, 0, "at the query's velocity");
    PD_EXPECT_INT(pl->pq.q.method, PD_METHOD_ALE, "the default method taken");
    pd_cache_key want;
    PD_EXPECT(pd_solve_key(fx.sub, PD_METHOD_ALE, "coarse", 8960, 30e-6, 300, &want, &err) == PD_OK, "key: %s",
              err.msg);
    pd_cache_key keys[PD_POWDER_NODES_MAX];
    PD_EXPECT_INT(pd_plan_keys(pl, keys), 1, "one key");
    char a[PD_CACHE_KEY_MAX], b[PD_CACHE_KEY_MAX];
    pd_cache_key_str(&keys[0], a, sizeof a);
    pd_cache_key_str(&want, b, sizeof b);
    PD_EXPECT(strcmp(a, b) == 0, "the point's key is the solve's key: %s vs %s", a, b);
    fixture_close(&fx);
}

PD_TEST(plan, a_powders_node_weights_sum_to_one_with_the_median_in_the_middle)
{
    fixture fx;
    pd_error err = {{0}};
    PD_EXPECT(fixture_open(&fx, 0, &err) == PD_OK, "set-up: %s", err.msg);
    pd_plan *pl = fx.pl;
    static const int ns[] = {1, 5, 9, PD_POWDER_NODES_MAX};
    for (size_t m = 0; m < sizeof ns / sizeof ns[0]; m++) {
        pd_powder_query pq;
        gsd_powder(&pq, 30, 1.5, ns[m]);
        const char *field = NULL;
        PD_EXPECT(pd_plan_make(&fx.env, &pq, fx.sub, pl, &field, &err) == PD_OK, "plan of %d nodes: %s", ns[m],
                  err.msg);
        PD_EXPECT_INT(pl->kind, PD_PLAN_POWDER, "a psd makes a powder plan");
        PD_EXPECT_INT(pl->n, ns[m], "as many nodes as asked");
        double sum = 0;
        for (size_t i = 0; i < pl->n; i++) {
            sum += pl->nodes[i].mass_fraction;
            PD_EXPECT_NEAR(pl->nodes[i].mass_fraction, 1.0 / (double)pl->n, 1e-12, "equal-mass slices");
            if (i)
                PD_EXPECT(pl->nodes[i].diameter_m > pl->nodes[i - 1].diameter_m, "node %zu above node %zu", i, i - 1);
            PD_EXPECT(pl->solvable[i], "300 m/s is in the solver's range");
        }
        PD_EXPECT_NEAR(sum, 1.0, 1e-12, "the weights sum to 1");
        /* odd n: the middle slice's mass median is the distribution's, the D50 */
        if (pl->n % 2) PD_EXPECT_REL(pl->nodes[pl->n / 2].diameter_m, 30e-6, 1e-9, "the middle node is the D50");
        pd_cache_key keys[PD_POWDER_NODES_MAX];
        PD_EXPECT_INT(pd_plan_keys(pl, keys), pl->n, "distinct sizes, distinct keys");
        pd_plan_free(pl);
    }
    fixture_close(&fx);
}

PD_TEST(plan, nodes_that_share_a_key_give_it_once)
{
    fixture fx;
    pd_error err = {{0}};
    PD_EXPECT(fixture_open(&fx, 0, &err) == PD_OK, "set-up: %s", err.msg);
    pd_plan *pl = fx.pl;
    pd_powder_query pq;
    gsd_powder(&pq, 1.0, 4.0, 9); /* half the mass below the solver's 1 um: those sizes are taken at 1 um */
    const char *field = NULL;
    PD_EXPECT(pd_plan_make(&fx.env, &pq, fx.sub, pl, &field, &err) == PD_OK, "plan: %s", err.msg);
    size_t clamped = 0;
    for (size_t i = 0; i < pl->n; i++) {
        clamped += pl->key[i].diameter_nm == 1000; /* at 1 um, the nanometre the key holds */
        PD_EXPECT(pl->d_key_m[i] >= 1e-6, "node %zu's key diameter in the solver's range", i);
    }
    PD_EXPECT(clamped >= 2, "several nodes at or below 1 um: %zu", clamped);
    pd_cache_key keys[PD_POWDER_NODES_MAX];
    size_t nk = pd_plan_keys(pl, keys);
    PD_EXPECT_INT(nk, pl->n - clamped + 1, "the clamped nodes share one key");
    for (size_t i = 0; i < nk; i++)
        for (size_t j = 0; j < i; j++)
            PD_EXPECT(keys[i].diameter_nm != keys[j].diameter_nm, "keys %zu and %zu differ", i, j);
    fixture_close(&fx);
}

PD_TEST(plan, a_node_below_the_solvers_velocity_has_no_key_and_does_not_deposit)
{
    fixture fx;
    pd_error err = {{0}};
    PD_EXPECT(fixture_open(&fx, 1, &err) == PD_OK, "set-up: %s", err.msg);
    pd_plan *pl = fx.pl;
    const char *field = NULL;
    PD_EXPECT(sprayed_powder(&fx, two_speed_nozzle, &field, &err) == PD_OK, "plan: %s", err.msg);
    size_t slow = 0;
    for (size_t i = 0; i < pl->n; i++) {
        int fast = pl->nodes[i].diameter_m < 20e-6;
        PD_EXPECT(pl->solvable[i] == fast, "node %zu solvable only at 300 m/s", i);
        slow += !fast;
    }
    PD_EXPECT(slow > 0 && slow < pl->n, "both kinds of node: %zu slow of %zu", slow, pl->n);
    pd_cache_key keys[PD_POWDER_NODES_MAX];
    PD_EXPECT_INT(pd_plan_keys(pl, keys), pl->n - slow, "keys only for the nodes that impact in range");

    /* in an empty cache only the solvable nodes are missing; the slow ones are had, eta 0 */
    size_t missing = 0;
    PD_EXPECT(pd_plan_lookup(pl, fx.c, &missing, &err) == PD_OK, "lookup: %s", err.msg);
    PD_EXPECT_INT(missing, pl->n - slow, "the solvable nodes are missing");
    for (size_t i = 0; i < pl->n; i++)
        if (!pl->solvable[i]) PD_EXPECT(pl->have[i] && pl->eta[i] == 0, "slow node %zu taken as eta 0", i);
    fixture_close(&fx);
}

PD_TEST(plan, a_refused_nozzle_model_is_reported_as_refused_at_the_process)
{
    fixture fx;
    pd_error err = {{0}};
    PD_EXPECT(fixture_open(&fx, 0, &err) == PD_OK, "set-up: %s", err.msg);
    const char *field = NULL;
    PD_EXPECT(sprayed_powder(&fx, refusing_nozzle, &field, &err) == PD_ECANCELED, "the refusal comes through");
    PD_EXPECT(field && strcmp(field, "process.pressure_mpa") == 0, "named at the process: %s", field ? field : "");
    PD_EXPECT(strstr(err.msg, "budget spent") != NULL, "with the model's message: %s", err.msg);
    fixture_close(&fx);
}

PD_TEST(plan, a_node_missing_once_then_found_is_solved_and_a_solve_reaches_every_node_of_its_key)
{
    fixture fx;
    pd_error err = {{0}};
    PD_EXPECT(fixture_open(&fx, 1, &err) == PD_OK, "set-up: %s", err.msg);
    pd_plan *pl = fx.pl;
    pd_query q;
    point_query(&q);
    pd_powder_query pq;
    pd_query_powder(&q, &pq);
    const char *field = NULL;
    PD_EXPECT(pd_plan_make(&fx.env, &pq, fx.sub, pl, &field, &err) == PD_OK, "plan: %s", err.msg);
    size_t missing = 0;
    PD_EXPECT(pd_plan_lookup(pl, fx.c, &missing, &err) == PD_OK && missing == 1, "missing in an empty cache");
    pd_cache_result r;
    memset(&r, 0, sizeof r);
    r.eta = 0.9;
    snprintf(r.end_reason, sizeof r.end_reason, "separated");
    r.energy_json = "{}";
    PD_EXPECT(pd_cache_put(fx.c, &pl->key[0], &r, &err) == PD_OK, "store: %s", err.msg);
    PD_EXPECT(pd_plan_lookup(pl, fx.c, &missing, &err) == PD_OK && missing == 0, "found once stored");
    PD_EXPECT_INT(pl->source[0], PD_SOURCE_SOLVER, "missing once, so solved for this query");
    PD_EXPECT_NEAR(pl->result.eta, 0.9, 0, "the point keeps its whole result");
    PD_EXPECT_INT(pd_plan_source(pl), PD_SOURCE_SOLVER, "the plan's source");
    pd_plan_free(pl);

    /* a powder whose sizes below 1 um share one key: one solve of that key answers all of them */
    gsd_powder(&pq, 1.0, 4.0, 9);
    PD_EXPECT(pd_plan_make(&fx.env, &pq, fx.sub, pl, &field, &err) == PD_OK, "powder plan: %s", err.msg);
    pd_cache_key clamped = pl->key[0];
    pd_cache_result solved;
    memset(&solved, 0, sizeof solved);
    solved.eta = 0.5;
    solved.energy_json = malloc(3);
    if (solved.energy_json) memcpy(solved.energy_json, "{}", 3);
    pd_plan_solved(pl, &clamped, &solved);
    PD_EXPECT(solved.energy_json == NULL, "the plan took the result");
    size_t had = 0;
    for (size_t i = 0; i < pl->n; i++) {
        int same = pl->key[i].diameter_nm == clamped.diameter_nm;
        PD_EXPECT(pl->have[i] == same, "node %zu had exactly when it has the solved key", i);
        if (same) PD_EXPECT(pl->eta[i] == 0.5 && pl->source[i] == PD_SOURCE_SOLVER, "node %zu solved", i);
        had += pl->have[i];
    }
    PD_EXPECT(had >= 2, "several nodes answered by one solve: %zu", had);
    PD_EXPECT_INT(pd_plan_source(pl), PD_SOURCE_SOLVER, "the powder's source");
    fixture_close(&fx);
}
