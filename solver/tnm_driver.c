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

pd_status pd_tnm_uniaxial_step(const pd_tnm_params *p, pd_tnm_point *pt, double ax_log_strain, double dt_s,
                               pd_error *err)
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
                           "uniaxial driver: lateral stress did not vanish at axial strain %g (%g Pa)", ax_log_strain,
                           g1);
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

pd_status pd_tnm_uniaxial_stress_step(const pd_tnm_params *p, pd_tnm_point *pt, double sigma_zz_pa, double dt_s,
                                      pd_error *err)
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
    return pd_fail(err, PD_ENUMERIC, "uniaxial driver: axial stress %g Pa not reached (residual %g Pa)", sigma_zz_pa,
                   r1);
}

/* ---- programs and paths ---- */

static int emit(pd_tnm_sample_fn fn, void *ctx, const pd_tnm_point *pt)
{
    if (!fn) return 0;
    pd_tnm_sample s = {
        .time_s = pt->time_s,
        .strain_zz = pt->ax_log_strain,
        .strain_rr = pt->lat_log_strain,
        .sigma_zz_pa = pt->sigma_pa[4],
        .sigma_rr_pa = pt->sigma_pa[0],
        .mu_b_pa = pt->state.mu_b_pa,
        .dissipated_j_m3 = pt->state.dissipated_j_m3,
        .fv_a_zz = pt->state.fv_a[4],
        .fv_b_zz = pt->state.fv_b[4],
    };
    return fn(ctx, &s);
}

#define CANCELED(err) pd_fail(err, PD_ECANCELED, "stress-strain run stopped by the caller")

/* Ramp the axial strain to `to` at |rate| in steps of at most de_max. */
static pd_status ramp_to(const pd_tnm_params *p, pd_tnm_point *pt, double to, double rate, double de_max,
                         pd_tnm_sample_fn fn, void *ctx, pd_error *err)
{
    double from = pt->ax_log_strain, span = to - from;
    long n = (long)ceil(fabs(span) / de_max - 1e-9);
    for (long i = 1; i <= n; i++) {
        double ax = from + span * (double)i / (double)n;
        pd_status rc = pd_tnm_uniaxial_step(p, pt, ax, fabs(span) / n / rate, err);
        if (rc) return rc;
        if (emit(fn, ctx, pt)) return CANCELED(err);
    }
    return PD_OK;
}

/* Geometric time steps over `duration`: strain held (stress_ctl 0) or zero axial stress (1). */
static pd_status hold(const pd_tnm_params *p, pd_tnm_point *pt, double duration, int per_decade, int stress_ctl,
                      pd_tnm_sample_fn fn, void *ctx, pd_error *err)
{
    double t0 = 1e-6 * duration, tt = 0;
    int n = 6 * per_decade;
    for (int i = 0; i <= n; i++) {
        double t1 = i == n ? duration : t0 * pow(10.0, (double)i / per_decade);
        pd_status rc = stress_ctl ? pd_tnm_uniaxial_stress_step(p, pt, 0.0, t1 - tt, err)
                                  : pd_tnm_uniaxial_step(p, pt, pt->ax_log_strain, t1 - tt, err);
        if (rc) return rc;
        tt = t1;
        if (emit(fn, ctx, pt)) return CANCELED(err);
    }
    return PD_OK;
}

pd_status pd_tnm_run_uniaxial(const pd_tnm_params *p, const pd_tnm_program *prog, pd_tnm_sample_fn fn, void *ctx,
                              pd_error *err)
{
    pd_status rc = pd_tnm_params_check(p, err);
    if (rc) return rc;
    double rate = prog->rate_per_s, de = prog->max_dstrain > 0 ? prog->max_dstrain : 2e-4;
    int per_dec = prog->hold_steps_per_decade > 0 ? prog->hold_steps_per_decade : 100;
    if (!(rate > 0) || !isfinite(rate)) return pd_fail(err, PD_EINVAL, "strain rate must be > 0 /s, got %g", rate);
    if (!isfinite(prog->strain_to) || prog->strain_to == 0 || fabs(prog->strain_to) > 3)
        return pd_fail(err, PD_EINVAL, "target true strain must be non-zero and within -3..3, got %g", prog->strain_to);
    if (!(prog->hold_s >= 0) || !(prog->recover_s >= 0) || !isfinite(prog->hold_s + prog->recover_s))
        return pd_fail(err, PD_EINVAL, "hold and recovery times must be >= 0 s");
    if (!(de <= 0.05)) return pd_fail(err, PD_EINVAL, "strain step must be <= 0.05, got %g", de);
    pd_tnm_point pt;
    pd_tnm_point_init(p, &pt);
    if (emit(fn, ctx, &pt)) return CANCELED(err);
    if ((rc = ramp_to(p, &pt, prog->strain_to, rate, de, fn, ctx, err))) return rc;
    if (prog->hold_s > 0 && (rc = hold(p, &pt, prog->hold_s, per_dec, 0, fn, ctx, err))) return rc;
    if (prog->unload) {
        /* reverse at the same rate until the axial stress changes sign, then land on zero stress */
        double dir = prog->strain_to > 0 ? -1.0 : 1.0, s_load = pt.sigma_pa[4];
        if (s_load * dir < 0) {
            for (long i = 0;; i++) {
                if (i > (long)(6.0 / de)) return pd_fail(err, PD_ENUMERIC, "unloading did not reach zero stress");
                pd_tnm_point nx = pt;
                if ((rc = pd_tnm_uniaxial_step(p, &nx, pt.ax_log_strain + dir * de, de / rate, err))) return rc;
                if (nx.sigma_pa[4] * s_load <= 0) {
                    /* the crossing lies in this step: reach zero stress in the matching time */
                    double frac = pt.sigma_pa[4] / (pt.sigma_pa[4] - nx.sigma_pa[4]);
                    if ((rc = pd_tnm_uniaxial_stress_step(p, &pt, 0.0, frac * de / rate, err))) return rc;
                    if (emit(fn, ctx, &pt)) return CANCELED(err);
                    break;
                }
                pt = nx;
                if (emit(fn, ctx, &pt)) return CANCELED(err);
            }
        }
        if (prog->recover_s > 0 && (rc = hold(p, &pt, prog->recover_s, per_dec, 1, fn, ctx, err))) return rc;
    }
    return PD_OK;
}

pd_status pd_tnm_run_path(const pd_tnm_params *p, const double *t, const double *eps, size_t n, int uniaxial,
                          double max_dstrain, pd_tnm_sample_fn fn, void *ctx, pd_error *err)
{
    pd_status rc = pd_tnm_params_check(p, err);
    if (rc) return rc;
    double de = max_dstrain > 0 ? max_dstrain : 2e-4;
    if (n == 0) return pd_fail(err, PD_EINVAL, "strain path has no points");
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(t[i]) || !isfinite(eps[3 * i]) || !isfinite(eps[3 * i + 1]) || !isfinite(eps[3 * i + 2]))
            return pd_fail(err, PD_EINVAL, "strain path point %zu is not finite", i + 1);
        if (i > 0 && !(t[i] > t[i - 1]))
            return pd_fail(err, PD_EINVAL, "strain path times must increase (point %zu: %g s after %g s)", i + 1, t[i],
                           t[i - 1]);
        if (fabs(eps[3 * i]) > 3 || fabs(eps[3 * i + 1]) > 3 || fabs(eps[3 * i + 2]) > 3)
            return pd_fail(err, PD_EINVAL, "strain path point %zu: true strains must be within -3..3", i + 1);
    }
    if (t[0] < 0) return pd_fail(err, PD_EINVAL, "strain path must start at time >= 0");
    pd_tnm_point pt;
    pd_tnm_point_init(p, &pt);
    if (emit(fn, ctx, &pt)) return CANCELED(err);
    double tp = 0, ep[3] = {0, 0, 0};
    for (size_t i = 0; i < n; i++) {
        const double *e = eps + 3 * i;
        double span = 0;
        for (int k = 0; k < 3; k++)
            if (uniaxial ? k == 1 : 1) span = fmax(span, fabs(e[k] - ep[k]));
        double dt = t[i] - tp;
        if (dt <= 0 && span == 0) continue; /* the starting point itself */
        if (dt <= 0) return pd_fail(err, PD_EINVAL, "strain path must start at time > 0 or at zero strain");
        long m = span > 0 ? (long)ceil(span / de - 1e-9) : 1;
        for (long j = 1; j <= m; j++) {
            double a = (double)j / (double)m;
            if (uniaxial) {
                rc = pd_tnm_uniaxial_step(p, &pt, ep[1] + a * (e[1] - ep[1]), dt / m, err);
            } else {
                double f[9] = {0}, sig[9];
                f[0] = exp(ep[0] + a * (e[0] - ep[0]));
                f[4] = exp(ep[1] + a * (e[1] - ep[1]));
                f[8] = exp(ep[2] + a * (e[2] - ep[2]));
                rc = pd_tnm_update_axi(p, f, dt / m, &pt.state, sig);
                if (rc) rc = pd_fail(err, rc, "TNM update failed at path point %zu", i + 1);
                pt.ax_log_strain = log(f[4]);
                pt.lat_log_strain = log(f[0]);
                pt.time_s += dt / m;
                memcpy(pt.sigma_pa, sig, sizeof sig);
            }
            if (rc) return rc;
            if (emit(fn, ctx, &pt)) return CANCELED(err);
        }
        tp = t[i];
        memcpy(ep, e, sizeof ep);
    }
    return PD_OK;
}
