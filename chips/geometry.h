/*
** chips/geometry.h -- the VISUALIZE-48XP geometry path as a pipeline of timing
** models: host DMA over the GSC bus -> distributor -> 4 lighting chips (commands
** dealt round robin) or the 2D chip -> concentrator (merges in order) ->
** rasterizers (shared with the volume path). Each chip is a pipeline stage with a
** bounded input queue (sim/link.h) and a sim_component: it is busy while it
** works, stalled while its finished command cannot enter the next queue, idle
** otherwise; the slowest stage bounds the rate.
**
** Work unit: a command = one strip of at most distributor.chunk_triangles
** triangles (a longer strip is cut, repeating 2 vertices), or a group of at most
** chunk_triangles independent triangles. Every stage handles a command as ONE
** transaction whose cost is computed (one kernel event per command per stage).
**
** Pixel counts: geom_submit transforms the vertices (modelview, projection,
** viewport of the vx_state), clips against the near/far planes and counts the
** covered pixel centres of every triangle per rasterizer chip, scanline by
** scanline (O(rows * chips) per triangle). The batch's data is not kept: the
** caller may free it when geom_submit returns.
*/
#ifndef CHIPS_GEOMETRY_H
#define CHIPS_GEOMETRY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "api/vx_state.h"
#include "bus/gsc.h"
#include "chips/chip2d.h"
#include "chips/concentrator.h"
#include "chips/distributor.h"
#include "chips/lightchip.h"
#include "chips/rasterizer.h"
#include "sim/config.h"
#include "sim/model.h"
#include "sim/event.h"
#include "sim/stats.h"

/* Bytes of a 2D command's rectangle operands, DMA'd after its header. */
#define GEOM_2D_BYTES  16

/* The sections geom_create reads: distributor, chip2d, lightchip, concentrator
** (the raster section belongs to whoever creates the raster_array). */
extern const cfg_section *const geom_sections[];
#define GEOM_NSECTIONS 4

typedef struct geom_path geom_path;

/* The geometry path as a model (sim/model.h): resets and reports its stages, and
** its utilization is its busiest stage's. */
extern const sim_model geom_model;

/* bus: vertex data is DMA'd (GSC_DMA) over it; NULL = no bus cost (tests).
** r: the rasterizers (required, borrowed). c: the machine description; NULL =
** every section at its defaults; a section missing from c is an error.
** NULL with a message in err on bad parameters or out of memory. */
geom_path *geom_create(sim_kernel *k, gsc_bus *bus, raster_array *r, const cfg *c,
                       char *err, size_t errlen);
/* Pending events are cancelled; done handlers of unfinished batches never run. */
void       geom_destroy(geom_path *g);

/* Queue one vxDrawTriangles batch (no limit on how many are queued: the host
** side of the DMA is main memory). done(k, ctx, arg) (may be NULL) runs when the
** batch's last pixel has been written by the rasterizers (as an event at now
** when the batch has no triangle). false (nothing queued, geom_error set) for
** a NULL state/batch, an unknown mode, count < 0, missing positions, a drawable
** or viewport out of range, or out of memory. */
bool geom_submit(geom_path *g, const vx_state *s, const vx_tri_batch *t,
                 sim_handler done, void *ctx, uint64_t arg);
/* 2D work through distributor -> 2D chip -> concentrator -> rasterizers:
** CHIP2D_FILL of rectangle [x,x+w)x[y,y+h) (charged as RASTER_OP_CLEAR pixels) or
** CHIP2D_BLIT to it (charged as RASTER_OP_PIXEL). Clipped to the rasterizers'
** coordinate range [0, 32768). false for an unknown op or out of memory. */
bool geom_submit_2d(geom_path *g, chip2d_op op, int x, int y, int w, int h,
                    sim_handler done, void *ctx, uint64_t arg);
const char *geom_error(const geom_path *g);
/* Batches (and 2D commands) submitted and not yet done. */
size_t geom_pending(const geom_path *g);

/* Count the pixel centres covered by the window-space triangle (xy[i][0], xy[i][1])
** inside the clip rectangle [x0,x1)x[y0,y1), adding them to per_chip[chip] of r
** (may be NULL). A centre on a left or top edge counts once (half-open rule:
** x_left <= xc < x_right, y_top <= yc < y_bottom). Non-finite input counts 0. */
uint64_t geom_triangle_coverage(const raster_array *r, const double xy[3][2],
                                int x0, int y0, int x1, int y1, uint32_t *per_chip);

/* The stage with the highest busy fraction over [last reset, end] among the
** GSC bus (utilisation, if there is a bus), distributor, lighting chips (the
** busiest), 2D chip, concentrator, rasterizers (the busiest); ties go to the
** earlier in that order. Returns a fixed name ("lighting chips", "GSC bus", ...)
** and stores its busy fraction in *busy (may be NULL). */
const char *geom_bound(const geom_path *g, sim_time end, double *busy);

/* Figures over [last reset, end]: chips.{distributor,light<i>,chip2d,concentrator}.*
** and geom.{batches,commands,triangles,vertices,strips,pixels,dma_bytes,
** triangles_per_s,vertices_per_s,bound,bound_busy_frac}. Does not report the
** bus or the rasterizers (their own _report calls do). Does not change g. */
void geom_report(const geom_path *g, stats *s, sim_time end);
/* New measurement window at now (work in flight is kept). */
void geom_reset(geom_path *g, sim_time now);

/* Parameters in use (for docs and tests). */
const distributor_params  *geom_distributor_params(const geom_path *g);
const lightchip_params    *geom_lightchip_params(const geom_path *g);
const concentrator_params *geom_concentrator_params(const geom_path *g);
const chip2d_params       *geom_chip2d_params(const geom_path *g);

#endif
