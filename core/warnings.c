/* warnings.c — how far to trust one answer, in words (warnings.h). */
#include <stdio.h>
#include <string.h>
#include "jsonutil.h"
#include "warnings.h"

void pd_warn_add(cJSON *warnings, const char *text)
{
    const cJSON *it;
    cJSON_ArrayForEach(it, warnings) if (cJSON_IsString(it) && strcmp(it->valuestring, text) == 0) return;
    pd_json_add(warnings, NULL, cJSON_CreateString(text));
}

const char *pd_warn_material(const char *id, const char *version, char *buf, size_t n)
{
    if (!n) return buf;
    buf[0] = '\0';
    if (version && strstr(version, "provisional"))
        snprintf(buf, n,
                 "PROVISIONAL material data: the %.31s set (version %.40s) was fitted to provisional targets, not to "
                 "measured stress-strain curves of the polymer; treat eta, the verdict and the coverage as indicative "
                 "until it is calibrated on test data (docs/tnm.md sec. 4)",
                 id, version);
    return buf;
}

void pd_warn_point(cJSON *warnings, double density_g_cm3, double diameter_um, double velocity_m_s,
                   double energy_drift_frac)
{
    if (density_g_cm3 < PD_WARN_MAP_DENSITY_LO_G_CM3 || density_g_cm3 > PD_WARN_MAP_DENSITY_HI_G_CM3)
        pd_warn_add(warnings, "density outside 2.95-10.95 g/cm3, the range the paper's maps cover: extrapolation");
    if (diameter_um < PD_WARN_MAP_DIAMETER_LO_UM || diameter_um > PD_WARN_MAP_DIAMETER_HI_UM)
        pd_warn_add(warnings, "diameter outside 10-50 um, the range the paper's maps cover: extrapolation");
    if (velocity_m_s < PD_WARN_MAP_VELOCITY_LO_M_S || velocity_m_s > PD_WARN_MAP_VELOCITY_HI_M_S)
        pd_warn_add(warnings, "velocity outside 200-400 m/s, the range the paper's maps cover: extrapolation");
    if (energy_drift_frac > 0.05) pd_warn_add(warnings, "the solve's total energy drifted by more than 5 %");
}
