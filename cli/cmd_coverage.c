/* cmd_coverage.c — `polydep coverage`: a powder (Table 1 name, PSD or one size), eta (one value or a
 * diameter/eta table), impact velocity (given, or from the spray settings through the nozzle model)
 * and the spray dose -> deposition probability per size, deposited fractions and area coverage, as
 * JSON. `--calibrate` prints the Table 4 fit instead. solver/psd.c, solver/coverage.c. */
#include <math.h>
#include <stdio.h>
#include <gsl/gsl_errno.h>
#include <string.h>
#include "cli_args.h"
#include "cli_solve.h"
#include "commands.h"
#include "polydep/coverage.h"
#include "polydep/nozzle.h"
#include "polydep/psd.h"

#define ETA_TABLE_MAX 256

static const char synopsis[] = "usage: polydep coverage [powder] [eta] [velocity | process options] [spray] [model]\n"
                               "       polydep coverage --calibrate\n";

/* The powder options act in the order given: the last of --powder, --psd or --diameter sets the size
 * distribution (--d50 with --gsd over them), and a --powder after --density sets the density again. */
static int opt_diameter(const char *cmd, const char *opt, const char *val, void *dst)
{
    pd_cli_powder *pa = dst;
    pa->gsd = 1;
    return pd_cli_number(cmd, opt, val, 0.01, 2000, &pa->d50_um);
}

static int opt_density(const char *cmd, const char *opt, const char *val, void *dst)
{
    pd_cli_powder *pa = dst;
    double x;
    if (pd_cli_number(cmd, opt, val, 0.1, 30, &x)) return -1;
    pa->rho_kg_m3 = x * 1e3;
    return 0;
}

typedef struct {
    double d_um[ETA_TABLE_MAX], eta[ETA_TABLE_MAX];
    int n;
} eta_table;

static int read_eta_table(const char *path, eta_table *t)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr, "polydep coverage: cannot open eta table '%s'\n", path);
        return -1;
    }
    char line[256];
    int ln = 0;
    t->n = 0;
    while (fgets(line, sizeof line, f)) {
        ln++;
        char *s = line + strspn(line, " \t");
        if (*s == '#' || *s == '\n' || *s == '\0') continue;
        double d, e;
        if (sscanf(s, "%lf %lf", &d, &e) != 2 || !(d > 0) || !(e >= 0 && e <= 1) || t->n >= ETA_TABLE_MAX ||
            (t->n > 0 && d <= t->d_um[t->n - 1])) {
            fprintf(stderr,
                    "polydep coverage: %s:%d: need 'diameter_um eta' with increasing "
                    "diameters, 0 <= eta <= 1, at most %d rows\n",
                    path, ln, ETA_TABLE_MAX);
            fclose(f);
            return -1;
        }
        t->d_um[t->n] = d;
        t->eta[t->n] = e;
        t->n++;
    }
    fclose(f);
    if (t->n == 0) {
        fprintf(stderr, "polydep coverage: eta table '%s' is empty\n", path);
        return -1;
    }
    return 0;
}

/* Linear in ln d, held constant beyond the ends (*clamped set). */
static double eta_at(const eta_table *t, double d_um, int *clamped)
{
    if (d_um <= t->d_um[0]) {
        if (d_um < t->d_um[0] * 0.999) *clamped = 1;
        return t->eta[0];
    }
    if (d_um >= t->d_um[t->n - 1]) {
        if (d_um > t->d_um[t->n - 1] * 1.001) *clamped = 1;
        return t->eta[t->n - 1];
    }
    int i = 1;
    while (t->d_um[i] < d_um)
        i++;
    double w = log(d_um / t->d_um[i - 1]) / log(t->d_um[i] / t->d_um[i - 1]);
    return t->eta[i - 1] + w * (t->eta[i] - t->eta[i - 1]);
}

static int print_calibration(void)
{
    pd_coverage_case cases[8];
    size_t n = pd_coverage_paper_cases(cases, 8);
    pd_spray s;
    double mass;
    pd_error e;
    pd_spray_default(&s);
    if (pd_spray_mass_per_area(&s, &mass, &e)) {
        fprintf(stderr, "polydep coverage: %s\n", e.msg);
        return 1;
    }
    pd_coverage_model start = {PD_COVERAGE_ETA_THRESHOLD, 0.05, 300};
    pd_coverage_fit fit;
    if (pd_coverage_calibrate(cases, n, mass, &start, &fit, &e)) {
        fprintf(stderr, "polydep coverage: %s\n", e.msg);
        return 1;
    }
    cJSON *out = cJSON_CreateObject();
    cJSON_AddStringToObject(out, "data", "seed paper Table 4 with the paper's eta statements");
    cJSON_AddNumberToObject(out, "mass_per_area_kg_m2", mass);
    cJSON_AddNumberToObject(out, "eta_threshold", fit.model.eta_threshold);
    cJSON_AddNumberToObject(out, "eta_width", fit.model.eta_width);
    cJSON_AddNumberToObject(out, "erosion_energy_j_m2", fit.model.erosion_energy_j_m2);
    cJSON_AddNumberToObject(out, "rms_residual_pct", 100 * fit.rms_residual);
    cJSON_AddNumberToObject(out, "iterations", fit.iterations);
    cJSON *rows = cJSON_AddArrayToObject(out, "cases");
    for (size_t i = 0; i < n; i++) {
        cJSON *r = cJSON_CreateObject();
        cJSON_AddStringToObject(r, "case", cases[i].label);
        cJSON_AddNumberToObject(r, "eta", cases[i].eta);
        cJSON_AddNumberToObject(r, "measured_pct", 100 * cases[i].coverage);
        cJSON_AddBoolToObject(r, "measured_is_upper_bound", cases[i].is_upper_bound);
        cJSON_AddNumberToObject(r, "model_pct", 100 * fit.coverage[i]);
        cJSON_AddNumberToObject(r, "residual_pct", 100 * fit.residual[i]);
        cJSON_AddItemToArray(rows, r);
    }
    return pd_cli_print_json(out);
}

int pd_cmd_coverage(int argc, char **argv)
{
    gsl_set_error_handler_off(); /* the solver checks GSL return codes; this is the CLI's main */
    double eta_all = NAN, v_all = NAN;
    const char *table_path = NULL, *solve_mesh = NULL;
    int nodes_n = 10, use_nozzle = 0;
    pd_nozzle_input noz;
    pd_nozzle_input_default(&noz);
    pd_spray spray;
    pd_spray_default(&spray);
    pd_coverage_model model;
    pd_coverage_model_default(&model);
    pd_error e;

    pd_cli_powder pa;
    pd_cli_powder_init(&pa);
    pa.powder = "Cu";
    if (pd_psd_paper_powder(pa.powder, &pa.psd, &pa.rho_kg_m3, &pa.fit_info, &e)) return 1;
    double nodes_x = nodes_n, feed_g_min = NAN, traverse_mm_s = NAN, spot_mm = NAN, passes = NAN;
    int calibrate = 0;
#define NUM(opt, var, l, h, u, text)                                                                                   \
    {                                                                                                                  \
        .name = opt, .kind = PD_CLI_NUMBER, .dst = &(var), .lo = l, .hi = h, .unit = u, .help = text                   \
    }
    const pd_cli_opt opts[] = {
        {.kind = PD_CLI_HEADING, .help = "powder (default: --powder Cu, the paper's Table 1):"},
        PD_CLI_POWDER_ROWS(&pa),
        {.name = "--diameter",
         .kind = PD_CLI_CALL,
         .dst = &pa,
         .parse = opt_diameter,
         .unit = "UM",
         .help = "one size"},
        {.name = "--density",
         .kind = PD_CLI_CALL,
         .dst = &pa,
         .parse = opt_density,
         .unit = "G_CM3",
         .help = "particle density (default: the --powder's, Cu)"},
        NUM("--nodes", nodes_x, 1, PD_PSD_MAX_NODES, "N", "equal-mass size slices to evaluate (10)"),
        {.kind = PD_CLI_HEADING, .help = "eta (required):"},
        NUM("--eta", eta_all, 0, 1, "X", "the same eta at every size"),
        {.name = "--eta-table",
         .kind = PD_CLI_TEXT,
         .dst = &table_path,
         .unit = "FILE",
         .help = "lines 'diameter_um eta', interpolated in ln d"},
        {.name = "--solve",
         .kind = PD_CLI_TEXT,
         .dst = &solve_mesh,
         .unit = "MESH",
         .help = "the impact solver (PA6 set) at each size and its velocity,\nmesh coarse|standard|fine; below 50 m/s: "
                 "eta 0"},
        {.kind = PD_CLI_HEADING,
         .help = "velocity (default: from the process options below, the paper's LPCS settings):"},
        NUM("--velocity", v_all, 1, 5000, "V", "impact velocity at every size, m/s"),
        PD_CLI_PROCESS_ROWS(&noz, &use_nozzle),
        {.kind = PD_CLI_HEADING, .help = "spray (default: the paper's experiment, feed rate and spot assumed):"},
        NUM("--feed-g-min", feed_g_min, 0, 10000, "F", "powder feed rate, g/min"),
        NUM("--traverse-mm-s", traverse_mm_s, 1e-3, 1e5, "V", "traverse speed, mm/s"),
        NUM("--spot-mm", spot_mm, 0.01, 999, "W", "width of the sprayed track, mm"),
        NUM("--passes", passes, 1, 10000, "N", "passes"),
        {.kind = PD_CLI_HEADING, .help = "model (default: calibrated to Table 4):"},
        NUM("--eta-threshold", model.eta_threshold, 0.01, 0.99, "X", "eta at which half the particles deposit"),
        NUM("--eta-width", model.eta_width, 1e-4, 0.99, "W", "scatter of eta between impacts (standard deviation)"),
        NUM("--erosion-j-m2", model.erosion_energy_j_m2, 0, 1e9, "G",
            "rebound energy per area of deposit knocked off, J/m2 (0: no erosion)"),
        {.name = "--calibrate", .kind = PD_CLI_FLAG, .dst = &calibrate, .help = "print the fit to Table 4 instead"},
        {0},
    };
#undef NUM
    int prc = pd_cli_parse("coverage", opts, argc, argv);
    if (prc < 0) pd_cli_usage(stdout, synopsis, opts, NULL);
    if (prc) return prc < 0 ? 0 : prc;
    if (calibrate) return print_calibration();
    nodes_n = (int)nodes_x;
    if (!isnan(feed_g_min)) spray.feed_rate_kg_s = feed_g_min * 1e-3 / 60;
    if (!isnan(traverse_mm_s)) spray.traverse_m_s = traverse_mm_s * 1e-3;
    if (!isnan(spot_mm)) spray.spot_width_m = spot_mm * 1e-3;
    if (!isnan(passes)) spray.passes = (int)passes;
    if ((prc = pd_cli_powder_finish("coverage", &pa))) return prc;
    if (!isnan(pa.d50_um) && pa.gsd == 1) nodes_n = 1; /* one size */
    pd_psd psd = pa.psd;
    pd_psd_fit_info fit_info = pa.fit_info;
    double rho = pa.rho_kg_m3;
    const char *powder = pa.powder;
    eta_table table = {0};
    if (table_path) {
        if (read_eta_table(table_path, &table)) return 2;
    } else if (isnan(eta_all) && !solve_mesh) {
        fprintf(stderr, "polydep coverage: give --eta X, --eta-table FILE or --solve MESH\n");
        return 2;
    }
    if (isnan(v_all)) use_nozzle = 1;

    pd_psd_node nodes[PD_PSD_MAX_NODES];
    double eta[PD_PSD_MAX_NODES], p[PD_PSD_MAX_NODES], v[PD_PSD_MAX_NODES];
    unsigned noz_warn = 0;
    int clamped = 0;
    pd_nozzle_result nr = {0};
    if (pd_psd_nodes(&psd, (size_t)nodes_n, nodes, &e)) {
        fprintf(stderr, "polydep coverage: %s\n", e.msg);
        return 2;
    }
    for (int i = 0; i < nodes_n; i++) {
        eta[i] = table_path ? eta_at(&table, nodes[i].diameter_m * 1e6, &clamped) : eta_all;
        v[i] = v_all;
        if (use_nozzle) {
            noz.particle_density_kg_m3 = rho;
            noz.particle_diameter_m = nodes[i].diameter_m;
            if (pd_nozzle_solve(&noz, &nr, &e)) {
                fprintf(stderr, "polydep coverage: %s\n", e.msg);
                return 1;
            }
            v[i] = nr.impact_velocity_m_s;
            noz_warn |= nr.warnings;
        }
        /* eta at this size and velocity from the impact solver, as the API does per node */
        if (solve_mesh && v[i] < 50)
            eta[i] = 0;
        else if (solve_mesh && pd_cli_solve_eta("pa6", solve_mesh, rho, nodes[i].diameter_m, v[i], &eta[i], &e)) {
            fprintf(stderr, "polydep coverage: %s\n", e.msg);
            return 1;
        }
        p[i] = pd_coverage_probability(&model, eta[i]);
    }
    double mass;
    pd_psd_deposit dep;
    pd_coverage_result cov;
    if (pd_spray_mass_per_area(&spray, &mass, &e) || pd_psd_integrate(nodes, (size_t)nodes_n, p, &dep, &e)) {
        fprintf(stderr, "polydep coverage: %s\n", e.msg);
        return 2;
    }
    pd_coverage_input in = {rho, pd_psd_sauter_m(&psd), nodes, (size_t)nodes_n, p, v, mass};
    if (pd_coverage_predict(&model, &in, &cov, &e)) {
        fprintf(stderr, "polydep coverage: %s\n", e.msg);
        return 2;
    }

    cJSON *out = cJSON_CreateObject();
    cJSON *pw = cJSON_AddObjectToObject(out, "powder");
    cJSON_AddStringToObject(pw, "name", powder);
    cJSON_AddNumberToObject(pw, "density_g_cm3", rho * 1e-3);
    cJSON_AddNumberToObject(pw, "d10_um", pd_psd_quantile_m(&psd, 0.1) * 1e6);
    cJSON_AddNumberToObject(pw, "d50_um", pd_psd_quantile_m(&psd, 0.5) * 1e6);
    cJSON_AddNumberToObject(pw, "d90_um", pd_psd_quantile_m(&psd, 0.9) * 1e6);
    cJSON_AddNumberToObject(pw, "sigma_g", exp(psd.sigma_ln));
    cJSON_AddNumberToObject(pw, "sauter_um", pd_psd_sauter_m(&psd) * 1e6);
    cJSON_AddNumberToObject(pw, "number_median_um", pd_psd_number_median_m(&psd) * 1e6);
    cJSON_AddNumberToObject(pw, "fit_max_misfit", fit_info.max_rel_misfit);
    cJSON *sz = cJSON_AddArrayToObject(out, "sizes");
    for (int i = 0; i < nodes_n; i++) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddNumberToObject(o, "diameter_um", nodes[i].diameter_m * 1e6);
        cJSON_AddNumberToObject(o, "mass_fraction", nodes[i].mass_fraction);
        cJSON_AddNumberToObject(o, "area_fraction", nodes[i].area_fraction);
        cJSON_AddNumberToObject(o, "number_fraction", nodes[i].number_fraction);
        cJSON_AddNumberToObject(o, "velocity_m_s", v[i]);
        cJSON_AddNumberToObject(o, "eta", eta[i]);
        cJSON_AddNumberToObject(o, "p_deposit", p[i]);
        cJSON_AddItemToArray(sz, o);
    }
    cJSON *dp = cJSON_AddObjectToObject(out, "deposit");
    cJSON_AddNumberToObject(dp, "mass_fraction", dep.mass_fraction);
    cJSON_AddNumberToObject(dp, "number_fraction", dep.number_fraction);
    cJSON_AddNumberToObject(dp, "area_fraction", dep.area_fraction);
    if (dep.deposit_d_max_m > 0) {
        cJSON_AddNumberToObject(dp, "depositing_d_min_um", dep.deposit_d_min_m * 1e6);
        cJSON_AddNumberToObject(dp, "depositing_d_max_um", dep.deposit_d_max_m * 1e6);
    } else {
        cJSON_AddNullToObject(dp, "depositing_d_min_um");
        cJSON_AddNullToObject(dp, "depositing_d_max_um");
    }
    cJSON *sp = cJSON_AddObjectToObject(out, "spray");
    cJSON_AddNumberToObject(sp, "feed_g_min", spray.feed_rate_kg_s * 60e3);
    cJSON_AddNumberToObject(sp, "traverse_mm_s", spray.traverse_m_s * 1e3);
    cJSON_AddNumberToObject(sp, "spot_mm", spray.spot_width_m * 1e3);
    cJSON_AddNumberToObject(sp, "passes", spray.passes);
    cJSON_AddNumberToObject(sp, "mass_per_area_kg_m2", mass);
    cJSON *cv = cJSON_AddObjectToObject(out, "coverage");
    cJSON_AddNumberToObject(cv, "coverage_pct", 100 * cov.coverage);
    cJSON_AddNumberToObject(cv, "saturation_pct", 100 * cov.saturation_coverage);
    cJSON_AddNumberToObject(cv, "projected_area_ratio", cov.projected_area_ratio);
    cJSON_AddNumberToObject(cv, "saturation_mass_kg_m2", cov.saturation_mass_kg_m2);
    cJSON *md = cJSON_AddObjectToObject(out, "model");
    cJSON_AddNumberToObject(md, "eta_threshold", model.eta_threshold);
    cJSON_AddNumberToObject(md, "eta_width", model.eta_width);
    cJSON_AddNumberToObject(md, "erosion_energy_j_m2", model.erosion_energy_j_m2);
    if (use_nozzle) pd_cli_nozzle_json(out, &noz, &nr);
    cJSON *w = cJSON_AddArrayToObject(out, "warnings");
    if (fit_info.warnings & PD_PSD_WARN_NOT_LOGNORMAL)
        cJSON_AddItemToArray(w, cJSON_CreateString("D10/D50/D90 misfit a log-normal by more than "
                                                   "10 %; the fitted distribution is used"));
    if (fit_info.warnings & PD_PSD_WARN_WIDE)
        cJSON_AddItemToArray(w, cJSON_CreateString("very wide size distribution (sigma_g > 3)"));
    if (clamped)
        cJSON_AddItemToArray(w, cJSON_CreateString("eta table does not cover every size; eta held "
                                                   "at the nearest end of the table"));
    pd_cli_warnings_json(w, cov.warnings, PD_COV_WARN_COUNT, pd_coverage_warning_str);
    pd_cli_warnings_json(w, noz_warn, PD_NOZ_WARN_COUNT, pd_nozzle_warning_str);
    return pd_cli_print_json(out);
}
