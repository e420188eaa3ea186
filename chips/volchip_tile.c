/*
** chips/volchip_tile.c -- one image tile of a draw: every pixel's ray set up and
** queued at its first block; blocks visited in order, each classified and its
** rays' segments sampled; rays that come out of order finished one by one.
*/
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include "sim/alloc.h"
#include "chips/volchip_ctx.h"
#include "api/vx_blocks.h"
#include "api/vx_rays.h"

static inline int pixel_chip(const dp_ctx *x, size_t pix)
{
    return x->chipmap ? x->chipmap[pix] : 0;
}

/* Window z of the ray's nearest sample (accumulation path without a contribution). */
static uint32_t nearest_z(const dp_ctx *x, const dp_ray *r)
{
    double t = (double)r->k0 * x->rs.d;
    return dp_window_z(x, r->a[0] + t * r->dir[0], r->a[1] + t * r->dir[1], r->a[2] + t * r->dir[2]);
}

/* The ray's last segment is done: on the accumulation path its pixel leaves the
** accumulator as one fragment, counted at the block of its last sample. */
static void ray_finished(dp_ctx *x, dp_thread *t, size_t pix, int b)
{
    x->flags[pix] |= DP_F_DONE;
    if (x->opt.path != DP_PATH_ACCUMULATION)
        return;
    t->bfrags[(size_t)b * (size_t)x->nchips + (size_t)pixel_chip(x, pix)]++;
    if (!x->render)
        return;
    const uint16_t *a = x->acc->rgba + 4 * pix;
    uint32_t c[4] = { a[0], a[1], a[2], a[3] };
    uint32_t z = 0;
    if (x->ops_final.depth_test)
        z = (x->flags[pix] & DP_F_ZSET) ? x->zfirst[pix] : nearest_z(x, &x->rays[pix]);
    int px = x->tx0 + (int)(pix % (size_t)x->tw), py = x->ty0 + (int)(pix / (size_t)x->tw);
    rfb_fragment(x->fb, &x->ops_final, px, py, c, z);
}

/* The ray's segment in its current block (classified into q, or NULL when only
** counting): count it, sample it if the ray is live, step to the next block.
** Returns that block, or -1 when the ray is finished. */
static int ray_block(dp_ctx *x, dp_thread *t, size_t pix, const dp_qbuf *q)
{
    const dp_ray *r = &x->rays[pix];
    dp_walk *w = &x->walk[pix];
    int b = dp_block_of(x, w->bc);
    long kexit = dp_walk_exit(x, w);
    long ka = w->kcur, kb = kexit - x->step;
    uint64_t n = (uint64_t)(x->step > 0 ? kb - ka + 1 : ka - kb + 1);
    t->bsamples[b] += n;
    if (x->opt.path == DP_PATH_RASTERIZER)
        t->bfrags[(size_t)b * (size_t)x->nchips + (size_t)pixel_chip(x, pix)] += n;
    if (x->render && q && (x->flags[pix] & DP_F_LIVE) &&
        !(q->zero && (x->acc ? x->ops_acc.zero_noop : x->ops.zero_noop))) {
        dp_segctx sc = { x, t, q, pix, x->tx0 + (int)(pix % (size_t)x->tw),
                         x->ty0 + (int)(pix / (size_t)x->tw) };
        x->segment(&sc, ka, kb);
        t->segments++;
    }
    if (!dp_walk_advance(x, r, w, kexit)) {
        ray_finished(x, t, pix, b);
        return -1;
    }
    return dp_block_of(x, w->bc);
}

static void phase_segments(dp_ctx *x, int tid)
{
    dp_thread *t = &x->thr[tid];
    for (;;) {
        int c = atomic_fetch_add_explicit(&x->chunk, DP_CHUNK, memory_order_relaxed);
        if (c >= x->nr)
            break;
        int e = c + DP_CHUNK < x->nr ? c + DP_CHUNK : x->nr;
        for (int i = c; i < e; i++)
            x->rnext[i] = ray_block(x, t, (size_t)x->rlist[i], x->phase_q);
    }
}

/* Rays of the tile: the shared definition (api/vx_rays.c), then the first block. */
static void phase_setup(dp_ctx *x, int tid)
{
    dp_thread *t = &x->thr[tid];
    int y0 = x->th * tid / x->nt, y1 = x->th * (tid + 1) / x->nt;
    for (int ty = y0; ty < y1; ty++)
        for (int tx = 0; tx < x->tw; tx++) {
            size_t pix = (size_t)ty * (size_t)x->tw + (size_t)tx;
            vx_ray vr;
            vx_ray_for_pixel(&x->rs, x->tx0 + tx, x->ty0 + ty, &vr);
            dp_ray *r = &x->rays[pix];
            memcpy(r->a, vr.a, sizeof r->a);
            memcpy(r->dir, vr.dir, sizeof r->dir);
            r->k0 = vr.k0;
            r->k1 = vr.k1;
            x->qnext[pix] = -1;
            if (vr.k1 < vr.k0) {
                x->flags[pix] = DP_F_DONE;
                continue;
            }
            x->flags[pix] = DP_F_LIVE;
            memset(r->rem, 0, sizeof r->rem);
            t->rays_hit++;
            dp_walk_start(x, r, &x->walk[pix]);
        }
}

static void enqueue(dp_ctx *x, int b, int32_t pix)
{
    x->qnext[pix] = -1;
    if (x->qtail[b] >= 0)
        x->qnext[x->qtail[b]] = pix;
    else
        x->qhead[b] = pix;
    x->qtail[b] = pix;
}

static int cmp_i32(const void *a, const void *b)
{
    int32_t p = *(const int32_t *)a, q = *(const int32_t *)b;
    return (p > q) - (p < q);
}

/* The classified block b from the small LRU (classified on a miss, one thread). */
static dp_qbuf *lru_get(dp_ctx *x, int b)
{
    int victim = 0;
    for (int i = 0; i < x->nlru; i++) {
        if (x->lru[i].b == b) {
            x->lru[i].use = ++x->tick;
            return &x->lru[i];
        }
        if (x->lru[i].use < x->lru[victim].use)
            victim = i;
    }
    dp_qbuf *q = &x->lru[victim];
    dp_classify_block(x, b, q, false);
    q->use = ++x->tick;
    return q;
}

/* One tile: set up rays, then blocks in traversal order, then out-of-order rays. */
void dp_render_tile(dp_ctx *x, int32_t *defer)
{
    dp_run_phase(x, phase_setup);
    if (x->acc) {
        uint16_t v = (x->s->blend && x->s->blend_equation == VX_MIN) ? (uint16_t)x->acc->cmax : 0;
        for (size_t i = 0; i < 4 * x->np; i++)
            x->acc->rgba[i] = v;
    }
    for (int b = 0; b < x->g.count; b++)
        x->qhead[b] = x->qtail[b] = -1;
    for (size_t pix = 0; pix < x->np; pix++)
        if (!(x->flags[pix] & DP_F_DONE))
            enqueue(x, dp_block_of(x, x->walk[pix].bc), (int32_t)pix);
    int ndefer = 0;
    for (int oi = 0; oi < x->g.count && !x->oom; oi++) {
        int b = x->order[oi];
        if (x->qhead[b] < 0)
            continue;
        x->nr = 0;
        bool live = false;
        for (int32_t r = x->qhead[b]; r >= 0; r = x->qnext[r]) {
            x->rlist[x->nr++] = r;
            live |= (x->flags[r] & DP_F_LIVE) != 0;
        }
        x->qhead[b] = x->qtail[b] = -1;
        x->phase_q = NULL;
        if (live) {
            dp_classify_block(x, b, &x->cur, true);
            x->phase_q = &x->cur;
        }
        atomic_store_explicit(&x->chunk, 0, memory_order_relaxed);
        dp_run_phase(x, phase_segments);
        for (int i = 0; i < x->nr; i++) {
            int nb = x->rnext[i];
            if (nb < 0)
                continue;
            if (x->opos[nb] > oi)
                enqueue(x, nb, x->rlist[i]);
            else
                defer[ndefer++] = x->rlist[i];      /* its next block was visited already */
        }
    }
    /* Rays whose blocks came out of order (degenerate views) finish ray by ray. */
    qsort(defer, (size_t)ndefer, sizeof *defer, cmp_i32);
    x->fallback += (uint64_t)ndefer;
    for (int i = 0; i < ndefer && !x->oom; i++) {
        size_t pix = (size_t)defer[i];
        while (!(x->flags[pix] & DP_F_DONE)) {
            const dp_qbuf *q = NULL;
            if (x->flags[pix] & DP_F_LIVE)
                q = lru_get(x, dp_block_of(x, x->walk[pix].bc));
            ray_block(x, &x->thr[0], pix, q);
        }
    }
}

bool dp_tile_arrays(dp_ctx *x, int maxw, int maxh)
{
    size_t np = (size_t)maxw * (size_t)maxh;
    x->rays = sim_malloc(np * sizeof *x->rays);
    x->walk = sim_malloc(np * sizeof *x->walk);
    x->flags = sim_malloc(np);
    x->qnext = sim_malloc(np * sizeof *x->qnext);
    x->rlist = sim_malloc(np * sizeof *x->rlist);
    x->rnext = sim_malloc(np * sizeof *x->rnext);
    if (x->opt.interleave)
        x->chipmap = sim_malloc(np * sizeof *x->chipmap);
    return x->rays && x->walk && x->flags && x->qnext && x->rlist && x->rnext &&
           (!x->opt.interleave || x->chipmap);
}

void dp_tile_chipmap(dp_ctx *x)
{
    if (!x->chipmap)
        return;
    const rfb_interleave *il = x->opt.interleave;
    for (int ty = 0; ty < x->th; ty++)
        for (int tx = 0; tx < x->tw; tx++) {
            int c = il->chip_of ? il->chip_of(il->ctx, x->tx0 + tx, x->ty0 + ty) : 0;
            x->chipmap[(size_t)ty * (size_t)x->tw + (size_t)tx] =
                (uint16_t)(c < 0 ? 0 : c >= il->nchips ? il->nchips - 1 : c);
        }
}

/* Sum the threads' counters into the work record. */
