/* cmd_calibrate.c — `polydep calibrate`: fit TNM parameters to stress-strain curves (CSV) at several
 * rates (solver/calibrate.c) and write a material file with its provenance (core/materials.h). */
#include <cjson/cJSON.h>
#include <errno.h>
#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli_args.h"
#include "commands.h"
#include "materials.h"
#include "polydep/calibrate.h"
#include "polydep/eta_interval.h"
#include "polydep/version.h"

#define MAX_POINTS 4096
#define MAX_FILES 16
#define MAX_NOTES 16

static const char synopsis[] =
    "usage: polydep calibrate --start ID|FILE.json --data FILE.csv [--data FILE.csv ...]\n"
    "                         --fit NAME[,NAME...] --out FILE.json [options]\n"
    "  Fits the named TNM parameters (mu_a lambda_lock kappa tau_hat_a a m_a mu_bi mu_bf beta tau_hat_b\n"
    "  m_b mu_c q) of the start set to uniaxial stress-strain data with GSL nonlinear least squares,\n"
    "  honouring bounds (mu_bf <= mu_bi, tau_hat_a <= tau_hat_b), and writes the fitted set with its\n"
    "  provenance. Data CSV: a header line, then rows 'strain_rate_per_s,true_strain,true_stress_MPa'\n"
    "  (more columns are ignored; '#' lines are comments); true_strain may be 'peak(A-B)': the largest\n"
    "  stress between true strains A and B. Tension > 0, compression < 0 unless --compression.\n"
    "options:\n";

typedef struct {
    const char *files[MAX_FILES];
    int n_files;
    int compression, engineering;
} data_opts;

/* Parse "peak(A-B)" or "peak(A..B)". */
static int parse_peak(const char *s, double *a, double *b)
{
    if (strncmp(s, "peak(", 5)) return -1;
    char *end;
    *a = strtod(s + 5, &end);
    if (end == s + 5) return -1;
    if (*end == '-')
        end++;
    else if (end[0] == '.' && end[1] == '.')
        end += 2;
    else
        return -1;
    char *e2;
    *b = strtod(end, &e2);
    if (e2 == end || *e2 != ')') return -1;
    return 0;
}

static int read_data(const data_opts *d, pd_calib_point *pts, size_t *n)
{
    *n = 0;
    for (int f = 0; f < d->n_files; f++) {
        FILE *fp = fopen(d->files[f], "r");
        if (!fp) {
            fprintf(stderr, "polydep calibrate: cannot open %s: %s\n", d->files[f], strerror(errno));
            return -1;
        }
        char line[2048];
        int header = 0;
        long row = 0;
        while (fgets(line, sizeof line, fp)) {
            row++;
            char *p = line;
            while (*p == ' ' || *p == '\t')
                p++;
            if (*p == '#' || *p == '\n' || *p == '\r' || !*p) continue;
            if (!header) {
                header = 1;
                continue;
            }
            char *f1 = strtok(p, ","), *f2 = strtok(NULL, ","), *f3 = strtok(NULL, ",\r\n");
            double rate, e1, e2, s;
            char *end;
            if (!f1 || !f2 || !f3) goto bad;
            rate = strtod(f1, &end);
            if (end == f1) goto bad;
            if (parse_peak(f2, &e1, &e2)) {
                e1 = strtod(f2, &end);
                if (end == f2) goto bad;
                e2 = e1;
            }
            s = strtod(f3, &end);
            if (end == f3) goto bad;
            s *= 1e6;
            if (d->compression) {
                e1 = -e1;
                e2 = -e2;
                s = -s;
            }
            if (d->engineering) {
                double e = 0.5 * (e1 + e2);
                if (!(e1 > -1) || !(e2 > -1)) goto bad;
                s *= 1.0 + e;
                e1 = log1p(e1);
                e2 = log1p(e2);
            }
            /* strtod takes "nan", "inf" and 1e999: a non-finite value would go into the fit (found by fuzzing) */
            if (!isfinite(rate) || !isfinite(e1) || !isfinite(e2) || !isfinite(s)) goto bad;
            if (*n == MAX_POINTS) {
                fprintf(stderr, "polydep calibrate: more than %d data points\n", MAX_POINTS);
                fclose(fp);
                return -1;
            }
            pts[(*n)++] = (pd_calib_point){.rate_per_s = rate, .strain_lo = e1, .strain_hi = e2, .stress_pa = s};
            continue;
        bad:
            fprintf(stderr, "polydep calibrate: %s line %ld: expected 'rate,true_strain,true_stress_MPa'\n",
                    d->files[f], row);
            fclose(fp);
            return -1;
        }
        fclose(fp);
    }
    if (*n == 0) {
        fprintf(stderr, "polydep calibrate: no data points\n");
        return -1;
    }
    return 0;
}

/* The fit's covariance at the fitted set and n_members sets drawn from it, each written as a material
 * file DIR/ID_mNN.json (version V+mNN) with the covariance summary in its provenance. */
static int write_ensemble(const pd_material_set *start, const pd_material_set *fitted, const pd_calib_point *pts,
                          size_t n, const pd_calib_options *opt, int n_members, const char *dir)
{
    pd_error err;
    pd_calib_covar cv;
    if (pd_calib_covariance(&start->tnm, &fitted->tnm, pts, n, opt, &cv, &err)) {
        fprintf(stderr, "polydep calibrate: %s\n", err.msg);
        return -1;
    }
    printf("covariance: %d free parameters, %d degrees of freedom, residual sd %.4g\n", cv.np, cv.dof, sqrt(cv.s2));
    printf("%-12s %s\n", "parameter", "sd/value");
    for (int k = 0; k < PD_CAL_N_PARAMS; k++) {
        if (!opt->fit[k]) continue;
        if (cv.on_bound[k])
            printf("%-12s on its bound (held)\n", pd_calib_param_name((pd_calib_param)k));
        else
            printf("%-12s %.4g\n", pd_calib_param_name((pd_calib_param)k), cv.rel_sd[k]);
    }
    pd_tnm_params *members = malloc((size_t)n_members * sizeof *members);
    if (!members) {
        fprintf(stderr, "polydep calibrate: out of memory\n");
        return -1;
    }
    int rc = -1;
    if (pd_calib_ensemble(&start->tnm, &fitted->tnm, opt, &cv, n_members, PD_ETA_ENSEMBLE_SEED, members, &err)) {
        fprintf(stderr, "polydep calibrate: %s\n", err.msg);
        goto out;
    }
    for (int i = 0; i < n_members; i++) {
        pd_material_set mm = *fitted;
        mm.tnm = members[i];
        snprintf(mm.version, sizeof mm.version, "%.26s+m%02u", fitted->version, (unsigned)(i + 1) % 1000u);
        cJSON *prov = cJSON_CreateObject();
        cJSON_AddStringToObject(prov, "summary",
                                "ensemble member: a parameter set drawn from the covariance of the fit "
                                "of the set with the same id (docs/tnm.md sec. 6)");
        cJSON_AddNumberToObject(prov, "member", i + 1);
        cJSON_AddNumberToObject(prov, "members", n_members);
        cJSON_AddNumberToObject(prov, "seed", (double)PD_ETA_ENSEMBLE_SEED);
        cJSON_AddNumberToObject(prov, "residual_sd", sqrt(cv.s2));
        cJSON_AddStringToObject(prov, "polydep_version", PD_VERSION);
        char *pt = cJSON_PrintUnformatted(prov), *text = pt ? pd_material_format(&mm, pt, &err) : NULL;
        cJSON_Delete(prov);
        cJSON_free(pt);
        char path[1024];
        snprintf(path, sizeof path, "%s/%s_m%02d.json", dir, fitted->id, i + 1);
        FILE *fo = text ? fopen(path, "w") : NULL;
        int ok = fo && fputs(text, fo) >= 0;
        if (fo && fclose(fo) != 0) ok = 0;
        free(text);
        if (!ok) {
            fprintf(stderr, "polydep calibrate: cannot write %s\n", path);
            goto out;
        }
    }
    printf("wrote %d ensemble members to %s\n", n_members, dir);
    rc = 0;
out:
    free(members);
    return rc;
}

/* The command line, each argument shell-quoted where needed (' written as '\''). */
static char *join_args(int argc, char **argv)
{
    size_t len = strlen("polydep") + 1;
    for (int i = 0; i < argc; i++)
        len += 4 * strlen(argv[i]) + 3;
    char *s = malloc(len + 1), *w = s;
    if (!s) return NULL;
    w += sprintf(w, "polydep");
    for (int i = 0; i < argc; i++) {
        int q = strpbrk(argv[i], " \t'\"$*?;&|<>()\\`") != NULL;
        *w++ = ' ';
        if (q) *w++ = '\'';
        for (const char *c = argv[i]; *c; c++) {
            if (*c == '\'') {
                memcpy(w, "'\\''", 4);
                w += 4;
            } else {
                *w++ = *c;
            }
        }
        if (q) *w++ = '\'';
    }
    *w = 0;
    return s;
}

static cJSON *num_or_null(double v)
{
    return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull();
}

int pd_cmd_calibrate(int argc, char **argv)
{
    gsl_set_error_handler_off();
    const char *start_s = NULL, *out = NULL, *fit_s = NULL, *id = NULL, *name = NULL, *version = NULL, *summary = NULL;
    const char *notes[MAX_NOTES];
    int n_notes = 0;
    data_opts d = {0};
    pd_calib_options opt = {0};
    double kappa_total = 0, density = 0;
    int n_members = 0;
    const char *ensemble_dir = NULL;
    const char *bounds[PD_CAL_N_PARAMS];
    int n_bounds = 0;
#define ANY(opt, var, u, text)                                                                                         \
    {                                                                                                                  \
        .name = opt, .kind = PD_CLI_NUMBER, .dst = &(var), .lo = -HUGE_VAL, .hi = HUGE_VAL, .unit = u, .help = text    \
    }
#define TEXT(opt, var, u, text)                                                                                        \
    {                                                                                                                  \
        .name = opt, .kind = PD_CLI_TEXT, .dst = &(var), .unit = u, .help = text                                       \
    }
    const pd_cli_opt opts[] = {
        TEXT("--start", start_s, "ID|FILE.json", "the start set (required)"),
        {.name = "--data",
         .kind = PD_CLI_REPEAT,
         .dst = d.files,
         .max = MAX_FILES,
         .count = &d.n_files,
         .unit = "FILE.csv",
         .help = "stress-strain data (required; repeatable, up to 16)"},
        TEXT("--fit", fit_s, "NAME[,NAME...]", "the parameters to fit (required)"),
        TEXT("--out", out, "FILE.json", "the fitted set (required)"),
        {.name = "--compression",
         .kind = PD_CLI_FLAG,
         .dst = &d.compression,
         .help = "the data give compression as positive strain and stress"},
        {.name = "--engineering",
         .kind = PD_CLI_FLAG,
         .dst = &d.engineering,
         .help = "the data are engineering strain and stress; converted to true values\nassuming constant volume: "
                 "true strain ln(1+e), true stress s(1+e)"},
        {.name = "--bound",
         .kind = PD_CLI_REPEAT,
         .dst = bounds,
         .max = PD_CAL_N_PARAMS,
         .count = &n_bounds,
         .unit = "NAME=LO:HI",
         .help = "bounds in SI units (default start/20..start*20; m 1..100;\nlambda_lock 1.05..20; a, q 0..2)"},
        ANY("--kappa-total", kappa_total, "PA", "set kappa so that the total bulk modulus is PA (not fitted)"),
        ANY("--modulus", opt.modulus_target_pa, "PA", "also fit the small-strain Young's modulus to PA"),
        ANY("--modulus-weight", opt.modulus_weight, "W", "the weight of that modulus term (1)"),
        ANY("--density", density, "KG_M3", "density of the written set (default: the start set's)"),
        TEXT("--id", id, "ID", "identity of the written set (default: the start set's)"),
        TEXT("--name", name, "TEXT", "its name (default: the start set's)"),
        TEXT("--version", version, "V", "its version (default: the start set's)"),
        TEXT("--summary", summary, "TEXT", "provenance summary (what the data are)"),
        {.name = "--note",
         .kind = PD_CLI_REPEAT,
         .dst = notes,
         .max = MAX_NOTES,
         .count = &n_notes,
         .unit = "KEY=TEXT",
         .help = "an extra provenance entry (repeatable)"},
        ANY("--step", opt.max_dstrain, "DE", "simulation strain step (1e-3)"),
        {.name = "--max-iter",
         .kind = PD_CLI_INT,
         .dst = &opt.max_iter,
         .lo = 0,
         .hi = 100000,
         .unit = "N",
         .help = "iterations at most (200)"},
        {.name = "--ensemble",
         .kind = PD_CLI_INT,
         .dst = &n_members,
         .lo = 0,
         .hi = 999,
         .unit = "N",
         .help = "also write N parameter sets drawn from the fit's covariance\n(with --ensemble-dir; 19 gives a 90 % "
                 "range)"},
        TEXT("--ensemble-dir", ensemble_dir, "DIR", "where: DIR/ID_mNN.json, version V+mNN; docs/tnm.md sec. 6"),
        {0},
    };
#undef ANY
#undef TEXT
    int prc = pd_cli_parse("calibrate", opts, argc, argv);
    if (prc < 0) pd_cli_usage(stdout, synopsis, opts, NULL);
    if (prc) return prc < 0 ? 0 : prc;
    for (int i = 0; i < n_notes; i++)
        if (!strchr(notes[i], '=')) {
            fprintf(stderr, "polydep calibrate: --note needs KEY=TEXT, got '%s'\n", notes[i]);
            return 2;
        }
    if ((n_members != 0) != (ensemble_dir != NULL) || n_members < 0 || n_members > 999) {
        fprintf(stderr, "polydep calibrate: --ensemble N (1..999) and --ensemble-dir DIR go together\n");
        return 2;
    }
    if (!start_s || !out || !fit_s || d.n_files == 0) {
        fprintf(stderr, "polydep calibrate: --start, --data, --fit and --out are required\n");
        pd_cli_usage(stderr, synopsis, opts, NULL);
        return 2;
    }
    pd_error err;
    pd_material_set m;
    if (pd_material_load_any(start_s, &m, &err)) {
        fprintf(stderr, "polydep calibrate: %s\n", err.msg);
        return 1;
    }
    int rc = 1;
    pd_calib_point *pts = malloc(MAX_POINTS * sizeof *pts);
    double *model = malloc(MAX_POINTS * sizeof *model);
    char *cmdline = join_args(argc, argv), *text = NULL, *prov_txt = NULL;
    cJSON *prov = NULL;
    if (!pts || !model || !cmdline) {
        fprintf(stderr, "polydep calibrate: out of memory\n");
        goto done;
    }
    /* the fitted names */
    char fit_buf[512];
    snprintf(fit_buf, sizeof fit_buf, "%s", fit_s);
    for (char *tok = strtok(fit_buf, ","); tok; tok = strtok(NULL, ",")) {
        pd_calib_param k;
        if (pd_calib_param_from_name(tok, &k, &err)) {
            fprintf(stderr, "polydep calibrate: --fit: %s\n", err.msg);
            rc = 2;
            goto done;
        }
        opt.fit[k] = 1;
    }
    for (int b = 0; b < n_bounds; b++) {
        char nm[32];
        double lo, hi;
        const char *eq = strchr(bounds[b], '=');
        size_t l = eq ? (size_t)(eq - bounds[b]) : 0;
        pd_calib_param k;
        if (!eq || l >= sizeof nm || sscanf(eq + 1, "%lf:%lf", &lo, &hi) != 2) {
            fprintf(stderr, "polydep calibrate: --bound needs NAME=LO:HI, got '%s'\n", bounds[b]);
            rc = 2;
            goto done;
        }
        memcpy(nm, bounds[b], l);
        nm[l] = 0;
        if (pd_calib_param_from_name(nm, &k, &err)) {
            fprintf(stderr, "polydep calibrate: --bound: %s\n", err.msg);
            rc = 2;
            goto done;
        }
        opt.lo[k] = lo;
        opt.hi[k] = hi;
    }
    if (kappa_total > 0) {
        if (opt.fit[PD_CAL_KAPPA]) {
            fprintf(stderr, "polydep calibrate: --kappa-total and --fit kappa exclude each other\n");
            rc = 2;
            goto done;
        }
        double k1 = pd_tnm_bulk_modulus_pa(&m.tnm) / m.tnm.kappa_pa; /* total per unit kappa */
        m.tnm.kappa_pa = kappa_total / k1;
    }
    size_t n;
    if (read_data(&d, pts, &n)) goto done;
    pd_calib_result res;
    fprintf(stderr, "polydep calibrate: %zu points, fitting %s ...\n", n, fit_s);
    if (pd_calibrate(&m.tnm, pts, n, &opt, &res, model, &err)) {
        fprintf(stderr, "polydep calibrate: %s\n", err.msg);
        goto done;
    }
    /* report */
    printf("calibration: %d iterations%s, cost %.4g -> %.4g\n", res.iterations,
           res.converged ? "" : " (stopped before convergence)", res.cost_start, res.cost_end);
    printf("%-12s %-6s %-10s %-12s %-12s\n", "rate_per_s", "points", "R2", "worst_err_%", "worst_err_MPa");
    for (int c = 0; c < res.n_curves; c++)
        printf("%-12g %-6d %-10.4f %-12.2f %-12.2f%s\n", res.curve[c].rate_per_s, res.curve[c].n_points,
               res.curve[c].r2, 100 * res.curve[c].worst_rel, res.curve[c].worst_abs_pa / 1e6,
               res.curve[c].sign < 0 ? "  (compression)" : "");
    printf("all points: R2 %.4f, worst error %.2f %%; small-strain E %.4g GPa, K %.4g GPa\n", res.r2_all,
           100 * res.worst_rel_all, res.modulus_pa / 1e9, pd_tnm_bulk_modulus_pa(&res.fitted) / 1e9);
    printf("%-12s %-14s %-14s\n", "parameter", "start", "fitted");
    for (int k = 0; k < PD_CAL_N_PARAMS; k++)
        if (opt.fit[k])
            printf("%-12s %-14.6g %-14.6g\n", pd_calib_param_name((pd_calib_param)k),
                   pd_calib_param_get(&m.tnm, (pd_calib_param)k), pd_calib_param_get(&res.fitted, (pd_calib_param)k));
    printf("%-12s %-14s %-14s\n", "rate_per_s", "true_strain", "data_MPa model_MPa");
    for (size_t i = 0; i < n; i++) {
        char e[48];
        if (pts[i].strain_lo == pts[i].strain_hi)
            snprintf(e, sizeof e, "%g", pts[i].strain_lo);
        else
            snprintf(e, sizeof e, "peak(%g..%g)", pts[i].strain_lo, pts[i].strain_hi);
        printf("%-12g %-14s %-9.2f %-9.2f\n", pts[i].rate_per_s, e, pts[i].stress_pa / 1e6, model[i] / 1e6);
    }
    /* provenance */
    prov = cJSON_CreateObject();
    if (!prov) goto nomem;
    cJSON_AddStringToObject(prov, "summary", summary ? summary : "fitted by polydep calibrate");
    cJSON_AddStringToObject(prov, "command", cmdline);
    cJSON *files = cJSON_AddArrayToObject(prov, "data");
    for (int f = 0; f < d.n_files; f++)
        cJSON_AddItemToArray(files, cJSON_CreateString(d.files[f]));
    {
        char sb[256];
        snprintf(sb, sizeof sb, "%s version %s: every parameter not fitted%s", m.id, m.version,
                 kappa_total > 0 ? "; kappa set from --kappa-total" : "");
        cJSON_AddStringToObject(prov, "start", sb);
    }
    cJSON *fitted = cJSON_AddArrayToObject(prov, "fitted");
    for (int k = 0; k < PD_CAL_N_PARAMS; k++)
        if (opt.fit[k]) cJSON_AddItemToArray(fitted, cJSON_CreateString(pd_calib_param_name((pd_calib_param)k)));
    cJSON *fit = cJSON_AddObjectToObject(prov, "fit");
    cJSON_AddItemToObject(fit, "r2_all_points", num_or_null(res.r2_all));
    cJSON_AddNumberToObject(fit, "worst_error_percent", 100 * res.worst_rel_all);
    cJSON_AddNumberToObject(fit, "iterations", res.iterations);
    cJSON_AddBoolToObject(fit, "converged", res.converged);
    cJSON_AddNumberToObject(fit, "youngs_modulus_pa", res.modulus_pa);
    if (opt.modulus_target_pa > 0) cJSON_AddNumberToObject(fit, "youngs_modulus_target_pa", opt.modulus_target_pa);
    cJSON_AddNumberToObject(fit, "bulk_modulus_pa", pd_tnm_bulk_modulus_pa(&res.fitted));
    cJSON *curves = cJSON_AddArrayToObject(fit, "curves");
    for (int c = 0; c < res.n_curves; c++) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddNumberToObject(o, "strain_rate_per_s", res.curve[c].rate_per_s);
        cJSON_AddStringToObject(o, "mode", res.curve[c].sign < 0 ? "compression" : "tension");
        cJSON_AddNumberToObject(o, "points", res.curve[c].n_points);
        cJSON_AddItemToObject(o, "r2", num_or_null(res.curve[c].r2));
        cJSON_AddNumberToObject(o, "worst_error_percent", 100 * res.curve[c].worst_rel);
        cJSON_AddNumberToObject(o, "worst_error_mpa", res.curve[c].worst_abs_pa / 1e6);
        cJSON_AddItemToArray(curves, o);
    }
    for (int k = 0; k < n_notes; k++) {
        const char *eq = strchr(notes[k], '=');
        char key[64];
        size_t l = (size_t)(eq - notes[k]);
        if (l == 0 || l >= sizeof key) continue;
        memcpy(key, notes[k], l);
        key[l] = 0;
        cJSON_AddStringToObject(prov, key, eq + 1);
    }
    cJSON_AddStringToObject(prov, "polydep_version", PD_VERSION);
    prov_txt = cJSON_PrintUnformatted(prov);
    if (!prov_txt) goto nomem;
    pd_material_set outm = m;
    outm.tnm = res.fitted;
    if (density > 0) outm.density_kg_m3 = density;
    if (id) snprintf(outm.id, sizeof outm.id, "%s", id);
    if (name) snprintf(outm.name, sizeof outm.name, "%s", name);
    if (version) snprintf(outm.version, sizeof outm.version, "%s", version);
    text = pd_material_format(&outm, prov_txt, &err);
    if (!text) {
        fprintf(stderr, "polydep calibrate: %s\n", err.msg);
        goto done;
    }
    /* check that what we write loads back */
    pd_material_set back;
    if (pd_material_parse(text, strlen(text), &back, &err)) {
        fprintf(stderr, "polydep calibrate: the fitted set does not validate: %s\n", err.msg);
        goto done;
    }
    pd_material_free(&back);
    FILE *fo = fopen(out, "w");
    if (!fo || fputs(text, fo) < 0 || fclose(fo) != 0) {
        fprintf(stderr, "polydep calibrate: cannot write %s\n", out);
        goto done;
    }
    printf("wrote %s\n", out);
    if (n_members > 0 && write_ensemble(&m, &outm, pts, n, &opt, n_members, ensemble_dir)) goto done;
    rc = 0;
    goto done;
nomem:
    fprintf(stderr, "polydep calibrate: out of memory\n");
done:
    cJSON_Delete(prov);
    cJSON_free(prov_txt);
    free(text);
    free(cmdline);
    free(pts);
    free(model);
    pd_material_free(&m);
    return rc;
}
