/*
** api/vx_shading.c -- lights, the light model and materials (docs/api.md section 7).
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

/* ---- 7. lighting ---- */

/* Values a light pname takes: 4, 1, or 0 for an unknown pname. */
int vx_light_pname_count(VXenum pname)
{
    switch (pname) {
    case VX_AMBIENT: case VX_DIFFUSE: case VX_SPECULAR: case VX_POSITION:
        return 4;
    case VX_CONSTANT_ATTENUATION: case VX_LINEAR_ATTENUATION: case VX_QUADRATIC_ATTENUATION:
        return 1;
    default:
        return 0;
    }
}

static void rec_fv(vx_opcode op, int64_t i0, int64_t i1, int with_i1, const float *p, int n)
{
    vx_capture_args a = vx_args();
    int k = 0;
    a.i[k++] = i0;
    if (with_i1)
        a.i[k++] = i1;
    a.i[k++] = p != NULL;
    a.i[k] = p ? n : 0;
    if (p)
        for (int q = 0; q < n; q++)
            a.d[q] = p[q];
    vx_rec(op, &a, NULL, 0);
}

static void set_light(const char *fn, VXenum light, VXenum pname, const float *params, int given)
{
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    VXenum err = VX_NO_ERROR;
    int l = vx_light_index(light, &err);
    if (l < 0) {
        vx_error(c, err, fn, "light 0x%x", light);
        return;
    }
    int n = vx_light_pname_count(pname);
    if (n == 0 || (given == 1 && n != 1)) {
        vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        return;
    }
    if (!params) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        return;
    }
    if (!vx_finite_f(params, n)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite parameter");
        return;
    }
    vx_light *L = &c->s.light[l];
    double v[4];
    for (int k = 0; k < n; k++)
        v[k] = params[k];
    switch (pname) {
    case VX_AMBIENT:  memcpy(L->ambient, v, sizeof v); break;
    case VX_DIFFUSE:  memcpy(L->diffuse, v, sizeof v); break;
    case VX_SPECULAR: memcpy(L->specular, v, sizeof v); break;
    case VX_POSITION: {
        double e[4];
        vx_mat_apply(c->s.modelview, v, e);
        if (!vx_finite_n(e, 4)) {
            vx_error(c, VX_INVALID_VALUE, fn, "position not finite in eye coordinates");
            return;
        }
        memcpy(L->position, e, sizeof e);
        break;
    }
    default: {
        if (v[0] < 0.0) {
            vx_error(c, VX_INVALID_VALUE, fn, "attenuation %g < 0", v[0]);
            return;
        }
        int k = pname == VX_CONSTANT_ATTENUATION ? 0 : pname == VX_LINEAR_ATTENUATION ? 1 : 2;
        L->attenuation[k] = v[0];
        break;
    }
    }
}

void vxLightfv(VXenum light, VXenum pname, const VXfloat *params)
{
    if (vx_capture)
        rec_fv(VX_OP_LIGHTFV, light, pname, 1, params, vx_light_pname_count(pname));
    set_light("vxLightfv", light, pname, params, 4);
}

void vxLightf(VXenum light, VXenum pname, VXfloat param)
{
    if (vx_capture) {
        double d = param;
        vx_capture_args a = vx_args();
        a.i[0] = light;
        a.i[1] = pname;
        a.d[0] = d;
        vx_rec(VX_OP_LIGHTF, &a, NULL, 0);
    }
    set_light("vxLightf", light, pname, &param, 1);
}

static int light_model_count(VXenum pname)
{
    switch (pname) {
    case VX_LIGHT_MODEL_AMBIENT: return 4;
    case VX_LIGHT_MODEL_LOCAL_VIEWER: case VX_LIGHT_MODEL_TWO_SIDE: return 1;
    default: return 0;
    }
}

void vxLightModelfv(VXenum pname, const VXfloat *params)
{
    static const char fn[] = "vxLightModelfv";
    if (vx_capture)
        rec_fv(VX_OP_LIGHT_MODELFV, pname, 0, 0, params, light_model_count(pname));
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int n = light_model_count(pname);
    if (n == 0) {
        vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        return;
    }
    if (!params) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        return;
    }
    if (!vx_finite_f(params, n)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite parameter");
        return;
    }
    if (pname == VX_LIGHT_MODEL_AMBIENT)
        for (int k = 0; k < 4; k++)
            c->s.light_model_ambient[k] = params[k];
    else if (pname == VX_LIGHT_MODEL_LOCAL_VIEWER)
        c->s.local_viewer = params[0] != 0.0f;
    else
        c->s.two_side = params[0] != 0.0f;
}

void vxLightModeli(VXenum pname, VXint param)
{
    if (vx_capture)
        vx_rec_i(VX_OP_LIGHT_MODELI, pname, param, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (pname == VX_LIGHT_MODEL_LOCAL_VIEWER)
        c->s.local_viewer = param != 0;
    else if (pname == VX_LIGHT_MODEL_TWO_SIDE)
        c->s.two_side = param != 0;
    else
        vx_error(c, VX_INVALID_ENUM, "vxLightModeli", "pname 0x%x", pname);
}

int vx_material_count(VXenum pname)
{
    switch (pname) {
    case VX_SPECULAR: case VX_EMISSION: return 4;
    case VX_SHININESS: return 1;
    default: return 0;
    }
}

static void set_material(const char *fn, VXenum pname, const float *params, int given)
{
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int n = vx_material_count(pname);
    if (n == 0 || (given == 1 && n != 1)) {
        vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        return;
    }
    if (!params) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        return;
    }
    if (!vx_finite_f(params, n)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite parameter");
        return;
    }
    if (pname == VX_SHININESS) {
        if (params[0] < 0.0f || params[0] > 128.0f) {
            vx_error(c, VX_INVALID_VALUE, fn, "shininess %g outside [0,128]", (double)params[0]);
            return;
        }
        c->s.mat_shininess = params[0];
        return;
    }
    double *dst = pname == VX_SPECULAR ? c->s.mat_specular : c->s.mat_emission;
    for (int k = 0; k < 4; k++)
        dst[k] = params[k];
}

void vxMaterialfv(VXenum pname, const VXfloat *params)
{
    if (vx_capture)
        rec_fv(VX_OP_MATERIALFV, pname, 0, 0, params, vx_material_count(pname));
    set_material("vxMaterialfv", pname, params, 4);
}

void vxMaterialf(VXenum pname, VXfloat param)
{
    if (vx_capture) {
        double d = param;
        vx_rec_d(VX_OP_MATERIALF, pname, &d, 1);
    }
    set_material("vxMaterialf", pname, &param, 1);
}
