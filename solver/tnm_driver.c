/* tnm_driver.c — uniaxial-stress and strain-path drivers for one TNM material point
 * (include/polydep/tnm_driver.h). The lateral strain of each step is found by a secant iteration on the
 * lateral stress; every trial runs the real implicit update on a copy of the state. */
#include <math.h>
#include <string.h>
#include "polydep/tnm_driver.h"

void pd_tnm_point_init(const pd_tnm_params *p, pd_tnm_point *pt)
{
    memset(pt, 0, sizeof *pt);
    pd_tnm_state_init(p, &pt->state);
    double k = pd_tnm_bulk_modulus_pa(p), g = pd_tnm_shear_modulus_pa(p);
    /* small-strain Poisson ratio (tnm.md sec. 1.9) as the first lateral guess */
    pt->lat_ratio = -(3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g));
}

/* Lateral stress for lateral strain x; st receives the trial state, sig the stress. */
static pd_status lateral(const pd_tnm_params *p, const pd_tnm_point *pt, double ax, double x, double dt_s,
                         pd_tnm_state *st, double sig[9])
{
    double f[9] = {0};
    f[0] = f[8] = exp(x);
    f[4] = exp(ax);
    *st = pt->state;
    return pd_tnm_update_axi(p, f, dt_s, st, sig);
}

pd_status pd_tnm_uniaxial_step(const pd_tnm_params *p, pd_tnm_point *pt, double ax_log_strain,
                               double dt_s, pd_error *err)
{
    double k = pd_tnm_bulk_modulus_pa(p), g = pd_tnm_shear_modulus_pa(p);
    double tol = 1e-10 * k;
    double dax = ax_log_strain - pt->ax_log_strain;
    double x0 = pt->lat_log_strain + pt->lat_ratio * dax;
    pd_tnm_state st0, st1;
    double s0[9], s1[9];
    if (lateral(p, pt, ax_log_strain, x0, dt_s, &st0, s0))
        return pd_fail(err, PD_ENUMERIC, "TNM update failed at axial strain %g", ax_log_strain);
    double g0 = s0[0];
    if (fabs(g0) > tol) {
        /* first secant point from the elastic lateral stiffness 2K + 2G/3 */
        double x1 = x0 - g0 / (2.0 * k + 2.0 * g / 3.0), g1;
        int it;
        for (it = 0; it < 60; it++) {
            if (lateral(p, pt, ax_log_strain, x1, dt_s, &st1, s1))
                return pd_fail(err, PD_ENUMERIC, "TNM update failed at axial strain %g", ax_log_strain);
            g1 = s1[0];
            if (fabs(g1) <= tol) break;
            double den = g1 - g0;
            double x2 = den != 0.0 ? x1 - g1 * (x1 - x0) / den : x1 - g1 / (2.0 * k);
            x0 = x1;
            g0 = g1;
            x1 = x2;
        }
        if (it == 60)
            return pd_fail(err, PD_ENUMERIC,
                           "uniaxial driver: lateral stress did not vanish at axial strain %g (%g Pa)",
                           ax_log_strain, g1);
        x0 = x1;
        st0 = st1;
        memcpy(s0, s1, sizeof s0);
    }
    if (dax != 0.0) pt->lat_ratio = (x0 - pt->lat_log_strain) / dax;
    pt->state = st0;
    pt->lat_log_strain = x0;
    pt->ax_log_strain = ax_log_strain;
    pt->time_s += dt_s;
    memcpy(pt->sigma_pa, s0, sizeof s0);
    return PD_OK;
}

pd_status pd_tnm_uniaxial_stress_step(const pd_tnm_params *p, pd_tnm_point *pt, double sigma_zz_pa,
                                      double dt_s, pd_error *err)
{
    double k = pd_tnm_bulk_modulus_pa(p), g = pd_tnm_shear_modulus_pa(p);
    double e0 = 9.0 * k * g / (3.0 * k + g), tol = 1e-10 * k;
    pd_tnm_point a = *pt, b;
    pd_status rc = pd_tnm_uniaxial_step(p, &a, pt->ax_log_strain, dt_s, err);
    if (rc) return rc;
    double x0 = pt->ax_log_strain, r0 = a.sigma_pa[4] - sigma_zz_pa;
    if (fabs(r0) <= tol) {
        *pt = a;
        return PD_OK;
    }
    double x1 = x0 - r0 / e0, r1 = r0;
    for (int it = 0; it < 60; it++) {
        b = *pt;
        rc = pd_tnm_uniaxial_step(p, &b, x1, dt_s, err);
        if (rc) return rc;
        r1 = b.sigma_pa[4] - sigma_zz_pa;
        if (fabs(r1) <= tol) {
            *pt = b;
            return PD_OK;
        }
        double den = r1 - r0, x2 = den != 0.0 ? x1 - r1 * (x1 - x0) / den : x1 - r1 / e0;
        x0 = x1;
        r0 = r1;
        x1 = x2;
    }
    return pd_fail(err, PD_ENUMERIC, "uniaxial driver: axial stress %g Pa not reached (residual %g Pa)",
                   sigma_zz_pa, r1);
}
