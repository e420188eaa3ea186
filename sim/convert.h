/*
** sim/convert.h -- the one checked conversion of a double to simulated time or to
** an integer count. A cast of a double outside [0, 2^64) to uint64_t is undefined
** behaviour in C (a scan of 1e21 ps once came out as 0: free); these saturate
** instead and say so, so that the caller can error with the key's name where a
** saturated result would be meaningless. Within range they truncate toward zero,
** exactly as the cast did.
*/
#ifndef SIM_CONVERT_H
#define SIM_CONVERT_H

#include <stdbool.h>
#include <stdint.h>

#include "sim/event.h"

/* v truncated toward zero when 0 <= v < 2^64. Otherwise saturated: NaN and
** negatives give 0, 2^64 and above (and +inf) give UINT64_MAX, and *overflow (if
** not NULL) is set to true; it is never cleared, so one flag can collect a chain
** of conversions. */
uint64_t sim_u64_from_double(double v, bool *overflow);
/* s seconds in picoseconds (s * 1e12, truncated), saturating at SIM_TIME_MAX as
** sim_u64_from_double does. */
sim_time sim_time_from_seconds(double s, bool *overflow);
/* a + b, saturating at SIM_TIME_MAX (setting *overflow as above). */
sim_time sim_time_add(sim_time a, sim_time b, bool *overflow);

#endif
