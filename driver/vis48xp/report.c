/*
** driver/vis48xp/report.c -- the per-frame report (see report.h). The summary comes first
** so a table starts with the figures people look for; each model of the machine's
** table then reports its own part, and the bottleneck is decided last, from what
** they reported, as the maximum of their utilizations.
*/
#include "driver/vis48xp/report.h"

#include <stdio.h>
#include <string.h>

#include "sim/convert.h"

/* The maximum of the models' utilizations; equal fractions go to the lower rank. */
const char *drv_report_bottleneck(const stats *s, const drv_machine *m, char *buf, size_t buflen,
                                  double *busy)
{
    sim_util win = { -1, "none (idle)" };
    int win_rank = 0;
    size_t n;
    const drv_model_slot *slot = drv_machine_models(&n);
    for (size_t i = 0; i < n; i++) {
        if (!slot[i].model->utilization)
            continue;
        sim_util u = { 0, "" };
        slot[i].model->utilization(drv_machine_instance(m, &slot[i]), s, &u);
        if (u.busy > win.busy || (u.busy == win.busy && slot[i].rank < win_rank)) {
            win = u;
            win_rank = slot[i].rank;
        }
    }
    if (win.busy <= 0) {
        win.busy = 0;
        snprintf(win.cause, sizeof win.cause, "none (idle)");
    }
    if (busy)
        *busy = win.busy;
    snprintf(buf, buflen, "%s", win.cause);
    return buf;
}

/* The summary's figures that follow from the models' (written after them): the
** window's voxels/s from done voxels, what the bus alone could feed, the share the
** cache served given bytes_loaded, the bottleneck, the rasterizers' imbalance. */
void drv_report_summary(stats *s, const drv_machine *m, const drv_frame_info *fi, double done,
                        uint64_t bytes_loaded)
{
    sim_time span = fi->end > fi->t0 ? fi->end - fi->t0 : 0;
    double secs = (double)span / (double)SIM_PS_PER_S;
    stats_set_f64(s, "summary.voxels_per_s", secs > 0 ? done / secs : 0, "voxels/s",
                  "voxels the volume chips processed in the frame's window per simulated second");
    /* What the bus alone could feed, and how much of the window's work the cache served. */
    double bpv = fi->voxels_processed ? (double)fi->voxel_bytes / (double)fi->voxels_processed : 0;
    double peak = sim_model_stat(s, "bus.peak_mb_per_s") * 1e6;
    stats_set_f64(s, "summary.bus_voxels_per_s", bpv > 0 ? peak / bpv : 0, "voxels/s",
                  "voxels/s the GSC bus alone could feed at its peak rate (bytes per voxel of this frame's "
                  "volumes); a higher summary.voxels_per_s is served by blocks already in the cache");
    double need = done * bpv, served = 0;
    if (need > 0) {
        served = 1 - (double)bytes_loaded / need;
        served = served < 0 ? 0 : served;
    }
    stats_set_f64(s, "summary.cache.served_frac", served, "fraction",
                  "share of the window's processed voxel bytes that did not cross the bus in the window "
                  "(served by blocks already resident): 1 - bytes_loaded / (voxels x bytes per voxel)");

    char buf[192];
    double busy = 0;
    drv_report_bottleneck(s, m, buf, sizeof buf, &busy);
    stats_set_str(s, "summary.bottleneck", buf,
                  "the resource with the highest busy fraction and why it is busy, or the latency "
                  "the chipsets waited on (docs/stats.md)");
    stats_set_f64(s, "summary.bottleneck_busy_frac", busy, "fraction", "that resource's busy fraction");
    stats_set_f64(s, "summary.raster_imbalance", sim_model_stat(s, "raster.imbalance"), "ratio",
                  "busiest rasterizer chip's work / mean chip work");
}

void drv_report_frame(stats *s, drv_machine *m, const drv_stream *st, const drv_frame_info *fi)
{
    sim_time span = fi->end > fi->t0 ? fi->end - fi->t0 : 0;
    double secs = (double)span / (double)SIM_PS_PER_S;
    /* The summary first (values completed below, once the models have reported). */
    stats_set_u64(s, "summary.frame", fi->frame, "count", "frame number, from 0");
    stats_set_f64(s, "summary.sim_time_s", secs, "s", "simulated time of the frame");
    stats_set_f64(s, "summary.voxels_per_s", 0, "voxels/s", "");
    stats_set_u64(s, "summary.voxels_processed", fi->voxels_processed, "voxels",
                  "voxels of the blocks the volume chips processed");
    stats_set_u64(s, "summary.voxels_skipped", fi->voxels_skipped, "voxels",
                  "voxels of blocks not processed (VX_SKIP, empty, outside the frustum, behind depth)");
    stats_set_u64(s, "summary.voxels_empty", fi->voxels_empty, "voxels",
                  "voxels of blocks skipped as empty under the classification");
    stats_set_u64(s, "summary.voxels_skipped_app", fi->voxels_skipped_app, "voxels",
                  "of the skipped voxels, those of VX_SKIP blocks");
    stats_set_u64(s, "summary.voxels_skipped_empty", fi->voxels_empty, "voxels",
                  "of the skipped voxels, those of empty blocks (= summary.voxels_empty)");
    stats_set_u64(s, "summary.voxels_skipped_frustum", fi->voxels_frustum, "voxels",
                  "of the skipped voxels, those of blocks outside the view frustum (driver.frustum_cull)");
    stats_set_u64(s, "summary.voxels_skipped_depth", fi->voxels_depth, "voxels",
                  "of the skipped voxels, those of blocks behind the geometry's depth (driver.depth_cull)");
    stats_set_u64(s, "summary.samples", fi->samples, "samples", "samples interpolated");
    stats_set_u64(s, "summary.fragments", fi->fragments, "fragments",
                  "fragments sent to the rasterizers (accumulation path: final pixels)");
    stats_set_u64(s, "summary.blocks_processed", fi->blocks_processed, "blocks", "blocks processed");
    stats_set_u64(s, "summary.blocks_skipped", fi->blocks_skipped, "blocks", "VX_SKIP blocks");
    stats_set_u64(s, "summary.blocks_empty", fi->blocks_empty, "blocks", "blocks skipped as empty");
    stats_set_u64(s, "summary.blocks_frustum", fi->blocks_frustum, "blocks",
                  "blocks skipped outside the view frustum");
    stats_set_u64(s, "summary.blocks_depth", fi->blocks_depth, "blocks",
                  "blocks skipped behind the geometry's depth");
    stats_set_u64(s, "summary.draws", fi->volume_draws, "count", "vxDrawVolume calls");
    stats_set_u64(s, "summary.triangle_draws", fi->triangle_draws, "count", "vxDrawTriangles calls");
    stats_set_u64(s, "summary.triangles", fi->triangles, "triangles", "triangles drawn");
    stats_set_u64(s, "summary.clears", fi->clears, "count", "vxClear calls");

    texchip_counts tc;
    memset(&tc, 0, sizeof tc);
    if (m->tex)
        tc = texchip_get_counts(m->tex);
    drv_stream_counts sc = drv_stream_get_counts(st);
    stats_set_u64(s, "summary.cache.hits", tc.hits, "blocks",
                  "block references (27 per block command) found resident or already loading");
    stats_set_u64(s, "summary.cache.misses", tc.misses, "blocks", "block references that had to be loaded");
    stats_set_f64(s, "summary.cache.miss_rate", tc.hits + tc.misses ?
                  (double)tc.misses / (double)(tc.hits + tc.misses) : 0, "fraction",
                  "misses / (hits + misses)");
    stats_set_u64(s, "summary.cache.bytes_loaded", tc.bytes_loaded, "B",
                  "bytes DMA'd into the texture RAM through the load port");
    stats_set_u64(s, "summary.cache.interrupts", sc.interrupts, "count", "cache-miss interrupts");
    /* Placeholders keep these keys in the summary block; the real values follow. */
    stats_set_f64(s, "summary.bus_voxels_per_s", 0, "voxels/s", "");
    stats_set_f64(s, "summary.cache.served_frac", 0, "fraction", "");
    stats_set_u64(s, "summary.bus.bytes", 0, "B", "bytes over the GSC bus");
    stats_set_f64(s, "summary.bus.utilization", 0, "fraction", "");
    stats_set_f64(s, "summary.bus.saturated_fraction", 0, "fraction", "");
    stats_set_str(s, "summary.bottleneck", "", "");
    stats_set_f64(s, "summary.bottleneck_busy_frac", 0, "fraction", "");
    stats_set_f64(s, "summary.raster_imbalance", 1, "ratio", "");

    /* The models, in the machine's table order: the order of their keys. */
    size_t n;
    const drv_model_slot *slot = drv_machine_models(&n);
    for (size_t i = 0; i < n; i++)
        if (slot[i].model->report)
            slot[i].model->report(drv_machine_instance(m, &slot[i]), s, fi->t0, fi->end);
    stats_set_u64(s, "summary.bus.bytes", sim_u64_from_double(sim_model_stat(s, "bus.bytes"), NULL), "B", "bytes over the GSC bus");
    stats_set_f64(s, "summary.bus.utilization", sim_model_stat(s, "bus.utilization"), "fraction",
                  "fraction of the frame the bus was in a tenure");
    stats_set_f64(s, "summary.bus.saturated_fraction", sim_model_stat(s, "bus.saturated_fraction"), "fraction",
                  "fraction of the frame the bus was busy while another master waited");

    /* The rate the window saw: the chipsets' voxels, each block's spread over its
    ** datapath time, so no frame reads above the chipsets' peak (a pipelined frame's
    ** own blocks may start in the window before). */
    double done = m->vol ? sim_model_stat(s, "volchip.voxels_in_window") : (double)fi->voxels_processed;
    drv_report_summary(s, m, fi, done, tc.bytes_loaded);
    stats_set_f64(s, "host.wall_s", fi->wall_s, "s", "host wall-clock time the simulator spent on the frame");
    stats_set_f64(s, "host.real_time_factor", fi->wall_s > 0 ? secs / fi->wall_s : 0, "ratio",
                  "simulated seconds per wall-clock second (> 1: faster than the real machine)");
    stats_set_u64(s, "host.empty_scans", fi->empty_scans, "count", "empty-block lists computed");
    static const char *const trav[] = { "none", "view", "cache", "tile" };
    stats_set_str(s, "driver.traversal", fi->traversal >= 0 && fi->traversal < 4 ? trav[fi->traversal] : "?",
                  "the block order of the frame's last volume draw (driver.traversal=auto chooses; docs/driver.md)");
    stats_set_u64(s, "driver.tiles", (uint64_t)(fi->tiles > 0 ? fi->tiles : 0), "count",
                  "tiles of that order (1: untiled)");
    stats_set_u64(s, "driver.apron_bytes", fi->apron_bytes, "B",
                  "apron bytes of the frame's processed blocks, moved with a block when it misses");
    stats_set_u64(s, "driver.alpha_exponent", (uint64_t)fi->alpha_exp, "bits",
                  "the last imaged draw's alpha exponent (docs/datapath.md, \"Small sample distances\")");
    stats_set_u64(s, "driver.alpha_exponent_wanted", (uint64_t)fi->alpha_exp_wanted, "bits",
                  "the exponent its sample distance asked for (min(alpha_scale_bits, floor(log2(d0/d))))");
    stats_set_u64(s, "driver.alpha_short_draws", fi->alpha_short_draws, "count",
                  "imaged draws whose alpha exponent a LUT entry near opacity 1 cut short: below d0 "
                  "their image may be more than 2 LSB from the reference");
    stats_set_u64(s, "driver.estimated_load_bytes", fi->est_load_bytes, "B",
                  "the traversal's estimate of the bytes the last draw loads per frame in a steady stream");
    stats_set_u64(s, "run.image", fi->image ? 1 : 0, "bool", "1 if the bit-true image was computed");
    stats_set_str(s, "run.fidelity", drv_fidelity_name(m->run.fidelity),
                  "the run's fidelity level (run.fidelity; docs/fidelity.md)");
    stats_set_str(s, "run.frame_fidelity", drv_fidelity_name(fi->level),
                  "the level that produced this frame: the run's, or under sampled detailed or block");
    stats_set_u64(s, "run.count_reuses", fi->count_reuses, "count",
                  "timing-only volume draws that reused the previous draw's work counts (a simulator "
                  "shortcut: inputs identical, figures unchanged)");
}
