/*
** tests/test_fuzz_regressions.c -- what the fuzz harnesses found (docs/fuzzing.md),
** kept fixed: every crash input committed under tests/fuzz/replay/ (crash-*)
** replays without fault under the harness's limits (the SAN build is where a
** fault would show), and each defect behind one is checked on its own with a
** trace written record by record.
**
** 1. A vxReadPixels or vxGetLookupTable record holding a result but saying the
**    application passed no output buffer (i6 = 0 / i1 = 0): the replay compared
**    the recorded bytes with a NULL buffer (memcmp(NULL, ...)). Now an error
**    naming the record; found by fuzz_replay
**    (crash-read-pixels-result-without-buffer.vxt).
** Run from the repository root.
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/voxelator.h"
#include "traces/replay.h"
#include "traces/trace_format.h"

static VXcontext *on_reference(void *arg, const char *machine, int w, int h, const char *const *set)
{
    (void)arg;
    (void)machine;
    (void)set;
    return vxCreateContext("reference", w, h, NULL);
}

/* Replays a file as tests/fuzz/fuzz_replay.c does; 1, or 0 with err. */
static int replay_as_fuzzer(const char *path, char *err, size_t errlen)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    static uint8_t buf[1 << 20];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    trace_reader_opts ro;
    trace_reader_opts_default(&ro);
    ro.verify = false;
    ro.max_body = 4u << 20;
    ro.max_memory = 16u << 20;
    trace_reader *r = trace_reader_open_mem(buf, n, path, &ro, err, errlen);
    if (!r)
        return 0;
    trace_replay_opts o;
    trace_replay_opts_default(&o);
    o.max_work = 1u << 18;
    o.max_memory = 32u << 20;
    o.max_seconds = 10;
    trace_replay *tr = trace_replay_open_reader_opts(r, &o, err, errlen);
    assert_non_null(tr);
    trace_replay_callbacks cb = { on_reference, NULL, NULL };
    int ok = trace_replay_run(tr, 0, -1, &cb, err, errlen);
    trace_replay_close(tr);
    return ok;
}

static void test_committed_crash_inputs_replay(void **state)
{
    (void)state;
    DIR *d = opendir("tests/fuzz/replay");
    assert_non_null(d);
    int seen = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (strncmp(e->d_name, "crash-", 6) != 0)
            continue;
        char path[512], err[800] = "";
        snprintf(path, sizeof path, "tests/fuzz/replay/%s", e->d_name);
        int ok = replay_as_fuzzer(path, err, sizeof err);
        printf("%s: %s\n", path, ok ? "replays" : err);
        if (strcmp(e->d_name, "crash-read-pixels-result-without-buffer.vxt") == 0) {
            assert_int_equal(ok, 0);
            assert_non_null(strstr(err, "without an output buffer"));
        }
        seen++;
    }
    closedir(d);
    assert_true(seen >= 1);
}

/* A trace of one 16x16 context and one record `op` with slots i and a blob of
** `bytes` bytes; replayed on the reference, its error in err. */
static int replay_one(uint32_t op, const int64_t i[8], size_t bytes, char *err, size_t errlen)
{
    char path[] = "/tmp/vxsim-fuzzreg-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    trace_writer *w = trace_writer_create(path, NULL, err, errlen);
    assert_non_null(w);
    double d[16] = { 0 };
    int64_t create[8] = { 16, 16, 0, 0, 1, 0, 0, 0 };
    assert_true(trace_writer_record(w, VX_OP_CREATE_CONTEXT, 0, create, d, NULL, 0, NULL));
    uint8_t *data = calloc(1, bytes);
    assert_non_null(data);
    data[0] = 1;
    uint64_t id = 0;
    assert_true(trace_writer_blob(w, data, bytes, &id));
    free(data);
    assert_true(trace_writer_record(w, op, 1, i, d, &id, 1, NULL));
    assert_true(trace_writer_close(w, err, errlen));
    trace_replay *tr = trace_replay_open(path, err, errlen);
    assert_non_null(tr);
    trace_replay_callbacks cb = { on_reference, NULL, NULL };
    int ok = trace_replay_run(tr, 0, -1, &cb, err, errlen);
    trace_replay_close(tr);
    remove(path);
    printf("  %s\n", ok ? "replays" : err);
    return ok;
}

static void test_result_without_buffer_is_an_error(void **state)
{
    (void)state;
    char err[800];
    /* vxReadPixels(0, 0, 16, 16, VX_RGBA, VX_UNSIGNED_BYTE, NULL) with pixels recorded. */
    int64_t rp[8] = { 0, 0, 16, 16, VX_RGBA, VX_UNSIGNED_BYTE, 0, 1 };
    assert_int_equal(replay_one(VX_OP_READ_PIXELS, rp, 16 * 16 * 4, err, sizeof err), 0);
    assert_non_null(strstr(err, "record 1 (vxReadPixels)"));
    assert_non_null(strstr(err, "offset "));
    assert_non_null(strstr(err, "pixels recorded for a call without an output buffer"));
    /* The same call with its buffer is fine (the pixels differ: counted, not fatal). */
    rp[6] = 1;
    assert_int_equal(replay_one(VX_OP_READ_PIXELS, rp, 16 * 16 * 4, err, sizeof err), 1);

    /* vxGetLookupTable(4, NULL) with entries recorded. */
    int64_t lut[8] = { 4, 0, 1, 0, 0, 0, 0, 0 };
    assert_int_equal(replay_one(VX_OP_GET_LOOKUP_TABLE, lut, 4 * 16, err, sizeof err), 0);
    assert_non_null(strstr(err, "record 1 (vxGetLookupTable)"));
    assert_non_null(strstr(err, "table entries recorded for a call without an output buffer"));
    lut[1] = 1;
    assert_int_equal(replay_one(VX_OP_GET_LOOKUP_TABLE, lut, 4 * 16, err, sizeof err), 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_committed_crash_inputs_replay),
        cmocka_unit_test(test_result_without_buffer_is_an_error),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
