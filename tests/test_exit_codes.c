/*
** tests/test_exit_codes.c -- the exit-status table of docs/vxsim.md and
** docs/vxtrace.md (one table, sim/cmd/exitcodes.h), row by row, for both
** commands run as a user would: 0 done, 1 ran and failed, 2 usage, 3 a file.
** Each case names the row it checks; the traces it needs (a copy, a cut-short
** one with a damaged chunk, one whose stored image is wrong, one without
** images) are made here, in a directory of its own.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "api/voxelator.h"
#include "traces/trace_format.h"

static char bin[512];           /* the build directory: bin/vxsim, bin/vxtrace */
static char tmp[64];
static char out[1 << 16];       /* the last command's stdout and stderr */

static const char *tpath(const char *name)
{
    static char buf[8][256];
    static int k;
    k = (k + 1) % 8;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmp, name);
    return buf[k];
}

/* Runs `tool args` (tool: vxsim or vxtrace) and returns its exit status. */
static int run(const char *tool, const char *args)
{
    char cmd[4096], log[128];
    snprintf(log, sizeof log, "%s/out.txt", tmp);
    snprintf(cmd, sizeof cmd, "%s/%s %s >%s 2>&1", bin, tool, args, log);
    int rc = system(cmd);
    rc = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    FILE *f = fopen(log, "r");
    size_t n = f ? fread(out, 1, sizeof out - 1, f) : 0;
    if (f)
        fclose(f);
    out[n] = '\0';
    printf("$ %s %s -> %d\n%s", tool, args, rc, out);
    return rc;
}

static void expect(int status, const char *tool, const char *fmt, ...)
{
    char args[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    int rc = run(tool, args);
    if (rc != status)
        fail_msg("%s %s: exit %d, the table says %d", tool, args, rc, status);
}

static void copy_file(const char *from, const char *to)
{
    FILE *a = fopen(from, "rb"), *b = fopen(to, "wb");
    assert_non_null(a);
    assert_non_null(b);
    char buf[65536];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, a)) > 0)
        assert_int_equal(fwrite(buf, 1, n, b), n);
    fclose(a);
    assert_int_equal(fclose(b), 0);
}

static uint8_t *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *p = malloc((size_t)len + 1);
    assert_non_null(p);
    assert_int_equal(fread(p, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    *n = (size_t)len;
    return p;
}

static void spill(const char *path, const uint8_t *p, size_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(p, 1, n, f), n);
    assert_int_equal(fclose(f), 0);
}

/* A copy of t.vxt with one byte flipped inside a chunk, where the trace still
** opens (through its index) but its integrity check fails. */
static void make_damaged(const char *from, const char *to)
{
    size_t n;
    uint8_t *p = slurp(from, &n);
    for (size_t at = n / 2; at < n - 64; at += 97) {
        p[at] ^= 0x40;
        spill(to, p, n);
        char err[600];
        trace_reader *r = trace_reader_open(to, NULL, err, sizeof err);
        bool opens = r != NULL, checks = r && trace_reader_check(r, NULL);
        if (r)
            trace_reader_close(r);
        if (opens && !checks) {
            free(p);
            return;
        }
        p[at] ^= 0x40;
    }
    fail_msg("no byte of %s opens and then fails the check", from);
}

/* A copy whose stored images are all wrong by one LSB in the first pixel: every
** record and blob copied through the public reader and writer. */
static void make_wrong_images(const char *from, const char *to)
{
    char err[600];
    trace_reader *r = trace_reader_open(from, NULL, err, sizeof err);
    assert_non_null(r);
    trace_writer *w = trace_writer_create(to, NULL, err, sizeof err);
    assert_non_null(w);
    const trace_info *in = trace_reader_info(r);
    uint64_t fk = 0, ids[512];
    trace_frame f;
    bool have = trace_reader_frame(r, 0, &f);
    trace_call c;
    while (trace_reader_next(r, &c) == 1) {
        assert_true(c.nblobs <= 512);
        for (uint32_t k = 0; k < c.nblobs; k++) {
            const void *d;
            size_t bytes;
            ids[k] = 0;
            if (c.blobs[k]) {
                assert_true(trace_reader_blob(r, c.blobs[k], &d, &bytes));
                assert_true(trace_writer_blob(w, d, bytes, &ids[k]));
            }
        }
        assert_true(trace_writer_record(w, c.op, c.context, c.i, c.d, ids, c.nblobs, NULL));
        if (have && c.index == f.last_record) {
            uint64_t img = 0;
            if (f.image_blob) {
                const void *d;
                size_t bytes;
                assert_true(trace_reader_blob(r, f.image_blob, &d, &bytes));
                uint8_t *px = malloc(bytes);
                memcpy(px, d, bytes);
                px[0] ^= 1;
                assert_true(trace_writer_blob(w, px, bytes, &img));
                free(px);
            }
            assert_true(trace_writer_frame(w, f.context, img, f.image_w, f.image_h));
            have = ++fk < in->frames && trace_reader_frame(r, fk, &f);
        }
    }
    assert_true(trace_writer_close(w, err, sizeof err));
    trace_reader_close(r);
}

/* A trace of two frames captured without images (VX_TRACE_IMAGES unset). */
static void make_imageless(const char *path)
{
    unsetenv("VX_TRACE_IMAGES");
    assert_int_equal(vxBeginCapture(path), VX_NO_ERROR);
    VXcontext *c = vxCreateContext("reference", 16, 16, NULL);
    assert_non_null(c);
    vxMakeCurrent(c);
    for (int k = 0; k < 2; k++) {
        vxClear(VX_COLOR_BUFFER_BIT);
        vxSwapBuffers();
    }
    vxDestroyContext(c);
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);
}

static void test_vxsim_rows(void **st)
{
    (void)st;
    const char *t = tpath("t.vxt");
    const char *quick = "--scale 8 --frames 1 --timing-only --quiet";
    /* 0: done. */
    expect(0, "vxsim", "run --scene resident %s", quick);
    expect(0, "vxsim", "replay %s --frames 5- --timing-only --quiet", t);     /* A- as vxtrace takes it */
    /* 1: ran and failed: the board raised an API error in a frame (the cache
    ** cannot hold a block and its neighbours). */
    expect(1, "vxsim", "run --scene head %s --set texchip.ram=1MiB", quick);
    assert_non_null(strstr(out, "invalid operation"));
    /* 2: usage: the command line, the machine, the configuration; outputs. */
    expect(2, "vxsim", "frobnicate");
    expect(2, "vxsim", "run --bogus");
    expect(2, "vxsim", "run --frames many");
    expect(2, "vxsim", "run --machine nosuch %s", quick);
    expect(2, "vxsim", "run --set bus.clok=80MHz %s", quick);
    expect(2, "vxsim", "replay %s --frames 6 --quiet", t);                     /* frames 0-5 */
    assert_non_null(strstr(out, "has frames 0-5"));
    expect(2, "vxsim", "replay %s --frames 4-9 --quiet", t);
    expect(2, "vxsim", "replay %s --scale 2 --quiet", t);                      /* was ignored */
    assert_non_null(strstr(out, "--scale is for `vxsim run`"));
    expect(2, "vxsim", "replay %s --scene head --quiet", t);
    expect(2, "vxsim", "config --dump --stats %s", tpath("c.json"));           /* config writes none */
    expect(2, "vxsim", "run %s --stats %s --csv %s", quick, tpath("x"), tpath("x"));
    assert_non_null(strstr(out, "name one file"));
    expect(2, "vxsim", "replay %s --stats %s --quiet", t, t);
    assert_non_null(strstr(out, "refusing to write over an input"));
    /* 3: a file: an input missing or corrupt, an output not creatable or writable. */
    expect(3, "vxsim", "replay %s --quiet", tpath("missing.vxt"));
    expect(3, "vxsim", "replay %s --quiet", tpath("garbage.vxt"));
    expect(3, "vxsim", "replay %s --timing-only --quiet", tpath("damaged.vxt"));  /* found mid-replay */
    expect(3, "vxsim", "run %s --stats /nonexistent/x.json", quick);
    if (access("/dev/full", W_OK) == 0)
        expect(3, "vxsim", "run %s --stats /dev/full", quick);
    expect(3, "vxsim", "run %s --image /nonexistent/x.png", "--scale 8 --frames 1 --quiet");
}

static void test_vxtrace_rows(void **st)
{
    (void)st;
    const char *t = tpath("t.vxt");
    /* 0: done. */
    expect(0, "vxtrace", "info %s", t);
    expect(0, "vxtrace", "verify %s --frames 4-", t);
    /* 1: ran and failed: verify found differences; a frame has no stored image. */
    expect(1, "vxtrace", "verify %s", tpath("wrong.vxt"));
    assert_non_null(strstr(out, "verify: FAIL"));
    expect(1, "vxtrace", "image %s 0 %s", tpath("noimg.vxt"), tpath("n.png"));
    /* 2: usage. */
    expect(2, "vxtrace", "frobnicate %s", t);
    expect(2, "vxtrace", "info");
    expect(2, "vxtrace", "dump %s --frames 5-3", t);
    expect(2, "vxtrace", "dump %s --frames 9", t);                             /* was 1 */
    expect(2, "vxtrace", "cut %s --frames 2-9 -o %s", t, tpath("c.vxt"));
    expect(2, "vxtrace", "cut %s --frames 0-1 -o %s", t, t);                   /* its input */
    expect(2, "vxtrace", "info %s -o %s", t, tpath("o.vxt"));                 /* was ignored */
    expect(2, "vxtrace", "image %s 9 %s", t, tpath("i.png"));
    /* 3: a file. */
    expect(3, "vxtrace", "info %s", tpath("missing.vxt"));                     /* was 1 */
    assert_non_null(strstr(out, "cannot open"));
    expect(3, "vxtrace", "verify %s", tpath("garbage.vxt"));
    expect(3, "vxtrace", "info %s", tpath("damaged.vxt"));
    expect(3, "vxtrace", "verify %s", tpath("damaged.vxt"));
    expect(3, "vxtrace", "image %s 0 /nonexistent/x.png", t);
}

/* info on a trace whose check fails: no totals counted only up to the damage. */
static void test_info_failed_prints_no_totals(void **st)
{
    (void)st;
    char args[512];
    snprintf(args, sizeof args, "info %s", tpath("damaged.vxt"));
    assert_int_equal(run("vxtrace", args), 3);
    assert_non_null(strstr(out, "integrity   FAILED"));
    assert_non_null(strstr(out, "not counted: the check failed"));
    assert_null(strstr(out, "API calls"));
    assert_null(strstr(out, "calls by function"));
    assert_null(strstr(out, "references standing for"));
}

/* The scene banner: a small volume in KiB or bytes, not "0.0 MiB". */
static void test_banner_small_volume(void **st)
{
    (void)st;
    assert_int_equal(run("vxsim", "run --scene resident --scale 8 --frames 1 --timing-only --quiet"), 0);
    assert_null(strstr(out, "0.0 MiB"));
    assert_non_null(strstr(out, "4.0 KiB of blocks"));         /* 16^3 8-bit */
    assert_int_equal(run("vxsim", "run --scene resident --scale 4 --frames 1 --timing-only --quiet"), 0);
    assert_non_null(strstr(out, "32.0 KiB of blocks"));        /* 32^3 */
}

static int setup(void **st)
{
    (void)st;
    copy_file("traces/mip_angio.vxt", tpath("t.vxt"));
    spill(tpath("garbage.vxt"), (const uint8_t *)"not a trace at all, just text\n", 30);
    make_damaged("traces/mip_angio.vxt", tpath("damaged.vxt"));
    make_wrong_images("traces/mip_angio.vxt", tpath("wrong.vxt"));
    make_imageless(tpath("noimg.vxt"));
    return 0;
}

int main(int argc, char **argv)
{
    (void)argc;
    snprintf(bin, sizeof bin, "%s", argv[0]);        /* build/tests/X -> build */
    char *p = strstr(bin, "/tests/");
    if (p)
        *p = '\0';
    else
        snprintf(bin, sizeof bin, "build");
    snprintf(tmp, sizeof tmp, "/tmp/vxsim_exit_XXXXXX");
    if (!mkdtemp(tmp))
        return 1;
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vxsim_rows),
        cmocka_unit_test(test_vxtrace_rows),
        cmocka_unit_test(test_info_failed_prints_no_totals),
        cmocka_unit_test(test_banner_small_volume),
    };
    int rc = cmocka_run_group_tests(tests, setup, NULL);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", tmp);      /* the directory this test made */
    if (system(cmd) != 0)
        return 1;
    return rc;
}
