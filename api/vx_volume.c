/*
** api/vx_volume.c -- the volume half of the API: capability queries, the volume's
** definition, vxDrawVolume and its checks, the visibility mask, gradients and
** classification (docs/api.md sections 1-6).
** Validation and capture rules: api/voxelator.c.
*/
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/vx_blocks.h"
#include "api/vx_capture_hooks.h"
#include "api/vx_context.h"
#include "api/vx_math.h"

/* ---- 1. capability queries ---- */

const char *vxGetString(VXenum name)
{
    struct vx_context *c = vx_cur;
    const char *r = NULL;
    if (c) {
        switch (name) {
        case VX_VENDOR:   r = "vxsim"; break;
        case VX_RENDERER: r = c->renderer; break;
        case VX_VERSION:  r = "1.0 vxsim"; break;
        default:
            vx_error(c, VX_INVALID_ENUM, "vxGetString", "name 0x%x", name);
            break;
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = name;
        a.i[1] = r != NULL;
        vx_capture_blob bl = { r, r ? strlen(r) + 1 : 0 };
        vx_rec(VX_OP_GET_STRING, &a, &bl, 1);
    }
    return r;
}

/* ---- 2. volume data definition ---- */

void vxVolumeSize(VXint nx, VXint ny, VXint nz)
{
    if (vx_capture)
        vx_rec_i(VX_OP_VOLUME_SIZE, nx, ny, nz, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int n[3] = { nx, ny, nz };
    for (int a = 0; a < 3; a++) {
        if (n[a] < 0 || n[a] > c->caps.max_volume_dim) {
            vx_error(c, VX_INVALID_VALUE, "vxVolumeSize", "dimension %d is %d, outside 0..%d",
                     a, n[a], c->caps.max_volume_dim);
            return;
        }
    }
    if (nx > 0 && ny > 0 && nz > 0) {
        int64_t xy = (int64_t)nx * ny;
        if (xy > c->caps.max_volume_voxels / nz) {
            vx_error(c, VX_INVALID_VALUE, "vxVolumeSize", "%dx%dx%d voxels exceed the maximum %lld",
                     nx, ny, nz, (long long)c->caps.max_volume_voxels);
            return;
        }
        vx_block_geom g;
        if (!vx_block_geom_init(&g, nx, ny, nz, c->s.block)) {
            vx_error(c, VX_INVALID_VALUE, "vxVolumeSize", "block count overflows");
            return;
        }
    }
    c->s.nx = nx;
    c->s.ny = ny;
    c->s.nz = nz;
}

void vxVolumeSpacing(VXdouble sx, VXdouble sy, VXdouble sz)
{
    double v[3] = { sx, sy, sz };
    if (vx_capture)
        vx_rec_d(VX_OP_VOLUME_SPACING, 0, v, 3);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    for (int a = 0; a < 3; a++)
        if (!isfinite(v[a]) || v[a] <= 0.0) {
            vx_error(c, VX_INVALID_VALUE, "vxVolumeSpacing", "spacing %d is %g, must be finite and > 0",
                     a, v[a]);
            return;
        }
    memcpy(c->s.spacing, v, sizeof v);
}

void vxVolumeFormat(VXenum format)
{
    if (vx_capture)
        vx_rec_i(VX_OP_VOLUME_FORMAT, format, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int bits = vx_format_bits(format);
    if (bits == 0) {
        vx_error(c, VX_INVALID_ENUM, "vxVolumeFormat", "format 0x%x", format);
        return;
    }
    c->s.format = format;
    c->s.bits = bits;
    c->s.has_index = vx_format_has_index(format);
}

/* ---- 3. drawing a volume ---- */

static void rec_draw_volume(struct vx_context *c, VXsizei nblocks, const void *const *blocks,
                            const VXenum *actions, const VXsizei *sizes)
{
    vx_capture_args a = vx_args();
    a.i[0] = nblocks;
    a.i[1] = blocks != NULL;
    a.i[2] = actions != NULL;
    a.i[3] = sizes != NULL;
    vx_block_geom g;
    bool have = c && vx_block_geom_init(&g, c->s.nx, c->s.ny, c->s.nz, c->s.block) &&
                nblocks == g.count && blocks && actions;
    vx_capture_blob *bl = have ? calloc((size_t)nblocks + 3, sizeof *bl) : NULL;
    if (!bl) {
        vx_rec(VX_OP_DRAW_VOLUME, &a, NULL, 0);
        return;
    }
    a.i[4] = 1;
    bl[0].data = actions;
    bl[0].bytes = (size_t)nblocks * sizeof *actions;
    if (sizes) {
        bl[1].data = sizes;
        bl[1].bytes = (size_t)nblocks * sizeof *sizes;
    }
    if (c->s.visibility_test && c->s.mask) {
        a.i[5] = 1;
        bl[2].data = c->s.mask;
        bl[2].bytes = ((size_t)c->s.nx * (size_t)c->s.ny * (size_t)c->s.nz + 7) / 8;
    }
    for (int b = 0; b < nblocks; b++) {
        int lo[3], dim[3];
        vx_block_extent(&g, b, lo, dim);
        size_t raw = vx_format_raw_bytes(c->s.format, (size_t)dim[0] * dim[1] * dim[2]);
        size_t n = 0;
        if (!blocks[b])
            n = 0;
        else if (actions[b] == VX_RENDER_UNCOMPRESSED)
            n = (sizes && sizes[b] >= 0 && (size_t)sizes[b] < raw) ? (size_t)sizes[b] : raw;
        else if (actions[b] == VX_RENDER_COMPRESSED)
            n = (sizes && sizes[b] > 0) ? (size_t)sizes[b] : 0;
        if (n) {
            bl[3 + b].data = blocks[b];
            bl[3 + b].bytes = n;
        }
    }
    vx_rec(VX_OP_DRAW_VOLUME, &a, bl, nblocks + 3);
    free(bl);
}

void vxDrawVolume(VXsizei nblocks, const void *const *blocks, const VXenum *actions,
                  const VXsizei *sizes)
{
    static const char fn[] = "vxDrawVolume";
    struct vx_context *c = vx_cur;
    if (vx_capture)
        rec_draw_volume(c, nblocks, blocks, actions, sizes);
    if (!c)
        return;
    vx_state *s = &c->s;
    if (nblocks < 0) {
        vx_error(c, VX_INVALID_VALUE, fn, "nblocks %d < 0", nblocks);
        return;
    }
    vx_block_geom g;
    if (!vx_block_geom_init(&g, s->nx, s->ny, s->nz, s->block)) {
        vx_error(c, VX_INVALID_OPERATION, fn, "no volume defined (size %dx%dx%d)", s->nx, s->ny, s->nz);
        return;
    }
    /* A ray crosses at most the box diagonal: cap the samples per ray so an absurd
    ** sample distance is an error, not an endless draw. */
    double dx = (s->nx - 1) * s->spacing[0], dy = (s->ny - 1) * s->spacing[1], dz = (s->nz - 1) * s->spacing[2];
    double per_ray = sqrt(dx * dx + dy * dy + dz * dz) / s->sample_distance + 1;
    if (per_ray > VX_MAX_SAMPLES_PER_RAY) {
        vx_error(c, VX_INVALID_VALUE, fn, "sample distance %g gives up to %.3g samples per ray (at most %d)",
                 s->sample_distance, per_ray, VX_MAX_SAMPLES_PER_RAY);
        return;
    }
    /* Eye and clip coordinates of the box must stay finite (a modelview scaled by
    ** DBL_MAX is finite, the eye position of voxel 2 is not). */
    char why[160];
    if (!vx_box_coords_ok(s, why, sizeof why)) {
        vx_error(c, VX_INVALID_VALUE, fn, "%s", why);
        return;
    }
    if (s->field[VX_FIELD_INDEX].width > 0 && !s->has_index) {
        vx_error(c, VX_INVALID_OPERATION, fn, "index field width %d but format 0x%x has no index",
                 s->field[VX_FIELD_INDEX].width, s->format);
        return;
    }
    if (nblocks != g.count) {
        vx_error(c, VX_INVALID_OPERATION, fn, "%d blocks given, the volume has %d (%dx%dx%d of edge %d)",
                 nblocks, g.count, g.nbx, g.nby, g.nbz, g.B);
        return;
    }
    if (!blocks || !actions) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL %s array", blocks ? "actions" : "blocks");
        return;
    }
    size_t max_raw = 0;
    bool any_comp = false;
    for (int b = 0; b < nblocks; b++) {
        VXenum act = actions[b];
        if (act != VX_RENDER_UNCOMPRESSED && act != VX_RENDER_COMPRESSED && act != VX_SKIP) {
            vx_error(c, VX_INVALID_ENUM, fn, "block %d: action 0x%x", b, act);
            return;
        }
        if (act == VX_SKIP)
            continue;
        int lo[3], dim[3];
        vx_block_extent(&g, b, lo, dim);
        size_t raw = vx_format_raw_bytes(s->format, (size_t)dim[0] * dim[1] * dim[2]);
        if (!blocks[b]) {
            vx_error(c, VX_INVALID_OPERATION, fn, "block %d: NULL pointer", b);
            return;
        }
        if (sizes && sizes[b] < 0) {
            vx_error(c, VX_INVALID_VALUE, fn, "block %d: size %d < 0", b, sizes[b]);
            return;
        }
        if (act == VX_RENDER_COMPRESSED) {
            if (!sizes) {
                vx_error(c, VX_INVALID_OPERATION, fn, "block %d: compressed but sizes is NULL", b);
                return;
            }
            any_comp = true;
            if (raw > max_raw)
                max_raw = raw;
        } else if (sizes && (size_t)sizes[b] < raw) {
            vx_error(c, VX_INVALID_OPERATION, fn, "block %d: size %d smaller than its %zu raw bytes",
                     b, sizes[b], raw);
            return;
        }
    }
    /* Decode-check every compressed block first, so a bad one draws nothing. */
    if (any_comp) {
        if (c->scratch_bytes < max_raw) {
            uint8_t *p = realloc(c->scratch, max_raw);
            if (!p) {
                vx_error(c, VX_OUT_OF_MEMORY, fn, "scratch block of %zu bytes", max_raw);
                return;
            }
            c->scratch = p;
            c->scratch_bytes = max_raw;
        }
        for (int b = 0; b < nblocks; b++) {
            if (actions[b] != VX_RENDER_COMPRESSED)
                continue;
            int lo[3], dim[3];
            vx_block_extent(&g, b, lo, dim);
            const char *why = NULL;
            size_t where = 0;
            if (!vx_codec_decompress(s->format, (size_t)dim[0] * dim[1] * dim[2], blocks[b],
                                     (size_t)sizes[b], c->scratch, &why, &where)) {
                vx_error(c, VX_INVALID_OPERATION, fn, "block %d: compressed stream: %s at byte %zu",
                         b, why, where);
                return;
            }
        }
    }
    vx_block_list bl = { nblocks, blocks, actions, sizes };
    if (!c->be->ops->draw_volume) {
        vx_missing(c, fn, "draw_volume");
        return;
    }
    VXenum e = c->be->ops->draw_volume(c->be, s, &bl);
    if (e != VX_NO_ERROR)
        vx_backend_error(c, e, fn);
}

/* ---- 4. visibility ---- */

void vxVisibilityMask(const VXubyte *mask)
{
    if (vx_capture)
        vx_rec_i(VX_OP_VISIBILITY_MASK, mask != NULL, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    c->s.mask = mask;
}

/* ---- 5. gradients ---- */

void vxGradientf(VXenum pname, VXdouble value)
{
    if (vx_capture)
        vx_rec_d(VX_OP_GRADIENTF, pname, &value, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    double *dst;
    if (pname == VX_GRADIENT_MAGNITUDE_SCALE)
        dst = &c->s.gradient_scale;
    else if (pname == VX_GRADIENT_EPSILON)
        dst = &c->s.gradient_epsilon;
    else {
        vx_error(c, VX_INVALID_ENUM, "vxGradientf", "pname 0x%x", pname);
        return;
    }
    if (!isfinite(value) || value < 0.0) {
        vx_error(c, VX_INVALID_VALUE, "vxGradientf", "value %g must be finite and >= 0", value);
        return;
    }
    *dst = value;
}

/* ---- 6. classification ---- */

void vxClassifyField(VXenum field, VXint width, VXint shift)
{
    if (vx_capture)
        vx_rec_i(VX_OP_CLASSIFY_FIELD, field, width, shift, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int f;
    switch (field) {
    case VX_INTENSITY:          f = VX_FIELD_INTENSITY; break;
    case VX_GRADIENT_MAGNITUDE: f = VX_FIELD_GRADIENT; break;
    case VX_INDEX:              f = VX_FIELD_INDEX; break;
    default:
        vx_error(c, VX_INVALID_ENUM, "vxClassifyField", "field 0x%x", field);
        return;
    }
    if (width < 0 || shift < 0 || width > c->lut_bits || shift > c->lut_bits ||
        width + shift > c->lut_bits) {
        vx_error(c, VX_INVALID_VALUE, "vxClassifyField", "width %d shift %d: need both >= 0 and "
                 "width + shift <= %d", width, shift, c->lut_bits);
        return;
    }
    c->s.field[f].width = width;
    c->s.field[f].shift = shift;
}

/* Every v[0..n-1] in [0,1] (NaN is not)? -1 if not; else 1 when the table differs
** bit for bit from cur, 0 when it is the same (applications re-send the same table
** every frame, and skipping the copy leaves nothing to do). Branch-free over
** runs of 64 entries so the compiler vectorises it; the caller names a bad entry. */
static int lut_check_float(const float *v, const float *cur, size_t n)
{
    uint32_t diff = 0;
    size_t k = 0;
    for (; k + 64 <= n; k += 64) {
        const float *p = v + k, *q = cur + k;
        int bad = 0;
        for (int j = 0; j < 64; j++) {
            uint32_t a, b;
            bad |= !(p[j] >= 0.0f) | !(p[j] <= 1.0f);
            memcpy(&a, p + j, sizeof a);
            memcpy(&b, q + j, sizeof b);
            diff |= a ^ b;
        }
        if (bad)
            return -1;
    }
    for (; k < n; k++) {
        uint32_t a, b;
        if (!(v[k] >= 0.0f && v[k] <= 1.0f))
            return -1;
        memcpy(&a, v + k, sizeof a);
        memcpy(&b, cur + k, sizeof b);
        diff |= a ^ b;
    }
    return diff != 0;
}

void vxLookupTable(VXsizei n, VXenum type, const void *rgba)
{
    static const char fn[] = "vxLookupTable";
    struct vx_context *c = vx_cur;
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = n;
        a.i[1] = type;
        a.i[2] = rgba != NULL;
        vx_capture_blob bl = { NULL, 0 };
        if (c && rgba && n > 0 && n <= c->s.lut_size &&
            (type == VX_FLOAT || type == VX_UNSIGNED_BYTE)) {
            a.i[3] = 1;
            bl.data = rgba;
            bl.bytes = (size_t)n * 4 * (type == VX_FLOAT ? sizeof(float) : 1);
        }
        vx_rec(VX_OP_LOOKUP_TABLE, &a, &bl, 1);
    }
    if (!c)
        return;
    if (type != VX_FLOAT && type != VX_UNSIGNED_BYTE) {
        vx_error(c, VX_INVALID_ENUM, fn, "type 0x%x", type);
        return;
    }
    if (n < 0 || n > c->s.lut_size) {
        vx_error(c, VX_INVALID_VALUE, fn, "n %d outside 0..%d", n, c->s.lut_size);
        return;
    }
    if (n > 0 && !rgba) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL table");
        return;
    }
    size_t cnt = (size_t)n * 4;
    if (n == 0)
        return;
    if (type == VX_FLOAT) {
        const float *v = rgba;
        int r = lut_check_float(v, c->s.lut, cnt);
        if (r < 0) {
            /* Only now look for the first bad entry, to name it. */
            for (size_t k = 0; k < cnt; k++)
                if (!(v[k] >= 0.0f && v[k] <= 1.0f)) {
                    vx_error(c, VX_INVALID_VALUE, fn, "entry %zu channel %zu is %g, outside [0,1]",
                             k / 4, k % 4, (double)v[k]);
                    return;
                }
        }
        if (r > 0)
            memcpy(c->s.lut, v, cnt * sizeof(float));
    } else {
        const VXubyte *v = rgba;
        for (size_t k = 0; k < cnt; k++)
            c->s.lut[k] = (float)(v[k] / 255.0);
    }
}

void vxClassifyf(VXenum pname, VXdouble value)
{
    if (vx_capture)
        vx_rec_d(VX_OP_CLASSIFYF, pname, &value, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (pname != VX_LUT_REFERENCE_DISTANCE) {
        vx_error(c, VX_INVALID_ENUM, "vxClassifyf", "pname 0x%x", pname);
        return;
    }
    if (!isfinite(value) || value <= 0.0) {
        vx_error(c, VX_INVALID_VALUE, "vxClassifyf", "reference distance %g must be finite and > 0",
                 value);
        return;
    }
    c->s.lut_ref_distance = value;
}
