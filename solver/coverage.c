/* coverage.c — deposition probability and first-layer area coverage (include/polydep/coverage.h).
 *
 * Method (docs/coverage.md). A particle deposits with probability P(eta) = Phi((eta - eta_c)/w): the
 * single-impact eta of the FE model is a mean, and the real impacts scatter about it (velocity spread,
 * size inside a slice, angle, roughness), taken as normal with standard deviation w in eta. The
 * covered fraction C of the surface grows as depositing particles land on bare polymer (Poisson,
 * research/coldspray.md section 4 and DESIGN.md section 2) and shrinks as rebounding particles knock
 * deposited ones off (the erosion of the first layer that the seed paper names as the second obstacle,
 * its section 1), with an eroded area proportional to the rebounding kinetic energy (1/G_e per J):
 *   dC/dm = a (1 - C) - b C   ->   C = a/(a+b) (1 - exp(-(a+b) m)).
 * Both right-hand terms are monotone: C rises with dose m and with every P_i, and falls when the same
 * mass comes in larger or denser particles (a ~ 1/(rho d32), b independent of size). */
#include <math.h>
#include <string.h>
#include <gsl/gsl_cdf.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_roots.h>
#include "polydep/coverage.h"

void pd_coverage_model_default(pd_coverage_model *m)
{
    m->eta_threshold = PD_COVERAGE_ETA_THRESHOLD;
    m->eta_width = PD_COVERAGE_ETA_WIDTH;
    m->erosion_energy_j_m2 = PD_COVERAGE_EROSION_J_M2;
}

double pd_coverage_probability(const pd_coverage_model *m, double eta)
{
    /* docs/coverage.md section 1: normal scatter of eta about the FE value */
    return gsl_cdf_ugaussian_P((eta - m->eta_threshold) / m->eta_width);
}

void pd_spray_default(pd_spray *s)
{
    s->feed_rate_kg_s = 1.0e-3 / 60.0; /* 1 g/min, assumed (not in the paper) */
    s->traverse_m_s = 0.1e-3;          /* paper section 2: 0.1 mm/s */
    s->spot_width_m = 5.0e-3;          /* assumed: jet width at 30 mm stand-off */
    s->passes = 1;
}

pd_status pd_spray_mass_per_area(const pd_spray *s, double *kg_m2, pd_error *err)
{
    if (!s || !kg_m2) return pd_fail(err, PD_EINVAL, "spray: NULL argument");
    if (!(s->feed_rate_kg_s >= 0 && s->feed_rate_kg_s < 1))
        return pd_fail(err, PD_EINVAL, "spray: feed rate must be in 0..1000 g/s, got %g kg/s", s->feed_rate_kg_s);
    if (!(s->traverse_m_s > 0 && s->traverse_m_s < 100))
        return pd_fail(err, PD_EINVAL, "spray: traverse speed must be in (0, 100) m/s, got %g m/s", s->traverse_m_s);
    if (!(s->spot_width_m > 0 && s->spot_width_m < 1))
        return pd_fail(err, PD_EINVAL, "spray: spot width must be in (0, 1) m, got %g m", s->spot_width_m);
    if (s->passes < 1 || s->passes > 10000)
        return pd_fail(err, PD_EINVAL, "spray: passes must be 1..10000, got %d", s->passes);
    /* a point on the track centre line receives feed / (traverse * width) per pass (top-hat spot) */
    *kg_m2 = (double)s->passes * s->feed_rate_kg_s / (s->traverse_m_s * s->spot_width_m);
    return PD_OK;
}

static const char *const warning_text[PD_COV_WARN_COUNT] = {
    "impact velocity outside 200..400 m/s, the range the coverage model was calibrated on",
    "particle density outside 6.5..10 g/cm3; the coverage model was calibrated on Sn (7.31) and "
    "Cu (8.96)",
    "Sauter diameter outside 3..35 um; the coverage model was calibrated on powders of 3.5 and 31 um",
    "dose below saturation: the dependence of coverage on dose comes from the model form, the "
    "calibration data were all at saturation",
    "coverage model constants differ from the calibrated ones",
};

const char *pd_coverage_warning_str(unsigned flag)
{
    for (int i = 0; i < PD_COV_WARN_COUNT; i++)
        if (flag == (1u << i)) return warning_text[i];
    return "unknown warning";
}

static pd_status check_model(const pd_coverage_model *m, pd_error *err)
{
    if (!(m->eta_threshold > 0 && m->eta_threshold < 1))
        return pd_fail(err, PD_EINVAL, "coverage: eta threshold must be in (0,1), got %g", m->eta_threshold);
    if (!(m->eta_width > 0 && m->eta_width < 1))
        return pd_fail(err, PD_EINVAL, "coverage: eta width must be in (0,1), got %g", m->eta_width);
    if (!(m->erosion_energy_j_m2 >= 0 && isfinite(m->erosion_energy_j_m2)))
        return pd_fail(err, PD_EINVAL, "coverage: erosion energy must be >= 0 J/m2, got %g", m->erosion_energy_j_m2);
    return PD_OK;
}

static pd_status check_input(const pd_coverage_input *in, int need_p, pd_error *err)
{
    if (!in || !in->nodes || !in->velocity_m_s || (need_p && !in->p_deposit))
        return pd_fail(err, PD_EINVAL, "coverage: NULL argument");
    if (in->n_nodes < 1 || in->n_nodes > PD_PSD_MAX_NODES)
        return pd_fail(err, PD_EINVAL, "coverage: node count must be 1..%d, got %zu", PD_PSD_MAX_NODES, in->n_nodes);
    if (!(in->density_kg_m3 > 0 && in->density_kg_m3 < 1e5))
        return pd_fail(err, PD_EINVAL, "coverage: density must be positive, got %g kg/m3", in->density_kg_m3);
    if (!(in->sauter_diameter_m > 0 && in->sauter_diameter_m < 1e-2))
        return pd_fail(err, PD_EINVAL, "coverage: Sauter diameter must be in (0, 10 mm), got %g m",
                       in->sauter_diameter_m);
    if (!(in->mass_per_area_kg_m2 >= 0 && isfinite(in->mass_per_area_kg_m2)))
        return pd_fail(err, PD_EINVAL, "coverage: dose must be >= 0 kg/m2, got %g", in->mass_per_area_kg_m2);
    for (size_t i = 0; i < in->n_nodes; i++) {
        if (need_p && !(in->p_deposit[i] >= 0 && in->p_deposit[i] <= 1))
            return pd_fail(err, PD_EINVAL, "coverage: P at node %zu must be in [0,1], got %g", i, in->p_deposit[i]);
        if (!(in->velocity_m_s[i] >= 0 && in->velocity_m_s[i] < 1e4))
            return pd_fail(err, PD_EINVAL,
                           "coverage: velocity at node %zu must be in 0..10000 m/s, "
                           "got %g",
                           i, in->velocity_m_s[i]);
    }
    return PD_OK;
}

/* The two rate coefficients with P either per node (p != NULL) or the same p_all everywhere. */
static void rates(const pd_coverage_model *m, const pd_coverage_input *in, const double *p, double p_all, double *a,
                  double *b)
{
    double area_per_kg = 1.5 / (in->density_kg_m3 * in->sauter_diameter_m);
    double sa = 0, sb = 0;
    for (size_t i = 0; i < in->n_nodes; i++) {
        double pi = p ? p[i] : p_all;
        double v = in->velocity_m_s[i];
        sa += pi * in->nodes[i].area_fraction;
        sb += (1 - pi) * in->nodes[i].mass_fraction * 0.5 * v * v;
    }
    /* DESIGN.md section 2: Lambda = (3/2) M_A / (rho d); docs/coverage.md: erosion by KE / G_e */
    *a = area_per_kg * sa;
    *b = m->erosion_energy_j_m2 > 0 ? sb / m->erosion_energy_j_m2 : 0.0;
}

static double coverage_of(double a, double b, double mass)
{
    double k = a + b;
    if (k <= 0) return 0.0;
    return a / k * -expm1(-k * mass);
}

pd_status pd_coverage_predict(const pd_coverage_model *m, const pd_coverage_input *in, pd_coverage_result *out,
                              pd_error *err)
{
    pd_status rc;
    if (!m || !out) return pd_fail(err, PD_EINVAL, "coverage: NULL argument");
    if ((rc = check_model(m, err)) || (rc = check_input(in, 1, err))) return rc;
    double a, b;
    rates(m, in, in->p_deposit, 0, &a, &b);
    memset(out, 0, sizeof *out);
    out->coverage = coverage_of(a, b, in->mass_per_area_kg_m2);
    out->saturation_coverage = a + b > 0 ? a / (a + b) : 0.0;
    out->projected_area_ratio = 1.5 * in->mass_per_area_kg_m2 / (in->density_kg_m3 * in->sauter_diameter_m);
    out->deposit_area_m2_kg = a;
    out->erosion_area_m2_kg = b;
    out->saturation_mass_kg_m2 = a + b > 0 ? log(100.0) / (a + b) : INFINITY;
    for (size_t i = 0; i < in->n_nodes; i++)
        if (in->velocity_m_s[i] < 199.5 || in->velocity_m_s[i] > 400.5) out->warnings |= PD_COV_WARN_VELOCITY;
    if (in->density_kg_m3 < 6500 || in->density_kg_m3 > 10000) out->warnings |= PD_COV_WARN_DENSITY;
    if (in->sauter_diameter_m < 3e-6 || in->sauter_diameter_m > 35e-6) out->warnings |= PD_COV_WARN_SIZE;
    if (a > 0 && in->mass_per_area_kg_m2 < out->saturation_mass_kg_m2) out->warnings |= PD_COV_WARN_DOSE;
    if (m->eta_threshold != PD_COVERAGE_ETA_THRESHOLD || m->eta_width != PD_COVERAGE_ETA_WIDTH ||
        m->erosion_energy_j_m2 != PD_COVERAGE_EROSION_J_M2)
        out->warnings |= PD_COV_WARN_MODEL;
    return PD_OK;
}

typedef struct {
    const pd_coverage_model *m;
    const pd_coverage_input *in;
    double target;
} eta_for_ctx;

static double eta_for_residual(double p, void *vctx)
{
    const eta_for_ctx *c = vctx;
    double a, b;
    rates(c->m, c->in, NULL, p, &a, &b);
    return coverage_of(a, b, c->in->mass_per_area_kg_m2) - c->target;
}

pd_status pd_coverage_eta_for(const pd_coverage_model *m, const pd_coverage_input *in, double target_coverage,
                              double *eta, pd_error *err)
{
    pd_status rc;
    if (!m || !eta) return pd_fail(err, PD_EINVAL, "coverage: NULL argument");
    if ((rc = check_model(m, err)) || (rc = check_input(in, 0, err))) return rc;
    if (!(target_coverage > 0 && target_coverage < 1))
        return pd_fail(err, PD_EINVAL, "coverage: target coverage must be in (0,1), got %g", target_coverage);
    eta_for_ctx ctx = {m, in, target_coverage};
    /* search P in [p_lo, p_hi]; P outside it maps to eta beyond +-8 w of eta_c */
    double p_lo = 1e-15, p_hi = 1 - 1e-15;
    if (eta_for_residual(p_hi, &ctx) < 0)
        return pd_fail(err, PD_ENOTFOUND,
                       "coverage: %.1f %% is out of reach at this dose even if every particle "
                       "deposits",
                       100 * target_coverage);
    if (eta_for_residual(p_lo, &ctx) > 0) {
        *eta = m->eta_threshold + m->eta_width * gsl_cdf_ugaussian_Pinv(p_lo);
        return PD_OK;
    }
    gsl_function f = {eta_for_residual, &ctx};
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    if (!s) return pd_fail(err, PD_ENOMEM, "coverage: out of memory");
    int status = gsl_root_fsolver_set(s, &f, p_lo, p_hi);
    double p = 0.5;
    for (int it = 0; status == GSL_SUCCESS && it < 200; it++) {
        status = gsl_root_fsolver_iterate(s);
        if (status) break;
        p = gsl_root_fsolver_root(s);
        double lo = gsl_root_fsolver_x_lower(s), hi = gsl_root_fsolver_x_upper(s);
        /* stop when P is resolved to 1e-6 of itself or of 1-P, whichever is finer */
        double scale = fmin(p, 1 - p);
        if (hi - lo < 1e-6 * scale + 1e-300) break;
    }
    gsl_root_fsolver_free(s);
    if (status) return pd_fail(err, PD_ENUMERIC, "coverage: root finding failed (%s)", gsl_strerror(status));
    *eta = m->eta_threshold + m->eta_width * gsl_cdf_ugaussian_Pinv(p);
    return PD_OK;
}

/* Table 4 of the seed paper (../shared/data/paper_table4_coverage.csv) with the paper's eta
 * statements: 300 m/s "0.8" (Sn) and "0.85" (Cu); 200 m/s "eta < 0.7" (paper section 4, text under
 * Table 4) with coverage "<2 %" / "<1 %". The 400 m/s rows ("> 0.8", 100 %) give no eta to fit. */
size_t pd_coverage_paper_cases(pd_coverage_case *cases, size_t max)
{
    static const struct {
        const char *label, *powder;
        double v, eta, cov;
        int bound;
    } rows[] = {
        {"Sn 300 m/s", "Sn", 300, 0.80, 0.2953, 0},
        {"Cu 300 m/s", "Cu", 300, 0.85, 0.2535, 0},
        {"Sn 200 m/s", "Sn", 200, 0.70, 0.02, 1},
        {"Cu 200 m/s", "Cu", 200, 0.70, 0.01, 1},
    };
    size_t n = 0;
    for (size_t i = 0; i < sizeof rows / sizeof rows[0] && n < max; i++) {
        pd_coverage_case *c = &cases[n];
        if (pd_psd_paper_powder(rows[i].powder, &c->psd, &c->density_kg_m3, NULL, NULL)) continue;
        c->label = rows[i].label;
        c->velocity_m_s = rows[i].v;
        c->eta = rows[i].eta;
        c->coverage = rows[i].cov;
        c->is_upper_bound = rows[i].bound;
        n++;
    }
    return n;
}

#define FIT_NODES 16

typedef struct {
    const pd_coverage_case *cases;
    size_t n;
    double mass;
    double eta_threshold;
} fit_ctx;

/* Model coverage of one case with the given model (eta the same at every node). */
static pd_status case_coverage(const pd_coverage_model *m, const pd_coverage_case *c, double mass, double *cov,
                               pd_error *err)
{
    pd_psd_node nodes[FIT_NODES];
    double p[FIT_NODES], v[FIT_NODES];
    pd_status rc = pd_psd_nodes(&c->psd, FIT_NODES, nodes, err);
    if (rc) return rc;
    double pe = pd_coverage_probability(m, c->eta);
    for (int i = 0; i < FIT_NODES; i++) {
        p[i] = pe;
        v[i] = c->velocity_m_s;
    }
    pd_coverage_input in = {c->density_kg_m3, pd_psd_sauter_m(&c->psd), nodes, FIT_NODES, p, v, mass};
    double a, b;
    if ((rc = check_input(&in, 1, err))) return rc;
    rates(m, &in, p, 0, &a, &b);
    *cov = coverage_of(a, b, mass);
    return PD_OK;
}

static double case_residual(double cov, const pd_coverage_case *c)
{
    double r = cov - c->coverage;
    return c->is_upper_bound ? fmax(r, 0.0) : r;
}

static int fit_f(const gsl_vector *x, void *vctx, gsl_vector *f)
{
    const fit_ctx *c = vctx;
    pd_coverage_model m = {c->eta_threshold, exp(gsl_vector_get(x, 0)), exp(gsl_vector_get(x, 1))};
    for (size_t i = 0; i < c->n; i++) {
        double cov;
        if (case_coverage(&m, &c->cases[i], c->mass, &cov, NULL)) return GSL_EDOM;
        gsl_vector_set(f, i, case_residual(cov, &c->cases[i]));
    }
    return GSL_SUCCESS;
}

pd_status pd_coverage_calibrate(const pd_coverage_case *cases, size_t n, double mass_per_area_kg_m2,
                                const pd_coverage_model *start, pd_coverage_fit *fit, pd_error *err)
{
    pd_status rc;
    if (!cases || !start || !fit) return pd_fail(err, PD_EINVAL, "coverage: NULL argument");
    if (n < 2 || n > 16) return pd_fail(err, PD_EINVAL, "coverage: calibration needs 2..16 cases, got %zu", n);
    if ((rc = check_model(start, err))) return rc;
    if (start->erosion_energy_j_m2 <= 0)
        return pd_fail(err, PD_EINVAL, "coverage: calibration needs a positive erosion start");
    fit_ctx ctx = {cases, n, mass_per_area_kg_m2, start->eta_threshold};
    gsl_multifit_nlinear_fdf fdf = {0};
    fdf.f = fit_f;
    fdf.n = n;
    fdf.p = 2;
    fdf.params = &ctx;
    gsl_multifit_nlinear_parameters params = gsl_multifit_nlinear_default_parameters();
    gsl_multifit_nlinear_workspace *w = gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &params, n, 2);
    gsl_vector *x = gsl_vector_alloc(2);
    if (!w || !x) {
        if (w) gsl_multifit_nlinear_free(w);
        if (x) gsl_vector_free(x);
        return pd_fail(err, PD_ENOMEM, "coverage: out of memory");
    }
    gsl_vector_set(x, 0, log(start->eta_width));
    gsl_vector_set(x, 1, log(start->erosion_energy_j_m2));
    int info = 0;
    int status = gsl_multifit_nlinear_init(x, &fdf, w);
    if (status == GSL_SUCCESS) status = gsl_multifit_nlinear_driver(200, 1e-12, 1e-12, 1e-14, NULL, NULL, &info, w);
    if (status == GSL_SUCCESS) {
        const gsl_vector *sol = gsl_multifit_nlinear_position(w);
        fit->model.eta_threshold = start->eta_threshold;
        fit->model.eta_width = exp(gsl_vector_get(sol, 0));
        fit->model.erosion_energy_j_m2 = exp(gsl_vector_get(sol, 1));
        fit->iterations = (int)gsl_multifit_nlinear_niter(w);
    }
    gsl_multifit_nlinear_free(w);
    gsl_vector_free(x);
    if (status != GSL_SUCCESS)
        return pd_fail(err, PD_ENUMERIC, "coverage: calibration did not converge (%s)", gsl_strerror(status));
    fit->n = n;
    double ss = 0;
    for (size_t i = 0; i < n; i++) {
        if ((rc = case_coverage(&fit->model, &cases[i], mass_per_area_kg_m2, &fit->coverage[i], err))) return rc;
        fit->residual[i] = case_residual(fit->coverage[i], &cases[i]);
        ss += fit->residual[i] * fit->residual[i];
    }
    fit->rms_residual = sqrt(ss / (double)n);
    return PD_OK;
}
