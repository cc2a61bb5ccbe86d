/* fuzz_cache_key.c — libFuzzer target: a query to its canonical cache key (core/cache.c).
 *
 * Two input shapes. A body starting with '{' is validated as POST /v1/predict would (validate.c) and the
 * accepted query converted to SI and keyed; any other input supplies three raw doubles (density kg/m3,
 * diameter m, velocity m/s, 8 bytes each, NaN/inf/denormals included) and the identifiers from the rest.
 * Invariants of a made key (cache.h): each integer is the input rounded to its step (within half a step),
 * the key string fits PD_CACHE_KEY_MAX untruncated, and keying the key's own values again gives the same
 * key (canonicalisation is idempotent). A refused input must be refused with a message. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cache.h"
#include "polydep/version.h"
#include "validate.h"

#define CHECK(c)                                                                                                       \
    do {                                                                                                               \
        if (!(c)) __builtin_trap();                                                                                    \
    } while (0)

static void check_key(const char *substrate, const char *mv, const char *sv, const char *mesh, double rho_kg_m3,
                      double d_m, double v_m_s)
{
    pd_cache_key k, k2;
    pd_error err = {{0}};
    if (pd_cache_key_make(substrate, mv, sv, mesh, rho_kg_m3, d_m, v_m_s, &k, &err) != PD_OK) {
        CHECK(err.msg[0] != '\0');
        return;
    }
    CHECK(k.density_kg_m3 > 0 && k.density_kg_m3 % PD_CACHE_DENSITY_STEP_KG_M3 == 0);
    CHECK(k.diameter_nm > 0 && k.diameter_nm % PD_CACHE_DIAMETER_STEP_NM == 0);
    CHECK(k.velocity_m_s > 0 && k.velocity_m_s % PD_CACHE_VELOCITY_STEP_M_S == 0);
    CHECK(fabs((double)k.density_kg_m3 - rho_kg_m3) <= 0.5 * PD_CACHE_DENSITY_STEP_KG_M3 * (1 + 1e-9));
    CHECK(fabs((double)k.diameter_nm - d_m * 1e9) <= 0.5 * PD_CACHE_DIAMETER_STEP_NM * (1 + 1e-9));
    CHECK(fabs((double)k.velocity_m_s - v_m_s) <= 0.5 * PD_CACHE_VELOCITY_STEP_M_S * (1 + 1e-9));
    char s[PD_CACHE_KEY_MAX], s2[PD_CACHE_KEY_MAX];
    int n = pd_cache_key_str(&k, s, sizeof s);
    CHECK(n > 0 && (size_t)n == strlen(s) && (size_t)n < sizeof s - 1);
    /* idempotent: the canonical values key to themselves */
    memset(&err, 0, sizeof err);
    CHECK(pd_cache_key_make(k.substrate, k.material_version, k.solver_version, k.mesh, pd_cache_key_density_kg_m3(&k),
                            pd_cache_key_diameter_m(&k), (double)k.velocity_m_s, &k2, &err) == PD_OK);
    pd_cache_key_str(&k2, s2, sizeof s2);
    CHECK(strcmp(s, s2) == 0);
    CHECK(memcmp(&k, &k2, sizeof k) == 0);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 0 && data[0] == '{') {
        char *body = malloc(size + 1);
        if (!body) return 0;
        memcpy(body, data, size);
        body[size] = '\0';
        pd_problem p;
        pd_query q;
        cJSON *root = pd_validate_parse(body, size, &p);
        if (root && pd_validate_query(root, "", &q, &p) == 0)
            check_key(q.substrate, "1", PD_SOLVER_MODEL_VERSION, "coarse", q.density_g_cm3 * 1000.0,
                      q.diameter_um * 1e-6, q.velocity_m_s);
        cJSON_Delete(root);
        free(body);
        return 0;
    }
    if (size < 24) return 0;
    double x[3];
    memcpy(x, data, sizeof x);
    /* identifiers: the remaining bytes split at '|' into up to four NUL-terminated strings */
    char ids[4][64] = {"pa6", "1", PD_SOLVER_MODEL_VERSION, "coarse"};
    size_t at = 24;
    for (int i = 0; i < 4 && at < size; i++) {
        size_t len = 0;
        while (at < size && data[at] != '|' && len < sizeof ids[i] - 1)
            ids[i][len++] = (char)data[at++];
        ids[i][len] = '\0';
        while (at < size && data[at] != '|')
            at++;
        at++;
    }
    check_key(ids[0], ids[1], ids[2], ids[3], x[0], x[1], x[2]);
    return 0;
}
