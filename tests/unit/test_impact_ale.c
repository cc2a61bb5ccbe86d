/* test_impact_ale.c — the ALE remap (ale.h, fe.h pd_fe_remap) and the honest ends and energy guards of
 * pd_impact_run: patch and conservation tests of the remap, the remapped TNM state, perforation, a broken
 * time step caught by the guards. Closed forms and invariants only. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"
#include "polydep/ale.h"
#include "polydep/fe.h"
#include "polydep/impact.h"
#include "polydep/mesh.h"
#include "polydep/tnm.h"

/* deterministic pseudo-random numbers in [-0.5, 0.5) (no global state) */
static double jitter(unsigned *s)
{
    *s = *s * 1103515245u + 12345u;
    return (double)((*s >> 8) & 0xffff) / 65536.0 - 0.5;
}

/* a particle of rho g/cm3 and d um at v m/s on the shipped PA6 set, default method */
static void on_pa6(pd_impact_input *in, pd_tnm_params *p, double rho_g_cm3, double d_um, double v, pd_mesh_level level)
{
    pd_tnm_params_pa6_provisional(p);
    pd_impact_input_defaults(in);
    in->particle_density_kg_m3 = 1000 * rho_g_cm3;
    in->particle_diameter_m = 1e-6 * d_um;
    in->velocity_m_s = v;
    in->tnm = p;
    in->substrate_density_kg_m3 = 1140;
    in->mesh = level;
}

/* random moves of the interior nodes of an nr x nz node grid by up to amp */
static void random_moves(const double *x, size_t nr, size_t nz, double amp, unsigned seed, double *xt)
{
    for (size_t j = 0; j < nz; j++)
        for (size_t i = 0; i < nr; i++) {
            size_t k = j * nr + i;
            xt[2 * k] = x[2 * k];
            xt[2 * k + 1] = x[2 * k + 1];
            if (i > 0 && i + 1 < nr && j > 0 && j + 1 < nz) {
                xt[2 * k] += amp * jitter(&seed);
                xt[2 * k + 1] += amp * jitter(&seed);
            }
        }
}

PD_TEST(impact_ale, sym_log_and_exp_are_inverse)
{
    const double a[4] = {2.3, 0.7, -0.4, 1.6}; /* rr zz rz tt, positive definite */
    double h[4], b[4];
    pd_ale_sym_log(a, h);
    pd_ale_sym_exp(h, b);
    double worst = 0;
    for (int c = 0; c < 4; c++)
        worst = fmax(worst, fabs(b[c] - a[c]));
    PD_EXPECT_NEAR(worst, 0, 1e-14, "exp(log A) - A");
    /* trace of the log = log of the determinant */
    double det = (a[0] * a[1] - a[2] * a[2]) * a[3];
    PD_EXPECT_NEAR(h[0] + h[1] + h[3], log(det), 1e-14, "tr log A = ln det A");
    const double iso[4] = {1.0, 1.0, 0.0, 1.0};
    pd_ale_sym_log(iso, h);
    PD_EXPECT_NEAR(fabs(h[0]) + fabs(h[1]) + fabs(h[2]) + fabs(h[3]), 0, 1e-15, "log I = 0");
}

PD_TEST(impact_ale, reference_mesh_is_a_fixed_point_of_the_smoother)
{
    pd_mesh m;
    pd_mesh_spec spec;
    pd_error err;
    PD_EXPECT(pd_mesh_spec_for_level(PD_MESH_STANDARD, 15e-6, 5, 5, &spec, &err) == PD_OK, "spec");
    PD_EXPECT(pd_mesh_graded(&spec, &m, &err) == PD_OK, "mesh");
    size_t nn = m.n_nodes;
    double *x = malloc(2 * nn * sizeof *x), *xn = malloc(2 * nn * sizeof *xn), *w = malloc(4 * nn * sizeof *w);
    unsigned char *mv = malloc(nn);
    PD_EXPECT(x && xn && w && mv, "memory");
    for (size_t k = 0; k < nn; k++) {
        x[2 * k] = m.r_m[k];
        x[2 * k + 1] = m.z_m[k];
        mv[k] = 1;
    }
    pd_ale_grid g = {m.nr, m.nz};
    PD_EXPECT(pd_ale_weights(&g, x, w, &err) == PD_OK, "weights");
    size_t moved = 99;
    size_t ne = m.n_elems;
    double *sref = malloc(ne * sizeof *sref);
    PD_EXPECT(sref != NULL, "memory");
    for (size_t e = 0; e < ne; e++)
        sref[e] = pd_ale_element_size(x, m.conn + 4 * e);
    for (size_t e = 0; e < ne; e++)
        sref[e] *= 4; /* as if every element had shrunk to 1/4: full moves */
    pd_ale_relax(&g, w, sref, mv, x, 0.25, xn, &moved);
    free(sref);
    PD_EXPECT_INT((long)moved, 0, "nodes moved by relaxing the graded reference mesh");
    PD_EXPECT(memcmp(x, xn, 2 * nn * sizeof *x) == 0, "positions unchanged bit for bit");
    free(x);
    free(xn);
    free(w);
    free(mv);
    pd_mesh_free(&m);
}

/* A uniformly stretched neo-Hookean block with a uniform velocity: random moves of the interior nodes must
 * keep stress, density and velocity uniform (to round-off) and conserve mass and axial momentum. */
PD_TEST(impact_ale, remap_keeps_a_uniform_state_and_conserves)
{
    pd_mesh m;
    pd_error err;
    PD_EXPECT(pd_mesh_rect(8, 6, 0, 8e-3, 0, 6e-3, &m, &err) == PD_OK, "mesh");
    pd_fe_material mat = {PD_FE_NEO_HOOKE, 1000, 1e9, 0.3, NULL, 0, 0, 0};
    pd_fe *fe = NULL;
    PD_EXPECT(pd_fe_create(&m, &mat, NULL, &fe, &err) == PD_OK, "fe");
    PD_EXPECT(pd_fe_set_ale(fe, NULL, &err) == PD_OK, "ale: %s", err.msg);
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    for (size_t k = 0; k < nd.n; k++) {
        nd.x[2 * k] *= 1.01; /* uniform: every element sees F = diag(1.01, 0.98, 1.01) */
        nd.x[2 * k + 1] *= 0.98;
        nd.v[2 * k + 1] = 3.0;
    }
    PD_EXPECT(pd_fe_evaluate(fe, 0, &err) == PD_OK, "evaluate");
    size_t ne = pd_fe_n_elements(fe);
    double s0[4], mass0 = 0, p0 = 0;
    pd_fe_element_stress(fe, 0, s0);
    for (size_t e = 0; e < ne; e++)
        mass0 += pd_fe_element_mass(fe, e);
    for (size_t k = 0; k < nd.n; k++)
        p0 += nd.m[k] * nd.v[2 * k + 1];
    double *xt = malloc(2 * nd.n * sizeof *xt);
    PD_EXPECT(xt != NULL, "memory");
    unsigned seed = 7;
    for (int pass = 0; pass < 20; pass++) { /* 20 remaps of moves up to 0.2 h */
        random_moves(nd.x, 9, 7, 0.2e-3, seed + (unsigned)pass, xt);
        size_t moved = 0;
        PD_EXPECT(pd_fe_remap(fe, xt, &moved, &err) == PD_OK, "remap: %s", err.msg);
        PD_EXPECT(moved > 0, "nodes moved");
    }
    PD_EXPECT(pd_fe_evaluate(fe, 0, &err) == PD_OK, "evaluate");
    double mass1 = 0, p1 = 0, ds = 0, dv = 0, drho = 0;
    for (size_t e = 0; e < ne; e++) {
        double s[4];
        pd_fe_element_stress(fe, e, s);
        for (int c = 0; c < 4; c++)
            ds = fmax(ds, fabs(s[c] - s0[c]) / fabs(s0[1]));
        mass1 += pd_fe_element_mass(fe, e);
        /* density on the exact volume integral of r dA: uniform 1000 / J */
        const int i = (int)(e % 8), j = (int)(e / 8), k = j * 9 + i;
        double r[4] = {nd.x[2 * k], nd.x[2 * k + 2], nd.x[2 * k + 20], nd.x[2 * k + 18]};
        double z[4] = {nd.x[2 * k + 1], nd.x[2 * k + 3], nd.x[2 * k + 21], nd.x[2 * k + 19]};
        double rho = pd_fe_element_mass(fe, e) / pd_ale_polygon_volume(r, z, 4);
        drho = fmax(drho, fabs(rho * 1.01 * 1.01 * 0.98 / 1000 - 1));
    }
    for (size_t k = 0; k < nd.n; k++) {
        p1 += nd.m[k] * nd.v[2 * k + 1];
        dv = fmax(dv, fabs(nd.v[2 * k + 1] - 3.0) + fabs(nd.v[2 * k]));
    }
    free(xt);
    pd_fe_destroy(fe);
    pd_mesh_free(&m);
    PD_EXPECT_NEAR(ds, 0, 1e-10, "stress change / sigma_zz after 20 remaps of a uniform state");
    PD_EXPECT_NEAR(drho, 0, 1e-12, "density change / density");
    PD_EXPECT_NEAR(dv, 0, 1e-12, "velocity change (m/s) of a uniform velocity");
    PD_EXPECT_NEAR((mass1 - mass0) / mass0, 0, 1e-13, "relative change of the mass");
    PD_EXPECT_NEAR((p1 - p0) / p0, 0, 1e-13, "relative change of the axial momentum");
}

/* second order: a velocity linear in z survives a uniform axial shift of the interior rows (0.1 h) exactly
 * where the limiter sees both neighbours (rows 3 .. nz - 3; next to the fixed rows the scheme is donor cell) */
PD_TEST(impact_ale, linear_velocity_survives_a_shift_exactly)
{
    const int nr = 10, nz = 12;
    const double h = 1e-3;
    pd_mesh m;
    pd_error err;
    PD_EXPECT(pd_mesh_rect(nr, nz, 0, nr * h, 0, nz * h, &m, &err) == PD_OK, "mesh");
    pd_fe_material mat = {PD_FE_NEO_HOOKE, 1000, 1e9, 0.3, NULL, 0, 0, 0};
    pd_fe *fe = NULL;
    PD_EXPECT(pd_fe_create(&m, &mat, NULL, &fe, &err) == PD_OK, "fe");
    PD_EXPECT(pd_fe_set_ale(fe, NULL, &err) == PD_OK, "ale");
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    double *xt = malloc(2 * nd.n * sizeof *xt);
    PD_EXPECT(xt != NULL, "memory");
    for (size_t k = 0; k < nd.n; k++) {
        int j = (int)(k / (size_t)(nr + 1));
        nd.v[2 * k + 1] = 3 + 1000 * nd.x[2 * k + 1];
        xt[2 * k] = nd.x[2 * k];
        xt[2 * k + 1] = nd.x[2 * k + 1] + (j > 0 && j < nz ? 0.1 * h : 0);
    }
    PD_EXPECT(pd_fe_remap(fe, xt, NULL, &err) == PD_OK, "remap: %s", err.msg);
    double worst = 0;
    for (size_t k = 0; k < nd.n; k++) {
        int j = (int)(k / (size_t)(nr + 1));
        if (j > 2 && j < nz - 2) worst = fmax(worst, fabs(nd.v[2 * k + 1] - (3 + 1000 * nd.x[2 * k + 1])));
    }
    free(xt);
    pd_fe_destroy(fe);
    pd_mesh_free(&m);
    PD_EXPECT_NEAR(worst, 0, 1e-12, "error of the remapped linear velocity (m/s, range 12 m/s)");
}

/* TNM block driven through a shear, a stretch and a 29 degree rigid rotation (the networks flow), then one node
 * moved: the remapped state rebuilds det Fv = 1 and a stress that differs from the old one only in proportion
 * to the move (no jump from the change of reference: the state is objective, carried as log-stretches). */
static double tnm_remap_change(double move_m, double *det_err)
{
    pd_mesh m;
    pd_error err;
    if (pd_mesh_rect(6, 5, 1e-3, 6e-3, 0, 5e-3, &m, &err)) return INFINITY;
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    pd_fe_material mat = {PD_FE_TNM, 1140, 0, 0, &p, 0, 0, 0};
    pd_fe *fe = NULL;
    double change = INFINITY;
    if (pd_fe_create(&m, &mat, NULL, &fe, &err) || pd_fe_set_ale(fe, NULL, &err)) goto out;
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    for (int s = 1; s <= 200; s++) {
        double g = 0.8 * s / 200.0, a = 0.3 * s / 200.0, th = 0.5 * s / 200.0;
        for (size_t k = 0; k < nd.n; k++) {
            double R = m.r_m[k], Z = m.z_m[k];
            double dr = R * (1 + 0.3 * a) + g * Z - 4e-3, dz = Z * (1 - a) - 2.5e-3;
            nd.x[2 * k] = 4e-3 + cos(th) * dr - sin(th) * dz;
            nd.x[2 * k + 1] = 2.5e-3 + sin(th) * dr + cos(th) * dz;
        }
        if (pd_fe_evaluate(fe, 1e-9, &err)) goto out;
    }
    size_t ne = pd_fe_n_elements(fe);
    double s0[30][4], scale = 0, worst = 0;
    for (size_t e = 0; e < ne; e++)
        pd_fe_element_stress(fe, e, s0[e]);
    double xt[2 * 42];
    memcpy(xt, nd.x, sizeof xt);
    xt[2 * 17] += move_m; /* node (3, 2) */
    xt[2 * 17 + 1] += 0.5 * move_m;
    if (pd_fe_remap(fe, xt, NULL, &err) || pd_fe_evaluate(fe, 1e-15, &err)) goto out;
    *det_err = 0;
    for (size_t e = 0; e < ne; e++) {
        double s1[4];
        pd_fe_element_stress(fe, e, s1);
        for (int c = 0; c < 4; c++) {
            worst = fmax(worst, fabs(s1[c] - s0[e][c]));
            scale = fmax(scale, fabs(s0[e][c]));
        }
        pd_tnm_state st;
        if (pd_fe_element_tnm_state(fe, e, &st)) {
            double da = (st.fv_a[0] * st.fv_a[4] - st.fv_a[1] * st.fv_a[3]) * st.fv_a[8];
            double db = (st.fv_b[0] * st.fv_b[4] - st.fv_b[1] * st.fv_b[3]) * st.fv_b[8];
            *det_err = fmax(*det_err, fmax(fabs(da - 1), fabs(db - 1)));
        }
    }
    change = worst / scale;
out:
    pd_fe_destroy(fe);
    pd_mesh_free(&m);
    return change;
}

PD_TEST(impact_ale, remapped_tnm_state_is_consistent_and_keeps_det_fv_one)
{
    double det_a = 1, det_b = 1;
    double c1 = tnm_remap_change(1e-8, &det_a), c2 = tnm_remap_change(1e-7, &det_b);
    pd_test_note(t, "stress change / max stress: %.3e for a 1e-5 h move, %.3e for 1e-4 h; |det Fv - 1| %.1e", c1, c2,
                 fmax(det_a, det_b));
    PD_EXPECT(isfinite(c1) && isfinite(c2), "runs");
    PD_EXPECT(c1 < 1e-5, "a 1e-5 h move changes the stress by less than 1e-5 of it (got %.3e)", c1);
    PD_EXPECT(c2 > 5 * c1 && c2 < 20 * c1, "the change is proportional to the move (ratio %.2f for 10x)", c2 / c1);
    PD_EXPECT_NEAR(fmax(det_a, det_b), 0, 1e-12, "|det Fv - 1| after the remap");
}

/* issue 12: Cu 30 um at 1200 m/s used to pass through the 5 R block and come back as eta 1.0, "deposit". Now
 * erosion ends perforated (no eta) on the default block and unfinished or perforated on a 15 R one; ALE, on the
 * default block and on a 15 R one, either ends honestly or fails with PD_ENUMERIC and a message that says what
 * to use instead; none ever answers a deposit. */
PD_TEST(impact_ale, perforation_is_an_honest_end)
{
    pd_tnm_params p;
    pd_impact_input in;
    on_pa6(&in, &p, 8.96, 30, 1200, PD_MESH_COARSE);
    pd_impact_result r;
    pd_error err;
    for (int k = 0; k < 4; k++) {
        in.method = k < 2 ? PD_METHOD_EROSION : PD_METHOD_ALE;
        in.depth_radii = k % 2 ? 15 : 0;
        pd_status rc = pd_impact_run(&in, &r, &err);
        if (rc) {
            pd_test_note(t, "1200 m/s %s, depth %g R (0: default): status %d, \"%s\"", pd_impact_method_str(in.method),
                         in.depth_radii, (int)rc, err.msg);
            PD_EXPECT(in.method == PD_METHOD_ALE && rc == PD_ENUMERIC, "only ALE may fail, with PD_ENUMERIC");
            PD_EXPECT(strstr(err.msg, "--method erosion") != NULL, "the message says what to use instead (%s)",
                      err.msg);
            continue;
        }
        pd_test_note(t, "1200 m/s %s, %.1f R block: end %s, eta %g, v_z %.0f m/s, %.2f R deep",
                     pd_impact_method_str(in.method), r.depth_radii, pd_impact_end_str(r.end), r.eta,
                     r.final_velocity_m_s, r.max_penetration_m / 15e-6);
        if (k == 0) PD_EXPECT_INT(r.end, PD_END_PERFORATED, "erosion reaches the bottom region of the 5 R block");
        PD_EXPECT(r.end == PD_END_PERFORATED || r.end == PD_END_UNFINISHED || r.end == PD_END_SEPARATED,
                  "an honest end (got %s)", pd_impact_end_str(r.end));
        PD_EXPECT(!(r.eta >= 0.8), "no deposit answer (eta %g)", r.eta);
        PD_EXPECT(r.end == PD_END_SEPARATED || isnan(r.eta), "perforated and unfinished runs carry no eta");
        pd_impact_result_free(&r);
    }
}

/* a time step forced 3x above the stable one must end in PD_ENUMERIC with a message, not in an answer */
PD_TEST(impact_ale, energy_guards_trip_on_an_unstable_time_step)
{
    pd_impact_input in;
    pd_impact_input_defaults(&in);
    in.particle_density_kg_m3 = 7800;
    in.particle_diameter_m = 20e-6;
    in.velocity_m_s = 50;
    in.substrate_density_kg_m3 = 1300;
    in.elastic_youngs_pa = 3e9;
    in.elastic_poisson = 0.4;
    in.failure_strain = 0;
    in.mesh = PD_MESH_COARSE;
    pd_fe_controls ctl;
    pd_fe_controls_defaults(&ctl);
    ctl.dt_safety = 3.0;
    in.fe_controls = &ctl;
    pd_impact_result r;
    pd_error err;
    pd_status rc = pd_impact_run(&in, &r, &err);
    pd_test_note(t, "dt x 3.75 of the stable step: status %d, \"%s\"", (int)rc, rc ? err.msg : "");
    PD_EXPECT_INT(rc, PD_ENUMERIC, "an unstable run fails with PD_ENUMERIC");
    PD_EXPECT(rc && strstr(err.msg, "energy") != NULL, "the message names the energy term (%s)", err.msg);
    if (!rc) pd_impact_result_free(&r);
}

/* under the sanitizer build (run_all.sh sets PD_TEST_SANITIZER, 3-5 x slower) the sweeps take fewer points */
static int sanitizer_build(void)
{
    return getenv("PD_TEST_SANITIZER") != NULL;
}

/* Cu on the PA6 set with the default method (ALE) */
static pd_status ale_case(double rho_g_cm3, double d_um, double v, pd_mesh_level level, pd_impact_result *r)
{
    pd_tnm_params p;
    pd_impact_input in;
    on_pa6(&in, &p, rho_g_cm3, d_um, v, level);
    pd_error err;
    pd_status rc = pd_impact_run(&in, r, &err);
    if (rc) pd_test_note(NULL, "run %.2f g/cm3 %.0f um %.0f m/s failed: %s", rho_g_cm3, d_um, v, err.msg);
    return rc;
}

/* issue 12: with deletion, 250 -> 252 m/s jumped from eta 0.788 to 0.899; eta must be continuous in velocity */
PD_TEST(impact_ale, eta_is_continuous_in_velocity_cu30_coarse)
{
    double prev = NAN, worst = 0;
    int changes = 0, prev_dep = -1;
    const double v_end = sanitizer_build() ? 246 : 270;
    for (double v = 240; v <= v_end + 1e-9; v += 2) {
        pd_impact_result r;
        PD_EXPECT(ale_case(8.96, 30, v, PD_MESH_COARSE, &r) == PD_OK, "run at %.0f m/s", v);
        pd_test_note(t, "%.0f m/s: eta %.4f (%s), remap energy %.2e KE0, %ld remaps", v, r.eta,
                     pd_impact_end_str(r.end), r.remap_over_ke0, r.remaps);
        PD_EXPECT(r.eroded_elements == 0, "no deletion under ALE");
        if (!isnan(prev)) worst = fmax(worst, fabs(r.eta - prev));
        int dep = r.eta > 0.8;
        if (prev_dep >= 0 && dep != prev_dep) changes++;
        prev_dep = dep;
        prev = r.eta;
        pd_impact_result_free(&r);
    }
    pd_test_note(t, "largest jump between neighbours 2 m/s apart: %.4f; verdict changes: %d", worst, changes);
    PD_EXPECT(worst <= 0.01, "no jump above 0.01 in eta between neighbours (got %.4f)", worst);
    PD_EXPECT(changes <= 1, "at most one change of verdict along the sweep (got %d)", changes);
}

/* 6 points of the 3 x 3 x 3 sub-grid of the paper's map: coarse and standard agree within 0.01 (the fine half
 * and |standard - fine| are in make verify) */
PD_TEST(impact_ale, eta_converges_coarse_to_standard_at_six_points)
{
    static const double pts[6][3] = {{2.95, 10, 200},  {6.95, 30, 300}, {10.95, 50, 400},
                                     {10.95, 10, 300}, {2.95, 50, 400}, {6.95, 50, 200}};
    double worst = 0;
    for (int i = 0; i < (sanitizer_build() ? 2 : 6); i++) {
        pd_impact_result a, b;
        PD_EXPECT(ale_case(pts[i][0], pts[i][1], pts[i][2], PD_MESH_COARSE, &a) == PD_OK, "coarse run");
        PD_EXPECT(ale_case(pts[i][0], pts[i][1], pts[i][2], PD_MESH_STANDARD, &b) == PD_OK, "standard run");
        double d = fabs(a.eta - b.eta);
        worst = fmax(worst, d);
        pd_test_note(
            t, "%.2f g/cm3 %2.0f um %3.0f m/s: eta coarse %.4f (%s) standard %.4f (%s), |diff| %.4f, depth %.2f R",
            pts[i][0], pts[i][1], pts[i][2], a.eta, pd_impact_end_str(a.end), b.eta, pd_impact_end_str(b.end), d,
            b.max_penetration_m / (0.5e-6 * pts[i][1]));
        PD_EXPECT(d <= 0.01, "|eta_coarse - eta_standard| <= 0.01 at point %d (got %.4f)", i, d);
        pd_impact_result_free(&a);
        pd_impact_result_free(&b);
    }
    pd_test_note(t, "largest |coarse - standard|: %.4f", worst);
}

/* issue 12: drift < 0.5 % and artificial / internal < 5 % at 300 m/s on the standard mesh */
PD_TEST(impact_ale, energy_balance_at_300_m_s_standard)
{
    pd_impact_result r;
    PD_EXPECT(ale_case(8.96, 30, 300, PD_MESH_STANDARD, &r) == PD_OK, "run");
    pd_test_note(t,
                 "Cu 30 um 300 m/s standard (ALE): eta %.4f, drift %.2e, AE/IE %.4f, remap %.2e KE0, %ld remaps, "
                 "%ld steps, %.2f s",
                 r.eta, r.energy_drift_frac, r.artificial_over_internal, r.remap_over_ke0, r.remaps, r.steps,
                 r.wall_time_s);
    PD_EXPECT(r.energy_drift_frac < 0.005, "energy drift / KE0 < 0.5 %% (got %.2e)", r.energy_drift_frac);
    PD_EXPECT(r.artificial_over_internal < 0.05, "artificial / internal < 5 %% (got %.4f)", r.artificial_over_internal);
    PD_EXPECT(r.remap_over_ke0 >= 0 && r.remap_over_ke0 < 0.01, "remap loss in [0, 1 %%) of KE0 (got %.2e)",
              r.remap_over_ke0);
    PD_EXPECT(r.remaps > 0, "the mesh was relaxed");
    pd_impact_result_free(&r);
}
