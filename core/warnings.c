/* warnings.c — the warnings table (warnings.h). */
#include <stdio.h>
#include <string.h>
#include "warnings.h"

static const char *const texts[PD_WARN_COUNT] = {
    [PD_WARN_DENSITY_OUTSIDE_MAP] = "density outside 2.95-10.95 g/cm3, the range the paper's maps cover: extrapolation",
    [PD_WARN_DIAMETER_OUTSIDE_MAP] = "diameter outside 10-50 um, the range the paper's maps cover: extrapolation",
    [PD_WARN_SIZES_OUTSIDE_MAP] = "some sizes lie outside 10-50 um, the range the paper's maps cover: extrapolation",
    [PD_WARN_VELOCITY_OUTSIDE_MAP] = "velocity outside 200-400 m/s, the range the paper's maps cover: extrapolation",
    [PD_WARN_VELOCITIES_OUTSIDE_MAP] =
        "some impact velocities lie outside 200-400 m/s, the range the paper's maps cover: extrapolation",
    [PD_WARN_VERDICT_UNCERTAIN] =
        "eta is within the interpolation error of the threshold: the verdict is uncertain; use mode \"exact\"",
    [PD_WARN_ENERGY_DRIFT] = "the solve's total energy drifted by more than 5 %",
    [PD_WARN_PSD_WIDE] = "psd: geometric standard deviation above 3: a very wide powder",
    [PD_WARN_PSD_OTHER_METAL] =
        "psd.powder is a Table 1 powder of another metal than particle: its sizes are used with the particle's density",
    [PD_WARN_FEW_NODES] =
        "number_fraction_deposited is dominated by the finest slice; use psd.nodes 9 or more when it matters",
};

const char *pd_warning_text(pd_warning w)
{
    return w >= 0 && w < PD_WARN_COUNT ? texts[w] : "unknown warning";
}

void pd_warnings_add_text(cJSON *warnings, const char *text)
{
    cJSON *it;
    cJSON_ArrayForEach(it, warnings) if (cJSON_IsString(it) && strcmp(it->valuestring, text) == 0) return;
    cJSON_AddItemToArray(warnings, cJSON_CreateString(text));
}

void pd_warnings_add(cJSON *warnings, pd_warning w)
{
    pd_warnings_add_text(warnings, pd_warning_text(w));
}

void pd_warnings_add_bits(cJSON *warnings, const char *what, unsigned bits, int count, const char *(*str)(unsigned))
{
    for (int b = 0; b < count; b++)
        if (bits & (1u << b)) {
            char text[256];
            snprintf(text, sizeof text, "%s: %s", what, str(1u << b));
            pd_warnings_add_text(warnings, text);
        }
}

int pd_warnings_density_in_map(double density_g_cm3)
{
    return density_g_cm3 >= PD_PAPER_MAP_DENSITY_LO_G_CM3 && density_g_cm3 <= PD_PAPER_MAP_DENSITY_HI_G_CM3;
}

void pd_warnings_add_map_range(cJSON *warnings, double density_g_cm3, double d_lo_um, double d_hi_um, double v_lo_m_s,
                               double v_hi_m_s, int several)
{
    if (!pd_warnings_density_in_map(density_g_cm3)) pd_warnings_add(warnings, PD_WARN_DENSITY_OUTSIDE_MAP);
    if (d_lo_um < PD_PAPER_MAP_DIAMETER_LO_UM || d_hi_um > PD_PAPER_MAP_DIAMETER_HI_UM)
        pd_warnings_add(warnings, several ? PD_WARN_SIZES_OUTSIDE_MAP : PD_WARN_DIAMETER_OUTSIDE_MAP);
    if (v_lo_m_s < PD_PAPER_MAP_VELOCITY_LO_M_S || v_hi_m_s > PD_PAPER_MAP_VELOCITY_HI_M_S)
        pd_warnings_add(warnings, several ? PD_WARN_VELOCITIES_OUTSIDE_MAP : PD_WARN_VELOCITY_OUTSIDE_MAP);
}
