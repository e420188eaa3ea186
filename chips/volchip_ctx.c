/*
** chips/volchip_ctx.c -- the draw context both modes share (image and
** counting): validation of the state, the block list and the options, the
** geometry of sampling, per-thread counters and the work record they fill.
*/
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sim/alloc.h"
#include "chips/volchip_ctx.h"
#include "sim/error.h"

static bool state_valid(const vx_state *s, char *err, size_t errlen)
{
    if (!vx_volume_state_check(s, "volchip", err, errlen))
        return false;
    if (s->width < 1 || s->height < 1 || s->width > RFB_MAX_DIM || s->height > RFB_MAX_DIM) {
        return sim_errf(err, errlen, "volchip: drawable %dx%d outside 1..%d", s->width, s->height,
                       RFB_MAX_DIM);
    }
    return true;
}

static bool blocks_valid(const vx_state *s, const vx_block_geom *g, const vx_block_list *bl,
                         char *err, size_t errlen)
{
    return vx_block_list_check(g, s->format, bl, "volchip", err, errlen);
}

const dp_options dp_default_options = { DP_PATH_RASTERIZER, 0, NULL, false, false, false, false, false };

bool dp_options_valid(const dp_options *o, char *err, size_t errlen)
{
    if (o->path != DP_PATH_RASTERIZER && o->path != DP_PATH_ACCUMULATION) {
        return sim_errf(err, errlen, "volchip: unknown fragment path %d", (int)o->path);
    }
    if (o->threads < 0 || o->threads > DP_MAX_THREADS) {
        return sim_errf(err, errlen, "volchip: threads %d outside 0..%d", o->threads, DP_MAX_THREADS);
    }
    if (o->interleave && (o->interleave->nchips < 1 || o->interleave->nchips > 65535)) {
        return sim_errf(err, errlen, "volchip: interleave of %d chips outside 1..65535",
                       o->interleave->nchips);
    }
    return true;
}

void dp_work_free(dp_work *w)
{
    if (!w)
        return;
    free(w->blocks);
    free(w->frag_storage);
    memset(w, 0, sizeof *w);
}

bool dp_work_reset(dp_work *w, int nblocks, int nchips)
{
    if (w->nblocks != nblocks || w->nchips != nchips || !w->blocks) {
        dp_work_free(w);
        w->blocks = sim_calloc((size_t)(nblocks > 0 ? nblocks : 1), sizeof *w->blocks);
        w->frag_storage = sim_calloc((size_t)(nblocks > 0 ? nblocks : 1) * (size_t)nchips,
                                 sizeof *w->frag_storage);
        if (!w->blocks || !w->frag_storage) {
            dp_work_free(w);
            return false;
        }
        w->nblocks = nblocks;
        w->nchips = nchips;
    }
    memset(w->frag_storage, 0, (size_t)(nblocks > 0 ? nblocks : 1) * (size_t)nchips *
           sizeof *w->frag_storage);
    for (int b = 0; b < nblocks; b++) {
        w->blocks[b].block = b;
        w->blocks[b].voxels = 0;
        w->blocks[b].samples = 0;
        w->blocks[b].frags_per_chip = w->frag_storage + (size_t)b * (size_t)nchips;
    }
    w->voxels = w->samples = w->fragments = w->rays = 0;
    w->classified_blocks = w->fallback_rays = w->terminated_rays = 0;
    w->ortho_rays = w->ortho_refetched = 0;
    w->segment_spec = w->classify_spec = -1;
    w->alpha_exponent = w->alpha_exponent_wanted = 0;
    return true;
}

dp_ctx *dp_ctx_alloc(void)
{
    size_t a = _Alignof(dp_ctx), n = (sizeof(dp_ctx) + a - 1) / a * a;
    dp_ctx *x = sim_aligned_alloc(a, n);
    if (x)
        memset(x, 0, n);
    return x;
}

void dp_ctx_free(dp_ctx *x)
{
    dp_pool_stop(x);
    dp_ortho_free(x->orth);
    free(x->order);
    free(x->opos);
    free(x->rays);
    free(x->walk);
    free(x->flags);
    free(x->qnext);
    free(x->chipmap);
    free(x->zfirst);
    free(x->qhead);
    free(x->qtail);
    free(x->rlist);
    free(x->rnext);
    free(x->ftab);
    free(x->lutq);
    free(x->int_zero);
    free(x->zero_row);
    free(x->spec);
    rfb_destroy(x->acc);
    free(x->cur.q);
    for (int i = 0; i < DP_LRU_MAX; i++)
        free(x->lru[i].q);
    if (x->dec)
        for (int i = 0; i < x->ndec; i++)
            free(x->dec[i].buf);
    free(x->dec);
    free(x->decslot);
    for (int t = 0; t < DP_MAX_THREADS; t++) {
        free(x->thr[t].raw);
        free(x->thr[t].idx);
        free(x->thr[t].mrow);
        free(x->thr[t].lit_i);
        free(x->thr[t].lit_g);
        free(x->thr[t].lit_gm);
        free(x->thr[t].lit_e);
        free(x->thr[t].lit_n);
        free(x->thr[t].bsamples);
        free(x->thr[t].bfrags);
    }
}

/* Everything both modes need: geometry, rays, tile arrays, per-thread counters. */
VXenum dp_ctx_init(dp_ctx *x, const vx_state *s, const vx_block_list *bl, const dp_options *o,
                       char *err, size_t errlen)
{
    x->s = s;
    x->bl = bl;
    x->opt = *o;
    x->nt = o->threads == 0 ? DP_DEFAULT_THREADS : o->threads;
    x->nalloc = x->nt;              /* nt may drop later (dp_pool_start); the buffers stay */
    x->nchips = o->interleave ? o->interleave->nchips : 1;
    if (!state_valid(s, err, errlen))
        return VX_INVALID_OPERATION;
    if (!vx_block_geom_init(&x->g, s->nx, s->ny, s->nz, s->block)) {
        sim_errf(err, errlen, "volchip: bad block geometry (%dx%dx%d, block edge %d)", s->nx, s->ny,
                s->nz, s->block);
        return VX_INVALID_OPERATION;
    }
    if (!blocks_valid(s, &x->g, bl, err, errlen))
        return VX_INVALID_OPERATION;
    x->n[0] = s->nx; x->n[1] = s->ny; x->n[2] = s->nz;
    x->trilinear = s->interpolation != VX_NEAREST;
    x->umul = 1;
    for (int c = 0; c < 3; c++) {
        x->sp[c] = s->spacing[c];
        x->sprec[c] = 1.0 / s->spacing[c];
        int e;
        if (frexp(s->spacing[c], &e) != 0.5)
            x->umul = 0;
        x->cmaxi[c] = x->trilinear ? (x->n[c] > 1 ? x->n[c] - 2 : 0) : x->n[c] - 1;
    }
    x->step = s->ordering == VX_FRONT_TO_BACK ? 1 : -1;
    vx_rays_init(&x->rs, s);
    /* the ranges count_bound's error model needs (no underflow, no overflow) */
    x->count_fast = !o->exact_exits && x->rs.d >= 0x1p-100 && x->rs.d <= 0x1p30;
    for (int c = 0; c < 3; c++) {
        x->count_fast = x->count_fast && x->sp[c] >= 0x1p-100 && x->sp[c] <= 0x1p100;
        x->ccon[c] = x->sp[c] * ((double)x->cmaxi[c] + 2.0 * x->g.B + 2.0);
        /* no block skipped in one sample: v moves at most d |dir| / sp (1 + del) <= d / sp
        ** (1 + 2^-9) a sample (|dir| <= 1 + 3u), under B (the walk steps block by block) */
        x->count_fast = x->count_fast && x->rs.d * x->sprec[c] * (1.0 + 0x1p-9) + 0x1p-30 < (double)x->g.B;
    }
    int nb = x->g.count;
    for (int t = 0; t < x->nalloc; t++) {
        x->thr[t].tid = t;
        x->thr[t].bsamples = sim_calloc((size_t)nb, sizeof *x->thr[t].bsamples);
        x->thr[t].bfrags = sim_calloc((size_t)nb * (size_t)x->nchips, sizeof *x->thr[t].bfrags);
        if (!x->thr[t].bsamples || !x->thr[t].bfrags)
            goto oom;
    }
    x->order = sim_malloc((size_t)nb * sizeof *x->order);
    x->opos = sim_malloc((size_t)nb * sizeof *x->opos);
    x->qhead = sim_malloc((size_t)nb * sizeof *x->qhead);
    x->qtail = sim_malloc((size_t)nb * sizeof *x->qtail);
    if (!x->order || !x->opos || !x->qhead || !x->qtail)
        goto oom;
    return VX_NO_ERROR;
oom:
    sim_errf(err, errlen, "volchip: out of memory for %d blocks", nb);
    return VX_OUT_OF_MEMORY;
}

/* The counts into w; false (err set) when a block's fragments for one chip do
** not fit the timing model's 32-bit count: a sample distance absurdly small for
** the view, never silently wrapped. */
bool dp_collect_work(dp_ctx *x, dp_work *w, char *err, size_t errlen)
{
    for (int b = 0; b < x->g.count; b++) {
        dp_block_work *bw = &w->blocks[b];
        int lo[3], dim[3];
        vx_block_extent(&x->g, b, lo, dim);
        bw->voxels = x->bl->action[b] == VX_SKIP ? 0 : (uint64_t)dim[0] * dim[1] * dim[2];
        w->voxels += bw->voxels;
        for (int c = 0; c < x->nchips; c++) {
            uint64_t f = 0;
            for (int t = 0; t < x->nalloc; t++)
                f += x->thr[t].bfrags[(size_t)b * (size_t)x->nchips + (size_t)c];
            if (f > UINT32_MAX) {
                return sim_errf(err, errlen, "volchip: block %d sends %llu fragments to rasterizer "
                                "chip %d, more than the 2^32 - 1 a block's count holds (sample "
                                "distance %g too small for this view)", b, (unsigned long long)f, c,
                                x->rs.d);
            }
            bw->frags_per_chip[c] = (uint32_t)f;
            w->fragments += f;
        }
        for (int t = 0; t < x->nalloc; t++)
            bw->samples += x->thr[t].bsamples[b];
        w->samples += bw->samples;
    }
    for (int t = 0; t < x->nalloc; t++) {
        w->rays += x->thr[t].rays_hit;
        w->terminated_rays += x->thr[t].terminated;
        w->ortho_rays += x->thr[t].ortho_rays;
        w->ortho_refetched += x->thr[t].ortho_refetched;
    }
    w->classified_blocks = x->classified;
    w->fallback_rays = x->fallback;
    return true;
}

/* The pixels a draw visits: the viewport clipped to the drawable. */
void dp_draw_rect(const vx_state *s, int r[4])
{
    int64_t x0 = s->viewport[0], y0 = s->viewport[1];
    int64_t x1 = x0 + s->viewport[2], y1 = y0 + s->viewport[3];
    r[0] = (int)(x0 < 0 ? 0 : x0);
    r[1] = (int)(y0 < 0 ? 0 : y0);
    r[2] = (int)(x1 > s->width ? s->width : x1);
    r[3] = (int)(y1 > s->height ? s->height : y1);
}
