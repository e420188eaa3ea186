/*
** tests/test_driver.c -- driver/vis48xp/driver.c through the API: machine creation from
** defaults, INI files and settings (and every error), the image bit-identical
** whatever the chip count and timing, repeatable statistics, empty and skipped
** blocks, LUT downloads, compressed blocks, the accumulation path, geometry and
** clears, frames and their accessors.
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

#include "tests/backend_frames.h"
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "driver/vis48xp/driver.h"
#include "driver/vis48xp/machine.h"
#include "chips/volchip.h"
#include "driver/vis48xp/report.h"
#include "sim/config.h"
#include "sim/stats.h"

#define N 64            /* test volume edge: 2x2x2 blocks of 32 */
#define W 64

static VXcontext *ctx_new(const char *const *settings)
{
    VXcontext *c = vxCreateContext("vis48xp", W, W, settings);
    if (!c)
        printf("vxCreateContext: %s\n", vxCreateError());
    assert_non_null(c);
    vxMakeCurrent(c);
    return c;
}

static void ctx_free(VXcontext *c)
{
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

static vx_backend *be(void)
{
    vx_backend *b = vx_context_backend(vxGetCurrentContext());
    assert_true(drv_is_backend(b));
    return b;
}

static double stat(const char *name)
{
    const stats *s = be_frame_stats(be());
    assert_non_null(s);
    double v = -1;
    if (!stats_get_f64(s, name, &v))
        printf("  missing statistic %s\n", name);
    assert_true(stats_get_f64(s, name, &v));
    return v;
}

/* A ball of intensity in a 64^3 volume: the corner blocks hold only zeros when
** `hollow_corners`, else a gentle ramp everywhere. */
static uint8_t *make_data(bool hollow_corners)
{
    uint8_t *d = malloc((size_t)N * N * N);
    assert_non_null(d);
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                double x = i - 31.5, y = j - 31.5, z = k - 31.5;
                double r = sqrt(x * x + y * y + z * z);
                int v = (int)(200 - 5 * r);
                if (!hollow_corners)
                    v = 40 + (i + 2 * j + 3 * k) % 100;
                d[i + N * (j + N * k)] = (uint8_t)(v < 0 ? 0 : v);
            }
    return d;
}

static void setup_view(void)
{
    vxVolumeSize(N, N, N);
    vxVolumeFormat(VX_INTENSITY8);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-48, 48, -48, 48, -200, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxRotated(25, 1, 0.5, 0);
    vxTranslated(-31.5, -31.5, -31.5);
    vxViewport(0, 0, W, W);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    vxClearColor(0, 0, 0, 0);
}

static void draw(const VXUblocks *b)
{
    vxDrawVolume(b->count, (const void *const *)b->blocks, b->actions, b->sizes);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
}

/* One frame: clear, volume, swap; then wait for the board, so the frame has
** closed and its statistics cover it alone. */
static void frame(const VXUblocks *b)
{
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    draw(b);
    vxSwapBuffers();
    vxFinish();
}

static void build(VXUblocks *b, const uint8_t *d)
{
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, N, N, N, d, NULL, 32, b), VX_NO_ERROR);
}

static void test_create_defaults(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(NULL);
    VXint v = 0;
    vxGetIntegerv(VX_BLOCK_SIZE, &v);
    assert_int_equal(v, 32);
    vxGetIntegerv(VX_LUT_SIZE, &v);
    assert_int_equal(v, 65536);
    printf("  renderer: %s\n", vxGetString(VX_RENDERER));
    assert_non_null(strstr(vxGetString(VX_RENDERER), "VISUALIZE-48XP"));
    const cfg *cf = be_config(be());
    assert_non_null(cf);
    assert_int_equal(cfg_u64(cf, "volchip", "chipsets"), 1);
    assert_int_equal(cfg_u64(cf, "bus", "clock"), 40000000);
    assert_true(cfg_bool(cf, "run", "image"));
    assert_int_equal(be_frame_count(be()), 0);
    assert_null(be_frame_stats(be()));
    /* Every section of the machine is in the registry. */
    size_t n;
    const cfg_section *const *secs = drv_machine_sections(&n);
    printf("  sections:");
    for (size_t i = 0; i < n; i++)
        printf(" [%s]", secs[i]->name);
    printf("\n");
    assert_true(n >= 10);
    ctx_free(c);
}

/* The parameter tables of docs/driver.md ("`[host]`", "`[driver]`") list real keys:
** every key in them exists in that section of the machine, and the [driver] table
** lists every key of [driver]. (It once listed [driver] lut_entry_bytes and
** lut_entries, which are not keys: the LUT is lutmem.entries and precision.lut_bits.) */
static void test_driver_doc_keys(void **st)
{
    (void)st;
    FILE *f = fopen("docs/driver.md", "r");
    assert_non_null(f);
    size_t n;
    const cfg_section *const *secs = drv_machine_sections(&n);
    char line[1024];
    const cfg_section *cur = NULL;
    int rows = 0, listed_driver = 0;
    bool in_table = false;
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '`' && line[1] == '[') {
            char name[64] = "", whole[96];
            if (sscanf(line, "`[%63[a-z0-9_]]`", name) == 1 &&
                snprintf(whole, sizeof whole, "`[%s]`\n", name) > 0 && strcmp(line, whole) == 0) {
                cur = NULL;
                for (size_t i = 0; i < n; i++)
                    if (strcmp(secs[i]->name, name) == 0)
                        cur = secs[i];
                printf("  docs/driver.md table [%s]%s\n", name, cur ? "" : ": NO SUCH SECTION");
                assert_non_null(cur);
                in_table = false;
            }
            continue;
        }
        if (!cur)
            continue;
        if (strncmp(line, "| key |", 7) == 0 || strncmp(line, "|---", 4) == 0) {
            in_table = true;
            continue;
        }
        if (line[0] != '|') {
            if (in_table)
                cur = NULL;             /* the table ended */
            continue;
        }
        char key[64];
        assert_int_equal(sscanf(line, "| %63[a-z0-9_] |", key), 1);
        bool found = false;
        for (size_t i = 0; i < cur->nparams; i++)
            found |= strcmp(cur->params[i].key, key) == 0;
        if (!found)
            printf("  docs/driver.md lists [%s] %s, which is not a key\n", cur->name, key);
        assert_true(found);
        rows++;
        listed_driver += strcmp(cur->name, "driver") == 0;
    }
    fclose(f);
    const cfg_section *drv = NULL;
    for (size_t i = 0; i < n; i++)
        if (strcmp(secs[i]->name, "driver") == 0)
            drv = secs[i];
    assert_non_null(drv);
    printf("  %d keys listed, all real; [driver]: %d of %zu keys listed\n", rows, listed_driver, drv->nparams);
    assert_int_equal((size_t)listed_driver, drv->nparams);
}

static void test_create_errors(void **st)
{
    (void)st;
    char err[512];
    const char *bad1[] = { "volchip.chipsets=0", NULL };
    assert_null(vxCreateContext("vis48xp", W, W, bad1));
    printf("  %s\n", vxCreateError());
    assert_non_null(strstr(vxCreateError(), "chipsets"));
    const char *bad2[] = { "nosuch.key=1", NULL };
    assert_null(vxCreateContext("vis48xp", W, W, bad2));
    printf("  %s\n", vxCreateError());
    assert_non_null(strstr(vxCreateError(), "nosuch"));
    /* The LUT's size is lutmem.entries (docs/driver.md, docs/chips.md): its range
    ** [65536, 16777216] and its relation (a power of two) are checked, and a size in
    ** range is what the board reports as VX_LUT_SIZE. The names docs/driver.md once
    ** listed ([driver] lut_entries, lut_entry_bytes) are not keys. */
    static const char *const lut_bad[][2] = {
        { "lutmem.entries=32768", "out of range [65536, 16777216]" },
        { "lutmem.entries=33554432", "out of range [65536, 16777216]" },
        { "lutmem.entries=100000", "not a power of two" },
        { "driver.lut_entries=65536", "unknown key" },
        { "driver.lut_entry_bytes=4", "unknown key" },
    };
    for (size_t i = 0; i < sizeof lut_bad / sizeof lut_bad[0]; i++) {
        const char *set[] = { lut_bad[i][0], NULL };
        assert_null(vxCreateContext("vis48xp", W, W, set));
        printf("  %s: %s\n", lut_bad[i][0], vxCreateError());
        assert_non_null(strstr(vxCreateError(), lut_bad[i][1]));
        assert_non_null(strstr(vxCreateError(), i < 3 ? "entries" : "lut_entr"));
    }
    const char *lut_ok[] = { "lutmem.entries=131072", NULL };
    VXcontext *cl = vxCreateContext("vis48xp", W, W, lut_ok);
    assert_non_null(cl);
    vxMakeCurrent(cl);
    VXint lut_size = 0;
    vxGetIntegerv(VX_LUT_SIZE, &lut_size);
    printf("  lutmem.entries=131072: VX_LUT_SIZE %d\n", (int)lut_size);
    assert_int_equal(lut_size, 131072);
    vxMakeCurrent(NULL);
    vxDestroyContext(cl);
    const char *bad4[] = { "texchip.copies=4", NULL };
    assert_null(vxCreateContext("vis48xp", W, W, bad4));
    printf("  %s\n", vxCreateError());
    assert_null(vxCreateContext("/nonexistent/machine.ini", W, W, NULL));
    printf("  %s\n", vxCreateError());
    assert_non_null(strstr(vxCreateError(), "/nonexistent/machine.ini"));
    /* The backend constructor itself: drawable range, NULL err buffer. */
    assert_null(drv_backend_create(NULL, NULL, 0, 10, NULL, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "drawable"));
    assert_null(drv_backend_create(NULL, NULL, 10, 99999, NULL, NULL, 0));
}

static void test_ini_file(void **st)
{
    (void)st;
    char path[] = "/tmp/vxsim_drv_test_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    fprintf(f, "[volchip]\nchipsets = 3\n[texchip]\npolicy = fifo\n");
    fclose(f);
    const char *set[] = { "volchip.clock=120MHz", NULL };
    VXcontext *c = vxCreateContext(path, W, W, set);
    if (!c)
        printf("  %s\n", vxCreateError());
    assert_non_null(c);
    vxMakeCurrent(c);
    const cfg *cf = be_config(be());
    assert_int_equal(cfg_u64(cf, "volchip", "chipsets"), 3);
    assert_int_equal(cfg_u64(cf, "volchip", "clock"), 120000000);
    assert_int_equal(cfg_enum(cf, "texchip", "policy"), 1);
    ctx_free(c);
    /* A bad line: the error names file and line. */
    f = fopen(path, "w");
    fprintf(f, "[volchip]\nchipsets = 2\nvoxels_per_clock = many\n");
    fclose(f);
    assert_null(vxCreateContext(path, W, W, NULL));
    printf("  %s\n", vxCreateError());
    assert_non_null(strstr(vxCreateError(), path));
    assert_non_null(strstr(vxCreateError(), ":3"));
    remove(path);
}

/* The ball with the high corner block (block 7) all zero. */
static uint8_t *make_data_corner_empty(void)
{
    uint8_t *d = make_data(true);
    for (int k = 32; k < N; k++)
        for (int j = 32; j < N; j++)
            for (int i = 32; i < N; i++)
                d[i + N * (j + N * k)] = 0;
    return d;
}

/* Render the scene at a chip count / timing setting; returns the image. */
static uint8_t *render(const char *const *settings, const uint8_t *d, int frames, char **json)
{
    VXcontext *c = ctx_new(settings);
    setup_view();
    VXUblocks b;
    build(&b, d);
    for (int i = 0; i < frames; i++)
        frame(&b);
    uint8_t *img = malloc(W * W * 4);
    vxReadPixels(0, 0, W, W, VX_RGBA, VX_UNSIGNED_BYTE, img);
    if (json) {
        cJSON *j = stats_to_json(be_frame_stats(be()));
        /* Wall-clock figures differ between runs by nature. */
        cJSON *host = cJSON_GetObjectItem(j, "host");
        cJSON_DeleteItemFromObject(host, "wall_s");
        cJSON_DeleteItemFromObject(host, "real_time_factor");
        *json = cJSON_PrintUnformatted(j);
        cJSON_Delete(j);
    }
    vxuFreeBlocks(&b);
    ctx_free(c);
    return img;
}

static void test_image_independent_of_timing(void **st)
{
    (void)st;
    uint8_t *d = make_data(true);
    const char *s1[] = { "volchip.chipsets=1", NULL };
    const char *s2[] = { "volchip.chipsets=2", NULL };
    const char *s4[] = { "volchip.chipsets=4", "bus.clock=80MHz", "texchip.policy=random",
                         "host.irq_latency=50us", "raster.queue_depth=1", NULL };
    char *j1, *j1b;
    uint8_t *a = render(s1, d, 1, &j1);
    uint8_t *b = render(s2, d, 1, NULL);
    uint8_t *c = render(s4, d, 1, NULL);
    uint8_t *a2 = render(s1, d, 1, &j1b);
    long lit = 0;
    for (int i = 0; i < W * W * 4; i++)
        lit += a[i] != 0;
    printf("  non-zero channels: %ld of %d; 1 vs 2 vs 4 chipsets: %s\n", lit, W * W * 4,
           memcmp(a, b, W * W * 4) == 0 && memcmp(a, c, W * W * 4) == 0 ? "identical" : "DIFFER");
    assert_memory_equal(a, b, W * W * 4);
    assert_memory_equal(a, c, W * W * 4);
    assert_memory_equal(a, a2, W * W * 4);
    /* Repeated runs: identical statistics, key for key. */
    assert_string_equal(j1, j1b);
    free(j1); free(j1b);
    free(a); free(b); free(c); free(a2);
    free(d);
}

static void test_timing_only_same_stats(void **st)
{
    (void)st;
    uint8_t *d = make_data(true);
    const char *on[] = { "run.image=true", NULL };
    const char *off[] = { "run.image=false", NULL };
    char *jon, *joff;
    uint8_t *a = render(on, d, 2, &jon);
    uint8_t *b = render(off, d, 2, &joff);
    /* Only run.image differs. */
    cJSON *x = cJSON_Parse(jon), *y = cJSON_Parse(joff);
    cJSON_DeleteItemFromObject(x, "run");
    cJSON_DeleteItemFromObject(y, "run");
    char *px = cJSON_PrintUnformatted(x), *py = cJSON_PrintUnformatted(y);
    assert_string_equal(px, py);
    printf("  timing with and without the image: identical statistics (%zu bytes of JSON)\n", strlen(px));
    free(px); free(py);
    cJSON_Delete(x); cJSON_Delete(y);
    free(jon); free(joff);
    free(a); free(b);
    free(d);
}

static void test_empty_and_skipped_blocks(void **st)
{
    (void)st;
    /* The ball: every block holds some of it. Shrink it so the corner blocks
    ** are all zero: data < 0 beyond r = 40. */
    uint8_t *d = make_data_corner_empty();    /* block 7 (the high corner) is all zero */
    VXcontext *c = ctx_new(NULL);
    setup_view();
    VXUblocks b;
    build(&b, d);
    frame(&b);
    printf("  blocks processed %.0f, empty %.0f, skipped %.0f; voxels skipped %.0f\n",
           stat("summary.blocks_processed"), stat("summary.blocks_empty"),
           stat("summary.blocks_skipped"), stat("summary.voxels_skipped"));
    assert_true(stat("summary.blocks_empty") == 1);
    assert_true(stat("summary.blocks_processed") == 7);
    assert_true(stat("summary.voxels_processed") == 7 * 32768.0);
    assert_true(stat("summary.voxels_skipped") == 32768.0);
    assert_true(stat("host.empty_scans") == 1);
    /* The empty block is still loaded: it is every other block's neighbour. */
    assert_true(stat("summary.cache.bytes_loaded") == 8 * 32768.0);
    /* Skip two blocks: neither processed nor loaded. */
    b.actions[0] = VX_SKIP;
    b.actions[3] = VX_SKIP;
    frame(&b);
    assert_true(stat("summary.blocks_skipped") == 2);
    assert_true(stat("summary.blocks_processed") == 5);
    assert_true(stat("summary.cache.misses") == 0);     /* the rest is resident */
    assert_true(stat("host.empty_scans") == 1);         /* new action list: a new scan */
    /* Same list again: the cached list, no scan. */
    frame(&b);
    assert_true(stat("host.empty_scans") == 0);
    vxuFreeBlocks(&b);
    ctx_free(c);
    /* empty_skip off: every non-skipped block is processed. */
    const char *off[] = { "driver.empty_skip=false", NULL };
    c = ctx_new(off);
    setup_view();
    build(&b, d);
    frame(&b);
    assert_true(stat("summary.blocks_processed") == 8);
    assert_true(stat("summary.blocks_empty") == 0);
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
}

static void test_cache_warm_and_lut(void **st)
{
    (void)st;
    uint8_t *d = make_data(false);
    VXcontext *c = ctx_new(NULL);
    setup_view();
    VXUblocks b;
    build(&b, d);
    frame(&b);
    printf("  frame 0: misses %.0f hits %.0f interrupts %.0f loaded %.0f B, LUT downloads %.0f\n",
           stat("summary.cache.misses"), stat("summary.cache.hits"), stat("summary.cache.interrupts"),
           stat("summary.cache.bytes_loaded"), stat("host.lut_downloads"));
    assert_true(stat("summary.cache.misses") == 8);
    assert_true(stat("summary.cache.hits") == 8 * 8 - 8);   /* 8 neighbourhoods of 8 blocks */
    assert_true(stat("summary.cache.interrupts") >= 1);
    assert_true(stat("host.lut_downloads") == 1);
    frame(&b);
    assert_true(stat("summary.cache.misses") == 0);
    assert_true(stat("summary.cache.miss_rate") == 0);
    assert_true(stat("summary.cache.interrupts") == 0);
    assert_true(stat("host.lut_downloads") == 0);
    /* A new LUT goes down once. */
    float lut[256 * 4];
    for (int i = 0; i < 256; i++)
        for (int ch = 0; ch < 4; ch++)
            lut[4 * i + ch] = (float)i / 255.0f;
    vxLookupTable(256, VX_FLOAT, lut);
    frame(&b);
    assert_true(stat("host.lut_downloads") == 1);
    frame(&b);
    assert_true(stat("host.lut_downloads") == 0);
    /* So does a new sample distance (the board holds opacity-corrected alphas). */
    vxSampleDistance(0.5);
    frame(&b);
    assert_true(stat("host.lut_downloads") == 1);
    assert_int_equal(be_frame_count(be()), 5);
    assert_non_null(be_frame_stats_at(be(), 0));
    assert_null(be_frame_stats_at(be(), 5));
    double f0 = -1;
    assert_true(stats_get_f64(be_frame_stats_at(be(), 0), "summary.frame", &f0));
    assert_true(f0 == 0);
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
}

/* The driver compares the LUT with what the board holds once per draw and keeps
** the transparency hash of the empty-block lists with it: a colour change is a
** download without a scan, an alpha change a download and (new classes) a scan,
** and a table seen before finds its list again. Repeated from a second,
** equal table at another address, so nothing rests on pointers. */
static void test_lut_and_empty_lists(void **st)
{
    (void)st;
    uint8_t *d = make_data_corner_empty();    /* block 7 (the high corner) is all zero */
    VXcontext *c = ctx_new(NULL);
    setup_view();
    VXUblocks b;
    build(&b, d);
    float lut[256 * 4], lut2[256 * 4];
    for (int i = 0; i < 256; i++)
        for (int ch = 0; ch < 4; ch++)
            lut[4 * i + ch] = (float)i / 255.0f;    /* entry 0 (raw 0) transparent */
    static const struct { int entry, ch; float v; int downloads, scans, empty; const char *what; } step[] = {
        { -1, 0, 0, 1, 1, 1, "first table" },
        { -1, 0, 0, 0, 0, 1, "same table" },
        { 0, 0, 0.5f, 1, 0, 1, "colour of entry 0" },
        { 0, 3, 0.25f, 1, 1, 0, "alpha of entry 0 > 0" },
        { 0, 3, 0.0f, 1, 0, 1, "alpha of entry 0 back to 0" },
        { 5, 3, 0.0f, 1, 1, 1, "alpha of an unused entry to 0" },
        { 5, 3, 5 / 255.0f, 1, 0, 1, "and back" },
        { -1, 0, 0, 0, 0, 1, "same table" },
    };
    float first[256 * 4];
    memcpy(first, lut, sizeof lut);
    for (int rep = 0; rep < 2; rep++) {
        memcpy(lut, first, sizeof lut);     /* round 2 starts over: a download, no scans */
        for (size_t i = 0; i < sizeof step / sizeof step[0]; i++) {
            if (step[i].entry >= 0)
                lut[4 * step[i].entry + step[i].ch] = step[i].v;
            memcpy(lut2, lut, sizeof lut);
            vxLookupTable(256, VX_FLOAT, rep ? lut2 : lut);
            frame(&b);
            int want_scans = rep ? 0 : step[i].scans;   /* round 2: every class (3 <= 4 lists) seen */
            int want_dl = step[i].downloads;
            printf("  round %d, %-30s downloads %.0f (expected %d), scans %.0f (%d), empty blocks %.0f (%d)\n",
                   rep, step[i].what, stat("host.lut_downloads"), want_dl, stat("host.empty_scans"),
                   want_scans, stat("summary.blocks_empty"), step[i].empty);
            assert_true(stat("host.lut_downloads") == want_dl);
            assert_true(stat("host.empty_scans") == want_scans);
            assert_true(stat("summary.blocks_empty") == step[i].empty);
        }
    }
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
}

static void test_compressed_blocks(void **st)
{
    (void)st;
    uint8_t *d = make_data(true);
    VXcontext *c = ctx_new(NULL);
    setup_view();
    VXUblocks b;
    build(&b, d);
    frame(&b);
    double raw = stat("summary.cache.bytes_loaded"), t_raw = stat("summary.sim_time_s");
    uint8_t *img_raw = malloc(W * W * 4), *img_z = malloc(W * W * 4);
    vxReadPixels(0, 0, W, W, VX_RGBA, VX_UNSIGNED_BYTE, img_raw);
    ctx_free(c);
    c = ctx_new(NULL);
    setup_view();
    assert_int_equal(vxuCompressBlocks(&b), VX_NO_ERROR);
    frame(&b);
    double z = stat("summary.cache.bytes_loaded"), t_z = stat("summary.sim_time_s");
    vxReadPixels(0, 0, W, W, VX_RGBA, VX_UNSIGNED_BYTE, img_z);
    printf("  bytes loaded raw %.0f compressed %.0f; frame %.1f us vs %.1f us\n", raw, z,
           t_raw * 1e6, t_z * 1e6);
    assert_true(z < raw);
    assert_memory_equal(img_raw, img_z, W * W * 4);
    free(img_raw); free(img_z);
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
}

static void test_accumulation_path(void **st)
{
    (void)st;
    uint8_t *d = make_data(false);
    const char *acc[] = { "volchip.fragment_path=accumulation", NULL };
    VXcontext *c = ctx_new(NULL);
    setup_view();
    VXUblocks b;
    build(&b, d);
    frame(&b);
    double fr = stat("summary.fragments"), rf = stat("raster.fragments");
    double samples = stat("summary.samples");
    ctx_free(c);
    c = ctx_new(acc);
    setup_view();
    frame(&b);
    double fa = stat("summary.fragments");
    printf("  fragments to the rasterizers: %.0f (rasterizer path, samples %.0f) vs %.0f (accumulation)\n",
           fr, samples, fa);
    assert_true(fr == samples);
    assert_true(rf == fr);
    assert_true(fa > 0 && fa <= W * W);
    assert_true(fa < fr / 10);
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
}

static void test_geometry_and_clear(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(NULL);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(0, W, 0, W, -1, 1);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxClearColor(0, 0, 0, 1);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    float pos[] = { 4, 4, 0, 60, 4, 0, 4, 60, 0, 60, 60, 0 };
    float col[] = { 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1 };
    vxDrawTriangles(VX_TRIANGLE_STRIP, 4, pos, NULL, col);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    uint8_t px[4];
    vxReadPixels(32, 32, 1, 1, VX_RGBA, VX_UNSIGNED_BYTE, px);
    vxSwapBuffers();
    vxFinish();
    printf("  pixel (32,32) = %d %d %d %d; triangles %.0f, geometry pixels %.0f, clears %.0f,"
           " bottleneck \"%s\"\n", px[0], px[1], px[2], px[3], stat("summary.triangles"),
           stat("raster.pixels"), stat("summary.clears"),
           stats_get_str(be_frame_stats(be()), "summary.bottleneck"));
    assert_int_equal(px[0], 255);
    assert_int_equal(px[1], 0);
    assert_true(stat("summary.triangles") == 2);
    assert_true(stat("summary.triangle_draws") == 1);
    assert_true(stat("raster.pixels") == 56 * 56);
    assert_true(stat("summary.clears") == 1);
    assert_true(stat("raster.clear_pixels") == W * W);
    assert_true(stat("summary.sim_time_s") > 0);
    ctx_free(c);
}

static int calls;
static uint64_t last_frame;
static void on_frame(void *ctx, uint64_t f, const stats *s)
{
    (void)ctx;
    calls++;
    last_frame = f;
    double v;
    assert_true(stats_get_f64(s, "summary.sim_time_s", &v));
}

static void test_frames_and_report(void **st)
{
    (void)st;
    uint8_t *d = make_data(false);
    VXcontext *c = ctx_new(NULL);
    be_set_frame_callback(be(), on_frame, NULL);
    setup_view();
    VXUblocks b;
    build(&b, d);
    frame(&b);
    frame(&b);
    assert_int_equal(calls, 2);
    assert_int_equal(last_frame, 1);
    /* Every key of the design's list is present. */
    static const char *const keys[] = {
        "summary.sim_time_s", "summary.voxels_per_s", "summary.voxels_processed",
        "summary.voxels_skipped", "summary.samples", "summary.fragments", "summary.cache.hits",
        "summary.cache.misses", "summary.cache.miss_rate", "summary.cache.bytes_loaded",
        "summary.cache.interrupts", "summary.bus.bytes", "summary.bus.utilization",
        "summary.bus.saturated_fraction", "chips.volchip0.busy_frac", "chips.volchip0.stalled_frac",
        "chips.volchip0.idle_frac", "chips.texchip0.busy_frac", "chips.raster0.busy_frac",
        "chips.host.busy_frac", "chips.light0.busy_frac", "raster.imbalance", "host.wall_s",
        "host.real_time_factor",
    };
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        stat(keys[i]);
    const char *bn = stats_get_str(be_frame_stats(be()), "summary.bottleneck");
    assert_non_null(bn);
    printf("  resident frame, 1 chipset: %.1f M voxels/s, bottleneck \"%s\" (%.3f busy)\n",
           stat("summary.voxels_per_s") / 1e6, bn, stat("summary.bottleneck_busy_frac"));
    assert_non_null(strstr(bn, "volume chips"));
    double sum = stat("chips.volchip0.busy_frac") + stat("chips.volchip0.stalled_frac") +
                 stat("chips.volchip0.idle_frac");
    assert_true(fabs(sum - 1) < 1e-9);
    assert_true(stat("host.real_time_factor") > 0);
    /* The report writes a table and a CSV without trouble. */
    FILE *devnull = fopen("/dev/null", "w");
    stats_print_table(be_frame_stats(be()), devnull);
    stats_write_csv(be_frame_stats(be()), devnull);
    fclose(devnull);
    /* Another machine's backend has no frames. */
    VXcontext *r = vxCreateContext(NULL, 8, 8, NULL);
    assert_false(drv_is_backend(vx_context_backend(r)));
    assert_null(be_frame_stats(vx_context_backend(r)));
    assert_int_equal(be_frame_count(vx_context_backend(r)), 0);
    assert_null(be_config(vx_context_backend(r)));
    assert_null(drv_backend_machine(vx_context_backend(r)));
    be_set_frame_callback(vx_context_backend(r), on_frame, NULL);
    vxDestroyContext(r);
    vxMakeCurrent(c);
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
}

static void test_perspective_inside(void **st)
{
    (void)st;
    /* The eye inside the volume: perspective traversal from the eye outward. */
    uint8_t *d = make_data(false);
    const char *s2[] = { "volchip.chipsets=2", NULL };
    VXcontext *c = ctx_new(s2);
    setup_view();
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxFrustum(-1, 1, -1, 1, 0.5, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxRotated(30, 0.3, 1, 0);
    vxTranslated(-30.5, -33.2, -29.7);
    VXUblocks b;
    build(&b, d);
    frame(&b);
    printf("  eye inside: %.0f blocks, %.0f samples, %.1f us, bottleneck \"%s\"\n",
           stat("summary.blocks_processed"), stat("summary.samples"), stat("summary.sim_time_s") * 1e6,
           stats_get_str(be_frame_stats(be()), "summary.bottleneck"));
    assert_true(stat("summary.blocks_processed") == 8);
    assert_true(stat("summary.samples") > 0);
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
}

static void test_cache_too_small(void **st)
{
    (void)st;
    /* A 1 MiB texture RAM holds 16 blocks of 32 KiB: fewer than one neighbourhood. */
    const char *small[] = { "texchip.ram=1MiB", NULL };
    VXcontext *c = ctx_new(small);
    setup_view();
    uint8_t *d = make_data(false);
    VXUblocks b;
    build(&b, d);
    vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
}

/* Regression: a texture cache that holds a few neighbourhoods but not the volume
** (32 or 64 slots for 125 blocks) closes every frame, in lock step and pipelined.
** A reservation once evicted blocks it had found but not yet pinned, so a block
** was left unpinned and never loaded and the stream stopped with frames open. */
static void test_small_cache_closes_frames(void **st)
{
    (void)st;
    enum { E = 160 };
    uint8_t *d = malloc((size_t)E * E * E);
    assert_non_null(d);
    for (int k = 0; k < E; k++)
        for (int j = 0; j < E; j++)
            for (int i = 0; i < E; i++)
                d[i + E * (j + E * k)] = (uint8_t)(40 + (i + 2 * j + 3 * k) % 100);
    const char *rams[] = { "texchip.ram=2MiB", "texchip.ram=4MiB" };
    const char *pipes[] = { "driver.pipeline=false", "driver.pipeline=true" };
    for (int r = 0; r < 2; r++)
        for (int p = 0; p < 2; p++) {
            const char *set[] = { rams[r], pipes[p], "run.image=false", NULL };
            VXcontext *c = ctx_new(set);
            setup_view();
            vxVolumeSize(E, E, E);
            vxMatrixMode(VX_MODELVIEW);
            vxLoadIdentity();
            vxRotated(25, 1, 0.5, 0);
            vxTranslated(-79.5, -79.5, -79.5);
            vxMatrixMode(VX_PROJECTION);
            vxLoadIdentity();
            vxOrtho(-120, 120, -120, 120, -400, 400);
            VXUblocks b;
            assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, E, E, E, d, NULL, 32, &b), VX_NO_ERROR);
            for (int f = 0; f < 3; f++) {
                vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
                draw(&b);
                vxSwapBuffers();
                assert_int_equal(vxGetError(), VX_NO_ERROR);
            }
            vxFinish();
            size_t closed = be_frame_count(be());
            double refused = stat("texchip.refused"), misses = stat("texchip.misses");
            printf("  %s, %s: %zu of 3 frames closed (expected 3); last frame %.0f misses,"
                   " %.0f refusals\n", rams[r], pipes[p], closed, misses, refused);
            assert_int_equal(closed, 3);
            assert_true(misses > 0);
            vxuFreeBlocks(&b);
            ctx_free(c);
        }
    free(d);
}

/* Three frames; returns the sum of their simulated times. */
static double three_frames(const char *const *settings, size_t *closed_after_swap)
{
    uint8_t *d = make_data(false);
    VXcontext *c = ctx_new(settings);
    setup_view();
    VXUblocks b;
    build(&b, d);
    for (int f = 0; f < 3; f++) {
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        draw(&b);
        vxSwapBuffers();
    }
    *closed_after_swap = be_frame_count(be());
    vxFinish();
    assert_int_equal(be_frame_count(be()), 3);
    double sum = 0;
    for (size_t i = 0; i < 3; i++) {
        double t = 0, f = -1;
        assert_true(stats_get_f64(be_frame_stats_at(be(), i), "summary.sim_time_s", &t));
        assert_true(stats_get_f64(be_frame_stats_at(be(), i), "summary.frame", &f));
        assert_true(f == (double)i);
        sum += t;
    }
    /* The frames' windows tile simulated time. */
    double now = (double)sim_now(drv_backend_machine(be())->k) / 1e12;
    assert_true(fabs(sum - now) < 1e-12);
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
    return sum;
}

static void test_pipelining(void **st)
{
    (void)st;
    const char *sync[] = { "driver.pipeline=false", NULL };
    size_t closed_sync, closed_pipe;
    double t_sync = three_frames(sync, &closed_sync);
    double t_pipe = three_frames(NULL, &closed_pipe);
    printf("  three frames: %.1f us in lock step, %.1f us pipelined; frames closed before vxFinish:"
           " %zu vs %zu\n", t_sync * 1e6, t_pipe * 1e6, closed_sync, closed_pipe);
    assert_int_equal(closed_sync, 3);       /* each frame closes in its vxSwapBuffers */
    assert_true(closed_pipe < 3);           /* the last one is still on the board */
    assert_true(t_pipe <= t_sync);
}

/* Every key a frame reports is documented in docs/stats.md. */
static void test_stats_documented(void **st)
{
    (void)st;
    FILE *f = fopen("docs/stats.md", "r");
    assert_non_null(f);
    static char doc[65536];
    size_t n = fread(doc, 1, sizeof doc - 1, f);
    fclose(f);
    doc[n] = '\0';
    uint8_t *d = make_data(true);
    VXcontext *c = ctx_new(NULL);
    setup_view();
    VXUblocks b;
    build(&b, d);
    vxClear(VX_COLOR_BUFFER_BIT);
    draw(&b);
    float pos[] = { 0, 0, 0, 10, 0, 0, 0, 10, 0 };
    vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
    vxSwapBuffers();
    vxFinish();
    FILE *m = tmpfile();
    assert_non_null(m);
    stats_write_csv(be_frame_stats(be()), m);
    rewind(m);
    char line[512];
    int keys = 0, missing = 0;
    assert_non_null(fgets(line, sizeof line, m));       /* header */
    while (fgets(line, sizeof line, m)) {
        char *comma = strchr(line, ',');
        assert_non_null(comma);
        *comma = '\0';
        char want[600];
        keys++;
        if (strncmp(line, "chips.", 6) == 0) {
            /* chips.<name>.<suffix>: the name (a trailing index as <i>) must be in the table. */
            char name[128];
            const char *dot = strrchr(line, '.');
            size_t k = (size_t)(dot - (line + 6));
            if (k > sizeof name - 4)
                k = sizeof name - 4;
            memcpy(name, line + 6, k);
            size_t e = k;
            while (e > 0 && name[e - 1] >= '0' && name[e - 1] <= '9')
                e--;
            if (e < k) {
                memcpy(name + e, "<i>", 3);
                k = e + 3;
            }
            name[k] = '\0';
            snprintf(want, sizeof want, "`%s`", name);
            const char *suf = dot + 1;
            bool ok = strcmp(suf, "busy_frac") == 0 || strcmp(suf, "stalled_frac") == 0 ||
                      strcmp(suf, "idle_frac") == 0 || strcmp(suf, "work_items") == 0;
            if (!ok || !strstr(doc, want)) {
                printf("  undocumented: %s\n", line);
                missing++;
            }
            continue;
        }
        snprintf(want, sizeof want, "`%s`", line);
        if (!strstr(doc, want)) {
            printf("  undocumented: %s\n", line);
            missing++;
        }
    }
    fclose(m);
    printf("  %d keys reported, %d undocumented\n", keys, missing);
    assert_true(keys > 100);
    assert_int_equal(missing, 0);
    vxuFreeBlocks(&b);
    ctx_free(c);
    free(d);
}

static void test_bottleneck_rule(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(NULL);
    drv_machine *m = drv_backend_machine(be());
    assert_non_null(m);
    char buf[192];
    double busy = -1;
    stats *s = stats_create();
    assert_string_equal(drv_report_bottleneck(s, m, buf, sizeof buf, &busy), "none (idle)");
    assert_true(busy == 0);
    stats_set_f64(s, "bus.utilization", 0.7, "", "");
    stats_set_u64(s, "bus.bytes_dma", 1000, "", "");
    stats_set_u64(s, "bus.bytes_pio", 10, "", "");
    stats_set_u64(s, "summary.cache.bytes_loaded", 1000, "", "");
    stats_set_f64(s, "chips.host.busy_frac", 0.7, "", "");      /* a tie: the bus comes first */
    stats_set_f64(s, "volchip.busy_frac_max", 0.5, "", "");
    printf("  %s\n", drv_report_bottleneck(s, m, buf, sizeof buf, &busy));
    assert_string_equal(buf, "GSC-2X bus (DMA of cache misses)");
    assert_true(busy == 0.7);
    stats_set_u64(s, "bus.bytes_pio", 5000, "", "");
    assert_string_equal(drv_report_bottleneck(s, m, buf, sizeof buf, NULL), "GSC-2X bus (PIO commands)");
    stats_set_f64(s, "chips.host.busy_frac", 0.8, "", "");
    stats_set_f64(s, "host.irq_s", 2, "", "");
    stats_set_f64(s, "host.command_s", 1, "", "");
    assert_string_equal(drv_report_bottleneck(s, m, buf, sizeof buf, NULL), "host CPU (interrupt service)");
    stats_set_f64(s, "volchip.busy_frac_max", 0.9, "", "");
    stats_set_u64(s, "volchip.voxels", 100, "", "");
    stats_set_u64(s, "volchip.samples", 300, "", "");
    assert_string_equal(drv_report_bottleneck(s, m, buf, sizeof buf, NULL), "volume chips (sample interpolation)");
    stats_set_f64(s, "texchip.busy_frac_max", 0.91, "", "");
    assert_non_null(strstr(drv_report_bottleneck(s, m, buf, sizeof buf, NULL), "texture RAM"));
    stats_set_f64(s, "raster.busy_frac_max", 0.95, "", "");
    stats_set_u64(s, "raster.fragments", 100, "", "");
    assert_string_equal(drv_report_bottleneck(s, m, buf, sizeof buf, NULL), "rasterizers (volume fragment blending)");
    stats_set_u64(s, "raster.pixels", 1000, "", "");
    assert_string_equal(drv_report_bottleneck(s, m, buf, sizeof buf, NULL), "rasterizers (triangle pixels)");
    stats_set_f64(s, "chips.light0.busy_frac", 0.5, "", "");
    stats_set_f64(s, "chips.light1.busy_frac", 0.99, "", "");
    assert_string_equal(drv_report_bottleneck(s, m, buf, sizeof buf, &busy), "lighting chips (transform and lighting)");
    assert_true(busy == 0.99);
    stats_set_f64(s, "chips.chip2d.busy_frac", 1.0, "", "");
    assert_string_equal(drv_report_bottleneck(s, m, buf, sizeof buf, NULL), "2D chip");
    stats_destroy(s);
    ctx_free(c);
    /* The GSC-1X is named as such. */
    const char *x1[] = { "bus.edges=1", NULL };
    c = ctx_new(x1);
    s = stats_create();
    stats_set_f64(s, "bus.utilization", 0.5, "", "");
    assert_string_equal(drv_report_bottleneck(s, drv_backend_machine(be()), buf, sizeof buf, NULL),
                        "GSC-1X bus (DMA of cache misses)");
    stats_destroy(s);
    ctx_free(c);
}

static void test_volchip_params(void **st)
{
    (void)st;
    volchip_params p;
    char err[256];
    volchip_params_default(&p);
    assert_true(volchip_params_check(&p, err, sizeof err));
    double peak = volchip_peak_voxels_per_s(&p, 32768);
    printf("  one chipset on back-to-back 32^3 blocks: %.1f M voxels/s (paper: >= 200)\n", peak / 1e6);
    assert_true(peak >= 200e6);
    p.setup_overlap = false;
    assert_true(volchip_peak_voxels_per_s(&p, 32768) < 200e6);
    volchip_params_default(&p);
    p.voxels_per_clock = 0;
    assert_false(volchip_params_check(&p, err, sizeof err));
    printf("  %s\n", err);
    volchip_params_default(&p);
    p.fragment_path = 7;
    assert_false(volchip_params_check(&p, err, sizeof err));
    assert_non_null(strstr(err, "fragment_path"));
    volchip_params_default(&p);
    p.chipsets = 0;
    assert_false(volchip_params_check(&p, err, sizeof err));
    p.chipsets = 1;
    p.clock_hz = 10;
    assert_false(volchip_params_check(&p, err, sizeof err));
    assert_false(volchip_params_check(NULL, err, sizeof err));
    /* Singular matrices draw nothing, and are no error. */
    VXcontext *c = ctx_new(NULL);
    setup_view();
    vxMatrixMode(VX_MODELVIEW);
    vxScaled(0, 0, 0);
    uint8_t *d = make_data(false);
    VXUblocks b;
    build(&b, d);
    frame(&b);
    assert_true(stat("summary.samples") == 0);
    vxuFreeBlocks(&b);
    free(d);
    ctx_free(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_create_defaults),
        cmocka_unit_test(test_create_errors),
        cmocka_unit_test(test_driver_doc_keys),
        cmocka_unit_test(test_ini_file),
        cmocka_unit_test(test_image_independent_of_timing),
        cmocka_unit_test(test_timing_only_same_stats),
        cmocka_unit_test(test_empty_and_skipped_blocks),
        cmocka_unit_test(test_cache_warm_and_lut),
        cmocka_unit_test(test_lut_and_empty_lists),
        cmocka_unit_test(test_compressed_blocks),
        cmocka_unit_test(test_accumulation_path),
        cmocka_unit_test(test_geometry_and_clear),
        cmocka_unit_test(test_frames_and_report),
        cmocka_unit_test(test_perspective_inside),
        cmocka_unit_test(test_cache_too_small),
        cmocka_unit_test(test_small_cache_closes_frames),
        cmocka_unit_test(test_pipelining),
        cmocka_unit_test(test_stats_documented),
        cmocka_unit_test(test_bottleneck_rule),
        cmocka_unit_test(test_volchip_params),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
