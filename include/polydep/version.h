/* version.h — versions that key cached results. Bump PD_SOLVER_MODEL_VERSION whenever a change to the
 * solver can change a number it returns: the cache never serves results of another solver version. */
#ifndef PD_VERSION_H
#define PD_VERSION_H

#define PD_NAME "polydep"
#define PD_VERSION "0.1.0"
#define PD_SOLVER_MODEL_VERSION "pd-impact-0.2-ale"

#endif
