/*
** driver/vis48xp/traversal.c -- front-to-back block order (see traversal.h).
** The centre of projection comes from the inverse of P*MV: column 2 of the
** inverse is the object-space image of clip (0,0,1,0), a point at infinity (the
** view direction) for an orthographic projection, the eye for a perspective one.
*/
#include "driver/vis48xp/traversal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/vx_math.h"

uint64_t drv_traversal_working_set(const vx_block_geom *g, int slow, uint64_t lookahead)
{
    uint64_t n[3] = { (uint64_t)g->nbx, (uint64_t)g->nby, (uint64_t)g->nbz };
    uint64_t slab = 1;
    for (int a = 0; a < 3; a++)
        if (a != slow)
            slab *= n[a];
    uint64_t slabs = n[slow] < 3 ? n[slow] : 3;
    return slabs * slab + lookahead;
}

typedef struct axis_key {
    double dist, centre;
    int    index;
} axis_key;

static int cmp_key(const void *pa, const void *pb)
{
    const axis_key *a = pa, *b = pb;
    if (a->dist != b->dist)
        return a->dist < b->dist ? -1 : 1;
    if (a->centre != b->centre)
        return a->centre < b->centre ? -1 : 1;
    return a->index - b->index;
}

/* The block indices of one axis in visiting order. */
static bool axis_sequence(const vx_block_geom *g, int axis, bool persp, int step, double eye,
                          int *seq)
{
    int nb = axis == 0 ? g->nbx : axis == 1 ? g->nby : g->nbz;
    int nv = axis == 0 ? g->nx : axis == 1 ? g->ny : g->nz;
    if (!persp) {
        for (int i = 0; i < nb; i++)
            seq[i] = step > 0 ? i : nb - 1 - i;
        return true;
    }
    axis_key *k = malloc(sizeof *k * (size_t)nb);
    if (!k)
        return false;
    for (int i = 0; i < nb; i++) {
        /* The block's cells along this axis, in voxel units. */
        double lo = (double)i * g->B - 0.5;
        int top = (i + 1) * g->B < nv ? (i + 1) * g->B : nv;
        double hi = (double)top - 0.5;
        double d = 0;
        if (eye < lo)
            d = lo - eye;
        else if (eye > hi)
            d = eye - hi;
        k[i].dist = d;
        k[i].centre = fabs(0.5 * (lo + hi) - eye);
        k[i].index = i;
    }
    qsort(k, (size_t)nb, sizeof *k, cmp_key);
    for (int i = 0; i < nb; i++)
        seq[i] = k[i].index;
    free(k);
    return true;
}

/* Axes sorted by decreasing |dir|: out[0] is the most view-parallel. */
static void rank_axes(const double dir[3], int out[3])
{
    int r[3] = { 0, 1, 2 };
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (fabs(dir[r[j]]) > fabs(dir[r[i]])) {
                int t = r[i];
                r[i] = r[j];
                r[j] = t;
            }
    memcpy(out, r, sizeof r);
}

bool drv_traversal_order(const vx_state *s, const vx_block_geom *g, drv_trav_policy policy,
                         uint64_t cache_blocks, uint64_t lookahead, int *order,
                         drv_traversal_info *info, char *err, size_t errlen)
{
    drv_traversal_info tmp;
    if (!info)
        info = &tmp;
    memset(info, 0, sizeof *info);
    if (policy != DRV_TRAV_AUTO && policy != DRV_TRAV_VIEW && policy != DRV_TRAV_CACHE) {
        snprintf(err, errlen, "traversal: unknown policy %d (choices " DRV_TRAV_CHOICES ")",
                 (int)policy);
        return false;
    }
    double mvp[16], inv[16];
    vx_mat_mul(mvp, s->projection, s->modelview);
    if (!vx_mat_invert(inv, mvp)) {
        snprintf(err, errlen, "traversal: projection * modelview is singular");
        return false;
    }
    double sp[3] = { s->spacing[0], s->spacing[1], s->spacing[2] };
    double cop[4] = { inv[8], inv[9], inv[10], inv[11] };
    bool persp = !(mvp[3] == 0 && mvp[7] == 0 && mvp[11] == 0) && cop[3] != 0;
    double dir[3];
    double eye[3] = { 0, 0, 0 };
    if (persp) {
        double centre[3] = { 0.5 * (s->nx - 1) * sp[0], 0.5 * (s->ny - 1) * sp[1],
                             0.5 * (s->nz - 1) * sp[2] };
        for (int a = 0; a < 3; a++) {
            double e = cop[a] / cop[3];
            dir[a] = centre[a] - e;
            eye[a] = e / sp[a];                     /* voxel units */
            info->eye_block[a] = (eye[a] + 0.5) / g->B;
        }
    } else {
        /* NDC z grows away from the viewer; the sign of w keeps the orientation. */
        double w = mvp[15] != 0 ? mvp[15] : 1;
        for (int a = 0; a < 3; a++)
            dir[a] = cop[a] * (w > 0 ? 1 : -1);
    }
    double len = vx_len3(dir);
    if (!(len > 0) || !isfinite(len)) {
        dir[0] = 0; dir[1] = 0; dir[2] = 1;
        len = 1;
    }
    for (int a = 0; a < 3; a++)
        info->view_dir[a] = dir[a] / len;
    for (int a = 0; a < 3; a++)
        info->step[a] = persp ? 0 : (dir[a] < 0 ? -1 : 1);

    int rank[3];
    rank_axes(info->view_dir, rank);
    int slow = rank[0];
    uint64_t ws_view = drv_traversal_working_set(g, slow, lookahead);
    if (policy == DRV_TRAV_CACHE || (policy == DRV_TRAV_AUTO && ws_view > cache_blocks)) {
        /* The axis with the most blocks; ties go to the more view-parallel one. */
        int nb[3] = { g->nbx, g->nby, g->nbz };
        slow = rank[0];
        for (int i = 1; i < 3; i++)
            if (nb[rank[i]] > nb[slow])
                slow = rank[i];
    }
    int mid = -1, fast = -1;
    for (int i = 0; i < 3; i++) {
        if (rank[i] == slow)
            continue;
        if (mid < 0)
            mid = rank[i];
        else
            fast = rank[i];
    }
    info->perspective = persp;
    info->slow = slow;
    info->mid = mid;
    info->fast = fast;
    info->working_set = drv_traversal_working_set(g, slow, lookahead);
    info->fits = info->working_set <= cache_blocks;
    info->reversed = s->ordering == VX_BACK_TO_FRONT;

    int nb[3] = { g->nbx, g->nby, g->nbz };
    int *seq[3] = { NULL, NULL, NULL };
    bool ok = true;
    for (int a = 0; a < 3 && ok; a++) {
        seq[a] = malloc(sizeof(int) * (size_t)nb[a]);
        ok = seq[a] && axis_sequence(g, a, persp, info->step[a], eye[a], seq[a]);
    }
    if (!ok) {
        for (int a = 0; a < 3; a++)
            free(seq[a]);
        snprintf(err, errlen, "traversal: out of memory");
        return false;
    }
    size_t n = 0;
    for (int i = 0; i < nb[slow]; i++)
        for (int j = 0; j < nb[mid]; j++)
            for (int k = 0; k < nb[fast]; k++) {
                int c[3];
                c[slow] = seq[slow][i];
                c[mid] = seq[mid][j];
                c[fast] = seq[fast][k];
                order[n++] = c[0] + g->nbx * (c[1] + g->nby * c[2]);
            }
    if (info->reversed)
        for (size_t i = 0, j = n - 1; i < j; i++, j--) {
            int t = order[i];
            order[i] = order[j];
            order[j] = t;
        }
    for (int a = 0; a < 3; a++)
        free(seq[a]);
    return true;
}
