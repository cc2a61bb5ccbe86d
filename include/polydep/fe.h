/* fe.h — explicit axisymmetric finite elements: CAX4R-like one-point quads (docs/impact.md).
 *
 * Uniform-strain (Flanagan-Belytschko) gradient with the hoop row, true-volume (2 pi r) weighting stored per
 * radian, lumped mass rho r A / 4 per node, deformation gradient at the centroid with F_tt = r / R, stress from
 * F directly (no objective rate), linear + quadratic bulk viscosity (Abaqus b1 = 0.06, b2 = 1.2), combined
 * viscous + stiffness FB hourglass control, explicit central differences with the stable step from the current
 * wave speed, kinematic contact with an analytic rigid sphere (contact.h), element deletion at a von Mises
 * logarithmic strain. Everything inside is per radian and SI; the energies come out for the full ring. */
#ifndef PD_FE_H
#define PD_FE_H
#include <stddef.h>
#include "polydep/ale.h"
#include "polydep/contact.h"
#include "polydep/impact.h"
#include "polydep/mesh.h"
#include "polydep/status.h"
#include "polydep/tnm.h"

typedef struct pd_fe pd_fe;

typedef enum pd_fe_law {
    PD_FE_NEO_HOOKE, /* compressible neo-Hookean, sigma = mu/J (B - I) + lambda ln J / J I (Bonet & Wood) */
    PD_FE_TNM        /* Bergstrom's Three Network Model (tnm.h) */
} pd_fe_law;

typedef struct pd_fe_material {
    pd_fe_law law;
    double density_kg_m3;
    double youngs_pa, poisson; /* PD_FE_NEO_HOOKE: small-strain E and nu */
    const pd_tnm_params *tnm;  /* PD_FE_TNM */
    double failure_strain;     /* von Mises log strain for deletion; <= 0: no deletion */
    /* Regularised damage (docs/impact.md section 3, "Damage"): from the von Mises log strain damage_strain on, a
     * damage variable D in [0, 1] grows with the undamaged work per unit area of the element,
     * dD = sqrt(A_ref) J <sigma_bar : d> dt / (2 G_f); shear and tension are scaled by (1 - D), a compressive
     * mean stress is kept; the element stays in the mesh. <= 0: no damage (the default). */
    double damage_strain;
    double damage_energy_j_m2; /* G_f, the energy per unit area of a fully damaged band (> 0 when damage is on) */
} pd_fe_material;

typedef struct pd_fe_controls {
    double hourglass_viscous;   /* FB viscous coefficient (0.05) */
    double hourglass_stiffness; /* FB stiffness coefficient (0.05) */
    double bulk_linear;         /* b1 (0.06) */
    double bulk_quadratic;      /* b2 (1.2) */
    double dt_safety;           /* fraction of the element stable step (0.7) */
} pd_fe_controls;

void pd_fe_controls_defaults(pd_fe_controls *c);

/* The node arrays, owned by the model (x, v: 2 per node, r then z). Callers may set x and v before the first
 * step (initial velocities, prescribed motions in tests). */
typedef struct pd_fe_nodes {
    size_t n;
    double *x, *v;
    const double *m; /* lumped mass per radian */
    const unsigned char *bc;
} pd_fe_nodes;

typedef struct pd_fe_step_info {
    double t_s, dt_s;
    size_t contact_nodes;
    double sphere_force_n; /* full-ring contact force on the sphere along +z this step */
    double max_contact_radius_m;
} pd_fe_step_info;

pd_status pd_fe_create(const pd_mesh *mesh, const pd_fe_material *mat, const pd_fe_controls *ctl, pd_fe **out,
                       pd_error *err);
void pd_fe_destroy(pd_fe *fe);

void pd_fe_nodes_view(pd_fe *fe, pd_fe_nodes *nodes);

/* Run the element loop (stresses and forces) and the remap's per-element work on `threads` threads (1..16,
 * the caller's included; 1, the default: the caller's alone). Every element writes only its own results and
 * the nodal sums are taken in element order, so the run is bit-identical for any number of threads. */
pd_status pd_fe_set_threads(pd_fe *fe, int threads, pd_error *err);

/* Stresses, internal forces and the next stable step at the current x (velocities v at the half step, over the
 * step dt_s just taken; 0 at the start). Called by pd_fe_step; tests call it after setting x. */
pd_status pd_fe_evaluate(pd_fe *fe, double dt_s, pd_error *err);

/* One central-difference step; sphere may be NULL (no contact). */
pd_status pd_fe_step(pd_fe *fe, pd_sphere *sphere, double friction, pd_fe_step_info *info, pd_error *err);

/* Element e: alive flag and Cauchy stress of the material (rr, zz, tt, rz) in Pa. */
int pd_fe_element_alive(const pd_fe *fe, size_t e);
void pd_fe_element_stress(const pd_fe *fe, size_t e, double sigma_pa[4]);
/* Resultant nodal force (internal + hourglass + viscosity, per radian) of node k. */
void pd_fe_node_force(const pd_fe *fe, size_t k, double f_n[2]);

/* Energies of the full ring so far (sphere for its kinetic energy, may be NULL). */
void pd_fe_energy(const pd_fe *fe, const pd_sphere *sphere, pd_impact_energy *e);

double pd_fe_time_s(const pd_fe *fe);
size_t pd_fe_n_elements(const pd_fe *fe);
size_t pd_fe_eroded(const pd_fe *fe, size_t *distorted, double *eroded_volume_m3);

/* ALE (ale.h, docs/impact.md section 3): from the next step on, every ctl->every_n steps the interior nodes are
 * relaxed and mass, momentum and the material state are remapped conservatively. The state of an element is
 * carried as logarithmic stretches: h_C = ln(J^-2/3 F F^T) for the total deformation and, for the TNM,
 * h_N = ln(J^-2/3 Fe_N Fe_N^T) for networks A and B, plus mu_B, the dissipation per unit mass and the stress
 * (only for the energy integral of the next step), and with damage on D, the damage dissipation and the
 * undamaged part of the TNM dissipation per unit mass (D clipped to [0, 1]); after the remap the element is re-based on
 * its new geometry with F0 = J^1/3 exp(h_C / 2) and Fv_N = exp(-h_N / 2) exp(h_C / 2) (det Fv_N = 1). Element deletion
 * is off under ALE. The mesh must be structured (pd_mesh.nr, nz). ctl NULL: the defaults. */
pd_status pd_fe_set_ale(pd_fe *fe, const pd_ale_controls *ctl, pd_error *err);
/* Remaps done so far (those in which a node moved). */
long pd_fe_remaps(const pd_fe *fe);
/* Do one relaxation + remap now (tests; pd_fe_step calls it on its own). moved: nodes that moved (may be NULL).
 * x_target (2 per node) != NULL: move to these positions instead of relaxing (tests of the remap). */
pd_status pd_fe_remap(pd_fe *fe, const double *x_target, size_t *moved, pd_error *err);
/* Element mass of element e (per radian; remapped under ALE). */
double pd_fe_element_mass(const pd_fe *fe, size_t e);
/* A copy of the TNM state of element e (returns 0, *s untouched, for a non-TNM substrate). */
int pd_fe_element_tnm_state(const pd_fe *fe, size_t e, pd_tnm_state *s);
/* Damage D of element e (0 without damage); the number of fully damaged elements (D = 1). */
double pd_fe_element_damage(const pd_fe *fe, size_t e);
size_t pd_fe_damaged(const pd_fe *fe);
/* Total deformation gradient (9, row-major, axes r z theta) of element e at the current positions. */
void pd_fe_element_deformation(const pd_fe *fe, size_t e, double f9[9]);

#endif
