/* critvel_doc.h — the JSON of a powder's critical velocities (pd_critvel_powder, include/polydep/critvel.h),
 * written the same by the daemon (POST /v1/critical-velocity with a psd) and by `polydep critical-velocity
 * --psd`, so the two answers read alike. docs/critical-velocity.md sec. 5. */
#ifndef PD_CRITVEL_DOC_H
#define PD_CRITVEL_DOC_H
#include <cjson/cJSON.h>
#include "polydep/critvel.h"

/* Add to doc: "psd" {d50_um, gsd, nodes}, "mass_fraction_method" (how F(v) follows from the slices),
 * "sizes" [{diameter_um, mass_fraction, outcome, critical_velocity_m_s (null unless found)}] in the order of
 * nodes, and "mass_fraction_velocities" [{mass_fraction, outcome, velocity_m_s (null unless found)}] in the
 * order asked. nodes are the r->n_nodes nodes r was searched over. PD_OK, or PD_ENOMEM (doc then holds part). */
pd_status pd_critvel_doc_powder(cJSON *doc, const pd_psd *psd, const pd_psd_node *nodes,
                                const pd_critvel_powder_result *r, pd_error *err);

#endif
