/*
** driver/vis48xp/analytic.h -- the analytic fidelity (run.fidelity=analytic;
** docs/fidelity.md, "analytic"): no event simulation. The driver builds each
** call's work exactly as for the event simulation (the same drv_draw records,
** with the block fidelity's counts) and hands it here instead of to the command
** stream; when the frame closes, each resource's demand over its capacity,
** combined with the model's overlap and latency terms, gives the frame's time
** and its report (the same keys as the event simulation's, docs/stats.md).
*/
#ifndef DRV_ANALYTIC_H
#define DRV_ANALYTIC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "api/vx_state.h"
#include "driver/vis48xp/cmdstream.h"
#include "driver/vis48xp/machine.h"
#include "driver/vis48xp/report.h"
#include "sim/stats.h"

typedef struct drv_analytic drv_analytic;

/* NULL (err set) when out of memory. The model keeps what persists between
** frames (the blocks the texture RAM holds, the LUT the board holds). */
drv_analytic *drv_an_create(drv_machine *m, char *err, size_t errlen);
void          drv_an_destroy(drv_analytic *a);

/* The calls of the frame being issued, in API order. */
void drv_an_clear(drv_analytic *a, int width, int height);
/* False (err set) for a batch the geometry path refuses, as geom_submit would. */
bool drv_an_triangles(drv_analytic *a, const vx_state *s, const vx_tri_batch *t, char *err, size_t errlen);
/* d: the draw as the driver would submit it (cmds in traversal order, dma_bytes,
** lut_bytes, state_bytes, host_setup_ps); not kept after the call. */
void drv_an_volume(drv_analytic *a, const drv_draw *d);

/* Frames close as the event simulation closes them: once swapped and once the
** simulated time the host's issuing has reached (or, with all, the end of
** everything issued) has passed their last work. drv_an_swap: the issuing frame
** is swapped (false without memory: it stays open, later calls add to it).
** drv_an_closable: how many frames, counted from frame 0, may close now. */
bool     drv_an_swap(drv_analytic *a);
uint64_t drv_an_closable(drv_analytic *a, bool all);
/* The oldest unreported frame closes: its simulated duration (from the previous
** close to its last work), then its report (fi->t0 and fi->end set by the caller
** from that duration), which moves the model on to the next frame. */
sim_time drv_an_frame_time(drv_analytic *a, const drv_frame_info *fi);
void     drv_an_report(drv_analytic *a, stats *s, const drv_frame_info *fi);
/* Forget the oldest frame without a report (a model fed beside the event
** simulation as a control: call drv_an_swap at each vxSwapBuffers, then
** drv_an_frame_time and this at each frame's close). */
void     drv_an_frame_reset(drv_analytic *a);

#endif
