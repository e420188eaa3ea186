/*
** tests/test_cache_sweep.c -- the traversal policy against the texture cache, on
** whole-run figures (every frame of the run, timing only):
**   - a bigger cache is never slower on the same work: texchip.ram swept from 2 to
**     256 MiB (powers of two and the points between, e.g. 48 MiB) on stream64 (its
**     3-frame orbit and an 8-frame one) and head, with driver.traversal=auto; the
**     whole-run rate may not fall by more than 1%
**     from one size to the next (issue 11, defect 4: auto took the view order at
**     48 MiB because its three-slab estimate "fit", and LRU refetched);
**   - a volume whose slab working set exceeds the cache still streams every
**     block about once per frame (tiles with aprons), at the bus-bound rate
**     within 5%: the dense 512x512x256 volume through an 8 MiB cache, and the
**     paper's 512 MB volume (1024x1024x512 8-bit) through the default 16 MiB
**     cache at 2 chipsets (issue 11, defect 3). The bus bound comes from the
**     bus model's own cost of one block's DMA (gsc_xfer_ps), not a constant;
**   - the image with tiles and aprons is bit-identical to the image without.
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

#include "tests/backend_frames.h"
#include "api/voxelator.h"
#include "bus/gsc.h"
#include "sim/cmd/scenes.h"

#define B 32

/* Whole-run figures, summed over every frame from the frame callback. */
typedef struct totals {
    int    frames;
    double sim_s, voxels, loaded, misses;
    double frame_loaded[16];
} totals;

static double counter(VXint frame, const char *name)
{
    VXcounter c;
    if (!vxGetCounterByName(frame, name, &c))
        printf("  missing counter %s\n", name);
    assert_true(vxGetCounterByName(frame, name, &c));
    return c.d;
}

static void on_frame(void *user, VXint frame)
{
    totals *t = user;
    t->sim_s += counter(frame, "summary.sim_time_s");
    t->voxels += counter(frame, "summary.voxels_processed");
    double l = counter(frame, "summary.cache.bytes_loaded");
    t->loaded += l;
    t->misses += counter(frame, "summary.cache.misses");
    if (t->frames < 16)
        t->frame_loaded[t->frames] = l;
    t->frames++;
}

static double rate(const totals *t)
{
    return t->sim_s > 0 ? t->voxels / t->sim_s : 0;
}

/* ------------------------------------------------------------ cache sweep */

/* The scene of the last run, kept: building stream64's 64 MiB volume costs more
** than its three timing-only frames, and a scene's frames set all their state. */
static vxs_scene *kept;
static char kept_name[32];

static vxs_scene *scene_for(const char *name)
{
    if (kept && strcmp(kept_name, name) == 0)
        return kept;
    vxs_scene_destroy(kept);
    char err[256];
    kept = vxs_scene_create(name, 1, err, sizeof err);
    if (!kept)
        printf("  scene %s: %s\n", name, err);
    assert_non_null(kept);
    snprintf(kept_name, sizeof kept_name, "%s", name);
    return kept;
}

static totals run_scene(const char *scene, int frames, const char *ram, const char *traversal)
{
    const vxs_scene_info *info = vxs_scene_find(scene);
    assert_non_null(info);
    char s_ram[64], s_trav[64];
    snprintf(s_ram, sizeof s_ram, "texchip.ram=%s", ram);
    snprintf(s_trav, sizeof s_trav, "driver.traversal=%s", traversal);
    const char *sets[] = { "run.image=false", "volchip.chipsets=2", s_ram, s_trav, NULL };
    VXcontext *c = vxCreateContext("vis48xp", info->width, info->height, sets);
    if (!c)
        printf("  vxCreateContext: %s\n", vxCreateError());
    assert_non_null(c);
    vxMakeCurrent(c);
    totals t;
    memset(&t, 0, sizeof t);
    vxFrameCallback(on_frame, &t);
    vxs_scene *sc = scene_for(scene);
    int n = frames > 0 ? frames : info->frames;
    for (int f = 0; f < n; f++) {
        vxs_scene_frame(sc, f, n);
        vxSwapBuffers();
    }
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    assert_int_equal(t.frames, n);
    return t;
}

static const char *const sweep_sizes[] = {
    "2MiB", "3MiB", "4MiB", "6MiB", "8MiB", "12MiB", "16MiB", "24MiB", "32MiB", "48MiB",
    "64MiB", "96MiB", "128MiB", "192MiB", "256MiB",
};
#define NSIZES (sizeof sweep_sizes / sizeof sweep_sizes[0])

/* frames 0: the scene's own count (an orbit of that many views). */
static void sweep(const char *scene, int frames)
{
    printf("  %s, %d frames, 2 chipsets, driver.traversal=auto, whole run:\n", scene,
           frames ? frames : vxs_scene_find(scene)->frames);
    double prev = 0, worst = 0;
    const char *worst_at = "";
    for (size_t i = 0; i < NSIZES; i++) {
        totals t = run_scene(scene, frames, sweep_sizes[i], "auto");
        double r = rate(&t);
        double change = prev > 0 ? (r - prev) / prev : 0;
        printf("    texchip.ram=%-7s %7.1f M voxels/s  %6.2f MB loaded per frame  (%+.2f%%)\n",
               sweep_sizes[i], r / 1e6, t.loaded / t.frames / 1e6, 100 * change);
        if (change < worst) {
            worst = change;
            worst_at = sweep_sizes[i];
        }
        prev = r;
    }
    printf("  largest fall from one size to the next: %.2f%% (at %s; allowed 1%%)\n", 100 * worst,
           *worst_at ? worst_at : "none");
    assert_true(worst >= -0.01);
}

static void test_sweep_stream64(void **st)
{
    (void)st;
    sweep("stream64", 0);
    sweep("stream64", 8);       /* more views of the orbit */
}

static void test_sweep_head(void **st)
{
    (void)st;
    sweep("head", 0);
}

/* The boundary of the issue: at 48 MiB auto is as fast as the best fixed order. */
static void test_auto_at_boundary(void **st)
{
    (void)st;
    static const char *const trav[] = { "view", "cache", "tile" };
    totals a = run_scene("stream64", 0, "48MiB", "auto");
    double best = 0;
    for (int i = 0; i < 3; i++) {
        totals t = run_scene("stream64", 0, "48MiB", trav[i]);
        printf("  stream64, texchip.ram=48MiB, traversal=%-5s: %.1f M voxels/s\n", trav[i],
               rate(&t) / 1e6);
        if (rate(&t) > best)
            best = rate(&t);
        printf("  auto: %.1f M voxels/s, %.2f%% of the best fixed policy so far\n",
               rate(&a) / 1e6, 100 * rate(&a) / best);
        assert_true(rate(&a) >= 0.99 * best);
    }
}

/* ------------------------------------------------ streaming past the cache */

/* A dense volume cut straight into 32^3 blocks. The blocks share `distinct`
** storage blocks (the cache tags blocks by pointer and index, the host addresses
** are synthetic, and timing-only counting reads no voxels), so 512 MB needs no
** 512 MB of memory. Every voxel is >= 8: no block is empty under the LUT below. */
typedef struct volume {
    int      nx, ny, nz, count;
    uint8_t *storage;
    void   **ptr;
    VXenum  *act;
    VXsizei *size;
} volume;

static void volume_build(volume *v, int nx, int ny, int nz, int distinct)
{
    memset(v, 0, sizeof *v);
    v->nx = nx;
    v->ny = ny;
    v->nz = nz;
    v->count = (nx / B) * (ny / B) * (nz / B);
    size_t bb = (size_t)B * B * B;
    v->storage = malloc(bb * (size_t)distinct);
    v->ptr = malloc(sizeof *v->ptr * (size_t)v->count);
    v->act = malloc(sizeof *v->act * (size_t)v->count);
    v->size = malloc(sizeof *v->size * (size_t)v->count);
    assert_true(v->storage && v->ptr && v->act && v->size);
    for (size_t i = 0; i < bb * (size_t)distinct; i++)
        v->storage[i] = (uint8_t)(8 + (i * 2654435761u >> 7) % 240);
    for (int b = 0; b < v->count; b++) {
        v->ptr[b] = v->storage + bb * (size_t)(b % distinct);
        v->act[b] = VX_RENDER_UNCOMPRESSED;
        v->size[b] = (VXsizei)bb;
    }
}

static void volume_free(volume *v)
{
    free(v->storage);
    free(v->ptr);
    free(v->act);
    free(v->size);
}

/* An orthographic view straight down -z at a quarter of a pixel per voxel column,
** tilted a little so the view is not axis-aligned. */
static void setup(const volume *v, int w, int h)
{
    vxVolumeSize(v->nx, v->ny, v->nz);
    vxVolumeFormat(VX_INTENSITY8);
    double r = 0.5 * sqrt((double)v->nx * v->nx + (double)v->ny * v->ny + (double)v->nz * v->nz);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-r, r, -r, r, -4 * r, 4 * r);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxRotated(10, 1, 0, 0);
    vxRotated(15, 0, 1, 0);
    vxTranslated(-0.5 * v->nx, -0.5 * v->ny, -0.5 * v->nz);
    vxViewport(0, 0, w, h);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    static float lut[256 * 4];
    for (int i = 0; i < 256; i++) {
        lut[4 * i + 0] = (float)i / 255.0f;
        lut[4 * i + 1] = 0.5f;
        lut[4 * i + 2] = 1.0f - (float)i / 255.0f;
        lut[4 * i + 3] = 0.02f + 0.1f * (float)i / 255.0f;
    }
    vxLookupTable(256, VX_FLOAT, lut);
}

typedef struct stream_result {
    totals t;
    double bound_raw, bound_loaded;     /* voxels/s the bus alone allows */
    double block_dma_s;                 /* one raw block's DMA, from the bus model */
} stream_result;

static stream_result run_volume(const volume *v, int frames, const char *const *settings)
{
    VXcontext *c = vxCreateContext("vis48xp", 256, 256, settings);
    if (!c)
        printf("  vxCreateContext: %s\n", vxCreateError());
    assert_non_null(c);
    vxMakeCurrent(c);
    stream_result r;
    memset(&r, 0, sizeof r);
    vxFrameCallback(on_frame, &r.t);
    setup(v, 256, 256);
    for (int f = 0; f < frames; f++) {
        vxClear(VX_COLOR_BUFFER_BIT);
        vxDrawVolume(v->count, (const void *const *)v->ptr, v->act, v->size);
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        vxSwapBuffers();
    }
    vxFinish();
    /* The bus model's cost of one page-aligned raw block by DMA, unloaded. */
    drv_machine *m = drv_backend_machine(vx_context_backend(c));
    assert_non_null(m);
    gsc_xfer x = { GSC_DMA, GSC_WRITE, 0, (uint64_t)B * B * B, NULL, NULL, 0 };
    r.block_dma_s = (double)gsc_xfer_ps(&m->bus_p, &x) / 1e12;
    double frame_voxels = r.t.voxels / r.t.frames;
    r.bound_raw = frame_voxels / (v->count * r.block_dma_s);
    double per_byte = r.block_dma_s / (double)x.bytes;
    r.bound_loaded = r.t.voxels / (r.t.loaded * per_byte);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return r;
}

static void check_streams_once(const char *what, const volume *v, const char *const *settings,
                               int frames)
{
    stream_result r = run_volume(v, frames, settings);
    double raw = (double)v->count * B * B * B;
    double rr = rate(&r.t);
    printf("  %s:\n", what);
    printf("    %.1f M voxels/s over the run (%d frames); %.3f raw volumes loaded per frame"
           " (%.1f MB of %.1f MB)\n", rr / 1e6, r.t.frames, r.t.loaded / r.t.frames / raw,
           r.t.loaded / r.t.frames / 1e6, raw / 1e6);
    for (int f = 0; f < r.t.frames && f < 16; f++)
        printf("      frame %d: %.4f volumes loaded\n", f, r.t.frame_loaded[f] / raw);
    printf("    bus bound: raw voxels %.1f M voxels/s (one %d-byte block DMA = %.2f us);"
           " for the bytes loaded (aprons included) %.1f M voxels/s\n", r.bound_raw / 1e6,
           B * B * B, r.block_dma_s * 1e6, r.bound_loaded / 1e6);
    printf("    measured / raw bound = %.3f, measured / loaded-bytes bound = %.3f\n",
           rr / r.bound_raw, rr / r.bound_loaded);
    /* Every block crosses the bus about once per frame (aprons: a few percent). */
    for (int f = 0; f < r.t.frames && f < 16; f++) {
        assert_true(r.t.frame_loaded[f] >= raw);
        assert_true(r.t.frame_loaded[f] <= 1.05 * raw);
    }
    /* Within 5% of the bound of raw voxels (the stricter of the two). */
    assert_true(rr >= 0.95 * r.bound_raw);
    assert_true(rr <= 1.01 * r.bound_loaded);
}

static void test_stream_small_cache(void **st)
{
    (void)st;
    volume v;
    volume_build(&v, 512, 512, 256, 2048);
    /* 8 MiB of texture RAM = 4 MiB effective = 128 slots: a slab of the 16x16x8
    ** grid is 128 blocks, three of them 384. */
    const char *sets[] = { "run.image=false", "volchip.chipsets=2", "texchip.ram=8MiB", NULL };
    check_streams_once("dense 512x512x256 8-bit (64 MiB), texchip.ram=8MiB, 2 chipsets", &v, sets, 3);
    volume_free(&v);
}

static void test_stream_512mb(void **st)
{
    (void)st;
    volume v;
    volume_build(&v, 1024, 1024, 512, 64);
    /* 32x32x16 blocks; the thinnest slab is 512 blocks, three 1536 > 512 slots. */
    const char *sets[] = { "run.image=false", "volchip.chipsets=2", NULL };
    check_streams_once("the paper's 512 MB volume (1024x1024x512 8-bit), default 16 MiB cache,"
                       " 2 chipsets", &v, sets, 3);
    volume_free(&v);
}

/* The image with tiles and aprons is the image without: the chip reads the same
** voxels, from the block's apron instead of the neighbour's slot. */
static uint8_t *render_head(const char *ram, const char *traversal, double *loaded)
{
    char s_ram[64], s_trav[64], err[256];
    snprintf(s_ram, sizeof s_ram, "texchip.ram=%s", ram);
    snprintf(s_trav, sizeof s_trav, "driver.traversal=%s", traversal);
    const char *sets[] = { s_ram, s_trav, NULL };
    VXcontext *c = vxCreateContext("vis48xp", 96, 96, sets);
    assert_non_null(c);
    vxMakeCurrent(c);
    totals t;
    memset(&t, 0, sizeof t);
    vxFrameCallback(on_frame, &t);
    vxs_scene *sc = vxs_scene_create("head", 2, err, sizeof err);
    assert_non_null(sc);
    vxs_scene_frame(sc, 1, 4);
    uint8_t *px = malloc(96 * 96 * 4);
    assert_non_null(px);
    vxReadPixels(0, 0, 96, 96, VX_RGBA, VX_UNSIGNED_BYTE, px);
    vxSwapBuffers();
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxs_scene_destroy(sc);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    *loaded = t.loaded;
    return px;
}

static void test_image_unchanged(void **st)
{
    (void)st;
    double a_loaded, b_loaded;
    uint8_t *a = render_head("32MiB", "view", &a_loaded);
    uint8_t *b = render_head("2MiB", "tile", &b_loaded);
    printf("  head at 128^3: view order, 32 MiB: %.0f B loaded; tiles with aprons, 2 MiB: %.0f B"
           " loaded; images %s\n", a_loaded, b_loaded,
           memcmp(a, b, 96 * 96 * 4) == 0 ? "identical" : "DIFFER");
    long lit = 0;
    for (int i = 0; i < 96 * 96 * 4; i++)
        lit += a[i] != 0;
    printf("  non-zero bytes in the image: %ld\n", lit);
    assert_true(lit > 1000);
    assert_true(b_loaded != a_loaded);      /* another layout really ran */
    assert_memory_equal(a, b, 96 * 96 * 4);
    free(a);
    free(b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_stream_small_cache),
        cmocka_unit_test(test_stream_512mb),
        cmocka_unit_test(test_image_unchanged),
        cmocka_unit_test(test_auto_at_boundary),
        cmocka_unit_test(test_sweep_stream64),
        cmocka_unit_test(test_sweep_head),
    };
    int failed = cmocka_run_group_tests(tests, NULL, NULL);
    vxs_scene_destroy(kept);
    return failed;
}
