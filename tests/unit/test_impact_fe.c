/* test_impact_fe.c — element, contact and elastic verification of the impact solver (docs/impact.md):
 * patch tests, an elastic rod on a rigid wall, Hertz impact of a rigid sphere. */
#include <math.h>
#include <stdlib.h>
#include "harness.h"
#include "polydep/fe.h"
#include "polydep/impact.h"
#include "polydep/mesh.h"

static const double PI = 3.141592653589793;

/* one distorted element far from the axis, E = 1 GPa */
static pd_fe *one_element(pd_mesh *m)
{
    pd_error err;
    if (pd_mesh_rect(1, 1, 1e-3, 1e-3, 0, 1e-3, m, &err)) return NULL;
    m->r_m[2] += 0.3e-3; /* distort node 2 */
    m->z_m[2] += 0.2e-3;
    m->r_m[3] -= 0.1e-3;
    pd_fe_material mat = {PD_FE_NEO_HOOKE, 1000, 1e9, 0.3, NULL, 0, 0, 0};
    pd_fe *fe = NULL;
    if (pd_fe_create(m, &mat, NULL, &fe, &err)) return NULL;
    return fe;
}

static double max_stress(pd_fe *fe)
{
    double s[4], mx = 0;
    for (size_t e = 0; e < pd_fe_n_elements(fe); e++) {
        pd_fe_element_stress(fe, e, s);
        for (int i = 0; i < 4; i++)
            mx = fmax(mx, fabs(s[i]));
    }
    return mx;
}

static double max_force(pd_fe *fe, size_t n)
{
    double f[2], mx = 0;
    for (size_t k = 0; k < n; k++) {
        pd_fe_node_force(fe, k, f);
        mx = fmax(mx, fmax(fabs(f[0]), fabs(f[1])));
    }
    return mx;
}

PD_TEST(impact_fe, patch_rigid_translation_gives_zero_stress)
{
    pd_mesh m;
    pd_fe *fe = one_element(&m);
    PD_EXPECT(fe != NULL, "element created");
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    for (size_t k = 0; k < nd.n; k++) {
        nd.x[2 * k + 1] += 0.37e-3; /* axial shift: the only rigid translation in axisymmetry */
        nd.v[2 * k + 1] = 12.0;
    }
    pd_error err;
    PD_EXPECT(pd_fe_evaluate(fe, 1e-9, &err) == PD_OK, "evaluate");
    double smax = max_stress(fe), fmax_n = max_force(fe, nd.n);
    pd_fe_destroy(fe);
    pd_mesh_free(&m);
    PD_EXPECT_NEAR(smax, 0, 1e-6, "stress after a rigid axial translation (Pa, E = 1 GPa)");
    PD_EXPECT_NEAR(fmax_n, 0, 1e-12, "nodal force after a rigid axial translation (N/rad)");
}

PD_TEST(impact_fe, patch_rigid_rotation_gives_zero_stress)
{
    /* a rotation of the (r, z) section about the element centroid keeps F_tt = r/R = 1 at the centroid and
     * makes F_2x2 a rotation, so B = I; the rotating velocity field has zero rate of deformation */
    pd_mesh m;
    pd_fe *fe = one_element(&m);
    PD_EXPECT(fe != NULL, "element created");
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    double rc = 0, zc = 0;
    for (size_t k = 0; k < 4; k++) {
        rc += 0.25 * nd.x[2 * k];
        zc += 0.25 * nd.x[2 * k + 1];
    }
    double th = 0.7, c = cos(th), s = sin(th), w = 3e4;
    for (size_t k = 0; k < 4; k++) {
        double dr = nd.x[2 * k] - rc, dz = nd.x[2 * k + 1] - zc;
        nd.x[2 * k] = rc + c * dr - s * dz;
        nd.x[2 * k + 1] = zc + s * dr + c * dz;
        nd.v[2 * k] = -w * (nd.x[2 * k + 1] - zc);
        nd.v[2 * k + 1] = w * (nd.x[2 * k] - rc);
    }
    pd_error err;
    PD_EXPECT(pd_fe_evaluate(fe, 0.0, &err) == PD_OK, "evaluate");
    double smax = max_stress(fe), fmax_n = max_force(fe, 4);
    pd_fe_destroy(fe);
    pd_mesh_free(&m);
    PD_EXPECT_NEAR(smax, 0, 1e-3, "stress after a 40 degree rigid rotation (Pa, E = 1 GPa)");
    PD_EXPECT_NEAR(fmax_n, 0, 1e-9, "nodal force of a rigidly rotating element (N/rad)");
}

PD_TEST(impact_fe, patch_radial_expansion_is_in_equilibrium)
{
    /* u_r = eps r: eps_rr = eps_tt, so sigma_rr = sigma_tt, and d(sigma_rr)/dr + (sigma_rr - sigma_tt)/r = 0:
     * the interior nodes of a rectangular patch (axis included) carry no net force */
    pd_mesh m;
    pd_error err;
    PD_EXPECT(pd_mesh_rect(4, 3, 0, 4e-3, 0, 3e-3, &m, &err) == PD_OK, "mesh");
    pd_fe_material mat = {PD_FE_NEO_HOOKE, 1000, 1e9, 0.3, NULL, 0, 0, 0};
    pd_fe *fe = NULL;
    PD_EXPECT(pd_fe_create(&m, &mat, NULL, &fe, &err) == PD_OK, "fe");
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    const double eps = 0.01;
    for (size_t k = 0; k < nd.n; k++)
        nd.x[2 * k] *= 1 + eps;
    PD_EXPECT(pd_fe_evaluate(fe, 0.0, &err) == PD_OK, "evaluate");
    double s[4], worst_diff = 0, sref = 0;
    for (size_t e = 0; e < pd_fe_n_elements(fe); e++) {
        pd_fe_element_stress(fe, e, s);
        worst_diff = fmax(worst_diff, fabs(s[0] - s[2]));
        sref = fmax(sref, fabs(s[0]));
    }
    double f[2], worst_f = 0;
    for (int j = 1; j < 3; j++)
        for (int i = 0; i < 4; i++) { /* interior rows, axis column included */
            pd_fe_node_force(fe, (size_t)(j * 5 + i), f);
            worst_f = fmax(worst_f, fmax(fabs(f[0]), fabs(f[1])));
        }
    /* force scale: stress x element face area per radian (r ~ 2 mm, h = 1 mm) */
    double fscale = sref * 2e-3 * 1e-3;
    pd_fe_destroy(fe);
    pd_mesh_free(&m);
    PD_EXPECT(sref > 1e6, "the expansion produced stress (%g Pa)", sref);
    PD_EXPECT_NEAR(worst_diff / sref, 0, 1e-12, "(sigma_rr - sigma_tt) / sigma_rr");
    PD_EXPECT_NEAR(worst_f / fscale, 0, 1e-10, "net force on interior nodes / (sigma h r)");
}

PD_TEST(impact_fe, elastic_rod_rebounds_from_rigid_wall)
{
    /* ANSYS VM265-like: a free rod (nu = 0: exact 1-D bar) hits a rigid wall at v; it stays in contact for 2L/c
     * and leaves with |v_out| = v_in. The wall is the contact sphere with a huge radius and no mobility. */
    const double L = 2e-3, a = 0.2e-3, v_in = 10, E = 200e9, rho = 7800;
    pd_mesh m;
    pd_error err;
    PD_EXPECT(pd_mesh_rect(4, 200, 0, a, 1e-12, L, &m, &err) == PD_OK, "mesh");
    pd_fe_material mat = {PD_FE_NEO_HOOKE, rho, E, 0.0, NULL, 0, 0, 0};
    /* bulk viscosity off: this test isolates the contact enforcement and the integrator (with the default
     * b1 = 0.06, b2 = 1.2 the plane wave front dissipates ~4 % of KE0; see docs/impact.md) */
    pd_fe_controls ctl;
    pd_fe_controls_defaults(&ctl);
    ctl.bulk_linear = getenv("PD_ROD_B1") ? atof(getenv("PD_ROD_B1")) : 0;
    ctl.bulk_quadratic = getenv("PD_ROD_B2") ? atof(getenv("PD_ROD_B2")) : 0;
    pd_fe *fe = NULL;
    PD_EXPECT(pd_fe_create(&m, &mat, &ctl, &fe, &err) == PD_OK, "fe");
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    for (size_t k = 0; k < nd.n; k++)
        nd.v[2 * k + 1] = -v_in;
    const double Rw = 1e5 * L;
    pd_sphere wall = {Rw, -Rw, 0, 0};
    double t_first = -1, t_last = -1, mtot = 0;
    for (size_t k = 0; k < nd.n; k++)
        mtot += nd.m[k];
    const double c = sqrt(E / rho), t_c = 2 * L / c;
    pd_fe_step_info info;
    pd_status rc = PD_OK;
    while (pd_fe_time_s(fe) < 1.6 * t_c) {
        rc = pd_fe_step(fe, &wall, 0.0, &info, &err);
        if (rc) break;
        if (info.contact_nodes) {
            if (t_first < 0) t_first = info.t_s - info.dt_s;
            t_last = info.t_s;
        }
    }
    double p = 0;
    for (size_t k = 0; k < nd.n; k++)
        p += nd.m[k] * nd.v[2 * k + 1];
    double v_out = p / mtot;
    pd_impact_energy en;
    pd_fe_energy(fe, NULL, &en);
    double ke0 = 2 * PI * 0.5 * mtot * v_in * v_in;
    pd_fe_destroy(fe);
    pd_mesh_free(&m);
    PD_EXPECT(rc == PD_OK, "run: %s", err.msg);
    pd_test_note(t,
                 "rod: v_out/v_in = %.5f, contact %.4g s (2L/c = %.4g s), drift %.2e of KE0; of KE0: rod KE %.4f "
                 "strain %.4f viscous %.4f hourglass %.4f contact %.4f",
                 v_out / v_in, t_last - t_first, t_c, fabs(en.total_j - ke0) / ke0, en.kinetic_substrate_j / ke0,
                 en.strain_j / ke0, en.viscous_j / ke0, en.artificial_j / ke0, en.contact_j / ke0);
    PD_EXPECT_NEAR(v_out / v_in, 1.0, 0.01, "|v_out| / v_in");
    PD_EXPECT_REL(t_last - t_first, t_c, 0.03, "contact time against 2L/c");
    PD_EXPECT_NEAR(fabs(en.total_j - ke0) / ke0, 0, 0.01, "total energy drift / KE0");
}

/* docs/impact.md: rigid steel sphere R = 10 um at 10 m/s on E = 3 GPa, nu = 0.4 */
PD_TEST(impact_fe, hertz_rigid_sphere_10_m_s)
{
    const double R = 10e-6, rho_p = 7800, V = 10, E = 3e9, nu = 0.4;
    pd_impact_input in;
    pd_impact_input_defaults(&in);
    in.particle_density_kg_m3 = rho_p;
    in.particle_diameter_m = 2 * R;
    in.velocity_m_s = V;
    in.substrate_density_kg_m3 = 1300;
    in.elastic_youngs_pa = E;
    in.elastic_poisson = nu;
    in.failure_strain = 0;
    in.friction = 0;
    in.mesh_h_radii = 1.0 / 40; /* ~10 elements across the contact radius a = 2.44 um */
    in.mesh_fine_radii = 0.4;
    pd_impact_result r;
    pd_error err;
    PD_EXPECT(pd_impact_run(&in, &r, &err) == PD_OK, "run: %s", err.msg);
    /* Hertz (Johnson 1985, 11.4) */
    double Es = E / (1 - nu * nu), m = 4.0 / 3.0 * PI * R * R * R * rho_p;
    double dmax = pow(15 * m * V * V / (16 * Es * sqrt(R)), 0.4);
    double fmax_n = 4.0 / 3.0 * Es * sqrt(R) * pow(dmax, 1.5);
    double tc = 2.868 * pow(m * m / (R * Es * Es * V), 0.2);
    pd_test_note(t,
                 "hertz: delta %.1f nm (%.1f), F %.3f mN (%.3f), t_c %.1f ns (%.1f), eta %.4f, drift %.2e, "
                 "%ld elements, %ld steps, %.2f s",
                 r.max_penetration_m * 1e9, dmax * 1e9, r.max_contact_force_n * 1e3, fmax_n * 1e3,
                 r.contact_time_s * 1e9, tc * 1e9, r.eta, r.energy_drift_frac, r.elements, r.steps, r.wall_time_s);
    PD_EXPECT_INT(r.end, PD_END_SEPARATED, "the sphere rebounds");
    PD_EXPECT_REL(r.max_penetration_m, dmax, 0.05, "max indentation");
    PD_EXPECT_REL(r.max_contact_force_n, fmax_n, 0.05, "max contact force");
    PD_EXPECT_REL(r.contact_time_s, tc, 0.05, "contact time");
    PD_EXPECT(r.eta >= 0 && r.eta < 0.03, "eta %.4f should be in [0, 0.03)", r.eta);
    PD_EXPECT_NEAR(r.energy_drift_frac, 0, 0.01, "total energy drift / KE0");
    pd_impact_result_free(&r);
}

/* the stiffness form of the hourglass control (off by default) must conserve energy as well */
PD_TEST(impact_fe, hertz_energy_balance_with_hourglass_stiffness)
{
    pd_impact_input in;
    pd_impact_input_defaults(&in);
    in.particle_density_kg_m3 = 7800;
    in.particle_diameter_m = 20e-6;
    in.velocity_m_s = 10;
    in.substrate_density_kg_m3 = 1300;
    in.elastic_youngs_pa = 3e9;
    in.elastic_poisson = 0.4;
    in.failure_strain = 0;
    in.friction = 0.25;
    in.mesh = PD_MESH_COARSE;
    pd_fe_controls ctl;
    pd_fe_controls_defaults(&ctl);
    ctl.hourglass_stiffness = 0.05;
    in.fe_controls = &ctl;
    pd_impact_result r;
    pd_error err;
    PD_EXPECT(pd_impact_run(&in, &r, &err) == PD_OK, "run: %s", err.msg);
    pd_test_note(
        t, "coarse Hertz, hourglass stiffness 0.05, friction 0.25: drift %.2e, artificial %.3g J, friction %.3g J",
        r.energy_drift_frac, r.energy_final.artificial_j, r.energy_final.friction_j);
    PD_EXPECT(r.energy_final.artificial_j >= 0, "artificial energy is not negative");
    PD_EXPECT(r.energy_final.friction_j >= 0, "friction dissipation is not negative");
    PD_EXPECT_NEAR(r.energy_drift_frac, 0, 0.01, "total energy drift / KE0");
    pd_impact_result_free(&r);
}

/* The kinematic contact conserves momentum: a free block (no fixed nodes) hit by the sphere, with friction,
 * keeps the total axial momentum of block + sphere (per radian) to round-off. */
PD_TEST(impact_fe, contact_conserves_momentum_with_friction)
{
    pd_mesh m;
    pd_error err;
    PD_EXPECT(pd_mesh_rect(12, 8, 0, 30e-6, -20e-6, 20e-6, &m, &err) == PD_OK, "mesh");
    pd_fe_material mat = {PD_FE_NEO_HOOKE, 1140, 3e9, 0.4, NULL, 0.8, 0, 0};
    pd_fe *fe = NULL;
    PD_EXPECT(pd_fe_create(&m, &mat, NULL, &fe, &err) == PD_OK, "fe");
    const double R = 10e-6, V = 200;
    pd_sphere s = {R, R, -V, 4.0 / 3.0 * PI * R * R * R * 8960 / (2 * PI)};
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    double p0 = s.mass_kg * s.v_m_s, worst = 0;
    long contacts = 0;
    pd_fe_step_info info;
    pd_status rc = PD_OK;
    for (int i = 0; i < 400 && !rc; i++) {
        rc = pd_fe_step(fe, &s, 0.25, &info, &err);
        contacts += info.contact_nodes > 0;
        double p = s.mass_kg * s.v_m_s;
        for (size_t k = 0; k < nd.n; k++)
            p += nd.m[k] * nd.v[2 * k + 1];
        worst = fmax(worst, fabs(p - p0) / fabs(p0));
    }
    pd_impact_energy en;
    pd_fe_energy(fe, &s, &en);
    pd_fe_destroy(fe);
    pd_mesh_free(&m);
    PD_EXPECT(rc == PD_OK, "run: %s", err.msg);
    PD_EXPECT(contacts > 100, "the sphere was in contact (%ld steps)", contacts);
    pd_test_note(t, "free block: max |p - p0| / p0 = %.2e over 400 steps; friction %.3g J, contact %.3g J", worst,
                 en.friction_j, en.contact_j);
    PD_EXPECT_NEAR(worst, 0, 1e-10, "relative change of the total axial momentum");
    PD_EXPECT(en.friction_j > 0, "friction dissipated energy");
    PD_EXPECT(en.contact_j >= 0, "the kinematic contact does not create energy");
}
