/* bench_impact_threads — one impact on two threads (pd_impact_input.threads, fe.h pd_fe_set_threads): the
 * standard case (Cu 30 um on PA6 at 300 m/s) with 1 and 2 threads in turn, 5 pairs; the wall-time ratio of
 * each pair, their median, and whether eta and the final energies are bit-identical. On a loaded machine the
 * second thread finds no idle core: read the ratio of an otherwise quiet machine. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "polydep/impact.h"
#include "polydep/tnm.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* one standard run on `threads` threads: its wall seconds, the result in *r */
static int run(int threads, pd_impact_result *r, double *wall_s)
{
    pd_tnm_params p;
    pd_impact_input in;
    pd_tnm_params_pa6_provisional(&p);
    pd_impact_input_defaults(&in);
    in.particle_density_kg_m3 = 8960;
    in.particle_diameter_m = 30e-6;
    in.velocity_m_s = 300;
    in.tnm = &p;
    in.substrate_density_kg_m3 = 1140;
    in.threads = threads;
    pd_error err;
    double t0 = now_s();
    if (pd_impact_run(&in, r, &err)) {
        fprintf(stderr, "bench_impact_threads: %s\n", err.msg);
        return 1;
    }
    *wall_s = now_s() - t0;
    return 0;
}

int main(void)
{
    enum { PAIRS = 5 };
    double ratio[PAIRS], w1[PAIRS], w2[PAIRS];
    int same = 1;
    double eta = 0;
    for (int i = 0; i < PAIRS; i++) {
        pd_impact_result a, b;
        if (run(1, &a, &w1[i]) || run(2, &b, &w2[i])) return 1;
        same &= memcmp(&a.eta, &b.eta, sizeof a.eta) == 0 &&
                memcmp(&a.energy_final, &b.energy_final, sizeof a.energy_final) == 0 && a.steps == b.steps;
        eta = a.eta;
        ratio[i] = w2[i] / w1[i];
        pd_impact_result_free(&a);
        pd_impact_result_free(&b);
    }
    qsort(ratio, PAIRS, sizeof ratio[0], cmp_d);
    qsort(w1, PAIRS, sizeof w1[0], cmp_d);
    qsort(w2, PAIRS, sizeof w2[0], cmp_d);
    printf("impact standard on 2 threads vs 1, wall, %d pairs in turn: median ratio %.3f (min %.3f, max %.3f; "
           "speed-up %.2fx), median wall %.3f s vs %.3f s; eta %.9f %s\n",
           PAIRS, ratio[PAIRS / 2], ratio[0], ratio[PAIRS - 1], 1 / ratio[PAIRS / 2], w2[PAIRS / 2], w1[PAIRS / 2], eta,
           same ? "bit-identical on both" : "DIFFERS between 1 and 2 threads");
    return same ? 0 : 1;
}
