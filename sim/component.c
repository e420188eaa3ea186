/*
** sim/component.c -- busy/stalled/idle accounting shared by every model.
** A component is in one activity at a time; each change adds the time spent in
** the old one, so the books cost nothing per cycle. Idle is what is left over.
*/
#include "sim/component.h"

#include <stdio.h>
#include <string.h>

void sim_comp_init(sim_component *c, const char *name, const char *kind, uint64_t hz)
{
    if (!c) return;
    memset(c, 0, sizeof *c);
    /* Longer names are cut to fit (47 characters). */
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->kind = kind ? kind : "";
    sim_clock_init(&c->clock, c->kind, hz);
    c->state = SIM_IDLE;
}

/* Add [since, now) to the current activity. A `now` before `since` adds
** nothing: time never runs backwards for the books. */
static void comp_accumulate(sim_component *c, sim_time now)
{
    if (now <= c->since) return;
    sim_time d = now - c->since;
    if (c->state == SIM_BUSY) c->busy_ps += d;
    else if (c->state == SIM_STALLED) c->stalled_ps += d;
    c->since = now;
}

void sim_comp_state(sim_component *c, sim_time now, sim_activity s)
{
    if (!c) return;
    comp_accumulate(c, now);
    c->state = s;
}

void sim_comp_finish(sim_component *c, sim_time end)
{
    if (!c) return;
    comp_accumulate(c, end);
}

/* The open interval [since, end) counts too, so the fractions are right even
** if sim_comp_finish was not called first. */
static double comp_frac(const sim_component *c, sim_time end, sim_activity which)
{
    if (!c || end <= c->start) return 0.0;
    sim_time v = which == SIM_BUSY ? c->busy_ps : c->stalled_ps;
    if (c->state == which && end > c->since) v += end - c->since;
    return (double)v / (double)(end - c->start);
}

double sim_comp_busy_frac(const sim_component *c, sim_time end)
{
    return comp_frac(c, end, SIM_BUSY);
}

double sim_comp_stalled_frac(const sim_component *c, sim_time end)
{
    return comp_frac(c, end, SIM_STALLED);
}

double sim_comp_idle_frac(const sim_component *c, sim_time end)
{
    if (!c) return 0.0;
    return 1.0 - sim_comp_busy_frac(c, end) - sim_comp_stalled_frac(c, end);
}

void sim_comp_reset(sim_component *c, sim_time now)
{
    if (!c) return;
    c->busy_ps = 0;
    c->stalled_ps = 0;
    c->work_items = 0;
    c->since = now;
    c->start = now;
}
