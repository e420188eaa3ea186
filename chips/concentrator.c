/*
** chips/concentrator.c -- timing model of the concentrator chip (see concentrator.h).
*/
#include "chips/concentrator.h"

#include <stdio.h>
#include <string.h>

static const cfg_param concentrator_table[] = {
    { "clock", CFG_U64, CFG_UNIT_HZ, offsetof(concentrator_params, clock_hz), 100e6, 1e6, 1e9, NULL,
      "concentrator clock; assumption: the paper gives no chip clocks" },
    { "command_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(concentrator_params, command_cycles),
      16, 0, 1e6, NULL,
      "per command merged into the output stream; assumption" },
    { "vertex_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(concentrator_params, vertex_cycles),
      8, 0, 1e6, NULL,
      "float-to-fixed conversion and forwarding per vertex (paper s5); cost is an assumption" },
    { "queue_depth", CFG_U64, CFG_UNIT_NONE, offsetof(concentrator_params, queue_depth),
      2, 1, 1024, NULL,
      "FIFO per input stream (each lighting chip, the 2D chip), in commands; assumption" },
};

const cfg_section concentrator_section = {
    "concentrator", "the concentrator chip: merges the lighting and 2D streams in order, float to fixed",
    concentrator_table, sizeof concentrator_table / sizeof concentrator_table[0],
    sizeof(concentrator_params)
};

void concentrator_params_default(concentrator_params *p)
{
    cfg_section_defaults(&concentrator_section, p);
}

/* Parameters only here: the geometry path creates, resets and reports the stage. */
const sim_model concentrator_model = { "concentrator", &concentrator_section, NULL, NULL, NULL, NULL };

bool concentrator_params_check(const concentrator_params *p, char *err, size_t errlen)
{
    return sim_model_check(&concentrator_model, p, err, errlen);
}

void concentrator_init(concentrator *c, const concentrator_params *p, const char *name)
{
    memset(c, 0, sizeof *c);
    c->p = *p;
    sim_comp_init(&c->comp, name ? name : "concentrator", "concentrator", p->clock_hz);
}

uint64_t concentrator_cycles(const concentrator_params *p, uint64_t vertices)
{
    return p->command_cycles + vertices * p->vertex_cycles;
}

uint64_t concentrator_charge(concentrator *c, uint64_t vertices)
{
    uint64_t n = concentrator_cycles(&c->p, vertices);
    c->commands++;
    c->vertices += vertices;
    c->cycles += n;
    c->comp.work_items++;
    return n;
}

void concentrator_reset(concentrator *c, sim_time now)
{
    sim_comp_reset(&c->comp, now);
    c->comp.work_items = 0;
    c->commands = c->vertices = c->cycles = 0;
}
