/*
** tests/bittrue_dual.h -- for the suites that hold the bit-true datapath against
** the float64 reference (tests/test_bittrue.c, tests/test_volchip_specialise.c):
** a backend that draws every API call into both renderers (and optionally into a
** second bit-true "twin" with other options), the image metrics and bounds, and
** the procedural volumes, views, LUT and lights. Header-only (each suite is one
** file); static inline so a suite need not use every helper.
*/
#ifndef TESTS_BITTRUE_DUAL_H
#define TESTS_BITTRUE_DUAL_H

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/reference.h"
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "api/vx_blocks.h"
#include "chips/raster_fb.h"
#include "chips/volchip_datapath.h"

#define MAX_LSB   2
#define MIN_PSNR  48.0

/* ---------------------------------------------------------------- dual backend */

typedef struct dual {
    vx_backend   base;
    vxref_fb    *ref;
    raster_fb   *fb;
    dp_precision p;
    dp_options   opt;
    dp_work      work;          /* the last volume draw's, of fb */
    raster_fb   *twin;          /* NULL, or a second bit-true image drawn with twin_opt */
    dp_options   twin_opt;
    dp_work      twin_work;
    int          block;
    char         msg[512];
} dual;

static inline void du_destroy(vx_backend *b)
{
    dual *d = (dual *)b;
    vxref_fb_destroy(d->ref);
    rfb_destroy(d->fb);
    rfb_destroy(d->twin);
    dp_work_free(&d->work);
    dp_work_free(&d->twin_work);
    free(d);
}

static inline void du_caps(vx_backend *b, vx_caps *o)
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

static inline VXenum du_clear(vx_backend *b, const vx_state *s, VXbitfield m)
{
    dual *d = (dual *)b;
    VXenum e = vxref_clear(d->ref, s, m);
    VXenum f = rfb_clear(d->fb, s, m, d->msg, sizeof d->msg);
    if (d->twin && f == VX_NO_ERROR)
        f = rfb_clear(d->twin, s, m, d->msg, sizeof d->msg);
    return e != VX_NO_ERROR ? e : f;
}

static inline VXenum du_volume(vx_backend *b, const vx_state *s, const vx_block_list *bl)
{
    dual *d = (dual *)b;
    VXenum e = vxref_draw_volume(d->ref, s, bl, d->msg, sizeof d->msg);
    if (e != VX_NO_ERROR)
        return e;
    e = dp_render_volume(d->fb, s, bl, &d->p, &d->opt, &d->work, d->msg, sizeof d->msg);
    if (e == VX_NO_ERROR && d->twin)
        e = dp_render_volume(d->twin, s, bl, &d->p, &d->twin_opt, &d->twin_work, d->msg, sizeof d->msg);
    return e;
}

static inline VXenum du_tris(vx_backend *b, const vx_state *s, const vx_tri_batch *t)
{
    dual *d = (dual *)b;
    VXenum e = vxref_draw_triangles(d->ref, s, t, d->msg, sizeof d->msg);
    if (e != VX_NO_ERROR)
        return e;
    e = rfb_draw_triangles(d->fb, s, t, NULL, NULL, NULL, d->msg, sizeof d->msg);
    if (e == VX_NO_ERROR && d->twin)
        e = rfb_draw_triangles(d->twin, s, t, NULL, NULL, NULL, d->msg, sizeof d->msg);
    return e;
}

static inline VXenum du_read(vx_backend *b, int x, int y, int w, int h, VXenum f, VXenum t, void *o)
{
    rfb_read_pixels(((dual *)b)->fb, x, y, w, h, f, t, o);
    return VX_NO_ERROR;
}

static inline VXenum du_nop(vx_backend *b)
{
    (void)b;
    return VX_NO_ERROR;
}

static inline VXenum du_finish(vx_backend *b)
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

static inline dual *dual_new(int w, int h, int block, const dp_precision *p, VXcontext **ctx)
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

/* Draw every call into a second bit-true frame buffer too, with options o: the
** twin of fb, for comparing two ways of computing the same image. */
static inline void dual_add_twin(dual *d, const dp_options *o)
{
    d->twin = dp_fb_create(&d->p, d->fb->w, d->fb->h, NULL, 0);
    assert_non_null(d->twin);
    d->twin_opt = *o;
}

/* fb and its twin hold the same colours and depths, bit for bit. */
static inline bool dual_twin_same(const dual *d)
{
    size_t n = (size_t)d->fb->w * (size_t)d->fb->h;
    return memcmp(d->fb->rgba, d->twin->rgba, 4 * n * sizeof *d->fb->rgba) == 0 &&
           memcmp(d->fb->depth, d->twin->depth, n * sizeof *d->fb->depth) == 0;
}

typedef struct metrics {
    int    maxe;
    double rmse, psnr;
    long   differ;          /* channels that differ */
} metrics;

static inline metrics compare(const dual *d)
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

static inline void report(const char *name, metrics m)
{
    printf("    %-44s max %d LSB (<= %d)  RMSE %.3f  PSNR %6.2f dB (>= %.0f)\n", name, m.maxe,
           MAX_LSB, m.rmse, m.psnr, MIN_PSNR);
}

static inline void check_bounds(const char *name, metrics m)
{
    report(name, m);
    assert_true(m.maxe <= MAX_LSB);
    assert_true(m.psnr >= MIN_PSNR);
}

/* The image is not all background (a comparison of empty images proves nothing). */
static inline long nonzero_pixels(const dual *d)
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


/* ---------------------------------------------------------------- procedural scenes */

typedef struct vol {
    VXUblocks b;
    int       n;
    VXenum    fmt;
} vol;

static inline double smooth(double e0, double e1, double x)
{
    double t = (x - e0) / (e1 - e0);
    return t <= 0 ? 0 : t >= 1 ? 1 : t * t * (3 - 2 * t);
}

/* A CT-like head: skin, skull, brain with texture, ventricles; value in [0,1]. */
static inline double head_value(int x, int y, int z, int n)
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
static inline double vessel_value(int x, int y, int z, int n)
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

static inline void vol_build(vol *v, int kind, VXenum fmt, int n, int block)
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

static inline void vol_draw(const vol *v)
{
    vxVolumeFormat(v->fmt);
    vxVolumeSize(v->n, v->n, v->n);
    vxDrawVolume(v->b.count, (const void *const *)v->b.blocks, v->b.actions, v->b.sizes);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
}

static inline void view(int n, const double sp[3], bool persp, double deg, double tilt)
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
static inline void lut_head(float *lut)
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

static inline void lights(float shininess)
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

static inline void compositing(bool f2b)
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

#endif
