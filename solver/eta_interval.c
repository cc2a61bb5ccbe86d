/* eta_interval.c — an interval around eta from named parts, and the verdict (include/polydep/eta_interval.h). */
#include <math.h>
#include "polydep/eta_interval.h"

pd_status pd_eta_interval(double eta, const pd_eta_parts *p, double *lo, double *hi, pd_error *err)
{
    if (!isfinite(eta)) return pd_fail(err, PD_EINVAL, "eta interval: eta must be finite");
    double below2 = 0, above2 = 0;
    if (p && p->has_discretisation) {
        if (!(p->discretisation >= 0))
            return pd_fail(err, PD_EINVAL, "eta interval: the discretisation part must be >= 0, got %g",
                           p->discretisation);
        below2 += p->discretisation * p->discretisation;
        above2 += p->discretisation * p->discretisation;
    }
    if (p && p->has_material) {
        if (!(p->material_lo <= p->material_hi))
            return pd_fail(err, PD_EINVAL, "eta interval: material range %g..%g is reversed", p->material_lo,
                           p->material_hi);
        double b = fmax(eta - p->material_lo, 0.0), a = fmax(p->material_hi - eta, 0.0);
        below2 += b * b;
        above2 += a * a;
    }
    if (p && p->has_interpolation) {
        if (!(p->interpolation >= 0))
            return pd_fail(err, PD_EINVAL, "eta interval: the interpolation part must be >= 0, got %g",
                           p->interpolation);
        below2 += p->interpolation * p->interpolation;
        above2 += p->interpolation * p->interpolation;
    }
    /* GUM (JCGM 100:2008) sec. 5.1.2: uncorrelated contributions add in quadrature */
    *lo = fmax(eta - sqrt(below2), 0.0);
    *hi = fmin(eta + sqrt(above2), 1.0);
    if (*lo > eta) *lo = eta; /* eta itself outside [0, 1]: keep it inside its own interval */
    if (*hi < eta) *hi = eta;
    return PD_OK;
}

pd_eta_verdict pd_eta_verdict_of(double lo, double hi, double threshold)
{
    if (lo > threshold) return PD_VERDICT_DEPOSIT;
    if (hi <= threshold) return PD_VERDICT_REBOUND;
    return PD_VERDICT_BORDERLINE;
}

const char *pd_eta_verdict_str(pd_eta_verdict v)
{
    switch (v) {
    case PD_VERDICT_DEPOSIT:
        return "deposit";
    case PD_VERDICT_REBOUND:
        return "rebound";
    default:
        return "borderline";
    }
}

double pd_eta_interval_sd(double eta, double lo, double hi, double threshold)
{
    /* the side that reaches towards the threshold decides how uncertain the verdict is */
    double half = eta > threshold ? eta - lo : hi - eta;
    /* 1.645: the 95 % quantile of the standard normal, so +-1.645 s holds 90 % */
    return fmax(half, 0.0) / 1.645;
}
