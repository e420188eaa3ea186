/*
** tests/test_api_state.c -- the API's state machine: every default, setter and
** getter, OpenGL's query conversions and clamps, matrix stacks and vx_math,
** contexts and threads, dispatch to a backend (a test-local fake that counts
** calls and keeps what it was handed), and the capture hooks (a fake sink).
*/
#include <limits.h>
#include <math.h>
#include <pthread.h>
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
#include "api/vx_capture_hooks.h"
#include "api/vx_math.h"

static VXcontext *ref_context(int w, int h)
{
    static const char *const settings[] = { "reference.block=4", NULL };
    VXcontext *c = vxCreateContext(NULL, w, h, settings);
    assert_non_null(c);
    assert_ptr_equal(vxGetCurrentContext(), c);     /* a new context becomes current */
    return c;
}

static void assert_mat_near(const double *a, const double *b, double tol)
{
    for (int i = 0; i < 16; i++)
        if (fabs(a[i] - b[i]) > tol) {
            printf("element %d: %.17g vs %.17g\n", i, a[i], b[i]);
            fail();
        }
}

/* ---- defaults ---- */

static void test_defaults(void **state)
{
    (void)state;
    VXcontext *ctx = ref_context(16, 12);
    VXint iv[16];
    VXdouble dv[16];
    VXboolean bv[16];
    float fv[4];

    vxGetIntegerv(VX_DRAWABLE_SIZE, iv);
    assert_int_equal(iv[0], 16); assert_int_equal(iv[1], 12);
    vxGetIntegerv(VX_VOLUME_SIZE, iv);
    assert_int_equal(iv[0], 0); assert_int_equal(iv[1], 0); assert_int_equal(iv[2], 0);
    vxGetDoublev(VX_VOLUME_SPACING, dv);
    assert_true(dv[0] == 1.0 && dv[1] == 1.0 && dv[2] == 1.0);
    vxGetIntegerv(VX_VOLUME_FORMAT, iv); assert_int_equal(iv[0], VX_INTENSITY8);
    vxGetIntegerv(VX_NUM_BLOCKS, iv); assert_int_equal(iv[0], 0);
    vxGetIntegerv(VX_BLOCK_SIZE, iv); assert_int_equal(iv[0], 4);
    vxGetIntegerv(VX_LUT_SIZE, iv); assert_true(iv[0] >= 65536);
    vxGetIntegerv(VX_MAX_LIGHTS, iv); assert_int_equal(iv[0], 8);
    vxGetIntegerv(VX_MAX_MODELVIEW_STACK_DEPTH, iv); assert_int_equal(iv[0], 32);
    vxGetIntegerv(VX_MAX_PROJECTION_STACK_DEPTH, iv); assert_int_equal(iv[0], 32);
    vxGetIntegerv(VX_NUM_VOXEL_FORMATS, iv); assert_int_equal(iv[0], 6);
    vxGetIntegerv(VX_VOXEL_FORMATS, iv);
    assert_int_equal(iv[0], VX_INTENSITY8); assert_int_equal(iv[5], VX_INTENSITY16_INDEX8);
    vxGetDoublev(VX_GRADIENT_MAGNITUDE_SCALE, dv); assert_true(dv[0] == 1.0);
    vxGetDoublev(VX_GRADIENT_EPSILON, dv); assert_true(dv[0] == 1e-6);
    vxGetIntegerv(VX_CLASSIFY_FIELD_INTENSITY, iv); assert_int_equal(iv[0], 16); assert_int_equal(iv[1], 0);
    vxGetIntegerv(VX_CLASSIFY_FIELD_GRADIENT, iv); assert_int_equal(iv[0], 0); assert_int_equal(iv[1], 0);
    vxGetIntegerv(VX_CLASSIFY_FIELD_INDEX, iv); assert_int_equal(iv[0], 0); assert_int_equal(iv[1], 0);
    vxGetDoublev(VX_LUT_REFERENCE_DISTANCE, dv); assert_true(dv[0] == 1.0);
    vxGetDoublev(VX_SAMPLE_DISTANCE, dv); assert_true(dv[0] == 1.0);
    vxGetIntegerv(VX_INTERPOLATION, iv); assert_int_equal(iv[0], VX_TRILINEAR);
    vxGetIntegerv(VX_ORDERING, iv); assert_int_equal(iv[0], VX_BACK_TO_FRONT);
    vxGetDoublev(VX_TERMINATION_THRESHOLD, dv); assert_true(dv[0] == 1.0 - 1.0 / 255.0);
    vxGetIntegerv(VX_MATRIX_MODE, iv); assert_int_equal(iv[0], VX_MODELVIEW);
    double id[16];
    vx_mat_identity(id);
    vxGetDoublev(VX_MODELVIEW_MATRIX, dv); assert_memory_equal(dv, id, sizeof id);
    vxGetDoublev(VX_PROJECTION_MATRIX, dv); assert_memory_equal(dv, id, sizeof id);
    vxGetIntegerv(VX_MODELVIEW_STACK_DEPTH, iv); assert_int_equal(iv[0], 1);
    vxGetIntegerv(VX_PROJECTION_STACK_DEPTH, iv); assert_int_equal(iv[0], 1);
    vxGetIntegerv(VX_VIEWPORT, iv);
    assert_int_equal(iv[0], 0); assert_int_equal(iv[1], 0); assert_int_equal(iv[2], 16); assert_int_equal(iv[3], 12);
    vxGetDoublev(VX_DEPTH_RANGE, dv); assert_true(dv[0] == 0.0 && dv[1] == 1.0);
    vxGetIntegerv(VX_DEPTH_FUNC, iv); assert_int_equal(iv[0], VX_LESS);
    vxGetBooleanv(VX_DEPTH_WRITEMASK, bv); assert_int_equal(bv[0], VX_TRUE);
    vxGetIntegerv(VX_ALPHA_TEST_FUNC, iv); assert_int_equal(iv[0], VX_ALWAYS);
    vxGetDoublev(VX_ALPHA_TEST_REF, dv); assert_true(dv[0] == 0.0);
    vxGetIntegerv(VX_BLEND_SRC, iv); assert_int_equal(iv[0], VX_ONE);
    vxGetIntegerv(VX_BLEND_DST, iv); assert_int_equal(iv[0], VX_ZERO);
    vxGetIntegerv(VX_BLEND_EQUATION, iv); assert_int_equal(iv[0], VX_FUNC_ADD);
    vxGetBooleanv(VX_COLOR_WRITEMASK, bv);
    assert_true(bv[0] && bv[1] && bv[2] && bv[3]);
    vxGetDoublev(VX_COLOR_CLEAR_VALUE, dv); assert_true(dv[0] == 0 && dv[1] == 0 && dv[2] == 0 && dv[3] == 0);
    vxGetDoublev(VX_DEPTH_CLEAR_VALUE, dv); assert_true(dv[0] == 1.0);
    vxGetIntegerv(VX_SHADE_MODEL, iv); assert_int_equal(iv[0], VX_SMOOTH);
    vxGetDoublev(VX_LIGHT_MODEL_AMBIENT, dv);
    assert_true(dv[0] == 0.2 && dv[1] == 0.2 && dv[2] == 0.2 && dv[3] == 1.0);
    vxGetBooleanv(VX_LIGHT_MODEL_LOCAL_VIEWER, bv); assert_int_equal(bv[0], VX_FALSE);
    vxGetBooleanv(VX_LIGHT_MODEL_TWO_SIDE, bv); assert_int_equal(bv[0], VX_FALSE);

    /* Enables: all off but early termination and colour material. */
    const VXenum caps[] = { VX_VISIBILITY_TEST, VX_LIGHTING, VX_DEPTH_TEST, VX_ALPHA_TEST,
                            VX_BLEND, VX_LIGHT0, VX_LIGHT0 + 7 };
    for (size_t i = 0; i < sizeof caps / sizeof caps[0]; i++)
        assert_int_equal(vxIsEnabled(caps[i]), VX_FALSE);
    assert_int_equal(vxIsEnabled(VX_EARLY_RAY_TERMINATION), VX_TRUE);
    assert_int_equal(vxIsEnabled(VX_COLOR_MATERIAL), VX_TRUE);

    /* Lights as OpenGL's: light 0 white diffuse and specular, the others black. */
    vxGetLightfv(VX_LIGHT0, VX_DIFFUSE, fv);
    assert_true(fv[0] == 1 && fv[1] == 1 && fv[2] == 1 && fv[3] == 1);
    vxGetLightfv(VX_LIGHT0 + 3, VX_SPECULAR, fv);
    assert_true(fv[0] == 0 && fv[1] == 0 && fv[2] == 0 && fv[3] == 1);
    vxGetLightfv(VX_LIGHT0 + 1, VX_AMBIENT, fv);
    assert_true(fv[0] == 0 && fv[3] == 1);
    vxGetLightfv(VX_LIGHT0, VX_POSITION, fv);
    assert_true(fv[0] == 0 && fv[1] == 0 && fv[2] == 1 && fv[3] == 0);
    vxGetLightfv(VX_LIGHT0, VX_CONSTANT_ATTENUATION, fv); assert_true(fv[0] == 1);
    vxGetLightfv(VX_LIGHT0, VX_LINEAR_ATTENUATION, fv); assert_true(fv[0] == 0);
    vxGetLightfv(VX_LIGHT0, VX_QUADRATIC_ATTENUATION, fv); assert_true(fv[0] == 0);
    vxGetMaterialfv(VX_SPECULAR, fv); assert_true(fv[0] == 0 && fv[3] == 1);
    vxGetMaterialfv(VX_EMISSION, fv); assert_true(fv[0] == 0 && fv[3] == 1);
    vxGetMaterialfv(VX_SHININESS, fv); assert_true(fv[0] == 0);

    /* Default LUT: entry i = (v,v,v,v), v = i/(size-1). */
    float lut[4 * 3];
    vxGetLookupTable(3, lut);
    assert_true(lut[0] == 0.0f && lut[7] == (float)(1.0 / 65535.0));
    const vx_state *s = vx_context_state(ctx);
    assert_true(s->lut[4 * 65535] == 1.0f && s->lut[4 * 32768 + 2] == (float)(32768.0 / 65535.0));
    assert_true(s->bits == 8 && !s->has_index && s->mask == NULL);
    assert_non_null(vxGetString(VX_VENDOR));
    assert_non_null(vxGetString(VX_VERSION));
    assert_non_null(vxGetString(VX_RENDERER));
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxDestroyContext(ctx);
    assert_null(vxGetCurrentContext());
}

/* ---- setters round trip ---- */

static void test_setters(void **state)
{
    (void)state;
    VXcontext *ctx = ref_context(8, 8);
    const vx_state *s = vx_context_state(ctx);
    VXint iv[16];
    VXdouble dv[16];
    float fv[4];

    vxVolumeSize(9, 8, 1);
    vxVolumeSpacing(0.5, 2, 3);
    vxVolumeFormat(VX_INTENSITY12_INDEX8);
    vxGetIntegerv(VX_VOLUME_SIZE, iv);
    assert_true(iv[0] == 9 && iv[1] == 8 && iv[2] == 1);
    vxGetIntegerv(VX_NUM_BLOCKS, iv); assert_int_equal(iv[0], 6);
    vxGetIntegerv(VX_BLOCK_GRID, iv); assert_true(iv[0] == 3 && iv[1] == 2 && iv[2] == 1);
    vxGetDoublev(VX_VOLUME_SPACING, dv); assert_true(dv[0] == 0.5 && dv[1] == 2 && dv[2] == 3);
    assert_true(s->bits == 12 && s->has_index && s->format == VX_INTENSITY12_INDEX8);

    static const VXubyte mask[16];
    vxVisibilityMask(mask);
    assert_ptr_equal(s->mask, mask);
    vxVisibilityMask(NULL);
    assert_null(s->mask);

    vxGradientf(VX_GRADIENT_MAGNITUDE_SCALE, 4.0);
    vxGradientf(VX_GRADIENT_EPSILON, 0.0);
    assert_true(s->gradient_scale == 4.0 && s->gradient_epsilon == 0.0);
    vxClassifyField(VX_INTENSITY, 8, 8);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 4, 4);
    vxClassifyField(VX_INDEX, 4, 0);
    vxClassifyField(VX_INDEX, 16, 0);           /* overlapping fields are allowed (OR) */
    vxGetIntegerv(VX_CLASSIFY_FIELD_INDEX, iv); assert_true(iv[0] == 16 && iv[1] == 0);
    vxGetIntegerv(VX_CLASSIFY_FIELD_GRADIENT, iv); assert_true(iv[0] == 4 && iv[1] == 4);
    vxClassifyf(VX_LUT_REFERENCE_DISTANCE, 0.25);
    assert_true(s->lut_ref_distance == 0.25);

    const float amb[4] = { 0.1f, 0.2f, 0.3f, 0.4f };
    vxLightfv(VX_LIGHT0 + 5, VX_AMBIENT, amb);
    vxGetLightfv(VX_LIGHT0 + 5, VX_AMBIENT, fv);
    assert_memory_equal(fv, amb, sizeof amb);
    vxLightfv(VX_LIGHT0 + 5, VX_DIFFUSE, amb);
    vxLightfv(VX_LIGHT0 + 5, VX_SPECULAR, amb);
    assert_true(s->light[5].diffuse[2] == (double)0.3f && s->light[5].specular[3] == (double)0.4f);
    vxLightf(VX_LIGHT0 + 5, VX_LINEAR_ATTENUATION, 0.5f);
    vxLightf(VX_LIGHT0 + 5, VX_QUADRATIC_ATTENUATION, 0.25f);
    vxLightfv(VX_LIGHT0 + 5, VX_CONSTANT_ATTENUATION, amb);
    assert_true(s->light[5].attenuation[0] == (double)0.1f);
    assert_true(s->light[5].attenuation[1] == 0.5 && s->light[5].attenuation[2] == 0.25);
    vxLightModelfv(VX_LIGHT_MODEL_AMBIENT, amb);
    vxGetDoublev(VX_LIGHT_MODEL_AMBIENT, dv); assert_true(dv[1] == (double)0.2f);
    float one = 1.0f;
    vxLightModelfv(VX_LIGHT_MODEL_TWO_SIDE, &one);
    vxLightModeli(VX_LIGHT_MODEL_LOCAL_VIEWER, 7);
    assert_true(s->two_side && s->local_viewer);
    vxLightModeli(VX_LIGHT_MODEL_TWO_SIDE, 0);
    assert_false(s->two_side);
    vxMaterialfv(VX_SPECULAR, amb);
    vxMaterialfv(VX_EMISSION, amb);
    vxMaterialf(VX_SHININESS, 128.0f);
    vxGetMaterialfv(VX_EMISSION, fv); assert_memory_equal(fv, amb, sizeof amb);
    vxGetMaterialfv(VX_SHININESS, fv); assert_true(fv[0] == 128.0f);
    vxMaterialfv(VX_SHININESS, &one);
    assert_true(s->mat_shininess == 1.0);

    vxViewport(-3, 2, 5, 6);
    vxGetIntegerv(VX_VIEWPORT, iv); assert_true(iv[0] == -3 && iv[1] == 2 && iv[2] == 5 && iv[3] == 6);
    vxSampleDistance(0.125);
    vxInterpolation(VX_NEAREST);
    vxOrdering(VX_FRONT_TO_BACK);
    vxOrderingf(VX_TERMINATION_THRESHOLD, 1.0);
    assert_true(s->sample_distance == 0.125 && s->interpolation == VX_NEAREST &&
                s->ordering == VX_FRONT_TO_BACK && s->termination_threshold == 1.0);
    vxDepthFunc(VX_GEQUAL);
    vxDepthMask(VX_FALSE);
    vxAlphaFunc(VX_GREATER, 0.5);
    vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    vxBlendEquation(VX_MAX);
    vxColorMask(VX_TRUE, VX_FALSE, 2, VX_FALSE);
    vxShadeModel(VX_FLAT);
    assert_true(s->depth_func == VX_GEQUAL && !s->depth_mask && s->alpha_func == VX_GREATER &&
                s->alpha_ref == 0.5 && s->blend_src == VX_ONE_MINUS_DST_ALPHA &&
                s->blend_dst == VX_ONE && s->blend_equation == VX_MAX);
    assert_true(s->color_mask[0] && !s->color_mask[1] && s->color_mask[2] && !s->color_mask[3]);
    assert_int_equal(s->shade_model, VX_FLAT);
    vxClearColor(0.1f, 0.2f, 0.3f, 0.4f);
    vxClearDepth(0.5);
    assert_true(s->clear_color[3] == (double)0.4f && s->clear_depth == 0.5);

    /* Every blend factor is accepted on both sides (OpenGL 1.4). */
    const VXenum factors[] = { VX_ZERO, VX_ONE, VX_SRC_COLOR, VX_ONE_MINUS_SRC_COLOR, VX_SRC_ALPHA,
                               VX_ONE_MINUS_SRC_ALPHA, VX_DST_ALPHA, VX_ONE_MINUS_DST_ALPHA,
                               VX_DST_COLOR, VX_ONE_MINUS_DST_COLOR };
    for (size_t i = 0; i < 10; i++) {
        vxBlendFunc(factors[i], factors[9 - i]);
        assert_true(s->blend_src == factors[i] && s->blend_dst == factors[9 - i]);
    }
    const VXenum funcs[] = { VX_NEVER, VX_LESS, VX_EQUAL, VX_LEQUAL, VX_GREATER, VX_NOTEQUAL,
                             VX_GEQUAL, VX_ALWAYS };
    for (size_t i = 0; i < 8; i++) {
        vxDepthFunc(funcs[i]);
        vxAlphaFunc(funcs[i], 0.0);
        assert_true(s->depth_func == funcs[i] && s->alpha_func == funcs[i]);
    }
    const VXenum eqs[] = { VX_FUNC_ADD, VX_MIN, VX_MAX, VX_FUNC_SUBTRACT, VX_FUNC_REVERSE_SUBTRACT };
    for (size_t i = 0; i < 5; i++) {
        vxBlendEquation(eqs[i]);
        assert_int_equal(s->blend_equation, eqs[i]);
    }
    /* Enables: every capability toggles and reads back three ways. */
    const VXenum caps[] = { VX_VISIBILITY_TEST, VX_LIGHTING, VX_LIGHT0, VX_LIGHT0 + 7, VX_DEPTH_TEST,
                            VX_ALPHA_TEST, VX_BLEND, VX_COLOR_MATERIAL, VX_EARLY_RAY_TERMINATION };
    for (size_t i = 0; i < sizeof caps / sizeof caps[0]; i++) {
        VXboolean b;
        vxEnable(caps[i]);
        assert_int_equal(vxIsEnabled(caps[i]), VX_TRUE);
        vxGetBooleanv(caps[i], &b);
        assert_int_equal(b, VX_TRUE);
        vxDisable(caps[i]);
        vxGetIntegerv(caps[i], iv);
        assert_int_equal(iv[0], 0);
    }
    /* A zero-sized volume is "no volume", allowed. */
    vxVolumeSize(0, 5, 5);
    vxGetIntegerv(VX_NUM_BLOCKS, iv); assert_int_equal(iv[0], 0);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxDestroyContext(ctx);
}

/* ---- clamps and conversions ---- */

static void test_clamps_and_conversions(void **state)
{
    (void)state;
    VXcontext *ctx = ref_context(8, 8);
    const vx_state *s = vx_context_state(ctx);
    VXint iv[16];
    VXdouble dv[16];
    VXboolean bv[16];

    vxAlphaFunc(VX_LESS, 1.5);
    assert_true(s->alpha_ref == 1.0);
    vxAlphaFunc(VX_LESS, -2);
    assert_true(s->alpha_ref == 0.0);
    vxDepthRange(-0.5, 2.0);
    vxGetDoublev(VX_DEPTH_RANGE, dv); assert_true(dv[0] == 0.0 && dv[1] == 1.0);
    vxDepthRange(0.75, 0.25);                   /* reversed is allowed, as OpenGL */
    assert_true(s->depth_range[0] == 0.75 && s->depth_range[1] == 0.25);
    vxClearColor(2.0f, -1.0f, 0.5f, 1.0f);
    assert_true(s->clear_color[0] == 1.0 && s->clear_color[1] == 0.0 && s->clear_color[2] == 0.5);
    vxClearDepth(3.0);
    assert_true(s->clear_depth == 1.0);
    vxViewport(0, 0, 100000, 5);                /* clamps to VX_MAX_VIEWPORT_DIMS */
    VXint maxvp[2];
    vxGetIntegerv(VX_MAX_VIEWPORT_DIMS, maxvp);
    vxGetIntegerv(VX_VIEWPORT, iv); assert_int_equal(iv[2], maxvp[0]);

    /* Colour-like values map [-1,1] onto the int range, others round. */
    vxGetIntegerv(VX_COLOR_CLEAR_VALUE, iv);
    assert_int_equal(iv[0], INT_MAX);
    assert_int_equal(iv[1], 0);
    assert_int_equal(iv[2], (VXint)floor(0.5 * INT_MAX + 0.5));
    vxSampleDistance(2.6);
    vxGetIntegerv(VX_SAMPLE_DISTANCE, iv); assert_int_equal(iv[0], 3);
    vxGetBooleanv(VX_SAMPLE_DISTANCE, bv); assert_int_equal(bv[0], VX_TRUE);
    vxGetBooleanv(VX_ALPHA_TEST_REF, bv); assert_int_equal(bv[0], VX_FALSE);
    vxGetDoublev(VX_BLEND, dv); assert_true(dv[0] == 0.0);
    vxGetDoublev(VX_DEPTH_FUNC, dv); assert_true(dv[0] == (double)VX_LESS);
    vxGetIntegerv(VX_MAX_VOLUME_VOXELS, iv);
    vxGetDoublev(VX_MAX_VOLUME_VOXELS, dv);
    printf("max volume voxels: int %d, double %.0f\n", iv[0], dv[0]);
    assert_true(dv[0] >= 1.0);
    assert_int_equal(iv[0], dv[0] > INT_MAX ? INT_MAX : (VXint)dv[0]);
    vxGetIntegerv(VX_DEPTH_WRITEMASK, iv); assert_int_equal(iv[0], 1);

    /* A LUT loaded as bytes is v/255; a partial load leaves the rest. */
    VXubyte b8[8] = { 0, 51, 102, 255, 255, 0, 0, 128 };
    vxLookupTable(2, VX_UNSIGNED_BYTE, b8);
    float out[12];
    vxGetLookupTable(3, out);
    assert_true(out[1] == (float)(51 / 255.0) && out[3] == 1.0f && out[7] == (float)(128 / 255.0));
    assert_true(out[8] == (float)(2.0 / 65535.0));
    const float f4[4] = { 0.0f, 1.0f, 0.5f, 0.25f };
    vxLookupTable(1, VX_FLOAT, f4);
    vxLookupTable(0, VX_FLOAT, NULL);           /* n == 0 is a no-op */
    vxGetLookupTable(1, out);
    assert_memory_equal(out, f4, sizeof f4);
    vxGetLookupTable(0, NULL);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxDestroyContext(ctx);
}

/* A whole 2^16-entry table through the vectorised check: a re-sent table is
** kept, a one-bit change (even 0.0 -> -0.0) is taken, and a bad entry anywhere
** is refused with the table untouched and the first bad entry named. */
static void test_lut_large(void **state)
{
    (void)state;
    VXcontext *ctx = ref_context(8, 8);
    VXint n = 0;
    vxGetIntegerv(VX_LUT_SIZE, &n);
    assert_int_equal(n, 65536);
    size_t cnt = (size_t)n * 4;
    float *a = malloc(cnt * sizeof *a), *b = malloc(cnt * sizeof *b), *out = malloc(cnt * sizeof *out);
    assert_non_null(a); assert_non_null(b); assert_non_null(out);
    for (size_t k = 0; k < cnt; k++)
        a[k] = (float)((k * 2654435761u) % 1001) / 1000.0f;
    a[0] = 0.0f;
    a[cnt - 1] = 1.0f;
    vxLookupTable(n, VX_FLOAT, a);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxGetLookupTable(n, out);
    assert_memory_equal(out, a, cnt * sizeof *a);
    vxLookupTable(n, VX_FLOAT, a);                  /* the same table again */
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxGetLookupTable(n, out);
    assert_memory_equal(out, a, cnt * sizeof *a);
    memcpy(b, a, cnt * sizeof *a);
    b[0] = -0.0f;                                   /* in [0,1], and other bits */
    b[4 * 40000 + 2] = 0.125f;
    vxLookupTable(n, VX_FLOAT, b);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxGetLookupTable(n, out);
    assert_memory_equal(out, b, cnt * sizeof *b);
    /* Bad entries in the vector part, the tail, and two at once (the first is named). */
    static const struct { size_t at; float v; const char *want; } bad[] = {
        { 4 * 50000 + 1, 1.5f, "entry 50000 channel 1 is 1.5" },
        { 4 * 65535 + 3, -0.25f, "entry 65535 channel 3 is -0.25" },
        { 4 * 17 + 0, 1.0000001f, "entry 17 channel 0 is 1" },
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        memcpy(a, b, cnt * sizeof *a);
        a[bad[i].at] = bad[i].v;
        if (bad[i].at + 5 < cnt)
            a[bad[i].at + 5] = NAN;                 /* a later one: not the one named */
        vxLookupTable(n, VX_FLOAT, a);
        assert_int_equal(vxGetError(), VX_INVALID_VALUE);
        const char *d = vxuErrorDetail();
        printf("    bad entry %zu: \"%s\" (expected to contain \"%s\")\n", i, d, bad[i].want);
        assert_non_null(strstr(d, bad[i].want));
        vxGetLookupTable(n, out);
        assert_memory_equal(out, b, cnt * sizeof *b);
    }
    /* A table whose length is not a multiple of the 64-float runs. */
    for (size_t k = 0; k < 4 * 21; k++)
        a[k] = 0.75f;
    a[4 * 20 + 1] = NAN;
    vxLookupTable(21, VX_FLOAT, a);
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    assert_non_null(strstr(vxuErrorDetail(), "entry 20 channel 1 is nan"));
    a[4 * 20 + 1] = 0.5f;
    vxLookupTable(21, VX_FLOAT, a);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxGetLookupTable(22, out);
    assert_memory_equal(out, a, 4 * 21 * sizeof *a);
    assert_memory_equal(out + 4 * 21, b + 4 * 21, 4 * sizeof *b);
    free(a); free(b); free(out);
    vxDestroyContext(ctx);
}

/* ---- matrices ---- */

static void test_matrix_stack(void **state)
{
    (void)state;
    VXcontext *ctx = ref_context(8, 8);
    const vx_state *s = vx_context_state(ctx);
    double m[16], e[16];

    vxTranslated(1, 2, 3);
    vx_mat_identity(e);
    e[12] = 1; e[13] = 2; e[14] = 3;
    assert_mat_near(s->modelview, e, 0);
    vxPushMatrix();
    vxScaled(2, 3, 4);                          /* M = T * S */
    vxGetDoublev(VX_MODELVIEW_MATRIX, m);
    e[0] = 2; e[5] = 3; e[10] = 4;
    assert_mat_near(m, e, 0);
    vxRotated(90, 0, 0, 1);                     /* x -> y */
    double p[4] = { 1, 0, 0, 1 }, q[4];
    vx_mat_apply(s->modelview, p, q);
    assert_true(fabs(q[0] - 1) < 1e-12 && fabs(q[1] - 5) < 1e-12 && fabs(q[2] - 3) < 1e-12);
    VXint d;
    vxGetIntegerv(VX_MODELVIEW_STACK_DEPTH, &d); assert_int_equal(d, 2);
    vxPopMatrix();
    vx_mat_identity(e);
    e[12] = 1; e[13] = 2; e[14] = 3;
    assert_mat_near(s->modelview, e, 0);
    vxRotated(45, 0, 0, 0);                     /* zero axis: no change */
    assert_mat_near(s->modelview, e, 0);

    /* Projection is separate; ortho and frustum as glOrtho/glFrustum. */
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-1, 3, -2, 2, 1, 5);
    double o[16] = { 0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, -0.5, 0, -0.5, 0, -1.5, 1 };
    assert_mat_near(s->projection, o, 1e-15);
    vxLoadIdentity();
    vxFrustum(-1, 1, -1, 1, 1, 3);
    double f[16] = { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -2, -1, 0, 0, -3, 0 };
    assert_mat_near(s->projection, f, 1e-15);
    vxLoadMatrixd(o);
    vxMultMatrixd(f);
    vx_mat_mul(m, o, f);
    assert_mat_near(s->projection, m, 0);
    assert_mat_near(s->modelview, e, 0);        /* untouched by projection calls */
    for (int i = 0; i < 31; i++)
        vxPushMatrix();
    vxGetIntegerv(VX_PROJECTION_STACK_DEPTH, &d); assert_int_equal(d, 32);
    vxLoadIdentity();
    for (int i = 0; i < 31; i++)
        vxPopMatrix();
    assert_mat_near(s->projection, m, 0);
    assert_int_equal(vxGetError(), VX_NO_ERROR);

    /* A light position is transformed by the modelview at the call only. */
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxTranslated(0, 0, -10);
    const float lp[4] = { 1, 2, 3, 1 };
    vxLightfv(VX_LIGHT0 + 2, VX_POSITION, lp);
    vxLoadIdentity();
    float g[4];
    vxGetLightfv(VX_LIGHT0 + 2, VX_POSITION, g);
    assert_true(g[0] == 1 && g[1] == 2 && g[2] == -7 && g[3] == 1);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxDestroyContext(ctx);
}

static void test_vx_math(void **state)
{
    (void)state;
    double m[16], inv[16], prod[16], id[16];
    vx_mat_identity(m);
    vx_mat_translate(m, 3, -2, 7);
    vx_mat_rotate(m, 33, 1, 2, 3);
    vx_mat_scale(m, 2, 0.5, 4);
    assert_true(vx_mat_invert(inv, m));
    vx_mat_mul(prod, m, inv);
    vx_mat_identity(id);
    assert_mat_near(prod, id, 1e-12);
    vx_mat_mul(m, m, id);                       /* out may alias */
    vx_mat_mul(prod, inv, m);
    assert_mat_near(prod, id, 1e-12);
    double sing[16] = { 0 };
    assert_false(vx_mat_invert(inv, sing));
    assert_false(vx_mat_ortho(m, 1, 1, 0, 1, 0, 1));
    assert_false(vx_mat_frustum(m, -1, 1, -1, 1, -1, 1));

    double n3[9];
    vx_mat_identity(m);
    vx_mat_scale(m, 2, 4, 8);
    assert_true(vx_mat_normal_matrix(n3, m));
    assert_true(n3[0] == 0.5 && n3[4] == 0.25 && n3[8] == 0.125 && n3[1] == 0 && n3[3] == 0);
    /* For a rotation the normal matrix is the rotation itself (row-major). */
    vx_mat_identity(m);
    vx_mat_rotate(m, 90, 0, 0, 1);
    assert_true(vx_mat_normal_matrix(n3, m));
    assert_true(fabs(n3[1] - m[4]) < 1e-15 && fabs(n3[3] - m[1]) < 1e-15);
    assert_false(vx_mat_normal_matrix(n3, sing));

    double v[3] = { 3, 4, 12 };
    assert_true(vx_len3(v) == 13.0);
    assert_true(vx_dot3(v, v) == 169.0);
    assert_true(vx_normalize3(v) == 13.0);
    assert_true(fabs(vx_len3(v) - 1.0) < 1e-15);
    double z[3] = { 0, 0, 0 };
    assert_true(vx_normalize3(z) == 0.0 && z[0] == 0.0);
}

/* ---- contexts and threads ---- */

static void *thread_body(void *arg)
{
    int *result = arg;
    result[0] = vxGetCurrentContext() == NULL;              /* none in a new thread */
    result[1] = vxGetError() == VX_INVALID_OPERATION;
    VXcontext *c = vxCreateContext(NULL, 4, 4, NULL);
    result[2] = c != NULL && vxGetCurrentContext() == c;
    vxSampleDistance(3.0);
    VXdouble d = 0;
    vxGetDoublev(VX_SAMPLE_DISTANCE, &d);
    result[3] = d == 3.0;
    vxDestroyContext(c);
    return NULL;
}

static void test_contexts(void **state)
{
    (void)state;
    assert_null(vxCreateContext(NULL, 0, 8, NULL));
    assert_non_null(strstr(vxCreateError(), "0x8"));
    assert_null(vxCreateContext("reference", 8, 4097, NULL));
    assert_null(vxCreateContext("/nonexistent/machine.ini", 8, 8, NULL));
    printf("unknown machine: %s\n", vxCreateError());
    assert_true(strlen(vxCreateError()) > 0);
    static const char *const bad_settings[] = { "reference.nonsense=1", NULL };
    assert_null(vxCreateContext(NULL, 8, 8, bad_settings));
    printf("bad setting: %s\n", vxCreateError());

    VXcontext *a = ref_context(8, 8);
    VXcontext *b = ref_context(4, 4);
    assert_ptr_equal(vxGetCurrentContext(), b);
    vxSampleDistance(0.5);
    vxEnable(0x1234);                           /* error on b only */
    vxMakeCurrent(a);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    VXdouble d;
    vxGetDoublev(VX_SAMPLE_DISTANCE, &d);
    assert_true(d == 1.0);
    vxMakeCurrent(b);
    assert_int_equal(vxGetError(), VX_INVALID_ENUM);
    vxGetDoublev(VX_SAMPLE_DISTANCE, &d);
    assert_true(d == 0.5);
    assert_ptr_equal(vx_context_state(b)->lut, vx_context_state(b)->lut);
    assert_non_null(vx_context_backend(b));
    assert_null(vx_context_state(NULL));
    assert_null(vx_context_backend(NULL));
    vxDestroyContext(b);                        /* current: none is */
    assert_null(vxGetCurrentContext());
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    vxSampleDistance(2.0);                      /* no context: nothing */
    vxMakeCurrent(a);
    vxGetDoublev(VX_SAMPLE_DISTANCE, &d);
    assert_true(d == 1.0);
    vxDestroyContext(NULL);                     /* harmless */
    vxDestroyContext(b);                        /* already gone: ignored */
    assert_ptr_equal(vxGetCurrentContext(), a);

    int result[4] = { 0 };
    pthread_t t;
    assert_int_equal(pthread_create(&t, NULL, thread_body, result), 0);
    pthread_join(t, NULL);
    assert_true(result[0] && result[1] && result[2] && result[3]);
    assert_ptr_equal(vxGetCurrentContext(), a); /* the other thread did not touch ours */
    vxDestroyContext(a);

    for (VXenum e = VX_INVALID_ENUM; e <= VX_OUT_OF_MEMORY; e++)
        assert_string_not_equal(vxErrorString(e), "unknown error");
    assert_string_equal(vxErrorString(VX_NO_ERROR), "no error");
    assert_string_equal(vxErrorString(0x1234), "unknown error");
}

/* ---- dispatch to a backend: a fake that records what it is handed ---- */

typedef struct fake_backend {
    vx_backend base;
    vx_caps    caps;
    int        clears, volumes, tris, reads, frames, finishes, destroys;
    VXbitfield last_clear;
    VXenum     fail_with;
    int        last_count;
    bool       last_sizes_null;
    float      nrm[3], col[8];
    int        tri_count;
} fake_backend;

static fake_backend *fb_of(vx_backend *b) { return (fake_backend *)b; }
static void fk_destroy(vx_backend *b) { fb_of(b)->destroys++; }
static void fk_caps(vx_backend *b, vx_caps *out) { *out = fb_of(b)->caps; }
static VXenum fk_clear(vx_backend *b, const vx_state *s, VXbitfield mask)
{
    (void)s;
    fb_of(b)->clears++;
    fb_of(b)->last_clear = mask;
    return fb_of(b)->fail_with;
}
static VXenum fk_volume(vx_backend *b, const vx_state *s, const vx_block_list *bl)
{
    (void)s;
    fake_backend *f = fb_of(b);
    f->volumes++;
    f->last_count = bl->count;
    f->last_sizes_null = bl->size == NULL;
    return f->fail_with;
}
static VXenum fk_tris(vx_backend *b, const vx_state *s, const vx_tri_batch *t)
{
    (void)s;
    fake_backend *f = fb_of(b);
    f->tris++;
    f->tri_count = t->count;
    memcpy(f->nrm, t->nrm, sizeof f->nrm);
    memcpy(f->col, t->col, sizeof f->col);
    return f->fail_with;
}
static VXenum fk_read(vx_backend *b, int x, int y, int w, int h, VXenum format, VXenum type, void *out)
{
    (void)x; (void)y; (void)format; (void)type;
    fb_of(b)->reads++;
    memset(out, 0x5a, (size_t)w * h);
    return VX_NO_ERROR;
}
static VXenum fk_end(vx_backend *b) { fb_of(b)->frames++; return VX_NO_ERROR; }
static VXenum fk_finish(vx_backend *b) { fb_of(b)->finishes++; return VX_NO_ERROR; }
static const char *fk_msg(vx_backend *b) { (void)b; return "fake: no memory for the test"; }

static const vx_backend_ops k_fake_ops = {
    .abi = VX_BACKEND_ABI, .size = sizeof(vx_backend_ops), .name = "fake",
    .capabilities = VX_BACKEND_CAP_IMAGE, .destroy = fk_destroy, .caps = fk_caps, .clear = fk_clear,
    .draw_volume = fk_volume, .draw_triangles = fk_tris, .read_pixels = fk_read, .end_frame = fk_end,
    .finish = fk_finish, .last_message = fk_msg
};

static void fake_init(fake_backend *f)
{
    memset(f, 0, sizeof *f);
    f->base.ops = &k_fake_ops;
    f->caps.renderer = "fake machine";
    f->caps.block = 8;
    f->caps.lut_size = 65536;
    f->caps.max_volume_dim = 64;
    f->caps.max_volume_voxels = 100000;
    f->caps.max_viewport[0] = 32;
    f->caps.max_viewport[1] = 16;
}

static void test_backend_dispatch(void **state)
{
    (void)state;
    static fake_backend f;
    fake_init(&f);
    VXcontext *ctx = vx_context_create(&f.base, 8, 8);
    assert_non_null(ctx);
    assert_ptr_equal(vxGetCurrentContext(), ctx);
    assert_ptr_equal(vx_context_backend(ctx), &f.base);
    assert_string_equal(vxGetString(VX_RENDERER), "fake machine");
    VXint iv[2];
    vxGetIntegerv(VX_BLOCK_SIZE, iv); assert_int_equal(iv[0], 8);
    vxGetIntegerv(VX_MAX_VOLUME_SIZE, iv); assert_int_equal(iv[0], 64);
    vxGetIntegerv(VX_MAX_VIEWPORT_DIMS, iv); assert_true(iv[0] == 32 && iv[1] == 16);
    vxVolumeSize(50, 50, 50);                   /* 125000 > 100000 voxels */
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);
    vxVolumeSize(65, 1, 1);
    assert_int_equal(vxGetError(), VX_INVALID_VALUE);

    vxClear(0);                                 /* nothing to clear: no call */
    assert_int_equal(f.clears, 0);
    vxClear(VX_DEPTH_BUFFER_BIT);
    assert_int_equal(f.clears, 1);
    assert_int_equal(f.last_clear, VX_DEPTH_BUFFER_BIT);

    /* All blocks skipped: NULL pointers are fine and nothing is decoded. */
    vxVolumeSize(20, 9, 1);                     /* 3x2x1 blocks of 8 */
    const void *ptrs[6] = { NULL };
    VXenum acts[6] = { VX_SKIP, VX_SKIP, VX_SKIP, VX_SKIP, VX_SKIP, VX_SKIP };
    vxDrawVolume(6, ptrs, acts, NULL);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    assert_int_equal(f.volumes, 1);
    assert_int_equal(f.last_count, 6);
    assert_true(f.last_sizes_null);

    /* Defaults for NULL normals and colours; colours clamp. */
    const float pos[9] = { 0, 0, 0, 1, 0, 0, 0, 1, 0 };
    vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
    assert_int_equal(f.tris, 1);
    assert_true(f.nrm[0] == 0 && f.nrm[1] == 0 && f.nrm[2] == 1);
    assert_true(f.col[0] == 1 && f.col[3] == 1 && f.col[7] == 1);
    const float col[12] = { 2, -1, 0.5f, 1, 0, 0, 0, 0, 1, 1, 1, 1 };
    vxDrawTriangles(VX_TRIANGLE_STRIP, 3, pos, pos, col);
    assert_true(f.col[0] == 1 && f.col[1] == 0 && f.col[2] == 0.5f);
    vxDrawTriangles(VX_TRIANGLES, 0, NULL, NULL, NULL);     /* nothing: no call */
    assert_int_equal(f.tris, 2);

    uint8_t px[16];
    vxReadPixels(0, 0, 2, 2, VX_RGBA, VX_UNSIGNED_BYTE, px);
    assert_int_equal(f.reads, 1);
    vxReadPixels(8, 8, 0, 0, VX_RGBA, VX_UNSIGNED_BYTE, NULL);  /* empty: no call */
    assert_int_equal(f.reads, 1);
    vxSwapBuffers();
    vxSwapBuffers();
    vxFinish();
    assert_int_equal(f.frames, 2);
    assert_int_equal(f.finishes, 1);
    assert_int_equal(vxGetError(), VX_NO_ERROR);

    /* Backend errors become the context's error, with the backend's message. */
    f.fail_with = VX_OUT_OF_MEMORY;
    vxDrawVolume(6, ptrs, acts, NULL);
    assert_int_equal(vxGetError(), VX_OUT_OF_MEMORY);
    assert_non_null(strstr(vxuErrorDetail(), "fake: no memory"));
    vxClear(VX_COLOR_BUFFER_BIT);
    assert_int_equal(vxGetError(), VX_OUT_OF_MEMORY);
    vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
    assert_int_equal(vxGetError(), VX_OUT_OF_MEMORY);
    vxDestroyContext(ctx);
    assert_int_equal(f.destroys, 1);

    /* Capabilities the API cannot work with refuse the context (and free the backend). */
    const char *why[4];
    for (int k = 0; k < 4; k++) {
        fake_init(&f);
        if (k == 0) f.caps.block = 0;
        if (k == 1) f.caps.lut_size = 65535;
        if (k == 2) f.caps.max_volume_dim = 0;
        if (k == 3) f.caps.max_viewport[1] = 0;
        assert_null(vx_context_create(&f.base, 8, 8));
        assert_int_equal(f.destroys, 1);
        why[k] = vxCreateError();
        printf("bad caps %d: %s\n", k, why[k]);
        assert_non_null(strstr(why[k], "fake"));
    }
    fake_init(&f);
    assert_null(vx_context_create(&f.base, 9000, 8));
    assert_int_equal(f.destroys, 1);
    assert_null(vx_context_create(NULL, 8, 8));
}

/* ---- capture hooks: a fake sink sees every call, before validation ---- */

typedef struct rec_entry {
    vx_opcode op;
    vx_capture_args a;
    int nblobs;
    size_t bytes[8];
    uint8_t first[8];
} rec_entry;

static rec_entry g_rec[64];
static int g_nrec, g_frames;
static uint64_t g_frame_ctx;

static void sink_record(void *ctx, vx_opcode op, const vx_capture_args *a,
                        const vx_capture_blob *blobs, int nblobs)
{
    (void)ctx;
    if (g_nrec >= 64)
        return;
    rec_entry *e = &g_rec[g_nrec++];
    e->op = op;
    e->a = *a;
    e->nblobs = nblobs;
    for (int i = 0; i < nblobs && i < 8; i++) {
        e->bytes[i] = blobs[i].bytes;
        e->first[i] = blobs[i].bytes ? ((const uint8_t *)blobs[i].data)[0] : 0;
    }
}

static void sink_frame(void *ctx, uint64_t context)
{
    (void)ctx;
    g_frames++;
    g_frame_ctx = context;
}

static void test_capture_hooks(void **state)
{
    (void)state;
    /* A real recorder (VX_TRACE set by whoever runs the suite) is put aside and back. */
    vx_capture_sink *real = vx_capture;
    vx_capture = NULL;
    assert_int_equal(vxBeginCapture(NULL), VX_INVALID_VALUE);
    assert_int_equal(vxEndCapture(), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "no capture"));

    static vx_capture_sink sink = { sink_record, sink_frame, NULL, NULL };
    g_nrec = g_frames = 0;
    vx_capture = &sink;
    assert_int_equal(vxBeginCapture("/tmp/x.vxt"), VX_INVALID_OPERATION);  /* already active */
    vxMakeCurrent(NULL);
    vxEnable(VX_BLEND);                         /* no context: recorded, context 0 */
    static const char *const settings[] = { "reference.block=4", NULL };
    VXcontext *ctx = vxCreateContext("reference", 8, 8, settings);
    assert_non_null(ctx);
    uint64_t id = vx_context_id(ctx);
    assert_true(id > 0);
    vxSampleDistance(-1.0);                     /* invalid: still recorded */
    VXenum e = vxGetError();
    vxVolumeSize(8, 4, 4);
    uint8_t blk0[64], blk1[64], mask[16];
    memset(blk0, 7, sizeof blk0);
    memset(blk1, 9, sizeof blk1);
    memset(mask, 0xff, sizeof mask);
    const void *ptrs[2] = { blk0, blk1 };
    VXenum acts[2] = { VX_RENDER_UNCOMPRESSED, VX_SKIP };
    vxVisibilityMask(mask);
    vxEnable(VX_VISIBILITY_TEST);
    vxDrawVolume(2, ptrs, acts, NULL);
    const float lut[8] = { 0.5f, 0, 0, 0, 0, 0, 0, 0 };
    vxLookupTable(2, VX_FLOAT, lut);
    const float pos[9] = { 3, 0, 0, 1, 0, 0, 0, 1, 0 };
    vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
    VXint vp[4];
    vxGetIntegerv(VX_VIEWPORT, vp);
    vxSwapBuffers();
    vxDestroyContext(ctx);
    vx_capture = NULL;
    vxEnable(VX_BLEND);                         /* not recorded any more */
    vx_capture = real;

    int n = 0;
    assert_int_equal(g_rec[n].op, VX_OP_MAKE_CURRENT); assert_int_equal(g_rec[n].a.i[0], 0); n++;
    assert_int_equal(g_rec[n].op, VX_OP_ENABLE);
    assert_int_equal(g_rec[n].a.i[0], VX_BLEND);
    assert_true(g_rec[n].a.context == 0); n++;
    assert_int_equal(g_rec[n].op, VX_OP_CREATE_CONTEXT);
    assert_int_equal(g_rec[n].a.i[0], 8);
    assert_int_equal(g_rec[n].a.i[3], 1);
    assert_true((uint64_t)g_rec[n].a.i[4] == id);
    assert_int_equal(g_rec[n].bytes[0], strlen("reference") + 1);
    assert_int_equal(g_rec[n].bytes[1], strlen(settings[0]) + 1); n++;
    assert_int_equal(g_rec[n].op, VX_OP_SAMPLE_DISTANCE);
    assert_true(g_rec[n].a.d[0] == -1.0);
    assert_true(g_rec[n].a.context == id); n++;
    assert_int_equal(g_rec[n].op, VX_OP_GET_ERROR);
    assert_int_equal(g_rec[n].a.i[0], VX_INVALID_VALUE);
    assert_int_equal(e, VX_INVALID_VALUE); n++;
    assert_int_equal(g_rec[n].op, VX_OP_VOLUME_SIZE);
    assert_true(g_rec[n].a.i[0] == 8 && g_rec[n].a.i[1] == 4 && g_rec[n].a.i[2] == 4); n++;
    assert_int_equal(g_rec[n].op, VX_OP_VISIBILITY_MASK); assert_int_equal(g_rec[n].a.i[0], 1); n++;
    assert_int_equal(g_rec[n].op, VX_OP_ENABLE); n++;
    assert_int_equal(g_rec[n].op, VX_OP_DRAW_VOLUME);
    assert_int_equal(g_rec[n].a.i[0], 2);
    assert_int_equal(g_rec[n].a.i[4], 1);       /* arrays recorded */
    assert_int_equal(g_rec[n].a.i[5], 1);       /* mask recorded */
    assert_int_equal(g_rec[n].nblobs, 5);
    assert_int_equal(g_rec[n].bytes[0], 2 * sizeof(VXenum));
    assert_int_equal(g_rec[n].bytes[1], 0);     /* no sizes */
    assert_int_equal(g_rec[n].bytes[2], 16);    /* ceil(8*4*4/8) */
    assert_int_equal(g_rec[n].bytes[3], 64);
    assert_int_equal(g_rec[n].first[3], 7);
    assert_int_equal(g_rec[n].bytes[4], 0);     /* skipped */
    n++;
    assert_int_equal(g_rec[n].op, VX_OP_LOOKUP_TABLE);
    assert_int_equal(g_rec[n].bytes[0], 8 * sizeof(float)); n++;
    assert_int_equal(g_rec[n].op, VX_OP_DRAW_TRIANGLES);
    assert_int_equal(g_rec[n].bytes[0], 9 * sizeof(float));
    assert_int_equal(g_rec[n].first[0], ((const uint8_t *)pos)[0]);
    assert_int_equal(g_rec[n].bytes[1], 0); n++;
    assert_int_equal(g_rec[n].op, VX_OP_GET_INTEGERV);
    assert_int_equal(g_rec[n].a.i[2], 4);
    assert_true(g_rec[n].a.d[2] == 8.0); n++;
    assert_int_equal(g_rec[n].op, VX_OP_SWAP_BUFFERS); n++;
    assert_int_equal(g_rec[n].op, VX_OP_DESTROY_CONTEXT);
    assert_true((uint64_t)g_rec[n].a.i[0] == id); n++;
    assert_int_equal(g_nrec, n);
    assert_int_equal(g_frames, 1);
    assert_true(g_frame_ctx == id);
}

/* Context creation refuses what it cannot build, and says why. */
static void test_create_errors(void **state)
{
    (void)state;
    static const struct { const char *machine; int w, h; const char *needle; } bad[] = {
        {"", 8, 8, "empty machine name"},
        {"no/such/machine.ini", 8, 8, "no/such/machine.ini"},
        {"reference", 0, 8, "drawable"},
        {"reference", 8, 5000, "drawable"},
        {"vis48xp", -1, 8, "drawable"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        VXcontext *c = vxCreateContext(bad[i].machine, bad[i].w, bad[i].h, NULL);
        printf("vxCreateContext(\"%s\", %d, %d): %s\n", bad[i].machine, bad[i].w, bad[i].h, vxCreateError());
        assert_null(c);
        assert_non_null(strstr(vxCreateError(), bad[i].needle));
    }
    const char *sets[] = {"reference.nosuch=1", NULL};
    assert_null(vxCreateContext("reference", 8, 8, sets));
    printf("reference with a bad setting: %s\n", vxCreateError());
}

/* A backend whose vxFinish cannot complete (a stalled stream): vxFinish
** reports its error and message, as any call does. */
static VXenum stalled_finish(vx_backend *b)
{
    (void)b;
    return VX_INVALID_OPERATION;
}

static const char *stalled_message(vx_backend *b)
{
    (void)b;
    return "stream stalled: 3 commands awaiting cache slots";
}

static void test_finish_error(void **st)
{
    (void)st;
    VXcontext *c = vxCreateContext("reference", 8, 8, NULL);
    assert_non_null(c);
    vxMakeCurrent(c);
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vx_backend *be = vx_context_backend(c);
    const vx_backend_ops *saved = be->ops;
    vx_backend_ops stalled = *saved;
    stalled.finish = stalled_finish;
    stalled.last_message = stalled_message;
    be->ops = &stalled;
    vxFinish();
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    printf("    vxFinish on a stalled backend: %s\n", vxuErrorDetail());
    assert_non_null(strstr(vxuErrorDetail(), "vxFinish"));
    assert_non_null(strstr(vxuErrorDetail(), "stalled"));
    be->ops = saved;
    vxDestroyContext(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_create_errors),
        cmocka_unit_test(test_setters),
        cmocka_unit_test(test_clamps_and_conversions),
        cmocka_unit_test(test_lut_large),
        cmocka_unit_test(test_matrix_stack),
        cmocka_unit_test(test_vx_math),
        cmocka_unit_test(test_contexts),
        cmocka_unit_test(test_backend_dispatch),
        cmocka_unit_test(test_capture_hooks),
        cmocka_unit_test(test_finish_error),
    };
    return cmocka_run_group_tests_name("api_state", tests, NULL, NULL);
}
