/*
** tests/figures/test_volume_figures.c -- the volume board's figures, measured by
** the model (paper s5, /work/shared/docs/hardware-facts.md), each printed next to
** its expected value:
**   - the dense 64 MB volume streamed through the 16 MB cache every frame: the
**     GSC-2X bus is the bound at about 235-255 M voxels/s (2 and 4 chipsets);
**   - the GSC-2X sustains 240 +/- 5 MB/s of block DMA as seen from the board;
**   - a small resident volume, cache warm: one chipset >= 195 M voxels/s (paper:
**     >= 200), two >= 1.8x, four: whatever saturates, named;
**   - a faster bus raises the bus-bound ceiling; a 64 MB cache makes the 64 MB
**     volume resident and the bottleneck moves to the volume chips.
** Scenes are built here, procedurally; the dense ones run timing-only
** (run.image=false), which counts the same work without computing colours.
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
#include "api/vx_backend.h"
#include "driver/vis48xp/report.h"
#include "sim/stats.h"

#define B 32

/* A volume cut straight into 32^3 blocks (no linear copy: the dense one is 64 MiB). */
typedef struct volume {
    int      nx, ny, nz, count;
    uint8_t *storage;
    void   **ptr;
    VXenum  *act;
    VXsizei *size;
} volume;

/* Smooth noise, separable so 64 M voxels build in well under a second; every voxel
** is >= 8, so with the LUT below every voxel has some opacity (no empty block). */
static void volume_build(volume *v, int nx, int ny, int nz)
{
    memset(v, 0, sizeof *v);
    v->nx = nx;
    v->ny = ny;
    v->nz = nz;
    int nbx = nx / B, nby = ny / B, nbz = nz / B;
    v->count = nbx * nby * nbz;
    size_t bb = (size_t)B * B * B;
    v->storage = malloc(bb * (size_t)v->count);
    v->ptr = malloc(sizeof *v->ptr * (size_t)v->count);
    v->act = malloc(sizeof *v->act * (size_t)v->count);
    v->size = malloc(sizeof *v->size * (size_t)v->count);
    assert_true(v->storage && v->ptr && v->act && v->size);
    uint8_t tx[4096], ty[4096], tz[4096];
    for (int i = 0; i < 4096; i++) {
        tx[i] = (uint8_t)(40 + 38 * sin(i * 0.043));
        ty[i] = (uint8_t)(40 + 38 * sin(i * 0.061 + 1));
        tz[i] = (uint8_t)(40 + 38 * sin(i * 0.029 + 2));
    }
    for (int bz = 0; bz < nbz; bz++)
        for (int by = 0; by < nby; by++)
            for (int bx = 0; bx < nbx; bx++) {
                int b = bx + nbx * (by + nby * bz);
                uint8_t *p = v->storage + bb * (size_t)b;
                for (int z = 0; z < B; z++)
                    for (int y = 0; y < B; y++) {
                        uint8_t *row = p + B * (y + B * z);
                        int yz = ty[by * B + y] + tz[bz * B + z];
                        for (int x = 0; x < B; x++)
                            row[x] = (uint8_t)(8 + (tx[bx * B + x] + yz) * 247 / 234 % 248);
                    }
                v->ptr[b] = p;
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

/* An orthographic view straight down -z, one pixel per voxel column, so every ray
** takes nz samples: samples = voxels. */
static void setup(const volume *v)
{
    vxVolumeSize(v->nx, v->ny, v->nz);
    vxVolumeFormat(VX_INTENSITY8);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-0.5, v->nx - 0.5, -0.5, v->ny - 0.5, -2.0 * v->nz, 2.0 * v->nz);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxViewport(0, 0, v->nx, v->ny);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    /* Every entry somewhat opaque. */
    static float lut[65536 * 4];
    for (int i = 0; i < 65536; i++) {
        lut[4 * i + 0] = (float)i / 65535.0f;
        lut[4 * i + 1] = 0.5f;
        lut[4 * i + 2] = 1.0f - (float)i / 65535.0f;
        lut[4 * i + 3] = 0.02f + 0.1f * (float)i / 65535.0f;
    }
    vxLookupTable(65536, VX_FLOAT, lut);
}

typedef struct run_result {
    double vps, sim_s, bus_util, loaded, misses, mbps;
    double vol_busy[8], tex_busy, ras_max, imbalance;
    int    chipsets;
    double loaded_run;              /* bytes loaded over the whole run */
    char   bottleneck[192];
} run_result;

static double get(const stats *s, const char *k)
{
    double v = -1;
    if (!stats_get_f64(s, k, &v))
        printf("  missing %s\n", k);
    assert_true(stats_get_f64(s, k, &v));
    return v;
}

/* Draw `frames` frames of v on a board with the given settings and report the
** steady state: frames `at` .. frames-1 together (the board is pipelined, the
** host issues frame n+1 while the board finishes frame n, so one frame's window
** is not its own work; the windows tile time, so their sum is). Rates are over
** the summed windows, fractions time-weighted, bytes and misses per frame. */
static run_result run(const volume *v, int frames, int at, const char *const *settings)
{
    VXcontext *c = vxCreateContext("vis48xp", v->nx, v->ny, settings);
    if (!c)
        printf("  vxCreateContext: %s\n", vxCreateError());
    assert_non_null(c);
    vxMakeCurrent(c);
    setup(v);
    for (int f = 0; f < frames; f++) {
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        vxDrawVolume(v->count, (const void *const *)v->ptr, v->act, v->size);
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        vxSwapBuffers();
    }
    vxFinish();
    vx_backend *be = vx_context_backend(c);
    assert_int_equal(be_frame_count(be), frames);
    assert_true(at >= 0 && at < frames);
    run_result r;
    memset(&r, 0, sizeof r);
    const stats *s = NULL;
    double n = frames - at, voxels = 0;
    for (int f = 0; f < frames; f++)
        r.loaded_run += get(be_frame_stats_at(be, (size_t)f), "summary.cache.bytes_loaded");
    for (int f = at; f < frames; f++) {
        s = be_frame_stats_at(be, (size_t)f);
        assert_non_null(s);
        double t = get(s, "summary.sim_time_s");
        r.sim_s += t;
        voxels += get(s, "summary.voxels_per_s") * t;
        r.bus_util += get(s, "summary.bus.utilization") * t;
        r.loaded += get(s, "summary.cache.bytes_loaded");
        r.misses += get(s, "summary.cache.misses");
        r.chipsets = (int)get(s, "volchip.chipsets");
        for (int i = 0; i < r.chipsets && i < 8; i++) {
            char k[48];
            snprintf(k, sizeof k, "chips.volchip%d.busy_frac", i);
            r.vol_busy[i] += get(s, k) * t;
        }
        r.tex_busy += get(s, "texchip.busy_frac_max") * t;
        r.ras_max += get(s, "raster.busy_frac_max") * t;
        r.imbalance += get(s, "raster.imbalance") / n;
    }
    double T = r.sim_s;
    r.vps = T > 0 ? voxels / T : 0;
    r.mbps = T > 0 ? r.loaded / T / 1e6 : 0;
    r.bus_util /= T;
    r.tex_busy /= T;
    r.ras_max /= T;
    for (int i = 0; i < r.chipsets && i < 8; i++)
        r.vol_busy[i] /= T;
    r.sim_s = T / n;
    r.loaded /= n;
    r.misses /= n;
    snprintf(r.bottleneck, sizeof r.bottleneck, "%s", stats_get_str(s, "summary.bottleneck"));
    printf("    %d chipset(s), frames %d-%d: %.1f M voxels/s, %.3f ms a frame; bus %.3f busy, %.1f MB/s loaded,"
           " misses %.0f a frame\n", r.chipsets, at, frames - 1, r.vps / 1e6, r.sim_s * 1e3, r.bus_util, r.mbps, r.misses);
    printf("      busy: volchips");
    for (int i = 0; i < r.chipsets && i < 8; i++)
        printf(" %.3f", r.vol_busy[i]);
    printf(", texture RAM %.3f, rasterizers max %.3f (imbalance %.3f), host %.3f\n", r.tex_busy,
           r.ras_max, r.imbalance, get(s, "chips.host.busy_frac"));
    printf("      bottleneck of the last frame: %s\n", r.bottleneck);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return r;
}

static volume dense;
static run_result dense4;           /* 4 chipsets at 40 MHz, shared by two tests */
static bool have_dense4;

static int setup_dense(void **st)
{
    (void)st;
    volume_build(&dense, 512, 512, 256);     /* 64 MiB: 2048 blocks */
    return 0;
}

static int teardown_dense(void **st)
{
    (void)st;
    volume_free(&dense);
    return 0;
}

static void test_dense_bus_bound(void **st)
{
    (void)st;
    printf("  dense 512x512x256 8-bit (64 MiB) through the 16 MiB cache, frames 1-2 (steady state):\n");
    const char *s2[] = { "run.image=false", "volchip.chipsets=2", NULL };
    const char *s4[] = { "run.image=false", "volchip.chipsets=4", NULL };
    run_result a = run(&dense, 3, 1, s2);
    run_result b = run(&dense, 3, 1, s4);
    dense4 = b;
    have_dense4 = true;
    printf("  measured %.1f (2 chipsets) and %.1f (4 chipsets) M voxels/s; expected 235-255"
           " (paper s5: the GSC-2X tops out at about 250)\n", a.vps / 1e6, b.vps / 1e6);
    assert_true(a.vps >= 235e6 && a.vps <= 255e6);
    assert_true(b.vps >= 235e6 && b.vps <= 255e6);
    assert_non_null(strstr(a.bottleneck, "GSC-2X bus"));
    assert_non_null(strstr(b.bottleneck, "GSC-2X bus"));
    /* Every block crosses the bus once per frame: the traversal's working set fits
    ** (over the whole run: a pipelined frame's window holds the next one's first loads). */
    printf("  bytes loaded over the 3 frames: %.0f = %.4f x 3 volumes\n", a.loaded_run,
           a.loaded_run / (3 * 64.0 * 1024 * 1024));
    assert_true(a.loaded_run == 3 * 64.0 * 1024 * 1024);
    /* The board's view of the bus: block bytes arriving per second. */
    printf("  GSC-2X sustained block DMA seen from the board: %.1f MB/s (expected 240 +/- 5)\n", a.mbps);
    assert_true(a.mbps >= 235 && a.mbps <= 245);
}

static void test_faster_bus_and_bigger_cache(void **st)
{
    (void)st;
    const char *base[] = { "run.image=false", "volchip.chipsets=4", NULL };
    const char *fast[] = { "run.image=false", "volchip.chipsets=4", "bus.clock=80MHz", NULL };
    printf("  bus clock 40 MHz vs 80 MHz, 4 chipsets:\n");
    run_result a = have_dense4 ? dense4 : run(&dense, 3, 1, base);
    run_result b = run(&dense, 3, 1, fast);
    printf("  ceiling %.1f -> %.1f M voxels/s (x%.2f; expected to rise, up to 2x)\n",
           a.vps / 1e6, b.vps / 1e6, b.vps / a.vps);
    assert_true(b.vps > 1.6 * a.vps);
    assert_true(b.vps < 2.05 * a.vps);
    const char *big[] = { "run.image=false", "volchip.chipsets=2", "texchip.ram=128MiB", NULL };
    printf("  texture RAM 128 MiB (64 MiB effective), 2 chipsets, frames 1-2 (steady state):\n");
    run_result c = run(&dense, 3, 1, big);
    printf("  resident: misses %.0f, %.1f M voxels/s, bottleneck \"%s\" (expected the volume chips)\n",
           c.misses, c.vps / 1e6, c.bottleneck);
    assert_true(c.misses == 0);
    assert_non_null(strstr(c.bottleneck, "volume chips"));
    assert_true(c.vps > 360e6);
}

static void test_resident_scaling(void **st)
{
    (void)st;
    volume v;
    volume_build(&v, 128, 128, 128);
    const char *s1[] = { "run.image=false", "volchip.chipsets=1", NULL };
    const char *s2[] = { "run.image=false", "volchip.chipsets=2", NULL };
    const char *s4[] = { "run.image=false", "volchip.chipsets=4", NULL };
    printf("  resident 128^3, frames 1-2 (cache warm):\n");
    run_result a = run(&v, 3, 1, s1);
    run_result b = run(&v, 3, 1, s2);
    run_result c = run(&v, 3, 1, s4);
    printf("  1 chipset: %.1f M voxels/s (expected >= 195; paper: >= 200 per chipset)\n", a.vps / 1e6);
    printf("  2 chipsets: %.1f M voxels/s = x%.2f (expected >= 1.8)\n", b.vps / 1e6, b.vps / a.vps);
    printf("  4 chipsets: %.1f M voxels/s = x%.2f; saturated: %s\n", c.vps / 1e6, c.vps / a.vps,
           c.bottleneck);
    assert_true(a.misses == 0 && b.misses == 0 && c.misses == 0);
    assert_true(a.vps >= 195e6);
    assert_non_null(strstr(a.bottleneck, "volume chips"));
    assert_true(b.vps >= 1.8 * a.vps);
    assert_true(c.vps >= b.vps);
    assert_true(c.bottleneck[0] != '\0' && strstr(c.bottleneck, "none") == NULL);
    volume_free(&v);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_resident_scaling),
        cmocka_unit_test_setup_teardown(test_dense_bus_bound, setup_dense, teardown_dense),
        cmocka_unit_test_setup_teardown(test_faster_bus_and_bigger_cache, setup_dense, teardown_dense),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
