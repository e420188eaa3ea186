/*
** chips/chip2d.c -- timing model of the 2D chip (see chip2d.h).
*/
#include "chips/chip2d.h"

#include <stdio.h>
#include <string.h>

static const cfg_param chip2d_table[] = {
    { "clock", CFG_U64, CFG_UNIT_HZ, offsetof(chip2d_params, clock_hz), 100e6, 1e6, 1e9, NULL,
      "2D chip clock; assumption: the paper gives no chip clocks" },
    { "command_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(chip2d_params, command_cycles),
      32, 0, 1e6, NULL,
      "set-up per 2D command (rectangle decode, clipping); assumption" },
    { "fill_pixels_per_cycle", CFG_U64, CFG_UNIT_NONE, offsetof(chip2d_params, fill_pixels_per_cycle),
      4, 1, 1024, NULL,
      "pixels generated per cycle by a rectangle fill; assumption" },
    { "blit_cycles_per_pixel", CFG_U64, CFG_UNIT_CYCLES, offsetof(chip2d_params, blit_cycles_per_pixel),
      2, 1, 1000, NULL,
      "cycles per pixel of a screen-to-screen blit (read + write); assumption" },
    { "queue_depth", CFG_U64, CFG_UNIT_NONE, offsetof(chip2d_params, queue_depth), 2, 1, 1024, NULL,
      "input FIFO in commands; assumption" },
};

const cfg_section chip2d_section = {
    "chip2d", "the 2D chip: X11-style fills and blits",
    chip2d_table, sizeof chip2d_table / sizeof chip2d_table[0], sizeof(chip2d_params)
};

void chip2d_params_default(chip2d_params *p)
{
    cfg_section_defaults(&chip2d_section, p);
}

/* Parameters only here: the geometry path creates, resets and reports the stage. */
const sim_model chip2d_model = { "chip2d", &chip2d_section, NULL, NULL, NULL, NULL };

bool chip2d_params_check(const chip2d_params *p, char *err, size_t errlen)
{
    return sim_model_check(&chip2d_model, p, err, errlen);
}

void chip2d_init(chip2d *c, const chip2d_params *p, const char *name)
{
    memset(c, 0, sizeof *c);
    c->p = *p;
    sim_comp_init(&c->comp, name ? name : "chip2d", "chip2d", p->clock_hz);
}

uint64_t chip2d_cycles(const chip2d_params *p, chip2d_op op, uint64_t pixels)
{
    switch (op) {
    case CHIP2D_FILL:
        return p->command_cycles + (pixels + p->fill_pixels_per_cycle - 1) / p->fill_pixels_per_cycle;
    case CHIP2D_BLIT:
        return p->command_cycles + pixels * p->blit_cycles_per_pixel;
    }
    return 0;
}

uint64_t chip2d_charge(chip2d *c, chip2d_op op, uint64_t pixels)
{
    uint64_t n = chip2d_cycles(&c->p, op, pixels);
    c->commands++;
    c->pixels += pixels;
    c->cycles += n;
    c->comp.work_items++;
    return n;
}

void chip2d_reset(chip2d *c, sim_time now)
{
    sim_comp_reset(&c->comp, now);
    c->comp.work_items = 0;
    c->commands = c->pixels = c->cycles = 0;
}
