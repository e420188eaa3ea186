/*
** chips/volchip_classify.c -- Q of a block and its halo: rows of voxels with
** their neighbours, visibility and skip flags, classified by the row loop
** (chips/volchip_row.c), slices handed out to both threads.
*/
#include <stdatomic.h>
#include <string.h>
#include "chips/volchip_ctx.h"
#include "chips/volchip_fixed.h"
#include "api/vx_blocks.h"

static void qbuf_geometry(const dp_ctx *x, int b, dp_qbuf *q)
{
    int lo[3], dim[3];
    vx_block_extent(&x->g, b, lo, dim);
    int halo = x->trilinear ? 1 : 0;
    for (int c = 0; c < 3; c++) {
        q->lo[c] = lo[c];
        int hi = lo[c] + dim[c] + halo;
        q->qd[c] = (hi > x->n[c] ? x->n[c] : hi) - lo[c];
    }
    q->sy = (size_t)q->qd[0];
    q->sz = (size_t)q->qd[0] * (size_t)q->qd[1];
    q->b = b;
}

/* Q of slices [z0, z1) (block-local) of block q->b. */
static void classify_slices(dp_ctx *x, dp_thread *t, dp_qbuf *q, int z0, int z1)
{
    if (z0 >= z1)
        return;
    const vx_state *s = x->s;
    int B = x->g.B;
    int r0[3], r1[3], rd[3];
    for (int c = 0; c < 3; c++) {
        int a = c == 2 ? q->lo[2] + z0 : q->lo[c];
        int b = c == 2 ? q->lo[2] + z1 : q->lo[c] + q->qd[c];
        r0[c] = a - 1 < 0 ? 0 : a - 1;
        r1[c] = b + 1 > x->n[c] ? x->n[c] : b + 1;
        rd[c] = r1[c] - r0[c];
    }
    dp_gather(x, t, r0, r1, rd);
    uint8_t *mp = t->mrow;
    int bxo = q->lo[0] / B;
    bool vis = s->visibility_test && s->mask;
    for (int kk = z0; kk < z1; kk++) {
        int k = q->lo[2] + kk;
        for (int jj = 0; jj < q->qd[1]; jj++) {
            int j = q->lo[1] + jj;
            dp_rowctx rc;
            size_t rowstride = (size_t)rd[0], plane = (size_t)rd[0] * rd[1];
            const uint16_t *base = t->raw;
            size_t own = (size_t)(j - r0[1]) * rowstride + (size_t)(k - r0[2]) * plane;
            rc.xr = base + own;
            rc.ir = s->has_index ? t->idx + own : x->zero_row;   /* indices o < B + 2 */
            int ny = x->n[1], nz = x->n[2];
            double sy = s->spacing[1], sz = s->spacing[2];
            if (ny == 1) {
                rc.yp = rc.ym = rc.xr; rc.ydiv = sy; rc.y1s = true;
            } else if (j == 0) {
                rc.yp = rc.xr + rowstride; rc.ym = rc.xr; rc.ydiv = sy; rc.y1s = true;
            } else if (j == ny - 1) {
                rc.yp = rc.xr; rc.ym = rc.xr - rowstride; rc.ydiv = sy; rc.y1s = true;
            } else {
                rc.yp = rc.xr + rowstride; rc.ym = rc.xr - rowstride; rc.ydiv = 2.0 * sy; rc.y1s = false;
            }
            if (nz == 1) {
                rc.zp = rc.zm = rc.xr; rc.zdiv = sz; rc.z1s = true;
            } else if (k == 0) {
                rc.zp = rc.xr + plane; rc.zm = rc.xr; rc.zdiv = sz; rc.z1s = true;
            } else if (k == nz - 1) {
                rc.zp = rc.xr; rc.zm = rc.xr - plane; rc.zdiv = sz; rc.z1s = true;
            } else {
                rc.zp = rc.xr + plane; rc.zm = rc.xr - plane; rc.zdiv = 2.0 * sz; rc.z1s = false;
            }
            rc.ymul = pow2_recip(rc.ydiv);
            rc.zmul = pow2_recip(rc.zdiv);
            rc.j = j;
            rc.k = k;
            rc.i0 = q->lo[0];
            rc.len = q->qd[0];
            rc.xoff = q->lo[0] - r0[0];
            /* m: skipped blocks classify to 0; visibility mask bit */
            int by = j / B, bz = k / B;
            int bc0[3] = { bxo, by, bz };
            bool skip0 = x->bl->action[dp_block_of(x, bc0)] == VX_SKIP, skip1 = skip0;
            if (bxo + 1 < x->g.nbx) {
                int bc1[3] = { bxo + 1, by, bz };
                skip1 = x->bl->action[dp_block_of(x, bc1)] == VX_SKIP;
            }
            int xsplit = (bxo + 1) * B;         /* first voxel of the x-neighbour (halo) */
            for (int ii = 0; ii < q->qd[0]; ii++) {
                int i = q->lo[0] + ii;
                bool sk = i < xsplit ? skip0 : skip1;
                bool v = true;
                if (vis) {
                    uint64_t bit = (uint64_t)i + (uint64_t)x->n[0] *
                                   ((uint64_t)j + (uint64_t)x->n[1] * (uint64_t)k);
                    v = ((s->mask[bit >> 3] >> (bit & 7)) & 1) != 0;
                }
                mp[ii] = v && !sk;
            }
            rc.m = mp;
            rc.t = t;
            rc.out = q->q + (size_t)jj * q->sy + (size_t)kk * q->sz;
            x->classify_row(x, &rc);
            uint64_t any = 0;           /* the row is still in cache: no serial scan later */
            for (int ii = 0; ii < rc.len; ii++)
                any |= rc.out[ii];
            t->qany |= any;
        }
    }
}

static void finish_qbuf(dp_ctx *x, dp_qbuf *q)
{
    uint64_t any = 0;
    for (int i = 0; i < x->nalloc; i++)
        any |= x->thr[i].qany;
    q->zero = any == 0;
}

/* Slices are handed out in chunks (each gathers its own halo), so the threads stay
** balanced when the lit voxels sit in one part of the block. */
static void phase_classify(dp_ctx *x, int tid)
{
    dp_qbuf *q = x->phase_q;
    int nz = q->qd[2];
    for (;;) {
        int z0 = atomic_fetch_add_explicit(&x->chunk, DP_SLICES, memory_order_relaxed);
        if (z0 >= nz)
            break;
        classify_slices(x, &x->thr[tid], q, z0, z0 + DP_SLICES < nz ? z0 + DP_SLICES : nz);
    }
}

/* Does q's box (the block and its high halo) lie in VX_SKIP blocks only? Then every
** Q in it is (0,0,0,0) by definition (pipeline.md step 5), whatever the voxels. */
static bool box_skipped(const dp_ctx *x, const dp_qbuf *q)
{
    int B = x->g.B, b0[3], b1[3];
    for (int c = 0; c < 3; c++) {
        b0[c] = q->lo[c] / B;
        b1[c] = (q->lo[c] + q->qd[c] - 1) / B;
    }
    int nb[3] = { x->g.nbx, x->g.nby, x->g.nbz };
    for (int k = b0[2]; k <= b1[2] && k < nb[2]; k++)
        for (int j = b0[1]; j <= b1[1] && j < nb[1]; j++)
            for (int i = b0[0]; i <= b1[0] && i < nb[0]; i++)
                if (x->bl->action[i + nb[0] * (j + nb[1] * k)] != VX_SKIP)
                    return false;
    return true;
}

/* Q of block b into q (all threads). A box of skipped blocks costs nothing per
** voxel: it is zero without decoding or classifying anything. */
void dp_classify_block(dp_ctx *x, int b, dp_qbuf *q, bool parallel)
{
    qbuf_geometry(x, b, q);
    if (box_skipped(x, q)) {
        memset(q->q, 0, q->sz * (size_t)q->qd[2] * sizeof *q->q);
        q->zero = true;
        return;
    }
    dp_decode_neighbours(x, b);
    x->classified++;
    for (int i = 0; i < x->nalloc; i++)
        x->thr[i].qany = 0;
    if (parallel) {
        x->phase_q = q;
        atomic_store_explicit(&x->chunk, 0, memory_order_relaxed);
        dp_run_phase(x, phase_classify);
    } else {
        classify_slices(x, &x->thr[0], q, 0, q->qd[2]);
    }
    finish_qbuf(x, q);
}
