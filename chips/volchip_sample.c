/*
** chips/volchip_sample.c -- the sample loop: a ray's samples inside one classified
** block, interpolated (step 6) and sent as fragments (steps 7-9), specialised
** outside the loop by interpolation, fragment mode, depth mode and the division
** by the spacing, so that no configuration branch is left inside it.
*/
#include <stdint.h>
#include "chips/volchip_ctx.h"
#include "chips/volchip_fixed.h"

static const uint64_t DP_LANES = 0x0000FFFF0000FFFFull;

static inline uint64_t lerp2(uint64_t a, uint64_t b, uint64_t w, uint64_t wc, int W, uint64_t rnd)
{
    return ((a * wc + b * w + rnd) >> W) & DP_LANES;
}

/* The blends with the alpha exponent e (docs/datapath.md, "Small sample
** distances"): samples and the ray's accumulator are both at K = M 2^e = 1.0 (the
** sample's lanes never exceed M, as e keeps a' 2^e <= 1). q(v) = floor((v + c) /
** (M 2^e)), computed as floor(floor((v + c) / 2^e) / M) (nested floor divisions
** are exact), the last by rdiv_pow2m1's identity floor(y / M) = (y + (y >> F) + 1)
** >> F, valid for y <= M(M+1) - 1: v <= M K gives y <= M^2 + M/2.
** Under: D + rnd(s (K - A) / K) = D + q(s (K - A)), c = K/2 ((M-1)/2 at e = 0).
** Over:  s + rnd(D (K - sa) / K) = s + D - q(D sa), c = K/2 - 1 (rounding half up
** of the difference; (M-1)/2 at e = 0). At e = 0 both are the blends of rfb_fragment. */
static inline uint64_t blend_q(uint64_t v, int F, uint64_t c, int e)
{
    uint64_t y = (v + c) >> e;
    return (y + (y >> F) + 1) >> F;
}

/* Samples k = ka .. kb (walk order) of one ray inside one classified block. */
static inline __attribute__((always_inline))
void segment_t(const dp_segctx *sc, long ka, long kb, const int interp, const int mode, const int zmode,
               const int umul)
{
    dp_ctx *x = sc->x;
    const dp_qbuf *q = sc->q;
    dp_ray *r = &x->rays[sc->pix];
    uint8_t *flag = &x->flags[sc->pix];
    raster_fb *tgt = x->acc ? x->acc : x->fb;
    const rfb_ops *ops = x->acc ? &x->ops_acc : &x->ops;
    int tx = x->acc ? (int)(sc->pix % (size_t)x->tw) : sc->px;
    int ty = x->acc ? (int)(sc->pix / (size_t)x->tw) : sc->py;
    size_t tn = (size_t)ty * (size_t)tgt->w + (size_t)tx;
    uint16_t *dst = tgt->rgba + 4 * tn;
    const uint32_t M = tgt->cmax;
    const int F = tgt->color_bits;
    const uint32_t term_q = ops->term_q;
    const int W = (int)x->p.weight_bits;
    const uint64_t WS = x->WS, rnd = (WS >> 1) | ((WS >> 1) << 32);
    const double d = x->rs.d;
    const double a0 = r->a[0], a1 = r->a[1], a2 = r->a[2];
    const double e0 = r->dir[0], e1 = r->dir[1], e2 = r->dir[2];
    const double s0 = x->sp[0], s1 = x->sp[1], s2 = x->sp[2];
    const double r0 = x->sprec[0], r1 = x->sprec[1], r2 = x->sprec[2];
    const int hi0 = x->cmaxi[0], hi1 = x->cmaxi[1], hi2 = x->cmaxi[2];
    const int lo0 = q->lo[0], lo1 = q->lo[1], lo2 = q->lo[2];
    const size_t sy = q->sy, sz = q->sz;
    const size_t ox = x->n[0] > 1 ? 1 : 0, oy = x->n[1] > 1 ? sy : 0, oz = x->n[2] > 1 ? sz : 0;
    /* local cell bounds: the segment keeps cells inside the block; the clamp (leaving room
    ** for the +1 corner) only guarantees that nothing outside the buffer is ever read */
    const int tri = interp == DP_I_TRILINEAR;
    const int lmax0 = q->qd[0] - 1 - (tri && ox), lmax1 = q->qd[1] - 1 - (tri && oy);
    const int lmax2 = q->qd[2] - 1 - (tri && oz);
    const uint64_t *Q = q->q;
    const int step = x->step;
    const bool noop = mode != DP_M_GENERIC || ops->zero_noop;  /* fast modes require it */
    const uint32_t zd = tgt->depth[tn];
    const int64_t zle = x->zle;
    uint32_t dr = dst[0], dg = dst[1], db = dst[2], da = dst[3];
    /* under and over: the accumulator at K = M 2^ae (blend_q); at ae = 0 the pixel */
    const int ae = mode == DP_M_UNDER || mode == DP_M_OVER ? x->aexp : 0;
    const uint64_t K = (uint64_t)M << ae, hh = ae > 0 ? (uint64_t)1 << (ae - 1) : 0;
    const uint64_t uc = ae > 0 ? K / 2 : (M - 1) / 2, oc = ae > 0 ? K / 2 - 1 : (M - 1) / 2;
    /* A >= term_q at color_bits: the rounded accumulator (A + hh) >> ae */
    const uint64_t term_k = ((uint64_t)term_q << ae) - hh;
    if (mode != DP_M_GENERIC && da >= term_q) {
        *flag &= (uint8_t)~DP_F_LIVE;
        sc->t->terminated++;
        return;
    }
    if (mode == DP_M_UNDER || mode == DP_M_OVER) {
        dr = (uint32_t)(((uint64_t)dr << ae) + (uint64_t)(int64_t)r->rem[0]);
        dg = (uint32_t)(((uint64_t)dg << ae) + (uint64_t)(int64_t)r->rem[1]);
        db = (uint32_t)(((uint64_t)db << ae) + (uint64_t)(int64_t)r->rem[2]);
        da = (uint32_t)(((uint64_t)da << ae) + (uint64_t)(int64_t)r->rem[3]);
    }
    for (long k = ka;; k += step) {
        double t = (double)k * d;
        double p0 = a0 + t * e0, p1 = a1 + t * e1, p2 = a2 + t * e2;
        /* u = p / spacing (step 6); by the exact reciprocal when spacings are powers of two.
        ** Samples lie in the closed box, so u >= 0 and truncation is floor, except along
        ** an axis one voxel thick (box [-s/2, s/2]), where u < 0 truncates to cell 0 too. */
        double u0 = umul ? p0 * r0 : p0 / s0, u1 = umul ? p1 * r1 : p1 / s1;
        double u2 = umul ? p2 * r2 : p2 / s2;
        uint64_t lo, hi;            /* channels 0,2 and 1,3 in 32-bit lanes */
        if (interp == DP_I_TRILINEAR) {
            /* u < 0 only along an axis with n = 1, whose two corners are one voxel: its
            ** weight does not matter, but must not be a negative number cast to unsigned */
            u0 = u0 < 0.0 ? 0.0 : u0;
            u1 = u1 < 0.0 ? 0.0 : u1;
            u2 = u2 < 0.0 ? 0.0 : u2;
            int i0 = (int)u0, i1 = (int)u1, i2 = (int)u2;
            i0 = i0 > hi0 ? hi0 : i0;
            i1 = i1 > hi1 ? hi1 : i1;
            i2 = i2 > hi2 ? hi2 : i2;
            uint64_t w0 = (uint64_t)((u0 - i0) * (double)WS + 0.5);
            uint64_t w1 = (uint64_t)((u1 - i1) * (double)WS + 0.5);
            uint64_t w2 = (uint64_t)((u2 - i2) * (double)WS + 0.5);
            w0 = w0 > WS ? WS : w0;
            w1 = w1 > WS ? WS : w1;
            w2 = w2 > WS ? WS : w2;
            int l0 = i0 - lo0, l1 = i1 - lo1, l2 = i2 - lo2;
            l0 = l0 < 0 ? 0 : l0 > lmax0 ? lmax0 : l0;
            l1 = l1 < 0 ? 0 : l1 > lmax1 ? lmax1 : l1;
            l2 = l2 < 0 ? 0 : l2 > lmax2 ? lmax2 : l2;
            const uint64_t *c = Q + (size_t)l0 + (size_t)l1 * sy + (size_t)l2 * sz;
            uint64_t q000 = c[0], q100 = c[ox], q010 = c[oy], q110 = c[oy + ox];
            uint64_t q001 = c[oz], q101 = c[oz + ox], q011 = c[oz + oy], q111 = c[oz + oy + ox];
            if (noop && (q000 | q100 | q010 | q110 | q001 | q101 | q011 | q111) == 0)
                goto next;
            uint64_t c0 = WS - w0, c1 = WS - w1, c2 = WS - w2;
            uint64_t x00l = lerp2(q000 & DP_LANES, q100 & DP_LANES, w0, c0, W, rnd);
            uint64_t x10l = lerp2(q010 & DP_LANES, q110 & DP_LANES, w0, c0, W, rnd);
            uint64_t x01l = lerp2(q001 & DP_LANES, q101 & DP_LANES, w0, c0, W, rnd);
            uint64_t x11l = lerp2(q011 & DP_LANES, q111 & DP_LANES, w0, c0, W, rnd);
            uint64_t x00h = lerp2((q000 >> 16) & DP_LANES, (q100 >> 16) & DP_LANES, w0, c0, W, rnd);
            uint64_t x10h = lerp2((q010 >> 16) & DP_LANES, (q110 >> 16) & DP_LANES, w0, c0, W, rnd);
            uint64_t x01h = lerp2((q001 >> 16) & DP_LANES, (q101 >> 16) & DP_LANES, w0, c0, W, rnd);
            uint64_t x11h = lerp2((q011 >> 16) & DP_LANES, (q111 >> 16) & DP_LANES, w0, c0, W, rnd);
            uint64_t y0l = lerp2(x00l, x10l, w1, c1, W, rnd), y1l = lerp2(x01l, x11l, w1, c1, W, rnd);
            uint64_t y0h = lerp2(x00h, x10h, w1, c1, W, rnd), y1h = lerp2(x01h, x11h, w1, c1, W, rnd);
            lo = lerp2(y0l, y1l, w2, c2, W, rnd);
            hi = lerp2(y0h, y1h, w2, c2, W, rnd);
        } else {
            int i0 = (int)(u0 + 0.5), i1 = (int)(u1 + 0.5), i2 = (int)(u2 + 0.5);
            i0 = i0 > hi0 ? hi0 : i0;
            i1 = i1 > hi1 ? hi1 : i1;
            i2 = i2 > hi2 ? hi2 : i2;
            int l0 = i0 - lo0, l1 = i1 - lo1, l2 = i2 - lo2;
            l0 = l0 < 0 ? 0 : l0 > lmax0 ? lmax0 : l0;
            l1 = l1 < 0 ? 0 : l1 > lmax1 ? lmax1 : l1;
            l2 = l2 < 0 ? 0 : l2 > lmax2 ? lmax2 : l2;
            uint64_t v = Q[(size_t)l0 + (size_t)l1 * sy + (size_t)l2 * sz];
            if (noop && v == 0)
                goto next;
            lo = v & DP_LANES;
            hi = (v >> 16) & DP_LANES;
        }
        {
            uint32_t sr = (uint32_t)(lo & 0xffff), sb = (uint32_t)(lo >> 32);
            uint32_t sg = (uint32_t)(hi & 0xffff), sa = (uint32_t)(hi >> 32);
            uint32_t z = 0;
            if (zmode != DP_Z_NONE)
                z = dp_window_z(x, p0, p1, p2);
            if (mode == DP_M_UNDER || mode == DP_M_OVER) {
                if (zmode == DP_Z_TEST && !((int64_t)z < (int64_t)zd + zle))
                    goto next;
                /* the sample is (c a, a) 2^ae; one rounding of the exact blend either way */
                uint64_t nr, ng, nb, na;
                if (mode == DP_M_UNDER) {
                    uint64_t f = K - da;
                    nr = dr + blend_q(sr * f, F, uc, ae);
                    ng = dg + blend_q(sg * f, F, uc, ae);
                    nb = db + blend_q(sb * f, F, uc, ae);
                    na = da + blend_q(sa * f, F, uc, ae);
                } else {
                    nr = sr + dr - blend_q((uint64_t)dr * sa, F, oc, ae);
                    ng = sg + dg - blend_q((uint64_t)dg * sa, F, oc, ae);
                    nb = sb + db - blend_q((uint64_t)db * sa, F, oc, ae);
                    na = sa + da - blend_q((uint64_t)da * sa, F, oc, ae);
                }
                dr = (uint32_t)(nr > K ? K : nr);
                dg = (uint32_t)(ng > K ? K : ng);
                db = (uint32_t)(nb > K ? K : nb);
                da = (uint32_t)(na > K ? K : na);
                if (zmode == DP_Z_TRACK && sa > 0 && (step < 0 || !(*flag & DP_F_ZSET))) {
                    x->zfirst[sc->pix] = z;
                    *flag |= DP_F_ZSET;
                }
                if (da >= term_k) {
                    *flag &= (uint8_t)~DP_F_LIVE;
                    sc->t->terminated++;
                    break;
                }
            } else if (mode == DP_M_MAX) {
                if (zmode == DP_Z_TEST && !((int64_t)z < (int64_t)zd + zle))
                    goto next;
                dr = sr > dr ? sr : dr;
                dg = sg > dg ? sg : dg;
                db = sb > db ? sb : db;
                da = sa > da ? sa : da;
                if (zmode == DP_Z_TRACK && sa > 0 && (step < 0 || !(*flag & DP_F_ZSET))) {
                    x->zfirst[sc->pix] = z;
                    *flag |= DP_F_ZSET;
                }
                /* no termination test: MAX never terminates (term_q is out of reach) */
            } else {
                if (ops->terminate && dst[3] >= term_q) {
                    *flag &= (uint8_t)~DP_F_LIVE;
                    sc->t->terminated++;
                    break;
                }
                uint32_t c4[4] = { sr, sg, sb, sa };
                rfb_fragment(tgt, ops, tx, ty, c4, z);
                if (zmode == DP_Z_TRACK && sa > 0 && rfb_alpha_pass(ops, sa) &&
                    (step < 0 || !(*flag & DP_F_ZSET))) {
                    x->zfirst[sc->pix] = z;
                    *flag |= DP_F_ZSET;
                }
            }
        }
next:
        if (k == kb)
            break;
    }
    if (mode == DP_M_UNDER || mode == DP_M_OVER) {
        /* the frame buffer holds the accumulator rounded to color_bits, the ray the rest */
        uint32_t v[4] = { dr, dg, db, da };
        for (int ch = 0; ch < 4; ch++) {
            uint32_t p = (uint32_t)((v[ch] + hh) >> ae);
            r->rem[ch] = (int16_t)((int64_t)v[ch] - ((int64_t)p << ae));
            v[ch] = p;
        }
        dr = v[0];
        dg = v[1];
        db = v[2];
        da = v[3];
    }
    if (mode != DP_M_GENERIC) {
        dst[0] = (uint16_t)dr;
        dst[1] = (uint16_t)dg;
        dst[2] = (uint16_t)db;
        dst[3] = (uint16_t)da;
    }
}

/* The specialisations, one line each: interpolation (DP_I_), fragment mode
** (DP_M_), depth mode (DP_Z_), u by the reciprocal spacing (1: every spacing a
** power of two). The instantiations, the set-up's table and the names the tests
** report are all generated from this list. */
#define DP_SEGMENT_SPECS(X) \
    X(NEAREST  , UNDER  , NONE , 0) \
    X(NEAREST  , UNDER  , TEST , 0) \
    X(NEAREST  , UNDER  , TRACK, 0) \
    X(NEAREST  , OVER   , NONE , 0) \
    X(NEAREST  , OVER   , TEST , 0) \
    X(NEAREST  , OVER   , TRACK, 0) \
    X(NEAREST  , MAX    , NONE , 0) \
    X(NEAREST  , MAX    , TEST , 0) \
    X(NEAREST  , MAX    , TRACK, 0) \
    X(NEAREST  , GENERIC, NONE , 0) \
    X(NEAREST  , GENERIC, TEST , 0) \
    X(NEAREST  , GENERIC, TRACK, 0) \
    X(TRILINEAR, UNDER  , NONE , 0) \
    X(TRILINEAR, UNDER  , TEST , 0) \
    X(TRILINEAR, UNDER  , TRACK, 0) \
    X(TRILINEAR, OVER   , NONE , 0) \
    X(TRILINEAR, OVER   , TEST , 0) \
    X(TRILINEAR, OVER   , TRACK, 0) \
    X(TRILINEAR, MAX    , NONE , 0) \
    X(TRILINEAR, MAX    , TEST , 0) \
    X(TRILINEAR, MAX    , TRACK, 0) \
    X(TRILINEAR, GENERIC, NONE , 0) \
    X(TRILINEAR, GENERIC, TEST , 0) \
    X(TRILINEAR, GENERIC, TRACK, 0) \
    X(NEAREST  , UNDER  , NONE , 1) \
    X(NEAREST  , UNDER  , TEST , 1) \
    X(NEAREST  , UNDER  , TRACK, 1) \
    X(NEAREST  , OVER   , NONE , 1) \
    X(NEAREST  , OVER   , TEST , 1) \
    X(NEAREST  , OVER   , TRACK, 1) \
    X(NEAREST  , MAX    , NONE , 1) \
    X(NEAREST  , MAX    , TEST , 1) \
    X(NEAREST  , MAX    , TRACK, 1) \
    X(NEAREST  , GENERIC, NONE , 1) \
    X(NEAREST  , GENERIC, TEST , 1) \
    X(NEAREST  , GENERIC, TRACK, 1) \
    X(TRILINEAR, UNDER  , NONE , 1) \
    X(TRILINEAR, UNDER  , TEST , 1) \
    X(TRILINEAR, UNDER  , TRACK, 1) \
    X(TRILINEAR, OVER   , NONE , 1) \
    X(TRILINEAR, OVER   , TEST , 1) \
    X(TRILINEAR, OVER   , TRACK, 1) \
    X(TRILINEAR, MAX    , NONE , 1) \
    X(TRILINEAR, MAX    , TEST , 1) \
    X(TRILINEAR, MAX    , TRACK, 1) \
    X(TRILINEAR, GENERIC, NONE , 1) \
    X(TRILINEAR, GENERIC, TEST , 1) \
    X(TRILINEAR, GENERIC, TRACK, 1)

#define DP_SEG_FN(i, m, z, u) \
    static void segment_##i##_##m##_##z##_##u(const dp_segctx *sc, long ka, long kb) \
    { segment_t(sc, ka, kb, DP_I_##i, DP_M_##m, DP_Z_##z, u); }
DP_SEGMENT_SPECS(DP_SEG_FN)
#undef DP_SEG_FN

typedef struct dp_segment_spec {
    int           interp, mode, zmode, umul;
    dp_segment_fn fn;
    const char   *name;
} dp_segment_spec;

#define DP_SEG_ROW(i, m, z, u) \
    { DP_I_##i, DP_M_##m, DP_Z_##z, u, segment_##i##_##m##_##z##_##u, #i " " #m " z=" #z " umul=" #u },
static const dp_segment_spec dp_segment_specs[] = { DP_SEGMENT_SPECS(DP_SEG_ROW) };
#undef DP_SEG_ROW

#define DP_NSEGMENT ((int)(sizeof dp_segment_specs / sizeof dp_segment_specs[0]))

bool dp_segment_select(dp_ctx *x)
{
    for (int i = 0; i < DP_NSEGMENT; i++) {
        const dp_segment_spec *e = &dp_segment_specs[i];
        if (e->interp == (x->trilinear ? DP_I_TRILINEAR : DP_I_NEAREST) && e->mode == x->mode &&
            e->zmode == x->zmode && e->umul == x->umul) {
            x->segment = e->fn;
            x->segment_spec = i;
            return true;
        }
    }
    return false;
}

int dp_segment_spec_count(void)
{
    return DP_NSEGMENT;
}

const char *dp_segment_spec_name(int i)
{
    return i >= 0 && i < DP_NSEGMENT ? dp_segment_specs[i].name : NULL;
}
