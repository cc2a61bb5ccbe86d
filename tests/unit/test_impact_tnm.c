/* test_impact_tnm.c — Cu particles on the TNM PA6 substrate (the seed paper's cases, coarse mesh so each
 * runs in about a second): eta rises with velocity, energy balance, the failure-strain cases of Table 3,
 * cancellation and re-entrancy. */
#include <math.h>
#include <pthread.h>
#include <string.h>
#include "harness.h"
#include "polydep/impact.h"
#include "polydep/tnm.h"

/* Cu 30 um on PA6 (TNM provisional set, 1140 kg/m3), paper defaults otherwise */
static void cu30_on_pa6(pd_impact_input *in, pd_tnm_params *p, double v, double failure, pd_mesh_level level)
{
    pd_tnm_params_pa6_provisional(p);
    pd_impact_input_defaults(in);
    in->particle_density_kg_m3 = 8960;
    in->particle_diameter_m = 30e-6;
    in->velocity_m_s = v;
    in->tnm = p;
    in->substrate_density_kg_m3 = 1140;
    in->failure_strain = failure;
    in->mesh = level;
    in->method = PD_METHOD_EROSION; /* these tests are of the paper's deletion model */
}

PD_TEST(impact_tnm, eta_rises_with_velocity_cu30_on_pa6)
{
    static const double v[3] = {200, 300, 400};
    double eta[3];
    for (int i = 0; i < 3; i++) {
        pd_impact_input in;
        pd_tnm_params p;
        cu30_on_pa6(&in, &p, v[i], 1.0, PD_MESH_COARSE);
        pd_impact_result r;
        pd_error err;
        PD_EXPECT(pd_impact_run(&in, &r, &err) == PD_OK, "run at %g m/s: %s", v[i], err.msg);
        eta[i] = r.eta;
        pd_test_note(t,
                     "Cu 30 um on PA6 at %3.0f m/s (coarse): eta %.4f (%s), Vr %.1f m/s, depth %.2f um, drift %.2e, "
                     "AE/IE %.4f, %ld eroded, %ld steps, %.2f s",
                     v[i], r.eta, pd_impact_end_str(r.end), r.rebound_velocity_m_s, r.max_penetration_m * 1e6,
                     r.energy_drift_frac, r.artificial_over_internal, r.eroded_elements, r.steps, r.wall_time_s);
        PD_EXPECT(r.eta >= 0 && r.eta <= 1, "eta in [0, 1]");
        if (v[i] == 300) PD_EXPECT_NEAR(r.energy_drift_frac, 0, 0.01, "total energy drift / KE0 at 300 m/s");
        pd_impact_result_free(&r);
    }
    PD_EXPECT(eta[0] < eta[1] && eta[1] < eta[2], "eta should rise with velocity: %.4f, %.4f, %.4f", eta[0], eta[1],
              eta[2]);
}

PD_TEST(impact_tnm, failure_strain_cases_of_table3)
{
    /* seed paper Table 3: Cu 30 um at 400 m/s, deletion at 0.6, 1.0, 1.4 */
    static const double fs[3] = {0.6, 1.0, 1.4};
    long eroded[3];
    double ae_ie[3];
    for (int i = 0; i < 3; i++) {
        pd_impact_input in;
        pd_tnm_params p;
        cu30_on_pa6(&in, &p, 400, fs[i], PD_MESH_COARSE);
        pd_impact_result r;
        pd_error err;
        PD_EXPECT(pd_impact_run(&in, &r, &err) == PD_OK, "run at failure strain %g: %s", fs[i], err.msg);
        pd_test_note(t, "failure strain %.1f: eta %.4f (%s), AE/IE %.2f %%, %ld eroded (%.1f um3), drift %.2e, %.2f s",
                     fs[i], r.eta, pd_impact_end_str(r.end), 100 * r.artificial_over_internal, r.eroded_elements,
                     r.eroded_volume_m3 * 1e18, r.energy_drift_frac, r.wall_time_s);
        PD_EXPECT(r.eta >= 0 && r.eta <= 1, "eta in [0, 1]");
        PD_EXPECT(r.artificial_over_internal >= 0 && r.artificial_over_internal < 1, "artificial / internal in [0, 1)");
        ae_ie[i] = r.artificial_over_internal;
        PD_EXPECT_NEAR(r.energy_drift_frac, 0, 0.01, "total energy drift / KE0");
        eroded[i] = r.eroded_elements;
        pd_impact_result_free(&r);
    }
    PD_EXPECT(eroded[0] > eroded[2], "a lower failure strain should delete more elements (%ld at 0.6, %ld at 1.4)",
              eroded[0], eroded[2]);
    /* the paper's Table 3 trend: AE/IE falls from 5.57 % (0.6) to 3.1 % (1.4) */
    PD_EXPECT(ae_ie[0] > ae_ie[2], "AE/IE should fall with the failure strain (%.4f at 0.6, %.4f at 1.4)", ae_ie[0],
              ae_ie[2]);
}

static int cancel_at_half(void *ctx, double fraction)
{
    int *calls = ctx;
    (*calls)++;
    return fraction > 0.02;
}

PD_TEST(impact_tnm, progress_callback_can_cancel)
{
    pd_impact_input in;
    pd_tnm_params p;
    cu30_on_pa6(&in, &p, 300, 1.0, PD_MESH_COARSE);
    int calls = 0;
    in.progress = cancel_at_half;
    in.progress_ctx = &calls;
    pd_impact_result r;
    pd_error err;
    PD_EXPECT_INT(pd_impact_run(&in, &r, &err), PD_ECANCELED, "status of a cancelled run");
    PD_EXPECT(calls >= 1, "progress was called");
    PD_EXPECT(r.history == NULL, "no history left allocated");
}

typedef struct {
    pd_impact_input in;
    pd_tnm_params p;
    pd_impact_result r;
    pd_status rc;
} job;

static void *run_job(void *arg)
{
    job *j = arg;
    pd_error err;
    j->in.tnm = &j->p;
    j->rc = pd_impact_run(&j->in, &j->r, &err);
    return NULL;
}

PD_TEST(impact_tnm, concurrent_runs_give_identical_results)
{
    job a, b;
    cu30_on_pa6(&a.in, &a.p, 250, 1.0, PD_MESH_COARSE);
    a.in.method = PD_METHOD_ALE;    /* the ALE remap must be re-entrant too */
    a.in.time_limit_d_over_v = 1.0; /* a short slice is enough to compare */
    b = a;
    pthread_t ta, tb;
    PD_EXPECT(pthread_create(&ta, NULL, run_job, &a) == 0, "thread a");
    PD_EXPECT(pthread_create(&tb, NULL, run_job, &b) == 0, "thread b");
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
    PD_EXPECT(a.rc == PD_OK && b.rc == PD_OK, "both runs succeed");
    PD_EXPECT_INT(a.r.steps, b.r.steps, "steps");
    PD_EXPECT(a.r.max_penetration_m == b.r.max_penetration_m && a.r.energy_final.total_j == b.r.energy_final.total_j,
              "bit-identical results from two threads (%.17g vs %.17g)", a.r.max_penetration_m, b.r.max_penetration_m);
}

PD_TEST(impact_tnm, chain_locking_elements_are_deleted_as_distorted)
{
    /* a very soft TNM without strain-based deletion: elements reach the locking stretch of network C, where the
     * wave speed has no bound; they are deleted and counted as distorted, and the run stays in energy balance */
    pd_impact_input in;
    pd_tnm_params p;
    cu30_on_pa6(&in, &p, 300, 0.0, PD_MESH_COARSE);
    p.tau_hat_a_pa /= 20;
    p.tau_hat_b_pa /= 20;
    p.mu_a_pa /= 3;
    p.mu_bi_pa /= 3;
    p.mu_bf_pa /= 3;
    p.mu_c_pa /= 20;
    in.time_limit_d_over_v = 2.5; /* long enough for locking, short enough for make test */
    pd_impact_result r;
    pd_error err;
    PD_EXPECT(pd_impact_run(&in, &r, &err) == PD_OK, "run: %s", err.msg);
    pd_test_note(t, "soft TNM, no strain deletion: eta %.4f (%s), %ld deleted, %ld of them distorted, drift %.2e",
                 r.eta, pd_impact_end_str(r.end), r.eroded_elements, r.distorted_elements, r.energy_drift_frac);
    PD_EXPECT(r.distorted_elements > 0 && r.distorted_elements == r.eroded_elements,
              "all deletions are distortion deletions (%ld of %ld)", r.distorted_elements, r.eroded_elements);
    PD_EXPECT_NEAR(r.energy_drift_frac, 0, 0.01, "total energy drift / KE0");
    pd_impact_result_free(&r);
}

/* pd_impact_input.threads: the element loop on two threads (fe.h, pd_fe_set_threads) must give the one-thread
 * run bit for bit, under ALE (the remap's packing on the team too), with damage and with element deletion */
static void expect_same_run(pd_test_ctx *t, pd_impact_input *in, const char *what)
{
    pd_impact_result r1, r2;
    pd_error err;
    in->threads = 1;
    PD_EXPECT(pd_impact_run(in, &r1, &err) == PD_OK, "%s, one thread: %s", what, err.msg);
    in->threads = 2;
    PD_EXPECT(pd_impact_run(in, &r2, &err) == PD_OK, "%s, two threads: %s", what, err.msg);
    pd_test_note(t, "%s: eta %.9f, %ld steps, %ld remaps, %ld deleted", what, r1.eta, r1.steps, r1.remaps,
                 r1.eroded_elements);
    PD_EXPECT_INT(r2.steps, r1.steps, "steps");
    PD_EXPECT_INT(r2.eroded_elements, r1.eroded_elements, "deleted elements");
    PD_EXPECT(memcmp(&r1.energy_final, &r2.energy_final, sizeof r1.energy_final) == 0 &&
                  memcmp(&r1.eta, &r2.eta, sizeof r1.eta) == 0,
              "%s: bit-identical energies and eta (eta %.17g vs %.17g, total %.17g vs %.17g J)", what, r1.eta, r2.eta,
              r1.energy_final.total_j, r2.energy_final.total_j);
    pd_impact_result_free(&r1);
    pd_impact_result_free(&r2);
}

PD_TEST(impact_tnm, two_threads_give_the_one_thread_run_bit_for_bit)
{
    pd_impact_input in;
    pd_tnm_params p;
    cu30_on_pa6(&in, &p, 300, 1.0, PD_MESH_COARSE);
    in.method = PD_METHOD_ALE;
    expect_same_run(t, &in, "ALE, coarse, 300 m/s");
    in.damage_strain = 0.5; /* the damage variable is per element too */
    expect_same_run(t, &in, "ALE with damage from 0.5, coarse, 300 m/s");
    cu30_on_pa6(&in, &p, 300, 0.6, PD_MESH_COARSE);
    in.time_limit_d_over_v = 1.5; /* deletions start early under the sphere */
    expect_same_run(t, &in, "erosion at 0.6, coarse, 300 m/s");
    in.threads = 17;
    pd_impact_result r;
    pd_error err;
    PD_EXPECT(pd_impact_run(&in, &r, &err) == PD_EINVAL, "17 threads are refused");
}
