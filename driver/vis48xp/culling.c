/*
** driver/vis48xp/culling.c -- frustum and depth culling of whole blocks (see culling.h).
**
** A block's samples lie in its sampling box: the cells of its voxels (trilinear:
** [lo, lo + dim] voxel units per axis) or their nearest-voxel regions ([lo - 1/2,
** lo + dim - 1/2]); the tests take [lo - 1, lo + dim + 1], times the spacing, which
** holds both with a voxel to spare. Every sample of a ray lies inside the frustum
** of the drawn pixels (the rectangle of their centres, near to far: docs/pipeline.md,
** "Sampling"), so a box with all eight corners outside one of its planes has none.
** The planes are taken at the rectangle's pixel edges, half a pixel outside the
** outermost centres. A fragment's depth code is floor(z * zmax + 1/2) of its window
** z (docs/datapath.md); the nearest point of a box in front of the eye is one of its
** corners (window z is a linear-fractional function of position), and the test
** takes one code of margin below it.
*/
#include "driver/vis48xp/culling.h"

#include <math.h>
#include <string.h>

#include "api/vx_math.h"

void drv_cull_view_init(drv_cull_view *v, const vx_state *s)
{
    memset(v, 0, sizeof *v);
    vx_mat_mul(v->mvp, s->projection, s->modelview);
    for (int c = 0; c < 4; c++)
        v->vp[c] = s->viewport[c];
    v->dr[0] = s->depth_range[0];
    v->dr[1] = s->depth_range[1];
    for (int c = 0; c < 3; c++)
        v->spacing[c] = s->spacing[c];
    /* the drawn pixels: the viewport clipped to the drawable */
    int64_t x0 = s->viewport[0], y0 = s->viewport[1];
    int64_t x1 = x0 + s->viewport[2], y1 = y0 + s->viewport[3];
    v->rect[0] = (int)(x0 < 0 ? 0 : x0);
    v->rect[1] = (int)(y0 < 0 ? 0 : y0);
    v->rect[2] = (int)(x1 > s->width ? s->width : x1);
    v->rect[3] = (int)(y1 > s->height ? s->height : y1);
    if (v->rect[0] >= v->rect[2] || v->rect[1] >= v->rect[3] || s->viewport[2] <= 0 || s->viewport[3] <= 0)
        return;
    for (int c = 0; c < 16; c++)
        if (!isfinite(v->mvp[c]))
            return;
    /* normalised x of the rectangle's edges: x_ndc >= lo  <=>  x - lo w >= 0 */
    double lo[2], hi[2];
    for (int a = 0; a < 2; a++) {
        lo[a] = 2.0 * (v->rect[a] - v->vp[a]) / v->vp[2 + a] - 1.0;
        hi[a] = 2.0 * (v->rect[2 + a] - v->vp[a]) / v->vp[2 + a] - 1.0;
    }
    double pl[6][4] = {
        { 1, 0, 0, -lo[0] }, { -1, 0, 0, hi[0] },
        { 0, 1, 0, -lo[1] }, { 0, -1, 0, hi[1] },
        { 0, 0, 1, 1 },      { 0, 0, -1, 1 },       /* near, far: -w <= z <= w */
    };
    memcpy(v->plane, pl, sizeof pl);
    v->ok = true;
}

/* The sampling box's eight corners in clip space. */
static void box_corners(const drv_cull_view *v, const int lo[3], const int dim[3], double clip[8][4])
{
    for (int i = 0; i < 8; i++) {
        double obj[4] = { 0, 0, 0, 1 };
        for (int a = 0; a < 3; a++) {
            int end = (i >> a) & 1;
            obj[a] = ((double)lo[a] + (end ? dim[a] + 1.0 : -1.0)) * v->spacing[a];
        }
        vx_mat_apply(v->mvp, obj, clip[i]);
    }
}

bool drv_cull_frustum(const drv_cull_view *v, const int lo[3], const int dim[3])
{
    if (!v->ok)
        return false;
    double clip[8][4];
    box_corners(v, lo, dim, clip);
    for (int p = 0; p < 6; p++) {
        int out = 0;
        for (int i = 0; i < 8; i++) {
            const double *c = clip[i], *q = v->plane[p];
            double d = q[0] * c[0] + q[1] * c[1] + q[2] * c[2] + q[3] * c[3];
            out += d < 0;
        }
        if (out == 8)
            return true;
    }
    return false;
}

bool drv_cull_depth(const drv_cull_view *v, const raster_fb *fb, VXenum func, const int lo[3],
                    const int dim[3])
{
    if (!v->ok || !fb || (func != VX_LESS && func != VX_LEQUAL))
        return false;
    double clip[8][4];
    box_corners(v, lo, dim, clip);
    double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY, zmin = INFINITY;
    for (int i = 0; i < 8; i++) {
        const double *c = clip[i];
        if (!(c[3] > 0))
            return false;               /* the box reaches behind the eye */
        double nx = c[0] / c[3], ny = c[1] / c[3], nz = c[2] / c[3];
        double wx = v->vp[0] + (nx + 1.0) * 0.5 * v->vp[2];
        double wy = v->vp[1] + (ny + 1.0) * 0.5 * v->vp[3];
        double wz = (v->dr[1] - v->dr[0]) * 0.5 * nz + (v->dr[0] + v->dr[1]) * 0.5;
        if (!isfinite(wx) || !isfinite(wy) || !isfinite(wz))
            return false;
        xmin = wx < xmin ? wx : xmin;
        xmax = wx > xmax ? wx : xmax;
        ymin = wy < ymin ? wy : ymin;
        ymax = wy > ymax ? wy : ymax;
        zmin = wz < zmin ? wz : zmin;
    }
    /* pixels whose centre px + 1/2 can lie in [xmin, xmax], one more each side */
    double fx0 = floor(xmin) - 1, fx1 = ceil(xmax) + 1, fy0 = floor(ymin) - 1, fy1 = ceil(ymax) + 1;
    int x0 = fx0 < v->rect[0] ? v->rect[0] : (int)fx0;
    int x1 = fx1 >= v->rect[2] ? v->rect[2] - 1 : (int)fx1;
    int y0 = fy0 < v->rect[1] ? v->rect[1] : (int)fy0;
    int y1 = fy1 >= v->rect[3] ? v->rect[3] - 1 : (int)fy1;
    if (x0 > x1 || y0 > y1 || x1 >= fb->w || y1 >= fb->h)
        return false;                   /* no footprint: the frustum's business */
    /* the smallest code a fragment of the box can have, one code of margin */
    double zc = zmin * (double)fb->zmax + 0.5;
    uint32_t zq = zc <= 1 ? 0 : zc >= (double)fb->zmax ? fb->zmax - 1 : (uint32_t)zc - 1;
    for (int y = y0; y <= y1; y++) {
        const uint32_t *row = fb->depth + (size_t)y * (size_t)fb->w;
        for (int x = x0; x <= x1; x++)
            if (rfb_depth_pass(func, zq, row[x]))
                return false;           /* a fragment at zq (or nearer codes' farther ones) could pass */
    }
    return true;
}
