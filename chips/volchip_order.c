/*
** chips/volchip_order.c -- the order in which a draw visits the blocks, chosen
** so that every ray meets its blocks in sample order (docs/datapath.md,
** "Blocks, traversal and memory").
*/
#include <math.h>
#include <stdlib.h>
#include "sim/alloc.h"
#include "chips/volchip_ctx.h"
#include "api/vx_math.h"

typedef struct dp_key {
    double d;
    int    j;
} dp_key;

static int key_cmp(const void *a, const void *b)
{
    const dp_key *p = a, *q = b;
    if (p->d != q->d)
        return p->d < q->d ? -1 : 1;
    return p->j - q->j;
}

/* Blocks in three nested loops, each axis from the eye outward (perspective: by
** distance of the block's cells to the eye; orthographic: in the sign of the view
** direction), slowest axis the most view-parallel: a ray then meets its blocks in
** this order (docs/datapath.md, "Traversal"). Back to front reverses it. */
bool dp_compute_order(dp_ctx *x)
{
    const vx_block_geom *g = &x->g;
    int nb[3] = { g->nbx, g->nby, g->nbz };
    double cop[4], in[4] = { 0, 0, 1, 0 };
    vx_mat_apply(x->rs.inv_mvp, in, cop);
    double big = fmax(fabs(cop[0]), fmax(fabs(cop[1]), fabs(cop[2])));
    bool persp = fabs(cop[3]) > 1e-12 * big && isfinite(cop[3]);
    /* view direction: the centre pixel's ray */
    vx_ray cr;
    vx_ray_for_pixel(&x->rs, x->s->viewport[0] + x->s->viewport[2] / 2,
                     x->s->viewport[1] + x->s->viewport[3] / 2, &cr);
    double D[3] = { cr.dir[0], cr.dir[1], cr.dir[2] };
    double E[3] = { 0, 0, 0 };
    if (persp) {
        for (int c = 0; c < 3; c++)
            E[c] = cop[c] / cop[3] / x->sp[c];          /* in voxel units */
        for (int c = 0; c < 3; c++)
            D[c] = (x->n[c] - 1) * 0.5 - E[c];
    }
    int *seq[3] = { NULL, NULL, NULL };
    dp_key *keys = NULL;
    int maxnb = nb[0] > nb[1] ? (nb[0] > nb[2] ? nb[0] : nb[2]) : (nb[1] > nb[2] ? nb[1] : nb[2]);
    keys = sim_malloc((size_t)maxnb * sizeof *keys);
    bool ok = keys != NULL;
    for (int c = 0; c < 3 && ok; c++) {
        seq[c] = sim_malloc((size_t)nb[c] * sizeof(int));
        if (!seq[c]) {
            ok = false;
            break;
        }
        for (int j = 0; j < nb[c]; j++) {
            keys[j].j = j;
            if (persp) {
                double lo = (double)j * g->B, hi = lo + g->B;
                keys[j].d = E[c] < lo ? lo - E[c] : E[c] > hi ? E[c] - hi : 0.0;
            } else {
                keys[j].d = D[c] >= 0 ? j : -j;
            }
        }
        qsort(keys, (size_t)nb[c], sizeof *keys, key_cmp);
        for (int j = 0; j < nb[c]; j++)
            seq[c][j] = keys[j].j;
    }
    if (ok) {
        int slow = 0, fast = 0;
        for (int c = 1; c < 3; c++) {
            if (fabs(D[c]) > fabs(D[slow])) slow = c;
            if (fabs(D[c]) < fabs(D[fast])) fast = c;
        }
        if (fast == slow)
            fast = (slow + 1) % 3;
        int mid = 3 - slow - fast;
        int o = 0;
        int bc[3];
        for (int a = 0; a < nb[slow]; a++) {
            bc[slow] = seq[slow][a];
            for (int m = 0; m < nb[mid]; m++) {
                bc[mid] = seq[mid][m];
                for (int f = 0; f < nb[fast]; f++) {
                    bc[fast] = seq[fast][f];
                    x->order[o++] = dp_block_of(x, bc);
                }
            }
        }
        if ((x->step < 0) != x->opt.reverse_order)
            for (int i = 0; i < g->count / 2; i++) {
                int t = x->order[i];
                x->order[i] = x->order[g->count - 1 - i];
                x->order[g->count - 1 - i] = t;
            }
        for (int i = 0; i < g->count; i++)
            x->opos[x->order[i]] = i;
    }
    for (int c = 0; c < 3; c++)
        free(seq[c]);
    free(keys);
    return ok;
}
