/* nozzle.h — from spray settings to particle impact velocity: quasi-1-D isentropic flow of a perfect gas
 * through a conical de Laval nozzle, a particle accelerated by drag (Henderson 1976) and integrated
 * with GSL's ODE solvers (gsl_odeiv2), then a free jet and a stagnation layer over the stand-off.
 * research/coldspray.md sections 2.1-2.3; docs/coverage.md section "Nozzle".
 *
 * The presets are GENERIC: "generic-low-pressure" (2.5 -> 3.0 mm, 100 mm divergent, air 0.4-1.0 MPa,
 * like the paper's Rus Sonic class of machine) and "generic-high-pressure" (2.0 -> 4.5 mm, 150 mm,
 * N2/He 1.5-5 MPa). They are not any vendor's drawing; give the real geometry when you have it.
 * Pressures are ABSOLUTE stagnation pressures. Units SI. Re-entrant, no global state. */
#ifndef PD_NOZZLE_H
#define PD_NOZZLE_H
#include "polydep/status.h"

typedef enum pd_gas { PD_GAS_AIR = 0, PD_GAS_NITROGEN, PD_GAS_HELIUM } pd_gas;

/* "air", "nitrogen" (or "n2"), "helium" (or "he"). */
pd_status pd_nozzle_gas_from_name(const char *name, pd_gas *gas, pd_error *err);
const char *pd_nozzle_gas_name(pd_gas gas);
/* Ratio of specific heats and specific gas constant (research/coldspray.md section 2.1). */
void pd_nozzle_gas_constants(pd_gas gas, double *gamma, double *r_j_kg_k);

typedef struct pd_nozzle_geometry {
    char name[32]; /* preset name, or "custom" */
    double throat_d_m;
    double exit_d_m; /* >= throat_d_m; the divergent section is a straight cone */
    double divergent_len_m;
    /* Range in which the preset's answers were checked; outside it a warning is set. */
    double p0_min_pa, p0_max_pa;
    double t0_max_k;
} pd_nozzle_geometry;

/* "generic-low-pressure" or "generic-high-pressure". */
pd_status pd_nozzle_preset(const char *name, pd_nozzle_geometry *g, pd_error *err);

typedef struct pd_nozzle_input {
    pd_gas gas;
    double p0_pa;      /* inlet stagnation pressure, absolute */
    double t0_k;       /* inlet stagnation temperature */
    double ambient_pa; /* 101325 */
    pd_nozzle_geometry geometry;
    double standoff_m; /* nozzle exit to substrate, 30 mm in the paper */
    double particle_density_kg_m3;
    double particle_diameter_m;
    double injection_velocity_m_s; /* particle speed at the throat, 30 m/s by default */
} pd_nozzle_input;

/* Defaults: air, 0.7 MPa, 25 C, 1 atm, generic-low-pressure, 30 mm, Cu 8960 kg/m3, 30 um, 30 m/s. */
void pd_nozzle_input_default(pd_nozzle_input *in);

/* Warning flags (bit set); pd_nozzle_warning_str gives the sentence. */
#define PD_NOZ_WARN_PRESSURE 0x1u       /* p0 outside the preset's checked range */
#define PD_NOZ_WARN_TEMPERATURE 0x2u    /* t0 above the preset's checked range or below 0 C */
#define PD_NOZ_WARN_CUSTOM 0x4u         /* custom geometry: nothing checked against data */
#define PD_NOZ_WARN_OVEREXPANDED 0x8u   /* exit pressure below half the ambient: exit shocks */
#define PD_NOZ_WARN_SHOCK_INSIDE 0x10u  /* a normal shock would stand inside the nozzle */
#define PD_NOZ_WARN_UNDEREXPANDED 0x20u /* exit pressure above twice the ambient */
#define PD_NOZ_WARN_FINE_OR_LIGHT 0x40u /* d < 10 um or rho < 3 g/cm3: stand-off model weak */
#define PD_NOZ_WARN_PARTICLE 0x80u      /* d outside 5..100 um or rho outside 1..20 g/cm3 */
#define PD_NOZ_WARN_STANDOFF 0x100u     /* stand-off outside 10..60 mm */
#define PD_NOZ_WARN_NO_IMPACT 0x200u    /* swept aside in front of the wall: impact velocity 0 */
#define PD_NOZ_WARN_COUNT 10
const char *pd_nozzle_warning_str(unsigned flag);

typedef struct pd_nozzle_result {
    double mass_flow_kg_s;                                                     /* choked gas mass flow */
    double exit_mach, exit_velocity_m_s, exit_pressure_pa, exit_temperature_k; /* isentropic */
    double jet_velocity_m_s; /* fully expanded to ambient, the free-jet core */
    double jet_mach;
    double particle_exit_velocity_m_s; /* at the nozzle exit plane */
    double impact_velocity_m_s;        /* at the substrate, after the stand-off */
    double core_length_m;              /* free-jet potential core */
    double shock_layer_m;              /* stagnation layer in front of the substrate */
    unsigned warnings;                 /* PD_NOZ_WARN_* */
} pd_nozzle_result;

pd_status pd_nozzle_solve(const pd_nozzle_input *in, pd_nozzle_result *out, pd_error *err);

/* Closed-form pieces, public for tests and for callers that need only the gas. */
/* A/A* = (1/M) [(2/(g+1)) (1 + (g-1)/2 M^2)]^((g+1)/(2(g-1))) */
double pd_nozzle_area_ratio(double mach, double gamma);
/* Inverse of the above on the supersonic (supersonic != 0) or subsonic branch; ratio >= 1. */
pd_status pd_nozzle_mach_from_area_ratio(double ratio, double gamma, int supersonic, double *mach, pd_error *err);
/* Fully expanded speed u = sqrt(2 g/(g-1) R T0 (1 - (pa/p0)^((g-1)/g))). */
double pd_nozzle_expanded_velocity(pd_gas gas, double p0_pa, double t0_k, double ambient_pa);
/* Henderson (1976) sphere drag coefficient from relative Re, relative Mach, T_particle/T_gas, gamma. */
double pd_nozzle_drag_coefficient(double re, double mach, double tp_over_t, double gamma);

#endif
