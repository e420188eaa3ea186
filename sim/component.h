/*
** sim/component.h -- what every simulated part has in common: a name, a kind,
** a clock, and busy/stalled/idle accounting. Chip and bus models embed a
** sim_component and call sim_comp_state() whenever they change activity; the
** statistics registry reports every component the same way.
*/
#ifndef SIM_COMPONENT_H
#define SIM_COMPONENT_H

#include "sim/clock.h"

typedef enum { SIM_IDLE = 0, SIM_BUSY = 1, SIM_STALLED = 2 } sim_activity;

typedef struct sim_component {
    char          name[48];         /* unique instance name, e.g. "volchip0" */
    const char   *kind;             /* model name, e.g. "volume_chip" */
    sim_clock     clock;
    sim_activity  state;
    sim_time      since;            /* when `state` was entered */
    sim_time      start;            /* start of the accounting window (sim_comp_reset) */
    sim_time      busy_ps, stalled_ps;
    uint64_t      work_items;       /* transactions completed (blocks, bursts, ...) */
} sim_component;

void sim_comp_init(sim_component *c, const char *name, const char *kind, uint64_t hz);
/* Record a change of activity at time now (accumulates the time spent in the old state). */
void sim_comp_state(sim_component *c, sim_time now, sim_activity s);
/* Close the books at `end`: busy/stalled/idle now cover [start, end]. */
void sim_comp_finish(sim_component *c, sim_time end);
/* Fractions of the window [start, end] (start: 0, or the last sim_comp_reset).
** idle = 1 - busy - stalled. */
double sim_comp_busy_frac(const sim_component *c, sim_time end);
double sim_comp_stalled_frac(const sim_component *c, sim_time end);
double sim_comp_idle_frac(const sim_component *c, sim_time end);
/* Reset accounting to the start of a new window (a frame) at `now`, keeping the
** current state. */
void sim_comp_reset(sim_component *c, sim_time now);

#endif
