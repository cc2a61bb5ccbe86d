/* cli_solve.h — impact solves for CLI commands: the eta `polydep impact` would print for a material set,
 * mesh level, density, diameter and velocity (used by `polydep coverage --solve`), a whole impact of a
 * loaded set, and the eta interval at one point from solves (docs/critical-velocity.md sec. 4). */
#ifndef PD_CLI_SOLVE_H
#define PD_CLI_SOLVE_H
#include "materials.h"
#include "polydep/eta_interval.h"
#include "polydep/impact.h"
#include "polydep/status.h"

/* Load the material set substrate (an id or a file, materials.h) into *mat (zeroed first; free with
 * pd_material_free): 0, or the exit status after "polydep CMD: substrate 'X': why" on stderr (2 for an
 * unknown or invalid set, 1 for another failure). */
int pd_cli_substrate_load(const char *cmd, const char *substrate, pd_material_set *mat);

/* eta of one impact on substrate (a material set id or file, as `polydep impact --substrate`) with
 * the default friction and the set's failure strain, on mesh "coarse", "standard" or "fine". SI inputs. */
pd_status pd_cli_solve_eta(const char *substrate, const char *mesh, double density_kg_m3, double diameter_m,
                           double velocity_m_s, double *eta, pd_error *err);

/* One impact on a loaded set (defaults of impact.h, the set's failure strain), no history. out is to be
 * freed with pd_impact_result_free. */
pd_status pd_cli_solve_impact(const pd_material_set *mat, pd_mesh_level mesh, double density_kg_m3, double diameter_m,
                              double velocity_m_s, pd_impact_result *out, pd_error *err);

#define PD_CLI_MAX_MEMBERS 99

typedef struct pd_cli_interval {
    double eta; /* on the requested mesh level */
    int has_finer;
    double eta_finer; /* on the next finer level (not when the level is fine) */
    int n_members;
    double member_eta[PD_CLI_MAX_MEMBERS];
    pd_eta_parts parts;
    double lo, hi; /* pd_eta_interval of eta and the parts */
} pd_cli_interval;

/* eta and its interval at one point: the discretisation part from the next finer level, the material
 * part from the members ensemble_dir/ID_mNN.json (NN = 01, 02, ... while they exist; each must have the
 * set's id; NULL: no material part). 1 + 1 + members solves. */
pd_status pd_cli_eta_interval(const pd_material_set *mat, const char *ensemble_dir, pd_mesh_level mesh,
                              double density_kg_m3, double diameter_m, double velocity_m_s, pd_cli_interval *out,
                              pd_error *err);

#endif
