/* test_lookup.c — runs without an eta in the store (core/cache.h, core/lookup.h): a perforated or unfinished
 * row is stored and read back with eta NaN and its end, a NaN eta is refused with an end that has one (and an
 * eta with an end that has none), and interpolation never goes through such a corner: along velocity between
 * 200 and 300 m/s the midpoint is interpolated (the mean of the two corners, linear) only once the 300 m/s
 * corner has an eta. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cjson/cJSON.h>
#include "cache.h"
#include "harness.h"
#include "api/seed.h"
#include "lookup.h"

static int put(pd_cache *c, long v, double eta, const char *end, pd_error *err)
{
    pd_cache_key k;
    pd_cache_result r;
    memset(&r, 0, sizeof r);
    r.eta = eta;
    snprintf(r.end_reason, sizeof r.end_reason, "%s", end);
    r.max_penetration_m = 60e-6;
    r.energy_json = "{}";
    pd_status rc = pd_cache_key_make("pa6", "1", "pd-test", "coarse", 8960, 30e-6, (double)v, &k, err);
    return rc ? (int)rc : (int)pd_cache_put(c, &k, &r, err);
}

static int count_no_eta(void *ctx, const pd_cache_key *k, const pd_cache_result *r)
{
    (void)k;
    if (!pd_cache_result_has_eta(r) && !strcmp(r->end_reason, "perforated")) ++*(int *)ctx;
    return 0;
}

PD_TEST(lookup, a_run_without_eta_is_stored_and_never_interpolated_through)
{
    char dir[] = "/tmp/pd-lookup-XXXXXX", path[64];
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    snprintf(path, sizeof path, "%s/c.db", dir);
    pd_cache *c = NULL;
    pd_error err = {{0}};
    PD_EXPECT(pd_cache_open(path, &c, &err) == PD_OK, "open: %s", err.msg);

    PD_EXPECT(put(c, 200, 0.6, "separated", &err) == PD_OK, "store 200 m/s: %s", err.msg);
    PD_EXPECT(put(c, 300, NAN, "perforated", &err) == PD_OK, "store a perforated run: %s", err.msg);
    PD_EXPECT_INT(put(c, 310, NAN, "separated", &err), PD_EINVAL, "NaN eta with an end that has one");
    PD_EXPECT_INT(put(c, 320, 0.5, "unfinished", &err), PD_EINVAL, "an eta with an end that has none");

    /* the grid of a done map job over 200 and 300 m/s: the only box the store interpolates in */
    static const long vs[2] = {200, 300}, rs[1] = {8960}, ds[1] = {30000};
    pd_cache_key like, mid, at300;
    PD_EXPECT(pd_cache_key_make("pa6", "1", "pd-test", "coarse", 8960, 30e-6, 250, &mid, &err) == PD_OK &&
                  pd_cache_key_make("pa6", "1", "pd-test", "coarse", 8960, 30e-6, 300, &at300, &err) == PD_OK,
              "keys: %s", err.msg);
    like = mid;
    PD_EXPECT(seed_done_map_job(c, &like, vs, 2, rs, 1, ds, 1, &err) == PD_OK, "map job: %s", err.msg);

    /* the exact hit: eta NaN, the end kept */
    pd_cache_result r;
    pd_interp ip;
    pd_source src = PD_SOURCE_NONE;
    PD_EXPECT(pd_lookup_point(c, &at300, 1, &r, &src, &ip, &err) == PD_OK && src == PD_SOURCE_CACHE, "hit: %s",
              err.msg);
    PD_EXPECT(isnan(r.eta) && !pd_cache_result_has_eta(&r) && !strcmp(r.end_reason, "perforated") &&
                  r.max_penetration_m == 60e-6,
              "a perforated row reads back as such: eta %g end %s", r.eta, r.end_reason);
    pd_cache_result_free(&r);
    int listed = 0;
    PD_EXPECT(pd_cache_list(c, &like, -1, count_no_eta, &listed, &err) == PD_OK && listed == 1,
              "the listing gives the row without an eta: %d", listed);

    /* between 200 m/s and the perforated corner: no interpolation, a miss */
    src = PD_SOURCE_CACHE;
    PD_EXPECT(pd_lookup_point(c, &mid, 1, &r, &src, &ip, &err) == PD_OK, "lookup 250: %s", err.msg);
    PD_EXPECT(src == PD_SOURCE_NONE, "250 m/s interpolated through a perforated corner (source %s)",
              pd_source_str(src));
    if (src != PD_SOURCE_NONE) pd_cache_result_free(&r);

    /* the same box once the corner has an eta: interpolated, the linear mean */
    PD_EXPECT(put(c, 300, 0.8, "separated", &err) == PD_OK, "store 300 m/s: %s", err.msg);
    PD_EXPECT(pd_lookup_point(c, &mid, 1, &r, &src, &ip, &err) == PD_OK && src == PD_SOURCE_INTERPOLATED,
              "250 m/s between two corners with an eta: source %s", pd_source_str(src));
    if (src == PD_SOURCE_INTERPOLATED) {
        PD_EXPECT_NEAR(r.eta, 0.7, 1e-12, "midpoint eta");
        pd_cache_result_free(&r);
    }
    pd_cache_close(c);
    unlink(path);
    char wal[80];
    snprintf(wal, sizeof wal, "%s-wal", path);
    unlink(wal);
    snprintf(wal, sizeof wal, "%s-shm", path);
    unlink(wal);
    rmdir(dir);
}
