/*
** tests/test_counters.c -- the public performance counters and timing-only
** contexts (voxelator.h), used as a program would: only the public API. Frames
** and their counters by index and by name, agreeing with each other and with the
** machine's physics; the frame callback; the configuration as JSON; every error
** path (no frames on the reference, frames not closed, bad index, name or output);
** VX_TIMING_ONLY and read-back on a timing-only context.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cjson/cJSON.h>

#include "api/voxelator.h"

#define N 64
#define W 64

static VXUblocks g_blocks;
static uint8_t *g_data;

static VXcontext *make(const char *machine, const char *const *settings)
{
    VXcontext *c = vxCreateContext(machine, W, W, settings);
    if (!c)
        printf("vxCreateContext(%s): %s\n", machine, vxCreateError());
    assert_non_null(c);
    vxMakeCurrent(c);
    vxVolumeSize(N, N, N);
    vxVolumeFormat(VX_INTENSITY8);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-48, 48, -48, 48, -200, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxRotated(25, 1, 0.5, 0);
    vxTranslated(-31.5, -31.5, -31.5);
    vxViewport(0, 0, W, W);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    return c;
}

static void frame(void)
{
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    vxDrawVolume(g_blocks.count, (const void *const *)g_blocks.blocks, g_blocks.actions, g_blocks.sizes);
    vxSwapBuffers();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
}

static double num(VXint frame, const char *name)
{
    VXcounter c;
    if (!vxGetCounterByName(frame, name, &c))
        printf("  no counter %s: %s\n", name, vxuErrorDetail());
    assert_true(vxGetCounterByName(frame, name, &c));
    assert_int_not_equal(c.type, VX_COUNTER_STRING);
    return c.d;
}

static int setup(void **st)
{
    (void)st;
    g_data = malloc((size_t)N * N * N);
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++)
                g_data[i + N * (j + N * k)] = (uint8_t)(40 + (i + 2 * j + 3 * k) % 100);
    return vxuBuildBlocks(VX_INTENSITY8, N, N, N, g_data, NULL, 32, &g_blocks) == VX_NO_ERROR ? 0 : 1;
}

static int teardown(void **st)
{
    (void)st;
    vxuFreeBlocks(&g_blocks);
    free(g_data);
    return 0;
}

static void on_frame(void *user, VXint frame)
{
    int *seen = user;
    /* A callback may read the frame's counters. */
    VXcounter c;
    assert_true(vxGetCounterByName(frame, "summary.frame", &c));
    assert_int_equal((int)c.u, frame);
    seen[frame]++;
}

/* Three frames: counted, listed, found by name, agreeing with each other. */
static void test_frames_and_counters(void **st)
{
    (void)st;
    VXcontext *c = make("vis48xp", NULL);
    int seen[8] = { 0 };
    vxFrameCallback(on_frame, seen);
    assert_int_equal(vxGetFrameCount(), 0);
    assert_int_equal(vxGetCounterCount(VX_LAST_FRAME), -1);     /* nothing closed yet */
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    for (int f = 0; f < 3; f++)
        frame();
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    assert_int_equal(vxGetFrameCount(), 3);
    assert_int_equal(seen[0] + seen[1] + seen[2], 3);
    assert_int_equal(seen[0], 1);
    VXint n = vxGetCounterCount(2);
    printf("frame 2: %d counters\n", n);
    assert_true(n > 50);
    assert_int_equal(vxGetCounterCount(VX_LAST_FRAME), n);
    /* Every counter by index is found again by name with the same value. */
    int strings = 0;
    for (VXint i = 0; i < n; i++) {
        VXcounter a, b;
        assert_true(vxGetCounter(2, i, &a));
        assert_non_null(a.name);
        assert_non_null(a.unit);
        assert_non_null(a.description);
        assert_true(vxGetCounterByName(2, a.name, &b));
        assert_string_equal(a.name, b.name);
        assert_int_equal(a.type, b.type);
        if (a.type == VX_COUNTER_STRING) {
            strings++;
            assert_string_equal(a.s, b.s);
        } else {
            assert_true(a.d == b.d || (isnan(a.d) && isnan(b.d)));
        }
        if (a.type == VX_COUNTER_UINT64)
            assert_true((double)a.u == a.d);
    }
    assert_true(strings >= 1);                  /* the bottleneck */
    VXcounter bn;
    assert_true(vxGetCounterByName(VX_LAST_FRAME, "summary.bottleneck", &bn));
    assert_int_equal(bn.type, VX_COUNTER_STRING);
    printf("bottleneck: %s\n", bn.s);
    assert_true(strlen(bn.s) > 0);
    /* The figures hold together: voxels/s is voxels over simulated time, and a
    ** utilization is a fraction. */
    double t = num(2, "summary.sim_time_s"), v = num(2, "summary.voxels_processed");
    double vps = num(2, "summary.voxels_per_s");
    printf("frame 2: %.6f s, %.0f voxels, %.4g voxels/s\n", t, v, vps);
    assert_true(t > 0 && v > 0);
    assert_true(fabs(vps - v / t) <= 1e-9 * vps);
    double u = num(2, "summary.bus.utilization"), sat = num(2, "summary.bus.saturated_fraction");
    assert_true(u >= 0 && u <= 1 && sat >= 0 && sat <= u + 1e-12);
    VXcounter unit;
    assert_true(vxGetCounterByName(2, "summary.voxels_per_s", &unit));
    assert_string_equal(unit.unit, "voxels/s");
    /* The first frame loads the volume through the cache; later ones hit. */
    assert_true(num(0, "summary.cache.misses") > 0);
    assert_true(num(0, "summary.cache.bytes_loaded") > 0);
    vxFrameCallback(NULL, NULL);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

static void test_counter_errors(void **st)
{
    (void)st;
    VXcontext *c = make("vis48xp", NULL);
    frame();
    vxFinish();
    VXcounter x;
    assert_false(vxGetCounter(0, -1, &x));
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    assert_false(vxGetCounter(0, vxGetCounterCount(0), &x));
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    assert_false(vxGetCounter(0, 0, NULL));
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    assert_false(vxGetCounter(1, 0, &x));          /* frame 1 has not closed */
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    printf("  %s\n", vxuErrorDetail());
    assert_false(vxGetCounterByName(0, "no.such.counter", &x));
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    assert_non_null(strstr(vxuErrorDetail(), "no.such.counter"));
    assert_false(vxGetCounterByName(0, NULL, &x));
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    assert_false(vxGetCounterByName(-2, "summary.frame", &x));
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    /* No current context: nothing happens. */
    assert_int_equal(vxGetFrameCount(), 0);
    assert_int_equal(vxGetCounterCount(0), -1);
    assert_false(vxGetCounter(0, 0, &x));
    assert_null(vxGetConfiguration());
    vxFrameCallback(NULL, NULL);
}

/* The reference simulates no time: every counter call is an invalid operation. */
static void test_reference_has_no_frames(void **st)
{
    (void)st;
    VXcontext *c = make("reference", NULL);
    frame();
    VXcounter x;
    assert_int_equal(vxGetFrameCount(), 0);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    printf("  %s\n", vxuErrorDetail());
    assert_int_equal(vxGetCounterCount(0), -1);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    assert_false(vxGetCounterByName(0, "summary.frame", &x));
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    vxFrameCallback(on_frame, NULL);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    assert_null(vxGetConfiguration());
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    assert_false(vxIsEnabled(VX_TIMING_ONLY));
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

/* The configuration is JSON of every section, with the settings applied. */
static void test_configuration_json(void **st)
{
    (void)st;
    const char *sets[] = { "volchip.chipsets=2", NULL };
    VXcontext *c = make("vis48xp", sets);
    const char *text = vxGetConfiguration();
    assert_non_null(text);
    cJSON *j = cJSON_Parse(text);
    assert_non_null(j);
    cJSON *vol = cJSON_GetObjectItemCaseSensitive(j, "volchip");
    assert_non_null(vol);
    assert_int_equal(cJSON_GetObjectItemCaseSensitive(vol, "chipsets")->valueint, 2);
    assert_non_null(cJSON_GetObjectItemCaseSensitive(j, "bus"));
    cJSON_Delete(j);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    /* gsc1x is the same board with one data edge. */
    c = make("gsc1x", NULL);
    j = cJSON_Parse(vxGetConfiguration());
    assert_int_equal(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "bus"), "edges")->valueint, 1);
    cJSON_Delete(j);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

/* Timing only: chosen at creation, read by vxIsEnabled, and read-back is an error
** that leaves the output untouched; the timing equals the image context's. */
static void test_timing_only(void **st)
{
    (void)st;
    const char *sets[] = { "run.image=false", NULL };
    VXcontext *t = make("vis48xp", sets);
    assert_true(vxIsEnabled(VX_TIMING_ONLY));
    vxEnable(VX_TIMING_ONLY);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    vxDisable(VX_TIMING_ONLY);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    assert_true(vxIsEnabled(VX_TIMING_ONLY));
    VXboolean q = VX_FALSE;
    vxGetBooleanv(VX_TIMING_ONLY, &q);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    assert_true(q);
    frame();
    vxFinish();
    uint8_t px[4 * 4];
    memset(px, 0xA5, sizeof px);
    vxReadPixels(0, 0, 2, 2, VX_RGBA, VX_UNSIGNED_BYTE, px);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    printf("  %s\n", vxuErrorDetail());
    for (size_t i = 0; i < sizeof px; i++)
        assert_int_equal(px[i], 0xA5);
    double tt = num(0, "summary.sim_time_s");
    vxMakeCurrent(NULL);
    vxDestroyContext(t);
    VXcontext *im = make("vis48xp", NULL);
    assert_false(vxIsEnabled(VX_TIMING_ONLY));
    frame();
    vxFinish();
    vxReadPixels(0, 0, 2, 2, VX_RGBA, VX_UNSIGNED_BYTE, px);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    double ti = num(0, "summary.sim_time_s");
    printf("frame 0: timing only %.9f s, with the image %.9f s\n", tt, ti);
    assert_true(tt == ti);
    vxMakeCurrent(NULL);
    vxDestroyContext(im);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_frames_and_counters),
        cmocka_unit_test(test_counter_errors),
        cmocka_unit_test(test_reference_has_no_frames),
        cmocka_unit_test(test_configuration_json),
        cmocka_unit_test(test_timing_only),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
