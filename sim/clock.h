/*
** sim/clock.h -- clock domains. Cycle n of a clock at f Hz begins at
** floor(n * 1e12 / f) ps, computed from the absolute cycle count, so parts at
** 40, 100 and 180 MHz coexist without accumulated drift.
*/
#ifndef SIM_CLOCK_H
#define SIM_CLOCK_H

#include "sim/event.h"

typedef struct sim_clock {
    const char *name;
    uint64_t    hz;                 /* > 0 */
} sim_clock;

/* Start time of cycle n (exact floor, 128-bit intermediate). */
sim_time sim_clock_cycle_start(const sim_clock *c, uint64_t n);
/* Index of the cycle containing time t (largest n with start(n) <= t). */
uint64_t sim_clock_cycle_at(const sim_clock *c, sim_time t);
/* First cycle start >= t. */
sim_time sim_clock_next_edge(const sim_clock *c, sim_time t);
/* Time at which `cycles` cycles, begun at the edge at or after t, end
** (= start of cycle first+cycles). Use this to charge a cost in cycles. */
sim_time sim_clock_after(const sim_clock *c, sim_time t, uint64_t cycles);
/* Duration of `cycles` cycles rounded up to whole ps, for reporting. */
sim_time sim_clock_cycles_ps(const sim_clock *c, uint64_t cycles);

#endif
