/*
** driver/vis48xp/cmdstream.h -- the host side of volume draws, in simulated time:
** commands by PIO, data by DMA, cache-miss interrupts.
**
**   host CPU: per-draw setup (+ the empty-block scan when the classification is
**             new) -> state by PIO -> classification LUT by DMA (when changed;
**             the LUT memory is single-buffered, so the download waits until the
**             draws using the old LUT are done) -> block commands, built
**             (cmd_cycles each) and written by PIO in bursts of cmd_batch into the
**             board's command queue (fifo_commands deep: the host waits, stalled,
**             while it is full);
**   board:    each command entering the queue has its neighbourhood reserved in
**             the texture cache, in queue order (the lookahead); missing blocks
**             raise one interrupt per command;
**   host:     interrupts are taken one at a time, in order: irq_latency after the
**             previous one was serviced (or after it was raised), the handler runs
**             irq_service + irq_per_block per block (CPU busy, command writing
**             paused) and queues one DMA per missing block (the bus keeps them in
**             order behind each other);
**   board:    a DMA'd block is written through the texture chips' load port; a
**             volume chipset starts a command once the LUT and its whole
**             neighbourhood are resident (chips/volchip.h).
** A command leaves the queue when its chipset starts it, and unpins its blocks
** when it finishes. Draws follow each other through one command stream: the host
** may issue the next draw (and service its misses) while the board finishes the
** previous one, so a stream of frames keeps the bus busy.
*/
#ifndef DRV_CMDSTREAM_H
#define DRV_CMDSTREAM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "chips/texchip.h"
#include "driver/vis48xp/machine.h"
#include "sim/component.h"
#include "sim/stats.h"

#define DRV_MAX_NBR 27

struct drv_draw;

/* One block command. The caller fills the work fields; the stream keeps state. */
typedef struct drv_cmd {
    struct drv_draw *draw;
    int              block;
    int              nnbr;
    texchip_tag      nbr[DRV_MAX_NBR];  /* to be resident: the block and its neighbours */
    uint64_t         voxels, samples, fragments, read_bytes;
    bool             compressed;
    const uint32_t  *frags;             /* per rasterizer chip (the draw's copy) */
    /* stream state */
    bool             reserved, finished;
    int              nmiss;
    int              miss[DRV_MAX_NBR]; /* positions in nbr[] */
    int32_t          slot[DRV_MAX_NBR]; /* once reserved: the cache slot holding nbr[i] */
} drv_cmd;

/* A volume draw handed to the stream, which owns it from drv_stream_submit on. */
typedef struct drv_draw {
    drv_cmd         *cmds;              /* in traversal order */
    size_t           ncmds;
    uint32_t        *frags;             /* ncmds * nchips fragment counts (cmds point here) */
    int              nblocks;
    uint64_t        *dma_bytes;         /* per block of the volume: bytes moved on a miss */
    uint64_t        *host_addr;         /* per block: host address of its data */
    uint64_t         state_bytes;       /* PIO */
    uint64_t         lut_bytes;         /* DMA; 0 = the board already holds this LUT */
    sim_time         host_setup_ps;     /* CPU time before the first command */
    sim_time         host_scan_ps;      /* of which the empty-block scan (reported apart) */
    uint64_t         tag;               /* the caller's, given back on completion */
    uint64_t         ticket;            /* the rasterizers' input order (raster_ticket), or 0 */
    /* stream state */
    uint64_t         lut_version;
    size_t           written, nfinished, frags_pending;
    size_t           frags_unsent;      /* commands with fragments not yet accepted */
    bool             all_written;
    struct drv_draw *next;
    /* room in the arrays (a recycled draw may be larger than it is used) */
    size_t           cap_cmds, cap_frags, cap_blocks;
} drv_draw;

/* A draw with room for ncmds commands over a volume of nblocks blocks and nchips
** rasterizer chips, arrays zeroed; NULL when out of memory. */
drv_draw *drv_draw_alloc(size_t ncmds, int nblocks, int nchips);
void      drv_draw_free(drv_draw *d);

typedef struct drv_stream drv_stream;

drv_stream *drv_stream_create(drv_machine *m, char *err, size_t errlen);
void        drv_stream_destroy(drv_stream *s);
/* The same, reusing a completed draw of the stream when one is large enough (the
** arrays then hold old values: the caller fills what it uses). Draws of a frame
** are about the same size, so this saves allocating and faulting in ~0.5 MB a
** draw. NULL when out of memory. */
drv_draw *drv_stream_draw_alloc(drv_stream *s, size_t ncmds, int nblocks, int nchips);
/* A draw from drv_stream_draw_alloc that was not submitted (the analytic level's,
** one that failed): kept as the spare for the next, or freed. */
void      drv_stream_draw_recycle(drv_stream *s, drv_draw *d);
/* Called once per draw when its last fragment is blended (the draw is freed after). */
void        drv_stream_on_done(drv_stream *s, void (*fn)(void *ctx, uint64_t tag), void *ctx);

/* Queue draw d on texture chips t (the machine's) for the host to issue. d->ticket
** (the caller's, from raster_ticket) is closed once its last fragment batch is
** accepted, or at once when it has none. */
void drv_stream_submit(drv_stream *s, texchip *t, drv_draw *d);
/* Run the kernel until the host has issued every submitted draw (the board and
** the interrupts of the last commands may still be busy), or until nothing is
** left to do. */
void drv_stream_run_host(drv_stream *s);
/* Draws submitted and not yet complete. */
size_t drv_stream_in_flight(const drv_stream *s);
/* After the kernel ran dry: true if every draw completed and simulated time
** never overflowed. Else a message says why: the overflow (sim_overflow), with
** the settings not at their defaults, or what was left (a bug in the models:
** they stopped half way). */
bool drv_stream_check_idle(const drv_stream *s, char *err, size_t errlen);

/* Counters since the last reset. */
typedef struct drv_stream_counts {
    uint64_t draws, commands, interrupts, dma_blocks, dma_bytes, pio_bytes, lut_downloads;
    uint64_t irq_handlers;          /* handler runs: each services every miss raised by then */
    sim_time host_irq_ps, host_cmd_ps, host_setup_ps, host_scan_ps, host_wait_ps;
    sim_time irq_wait_ps, irq_wait_max_ps;  /* raised -> handler start */
    sim_time irq_exposed_ps;        /* a miss waited for its handler, host and DMA idle */
} drv_stream_counts;
drv_stream_counts drv_stream_get_counts(const drv_stream *s);

/* The host CPU's component ("host") brought up to end (a copy). */
void drv_stream_host_component(const drv_stream *s, sim_time end, sim_component *out);
/* host.* figures and chips.host.* over [last reset, end]. */
void drv_stream_report(const drv_stream *s, stats *st, sim_time end);
void drv_stream_reset(drv_stream *s, sim_time now);

/* The host CPU as a model (sim/model.h): section [host], instance a drv_stream
** (drv_stream_create registers it as its machine's `stream`). */
extern const sim_model drv_host_model;

#endif
