/* test_cache.c — the cache module (core/cache.h) that the daemon, `polydep map --shard` and
 * `polydep merge` share: canonical keys, UPSERT, listing order, brackets for interpolation. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "cache.h"
#include "harness.h"

static int count_row(void *ctx, const pd_cache_key *k, const pd_cache_result *r)
{
    long *seen = ctx;
    (void)r;
    /* ordered by velocity, density, diameter: each key sorts after the previous */
    long code = k->velocity_m_s * 1000000000L + k->density_kg_m3 * 100000L + k->diameter_nm / 100;
    if (seen[1] >= code) seen[2] = 1;
    seen[1] = code;
    seen[0]++;
    return 0;
}

PD_TEST(cache, keys_round_to_resolutions_and_upsert_replaces)
{
    char dir[] = "/tmp/pd-cache-XXXXXX", path[64];
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    snprintf(path, sizeof path, "%s/c.db", dir);
    pd_cache *c = NULL;
    pd_error err = {{0}};
    PD_EXPECT(pd_cache_open(path, &c, &err) == PD_OK, "open: %s", err.msg);

    pd_cache_key k, k2;
    PD_EXPECT(pd_cache_key_make("pa6", "1", "s1", "coarse", 8962, 30.04e-6, 300.4, &k, &err) == PD_OK, "key");
    PD_EXPECT_INT(k.density_kg_m3, 8960, "density rounded to 10 kg/m3");
    PD_EXPECT_INT(k.diameter_nm, 30000, "diameter rounded to 100 nm");
    PD_EXPECT_INT(k.velocity_m_s, 300, "velocity rounded to 1 m/s");
    char s[PD_CACHE_KEY_MAX];
    pd_cache_key_str(&k, s, sizeof s);
    PD_EXPECT(!strcmp(s, "pa6@1|s1|coarse|v=300|rho=8960|d=30000"), "key string %s", s);
    PD_EXPECT(pd_cache_key_make("pa6", "1", "s1", "coarse", NAN, 30e-6, 300, &k2, &err) == PD_EINVAL,
              "NaN density refused");

    pd_cache_result r = {0.5, 100, "separated", 1e-5, 2e-5, 0, 1e-7, 0.01, 0.02, 1.5, 700, "{\"a\":1}"};
    PD_EXPECT(pd_cache_put(c, &k, &r, &err) == PD_OK, "put: %s", err.msg);
    r.eta = 0.6;
    PD_EXPECT(pd_cache_put(c, &k, &r, &err) == PD_OK, "put again: %s", err.msg);
    pd_cache_result got;
    int found = 0;
    PD_EXPECT(pd_cache_get(c, &k, &got, &found, &err) == PD_OK && found, "get");
    PD_EXPECT_NEAR(got.eta, 0.6, 0, "the second put replaced the first");
    PD_EXPECT(!strcmp(got.end_reason, "separated") && !strcmp(got.energy_json, "{\"a\":1}"), "fields round-trip");
    pd_cache_result_free(&got);

    /* another solver version is another key */
    k2 = k;
    snprintf(k2.solver_version, sizeof k2.solver_version, "s2");
    PD_EXPECT(pd_cache_get(c, &k2, &got, &found, &err) == PD_OK && !found, "other solver version not served");

    /* a 2 x 2 grid at 300 m/s plus one point at 400: listing and brackets */
    long rho[2] = {6000, 8000}, d[2] = {20000, 30000};
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            k2 = k;
            k2.density_kg_m3 = rho[i];
            k2.diameter_nm = d[j];
            PD_EXPECT(pd_cache_put(c, &k2, &r, &err) == PD_OK, "grid put");
        }
    k2 = k;
    k2.velocity_m_s = 400;
    PD_EXPECT(pd_cache_put(c, &k2, &r, &err) == PD_OK, "put at 400");
    long seen[3] = {0, -1, 0};
    PD_EXPECT(pd_cache_list(c, &k, 300, count_row, seen, &err) == PD_OK, "list 300");
    PD_EXPECT_INT(seen[0], 5, "rows at 300 m/s (grid + the first key)");
    PD_EXPECT_INT(seen[2], 0, "listing order");
    seen[0] = 0, seen[1] = -1;
    PD_EXPECT(pd_cache_list(c, &k, -1, count_row, seen, &err) == PD_OK && seen[0] == 6, "list all: %ld", seen[0]);

    k2 = k;
    k2.density_kg_m3 = 7000;
    k2.diameter_nm = 25000;
    k2.velocity_m_s = 350;
    pd_cache_bracket b;
    PD_EXPECT(pd_cache_bracket_find(c, &k2, &b, &err) == PD_OK, "bracket");
    PD_EXPECT(b.density_lo == 6000 && b.density_hi == 8000 && b.diameter_lo == 20000 && b.diameter_hi == 30000 &&
                  b.velocity_lo == 300 && b.velocity_hi == 400,
              "bracket %ld-%ld %ld-%ld %ld-%ld", b.density_lo, b.density_hi, b.diameter_lo, b.diameter_hi,
              b.velocity_lo, b.velocity_hi);
    k2.density_kg_m3 = 9000;
    PD_EXPECT(pd_cache_bracket_find(c, &k2, &b, &err) == PD_OK && b.density_hi == -1, "no bracket above the grid");
    pd_cache_close(c);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    PD_EXPECT(system(cmd) == 0, "cleanup");
}
