/*
** chips/volchip_count.c -- the volume chip's work counts without colours
** (timing-only mode, dp_count_work): per block, the samples its cells own and
** the fragments each rasterizer chip receives, identical to what
** dp_render_volume counts while drawing (chips/volchip_datapath.c).
**
** Each ray is walked on its own, block exit to block exit. An exit is the first
** sample past a crossing; it is proven from its estimate's error bound where it
** can be, and evaluated where it cannot (docs/datapath.md, "How dp_count_work
** finds a ray's segments"). Orthographic views skip the exact per-ray set-up
** altogether ("Orthographic views: counting without setting up each ray").
*/
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "sim/alloc.h"
#include "chips/volchip_ctx.h"
#include "sim/error.h"

/* ---- counting mode: each ray walked whole, on its own, no colours ---- */

/* Counts do not depend on the walk direction: a block's samples are the k of
** the ray whose cells lie in it, and the segments are the maximal runs of k
** with one block, so the ray is always walked with k rising. Along axis c the
** cell index is i(k) = min(v(k) >= 0 ? (int)v(k) : 0, cmax) with v = u
** (trilinear) or u + 0.5 (nearest), exactly as cell_index computes it; i is
** monotone in k, so the ray leaves a block along c at the first k where
** v >= T (index rising) or v < T (falling), T the block's bound.
** The walk is branch-light: the ray's signs are folded into per-axis constants
** (bound offset, last block, out test as (v >= T) != neg), the next axis is an
** argmin by conditional moves and the block index is kept running. */
typedef struct dp_cax {
    double a, dir;                  /* as the ray's */
    double sc;                      /* 1/spacing (exact: a power of two) or the spacing */
    double kb, ka;                  /* estimate of the k where v = T: T * kb + ka */
    double ka1;                     /* ka + 1, for the estimate of the exit */
    double del;                     /* bound on the estimate's and v's errors, in k */
    double T, Tstep;                /* the proven walk: bound of the block after bc, its step */
    double vx, vn;                  /* v at the exit xk, at the next exit xn */
    long   xk;                      /* the exit from block bc */
    long   xn;                      /* the exit from block bc + bstep, entered at xk */
    int    neg;                     /* 1: index falling with k, so out is v < T */
    int    toff;                    /* T = bc * B + toff: B rising, 0 falling */
    int    bend;                    /* block coordinate with no exit along the axis */
    int    bstep;                   /* +1 rising, -1 falling */
    int    bc;                      /* the current block coordinate */
    int    cmax;
    struct dp_src *src;             /* non-NULL: a and dir approximate (count_ortho_t) */
} dp_cax;

/* Where an approximate ray's exact a and dir come from when a proof fails. */
typedef struct dp_src {
    const vx_ray_setup *rs;
    int                 px, py;
    dp_cax             *ax;         /* the ray's three axes */
    uint64_t           *refetched;  /* counts the rays this replaced */
} dp_src;

/* Replace the approximate ray by the exact one (vx_ray_for_pixel). */
static __attribute__((noinline)) void count_materialize(dp_src *src)
{
    vx_ray vr;
    vx_ray_for_pixel(src->rs, src->px, src->py, &vr);
    (*src->refetched)++;
    for (int c = 0; c < 3; c++) {
        src->ax[c].a = vr.a[c];
        src->ax[c].dir = vr.dir[c];
        src->ax[c].src = NULL;
    }
}

static inline __attribute__((always_inline))
double count_v(const dp_cax *ax, double d, long k, const int tri, const int umul)
{
    double t = (double)k * d;
    double p = ax->a + t * ax->dir;
    double u = umul ? p * ax->sc : p / ax->sc;      /* p * 2^-e == p / 2^e exactly */
    return tri ? u : u + 0.5;
}

static inline int count_index(const dp_cax *ax, double v)
{
    int i = v >= 0 ? (int)v : 0;
    return i > ax->cmax ? ax->cmax : i;
}

static inline __attribute__((always_inline))
bool count_out(const dp_cax *ax, double T, double v)
{
    return (v >= T) != ax->neg;
}

/* Smallest k in [lo, hi] with out(k) against bound T, hi + 1 if none, out false
** at lo - 1 and monotone: galloping from the estimate e, then bisection. Rarely
** taken, so kept out of line to keep the walk small. */
static __attribute__((noinline))
long count_search(const dp_cax *ax, double T, double d, long lo, long hi, long e, const int tri,
                  const int umul)
{
    e = e < lo ? lo : e > hi ? hi : e;
    long a, b;                      /* answer in [a, b] */
    if (count_out(ax, T, count_v(ax, d, e, tri, umul))) {
        b = e;
        a = lo;
        for (long st = 1; e - st >= lo; st *= 2) {
            if (!count_out(ax, T, count_v(ax, d, e - st, tri, umul))) {
                a = e - st + 1;
                break;
            }
            b = e - st;
        }
    } else {
        a = e + 1;
        b = hi + 1;
        for (long st = 1; e + st <= hi; st *= 2) {
            if (count_out(ax, T, count_v(ax, d, e + st, tri, umul))) {
                b = e + st;
                break;
            }
            a = e + st + 1;
        }
    }
    while (a < b) {
        long m = a + (b - a) / 2;
        if (count_out(ax, T, count_v(ax, d, m, tri, umul)))
            b = m;
        else
            a = m + 1;
    }
    return a;
}

/* The first k in (kc, k1] where the ray, in block coordinate bc along the axis
** from kc on, leaves it, k1 + 1 if it does not; *vout gets v there. The
** estimate is proven by out at it and not just before it; else the search
** decides. Any kc from the block's entry on gives the same k (out is monotone). */
static inline __attribute__((always_inline))
long count_exit(const dp_cax *ax, double d, int B, long kc, long k1, int bc, double *vout,
                const int tri, const int umul)
{
    if (bc == ax->bend)
        return k1 + 1;
    double T = (double)(bc * B + ax->toff);
    double est = T * ax->kb + ax->ka + 1.0;
    long e = !(est >= (double)kc + 1.0) ? kc + 1 : est >= (double)k1 + 1.0 ? k1 + 1 : (long)est;
    bool ok = true;
    double ve = 0;
    if (e <= k1) {
        ve = count_v(ax, d, e, tri, umul);
        ok = count_out(ax, T, ve);
    }
    if (ok && e - 1 > kc)
        ok = !count_out(ax, T, count_v(ax, d, e - 1, tri, umul));
    if (__builtin_expect(!ok, 0)) {
        e = count_search(ax, T, d, kc + 1, k1, e, tri, umul);
        if (e <= k1)
            ve = count_v(ax, d, e, tri, umul);
    }
    *vout = ve;
    return e;
}

/* ---- the proven-estimate walk ----
** The exit k of a block along an axis is the first integer past the crossing
** k* of v(k) = T. The estimate est of k* + 1 and the computed v(k) both carry
** rounding errors with known bounds (docs/datapath.md, "How dp_count_work finds
** a ray's segments"): when est's fraction stays further than their sum, del,
** from an integer, floor(est) is the exit and no v need be evaluated. Otherwise
** count_exit decides. */
#define DP_U 1.1102230246251565e-16     /* 2^-53, the unit roundoff of double */

/* count_exit's answer, proven from the estimate where it can be; T is the
** block's bound along the axis (bc * B + toff), k1p2 is k1 + 2. */
static inline __attribute__((always_inline))
long count_exit_fast(const dp_cax *ax, double d, int B, long kc, long k1, double k1p2, int bc,
                     double T, const int tri, const int umul)
{
    if (bc == ax->bend)
        return k1 + 1;
    double est = T * ax->kb + ax->ka1;
    if (est < k1p2) {
        if (est >= 1.0) {
            long m = (long)est;                 /* est >= 1: truncation is floor */
            double f = est - (double)m;         /* exact */
            if (m > kc && f > ax->del && f < 1.0 - ax->del)
                return m <= k1 ? m : k1 + 1;
        }
    } else if (est == est) {
        return k1 + 1;                          /* the crossing is past k1 + 1 - del */
    }
    if (ax->src)
        count_materialize(ax->src);             /* the search needs the exact v */
    double v;
    return count_exit(ax, d, B, kc, k1, bc, &v, tri, umul);
}

/* The bound del of axis q for a ray whose k stay below K, inv = 1 / (d dir);
** false when it is too loose to prove anything (then the evaluating walk is
** used). With u = 2^-53:
**  - computed v(k) is within 7u (P/sp + 1) of the exact value, P = |a| + K d |dir|;
**    in k units (v moves d |dir| / sp per sample) 7u (|a inv| + K + sp |inv|);
**  - est = T kb + (ka + 1) is within 5.1u (|T kb| + |ka| + 1 + |est|) of k* + 1,
**    with |T| <= cmax + 2B, |kb| <= sp |inv| (1 + 3u), |ka| <= (|a| + sp/2) |inv| (1 + 4u)
**    and |est| <= K + 1 where it is used.
** del = 16u (|inv| (2|a| + ccon) + 3K + 8), ccon = sp (cmax + 2B + 2), is more than
** twice their sum. dp_ctx_init's ranges of d and the spacing, with del < 2^-10, keep
** every product of the walk clear of underflow and overflow, and no ray skips a
** block in one sample (dp_ctx_init). */
static inline __attribute__((always_inline))
bool count_bound(dp_cax *q, double inv, double ccon, double K)
{
    q->del = 16.0 * DP_U * (fabs(inv) * (2.0 * fabs(q->a) + ccon) + 3.0 * K + 8.0);
    return q->bstep == 0 || q->del < 0x1p-10;   /* a constant axis has no exits to prove */
}

/* The exit from block bc of axis q, entered at kc: proven (T the block's bound)
** or evaluated (*vout gets v there, for the block index after it). */
static inline __attribute__((always_inline))
long count_next(const dp_cax *q, double d, int B, long kc, long k1, double k1p2, int bc, double T,
                double *vout, const int tri, const int umul, const int proven)
{
    return proven ? count_exit_fast(q, d, B, kc, k1, k1p2, bc, T, tri, umul)
                  : count_exit(q, d, B, kc, k1, bc, vout, tri, umul);
}

/* The segments of a ray from its first block b (its axes' first two exits set). */
static inline __attribute__((always_inline))
void count_loop_t(const dp_ctx *x, dp_thread *t, dp_cax *ax, size_t b, long k0, long k1, int chip,
                  const int tri, const int umul, const int proven)
{
    const int B = x->g.B;
    const int bsh = (B & (B - 1)) == 0 ? __builtin_ctz((unsigned)B) : -1;
    const double d = x->rs.d;
    const double k1p2 = (double)k1 + 2.0;
    const size_t nch = (size_t)x->nchips;
    const int path = x->opt.path;
    uint64_t *const bsamples = t->bsamples;
    uint64_t *const bfrags = t->bfrags;
    const long stride[3] = { 1, x->g.nbx, (long)x->g.nbx * x->g.nby };
    long kc = k0;
    /* the block of the first sample: the last one on a falling walk */
    const size_t bfirst = b;
    for (;;) {
        long e = ax[1].xk < ax[0].xk ? ax[1].xk : ax[0].xk;
        e = ax[2].xk < e ? ax[2].xk : e;
        uint64_t n = (uint64_t)(e - kc);
        bsamples[b] += n;
        if (path == DP_PATH_RASTERIZER)
            bfrags[b * nch + (size_t)chip] += n;
        if (e > k1) {
            if (path == DP_PATH_ACCUMULATION)
                bfrags[(x->step > 0 ? b : bfirst) * nch + (size_t)chip]++;
            return;
        }
#pragma GCC unroll 3
        for (int c = 0; c < 3; c++) {
            dp_cax *q = &ax[c];
            if (q->xk != e)
                continue;
            int ob = q->bc, nb = ob + q->bstep;
            if (!proven) {
                int ie = count_index(q, q->vx);
                nb = bsh >= 0 ? ie >> bsh : ie / B;
            }
            q->bc = nb;
            q->T += q->Tstep;
            b = (size_t)((long)b + (long)(nb - ob) * stride[c]);
            if (__builtin_expect(nb == ob + q->bstep, 1)) {
                q->xk = q->xn;
                q->vx = q->vn;
            } else {
                q->xk = count_exit(q, d, B, e, k1, nb, &q->vx, tri, umul);
            }
            q->xn = q->xk <= k1 ? count_next(q, d, B, q->xk, k1, k1p2, nb + q->bstep, q->T, &q->vn,
                                             tri, umul, proven)
                                : k1 + 1;
        }
        kc = e;
    }
}

/* Every segment of one ray: samples (and rasterizer fragments) per block, and
** on the accumulation path one fragment at the block of the last sample.
** Each axis keeps its next exit too, computed for the neighbouring block as
** soon as the current exit is known: a ray only skips a block when it moves
** more than B cells in a sample, which proven walks exclude (count_bound) and
** the others check when the axis is taken. So the next segment need not wait
** for the exit arithmetic (measured faster than a branch-free pick of the axis,
** whose dependency chain costs more). */
static inline __attribute__((always_inline))
void count_walk_t(const dp_ctx *x, dp_thread *t, dp_cax *ax, const int bc0[3], long k0, long k1,
                  int chip, const int tri, const int umul, const int proven)
{
    const int B = x->g.B;
    const double d = x->rs.d;
    const double k1p2 = (double)k1 + 2.0;
    const long kc = k0;
    for (int c = 0; c < 3; c++) {
        dp_cax *q = &ax[c];
        q->bc = bc0[c];
        /* T: the bound of the block after the current one, for the next exit */
        q->Tstep = (double)(q->bstep * B);
        double T0 = (double)(q->bc * B + q->toff);
        q->T = T0 + q->Tstep;
        /* a constant axis is never left: it is only picked once e > k1 */
        q->xk = q->bstep ? count_next(q, d, B, kc, k1, k1p2, q->bc, T0, &q->vx, tri, umul, proven)
                         : k1 + 1;
        q->xn = q->xk <= k1 ? count_next(q, d, B, q->xk, k1, k1p2, q->bc + q->bstep, q->T, &q->vn,
                                         tri, umul, proven)
                            : k1 + 1;
    }
    count_loop_t(x, t, ax, (size_t)dp_block_of(x, bc0), k0, k1, chip, tri, umul, proven);
}

/* The constants of axis c of ray r (its sign folded in). */
static inline __attribute__((always_inline))
void count_axis(const dp_ctx *x, const dp_ray *r, int c, dp_cax *q, const int umul)
{
    const int B = x->g.B;
    const int bsh = (B & (B - 1)) == 0 ? __builtin_ctz((unsigned)B) : -1;
    int s = r->dir[c] > 0 ? 1 : r->dir[c] < 0 ? -1 : 0;
    q->a = r->a[c];
    q->dir = r->dir[c];
    q->sc = umul ? x->sprec[c] : x->sp[c];
    q->cmax = x->cmaxi[c];
    q->neg = s < 0;
    q->toff = s > 0 ? B : 0;
    q->bstep = s;
    /* rising: (bc + 1) * B > cmax exactly at the block of cmax; falling: bc * B <= 0 */
    q->bend = s > 0 ? (bsh >= 0 ? q->cmax >> bsh : q->cmax / B) : 0;
    q->Tstep = (double)(s * B);
    q->src = NULL;
}

/* One ray: its axes set up, then the proven walk when every bound holds, else
** the evaluating one. */
static inline __attribute__((always_inline))
void count_ray_t(const dp_ctx *x, dp_thread *t, const dp_ray *r, int chip, const int tri,
                 const int umul)
{
    const int B = x->g.B;
    const int bsh = (B & (B - 1)) == 0 ? __builtin_ctz((unsigned)B) : -1;
    const double d = x->rs.d;
    const long k0 = r->k0, k1 = r->k1;
    const double K = (double)k1 + 2.0;
    dp_cax ax[3];
    int bc[3];
    bool proven = x->count_fast;
    for (int c = 0; c < 3; c++) {
        dp_cax *q = &ax[c];
        count_axis(x, r, c, q, umul);
        /* v = T at k = ((T - h) * sp - a) / (d * dir) */
        double inv = q->bstep ? 1.0 / (d * r->dir[c]) : 0.0;
        q->kb = x->sp[c] * inv;
        q->ka = -(r->a[c] + (tri ? 0.0 : 0.5 * x->sp[c])) * inv;
        q->ka1 = q->ka + 1.0;
        int i0 = count_index(q, count_v(q, d, k0, tri, umul));
        bc[c] = bsh >= 0 ? i0 >> bsh : i0 / B;
        proven &= count_bound(q, inv, x->ccon[c], K);
        if (x->opt.wide_exit_margins)
            q->del = 0.3;
    }
    if (proven)
        count_walk_t(x, t, ax, bc, k0, k1, chip, tri, umul, 1);
    else
        count_walk_t(x, t, ax, bc, k0, k1, chip, tri, umul, 0);
}

static void count_ray(const dp_ctx *x, dp_thread *t, const dp_ray *r, int chip)
{
    switch ((x->trilinear ? 2 : 0) + (x->umul ? 1 : 0)) {
    case 0: count_ray_t(x, t, r, chip, 0, 0); break;
    case 1: count_ray_t(x, t, r, chip, 0, 1); break;
    case 2: count_ray_t(x, t, r, chip, 1, 0); break;
    default: count_ray_t(x, t, r, chip, 1, 1); break;
    }
}

/* The rasterizer chip of pixel (px, py), as tile_chipmap: asked only for rays
** with samples. */
static inline int count_chip(const rfb_interleave *il, int px, int py)
{
    if (!il || !il->chip_of)
        return 0;
    int chip = il->chip_of(il->ctx, px, py);
    return chip < 0 ? 0 : chip >= il->nchips ? il->nchips - 1 : chip;
}

/* ---- counting orthographic views without setting up exact rays ----
** In an orthographic view every ray's direction is the same up to rounding, so
** instead of vx_ray_for_pixel's unprojection, normalisation and searches per
** pixel, the walk takes the exact origin a (three multiply-adds, the same
** operations as unproject2) and one direction dir0 for the frame, within eps_d
** of every ray's computed one. Each integer the count depends on (k0, k1, the
** first block, every block exit) is then proven from its estimate with that
** extra error in the bound (docs/datapath.md); where a proof fails the pixel
** falls back to its exact ray. With u = 2^-53 and |n0|, |n1| < 1 in the viewport:
**  - computed a and f (near and far points) are within 9u S_c of their real
**    values, S_c = |m_c| + |m_4+c| + |m_8+c| + |m_12+c|; so dv = f - a is within
**    e_c = 20u S_c of 2 m_8+c, and the ray's dir within 8 max(e)/len0 + 16u of
**    dir0 = m_8/|m_8| (len0 = 2|m_8|), eps_d;
**  - a crossing estimate (T - a) inv + 1 (inv = 1/(d dir0)) is within
**    (|T| + |a|) |inv| 1.01 eps_d/|dir0| of the exact ray's crossing + 1, plus
**    5u (|T| + |a|) |inv| + u |x| of rounding; the coordinate itself within
**    4u (|a| + K d |dir|) (4u (|a inv| + K) in k units);
**  - the first sample's v differs by at most K d eps_d / sp + 14u (P/sp + 1).
** Every margin is twice (or more) the sum of its terms, as c |a| + c'. A
** direction component too small for those bounds (a rotation by a multiple of
** 90 degrees leaves 1e-17 in inv_mvp) moves a ray by at most K d |dir_c|: a ray
** further than that from the faces and block edges of the axis behaves as one
** parallel to them (no crossing, one block), whatever its exact dir_c. */
typedef struct dp_ortho {
    double m0[3], m4[3], m8n[3], m12[3];   /* inv_mvp as unproject2 uses it */
    double w, rw;                   /* every pixel's w (within 2^-40 of 1) and 1/w */
    double ea;                      /* a = na rw is within ea |a| of na / w (0 when w is 1) */
    double dir0[3], inv[3], kb[3], bh[3];
    int    flat[3];                 /* 1: m_8+c == 0, every ray's dir[c] is exactly 0;
                                       2: so small that a ray moves at most qm[c] along c */
    double qm[3];                   /* flat 2: twice that movement (the margin) */
    double c1[3], c2[3];            /* the box crossings' margin: c1 |a| + c2, in k */
    double c4[3], c5[3];            /* block exits: c4 |a| + c5, in k */
    double c6[3], c7[3];            /* the first block: c6 |a| + c7, in v */
    double len_lo;                  /* every ray's length is above it */
    double bend[3];                 /* block coordinate of cmax */
    double *n0;                     /* per column of the drawn rectangle, as unproject2 */
} dp_ortho;

/* Set up x->orth for the frame, or leave it NULL (any condition of the model
** not met: perspective, a tiny direction component, huge or degenerate values). */
static void ortho_init(dp_ctx *x)
{
    const int *rect = x->rect;
    const vx_ray_setup *rs = &x->rs;
    const double *m = rs->inv_mvp;
    const double u = DP_U, d = rs->d, B = x->g.B;
    /* orthographic: w = m_15 for every pixel (unproject2 divides by it unless it is 1) */
    if (!x->count_fast || !rs->ok || m[3] != 0.0 || m[7] != 0.0 || m[11] != 0.0 ||
        !(fabs(m[15] - 1.0) < 0x1p-40) || (x->g.B & (x->g.B - 1)) != 0)
        return;
    dp_ortho *o = sim_calloc(1, sizeof *o);
    double *n0 = sim_malloc(sizeof *n0 * (size_t)(rect[2] - rect[0]));
    if (!o || !n0) {
        free(o);
        free(n0);
        return;                     /* the exact set-up: same counts, slower */
    }
    o->n0 = n0;
    for (int px = rect[0]; px < rect[2]; px++) {
        double wx = px + 0.5;
        n0[px - rect[0]] = 2.0 * (wx - rs->vp[0]) / rs->vp[2] - 1.0;
    }
    double S[3], emax = 0, n8 = 0;
    o->w = m[15];
    o->rw = 1.0 / m[15];
    o->ea = m[15] == 1.0 ? 0.0 : 4.0 * u;
    for (int c = 0; c < 3; c++) {
        o->m0[c] = m[c];
        o->m4[c] = m[4 + c];
        o->m8n[c] = m[8 + c] * -1.0;
        o->m12[c] = m[12 + c] * 1.0;
        S[c] = fabs(m[c]) + fabs(m[4 + c]) + fabs(m[8 + c]) + fabs(m[12 + c]);
        emax = fmax(emax, 24.0 * u * S[c]);    /* 20u S_c, and the divisions by w */
        n8 += m[8 + c] * m[8 + c];
    }
    double len0 = 2.0 * sqrt(n8);
    double epsd = 8.0 * emax / len0 + 16.0 * u;
    double K = len0 * (1.0 + 0x1p-20) / d + 8.0;
    bool ok = isfinite(len0) && len0 > 0 && isfinite(epsd) && K < 0x1p40 && 4.0 * emax < 0x1p-20 * len0;
    o->len_lo = len0 * (1.0 - 0x1p-20);
    for (int c = 0; c < 3 && ok; c++) {
        ok = S[c] < 0x1p500;
        o->flat[c] = m[8 + c] == 0.0;
        o->dir0[c] = o->flat[c] ? 0.0 : 2.0 * m[8 + c] / len0;
        o->bh[c] = rs->box_hi[c];
        ok = ok && rs->box_lo[c] == 0.0;    /* its faces are 0 and bh: not a thin (n = 1) axis */
        o->bend[c] = (double)(x->cmaxi[c] / x->g.B);
        double ad = fabs(o->dir0[c]);
        if (!o->flat[c] && ad <= 1e-6) {
            /* |dir_c| <= (2 |m_8+c| + e_c) / len_lo; the coordinate's rounding is in
            ** count_ortho_t's margin */
            o->flat[c] = 2;
            o->qm[c] = 2.02 * K * d * (2.0 * fabs(m[8 + c]) + 24.0 * u * S[c]) / o->len_lo;
            ok = ok && o->qm[c] < 1e-3;
        }
        if (o->flat[c])
            continue;
        ok = ok && epsd < 1e-3 * ad;
        o->inv[c] = 1.0 / (d * o->dir0[c]);
        o->kb[c] = x->sp[c] * o->inv[c];
        double ai = fabs(o->inv[c]), rel = 1.01 * epsd / ad, sp = x->sp[c], sr = x->sprec[c];
        double bh = fabs(o->bh[c]), Tsp = ((double)x->cmaxi[c] + 2.0 * B) * sp;
        o->c1[c] = 2.2 * ai * (rel + 9.1 * u + o->ea);
        o->c2[c] = 2.2 * (bh * ai * (rel + 5.0 * u) + 5.0 * u * K + 2.0 * u);
        /* count_bound's bound, plus the direction's share */
        o->c4[c] = 32.0 * u * ai + 2.2 * ai * (rel + o->ea);
        o->c5[c] = 16.0 * u * (ai * x->ccon[c] + 3.0 * K + 8.0) + 2.2 * (Tsp + sp) * ai * rel;
        o->c6[c] = 2.2 * (14.0 * u + o->ea) * sr;
        o->c7[c] = 2.2 * (14.0 * u * (K * d * 1.01 * sr + 1.0) + K * d * epsd * sr);
        ok = ok && isfinite(o->c1[c] + o->c2[c] + o->c4[c] + o->c5[c] + o->c6[c] + o->c7[c]);
    }
    if (ok) {
        x->orth = o;
    } else {
        free(o->n0);
        free(o);
    }
}

void dp_ortho_free(struct dp_ortho *o)
{
    if (o)
        free(o->n0);
    free(o);
}

/* floor(x) is proven to be the first integer past the crossing x estimates
** (x = crossing + 1) when x >= 1 and its fraction is further than del from an
** integer; *out gets it. */
static inline bool ortho_prove(double x, double del, double kcap, long *out)
{
    if (!(x >= 1.0 && x < kcap))
        return false;
    long m = (long)x;
    double f = x - (double)m;
    *out = m;
    return f > del && f < 1.0 - del;
}

/* Count pixel (px, py) of an orthographic view: na its unprojected near point,
** a = na / w within ea |a| (exact when w is 1). 1 when done (a ray without
** samples too), 0 when a proof failed before the walk (then the caller walks
** the exact ray). */
static inline __attribute__((always_inline))
int count_ortho_t(const dp_ctx *x, dp_thread *t, int px, int py, const double na[3],
                  const double a[3], const int tri, const int umul)
{
    const dp_ortho *o = x->orth;
    const int B = x->g.B;
    const double d = x->rs.d, kcap = 0x1p40;
    long k0 = 0, k1 = LONG_MAX;
    for (int c = 0; c < 3; c++) {
        double ac = a[c], bh = o->bh[c];
        if (o->flat[c] == 1) {
            ac = o->w == 1.0 ? na[c] : na[c] / o->w;       /* exact, as unproject2 */
            if (!(ac >= 0.0 && ac <= bh))
                return 1;           /* parallel to the faces, outside the slab */
            continue;
        }
        if (o->flat[c] == 2) {      /* inside the slab by more than the ray moves */
            double qm = o->qm[c] + 2.0 * (4.0 * DP_U + o->ea) * (fabs(ac) + bh + 1.0);
            if (!(ac > qm && ac < bh - qm))
                return 0;
            continue;
        }
        double del = o->c1[c] * fabs(ac) + o->c2[c];
        double x0 = -ac * o->inv[c] + 1.0, xh = (bh - ac) * o->inv[c] + 1.0;
        /* the first sample is the near point itself, so the face tests need the exact
        ** ray's a = na / w: na * rw can be an ulp off, on the other side of bh (the sign
        ** tests against 0 are safe: rounding keeps the sign) */
        double ae = o->w == 1.0 ? ac : na[c] / o->w;
        long lo, up;
        if (o->dir0[c] > 0) {       /* rising: in from 0, out past bh */
            if (ac >= 0.0) lo = 0;
            else if (!ortho_prove(x0, del, kcap, &lo)) return 0;
            if (ae > bh) return 1;
            if (!ortho_prove(xh, del, kcap, &up)) return 0;
        } else {                    /* falling: in from bh, out below 0 */
            if (ae <= bh) lo = 0;
            else if (!ortho_prove(xh, del, kcap, &lo)) return 0;
            if (ac < 0.0) return 1;
            if (!ortho_prove(x0, del, kcap, &up)) return 0;
        }
        up--;
        k0 = lo > k0 ? lo : k0;
        k1 = up < k1 ? up : k1;
    }
    if (k1 < k0)
        return 1;
    if (!((double)(k1 + 1) * d < o->len_lo))
        return 0;                   /* the ray may end inside the box */
    dp_cax ax[3];
    dp_src src = { &x->rs, px, py, ax, &t->ortho_refetched };
    int bc[3];
    for (int c = 0; c < 3; c++) {
        dp_cax *q = &ax[c];
        int s = o->flat[c] ? 0 : o->dir0[c] > 0 ? 1 : -1;
        q->a = o->flat[c] == 1 && o->w != 1.0 ? na[c] / o->w : a[c];
        q->dir = o->flat[c] ? 0.0 : o->dir0[c];
        q->sc = umul ? x->sprec[c] : x->sp[c];
        q->cmax = x->cmaxi[c];
        q->neg = s < 0;
        q->toff = s > 0 ? B : 0;
        q->bstep = s;
        q->bend = s > 0 ? x->cmaxi[c] / B : 0;
        q->Tstep = (double)(s * B);
        q->src = &src;
        double v = count_v(q, d, k0, tri, umul);
        if (o->flat[c] == 1) {      /* dir is exactly 0 in the exact ray too: v is exact */
            int i0 = count_index(q, v);
            bc[c] = i0 / B;
            continue;
        }
        if (o->flat[c] == 2) {      /* one block all along, if no edge jB is within reach */
            double r = (o->qm[c] + 2.0 * (4.0 * DP_U + o->ea) * (fabs(a[c]) + 1.0)) * x->sprec[c] * 1.01 +
                       32.0 * DP_U * (fabs(v) + 1.0);
            double lo = (v - r) * (1.0 / B), hi = (v + r) * (1.0 / B);
            if (!(hi < 0x1p30))
                return 0;
            long jl = lo < 1.0 ? 0 : (long)lo, jh = hi < 1.0 ? 0 : (long)hi;
            if (jl != jh)
                return 0;
            bc[c] = jl < (long)o->bend[c] ? (int)jl : (int)o->bend[c];
            continue;
        }
        /* the block of the first sample: it changes only at v = jB, j >= 1 */
        double mv = o->c6[c] * fabs(a[c]) + o->c7[c];
        if (v < (double)B - mv) {
            bc[c] = 0;
        } else {
            double tb = v * (1.0 / B);
            if (!(tb < 0x1p30))
                return 0;
            long j = (long)tb;
            double f = tb - (double)j;
            double mb = mv * (1.0 / B);
            if (!(f > mb && f < 1.0 - mb))
                return 0;
            bc[c] = j < (long)o->bend[c] ? (int)j : (int)o->bend[c];
        }
        q->kb = o->kb[c];
        q->ka = -(a[c] + (tri ? 0.0 : 0.5 * x->sp[c])) * o->inv[c];
        q->ka1 = q->ka + 1.0;
        q->del = o->c4[c] * fabs(a[c]) + o->c5[c];
        if (!(q->del < 0x1p-10))
            return 0;
        if (x->opt.wide_exit_margins)
            q->del = 0.3;
    }
    t->rays_hit++;
    t->ortho_rays++;
    count_walk_t(x, t, ax, bc, k0, k1, count_chip(x->opt.interleave, px, py), tri, umul, 1);
    return 1;
}

static int count_ortho(const dp_ctx *x, dp_thread *t, int px, int py, const double na[3],
                       const double a[3])
{
    switch ((x->trilinear ? 2 : 0) + (x->umul ? 1 : 0)) {
    case 0: return count_ortho_t(x, t, px, py, na, a, 0, 0);
    case 1: return count_ortho_t(x, t, px, py, na, a, 0, 1);
    case 2: return count_ortho_t(x, t, px, py, na, a, 1, 0);
    default: return count_ortho_t(x, t, px, py, na, a, 1, 1);
    }
}

/* Counting mode: rows of the tile handed out a few at a time; the counts are
** integer sums, so they do not depend on which thread took which row. */
#define DP_COUNT_ROWS 4

static void phase_count(dp_ctx *x, int tid)
{
    dp_thread *t = &x->thr[tid];
    const rfb_interleave *il = x->opt.interleave;
    const dp_ortho *o = x->orth;
    const int *rect = x->rect;
    const int nrows = rect[3] - rect[1];
    vx_ray row[DP_TILE];            /* a row's rays, DP_TILE at a time */
    for (;;) {
        int y0 = atomic_fetch_add_explicit(&x->chunk, DP_COUNT_ROWS, memory_order_relaxed);
        if (y0 >= nrows)
            break;
        int y1 = y0 + DP_COUNT_ROWS < nrows ? y0 + DP_COUNT_ROWS : nrows;
        for (int ty = y0; ty < y1; ty++) {
            int py = rect[1] + ty;
            double t1[3] = { 0, 0, 0 };
            if (o) {                /* as unproject2: s = m0 n0 + m4 n1 */
                double n1 = 2.0 * ((py + 0.5) - x->rs.vp[1]) / x->rs.vp[3] - 1.0;
                for (int c = 0; c < 3; c++)
                    t1[c] = o->m4[c] * n1;
            }
            for (int sx = rect[0]; sx < rect[2]; sx += DP_TILE) {
                int sw = rect[2] - sx < DP_TILE ? rect[2] - sx : DP_TILE;
                bool exact = !o;    /* row[] holds the exact rays */
                if (!o)
                    vx_rays_for_row(&x->rs, sx, sw, py, row);
                for (int i = 0; i < sw; i++) {
                    int px = sx + i;
                    if (o) {
                        double na[3], a[3];
                        const double n0 = o->n0[px - rect[0]];
                        for (int c = 0; c < 3; c++) {
                            na[c] = ((o->m0[c] * n0 + t1[c]) + o->m8n[c]) + o->m12[c];
                            a[c] = na[c] * o->rw;
                        }
                        if (count_ortho(x, t, px, py, na, a))
                            continue;
                        if (!exact) {   /* a proof failed: these exact rays, once */
                            vx_rays_for_row(&x->rs, sx, sw, py, row);
                            exact = true;
                        }
                    }
                    const vx_ray vr = row[i];
                    if (vr.k1 < vr.k0)
                        continue;
                    t->rays_hit++;
                    int chip = count_chip(il, px, py);
                    dp_ray r;
                    memcpy(r.a, vr.a, sizeof r.a);
                    memcpy(r.dir, vr.dir, sizeof r.dir);
                    r.k0 = vr.k0;
                    r.k1 = vr.k1;
                    count_ray(x, t, &r, chip);
                }
            }
        }
    }
}

struct dp_count_job {
    dp_ctx *x;
};

VXenum dp_count_begin(const vx_state *s, const vx_block_list *bl, const dp_options *opt,
                      dp_count_job **job, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (job)
        *job = NULL;
    if (!s || !bl || !job) {
        sim_errf(err, errlen, "volchip: NULL state, block list or job");
        return VX_INVALID_VALUE;
    }
    const dp_options *o = opt ? opt : &dp_default_options;
    if (!dp_options_valid(o, err, errlen))
        return VX_INVALID_VALUE;
    dp_count_job *j = sim_calloc(1, sizeof *j);
    dp_ctx *x = dp_ctx_alloc();
    if (!j || !x) {
        free(j);
        free(x);
        sim_errf(err, errlen, "volchip: out of memory");
        return VX_OUT_OF_MEMORY;
    }
    j->x = x;
    dp_precision_default(&x->p);
    x->render = false;
    VXenum e = dp_ctx_init(x, s, bl, o, err, errlen);
    if (e != VX_NO_ERROR) {
        dp_ctx_free(x);
        free(x);
        free(j);
        return e;
    }
    dp_draw_rect(s, x->rect);
    if (x->rs.ok && x->rect[0] < x->rect[2] && x->rect[1] < x->rect[3]) {
        /* rays are walked as they are set up: no per-pixel arrays */
        ortho_init(x);
        dp_pool_start(x);
        atomic_store_explicit(&x->chunk, 0, memory_order_relaxed);
        x->count_gen = dp_phase_begin(x, phase_count);
    } else {
        x->rect[2] = x->rect[0];    /* nothing to count */
    }
    *job = j;
    return VX_NO_ERROR;
}

VXenum dp_count_end(dp_count_job *job, dp_work *work, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!job)
        return VX_NO_ERROR;
    dp_ctx *x = job->x;
    if (x->rect[0] < x->rect[2])
        dp_phase_join(x, phase_count, x->count_gen);
    VXenum e = VX_NO_ERROR;
    if (work && !dp_work_reset(work, x->g.count, x->nchips)) {
        sim_errf(err, errlen, "volchip: out of memory for the work counts");
        e = VX_OUT_OF_MEMORY;
    } else if (work && !dp_collect_work(x, work, err, errlen)) {
        e = VX_INVALID_VALUE;
    }
    dp_ctx_free(x);
    free(x);
    free(job);
    return e;
}

VXenum dp_count_work(const vx_state *s, const vx_block_list *bl, const dp_options *opt,
                     dp_work *work, char *err, size_t errlen)
{
    if (!work) {
        if (err && errlen)
            sim_errf(err, errlen, "volchip: NULL state, block list or work record");
        return VX_INVALID_VALUE;
    }
    dp_count_job *j = NULL;
    VXenum e = dp_count_begin(s, bl, opt, &j, err, errlen);
    if (e != VX_NO_ERROR)
        return e;
    return dp_count_end(j, work, err, errlen);
}
