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

    pd_cache_result r = {0.5, 100, "separated", 1e-5, 2e-5, 0, 1e-7, 0.01, 0.02, 1.5, 700, "{\"a\":1}", NULL};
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

    pd_cache_close(c);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    PD_EXPECT(system(cmd) == 0, "cleanup");
}

/* A result's history is stored with it under the key's stable id (FNV-1a of the key string); a put without
 * one leaves no history; the id is the same for the same key and differs for another. */
PD_TEST(cache, history_is_stored_with_its_result_under_a_stable_id)
{
    char dir[] = "/tmp/pd-cache-XXXXXX", path[64];
    PD_EXPECT(mkdtemp(dir) != NULL, "mkdtemp");
    snprintf(path, sizeof path, "%s/c.db", dir);
    pd_cache *c = NULL;
    pd_error err = {{0}};
    PD_EXPECT(pd_cache_open(path, &c, &err) == PD_OK, "open: %s", err.msg);
    pd_cache_key k, k2, got_key;
    PD_EXPECT(pd_cache_key_make("pa6", "1", "s1", "coarse", 8960, 30e-6, 300, &k, &err) == PD_OK, "key");
    k2 = k;
    k2.velocity_m_s = 301;
    char id[PD_CACHE_RESULT_ID_LEN], id_again[PD_CACHE_RESULT_ID_LEN], id2[PD_CACHE_RESULT_ID_LEN];
    pd_cache_result_id(&k, id);
    pd_cache_result_id(&k, id_again);
    pd_cache_result_id(&k2, id2);
    PD_EXPECT(strlen(id) == 16 && strspn(id, "0123456789abcdef") == 16, "16 hex digits: %s", id);
    PD_EXPECT(!strcmp(id, id_again) && strcmp(id, id2), "stable per key, distinct across keys: %s %s", id, id2);

    pd_cache_result r = {0};
    snprintf(r.end_reason, sizeof r.end_reason, "separated");
    r.energy_json = "{}";
    r.history_json = "{\"energy\":{\"t_s\":[0,1]},\"crater_profile\":{}}";
    PD_EXPECT(pd_cache_put(c, &k, &r, &err) == PD_OK, "put with a history: %s", err.msg);
    r.history_json = NULL;
    PD_EXPECT(pd_cache_put(c, &k2, &r, &err) == PD_OK, "put without: %s", err.msg);
    char *h = NULL;
    int found = 0;
    PD_EXPECT(pd_cache_history_get(c, id, &got_key, &h, &found, &err) == PD_OK && found, "history found: %s", err.msg);
    PD_EXPECT(h && strstr(h, "\"t_s\":[0,1]"), "history text round-trips: %s", h ? h : "(null)");
    PD_EXPECT(got_key.velocity_m_s == 300 && got_key.density_kg_m3 == 8960 && got_key.diameter_nm == 30000 &&
                  !strcmp(got_key.mesh, "coarse"),
              "the key comes back");
    free(h);
    PD_EXPECT(pd_cache_history_get(c, id2, &got_key, &h, &found, &err) == PD_OK && !found && !h,
              "no history for a result put without one");
    pd_cache_result got;
    PD_EXPECT(pd_cache_get(c, &k, &got, &found, &err) == PD_OK && found && !got.history_json,
              "a get does not read the history");
    pd_cache_result_free(&got);
    pd_cache_close(c);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    PD_EXPECT(system(cmd) == 0, "cleanup");
}
