/*
** test_analytic -- the analytic fidelity (run.fidelity=analytic, docs/analytic.md):
** no event simulation, each frame's time from the resources' demands, their
** overlap and latencies.
**
**   every built-in scene and every sample trace runs: its frames close in order,
**   each with a positive time and run.fidelity = analytic, and its report has
**   exactly the keys of the event simulation's (timing only);
**   against detailed (timing only) on a representative subset of the benchmark
**   grid (chipsets, cache, bus clock), the mean frame-time error is within 10% and
**   the bottleneck the same on at least 90% of frames (the targets); the
**   table of errors is printed;
**   two runs give bit-identical figures, at any run.threads.
*/
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>
#include "api/voxelator.h"
#include "sim/cmd/scenes.h"
#include "traces/replay.h"

/* Full size in the optimised build; half-size scenes under the sanitizers (10x
** slower). The traces replay as recorded. */
#include "tests/under_sanitizer.h"
#define SCALE (UNDER_SANITIZER ? 2 : 1)

#define MAX_FRAMES 16

static const char *const traces[] = { "classify_edit", "ct_viewer", "mip_angio", "mixed_geometry",
                                      "partial_skip" };
#define NTRACES (sizeof traces / sizeof traces[0])

/* What a run's frames reported. */
typedef struct run_out {
    int    n;
    double t[MAX_FRAMES];
    char   bn[MAX_FRAMES][128];
} run_out;

/* The settings of one run: timing only at `fid`, then extra (NULL-terminated). */
static void settings(const char **sets, char *fidset, size_t n, const char *fid, const char *const *extra)
{
    int k = 0;
    sets[k++] = "run.image=false";
    snprintf(fidset, n, "run.fidelity=%s", fid);
    sets[k++] = fidset;
    for (int i = 0; extra && extra[i] && k < 15; i++)
        sets[k++] = extra[i];
    sets[k] = NULL;
}

typedef struct trace_arg {
    const char *const *sets;
    VXcontext         *ctx;
} trace_arg;

static VXcontext *tr_create(void *arg, const char *machine, int w, int h, const char *const *set)
{
    trace_arg *t = arg;
    (void)machine, (void)set;
    t->ctx = vxCreateContext("vis48xp", w, h, t->sets);
    if (!t->ctx)
        fprintf(stderr, "%s\n", vxCreateError());
    return t->ctx;
}

/* Run a scene or a trace (kind 's' or 't') at fidelity fid; the context is left
** current (finished) for its counters, the caller destroys it (scenes) or the
** replay does (*tr, traces). */
static VXcontext *run(char kind, const char *name, const char *fid, const char *const *extra,
                      trace_replay **tr)
{
    const char *sets[16];
    char fidset[64], err[800];
    settings(sets, fidset, sizeof fidset, fid, extra);
    *tr = NULL;
    if (kind == 's') {
        const vxs_scene_info *info = vxs_scene_find(name);
        assert_non_null(info);
        VXcontext *ctx = vxCreateContext("vis48xp", info->width, info->height, sets);
        if (!ctx)
            fprintf(stderr, "%s\n", vxCreateError());
        assert_non_null(ctx);
        vxMakeCurrent(ctx);
        vxs_scene *s = vxs_scene_create(name, SCALE, err, sizeof err);
        if (!s)
            fprintf(stderr, "%s\n", err);
        assert_non_null(s);
        for (int f = 0; f < info->frames; f++) {
            vxs_scene_frame(s, f, info->frames);
            vxSwapBuffers();
        }
        vxFinish();
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        assert_int_equal(vxGetFrameCount(), info->frames);
        vxs_scene_destroy(s);
        return ctx;
    }
    char path[256];
    snprintf(path, sizeof path, "traces/%s.vxt", name);
    *tr = trace_replay_open(path, err, sizeof err);
    if (!*tr)
        fail_msg("%s", err);
    trace_arg a = { sets, NULL };
    trace_replay_callbacks cb = { tr_create, NULL, &a };
    if (!trace_replay_run(*tr, 0, -1, &cb, err, sizeof err))
        fail_msg("%s: %s", name, err);
    assert_non_null(a.ctx);
    vxMakeCurrent(a.ctx);
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    assert_int_equal(vxGetFrameCount(), trace_replay_frames(*tr));
    return a.ctx;
}

static void done(VXcontext *ctx, trace_replay *tr)
{
    if (tr)
        trace_replay_close(tr);     /* destroys its context */
    else
        vxDestroyContext(ctx);
}

static double num(VXint f, const char *name)
{
    VXcounter c;
    if (!vxGetCounterByName(f, name, &c))
        fail_msg("frame %d: no counter %s", f, name);
    return c.d;
}

static void collect(run_out *o)
{
    o->n = vxGetFrameCount();
    assert_true(o->n <= MAX_FRAMES);
    for (VXint f = 0; f < o->n; f++) {
        VXcounter c;
        o->t[f] = num(f, "summary.sim_time_s");
        assert_true(vxGetCounterByName(f, "summary.bottleneck", &c));
        snprintf(o->bn[f], sizeof o->bn[f], "%s", c.s);
    }
}

static void run_collect(char kind, const char *name, const char *fid, const char *const *extra, run_out *o)
{
    trace_replay *tr;
    VXcontext *ctx = run(kind, name, fid, extra, &tr);
    collect(o);
    done(ctx, tr);
}

/* ---- every scene and trace: frames in order, positive, the event run's keys ---- */

/* The report's key names of the current context's frame 0, joined. */
static char *key_list(void)
{
    VXint n = vxGetCounterCount(0);
    assert_true(n > 0);
    size_t cap = 64 * (size_t)n, len = 0;
    char *s = malloc(cap);
    assert_non_null(s);
    for (VXint i = 0; i < n; i++) {
        VXcounter c;
        assert_true(vxGetCounter(0, i, &c));
        len += (size_t)snprintf(s + len, cap - len, "%s\n", c.name);
        assert_true(len < cap);
    }
    return s;
}

static void check_workload(char kind, const char *name)
{
    trace_replay *tr;
    VXcontext *ctx = run(kind, name, "analytic", NULL, &tr);
    VXint n = vxGetFrameCount();
    for (VXint f = 0; f < n; f++) {
        VXcounter c;
        assert_true(vxGetCounterByName(f, "summary.frame", &c));
        assert_int_equal((VXint)c.u, f);
        double t = num(f, "summary.sim_time_s");
        if (!(t > 0))
            fail_msg("%s frame %d: time %g", name, f, t);
        assert_true(vxGetCounterByName(f, "run.fidelity", &c));
        assert_string_equal(c.s, "analytic");
    }
    char *mine = key_list();
    done(ctx, tr);
    ctx = run(kind, name, "detailed", NULL, &tr);
    char *theirs = key_list();
    done(ctx, tr);
    if (strcmp(mine, theirs) != 0)
        fail_msg("%s: the analytic report's keys differ from the event simulation's", name);
    printf("  %-16s %2d frames in order, every time > 0, the event run's %zu-byte key list\n", name, n,
           strlen(mine));
    free(mine);
    free(theirs);
}

static void test_every_workload(void **state)
{
    (void)state;
    for (size_t i = 0; i < vxs_scene_count(); i++)
        check_workload('s', vxs_scene_at(i)->name);
    for (size_t i = 0; i < NTRACES; i++)
        check_workload('t', traces[i]);
}

/* ---- the error against detailed, on a representative subset ---- */

static void test_error_within_targets(void **state)
{
    (void)state;
    /* Points of the benchmark grid: (chipsets, cache MiB, bus MHz). The cache is
    ** texchip.ram / texchip.copies (2), so the RAM is twice the cache. */
    static const int grid[][3] = { { 1, 16, 40 }, { 4, 4, 80 }, { 2, 64, 40 } };
    static const struct { char kind; const char *name; } work[] = {
        { 's', "head" }, { 's', "vessels" }, { 's', "stream64" }, { 's', "mixed" }, { 's', "labels" },
        { 't', "ct_viewer" }, { 't', "mixed_geometry" }, { 't', "classify_edit" },
    };
    double sum = 0, worst = 0;
    int frames = 0, agree = 0;
    printf("  %-15s %-14s %6s %9s %9s %10s\n", "workload", "chips/MiB/MHz", "frames", "mean err", "max err",
           "bottleneck");
    for (size_t w = 0; w < sizeof work / sizeof work[0]; w++)
        for (size_t g = 0; g < sizeof grid / sizeof grid[0]; g++) {
            char s1[48], s2[48], s3[48];
            snprintf(s1, sizeof s1, "volchip.chipsets=%d", grid[g][0]);
            snprintf(s2, sizeof s2, "texchip.ram=%d", 2 * grid[g][1] << 20);
            snprintf(s3, sizeof s3, "bus.clock=%d", grid[g][2] * 1000000);
            const char *extra[] = { s1, s2, s3, NULL };
            run_out d, a;
            run_collect(work[w].kind, work[w].name, "detailed", extra, &d);
            run_collect(work[w].kind, work[w].name, "analytic", extra, &a);
            assert_int_equal(d.n, a.n);
            double ws = 0, wm = 0;
            int wa = 0;
            for (int f = 0; f < d.n; f++) {
                assert_true(d.t[f] > 0);
                double e = fabs(a.t[f] - d.t[f]) / d.t[f];
                ws += e;
                wm = e > wm ? e : wm;
                wa += strcmp(a.bn[f], d.bn[f]) == 0;
                if (strcmp(a.bn[f], d.bn[f]) != 0)
                    printf("    frame %d: detailed \"%s\", analytic \"%s\"\n", f, d.bn[f], a.bn[f]);
            }
            printf("  %-15s %2d/%2d/%2d      %6d %8.2f%% %8.2f%% %5d of %d\n", work[w].name, grid[g][0],
                   grid[g][1], grid[g][2], d.n, 100 * ws / d.n, 100 * wm, wa, d.n);
            sum += ws;
            worst = wm > worst ? wm : worst;
            frames += d.n;
            agree += wa;
        }
    double mean = sum / frames, share = (double)agree / frames;
    printf("  all: %d frames, mean |error| %.2f%%, max %.2f%%, same bottleneck %.1f%% "
           "(targets: mean <= 10%%, bottleneck >= 90%%)\n", frames, 100 * mean, 100 * worst, 100 * share);
    assert_true(mean <= 0.10);
    assert_true(share >= 0.90);
}

/* ---- determinism ---- */

/* Every numeric figure and string of every frame of the current context, hashed
** (FNV-1a over the bytes). */
static uint64_t report_hash(void)
{
    uint64_t h = 1469598103934665603ull;
    for (VXint f = 0; f < vxGetFrameCount(); f++)
        for (VXint i = 0; i < vxGetCounterCount(f); i++) {
            VXcounter c;
            assert_true(vxGetCounter(f, i, &c));
            if (strcmp(c.name, "host.wall_s") == 0 || strcmp(c.name, "host.real_time_factor") == 0)
                continue;   /* the host's wall clock, not the model */
            const unsigned char *p = (const unsigned char *)&c.d;
            size_t n = sizeof c.d;
            if (c.type == VX_COUNTER_STRING) {
                p = (const unsigned char *)c.s;
                n = strlen(c.s);
            }
            for (size_t k = 0; k < n; k++)
                h = (h ^ p[k]) * 1099511628211ull;
        }
    return h;
}

static uint64_t hash_run(char kind, const char *name, const char *threads)
{
    const char *extra[] = { threads, "volchip.chipsets=2", NULL };
    trace_replay *tr;
    VXcontext *ctx = run(kind, name, "analytic", extra, &tr);
    uint64_t h = report_hash();
    done(ctx, tr);
    return h;
}

static void test_deterministic(void **state)
{
    (void)state;
    static const struct { char kind; const char *name; } work[] = {
        { 's', "stream64" }, { 's', "mixed" }, { 't', "classify_edit" },
    };
    for (size_t w = 0; w < sizeof work / sizeof work[0]; w++) {
        uint64_t a = hash_run(work[w].kind, work[w].name, "run.threads=1");
        uint64_t b = hash_run(work[w].kind, work[w].name, "run.threads=1");
        uint64_t c = hash_run(work[w].kind, work[w].name, "run.threads=4");
        printf("  %-14s report hash %016llx, again %016llx, 4 threads %016llx\n", work[w].name,
               (unsigned long long)a, (unsigned long long)b, (unsigned long long)c);
        assert_true(a == b);
        assert_true(a == c);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_workload),
        cmocka_unit_test(test_error_within_targets),
        cmocka_unit_test(test_deterministic),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
