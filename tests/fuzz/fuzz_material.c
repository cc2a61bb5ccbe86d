/* fuzz_material.c — libFuzzer target: the material-file loader (core/materials.c, pd_material_parse).
 *
 * The input is passed exactly as read from a file (no terminating NUL inside the length, so ASan sees
 * any read past the end). An accepted set must be usable: finite, positive density, identifiers
 * NUL-terminated; and it must survive the writer: pd_material_format (what `polydep calibrate` writes)
 * parsed again gives the same parameters (relative 1e-12). Refusals must carry a message. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "materials.h"

#define CHECK(c)                                                                                                       \
    do {                                                                                                               \
        if (!(c)) __builtin_trap();                                                                                    \
    } while (0)

static int same(double a, double b)
{
    return a == b || fabs(a - b) <= 1e-12 * fmax(fabs(a), fabs(b));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    pd_material_set m, m2;
    pd_error err = {{0}};
    char *copy = malloc(size ? size : 1); /* exactly size bytes: no NUL to lean on */
    if (!copy) return 0;
    memcpy(copy, data, size);
    if (pd_material_parse(copy, size, &m, &err) != PD_OK) {
        CHECK(err.msg[0] != '\0');
        pd_material_free(&m);
        free(copy);
        return 0;
    }
    free(copy);
    CHECK(memchr(m.id, '\0', sizeof m.id) && m.id[0]);
    CHECK(memchr(m.name, '\0', sizeof m.name) && memchr(m.version, '\0', sizeof m.version));
    CHECK(isfinite(m.density_kg_m3) && m.density_kg_m3 > 0);
    CHECK(isfinite(m.failure_strain) && isfinite(m.eta_threshold));
    char *text = pd_material_format(&m, "{\"summary\":\"fuzz round trip\"}", &err);
    if (text) {
        memset(&err, 0, sizeof err);
        pd_status rc = pd_material_parse(text, strlen(text), &m2, &err);
        CHECK(rc == PD_OK);
        CHECK(strcmp(m.id, m2.id) == 0 && strcmp(m.version, m2.version) == 0);
        CHECK(same(m.density_kg_m3, m2.density_kg_m3) && same(m.failure_strain, m2.failure_strain) &&
              same(m.eta_threshold, m2.eta_threshold));
        CHECK(same(m.tnm.mu_a_pa, m2.tnm.mu_a_pa) && same(m.tnm.lambda_lock, m2.tnm.lambda_lock) &&
              same(m.tnm.kappa_pa, m2.tnm.kappa_pa) && same(m.tnm.tau_hat_a_pa, m2.tnm.tau_hat_a_pa) &&
              same(m.tnm.m_a, m2.tnm.m_a) && same(m.tnm.mu_bi_pa, m2.tnm.mu_bi_pa) &&
              same(m.tnm.mu_bf_pa, m2.tnm.mu_bf_pa) && same(m.tnm.beta, m2.tnm.beta) &&
              same(m.tnm.tau_hat_b_pa, m2.tnm.tau_hat_b_pa) && same(m.tnm.m_b, m2.tnm.m_b) &&
              same(m.tnm.mu_c_pa, m2.tnm.mu_c_pa) && same(m.tnm.q, m2.tnm.q) &&
              same(m.tnm.gamma_dot0_per_s, m2.tnm.gamma_dot0_per_s) && m.tnm.kappa_mode == m2.tnm.kappa_mode);
        pd_material_free(&m2);
        free(text);
    }
    pd_material_free(&m);
    return 0;
}
