/*
** chips/concentrator.h -- the VISUALIZE-48XP's concentrator chip (paper s5:
** combines the output streams of the lighting chips and of the 2D chip, converts
** floating point to fixed point, feeds the rasterizers). Timing only: commands are
** merged in their original order; each costs command_cycles + vertex_cycles per
** vertex (a 2D command has no vertices).
*/
#ifndef CHIPS_CONCENTRATOR_H
#define CHIPS_CONCENTRATOR_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sim/component.h"
#include "sim/config.h"
#include "sim/model.h"

/* The [concentrator] section. */
typedef struct concentrator_params {
    uint64_t clock_hz;
    uint64_t command_cycles;        /* per command merged */
    uint64_t vertex_cycles;         /* float->fixed conversion and forwarding, per vertex */
    uint64_t queue_depth;           /* FIFO per input stream, in commands */
} concentrator_params;

extern const cfg_section concentrator_section;
/* The stage as a model (sim/model.h); the geometry path owns its instances. */
extern const sim_model concentrator_model;

void concentrator_params_default(concentrator_params *p);
bool concentrator_params_check(const concentrator_params *p, char *err, size_t errlen);

typedef struct concentrator {
    concentrator_params p;
    sim_component       comp;
    uint64_t            commands, vertices, cycles;
} concentrator;

void     concentrator_init(concentrator *c, const concentrator_params *p, const char *name);
uint64_t concentrator_cycles(const concentrator_params *p, uint64_t vertices);
uint64_t concentrator_charge(concentrator *c, uint64_t vertices);
void     concentrator_reset(concentrator *c, sim_time now);

#endif
