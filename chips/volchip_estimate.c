/*
** chips/volchip_estimate.c -- the volume chip's work per block in closed form
** (run.fidelity=block; docs/fidelity.md, "block"): the same dp_work that
** dp_count_work fills by walking every ray, estimated from each block's
** footprint and the sampling geometry instead.
**
** The samples of a draw are the points S(x, y, k) = A(x, y) + k d D(x, y) for
** pixel centres (x, y) and integers k (api/vx_rays.h). A block owns the samples
** whose cell lies in it: a box R in object space. The lattice (x, y, k) maps to
** object space with Jacobian J, so R holds about vol(R inside the view) / |det J|
** samples: exact in the mean for an orthographic view (J is constant), J taken at
** the block's visible centre for a perspective one. Fragments follow the samples
** (rasterizer path, split evenly over the interleaved chips) or the rays that
** leave the volume through the block (accumulation path). Cost: a few dozen
** projections per block, none per ray.
*/
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "api/vx_blocks.h"
#include "api/vx_math.h"
#include "api/vx_rays.h"
#include "chips/volchip_ctx.h"
#include "chips/volchip_datapath.h"
#include "sim/alloc.h"
#include "sim/error.h"

/* Points per axis of the grid that measures a block the view cuts. */
#define EST_GRID 6

typedef struct est_view {
    double mvp[16], inv[16];
    double vp[4];
    double rect[4];             /* x0, y0, x1, y1: the window region the drawn pixels own */
    double d;
} est_view;

/* Window coordinates (x, y, ndc z) of object point p; false behind the eye. */
static bool project(const est_view *v, const double p[3], double w[3])
{
    double in[4] = { p[0], p[1], p[2], 1.0 }, c[4];
    vx_mat_apply(v->mvp, in, c);
    if (!(c[3] > 0))
        return false;
    w[0] = v->vp[0] + (c[0] / c[3] + 1.0) * 0.5 * v->vp[2];
    w[1] = v->vp[1] + (c[1] / c[3] + 1.0) * 0.5 * v->vp[3];
    w[2] = c[2] / c[3];
    return true;
}

static bool inside(const est_view *v, const double p[3])
{
    double w[3];
    return project(v, p, w) && w[0] >= v->rect[0] && w[0] <= v->rect[2] && w[1] >= v->rect[1] &&
           w[1] <= v->rect[3] && w[2] >= -1.0 && w[2] <= 1.0;
}

/* Object point of window (x, y) at ndc depth z; false when it does not exist. */
static bool unproject(const est_view *v, double x, double y, double z, double p[3])
{
    double in[4] = { 2.0 * (x - v->vp[0]) / v->vp[2] - 1.0, 2.0 * (y - v->vp[1]) / v->vp[3] - 1.0, z, 1.0 };
    double o[4];
    vx_mat_apply(v->inv, in, o);
    if (!(o[3] != 0) || !isfinite(o[3]))
        return false;
    for (int c = 0; c < 3; c++)
        p[c] = o[c] / o[3];
    return isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]);
}

/* The sample lattice at window (x, y), step k: S = A + k d D. */
static bool lattice(const est_view *v, double x, double y, double k, double s[3], double dir[3])
{
    double a[3], f[3];
    if (!unproject(v, x, y, -1.0, a) || !unproject(v, x, y, 1.0, f))
        return false;
    double dv[3] = { f[0] - a[0], f[1] - a[1], f[2] - a[2] };
    double len = vx_len3(dv);
    if (!(len > 0) || !isfinite(len))
        return false;
    for (int c = 0; c < 3; c++) {
        dir[c] = dv[c] / len;
        s[c] = a[c] + k * v->d * dir[c];
    }
    return true;
}

/* |det J| at object point p (object volume per sample), and the ray direction
** there; 0 when the view has no lattice at p. */
static double volume_per_sample(const est_view *v, const double p[3], double dir[3])
{
    double w[3], a[3];
    if (!project(v, p, w) || !lattice(v, w[0], w[1], 0.0, a, dir))
        return 0;
    double k = ((p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1] + (p[2] - a[2]) * dir[2]) / v->d;
    double sx0[3], sx1[3], sy0[3], sy1[3], dd[3];
    const double h = 0.5;
    if (!lattice(v, w[0] - h, w[1], k, sx0, dd) || !lattice(v, w[0] + h, w[1], k, sx1, dd) ||
        !lattice(v, w[0], w[1] - h, k, sy0, dd) || !lattice(v, w[0], w[1] + h, k, sy1, dd))
        return 0;
    double jx[3], jy[3], jk[3];
    for (int c = 0; c < 3; c++) {
        jx[c] = (sx1[c] - sx0[c]) / (2 * h);
        jy[c] = (sy1[c] - sy0[c]) / (2 * h);
        jk[c] = v->d * dir[c];
    }
    double cr[3] = { jx[1] * jy[2] - jx[2] * jy[1], jx[2] * jy[0] - jx[0] * jy[2],
                     jx[0] * jy[1] - jx[1] * jy[0] };
    double det = fabs(vx_dot3(cr, jk));
    return isfinite(det) ? det : 0;
}

/* Samples per unit volume averaged over box [blo, bhi] of a perspective view,
** where the rays spread with distance: the 2 x 2 x 2 Gauss points (exact for
** cubics along each axis), so a block's density is not its centre's. */
static double mean_density(const est_view *v, const double blo[3], const double bhi[3])
{
    const double g = 0.5 / sqrt(3.0);
    double sum = 0, dir[3];
    for (int q = 0; q < 8; q++) {
        double p[3];
        for (int c = 0; c < 3; c++)
            p[c] = 0.5 * (blo[c] + bhi[c]) + ((q >> c & 1) ? g : -g) * (bhi[c] - blo[c]);
        double vps = volume_per_sample(v, p, dir);
        if (!(vps > 0))
            return 0;
        sum += 1 / vps;
    }
    return sum / 8;
}

/* ---- orthographic views along an axis: the lattice is separable there ----
** When a lattice step (the pixel column, the row or the ray's k) moves along
** one object axis alone and the other two steps do not move along it (a view
** down an axis, or turned about one), the count of a block factors along that
** axis: its columns (rows, k) are an integer count, which the mean over the
** lattice's offsets misses by up to half a step per face (0.4% for a 128^3
** volume seen down an axis at 256 x 256). Along such an axis the estimate is
** scaled by the exact count over the continuous one. */
typedef struct est_sep {
    int    n;                   /* separable steps */
    int    axis[3];             /* the object axis of each */
    double a[3], step[3];       /* its coordinate at t = 0 (a pixel centre, k = 0) and per step */
    long   tmin[3], tmax[3];    /* the drawn columns or rows; k from 0 to the far plane */
} est_sep;

/* The one component of v that is not (relatively) zero, or -1. */
static int sole_axis(const double v[3])
{
    double m = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
    int axis = -1, n = 0;
    for (int c = 0; c < 3; c++)
        if (fabs(v[c]) > 1e-9 * m) {
            axis = c;
            n++;
        }
    return n == 1 && m > 0 ? axis : -1;
}

static bool negligible(const double v[3], int c)
{
    double m = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
    return fabs(v[c]) <= 1e-9 * m;
}

static void separable(const est_view *v, const int r[4], est_sep *sp)
{
    sp->n = 0;
    double a00[3], a10[3], a01[3], dir[3], d2[3], f[3];
    if (!lattice(v, 0.5, 0.5, 0, a00, dir) || !lattice(v, 1.5, 0.5, 0, a10, d2) ||
        !lattice(v, 0.5, 1.5, 0, a01, d2) || !unproject(v, 0.5, 0.5, 1.0, f))
        return;
    double u[3][3];
    for (int c = 0; c < 3; c++) {
        u[0][c] = a10[c] - a00[c];
        u[1][c] = a01[c] - a00[c];
        u[2][c] = v->d * dir[c];
    }
    double len = sqrt((f[0] - a00[0]) * (f[0] - a00[0]) + (f[1] - a00[1]) * (f[1] - a00[1]) +
                      (f[2] - a00[2]) * (f[2] - a00[2]));
    double kl = len / v->d;
    const long tmin[3] = { r[0], r[1], 0 }, tmax[3] = { r[2] - 1, r[3] - 1, kl < 1e15 ? (long)kl : -1 };
    for (int q = 0; q < 3; q++) {
        int c = sole_axis(u[q]);
        if (c < 0 || !negligible(u[(q + 1) % 3], c) || !negligible(u[(q + 2) % 3], c) || tmax[q] < tmin[q])
            continue;
        int i = sp->n++;
        sp->axis[i] = c;
        sp->a[i] = a00[c];
        sp->step[i] = u[q][c];
        sp->tmin[i] = tmin[q];
        sp->tmax[i] = tmax[q];
    }
}

/* The continuous measure, in steps, of [lo, hi] inside [tmin - 1/2, tmax + 1/2]:
** what the mean count gives the block along the axis. */
static double span1d(double a, double step, double lo, double hi, long tmin, long tmax)
{
    double t0 = (lo - a) / step, t1 = (hi - a) / step;
    if (t0 > t1) {
        double t = t0;
        t0 = t1;
        t1 = t;
    }
    t0 = fmax(t0, (double)tmin - 0.5);
    t1 = fmin(t1, (double)tmax + 0.5);
    return t1 > t0 ? t1 - t0 : 0;
}

/* Integers t in [tmin, tmax] with lo <= a + t step < hi (<= hi when closed). */
static long count1d(double a, double step, double lo, double hi, bool closed, long tmin, long tmax)
{
    double t0, t1;
    if (step > 0) {
        t0 = ceil((lo - a) / step);
        t1 = closed ? floor((hi - a) / step) : ceil((hi - a) / step) - 1;
    } else if (step < 0) {
        t1 = floor((lo - a) / step);
        t0 = closed ? ceil((hi - a) / step) : floor((hi - a) / step) + 1;
    } else {
        return a >= lo && (closed ? a <= hi : a < hi) ? tmax - tmin + 1 : 0;
    }
    if (t0 < (double)tmin)
        t0 = (double)tmin;
    if (t1 > (double)tmax)
        t1 = (double)tmax;
    return t1 >= t0 ? (long)(t1 - t0) + 1 : 0;
}

/* The object-space bounds of the samples each block along axis c owns: block
** i owns [e[i], e[i+1]] (empty when equal), its cells (trilinear) or voxels
** (nearest) within the sampled box of api/vx_rays.h. nb + 1 values. */
static void axis_edges(const vx_state *s, int c, int nb, int B, double *e)
{
    const int n = c == 0 ? s->nx : c == 1 ? s->ny : s->nz;
    double sp = s->spacing[c];
    if (n == 1) {
        e[0] = -0.5 * sp;
        e[1] = 0.5 * sp;
        return;
    }
    bool tri = s->interpolation != VX_NEAREST;
    for (int i = 0; i <= nb; i++) {
        double u = tri ? (double)i * B : (i == 0 ? 0 : (double)i * B - 0.5);
        if (u > n - 1)
            u = n - 1;
        e[i] = u * sp;
    }
}

/* A corner of the block grid, projected once per draw: bit f set when it is
** beyond side f (x0, x1, y0, y1, near, far or behind the eye). */
static unsigned char corner_out(const est_view *v, const double p[3])
{
    double w[3];
    if (!project(v, p, w))
        return 1u << 5;         /* behind the eye counts with beyond the far side */
    return (unsigned char)((w[0] < v->rect[0]) | (w[0] > v->rect[2]) << 1 | (w[1] < v->rect[1]) << 2 |
                           (w[1] > v->rect[3]) << 3 | (w[2] < -1.0) << 4 | (w[2] > 1.0) << 5);
}

/* Share of box [blo, bhi] inside the view, and its visible centre, given the
** out-bits of its eight corners. */
static double visible_share(const est_view *v, const unsigned char out[8], const double blo[3],
                            const double bhi[3], double ctr[3])
{
    unsigned char any = 0, all = 0x3f;
    for (int i = 0; i < 8; i++) {
        any |= out[i];
        all &= out[i];
    }
    for (int c = 0; c < 3; c++)
        ctr[c] = 0.5 * (blo[c] + bhi[c]);
    if (!any)
        return 1;           /* the view's region is convex: the box is inside */
    if (all)
        return 0;           /* wholly beyond one side */
    /* Cut by the view: measure. */
    int hit = 0;
    double sum[3] = { 0, 0, 0 };
    for (int i = 0; i < EST_GRID; i++)
        for (int j = 0; j < EST_GRID; j++)
            for (int k = 0; k < EST_GRID; k++) {
                double t[3] = { (i + 0.5) / EST_GRID, (j + 0.5) / EST_GRID, (k + 0.5) / EST_GRID };
                double p[3];
                for (int c = 0; c < 3; c++)
                    p[c] = blo[c] + t[c] * (bhi[c] - blo[c]);
                if (inside(v, p)) {
                    hit++;
                    for (int c = 0; c < 3; c++)
                        sum[c] += p[c];
                }
            }
    if (hit == 0)
        return 0;
    for (int c = 0; c < 3; c++)
        ctr[c] = sum[c] / hit;
    return (double)hit / (EST_GRID * EST_GRID * EST_GRID);
}

/* Share of the face of box [blo, bhi] at coordinate `at` of axis c inside the view. */
static double face_share(const est_view *v, const double blo[3], const double bhi[3], int c, double at)
{
    int a1 = (c + 1) % 3, a2 = (c + 2) % 3, hit = 0;
    for (int i = 0; i < EST_GRID; i++)
        for (int j = 0; j < EST_GRID; j++) {
            double p[3];
            p[c] = at;
            p[a1] = blo[a1] + (i + 0.5) / EST_GRID * (bhi[a1] - blo[a1]);
            p[a2] = blo[a2] + (j + 0.5) / EST_GRID * (bhi[a2] - blo[a2]);
            hit += inside(v, p);
        }
    return (double)hit / (EST_GRID * EST_GRID);
}

/* Rays whose last sample (in the draw's ordering) lies in the box: those that
** cross its faces on the sampled box's boundary on the way out, each face
** counted for its part inside the view (all of it when the box is inside). */
static double exit_rays(const est_view *v, const vx_state *s, const double blo[3], const double bhi[3],
                        const double vlo[3], const double vhi[3], const double dir[3], double vps, bool whole)
{
    double sign = s->ordering == VX_BACK_TO_FRONT ? -1.0 : 1.0, rays = 0;
    for (int c = 0; c < 3; c++) {
        int a1 = (c + 1) % 3, a2 = (c + 2) % 3;
        double area = (bhi[a1] - blo[a1]) * (bhi[a2] - blo[a2]);
        double dn = sign * dir[c];
        if (dn > 0 && bhi[c] >= vhi[c])
            rays += area * dn * (whole ? 1 : face_share(v, blo, bhi, c, bhi[c]));
        else if (dn < 0 && blo[c] <= vlo[c])
            rays += area * -dn * (whole ? 1 : face_share(v, blo, bhi, c, blo[c]));
    }
    return rays * s->sample_distance / vps;
}

VXenum dp_estimate_work(const vx_state *s, const vx_block_list *bl, const dp_options *opt,
                        dp_work *work, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!s || !bl || !work) {
        sim_errf(err, errlen, "volchip: NULL state, block list or work record");
        return VX_INVALID_VALUE;
    }
    vx_block_geom g;
    if (!vx_volume_state_check(s, "volchip", err, errlen))
        return VX_INVALID_OPERATION;
    if (!vx_block_geom_init(&g, s->nx, s->ny, s->nz, s->block) ||
        !vx_block_list_check(&g, s->format, bl, "volchip", err, errlen))
        return VX_INVALID_OPERATION;
    const rfb_interleave *il = opt ? opt->interleave : NULL;
    int nchips = il && il->nchips > 0 ? il->nchips : 1;
    if (!dp_work_reset(work, g.count, nchips)) {
        sim_errf(err, errlen, "volchip: out of memory for the work counts");
        return VX_OUT_OF_MEMORY;
    }
    bool accum = opt && opt->path == DP_PATH_ACCUMULATION;
    est_view v;
    int r[4];
    dp_draw_rect(s, r);
    vx_mat_mul(v.mvp, s->projection, s->modelview);
    for (int c = 0; c < 4; c++) {
        v.vp[c] = s->viewport[c];
        v.rect[c] = r[c];
    }
    v.d = s->sample_distance;
    /* The grid of block corners, projected once. */
    const int nb[3] = { g.nbx, g.nby, g.nbz };
    size_t ne = (size_t)(nb[0] + 1) + (size_t)(nb[1] + 1) + (size_t)(nb[2] + 1);
    size_t nc = (size_t)(nb[0] + 1) * (size_t)(nb[1] + 1) * (size_t)(nb[2] + 1);
    double *edges = sim_malloc(ne * sizeof *edges);
    unsigned char *out = sim_malloc(nc);
    if (!edges || !out) {
        free(edges);
        free(out);
        sim_errf(err, errlen, "volchip: out of memory for %d blocks' corners", g.count);
        return VX_OUT_OF_MEMORY;
    }
    double *e[3] = { edges, edges + nb[0] + 1, edges + nb[0] + 1 + nb[1] + 1 };
    for (int c = 0; c < 3; c++)
        axis_edges(s, c, nb[c], g.B, e[c]);
    bool ok = vx_mat_invert(v.inv, v.mvp) && r[0] < r[2] && r[1] < r[3];
    const size_t sx = (size_t)nb[0] + 1, sxy = sx * (size_t)(nb[1] + 1);
    if (ok)
        for (int k = 0; k <= nb[2]; k++)
            for (int j = 0; j <= nb[1]; j++)
                for (int i = 0; i <= nb[0]; i++) {
                    double p[3] = { e[0][i], e[1][j], e[2][k] };
                    out[(size_t)i + sx * (size_t)j + sxy * (size_t)k] = corner_out(&v, p);
                }
    /* An orthographic view has one lattice everywhere: its volume per sample once. */
    bool ortho = v.mvp[3] == 0 && v.mvp[7] == 0 && v.mvp[11] == 0 && v.mvp[15] != 0;
    double vlo[3] = { e[0][0], e[1][0], e[2][0] }, vhi[3] = { e[0][nb[0]], e[1][nb[1]], e[2][nb[2]] };
    double ortho_vps = 0, ortho_dir[3] = { 0, 0, 1 };
    if (ok && ortho) {
        double mid[3] = { 0.5 * (vlo[0] + vhi[0]), 0.5 * (vlo[1] + vhi[1]), 0.5 * (vlo[2] + vhi[2]) };
        ortho_vps = volume_per_sample(&v, mid, ortho_dir);
    }
    est_sep sep;
    sep.n = 0;
    if (ok && ortho)
        separable(&v, r, &sep);
    double rays = 0;
    VXenum res = VX_NO_ERROR;
    for (int b = 0; b < g.count && res == VX_NO_ERROR; b++) {
        dp_block_work *w = &work->blocks[b];
        int lo[3], dim[3];
        vx_block_extent(&g, b, lo, dim);
        if (bl->action[b] == VX_SKIP)
            continue;
        w->voxels = (uint64_t)dim[0] * dim[1] * dim[2];
        work->voxels += w->voxels;
        int bi[3] = { lo[0] / g.B, lo[1] / g.B, lo[2] / g.B };
        double blo[3], bhi[3], ctr[3], dir[3], vol = 1;
        for (int c = 0; c < 3; c++) {
            blo[c] = e[c][bi[c]];
            bhi[c] = e[c][bi[c] + 1];
            vol *= bhi[c] > blo[c] ? bhi[c] - blo[c] : 0;
        }
        if (!ok || vol <= 0)
            continue;
        unsigned char co[8];
        for (int q = 0; q < 8; q++)
            co[q] = out[(size_t)(bi[0] + (q & 1)) + sx * (size_t)(bi[1] + (q >> 1 & 1)) +
                        sxy * (size_t)(bi[2] + (q >> 2 & 1))];
        double share = visible_share(&v, co, blo, bhi, ctr);
        if (!(share > 0))
            continue;
        double vps = ortho_vps, density;
        if (ortho) {
            memcpy(dir, ortho_dir, sizeof dir);
            density = vps > 0 ? 1 / vps : 0;
        } else {
            vps = volume_per_sample(&v, ctr, dir);
            density = share == 1 ? mean_density(&v, blo, bhi) : vps > 0 ? 1 / vps : 0;
        }
        if (!(vps > 0) || !(density > 0))
            continue;
        double smp = vol * share * density;
        for (int q = 0; q < sep.n; q++) {
            int c = sep.axis[q];
            double cont = span1d(sep.a[q], sep.step[q], blo[c], bhi[c], sep.tmin[q], sep.tmax[q]);
            long whole = count1d(sep.a[q], sep.step[q], blo[c], bhi[c], bhi[c] >= vhi[c], sep.tmin[q], sep.tmax[q]);
            smp = cont > 0 ? smp * (double)whole / cont : 0;
        }
        /* The rays that leave the volume through this block: each ray once. */
        double leave = 0;
        for (int c = 0; c < 3; c++)
            if (blo[c] <= vlo[c] || bhi[c] >= vhi[c]) {
                leave = exit_rays(&v, s, blo, bhi, vlo, vhi, dir, vps, share == 1);
                break;
            }
        rays += leave;
        double frags = accum ? leave : smp;
        if (!(smp < 1e18) || !(frags < (double)UINT32_MAX * nchips)) {
            sim_errf(err, errlen, "volchip: block %d would take %.3g samples (sample distance %g too"
                     " small for this view)", b, smp, s->sample_distance);
            res = VX_INVALID_VALUE;
            break;
        }
        w->samples = (uint64_t)llround(smp);
        work->samples += w->samples;
        /* Fragments split evenly over the interleaved chips, the remainder from
        ** the chip of the block's centre pixel on. */
        uint64_t f = (uint64_t)llround(frags), base = f / (uint64_t)nchips, rem = f % (uint64_t)nchips;
        double cw[3];
        int c0 = 0;
        if (rem && il && il->chip_of && project(&v, ctr, cw) && fabs(cw[0]) < 1e9 && fabs(cw[1]) < 1e9)
            c0 = il->chip_of(il->ctx, (int)cw[0], (int)cw[1]);
        for (int k = 0; k < nchips; k++)
            w->frags_per_chip[k] = (uint32_t)base;
        for (uint64_t k = 0; k < rem; k++)
            w->frags_per_chip[((uint64_t)c0 + k) % (uint64_t)nchips]++;
        work->fragments += f;
    }
    free(edges);
    free(out);
    work->rays = (uint64_t)llround(rays);
    return res;
}
