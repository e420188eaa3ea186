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
    /* Set by sim_clock_init: hz / 1e12 in lowest terms (num / den) and the hz
    ** they were made for, so conversions need 64-bit arithmetic only. A clock
    ** built as { name, hz } (or whose hz changed since) takes the exact 128-bit
    ** path; both give the same results. */
    uint64_t    red_hz, num, den;
} sim_clock;

/* A clock of hz Hz named name (a string that outlives it). */
void sim_clock_init(sim_clock *c, const char *name, uint64_t hz);

/* Start time of cycle n (exact floor, 128-bit intermediate). */
sim_time sim_clock_cycle_start(const sim_clock *c, uint64_t n);
/* Index of the cycle containing time t (largest n with start(n) <= t). */
uint64_t sim_clock_cycle_at(const sim_clock *c, sim_time t);
/* First cycle start >= t. */
sim_time sim_clock_next_edge(const sim_clock *c, sim_time t);
/* Time at which `cycles` cycles, begun at the edge at or after t, end
** (= start of cycle first+cycles). Use this to charge a cost in cycles. */
sim_time sim_clock_after(const sim_clock *c, sim_time t, uint64_t cycles);
/* Index of the first cycle starting at or after t (UINT64_MAX: none does), so
** that sim_clock_next_edge(c, t) == sim_clock_cycle_start(c, n) and
** sim_clock_after(c, t, k) == sim_clock_cycle_start(c, n + k) (SIM_TIME_MAX when
** n + k overflows): callers charging several costs from one t search once. */
uint64_t sim_clock_edge_index(const sim_clock *c, sim_time t);
/* Both of sim_clock_next_edge(c, t) and sim_clock_after(c, t, cycles), sharing
** the edge search: work of `cycles` cycles begun at t occupies [*start, *end). */
void sim_clock_span(const sim_clock *c, sim_time t, uint64_t cycles, sim_time *start, sim_time *end);
/* Duration of `cycles` cycles rounded up to whole ps, for reporting. */
sim_time sim_clock_cycles_ps(const sim_clock *c, uint64_t cycles);

#endif
