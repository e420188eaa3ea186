/*
** tests/test_trace_corrupt.c -- bad traces: every single-bit flip of a small
** real trace is caught (with the offset in the message); with checksums off,
** thousands of seeded mutations parse and replay without a crash; cuts at every
** byte stay readable up to their last complete frame and replay; absurd
** lengths and counts, unknown opcodes, references to missing blobs and
** arguments that do not fit their types are refused with a reason; calls the
** live API rejected replay to the same errors.
**
** TRACE_WRITE_CORPUS=DIR writes this suite's small traces into DIR (the fuzz
** seed corpus traces/fuzz-corpus/, see tools/make-traces.sh).
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/voxelator.h"
#include "traces/replay.h"
#include "traces/trace_format.h"

static char tmp_dir[256];
static uint8_t *small_z, *small_raw;    /* the small trace, zstd and stored */
static size_t nsmall_z, nsmall_raw;
static int small_frames;

static const char *tmp_path(const char *name)
{
    static char buf[4][512];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmp_dir, name);
    return buf[k];
}

static uint8_t *read_all(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *p = malloc(len > 0 ? (size_t)len : 1);
    if (p && fread(p, 1, (size_t)len, f) != (size_t)len) {
        free(p);
        p = NULL;
    }
    fclose(f);
    *n = (size_t)len;
    return p;
}

static void write_all(const char *path, const uint8_t *p, size_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(p, 1, n, f), n);
    fclose(f);
}

/* A small real capture: an 8^3 volume in 8 blocks of 4, a LUT, a mask, a
** triangle, a read-back, errors and queries, two frames with stored images. */
static bool capture_small(const char *path, int level)
{
    char lv[8];
    snprintf(lv, sizeof lv, "%d", level);
    setenv("VX_TRACE_LEVEL", lv, 1);
    setenv("VX_TRACE_IMAGES", "1", 1);
    VXenum e = vxBeginCapture(path);
    unsetenv("VX_TRACE_LEVEL");
    unsetenv("VX_TRACE_IMAGES");
    if (e != VX_NO_ERROR)
        return false;
    const char *set[] = { "reference.block=4", NULL };
    VXcontext *c = vxCreateContext("reference", 8, 8, set);
    if (!c) {
        vxEndCapture();
        return false;
    }
    uint8_t vol[512], mask[64];
    for (int k = 0; k < 512; k++)
        vol[k] = (uint8_t)((k * 37) & 0xff);
    memset(mask, 0xff, sizeof mask);
    mask[3] = 0;
    VXUblocks b;
    if (vxuBuildBlocks(VX_INTENSITY8, 8, 8, 8, vol, NULL, 4, &b) != VX_NO_ERROR) {
        vxDestroyContext(c);
        vxEndCapture();
        return false;
    }
    b.actions[5] = VX_SKIP;
    float lut[16 * 4];
    for (int k = 0; k < 64; k++)
        lut[k] = (float)(k % 5) / 4.0f;
    static const float pos[9] = { 0, 0, 0, 7, 0, 0, 0, 7, 0 };
    vxVolumeSize(8, 8, 8);
    vxClassifyField(VX_INTENSITY, 4, 0);
    vxLookupTable(16, VX_FLOAT, lut);
    vxVisibilityMask(mask);
    vxEnable(VX_VISIBILITY_TEST);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(0, 8, 0, 8, -20, 20);
    vxMatrixMode(VX_MODELVIEW);
    vxVolumeSize(-1, 0, 0);                         /* an error, read back below */
    VXint n = 0;
    vxGetIntegerv(VX_NUM_BLOCKS, &n);
    uint8_t px[8 * 8 * 4];
    for (int f = 0; f < 2; f++) {
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
        vxRotated(10.0 * f, 0, 0, 1);
        if (f == 0)                 /* one volume: the reference's draws are not cheap */
            vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
        vxReadPixels(0, 0, 8, 8, VX_RGBA, VX_UNSIGNED_BYTE, px);
        vxGetError();
        vxSwapBuffers();
    }
    vxuFreeBlocks(&b);
    vxDestroyContext(c);
    return vxEndCapture() == VX_NO_ERROR;
}

static int suite_setup(void **state)
{
    (void)state;
    const char *t = getenv("TMPDIR");
    snprintf(tmp_dir, sizeof tmp_dir, "%s/vxsim-trace-bad-XXXXXX", t && *t ? t : "/tmp");
    if (!mkdtemp(tmp_dir))
        return -1;
    if (!capture_small(tmp_path("small.vxt"), 3) || !capture_small(tmp_path("small0.vxt"), 0))
        return -1;
    small_z = read_all(tmp_path("small.vxt"), &nsmall_z);
    small_raw = read_all(tmp_path("small0.vxt"), &nsmall_raw);
    small_frames = 2;
    const char *corpus = getenv("TRACE_WRITE_CORPUS");
    if (corpus && *corpus && small_z && small_raw) {
        char p[600];
        snprintf(p, sizeof p, "%s/small-zstd.vxt", corpus);
        write_all(p, small_z, nsmall_z);
        snprintf(p, sizeof p, "%s/small-stored.vxt", corpus);
        write_all(p, small_raw, nsmall_raw);
        snprintf(p, sizeof p, "%s/small-cut.vxt", corpus);
        write_all(p, small_raw, nsmall_raw * 2 / 3);
    }
    return small_z && small_raw ? 0 : -1;
}

static int suite_teardown(void **state)
{
    (void)state;
    free(small_z);
    free(small_raw);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmp_dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* ---- replaying into small reference contexts ---- */

static VXcontext *small_create(void *arg, const char *machine, int w, int h, const char *const *set)
{
    (void)arg;
    (void)machine;
    (void)set;
    /* Corrupted sizes must not make this suite slow: small drawables only. */
    if (w > 64 || h > 64)
        return NULL;
    int b = trace_replay_capture_block(arg);
    char s[40];
    snprintf(s, sizeof s, "reference.block=%d", b >= 1 && b <= 128 ? b : 4);
    const char *sets[2] = { s, NULL };
    return vxCreateContext("reference", w, h, sets);
}

/* Opens and replays bytes; 1 replayed, 0 refused (err says why). */
static int replay_mem(const uint8_t *p, size_t n, bool verify, char *err, size_t errlen,
                      trace_replay_report *rep)
{
    trace_reader_opts o;
    trace_reader_opts_default(&o);
    o.verify = verify;
    o.max_body = 1 << 20;
    trace_reader *r = trace_reader_open_mem(p, n, "t.vxt", &o, err, errlen);
    if (!r)
        return 0;
    if (verify && !trace_reader_check(r, NULL)) {
        snprintf(err, errlen, "%s", trace_reader_error(r));
        trace_reader_close(r);
        return 0;
    }
    trace_replay *tr = trace_replay_open_reader(r, err, errlen);
    if (!tr)
        return 0;
    trace_replay_callbacks cb = { small_create, NULL, tr };
    int ok = trace_replay_run(tr, 0, -1, &cb, err, errlen);
    if (rep)
        *rep = *trace_replay_last_report(tr);
    trace_replay_close(tr);
    return ok;
}

static void test_small_trace_replays(void **state)
{
    (void)state;
    char err[800];
    trace_replay_report rep;
    for (int k = 0; k < 2; k++) {
        int ok = replay_mem(k ? small_raw : small_z, k ? nsmall_raw : nsmall_z, true, err, sizeof err, &rep);
        if (!ok)
            fail_msg("%s", err);
        printf("small trace (%s): %zu bytes, %llu records, %llu results compared, %llu differ\n",
               k ? "stored" : "zstd", k ? nsmall_raw : nsmall_z, (unsigned long long)rep.records,
               (unsigned long long)rep.checks, (unsigned long long)rep.mismatches);
        assert_int_equal(rep.frames, (uint64_t)small_frames);
        assert_true(rep.checks >= 5);       /* 2 vxGetError, 2 read-backs, 1 query */
        assert_int_equal(rep.mismatches, 0);
    }
}

/* ---- bit flips ---- */

static void test_every_bit_flip_detected(void **state)
{
    (void)state;
    uint8_t *p = malloc(nsmall_z);
    assert_non_null(p);
    char err[800];
    size_t bits = nsmall_z * 8, at_open = 0, at_check = 0, missed = 0;
    size_t tried = 0;
    for (size_t bit = 0; bit < bits; bit++) {
        memcpy(p, small_z, nsmall_z);
        p[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        tried++;
        trace_reader *r = trace_reader_open_mem(p, nsmall_z, "flip.vxt", NULL, err, sizeof err);
        if (!r) {
            if (!strstr(err, "offset "))
                fail_msg("bit %zu: error without an offset: %s", bit, err);
            at_open++;
            continue;
        }
        if (!trace_reader_check(r, NULL)) {
            if (!strstr(trace_reader_error(r), "offset "))
                fail_msg("bit %zu: error without an offset: %s", bit, trace_reader_error(r));
            at_check++;
        } else if (!trace_reader_info(r)->complete) {
            at_open++;                  /* read as cut short: the warning names the offset */
            assert_non_null(strstr(trace_reader_info(r)->warning, "offset "));
        } else {
            missed++;
            printf("bit %zu (byte %zu) not detected\n", bit, bit / 8);
        }
        trace_reader_close(r);
    }
    printf("bit flips: %zu of %zu bits of a %zu-byte trace: %zu refused at open, %zu by the check, "
           "%zu missed (expected 0)\n", tried, bits, nsmall_z, at_open, at_check, missed);
    assert_int_equal(missed, 0);
    free(p);
}

/* With checksums off the parsers meet every mutation, the replayer one in four. */
static void test_mutations_unverified(void **state)
{
    (void)state;
    size_t cases = 4000;
#if defined(__SANITIZE_ADDRESS__)
    cases = 1600;
#endif
    uint32_t seed = 20240611u;
    char err[800];
    size_t refused = 0, replayed = 0, no_offset = 0;
    for (size_t k = 0; k < cases; k++) {
        const uint8_t *src = k % 2 ? small_raw : small_z;
        size_t n = k % 2 ? nsmall_raw : nsmall_z;
        uint8_t *p = malloc(n);
        assert_non_null(p);
        memcpy(p, src, n);
        int flips = 1 + (int)(k % 4);
        for (int f = 0; f < flips; f++) {
            seed = seed * 1664525u + 1013904223u;
            size_t at = (seed >> 8) % n;
            seed = seed * 1664525u + 1013904223u;
            if (k % 7 == 0)
                p[at] = (uint8_t)(seed >> 24);          /* a random byte */
            else
                p[at] ^= (uint8_t)(1u << ((seed >> 24) % 8));
        }
        err[0] = '\0';
        int ok;
        if (k % 4 == 0) {
            ok = replay_mem(p, n, false, err, sizeof err, NULL);
        } else {
            trace_reader_opts o;
            trace_reader_opts_default(&o);
            o.verify = false;
            o.max_body = 1 << 20;
            trace_reader *r = trace_reader_open_mem(p, n, "t.vxt", &o, err, sizeof err);
            ok = r && trace_reader_check(r, NULL);
            if (r && !ok)
                snprintf(err, sizeof err, "%s", trace_reader_error(r));
            trace_reader_close(r);
        }
        if (ok) {
            replayed++;
        } else {
            refused++;
            if (!strstr(err, "offset ") && !strstr(err, "could not create") && !strstr(err, "frames"))
                no_offset++;
        }
        free(p);
    }
    printf("mutations without checksums: %zu cases: %zu read (a quarter replayed), %zu refused (%zu without an offset)\n",
           cases, replayed, refused, no_offset);
    assert_int_equal(replayed + refused, cases);
    assert_true(refused > cases / 4);
    assert_int_equal(no_offset, 0);
}

/* ---- truncation ---- */

/* Whether a cut falls on a chunk boundary of the (stored) small trace. */
static bool on_boundary(size_t cut)
{
    size_t at = TRACE_MAGIC_BYTES;
    while (at + TRACE_CHUNK_HEADER <= nsmall_raw) {
        if (at == cut)
            return true;
        uint64_t len;
        memcpy(&len, small_raw + at + 8, 8);
        at += TRACE_CHUNK_HEADER + (size_t)len;
    }
    return cut == at || cut == nsmall_raw;
}

/* Every cut opens (past the HEAD) and checks; those on chunk boundaries, and
** every 50th, also replay, to their last complete frame. */
static void test_truncation_replays(void **state)
{
    (void)state;
    char err[800];
    size_t readable = 0, replays = 0;
    uint64_t max_frames = 0;
    for (size_t cut = 0; cut <= nsmall_raw; cut++) {
        trace_reader *r = trace_reader_open_mem(small_raw, cut, "cut.vxt", NULL, err, sizeof err);
        if (!r) {
            assert_non_null(strstr(err, "offset "));
            continue;
        }
        uint64_t frames = trace_reader_info(r)->frames;
        if (cut < nsmall_raw)
            assert_non_null(strstr(trace_reader_info(r)->warning, "offset "));
        assert_true(trace_reader_check(r, NULL));
        trace_reader_close(r);
        readable++;
        if (!on_boundary(cut) && cut % 50 != 0)
            continue;
        replays++;
        trace_replay_report rep;
        int ok = replay_mem(small_raw, cut, true, err, sizeof err, &rep);
        if (!ok)
            fail_msg("cut at %zu: %s", cut, err);
        assert_int_equal(rep.frames, frames);
        assert_int_equal(rep.mismatches, 0);
        if (frames > max_frames)
            max_frames = frames;
    }
    printf("truncation: %zu of %zu cuts readable and checked; %zu replayed up to their last frame\n",
           readable, nsmall_raw + 1, replays);
    assert_int_equal(max_frames, (uint64_t)small_frames);
    assert_true(readable > nsmall_raw / 2);
}

/* ---- hand-made files ---- */

typedef struct bytes {
    uint8_t p[4096];
    size_t  n;
} bytes;

static void b_put(bytes *b, const void *d, size_t n)
{
    assert_true(b->n + n <= sizeof b->p);
    memcpy(b->p + b->n, d, n);
    b->n += n;
}

static void b_u32(bytes *b, uint32_t v) { b_put(b, &v, 4); }   /* little-endian host */

static void b_chunk(bytes *b, uint32_t type, uint32_t flags, const void *payload, uint64_t len,
                    uint64_t declared)
{
    uint8_t h[16];
    memcpy(h, &type, 4);
    memcpy(h + 4, &flags, 4);
    memcpy(h + 8, &declared, 8);
    uint32_t crc = trace_crc32(trace_crc32(0, h, 16), payload, (size_t)len);
    b_put(b, h, 16);
    b_u32(b, crc);
    b_put(b, payload, (size_t)len);
}

static void b_head(bytes *b, uint16_t major)
{
    static const uint8_t magic[8] = { 0x89, 'V', 'X', 'T', '\r', '\n', 0x1a, '\n' };
    b->n = 0;
    b_put(b, magic, 8);
    uint8_t h[16] = { 0 };
    memcpy(h, &major, 2);
    h[8] = 4;
    memcpy(h + 12, "test", 4);
    b_chunk(b, TRACE_CHUNK_HEAD, 0, h, 16, 16);
}

/* A stored CALL chunk of `count` records from raw record bytes. */
static void b_calls(bytes *b, uint64_t first, uint32_t count, const uint8_t *rec, size_t n)
{
    uint8_t p[1024];
    memcpy(p, &first, 8);
    memcpy(p + 8, &count, 4);
    memset(p + 12, 0, 4);
    uint64_t raw = n;
    memcpy(p + 16, &raw, 8);
    memcpy(p + 24, rec, n);
    b_chunk(b, TRACE_CHUNK_CALL, 0, p, 24 + n, 24 + n);
}

/* A FRAM chunk ending frame n at record `last`: records up to it get decoded. */
static void b_frame(bytes *b, uint64_t n, uint64_t last)
{
    uint8_t fr[48] = { 0 };
    memcpy(fr, &n, 8);
    memcpy(fr + 8, &last, 8);
    b_chunk(b, TRACE_CHUNK_FRAME, 0, fr, 48, 48);
}

static void expect_open_error(const bytes *b, const char *what)
{
    char err[800];
    trace_reader *r = trace_reader_open_mem(b->p, b->n, "made.vxt", NULL, err, sizeof err);
    if (r) {
        bool ok = trace_reader_check(r, NULL);
        snprintf(err, sizeof err, "%s", ok ? trace_reader_info(r)->warning : trace_reader_error(r));
        trace_reader_close(r);
    }
    if (!strstr(err, what) || !strstr(err, "offset "))
        fail_msg("expected \"%s\" with an offset, got: %s", what, err);
}

static void test_absurd_lengths_and_counts(void **state)
{
    (void)state;
    bytes b;
    /* A chunk claiming 2^63 bytes: read as a cut-short file. */
    b_head(&b, 1);
    b_chunk(&b, TRACE_CHUNK_CALL, 0, "", 0, (uint64_t)1 << 63);
    expect_open_error(&b, "declares 9223372036854775808 payload bytes");
    /* Counts that cannot fit their bodies. */
    uint8_t rec[8] = { VX_OP_FINISH, 1, 0, 0, 0, 0 };
    b_head(&b, 1);
    b_calls(&b, 0, 0xffffffffu, rec, 6);
    expect_open_error(&b, "cannot fit in 6 bytes");
    b_head(&b, 1);
    uint8_t bp[48] = { 0 };
    uint64_t one = 1, raw = 24;
    uint32_t many = 1000000;
    memcpy(bp, &one, 8);
    memcpy(bp + 8, &many, 4);
    memcpy(bp + 16, &raw, 8);
    b_chunk(&b, TRACE_CHUNK_BLOB, 0, bp, 48, 48);
    expect_open_error(&b, "blobs cannot fit");
    /* A body declared far beyond the limit, compressed or not. */
    b_head(&b, 1);
    uint64_t huge = (uint64_t)1 << 40;
    uint8_t cp[40] = { 0 };
    uint32_t cnt = 1;
    memcpy(cp + 8, &cnt, 4);
    memcpy(cp + 16, &huge, 8);
    b_chunk(&b, TRACE_CHUNK_CALL, TRACE_CHUNK_ZSTD, cp, 40, 40);
    expect_open_error(&b, "exceeds the");
    /* A small body claimed from a tiny zstd payload. */
    b_head(&b, 1);
    uint64_t mid = 100u << 20;
    memcpy(cp + 16, &mid, 8);
    b_chunk(&b, TRACE_CHUNK_CALL, TRACE_CHUNK_ZSTD, cp, 40, 40);
    b_chunk(&b, TRACE_CHUNK_FRAME, 0, (uint8_t[48]){ 0 }, 48, 48);
    expect_open_error(&b, "cannot come from");
    /* A stored body whose size disagrees with the payload. */
    b_head(&b, 1);
    uint64_t seven = 7;
    memcpy(cp + 16, &seven, 8);
    memcpy(cp + 24, rec, 6);
    b_chunk(&b, TRACE_CHUNK_CALL, 0, cp, 30, 30);
    b_frame(&b, 0, 0);
    expect_open_error(&b, "body declared 7 bytes, the payload holds 6");
    /* A record announcing 2^60 blobs. */
    uint8_t r2[16] = { VX_OP_FINISH, 1, 0, 0, 0, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x10 };
    b_head(&b, 1);
    b_calls(&b, 0, 1, r2, 14);
    b_frame(&b, 0, 0);
    expect_open_error(&b, "blobs cannot fit");
    /* An overlong varint. */
    uint8_t r3[12] = { 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f, 0, 0 };
    b_head(&b, 1);
    b_calls(&b, 0, 1, r3, 12);
    b_frame(&b, 0, 0);
    expect_open_error(&b, "opcode");
    /* Frames out of order, or ending past the records. */
    b_head(&b, 1);
    uint8_t fr[48] = { 0 };
    fr[0] = 5;
    b_chunk(&b, TRACE_CHUNK_FRAME, 0, fr, 48, 48);
    expect_open_error(&b, "for frame 5, expected frame 0");
    b_head(&b, 1);
    b_calls(&b, 0, 1, rec, 6);
    memset(fr, 0, sizeof fr);
    fr[8] = 9;
    b_chunk(&b, TRACE_CHUNK_FRAME, 0, fr, 48, 48);
    expect_open_error(&b, "only 1 records precede it");
    /* Unknown flags on a known chunk; a second HEAD; a newer major version. */
    b_head(&b, 1);
    b_chunk(&b, TRACE_CHUNK_FRAME, 4, fr, 48, 48);
    expect_open_error(&b, "unknown flags 0x4");
    b_head(&b, 1);
    b_chunk(&b, TRACE_CHUNK_HEAD, 0, fr, 16, 16);
    expect_open_error(&b, "a second HEAD chunk");
    b_head(&b, 2);
    expect_open_error(&b, "version 2.0: this reader reads 1.x");
    /* An index that lists an absurd number of chunks. */
    b_head(&b, 1);
    size_t ioff = b.n;
    uint8_t ip[40] = { 0 };
    uint64_t lots = (uint64_t)1 << 60;
    memcpy(ip, &lots, 8);
    b_chunk(&b, TRACE_CHUNK_INDEX, 0, ip, 40, 40);
    uint8_t t[32];
    memcpy(t, "VXTINDEX", 8);
    uint64_t io = ioff, fs = b.n + 32;
    memcpy(t + 8, &io, 8);
    memcpy(t + 16, &fs, 8);
    memset(t + 24, 0, 4);
    uint32_t tc = trace_crc32(0, t, 28);
    memcpy(t + 28, &tc, 4);
    b_put(&b, t, 32);
    expect_open_error(&b, "do not make a body");
    /* The same trailer on a file of another size. */
    b.n -= 32;
    fs = 12345;
    memcpy(t + 16, &fs, 8);
    tc = trace_crc32(0, t, 28);
    memcpy(t + 28, &tc, 4);
    b_put(&b, t, 32);
    expect_open_error(&b, "trailer says the file has 12345 bytes");
}

static void test_unknown_opcode(void **state)
{
    (void)state;
    bytes b;
    uint8_t rec[8] = { 0xe7, 0x07, 1, 0, 0, 0, 0 };   /* op 999 */
    b_head(&b, 1);
    b_calls(&b, 0, 1, rec, 6);
    b_frame(&b, 0, 0);
    expect_open_error(&b, "unknown opcode 999");
    /* A writer happily writes it; the reader and the replayer refuse it. */
    char err[800];
    trace_writer *w = trace_writer_create(tmp_path("op.vxt"), NULL, err, sizeof err);
    assert_non_null(w);
    int64_t i[8] = { 0 };
    double d[16] = { 0 };
    assert_true(trace_writer_record(w, 999, 1, i, d, NULL, 0, NULL));
    assert_true(trace_writer_record(w, VX_OP_SWAP_BUFFERS, 1, i, d, NULL, 0, NULL));
    assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    assert_true(trace_writer_close(w, err, sizeof err));
    size_t n;
    uint8_t *p = read_all(tmp_path("op.vxt"), &n);
    assert_non_null(p);
    assert_int_equal(replay_mem(p, n, false, err, sizeof err, NULL), 0);
    assert_non_null(strstr(err, "unknown opcode 999"));
    assert_non_null(strstr(err, "offset "));
    free(p);
}

static void test_missing_blob(void **state)
{
    (void)state;
    bytes b;
    /* vxLookupTable referring to blob 3; no blob exists. */
    uint8_t rec[12] = { VX_OP_LOOKUP_TABLE, 1, 0, 0, 0, 1, 3 };
    b_head(&b, 1);
    b_calls(&b, 0, 1, rec, 7);
    b_frame(&b, 0, 0);
    expect_open_error(&b, "refers to blob 3, which does not exist");
}

/* Records that decode but do not make a call: a reason and the offset. */
static void replay_expect(const char *name, void (*fill)(trace_writer *), const char *what)
{
    char err[800];
    trace_writer *w = trace_writer_create(tmp_path(name), NULL, err, sizeof err);
    assert_non_null(w);
    fill(w);
    int64_t i[8] = { 0 };
    double d[16] = { 0 };
    assert_true(trace_writer_record(w, VX_OP_SWAP_BUFFERS, 1, i, d, NULL, 0, NULL));
    assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    assert_true(trace_writer_close(w, err, sizeof err));
    size_t n;
    uint8_t *p = read_all(tmp_path(name), &n);
    assert_non_null(p);
    int ok = replay_mem(p, n, true, err, sizeof err, NULL);
    free(p);
    if (ok || !strstr(err, what) || !strstr(err, "offset "))
        fail_msg("%s: expected \"%s\" with an offset, got %s", name, what, ok ? "success" : err);
}

static void put(trace_writer *w, uint32_t op, const int64_t *i, const double *d, const uint64_t *b, uint32_t nb)
{
    int64_t iz[8] = { 0 };
    double dz[16] = { 0 };
    assert_true(trace_writer_record(w, op, 1, i ? i : iz, d ? d : dz, b, nb, NULL));
}

static void make_ctx(trace_writer *w)
{
    uint64_t m;
    assert_true(trace_writer_blob(w, "reference", 10, &m));
    uint64_t bl[2] = { m, 0 };
    int64_t ci[8] = { 8, 8, 1, 0, 1, 0, 0, 0 };
    int64_t xi[8] = { 1, 32, 65536, 8, 8, 0, 0, 0 };
    put(w, TRACE_REC_CONTEXT, xi, NULL, NULL, 0);
    put(w, VX_OP_CREATE_CONTEXT, ci, NULL, bl, 2);
}

static void fill_enum_range(trace_writer *w)
{
    make_ctx(w);
    int64_t i[8] = { (int64_t)1 << 40 };
    put(w, VX_OP_ENABLE, i, NULL, NULL, 0);
}

static void fill_float_range(trace_writer *w)
{
    make_ctx(w);
    int64_t i[8] = { VX_LIGHT0, VX_CONSTANT_ATTENUATION };
    double d[16] = { 1e300 };
    put(w, VX_OP_LIGHTF, i, d, NULL, 0);
}

static void fill_short_vertices(trace_writer *w)
{
    make_ctx(w);
    uint64_t id;
    assert_true(trace_writer_blob(w, (float[3]){ 1, 2, 3 }, 12, &id));
    uint64_t bl[3] = { id, 0, 0 };
    int64_t i[8] = { VX_TRIANGLES, 100, 1, 0, 0 };
    put(w, VX_OP_DRAW_TRIANGLES, i, NULL, bl, 3);
}

static void fill_short_block(trace_writer *w)
{
    make_ctx(w);
    int64_t vs[8] = { 8, 8, 8 };
    put(w, VX_OP_VOLUME_SIZE, vs, NULL, NULL, 0);
    uint64_t act, blk;
    VXenum a = VX_RENDER_UNCOMPRESSED;
    uint8_t data[100] = { 0 };
    assert_true(trace_writer_blob(w, &a, 4, &act));
    assert_true(trace_writer_blob(w, data, sizeof data, &blk));
    uint64_t bl[4] = { act, 0, 0, blk };
    int64_t i[8] = { 1, 1, 1, 0, 1, 0 };
    put(w, VX_OP_DRAW_VOLUME, i, NULL, bl, 4);
}

static void fill_bad_size(trace_writer *w)
{
    uint64_t m;
    assert_true(trace_writer_blob(w, "reference", 10, &m));
    uint64_t bl[2] = { m, 0 };
    int64_t ci[8] = { 0, 8, 1, 0, 1 };
    put(w, VX_OP_CREATE_CONTEXT, ci, NULL, bl, 2);
}

static void fill_twice(trace_writer *w)
{
    make_ctx(w);
    make_ctx(w);
}

static void fill_settings(trace_writer *w)
{
    uint64_t m, s;
    assert_true(trace_writer_blob(w, "reference", 10, &m));
    assert_true(trace_writer_blob(w, "a=1\0b=2", 8, &s));
    uint64_t bl[2] = { m, s };
    int64_t ci[8] = { 8, 8, 1, 3, 1 };
    put(w, VX_OP_CREATE_CONTEXT, ci, NULL, bl, 2);
}

static void fill_string(trace_writer *w)
{
    make_ctx(w);
    uint64_t s;
    assert_true(trace_writer_blob(w, "refer", 5, &s));     /* no NUL */
    int64_t i[8] = { VX_RENDERER, 1 };
    put(w, VX_OP_GET_STRING, i, NULL, &s, 1);
}

static void fill_lut(trace_writer *w)
{
    make_ctx(w);
    uint64_t s;
    assert_true(trace_writer_blob(w, "0123456789abcdef", 16, &s));
    int64_t i[8] = { 4, VX_FLOAT, 1, 1 };                  /* 4 entries need 64 bytes */
    put(w, VX_OP_LOOKUP_TABLE, i, NULL, &s, 1);
}

static void fill_pixels(trace_writer *w)
{
    make_ctx(w);
    uint64_t s;
    assert_true(trace_writer_blob(w, "0123456789abcdef", 16, &s));
    int64_t i[8] = { 0, 0, 8, 8, VX_RGBA, VX_UNSIGNED_BYTE, 1, 1 };
    put(w, VX_OP_READ_PIXELS, i, NULL, &s, 1);
}

static void test_replay_refuses_bad_records(void **state)
{
    (void)state;
    replay_expect("enum.vxt", fill_enum_range, "integer argument 0 is 1099511627776");
    replay_expect("float.vxt", fill_float_range, "does not fit a float");
    replay_expect("verts.vxt", fill_short_vertices, "vertex array 0 has 12 bytes, 100 vertices need 1200");
    replay_expect("block.vxt", fill_short_block, "block 0 has 100 bytes, the draw reads 512");
    replay_expect("size.vxt", fill_bad_size, "drawable 0x8 of a context that was created");
    replay_expect("twice.vxt", fill_twice, "context 1 is created twice");
    replay_expect("settings.vxt", fill_settings, "settings blob holds fewer than 3 strings");
    replay_expect("string.vxt", fill_string, "not one NUL-terminated string");
    replay_expect("lut.vxt", fill_lut, "table blob of 16 bytes for 4 entries");
    replay_expect("pixels.vxt", fill_pixels, "pixel blob of 16 bytes for 8x8 pixels");
}

/* ---- what the live API rejected replays to the same errors ---- */

static void test_rejected_calls_replay_same_errors(void **state)
{
    (void)state;
    const char *path = tmp_path("errors.vxt");
    assert_int_equal(vxBeginCapture(path), VX_NO_ERROR);
    VXcontext *c = vxCreateContext("reference", 8, 8, NULL);
    assert_non_null(c);
    VXenum live[40];
    int n = 0;
    float lut[16] = { 0 };
    uint8_t vol[512] = { 0 }, bad[4] = { 0xff, 0xff, 0xff, 0xff };
    const void *blocks[1] = { vol }, *badb[1] = { bad };
    VXenum act[1] = { VX_RENDER_UNCOMPRESSED }, cact[1] = { VX_RENDER_COMPRESSED };
    VXsizei sz[1] = { 4 };
    uint8_t px[16];
    VXint iv[16];
    float fv[4] = { 1, 1, 1, 1 };
    vxVolumeSize(-1, 2, 3);
    live[n++] = vxGetError();
    vxEnable(0x1234);
    live[n++] = vxGetError();
    vxLookupTable(-5, VX_FLOAT, lut);
    live[n++] = vxGetError();
    vxLookupTable(4, 0x9999, lut);
    live[n++] = vxGetError();
    vxDrawVolume(1, blocks, act, NULL);                 /* no volume yet */
    live[n++] = vxGetError();
    vxVolumeSize(8, 8, 8);
    vxDrawVolume(3, blocks, act, NULL);                 /* wrong count */
    live[n++] = vxGetError();
    vxDrawVolume(1, blocks, NULL, NULL);
    live[n++] = vxGetError();
    vxDrawVolume(1, badb, cact, sz);                    /* a stream that does not decode */
    live[n++] = vxGetError();
    vxPopMatrix();
    live[n++] = vxGetError();
    vxReadPixels(4, 4, 8, 8, VX_RGBA, VX_UNSIGNED_BYTE, px);
    live[n++] = vxGetError();
    vxMakeCurrent((VXcontext *)(void *)&n);             /* not a context */
    live[n++] = vxGetError();
    vxLightfv(VX_LIGHT0 + 20, VX_DIFFUSE, fv);
    live[n++] = vxGetError();
    vxGetIntegerv(0x1, iv);
    live[n++] = vxGetError();
    assert_null(vxGetString(0x5));
    live[n++] = vxGetError();
    vxDrawTriangles(VX_TRIANGLES, -1, NULL, NULL, NULL);
    live[n++] = vxGetError();
    vxMaterialf(VX_SHININESS, 500);
    live[n++] = vxGetError();
    vxClear(0x1);
    live[n++] = vxGetError();
    vxDestroyContext((VXcontext *)(void *)&n);
    live[n++] = vxGetError();
    vxMakeCurrent(NULL);
    vxEnable(VX_BLEND);                                 /* no context: nothing */
    live[n++] = vxGetError();
    vxMakeCurrent(c);
    live[n++] = vxGetError();
    vxSwapBuffers();
    vxDestroyContext(c);
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);
    int errors = 0;
    for (int k = 0; k < n; k++)
        errors += live[k] != VX_NO_ERROR;
    size_t len;
    uint8_t *p = read_all(path, &len);
    assert_non_null(p);
    char err[800];
    trace_replay_report rep;
    int ok = replay_mem(p, len, true, err, sizeof err, &rep);
    if (!ok)
        fail_msg("%s", err);
    printf("rejected calls: %d vxGetError calls (%d errors) live; replay compared %llu results, "
           "%llu vxGetError differ (expected 0)\n", n, errors, (unsigned long long)rep.checks,
           (unsigned long long)rep.error_mismatches);
    assert_true(errors >= 17);
    assert_true(rep.checks >= (uint64_t)n);
    assert_int_equal(rep.error_mismatches, 0);
    assert_int_equal(rep.mismatches, 0);
    free(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_small_trace_replays),
        cmocka_unit_test(test_every_bit_flip_detected),
        cmocka_unit_test(test_mutations_unverified),
        cmocka_unit_test(test_truncation_replays),
        cmocka_unit_test(test_absurd_lengths_and_counts),
        cmocka_unit_test(test_unknown_opcode),
        cmocka_unit_test(test_missing_blob),
        cmocka_unit_test(test_replay_refuses_bad_records),
        cmocka_unit_test(test_rejected_calls_replay_same_errors),
    };
    return cmocka_run_group_tests(tests, suite_setup, suite_teardown);
}
