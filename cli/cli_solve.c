/* cli_solve.c — impact solves for CLI commands (cli_solve.h). */
#include <stdio.h>
#include <string.h>
#include <unistd.h>
#include "cli_solve.h"

int pd_cli_substrate_load(const char *cmd, const char *substrate, pd_material_set *mat)
{
    pd_error err = {{0}};
    memset(mat, 0, sizeof *mat);
    pd_status rc = pd_material_load_any(substrate, mat, &err);
    if (rc == PD_OK) return 0;
    fprintf(stderr, "polydep %s: substrate '%s': %s\n", cmd, substrate, err.msg);
    return rc == PD_ENOTFOUND || rc == PD_EINVAL ? 2 : 1;
}

pd_status pd_cli_solve_impact(const pd_material_set *mat, pd_mesh_level mesh, double density_kg_m3, double diameter_m,
                              double velocity_m_s, pd_impact_result *out, pd_error *err)
{
    pd_impact_input in;
    pd_impact_input_defaults(&in);
    in.mesh = mesh;
    in.tnm = &mat->tnm;
    in.substrate_density_kg_m3 = mat->density_kg_m3;
    in.failure_strain = mat->failure_strain;
    in.particle_density_kg_m3 = density_kg_m3;
    in.particle_diameter_m = diameter_m;
    in.velocity_m_s = velocity_m_s;
    memset(out, 0, sizeof *out);
    return pd_impact_run(&in, out, err);
}

pd_status pd_cli_solve_eta(const char *substrate, const char *mesh, double density_kg_m3, double diameter_m,
                           double velocity_m_s, double *eta, pd_error *err)
{
    pd_mesh_level level;
    pd_status rc = pd_mesh_level_parse(mesh, &level);
    if (rc) return pd_fail(err, rc, "unknown mesh level '%s' (coarse, standard, fine)", mesh);
    pd_material_set mat;
    memset(&mat, 0, sizeof mat);
    if ((rc = pd_material_load_any(substrate, &mat, err))) return rc;
    pd_impact_result r;
    rc = pd_cli_solve_impact(&mat, level, density_kg_m3, diameter_m, velocity_m_s, &r, err);
    if (rc == PD_OK) *eta = r.eta;
    pd_impact_result_free(&r);
    pd_material_free(&mat);
    return rc;
}

static pd_status eta_of(const pd_material_set *mat, pd_mesh_level mesh, double rho, double d, double v, double *eta,
                        pd_error *err)
{
    pd_impact_result r;
    pd_status rc = pd_cli_solve_impact(mat, mesh, rho, d, v, &r, err);
    if (rc == PD_OK) *eta = r.eta;
    pd_impact_result_free(&r);
    return rc;
}

pd_status pd_cli_eta_interval(const pd_material_set *mat, const char *ensemble_dir, pd_mesh_level mesh,
                              double density_kg_m3, double diameter_m, double velocity_m_s, pd_cli_interval *out,
                              pd_error *err)
{
    memset(out, 0, sizeof *out);
    pd_status rc = eta_of(mat, mesh, density_kg_m3, diameter_m, velocity_m_s, &out->eta, err);
    if (rc) return rc;
    if (mesh != PD_MESH_FINE) {
        if ((rc =
                 eta_of(mat, (pd_mesh_level)(mesh + 1), density_kg_m3, diameter_m, velocity_m_s, &out->eta_finer, err)))
            return rc;
        out->has_finer = 1;
        out->parts.has_discretisation = 1;
        out->parts.discretisation = out->eta_finer > out->eta ? out->eta_finer - out->eta : out->eta - out->eta_finer;
    }
    for (int i = 1; ensemble_dir && i <= PD_CLI_MAX_MEMBERS; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s_m%02d.json", ensemble_dir, mat->id, i);
        if (access(path, R_OK) != 0) break;
        pd_material_set m;
        memset(&m, 0, sizeof m);
        if ((rc = pd_material_load_file(path, &m, err))) return rc;
        if (strcmp(m.id, mat->id) != 0) {
            pd_material_free(&m);
            return pd_fail(err, PD_EINVAL, "ensemble member %s is of set '%s', not '%s'", path, m.id, mat->id);
        }
        double e = 0;
        rc = eta_of(&m, mesh, density_kg_m3, diameter_m, velocity_m_s, &e, err);
        pd_material_free(&m);
        if (rc) return rc;
        if (out->n_members == 0 || e < out->parts.material_lo) out->parts.material_lo = e;
        if (out->n_members == 0 || e > out->parts.material_hi) out->parts.material_hi = e;
        out->member_eta[out->n_members++] = e;
    }
    if (ensemble_dir && out->n_members == 0)
        return pd_fail(err, PD_ENOTFOUND, "no ensemble members %s/%s_m01.json ...", ensemble_dir, mat->id);
    out->parts.has_material = out->n_members > 0;
    return pd_eta_interval(out->eta, &out->parts, &out->lo, &out->hi, err);
}
