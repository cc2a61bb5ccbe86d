/* cli_solve.c — one impact solve for CLI commands (cli_solve.h). */
#include <string.h>
#include "cli_solve.h"
#include "materials.h"
#include "polydep/impact.h"

pd_status pd_cli_solve_eta(const char *substrate, const char *mesh, double density_kg_m3, double diameter_m,
                           double velocity_m_s, double *eta, pd_error *err)
{
    pd_impact_input in;
    pd_impact_input_defaults(&in);
    pd_status rc = pd_mesh_level_parse(mesh, &in.mesh);
    if (rc) return pd_fail(err, rc, "unknown mesh level '%s' (coarse, standard, fine)", mesh);
    pd_material_set mat;
    memset(&mat, 0, sizeof mat);
    if ((rc = pd_material_load_any(substrate, &mat, err))) return rc;
    in.tnm = &mat.tnm;
    in.substrate_density_kg_m3 = mat.density_kg_m3;
    in.failure_strain = mat.failure_strain;
    in.particle_density_kg_m3 = density_kg_m3;
    in.particle_diameter_m = diameter_m;
    in.velocity_m_s = velocity_m_s;
    pd_impact_result r;
    memset(&r, 0, sizeof r);
    rc = pd_impact_run(&in, &r, err);
    if (rc == PD_OK) *eta = r.eta;
    pd_impact_result_free(&r);
    pd_material_free(&mat);
    return rc;
}
