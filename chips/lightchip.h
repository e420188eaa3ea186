/*
** chips/lightchip.h -- one of the VISUALIZE-48XP's four lighting chips (paper
** s5: geometric transformations, lighting, depth cueing and clipping, built on
** PA-RISC floating-point units). Timing only: a command (a strip, or a group of
** independent triangles) costs
**     strip_cycles * strips + vertices * (vertex_cycles + extra_light_cycles * (lights - 1))
** cycles, lights = enabled lights (at least 1 counted: the pipeline is fixed-length).
** The clock and costs are assumptions chosen to reproduce 3.9 M triangles/s for
** 50-pixel Gouraud z-buffered strips (paper s5), see docs/chips.md.
*/
#ifndef CHIPS_LIGHTCHIP_H
#define CHIPS_LIGHTCHIP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sim/component.h"
#include "sim/config.h"
#include "sim/model.h"

#define LIGHTCHIP_MAX 16

/* The [lightchip] section. */
typedef struct lightchip_params {
    uint64_t count;                 /* lighting chips (paper: 4) */
    uint64_t clock_hz;
    uint64_t vertex_cycles;         /* transform + one light + clip, per vertex */
    uint64_t extra_light_cycles;    /* per vertex per enabled light beyond the first */
    uint64_t strip_cycles;          /* per strip (per independent triangle) */
    uint64_t queue_depth;           /* input FIFO, in commands */
} lightchip_params;

extern const cfg_section lightchip_section;
/* The stage as a model (sim/model.h); the geometry path owns its instances. */
extern const sim_model lightchip_model;

void lightchip_params_default(lightchip_params *p);
bool lightchip_params_check(const lightchip_params *p, char *err, size_t errlen);

typedef struct lightchip {
    lightchip_params p;
    sim_component    comp;
    uint64_t         commands, strips, vertices, cycles;
} lightchip;

void     lightchip_init(lightchip *l, const lightchip_params *p, const char *name);
uint64_t lightchip_cycles(const lightchip_params *p, uint64_t strips, uint64_t vertices,
                          int lights);
uint64_t lightchip_charge(lightchip *l, uint64_t strips, uint64_t vertices, int lights);
void     lightchip_reset(lightchip *l, sim_time now);

#endif
