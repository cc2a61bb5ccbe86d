/* contact.h — analytic rigid sphere against the nodes of an axisymmetric mesh (research/fe.md 2.2, 2.3).
 *
 * Enforcement: kinematic predictor/corrector (Abaqus contact-pair "hard" contact). After the explicit
 * predictor, every candidate node inside the sphere is moved back onto its surface along the normal and the
 * sphere's one degree of freedom (z) takes the opposite momentum, so no penetration remains and momentum is
 * conserved. Each node's normal impact is perfectly plastic, so the enforcement dissipates a little energy
 * (mesh dependent, shrinking with the nodal mass); the caller books it from the forces returned here.
 * Coulomb friction: the tangential impulse that would stop relative slip, capped at mu times the normal
 * impulse (stick / slip). Everything is per radian (masses, forces), SI units. */
#ifndef PD_CONTACT_H
#define PD_CONTACT_H
#include <stddef.h>
#include "polydep/status.h"

typedef struct pd_sphere {
    double radius_m;
    double z_m;     /* centre on the axis */
    double v_m_s;   /* velocity along z */
    double mass_kg; /* per radian: full mass / (2 pi); <= 0 means fixed (a rigid wall) */
} pd_sphere;

typedef struct pd_contact_nodes {
    size_t n;
    double *x;                      /* 2n: r, z (the predicted positions, corrected in place) */
    double *v;                      /* 2n: velocities at the half step (corrected in place) */
    const double *m;                /* n lumped masses per radian */
    const unsigned char *candidate; /* n: 1 if the node may touch the sphere */
    const unsigned char *bc;        /* n: PD_MESH_FIX_R / PD_MESH_FIX_Z bits */
} pd_contact_nodes;

/* The corrections of one step as impulses (kg m/s per radian): node k = idx[i] received normal impulse
 * (jn_r[i], jn_z[i]) and tangential impulse (jt_r[i], jt_z[i]); the sphere received sphere_jn, sphere_jt
 * along z. Capacity n. */
typedef struct pd_contact_out {
    size_t count;
    int *idx;
    double *jn_r, *jn_z, *jt_r, *jt_z;
    double sphere_jn, sphere_jt;
    double max_contact_radius_m; /* largest r of a node in contact this step */
} pd_contact_out;

pd_status pd_contact_out_alloc(pd_contact_out *o, size_t n, pd_error *err);
void pd_contact_out_free(pd_contact_out *o);

/* Correct positions and velocities of nodes and sphere after the predictor over dt_s (the step just taken).
 * The sphere must already be advanced by the predictor too. friction: Coulomb coefficient. */
void pd_contact_enforce(pd_sphere *s, pd_contact_nodes *nodes, double friction, double dt_s, pd_contact_out *o);

#endif
