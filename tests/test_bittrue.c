/*
** tests/test_bittrue.c -- the bit-true datapath (chips/volchip_datapath.c + the
** frame buffer chips/raster_fb.c) against the float64 reference renderer
** (api/reference.c), image by image. Bounds (accuracy-references.md, "Image
** comparison"): at default precision max error <= 2 LSB of the 8-bit read-back and
** PSNR >= 48 dB on every scene, and per channel the bias (mean signed error) and RMS
** error within the bounds of the rounding analysis, at the read-back and at the
** datapath's color_bits (tests/bittrue_dual.h, docs/datapath.md "Accuracy gates"),
** so a small systematic error (a truncation, a scale of 0.996) fails; `make mutate`
** plants such defects and shows this suite catches each. Maximum intensity
** projection with nearest interpolation exactly equal. Precision experiments must
** change the image (the full-scale precision table is tests/test_precision_table.c).
**
** A test backend draws every API call into both frame buffers, so one sequence of
** ordinary API calls (the built-in scenes of sim/cmd/scenes.c at reduced scale, and
** small procedural scenes built here) feeds both renderers identically.
*/
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "api/reference.h"
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "api/vx_blocks.h"
#include "chips/raster_fb.h"
#include "chips/volchip_datapath.h"
#include "sim/cmd/scenes.h"
#include "tests/bittrue_dual.h"


/* ---------------------------------------------------------------- built-in scenes */

static void test_builtin_scenes(void **st)
{
    (void)st;
    for (size_t i = 0; i < vxs_scene_count(); i++) {
        const vxs_scene_info *inf = vxs_scene_at(i);
        VXcontext *ctx;
        dual *d = dual_new(96, 96, 32, NULL, &ctx);
        char err[256];
        vxs_scene *sc = vxs_scene_create(inf->name, 4, err, sizeof err);
        assert_non_null(sc);
        /* a second (rotated) frame for the shaded and the mixed scene */
        int frames = strcmp(inf->name, "head") == 0 || strcmp(inf->name, "mixed") == 0 ? 2 : 1;
        for (int f = 0; f < frames; f++) {
            vxs_scene_frame(sc, f, inf->frames);
            assert_int_equal(vxGetError(), VX_NO_ERROR);
            char name[96];
            snprintf(name, sizeof name, "built-in %s (scale 1/4) frame %d:", inf->name, f);
            check_bounds(name, compare(d));
            long nz = nonzero_pixels(d);
            printf("      %ld of %d pixels not background\n", nz, 96 * 96);
            assert_true(nz > 50);
        }
        vxs_scene_destroy(sc);
        vxDestroyContext(ctx);
    }
}

typedef struct head_case {
    const char *name;
    VXenum      fmt;
    bool        persp, f2b;
    double      sp[3], d;
    float       shininess;
} head_case;

/* Shaded head: intensity x gradient-magnitude LUT, two lights, at 8, 12, 16 bits. */
static metrics run_head(const head_case *hc, const dp_precision *p, int size, dual **dout,
                        VXcontext **cout)
{
    int n = 48;
    VXcontext *ctx;
    dual *d = dual_new(size, size, 16, p, &ctx);
    vol v;
    vol_build(&v, V_HEAD, hc->fmt, n, 16);
    float *lut = calloc(65536 * 4, sizeof(float));
    lut_head(lut);
    vxClearColor(0, 0, 0, 0);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    view(n, hc->sp, hc->persp, 35, 20);
    vxLookupTable(65536, VX_FLOAT, lut);
    vxVolumeFormat(hc->fmt);
    vxClassifyField(VX_INTENSITY, 8, 8);            /* left-aligned: the top 8 bits */
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 8, 0);
    vxGradientf(VX_GRADIENT_MAGNITUDE_SCALE, 4.0);
    vxSampleDistance(hc->d);
    lights(hc->shininess);
    compositing(hc->f2b);
    vol_draw(&v);
    metrics m = compare(d);
    assert_true(nonzero_pixels(d) > size * size / 20);
    free(lut);
    vxuFreeBlocks(&v.b);
    if (dout) {
        *dout = d;
        *cout = ctx;
    } else {
        vxDestroyContext(ctx);
    }
    return m;
}

static const head_case head_cases[] = {
    { "head 8-bit, ortho, front to back:", VX_INTENSITY8, false, true, { 1, 1, 1 }, 1.0, 20 },
    { "head 12-bit, perspective, back to front:", VX_INTENSITY12, true, false, { 1, 1, 1 }, 1.0, 20 },
    { "head 16-bit, spacing 1/1.25/0.8, d 0.6, f2b:", VX_INTENSITY16, false, true, { 1, 1.25, 0.8 }, 0.6, 64 },
    { "head 8-bit, perspective, f2b, shininess 128:", VX_INTENSITY8, true, true, { 1, 1, 1 }, 1.0, 128 },
};

static void test_head_scenes(void **st)
{
    (void)st;
    for (size_t i = 0; i < sizeof head_cases / sizeof head_cases[0]; i++)
        check_bounds(head_cases[i].name, run_head(&head_cases[i], NULL, 96, NULL, NULL));
}

/* MIP: blend equation MAX; nearest interpolation must match exactly (and be the same
** front to back and back to front: MIP is order independent), trilinear within
** bounds. The LUT is given in bytes, colour and alpha multiples of 1/255. */
static void test_mip(void **st)
{
    (void)st;
    int n = 48;
    vol v;
    vol_build(&v, V_VESSELS, VX_INTENSITY8, n, 16);
    uint8_t *lut = malloc(65536 * 4);
    for (int i = 0; i < 65536; i++) {
        int t = i >> 8;
        lut[4 * i] = (uint8_t)t;
        lut[4 * i + 1] = (uint8_t)(t * 3 / 4);
        lut[4 * i + 2] = (uint8_t)(255 - t);
        lut[4 * i + 3] = (uint8_t)(t < 20 ? 0 : t);
    }
    static const double one[3] = { 1, 1, 1 };
    uint16_t *img[2] = { NULL, NULL };
    for (int interp = 0; interp < 2; interp++)
        for (int f2b = 0; f2b < 2; f2b++) {
            VXcontext *ctx;
            dual *d = dual_new(96, 96, 16, NULL, &ctx);
            vxClear(VX_COLOR_BUFFER_BIT);
            view(n, one, f2b, 50, 30);
            vxLookupTable(65536, VX_UNSIGNED_BYTE, lut);
            vxClassifyField(VX_INTENSITY, 8, 8);
            vxInterpolation(interp ? VX_TRILINEAR : VX_NEAREST);
            vxEnable(VX_BLEND);
            vxBlendFunc(VX_ONE, VX_ONE);
            vxBlendEquation(VX_MAX);
            vxOrdering(f2b ? VX_FRONT_TO_BACK : VX_BACK_TO_FRONT);
            vxDisable(VX_EARLY_RAY_TERMINATION);
            vol_draw(&v);
            metrics m = compare(d);
            char name[80];
            snprintf(name, sizeof name, "MIP %s, %s:", interp ? "trilinear" : "nearest",
                     f2b ? "perspective, f2b" : "ortho, b2f");
            report(name, m);
            assert_true(nonzero_pixels(d) > 300);
            if (interp == 0) {
                printf("      nearest: %ld channels differ (must be 0: exact)\n", m.differ);
                assert_int_equal(m.differ, 0);
            } else {
                assert_true(m.maxe <= MAX_LSB && m.psnr >= MIN_PSNR);
            }
            vxDestroyContext(ctx);
        }
    /* order independence: the same view in both orders, bit for bit */
    for (int f2b = 0; f2b < 2; f2b++) {
        VXcontext *ctx;
        dual *d = dual_new(64, 64, 16, NULL, &ctx);
        view(n, one, false, 20, 10);
        vxLookupTable(65536, VX_UNSIGNED_BYTE, lut);
        vxClassifyField(VX_INTENSITY, 8, 8);
        vxEnable(VX_BLEND);
        vxBlendEquation(VX_MAX);
        vxOrdering(f2b ? VX_FRONT_TO_BACK : VX_BACK_TO_FRONT);
        vxDisable(VX_EARLY_RAY_TERMINATION);
        vol_draw(&v);
        img[f2b] = malloc(64 * 64 * 4 * sizeof(uint16_t));
        memcpy(img[f2b], d->fb->rgba, 64 * 64 * 4 * sizeof(uint16_t));
        vxDestroyContext(ctx);
    }
    assert_memory_equal(img[0], img[1], 64 * 64 * 4 * sizeof(uint16_t));
    printf("    MIP trilinear: front to back == back to front, bit for bit\n");
    free(img[0]);
    free(img[1]);
    free(lut);
    vxuFreeBlocks(&v.b);
}

/* Labels through the index field: index << 8 | intensity. */
static void test_labels(void **st)
{
    (void)st;
    int n = 48;
    vol v;
    vol_build(&v, V_LABELS, VX_INTENSITY8_INDEX8, n, 16);
    float *lut = calloc(65536 * 4, sizeof(float));
    static const float col[4][3] = { { 0, 0, 0 }, { 0.9f, 0.3f, 0.2f }, { 0.2f, 0.85f, 0.3f }, { 0.3f, 0.4f, 0.95f } };
    for (int L = 0; L < 4; L++)
        for (int I = 0; I < 256; I++) {
            float *e = lut + 4 * (L << 8 | I);
            e[0] = col[L][0]; e[1] = col[L][1]; e[2] = col[L][2];
            e[3] = L && I > 100 ? 0.02f + 0.1f * (float)I / 255.0f : 0.0f;
        }
    static const double one[3] = { 1, 1, 1 };
    for (int f2b = 0; f2b < 2; f2b++) {
        VXcontext *ctx;
        dual *d = dual_new(96, 96, 16, NULL, &ctx);
        vxClearColor(0.1f, 0.1f, 0.15f, f2b ? 0.0f : 1.0f);
        vxClear(VX_COLOR_BUFFER_BIT);
        view(n, one, f2b, 60, 15);
        vxLookupTable(65536, VX_FLOAT, lut);
        vxVolumeFormat(VX_INTENSITY8_INDEX8);
        vxClassifyField(VX_INDEX, 8, 8);
        vxClassifyField(VX_INTENSITY, 8, 0);
        compositing(f2b);
        vol_draw(&v);
        check_bounds(f2b ? "labels (index field), perspective, f2b:" : "labels (index field), ortho, b2f:",
                     compare(d));
        vxDestroyContext(ctx);
    }
    free(lut);
    vxuFreeBlocks(&v.b);
}

/* Opaque lit geometry first (depth written), then the volume depth-tested. */
static metrics run_mixed(bool f2b, const dp_precision *p)
{
    int n = 48;
    VXcontext *ctx;
    dual *d = dual_new(96, 96, 16, p, &ctx);
    vol v;
    vol_build(&v, V_HEAD, VX_INTENSITY8, n, 16);
    float *lut = calloc(65536 * 4, sizeof(float));
    for (int i = 0; i < 65536; i++) {
        double t = (i >> 8) / 255.0;
        lut[4 * i] = (float)(0.3 + 0.7 * t);
        lut[4 * i + 1] = (float)(0.8 - 0.5 * t);
        lut[4 * i + 2] = (float)(1 - t);
        lut[4 * i + 3] = (float)(t > 0.1 ? 0.03 + 0.1 * t * t : 0);
    }
    static const double one[3] = { 1, 1, 1 };
    vxClearColor(0, 0, 0, 0);
    vxEnable(VX_DEPTH_TEST);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    view(n, one, false, 30, 25);
    lights(30);
    /* a tilted opaque quad cutting the volume, and a triangle in front of part of it */
    vxDisable(VX_BLEND);
    vxDepthMask(VX_TRUE);
    mixed_geometry(n);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxDisable(VX_LIGHTING);
    vxDepthMask(VX_FALSE);
    vxLookupTable(65536, VX_FLOAT, lut);
    vxClassifyField(VX_INTENSITY, 8, 8);
    compositing(f2b);
    vol_draw(&v);
    metrics m = compare(d);
    assert_true(nonzero_pixels(d) > 1000);
    free(lut);
    vxuFreeBlocks(&v.b);
    vxDestroyContext(ctx);
    return m;
}

static void test_mixed_geometry(void **st)
{
    (void)st;
    check_bounds("mixed: opaque quad + triangle in volume, b2f:", run_mixed(false, NULL));
    check_bounds("mixed: opaque quad + triangle in volume, f2b:", run_mixed(true, NULL));
}

/* The general lighting path (local viewer, positional light with attenuation,
** two-sided), compressed and skipped blocks, and a visibility mask cut-away. */
static void test_general_lighting_compressed_masked(void **st)
{
    (void)st;
    int n = 40;
    VXcontext *ctx;
    dual *d = dual_new(96, 96, 16, NULL, &ctx);
    vol v;
    vol_build(&v, V_HEAD, VX_INTENSITY16, n, 16);
    assert_int_equal(vxuCompressBlocks(&v.b), VX_NO_ERROR);
    v.b.actions[0] = VX_SKIP;
    v.b.actions[5] = VX_SKIP;
    size_t nv = (size_t)n * n * n;
    uint8_t *mask = calloc((nv + 7) / 8, 1);
    for (size_t i = 0; i < nv; i++) {
        int x = (int)(i % n), z = (int)(i / ((size_t)n * n));
        if (!(x > n / 2 && z > n / 2))                /* cut away one quadrant */
            mask[i >> 3] |= (uint8_t)(1u << (i & 7));
    }
    float *lut = calloc(65536 * 4, sizeof(float));
    lut_head(lut);
    static const double one[3] = { 1, 1, 1 };
    vxClear(VX_COLOR_BUFFER_BIT);
    view(n, one, true, 40, 20);
    lights(40);
    float p1[4] = { (float)n, (float)n, (float)n, 1 };
    vxLightfv(VX_LIGHT0 + 1, VX_POSITION, p1);          /* object space, through the modelview */
    vxLightf(VX_LIGHT0 + 1, VX_LINEAR_ATTENUATION, 0.01f);
    vxLightModeli(VX_LIGHT_MODEL_LOCAL_VIEWER, 1);
    vxLightModeli(VX_LIGHT_MODEL_TWO_SIDE, 1);
    vxLookupTable(65536, VX_FLOAT, lut);
    vxVolumeFormat(VX_INTENSITY16);
    vxClassifyField(VX_INTENSITY, 8, 8);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 8, 0);
    vxGradientf(VX_GRADIENT_MAGNITUDE_SCALE, 4.0);
    vxVisibilityMask(mask);
    vxEnable(VX_VISIBILITY_TEST);
    compositing(true);
    vol_draw(&v);
    check_bounds("local viewer, positional light, 2-side, compressed, skipped, masked:", compare(d));
    assert_true(nonzero_pixels(d) > 500);
    vxDestroyContext(ctx);
    free(lut);
    free(mask);
    vxuFreeBlocks(&v.b);
}

/* Field layouts: the API's defaults (16-bit intensity field, ramp LUT), 12-bit data
** with a 4-bit gradient field, and overlapping fields (OR-ed into one index). */
static void test_field_layouts(void **st)
{
    (void)st;
    int n = 40;
    static const double one[3] = { 1, 1, 1 };
    for (int layout = 0; layout < 3; layout++) {
        VXcontext *ctx;
        dual *d = dual_new(64, 64, 16, NULL, &ctx);
        VXenum fmt = layout == 1 ? VX_INTENSITY12 : VX_INTENSITY8;
        vol v;
        vol_build(&v, V_HEAD, fmt, n, 16);
        view(n, one, layout == 2, 15 + 50 * layout, 25);
        float *lut = NULL;
        if (layout > 0) {
            lut = calloc(65536 * 4, sizeof(float));
            for (int i = 0; i < 65536; i++) {
                double t = (i >> 4) / 4095.0, g = (i & 15) / 15.0;
                lut[4 * i] = (float)t;
                lut[4 * i + 1] = (float)(0.5 + 0.5 * g);
                lut[4 * i + 2] = (float)(1 - t);
                lut[4 * i + 3] = (float)(t > 0.1 ? 0.02 + 0.05 * g + 0.05 * t : 0.0);
            }
            vxLookupTable(65536, VX_FLOAT, lut);
        }
        if (layout == 1) {
            vxVolumeFormat(VX_INTENSITY12);
            vxClassifyField(VX_INTENSITY, 12, 4);
            vxClassifyField(VX_GRADIENT_MAGNITUDE, 4, 0);
        } else if (layout == 2) {
            vxClassifyField(VX_INTENSITY, 8, 8);
            vxClassifyField(VX_GRADIENT_MAGNITUDE, 12, 0);      /* bits 8..11 overlap */
            vxGradientf(VX_GRADIENT_MAGNITUDE_SCALE, 3.0);
        }
        vxEnable(VX_BLEND);
        vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
        vol_draw(&v);
        static const char *names[3] = { "API defaults (16-bit field, ramp LUT), b2f:",
                                        "12-bit data, fields 12@4 + gradient 4@0:",
                                        "overlapping fields (8@8 | gradient 12@0):" };
        check_bounds(names[layout], compare(d));
        assert_true(nonzero_pixels(d) > 300);
        free(lut);
        vxuFreeBlocks(&v.b);
        vxDestroyContext(ctx);
    }
}

/* The bias and RMS gates see small systematic errors that the max and PSNR cannot:
** the head image, then the same image with its colour codes scaled by 0.996, with
** half an 8-bit LSB taken off every non-zero code (what a truncating read-back does),
** and with 0.3% added to alpha. Each stays within the max and PSNR bounds and fails
** the gates. (tools/mutate.sh plants such defects in the datapath itself.) */
static void test_gates_catch_small_errors(void **st)
{
    (void)st;
    dual *d;
    VXcontext *c;
    metrics m0 = run_head(&head_cases[0], NULL, 96, &d, &c);
    report("head 8-bit ortho f2b, as rendered:", m0);
    assert_true(within_gates(&m0));
    size_t n = (size_t)d->fb->w * d->fb->h * 4;
    uint16_t *keep = malloc(n * sizeof *keep);
    assert_non_null(keep);
    memcpy(keep, d->fb->rgba, n * sizeof *keep);
    const uint32_t M = d->fb->cmax;
    for (int k = 0; k < 3; k++) {
        for (size_t i = 0; i < n; i++) {
            double v = keep[i];
            if (k == 0 && (i & 3) != 3)
                v = floor(v * 0.996 + 0.5);
            else if (k == 1 && v > 0)
                v = v - (M + 1) / 512.0 < 0 ? 0 : floor(v - (M + 1) / 512.0 + 0.5);
            else if (k == 2 && (i & 3) == 3)
                v = fmin(M, floor(v * 1.003 + 0.5));
            d->fb->rgba[i] = (uint16_t)v;
        }
        static const char *names[3] = { "colours x 0.996:", "every code - 1/2 LSB of 8 bits:",
                                        "alpha x 1.003:" };
        metrics m = compare(d);
        report(names[k], m);
        assert_true(m.maxe <= MAX_LSB && m.psnr >= MIN_PSNR);   /* the old bounds pass */
        assert_false(within_gates(&m));                          /* the gates do not */
    }
    memcpy(d->fb->rgba, keep, n * sizeof *keep);
    free(keep);
    vxDestroyContext(c);
}

/* ---------------------------------------------------------------- precision experiments */

static bool fb_differs(const raster_fb *a, const raster_fb *b)
{
    return memcmp(a->rgba, b->rgba, (size_t)a->w * a->h * 4 * sizeof *a->rgba) != 0;
}

/* Each precision experiment changes the image; the stock 8-bit frame buffer is far
** outside the bound that 16 bits meets. */
static void test_precision_experiments(void **st)
{
    (void)st;
    const head_case *hc = &head_cases[0];
    dp_precision def;
    dp_precision_default(&def);
    dual *d0;
    VXcontext *c0;
    metrics m0 = run_head(hc, &def, 64, &d0, &c0);
    report("default precision (head 8-bit f2b, 64x64):", m0);
    static const struct { const char *key; size_t off; uint64_t value; } ex[] = {
        { "color_bits = 8 (stock VISUALIZE-48XP planes)", offsetof(dp_precision, color_bits), 8 },
        { "color_bits = 12", offsetof(dp_precision, color_bits), 12 },
        { "lut_bits = 12 (VolumePro 500)", offsetof(dp_precision, lut_bits), 12 },
        { "weight_bits = 4", offsetof(dp_precision, weight_bits), 4 },
        { "voxel_bits = 6", offsetof(dp_precision, voxel_bits), 6 },
        { "gradient_bits = 6", offsetof(dp_precision, gradient_bits), 6 },
        { "normal_bits = 8", offsetof(dp_precision, normal_bits), 8 },
        { "light_bits = 6", offsetof(dp_precision, light_bits), 6 },
    };
    for (size_t i = 0; i < sizeof ex / sizeof ex[0]; i++) {
        dp_precision p = def;
        *(uint64_t *)((char *)&p + ex[i].off) = ex[i].value;
        dual *d;
        VXcontext *c;
        metrics m = run_head(hc, &p, 64, &d, &c);
        char name[96];
        snprintf(name, sizeof name, "%s:", ex[i].key);
        report(name, m);
        /* compare at the same 16-bit scale only when the frame buffers agree in width */
        bool changed = d->fb->color_bits != d0->fb->color_bits || fb_differs(d->fb, d0->fb);
        assert_true(changed);
        assert_true(m.rmse > m0.rmse);
        if (ex[i].off == offsetof(dp_precision, color_bits) && ex[i].value == 8)
            assert_true(m.maxe > MAX_LSB);
        vxDestroyContext(c);
    }
    vxDestroyContext(c0);
    /* depth precision shows with geometry */
    dp_precision pz = def;
    pz.z_bits = 10;
    metrics mz = run_mixed(false, &pz), md = run_mixed(false, &def);
    report("mixed, z_bits = 10:", mz);
    assert_true(mz.rmse > md.rmse);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_builtin_scenes),
        cmocka_unit_test(test_head_scenes),
        cmocka_unit_test(test_mip),
        cmocka_unit_test(test_labels),
        cmocka_unit_test(test_mixed_geometry),
        cmocka_unit_test(test_general_lighting_compressed_masked),
        cmocka_unit_test(test_field_layouts),
        cmocka_unit_test(test_gates_catch_small_errors),
        cmocka_unit_test(test_precision_experiments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
