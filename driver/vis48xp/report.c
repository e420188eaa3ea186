/*
** driver/vis48xp/report.c -- the per-frame report (see report.h). The summary comes first
** so a table starts with the figures people look for; each model then reports
** its own part, and the bottleneck is decided last from what they reported.
*/
#include "driver/vis48xp/report.h"

#include <stdio.h>
#include <string.h>

static double get(const stats *s, const char *name)
{
    double v = 0;
    return stats_get_f64(s, name, &v) ? v : 0;
}

const char *drv_report_bottleneck(const stats *s, const drv_machine *m, char *buf, size_t buflen,
                                  double *busy)
{
    double best = -1;
    char name[160] = "none (idle)";
    /* 1. the bus */
    double bus = get(s, "bus.utilization");
    if (bus > best) {
        double dma = get(s, "bus.bytes_dma") + get(s, "bus.bytes_board");
        double pio = get(s, "bus.bytes_pio");
        const char *cause = "PIO commands";
        if (dma >= pio)
            cause = get(s, "summary.cache.bytes_loaded") >= get(s, "geom.dma_bytes")
                        ? "DMA of cache misses" : "DMA of vertex data";
        snprintf(name, sizeof name, "%s bus (%s)",
                 m->bus_p.edges == 2 ? "GSC-2X" : "GSC-1X", cause);
        best = bus;
    }
    /* 2. the host CPU */
    double host = get(s, "chips.host.busy_frac");
    if (host > best) {
        double irq = get(s, "host.irq_s"), cmd = get(s, "host.command_s");
        double scan = get(s, "host.scan_s"), setup = get(s, "host.setup_s") - scan;
        const char *cause = "writing commands";
        double top = cmd;
        if (irq > top) { top = irq; cause = "interrupt service"; }
        if (scan > top) { top = scan; cause = "empty-block scan"; }
        if (setup > top) { cause = "draw setup"; }
        snprintf(name, sizeof name, "host CPU (%s)", cause);
        best = host;
    }
    /* 3. the volume chipsets */
    double vol = get(s, "volchip.busy_frac_max");
    if (vol > best) {
        double vox = get(s, "volchip.voxels") / (double)m->vol_p.voxels_per_clock;
        double smp = get(s, "volchip.samples") / (double)m->vol_p.samples_per_clock;
        snprintf(name, sizeof name, "volume chips (%s)",
                 get(s, "volchip.lut_bound_frac") > 0.5 ? "classification-LUT memory lookups" :
                 smp > vox ? "sample interpolation" : "voxel classification and shading");
        best = vol;
    }
    /* 4. the texture RAM */
    double tex = get(s, "texchip.busy_frac_max");
    if (tex > best) {
        snprintf(name, sizeof name, "texture RAM (read bandwidth to the volume chips)");
        best = tex;
    }
    /* 5. the rasterizers */
    double ras = get(s, "raster.busy_frac_max");
    if (ras > best) {
        double px = get(s, "raster.pixels") * (double)m->raster_p.pixel_cycles;
        double fr = get(s, "raster.fragments") * (double)m->raster_p.frag_cycles;
        double cl = get(s, "raster.clear_pixels") / (double)(m->raster_p.clear_pixels_per_cycle ?
                                                            m->raster_p.clear_pixels_per_cycle : 1);
        const char *cause = "volume fragment blending";
        if (px > fr && px >= cl)
            cause = "triangle pixels";
        else if (cl > fr && cl > px)
            cause = "clears";
        snprintf(name, sizeof name, "rasterizers (%s)", cause);
        best = ras;
    }
    /* 6.. the geometry stages */
    double light = 0;
    for (int i = 0; i < 64; i++) {
        char key[48];
        snprintf(key, sizeof key, "chips.light%d.busy_frac", i);
        double v;
        if (!stats_get_f64(s, key, &v))
            break;
        if (v > light)
            light = v;
    }
    if (light > best) {
        snprintf(name, sizeof name, "lighting chips (transform and lighting)");
        best = light;
    }
    static const char *const stage[3][2] = {
        { "chips.distributor.busy_frac", "distributor (command routing)" },
        { "chips.concentrator.busy_frac", "concentrator (merging, float to fixed)" },
        { "chips.chip2d.busy_frac", "2D chip" },
    };
    for (int i = 0; i < 3; i++) {
        double v = get(s, stage[i][0]);
        if (v > best) {
            snprintf(name, sizeof name, "%s", stage[i][1]);
            best = v;
        }
    }
    if (best <= 0) {
        snprintf(name, sizeof name, "none (idle)");
        best = 0;
    }
    if (busy)
        *busy = best;
    snprintf(buf, buflen, "%s", name);
    return buf;
}

void drv_report_frame(stats *s, drv_machine *m, const drv_stream *st, const drv_frame_info *fi)
{
    sim_time span = fi->end > fi->t0 ? fi->end - fi->t0 : 0;
    double secs = (double)span / (double)SIM_PS_PER_S;
    /* The summary first (values completed below, once the models have reported). */
    stats_set_u64(s, "summary.frame", fi->frame, "count", "frame number, from 0");
    stats_set_f64(s, "summary.sim_time_s", secs, "s", "simulated time of the frame");
    stats_set_f64(s, "summary.voxels_per_s", secs > 0 ? (double)fi->voxels_processed / secs : 0,
                  "voxels/s", "voxels processed per simulated second");
    stats_set_u64(s, "summary.voxels_processed", fi->voxels_processed, "voxels",
                  "voxels of the blocks the volume chips processed");
    stats_set_u64(s, "summary.voxels_skipped", fi->voxels_skipped, "voxels",
                  "voxels of blocks not processed (VX_SKIP or empty)");
    stats_set_u64(s, "summary.voxels_empty", fi->voxels_empty, "voxels",
                  "voxels of blocks skipped as empty under the classification");
    stats_set_u64(s, "summary.samples", fi->samples, "samples", "samples interpolated");
    stats_set_u64(s, "summary.fragments", fi->fragments, "fragments",
                  "fragments sent to the rasterizers (accumulation path: final pixels)");
    stats_set_u64(s, "summary.blocks_processed", fi->blocks_processed, "blocks", "blocks processed");
    stats_set_u64(s, "summary.blocks_skipped", fi->blocks_skipped, "blocks", "VX_SKIP blocks");
    stats_set_u64(s, "summary.blocks_empty", fi->blocks_empty, "blocks", "blocks skipped as empty");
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
    stats_set_u64(s, "summary.bus.bytes", 0, "B", "bytes over the GSC bus");
    stats_set_f64(s, "summary.bus.utilization", 0, "fraction", "");
    stats_set_f64(s, "summary.bus.saturated_fraction", 0, "fraction", "");
    stats_set_str(s, "summary.bottleneck", "", "");
    stats_set_f64(s, "summary.bottleneck_busy_frac", 0, "fraction", "");
    stats_set_f64(s, "summary.raster_imbalance", 1, "ratio", "");

    /* The models. */
    gsc_report(m->bus, s, fi->end);
    stats_set_u64(s, "summary.bus.bytes", (uint64_t)get(s, "bus.bytes"), "B", "bytes over the GSC bus");
    stats_set_f64(s, "summary.bus.utilization", get(s, "bus.utilization"), "fraction",
                  "fraction of the frame the bus was in a tenure");
    stats_set_f64(s, "summary.bus.saturated_fraction", get(s, "bus.saturated_fraction"), "fraction",
                  "fraction of the frame the bus was busy while another master waited");
    drv_stream_report(st, s, fi->end);
    if (m->tex) {
        texchip_report(m->tex, s, fi->end);
        stats_set_f64(s, "texchip.busy_frac_max", texchip_busy_frac(m->tex, fi->end), "fraction",
                      "busy fraction of the busiest texture chip's RAM");
    } else {
        stats_set_f64(s, "texchip.busy_frac_max", 0, "fraction",
                      "busy fraction of the busiest texture chip's RAM");
    }
    volchip_report(m->vol, s, fi->end);
    raster_report(m->raster, s, fi->end);
    /* Per-chip fractions over this frame's window (the array's own report divides by
    ** the absolute end time). */
    double rmax = 0, rsum = 0;
    int nr = raster_nchips(m->raster);
    for (int c = 0; c < nr; c++) {
        sim_component comp;
        if (!raster_component_at(m->raster, c, fi->end, &comp))
            continue;
        stats_component(s, "chips.", &comp, span);
        double b = span ? (double)comp.busy_ps / (double)span : 0;
        rsum += b;
        if (b > rmax)
            rmax = b;
    }
    stats_set_f64(s, "raster.busy_frac_max", rmax, "fraction", "busy fraction of the busiest rasterizer chip");
    stats_set_f64(s, "raster.busy_frac_mean", nr ? rsum / nr : 0, "fraction",
                  "mean busy fraction of the rasterizer chips");
    geom_report(m->geom, s, fi->end);

    char buf[192];
    double busy = 0;
    drv_report_bottleneck(s, m, buf, sizeof buf, &busy);
    stats_set_str(s, "summary.bottleneck", buf,
                  "the resource with the highest busy fraction, and why it is busy");
    stats_set_f64(s, "summary.bottleneck_busy_frac", busy, "fraction", "that resource's busy fraction");
    stats_set_f64(s, "summary.raster_imbalance", get(s, "raster.imbalance"), "ratio",
                  "busiest rasterizer chip's work / mean chip work");
    stats_set_f64(s, "host.wall_s", fi->wall_s, "s", "host wall-clock time the simulator spent on the frame");
    stats_set_f64(s, "host.real_time_factor", fi->wall_s > 0 ? secs / fi->wall_s : 0, "ratio",
                  "simulated seconds per wall-clock second (> 1: faster than the real machine)");
    stats_set_u64(s, "host.empty_scans", fi->empty_scans, "count", "empty-block lists computed");
    stats_set_u64(s, "run.image", fi->image ? 1 : 0, "bool", "1 if the bit-true image was computed");
}
