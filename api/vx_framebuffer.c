/*
** api/vx_framebuffer.c -- clears, triangles and read-back: the geometry path and the
** frame buffer.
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

/* ---- geometry and the frame buffer ---- */

void vxClearColor(VXfloat r, VXfloat g, VXfloat b, VXfloat a)
{
    double v[4] = { r, g, b, a };
    if (vx_capture)
        vx_rec_d(VX_OP_CLEAR_COLOR, 0, v, 4);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!vx_finite_n(v, 4)) {
        vx_error(c, VX_INVALID_VALUE, "vxClearColor", "non-finite component");
        return;
    }
    for (int k = 0; k < 4; k++)
        c->s.clear_color[k] = vx_clamp01(v[k]);
}

void vxClearDepth(VXdouble d)
{
    if (vx_capture)
        vx_rec_d(VX_OP_CLEAR_DEPTH, 0, &d, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!isfinite(d)) {
        vx_error(c, VX_INVALID_VALUE, "vxClearDepth", "depth %g not finite", d);
        return;
    }
    c->s.clear_depth = vx_clamp01(d);
}

void vxClear(VXbitfield mask)
{
    if (vx_capture)
        vx_rec_i(VX_OP_CLEAR, mask, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mask & ~(VXbitfield)(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT)) {
        vx_error(c, VX_INVALID_VALUE, "vxClear", "mask 0x%x has unknown bits", mask);
        return;
    }
    if (mask == 0)
        return;
    if (!c->be->ops->clear) {
        vx_missing(c, "vxClear", "clear");
        return;
    }
    VXenum e = c->be->ops->clear(c->be, &c->s, mask);
    if (e != VX_NO_ERROR)
        vx_backend_error(c, e, "vxClear");
}

void vxShadeModel(VXenum mode)
{
    if (vx_capture)
        vx_rec_i(VX_OP_SHADE_MODEL, mode, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_FLAT && mode != VX_SMOOTH) {
        vx_error(c, VX_INVALID_ENUM, "vxShadeModel", "mode 0x%x", mode);
        return;
    }
    c->s.shade_model = mode;
}

void vxDrawTriangles(VXenum mode, VXsizei count, const VXfloat *positions,
                     const VXfloat *normals, const VXfloat *colors)
{
    static const char fn[] = "vxDrawTriangles";
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = mode;
        a.i[1] = count;
        a.i[2] = positions != NULL;
        a.i[3] = normals != NULL;
        a.i[4] = colors != NULL;
        vx_capture_blob bl[3] = { { NULL, 0 }, { NULL, 0 }, { NULL, 0 } };
        if (count > 0) {
            size_t n = (size_t)count;
            if (positions) { bl[0].data = positions; bl[0].bytes = n * 3 * sizeof(float); }
            if (normals)   { bl[1].data = normals;   bl[1].bytes = n * 3 * sizeof(float); }
            if (colors)    { bl[2].data = colors;    bl[2].bytes = n * 4 * sizeof(float); }
        }
        vx_rec(VX_OP_DRAW_TRIANGLES, &a, bl, 3);
    }
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_TRIANGLES && mode != VX_TRIANGLE_STRIP) {
        vx_error(c, VX_INVALID_ENUM, fn, "mode 0x%x", mode);
        return;
    }
    if (count < 0) {
        vx_error(c, VX_INVALID_VALUE, fn, "count %d < 0", count);
        return;
    }
    if (count == 0)
        return;
    if (!positions) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL positions");
        return;
    }
    size_t n = (size_t)count;
    for (size_t k = 0; k < n * 3; k++)
        if (!isfinite(positions[k]) || (normals && !isfinite(normals[k]))) {
            vx_error(c, VX_INVALID_VALUE, fn, "vertex %zu: non-finite %s", k / 3,
                     isfinite(positions[k]) ? "normal" : "position");
            return;
        }
    bool clamp = false;
    if (colors)
        for (size_t k = 0; k < n * 4; k++) {
            if (!isfinite(colors[k])) {
                vx_error(c, VX_INVALID_VALUE, fn, "vertex %zu: non-finite colour", k / 4);
                return;
            }
            if (colors[k] < 0.0f || colors[k] > 1.0f)
                clamp = true;
        }
    /* NULL arrays get their defaults, colours clamp to [0,1] as OpenGL's. */
    float *nrm = NULL, *col = NULL;
    if (!normals) {
        nrm = malloc(n * 3 * sizeof(float));
        if (nrm)
            for (size_t v = 0; v < n; v++) {
                nrm[3 * v] = 0.0f;
                nrm[3 * v + 1] = 0.0f;
                nrm[3 * v + 2] = 1.0f;
            }
    }
    if (!colors || clamp) {
        col = malloc(n * 4 * sizeof(float));
        if (col)
            for (size_t k = 0; k < n * 4; k++) {
                float v = colors ? colors[k] : 1.0f;
                col[k] = v < 0.0f ? 0.0f : v > 1.0f ? 1.0f : v;
            }
    }
    if ((!normals && !nrm) || ((!colors || clamp) && !col)) {
        free(nrm);
        free(col);
        vx_error(c, VX_OUT_OF_MEMORY, fn, "default arrays for %d vertices", count);
        return;
    }
    vx_tri_batch t = { mode, count, positions, normals ? normals : nrm, col ? col : colors };
    VXenum e = c->be->ops->draw_triangles ? c->be->ops->draw_triangles(c->be, &c->s, &t)
                                          : VX_INVALID_OPERATION;
    free(nrm);
    free(col);
    if (!c->be->ops->draw_triangles)
        vx_missing(c, fn, "draw_triangles");
    else if (e != VX_NO_ERROR)
        vx_backend_error(c, e, fn);
}

void vxReadPixels(VXint x, VXint y, VXsizei w, VXsizei h, VXenum format, VXenum type, void *out)
{
    static const char fn[] = "vxReadPixels";
    struct vx_context *c = vx_cur;
    bool done = false;
    if (c) {
        if (format != VX_RGBA && format != VX_DEPTH_COMPONENT)
            vx_error(c, VX_INVALID_ENUM, fn, "format 0x%x", format);
        else if (type != VX_UNSIGNED_BYTE && type != VX_FLOAT)
            vx_error(c, VX_INVALID_ENUM, fn, "type 0x%x", type);
        else if (format == VX_DEPTH_COMPONENT && type != VX_FLOAT)
            vx_error(c, VX_INVALID_OPERATION, fn, "depth is read as VX_FLOAT only");
        else if (w < 0 || h < 0)
            vx_error(c, VX_INVALID_VALUE, fn, "size %dx%d negative", w, h);
        else if (x < 0 || y < 0 || (int64_t)x + w > c->s.width || (int64_t)y + h > c->s.height)
            vx_error(c, VX_INVALID_OPERATION, fn, "rectangle (%d,%d) %dx%d outside the %dx%d drawable",
                     x, y, w, h, c->s.width, c->s.height);
        else if (w > 0 && h > 0 && !out)
            vx_error(c, VX_INVALID_VALUE, fn, "NULL output");
        else if (c->caps.timing_only)
            vx_error(c, VX_INVALID_OPERATION, fn, "timing-only context (VX_TIMING_ONLY, setting"
                     " run.image=false): no image is computed; the output is left untouched");
        else if (w > 0 && h > 0) {
            if (!c->be->ops->read_pixels)
                vx_missing(c, fn, "read_pixels");
            else {
                VXenum e = c->be->ops->read_pixels(c->be, x, y, w, h, format, type, out);
                if (e != VX_NO_ERROR)
                    vx_backend_error(c, e, fn);
                else
                    done = true;
            }
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = x; a.i[1] = y; a.i[2] = w; a.i[3] = h;
        a.i[4] = format; a.i[5] = type; a.i[6] = out != NULL; a.i[7] = done;
        size_t per = format == VX_DEPTH_COMPONENT ? sizeof(float)
                                                  : (type == VX_FLOAT ? 4 * sizeof(float) : 4);
        vx_capture_blob bl = { done ? out : NULL, done ? (size_t)w * (size_t)h * per : 0 };
        vx_rec(VX_OP_READ_PIXELS, &a, &bl, 1);
    }
}
