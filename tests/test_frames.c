/*
** tests/test_frames.c -- the frame ledger (sim/frames.h): in-order closing with
** outstanding work, and the ring of kept reports: every closed frame's report is
** found at its number while kept, older ones are gone, memory stays bounded; and
** through the board, 100,000 frames of a small scene stay under a fixed RSS bound.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <malloc.h>

#include "api/voxelator.h"

/* AddressSanitizer keeps freed memory in quarantine (256 MB), so RSS says nothing
** there: sanitizer builds run fewer frames and check only what the ring keeps. */
#if defined(__SANITIZE_ADDRESS__)
#define VX_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define VX_ASAN 1
#endif
#endif
#ifndef VX_ASAN
#define VX_ASAN 0
#endif
#include "sim/frames.h"

typedef struct owner { int opened, reported, resets; } owner;
typedef struct info { uint64_t marker; } info;

static void o_open(void *o, sim_frame *f)
{
    ((owner *)o)->opened++;
    ((info *)f->info)->marker = 1000 + f->number;
}

static void o_report(void *o, sim_frame *f, stats *s)
{
    ((owner *)o)->reported++;
    stats_set_u64(s, "summary.frame", f->number, "count", "frame");
    stats_set_u64(s, "marker", ((info *)f->info)->marker, "count", "the frame's own info");
}

static void o_reset(void *o) { ((owner *)o)->resets++; }

static const sim_ledger_ops ops = { sizeof(info), o_open, o_report, o_reset };

static uint64_t frame_of(const stats *s)
{
    uint64_t v = 0;
    assert_true(stats_get_u64(s, "summary.frame", &v));
    uint64_t m = 0;
    assert_true(stats_get_u64(s, "marker", &m));
    assert_int_equal(m, 1000 + v);
    return v;
}

static int g_calls;
static void cb(void *ctx, uint64_t frame, const stats *s)
{
    (void)ctx;
    assert_int_equal(frame_of(s), frame);
    g_calls++;
}

/* Frames close in order, only when swapped and complete. */
static void test_in_order(void **st)
{
    (void)st;
    owner o = { 0, 0, 0 };
    sim_ledger *l = sim_ledger_create(&ops, &o, 8);
    assert_non_null(l);
    sim_ledger_issuing(l)->outstanding = 2;         /* frame 0: two items */
    assert_true(sim_ledger_swap(l));
    sim_ledger_issuing(l)->outstanding = 0;         /* frame 1: none */
    assert_true(sim_ledger_swap(l));
    assert_int_equal(sim_ledger_count(l), 0);       /* frame 1 waits for frame 0 */
    sim_ledger_item_done(l, 0);
    assert_int_equal(sim_ledger_count(l), 0);
    sim_ledger_item_done(l, 0);
    assert_int_equal(sim_ledger_count(l), 2);       /* both close, in order */
    assert_int_equal(frame_of(sim_ledger_at(l, 0)), 0);
    assert_int_equal(frame_of(sim_ledger_at(l, 1)), 1);
    assert_null(sim_ledger_at(l, 2));
    assert_int_equal(o.resets, 2);
    assert_int_equal(sim_ledger_issuing(l)->number, 2);
    sim_ledger_destroy(l);
}

/* The ring: for each size, the last `keep` frames are found at their numbers. */
static void test_ring(void **st)
{
    (void)st;
    const size_t keeps[] = { 0, 1, 3, 16, 17, 100 };
    for (size_t k = 0; k < sizeof keeps / sizeof keeps[0]; k++) {
        owner o = { 0, 0, 0 };
        sim_ledger *l = sim_ledger_create(&ops, &o, keeps[k]);
        sim_ledger_set_callback(l, cb, NULL);
        g_calls = 0;
        const size_t n = 250;
        for (size_t f = 0; f < n; f++) {
            assert_true(sim_ledger_swap(l));
            size_t oldest = sim_ledger_oldest(l);
            for (size_t i = 0; i <= f; i++) {
                const stats *s = sim_ledger_at(l, i);
                if (i < oldest)
                    assert_null(s);
                else
                    assert_int_equal(frame_of(s), i);
            }
        }
        assert_int_equal(g_calls, n);
        assert_int_equal(sim_ledger_count(l), n);
        size_t kept = keeps[k] ? keeps[k] : n;
        assert_int_equal(sim_ledger_oldest(l), n - kept);
        printf("  keep %3zu: %zu closed, frames %zu..%zu kept\n", keeps[k], n, n - kept, n - 1);
        sim_ledger_destroy(l);
    }
}

static long rss_kb(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long kb = -1;
    while (f && fgets(line, sizeof line, f))
        if (sscanf(line, "VmRSS: %ld", &kb) == 1)
            break;
    if (f)
        fclose(f);
    return kb;
}

/* 100,000 frames through the API: memory stays bounded, the newest frames are
** readable, the oldest are refused. */
static void test_long_run_memory(void **st)
{
    (void)st;
    const char *sets[] = { "run.image=false", NULL };
    VXcontext *c = vxCreateContext("vis48xp", 16, 16, sets);
    assert_non_null(c);
    vxMakeCurrent(c);
    static unsigned char vox[32 * 32 * 32];
    for (size_t i = 0; i < sizeof vox; i++)
        vox[i] = (unsigned char)(i * 13);
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 32, 32, 32, vox, NULL, 32, &b), VX_NO_ERROR);
    vxVolumeSize(32, 32, 32);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-24, 24, -24, 24, -100, 100);
    vxMatrixMode(VX_MODELVIEW);
    vxTranslated(-16, -16, -16);
    vxViewport(0, 0, 16, 16);
    const int n = VX_ASAN ? 20000 : 100000;
    long at1k = 0, at50k = 0, peak = 0;
    for (int f = 0; f < n; f++) {
        /* A volume every 100th frame, a clear in the others: every frame reports
        ** every chip, which is what the memory is about, at a fraction of the time. */
        if (f % 100 == 0)
            vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
        else
            vxClear(VX_COLOR_BUFFER_BIT);
        vxSwapBuffers();
        if (f == 999)
            at1k = rss_kb();
        if (f == n / 2 - 1)
            at50k = rss_kb();
        if (f % 10000 == 9999) {
            long r = rss_kb();
            if (getenv("VERBOSE_RSS")) {
                struct mallinfo2 mi = mallinfo2();
                printf("  frame %d: %ld KiB RSS, %zu KiB in use, %zu KiB heap\n", f + 1, r,
                       mi.uordblks / 1024, mi.arena / 1024);
            }
            if (r > peak)
                peak = r;
        }
    }
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    long end = rss_kb();
    printf("  RSS after 1,000 frames %ld KiB, at half way %ld KiB, largest over %d frames %ld KiB,"
           " at the end %ld KiB%s\n", at1k, at50k, n, peak, end, VX_ASAN ? " (sanitizer build: not checked)" : "");
    assert_int_equal(vxGetFrameCount(), n);
    VXcounter k;
    assert_true(vxGetCounterByName(n - 1, "summary.frame", &k));
    assert_int_equal((int)k.u, n - 1);
    assert_true(vxGetCounterByName(n - 64, "summary.frame", &k));
    assert_false(vxGetCounterByName(n - 65, "summary.frame", &k));   /* beyond the 64 kept */
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    printf("  %s\n", vxuErrorDetail());
    /* Kept frames cost about 50 KB each, so keeping all would be 5 GB here; 64 of
    ** them are a few MiB. The allocator settles within the first half: the second
    ** half must not grow, and the whole run stays under a fixed bound. */
    if (!VX_ASAN) {
        assert_true(end - at50k < 4 * 1024);
        assert_true(peak < 64 * 1024);
    }
    vxuFreeBlocks(&b);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_in_order),
        cmocka_unit_test(test_ring),
        cmocka_unit_test(test_long_run_memory),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
