/* cmd_stress_strain.c — `polydep stress-strain`: one TNM material point under uniaxial stress (or a
 * strain path from a file), written as CSV (tnm_driver.h). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli_args.h"
#include "commands.h"
#include "materials.h"
#include "polydep/tnm_driver.h"

static const char synopsis[] =
    "usage: polydep stress-strain --material ID|FILE.json (--rate R --strain E | --path FILE) [options]\n";
static const char footer[] =
    "  One TNM material point at room temperature, isothermal. Uniaxial stress along z (zero lateral\n"
    "  stress): a ramp at constant true strain rate R (1/s) to true strain E, then the --hold, the --unload\n"
    "  and the --recover, each if given. --path FILE: a CSV strain path instead, header 'time_s,strain_zz'\n"
    "  (uniaxial stress, lateral strain solved) or 'time_s,strain_rr,strain_zz,strain_tt' (all principal\n"
    "  true strains given). Output CSV (stdout or --out): time_s, true_strain, true_stress_mpa,\n"
    "  lateral_strain, lateral_stress_mpa, mu_b_mpa, dissipated_mj_m3, fv_a_zz, fv_b_zz.\n";

static int sample_csv(void *ctx, const pd_tnm_sample *s)
{
    FILE *o = ctx;
    fprintf(o, "%.9g,%.9g,%.9g,%.9g,%.6g,%.9g,%.9g,%.9g,%.9g\n", s->time_s, s->strain_zz, s->sigma_zz_pa / 1e6,
            s->strain_rr, s->sigma_rr_pa / 1e6, s->mu_b_pa / 1e6, s->dissipated_j_m3 / 1e6, s->fv_a_zz, s->fv_b_zz);
    return ferror(o) ? 1 : 0;
}

/* Read a strain-path CSV; returns the number of points or -1. *uniaxial set from the header. */
static long read_path(const char *path, double **t, double **eps, int *uniaxial)
{
    FILE *fp = fopen(path, "r");
    if (!fp) {
        fprintf(stderr, "polydep stress-strain: cannot open %s: %s\n", path, strerror(errno));
        return -1;
    }
    char line[1024];
    long n = 0, cap = 0;
    int ncol = 0;
    *t = *eps = NULL;
    while (fgets(line, sizeof line, fp)) {
        char *p = line;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == '#' || *p == '\n' || *p == '\r' || *p == 0) continue;
        if (!ncol) {
            if (!strncmp(p, "time_s,strain_zz", 16) && (p[16] == '\n' || p[16] == '\r' || p[16] == 0))
                ncol = 2;
            else if (!strncmp(p, "time_s,strain_rr,strain_zz,strain_tt", 36))
                ncol = 4;
            else {
                fprintf(stderr,
                        "polydep stress-strain: %s: the header must be 'time_s,strain_zz' or "
                        "'time_s,strain_rr,strain_zz,strain_tt'\n",
                        path);
                goto fail;
            }
            continue;
        }
        if (n == cap) {
            cap = cap ? 2 * cap : 256;
            double *nt = realloc(*t, cap * sizeof **t), *ne = nt ? realloc(*eps, 3 * cap * sizeof **eps) : NULL;
            if (nt) *t = nt;
            if (!ne) {
                fprintf(stderr, "polydep stress-strain: out of memory\n");
                goto fail;
            }
            *eps = ne;
        }
        double v[4];
        char *q = p, *end;
        for (int k = 0; k < ncol; k++) {
            v[k] = strtod(q, &end);
            if (end == q || (k < ncol - 1 && *end != ',')) {
                fprintf(stderr, "polydep stress-strain: %s: row %ld needs %d numbers\n", path, n + 1, ncol);
                goto fail;
            }
            q = end + 1;
        }
        (*t)[n] = v[0];
        if (ncol == 2) {
            (*eps)[3 * n] = (*eps)[3 * n + 2] = 0;
            (*eps)[3 * n + 1] = v[1];
        } else {
            (*eps)[3 * n] = v[1];
            (*eps)[3 * n + 1] = v[2];
            (*eps)[3 * n + 2] = v[3];
        }
        n++;
    }
    fclose(fp);
    if (!ncol || n == 0) {
        fprintf(stderr, "polydep stress-strain: %s has no points\n", path);
        free(*t);
        free(*eps);
        return -1;
    }
    *uniaxial = ncol == 2;
    return n;
fail:
    fclose(fp);
    free(*t);
    free(*eps);
    *t = *eps = NULL;
    return -1;
}

int pd_cmd_stress_strain(int argc, char **argv)
{
    const char *material = NULL, *out_path = NULL, *path = NULL;
    pd_tnm_program prog = {0};
    int have_rate = 0, have_strain = 0;
    const pd_cli_opt opts[] = {
        {.name = "--material",
         .kind = PD_CLI_TEXT,
         .dst = &material,
         .unit = "ID|FILE.json",
         .help = "material set or material file"},
        {.name = "--rate",
         .kind = PD_CLI_NUMBER,
         .dst = &prog.rate_per_s,
         .lo = -HUGE_VAL,
         .hi = HUGE_VAL,
         .count = &have_rate,
         .unit = "R",
         .help = "true strain rate of the ramp, 1/s"},
        {.name = "--strain",
         .kind = PD_CLI_NUMBER,
         .dst = &prog.strain_to,
         .lo = -HUGE_VAL,
         .hi = HUGE_VAL,
         .count = &have_strain,
         .unit = "E",
         .help = "true strain at the end of the ramp (compression < 0)"},
        {.name = "--path", .kind = PD_CLI_TEXT, .dst = &path, .unit = "FILE", .help = "a CSV strain path instead"},
        {.name = "--hold",
         .kind = PD_CLI_NUMBER,
         .dst = &prog.hold_s,
         .lo = -HUGE_VAL,
         .hi = HUGE_VAL,
         .unit = "S",
         .help = "then hold the strain S seconds (relaxation)"},
        {.name = "--unload",
         .kind = PD_CLI_FLAG,
         .dst = &prog.unload,
         .help = "then unload at the same rate to zero stress"},
        {.name = "--recover",
         .kind = PD_CLI_NUMBER,
         .dst = &prog.recover_s,
         .lo = -HUGE_VAL,
         .hi = HUGE_VAL,
         .unit = "S",
         .help = "then hold at zero stress S seconds (needs --unload)"},
        {.name = "--step",
         .kind = PD_CLI_NUMBER,
         .dst = &prog.max_dstrain,
         .lo = -HUGE_VAL,
         .hi = HUGE_VAL,
         .unit = "DE",
         .help = "largest strain step (2e-4)"},
        {.name = "--out",
         .kind = PD_CLI_TEXT,
         .dst = &out_path,
         .unit = "FILE",
         .help = "write the CSV there (stdout)"},
        {0},
    };
    int prc = pd_cli_parse("stress-strain", opts, argc, argv);
    if (prc < 0) pd_cli_usage(stdout, synopsis, opts, footer);
    if (prc) return prc < 0 ? 0 : prc;
    if (!material || (!path && (!have_rate || !have_strain))) {
        fprintf(stderr, "polydep stress-strain: --material and either --rate with --strain or --path are required\n");
        pd_cli_usage(stderr, synopsis, opts, footer);
        return 2;
    }
    if (prog.recover_s > 0 && !prog.unload) {
        fprintf(stderr, "polydep stress-strain: --recover needs --unload\n");
        return 2;
    }
    pd_material_set m;
    pd_error err;
    if (pd_material_load_any(material, &m, &err)) {
        fprintf(stderr, "polydep stress-strain: %s\n", err.msg);
        return 1;
    }
    /* The curve is written to memory first and to stdout (or --out) only once the run succeeded, so a run
     * that fails leaves nothing half-written behind. */
    char *buf = NULL;
    size_t buf_len = 0;
    FILE *o = open_memstream(&buf, &buf_len);
    if (!o) {
        fprintf(stderr, "polydep stress-strain: out of memory\n");
        pd_material_free(&m);
        return 1;
    }
    fprintf(o, "# polydep stress-strain, material %s version %s; true strain and true stress, compression < 0\n", m.id,
            m.version);
    fprintf(o, "time_s,true_strain,true_stress_mpa,lateral_strain,lateral_stress_mpa,mu_b_mpa,dissipated_mj_m3,"
               "fv_a_zz,fv_b_zz\n");
    pd_status rc;
    if (path) {
        double *t = NULL, *eps = NULL;
        int uni = 0;
        long n = read_path(path, &t, &eps, &uni);
        if (n < 0) {
            rc = PD_EINVAL;
            snprintf(err.msg, sizeof err.msg, "no strain path");
        } else {
            rc = pd_tnm_run_path(&m.tnm, t, eps, (size_t)n, uni, prog.max_dstrain, sample_csv, o, &err);
        }
        free(t);
        free(eps);
    } else {
        rc = pd_tnm_run_uniaxial(&m.tnm, &prog, sample_csv, o, &err);
    }
    int bad_close = fclose(o) != 0;
    pd_material_free(&m);
    if (rc || bad_close) {
        free(buf);
        fprintf(stderr, "polydep stress-strain: %s\n", rc == PD_ECANCELED || !rc ? "out of memory" : err.msg);
        return 1;
    }
    FILE *dst = out_path ? fopen(out_path, "w") : stdout;
    if (!dst) {
        fprintf(stderr, "polydep stress-strain: cannot write %s: %s\n", out_path, strerror(errno));
        free(buf);
        return 1;
    }
    bad_close = fwrite(buf, 1, buf_len, dst) != buf_len;
    bad_close |= out_path ? fclose(dst) != 0 : fflush(dst) != 0;
    free(buf);
    if (bad_close) {
        fprintf(stderr, "polydep stress-strain: write error\n");
        return 1;
    }
    return 0;
}
