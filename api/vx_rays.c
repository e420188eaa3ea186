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
