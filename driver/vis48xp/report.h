/*
** driver/vis48xp/report.h -- the per-frame report of the simulated board, written into a
** statistics registry (sim/stats.h); docs/stats.md documents every key.
**
** The bottleneck is the resource with the highest busy fraction over the frame,
** in words with its cause (e.g. "GSC-2X bus (DMA of cache misses)"): the maximum
** of the utilizations of the machine's models (sim/model.h), equal fractions going
** to the lower rank of the model table (drv_machine_models). Candidates, in rank
** order: the bus (utilisation), the host CPU, the volume chipsets (the busiest),
** the texture RAM (the busiest chip), the rasterizers (the busiest), the geometry
** path (its busiest stage; equal ones in the order lighting chips, distributor,
** concentrator, 2D chip).
*/
#ifndef DRV_REPORT_H
#define DRV_REPORT_H

#include <stdint.h>
#include "driver/vis48xp/cmdstream.h"
#include "driver/vis48xp/machine.h"
#include "sim/stats.h"

/* What the driver counted over the frame, beside the models' own counters. */
typedef struct drv_frame_info {
    uint64_t frame;                 /* 0-based */
    sim_time t0, end;               /* simulated window */
    double   wall_s;                /* host wall-clock time spent in the backend */
    uint64_t volume_draws, triangle_draws, clears;
    uint64_t voxels_processed, voxels_skipped, voxels_empty, voxels_total;
    uint64_t blocks_processed, blocks_skipped, blocks_empty;
    /* skipped by reason (voxels_skipped is their sum with voxels_empty) */
    uint64_t voxels_skipped_app, voxels_frustum, voxels_depth;
    uint64_t blocks_frustum, blocks_depth;
    uint64_t count_reuses;          /* timing-only draws that reused the last counts */
    uint64_t samples, fragments;
    uint64_t voxel_bytes;           /* stored bytes of the processed voxels */
    int      traversal;             /* the last draw's order (drv_trav_policy), 0: no draw */
    int      tiles;                 /* its tiles (1: untiled) */
    uint64_t apron_bytes;           /* apron bytes of the processed blocks (moved on a miss) */
    uint64_t est_load_bytes;        /* the last draw's estimate of the bytes a frame loads */
    int      alpha_exp, alpha_exp_wanted; /* the last imaged draw's alpha exponent, and asked for */
    uint64_t alpha_short_draws;     /* imaged draws whose exponent a LUT entry cut short */
    uint64_t triangles;
    uint64_t empty_scans;           /* empty-block lists computed */
    bool     image;                 /* bit-true image computed */
    int      level;                 /* the drv_fidelity that produced the frame (sampled: its
                                       frame's level, detailed or block) */
} drv_frame_info;

/* Write the frame's figures into s (which should be empty). */
void drv_report_frame(stats *s, drv_machine *m, const drv_stream *st, const drv_frame_info *fi);

/* The summary's figures that follow from the models' figures already in s, written
** last: summary.voxels_per_s (done voxels in the window), bus_voxels_per_s,
** cache.served_frac (given the window's bytes_loaded), bottleneck,
** bottleneck_busy_frac, raster_imbalance. drv_report_frame calls it; so does a
** fidelity that writes the models' figures itself. */
void drv_report_summary(stats *s, const drv_machine *m, const drv_frame_info *fi, double done,
                        uint64_t bytes_loaded);

/* The bottleneck rule alone, over the figures already in s (for tests): returns
** a static or s-owned string; *busy gets the winner's busy fraction. */
const char *drv_report_bottleneck(const stats *s, const drv_machine *m, char *buf, size_t buflen,
                                  double *busy);

/* The frame accessors for tools (drv_frame_stats, ...) are in driver/vis48xp/machine.h. */

#endif
