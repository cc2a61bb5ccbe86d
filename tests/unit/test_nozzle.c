/* test_nozzle.c — the nozzle model against closed forms (area-Mach relation, isentropic ratios, fully
 * expanded speeds, choked mass flow, Stokes and supersonic drag) and against the seed paper's range
 * (its 0.5-0.7 MPa air spray gave 200-400 m/s particles). include/polydep/nozzle.h. */
#include <math.h>
#include <string.h>
#include "harness.h"
#include "polydep/nozzle.h"

PD_TEST(nozzle, area_mach_relation)
{
    /* A/A* at M = 2, gamma = 1.4: (1/2) (1.8/1.2)^3 = 1.6875 exactly */
    PD_EXPECT_NEAR(pd_nozzle_area_ratio(2.0, 1.4), 1.6875, 1e-12, "A/A*(M=2)");
    PD_EXPECT_NEAR(pd_nozzle_area_ratio(1.0, 1.4), 1.0, 1e-12, "A/A*(M=1)");
    double m;
    pd_error e;
    PD_EXPECT(pd_nozzle_mach_from_area_ratio(1.6875, 1.4, 1, &m, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(m, 2.0, 1e-9, "supersonic branch");
    PD_EXPECT(pd_nozzle_mach_from_area_ratio(1.6875, 1.4, 0, &m, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(pd_nozzle_area_ratio(m, 1.4), 1.6875, 1e-9, "subsonic branch solves A/A*");
    PD_EXPECT(m > 0.37 && m < 0.375, "subsonic M for 1.6875: %g (tables: 0.372)", m);
    /* helium, M = 3: closed form with gamma = 1.667 */
    double g = 1.667, want = pow(2 / (g + 1) * (1 + 0.5 * (g - 1) * 9), (g + 1) / (2 * (g - 1))) / 3;
    PD_EXPECT(pd_nozzle_mach_from_area_ratio(want, g, 1, &m, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(m, 3.0, 1e-9, "helium M = 3");
    PD_EXPECT(pd_nozzle_mach_from_area_ratio(0.5, 1.4, 1, &m, &e) == PD_EINVAL, "A/A* < 1 taken");
}

PD_TEST(nozzle, isentropic_exit_state)
{
    /* a custom nozzle with A/A* = 1.6875: exit M = 2, T/T0 = 1/1.8, p/p0 = 1.8^-3.5 */
    pd_nozzle_input in;
    pd_nozzle_input_default(&in);
    memset(&in.geometry, 0, sizeof in.geometry);
    strcpy(in.geometry.name, "custom");
    in.geometry.throat_d_m = 2e-3;
    in.geometry.exit_d_m = 2e-3 * sqrt(1.6875);
    in.geometry.divergent_len_m = 0.1;
    in.p0_pa = 0.8e6;
    in.t0_k = 300;
    pd_nozzle_result r;
    pd_error e;
    PD_EXPECT(pd_nozzle_solve(&in, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(r.exit_mach, 2.0, 1e-7, "exit Mach");
    PD_EXPECT_REL(r.exit_temperature_k, 300 / 1.8, 1e-9, "T/T0 = 1/(1 + 0.2 M^2)");
    PD_EXPECT_REL(r.exit_pressure_pa, 0.8e6 * pow(1.8, -3.5), 1e-9, "p/p0 = (T/T0)^3.5");
    PD_EXPECT_REL(r.exit_velocity_m_s, 2 * sqrt(1.4 * 287.05 * 300 / 1.8), 1e-9, "u = M a");
    PD_EXPECT(r.warnings & PD_NOZ_WARN_CUSTOM, "custom geometry not flagged");
}

PD_TEST(nozzle, fully_expanded_air_speeds)
{
    /* research/coldspray.md 2.1 and issue 6: air from 20 C, 0.5 / 0.6 / 0.7 MPa -> 464 / 484 / 500 m/s */
    const double p[3] = {0.5e6, 0.6e6, 0.7e6}, u[3] = {464, 484, 500};
    for (int i = 0; i < 3; i++) {
        double got = pd_nozzle_expanded_velocity(PD_GAS_AIR, p[i], 293.15, 101325);
        pd_test_note(t, "air %.1f MPa 20 C: %.1f m/s (expected about %.0f)", p[i] * 1e-6, got, u[i]);
        PD_EXPECT_NEAR(got, u[i], 2.0, "fully expanded air speed");
    }
    /* the same through the solver's jet, and the choked mass flow of a 2.5 mm throat at 0.6 MPa (7.0 g/s) */
    pd_nozzle_input in;
    pd_nozzle_input_default(&in);
    in.p0_pa = 0.6e6;
    in.t0_k = 293.15;
    pd_nozzle_result r;
    pd_error e;
    PD_EXPECT(pd_nozzle_solve(&in, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(r.jet_velocity_m_s, 484, 2.0, "solver jet speed at 0.6 MPa");
    PD_EXPECT_NEAR(r.mass_flow_kg_s * 1e3, 6.95, 0.05, "choked mass flow, g/s");
    /* helium and nitrogen at 3 MPa, 300 C: 2102 and 859 m/s (research/coldspray.md 2.1 [C]) */
    PD_EXPECT_NEAR(pd_nozzle_expanded_velocity(PD_GAS_HELIUM, 3e6, 573.15, 101325), 2102, 10, "He");
    PD_EXPECT_NEAR(pd_nozzle_expanded_velocity(PD_GAS_NITROGEN, 3e6, 573.15, 101325), 859, 5, "N2");
}

PD_TEST(nozzle, drag_coefficient_limits)
{
    /* creeping flow: C_D Re / 24 -> 1 */
    double re = 1e-3;
    PD_EXPECT_NEAR(pd_nozzle_drag_coefficient(re, 1e-7, 1, 1.4) * re / 24, 1, 2e-3, "Stokes limit");
    /* subsonic sphere at Re = 1e4: standard drag curve about 0.4 */
    double cd = pd_nozzle_drag_coefficient(1e4, 0.2, 1, 1.4);
    PD_EXPECT(cd > 0.35 && cd < 0.55, "C_D(Re 1e4, M 0.2) = %g", cd);
    /* supersonic sphere, M = 2, Re = 1e5: about 1.0 */
    PD_EXPECT_NEAR(pd_nozzle_drag_coefficient(1e5, 2.0, 1, 1.4), 1.0, 0.05, "C_D(M 2)");
    /* the transonic bridge is continuous at both ends */
    double a = pd_nozzle_drag_coefficient(500, 0.999999, 1, 1.4);
    double b = pd_nozzle_drag_coefficient(500, 1.000001, 1, 1.4);
    PD_EXPECT_NEAR(a, b, 1e-4, "continuity at M = 1");
    a = pd_nozzle_drag_coefficient(500, 1.749999, 1, 1.4);
    b = pd_nozzle_drag_coefficient(500, 1.750001, 1, 1.4);
    PD_EXPECT_NEAR(a, b, 1e-4, "continuity at M = 1.75");
}

PD_TEST(nozzle, paper_velocity_range)
{
    /* The paper's LPCS: air 0.5-0.7 MPa, 25 C, 30 mm stand-off -> 200-400 m/s particles. Table 1
     * powders at their D10/D50/D90 through the generic low-pressure nozzle must land in that window
     * and rise with pressure. */
    const double p[3] = {0.5e6, 0.6e6, 0.7e6};
    const struct {
        const char *name;
        double rho, d[3];
    } pw[2] = {{"Sn", 7310, {1.5e-6, 6.5e-6, 15e-6}}, {"Cu", 8960, {22e-6, 32e-6, 41e-6}}};
    for (int k = 0; k < 2; k++)
        for (int j = 0; j < 3; j++) {
            double prev = 0;
            for (int i = 0; i < 3; i++) {
                pd_nozzle_input in;
                pd_nozzle_input_default(&in);
                in.p0_pa = p[i];
                in.particle_density_kg_m3 = pw[k].rho;
                in.particle_diameter_m = pw[k].d[j];
                pd_nozzle_result r;
                pd_error e;
                PD_EXPECT(pd_nozzle_solve(&in, &r, &e) == PD_OK, "%s", e.msg);
                if (j == 1 || k == 1)
                    pd_test_note(t, "%s %.1f um, %.1f MPa: exit %.0f m/s, impact %.0f m/s", pw[k].name,
                                 pw[k].d[j] * 1e6, p[i] * 1e-6, r.particle_exit_velocity_m_s, r.impact_velocity_m_s);
                if (pw[k].d[j] < 5e-6) { /* D10 of Sn: slowed by the stagnation layer, flagged */
                    PD_EXPECT(r.warnings & PD_NOZ_WARN_FINE_OR_LIGHT, "1.5 um not flagged");
                    continue;
                }
                PD_EXPECT(r.impact_velocity_m_s >= 200 && r.impact_velocity_m_s <= 400,
                          "%s %.1f um at %.1f MPa: %.0f m/s outside 200..400", pw[k].name, pw[k].d[j] * 1e6,
                          p[i] * 1e-6, r.impact_velocity_m_s);
                PD_EXPECT(r.impact_velocity_m_s > prev, "impact speed did not rise with pressure");
                prev = r.impact_velocity_m_s;
            }
        }
}

PD_TEST(nozzle, trends_and_warnings)
{
    pd_nozzle_input in;
    pd_nozzle_result r, r2;
    pd_error e;
    pd_nozzle_input_default(&in);
    PD_EXPECT(pd_nozzle_solve(&in, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_INT(r.warnings, 0, "paper-like settings raise no warning");
    /* denser or larger particles are slower; helium is faster */
    in.particle_density_kg_m3 = 19250;
    PD_EXPECT(pd_nozzle_solve(&in, &r2, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r2.impact_velocity_m_s < r.impact_velocity_m_s, "W not slower than Cu");
    in.particle_density_kg_m3 = 8960;
    in.gas = PD_GAS_HELIUM;
    PD_EXPECT(pd_nozzle_solve(&in, &r2, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r2.impact_velocity_m_s > r.impact_velocity_m_s + 100, "He not faster than air");
    /* high-pressure preset, N2 at 3 MPa 500 C: inside its range, much faster than LPCS */
    pd_nozzle_input_default(&in);
    PD_EXPECT(pd_nozzle_preset("generic-high-pressure", &in.geometry, &e) == PD_OK, "%s", e.msg);
    in.gas = PD_GAS_NITROGEN;
    in.p0_pa = 3e6;
    in.t0_k = 773.15;
    PD_EXPECT(pd_nozzle_solve(&in, &r2, &e) == PD_OK, "%s", e.msg);
    pd_test_note(t, "generic-high-pressure N2 3 MPa 500 C, Cu 30 um: %.0f m/s (warnings %#x)", r2.impact_velocity_m_s,
                 r2.warnings);
    PD_EXPECT(r2.impact_velocity_m_s > 500 && r2.impact_velocity_m_s < 900, "HPCS Cu: %g", r2.impact_velocity_m_s);
    PD_EXPECT(!(r2.warnings & (PD_NOZ_WARN_PRESSURE | PD_NOZ_WARN_TEMPERATURE)), "in range");
    /* outside the validated ranges: flags, never silence */
    pd_nozzle_input_default(&in);
    in.p0_pa = 2.0e6; /* low-pressure nozzle at 2 MPa: far under-expanded, above its range */
    in.particle_diameter_m = 3e-6;
    in.standoff_m = 0.1;
    PD_EXPECT(pd_nozzle_solve(&in, &r2, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r2.warnings & PD_NOZ_WARN_PRESSURE, "pressure range not flagged");
    PD_EXPECT(r2.warnings & PD_NOZ_WARN_UNDEREXPANDED, "under-expansion not flagged");
    PD_EXPECT(r2.warnings & PD_NOZ_WARN_FINE_OR_LIGHT, "fine particle not flagged");
    PD_EXPECT(r2.warnings & PD_NOZ_WARN_STANDOFF, "stand-off not flagged");
    PD_EXPECT(strlen(pd_nozzle_warning_str(PD_NOZ_WARN_STANDOFF)) > 10, "warning text");
    /* a high-pressure nozzle at low pressure: a shock inside */
    PD_EXPECT(pd_nozzle_preset("generic-high-pressure", &in.geometry, &e) == PD_OK, "%s", e.msg);
    in.p0_pa = 0.4e6;
    in.particle_diameter_m = 30e-6;
    in.standoff_m = 0.03;
    PD_EXPECT(pd_nozzle_solve(&in, &r2, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r2.warnings & PD_NOZ_WARN_SHOCK_INSIDE, "shock inside not flagged (pe %g)", r2.exit_pressure_pa);
    /* a sub-micron particle follows the stagnation flow (Stokes number << 1/4) and does not impact;
     * a 3 um one (Stokes number >> 1/4) does */
    pd_nozzle_input_default(&in);
    in.particle_density_kg_m3 = 2700;
    in.particle_diameter_m = 0.3e-6;
    PD_EXPECT(pd_nozzle_solve(&in, &r2, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r2.warnings & PD_NOZ_WARN_NO_IMPACT, "0.3 um Al not flagged, %g m/s", r2.impact_velocity_m_s);
    PD_EXPECT(r2.impact_velocity_m_s < 1, "0.3 um Al impact %g m/s", r2.impact_velocity_m_s);
    in.particle_diameter_m = 3e-6;
    PD_EXPECT(pd_nozzle_solve(&in, &r2, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(!(r2.warnings & PD_NOZ_WARN_NO_IMPACT) && r2.impact_velocity_m_s > 100, "3 um Al: %g m/s",
              r2.impact_velocity_m_s);
    /* errors a user can act on */
    in.p0_pa = 0.15e6;
    PD_EXPECT(pd_nozzle_solve(&in, &r2, &e) == PD_EINVAL && strstr(e.msg, "choke"), "no choke: %s", e.msg);
    pd_gas g;
    PD_EXPECT(pd_nozzle_gas_from_name("argon", &g, &e) == PD_EINVAL, "argon accepted");
    PD_EXPECT(pd_nozzle_preset("dymet", &in.geometry, &e) == PD_ENOTFOUND, "unknown preset");
}
