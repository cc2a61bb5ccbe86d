/* fe.c — explicit axisymmetric one-point quads with hourglass control, bulk viscosity, erosion and energy
 * accounting (fe.h; docs/impact.md; Belytschko, Liu & Moran 2000; Flanagan & Belytschko, IJNME 17 (1981) 679).
 * Per radian inside; x 2 pi for full-ring output. */
#include "polydep/fe.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "polydep/team.h"

#define PD_TWO_PI 6.283185307179586
#define PD_FE_C_EVERY 4
#define PD_FE_DT_FLOOR 0.1
#define PD_FE_LOCK_FRACTION 0.97
#define PD_FE_DMG 3    /* damage state per element */
#define PD_FE_CHUNK 32 /* elements per chunk of the element loop on a team (team.h) */

typedef struct fe_elem {
    int n[4];
    double dn0[8];   /* reference dN/dR (0..3) and dN/dZ (4..7) at the centroid */
    double r0, vol0; /* reference centroid radius, reference volume per radian (r0 * A0) */
    double sig[4];   /* material Cauchy stress rr, zz, tt, rz */
    double q[2];     /* hourglass mode displacement (stiffness part) */
    double ks;       /* hourglass stiffness, fixed at the first evaluation (a constant spring conserves) */
    double c;        /* P-wave speed, refreshed every PD_FE_C_EVERY steps for the TNM (it costs 13 % of a step) */
    double c0;       /* the first one */
    double f0[5];    /* ALE: deformation at the last re-basing (rr, rz, zr, zz, tt); F = F_rel F0 */
    unsigned char alive, rebased;
} fe_elem;

struct pd_fe {
    pd_fe_material mat;
    pd_fe_controls ctl;
    double lambda_pa, mu_pa; /* neo-Hooke */
    size_t nn, ne;
    double *x, *v, *v_old, *m, *f, *fhg, *fbv, *x0;
    unsigned char *bc, *cand;
    fe_elem *el;
    pd_tnm_state *tnm_state;
    pd_contact_out co;
    double t_s, dt_prev, dt_next;
    double dt_floor; /* element step below which an element counts as collapsed (set at the start) */
    long steps;
    /* energies per radian */
    double e_mat, e_hg, e_bv, e_cn, e_ct;
    size_t eroded, distorted;
    double eroded_vol;
    /* ALE (pd_fe_set_ale) */
    int ale_on;
    pd_ale_controls ale;
    pd_ale_grid grid;
    long remaps;
    double e_ale; /* remap energy booked (per radian): -(dKE + dPsi) of every remap */
    double *ale_w, *xn, *m_old, *flux_r, *flux_z, *emass, *q, *psi, *size_ref;
    unsigned char *movable, *active;
    /* damage (pd_fe_material.damage_strain > 0): PD_FE_DMG per element, D, the damage dissipation sum psi dD and
     * the part D dW_p of the TNM dissipation that the damaged stress did not do (both J per m3 of reference) */
    double *dmg;
    /* the element loop: per-element outputs of one evaluation (elem_evaluate), gathered per node through
     * n2e (4 e + i of each element e around node k, ascending in e, from n2e_start[k]) */
    double *eo_f, *eo_bv, *eo_hg, *eo_work, *eo_dt; /* 8, 8, 8, 1, 1 per element */
    unsigned char *eo_kind;
    unsigned *n2e_start, *n2e;
    double *im, *keep; /* per degree of freedom (2 per node): 1 / m (refreshed when m changes); 1, 0 where fixed */
    pd_team *team;     /* NULL: the caller's thread alone (pd_fe_set_threads) */
};

static double free_energy_j_m3(const pd_fe *fe, size_t e, const double f9[9]);

void pd_fe_controls_defaults(pd_fe_controls *c)
{
    c->hourglass_viscous = 0.05;
    c->hourglass_stiffness = 0.0; /* off: see docs/impact.md (mesh convergence with deletion) */
    c->bulk_linear = 0.06;
    c->bulk_quadratic = 1.2;
    c->dt_safety = 0.8;
}

void pd_fe_destroy(pd_fe *fe)
{
    if (!fe) return;
    free(fe->x);
    free(fe->el);
    free(fe->tnm_state);
    free(fe->bc);
    free(fe->ale_w);
    free(fe->q);
    free(fe->movable);
    free(fe->dmg);
    free(fe->eo_f);
    free(fe->eo_kind);
    free(fe->n2e_start);
    pd_team_destroy(fe->team);
    pd_contact_out_free(&fe->co);
    free(fe);
}

/* im = 1 / m per degree of freedom; keep 0 where it is fixed, else 1 */
static void inverse_mass(pd_fe *fe)
{
    for (size_t k = 0; k < fe->nn; k++) {
        fe->im[2 * k] = fe->im[2 * k + 1] = 1.0 / fe->m[k];
        fe->keep[2 * k] = (fe->bc[k] & PD_MESH_FIX_R) ? 0.0 : 1.0;
        fe->keep[2 * k + 1] = (fe->bc[k] & PD_MESH_FIX_Z) ? 0.0 : 1.0;
    }
}

pd_status pd_fe_create(const pd_mesh *mesh, const pd_fe_material *mat, const pd_fe_controls *ctl, pd_fe **out,
                       pd_error *err)
{
    *out = NULL;
    if (!(mat->density_kg_m3 > 0)) return pd_fail(err, PD_EINVAL, "fe: substrate density must be > 0");
    if (mat->law == PD_FE_NEO_HOOKE && (!(mat->youngs_pa > 0) || !(mat->poisson > -1) || !(mat->poisson < 0.5)))
        return pd_fail(err, PD_EINVAL, "fe: elastic substrate needs E > 0 and -1 < nu < 0.5 (got %g Pa, %g)",
                       mat->youngs_pa, mat->poisson);
    if (mat->law == PD_FE_TNM) {
        if (!mat->tnm) return pd_fail(err, PD_EINVAL, "fe: TNM substrate without parameters");
        pd_status rc = pd_tnm_params_check(mat->tnm, err);
        if (rc) return rc;
    }
    if (!isfinite(mat->damage_strain) || (mat->damage_strain > 0 && !(mat->damage_energy_j_m2 > 0)))
        return pd_fail(err, PD_EINVAL,
                       "fe: damage needs a finite onset strain and a fracture energy G_f > 0 J/m2 (got %g, %g)",
                       mat->damage_strain, mat->damage_energy_j_m2);
    if (mesh->n_nodes == 0 || mesh->n_elems == 0) return pd_fail(err, PD_EINVAL, "fe: empty mesh");
    pd_fe *fe = calloc(1, sizeof *fe);
    if (!fe) return pd_fail(err, PD_ENOMEM, "fe: out of memory");
    fe->mat = *mat;
    if (ctl)
        fe->ctl = *ctl;
    else
        pd_fe_controls_defaults(&fe->ctl);
    size_t nn = mesh->n_nodes, ne = mesh->n_elems;
    fe->nn = nn;
    fe->ne = ne;
    fe->grid.nr = mesh->nr;
    fe->grid.nz = mesh->nz;
    fe->x = calloc(19 * nn, sizeof(double)); /* x v v_old f fhg fbv (2 each), x0 (2), m, im keep (2 each) */
    fe->el = calloc(ne, sizeof *fe->el);
    fe->bc = calloc(2 * nn, 1);
    fe->eo_f = malloc(26 * ne * sizeof(double));
    fe->eo_kind = calloc(ne, 1);
    fe->n2e_start = calloc(nn + 1 + 4 * ne, sizeof *fe->n2e_start);
    if (!fe->x || !fe->el || !fe->bc || !fe->eo_f || !fe->eo_kind || !fe->n2e_start) goto nomem;
    fe->eo_bv = fe->eo_f + 8 * ne;
    fe->eo_hg = fe->eo_bv + 8 * ne;
    fe->eo_work = fe->eo_hg + 8 * ne;
    fe->eo_dt = fe->eo_work + ne;
    fe->n2e = fe->n2e_start + nn + 1;
    fe->im = fe->x + 15 * nn;
    fe->keep = fe->x + 17 * nn;
    fe->v = fe->x + 2 * nn;
    fe->v_old = fe->x + 4 * nn;
    fe->f = fe->x + 6 * nn;
    fe->fhg = fe->x + 8 * nn;
    fe->fbv = fe->x + 10 * nn;
    fe->x0 = fe->x + 12 * nn;
    fe->m = fe->x + 14 * nn;
    fe->cand = fe->bc + nn;
    if (pd_contact_out_alloc(&fe->co, nn, err)) {
        pd_fe_destroy(fe);
        return PD_ENOMEM;
    }
    if (mat->law == PD_FE_NEO_HOOKE) {
        double E = mat->youngs_pa, nu = mat->poisson;
        fe->mu_pa = E / (2 * (1 + nu));
        fe->lambda_pa = E * nu / ((1 + nu) * (1 - 2 * nu));
    }
    for (size_t k = 0; k < nn; k++) {
        fe->x[2 * k] = fe->x0[2 * k] = mesh->r_m[k];
        fe->x[2 * k + 1] = fe->x0[2 * k + 1] = mesh->z_m[k];
        fe->bc[k] = mesh->flags[k] & (PD_MESH_FIX_R | PD_MESH_FIX_Z);
        fe->cand[k] = (mesh->flags[k] & PD_MESH_SURFACE) ? 1 : 0;
    }
    for (size_t e = 0; e < ne; e++) {
        fe_elem *el = &fe->el[e];
        double r[4], z[4];
        for (int i = 0; i < 4; i++) {
            int k = mesh->conn[4 * e + (size_t)i];
            if (k < 0 || (size_t)k >= nn) {
                pd_fe_destroy(fe);
                return pd_fail(err, PD_EINVAL, "fe: element %zu refers to node %d of %zu", e, k, nn);
            }
            el->n[i] = k;
            r[i] = mesh->r_m[k];
            z[i] = mesh->z_m[k];
        }
        /* docs/impact.md: b_rI = (z_{I+1} - z_{I-1})/2, b_zI = (r_{I-1} - r_{I+1})/2, A */
        double A = 0.5 * ((r[2] - r[0]) * (z[3] - z[1]) + (r[1] - r[3]) * (z[2] - z[0]));
        double rc = 0.25 * (r[0] + r[1] + r[2] + r[3]);
        if (!(A > 0) || !(rc > 0)) {
            pd_fe_destroy(fe);
            return pd_fail(err, PD_EINVAL, "fe: element %zu has area %g m^2 or centroid radius %g m (not CCW?)", e, A,
                           rc);
        }
        for (int i = 0; i < 4; i++) {
            el->dn0[i] = 0.5 * (z[(i + 1) & 3] - z[(i + 3) & 3]) / A;
            el->dn0[4 + i] = 0.5 * (r[(i + 3) & 3] - r[(i + 1) & 3]) / A;
        }
        el->r0 = rc;
        el->vol0 = rc * A;
        el->alive = 1;
        /* docs/impact.md: equal split of the element mass rho r A / 4 per radian */
        for (int i = 0; i < 4; i++)
            fe->m[el->n[i]] += 0.25 * mat->density_kg_m3 * el->vol0;
    }
    if (mat->damage_strain > 0) {
        fe->dmg = calloc(PD_FE_DMG * ne, sizeof *fe->dmg);
        if (!fe->dmg) goto nomem;
    }
    /* node -> element incidence, in ascending element order */
    for (size_t e = 0; e < ne; e++)
        for (int i = 0; i < 4; i++)
            fe->n2e_start[fe->el[e].n[i] + 1]++;
    for (size_t k = 0; k < nn; k++)
        fe->n2e_start[k + 1] += fe->n2e_start[k];
    for (size_t e = 0; e < ne; e++)
        for (int i = 0; i < 4; i++) {
            unsigned *fill = &fe->n2e_start[fe->el[e].n[i]];
            fe->n2e[(*fill)++] = (unsigned)(4 * e + (size_t)i);
        }
    for (size_t k = nn; k > 0; k--) /* the fill moved each start to the next one's */
        fe->n2e_start[k] = fe->n2e_start[k - 1];
    fe->n2e_start[0] = 0;
    inverse_mass(fe);
    if (mat->law == PD_FE_TNM) {
        fe->tnm_state = calloc(ne, sizeof *fe->tnm_state);
        if (!fe->tnm_state) goto nomem;
        for (size_t e = 0; e < ne; e++)
            pd_tnm_state_init(mat->tnm, &fe->tnm_state[e]);
    }
    pd_status rc = pd_fe_evaluate(fe, 0.0, err);
    if (rc) {
        pd_fe_destroy(fe);
        return rc;
    }
    *out = fe;
    return PD_OK;
nomem:
    pd_fe_destroy(fe);
    return pd_fail(err, PD_ENOMEM, "fe: out of memory for %zu nodes, %zu elements", nn, ne);
}

pd_status pd_fe_set_threads(pd_fe *fe, int threads, pd_error *err)
{
    if (threads < 1 || threads > PD_TEAM_MAX)
        return pd_fail(err, PD_EINVAL, "fe: threads must be 1..%d, got %d", PD_TEAM_MAX, threads);
    pd_team_destroy(fe->team);
    fe->team = NULL;
    if (threads == 1) return PD_OK;
    return pd_team_create(threads, &fe->team, err);
}

void pd_fe_nodes_view(pd_fe *fe, pd_fe_nodes *nd)
{
    nd->n = fe->nn;
    nd->x = fe->x;
    nd->v = fe->v;
    nd->m = fe->m;
    nd->bc = fe->bc;
}

/* docs/impact.md: von Mises of the Hencky strain 1/2 ln(B), B = F F^T with the hoop stretch. */
static double mises_log_strain(double brr, double bzz, double brz, double btt)
{
    double mean = 0.5 * (brr + bzz), dif = 0.5 * (brr - bzz);
    double rad = sqrt(dif * dif + brz * brz);
    double l1 = mean + rad, l2 = mean - rad;
    if (!(l2 > 0) || !(btt > 0)) return INFINITY;
    double e1 = 0.5 * log(l1), e2 = 0.5 * log(l2), e3 = 0.5 * log(btt);
    double m = (e1 + e2 + e3) / 3.0;
    e1 -= m;
    e2 -= m;
    e3 -= m;
    return sqrt(2.0 / 3.0 * (e1 * e1 + e2 * e2 + e3 * e3));
}

/* F = F_rel F0 on the (r, z) block and the hoop stretch (the element re-based by the last ALE remap) */
static void rebase_product(double f9[9], const double f0[5])
{
    double a = f9[0], b = f9[1], c = f9[3], d = f9[4];
    f9[0] = a * f0[0] + b * f0[2];
    f9[1] = a * f0[1] + b * f0[3];
    f9[3] = c * f0[0] + d * f0[2];
    f9[4] = c * f0[1] + d * f0[3];
    f9[8] *= f0[4];
}

static void erode(pd_fe *fe, fe_elem *el, int distorted)
{
    el->alive = 0;
    el->sig[0] = el->sig[1] = el->sig[2] = el->sig[3] = 0;
    el->q[0] = el->q[1] = 0;
    fe->eroded++;
    if (distorted) fe->distorted++;
    fe->eroded_vol += el->vol0;
    /* docs/impact.md: nodes of the deleted element face the void now: contact candidates; their mass is kept */
    for (int i = 0; i < 4; i++)
        fe->cand[el->n[i]] = 1;
}

/* Material Cauchy stress (rr, zz, tt, rz) from F and the current P-wave speed. */
static pd_status material_stress(pd_fe *fe, size_t e, const double f9[9], double dt, double sig[4], double *c)
{
    if (fe->mat.law == PD_FE_NEO_HOOKE) {
        double frr = f9[0], frz = f9[1], fzr = f9[3], fzz = f9[4], ftt = f9[8];
        double J = (frr * fzz - frz * fzr) * ftt;
        double brr = frr * frr + frz * frz, bzz = fzr * fzr + fzz * fzz, brz = frr * fzr + frz * fzz;
        double btt = ftt * ftt;
        double lnJ = log(J), mu = fe->mu_pa, lam = fe->lambda_pa;
        double a = mu / J, p = lam * lnJ / J;
        sig[0] = a * (brr - 1) + p;
        sig[1] = a * (bzz - 1) + p;
        sig[2] = a * (btt - 1) + p;
        sig[3] = a * brz;
        double bmax = fmax(btt, 0.5 * (brr + bzz) + hypot(0.5 * (brr - bzz), brz));
        /* spatial tangent of neo-Hooke: lambda/J I x I + 2 (mu - lambda ln J)/J I, at density rho0/J */
        double mod = lam + 2 * mu * fmax(1.0, bmax) - 2 * lam * fmin(0.0, lnJ);
        *c = sqrt(mod / fe->mat.density_kg_m3);
        return PD_OK;
    }
    double s9[9];
    pd_status rc = pd_tnm_update_axi(fe->mat.tnm, f9, dt, &fe->tnm_state[e], s9);
    if (rc) return rc;
    sig[0] = s9[0];
    sig[1] = s9[4];
    sig[2] = s9[8];
    sig[3] = 0.5 * (s9[1] + s9[3]);
    fe_elem *el = &fe->el[e];
    /* refreshed every step once the element stiffens (chain locking makes c rise fast) */
    if (!(el->c > 0) || el->c > 1.2 * el->c0 || (size_t)(fe->steps % PD_FE_C_EVERY) == e % PD_FE_C_EVERY)
        el->c = pd_tnm_wave_speed_m_s(fe->mat.tnm, &fe->tnm_state[e], f9, fe->mat.density_kg_m3);
    if (!(el->c0 > 0)) el->c0 = el->c;
    *c = el->c;
    return PD_OK;
}

/* Damage of element e over this step (sig: the undamaged stress on entry, the damaged one on return; d4 the
 * rate of deformation rr, zz, tt, 2 rz). Hillerborg, Modeer & Petersson, Cem. Concr. Res. 6 (1976) 773: a band
 * one element wide takes the fracture energy G_f per unit area, smeared over the element length L = sqrt(A_ref)
 * (Bazant & Oh, Mater. Struct. 16 (1983) 155), as Abaqus/Explicit's damage evolution by displacement
 * (dD = du / u_f, u_f = 2 G_f / sigma_y0, linear softening), with the opening counted by the undamaged work
 * per unit area, dD = L J <sigma_bar : d> dt / (2 G_f) after the onset, so that the softening's work,
 * integral of (1 - D) dg from D = 0 to 1, is G_f per unit area for any hardening and any element size. */
static void damage_update(pd_fe *fe, size_t e, const double f9[9], double dt, const double d4[4], double pd_before_j_m3,
                          double sig[4])
{
    double *dm = fe->dmg + PD_FE_DMG * e, d_old = dm[0], d_new = d_old;
    /* a compressive mean stress is kept (crushed material still carries pressure, as the failed cells of
     * hydrocodes: Wilkins, Computer Simulation of Dynamic Phenomena (1999) 4.4); shear and tension soften */
    const double mean = (sig[0] + sig[1] + sig[2]) / 3.0, keep = mean < 0 ? mean : 0;
    const double J = (f9[0] * f9[4] - f9[1] * f9[3]) * f9[8];
    int on = d_old > 0;
    if (!on && d_old < 1) {
        double brr = f9[0] * f9[0] + f9[1] * f9[1], bzz = f9[3] * f9[3] + f9[4] * f9[4];
        double brz = f9[0] * f9[3] + f9[1] * f9[4];
        on = mises_log_strain(brr, bzz, brz, f9[8] * f9[8]) >= fe->mat.damage_strain;
    }
    if (on && d_old < 1) {
        double power = sig[0] * d4[0] + sig[1] * d4[1] + sig[2] * d4[2] + sig[3] * d4[3];
        power -= keep * (d4[0] + d4[1] + d4[2]); /* the work of the part that softens */
        const fe_elem *el = &fe->el[e];
        if (power > 0)
            d_new = fmin(1.0, d_old + sqrt(el->vol0 / el->r0) * J * power * dt / (2 * fe->mat.damage_energy_j_m2));
    }
    /* the damage dissipation psi dD (the energy release rate of an elastic-damage law, Lemaitre, A Course on
     * Damage Mechanics (1996) ch. 2) less the pressure's share p^2 / 2K (per reference volume: times J), and
     * the TNM dissipation the damaged stress did not do */
    if (d_new > d_old) {
        double K = fe->mat.law == PD_FE_TNM ? pd_tnm_bulk_modulus_pa(fe->mat.tnm) : fe->lambda_pa + 2 * fe->mu_pa / 3;
        dm[1] += fmax(0.0, free_energy_j_m3(fe, e, f9) - J * keep * keep / (2 * K)) * (d_new - d_old);
    }
    if (fe->tnm_state) dm[2] += 0.5 * (d_old + d_new) * (fe->tnm_state[e].dissipated_j_m3 - pd_before_j_m3);
    dm[0] = d_new;
    for (int k = 0; k < 3; k++)
        sig[k] = keep + (1 - d_new) * (sig[k] - keep);
    sig[3] *= 1 - d_new;
}

/* What one element's evaluation leaves for the assembly (fe->eo_kind). */
enum {
    FE_OUT_NONE = 0,   /* dead: nothing */
    FE_OUT_FORCES,     /* nodal forces, stress work and a stable step */
    FE_OUT_ERODE,      /* delete by the strain criterion or locking; stress work unless inverted */
    FE_OUT_ERODE_DIST, /* delete as distorted (inverted, locked or collapsed) */
    FE_OUT_WORK = 8    /* flag: eo_work holds stress work to add */
};

/* Element e at the current x, v (docs/impact.md): stress, hourglass, viscosity; writes only element e's own
 * state and its row of the per-element outputs (eo_*), so elements may run in any order or in parallel. */
static pd_status elem_evaluate(pd_fe *fe, size_t e, double dt, int *inverted_ale)
{
    const pd_fe_controls *ctl = &fe->ctl;
    const double *x = fe->x, *v = fe->v;
    const double rho0 = fe->mat.density_kg_m3, fail = fe->mat.failure_strain;
    static const double hv[4] = {1, -1, 1, -1};
    fe_elem *el = &fe->el[e];
    unsigned char *kind = &fe->eo_kind[e];
    *kind = FE_OUT_NONE;
    if (!el->alive) return PD_OK;
    double r[4], z[4], vr[4], vz[4];
    for (int i = 0; i < 4; i++) {
        int k = el->n[i];
        r[i] = x[2 * k];
        z[i] = x[2 * k + 1];
        vr[i] = v[2 * k];
        vz[i] = v[2 * k + 1];
    }
    /* deformation gradient at the centroid, docs/impact.md: F = sum x_I (x) dN_I/dX, F_tt = r / R */
    double f9[9] = {0};
    double rc = 0.25 * (r[0] + r[1] + r[2] + r[3]);
    for (int i = 0; i < 4; i++) {
        f9[0] += r[i] * el->dn0[i];
        f9[1] += r[i] * el->dn0[4 + i];
        f9[3] += z[i] * el->dn0[i];
        f9[4] += z[i] * el->dn0[4 + i];
    }
    f9[8] = rc / el->r0;
    if (el->rebased) rebase_product(f9, el->f0);
    double A = 0.5 * ((r[2] - r[0]) * (z[3] - z[1]) + (r[1] - r[3]) * (z[2] - z[0]));
    double det2 = f9[0] * f9[4] - f9[1] * f9[3];
    /* rate of deformation on the mid-step geometry (docs/impact.md) */
    double rm[4], zm[4];
    for (int i = 0; i < 4; i++) {
        rm[i] = r[i] - 0.5 * dt * vr[i];
        zm[i] = z[i] - 0.5 * dt * vz[i];
    }
    double Am = 0.5 * ((rm[2] - rm[0]) * (zm[3] - zm[1]) + (rm[1] - rm[3]) * (zm[2] - zm[0]));
    double drr = 0, dzz = 0, drz2 = 0, sum_vr = 0, sum_rm = 0;
    for (int i = 0; i < 4; i++) {
        double br = 0.5 * (zm[(i + 1) & 3] - zm[(i + 3) & 3]), bz = 0.5 * (rm[(i + 3) & 3] - rm[(i + 1) & 3]);
        drr += br * vr[i];
        dzz += bz * vz[i];
        drz2 += bz * vr[i] + br * vz[i];
        sum_vr += vr[i];
        sum_rm += rm[i];
    }
    double iAm = 1.0 / Am; /* one division for three (they cost more than the rest of the kinematics) */
    drr *= iAm;
    dzz *= iAm;
    drz2 *= iAm;
    double dtt = sum_vr / sum_rm;
    double vol_m = 0.25 * sum_rm * Am;
    int inverted = !(A > 0) || !(det2 > 0) || !(rc > 0) || !(Am > 0);
    if (inverted && fe->ale_on) {
        *inverted_ale = 1; /* the caller names the element */
        return PD_ENUMERIC;
    }
    int failed = 0;
    if (!inverted && fail > 0 && !fe->ale_on) {
        double brr = f9[0] * f9[0] + f9[1] * f9[1], bzz = f9[3] * f9[3] + f9[4] * f9[4];
        double brz = f9[0] * f9[3] + f9[1] * f9[4];
        failed = mises_log_strain(brr, bzz, brz, f9[8] * f9[8]) >= fail;
    }
    int locked = 0;
    if (!inverted && fe->mat.law == PD_FE_TNM && !fe->ale_on) {
        /* the eight-chain network C sees the total F: chain stretch sqrt(tr(J^-2/3 B)/3); at lambda_L its
         * stiffness and wave speed have no bound. Such an element is deleted (counted as distorted). */
        double J = det2 * f9[8];
        double tr = f9[0] * f9[0] + f9[1] * f9[1] + f9[3] * f9[3] + f9[4] * f9[4] + f9[8] * f9[8];
        double cj = cbrt(J), lam_ch = sqrt(tr / (3.0 * cj * cj));
        locked = lam_ch >= PD_FE_LOCK_FRACTION * fe->mat.tnm->lambda_lock;
    }
    if (inverted || failed || locked) {
        /* docs/impact.md: delete; the work of the old stress over this last step stays in ALLIE */
        *kind = inverted || locked ? FE_OUT_ERODE_DIST : FE_OUT_ERODE;
        if (!inverted) {
            fe->eo_work[e] =
                dt * vol_m * 0.5 * (el->sig[0] * drr + el->sig[1] * dzz + el->sig[2] * dtt + el->sig[3] * drz2);
            *kind |= FE_OUT_WORK;
        }
        return PD_OK;
    }
    double sig[4], c;
    double pd_before = fe->dmg && fe->tnm_state ? fe->tnm_state[e].dissipated_j_m3 : 0;
    pd_status rc_m = material_stress(fe, e, f9, dt, sig, &c);
    if (rc_m) return rc_m;
    if (fe->dmg) {
        const double d4[4] = {drr, dzz, dtt, drz2};
        damage_update(fe, e, f9, dt, d4, pd_before, sig);
    }
    /* docs/impact.md: ALLIE increment, trapezoidal stress power on the mid-step volume */
    fe->eo_work[e] = dt * vol_m * 0.5 *
                     ((el->sig[0] + sig[0]) * drr + (el->sig[1] + sig[1]) * dzz + (el->sig[2] + sig[2]) * dtt +
                      (el->sig[3] + sig[3]) * drz2);
    memcpy(el->sig, sig, sizeof sig);
    /* current geometry: b-vectors, characteristic length */
    double br[4], bz[4], bb = 0;
    for (int i = 0; i < 4; i++) {
        br[i] = 0.5 * (z[(i + 1) & 3] - z[(i + 3) & 3]);
        bz[i] = 0.5 * (r[(i + 3) & 3] - r[(i + 1) & 3]);
        bb += br[i] * br[i] + bz[i] * bz[i];
    }
    /* L_e = A / longest diagonal (pd_ale_element_size), by one sqrt of the larger square */
    double d02 = (r[2] - r[0]) * (r[2] - r[0]) + (z[2] - z[0]) * (z[2] - z[0]);
    double d13 = (r[3] - r[1]) * (r[3] - r[1]) + (z[3] - z[1]) * (z[3] - z[1]);
    double le = A / sqrt(d02 > d13 ? d02 : d13);
    /* bulk viscosity, docs/impact.md: sigma_bv = rho L eps_v (b1 c + b2^2 L |min(0, eps_v)|) */
    double ev = drr + dzz + dtt, evc = ev < 0 ? ev : 0.0; /* fmin(0, ev), NaN included, without the call */
    double rho = rho0 / (det2 * f9[8]);
    double sbv = rho * le * ev * (ctl->bulk_linear * c - ctl->bulk_quadratic * ctl->bulk_quadratic * le * evc);
    /* hourglass, docs/impact.md: gamma_I = (h_I - (h.r) b_rI/A - (h.z) b_zI/A)/4 */
    double hr = r[0] - r[1] + r[2] - r[3], hz = z[0] - z[1] + z[2] - z[3];
    double g[4], qr = 0, qz = 0, iA = 1.0 / A;
    for (int i = 0; i < 4; i++) {
        g[i] = 0.25 * (hv[i] - (hr * br[i] + hz * bz[i]) * iA);
        qr += g[i] * vr[i];
        qz += g[i] * vz[i];
    }
    el->q[0] += dt * qr;
    el->q[1] += dt * qz;
    double cv = ctl->hourglass_viscous * rho0 * c * sqrt(A) * rc;
    if (!(el->ks > 0)) el->ks = ctl->hourglass_stiffness * rho0 * c * c * rc * bb / A;
    double ks = el->ks;
    double Qr = cv * qr + ks * el->q[0], Qz = cv * qz + ks * el->q[1];
    /* stable step, docs/impact.md: L_e / c reduced by the bulk-viscosity damping */
    double lc = le / c;
    double xi = ctl->bulk_linear - ctl->bulk_quadratic * ctl->bulk_quadratic * lc * evc;
    double dte = lc * (sqrt(1 + xi * xi) - xi);
    /* an element whose own step fell below PD_FE_DT_FLOOR of the initial smallest one is collapsing (for
     * the TNM: chain locking, wave speed without bound); it is deleted like LS-DYNA's ERODE=1 at TSMIN and
     * counted as distorted. Its work so far stays in the totals. */
    if (fe->dt_floor > 0 && dte < fe->dt_floor && !fe->ale_on) {
        *kind = FE_OUT_ERODE_DIST | FE_OUT_WORK;
        return PD_OK;
    }
    /* nodal forces, volume weighted (docs/impact.md): f_rI = r (s_rr b_r + s_rz b_z) + s_tt A/4; row e of
     * eo_f (resultant), eo_bv (viscosity), eo_hg (hourglass), 2 per node */
    double *ef = fe->eo_f + 8 * e, *ebv = fe->eo_bv + 8 * e, *ehg = fe->eo_hg + 8 * e;
    for (int i = 0; i < 4; i++) {
        double fr = rc * (sig[0] * br[i] + sig[3] * bz[i]) + sig[2] * 0.25 * A;
        double fz = rc * (sig[3] * br[i] + sig[1] * bz[i]);
        double fbr = sbv * (rc * br[i] + 0.25 * A), fbz = sbv * rc * bz[i];
        double hgr = -g[i] * Qr, hgz = -g[i] * Qz;
        ef[2 * i] = fr + fbr - hgr;
        ef[2 * i + 1] = fz + fbz - hgz;
        ebv[2 * i] = fbr;
        ebv[2 * i + 1] = fbz;
        ehg[2 * i] = hgr;
        ehg[2 * i + 1] = hgz;
    }
    fe->eo_dt[e] = dte;
    *kind = FE_OUT_FORCES | FE_OUT_WORK;
    return PD_OK;
}

/* the first failure of each worker slot (chunks come in ascending order, so it is the slot's lowest) */
typedef struct fe_fail {
    size_t e;
    pd_status rc;
    int inverted; /* an element inverted under ALE (else the material update failed) */
} fe_fail;

/* one run of the team over the elements: the evaluation (dt) or the remap's packing (nq) */
typedef struct fe_job {
    pd_fe *fe;
    double dt;
    size_t nq;
    fe_fail fail[PD_TEAM_MAX];
} fe_job;

static void eval_chunk(void *ctx, size_t b, size_t end, int slot)
{
    fe_job *j = ctx;
    for (size_t e = b; e < end; e++) {
        int inverted = 0;
        pd_status rc = elem_evaluate(j->fe, e, j->dt, &inverted);
        if (rc && !j->fail[slot].rc) {
            j->fail[slot].e = e;
            j->fail[slot].rc = rc;
            j->fail[slot].inverted = inverted;
        }
    }
}

/* the lowest failing element over the slots (NULL when none failed) */
static const fe_fail *first_failure(const fe_fail *fail)
{
    const fe_fail *f = NULL;
    for (int s = 0; s < PD_TEAM_MAX; s++)
        if (fail[s].rc && (!f || fail[s].e < f->e)) f = &fail[s];
    return f;
}

pd_status pd_fe_evaluate(pd_fe *fe, double dt, pd_error *err)
{
    fe_job job = {fe, dt, 0, {{0, PD_OK, 0}}};
    pd_team_run(fe->team, fe->ne, PD_FE_CHUNK, eval_chunk, &job);
    const fe_fail *bad = first_failure(job.fail);
    if (bad && bad->inverted)
        return pd_fail(err, PD_ENUMERIC,
                       "fe: element %zu inverted at t = %g s under ALE (no deletion); the mesh tangled: try "
                       "--method erosion, a finer mesh or a smaller remap interval",
                       bad->e, fe->t_s);
    if (bad) return pd_fail(err, bad->rc, "fe: material update failed in element %zu at t = %g s", bad->e, fe->t_s);
    /* in element order (the same sums for any number of threads): deletions, stress work, stable step */
    double dt_min = INFINITY, e_mat = 0;
    for (size_t e = 0; e < fe->ne; e++) {
        unsigned char k = fe->eo_kind[e];
        if (k & FE_OUT_WORK) e_mat += fe->eo_work[e];
        k &= (unsigned char)~FE_OUT_WORK;
        if (k == FE_OUT_FORCES) {
            if (fe->eo_dt[e] < dt_min) dt_min = fe->eo_dt[e];
        } else if (k == FE_OUT_ERODE || k == FE_OUT_ERODE_DIST) {
            erode(fe, &fe->el[e], k == FE_OUT_ERODE_DIST);
        }
    }
    /* nodal forces gathered per node over its elements in ascending order: the sums of a scatter loop over
     * the elements, bit for bit */
    const size_t nn = fe->nn;
    double *f = fe->f, *fhg = fe->fhg, *fbv = fe->fbv;
    for (size_t k = 0; k < nn; k++) {
        double a0 = 0, a1 = 0, b0 = 0, b1 = 0, h0 = 0, h1 = 0;
        for (unsigned j = fe->n2e_start[k]; j < fe->n2e_start[k + 1]; j++) {
            unsigned slot = fe->n2e[j]; /* 4 e + i */
            if ((fe->eo_kind[slot >> 2] & (unsigned char)~FE_OUT_WORK) != FE_OUT_FORCES) continue;
            size_t o = 2 * (size_t)slot;
            a0 -= fe->eo_f[o];
            a1 -= fe->eo_f[o + 1];
            b0 -= fe->eo_bv[o];
            b1 -= fe->eo_bv[o + 1];
            h0 += fe->eo_hg[o];
            h1 += fe->eo_hg[o + 1];
        }
        f[2 * k] = a0;
        f[2 * k + 1] = a1;
        fbv[2 * k] = b0;
        fbv[2 * k + 1] = b1;
        fhg[2 * k] = h0;
        fhg[2 * k + 1] = h1;
    }
    fe->e_mat += e_mat;
    if (!(fe->dt_floor > 0) && isfinite(dt_min)) fe->dt_floor = PD_FE_DT_FLOOR * dt_min;
    fe->dt_next = fe->ctl.dt_safety * dt_min;
    if (!isfinite(fe->dt_next) || !(fe->dt_next > 0)) {
        if (fe->eroded == fe->ne) return pd_fail(err, PD_ENUMERIC, "fe: every element was deleted");
        return pd_fail(err, PD_ENUMERIC, "fe: no finite stable time step at t = %g s", fe->t_s);
    }
    return PD_OK;
}

/* docs/impact.md: v^{n+1/2} = v^{n-1/2} + dt_avg a^n, x^{n+1} = x^n + dt v^{n+1/2}, and vo = v^{n-1/2}; one
 * pass over the degrees of freedom (keep = 0 zeroes a fixed one). The inner pair is one SSE2 vector at -O2
 * (gcc's very-cheap vectoriser takes it; a flat loop over 2 nn it does not). */
static void advance_nodes(size_t nn, const double *restrict f, const double *restrict im, const double *restrict keep,
                          double dt, double dt_avg, double *restrict x, double *restrict v, double *restrict vo)
{
    for (size_t k = 0; k < nn; k++)
        for (int c = 0; c < 2; c++) {
            size_t i = 2 * k + (size_t)c;
            double vi = v[i];
            vo[i] = vi;
            vi = (vi + dt_avg * f[i] * im[i]) * keep[i];
            v[i] = vi;
            x[i] += dt * vi;
        }
}

pd_status pd_fe_step(pd_fe *fe, pd_sphere *s, double mu, pd_fe_step_info *info, pd_error *err)
{
    size_t nn = fe->nn;
    double dt = fe->dt_next;
    /* avoid abrupt growth of the step (Abaqus limits it too) */
    if (fe->dt_prev > 0 && dt > 1.1 * fe->dt_prev) dt = 1.1 * fe->dt_prev;
    double dt_avg = fe->steps == 0 ? 0.5 * dt : 0.5 * (fe->dt_prev + dt);
    double *x = fe->x, *v = fe->v, *vo = fe->v_old;
    advance_nodes(nn, fe->f, fe->im, fe->keep, dt, dt_avg, x, v, vo);
    info->contact_nodes = 0;
    info->sphere_force_n = 0;
    info->max_contact_radius_m = 0;
    if (s) {
        double vs_old = s->v_m_s;
        s->z_m += dt * s->v_m_s;
        pd_contact_nodes cn = {nn, x, v, fe->m, fe->cand, fe->bc};
        pd_contact_enforce(s, &cn, mu, dt, &fe->co);
        /* the contact impulses J act like forces J/dt_avg at step n: work J . (v- + v+)/2 */
        const pd_contact_out *o = &fe->co;
        double wn = 0, wt = 0;
        for (size_t i = 0; i < o->count; i++) {
            int k = o->idx[i];
            double vr = 0.5 * (vo[2 * k] + v[2 * k]), vz = 0.5 * (vo[2 * k + 1] + v[2 * k + 1]);
            wn += o->jn_r[i] * vr + o->jn_z[i] * vz;
            wt += o->jt_r[i] * vr + o->jt_z[i] * vz;
        }
        double vs = 0.5 * (vs_old + s->v_m_s);
        wn += o->sphere_jn * vs;
        wt += o->sphere_jt * vs;
        fe->e_cn -= wn;
        fe->e_ct -= wt;
        info->contact_nodes = o->count;
        info->sphere_force_n = PD_TWO_PI * (o->sphere_jn + o->sphere_jt) / dt_avg;
        info->max_contact_radius_m = o->max_contact_radius_m;
    }
    /* energies of the hourglass and viscosity forces of step n, with the velocities after the contact
     * correction (the velocities the step really produced): exact discrete work f . (v- + v+)/2 dt_avg */
    double whg = 0, wbv = 0;
    for (size_t i = 0; i < 2 * nn; i++) {
        double vm = 0.5 * (vo[i] + v[i]) * dt_avg;
        whg += fe->fhg[i] * vm;
        wbv += fe->fbv[i] * vm;
    }
    fe->e_hg -= whg;
    fe->e_bv -= wbv;
    fe->t_s += dt;
    fe->dt_prev = dt;
    fe->steps++;
    if (fe->ale_on && fe->steps % fe->ale.every_n == 0) {
        pd_status rc_a = pd_fe_remap(fe, NULL, NULL, err);
        if (rc_a) return rc_a;
    }
    pd_status rc = pd_fe_evaluate(fe, dt, err);
    info->t_s = fe->t_s;
    info->dt_s = dt;
    return rc;
}

int pd_fe_element_alive(const pd_fe *fe, size_t e)
{
    return e < fe->ne && fe->el[e].alive;
}

void pd_fe_element_stress(const pd_fe *fe, size_t e, double s[4])
{
    memcpy(s, fe->el[e].sig, 4 * sizeof *s);
}

void pd_fe_node_force(const pd_fe *fe, size_t k, double f_n[2])
{
    f_n[0] = fe->f[2 * k];
    f_n[1] = fe->f[2 * k + 1];
}

void pd_fe_energy(const pd_fe *fe, const pd_sphere *s, pd_impact_energy *e)
{
    memset(e, 0, sizeof *e);
    double ke = 0;
    for (size_t k = 0; k < fe->nn; k++)
        ke += 0.5 * fe->m[k] * (fe->v[2 * k] * fe->v[2 * k] + fe->v[2 * k + 1] * fe->v[2 * k + 1]);
    double pd = 0, wd = 0;
    if (fe->tnm_state)
        for (size_t el = 0; el < fe->ne; el++)
            pd += fe->el[el].vol0 * fe->tnm_state[el].dissipated_j_m3;
    if (fe->dmg)
        for (size_t el = 0; el < fe->ne; el++) {
            wd += fe->el[el].vol0 * fe->dmg[PD_FE_DMG * el + 1];
            pd -= fe->el[el].vol0 * fe->dmg[PD_FE_DMG * el + 2];
        }
    e->t_s = fe->t_s;
    e->kinetic_substrate_j = PD_TWO_PI * ke;
    e->kinetic_particle_j = (s && s->mass_kg > 0) ? PD_TWO_PI * 0.5 * s->mass_kg * s->v_m_s * s->v_m_s : 0;
    e->plastic_j = PD_TWO_PI * pd;
    e->strain_j = PD_TWO_PI * (fe->e_mat - pd - wd);
    e->artificial_j = PD_TWO_PI * fe->e_hg;
    e->viscous_j = PD_TWO_PI * fe->e_bv;
    e->friction_j = PD_TWO_PI * fe->e_ct;
    e->contact_j = PD_TWO_PI * fe->e_cn;
    e->remap_j = PD_TWO_PI * fe->e_ale;
    e->damage_j = PD_TWO_PI * wd;
    e->total_j = e->kinetic_particle_j + e->kinetic_substrate_j + e->strain_j + e->plastic_j + e->artificial_j +
                 e->viscous_j + e->friction_j + e->contact_j + e->remap_j + e->damage_j;
}

double pd_fe_time_s(const pd_fe *fe)
{
    return fe->t_s;
}

size_t pd_fe_n_elements(const pd_fe *fe)
{
    return fe->ne;
}

size_t pd_fe_eroded(const pd_fe *fe, size_t *distorted, double *vol)
{
    if (distorted) *distorted = fe->distorted;
    if (vol) *vol = PD_TWO_PI * fe->eroded_vol;
    return fe->eroded;
}

/* ---------------------------------------------------------------------------------------------------------
 * ALE: relaxation, remap and re-basing (docs/impact.md section 3). */

#define PD_FE_NQ_TNM 19 /* h_C (4), h_A (4), h_B (4), mu_B, dissipation per kg, stress (4), J */
#define PD_FE_NQ_NH 9   /* h_C (4), stress (4), J */
#define PD_FE_NQ_DMG 3  /* with damage, after those: D, damage and undone TNM dissipation per kg */

/* remapped quantities per element */
static size_t fe_nq(const pd_fe *fe)
{
    return (fe->mat.law == PD_FE_TNM ? PD_FE_NQ_TNM : PD_FE_NQ_NH) + (fe->dmg ? PD_FE_NQ_DMG : 0);
}

double pd_fe_element_damage(const pd_fe *fe, size_t e)
{
    return fe->dmg && e < fe->ne ? fe->dmg[PD_FE_DMG * e] : 0;
}

size_t pd_fe_damaged(const pd_fe *fe)
{
    size_t n = 0;
    for (size_t e = 0; fe->dmg && e < fe->ne; e++)
        n += fe->dmg[PD_FE_DMG * e] >= 1;
    return n;
}

/* total F of element el at positions x (as in pd_fe_evaluate) */
static void elem_deformation(const fe_elem *el, const double *x, double f9[9])
{
    memset(f9, 0, 9 * sizeof *f9);
    double rc = 0;
    for (int i = 0; i < 4; i++) {
        int k = el->n[i];
        double r = x[2 * k], z = x[2 * k + 1];
        f9[0] += r * el->dn0[i];
        f9[1] += r * el->dn0[4 + i];
        f9[3] += z * el->dn0[i];
        f9[4] += z * el->dn0[4 + i];
        rc += 0.25 * r;
    }
    f9[8] = rc / el->r0;
    if (el->rebased) rebase_product(f9, el->f0);
}

void pd_fe_element_deformation(const pd_fe *fe, size_t e, double f9[9])
{
    elem_deformation(&fe->el[e], fe->x, f9);
}

/* Bonet & Wood (2008) eq. 6.27: compressible neo-Hookean Psi = mu/2 (I1 - 3) - mu ln J + lambda/2 (ln J)^2 */
static double free_energy_j_m3(const pd_fe *fe, size_t e, const double f9[9])
{
    if (fe->mat.law == PD_FE_TNM) return pd_tnm_free_energy_j_m3(fe->mat.tnm, &fe->tnm_state[e], f9);
    double J = (f9[0] * f9[4] - f9[1] * f9[3]) * f9[8];
    double i1 = f9[0] * f9[0] + f9[1] * f9[1] + f9[3] * f9[3] + f9[4] * f9[4] + f9[8] * f9[8];
    double lj = log(J);
    return 0.5 * fe->mu_pa * (i1 - 3) - fe->mu_pa * lj + 0.5 * fe->lambda_pa * lj * lj;
}

/* isochoric log-stretch of a 2x2 + hoop matrix a (rr, rz, zr, zz, tt): h = ln(J^-2/3 a a^T), J = det a */
static int iso_log(double arr, double arz, double azr, double azz, double att, double h[4])
{
    double J = (arr * azz - arz * azr) * att;
    if (!(J > 0)) return -1;
    double cj = cbrt(J), s = 1.0 / (cj * cj); /* J^-2/3, a cbrt being cheaper than a pow */
    double b[4] = {s * (arr * arr + arz * arz), s * (azr * azr + azz * azz), s * (arr * azr + arz * azz),
                   s * att * att};
    pd_ale_sym_log(b, h);
    return isfinite(h[0] + h[1] + h[2] + h[3]) ? 0 : -1;
}

/* Fe = F Fv^-1 on the block form */
static void elastic_part(const double f9[9], const double fv[9], double fe5[5])
{
    double det = fv[0] * fv[4] - fv[1] * fv[3];
    double i00 = fv[4] / det, i01 = -fv[1] / det, i10 = -fv[3] / det, i11 = fv[0] / det;
    fe5[0] = f9[0] * i00 + f9[1] * i10;
    fe5[1] = f9[0] * i01 + f9[1] * i11;
    fe5[2] = f9[3] * i00 + f9[4] * i10;
    fe5[3] = f9[3] * i01 + f9[4] * i11;
    fe5[4] = f9[8] / fv[8];
}

/* h := h - tr(h)/3 I: the remapped log-stretch is trace free again, so det exp(h) = 1 exactly */
static void project_deviatoric(double h[4])
{
    double m = (h[0] + h[1] + h[3]) / 3.0;
    h[0] -= m;
    h[1] -= m;
    h[3] -= m;
}

/* Fv = exp(-h_N / 2) Q, Q = exp(h_C / 2), as a 9-array (det 1 when both h are trace free) */
static void viscous_part(const double hn[4], const double Q[4], double fv[9])
{
    double a[4] = {-0.5 * hn[0], -0.5 * hn[1], -0.5 * hn[2], -0.5 * hn[3]};
    double P[4];
    pd_ale_sym_exp(a, P);
    memset(fv, 0, 9 * sizeof *fv);
    fv[0] = P[0] * Q[0] + P[2] * Q[2];
    fv[1] = P[0] * Q[2] + P[2] * Q[1];
    fv[3] = P[2] * Q[0] + P[1] * Q[2];
    fv[4] = P[2] * Q[2] + P[1] * Q[1];
    fv[8] = P[3] * Q[3];
}

pd_status pd_fe_set_ale(pd_fe *fe, const pd_ale_controls *ctl, pd_error *err)
{
    int nr = fe->grid.nr, nz = fe->grid.nz;
    if (nr < 2 || nz < 2 || (size_t)nr * (size_t)nz != fe->nn)
        return pd_fail(err, PD_EINVAL, "fe: ALE needs a structured mesh (pd_mesh_graded or pd_mesh_rect)");
    pd_ale_controls c;
    if (ctl)
        c = *ctl;
    else
        pd_ale_controls_defaults(&c);
    if (c.every_n < 1 || !(c.move_cap > 0 && c.move_cap <= 0.5) || (c.order != 1 && c.order != 2))
        return pd_fail(err, PD_EINVAL,
                       "fe: ALE controls need every_n >= 1, 0 < move_cap <= 0.5, order 1 or 2 (got %d, %g, %d)",
                       c.every_n, c.move_cap, c.order);
    if (!fe->ale_w) {
        size_t nn = fe->nn, ne = fe->ne, nq = fe_nq(fe);
        size_t nfr = (size_t)(nz - 1) * (size_t)nr, nfz = (size_t)nz * (size_t)(nr - 1);
        fe->ale_w = malloc((4 * nn + 2 * nn + nn + nfr + nfz) * sizeof(double));
        fe->q = malloc((ne * nq + 3 * ne) * sizeof(double));
        fe->movable = malloc(nn + ne + nn);
        if (!fe->ale_w || !fe->q || !fe->movable) return pd_fail(err, PD_ENOMEM, "fe: out of memory for ALE");
        fe->xn = fe->ale_w + 4 * nn;
        fe->m_old = fe->xn + 2 * nn;
        fe->flux_r = fe->m_old + nn;
        fe->flux_z = fe->flux_r + nfr;
        fe->emass = fe->q + ne * nq;
        fe->psi = fe->emass + ne;
        fe->size_ref = fe->psi + ne;
        fe->active = fe->movable + nn;
        for (size_t e = 0; e < ne; e++) {
            fe->emass[e] = fe->mat.density_kg_m3 * fe->el[e].vol0;
            fe->size_ref[e] = pd_ale_element_size(fe->x0, fe->el[e].n);
        }
    }
    pd_status rc = pd_ale_weights(&fe->grid, fe->x0, fe->ale_w, err);
    if (rc) return rc;
    double ztop = -INFINITY;
    for (size_t k = 0; k < fe->nn; k++)
        ztop = fmax(ztop, fe->x0[2 * k + 1]);
    for (int j = 0; j < nz; j++)
        for (int i = 0; i < nr; i++) {
            size_t k = (size_t)j * (size_t)nr + (size_t)i;
            unsigned char mv = 0;
            /* interior nodes move; axis nodes slide along r = 0; every boundary stays Lagrangian */
            if (j > 0 && j < nz - 1 && i < nr - 1) mv = i > 0 ? 1 : (fe->bc[k] & PD_MESH_FIX_R) ? 2 : 0;
            if (fe->bc[k] & PD_MESH_FIX_Z) mv = 0;
            if (c.zone_r_m > 0 && !(fe->x0[2 * k] < c.zone_r_m)) mv = 0;
            if (c.zone_depth_m > 0 && !(ztop - fe->x0[2 * k + 1] < c.zone_depth_m)) mv = 0;
            fe->movable[k] = mv;
        }
    fe->ale = c;
    fe->ale_on = 1;
    return PD_OK;
}

long pd_fe_remaps(const pd_fe *fe)
{
    return fe->remaps;
}

double pd_fe_element_mass(const pd_fe *fe, size_t e)
{
    return fe->emass ? fe->emass[e] : fe->mat.density_kg_m3 * fe->el[e].vol0;
}

int pd_fe_element_tnm_state(const pd_fe *fe, size_t e, pd_tnm_state *s)
{
    if (!fe->tnm_state || e >= fe->ne) return 0;
    *s = fe->tnm_state[e];
    return 1;
}

/* pack the state of element e (at positions x) into q: log-stretches, mu_B, dissipation per kg, stress; its
 * free energy (per radian) into psi[e]. Returns 0, 1 (inverted) or 2 (a singular elastic part). */
static int pack_state(pd_fe *fe, size_t e, double *q)
{
    fe_elem *el = &fe->el[e];
    double f9[9];
    elem_deformation(el, fe->x, f9);
    if (iso_log(f9[0], f9[1], f9[3], f9[4], f9[8], q)) return 1;
    fe->psi[e] = free_energy_j_m3(fe, e, f9) * fe->emass[e] / fe->mat.density_kg_m3;
    if (fe->dmg) {
        const double *dm = fe->dmg + PD_FE_DMG * e;
        double *qd = q + (fe->mat.law == PD_FE_TNM ? PD_FE_NQ_TNM : PD_FE_NQ_NH);
        fe->psi[e] *= 1 - dm[0]; /* what a damaged element stores */
        qd[0] = dm[0];
        qd[1] = dm[1] / fe->mat.density_kg_m3;
        qd[2] = dm[2] / fe->mat.density_kg_m3;
    }
    double *sig = q + (fe->mat.law == PD_FE_TNM ? 14 : 4);
    sig[0] = el->sig[0];
    sig[1] = el->sig[1];
    sig[2] = el->sig[2];
    sig[3] = el->sig[3];
    /* J per unit mass is the specific volume: its mass-weighted remap conserves the current volume */
    sig[4] = (f9[0] * f9[4] - f9[1] * f9[3]) * f9[8];
    if (fe->mat.law != PD_FE_TNM) return 0;
    const pd_tnm_state *s = &fe->tnm_state[e];
    double a5[5];
    elastic_part(f9, s->fv_a, a5);
    int bad = iso_log(a5[0], a5[1], a5[2], a5[3], a5[4], q + 4);
    elastic_part(f9, s->fv_b, a5);
    bad |= iso_log(a5[0], a5[1], a5[2], a5[3], a5[4], q + 8);
    if (bad) return 2;
    q[12] = s->mu_b_pa;
    q[13] = s->dissipated_j_m3 / fe->mat.density_kg_m3;
    return 0;
}

/* re-base element e on the new positions (fe->x) with the remapped q and mass */
static void unpack_state(pd_fe *fe, size_t e, double *q)
{
    fe_elem *el = &fe->el[e];
    const double rho0 = fe->mat.density_kg_m3;
    double r[4], z[4];
    for (int i = 0; i < 4; i++) {
        r[i] = fe->x[2 * el->n[i]];
        z[i] = fe->x[2 * el->n[i] + 1];
    }
    double A = 0.5 * ((r[2] - r[0]) * (z[3] - z[1]) + (r[1] - r[3]) * (z[2] - z[0]));
    double rc = 0.25 * (r[0] + r[1] + r[2] + r[3]);
    for (int i = 0; i < 4; i++) {
        el->dn0[i] = 0.5 * (z[(i + 1) & 3] - z[(i + 3) & 3]) / A;
        el->dn0[4 + i] = 0.5 * (r[(i + 3) & 3] - r[(i + 1) & 3]) / A;
    }
    el->r0 = rc;
    el->vol0 = fe->emass[e] / rho0; /* the reference volume follows the mass */
    double J = q[fe->mat.law == PD_FE_TNM ? 18 : 8];
    double *hc = q;
    project_deviatoric(hc);
    double half[4] = {0.5 * hc[0], 0.5 * hc[1], 0.5 * hc[2], 0.5 * hc[3]}, v0[4];
    pd_ale_sym_exp(half, v0);
    double j3 = cbrt(J);
    el->f0[0] = j3 * v0[0];
    el->f0[1] = el->f0[2] = j3 * v0[2];
    el->f0[3] = j3 * v0[1];
    el->f0[4] = j3 * v0[3];
    el->rebased = 1;
    el->q[0] = el->q[1] = 0;
    el->c = 0;     /* refresh the wave speed at the next evaluation */
    if (fe->dmg) { /* D clipped to [0, 1] (a limited face value keeps it there but for round-off) */
        const double *qd = q + (fe->mat.law == PD_FE_TNM ? PD_FE_NQ_TNM : PD_FE_NQ_NH);
        double *dm = fe->dmg + PD_FE_DMG * e;
        dm[0] = fmin(1.0, fmax(0.0, qd[0]));
        dm[1] = qd[1] * rho0;
        dm[2] = qd[2] * rho0;
    }
    const double *sig = q + (fe->mat.law == PD_FE_TNM ? 14 : 4);
    memcpy(el->sig, sig, 4 * sizeof *sig);
    if (fe->mat.law != PD_FE_TNM) return;
    const pd_tnm_params *p = fe->mat.tnm;
    pd_tnm_state *s = &fe->tnm_state[e];
    double dis = q[13] * rho0;
    pd_tnm_state_init(p, s);
    project_deviatoric(q + 4);
    project_deviatoric(q + 8);
    viscous_part(q + 4, v0, s->fv_a);
    viscous_part(q + 8, v0, s->fv_b);
    s->mu_b_pa = fmin(p->mu_bi_pa, fmax(p->mu_bf_pa, q[12]));
    s->dissipated_j_m3 = dis;
    memset(s->f_prev, 0, sizeof s->f_prev);
    s->f_prev[0] = el->f0[0];
    s->f_prev[1] = el->f0[1];
    s->f_prev[3] = el->f0[2];
    s->f_prev[4] = el->f0[3];
    s->f_prev[8] = el->f0[4];
}

/* active[e]: a node of e moved (x -> xn); then its state packed into q and its free energy into psi */
static void pack_chunk(void *ctx, size_t b, size_t end, int slot)
{
    fe_job *j = ctx;
    pd_fe *fe = j->fe;
    for (size_t e = b; e < end; e++) {
        const int *n = fe->el[e].n;
        unsigned char a = 0;
        for (int i = 0; i < 4; i++) {
            size_t k = (size_t)n[i];
            a |= fe->xn[2 * k] != fe->x[2 * k] || fe->xn[2 * k + 1] != fe->x[2 * k + 1];
        }
        fe->active[e] = a;
        if (!a) continue;
        int bad = pack_state(fe, e, fe->q + e * j->nq);
        if (bad && !j->fail[slot].rc) {
            j->fail[slot].e = e;
            j->fail[slot].rc = PD_ENUMERIC;
            j->fail[slot].inverted = bad == 1;
        }
    }
}

/* the active elements re-based on the new mesh, their free energy after the remap into psi */
static void unpack_chunk(void *ctx, size_t b, size_t end, int slot)
{
    fe_job *j = ctx;
    pd_fe *fe = j->fe;
    (void)slot;
    for (size_t e = b; e < end; e++) {
        if (!fe->active[e]) continue;
        unpack_state(fe, e, fe->q + e * j->nq);
        double f9[9];
        elem_deformation(&fe->el[e], fe->x, f9);
        fe->psi[e] = free_energy_j_m3(fe, e, f9) * fe->emass[e] / fe->mat.density_kg_m3 *
                     (fe->dmg ? 1 - fe->dmg[PD_FE_DMG * e] : 1);
    }
}

pd_status pd_fe_remap(pd_fe *fe, const double *x_target, size_t *moved_out, pd_error *err)
{
    if (!fe->ale_on) return pd_fail(err, PD_EINVAL, "fe: ALE is not enabled (pd_fe_set_ale)");
    const size_t nn = fe->nn, ne = fe->ne;
    const size_t nq = fe_nq(fe);
    size_t moved = 0;
    if (x_target) {
        memcpy(fe->xn, x_target, 2 * nn * sizeof *fe->xn);
        for (size_t k = 0; k < nn; k++)
            moved += fe->xn[2 * k] != fe->x[2 * k] || fe->xn[2 * k + 1] != fe->x[2 * k + 1];
    } else {
        pd_ale_relax(&fe->grid, fe->ale_w, fe->size_ref, fe->movable, fe->x, fe->ale.move_cap, fe->xn, &moved);
    }
    if (moved_out) *moved_out = moved;
    if (!moved) return PD_OK;
    /* the elements with a moved node (only they change), packed on the team */
    static const int grp_tnm[PD_FE_NQ_TNM + PD_FE_NQ_DMG] = {0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                                             2, 3, 4, 5, 5, 5, 5, 6, 7, 8, 9};
    static const int grp_nh[PD_FE_NQ_NH + PD_FE_NQ_DMG] = {0, 0, 0, 0, 1, 1, 1, 1, 2, 3, 4, 5};
    fe_job job = {fe, 0, nq, {{0, PD_OK, 0}}};
    pd_team_run(fe->team, ne, PD_FE_CHUNK, pack_chunk, &job);
    const fe_fail *bad = first_failure(job.fail);
    if (bad && bad->inverted)
        return pd_fail(err, PD_ENUMERIC, "fe: element %zu is inverted at the remap (t = %g s)", bad->e, fe->t_s);
    if (bad) return pd_fail(err, PD_ENUMERIC, "fe: element %zu has a singular elastic part at the remap", bad->e);
    double ke0 = 0, ke1 = 0, psi0 = 0, psi1 = 0;
    for (size_t k = 0; k < nn; k++)
        ke0 += 0.5 * fe->m[k] * (fe->v[2 * k] * fe->v[2 * k] + fe->v[2 * k + 1] * fe->v[2 * k + 1]);
    for (size_t e = 0; e < ne; e++)
        if (fe->active[e]) psi0 += fe->psi[e];
    pd_status rc =
        pd_ale_remap_cells(&fe->grid, fe->x, fe->xn, fe->ale.order, fe->active, nq,
                           fe->mat.law == PD_FE_TNM ? grp_tnm : grp_nh, fe->emass, fe->q, fe->flux_r, fe->flux_z, err);
    if (rc) return rc;
    /* nodal masses sum M_e / 4 of the nodes around the changed elements */
    memcpy(fe->m_old, fe->m, nn * sizeof *fe->m);
    unsigned char *touched = fe->active + ne;
    memset(touched, 0, nn);
    for (size_t e = 0; e < ne; e++)
        if (fe->active[e])
            for (int i = 0; i < 4; i++)
                touched[fe->el[e].n[i]] = 1;
    for (size_t k = 0; k < nn; k++) {
        if (!touched[k]) continue;
        double m = 0;
        for (unsigned j = fe->n2e_start[k]; j < fe->n2e_start[k + 1]; j++)
            m += 0.25 * fe->emass[fe->n2e[j] >> 2];
        fe->m[k] = m;
    }
    pd_ale_remap_nodes(&fe->grid, fe->ale.order, fe->m_old, fe->m, fe->flux_r, fe->flux_z, fe->bc, fe->v);
    memcpy(fe->x, fe->xn, 2 * nn * sizeof *fe->x);
    inverse_mass(fe);
    pd_team_run(fe->team, ne, PD_FE_CHUNK, unpack_chunk, &job);
    for (size_t e = 0; e < ne; e++)
        if (fe->active[e]) psi1 += fe->psi[e];
    for (size_t k = 0; k < nn; k++)
        ke1 += 0.5 * fe->m[k] * (fe->v[2 * k] * fe->v[2 * k] + fe->v[2 * k + 1] * fe->v[2 * k + 1]);
    /* the ledger: the strain energy is what the remapped state stores; the difference is the remap's loss */
    fe->e_mat += psi1 - psi0;
    fe->e_ale -= (ke1 - ke0) + (psi1 - psi0);
    fe->remaps++;
    return PD_OK;
}
