/* fuzz_json_query.c — libFuzzer target: a request body to a validated query (server/validate.c).
 *
 * The same bytes go through every validator a body can reach: POST /v1/predict (one query), the batch
 * envelope and each of its queries, and POST /v1/maps (a grid). Besides "no crash, no leak, no UB"
 * (ASan/UBSan), the invariants of validate.h are checked: an accepted query is finite and inside the
 * stated ranges, a refused one carries status 400 or 422 and a NUL-terminated field and detail. A
 * violated invariant traps, so libFuzzer reports it like a crash. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "validate.h"

#define CHECK(c)                                                                                                       \
    do {                                                                                                               \
        if (!(c)) __builtin_trap();                                                                                    \
    } while (0)

static void check_problem(const pd_problem *p)
{
    CHECK(p->status == 400 || p->status == 422 || p->status == 500); /* 500: out of memory */
    CHECK(memchr(p->field, '\0', sizeof p->field) != NULL);
    CHECK(memchr(p->detail, '\0', sizeof p->detail) != NULL);
    CHECK(p->detail[0] != '\0');
}

static void check_query(const pd_query *q)
{
    CHECK(q->substrate[0] != '\0');
    CHECK(isfinite(q->density_g_cm3) && q->density_g_cm3 >= PD_DENSITY_MIN_G_CM3 &&
          q->density_g_cm3 <= PD_DENSITY_MAX_G_CM3);
    CHECK(isfinite(q->diameter_um) && q->diameter_um >= PD_DIAMETER_MIN_UM && q->diameter_um <= PD_DIAMETER_MAX_UM);
    CHECK(isfinite(q->velocity_m_s) && q->velocity_m_s >= PD_VELOCITY_MIN_M_S &&
          q->velocity_m_s <= PD_VELOCITY_MAX_M_S);
    CHECK(q->wait_s == -1 || (q->wait_s >= 0 && q->wait_s <= PD_WAIT_MAX_S));
    CHECK(q->powder_mass_g_m2 == 0 || (q->powder_mass_g_m2 > 0 && q->powder_mass_g_m2 <= PD_POWDER_MASS_MAX_G_M2));
    CHECK(q->mode == PD_MODE_AUTO || q->mode == PD_MODE_CACHED || q->mode == PD_MODE_EXACT);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* The HTTP layer hands validate.c a NUL-terminated copy (http.c); do the same. */
    char *body = malloc(size + 1);
    if (!body) return 0;
    memcpy(body, data, size);
    body[size] = '\0';
    pd_problem p;
    memset(&p, 0, sizeof p);
    cJSON *root = pd_validate_parse(body, size, &p);
    if (!root) {
        CHECK(p.status == 400);
        check_problem(&p);
        free(body);
        return 0;
    }
    pd_query q;
    memset(&p, 0, sizeof p);
    if (pd_validate_query(root, "", &q, &p) == 0)
        check_query(&q);
    else
        check_problem(&p);

    size_t n = 0;
    memset(&p, 0, sizeof p);
    const cJSON *arr = pd_validate_batch(root, &n, &p);
    if (arr) {
        CHECK(n >= 1 && n <= PD_BATCH_MAX);
        size_t i = 0;
        for (const cJSON *e = arr->child; e; e = e->next, i++) {
            char prefix[32];
            snprintf(prefix, sizeof prefix, "queries[%zu].", i);
            memset(&p, 0, sizeof p);
            if (pd_validate_query(e, prefix, &q, &p) == 0)
                check_query(&q);
            else {
                check_problem(&p);
                CHECK(strncmp(p.field, "queries[", 8) == 0);
            }
        }
        CHECK(i == n);
    } else {
        check_problem(&p);
    }

    pd_map_request *m = malloc(sizeof *m);
    if (m) {
        memset(&p, 0, sizeof p);
        if (pd_validate_map_request(root, m, &p) == 0) {
            CHECK(m->n_velocity >= 1 && m->n_velocity <= PD_MAP_AXIS_MAX);
            CHECK(m->n_density >= 1 && m->n_density <= PD_MAP_AXIS_MAX);
            CHECK(m->n_diameter >= 1 && m->n_diameter <= PD_MAP_AXIS_MAX);
            CHECK(m->n_velocity * m->n_density * m->n_diameter <= PD_MAP_POINTS_MAX);
            for (size_t i = 0; i < m->n_velocity; i++)
                CHECK(isfinite(m->velocity_m_s[i]));
        } else {
            check_problem(&p);
        }
        free(m);
    }
    cJSON_Delete(root);
    free(body);
    return 0;
}
