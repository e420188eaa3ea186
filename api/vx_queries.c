/*
** api/vx_queries.c -- vxGet*: every attribute query (docs/api.md section 13).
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

/* ---- 13. attribute queries ---- */

enum vx_qkind { VX_Q_INT, VX_Q_BOOL, VX_Q_DOUBLE, VX_Q_COLOR };

static const VXenum vx_formats[6] = {
    VX_INTENSITY8, VX_INTENSITY12, VX_INTENSITY16,
    VX_INTENSITY8_INDEX8, VX_INTENSITY12_INDEX8, VX_INTENSITY16_INDEX8
};

/* Any state as doubles (exact for every int and enum), with its kind for the
** OpenGL conversions; returns the count, 0 for an unknown pname. */
static int vx_query(struct vx_context *c, VXenum pname, double v[16], int *kind)
{
    const vx_state *s = &c->s;
    VXenum err;
    bool *flag = vx_cap_flag(c, pname, &err);
    if (flag || pname == VX_TIMING_ONLY) {
        *kind = VX_Q_BOOL;
        v[0] = flag ? *flag : c->caps.timing_only;
        return 1;
    }
    *kind = VX_Q_INT;
    vx_block_geom g;
    bool vol = vx_block_geom_init(&g, s->nx, s->ny, s->nz, s->block);
    switch (pname) {
    case VX_BLOCK_SIZE:         v[0] = c->caps.block; return 1;
    case VX_LUT_SIZE:           v[0] = c->caps.lut_size; return 1;
    case VX_MAX_VOLUME_SIZE:    v[0] = c->caps.max_volume_dim; return 1;
    case VX_MAX_VOLUME_VOXELS:  v[0] = (double)c->caps.max_volume_voxels; return 1;
    case VX_NUM_VOXEL_FORMATS:  v[0] = 6; return 1;
    case VX_VOXEL_FORMATS:
        for (int k = 0; k < 6; k++)
            v[k] = vx_formats[k];
        return 6;
    case VX_MAX_LIGHTS:         v[0] = VX_NUM_LIGHTS; return 1;
    case VX_MAX_VIEWPORT_DIMS:  v[0] = c->caps.max_viewport[0]; v[1] = c->caps.max_viewport[1]; return 2;
    case VX_MAX_MODELVIEW_STACK_DEPTH:
    case VX_MAX_PROJECTION_STACK_DEPTH: v[0] = VX_STACK_DEPTH; return 1;
    case VX_VOLUME_SIZE:        v[0] = s->nx; v[1] = s->ny; v[2] = s->nz; return 3;
    case VX_VOLUME_FORMAT:      v[0] = s->format; return 1;
    case VX_CLASSIFY_FIELD_INTENSITY:
    case VX_CLASSIFY_FIELD_GRADIENT:
    case VX_CLASSIFY_FIELD_INDEX: {
        int f = (int)(pname - VX_CLASSIFY_FIELD_INTENSITY);
        v[0] = s->field[f].width;
        v[1] = s->field[f].shift;
        return 2;
    }
    case VX_INTERPOLATION:      v[0] = s->interpolation; return 1;
    case VX_ORDERING:           v[0] = s->ordering; return 1;
    case VX_NUM_BLOCKS:         v[0] = vol ? g.count : 0; return 1;
    case VX_BLOCK_GRID:
        v[0] = vol ? g.nbx : 0; v[1] = vol ? g.nby : 0; v[2] = vol ? g.nbz : 0;
        return 3;
    case VX_MATRIX_MODE:        v[0] = c->matrix_mode; return 1;
    case VX_MODELVIEW_STACK_DEPTH:  v[0] = c->depth[0]; return 1;
    case VX_PROJECTION_STACK_DEPTH: v[0] = c->depth[1]; return 1;
    case VX_VIEWPORT:
        for (int k = 0; k < 4; k++)
            v[k] = s->viewport[k];
        return 4;
    case VX_DEPTH_FUNC:         v[0] = s->depth_func; return 1;
    case VX_ALPHA_TEST_FUNC:    v[0] = s->alpha_func; return 1;
    case VX_BLEND_SRC:          v[0] = s->blend_src; return 1;
    case VX_BLEND_DST:          v[0] = s->blend_dst; return 1;
    case VX_BLEND_EQUATION:     v[0] = s->blend_equation; return 1;
    case VX_SHADE_MODEL:        v[0] = s->shade_model; return 1;
    case VX_DRAWABLE_SIZE:      v[0] = s->width; v[1] = s->height; return 2;
    default: break;
    }
    *kind = VX_Q_BOOL;
    switch (pname) {
    case VX_DEPTH_WRITEMASK:    v[0] = s->depth_mask; return 1;
    case VX_COLOR_WRITEMASK:
        for (int k = 0; k < 4; k++)
            v[k] = s->color_mask[k];
        return 4;
    case VX_LIGHT_MODEL_LOCAL_VIEWER: v[0] = s->local_viewer; return 1;
    case VX_LIGHT_MODEL_TWO_SIDE:     v[0] = s->two_side; return 1;
    default: break;
    }
    *kind = VX_Q_DOUBLE;
    switch (pname) {
    case VX_VOLUME_SPACING:     memcpy(v, s->spacing, 3 * sizeof(double)); return 3;
    case VX_GRADIENT_MAGNITUDE_SCALE: v[0] = s->gradient_scale; return 1;
    case VX_GRADIENT_EPSILON:   v[0] = s->gradient_epsilon; return 1;
    case VX_LUT_REFERENCE_DISTANCE: v[0] = s->lut_ref_distance; return 1;
    case VX_SAMPLE_DISTANCE:    v[0] = s->sample_distance; return 1;
    case VX_TERMINATION_THRESHOLD: v[0] = s->termination_threshold; return 1;
    case VX_MODELVIEW_MATRIX:   memcpy(v, s->modelview, 16 * sizeof(double)); return 16;
    case VX_PROJECTION_MATRIX:  memcpy(v, s->projection, 16 * sizeof(double)); return 16;
    default: break;
    }
    *kind = VX_Q_COLOR;
    switch (pname) {
    case VX_DEPTH_RANGE:        memcpy(v, s->depth_range, 2 * sizeof(double)); return 2;
    case VX_ALPHA_TEST_REF:     v[0] = s->alpha_ref; return 1;
    case VX_COLOR_CLEAR_VALUE:  memcpy(v, s->clear_color, 4 * sizeof(double)); return 4;
    case VX_DEPTH_CLEAR_VALUE:  v[0] = s->clear_depth; return 1;
    case VX_LIGHT_MODEL_AMBIENT: memcpy(v, s->light_model_ambient, 4 * sizeof(double)); return 4;
    default: break;
    }
    return 0;
}

/* OpenGL's conversion to integers: round to nearest, saturating; colour and
** depth values map [-1,1] linearly onto [-INT_MAX, INT_MAX]. */
static VXint to_int(double v, int kind)
{
    if (kind == VX_Q_COLOR) {
        double x = v < -1.0 ? -1.0 : v > 1.0 ? 1.0 : v;
        return (VXint)floor(x * (double)INT_MAX + 0.5);
    }
    double r = floor(v + 0.5);
    if (r >= (double)INT_MAX)
        return INT_MAX;
    if (r <= (double)INT_MIN)
        return INT_MIN;
    return (VXint)r;
}

enum { VX_GET_INT, VX_GET_DOUBLE, VX_GET_BOOL };

static void vx_get(vx_opcode op, const char *fn, VXenum pname, void *params, int as)
{
    struct vx_context *c = vx_cur;
    double v[16];
    int kind = 0, n = 0;
    if (c) {
        n = vx_query(c, pname, v, &kind);
        VXenum lerr = VX_INVALID_ENUM;
        if (n == 0 && vx_light_index(pname, &lerr) < 0 && lerr == VX_INVALID_VALUE)
            vx_error(c, VX_INVALID_VALUE, fn, "light 0x%x", pname);
        else if (n == 0)
            vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        else if (!params) {
            vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
            n = 0;
        } else {
            for (int k = 0; k < n; k++) {
                if (as == VX_GET_INT)
                    ((VXint *)params)[k] = to_int(v[k], kind);
                else if (as == VX_GET_DOUBLE)
                    ((VXdouble *)params)[k] = v[k];
                else
                    ((VXboolean *)params)[k] = v[k] != 0.0 ? VX_TRUE : VX_FALSE;
            }
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = pname;
        a.i[1] = params != NULL;
        a.i[2] = n;
        for (int k = 0; k < n; k++) {
            if (as == VX_GET_INT)
                a.d[k] = ((VXint *)params)[k];
            else if (as == VX_GET_DOUBLE)
                a.d[k] = ((VXdouble *)params)[k];
            else
                a.d[k] = ((VXboolean *)params)[k];
        }
        vx_rec(op, &a, NULL, 0);
    }
}

void vxGetIntegerv(VXenum pname, VXint *params)
{
    vx_get(VX_OP_GET_INTEGERV, "vxGetIntegerv", pname, params, VX_GET_INT);
}

void vxGetDoublev(VXenum pname, VXdouble *params)
{
    vx_get(VX_OP_GET_DOUBLEV, "vxGetDoublev", pname, params, VX_GET_DOUBLE);
}

void vxGetBooleanv(VXenum pname, VXboolean *params)
{
    vx_get(VX_OP_GET_BOOLEANV, "vxGetBooleanv", pname, params, VX_GET_BOOL);
}

void vxGetLightfv(VXenum light, VXenum pname, VXfloat *params)
{
    static const char fn[] = "vxGetLightfv";
    struct vx_context *c = vx_cur;
    int n = 0;
    if (c) {
        VXenum err = VX_NO_ERROR;
        int l = vx_light_index(light, &err);
        int cnt = vx_light_pname_count(pname);
        if (l < 0)
            vx_error(c, err, fn, "light 0x%x", light);
        else if (cnt == 0)
            vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        else if (!params)
            vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        else {
            const vx_light *L = &c->s.light[l];
            const double *src;
            switch (pname) {
            case VX_AMBIENT:  src = L->ambient; break;
            case VX_DIFFUSE:  src = L->diffuse; break;
            case VX_SPECULAR: src = L->specular; break;
            case VX_POSITION: src = L->position; break;
            case VX_CONSTANT_ATTENUATION: src = &L->attenuation[0]; break;
            case VX_LINEAR_ATTENUATION:   src = &L->attenuation[1]; break;
            default:          src = &L->attenuation[2]; break;
            }
            for (int k = 0; k < cnt; k++)
                params[k] = (float)src[k];
            n = cnt;
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = light; a.i[1] = pname; a.i[2] = params != NULL; a.i[3] = n;
        for (int k = 0; k < n; k++)
            a.d[k] = params[k];
        vx_rec(VX_OP_GET_LIGHTFV, &a, NULL, 0);
    }
}

void vxGetMaterialfv(VXenum pname, VXfloat *params)
{
    static const char fn[] = "vxGetMaterialfv";
    struct vx_context *c = vx_cur;
    int n = 0;
    if (c) {
        int cnt = vx_material_count(pname);
        if (cnt == 0)
            vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        else if (!params)
            vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        else {
            const double *src = pname == VX_SPECULAR ? c->s.mat_specular
                              : pname == VX_EMISSION ? c->s.mat_emission : &c->s.mat_shininess;
            for (int k = 0; k < cnt; k++)
                params[k] = (float)src[k];
            n = cnt;
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = pname; a.i[1] = params != NULL; a.i[2] = n;
        for (int k = 0; k < n; k++)
            a.d[k] = params[k];
        vx_rec(VX_OP_GET_MATERIALFV, &a, NULL, 0);
    }
}

void vxGetLookupTable(VXsizei n, VXfloat *rgba)
{
    static const char fn[] = "vxGetLookupTable";
    struct vx_context *c = vx_cur;
    bool done = false;
    if (c) {
        if (n < 0 || n > c->s.lut_size)
            vx_error(c, VX_INVALID_VALUE, fn, "n %d outside 0..%d", n, c->s.lut_size);
        else if (n > 0 && !rgba)
            vx_error(c, VX_INVALID_VALUE, fn, "NULL output");
        else if (n > 0) {
            memcpy(rgba, c->s.lut, (size_t)n * 4 * sizeof(float));
            done = true;
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = n; a.i[1] = rgba != NULL; a.i[2] = done;
        vx_capture_blob bl = { done ? rgba : NULL, done ? (size_t)n * 4 * sizeof(float) : 0 };
        vx_rec(VX_OP_GET_LOOKUP_TABLE, &a, &bl, 1);
    }
}
