/* ale.c — mesh relaxation and conservative swept-face remap on the structured quad mesh (ale.h).
 *
 * Method (docs/impact.md section 3): Benson, "Computational methods in Lagrangian and Eulerian hydrocodes",
 * CMAME 99 (1992) 235, the split into a Lagrangian step and an advection (remap) step; element quantities
 * advected through the volumes swept by the element faces, first order (donor cell) or second order with van
 * Leer's limited slope (van Leer, JCP 23 (1977) 263), as LS-DYNA's "van Leer + HIS" and Abaqus/Explicit's
 * second-order advection; nodal momentum by the half-index shift, the element mass fluxes averaged onto the
 * dual mesh (Benson 1992; the same identity as CloverLeaf's advec_mom). */
#include "polydep/ale.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PD_ALE_QUAL_OK 0.8       /* element size / reference size above which an element needs no relaxation */
#define PD_ALE_QUAL_BAD 0.5      /* ... at and below which its nodes take the full relaxation move */
#define PD_ALE_SPREAD 12         /* the need to move spreads this many nodes out ... */
#define PD_ALE_SPREAD_DECAY 0.85 /* ... losing this factor per node */

void pd_ale_controls_defaults(pd_ale_controls *c)
{
    c->every_n = 20;
    c->move_cap = 0.25;
    c->order = 2;
    c->zone_r_m = 0;
    c->zone_depth_m = 0;
}

double pd_ale_polygon_volume(const double *r, const double *z, int n)
{
    /* Green's theorem: integral of r dA = 1/6 sum (r_k + r_k+1)(r_k z_k+1 - r_k+1 z_k) */
    double s = 0;
    for (int k = 0; k < n; k++) {
        int l = k + 1 == n ? 0 : k + 1;
        s += (r[k] + r[l]) * (r[k] * z[l] - r[l] * z[k]);
    }
    return s / 6.0;
}

/* fmax without the libm call (the smoother's spread takes it some 50 000 times a remap, the limiter's fmin
 * 20 times a face); the same result, NaN included: a NaN b gives a */
static double max2(double a, double b)
{
    return (a > b || b != b) ? a : b;
}

/* fmin the same way: a NaN b gives a */
static double min2(double a, double b)
{
    return (a < b || b != b) ? a : b;
}

/* |(a, b)| for the mesh's lengths and the log-stretch's radius, which neither overflow nor underflow */
static double norm2(double a, double b)
{
    return sqrt(a * a + b * b);
}

static double quad_volume(const double *x, const int nd[4])
{
    double r[4], z[4];
    for (int i = 0; i < 4; i++) {
        r[i] = x[2 * nd[i]];
        z[i] = x[2 * nd[i] + 1];
    }
    return pd_ale_polygon_volume(r, z, 4);
}

/* the volume swept by the edge a -> b of an element moving to a' -> b': polygon (a, a', b', b), positive when
 * the edge moves out of the element (the element gains that volume from its neighbour) */
static double swept_volume(const double *x, const double *xn, int a, int b)
{
    double r[4] = {x[2 * a], xn[2 * a], xn[2 * b], x[2 * b]};
    double z[4] = {x[2 * a + 1], xn[2 * a + 1], xn[2 * b + 1], x[2 * b + 1]};
    return pd_ale_polygon_volume(r, z, 4);
}

static void elem_nodes(const pd_ale_grid *g, int i, int j, int nd[4])
{
    int k = j * g->nr + i;
    nd[0] = k;
    nd[1] = k + 1;
    nd[2] = k + 1 + g->nr;
    nd[3] = k + g->nr;
}

pd_status pd_ale_weights(const pd_ale_grid *g, const double *x, double *w, pd_error *err)
{
    static const int di[4] = {-1, 1, 0, 0}, dj[4] = {0, 0, -1, 1};
    for (int j = 0; j < g->nz; j++)
        for (int i = 0; i < g->nr; i++) {
            int k = j * g->nr + i;
            for (int s = 0; s < 4; s++) {
                int ii = i + di[s], jj = j + dj[s];
                w[4 * k + s] = 0;
                if (ii < 0 || jj < 0 || ii >= g->nr || jj >= g->nz) continue;
                int l = jj * g->nr + ii;
                double len = hypot(x[2 * l] - x[2 * k], x[2 * l + 1] - x[2 * k + 1]);
                if (!(len > 0)) return pd_fail(err, PD_EINVAL, "ale: nodes %d and %d coincide", k, l);
                w[4 * k + s] = 1.0 / len;
            }
        }
    return PD_OK;
}

/* smallest corner Jacobian (cross product of the two edges at a corner) and their mean */
static void corner_quality(const double *x, const int nd[4], double *jmin, double *jmean)
{
    double mn = INFINITY, sum = 0;
    for (int c = 0; c < 4; c++) {
        int a = nd[c], b = nd[(c + 1) & 3], p = nd[(c + 3) & 3];
        double ar = x[2 * b] - x[2 * a], az = x[2 * b + 1] - x[2 * a + 1];
        double br = x[2 * p] - x[2 * a], bz = x[2 * p + 1] - x[2 * a + 1];
        double jc = ar * bz - az * br;
        sum += jc;
        if (jc < mn) mn = jc;
    }
    *jmin = mn;
    *jmean = 0.25 * sum;
}

double pd_ale_element_size(const double *x, const int nd[4])
{
    double r[4], z[4];
    for (int i = 0; i < 4; i++) {
        r[i] = x[2 * nd[i]];
        z[i] = x[2 * nd[i] + 1];
    }
    double A = 0.5 * ((r[2] - r[0]) * (z[3] - z[1]) + (r[1] - r[3]) * (z[2] - z[0]));
    double d02 = (r[2] - r[0]) * (r[2] - r[0]) + (z[2] - z[0]) * (z[2] - z[0]);
    double d13 = (r[3] - r[1]) * (r[3] - r[1]) + (z[3] - z[1]) * (z[3] - z[1]);
    return A / sqrt(max2(d02, d13));
}

/* a > b ? a : b for numbers that are not NaN: one maxsd, no branch */
static double maxd(double a, double b)
{
    return a > b ? a : b;
}

/* PD_ALE_SPREAD Gauss-Seidel sweeps need_k := max(need_k, decay max(4 neighbours)), in node order, on a copy
 * with a ring of zeros (pad, (nr + 2) (nz + 2)) so that the inner loop has no bounds test. need is in [0, 1]
 * (no NaN): max is then exact and order free, and the sweeps give the bounds-tested loop's values bit for bit
 * (a neighbour off the mesh counted as 0 changes no maximum of numbers >= 0). */
static void spread_need(int nr, int nz, double *need, double *pad)
{
    const size_t w = (size_t)nr + 2;
    memset(pad, 0, w * ((size_t)nz + 2) * sizeof *pad);
    for (int j = 0; j < nz; j++)
        memcpy(pad + (size_t)(j + 1) * w + 1, need + (size_t)j * (size_t)nr, (size_t)nr * sizeof *need);
    for (int pass = 0; pass < PD_ALE_SPREAD; pass++)
        for (int j = 0; j < nz; j++) {
            double *p = pad + (size_t)(j + 1) * w + 1;
            const double *dn = p - w, *up = p + w;
            for (int i = 0; i < nr; i++) {
                double mx = maxd(maxd(p[i - 1], p[i + 1]), maxd(dn[i], up[i]));
                p[i] = maxd(p[i], PD_ALE_SPREAD_DECAY * mx);
            }
        }
    for (int j = 0; j < nz; j++)
        memcpy(need + (size_t)j * (size_t)nr, pad + (size_t)(j + 1) * w + 1, (size_t)nr * sizeof *need);
}

void pd_ale_relax(const pd_ale_grid *g, const double *w, const double *size_ref, const unsigned char *movable,
                  const double *x, double move_cap, double *xn, size_t *moved)
{
    static const int di[4] = {-1, 1, 0, 0}, dj[4] = {0, 0, -1, 1};
    const int nr = g->nr, nz = g->nz;
    const size_t nn = (size_t)nr * (size_t)nz;
    memcpy(xn, x, 2 * nn * sizeof *x);
    *moved = 0;
    const size_t ne = (size_t)(nr - 1) * (size_t)(nz - 1);
    double *target = malloc(2 * nn * sizeof *target);
    double *alpha = malloc(nn * sizeof *alpha);
    double *qual = malloc(ne * sizeof *qual), *need = malloc(nn * sizeof *need);
    double *pad = malloc(((size_t)nr + 2) * ((size_t)nz + 2) * sizeof *pad);
    int *halved = malloc(nn * sizeof *halved);                    /* the last guard pass that changed the node's move */
    if (!target || !alpha || !qual || !need || !pad || !halved) { /* no relaxation: the mesh stays Lagrangian */
        free(pad);
        free(target);
        free(alpha);
        free(qual);
        free(need);
        free(halved);
        return;
    }
    /* how much each node needs to move: elements that kept PD_ALE_QUAL_OK of their reference size (the stable
     * step's length, A / longest diagonal) stay Lagrangian; below it the move grows to the full one at
     * PD_ALE_QUAL_BAD. Moving only where the mesh degrades keeps the remap's diffusion small. */
    for (size_t k = 0; k < nn; k++)
        need[k] = 0;
    for (int j = 0; j + 1 < nz; j++)
        for (int i = 0; i + 1 < nr; i++) {
            size_t e = (size_t)j * (size_t)(nr - 1) + (size_t)i;
            int nd[4];
            elem_nodes(g, i, j, nd);
            qual[e] = pd_ale_element_size(x, nd) / size_ref[e];
            double a = (PD_ALE_QUAL_OK - qual[e]) / (PD_ALE_QUAL_OK - PD_ALE_QUAL_BAD);
            a = fmin(1.0, fmax(0.0, a));
            for (int c = 0; c < 4; c++)
                need[nd[c]] = max2(need[nd[c]], a);
        }
    /* spread it a few nodes out with a decay, so that a compressed zone can hand its deformation to the
     * healthier mesh around it (the nodes there must move too): PD_ALE_SPREAD in-place sweeps in node order */
    spread_need(nr, nz, need, pad);
    for (int j = 0; j < nz; j++)
        for (int i = 0; i < nr; i++) {
            int k = j * nr + i;
            alpha[k] = 0;
            if (!movable[k] || !(need[k] > 0)) continue;
            /* reference-weighted averages along the two grid lines through the node, each applied only along
             * its own line's tangent (so that a row keeps its distance from a curved surface row); on the
             * reference mesh both are zero. On the axis the row line is radial and contributes nothing. */
            double dr = 0, dz = 0, hsum = 0;
            int nh = 0;
            for (int line = 0; line < 2; line++) {
                int s0 = 2 * line, s1 = 2 * line + 1; /* (west, east) or (south, north) */
                int i0 = i + di[s0], j0 = j + dj[s0], i1 = i + di[s1], j1 = j + dj[s1];
                if (i0 < 0 || j0 < 0 || i1 >= nr || j1 >= nz) continue;
                int l0 = j0 * nr + i0, l1 = j1 * nr + i1;
                double w0 = w[4 * k + s0], w1 = w[4 * k + s1];
                double tr = x[2 * l1] - x[2 * l0], tz = x[2 * l1 + 1] - x[2 * l0 + 1], tl = norm2(tr, tz);
                if (!(tl > 0)) continue;
                tr /= tl;
                tz /= tl;
                double gr = (w0 * x[2 * l0] + w1 * x[2 * l1]) / (w0 + w1) - x[2 * k];
                double gz = (w0 * x[2 * l0 + 1] + w1 * x[2 * l1 + 1]) / (w0 + w1) - x[2 * k + 1];
                double along = gr * tr + gz * tz;
                dr += along * tr;
                dz += along * tz;
                hsum += norm2(x[2 * l0] - x[2 * k], x[2 * l0 + 1] - x[2 * k + 1]) +
                        norm2(x[2 * l1] - x[2 * k], x[2 * l1 + 1] - x[2 * k + 1]);
                nh += 2;
            }
            if (!nh) continue;
            if (movable[k] == 2) dr = 0;
            double hmean = hsum / nh, d = norm2(dr, dz), cap = move_cap * hmean;
            if (!(d > 1e-3 * hmean)) continue; /* already smooth: the node stays, its elements stay bit-identical */
            if (d > cap) {
                dr *= cap / d;
                dz *= cap / d;
            }
            dr *= need[k];
            dz *= need[k];
            target[2 * k] = dr;
            target[2 * k + 1] = dz;
            alpha[k] = 1;
        }
    /* quality guard (LaGriT-like): halve the moves around an element whose corner would be worse than 0.2 of its
     * mean and worse than before, up to 4 times, then undo them. After the first pass only the elements with a
     * node changed in this pass or the one before are checked: the others have the positions they passed with
     * (the same moves as the full check, bit for bit). */
    for (size_t k = 0; k < nn; k++)
        halved[k] = -1;
    for (int it = 0; it <= 5; it++) {
        for (size_t k = 0; k < nn; k++) {
            xn[2 * k] = x[2 * k] + alpha[k] * (alpha[k] > 0 ? target[2 * k] : 0);
            xn[2 * k + 1] = x[2 * k + 1] + alpha[k] * (alpha[k] > 0 ? target[2 * k + 1] : 0);
        }
        if (it == 5) break;
        int bad = 0;
        for (int j = 0; j + 1 < nz; j++)
            for (int i = 0; i + 1 < nr; i++) {
                int nd[4];
                elem_nodes(g, i, j, nd);
                if (alpha[nd[0]] == 0 && alpha[nd[1]] == 0 && alpha[nd[2]] == 0 && alpha[nd[3]] == 0) continue;
                if (it > 0 && halved[nd[0]] < it - 1 && halved[nd[1]] < it - 1 && halved[nd[2]] < it - 1 &&
                    halved[nd[3]] < it - 1)
                    continue;
                double jn, mn, jo, mo;
                corner_quality(xn, nd, &jn, &mn);
                corner_quality(x, nd, &jo, &mo);
                /* no corner folds or falls below 0.2 of the mean unless it was already worse, and no element
                 * below PD_ALE_QUAL_OK gets smaller (its stable step would shrink) */
                size_t e = (size_t)j * (size_t)(nr - 1) + (size_t)i;
                double qn = pd_ale_element_size(xn, nd) / size_ref[e];
                int ok = jn > 0 && (jn >= 0.2 * mn || jn >= jo) && (qn >= qual[e] || qn >= PD_ALE_QUAL_OK);
                if (jo <= 0 && jn > jo) ok = 1; /* untangling a folded element is always welcome */
                if (ok) continue;
                bad = 1;
                for (int c = 0; c < 4; c++)
                    if (alpha[nd[c]] > 0) {
                        alpha[nd[c]] = it == 4 ? 0 : -0.5 * alpha[nd[c]];
                        halved[nd[c]] = it;
                    }
            }
        if (!bad) break;
        for (size_t k = 0; k < nn; k++)
            if (alpha[k] < 0) alpha[k] = -alpha[k]; /* a node is halved once per pass */
    }
    for (size_t k = 0; k < nn; k++)
        if (alpha[k] > 0) (*moved)++;
    free(target);
    free(alpha);
    free(qual);
    free(need);
    free(pad);
    free(halved);
}

/* van Leer limiter as a fraction of the downwind difference: phi = 2 r / (1 + r), r = upwind / downwind
 * difference; 0 at an extremum (van Leer 1977) */
static double vl_phi(double up, double down)
{
    if (!(up * down > 0)) return 0;
    return 2 * up / (up + down);
}

/* one limited face value per group of components (group[c], contiguous runs):
 * val_f = val_D + 0.5 (1 - c) phi (val_R - val_D), c the donor's Courant number, phi the smallest van Leer
 * fraction of the group; qu == NULL (no upwind neighbour) or order 1: the donor value */
static void face_values(size_t nq, const int *group, const double *qd, const double *qu, const double *qr,
                        double courant, int order, double *out)
{
    if (order < 2 || !qu) {
        memcpy(out, qd, nq * sizeof *qd);
        return;
    }
    double fac = 0.5 * (1 - fmin(1.0, fmax(0.0, courant)));
    size_t c = 0;
    while (c < nq) {
        size_t e = c + 1;
        while (e < nq && group[e] == group[c])
            e++;
        double phi = 2;
        int any = 0;
        for (size_t m = c; m < e; m++) {
            double down = qr[m] - qd[m];
            if (down == 0) continue;
            any = 1;
            phi = min2(phi, vl_phi(qd[m] - qu[m], down));
            if (phi == 0) break; /* an extremum in one component: the group is first order; the rest cannot lower it */
        }
        if (!any) phi = 0;
        for (size_t m = c; m < e; m++)
            out[m] = qd[m] + fac * phi * (qr[m] - qd[m]);
        c = e;
    }
}

pd_status pd_ale_remap_cells(const pd_ale_grid *g, const double *x, const double *xn, int order,
                             const unsigned char *active, size_t nq, const int *group, double *mass, double *q,
                             double *flux_r, double *flux_z, pd_error *err)
{
    const int nr = g->nr, nz = g->nz, ner = nr - 1;
    const size_t ne = (size_t)ner * (size_t)(nz - 1);
    memset(flux_r, 0, (size_t)(nz - 1) * (size_t)nr * sizeof *flux_r);
    memset(flux_z, 0, (size_t)nz * (size_t)ner * sizeof *flux_z);
    size_t w = nq + 1; /* density, then the quantities */
    double *rho = malloc(ne * sizeof *rho), *vol = malloc(ne * sizeof *vol);
    double *dm = calloc(ne * w, sizeof *dm);
    double *vd = malloc(3 * w * sizeof *vd), *fv = malloc(w * sizeof *fv);
    int *grp = malloc(w * sizeof *grp);
    pd_status rc = PD_OK;
    if (!rho || !vol || !dm || !vd || !fv || !grp) {
        rc = pd_fail(err, PD_ENOMEM, "ale: out of memory for the remap of %zu elements", ne);
        goto out;
    }
    grp[0] = -1;
    for (size_t c = 0; c < nq; c++)
        grp[c + 1] = group ? group[c] : (int)c;
    for (int j = 0; j + 1 < nz; j++)
        for (int i = 0; i < ner; i++) {
            size_t e = (size_t)j * (size_t)ner + (size_t)i;
            if (!active[e]) continue;
            int nd[4];
            elem_nodes(g, i, j, nd);
            vol[e] = quad_volume(x, nd);
            rho[e] = mass[e] / vol[e];
        }
    /* two face families: d = 0 radial faces (node line i, element row j), d = 1 axial faces (node row j,
     * element column i) */
    for (int d = 0; d < 2; d++) {
        int ni = d == 0 ? nr : ner, nj = d == 0 ? nz - 1 : nz;
        for (int j = 0; j < nj; j++)
            for (int i = 0; i < ni; i++) {
                /* the two elements (lo on the - side, hi on the + side) and the face nodes */
                int ilo = d == 0 ? i - 1 : i, jlo = d == 0 ? j : j - 1;
                int ihi = i, jhi = j;
                if (ilo < 0 || jlo < 0 || ihi >= ner || jhi >= nz - 1) continue; /* boundary face: no flux */
                size_t elo = (size_t)jlo * (size_t)ner + (size_t)ilo, ehi = (size_t)jhi * (size_t)ner + (size_t)ihi;
                if (!active[elo] || !active[ehi]) continue;
                int a, b;
                if (d == 0) { /* hi's west edge runs from (i, j + 1) to (i, j) */
                    a = (j + 1) * nr + i;
                    b = j * nr + i;
                } else { /* hi's south edge runs from (i, j) to (i + 1, j) */
                    a = j * nr + i;
                    b = j * nr + i + 1;
                }
                if (x[2 * a] == xn[2 * a] && x[2 * a + 1] == xn[2 * a + 1] && x[2 * b] == xn[2 * b] &&
                    x[2 * b + 1] == xn[2 * b + 1])
                    continue;
                double dv = swept_volume(x, xn, a, b); /* > 0: hi gains from lo */
                if (dv == 0) continue;
                size_t don = dv > 0 ? elo : ehi, rec = dv > 0 ? ehi : elo;
                /* the element upwind of the donor along the same line */
                long up = -1;
                if (d == 0) {
                    int iu = dv > 0 ? ilo - 1 : ihi + 1;
                    if (iu >= 0 && iu < ner) up = (long)jlo * ner + iu;
                } else {
                    int ju = dv > 0 ? jlo - 1 : jhi + 1;
                    if (ju >= 0 && ju < nz - 1) up = (long)ju * ner + ilo;
                }
                if (up >= 0 && !active[up]) up = -1;
                double *qd = vd, *qr = vd + w;
                qd[0] = rho[don];
                qr[0] = rho[rec];
                memcpy(qd + 1, q + don * nq, nq * sizeof *q);
                memcpy(qr + 1, q + rec * nq, nq * sizeof *q);
                double cour = fabs(dv) / vol[don];
                double *qu = NULL;
                if (up >= 0) {
                    qu = vd + 2 * w;
                    qu[0] = rho[up];
                    memcpy(qu + 1, q + (size_t)up * nq, nq * sizeof *q);
                }
                face_values(w, grp, qd, qu, qr, cour, order, fv);
                double dmass = fv[0] * dv; /* signed: towards hi */
                if (d == 0)
                    flux_r[(size_t)j * (size_t)nr + (size_t)i] = dmass;
                else
                    flux_z[(size_t)j * (size_t)ner + (size_t)i] = dmass;
                dm[ehi * w] += dmass;
                dm[elo * w] -= dmass;
                for (size_t c = 0; c < nq; c++) {
                    double f = fv[c + 1] * dmass;
                    dm[ehi * w + c + 1] += f;
                    dm[elo * w + c + 1] -= f;
                }
            }
    }
    for (size_t e = 0; e < ne; e++) {
        if (!active[e]) continue;
        int any = 0;
        for (size_t c = 0; c < w; c++)
            any |= dm[e * w + c] != 0;
        if (!any) continue; /* no face of it moved: bit-identical */
        double m1 = mass[e] + dm[e * w];
        if (!(m1 > 0.05 * mass[e])) {
            rc = pd_fail(err, PD_ENUMERIC,
                         "ale: element %zu would keep %.3g of its mass in a remap (mesh moved too far)", e,
                         m1 / mass[e]);
            goto out;
        }
        for (size_t c = 0; c < nq; c++)
            q[e * nq + c] = (mass[e] * q[e * nq + c] + dm[e * w + c + 1]) / m1;
        mass[e] = m1;
    }
out:
    free(rho);
    free(vol);
    free(dm);
    free(vd);
    free(fv);
    free(grp);
    return rc;
}

void pd_ale_remap_nodes(const pd_ale_grid *g, int order, const double *m_old, const double *m_new, const double *flux_r,
                        const double *flux_z, const unsigned char *fix, double *v)
{
    const int nr = g->nr, nz = g->nz, ner = nr - 1;
    const size_t nn = (size_t)nr * (size_t)nz;
    double *dp = calloc(2 * nn, sizeof *dp);
    unsigned char *hit = calloc(nn, 1);
    if (!dp || !hit) {
        free(dp);
        free(hit);
        return;
    }
    static const int grp[2] = {0, 0};
    for (int d = 0; d < 2; d++)
        for (int j = 0; j < (d == 0 ? nz : nz - 1); j++)
            for (int i = 0; i < (d == 0 ? nr - 1 : nr); i++) {
                /* dual flux from node lo = (i, j) to hi = (i + 1, j) (d = 0) or (i, j + 1) (d = 1): a quarter of
                 * the four element face fluxes around the dual face (the half-index shift) */
                double G = 0;
                if (d == 0) {
                    for (int jj = j - 1; jj <= j; jj++) {
                        if (jj < 0 || jj >= nz - 1) continue;
                        G += 0.25 * (flux_r[(size_t)jj * (size_t)nr + (size_t)i] +
                                     flux_r[(size_t)jj * (size_t)nr + (size_t)i + 1]);
                    }
                } else {
                    for (int ii = i - 1; ii <= i; ii++) {
                        if (ii < 0 || ii >= ner) continue;
                        G += 0.25 * (flux_z[(size_t)j * (size_t)ner + (size_t)ii] +
                                     flux_z[(size_t)(j + 1) * (size_t)ner + (size_t)ii]);
                    }
                }
                if (G == 0) continue;
                int lo = j * nr + i, hi = d == 0 ? lo + 1 : lo + nr;
                int don = G > 0 ? lo : hi, rec = G > 0 ? hi : lo;
                int up = -1;
                if (d == 0) {
                    int iu = G > 0 ? i - 1 : i + 2;
                    if (iu >= 0 && iu < nr) up = j * nr + iu;
                } else {
                    int ju = G > 0 ? j - 1 : j + 2;
                    if (ju >= 0 && ju < nz) up = ju * nr + i;
                }
                double vf[2];
                face_values(2, grp, v + 2 * don, up >= 0 ? v + 2 * up : NULL, v + 2 * rec, fabs(G) / m_old[don], order,
                            vf);
                dp[2 * hi] += G * vf[0];
                dp[2 * hi + 1] += G * vf[1];
                dp[2 * lo] -= G * vf[0];
                dp[2 * lo + 1] -= G * vf[1];
                hit[lo] = hit[hi] = 1;
            }
    for (size_t k = 0; k < nn; k++) {
        if (!hit[k]) continue;
        for (int c = 0; c < 2; c++) {
            if (fix[k] & (1u << c)) {
                v[2 * k + c] = 0;
                continue;
            }
            v[2 * k + c] = (m_old[k] * v[2 * k + c] + dp[2 * k + c]) / m_new[k];
        }
    }
    free(dp);
    free(hit);
}

/* f(A) = (f1 + f2)/2 I + (f1 - f2)/(l1 - l2) (A - m I) on the 2 x 2 block, eigenvalues l = m +- rad */
void pd_ale_sym_log(const double a[4], double out[4])
{
    double m = 0.5 * (a[0] + a[1]), d = 0.5 * (a[0] - a[1]), rad = norm2(d, a[2]);
    double x = rad / m;
    double mean = 0.5 * log((m - rad) * (m + rad));
    /* (log l1 - log l2) / (l1 - l2) = atanh(rad / m) / rad */
    double beta = x < 1e-8 ? 1.0 / m : atanh(x) / rad;
    out[0] = mean + beta * d;
    out[1] = mean - beta * d;
    out[2] = beta * a[2];
    out[3] = log(a[3]);
}

void pd_ale_sym_exp(const double h[4], double out[4])
{
    double m = 0.5 * (h[0] + h[1]), d = 0.5 * (h[0] - h[1]), rad = norm2(d, h[2]);
    double em = exp(m);
    /* (exp l1 - exp l2) / (l1 - l2) = exp(m) sinh(rad) / rad; sinh and cosh from one u = e^rad - 1:
     * sinh = u (u + 2) / (2 (u + 1)), cosh = 1 + u^2 / (2 (u + 1)), both without cancellation */
    double u = expm1(rad), w = 0.5 / (u + 1);
    double beta = rad < 1e-8 ? em : em * (u * (u + 2) * w) / rad;
    double mean = em * (1 + u * u * w);
    out[0] = mean + beta * d;
    out[1] = mean - beta * d;
    out[2] = beta * h[2];
    out[3] = exp(h[3]);
}
