/* query.h — a prediction query as the daemon takes it in (server/validate.c and server/powder.c check the JSON
 * and fill these): the point (substrate, particle, diameter, velocity, mode, model), and for a powder the size
 * distribution, the spray settings and the dose. Pure data and pure functions over it: the plan (plan.h) turns
 * a query into nodes and keys, the renderer (render.h) echoes it in the document. */
#ifndef PD_QUERY_H
#define PD_QUERY_H
#include <stddef.h>
#include <cjson/cJSON.h>
#include "polydep/nozzle.h"
#include "polydep/psd.h"
#include "polydep/status.h"

typedef enum pd_mode { PD_MODE_AUTO, PD_MODE_CACHED, PD_MODE_EXACT } pd_mode;

/* Ranges accepted (outside them: 422). Inside them but outside the map the paper validated (density
 * 2.95-10.95 g/cm3, diameter 10-50 um, velocity 200-400 m/s) the answer carries a warning. */
#define PD_DENSITY_MIN_G_CM3 0.5
#define PD_DENSITY_MAX_G_CM3 25.0
#define PD_DIAMETER_MIN_UM 1.0
#define PD_DIAMETER_MAX_UM 200.0
#define PD_VELOCITY_MIN_M_S 50.0
#define PD_VELOCITY_MAX_M_S 1500.0
#define PD_WAIT_MAX_S 60.0
#define PD_POWDER_MASS_MAX_G_M2 1e6 /* above the default dose, 33 333 g/m2 (the paper's spray) */
#define PD_FAILURE_STRAIN_MAX 10.0  /* von Mises log strain; the paper's range is 0.6-1.4 */

typedef struct pd_query {
    char substrate[32];
    char particle[16];    /* preset id ("Cu"), or "" when the density was given */
    double density_g_cm3; /* the preset's, or the given one */
    double diameter_um;
    double velocity_m_s;
    pd_mode mode;
    double wait_s;           /* < 0: not given (the server's default applies) */
    double powder_mass_g_m2; /* <= 0: not given (the coverage model's default applies) */
    int method;              /* pd_impact_method; -1: not given (the daemon's default, polydepd --method) */
    double failure_strain;   /* < 0: not given (erosion: the substrate's; ALE: none) */
    /* Present in place of diameter_um / velocity_m_s, or for the dose: validated by pd_powder_validate
     * (server/powder.h), which the caller runs when any is set. */
    unsigned char has_psd, has_process, has_spray;
} pd_query;

#define PD_POWDER_NODES_DEFAULT 5 /* odd: the middle node is the mass median D50 */
#define PD_POWDER_NODES_MAX 16

typedef enum pd_powder_size {
    PD_POWDER_ONE_SIZE,  /* diameter_um */
    PD_POWDER_QUANTILES, /* psd {d10_um, d50_um, d90_um} */
    PD_POWDER_GSD,       /* psd {d50_um, gsd} */
    PD_POWDER_PAPER      /* psd {powder: "Sn" | "Cu"}: the paper's Table 1 */
} pd_powder_size;

/* A validated powder query: the base query and the three objects, in the API's units. A point query is one
 * too (pd_query_powder: one size, no process, the default spray). */
typedef struct pd_powder_query {
    pd_query q;
    pd_powder_size size;
    double d10_um, d50_um, d90_um, gsd;
    char powder[8];
    int nodes;
    /* process (q.has_process): defaults are the paper's LPCS settings */
    char gas[16], nozzle[32];
    double pressure_mpa, temperature_c, standoff_mm;
    /* spray (q.has_spray): defaults are pd_spray_default's */
    double feed_g_min, traverse_mm_s, spot_width_mm;
    int passes;
} pd_powder_query;

/* "auto", "cached", "exact". */
const char *pd_mode_str(pd_mode m);

/* 1 when q asks for a powder, spray settings or a dose (psd, process or spray), 0 for a point query. */
int pd_query_is_powder(const pd_query *q);

/* pq for query q with every powder member at its default: one size (q's diameter), one node and the default
 * spray (pd_spray_default); the process settings are empty until validated. What the validators start from. */
void pd_query_powder(const pd_query *q, pd_powder_query *pq);

/* The size distribution of pq (one size, D50 + gsd, D10/D50/D90, or a Table 1 powder); fit and paper_rho_kg_m3
 * (the Table 1 powder's density) may be NULL and are set only where they apply. */
pd_status pd_query_psd(const pd_powder_query *pq, pd_psd *psd, pd_psd_fit_info *fit, double *paper_rho_kg_m3,
                       pd_error *err);

/* The nozzle model's input for pq's process settings and one particle (density, diameter). */
void pd_query_nozzle_input(const pd_powder_query *pq, double rho_kg_m3, double d_m, pd_nozzle_input *in);

/* A canonical text of pq's process settings (memo keys, job specs); snprintf's return. */
int pd_query_process_tag(const pd_powder_query *pq, char *buf, size_t n);

/* The settings members of a "process" block (gas, pressure, temperature, nozzle, stand-off) into pr. */
void pd_query_process_json(cJSON *pr, const pd_powder_query *pq);

/* The point query as JSON (what the jobs table keeps to render a point job's result later). */
cJSON *pd_query_point_json(const pd_query *q);

#endif
