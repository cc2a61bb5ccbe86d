/* nozzle.c — gas flow through a conical de Laval nozzle and particle acceleration to impact
 * (include/polydep/nozzle.h).
 *
 * Method. The gas is a perfect gas in steady quasi-1-D isentropic flow (research/coldspray.md 2.1):
 * the local area ratio A(x)/A* of the cone fixes the supersonic Mach number, and T, p, rho, u follow
 * from the stagnation state. Past the exit the jet is taken as fully expanded to ambient pressure
 * (velocity u_j from the stagnation state), constant over a potential core of length
 * D_e (4.2 + 1.1 M_j^2) and decaying as 1/x beyond it (round-jet similarity). In front of the
 * substrate a stagnation layer one exit diameter thick carries the gas through a normal shock (if the
 * jet is still supersonic there) and brings it linearly to rest at the wall (coldspray.md 2.3: the
 * shock layer slows mainly fine and light particles). The particle is a sphere at the inlet
 * temperature, driven only by drag, C_D from Henderson (1976, coldspray.md 2.2):
 *   m dv/dt = (pi d^2 / 8) rho C_D |u - v| (u - v),   written in x: dv/dx = 3 rho C_D |u-v|(u-v) / (4 rho_p d v)
 * integrated with gsl_odeiv2 (RKF45, adaptive) segment by segment, from the throat to the wall; in
 * the stagnation layer in time instead of x, because a fine particle may never reach the wall. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include <gsl/gsl_roots.h>
#include "polydep/nozzle.h"

static const struct {
    const char *name, *alias;
    double gamma, r;
} gases[] = {
    /* research/coldspray.md section 2.1 */
    {"air", "air", 1.40, 287.05},
    {"nitrogen", "n2", 1.40, 296.8},
    {"helium", "he", 1.667, 2077.1},
};

pd_status pd_nozzle_gas_from_name(const char *name, pd_gas *gas, pd_error *err)
{
    for (int i = 0; i < 3; i++)
        if (name && (strcmp(name, gases[i].name) == 0 || strcmp(name, gases[i].alias) == 0)) {
            *gas = (pd_gas)i;
            return PD_OK;
        }
    return pd_fail(err, PD_EINVAL, "nozzle: unknown gas '%s' (air, nitrogen, helium)", name ? name : "(null)");
}

const char *pd_nozzle_gas_name(pd_gas gas)
{
    return (unsigned)gas < 3 ? gases[gas].name : "unknown";
}

void pd_nozzle_gas_constants(pd_gas gas, double *gamma, double *r_j_kg_k)
{
    int i = (unsigned)gas < 3 ? (int)gas : 0;
    if (gamma) *gamma = gases[i].gamma;
    if (r_j_kg_k) *r_j_kg_k = gases[i].r;
}

/* Dynamic viscosity, Pa s (research/coldspray.md section 2.1). */
static double viscosity(pd_gas gas, double t_k)
{
    if (t_k < 20) t_k = 20;
    switch (gas) {
    case PD_GAS_HELIUM:
        return 1.87e-5 * pow(t_k / 273.0, 0.668);
    case PD_GAS_NITROGEN:
        return 1.663e-5 * pow(t_k / 273.15, 1.5) * (273.15 + 107.0) / (t_k + 107.0);
    default:
        return 1.716e-5 * pow(t_k / 273.15, 1.5) * (273.15 + 110.4) / (t_k + 110.4);
    }
}

/* GENERIC presets. Low pressure: research/coldspray.md 2.2 nozzle A (2.5 -> 3.0 mm, 100 mm), near
 * ideal expansion at 0.6 MPa. High pressure: coldspray.md 2.4, HPCS throats ~2-3 mm and exit/throat
 * area ratios ~5-9 [L]; 2.0 -> 4.5 mm (ratio 5.1) is near ideal expansion for N2 at 3 MPa. */
static const pd_nozzle_geometry presets[] = {
    {"generic-low-pressure", 2.5e-3, 3.0e-3, 0.100, 0.4e6, 1.0e6, 273.15 + 600},
    {"generic-high-pressure", 2.0e-3, 4.5e-3, 0.150, 1.5e6, 5.0e6, 273.15 + 1000},
};

pd_status pd_nozzle_preset(const char *name, pd_nozzle_geometry *g, pd_error *err)
{
    for (size_t i = 0; i < sizeof presets / sizeof presets[0]; i++)
        if (name && strcmp(name, presets[i].name) == 0) {
            *g = presets[i];
            return PD_OK;
        }
    return pd_fail(err, PD_ENOTFOUND, "nozzle: unknown preset '%s' (generic-low-pressure, generic-high-pressure)",
                   name ? name : "(null)");
}

void pd_nozzle_input_default(pd_nozzle_input *in)
{
    memset(in, 0, sizeof *in);
    in->gas = PD_GAS_AIR;
    in->p0_pa = 0.7e6;
    in->t0_k = 298.15;
    in->ambient_pa = 101325;
    pd_nozzle_preset("generic-low-pressure", &in->geometry, NULL);
    in->standoff_m = 0.030;
    in->particle_density_kg_m3 = 8960;
    in->particle_diameter_m = 30e-6;
    in->injection_velocity_m_s = 30;
}

static const char *const warning_text[PD_NOZ_WARN_COUNT] = {
    "inlet pressure outside the range checked for this nozzle preset",
    "inlet temperature below 0 C or above the range checked for this nozzle preset",
    "custom nozzle geometry: velocities are not checked against any data",
    "nozzle strongly over-expanded (exit pressure below half the ambient): exit shocks make the "
    "jet slower than computed",
    "a normal shock would stand inside the divergent section: the isentropic velocities are too "
    "high",
    "nozzle strongly under-expanded (exit pressure above twice the ambient)",
    "particle finer than 10 um or lighter than 3 g/cm3: the stand-off and shock-layer model is "
    "low-confidence",
    "particle outside 5..100 um or 1..20 g/cm3",
    "stand-off outside 10..60 mm: free-jet decay is extrapolated",
    "the particle follows the gas in front of the substrate and does not impact (velocity 0)",
};

const char *pd_nozzle_warning_str(unsigned flag)
{
    for (int i = 0; i < PD_NOZ_WARN_COUNT; i++)
        if (flag == (1u << i)) return warning_text[i];
    return "unknown warning";
}

double pd_nozzle_area_ratio(double mach, double gamma)
{
    /* research/coldspray.md 2.1: A/A* */
    double e = (gamma + 1) / (2 * (gamma - 1));
    return pow(2 / (gamma + 1) * (1 + 0.5 * (gamma - 1) * mach * mach), e) / mach;
}

typedef struct {
    double ratio, gamma;
} area_ctx;

static double area_residual(double m, void *p)
{
    const area_ctx *c = p;
    return pd_nozzle_area_ratio(m, c->gamma) - c->ratio;
}

pd_status pd_nozzle_mach_from_area_ratio(double ratio, double gamma, int supersonic, double *mach, pd_error *err)
{
    if (!(ratio >= 1 && isfinite(ratio)) || !(gamma > 1 && gamma < 2))
        return pd_fail(err, PD_EINVAL, "nozzle: area ratio must be >= 1 (got %g), gamma in (1,2)", ratio);
    if (ratio == 1) {
        *mach = 1;
        return PD_OK;
    }
    area_ctx c = {ratio, gamma};
    double lo, hi;
    if (supersonic) {
        lo = 1;
        hi = 2;
        while (pd_nozzle_area_ratio(hi, gamma) < ratio && hi < 1e3)
            hi *= 2;
    } else {
        lo = 1e-12;
        hi = 1;
    }
    gsl_function f = {area_residual, &c};
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    if (!s) return pd_fail(err, PD_ENOMEM, "nozzle: out of memory");
    int status = gsl_root_fsolver_set(s, &f, lo, hi);
    double m = 1;
    for (int it = 0; status == GSL_SUCCESS && it < 200; it++) {
        status = gsl_root_fsolver_iterate(s);
        m = gsl_root_fsolver_root(s);
        if (status) break;
        if (gsl_root_fsolver_x_upper(s) - gsl_root_fsolver_x_lower(s) < 1e-13 * m) break;
    }
    gsl_root_fsolver_free(s);
    if (status)
        return pd_fail(err, PD_ENUMERIC, "nozzle: Mach number for A/A* = %g not found (%s)", ratio,
                       gsl_strerror(status));
    *mach = m;
    return PD_OK;
}

double pd_nozzle_expanded_velocity(pd_gas gas, double p0_pa, double t0_k, double ambient_pa)
{
    double g, r;
    pd_nozzle_gas_constants(gas, &g, &r);
    /* research/coldspray.md 2.1: fully expanded exit state */
    double x = 1 - pow(ambient_pa / p0_pa, (g - 1) / g);
    return x > 0 ? sqrt(2 * g / (g - 1) * r * t0_k * x) : 0.0;
}

/* Henderson (1976), research/coldspray.md 2.2: M < 1 branch. */
static double henderson_sub(double re, double m, double g, double tw)
{
    double s = fmax(m, 1e-12) * sqrt(g / 2);
    double sr = sqrt(re);
    double t1 = 24 / (re + s * (4.33 + (3.65 - 1.53 * tw) / (1 + 0.353 * tw) * exp(-0.247 * re / s)));
    double m2 = m * m, m8 = m2 * m2 * m2 * m2;
    double t2 = exp(-0.5 * m / sr) *
                ((4.5 + 0.38 * (0.03 * re + 0.48 * sr)) / (1 + 0.03 * re + 0.48 * sr) + 0.1 * m2 + 0.2 * m8);
    double t3 = (1 - exp(-m / re)) * 0.6 * s;
    return t1 + t2 + t3;
}

/* Henderson (1976): M >= 1.75 branch. */
static double henderson_sup(double re, double m, double g, double tw)
{
    double s = m * sqrt(g / 2);
    double q = 1.86 * sqrt(m / re);
    return (0.9 + 0.34 / (m * m) + q * (2 + 2 / (s * s) + 1.058 / s * sqrt(tw) - 1 / (s * s * s * s))) / (1 + q);
}

double pd_nozzle_drag_coefficient(double re, double mach, double tp_over_t, double gamma)
{
    if (re < 1e-12) re = 1e-12;
    if (mach < 1) return henderson_sub(re, mach, gamma, tp_over_t);
    if (mach >= 1.75) return henderson_sup(re, mach, gamma, tp_over_t);
    double c1 = henderson_sub(re, 1.0, gamma, tp_over_t);
    double c2 = henderson_sup(re, 1.75, gamma, tp_over_t);
    return c1 + (4.0 / 3.0) * (mach - 1) * (c2 - c1);
}

/* Everything the gas path needs, computed once per solve. */
typedef struct {
    pd_gas gas;
    double g, r, cp, t0, p0;
    double dt, de, ld;        /* throat, exit diameters, divergent length */
    double uj, tj, rhoj;      /* fully expanded jet */
    double core_end;          /* x where the potential core ends */
    double layer_start, wall; /* x of the stagnation layer and of the substrate */
    double u2, rho2;          /* gas entering the stagnation layer (after a shock, if any) */
    double rho_p, d_p;        /* particle */
    int failed;
} flow;

typedef struct {
    double u, rho, t;
} gas_state;

/* Gas state at x in the divergent section (0 <= x <= ld). */
static int nozzle_state(const flow *f, double x, gas_state *s)
{
    double dd = f->dt + (f->de - f->dt) * fmin(fmax(x / f->ld, 0), 1);
    double ratio = (dd / f->dt) * (dd / f->dt);
    double m;
    if (pd_nozzle_mach_from_area_ratio(ratio, f->g, 1, &m, NULL)) return -1;
    /* research/coldspray.md 2.1: isentropic T, p, rho, u */
    s->t = f->t0 / (1 + 0.5 * (f->g - 1) * m * m);
    double p = f->p0 * pow(s->t / f->t0, f->g / (f->g - 1));
    s->rho = p / (f->r * s->t);
    s->u = m * sqrt(f->g * f->r * s->t);
    return 0;
}

/* Free jet after the exit (ld < x <= layer_start): core, then 1/x decay; stagnation T conserved. */
static void jet_state(const flow *f, double x, gas_state *s)
{
    double u = f->uj;
    double dist = x - f->ld;
    double core = f->core_end - f->ld;
    if (dist > core) u = f->uj * core / dist;
    s->u = u;
    s->t = f->t0 - u * u / (2 * f->cp);
    s->rho = f->rhoj * f->tj / s->t; /* ambient pressure throughout the jet */
}

static void layer_state(const flow *f, double x, gas_state *s)
{
    double delta = f->wall - f->layer_start;
    double u = delta > 0 ? f->u2 * fmax(f->wall - x, 0) / delta : 0;
    s->u = u;
    s->t = f->t0 - u * u / (2 * f->cp);
    s->rho = f->rho2;
}

typedef struct {
    flow *f;
    int region; /* 0 nozzle, 1 free jet */
} ode_ctx;

static int particle_rhs(double x, const double y[], double dydx[], void *p)
{
    ode_ctx *c = p;
    flow *f = c->f;
    gas_state s;
    double v = y[0];
    /* a trial step that overshoots to v <= 0: GSL_FAILURE makes gsl_odeiv2 retry a smaller step */
    if (!(v > 1e-6) || !isfinite(v)) return GSL_FAILURE;
    if (c->region == 0) {
        if (nozzle_state(f, x, &s)) {
            f->failed = 1;
            return GSL_EBADFUNC;
        }
    } else {
        jet_state(f, x, &s);
    }
    double rel = s.u - v;
    double ar = fabs(rel);
    if (ar < 1e-12) {
        dydx[0] = 0;
        return GSL_SUCCESS;
    }
    double mu = viscosity(f->gas, s.t);
    double re = s.rho * ar * f->d_p / mu;
    double mach = ar / sqrt(f->g * f->r * s.t);
    double cd = pd_nozzle_drag_coefficient(re, mach, f->t0 / s.t, f->g);
    /* m dv/dt = (pi d^2/8) rho C_D |u-v| (u-v), dt = dx / v */
    dydx[0] = 3 * s.rho * cd * ar * rel / (4 * f->rho_p * f->d_p * v);
    return GSL_SUCCESS;
}

static int layer_rhs_time(double t, const double y[], double dydt[], void *p)
{
    (void)t;
    flow *f = p;
    gas_state s;
    layer_state(f, fmin(y[0], f->wall), &s);
    double rel = s.u - y[1], ar = fabs(rel);
    dydt[0] = y[1];
    dydt[1] = 0;
    if (ar < 1e-12) return GSL_SUCCESS;
    double re = s.rho * ar * f->d_p / viscosity(f->gas, s.t);
    double mach = ar / sqrt(f->g * f->r * s.t);
    double cd = pd_nozzle_drag_coefficient(re, mach, f->t0 / s.t, f->g);
    /* m dv/dt = (pi d^2/8) rho C_D |u-v| (u-v) */
    dydt[1] = 3 * s.rho * cd * ar * rel / (4 * f->rho_p * f->d_p);
    return GSL_SUCCESS;
}

/* The stagnation layer in time, state (x, v): a fine particle that follows the decelerating gas
 * approaches the wall ever more slowly (Stokes number below about 1/4 in a stagnation flow) and is
 * reported as not impacting (*stalled = 1, *v = 0) when it has not arrived after 200 transit times. */
static pd_status integrate_layer(flow *f, double x0, double x1, double *v, int *stalled, pd_error *err)
{
    *stalled = 0;
    if (x1 <= x0) return PD_OK;
    gsl_odeiv2_system sys = {layer_rhs_time, NULL, 2, f};
    gsl_odeiv2_step *st = gsl_odeiv2_step_alloc(gsl_odeiv2_step_rkf45, 2);
    gsl_odeiv2_control *ct = gsl_odeiv2_control_y_new(1e-12, 1e-8);
    gsl_odeiv2_evolve *ev = gsl_odeiv2_evolve_alloc(2);
    pd_status rc = PD_OK;
    if (!st || !ct || !ev) {
        rc = pd_fail(err, PD_ENOMEM, "nozzle: out of memory");
        goto done;
    }
    double transit = (x1 - x0) / fmax(*v, 1.0);
    double t = 0, t_end = 200 * transit, h = transit * 1e-3;
    double y[2] = {x0, *v};
    for (long steps = 0;; steps++) {
        double px = y[0], pv = y[1];
        int status = gsl_odeiv2_evolve_apply(ev, ct, st, &sys, &t, t_end, &h, y);
        if (status != GSL_SUCCESS || !isfinite(y[1]) || steps > 1000000) {
            rc = pd_fail(err, PD_ENUMERIC,
                         "nozzle: particle integration failed in the "
                         "stagnation layer (%s)",
                         gsl_strerror(status));
            goto done;
        }
        if (y[0] >= x1) { /* crossed the wall during this step: interpolate linearly */
            double w = y[0] > px ? (x1 - px) / (y[0] - px) : 1;
            *v = pv + w * (y[1] - pv);
            goto done;
        }
        if (t >= t_end) {
            *stalled = 1;
            *v = 0;
            goto done;
        }
    }
done:
    if (ev) gsl_odeiv2_evolve_free(ev);
    if (ct) gsl_odeiv2_control_free(ct);
    if (st) gsl_odeiv2_step_free(st);
    return rc;
}

/* Advance the particle velocity *v from x0 to x1 through the nozzle (region 0) or free jet (1). */
static pd_status integrate(flow *f, int region, double x0, double x1, double *v, pd_error *err)
{
    if (x1 <= x0) return PD_OK;
    ode_ctx c = {f, region};
    gsl_odeiv2_system sys = {particle_rhs, NULL, 1, &c};
    double h0 = fmin((x1 - x0) * 1e-3, 1e-5);
    gsl_odeiv2_driver *d = gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_rkf45, h0, 1e-10, 1e-8);
    if (!d) return pd_fail(err, PD_ENOMEM, "nozzle: out of memory");
    gsl_odeiv2_driver_set_nmax(d, 200000);
    double x = x0, y[1] = {*v};
    int status = gsl_odeiv2_driver_apply(d, &x, x1, y);
    gsl_odeiv2_driver_free(d);
    if (status != GSL_SUCCESS || !isfinite(y[0])) {
        static const char *const where[2] = {"in the nozzle", "in the free jet"};
        return pd_fail(err, PD_ENUMERIC,
                       "nozzle: particle integration failed %s at x = %.1f mm (%s); a very fine "
                       "particle may have stopped",
                       where[region], x * 1e3, gsl_strerror(status));
    }
    *v = y[0];
    return PD_OK;
}

static pd_status check_input(const pd_nozzle_input *in, pd_error *err)
{
    const pd_nozzle_geometry *g = &in->geometry;
    if ((unsigned)in->gas > PD_GAS_HELIUM) return pd_fail(err, PD_EINVAL, "nozzle: unknown gas");
    if (!(in->p0_pa > 0 && in->p0_pa <= 20e6))
        return pd_fail(err, PD_EINVAL, "nozzle: inlet pressure must be in (0, 20] MPa, got %g MPa", in->p0_pa * 1e-6);
    if (!(in->t0_k >= 150 && in->t0_k <= 1600))
        return pd_fail(err, PD_EINVAL, "nozzle: inlet temperature must be in -123..1327 C, got %g C",
                       in->t0_k - 273.15);
    if (!(in->ambient_pa > 1e3 && in->ambient_pa < 1e6))
        return pd_fail(err, PD_EINVAL, "nozzle: ambient pressure must be in 1..1000 kPa, got %g Pa", in->ambient_pa);
    if (!(g->throat_d_m > 1e-5 && g->throat_d_m < 0.1 && g->exit_d_m >= g->throat_d_m && g->exit_d_m < 0.2 &&
          g->divergent_len_m > 1e-3 && g->divergent_len_m < 2))
        return pd_fail(err, PD_EINVAL,
                       "nozzle: geometry needs 0.01 mm < throat <= exit < 200 mm and a divergent "
                       "length of 1 mm..2 m (got %g, %g, %g mm)",
                       g->throat_d_m * 1e3, g->exit_d_m * 1e3, g->divergent_len_m * 1e3);
    if (!(in->standoff_m >= 0 && in->standoff_m <= 0.5))
        return pd_fail(err, PD_EINVAL, "nozzle: stand-off must be in 0..500 mm, got %g mm", in->standoff_m * 1e3);
    if (!(in->particle_density_kg_m3 >= 100 && in->particle_density_kg_m3 <= 30000))
        return pd_fail(err, PD_EINVAL, "nozzle: particle density must be in 0.1..30 g/cm3, got %g",
                       in->particle_density_kg_m3 * 1e-3);
    if (!(in->particle_diameter_m >= 1e-7 && in->particle_diameter_m <= 1e-3))
        return pd_fail(err, PD_EINVAL, "nozzle: particle diameter must be in 0.1..1000 um, got %g um",
                       in->particle_diameter_m * 1e6);
    if (!(in->injection_velocity_m_s > 0.01 && in->injection_velocity_m_s < 500))
        return pd_fail(err, PD_EINVAL, "nozzle: injection velocity must be in (0.01, 500) m/s, got %g",
                       in->injection_velocity_m_s);
    return PD_OK;
}

pd_status pd_nozzle_solve(const pd_nozzle_input *in, pd_nozzle_result *out, pd_error *err)
{
    pd_status rc;
    if (!in || !out) return pd_fail(err, PD_EINVAL, "nozzle: NULL argument");
    if ((rc = check_input(in, err))) return rc;
    memset(out, 0, sizeof *out);
    const pd_nozzle_geometry *geo = &in->geometry;
    flow f = {0};
    f.gas = in->gas;
    pd_nozzle_gas_constants(in->gas, &f.g, &f.r);
    f.cp = f.g * f.r / (f.g - 1);
    f.t0 = in->t0_k;
    f.p0 = in->p0_pa;
    f.dt = geo->throat_d_m;
    f.de = geo->exit_d_m;
    f.ld = geo->divergent_len_m;
    f.rho_p = in->particle_density_kg_m3;
    f.d_p = in->particle_diameter_m;
    const double g = f.g;

    /* the throat must choke: p0 / pa above ((g+1)/2)^(g/(g-1)) */
    double crit = pow((g + 1) / 2, g / (g - 1));
    if (in->p0_pa / in->ambient_pa < crit)
        return pd_fail(err, PD_EINVAL,
                       "nozzle: inlet pressure %.3g MPa is too low to choke the throat against "
                       "%.3g MPa ambient (need %.3g MPa absolute)",
                       in->p0_pa * 1e-6, in->ambient_pa * 1e-6, crit * in->ambient_pa * 1e-6);

    /* research/coldspray.md 2.1: choked mass flow */
    double a_star = M_PI * 0.25 * f.dt * f.dt;
    out->mass_flow_kg_s = a_star * f.p0 * sqrt(g / (f.r * f.t0)) * pow(2 / (g + 1), (g + 1) / (2 * (g - 1)));
    gas_state ex;
    if (nozzle_state(&f, f.ld, &ex)) return pd_fail(err, PD_ENUMERIC, "nozzle: exit Mach number not found");
    out->exit_velocity_m_s = ex.u;
    out->exit_temperature_k = ex.t;
    out->exit_pressure_pa = ex.rho * f.r * ex.t;
    out->exit_mach = ex.u / sqrt(g * f.r * ex.t);

    /* fully expanded jet (research/coldspray.md 2.1, M_e for p = p_amb) */
    f.uj = pd_nozzle_expanded_velocity(in->gas, f.p0, f.t0, in->ambient_pa);
    f.tj = f.t0 - f.uj * f.uj / (2 * f.cp);
    f.rhoj = in->ambient_pa / (f.r * f.tj);
    out->jet_velocity_m_s = f.uj;
    out->jet_mach = f.uj / sqrt(g * f.r * f.tj);
    /* potential core D_e (4.2 + 1.1 M_j^2) [L, coldspray.md 2.3 asks for a stand-off correction] */
    out->core_length_m = f.de * (4.2 + 1.1 * out->jet_mach * out->jet_mach);
    f.core_end = f.ld + out->core_length_m;
    f.wall = f.ld + in->standoff_m;
    out->shock_layer_m = fmin(f.de, in->standoff_m);
    f.layer_start = f.wall - out->shock_layer_m;

    gas_state s1;
    jet_state(&f, f.layer_start > f.ld ? f.layer_start : f.ld + 1e-12, &s1);
    double m1 = s1.u / sqrt(g * f.r * s1.t);
    f.u2 = s1.u;
    f.rho2 = s1.rho;
    if (m1 > 1) { /* normal shock: u2/u1 = ((g-1) M^2 + 2) / ((g+1) M^2), rho u conserved */
        f.u2 = s1.u * ((g - 1) * m1 * m1 + 2) / ((g + 1) * m1 * m1);
        f.rho2 = s1.rho * s1.u / f.u2;
    }

    double v = in->injection_velocity_m_s;
    if ((rc = integrate(&f, 0, 0, f.ld, &v, err))) return rc;
    out->particle_exit_velocity_m_s = v;
    if ((rc = integrate(&f, 1, f.ld, f.layer_start, &v, err))) return rc;
    int stalled = 0;
    if ((rc = integrate_layer(&f, f.layer_start, f.wall, &v, &stalled, err))) return rc;
    out->impact_velocity_m_s = v;
    if (stalled || v < 0.01 * f.u2) out->warnings |= PD_NOZ_WARN_NO_IMPACT;

    /* warnings: outside what was checked, never silent */
    if (geo->p0_max_pa > 0) {
        if (in->p0_pa < geo->p0_min_pa * 0.999 || in->p0_pa > geo->p0_max_pa * 1.001)
            out->warnings |= PD_NOZ_WARN_PRESSURE;
        if (in->t0_k > geo->t0_max_k || in->t0_k < 273.15) out->warnings |= PD_NOZ_WARN_TEMPERATURE;
    } else {
        out->warnings |= PD_NOZ_WARN_CUSTOM;
    }
    double pe = out->exit_pressure_pa, me = out->exit_mach;
    double p_after_shock = pe * (1 + 2 * g / (g + 1) * (me * me - 1));
    if (in->ambient_pa > p_after_shock)
        out->warnings |= PD_NOZ_WARN_SHOCK_INSIDE;
    else if (pe < 0.5 * in->ambient_pa)
        out->warnings |= PD_NOZ_WARN_OVEREXPANDED;
    if (pe > 2 * in->ambient_pa) out->warnings |= PD_NOZ_WARN_UNDEREXPANDED;
    if (f.d_p < 10e-6 || f.rho_p < 3000) out->warnings |= PD_NOZ_WARN_FINE_OR_LIGHT;
    if (f.d_p < 5e-6 || f.d_p > 100e-6 || f.rho_p < 1000 || f.rho_p > 20000) out->warnings |= PD_NOZ_WARN_PARTICLE;
    if (in->standoff_m < 0.010 || in->standoff_m > 0.060) out->warnings |= PD_NOZ_WARN_STANDOFF;
    return PD_OK;
}
