/*
** chips/chip2d.h -- the VISUALIZE-48XP's 2D chip (paper s5: accelerates 2D data,
** typically X11 primitives). Timing only, minimal: a rectangle fill (e.g. a clear)
** or a screen-to-screen blit of N pixels costs
**     command_cycles + ceil(N / fill_pixels_per_cycle)     (fill)
**     command_cycles + N * blit_cycles_per_pixel           (blit)
** The pixels then go, through the concentrator, to the rasterizers.
*/
#ifndef CHIPS_CHIP2D_H
#define CHIPS_CHIP2D_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sim/component.h"
#include "sim/config.h"
#include "sim/model.h"

typedef enum { CHIP2D_FILL = 0, CHIP2D_BLIT = 1 } chip2d_op;

/* The [chip2d] section. */
typedef struct chip2d_params {
    uint64_t clock_hz;
    uint64_t command_cycles;
    uint64_t fill_pixels_per_cycle;
    uint64_t blit_cycles_per_pixel;
    uint64_t queue_depth;           /* input FIFO, in commands */
} chip2d_params;

extern const cfg_section chip2d_section;
/* The stage as a model (sim/model.h); the geometry path owns its instances. */
extern const sim_model chip2d_model;

void chip2d_params_default(chip2d_params *p);
bool chip2d_params_check(const chip2d_params *p, char *err, size_t errlen);

typedef struct chip2d {
    chip2d_params p;
    sim_component comp;
    uint64_t      commands, pixels, cycles;
} chip2d;

void     chip2d_init(chip2d *c, const chip2d_params *p, const char *name);
/* Cycles for op over `pixels` pixels; 0 for an unknown op. */
uint64_t chip2d_cycles(const chip2d_params *p, chip2d_op op, uint64_t pixels);
uint64_t chip2d_charge(chip2d *c, chip2d_op op, uint64_t pixels);
void     chip2d_reset(chip2d *c, sim_time now);

#endif
