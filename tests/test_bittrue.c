/*
** tests/test_bittrue.c -- the bit-true datapath (chips/volchip_datapath.c + the
** frame buffer chips/raster_fb.c) against the float64 reference renderer
** (api/reference.c), image by image. Bounds (accuracy-references.md, "Image
** comparison"): at default precision max error <= 2 LSB of the 8-bit read-back and
** PSNR >= 48 dB on every scene; maximum intensity projection with nearest
** interpolation exactly equal. Precision experiments must change the image.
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

#define MAX_LSB   2
#define MIN_PSNR  48.0

/* ---------------------------------------------------------------- dual backend */

typedef struct dual {
    vx_backend   base;
    vxref_fb    *ref;
    raster_fb   *fb;
    dp_precision p;
    dp_options   opt;
    int          block;
    char         msg[512];
} dual;

static void du_destroy(vx_backend *b)
{
    dual *d = (dual *)b;
    vxref_fb_destroy(d->ref);
    rfb_destroy(d->fb);
    free(d);
}

static void du_caps(vx_backend *b, vx_caps *o)
{
    dual *d = (dual *)b;
    memset(o, 0, sizeof *o);
    o->renderer = "dual";
    o->block = d->block;
    o->lut_size = 65536;
    o->max_volume_dim = 4096;
    o->max_volume_voxels = (int64_t)1 << 32;
    o->max_viewport[0] = o->max_viewport[1] = 4096;
}

static VXenum du_clear(vx_backend *b, const vx_state *s, VXbitfield m)
{
    dual *d = (dual *)b;
    VXenum e = vxref_clear(d->ref, s, m);
    VXenum f = rfb_clear(d->fb, s, m, d->msg, sizeof d->msg);
    return e != VX_NO_ERROR ? e : f;
}

static VXenum du_volume(vx_backend *b, const vx_state *s, const vx_block_list *bl)
{
    dual *d = (dual *)b;
    VXenum e = vxref_draw_volume(d->ref, s, bl, d->msg, sizeof d->msg);
    if (e != VX_NO_ERROR)
        return e;
    return dp_render_volume(d->fb, s, bl, &d->p, &d->opt, NULL, d->msg, sizeof d->msg);
}

static VXenum du_tris(vx_backend *b, const vx_state *s, const vx_tri_batch *t)
{
    dual *d = (dual *)b;
    VXenum e = vxref_draw_triangles(d->ref, s, t, d->msg, sizeof d->msg);
    if (e != VX_NO_ERROR)
        return e;
    return rfb_draw_triangles(d->fb, s, t, NULL, NULL, NULL, d->msg, sizeof d->msg);
}

static VXenum du_read(vx_backend *b, int x, int y, int w, int h, VXenum f, VXenum t, void *o)
{
    rfb_read_pixels(((dual *)b)->fb, x, y, w, h, f, t, o);
    return VX_NO_ERROR;
}

static VXenum du_nop(vx_backend *b)
{
    (void)b;
    return VX_NO_ERROR;
}

static VXenum du_finish(vx_backend *b)
{
    (void)b;
    return VX_NO_ERROR;
}

static const char *du_msg(vx_backend *b)
{
    return ((dual *)b)->msg;
}

static const vx_backend_ops du_ops = {
    .abi = VX_BACKEND_ABI, .size = sizeof(vx_backend_ops), .name = "dual",
    .capabilities = VX_BACKEND_CAP_IMAGE, .destroy = du_destroy, .caps = du_caps, .clear = du_clear,
    .draw_volume = du_volume, .draw_triangles = du_tris, .read_pixels = du_read, .end_frame = du_nop,
    .finish = du_finish, .last_message = du_msg
};

static dual *dual_new(int w, int h, int block, const dp_precision *p, VXcontext **ctx)
{
    dual *d = calloc(1, sizeof *d);
    assert_non_null(d);
    d->base.ops = &du_ops;
    d->block = block;
    if (p)
        d->p = *p;
    else
        dp_precision_default(&d->p);
    d->ref = vxref_fb_create(w, h);
    d->fb = dp_fb_create(&d->p, w, h, NULL, 0);
    assert_non_null(d->ref);
    assert_non_null(d->fb);
    *ctx = vx_context_create(&d->base, w, h);
    assert_non_null(*ctx);
    vxMakeCurrent(*ctx);
    return d;
}

typedef struct metrics {
    int    maxe;
    double rmse, psnr;
    long   differ;          /* channels that differ */
} metrics;

static metrics compare(const dual *d)
{
    int w = d->fb->w, h = d->fb->h;
    size_t n = (size_t)w * h * 4;
    uint8_t *a = malloc(n), *b = malloc(n);
    vxref_read_pixels(d->ref, 0, 0, w, h, VX_RGBA, VX_UNSIGNED_BYTE, a);
    rfb_read_pixels(d->fb, 0, 0, w, h, VX_RGBA, VX_UNSIGNED_BYTE, b);
    metrics m = { 0, 0, 0, 0 };
    double se = 0;
    for (size_t i = 0; i < n; i++) {
        int e = abs(a[i] - b[i]);
        if (e > m.maxe)
            m.maxe = e;
        m.differ += e != 0;
        se += (double)e * e;
    }
    m.rmse = sqrt(se / (double)n);
    m.psnr = se == 0 ? INFINITY : 10.0 * log10(255.0 * 255.0 / (se / (double)n));
    free(a);
    free(b);
    return m;
}

static void report(const char *name, metrics m)
{
    printf("    %-44s max %d LSB (<= %d)  RMSE %.3f  PSNR %6.2f dB (>= %.0f)\n", name, m.maxe,
           MAX_LSB, m.rmse, m.psnr, MIN_PSNR);
}

static void check_bounds(const char *name, metrics m)
{
    report(name, m);
    assert_true(m.maxe <= MAX_LSB);
    assert_true(m.psnr >= MIN_PSNR);
}

/* The image is not all background (a comparison of empty images proves nothing). */
static long nonzero_pixels(const dual *d)
{
    long n = 0;
    for (int i = 0; i < d->fb->w * d->fb->h; i++) {
        int v = 0;
        for (int ch = 0; ch < 3; ch++)
            v |= rfb_to_ubyte(d->fb, d->fb->rgba[4 * i + ch]);
        n += v > 1;
    }
    return n;
}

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

/* ---------------------------------------------------------------- procedural scenes */

typedef struct vol {
    VXUblocks b;
    int       n;
    VXenum    fmt;
} vol;

static double smooth(double e0, double e1, double x)
{
    double t = (x - e0) / (e1 - e0);
    return t <= 0 ? 0 : t >= 1 ? 1 : t * t * (3 - 2 * t);
}

/* A CT-like head: skin, skull, brain with texture, ventricles; value in [0,1]. */
static double head_value(int x, int y, int z, int n)
{
    double c = (n - 1) / 2.0, h = n / 2.0, w = 1.5 / h;
    double px = (x - c) / h / 0.78, py = (y - c) / h / 0.92, pz = (z - c) / h / 0.85;
    double r = sqrt(px * px + py * py + pz * pz);
    double skin = 1 - smooth(1 - w, 1 + w, r);
    double bone = smooth(0.86 - w, 0.86 + w, r) * (1 - smooth(0.94 - w, 0.94 + w, r));
    double brain = 1 - smooth(0.84 - w, 0.84 + w, r);
    double vx = (x - c) / h, vy = (y - c) / h, vz = (z - c) / h;
    double vent = 1 - smooth(0.8, 1.2, sqrt((fabs(vx) - 0.15) * (fabs(vx) - 0.15) / 0.01 +
                                            vy * vy / 0.05 + vz * vz / 0.02));
    double tex = 0.5 + 0.5 * sin(x * 0.7) * sin(y * 0.55 + z * 0.3);
    double v = 70 * skin + 160 * bone + (42 + 12 * (tex - 0.5)) * brain * (1 - bone) - 75 * vent * brain;
    return (v < 0 ? 0 : v > 255 ? 255 : v) / 255.0;
}

/* Vessels: a few tubes (distance to segments), for MIP. */
static double vessel_value(int x, int y, int z, int n)
{
    static const double seg[5][6] = {
        { 0.5, 0.05, 0.5, 0.5, 0.6, 0.45 }, { 0.5, 0.6, 0.45, 0.2, 0.9, 0.3 },
        { 0.5, 0.6, 0.45, 0.8, 0.85, 0.6 }, { 0.2, 0.9, 0.3, 0.1, 0.95, 0.7 },
        { 0.5, 0.3, 0.5, 0.85, 0.3, 0.2 } };
    double best = 0;
    for (int s = 0; s < 5; s++) {
        double a[3] = { seg[s][0] * n, seg[s][1] * n, seg[s][2] * n };
        double ab[3] = { (seg[s][3] - seg[s][0]) * n, (seg[s][4] - seg[s][1]) * n, (seg[s][5] - seg[s][2]) * n };
        double p[3] = { x - a[0], y - a[1], z - a[2] };
        double t = (p[0] * ab[0] + p[1] * ab[1] + p[2] * ab[2]) / (ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]);
        t = t < 0 ? 0 : t > 1 ? 1 : t;
        double d2 = 0;
        for (int k = 0; k < 3; k++)
            d2 += (p[k] - t * ab[k]) * (p[k] - t * ab[k]);
        double rad = n * (0.05 - 0.006 * s);
        double v = 1 - smooth(rad - 1, rad + 1, sqrt(d2));
        v *= 0.6 + 0.4 * (1 - t);
        if (v > best)
            best = v;
    }
    return best;
}

enum { V_HEAD, V_VESSELS, V_LABELS };

static void vol_build(vol *v, int kind, VXenum fmt, int n, int block)
{
    memset(v, 0, sizeof *v);
    v->n = n;
    v->fmt = fmt;
    int bits = vx_format_bits(fmt);
    bool idx = vx_format_has_index(fmt);
    size_t nv = (size_t)n * n * n;
    void *data = malloc(nv * (bits == 8 ? 1 : 2));
    uint8_t *lab = idx ? malloc(nv) : NULL;
    assert_non_null(data);
    double maxv = ldexp(1.0, bits) - 1;
    for (int z = 0; z < n; z++)
        for (int y = 0; y < n; y++)
            for (int x = 0; x < n; x++) {
                size_t i = (size_t)x + (size_t)n * ((size_t)y + (size_t)n * z);
                double val;
                int label = 0;
                if (kind == V_HEAD) {
                    val = head_value(x, y, z, n);
                } else if (kind == V_VESSELS) {
                    val = vessel_value(x, y, z, n);
                } else {
                    static const double sph[3][4] = { { 0.3, 0.35, 0.4, 0.24 }, { 0.68, 0.4, 0.45, 0.22 },
                                                      { 0.5, 0.68, 0.6, 0.2 } };
                    val = 0;
                    for (int s = 0; s < 3; s++) {
                        double dx = x / (double)n - sph[s][0], dy = y / (double)n - sph[s][1];
                        double dz = z / (double)n - sph[s][2];
                        double r = sqrt(dx * dx + dy * dy + dz * dz) / sph[s][3];
                        if (r < 1 && label == 0) {
                            label = s + 1;
                            val = 0.45 + 0.4 * (1 - r) + 0.08 * sin(x * 0.9 + y * 0.4);
                        }
                    }
                }
                uint16_t q = (uint16_t)floor(val * maxv + 0.5);
                if (bits == 12)
                    q = (uint16_t)(q | 0xf000);         /* the high 4 bits are ignored */
                if (bits == 8)
                    ((uint8_t *)data)[i] = (uint8_t)q;
                else
                    ((uint16_t *)data)[i] = q;
                if (lab)
                    lab[i] = (uint8_t)label;
            }
    assert_int_equal(vxuBuildBlocks(fmt, n, n, n, data, lab, block, &v->b), VX_NO_ERROR);
    free(data);
    free(lab);
}

static void vol_draw(const vol *v)
{
    vxVolumeFormat(v->fmt);
    vxVolumeSize(v->n, v->n, v->n);
    vxDrawVolume(v->b.count, (const void *const *)v->b.blocks, v->b.actions, v->b.sizes);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
}

static void view(int n, const double sp[3], bool persp, double deg, double tilt)
{
    double c[3], R = 0;
    for (int a = 0; a < 3; a++) {
        c[a] = (n - 1) * sp[a] / 2.0;
        R += c[a] * c[a];
    }
    R = sqrt(R) + 1;
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    if (persp)
        vxFrustum(-0.42, 0.42, -0.42, 0.42, 1.0, 8 * R);
    else
        vxOrtho(-R, R, -R, R, R, 5 * R);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxTranslated(0, 0, persp ? -2.6 * R : -3 * R);
    vxRotated(tilt, 1, 0, 0);
    vxRotated(deg, 0, 1, 0);
    vxTranslated(-c[0], -c[1], -c[2]);
    vxVolumeSpacing(sp[0], sp[1], sp[2]);
}

/* index = intensity << 8 | gradient magnitude, as a CT transfer function */
static void lut_head(float *lut)
{
    for (int I = 0; I < 256; I++)
        for (int G = 0; G < 256; G++) {
            double g = G / 255.0, a = 0, r = 0, gg = 0, b = 0;
            if (I >= 170) { r = 1.0; gg = 0.96; b = 0.88; a = 0.35 * (0.3 + 0.7 * g); }
            else if (I >= 28 && I < 60) { r = 0.85; gg = 0.6; b = 0.55; a = 0.015 + 0.02 * g; }
            else if (I >= 60 && I < 100) { r = 0.95; gg = 0.72; b = 0.6; a = 0.07 * g; }
            float *e = lut + 4 * (I << 8 | G);
            e[0] = (float)r; e[1] = (float)gg; e[2] = (float)b; e[3] = (float)a;
        }
}

static void lights(float shininess)
{
    static const float amb[4] = { 0.2f, 0.2f, 0.2f, 1 }, d0[4] = { 0.8f, 0.8f, 0.75f, 1 };
    static const float s0[4] = { 0.5f, 0.5f, 0.5f, 1 }, p0[4] = { 0.4f, 0.7f, 1.0f, 0 };
    static const float d1[4] = { 0.3f, 0.3f, 0.4f, 1 }, p1[4] = { -0.8f, -0.1f, 0.6f, 0 };
    static const float ms[4] = { 0.6f, 0.6f, 0.6f, 1 };
    vxMatrixMode(VX_MODELVIEW);
    vxPushMatrix();
    vxLoadIdentity();
    vxLightfv(VX_LIGHT0, VX_DIFFUSE, d0);
    vxLightfv(VX_LIGHT0, VX_SPECULAR, s0);
    vxLightfv(VX_LIGHT0, VX_POSITION, p0);
    vxLightfv(VX_LIGHT0 + 1, VX_DIFFUSE, d1);
    vxLightfv(VX_LIGHT0 + 1, VX_SPECULAR, s0);
    vxLightfv(VX_LIGHT0 + 1, VX_POSITION, p1);
    vxPopMatrix();
    vxLightModelfv(VX_LIGHT_MODEL_AMBIENT, amb);
    vxMaterialfv(VX_SPECULAR, ms);
    vxMaterialf(VX_SHININESS, shininess);
    vxEnable(VX_LIGHT0);
    vxEnable(VX_LIGHT0 + 1);
    vxEnable(VX_LIGHTING);
}

static void compositing(bool f2b)
{
    vxEnable(VX_BLEND);
    vxBlendEquation(VX_FUNC_ADD);
    if (f2b) {
        vxOrdering(VX_FRONT_TO_BACK);
        vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    } else {
        vxOrdering(VX_BACK_TO_FRONT);
        vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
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
    double c = (n - 1) / 2.0;
    float quad[12] = { (float)(c - 30), (float)(c - 8), (float)(c - 30), (float)(c + 30), (float)(c - 2),
                       (float)(c - 30), (float)(c - 30), (float)(c + 2), (float)(c + 30), (float)(c + 30),
                       (float)(c + 8), (float)(c + 30) };
    float qn[12] = { 0, 1, -0.2f, 0, 1, -0.2f, 0, 1, -0.2f, 0, 1, -0.2f };
    float qc[16] = { 0.4f, 0.45f, 0.55f, 1, 0.5f, 0.4f, 0.3f, 1, 0.35f, 0.5f, 0.4f, 1, 0.6f, 0.6f, 0.6f, 1 };
    float tri[9] = { (float)(c - 5), (float)(c + 4), (float)(c + 40), (float)(c + 25), (float)(c + 10),
                     (float)(c + 35), (float)(c + 5), (float)(c + 30), (float)(c + 20) };
    float tn[9] = { 0, 0, 1, 0.2f, 0, 1, 0, 0.3f, 1 };
    float tc[12] = { 0.9f, 0.8f, 0.2f, 1, 0.8f, 0.3f, 0.2f, 1, 0.9f, 0.6f, 0.1f, 1 };
    vxDisable(VX_BLEND);
    vxDepthMask(VX_TRUE);
    vxDrawTriangles(VX_TRIANGLE_STRIP, 4, quad, qn, qc);
    vxDrawTriangles(VX_TRIANGLES, 3, tri, tn, tc);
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
        cmocka_unit_test(test_precision_experiments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
