/* bench tnm — nanoseconds per TNM update at impact-like increments (research/tnm.md sec. 3.1: dt 1e-10 s,
 * true strain rate ~1e7 /s, i.e. ~1e-3 strain per step), PA6 provisional and UHMWPE parameter sets,
 * for the axisymmetric path and the full 3x3 path (the same kinematics rotated out of the block form).
 * pa6 is pd_tnm_params_pa6_provisional(), equal to the shipped set. Times are thread CPU time.
 * Each figure is the median of 9 runs of 200000 updates along a compression + shear + unloading cycle. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "polydep/tnm.h"

#define RUNS 9
#define STEPS 200000

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts); /* CPU time: other load on the machine excluded */
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* Impact-like deformation at step i: axial compression to -0.4 * amp and back, rz shear, volume change;
 * amp 1: ~1e-3 strain per step, flowing (contact zone); amp 0.005: the far field, nearly elastic. */
static void path(long i, double amp, double f[9])
{
    double ph = 2.0 * M_PI * (double)(i % 2000) / 2000.0; /* one cycle per 2000 steps */
    double ez = -0.2 * amp * (1.0 - cos(ph)), g = 0.15 * amp * sin(ph), er = -0.4 * ez * 0.9;
    for (int k = 0; k < 9; k++)
        f[k] = 0.0;
    f[0] = exp(er);
    f[1] = g;
    f[4] = exp(ez);
    f[8] = exp(er);
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double bench(const pd_tnm_params *p, int full, double amp, double *sink)
{
    double t[RUNS];
    /* a fixed rotation for the full path: the same work without the block structure */
    double c = cos(0.3), s = sin(0.3), q[9] = {c, 0, -s, 0, 1, 0, s, 0, c};
    for (int r = 0; r < RUNS; r++) {
        pd_tnm_state st;
        pd_tnm_state_init(p, &st);
        double f[9], fq[9], sig[9], acc = 0;
        double t0 = now_s();
        for (long i = 1; i <= STEPS; i++) {
            path(i, amp, f);
            if (full) {
                for (int a = 0; a < 3; a++)
                    for (int b = 0; b < 3; b++)
                        fq[3 * a + b] = q[3 * a] * f[b] + q[3 * a + 1] * f[3 + b] + q[3 * a + 2] * f[6 + b];
                if (pd_tnm_update(p, fq, 1e-10, &st, sig)) return -1;
            } else if (pd_tnm_update_axi(p, f, 1e-10, &st, sig)) {
                return -1;
            }
            acc += sig[4];
        }
        t[r] = (now_s() - t0) / STEPS * 1e9;
        *sink += acc;
    }
    qsort(t, RUNS, sizeof t[0], cmp);
    return t[RUNS / 2];
}

int main(void)
{
    pd_tnm_params pa6, uh;
    pd_tnm_params_pa6_provisional(&pa6);
    pd_tnm_params_uhmwpe(&uh);
    double sink = 0;
    double a1 = bench(&pa6, 0, 1, &sink), f1 = bench(&pa6, 1, 1, &sink);
    double a2 = bench(&uh, 0, 1, &sink), f2 = bench(&uh, 1, 1, &sink);
    double a3 = bench(&pa6, 0, 0.005, &sink), f3 = bench(&pa6, 1, 0.005, &sink);
    printf("tnm update, dt 1e-10 s, median of %d runs x %d updates:\n", RUNS, STEPS);
    printf("  contact zone, ~1e-3 strain/step (flowing)  pa6:    axisymmetric %6.0f ns, full 3x3 %6.0f ns\n", a1, f1);
    printf("  contact zone, ~1e-3 strain/step (flowing)  uhmwpe: axisymmetric %6.0f ns, full 3x3 %6.0f ns\n", a2, f2);
    printf("  far field,    ~5e-6 strain/step            pa6:    axisymmetric %6.0f ns, full 3x3 %6.0f ns\n", a3, f3);
    printf("  (checksum %g)\n", sink);
    return 0;
}
