/*
** tests/test_alloc_faults.c -- allocation failure, injected (sim/alloc.h): for every
** n along a normal run, the n-th allocation of the datapath (a draw with the image,
** and a timing-only draw), of the trace reader (checking a sample trace) and of the
** trace writer (writing one) fails. Each failure must give VX_OUT_OF_MEMORY or a
** clear error, and afterwards the same work must succeed with the same result: the
** context stays usable. Under AddressSanitizer (make SAN=1) LeakSanitizer checks at
** exit that no failure leaked.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/voxelator.h"
#include "sim/alloc.h"
#include "traces/trace_format.h"
#include "driver/vis48xp/draw_memo.h"
#include "driver/vis48xp/machine.h"
#include <cjson/cJSON.h>

#define N 64
#define W 48

static VXUblocks g_blocks;
static void *g_orig[64], *g_comp[64];   /* the builder's pointers, our compressed copies */

static int setup(void **st)
{
    (void)st;
    static uint8_t vox[N * N * N];
    for (size_t i = 0; i < sizeof vox; i++)
        vox[i] = (uint8_t)(i % 7 == 0 ? 0 : 40 + i % 150);
    if (vxuBuildBlocks(VX_INTENSITY8, N, N, N, vox, NULL, 32, &g_blocks) != VX_NO_ERROR)
        return 1;
    /* Half the blocks compressed, so decoding allocates too. */
    for (int b = 0; b < g_blocks.count; b += 2) {
        size_t cap = vxuCompressBound(g_blocks.sizes[b]), got = 0;
        void *c = malloc(cap);
        if (vxuCompressBlock(VX_INTENSITY8, g_blocks.sizes[b], g_blocks.blocks[b], c, cap, &got) != VX_NO_ERROR)
            return 1;
        g_orig[b] = g_blocks.blocks[b];    /* inside the builder's one allocation */
        g_comp[b] = c;
        g_blocks.blocks[b] = c;
        g_blocks.sizes[b] = (VXsizei)got;
        g_blocks.actions[b] = VX_RENDER_COMPRESSED;
    }
    return 0;
}

static int teardown(void **st)
{
    (void)st;
    for (int b = 0; b < g_blocks.count && b < 64; b++)
        if (g_comp[b]) {
            free(g_comp[b]);
            g_blocks.blocks[b] = g_orig[b];
        }
    vxuFreeBlocks(&g_blocks);
    return 0;
}

static VXcontext *make(bool image)
{
    const char *sets[] = { image ? "run.image=true" : "run.image=false", NULL };
    VXcontext *c = vxCreateContext("vis48xp", W, W, sets);
    assert_non_null(c);
    vxMakeCurrent(c);
    /* every frame is the same draw: without this, timing-only frames after the
    ** first would reuse the counts (draw_memo.h) and allocate nothing to fail */
    drv_backend_memo(vx_context_backend(c))->off = true;
    vxVolumeSize(N, N, N);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-48, 48, -48, 48, -200, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxRotated(25, 1, 0.5, 0);
    vxTranslated(-31.5, -31.5, -31.5);
    vxViewport(0, 0, W, W);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    return c;
}

/* The last closed frame's work counts (the same for every frame of one view). */
static void work_of(double w[3])
{
    static const char *const k[3] = { "summary.samples", "summary.fragments", "summary.voxels_processed" };
    for (int i = 0; i < 3; i++) {
        VXcounter c;
        assert_true(vxGetCounterByName(VX_LAST_FRAME, k[i], &c));
        w[i] = c.d;
    }
}

/* One frame; its error (0: none) and, with the image, the pixels. */
static VXenum frame(bool image, uint8_t *px)
{
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    vxDrawVolume(g_blocks.count, (const void *const *)g_blocks.blocks, g_blocks.actions, g_blocks.sizes);
    VXenum e = vxGetError();
    vxSwapBuffers();
    vxFinish();
    VXenum f = vxGetError();
    if (image)
        vxReadPixels(0, 0, W, W, VX_RGBA, VX_UNSIGNED_BYTE, px);
    return e ? e : f;
}

static void datapath_faults(bool image)
{
    VXcontext *c = make(image);
    static uint8_t want[W * W * 4], got[W * W * 4];
    double wwork[3], gwork[3];
    assert_int_equal(frame(image, want), VX_NO_ERROR);     /* first frame: one-time set-up */
    sim_alloc_fail_at(0);
    assert_int_equal(frame(image, want), VX_NO_ERROR);
    work_of(wwork);
    uint64_t n = sim_alloc_count();
    int failed = 0, degraded = 0;
    for (uint64_t k = 1; k <= n; k++) {
        sim_alloc_fail_at(k);
        VXenum e = frame(image, got);
        if (sim_alloc_failed()) {
            failed++;
            if (e == VX_NO_ERROR) {
                /* An allocation only a shortcut needed: the frame took the general
                ** path, and must have come out the same. */
                degraded++;
                work_of(gwork);
                assert_memory_equal(wwork, gwork, sizeof wwork);
                if (image)
                    assert_memory_equal(want, got, sizeof want);
            } else {
                if (e != VX_OUT_OF_MEMORY)
                    printf("  allocation %llu: error 0x%x (%s)\n", (unsigned long long)k, e, vxuErrorDetail());
                assert_int_equal(e, VX_OUT_OF_MEMORY);
                assert_true(strlen(vxuErrorDetail()) > 0);
            }
        }
        sim_alloc_fail_at(0);
        assert_int_equal(frame(image, got), VX_NO_ERROR);     /* still usable, same image */
        if (image)
            assert_memory_equal(want, got, sizeof want);
    }
    printf("  datapath %s: %llu allocations a frame, each failed once: %d gave VX_OUT_OF_MEMORY,"
           " %d took the general path with the same result; the next frame was right every time\n",
           image ? "with the image" : "timing only", (unsigned long long)n, failed - degraded, degraded);
    assert_true(n > 5);
    assert_int_equal(failed, (int)n);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

static void test_datapath_image(void **st) { (void)st; datapath_faults(true); }
static void test_datapath_timing(void **st) { (void)st; datapath_faults(false); }

/* Reading: open and check a sample trace; every failure is an error, never a crash. */
static bool read_trace(const char *path, char *err, size_t errlen)
{
    trace_reader_opts o;
    trace_reader_opts_default(&o);
    trace_reader *r = trace_reader_open(path, &o, err, errlen);
    if (!r)
        return false;
    trace_check ck;
    bool ok = trace_reader_check(r, &ck);
    if (!ok)
        snprintf(err, errlen, "%s", trace_reader_error(r));
    trace_reader_close(r);
    return ok;
}

static void test_trace_reader(void **st)
{
    (void)st;
    char err[512];
    sim_alloc_fail_at(0);
    assert_true(read_trace("traces/mip_angio.vxt", err, sizeof err));
    uint64_t n = sim_alloc_count();
    int failed = 0;
    for (uint64_t k = 1; k <= n; k++) {
        sim_alloc_fail_at(k);
        err[0] = '\0';
        bool ok = read_trace("traces/mip_angio.vxt", err, sizeof err);
        if (sim_alloc_failed()) {
            failed++;
            if (ok || !err[0])
                printf("  allocation %llu of %llu: ok=%d, \"%s\"\n", (unsigned long long)k,
                       (unsigned long long)n, ok, err);
            assert_false(ok);
            assert_true(err[0] != '\0');
        }
        sim_alloc_fail_at(0);
    }
    assert_true(read_trace("traces/mip_angio.vxt", err, sizeof err));
    printf("  trace reader: %llu allocations, each failed once with an error (%d)\n",
           (unsigned long long)n, failed);
    assert_true(n > 3);
    assert_int_equal(failed, (int)n);
}

/* Writing: a small trace; a failure is reported by the call or at close. */
static bool write_trace(const char *path, char *err, size_t errlen)
{
    trace_writer_opts o;
    trace_writer_opts_default(&o);
    o.atomic = true;                    /* replaces path only at a successful close */
    trace_writer *w = trace_writer_create(path, &o, err, errlen);
    if (!w)
        return false;
    bool ok = true;
    for (int f = 0; f < 3 && ok; f++) {
        int64_t iv[8] = { 0 };
        double dv[16] = { 0 };
        for (int r = 0; r < 200 && ok; r++)         /* vxLoadIdentity: buffers grow */
            ok = trace_writer_record(w, 30, 1, iv, dv, NULL, 0, NULL);
        ok = ok && trace_writer_record(w, 8, 1, iv, dv, NULL, 0, NULL) &&   /* vxSwapBuffers */
             trace_writer_frame(w, 1, 0, 0, 0);
    }
    if (!ok) {
        snprintf(err, errlen, "%s", trace_writer_error(w));
        trace_writer_abandon(w);
        return false;
    }
    return trace_writer_close(w, err, errlen);
}

static void test_trace_writer(void **st)
{
    (void)st;
    char path[64], err[512];
    snprintf(path, sizeof path, "/tmp/vx_alloc_faults_%d.vxt", (int)getpid());
    sim_alloc_fail_at(0);
    bool first = write_trace(path, err, sizeof err);
    if (!first)
        printf("  %s\n", err);
    assert_true(first);
    uint64_t n = sim_alloc_count();
    int failed = 0;
    for (uint64_t k = 1; k <= n; k++) {
        sim_alloc_fail_at(k);
        err[0] = '\0';
        bool ok = write_trace(path, err, sizeof err);
        if (sim_alloc_failed()) {
            failed++;
            assert_false(ok);
            assert_true(err[0] != '\0');
        }
        sim_alloc_fail_at(0);
        if (!read_trace(path, err, sizeof err))
            printf("  after allocation %llu failed: %s\n", (unsigned long long)k, err);
        assert_true(read_trace(path, err, sizeof err));    /* the last good trace survives */
    }
    printf("  trace writer: %llu allocations, each failed once with an error (%d); the file"
           " written before stayed readable\n", (unsigned long long)n, failed);
    assert_true(n > 2);
    assert_int_equal(failed, (int)n);
    unlink(path);
}

/* The configuration loader: building the machine's configuration from an INI file
** and settings; a failure is an error and changes nothing already loaded. */
static const char *k_ini = "[bus]\nclock = 80 MHz\n[volchip]\nchipsets = 2\n[texchip]\nram = 32 MiB\n";

static void test_config_loader(void **st)
{
    (void)st;
    char path[64], err[512];
    snprintf(path, sizeof path, "/tmp/vx_alloc_faults_%d.ini", (int)getpid());
    FILE *f = fopen(path, "w");
    fputs(k_ini, f);
    fclose(f);
    const char *sets[] = { "host.clock=200MHz", "run.threads=1", NULL };
    sim_alloc_fail_at(0);
    cfg *good = drv_machine_config(NULL, path, sets, err, sizeof err);
    assert_non_null(good);
    uint64_t n = sim_alloc_count();
    cJSON *gj = cfg_to_json(good);
    char *want = cJSON_PrintUnformatted(gj);
    int failed = 0;
    for (uint64_t k = 1; k <= n; k++) {
        sim_alloc_fail_at(k);
        err[0] = '\0';
        cfg *c = drv_machine_config(NULL, path, sets, err, sizeof err);
        if (sim_alloc_failed()) {
            failed++;
            assert_null(c);
            if (!strstr(err, "memory"))
                printf("  allocation %llu: \"%s\"\n", (unsigned long long)k, err);
            assert_non_null(strstr(err, "memory"));
        }
        sim_alloc_fail_at(0);
        /* A load into an existing configuration that fails leaves it as it was. */
        cfg *base = drv_machine_config(NULL, path, sets, err, sizeof err);
        assert_non_null(base);
        sim_alloc_fail_at(k > 2 ? 2 : k);
        bool ok = cfg_load_string(base, "[bus]\nclock = 20 MHz\n", "extra", err, sizeof err);
        sim_alloc_fail_at(0);
        cJSON *bj = cfg_to_json(base);
        char *got = cJSON_PrintUnformatted(bj);
        if (!ok)
            assert_string_equal(got, want);
        free(got);
        cJSON_Delete(bj);
        cfg_destroy(base);
        cfg_destroy(c);
    }
    printf("  config loader: %llu allocations, each failed once with an error (%d); a failed load"
           " changed nothing\n", (unsigned long long)n, failed);
    assert_true(n > 3);
    assert_int_equal(failed, (int)n);
    free(want);
    cJSON_Delete(gj);
    cfg_destroy(good);
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_datapath_image),
        cmocka_unit_test(test_datapath_timing),
        cmocka_unit_test(test_trace_reader),
        cmocka_unit_test(test_trace_writer),
        cmocka_unit_test(test_config_loader),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
