/*
** tests/test_empty_blocks.c -- driver/vis48xp/empty_blocks.c: which blocks are empty
** under a classification (intensity, index and gradient fields, 8/12/16-bit,
** skipped and compressed blocks), the conservative gradient rule, the cache
** keyed by classification and block list, and the error paths.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/voxelator.h"
#include "api/vx_blocks.h"
#include "api/vx_state.h"
#include "driver/vis48xp/empty_blocks.h"

#define LUTN 65536
static float lut[LUTN * 4];

/* A 64^3 volume in 32^3 blocks (8 blocks); block b holds value val[b] everywhere
** except voxel 0 of block 5, which holds `spot`. */
typedef struct vol {
    vx_state      s;
    uint8_t      *blk[8];
    const void   *ptr[8];
    VXenum        act[8];
    VXsizei       size[8];
    vx_block_list bl;
} vol;

static void vol_init(vol *v, VXenum format, const uint16_t val[8], uint16_t spot, uint8_t index)
{
    memset(v, 0, sizeof *v);
    vx_state *s = &v->s;
    s->nx = s->ny = s->nz = 64;
    s->block = 32;
    s->format = format;
    s->bits = vx_format_bits(format);
    s->has_index = vx_format_has_index(format);
    s->field[VX_FIELD_INTENSITY].width = 16;
    s->lut_size = LUTN;
    s->lut = lut;
    int vb = vx_format_voxel_bytes(format);
    size_t n = 32 * 32 * 32;
    for (int b = 0; b < 8; b++) {
        size_t bytes = vx_format_raw_bytes(format, n);
        v->blk[b] = calloc(bytes, 1);
        assert_non_null(v->blk[b]);
        for (size_t i = 0; i < n; i++) {
            uint16_t x = (b == 5 && i == 0) ? spot : val[b];
            if (vb == 1)
                v->blk[b][i] = (uint8_t)x;
            else
                memcpy(v->blk[b] + 2 * i, &x, 2);
        }
        if (s->has_index)
            memset(v->blk[b] + n * (size_t)vb, index, n);
        v->ptr[b] = v->blk[b];
        v->act[b] = VX_RENDER_UNCOMPRESSED;
        v->size[b] = (VXsizei)bytes;
    }
    v->bl.count = 8;
    v->bl.ptr = v->ptr;
    v->bl.action = v->act;
    v->bl.size = v->size;
}

static void vol_free(vol *v)
{
    for (int b = 0; b < 8; b++)
        free(v->blk[b]);
}

/* LUT: alpha 0 for every entry except those listed. */
static void lut_only(const int *visible, int n)
{
    memset(lut, 0, sizeof lut);
    for (int i = 0; i < LUTN; i++)
        lut[4 * i] = 0.5f;      /* colour never matters */
    for (int i = 0; i < n; i++)
        lut[4 * visible[i] + 3] = 0.25f;
}

static const drv_empty_list *get(drv_empty_cache *c, vol *v, bool *computed)
{
    char err[256] = "";
    const drv_empty_list *l = drv_empty_get(c, &v->s, &v->bl, computed, err, sizeof err);
    if (!l)
        printf("  drv_empty_get: %s\n", err);
    assert_non_null(l);
    return l;
}

static void test_intensity8(void **st)
{
    (void)st;
    /* 8-bit raw r -> LUT index r << 8 (left-aligned to 16 bits). */
    static const uint16_t val[8] = { 0, 1, 0, 2, 0, 0, 3, 0 };
    vol v;
    vol_init(&v, VX_INTENSITY8, val, 9, 0);
    int vis[3] = { 1 << 8, 3 << 8, 9 << 8 };
    lut_only(vis, 3);
    drv_empty_cache *c = drv_empty_create(4);
    bool computed = false;
    const drv_empty_list *l = get(c, &v, &computed);
    assert_true(computed);
    /* Visible: block 1 (raw 1), 6 (raw 3), 5 (one voxel of raw 9). Block 3 (raw 2) is not. */
    static const uint8_t want[8] = { 1, 0, 1, 1, 1, 0, 0, 1 };
    for (int b = 0; b < 8; b++)
        assert_int_equal(l->empty[b], want[b]);
    assert_int_equal(l->nempty, 5);
    printf("  empty %d of 8, voxels scanned %llu (non-empty blocks stop at the first visible voxel)\n",
           l->nempty, (unsigned long long)l->scanned_voxels);
    assert_int_equal(l->scanned_voxels, 5 * 32768 + 1 + 1 + 1);
    /* Colour changes keep the list; an alpha change recomputes it. */
    lut[4 * 77 + 0] = 0.9f;
    get(c, &v, &computed);
    assert_false(computed);
    lut[4 * (2 << 8) + 3] = 0.01f;
    l = get(c, &v, &computed);
    assert_true(computed);
    assert_int_equal(l->empty[3], 0);
    assert_int_equal(drv_empty_hits(c), 1);
    assert_int_equal(drv_empty_misses(c), 2);
    drv_empty_destroy(c);
    vol_free(&v);
}

static void test_skip_and_identity(void **st)
{
    (void)st;
    static const uint16_t val[8] = { 1, 1, 1, 1, 1, 1, 1, 1 };
    vol v;
    vol_init(&v, VX_INTENSITY8, val, 1, 0);
    int vis[1] = { 1 << 8 };
    lut_only(vis, 1);
    v.act[2] = VX_SKIP;
    drv_empty_cache *c = drv_empty_create(1);
    bool computed;
    const drv_empty_list *l = get(c, &v, &computed);
    assert_int_equal(l->nempty, 0);
    assert_int_equal(l->empty[2], 0);            /* skipped by action, not "empty" */
    /* Another block pointer: a new list (the cache holds one, the old one goes). */
    const void *keep = v.ptr[4];
    v.ptr[4] = v.blk[3];
    get(c, &v, &computed);
    assert_true(computed);
    v.ptr[4] = keep;
    get(c, &v, &computed);
    assert_true(computed);                        /* evicted by the previous one */
    get(c, &v, &computed);
    assert_false(computed);
    /* Different classification layout: different hash. */
    uint64_t h1 = drv_empty_class_hash(&v.s);
    v.s.field[VX_FIELD_INTENSITY].shift = 1;
    v.s.field[VX_FIELD_INTENSITY].width = 8;
    assert_true(drv_empty_class_hash(&v.s) != h1);
    drv_empty_destroy(c);
    vol_free(&v);
}

static void test_gradient_conservative(void **st)
{
    (void)st;
    /* Intensity in the low 8 bits, gradient 4 bits at shift 8. Raw 5 is visible
    ** only with gradient 15: the scan cannot know gradients, so block 0 (raw 5)
    ** must count as visible; raw 6 is transparent at every gradient. */
    static const uint16_t val[8] = { 5, 6, 6, 6, 6, 6, 6, 6 };
    vol v;
    vol_init(&v, VX_INTENSITY8, val, 6, 0);
    v.s.field[VX_FIELD_INTENSITY].width = 8;
    v.s.field[VX_FIELD_GRADIENT].width = 4;
    v.s.field[VX_FIELD_GRADIENT].shift = 8;
    int vis[1] = { 5 | (15 << 8) };
    lut_only(vis, 1);
    drv_empty_cache *c = drv_empty_create(2);
    bool computed;
    const drv_empty_list *l = get(c, &v, &computed);
    assert_int_equal(l->empty[0], 0);
    for (int b = 1; b < 8; b++)
        assert_int_equal(l->empty[b], 1);
    drv_empty_destroy(c);
    vol_free(&v);
}

static void test_index_and_wide(void **st)
{
    (void)st;
    /* 12-bit intensity with garbage in the high nibble, plus an index plane. */
    static const uint16_t val[8] = { 0xf001, 0x0002, 0, 0, 0, 0, 0, 0 };
    vol v;
    vol_init(&v, VX_INTENSITY12_INDEX8, val, 0, 3);
    v.s.field[VX_FIELD_INTENSITY].width = 12;
    v.s.field[VX_FIELD_INDEX].width = 4;
    v.s.field[VX_FIELD_INDEX].shift = 12;
    /* Visible: raw 1 with label 3 (8-bit label 3 -> 4-bit field 0). */
    int vis[1] = { 1 | (0 << 12) };
    lut_only(vis, 1);
    drv_empty_cache *c = drv_empty_create(2);
    bool computed;
    const drv_empty_list *l = get(c, &v, &computed);
    assert_int_equal(l->empty[0], 0);            /* 0xf001 masks to 1 */
    assert_int_equal(l->empty[1], 1);
    assert_int_equal(l->nempty, 7);
    /* Labels 0x30: field 3 -> entry 1 | 3 << 12 transparent: everything empty.
    ** (A fresh cache: new blocks may reuse the old addresses, and lists are keyed
    ** by address, not content.) */
    drv_empty_destroy(c);
    c = drv_empty_create(2);
    vol_free(&v);
    vol_init(&v, VX_INTENSITY12_INDEX8, val, 0, 0x30);
    v.s.field[VX_FIELD_INTENSITY].width = 12;
    v.s.field[VX_FIELD_INDEX].width = 4;
    v.s.field[VX_FIELD_INDEX].shift = 12;
    l = get(c, &v, &computed);
    assert_true(computed);
    assert_int_equal(l->nempty, 8);
    drv_empty_destroy(c);
    vol_free(&v);
    /* 16-bit intensity, width 16: raw used as is. */
    static const uint16_t v16[8] = { 40000, 0, 0, 0, 0, 0, 0, 1 };
    vol_init(&v, VX_INTENSITY16, v16, 0, 0);
    int vis16[1] = { 40000 };
    lut_only(vis16, 1);
    c = drv_empty_create(2);
    l = get(c, &v, &computed);
    assert_int_equal(l->empty[0], 0);
    assert_int_equal(l->empty[7], 1);
    drv_empty_destroy(c);
    vol_free(&v);
}

static void test_compressed(void **st)
{
    (void)st;
    static const uint16_t val[8] = { 0, 0, 0, 0, 0, 0, 0, 0 };
    vol v;
    vol_init(&v, VX_INTENSITY8, val, 200, 0);
    int vis[1] = { 200 << 8 };
    lut_only(vis, 1);
    /* Compress block 5 (its one visible voxel must be found after decoding). */
    size_t cap = vx_codec_bound(32768), out = 0;
    uint8_t *z = malloc(cap);
    assert_true(vx_codec_compress(VX_INTENSITY8, 32768, v.blk[5], z, cap, &out));
    v.ptr[5] = z;
    v.act[5] = VX_RENDER_COMPRESSED;
    v.size[5] = (VXsizei)out;
    drv_empty_cache *c = drv_empty_create(2);
    bool computed;
    const drv_empty_list *l = get(c, &v, &computed);
    assert_int_equal(l->empty[5], 0);
    assert_int_equal(l->nempty, 7);
    /* A corrupt stream is an error naming the block. */
    v.size[5] = 1;
    char err[256] = "";
    assert_null(drv_empty_get(c, &v.s, &v.bl, &computed, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "block 5"));
    /* A block list that does not match the volume. */
    v.size[5] = (VXsizei)out;
    v.bl.count = 7;
    assert_null(drv_empty_get(c, &v.s, &v.bl, &computed, err, sizeof err));
    printf("  %s\n", err);
    drv_empty_destroy(c);
    free(z);
    vol_free(&v);
    drv_empty_destroy(NULL);
    /* max_entries < 1 is taken as 1. */
    c = drv_empty_create(0);
    assert_non_null(c);
    drv_empty_destroy(c);
}

static uint32_t rnd32(uint32_t *x)
{
    *x ^= *x << 13;
    *x ^= *x >> 17;
    *x ^= *x << 5;
    return *x;
}

/* The 8-bit scan (64 voxels a step by their value range) against a plain
** voxel-by-voxel reference: which blocks are empty and how many voxels the host
** examined (a block stops at its first visible voxel; that count is host time).
** Odd volume sizes give edge blocks whose voxel count is no multiple of 64, and
** the visible voxels sit anywhere, chunk edges included. */
static void test_scan_exact(void **st)
{
    (void)st;
    static const int dims[][3] = { { 64, 64, 64 }, { 70, 45, 33 }, { 31, 97, 40 }, { 5, 3, 7 } };
    uint32_t x = 2463534242u;
    int cases = 0;
    for (size_t di = 0; di < sizeof dims / sizeof dims[0]; di++)
        for (int kind = 0; kind < 6; kind++) {
            int nx = dims[di][0], ny = dims[di][1], nz = dims[di][2];
            /* Transfer functions: threshold, band, two bands, sparse set, none, all. */
            bool visr[256];
            int lo = 1 + (int)(rnd32(&x) % 200), hi = lo + (int)(rnd32(&x) % 40);
            for (int r = 0; r < 256; r++)
                visr[r] = kind == 0 ? r >= lo : kind == 1 ? (r >= lo && r <= hi)
                        : kind == 2 ? ((r >= 45 && r < 135) || r >= 170)
                        : kind == 3 ? rnd32(&x) % 17 == 0 : kind == 5;
            memset(lut, 0, sizeof lut);
            for (int r = 0; r < 256; r++)
                if (visr[r])
                    lut[4 * (r << 8) + 3] = 0.5f;
            vx_state s;
            memset(&s, 0, sizeof s);
            s.nx = nx; s.ny = ny; s.nz = nz;
            s.block = 32;
            s.format = VX_INTENSITY8;
            s.bits = 8;
            s.field[VX_FIELD_INTENSITY].width = 16;
            s.lut_size = LUTN;
            s.lut = lut;
            vx_block_geom g;
            assert_true(vx_block_geom_init(&g, nx, ny, nz, 32));
            const void **ptr = calloc((size_t)g.count, sizeof *ptr);
            VXenum *act = calloc((size_t)g.count, sizeof *act);
            uint8_t **blk = calloc((size_t)g.count, sizeof *blk);
            uint64_t want_scanned = 0;
            int want_empty = 0;
            uint8_t *want = calloc((size_t)g.count, 1);
            assert_non_null(ptr); assert_non_null(act); assert_non_null(blk); assert_non_null(want);
            for (int b = 0; b < g.count; b++) {
                int l0[3], dim[3];
                vx_block_extent(&g, b, l0, dim);
                size_t n = (size_t)dim[0] * dim[1] * dim[2];
                blk[b] = malloc(n);
                assert_non_null(blk[b]);
                /* Mostly invisible values (some in the range's gaps), then 0..3 visible
                ** voxels at random places, or none. */
                for (size_t i = 0; i < n; i++) {
                    uint8_t v = (uint8_t)(rnd32(&x) % 4 ? 0 : rnd32(&x) % 256);
                    blk[b][i] = visr[v] ? 0 : v;
                }
                if (!visr[0] && kind != 4) {
                    int spots = (int)(rnd32(&x) % 4);
                    for (int k = 0; k < spots; k++) {
                        int r;
                        do r = (int)(rnd32(&x) % 256); while (!visr[r]);
                        size_t at = rnd32(&x) % 3 ? rnd32(&x) % n : (n - 1 - (rnd32(&x) % 2) * 63) % n;
                        blk[b][at] = (uint8_t)r;
                    }
                }
                size_t v = 0;
                while (v < n && !visr[blk[b][v]])
                    v++;
                want[b] = v == n;
                want_empty += v == n;
                want_scanned += v < n ? v + 1 : n;
                ptr[b] = blk[b];
                act[b] = rnd32(&x) % 10 ? VX_RENDER_UNCOMPRESSED : VX_SKIP;
                if (act[b] == VX_SKIP) {
                    want_scanned -= v < n ? v + 1 : n;
                    want_empty -= v == n;
                    want[b] = 0;
                }
            }
            vx_block_list bl = { g.count, (const void *const *)ptr, act, NULL };
            drv_empty_cache *c = drv_empty_create(1);
            char err[256] = "";
            bool computed = false;
            const drv_empty_list *l = drv_empty_get(c, &s, &bl, &computed, err, sizeof err);
            if (!l)
                printf("  drv_empty_get: %s\n", err);
            assert_non_null(l);
            assert_true(computed);
            for (int b = 0; b < g.count; b++)
                assert_int_equal(l->empty[b], want[b]);
            assert_int_equal(l->nempty, want_empty);
            assert_int_equal(l->scanned_voxels, want_scanned);
            cases++;
            drv_empty_destroy(c);
            for (int b = 0; b < g.count; b++)
                free(blk[b]);
            free(blk); free(ptr); free(act); free(want);
        }
    printf("  8-bit scan equals the voxel-by-voxel reference in %d volumes x transfer functions"
           " (expected 24)\n", cases);
    assert_int_equal(cases, 24);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_intensity8),
        cmocka_unit_test(test_skip_and_identity),
        cmocka_unit_test(test_gradient_conservative),
        cmocka_unit_test(test_index_and_wide),
        cmocka_unit_test(test_compressed),
        cmocka_unit_test(test_scan_exact),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
