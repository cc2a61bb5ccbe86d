/* test_shard.c — merging shard databases (core/shard.c) with rows written through the cache module:
 * N shards give the rows of one database, merging twice changes nothing, shards of another solver or
 * material version are refused without writing anything, a differing stored result is kept. The end-to-end
 * test with the real solver is api_map.map_shards_merge_to_one_run (tests/api/test_map.c). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "cache.h"
#include "harness.h"
#include "polydep/version.h"
#include "shard.h"
#include "solve.h"

/* This binary's solver versions: one per method (core/solve.h). */
#define OURS ((const char *const[]){PD_SOLVER_MODEL_VERSION, pd_solve_model_version(PD_METHOD_EROSION), NULL})

static const char *versions(void *ctx, const char *substrate)
{
    (void)ctx;
    return strcmp(substrate, "pa6") == 0 ? "m1" : NULL;
}

/* A result that depends only on the point, like a deterministic solve; wall time varies per run. */
static void fake_result(const pd_cache_key *k, double wall_time_s, pd_cache_result *r)
{
    memset(r, 0, sizeof *r);
    r->eta = 1.0 - 1e-3 * (double)k->velocity_m_s / (double)(k->density_kg_m3 % 97 + 1);
    r->rebound_velocity_m_s = 0.5 * (double)k->velocity_m_s;
    snprintf(r->end_reason, sizeof r->end_reason, "separated");
    r->max_penetration_m = 1e-12 * (double)k->diameter_nm;
    r->contact_time_s = 1e-9 * (double)k->velocity_m_s;
    r->wall_time_s = wall_time_s;
    r->steps = k->velocity_m_s + k->diameter_nm;
    r->energy_json = "{\"kinetic_particle_j\":1}";
}

static int make_key(long i, const char *solver, const char *material, pd_cache_key *k)
{
    pd_error err;
    return pd_cache_key_make("pa6", material, solver, "coarse", 2000.0 + 1000.0 * (double)(i % 3),
                             (10.0 + (double)(i / 3 % 3)) * 1e-6, 200.0 + 50.0 * (double)(i / 9), k, &err);
}

/* Write the points i of 0..n-1 with i % every == first into path. */
static int write_shard(const char *path, long n, long every, long first, const char *solver, const char *material)
{
    pd_cache *c = NULL;
    pd_error err;
    if (pd_cache_open(path, &c, &err)) return -1;
    int rc = 0;
    for (long i = first; i < n && !rc; i += every) {
        pd_cache_key k;
        pd_cache_result r;
        rc = make_key(i, solver, material, &k) != PD_OK;
        fake_result(&k, 0.01 * (double)(i + first + 1), &r);
        if (!rc) rc = pd_cache_put(c, &k, &r, &err) != PD_OK;
    }
    pd_cache_close(c);
    return rc;
}

typedef struct {
    char text[8192];
    size_t len;
} dump;

static int dump_row(void *ctx, const pd_cache_key *k, const pd_cache_result *r)
{
    dump *d = ctx;
    char key[PD_CACHE_KEY_MAX];
    pd_cache_key_str(k, key, sizeof key);
    int n = snprintf(d->text + d->len, sizeof d->text - d->len, "%s %.17g %.17g %s %.17g %ld %s\n", key, r->eta,
                     r->rebound_velocity_m_s, r->end_reason, r->max_penetration_m, r->steps, r->energy_json);
    if (n > 0 && (size_t)n < sizeof d->text - d->len) d->len += (size_t)n;
    return 0;
}

/* Every row of path (all but wall time), in key order. */
static int dump_db(const char *path, dump *d)
{
    pd_cache *c = NULL;
    pd_error err;
    pd_cache_key like;
    memset(d, 0, sizeof *d);
    if (pd_cache_open(path, &c, &err) || make_key(0, PD_SOLVER_MODEL_VERSION, "m1", &like)) return -1;
    pd_status rc = pd_cache_list(c, &like, -1, dump_row, d, &err);
    pd_cache_close(c);
    return rc ? -1 : 0;
}

static void rm_dir(const char *dir)
{
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "cleanup of %s failed\n", dir);
}

static void merge_rules(pd_test_ctx *t, const char *dir)
{
    char one[256], into[256], s[3][256], bad[256], *paths[4];
    pd_error err = {{0}};
    pd_merge_stats st;
    const long n = 27;
    snprintf(one, sizeof one, "%s/one.db", dir);
    snprintf(into, sizeof into, "%s/merged.db", dir);
    PD_EXPECT(write_shard(one, n, 1, 0, PD_SOLVER_MODEL_VERSION, "m1") == 0, "write one.db");
    for (int i = 0; i < 3; i++) {
        snprintf(s[i], sizeof s[i], "%s/shard-%d.db", dir, i);
        PD_EXPECT(write_shard(s[i], n, 3, i, PD_SOLVER_MODEL_VERSION, "m1") == 0, "write shard %d", i);
        paths[i] = s[i];
    }
    pd_cache *c = NULL;
    PD_EXPECT(pd_cache_open(into, &c, &err) == PD_OK, "%s", err.msg);
    pd_status rc = pd_shard_merge(c, paths, 3, OURS, versions, NULL, &st, &err);
    PD_EXPECT(rc == PD_OK, "merge: %s", err.msg);
    PD_EXPECT(st.rows == n && st.added == n && st.kept == 0 && st.conflicts == 0,
              "first merge: rows %ld added %ld kept %ld conflicts %ld", st.rows, st.added, st.kept, st.conflicts);

    dump a, b;
    PD_EXPECT(dump_db(one, &a) == 0 && dump_db(into, &b) == 0, "dump failed");
    PD_EXPECT(a.len > 0 && a.len == b.len && memcmp(a.text, b.text, a.len) == 0,
              "3 merged shards differ from one database:\n%s---\n%s", a.text, b.text);

    /* Again: nothing new. */
    rc = pd_shard_merge(c, paths, 3, OURS, versions, NULL, &st, &err);
    PD_EXPECT(rc == PD_OK && st.added == 0 && st.kept == n, "second merge: %s added %ld kept %ld", err.msg, st.added,
              st.kept);
    PD_EXPECT(dump_db(into, &b) == 0 && a.len == b.len && memcmp(a.text, b.text, a.len) == 0,
              "second merge changed rows");

    /* Another solver version, another material version, an unknown file: refused, nothing written,
     * even next to a good shard listed first. */
    snprintf(bad, sizeof bad, "%s/other-solver.db", dir);
    PD_EXPECT(write_shard(bad, 30, 1, 27, "pd-impact-other", "m1") == 0, "write other-solver shard");
    paths[0] = s[0];
    paths[1] = bad;
    rc = pd_shard_merge(c, paths, 2, OURS, versions, NULL, &st, &err);
    PD_EXPECT(rc == PD_EINVAL && strstr(err.msg, "pd-impact-other"), "other solver version: %d %s", rc, err.msg);
    snprintf(bad, sizeof bad, "%s/other-material.db", dir);
    PD_EXPECT(write_shard(bad, 30, 1, 27, PD_SOLVER_MODEL_VERSION, "m0") == 0, "write other-material shard");
    paths[1] = bad;
    rc = pd_shard_merge(c, paths, 2, OURS, versions, NULL, &st, &err);
    PD_EXPECT(rc == PD_EINVAL && strstr(err.msg, "version m0"), "other material version: %d %s", rc, err.msg);
    snprintf(bad, sizeof bad, "%s/missing.db", dir);
    paths[1] = bad;
    rc = pd_shard_merge(c, paths, 2, OURS, versions, NULL, &st, &err);
    PD_EXPECT(rc == PD_ENOTFOUND && access(bad, F_OK) != 0, "missing shard: %d %s", rc, err.msg);
    PD_EXPECT(dump_db(into, &b) == 0 && a.len == b.len && memcmp(a.text, b.text, a.len) == 0,
              "a refused merge changed rows");

    /* A shard with a different result under a stored key: the stored one stays, counted as a conflict. */
    snprintf(bad, sizeof bad, "%s/conflict.db", dir);
    pd_cache *cc = NULL;
    pd_cache_key k;
    pd_cache_result r;
    PD_EXPECT(pd_cache_open(bad, &cc, &err) == PD_OK && make_key(4, PD_SOLVER_MODEL_VERSION, "m1", &k) == PD_OK,
              "open conflict shard");
    fake_result(&k, 1.0, &r);
    r.eta += 1e-12;
    rc = pd_cache_put(cc, &k, &r, &err);
    pd_cache_close(cc);
    PD_EXPECT(rc == PD_OK, "%s", err.msg);
    paths[0] = bad;
    rc = pd_shard_merge(c, paths, 1, OURS, versions, NULL, &st, &err);
    PD_EXPECT(rc == PD_OK && st.conflicts == 1 && st.added == 0, "conflict: %s conflicts %ld", err.msg, st.conflicts);
    PD_EXPECT(dump_db(into, &b) == 0 && a.len == b.len && memcmp(a.text, b.text, a.len) == 0,
              "a conflicting shard changed the stored row");

    /* The same points solved by the other method: their own keys, added next to the ALE rows. */
    snprintf(bad, sizeof bad, "%s/erosion.db", dir);
    PD_EXPECT(write_shard(bad, n, 1, 0, pd_solve_model_version(PD_METHOD_EROSION), "m1") == 0, "write erosion shard");
    paths[0] = bad;
    rc = pd_shard_merge(c, paths, 1, OURS, versions, NULL, &st, &err);
    PD_EXPECT(rc == PD_OK && st.added == n && st.kept == 0 && st.conflicts == 0,
              "erosion shard: %s added %ld kept %ld conflicts %ld (want %ld new keys)", err.msg, st.added, st.kept,
              st.conflicts, n);
    pd_cache_close(c);
}

PD_TEST(shard, shard_merge_rules)
{
    char dir[] = "/tmp/pd-test-XXXXXX";
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    merge_rules(t, dir);
    rm_dir(dir);
}
