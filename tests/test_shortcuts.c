/*
** tests/test_shortcuts.c -- the simulator's shortcuts never change a simulated
** result (docs/driver.md, "Simulator shortcuts"); each is run with and without.
**
** - An unchanged timing-only draw reuses the previous draw's counts
**   (driver/vis48xp/draw_memo.c): a run of draws that changes, one at a time,
**   what only colours the image and what moves the samples gives every frame's
**   report key for key the same with the memo on and off (its test hook), and
**   the reuses are counted (run.count_reuses).
** - Chips with no work post no events: a volume-only run's kernel events do not
**   change with the geometry path's size or clocks and its counters stay 0; a
**   triangle per frame adds events (the count sees the geometry path when it works).
** - Idle simulated time is skipped: the kernel runs two events 1000 s apart in
**   two events and no wall time to speak of.
** - The timing path reads no voxel: a timing-only run (empty-block scan off) over
**   blocks in memory that faults on any access gives the figures of real data.
** Disabled stages costing nothing is tests/test_volchip_specialise.c's (every
** specialised loop bit-identical to the generic kernels) and the wall times are
** tests/bench/bench_occupancy.c's.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>
#include <time.h>
#include <cjson/cJSON.h>

#include "tests/backend_frames.h"
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "driver/vis48xp/draw_memo.h"
#include "driver/vis48xp/machine.h"
#include "sim/event.h"
#include "sim/stats.h"

struct cJSON *stats_to_json(const stats *s);

#define N 64                /* 2x2x2 blocks of 32 */
#define W 64

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static uint8_t *make_data(void)
{
    uint8_t *v = malloc((size_t)N * N * N);
    assert_non_null(v);
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                int dx = i - 32, dy = j - 30, dz = k - 34;
                int r2 = dx * dx + dy * dy + dz * dz;
                v[i + N * (j + N * (size_t)k)] = (uint8_t)(r2 < 900 ? 200 - r2 / 6 : 0);
            }
    return v;
}

static float lut[65536 * 4];

static void set_lut(float scale)
{
    for (int e = 0; e < 65536; e++) {
        float a = (float)(e >> 8) / 255.0f;
        lut[4 * e] = a;
        lut[4 * e + 1] = 0.5f;
        lut[4 * e + 2] = 1 - a;
        lut[4 * e + 3] = a * scale;
    }
    vxLookupTable(65536, VX_FLOAT, lut);
}

static VXcontext *ctx(const char *const *set)
{
    VXcontext *c = vxCreateContext("vis48xp", W, W, set);
    assert_non_null(c);
    vxMakeCurrent(c);
    vxVolumeSize(N, N, N);
    vxVolumeFormat(VX_INTENSITY8);
    set_lut(0.05f);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    vxViewport(0, 0, W, W);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-50, 50, -50, 50, -200, 200);
    return c;
}

static void look(double deg)
{
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxRotated(deg, 0.3, 1, 0.2);
    vxTranslated(-31.5, -31.5, -31.5);
}

static void draw(const VXUblocks *b)
{
    vxDrawVolume(b->count, (const void *const *)b->blocks, b->actions, b->sizes);
}

/* Every frame's report as JSON text, less what differs by nature (wall time)
** and the reuse count itself; *reuses gets the run's total. */
static char *frames_json(vx_backend *be, double *reuses)
{
    cJSON *all = cJSON_CreateArray();
    *reuses = 0;
    for (size_t i = 0; i < be_frame_count(be); i++) {
        const stats *s = be_frame_stats_at(be, i);
        double r = 0;
        assert_true(stats_get_f64(s, "run.count_reuses", &r));
        *reuses += r;
        cJSON *j = stats_to_json(s);
        cJSON *host = cJSON_GetObjectItem(j, "host");
        cJSON_DeleteItemFromObject(host, "wall_s");
        cJSON_DeleteItemFromObject(host, "real_time_factor");
        cJSON_DeleteItemFromObject(cJSON_GetObjectItem(j, "run"), "count_reuses");
        cJSON_AddItemToArray(all, j);
    }
    char *t = cJSON_PrintUnformatted(all);
    cJSON_Delete(all);
    return t;
}

/* A session of draws: repeats, colour-only changes, and changes of everything
** the counts depend on, one at a time. */
static char *memo_session(const char *path, const char *fid, bool memo_on, double *reuses)
{
    const char *set[] = { "run.image=false", "volchip.chipsets=2", path, fid, "run.sample_fraction=0.5",
                          NULL };
    VXcontext *c = ctx(set);
    vx_backend *be = vx_context_backend(c);
    drv_memo *mm = drv_backend_memo(be);
    assert_non_null(mm);
    mm->off = !memo_on;
    uint8_t *d = make_data();
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, N, N, N, d, NULL, 32, &b), VX_NO_ERROR);
    free(d);
    look(20);
    for (int step = 0; step < 14; step++) {
        switch (step) {
        case 2: set_lut(0.2f); break;                         /* colour only */
        case 3: vxEnable(VX_LIGHTING); vxEnable(VX_LIGHT0); break;
        case 4: vxDisable(VX_BLEND); break;
        case 5: vxEnable(VX_BLEND); look(35); break;          /* the view */
        case 6: vxSampleDistance(0.7f); break;
        case 7: vxInterpolation(VX_NEAREST); break;
        case 8: vxOrdering(VX_BACK_TO_FRONT); break;
        case 9: vxViewport(8, 4, W - 16, W - 8); break;
        case 10: b.actions[3] = VX_SKIP; break;               /* the block list */
        case 11: vxMatrixMode(VX_PROJECTION); vxLoadIdentity();
                 vxOrtho(-40, 45, -50, 35, -200, 200); break;  /* the projection alone */
        default: break;                                       /* 0, 1, 12, 13: repeats */
        }
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        draw(&b);
        if (step % 3 == 0)
            draw(&b);                                         /* twice in one frame */
        vxSwapBuffers();
    }
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    char *t = frames_json(be, reuses);
    vxuFreeBlocks(&b);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return t;
}

static void test_memo_bit_identical(void **st)
{
    (void)st;
    /* under sampled, block frames (estimates) come between detailed ones (counts) */
    const char *paths[] = { "volchip.fragment_path=rasterizer", "volchip.fragment_path=accumulation",
                            "volchip.fragment_path=rasterizer" };
    const char *fid[] = { "run.fidelity=detailed", "run.fidelity=detailed",
                          "run.fidelity=sampled", };
    for (int p = 0; p < 3; p++) {
        double r_on = 0, r_off = 0;
        char *on = memo_session(paths[p], fid[p], true, &r_on);
        char *off = memo_session(paths[p], fid[p], false, &r_off);
        printf("  %s, %s: 14 frames, 19 draws: counts reused %.0f times with the memo, %.0f without;"
               " reports identical: %s (%zu bytes)\n", paths[p], fid[p], r_on, r_off,
               strcmp(on, off) == 0 ? "yes" : "NO", strlen(on));
        assert_string_equal(on, off);
        /* detailed: steps 1-4 (repeat, LUT, lighting, blend), 12, 13 and the second
        ** draws of steps 0, 3, 6, 9, 12; sampled: those within its detailed frames */
        assert_true(r_on >= (p < 2 ? 8 : 1));
        assert_true(r_off == 0);
        free(on);
        free(off);
    }
}

/* The kernel events of a timing-only run of two frames, with or without a
** triangle batch, on a machine with the given settings. */
static uint64_t run_events(const char *const *set, bool triangles)
{
    VXcontext *c = ctx(set);
    uint8_t *d = make_data();
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, N, N, N, d, NULL, 32, &b), VX_NO_ERROR);
    free(d);
    for (int f = 0; f < 2; f++) {
        look(10.0 * f);
        if (triangles) {
            float pos[9] = { 0, 0, 0, 60, 0, 0, 0, 60, 0 };
            vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
        }
        draw(&b);
        vxSwapBuffers();
    }
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vx_backend *be = vx_context_backend(c);
    double cmds = 0;                /* over the run: a window may hold later frames' submissions */
    for (size_t i = 0; i < be_frame_count(be); i++) {
        double v = -1;
        assert_true(stats_get_f64(be_frame_stats_at(be, i), "geom.commands", &v));
        cmds += v;
    }
    assert_true(triangles ? cmds > 0 : cmds == 0);
    uint64_t ev = sim_events_run(drv_backend_machine(be)->k);
    vxuFreeBlocks(&b);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return ev;
}

static void test_idle_chips_post_no_events(void **st)
{
    (void)st;
    const char *base[] = { "run.image=false", NULL };
    const char *big[] = { "run.image=false", "lightchip.count=1", "lightchip.clock=20MHz",
                          "distributor.clock=10MHz", "concentrator.clock=10MHz", "chip2d.clock=10MHz", NULL };
    uint64_t v0 = run_events(base, false), v1 = run_events(big, false);
    uint64_t t0 = run_events(base, true), t1 = run_events(big, true);
    printf("  volume only: %llu kernel events, %llu with another geometry path; with a triangle:"
           " %llu and %llu\n", (unsigned long long)v0, (unsigned long long)v1, (unsigned long long)t0,
           (unsigned long long)t1);
    assert_true(v0 == v1);          /* the idle geometry path posted nothing */
    assert_true(t0 > v0);           /* a working geometry path does post events */
    assert_true(t1 > v1);
}

static void ev_count(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    (*(int *)ctx)++;
}

static void test_idle_time_skipped(void **st)
{
    (void)st;
    sim_kernel *k = sim_create();
    assert_non_null(k);
    int ran = 0;
    const sim_time gap = (sim_time)1000 * 1000000000000ull;   /* 1000 s */
    sim_schedule(k, 0, 0, ev_count, &ran, 0);
    sim_schedule(k, gap, 0, ev_count, &ran, 0);
    double t = now_s();
    sim_run(k, SIM_TIME_MAX);
    t = now_s() - t;
    printf("  two events 1000 s of simulated time apart: %llu events run, %.1f us wall\n",
           (unsigned long long)sim_events_run(k), t * 1e6);
    assert_int_equal(ran, 2);
    assert_true(sim_events_run(k) == 2);
    assert_true(sim_now(k) == gap);
    assert_true(t < 0.05);
    sim_destroy(k);
}

/* Blocks whose memory faults on any access: a read of a voxel would crash. */
static void test_timing_reads_no_voxels(void **st)
{
    (void)st;
    uint8_t *d = make_data();
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, N, N, N, d, NULL, 32, &b), VX_NO_ERROR);
    free(d);
    size_t bytes = (size_t)b.count * 32 * 32 * 32;
    int zfd = open("/dev/zero", O_RDONLY);     /* POSIX: no MAP_ANONYMOUS */
    assert_true(zfd >= 0);
    uint8_t *guard = mmap(NULL, bytes, PROT_NONE, MAP_PRIVATE, zfd, 0);
    close(zfd);
    assert_true(guard != MAP_FAILED);
    void **ptr = malloc(sizeof *ptr * (size_t)b.count);
    assert_non_null(ptr);
    for (int i = 0; i < b.count; i++)
        ptr[i] = guard + (size_t)i * 32 * 32 * 32;
    const char *set[] = { "run.image=false", "driver.empty_skip=false", NULL };
    char *js[2];
    for (int pass = 0; pass < 2; pass++) {
        VXcontext *c = ctx(set);
        look(25);
        vxDrawVolume(b.count, pass ? (const void *const *)ptr : (const void *const *)b.blocks, b.actions,
                     b.sizes);
        vxSwapBuffers();
        vxFinish();
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        double r;
        js[pass] = frames_json(vx_context_backend(c), &r);
        vxMakeCurrent(NULL);
        vxDestroyContext(c);
    }
    /* the blocks' host addresses are synthetic (docs/driver.md), so the figures match */
    printf("  timing only over unreadable blocks: ran, figures as over the data: %s\n",
           strcmp(js[0], js[1]) == 0 ? "yes" : "NO");
    assert_string_equal(js[0], js[1]);
    free(js[0]);
    free(js[1]);
    free(ptr);
    munmap(guard, bytes);
    vxuFreeBlocks(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_memo_bit_identical),
        cmocka_unit_test(test_idle_chips_post_no_events),
        cmocka_unit_test(test_idle_time_skipped),
        cmocka_unit_test(test_timing_reads_no_voxels),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
