/*
** tests/test_blocks.c -- block geometry, the block codec (round trips on random
** and structured data for every format, hand-made and malformed streams) and the
** voxel reader against a linear volume (edge blocks, compressed and skipped
** blocks, a one-block cache, malformed blocks).
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <cmocka.h>
#include "api/voxelator.h"
#include "api/vx_blocks.h"

static const VXenum k_formats[6] = {
    VX_INTENSITY8, VX_INTENSITY12, VX_INTENSITY16,
    VX_INTENSITY8_INDEX8, VX_INTENSITY12_INDEX8, VX_INTENSITY16_INDEX8
};

/* xorshift: deterministic test data. */
static uint32_t g_seed = 12345;
static uint32_t rnd(void)
{
    g_seed ^= g_seed << 13;
    g_seed ^= g_seed >> 17;
    g_seed ^= g_seed << 5;
    return g_seed;
}

/* ---- geometry ---- */

static void test_geometry(void **state)
{
    (void)state;
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, 10, 7, 5, 4));
    assert_true(g.nbx == 3 && g.nby == 2 && g.nbz == 2 && g.count == 12);
    int lo[3], dim[3];
    vx_block_extent(&g, 11, lo, dim);          /* the far corner: clipped on every axis */
    assert_true(lo[0] == 8 && lo[1] == 4 && lo[2] == 4);
    assert_true(dim[0] == 2 && dim[1] == 3 && dim[2] == 1);
    vx_block_extent(&g, 4, lo, dim);           /* bx=1, by=1, bz=0 */
    assert_true(lo[0] == 4 && lo[1] == 4 && lo[2] == 0 && dim[0] == 4 && dim[1] == 3 && dim[2] == 4);
    vx_block_extent(&g, 12, lo, dim);
    assert_true(dim[0] == 0 && dim[1] == 0 && dim[2] == 0);
    vx_block_extent(&g, -1, lo, dim);
    assert_true(dim[0] == 0);
    assert_int_equal(vx_block_of_voxel(&g, 9, 6, 4), 11);
    assert_int_equal(vx_block_of_voxel(&g, 5, 0, 0), 1);
    assert_int_equal(vx_block_of_voxel(&g, 3, 4, 0), 3);
    assert_int_equal(vx_block_of_voxel(&g, 10, 0, 0), -1);
    assert_int_equal(vx_block_of_voxel(&g, 0, -1, 0), -1);
    /* Every voxel is in exactly the block whose extent holds it. */
    for (int k = 0; k < 5; k++)
        for (int j = 0; j < 7; j++)
            for (int i = 0; i < 10; i++) {
                int b = vx_block_of_voxel(&g, i, j, k);
                vx_block_extent(&g, b, lo, dim);
                assert_true(i >= lo[0] && i < lo[0] + dim[0] && j >= lo[1] && j < lo[1] + dim[1] &&
                            k >= lo[2] && k < lo[2] + dim[2]);
            }
    assert_true(vx_block_geom_init(&g, 1, 1, 1, 32) && g.count == 1);
    assert_false(vx_block_geom_init(&g, 0, 1, 1, 4));
    assert_false(vx_block_geom_init(&g, 1, -1, 1, 4));
    assert_false(vx_block_geom_init(&g, 1, 1, 1, 0));
    assert_false(vx_block_geom_init(&g, 1 << 30, 1 << 30, 4, 1));      /* count overflows int */
    assert_true(vx_block_geom_init(&g, 1 << 30, 1 << 30, 4, 1 << 16));

    for (int f = 0; f < 6; f++) {
        assert_int_equal(vx_format_voxel_bytes(k_formats[f]), f % 3 == 0 ? 1 : 2);
        assert_int_equal(vx_format_has_index(k_formats[f]), f >= 3);
        static const int bits[3] = { 8, 12, 16 };
        assert_int_equal(vx_format_bits(k_formats[f]), bits[f % 3]);
        assert_int_equal(vx_format_raw_bytes(k_formats[f], 10),
                         10 * (size_t)(vx_format_voxel_bytes(k_formats[f]) + (f >= 3)));
    }
    assert_int_equal(vx_format_voxel_bytes(0x1234), 0);
    assert_false(vx_format_has_index(0x1234));
    assert_int_equal(vx_format_bits(0x1234), 0);
    assert_int_equal(vx_format_raw_bytes(0x1234, 10), 0);
    assert_int_equal(vx_format_raw_bytes(VX_INTENSITY16_INDEX8, SIZE_MAX / 2), 0);  /* overflow */
}

/* ---- codec ---- */

/* Fills a block's raw planes; zero_pct of the elements are zero, in runs of up to maxrun. */
static void fill(uint8_t *raw, VXenum fmt, size_t n, int zero_pct, int maxrun)
{
    int vb = vx_format_voxel_bytes(fmt);
    size_t planes = vx_format_raw_bytes(fmt, n);
    memset(raw, 0, planes);
    for (size_t i = 0; i < n;) {
        size_t run = 1 + rnd() % (uint32_t)maxrun;
        bool zero = (int)(rnd() % 100) < zero_pct;
        for (size_t k = 0; k < run && i < n; k++, i++) {
            uint16_t v = zero ? 0 : (uint16_t)(1 + rnd() % 0xfffe);
            if (vb == 1)
                raw[i] = zero ? 0 : (uint8_t)(1 + rnd() % 255);
            else
                memcpy(raw + 2 * i, &v, 2);
            if (vx_format_has_index(fmt))
                raw[n * vb + i] = (rnd() % 3 == 0) ? 0 : (uint8_t)rnd();
        }
    }
}

static void roundtrip(VXenum fmt, const uint8_t *raw, size_t n, size_t *coded)
{
    size_t rawb = vx_format_raw_bytes(fmt, n);
    size_t cap = vx_codec_bound(rawb);
    uint8_t *c = malloc(cap), *d = malloc(rawb + 1), *c2 = malloc(cap);
    assert_non_null(c); assert_non_null(d); assert_non_null(c2);
    size_t nc = 0, nc2 = 0;
    assert_true(vx_codec_compress(fmt, n, raw, c, cap, &nc));
    assert_true(nc <= cap);
    assert_true(vx_codec_compress(fmt, n, raw, c2, cap, &nc2));    /* deterministic */
    assert_int_equal(nc, nc2);
    assert_memory_equal(c, c2, nc);
    const char *why = "x";
    size_t where = 99;
    d[rawb] = 0xee;
    assert_true(vx_codec_decompress(fmt, n, c, nc, d, &why, &where));
    assert_null(why);
    assert_memory_equal(d, raw, rawb);
    assert_int_equal(d[rawb], 0xee);           /* never writes past the block */
    /* One byte short never decodes, and never reads past in_bytes (ASan watches). */
    uint8_t *shortc = malloc(nc ? nc - 1 : 1);
    if (nc > 0) {
        memcpy(shortc, c, nc - 1);
        assert_false(vx_codec_decompress(fmt, n, shortc, nc - 1, d, &why, &where));
        assert_non_null(why);
    }
    free(shortc);
    if (coded)
        *coded = nc;
    free(c); free(d); free(c2);
}

static void test_codec_roundtrip(void **state)
{
    (void)state;
    const size_t sizes[] = { 1, 2, 3, 64, 127, 128, 129, 255, 256, 257, 1000, 4096 };
    const int zeros[] = { 0, 10, 50, 90, 100 };
    const int runs[] = { 1, 3, 200 };
    int cases = 0;
    for (int f = 0; f < 6; f++)
        for (size_t si = 0; si < sizeof sizes / sizeof sizes[0]; si++)
            for (size_t zi = 0; zi < 5; zi++)
                for (size_t ri = 0; ri < 3; ri++) {
                    size_t n = sizes[si];
                    uint8_t *raw = malloc(vx_format_raw_bytes(k_formats[f], n));
                    fill(raw, k_formats[f], n, zeros[zi], runs[ri]);
                    roundtrip(k_formats[f], raw, n, NULL);
                    free(raw);
                    cases++;
                }
    printf("codec round trips: %d\n", cases);

    /* 12-bit data keep their high bits: the codec is lossless on the stored words. */
    uint16_t w[5] = { 0xf001, 0, 0x0fff, 0xa000, 0 };
    roundtrip(VX_INTENSITY12, (const uint8_t *)w, 5, NULL);

    /* Worst cases for the bound: alternating single zeros and literals. */
    for (int f = 0; f < 6; f++) {
        size_t n = 4096;
        size_t rawb = vx_format_raw_bytes(k_formats[f], n);
        uint8_t *raw = calloc(rawb, 1);
        int vb = vx_format_voxel_bytes(k_formats[f]);
        for (int pat = 0; pat < 3; pat++) {
            memset(raw, 0, rawb);
            for (size_t i = 0; i < n; i++) {
                bool nz = pat == 0 ? (i % 2 == 0) : pat == 1 ? (i % 3 != 2) : (i % 3 == 0);
                if (nz)
                    memset(raw + i * vb, 0x11, (size_t)vb);
                if (vx_format_has_index(k_formats[f]) && nz)
                    raw[n * vb + i] = 3;
            }
            size_t nc;
            roundtrip(k_formats[f], raw, n, &nc);
            assert_true(nc <= vx_codec_bound(rawb));
        }
        free(raw);
    }
}

static void test_codec_exact_streams(void **state)
{
    (void)state;
    /* All zeros: one run token per 128 voxels and plane. */
    uint8_t raw[1024] = { 0 }, c[64], d[1024];
    size_t nc;
    assert_true(vx_codec_compress(VX_INTENSITY8, 64, raw, c, sizeof c, &nc));
    assert_int_equal(nc, 1);
    assert_int_equal(c[0], 0x3f);
    assert_true(vx_codec_compress(VX_INTENSITY16_INDEX8, 300, raw, c, sizeof c, &nc));
    uint8_t expect_z[6] = { 0x7f, 0x7f, 0x2b, 0x7f, 0x7f, 0x2b };
    assert_int_equal(nc, 6);
    assert_memory_equal(c, expect_z, 6);
    /* 16-bit literals are little-endian in the stream. */
    uint16_t w[3] = { 0x1234, 0, 0x00ff };
    assert_true(vx_codec_compress(VX_INTENSITY16, 3, w, c, sizeof c, &nc));
    uint8_t expect_w[6] = { 0x80, 0x34, 0x12, 0x00, 0x80, 0xff };
    assert_int_equal(nc, 7);
    assert_memory_equal(c, expect_w, 6);
    assert_int_equal(c[6], 0x00);
    /* A hand-made stream: 3 zeros, then literals 5, 6; index plane: literal 9, 4 zeros. */
    const uint8_t s[] = { 0x02, 0x81, 5, 6, 0x80, 9, 0x03 };
    assert_true(vx_codec_decompress(VX_INTENSITY8_INDEX8, 5, s, sizeof s, d, NULL, NULL));
    const uint8_t expect_d[10] = { 0, 0, 0, 5, 6, 9, 0, 0, 0, 0 };
    assert_memory_equal(d, expect_d, 10);
    /* A single zero inside 8-bit literals stays a literal; two break the run. */
    const uint8_t r8[6] = { 1, 0, 2, 0, 0, 3 };
    assert_true(vx_codec_compress(VX_INTENSITY8, 6, r8, c, sizeof c, &nc));
    const uint8_t expect_r[7] = { 0x82, 1, 0, 2, 0x01, 0x80, 3 };
    assert_int_equal(nc, 7);
    assert_memory_equal(c, expect_r, 7);
    /* Capacity too small fails, never overruns. */
    uint8_t rnd_raw[256];
    for (int i = 0; i < 256; i++)
        rnd_raw[i] = (uint8_t)(i | 1);
    uint8_t small[300];
    memset(small, 0xcc, sizeof small);
    assert_false(vx_codec_compress(VX_INTENSITY8, 256, rnd_raw, small, 100, &nc));
    assert_int_equal(small[100], 0xcc);
    assert_false(vx_codec_compress(VX_INTENSITY8, 4, rnd_raw, small, 0, &nc));
    assert_false(vx_codec_compress(0x1234, 4, rnd_raw, small, 100, &nc));
    assert_int_equal(vx_codec_bound(SIZE_MAX - 1), SIZE_MAX);
}

typedef struct bad_stream {
    const char *name;
    VXenum      fmt;
    size_t      nvox;
    uint8_t     bytes[8];
    size_t      len;
    const char *why;
    size_t      where;
} bad_stream;

static void test_codec_malformed(void **state)
{
    (void)state;
    static const bad_stream k_bad[] = {
        { "zero length",          VX_INTENSITY8, 4, { 0 }, 0, "empty stream", 0 },
        { "run past end",         VX_INTENSITY8, 4, { 0x04 }, 1, "zero run past the end of the plane", 0 },
        { "run past end later",   VX_INTENSITY8, 4, { 0x01, 0x02 }, 2, "zero run past the end of the plane", 1 },
        { "literal past end",     VX_INTENSITY8, 2, { 0x82, 1, 2, 3 }, 4, "literal run past the end of the plane", 0 },
        { "truncated literal",    VX_INTENSITY8, 4, { 0x83, 1, 2 }, 3, "truncated literal", 0 },
        { "truncated 16-bit",     VX_INTENSITY16, 2, { 0x81, 1, 2, 3 }, 4, "truncated literal", 0 },
        { "trailing bytes",       VX_INTENSITY8, 4, { 0x03, 0x00 }, 2, "trailing bytes after the last plane", 1 },
        { "stream ends early",    VX_INTENSITY8, 4, { 0x01 }, 1, "stream ends before the plane is complete", 1 },
        { "index plane missing",  VX_INTENSITY8_INDEX8, 4, { 0x03 }, 1, "stream ends before the plane is complete", 1 },
        { "index run past end",   VX_INTENSITY12_INDEX8, 2, { 0x01, 0x05 }, 2, "zero run past the end of the plane", 1 },
    };
    uint8_t out[64];
    for (size_t i = 0; i < sizeof k_bad / sizeof k_bad[0]; i++) {
        const bad_stream *b = &k_bad[i];
        const char *why = NULL;
        size_t where = 1234;
        bool ok = vx_codec_decompress(b->fmt, b->nvox, b->bytes, b->len, out, &why, &where);
        printf("  %-20s -> %s at byte %zu\n", b->name, why ? why : "(ok)", where);
        assert_false(ok);
        assert_non_null(why);
        assert_string_equal(why, b->why);
        assert_int_equal(where, b->where);
    }
    const char *why = NULL;
    assert_false(vx_codec_decompress(VX_INTENSITY8, 4, NULL, 4, out, &why, NULL));
    assert_non_null(why);
    assert_false(vx_codec_decompress(0x1234, 4, out, 4, out, &why, NULL));
    assert_string_equal(why, "unknown voxel format");
}

/* ---- the reader ---- */

typedef struct test_volume {
    VXenum   fmt;
    int      nx, ny, nz, B;
    uint16_t *lin;          /* linear intensities (stored words) */
    uint8_t  *idx;          /* linear index or NULL */
    vx_block_geom g;
    uint8_t **raw;          /* per block raw planes */
    uint8_t **comp;         /* per block compressed stream */
    VXsizei  *csize, *rsize;
} test_volume;

static void tv_make(test_volume *v, VXenum fmt, int nx, int ny, int nz, int B)
{
    memset(v, 0, sizeof *v);
    v->fmt = fmt; v->nx = nx; v->ny = ny; v->nz = nz; v->B = B;
    size_t n = (size_t)nx * ny * nz;
    v->lin = malloc(n * sizeof *v->lin);
    v->idx = vx_format_has_index(fmt) ? malloc(n) : NULL;
    int vb = vx_format_voxel_bytes(fmt);
    for (size_t i = 0; i < n; i++) {
        uint32_t r = rnd();
        uint16_t val = (r % 4 == 0) ? 0 : (uint16_t)(r >> 8);
        if (vb == 1)
            val &= 0xff;
        v->lin[i] = val;                    /* 12-bit data keep high bits set: masked on read */
        if (v->idx)
            v->idx[i] = (uint8_t)(r >> 3);
    }
    assert_true(vx_block_geom_init(&v->g, nx, ny, nz, B));
    v->raw = calloc((size_t)v->g.count, sizeof *v->raw);
    v->comp = calloc((size_t)v->g.count, sizeof *v->comp);
    v->csize = calloc((size_t)v->g.count, sizeof *v->csize);
    v->rsize = calloc((size_t)v->g.count, sizeof *v->rsize);
    for (int b = 0; b < v->g.count; b++) {
        int lo[3], dim[3];
        vx_block_extent(&v->g, b, lo, dim);
        size_t nv = (size_t)dim[0] * dim[1] * dim[2];
        size_t rb = vx_format_raw_bytes(fmt, nv);
        v->raw[b] = malloc(rb);
        v->rsize[b] = (VXsizei)rb;
        for (int z = 0; z < dim[2]; z++)
            for (int y = 0; y < dim[1]; y++)
                for (int x = 0; x < dim[0]; x++) {
                    size_t li = ((size_t)(lo[2] + z) * ny + (lo[1] + y)) * nx + (lo[0] + x);
                    size_t bi = ((size_t)z * dim[1] + y) * dim[0] + x;
                    if (vb == 1)
                        v->raw[b][bi] = (uint8_t)v->lin[li];
                    else
                        memcpy(v->raw[b] + 2 * bi, &v->lin[li], 2);
                    if (v->idx)
                        v->raw[b][nv * vb + bi] = v->idx[li];
                }
        size_t cap = vx_codec_bound(rb), nc;
        v->comp[b] = malloc(cap);
        assert_true(vx_codec_compress(fmt, nv, v->raw[b], v->comp[b], cap, &nc));
        v->csize[b] = (VXsizei)nc;
    }
}

static void tv_free(test_volume *v)
{
    for (int b = 0; b < v->g.count; b++) {
        free(v->raw[b]);
        free(v->comp[b]);
    }
    free(v->raw); free(v->comp); free(v->csize); free(v->rsize);
    free(v->lin); free(v->idx);
}

static vx_state tv_state(const test_volume *v)
{
    vx_state s;
    memset(&s, 0, sizeof s);
    s.nx = v->nx; s.ny = v->ny; s.nz = v->nz;
    s.block = v->B;
    s.format = v->fmt;
    s.bits = vx_format_bits(v->fmt);
    s.has_index = vx_format_has_index(v->fmt);
    return s;
}

/* Block b's action in a mixed list: compressed, uncompressed or skipped by pattern. */
static VXenum mixed_action(int b)
{
    return b % 3 == 0 ? VX_RENDER_COMPRESSED : b % 3 == 1 ? VX_RENDER_UNCOMPRESSED : VX_SKIP;
}

static int clampi(int v, int hi) { return v < 0 ? 0 : v > hi ? hi : v; }

static void check_reader(test_volume *v, int cache_blocks)
{
    vx_state s = tv_state(v);
    int nb = v->g.count;
    const void **ptr = malloc((size_t)nb * sizeof *ptr);
    VXenum *act = malloc((size_t)nb * sizeof *act);
    VXsizei *size = malloc((size_t)nb * sizeof *size);
    for (int b = 0; b < nb; b++) {
        act[b] = mixed_action(b);
        ptr[b] = act[b] == VX_RENDER_COMPRESSED ? (const void *)v->comp[b] :
                 act[b] == VX_RENDER_UNCOMPRESSED ? (const void *)v->raw[b] : NULL;
        size[b] = act[b] == VX_RENDER_COMPRESSED ? v->csize[b] : v->rsize[b];
    }
    vx_block_list bl = { nb, ptr, act, size };
    char err[200];
    vx_voxel_reader *r = vx_reader_create(&s, &bl, cache_blocks, err, sizeof err);
    assert_non_null(r);
    uint16_t vmask = s.bits == 12 ? 0x0fff : 0xffff;
    /* Every voxel, plus a margin outside that must read clamped. */
    for (int k = -1; k <= v->nz; k++)
        for (int j = -1; j <= v->ny; j++)
            for (int i = -1; i <= v->nx; i++) {
                int ci = clampi(i, v->nx - 1), cj = clampi(j, v->ny - 1), ck = clampi(k, v->nz - 1);
                size_t li = ((size_t)ck * v->ny + cj) * v->nx + ci;
                int b = vx_block_of_voxel(&v->g, ci, cj, ck);
                bool skip = act[b] == VX_SKIP;
                uint16_t want = skip ? 0 : (uint16_t)(v->lin[li] & vmask);
                uint8_t want_idx = (skip || !v->idx) ? 0 : v->idx[li];
                assert_int_equal(vx_reader_intensity(r, i, j, k), want);
                assert_int_equal(vx_reader_index(r, i, j, k), want_idx);
                assert_int_equal(vx_reader_skipped(r, i, j, k), skip);
            }
    assert_null(vx_reader_error(r));
    /* Whole blocks; the fast pointer path never copies uncompressed blocks. */
    uint8_t *buf = malloc((size_t)v->rsize[0]);
    for (int b = 0; b < nb; b++) {
        assert_true(vx_reader_block(r, b, buf, err, sizeof err));
        if (act[b] == VX_SKIP) {
            for (VXsizei q = 0; q < v->rsize[b]; q++)
                assert_int_equal(buf[q], 0);
            assert_null(vx_reader_block_ptr(r, b));
        } else {
            assert_memory_equal(buf, v->raw[b], (size_t)v->rsize[b]);
            const void *p = vx_reader_block_ptr(r, b);
            assert_non_null(p);
            if (act[b] == VX_RENDER_UNCOMPRESSED)
                assert_ptr_equal(p, v->raw[b]);
            else {
                assert_ptr_not_equal(p, v->comp[b]);
                assert_memory_equal(p, v->raw[b], (size_t)v->rsize[b]);
            }
        }
    }
    assert_null(vx_reader_block_ptr(r, nb));
    assert_false(vx_reader_block(r, nb, buf, err, sizeof err));
    free(buf);
    vx_reader_destroy(r);
    free(ptr); free(act); free(size);
}

static void test_reader_matches_linear(void **state)
{
    (void)state;
    for (int f = 0; f < 6; f++) {
        test_volume v;
        tv_make(&v, k_formats[f], 10, 7, 5, 4);     /* edge blocks clipped on every axis */
        check_reader(&v, 8);
        check_reader(&v, 1);                        /* one cache slot: decodes over and over */
        tv_free(&v);
    }
    test_volume v;
    tv_make(&v, VX_INTENSITY16_INDEX8, 1, 1, 1, 32);
    check_reader(&v, 4);
    tv_free(&v);
    tv_make(&v, VX_INTENSITY8, 33, 2, 1, 16);
    check_reader(&v, 2);
    tv_free(&v);
}

static void test_reader_errors(void **state)
{
    (void)state;
    test_volume v;
    tv_make(&v, VX_INTENSITY8, 8, 4, 4, 4);         /* 2 blocks */
    vx_state s = tv_state(&v);
    const void *ptr[2] = { v.raw[0], v.raw[1] };
    VXenum act[2] = { VX_RENDER_UNCOMPRESSED, VX_RENDER_UNCOMPRESSED };
    VXsizei size[2] = { v.rsize[0], v.rsize[1] };
    char err[200];
    vx_block_list bl = { 1, ptr, act, size };
    assert_null(vx_reader_create(&s, &bl, 4, err, sizeof err));
    printf("  count: %s\n", err);
    assert_non_null(strstr(err, "1 blocks given"));
    bl.count = 2;
    ptr[1] = NULL;
    assert_null(vx_reader_create(&s, &bl, 4, err, sizeof err));
    assert_non_null(strstr(err, "block 1"));
    ptr[1] = v.comp[1];
    act[1] = VX_RENDER_COMPRESSED;
    bl.size = NULL;
    assert_null(vx_reader_create(&s, &bl, 4, err, sizeof err));
    assert_non_null(strstr(err, "block 1"));
    bl.size = size;
    act[1] = 0x1234;
    assert_null(vx_reader_create(&s, &bl, 4, err, sizeof err));
    assert_non_null(strstr(err, "invalid action"));
    vx_state none = s;
    none.nx = 0;
    assert_null(vx_reader_create(&none, &bl, 4, err, sizeof err));
    assert_null(vx_reader_create(&s, NULL, 4, NULL, 0));

    /* A malformed compressed block reads as zeros and reports itself once. */
    act[1] = VX_RENDER_COMPRESSED;
    size[1] = v.csize[1] - 1;
    vx_voxel_reader *r = vx_reader_create(&s, &bl, 4, err, sizeof err);
    assert_non_null(r);
    assert_null(vx_reader_error(r));
    assert_int_equal(vx_reader_intensity(r, 0, 0, 0), v.lin[0]);
    assert_int_equal(vx_reader_intensity(r, 5, 1, 1), 0);
    assert_int_equal(vx_reader_intensity(r, 6, 1, 1), 0);
    assert_non_null(vx_reader_error(r));
    printf("  malformed: %s\n", vx_reader_error(r));
    assert_non_null(strstr(vx_reader_error(r), "block 1"));
    assert_null(vx_reader_block_ptr(r, 1));
    uint8_t buf[64];
    assert_false(vx_reader_block(r, 1, buf, err, sizeof err));
    assert_non_null(strstr(err, "block 1"));
    assert_true(vx_reader_block(r, 0, buf, err, sizeof err));
    vx_reader_destroy(r);
    vx_reader_destroy(NULL);
    tv_free(&v);
}

/* The per-voxel path renderers use: a figure, printed, not gated (ASan is slow). */
static void test_reader_speed(void **state)
{
    (void)state;
    test_volume v;
    tv_make(&v, VX_INTENSITY16, 64, 64, 64, 16);
    vx_state s = tv_state(&v);
    int nb = v.g.count;
    const void **ptr = malloc((size_t)nb * sizeof *ptr);
    VXenum *act = malloc((size_t)nb * sizeof *act);
    for (int b = 0; b < nb; b++) {
        ptr[b] = v.raw[b];
        act[b] = VX_RENDER_UNCOMPRESSED;
    }
    vx_block_list bl = { nb, ptr, act, NULL };
    vx_voxel_reader *r = vx_reader_create(&s, &bl, 8, NULL, 0);
    assert_non_null(r);
    uint64_t sum = 0, want = 0;
    for (size_t i = 0; i < (size_t)64 * 64 * 64; i++)
        want += v.lin[i];
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    int reps = 4;
    for (int rep = 0; rep < reps; rep++)
        for (int k = 0; k < 64; k++)
            for (int j = 0; j < 64; j++)
                for (int i = 0; i < 64; i++)
                    sum += vx_reader_intensity(r, i, j, k);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double sec = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    printf("reader: %.1f M voxel reads/s, uncompressed 16-bit (expected > 50 optimised)\n",
           reps * 64.0 * 64 * 64 / sec / 1e6);
    assert_true(sum == want * (uint64_t)reps);
    vx_reader_destroy(r);
    free(ptr); free(act);
    tv_free(&v);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_geometry),
        cmocka_unit_test(test_codec_roundtrip),
        cmocka_unit_test(test_codec_exact_streams),
        cmocka_unit_test(test_codec_malformed),
        cmocka_unit_test(test_reader_matches_linear),
        cmocka_unit_test(test_reader_errors),
        cmocka_unit_test(test_reader_speed),
    };
    return cmocka_run_group_tests_name("blocks", tests, NULL, NULL);
}
