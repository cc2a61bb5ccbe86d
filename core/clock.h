/* clock.h — the monotonic clock, in seconds, for durations and deadlines (never for dates). */
#ifndef PD_CLOCK_H
#define PD_CLOCK_H

/* CLOCK_MONOTONIC in seconds since an arbitrary start: differences are durations. */
double pd_clock_monotonic_s(void);

#endif
