/*
** sim/model.h -- the model contract, in the style of gem5's SimObjects: every
** simulated part (the bus, each chip, the host CPU, a memory, a set of bit widths)
** is described by one constant sim_model that names it, names the configuration
** section it owns, checks the relations between its keys, and, for a part that
** exists at run time, resets its measurement window, reports its figures and says
** how busy it was and why. A machine lists its models in one table and iterates
** over it (its driver's machine.c); nothing outside a model's own files names
** its statistics.
*/
#ifndef SIM_MODEL_H
#define SIM_MODEL_H

#include <stdbool.h>
#include <stddef.h>

#include "sim/config.h"
#include "sim/event.h"
#include "sim/stats.h"

/* How busy a model was over a window, and why, in words. */
typedef struct sim_util {
    double busy;            /* fraction of the window, in [0, 1] */
    char   cause[160];      /* the resource and its cause, e.g. "GSC-2X bus (DMA of cache misses)" */
} sim_util;

typedef struct sim_model {
    const char        *name;        /* the model, e.g. "bus", "texchip" */
    /* The parameters it owns (its INI section); NULL for a model whose parts own
    ** theirs (the geometry path: its stages). */
    const cfg_section *section;
    /* Relations between keys that the per-key ranges of the table cannot express
    ** (a size a multiple of another, a power of two); NULL: none. Called only on
    ** params inside their ranges (so it may divide by a key whose minimum is 1).
    ** The message names "section.key". */
    bool (*relations)(const void *params, char *err, size_t errlen);
    /* Operations on an instance; all NULL for a model that is parameters only
    ** (a memory or a set of widths another model charges, the driver's protocol).
    ** inst may be NULL in report and utilization for a part the machine creates
    ** lazily (the texture chips before the first volume draw): they then report
    ** an idle part. */
    void (*reset)(void *inst, sim_time now);                    /* new window at now */
    void (*report)(void *inst, stats *s, sim_time t0, sim_time end);    /* window [t0, end] */
    /* Busy fraction over the window and its cause, read from the figures already
    ** in s (the machine's whole report, so a cause may weigh another model's). */
    void (*utilization)(const void *inst, const stats *s, sim_util *out);
} sim_model;

/* The one check of a params struct: its section's table (ranges, finite reals,
** enum indices: cfg_section_check), then the model's relations. True for a model
** without a section. */
bool sim_model_check(const sim_model *m, const void *params, char *err, size_t errlen);

/* A figure another model reported, 0 when absent (for utilization functions). */
double sim_model_stat(const stats *s, const char *name);

#endif
