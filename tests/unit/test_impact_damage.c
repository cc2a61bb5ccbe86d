/* test_impact_damage.c — regularised damage under ALE (fe.h pd_fe_material.damage_strain, docs/impact.md
 * section 3 "Damage"): a band one element wide pulled apart takes the same energy per unit area whatever its
 * width (Hillerborg's regularisation); D stays in [0, 1] and its mass integral and the damage energy survive
 * remaps; an impact with damage on keeps its energy ledger closed. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "harness.h"
#include "polydep/ale.h"
#include "polydep/fe.h"
#include "polydep/impact.h"
#include "polydep/mesh.h"
#include "polydep/tnm.h"

#define BAND_WIDTH_M 2e-3
#define BAND_GF_J_M2 100.0
#define BAND_ONSET 0.005
#define BAND_E_PA 1e8

/* A block of nz rows x 2 n columns of square elements h = 1 mm / n over r in [0, 2 mm], neo-Hookean with
 * nu = 0, driven kinematically (positions and velocities set, then pd_fe_evaluate) in uniaxial strain:
 * z = Z + a(t) (Z + c Z^2 / (2 h)), r = R. c = 0: every row the same stretch. Stops when every element is fully
 * damaged or at a = a_end. */
static pd_fe *driven_block(int n, int nz, double c, double a_end, pd_error *err)
{
    const double h = 1e-3 / n;
    pd_mesh m;
    if (pd_mesh_rect(2 * n, nz, 0, BAND_WIDTH_M, 0, nz * h, &m, err)) return NULL;
    pd_fe_material mat = {PD_FE_NEO_HOOKE, 1000, BAND_E_PA, 0.0, NULL, 0, BAND_ONSET, BAND_GF_J_M2};
    pd_fe *fe = NULL;
    if (pd_fe_create(&m, &mat, NULL, &fe, err) || pd_fe_set_ale(fe, NULL, err)) {
        pd_fe_destroy(fe);
        pd_mesh_free(&m);
        return NULL;
    }
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    const double da = 2e-5, dt = 1e-6; /* a grows by 2e-5 per step: rate 20 / s */
    for (double a = da; a <= a_end + 1e-12; a += da) {
        for (size_t k = 0; k < nd.n; k++) {
            double Z = m.z_m[k], shape = Z + c * Z * Z / (2 * h);
            nd.x[2 * k + 1] = Z + a * shape;
            nd.v[2 * k + 1] = da / dt * shape;
        }
        if (pd_fe_evaluate(fe, dt, err)) {
            pd_fe_destroy(fe);
            fe = NULL;
            break;
        }
        if (pd_fe_damaged(fe) == pd_fe_n_elements(fe)) break;
    }
    pd_mesh_free(&m);
    return fe;
}

/* Hillerborg's point: a band one element wide, pulled apart, takes G_f per unit area whatever its width h. The
 * damage energy (sum of psi dD) is the softening's G_f plus the strain energy the band stored up to the onset,
 * psi_0 h (2.8 % of G_f at h = 1 mm, 0.9 % at 1/3 mm): per unit area both widths must give G_f + psi_0 h within
 * 0.1 %, and the two agree within 3 % (the regularised part, less psi_0 h, within 0.1 %). Without the element
 * length in the law the energy per unit area would scale with h (per unit volume it does: 3 times more in the
 * thin band). */
PD_TEST(impact_damage, damage_energy_per_area_does_not_depend_on_the_element_size)
{
    static const int levels[2] = {1, 3};
    double w[2] = {0, 0}, wg[2] = {0, 0};
    for (int i = 0; i < 2; i++) {
        pd_error err;
        pd_fe *fe = driven_block(levels[i], 1, 0, 2.0, &err);
        PD_EXPECT(fe != NULL, "band h = 1/%d mm: %s", levels[i], err.msg);
        if (!fe) return;
        pd_impact_energy e;
        pd_fe_energy(fe, NULL, &e);
        const double area = 3.141592653589793 * BAND_WIDTH_M * BAND_WIDTH_M, h = 1e-3 / levels[i];
        /* uniaxial strain, nu = 0: Mises log strain 2/3 ln(lambda); psi = mu/2 (lambda^2 - 1) - mu ln lambda */
        double lam = exp(1.5 * BAND_ONSET), mu = 0.5 * BAND_E_PA;
        double want = BAND_GF_J_M2 + h * (0.5 * mu * (lam * lam - 1) - mu * log(lam));
        w[i] = e.damage_j / area;
        wg[i] = w[i] - (want - BAND_GF_J_M2);
        pd_test_note(t,
                     "h = 1/%d mm: damage energy %.4f J/m2 (G_f + psi_0 h = %.4f), %zu of %zu elements at D = 1, "
                     "strain energy left %.2e J/m2",
                     levels[i], w[i], want, pd_fe_damaged(fe), pd_fe_n_elements(fe), e.strain_j / area);
        PD_EXPECT(pd_fe_damaged(fe) == pd_fe_n_elements(fe), "the band broke");
        PD_EXPECT_REL(w[i], want, 1e-3, "damage energy per unit area against G_f + psi_0 h");
        pd_fe_destroy(fe);
    }
    pd_test_note(t, "damage energy per unit area, h = 1/3 mm over h = 1 mm: %.4f (less psi_0 h: %.5f)", w[1] / w[0],
                 wg[1] / wg[0]);
    PD_EXPECT_NEAR(w[1] / w[0], 1, 0.03, "damage energy per unit area on h = 1/3 mm over h = 1 mm");
    PD_EXPECT_NEAR(wg[1] / wg[0], 1, 1e-3, "softening energy per unit area on h = 1/3 mm over h = 1 mm");
}

/* A block stretched more at the top than at the bottom (D from 0 to 1 over the rows): 20 remaps of random
 * interior moves up to 0.2 h keep D in [0, 1] with no new maximum (the limiter makes none; the clip is a
 * backstop) and conserve the mass integral of D and the damage energy to round-off. */
PD_TEST(impact_damage, damage_is_bounded_and_survives_remaps)
{
    pd_error err;
    pd_fe *fe = driven_block(1, 6, 1.0, 0.009, &err);
    PD_EXPECT(fe != NULL, "block: %s", err.msg);
    if (!fe) return;
    pd_impact_energy e0, e1;
    pd_fe_energy(fe, NULL, &e0);
    size_t ne = pd_fe_n_elements(fe);
    double md0 = 0, md1 = 0, dmax0 = 0, dmin0 = 1;
    for (size_t k = 0; k < ne; k++) {
        md0 += pd_fe_element_mass(fe, k) * pd_fe_element_damage(fe, k);
        dmax0 = fmax(dmax0, pd_fe_element_damage(fe, k));
        dmin0 = fmin(dmin0, pd_fe_element_damage(fe, k));
    }
    pd_fe_nodes nd;
    pd_fe_nodes_view(fe, &nd);
    double *xt = malloc(2 * nd.n * sizeof *xt);
    PD_EXPECT(xt != NULL, "memory");
    if (!xt) {
        pd_fe_destroy(fe);
        return;
    }
    unsigned seed = 11;
    const int nr = 3, nz = 7;
    for (int pass = 0; pass < 20; pass++) {
        memcpy(xt, nd.x, 2 * nd.n * sizeof *xt);
        for (int j = 1; j + 1 < nz; j++)
            for (int i = 1; i + 1 < nr; i++) {
                size_t k = (size_t)(j * nr + i);
                seed = seed * 1103515245u + 12345u;
                xt[2 * k] += 0.2e-3 * ((double)((seed >> 8) & 0xffff) / 65536.0 - 0.5);
                seed = seed * 1103515245u + 12345u;
                xt[2 * k + 1] += 0.2e-3 * ((double)((seed >> 8) & 0xffff) / 65536.0 - 0.5);
            }
        PD_EXPECT(pd_fe_remap(fe, xt, NULL, &err) == PD_OK, "remap: %s", err.msg);
    }
    double dmin = 1, dmax = 0;
    for (size_t k = 0; k < ne; k++) {
        double d = pd_fe_element_damage(fe, k);
        dmin = fmin(dmin, d);
        dmax = fmax(dmax, d);
        md1 += pd_fe_element_mass(fe, k) * d;
    }
    pd_fe_energy(fe, NULL, &e1);
    pd_test_note(t,
                 "before: D in [%.3g, %.4f]; after 20 remaps: D in [%.3g, %.4f], mass x D %.6e -> %.6e, damage "
                 "energy %.6e -> %.6e J",
                 dmin0, dmax0, dmin, dmax, md0, md1, e0.damage_j, e1.damage_j);
    free(xt);
    pd_fe_destroy(fe);
    PD_EXPECT(dmin0 < 0.5 * dmax0 && dmax0 > 0.5, "the block has a damage gradient (D %g .. %g)", dmin0, dmax0);
    PD_EXPECT(dmin >= 0 && dmax <= dmax0, "D stays in [0, max before] (got %g .. %g)", dmin, dmax);
    PD_EXPECT_NEAR((md1 - md0) / md0, 0, 1e-12, "relative change of the mass integral of D");
    PD_EXPECT_NEAR((e1.damage_j - e0.damage_j) / e0.damage_j, 0, 1e-12, "relative change of the damage energy");
}

/* Cu 30 um at 300 m/s on PA6 (coarse, ALE): the default input has no damage (damage_j 0, D 0 everywhere);
 * with damage from a Mises strain of 0.5 (G_f the default) elements soften but stay, the run ends honestly and
 * the energy ledger, the damage term included, closes within 0.5 % of KE0. */
PD_TEST(impact_damage, impact_with_damage_keeps_the_ledger_closed)
{
    pd_tnm_params p;
    pd_tnm_params_pa6_provisional(&p);
    pd_impact_input in;
    pd_impact_input_defaults(&in);
    in.particle_density_kg_m3 = 8960;
    in.particle_diameter_m = 30e-6;
    in.velocity_m_s = 300;
    in.tnm = &p;
    in.substrate_density_kg_m3 = 1140;
    in.mesh = PD_MESH_COARSE;
    PD_EXPECT_NEAR(in.damage_strain, 0, 0, "no damage by default");
    pd_impact_result r0, r1;
    pd_error err;
    PD_EXPECT(pd_impact_run(&in, &r0, &err) == PD_OK, "run without damage: %s", err.msg);
    in.damage_strain = 0.5;
    PD_EXPECT(pd_impact_run(&in, &r1, &err) == PD_OK, "run with damage: %s", err.msg);
    const double ke0 = 0.5 * 8960 * 4.0 / 3.0 * 3.141592653589793 * pow(15e-6, 3) * 300 * 300;
    pd_test_note(t,
                 "no damage: eta %.4f; damage at 0.5, G_f %.0f J/m2: eta %.4f (%s), damage energy %.3e KE0, max D "
                 "%.3f, %ld at D = 1, drift %.2e",
                 r0.eta, in.damage_energy_j_m2, r1.eta, pd_impact_end_str(r1.end), r1.energy_final.damage_j / ke0,
                 r1.max_damage, r1.damaged_elements, r1.energy_drift_frac);
    PD_EXPECT(r0.energy_final.damage_j == 0 && r0.max_damage == 0, "no damage unless asked for");
    PD_EXPECT(r1.energy_final.damage_j > 0 && r1.max_damage > 0 && r1.max_damage <= 1, "damage grew, D <= 1");
    PD_EXPECT(r1.eroded_elements == 0, "no element deleted under ALE");
    PD_EXPECT(r1.end == PD_END_SEPARATED || r1.end == PD_END_EMBEDDED, "an honest end (%s)", pd_impact_end_str(r1.end));
    PD_EXPECT(r1.energy_drift_frac < 0.005, "energy drift / KE0 < 0.5 %% with damage (got %.2e)", r1.energy_drift_frac);
    pd_impact_result_free(&r0);
    pd_impact_result_free(&r1);
}
