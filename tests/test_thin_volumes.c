/*
** tests/test_thin_volumes.c -- volumes one voxel thick along an axis (docs/pipeline.md,
** "Per pixel: sampling"): such an axis spans the voxel's cell [-s/2, s/2] around its
** centre, so a 1xNxN, Nx1xN or NxNx1 slab renders as a slab of thickness s. Drawn
** through the public API on the reference and on the board (vis48xp), looking along
** the thin axis with a constant LUT, back to front with (ONE, ONE_MINUS_SRC_ALPHA):
** every pixel whose ray crosses the slab composites m samples of opacity-corrected
** alpha, 1 - (1 - a)^(m d / d0), m counted here by hand from the view (T/d, or T/d + 1
** when samples fall on both faces). The board must agree with the reference within
** the bit-true bound, and an N = 2 slab (which has no cell rule) must be as before.
*/
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>
#include "api/voxelator.h"

#define N 8                         /* the slab's other two axes */
#define W 16                        /* drawable: pixel px sees coordinate px - 3.5 */

static const float k_rgb[3] = { 1.0f, 0.5f, 0.25f };

typedef struct thin_case {
    int    axis;                    /* the thin axis */
    double sp;                      /* its spacing */
    double d;                       /* sample distance */
    double off;                     /* eye z = object coordinate + off: the samples' phase */
    VXenum interp;
    int    m;                       /* samples in the cell, counted by hand (0: count them) */
    double rot;                     /* != 0: an oblique view, rotated by rot degrees about (1, 1, 1) */
    int    persp;                   /* with rot: a perspective projection */
} thin_case;

/* Draw the slab on `machine` (settings NULL or a list; rgba, rgb8 NULL for a
** timing-only context); rgba gets the drawable as floats, rgb8 as bytes. Returns the
** frame's summary.samples on the board, 0 on the reference. */
static unsigned long long draw_slab(const char *machine, const char *const *settings, const thin_case *tc,
                                    int nthin, float alpha, float *rgba, uint8_t *rgb8)
{
    VXcontext *ctx = vxCreateContext(machine, W, W, settings);
    assert_non_null(ctx);
    int n[3] = { N, N, N };
    n[tc->axis] = nthin;
    double sp[3] = { 1, 1, 1 };
    sp[tc->axis] = tc->sp;
    vxVolumeSize(n[0], n[1], n[2]);
    vxVolumeSpacing(sp[0], sp[1], sp[2]);
    vxVolumeFormat(VX_INTENSITY8);
    VXint lutn = 0, block = 0;
    vxGetIntegerv(VX_LUT_SIZE, &lutn);
    vxGetIntegerv(VX_BLOCK_SIZE, &block);
    assert_true(lutn > 0 && block > 0);
    float *lut = malloc(sizeof *lut * 4 * (size_t)lutn);
    assert_non_null(lut);
    for (VXint i = 0; i < lutn; i++) {
        memcpy(lut + 4 * i, k_rgb, sizeof k_rgb);
        lut[4 * i + 3] = alpha;
    }
    vxLookupTable(lutn, VX_FLOAT, lut);
    free(lut);
    size_t nv = (size_t)n[0] * (size_t)n[1] * (size_t)n[2];
    uint8_t *vox = malloc(nv);
    assert_non_null(vox);
    memset(vox, 200, nv);
    VXUblocks bl;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, n[0], n[1], n[2], vox, NULL, block, &bl), VX_NO_ERROR);
    free(vox);
    /* the modelview permutes the thin axis onto eye z (shifted by off), the others onto
    ** eye x, y: exact matrices, so every sample position below is exact */
    double mv[16] = { 0 };
    int ex = (tc->axis + 1) % 3, ey = (tc->axis + 2) % 3;
    mv[ex * 4 + 0] = 1.0;
    mv[ey * 4 + 1] = 1.0;
    mv[tc->axis * 4 + 2] = 1.0;
    mv[14] = tc->off;
    mv[15] = 1.0;
    vxMatrixMode(VX_PROJECTION);
    if (tc->persp)
        vxFrustum(-1, 1, -1, 1, 2, 40);
    else
        vxOrtho(-4, 12, -4, 12, -16, 16);   /* near point z = 16, rays along -z */
    vxMatrixMode(VX_MODELVIEW);
    if (tc->persp)
        vxTranslated(-4, -4, -12);
    vxMultMatrixd(mv);
    if (tc->rot != 0) {             /* about the slab's centre */
        double c[3] = { 0.5 * (n[0] - 1) * sp[0], 0.5 * (n[1] - 1) * sp[1], 0.5 * (n[2] - 1) * sp[2] };
        vxTranslated(c[0], c[1], c[2]);
        vxRotated(tc->rot, 1, 1, 1);
        vxTranslated(-c[0], -c[1], -c[2]);
    }
    vxSampleDistance(tc->d);
    vxInterpolation(tc->interp);
    vxOrdering(VX_BACK_TO_FRONT);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    vxClearColor(0, 0, 0, 0);
    vxClear(VX_COLOR_BUFFER_BIT);
    vxDrawVolume(bl.count, (const void *const *)bl.blocks, bl.actions, bl.sizes);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    if (rgba) {
        vxReadPixels(0, 0, W, W, VX_RGBA, VX_FLOAT, rgba);
        vxReadPixels(0, 0, W, W, VX_RGBA, VX_UNSIGNED_BYTE, rgb8);
    }
    unsigned long long samples = 0;
    if (strcmp(machine, "reference") != 0) {
        vxSwapBuffers();
        vxFinish();
        VXcounter c;
        assert_true(vxGetCounterByName(VX_LAST_FRAME, "summary.samples", &c));
        samples = c.u;
    }
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxuFreeBlocks(&bl);
    vxDestroyContext(ctx);
    return samples;
}

/* Samples z = 16 - k d (k >= 0) in the cell [-sp/2, sp/2] of eye z - off, counted
** with exact binary values (every case's d, off and sp are dyadic). */
static int count_samples(const thin_case *tc)
{
    int m = 0;
    for (long k = 0; (double)k * tc->d <= 32.0; k++) {
        double z = 16.0 - (double)k * tc->d - tc->off;
        m += z >= -0.5 * tc->sp && z <= 0.5 * tc->sp;
    }
    return m;
}

static void run_case(const thin_case *tc)
{
    const float a = 0.3f;
    int m = count_samples(tc);
    if (tc->m)
        assert_int_equal(m, tc->m);     /* the hand count of the comment */
    double expect = 1.0 - pow(1.0 - (double)a, (double)m * tc->d / 1.0);
    static float rf[4 * W * W], bf[4 * W * W];
    static uint8_t r8[4 * W * W], b8[4 * W * W];
    static const char *const timing_only[] = { "run.image=false", NULL };
    draw_slab("reference", NULL, tc, 1, a, rf, r8);
    unsigned long long s_img = draw_slab("vis48xp", NULL, tc, 1, a, bf, b8);
    unsigned long long s_cnt = draw_slab("vis48xp", timing_only, tc, 1, a, NULL, NULL);
    double ref_err = 0, ref_in = 1, ref_out = 0;
    int board_max = 0, board_in_min = 255, hit = 0;
    for (int py = 0; py < W; py++)
        for (int px = 0; px < W; px++) {
            size_t i = 4 * ((size_t)py * W + (size_t)px);
            double x = px - 3.5, y = py - 3.5;
            bool inside = x > 0 && x < N - 1 && y > 0 && y < N - 1;
            bool outside = x < 0 || x > N - 1 || y < 0 || y > N - 1;
            for (int c = 0; c < 4; c++) {
                int e = abs((int)r8[i + c] - (int)b8[i + c]);
                board_max = e > board_max ? e : board_max;
            }
            if (inside) {
                hit++;
                ref_in = fmin(ref_in, rf[i + 3]);
                ref_err = fmax(ref_err, fabs(rf[i + 3] - expect));
                for (int c = 0; c < 3; c++)
                    ref_err = fmax(ref_err, fabs(rf[i + c] - k_rgb[c] * expect));
                board_in_min = b8[i + 3] < board_in_min ? b8[i + 3] : board_in_min;
            } else if (outside) {
                ref_out = fmax(ref_out, rf[i + 3]);
                assert_int_equal(b8[i + 3], 0);
            }
        }
    printf("axis %d sp %g d %g off %g %s: m %d, expected alpha %.6f; reference min alpha %.6f, "
           "max error %.2e (bound 1e-6); board min alpha %d/255, max |board - reference| %d LSB "
           "(bound 2); samples %llu drawing, %llu timing-only (expected %d)\n", tc->axis, tc->sp, tc->d, tc->off, tc->interp == VX_NEAREST ? "nearest" : "trilinear",
           m, expect, ref_in, ref_err, board_in_min, board_max, s_img, s_cnt, (N - 1) * (N - 1) * m);
    assert_int_equal(hit, (N - 1) * (N - 1));   /* coordinates 0.5 .. N - 1.5 */
    assert_true(m > 0);
    assert_true(ref_err < 1e-6);
    assert_true(ref_out == 0.0);
    assert_true(board_max <= 2);
    assert_true(abs(board_in_min - (int)floor(expect * 255 + 0.5)) <= 2);
    /* the box holds coordinates 0.5 .. 6.5 of pixels 4 .. 10 per axis: (N - 1)^2 rays of
    ** m samples each, drawn and counted alike (timing-only walks the rays on its own) */
    assert_true(s_img == (unsigned long long)((N - 1) * (N - 1) * m));
    assert_true(s_cnt == s_img);
}

/* d = 1/4 with the near point on a dyadic grid: samples on both faces, T/d + 1 = 5. */
static void test_faces_hit(void **st)
{
    (void)st;
    for (int axis = 0; axis < 3; axis++) {
        thin_case tc = { axis, 1.0, 0.25, 0.0, VX_TRILINEAR, 5, 0, 0 };
        run_case(&tc);
        tc.interp = VX_NEAREST;
        run_case(&tc);
    }
}

/* The same shifted by d/2: no sample on a face, T/d = 4. */
static void test_faces_missed(void **st)
{
    (void)st;
    for (int axis = 0; axis < 3; axis++) {
        thin_case tc = { axis, 1.0, 0.25, 0.125, VX_TRILINEAR, 4, 0, 0 };
        run_case(&tc);
        tc.interp = VX_NEAREST;
        run_case(&tc);
    }
}

/* d = 1: one sample (at the centre) or two (on both faces); spacing 2: cell [-1, 1]. */
static void test_distances_and_spacing(void **st)
{
    (void)st;
    const thin_case cases[] = {
        { 2, 1.0, 1.0, 0.0, VX_TRILINEAR, 1, 0, 0 },
        { 2, 1.0, 1.0, 0.5, VX_TRILINEAR, 2, 0, 0 },
        { 0, 2.0, 0.25, 0.125, VX_TRILINEAR, 8, 0, 0 },
        { 1, 2.0, 0.25, 0.0, VX_NEAREST, 9, 0, 0 },
        { 1, 0.5, 0.125, 0.0625, VX_TRILINEAR, 4, 0, 0 },
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        run_case(&cases[i]);
}

/* A slab two voxels thick keeps the box [0, s]: an on-face view gives T/d + 1 = 5
** samples at d = 1/4, as docs/pipeline.md's slab rule, on both renderers. */
static void test_two_thick_unchanged(void **st)
{
    (void)st;
    thin_case tc = { 2, 1.0, 0.25, 0.0, VX_TRILINEAR, 0, 0, 0 };
    static float rf[4 * W * W], bf[4 * W * W];
    static uint8_t r8[4 * W * W], b8[4 * W * W];
    draw_slab("reference", NULL, &tc, 2, 0.3f, rf, r8);
    draw_slab("vis48xp", NULL, &tc, 2, 0.3f, bf, b8);
    double expect = 1.0 - pow(0.7, 5 * 0.25);
    size_t i = 4 * (7 * W + 7);
    printf("2-thick slab: reference alpha %.6f, expected %.6f; board %d/255\n", rf[i + 3], expect, b8[i + 3]);
    assert_true(fabs(rf[i + 3] - expect) < 1e-6);
    assert_true(abs((int)b8[i + 3] - (int)r8[i + 3]) <= 2);
}

/* Oblique views, orthographic and perspective: the rays cross the cell's faces at
** arbitrary points; the board matches the reference, counts match the drawing. */
static void test_oblique(void **st)
{
    (void)st;
    static float rf[4 * W * W], bf[4 * W * W];
    static uint8_t r8[4 * W * W], b8[4 * W * W];
    static const char *const timing_only[] = { "run.image=false", NULL };
    for (int axis = 0; axis < 3; axis++)
        for (int persp = 0; persp < 2; persp++)
            for (int interp = 0; interp < 2; interp++) {
                thin_case tc = { axis, axis == 1 ? 1.5 : 1.0, 0.3, 0.0, interp ? VX_NEAREST : VX_TRILINEAR, 0,
                                 35.0, persp };
                draw_slab("reference", NULL, &tc, 1, 0.3f, rf, r8);
                unsigned long long s_img = draw_slab("vis48xp", NULL, &tc, 1, 0.3f, bf, b8);
                unsigned long long s_cnt = draw_slab("vis48xp", timing_only, &tc, 1, 0.3f, NULL, NULL);
                int lit = 0, emax = 0;
                for (int i = 0; i < 4 * W * W; i++) {
                    int e = abs((int)r8[i] - (int)b8[i]);
                    emax = e > emax ? e : emax;
                    lit += (i % 4 == 3) && r8[i] > 0;
                }
                printf("oblique axis %d %s %s: %d pixels lit, max |board - reference| %d LSB (bound 2); "
                       "samples %llu drawing, %llu timing-only\n", axis, persp ? "perspective" : "ortho",
                       interp ? "nearest" : "trilinear", lit, emax, s_img, s_cnt);
                assert_true(lit >= 16);
                assert_true(emax <= 2);
                assert_true(s_img > 0 && s_img == s_cnt);
            }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_faces_hit),
        cmocka_unit_test(test_faces_missed),
        cmocka_unit_test(test_distances_and_spacing),
        cmocka_unit_test(test_oblique),
        cmocka_unit_test(test_two_thick_unchanged),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
