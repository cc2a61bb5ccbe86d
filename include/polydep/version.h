/* version.h — versions that key cached results. Bump PD_SOLVER_MODEL_BASE whenever a change to the
 * solver can change a number it returns: the cache never serves results of another solver version. A
 * cache key's solver version is the base and the method (core/solve.h, pd_solve_model_version):
 * PD_SOLVER_MODEL_BASE "-ale" or "-erosion", so one method's results are never served as the other's. */
#ifndef PD_VERSION_H
#define PD_VERSION_H

#define PD_NAME "polydep"
#define PD_VERSION "0.1.0"
#define PD_SOLVER_MODEL_BASE "pd-impact-0.3"
#define PD_SOLVER_MODEL_VERSION PD_SOLVER_MODEL_BASE "-ale" /* the default method's */

#endif
