/* warnings.h — the sentences that tell a reader how far to trust one impact's answer, shared by the daemon's
 * answers and the CLI's JSON so both say the same thing in the same words. */
#ifndef PD_WARNINGS_H
#define PD_WARNINGS_H
#include <stddef.h>
#include <cjson/cJSON.h>

/* The range of the paper's Fig. 5 maps, which the solver was validated against. */
#define PD_WARN_MAP_DENSITY_LO_G_CM3 2.95
#define PD_WARN_MAP_DENSITY_HI_G_CM3 10.95
#define PD_WARN_MAP_DIAMETER_LO_UM 10.0
#define PD_WARN_MAP_DIAMETER_HI_UM 50.0
#define PD_WARN_MAP_VELOCITY_LO_M_S 200.0
#define PD_WARN_MAP_VELOCITY_HI_M_S 400.0

/* Append text to the JSON array warnings unless it is there already. */
void pd_warn_add(cJSON *warnings, const char *text);

/* The warning for a material set whose version says "provisional" (fitted to data that are not measured
 * curves) into buf; "" for any other set. Returns buf. */
const char *pd_warn_material(const char *id, const char *version, char *buf, size_t n);

/* One impact (density g/cm3, diameter um, velocity m/s) outside the paper's map, and a solve whose total
 * energy drifted by more than 5 % (energy_drift_frac < 0: not solved, no check). */
void pd_warn_point(cJSON *warnings, double density_g_cm3, double diameter_um, double velocity_m_s,
                   double energy_drift_frac);

#endif
