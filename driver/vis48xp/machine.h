/*
** driver/vis48xp/machine.h -- the simulated VISUALIZE-48XP with the volume board: every
** configuration section of the machine, the configuration built from the
** "vis48xp" defaults or an INI file plus overrides, and the board wiring
** (kernel, GSC bus, rasterizers, geometry path, texture chips, volume chipsets).
**
** The driver's own sections:
**   [host]   the PA-8000 host CPU: clock, interrupt latency and service costs;
**   [driver] the host driver's protocol: block edge, command sizes, the board's
**            command queue (lookahead), traversal, empty-block skipping;
**   [run]    what a run computes (run.image: the bit-true image, or timing only).
*/
#ifndef DRV_MACHINE_H
#define DRV_MACHINE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "api/vx_backend.h"
#include "bus/gsc.h"
#include "chips/geometry.h"
#include "chips/lutmem.h"
#include "chips/rasterizer.h"
#include "chips/texchip.h"
#include "chips/volchip_datapath.h"
#include "chips/volchip.h"
#include "sim/config.h"
#include "sim/event.h"
#include "sim/model.h"
#include "sim/stats.h"

/* [host] */
typedef struct drv_host_params {
    uint64_t clock_hz;              /* host CPU */
    uint64_t irq_latency_ps;        /* interrupt raised -> handler runs */
    uint64_t irq_service_ps;        /* handler cost per interrupt */
    uint64_t irq_block_ps;          /* handler cost per block programmed for DMA */
    uint64_t cmd_cycles;            /* CPU cycles to build one block command */
    uint64_t draw_cycles;           /* CPU cycles of per-draw setup (traversal, state) */
    double   scan_voxels_per_s;     /* empty-block scan rate (0: free) */
} drv_host_params;

/* [driver] */
typedef struct drv_driver_params {
    uint64_t block;                 /* block edge, voxels */
    uint64_t cmd_bytes;             /* PIO bytes per block command */
    uint64_t state_bytes;           /* PIO bytes of state per volume draw */
    uint64_t fifo_commands;         /* board command queue: the residency lookahead */
    uint64_t cmd_batch;             /* commands per PIO burst */
    int      traversal;             /* drv_trav_policy */
    bool     empty_skip;            /* use the empty-block list */
    uint64_t empty_lists;           /* empty-block lists cached */
    bool     frustum_cull;          /* skip blocks outside the view frustum (culling.h) */
    bool     depth_cull;            /* skip blocks behind the geometry's depth (culling.h) */
    uint64_t host_page_bytes;       /* alignment of blocks in host memory (DMA addresses) */
    bool     pipeline;              /* calls return when the host is free, not the board */
} drv_driver_params;

/* [run] */
/* How a run finds each frame's timing (run.fidelity; docs/fidelity.md). */
typedef enum {
    DRV_FID_DETAILED = 0,           /* every ray walked: the yardstick */
    DRV_FID_BLOCK    = 1,           /* per-block closed-form work, the same event simulation */
    DRV_FID_ANALYTIC = 2,           /* no event simulation: demand over capacity per resource */
    DRV_FID_SAMPLED  = 3            /* detailed on a sample of frames, block on the others */
} drv_fidelity;
#define DRV_FID_CHOICES "detailed|block|analytic|sampled"
/* How run.fidelity=sampled picks its frames (run.sampling). */
typedef enum { DRV_SAMPLING_SYSTEMATIC = 0, DRV_SAMPLING_RANDOM = 1 } drv_sampling;
#define DRV_SAMPLING_CHOICES "systematic|random"

typedef struct drv_run_params {
    bool     image;                 /* compute the bit-true image */
    uint64_t frame_history;         /* closed frames' reports kept (0: all) */
    uint64_t threads;               /* datapath host threads (0: the cores) */
    int      fidelity;              /* drv_fidelity */
    double   sample_fraction;       /* sampled: share of frames run detailed, (0, 1] */
    int      sampling;              /* drv_sampling */
    uint64_t sample_seed;           /* sampled: which frames (the offset, or the draw) */
    double   confidence;            /* sampled: level of the reported interval, (0, 1) */
} drv_run_params;

/* The level's name ("detailed", ...). */
const char *drv_fidelity_name(int fidelity);

extern const cfg_section drv_host_section;     /* defined with the host model, cmdstream.c */
extern const cfg_section drv_driver_section;
extern const cfg_section drv_run_section;
/* The driver's protocol, the run's mode and the datapath's bit widths as models
** (sim/model.h): parameters only. */
extern const sim_model drv_driver_model;
extern const sim_model drv_run_model;
extern const sim_model drv_precision_model;

/* Every section of the machine, in INI order (bus, chips, precision, host,
** driver, run): a constant table. *n gets the count. */
const cfg_section *const *drv_machine_sections(size_t *n);

/* The configuration: the tables' defaults, then the INI text base (a built-in
** variant such as gsc1x's; may be NULL), then the INI file ini_path (may be NULL),
** then each "section.key=value" of settings (NULL-terminated, may be NULL). NULL
** with the file/line/key in err on any error. */
cfg *drv_machine_config(const char *base, const char *ini_path, const char *const *settings,
                        char *err, size_t errlen);

struct drv_stream;

typedef struct drv_machine {
    cfg               *cfg;         /* owned */
    sim_kernel        *k;
    gsc_bus           *bus;
    raster_array      *raster;
    geom_path         *geom;
    volchip           *vol;         /* hooks set by the command stream */
    texchip           *tex;         /* created for the block size in use (drv_machine_texchip) */
    struct drv_stream *stream;      /* the host CPU's command stream (drv_stream_create sets it) */
    uint64_t           tex_block_bytes;
    gsc_params         bus_p;
    raster_params      raster_p;
    texchip_params     tex_p;
    volchip_params     vol_p;
    lutmem_params      lut_p;
    dp_precision       prec;
    drv_host_params    host;
    drv_driver_params  drv;
    drv_run_params     run;
} drv_machine;

/* One model of the machine (sim/model.h) and where the machine keeps it. */
#define DRV_NO_PARAMS   ((size_t)-1)
#define DRV_NO_INSTANCE ((size_t)-1)
typedef struct drv_model_slot {
    const sim_model *model;
    size_t           params;        /* offset of its params struct in drv_machine, or
                                       DRV_NO_PARAMS (the geometry stages: their path keeps them) */
    size_t           instance;      /* offset of its instance pointer in drv_machine, or
                                       DRV_NO_INSTANCE: parameters only */
    int              rank;          /* place in the bottleneck's tie order, 1 first; 0: none */
} drv_model_slot;

/* The machine's models, a constant table in report order (the order of their
** keys in a frame's statistics). Every section of drv_machine_sections belongs to
** exactly one of them. *n gets the count. */
const drv_model_slot *drv_machine_models(size_t *n);
/* A slot's instance in m: NULL for a parameters-only model or a part not created
** yet (the texture chips before the first volume draw, the stream before the driver
** makes it). */
void *drv_machine_instance(const drv_machine *m, const drv_model_slot *slot);
/* A new measurement window at now for every model that exists. */
void  drv_machine_reset(drv_machine *m, sim_time now);

/* Wire the board for configuration c (taken over: destroyed with the machine,
** also on failure): every model's parameters are filled and checked first
** (sim_model_check: the table's ranges, then the model's relations). NULL with
** the reason in err. */
drv_machine *drv_machine_create(cfg *c, char *err, size_t errlen);
void         drv_machine_destroy(drv_machine *m);
/* The texture chips for blocks of block_bytes, re-created (cache flushed) when the
** slot size changes. NULL with the reason in err. */
texchip     *drv_machine_texchip(drv_machine *m, uint64_t block_bytes, char *err, size_t errlen);

/* The board driver's frames and statistics reach programs through the public
** counters (vxGetCounter..., docs/api.md); these are for tests that read the
** models directly. NULL / false for a backend that is not the board driver. */
bool         drv_is_backend(const vx_backend *b);
/* The wired machine (tests and tools that read models directly). */
drv_machine *drv_backend_machine(vx_backend *b);

#endif
