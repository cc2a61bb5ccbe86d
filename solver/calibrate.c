/* calibrate.c — TNM parameter fitting (include/polydep/calibrate.h). */
#include <gsl/gsl_blas.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_vector.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "polydep/calibrate.h"
#include "polydep/tnm_driver.h"

static const struct {
    const char *name;
    size_t off;
} params[PD_CAL_N_PARAMS] = {
    {"mu_a", offsetof(pd_tnm_params, mu_a_pa)},
    {"lambda_lock", offsetof(pd_tnm_params, lambda_lock)},
    {"kappa", offsetof(pd_tnm_params, kappa_pa)},
    {"tau_hat_a", offsetof(pd_tnm_params, tau_hat_a_pa)},
    {"a", offsetof(pd_tnm_params, a_pressure)},
    {"m_a", offsetof(pd_tnm_params, m_a)},
    {"mu_bi", offsetof(pd_tnm_params, mu_bi_pa)},
    {"mu_bf", offsetof(pd_tnm_params, mu_bf_pa)},
    {"beta", offsetof(pd_tnm_params, beta)},
    {"tau_hat_b", offsetof(pd_tnm_params, tau_hat_b_pa)},
    {"m_b", offsetof(pd_tnm_params, m_b)},
    {"mu_c", offsetof(pd_tnm_params, mu_c_pa)},
    {"q", offsetof(pd_tnm_params, q)},
};

const char *pd_calib_param_name(pd_calib_param k)
{
    return k < PD_CAL_N_PARAMS ? params[k].name : "?";
}

pd_status pd_calib_param_from_name(const char *name, pd_calib_param *k, pd_error *err)
{
    for (int i = 0; i < PD_CAL_N_PARAMS; i++)
        if (!strcmp(name, params[i].name)) {
            *k = (pd_calib_param)i;
            return PD_OK;
        }
    return pd_fail(err, PD_EINVAL,
                   "unknown TNM parameter '%s' (mu_a, lambda_lock, kappa, tau_hat_a, a, m_a, mu_bi, mu_bf, beta, "
                   "tau_hat_b, m_b, mu_c, q)",
                   name);
}

double pd_calib_param_get(const pd_tnm_params *p, pd_calib_param k)
{
    return *(const double *)((const char *)p + params[k].off);
}

void pd_calib_param_set(pd_tnm_params *p, pd_calib_param k, double v)
{
    *(double *)((char *)p + params[k].off) = v;
}

/* ---- model curves ---- */

typedef struct samples {
    double *e, *s;
    size_t n, cap;
} samples;

static int keep(void *ctx, const pd_tnm_sample *x)
{
    samples *c = ctx;
    if (c->n == c->cap) return 1;
    c->e[c->n] = x->strain_zz;
    c->s[c->n] = x->sigma_zz_pa;
    c->n++;
    return 0;
}

/* Linear interpolation of stress at strain x (samples monotonic in strain, either direction). */
static double interp(const samples *c, double x)
{
    for (size_t i = 1; i < c->n; i++) {
        double a = c->e[i - 1], b = c->e[i];
        if ((x - a) * (x - b) <= 0 && a != b) return c->s[i - 1] + (c->s[i] - c->s[i - 1]) * (x - a) / (b - a);
    }
    return c->s[c->n - 1];
}

static double peak(const samples *c, double lo, double hi)
{
    double best = interp(c, lo), v = interp(c, hi);
    if (fabs(v) > fabs(best)) best = v;
    for (size_t i = 0; i < c->n; i++)
        if (c->e[i] >= lo && c->e[i] <= hi && fabs(c->s[i]) > fabs(best)) best = c->s[i];
    return best;
}

static int sign_of(const pd_calib_point *q)
{
    return q->strain_lo + q->strain_hi < 0 ? -1 : 1;
}

pd_status pd_calib_predict(const pd_tnm_params *p, const pd_calib_point *pts, size_t n, double max_dstrain,
                           double *model_pa, pd_error *err)
{
    double de = max_dstrain > 0 ? max_dstrain : 1e-3;
    char *done = calloc(n ? n : 1, 1);
    if (!done) return pd_fail(err, PD_ENOMEM, "calibrate: out of memory");
    pd_status rc = PD_OK;
    samples c = {0};
    for (size_t i = 0; i < n && !rc; i++) {
        if (done[i]) continue;
        /* one curve: every point with this rate and sign */
        int sg = sign_of(&pts[i]);
        double emax = 0;
        for (size_t j = i; j < n; j++)
            if (pts[j].rate_per_s == pts[i].rate_per_s && sign_of(&pts[j]) == sg)
                emax = fmax(emax, fmax(fabs(pts[j].strain_lo), fabs(pts[j].strain_hi)));
        size_t need = (size_t)ceil(emax / de) + 8;
        if (need > c.cap) {
            free(c.e);
            free(c.s);
            c.e = malloc(need * sizeof *c.e);
            c.s = malloc(need * sizeof *c.s);
            c.cap = need;
            if (!c.e || !c.s) {
                rc = pd_fail(err, PD_ENOMEM, "calibrate: out of memory");
                break;
            }
        }
        c.n = 0;
        pd_tnm_program prog = {.rate_per_s = pts[i].rate_per_s, .strain_to = sg * emax, .max_dstrain = de};
        rc = pd_tnm_run_uniaxial(p, &prog, keep, &c, err);
        if (rc) break;
        for (size_t j = i; j < n; j++) {
            if (pts[j].rate_per_s != pts[i].rate_per_s || sign_of(&pts[j]) != sg) continue;
            double lo = fmin(pts[j].strain_lo, pts[j].strain_hi), hi = fmax(pts[j].strain_lo, pts[j].strain_hi);
            model_pa[j] = lo == hi ? interp(&c, lo) : peak(&c, lo, hi);
            done[j] = 1;
        }
    }
    free(c.e);
    free(c.s);
    free(done);
    return rc;
}

/* ---- bounded reparametrisation ---- */

typedef struct fit_ctx {
    const pd_tnm_params *start;
    const pd_calib_point *pts;
    size_t n;
    const pd_calib_options *opt;
    int idx[PD_CAL_N_PARAMS]; /* fitted parameter of each unknown */
    int np;
    double lo[PD_CAL_N_PARAMS], hi[PD_CAL_N_PARAMS];
    double de;
    double *model;
} fit_ctx;

static double logistic(double z)
{
    return 1.0 / (1.0 + exp(-z));
}

static void default_bounds(const pd_tnm_params *st, int k, double *lo, double *hi)
{
    double v = pd_calib_param_get(st, (pd_calib_param)k);
    switch (k) {
    case PD_CAL_M_A:
    case PD_CAL_M_B:
        *lo = 1.0;
        *hi = 100.0;
        break;
    case PD_CAL_LAMBDA_LOCK:
        *lo = 1.05;
        *hi = 20.0;
        break;
    case PD_CAL_A:
    case PD_CAL_Q:
        *lo = 0.0;
        *hi = 2.0;
        break;
    default:
        *lo = v > 0 ? v / 20.0 : 1e3;
        *hi = v > 0 ? v * 20.0 : 1e10;
        break;
    }
}

/* Effective bounds of parameter k given the current partner values (mu_Bf <= mu_Bi, tau_A <= tau_B). */
static void eff_bounds(const fit_ctx *c, const pd_tnm_params *p, int k, double *lo, double *hi)
{
    *lo = c->lo[k];
    *hi = c->hi[k];
    const int *fit = c->opt->fit;
    if (k == PD_CAL_MU_BF) *hi = fmin(*hi, p->mu_bi_pa);
    if (k == PD_CAL_TAU_HAT_A) *hi = fmin(*hi, p->tau_hat_b_pa);
    if (k == PD_CAL_MU_BI && !fit[PD_CAL_MU_BF]) *lo = fmax(*lo, p->mu_bf_pa);
    if (k == PD_CAL_TAU_HAT_B && !fit[PD_CAL_TAU_HAT_A]) *lo = fmax(*lo, p->tau_hat_a_pa);
    if (*hi < *lo) *hi = *lo;
}

static double map_to(double z, double lo, double hi)
{
    double s = logistic(z), v = lo > 0 ? exp(log(lo) + (log(hi) - log(lo)) * s) : lo + (hi - lo) * s;
    return fmin(fmax(v, lo), hi); /* exactly within the bounds despite rounding */
}

static double map_from(double v, double lo, double hi)
{
    double s;
    if (hi <= lo) return 0.0;
    if (lo > 0)
        s = (log(v) - log(lo)) / (log(hi) - log(lo));
    else
        s = (v - lo) / (hi - lo);
    s = fmin(fmax(s, 1e-6), 1 - 1e-6);
    return log(s / (1 - s));
}

/* Parameters from the unknowns: partners first (mu_Bi, tau_B), then mu_Bf, tau_A capped by them. */
static void params_of(const fit_ctx *c, const gsl_vector *x, pd_tnm_params *p)
{
    *p = *c->start;
    for (int pass = 0; pass < 2; pass++)
        for (int j = 0; j < c->np; j++) {
            int k = c->idx[j];
            int late = k == PD_CAL_MU_BF || k == PD_CAL_TAU_HAT_A;
            if (late != pass) continue;
            double lo, hi;
            eff_bounds(c, p, k, &lo, &hi);
            pd_calib_param_set(p, (pd_calib_param)k, map_to(gsl_vector_get(x, j), lo, hi));
        }
}

static double young(const pd_tnm_params *p)
{
    double g = pd_tnm_shear_modulus_pa(p), k = pd_tnm_bulk_modulus_pa(p);
    return 9.0 * k * g / (3.0 * k + g);
}

static int resid(const gsl_vector *x, void *data, gsl_vector *f)
{
    fit_ctx *c = data;
    pd_tnm_params p;
    params_of(c, x, &p);
    pd_error err;
    int bad = pd_calib_predict(&p, c->pts, c->n, c->de, c->model, &err) != PD_OK;
    for (size_t i = 0; i < c->n; i++) {
        double w = c->pts[i].weight > 0 ? c->pts[i].weight : 1.0;
        double r = bad ? 10.0 : (c->model[i] - c->pts[i].stress_pa) / fabs(c->pts[i].stress_pa);
        gsl_vector_set(f, i, w * r);
    }
    if (c->opt->modulus_target_pa > 0) {
        double w = c->opt->modulus_weight > 0 ? c->opt->modulus_weight : 1.0;
        gsl_vector_set(f, c->n, w * (young(&p) - c->opt->modulus_target_pa) / c->opt->modulus_target_pa);
    }
    return GSL_SUCCESS;
}

/* Forward-difference Jacobian with a fixed step in z (GSL's own scales the step by |z|, too small near
 * z = 0 against the model's solver noise). */
#define JAC_H 1e-5

static int jac(const gsl_vector *x, void *data, gsl_matrix *J)
{
    fit_ctx *c = data;
    size_t nres = J->size1;
    gsl_vector *f0 = gsl_vector_alloc(nres), *f1 = gsl_vector_alloc(nres), *xh = gsl_vector_alloc(x->size);
    if (!f0 || !f1 || !xh) {
        if (f0) gsl_vector_free(f0);
        if (f1) gsl_vector_free(f1);
        if (xh) gsl_vector_free(xh);
        return GSL_ENOMEM;
    }
    resid(x, data, f0);
    for (int j = 0; j < c->np; j++) {
        gsl_vector_memcpy(xh, x);
        gsl_vector_set(xh, j, gsl_vector_get(x, j) + JAC_H);
        resid(xh, data, f1);
        for (size_t i = 0; i < nres; i++)
            gsl_matrix_set(J, i, j, (gsl_vector_get(f1, i) - gsl_vector_get(f0, i)) / JAC_H);
    }
    gsl_vector_free(f0);
    gsl_vector_free(f1);
    gsl_vector_free(xh);
    return GSL_SUCCESS;
}

static void stats(const pd_calib_point *pts, size_t n, const double *model, pd_calib_result *res)
{
    res->n_curves = 0;
    double mean = 0, sst = 0, ssr = 0;
    res->worst_rel_all = 0;
    for (size_t i = 0; i < n; i++)
        mean += pts[i].stress_pa / n;
    for (size_t i = 0; i < n; i++) {
        sst += (pts[i].stress_pa - mean) * (pts[i].stress_pa - mean);
        ssr += (model[i] - pts[i].stress_pa) * (model[i] - pts[i].stress_pa);
        res->worst_rel_all = fmax(res->worst_rel_all, fabs(model[i] - pts[i].stress_pa) / fabs(pts[i].stress_pa));
    }
    res->r2_all = sst > 0 ? 1 - ssr / sst : NAN;
    for (size_t i = 0; i < n; i++) {
        int sg = sign_of(&pts[i]), c;
        for (c = 0; c < res->n_curves; c++)
            if (res->curve[c].rate_per_s == pts[i].rate_per_s && res->curve[c].sign == sg) break;
        if (c < res->n_curves || res->n_curves == PD_CALIB_MAX_CURVES) continue;
        pd_calib_curve *cv = &res->curve[res->n_curves++];
        memset(cv, 0, sizeof *cv);
        cv->rate_per_s = pts[i].rate_per_s;
        cv->sign = sg;
        double m = 0, t = 0, r = 0;
        for (size_t j = 0; j < n; j++)
            if (pts[j].rate_per_s == cv->rate_per_s && sign_of(&pts[j]) == sg) {
                m += pts[j].stress_pa;
                cv->n_points++;
            }
        m /= cv->n_points;
        for (size_t j = 0; j < n; j++) {
            if (pts[j].rate_per_s != cv->rate_per_s || sign_of(&pts[j]) != sg) continue;
            double d = model[j] - pts[j].stress_pa;
            t += (pts[j].stress_pa - m) * (pts[j].stress_pa - m);
            r += d * d;
            cv->worst_abs_pa = fmax(cv->worst_abs_pa, fabs(d));
            cv->worst_rel = fmax(cv->worst_rel, fabs(d) / fabs(pts[j].stress_pa));
        }
        cv->r2 = (cv->n_points >= 2 && t > 0) ? 1 - r / t : NAN;
    }
}

/* The fit's unknowns and bounds for a start set and options (shared by the fit and its covariance). */
static pd_status ctx_init(fit_ctx *cp, const pd_tnm_params *start, const pd_calib_point *pts, size_t n,
                          const pd_calib_options *opt, pd_error *err)
{
    memset(cp, 0, sizeof *cp);
    fit_ctx c = {.start = start, .pts = pts, .n = n, .opt = opt, .de = opt->max_dstrain > 0 ? opt->max_dstrain : 1e-3};
    for (int k = 0; k < PD_CAL_N_PARAMS; k++) {
        if (!opt->fit[k]) continue;
        c.idx[c.np++] = k;
        if (opt->lo[k] == 0 && opt->hi[k] == 0)
            default_bounds(start, k, &c.lo[k], &c.hi[k]);
        else {
            c.lo[k] = opt->lo[k];
            c.hi[k] = opt->hi[k];
        }
        double v = pd_calib_param_get(start, (pd_calib_param)k);
        if (!(c.lo[k] >= 0) || !(c.hi[k] > c.lo[k]))
            return pd_fail(err, PD_EINVAL, "calibrate: bounds of %s must satisfy 0 <= lo < hi", params[k].name);
        if (!(v >= c.lo[k] && v <= c.hi[k]))
            return pd_fail(err, PD_EINVAL, "calibrate: start value of %s (%g) is outside its bounds %g..%g",
                           params[k].name, v, c.lo[k], c.hi[k]);
    }
    *cp = c;
    return PD_OK;
}

pd_status pd_calibrate(const pd_tnm_params *start, const pd_calib_point *pts, size_t n, const pd_calib_options *opt,
                       pd_calib_result *res, double *model_pa, pd_error *err)
{
    memset(res, 0, sizeof *res);
    pd_status rc = pd_tnm_params_check(start, err);
    if (rc) return rc;
    if (n == 0) return pd_fail(err, PD_EINVAL, "calibrate: no data points");
    for (size_t i = 0; i < n; i++) {
        const pd_calib_point *q = &pts[i];
        if (!(q->rate_per_s > 0) || !isfinite(q->rate_per_s) || !isfinite(q->strain_lo) || !isfinite(q->strain_hi) ||
            !isfinite(q->stress_pa) || q->stress_pa == 0 || q->strain_lo * q->strain_hi < 0 ||
            (q->strain_lo == 0 && q->strain_hi == 0) || fabs(q->strain_lo) > 3 || fabs(q->strain_hi) > 3 ||
            !(q->weight >= 0))
            return pd_fail(
                err, PD_EINVAL,
                "calibrate: data point %zu is invalid (rate > 0, strain non-zero within -3..3, stress non-zero)",
                i + 1);
        if (q->stress_pa * (q->strain_lo + q->strain_hi) < 0)
            return pd_fail(err, PD_EINVAL, "calibrate: data point %zu has stress and strain of opposite sign", i + 1);
    }
    fit_ctx c;
    if ((rc = ctx_init(&c, start, pts, n, opt, err))) return rc;
    size_t nres = n + (opt->modulus_target_pa > 0 ? 1 : 0);
    if (c.np == 0) return pd_fail(err, PD_EINVAL, "calibrate: choose at least one parameter to fit");
    if ((size_t)c.np > nres)
        return pd_fail(err, PD_EINVAL, "calibrate: %d parameters but only %zu data points", c.np, nres);
    double *model = malloc(n * sizeof *model);
    gsl_vector *x = gsl_vector_alloc(c.np);
    gsl_multifit_nlinear_parameters fp = gsl_multifit_nlinear_default_parameters();
    fp.trs = gsl_multifit_nlinear_trs_lm;
    gsl_multifit_nlinear_workspace *w =
        model && x ? gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &fp, nres, c.np) : NULL;
    if (!w) {
        rc = pd_fail(err, PD_ENOMEM, "calibrate: out of memory");
        goto out;
    }
    c.model = model;
    /* start: late parameters mapped against the start values of their partners */
    for (int j = 0; j < c.np; j++) {
        int k = c.idx[j];
        double lo, hi;
        eff_bounds(&c, start, k, &lo, &hi);
        gsl_vector_set(x, j, map_from(pd_calib_param_get(start, (pd_calib_param)k), lo, hi));
    }
    gsl_multifit_nlinear_fdf fdf = {.f = resid, .df = jac, .fvv = NULL, .n = nres, .p = (size_t)c.np, .params = &c};
    if (gsl_multifit_nlinear_init(x, &fdf, w) != GSL_SUCCESS) {
        rc = pd_fail(err, PD_ENUMERIC, "calibrate: could not start the fit");
        goto out;
    }
    double chi;
    gsl_blas_ddot(gsl_multifit_nlinear_residual(w), gsl_multifit_nlinear_residual(w), &chi);
    res->cost_start = 0.5 * chi;
    int info = 0, st = gsl_multifit_nlinear_driver(opt->max_iter > 0 ? opt->max_iter : 200, 1e-10, 1e-10, 0.0, NULL,
                                                   NULL, &info, w);
    if (st != GSL_SUCCESS && st != GSL_EMAXITER && st != GSL_ENOPROG) {
        rc = pd_fail(err, PD_ENUMERIC, "calibrate: the fit failed (%s)", gsl_strerror(st));
        goto out;
    }
    res->converged = st == GSL_SUCCESS;
    if (getenv("PD_CAL_DEBUG")) fprintf(stderr, "gsl status %d (%s) info %d\n", st, gsl_strerror(st), info);
    res->iterations = (int)gsl_multifit_nlinear_niter(w);
    gsl_blas_ddot(gsl_multifit_nlinear_residual(w), gsl_multifit_nlinear_residual(w), &chi);
    res->cost_end = 0.5 * chi;
    params_of(&c, gsl_multifit_nlinear_position(w), &res->fitted);
    rc = pd_calib_predict(&res->fitted, pts, n, c.de, model, err);
    if (rc) goto out;
    stats(pts, n, model, res);
    res->modulus_pa = young(&res->fitted);
    if (model_pa) memcpy(model_pa, model, n * sizeof *model);
out:
    if (w) gsl_multifit_nlinear_free(w);
    if (x) gsl_vector_free(x);
    free(model);
    return rc;
}

/* ---- covariance of the fit and an ensemble drawn from it ---- */

/* Where a fitted parameter sits between its bounds, 0..1 on the fit's map (log or linear). */
static double bound_fraction(double v, double lo, double hi)
{
    if (hi <= lo) return 0.0;
    return lo > 0 ? (log(v) - log(lo)) / (log(hi) - log(lo)) : (v - lo) / (hi - lo);
}

/* A fit context over the free unknowns only: bounds from the start set (as in the fit), parameters held
 * at their fitted values (on_bound[k] marks the fitted ones held on a bound). */
static pd_status covar_ctx(fit_ctx *c, pd_calib_options *opt2, const pd_tnm_params *start, const pd_tnm_params *fitted,
                           const pd_calib_point *pts, size_t n, const pd_calib_options *opt, const int *on_bound,
                           pd_error *err)
{
    *opt2 = *opt;
    for (int k = 0; k < PD_CAL_N_PARAMS; k++)
        if (on_bound[k]) opt2->fit[k] = 0;
    int any = 0;
    for (int k = 0; k < PD_CAL_N_PARAMS; k++)
        any |= opt2->fit[k];
    if (!any) return pd_fail(err, PD_EINVAL, "calibration covariance: every fitted parameter sits on a bound");
    pd_status rc = ctx_init(c, start, pts, n, opt2, err);
    if (rc) return rc;
    c->start = fitted; /* the base of params_of: held parameters keep their fitted values */
    return PD_OK;
}

pd_status pd_calib_covariance(const pd_tnm_params *start, const pd_tnm_params *fitted, const pd_calib_point *pts,
                              size_t n, const pd_calib_options *opt, pd_calib_covar *cv, pd_error *err)
{
    memset(cv, 0, sizeof *cv);
    if (!start || !fitted || !pts || !opt || n == 0)
        return pd_fail(err, PD_EINVAL, "calibration covariance: start, fitted set, points and options are needed");
    pd_status rc = pd_tnm_params_check(fitted, err);
    if (rc) return rc;
    fit_ctx full;
    if ((rc = ctx_init(&full, start, pts, n, opt, err))) return rc;
    for (int j = 0; j < full.np; j++) {
        int k = full.idx[j];
        double lo, hi;
        eff_bounds(&full, fitted, k, &lo, &hi);
        double f = bound_fraction(pd_calib_param_get(fitted, (pd_calib_param)k), lo, hi);
        cv->on_bound[k] = f < PD_CALIB_ON_BOUND || f > 1.0 - PD_CALIB_ON_BOUND;
    }
    fit_ctx c;
    pd_calib_options opt2;
    if ((rc = covar_ctx(&c, &opt2, start, fitted, pts, n, opt, cv->on_bound, err))) return rc;
    size_t nres = n + (opt->modulus_target_pa > 0 ? 1 : 0);
    if ((size_t)c.np >= nres)
        return pd_fail(err, PD_EINVAL, "calibration covariance: %d free parameters need more than %zu residuals", c.np,
                       nres);
    double *model = malloc(n * sizeof *model);
    gsl_vector *x = gsl_vector_alloc(c.np), *f = gsl_vector_alloc(nres);
    gsl_matrix *J = gsl_matrix_alloc(nres, c.np), *C = gsl_matrix_alloc(c.np, c.np);
    if (!model || !x || !f || !J || !C) {
        rc = pd_fail(err, PD_ENOMEM, "calibration covariance: out of memory");
        goto out;
    }
    c.model = model;
    cv->np = c.np;
    for (int j = 0; j < c.np; j++) {
        int k = c.idx[j];
        double lo, hi;
        eff_bounds(&c, fitted, k, &lo, &hi);
        cv->idx[j] = k;
        cv->z[j] = map_from(pd_calib_param_get(fitted, (pd_calib_param)k), lo, hi);
        gsl_vector_set(x, j, cv->z[j]);
    }
    if (resid(x, &c, f) != GSL_SUCCESS || jac(x, &c, J) != GSL_SUCCESS) {
        rc = pd_fail(err, PD_ENUMERIC, "calibration covariance: the model could not be evaluated at the fitted set");
        goto out;
    }
    double ss;
    gsl_blas_ddot(f, f, &ss);
    cv->dof = (int)nres - c.np;
    /* Bates & Watts (1988) eq. 2.6: s^2 = S(theta_hat) / (N - P) */
    cv->s2 = ss / cv->dof;
    /* (J^T J)^-1 by column-pivoted QR; directions with |R_kk| <= 1e-8 |R_11| are left out (zero variance) */
    if (gsl_multifit_nlinear_covar(J, 1e-8, C) != GSL_SUCCESS) {
        rc = pd_fail(err, PD_ENUMERIC, "calibration covariance: (J^T J)^-1 failed");
        goto out;
    }
    pd_tnm_params p0;
    params_of(&c, x, &p0);
    for (int i = 0; i < c.np; i++) {
        for (int j = 0; j < c.np; j++)
            cv->cov[i][j] = cv->s2 * gsl_matrix_get(C, i, j);
        /* delta method: sd(p) = |dp/dz| sd(z), dp/dz by central differences of the map */
        double h = 1e-4, zi = gsl_vector_get(x, i);
        pd_tnm_params pa, pb;
        gsl_vector_set(x, i, zi + h);
        params_of(&c, x, &pa);
        gsl_vector_set(x, i, zi - h);
        params_of(&c, x, &pb);
        gsl_vector_set(x, i, zi);
        int k = c.idx[i];
        double v = pd_calib_param_get(&p0, (pd_calib_param)k);
        double dpdz =
            (pd_calib_param_get(&pa, (pd_calib_param)k) - pd_calib_param_get(&pb, (pd_calib_param)k)) / (2 * h);
        cv->rel_sd[k] = v != 0 ? fabs(dpdz) * sqrt(fmax(cv->cov[i][i], 0.0)) / fabs(v) : 0.0;
    }
out:
    free(model);
    if (x) gsl_vector_free(x);
    if (f) gsl_vector_free(f);
    if (J) gsl_matrix_free(J);
    if (C) gsl_matrix_free(C);
    return rc;
}

pd_status pd_calib_draw_z(const pd_calib_covar *cv, int n_members, unsigned long seed, double *z_out, pd_error *err)
{
    if (!cv || cv->np < 1 || cv->np > PD_CAL_N_PARAMS || n_members < 1 || !z_out)
        return pd_fail(err, PD_EINVAL, "ensemble: need a covariance with 1..%d unknowns and at least one member",
                       PD_CAL_N_PARAMS);
    int np = cv->np;
    pd_status rc = PD_OK;
    gsl_matrix *A = gsl_matrix_alloc(np, np), *V = gsl_matrix_alloc(np, np);
    gsl_vector *lam = gsl_vector_alloc(np);
    gsl_eigen_symmv_workspace *w = gsl_eigen_symmv_alloc(np);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!A || !V || !lam || !w || !rng) {
        rc = pd_fail(err, PD_ENOMEM, "ensemble: out of memory");
        goto out;
    }
    for (int i = 0; i < np; i++)
        for (int j = 0; j < np; j++)
            gsl_matrix_set(A, i, j, 0.5 * (cv->cov[i][j] + cv->cov[j][i]));
    /* C = V diag(lambda) V^T; z = z_hat + V diag(sqrt(max(lambda, 0))) u, u ~ N(0, I): a normal law with
     * covariance C, also when C is only semi-definite */
    if (gsl_eigen_symmv(A, lam, V, w) != GSL_SUCCESS) {
        rc = pd_fail(err, PD_ENUMERIC, "ensemble: eigen-decomposition of the covariance failed");
        goto out;
    }
    gsl_rng_set(rng, seed);
    for (int m = 0; m < n_members; m++) {
        double u[PD_CAL_N_PARAMS];
        for (int j = 0; j < np; j++)
            u[j] = gsl_ran_gaussian(rng, 1.0) * sqrt(fmax(gsl_vector_get(lam, j), 0.0));
        for (int i = 0; i < np; i++) {
            double z = cv->z[i];
            for (int j = 0; j < np; j++)
                z += gsl_matrix_get(V, i, j) * u[j];
            z_out[(size_t)m * np + i] = z;
        }
    }
out:
    if (A) gsl_matrix_free(A);
    if (V) gsl_matrix_free(V);
    if (lam) gsl_vector_free(lam);
    if (w) gsl_eigen_symmv_free(w);
    if (rng) gsl_rng_free(rng);
    return rc;
}

pd_status pd_calib_ensemble(const pd_tnm_params *start, const pd_tnm_params *fitted, const pd_calib_options *opt,
                            const pd_calib_covar *cv, int n_members, unsigned long seed, pd_tnm_params *members,
                            pd_error *err)
{
    if (!start || !fitted || !opt || !cv || !members)
        return pd_fail(err, PD_EINVAL, "ensemble: start, fitted set, options and covariance are needed");
    /* one dummy point: ctx_init needs points only for the fit, the map uses bounds alone */
    pd_calib_point dummy = {.rate_per_s = 1, .strain_lo = -0.1, .strain_hi = -0.1, .stress_pa = -1};
    fit_ctx c;
    pd_calib_options opt2;
    pd_status rc = covar_ctx(&c, &opt2, start, fitted, &dummy, 1, opt, cv->on_bound, err);
    if (rc) return rc;
    if (c.np != cv->np)
        return pd_fail(err, PD_EINVAL, "ensemble: the covariance has %d unknowns, the options give %d", cv->np, c.np);
    double *z = malloc((size_t)n_members * (cv->np > 0 ? cv->np : 1) * sizeof *z);
    if (!z) return pd_fail(err, PD_ENOMEM, "ensemble: out of memory");
    if ((rc = pd_calib_draw_z(cv, n_members, seed, z, err))) {
        free(z);
        return rc;
    }
    for (int m = 0; m < n_members && !rc; m++) {
        gsl_vector_view x = gsl_vector_view_array(z + (size_t)m * cv->np, cv->np);
        params_of(&c, &x.vector, &members[m]);
        rc = pd_tnm_params_check(&members[m], err);
    }
    free(z);
    return rc;
}
