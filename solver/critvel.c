/* critvel.c — lowest crossing of a threshold by sampling and Brent's method (include/polydep/critvel.h). */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_roots.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "polydep/critvel.h"

typedef struct search {
    pd_critvel_fn fn;
    void *ctx;
    double threshold;
    int cap;
    pd_critvel_result *res;
    pd_status rc; /* first failure of the callback, or the evaluation cap */
    pd_error *err;
} search;

/* y(x), from the evaluations already made when x was evaluated before (Brent's set() re-evaluates the
 * bracket's ends); every new evaluation is recorded. */
static pd_status eval(search *s, double x, double *y)
{
    pd_critvel_result *r = s->res;
    for (int i = 0; i < r->n_evals; i++)
        if (r->x[i] == x) {
            *y = r->y[i];
            return PD_OK;
        }
    if (r->n_evals >= s->cap)
        return pd_fail(s->err, PD_ENUMERIC, "critical value: more than %d evaluations needed (raise max_evals or tol)",
                       s->cap);
    pd_status rc = s->fn(s->ctx, x, y, s->err);
    if (rc) return rc;
    if (!isfinite(*y)) return pd_fail(s->err, PD_ENUMERIC, "critical value: the response at %g is not finite", x);
    r->x[r->n_evals] = x;
    r->y[r->n_evals] = *y;
    r->n_evals++;
    return PD_OK;
}

/* GSL's view: y - threshold. After a failure it returns 0 (finite, so GSL raises nothing) and the
 * iteration loop stops on s->rc before using it. */
static double gsl_f(double x, void *data)
{
    search *s = data;
    double y = 0;
    if (s->rc) return 0.0;
    s->rc = eval(s, x, &y);
    return s->rc ? 0.0 : y - s->threshold;
}

/* The lowest known crossing among the evaluations inside [from, to]: hi the smallest evaluated x at or
 * above the threshold, lo the largest evaluated x below it and below hi. */
static void lowest_bracket(const pd_critvel_result *r, double threshold, double from, double to, double *lo,
                           double *y_lo, double *hi, double *y_hi)
{
    *hi = to;
    for (int i = 0; i < r->n_evals; i++)
        if (r->x[i] >= from && r->x[i] <= to && r->y[i] >= threshold && r->x[i] <= *hi) *hi = r->x[i], *y_hi = r->y[i];
    *lo = from;
    for (int i = 0; i < r->n_evals; i++)
        if (r->x[i] >= from && r->x[i] < *hi && r->y[i] < threshold && r->x[i] >= *lo) *lo = r->x[i], *y_lo = r->y[i];
}

pd_status pd_critvel_find(pd_critvel_fn fn, void *ctx, double threshold, const pd_critvel_options *opt,
                          pd_critvel_result *res, pd_error *err)
{
    memset(res, 0, sizeof *res);
    res->x_crit = res->bracket_lo = res->bracket_hi = res->y_lo = res->y_hi = NAN;
    if (!fn || !opt || !isfinite(threshold))
        return pd_fail(err, PD_EINVAL,
                       "critical value: a response function, options and a finite threshold are needed");
    if (!(opt->x_hi > opt->x_lo) || !isfinite(opt->x_lo) || !isfinite(opt->x_hi) || !(opt->step > 0) || !(opt->tol > 0))
        return pd_fail(err, PD_EINVAL, "critical value: need x_lo < x_hi, step > 0 and tol > 0 (got %g..%g, %g, %g)",
                       opt->x_lo, opt->x_hi, opt->step, opt->tol);
    int cap = opt->max_evals > 0 && opt->max_evals < PD_CRITVEL_MAX_EVALS ? opt->max_evals : PD_CRITVEL_MAX_EVALS;
    double n_samples = ceil((opt->x_hi - opt->x_lo) / opt->step - 1e-9) + 1;
    if (n_samples > cap)
        return pd_fail(err, PD_EINVAL, "critical value: %g samples of step %g over %g..%g exceed the cap of %d",
                       n_samples, opt->step, opt->x_lo, opt->x_hi, cap);
    search s = {.fn = fn, .ctx = ctx, .threshold = threshold, .cap = cap, .res = res, .err = err};

    /* 1. bracket: sample upward until the response first reaches the threshold */
    double lo = opt->x_lo, y_lo, hi = lo, y_hi = NAN;
    pd_status rc = eval(&s, lo, &y_lo);
    if (rc) return rc;
    if (y_lo >= threshold) {
        res->outcome = PD_CRITVEL_BELOW_RANGE;
        return PD_OK;
    }
    for (int i = 1;; i++) {
        hi = fmin(opt->x_lo + i * opt->step, opt->x_hi);
        if ((rc = eval(&s, hi, &y_hi))) return rc;
        if (y_hi >= threshold) break;
        if (hi >= opt->x_hi) {
            res->outcome = PD_CRITVEL_ABOVE_RANGE;
            return PD_OK;
        }
        lo = hi;
        y_lo = y_hi;
    }
    res->outcome = PD_CRITVEL_FOUND;
    res->sample_lo = lo;
    res->sample_hi = hi;
    res->sample_y_lo = y_lo;
    res->sample_y_hi = y_hi;

    /* 2. Brent on the bracket (Brent 1973 ch. 4): inverse quadratic interpolation, secant and bisection,
     * keeping a sign change, so the bracket shrinks on any function, smooth or not */
    res->x_crit = y_hi == threshold ? hi : NAN;
    if (y_hi > threshold && hi - lo > opt->tol) {
        gsl_root_fsolver *solver = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
        if (!solver) return pd_fail(err, PD_ENOMEM, "critical value: out of memory");
        gsl_function F = {.function = gsl_f, .params = &s};
        int st = gsl_root_fsolver_set(solver, &F, lo, hi);
        while (!s.rc && st == GSL_SUCCESS) {
            st = gsl_root_fsolver_iterate(solver);
            if (s.rc || st != GSL_SUCCESS) break;
            res->x_crit = gsl_root_fsolver_root(solver);
            lowest_bracket(res, threshold, res->sample_lo, res->sample_hi, &lo, &y_lo, &hi, &y_hi);
            if (hi - lo <= opt->tol ||
                gsl_root_test_interval(gsl_root_fsolver_x_lower(solver), gsl_root_fsolver_x_upper(solver), opt->tol,
                                       0) == GSL_SUCCESS)
                break;
        }
        gsl_root_fsolver_free(solver);
        if (s.rc) return s.rc;
        if (st != GSL_SUCCESS)
            return pd_fail(err, PD_ENUMERIC, "critical value: Brent's method failed on %g..%g (%s)", lo, hi,
                           gsl_strerror(st));
    }
    /* Brent may stop on an exact hit of the threshold with the known bracket still wide: bisect it down */
    while (hi - lo > opt->tol) {
        double mid = 0.5 * (lo + hi), y;
        if ((rc = eval(&s, mid, &y))) return rc;
        if (y >= threshold)
            hi = mid, y_hi = y;
        else
            lo = mid, y_lo = y;
        if (!(y > threshold) && !(y < threshold)) res->x_crit = mid;
    }
    if (!isfinite(res->x_crit)) res->x_crit = hi;
    /* the estimate lies in the closed bracket whose ends were evaluated */
    res->x_crit = fmin(fmax(res->x_crit, lo), hi);
    res->bracket_lo = lo;
    res->bracket_hi = hi;
    res->y_lo = y_lo;
    res->y_hi = y_hi;
    return PD_OK;
}

const char *pd_critvel_outcome_str(pd_critvel_outcome o)
{
    return o == PD_CRITVEL_FOUND ? "found" : o == PD_CRITVEL_BELOW_RANGE ? "below_range" : "above_range";
}

pd_status pd_critvel_interval(const pd_critvel_result *res, double y_half_lo, double y_half_hi, double *x_lo_out,
                              double *x_hi_out, pd_error *err)
{
    if (!res || res->outcome != PD_CRITVEL_FOUND)
        return pd_fail(err, PD_EINVAL, "critical value interval: no crossing was found");
    if (!(y_half_lo >= 0) || !(y_half_hi >= 0))
        return pd_fail(err, PD_EINVAL, "critical value interval: response half-widths must be >= 0");
    /* first-order propagation dx = dy / (dy/dx), the slope from the sampling bracket (one step wide, so a
     * step in the response does not make it infinite) */
    double slope = (res->sample_y_hi - res->sample_y_lo) / (res->sample_hi - res->sample_lo);
    if (!(slope > 0) || !isfinite(slope))
        return pd_fail(err, PD_EINVAL, "critical value interval: the response does not rise across the bracket");
    /* a response higher than computed reaches the threshold earlier: the upper half-width moves x down */
    *x_lo_out = fmin(res->x_crit - y_half_hi / slope, res->bracket_lo);
    *x_hi_out = fmax(res->x_crit + y_half_lo / slope, res->bracket_hi);
    return PD_OK;
}

typedef struct pressure_ctx {
    pd_nozzle_input in;
} pressure_ctx;

static pd_status impact_velocity_at(void *ctx, double p0_pa, double *v, pd_error *err)
{
    pressure_ctx *c = ctx;
    c->in.p0_pa = p0_pa;
    pd_nozzle_result r;
    pd_status rc = pd_nozzle_solve(&c->in, &r, err);
    if (rc) return rc;
    *v = r.impact_velocity_m_s;
    return PD_OK;
}

pd_status pd_critvel_pressure(const pd_nozzle_input *in, double velocity_m_s, double p_lo_pa, double p_hi_pa,
                              double step_pa, double tol_pa, pd_critvel_result *res, pd_error *err)
{
    if (!in || !(velocity_m_s > 0))
        return pd_fail(err, PD_EINVAL, "lowest pressure: need spray settings and a velocity > 0, got %g m/s",
                       velocity_m_s);
    pressure_ctx c = {.in = *in};
    pd_critvel_options opt = {.x_lo = p_lo_pa, .x_hi = p_hi_pa, .step = step_pa, .tol = tol_pa};
    return pd_critvel_find(impact_velocity_at, &c, velocity_m_s, &opt, res, err);
}

/* ---- a powder (critvel.h) ---- */

typedef struct at_size {
    pd_critvel_size_fn fn;
    void *ctx;
    double diameter_m;
} at_size;

static pd_status size_response(void *ctx, double x, double *y, pd_error *err)
{
    at_size *a = ctx;
    return a->fn(a->ctx, a->diameter_m, x, y, err);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

pd_status pd_critvel_powder(pd_critvel_size_fn fn, void *ctx, double threshold, const pd_critvel_options *opt,
                            const pd_psd_node *nodes, size_t n, const double *q, size_t nq,
                            pd_critvel_powder_result *res, pd_error *err)
{
    memset(res, 0, sizeof *res);
    if (!fn || !nodes || n < 1 || n > PD_PSD_MAX_NODES)
        return pd_fail(err, PD_EINVAL, "critical velocity of a powder: 1 to %d size nodes, got %zu", PD_PSD_MAX_NODES,
                       n);
    if (!q || nq < 1 || nq > PD_CRITVEL_FRACTIONS_MAX)
        return pd_fail(err, PD_EINVAL, "critical velocity of a powder: 1 to %d mass fractions, got %zu",
                       PD_CRITVEL_FRACTIONS_MAX, nq);
    for (size_t i = 0; i < nq; i++)
        if (!(q[i] > 0 && q[i] < 1))
            return pd_fail(err, PD_EINVAL, "a mass fraction lies strictly between 0 and 1 (0.9: 90 %%), got %g", q[i]);
    /* each node's crossing: -inf below the range, +inf above, so that the sort puts them at the ends */
    double v[PD_PSD_MAX_NODES];
    for (size_t i = 0; i < n; i++) {
        at_size a = {.fn = fn, .ctx = ctx, .diameter_m = nodes[i].diameter_m};
        pd_critvel_result r;
        pd_status rc = pd_critvel_find(size_response, &a, threshold, opt, &r, err);
        if (rc) {
            memset(res, 0, sizeof *res);
            return rc;
        }
        res->node_outcome[i] = r.outcome;
        res->node_x_crit[i] = r.outcome == PD_CRITVEL_FOUND ? r.x_crit : NAN;
        res->node_evals[i] = r.n_evals;
        v[i] = r.outcome == PD_CRITVEL_FOUND ? r.x_crit : r.outcome == PD_CRITVEL_BELOW_RANGE ? -INFINITY : INFINITY;
    }
    res->n_nodes = n;
    qsort(v, n, sizeof v[0], cmp_double);
    /* F(v_(k)) = (k - 1/2) / n, linear between: v_q at t = q n + 1/2 (docs/critical-velocity.md sec. 5) */
    for (size_t i = 0; i < nq; i++) {
        double t = q[i] * (double)n + 0.5, x;
        size_t k = (size_t)floor(t);
        if (k < 1)
            x = v[0];
        else if (k >= n)
            x = v[n - 1];
        else if (t == (double)k)
            x = v[k - 1];
        else if (!isfinite(v[k]) || !isfinite(v[k - 1])) /* between a node out of the range and another */
            x = v[k] == INFINITY ? v[k] : v[k - 1];
        else
            x = v[k - 1] + (t - (double)k) * (v[k] - v[k - 1]);
        res->fraction[i] = q[i];
        res->fraction_outcome[i] = isfinite(x) ? PD_CRITVEL_FOUND
                                   : x < 0     ? PD_CRITVEL_BELOW_RANGE
                                               : PD_CRITVEL_ABOVE_RANGE;
        res->fraction_x[i] = isfinite(x) ? x : NAN;
    }
    res->n_fractions = nq;
    return PD_OK;
}
