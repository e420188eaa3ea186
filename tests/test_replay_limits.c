/*
** tests/test_replay_limits.c -- the replay's resource limits (traces/replay.h,
** trace_replay_opts; docs/trace-format.md, "Replay limits"): their documented
** defaults; that each of work, memory, decoded trace memory and wall time stops
** a replay that needs one unit more than it allows, with an error naming the
** limit, the record and its offset, and lets through one that needs exactly
** what it allows; that 0 means no limit; and that a trace asking for a large
** drawable is refused before the context is made.
** Run from the repository root (the sample traces are read from traces/).
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/voxelator.h"
#include "traces/replay.h"

static const char *const sample = "traces/ct_viewer.vxt";

static VXcontext *on_reference(void *arg, const char *machine, int w, int h, const char *const *set)
{
    (void)arg;
    (void)machine;
    (void)set;
    return vxCreateContext("reference", w, h, NULL);
}

static const trace_replay_callbacks ref_cb = { on_reference, NULL, NULL };

/* Replays `path` whole on the reference under o; the report in *rep, the
** error in err. */
static int replay(const char *path, const trace_replay_opts *o, trace_replay_report *rep,
                  char *err, size_t errlen)
{
    err[0] = '\0';
    trace_replay *tr = trace_replay_open_opts(path, o, err, errlen);
    if (!tr)
        return -1;
    int ok = trace_replay_run(tr, 0, -1, &ref_cb, err, errlen);
    if (rep)
        *rep = *trace_replay_last_report(tr);
    trace_replay_close(tr);
    return ok;
}

static void assert_names(const char *err, const char *limit)
{
    printf("  %s\n", err);
    assert_non_null(strstr(err, limit));
    assert_non_null(strstr(err, sample));
    assert_non_null(strstr(err, "offset "));
    assert_non_null(strstr(err, "record "));
}

static void test_defaults_are_documented(void **state)
{
    (void)state;
    trace_replay_opts o;
    memset(&o, 0xff, sizeof o);
    trace_replay_opts_default(&o);
    assert_true(o.max_work == (UINT64_C(1) << 40));
    assert_true(o.max_memory == (UINT64_C(8) << 30));
    assert_true(o.max_trace_memory == (UINT64_C(8) << 30));
    assert_true(o.max_seconds == 3600.0);
    /* A sample trace replays under them, and the report counts what it used. */
    trace_replay_report rep;
    char err[800];
    assert_int_equal(replay(sample, NULL, &rep, err, sizeof err), 1);
    printf("%s: %llu records, work %llu, memory peak %llu B, %llu B at the end\n", sample,
           (unsigned long long)rep.records, (unsigned long long)rep.work,
           (unsigned long long)rep.memory_peak, (unsigned long long)rep.memory);
    assert_true(rep.work > 0);
    assert_true(rep.memory_peak >= rep.memory);
    assert_true(rep.memory > 0);            /* the context's drawable and LUT */
}

static void test_work_limit_is_exact(void **state)
{
    (void)state;
    trace_replay_report full, rep;
    char err[800];
    assert_int_equal(replay(sample, NULL, &full, err, sizeof err), 1);
    trace_replay_opts o;
    trace_replay_opts_default(&o);
    o.max_work = full.work;
    assert_int_equal(replay(sample, &o, &rep, err, sizeof err), 1);
    assert_true(rep.work == full.work);
    o.max_work = full.work - 1;
    assert_int_equal(replay(sample, &o, &rep, err, sizeof err), 0);
    assert_names(err, "max_work = ");
    /* Stopped before the call that would pass the limit: what was done fits. */
    assert_true(rep.work <= o.max_work);
    assert_true(rep.records < full.records);
    o.max_work = 0;                         /* no limit */
    assert_int_equal(replay(sample, &o, &rep, err, sizeof err), 1);
}

static void test_memory_limit_is_exact(void **state)
{
    (void)state;
    trace_replay_report full, rep;
    char err[800];
    assert_int_equal(replay(sample, NULL, &full, err, sizeof err), 1);
    trace_replay_opts o;
    trace_replay_opts_default(&o);
    o.max_memory = full.memory_peak;
    assert_int_equal(replay(sample, &o, &rep, err, sizeof err), 1);
    o.max_memory = full.memory_peak - 1;
    assert_int_equal(replay(sample, &o, &rep, err, sizeof err), 0);
    assert_names(err, "max_memory = ");
    assert_true(rep.memory_peak <= o.max_memory);
    o.max_memory = 0;
    assert_int_equal(replay(sample, &o, &rep, err, sizeof err), 1);
}

static void test_trace_memory_limit(void **state)
{
    (void)state;
    char err[800];
    trace_replay_opts o;
    trace_replay_opts_default(&o);
    o.max_trace_memory = 4096;              /* less than the trace's 48^3 volume */
    int got = replay(sample, &o, NULL, err, sizeof err);
    printf("  %s\n", err);
    assert_int_not_equal(got, 1);
    assert_non_null(strstr(err, "limit"));
    assert_non_null(strstr(err, "offset "));
}

static void test_time_limit(void **state)
{
    (void)state;
    trace_replay_report rep;
    char err[800];
    trace_replay_opts o;
    trace_replay_opts_default(&o);
    o.max_seconds = 1e-9;                   /* gone before the first record is read */
    assert_int_equal(replay(sample, &o, &rep, err, sizeof err), 0);
    assert_names(err, "max_seconds = ");
    assert_non_null(strstr(err, "record 0 "));
    assert_true(rep.records == 0);
    o.max_seconds = 0;                      /* no limit */
    assert_int_equal(replay(sample, &o, &rep, err, sizeof err), 1);
}

/* A captured trace asking for a 1024x1024 drawable: 48 MiB counted, refused
** under 16 MiB before the context exists. */
static void test_large_drawable_refused(void **state)
{
    (void)state;
    char path[] = "/tmp/vxsim-limits-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    assert_int_equal(vxBeginCapture(path), VX_NO_ERROR);
    VXcontext *c = vxCreateContext("reference", 1024, 1024, NULL);
    assert_non_null(c);
    vxMakeCurrent(c);
    vxClear(VX_COLOR_BUFFER_BIT);
    vxSwapBuffers();
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);

    trace_replay_opts o;
    trace_replay_opts_default(&o);
    o.max_memory = 16u << 20;
    char err[800];
    trace_replay *tr = trace_replay_open_opts(path, &o, err, sizeof err);
    assert_non_null(tr);
    assert_int_equal(trace_replay_run(tr, 0, -1, &ref_cb, err, sizeof err), 0);
    printf("  %s\n", err);
    assert_non_null(strstr(err, "vxCreateContext"));
    assert_non_null(strstr(err, "drawable"));
    assert_non_null(strstr(err, "50331648 bytes"));     /* 1024 x 1024 x 48 */
    assert_non_null(strstr(err, "max_memory = 16777216"));
    /* Nothing was created: the memory held is what it was before. */
    assert_true(trace_replay_last_report(tr)->memory < (1u << 20));
    trace_replay_close(tr);

    /* Under the defaults it replays, the drawable counted. */
    trace_replay_report rep;
    assert_int_equal(replay(path, NULL, &rep, err, sizeof err), 1);
    assert_true(rep.memory_peak >= UINT64_C(1024) * 1024 * TRACE_REPLAY_PIXEL_BYTES);
    remove(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_are_documented),
        cmocka_unit_test(test_work_limit_is_exact),
        cmocka_unit_test(test_memory_limit_is_exact),
        cmocka_unit_test(test_trace_memory_limit),
        cmocka_unit_test(test_time_limit),
        cmocka_unit_test(test_large_drawable_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
