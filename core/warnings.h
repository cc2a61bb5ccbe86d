/* warnings.h — the warnings a prediction carries, in one table: each a fixed text a user can act on, added
 * to a document's "warnings" array at most once. Point and powder predictions, and the materials list, take
 * the range of the paper's maps from here. */
#ifndef PD_WARNINGS_H
#define PD_WARNINGS_H
#include <stddef.h>
#include <cjson/cJSON.h>

/* The range of the paper's Fig. 5 maps, which the solver was validated against. */
#define PD_PAPER_MAP_DENSITY_LO_G_CM3 2.95
#define PD_PAPER_MAP_DENSITY_HI_G_CM3 10.95
#define PD_PAPER_MAP_DIAMETER_LO_UM 10.0
#define PD_PAPER_MAP_DIAMETER_HI_UM 50.0
#define PD_PAPER_MAP_VELOCITY_LO_M_S 200.0
#define PD_PAPER_MAP_VELOCITY_HI_M_S 400.0

typedef enum pd_warning {
    PD_WARN_DENSITY_OUTSIDE_MAP,    /* the particle's density is outside the paper's maps */
    PD_WARN_DIAMETER_OUTSIDE_MAP,   /* a point query's diameter is outside them */
    PD_WARN_SIZES_OUTSIDE_MAP,      /* some sizes of a powder are */
    PD_WARN_VELOCITY_OUTSIDE_MAP,   /* a point query's velocity is */
    PD_WARN_VELOCITIES_OUTSIDE_MAP, /* some impact velocities of a powder are */
    PD_WARN_VERDICT_UNCERTAIN,      /* interpolated eta is within its error of the threshold */
    PD_WARN_ENERGY_DRIFT,           /* the solve's energy balance drifted by more than 5 % */
    PD_WARN_PSD_WIDE,               /* a log-normal powder wider than GSD 3 */
    PD_WARN_PSD_OTHER_METAL,        /* a Table 1 powder of another metal than the particle */
    PD_WARN_FEW_NODES,              /* few PSD nodes: the finest slice dominates a fraction */
    PD_WARN_TIME_LIMIT,             /* the run ended at the time limit still in contact: eta an upper bound */
    PD_WARN_COUNT
} pd_warning;

/* The text of w. */
const char *pd_warning_text(pd_warning w);
/* Append w's text to the JSON array warnings unless it is there already. */
void pd_warnings_add(cJSON *warnings, pd_warning w);
/* Append text unless it is there already (for the solver modules' own warning strings). */
void pd_warnings_add_text(cJSON *warnings, const char *text);
/* Append "what: TEXT" for each bit of bits below 1 << count, TEXT = str(bit) (a solver module's
 * pd_*_warning_str). */
void pd_warnings_add_bits(cJSON *warnings, const char *what, unsigned bits, int count, const char *(*str)(unsigned));
/* 1 when density_g_cm3 lies in the paper's maps. */
int pd_warnings_density_in_map(double density_g_cm3);
/* The paper-range warnings of a prediction: density, and the diameters d_lo_um..d_hi_um and velocities
 * v_lo_m_s..v_hi_m_s it needed (one value each for a point: several = 0; a powder's extremes: several = 1). */
void pd_warnings_add_map_range(cJSON *warnings, double density_g_cm3, double d_lo_um, double d_hi_um, double v_lo_m_s,
                               double v_hi_m_s, int several);
/* The warnings of one impact (density g/cm3, diameter um, velocity m/s): the paper-range ones, and
 * PD_WARN_ENERGY_DRIFT when energy_drift_frac > 0.05 (< 0: not solved, no check). */
void pd_warnings_add_point(cJSON *warnings, double density_g_cm3, double diameter_um, double velocity_m_s,
                           double energy_drift_frac);
/* The warning for a material set whose version says "provisional" (fitted to data that are not measured
 * curves) into buf; "" for any other set. Returns buf. */
const char *pd_warnings_material(const char *id, const char *version, char *buf, size_t n);

#endif
