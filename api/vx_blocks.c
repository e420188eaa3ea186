/*
** api/vx_blocks.c -- block geometry, the block codec and the voxel reader.
**
** Codec (docs/api.md, "The block codec"): a block's intensity plane, then its
** index plane (if the format has one), each coded as a sequence of tokens:
**   t < 0x80:  a run of t+1 zero elements;
**   t >= 0x80: (t & 0x7f)+1 literal elements follow (1 byte each, or 2 bytes
**              little-endian for 16-bit intensities).
** A run never crosses the end of a plane. The stream ends exactly after the last
** token of the last plane.
*/
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/vx_blocks.h"
#include "api/vx_math.h"

/* ---- geometry ---- */

bool vx_block_geom_init(vx_block_geom *g, int nx, int ny, int nz, int B)
{
    memset(g, 0, sizeof *g);
    if (nx <= 0 || ny <= 0 || nz <= 0 || B <= 0)
        return false;
    int nbx = (nx - 1) / B + 1, nby = (ny - 1) / B + 1, nbz = (nz - 1) / B + 1;
    /* nbx * nby < 2^62 cannot overflow; the third factor is checked before it is
    ** multiplied in (huge dimensions would wrap int64 and pass as a small count) */
    int64_t xy = (int64_t)nbx * nby;
    if (xy > INT_MAX / nbz)
        return false;
    int64_t count = xy * nbz;
    g->nx = nx; g->ny = ny; g->nz = nz; g->B = B;
    g->nbx = nbx; g->nby = nby; g->nbz = nbz;
    g->count = (int)count;
    return true;
}

void vx_block_extent(const vx_block_geom *g, int b, int lo[3], int dim[3])
{
    if (b < 0 || b >= g->count) {
        lo[0] = lo[1] = lo[2] = 0;
        dim[0] = dim[1] = dim[2] = 0;
        return;
    }
    int bx = b % g->nbx, by = (b / g->nbx) % g->nby, bz = b / g->nbx / g->nby;
    int n[3] = { g->nx, g->ny, g->nz }, bb[3] = { bx, by, bz };
    for (int a = 0; a < 3; a++) {
        lo[a] = bb[a] * g->B;
        int rest = n[a] - lo[a];
        dim[a] = rest < g->B ? rest : g->B;
    }
}

int vx_block_of_voxel(const vx_block_geom *g, int i, int j, int k)
{
    if (i < 0 || j < 0 || k < 0 || i >= g->nx || j >= g->ny || k >= g->nz)
        return -1;
    return i / g->B + g->nbx * (j / g->B + g->nby * (k / g->B));
}

int vx_format_voxel_bytes(VXenum format)
{
    switch (format) {
    case VX_INTENSITY8: case VX_INTENSITY8_INDEX8:
        return 1;
    case VX_INTENSITY12: case VX_INTENSITY16:
    case VX_INTENSITY12_INDEX8: case VX_INTENSITY16_INDEX8:
        return 2;
    default:
        return 0;
    }
}

bool vx_format_has_index(VXenum format)
{
    return format == VX_INTENSITY8_INDEX8 || format == VX_INTENSITY12_INDEX8 ||
           format == VX_INTENSITY16_INDEX8;
}

int vx_format_bits(VXenum format)
{
    switch (format) {
    case VX_INTENSITY8: case VX_INTENSITY8_INDEX8: return 8;
    case VX_INTENSITY12: case VX_INTENSITY12_INDEX8: return 12;
    case VX_INTENSITY16: case VX_INTENSITY16_INDEX8: return 16;
    default: return 0;
    }
}

size_t vx_format_raw_bytes(VXenum format, size_t nvoxels)
{
    size_t per = (size_t)vx_format_voxel_bytes(format) + (vx_format_has_index(format) ? 1 : 0);
    if (per == 0 || nvoxels > SIZE_MAX / per)
        return 0;
    return nvoxels * per;
}

/* ---- codec ---- */

size_t vx_codec_bound(size_t raw_bytes)
{
    /* One token per 128 literal elements per plane, plus a few for plane starts. */
    size_t extra = raw_bytes / 64 + 16;
    return raw_bytes > SIZE_MAX - extra ? SIZE_MAX : raw_bytes + extra;
}

static bool elem_zero(const uint8_t *p, size_t i, int vb)
{
    return vb == 1 ? p[i] == 0 : (p[2 * i] | p[2 * i + 1]) == 0;
}

/* Literal runs stop at a zero run that is cheaper as a token: two zero bytes, or
** one zero 16-bit element. Deterministic, so equal blocks code equally. */
static bool enc_plane(const uint8_t *src, size_t n, int vb, uint8_t *out, size_t cap, size_t *pos)
{
    size_t p = 0, o = *pos;
    while (p < n) {
        if (elem_zero(src, p, vb)) {
            size_t r = 1;
            while (p + r < n && r < 128 && elem_zero(src, p + r, vb))
                r++;
            if (o >= cap)
                return false;
            out[o++] = (uint8_t)(r - 1);
            p += r;
        } else {
            size_t q = p;
            while (q < n && q - p < 128) {
                if (elem_zero(src, q, vb) &&
                    (vb == 2 || (q + 1 < n && elem_zero(src, q + 1, vb))))
                    break;
                q++;
            }
            size_t r = q - p;
            if (o >= cap || cap - o < 1 + r * (size_t)vb)
                return false;
            out[o++] = (uint8_t)(0x80 | (r - 1));
            if (vb == 1) {
                memcpy(out + o, src + p, r);
                o += r;
            } else {
                for (size_t e = p; e < q; e++) {
                    uint16_t v;
                    memcpy(&v, src + 2 * e, 2);
                    out[o++] = (uint8_t)(v & 0xff);
                    out[o++] = (uint8_t)(v >> 8);
                }
            }
            p = q;
        }
    }
    *pos = o;
    return true;
}

bool vx_codec_compress(VXenum format, size_t nvoxels, const void *raw, void *out,
                       size_t cap, size_t *out_bytes)
{
    int vb = vx_format_voxel_bytes(format);
    if (vb == 0 || (nvoxels > 0 && (raw == NULL || out == NULL)) ||
        vx_format_raw_bytes(format, nvoxels) == 0)
        return false;
    const uint8_t *src = raw;
    size_t pos = 0;
    if (!enc_plane(src, nvoxels, vb, out, cap, &pos))
        return false;
    if (vx_format_has_index(format) &&
        !enc_plane(src + nvoxels * (size_t)vb, nvoxels, 1, out, cap, &pos))
        return false;
    if (out_bytes)
        *out_bytes = pos;
    return true;
}

static bool dec_plane(const uint8_t *in, size_t in_bytes, size_t *pos, uint8_t *dst,
                      size_t n, int vb, const char **why, size_t *where)
{
    size_t p = 0, o = *pos;
    while (p < n) {
        if (o >= in_bytes) {
            *why = o == 0 ? "empty stream" : "stream ends before the plane is complete";
            *where = o;
            return false;
        }
        uint8_t t = in[o];
        size_t r = (size_t)(t & 0x7f) + 1;
        if (r > n - p) {
            *why = t < 0x80 ? "zero run past the end of the plane"
                            : "literal run past the end of the plane";
            *where = o;
            return false;
        }
        if (t < 0x80) {
            memset(dst + p * (size_t)vb, 0, r * (size_t)vb);
            o++;
        } else {
            if (in_bytes - o - 1 < r * (size_t)vb) {
                *why = "truncated literal";
                *where = o;
                return false;
            }
            o++;
            if (vb == 1) {
                memcpy(dst + p, in + o, r);
            } else {
                for (size_t e = 0; e < r; e++) {
                    uint16_t v = (uint16_t)(in[o + 2 * e] | (in[o + 2 * e + 1] << 8));
                    memcpy(dst + 2 * (p + e), &v, 2);
                }
            }
            o += r * (size_t)vb;
        }
        p += r;
    }
    *pos = o;
    return true;
}

bool vx_codec_decompress(VXenum format, size_t nvoxels, const void *in, size_t in_bytes,
                         void *raw_out, const char **why, size_t *where)
{
    const char *w0 = NULL;
    size_t at0 = 0;
    if (!why) why = &w0;
    if (!where) where = &at0;
    *why = NULL;
    *where = 0;
    int vb = vx_format_voxel_bytes(format);
    if (vb == 0) {
        *why = "unknown voxel format";
        return false;
    }
    if (vx_format_raw_bytes(format, nvoxels) == 0 && nvoxels > 0) {
        *why = "block too large";
        return false;
    }
    if ((in == NULL && in_bytes > 0) || (raw_out == NULL && nvoxels > 0)) {
        *why = "NULL buffer";
        return false;
    }
    const uint8_t *src = in;
    uint8_t *dst = raw_out;
    size_t pos = 0;
    if (!dec_plane(src, in_bytes, &pos, dst, nvoxels, vb, why, where))
        return false;
    if (vx_format_has_index(format) &&
        !dec_plane(src, in_bytes, &pos, dst + nvoxels * (size_t)vb, nvoxels, 1, why, where))
        return false;
    if (pos != in_bytes) {
        *why = "trailing bytes after the last plane";
        *where = pos;
        return false;
    }
    return true;
}

/* ---- the voxel reader ---- */

typedef struct vx_rblock {
    const uint8_t *ptr;             /* application memory */
    size_t         size;            /* stored bytes (compressed blocks) */
    VXenum         action;
    int            dx, dxy, nvox;   /* clipped dimensions */
    int            slot;            /* cache slot of a decoded compressed block, -1 */
    bool           failed;          /* compressed block found malformed */
} vx_rblock;

struct vx_voxel_reader {
    vx_block_geom g;
    int        vb;
    bool       has_index;
    uint16_t   vmask;               /* 0x0fff for 12-bit data */
    int       *boff[3], *loff[3];   /* per axis: block-index term and in-block coordinate */
    vx_rblock *blk;
    int        nslots;
    uint8_t  **slot_buf;
    int       *slot_owner;
    uint64_t  *slot_used;
    uint64_t   tick;
    int        last_b;              /* one-entry memo of the last block fetched */
    const uint8_t *last_ptr;
    bool       has_err;
    char       err[256];
};

static void reader_set_error(vx_voxel_reader *r, int b, const char *why, size_t where)
{
    if (r->has_err)
        return;
    r->has_err = true;
    snprintf(r->err, sizeof r->err, "block %d: compressed stream: %s at byte %zu", b, why, where);
}

void vx_reader_destroy(vx_voxel_reader *r)
{
    if (!r)
        return;
    for (int a = 0; a < 3; a++) {
        free(r->boff[a]);
        free(r->loff[a]);
    }
    if (r->slot_buf)
        for (int i = 0; i < r->nslots; i++)
            free(r->slot_buf[i]);
    free(r->slot_buf);
    free(r->slot_owner);
    free(r->slot_used);
    free(r->blk);
    free(r);
}

vx_voxel_reader *vx_reader_create(const vx_state *s, const vx_block_list *bl,
                                  int cache_blocks, char *err, size_t errlen)
{
    char dummy[1];
    if (!err || errlen == 0) {
        err = dummy;
        errlen = sizeof dummy;
    }
    vx_block_geom g;
    if (!s || !bl || !vx_block_geom_init(&g, s->nx, s->ny, s->nz, s->block)) {
        snprintf(err, errlen, "reader: no volume or invalid block geometry");
        return NULL;
    }
    int vb = vx_format_voxel_bytes(s->format);
    if (vb == 0) {
        snprintf(err, errlen, "reader: unknown voxel format 0x%x", s->format);
        return NULL;
    }
    if (bl->count != g.count) {
        snprintf(err, errlen, "reader: %d blocks given, the volume has %d", bl->count, g.count);
        return NULL;
    }
    if (g.count > 0 && (!bl->ptr || !bl->action)) {
        snprintf(err, errlen, "reader: NULL block or action array");
        return NULL;
    }
    vx_voxel_reader *r = calloc(1, sizeof *r);
    if (!r) {
        snprintf(err, errlen, "reader: out of memory");
        return NULL;
    }
    r->g = g;
    r->vb = vb;
    r->has_index = vx_format_has_index(s->format);
    r->vmask = vx_format_bits(s->format) == 12 ? 0x0fff : 0xffff;
    r->last_b = -1;
    int n[3] = { g.nx, g.ny, g.nz };
    int mul[3] = { 1, g.nbx, g.nbx * g.nby };
    for (int a = 0; a < 3; a++) {
        r->boff[a] = malloc((size_t)n[a] * sizeof(int));
        r->loff[a] = malloc((size_t)n[a] * sizeof(int));
        if (!r->boff[a] || !r->loff[a])
            goto oom;
        for (int i = 0; i < n[a]; i++) {
            r->boff[a][i] = (i / g.B) * mul[a];
            r->loff[a][i] = i % g.B;
        }
    }
    r->blk = calloc((size_t)g.count, sizeof *r->blk);
    if (!r->blk)
        goto oom;
    size_t max_raw = 0;
    int ncomp = 0;
    for (int b = 0; b < g.count; b++) {
        vx_rblock *k = &r->blk[b];
        int lo[3], dim[3];
        vx_block_extent(&g, b, lo, dim);
        k->dx = dim[0];
        k->dxy = dim[0] * dim[1];
        k->nvox = dim[0] * dim[1] * dim[2];
        k->slot = -1;
        k->action = bl->action[b];
        k->ptr = bl->ptr[b];
        size_t raw = vx_format_raw_bytes(s->format, (size_t)k->nvox);
        if (raw > max_raw)
            max_raw = raw;
        switch (k->action) {
        case VX_SKIP:
            k->ptr = NULL;
            break;
        case VX_RENDER_UNCOMPRESSED:
            if (!k->ptr) {
                snprintf(err, errlen, "reader: block %d: NULL pointer", b);
                goto fail;
            }
            break;
        case VX_RENDER_COMPRESSED:
            if (!k->ptr || !bl->size || bl->size[b] < 0) {
                snprintf(err, errlen, "reader: block %d: compressed without pointer or size", b);
                goto fail;
            }
            k->size = (size_t)bl->size[b];
            ncomp++;
            break;
        default:
            snprintf(err, errlen, "reader: block %d: invalid action 0x%x", b, k->action);
            goto fail;
        }
    }
    if (ncomp > 0) {
        int ns = cache_blocks < 1 ? 1 : cache_blocks;
        if (ns > ncomp)
            ns = ncomp;
        r->nslots = ns;
        r->slot_buf = calloc((size_t)ns, sizeof *r->slot_buf);
        r->slot_owner = malloc((size_t)ns * sizeof *r->slot_owner);
        r->slot_used = calloc((size_t)ns, sizeof *r->slot_used);
        if (!r->slot_buf || !r->slot_owner || !r->slot_used)
            goto oom;
        for (int i = 0; i < ns; i++) {
            r->slot_owner[i] = -1;
            r->slot_buf[i] = malloc(max_raw);
            if (!r->slot_buf[i])
                goto oom;
        }
    }
    return r;
oom:
    snprintf(err, errlen, "reader: out of memory");
fail:
    vx_reader_destroy(r);
    return NULL;
}

/* Least recently used slot gets the block; a block that fails to decode is
** remembered so it is not decoded again for every voxel. */
static const uint8_t *fetch_compressed(vx_voxel_reader *r, int b)
{
    vx_rblock *k = &r->blk[b];
    r->tick++;
    if (k->slot >= 0) {
        r->slot_used[k->slot] = r->tick;
        return r->slot_buf[k->slot];
    }
    if (k->failed)
        return NULL;
    int victim = 0;
    for (int i = 1; i < r->nslots; i++)
        if (r->slot_used[i] < r->slot_used[victim])
            victim = i;
    if (r->slot_owner[victim] >= 0)
        r->blk[r->slot_owner[victim]].slot = -1;
    r->slot_owner[victim] = -1;
    const char *why = NULL;
    size_t where = 0;
    VXenum fmt = r->has_index ? (r->vb == 1 ? VX_INTENSITY8_INDEX8 : VX_INTENSITY16_INDEX8)
                              : (r->vb == 1 ? VX_INTENSITY8 : VX_INTENSITY16);
    if (!vx_codec_decompress(fmt, (size_t)k->nvox, k->ptr, k->size, r->slot_buf[victim],
                             &why, &where)) {
        k->failed = true;
        reader_set_error(r, b, why, where);
        return NULL;
    }
    r->slot_owner[victim] = b;
    r->slot_used[victim] = r->tick;
    k->slot = victim;
    return r->slot_buf[victim];
}

const void *vx_reader_block_ptr(vx_voxel_reader *r, int b)
{
    if (b < 0 || b >= r->g.count)
        return NULL;
    if (b == r->last_b)
        return r->last_ptr;
    const vx_rblock *k = &r->blk[b];
    const uint8_t *p;
    if (k->action == VX_RENDER_UNCOMPRESSED)
        p = k->ptr;
    else if (k->action == VX_RENDER_COMPRESSED)
        p = fetch_compressed(r, b);
    else
        p = NULL;
    r->last_b = b;
    r->last_ptr = p;
    return p;
}

static int clampi(int v, int hi)
{
    return v < 0 ? 0 : v > hi ? hi : v;
}

uint16_t vx_reader_intensity(vx_voxel_reader *r, int i, int j, int k)
{
    i = clampi(i, r->g.nx - 1);
    j = clampi(j, r->g.ny - 1);
    k = clampi(k, r->g.nz - 1);
    int b = r->boff[0][i] + r->boff[1][j] + r->boff[2][k];
    const uint8_t *p = vx_reader_block_ptr(r, b);
    if (!p)
        return 0;
    const vx_rblock *blk = &r->blk[b];
    size_t off = (size_t)r->loff[0][i] + (size_t)blk->dx * r->loff[1][j] +
                 (size_t)blk->dxy * r->loff[2][k];
    if (r->vb == 1)
        return p[off];
    uint16_t v;
    memcpy(&v, p + 2 * off, 2);
    return (uint16_t)(v & r->vmask);
}

uint8_t vx_reader_index(vx_voxel_reader *r, int i, int j, int k)
{
    if (!r->has_index)
        return 0;
    i = clampi(i, r->g.nx - 1);
    j = clampi(j, r->g.ny - 1);
    k = clampi(k, r->g.nz - 1);
    int b = r->boff[0][i] + r->boff[1][j] + r->boff[2][k];
    const uint8_t *p = vx_reader_block_ptr(r, b);
    if (!p)
        return 0;
    const vx_rblock *blk = &r->blk[b];
    size_t off = (size_t)r->loff[0][i] + (size_t)blk->dx * r->loff[1][j] +
                 (size_t)blk->dxy * r->loff[2][k];
    return p[(size_t)blk->nvox * (size_t)r->vb + off];
}

bool vx_reader_skipped(vx_voxel_reader *r, int i, int j, int k)
{
    i = clampi(i, r->g.nx - 1);
    j = clampi(j, r->g.ny - 1);
    k = clampi(k, r->g.nz - 1);
    return r->blk[r->boff[0][i] + r->boff[1][j] + r->boff[2][k]].action == VX_SKIP;
}

const char *vx_reader_error(const vx_voxel_reader *r)
{
    return r && r->has_err ? r->err : NULL;
}

bool vx_reader_block(vx_voxel_reader *r, int b, void *out, char *err, size_t errlen)
{
    char dummy[1];
    if (!err || errlen == 0) {
        err = dummy;
        errlen = sizeof dummy;
    }
    if (b < 0 || b >= r->g.count || !out) {
        snprintf(err, errlen, "block %d: out of range", b);
        return false;
    }
    const vx_rblock *k = &r->blk[b];
    size_t raw = (size_t)k->nvox * (size_t)(r->vb + (r->has_index ? 1 : 0));
    if (k->action == VX_SKIP) {
        memset(out, 0, raw);
        return true;
    }
    if (k->action == VX_RENDER_UNCOMPRESSED) {
        memcpy(out, k->ptr, raw);
        return true;
    }
    if (k->slot >= 0) {
        memcpy(out, r->slot_buf[k->slot], raw);
        return true;
    }
    const char *why = NULL;
    size_t where = 0;
    VXenum fmt = r->has_index ? (r->vb == 1 ? VX_INTENSITY8_INDEX8 : VX_INTENSITY16_INDEX8)
                              : (r->vb == 1 ? VX_INTENSITY8 : VX_INTENSITY16);
    if (!vx_codec_decompress(fmt, (size_t)k->nvox, k->ptr, k->size, out, &why, &where)) {
        snprintf(err, errlen, "block %d: compressed stream: %s at byte %zu", b, why, where);
        reader_set_error(r, b, why, where);
        return false;
    }
    return true;
}

bool vx_block_list_check(const vx_block_geom *g, VXenum format, const vx_block_list *bl,
                         const char *who, char *err, size_t errlen)
{
    char dummy[1];
    if (!err || errlen == 0) { err = dummy; errlen = sizeof dummy; }
    if (!bl || bl->count != g->count || (g->count > 0 && (!bl->ptr || !bl->action))) {
        snprintf(err, errlen, "%s: block list has %d blocks (or missing arrays), the volume has %d",
                 who, bl ? bl->count : -1, g->count);
        return false;
    }
    for (int b = 0; b < g->count; b++) {
        VXenum act = bl->action[b];
        if (act == VX_SKIP)
            continue;
        if (act != VX_RENDER_UNCOMPRESSED && act != VX_RENDER_COMPRESSED) {
            snprintf(err, errlen, "%s: block %d has an unknown action 0x%x", who, b, act);
            return false;
        }
        if (!bl->ptr[b]) {
            snprintf(err, errlen, "%s: block %d has a NULL pointer", who, b);
            return false;
        }
        if (act == VX_RENDER_COMPRESSED && (!bl->size || bl->size[b] < 0)) {
            snprintf(err, errlen, "%s: block %d is compressed but has no size", who, b);
            return false;
        }
        if (act == VX_RENDER_UNCOMPRESSED && bl->size) {
            int lo[3], dim[3];
            vx_block_extent(g, b, lo, dim);
            size_t need = vx_format_raw_bytes(format, (size_t)dim[0] * dim[1] * dim[2]);
            if (bl->size[b] < 0 || (size_t)bl->size[b] < need) {
                snprintf(err, errlen, "%s: block %d is %d bytes, shorter than its %zu bytes of voxels",
                         who, b, (int)bl->size[b], need);
                return false;
            }
        }
    }
    return true;
}

double vx_box_image_bound(const vx_state *s, const double m[16])
{
    int n[3] = { s->nx, s->ny, s->nz };
    double X[3], worst = 0;
    for (int a = 0; a < 3; a++)
        X[a] = fmax((n[a] - 1) * s->spacing[a], s->spacing[a] / 2);
    for (int r = 0; r < 4; r++) {
        double b = fabs(m[12 + r]);
        for (int j = 0; j < 3; j++)
            b += fabs(m[4 * j + r]) * X[j];
        worst = fmax(worst, b);
    }
    return worst;
}

bool vx_box_coords_ok(const vx_state *s, char *why, size_t whylen)
{
    double mvp[16];
    vx_mat_mul(mvp, s->projection, s->modelview);
    double bmv = vx_box_image_bound(s, s->modelview), bmvp = vx_box_image_bound(s, mvp);
    if (bmv <= VX_BOX_COORD_LIMIT && bmvp <= VX_BOX_COORD_LIMIT)
        return true;
    bool mv = !(bmv <= VX_BOX_COORD_LIMIT);
    snprintf(why, whylen, "the %s maps the volume's box to coordinates up to %g, beyond 2^1000 (they would"
             " overflow)", mv ? "modelview" : "projection x modelview", mv ? bmv : bmvp);
    return false;
}

bool vx_volume_state_check(const vx_state *s, const char *who, char *err, size_t errlen)
{
    char dummy[1];
    if (!err || errlen == 0) { err = dummy; errlen = sizeof dummy; }
    if (s->nx < 1 || s->ny < 1 || s->nz < 1) {
        snprintf(err, errlen, "%s: no volume defined (size %dx%dx%d)", who, s->nx, s->ny, s->nz);
        return false;
    }
    if (vx_format_bits(s->format) == 0 || s->bits != vx_format_bits(s->format)) {
        snprintf(err, errlen, "%s: voxel format 0x%x with %d bits is not 8, 12 or 16-bit", who,
                 s->format, s->bits);
        return false;
    }
    for (int a = 0; a < 3; a++) {
        if (!(s->spacing[a] > 0) || !isfinite(s->spacing[a])) {
            snprintf(err, errlen, "%s: spacing of axis %d is not finite and > 0", who, a);
            return false;
        }
    }
    char why[160];
    if (!vx_box_coords_ok(s, why, sizeof why)) {
        snprintf(err, errlen, "%s: %s", who, why);
        return false;
    }
    if (!s->lut || s->lut_size < 1) {
        snprintf(err, errlen, "%s: no classification LUT (%d entries)", who, s->lut_size);
        return false;
    }
    static const char *names[3] = { "intensity", "gradient", "index" };
    for (int f = 0; f < 3; f++) {
        const vx_field *fd = &s->field[f];
        if (fd->width == 0)
            continue;               /* an absent field's shift does not matter */
        if (fd->width < 0 || fd->width > 31 || fd->shift < 0 || fd->shift + fd->width > 31 ||
            ((int64_t)1 << (fd->shift + fd->width)) > s->lut_size) {
            snprintf(err, errlen, "%s: classification field %s (width %d, shift %d) does not fit"
                     " the LUT of %d entries", who, names[f], fd->width, fd->shift, s->lut_size);
            return false;
        }
    }
    if (!(s->sample_distance > 0) || !isfinite(s->sample_distance) ||
        !(s->lut_ref_distance > 0) || !isfinite(s->lut_ref_distance)) {
        snprintf(err, errlen, "%s: sample distance (%g) and LUT reference distance (%g)"
                 " must be finite and > 0", who, s->sample_distance, s->lut_ref_distance);
        return false;
    }
    if (s->block < 1) {
        snprintf(err, errlen, "%s: block edge %d must be >= 1", who, s->block);
        return false;
    }
    return true;
}

