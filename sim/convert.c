/*
** sim/convert.c -- checked conversions of doubles to simulated time and counts
** (see convert.h).
*/
#include "sim/convert.h"

#define CONV_TWO64 18446744073709551616.0      /* 2^64, exact in a double */

uint64_t sim_u64_from_double(double v, bool *overflow)
{
    if (v >= 0 && v < CONV_TWO64)
        return (uint64_t)v;
    if (overflow)
        *overflow = true;
    return v >= CONV_TWO64 ? UINT64_MAX : 0;    /* NaN and negatives: 0 */
}

sim_time sim_time_from_seconds(double s, bool *overflow)
{
    return sim_u64_from_double(s * (double)SIM_PS_PER_S, overflow);
}

sim_time sim_time_add(sim_time a, sim_time b, bool *overflow)
{
    if (b > SIM_TIME_MAX - a) {
        if (overflow)
            *overflow = true;
        return SIM_TIME_MAX;
    }
    return a + b;
}
