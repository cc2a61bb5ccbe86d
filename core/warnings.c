/* warnings.c — the warnings table (warnings.h). */
#include <stdio.h>
#include <string.h>
#include "jsonutil.h"
#include "warnings.h"

static const char *const texts[PD_WARN_COUNT] = {
    [PD_WARN_DENSITY_OUTSIDE_MAP] = "density outside 2.95-10.95 g/cm3, the range the paper's maps cover: extrapolation",
    [PD_WARN_DIAMETER_OUTSIDE_MAP] = "diameter outside 10-50 um, the range the paper's maps cover: extrapolation",
    [PD_WARN_SIZES_OUTSIDE_MAP] = "some sizes lie outside 10-50 um, the range the paper's maps cover: extrapolation",
    [PD_WARN_VELOCITY_OUTSIDE_MAP] = "velocity outside 200-400 m/s, the range the paper's maps cover: extrapolation",
    [PD_WARN_VELOCITIES_OUTSIDE_MAP] =
        "some impact velocities lie outside 200-400 m/s, the range the paper's maps cover: extrapolation",
    [PD_WARN_VERDICT_UNCERTAIN] = "eta is within the interpolation error of the threshold: the verdict is uncertain; "
                                  "choose mode exact to solve it",
    [PD_WARN_ENERGY_DRIFT] = "the solve's total energy drifted by more than 5 %",
    [PD_WARN_PSD_WIDE] = "powder: geometric standard deviation above 3: a very wide powder",
    [PD_WARN_PSD_OTHER_METAL] =
        "the paper's powder chosen is of another metal than the particle: its sizes are used with the particle's "
        "density",
    [PD_WARN_FEW_NODES] =
        "the share of particles (by count) that deposit is dominated by the finest size slice; ask for 9 or more size "
        "slices when it matters",
    [PD_WARN_TIME_LIMIT] = "the particle was still in contact with the substrate, moving out, at the time limit: eta "
                           "(from its velocity then) is an upper bound",
};

const char *pd_warning_text(pd_warning w)
{
    return w >= 0 && w < PD_WARN_COUNT ? texts[w] : "unknown warning";
}

void pd_warnings_add_text(cJSON *warnings, const char *text)
{
    cJSON *it;
    cJSON_ArrayForEach(it, warnings) if (cJSON_IsString(it) && strcmp(it->valuestring, text) == 0) return;
    pd_json_add(warnings, NULL, cJSON_CreateString(text)); /* freed when warnings is NULL (no memory) */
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

void pd_warnings_add_point(cJSON *warnings, double density_g_cm3, double diameter_um, double velocity_m_s,
                           double energy_drift_frac)
{
    pd_warnings_add_map_range(warnings, density_g_cm3, diameter_um, diameter_um, velocity_m_s, velocity_m_s, 0);
    if (energy_drift_frac > 0.05) pd_warnings_add(warnings, PD_WARN_ENERGY_DRIFT);
}

const char *pd_warnings_material(const char *id, const char *version, char *buf, size_t n)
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
