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

static void usage(FILE *out)
{
    fprintf(out,
            "usage: polydep coverage [powder] [eta] [velocity | process options] [spray] [model]\n"
            "       polydep coverage --calibrate\n"
            "powder (default: --powder Cu, the paper's Table 1):\n"
            "  --powder Sn|Cu              Table 1 powder (PSD and density)\n"
            "  --psd D10,D50,D90           size distribution by mass, um\n"
            "  --d50 UM --gsd G            log-normal from median and geometric std deviation\n"
            "  --diameter UM               one size\n"
            "  --density G_CM3             particle density (default: the --powder's, Cu)\n"
            "  --nodes N                   equal-mass size slices to evaluate (10)\n"
            "eta (required):\n"
            "  --eta X                     the same eta at every size\n"
            "  --eta-table FILE            lines 'diameter_um eta', interpolated in ln d\n"
            "  --solve MESH                the impact solver (PA6 set) at each size and its velocity,\n"
            "                              mesh coarse|standard|fine; below 50 m/s: eta 0\n"
            "velocity (default: from the process options below, the paper's LPCS settings):\n"
            "  --velocity V                impact velocity at every size, m/s\n"
            "%s"
            "spray (default: the paper's experiment, feed rate and spot assumed):\n"
            "  --feed-g-min F --traverse-mm-s V --spot-mm W --passes N\n"
            "model (default: calibrated to Table 4):\n"
            "  --eta-threshold X --eta-width W --erosion-j-m2 G (0: no erosion)\n",
            pd_cli_process_usage);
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
    pd_psd psd;
    pd_psd_fit_info fit_info = {0};
    double rho = 0, eta_all = NAN, v_all = NAN;
    const char *powder = "Cu", *table_path = NULL, *solve_mesh = NULL;
    int nodes_n = 10, use_nozzle = 0;
    double d50_um = NAN, gsd = NAN;
    pd_nozzle_input noz;
    pd_nozzle_input_default(&noz);
    pd_spray spray;
    pd_spray_default(&spray);
    pd_coverage_model model;
    pd_coverage_model_default(&model);
    pd_error e;
    double x, q[3];

    if (pd_psd_paper_powder(powder, &psd, &rho, &fit_info, &e)) return 1;
    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i];
        if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            usage(stdout);
            return 0;
        }
        if (strcmp(opt, "--calibrate") == 0) return print_calibration();
        static const char *const known[] = {"--d50",
                                            "--density",
                                            "--diameter",
                                            "--erosion-j-m2",
                                            "--eta",
                                            "--eta-table",
                                            "--eta-threshold",
                                            "--eta-width",
                                            "--feed-g-min",
                                            "--gsd",
                                            "--nodes",
                                            "--passes",
                                            "--powder",
                                            "--psd",
                                            "--solve",
                                            "--spot-mm",
                                            "--traverse-mm-s",
                                            "--velocity",
                                            NULL};
        if (pd_cli_option_value("coverage", opt, i + 1 < argc ? argv[i + 1] : NULL, known, pd_cli_process_options))
            return 2;
        const char *val = argv[++i];
        int r = pd_cli_process_option("coverage", opt, val, &noz);
        if (r < 0) return 2;
        if (r > 0) {
            use_nozzle = 1;
            continue;
        }
        int bad = 0;
        if (strcmp(opt, "--powder") == 0) {
            powder = val;
            if (pd_psd_paper_powder(val, &psd, &rho, &fit_info, &e)) {
                fprintf(stderr, "polydep coverage: %s\n", e.msg);
                return 2;
            }
        } else if (strcmp(opt, "--psd") == 0) {
            if (pd_cli_number_list("coverage", opt, val, 0.01, 2000, q, 3) != 3) return 2;
            if (pd_psd_from_d10_d50_d90(q[0] * 1e-6, q[1] * 1e-6, q[2] * 1e-6, &psd, &fit_info, &e)) {
                fprintf(stderr, "polydep coverage: %s\n", e.msg);
                return 2;
            }
            powder = "custom";
        } else if (strcmp(opt, "--d50") == 0) {
            bad = pd_cli_number("coverage", opt, val, 0.01, 2000, &d50_um);
        } else if (strcmp(opt, "--gsd") == 0) {
            bad = pd_cli_number("coverage", opt, val, 1, 19, &gsd);
        } else if (strcmp(opt, "--diameter") == 0) {
            bad = pd_cli_number("coverage", opt, val, 0.01, 2000, &d50_um);
            gsd = 1;
        } else if (strcmp(opt, "--density") == 0) {
            bad = pd_cli_number("coverage", opt, val, 0.1, 30, &x);
            rho = x * 1e3;
        } else if (strcmp(opt, "--nodes") == 0) {
            bad = pd_cli_number("coverage", opt, val, 1, PD_PSD_MAX_NODES, &x);
            nodes_n = (int)x;
        } else if (strcmp(opt, "--eta") == 0) {
            bad = pd_cli_number("coverage", opt, val, 0, 1, &eta_all);
        } else if (strcmp(opt, "--eta-table") == 0) {
            table_path = val;
        } else if (strcmp(opt, "--solve") == 0) {
            solve_mesh = val;
        } else if (strcmp(opt, "--velocity") == 0) {
            bad = pd_cli_number("coverage", opt, val, 1, 5000, &v_all);
        } else if (strcmp(opt, "--feed-g-min") == 0) {
            bad = pd_cli_number("coverage", opt, val, 0, 10000, &x);
            spray.feed_rate_kg_s = x * 1e-3 / 60;
        } else if (strcmp(opt, "--traverse-mm-s") == 0) {
            bad = pd_cli_number("coverage", opt, val, 1e-3, 1e5, &x);
            spray.traverse_m_s = x * 1e-3;
        } else if (strcmp(opt, "--spot-mm") == 0) {
            bad = pd_cli_number("coverage", opt, val, 0.01, 999, &x);
            spray.spot_width_m = x * 1e-3;
        } else if (strcmp(opt, "--passes") == 0) {
            bad = pd_cli_number("coverage", opt, val, 1, 10000, &x);
            spray.passes = (int)x;
        } else if (strcmp(opt, "--eta-threshold") == 0) {
            bad = pd_cli_number("coverage", opt, val, 0.01, 0.99, &model.eta_threshold);
        } else if (strcmp(opt, "--eta-width") == 0) {
            bad = pd_cli_number("coverage", opt, val, 1e-4, 0.99, &model.eta_width);
        } else if (strcmp(opt, "--erosion-j-m2") == 0) {
            bad = pd_cli_number("coverage", opt, val, 0, 1e9, &model.erosion_energy_j_m2);
        } else {
            fprintf(stderr, "polydep coverage: unknown option '%s'\n", opt);
            usage(stderr);
            return 2;
        }
        if (bad) return 2;
    }
    if (!isnan(d50_um)) {
        if (isnan(gsd)) {
            fprintf(stderr, "polydep coverage: --d50 needs --gsd (or use --diameter)\n");
            return 2;
        }
        if (pd_psd_from_median_gsd(d50_um * 1e-6, gsd, &psd, &e)) {
            fprintf(stderr, "polydep coverage: %s\n", e.msg);
            return 2;
        }
        powder = "custom";
        if (gsd == 1) nodes_n = 1;
    }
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
