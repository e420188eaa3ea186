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

/* 1 in a sanitizer build (ASan, UBSan under clang, TSan): the slow suites measure
** smaller scenes there and check their assertions, not the document's figures. */
#include "tests/under_sanitizer.h"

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
    long         kmax;          /* samples on the longest ray of any volume drawn: the box's
                                   diagonal over the sample distance, from the state alone */
    int          lconst;        /* most lighting constants of any volume drawn (light_constants) */
    char         msg[512];
} dual;

/* The most samples a ray can take through the volume of state s: the box
** [0,(n-1)s] has diagonal D and samples are d apart, so at most floor(D/d) + 1.
** From the geometry the application set, not from the code under test. */
static inline long ray_samples_max(const vx_state *s)
{
    double D2 = 0;
    double n[3] = { s->nx, s->ny, s->nz };
    for (int a = 0; a < 3; a++) {
        double e = (n[a] - 1) * s->spacing[a];
        D2 += e * e;
    }
    return (long)floor(sqrt(D2) / s->sample_distance) + 1;
}

/* The per-draw lighting constants quantized to light_bits that scale a shaded
** colour: the model's ambient, the material's specular and emission, and each
** enabled light's ambient, diffuse and specular colour. 0 without lighting. */
static inline int light_constants(const vx_state *s)
{
    if (!s->lighting)
        return 0;
    int n = 3;
    for (int l = 0; l < VX_NUM_LIGHTS; l++)
        n += s->light[l].enabled ? 3 : 0;
    return n;
}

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

/* The capabilities of a test backend: the block edge, a 2^16-entry LUT, volumes up
** to 4096 on an axis and 2^32 voxels, viewports up to 4096. */
static inline void test_caps(vx_caps *o, const char *renderer, int block)
{
    memset(o, 0, sizeof *o);
    o->renderer = renderer;
    o->block = block;
    o->lut_size = 65536;
    o->max_volume_dim = 4096;
    o->max_volume_voxels = (int64_t)1 << 32;
    o->max_viewport[0] = o->max_viewport[1] = 4096;
}

static inline void du_caps(vx_backend *b, vx_caps *o)
{
    test_caps(o, "dual", ((dual *)b)->block);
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
    long k = ray_samples_max(s);
    if (k > d->kmax)
        d->kmax = k;
    if (light_constants(s) > d->lconst)
        d->lconst = light_constants(s);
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

/* ---------------------------------------------------------------- one reference, many precisions
**
** A backend that draws every API call once into the float64 reference and into one
** bit-true frame buffer per precision p[0..n-1] (tests/test_precision_table.c,
** tests/test_stability.c): one sequence of API calls measures a whole sweep against
** a single reference image. Read-back reads fb[0]. */
typedef struct multi {
    vx_backend    base;
    vxref_fb     *ref;
    size_t        n;
    raster_fb   **fb;
    dp_precision *p;
    int           block;
    long          kmax;         /* as dual's */
    int           lconst;
    char          msg[512];
} multi;

static inline void mu_destroy(vx_backend *b)
{
    multi *m = (multi *)b;
    vxref_fb_destroy(m->ref);
    for (size_t i = 0; i < m->n; i++)
        rfb_destroy(m->fb[i]);
    free(m->fb);
    free(m->p);
    free(m);
}

static inline VXenum mu_clear(vx_backend *b, const vx_state *s, VXbitfield mask)
{
    multi *m = (multi *)b;
    VXenum e = vxref_clear(m->ref, s, mask);
    for (size_t i = 0; i < m->n && e == VX_NO_ERROR; i++)
        e = rfb_clear(m->fb[i], s, mask, m->msg, sizeof m->msg);
    return e;
}

static inline VXenum mu_volume(vx_backend *b, const vx_state *s, const vx_block_list *bl)
{
    multi *m = (multi *)b;
    long k = ray_samples_max(s);
    if (k > m->kmax)
        m->kmax = k;
    if (light_constants(s) > m->lconst)
        m->lconst = light_constants(s);
    VXenum e = vxref_draw_volume(m->ref, s, bl, m->msg, sizeof m->msg);
    for (size_t i = 0; i < m->n && e == VX_NO_ERROR; i++)
        e = dp_render_volume(m->fb[i], s, bl, &m->p[i], NULL, NULL, m->msg, sizeof m->msg);
    return e;
}

static inline VXenum mu_tris(vx_backend *b, const vx_state *s, const vx_tri_batch *t)
{
    multi *m = (multi *)b;
    VXenum e = vxref_draw_triangles(m->ref, s, t, m->msg, sizeof m->msg);
    for (size_t i = 0; i < m->n && e == VX_NO_ERROR; i++)
        e = rfb_draw_triangles(m->fb[i], s, t, NULL, NULL, NULL, m->msg, sizeof m->msg);
    return e;
}

static inline VXenum mu_read(vx_backend *b, int x, int y, int w, int h, VXenum f, VXenum t, void *o)
{
    rfb_read_pixels(((multi *)b)->fb[0], x, y, w, h, f, t, o);
    return VX_NO_ERROR;
}

static inline void mu_caps(vx_backend *b, vx_caps *o)
{
    test_caps(o, "multi", ((multi *)b)->block);
}

static const char *mu_msg(vx_backend *b)
{
    return ((multi *)b)->msg;
}

static const vx_backend_ops mu_ops = {
    .abi = VX_BACKEND_ABI, .size = sizeof(vx_backend_ops), .name = "multi",
    .capabilities = VX_BACKEND_CAP_IMAGE, .destroy = mu_destroy, .caps = mu_caps, .clear = mu_clear,
    .draw_volume = mu_volume, .draw_triangles = mu_tris, .read_pixels = mu_read, .end_frame = du_nop,
    .finish = du_finish, .last_message = mu_msg
};

/* A w x h context over the reference and n bit-true frame buffers, one per p[i]
** (each must pass dp_precision_check); current on return. */
static inline multi *multi_new(int w, int h, int block, const dp_precision *p, size_t n, VXcontext **ctx)
{
    multi *m = calloc(1, sizeof *m);
    assert_non_null(m);
    m->base.ops = &mu_ops;
    m->block = block;
    m->n = n;
    m->fb = calloc(n, sizeof *m->fb);
    m->p = calloc(n, sizeof *m->p);
    assert_non_null(m->fb);
    assert_non_null(m->p);
    m->ref = vxref_fb_create(w, h);
    assert_non_null(m->ref);
    for (size_t i = 0; i < n; i++) {
        char err[256];
        m->p[i] = p[i];
        assert_true(dp_precision_check(&m->p[i], err, sizeof err));
        m->fb[i] = dp_fb_create(&m->p[i], w, h, err, sizeof err);
        assert_non_null(m->fb[i]);
    }
    *ctx = vx_context_create(&m->base, w, h);
    assert_non_null(*ctx);
    vxMakeCurrent(*ctx);
    return m;
}

/* Two frame buffers hold the same colours, bit for bit (and the same precision). */
static inline bool fb_same_colour(const raster_fb *a, const raster_fb *b)
{
    if (a->color_bits != b->color_bits || a->w != b->w || a->h != b->h)
        return false;
    size_t n = (size_t)a->w * a->h;
    return memcmp(a->rgba, b->rgba, 4 * n * sizeof *a->rgba) == 0;
}

/* ---------------------------------------------------------------- image metrics and gates
**
** Two views of the error, each per channel (R, G, B, A), board minus reference:
**  - at the 8-bit read-back (what an application sees), in LSB of 8 bits: max, RMSE and
**    PSNR over every channel (the gates MAX_LSB, MIN_PSNR of accuracy-references.md), and
**    the mean signed error ("bias") and RMS over the active channels;
**  - at the datapath's resolution: the frame buffer's colour code minus the reference's
**    value times 2^F - 1 (F = color_bits), in LSB of F bits, before either read-back
**    rounds; bias and RMS over the active channels.
** A channel is active if it is non-zero in either image: one that is 0 in both is
** background or black in both, and counting it would dilute a bias by the empty part
** of the image.
**
** The bounds on bias and RMS follow from the datapath's rounding analysis
** (docs/datapath.md, "Accuracy gates"); gate_bounds computes them from the precision
** and the number of samples K on the longest ray (ray_samples_max, from the geometry).
** In LSB of F bits (L = lut_bits, W = weight_bits):
**  - RMS. Every rounding of the chain is to nearest, an error uniform in [-1/2, 1/2]
**    LSB (variance 1/12) reaching the output with a weight of at most 1 (trilinear
**    weights sum to 1, a blend multiplies what is behind by 1 - a <= 1). Per sample:
**    the LUT's colour and alpha and the shaded colour at L bits (3 roundings of
**    2^(F-L) LSB each), Q, the three lerp stages and the blend (5 of 1 LSB). Over K
**    samples, independent: RMS_F <= sqrt(K (3 4^(F-L) + 5) / 12).
**  - Bias. rnd and rdiv by the odd 2^F - 1 never meet a tie on integers, so they are
**    unbiased; a shift of W bits rounds a tie up, +2^-(W+1) LSB on average per lerp
**    stage, 3 K 2^-(W+1) in all. What does not average out within one image are the
**    roundings fixed for the whole draw, each at most 1/2 of its LSB, all taken as
**    adding up (the worst case): a colour channel's LUT entries (1/2 LSB of L bits,
**    weight <= 1: the accumulated opacity) and, when lit, each lighting constant
**    that scales it (light_constants: 1/2 LSB each, relative to a colour <= 1); and
**    the LUT's alpha entries, on every channel. An alpha entry's error reaches the
**    output through the sum of the transmittances along the ray, which thin media
**    make large (it is K/2 in the worst case, not a useful bound): the bound allows
**    ALPHA_REUSE = 4 times its 1/2 LSB (assumption, from the scenes: the largest
**    unlit colour bias measured is 1.65 LSB of 16 bits, labels at full scale). So
**    |bias_F| <= 3 K 2^-(W+1) + 2^(F-L) (1/2 [colour] + ALPHA_REUSE/2) + (lit) n/2,
**    plus the sampling error of a mean of N channels, 4 RMS_F / sqrt(N).
**  - The read-back. If the board's value is the reference's plus e (in 8-bit LSB,
**    |e| < 1), the two 8-bit read-backs differ by sign(e) exactly when a rounding
**    boundary lies between them, with probability |e| for a uniformly placed value:
**    so the 8-bit mean error estimates E[e] and the 8-bit mean square is E|e| <=
**    sqrt(E e^2) (E|e| + E e^2 for any e, when |e| can exceed 1). Hence, with
**    r = RMS_F 255 / (2^F - 1), RMS_8 <= sqrt(r + r^2), and |bias_8| <= the bias
**    bound times 255 / (2^F - 1) plus 4 RMS_8 / sqrt(N). Both are expectations: the
**    measured mean square over N channels gets its own 4 standard errors,
**    RMS_8^2 + 4 RMS_8 / sqrt(N) (rms_bound_8; a 32x32 image's few hundred channels
**    otherwise exceed it by chance, tests/test_stability.c).
** 4 standard errors for the sampling term: neighbouring pixels share samples, so the
** channels are not independent and the effective N is smaller than the count. */
#define ALPHA_REUSE 4.0

typedef struct gate_bounds {
    double rms_f, bias_f[4];    /* LSB of F bits, bias before its sampling term */
    double rms_8, bias_8[4];    /* LSB of 8 bits, bias before its sampling term */
} gate_bounds;

/* K samples on the longest ray, lconst lighting constants (light_constants). */
static inline gate_bounds gate_bounds_for(const dp_precision *p, long K, int lconst)
{
    gate_bounds g;
    int F = (int)p->color_bits, L = (int)p->lut_bits, W = (int)p->weight_bits;
    double lsb_l = ldexp(1.0, F - L) > 1 ? ldexp(1.0, F - L) : 1.0;   /* an L-bit LSB in F-bit LSB */
    double to8 = 255.0 / (ldexp(1.0, F) - 1);
    if (K < 1)
        K = 1;
    g.rms_f = sqrt((double)K * (3 * lsb_l * lsb_l + 5) / 12.0);
    g.rms_8 = sqrt(g.rms_f * to8 + g.rms_f * to8 * g.rms_f * to8);
    double ties = 3.0 * (double)K * ldexp(1.0, -(W + 1)), alpha = lsb_l * ALPHA_REUSE / 2;
    for (int c = 0; c < 4; c++) {
        g.bias_f[c] = ties + alpha + (c < 3 ? lsb_l / 2 + lconst / 2.0 : 0);
        g.bias_8[c] = g.bias_f[c] * to8;
    }
    return g;
}

typedef struct metrics {
    int    maxe;
    double rmse, psnr;
    long   differ;          /* channels that differ */
    /* 8-bit read-back, over the active channels */
    int    ch_max[4];       /* max |error| per channel */
    double ch_mean[4];      /* mean signed error (board - reference) per channel: the bias */
    double ch_rms[4];       /* RMS error per channel */
    long   ch_n[4];         /* active channels counted */
    /* at the datapath's resolution, LSB of f_bits = color_bits */
    double f_mean[4], f_rms[4], f_max[4];
    long   f_n[4];
    int    f_bits;
    long   kmax;            /* samples on the longest ray */
    int    lconst;          /* lighting constants */
    gate_bounds g;          /* the bounds for this draw */
} metrics;

static inline metrics compare_fb(const vxref_fb *ref, const raster_fb *fb, const dp_precision *p, long kmax,
                                 int lconst)
{
    int w = fb->w, h = fb->h;
    size_t n = (size_t)w * h * 4;
    uint8_t *a = malloc(n), *b = malloc(n);
    assert_non_null(a);
    assert_non_null(b);
    vxref_read_pixels(ref, 0, 0, w, h, VX_RGBA, VX_UNSIGNED_BYTE, a);
    rfb_read_pixels(fb, 0, 0, w, h, VX_RGBA, VX_UNSIGNED_BYTE, b);
    metrics m;
    memset(&m, 0, sizeof m);
    double se = 0, cs[4] = { 0, 0, 0, 0 }, cse[4] = { 0, 0, 0, 0 };
    double fs[4] = { 0, 0, 0, 0 }, fse[4] = { 0, 0, 0, 0 }, M = (double)fb->cmax;
    for (size_t i = 0; i < n; i++) {
        int e = b[i] - a[i], ae = abs(e), c = (int)(i & 3);
        if (ae > m.maxe)
            m.maxe = ae;
        m.differ += e != 0;
        se += (double)e * e;
        if (a[i] != 0 || b[i] != 0) {
            m.ch_n[c]++;
            cs[c] += e;
            cse[c] += (double)e * e;
            if (ae > m.ch_max[c])
                m.ch_max[c] = ae;
        }
        double r = ref->rgba[i], code = fb->rgba[i];
        r = r < 0 ? 0 : r > 1 ? 1 : r;
        if (r != 0 || code != 0) {
            double ef = code - r * M;
            m.f_n[c]++;
            fs[c] += ef;
            fse[c] += ef * ef;
            if (fabs(ef) > m.f_max[c])
                m.f_max[c] = fabs(ef);
        }
    }
    for (int c = 0; c < 4; c++) {
        m.ch_mean[c] = m.ch_n[c] ? cs[c] / (double)m.ch_n[c] : 0;
        m.ch_rms[c] = m.ch_n[c] ? sqrt(cse[c] / (double)m.ch_n[c]) : 0;
        m.f_mean[c] = m.f_n[c] ? fs[c] / (double)m.f_n[c] : 0;
        m.f_rms[c] = m.f_n[c] ? sqrt(fse[c] / (double)m.f_n[c]) : 0;
    }
    m.f_bits = fb->color_bits;
    m.rmse = sqrt(se / (double)n);
    m.psnr = se == 0 ? INFINITY : 10.0 * log10(255.0 * 255.0 / (se / (double)n));
    m.kmax = kmax;
    m.lconst = lconst;
    m.g = gate_bounds_for(p, kmax, lconst);
    free(a);
    free(b);
    return m;
}

static inline metrics compare(const dual *d)
{
    return compare_fb(d->ref, d->fb, &d->p, d->kmax, d->lconst);
}

/* The bias bounds of channel c, with the sampling term of its count. */
static inline double bias_bound_8(const metrics *m, int c)
{
    return m->g.bias_8[c] + 4 * m->g.rms_8 / sqrt((double)(m->ch_n[c] > 0 ? m->ch_n[c] : 1));
}

/* The 8-bit RMS bound of channel c with its sampling term: the mean square of the
** read-back's errors is a mean of N indicators (|e| < 1) of expectation at most
** rms_8^2 and so of variance at most rms_8^2 / N; 4 standard errors, as the bias. */
static inline double rms_bound_8(const metrics *m, int c)
{
    double n = (double)(m->ch_n[c] > 0 ? m->ch_n[c] : 1);
    return sqrt(m->g.rms_8 * m->g.rms_8 + 4 * m->g.rms_8 / sqrt(n));
}

static inline double bias_bound_f(const metrics *m, int c)
{
    return m->g.bias_f[c] + 4 * m->g.rms_f / sqrt((double)(m->f_n[c] > 0 ? m->f_n[c] : 1));
}

static inline void report(const char *name, metrics m)
{
    printf("    %-44s max %d LSB (<= %d)  RMSE %.3f  PSNR %6.2f dB (>= %.0f)\n", name, m.maxe,
           MAX_LSB, m.rmse, m.psnr, MIN_PSNR);
    printf("      8-bit R G B A: bias %+.4f %+.4f %+.4f %+.4f (|.| <= %.3f..%.3f)  RMS %.3f %.3f %.3f %.3f"
           " (<= %.3f)  over %ld %ld %ld %ld\n", m.ch_mean[0], m.ch_mean[1], m.ch_mean[2], m.ch_mean[3],
           fmin(fmin(bias_bound_8(&m, 0), bias_bound_8(&m, 1)), fmin(bias_bound_8(&m, 2), bias_bound_8(&m, 3))),
           fmax(fmax(bias_bound_8(&m, 0), bias_bound_8(&m, 1)), fmax(bias_bound_8(&m, 2), bias_bound_8(&m, 3))),
           m.ch_rms[0], m.ch_rms[1], m.ch_rms[2], m.ch_rms[3],
           fmin(fmin(rms_bound_8(&m, 0), rms_bound_8(&m, 1)), fmin(rms_bound_8(&m, 2), rms_bound_8(&m, 3))),
           m.ch_n[0], m.ch_n[1], m.ch_n[2],
           m.ch_n[3]);
    printf("      %2d-bit R G B A: bias %+.3f %+.3f %+.3f %+.3f (|.| <= %.2f..%.2f)  RMS %.2f %.2f %.2f %.2f"
           " (<= %.2f, K = %ld)  max %.1f %.1f %.1f %.1f\n", m.f_bits, m.f_mean[0], m.f_mean[1], m.f_mean[2],
           m.f_mean[3],
           fmin(fmin(bias_bound_f(&m, 0), bias_bound_f(&m, 1)), fmin(bias_bound_f(&m, 2), bias_bound_f(&m, 3))),
           fmax(fmax(bias_bound_f(&m, 0), bias_bound_f(&m, 1)), fmax(bias_bound_f(&m, 2), bias_bound_f(&m, 3))),
           m.f_rms[0], m.f_rms[1], m.f_rms[2], m.f_rms[3], m.g.rms_f, m.kmax, m.f_max[0], m.f_max[1], m.f_max[2],
           m.f_max[3]);
}

/* The bias and RMS gates alone (true: within every bound). */
static inline bool within_gates(const metrics *m)
{
    for (int c = 0; c < 4; c++) {
        if (fabs(m->ch_mean[c]) > bias_bound_8(m, c) || m->ch_rms[c] > rms_bound_8(m, c))
            return false;
        if (fabs(m->f_mean[c]) > bias_bound_f(m, c) || m->f_rms[c] > m->g.rms_f)
            return false;
    }
    return true;
}

static inline void check_bounds(const char *name, metrics m)
{
    report(name, m);
    assert_true(m.maxe <= MAX_LSB);
    assert_true(m.psnr >= MIN_PSNR);
    for (int c = 0; c < 4; c++) {
        assert_true(fabs(m.ch_mean[c]) <= bias_bound_8(&m, c));
        assert_true(m.ch_rms[c] <= rms_bound_8(&m, c));
        assert_true(fabs(m.f_mean[c]) <= bias_bound_f(&m, c));
        assert_true(m.f_rms[c] <= m.g.rms_f);
    }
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


/* The text of the file at path between the end of the line holding `begin` and the
** start of `end` (a generated table between its markers), in doc (cap bytes), or
** NULL if either marker is missing. */
static inline char *doc_between(const char *path, const char *begin, const char *end, char *doc, size_t cap)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return NULL;
    size_t n = fread(doc, 1, cap - 1, f);
    fclose(f);
    doc[n] = 0;
    char *b = strstr(doc, begin);
    if (!b)
        return NULL;
    b = strchr(b, '\n');
    char *e = b ? strstr(b, end) : NULL;
    if (!e)
        return NULL;
    *e = 0;
    return b + 1;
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

/* A view of the box of an nx x ny x nz volume of spacing sp, centred, from angle deg
** about y and tilt about x: orthographic, or perspective. */
static inline void view_dims(int nx, int ny, int nz, const double sp[3], bool persp, double deg, double tilt)
{
    int n[3] = { nx, ny, nz };
    double c[3], R = 0;
    for (int a = 0; a < 3; a++) {
        c[a] = (n[a] - 1) * sp[a] / 2.0;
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

static inline void view(int n, const double sp[3], bool persp, double deg, double tilt)
{
    view_dims(n, n, n, sp, persp, deg, tilt);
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

/* The opaque lit geometry of the mixed cases (test_bittrue, test_stability): a tilted
** quad cutting an n-cube volume through its centre and a triangle in front of part
** of it, sized for n = 48 and scaled to n. Draws only: the caller sets the state. */
static inline void mixed_geometry(int n)
{
    double c = (n - 1) / 2.0, k = n / 48.0;
#define MG_P(dx, dy, dz) (float)(c + (dx) * k), (float)(c + (dy) * k), (float)(c + (dz) * k)
    float quad[12] = { MG_P(-30, -8, -30), MG_P(30, -2, -30), MG_P(-30, 2, 30), MG_P(30, 8, 30) };
    float tri[9] = { MG_P(-5, 4, 40), MG_P(25, 10, 35), MG_P(5, 30, 20) };
#undef MG_P
    float qn[12] = { 0, 1, -0.2f, 0, 1, -0.2f, 0, 1, -0.2f, 0, 1, -0.2f };
    float qc[16] = { 0.4f, 0.45f, 0.55f, 1, 0.5f, 0.4f, 0.3f, 1, 0.35f, 0.5f, 0.4f, 1, 0.6f, 0.6f, 0.6f, 1 };
    float tn[9] = { 0, 0, 1, 0.2f, 0, 1, 0, 0.3f, 1 };
    float tc[12] = { 0.9f, 0.8f, 0.2f, 1, 0.8f, 0.3f, 0.2f, 1, 0.9f, 0.6f, 0.1f, 1 };
    vxDrawTriangles(VX_TRIANGLE_STRIP, 4, quad, qn, qc);
    vxDrawTriangles(VX_TRIANGLES, 3, tri, tn, tc);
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
