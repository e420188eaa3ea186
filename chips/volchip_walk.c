/*
** chips/volchip_walk.c -- a ray's walk through the blocks on the image path: its
** segments (the samples inside one block) and each axis's exit from a block,
** found from the plane equation and checked with the exact cell computation.
*/
#include "chips/volchip_ctx.h"

/* Cell (trilinear) or voxel (nearest) index of sample k along axis c, exactly as
** the interpolation stage computes it (docs/pipeline.md step 6). */
static inline int cell_index(const dp_ctx *x, const dp_ray *r, int c, long k)
{
    double t = (double)k * x->rs.d;
    double u = (r->a[c] + t * r->dir[c]) / x->sp[c];
    int i;
    if (x->trilinear)
        i = u >= 0 ? (int)u : 0;
    else
        i = u + 0.5 >= 0 ? (int)(u + 0.5) : 0;
    return i > x->cmaxi[c] ? x->cmaxi[c] : i;
}

/* Sample k of the ray leaves the block along axis c (given the motion sign m). */
static inline bool axis_out(const dp_ctx *x, const dp_ray *r, int c, long k, int m, int blo, int bhi)
{
    int i = cell_index(x, r, c, k);
    return m > 0 ? i > bhi : i < blo;
}

/* First k after kcur (walk direction step) up to kend where the ray leaves the
** block [blo, bhi] along axis c; kend + step if it never does. The predicate is
** monotone along the walk (coordinates are monotone in k), so an estimate from
** the plane equation plus exact checks gives the true answer. */
static long axis_exit(const dp_ctx *x, const dp_ray *r, int c, long kcur, long kend, int blo, int bhi)
{
    int step = x->step;
    long never = kend + step;
    if (r->dir[c] == 0.0 || kcur == kend)
        return never;
    int m = (r->dir[c] > 0 ? 1 : -1) * step;
    if (m > 0 && bhi >= x->cmaxi[c])
        return never;
    if (m < 0 && blo <= 0)
        return never;
    long N = step > 0 ? kend - kcur : kcur - kend;      /* candidates s = 1..N */
    /* boundary in u, then in k */
    double ub;
    if (x->trilinear)
        ub = m > 0 ? bhi + 1.0 : (double)blo;
    else
        ub = m > 0 ? bhi + 0.5 : blo - 0.5;
    double kst = (ub * x->sp[c] - r->a[c]) / (x->rs.d * r->dir[c]);
    double sd = step > 0 ? kst - (double)kcur : (double)kcur - kst;
    long se;
    if (!(sd >= 1.0))
        se = 1;
    else if (sd >= (double)N)
        se = N;
    else
        se = (long)sd;
    /* answer: smallest s in [1, N] with out(kcur + step*s), N+1 if none */
    long lo = 1, hi = N + 1;       /* answer in [lo, hi] */
    if (axis_out(x, r, c, kcur + step * se, m, blo, bhi)) {
        hi = se;
        if (se == 1 || !axis_out(x, r, c, kcur + step * (se - 1), m, blo, bhi))
            return kcur + step * se;
        hi = se - 1;
    } else {
        lo = se + 1;
        if (se + 1 <= N && axis_out(x, r, c, kcur + step * (se + 1), m, blo, bhi))
            return kcur + step * (se + 1);
        lo = se + 2;
    }
    while (lo < hi) {
        long mid = lo + (hi - lo) / 2;
        if (axis_out(x, r, c, kcur + step * mid, m, blo, bhi))
            hi = mid;
        else
            lo = mid + 1;
    }
    if (lo > N)
        return never;
    return kcur + step * lo;
}

static inline long walk_end(const dp_ctx *x, const dp_ray *r)
{
    return x->step > 0 ? r->k1 : r->k0;
}

static void block_range(const dp_ctx *x, int c, int bcoord, int *blo, int *bhi)
{
    int B = x->g.B;
    *blo = bcoord * B;
    int h = bcoord * B + B - 1;
    *bhi = h > x->cmaxi[c] ? x->cmaxi[c] : h;
}

/* Enter the block holding sample w->kcur: its coordinates and every axis's exit. */
static void walk_enter(const dp_ctx *x, const dp_ray *r, dp_walk *w, const bool recompute[3])
{
    long kend = walk_end(x, r);
    for (int c = 0; c < 3; c++) {
        if (!recompute[c])
            continue;
        w->bc[c] = cell_index(x, r, c, w->kcur) / x->g.B;
        int blo, bhi;
        block_range(x, c, w->bc[c], &blo, &bhi);
        w->xk[c] = axis_exit(x, r, c, w->kcur, kend, blo, bhi);
    }
}

void dp_walk_start(const dp_ctx *x, const dp_ray *r, dp_walk *w)
{
    static const bool all[3] = { true, true, true };
    w->kcur = x->step > 0 ? r->k0 : r->k1;
    walk_enter(x, r, w, all);
}

/* The current segment's end (exclusive, walk order). */
long dp_walk_exit(const dp_ctx *x, const dp_walk *w)
{
    long e = w->xk[0];
    for (int c = 1; c < 3; c++)
        if (x->step > 0 ? w->xk[c] < e : w->xk[c] > e)
            e = w->xk[c];
    return e;
}

/* Move past the segment ending at kexit; false when the ray is finished. */
bool dp_walk_advance(const dp_ctx *x, const dp_ray *r, dp_walk *w, long kexit)
{
    long kend = walk_end(x, r);
    if (x->step > 0 ? kexit > kend : kexit < kend)
        return false;
    bool re[3];
    for (int c = 0; c < 3; c++)
        re[c] = w->xk[c] == kexit;
    w->kcur = kexit;
    walk_enter(x, r, w, re);
    return true;
}
