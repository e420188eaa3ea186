/*
** api/utilities.c -- the vxu utilities (as glu): cutting a linear volume into
** blocks, re-blocking, compressing, marking empty blocks, loading raw files.
** They return an error code (not sticky) and leave the reason in vxuErrorDetail().
** Every size is computed with overflow checks before anything is allocated, and
** a set of blocks is one allocation with its arrays and data inside.
*/
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include "api/vx_backend.h"
#include "api/vx_blocks.h"
#include "api/vx_capture_hooks.h"

enum { VXU_MAX_BLOCK = 512 };       /* a block's bytes must fit VXsizei */

static _Thread_local char vxu_detail[512];

void vx_set_detail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(vxu_detail, sizeof vxu_detail, fmt, ap);
    va_end(ap);
}

const char *vxuErrorDetail(void)
{
    return vxu_detail;
}

static VXenum vxu_fail(VXenum e, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

static VXenum vxu_fail(VXenum e, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(vxu_detail, sizeof vxu_detail, fmt, ap);
    va_end(ap);
    return e;
}

VXint vxuVoxelBytes(VXenum format)
{
    return vx_format_voxel_bytes(format);
}

static size_t block_raw(const vx_block_geom *g, VXenum format, int b, int lo[3], int dim[3])
{
    vx_block_extent(g, b, lo, dim);
    return vx_format_raw_bytes(format, (size_t)dim[0] * (size_t)dim[1] * (size_t)dim[2]);
}

size_t vxuBlockBytes(VXenum format, VXint nx, VXint ny, VXint nz, VXint block, VXsizei b)
{
    vx_block_geom g;
    if (vx_format_bits(format) == 0 || block > VXU_MAX_BLOCK ||
        !vx_block_geom_init(&g, nx, ny, nz, block) || b < 0 || b >= g.count)
        return 0;
    int lo[3], dim[3];
    return block_raw(&g, format, b, lo, dim);
}

/* ---- one allocation per set ---- */

static size_t align16(size_t v)
{
    return (v + 15) & ~(size_t)15;
}

/* Lays out out->storage: pointer array, sizes, actions, then each block's
** bytes[b] at 16-byte alignment (bytes[b] == 0: pointer NULL). Actions start as
** VX_RENDER_UNCOMPRESSED. */
static VXenum blocks_alloc(VXUblocks *out, const vx_block_geom *g, VXenum format,
                           const size_t *bytes)
{
    size_t n = (size_t)g->count;
    size_t head = align16(n * sizeof(void *)) + align16(n * sizeof(VXsizei)) +
                  align16(n * sizeof(VXenum));
    size_t total = head;
    for (size_t b = 0; b < n; b++) {
        if (bytes[b] > (size_t)INT_MAX)
            return vxu_fail(VX_INVALID_VALUE, "block %zu: %zu bytes exceed VXsizei", b, bytes[b]);
        size_t a = align16(bytes[b]);
        if (total > SIZE_MAX - a)
            return vxu_fail(VX_INVALID_VALUE, "block set size overflows");
        total += a;
    }
    uint8_t *st = malloc(total ? total : 1);
    if (!st)
        return vxu_fail(VX_OUT_OF_MEMORY, "block set of %zu bytes", total);
    memset(out, 0, sizeof *out);
    out->storage = st;
    out->blocks = (void **)st;
    out->sizes = (VXsizei *)(st + align16(n * sizeof(void *)));
    out->actions = (VXenum *)(st + align16(n * sizeof(void *)) + align16(n * sizeof(VXsizei)));
    size_t o = head;
    for (size_t b = 0; b < n; b++) {
        out->blocks[b] = bytes[b] ? st + o : NULL;
        out->sizes[b] = (VXsizei)bytes[b];
        out->actions[b] = VX_RENDER_UNCOMPRESSED;
        o += align16(bytes[b]);
    }
    out->nx = g->nx; out->ny = g->ny; out->nz = g->nz;
    out->block = g->B;
    out->format = format;
    out->count = g->count;
    out->nbx = g->nbx; out->nby = g->nby; out->nbz = g->nbz;
    return VX_NO_ERROR;
}

/* The checks vxDrawVolume makes, with the same codes. */
static VXenum check_set(const VXUblocks *b, vx_block_geom *g)
{
    if (!b)
        return vxu_fail(VX_INVALID_VALUE, "NULL block set");
    if (vx_format_bits(b->format) == 0)
        return vxu_fail(VX_INVALID_ENUM, "format 0x%x", b->format);
    if (b->block < 1 || b->block > VXU_MAX_BLOCK || !vx_block_geom_init(g, b->nx, b->ny, b->nz, b->block))
        return vxu_fail(VX_INVALID_VALUE, "volume %dx%dx%d with block %d", b->nx, b->ny, b->nz, b->block);
    if (b->count != g->count)
        return vxu_fail(VX_INVALID_VALUE, "count %d, the volume has %d blocks", b->count, g->count);
    if (!b->blocks || !b->actions)
        return vxu_fail(VX_INVALID_VALUE, "NULL blocks or actions array");
    for (int k = 0; k < b->count; k++) {
        VXenum a = b->actions[k];
        if (a != VX_RENDER_UNCOMPRESSED && a != VX_RENDER_COMPRESSED && a != VX_SKIP)
            return vxu_fail(VX_INVALID_ENUM, "block %d: action 0x%x", k, a);
        if (b->sizes && b->sizes[k] < 0)
            return vxu_fail(VX_INVALID_VALUE, "block %d: size %d < 0", k, b->sizes[k]);
        if (a == VX_SKIP)
            continue;
        if (!b->blocks[k])
            return vxu_fail(VX_INVALID_OPERATION, "block %d: NULL pointer", k);
        int lo[3], dim[3];
        size_t raw = block_raw(g, b->format, k, lo, dim);
        if (a == VX_RENDER_COMPRESSED && !b->sizes)
            return vxu_fail(VX_INVALID_OPERATION, "block %d: compressed but sizes is NULL", k);
        if (a == VX_RENDER_UNCOMPRESSED && b->sizes && (size_t)b->sizes[k] < raw)
            return vxu_fail(VX_INVALID_OPERATION, "block %d: size %d smaller than its %zu raw bytes",
                            k, b->sizes[k], raw);
    }
    return VX_NO_ERROR;
}

/* A skipped block's data counts as raw when it has at least the raw bytes;
** otherwise (NULL, or shorter) it reads as zeros. */
static bool skip_has_raw(const VXUblocks *b, int k, size_t raw)
{
    return b->blocks[k] && (!b->sizes || (size_t)b->sizes[k] >= raw);
}

/* Block k's raw bytes: in place, or decoded into scratch; NULL = all zeros. */
static VXenum raw_of(const VXUblocks *b, const vx_block_geom *g, int k, uint8_t *scratch,
                     const uint8_t **out)
{
    int lo[3], dim[3];
    size_t raw = block_raw(g, b->format, k, lo, dim);
    VXenum a = b->actions[k];
    *out = NULL;
    if (a == VX_RENDER_UNCOMPRESSED || (a == VX_SKIP && skip_has_raw(b, k, raw))) {
        *out = b->blocks[k];
        return VX_NO_ERROR;
    }
    if (a == VX_SKIP)
        return VX_NO_ERROR;
    const char *why = NULL;
    size_t where = 0;
    if (!vx_codec_decompress(b->format, (size_t)dim[0] * dim[1] * dim[2], b->blocks[k],
                             (size_t)b->sizes[k], scratch, &why, &where))
        return vxu_fail(VX_INVALID_OPERATION, "block %d: compressed stream: %s at byte %zu",
                        k, why, where);
    *out = scratch;
    return VX_NO_ERROR;
}

static size_t max_block_raw(const vx_block_geom *g, VXenum format)
{
    int lo[3], dim[3];
    return block_raw(g, format, 0, lo, dim);     /* block 0 is never clipped more than others */
}

/* ---- build ---- */

VXenum vxuBuildBlocks(VXenum format, VXint nx, VXint ny, VXint nz, const void *intensity,
                      const VXubyte *index, VXint block, VXUblocks *out)
{
    if (!out)
        return vxu_fail(VX_INVALID_VALUE, "vxuBuildBlocks: NULL output");
    memset(out, 0, sizeof *out);
    int vb = vx_format_voxel_bytes(format);
    if (vb == 0)
        return vxu_fail(VX_INVALID_ENUM, "vxuBuildBlocks: format 0x%x", format);
    if (nx <= 0 || ny <= 0 || nz <= 0)
        return vxu_fail(VX_INVALID_VALUE, "vxuBuildBlocks: volume %dx%dx%d", nx, ny, nz);
    if (block < 1 || block > VXU_MAX_BLOCK)
        return vxu_fail(VX_INVALID_VALUE, "vxuBuildBlocks: block edge %d outside 1..%d", block,
                        VXU_MAX_BLOCK);
    bool idx = vx_format_has_index(format);
    if (!intensity)
        return vxu_fail(VX_INVALID_VALUE, "vxuBuildBlocks: NULL intensity array");
    if (idx != (index != NULL))
        return vxu_fail(VX_INVALID_VALUE, "vxuBuildBlocks: format 0x%x %s an index array", format,
                        idx ? "needs" : "takes no");
    size_t nxy = (size_t)nx * (size_t)ny;
    if (nxy > SIZE_MAX / (size_t)nz || vx_format_raw_bytes(format, nxy * (size_t)nz) == 0)
        return vxu_fail(VX_INVALID_VALUE, "vxuBuildBlocks: volume size overflows");
    vx_block_geom g;
    if (!vx_block_geom_init(&g, nx, ny, nz, block))
        return vxu_fail(VX_INVALID_VALUE, "vxuBuildBlocks: block count overflows");
    size_t *bytes = malloc((size_t)g.count * sizeof *bytes);
    if (!bytes)
        return vxu_fail(VX_OUT_OF_MEMORY, "vxuBuildBlocks: %d block sizes", g.count);
    for (int b = 0; b < g.count; b++) {
        int lo[3], dim[3];
        bytes[b] = block_raw(&g, format, b, lo, dim);
    }
    VXenum e = blocks_alloc(out, &g, format, bytes);
    free(bytes);
    if (e != VX_NO_ERROR)
        return e;
    const uint8_t *src = intensity;
    for (int b = 0; b < g.count; b++) {
        int lo[3], dim[3];
        block_raw(&g, format, b, lo, dim);
        uint8_t *dst = out->blocks[b];
        size_t nvox = (size_t)dim[0] * dim[1] * dim[2];
        for (int z = 0; z < dim[2]; z++)
            for (int y = 0; y < dim[1]; y++) {
                size_t s = ((size_t)(lo[2] + z) * ny + (size_t)(lo[1] + y)) * nx + (size_t)lo[0];
                size_t d = ((size_t)z * dim[1] + (size_t)y) * dim[0];
                memcpy(dst + d * vb, src + s * vb, (size_t)dim[0] * vb);
                if (idx)
                    memcpy(dst + nvox * vb + d, index + s, (size_t)dim[0]);
            }
    }
    return VX_NO_ERROR;
}

/* ---- convert ---- */

VXenum vxuConvertBlocks(const VXUblocks *in, VXint block, VXUblocks *out)
{
    if (!out)
        return vxu_fail(VX_INVALID_VALUE, "vxuConvertBlocks: NULL output");
    memset(out, 0, sizeof *out);
    vx_block_geom gi, go;
    VXenum e = check_set(in, &gi);
    if (e != VX_NO_ERROR)
        return e;
    if (block < 1 || block > VXU_MAX_BLOCK || !vx_block_geom_init(&go, in->nx, in->ny, in->nz, block))
        return vxu_fail(VX_INVALID_VALUE, "vxuConvertBlocks: block edge %d outside 1..%d", block,
                        VXU_MAX_BLOCK);
    VXenum fmt = in->format;
    int vb = vx_format_voxel_bytes(fmt);
    bool idx = vx_format_has_index(fmt);
    size_t *bytes = malloc((size_t)go.count * sizeof *bytes);
    uint8_t *scratch = malloc(max_block_raw(&gi, fmt));
    if (!bytes || !scratch) {
        free(bytes);
        free(scratch);
        return vxu_fail(VX_OUT_OF_MEMORY, "vxuConvertBlocks: work buffers");
    }
    for (int b = 0; b < go.count; b++) {
        int lo[3], dim[3];
        bytes[b] = block_raw(&go, fmt, b, lo, dim);
    }
    e = blocks_alloc(out, &go, fmt, bytes);
    free(bytes);
    if (e != VX_NO_ERROR) {
        free(scratch);
        return e;
    }
    for (int b = 0; b < go.count; b++)
        out->actions[b] = VX_SKIP;      /* until a non-skipped input block lands in it */
    int B = go.B;
    for (int k = 0; k < gi.count; k++) {
        const uint8_t *src;
        e = raw_of(in, &gi, k, scratch, &src);
        if (e != VX_NO_ERROR) {
            vxuFreeBlocks(out);
            free(scratch);
            return e;
        }
        int lo[3], dim[3];
        block_raw(&gi, fmt, k, lo, dim);
        size_t nvi = (size_t)dim[0] * dim[1] * dim[2];
        bool live = in->actions[k] != VX_SKIP;
        for (int z = 0; z < dim[2]; z++)
            for (int y = 0; y < dim[1]; y++) {
                int gz = lo[2] + z, gy = lo[1] + y;
                size_t srow = ((size_t)z * dim[1] + (size_t)y) * dim[0];
                int gx = lo[0], gend = lo[0] + dim[0];
                while (gx < gend) {
                    int obx = gx / B, seg_end = (obx + 1) * B;
                    if (seg_end > gend)
                        seg_end = gend;
                    int ob = obx + go.nbx * (gy / B + go.nby * (gz / B));
                    int olo[3], odim[3];
                    block_raw(&go, fmt, ob, olo, odim);
                    size_t nvo = (size_t)odim[0] * odim[1] * odim[2];
                    size_t d = ((size_t)(gz - olo[2]) * odim[1] + (size_t)(gy - olo[1])) * odim[0] +
                               (size_t)(gx - olo[0]);
                    size_t s = srow + (size_t)(gx - lo[0]);
                    size_t len = (size_t)(seg_end - gx);
                    uint8_t *dst = out->blocks[ob];
                    if (src)
                        memcpy(dst + d * vb, src + s * vb, len * vb);
                    else
                        memset(dst + d * vb, 0, len * vb);
                    if (idx) {
                        if (src)
                            memcpy(dst + nvo * vb + d, src + nvi * vb + s, len);
                        else
                            memset(dst + nvo * vb + d, 0, len);
                    }
                    if (live)
                        out->actions[ob] = VX_RENDER_UNCOMPRESSED;
                    gx = seg_end;
                }
            }
    }
    free(scratch);
    return VX_NO_ERROR;
}

/* ---- compress / decompress a whole set ---- */

/* Rebuilds b with every non-skipped block compressed (to_comp) or raw; skipped
** blocks keep their stored bytes. Two passes (measure, then fill) so the result
** is again one allocation of exactly the needed size. */
static VXenum recode_set(VXUblocks *b, bool to_comp, const char *fn)
{
    vx_block_geom g;
    VXenum e = check_set(b, &g);
    if (e != VX_NO_ERROR)
        return e;
    size_t maxraw = max_block_raw(&g, b->format);
    size_t bound = vx_codec_bound(maxraw);
    size_t *bytes = malloc((size_t)g.count * sizeof *bytes);
    uint8_t *scratch = malloc(maxraw);
    uint8_t *cbuf = malloc(bound);
    if (!bytes || !scratch || !cbuf) {
        free(bytes); free(scratch); free(cbuf);
        return vxu_fail(VX_OUT_OF_MEMORY, "%s: work buffers", fn);
    }
    for (int pass = 0; pass < 2; pass++) {
        VXUblocks nb;
        if (pass == 1) {
            e = blocks_alloc(&nb, &g, b->format, bytes);
            if (e != VX_NO_ERROR)
                break;
        }
        for (int k = 0; k < g.count && e == VX_NO_ERROR; k++) {
            int lo[3], dim[3];
            size_t raw = block_raw(&g, b->format, k, lo, dim);
            VXenum a = b->actions[k];
            const uint8_t *data = NULL;
            size_t n = 0;
            VXenum na = a;
            if (a == VX_SKIP) {
                data = b->blocks[k];
                n = data ? (b->sizes ? (size_t)b->sizes[k] : raw) : 0;
            } else if (to_comp) {
                const uint8_t *r;
                e = raw_of(b, &g, k, scratch, &r);
                if (e != VX_NO_ERROR)
                    break;
                if (!vx_codec_compress(b->format, (size_t)dim[0] * dim[1] * dim[2], r, cbuf, bound, &n)) {
                    e = vxu_fail(VX_INVALID_OPERATION, "%s: block %d does not compress", fn, k);
                    break;
                }
                data = cbuf;
                na = VX_RENDER_COMPRESSED;
            } else {
                e = raw_of(b, &g, k, scratch, &data);
                if (e != VX_NO_ERROR)
                    break;
                n = raw;
                na = VX_RENDER_UNCOMPRESSED;
            }
            if (pass == 0)
                bytes[k] = n;
            else {
                if (n)
                    memcpy(nb.blocks[k], data, n);
                nb.actions[k] = na;
            }
        }
        if (pass == 1) {
            if (e != VX_NO_ERROR) {
                vxuFreeBlocks(&nb);
                break;
            }
            free(b->storage);
            *b = nb;
        }
        if (e != VX_NO_ERROR)
            break;
    }
    free(bytes); free(scratch); free(cbuf);
    return e;
}

VXenum vxuCompressBlocks(VXUblocks *b)
{
    return recode_set(b, true, "vxuCompressBlocks");
}

VXenum vxuDecompressBlocks(VXUblocks *b)
{
    return recode_set(b, false, "vxuDecompressBlocks");
}

void vxuFreeBlocks(VXUblocks *b)
{
    if (!b)
        return;
    free(b->storage);
    memset(b, 0, sizeof *b);
}

/* ---- single blocks ---- */

size_t vxuCompressBound(size_t raw_bytes)
{
    return vx_codec_bound(raw_bytes);
}

VXenum vxuCompressBlock(VXenum format, VXsizei nvoxels, const void *raw, void *out,
                        size_t cap, size_t *out_bytes)
{
    if (vx_format_bits(format) == 0)
        return vxu_fail(VX_INVALID_ENUM, "vxuCompressBlock: format 0x%x", format);
    if (nvoxels <= 0)
        return vxu_fail(VX_INVALID_VALUE, "vxuCompressBlock: nvoxels %d", nvoxels);
    if (!raw || !out)
        return vxu_fail(VX_INVALID_VALUE, "vxuCompressBlock: NULL buffer");
    size_t n = 0;
    if (!vx_codec_compress(format, (size_t)nvoxels, raw, out, cap, &n))
        return vxu_fail(VX_INVALID_VALUE, "vxuCompressBlock: output capacity %zu too small "
                        "(vxuCompressBound says %zu)", cap,
                        vx_codec_bound(vx_format_raw_bytes(format, (size_t)nvoxels)));
    if (out_bytes)
        *out_bytes = n;
    return VX_NO_ERROR;
}

VXenum vxuDecompressBlock(VXenum format, VXsizei nvoxels, const void *in, size_t in_bytes,
                          void *raw_out, size_t raw_cap)
{
    if (vx_format_bits(format) == 0)
        return vxu_fail(VX_INVALID_ENUM, "vxuDecompressBlock: format 0x%x", format);
    if (nvoxels <= 0)
        return vxu_fail(VX_INVALID_VALUE, "vxuDecompressBlock: nvoxels %d", nvoxels);
    if (!in || !raw_out)
        return vxu_fail(VX_INVALID_VALUE, "vxuDecompressBlock: NULL buffer");
    size_t need = vx_format_raw_bytes(format, (size_t)nvoxels);
    if (raw_cap < need)
        return vxu_fail(VX_INVALID_VALUE, "vxuDecompressBlock: output capacity %zu < %zu raw bytes",
                        raw_cap, need);
    const char *why = NULL;
    size_t where = 0;
    if (!vx_codec_decompress(format, (size_t)nvoxels, in, in_bytes, raw_out, &why, &where))
        return vxu_fail(VX_INVALID_OPERATION, "vxuDecompressBlock: %s at byte %zu", why, where);
    return VX_NO_ERROR;
}

/* ---- mark empty blocks ---- */

static double grad_axis(vx_voxel_reader *r, int i, int j, int k, int axis, int n, double sp,
                        double scale)
{
    if (n == 1)
        return 0.0;
    int d[3] = { 0, 0, 0 };
    int c = axis == 0 ? i : axis == 1 ? j : k;
    d[axis] = 1;
    double fp, fm, den;
    if (c == 0) {
        fp = vx_reader_intensity(r, i + d[0], j + d[1], k + d[2]);
        fm = vx_reader_intensity(r, i, j, k);
        den = sp;
    } else if (c == n - 1) {
        fp = vx_reader_intensity(r, i, j, k);
        fm = vx_reader_intensity(r, i - d[0], j - d[1], k - d[2]);
        den = sp;
    } else {
        fp = vx_reader_intensity(r, i + d[0], j + d[1], k + d[2]);
        fm = vx_reader_intensity(r, i - d[0], j - d[1], k - d[2]);
        den = 2.0 * sp;
    }
    return (fp - fm) * scale / den;
}

static uint32_t quant_bits(uint32_t v, int have, int w)
{
    return w <= have ? v >> (have - w) : v << (w - have);
}

VXenum vxuMarkEmptyBlocks(VXUblocks *b, VXdouble threshold, VXsizei *nskipped)
{
    static const char fn[] = "vxuMarkEmptyBlocks";
    VXcontext *ctx = vxGetCurrentContext();
    if (!ctx)
        return vxu_fail(VX_INVALID_OPERATION, "%s: no current context", fn);
    vx_block_geom g;
    VXenum e = check_set(b, &g);
    if (e != VX_NO_ERROR)
        return e;
    if (!isfinite(threshold))
        return vxu_fail(VX_INVALID_VALUE, "%s: threshold %g not finite", fn, threshold);
    const vx_state *cs = vx_context_state(ctx);
    if (cs->field[VX_FIELD_INDEX].width > 0 && !vx_format_has_index(b->format))
        return vxu_fail(VX_INVALID_OPERATION, "%s: index field width %d but format 0x%x has no index",
                        fn, cs->field[VX_FIELD_INDEX].width, b->format);
    vx_state st = *cs;
    st.nx = b->nx; st.ny = b->ny; st.nz = b->nz;
    st.block = b->block;
    st.format = b->format;
    st.bits = vx_format_bits(b->format);
    st.has_index = vx_format_has_index(b->format);
    vx_block_list bl = { b->count, (const void *const *)b->blocks, b->actions, b->sizes };
    char err[256];
    vx_voxel_reader *r = vx_reader_create(&st, &bl, 27, err, sizeof err);
    uint8_t *empty_entry = malloc((size_t)st.lut_size);
    uint8_t *mark = calloc((size_t)g.count, 1);
    if (!r || !empty_entry || !mark) {
        vx_reader_destroy(r);
        free(empty_entry);
        free(mark);
        return r ? vxu_fail(VX_OUT_OF_MEMORY, "%s: work buffers", fn)
                 : vxu_fail(VX_OUT_OF_MEMORY, "%s: %s", fn, err);
    }
    /* Opacity correction per entry once: a' = 1 - (1-a)^(d/d0), exact at 0 and 1. */
    double ratio = st.sample_distance / st.lut_ref_distance;
    for (int i = 0; i < st.lut_size; i++) {
        double a = st.lut[4 * i + 3];
        double ac = a <= 0.0 ? 0.0 : a >= 1.0 ? 1.0 : 1.0 - pow(1.0 - a, ratio);
        empty_entry[i] = ac <= threshold;
    }
    const vx_field *F = st.field;
    double fscale = 1.0 / (double)((1u << st.bits) - 1);
    int gw = F[VX_FIELD_GRADIENT].width;
    double gmax = gw > 0 ? (double)((1u << gw) - 1) : 0.0;
    for (int k = 0; k < g.count && e == VX_NO_ERROR; k++) {
        if (b->actions[k] == VX_SKIP)
            continue;
        int lo[3], dim[3];
        vx_block_extent(&g, k, lo, dim);
        bool empty = true;
        for (int z = lo[2]; z < lo[2] + dim[2] && empty; z++)
            for (int y = lo[1]; y < lo[1] + dim[1] && empty; y++)
                for (int x = lo[0]; x < lo[0] + dim[0]; x++) {
                    uint32_t idx = 0;
                    if (F[VX_FIELD_INTENSITY].width > 0)
                        idx |= quant_bits(vx_reader_intensity(r, x, y, z), st.bits,
                                          F[VX_FIELD_INTENSITY].width) << F[VX_FIELD_INTENSITY].shift;
                    if (gw > 0) {
                        double gx = grad_axis(r, x, y, z, 0, st.nx, st.spacing[0], fscale);
                        double gy = grad_axis(r, x, y, z, 1, st.ny, st.spacing[1], fscale);
                        double gz = grad_axis(r, x, y, z, 2, st.nz, st.spacing[2], fscale);
                        double m = sqrt(gx * gx + gy * gy + gz * gz) * st.gradient_scale;
                        if (m > 1.0)
                            m = 1.0;
                        idx |= (uint32_t)floor(m * gmax + 0.5) << F[VX_FIELD_GRADIENT].shift;
                    }
                    if (F[VX_FIELD_INDEX].width > 0)
                        idx |= quant_bits(vx_reader_index(r, x, y, z), 8, F[VX_FIELD_INDEX].width)
                               << F[VX_FIELD_INDEX].shift;
                    if (!empty_entry[idx]) {
                        empty = false;
                        break;
                    }
                }
        if (vx_reader_error(r))
            e = vxu_fail(VX_INVALID_OPERATION, "%s: %s", fn, vx_reader_error(r));
        mark[k] = empty;
    }
    /* Decisions are made against the original actions, then applied together. */
    VXsizei n = 0;
    if (e == VX_NO_ERROR)
        for (int k = 0; k < g.count; k++)
            if (mark[k]) {
                b->actions[k] = VX_SKIP;
                n++;
            }
    if (nskipped)
        *nskipped = n;
    vx_reader_destroy(r);
    free(empty_entry);
    free(mark);
    return e;
}

/* ---- raw files ---- */

VXenum vxuLoadRawVolume(const char *path, VXenum format, VXint nx, VXint ny, VXint nz,
                        void **out_data, size_t *out_bytes)
{
    static const char fn[] = "vxuLoadRawVolume";
    if (!path || !out_data)
        return vxu_fail(VX_INVALID_VALUE, "%s: NULL path or output", fn);
    *out_data = NULL;
    if (out_bytes)
        *out_bytes = 0;
    if (vx_format_bits(format) == 0)
        return vxu_fail(VX_INVALID_ENUM, "%s: format 0x%x", fn, format);
    if (nx <= 0 || ny <= 0 || nz <= 0)
        return vxu_fail(VX_INVALID_VALUE, "%s: volume %dx%dx%d", fn, nx, ny, nz);
    size_t nxy = (size_t)nx * (size_t)ny;
    size_t need = nxy > SIZE_MAX / (size_t)nz ? 0 : vx_format_raw_bytes(format, nxy * (size_t)nz);
    if (need == 0)
        return vxu_fail(VX_INVALID_VALUE, "%s: volume size overflows", fn);
    FILE *f = fopen(path, "rb");
    if (!f)
        return vxu_fail(VX_INVALID_OPERATION, "%s: cannot open %s: %s", fn, path, strerror(errno));
    struct stat sb;
    if (fstat(fileno(f), &sb) != 0 || !S_ISREG(sb.st_mode)) {
        fclose(f);
        return vxu_fail(VX_INVALID_OPERATION, "%s: %s is not a regular file", fn, path);
    }
    if ((uint64_t)sb.st_size != (uint64_t)need) {
        fclose(f);
        return vxu_fail(VX_INVALID_VALUE, "%s: %s has %lld bytes, %dx%dx%d voxels of format 0x%x need %zu",
                        fn, path, (long long)sb.st_size, nx, ny, nz, format, need);
    }
    void *buf = malloc(need);
    if (!buf) {
        fclose(f);
        return vxu_fail(VX_OUT_OF_MEMORY, "%s: %zu bytes", fn, need);
    }
    size_t got = fread(buf, 1, need, f);
    fclose(f);
    if (got != need) {
        free(buf);
        return vxu_fail(VX_INVALID_OPERATION, "%s: %s: short read (%zu of %zu bytes)", fn, path, got, need);
    }
    *out_data = buf;
    if (out_bytes)
        *out_bytes = need;
    return VX_NO_ERROR;
}
