/*
** api/vx_rays.c -- the one definition of where a volume draw samples
** (docs/pipeline.md, "Sampling"). Every machine calls this code, so every
** machine samples bit-identical points.
**
** The sample set of a ray is defined by predicates on the computed points
** S_k = a + (k*d)*dir, not by a closed-form intersection: each coordinate of
** S_k is monotone in k (floating-point +, * are monotone), so "coordinate i
** of S_k lies in [0, hi_i]" holds on an interval of k that a binary search
** finds exactly. The k range is then precisely the set the header promises,
** including samples that lie exactly on a face of the box.
*/
#include <math.h>
#include <string.h>
#include "api/vx_rays.h"
#include "api/vx_math.h"

/* Rays longer than this many samples are treated as missing: beyond it k*d is
** no longer exact in double and a draw could not finish anyway. */
#define VX_RAYS_MAX_SAMPLES 1099511627776.0     /* 2^40 */

void vx_rays_init(vx_ray_setup *rs, const vx_state *s)
{
    memset(rs, 0, sizeof *rs);
    rs->ok = false;
    vx_mat_mul(rs->mvp, s->projection, s->modelview);
    for (int c = 0; c < 4; c++)
        rs->vp[c] = s->viewport[c];
    rs->dr[0] = s->depth_range[0];
    rs->dr[1] = s->depth_range[1];
    rs->box_hi[0] = (s->nx - 1) * s->spacing[0];
    rs->box_hi[1] = (s->ny - 1) * s->spacing[1];
    rs->box_hi[2] = (s->nz - 1) * s->spacing[2];
    rs->d = s->sample_distance;
    if (s->nx <= 0 || s->ny <= 0 || s->nz <= 0)
        return;
    if (!(rs->d > 0) || !isfinite(rs->d) || s->viewport[2] <= 0 || s->viewport[3] <= 0)
        return;
    if (!vx_mat_invert(rs->inv_mvp, rs->mvp))
        return;
    for (int c = 0; c < 16; c++)
        if (!isfinite(rs->inv_mvp[c]))
            return;
    rs->ok = true;
}

/* Coordinate c of S_k; vx_ray_sample and the range search both use exactly this. */
static double ray_coord(const vx_ray_setup *rs, const vx_ray *r, long k, int c)
{
    double t = (double)k * rs->d;
    return r->a[c] + t * r->dir[c];
}

/* Row r of inv_mvp applied to (n0, n1, zn, 1), in vx_mat_apply's order of
** operations; s01 = m[r]*n0 + m[4+r]*n1 is shared by the near and far points. */
static inline double unproj_row(const double *m, int r, double s01, double zn)
{
    return s01 + m[8 + r] * zn + m[12 + r] * 1.0;
}

/* Unproject window point (wx, wy) at normalised depth -1 (near, A) and +1 (far, F). */
static bool unproject2(const vx_ray_setup *rs, double wx, double wy, double a[3], double f[3])
{
    const double *m = rs->inv_mvp;
    double n0 = 2.0 * (wx - rs->vp[0]) / rs->vp[2] - 1.0;
    double n1 = 2.0 * (wy - rs->vp[1]) / rs->vp[3] - 1.0;
    double s[4], na[4], nf[4];
    for (int r = 0; r < 4; r++) {
        s[r] = m[r] * n0 + m[4 + r] * n1;
        na[r] = unproj_row(m, r, s[r], -1.0);
        nf[r] = unproj_row(m, r, s[r], 1.0);
    }
    /* x / 1.0 == x exactly: orthographic views skip the divisions. */
    if (na[3] == 0 || !isfinite(na[3]))
        return false;
    for (int c = 0; c < 3; c++) {
        a[c] = na[3] == 1.0 ? na[c] : na[c] / na[3];
        if (!isfinite(a[c]))
            return false;
    }
    if (nf[3] == 0 || !isfinite(nf[3]))
        return false;
    for (int c = 0; c < 3; c++) {
        f[c] = nf[3] == 1.0 ? nf[c] : nf[c] / nf[3];
        if (!isfinite(f[c]))
            return false;
    }
    return true;
}

/* The predicates of the k range; each is monotone in k, false...false true...true. */
enum { RP_PAST_LEN, RP_GE0, RP_GTHI, RP_LEHI, RP_LT0 };

static inline __attribute__((always_inline))
bool pred_eval(const vx_ray_setup *rs, const vx_ray *r, int kind, int c, double len, long k)
{
    switch (kind) {
    case RP_PAST_LEN: return (double)k * rs->d > len;
    case RP_GE0:      return ray_coord(rs, r, k, c) >= 0.0;
    case RP_GTHI:     return ray_coord(rs, r, k, c) > rs->box_hi[c];
    case RP_LEHI:     return ray_coord(rs, r, k, c) <= rs->box_hi[c];
    default:          return ray_coord(rs, r, k, c) < 0.0;
    }
}

/* Smallest k in [lo, hi] with the predicate true, hi + 1 when it is false
** everywhere: exactly what a bisection of [lo, hi] returns for a monotone
** predicate, found from the estimate e by galloping outward and bisecting. */
static long first_true_slow(const vx_ray_setup *rs, const vx_ray *r, int kind, int c, double len,
                            long lo, long hi, double g)
{
    long e;
    if (!(g >= (double)lo))
        e = lo;
    else if (g >= (double)hi + 1.0)
        e = hi + 1;
    else
        e = (long)g;
    long a, b;                          /* answer in [a, b] */
    if (e <= hi && pred_eval(rs, r, kind, c, len, e)) {
        b = e;                          /* gallop down to a false point or below lo */
        long stepd = 1;
        for (;;) {
            long m = e - stepd;
            if (m < lo) {
                a = lo;
                break;
            }
            if (!pred_eval(rs, r, kind, c, len, m)) {
                a = m + 1;
                break;
            }
            b = m;
            stepd *= 2;
        }
    } else {
        a = e + 1;                      /* gallop up to a true point or past hi */
        long stepu = 1;
        for (;;) {
            long m = e + stepu;
            if (m > hi) {
                b = hi + 1;
                break;
            }
            if (pred_eval(rs, r, kind, c, len, m)) {
                b = m;
                break;
            }
            a = m + 1;
            stepu *= 2;
        }
    }
    while (a < b) {
        long m = a + (b - a) / 2;
        if (pred_eval(rs, r, kind, c, len, m))
            b = m;
        else
            a = m + 1;
    }
    return a;
}

/* first_true_slow's answer; g (any value, NaN included) estimates it. The common
** case costs two evaluations: the estimate is the answer when the predicate is
** true there and false just before. */
static inline __attribute__((always_inline))
long first_true(const vx_ray_setup *rs, const vx_ray *r, int kind, int c, double len,
                long lo, long hi, double g)
{
    if (g >= (double)lo + 1.0 && g < (double)hi + 1.0) {
        long e = (long)g;
        bool now = pred_eval(rs, r, kind, c, len, e), before = pred_eval(rs, r, kind, c, len, e - 1);
        if (now && !before)
            return e;
    }
    return first_true_slow(rs, r, kind, c, len, lo, hi, g);
}

void vx_ray_for_pixel(const vx_ray_setup *rs, int px, int py, vx_ray *out)
{
    double f[3];
    memset(out, 0, sizeof *out);
    out->k0 = 0;
    out->k1 = -1;
    if (!rs->ok)
        return;
    double wx = px + 0.5, wy = py + 0.5;
    if (!unproject2(rs, wx, wy, out->a, f))
        return;
    double dv[3] = { f[0] - out->a[0], f[1] - out->a[1], f[2] - out->a[2] };
    /* for the estimates below: 1 / (d * dir) = len * rdv, off the sqrt's path */
    double rdv[3] = { 1.0 / (rs->d * dv[0]), 1.0 / (rs->d * dv[1]), 1.0 / (rs->d * dv[2]) };
    double len = sqrt(dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]);     /* vx_len3 */
    if (!(len > 0) || !isfinite(len))
        return;
    for (int c = 0; c < 3; c++)
        out->dir[c] = dv[c] / len;
    if (len / rs->d > VX_RAYS_MAX_SAMPLES)
        return;

    /* kmax: the last k with k*d <= |F-A|. The box searches run over [0, hi] with
    ** hi >= kmax; restricted to [0, kmax] a first-true index L becomes
    ** min(L, kmax + 1), so kmax is needed only when it limits k1. */
    double kl = len / rs->d;            /* > 0: truncation is floor */
    long hi = (long)kl + 2;
    long k0 = 0, k1 = hi;
    for (int c = 0; c < 3; c++) {       /* no early exit: the axes run in parallel */
        double dc = out->dir[c], ac = out->a[c], bh = rs->box_hi[c];
        /* estimates of the crossings x (the first k at or past x, truncated x + 1);
        ** only their accuracy, not their value, matters */
        double inv = len * rdv[c];
        double x0 = -ac * inv + 1.0, xh = (bh - ac) * inv + 1.0;
        long lo, up;
        if (dc > 0) {                   /* coordinate rises with k */
            lo = first_true(rs, out, RP_GE0, c, len, 0, hi, x0);
            up = first_true(rs, out, RP_GTHI, c, len, 0, hi, xh) - 1;
        } else if (dc < 0) {            /* coordinate falls with k */
            lo = first_true(rs, out, RP_LEHI, c, len, 0, hi, xh);
            up = first_true(rs, out, RP_LT0, c, len, 0, hi, x0) - 1;
        } else {
            if (!(ac >= 0.0 && ac <= bh))
                k1 = k0 - 1;
            continue;
        }
        if (lo > k0) k0 = lo;
        if (up < k1) k1 = up;
    }
    if (k1 >= k0 && (double)k1 * rs->d > len)
        k1 = first_true(rs, out, RP_PAST_LEN, 0, len, 0, hi, kl + 1.0) - 1;
    if (k1 < k0) {
        out->k0 = 0;
        out->k1 = -1;
        return;
    }
    out->k0 = k0;
    out->k1 = k1;
}

void vx_ray_sample(const vx_ray_setup *rs, const vx_ray *r, long k, double p[3], double *zwin)
{
    double obj[4], clip[4];
    for (int c = 0; c < 3; c++) {
        p[c] = ray_coord(rs, r, k, c);
        obj[c] = p[c];
    }
    obj[3] = 1.0;
    vx_mat_apply(rs->mvp, obj, clip);
    double zn = clip[2] / clip[3];
    *zwin = (rs->dr[1] - rs->dr[0]) * 0.5 * zn + (rs->dr[0] + rs->dr[1]) * 0.5;
}

/* ---- two pixels at a time ----
** vx_rays_for_row runs vx_ray_for_pixel's common case on SSE2 lane pairs: the
** same IEEE operations in the same order (no contraction under -std=c11), so
** every lane it accepts is bit-identical. A lane that leaves the common case
** (a failed unprojection, an estimate that does not prove its crossing, which
** first_true would search for, a ray ending inside the box) is redone by
** vx_ray_for_pixel. */
#if defined(__SSE2__)
#include <emmintrin.h>

typedef struct vx_row_consts {
    __m128d t1[4];                  /* m[4+r] * n1 of the row */
    __m128d m0[4], m8n[4], m8[4], m12[4];
    __m128d vp0, vp2, d, bh[3], nbh[3];
} vx_row_consts;

/* Is every lane of x finite: x - x is 0 exactly then, NaN otherwise. */
static inline __m128d finite2(__m128d x)
{
    return _mm_cmpeq_pd(_mm_sub_pd(x, x), _mm_setzero_pd());
}

/* Rays of pixels px and px + 1 into o[0], o[1] (both written); returns the lanes
** that are right (bit 0, bit 1), the others are for vx_ray_for_pixel to redo. */
static int rays2(const vx_row_consts *rc, int px, vx_ray *o)
{
    const __m128d one = _mm_set1_pd(1.0), zero = _mm_setzero_pd(), sign = _mm_set1_pd(-0.0);
    __m128d wx = _mm_set_pd((double)(px + 1) + 0.5, (double)px + 0.5);
    __m128d n0 = _mm_sub_pd(_mm_div_pd(_mm_mul_pd(_mm_set1_pd(2.0), _mm_sub_pd(wx, rc->vp0)), rc->vp2),
                            one);
    __m128d na[4], nf[4];
    for (int r = 0; r < 4; r++) {
        __m128d s = _mm_add_pd(_mm_mul_pd(rc->m0[r], n0), rc->t1[r]);
        na[r] = _mm_add_pd(_mm_add_pd(s, rc->m8n[r]), rc->m12[r]);
        nf[r] = _mm_add_pd(_mm_add_pd(s, rc->m8[r]), rc->m12[r]);
    }
    __m128d a[3], dv[3];
    __m128d ok;
    if (_mm_movemask_pd(_mm_and_pd(_mm_cmpeq_pd(na[3], one), _mm_cmpeq_pd(nf[3], one))) == 3) {
        for (int c = 0; c < 3; c++) {
            a[c] = na[c];
            dv[c] = _mm_sub_pd(nf[c], na[c]);
        }
        /* a finite sum has finite terms (an overflow only sends a lane to the redo) */
        ok = _mm_and_pd(finite2(_mm_add_pd(_mm_add_pd(na[0], na[1]), na[2])),
                        finite2(_mm_add_pd(_mm_add_pd(nf[0], nf[1]), nf[2])));
    } else {                        /* x / 1.0 == x: lanes with w = 1 agree with the skip */
        ok = _mm_and_pd(_mm_cmpneq_pd(na[3], zero), _mm_cmpneq_pd(nf[3], zero));
        ok = _mm_and_pd(ok, _mm_and_pd(finite2(na[3]), finite2(nf[3])));
        for (int c = 0; c < 3; c++) {
            a[c] = _mm_div_pd(na[c], na[3]);
            __m128d f = _mm_div_pd(nf[c], nf[3]);
            ok = _mm_and_pd(ok, _mm_and_pd(finite2(a[c]), finite2(f)));
            dv[c] = _mm_sub_pd(f, a[c]);
        }
    }
    __m128d len = _mm_sqrt_pd(_mm_add_pd(_mm_add_pd(_mm_mul_pd(dv[0], dv[0]), _mm_mul_pd(dv[1], dv[1])),
                                         _mm_mul_pd(dv[2], dv[2])));
    ok = _mm_and_pd(ok, _mm_and_pd(_mm_cmpgt_pd(len, zero), finite2(len)));
    __m128d dir[3];
    for (int c = 0; c < 3; c++)
        dir[c] = _mm_div_pd(dv[c], len);
    __m128d kl = _mm_div_pd(len, rc->d);
    /* kl < 2^30 keeps every k of the lane in int32 (and below the 2^40 cap) */
    ok = _mm_and_pd(ok, _mm_cmplt_pd(kl, _mm_set1_pd(1073741824.0)));
    __m128d hid = _mm_add_pd(_mm_cvtepi32_pd(_mm_cvttpd_epi32(_mm_and_pd(kl, ok))), _mm_set1_pd(2.0));
    __m128d hip1 = _mm_add_pd(hid, one), hip2 = _mm_add_pd(hip1, one);
    /* estimates only (any value is safe, accuracy decides the hit rate): the three
    ** 1 / (d * dir_c) = len / (d * dv_c) from one division */
    __m128d p0 = _mm_mul_pd(rc->d, dv[0]), p1 = _mm_mul_pd(rc->d, dv[1]), p2 = _mm_mul_pd(rc->d, dv[2]);
    /* a zero term (a ray parallel to a face) would spoil the other two */
    p0 = _mm_or_pd(p0, _mm_and_pd(_mm_cmpeq_pd(p0, zero), one));
    p1 = _mm_or_pd(p1, _mm_and_pd(_mm_cmpeq_pd(p1, zero), one));
    p2 = _mm_or_pd(p2, _mm_and_pd(_mm_cmpeq_pd(p2, zero), one));
    __m128d p01 = _mm_mul_pd(p0, p1);
    __m128d q = _mm_div_pd(len, _mm_mul_pd(p01, p2));
    __m128d inv[3] = { _mm_mul_pd(q, _mm_mul_pd(p1, p2)), _mm_mul_pd(q, _mm_mul_pd(p0, p2)),
                       _mm_mul_pd(q, p01) };
    __m128d k0 = zero, k1 = hid, out = zero;
    for (int c = 0; c < 3; c++) {
        __m128d pos = _mm_cmpgt_pd(dir[c], zero), neg = _mm_cmplt_pd(dir[c], zero);
        /* parallel to the faces of axis c (dir is not NaN here): the ray misses
        ** unless the coordinate lies in [0, hi]; the searches do not apply */
        __m128d flat = _mm_cmpeq_pd(dir[c], zero);
        out = _mm_or_pd(out, _mm_andnot_pd(_mm_and_pd(_mm_cmpge_pd(a[c], zero),
                                                      _mm_cmple_pd(a[c], rc->bh[c])), flat));
        __m128d x0 = _mm_add_pd(_mm_mul_pd(_mm_sub_pd(zero, a[c]), inv[c]), one);
        __m128d xh = _mm_add_pd(_mm_mul_pd(_mm_sub_pd(rc->bh[c], a[c]), inv[c]), one);
        /* Falling lanes negate the coordinate (exact), so both directions test
        ** alike: lo is the first k with s >= blo (coord >= 0, or -coord >= -hi),
        ** up the first with s > bup (coord > hi, or -coord > 0). */
        __m128d flip = _mm_and_pd(neg, sign);
        __m128d blo = _mm_and_pd(neg, rc->nbh[c]), bup = _mm_and_pd(pos, rc->bh[c]);
        __m128d g[2] = { _mm_or_pd(_mm_and_pd(pos, x0), _mm_andnot_pd(pos, xh)),
                         _mm_or_pd(_mm_and_pd(pos, xh), _mm_andnot_pd(pos, x0)) };
        __m128d ed[2];
        for (int w = 0; w < 2; w++) {
            /* first_true over [0, hi] from estimate g, its answers that need no search:
            ** g in [1, hi + 1): e = (long)g when pred(e) and not pred(e - 1);
            ** g below 1 (or NaN): 0 when pred(0); g >= hi + 1: hi + 2, unevaluated */
            __m128d inr = _mm_and_pd(_mm_cmpge_pd(g[w], one), _mm_cmplt_pd(g[w], hip1));
            __m128d high = _mm_cmpge_pd(g[w], hip1);
            __m128d et = _mm_cvtepi32_pd(_mm_cvttpd_epi32(_mm_and_pd(g[w], inr)));
            __m128d e = _mm_or_pd(_mm_and_pd(inr, et), _mm_and_pd(high, hip2));
            __m128d em = _mm_sub_pd(e, one);
            __m128d ce = _mm_xor_pd(_mm_add_pd(a[c], _mm_mul_pd(_mm_mul_pd(e, rc->d), dir[c])), flip);
            __m128d cm = _mm_xor_pd(_mm_add_pd(a[c], _mm_mul_pd(_mm_mul_pd(em, rc->d), dir[c])), flip);
            __m128d now, before;
            if (w == 0) {
                now = _mm_cmpge_pd(ce, blo);
                before = _mm_cmpge_pd(cm, blo);
            } else {
                now = _mm_cmpgt_pd(ce, bup);
                before = _mm_cmpgt_pd(cm, bup);
            }
            ok = _mm_and_pd(ok, _mm_or_pd(_mm_or_pd(flat, high),
                                          _mm_andnot_pd(_mm_and_pd(inr, before), now)));
            ed[w] = _mm_andnot_pd(flat, e);     /* flat: lo 0, no bound on k0 */
        }
        k0 = _mm_max_pd(k0, ed[0]);
        k1 = _mm_min_pd(k1, _mm_or_pd(_mm_andnot_pd(flat, _mm_sub_pd(ed[1], one)),
                                      _mm_and_pd(flat, hid)));
    }
    /* a ray ending inside the box needs the k*d <= len search: redone */
    __m128d hit = _mm_andnot_pd(out, _mm_cmpge_pd(k1, k0));
    ok = _mm_andnot_pd(_mm_and_pd(hit, _mm_cmpgt_pd(_mm_mul_pd(k1, rc->d), len)), ok);
    k0 = _mm_and_pd(hit, k0);
    k1 = _mm_or_pd(_mm_and_pd(hit, k1), _mm_andnot_pd(hit, _mm_set1_pd(-1.0)));
    for (int c = 0; c < 3; c++) {
        _mm_storel_pd(&o[0].a[c], a[c]);
        _mm_storeh_pd(&o[1].a[c], a[c]);
        _mm_storel_pd(&o[0].dir[c], dir[c]);
        _mm_storeh_pd(&o[1].dir[c], dir[c]);
    }
    o[0].k0 = _mm_cvttsd_si64(k0);
    o[0].k1 = _mm_cvttsd_si64(k1);
    o[1].k0 = _mm_cvttsd_si64(_mm_unpackhi_pd(k0, k0));
    o[1].k1 = _mm_cvttsd_si64(_mm_unpackhi_pd(k1, k1));
    return _mm_movemask_pd(ok);
}


void vx_rays_for_row(const vx_ray_setup *rs, int px0, int npx, int py, vx_ray *out)
{
    int i = 0;
    if (rs->ok) {
        const double *m = rs->inv_mvp;
        vx_row_consts rc;
        double wy = py + 0.5;
        double n1 = 2.0 * (wy - rs->vp[1]) / rs->vp[3] - 1.0;     /* as unproject2 */
        for (int r = 0; r < 4; r++) {
            rc.t1[r] = _mm_set1_pd(m[4 + r] * n1);
            rc.m0[r] = _mm_set1_pd(m[r]);
            rc.m8n[r] = _mm_set1_pd(m[8 + r] * -1.0);
            rc.m8[r] = _mm_set1_pd(m[8 + r] * 1.0);
            rc.m12[r] = _mm_set1_pd(m[12 + r] * 1.0);
        }
        rc.vp0 = _mm_set1_pd(rs->vp[0]);
        rc.vp2 = _mm_set1_pd(rs->vp[2]);
        rc.d = _mm_set1_pd(rs->d);
        for (int c = 0; c < 3; c++) {
            rc.bh[c] = _mm_set1_pd(rs->box_hi[c]);
            rc.nbh[c] = _mm_set1_pd(-rs->box_hi[c]);
        }
        for (; i + 1 < npx; i += 2) {
            int done = rays2(&rc, px0 + i, out + i);
            if (!(done & 1))
                vx_ray_for_pixel(rs, px0 + i, py, out + i);
            if (!(done & 2))
                vx_ray_for_pixel(rs, px0 + i + 1, py, out + i + 1);
        }
    }
    for (; i < npx; i++)
        vx_ray_for_pixel(rs, px0 + i, py, out + i);
}
#else
void vx_rays_for_row(const vx_ray_setup *rs, int px0, int npx, int py, vx_ray *out)
{
    for (int i = 0; i < npx; i++)
        vx_ray_for_pixel(rs, px0 + i, py, out + i);
}
#endif
