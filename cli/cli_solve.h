/* cli_solve.h — one impact solve for a CLI command: the eta `polydep impact` would print for a
 * material set, mesh level, density, diameter and velocity (used by `polydep coverage --solve`). */
#ifndef PD_CLI_SOLVE_H
#define PD_CLI_SOLVE_H
#include "polydep/status.h"

/* eta of one impact on substrate (a material set id or file, as `polydep impact --substrate`) with
 * the default friction and the set's failure strain, on mesh "coarse", "standard" or "fine". SI inputs. */
pd_status pd_cli_solve_eta(const char *substrate, const char *mesh, double density_kg_m3, double diameter_m,
                           double velocity_m_s, double *eta, pd_error *err);

#endif
