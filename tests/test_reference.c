/*
** tests/test_reference.c -- the float64 reference renderer, stage by stage
** against hand-computed values (docs/pipeline.md), then whole draws whose
** result is known exactly: skipped blocks, compressed blocks, an opaque plane,
** fragment operations and geometry rasterisation. Each measured error is printed
** next to its bound.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/reference.h"
#include "api/vx_blocks.h"
#include "api/vx_math.h"
#include "api/vx_rays.h"
#include "api/voxelator.h"

/* ---------------- helpers (each suite carries its own) ---------------- */

static float g_default_lut[65536 * 4];

/* The API's documented defaults (voxelator.h), filled by hand so the renderer
** can be tested without the API layer. */
static void st_defaults(vx_state *s, int w, int h)
{
    memset(s, 0, sizeof *s);
    s->width = w;
    s->height = h;
    s->spacing[0] = s->spacing[1] = s->spacing[2] = 1.0;
    s->format = VX_INTENSITY8;
    s->bits = 8;
    s->block = 32;
    s->gradient_scale = 1.0;
    s->gradient_epsilon = 1e-6;
    s->field[VX_FIELD_INTENSITY].width = 16;
    s->lut_size = 65536;
    for (int i = 0; i < 65536; i++)
        for (int c = 0; c < 4; c++)
            g_default_lut[4 * i + c] = (float)(i / 65535.0);
    s->lut = g_default_lut;
    s->lut_ref_distance = 1.0;
    for (int l = 0; l < VX_NUM_LIGHTS; l++) {
        vx_light *lt = &s->light[l];
        lt->ambient[3] = lt->diffuse[3] = lt->specular[3] = 1.0;
        if (l == 0)
            for (int c = 0; c < 3; c++)
                lt->diffuse[c] = lt->specular[c] = 1.0;
        lt->position[2] = 1.0;
        lt->attenuation[0] = 1.0;
    }
    for (int c = 0; c < 3; c++)
        s->light_model_ambient[c] = 0.2;
    s->light_model_ambient[3] = 1.0;
    s->mat_specular[3] = s->mat_emission[3] = 1.0;
    s->color_material = true;
    vx_mat_identity(s->modelview);
    vx_mat_identity(s->projection);
    s->viewport[2] = w;
    s->viewport[3] = h;
    s->depth_range[1] = 1.0;
    s->sample_distance = 1.0;
    s->interpolation = VX_TRILINEAR;
    s->ordering = VX_BACK_TO_FRONT;
    s->early_termination = true;
    s->termination_threshold = 1.0 - 1.0 / 255.0;
    s->depth_func = VX_LESS;
    s->depth_mask = true;
    s->alpha_func = VX_ALWAYS;
    s->blend_src = VX_ONE;
    s->blend_dst = VX_ZERO;
    s->blend_equation = VX_FUNC_ADD;
    for (int c = 0; c < 4; c++)
        s->color_mask[c] = true;
    s->shade_model = VX_SMOOTH;
    s->clear_depth = 1.0;
}

static void st_volume(vx_state *s, VXenum format, int nx, int ny, int nz)
{
    s->format = format;
    s->bits = vx_format_bits(format);
    s->has_index = vx_format_has_index(format);
    s->nx = nx;
    s->ny = ny;
    s->nz = nz;
}

/* A volume cut into blocks by hand: planar intensities, then indices. */
typedef struct tblocks {
    vx_block_geom  g;
    VXenum         format;
    void         **ptr;
    VXenum        *act;
    VXsizei       *size;
    vx_block_list  bl;
} tblocks;

static void tb_build(tblocks *t, const vx_state *s, const uint16_t *val, const uint8_t *idx)
{
    memset(t, 0, sizeof *t);
    assert_true(vx_block_geom_init(&t->g, s->nx, s->ny, s->nz, s->block));
    t->format = s->format;
    int n = t->g.count, vb = vx_format_voxel_bytes(s->format);
    t->ptr = calloc((size_t)n, sizeof *t->ptr);
    t->act = calloc((size_t)n, sizeof *t->act);
    t->size = calloc((size_t)n, sizeof *t->size);
    assert_non_null(t->ptr);
    for (int b = 0; b < n; b++) {
        int lo[3], dim[3];
        vx_block_extent(&t->g, b, lo, dim);
        size_t nv = (size_t)dim[0] * dim[1] * dim[2];
        size_t bytes = vx_format_raw_bytes(s->format, nv);
        uint8_t *p = malloc(bytes);
        assert_non_null(p);
        size_t e = 0;
        for (int z = 0; z < dim[2]; z++)
            for (int y = 0; y < dim[1]; y++)
                for (int x = 0; x < dim[0]; x++, e++) {
                    size_t src = (size_t)(lo[0] + x) + (size_t)s->nx *
                                 ((size_t)(lo[1] + y) + (size_t)s->ny * (size_t)(lo[2] + z));
                    if (vb == 1) {
                        p[e] = (uint8_t)val[src];
                    } else {
                        uint16_t v = val[src];
                        memcpy(p + 2 * e, &v, 2);
                    }
                    if (s->has_index)
                        p[nv * (size_t)vb + e] = idx ? idx[src] : 0;
                }
        t->ptr[b] = p;
        t->act[b] = VX_RENDER_UNCOMPRESSED;
        t->size[b] = (VXsizei)bytes;
    }
    t->bl.count = n;
    t->bl.ptr = (const void *const *)t->ptr;
    t->bl.action = t->act;
    t->bl.size = t->size;
}

static void tb_compress(tblocks *t)
{
    for (int b = 0; b < t->g.count; b++) {
        int lo[3], dim[3];
        vx_block_extent(&t->g, b, lo, dim);
        size_t nv = (size_t)dim[0] * dim[1] * dim[2];
        size_t raw = vx_format_raw_bytes(t->format, nv);
        size_t cap = vx_codec_bound(raw), got = 0;
        void *out = malloc(cap);
        assert_non_null(out);
        assert_true(vx_codec_compress(t->format, nv, t->ptr[b], out, cap, &got));
        free(t->ptr[b]);
        t->ptr[b] = out;
        t->size[b] = (VXsizei)got;
        t->act[b] = VX_RENDER_COMPRESSED;
    }
}

static void tb_free(tblocks *t)
{
    for (int b = 0; b < t->g.count; b++)
        free(t->ptr[b]);
    free(t->ptr);
    free(t->act);
    free(t->size);
}

static uint64_t g_rng = 88172645463325252ull;
static double rnd(void)
{
    g_rng ^= g_rng << 13;
    g_rng ^= g_rng >> 7;
    g_rng ^= g_rng << 17;
    return (double)(g_rng >> 11) / 9007199254740992.0;
}

static void check_close(const char *what, double got, double want, double tol)
{
    double e = fabs(got - want);
    printf("  %-44s got %.15g want %.15g  |err| %.3g (bound %.3g)\n", what, got, want, e, tol);
    assert_true(e <= tol);
}

static double fb_max_diff(const vxref_fb *a, const vxref_fb *b)
{
    double m = 0;
    for (size_t i = 0; i < (size_t)a->w * a->h * 4; i++)
        m = fmax(m, fabs(a->rgba[i] - b->rgba[i]));
    return m;
}

static bool fb_identical(const vxref_fb *a, const vxref_fb *b)
{
    size_t n = (size_t)a->w * a->h;
    return memcmp(a->rgba, b->rgba, n * 4 * sizeof(double)) == 0 &&
           memcmp(a->depth, b->depth, n * sizeof(double)) == 0;
}

static double fb_sum_alpha(const vxref_fb *a)
{
    double s = 0;
    for (size_t i = 0; i < (size_t)a->w * a->h; i++)
        s += a->rgba[4 * i + 3];
    return s;
}

/* Orthographic view of a volume of nx*ny voxels onto a w*h drawable, looking down
** -z; samples land on integer z when the spacing is 1. */
static void st_ortho_view(vx_state *s, double l, double r, double b, double t)
{
    vx_mat_identity(s->projection);
    assert_true(vx_mat_ortho(s->projection, l, r, b, t, -100.0, 100.0));
}

/* A smooth blob volume of 16-bit values. */
static uint16_t *make_blob(int nx, int ny, int nz)
{
    uint16_t *v = malloc((size_t)nx * ny * nz * sizeof *v);
    assert_non_null(v);
    for (int k = 0; k < nz; k++)
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < nx; i++) {
                double x = (i + 0.5) / nx - 0.5, y = (j + 0.5) / ny - 0.5, z = (k + 0.5) / nz - 0.5;
                double r2 = x * x + y * y + z * z;
                double f = exp(-r2 * 12.0) * (0.75 + 0.25 * sin(9 * x + 5 * y));
                v[i + (size_t)nx * (j + (size_t)ny * k)] = (uint16_t)floor(f * 65535 * 0.9);
            }
    return v;
}

/* ---------------- step 3: classification ---------------- */

static void test_opacity_correction(void **st)
{
    (void)st;
    check_close("a'(a=0.5, d=0.5, d0=1) = 1-sqrt(0.5)", vxref_opacity_correct(0.5, 0.5, 1.0),
                0.29289321881345248, 1e-15);
    check_close("a'(a=0.3, d=2, d0=1) = 2a-a^2", vxref_opacity_correct(0.3, 2.0, 1.0), 0.51, 1e-15);
    check_close("a'(a=0.25, d=d0)", vxref_opacity_correct(0.25, 0.7, 0.7), 0.25, 1e-15);
    assert_true(vxref_opacity_correct(0.0, 0.37, 1.0) == 0.0);
    assert_true(vxref_opacity_correct(1.0, 0.37, 1.0) == 1.0);
    assert_true(vxref_opacity_correct(1e-5, 0.5, 1.0) > 0.0);    /* tiny entries are corrected too */
}

static void test_classify_packing(void **st)
{
    (void)st;
    vx_state s;
    st_defaults(&s, 4, 4);
    st_volume(&s, VX_INTENSITY8_INDEX8, 2, 2, 2);
    s.field[VX_FIELD_INTENSITY] = (vx_field){ 8, 8 };
    s.field[VX_FIELD_GRADIENT] = (vx_field){ 4, 4 };
    s.field[VX_FIELD_INDEX] = (vx_field){ 4, 0 };
    /* gradient 0.5 -> floor(0.5*15 + 0.5) = 8; index 0xCD -> 0xC */
    uint32_t n = vxref_lut_index(&s, 0xAB, 0.5, 0xCD);
    printf("  packed LUT index 0x%04x (want 0xab8c)\n", n);
    assert_int_equal(n, 0xAB8C);
    /* The documented 12/16-bit rule: left-aligned, shifting right or left. */
    assert_int_equal(vxref_quantize_intensity(0x123, 12, 16), 0x1230);
    assert_int_equal(vxref_quantize_intensity(0x123, 12, 12), 0x123);
    assert_int_equal(vxref_quantize_intensity(0x123, 12, 8), 0x12);
    assert_int_equal(vxref_quantize_intensity(0xABCD, 16, 12), 0xABC);
    assert_int_equal(vxref_quantize_intensity(0xABCD, 16, 16), 0xABCD);
    assert_int_equal(vxref_quantize_intensity(0xAB, 8, 16), 0xAB00);
    assert_int_equal(vxref_quantize_intensity(0xAB, 8, 4), 0xA);
    assert_int_equal(vxref_quantize_intensity(0xAB, 8, 0), 0);
    assert_int_equal(vxref_quantize_index(0xCD, 10), 0x334);
    assert_int_equal(vxref_quantize_index(0xCD, 8), 0xCD);
    /* gradient: floor(min(1, |g|*scale) * (2^w-1) + 0.5) */
    assert_int_equal(vxref_quantize_gradient(0.3, 2.0, 8), 153);     /* 0.6*255 = 153 */
    assert_int_equal(vxref_quantize_gradient(0.7, 2.0, 8), 255);     /* clamped to 1 */
    assert_int_equal(vxref_quantize_gradient(0.0, 2.0, 8), 0);
    assert_int_equal(vxref_quantize_gradient(1.0 / 30.0, 1.0, 4), 1); /* 0.5 rounds up */
    assert_int_equal(vxref_quantize_gradient(0.5, 1.0, 16), 32768);
    /* a width-0 field is removed even with a shift */
    s.field[VX_FIELD_INDEX] = (vx_field){ 0, 2 };
    assert_int_equal(vxref_lut_index(&s, 0xAB, 0.5, 0xFF), 0xAB80);
}

/* 12-bit voxels ignore the high 4 bits of their word, through the whole path. */
static void test_classify_12bit_volume(void **st)
{
    (void)st;
    vx_state s;
    st_defaults(&s, 4, 4);
    st_volume(&s, VX_INTENSITY12, 2, 1, 1);
    uint16_t val[2] = { 0xF123, 0x0456 };
    tblocks t;
    tb_build(&t, &s, val, NULL);
    char err[256];
    vxref_volume *v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    assert_non_null(v);
    vxref_voxel vox;
    vxref_volume_voxel(v, 0, 0, 0, &vox);
    assert_int_equal(vox.raw, 0x123);
    assert_int_equal(vox.lut_index, 0x1230);                 /* 16-bit field: << 4 */
    check_close("f of 12-bit 0x123 = 0x123/4095", vox.f, 291.0 / 4095.0, 1e-15);
    /* gradient of 2 voxels: (f1 - f0)/sx at both ends */
    double g = (0x456 - 0x123) / 4095.0;
    check_close("one-sided gradient x", vox.g[0], g, 1e-15);
    assert_true(vox.g[1] == 0.0 && vox.g[2] == 0.0);        /* ny = nz = 1 -> 0 */
    vxref_volume_close(v);
    tb_free(&t);
}

/* ---------------- step 4: lighting ---------------- */

static void lit_state(vx_state *s)
{
    st_defaults(s, 4, 4);
    s->lighting = true;
    s->light[0].enabled = true;
    for (int c = 0; c < 3; c++) {
        s->light[0].ambient[c] = 0.1;
        s->light[0].diffuse[c] = 1.0;
        s->light[0].specular[c] = 1.0;
        s->mat_specular[c] = 0.5;
    }
    s->mat_emission[0] = 0.05;
    s->mat_shininess = 10;
}

static void test_lighting_directional(void **st)
{
    (void)st;
    vx_state s;
    lit_state(&s);
    double pe[4] = { 0, 0, -5, 1 }, n[3] = { 0, 0.6, 0.8 };
    double crgb[3] = { 0.5, 0.25, 1.0 }, out[3];
    vxref_shade(&s, pe, n, crgb, crgb, out);
    /* N.L = N.H = 0.8, 0.8^10 = 0.1073741824:
    ** r = 0.05 + 0.2*0.5 + 0.1*0.5 + 0.8*0.5 + 0.1073741824*0.5 = 0.6536870912 */
    check_close("directional r", out[0], 0.6536870912, 1e-15);
    check_close("directional g", out[1], 0.3286870912, 1e-15);
    check_close("directional b (1.1537 clamped)", out[2], 1.0, 0.0);
    /* light behind the surface: ambient only, no specular */
    s.light[0].position[2] = -1.0;
    vxref_shade(&s, pe, n, crgb, crgb, out);
    check_close("back-lit r = 0.05 + 0.1 + 0.05", out[0], 0.2, 1e-15);
}

static void test_lighting_positional(void **st)
{
    (void)st;
    vx_state s;
    lit_state(&s);
    memset(s.mat_specular, 0, sizeof s.mat_specular);
    s.mat_emission[0] = 0;
    for (int c = 0; c < 3; c++)
        s.light[0].ambient[c] = 0;
    s.light[0].position[0] = 0;
    s.light[0].position[2] = 20;
    s.light[0].position[3] = 2;        /* (0,0,10) after the divide */
    s.light[0].attenuation[0] = 1.0;
    s.light[0].attenuation[1] = 0.1;
    s.light[0].attenuation[2] = 0.01;
    double pe[4] = { 0, 0, 2, 1 }, n[3] = { 0, 0, 1 };
    double crgb[3] = { 0.5, 0.5, 0.5 }, out[3];
    vxref_shade(&s, pe, n, crgb, crgb, out);
    /* dist 8: att = 1/(1 + 0.8 + 0.64); c = 0.2*0.5 + att*0.5 */
    check_close("positional, attenuated", out[0], 0.1 + 0.5 / 2.44, 1e-15);
    /* oblique: light at (3,0,4) from the origin, dist 5, N.L = 0.8, att = 1/(0.5+0.5) */
    s.light[0].position[0] = 3;
    s.light[0].position[2] = 4;
    s.light[0].position[3] = 1;
    s.light[0].attenuation[0] = 0.5;
    s.light[0].attenuation[2] = 0.0;
    double pe0[4] = { 0, 0, 0, 1 };
    vxref_shade(&s, pe0, n, crgb, crgb, out);
    check_close("positional, oblique", out[1], 0.1 + 0.8 * 0.5, 1e-15);
    /* all attenuation constants zero: defined as att = 1, never a NaN */
    s.light[0].attenuation[0] = 0.0;
    s.light[0].attenuation[1] = 0.0;
    vxref_shade(&s, pe0, n, crgb, crgb, out);
    check_close("zero attenuation constants -> att 1", out[2], 0.5, 1e-15);
}

static void test_lighting_local_viewer_two_side(void **st)
{
    (void)st;
    vx_state s;
    lit_state(&s);
    memset(s.light[0].ambient, 0, sizeof s.light[0].ambient);
    memset(s.light[0].diffuse, 0, sizeof s.light[0].diffuse);
    s.mat_emission[0] = 0;
    s.mat_shininess = 4;
    s.light_model_ambient[0] = s.light_model_ambient[1] = s.light_model_ambient[2] = 0;
    double pe[4] = { 3, 0, -4, 1 }, n[3] = { 0, 0, 1 };
    double crgb[3] = { 1, 1, 1 }, out[3];
    vxref_shade(&s, pe, n, crgb, crgb, out);
    check_close("infinite viewer: H = (0,0,1), spec 0.5", out[0], 0.5, 1e-15);
    s.local_viewer = true;
    /* V = (-0.6, 0, 0.8): H.z = 1.8/sqrt(3.6), H.z^4 = 0.81 */
    vxref_shade(&s, pe, n, crgb, crgb, out);
    check_close("local viewer: 0.81 * 0.5", out[0], 0.405, 1e-15);

    /* two-side: a normal facing away from the viewer is flipped */
    lit_state(&s);
    memset(s.light[0].ambient, 0, sizeof s.light[0].ambient);
    memset(s.mat_specular, 0, sizeof s.mat_specular);
    s.mat_emission[0] = 0;
    double nb[3] = { 0, 0, -1 };
    vxref_shade(&s, pe, nb, crgb, crgb, out);
    check_close("one-sided, back face: ambient 0.2", out[0], 0.2, 1e-15);
    s.two_side = true;
    vxref_shade(&s, pe, nb, crgb, crgb, out);
    check_close("two-sided, back face: 0.2 + 1", out[0], 1.0, 1e-15);
    double nh[3] = { 0, 0.6, -0.8 };
    vxref_shade(&s, pe, nh, crgb, crgb, out);
    check_close("two-sided, N flipped to (0,-0.6,0.8)", out[1], 1.0, 1e-15);
    s.light_model_ambient[1] = 0;
    vxref_shade(&s, pe, nh, crgb, crgb, out);
    check_close("two-sided diffuse only: N.L = 0.8", out[1], 0.8, 1e-15);
}

/* A uniform volume has a zero gradient: ambient and emission only, no NaN. */
static void test_zero_gradient_ambient(void **st)
{
    (void)st;
    vx_state s;
    lit_state(&s);
    st_volume(&s, VX_INTENSITY8, 4, 4, 4);
    s.light[1].enabled = true;
    s.light[1].position[0] = 1;
    s.light[1].position[3] = 1;   /* positional, right on the volume */
    s.light[1].diffuse[0] = 1;
    uint16_t val[64];
    for (int i = 0; i < 64; i++)
        val[i] = 200;
    tblocks t;
    tb_build(&t, &s, val, NULL);
    char err[256];
    vxref_volume *v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    assert_non_null(v);
    double crgb = g_default_lut[4 * (200 << 8)];
    double want_r = 0.05 + 0.2 * crgb + 0.1 * crgb;     /* emission + model + light0 ambient */
    for (int k = 0; k < 4; k++)
        for (int j = 0; j < 4; j++)
            for (int i = 0; i < 4; i++) {
                vxref_voxel vox;
                vxref_volume_voxel(v, i, j, k, &vox);
                assert_true(vox.gmag == 0.0);
                assert_true(vox.normal[0] == 0 && vox.normal[1] == 0 && vox.normal[2] == 0);
                for (int c = 0; c < 4; c++)
                    assert_true(isfinite(vox.q[c]));
                assert_true(fabs(vox.color[0] - want_r) < 1e-15);
            }
    printf("  zero gradient: r = %.15g (ambient only %.15g), no NaN\n", want_r, want_r);
    /* just above zero but below the epsilon: still no normal */
    s.gradient_epsilon = 0.5;
    val[0] = 201;
    tb_free(&t);
    tb_build(&t, &s, val, NULL);
    vxref_volume_close(v);
    v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    vxref_voxel vox;
    vxref_volume_voxel(v, 1, 0, 0, &vox);
    assert_true(vox.gmag > 0 && vox.gmag <= 0.5);
    assert_true(vox.normal[0] == 0 && vox.normal[1] == 0 && vox.normal[2] == 0);
    vxref_volume_close(v);
    tb_free(&t);
}

/* The voxel normal is -g/|g| through the normal matrix of the modelview. */
static void test_volume_normal(void **st)
{
    (void)st;
    vx_state s;
    lit_state(&s);
    st_volume(&s, VX_INTENSITY8, 5, 3, 3);
    s.spacing[0] = 2.0;
    vx_mat_rotate(s.modelview, 90.0, 0, 0, 1);      /* x -> y */
    vx_mat_scale(s.modelview, 3.0, 1.0, 1.0);       /* non-uniform: the inverse-transpose matters */
    uint16_t val[45];
    for (int k = 0; k < 3; k++)
        for (int j = 0; j < 3; j++)
            for (int i = 0; i < 5; i++)
                val[i + 5 * (j + 3 * k)] = (uint16_t)(10 * i + 20 * j);
    tblocks t;
    tb_build(&t, &s, val, NULL);
    char err[256];
    vxref_volume *v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    assert_non_null(v);
    vxref_voxel vox;
    vxref_volume_voxel(v, 2, 1, 1, &vox);
    check_close("gx = (30-10)/255/(2*2)", vox.g[0], 20.0 / 255.0 / 4.0, 1e-15);
    check_close("gy = (40-0)/255/2", vox.g[1], 40.0 / 255.0 / 2.0, 1e-15);
    /* gx : gy = 1 : 4, so N_obj is along -(0.25, 1, 0); the normal matrix of R*S
    ** is R*S^-1: (x, y) -> (x/3, y), then the rotation: (-y, x/3) */
    double nx = -0.25, ny = -1.0;
    double ex = -ny, ey = nx / 3.0, len = sqrt(ex * ex + ey * ey);
    check_close("eye normal x", vox.normal[0], ex / len, 1e-14);
    check_close("eye normal y", vox.normal[1], ey / len, 1e-14);
    check_close("eye normal z", vox.normal[2], 0.0, 1e-14);
    vxref_volume_close(v);
    tb_free(&t);
}

/* ---------------- step 2: gradients ---------------- */

static void test_gradient_quadratic(void **st)
{
    (void)st;
    vx_state s;
    st_defaults(&s, 4, 4);
    enum { N = 10 };
    st_volume(&s, VX_INTENSITY16, N, N, N);
    s.spacing[0] = 0.5;
    s.spacing[1] = 1.0;
    s.spacing[2] = 2.0;
    s.block = 4;            /* neighbours cross block borders */
    uint16_t *val = malloc(N * N * N * sizeof *val);
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++)
                val[i + N * (j + N * k)] = (uint16_t)(2000 + 30 * i + 5 * i * i + 7 * j * j +
                                                      3 * j * k + 11 * k * k + 13 * k);
    tblocks t;
    tb_build(&t, &s, val, NULL);
    char err[256];
    vxref_volume *v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    assert_non_null(v);
    double maxe = 0, maxb = 0;
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                vxref_voxel vox;
                vxref_volume_voxel(v, i, j, k, &vox);
                /* analytic derivative in voxel units, divided by the spacing */
                double d[3] = { 30 + 10.0 * i, 14.0 * j + 3 * k, 3.0 * j + 22 * k + 13 };
                double fd[3];
                int c[3] = { i, j, k };
                for (int a = 0; a < 3; a++) {
                    int lo[3] = { i, j, k }, hi[3] = { i, j, k };
                    if (c[a] == 0) hi[a] = 1;
                    else if (c[a] == N - 1) lo[a] = N - 2;
                    else { lo[a]--; hi[a]++; }
                    double num = val[hi[0] + N * (hi[1] + N * hi[2])] / 65535.0 -
                                 val[lo[0] + N * (lo[1] + N * lo[2])] / 65535.0;
                    double div = (hi[a] - lo[a]) * s.spacing[a];
                    fd[a] = num / div;
                    if (c[a] > 0 && c[a] < N - 1)
                        maxe = fmax(maxe, fabs(vox.g[a] - d[a] / 65535.0 / s.spacing[a]));
                    else
                        maxb = fmax(maxb, fabs(vox.g[a] - fd[a]));
                }
                double gm = sqrt(vox.g[0] * vox.g[0] + vox.g[1] * vox.g[1] + vox.g[2] * vox.g[2]);
                assert_true(vox.gmag == gm);
            }
    printf("  central differences on a quadratic (interior): max |err| %.3g (bound 1e-12)\n", maxe);
    printf("  border rule (one-sided) vs its formula:          max |err| %.3g (bound 1e-15)\n", maxb);
    assert_true(maxe < 1e-12);
    assert_true(maxb < 1e-15);
    /* at i = 0 the one-sided difference is not the analytic derivative of the quadratic:
    ** (f(1)-f(0))/sx = (30+5)/65535/0.5, analytic 30/65535/0.5 */
    vxref_voxel vox;
    vxref_volume_voxel(v, 0, 4, 4, &vox);
    check_close("border gx = (f1-f0)/sx", vox.g[0], 35.0 / 65535.0 / 0.5, 1e-15);
    vxref_volume_close(v);
    tb_free(&t);
    free(val);

    /* a dimension of 1 has gradient 0 */
    st_volume(&s, VX_INTENSITY8, 1, 3, 3);
    uint16_t small[9] = { 0, 50, 100, 10, 60, 110, 20, 70, 120 };
    tb_build(&t, &s, small, NULL);
    v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    vxref_volume_voxel(v, 0, 1, 1, &vox);
    assert_true(vox.g[0] == 0.0);
    check_close("gy of the single-column volume", vox.g[1], 100.0 / 255.0 / 2.0, 1e-15);
    vxref_volume_close(v);
    tb_free(&t);
}

/* ---------------- step 1 and 5: visibility and skipping ---------------- */

static void test_visibility_mask(void **st)
{
    (void)st;
    vx_state s;
    st_defaults(&s, 4, 4);
    st_volume(&s, VX_INTENSITY8, 3, 3, 3);
    uint16_t val[27];
    for (int i = 0; i < 27; i++)
        val[i] = (uint16_t)(40 + 7 * i);
    VXubyte mask[4] = { 0xff, 0xff, 0xff, 0xff };
    int hidden = 1 + 3 * (1 + 3 * 1);               /* the centre voxel */
    mask[hidden >> 3] &= (VXubyte)~(1u << (hidden & 7));
    s.mask = mask;
    tblocks t;
    tb_build(&t, &s, val, NULL);
    char err[256];
    vxref_volume *v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    vxref_voxel a, b;
    vxref_volume_voxel(v, 1, 1, 1, &a);
    assert_true(a.visible && a.q[3] > 0);           /* mask given but the test disabled */
    vxref_volume_close(v);
    s.visibility_test = true;
    v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    vxref_volume_voxel(v, 1, 1, 1, &a);
    assert_false(a.visible);
    assert_true(a.q[0] == 0 && a.q[1] == 0 && a.q[2] == 0 && a.q[3] == 0);
    assert_true(a.alpha > 0);                       /* classified, but masked */
    vxref_volume_voxel(v, 2, 1, 1, &b);
    assert_true(b.visible && b.q[3] > 0);
    /* the mask does not change the neighbours' gradients */
    vxref_voxel c;
    vxref_volume_voxel(v, 0, 1, 1, &c);
    check_close("neighbour gradient unchanged by the mask", c.g[0], (val[hidden] - val[hidden - 1]) / 255.0, 1e-15);
    /* visibility test with a NULL mask: everything visible */
    s.mask = NULL;
    vxref_volume_close(v);
    v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    vxref_volume_voxel(v, 1, 1, 1, &a);
    assert_true(a.visible);
    vxref_volume_close(v);
    tb_free(&t);
}

/* ---------------- step 6: interpolation ---------------- */

static void test_trilinear_centres_and_linear(void **st)
{
    (void)st;
    vx_state s;
    st_defaults(&s, 4, 4);
    enum { N = 9 };
    st_volume(&s, VX_INTENSITY16, N, N - 1, N - 2);
    s.spacing[0] = 0.5;
    s.spacing[1] = 1.25;
    s.spacing[2] = 2.0;
    s.block = 4;
    static float lut[65536 * 4];
    for (int i = 0; i < 65536; i++) {
        lut[4 * i] = 0.5f;
        lut[4 * i + 1] = (float)(i / 65536.0);   /* exact in float */
        lut[4 * i + 2] = 0.25f;
        lut[4 * i + 3] = (float)(i / 65536.0);
    }
    s.lut = lut;
    uint16_t *val = malloc(N * N * N * sizeof *val);
    for (int k = 0; k < s.nz; k++)
        for (int j = 0; j < s.ny; j++)
            for (int i = 0; i < s.nx; i++)
                val[i + s.nx * (j + s.ny * k)] = (uint16_t)(1000 + 700 * i + 300 * j + 1100 * k);
    tblocks t;
    tb_build(&t, &s, val, NULL);
    char err[256];
    vxref_volume *v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    assert_non_null(v);
    /* voxel centres: bit-identical to Q, on the upper faces as well */
    int exact = 0, total = 0;
    for (int k = 0; k < s.nz; k++)
        for (int j = 0; j < s.ny; j++)
            for (int i = 0; i < s.nx; i++) {
                double p[3] = { i * s.spacing[0], j * s.spacing[1], k * s.spacing[2] }, q[4], r[4];
                vxref_volume_sample(v, p, q);
                vxref_volume_q(v, i, j, k, r);
                exact += memcmp(q, r, sizeof q) == 0;
                total++;
            }
    printf("  trilinear at voxel centres: %d of %d bit-identical to Q\n", exact, total);
    assert_int_equal(exact, total);
    /* a linear field is reproduced exactly (up to rounding) everywhere */
    /* (q[1] = a*a is quadratic, not a linear field, and is not checked) */
    double maxe;
    maxe = 0;
    for (int m = 0; m < 20000; m++) {
        double u = rnd() * (s.nx - 1), w = rnd() * (s.ny - 1), z = rnd() * (s.nz - 1);
        double p[3] = { u * s.spacing[0], w * s.spacing[1], z * s.spacing[2] }, q[4];
        vxref_volume_sample(v, p, q);
        double a = (1000 + 700 * u + 300 * w + 1100 * z) / 65536.0;
        maxe = fmax(maxe, fabs(q[3] - a));
        maxe = fmax(maxe, fabs(q[0] - 0.5 * a));
        maxe = fmax(maxe, fabs(q[2] - 0.25 * a));
    }
    printf("  trilinear on a linear field, 20000 random points: max |err| %.3g (bound 1e-12)\n", maxe);
    assert_true(maxe < 1e-12);
    vxref_volume_close(v);

    /* nearest: Q at floor(u + 0.5), clamped */
    s.interpolation = VX_NEAREST;
    v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    double p[3] = { 1.26 * 0.5, 2.49 * 1.25, 6.7 * 2.0 }, q[4], r[4];
    vxref_volume_sample(v, p, q);
    vxref_volume_q(v, 1, 2, 6, r);
    assert_memory_equal(q, r, sizeof q);
    double p2[3] = { 1.5 * 0.5, 2.5 * 1.25, 0.0 };
    vxref_volume_sample(v, p2, q);
    vxref_volume_q(v, 2, 3, 0, r);
    assert_memory_equal(q, r, sizeof q);
    vxref_volume_close(v);
    tb_free(&t);
    free(val);
}

/* The Q cache is bounded and invisible: the same values with evictions. */
static void test_q_cache(void **st)
{
    (void)st;
    vx_state s;
    st_defaults(&s, 4, 4);
    st_volume(&s, VX_INTENSITY16, 130, 130, 80);     /* 17^2*10 = 2890 bricks > 1024 slots */
    uint16_t *val = make_blob(s.nx, s.ny, s.nz);
    tblocks t;
    tb_build(&t, &s, val, NULL);
    char err[256];
    vxref_volume *v = vxref_volume_open(&s, &t.bl, err, sizeof err);
    assert_non_null(v);
    int bad = 0;
    for (int m = 0; m < 4000; m++) {
        int i = (int)(rnd() * s.nx), j = (int)(rnd() * s.ny), k = (int)(rnd() * s.nz);
        double q[4];
        vxref_voxel vox;
        vxref_volume_q(v, i, j, k, q);
        vxref_volume_voxel(v, i, j, k, &vox);
        bad += memcmp(q, vox.q, sizeof q) != 0;
    }
    assert_int_equal(bad, 0);
    assert_true(vxref_volume_evaluations(v) >= 4000);
    vxref_volume_close(v);
    tb_free(&t);
    free(val);
}

/* ---------------- step 9: fragment operations ---------------- */

static void test_fragment_blend(void **st)
{
    (void)st;
    vxref_fb *fb = vxref_fb_create(2, 1);
    vx_state s;
    st_defaults(&s, 2, 1);
    s.blend = true;
    const double d[4] = { 0.2, 0.4, 0.6, 0.5 }, c[4] = { 0.3, 0.1, 0.9, 0.25 };
    struct { VXenum f; double v[4]; } fs[] = {   /* factor values for src c, dst d */
        { VX_ZERO, { 0, 0, 0, 0 } },
        { VX_ONE, { 1, 1, 1, 1 } },
        { VX_SRC_COLOR, { 0.3, 0.1, 0.9, 0.25 } },
        { VX_ONE_MINUS_SRC_COLOR, { 0.7, 0.9, 0.1, 0.75 } },
        { VX_SRC_ALPHA, { 0.25, 0.25, 0.25, 0.25 } },
        { VX_ONE_MINUS_SRC_ALPHA, { 0.75, 0.75, 0.75, 0.75 } },
        { VX_DST_ALPHA, { 0.5, 0.5, 0.5, 0.5 } },
        { VX_ONE_MINUS_DST_ALPHA, { 0.5, 0.5, 0.5, 0.5 } },
        { VX_DST_COLOR, { 0.2, 0.4, 0.6, 0.5 } },
        { VX_ONE_MINUS_DST_COLOR, { 0.8, 0.6, 0.4, 0.5 } },
    };
    double maxe = 0;
    for (size_t a = 0; a < sizeof fs / sizeof fs[0]; a++) {
        for (size_t b = 0; b < sizeof fs / sizeof fs[0]; b++) {
            VXenum eq[3] = { VX_FUNC_ADD, VX_FUNC_SUBTRACT, VX_FUNC_REVERSE_SUBTRACT };
            for (int e = 0; e < 3; e++) {
                memcpy(fb->rgba, d, sizeof d);
                s.blend_src = fs[a].f;
                s.blend_dst = fs[b].f;
                s.blend_equation = eq[e];
                vxref_fragment(fb, &s, 0, 0, c, 0.5);
                for (int ch = 0; ch < 4; ch++) {
                    double sv = c[ch] * fs[a].v[ch], dv = d[ch] * fs[b].v[ch];
                    double want = e == 0 ? sv + dv : e == 1 ? sv - dv : dv - sv;
                    want = want < 0 ? 0 : want > 1 ? 1 : want;
                    maxe = fmax(maxe, fabs(fb->rgba[ch] - want));
                }
            }
        }
    }
    printf("  10x10 factors x 3 equations: max |err| %.3g (bound 1e-15)\n", maxe);
    assert_true(maxe < 1e-15);
    /* MIN / MAX ignore the factors */
    s.blend_src = VX_ZERO;
    s.blend_dst = VX_ZERO;
    s.blend_equation = VX_MAX;
    memcpy(fb->rgba, d, sizeof d);
    vxref_fragment(fb, &s, 0, 0, c, 0.5);
    assert_true(fb->rgba[0] == 0.3 && fb->rgba[1] == 0.4 && fb->rgba[2] == 0.9 && fb->rgba[3] == 0.5);
    s.blend_equation = VX_MIN;
    memcpy(fb->rgba, d, sizeof d);
    vxref_fragment(fb, &s, 0, 0, c, 0.5);
    assert_true(fb->rgba[0] == 0.2 && fb->rgba[1] == 0.1 && fb->rgba[2] == 0.6 && fb->rgba[3] == 0.25);
    /* blending disabled: the fragment replaces; colour mask respected */
    s.blend = false;
    s.color_mask[1] = false;
    memcpy(fb->rgba, d, sizeof d);
    vxref_fragment(fb, &s, 0, 0, c, 0.5);
    assert_true(fb->rgba[0] == 0.3 && fb->rgba[1] == 0.4 && fb->rgba[2] == 0.9 && fb->rgba[3] == 0.25);
    /* depth not written without the depth test */
    assert_true(fb->depth[0] == 1.0);
    /* outside the buffer: ignored */
    vxref_fragment(fb, &s, 5, 0, c, 0.5);
    vxref_fragment(fb, &s, -1, 0, c, 0.5);
    vxref_fb_destroy(fb);
}

static void test_fragment_tests(void **st)
{
    (void)st;
    vxref_fb *fb = vxref_fb_create(1, 1);
    vx_state s;
    st_defaults(&s, 1, 1);
    VXenum fn[8] = { VX_NEVER, VX_LESS, VX_EQUAL, VX_LEQUAL, VX_GREATER, VX_NOTEQUAL, VX_GEQUAL, VX_ALWAYS };
    /* pass tables for value < ref, == ref, > ref */
    int pass[8][3] = { {0,0,0}, {1,0,0}, {0,1,0}, {1,1,0}, {0,0,1}, {1,0,1}, {0,1,1}, {1,1,1} };
    double vals[3] = { 0.25, 0.5, 0.75 };
    for (int f = 0; f < 8; f++) {
        for (int v = 0; v < 3; v++) {
            /* alpha test against ref 0.5 */
            st_defaults(&s, 1, 1);
            s.alpha_test = true;
            s.alpha_func = fn[f];
            s.alpha_ref = 0.5;
            fb->rgba[0] = fb->rgba[1] = fb->rgba[2] = fb->rgba[3] = 0;
            double c[4] = { 1, 1, 1, vals[v] };
            vxref_fragment(fb, &s, 0, 0, c, 0.5);
            assert_int_equal(fb->rgba[0] == 1.0, pass[f][v]);
            /* depth test against stored 0.5 */
            st_defaults(&s, 1, 1);
            s.depth_test = true;
            s.depth_func = fn[f];
            fb->rgba[0] = 0;
            fb->depth[0] = 0.5;
            double c2[4] = { 1, 1, 1, 1 };
            vxref_fragment(fb, &s, 0, 0, c2, vals[v]);
            assert_int_equal(fb->rgba[0] == 1.0, pass[f][v]);
            assert_true(fb->depth[0] == (pass[f][v] ? vals[v] : 0.5));
        }
    }
    /* depth mask off: tested but not written */
    s.depth_func = VX_LESS;
    s.depth_mask = false;
    fb->depth[0] = 0.5;
    double c3[4] = { 0.5, 0.5, 0.5, 0.5 };
    vxref_fragment(fb, &s, 0, 0, c3, 0.25);
    assert_true(fb->rgba[0] == 0.5 && fb->depth[0] == 0.5);
    vxref_fb_destroy(fb);
}

static void test_clear_and_read(void **st)
{
    (void)st;
    assert_null(vxref_fb_create(0, 4));
    assert_null(vxref_fb_create(4, 4097));
    vxref_fb *fb = vxref_fb_create(3, 2);
    assert_non_null(fb);
    vx_state s;
    st_defaults(&s, 3, 2);
    s.clear_color[0] = 0.5;
    s.clear_color[1] = 1.5;            /* clamped */
    s.clear_color[2] = 1.0 / 255.0 * 0.49;
    s.clear_color[3] = 0.25;
    s.clear_depth = 0.75;
    assert_int_equal(vxref_clear(fb, &s, VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT), VX_NO_ERROR);
    assert_int_equal(vxref_clear(fb, &s, 0x1), VX_INVALID_VALUE);
    uint8_t ub[24];
    vxref_read_pixels(fb, 0, 0, 3, 2, VX_RGBA, VX_UNSIGNED_BYTE, ub);
    assert_int_equal(ub[0], 128);      /* floor(127.5 + 0.5) */
    assert_int_equal(ub[1], 255);
    assert_int_equal(ub[2], 0);
    assert_int_equal(ub[3], 64);       /* floor(63.75 + 0.5) */
    float fl[8], dz[6];
    vxref_read_pixels(fb, 1, 1, 2, 1, VX_RGBA, VX_FLOAT, fl);
    assert_true(fl[0] == 0.5f && fl[1] == 1.0f && fl[3] == 0.25f);
    vxref_read_pixels(fb, 0, 0, 3, 2, VX_DEPTH_COMPONENT, VX_FLOAT, dz);
    assert_true(dz[5] == 0.75f);
    /* write masks apply, as OpenGL's glClear */
    s.clear_color[0] = 0.0;
    s.color_mask[0] = false;
    s.depth_mask = false;
    s.clear_depth = 0.1;
    vxref_clear(fb, &s, VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    double px[4], z;
    vxref_fb_pixel(fb, 2, 1, px, &z);
    assert_true(px[0] == 0.5 && z == 0.75);
    vxref_fb_pixel(fb, 9, 1, px, &z);
    assert_true(px[0] == 0 && z == 0);
    assert_int_equal(vxref_to_ubyte(-0.3), 0);
    assert_int_equal(vxref_to_ubyte(0.5 / 255.0), 1);
    assert_int_equal(vxref_to_ubyte(0.49 / 255.0), 0);
    vxref_fb_destroy(fb);
}

/* ---------------- whole volume draws ---------------- */

/* Skipped blocks draw exactly like the same blocks full of zeros (LUT(0) alpha = 0). */
static void test_skipped_blocks(void **st)
{
    (void)st;
    vx_state s;
    st_defaults(&s, 32, 32);
    st_volume(&s, VX_INTENSITY16, 24, 24, 24);
    s.block = 8;
    st_ortho_view(&s, -2, 26, -2, 26);
    vx_mat_rotate(s.modelview, 20, 1, 1, 0);
    s.blend = true;
    s.blend_src = VX_ONE;
    s.blend_dst = VX_ONE_MINUS_SRC_ALPHA;
    s.lighting = true;
    s.light[0].enabled = true;
    uint16_t *val = make_blob(24, 24, 24);
    tblocks full, zero;
    tb_build(&full, &s, val, NULL);
    /* blocks 3, 13, 20 skipped; the comparison volume has them zeroed */
    int skip[3] = { 3, 13, 20 };
    for (int m = 0; m < 3; m++) {
        int lo[3], dim[3];
        vx_block_extent(&full.g, skip[m], lo, dim);
        for (int k = lo[2]; k < lo[2] + dim[2]; k++)
            for (int j = lo[1]; j < lo[1] + dim[1]; j++)
                for (int i = lo[0]; i < lo[0] + dim[0]; i++)
                    val[i + 24 * (j + 24 * k)] = 0;
        full.act[skip[m]] = VX_SKIP;
    }
    tb_build(&zero, &s, val, NULL);
    vxref_fb *a = vxref_fb_create(32, 32), *b = vxref_fb_create(32, 32);
    char err[256];
    assert_int_equal(vxref_draw_volume(a, &s, &full.bl, err, sizeof err), VX_NO_ERROR);
    assert_int_equal(vxref_draw_volume(b, &s, &zero.bl, err, sizeof err), VX_NO_ERROR);
    printf("  skipped vs zeroed blocks: max |diff| %.3g (bound 0, bit-identical), alpha sum %.6g\n",
           fb_max_diff(a, b), fb_sum_alpha(a));
    assert_true(fb_sum_alpha(a) > 10);
    assert_true(fb_identical(a, b));
    /* a skipped block's pointer is never read */
    full.ptr[3] = (free(full.ptr[3]), NULL);
    vxref_fb *c = vxref_fb_create(32, 32);
    assert_int_equal(vxref_draw_volume(c, &s, &full.bl, err, sizeof err), VX_NO_ERROR);
    assert_true(fb_identical(a, c));
    vxref_fb_destroy(a);
    vxref_fb_destroy(b);
    vxref_fb_destroy(c);
    tb_free(&full);
    tb_free(&zero);
    free(val);
}

static void test_compressed_blocks(void **st)
{
    (void)st;
    VXenum fmts[3] = { VX_INTENSITY8_INDEX8, VX_INTENSITY12, VX_INTENSITY16 };
    for (int f = 0; f < 3; f++) {
        vx_state s;
        st_defaults(&s, 24, 24);
        st_volume(&s, fmts[f], 20, 18, 17);
        s.block = 8;
        st_ortho_view(&s, -1, 21, -1, 21);
        vx_mat_rotate(s.modelview, 30, 0.3, 1, 0.2);
        s.blend = true;
        s.blend_dst = VX_ONE_MINUS_SRC_ALPHA;
        if (s.has_index)
            s.field[VX_FIELD_INDEX] = (vx_field){ 2, 0 };
        if (s.has_index)
            s.field[VX_FIELD_INTENSITY] = (vx_field){ 14, 2 };
        uint16_t *val = make_blob(20, 18, 17);
        uint8_t *idx = malloc(20 * 18 * 17);
        for (int i = 0; i < 20 * 18 * 17; i++) {
            if (fmts[f] == VX_INTENSITY8_INDEX8)
                val[i] >>= 8;
            if (fmts[f] == VX_INTENSITY12)
                val[i] = (uint16_t)((val[i] >> 4) | 0xA000);   /* junk high bits */
            if (val[i] < 3000 && fmts[f] != VX_INTENSITY8_INDEX8)
                val[i] = 0;                                     /* runs of zeros to code */
            idx[i] = (uint8_t)(i % 7 == 0 ? 0 : (i / 13) & 0xff);
        }
        tblocks raw, comp;
        tb_build(&raw, &s, val, idx);
        tb_build(&comp, &s, val, idx);
        tb_compress(&comp);
        long rb = 0, cb = 0;
        for (int b = 0; b < raw.g.count; b++) {
            rb += raw.size[b];
            cb += comp.size[b];
        }
        vxref_fb *a = vxref_fb_create(24, 24), *b = vxref_fb_create(24, 24);
        char err[256];
        assert_int_equal(vxref_draw_volume(a, &s, &raw.bl, err, sizeof err), VX_NO_ERROR);
        assert_int_equal(vxref_draw_volume(b, &s, &comp.bl, err, sizeof err), VX_NO_ERROR);
        printf("  format 0x%x: %ld raw bytes, %ld compressed; images bit-identical: %s\n",
               fmts[f], rb, cb, fb_identical(a, b) ? "yes" : "NO");
        assert_true(fb_sum_alpha(a) > 1);
        assert_true(fb_identical(a, b));
        vxref_fb_destroy(a);
        vxref_fb_destroy(b);
        tb_free(&raw);
        tb_free(&comp);
        free(val);
        free(idx);
    }
}

/* An opaque plane drawn first with the depth test: the samples behind it add
** exactly nothing, so the image equals the volume with the slices behind the
** plane zeroed (samples on voxel slices use only their own slice). */
static void test_opaque_plane(void **st)
{
    (void)st;
    enum { W = 32, N = 16 };
    VXenum orders[2] = { VX_BACK_TO_FRONT, VX_FRONT_TO_BACK };
    for (int o = 0; o < 2; o++) {
        vx_state s;
        st_defaults(&s, W, W);
        st_volume(&s, VX_INTENSITY16, N, N, N);
        s.block = 8;
        /* power-of-two extents: the unprojection is exact, samples sit on integer z */
        vx_mat_identity(s.projection);
        assert_true(vx_mat_ortho(s.projection, -8, 24, -8, 24, -128, 128));
        s.ordering = orders[o];
        s.blend = true;
        if (o == 0) {
            s.blend_src = VX_ONE;
            s.blend_dst = VX_ONE_MINUS_SRC_ALPHA;
        } else {
            s.blend_src = VX_ONE_MINUS_DST_ALPHA;
            s.blend_dst = VX_ONE;
        }
        uint16_t *val = make_blob(N, N, N);
        tblocks full, cut;
        tb_build(&full, &s, val, NULL);
        /* plane at z = 6.5: slices 0..6 are behind it (the view looks down -z) */
        for (int k = 0; k <= 6; k++)
            for (int i = 0; i < N * N; i++)
                val[i + N * N * k] = 0;
        tb_build(&cut, &s, val, NULL);
        vxref_fb *a = vxref_fb_create(W, W), *b = vxref_fb_create(W, W);
        vx_state g = s;
        g.blend = false;
        g.depth_test = true;
        float pos[12] = { -10, -10, 6.5f, 40, -10, 6.5f, -10, 40, 6.5f, 40, 40, 6.5f };
        float col[16] = { 0 };
        vx_tri_batch tb = { VX_TRIANGLE_STRIP, 4, pos, NULL, col };
        char err[256];
        assert_int_equal(vxref_draw_triangles(a, &g, &tb, err, sizeof err), VX_NO_ERROR);
        int covered = 0;
        for (int i = 0; i < W * W; i++)
            covered += a->depth[i] < 1.0;
        assert_int_equal(covered, W * W);
        s.depth_test = true;
        s.depth_mask = false;
        assert_int_equal(vxref_draw_volume(a, &s, &full.bl, err, sizeof err), VX_NO_ERROR);
        s.depth_test = false;
        assert_int_equal(vxref_draw_volume(b, &s, &cut.bl, err, sizeof err), VX_NO_ERROR);
        printf("  %s: plane vs analytically cut volume: max |diff| %.3g (bound 0), alpha sum %.5g\n",
               o ? "front-to-back" : "back-to-front", fb_max_diff(a, b), fb_sum_alpha(a));
        assert_true(fb_sum_alpha(b) > 1);
        assert_true(fb_max_diff(a, b) == 0.0);
        vxref_fb_destroy(a);
        vxref_fb_destroy(b);
        tb_free(&full);
        tb_free(&cut);
        free(val);
    }
}

/* ---------------- errors ---------------- */

static void test_volume_errors(void **st)
{
    (void)st;
    vx_state s;
    st_defaults(&s, 8, 8);
    st_volume(&s, VX_INTENSITY8, 10, 10, 10);
    s.block = 4;
    st_ortho_view(&s, 0, 10, 0, 10);
    uint16_t *val = make_blob(10, 10, 10);
    for (int i = 0; i < 1000; i++)
        val[i] = (uint16_t)(val[i] >> 8);
    tblocks t;
    tb_build(&t, &s, val, NULL);
    vxref_fb *fb = vxref_fb_create(8, 8);
    char err[256];

    vx_block_list bad = t.bl;
    bad.count = 3;
    assert_int_equal(vxref_draw_volume(fb, &s, &bad, err, sizeof err), VX_INVALID_OPERATION);
    printf("  wrong block count: %s\n", err);
    assert_non_null(strstr(err, "27"));

    void *keep = t.ptr[5];
    t.ptr[5] = NULL;
    assert_int_equal(vxref_draw_volume(fb, &s, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    printf("  NULL block: %s\n", err);
    assert_non_null(strstr(err, "block 5"));
    t.ptr[5] = keep;

    t.act[2] = 0x1234;
    assert_int_equal(vxref_draw_volume(fb, &s, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    printf("  bad action: %s\n", err);
    assert_non_null(strstr(err, "block 2"));
    t.act[2] = VX_RENDER_UNCOMPRESSED;

    t.size[7] = 10;
    assert_int_equal(vxref_draw_volume(fb, &s, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    printf("  short block: %s\n", err);
    assert_non_null(strstr(err, "block 7"));
    t.size[7] = 64;

    /* compressed without sizes */
    tblocks c;
    tb_build(&c, &s, val, NULL);
    tb_compress(&c);
    vx_block_list nosize = c.bl;
    nosize.size = NULL;
    assert_int_equal(vxref_draw_volume(fb, &s, &nosize, err, sizeof err), VX_INVALID_OPERATION);
    printf("  compressed without sizes: %s\n", err);

    /* a malformed compressed block fails the draw before anything is drawn */
    vxref_fb *ref = vxref_fb_create(8, 8);
    c.size[26] = c.size[26] > 1 ? c.size[26] / 2 : 0;
    s.blend = true;
    assert_int_equal(vxref_draw_volume(fb, &s, &c.bl, err, sizeof err), VX_INVALID_OPERATION);
    printf("  truncated compressed block: %s\n", err);
    assert_non_null(strstr(err, "block 26"));
    assert_true(fb_identical(fb, ref));

    /* state problems */
    vx_state s2 = s;
    s2.field[VX_FIELD_GRADIENT] = (vx_field){ 4, 14 };
    assert_int_equal(vxref_draw_volume(fb, &s2, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    printf("  field outside the LUT: %s\n", err);
    assert_non_null(strstr(err, "gradient"));
    s2 = s;
    s2.field[VX_FIELD_INDEX] = (vx_field){ 0, 40 };      /* absent: its shift is irrelevant */
    assert_int_equal(vxref_draw_volume(fb, &s2, &t.bl, err, sizeof err), VX_NO_ERROR);
    memcpy(fb->rgba, ref->rgba, sizeof(double) * 4 * 64);
    s2 = s;
    s2.nx = 0;
    assert_int_equal(vxref_draw_volume(fb, &s2, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    printf("  no volume: %s\n", err);
    s2 = s;
    s2.sample_distance = 0;
    assert_int_equal(vxref_draw_volume(fb, &s2, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    s2 = s;
    s2.spacing[1] = -1;
    assert_int_equal(vxref_draw_volume(fb, &s2, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    s2 = s;
    s2.bits = 10;
    assert_int_equal(vxref_draw_volume(fb, &s2, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    s2 = s;
    s2.lut = NULL;
    assert_int_equal(vxref_draw_volume(fb, &s2, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    s2 = s;
    s2.block = 0;
    assert_int_equal(vxref_draw_volume(fb, &s2, &t.bl, err, sizeof err), VX_INVALID_OPERATION);
    assert_null(vxref_volume_open(&s2, &t.bl, NULL, 0));
    assert_true(fb_identical(fb, ref));

    /* a singular projection draws nothing, without an error */
    s2 = s;
    memset(s2.projection, 0, sizeof s2.projection);
    assert_int_equal(vxref_draw_volume(fb, &s2, &t.bl, err, sizeof err), VX_NO_ERROR);
    assert_true(fb_identical(fb, ref));
    assert_int_equal(vxref_draw_volume(fb, &s, &t.bl, err, sizeof err), VX_NO_ERROR);
    assert_true(fb_sum_alpha(fb) > 0);

    vxref_fb_destroy(fb);
    vxref_fb_destroy(ref);
    tb_free(&t);
    tb_free(&c);
    free(val);
}

/* ---------------- geometry ---------------- */

static void geo_state(vx_state *s, int w, int h)
{
    st_defaults(s, w, h);
    vx_mat_identity(s->projection);
    assert_true(vx_mat_ortho(s->projection, 0, w, 0, h, -1, 1));
}

/* Additive blending counts how often each pixel is covered (flat shading, so
** the colour is exactly the vertex colour: barycentric sums are not exactly 1). */
static void count_state(vx_state *s, int w, int h)
{
    geo_state(s, w, h);
    s->shade_model = VX_FLAT;
    s->blend = true;
    s->blend_src = VX_ONE;
    s->blend_dst = VX_ONE;
}

static void test_geometry_top_left(void **st)
{
    (void)st;
    enum { W = 16 };
    vx_state s;
    count_state(&s, W, W);
    vxref_fb *fb = vxref_fb_create(W, W);
    /* a square with corners on pixel centres, split along the diagonal through
    ** centres: every centre on an edge is owned by exactly one triangle */
    float pos[18] = { 2.5f, 2.5f, 0, 12.5f, 2.5f, 0, 12.5f, 12.5f, 0,
                      2.5f, 2.5f, 0, 12.5f, 12.5f, 0, 2.5f, 12.5f, 0 };
    float col[24];
    for (int i = 0; i < 24; i++)
        col[i] = 0.125f;
    vx_tri_batch t = { VX_TRIANGLES, 6, pos, NULL, col };
    char err[128];
    assert_int_equal(vxref_draw_triangles(fb, &s, &t, err, sizeof err), VX_NO_ERROR);
    int once = 0, twice = 0;
    for (int y = 0; y < W; y++)
        for (int x = 0; x < W; x++) {
            double c = fb->rgba[4 * (y * W + x)];
            once += c == 0.125;
            twice += c > 0.125;
        }
    /* y-up top-left rule: the left (x = 2.5) and top (y = 12.5) edges are owned, the
    ** right and bottom ones are not: columns 2..11, rows 3..12 */
    int expect = 0;
    for (int y = 0; y < W; y++)
        for (int x = 0; x < W; x++) {
            bool in = x >= 2 && x <= 11 && y >= 3 && y <= 12;
            expect += in;
            assert_true(fb->rgba[4 * (y * W + x)] == (in ? 0.125 : 0.0));
        }
    printf("  square of 10x10 pixel centres: %d covered once (want %d), %d twice (want 0)\n",
           once, expect, twice);
    assert_int_equal(once, 100);
    assert_int_equal(twice, 0);

    /* a fan of triangles round a centre, and a mesh of random strips: never twice, no gap */
    vxref_fb_destroy(fb);
    enum { G = 7 };
    fb = vxref_fb_create(64, 64);
    count_state(&s, 64, 64);
    float grid[G][G][2];
    for (int j = 0; j < G; j++)
        for (int i = 0; i < G; i++) {
            grid[j][i][0] = 4.0f + 9.0f * i + (i > 0 && i < G - 1 ? (float)(rnd() * 6 - 3) : 0);
            grid[j][i][1] = 4.0f + 9.0f * j + (j > 0 && j < G - 1 ? (float)(rnd() * 6 - 3) : 0);
            if (i == 3 && j == 3) {          /* a vertex exactly on a pixel centre */
                grid[j][i][0] = 31.5f;
                grid[j][i][1] = 31.5f;
            }
        }
    for (int j = 0; j + 1 < G; j++) {
        float sp[2 * G * 3], sc[2 * G * 4];
        for (int i = 0; i < G; i++) {
            for (int r = 0; r < 2; r++) {
                float *p = &sp[3 * (2 * i + r)];
                p[0] = grid[j + 1 - r][i][0];
                p[1] = grid[j + 1 - r][i][1];
                p[2] = 0;
            }
        }
        for (int i = 0; i < 2 * G * 4; i++)
            sc[i] = 0.125f;
        vx_tri_batch strip = { VX_TRIANGLE_STRIP, 2 * G, sp, NULL, sc };
        assert_int_equal(vxref_draw_triangles(fb, &s, &strip, err, sizeof err), VX_NO_ERROR);
    }
    int gaps = 0, doubles = 0, cov = 0;
    for (int y = 0; y < 64; y++)
        for (int x = 0; x < 64; x++) {
            double c = fb->rgba[4 * (y * 64 + x)];
            bool in = x + 0.5 > 4 && x + 0.5 < 58 && y + 0.5 > 4 && y + 0.5 < 58;
            if (in && c == 0)
                gaps++;
            if (c > 0.125)
                doubles++;
            cov += c > 0;
        }
    printf("  jittered mesh of %d triangles: %d pixels, %d gaps, %d covered twice (want 0, 0)\n",
           2 * (G - 1) * (G - 1), cov, gaps, doubles);
    assert_int_equal(gaps, 0);
    assert_int_equal(doubles, 0);
    vxref_fb_destroy(fb);
}

static void test_geometry_gouraud_flat(void **st)
{
    (void)st;
    enum { W = 16 };
    vx_state s;
    geo_state(&s, W, W);
    vxref_fb *fb = vxref_fb_create(W, W);
    /* vertex 2 sits on the centre of pixel (1,13) where a left and a top edge
    ** meet, so the top-left rule gives that pixel to this triangle */
    float pos[9] = { 1.5f, 1.5f, 0, 13.5f, 13.5f, 0, 1.5f, 13.5f, 0 };
    float col[12] = { 1, 0, 0, 1, 0, 1, 0, 0.5f, 0, 0, 1, 0.25f };
    vx_tri_batch t = { VX_TRIANGLES, 3, pos, NULL, col };
    char err[128];
    assert_int_equal(vxref_draw_triangles(fb, &s, &t, err, sizeof err), VX_NO_ERROR);
    double px[4], z;
    vxref_fb_pixel(fb, 1, 13, px, &z);
    check_close("Gouraud at vertex 2: blue", px[2], 1.0, 1e-12);
    check_close("Gouraud at vertex 2: alpha", px[3], 0.25, 1e-12);
    /* the centroid (5.5,9.5) has barycentrics (1/3, 1/3, 1/3) */
    vxref_fb_pixel(fb, 5, 9, px, &z);
    check_close("Gouraud at the centroid: red 1/3", px[0], 1.0 / 3.0, 1e-12);
    check_close("Gouraud at the centroid: alpha", px[3], (1 + 0.5 + 0.25) / 3.0, 1e-12);
    /* a general point, (8.5,10.5) = A + 7/12 (B-A) + 2/12 (C-A): linear in window space */
    vxref_fb_pixel(fb, 8, 10, px, &z);
    check_close("Gouraud at (8.5,10.5): red 3/12", px[0], 3.0 / 12.0, 1e-12);
    check_close("Gouraud at (8.5,10.5): green 7/12", px[1], 7.0 / 12.0, 1e-12);
    check_close("Gouraud at (8.5,10.5): blue 2/12", px[2], 2.0 / 12.0, 1e-12);
    /* flat: the last vertex's colour everywhere */
    s.shade_model = VX_FLAT;
    memset(fb->rgba, 0, sizeof(double) * 4 * W * W);
    vxref_draw_triangles(fb, &s, &t, err, sizeof err);
    vxref_fb_pixel(fb, 8, 10, px, &z);
    assert_true(px[0] == 0 && px[1] == 0 && px[2] == 1 && px[3] == 0.25);
    vxref_fb_destroy(fb);
}

static void test_geometry_depth_and_strips(void **st)
{
    (void)st;
    enum { W = 24 };
    vx_state s;
    geo_state(&s, W, W);
    s.depth_test = true;
    vxref_fb *fb = vxref_fb_create(W, W);
    float near_t[9] = { 0, 0, 0.5f, 20, 0, 0.5f, 0, 20, 0.5f };      /* z_eye 0.5: window 0.25 */
    float far_t[9] = { 4, 4, -0.5f, 24, 4, -0.5f, 4, 24, -0.5f };
    float red[12] = { 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1 }, blue[12] = { 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1 };
    vx_tri_batch a = { VX_TRIANGLES, 3, near_t, NULL, red }, b = { VX_TRIANGLES, 3, far_t, NULL, blue };
    char err[128];
    vxref_draw_triangles(fb, &s, &a, err, sizeof err);
    vxref_draw_triangles(fb, &s, &b, err, sizeof err);
    double px[4], z;
    vxref_fb_pixel(fb, 6, 6, px, &z);
    assert_true(px[0] == 1 && px[2] == 0);
    check_close("depth of the near triangle", z, 0.25, 1e-15);
    vxref_fb_pixel(fb, 10, 14, px, &z);       /* only the far one covers it */
    assert_true(px[2] == 1);
    check_close("depth of the far triangle", z, 0.75, 1e-15);
    /* the other order gives the same picture */
    vxref_fb *fb2 = vxref_fb_create(W, W);
    vxref_draw_triangles(fb2, &s, &b, err, sizeof err);
    vxref_draw_triangles(fb2, &s, &a, err, sizeof err);
    assert_true(fb_identical(fb, fb2));
    /* without the depth test the last one wins */
    s.depth_test = false;
    vxref_draw_triangles(fb2, &s, &b, err, sizeof err);
    vxref_fb_pixel(fb2, 6, 6, px, &z);
    assert_true(px[2] == 1);

    /* strips = the equivalent triangles (odd triangles swapped) */
    enum { NV = 9 };
    float sp[NV * 3], sc[NV * 4], tp[(NV - 2) * 9], tc[(NV - 2) * 12];
    for (int i = 0; i < NV; i++) {
        sp[3 * i] = (float)(1 + 2.6 * i + rnd());
        sp[3 * i + 1] = (float)((i & 1) ? 19 + rnd() * 3 : 2 + rnd() * 3);
        sp[3 * i + 2] = (float)(rnd() - 0.5);
        for (int c = 0; c < 4; c++)
            sc[4 * i + c] = (float)rnd();
    }
    for (int t = 0; t < NV - 2; t++) {
        int idx[3] = { t, t + 1, t + 2 };
        if (t & 1) {
            idx[0] = t + 1;
            idx[1] = t;
        }
        for (int v = 0; v < 3; v++) {
            memcpy(&tp[9 * t + 3 * v], &sp[3 * idx[v]], 3 * sizeof(float));
            memcpy(&tc[12 * t + 4 * v], &sc[4 * idx[v]], 4 * sizeof(float));
        }
    }
    s.depth_test = true;
    VXenum models[2] = { VX_SMOOTH, VX_FLAT };
    for (int m = 0; m < 2; m++) {
        s.shade_model = models[m];
        vxref_fb *f1 = vxref_fb_create(W, W), *f2 = vxref_fb_create(W, W);
        vx_tri_batch strip = { VX_TRIANGLE_STRIP, NV, sp, NULL, sc };
        vx_tri_batch tris = { VX_TRIANGLES, (NV - 2) * 3, tp, NULL, tc };
        vxref_draw_triangles(f1, &s, &strip, err, sizeof err);
        vxref_draw_triangles(f2, &s, &tris, err, sizeof err);
        printf("  strip of %d vertices vs %d triangles (%s): bit-identical %s, alpha sum %.4g\n",
               NV, NV - 2, m ? "flat" : "smooth", fb_identical(f1, f2) ? "yes" : "NO", fb_sum_alpha(f1));
        assert_true(fb_sum_alpha(f1) > 10);
        assert_true(fb_identical(f1, f2));
        vxref_fb_destroy(f1);
        vxref_fb_destroy(f2);
    }
    /* errors: unknown mode; count without positions; fewer than 3 vertices draw nothing */
    vx_tri_batch bad = { 0x7, 3, sp, NULL, sc };
    assert_int_equal(vxref_draw_triangles(fb, &s, &bad, err, sizeof err), VX_INVALID_ENUM);
    printf("  bad mode: %s\n", err);
    vx_tri_batch nop = { VX_TRIANGLES, 3, NULL, NULL, NULL };
    assert_int_equal(vxref_draw_triangles(fb, &s, &nop, err, sizeof err), VX_INVALID_VALUE);
    vx_tri_batch two = { VX_TRIANGLE_STRIP, 2, sp, NULL, sc };
    memcpy(fb2->rgba, fb->rgba, sizeof(double) * 4 * W * W);
    memcpy(fb2->depth, fb->depth, sizeof(double) * W * W);
    assert_int_equal(vxref_draw_triangles(fb, &s, &two, err, sizeof err), VX_NO_ERROR);
    assert_true(fb_identical(fb, fb2));
    vxref_fb_destroy(fb);
    vxref_fb_destroy(fb2);
}

/* Clipping: a triangle far larger than the view, crossing the near plane. */
static void test_geometry_clipping(void **st)
{
    (void)st;
    enum { W = 20 };
    vx_state s;
    geo_state(&s, W, W);
    s.blend = true;
    s.blend_src = VX_ONE;
    s.blend_dst = VX_ONE;
    vxref_fb *fb = vxref_fb_create(W, W);
    /* red = x / 100 is linear in clip space and hence in window space (orthographic);
    ** z runs from -3 to +3 so the near and far planes cut it too */
    float pos[9] = { -100, -100, -3, 200, -100, 3, -100, 200, 0 };
    float col[12] = { 0, 0, 0, 1, 3, 0, 0, 1, 0, 0, 0, 1 };
    int cut = 0;
    vx_tri_batch t = { VX_TRIANGLES, 3, pos, NULL, col };
    char err[128];
    assert_int_equal(vxref_draw_triangles(fb, &s, &t, err, sizeof err), VX_NO_ERROR);
    /* z = -3 l0 + 3 l1 in barycentrics: the clip planes keep |z| <= 1; the vertex
    ** colours are clamped before clipping, so red = l1 */
    int cov = 0, inside_z = 0;
    double maxe = 0;
    for (int y = 0; y < W; y++)
        for (int x = 0; x < W; x++) {
            double px = x + 0.5, py = y + 0.5;
            double l1 = (px + 100) / 300.0, l2 = (py + 100) / 300.0;
            double zz = -3 * (1 - l1 - l2) + 3 * l1;
            bool in = zz >= -1 && zz <= 1;
            inside_z += in;
            double *p = fb->rgba + 4 * (y * W + x);
            cov += p[3] > 0.5;
            assert_true(p[3] < 1.5);                /* never twice */
            if (p[3] > 0.5)
                maxe = fmax(maxe, fabs(p[0] - l1));
        }
    printf("  clipped triangle: %d pixels covered (analytic %d), colour max |err| %.3g (bound 1e-12)\n",
           cov, inside_z, maxe);
    assert_int_equal(cov, inside_z);
    assert_int_equal(cov, W * W);

    /* now a triangle the far plane cuts through the middle of the view; no pixel
    ** centre lies on its edges or on the cut (x = 6.75), where rounding decides */
    float pos2[9] = { 0, 0, 0, 20.25f, 0, -3, 0, 20.25f, 0 };
    memset(fb->rgba, 0, sizeof(double) * 4 * W * W);
    vx_tri_batch t2 = { VX_TRIANGLES, 3, pos2, NULL, col };
    assert_int_equal(vxref_draw_triangles(fb, &s, &t2, err, sizeof err), VX_NO_ERROR);
    cov = 0;
    for (int y = 0; y < W; y++)
        for (int x = 0; x < W; x++) {
            double px = x + 0.5, py = y + 0.5;
            bool in = px + py < 20.25 && px <= 6.75;    /* inside and z_eye >= -1 */
            cut += in;
            cov += fb->rgba[4 * (y * W + x) + 3] > 0.5;
        }
    printf("  far plane cut: %d pixels covered (analytic %d)\n", cov, cut);
    assert_int_equal(cov, cut);
    assert_true(maxe < 1e-12);
    vxref_fb_destroy(fb);
}

static void test_geometry_lighting(void **st)
{
    (void)st;
    vx_state s;
    geo_state(&s, 8, 8);
    s.lighting = true;
    s.light[0].enabled = true;
    float pos[9] = { 0, 0, 0, 8, 0, 0, 0, 8, 0 };
    float nrm[9] = { 0, 0, 2, 0, 0, 2, 0, 0, 2 };       /* normalised after the transform */
    float col[12] = { 0.5f, 0.25f, 1, 0.5f, 0.5f, 0.25f, 1, 0.5f, 0.5f, 0.25f, 1, 0.5f };
    vx_tri_batch t = { VX_TRIANGLES, 3, pos, nrm, col };
    vxref_fb *fb = vxref_fb_create(8, 8);
    char err[128];
    vxref_draw_triangles(fb, &s, &t, err, sizeof err);
    double px[4], z;
    vxref_fb_pixel(fb, 2, 2, px, &z);
    /* colour material: 0.2*c + 1*c (N.L = 1, light 0 diffuse 1), clamped */
    check_close("lit vertex colour r = 1.2*0.5", px[0], 0.6, 1e-12);
    check_close("lit vertex colour g = 1.2*0.25", px[1], 0.3, 1e-12);
    check_close("lit vertex colour b clamped", px[2], 1.0, 1e-12);
    check_close("alpha = vertex alpha", px[3], 0.5, 1e-12);
    s.color_material = false;
    vxref_draw_triangles(fb, &s, &t, err, sizeof err);
    vxref_fb_pixel(fb, 2, 2, px, &z);
    check_close("GL default material: 0.2*0.2 + 0.8", px[0], 0.84, 1e-12);
    /* NULL normal and colour arrays default to (0,0,1) and white */
    vx_tri_batch d = { VX_TRIANGLES, 3, pos, NULL, NULL };
    s.color_material = true;
    vxref_draw_triangles(fb, &s, &d, err, sizeof err);
    vxref_fb_pixel(fb, 2, 2, px, &z);
    check_close("defaults: white, lit 1.2 clamped", px[1], 1.0, 0.0);
    vxref_fb_destroy(fb);
}

/* ---------------- the backend, through the public API ---------------- */

static void test_backend_settings(void **st)
{
    (void)st;
    const char *bad[][2] = {
        { "reference.blok=8", NULL },
        { "reference.block=0", NULL },
        { "reference.block=129", NULL },
        { "reference.block=8x", NULL },
        { "reference.block=", NULL },
        { "reference.block", NULL },
        { "bus.clock=40MHz", NULL },
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        VXcontext *c = vxCreateContext(NULL, 8, 8, bad[i]);
        printf("  settings \"%s\": %s\n", bad[i][0], vxCreateError());
        assert_null(c);
        assert_non_null(strstr(vxCreateError(), "reference"));
    }
    char err[256];
    assert_null(vxref_backend_create(0, 8, NULL, err, sizeof err));
    printf("  drawable 0x8: %s\n", err);
    assert_null(vxref_backend_create(8, 8, bad[0], NULL, 0));    /* no message buffer: no crash */

    const char *good[3] = { "reference.block=16", "reference.block=5", NULL };
    VXcontext *c = vxCreateContext("reference", 12, 10, good);   /* the last one wins */
    assert_non_null(c);
    vxMakeCurrent(c);
    VXint v[2] = { 0, 0 };
    vxGetIntegerv(VX_BLOCK_SIZE, v);
    assert_int_equal(v[0], 5);
    vxGetIntegerv(VX_LUT_SIZE, v);
    assert_int_equal(v[0], 65536);
    assert_string_equal(vxGetString(VX_RENDERER), "reference");
    VXcontext *d = vxCreateContext(NULL, 8, 8, NULL);
    vxMakeCurrent(d);
    vxGetIntegerv(VX_BLOCK_SIZE, v);
    assert_int_equal(v[0], 32);                                   /* the default */
    vxMakeCurrent(NULL);
    vxDestroyContext(d);

    /* a full frame through the API: clear, geometry, volume, read-back */
    vxMakeCurrent(c);
    vxref_fb *fb = vxref_backend_fb(vx_context_backend(c));
    assert_non_null(fb);
    assert_int_equal(fb->w, 12);
    assert_int_equal(fb->h, 10);
    vxClearColor(0.25f, 0.5f, 0.75f, 1.0f);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    VXubyte px[4];
    vxReadPixels(3, 4, 1, 1, VX_RGBA, VX_UNSIGNED_BYTE, px);
    assert_int_equal(px[0], 64);
    assert_int_equal(px[1], 128);
    assert_int_equal(px[2], 191);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(0, 12, 0, 10, -1, 1);
    float pos[9] = { 0, 0, 0, 12, 0, 0, 0, 10, 0 };
    vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxReadPixels(1, 1, 1, 1, VX_RGBA, VX_UNSIGNED_BYTE, px);
    assert_int_equal(px[0], 255);                                 /* default colour white */
    vxVolumeSize(7, 6, 5);
    uint8_t vol[210];
    for (int i = 0; i < 210; i++)
        vol[i] = (uint8_t)(i + 40);
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 7, 6, 5, vol, NULL, 5, &b), VX_NO_ERROR);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxSwapBuffers();
    vxFinish();
    float f[4];
    vxReadPixels(11, 9, 1, 1, VX_RGBA, VX_FLOAT, f);
    assert_true(f[0] == 0.25f);                                   /* outside both */
    vxuFreeBlocks(&b);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

/* The hand-filled defaults these tests use are the API layer's defaults. */
static void test_defaults_match_api(void **st)
{
    (void)st;
    VXcontext *c = vxCreateContext(NULL, 9, 7, NULL);
    assert_non_null(c);
    const vx_state *a = vx_context_state(c);
    vx_state h;
    st_defaults(&h, 9, 7);
    assert_int_equal(a->width, h.width);
    assert_int_equal(a->height, h.height);
    assert_int_equal(a->format, h.format);
    assert_int_equal(a->bits, h.bits);
    assert_int_equal(a->block, h.block);
    assert_memory_equal(a->spacing, h.spacing, sizeof h.spacing);
    assert_true(a->gradient_scale == h.gradient_scale && a->gradient_epsilon == h.gradient_epsilon);
    assert_memory_equal(a->field, h.field, sizeof h.field);
    assert_int_equal(a->lut_size, h.lut_size);
    assert_memory_equal(a->lut, h.lut, sizeof(float) * 4 * (size_t)h.lut_size);
    assert_true(a->lut_ref_distance == h.lut_ref_distance);
    assert_int_equal(a->lighting, h.lighting);
    for (int l = 0; l < VX_NUM_LIGHTS; l++) {
        assert_int_equal(a->light[l].enabled, h.light[l].enabled);
        assert_memory_equal(a->light[l].ambient, h.light[l].ambient, 4 * sizeof(double));
        assert_memory_equal(a->light[l].diffuse, h.light[l].diffuse, 4 * sizeof(double));
        assert_memory_equal(a->light[l].specular, h.light[l].specular, 4 * sizeof(double));
        assert_memory_equal(a->light[l].position, h.light[l].position, 4 * sizeof(double));
        assert_memory_equal(a->light[l].attenuation, h.light[l].attenuation, 3 * sizeof(double));
    }
    assert_memory_equal(a->light_model_ambient, h.light_model_ambient, 4 * sizeof(double));
    assert_memory_equal(a->mat_specular, h.mat_specular, 4 * sizeof(double));
    assert_memory_equal(a->mat_emission, h.mat_emission, 4 * sizeof(double));
    assert_true(a->mat_shininess == h.mat_shininess);
    assert_int_equal(a->local_viewer, h.local_viewer);
    assert_int_equal(a->two_side, h.two_side);
    assert_int_equal(a->color_material, h.color_material);
    assert_memory_equal(a->modelview, h.modelview, sizeof h.modelview);
    assert_memory_equal(a->projection, h.projection, sizeof h.projection);
    assert_memory_equal(a->viewport, h.viewport, sizeof h.viewport);
    assert_memory_equal(a->depth_range, h.depth_range, sizeof h.depth_range);
    assert_true(a->sample_distance == h.sample_distance);
    assert_int_equal(a->interpolation, h.interpolation);
    assert_int_equal(a->ordering, h.ordering);
    assert_int_equal(a->early_termination, h.early_termination);
    assert_true(a->termination_threshold == h.termination_threshold);
    assert_int_equal(a->depth_test, h.depth_test);
    assert_int_equal(a->depth_func, h.depth_func);
    assert_int_equal(a->depth_mask, h.depth_mask);
    assert_int_equal(a->alpha_test, h.alpha_test);
    assert_int_equal(a->alpha_func, h.alpha_func);
    assert_true(a->alpha_ref == h.alpha_ref);
    assert_int_equal(a->blend, h.blend);
    assert_int_equal(a->blend_src, h.blend_src);
    assert_int_equal(a->blend_dst, h.blend_dst);
    assert_int_equal(a->blend_equation, h.blend_equation);
    assert_memory_equal(a->color_mask, h.color_mask, sizeof h.color_mask);
    assert_int_equal(a->shade_model, h.shade_model);
    assert_memory_equal(a->clear_color, h.clear_color, sizeof h.clear_color);
    assert_true(a->clear_depth == h.clear_depth);
    vxDestroyContext(c);
}

/* The backend's own operations, error messages included. */
static void test_backend_ops(void **st)
{
    (void)st;
    char err[256];
    vx_backend *b = vxref_backend_create(6, 4, NULL, err, sizeof err);
    assert_non_null(b);
    assert_string_equal(b->ops->name, "reference");
    vx_caps caps;
    b->ops->caps(b, &caps);
    assert_int_equal(caps.block, 32);
    assert_true(caps.max_viewport[0] == 4096 && caps.max_volume_dim > 0);
    vx_state s;
    st_defaults(&s, 6, 4);
    assert_int_equal(b->ops->clear(b, &s, 0x8), VX_INVALID_VALUE);
    printf("  clear with a bad mask: %s\n", b->ops->last_message(b));
    assert_true(strlen(b->ops->last_message(b)) > 0);
    assert_int_equal(b->ops->clear(b, &s, VX_COLOR_BUFFER_BIT), VX_NO_ERROR);
    assert_string_equal(b->ops->last_message(b), "");
    vx_block_list none = { 0, NULL, NULL, NULL };
    assert_int_equal(b->ops->draw_volume(b, &s, &none), VX_INVALID_OPERATION);
    printf("  draw without a volume: %s\n", b->ops->last_message(b));
    assert_non_null(strstr(b->ops->last_message(b), "no volume"));
    float pos[9] = { 0, 0, 0, 1, 0, 0, 0, 1, 0 };
    vx_tri_batch t = { 0x99, 3, pos, NULL, NULL };
    assert_int_equal(b->ops->draw_triangles(b, &s, &t), VX_INVALID_ENUM);
    assert_non_null(strstr(b->ops->last_message(b), "mode"));
    t.mode = VX_TRIANGLES;
    assert_int_equal(b->ops->draw_triangles(b, &s, &t), VX_NO_ERROR);
    b->ops->end_frame(b);
    assert_int_equal(b->ops->finish(b), VX_NO_ERROR);
    float depth[24];
    b->ops->read_pixels(b, 0, 0, 6, 4, VX_DEPTH_COMPONENT, VX_FLOAT, depth);
    assert_true(depth[0] == 1.0f);
    assert_non_null(vxref_backend_fb(b));
    static const vx_backend_ops other_ops = { .name = "other" };
    vx_backend other = { &other_ops };
    assert_null(vxref_backend_fb(&other));
    assert_null(vxref_backend_fb(NULL));
    b->ops->destroy(b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_opacity_correction),
        cmocka_unit_test(test_classify_packing),
        cmocka_unit_test(test_classify_12bit_volume),
        cmocka_unit_test(test_lighting_directional),
        cmocka_unit_test(test_lighting_positional),
        cmocka_unit_test(test_lighting_local_viewer_two_side),
        cmocka_unit_test(test_zero_gradient_ambient),
        cmocka_unit_test(test_volume_normal),
        cmocka_unit_test(test_gradient_quadratic),
        cmocka_unit_test(test_visibility_mask),
        cmocka_unit_test(test_trilinear_centres_and_linear),
        cmocka_unit_test(test_q_cache),
        cmocka_unit_test(test_fragment_blend),
        cmocka_unit_test(test_fragment_tests),
        cmocka_unit_test(test_clear_and_read),
        cmocka_unit_test(test_skipped_blocks),
        cmocka_unit_test(test_compressed_blocks),
        cmocka_unit_test(test_opaque_plane),
        cmocka_unit_test(test_volume_errors),
        cmocka_unit_test(test_geometry_top_left),
        cmocka_unit_test(test_geometry_gouraud_flat),
        cmocka_unit_test(test_geometry_depth_and_strips),
        cmocka_unit_test(test_geometry_clipping),
        cmocka_unit_test(test_geometry_lighting),
        cmocka_unit_test(test_backend_settings),
        cmocka_unit_test(test_defaults_match_api),
        cmocka_unit_test(test_backend_ops),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
