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

/* Unproject window point (wx, wy) at normalised depth zn (-1 near, +1 far). */
static bool unproject(const vx_ray_setup *rs, double wx, double wy, double zn, double out[3])
{
    double ndc[4], obj[4];
    ndc[0] = 2.0 * (wx - rs->vp[0]) / rs->vp[2] - 1.0;
    ndc[1] = 2.0 * (wy - rs->vp[1]) / rs->vp[3] - 1.0;
    ndc[2] = zn;
    ndc[3] = 1.0;
    vx_mat_apply(rs->inv_mvp, ndc, obj);
    if (obj[3] == 0 || !isfinite(obj[3]))
        return false;
    for (int c = 0; c < 3; c++) {
        out[c] = obj[c] / obj[3];
        if (!isfinite(out[c]))
            return false;
    }
    return true;
}

/* Smallest k in [lo, hi] with pred(k) true, for pred false...false true...true
** on that interval; hi + 1 when it is false everywhere. */
typedef struct ray_pred {
    const vx_ray_setup *rs;
    const vx_ray       *r;
    int                 kind;   /* 0: k*d > len; 1: coord c >= 0; 2: coord c > hi; 3: coord c <= hi; 4: coord c < 0 */
    int                 c;
    double              len;
} ray_pred;

static bool pred_eval(const ray_pred *p, long k)
{
    switch (p->kind) {
    case 0: return (double)k * p->rs->d > p->len;
    case 1: return ray_coord(p->rs, p->r, k, p->c) >= 0.0;
    case 2: return ray_coord(p->rs, p->r, k, p->c) > p->rs->box_hi[p->c];
    case 3: return ray_coord(p->rs, p->r, k, p->c) <= p->rs->box_hi[p->c];
    default: return ray_coord(p->rs, p->r, k, p->c) < 0.0;
    }
}

static long first_true(const ray_pred *p, long lo, long hi)
{
    long a = lo, b = hi + 1;        /* answer in [a, b] */
    while (a < b) {
        long m = a + (b - a) / 2;
        if (pred_eval(p, m))
            b = m;
        else
            a = m + 1;
    }
    return a;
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
    if (!unproject(rs, wx, wy, -1.0, out->a) || !unproject(rs, wx, wy, 1.0, f))
        return;
    double dv[3] = { f[0] - out->a[0], f[1] - out->a[1], f[2] - out->a[2] };
    double len = vx_len3(dv);
    if (!(len > 0) || !isfinite(len))
        return;
    for (int c = 0; c < 3; c++)
        out->dir[c] = dv[c] / len;
    if (len / rs->d > VX_RAYS_MAX_SAMPLES)
        return;

    /* kmax: the last k with k*d <= |F-A|. */
    ray_pred p = { rs, out, 0, 0, len };
    long hi = (long)floor(len / rs->d) + 2;
    long kmax = first_true(&p, 0, hi) - 1;
    long k0 = 0, k1 = kmax;
    for (int c = 0; c < 3 && k0 <= k1; c++) {
        p.c = c;
        if (out->dir[c] > 0) {          /* coordinate rises with k */
            p.kind = 1;
            long lo = first_true(&p, 0, kmax);
            p.kind = 2;
            long up = first_true(&p, 0, kmax) - 1;
            if (lo > k0) k0 = lo;
            if (up < k1) k1 = up;
        } else if (out->dir[c] < 0) {   /* coordinate falls with k */
            p.kind = 3;
            long lo = first_true(&p, 0, kmax);
            p.kind = 4;
            long up = first_true(&p, 0, kmax) - 1;
            if (lo > k0) k0 = lo;
            if (up < k1) k1 = up;
        } else if (!(out->a[c] >= 0.0 && out->a[c] <= rs->box_hi[c])) {
            k1 = k0 - 1;
        }
    }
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
