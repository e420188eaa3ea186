/*
** chips/volchip_datapath.c -- the volume chip's datapath, bit-true in fixed point
** (docs/datapath.md is the specification of every width and rounding): the
** public entry point dp_render_volume, which sets a draw up and runs it.
**
** Structure of a draw (each step's module in brackets):
**   1. validate everything that could fail, so a failing draw changes nothing
**      [volchip_ctx.c, volchip_decode.c];
**   2. compile the state into fixed-point tables: LUT at lut_bits with corrected
**      alpha, lighting constants, specular table [volchip_tables.c], fragment
**      operations, and pick the specialised loops [volchip_row.c, volchip_sample.c];
**   3. per image tile: set up every pixel's ray (api/vx_rays.c, the shared
**      definition), queue each ray at the block holding its first sample
**      [volchip_tile.c, volchip_walk.c];
**   4. visit the blocks in a view-consistent order [volchip_order.c]; for a block
**      whose queue holds a live ray, compute Q of the block + halo into a
**      block-local buffer [volchip_classify.c], then run every queued ray's samples
**      inside the block (its "segment") and move the ray to the queue of the block
**      of its next sample;
**   5. a ray whose next block was already visited (possible only in degenerate
**      views) is finished afterwards, ray by ray, with a small LRU of classified
**      blocks: per-pixel fragment order is always the sample order.
** The segments are a pure function of the ray, so dp_count_work (ray by ray, no
** colours: chips/volchip_count.c) produces the same per-block counts. The draw
** context all modules share is chips/volchip_ctx.h.
**
** Threads: at most 2 [volchip_pool.c]. Classification splits a block's slices,
** the ray phase splits the block's queue; a pixel is only ever touched by its
** own ray, and Q is a pure function of the voxel, so the image does not depend
** on scheduling.
*/
#include <stdlib.h>
#include "sim/alloc.h"
#include "chips/volchip_ctx.h"
#include "chips/volchip_fixed.h"
#include "sim/error.h"

uint32_t dp_lerp(uint32_t a, uint32_t b, uint32_t w, int weight_bits)
{
    uint32_t one = 1u << weight_bits;
    return (a * (one - w) + b * w + (one >> 1)) >> weight_bits;
}

uint64_t dp_rdiv_pow2m1(uint64_t x, int F)
{
    return rdiv_pow2m1(x, F);
}

/* Fast fragment path for the state, or generic (docs/datapath.md, "Fragment paths"). */
static int choose_mode(const rfb_ops *o, bool generic)
{
    if (generic || o->alpha_test || o->depth_write || !o->blend || !o->zero_noop)
        return DP_M_GENERIC;
    if (!(o->mask[0] && o->mask[1] && o->mask[2] && o->mask[3]))
        return DP_M_GENERIC;
    if (o->depth_test && o->depth_func != VX_LESS && o->depth_func != VX_LEQUAL &&
        o->depth_func != VX_ALWAYS)
        return DP_M_GENERIC;
    if (o->eq == VX_MAX)
        return DP_M_MAX;
    if (o->eq == VX_FUNC_ADD && o->src == VX_ONE_MINUS_DST_ALPHA && o->dst == VX_ONE)
        return DP_M_UNDER;
    if (o->eq == VX_FUNC_ADD && o->src == VX_ONE && o->dst == VX_ONE_MINUS_SRC_ALPHA)
        return DP_M_OVER;
    return DP_M_GENERIC;
}

/* generic_kernels: every shortcut of the inner loops that is only a speed-up
** off (u by division, the general lighting unit, Q by division), so the tests
** can hold each specialisation against the most general one. */
static void generic_kernels(dp_ctx *x)
{
    x->umul = 0;
    x->same_bits = false;
    if (x->lmode == DP_L_FAST)
        x->lmode = DP_L_GENERAL;
}

/* The fragment operations of the state and the fragment and depth modes (tiles
** of at most tw x th pixels); before the tables, which depend on the mode. */
static VXenum setup_fragments(dp_ctx *x, const dp_options *o, int tw, int th, char *err,
                              size_t errlen)
{
    const vx_state *s = x->s;
    rfb_ops_init(&x->ops, x->fb, s);
    bool generic = o->generic_fragments || o->generic_kernels;
    if (o->path == DP_PATH_ACCUMULATION) {
        vx_state sa = *s;
        sa.depth_test = false;
        for (int c = 0; c < 4; c++)
            sa.color_mask[c] = true;
        x->acc = rfb_create(tw, th, x->fb->color_bits, x->fb->z_bits, x->fb->subpixel_bits,
                           NULL, 0);
        x->zfirst = sim_malloc((size_t)tw * (size_t)th * sizeof *x->zfirst);
        if (!x->acc || !x->zfirst) {
            sim_errf(err, errlen, "volchip: out of memory for the accumulation buffer");
            return VX_OUT_OF_MEMORY;
        }
        rfb_ops_init(&x->ops_acc, x->acc, &sa);
        x->ops_final = x->ops;
        x->ops_final.alpha_test = false;
        x->ops_final.terminate = false;
        x->mode = choose_mode(&x->ops_acc, generic);
        x->zmode = x->ops_final.depth_test ? DP_Z_TRACK : DP_Z_NONE;
    } else {
        x->mode = choose_mode(&x->ops, generic);
        if (!x->ops.depth_test)
            x->zmode = DP_Z_NONE;
        else if (x->mode == DP_M_GENERIC)
            x->zmode = DP_Z_TEST;
        else
            x->zmode = x->ops.depth_func == VX_ALWAYS ? DP_Z_NONE : DP_Z_TEST;
        x->zle = x->ops.depth_func == VX_LEQUAL ? 1 : 0;
    }
    return VX_NO_ERROR;
}

/* The specialised loops for the modes and the tables (after dp_build_tables). */
static VXenum select_loops(dp_ctx *x, const dp_options *o, char *err, size_t errlen)
{
    if (o->generic_kernels)
        generic_kernels(x);
    if (!dp_row_select(x) || !dp_segment_select(x)) {
        sim_errf(err, errlen, "volchip: no specialised loop for this state");  /* a bug */
        return VX_INVALID_OPERATION;
    }
    return VX_NO_ERROR;
}

/* The buffers of the blocks in flight and of one tile (false: out of memory). */
static bool block_buffers(dp_ctx *x, int tw, int th)
{
    int B = x->g.B;
    size_t qcap = (size_t)(B + 1) * (B + 1) * (B + 1);
    size_t rcap = (size_t)(B + 3) * (B + 3) * (B + 3);
    x->cur.q = sim_malloc(qcap * sizeof *x->cur.q);
    if (!x->cur.q || !dp_tile_arrays(x, tw, th))
        return false;
    x->nlru = (int)(DP_LRU_BYTES / (qcap * sizeof(uint64_t)));
    if (x->nlru < 1) x->nlru = 1;
    if (x->nlru > DP_LRU_MAX) x->nlru = DP_LRU_MAX;
    for (int i = 0; i < x->nlru; i++) {
        x->lru[i].b = -1;
        x->lru[i].q = sim_malloc(qcap * sizeof *x->lru[i].q);
        if (!x->lru[i].q)
            return false;
    }
    for (int t = 0; t < x->nalloc; t++) {
        x->thr[t].raw = sim_malloc(rcap * sizeof *x->thr[t].raw);
        x->thr[t].idx = sim_malloc(rcap);
        x->thr[t].mrow = sim_malloc((size_t)B + 2);
        x->thr[t].lit_i = sim_malloc(((size_t)B + 2) * sizeof(int));
        x->thr[t].lit_g = sim_malloc(((size_t)B + 2) * 3 * sizeof(double));
        x->thr[t].lit_gm = sim_malloc(((size_t)B + 2) * sizeof(double));
        x->thr[t].lit_e = sim_malloc(((size_t)B + 2) * sizeof(uint64_t));
        x->thr[t].lit_n = sim_malloc(((size_t)B + 2) * 3 * sizeof(int64_t));
        if (!x->thr[t].raw || !x->thr[t].idx || !x->thr[t].mrow || !x->thr[t].lit_i ||
            !x->thr[t].lit_g || !x->thr[t].lit_gm || !x->thr[t].lit_e || !x->thr[t].lit_n)
            return false;
    }
    return true;
}

/* Every tile of rect, in rows; the second host thread runs. */
static void draw_tiles(dp_ctx *x, const int rect[4], int32_t *defer)
{
    dp_pool_start(x);
    for (int y = rect[1]; y < rect[3] && !x->oom; y += DP_TILE)
        for (int xx = rect[0]; xx < rect[2] && !x->oom; xx += DP_TILE) {
            x->tx0 = xx;
            x->ty0 = y;
            x->tw = rect[2] - xx < DP_TILE ? rect[2] - xx : DP_TILE;
            x->th = rect[3] - y < DP_TILE ? rect[3] - y : DP_TILE;
            x->np = (size_t)x->tw * (size_t)x->th;
            if (x->acc) {       /* the accumulator covers the tile */
                x->acc->w = x->tw;
                x->acc->h = x->th;
            }
            dp_tile_chipmap(x);
            dp_render_tile(x, defer);
        }
    dp_pool_stop(x);
}

VXenum dp_render_volume(raster_fb *fb, const vx_state *s, const vx_block_list *bl,
                        const dp_precision *p, const dp_options *opt, dp_work *work,
                        char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!fb || !s || !bl || !p) {
        sim_errf(err, errlen, "volchip: NULL frame buffer, state, block list or precision");
        return VX_INVALID_VALUE;
    }
    const dp_options *o = opt ? opt : &dp_default_options;
    if (!dp_precision_check(p, err, errlen) || !dp_options_valid(o, err, errlen))
        return VX_INVALID_VALUE;
    if (fb->color_bits != (int)p->color_bits || fb->z_bits != (int)p->z_bits) {
        sim_errf(err, errlen, "volchip: frame buffer has %d colour / %d z bits, precision says"
                " %d / %d", fb->color_bits, fb->z_bits, (int)p->color_bits, (int)p->z_bits);
        return VX_INVALID_VALUE;
    }
    dp_ctx *x = dp_ctx_alloc();
    if (!x) {
        sim_errf(err, errlen, "volchip: out of memory");
        return VX_OUT_OF_MEMORY;
    }
    x->p = *p;
    x->fb = fb;
    x->render = true;
    x->cur.b = -1;
    VXenum e = dp_ctx_init(x, s, bl, o, err, errlen);
    if (e == VX_NO_ERROR && (fb->w != s->width || fb->h != s->height)) {
        sim_errf(err, errlen, "volchip: frame buffer %dx%d is not the drawable %dx%d", fb->w, fb->h,
                s->width, s->height);
        e = VX_INVALID_VALUE;
    }
    if (e == VX_NO_ERROR)
        e = dp_prepare_decode(x, err, errlen);
    if (e == VX_NO_ERROR && work && !dp_work_reset(work, x->g.count, x->nchips)) {
        sim_errf(err, errlen, "volchip: out of memory for the work counts");
        e = VX_OUT_OF_MEMORY;
    }
    if (e != VX_NO_ERROR) {
        dp_ctx_free(x);
        free(x);
        return e;
    }
    int rect[4];
    dp_draw_rect(s, rect);
    bool any = x->rs.ok && rect[0] < rect[2] && rect[1] < rect[3];
    if (any) {
        int tw = rect[2] - rect[0] < DP_TILE ? rect[2] - rect[0] : DP_TILE;
        int th = rect[3] - rect[1] < DP_TILE ? rect[3] - rect[1] : DP_TILE;
        e = setup_fragments(x, o, tw, th, err, errlen);
        if (e != VX_NO_ERROR)
            goto done;
        if (!dp_build_tables(x, err, errlen) || !dp_compute_order(x)) {
            e = VX_OUT_OF_MEMORY;
            sim_errf(err, errlen, "volchip: out of memory for the draw tables");
            goto done;
        }
        x->WS = 1u << p->weight_bits;
        e = select_loops(x, o, err, errlen);
        if (e != VX_NO_ERROR)
            goto done;
        if (!block_buffers(x, tw, th))
            goto oom;
        int32_t *defer = sim_malloc((size_t)tw * (size_t)th * sizeof *defer);
        if (!defer)
            goto oom;
        draw_tiles(x, rect, defer);
        free(defer);
        if (x->oom)
            goto oom;
    }
    if (work && !dp_collect_work(x, work, err, errlen))
        e = VX_INVALID_VALUE;
    if (work && e == VX_NO_ERROR) {
        uint64_t segments = 0;
        for (int t = 0; t < x->nalloc; t++)
            segments += x->thr[t].segments;
        work->segment_spec = segments > 0 ? x->segment_spec : -1;
        work->classify_spec = x->classified > 0 ? x->classify_spec : -1;
        work->alpha_exponent = x->aexp;
        work->alpha_exponent_wanted = x->aexp_wanted;
    }
    goto done;
oom:
    e = VX_OUT_OF_MEMORY;
    sim_errf(err, errlen, "volchip: out of memory for the block buffers");
done:
    dp_ctx_free(x);
    free(x);
    return e;
}
