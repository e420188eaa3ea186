/*
** api/vx_transform.c -- matrices and the viewport, sampling, interpolation and
** ordering, and the fragment operations (docs/api.md sections 8-12).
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

/* ---- 8. projection ---- */

static double *top_matrix(struct vx_context *c)
{
    return c->matrix_mode == VX_MODELVIEW ? c->s.modelview : c->s.projection;
}

/* Commits m as the current matrix unless it has overflowed to Inf/NaN. */
static void commit_matrix(struct vx_context *c, const char *fn, const double m[16])
{
    if (!vx_finite_n(m, 16)) {
        vx_error(c, VX_INVALID_VALUE, fn, "resulting matrix is not finite");
        return;
    }
    memcpy(top_matrix(c), m, 16 * sizeof(double));
}

void vxMatrixMode(VXenum mode)
{
    if (vx_capture)
        vx_rec_i(VX_OP_MATRIX_MODE, mode, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_MODELVIEW && mode != VX_PROJECTION) {
        vx_error(c, VX_INVALID_ENUM, "vxMatrixMode", "mode 0x%x", mode);
        return;
    }
    c->matrix_mode = mode;
}

void vxLoadIdentity(void)
{
    if (vx_capture)
        vx_rec_i(VX_OP_LOAD_IDENTITY, 0, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    vx_mat_identity(top_matrix(c));
}

static void load_mult(vx_opcode op, const char *fn, const VXdouble *m, bool mult)
{
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = m != NULL;
        if (m)
            memcpy(a.d, m, 16 * sizeof(double));
        vx_rec(op, &a, NULL, 0);
    }
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!m) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL matrix");
        return;
    }
    if (!vx_finite_n(m, 16)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite element");
        return;
    }
    double r[16];
    if (mult)
        vx_mat_mul(r, top_matrix(c), m);
    else
        memcpy(r, m, sizeof r);
    commit_matrix(c, fn, r);
}

void vxLoadMatrixd(const VXdouble *m)
{
    load_mult(VX_OP_LOAD_MATRIXD, "vxLoadMatrixd", m, false);
}

void vxMultMatrixd(const VXdouble *m)
{
    load_mult(VX_OP_MULT_MATRIXD, "vxMultMatrixd", m, true);
}

void vxPushMatrix(void)
{
    if (vx_capture)
        vx_rec_i(VX_OP_PUSH_MATRIX, 0, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int w = c->matrix_mode == VX_MODELVIEW ? 0 : 1;
    if (c->depth[w] >= VX_STACK_DEPTH) {
        vx_error(c, VX_STACK_OVERFLOW, "vxPushMatrix", "%s stack already holds %d matrices",
                 w == 0 ? "modelview" : "projection", VX_STACK_DEPTH);
        return;
    }
    memcpy(c->stack[w][c->depth[w] - 1], top_matrix(c), 16 * sizeof(double));
    c->depth[w]++;
}

void vxPopMatrix(void)
{
    if (vx_capture)
        vx_rec_i(VX_OP_POP_MATRIX, 0, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int w = c->matrix_mode == VX_MODELVIEW ? 0 : 1;
    if (c->depth[w] <= 1) {
        vx_error(c, VX_STACK_UNDERFLOW, "vxPopMatrix", "%s stack holds only its top",
                 w == 0 ? "modelview" : "projection");
        return;
    }
    c->depth[w]--;
    memcpy(top_matrix(c), c->stack[w][c->depth[w] - 1], 16 * sizeof(double));
}

/* Translate, rotate, scale, ortho, frustum: finite arguments, finite result. */
static struct vx_context *xform_begin(vx_opcode op, const char *fn, const double *v, int n,
                                      double out[16])
{
    if (vx_capture)
        vx_rec_d(op, 0, v, n);
    struct vx_context *c = vx_cur;
    if (!c)
        return NULL;
    if (!vx_finite_n(v, n)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite argument");
        return NULL;
    }
    memcpy(out, top_matrix(c), 16 * sizeof(double));
    return c;
}

void vxTranslated(VXdouble x, VXdouble y, VXdouble z)
{
    double v[3] = { x, y, z }, m[16];
    struct vx_context *c = xform_begin(VX_OP_TRANSLATED, "vxTranslated", v, 3, m);
    if (!c)
        return;
    vx_mat_translate(m, x, y, z);
    commit_matrix(c, "vxTranslated", m);
}

void vxRotated(VXdouble angle_deg, VXdouble x, VXdouble y, VXdouble z)
{
    double v[4] = { angle_deg, x, y, z }, m[16];
    struct vx_context *c = xform_begin(VX_OP_ROTATED, "vxRotated", v, 4, m);
    if (!c)
        return;
    vx_mat_rotate(m, angle_deg, x, y, z);
    commit_matrix(c, "vxRotated", m);
}

void vxScaled(VXdouble x, VXdouble y, VXdouble z)
{
    double v[3] = { x, y, z }, m[16];
    struct vx_context *c = xform_begin(VX_OP_SCALED, "vxScaled", v, 3, m);
    if (!c)
        return;
    vx_mat_scale(m, x, y, z);
    commit_matrix(c, "vxScaled", m);
}

void vxOrtho(VXdouble l, VXdouble r, VXdouble b, VXdouble t, VXdouble n, VXdouble f)
{
    double v[6] = { l, r, b, t, n, f }, m[16];
    struct vx_context *c = xform_begin(VX_OP_ORTHO, "vxOrtho", v, 6, m);
    if (!c)
        return;
    if (!vx_mat_ortho(m, l, r, b, t, n, f)) {
        vx_error(c, VX_INVALID_VALUE, "vxOrtho", "l == r, b == t or n == f");
        return;
    }
    commit_matrix(c, "vxOrtho", m);
}

void vxFrustum(VXdouble l, VXdouble r, VXdouble b, VXdouble t, VXdouble n, VXdouble f)
{
    double v[6] = { l, r, b, t, n, f }, m[16];
    struct vx_context *c = xform_begin(VX_OP_FRUSTUM, "vxFrustum", v, 6, m);
    if (!c)
        return;
    if (!vx_mat_frustum(m, l, r, b, t, n, f)) {
        vx_error(c, VX_INVALID_VALUE, "vxFrustum", "need n > 0, f > 0, n != f, l != r, b != t");
        return;
    }
    commit_matrix(c, "vxFrustum", m);
}

void vxViewport(VXint x, VXint y, VXsizei w, VXsizei h)
{
    if (vx_capture)
        vx_rec_i(VX_OP_VIEWPORT, x, y, w, h);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (w < 0 || h < 0) {
        vx_error(c, VX_INVALID_VALUE, "vxViewport", "size %dx%d negative", w, h);
        return;
    }
    /* Sizes clamp silently to the machine's maximum, as OpenGL. */
    if (w > c->caps.max_viewport[0])
        w = c->caps.max_viewport[0];
    if (h > c->caps.max_viewport[1])
        h = c->caps.max_viewport[1];
    /* One rule for every machine: the board's geometry path addresses corners in
    ** this range, so the API refuses what a machine could not draw. */
    if (x < -VX_VIEWPORT_ORIGIN_RANGE || x > VX_VIEWPORT_ORIGIN_RANGE ||
        y < -VX_VIEWPORT_ORIGIN_RANGE || y > VX_VIEWPORT_ORIGIN_RANGE) {
        vx_error(c, VX_INVALID_VALUE, "vxViewport", "corner (%d,%d) outside [-%d, %d]", x, y,
                 VX_VIEWPORT_ORIGIN_RANGE, VX_VIEWPORT_ORIGIN_RANGE);
        return;
    }
    c->s.viewport[0] = x;
    c->s.viewport[1] = y;
    c->s.viewport[2] = w;
    c->s.viewport[3] = h;
}

void vxDepthRange(VXdouble n, VXdouble f)
{
    double v[2] = { n, f };
    if (vx_capture)
        vx_rec_d(VX_OP_DEPTH_RANGE, 0, v, 2);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!vx_finite_n(v, 2)) {
        vx_error(c, VX_INVALID_VALUE, "vxDepthRange", "non-finite argument");
        return;
    }
    c->s.depth_range[0] = vx_clamp01(n);
    c->s.depth_range[1] = vx_clamp01(f);
}

/* ---- 9-11. sampling, interpolation, ordering ---- */

void vxSampleDistance(VXdouble d)
{
    if (vx_capture)
        vx_rec_d(VX_OP_SAMPLE_DISTANCE, 0, &d, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!isfinite(d) || d <= 0.0) {
        vx_error(c, VX_INVALID_VALUE, "vxSampleDistance", "distance %g must be finite and > 0", d);
        return;
    }
    c->s.sample_distance = d;
}

void vxInterpolation(VXenum mode)
{
    if (vx_capture)
        vx_rec_i(VX_OP_INTERPOLATION, mode, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_NEAREST && mode != VX_TRILINEAR) {
        vx_error(c, VX_INVALID_ENUM, "vxInterpolation", "mode 0x%x", mode);
        return;
    }
    c->s.interpolation = mode;
}

void vxOrdering(VXenum order)
{
    if (vx_capture)
        vx_rec_i(VX_OP_ORDERING, order, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (order != VX_FRONT_TO_BACK && order != VX_BACK_TO_FRONT) {
        vx_error(c, VX_INVALID_ENUM, "vxOrdering", "order 0x%x", order);
        return;
    }
    c->s.ordering = order;
}

void vxOrderingf(VXenum pname, VXdouble value)
{
    if (vx_capture)
        vx_rec_d(VX_OP_ORDERINGF, pname, &value, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (pname != VX_TERMINATION_THRESHOLD) {
        vx_error(c, VX_INVALID_ENUM, "vxOrderingf", "pname 0x%x", pname);
        return;
    }
    if (!(value >= 0.0 && value <= 1.0)) {
        vx_error(c, VX_INVALID_VALUE, "vxOrderingf", "threshold %g outside [0,1]", value);
        return;
    }
    c->s.termination_threshold = value;
}

/* ---- 12. fragment operations ---- */

static bool is_func(VXenum f)
{
    return f >= VX_NEVER && f <= VX_ALWAYS;
}

static bool is_factor(VXenum f)
{
    return f == VX_ZERO || f == VX_ONE || (f >= VX_SRC_COLOR && f <= VX_ONE_MINUS_DST_COLOR);
}

void vxDepthFunc(VXenum func)
{
    if (vx_capture)
        vx_rec_i(VX_OP_DEPTH_FUNC, func, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!is_func(func)) {
        vx_error(c, VX_INVALID_ENUM, "vxDepthFunc", "func 0x%x", func);
        return;
    }
    c->s.depth_func = func;
}

void vxDepthMask(VXboolean flag)
{
    if (vx_capture)
        vx_rec_i(VX_OP_DEPTH_MASK, flag, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    c->s.depth_mask = flag != 0;
}

void vxAlphaFunc(VXenum func, VXdouble ref)
{
    if (vx_capture)
        vx_rec_d(VX_OP_ALPHA_FUNC, func, &ref, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!is_func(func)) {
        vx_error(c, VX_INVALID_ENUM, "vxAlphaFunc", "func 0x%x", func);
        return;
    }
    if (!isfinite(ref)) {
        vx_error(c, VX_INVALID_VALUE, "vxAlphaFunc", "reference %g not finite", ref);
        return;
    }
    c->s.alpha_func = func;
    c->s.alpha_ref = vx_clamp01(ref);
}

void vxBlendFunc(VXenum sfactor, VXenum dfactor)
{
    if (vx_capture)
        vx_rec_i(VX_OP_BLEND_FUNC, sfactor, dfactor, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!is_factor(sfactor) || !is_factor(dfactor)) {
        vx_error(c, VX_INVALID_ENUM, "vxBlendFunc", "factors 0x%x, 0x%x", sfactor, dfactor);
        return;
    }
    c->s.blend_src = sfactor;
    c->s.blend_dst = dfactor;
}

void vxBlendEquation(VXenum mode)
{
    if (vx_capture)
        vx_rec_i(VX_OP_BLEND_EQUATION, mode, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_FUNC_ADD && mode != VX_MIN && mode != VX_MAX && mode != VX_FUNC_SUBTRACT &&
        mode != VX_FUNC_REVERSE_SUBTRACT) {
        vx_error(c, VX_INVALID_ENUM, "vxBlendEquation", "mode 0x%x", mode);
        return;
    }
    c->s.blend_equation = mode;
}

void vxColorMask(VXboolean r, VXboolean g, VXboolean b, VXboolean a)
{
    if (vx_capture)
        vx_rec_i(VX_OP_COLOR_MASK, r, g, b, a);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    c->s.color_mask[0] = r != 0;
    c->s.color_mask[1] = g != 0;
    c->s.color_mask[2] = b != 0;
    c->s.color_mask[3] = a != 0;
}
