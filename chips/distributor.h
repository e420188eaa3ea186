/*
** chips/distributor.h -- the VISUALIZE-48XP's distributor chip (paper s5: "the
** gateway into the system. It decides where data goes, to the 2D stage or the
** lighting stage"). Timing only: it receives the host's DMA'd command stream and
** forwards each command to its stage, one 32-bit word per word_cycles, plus a
** fixed decode cost per command. It also owns the host-to-board vertex format
** (vertex_bytes) and the size of the work pieces it deals out (chunk_triangles).
*/
#ifndef CHIPS_DISTRIBUTOR_H
#define CHIPS_DISTRIBUTOR_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sim/component.h"
#include "sim/config.h"
#include "sim/model.h"

/* The [distributor] section; see distributor_section for sources. */
typedef struct distributor_params {
    uint64_t clock_hz;
    uint64_t command_cycles;        /* decode/route cost per command (one work piece) */
    uint64_t word_cycles;           /* per 32-bit word forwarded */
    uint64_t vertex_bytes;          /* host->board bytes per vertex */
    uint64_t command_bytes;         /* header bytes per command */
    uint64_t chunk_triangles;       /* most triangles per command dealt to one lighting chip */
    uint64_t queue_depth;           /* input FIFO, in commands (DMA'd but not yet routed) */
} distributor_params;

extern const cfg_section distributor_section;
/* The stage as a model (sim/model.h); the geometry path owns its instances. */
extern const sim_model distributor_model;

void distributor_params_default(distributor_params *p);
bool distributor_params_check(const distributor_params *p, char *err, size_t errlen);

/* The chip: parameters, activity, counters since the last reset. */
typedef struct distributor {
    distributor_params p;
    sim_component      comp;
    uint64_t           commands, words, cycles;
} distributor;

void     distributor_init(distributor *d, const distributor_params *p, const char *name);
/* Cycles to route one command of `bytes` bytes (header included). */
uint64_t distributor_cycles(const distributor_params *p, uint64_t bytes);
/* Charge one command: counts it and returns its cycles. */
uint64_t distributor_charge(distributor *d, uint64_t bytes);
/* Bytes the host sends for a command carrying `vertices` vertices. */
uint64_t distributor_command_bytes(const distributor_params *p, uint64_t vertices);
void     distributor_reset(distributor *d, sim_time now);

#endif
