/*
** chips/distributor.c -- timing model of the distributor chip (see distributor.h).
*/
#include "chips/distributor.h"

#include <stdio.h>
#include <string.h>

static const cfg_param distributor_table[] = {
    { "clock", CFG_U64, CFG_UNIT_HZ, offsetof(distributor_params, clock_hz), 100e6, 1e6, 1e9, NULL,
      "distributor clock; assumption: the paper gives no chip clocks, same as the lighting chips" },
    { "command_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(distributor_params, command_cycles),
      16, 0, 1e6, NULL,
      "decode and routing cost per command; assumption" },
    { "word_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(distributor_params, word_cycles),
      1, 0, 1000, NULL,
      "cycles per 32-bit word forwarded; assumption: one word per clock" },
    { "vertex_bytes", CFG_U64, CFG_UNIT_BYTES, offsetof(distributor_params, vertex_bytes),
      40, 4, 1024, NULL,
      "host-to-board bytes per vertex; assumption: float32 position 12 + normal 12 + RGBA colour 16" },
    { "command_bytes", CFG_U64, CFG_UNIT_BYTES, offsetof(distributor_params, command_bytes),
      8, 0, 4096, NULL,
      "header bytes per command (strip or triangle group); assumption: one 64-bit header" },
    { "chunk_triangles", CFG_U64, CFG_UNIT_NONE, offsetof(distributor_params, chunk_triangles),
      256, 1, 65536, NULL,
      "most triangles per command dealt to one lighting chip (longer strips are cut); assumption" },
    { "queue_depth", CFG_U64, CFG_UNIT_NONE, offsetof(distributor_params, queue_depth),
      4, 1, 1024, NULL,
      "input FIFO in commands (DMA in flight included); assumption" },
};

const cfg_section distributor_section = {
    "distributor", "the distributor chip: gateway routing host commands to the 2D or lighting stage",
    distributor_table, sizeof distributor_table / sizeof distributor_table[0],
    sizeof(distributor_params)
};

void distributor_params_default(distributor_params *p)
{
    cfg_section_defaults(&distributor_section, p);
}

/* Parameters only here: the geometry path creates, resets and reports the stage. */
const sim_model distributor_model = { "distributor", &distributor_section, NULL, NULL, NULL, NULL };

bool distributor_params_check(const distributor_params *p, char *err, size_t errlen)
{
    return sim_model_check(&distributor_model, p, err, errlen);
}

void distributor_init(distributor *d, const distributor_params *p, const char *name)
{
    memset(d, 0, sizeof *d);
    d->p = *p;
    sim_comp_init(&d->comp, name ? name : "distributor", "distributor", p->clock_hz);
}

uint64_t distributor_cycles(const distributor_params *p, uint64_t bytes)
{
    return p->command_cycles + p->word_cycles * ((bytes + 3) / 4);
}

uint64_t distributor_charge(distributor *d, uint64_t bytes)
{
    uint64_t c = distributor_cycles(&d->p, bytes);
    d->commands++;
    d->words += (bytes + 3) / 4;
    d->cycles += c;
    d->comp.work_items++;
    return c;
}

uint64_t distributor_command_bytes(const distributor_params *p, uint64_t vertices)
{
    return p->command_bytes + vertices * p->vertex_bytes;
}

void distributor_reset(distributor *d, sim_time now)
{
    sim_comp_reset(&d->comp, now);
    d->comp.work_items = 0;
    d->commands = d->words = d->cycles = 0;
}
