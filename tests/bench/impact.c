/* bench_impact — wall time of the impact solver (issue 4):
 *   1. the `standard` case (Cu 30 um on PA6 at 300 m/s), median of 5 runs on one core, default method;
 *   2. with --map [THREADS]: the seed paper's full Fig. 5 map (9 densities 2.95..10.95 g/cm3 x 9 diameters
 *      10..50 um x 200/300/400 m/s) on THREADS threads (2), standard mesh;
 *   3. with --sweep METHOD MESH RHO D V0 V1 STEP: only an eta(v) sweep as CSV (v, eta, end, remaps), for the
 *      figure of docs/impact.md (tests/bench/eta_sweep_svg.py draws it);
 *   4. --once and --grid, used by tests/bench/vs_baseline.sh (see there). */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "polydep/impact.h"
#include "polydep/tnm.h"

static double clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double now_s(void)
{
    return clock_s(CLOCK_MONOTONIC);
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void setup(pd_impact_input *in, pd_tnm_params *p, double rho_g_cm3, double d_um, double v)
{
    pd_tnm_params_pa6_provisional(p);
    pd_impact_input_defaults(in);
    in->particle_density_kg_m3 = 1000 * rho_g_cm3;
    in->particle_diameter_m = 1e-6 * d_um;
    in->velocity_m_s = v;
    in->tnm = p;
    in->substrate_density_kg_m3 = 1140;
    in->mesh = PD_MESH_STANDARD;
}

typedef struct {
    int next, total;
    pthread_mutex_t lock;
    double eta[243];
    int failed;
} map_job;

static void *map_worker(void *arg)
{
    map_job *j = arg;
    for (;;) {
        pthread_mutex_lock(&j->lock);
        int k = j->next++;
        pthread_mutex_unlock(&j->lock);
        if (k >= j->total) return NULL;
        int a = k / 27, b = (k / 3) % 9, c = k % 3;
        pd_impact_input in;
        pd_tnm_params p;
        setup(&in, &p, 2.95 + a, 10 + 5.0 * b, 200 + 100.0 * c);
        pd_impact_result r;
        pd_error err;
        if (pd_impact_run(&in, &r, &err)) {
            fprintf(stderr, "case %d failed: %s\n", k, err.msg);
            pthread_mutex_lock(&j->lock);
            j->failed++;
            pthread_mutex_unlock(&j->lock);
            continue;
        }
        j->eta[k] = r.eta;
        pd_impact_result_free(&r);
    }
}

static int sweep(char **a)
{
    pd_impact_method method;
    pd_mesh_level level;
    if (pd_impact_method_parse(a[0], &method) || pd_mesh_level_parse(a[1], &level)) {
        fprintf(stderr, "bench_impact --sweep: METHOD is ale or erosion, MESH coarse, standard or fine\n");
        return 2;
    }
    double rho = atof(a[2]), d = atof(a[3]), v0 = atof(a[4]), v1 = atof(a[5]), dv = atof(a[6]);
    if (!(dv > 0) || !(v1 >= v0)) return 2;
    printf("method,mesh,velocity_m_s,eta,end,remaps,eroded\n");
    for (double v = v0; v <= v1 + 1e-9; v += dv) {
        pd_impact_input in;
        pd_tnm_params p;
        setup(&in, &p, rho, d, v);
        in.method = method;
        in.mesh = level;
        pd_impact_result r;
        pd_error err;
        if (pd_impact_run(&in, &r, &err)) {
            printf("%s,%s,%g,,error,,\n", a[0], a[1], v);
            fprintf(stderr, "%g m/s: %s\n", v, err.msg);
            continue;
        }
        printf("%s,%s,%g,%.5f,%s,%ld,%ld\n", a[0], a[1], v, r.eta, pd_impact_end_str(r.end), r.remaps,
               r.eroded_elements);
        fflush(stdout);
        pd_impact_result_free(&r);
    }
    return 0;
}

/* --once: the standard case once, its CPU seconds and eta on one line (tests/bench/vs_baseline.sh times this
 * binary against the same source built on the baseline solver). */
static int run_once(void)
{
    pd_impact_input in;
    pd_tnm_params p;
    setup(&in, &p, 8.96, 30, 300);
    pd_impact_result r;
    pd_error err;
    double c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID);
    if (pd_impact_run(&in, &r, &err)) {
        fprintf(stderr, "bench_impact: %s\n", err.msg);
        return 1;
    }
    printf("cpu_s %.4f eta %.9f\n", clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0, r.eta);
    pd_impact_result_free(&r);
    return 0;
}

/* --grid [K N]: the 3 x 3 x 3 sub-grid of the paper map (2.95/6.95/10.95 g/cm3, 10/30/50 um, 200/300/400 m/s),
 * standard mesh, one line per point "rho d v eta"; with K N only the points k with k % N == K (to split the grid
 * over processes). */
static int run_grid(int part, int parts)
{
    for (int k = 0; k < 27; k++) {
        if (k % parts != part) continue;
        double rho = 2.95 + 4.0 * (k / 9), d = 10 + 20.0 * ((k / 3) % 3), v = 200 + 100.0 * (k % 3);
        pd_impact_input in;
        pd_tnm_params p;
        setup(&in, &p, rho, d, v);
        pd_impact_result r;
        pd_error err;
        if (pd_impact_run(&in, &r, &err)) {
            fprintf(stderr, "bench_impact: %g %g %g: %s\n", rho, d, v, err.msg);
            return 1;
        }
        printf("%.2f %.0f %.0f %.9f\n", rho, d, v, r.eta);
        fflush(stdout);
        pd_impact_result_free(&r);
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 9 && strcmp(argv[1], "--sweep") == 0) return sweep(argv + 2);
    if (argc > 1 && strcmp(argv[1], "--once") == 0) return run_once();
    if (argc > 1 && strcmp(argv[1], "--grid") == 0)
        return run_grid(argc > 3 ? atoi(argv[2]) : 0, argc > 3 && atoi(argv[3]) > 0 ? atoi(argv[3]) : 1);
    double w[5], cpu[5];
    pd_impact_result r = {0};
    for (int i = 0; i < 5; i++) {
        pd_impact_input in;
        pd_tnm_params p;
        setup(&in, &p, 8.96, 30, 300);
        pd_error err;
        double t0 = now_s(), c0 = clock_s(CLOCK_THREAD_CPUTIME_ID);
        if (pd_impact_run(&in, &r, &err)) {
            fprintf(stderr, "bench_impact: %s\n", err.msg);
            return 1;
        }
        w[i] = now_s() - t0;
        cpu[i] = clock_s(CLOCK_THREAD_CPUTIME_ID) - c0;
        if (i < 4) pd_impact_result_free(&r);
    }
    qsort(w, 5, sizeof w[0], cmp_d);
    qsort(cpu, 5, sizeof cpu[0], cmp_d);
    printf("impact standard Cu 30 um PA6 300 m/s: median CPU %.3f s (min %.3f, max %.3f), median wall %.3f s, of 5; "
           "%ld elements, %ld steps, %.3f us CPU per element-step, eta %.4f\n",
           cpu[2], cpu[0], cpu[4], w[2], r.elements, r.steps, 1e6 * cpu[2] / ((double)r.elements * (double)r.steps),
           r.eta);
    pd_impact_result_free(&r);
    if (argc > 1 && strcmp(argv[1], "--map") == 0) {
        int threads = argc > 2 ? atoi(argv[2]) : 2;
        if (threads < 1 || threads > 64) threads = 2;
        map_job j = {0, 243, PTHREAD_MUTEX_INITIALIZER, {0}, 0};
        pthread_t th[64];
        double t0 = now_s(), c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID);
        for (int i = 0; i < threads; i++)
            pthread_create(&th[i], NULL, map_worker, &j);
        for (int i = 0; i < threads; i++)
            pthread_join(th[i], NULL);
        double wall = now_s() - t0, cpu_all = clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0;
        int deposit = 0;
        for (int k = 0; k < 243; k++)
            deposit += j.eta[k] > 0.8;
        printf("impact full map 9 x 9 x 3 (standard) on %d threads: %.1f s wall, %.1f s CPU (%.2f s CPU per case), "
               "%d failed, %d of 243 with eta > 0.8\n",
               threads, wall, cpu_all, cpu_all / 243, j.failed, deposit);
    }
    return 0;
}
