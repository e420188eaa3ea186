/*
** tests/test_param_edges.c -- every key of every section of the vis48xp machine at
** the edges of its range (U64/F64: its minimum and its maximum; booleans: both;
** enums: every choice), each alone over the defaults, through the public API on a
** tiny scene (a 32^3 volume, one frame, timing only and again with the bit-true
** image). Each case must end in one of
** two ways: the context is refused with an error that names the key, or the frame
** completes, or fails with an error that says what went wrong. Never a sanitizer
** report (make SAN=1, make SAN=clang), never a hang (each case has a wall-clock
** bound), and never silent nonsense: a result beyond simulated time is an error,
** not a free or wrapped-around time (host.scan_rate = 1e-9 voxels/s once made the
** empty-block scan free).
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/voxelator.h"
#include "driver/vis48xp/machine.h"

#define N 32
#define W 32
#define CASE_SECONDS 60     /* wall-clock bound of one case (SAN builds included) */

static uint8_t *g_data;
static char g_case[160];    /* the case running, for the alarm */

static void on_alarm(int sig)
{
    (void)sig;
    static const char msg[] = "test_param_edges: case took too long (a hang?): ";
    ssize_t r = write(2, msg, sizeof msg - 1);
    r = write(2, g_case, strlen(g_case));
    r = write(2, "\n", 1);
    (void)r;
    abort();
}

static int setup(void **st)
{
    (void)st;
    g_data = malloc((size_t)N * N * N);
    if (!g_data)
        return 1;
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++)
                g_data[i + N * (j + N * k)] = (uint8_t)((i * 7 + j * 3 + k) % 200);
    signal(SIGALRM, on_alarm);
    return 0;
}

static int teardown(void **st)
{
    (void)st;
    free(g_data);
    return 0;
}

/* The outcome of one frame under one setting. */
typedef struct edge_result {
    bool   created;         /* the context was made */
    bool   ok;              /* the frame completed without an error */
    double sim_s;           /* its simulated time (when ok) */
    double scan_s;          /* host.scan_s of the frame (when ok) */
    char   msg[600];        /* the refusal or the frame's error */
} edge_result;

static double counter(const char *name)
{
    VXcounter c;
    if (!vxGetCounterByName(VX_LAST_FRAME, name, &c))
        return NAN;
    return c.d;
}

/* A context with `setting` (timing only, or also the bit-true image), one frame
** of the 32^3 volume. */
static edge_result run_case_in(const char *setting, bool image)
{
    edge_result r;
    memset(&r, 0, sizeof r);
    snprintf(g_case, sizeof g_case, "%s (%s)", setting, image ? "image" : "timing only");
    alarm(CASE_SECONDS);
    /* the mode first, so that a run.image setting wins */
    const char *set[] = { image ? "run.image=true" : "run.image=false", setting, NULL };
    VXcontext *c = vxCreateContext("vis48xp", W, W, set);
    if (!c) {
        snprintf(r.msg, sizeof r.msg, "%s", vxCreateError());
        alarm(0);
        return r;
    }
    r.created = true;
    vxMakeCurrent(c);
    VXint block = 0;
    vxGetIntegerv(VX_BLOCK_SIZE, &block);
    VXUblocks b;
    memset(&b, 0, sizeof b);
    VXenum e = vxuBuildBlocks(VX_INTENSITY8, N, N, N, g_data, NULL, block, &b);
    if (e != VX_NO_ERROR) {
        snprintf(r.msg, sizeof r.msg, "vxuBuildBlocks: %s", vxuErrorDetail());
    } else {
        vxVolumeSize(N, N, N);
        vxVolumeFormat(VX_INTENSITY8);
        vxMatrixMode(VX_PROJECTION);
        vxOrtho(-24, 24, -24, 24, -100, 100);
        vxMatrixMode(VX_MODELVIEW);
        vxRotated(25, 1, 0.5, 0);
        vxTranslated(-15.5, -15.5, -15.5);
        vxViewport(0, 0, W, W);
        vxEnable(VX_BLEND);
        vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        /* The first error of the frame is the one reported. */
        vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
        e = vxGetError();
        if (e == VX_NO_ERROR) {
            vxSwapBuffers();
            e = vxGetError();
        }
        if (e == VX_NO_ERROR) {
            vxFinish();
            e = vxGetError();
        }
        if (e != VX_NO_ERROR) {
            snprintf(r.msg, sizeof r.msg, "%s: %s", vxErrorString(e), vxuErrorDetail());
        } else if (vxGetFrameCount() != 1) {
            snprintf(r.msg, sizeof r.msg, "no error, but %d frames closed", vxGetFrameCount());
        } else {
            r.ok = true;
            r.sim_s = counter("summary.sim_time_s");
            r.scan_s = counter("host.scan_s");
        }
        vxuFreeBlocks(&b);
    }
    vxDestroyContext(c);
    alarm(0);
    return r;
}

static edge_result run_case(const char *setting)
{
    return run_case_in(setting, false);
}

/* A refusal names the key as section.key or as [section] key. */
static bool names_key(const char *msg, const char *sec, const char *key)
{
    char a[128], b[128];
    snprintf(a, sizeof a, "%s.%s", sec, key);
    snprintf(b, sizeof b, "[%s] %s", sec, key);
    return strstr(msg, a) || strstr(msg, b);
}

/* One setting: refused naming the key, or a frame that completes with a
** sensible time, or fails saying why. counts: refused, completed, failed, wrong
** (each wrong outcome is printed, and the sweep fails at its end). */
static void check_case_in(const char *sec, const char *key, const char *value, bool image,
                          int *counts)
{
    char setting[160];
    snprintf(setting, sizeof setting, "%s.%s=%s", sec, key, value);
    edge_result r = run_case_in(setting, image);
    const char *wrong = NULL;
    printf("  %s ", image ? "image " : "timing");
    if (!r.created) {
        printf("%-40s refused: %s\n", setting, r.msg);
        if (!names_key(r.msg, sec, key))
            wrong = "the refusal does not name the key";
        counts[0]++;
    } else if (r.ok) {
        printf("%-40s %.6g s simulated\n", setting, r.sim_s);
        /* a frame that completed has a real, positive time that fits simulated time */
        if (!(isfinite(r.sim_s) && r.sim_s > 0 && r.sim_s < (double)SIM_TIME_MAX / 1e12))
            wrong = "the frame's time is not in (0, 2^64 ps)";
        counts[1]++;
    } else {
        printf("%-40s failed: %s\n", setting, r.msg);
        /* an error that says what: not an empty detail, not a stall for overflow */
        if (strlen(r.msg) < strlen("VX_INVALID_OPERATION: ") + 10)
            wrong = "the error says nothing";
        else if (strstr(r.msg, "timing model stopped"))
            wrong = "a stall is reported, not its cause";
        counts[2]++;
    }
    if (wrong) {
        printf("  WRONG: %s (%s): %s\n", setting, image ? "image" : "timing only", wrong);
        counts[3]++;
    }
}

/* Both modes: the timing model from work counts, and the bit-true datapath. */
static void check_case(const char *sec, const char *key, const char *value, int *counts)
{
    check_case_in(sec, key, value, false, counts);
    check_case_in(sec, key, value, true, counts);
}

/* A range bound written so that the parser takes it back exactly. */
static void fmt_bound(const cfg_param *p, double v, char *buf, size_t n)
{
    if (p->type == CFG_U64)
        snprintf(buf, n, "%.0f", v);
    else
        snprintf(buf, n, "%.17g", v);
}

static void test_every_key_at_its_edges(void **st)
{
    (void)st;
    size_t ns;
    const cfg_section *const *secs = drv_machine_sections(&ns);
    int counts[4] = { 0, 0, 0, 0 }, keys = 0;
    for (size_t s = 0; s < ns; s++)
        for (size_t k = 0; k < secs[s]->nparams; k++) {
            const cfg_param *p = &secs[s]->params[k];
            char v[64];
            keys++;
            switch (p->type) {
            case CFG_U64:
            case CFG_F64:
                fmt_bound(p, p->min, v, sizeof v);
                check_case(secs[s]->name, p->key, v, counts);
                fmt_bound(p, p->max, v, sizeof v);
                check_case(secs[s]->name, p->key, v, counts);
                break;
            case CFG_BOOL:
                check_case(secs[s]->name, p->key, "false", counts);
                check_case(secs[s]->name, p->key, "true", counts);
                break;
            case CFG_ENUM:
                for (const char *c = p->choices; *c;) {
                    const char *bar = strchr(c, '|');
                    size_t len = bar ? (size_t)(bar - c) : strlen(c);
                    snprintf(v, sizeof v, "%.*s", (int)len, c);
                    check_case(secs[s]->name, p->key, v, counts);
                    c += len + (bar ? 1 : 0);
                }
                break;
            }
        }
    printf("%d keys: %d settings refused, %d frames completed, %d failed with an error;"
           " %d wrong\n", keys, counts[0], counts[1], counts[2], counts[3]);
    assert_int_equal(counts[3], 0);
    assert_true(keys > 50);
    assert_true(counts[1] > 0);
}

/* The empty-block scan at 1e-9 voxels/s takes about 3e13 s for 32^3 voxels, far
** beyond simulated time (2^64 ps, about 213 days): an error naming the setting,
** never a free scan (the conversion to ps overflowed). */
static void test_slow_scan_is_not_free(void **st)
{
    (void)st;
    edge_result r = run_case("host.scan_rate=1e-9");
    printf("  host.scan_rate=1e-9: %s%s (scan %g s, frame %g s)\n", r.ok ? "completed" : "failed: ",
           r.msg, r.scan_s, r.sim_s);
    assert_true(r.created);
    assert_false(r.ok);
    assert_non_null(strstr(r.msg, "host.scan_rate"));
    assert_non_null(strstr(r.msg, "simulated time"));
    /* Slow but within simulated time: charged in full, 1000 s per voxel examined
    ** (the scan of a block stops at its first visible voxel). */
    r = run_case("host.scan_rate=1e-3");
    printf("  host.scan_rate=1e-3: %s (scan %g s, frame %g s)\n", r.ok ? "completed" : r.msg,
           r.scan_s, r.sim_s);
    assert_true(r.ok);
    double voxels = r.scan_s * 1e-3;
    assert_true(voxels >= 1);
    assert_true(fabs(voxels - round(voxels)) < 1e-6);
    assert_true(r.sim_s >= r.scan_s);
}

/* Per-draw setup of 1e12 cycles at 1 MHz is 1e6 s a draw: 18 draws fit in 2^64 ps,
** the 19th does not. The error names the kernel's overflow and the settings,
** not "the timing model stopped with 2 draw(s) unfinished". */
static void test_time_overflow_names_settings(void **st)
{
    (void)st;
    const char *set[] = { "host.clock=1MHz", "host.draw_cycles=1000000000000", "run.image=false",
                          NULL };
    snprintf(g_case, sizeof g_case, "host.clock=1MHz host.draw_cycles=1e12, 20 draws");
    alarm(CASE_SECONDS);
    VXcontext *c = vxCreateContext("vis48xp", W, W, set);
    assert_non_null(c);
    vxMakeCurrent(c);
    VXint block = 0;
    vxGetIntegerv(VX_BLOCK_SIZE, &block);
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, N, N, N, g_data, NULL, block, &b), VX_NO_ERROR);
    vxVolumeSize(N, N, N);
    vxVolumeFormat(VX_INTENSITY8);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-24, 24, -24, 24, -100, 100);
    vxMatrixMode(VX_MODELVIEW);
    vxTranslated(-15.5, -15.5, -15.5);
    vxViewport(0, 0, W, W);
    VXenum e = VX_NO_ERROR;
    for (int i = 0; i < 20 && e == VX_NO_ERROR; i++) {
        vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
        e = vxGetError();
    }
    if (e == VX_NO_ERROR) {
        vxFinish();
        e = vxGetError();
    }
    const char *msg = vxuErrorDetail();
    printf("  %s\n", msg);
    assert_int_not_equal(e, VX_NO_ERROR);
    assert_null(strstr(msg, "timing model stopped"));     /* the stall, not its cause */
    assert_non_null(strstr(msg, "simulated time"));
    assert_non_null(strstr(msg, "host.draw_cycles"));
    assert_non_null(strstr(msg, "host.clock"));
    vxuFreeBlocks(&b);
    vxDestroyContext(c);
    alarm(0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_slow_scan_is_not_free),
        cmocka_unit_test(test_time_overflow_names_settings),
        cmocka_unit_test(test_every_key_at_its_edges),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
