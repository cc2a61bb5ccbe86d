/* cmd_stress_strain.c — `polydep stress-strain`: one TNM material point under uniaxial stress (or a
 * strain path from a file), written as CSV (tnm_driver.h). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "commands.h"
#include "materials.h"
#include "polydep/tnm_driver.h"

static void usage(FILE *o)
{
    fprintf(o, "usage: polydep stress-strain --material ID|FILE.json (--rate R --strain E | --path FILE)\n"
               "                             [--unload] [--hold S] [--recover S] [--step DE] [--out FILE]\n"
               "  One TNM material point at room temperature, isothermal. Uniaxial stress along z (zero lateral\n"
               "  stress): ramp at constant true strain rate R (1/s) to true strain E (compression < 0), then\n"
               "  --hold S: hold the strain S seconds (relaxation), --unload: unload at the same rate to zero\n"
               "  stress, --recover S: then hold at zero stress S seconds. --step: largest strain step (2e-4).\n"
               "  --path FILE: a CSV strain path instead, header 'time_s,strain_zz' (uniaxial stress, lateral\n"
               "  strain solved) or 'time_s,strain_rr,strain_zz,strain_tt' (all principal true strains given).\n"
               "  Output CSV (stdout or --out): time_s, true_strain, true_stress_mpa, lateral_strain,\n"
               "  lateral_stress_mpa, mu_b_mpa, dissipated_mj_m3, fv_a_zz, fv_b_zz.\n");
}

static int sample_csv(void *ctx, const pd_tnm_sample *s)
{
    FILE *o = ctx;
    fprintf(o, "%.9g,%.9g,%.9g,%.9g,%.6g,%.9g,%.9g,%.9g,%.9g\n", s->time_s, s->strain_zz, s->sigma_zz_pa / 1e6,
            s->strain_rr, s->sigma_rr_pa / 1e6, s->mu_b_pa / 1e6, s->dissipated_j_m3 / 1e6, s->fv_a_zz, s->fv_b_zz);
    return ferror(o) ? 1 : 0;
}

static int parse_num(const char *opt, const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(v)) {
        fprintf(stderr, "polydep stress-strain: %s needs a number, got '%s'\n", opt, s);
        return -1;
    }
    *out = v;
    return 0;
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
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_val = i + 1 < argc;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--unload")) {
            prog.unload = 1;
        } else if (!has_val && a[0] == '-') {
            fprintf(stderr, "polydep stress-strain: %s needs a value\n", a);
            return 2;
        } else if (!strcmp(a, "--material")) {
            material = argv[++i];
        } else if (!strcmp(a, "--out")) {
            out_path = argv[++i];
        } else if (!strcmp(a, "--path")) {
            path = argv[++i];
        } else if (!strcmp(a, "--rate")) {
            if (parse_num(a, argv[++i], &prog.rate_per_s)) return 2;
            have_rate = 1;
        } else if (!strcmp(a, "--strain")) {
            if (parse_num(a, argv[++i], &prog.strain_to)) return 2;
            have_strain = 1;
        } else if (!strcmp(a, "--hold")) {
            if (parse_num(a, argv[++i], &prog.hold_s)) return 2;
        } else if (!strcmp(a, "--recover")) {
            if (parse_num(a, argv[++i], &prog.recover_s)) return 2;
        } else if (!strcmp(a, "--step")) {
            if (parse_num(a, argv[++i], &prog.max_dstrain)) return 2;
        } else {
            fprintf(stderr, "polydep stress-strain: unknown option '%s'\n", a);
            usage(stderr);
            return 2;
        }
    }
    if (!material || (!path && (!have_rate || !have_strain))) {
        fprintf(stderr, "polydep stress-strain: --material and either --rate with --strain or --path are required\n");
        usage(stderr);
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
    FILE *o = out_path ? fopen(out_path, "w") : stdout;
    if (!o) {
        fprintf(stderr, "polydep stress-strain: cannot write %s: %s\n", out_path, strerror(errno));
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
    int bad_close = out_path ? fclose(o) != 0 : fflush(o) != 0;
    pd_material_free(&m);
    if (rc) {
        fprintf(stderr, "polydep stress-strain: %s\n", rc == PD_ECANCELED ? "write error" : err.msg);
        return 1;
    }
    if (bad_close) {
        fprintf(stderr, "polydep stress-strain: write error\n");
        return 1;
    }
    return 0;
}
