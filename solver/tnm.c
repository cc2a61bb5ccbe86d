/* tnm.c — Bergström's Three Network Model at one material point (include/polydep/tnm.h).
 *
 * Method (docs/tnm.md secs. 1-2; Bergstrom, Mechanics of Solid Polymers, 2015, sec. 8.7):
 *   networks A and B: F = Fe Fv; trial Fe_tr = F (Fv_n)^-1, b_tr = Fe_tr Fe_tr^T = sum beta_i n_i n_i;
 *   principal elastic log strains eps_tr,i = ln(beta_i)/2 split into ln(J)/3 + e_tr,i (deviatoric);
 *   backward Euler in log space, e = e_tr - dgamma N(e), dgamma = dt gamma_dot0 (tau(e)/s)^m with
 *   N = dev sigma / tau, s = tau_hat + a R(p), p the network's own pressure (fixed by J in the step).
 *   The return is solved in two stages: a scalar, globally convergent Newton on the flow with the
 *   direction frozen and the stress linearised (gives a good start), then a full Newton on (e, ln dgamma)
 *   with the analytic Jacobian (the log form keeps the m-th power harmless at any rate).
 *   The exponential map keeps n_i (zero plastic spin): Fe_new = (sum exp(e_i - e_tr,i) n_i n_i) Fe_tr,
 *   Fv_new = Fe_new^-1 F, so det Fv is preserved up to round-off.
 *   mu_B is advanced exactly for the frozen dgamma_A before network B (sec. 3.2 step 6).
 *   network C: eight-chain + q I2 term on the total F (sec. 1.3), no state.
 * The axisymmetric path does the same on the (r,z) 2x2 block plus the hoop direction. */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "polydep/tnm.h"

/* Bergström's inverse Langevin approximation, switch point and coefficients (docs/tnm.md, S1). */
#define IL_SWITCH 0.839
#define IL_C1 1.31435
#define IL_C2 1.59
#define IL_C3 0.911249
#define Y_MAX (1.0 - 1e-9)
/* The return is explicit (one series step, no Newton) where C = ln(tau/(k dgamma_tr)) exceeds this:
 * flow fraction x < 1.0e-4; with exact_functions, x < 8e-7 as before. */
#define SMALL_C 9.2
#define SMALL_X 1.0104e-4 /* e^-SMALL_C */
#define SMALL_C_EXACT 14.0
/* The scalar stage solves x = X (1 - x)^m from a series start where m X is at most this (fast path). */
#define MODERATE_MX 0.2

/* ------------------------------------------------------------------------------------------------ */
/* Parameter sets                                                                                   */

static void params_common(pd_tnm_params *p)
{
    memset(p, 0, sizeof *p);
    p->gamma_dot0_per_s = 1.0;
    p->kappa_mode = PD_TNM_KAPPA_PER_NETWORK;
    p->temperature_factors = 0;
    p->temperature_k = 296.0;
    p->theta0_k = 296.0;
}

/* Bergström & Bischoff 2010 Table 1, via S2 quick.py (docs/tnm.md). */
void pd_tnm_params_uhmwpe(pd_tnm_params *p)
{
    params_common(p);
    p->mu_a_pa = 200e6;
    p->lambda_lock = 3.25;
    p->kappa_pa = 6000e6;
    p->tau_hat_a_pa = 3.25e6;
    p->a_pressure = 0.073;
    p->m_a = 20.0;
    p->mu_bi_pa = 293e6;
    p->mu_bf_pa = 79.1e6;
    p->beta = 31.9;
    p->tau_hat_b_pa = 20.1e6;
    p->m_b = 20.0;
    p->mu_c_pa = 10.0e6;
    p->q = 0.23;
}

/* Bergström's book example, Chap08_TNM_compressible_uniaxial.py (docs/tnm.md), q absent = 0. */
void pd_tnm_params_book_example(pd_tnm_params *p)
{
    params_common(p);
    p->mu_a_pa = 290e6;
    p->lambda_lock = 5.0;
    p->kappa_pa = 2000e6;
    p->tau_hat_a_pa = 7.0e6;
    p->a_pressure = 0.0;
    p->m_a = 9.5;
    p->mu_bi_pa = 130e6;
    p->mu_bf_pa = 50e6;
    p->beta = 10.0;
    p->tau_hat_b_pa = 24.0e6;
    p->m_b = 9.0;
    p->mu_c_pa = 8.0e6;
    p->q = 0.0;
}

/* PA6 (dry), PROVISIONAL: the shipped schema/materials/pa6.json to 6 digits, for code that has no JSON
 * loader (solver tests, the impact solver's own tests). That set is fitted by `polydep calibrate` to
 * provisional targets, NOT to measured curves (docs/tnm.md sec. 4); a test keeps the two in step. */
void pd_tnm_params_pa6_provisional(pd_tnm_params *p)
{
    params_common(p);
    p->mu_a_pa = 4.22865e8;
    p->lambda_lock = 1.7;
    p->kappa_pa = 5.9e9 / 3.0; /* K_tot 5.9 GPa, per-network convention */
    p->tau_hat_a_pa = 1.54493e7;
    p->a_pressure = 0.0;
    p->m_a = 8.1724;
    p->mu_bi_pa = 6.28636e8;
    p->mu_bf_pa = 5.00065e7;
    p->beta = 8.48744;
    p->tau_hat_b_pa = 7.46383e7;
    p->m_b = 99.9934;
    p->mu_c_pa = 1.18909e7;
    p->q = 0.0;
}

static int bad(double x)
{
    return !isfinite(x);
}

pd_status pd_tnm_params_check(const pd_tnm_params *p, pd_error *err)
{
    struct {
        const char *name;
        double v;
        double lo;
        int strict; /* 1: v > lo, 0: v >= lo */
    } f[] = {
        {"mu_a_pa", p->mu_a_pa, 0, 0},
        {"lambda_lock", p->lambda_lock, 1, 1},
        {"kappa_pa", p->kappa_pa, 0, 1},
        {"tau_hat_a_pa", p->tau_hat_a_pa, 0, 1},
        {"a_pressure", p->a_pressure, 0, 0},
        {"m_a", p->m_a, 0, 1},
        {"mu_bi_pa", p->mu_bi_pa, 0, 0},
        {"mu_bf_pa", p->mu_bf_pa, 0, 0},
        {"beta", p->beta, 0, 0},
        {"tau_hat_b_pa", p->tau_hat_b_pa, 0, 1},
        {"m_b", p->m_b, 0, 1},
        {"mu_c_pa", p->mu_c_pa, 0, 0},
        {"q", p->q, 0, 0},
        {"gamma_dot0_per_s", p->gamma_dot0_per_s, 0, 1},
    };
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++) {
        if (bad(f[i].v)) return pd_fail(err, PD_EINVAL, "TNM parameter %s is not finite", f[i].name);
        if (f[i].strict ? !(f[i].v > f[i].lo) : !(f[i].v >= f[i].lo))
            return pd_fail(err, PD_EINVAL, "TNM parameter %s must be %s %g, got %g", f[i].name,
                           f[i].strict ? ">" : ">=", f[i].lo, f[i].v);
    }
    if (p->mu_bf_pa > p->mu_bi_pa)
        return pd_fail(err, PD_EINVAL, "TNM parameter mu_bf_pa (%g) must not exceed mu_bi_pa (%g)", p->mu_bf_pa,
                       p->mu_bi_pa);
    if (p->mu_a_pa + p->mu_bi_pa + p->mu_c_pa <= 0)
        return pd_fail(err, PD_EINVAL, "TNM parameters: mu_a_pa + mu_bi_pa + mu_c_pa must be > 0");
    if (p->kappa_mode != PD_TNM_KAPPA_PER_NETWORK && p->kappa_mode != PD_TNM_KAPPA_PAPER &&
        p->kappa_mode != PD_TNM_KAPPA_TOTAL)
        return pd_fail(err, PD_EINVAL, "TNM parameter kappa_mode must be per_network, paper or total");
    if (p->temperature_factors) {
        if (bad(p->temperature_k) || !(p->temperature_k > 0))
            return pd_fail(err, PD_EINVAL, "TNM parameter temperature_k must be > 0 K");
        if (bad(p->theta0_k) || !(p->theta0_k > 0))
            return pd_fail(err, PD_EINVAL, "TNM parameter theta0_k must be > 0 K");
        if (bad(p->theta_hat_k) || bad(p->n_temp))
            return pd_fail(err, PD_EINVAL, "TNM parameters theta_hat_k and n_temp must be finite");
    }
    return PD_OK;
}

/* ------------------------------------------------------------------------------------------------ */
/* Elementary functions of the update (docs/tnm.md sec. 2.1). Each replaces a libm call on the range the
 * update needs; `ex` (pd_tnm_params.exact_functions) selects the libm call instead, the reference the
 * fast forms are tested against (tests/unit/test_tnm_fast.c). */

/* tan x for 0 <= x <= 1.3341 (= IL_C2 IL_SWITCH) by the [9/10] convergent of Lambert's continued fraction
 * tan x = x / (1 - x^2 / (3 - x^2 / (5 - ...))) (Abramowitz & Stegun 4.3.94), truncated after 19: one
 * division, truncation error 1.9e-16 relative at x = 1.3341 and smaller below; measured 4 ulp with rounding.
 * tan x = x num(z) / den(z), z = x^2; p (optional) = (num - den) / z, for 1 - tan x / x without cancellation. */
static inline double tan_cf_parts(double z, double *den, double *p)
{
    /* the polynomials in z by Estrin's scheme (a shorter dependency chain than Horner's) */
    double z2 = z * z, z4 = z2 * z2;
    *den = (1.0 + z * (-9.0 / 19.0)) + z2 * (28.0 / 969.0 + z * (-7.0 / 14535.0)) +
           z4 * (1.0 / 440895.0 + z * (-1.0 / 654729075.0));
    if (p)
        *p = (1.0 / 3.0 + z * (-7.0 / 285.0)) + z2 * (1.0 / 2261.0 + z * (-2.0 / 915705.0)) + z4 * (1.0 / 654729075.0);
    return (1.0 + z * (-8.0 / 57.0)) + z2 * (7.0 / 1615.0 + z * (-4.0 / 101745.0)) + z4 * (1.0 / 11904165.0);
}

static inline double tan_cf(double x)
{
    double den, num = tan_cf_parts(x * x, &den, NULL);
    return x * num / den;
}

static inline double tan_x(double x, int ex)
{
    return ex ? tan(x) : tan_cf(x);
}

/* exp(x) by its Taylor series where |x| < 1/64: degree 3 below 1e-4, 5 below 3e-3, 8 (Estrin's scheme)
 * below 1/64; truncation below 5e-18 relative in each band. The flow increments of one step are mostly
 * that small. */
static inline double expx(double x, int ex)
{
    double a = fabs(x);
    if (ex || !(a < 0.015625)) return exp(x);
    if (a < 1e-4) return 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6)));
    if (a < 3e-3) return 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6 + x * (1.0 / 24 + x * (1.0 / 120)))));
    double x2 = x * x, x4 = x2 * x2;
    double p01 = 1.0 + x, p23 = 0.5 + x * (1.0 / 6), p45 = 1.0 / 24 + x * (1.0 / 120),
           p67 = 1.0 / 720 + x * (1.0 / 5040);
    return (p01 + x2 * p23) + x4 * ((p45 + x2 * p67) + x4 * (1.0 / 40320));
}

/* ln r for r near 1: 2 atanh(s), s = (r - 1)/(r + 1), by its series to s^9 where |r - 1| < 1/64
 * (|s| < 0.0079, truncation 2 s^11 / 11 = 1.4e-24 absolute). */
static inline double atanh2_series(double s)
{
    double z = s * s;
    return 2.0 * s * (1.0 + z * (1.0 / 3 + z * (1.0 / 5 + z * (1.0 / 7 + z * (1.0 / 9)))));
}

static inline double log_near1(double r, int ex)
{
    double u = r - 1.0;
    if (ex || !(fabs(u) < 0.015625)) return log(r);
    return atanh2_series(u / (r + 1.0));
}

/* ln(a / b), a, b > 0: the same series with s = (a - b) / (a + b) where |a / b - 1| < 1/64 (one division). */
static inline double log_ratio(double a, double b)
{
    double u = a - b;
    if (!(fabs(u) < 0.015625 * b)) return log(a / b);
    return atanh2_series(u / (a + b));
}

/* J^(-2/3) = (1 + u)^(-2/3), u = J - 1, by the binomial series: to u^9 where |u| < 1/64 (truncation 3e-19
 * relative), to u^17 where |u| < 1/8 (truncation |c_18| |u|^18 / (1 - |u|) = 1.8e-17 relative; both by Estrin's
 * scheme), cbrt otherwise. */
static inline double jm23_of(double J, int ex)
{
    double u = J - 1.0, a = fabs(u);
    if (ex || !(a < 0.125)) {
        double cr = cbrt(J);
        return 1.0 / (cr * cr);
    }
    double u2 = u * u, u4 = u2 * u2, u8 = u4 * u4;
    double p01 = 1.0 + u * (-2.0 / 3), p23 = 5.0 / 9 + u * (-40.0 / 81);
    double p45 = 110.0 / 243 + u * (-308.0 / 729), p67 = 2618.0 / 6561 + u * (-7480.0 / 19683);
    double p89 = 21505.0 / 59049 + u * (-559130.0 / 1594323);
    if (a < 0.015625) return (p01 + u2 * p23) + u4 * (p45 + u2 * p67) + u8 * p89;
    /* binom(-2/3, n) for n = 10..17 */
    double p1011 = 0.3390105601771619 + u * -0.3287375128990661;
    double p1213 = 0.3196059153185365 + u * -0.3114108918488304;
    double p1415 = 0.30399634680481064 + u * -0.29724087243137043;
    double p1617 = 0.29104835425571685 + u * -0.28534152378011457;
    return ((p01 + u2 * p23) + u4 * (p45 + u2 * p67)) +
           u8 * ((p89 + u2 * p1011) + u4 * (p1213 + u2 * p1415) + u8 * p1617);
}

#define LN2 0.69314718055994530942

/* Bounds of ln x for a positive normal double x = f 2^e, f in [1/2, 1), without a log: ln f from above by
 * two tangents (within 0.02), from below by -ln 2. */
static inline double ln_upper(double x)
{
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    int e = (int)((b >> 52) & 0x7ff) - 1022;
    b = (b & UINT64_C(0x000fffffffffffff)) | UINT64_C(0x3fe0000000000000);
    double f;
    memcpy(&f, &b, sizeof f);
    /* ln is concave: its tangents at 0.6 and 0.85 bound it from above, together within 0.02 on [1/2, 1) */
    double t1 = -0.51082562376599072 + (f - 0.6) * (1.0 / 0.6), t2 = -0.16251892949777494 + (f - 0.85) * (1.0 / 0.85);
    return e * LN2 + (t1 < t2 ? t1 : t2);
}

static inline double ln_lower(double x)
{
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return ((int)((b >> 52) & 0x7ff) - 1023) * LN2;
}

/* ------------------------------------------------------------------------------------------------ */
/* Inverse Langevin (tnm.md sec. 3.6, Bergström's approximation from S1 Chap05.py).                  */

static double clamp_y(double y)
{
    return y < 0 ? 0 : (y > Y_MAX ? Y_MAX : y);
}

static inline double linv(double y, int ex)
{
    y = clamp_y(y);
    if (y < IL_SWITCH) return IL_C1 * tan_x(IL_C2 * y, ex) + IL_C3 * y;
    return 1.0 / (1.0 - y);
}

double pd_tnm_inv_langevin(double y)
{
    return linv(y, 0);
}

double pd_tnm_inv_langevin_libm(double y)
{
    return linv(y, 1);
}

/* Value and derivative. */
static inline double linv_d(double y, double *d, int ex)
{
    y = clamp_y(y);
    if (y < IL_SWITCH) {
        double t = tan_x(IL_C2 * y, ex);
        *d = IL_C1 * IL_C2 * (1.0 + t * t) + IL_C3;
        return IL_C1 * t + IL_C3 * y;
    }
    double r = 1.0 / (1.0 - y);
    *d = r * r;
    return r;
}

/* Integral from 0 to y of the approximation (the energy it defines, sec. 1.2); -ln cos x = ln(1 + tan^2 x)/2. */
static double linv_int(double y, int ex)
{
    y = clamp_y(y);
    if (y < IL_SWITCH) {
        double t = tan_x(IL_C2 * y, ex);
        return (0.5 * IL_C1 / IL_C2) * log1p(t * t) + 0.5 * IL_C3 * y * y;
    }
    double g0 = -(IL_C1 / IL_C2) * log(cos(IL_C2 * IL_SWITCH)) + 0.5 * IL_C3 * IL_SWITCH * IL_SWITCH;
    return g0 - log(1.0 - y) + log(1.0 - IL_SWITCH);
}

/* ------------------------------------------------------------------------------------------------ */
/* Small linear algebra                                                                             */

static double det3(const double a[9])
{
    return a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) + a[2] * (a[3] * a[7] - a[4] * a[6]);
}

static void inv3(const double a[9], double det, double r[9])
{
    double id = 1.0 / det;
    r[0] = (a[4] * a[8] - a[5] * a[7]) * id;
    r[1] = (a[2] * a[7] - a[1] * a[8]) * id;
    r[2] = (a[1] * a[5] - a[2] * a[4]) * id;
    r[3] = (a[5] * a[6] - a[3] * a[8]) * id;
    r[4] = (a[0] * a[8] - a[2] * a[6]) * id;
    r[5] = (a[2] * a[3] - a[0] * a[5]) * id;
    r[6] = (a[3] * a[7] - a[4] * a[6]) * id;
    r[7] = (a[1] * a[6] - a[0] * a[7]) * id;
    r[8] = (a[0] * a[4] - a[1] * a[3]) * id;
}

static void mul3(const double a[9], const double b[9], double r[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

/* r = a a^T */
static void aat3(const double a[9], double r[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++) {
            double v = a[3 * i] * a[3 * j] + a[3 * i + 1] * a[3 * j + 1] + a[3 * i + 2] * a[3 * j + 2];
            r[3 * i + j] = v;
            r[3 * j + i] = v;
        }
}

/* Symmetric 3x3 eigen-decomposition by cyclic Jacobi rotations (robust for repeated roots, which the
 * virgin state and uniaxial paths produce exactly). w: eigenvalues; v: column k = eigenvector k. */
static void eig_sym3(const double a_in[9], double w[3], double v[9])
{
    double a[9];
    memcpy(a, a_in, sizeof a);
    for (int i = 0; i < 9; i++)
        v[i] = (i % 4 == 0) ? 1.0 : 0.0;
    for (int sweep = 0; sweep < 30; sweep++) {
        double off = a[1] * a[1] + a[2] * a[2] + a[5] * a[5];
        double dia = a[0] * a[0] + a[4] * a[4] + a[8] * a[8];
        if (off <= 1e-34 * dia || off == 0.0) break;
        static const int pq[3][2] = {{0, 1}, {0, 2}, {1, 2}};
        for (int k = 0; k < 3; k++) {
            int p = pq[k][0], q = pq[k][1];
            double apq = a[3 * p + q];
            if (apq == 0.0) continue;
            double theta = (a[3 * q + q] - a[3 * p + p]) / (2.0 * apq);
            double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
            double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
            /* A <- J^T A J with J the rotation in the (p, q) plane */
            for (int r = 0; r < 3; r++) {
                double arp = a[3 * r + p], arq = a[3 * r + q];
                a[3 * r + p] = c * arp - s * arq;
                a[3 * r + q] = s * arp + c * arq;
            }
            for (int r = 0; r < 3; r++) {
                double apr = a[3 * p + r], aqr = a[3 * q + r];
                a[3 * p + r] = c * apr - s * aqr;
                a[3 * q + r] = s * apr + c * aqr;
            }
            for (int r = 0; r < 3; r++) {
                double vrp = v[3 * r + p], vrq = v[3 * r + q];
                v[3 * r + p] = c * vrp - s * vrq;
                v[3 * r + q] = s * vrp + c * vrq;
            }
        }
    }
    w[0] = a[0];
    w[1] = a[4];
    w[2] = a[8];
}

/* Symmetric 2x2 [[a, b], [b, d]] in closed form: eigenvalues l1 (vector (c, s)), l2 (vector (-s, c)). */
static void eig_sym2(double a, double b, double d, double *l1, double *l2, double *c, double *s)
{
    double h = 0.5 * (a - d), r = sqrt(h * h + b * b), m = 0.5 * (a + d);
    *l1 = m + r;
    *l2 = m - r;
    if (r == 0.0) {
        *c = 1.0;
        *s = 0.0;
        return;
    }
    double cos2 = h / r; /* cos 2 theta; sin 2 theta = b / r */
    if (cos2 >= 0) {
        *c = sqrt(0.5 * (1.0 + cos2));
        *s = b / (2.0 * r * *c);
    } else {
        *s = sqrt(0.5 * (1.0 - cos2));
        *c = b / (2.0 * r * *s);
    }
}

/* ------------------------------------------------------------------------------------------------ */
/* Per-step constants                                                                               */

typedef struct net_par {
    double mu;    /* shear modulus (temperature factor included) */
    double kap;   /* this network's bulk term */
    double lam_l; /* locking stretch */
    double il_l;  /* 1 / lambda_L */
    double cj;    /* mu / (J L^-1(1 / lambda_L)) */
    double linv0; /* L^-1(1 / lambda_L) */
    double s;     /* flow resistance tau_hat + a R(p) */
    double m;     /* flow exponent */
    double ln_a;  /* ln(dt gamma_dot0 g_theta); -INFINITY when dt = 0 */
    double jm23;  /* J^(-2/3) */
    double ln_s;  /* ln s */
    int ex;       /* exact_functions: libm everywhere */
} net_par;

typedef struct step_const {
    double f_theta, g_theta;
    double ln_rate; /* ln(dt gamma_dot0 g_theta), -INFINITY when dt = 0 */
    double kap_a, kap_b, kap_c;
    double linv0; /* L^-1(1 / lambda_L) */
    double g0;    /* integral of L^-1 from 0 to 1 / lambda_L */
    double ld[3]; /* 1st, 2nd, 3rd derivative of L^-1 at 1 / lambda_L (lambda_L >= 1.5; else NAN) */
    double jm23;  /* J^(-2/3) of the step */
    double il_l;  /* 1 / lambda_L */
    double iq0;   /* cos^2(C2 / lambda_L) = 1 / (1 + tan^2), for G differences (NAN past the switch point) */
    double ijl;   /* 1 / (J L^-1(1 / lambda_L)) */
    double iq1;   /* 1 / (1 + q) */
    int ex;
} step_const;

/* The logarithms and inverse Langevin values that depend only on the parameters and dt, kept per thread
 * from the previous update and recomputed when the value they depend on changes (an impact calls the
 * update millions of times with the same material and a slowly changing dt). Fast path only. */
typedef struct derived_cache {
    double lam_l, il_l, iq0; /* lambda_L, 1 / lambda_L, cos^2(C2 / lambda_L) */
    double linv0, g0;        /* L^-1(1/lambda_L), G(1/lambda_L) */
    double ld[3];            /* derivatives of L^-1 there */
    double rate, ln_rate;    /* dt gamma_dot0 g_theta and its log */
    double s[2], ln_s[2];    /* the last two flow resistances and their logs */
    double q, iq1;           /* q of network C and 1 / (1 + q) */
} derived_cache;
static _Thread_local derived_cache dcache;

static double cached_ln_s(double s, int ex)
{
    if (ex) return log(s);
    if (s == dcache.s[0]) return dcache.ln_s[0];
    if (s == dcache.s[1]) return dcache.ln_s[1];
    dcache.s[1] = dcache.s[0];
    dcache.ln_s[1] = dcache.ln_s[0];
    dcache.s[0] = s;
    dcache.ln_s[0] = log(s);
    return dcache.ln_s[0];
}

static void kappas(const pd_tnm_params *p, double *ka, double *kb, double *kc)
{
    switch (p->kappa_mode) {
    case PD_TNM_KAPPA_PAPER:
        *ka = *kb = p->kappa_pa;
        *kc = p->kappa_pa / (1.0 + p->q);
        break;
    case PD_TNM_KAPPA_TOTAL:
        *ka = *kb = *kc = p->kappa_pa / 3.0;
        break;
    default:
        *ka = *kb = *kc = p->kappa_pa;
        break;
    }
}

/* Temperature factors of sec. 1.7 [L]; 1 unless switched on. */
static void temp_factors(const pd_tnm_params *p, double *f_theta, double *g_theta)
{
    *f_theta = 1.0;
    *g_theta = 1.0;
    if (!p->temperature_factors) return;
    if (p->theta_hat_k != 0.0) {
        double f = 1.0 + (p->temperature_k - p->theta0_k) / p->theta_hat_k;
        *f_theta = f < 0.01 ? 0.01 : f;
    }
    if (p->n_temp != 0.0) *g_theta = pow(p->temperature_k / p->theta0_k, p->n_temp);
}

static void step_init(const pd_tnm_params *p, double dt_s, double J, step_const *c)
{
    int ex = c->ex = p->exact_functions != 0;
    temp_factors(p, &c->f_theta, &c->g_theta);
    kappas(p, &c->kap_a, &c->kap_b, &c->kap_c);
    double lam_l = p->lambda_lock;
    if (ex || lam_l != dcache.lam_l) {
        c->linv0 = linv(1.0 / lam_l, ex);
        c->g0 = linv_int(1.0 / lam_l, ex);
        c->ld[0] = c->ld[1] = c->ld[2] = NAN;
        if (lam_l >= 1.5) { /* y0 <= 2/3: the series below stays within 2.7e-10 */
            /* L = C1 tan(C2 y) + C3 y: L' = C1 C2 (1 + t^2) + C3, L'' = 2 C1 C2^2 t (1 + t^2),
             * L''' = 2 C1 C2^3 (1 + t^2)(1 + 3 t^2) */
            double t = tan_x(IL_C2 / lam_l, ex), q = 1.0 + t * t;
            c->ld[0] = IL_C1 * IL_C2 * q + IL_C3;
            c->ld[1] = 2.0 * IL_C1 * IL_C2 * IL_C2 * t * q;
            c->ld[2] = 2.0 * IL_C1 * IL_C2 * IL_C2 * IL_C2 * q * (1.0 + 3.0 * t * t);
        }
        c->il_l = 1.0 / lam_l;
        c->iq0 = NAN;
        if (c->il_l < IL_SWITCH) {
            double t0 = tan_x(IL_C2 * c->il_l, ex);
            c->iq0 = 1.0 / (1.0 + t0 * t0);
        }
        if (!ex) {
            dcache.lam_l = lam_l;
            dcache.il_l = c->il_l;
            dcache.iq0 = c->iq0;
            dcache.linv0 = c->linv0;
            dcache.g0 = c->g0;
            memcpy(dcache.ld, c->ld, sizeof c->ld);
        }
    } else {
        c->il_l = dcache.il_l;
        c->iq0 = dcache.iq0;
        c->linv0 = dcache.linv0;
        c->g0 = dcache.g0;
        memcpy(c->ld, dcache.ld, sizeof c->ld);
    }
    double rate = dt_s * p->gamma_dot0_per_s * c->g_theta;
    if (!(rate > 0)) {
        c->ln_rate = -INFINITY;
    } else if (ex || rate != dcache.rate) {
        c->ln_rate = log(rate);
        if (!ex) {
            dcache.rate = rate;
            dcache.ln_rate = c->ln_rate;
        }
    } else {
        c->ln_rate = dcache.ln_rate;
    }
    c->jm23 = jm23_of(J, ex);
    c->ijl = 1.0 / (J * c->linv0);
    if (ex || !(dcache.iq1 > 0) || p->q != dcache.q) { /* iq1 0: the cache is empty */
        c->iq1 = 1.0 / (1.0 + p->q);
        if (!ex) {
            dcache.q = p->q;
            dcache.iq1 = c->iq1;
        }
    } else {
        c->iq1 = dcache.iq1;
    }
}

static void net_setup(const pd_tnm_params *p, const step_const *c, double mu, double kap, double tau_hat, double m,
                      double J, net_par *np)
{
    np->mu = mu * c->f_theta;
    np->kap = kap;
    np->lam_l = p->lambda_lock;
    np->il_l = c->il_l;
    np->linv0 = c->linv0;
    /* sec. 1.5: s = tau_hat + a R(p), p = -kappa_N (J - 1) is the network's own pressure */
    double pr = -kap * (J - 1.0);
    np->s = tau_hat + p->a_pressure * (pr > 0 ? pr : 0.0);
    np->m = m;
    np->ln_a = c->ln_rate;
    np->ln_s = cached_ln_s(np->s, c->ex);
    np->jm23 = c->jm23;
    np->ex = c->ex;
    np->cj = np->mu * c->ijl;
}

/* ------------------------------------------------------------------------------------------------ */
/* Principal eight-chain deviatoric stress of a network and its derivative (sec. 1.2)               */

/* B: isochoric principal stretches squared, B_i = exp(2 e_i) with e the deviatoric principal log
 * strains; S: deviatoric principal Cauchy stress S_i = c D_i, D = B - I1/3, c = mu L^-1(lam/lam_L)/(J lam
 * L^-1(1/lam_L)). Its derivative dS_i/de_j = dc3 D_i B_j + c (2 B_i delta_ij - (2/3) B_j) (dc3 = (dc/dlam)
 * lam / (3 lam^2)... below) is kept in this factored form, applied to vectors without forming the matrix. */
typedef struct dev_terms {
    double c, dc3; /* c and (dc/dlam) / (3 lam), as dS above */
    double B[3], D[3];
} dev_terms;

/* The factor c of S = c dev B* at chain stretch lam = sqrt(m3), m3 = I1* / 3, and dc3 = (dc/dlam) / (3 lam).
 * L^-1(y) / y is a function of y^2: on the fast path below the switch point of L^-1, with z = (C2 y)^2 =
 * C2^2 m3 / lambda_L^2 and r = tan x / x = num / den (tan_cf), c = cj (C1 C2 r + C3) / lambda_L and
 * dc3 = cj C1 C2^3 (r^2 - p / den) / (3 lambda_L^3), p = (num - den) / z (the same rational function as
 * tan_cf and its derivative 1 + tan^2, rearranged: no square root, one division). */
static inline void chain_c(const net_par *np, double m3, double *c_out, double *dc3_out)
{
    double il = np->il_l, cj = np->cj, z = (IL_C2 * IL_C2) * (m3 * (il * il));
    if (!np->ex && z < (IL_C2 * IL_SWITCH) * (IL_C2 * IL_SWITCH)) {
        double den, p, num = tan_cf_parts(z, &den, &p), s = 1.0 / den, r = num * s, ci = cj * il;
        *c_out = ci * (IL_C1 * IL_C2 * r + IL_C3);
        *dc3_out = ci * (il * il) * (IL_C1 * IL_C2 * IL_C2 * IL_C2 / 3.0) * (r * r - p * s);
        return;
    }
    double lam = sqrt(m3), dli, li = linv_d(lam * il, &dli, np->ex), inv = 1.0 / lam;
    *c_out = cj * li * inv;
    *dc3_out = cj * inv * (dli * il - li * inv) * inv * (1.0 / 3.0);
}

double pd_tnm_elementary(pd_tnm_fn fn, double x, int exact)
{
    switch (fn) {
    case PD_TNM_FN_TAN:
        return tan_x(x, exact);
    case PD_TNM_FN_EXP:
        return expx(x, exact);
    case PD_TNM_FN_LOG_NEAR1:
        return log_near1(x, exact);
    case PD_TNM_FN_J_M23:
        return jm23_of(x, exact);
    case PD_TNM_FN_CHAIN_C:
    case PD_TNM_FN_CHAIN_DC3: {
        net_par unit = {.cj = 1.0, .il_l = 1.0, .ex = exact != 0};
        double c, dc3;
        chain_c(&unit, x, &c, &dc3);
        return fn == PD_TNM_FN_CHAIN_C ? c : dc3;
    }
    }
    return NAN;
}

/* pre (optional): c and dc3 at these B (chain_c), from the caller */
static inline void dev_stress_pre(const net_par *np, const double B[3], double S[3], dev_terms *t, const double *pre)
{
    double i1 = B[0] + B[1] + B[2], m3 = i1 / 3.0;
    if (pre) {
        t->c = pre[0];
        t->dc3 = pre[1];
    } else {
        chain_c(np, m3, &t->c, &t->dc3);
    }
    double c = t->c;
    for (int i = 0; i < 3; i++) {
        t->B[i] = B[i];
        t->D[i] = B[i] - m3;
        S[i] = c * t->D[i];
    }
}

/* r = dS v */
static inline void dev_apply(const dev_terms *t, const double v[3], double r[3])
{
    double bv = t->B[0] * v[0] + t->B[1] * v[1] + t->B[2] * v[2];
    double a = t->dc3 * bv, g = (2.0 / 3.0) * t->c * bv, c2 = 2.0 * t->c;
    for (int i = 0; i < 3; i++)
        r[i] = a * t->D[i] + c2 * t->B[i] * v[i] - g;
}

/* r = v^T dS, i.e. r_j = sum_i v_i dS_i/de_j */
static inline void dev_tapply(const dev_terms *t, const double v[3], double r[3])
{
    double vd = v[0] * t->D[0] + v[1] * t->D[1] + v[2] * t->D[2], sv = v[0] + v[1] + v[2];
    double a = t->dc3 * vd - (2.0 / 3.0) * t->c * sv, c2 = 2.0 * t->c;
    for (int j = 0; j < 3; j++)
        r[j] = t->B[j] * (a + c2 * v[j]);
}

static double norm3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* Solve the 3x3 system m x = r by Cramer's rule (cofactors, one division). */
static inline int solve3(const double m[9], const double r[3], double x[3])
{
    double c0 = m[4] * m[8] - m[5] * m[7], c1 = m[5] * m[6] - m[3] * m[8], c2 = m[3] * m[7] - m[4] * m[6];
    double d = m[0] * c0 + m[1] * c1 + m[2] * c2;
    if (!(fabs(d) > 0) || !isfinite(d)) return -1;
    double id = 1.0 / d;
    double c3 = m[2] * m[7] - m[1] * m[8], c4 = m[0] * m[8] - m[2] * m[6], c5 = m[1] * m[6] - m[0] * m[7];
    double c6 = m[1] * m[5] - m[2] * m[4], c7 = m[2] * m[3] - m[0] * m[5], c8 = m[0] * m[4] - m[1] * m[3];
    x[0] = (c0 * r[0] + c3 * r[1] + c6 * r[2]) * id;
    x[1] = (c1 * r[0] + c4 * r[1] + c7 * r[2]) * id;
    x[2] = (c2 * r[0] + c5 * r[1] + c8 * r[2]) * id;
    return 0;
}

/* Move the strain state by de: d += de, B *= exp(2 de). */
static inline void move(double e[3], double B[3], const double de[3], int ex)
{
    for (int i = 0; i < 3; i++) {
        e[i] += de[i];
        B[i] *= expx(2.0 * de[i], ex);
    }
}

/* S += dS de (the stress linearised about the point of t) */
static inline void lin_stress(double S[3], const dev_terms *t, const double de[3])
{
    double r[3];
    dev_apply(t, de, r);
    for (int i = 0; i < 3; i++)
        S[i] += r[i];
}

/* Implicit log-space return of one network (sec. 3.2 step 4). In: B_tr = exp(2 e_tr), the isochoric
 * trial stretches squared; pre (optional): c, dc3 (chain_c), ln tau and tau at the trial.
 * Out: e = d + e_tr (only d = e - e_tr = -dgamma N is needed), S (deviatoric stress at e), tau, dgamma;
 * B is scratch. Returns 0, or -1 if Newton failed. */
static int net_return(const net_par *np, const double btr[3], const double *pre, double e[3], double B[3], double S[3],
                      double *tau_out, double *dg_out)
{
    const int ex = np->ex;
    dev_terms dS;
    e[0] = e[1] = e[2] = 0.0;
    memcpy(B, btr, 3 * sizeof *B);
    dev_stress_pre(np, B, S, &dS, pre);
    double tau = pre ? pre[3] : norm3(S);
    *dg_out = 0.0;
    *tau_out = tau;
    if (!(tau > 1e-300) || np->ln_a == -INFINITY) return 0;
    double itau = 1.0 / tau, N[3] = {S[0] * itau, S[1] * itau, S[2] * itau};
    const double ln_s = np->ln_s;
    double ln_tau = pre ? pre[2] : log(tau);
    double ln_dg_tr = np->ln_a + np->m * (ln_tau - ln_s);
    /* stiffness along N, linearised at the trial state */
    double dtau[3];
    dev_tapply(&dS, N, dtau);
    double k = dtau[0] * N[0] + dtau[1] * N[1] + dtau[2] * N[2];
    if (!(k > 0)) k = 2.0 * np->mu;
    /* scalar stage: tau(dg) = tau (1 - k dg / tau) =: tau u, solve m ln u - ln(1 - u) = C for
     * u in (0, 1), C = ln(tau / k) - ln dg_tr, by Newton on w = logit(u) (phi(w) concave, increasing) */
    /* C = ln(tau/k) - ln dg_tr = -ln X, X = k dg_tr / tau. Where the log-free bound of ln k keeps X below 1,
     * X is taken as k e^(ln dg_tr - ln tau) and ln k is not needed. */
    double dg, de[3], C, ln_tk = 0, X = -1, y = 0, tau_ref = 0, ln_ref = 0;
    double lx = ln_dg_tr - ln_tau;
    if (!ex && lx + ln_upper(k) < 0.0) {
        X = k * exp(lx);
        C = X < SMALL_X ? SMALL_C + 1.0 : SMALL_C - 1.0; /* only its side of SMALL_C is used below */
    } else {
        ln_tk = ln_tau - log(k);
        C = ln_tk - ln_dg_tr;
    }
    if (C > (ex ? SMALL_C_EXACT : SMALL_C)) {
        /* little flow, x = k dg / tau < 1e-4 (exact_functions: 1e-6): ln x - m ln(1 - x) = -C, i.e.
         * x = X (1 - x)^m with X = e^-C, by Lagrange inversion x = X - m X^2 + m (3m - 1)/2 X^3 + O(m^3 X^4);
         * keep the linearised stress and the trial direction, the neglected terms are O(x^2) of tau */
        double x = X >= 0 ? X : exp(-C), mx = np->m * x;
        x *= ex ? 1.0 - mx : 1.0 - mx * (1.0 - 0.5 * (3.0 * np->m - 1.0) * x);
        dg = x * tau / k;
        for (int i = 0; i < 3; i++)
            de[i] = -dg * N[i];
        move(e, B, de, ex);
        lin_stress(S, &dS, de);
        *tau_out = norm3(S);
        *dg_out = dg;
        return 0;
    }
    if (X >= 0 && np->m * X <= MODERATE_MX) {
        /* moderate flow: x = X (1 - x)^m as v = ln(x / X) = m ln(1 - x), F(v) = v - m ln(1 - X e^v) = 0
         * (increasing, convex), by Halley's method from the Lagrange series above (relative error
         * ~ (8/3) (m X)^3 <= 2e-2); E = e^v is carried by the series exp of the steps. ln dg = ln dg_tr + v. */
        double m = np->m, E = 1.0 - m * X * (1.0 - 0.5 * (3.0 * m - 1.0) * X), x = X * E;
        double v = log_near1(E, 0), L = log_near1(1.0 - x, 0);
        for (int it = 0; it < 8; it++) {
            /* Halley's step dv = (F / F') / (1 - F F'' / (2 F'^2)), F' = P / Q, F'' = m x / Q^2 with
             * P = 1 - x + m x, Q = 1 - x, in one division */
            double A = v - m * L, Q = 1.0 - x, P = Q + m * x;
            double dv = A * Q * P / (P * P - 0.5 * A * m * x);
            v -= dv;
            E *= expx(-dv, 0);
            x = X * E;
            L = log_near1(1.0 - x, 0);
            /* cubic convergence: the error left is ~dv^3 < 1e-9, which the full Newton below removes (its
             * first step then needs no more than with the converged start) */
            if (fabs(dv) < 1e-3) break;
        }
        dg = x * tau / k;
        y = ln_dg_tr + v;
        tau_ref = tau * (1.0 - x);
        ln_ref = ln_tau + L;
    } else {
        if (X >= 0) {
            ln_tk = ln_tau - log(k);
            C = ln_tk - ln_dg_tr;
        }
        /* phi(w) = w - (m - 1) softplus(-w), phi' = u + m (1 - u), 1 - u = 1 / (1 + e^w); after a Newton
         * step below 1e-3, e^w and softplus(-w) are carried along by series instead of exp and log1p */
        double w = C < 0 ? C / np->m : C, ew = exp(w);
        double sp = w < 0 ? -w + log1p(ew) : log1p(1.0 / ew);
        for (int it = 0; it < 60; it++) {
            double omu = 1.0 / (1.0 + ew);
            double phi = w - (np->m - 1.0) * sp;
            double fp = (1.0 - omu) + np->m * omu, dw = (phi - C) / fp;
            if (!ex) {
                /* Halley's correction (cubic convergence), phi'' = (1 - m) u (1 - u); kept within [1/2, 2] of
                 * the Newton step */
                double h = 1.0 - 0.5 * dw * (1.0 - np->m) * omu * (1.0 - omu) / fp;
                if (h > 0.5 && h < 2.0) dw /= h;
            }
            w -= dw;
            if (ex || !(fabs(dw) < 1e-3)) {
                ew = exp(w);
                sp = w < 0 ? -w + log1p(ew) : log1p(1.0 / ew);
            } else {
                /* softplus(-(w - dw)) by its Taylor series to dw^3 (error < dw^4 / 24 < 5e-14) */
                double v = omu * (1.0 - omu);
                ew *= expx(-dw, 0);
                sp += dw * (omu + dw * (0.5 * v + dw * v * (1.0 - 2.0 * omu) / 6.0));
            }
            if (fabs(dw) < 1e-5) break;
        }
        dg = tau / (k * (1.0 + ew));
        /* ln dg = ln(tau/k) - softplus(w) = ln(tau/k) - w - softplus(-w); the linearised stress after the
         * scalar stage is tau u, ln u = -softplus(-w) */
        y = ex ? log(dg) : ln_tk - w - sp;
        tau_ref = tau * ew / (1.0 + ew);
        ln_ref = ln_tau - sp;
    }
    {
        /* the flow direction at the end to first order in dg, N(e) = N + (1 / tau) (I - N N^T) dS (e - e_tr),
         * e - e_tr = -dg N: the first full Newton step below is then ~10x smaller (1e-7 of the elastic strain) */
        double dn[3], g = dg / tau;
        dev_apply(&dS, N, dn);
        for (int i = 0; i < 3; i++)
            de[i] = -dg * (N[i] + g * (k * N[i] - dn[i]));
    }
    move(e, B, de, ex);
    /* full Newton on (e, y = ln dg): R1 = e - e_tr + dg N(e), R2 = ln_a + m ln(tau(e)/s) - y; ln tau is
     * carried as ln of the ratio to the last stress (tau_ref, ln_ref). The test after a step: below 1e-6 of the
     * elastic strain and 1e-4 in ln dg (the exact_functions reference: 1e-5) leaves < 4e-11 of the elastic
     * strain and < 3e-9 in ln dg (the next step's size, measured over the standard impact; quadratic
     * convergence). */
    const double dy_tol = ex ? 1e-5 : 1e-4;
    for (int it = 0; it < 40; it++) {
        dev_stress_pre(np, B, S, &dS, NULL);
        tau = norm3(S);
        if (!(tau > 1e-300)) tau = 1e-300;
        double it_ = 1.0 / tau, mt = np->m * it_, g1 = dg * it_, m1 = np->m - 1.0;
        for (int i = 0; i < 3; i++)
            N[i] = S[i] * it_;
        double jm[9], r[3];
        dev_tapply(&dS, N, dtau);
        double ln_t = ex || !(tau_ref > 1e-300) ? log(tau) : ln_ref + log_ratio(tau, tau_ref);
        tau_ref = tau;
        ln_ref = ln_t;
        double r2 = np->ln_a + np->m * (ln_t - ln_s) - y;
        /* J = I + dg dN/de + dg N (m/tau) dtau/de = I + (dg/tau) [dS + (m - 1) N dtau], with
         * dS = 2 c diag(B) + (dc3 D - 2c/3) B^T (dev_terms) */
        double c2 = 2.0 * dS.c * g1, c3 = (2.0 / 3.0) * dS.c;
        for (int i = 0; i < 3; i++) {
            r[i] = -(e[i] + dg * N[i]) - dg * N[i] * r2;
            double mn = g1 * m1 * N[i], ai = g1 * (dS.dc3 * dS.D[i] - c3);
            for (int j = 0; j < 3; j++)
                jm[3 * i + j] = ai * dS.B[j] + mn * dtau[j];
            jm[4 * i] += 1.0 + c2 * dS.B[i];
        }
        if (solve3(jm, r, de)) return -1;
        double dy = r2 + mt * (dtau[0] * de[0] + dtau[1] * de[1] + dtau[2] * de[2]);
        double damp = fabs(dy) > 4.0 ? 4.0 / fabs(dy) : 1.0;
        double demax = 0, emax = 0; /* emax: elastic strain scale |B - 1| / 2 */
        for (int i = 0; i < 3; i++) {
            de[i] *= damp;
            if (fabs(de[i]) > demax) demax = fabs(de[i]);
            if (fabs(B[i] - 1.0) > emax) emax = fabs(B[i] - 1.0);
        }
        emax *= 0.5;
        y += damp * dy;
        dg = ex ? exp(y) : dg * expx(damp * dy, 0);
        if (damp == 1.0 && demax <= 1e-6 * (emax + 1e-8) && fabs(dy) < dy_tol) {
            for (int i = 0; i < 3; i++) /* B is not needed after the last step */
                e[i] += de[i];
            lin_stress(S, &dS, de);
            /* |S| linearised as S: d|S| = N dS de = dtau de, the term dropped |(I - N N^T) dS de|^2 / (2 tau)
             * is below 1e-12 of tau (de < 1e-6 of the elastic strain) */
            *tau_out = tau + (dtau[0] * de[0] + dtau[1] * de[1] + dtau[2] * de[2]);
            *dg_out = dg;
            return 0;
        }
        move(e, B, de, ex);
    }
    return -1;
}

/* From the eigenvalues beta_i of the trial b^e: the isochoric B_tr = J_e^(-2/3) beta, J_e = J (det Fv = 1). */
static void iso_b(const double beta[3], double jm23, double btr[3])
{
    for (int i = 0; i < 3; i++)
        btr[i] = beta[i] * jm23;
}

/* exp-map factors exp(d_i), d = e - e_tr made exactly trace-free so det Fv is preserved. */
static void flow_factors(const double d[3], double x[3], int ex)
{
    double m = (d[0] + d[1] + d[2]) / 3.0;
    for (int i = 0; i < 3; i++)
        x[i] = expx(d[i] - m, ex);
}

/* Network C stress (sec. 1.3) from b = F F^T, full 3x3. */
static void stress_c(const pd_tnm_params *p, const step_const *c, double J, const double b[9], double sig[9])
{
    double jm23 = c->jm23, bs[9], bb[9];
    for (int i = 0; i < 9; i++)
        bs[i] = jm23 * b[i];
    mul3(bs, bs, bb);
    double i1 = bs[0] + bs[4] + bs[8], trbb = bb[0] + bb[4] + bb[8];
    double i2 = 0.5 * (i1 * i1 - trbb), lam = sqrt(i1 / 3.0);
    double ratio = linv(lam / p->lambda_lock, c->ex) / c->linv0;
    double mu = p->mu_c_pa * c->f_theta / (1.0 + p->q);
    double c8 = mu * ratio / (J * lam), cq = mu * p->q / J;
    double vol = c->kap_c * (J - 1.0);
    for (int i = 0; i < 9; i++) {
        double del = (i % 4 == 0) ? 1.0 : 0.0;
        sig[i] = c8 * (bs[i] - i1 / 3.0 * del) + cq * (i1 * bs[i] - bb[i] - (2.0 / 3.0) * i2 * del) + vol * del;
    }
}

/* Eight-chain energy per unit shear modulus at chain stretch lam (sec. 1.2):
 * 3 lambda_L [G(y) - G(y0)] / L^-1(y0), y = lam / lambda_L, y0 = 1 / lambda_L. */
static double w8_c(const pd_tnm_params *p, const step_const *c, double lam)
{
    double h = (lam - 1.0) * c->il_l, y = lam * c->il_l, dgi; /* h = y - y0 */
    if (!c->ex && fabs(h) < 2e-3 && isfinite(c->ld[2])) {
        /* G(y0 + h) - G(y0) by its Taylor series to h^4 (L^-1 and three derivatives at y0): truncation
         * ~ L'''' h^5 / 120, at most 2.7e-10 of the result for |h| < 2e-3 and lambda_L >= 1.5 */
        dgi = h * (c->linv0 + h * (0.5 * c->ld[0] + h * (c->ld[1] / 6.0 + h * (c->ld[2] / 24.0))));
    } else if (!c->ex && y < IL_SWITCH && isfinite(c->iq0)) {
        /* both below the switch point: -ln cos x = ln(1 + tan^2 x) / 2, the difference as the log of the
         * ratio (a series near 1, log_near1) instead of two log1p */
        double t = tan_cf(IL_C2 * y);
        dgi = (0.5 * IL_C1 / IL_C2) * log_near1((1.0 + t * t) * c->iq0, 0) + 0.5 * IL_C3 * h * (y + c->il_l);
    } else {
        dgi = linv_int(y, c->ex) - c->g0;
    }
    return 3.0 * p->lambda_lock * dgi / c->linv0;
}

/* T9: energy released by the softening of mu_B, psi_hat_B (mu_B,n - mu_B,n+1) >= 0, at chain stretch lam. */
static double softening_release(const pd_tnm_params *p, const step_const *c, double lam, double dmu)
{
    if (!(dmu > 1e-12 * p->mu_bi_pa)) return 0.0; /* skip the energy of negligible softening */
    return c->f_theta * w8_c(p, c, lam) * dmu;
}

/* ------------------------------------------------------------------------------------------------ */
/* Public API                                                                                       */

void pd_tnm_state_init(const pd_tnm_params *p, pd_tnm_state *s)
{
    memset(s, 0, sizeof *s);
    for (int i = 0; i < 9; i += 4)
        s->fv_a[i] = s->fv_b[i] = s->f_prev[i] = 1.0;
    s->mu_b_pa = p->mu_bi_pa;
    s->dissipated_j_m3 = 0.0;
}

double pd_tnm_shear_modulus_pa(const pd_tnm_params *p)
{
    double ft, gt;
    temp_factors(p, &ft, &gt);
    return ft * (p->mu_a_pa + p->mu_bi_pa + p->mu_c_pa);
}

double pd_tnm_bulk_modulus_pa(const pd_tnm_params *p)
{
    double ka, kb, kc;
    kappas(p, &ka, &kb, &kc);
    return ka + kb + kc;
}

/* The fast path below is taken where the trial flow fraction x = k dgamma / tau is below FAST_X; a
 * necessary condition, ln dgamma < ln(FAST_X / 6), spares the exp of most flowing steps. */
#define FAST_X 1e-7
#define FAST_LN_DG_MAX (-17.90)
/* Below this flow fraction the step is elastic to double precision (Fv, mu_B unchanged, no flow term):
 * the terms dropped are below 1e-16 of the deviatoric stress. */
#define ELASTIC_LN_X (-36.84) /* ln 1e-16 */

/* An upper bound of ln x_up (x_up = 6 I1* dgamma / |dev b*|, the bound of the trial flow fraction) from
 * tau = c |dev b*| and m3 = I1* / 3 (all positive, normal): ln 18 + ln m3 + ln dgamma - ln |dev b*|. */
static inline double ln_flow_fraction_upper(const net_par *np, double tau, double nd, double m3)
{
    return np->ln_a + np->m * (ln_upper(tau) - np->ln_s) + 2.8903717578961647 + (m3 - 1.0) - ln_lower(nd);
}

/* Fast path for negligible flow, without eigen-decomposition (tensor form of sec. 1.2): the eight-chain
 * deviatoric stress is c(lambda*) dev b*, so tau and the trial flow follow from b* directly. When the
 * trial flow fraction x = k dgamma / tau is below 1e-7 (k bounded above by 6 c I1*), the step is taken
 * with the forward dgamma: b* <- b* (I - 2 dgamma N), Fe <- (I - dgamma N + dgamma^2 N^2 / 2) Fe, with
 * errors O(x^2) of tau and O(dgamma^3) in det Fv. Returns 1 if it took the step, 0 to use the full
 * return. fe, be: trial Fe and b^e (3x3, be symmetric). */
static int fast_step(const net_par *np, double J, const double fe[9], const double be[9], const double f[9],
                     double fv[9], double sig[9], double *tau_out, double *dg_out, double *lam_out)
{
    if (np->ln_a == -INFINITY) return 0;
    double jm23 = np->jm23, bs[9];
    for (int i = 0; i < 9; i++)
        bs[i] = jm23 * be[i];
    double i1 = bs[0] + bs[4] + bs[8], m3 = i1 / 3.0, lam = sqrt(m3);
    double dev[9];
    memcpy(dev, bs, sizeof dev);
    dev[0] -= m3;
    dev[4] -= m3;
    dev[8] -= m3;
    double nd2 = 0;
    for (int i = 0; i < 9; i++)
        nd2 += dev[i] * dev[i];
    double nd = sqrt(nd2);
    double c = np->cj * linv(lam * np->il_l, np->ex) / lam;
    double tau = c * nd;
    if (!(tau > 1e-300)) return 0;
    if (nd > 1e-300 && ln_flow_fraction_upper(np, tau, nd, m3) < ELASTIC_LN_X) {
        /* elastic to double precision: Fv unchanged */
        double vol = np->kap * (J - 1.0);
        for (int i = 0; i < 9; i++)
            sig[i] = c * dev[i] + ((i % 4 == 0) ? vol : 0.0);
        *tau_out = tau;
        *dg_out = 0.0;
        *lam_out = lam;
        return 1;
    }
    double ln_dg = np->ln_a + np->m * (log(tau) - np->ln_s);
    /* x_up = k_up dg / tau = 6 I1* dg / |dev b*| < FAST_X; k_up / tau >= 6 (|dev b*| <= I1*) */
    if (!(ln_dg < FAST_LN_DG_MAX)) return 0;
    double dg = exp(ln_dg), in = 1.0 / nd, n[9], nb[9], n2[9];
    if (!(6.0 * i1 * dg < FAST_X * nd)) return 0;
    for (int i = 0; i < 9; i++)
        n[i] = dev[i] * in;
    mul3(n, bs, nb);
    mul3(n, n, n2);
    double vol = np->kap * (J - 1.0), tr = nb[0] + nb[4] + nb[8];
    for (int i = 0; i < 9; i++) {
        double del = (i % 4 == 0) ? 1.0 : 0.0;
        sig[i] = c * (dev[i] - 2.0 * dg * (nb[i] - tr / 3.0 * del)) + vol * del;
    }
    /* the deviatoric stress after the flow, for the dissipation J dgamma tau */
    *tau_out = tau * (1.0 - 2.0 * dg *
                                (nb[0] * n[0] + nb[1] * n[1] + nb[2] * n[2] + nb[3] * n[3] + nb[4] * n[4] +
                                 nb[5] * n[5] + nb[6] * n[6] + nb[7] * n[7] + nb[8] * n[8]) /
                                nd);
    *dg_out = dg;
    *lam_out = lam;
    double minv[9], fen[9], feni[9];
    for (int i = 0; i < 9; i++)
        minv[i] = ((i % 4 == 0) ? 1.0 : 0.0) - dg * n[i] + 0.5 * dg * dg * n2[i];
    mul3(minv, fe, fen);
    inv3(fen, det3(fen), feni);
    mul3(feni, f, fv);
    return 1;
}

/* One network, full 3x3: trial, eigen-decomposition, return, stress and Fv update. */
static int net_update3(const net_par *np, const double f[9], double J, double fv[9], double sig[9], double *tau,
                       double *dg, double *w8_trial)
{
    double fvi[9], fe[9], be[9], beta[3], v[9], btr[3], e[3], B[3], S[3], x[3];
    inv3(fv, det3(fv), fvi);
    mul3(f, fvi, fe);
    aat3(fe, be);
    double lam_f;
    if (fast_step(np, J, fe, be, f, fv, sig, tau, dg, &lam_f)) {
        if (w8_trial) *w8_trial = lam_f;
        return 0;
    }
    eig_sym3(be, beta, v);
    for (int i = 0; i < 3; i++)
        if (!(beta[i] > 0)) return -1;
    iso_b(beta, np->jm23, btr);
    if (w8_trial) *w8_trial = sqrt((btr[0] + btr[1] + btr[2]) / 3.0); /* chain stretch; energy by caller */
    if (net_return(np, btr, NULL, e, B, S, tau, dg)) return -1;
    double vol = np->kap * (J - 1.0);
    flow_factors(e, x, np->ex);
    double minv[9];
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++) {
            double si = 0, mi = 0;
            for (int k = 0; k < 3; k++) {
                double nn = v[3 * i + k] * v[3 * j + k];
                si += S[k] * nn;
                mi += x[k] * nn;
            }
            sig[3 * i + j] = sig[3 * j + i] = si + (i == j ? vol : 0.0);
            minv[3 * i + j] = minv[3 * j + i] = mi;
        }
    double fen[9], feni[9];
    mul3(minv, fe, fen);
    inv3(fen, det3(fen), feni);
    mul3(feni, f, fv);
    return 0;
}

static pd_status check_f(const double f[9], double dt_s, double J)
{
    /* one test for all nine: a sum with an infinite or NaN term is not finite (nor is one past DBL_MAX) */
    double z = ((f[0] + f[1]) + (f[2] + f[3])) + ((f[4] + f[5]) + (f[6] + f[7])) + f[8];
    if (!isfinite(z) || !(J > 0) || !isfinite(J) || !(dt_s >= 0) || !isfinite(dt_s)) return PD_ENUMERIC;
    return PD_OK;
}

static pd_status step3(const pd_tnm_params *p, const double f[9], double dt_s, pd_tnm_state *s, double sigma_pa[9])
{
    double J = det3(f);
    if (check_f(f, dt_s, J)) return PD_ENUMERIC;
    step_const c;
    step_init(p, dt_s, J, &c);
    net_par na, nb;
    double sa[9], sb[9], sc[9], b[9], tau_a, tau_b, dg_a, dg_b, w8b, mu_b0 = s->mu_b_pa;
    pd_tnm_state *n = s; /* updated in place: the caller works on a copy it drops on failure */
    /* network A, then mu_B exactly for the frozen dgamma_A (sec. 3.2 step 6), then B */
    net_setup(p, &c, p->mu_a_pa, c.kap_a, p->tau_hat_a_pa, p->m_a, J, &na);
    if (net_update3(&na, f, J, n->fv_a, sa, &tau_a, &dg_a, NULL)) return PD_ENUMERIC;
    n->mu_b_pa = p->mu_bf_pa + (mu_b0 - p->mu_bf_pa) * expx(-p->beta * dg_a, c.ex);
    net_setup(p, &c, n->mu_b_pa, c.kap_b, p->tau_hat_b_pa, p->m_b, J, &nb);
    if (net_update3(&nb, f, J, n->fv_b, sb, &tau_b, &dg_b, &w8b)) return PD_ENUMERIC;
    n->i1_a = n->i1_b = 0.0; /* not kept on the full path: the wave speed computes them */
    aat3(f, b);
    stress_c(p, &c, J, b, sc);
    for (int i = 0; i < 9; i++)
        sigma_pa[i] = sa[i] + sb[i] + sc[i];
    /* T9: D = J (dg_A tau_A + dg_B tau_B) + psi_hat_B (mu_B,n - mu_B,n+1) >= 0 */
    n->dissipated_j_m3 += J * (dg_a * tau_a + dg_b * tau_b) + softening_release(p, &c, w8b, mu_b0 - n->mu_b_pa);
    for (int i = 0; i < 9; i++)
        if (!isfinite(sigma_pa[i])) return PD_ENUMERIC;
    return PD_OK;
}

/* ---- axisymmetric block form: (r, z) block [0 1; 3 4] and hoop 8 ---- */

/* The trial of one network on the block form, which needs neither its modulus nor the other networks
 * (network B's is computed before A's return, so that the two overlap): Fe = F Fv^-1 (block and hoop), b^e,
 * the isochoric b* and its deviator, and the chain factor per unit cj (chain_c is linear in cj). */
typedef struct axi_trial {
    double e0, e1, e3, e4, e8;          /* Fe */
    double b00, b01, b11;               /* b^e = Fe Fe^T, block */
    double s00, s01, s11, s22, m3, lam; /* b* = J^(-2/3) b^e, I1* / 3, chain stretch */
    double d00, d11, d22, nd;           /* dev b*, |dev b*| */
    double c1, dc31;                    /* c / cj, dc3 / cj */
} axi_trial;

static void axi_trial_of(const step_const *c, const double f[9], const double fv[9], axi_trial *t)
{
    /* Fe = F Fv^-1 on the block and the hoop component (one division for both inverses) */
    double dv2 = fv[0] * fv[4] - fv[1] * fv[3], gv = 1.0 / (dv2 * fv[8]), id2 = fv[8] * gv;
    double i0 = fv[4] * id2, i1 = -fv[1] * id2, i3 = -fv[3] * id2, i4 = fv[0] * id2;
    t->e0 = f[0] * i0 + f[1] * i3;
    t->e1 = f[0] * i1 + f[1] * i4;
    t->e3 = f[3] * i0 + f[4] * i3;
    t->e4 = f[3] * i1 + f[4] * i4;
    t->e8 = f[8] * dv2 * gv;
    t->b00 = t->e0 * t->e0 + t->e1 * t->e1;
    t->b01 = t->e0 * t->e3 + t->e1 * t->e4;
    t->b11 = t->e3 * t->e3 + t->e4 * t->e4;
    double j = c->jm23;
    t->s00 = j * t->b00;
    t->s01 = j * t->b01;
    t->s11 = j * t->b11;
    t->s22 = j * t->e8 * t->e8;
    t->m3 = (t->s00 + t->s11 + t->s22) / 3.0;
    net_par unit = {.cj = 1.0, .il_l = c->il_l, .ex = c->ex};
    chain_c(&unit, t->m3, &t->c1, &t->dc31);
    t->lam = sqrt(t->m3);
    t->d00 = t->s00 - t->m3;
    t->d11 = t->s11 - t->m3;
    t->d22 = t->s22 - t->m3;
    t->nd = sqrt(t->d00 * t->d00 + 2.0 * t->s01 * t->s01 + t->d11 * t->d11 + t->d22 * t->d22);
}

/* One network on the block form from its trial; i1_out: I1* of its elastic part after the step (kept for the
 * wave speed). */
static int net_update_axi(const net_par *np, const axi_trial *tr, const double f[9], double J, double fv[9],
                          double sig[9], double *tau, double *dg, double *w8_trial, double *i1_out)
{
    double e0 = tr->e0, e1 = tr->e1, e3 = tr->e3, e4 = tr->e4, e8 = tr->e8;
    double b00 = tr->b00, b01 = tr->b01, b11 = tr->b11;
    double beta[3], cs, sn, btr[3], e[3], B[3], S[3], x[3];
    double pre[4];
    int have_pre = 0;
    if (np->ln_a != -INFINITY) {
        /* the fast path of fast_step (see there) on the block form */
        double s00 = tr->s00, s01 = tr->s01, s11 = tr->s11, s22 = tr->s22, m3 = tr->m3, lam = tr->lam;
        double d00 = tr->d00, d11 = tr->d11, d22 = tr->d22, nd = tr->nd;
        pre[0] = np->cj * tr->c1;
        pre[1] = np->cj * tr->dc31;
        double c = pre[0], t = c * nd;
        if (t > 1e-300 && nd > 1e-300 && ln_flow_fraction_upper(np, t, nd, m3) < ELASTIC_LN_X) {
            /* elastic to double precision: Fv unchanged */
            double vol = np->kap * (J - 1.0);
            sig[0] = c * d00 + vol;
            sig[4] = c * d11 + vol;
            sig[8] = c * d22 + vol;
            sig[1] = sig[3] = c * s01;
            sig[2] = sig[5] = sig[6] = sig[7] = 0.0;
            *tau = t;
            *dg = 0.0;
            if (w8_trial) *w8_trial = lam;
            *i1_out = 3.0 * m3;
            return 0;
        }
        double ln_t = t > 1e-300 ? log(t) : 0.0, ln_dg = np->ln_a + np->m * (ln_t - np->ln_s), g = 0;
        pre[2] = ln_t;
        pre[3] = t;
        have_pre = t > 1e-300;
        /* little flow on the block form, without the eigen-decomposition (the tensor form of net_return's
         * small-flow branch, sec. 1.2): N = dev b* / |dev b*|, q = N b* (they commute), the stiffness along N
         * k = dc3 |dev b*|^2 + 2 c tr(N^2 b*) <= dc3 |dev b*|^2 + 2 c I1* (dc3 >= 0: L^-1(y)/y increases), so
         * the bound of ln X = ln(k dg_tr / tau) decides without k. x = X (1 - x)^m by the same series; the
         * stress is linearised about the trial, S = c dev b* - dg (dc3 |dev b*| dev b* + 2 c dev q), and
         * tau = tau_tr - k dg (both O(x^2) of tau from the implicit solution, x < 1e-4); Fe <- exp(-dg N) Fe by
         * its series to dg^2 (dg < 1e-5 here: the dg^3 term is below 1e-15). */
        /* the exact_functions reference keeps the forward-dgamma form of fast_step (see there) below x = 1e-7 */
        double dc3 = pre[1];
        int small = 0;
        if (t > 1e-300 && nd > 1e-300)
            small = !np->ex ? ln_dg - ln_t + ln_upper(dc3 * nd * nd + 6.0 * c * m3) < -SMALL_C
                            : ln_dg < FAST_LN_DG_MAX && 18.0 * m3 * (g = exp(ln_dg)) < FAST_X * nd;
        if (small) {
            double in = 1.0 / nd;
            double n00 = d00 * in, n01 = s01 * in, n11 = d11 * in, n22 = d22 * in;
            double q00 = n00 * s00 + n01 * s01, q01 = n00 * s01 + n01 * s11, q11 = n01 * s01 + n11 * s11;
            double q22 = n22 * s22, tq = (q00 + q11 + q22) / 3.0;
            double nq = q00 * n00 + 2.0 * q01 * n01 + q11 * n11 + q22 * n22; /* tr(N^2 b*) */
            double cd = c;
            if (!np->ex) {
                double k = dc3 * nd * nd + 2.0 * c * nq, m = np->m;
                if (!(k > 0)) k = 2.0 * np->mu;
                double X = k * exp(ln_dg) / t, x = X * (1.0 - m * X * (1.0 - 0.5 * (3.0 * m - 1.0) * X));
                g = x * t / k;
                cd = c - g * dc3 * nd;
                *tau = t - k * g;
            } else {
                *tau = t * (1.0 - 2.0 * g * nq / nd);
            }
            double vol = np->kap * (J - 1.0), c2g = 2.0 * c * g;
            sig[0] = cd * d00 - c2g * (q00 - tq) + vol;
            sig[4] = cd * d11 - c2g * (q11 - tq) + vol;
            sig[8] = cd * d22 - c2g * (q22 - tq) + vol;
            sig[1] = sig[3] = cd * s01 - c2g * q01;
            sig[2] = sig[5] = sig[6] = sig[7] = 0.0;
            *dg = g;
            if (w8_trial) *w8_trial = lam;
            double h = 0.5 * g * g;
            double m00 = 1.0 - g * n00 + h * (n00 * n00 + n01 * n01), m01 = -g * n01 + h * n01 * (n00 + n11);
            double m11 = 1.0 - g * n11 + h * (n01 * n01 + n11 * n11), m22 = 1.0 - g * n22 + h * n22 * n22;
            double a0 = m00 * e0 + m01 * e3, a1 = m00 * e1 + m01 * e4, a3 = m01 * e0 + m11 * e3,
                   a4 = m01 * e1 + m11 * e4;
            double da = a0 * a4 - a1 * a3, h8 = m22 * e8, ga = 1.0 / (da * h8), ida = h8 * ga;
            double k0 = a4 * ida, k1 = -a1 * ida, k3 = -a3 * ida, k4 = a0 * ida;
            fv[0] = k0 * f[0] + k1 * f[3];
            fv[1] = k0 * f[1] + k1 * f[4];
            fv[3] = k3 * f[0] + k4 * f[3];
            fv[4] = k3 * f[1] + k4 * f[4];
            fv[8] = f[8] * da * ga;
            *i1_out = np->jm23 * (a0 * a0 + a1 * a1 + a3 * a3 + a4 * a4 + m22 * m22 * e8 * e8);
            return 0;
        }
    }
    eig_sym2(b00, b01, b11, &beta[0], &beta[1], &cs, &sn);
    beta[2] = e8 * e8;
    if (!(beta[0] > 0) || !(beta[1] > 0) || !(beta[2] > 0)) return -1;
    iso_b(beta, np->jm23, btr);
    if (w8_trial) *w8_trial = sqrt((btr[0] + btr[1] + btr[2]) / 3.0); /* chain stretch; energy by caller */
    if (net_return(np, btr, have_pre ? pre : NULL, e, B, S, tau, dg)) return -1;
    double vol = np->kap * (J - 1.0);
    double cc = cs * cs, ss = sn * sn, csn = cs * sn;
    sig[0] = S[0] * cc + S[1] * ss + vol;
    sig[4] = S[0] * ss + S[1] * cc + vol;
    sig[1] = sig[3] = (S[0] - S[1]) * csn;
    sig[8] = S[2] + vol;
    sig[2] = sig[5] = sig[6] = sig[7] = 0.0;
    flow_factors(e, x, np->ex);
    double m00 = x[0] * cc + x[1] * ss, m11 = x[0] * ss + x[1] * cc, m01 = (x[0] - x[1]) * csn;
    /* Fe_new = Minv Fe; Fv_new = Fe_new^-1 F */
    double n0 = m00 * e0 + m01 * e3, n1 = m00 * e1 + m01 * e4;
    double n3 = m01 * e0 + m11 * e3, n4 = m01 * e1 + m11 * e4;
    double dn = n0 * n4 - n1 * n3, h8 = x[2] * e8, gn = 1.0 / (dn * h8), idn = h8 * gn;
    double k0 = n4 * idn, k1 = -n1 * idn, k3 = -n3 * idn, k4 = n0 * idn;
    fv[0] = k0 * f[0] + k1 * f[3];
    fv[1] = k0 * f[1] + k1 * f[4];
    fv[3] = k3 * f[0] + k4 * f[3];
    fv[4] = k3 * f[1] + k4 * f[4];
    fv[8] = f[8] * dn * gn;
    *i1_out = np->jm23 * (n0 * n0 + n1 * n1 + n3 * n3 + n4 * n4 + x[2] * x[2] * e8 * e8);
    return 0;
}

static pd_status step_axi(const pd_tnm_params *p, const double f[9], double dt_s, pd_tnm_state *s, double sigma_pa[9])
{
    /* f is pd_tnm_update_axi's (checked there) or an interpolated sub-step U = exp(L/2) (finite, J > 0) */
    double J = (f[0] * f[4] - f[1] * f[3]) * f[8];
    if (!(J > 0)) return PD_ENUMERIC;
    step_const c;
    step_init(p, dt_s, J, &c);
    /* network C first (no state): its square root and division overlap with the chains of A and B */
    double jm23 = c.jm23;
    double b00 = jm23 * (f[0] * f[0] + f[1] * f[1]), b01 = jm23 * (f[0] * f[3] + f[1] * f[4]);
    double b11 = jm23 * (f[3] * f[3] + f[4] * f[4]), b22 = jm23 * f[8] * f[8];
    double bb00 = b00 * b00 + b01 * b01, bb01 = b01 * (b00 + b11), bb11 = b01 * b01 + b11 * b11;
    double bb22 = b22 * b22;
    double i1 = b00 + b11 + b22, i2 = 0.5 * (i1 * i1 - (bb00 + bb11 + bb22));
    /* c8 = mu L^-1(lam / lambda_L) / (J lam L^-1(1 / lambda_L)): the chain factor of A and B (chain_c) */
    double mu = p->mu_c_pa * c.f_theta * c.iq1, c8, dc3;
    net_par nc = {.cj = mu * c.ijl, .il_l = c.il_l, .ex = c.ex};
    chain_c(&nc, i1 / 3.0, &c8, &dc3);
    double cq = mu * p->q * c.ijl * c.linv0, vol = c.kap_c * (J - 1.0);
    double iso = -c8 * i1 / 3.0 - cq * (2.0 / 3.0) * i2 + vol;
    double sc0 = c8 * b00 + cq * (i1 * b00 - bb00) + iso, sc4 = c8 * b11 + cq * (i1 * b11 - bb11) + iso;
    double sc8 = c8 * b22 + cq * (i1 * b22 - bb22) + iso, sc1 = c8 * b01 + cq * (i1 * b01 - bb01);
    net_par na, nb;
    double sa[9], sb[9], tau_a, tau_b, dg_a, dg_b, w8b, mu_b0 = s->mu_b_pa;
    pd_tnm_state *n = s; /* updated in place: the caller works on a copy it drops on failure */
    axi_trial ta, tb;
    axi_trial_of(&c, f, n->fv_a, &ta);
    axi_trial_of(&c, f, n->fv_b, &tb);
    net_setup(p, &c, p->mu_a_pa, c.kap_a, p->tau_hat_a_pa, p->m_a, J, &na);
    double i1a, i1b;
    if (net_update_axi(&na, &ta, f, J, n->fv_a, sa, &tau_a, &dg_a, NULL, &i1a)) return PD_ENUMERIC;
    n->mu_b_pa = p->mu_bf_pa + (mu_b0 - p->mu_bf_pa) * expx(-p->beta * dg_a, c.ex);
    net_setup(p, &c, n->mu_b_pa, c.kap_b, p->tau_hat_b_pa, p->m_b, J, &nb);
    if (net_update_axi(&nb, &tb, f, J, n->fv_b, sb, &tau_b, &dg_b, &w8b, &i1b)) return PD_ENUMERIC;
    n->i1_a = i1a;
    n->i1_b = i1b;
    sigma_pa[0] = sa[0] + sb[0] + sc0;
    sigma_pa[4] = sa[4] + sb[4] + sc4;
    sigma_pa[8] = sa[8] + sb[8] + sc8;
    sigma_pa[1] = sigma_pa[3] = sa[1] + sb[1] + sc1;
    sigma_pa[2] = sigma_pa[5] = sigma_pa[6] = sigma_pa[7] = 0.0;
    n->dissipated_j_m3 += J * (dg_a * tau_a + dg_b * tau_b) + softening_release(p, &c, w8b, mu_b0 - n->mu_b_pa);
    if (!isfinite(sigma_pa[0] + sigma_pa[1] + sigma_pa[4] + sigma_pa[8])) return PD_ENUMERIC;
    return PD_OK;
}

static double net_i1(const double f[9], const double fv[9], int ex);

/* Elastic energy of network N from its Fv (per unit reference volume; volumetric part added by caller). */
static double net_energy(const pd_tnm_params *p, const step_const *c, double mu, const double f[9], const double fv[9])
{
    return mu * w8_c(p, c, sqrt(net_i1(f, fv, c->ex) / 3.0));
}

double pd_tnm_free_energy_j_m3(const pd_tnm_params *p, const pd_tnm_state *s, const double f[9])
{
    step_const c;
    double J = det3(f), b[9], bb[9];
    step_init(p, 0.0, J, &c);
    double wa = net_energy(p, &c, p->mu_a_pa * c.f_theta, f, s->fv_a);
    double wb = net_energy(p, &c, s->mu_b_pa * c.f_theta, f, s->fv_b);
    aat3(f, b);
    double jm23 = c.jm23;
    for (int i = 0; i < 9; i++)
        b[i] *= jm23;
    mul3(b, b, bb);
    double i1 = b[0] + b[4] + b[8], i2 = 0.5 * (i1 * i1 - (bb[0] + bb[4] + bb[8]));
    double muc = p->mu_c_pa * c.f_theta / (1.0 + p->q);
    /* sec. 1.3: W_C = mu_C/(1+q) [W8 + (q/2)(I2* - 3)] */
    double wc = muc * (w8_c(p, &c, sqrt(i1 / 3.0)) + 0.5 * p->q * (i2 - 3.0));
    double wv = 0.5 * (c.kap_a + c.kap_b + c.kap_c) * (J - 1.0) * (J - 1.0);
    return wa + wb + wc + wv;
}

/* Chain-stiffening factor of the tangent shear stiffness relative to the initial one: the secant factor
 * L^-1(y)/(lambda L^-1(y0)) times the normalised local log-slope of L^-1 (1 at rest, ~1/(1-y) near
 * locking), y = lambda / lambda_L, y0 = 1 / lambda_L. The product is L^-1'(y) / L^-1'(y0). An estimate
 * for the stable time step, not an exact tangent. d0 = L^-1'(y0). */
static double stiffening(double i1_iso, double il_l, double id0, int ex)
{
    double d;
    linv_d(sqrt(i1_iso * (1.0 / 3.0)) * il_l, &d, ex);
    double h = d * id0;
    return h > 1.0 ? h : 1.0;
}

static int block_form(const double a[9])
{
    return a[2] == 0 && a[5] == 0 && a[6] == 0 && a[7] == 0;
}

/* I1* of the elastic part F Fv^-1 of a network (the axisymmetric block form in 2x2 + hoop). */
static double net_i1(const double f[9], const double fv[9], int ex)
{
    if (block_form(f) && block_form(fv)) {
        double id2 = 1.0 / (fv[0] * fv[4] - fv[1] * fv[3]);
        double e0 = (f[0] * fv[4] - f[1] * fv[3]) * id2, e1 = (f[1] * fv[0] - f[0] * fv[1]) * id2;
        double e3 = (f[3] * fv[4] - f[4] * fv[3]) * id2, e4 = (f[4] * fv[0] - f[3] * fv[1]) * id2;
        double e8 = f[8] / fv[8];
        return jm23_of((e0 * e4 - e1 * e3) * e8, ex) * (e0 * e0 + e1 * e1 + e3 * e3 + e4 * e4 + e8 * e8);
    }
    double fvi[9], fe[9], be[9];
    inv3(fv, det3(fv), fvi);
    mul3(f, fvi, fe);
    aat3(fe, be);
    return jm23_of(det3(fe), ex) * (be[0] + be[4] + be[8]);
}

double pd_tnm_wave_speed_m_s(const pd_tnm_params *p, const pd_tnm_state *s, const double f[9], double density_kg_m3)
{
    double K = pd_tnm_bulk_modulus_pa(p), g;
    double ft, gt;
    temp_factors(p, &ft, &gt);
    if (!f || !s) {
        g = pd_tnm_shear_modulus_pa(p);
    } else {
        int ex = p->exact_functions != 0;
        double lam_l = p->lambda_lock, d0;
        if (!ex && lam_l == dcache.lam_l && isfinite(dcache.ld[0]))
            d0 = dcache.ld[0]; /* L^-1'(1 / lambda_L), kept by step_init */
        else
            linv_d(1.0 / lam_l, &d0, ex);
        double ic = jm23_of(det3(f), ex) * (f[0] * f[0] + f[1] * f[1] + f[2] * f[2] + f[3] * f[3] + f[4] * f[4] +
                                            f[5] * f[5] + f[6] * f[6] + f[7] * f[7] + f[8] * f[8]);
        /* the I1* the axisymmetric update kept, when f is the F it ended at */
        int kept = s->i1_a > 0 && s->i1_b > 0 && memcmp(f, s->f_prev, sizeof s->f_prev) == 0;
        double ia = kept ? s->i1_a : net_i1(f, s->fv_a, ex), ib = kept ? s->i1_b : net_i1(f, s->fv_b, ex);
        double il_l = 1.0 / lam_l, id0 = 1.0 / d0; /* independent of each other: the divisions overlap */
        g = ft * (p->mu_a_pa * stiffening(ia, il_l, id0, ex) + s->mu_b_pa * stiffening(ib, il_l, id0, ex) +
                  p->mu_c_pa * stiffening(ic, il_l, id0, ex));
    }
    return sqrt((K + 4.0 / 3.0 * g) / density_kg_m3);
}

/* ---- sub-stepping of large increments ---- */

/* Largest Green-strain increment of one sub-step; with it the backward Euler error at the yield knee
 * stays well below 1 % for any step (T15), while impact-like increments (~1e-3) take one step. */
#define SUB_GREEN_MAX 0.0025
#define SUB_MAX 64

static int n_sub(const double dc[9])
{
    double n2 = 0;
    for (int i = 0; i < 9; i++)
        n2 += dc[i] * dc[i];
    if (!(n2 > 4.0 * SUB_GREEN_MAX * SUB_GREEN_MAX)) return 1; /* |dE| = |dC| / 2 */
    double de = 0.5 * sqrt(n2);
    double n = ceil(de / SUB_GREEN_MAX);
    return n > SUB_MAX ? SUB_MAX : (int)n;
}

/* C = F^T F */
static void ftf3(const double f[9], double c[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++) {
            double v = f[i] * f[j] + f[3 + i] * f[3 + j] + f[6 + i] * f[6 + j];
            c[3 * i + j] = c[3 * j + i] = v;
        }
}

/* Symmetric function of a symmetric 3x3 matrix: r = sum fn(lam_i) v_i v_i. */
static void sym_fn3(const double a[9], double (*fn)(double), double r[9])
{
    double lam[3], v[9];
    eig_sym3(a, lam, v);
    for (int m = 0; m < 3; m++)
        lam[m] = fn(lam[m]);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[3 * i + j] = lam[0] * v[3 * i] * v[3 * j] + lam[1] * v[3 * i + 1] * v[3 * j + 1] +
                           lam[2] * v[3 * i + 2] * v[3 * j + 2];
}

static void sym_fn2(double a, double b, double d, double (*fn)(double), double *ra, double *rb, double *rd)
{
    double l1, l2, cs, sn;
    eig_sym2(a, b, d, &l1, &l2, &cs, &sn);
    l1 = fn(l1);
    l2 = fn(l2);
    *ra = l1 * cs * cs + l2 * sn * sn;
    *rd = l1 * sn * sn + l2 * cs * cs;
    *rb = (l1 - l2) * cs * sn;
}

static double half_exp(double x)
{
    return exp(0.5 * x);
}

/* n sub-steps from the state's f_prev to f, full 3x3. */
static pd_status substeps3(const pd_tnm_params *p, const double f[9], double dt_s, const double c0[9],
                           const double c1[9], int n, pd_tnm_state *w, double sigma_pa[9])
{
    if (n > 1) {
        double l0[9], l1[9];
        sym_fn3(c0, log, l0);
        sym_fn3(c1, log, l1);
        for (int k = 1; k < n; k++) {
            double lk[9], u[9], sig[9];
            for (int i = 0; i < 9; i++)
                lk[i] = l0[i] + (double)k / n * (l1[i] - l0[i]);
            sym_fn3(lk, half_exp, u);
            if (step3(p, u, dt_s / n, w, sig)) return PD_ENUMERIC;
        }
    }
    return step3(p, f, dt_s / n, w, sigma_pa);
}

/* The same on the axisymmetric block form (c0, c1: block C). */
static pd_status substeps_axi(const pd_tnm_params *p, const double f[9], double dt_s, const double c0[9],
                              const double c1[9], int n, pd_tnm_state *w, double sigma_pa[9])
{
    if (n > 1) {
        double a0, b0, d0, a1, b1, d1;
        sym_fn2(c0[0], c0[1], c0[4], log, &a0, &b0, &d0);
        sym_fn2(c1[0], c1[1], c1[4], log, &a1, &b1, &d1);
        double h0 = log(c0[8]), h1 = log(c1[8]);
        for (int k = 1; k < n; k++) {
            double t = (double)k / n, u[9] = {0}, sig[9];
            sym_fn2(a0 + t * (a1 - a0), b0 + t * (b1 - b0), d0 + t * (d1 - d0), half_exp, &u[0], &u[1], &u[4]);
            u[3] = u[1];
            u[8] = exp(0.5 * (h0 + t * (h1 - h0)));
            if (step_axi(p, u, dt_s / n, w, sig)) return PD_ENUMERIC;
        }
    }
    return step_axi(p, f, dt_s / n, w, sigma_pa);
}

/* Run the sub-steps; should the implicit return fail (it has not in any test), retry with 4, 16, ...
 * times as many sub-steps before giving up. */
static pd_status update_common(const pd_tnm_params *p, const double f[9], double dt_s, pd_tnm_state *s,
                               double sigma_pa[9], int axi, const double c0[9], const double c1[9])
{
    double dc[9];
    for (int i = 0; i < 9; i++)
        dc[i] = c1[i] - c0[i];
    int n = isfinite(dc[0] + dc[1] + dc[2] + dc[4] + dc[5] + dc[8]) ? n_sub(dc) : 1;
    pd_tnm_state backup = *s; /* the steps update *s in place; a failed attempt is undone from this */
    for (;;) {
        pd_status rc =
            axi ? substeps_axi(p, f, dt_s, c0, c1, n, s, sigma_pa) : substeps3(p, f, dt_s, c0, c1, n, s, sigma_pa);
        if (rc == PD_OK) {
            memmove(s->f_prev, f, sizeof s->f_prev);
            return PD_OK;
        }
        *s = backup;
        if (n >= 4 * SUB_MAX || !isfinite(dc[0] + dc[4] + dc[8])) return rc;
        n = n < 4 ? 4 : 4 * n;
    }
}

/* The update depends on F only through C (isotropy, zero plastic spin), so an intermediate sub-step
 * may use U = exp(L/2) with L = ln C interpolated linearly (constant log-strain rate on coaxial paths):
 * objective for any rotation between the steps. */
pd_status pd_tnm_update(const pd_tnm_params *p, const double f[9], double dt_s, pd_tnm_state *s, double sigma_pa[9])
{
    if (check_f(f, dt_s, det3(f))) return PD_ENUMERIC;
    double c0[9], c1[9];
    ftf3(s->f_prev, c0);
    ftf3(f, c1);
    return update_common(p, f, dt_s, s, sigma_pa, 0, c0, c1);
}

pd_status pd_tnm_update_axi(const pd_tnm_params *p, const double f[9], double dt_s, pd_tnm_state *s, double sigma_pa[9])
{
    if (check_f(f, dt_s, (f[0] * f[4] - f[1] * f[3]) * f[8])) return PD_ENUMERIC;
    const double *g = s->f_prev;
    double c0[9] = {0}, c1[9] = {0};
    c0[0] = g[0] * g[0] + g[3] * g[3];
    c0[1] = c0[3] = g[0] * g[1] + g[3] * g[4];
    c0[4] = g[1] * g[1] + g[4] * g[4];
    c0[8] = g[8] * g[8];
    c1[0] = f[0] * f[0] + f[3] * f[3];
    c1[1] = c1[3] = f[0] * f[1] + f[3] * f[4];
    c1[4] = f[1] * f[1] + f[4] * f[4];
    c1[8] = f[8] * f[8];
    /* the common case, an increment that needs no sub-steps (n_sub above), without the general driver */
    double d0 = c1[0] - c0[0], d1 = c1[1] - c0[1], d4 = c1[4] - c0[4], d8 = c1[8] - c0[8];
    if (d0 * d0 + 2.0 * d1 * d1 + d4 * d4 + d8 * d8 <= 4.0 * SUB_GREEN_MAX * SUB_GREEN_MAX) {
        pd_tnm_state backup = *s;
        if (step_axi(p, f, dt_s, s, sigma_pa) == PD_OK) {
            memcpy(s->f_prev, f, sizeof s->f_prev);
            return PD_OK;
        }
        *s = backup;
    }
    return update_common(p, f, dt_s, s, sigma_pa, 1, c0, c1);
}
