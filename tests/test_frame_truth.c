/*
** test_frame_truth -- every frame's figures stay within what the machine can do,
** and the verdict names the real cause (issue 11, defects 1 and 2).
**
** For every built-in scene at 1, 2, 4 and 8 chipsets (timing only, full size), each
** frame's window is checked against physical limits derived from the parameters,
** not from the code under test:
**   voxels_per_s <= chipsets x clock x voxels_per_clock (the classification pipes);
**   bus.mb_per_s <= bus.peak_mb_per_s;
**   the window is at least 0.9 x the frame's own minimum work time, max(voxels /
**   chipset peak, fragments / rasterizer peak): frames cannot close in bunches (with
**   clears out of order, frames of 2.7 M fragments closed 16 us apart);
**   where voxels_per_s exceeds what the bus alone could feed, the report says how
**   much the cache served, and the bytes that did cross fit in the bus's peak.
** The largest ratios are printed. Then the verdicts: latency-bound runs name the
** latency, decoder-bound and set-up-bound runs name those pipes.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>
#include "api/voxelator.h"
#include "chips/rasterizer.h"
#include "chips/volchip.h"
#include "sim/cmd/scenes.h"

/* Full size in the optimised build; half size under the sanitizers (10x slower),
** where the limits are checked all the same. */
#include "tests/under_sanitizer.h"
#define SCALE (UNDER_SANITIZER ? 2 : 1)

static double ctr(VXint frame, const char *name)
{
    VXcounter c;
    if (!vxGetCounterByName(frame, name, &c)) {
        fprintf(stderr, "frame %d: no counter %s\n", frame, name);
        fail();
    }
    return c.type == VX_COUNTER_UINT64 ? (double)c.u : c.d;
}

static const char *ctr_str(VXint frame, const char *name, char *buf, size_t n)
{
    VXcounter c;
    assert_true(vxGetCounterByName(frame, name, &c));
    assert_int_equal(c.type, VX_COUNTER_STRING);
    snprintf(buf, n, "%s", c.s);
    return buf;
}

/* Run `scene` (scale, frames: 0 = the scene's own) on vis48xp timing only with the
** extra settings; the context stays current for the counters. */
static VXcontext *run_scene(const char *scene, int scale, int frames, const char *const *extra)
{
    const vxs_scene_info *info = vxs_scene_find(scene);
    assert_non_null(info);
    const char *sets[16];
    int n = 0;
    sets[n++] = "run.image=false";
    for (int i = 0; extra && extra[i] && n < 15; i++)
        sets[n++] = extra[i];
    sets[n] = NULL;
    VXcontext *ctx = vxCreateContext("vis48xp", info->width, info->height, sets);
    if (!ctx)
        fprintf(stderr, "%s\n", vxCreateError());
    assert_non_null(ctx);
    vxMakeCurrent(ctx);
    char err[256];
    vxs_scene *s = vxs_scene_create(scene, scale, err, sizeof err);
    if (!s)
        fprintf(stderr, "%s\n", err);
    assert_non_null(s);
    int nf = frames > 0 ? frames : info->frames;
    for (int f = 0; f < nf; f++) {
        vxs_scene_frame(s, f, nf);
        vxSwapBuffers();
    }
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    assert_int_equal(vxGetFrameCount(), nf);
    vxs_scene_destroy(s);
    return ctx;
}

static void test_frames_within_limits(void **state)
{
    (void)state;
    volchip_params vp;
    raster_params rp;
    volchip_params_default(&vp);
    raster_params_default(&rp);
    const double chipset_peak = (double)vp.clock_hz * (double)vp.voxels_per_clock;
    const double raster_peak = (double)rp.chips * (double)rp.clock_hz / (double)rp.frag_cycles;
    static const int sets_n[] = { 1, 2, 4, 8 };
    double worst_vox = 0, worst_bus = 0, worst_win = 1e9;
    int frames = 0, above_bus = 0;
    for (size_t si = 0; si < vxs_scene_count(); si++) {
        const char *scene = vxs_scene_at(si)->name;
        for (size_t k = 0; k < sizeof sets_n / sizeof sets_n[0]; k++) {
            char set[64];
            snprintf(set, sizeof set, "volchip.chipsets=%d", sets_n[k]);
            const char *extra[] = { set, NULL };
            VXcontext *ctx = run_scene(scene, SCALE, 0, extra);
            for (VXint f = 0; f < vxGetFrameCount(); f++) {
                double t = ctr(f, "summary.sim_time_s");
                double vps = ctr(f, "summary.voxels_per_s");
                double vox_peak = sets_n[k] * chipset_peak;
                double own = ctr(f, "summary.voxels_processed") / vox_peak;
                double fr = ctr(f, "summary.fragments") / raster_peak;
                if (fr > own)
                    own = fr;
                double mbs = ctr(f, "bus.mb_per_s"), mbpeak = ctr(f, "bus.peak_mb_per_s");
                if (!(t > 0) || vps > vox_peak * (1 + 1e-9) || mbs > mbpeak * (1 + 1e-9) ||
                    (own > 0 && t < 0.9 * own))
                    printf("  %s at %d chipsets, frame %d: %.6f s (own work %.6f s), %.1f M voxels/s"
                           " (peak %.1f), bus %.1f MB/s (peak %.1f)\n", scene, sets_n[k], f, t, own,
                           vps / 1e6, vox_peak / 1e6, mbs, mbpeak);
                assert_true(t > 0);
                assert_true(vps <= vox_peak * (1 + 1e-9));
                assert_true(mbs <= mbpeak * (1 + 1e-9));
                if (own > 0)
                    assert_true(t >= 0.9 * own);
                /* Above the bus's feed: the cache served the rest, and what crossed fits. */
                double feed = ctr(f, "summary.bus_voxels_per_s");
                if (feed > 0 && vps > feed) {
                    above_bus++;
                    double served = ctr(f, "summary.cache.served_frac");
                    assert_true(served > 0 && served <= 1);
                    assert_true(ctr(f, "summary.cache.bytes_loaded") / t <= mbpeak * 1e6 * (1 + 1e-9));
                }
                if (vps / vox_peak > worst_vox) worst_vox = vps / vox_peak;
                if (mbs / mbpeak > worst_bus) worst_bus = mbs / mbpeak;
                if (own > 0 && t / own < worst_win) worst_win = t / own;
                frames++;
            }
            vxDestroyContext(ctx);
        }
    }
    printf("  scale 1/%d, %d frames: voxels/s at most %.4f of the chipsets' peak, bus at most %.4f of its peak,"
           " window at least %.4f of the frame's own work; %d frames above the bus's feed\n",
           SCALE, frames, worst_vox, worst_bus, worst_win, above_bus);
    assert_true(above_bus > 0);     /* the resident scenes run from the cache */
}

/* The audit's repro: the last frame of a 2-frame mixed run at 2 chipsets read
** "0.000000 s ... none (idle)" with 32768 voxels and 622 triangles in it. */
static void test_mixed_last_frame(void **state)
{
    (void)state;
    const char *extra[] = { "volchip.chipsets=2", NULL };
    VXcontext *ctx = run_scene("mixed", 4, 2, extra);
    char b[192];
    double t = ctr(1, "summary.sim_time_s");
    ctr_str(1, "summary.bottleneck", b, sizeof b);
    printf("  mixed 1/4, 2 chipsets, frame 1: %.6f s, %.0f voxels, %.0f triangles, bottleneck %s\n",
           t, ctr(1, "summary.voxels_processed"), ctr(1, "summary.triangles"), b);
    assert_true(t > 0);
    assert_string_not_equal(b, "none (idle)");
    vxDestroyContext(ctx);
}

/* Frames of a rasterizer-bound stream are evenly spaced (each one's own fragments). */
static void test_even_frames(void **state)
{
    (void)state;
    const char *cases[][3] = {
        { "volchip.chipsets=8", NULL, NULL },
        { "volchip.chipsets=2", "raster.clock=12.5MHz", NULL },
    };
    for (size_t i = 0; i < 2; i++) {
        VXcontext *ctx = run_scene("resident", 1, 0, cases[i]);
        double t1 = ctr(1, "summary.sim_time_s");
        for (VXint f = 1; f < vxGetFrameCount(); f++) {
            double t = ctr(f, "summary.sim_time_s");
            char b[192];
            printf("  resident %s %s frame %d: %.6f s, %s\n", cases[i][0], cases[i][1] ? cases[i][1] : "",
                   f, t, ctr_str(f, "summary.bottleneck", b, sizeof b));
            assert_true(t > 0.98 * t1 && t < 1.02 * t1);
            assert_non_null(strstr(b, "rasterizers (volume fragment blending)"));
        }
        vxDestroyContext(ctx);
    }
}

static void expect_verdict(const char *scene, const char *const *extra, const char *want)
{
    VXcontext *ctx = run_scene(scene, 1, 0, extra);
    VXint last = vxGetFrameCount() - 1;
    char b[192];
    ctr_str(last, "summary.bottleneck", b, sizeof b);
    printf("  %s", scene);
    for (int i = 0; extra[i]; i++)
        printf(" %s", extra[i]);
    printf(": %s (%.3f); exposed latency %.3f, chipsets stalled for data %.3f, bus %.3f\n", b,
           ctr(last, "summary.bottleneck_busy_frac"), ctr(last, "host.irq_exposed_frac"),
           ctr(last, "volchip.stall_data_frac"), ctr(last, "bus.utilization"));
    assert_string_equal(b, want);
    vxDestroyContext(ctx);
}

static void test_latency_verdicts(void **state)
{
    (void)state;
    const char *lat100[] = { "volchip.chipsets=2", "host.irq_latency=100ms", NULL };
    const char *fifo32[] = { "volchip.chipsets=2", "host.irq_latency=10ms", "driver.fifo_commands=32", NULL };
    const char *plain[] = { "volchip.chipsets=2", NULL };
    expect_verdict("stream64", lat100, "latency: waiting for interrupt service");
    expect_verdict("stream64", fifo32, "latency: waiting for interrupt service");
    expect_verdict("stream64", plain, "GSC-2X bus (DMA of cache misses)");
}

static void test_cause_labels(void **state)
{
    (void)state;
    const char *dec[] = { "volchip.decode_voxels_per_clock=1", NULL };
    const char *setup[] = { "volchip.setup_overlap=false", "volchip.setup_cycles=40000", NULL };
    const char *plain[] = { NULL };
    expect_verdict("vessels", dec, "volume chips (decoding compressed blocks)");
    expect_verdict("head", setup, "volume chips (block set-up)");
    expect_verdict("head", plain, "volume chips (voxel classification and shading)");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_frames_within_limits),
        cmocka_unit_test(test_mixed_last_frame),
        cmocka_unit_test(test_even_frames),
        cmocka_unit_test(test_latency_verdicts),
        cmocka_unit_test(test_cause_labels),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
