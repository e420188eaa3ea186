/*
** chips/raster_fb.c -- the rasterizers' frame buffer, functional and bit-true
** (see raster_fb.h and docs/datapath.md, "Frame buffer" and "Triangles").
**
** Arithmetic: a colour value v of F bits means v / M with M = 2^F - 1. A product
** of two fractions a*b is rdiv(a*b, M), the correctly rounded quotient (never
** >> F: 255*255 >> 8 would be 254). Sums of products are rounded once. Every
** result saturates to [0, M].
*/
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "chips/raster_fb.h"
#include "api/vx_math.h"
#include "sim/error.h"

static double clamp01(double x)
{
    return x < 0 ? 0 : (x > 1 ? 1 : x);
}

/* ======================= buffer ======================= */

raster_fb *rfb_create(int w, int h, int color_bits, int z_bits, int subpixel_bits,
                      char *err, size_t errlen)
{
    if (w < 1 || h < 1 || w > RFB_MAX_DIM || h > RFB_MAX_DIM) {
        sim_errf(err, errlen, "raster_fb: size %dx%d outside 1..%d", w, h, RFB_MAX_DIM);
        return NULL;
    }
    if (color_bits < RFB_MIN_COLOR_BITS || color_bits > RFB_MAX_COLOR_BITS) {
        sim_errf(err, errlen, "raster_fb: color_bits %d outside %d..%d", color_bits,
                 RFB_MIN_COLOR_BITS, RFB_MAX_COLOR_BITS);
        return NULL;
    }
    if (z_bits < RFB_MIN_Z_BITS || z_bits > RFB_MAX_Z_BITS) {
        sim_errf(err, errlen, "raster_fb: z_bits %d outside %d..%d", z_bits, RFB_MIN_Z_BITS,
                 RFB_MAX_Z_BITS);
        return NULL;
    }
    if (subpixel_bits < RFB_MIN_SUBPIXEL || subpixel_bits > RFB_MAX_SUBPIXEL) {
        sim_errf(err, errlen, "raster_fb: subpixel_bits %d outside %d..%d", subpixel_bits,
                 RFB_MIN_SUBPIXEL, RFB_MAX_SUBPIXEL);
        return NULL;
    }
    raster_fb *fb = calloc(1, sizeof *fb);
    if (!fb) {
        sim_errf(err, errlen, "raster_fb: out of memory");
        return NULL;
    }
    size_t n = (size_t)w * (size_t)h;
    fb->w = w;
    fb->h = h;
    fb->color_bits = color_bits;
    fb->z_bits = z_bits;
    fb->subpixel_bits = subpixel_bits;
    fb->cmax = (uint32_t)((1u << color_bits) - 1u);
    fb->zmax = (uint32_t)(((uint64_t)1 << z_bits) - 1u);
    fb->rgba = calloc(n * 4, sizeof *fb->rgba);
    fb->depth = malloc(n * sizeof *fb->depth);
    if (!fb->rgba || !fb->depth) {
        rfb_destroy(fb);
        sim_errf(err, errlen, "raster_fb: out of memory for %dx%d", w, h);
        return NULL;
    }
    for (size_t i = 0; i < n; i++)
        fb->depth[i] = fb->zmax;
    return fb;
}

void rfb_destroy(raster_fb *fb)
{
    if (!fb)
        return;
    free(fb->rgba);
    free(fb->depth);
    free(fb);
}

bool rfb_copy(raster_fb *dst, const raster_fb *src)
{
    if (!dst || !src || dst->w != src->w || dst->h != src->h ||
        dst->color_bits != src->color_bits || dst->z_bits != src->z_bits)
        return false;
    size_t n = (size_t)src->w * (size_t)src->h;
    memcpy(dst->rgba, src->rgba, n * 4 * sizeof *src->rgba);
    memcpy(dst->depth, src->depth, n * sizeof *src->depth);
    return true;
}

/* ======================= conversions ======================= */

uint64_t rfb_rdiv(uint64_t x, uint64_t m)
{
    /* floor(x/m + 1/2) = floor((2x + m) / 2m); x < 2^62 in every use */
    return (2 * x + m) / (2 * m);
}

uint32_t rfb_color_from_double(const raster_fb *fb, double c)
{
    return (uint32_t)floor(clamp01(c) * fb->cmax + 0.5);
}

uint32_t rfb_depth_from_double(const raster_fb *fb, double z)
{
    return (uint32_t)floor(clamp01(z) * (double)fb->zmax + 0.5);
}

uint8_t rfb_to_ubyte(const raster_fb *fb, uint32_t v)
{
    if (v > fb->cmax)
        v = fb->cmax;
    /* M is odd, so v*255/M is never exactly k + 1/2: no tie to break */
    return (uint8_t)rfb_rdiv((uint64_t)v * 255u, fb->cmax);
}

VXenum rfb_clear(raster_fb *fb, const vx_state *s, VXbitfield mask, char *err, size_t errlen)
{
    if (mask & ~(VXbitfield)(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT)) {
        sim_errf(err, errlen, "raster_fb: clear mask 0x%x has unknown bits", mask);
        return VX_INVALID_VALUE;
    }
    size_t n = (size_t)fb->w * (size_t)fb->h;
    if (mask & VX_COLOR_BUFFER_BIT) {
        uint16_t c[4];
        for (int ch = 0; ch < 4; ch++)
            c[ch] = (uint16_t)rfb_color_from_double(fb, s->clear_color[ch]);
        for (size_t i = 0; i < n; i++)
            for (int ch = 0; ch < 4; ch++)
                if (s->color_mask[ch])
                    fb->rgba[4 * i + ch] = c[ch];
    }
    if ((mask & VX_DEPTH_BUFFER_BIT) && s->depth_mask) {
        uint32_t z = rfb_depth_from_double(fb, s->clear_depth);
        for (size_t i = 0; i < n; i++)
            fb->depth[i] = z;
    }
    return VX_NO_ERROR;
}

void rfb_read_pixels(const raster_fb *fb, int x, int y, int w, int h, VXenum format,
                     VXenum type, void *out)
{
    for (int row = 0; row < h; row++) {
        for (int col = 0; col < w; col++) {
            size_t src = (size_t)(y + row) * (size_t)fb->w + (size_t)(x + col);
            size_t dst = (size_t)row * (size_t)w + (size_t)col;
            if (format == VX_DEPTH_COMPONENT) {
                ((float *)out)[dst] = (float)((double)fb->depth[src] / (double)fb->zmax);
            } else if (type == VX_UNSIGNED_BYTE) {
                for (int c = 0; c < 4; c++)
                    ((uint8_t *)out)[4 * dst + c] = rfb_to_ubyte(fb, fb->rgba[4 * src + c]);
            } else {
                for (int c = 0; c < 4; c++)
                    ((float *)out)[4 * dst + c] =
                        (float)((double)fb->rgba[4 * src + c] / (double)fb->cmax);
            }
        }
    }
}

/* ======================= fragment operations ======================= */

static bool frac_passes(uint32_t q, uint32_t M, double ref, bool strict)
{
    double f = (double)q / (double)M;
    return strict ? f > ref : f >= ref;
}

/* Smallest q in [0, M+1] with q/M >= ref (strict: > ref), compared in double
** exactly as a float64 pipeline compares the fraction q/M with ref. */
static uint32_t threshold(double ref, uint32_t M, bool strict)
{
    double qd = ceil(ref * M);
    int64_t q = !(qd >= 0) ? 0 : qd > (double)M + 1 ? (int64_t)M + 1 : (int64_t)qd;
    while (q > 0 && frac_passes((uint32_t)(q - 1), M, ref, strict))
        q--;
    while (q <= (int64_t)M && !frac_passes((uint32_t)q, M, ref, strict))
        q++;
    return (uint32_t)q;
}

void rfb_ops_init(rfb_ops *o, const raster_fb *fb, const vx_state *s)
{
    memset(o, 0, sizeof *o);
    uint32_t M = fb->cmax;
    o->cmax = M;
    o->alpha_test = s->alpha_test;
    uint32_t ge = threshold(s->alpha_ref, M, false), gt = threshold(s->alpha_ref, M, true);
    o->a_inside = true;
    switch (s->alpha_func) {
    case VX_NEVER:    o->a_lo = 0;  o->a_hi = 0;     break;
    case VX_LESS:     o->a_lo = 0;  o->a_hi = ge;    break;
    case VX_LEQUAL:   o->a_lo = 0;  o->a_hi = gt;    break;
    case VX_GREATER:  o->a_lo = gt; o->a_hi = M + 1; break;
    case VX_GEQUAL:   o->a_lo = ge; o->a_hi = M + 1; break;
    case VX_EQUAL:    o->a_lo = ge; o->a_hi = gt;    break;
    case VX_NOTEQUAL: o->a_lo = ge; o->a_hi = gt; o->a_inside = false; break;
    default:          o->alpha_test = false;         break;   /* VX_ALWAYS */
    }
    o->depth_test = s->depth_test;
    o->depth_func = s->depth_func;
    o->depth_write = s->depth_test && s->depth_mask;
    o->blend = s->blend;
    o->src = s->blend_src;
    o->dst = s->blend_dst;
    o->eq = s->blend_equation;
    for (int c = 0; c < 4; c++)
        o->mask[c] = s->color_mask[c];
    /* As the pipeline spec: only under-compositing may stop a ray (MIP never). */
    o->terminate = s->ordering == VX_FRONT_TO_BACK && s->blend && s->early_termination &&
                   s->blend_equation == VX_FUNC_ADD && s->blend_src == VX_ONE_MINUS_DST_ALPHA;
    o->term_q = o->terminate ? threshold(s->termination_threshold, M, false) : M + 1;

    /* zero_noop: see rfb_ops. Dropped by the tests, or identity on colour and no depth write. */
    bool dropped = (o->alpha_test && !rfb_alpha_pass(o, 0)) ||
                   (o->depth_test && o->depth_func == VX_NEVER);
    bool any_mask = o->mask[0] || o->mask[1] || o->mask[2] || o->mask[3];
    bool ident = false;
    if (o->blend) {
        bool df_one = o->dst == VX_ONE || o->dst == VX_ONE_MINUS_SRC_ALPHA ||
                      o->dst == VX_ONE_MINUS_SRC_COLOR;
        if (o->eq == VX_MAX)
            ident = true;
        else if (o->eq == VX_FUNC_ADD || o->eq == VX_FUNC_REVERSE_SUBTRACT)
            ident = df_one;
    }
    o->zero_noop = dropped || ((!any_mask || ident) && !o->depth_write);
}

bool rfb_alpha_pass(const rfb_ops *o, uint32_t a)
{
    if (!o->alpha_test)
        return true;
    bool in = a >= o->a_lo && a < o->a_hi;
    return in == o->a_inside;
}

bool rfb_depth_pass(VXenum func, uint32_t z, uint32_t zd)
{
    switch (func) {
    case VX_NEVER:    return false;
    case VX_LESS:     return z < zd;
    case VX_EQUAL:    return z == zd;
    case VX_LEQUAL:   return z <= zd;
    case VX_GREATER:  return z > zd;
    case VX_NOTEQUAL: return z != zd;
    case VX_GEQUAL:   return z >= zd;
    default:          return true;
    }
}

/* OpenGL 1.x blend factor for channel ch, as a fraction of M. */
static uint32_t factor(VXenum f, const uint32_t s[4], const uint16_t d[4], int ch, uint32_t M)
{
    switch (f) {
    case VX_ZERO:                return 0;
    case VX_ONE:                 return M;
    case VX_SRC_COLOR:           return s[ch];
    case VX_ONE_MINUS_SRC_COLOR: return M - s[ch];
    case VX_SRC_ALPHA:           return s[3];
    case VX_ONE_MINUS_SRC_ALPHA: return M - s[3];
    case VX_DST_ALPHA:           return d[3];
    case VX_ONE_MINUS_DST_ALPHA: return M - d[3];
    case VX_DST_COLOR:           return d[ch];
    case VX_ONE_MINUS_DST_COLOR: return M - d[ch];
    default:                     return 0;
    }
}

void rfb_blend(const rfb_ops *o, const uint32_t s[4], const uint16_t d[4], uint32_t out[4])
{
    uint32_t M = o->cmax;
    for (int ch = 0; ch < 4; ch++) {
        if (!o->blend) {
            out[ch] = s[ch];
            continue;
        }
        uint64_t sf = factor(o->src, s, d, ch, M), df = factor(o->dst, s, d, ch, M);
        uint64_t ps = s[ch] * sf, pd = d[ch] * df;
        uint64_t v;
        switch (o->eq) {
        case VX_FUNC_SUBTRACT:         v = ps > pd ? rfb_rdiv(ps - pd, M) : 0; break;
        case VX_FUNC_REVERSE_SUBTRACT: v = pd > ps ? rfb_rdiv(pd - ps, M) : 0; break;
        case VX_MIN:                   v = s[ch] < d[ch] ? s[ch] : d[ch]; break;
        case VX_MAX:                   v = s[ch] > d[ch] ? s[ch] : d[ch]; break;
        default:                       v = rfb_rdiv(ps + pd, M); break;   /* one rounding */
        }
        out[ch] = (uint32_t)(v > M ? M : v);
    }
}

void rfb_fragment(raster_fb *fb, const rfb_ops *o, int x, int y, const uint32_t c[4], uint32_t z)
{
    if (x < 0 || y < 0 || x >= fb->w || y >= fb->h)
        return;
    size_t n = (size_t)y * (size_t)fb->w + (size_t)x;
    uint16_t *dst = fb->rgba + 4 * n;
    uint32_t s[4];
    for (int ch = 0; ch < 4; ch++)
        s[ch] = c[ch] > o->cmax ? o->cmax : c[ch];
    if (z > fb->zmax)
        z = fb->zmax;
    if (!rfb_alpha_pass(o, s[3]))
        return;
    if (o->depth_test && !rfb_depth_pass(o->depth_func, z, fb->depth[n]))
        return;
    uint32_t out[4];
    rfb_blend(o, s, dst, out);
    for (int ch = 0; ch < 4; ch++)
        if (o->mask[ch])
            dst[ch] = (uint16_t)out[ch];
    if (o->depth_write)
        fb->depth[n] = z;
}

/* ======================= lighting chips (float32) ======================= */

static float dot3f(const float a[3], const float b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* a / |a|, returning |a|. Where the squares would overflow or lose their bits
** to underflow, the vector is first scaled by a power of two (exact), so the
** direction is right at any magnitude; elsewhere the plain form, unchanged. The
** returned length may then be +Inf (a light beyond the float range): its
** attenuation is then 0, or 1 without distance terms. */
static float normalize3f(float a[3])
{
    float l = sqrtf(dot3f(a, a));
    if (l > 0x1p-60f && l < 0x1p60f) {
        a[0] /= l; a[1] /= l; a[2] /= l;
        return l;
    }
    float m = fmaxf(fabsf(a[0]), fmaxf(fabsf(a[1]), fabsf(a[2])));
    if (!(m > 0.0f) || !isfinite(m))
        return m > 0.0f ? m : 0.0f;
    int e;
    frexpf(m, &e);
    float b[3] = { ldexpf(a[0], -e), ldexpf(a[1], -e), ldexpf(a[2], -e) };
    float lb = sqrtf(dot3f(b, b));      /* in [0.5, 1.74]: no overflow, no underflow */
    a[0] = b[0] / lb; a[1] = b[1] / lb; a[2] = b[2] / lb;
    return ldexpf(lb, e);
}

/* A double of the state as the lighting chip's float: saturated at the float range
** (an eye-space position beyond +-FLT_MAX, which a modelview can make of a float
** vertex or light; the conversion would be undefined). */
static float f32_sat(double x)
{
    return x > FLT_MAX ? FLT_MAX : x < -FLT_MAX ? -FLT_MAX : (float)x;
}

/* [0, 1]; NaN (a sum of opposite overflowed light terms, +Inf - Inf) reads 0. */
static float clamp01f(float x)
{
    return x > 0.0f ? (x < 1.0f ? x : 1.0f) : 0.0f;
}

void rfb_light_vertex(const vx_state *s, const double pe[4], const float n[3],
                      const float amb[3], const float dif[3], float out[3])
{
    float N[3] = { n[0], n[1], n[2] };
    normalize3f(N);
    float P[3] = { f32_sat(pe[0]), f32_sat(pe[1]), f32_sat(pe[2]) };
    float V[3] = { 0.0f, 0.0f, 1.0f };
    if (s->local_viewer) {
        V[0] = -P[0]; V[1] = -P[1]; V[2] = -P[2];
        normalize3f(V);
    }
    if (s->two_side && dot3f(N, V) < 0.0f) {
        N[0] = -N[0]; N[1] = -N[1]; N[2] = -N[2];
    }
    float sh = (float)s->mat_shininess;
    float c[3];
    for (int ch = 0; ch < 3; ch++)
        c[ch] = (float)s->mat_emission[ch] + (float)s->light_model_ambient[ch] * amb[ch];
    for (int l = 0; l < VX_NUM_LIGHTS; l++) {
        const vx_light *lt = &s->light[l];
        if (!lt->enabled)
            continue;
        float L[3], att = 1.0f;
        if (lt->position[3] == 0.0) {
            for (int a = 0; a < 3; a++)
                L[a] = f32_sat(lt->position[a]);
            normalize3f(L);
        } else {
            /* the light's eye-space point reaches the chip divided by its w (in the
            ** state's double: a w of 1e38 makes x/w finite where x alone is not) */
            double q[3], qmax = 0;
            for (int a = 0; a < 3; a++) {
                q[a] = lt->position[a] / lt->position[3];
                qmax = fmax(qmax, fabs(q[a]));
            }
            int qe = 0;
            if (qmax > 0x1p100) {
                /* beyond the float range (a tiny w): the vertex is lost in the light's
                ** position, so the chip gets its direction, scaled into range by a power
                ** of two, and the distance that scale implies */
                frexp(qmax, &qe);
                for (int a = 0; a < 3; a++)
                    L[a] = (float)ldexp(q[a] - pe[a], -qe);
            } else {
                for (int a = 0; a < 3; a++)
                    L[a] = (float)q[a] - P[a];
            }
            float dist = ldexpf(normalize3f(L), qe);
            /* a term whose constant is 0 is 0 at any distance (0 * Inf would be NaN) */
            float k1 = (float)lt->attenuation[1], k2 = (float)lt->attenuation[2];
            float den = (float)lt->attenuation[0] + (k1 != 0.0f ? k1 * dist : 0.0f) +
                        (k2 != 0.0f ? k2 * dist * dist : 0.0f);
            att = den > 0.0f ? 1.0f / den : 1.0f;
        }
        float H[3] = { L[0] + V[0], L[1] + V[1], L[2] + V[2] };
        normalize3f(H);
        float nl = dot3f(N, L), nh = dot3f(N, H);
        float dpos = nl > 0.0f ? nl : 0.0f;
        float spow = nl > 0.0f ? powf(nh > 0.0f ? nh : 0.0f, sh) : 0.0f;
        for (int ch = 0; ch < 3; ch++) {
            float term = (float)lt->ambient[ch] * amb[ch] + dpos * (float)lt->diffuse[ch] * dif[ch] +
                         spow * (float)lt->specular[ch] * (float)s->mat_specular[ch];
            c[ch] += att * term;
        }
    }
    for (int ch = 0; ch < 3; ch++)
        out[ch] = clamp01f(c[ch]);
}

/* ======================= triangles ======================= */

typedef struct rfb_vert {
    double clip[4];
    double col[4];
} rfb_vert;

typedef struct rfb_tri_ctx {
    raster_fb            *fb;
    const vx_state       *s;
    rfb_ops               ops;
    int                   rect[4];          /* pixels [x0,x1) x [y0,y1) */
    const rfb_interleave *il;
    uint32_t             *frags;
    rfb_tri_stats        *st;
} rfb_tri_ctx;

/* Eye and clip coordinates in float64 (as the reference, so positions agree to
** the bit); colour lit in float32 by the lighting chip. */
static void vertex_process(const vx_state *s, const float nmf[9], const float *pos,
                           const float *nrm, const float *col, rfb_vert *out)
{
    double obj[4] = { pos[0], pos[1], pos[2], 1.0 }, pe[4];
    vx_mat_apply(s->modelview, obj, pe);
    vx_mat_apply(s->projection, pe, out->clip);
    float vc[4] = { 1.0f, 1.0f, 1.0f, 1.0f };
    if (col)
        for (int c = 0; c < 4; c++)
            vc[c] = col[c];
    if (s->lighting) {
        float n[3] = { 0.0f, 0.0f, 1.0f }, ne[3];
        if (nrm)
            for (int c = 0; c < 3; c++)
                n[c] = nrm[c];
        for (int r = 0; r < 3; r++)
            ne[r] = nmf[3 * r] * n[0] + nmf[3 * r + 1] * n[1] + nmf[3 * r + 2] * n[2];
        static const float gl_amb[3] = { 0.2f, 0.2f, 0.2f }, gl_dif[3] = { 0.8f, 0.8f, 0.8f };
        const float *amb = s->color_material ? vc : gl_amb;
        const float *dif = s->color_material ? vc : gl_dif;
        float rgb[3];
        rfb_light_vertex(s, pe, ne, amb, dif, rgb);
        for (int c = 0; c < 3; c++)
            out->col[c] = rgb[c];
    } else {
        for (int c = 0; c < 3; c++)
            out->col[c] = clamp01f(vc[c]);
    }
    out->col[3] = clamp01f(vc[3]);
}

static double plane_dist(const rfb_vert *v, int p)
{
    double w = v->clip[3], x = v->clip[p >> 1];
    return (p & 1) ? w - x : w + x;
}

/* Sutherland-Hodgman against the 6 clip planes, each cut computed from the inside
** vertex towards the outside one (shared edges cut at identical points). */
static int clip_polygon(rfb_vert *poly, int n)
{
    rfb_vert tmp[16];
    for (int p = 0; p < 6 && n > 0; p++) {
        int m = 0;
        for (int e = 0; e < n; e++) {
            const rfb_vert *a = &poly[e], *b = &poly[(e + 1) % n];
            double da = plane_dist(a, p), db = plane_dist(b, p);
            bool ain = da >= 0, bin = db >= 0;
            if (ain)
                tmp[m++] = *a;
            if (ain != bin) {
                const rfb_vert *in = ain ? a : b, *outv = ain ? b : a;
                double din = ain ? da : db, dout = ain ? db : da;
                double t = din / (din - dout);
                rfb_vert *r = &tmp[m++];
                for (int c = 0; c < 4; c++) {
                    r->clip[c] = in->clip[c] + t * (outv->clip[c] - in->clip[c]);
                    r->col[c] = in->col[c] + t * (outv->col[c] - in->col[c]);
                }
            }
        }
        memcpy(poly, tmp, (size_t)m * sizeof *tmp);
        n = m;
    }
    return n;
}

/* A vertex after the concentrator: x,y fixed point (subpixel_bits fraction bits)
** relative to the polygon's integer origin; z and colour as integers with 8
** guard bits (z * zmax * 256, c * cmax * 256), held exactly in doubles. */
typedef struct fx_vert {
    int64_t x, y;
    double  z, col[4];
} fx_vert;

#define RFB_GUARD 256.0

static int64_t edge_fn(const fx_vert *a, const fx_vert *b, int64_t px, int64_t py)
{
    return (b->x - a->x) * (py - a->y) - (b->y - a->y) * (px - a->x);
}

/* Top-left rule, counter-clockwise triangle, y up: an edge a->b owns the centres
** exactly on it if it goes down (left edge) or is horizontal going left (top). */
static bool top_left(const fx_vert *a, const fx_vert *b)
{
    int64_t dy = b->y - a->y, dx = b->x - a->x;
    return dy < 0 || (dy == 0 && dx < 0);
}

static uint32_t round_guard(double v, uint32_t max)
{
    double r = floor(v / RFB_GUARD + 0.5);
    return r <= 0 ? 0 : r >= (double)max ? max : (uint32_t)r;
}

static void raster_triangle(rfb_tri_ctx *t, int64_t ox, int64_t oy, const fx_vert *v0,
                            const fx_vert *v1, const fx_vert *v2, const uint32_t flat[4],
                            const double bbox[4])
{
    raster_fb *fb = t->fb;
    int S = fb->subpixel_bits;
    int64_t area = edge_fn(v0, v1, v2->x, v2->y);
    if (area == 0)
        return;
    if (area < 0) {                         /* no culling: orient counter-clockwise */
        const fx_vert *tmp = v1;
        v1 = v2;
        v2 = tmp;
        area = -area;
    }
    if (t->st)
        t->st->rasterized++;
    bool own[3] = { top_left(v1, v2), top_left(v2, v0), top_left(v0, v1) };
    const fx_vert *ea[3] = { v1, v2, v0 }, *eb[3] = { v2, v0, v1 };
    int64_t x0 = (int64_t)floor(bbox[0]) - 1, x1 = (int64_t)ceil(bbox[2]) + 1;
    int64_t y0 = (int64_t)floor(bbox[1]) - 1, y1 = (int64_t)ceil(bbox[3]) + 1;
    if (x0 < t->rect[0]) x0 = t->rect[0];
    if (y0 < t->rect[1]) y0 = t->rect[1];
    if (x1 > t->rect[2] - 1) x1 = t->rect[2] - 1;
    if (y1 > t->rect[3] - 1) y1 = t->rect[3] - 1;
    if (x0 > x1 || y0 > y1)
        return;
    int64_t one = (int64_t)1 << S, half = one >> 1;
    int64_t px0 = (x0 - ox) * one + half;
    bool smooth = t->s->shade_model != VX_FLAT;
    double inv = 1.0 / (double)area;
    for (int64_t y = y0; y <= y1; y++) {
        int64_t py = (y - oy) * one + half;
        int64_t e[3], step[3];
        for (int i = 0; i < 3; i++) {
            e[i] = edge_fn(ea[i], eb[i], px0, py);
            step[i] = -(eb[i]->y - ea[i]->y) * one;
        }
        for (int64_t x = x0; x <= x1; x++) {
            bool in = true;
            for (int i = 0; i < 3 && in; i++)
                in = e[i] > 0 || (e[i] == 0 && own[i]);
            if (in) {
                double l[3] = { (double)e[0] * inv, (double)e[1] * inv, (double)e[2] * inv };
                uint32_t c[4];
                uint32_t z = round_guard(l[0] * v0->z + l[1] * v1->z + l[2] * v2->z, fb->zmax);
                for (int ch = 0; ch < 4; ch++)
                    c[ch] = smooth ? round_guard(l[0] * v0->col[ch] + l[1] * v1->col[ch] +
                                                 l[2] * v2->col[ch], fb->cmax)
                                   : flat[ch];
                rfb_fragment(fb, &t->ops, (int)x, (int)y, c, z);
                if (t->st)
                    t->st->fragments++;
                if (t->frags) {
                    int chip = t->il->chip_of ? t->il->chip_of(t->il->ctx, (int)x, (int)y) : 0;
                    if (chip >= 0 && chip < t->il->nchips)
                        t->frags[chip]++;
                }
            }
            for (int i = 0; i < 3; i++)
                e[i] += step[i];
        }
    }
}

static void draw_triangle(rfb_tri_ctx *t, const rfb_vert tri[3])
{
    const vx_state *s = t->s;
    raster_fb *fb = t->fb;
    rfb_vert poly[16];
    memcpy(poly, tri, 3 * sizeof *tri);
    uint32_t flat[4];
    for (int ch = 0; ch < 4; ch++)               /* the triangle's last vertex */
        flat[ch] = rfb_color_from_double(fb, tri[2].col[ch]);
    int n = clip_polygon(poly, 3);
    if (n < 3)
        return;
    double wx[16], wy[16], wz[16];
    double bb[4] = { INFINITY, INFINITY, -INFINITY, -INFINITY };
    for (int i = 0; i < n; i++) {
        double cw = poly[i].clip[3];
        if (!(cw > 0))
            return;
        double xd = poly[i].clip[0] / cw, yd = poly[i].clip[1] / cw, zd = poly[i].clip[2] / cw;
        wx[i] = s->viewport[0] + (xd + 1.0) * 0.5 * s->viewport[2];
        wy[i] = s->viewport[1] + (yd + 1.0) * 0.5 * s->viewport[3];
        wz[i] = (s->depth_range[1] - s->depth_range[0]) * 0.5 * zd
              + (s->depth_range[0] + s->depth_range[1]) * 0.5;
        if (!isfinite(wx[i]) || !isfinite(wy[i]) || !isfinite(wz[i]))
            return;
        bb[0] = fmin(bb[0], wx[i]); bb[1] = fmin(bb[1], wy[i]);
        bb[2] = fmax(bb[2], wx[i]); bb[3] = fmax(bb[3], wy[i]);
    }
    /* Clipping keeps the polygon inside the viewport, whose size was checked
    ** against the sub-pixel precision; this guards against anything else. */
    double lim = ldexp(1.0, 29 - fb->subpixel_bits);
    if (bb[2] - bb[0] > lim || bb[3] - bb[1] > lim)
        return;
    int64_t ox = (int64_t)floor(bb[0]), oy = (int64_t)floor(bb[1]);
    double scale = ldexp(1.0, fb->subpixel_bits);
    fx_vert fv[16];
    for (int i = 0; i < n; i++) {
        fv[i].x = (int64_t)floor((wx[i] - (double)ox) * scale + 0.5);
        fv[i].y = (int64_t)floor((wy[i] - (double)oy) * scale + 0.5);
        fv[i].z = floor(clamp01(wz[i]) * (double)fb->zmax * RFB_GUARD + 0.5);
        for (int ch = 0; ch < 4; ch++)
            fv[i].col[ch] = floor(clamp01(poly[i].col[ch]) * fb->cmax * RFB_GUARD + 0.5);
    }
    for (int i = 1; i + 1 < n; i++) {
        double tb[4] = { fmin(wx[0], fmin(wx[i], wx[i + 1])), fmin(wy[0], fmin(wy[i], wy[i + 1])),
                         fmax(wx[0], fmax(wx[i], wx[i + 1])), fmax(wy[0], fmax(wy[i], wy[i + 1])) };
        raster_triangle(t, ox, oy, &fv[0], &fv[i], &fv[i + 1], flat, tb);
    }
}

VXenum rfb_draw_triangles(raster_fb *fb, const vx_state *s, const vx_tri_batch *tb,
                          const rfb_interleave *il, uint32_t *frags_per_chip,
                          rfb_tri_stats *st, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (tb->mode != VX_TRIANGLES && tb->mode != VX_TRIANGLE_STRIP) {
        sim_errf(err, errlen, "raster_fb: unknown triangle mode 0x%x", tb->mode);
        return VX_INVALID_ENUM;
    }
    if (tb->count < 0 || (tb->count > 0 && !tb->pos)) {
        sim_errf(err, errlen, "raster_fb: triangle batch of %d vertices has no positions", tb->count);
        return VX_INVALID_VALUE;
    }
    int64_t lim = (int64_t)1 << (29 - fb->subpixel_bits);
    if (s->viewport[2] > lim || s->viewport[3] > lim) {
        sim_errf(err, errlen, "raster_fb: viewport %dx%d exceeds %lld pixels, the limit of %d"
                 " sub-pixel bits", s->viewport[2], s->viewport[3], (long long)lim,
                 fb->subpixel_bits);
        return VX_INVALID_VALUE;
    }
    if (frags_per_chip && (!il || il->nchips < 1)) {
        sim_errf(err, errlen, "raster_fb: fragment counts need an interleave with >= 1 chip");
        return VX_INVALID_VALUE;
    }
    rfb_tri_ctx t;
    memset(&t, 0, sizeof t);
    t.fb = fb;
    t.s = s;
    rfb_ops_init(&t.ops, fb, s);
    t.il = il;
    t.frags = frags_per_chip;
    t.st = st;
    int64_t x0 = s->viewport[0], y0 = s->viewport[1];
    int64_t x1 = x0 + s->viewport[2], y1 = y0 + s->viewport[3];
    t.rect[0] = (int)(x0 < 0 ? 0 : x0);
    t.rect[1] = (int)(y0 < 0 ? 0 : y0);
    t.rect[2] = (int)(x1 > fb->w ? fb->w : x1);
    t.rect[3] = (int)(y1 > fb->h ? fb->h : y1);
    if (t.rect[0] >= t.rect[2] || t.rect[1] >= t.rect[3])
        return VX_NO_ERROR;
    /* The normal matrix reaches the lighting chips as float; singular: normals vanish. */
    double nm[9];
    float nmf[9];
    if (!vx_mat_normal_matrix(nm, s->modelview))
        memset(nm, 0, sizeof nm);
    /* normals are normalised after it, so a power-of-two scale changes nothing; a
    ** near-singular modelview's (entries beyond the float range) is scaled to 1 */
    double nmax = 0;
    for (int i = 0; i < 9; i++)
        nmax = fmax(nmax, fabs(nm[i]));
    int ne = 0;
    if (nmax > 0x1p60 || (nmax > 0 && nmax < 0x1p-60))
        frexp(nmax, &ne);
    for (int i = 0; i < 9; i++)
        nmf[i] = (float)ldexp(nm[i], -ne);
    long ntri = tb->mode == VX_TRIANGLES ? tb->count / 3 : (tb->count >= 3 ? tb->count - 2 : 0);
    for (long i = 0; i < ntri; i++) {
        long idx[3];
        if (tb->mode == VX_TRIANGLES) {
            idx[0] = 3 * i; idx[1] = 3 * i + 1; idx[2] = 3 * i + 2;
        } else if (i & 1) {
            idx[0] = i + 1; idx[1] = i; idx[2] = i + 2;
        } else {
            idx[0] = i; idx[1] = i + 1; idx[2] = i + 2;
        }
        rfb_vert tri[3];
        for (int c = 0; c < 3; c++)
            vertex_process(s, nmf, tb->pos + 3 * idx[c], tb->nrm ? tb->nrm + 3 * idx[c] : NULL,
                           tb->col ? tb->col + 4 * idx[c] : NULL, &tri[c]);
        if (st)
            st->triangles++;
        draw_triangle(&t, tri);
    }
    return VX_NO_ERROR;
}
