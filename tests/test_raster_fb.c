/*
** tests/test_raster_fb.c -- the rasterizers' frame buffer (chips/raster_fb.c):
** fixed-point conversions, clear, every blend function and equation against the
** float64 reference, alpha/depth tests, masks, read-back, the zero-fragment
** predicate, and the triangle path (coverage, top-left rule, Gouraud, z, flat
** shading, strips, clipping, float lighting) against api/reference.c.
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
#include "api/vx_math.h"
#include "chips/raster_fb.h"

static uint64_t rng_state = 88172645463325252ull;

static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 16);
}

static double rndu(void)
{
    return (rnd() & 0xffffff) / 16777216.0;
}

/* A reference context whose state the tests shape through the public API. */
static VXcontext *make_ctx(int w, int h)
{
    VXcontext *c = vxCreateContext(NULL, w, h, NULL);
    assert_non_null(c);
    vxMakeCurrent(c);
    return c;
}

static vx_state state_of(VXcontext *c)
{
    return *vx_context_state(c);
}

/* ---------------------------------------------------------------- buffer */

static void test_create_errors(void **st)
{
    (void)st;
    char err[256];
    assert_null(rfb_create(0, 4, 16, 24, 16, err, sizeof err));
    assert_non_null(strstr(err, "size"));
    assert_null(rfb_create(4, RFB_MAX_DIM + 1, 16, 24, 16, err, sizeof err));
    assert_null(rfb_create(4, 4, 3, 24, 16, err, sizeof err));
    assert_non_null(strstr(err, "color_bits"));
    assert_null(rfb_create(4, 4, 17, 24, 16, err, sizeof err));
    assert_null(rfb_create(4, 4, 16, 7, 16, err, sizeof err));
    assert_non_null(strstr(err, "z_bits"));
    assert_null(rfb_create(4, 4, 16, 33, 16, err, sizeof err));
    assert_null(rfb_create(4, 4, 16, 24, 0, err, sizeof err));
    assert_non_null(strstr(err, "subpixel_bits"));
    assert_null(rfb_create(4, 4, 16, 24, 17, err, sizeof err));
    raster_fb *fb = rfb_create(3, 2, 12, 24, 8, err, sizeof err);
    assert_non_null(fb);
    assert_int_equal(fb->cmax, 4095);
    assert_int_equal(fb->zmax, (1u << 24) - 1);
    for (int i = 0; i < 6; i++) {
        assert_int_equal(fb->depth[i], fb->zmax);
        for (int c = 0; c < 4; c++)
            assert_int_equal(fb->rgba[4 * i + c], 0);
    }
    raster_fb *g = rfb_create(3, 2, 16, 24, 8, NULL, 0);
    assert_false(rfb_copy(g, fb));          /* precisions differ */
    raster_fb *h = rfb_create(3, 2, 12, 24, 8, NULL, 0);
    fb->rgba[5] = 77;
    assert_true(rfb_copy(h, fb));
    assert_int_equal(h->rgba[5], 77);
    rfb_destroy(fb);
    rfb_destroy(g);
    rfb_destroy(h);
    rfb_destroy(NULL);
}

static void test_rounding(void **st)
{
    (void)st;
    /* rfb_rdiv is floor(x/m + 1/2) */
    for (uint64_t m = 1; m < 300; m += 7)
        for (uint64_t x = 0; x < 5000; x += 3)
            assert_int_equal(rfb_rdiv(x, m), (uint64_t)floor((double)x / (double)m + 0.5));
    /* 255 * 255 / 255 is 255 (a >> 8 would give 254) */
    assert_int_equal(rfb_rdiv(255 * 255, 255), 255);
    raster_fb *f16 = rfb_create(1, 1, 16, 24, 8, NULL, 0);
    raster_fb *f8 = rfb_create(1, 1, 8, 24, 8, NULL, 0);
    /* ubyte read-back: exactly round(v * 255 / M); identity at 8 bits */
    for (uint32_t v = 0; v <= 65535; v++) {
        uint64_t want = (2 * (uint64_t)v * 255 + 65535) / (2 * 65535);
        assert_int_equal(rfb_to_ubyte(f16, v), want);
    }
    for (uint32_t v = 0; v <= 255; v++)
        assert_int_equal(rfb_to_ubyte(f8, v), v);
    assert_int_equal(rfb_to_ubyte(f8, 999), 255);                 /* saturates */
    assert_int_equal(rfb_color_from_double(f16, 1.0), 65535);
    assert_int_equal(rfb_color_from_double(f16, -3.0), 0);
    assert_int_equal(rfb_color_from_double(f16, 0.5), 32768);    /* 32767.5 rounds up */
    assert_int_equal(rfb_depth_from_double(f16, 1.0), (1u << 24) - 1);
    assert_int_equal(rfb_depth_from_double(f16, 2.0), (1u << 24) - 1);
    rfb_destroy(f16);
    rfb_destroy(f8);
}

static void test_clear_and_masks(void **st)
{
    (void)st;
    VXcontext *c = make_ctx(4, 3);
    raster_fb *fb = rfb_create(4, 3, 8, 24, 8, NULL, 0);
    char err[128];
    vxClearColor(0.2f, 0.4f, 0.6f, 1.0f);
    vxClearDepth(0.25);
    vx_state s = state_of(c);
    assert_int_equal(rfb_clear(fb, &s, VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT, err, sizeof err),
                     VX_NO_ERROR);
    assert_int_equal(fb->rgba[0], 51);
    assert_int_equal(fb->rgba[1], 102);
    assert_int_equal(fb->rgba[2], 153);
    assert_int_equal(fb->rgba[3], 255);
    assert_int_equal(fb->depth[11], rfb_depth_from_double(fb, 0.25));
    /* colour mask: only green; depth mask off: depth kept */
    vxClearColor(1, 1, 1, 0);
    vxClearDepth(1.0);
    vxColorMask(VX_FALSE, VX_TRUE, VX_FALSE, VX_FALSE);
    vxDepthMask(VX_FALSE);
    s = state_of(c);
    assert_int_equal(rfb_clear(fb, &s, VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT, err, sizeof err),
                     VX_NO_ERROR);
    assert_int_equal(fb->rgba[4 * 5 + 0], 51);
    assert_int_equal(fb->rgba[4 * 5 + 1], 255);
    assert_int_equal(fb->rgba[4 * 5 + 3], 255);
    assert_int_equal(fb->depth[5], rfb_depth_from_double(fb, 0.25));
    /* unknown bits: an error naming the mask, nothing changed */
    assert_int_equal(rfb_clear(fb, &s, 0x1, err, sizeof err), VX_INVALID_VALUE);
    assert_non_null(strstr(err, "mask"));
    rfb_destroy(fb);
    vxDestroyContext(c);
}

static void test_read_pixels(void **st)
{
    (void)st;
    raster_fb *fb = rfb_create(2, 2, 16, 24, 8, NULL, 0);
    fb->rgba[4 * 3 + 0] = 65535;
    fb->rgba[4 * 3 + 1] = 32768;
    fb->rgba[4 * 3 + 2] = 128;
    fb->depth[3] = fb->zmax / 2;
    uint8_t ub[16];
    float fl[16], dz[4];
    rfb_read_pixels(fb, 0, 0, 2, 2, VX_RGBA, VX_UNSIGNED_BYTE, ub);
    rfb_read_pixels(fb, 0, 0, 2, 2, VX_RGBA, VX_FLOAT, fl);
    rfb_read_pixels(fb, 0, 0, 2, 2, VX_DEPTH_COMPONENT, VX_FLOAT, dz);
    assert_int_equal(ub[12], 255);
    assert_int_equal(ub[13], 128);
    assert_int_equal(ub[14], 0);            /* 128 * 255 / 65535 = 0.498 */
    assert_true(fabsf(fl[13] - 32768.0f / 65535.0f) < 1e-7f);
    assert_true(fabsf(dz[3] - 0.5f) < 1e-6f);
    assert_true(dz[0] == 1.0f);
    /* a sub-rectangle, rows bottom to top */
    uint8_t one[4];
    rfb_read_pixels(fb, 1, 1, 1, 1, VX_RGBA, VX_UNSIGNED_BYTE, one);
    assert_int_equal(one[0], 255);
    rfb_destroy(fb);
}

/* ---------------------------------------------------------------- fragments */

static const VXenum factors[10] = {
    VX_ZERO, VX_ONE, VX_SRC_COLOR, VX_ONE_MINUS_SRC_COLOR, VX_SRC_ALPHA, VX_ONE_MINUS_SRC_ALPHA,
    VX_DST_ALPHA, VX_ONE_MINUS_DST_ALPHA, VX_DST_COLOR, VX_ONE_MINUS_DST_COLOR
};
static const VXenum equations[5] = {
    VX_FUNC_ADD, VX_FUNC_SUBTRACT, VX_FUNC_REVERSE_SUBTRACT, VX_MIN, VX_MAX
};

/* Every blend function x equation at 8 and 16 bits: the fixed-point result is the
** correctly rounded value of the float64 reference on the same inputs. */
static void test_blend_vs_reference(void **st)
{
    (void)st;
    VXcontext *c = make_ctx(1, 1);
    vxEnable(VX_BLEND);
    vxref_fb *ref = vxref_fb_create(1, 1);
    int bits[2] = { 8, 16 };
    double worst = 0;
    for (int bi = 0; bi < 2; bi++) {
        raster_fb *fb = rfb_create(1, 1, bits[bi], 24, 8, NULL, 0);
        double M = fb->cmax;
        for (int sf = 0; sf < 10; sf++)
            for (int df = 0; df < 10; df++)
                for (int eq = 0; eq < 5; eq++) {
                    vxBlendFunc(factors[sf], factors[df]);
                    vxBlendEquation(equations[eq]);
                    vx_state s = state_of(c);
                    rfb_ops o;
                    rfb_ops_init(&o, fb, &s);
                    for (int trial = 0; trial < 12; trial++) {
                        uint32_t src[4];
                        double srcd[4], dstd[4];
                        for (int ch = 0; ch < 4; ch++) {
                            uint32_t d = trial == 0 ? 0 : trial == 1 ? fb->cmax : rnd() % (fb->cmax + 1);
                            src[ch] = trial == 2 ? fb->cmax : rnd() % (fb->cmax + 1);
                            fb->rgba[ch] = (uint16_t)d;
                            srcd[ch] = src[ch] / M;
                            dstd[ch] = d / M;
                            ref->rgba[ch] = dstd[ch];
                        }
                        rfb_fragment(fb, &o, 0, 0, src, 0);
                        vxref_fragment(ref, &s, 0, 0, srcd, 0.0);
                        for (int ch = 0; ch < 4; ch++) {
                            double e = fabs(fb->rgba[ch] / M - ref->rgba[ch]) * M;
                            if (e > worst)
                                worst = e;
                            assert_true(e <= 0.5 + 1e-6);
                        }
                    }
                }
        rfb_destroy(fb);
    }
    printf("    blend: worst |fixed - float64| = %.3f LSB (bound 0.5: one rounding)\n", worst);
    vxref_fb_destroy(ref);
    vxDestroyContext(c);
}

static bool cmp_d(VXenum f, double a, double b)
{
    switch (f) {
    case VX_NEVER: return false;
    case VX_LESS: return a < b;
    case VX_EQUAL: return a == b;
    case VX_LEQUAL: return a <= b;
    case VX_GREATER: return a > b;
    case VX_NOTEQUAL: return a != b;
    case VX_GEQUAL: return a >= b;
    default: return true;
    }
}

static void test_alpha_test(void **st)
{
    (void)st;
    VXcontext *c = make_ctx(1, 1);
    vxEnable(VX_ALPHA_TEST);
    raster_fb *fb = rfb_create(1, 1, 8, 24, 8, NULL, 0);
    double refs[] = { 0.0, 1.0, 0.5, 1.0 / 3.0, 128.0 / 255.0, 1e-9, 1.0 - 1e-9, 254.0 / 255.0 };
    for (VXenum f = VX_NEVER; f <= VX_ALWAYS; f++)
        for (size_t r = 0; r < sizeof refs / sizeof refs[0]; r++) {
            vxAlphaFunc(f, refs[r]);
            vx_state s = state_of(c);
            rfb_ops o;
            rfb_ops_init(&o, fb, &s);
            for (uint32_t a = 0; a <= 255; a++)
                assert_int_equal(rfb_alpha_pass(&o, a), cmp_d(f, a / 255.0, s.alpha_ref));
        }
    vxDisable(VX_ALPHA_TEST);
    vx_state s = state_of(c);
    rfb_ops o;
    rfb_ops_init(&o, fb, &s);
    assert_true(rfb_alpha_pass(&o, 0));
    rfb_destroy(fb);
    vxDestroyContext(c);
}

static void test_depth_test_and_write(void **st)
{
    (void)st;
    for (VXenum f = VX_NEVER; f <= VX_ALWAYS; f++)
        for (uint32_t z = 0; z < 3; z++)
            assert_int_equal(rfb_depth_pass(f, z, 1), cmp_d(f, z, 1));
    VXcontext *c = make_ctx(1, 1);
    raster_fb *fb = rfb_create(1, 1, 8, 24, 8, NULL, 0);
    uint32_t col[4] = { 10, 20, 30, 40 };
    /* depth test off: colour written, depth never */
    vx_state s = state_of(c);
    rfb_ops o;
    rfb_ops_init(&o, fb, &s);
    rfb_fragment(fb, &o, 0, 0, col, 5);
    assert_int_equal(fb->rgba[0], 10);
    assert_int_equal(fb->depth[0], fb->zmax);
    /* on, LESS, mask on: written; then a farther fragment fails */
    vxEnable(VX_DEPTH_TEST);
    s = state_of(c);
    rfb_ops_init(&o, fb, &s);
    rfb_fragment(fb, &o, 0, 0, col, 100);
    assert_int_equal(fb->depth[0], 100);
    uint32_t col2[4] = { 99, 99, 99, 99 };
    rfb_fragment(fb, &o, 0, 0, col2, 200);
    assert_int_equal(fb->rgba[0], 10);
    /* mask off: colour passes, depth kept */
    vxDepthMask(VX_FALSE);
    s = state_of(c);
    rfb_ops_init(&o, fb, &s);
    rfb_fragment(fb, &o, 0, 0, col2, 50);
    assert_int_equal(fb->rgba[0], 99);
    assert_int_equal(fb->depth[0], 100);
    /* colour mask: alpha only */
    vxColorMask(VX_FALSE, VX_FALSE, VX_FALSE, VX_TRUE);
    s = state_of(c);
    rfb_ops_init(&o, fb, &s);
    rfb_fragment(fb, &o, 0, 0, col, 50);
    assert_int_equal(fb->rgba[0], 99);
    assert_int_equal(fb->rgba[3], 40);
    /* outside the buffer: ignored; over-range colour clamps */
    rfb_fragment(fb, &o, 1, 0, col, 50);
    rfb_fragment(fb, &o, -1, 0, col, 50);
    uint32_t big[4] = { 0, 0, 0, 70000 };
    rfb_fragment(fb, &o, 0, 0, big, 50);
    assert_int_equal(fb->rgba[3], 255);
    rfb_destroy(fb);
    vxDestroyContext(c);
}

static void test_termination_threshold(void **st)
{
    (void)st;
    VXcontext *c = make_ctx(1, 1);
    raster_fb *fb = rfb_create(1, 1, 8, 24, 8, NULL, 0);
    vxEnable(VX_BLEND);
    vxOrdering(VX_FRONT_TO_BACK);
    vx_state s = state_of(c);
    rfb_ops o;
    rfb_ops_init(&o, fb, &s);
    assert_false(o.terminate);              /* (ONE, ZERO) is not under-compositing */
    vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    vxBlendEquation(VX_MAX);
    s = state_of(c);
    rfb_ops_init(&o, fb, &s);
    assert_false(o.terminate);              /* MIP never stops early */
    vxBlendEquation(VX_FUNC_ADD);
    s = state_of(c);
    rfb_ops_init(&o, fb, &s);
    assert_true(o.terminate);
    assert_int_equal(o.term_q, 254);        /* 1 - 1/255 at 8 bits */
    vxOrderingf(VX_TERMINATION_THRESHOLD, 1.0);
    s = state_of(c);
    rfb_ops_init(&o, fb, &s);
    assert_int_equal(o.term_q, 255);        /* only a full alpha stops the ray */
    vxOrderingf(VX_TERMINATION_THRESHOLD, 0.0);
    s = state_of(c);
    rfb_ops_init(&o, fb, &s);
    assert_int_equal(o.term_q, 0);
    vxOrdering(VX_BACK_TO_FRONT);
    s = state_of(c);
    rfb_ops_init(&o, fb, &s);
    assert_false(o.terminate);
    assert_int_equal(o.term_q, 256);        /* never */
    rfb_destroy(fb);
    vxDestroyContext(c);
}

/* Whenever the predicate says a (0,0,0,0) fragment is a no-op, it is one. */
static void test_zero_noop(void **st)
{
    (void)st;
    VXcontext *c = make_ctx(1, 1);
    raster_fb *fb = rfb_create(1, 1, 8, 24, 8, NULL, 0);
    int noops = 0, total = 0;
    for (int trial = 0; trial < 3000; trial++) {
        if (rnd() & 1) vxEnable(VX_BLEND); else vxDisable(VX_BLEND);
        if (rnd() & 1) vxEnable(VX_DEPTH_TEST); else vxDisable(VX_DEPTH_TEST);
        if (rnd() % 3 == 0) vxEnable(VX_ALPHA_TEST); else vxDisable(VX_ALPHA_TEST);
        vxDepthMask((rnd() & 1) ? VX_TRUE : VX_FALSE);
        vxDepthFunc(VX_NEVER + rnd() % 8);
        vxAlphaFunc(VX_NEVER + rnd() % 8, (rnd() % 3) / 2.0);
        vxBlendFunc(factors[rnd() % 10], factors[rnd() % 10]);
        vxBlendEquation(equations[rnd() % 5]);
        vxColorMask(rnd() % 4 != 0, rnd() % 4 != 0, rnd() % 4 != 0, rnd() % 4 != 0);
        vx_state s = state_of(c);
        rfb_ops o;
        rfb_ops_init(&o, fb, &s);
        total++;
        if (!o.zero_noop)
            continue;
        noops++;
        for (int k = 0; k < 8; k++) {
            uint16_t before[4];
            for (int ch = 0; ch < 4; ch++)
                before[ch] = fb->rgba[ch] = (uint16_t)(rnd() % 256);
            uint32_t zb = fb->depth[0] = rnd() % 1000;
            uint32_t zero[4] = { 0, 0, 0, 0 };
            rfb_fragment(fb, &o, 0, 0, zero, rnd() % 1000);
            for (int ch = 0; ch < 4; ch++)
                assert_int_equal(fb->rgba[ch], before[ch]);
            assert_int_equal(fb->depth[0], zb);
        }
    }
    printf("    zero-fragment no-op predicate held in %d of %d random states\n", noops, total);
    assert_true(noops > 100);
    rfb_destroy(fb);
    vxDestroyContext(c);
}

/* ---------------------------------------------------------------- triangles */

/* Window coordinates = object coordinates: ortho over the drawable, z in [-1,1]. */
static void window_projection(int w, int h)
{
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(0, w, 0, h, -1, 1);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
}

static int count_diff_ubyte(const vxref_fb *ref, const raster_fb *fb, int tol, int *maxe)
{
    int w = fb->w, h = fb->h, bad = 0;
    uint8_t *a = malloc((size_t)w * h * 4), *b = malloc((size_t)w * h * 4);
    vxref_read_pixels(ref, 0, 0, w, h, VX_RGBA, VX_UNSIGNED_BYTE, a);
    rfb_read_pixels(fb, 0, 0, w, h, VX_RGBA, VX_UNSIGNED_BYTE, b);
    *maxe = 0;
    for (int i = 0; i < w * h * 4; i++) {
        int e = abs(a[i] - b[i]);
        if (e > *maxe)
            *maxe = e;
        if (e > tol)
            bad++;
    }
    free(a);
    free(b);
    return bad;
}

static void draw_both(vxref_fb *ref, raster_fb *fb, const vx_state *s, VXenum mode, int n,
                      const float *pos, const float *nrm, const float *col)
{
    vx_tri_batch t = { mode, n, pos, nrm, col };
    char err[128];
    assert_int_equal(vxref_draw_triangles(ref, s, &t, err, sizeof err), VX_NO_ERROR);
    assert_int_equal(rfb_draw_triangles(fb, s, &t, NULL, NULL, NULL, err, sizeof err), VX_NO_ERROR);
}

/* Gouraud triangles with depth test against float64. Coverage is identical unless
** a centre lies within 2^-17 px of an edge; colour within 1 LSB. Depth: z is
** interpolated at the snapped vertices, so its error is 1 LSB of 24 bits plus the
** z slope times the snap distance (2^-17 px per coordinate): grid vertices inside
** the viewport (no clipping makes new ones) get the bare 1 LSB bound. */
static void tri_case(bool on_grid, double *zerr, double *zbound, int *bad_out, int *maxe_out)
{
    int W = 96, H = 80;
    VXcontext *c = make_ctx(W, H);
    window_projection(W, H);
    vxEnable(VX_DEPTH_TEST);
    vx_state s = state_of(c);
    vxref_fb *ref = vxref_fb_create(W, H);
    raster_fb *fb = rfb_create(W, H, 16, 24, 16, NULL, 0);
    enum { NT = 60 };
    float pos[NT * 9], col[NT * 12];
    for (int i = 0; i < NT * 3; i++) {
        double xv = rndu() * (W + 20) - 10, yv = rndu() * (H + 20) - 10;
        if (on_grid) {                      /* multiples of 1/64 px inside the viewport: no clip */
            xv = floor(rndu() * W * 64) / 64;
            yv = floor(rndu() * H * 64) / 64;
        }
        pos[3 * i] = (float)xv;
        pos[3 * i + 1] = (float)yv;
        pos[3 * i + 2] = (float)(rndu() * 1.8 - 0.9);
        for (int ch = 0; ch < 4; ch++)
            col[4 * i + ch] = (float)rndu();
    }
    /* the steepest depth plane: window z = (z+1)/2 */
    double slope = 0;
    for (int t = 0; t < NT; t++) {
        const float *a = pos + 9 * t, *b = a + 3, *d = a + 6;
        double ux = b[0] - a[0], uy = b[1] - a[1], uz = (b[2] - a[2]) * 0.5;
        double vx = d[0] - a[0], vy = d[1] - a[1], vz = (d[2] - a[2]) * 0.5;
        double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
        if (fabs(nz) > 1e-12) {
            double g = sqrt(nx * nx + ny * ny) / fabs(nz);
            if (g > slope)
                slope = g;
        }
    }
    vx_tri_batch tb = { VX_TRIANGLES, NT * 3, pos, NULL, col };
    assert_int_equal(vxref_draw_triangles(ref, &s, &tb, NULL, 0), VX_NO_ERROR);
    assert_int_equal(rfb_draw_triangles(fb, &s, &tb, NULL, NULL, NULL, NULL, 0), VX_NO_ERROR);
    *bad_out = count_diff_ubyte(ref, fb, 1, maxe_out);
    *zerr = 0;
    for (int i = 0; i < W * H; i++) {
        double e = fabs(fb->depth[i] / (double)fb->zmax - ref->depth[i]);
        if (e > *zerr)
            *zerr = e;
    }
    *zbound = ldexp(1, -23) + (on_grid ? 0.0 : slope * 2.0 * ldexp(1, -17));
    vxref_fb_destroy(ref);
    rfb_destroy(fb);
    vxDestroyContext(c);
}

static void test_tri_vs_reference(void **st)
{
    (void)st;
    for (int grid = 1; grid >= 0; grid--) {
        double ze, zb;
        int bad, maxe;
        tri_case(grid, &ze, &zb, &bad, &maxe);
        printf("    60 %s triangles: %d channels beyond 1 LSB (max %d); depth max error %.2e"
               " (bound %.2e)\n", grid ? "grid-vertex" : "random", bad, maxe, ze, zb);
        assert_int_equal(bad, 0);
        assert_true(ze <= zb);
    }
}

/* A grid of strips covering the drawable, with edges through pixel centres:
** additive blending shows every pixel covered exactly once (top-left rule). */
static void test_tri_shared_edges_once(void **st)
{
    (void)st;
    int W = 40, H = 30;
    VXcontext *c = make_ctx(W, H);
    window_projection(W, H);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE);
    vx_state s = state_of(c);
    raster_fb *fb = rfb_create(W, H, 8, 24, 16, NULL, 0);
    vxref_fb *ref = vxref_fb_create(W, H);
    /* rows of strips; vertices on x = 0.5 + 4.5k (through centres) and odd y steps */
    float pos[3 * 64], col[4 * 64];
    for (int row = 0; row < 6; row++) {
        int n = 0;
        for (int k = 0; k <= 9; k++)
            for (int e = 0; e < 2; e++) {
                pos[3 * n] = (float)(k * 4.5 - 0.25);
                pos[3 * n + 1] = (float)((row + e) * 5.5 - 1.0);
                pos[3 * n + 2] = 0;
                for (int ch = 0; ch < 4; ch++)
                    col[4 * n + ch] = 1.0f / 255.0f;
                n++;
            }
        draw_both(ref, fb, &s, VX_TRIANGLE_STRIP, n, pos, NULL, col);
    }
    int once = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            int v = fb->rgba[4 * (y * W + x)];
            double yc = y + 0.5;
            bool inside = yc >= -1.0 && yc < 6 * 5.5 - 1.0 && x + 0.5 >= -0.25 && x + 0.5 < 40.25;
            assert_int_equal(v, inside ? 1 : 0);
            once += v == 1;
        }
    int maxe;
    assert_int_equal(count_diff_ubyte(ref, fb, 0, &maxe), 0);
    printf("    strip grid: %d pixels each covered exactly once, identical to the reference\n", once);
    rfb_destroy(fb);
    vxref_fb_destroy(ref);
    vxDestroyContext(c);
}

/* A square from two triangles with edges exactly on pixel centres 2.5 and 6.5: in
** y-up window coordinates the top-left rule gives the left and the top edges. */
static void test_tri_top_left(void **st)
{
    (void)st;
    int W = 8, H = 8;
    VXcontext *c = make_ctx(W, H);
    window_projection(W, H);
    vx_state s = state_of(c);
    raster_fb *fb = rfb_create(W, H, 8, 24, 16, NULL, 0);
    float pos[] = { 2.5f, 2.5f, 0, 6.5f, 2.5f, 0, 2.5f, 6.5f, 0, 6.5f, 6.5f, 0 };
    float col[16];
    for (int i = 0; i < 16; i++)
        col[i] = 1.0f;
    vx_tri_batch t = { VX_TRIANGLE_STRIP, 4, pos, NULL, col };
    rfb_tri_stats stats = { 0, 0, 0 };
    assert_int_equal(rfb_draw_triangles(fb, &s, &t, NULL, NULL, &stats, NULL, 0), VX_NO_ERROR);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            bool in = x >= 2 && x < 6 && y >= 3 && y < 7;   /* x centres 2.5..5.5, y 3.5..6.5 */
            assert_int_equal(fb->rgba[4 * (y * W + x)] != 0, in);
        }
    assert_int_equal(stats.triangles, 2);
    assert_int_equal(stats.fragments, 16);
    rfb_destroy(fb);
    vxDestroyContext(c);
}

static void test_tri_flat_and_strip_order(void **st)
{
    (void)st;
    int W = 32, H = 32;
    VXcontext *c = make_ctx(W, H);
    window_projection(W, H);
    vxShadeModel(VX_FLAT);
    vx_state s = state_of(c);
    raster_fb *fb = rfb_create(W, H, 8, 24, 16, NULL, 0);
    vxref_fb *ref = vxref_fb_create(W, H);
    float pos[] = { 1, 1, 0, 30, 2, 0, 2, 30, 0, 29, 29, 0, 16, 31, 0 };
    float col[] = { 1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 1, 1, 1, 0, 1, 0, 1, 1, 1 };
    draw_both(ref, fb, &s, VX_TRIANGLE_STRIP, 5, pos, NULL, col);
    int maxe;
    assert_int_equal(count_diff_ubyte(ref, fb, 0, &maxe), 0);
    /* the first triangle (0,1,2) is flat with vertex 2's colour (blue) */
    uint8_t px[4];
    rfb_read_pixels(fb, 4, 4, 1, 1, VX_RGBA, VX_UNSIGNED_BYTE, px);
    assert_int_equal(px[0], 0);
    assert_int_equal(px[2], 255);
    rfb_destroy(fb);
    vxref_fb_destroy(ref);
    vxDestroyContext(c);
}

/* Perspective, lighting with every option, a triangle through the near plane. */
static void test_tri_lit_perspective_clipped(void **st)
{
    (void)st;
    int W = 64, H = 64;
    VXcontext *c = make_ctx(W, H);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxFrustum(-1, 1, -1, 1, 1, 10);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxEnable(VX_DEPTH_TEST);
    vxEnable(VX_LIGHTING);
    vxEnable(VX_LIGHT0);
    vxEnable(VX_LIGHT0 + 1);
    float p1[4] = { 0.5f, 1.0f, 1.0f, 1.0f }, sp[4] = { 0.7f, 0.6f, 0.5f, 1 };
    vxLightfv(VX_LIGHT0 + 1, VX_POSITION, p1);
    vxLightf(VX_LIGHT0 + 1, VX_LINEAR_ATTENUATION, 0.2f);
    vxLightfv(VX_LIGHT0 + 1, VX_SPECULAR, sp);
    vxMaterialfv(VX_SPECULAR, sp);
    vxMaterialf(VX_SHININESS, 30);
    vxLightModeli(VX_LIGHT_MODEL_LOCAL_VIEWER, 1);
    vxLightModeli(VX_LIGHT_MODEL_TWO_SIDE, 1);
    vx_state s = state_of(c);
    raster_fb *fb = rfb_create(W, H, 16, 24, 16, NULL, 0);
    vxref_fb *ref = vxref_fb_create(W, H);
    /* one vertex behind the eye: clipped by the near plane */
    float pos[] = { -2, -1.5f, -3, 2, -1, -4, 0.3f, 1.2f, 0.5f,  -1, 1, -2.5f, 1.5f, 1.5f, -6 };
    float nrm[] = { 0, 0, 1, 0.3f, 0.2f, 1, -0.2f, 0.1f, 1, 0, 0, -1, 0.5f, -0.5f, 0.7f };
    float col[] = { 0.9f, 0.2f, 0.1f, 1, 0.1f, 0.8f, 0.3f, 1, 0.3f, 0.3f, 0.9f, 1, 1, 1, 1, 1,
                    0.5f, 0.5f, 0.2f, 1 };
    draw_both(ref, fb, &s, VX_TRIANGLE_STRIP, 5, pos, nrm, col);
    vxDisable(VX_COLOR_MATERIAL);
    s = state_of(c);
    for (int i = 0; i < 15; i++)
        pos[i] *= 0.8f;
    draw_both(ref, fb, &s, VX_TRIANGLES, 3, pos, nrm, col);
    int maxe;
    int bad = count_diff_ubyte(ref, fb, 1, &maxe);
    int covered = 0;
    for (int i = 0; i < W * H; i++)
        covered += fb->depth[i] != fb->zmax;
    printf("    lit perspective strip through the near plane: %d pixels, max error %d LSB (bound 1)\n",
           covered, maxe);
    assert_true(covered > 500);
    assert_int_equal(bad, 0);
    rfb_destroy(fb);
    vxref_fb_destroy(ref);
    vxDestroyContext(c);
}

/* The lighting chips' float32 lighting against the float64 reference. */
static void test_light_vertex_float(void **st)
{
    (void)st;
    VXcontext *c = make_ctx(4, 4);
    vxEnable(VX_LIGHTING);
    double worst = 0;
    for (int trial = 0; trial < 400; trial++) {
        for (int l = 0; l < 3; l++) {
            float pos[4] = { (float)(rndu() * 4 - 2), (float)(rndu() * 4 - 2), (float)(rndu() * 4 - 1),
                             (trial + l) & 1 ? 1.0f : 0.0f };
            float d[4] = { (float)rndu(), (float)rndu(), (float)rndu(), 1 };
            float a[4] = { (float)rndu() * 0.3f, (float)rndu() * 0.3f, (float)rndu() * 0.3f, 1 };
            vxEnable(VX_LIGHT0 + l);
            vxLightfv(VX_LIGHT0 + l, VX_POSITION, pos);
            vxLightfv(VX_LIGHT0 + l, VX_DIFFUSE, d);
            vxLightfv(VX_LIGHT0 + l, VX_SPECULAR, d);
            vxLightfv(VX_LIGHT0 + l, VX_AMBIENT, a);
            vxLightf(VX_LIGHT0 + l, VX_QUADRATIC_ATTENUATION, (float)rndu() * 0.1f);
        }
        vxMaterialf(VX_SHININESS, (float)(rndu() * 100));
        float ms[4] = { 0.5f, 0.5f, 0.5f, 1 };
        vxMaterialfv(VX_SPECULAR, ms);
        vxLightModeli(VX_LIGHT_MODEL_LOCAL_VIEWER, trial & 2);
        vxLightModeli(VX_LIGHT_MODEL_TWO_SIDE, trial & 4);
        vx_state s = state_of(c);
        double pe[4] = { rndu() - 0.5, rndu() - 0.5, -1 - rndu(), 1 };
        double nd[3] = { rndu() - 0.5, rndu() - 0.5, rndu() - 0.5 };
        if (trial == 0)
            nd[0] = nd[1] = nd[2] = 0;      /* zero normal: ambient and emission only */
        vx_normalize3(nd);
        float nf[3] = { (float)nd[0], (float)nd[1], (float)nd[2] };
        double amb[3] = { rndu(), rndu(), rndu() }, want[3];
        float ambf[3] = { (float)amb[0], (float)amb[1], (float)amb[2] }, got[3];
        double ambr[3] = { ambf[0], ambf[1], ambf[2] };
        double nr[3] = { nf[0], nf[1], nf[2] };
        vxref_shade(&s, pe, nr, ambr, ambr, want);
        rfb_light_vertex(&s, pe, nf, ambf, ambf, got);
        for (int ch = 0; ch < 3; ch++) {
            double e = fabs(got[ch] - want[ch]);
            if (e > worst)
                worst = e;
        }
    }
    printf("    float32 lighting: worst |float - float64| = %.2e (bound 1e-4 = 0.026 LSB)\n", worst);
    assert_true(worst < 1e-4);
    vxDestroyContext(c);
}

static int chip_mod3(const void *ctx, int x, int y)
{
    (void)ctx;
    return (x + 3 * y) % 3;
}

static void test_tri_counts_and_errors(void **st)
{
    (void)st;
    int W = 16, H = 16;
    VXcontext *c = make_ctx(W, H);
    window_projection(W, H);
    vx_state s = state_of(c);
    raster_fb *fb = rfb_create(W, H, 8, 24, 16, NULL, 0);
    float pos[] = { 0, 0, 0, 16, 0, 0, 0, 16, 0 };
    vx_tri_batch t = { VX_TRIANGLES, 3, pos, NULL, NULL };
    rfb_interleave il = { 3, chip_mod3, NULL };
    uint32_t per[3] = { 0, 0, 0 };
    rfb_tri_stats stats = { 0, 0, 0 };
    char err[160];
    assert_int_equal(rfb_draw_triangles(fb, &s, &t, &il, per, &stats, err, sizeof err), VX_NO_ERROR);
    assert_int_equal(per[0] + per[1] + per[2], stats.fragments);
    assert_int_equal(stats.fragments, 120);         /* x + y + 1 < 16: the hypotenuse is not owned */
    assert_true(per[0] > 0 && per[1] > 0 && per[2] > 0);
    /* errors */
    vx_tri_batch bad = t;
    bad.mode = 0x1234;
    assert_int_equal(rfb_draw_triangles(fb, &s, &bad, NULL, NULL, NULL, err, sizeof err),
                     VX_INVALID_ENUM);
    assert_non_null(strstr(err, "mode"));
    bad = t;
    bad.count = -1;
    assert_int_equal(rfb_draw_triangles(fb, &s, &bad, NULL, NULL, NULL, err, sizeof err),
                     VX_INVALID_VALUE);
    bad = t;
    bad.pos = NULL;
    assert_int_equal(rfb_draw_triangles(fb, &s, &bad, NULL, NULL, NULL, err, sizeof err),
                     VX_INVALID_VALUE);
    assert_non_null(strstr(err, "positions"));
    assert_int_equal(rfb_draw_triangles(fb, &s, &t, NULL, per, NULL, err, sizeof err),
                     VX_INVALID_VALUE);
    assert_non_null(strstr(err, "interleave"));
    vx_state wide = s;
    wide.viewport[2] = 1 << 14;
    assert_int_equal(rfb_draw_triangles(fb, &wide, &t, NULL, NULL, NULL, err, sizeof err),
                     VX_INVALID_VALUE);
    assert_non_null(strstr(err, "sub-pixel"));
    /* a viewport entirely off the drawable draws nothing, without error */
    vx_state off = s;
    off.viewport[0] = -1000;
    uint32_t before = stats.fragments;
    assert_int_equal(rfb_draw_triangles(fb, &off, &t, NULL, NULL, &stats, err, sizeof err),
                     VX_NO_ERROR);
    assert_int_equal(stats.fragments, before);
    /* degenerate and short batches */
    float line[] = { 1, 1, 0, 5, 5, 0, 9, 9, 0 };
    vx_tri_batch deg = { VX_TRIANGLE_STRIP, 3, line, NULL, NULL };
    assert_int_equal(rfb_draw_triangles(fb, &s, &deg, NULL, NULL, &stats, err, sizeof err),
                     VX_NO_ERROR);
    deg.count = 2;
    assert_int_equal(rfb_draw_triangles(fb, &s, &deg, NULL, NULL, &stats, err, sizeof err),
                     VX_NO_ERROR);
    assert_int_equal(stats.fragments, before);
    rfb_destroy(fb);
    vxDestroyContext(c);
}

/* Sub-pixel precision is a precision experiment: 2 bits moves edges. */
static void test_subpixel_experiment(void **st)
{
    (void)st;
    int W = 64, H = 64;
    VXcontext *c = make_ctx(W, H);
    window_projection(W, H);
    vx_state s = state_of(c);
    raster_fb *fine = rfb_create(W, H, 8, 24, 16, NULL, 0);
    raster_fb *coarse = rfb_create(W, H, 8, 24, 2, NULL, 0);
    float pos[60 * 9];
    for (int i = 0; i < 60 * 9; i++)
        pos[i] = (i % 3 == 2) ? 0.0f : (float)(rndu() * 64);
    vx_tri_batch t = { VX_TRIANGLES, 60 * 3, pos, NULL, NULL };
    rfb_draw_triangles(fine, &s, &t, NULL, NULL, NULL, NULL, 0);
    rfb_draw_triangles(coarse, &s, &t, NULL, NULL, NULL, NULL, 0);
    int diff = 0;
    for (int i = 0; i < W * H; i++)
        diff += fine->rgba[4 * i] != coarse->rgba[4 * i];
    printf("    subpixel_bits 2 vs 16: %d of %d pixels differ (must be > 0)\n", diff, W * H);
    assert_true(diff > 0);
    rfb_destroy(fine);
    rfb_destroy(coarse);
    vxDestroyContext(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_create_errors),
        cmocka_unit_test(test_rounding),
        cmocka_unit_test(test_clear_and_masks),
        cmocka_unit_test(test_read_pixels),
        cmocka_unit_test(test_blend_vs_reference),
        cmocka_unit_test(test_alpha_test),
        cmocka_unit_test(test_depth_test_and_write),
        cmocka_unit_test(test_termination_threshold),
        cmocka_unit_test(test_zero_noop),
        cmocka_unit_test(test_tri_vs_reference),
        cmocka_unit_test(test_tri_shared_edges_once),
        cmocka_unit_test(test_tri_top_left),
        cmocka_unit_test(test_tri_flat_and_strip_order),
        cmocka_unit_test(test_tri_lit_perspective_clipped),
        cmocka_unit_test(test_light_vertex_float),
        cmocka_unit_test(test_tri_counts_and_errors),
        cmocka_unit_test(test_subpixel_experiment),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
