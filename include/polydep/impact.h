/* impact.h — one rigid sphere hitting a polymer block: axisymmetric explicit FE (docs/impact.md),
 * TNM substrate (tnm.h), eta = (Vin^2 - Vr^2) / Vin^2 (the seed paper's Eq. 4).
 *
 * CONTRACT (the server and the CLI are written against it; the owner of solver/impact.c may add fields
 * but keeps these names and meanings). Units SI. Re-entrant: no global state; several impacts may run
 * at once in different threads. */
#ifndef PD_IMPACT_H
#define PD_IMPACT_H
#include <stddef.h>
#include "polydep/status.h"
#include "polydep/tnm.h"

typedef enum pd_mesh_level { PD_MESH_COARSE, PD_MESH_STANDARD, PD_MESH_FINE } pd_mesh_level;

typedef enum pd_impact_end {
    PD_END_SEPARATED,  /* the particle left the surface and moves away */
    PD_END_EMBEDDED,   /* the particle came to rest in the substrate (also: at the time limit with less than 1 % of
                        * its kinetic energy left and not moving out) */
    PD_END_TIME_LIMIT, /* time limit reached while still in contact and moving out: eta from v_z, an upper bound */
    PD_END_PERFORATED, /* the sphere came within one radius of the block's bottom: no eta (NaN); deepen the block */
    PD_END_UNFINISHED  /* time limit reached while still moving into the substrate: no eta (NaN) */
} pd_impact_end;

/* How the substrate mesh follows the material (docs/impact.md sections 3, 4). */
typedef enum pd_impact_method {
    PD_METHOD_ALE = 0,    /* default: Lagrangian steps + mesh relaxation + conservative remap, no element deletion
                           * (failure_strain unused), stiffness hourglass control (docs/impact.md section 3) */
    PD_METHOD_EROSION = 1 /* the seed paper's: Lagrangian mesh, elements deleted at failure_strain, 5 R block */
} pd_impact_method;

typedef struct pd_impact_input {
    double particle_density_kg_m3;
    double particle_diameter_m;
    double velocity_m_s;      /* impact velocity, normal to the surface */
    const pd_tnm_params *tnm; /* substrate TNM set; NULL: linear-elastic substrate (verification) */
    double substrate_density_kg_m3;
    double elastic_youngs_pa;        /* used only when tnm == NULL */
    double elastic_poisson;          /* used only when tnm == NULL */
    double failure_strain;           /* von Mises log strain for element deletion (1.0); <= 0: none */
    double friction;                 /* Coulomb coefficient (0.25) */
    double width_radii, depth_radii; /* substrate size in particle radii (5; depth 0: automatic, see below) */
    double time_limit_d_over_v;      /* simulated time limit in units of diameter / velocity */
    pd_mesh_level mesh;
    double mesh_h_radii;                      /* > 0: element size under the contact in radii, overrides mesh's */
    double mesh_fine_radii;                   /* > 0: extent of the uniform fine zone in radii (1.5) */
    const struct pd_fe_controls *fe_controls; /* NULL: the defaults of fe.h (hourglass, bulk viscosity, dt); under
                                               * ALE with the hourglass stiffness 0.05 switched on */
    pd_impact_method method;                  /* PD_METHOD_ALE (0, the default) or PD_METHOD_EROSION */
    const struct pd_ale_controls *ale; /* NULL: the defaults of ale.h and a zone of 4 R x (4 R + depth estimate) */
    int keep_history;                  /* 1: fill pd_impact_result.history and .crater_r_m / .crater_z_m */
    /* Called now and then with the fraction of the time limit done; non-zero return cancels the run
     * (pd_impact_run returns PD_ECANCELED). May be NULL. */
    int (*progress)(void *ctx, double fraction);
    void *progress_ctx;
} pd_impact_input;

/* Energies of the whole (360 degree) model, in J, at time t_s. Like Abaqus ALLKE, ALLSE, ALLPD, ALLAE,
 * ALLVD, ALLFD, ETOTAL (docs/impact.md). Deleted elements keep their share. */
typedef struct pd_impact_energy {
    double t_s;
    double kinetic_particle_j;
    double kinetic_substrate_j;
    double strain_j;     /* recoverable elastic energy */
    double plastic_j;    /* viscoplastic dissipation */
    double artificial_j; /* hourglass control */
    double viscous_j;    /* bulk viscosity */
    double friction_j;
    double contact_j; /* work of the contact enforcement not counted above (penalty storage) */
    double total_j;   /* kinetic + internal + viscous + friction + contact + remap; constant ideally */
    double remap_j;   /* ALE: kinetic and strain energy lost in the remaps, -(dKE + dPsi) summed */
} pd_impact_energy;

typedef struct pd_impact_result {
    double eta;                  /* (Vin^2 - Vr^2) / Vin^2 */
    double rebound_velocity_m_s; /* magnitude of the particle's velocity away from the surface, 0 if embedded */
    pd_impact_end end;
    double max_penetration_m;
    double crater_radius_m;
    double eroded_volume_m3;
    double contact_time_s;
    double wall_time_s;
    long steps;
    long nodes, elements, eroded_elements;
    pd_impact_energy energy_final;
    double energy_drift_frac;        /* max |total - total_0| / initial kinetic energy */
    double artificial_over_internal; /* artificial / (strain + plastic + artificial) at the end */
    pd_impact_energy *history;       /* keep_history: n_history samples, else NULL */
    size_t n_history;
    /* added by the solver owner */
    double max_contact_force_n; /* full-ring contact force on the sphere, maximum of a short running mean */
    long distorted_elements;    /* of eroded_elements: deleted because they inverted, not by the strain */
    double h_contact_m;         /* element size under the contact (the fidelity level) */
    double dt_min_s;            /* smallest stable step taken */
    pd_impact_method method;
    long remaps;               /* ALE remaps done */
    double remap_over_ke0;     /* ALE: energy_final.remap_j / initial kinetic energy */
    double final_velocity_m_s; /* the sphere's v_z at the end (negative: still moving into the block) */
    double depth_radii;        /* block depth used (the default grows with the expected penetration) */
    /* keep_history: the final crater profile, the substrate's top-surface nodes (the row z = 0 of the
     * reference mesh) at their positions at the end, from the axis outwards: n_crater (r, z) pairs in m, z <= 0
     * into the block (an eroded element's nodes stay where they were left). Else NULL, 0. */
    double *crater_r_m, *crater_z_m;
    size_t n_crater;
} pd_impact_result;

/* The paper's defaults: friction 0.25, failure strain 1.0, 5R x 5R, standard mesh. */
void pd_impact_input_defaults(pd_impact_input *in);

pd_status pd_impact_run(const pd_impact_input *in, pd_impact_result *out, pd_error *err);

/* The depth of the crater the input is expected to make, in particle radii (fitted to ALE runs of Cu on the
 * PA6 set: 4.4e-5 V sqrt(rho_p) in SI, within 10 % at 200-400 m/s), and the block depth used when depth_radii
 * is 0: erosion 5 (the paper's block); ALE max(5, 3 + that), so that 3 R of substrate stay under the crater. */
double pd_impact_expected_penetration_radii(const pd_impact_input *in);
double pd_impact_default_depth_radii(const pd_impact_input *in);

void pd_impact_result_free(pd_impact_result *r);

const char *pd_impact_end_str(pd_impact_end e); /* "separated" "embedded" "time_limit" "perforated" "unfinished" */
const char *pd_impact_method_str(pd_impact_method m); /* "ale", "erosion" */
pd_status pd_impact_method_parse(const char *s, pd_impact_method *out);
const char *pd_mesh_level_str(pd_mesh_level m); /* "coarse", "standard", "fine" */
pd_status pd_mesh_level_parse(const char *s, pd_mesh_level *out);

#endif
