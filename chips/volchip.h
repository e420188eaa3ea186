/*
** chips/volchip.h -- timing of the proposed volume chipsets (paper s5: processes
** blocks, scales linearly with chip count, >= 200 M voxels/s per chipset, needs a
** block's 26 neighbours, emits fragments to the rasterizers or composites into an
** accumulation buffer). Transaction level, one kernel event per block.
**
** Blocks are dealt round robin, in traversal order, to `chipsets` chipsets; each
** works through its own queue in order. A block starts once it is in the command
** queue, its neighbourhood is resident (the driver's ready hook) and, on the
** rasterizer path, the rasterizers accept its fragment batch (else: stalled on
** back-pressure). It then takes
**     busy = setup + max(ceil(voxels / voxels_per_clock), ceil(samples / samples_per_clock),
**                        compressed ? ceil(voxels / decode_voxels_per_clock) : 0)
** clocks (setup is hidden behind the previous block when setup_overlap is on and
** the chipset runs back to back), and it streams block + halo out of texture RAM;
** if the RAM is slower than the datapath the chipset is stalled for the rest.
**
** Accumulation path: samples composite into a buffer beside the chipsets; a
** block's "fragments" are then the final pixels of the rays that end in it (the
** functional model counts them there), read out at accum_pixels_per_clock (a
** fourth term of the max above) and blended by the rasterizers: far less
** frame-buffer traffic, but no correct mixing with geometry (docs/chips.md).
*/
#ifndef CHIPS_VOLCHIP_H
#define CHIPS_VOLCHIP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "chips/rasterizer.h"
#include "chips/texchip.h"
#include "sim/component.h"
#include "sim/config.h"
#include "sim/model.h"
#include "sim/event.h"
#include "sim/stats.h"

#define VOLCHIP_MAX_CHIPSETS 64

typedef enum { VOLCHIP_PATH_RASTERIZER = 0, VOLCHIP_PATH_ACCUMULATION = 1 } volchip_path;

/* The [volchip] section. */
typedef struct volchip_params {
    uint64_t chipsets;
    uint64_t clock_hz;
    uint64_t voxels_per_clock;      /* classification + shading pipes */
    uint64_t samples_per_clock;     /* interpolation + fragment pipes */
    uint64_t decode_voxels_per_clock;
    uint64_t setup_cycles;          /* per block */
    bool     setup_overlap;         /* setup pipelined behind the previous block */
    uint64_t halo_voxels;           /* neighbour voxels read around a block, per side */
    int      fragment_path;         /* volchip_path */
    uint64_t accum_pixels_per_clock;  /* accumulation buffer read-out */
} volchip_params;

extern const cfg_section volchip_section;

/* The volume chipsets as a model (sim/model.h). */
extern const sim_model volchip_model;

void volchip_params_default(volchip_params *p);
/* The table's ranges; false with a message naming "volchip.key". */
bool volchip_params_check(const volchip_params *p, char *err, size_t errlen);
/* Sustained voxels/s of one chipset on back-to-back blocks of block_voxels
** (samples <= voxels), from the parameters alone. */
double volchip_peak_voxels_per_s(const volchip_params *p, uint64_t block_voxels);

/* One block of work. frags: per rasterizer chip fragment counts (nchips of the
** raster array; accumulation path: final pixels), borrowed until the job's
** finished hook ran; NULL = none. */
typedef struct volchip_job {
    void           *ref;            /* the driver's command */
    int             block;
    uint64_t        voxels, samples, fragments;
    uint64_t        read_bytes;     /* block + halo out of texture RAM */
    bool            compressed;
    const uint32_t *frags;
    uint64_t        ticket;         /* its draw's place in the rasterizers' input order
                                    ** (raster_ticket; 0 = unordered) */
} volchip_job;

/* The driver's side. ready: may the job start (neighbourhood resident)? started:
** it left the command queue. finished: its datapath work is done (unpin).
** frags_done: the rasterizers have blended its fragments (called once for every
** job with fragments > 0, before or after finished; at once if there is no
** rasterizer or no per-chip counts). */
typedef struct volchip_hooks {
    void *ctx;
    bool (*ready)(void *ctx, const volchip_job *j);
    void (*started)(void *ctx, const volchip_job *j);
    void (*finished)(void *ctx, const volchip_job *j);
    void (*frags_done)(void *ctx, void *ref);
} volchip_hooks;

typedef struct volchip volchip;

/* Chipsets named "volchip0".. ; tex (RAM reads, may be NULL: no RAM cost) and r
** (fragments, may be NULL: fragments dropped) are borrowed. */
/* Each chipset's classification-LUT memory (chips/lutmem.h): one lookup per voxel
** classified; a block takes at least its lookup time. NULL: lookups are free. */
struct lutmem_params;
void volchip_set_lutmem(volchip *v, const struct lutmem_params *lp);

volchip *volchip_create(sim_kernel *k, const volchip_params *p, texchip *tex,
                        raster_array *r, const volchip_hooks *hooks, char *err, size_t errlen);
void     volchip_destroy(volchip *v);
const volchip_params *volchip_get_params(const volchip *v);
void     volchip_set_texchip(volchip *v, texchip *tex);
void     volchip_set_hooks(volchip *v, const volchip_hooks *hooks);

/* Queue a job on the next chipset, round robin over the command stream (copied).
** False when out of memory. */
bool volchip_assign(volchip *v, const volchip_job *j);
/* Something changed (data arrived, a command entered the queue): start what can. */
void volchip_kick(volchip *v);
/* Jobs assigned and not finished, and raster batches not yet done. */
size_t volchip_pending(const volchip *v);

/* Counters since the last reset. */
typedef struct volchip_counts {
    uint64_t blocks, voxels, samples, fragments;
    uint64_t busy_cycles;
    uint64_t jobs_started, lut_bound_jobs;  /* blocks started; of which LUT-memory bound */
    sim_time stall_data_ps, stall_raster_ps, stall_texram_ps;  /* summed over chipsets */
    sim_time stall_order_ps;        /* waiting for earlier items' turn at the rasterizers */
    double   voxels_window;         /* finished jobs' voxels not credited to earlier windows */
    uint64_t decoded_voxels;        /* voxels of compressed blocks started */
    uint64_t setup_cycles;          /* block set-up clocks charged (not hidden) */
    uint64_t accum_pixels;          /* accumulation path: pixels read out, blocks started */
} volchip_counts;
volchip_counts volchip_get_counts(const volchip *v);

/* Chipset i's accounting brought up to `end` (a copy); false for a bad index. */
bool   volchip_component_at(const volchip *v, int i, sim_time end, sim_component *out);
/* chips.volchip<i>.{busy_frac,stalled_frac,idle_frac,work_items} and volchip.{blocks,
** voxels,samples,fragments,stall_data_frac,stall_raster_frac,
** stall_texram_frac,busy_frac_max,busy_frac_mean} over [last reset, end]. */
void   volchip_report(const volchip *v, stats *s, sim_time end);
double volchip_busy_frac_max(const volchip *v, sim_time end);
void   volchip_reset(volchip *v, sim_time now);

#endif
