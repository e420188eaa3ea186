/*
** tests/test_api_misuse.c -- every documented misuse of the API, table driven.
** Each case: a fresh reference context (8x8, block edge 4, a cleared frame
** buffer), an optional setup that must raise no error, then the misuse. Checked:
** the documented error code, that it is sticky until read and then cleared, and
** that nothing changed: the whole vx_state (memcmp), the LUT, matrix stacks and
** mode, and the frame buffer (colour and depth).
*/
#include <limits.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "api/vx_blocks.h"

#define W 8
#define H 8
#define N 8
#define BLK 4

static const char *const k_settings[] = { "reference.block=4", NULL };

/* Volume data shared by the draw cases: raw and compressed sets of an 8^3 volume. */
static VXUblocks g_raw, g_comp;
static uint8_t g_bad[512];          /* a scratch compressed stream for malformed cases */
static const void *g_ptrs[64];
static VXenum g_acts[64];
static VXsizei g_sizes[64];

static void copy_set(const VXUblocks *b)
{
    for (int i = 0; i < b->count; i++) {
        g_ptrs[i] = b->blocks[i];
        g_acts[i] = b->actions[i];
        g_sizes[i] = b->sizes[i];
    }
}

static void setup_volume(void)
{
    vxVolumeSize(N, N, N);
    vxOrtho(0, N - 1, 0, N - 1, -20, 20);
}

static void draw_set(void)
{
    vxDrawVolume(g_raw.count, g_ptrs, g_acts, g_sizes);
}

/* ---- setups ---- */
static void su_volume(void) { setup_volume(); copy_set(&g_raw); }
static void su_volume_comp(void) { setup_volume(); copy_set(&g_comp); }
static void su_tiny_distance(void) { su_volume(); vxSampleDistance(1e-9); }
static void su_push31(void) { for (int i = 0; i < 31; i++) vxPushMatrix(); }
static void su_projection(void) { vxMatrixMode(VX_PROJECTION); }
static void su_push31_proj(void) { vxMatrixMode(VX_PROJECTION); su_push31(); }
static void su_big_matrix(void) { vxScaled(1e200, 1e200, 1e200); }
static void su_index_field(void)
{
    su_volume();
    vxClassifyField(VX_INTENSITY, 8, 0);
    vxClassifyField(VX_INDEX, 4, 8);
}

/* ---- misuses ---- */
static void m_enable_bad(void) { vxEnable(0x1234); }
static void m_disable_bad(void) { vxDisable(0x1234); }
static void m_enable_light8(void) { vxEnable(VX_LIGHT0 + 8); }
static void m_isenabled_bad(void) { assert_int_equal(vxIsEnabled(0x1234), VX_FALSE); }
static void m_getstring_bad(void) { assert_null(vxGetString(0x1234)); }

static void m_volsize_neg(void) { vxVolumeSize(-1, 4, 4); }
static void m_volsize_big(void) { vxVolumeSize(4, 4, 4097); }
static void m_volsize_voxels(void) { vxVolumeSize(4096, 4096, 4096); }
static void m_spacing_zero(void) { vxVolumeSpacing(0, 1, 1); }
static void m_spacing_nan(void) { vxVolumeSpacing(NAN, 1, 1); }
static void m_spacing_inf(void) { vxVolumeSpacing(1, INFINITY, 1); }
static void m_spacing_neg(void) { vxVolumeSpacing(1, 1, -2); }
static void m_format_bad(void) { vxVolumeFormat(0x1234); }

static void m_draw_novolume(void) { copy_set(&g_raw); draw_set(); }
static void m_draw_neg(void) { vxDrawVolume(-1, g_ptrs, g_acts, g_sizes); }
static void m_draw_too_many_samples(void) { draw_set(); }
static void m_draw_count(void) { vxDrawVolume(g_raw.count - 1, g_ptrs, g_acts, g_sizes); }
static void m_draw_nullblocks(void) { vxDrawVolume(g_raw.count, NULL, g_acts, g_sizes); }
static void m_draw_nullactions(void) { vxDrawVolume(g_raw.count, g_ptrs, NULL, g_sizes); }
static void m_draw_badaction(void) { g_acts[5] = 0x1234; draw_set(); }
static void m_draw_nullptr(void) { g_ptrs[2] = NULL; draw_set(); }
static void m_draw_nullptr_comp(void) { g_ptrs[2] = NULL; draw_set(); }
static void m_draw_comp_nosizes(void) { vxDrawVolume(g_comp.count, g_ptrs, g_acts, NULL); }
static void m_draw_small_size(void) { g_sizes[1] = g_sizes[1] - 1; draw_set(); }
static void m_draw_neg_size(void) { g_sizes[4] = -3; draw_set(); }
static void m_draw_index_width(void) { draw_set(); }

/* Malformed compressed block 3, the other blocks valid: nothing may be drawn. */
static void m_draw_truncated(void)
{
    memcpy(g_bad, g_comp.blocks[3], (size_t)g_comp.sizes[3]);
    g_ptrs[3] = g_bad;
    g_sizes[3] = g_comp.sizes[3] - 1;
    draw_set();
}
static void m_draw_trailing(void)
{
    memcpy(g_bad, g_comp.blocks[3], (size_t)g_comp.sizes[3]);
    g_bad[g_comp.sizes[3]] = 0x00;
    g_ptrs[3] = g_bad;
    g_sizes[3] = g_comp.sizes[3] + 1;
    draw_set();
}
static void m_draw_runpast(void)
{
    g_bad[0] = 0x7f;                /* 128 zeros into a 64-voxel block */
    g_ptrs[3] = g_bad;
    g_sizes[3] = 1;
    draw_set();
}
static void m_draw_empty_stream(void)
{
    g_ptrs[3] = g_bad;
    g_sizes[3] = 0;
    draw_set();
}

static void m_grad_pname(void) { vxGradientf(0x1234, 1.0); }
static void m_grad_nan(void) { vxGradientf(VX_GRADIENT_MAGNITUDE_SCALE, NAN); }
static void m_grad_neg(void) { vxGradientf(VX_GRADIENT_EPSILON, -1.0); }

static void m_field_bad(void) { vxClassifyField(0x1234, 4, 0); }
static void m_field_wide(void) { vxClassifyField(VX_INTENSITY, 17, 0); }
static void m_field_shift(void) { vxClassifyField(VX_GRADIENT_MAGNITUDE, 8, 9); }
static void m_field_negw(void) { vxClassifyField(VX_INDEX, -1, 0); }
static void m_field_negs(void) { vxClassifyField(VX_INDEX, 1, -1); }

static float g_lut[8 * 4];
static void m_lut_big(void) { vxLookupTable(65537, VX_FLOAT, g_lut); }
static void m_lut_neg(void) { vxLookupTable(-1, VX_FLOAT, g_lut); }
static void m_lut_type(void) { vxLookupTable(8, VX_DOUBLE, g_lut); }
static void m_lut_range(void)
{
    for (int i = 0; i < 32; i++) g_lut[i] = 0.5f;
    g_lut[29] = 1.5f;
    vxLookupTable(8, VX_FLOAT, g_lut);
}
static void m_lut_nan(void)
{
    for (int i = 0; i < 32; i++) g_lut[i] = 0.5f;
    g_lut[3] = NAN;
    vxLookupTable(8, VX_FLOAT, g_lut);
}
static void m_lut_neg_value(void)
{
    for (int i = 0; i < 32; i++) g_lut[i] = 0.5f;
    g_lut[31] = -0.01f;
    vxLookupTable(8, VX_FLOAT, g_lut);
}
static void m_lut_null(void) { vxLookupTable(4, VX_UNSIGNED_BYTE, NULL); }
static void m_classifyf_pname(void) { vxClassifyf(0x1234, 1.0); }
static void m_classifyf_zero(void) { vxClassifyf(VX_LUT_REFERENCE_DISTANCE, 0.0); }
static void m_classifyf_inf(void) { vxClassifyf(VX_LUT_REFERENCE_DISTANCE, INFINITY); }

static const float k_v4[4] = { 0.1f, 0.2f, 0.3f, 1.0f };
static void m_light_index(void) { vxLightfv(VX_LIGHT0 + 8, VX_DIFFUSE, k_v4); }
static void m_light_enum(void) { vxLightfv(0x1234, VX_DIFFUSE, k_v4); }
static void m_light_pname(void) { vxLightfv(VX_LIGHT0, 0x1234, k_v4); }
static void m_light_null(void) { vxLightfv(VX_LIGHT0 + 1, VX_POSITION, NULL); }
static void m_light_nan(void) { float v[4] = { 0, NAN, 0, 1 }; vxLightfv(VX_LIGHT0, VX_SPECULAR, v); }
static void m_lightf_vector(void) { vxLightf(VX_LIGHT0, VX_AMBIENT, 1.0f); }
static void m_lightf_negatt(void) { vxLightf(VX_LIGHT0 + 2, VX_QUADRATIC_ATTENUATION, -0.5f); }
static void m_lightf_index(void) { vxLightf(VX_LIGHT0 + 100, VX_CONSTANT_ATTENUATION, 1.0f); }
static void m_lmodel_pname(void) { vxLightModelfv(0x1234, k_v4); }
static void m_lmodel_inf(void) { float v[4] = { 0, 0, INFINITY, 1 }; vxLightModelfv(VX_LIGHT_MODEL_AMBIENT, v); }
static void m_lmodel_null(void) { vxLightModelfv(VX_LIGHT_MODEL_AMBIENT, NULL); }
static void m_lmodeli_ambient(void) { vxLightModeli(VX_LIGHT_MODEL_AMBIENT, 1); }
static void m_shininess_big(void) { vxMaterialf(VX_SHININESS, 128.5f); }
static void m_shininess_neg(void) { vxMaterialf(VX_SHININESS, -1.0f); }
static void m_material_ambient(void) { vxMaterialfv(VX_AMBIENT, k_v4); }
static void m_materialf_vector(void) { vxMaterialf(VX_SPECULAR, 1.0f); }
static void m_material_nan(void) { float v[4] = { NAN, 0, 0, 1 }; vxMaterialfv(VX_EMISSION, v); }

static const double k_m16[16] = { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 };
static void m_matrixmode_bad(void) { vxMatrixMode(0x1234); }
static void m_pop_empty(void) { vxPopMatrix(); }
static void m_push_full(void) { vxPushMatrix(); }
static void m_loadmatrix_null(void) { vxLoadMatrixd(NULL); }
static void m_loadmatrix_nan(void) { double m[16]; memcpy(m, k_m16, sizeof m); m[7] = NAN; vxLoadMatrixd(m); }
static void m_multmatrix_inf(void) { double m[16]; memcpy(m, k_m16, sizeof m); m[12] = INFINITY; vxMultMatrixd(m); }
static void m_multmatrix_overflow(void) { double m[16]; memcpy(m, k_m16, sizeof m); m[0] = 1e200; vxMultMatrixd(m); }
static void m_translate_nan(void) { vxTranslated(0, NAN, 0); }
static void m_rotate_inf(void) { vxRotated(INFINITY, 0, 0, 1); }
static void m_scale_nan(void) { vxScaled(1, 1, NAN); }
static void m_ortho_lr(void) { vxOrtho(1, 1, 0, 1, -1, 1); }
static void m_ortho_nan(void) { vxOrtho(0, 1, 0, 1, NAN, 1); }
static void m_frustum_near(void) { vxFrustum(-1, 1, -1, 1, 0, 10); }
static void m_frustum_nf(void) { vxFrustum(-1, 1, -1, 1, 2, 2); }
static void m_frustum_tb(void) { vxFrustum(-1, 1, 1, 1, 1, 10); }
static void m_viewport_neg(void) { vxViewport(0, 0, -1, 4); }
static void m_viewport_overflow(void) { vxViewport(INT_MAX, 0, 10, 10); }
static void m_depthrange_nan(void) { vxDepthRange(NAN, 1); }

static void m_sample_zero(void) { vxSampleDistance(0.0); }
static void m_sample_neg(void) { vxSampleDistance(-0.5); }
static void m_sample_nan(void) { vxSampleDistance(NAN); }
static void m_interp_bad(void) { vxInterpolation(0x1234); }
static void m_order_bad(void) { vxOrdering(VX_NEAREST); }
static void m_orderf_pname(void) { vxOrderingf(0x1234, 0.5); }
static void m_orderf_range(void) { vxOrderingf(VX_TERMINATION_THRESHOLD, 1.5); }

static void m_depthfunc_bad(void) { vxDepthFunc(0x0208); }
static void m_alphafunc_bad(void) { vxAlphaFunc(0x1234, 0.5); }
static void m_alphafunc_nan(void) { vxAlphaFunc(VX_LESS, NAN); }
static void m_blend_src(void) { vxBlendFunc(0x1234, VX_ONE); }
static void m_blend_dst(void) { vxBlendFunc(VX_ONE, 0x0308); }
static void m_blendeq_bad(void) { vxBlendEquation(0x8009); }

static void m_clearcolor_nan(void) { vxClearColor(0, NAN, 0, 1); }
static void m_cleardepth_inf(void) { vxClearDepth(-INFINITY); }
static void m_clear_bits(void) { vxClear(VX_COLOR_BUFFER_BIT | 0x1); }
static void m_shade_bad(void) { vxShadeModel(0x1234); }

static const float k_tri[9] = { 0, 0, 0, 4, 0, 0, 0, 4, 0 };
static void m_tri_mode(void) { vxDrawTriangles(0x0006, 3, k_tri, NULL, NULL); }
static void m_tri_count(void) { vxDrawTriangles(VX_TRIANGLES, -3, k_tri, NULL, NULL); }
static void m_tri_null(void) { vxDrawTriangles(VX_TRIANGLES, 3, NULL, NULL, NULL); }
static void m_tri_nan(void) { float p[9]; memcpy(p, k_tri, sizeof p); p[4] = NAN; vxDrawTriangles(VX_TRIANGLES, 3, p, NULL, NULL); }
static void m_tri_nan_normal(void) { float n[9] = { 0, 0, 1, 0, 0, 1, 0, INFINITY, 1 }; vxDrawTriangles(VX_TRIANGLE_STRIP, 3, k_tri, n, NULL); }
static void m_tri_nan_color(void) { float c[12] = { 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, NAN, 1 }; vxDrawTriangles(VX_TRIANGLES, 3, k_tri, NULL, c); }

static float g_pix[W * H * 4];
static void m_read_format(void) { vxReadPixels(0, 0, 2, 2, 0x1234, VX_FLOAT, g_pix); }
static void m_read_type(void) { vxReadPixels(0, 0, 2, 2, VX_RGBA, VX_UNSIGNED_SHORT, g_pix); }
static void m_read_depth_ubyte(void) { vxReadPixels(0, 0, 2, 2, VX_DEPTH_COMPONENT, VX_UNSIGNED_BYTE, g_pix); }
static void m_read_outside(void) { vxReadPixels(6, 6, 3, 2, VX_RGBA, VX_FLOAT, g_pix); }
static void m_read_negxy(void) { vxReadPixels(-1, 0, 2, 2, VX_RGBA, VX_FLOAT, g_pix); }
static void m_read_negw(void) { vxReadPixels(0, 0, -2, 2, VX_RGBA, VX_FLOAT, g_pix); }
static void m_read_null(void) { vxReadPixels(0, 0, 2, 2, VX_RGBA, VX_UNSIGNED_BYTE, NULL); }

static void m_getint_bad(void) { VXint v[16] = { 7 }; vxGetIntegerv(0x1234, v); assert_int_equal(v[0], 7); }
static void m_getdouble_null(void) { vxGetDoublev(VX_SAMPLE_DISTANCE, NULL); }
static void m_getbool_bad(void) { VXboolean v[16]; vxGetBooleanv(0x1234, v); }
static void m_getbool_light9(void) { VXboolean v[16]; vxGetBooleanv(VX_LIGHT0 + 9, v); }
static void m_getlight_pname(void) { float v[4]; vxGetLightfv(VX_LIGHT0, 0x1234, v); }
static void m_getlight_index(void) { float v[4]; vxGetLightfv(VX_LIGHT0 + 9, VX_AMBIENT, v); }
static void m_getlight_null(void) { vxGetLightfv(VX_LIGHT0, VX_AMBIENT, NULL); }
static void m_getmaterial_bad(void) { float v[4]; vxGetMaterialfv(VX_DIFFUSE, v); }
static void m_getlut_big(void) { vxGetLookupTable(65537, g_lut); }
static void m_getlut_null(void) { vxGetLookupTable(2, NULL); }
static void m_makecurrent_bogus(void)
{
    VXcontext *cur = vxGetCurrentContext();
    static char fake[256];
    vxMakeCurrent((VXcontext *)fake);
    assert_ptr_equal(vxGetCurrentContext(), cur);
}

typedef struct misuse_case {
    const char *name;
    void      (*setup)(void);
    void      (*misuse)(void);
    VXenum      expect;
} misuse_case;

static const misuse_case k_cases[] = {
    { "enable unknown cap",            NULL, m_enable_bad, VX_INVALID_ENUM },
    { "disable unknown cap",           NULL, m_disable_bad, VX_INVALID_ENUM },
    { "enable light 8",                NULL, m_enable_light8, VX_INVALID_VALUE },
    { "isenabled unknown cap",         NULL, m_isenabled_bad, VX_INVALID_ENUM },
    { "getstring unknown name",        NULL, m_getstring_bad, VX_INVALID_ENUM },
    { "volume size negative",          NULL, m_volsize_neg, VX_INVALID_VALUE },
    { "volume size beyond max",        NULL, m_volsize_big, VX_INVALID_VALUE },
    { "volume voxels beyond max",      NULL, m_volsize_voxels, VX_INVALID_VALUE },
    { "spacing zero",                  NULL, m_spacing_zero, VX_INVALID_VALUE },
    { "spacing NaN",                   NULL, m_spacing_nan, VX_INVALID_VALUE },
    { "spacing Inf",                   NULL, m_spacing_inf, VX_INVALID_VALUE },
    { "spacing negative",              NULL, m_spacing_neg, VX_INVALID_VALUE },
    { "volume format unknown",         NULL, m_format_bad, VX_INVALID_ENUM },
    { "draw without a volume",         NULL, m_draw_novolume, VX_INVALID_OPERATION },
    { "draw negative nblocks",         su_volume, m_draw_neg, VX_INVALID_VALUE },
    { "draw with absurd sample count", su_tiny_distance, m_draw_too_many_samples, VX_INVALID_VALUE },
    { "draw wrong block count",        su_volume, m_draw_count, VX_INVALID_OPERATION },
    { "draw NULL blocks array",        su_volume, m_draw_nullblocks, VX_INVALID_VALUE },
    { "draw NULL actions array",       su_volume, m_draw_nullactions, VX_INVALID_VALUE },
    { "draw unknown action",           su_volume, m_draw_badaction, VX_INVALID_ENUM },
    { "draw NULL uncompressed block",  su_volume, m_draw_nullptr, VX_INVALID_OPERATION },
    { "draw NULL compressed block",    su_volume_comp, m_draw_nullptr_comp, VX_INVALID_OPERATION },
    { "draw compressed without sizes", su_volume_comp, m_draw_comp_nosizes, VX_INVALID_OPERATION },
    { "draw size below raw size",      su_volume, m_draw_small_size, VX_INVALID_OPERATION },
    { "draw negative size",            su_volume, m_draw_neg_size, VX_INVALID_VALUE },
    { "draw index field, no index",    su_index_field, m_draw_index_width, VX_INVALID_OPERATION },
    { "draw truncated compressed",     su_volume_comp, m_draw_truncated, VX_INVALID_OPERATION },
    { "draw trailing bytes",           su_volume_comp, m_draw_trailing, VX_INVALID_OPERATION },
    { "draw run past block end",       su_volume_comp, m_draw_runpast, VX_INVALID_OPERATION },
    { "draw empty compressed stream",  su_volume_comp, m_draw_empty_stream, VX_INVALID_OPERATION },
    { "gradient unknown pname",        NULL, m_grad_pname, VX_INVALID_ENUM },
    { "gradient scale NaN",            NULL, m_grad_nan, VX_INVALID_VALUE },
    { "gradient epsilon negative",     NULL, m_grad_neg, VX_INVALID_VALUE },
    { "classify unknown field",        NULL, m_field_bad, VX_INVALID_ENUM },
    { "classify width > log2(lut)",    NULL, m_field_wide, VX_INVALID_VALUE },
    { "classify shift+width > 16",     NULL, m_field_shift, VX_INVALID_VALUE },
    { "classify negative width",       NULL, m_field_negw, VX_INVALID_VALUE },
    { "classify negative shift",       NULL, m_field_negs, VX_INVALID_VALUE },
    { "lut n > lut size",              NULL, m_lut_big, VX_INVALID_VALUE },
    { "lut n negative",                NULL, m_lut_neg, VX_INVALID_VALUE },
    { "lut unknown type",              NULL, m_lut_type, VX_INVALID_ENUM },
    { "lut value above 1",             NULL, m_lut_range, VX_INVALID_VALUE },
    { "lut value NaN",                 NULL, m_lut_nan, VX_INVALID_VALUE },
    { "lut value negative",            NULL, m_lut_neg_value, VX_INVALID_VALUE },
    { "lut NULL table",                NULL, m_lut_null, VX_INVALID_VALUE },
    { "classifyf unknown pname",       NULL, m_classifyf_pname, VX_INVALID_ENUM },
    { "lut reference distance 0",      NULL, m_classifyf_zero, VX_INVALID_VALUE },
    { "lut reference distance Inf",    NULL, m_classifyf_inf, VX_INVALID_VALUE },
    { "light index 8",                 NULL, m_light_index, VX_INVALID_VALUE },
    { "light not a light",             NULL, m_light_enum, VX_INVALID_ENUM },
    { "light unknown pname",           NULL, m_light_pname, VX_INVALID_ENUM },
    { "light NULL params",             NULL, m_light_null, VX_INVALID_VALUE },
    { "light NaN",                     NULL, m_light_nan, VX_INVALID_VALUE },
    { "lightf vector pname",           NULL, m_lightf_vector, VX_INVALID_ENUM },
    { "lightf negative attenuation",   NULL, m_lightf_negatt, VX_INVALID_VALUE },
    { "lightf light index 100",        NULL, m_lightf_index, VX_INVALID_VALUE },
    { "light model unknown pname",     NULL, m_lmodel_pname, VX_INVALID_ENUM },
    { "light model ambient Inf",       NULL, m_lmodel_inf, VX_INVALID_VALUE },
    { "light model NULL",              NULL, m_lmodel_null, VX_INVALID_VALUE },
    { "light modeli ambient",          NULL, m_lmodeli_ambient, VX_INVALID_ENUM },
    { "shininess above 128",           NULL, m_shininess_big, VX_INVALID_VALUE },
    { "shininess negative",            NULL, m_shininess_neg, VX_INVALID_VALUE },
    { "material ambient",              NULL, m_material_ambient, VX_INVALID_ENUM },
    { "materialf vector pname",        NULL, m_materialf_vector, VX_INVALID_ENUM },
    { "material emission NaN",         NULL, m_material_nan, VX_INVALID_VALUE },
    { "matrix mode unknown",           NULL, m_matrixmode_bad, VX_INVALID_ENUM },
    { "pop empty modelview stack",     NULL, m_pop_empty, VX_STACK_UNDERFLOW },
    { "pop empty projection stack",    su_projection, m_pop_empty, VX_STACK_UNDERFLOW },
    { "push full modelview stack",     su_push31, m_push_full, VX_STACK_OVERFLOW },
    { "push full projection stack",    su_push31_proj, m_push_full, VX_STACK_OVERFLOW },
    { "load NULL matrix",              NULL, m_loadmatrix_null, VX_INVALID_VALUE },
    { "load NaN matrix",               NULL, m_loadmatrix_nan, VX_INVALID_VALUE },
    { "mult Inf matrix",               NULL, m_multmatrix_inf, VX_INVALID_VALUE },
    { "mult overflows to Inf",         su_big_matrix, m_multmatrix_overflow, VX_INVALID_VALUE },
    { "translate NaN",                 NULL, m_translate_nan, VX_INVALID_VALUE },
    { "rotate Inf",                    NULL, m_rotate_inf, VX_INVALID_VALUE },
    { "scale NaN",                     NULL, m_scale_nan, VX_INVALID_VALUE },
    { "ortho l == r",                  NULL, m_ortho_lr, VX_INVALID_VALUE },
    { "ortho NaN",                     NULL, m_ortho_nan, VX_INVALID_VALUE },
    { "frustum near 0",                NULL, m_frustum_near, VX_INVALID_VALUE },
    { "frustum near == far",           NULL, m_frustum_nf, VX_INVALID_VALUE },
    { "frustum b == t",                NULL, m_frustum_tb, VX_INVALID_VALUE },
    { "viewport negative width",       NULL, m_viewport_neg, VX_INVALID_VALUE },
    { "viewport corner overflows",     NULL, m_viewport_overflow, VX_INVALID_VALUE },
    { "depth range NaN",               NULL, m_depthrange_nan, VX_INVALID_VALUE },
    { "sample distance 0",             NULL, m_sample_zero, VX_INVALID_VALUE },
    { "sample distance negative",      NULL, m_sample_neg, VX_INVALID_VALUE },
    { "sample distance NaN",           NULL, m_sample_nan, VX_INVALID_VALUE },
    { "interpolation unknown",         NULL, m_interp_bad, VX_INVALID_ENUM },
    { "ordering unknown",              NULL, m_order_bad, VX_INVALID_ENUM },
    { "orderingf unknown pname",       NULL, m_orderf_pname, VX_INVALID_ENUM },
    { "termination threshold 1.5",     NULL, m_orderf_range, VX_INVALID_VALUE },
    { "depth func unknown",            NULL, m_depthfunc_bad, VX_INVALID_ENUM },
    { "alpha func unknown",            NULL, m_alphafunc_bad, VX_INVALID_ENUM },
    { "alpha ref NaN",                 NULL, m_alphafunc_nan, VX_INVALID_VALUE },
    { "blend src unknown",             NULL, m_blend_src, VX_INVALID_ENUM },
    { "blend dst unknown",             NULL, m_blend_dst, VX_INVALID_ENUM },
    { "blend equation unknown",        NULL, m_blendeq_bad, VX_INVALID_ENUM },
    { "clear colour NaN",              NULL, m_clearcolor_nan, VX_INVALID_VALUE },
    { "clear depth -Inf",              NULL, m_cleardepth_inf, VX_INVALID_VALUE },
    { "clear unknown bits",            NULL, m_clear_bits, VX_INVALID_VALUE },
    { "shade model unknown",           NULL, m_shade_bad, VX_INVALID_ENUM },
    { "triangles unknown mode",        NULL, m_tri_mode, VX_INVALID_ENUM },
    { "triangles negative count",      NULL, m_tri_count, VX_INVALID_VALUE },
    { "triangles NULL positions",      NULL, m_tri_null, VX_INVALID_VALUE },
    { "triangles NaN position",        NULL, m_tri_nan, VX_INVALID_VALUE },
    { "triangles Inf normal",          NULL, m_tri_nan_normal, VX_INVALID_VALUE },
    { "triangles NaN colour",          NULL, m_tri_nan_color, VX_INVALID_VALUE },
    { "read unknown format",           NULL, m_read_format, VX_INVALID_ENUM },
    { "read unknown type",             NULL, m_read_type, VX_INVALID_ENUM },
    { "read depth as ubyte",           NULL, m_read_depth_ubyte, VX_INVALID_OPERATION },
    { "read beyond drawable",          NULL, m_read_outside, VX_INVALID_OPERATION },
    { "read negative corner",          NULL, m_read_negxy, VX_INVALID_OPERATION },
    { "read negative width",           NULL, m_read_negw, VX_INVALID_VALUE },
    { "read NULL output",              NULL, m_read_null, VX_INVALID_VALUE },
    { "get integer unknown pname",     NULL, m_getint_bad, VX_INVALID_ENUM },
    { "get double NULL params",        NULL, m_getdouble_null, VX_INVALID_VALUE },
    { "get boolean unknown pname",     NULL, m_getbool_bad, VX_INVALID_ENUM },
    { "get boolean light 9",           NULL, m_getbool_light9, VX_INVALID_VALUE },
    { "get light unknown pname",       NULL, m_getlight_pname, VX_INVALID_ENUM },
    { "get light index 9",             NULL, m_getlight_index, VX_INVALID_VALUE },
    { "get light NULL params",         NULL, m_getlight_null, VX_INVALID_VALUE },
    { "get material diffuse",          NULL, m_getmaterial_bad, VX_INVALID_ENUM },
    { "get lut n > lut size",          NULL, m_getlut_big, VX_INVALID_VALUE },
    { "get lut NULL output",           NULL, m_getlut_null, VX_INVALID_VALUE },
    { "make current a bogus pointer",  NULL, m_makecurrent_bogus, VX_INVALID_OPERATION },
};
#define NCASES ((int)(sizeof k_cases / sizeof k_cases[0]))

/* Everything a misuse must leave alone. */
typedef struct snapshot {
    vx_state s;
    float   *lut;
    VXint    depth[2], mode;
    float    rgba[W * H * 4], z[W * H];
} snapshot;

static void take(snapshot *sn, VXcontext *ctx)
{
    const vx_state *s = vx_context_state(ctx);
    memcpy(&sn->s, s, sizeof *s);
    sn->lut = malloc((size_t)s->lut_size * 4 * sizeof(float));
    assert_non_null(sn->lut);
    memcpy(sn->lut, s->lut, (size_t)s->lut_size * 4 * sizeof(float));
    vxGetIntegerv(VX_MODELVIEW_STACK_DEPTH, &sn->depth[0]);
    vxGetIntegerv(VX_PROJECTION_STACK_DEPTH, &sn->depth[1]);
    vxGetIntegerv(VX_MATRIX_MODE, &sn->mode);
    vxReadPixels(0, 0, W, H, VX_RGBA, VX_FLOAT, sn->rgba);
    vxReadPixels(0, 0, W, H, VX_DEPTH_COMPONENT, VX_FLOAT, sn->z);
}

static int same(const snapshot *a, const snapshot *b, const char *name)
{
    int bad = 0;
    if (memcmp(&a->s, &b->s, sizeof a->s) != 0) { printf("  %s: vx_state changed\n", name); bad++; }
    if (memcmp(a->lut, b->lut, (size_t)a->s.lut_size * 4 * sizeof(float)) != 0) { printf("  %s: LUT changed\n", name); bad++; }
    if (a->depth[0] != b->depth[0] || a->depth[1] != b->depth[1] || a->mode != b->mode) { printf("  %s: matrix stacks changed\n", name); bad++; }
    if (memcmp(a->rgba, b->rgba, sizeof a->rgba) != 0 || memcmp(a->z, b->z, sizeof a->z) != 0) { printf("  %s: frame buffer changed\n", name); bad++; }
    return bad;
}

static VXcontext *fresh_context(void)
{
    VXcontext *ctx = vxCreateContext("reference", W, H, k_settings);
    assert_non_null(ctx);
    vxMakeCurrent(ctx);
    VXint b = 0;
    vxGetIntegerv(VX_BLOCK_SIZE, &b);
    assert_int_equal(b, BLK);
    vxClearColor(0.25f, 0.5f, 0.75f, 0.125f);
    vxClearDepth(0.75);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    return ctx;
}

static void test_every_misuse(void **state)
{
    (void)state;
    int failures = 0;
    for (int i = 0; i < NCASES; i++) {
        const misuse_case *c = &k_cases[i];
        VXcontext *ctx = fresh_context();
        if (c->setup)
            c->setup();
        VXenum e0 = vxGetError();
        if (e0 != VX_NO_ERROR) {
            printf("  %s: setup raised 0x%x (%s)\n", c->name, e0, vxuErrorDetail());
            failures++;
        }
        snapshot before, after;
        take(&before, ctx);
        c->misuse();
        VXenum e = vxGetError();
        if (getenv("VERBOSE"))
            printf("  %-32s %s\n", c->name, vxuErrorDetail());
        VXenum e2 = vxGetError();
        take(&after, ctx);
        if (e != c->expect) {
            printf("  %s: error 0x%x, expected 0x%x (%s)\n", c->name, e, c->expect, vxuErrorDetail());
            failures++;
        }
        if (e2 != VX_NO_ERROR) {
            printf("  %s: error not cleared by vxGetError\n", c->name);
            failures++;
        }
        failures += same(&before, &after, c->name);
        free(before.lut);
        free(after.lut);
        vxDestroyContext(ctx);
    }
    printf("misuse cases: %d checked (expected >= 60), %d failures\n", NCASES, failures);
    assert_true(NCASES >= 60);
    assert_int_equal(failures, 0);
}

/* The "nothing drawn" checks mean something only if the valid draw draws. */
static void test_valid_draws_change_the_frame(void **state)
{
    (void)state;
    const VXUblocks *sets[2] = { &g_raw, &g_comp };
    for (int k = 0; k < 2; k++) {
        VXcontext *ctx = fresh_context();
        setup_volume();
        copy_set(sets[k]);
        snapshot before, after;
        take(&before, ctx);
        draw_set();
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        take(&after, ctx);
        assert_int_not_equal(memcmp(before.rgba, after.rgba, sizeof before.rgba), 0);
        free(before.lut);
        free(after.lut);
        vxDestroyContext(ctx);
    }
}

/* The first error sticks; later ones are dropped until it is read. */
static void test_first_error_sticks(void **state)
{
    (void)state;
    VXcontext *ctx = fresh_context();
    vxEnable(0x1234);               /* INVALID_ENUM */
    vxSampleDistance(-1);           /* INVALID_VALUE, dropped */
    vxPopMatrix();                  /* STACK_UNDERFLOW, dropped */
    assert_int_equal(vxGetError(), VX_INVALID_ENUM);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxPopMatrix();
    assert_int_equal(vxGetError(), VX_STACK_UNDERFLOW);
    vxDestroyContext(ctx);
}

/* The detail names the call and the culprit. */
static void test_error_detail_names_the_call(void **state)
{
    (void)state;
    VXcontext *ctx = fresh_context();
    setup_volume();
    copy_set(&g_comp);
    m_draw_runpast();
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    const char *d = vxuErrorDetail();
    printf("detail: %s\n", d);
    assert_non_null(strstr(d, "vxDrawVolume"));
    assert_non_null(strstr(d, "block 3"));
    assert_non_null(strstr(d, "byte 0"));
    vxDestroyContext(ctx);
}

/* With no current context every call does nothing and nothing crashes. */
static void test_no_context(void **state)
{
    (void)state;
    vxMakeCurrent(NULL);
    for (int i = 0; i < NCASES; i++) {
        if (k_cases[i].misuse == m_makecurrent_bogus || k_cases[i].misuse == m_isenabled_bad ||
            k_cases[i].misuse == m_getint_bad)
            continue;               /* they assert on the current context's behaviour */
        if (k_cases[i].setup)
            k_cases[i].setup();
        k_cases[i].misuse();
        assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    }
    assert_null(vxGetCurrentContext());
}

static int group_setup(void **state)
{
    (void)state;
    uint8_t vol[N * N * N];
    for (int i = 0; i < N * N * N; i++)
        vol[i] = (uint8_t)(40 + (i * 37) % 200);
    if (vxuBuildBlocks(VX_INTENSITY8, N, N, N, vol, NULL, BLK, &g_raw) != VX_NO_ERROR)
        return -1;
    if (vxuBuildBlocks(VX_INTENSITY8, N, N, N, vol, NULL, BLK, &g_comp) != VX_NO_ERROR)
        return -1;
    if (vxuCompressBlocks(&g_comp) != VX_NO_ERROR || g_comp.count != 8 || g_comp.sizes[3] > 256)
        return -1;
    return 0;
}

static int group_teardown(void **state)
{
    (void)state;
    vxuFreeBlocks(&g_raw);
    vxuFreeBlocks(&g_comp);
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_misuse),
        cmocka_unit_test(test_valid_draws_change_the_frame),
        cmocka_unit_test(test_first_error_sticks),
        cmocka_unit_test(test_error_detail_names_the_call),
        cmocka_unit_test(test_no_context),
    };
    return cmocka_run_group_tests_name("api_misuse", tests, group_setup, group_teardown);
}
