/*
** tests/test_trace_format.c -- the trace file format (traces/trace_format.h):
** CRC and hash, records and blobs round-trip bit for bit, content dedup, zstd,
** the index against a rebuild by scanning, truncation and recovery, skipping
** unknown chunks, seeking to a frame, limits, writer errors, and cutting.
** Traces are written under the system's temporary directory.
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

#include "traces/trace_format.h"

/* ---- helpers ---- */

static char tmp_dir[256];

static const char *tmp_path(const char *name)
{
    static char buf[4][512];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmp_dir, name);
    return buf[k];
}

static int suite_setup(void **state)
{
    (void)state;
    const char *t = getenv("TMPDIR");
    snprintf(tmp_dir, sizeof tmp_dir, "%s/vxsim-trace-fmt-XXXXXX", t && *t ? t : "/tmp");
    return mkdtemp(tmp_dir) ? 0 : -1;
}

static int suite_teardown(void **state)
{
    (void)state;
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmp_dir);
    return system(cmd) == 0 ? 0 : -1;
}

static uint8_t *read_all(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *p = malloc(len > 0 ? (size_t)len : 1);
    assert_non_null(p);
    assert_int_equal(fread(p, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    *n = (size_t)len;
    return p;
}

static void rec(trace_writer *w, uint32_t op, uint64_t ctx, int64_t i0, double d0,
                const uint64_t *blobs, uint32_t nb)
{
    int64_t i[8] = { i0, 0, 0, 0, 0, 0, 0, 0 };
    double d[16] = { d0 };
    assert_true(trace_writer_record(w, op, ctx, i, d, blobs, nb, NULL));
}

/* A trace of `frames` frames: each a vxClear, a LUT call with a blob, a swap. */
static void small_trace(const char *path, int frames, const trace_writer_opts *o)
{
    char err[400];
    trace_writer *w = trace_writer_create(path, o, err, sizeof err);
    assert_non_null(w);
    int64_t ci[8] = { 16, 16, 1, 0, 1, 0, 0, 0 };
    double zd[16] = { 0 };
    uint64_t mb, none = 0;
    assert_true(trace_writer_blob(w, "reference", 10, &mb));
    uint64_t cb[2] = { mb, none };
    assert_true(trace_writer_record(w, VX_OP_CREATE_CONTEXT, 0, ci, zd, cb, 2, NULL));
    for (int f = 0; f < frames; f++) {
        float lut[16];
        for (int k = 0; k < 16; k++)
            lut[k] = (float)(f % 3) / 4.0f + (float)k / 64.0f;
        uint64_t id;
        assert_true(trace_writer_blob(w, lut, sizeof lut, &id));
        rec(w, VX_OP_CLEAR, 1, VX_COLOR_BUFFER_BIT, 0, NULL, 0);
        int64_t li[8] = { 4, VX_FLOAT, 1, 1, 0, 0, 0, 0 };
        assert_true(trace_writer_record(w, VX_OP_LOOKUP_TABLE, 1, li, zd, &id, 1, NULL));
        rec(w, VX_OP_SWAP_BUFFERS, 1, 0, 0, NULL, 0);
        assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    }
    rec(w, VX_OP_DESTROY_CONTEXT, 1, 1, 0, NULL, 0);
    assert_true(trace_writer_close(w, err, sizeof err));
}

static trace_reader *open_ok(const char *path)
{
    char err[600];
    trace_reader *r = trace_reader_open(path, NULL, err, sizeof err);
    if (!r)
        fail_msg("%s", err);
    return r;
}

/* ---- CRC and hash ---- */

static void test_crc32(void **state)
{
    (void)state;
    assert_int_equal(trace_crc32(0, "123456789", 9), 0xCBF43926u);   /* the standard check value */
    assert_int_equal(trace_crc32(0, "", 0), 0);
    const char *s = "The quick brown fox jumps over the lazy dog";
    uint32_t whole = trace_crc32(0, s, strlen(s));
    assert_int_equal(whole, 0x414FA339u);
    uint32_t part = trace_crc32(trace_crc32(0, s, 10), s + 10, strlen(s) - 10);
    assert_int_equal(part, whole);
}

static void test_hash(void **state)
{
    (void)state;
    uint64_t a[2], b[2], c[2];
    uint8_t buf[100];
    for (int k = 0; k < 100; k++)
        buf[k] = (uint8_t)k;
    trace_hash128(buf, 100, a);
    trace_hash128(buf, 100, b);
    assert_memory_equal(a, b, sizeof a);
    /* One bit, one byte of length, or a zero tail all change it. */
    buf[57] ^= 1;
    trace_hash128(buf, 100, c);
    assert_memory_not_equal(a, c, sizeof a);
    buf[57] ^= 1;
    trace_hash128(buf, 99, c);
    assert_memory_not_equal(a, c, sizeof a);
    uint8_t z1[9] = { 0 }, z2[10] = { 0 };
    trace_hash128(z1, 9, b);
    trace_hash128(z2, 10, c);
    assert_memory_not_equal(b, c, sizeof b);
    trace_hash128(NULL, 0, c);
    assert_memory_not_equal(b, c, sizeof b);
}

static void test_op_tables(void **state)
{
    (void)state;
    assert_string_equal(trace_op_name(VX_OP_DRAW_VOLUME), "vxDrawVolume");
    assert_string_equal(trace_op_name(TRACE_REC_CONTEXT), "trace.context");
    assert_string_equal(trace_op_name(9999), "?");
    assert_true(trace_op_known(VX_OP_GET_LOOKUP_TABLE));
    assert_false(trace_op_known(VX_OP_CREATE_ERROR));        /* never recorded */
    assert_false(trace_op_known(VX_OP_BEGIN_CAPTURE));
    assert_false(trace_op_known(VX_OP_NONE));
    assert_false(trace_op_known(VX_OP_COUNT));
    assert_false(trace_op_known(TRACE_REC_END));
    assert_true(trace_op_draws(VX_OP_SWAP_BUFFERS));
    assert_true(trace_op_draws(VX_OP_READ_PIXELS));
    assert_false(trace_op_draws(VX_OP_LOOKUP_TABLE));
    assert_false(trace_op_draws(VX_OP_GET_ERROR));
}

/* ---- round trip ---- */

static void test_round_trip(void **state)
{
    (void)state;
    const char *path = tmp_path("round.vxt");
    char err[400];
    trace_writer *w = trace_writer_create(path, NULL, err, sizeof err);
    assert_non_null(w);
    static const int64_t iv[8] = { INT64_MIN, INT64_MAX, -1, 0, 1, -64, 64, 0x123456789abcLL };
    double dv[16];
    uint64_t nz = 0x8000000000000000ull, nan = 0x7ff8dead00000001ull, den = 1;
    memcpy(&dv[0], &nz, 8);             /* -0.0 */
    memcpy(&dv[1], &nan, 8);            /* a NaN with a payload */
    memcpy(&dv[2], &den, 8);            /* the smallest denormal */
    dv[3] = INFINITY;
    dv[4] = -INFINITY;
    dv[5] = 0;
    for (int k = 6; k < 16; k++)
        dv[k] = 1.0 / (k + 1);
    uint8_t odd[37];
    for (int k = 0; k < 37; k++)
        odd[k] = (uint8_t)(k * 7);
    uint64_t ids[3];
    assert_true(trace_writer_blob(w, odd, sizeof odd, &ids[0]));
    assert_true(trace_writer_blob(w, NULL, 0, &ids[1]));
    assert_int_equal(ids[1], 0);
    assert_true(trace_writer_blob(w, "x", 1, &ids[2]));
    uint64_t index = 99;
    assert_true(trace_writer_record(w, VX_OP_DRAW_TRIANGLES, 77, iv, dv, ids, 3, &index));
    assert_int_equal(index, 0);
    rec(w, VX_OP_SWAP_BUFFERS, 77, 0, 0, NULL, 0);
    uint8_t img[2 * 3 * 4];
    memset(img, 0x5a, sizeof img);
    uint64_t im;
    assert_true(trace_writer_blob(w, img, sizeof img, &im));
    assert_true(trace_writer_frame(w, 77, im, 2, 3));
    assert_int_equal(trace_writer_records(w), 2);
    assert_int_equal(trace_writer_frames(w), 1);
    assert_string_equal(trace_writer_error(w), "");
    assert_true(trace_writer_close(w, err, sizeof err));

    trace_reader *r = open_ok(path);
    const trace_info *in = trace_reader_info(r);
    assert_true(in->complete);
    assert_string_equal(in->warning, "");
    assert_int_equal(in->version_major, TRACE_VERSION_MAJOR);
    assert_string_equal(in->producer, "vxsim");
    assert_int_equal(in->records, 2);
    assert_int_equal(in->frames, 1);
    assert_int_equal(in->blobs, 3);
    assert_int_equal(in->images, 1);
    trace_call c;
    assert_int_equal(trace_reader_next(r, &c), 1);
    assert_int_equal(c.op, VX_OP_DRAW_TRIANGLES);
    assert_int_equal(c.context, 77);
    assert_memory_equal(c.i, iv, sizeof iv);
    assert_memory_equal(c.d, dv, sizeof dv);    /* bit for bit, NaN payload and -0 included */
    assert_int_equal(c.nblobs, 3);
    assert_int_equal(c.blobs[1], 0);
    const void *data;
    size_t n;
    assert_true(trace_reader_blob(r, c.blobs[0], &data, &n));
    assert_int_equal(n, sizeof odd);
    assert_memory_equal(data, odd, sizeof odd);
    assert_int_equal((uintptr_t)data % 16, 0);
    assert_true(trace_reader_blob(r, c.blobs[2], &data, &n));
    assert_int_equal((uintptr_t)data % 16, 0);
    assert_int_equal(n, 1);
    assert_true(trace_reader_blob(r, 0, &data, &n));
    assert_null(data);
    assert_int_equal(n, 0);
    assert_int_equal(trace_reader_next(r, &c), 1);
    assert_int_equal(c.op, VX_OP_SWAP_BUFFERS);
    assert_int_equal(trace_reader_next(r, &c), 0);
    trace_frame f;
    assert_true(trace_reader_frame(r, 0, &f));
    assert_false(trace_reader_frame(r, 1, &f));
    assert_int_equal(f.first_record, 0);
    assert_int_equal(f.last_record, 1);
    assert_int_equal(f.context, 77);
    assert_int_equal(f.image_w, 2);
    assert_int_equal(f.image_h, 3);
    assert_true(trace_reader_blob(r, f.image_blob, &data, &n));
    assert_memory_equal(data, img, sizeof img);
    trace_check st;
    assert_true(trace_reader_check(r, &st));
    assert_int_equal(st.calls, 2);
    assert_int_equal(st.op_count[VX_OP_SWAP_BUFFERS], 1);
    assert_int_equal(st.blob_bytes, 37 + 1 + 24);
    /* Blob ids that do not exist. */
    assert_false(trace_reader_blob(r, 4, &data, &n));
    assert_non_null(strstr(trace_reader_error(r), "blob 4 does not exist"));
    trace_reader_close(r);
}

/* Same inputs, same bytes: the format has no time stamps or addresses. */
static void test_deterministic(void **state)
{
    (void)state;
    small_trace(tmp_path("det1.vxt"), 5, NULL);
    small_trace(tmp_path("det2.vxt"), 5, NULL);
    size_t n1, n2;
    uint8_t *a = read_all(tmp_path("det1.vxt"), &n1), *b = read_all(tmp_path("det2.vxt"), &n2);
    assert_int_equal(n1, n2);
    assert_memory_equal(a, b, n1);
    free(a);
    free(b);
}

/* 100 frames drawing one 256 KiB volume store it once. */
static void test_dedup(void **state)
{
    (void)state;
    const char *path = tmp_path("dedup.vxt");
    char err[400];
    trace_writer *w = trace_writer_create(path, NULL, err, sizeof err);
    assert_non_null(w);
    size_t vb = 256 * 1024;
    uint8_t *vol = malloc(vb);
    assert_non_null(vol);
    uint32_t x = 1;
    for (size_t k = 0; k < vb; k++) {
        x = x * 1664525u + 1013904223u;
        vol[k] = (uint8_t)(x >> 24);     /* incompressible: only dedup helps */
    }
    for (int f = 0; f < 100; f++) {
        uint64_t id;
        uint8_t *copy = malloc(vb);      /* a fresh buffer each frame: content decides */
        assert_non_null(copy);
        memcpy(copy, vol, vb);
        assert_true(trace_writer_blob(w, copy, vb, &id));
        assert_int_equal(id, 1);
        free(copy);
        rec(w, VX_OP_FINISH, 1, 0, 0, &id, 1);
        rec(w, VX_OP_SWAP_BUFFERS, 1, 0, 0, NULL, 0);
        assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    }
    assert_true(trace_writer_close(w, err, sizeof err));
    trace_reader *r = open_ok(path);
    const trace_info *in = trace_reader_info(r);
    trace_check st;
    assert_true(trace_reader_check(r, &st));
    printf("dedup: 100 frames x %zu KiB: file %llu bytes (expected < %zu), %llu blob(s), "
           "references for %llu bytes\n", vb / 1024, (unsigned long long)in->file_size,
           vb + 16384, (unsigned long long)in->blobs, (unsigned long long)st.ref_bytes);
    assert_int_equal(in->blobs, 1);
    assert_true(in->file_size < vb + 16384);
    assert_int_equal(st.ref_bytes, 100 * (uint64_t)vb);
    trace_reader_close(r);
    free(vol);
}

static void test_compression(void **state)
{
    (void)state;
    size_t big = 1 << 20;
    float *lut = calloc(big / 4, 4);
    assert_non_null(lut);
    for (size_t k = 0; k < big / 4; k++)
        lut[k] = (float)(k % 256) / 255.0f;
    for (int level = 0; level <= 3; level += 3) {
        const char *path = tmp_path(level ? "z3.vxt" : "z0.vxt");
        trace_writer_opts o;
        trace_writer_opts_default(&o);
        o.level = level;
        char err[400];
        trace_writer *w = trace_writer_create(path, &o, err, sizeof err);
        assert_non_null(w);
        uint64_t id;
        assert_true(trace_writer_blob(w, lut, big, &id));
        rec(w, VX_OP_SWAP_BUFFERS, 1, 0, 0, &id, 1);
        assert_true(trace_writer_frame(w, 1, 0, 0, 0));
        assert_true(trace_writer_close(w, err, sizeof err));
        trace_reader *r = open_ok(path);
        const trace_info *in = trace_reader_info(r);
        printf("compression level %d: BLOB chunks %llu bytes stored for %llu raw\n", level,
               (unsigned long long)in->blob.stored, (unsigned long long)in->blob.raw);
        if (level == 0)
            assert_true(in->blob.stored > in->blob.raw);
        else
            assert_true(in->blob.stored * 20 < in->blob.raw);
        const void *d;
        size_t n;
        assert_true(trace_reader_blob(r, 1, &d, &n));
        assert_int_equal(n, big);
        assert_memory_equal(d, lut, big);
        trace_reader_close(r);
    }
    free(lut);
}

/* ---- index, scanning, truncation ---- */

/* Offsets of every chunk of a file (walking the headers). */
static size_t chunk_offsets(const uint8_t *p, size_t n, size_t *off, size_t max)
{
    size_t k = 0, at = TRACE_MAGIC_BYTES;
    while (at + TRACE_CHUNK_HEADER <= n && k < max) {
        uint64_t len;
        memcpy(&len, p + at + 8, 8);
        off[k++] = at;
        at += TRACE_CHUNK_HEADER + (size_t)len;
    }
    return k;
}

static void test_index_and_scan(void **state)
{
    (void)state;
    const char *path = tmp_path("scan.vxt");
    small_trace(path, 6, NULL);
    size_t n;
    uint8_t *p = read_all(path, &n);
    char err[600];
    trace_reader *r = trace_reader_open_mem(p, n, "scan.vxt", NULL, err, sizeof err);
    assert_non_null(r);
    assert_true(trace_reader_info(r)->complete);
    assert_int_equal(trace_reader_info(r)->records, 6 * 3 + 2);
    trace_reader_close(r);
    /* Without the trailer: rebuilt by scanning, every record there (the INDX was). */
    r = trace_reader_open_mem(p, n - 1, "scan.vxt", NULL, err, sizeof err);
    assert_non_null(r);
    const trace_info *in = trace_reader_info(r);
    assert_false(in->complete);
    assert_int_equal(in->records, 6 * 3 + 2);
    assert_int_equal(in->frames, 6);
    assert_non_null(strstr(in->warning, "trailer"));
    assert_true(trace_reader_check(r, NULL));
    trace_reader_close(r);
    /* Cut just before the INDX chunk: the tail after the last frame is lost. */
    size_t off[64];
    size_t nc = chunk_offsets(p, n, off, 64), index_at = 0;
    for (size_t k = 0; k < nc; k++) {
        uint32_t type;
        memcpy(&type, p + off[k], 4);
        if (type == TRACE_CHUNK_INDEX)
            index_at = off[k];
    }
    assert_true(index_at > 0);
    r = trace_reader_open_mem(p, index_at, "scan.vxt", NULL, err, sizeof err);
    assert_non_null(r);
    in = trace_reader_info(r);
    assert_int_equal(in->frames, 6);
    assert_int_equal(in->records, 6 * 3 + 1);
    assert_non_null(strstr(in->warning, "no index"));
    assert_non_null(strstr(in->warning, "readable up to frame 5"));
    assert_true(trace_reader_check(r, NULL));
    trace_reader_close(r);
    free(p);
}

/* Cut at every chunk boundary and inside every chunk: the complete frames read. */
static void test_truncation_everywhere(void **state)
{
    (void)state;
    const char *path = tmp_path("trunc.vxt");
    small_trace(path, 4, NULL);
    size_t n;
    uint8_t *p = read_all(path, &n);
    size_t off[64];
    size_t nc = chunk_offsets(p, n, off, 64);
    char err[600];
    int opened = 0, refused = 0;
    for (size_t cut = 0; cut < n; cut++) {
        trace_reader *r = trace_reader_open_mem(p, cut, "trunc.vxt", NULL, err, sizeof err);
        if (!r) {
            /* Only before the HEAD is complete. */
            assert_true(cut < off[1]);
            assert_non_null(strstr(err, "offset"));
            refused++;
            continue;
        }
        opened++;
        const trace_info *in = trace_reader_info(r);
        assert_false(in->complete);
        assert_non_null(strstr(in->warning, "offset"));
        /* Frames complete: FRAM chunks wholly inside the cut. */
        uint64_t expect = 0;
        for (size_t k = 0; k < nc; k++) {
            uint32_t type;
            uint64_t len;
            memcpy(&type, p + off[k], 4);
            memcpy(&len, p + off[k] + 8, 8);
            if (type == TRACE_CHUNK_FRAME && off[k] + TRACE_CHUNK_HEADER + len <= cut)
                expect++;
        }
        assert_int_equal(in->frames, expect);
        assert_true(trace_reader_check(r, NULL));
        trace_call c;
        uint64_t got = 0;
        while (trace_reader_next(r, &c) == 1)
            got++;
        assert_int_equal(got, in->records);
        trace_reader_close(r);
    }
    printf("truncation: %zu cuts of a %zu-byte trace: %d readable, %d refused (before the HEAD)\n",
           n, n, opened, refused);
    free(p);
}

static void test_unknown_chunks_skipped(void **state)
{
    (void)state;
    const char *path = tmp_path("ext.vxt");
    char err[400];
    trace_writer *w = trace_writer_create(path, NULL, err, sizeof err);
    assert_non_null(w);
    rec(w, VX_OP_CLEAR, 1, 0, 0, NULL, 0);
    assert_true(trace_writer_extension(w, 0x54534554u /* "TEST" */, 0x80000001u, "future", 6));
    rec(w, VX_OP_SWAP_BUFFERS, 1, 0, 0, NULL, 0);
    assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    assert_true(trace_writer_extension(w, 0x58454e4fu, 0, NULL, 0));
    assert_false(trace_writer_extension(w, TRACE_CHUNK_CALL, 0, "x", 1));   /* a known type */
    assert_non_null(strstr(trace_writer_error(w), "CALL"));
    assert_false(trace_writer_close(w, err, sizeof err));
    /* Again without the mistake. */
    w = trace_writer_create(path, NULL, err, sizeof err);
    assert_non_null(w);
    rec(w, VX_OP_CLEAR, 1, 0, 0, NULL, 0);
    assert_true(trace_writer_extension(w, 0x54534554u, 0x80000001u, "future", 6));
    rec(w, VX_OP_SWAP_BUFFERS, 1, 0, 0, NULL, 0);
    assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    assert_true(trace_writer_close(w, err, sizeof err));
    size_t n;
    uint8_t *p = read_all(path, &n);
    for (int pass = 0; pass < 2; pass++) {
        /* pass 0 through the index, pass 1 scanning (trailer gone) */
        trace_reader *r = trace_reader_open_mem(p, pass ? n - 1 : n, "ext.vxt", NULL, err, sizeof err);
        assert_non_null(r);
        const trace_info *in = trace_reader_info(r);
        assert_int_equal(in->complete, pass == 0);
        assert_int_equal(in->unknown.count, 1);
        assert_int_equal(in->records, 2);
        assert_true(trace_reader_check(r, NULL));
        trace_reader_close(r);
    }
    free(p);
}

/* Frames across several CALL chunks (a tiny flush threshold): seek to each. */
static void test_seek_frames(void **state)
{
    (void)state;
    const char *path = tmp_path("seek.vxt");
    trace_writer_opts o;
    trace_writer_opts_default(&o);
    o.flush_bytes = 40;
    char err[400];
    trace_writer *w = trace_writer_create(path, &o, err, sizeof err);
    assert_non_null(w);
    int per[8] = { 3, 17, 1, 40, 2, 9, 25, 4 };
    for (int f = 0; f < 8; f++) {
        for (int k = 0; k < per[f]; k++)
            rec(w, VX_OP_VOLUME_SIZE, 1, 1000 * f + k, 0, NULL, 0);
        rec(w, VX_OP_SWAP_BUFFERS, 1, f, 0, NULL, 0);
        assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    }
    assert_true(trace_writer_close(w, err, sizeof err));
    trace_reader *r = open_ok(path);
    assert_true(trace_reader_info(r)->call.count > 8);      /* several per frame */
    for (int f = 7; f >= 0; f--) {
        trace_frame fr;
        assert_true(trace_reader_frame(r, (uint64_t)f, &fr));
        assert_int_equal(fr.last_record - fr.first_record, per[f]);
        assert_true(trace_reader_seek(r, fr.first_record));
        trace_call c;
        for (int k = 0; k < per[f]; k++) {
            assert_int_equal(trace_reader_next(r, &c), 1);
            assert_int_equal(c.i[0], 1000 * f + k);
            assert_int_equal(c.index, fr.first_record + (uint64_t)k);
        }
        assert_int_equal(trace_reader_next(r, &c), 1);
        assert_int_equal(c.op, VX_OP_SWAP_BUFFERS);
    }
    assert_false(trace_reader_seek(r, trace_reader_info(r)->records + 1));
    assert_non_null(strstr(trace_reader_error(r), "past the end"));
    assert_true(trace_reader_check(r, NULL));
    trace_reader_close(r);
}

/* ---- limits and errors ---- */

static void test_reader_limits(void **state)
{
    (void)state;
    const char *path = tmp_path("limits.vxt");
    char err[600];
    trace_writer *w = trace_writer_create(path, NULL, err, sizeof err);
    assert_non_null(w);
    uint8_t *big = calloc(1 << 20, 1);
    assert_non_null(big);
    uint64_t id;
    assert_true(trace_writer_blob(w, big, 1 << 20, &id));
    rec(w, VX_OP_SWAP_BUFFERS, 1, 0, 0, &id, 1);
    assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    assert_true(trace_writer_close(w, err, sizeof err));
    free(big);
    trace_reader_opts o;
    trace_reader_opts_default(&o);
    o.max_body = 4096;
    trace_reader *r = trace_reader_open(path, &o, err, sizeof err);
    assert_null(r);
    assert_non_null(strstr(err, "exceeds the 4096-byte limit"));
    assert_non_null(strstr(err, "offset"));
    trace_reader_opts_default(&o);
    o.max_memory = 1000;
    r = trace_reader_open(path, &o, err, sizeof err);
    assert_non_null(r);
    const void *d;
    size_t n;
    assert_false(trace_reader_blob(r, 1, &d, &n));
    assert_non_null(strstr(trace_reader_error(r), "memory limit"));
    trace_reader_close(r);
    /* Files that are not traces. */
    r = trace_reader_open(tmp_path("missing.vxt"), NULL, err, sizeof err);
    assert_null(r);
    assert_non_null(strstr(err, "cannot open"));
    r = trace_reader_open(tmp_dir, NULL, err, sizeof err);
    assert_null(r);
    assert_non_null(strstr(err, "not a regular file"));
    r = trace_reader_open_mem(NULL, 0, NULL, NULL, err, sizeof err);
    assert_null(r);
    assert_non_null(strstr(err, "too short"));
    r = trace_reader_open_mem("GIF89a..........................", 32, "x", NULL, err, sizeof err);
    assert_null(r);
    assert_non_null(strstr(err, "not a Voxelator trace"));
}

static void test_writer_errors(void **state)
{
    (void)state;
    char err[400];
    trace_writer_opts o;
    trace_writer_opts_default(&o);
    assert_null(trace_writer_create(NULL, NULL, err, sizeof err));
    assert_non_null(strstr(err, "no output path"));
    assert_null(trace_writer_create(tmp_path("no/such/dir.vxt"), NULL, err, sizeof err));
    assert_non_null(strstr(err, "cannot create"));
    o.level = 20;
    assert_null(trace_writer_create(tmp_path("lvl.vxt"), &o, err, sizeof err));
    assert_non_null(strstr(err, "zstd level 20"));
    trace_writer *w = trace_writer_create(tmp_path("bad.vxt"), NULL, err, sizeof err);
    assert_non_null(w);
    assert_false(trace_writer_frame(w, 1, 0, 0, 0));             /* nothing to end */
    assert_non_null(strstr(trace_writer_error(w), "no records"));
    assert_false(trace_writer_close(w, err, sizeof err));
    assert_non_null(strstr(err, "no records"));
    w = trace_writer_create(tmp_path("bad.vxt"), NULL, err, sizeof err);
    uint64_t ghost = 5, id;
    int64_t i[8] = { 0 };
    double d[16] = { 0 };
    assert_false(trace_writer_record(w, VX_OP_CLEAR, 1, i, d, &ghost, 1, NULL));
    assert_non_null(strstr(trace_writer_error(w), "refers to blob 5"));
    assert_false(trace_writer_blob(w, "x", 1, &id));            /* failed stays failed */
    trace_writer_abandon(w);
    w = trace_writer_create(tmp_path("bad.vxt"), NULL, err, sizeof err);
    assert_false(trace_writer_blob(w, NULL, 10, &id));
    assert_non_null(strstr(trace_writer_error(w), "no data"));
    trace_writer_abandon(w);
    /* A full disk: /dev/full refuses every write, seen at the frame's flush. */
    if (access("/dev/full", W_OK) == 0) {
        w = trace_writer_create("/dev/full", NULL, err, sizeof err);
        if (w) {
            rec(w, VX_OP_CLEAR, 1, 0, 0, NULL, 0);
            bool ok = trace_writer_frame(w, 1, 0, 0, 0);
            bool closed = trace_writer_close(w, err, sizeof err);
            assert_false(ok && closed);
            printf("writing to /dev/full: %s\n", err);
        } else {
            assert_non_null(strstr(err, "/dev/full"));
        }
    }
}

/* A frame whose last record is not a vxSwapBuffers fails the check. */
static void test_check_frame_boundaries(void **state)
{
    (void)state;
    const char *path = tmp_path("bound.vxt");
    char err[400];
    trace_writer *w = trace_writer_create(path, NULL, err, sizeof err);
    rec(w, VX_OP_CLEAR, 1, 0, 0, NULL, 0);
    assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    assert_true(trace_writer_close(w, err, sizeof err));
    trace_reader *r = open_ok(path);
    assert_false(trace_reader_check(r, NULL));
    assert_non_null(strstr(trace_reader_error(r), "where the frame table has a vxSwapBuffers"));
    trace_reader_close(r);
    w = trace_writer_create(path, NULL, err, sizeof err);
    rec(w, VX_OP_SWAP_BUFFERS, 1, 0, 0, NULL, 0);
    rec(w, VX_OP_CLEAR, 1, 0, 0, NULL, 0);
    assert_true(trace_writer_frame(w, 1, 0, 0, 0));
    assert_true(trace_writer_close(w, err, sizeof err));
    r = open_ok(path);
    assert_false(trace_reader_check(r, NULL));
    assert_non_null(strstr(trace_reader_error(r), "is not in the frame table"));
    trace_reader_close(r);
    /* An image blob of the wrong size. */
    w = trace_writer_create(path, NULL, err, sizeof err);
    uint64_t id;
    assert_true(trace_writer_blob(w, "abc", 3, &id));
    rec(w, VX_OP_SWAP_BUFFERS, 1, 0, 0, NULL, 0);
    assert_true(trace_writer_frame(w, 1, id, 4, 4));
    assert_true(trace_writer_close(w, err, sizeof err));
    r = open_ok(path);
    assert_false(trace_reader_check(r, NULL));
    assert_non_null(strstr(trace_reader_error(r), "a 4x4 RGBA8 image has 64"));
    trace_reader_close(r);
}

/* ---- cut ---- */

static void test_cut(void **state)
{
    (void)state;
    const char *path = tmp_path("tocut.vxt"), *out = tmp_path("cut.vxt");
    char err[600];
    trace_writer *w = trace_writer_create(path, NULL, err, sizeof err);
    assert_non_null(w);
    uint8_t img[4] = { 1, 2, 3, 4 };
    for (int f = 0; f < 6; f++) {
        rec(w, VX_OP_CLEAR, 1, f, 0, NULL, 0);
        rec(w, VX_OP_SAMPLE_DISTANCE, 1, 0, 0.5 + f, NULL, 0);
        rec(w, VX_OP_SWAP_BUFFERS, 1, 0, 0, NULL, 0);
        img[0] = (uint8_t)f;
        uint64_t id;
        assert_true(trace_writer_blob(w, img, 4, &id));
        assert_true(trace_writer_frame(w, 1, id, 1, 1));
    }
    rec(w, VX_OP_DESTROY_CONTEXT, 1, 1, 0, NULL, 0);
    assert_true(trace_writer_close(w, err, sizeof err));
    trace_reader *r = open_ok(path);
    assert_true(trace_cut(r, 2, 3, out, NULL, err, sizeof err));
    trace_reader *c = open_ok(out);
    const trace_info *in = trace_reader_info(c);
    assert_int_equal(in->frames, 2);
    assert_true(trace_reader_check(c, NULL));
    /* carry begin, 2 carried distances, carry end, then 2 frames of 3 */
    assert_int_equal(in->records, 1 + 2 + 1 + 6);
    trace_call k;
    uint32_t ops[10];
    for (int j = 0; j < 10; j++) {
        assert_int_equal(trace_reader_next(c, &k), 1);
        ops[j] = k.op;
        if (j == 2)
            assert_true(k.d[0] == 1.5);
    }
    assert_int_equal(ops[0], TRACE_REC_CARRY);
    assert_int_equal(ops[1], VX_OP_SAMPLE_DISTANCE);
    assert_int_equal(ops[3], TRACE_REC_CARRY);
    assert_int_equal(ops[4], VX_OP_CLEAR);
    trace_frame f;
    assert_true(trace_reader_frame(c, 1, &f));
    const void *d;
    size_t n;
    assert_true(trace_reader_blob(c, f.image_blob, &d, &n));
    assert_int_equal(((const uint8_t *)d)[0], 3);       /* frame 3's image */
    trace_reader_close(c);
    /* To the end: the tail after the last frame comes along; no carry from frame 0. */
    assert_true(trace_cut(r, 0, UINT64_MAX, out, NULL, err, sizeof err));
    c = open_ok(out);
    assert_int_equal(trace_reader_info(c)->records, 19);
    assert_int_equal(trace_reader_info(c)->frames, 6);
    trace_reader_close(c);
    assert_false(trace_cut(r, 4, 9, out, NULL, err, sizeof err));
    assert_non_null(strstr(err, "outside the trace's 0-5"));
    assert_false(trace_cut(r, 3, 2, out, NULL, err, sizeof err));
    trace_reader_close(r);
    /* A trace without frames cannot be cut. */
    w = trace_writer_create(path, NULL, err, sizeof err);
    rec(w, VX_OP_CLEAR, 1, 0, 0, NULL, 0);
    assert_true(trace_writer_close(w, err, sizeof err));
    r = open_ok(path);
    assert_false(trace_cut(r, 0, 0, out, NULL, err, sizeof err));
    assert_non_null(strstr(err, "no complete frame"));
    trace_reader_close(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc32),
        cmocka_unit_test(test_hash),
        cmocka_unit_test(test_op_tables),
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_deterministic),
        cmocka_unit_test(test_dedup),
        cmocka_unit_test(test_compression),
        cmocka_unit_test(test_index_and_scan),
        cmocka_unit_test(test_truncation_everywhere),
        cmocka_unit_test(test_unknown_chunks_skipped),
        cmocka_unit_test(test_seek_frames),
        cmocka_unit_test(test_reader_limits),
        cmocka_unit_test(test_writer_errors),
        cmocka_unit_test(test_check_frame_boundaries),
        cmocka_unit_test(test_cut),
    };
    return cmocka_run_group_tests(tests, suite_setup, suite_teardown);
}
