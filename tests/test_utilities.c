/*
** tests/test_utilities.c -- the vxu utilities: building, converting, compressing
** and decompressing block sets (round trips against the linear volume), single
** block codec calls, marking empty blocks (intensity, gradient, index, opacity
** correction), loading raw files, and every error path with its detail.
*/
#include <limits.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "api/vx_blocks.h"

static const VXenum k_formats[6] = {
    VX_INTENSITY8, VX_INTENSITY12, VX_INTENSITY16,
    VX_INTENSITY8_INDEX8, VX_INTENSITY12_INDEX8, VX_INTENSITY16_INDEX8
};

static uint32_t g_seed = 777;
static uint32_t rnd(void)
{
    g_seed ^= g_seed << 13;
    g_seed ^= g_seed >> 17;
    g_seed ^= g_seed << 5;
    return g_seed;
}

typedef struct linvol {
    VXenum fmt;
    int nx, ny, nz;
    void *inten;            /* 1 or 2 bytes per voxel */
    uint8_t *index;
} linvol;

static void lv_make(linvol *v, VXenum fmt, int nx, int ny, int nz, int zero_pct)
{
    v->fmt = fmt; v->nx = nx; v->ny = ny; v->nz = nz;
    size_t n = (size_t)nx * ny * nz;
    int vb = vx_format_voxel_bytes(fmt);
    v->inten = malloc(n * (size_t)vb);
    v->index = vx_format_has_index(fmt) ? malloc(n) : NULL;
    for (size_t i = 0; i < n; i++) {
        bool zero = (int)(rnd() % 100) < zero_pct;
        uint16_t w = zero ? 0 : (uint16_t)(1 + rnd() % 0xfffe);
        if (vb == 1)
            ((uint8_t *)v->inten)[i] = (uint8_t)(zero ? 0 : 1 + w % 255);
        else
            ((uint16_t *)v->inten)[i] = w;
        if (v->index)
            v->index[i] = zero ? 0 : (uint8_t)rnd();
    }
}

static void lv_free(linvol *v)
{
    free(v->inten);
    free(v->index);
}

static uint16_t lv_at(const linvol *v, int i, int j, int k)
{
    size_t n = ((size_t)k * v->ny + j) * v->nx + i;
    return vx_format_voxel_bytes(v->fmt) == 1 ? ((uint8_t *)v->inten)[n] : ((uint16_t *)v->inten)[n];
}

/* Compares a set with the linear volume voxel by voxel through the reader and
** whole blocks raw (12-bit data compare unmasked, the codec being lossless). */
static void check_set(const VXUblocks *b, const linvol *v)
{
    assert_int_equal(b->nx, v->nx);
    assert_int_equal(b->format, v->fmt);
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, b->nx, b->ny, b->nz, b->block));
    assert_int_equal(b->count, g.count);
    assert_true(b->nbx == g.nbx && b->nby == g.nby && b->nbz == g.nbz);
    vx_state s;
    memset(&s, 0, sizeof s);
    s.nx = b->nx; s.ny = b->ny; s.nz = b->nz; s.block = b->block; s.format = b->format;
    vx_block_list bl = { b->count, (const void *const *)b->blocks, b->actions, b->sizes };
    vx_voxel_reader *r = vx_reader_create(&s, &bl, 8, NULL, 0);
    assert_non_null(r);
    int vb = vx_format_voxel_bytes(b->format);
    uint8_t *buf = malloc(vx_format_raw_bytes(b->format, (size_t)b->block * b->block * b->block));
    for (int k = 0; k < g.count; k++) {
        if (b->actions[k] == VX_SKIP)
            continue;
        int lo[3], dim[3];
        vx_block_extent(&g, k, lo, dim);
        assert_true(vx_reader_block(r, k, buf, NULL, 0));
        size_t nv = (size_t)dim[0] * dim[1] * dim[2];
        for (int z = 0; z < dim[2]; z++)
            for (int y = 0; y < dim[1]; y++)
                for (int x = 0; x < dim[0]; x++) {
                    size_t bi = ((size_t)z * dim[1] + y) * dim[0] + x;
                    uint16_t got;
                    if (vb == 1)
                        got = buf[bi];
                    else
                        memcpy(&got, buf + 2 * bi, 2);
                    assert_int_equal(got, lv_at(v, lo[0] + x, lo[1] + y, lo[2] + z));
                    if (v->index) {
                        size_t n = ((size_t)(lo[2] + z) * v->ny + lo[1] + y) * v->nx + lo[0] + x;
                        assert_int_equal(buf[nv * vb + bi], v->index[n]);
                    }
                }
    }
    free(buf);
    vx_reader_destroy(r);
}

/* Pointers and arrays all live inside the one allocation. */
static void check_one_allocation(const VXUblocks *b)
{
    const uint8_t *lo = b->storage;
    assert_non_null(lo);
    assert_true((const uint8_t *)b->blocks >= lo && (const uint8_t *)b->sizes > lo &&
                (const uint8_t *)b->actions > lo);
    for (int k = 0; k < b->count; k++)
        if (b->blocks[k]) {
            assert_true((const uint8_t *)b->blocks[k] > (const uint8_t *)b->actions);
            assert_int_equal(((uintptr_t)b->blocks[k]) % 16, 0);
        }
}

static void test_sizes(void **state)
{
    (void)state;
    assert_int_equal(vxuVoxelBytes(VX_INTENSITY8), 1);
    assert_int_equal(vxuVoxelBytes(VX_INTENSITY12_INDEX8), 2);
    assert_int_equal(vxuVoxelBytes(0x1234), 0);
    assert_int_equal(vxuBlockBytes(VX_INTENSITY16_INDEX8, 10, 7, 5, 4, 0), 64 * 3);
    assert_int_equal(vxuBlockBytes(VX_INTENSITY16_INDEX8, 10, 7, 5, 4, 11), 2 * 3 * 1 * 3);
    assert_int_equal(vxuBlockBytes(VX_INTENSITY8, 10, 7, 5, 4, 12), 0);
    assert_int_equal(vxuBlockBytes(VX_INTENSITY8, 10, 7, 5, 4, -1), 0);
    assert_int_equal(vxuBlockBytes(VX_INTENSITY8, 10, 0, 5, 4, 0), 0);
    assert_int_equal(vxuBlockBytes(0x1234, 10, 7, 5, 4, 0), 0);
    assert_int_equal(vxuBlockBytes(VX_INTENSITY8, 10, 7, 5, 0, 0), 0);
    assert_true(vxuCompressBound(1000) >= 1000 + 1000 / 128 + 2);
}

/* Huge dimensions: the block count overflows int, so the geometry is refused (no
** wrapped count). 2^30 + 1 voxels at edge 512 is 2^21 + 1 blocks per axis, whose cube
** wraps int64 to a negative value whose low 32 bits are a plausible 6291457. */
static void test_geometry_overflow(void **state)
{
    (void)state;
    vx_block_geom g;
    const int big = (1 << 30) + 1;
    bool ok = vx_block_geom_init(&g, big, big, big, 512);
    printf("2^30+1 cubed at edge 512: %s, count %d\n", ok ? "accepted" : "refused", g.count);
    assert_false(ok);
    assert_false(vx_block_geom_init(&g, INT_MAX, INT_MAX, INT_MAX, 512));
    assert_false(vx_block_geom_init(&g, INT_MAX, INT_MAX, INT_MAX, 1));
    assert_false(vx_block_geom_init(&g, INT_MAX, 2, 1, 1));        /* 2^32 - 2 blocks */
    assert_true(vx_block_geom_init(&g, INT_MAX, 1, 1, 1));         /* exactly INT_MAX */
    assert_int_equal(g.count, INT_MAX);
    assert_true(vx_block_geom_init(&g, 65536, 32768, 1, 1) == false);
    assert_int_equal(vxuBlockBytes(VX_INTENSITY16_INDEX8, INT_MAX, INT_MAX, INT_MAX, 512, 0), 0);
    assert_int_equal(vxuBlockBytes(VX_INTENSITY16_INDEX8, big, big, big, 512, 0), 0);
    assert_int_equal(vxuBlockBytes(VX_INTENSITY8, big, big, big, 512, 6291456), 0);
    /* the largest count that fits is still accepted, and its last block sized */
    assert_int_equal(vxuBlockBytes(VX_INTENSITY8, 2048 * 512, 1024 * 512, 1, 512, 2048 * 1024 - 1), 512 * 512);
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, INT_MAX, INT_MAX, INT_MAX, (const uint8_t[1]){ 0 }, NULL, 512, &b),
                     VX_INVALID_VALUE);
    printf("vxuBuildBlocks INT_MAX^3: %s\n", vxuErrorDetail());
}

static void test_build_and_convert(void **state)
{
    (void)state;
    for (int f = 0; f < 6; f++) {
        linvol v;
        lv_make(&v, k_formats[f], 10, 7, 5, 30);
        VXUblocks b, c, d;
        assert_int_equal(vxuBuildBlocks(v.fmt, 10, 7, 5, v.inten, v.index, 4, &b), VX_NO_ERROR);
        assert_int_equal(b.count, 12);
        check_one_allocation(&b);
        for (int k = 0; k < b.count; k++) {
            assert_int_equal(b.actions[k], VX_RENDER_UNCOMPRESSED);
            assert_int_equal((size_t)b.sizes[k], vxuBlockBytes(v.fmt, 10, 7, 5, 4, k));
        }
        check_set(&b, &v);
        /* Re-block to smaller, larger and unit edges, from raw and from compressed. */
        const int edges[] = { 3, 16, 1, 5 };
        for (int e = 0; e < 4; e++) {
            assert_int_equal(vxuConvertBlocks(&b, edges[e], &c), VX_NO_ERROR);
            assert_int_equal(c.block, edges[e]);
            check_set(&c, &v);
            vxuFreeBlocks(&c);
        }
        assert_int_equal(vxuCompressBlocks(&b), VX_NO_ERROR);
        assert_int_equal(vxuConvertBlocks(&b, 6, &d), VX_NO_ERROR);
        for (int k = 0; k < d.count; k++)
            assert_int_equal(d.actions[k], VX_RENDER_UNCOMPRESSED);
        check_set(&d, &v);
        vxuFreeBlocks(&d);
        vxuFreeBlocks(&b);
        assert_null(b.storage);
        assert_int_equal(b.count, 0);
        lv_free(&v);
    }
}

static void test_convert_skipped(void **state)
{
    (void)state;
    linvol v;
    lv_make(&v, VX_INTENSITY8, 8, 8, 8, 0);
    VXUblocks b, c;
    assert_int_equal(vxuBuildBlocks(v.fmt, 8, 8, 8, v.inten, NULL, 4, &b), VX_NO_ERROR);
    for (int k = 0; k < 8; k++)
        if (k != 0)
            b.actions[k] = VX_SKIP;
    assert_int_equal(vxuConvertBlocks(&b, 2, &c), VX_NO_ERROR);
    assert_int_equal(c.count, 64);
    int skipped = 0;
    for (int k = 0; k < 64; k++) {
        int bx = k % 4, by = (k / 4) % 4, bz = k / 16;
        bool from_block0 = bx < 2 && by < 2 && bz < 2;
        assert_int_equal(c.actions[k], from_block0 ? VX_RENDER_UNCOMPRESSED : VX_SKIP);
        skipped += c.actions[k] == VX_SKIP;
    }
    assert_int_equal(skipped, 56);
    /* Skipped data are copied, so un-skipping gives the volume back. */
    for (int k = 0; k < 64; k++)
        c.actions[k] = VX_RENDER_UNCOMPRESSED;
    check_set(&c, &v);
    vxuFreeBlocks(&c);
    /* A mixed output block (edge 8 covers all inputs) is rendered. */
    assert_int_equal(vxuConvertBlocks(&b, 8, &c), VX_NO_ERROR);
    assert_int_equal(c.count, 1);
    assert_int_equal(c.actions[0], VX_RENDER_UNCOMPRESSED);
    check_set(&c, &v);
    vxuFreeBlocks(&c);
    /* A skipped block without data reads as zeros. */
    b.blocks[7] = NULL;
    assert_int_equal(vxuConvertBlocks(&b, 8, &c), VX_NO_ERROR);
    assert_int_equal(((uint8_t *)c.blocks[0])[7 * 64 + 7 * 8 + 7], 0);
    assert_int_equal(((uint8_t *)c.blocks[0])[0], lv_at(&v, 0, 0, 0));
    vxuFreeBlocks(&c);
    vxuFreeBlocks(&b);
    lv_free(&v);
}

static void test_compress_decompress(void **state)
{
    (void)state;
    for (int f = 0; f < 6; f++) {
        linvol v;
        lv_make(&v, k_formats[f], 13, 9, 6, 80);
        VXUblocks b, orig;
        assert_int_equal(vxuBuildBlocks(v.fmt, 13, 9, 6, v.inten, v.index, 4, &b), VX_NO_ERROR);
        assert_int_equal(vxuBuildBlocks(v.fmt, 13, 9, 6, v.inten, v.index, 4, &orig), VX_NO_ERROR);
        b.actions[5] = VX_SKIP;
        void *skip_data = b.blocks[5];
        size_t raw_total = 0, comp_total = 0;
        for (int k = 0; k < b.count; k++)
            raw_total += (size_t)b.sizes[k];
        assert_int_equal(vxuCompressBlocks(&b), VX_NO_ERROR);
        check_one_allocation(&b);
        for (int k = 0; k < b.count; k++) {
            assert_int_equal(b.actions[k], k == 5 ? VX_SKIP : VX_RENDER_COMPRESSED);
            comp_total += (size_t)b.sizes[k];
        }
        assert_ptr_not_equal(b.blocks[5], skip_data);     /* the set was rebuilt */
        assert_int_equal(b.sizes[5], orig.sizes[5]);       /* skipped: kept as stored */
        assert_memory_equal(b.blocks[5], orig.blocks[5], (size_t)orig.sizes[5]);
        printf("format 0x%x: %zu raw bytes -> %zu compressed (80%% zeros)\n", v.fmt, raw_total, comp_total);
        assert_true(comp_total < raw_total);
        b.actions[5] = VX_RENDER_UNCOMPRESSED;
        check_set(&b, &v);
        b.actions[5] = VX_SKIP;
        /* Compressing again re-codes to the same bytes. */
        VXUblocks again;
        assert_int_equal(vxuBuildBlocks(v.fmt, 13, 9, 6, v.inten, v.index, 4, &again), VX_NO_ERROR);
        again.actions[5] = VX_SKIP;
        assert_int_equal(vxuCompressBlocks(&again), VX_NO_ERROR);
        assert_int_equal(vxuCompressBlocks(&again), VX_NO_ERROR);
        for (int k = 0; k < b.count; k++) {
            assert_int_equal(again.sizes[k], b.sizes[k]);
            assert_memory_equal(again.blocks[k], b.blocks[k], (size_t)b.sizes[k]);
        }
        vxuFreeBlocks(&again);
        assert_int_equal(vxuDecompressBlocks(&b), VX_NO_ERROR);
        for (int k = 0; k < b.count; k++) {
            assert_int_equal(b.actions[k], k == 5 ? VX_SKIP : VX_RENDER_UNCOMPRESSED);
            assert_int_equal(b.sizes[k], orig.sizes[k]);
            assert_memory_equal(b.blocks[k], orig.blocks[k], (size_t)orig.sizes[k]);
        }
        vxuFreeBlocks(&b);
        vxuFreeBlocks(&orig);
        lv_free(&v);
    }
}

static void test_set_errors(void **state)
{
    (void)state;
    uint8_t vol[64] = { 1 };
    VXUblocks b;
    memset(&b, 0x5a, sizeof b);
    assert_int_equal(vxuBuildBlocks(0x1234, 4, 4, 4, vol, NULL, 4, &b), VX_INVALID_ENUM);
    assert_null(b.storage);                     /* zeroed on error: safe to free */
    vxuFreeBlocks(&b);
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 0, 4, 4, vol, NULL, 4, &b), VX_INVALID_VALUE);
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 4, 4, 4, vol, NULL, 0, &b), VX_INVALID_VALUE);
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 4, 4, 4, vol, NULL, 513, &b), VX_INVALID_VALUE);
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 4, 4, 4, NULL, NULL, 4, &b), VX_INVALID_VALUE);
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 4, 4, 4, vol, vol, 4, &b), VX_INVALID_VALUE);
    assert_non_null(strstr(vxuErrorDetail(), "takes no"));
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8_INDEX8, 4, 4, 4, vol, NULL, 4, &b), VX_INVALID_VALUE);
    assert_non_null(strstr(vxuErrorDetail(), "needs"));
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 4, 4, 4, vol, NULL, 4, NULL), VX_INVALID_VALUE);
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY16_INDEX8, INT_MAX, INT_MAX, INT_MAX, vol, vol, 512, &b),
                     VX_INVALID_VALUE);
    printf("overflow: %s\n", vxuErrorDetail());

    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 4, 4, 4, vol, NULL, 2, &b), VX_NO_ERROR);
    VXUblocks c;
    assert_int_equal(vxuConvertBlocks(&b, 0, &c), VX_INVALID_VALUE);
    assert_int_equal(vxuConvertBlocks(NULL, 2, &c), VX_INVALID_VALUE);
    assert_int_equal(vxuConvertBlocks(&b, 2, NULL), VX_INVALID_VALUE);
    assert_int_equal(vxuCompressBlocks(NULL), VX_INVALID_VALUE);
    b.actions[3] = 0x1234;
    assert_int_equal(vxuConvertBlocks(&b, 2, &c), VX_INVALID_ENUM);
    assert_int_equal(vxuCompressBlocks(&b), VX_INVALID_ENUM);
    b.actions[3] = VX_RENDER_UNCOMPRESSED;
    b.sizes[2] = 7;
    assert_int_equal(vxuCompressBlocks(&b), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "block 2"));
    b.sizes[2] = 8;
    b.count = 7;
    assert_int_equal(vxuDecompressBlocks(&b), VX_INVALID_VALUE);
    b.count = 8;
    void *save = b.blocks[1];
    b.blocks[1] = NULL;
    assert_int_equal(vxuCompressBlocks(&b), VX_INVALID_OPERATION);
    b.blocks[1] = save;

    /* A malformed compressed block: named with its offset; the set is left alone. */
    assert_int_equal(vxuCompressBlocks(&b), VX_NO_ERROR);
    void *storage = b.storage;
    b.sizes[6] -= 1;
    assert_int_equal(vxuDecompressBlocks(&b), VX_INVALID_OPERATION);
    printf("malformed: %s\n", vxuErrorDetail());
    assert_non_null(strstr(vxuErrorDetail(), "block 6"));
    assert_non_null(strstr(vxuErrorDetail(), "at byte"));
    assert_ptr_equal(b.storage, storage);
    assert_int_equal(b.actions[6], VX_RENDER_COMPRESSED);
    assert_int_equal(vxuConvertBlocks(&b, 4, &c), VX_INVALID_OPERATION);
    assert_null(c.storage);
    b.sizes[6] += 1;
    vxuFreeBlocks(&b);
    vxuFreeBlocks(NULL);
}

static void test_single_block_codec(void **state)
{
    (void)state;
    uint16_t raw[100], out[100];
    for (int i = 0; i < 100; i++)
        raw[i] = (uint16_t)(i % 7 == 0 ? 0 : i * 601);
    size_t cap = vxuCompressBound(sizeof raw), n = 0;
    uint8_t *c = malloc(cap);
    assert_int_equal(vxuCompressBlock(VX_INTENSITY16, 100, raw, c, cap, &n), VX_NO_ERROR);
    assert_true(n > 0 && n <= cap);
    assert_int_equal(vxuDecompressBlock(VX_INTENSITY16, 100, c, n, out, sizeof out), VX_NO_ERROR);
    assert_memory_equal(out, raw, sizeof raw);
    assert_int_equal(vxuCompressBlock(VX_INTENSITY16, 100, raw, c, 10, &n), VX_INVALID_VALUE);
    assert_non_null(strstr(vxuErrorDetail(), "too small"));
    assert_int_equal(vxuCompressBlock(VX_INTENSITY16, 0, raw, c, cap, &n), VX_INVALID_VALUE);
    assert_int_equal(vxuCompressBlock(0x1234, 100, raw, c, cap, &n), VX_INVALID_ENUM);
    assert_int_equal(vxuCompressBlock(VX_INTENSITY16, 100, NULL, c, cap, &n), VX_INVALID_VALUE);
    assert_int_equal(vxuDecompressBlock(VX_INTENSITY16, 100, c, n, out, sizeof out - 1), VX_INVALID_VALUE);
    assert_int_equal(vxuDecompressBlock(VX_INTENSITY16, -5, c, n, out, sizeof out), VX_INVALID_VALUE);
    assert_int_equal(vxuDecompressBlock(0x1234, 100, c, n, out, sizeof out), VX_INVALID_ENUM);
    assert_int_equal(vxuDecompressBlock(VX_INTENSITY16, 100, NULL, n, out, sizeof out), VX_INVALID_VALUE);
    assert_int_equal(vxuDecompressBlock(VX_INTENSITY16, 100, c, n + 1, out, sizeof out), VX_INVALID_OPERATION);
    printf("trailing: %s\n", vxuErrorDetail());
    assert_non_null(strstr(vxuErrorDetail(), "trailing"));
    assert_int_equal(vxuDecompressBlock(VX_INTENSITY16, 99, c, n, out, sizeof out), VX_INVALID_OPERATION);
    free(c);
}

/* ---- mark empty ---- */

static VXcontext *g_ctx;

/* A 16^3 volume, blocks of 4, zero but one voxel at (4,4,4) (a block corner). */
static void one_voxel_set(VXUblocks *b, VXenum fmt, uint8_t value, uint8_t label)
{
    static uint8_t vol[16 * 16 * 16], idx[16 * 16 * 16];
    memset(vol, 0, sizeof vol);
    memset(idx, 0, sizeof idx);
    vol[(4 * 16 + 4) * 16 + 4] = value;
    idx[(4 * 16 + 4) * 16 + 4] = label;
    assert_int_equal(vxuBuildBlocks(fmt, 16, 16, 16, vol, vx_format_has_index(fmt) ? idx : NULL, 4, b),
                     VX_NO_ERROR);
}

static int block_id(int bx, int by, int bz) { return bx + 4 * (by + 4 * bz); }

static void test_mark_empty(void **state)
{
    (void)state;
    vxMakeCurrent(g_ctx);
    VXUblocks b;
    VXsizei n = -1;
    /* Intensity only (the default classification): only the voxel's block stays. */
    one_voxel_set(&b, VX_INTENSITY8, 200, 0);
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.0, &n), VX_NO_ERROR);
    printf("intensity: %d of 64 blocks marked (expected 63)\n", n);
    assert_int_equal(n, 63);
    assert_int_equal(b.actions[block_id(1, 1, 1)], VX_RENDER_UNCOMPRESSED);
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.0, &n), VX_NO_ERROR);
    assert_int_equal(n, 0);                     /* already skipped blocks do not count */
    vxuFreeBlocks(&b);

    /* Gradient only: the voxel's own central differences are zero, its six
    ** neighbours' are not, and three of those lie in the blocks below it. */
    float *lut = malloc(256 * 4 * sizeof(float));
    for (int i = 0; i < 256; i++) {
        lut[4 * i] = lut[4 * i + 1] = lut[4 * i + 2] = 1.0f;
        lut[4 * i + 3] = (float)(i / 255.0);
    }
    vxLookupTable(256, VX_FLOAT, lut);
    vxClassifyField(VX_INTENSITY, 0, 0);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 8, 0);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    one_voxel_set(&b, VX_INTENSITY8, 200, 0);
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.0, &n), VX_NO_ERROR);
    printf("gradient: %d of 64 blocks marked (expected 60)\n", n);
    assert_int_equal(n, 60);
    const int live[4] = { block_id(1, 1, 1), block_id(0, 1, 1), block_id(1, 0, 1), block_id(1, 1, 0) };
    for (int i = 0; i < 4; i++)
        assert_int_equal(b.actions[live[i]], VX_RENDER_UNCOMPRESSED);
    vxuFreeBlocks(&b);

    /* Opacity correction enters: a = 0.001 stays under 0.002 at d = d0, not at d = 4 d0. */
    float one[4] = { 1, 1, 1, 0.001f };
    for (int i = 0; i < 256; i++)
        memcpy(lut + 4 * i, i == 0 ? (float[4]){ 0, 0, 0, 0 } : one, sizeof one);
    vxLookupTable(256, VX_FLOAT, lut);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 0, 0);
    vxClassifyField(VX_INTENSITY, 8, 0);
    one_voxel_set(&b, VX_INTENSITY8, 200, 0);
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.002, &n), VX_NO_ERROR);
    assert_int_equal(n, 64);
    vxuFreeBlocks(&b);
    vxSampleDistance(4.0);
    one_voxel_set(&b, VX_INTENSITY8, 200, 0);
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.002, &n), VX_NO_ERROR);
    printf("opacity correction d/d0 = 4: %d marked (expected 63)\n", n);
    assert_int_equal(n, 63);
    vxuFreeBlocks(&b);
    vxSampleDistance(1.0);

    /* Index only: label 7 is opaque, every other label transparent. */
    for (int i = 0; i < 256; i++)
        memcpy(lut + 4 * i, i == 7 ? one : (float[4]){ 0, 0, 0, 0 }, sizeof one);
    vxLookupTable(256, VX_FLOAT, lut);
    vxClassifyField(VX_INTENSITY, 0, 0);
    vxClassifyField(VX_INDEX, 8, 0);
    one_voxel_set(&b, VX_INTENSITY8_INDEX8, 200, 7);
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.0, NULL), VX_NO_ERROR);
    assert_int_equal(b.actions[block_id(1, 1, 1)], VX_RENDER_UNCOMPRESSED);
    assert_int_equal(b.actions[0], VX_SKIP);
    vxuFreeBlocks(&b);
    one_voxel_set(&b, VX_INTENSITY8_INDEX8, 200, 6);
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.0, &n), VX_NO_ERROR);
    assert_int_equal(n, 64);
    vxuFreeBlocks(&b);

    /* Errors: an index field on a format without one; no context; bad threshold;
    ** a malformed compressed block leaves every action as it was. */
    one_voxel_set(&b, VX_INTENSITY8, 200, 0);
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.0, &n), VX_INVALID_OPERATION);
    vxClassifyField(VX_INDEX, 0, 0);
    vxClassifyField(VX_INTENSITY, 16, 0);
    assert_int_equal(vxuMarkEmptyBlocks(&b, NAN, &n), VX_INVALID_VALUE);
    assert_int_equal(vxuCompressBlocks(&b), VX_NO_ERROR);
    b.sizes[block_id(2, 2, 2)] += 1;
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.0, &n), VX_INVALID_OPERATION);
    printf("malformed: %s\n", vxuErrorDetail());
    for (int k = 0; k < b.count; k++)
        assert_int_equal(b.actions[k], VX_RENDER_COMPRESSED);
    b.sizes[block_id(2, 2, 2)] -= 1;
    vxMakeCurrent(NULL);
    assert_int_equal(vxuMarkEmptyBlocks(&b, 0.0, &n), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "no current context"));
    vxMakeCurrent(g_ctx);
    assert_int_equal(vxuMarkEmptyBlocks(NULL, 0.0, &n), VX_INVALID_VALUE);
    vxuFreeBlocks(&b);
    free(lut);
    vxLookupTable(0, VX_FLOAT, NULL);
}

/* End to end: raw, compressed, and compressed with empty blocks skipped all draw
** the same image on the reference renderer (the skipped blocks hold zeros). */
static void test_end_to_end_same_image(void **state)
{
    (void)state;
    static const char *const settings[] = { "reference.block=4", NULL };
    VXcontext *ctx = vxCreateContext(NULL, 16, 16, settings);
    assert_non_null(ctx);
    static uint8_t vol[16 * 16 * 16];
    for (int k = 4; k < 12; k++)
        for (int j = 5; j < 10; j++)
            for (int i = 3; i < 8; i++)
                vol[(k * 16 + j) * 16 + i] = (uint8_t)(60 + 10 * i + j);
    VXUblocks sets[3];
    for (int s = 0; s < 3; s++)
        assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 16, 16, 16, vol, NULL, 4, &sets[s]), VX_NO_ERROR);
    assert_int_equal(vxuCompressBlocks(&sets[1]), VX_NO_ERROR);
    assert_int_equal(vxuCompressBlocks(&sets[2]), VX_NO_ERROR);
    VXsizei n = 0;
    assert_int_equal(vxuMarkEmptyBlocks(&sets[2], 0.0, &n), VX_NO_ERROR);
    printf("end to end: %d of 64 blocks skipped\n", n);
    assert_true(n > 0 && n < 64);
    uint8_t img[3][16 * 16 * 4];
    for (int s = 0; s < 3; s++) {
        vxMatrixMode(VX_PROJECTION);
        vxLoadIdentity();
        vxOrtho(0, 15, 0, 15, -40, 40);
        vxMatrixMode(VX_MODELVIEW);
        vxLoadIdentity();
        vxVolumeSize(16, 16, 16);
        vxEnable(VX_BLEND);
        vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        vxDrawVolume(sets[s].count, (const void *const *)sets[s].blocks, sets[s].actions, sets[s].sizes);
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        vxReadPixels(0, 0, 16, 16, VX_RGBA, VX_UNSIGNED_BYTE, img[s]);
    }
    int lit = 0;
    for (int i = 0; i < 16 * 16; i++)
        lit += img[0][4 * i + 3] > 0;
    printf("end to end: %d of 256 pixels covered\n", lit);
    assert_true(lit > 0);
    assert_memory_equal(img[0], img[1], sizeof img[0]);
    assert_memory_equal(img[0], img[2], sizeof img[0]);
    for (int s = 0; s < 3; s++)
        vxuFreeBlocks(&sets[s]);
    vxDestroyContext(ctx);
}

/* What marking changes, exactly (docs/api.md, vxuMarkEmptyBlocks): a 16^3 volume in
** 4^3 blocks, a visible slab in block column x = 1 (voxels x 4..7, value rising with y)
** next to block column x = 2, transparent, whose face layer x = 8 holds `face`.
** Marking skips block column x = 2 (and the empty rest); its voxels then read 0, so
** the gradients of the slab's layer x = 7 change: visible with lighting, in pixel
** column 7 only (rays along z, pixel px at x = px); invisible without lighting and
** gradient field, or when the face layer was 0 anyway. */
static void mark_rule_draw(int face, bool mark, bool light, double lut_low, double thr, uint8_t img[16 * 16 * 4],
                           VXsizei *nmarked)
{
    static const char *const settings[] = { "reference.block=4", NULL };
    VXcontext *ctx = vxCreateContext(NULL, 16, 16, settings);
    assert_non_null(ctx);
    static uint8_t vol[16 * 16 * 16];
    memset(vol, 0, sizeof vol);
    for (int k = 4; k < 12; k++)
        for (int j = 4; j < 12; j++) {
            for (int i = 4; i < 8; i++)
                vol[(k * 16 + j) * 16 + i] = (uint8_t)(150 + 6 * j);
            vol[(k * 16 + j) * 16 + 8] = (uint8_t)face;
        }
    static float lut[256 * 4];
    for (int i = 0; i < 256; i++) {
        lut[4 * i] = 1.0f; lut[4 * i + 1] = 0.8f; lut[4 * i + 2] = 0.6f;
        lut[4 * i + 3] = i >= 100 ? 0.5f : i > 0 ? (float)lut_low : 0.0f;
    }
    vxLookupTable(256, VX_FLOAT, lut);
    vxClassifyField(VX_INTENSITY, 8, 0);
    vxVolumeSize(16, 16, 16);
    if (light) {
        const float pos[4] = { 1, 1, 1, 0 };
        vxEnable(VX_LIGHTING);
        vxEnable(VX_LIGHT0);
        vxLightfv(VX_LIGHT0, VX_POSITION, pos);
    }
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 16, 16, 16, vol, NULL, 4, &b), VX_NO_ERROR);
    *nmarked = 0;
    if (mark)
        assert_int_equal(vxuMarkEmptyBlocks(&b, thr, nmarked), VX_NO_ERROR);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-0.5, 15.5, -0.5, 15.5, -40, 40);
    vxMatrixMode(VX_MODELVIEW);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    vxClear(VX_COLOR_BUFFER_BIT);
    vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxReadPixels(0, 0, 16, 16, VX_RGBA, VX_UNSIGNED_BYTE, img);
    vxuFreeBlocks(&b);
    vxDestroyContext(ctx);
}

/* Pixels that differ, and whether all lie in pixel column `col`. */
static int diff_pixels(const uint8_t *a, const uint8_t *b, int col, bool *only_col)
{
    int n = 0;
    *only_col = true;
    for (int p = 0; p < 16 * 16; p++)
        if (memcmp(a + 4 * p, b + 4 * p, 4) != 0) {
            n++;
            *only_col = *only_col && p % 16 == col;
        }
    return n;
}

static void test_mark_empty_image_rule(void **state)
{
    (void)state;
    static uint8_t a[16 * 16 * 4], b[16 * 16 * 4];
    VXsizei na, nb;
    bool col;
    /* lit, face layer 30 (transparent but not 0): column 7 changes, nothing else */
    mark_rule_draw(30, false, true, 0.0, 0.0, a, &na);
    mark_rule_draw(30, true, true, 0.0, 0.0, b, &nb);
    int d = diff_pixels(a, b, 7, &col);
    printf("lit, face 30: %d of 64 blocks marked, %d pixels differ, all in column 7: %s\n", nb, d, col ? "yes" : "no");
    assert_int_equal(nb, 64 - 4);          /* all but the slab's 1x2x2 blocks */
    assert_true(d >= 8 && col);
    /* unlit, no gradient field: bit-identical */
    mark_rule_draw(30, false, false, 0.0, 0.0, a, &na);
    mark_rule_draw(30, true, false, 0.0, 0.0, b, &nb);
    d = diff_pixels(a, b, 7, &col);
    printf("unlit, face 30: %d pixels differ\n", d);
    assert_int_equal(d, 0);
    /* lit, face layer 0: the skipped voxels read what they hold, bit-identical */
    mark_rule_draw(0, false, true, 0.0, 0.0, a, &na);
    mark_rule_draw(0, true, true, 0.0, 0.0, b, &nb);
    d = diff_pixels(a, b, 7, &col);
    printf("lit, face 0: %d pixels differ\n", d);
    assert_int_equal(d, 0);
    /* threshold > 0: the faint face layer (alpha 0.001) is marked away and vanishes */
    mark_rule_draw(30, false, false, 0.001, 0.002, a, &na);
    mark_rule_draw(30, true, false, 0.001, 0.002, b, &nb);
    d = diff_pixels(a, b, 8, &col);
    printf("unlit, face alpha 0.001, threshold 0.002: %d pixels differ, all in column 8: %s\n", d, col ? "yes" : "no");
    assert_true(d >= 8 && col);
}

/* ---- raw files ---- */

static void test_load_raw(void **state)
{
    (void)state;
    char path[] = "/tmp/vxu_rawXXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    uint8_t data[4 * 3 * 2 * 3];                /* 16-bit + index */
    for (size_t i = 0; i < sizeof data; i++)
        data[i] = (uint8_t)(i * 7);
    assert_int_equal(write(fd, data, sizeof data), (ssize_t)sizeof data);
    close(fd);
    void *buf = NULL;
    size_t bytes = 0;
    assert_int_equal(vxuLoadRawVolume(path, VX_INTENSITY16_INDEX8, 4, 3, 2, &buf, &bytes), VX_NO_ERROR);
    assert_int_equal(bytes, sizeof data);
    assert_memory_equal(buf, data, sizeof data);
    free(buf);
    assert_int_equal(vxuLoadRawVolume(path, VX_INTENSITY16_INDEX8, 4, 3, 2, &buf, NULL), VX_NO_ERROR);
    free(buf);
    buf = (void *)1;
    assert_int_equal(vxuLoadRawVolume(path, VX_INTENSITY16, 4, 3, 2, &buf, &bytes), VX_INVALID_VALUE);
    printf("size mismatch: %s\n", vxuErrorDetail());
    assert_non_null(strstr(vxuErrorDetail(), "72 bytes"));
    assert_non_null(strstr(vxuErrorDetail(), "need 48"));
    assert_null(buf);
    assert_int_equal(bytes, 0);
    assert_int_equal(vxuLoadRawVolume(path, VX_INTENSITY16_INDEX8, 4, 3, 3, &buf, &bytes), VX_INVALID_VALUE);
    assert_int_equal(vxuLoadRawVolume(path, 0x1234, 4, 3, 2, &buf, &bytes), VX_INVALID_ENUM);
    assert_int_equal(vxuLoadRawVolume(path, VX_INTENSITY8, 0, 3, 2, &buf, &bytes), VX_INVALID_VALUE);
    assert_int_equal(vxuLoadRawVolume(path, VX_INTENSITY16_INDEX8, INT_MAX, INT_MAX, INT_MAX, &buf, &bytes),
                     VX_INVALID_VALUE);
    assert_int_equal(vxuLoadRawVolume(NULL, VX_INTENSITY8, 4, 3, 2, &buf, &bytes), VX_INVALID_VALUE);
    assert_int_equal(vxuLoadRawVolume(path, VX_INTENSITY8, 4, 3, 2, NULL, &bytes), VX_INVALID_VALUE);
    unlink(path);
    assert_int_equal(vxuLoadRawVolume(path, VX_INTENSITY16_INDEX8, 4, 3, 2, &buf, &bytes), VX_INVALID_OPERATION);
    printf("missing: %s\n", vxuErrorDetail());
    assert_non_null(strstr(vxuErrorDetail(), "cannot open"));
    assert_non_null(strstr(vxuErrorDetail(), path));
    assert_int_equal(vxuLoadRawVolume("/tmp", VX_INTENSITY8, 4, 3, 2, &buf, &bytes), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "not a regular file"));
}

static int group_setup(void **state)
{
    (void)state;
    g_ctx = vxCreateContext(NULL, 8, 8, NULL);
    return g_ctx ? 0 : -1;
}

static int group_teardown(void **state)
{
    (void)state;
    vxDestroyContext(g_ctx);
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sizes),
        cmocka_unit_test(test_geometry_overflow),
        cmocka_unit_test(test_build_and_convert),
        cmocka_unit_test(test_convert_skipped),
        cmocka_unit_test(test_compress_decompress),
        cmocka_unit_test(test_set_errors),
        cmocka_unit_test(test_single_block_codec),
        cmocka_unit_test(test_mark_empty),
        cmocka_unit_test(test_mark_empty_image_rule),
        cmocka_unit_test(test_end_to_end_same_image),
        cmocka_unit_test(test_load_raw),
    };
    return cmocka_run_group_tests_name("utilities", tests, group_setup, group_teardown);
}
