/*
** chips/rasterizer.h -- timing model of the VISUALIZE-48XP's rasterizer chips
** (paper s5: 10 chips, scan conversion + frame-buffer control, screen-space
** parallel, unified frame buffer). Transaction level: a producer submits one
** batch of work as per-chip counts (pixels, fragments or cleared pixels, plus
** triangle setups); every chip works through its own FIFO of batches, so the
** busiest chip of a batch decides when the batch is done (imbalance).
**
** Screen-space interleave: chip = (x + y_step*y) mod chips. With y_step coprime
** to chips, every run of `chips` pixels along a row or a column hits every chip.
**
** Per-chip cost of one batch, in the chips' clock:
**     counts[c] * op_cycles  (+ prims[c] * setup_cycles with raster_submit_prims)
** where op_cycles is pixel_cycles (RASTER_OP_PIXEL), frag_cycles (BLEND_FRAG),
** or 1/clear_pixels_per_cycle (CLEAR, rounded up per batch).
**
** Back-pressure: each chip's input queue holds queue_depth batches (the one in
** service included). A submission that would put a batch on a full chip queue is
** refused as a whole (nothing queued); raster_on_space() wakes the producer.
** The model schedules ONE kernel event per accepted batch (its completion), and
** one per wake-up; chip busy/idle accounting is derived from the FIFO times.
**
** In-order input: the rasterizers take one command stream, in API order (a clear
** must not finish after the next frame's fragments, nor a draw's fragments pass
** the clear before them). Every work item that reaches them (a clear, a triangle
** batch, a volume draw) takes a ticket when it is issued; a batch is accepted
** only from the item whose turn it is: the oldest ticket not yet closed. The
** item's producer closes its ticket after its last batch (or at once if it has
** none); later producers wait for their turn (raster_on_turn). Ticket 0 is
** unordered (tests of one producer alone).
*/
#ifndef CHIPS_RASTERIZER_H
#define CHIPS_RASTERIZER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sim/component.h"
#include "sim/config.h"
#include "sim/model.h"
#include "sim/event.h"
#include "sim/stats.h"

typedef enum {
    RASTER_OP_PIXEL = 0,        /* Gouraud-shaded, z-buffered pixel (geometry, blits) */
    RASTER_OP_BLEND_FRAG = 1,   /* volume fragment: z test + blend (read-modify-write) */
    RASTER_OP_CLEAR = 2         /* pixel cleared (colour + z, SGRAM block fill) */
} raster_op;
#define RASTER_NOPS 3

#define RASTER_MAX_CHIPS 64

/* The [raster] section; see raster_section for units, ranges and sources. */
typedef struct raster_params {
    uint64_t chips;                 /* number of rasterizer chips (paper: 10) */
    uint64_t clock_hz;              /* chip clock */
    uint64_t y_step;                /* interleave: chip = (x + y_step*y) mod chips */
    uint64_t pixel_cycles;          /* per Gouraud z-buffered pixel */
    uint64_t frag_cycles;           /* per blended volume fragment */
    uint64_t clear_pixels_per_cycle;/* pixels cleared per cycle */
    uint64_t setup_cycles;          /* per triangle, on each chip the triangle touches */
    uint64_t queue_depth;           /* batches per chip input queue, in service included */
} raster_params;

extern const cfg_section raster_section;
/* The rasterizer chips as a model (sim/model.h); its report adds the chips'
** fractions over the machine's window. */
extern const sim_model raster_model;

void raster_params_default(raster_params *p);
/* Ranges and relations (y_step coprime to chips is NOT required, only reported
** by the imbalance figure); false with a message naming the key. */
bool raster_params_check(const raster_params *p, char *err, size_t errlen);

typedef struct raster_array raster_array;

/* An array of p->chips chips named "raster0".. on kernel k. NULL (message in
** err) on bad parameters or out of memory. */
raster_array *raster_create(sim_kernel *k, const raster_params *p, char *err, size_t errlen);
/* Pending completion/wake events are cancelled: their handlers never run. */
void          raster_destroy(raster_array *r);
const raster_params *raster_get_params(const raster_array *r);

int  raster_nchips(const raster_array *r);
/* Chip owning pixel (x, y); any int (negative coordinates wrap mathematically). */
int  raster_chip_of(const raster_array *r, int x, int y);
/* Add to per_chip[0..nchips-1] the pixels of rectangle [x, x+w) x [y, y+h)
** (w or h <= 0: nothing). Returns the total. O(h * chips). */
uint64_t raster_count_rect(const raster_array *r, int x, int y, int w, int h,
                           uint32_t *per_chip);

/* Submit one batch: per_chip_counts[c] (nchips entries) units of op for chip c.
** done(k, ctx, arg) (may be NULL) runs, as its own event, when every chip has
** finished its part (at once, as an event at now, when all counts are 0).
** false = refused: either no room (a touched chip's queue is full: wait with
** raster_on_space and retry) or bad input (raster_error() is then non-empty,
** and retrying will not help). */
bool raster_submit(raster_array *r, raster_op op, const uint32_t *per_chip_counts,
                   sim_handler done, void *ctx, uint64_t arg);
/* Same, plus per_chip_prims[c] triangle setups on chip c (NULL = none): a chip
** with prims but no pixels is still touched and charged. Used by geometry. */
bool raster_submit_prims(raster_array *r, raster_op op, const uint32_t *per_chip_counts,
                         const uint32_t *per_chip_prims, sim_handler done, void *ctx,
                         uint64_t arg);
/* One-shot wake-up: fn(k, ctx, 0) runs as an event once a slot frees on a chip
** whose queue is full (immediately, at now, if none is full). Registering the
** same (fn, ctx) again while it is pending does nothing. Several producers may
** wait at once; each is woken and retries. */
bool raster_on_space(raster_array *r, sim_handler fn, void *ctx);
/* In-order input (above). raster_ticket: the next ticket (1, 2, ...), in the order
** items are issued; false when out of memory (raster_error says so).
** raster_ticket_close: item t has submitted its last batch (closing one twice, or
** an unknown one, is ignored). raster_turn: may t submit now (t is the oldest
** open ticket, or 0)? raster_on_turn: one-shot wake-up fn(k, ctx, 0), as an event,
** the next time the turn moves on (the waiter checks raster_turn again);
** registering the same (fn, ctx) twice while pending does nothing. */
bool     raster_ticket(raster_array *r, uint64_t *out);
void     raster_ticket_close(raster_array *r, uint64_t t);
bool     raster_turn(const raster_array *r, uint64_t t);
bool     raster_on_turn(raster_array *r, sim_handler fn, void *ctx);
/* raster_submit_prims for item `ticket`: refused (counted in raster.refused_order,
** nothing queued, raster_error "") when it is not the item's turn. */
bool     raster_submit_ordered(raster_array *r, uint64_t ticket, raster_op op,
                               const uint32_t *per_chip_counts, const uint32_t *per_chip_prims,
                               sim_handler done, void *ctx, uint64_t arg);

/* "" or why the last refused/failed call failed. */
const char *raster_error(const raster_array *r);

/* Observation. */
size_t   raster_queued(raster_array *r, int chip);     /* batches in chip's queue at now */
sim_time raster_busy_until(const raster_array *r);     /* when every queued batch is done */
size_t   raster_outstanding(const raster_array *r);    /* accepted batches not yet done */
uint64_t raster_chip_cycles(const raster_array *r, int chip);  /* work charged since reset */
/* The chip's component with accounting brought up to `end` (a copy: does not
** change the array). NULL for a bad index. */
bool     raster_component_at(const raster_array *r, int chip, sim_time end, sim_component *out);

/* Figures over [last reset, end]: chips.raster<i>.{busy_frac,stalled_frac,
** idle_frac,work_items} and raster.{imbalance (max chip work / mean chip work,
** 1 when idle), busy_frac_max, busy_frac_mean, pixels, fragments, clear_pixels,
** setups, batches, refused, queue_depth}. Does not change the array. */
void raster_report(raster_array *r, stats *s, sim_time end);
/* New measurement window at now (queued work and its timing are kept). */
void raster_reset(raster_array *r, sim_time now);

#endif
