/*
** chips/lightchip.c -- timing model of a lighting chip (see lightchip.h).
*/
#include "chips/lightchip.h"

#include <stdio.h>
#include <string.h>

static const cfg_param lightchip_table[] = {
    { "count", CFG_U64, CFG_UNIT_NONE, offsetof(lightchip_params, count), 4, 1, LIGHTCHIP_MAX, NULL,
      "number of lighting chips; paper s5: four lighting chips" },
    { "clock", CFG_U64, CFG_UNIT_HZ, offsetof(lightchip_params, clock_hz), 100e6, 1e6, 1e9, NULL,
      "lighting chip clock; assumption: chosen to reproduce 3.9 M tri/s (paper s5)" },
    { "vertex_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(lightchip_params, vertex_cycles),
      100, 1, 1e6, NULL,
      "transform + one light + clip per vertex; assumption: chosen to reproduce 3.9 M tri/s (paper s5)" },
    { "extra_light_cycles", CFG_U64, CFG_UNIT_CYCLES,
      offsetof(lightchip_params, extra_light_cycles), 30, 0, 1e6, NULL,
      "per vertex for each enabled light beyond the first; assumption" },
    { "strip_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(lightchip_params, strip_cycles),
      50, 0, 1e6, NULL,
      "per strip (or independent triangle) set-up; assumption: chosen to reproduce 3.9 M tri/s (paper s5)" },
    { "queue_depth", CFG_U64, CFG_UNIT_NONE, offsetof(lightchip_params, queue_depth), 2, 1, 1024, NULL,
      "input FIFO of each lighting chip, in commands; assumption" },
};

const cfg_section lightchip_section = {
    "lightchip", "the lighting (geometry) chips: transform, lighting, clipping per vertex",
    lightchip_table, sizeof lightchip_table / sizeof lightchip_table[0],
    sizeof(lightchip_params)
};

void lightchip_params_default(lightchip_params *p)
{
    cfg_section_defaults(&lightchip_section, p);
}

/* Parameters only here: the geometry path creates, resets and reports the stage. */
const sim_model lightchip_model = { "lightchip", &lightchip_section, NULL, NULL, NULL, NULL };

bool lightchip_params_check(const lightchip_params *p, char *err, size_t errlen)
{
    return sim_model_check(&lightchip_model, p, err, errlen);
}

void lightchip_init(lightchip *l, const lightchip_params *p, const char *name)
{
    memset(l, 0, sizeof *l);
    l->p = *p;
    sim_comp_init(&l->comp, name ? name : "light0", "lighting_chip", p->clock_hz);
}

uint64_t lightchip_cycles(const lightchip_params *p, uint64_t strips, uint64_t vertices,
                          int lights)
{
    /* The pipeline is fixed-length: no light (lighting off) costs as much as one. */
    uint64_t extra = lights > 1 ? (uint64_t)(lights - 1) * p->extra_light_cycles : 0;
    return p->strip_cycles * strips + vertices * (p->vertex_cycles + extra);
}

uint64_t lightchip_charge(lightchip *l, uint64_t strips, uint64_t vertices, int lights)
{
    uint64_t c = lightchip_cycles(&l->p, strips, vertices, lights);
    l->commands++;
    l->strips += strips;
    l->vertices += vertices;
    l->cycles += c;
    l->comp.work_items++;
    return c;
}

void lightchip_reset(lightchip *l, sim_time now)
{
    sim_comp_reset(&l->comp, now);
    l->comp.work_items = 0;
    l->commands = l->strips = l->vertices = l->cycles = 0;
}
