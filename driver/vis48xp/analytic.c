/*
** driver/vis48xp/analytic.c -- the analytic fidelity (see analytic.h and
** docs/analytic.md, which gives every equation below with its parameter keys).
**
** No event simulation. Each call of a frame is one item on a timeline of
** resource clocks (host CPU, bus, volume chipsets, rasterizers, geometry path):
** an item starts on a resource when the resource is free and the item's inputs
** are there, holds it for its demand (work over capacity, from the parameters
** the event models use), and ends when its slowest resource is done plus the
** fill and drain latencies of its pipeline. The texture RAM's block cache is an
** LRU (or FIFO) model of its slots, kept across frames: the one per-block
** structure. A frame lasts from the previous frame's close to its own last item's
** end; its report has the event simulation's keys, busy fractions being demand
** over that duration, and the same bottleneck rule decides its cause.
*/
#include "driver/vis48xp/analytic.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bus/gsc.h"
#include "chips/chip2d.h"
#include "chips/concentrator.h"
#include "chips/distributor.h"
#include "chips/geometry.h"
#include "chips/lightchip.h"
#include "chips/lutmem.h"
#include "sim/convert.h"

#define PS 1e12

/* ---- the block cache: slots, a tag hash, a recency list ---- */

typedef struct an_slot {
    const void *ptr;
    int         block;
    int32_t     hnext;          /* hash chain */
    int32_t     prev, next;     /* recency list: head most recent */
    double      ready;          /* its data is in the texture RAM (its DMA's end) */
} an_slot;

typedef struct an_cache {
    const texchip *tex;         /* the texture chips it models (a new one flushes it) */
    int32_t       *bucket;
    uint32_t       mask;
    an_slot       *slot;
    int32_t        cap, used, head, tail;
    bool           fifo;        /* texchip.policy=fifo: order of loading, not of use */
} an_cache;

/* ---- what each frame's window saw of each resource (its report) ----
** Every figure is a double so one helper adds to any of them: busy times in ps
** (intervals split at the windows' bounds), counts at the time they happen. */

typedef struct an_frame {
    /* host */
    double setup_ps, scan_ps, cmd_ps, irq_ps, wait_ps;
    double draws, commands, interrupts, handlers, dma_blocks, dma_bytes, pio_bytes, luts;
    /* bus */
    double bus_ps;
    double bytes_pio, bytes_dma, trans_pio, trans_dma, tenures, xfers_pio, xfers_dma;
    /* volume chipsets */
    double vol_ps[VOLCHIP_MAX_CHIPSETS], vol_stall_ps[VOLCHIP_MAX_CHIPSETS];
    double vol_blocks[VOLCHIP_MAX_CHIPSETS];
    double stall_data_ps, stall_raster_ps, stall_order_ps, stall_texram_ps;
    double voxels, samples, fragments, decoded, setup_cycles, accum, lut_bound, jobs;
    double voxels_win;          /* voxels worked through, spread over each block's time */
    /* texture RAM */
    double tex_ps;
    double hits, misses, loads, bytes_loaded, evictions, reads, bytes_read, tex_items;
    /* rasterizers */
    double ras_ps[RASTER_MAX_CHIPS], ras_items[RASTER_MAX_CHIPS];
    double pixels, frags, clear_pixels, setups, batches;
    /* geometry path */
    double dist_ps, conc_ps, c2d_ps, light_ps[16], light_items[16];
    double g_batches, g_cmds, g_tris, g_verts, g_strips, g_pixels, g_dma_bytes;
    double dist_items, conc_items, c2d_items;
} an_frame;

/* A frame's window: from the previous frame's close to its own (+inf while the
** frame is being issued; fixed when it is swapped: its items' last end). */
typedef struct an_window {
    double   lo, hi, end;       /* end: its items' last end so far */
    bool     swapped;
    an_frame f;
} an_window;

#define F(field) offsetof(an_frame, field)

struct drv_analytic {
    drv_machine *m;
    an_cache     cache;
    /* The timeline, absolute ps since the run began: when each resource is free. */
    double       now;           /* the simulated time the host's issuing has reached */
    double       host_t;        /* the host CPU */
    double       bus_t;         /* the bus (its DMA queue, in submission order) */
    double       tex_t;         /* the texture RAM's reads */
    double       ld_clock;      /* the load port's writes into it */
    double       ld_backlog;    /* the loads passed by reads so far are written by then */
    double      *ld_t, *ld_d;   /* loads not yet passed by a read: arrival, end (a queue) */
    size_t       ld_head, ld_n, ld_cap;
    double       geom_t;        /* the geometry path (distributor .. concentrator) */
    double       set_t[VOLCHIP_MAX_CHIPSETS];   /* each chipset */
    bool         set_run[VOLCHIP_MAX_CHIPSETS]; /* it has run a block (set-up overlap) */
    double      *ras_q;         /* per rasterizer chip, its last queue_depth batches' ends (ring) */
    size_t       ras_depth;
    uint64_t     ras_n[RASTER_MAX_CHIPS];       /* batches ever given to each chip */
    double       ras_gate;      /* the last item's last batch reached the rasterizers */
    double      *fifo;          /* starts of the last fifo_commands commands (ring) */
    size_t       fifo_cap;
    uint64_t     ncmd;          /* commands ever issued */
    double       irq_start, irq_end;            /* the last interrupt handler run */
    bool         irq_any;       /* there was one */
    double       lut_ready;     /* the LUT the chipsets need is loaded */
    double       draws_end;     /* every volume draw so far is done */
    size_t       rr;            /* the next chipset, round robin over the command stream */
    /* the draw's commands waiting in their chipsets' queues (struct an_pend) */
    struct an_pend *pend;
    bool        *placed;        /* per command of the draw: started */
    size_t       npend, cap_pend;
    int32_t      q_head[VOLCHIP_MAX_CHIPSETS], q_tail[VOLCHIP_MAX_CHIPSETS];
    int          light_rr;      /* the next lighting chip */
    /* the open frames' windows, oldest first; the last is the frame being issued */
    an_window   *win;
    size_t       nwin, cap_win;
    uint64_t     reported;      /* frames reported so far */
    /* unloaded transfer times, by size (the sizes repeat) */
    uint64_t     dma_key, pio_key;
    double       dma_val, pio_val;
};

/* ---- small helpers ---- */

static double ceil_div(double a, double b)
{
    return ceil(a / b);
}

static double maxd(double a, double b)
{
    return a > b ? a : b;
}

/* Cycles of clock hz, in ps. */
static double cyc_ps(double cycles, uint64_t hz)
{
    return cycles * PS / (double)hz;
}

static double dma_ps(drv_analytic *a, uint64_t bytes)
{
    if (bytes != a->dma_key) {
        a->dma_key = bytes;
        a->dma_val = (double)gsc_transfer_ps(&a->m->bus_p, GSC_DMA, bytes);
    }
    return a->dma_val;
}

static double pio_ps(drv_analytic *a, uint64_t bytes)
{
    if (bytes != a->pio_key) {
        a->pio_key = bytes;
        a->pio_val = (double)gsc_transfer_ps(&a->m->bus_p, GSC_PIO, bytes);
    }
    return a->pio_val;
}

/* ---- the windows: every figure lands in the window of the time it happens ---- */

static double *field(an_window *w, size_t off)
{
    return (double *)((char *)&w->f + off);
}

/* The window holding time t (before the oldest open one: the oldest). */
static an_window *window_at(drv_analytic *a, double t)
{
    for (size_t i = a->nwin; i-- > 1;)
        if (t >= a->win[i].lo)
            return &a->win[i];
    return &a->win[0];
}

/* v more of the figure at off, at time t. */
static void acc_at(drv_analytic *a, size_t off, double t, double v)
{
    *field(window_at(a, t), off) += v;
}

/* amount spread evenly over [t0, t1], each window taking its part. */
static void acc_spread(drv_analytic *a, size_t off, double t0, double t1, double amount)
{
    if (!(t1 > t0)) {
        acc_at(a, off, t1, amount);
        return;
    }
    for (size_t i = 0; i < a->nwin; i++) {
        an_window *w = &a->win[i];
        double lo = i == 0 ? -HUGE_VAL : w->lo, hi = i + 1 == a->nwin ? HUGE_VAL : w->hi;
        double x0 = t0 > lo ? t0 : lo, x1 = t1 < hi ? t1 : hi;
        if (x1 > x0)
            *field(w, off) += amount * (x1 - x0) / (t1 - t0);
    }
}

/* The resource at off was busy over [t0, t1]. */
static void acc_busy(drv_analytic *a, size_t off, double t0, double t1)
{
    if (t1 > t0)
        acc_spread(a, off, t0, t1, t1 - t0);
}

/* An item of the issuing frame ends at t. */
static void item_end(drv_analytic *a, double t)
{
    an_window *w = &a->win[a->nwin - 1];
    if (t > w->end)
        w->end = t;
}

/* A transfer on the bus ending at t: its bytes, transactions and tenures. */
static void bus_count(drv_analytic *a, gsc_master who, uint64_t bytes, double t)
{
    const gsc_params *p = &a->m->bus_p;
    double b = (double)bytes;
    if (who == GSC_PIO) {
        acc_at(a, F(bytes_pio), t, b);
        acc_at(a, F(trans_pio), t, ceil_div(b, (double)p->pio_write_bytes));
        acc_at(a, F(tenures), t, ceil_div(b, (double)p->pio_tenure_bytes));
        acc_at(a, F(xfers_pio), t, 1);
    } else {
        acc_at(a, F(bytes_dma), t, b);
        acc_at(a, F(trans_dma), t, ceil_div(b, (double)p->dma_burst_bytes));
        acc_at(a, F(tenures), t, ceil_div(b, (double)p->dma_tenure_bytes));
        acc_at(a, F(xfers_dma), t, 1);
    }
}

/* A PIO transfer of dt from t: the arbiter gives PIO priority at tenure
** boundaries, so it does not queue behind the DMA already submitted; the DMA
** queue moves back by its length. */
static void pio_take(drv_analytic *a, double t, double dt, uint64_t bytes)
{
    a->bus_t = a->bus_t > t ? a->bus_t + dt : t + dt;
    acc_busy(a, F(bus_ps), t, t + dt);
    bus_count(a, GSC_PIO, bytes, t + dt);
}

/* A DMA transfer of bytes, queued at t behind the bus's earlier work: its end. */
static double dma_take(drv_analytic *a, double t, uint64_t bytes)
{
    double b0 = maxd(a->bus_t, t);
    a->bus_t = b0 + dma_ps(a, bytes);
    acc_busy(a, F(bus_ps), b0, a->bus_t);
    bus_count(a, GSC_DMA, bytes, a->bus_t);
    return a->bus_t;
}

/* Chip k of the rasterizers takes a batch of dt at t (or when it is free):
** returns its end. Its ring keeps the last queue_depth ends (back-pressure). */
static double ras_take(drv_analytic *a, int k, double t, double dt)
{
    double *q = a->ras_q + (size_t)k * a->ras_depth;
    double last = a->ras_n[k] ? q[(a->ras_n[k] - 1) % a->ras_depth] : 0;
    double end = (t > last ? t : last) + dt;
    q[a->ras_n[k]++ % a->ras_depth] = end;
    acc_busy(a, F(ras_ps) + (size_t)k * sizeof(double), end - dt, end);
    acc_at(a, F(ras_items) + (size_t)k * sizeof(double), end, 1);
    return end;
}

/* When chip k has room for one more batch: the end of the batch queue_depth back. */
static double ras_room(const drv_analytic *a, int k)
{
    uint64_t n = a->ras_n[k];
    return n >= a->ras_depth ? a->ras_q[(size_t)k * a->ras_depth + (n - a->ras_depth) % a->ras_depth] : 0;
}

/* ---- the cache model ---- */

static uint32_t tag_hash(const void *ptr, int block)
{
    uint64_t h = (uint64_t)(uintptr_t)ptr * 0x9e3779b97f4a7c15ull ^ (uint64_t)(uint32_t)block * 0xc2b2ae3d27d4eb4full;
    return (uint32_t)(h >> 32);
}

static void cache_free(an_cache *c)
{
    free(c->bucket);
    free(c->slot);
    memset(c, 0, sizeof *c);
}

/* Empty, with the slots of texture chips t; false without memory. */
static bool cache_reset(an_cache *c, const texchip *t, bool fifo)
{
    int32_t cap = (int32_t)texchip_capacity(t);
    if (cap != c->cap) {
        cache_free(c);
        uint32_t nb = 64;
        while (nb < 2u * (uint32_t)cap)
            nb *= 2;
        c->bucket = malloc(sizeof *c->bucket * nb);
        c->slot = malloc(sizeof *c->slot * (size_t)(cap > 0 ? cap : 1));
        if (!c->bucket || !c->slot) {
            cache_free(c);
            return false;
        }
        c->mask = nb - 1;
        c->cap = cap;
    }
    for (uint32_t i = 0; i <= c->mask; i++)
        c->bucket[i] = -1;
    c->tex = t;
    c->used = 0;
    c->head = c->tail = -1;
    c->fifo = fifo;
    return true;
}

static void list_unlink(an_cache *c, int32_t i)
{
    an_slot *s = &c->slot[i];
    if (s->prev >= 0) c->slot[s->prev].next = s->next; else c->head = s->next;
    if (s->next >= 0) c->slot[s->next].prev = s->prev; else c->tail = s->prev;
}

static void list_front(an_cache *c, int32_t i)
{
    an_slot *s = &c->slot[i];
    s->prev = -1;
    s->next = c->head;
    if (c->head >= 0)
        c->slot[c->head].prev = i;
    c->head = i;
    if (c->tail < 0)
        c->tail = i;
}

/* One reference: its slot; *hit says whether it was there. A miss takes a free
** slot or the victim (the least recently used, or under fifo the oldest loaded);
** *evicted says which. */
static int32_t cache_ref(an_cache *c, const void *ptr, int block, bool *hit, bool *evicted)
{
    uint32_t h = tag_hash(ptr, block) & c->mask;
    for (int32_t i = c->bucket[h]; i >= 0; i = c->slot[i].hnext)
        if (c->slot[i].block == block && c->slot[i].ptr == ptr) {
            if (!c->fifo && c->head != i) {
                list_unlink(c, i);
                list_front(c, i);
            }
            *hit = true;
            return i;
        }
    int32_t v;
    *evicted = false;
    if (c->used < c->cap) {
        v = c->used++;
    } else {
        v = c->tail;
        list_unlink(c, v);
        uint32_t vh = tag_hash(c->slot[v].ptr, c->slot[v].block) & c->mask;
        int32_t *pp = &c->bucket[vh];
        while (*pp != v)
            pp = &c->slot[*pp].hnext;
        *pp = c->slot[v].hnext;
        *evicted = true;
    }
    c->slot[v].ptr = ptr;
    c->slot[v].block = block;
    c->slot[v].hnext = c->bucket[h];
    c->bucket[h] = v;
    list_front(c, v);
    *hit = false;
    return v;
}

/* ---- life cycle ---- */

/* A new window for the frame now being issued, from lo; false without memory. */
static bool window_open(drv_analytic *a, double lo)
{
    if (a->nwin == a->cap_win) {
        size_t ncap = a->cap_win ? 2 * a->cap_win : 4;
        an_window *w = realloc(a->win, sizeof *w * ncap);
        if (!w)
            return false;
        a->win = w;
        a->cap_win = ncap;
    }
    an_window *w = &a->win[a->nwin++];
    memset(w, 0, sizeof *w);
    w->lo = w->end = lo;
    w->hi = HUGE_VAL;
    return true;
}

drv_analytic *drv_an_create(drv_machine *m, char *err, size_t errlen)
{
    drv_analytic *a = calloc(1, sizeof *a);
    if (!a) {
        snprintf(err, errlen, "vis48xp: out of memory for the analytic model");
        return NULL;
    }
    a->m = m;
    a->dma_key = a->pio_key = UINT64_MAX;
    a->ras_depth = (size_t)m->raster_p.queue_depth;
    a->fifo_cap = (size_t)(m->drv.fifo_commands ? m->drv.fifo_commands : 1);
    a->ras_q = calloc((size_t)raster_nchips(m->raster) * a->ras_depth, sizeof *a->ras_q);
    a->fifo = calloc(a->fifo_cap, sizeof *a->fifo);
    if (!a->ras_q || !a->fifo || !window_open(a, 0)) {
        drv_an_destroy(a);
        snprintf(err, errlen, "vis48xp: out of memory for the analytic model");
        return NULL;
    }
    return a;
}

void drv_an_destroy(drv_analytic *a)
{
    if (!a)
        return;
    cache_free(&a->cache);
    free(a->ras_q);
    free(a->fifo);
    free(a->win);
    free(a->pend);
    free(a->placed);
    free(a->ld_t);
    free(a->ld_d);
    free(a);
}

/* ---- the geometry path: clears and triangle batches ---- */

/* An item through the geometry path: DMA of its commands (bus), then the
** distributor, one unit (a lighting chip or the 2D chip) and the concentrator,
** then the rasterizers in API order. Each stage's demand whole and for one
** command (the pipeline's fill); ras[k]: rasterizer chip k's. */
typedef struct an_geom_item {
    double dma_ps, dist_ps, unit_ps, conc_ps;       /* demands, the unit the busiest chip's */
    double dma1, dist1, unit1, conc1, ras1;         /* one command's */
    double ras[RASTER_MAX_CHIPS];
} an_geom_item;

/* Places the item; returns [*t0, *t1], the span its stage demands are spread over. */
static void geom_item(drv_analytic *a, const an_geom_item *g, double *t0, double *t1)
{
    drv_machine *m = a->m;
    int nchips = raster_nchips(m->raster);
    double start = a->host_t;                   /* the call is made when the host is free */
    double bus0 = maxd(start, a->bus_t);
    double geo0 = maxd(start, a->geom_t);
    /* The stages overlap command by command: the slowest sets the pace, the
    ** others add one command's time (fill and drain). */
    double stagew = maxd(g->dist_ps, maxd(g->unit_ps, g->conc_ps));
    double stage1 = maxd(g->dist1, maxd(g->unit1, g->conc1));
    double fill = g->dma1 + g->dist1 + g->unit1 + g->conc1;
    double conc_end = maxd(bus0 + g->dma_ps + fill - g->dma1, geo0 + stagew + fill - stage1);
    a->bus_t = bus0 + g->dma_ps;
    acc_busy(a, F(bus_ps), bus0, a->bus_t);
    /* The rasterizers take it in API order, after the previous item's last batch. */
    double ras0 = maxd(bus0 + fill, a->ras_gate), end = conc_end + g->ras1;
    /* its last batch is accepted once the concentrator has it and every chip has room */
    double accepted = maxd(conc_end, ras0);
    for (int k = 0; k < nchips; k++)
        accepted = maxd(accepted, ras_room(a, k));
    for (int k = 0; k < nchips; k++)
        end = maxd(end, ras_take(a, k, ras0, g->ras[k]));
    a->geom_t = conc_end;
    a->ras_gate = accepted;
    item_end(a, end);
    if (!m->drv.pipeline)
        a->host_t = maxd(a->host_t, end);
    a->now = maxd(a->now, a->host_t);
    *t0 = bus0;
    *t1 = conc_end;
}

void drv_an_clear(drv_analytic *a, int width, int height)
{
    drv_machine *m = a->m;
    const distributor_params *dp = geom_distributor_params(m->geom);
    const chip2d_params *cp = geom_chip2d_params(m->geom);
    const concentrator_params *kp = geom_concentrator_params(m->geom);
    int nchips = raster_nchips(m->raster);
    uint32_t pix[RASTER_MAX_CHIPS] = { 0 };
    uint64_t px = raster_count_rect(m->raster, 0, 0, width, height, pix);
    uint64_t bytes = dp->command_bytes + GEOM_2D_BYTES;
    an_geom_item g;
    memset(&g, 0, sizeof g);
    g.dma_ps = g.dma1 = dma_ps(a, bytes);
    g.dist_ps = g.dist1 = cyc_ps((double)distributor_cycles(dp, bytes), dp->clock_hz);
    g.unit_ps = g.unit1 = cyc_ps((double)chip2d_cycles(cp, CHIP2D_FILL, px), cp->clock_hz);
    g.conc_ps = g.conc1 = cyc_ps((double)concentrator_cycles(kp, 0), kp->clock_hz);
    double cpp = (double)(m->raster_p.clear_pixels_per_cycle ? m->raster_p.clear_pixels_per_cycle : 1);
    for (int c = 0; c < nchips; c++) {
        g.ras[c] = cyc_ps(ceil_div(pix[c], cpp), m->raster_p.clock_hz);
        g.ras1 = maxd(g.ras1, g.ras[c]);
    }
    double t0, t1;
    geom_item(a, &g, &t0, &t1);
    bus_count(a, GSC_DMA, bytes, t0 + g.dma_ps);
    acc_spread(a, F(dist_ps), t0, t1, g.dist_ps);
    acc_spread(a, F(c2d_ps), t0, t1, g.unit_ps);
    acc_spread(a, F(conc_ps), t0, t1, g.conc_ps);
    acc_at(a, F(dist_items), t1, 1);
    acc_at(a, F(c2d_items), t1, 1);
    acc_at(a, F(conc_items), t1, 1);
    acc_at(a, F(clear_pixels), t1, (double)px);
    acc_at(a, F(batches), t1, 1);
    acc_at(a, F(g_batches), t0, 1);
    acc_at(a, F(g_cmds), t0, 1);
    acc_at(a, F(g_pixels), t0, (double)px);
    acc_at(a, F(g_dma_bytes), t0, (double)bytes);
}

/* The window-space area of a clip-space triangle inside the viewport: the
** triangle clipped to w > 0 and to the viewport rectangle (Sutherland-Hodgman),
** its area by the shoelace formula. */
static double clip_edge(double (*in)[2], int n, double (*out)[2], int axis, double lim, double sgn)
{
    int k = 0;
    for (int i = 0; i < n; i++) {
        const double *p = in[i], *q = in[(i + 1) % n];
        double dp = sgn * (p[axis] - lim), dq = sgn * (q[axis] - lim);
        if (dp >= 0) {
            out[k][0] = p[0];
            out[k][1] = p[1];
            k++;
        }
        if ((dp >= 0) != (dq >= 0)) {
            double t = dp / (dp - dq);
            out[k][0] = p[0] + t * (q[0] - p[0]);
            out[k][1] = p[1] + t * (q[1] - p[1]);
            k++;
        }
    }
    return k;
}

static double tri_area(const double v[3][4], const int vp[4], int w, int h)
{
    double poly[12][2], tmp[12][2];
    for (int i = 0; i < 3; i++) {
        if (!(v[i][3] > 1e-12) || !isfinite(v[i][0]) || !isfinite(v[i][1]))
            return 0;   /* behind the eye: left out (docs/analytic.md) */
        poly[i][0] = vp[0] + (v[i][0] / v[i][3] + 1) * 0.5 * vp[2];
        poly[i][1] = vp[1] + (v[i][1] / v[i][3] + 1) * 0.5 * vp[3];
    }
    double x0 = vp[0] > 0 ? vp[0] : 0, y0 = vp[1] > 0 ? vp[1] : 0;
    double x1 = vp[0] + vp[2] < w ? vp[0] + vp[2] : w, y1 = vp[1] + vp[3] < h ? vp[1] + vp[3] : h;
    int n = (int)clip_edge(poly, 3, tmp, 0, x0, 1);
    n = (int)clip_edge(tmp, n, poly, 0, x1, -1);
    n = (int)clip_edge(poly, n, tmp, 1, y0, 1);
    n = (int)clip_edge(tmp, n, poly, 1, y1, -1);
    double area = 0;
    for (int i = 0; i < n; i++)
        area += poly[i][0] * poly[(i + 1) % n][1] - poly[(i + 1) % n][0] * poly[i][1];
    return fabs(area) * 0.5;
}

bool drv_an_triangles(drv_analytic *a, const vx_state *s, const vx_tri_batch *t, char *err, size_t errlen)
{
    drv_machine *m = a->m;
    /* What geom_submit refuses (its messages). */
    bool strip = t->mode == VX_TRIANGLE_STRIP;
    if (!strip && t->mode != VX_TRIANGLES) {
        snprintf(err, errlen, "vis48xp: geometry: geom_submit: unknown mode 0x%04x (want VX_TRIANGLES"
                 " or VX_TRIANGLE_STRIP)", (unsigned)t->mode);
        return false;
    }
    if (t->count < 0 || (t->count > 0 && !t->pos)) {
        snprintf(err, errlen, t->count < 0 ? "vis48xp: geometry: geom_submit: vertex count %d is negative"
                 : "vis48xp: geometry: geom_submit: %d vertices but no positions", t->count);
        return false;
    }
    const distributor_params *dp = geom_distributor_params(m->geom);
    const lightchip_params *lp = geom_lightchip_params(m->geom);
    const concentrator_params *kp = geom_concentrator_params(m->geom);
    const raster_params *rp = &m->raster_p;
    uint64_t ntri = strip ? (t->count >= 3 ? (uint64_t)t->count - 2 : 0) : (uint64_t)t->count / 3;
    uint64_t chunk = dp->chunk_triangles, ncmds = (ntri + chunk - 1) / chunk;
    int nlight = (int)(lp->count < 16 ? lp->count : 16), nchips = raster_nchips(m->raster);
    int lights = 0;
    if (s->lighting)
        for (int i = 0; i < VX_NUM_LIGHTS; i++)
            lights += s->light[i].enabled;
    /* modelview x projection, once */
    double mv[16];
    for (int c = 0; c < 4; c++)
        for (int r = 0; r < 4; r++) {
            double x = 0;
            for (int j = 0; j < 4; j++)
                x += s->projection[j * 4 + r] * s->modelview[c * 4 + j];
            mv[c * 4 + r] = x;
        }
    an_geom_item g;
    memset(&g, 0, sizeof g);
    double light_d[16] = { 0 }, light_n[16] = { 0 }, pixels = 0, prims = 0, bytes_all = 0;
    double verts_all = 0, strips_all = 0, ras_all = 0;
    for (uint64_t k = 0; k < ncmds; k++) {
        uint64_t t0 = k * chunk, t1 = t0 + chunk < ntri ? t0 + chunk : ntri;
        uint64_t tris = t1 - t0, verts = strip ? tris + 2 : 3 * tris, strips = strip ? 1 : tris;
        uint64_t bytes = distributor_command_bytes(dp, verts);
        double dma = dma_ps(a, bytes);
        double dist = cyc_ps((double)distributor_cycles(dp, bytes), dp->clock_hz);
        double lit = cyc_ps((double)lightchip_cycles(lp, strips, verts, lights), lp->clock_hz);
        double conc = cyc_ps((double)concentrator_cycles(kp, verts), kp->clock_hz);
        double cpix = 0, cprims = 0;
        for (uint64_t i = t0; i < t1; i++) {
            double v[3][4];
            for (int j = 0; j < 3; j++) {
                const float *p = t->pos + 3 * (strip ? i + (uint64_t)j : 3 * i + (uint64_t)j);
                for (int r = 0; r < 4; r++)
                    v[j][r] = mv[r] * p[0] + mv[4 + r] * p[1] + mv[8 + r] * p[2] + mv[12 + r];
            }
            double ar = tri_area((const double (*)[4])v, s->viewport, s->width, s->height);
            cpix += ar;
            /* a triangle of P pixels touches min(chips, P) chips of the interleave */
            cprims += ar >= nchips ? nchips : ceil(ar);
        }
        /* per chip: the pixels and set-ups spread evenly by the interleave */
        double ras = cyc_ps(ceil(cpix / nchips) * (double)rp->pixel_cycles +
                            ceil(cprims / nchips) * (double)rp->setup_cycles, rp->clock_hz);
        int u = a->light_rr;
        a->light_rr = (a->light_rr + 1) % nlight;
        light_d[u] += lit;
        light_n[u]++;
        g.dma_ps += dma, g.dist_ps += dist, g.conc_ps += conc;
        if (k == 0)
            g.dma1 = dma, g.dist1 = dist, g.unit1 = lit, g.conc1 = conc;
        g.ras1 = ras;
        ras_all += ras;
        verts_all += (double)verts, strips_all += (double)strips, bytes_all += (double)bytes;
        pixels += cpix;
        prims += cprims;
    }
    if (ncmds == 0) {
        acc_at(a, F(g_batches), a->host_t, 1);
        return true;
    }
    for (int u = 0; u < nlight; u++)
        g.unit_ps = maxd(g.unit_ps, light_d[u]);
    for (int c = 0; c < nchips; c++)
        g.ras[c] = ras_all;
    double t0, t1;
    geom_item(a, &g, &t0, &t1);
    for (int u = 0; u < nlight; u++) {
        acc_spread(a, F(light_ps) + (size_t)u * sizeof(double), t0, t1, light_d[u]);
        acc_at(a, F(light_items) + (size_t)u * sizeof(double), t1, light_n[u]);
    }
    /* the bus's figures: one transfer per command */
    double per = bytes_all / (double)ncmds;
    for (uint64_t k = 0; k < ncmds; k++)
        bus_count(a, GSC_DMA, (uint64_t)llround(per), t0 + g.dma_ps * (double)(k + 1) / (double)ncmds);
    acc_spread(a, F(dist_ps), t0, t1, g.dist_ps);
    acc_spread(a, F(conc_ps), t0, t1, g.conc_ps);
    acc_spread(a, F(dist_items), t0, t1, (double)ncmds);
    acc_spread(a, F(conc_items), t0, t1, (double)ncmds);
    acc_spread(a, F(pixels), t0, t1, round(pixels));
    acc_spread(a, F(setups), t0, t1, round(prims));
    acc_spread(a, F(batches), t0, t1, (double)ncmds);
    acc_at(a, F(g_batches), t0, 1);
    acc_at(a, F(g_cmds), t0, (double)ncmds);
    acc_at(a, F(g_tris), t0, (double)ntri);
    acc_at(a, F(g_verts), t0, verts_all);
    acc_at(a, F(g_strips), t0, strips_all);
    acc_at(a, F(g_pixels), t0, round(pixels));
    acc_spread(a, F(g_dma_bytes), t0, t0 + g.dma_ps, bytes_all);
    return true;
}

/* ---- the volume path ---- */

/* One block command's way through the board, as a recurrence over the commands
** in order (docs/analytic.md, "The volume path"): its entry into the board's
** queue (the host's PIO burst, room in the queue), its misses (an interrupt, one
** handler run for every miss raised by then, their DMA behind the bus's earlier
** transfers), its start on its chipset (data, LUT, the chipset, the rasterizers'
** order and room), its end (the slowest pipe, the LUT memory, the texture RAM),
** its fragments on each rasterizer chip. */
typedef struct an_draw_ctx {
    const drv_draw *d;
    double entry;           /* the command's burst is in the queue */
    double gate;            /* the earlier items' rasterizer work has gone in */
    double end;             /* the draw's last end so far */
    double last_frag_start; /* the last command with fragments started */
    uint64_t g0;            /* the global index of the draw's first command */
} an_draw_ctx;

/* A command in its chipset's queue, not started yet. */
typedef struct an_pend {
    const drv_cmd *c;
    double         e, data;     /* entered the queue; its neighbourhood resident */
    uint64_t       g;           /* its global index (the queue's room) */
    int32_t        next;        /* the next in the same chipset's queue, or -1 */
} an_pend;

/* The texture RAM serves the load port and the chipsets' reads. Loads are placed
** in command order (their DMA ends, nondecreasing) on the load clock, reads in
** start order on the read clock; a read waits for every load that arrived before
** it (the queue keeps each load's arrival and end until a read passes it), a load
** does not wait for reads placed after it (docs/analytic.md). */
static void load_push(drv_analytic *a, double t, double dt)
{
    double l0 = maxd(a->ld_clock, t);
    a->ld_clock = l0 + dt;
    acc_busy(a, F(tex_ps), l0, a->ld_clock);
    acc_at(a, F(tex_items), a->ld_clock, (double)a->m->tex_p.chips);
    if (a->ld_n == a->ld_cap) {
        size_t ncap = a->ld_cap ? 2 * a->ld_cap : 256;
        double *nt = malloc(sizeof *nt * ncap), *nd = malloc(sizeof *nd * ncap);
        if (!nt || !nd) {
            free(nt);
            free(nd);
            a->ld_backlog = maxd(a->ld_backlog, a->ld_clock);   /* out of memory: passed at once */
            return;
        }
        for (size_t i = 0; i < a->ld_n; i++) {
            nt[i] = a->ld_t[(a->ld_head + i) % a->ld_cap];
            nd[i] = a->ld_d[(a->ld_head + i) % a->ld_cap];
        }
        free(a->ld_t);
        free(a->ld_d);
        a->ld_t = nt;
        a->ld_d = nd;
        a->ld_head = 0;
        a->ld_cap = ncap;
    }
    size_t i = (a->ld_head + a->ld_n++) % a->ld_cap;
    a->ld_t[i] = t;
    a->ld_d[i] = a->ld_clock;
}

/* When the loads that arrived by t are written. */
static double loads_by(drv_analytic *a, double t)
{
    while (a->ld_n && a->ld_t[a->ld_head] <= t) {
        a->ld_backlog = maxd(a->ld_backlog, a->ld_d[a->ld_head]);
        a->ld_head = (a->ld_head + 1) % a->ld_cap;
        a->ld_n--;
    }
    return a->ld_backlog;
}

/* The command enters the board's queue at x->entry: its neighbourhood is reserved
** (misses, the interrupt, the DMA), and it joins its chipset's queue. */
static void cmd_enter(drv_analytic *a, an_draw_ctx *x, const drv_cmd *c)
{
    drv_machine *m = a->m;
    const drv_host_params *hp = &m->host;
    const texchip_params *tp = &m->tex_p;
    double wbytes = (double)(tp->width_bits / 8), tchips = (double)tp->chips;
    double e = x->entry;
    /* ---- the neighbourhood in the cache, reserved as the command enters ---- */
    double data = e, nhit = 0;
    int nmiss = 0;
    int32_t miss[DRV_MAX_NBR];
    for (int k = 0; k < c->nnbr && a->cache.tex; k++) {
        bool hit = true, ev = false;
        int32_t v = cache_ref(&a->cache, c->nbr[k].ptr, c->nbr[k].block, &hit, &ev);
        if (hit) {
            nhit++;
            data = maxd(data, a->cache.slot[v].ready);
            continue;
        }
        miss[nmiss++] = v;
        if (ev)
            acc_at(a, F(evictions), e, 1);
    }
    acc_at(a, F(hits), e, nhit);
    if (nmiss) {
        acc_at(a, F(misses), e, nmiss);
        acc_at(a, F(interrupts), e, 1);
        /* The interrupt joins the handler run not yet started, else a new run
        ** irq_latency after the later of its raising and the last run's return. */
        double per = (double)hp->irq_block_ps * nmiss;
        if (a->irq_any && a->irq_start >= e) {
            acc_busy(a, F(irq_ps), a->irq_end, a->irq_end + per);
            a->irq_end += per;
        } else {
            a->irq_any = true;
            a->irq_start = maxd(e, a->irq_end) + (double)hp->irq_latency_ps;
            a->irq_end = a->irq_start + (double)hp->irq_service_ps + per;
            acc_at(a, F(handlers), a->irq_start, 1);
            acc_busy(a, F(irq_ps), a->irq_start, a->irq_end);
        }
        /* each missing block's DMA, in order behind the bus's earlier work */
        for (int i = 0; i < nmiss; i++) {
            int32_t v = miss[i];
            uint64_t bytes = x->d->dma_bytes[a->cache.slot[v].block];
            double t = dma_take(a, a->irq_end, bytes);
            a->cache.slot[v].ready = t;
            acc_at(a, F(dma_blocks), a->irq_end, 1);
            acc_at(a, F(dma_bytes), a->irq_end, (double)bytes);
            acc_at(a, F(loads), t, 1);
            acc_at(a, F(bytes_loaded), t, (double)bytes);
            /* the load port writes every copy, the chips sharing them */
            double ld = cyc_ps(ceil_div(ceil_div((double)bytes * (double)tp->copies, tchips), wbytes), tp->clock_hz);
            load_push(a, t, ld);
            data = maxd(data, t);
        }
    }
    size_t set = a->rr;
    a->rr = (a->rr + 1) % (size_t)m->vol_p.chipsets;
    int32_t i = (int32_t)a->npend++;
    a->pend[i] = (an_pend){ c, e, data, a->ncmd++, -1 };
    if (a->q_tail[set] >= 0)
        a->pend[a->q_tail[set]].next = i;
    else
        a->q_head[set] = i;
    a->q_tail[set] = i;
}

/* The chipset's queue head p starts: at its earliest (its inputs, the chipset, the
** rasterizers' order and room), then computes, reads the texture RAM, and sends
** its fragments. */
static void cmd_place(drv_analytic *a, an_draw_ctx *x, size_t set, const an_pend *p)
{
    drv_machine *m = a->m;
    const volchip_params *vp = &m->vol_p;
    const texchip_params *tp = &m->tex_p;
    const raster_params *rp = &m->raster_p;
    double wbytes = (double)(tp->width_bits / 8), tchips = (double)tp->chips;
    const drv_cmd *c = p->c;
    double e = p->e, data = p->data;
    /* ---- the chipset's clocks: the slowest pipe, or the LUT memory ---- */
    double cyc = ceil_div((double)c->voxels, (double)vp->voxels_per_clock);
    cyc = maxd(cyc, ceil_div((double)c->samples, (double)vp->samples_per_clock));
    if (c->compressed)
        cyc = maxd(cyc, ceil_div((double)c->voxels, (double)vp->decode_voxels_per_clock));
    if (vp->fragment_path == VOLCHIP_PATH_ACCUMULATION)
        cyc = maxd(cyc, ceil_div((double)c->fragments, (double)vp->accum_pixels_per_clock));
    double lut = (double)lutmem_lookup_ps(&m->lut_p, c->voxels);
    bool lut_bound = lut > cyc_ps(cyc, vp->clock_hz);
    if (lut_bound)
        cyc = ceil(lut * (double)vp->clock_hz / PS);
    /* ---- its start: queued on its chipset, round robin ---- */
    int nchips = raster_nchips(m->raster);
    bool frags = c->frags && c->fragments;
    double queued = maxd(e, a->set_t[set]);     /* first in its chipset's queue */
    double st = maxd(queued, maxd(data, a->lut_ready));
    size_t why = F(stall_data_ps);
    if (frags) {
        if (x->gate > st) {
            st = x->gate;
            why = F(stall_order_ps);
        }
        for (int k = 0; k < nchips; k++)
            if (c->frags[k] && ras_room(a, k) > st) {
                st = ras_room(a, k);
                why = F(stall_raster_ps);
            }
    }
    acc_busy(a, why, queued, st);
    acc_busy(a, F(vol_stall_ps) + set * sizeof(double), queued, st);
    /* set-up, unless pipelined behind the chipset's previous block back to back */
    if (!(vp->setup_overlap && a->set_run[set] && st == a->set_t[set])) {
        cyc += (double)vp->setup_cycles;
        acc_at(a, F(setup_cycles), st, (double)vp->setup_cycles);
    }
    double compute = st + cyc_ps(cyc, vp->clock_hz);
    /* block + halo out of the texture RAM, split over the chips */
    double rd = cyc_ps(ceil_div(ceil_div((double)c->read_bytes, tchips), wbytes), tp->clock_hz);
    double r0 = maxd(maxd(a->tex_t, st), loads_by(a, st));
    a->tex_t = r0 + rd;
    acc_busy(a, F(tex_ps), r0, a->tex_t);
    acc_at(a, F(tex_items), a->tex_t, (double)tp->chips);
    acc_at(a, F(reads), st, 1);
    acc_at(a, F(bytes_read), st, (double)c->read_bytes);
    double end = maxd(compute, a->tex_t);
    acc_busy(a, F(vol_ps) + set * sizeof(double), st, compute);
    acc_busy(a, F(vol_stall_ps) + set * sizeof(double), compute, end);
    acc_busy(a, F(stall_texram_ps), compute, end);
    acc_spread(a, F(voxels_win), st, compute, (double)c->voxels);
    /* counted as the event models count them: at the block's start or end */
    acc_at(a, F(jobs), st, 1);
    acc_at(a, F(lut_bound), st, lut_bound);
    if (c->compressed)
        acc_at(a, F(decoded), st, (double)c->voxels);
    if (vp->fragment_path == VOLCHIP_PATH_ACCUMULATION)
        acc_at(a, F(accum), st, (double)c->fragments);
    acc_at(a, F(vol_blocks) + set * sizeof(double), end, 1);
    acc_at(a, F(voxels), end, (double)c->voxels);
    acc_at(a, F(samples), end, (double)c->samples);
    acc_at(a, F(fragments), end, (double)c->fragments);
    a->set_t[set] = end;
    a->set_run[set] = true;
    a->fifo[p->g % a->fifo_cap] = st;      /* it leaves the queue */
    a->placed[p->g - x->g0] = true;
    x->end = maxd(x->end, end);
    /* ---- its fragments, one batch, on each rasterizer chip ---- */
    if (frags) {
        x->last_frag_start = maxd(x->last_frag_start, st);
        double last = st;
        for (int k = 0; k < nchips; k++)
            if (c->frags[k])
                last = maxd(last, ras_take(a, k, st, cyc_ps((double)c->frags[k] * (double)rp->frag_cycles, rp->clock_hz)));
        x->end = maxd(x->end, last);
        acc_at(a, F(batches), st, 1);
        acc_at(a, F(frags), last, (double)c->fragments);
    }
}

/* The earliest chipset set's queue head p can start, before the rasterizers' room. */
static double head_ready(const drv_analytic *a, const an_draw_ctx *x, size_t set, const an_pend *p)
{
    double t = maxd(maxd(p->e, a->set_t[set]), maxd(p->data, a->lut_ready));
    if (p->c->frags && p->c->fragments && x->gate > t)
        t = x->gate;
    return t;
}

/* Start the chipsets' queue heads in the order they can start (so the
** rasterizers take their batches in time order, as in the event run), while the
** earliest can start by bound (later commands enter the queue after it); or,
** with until set, until command `until` (global index) has started. */
static void start_heads(drv_analytic *a, an_draw_ctx *x, double bound, bool until_set, uint64_t until)
{
    size_t nsets = (size_t)a->m->vol_p.chipsets;
    while (!(until_set && a->placed[until - x->g0])) {
        size_t best = nsets;
        double bt = 0;
        uint64_t bg = 0;
        for (size_t k = 0; k < nsets; k++) {
            int32_t h = a->q_head[k];
            if (h < 0)
                continue;
            double t = head_ready(a, x, k, &a->pend[h]);
            if (best == nsets || t < bt || (t == bt && a->pend[h].g < bg)) {
                best = k;
                bt = t;
                bg = a->pend[h].g;
            }
        }
        if (best == nsets || (!until_set && bt > bound))
            return;
        int32_t h = a->q_head[best];
        a->q_head[best] = a->pend[h].next;
        if (a->q_head[best] < 0)
            a->q_tail[best] = -1;
        cmd_place(a, x, best, &a->pend[h]);
    }
}

/* Room for the draw's n commands; false without memory. */
static bool pend_room(drv_analytic *a, size_t n)
{
    if (n <= a->cap_pend)
        return true;
    an_pend *p = realloc(a->pend, sizeof *p * n);
    if (!p)
        return false;
    a->pend = p;
    bool *b = realloc(a->placed, sizeof *b * n);
    if (!b)
        return false;
    a->placed = b;
    a->cap_pend = n;
    return true;
}

void drv_an_volume(drv_analytic *a, const drv_draw *d)
{
    drv_machine *m = a->m;
    const drv_host_params *hp = &m->host;
    /* the cache: the machine's texture chips (a new slot size flushed them) */
    if ((m->tex && a->cache.tex != m->tex && !cache_reset(&a->cache, m->tex, m->tex_p.policy == TEX_FIFO)) ||
        !pend_room(a, d->ncmds))
        return;     /* out of memory: the draw costs nothing */
    /* ---- the host's prefix: setup (and scan), the state by PIO ---- */
    double h0 = a->host_t, t = h0 + (double)d->host_setup_ps;
    acc_busy(a, F(setup_ps), h0, t);
    acc_spread(a, F(scan_ps), h0, t, (double)d->host_scan_ps);
    acc_at(a, F(draws), h0, 1);
    if (d->state_bytes) {
        double dt = pio_ps(a, d->state_bytes);
        pio_take(a, t, dt, d->state_bytes);
        acc_busy(a, F(cmd_ps), t, t + dt);
        acc_at(a, F(pio_bytes), t, (double)d->state_bytes);
        t += dt;
    }
    /* ---- the LUT: one memory, so the host waits until the earlier draws are done ---- */
    double end = t;
    if (d->lut_bytes) {
        double w0 = t;
        t = maxd(t, a->draws_end);
        acc_busy(a, F(wait_ps), w0, t);
        a->lut_ready = dma_take(a, t, d->lut_bytes);
        acc_at(a, F(luts), t, 1);
        end = a->lut_ready;
    }
    an_draw_ctx x = { d, t, a->ras_gate, end, -1, a->ncmd };
    a->npend = 0;
    memset(a->placed, 0, sizeof *a->placed * d->ncmds);
    for (size_t k = 0; k < VOLCHIP_MAX_CHIPSETS; k++)
        a->q_head[k] = a->q_tail[k] = -1;
    /* ---- the commands, in PIO bursts of cmd_batch as the queue has room ---- */
    uint64_t batch = m->drv.cmd_batch ? m->drv.cmd_batch : 1;
    size_t n = d->ncmds;
    for (size_t i = 0; i < n; i += batch) {
        size_t k = n - i < batch ? n - i : batch;
        /* room: the burst's last command enters once the command fifo_commands
        ** before it has left the queue */
        uint64_t last = a->ncmd + k - 1;
        double room = 0;
        if (last >= a->fifo_cap) {
            uint64_t g = last - a->fifo_cap;
            if (g >= x.g0)
                start_heads(a, &x, 0, true, g);
            room = a->fifo[g % a->fifo_cap];
        }
        if (room > t) {
            acc_busy(a, F(wait_ps), t, room);
            t = room;
        }
        double build = cyc_ps((double)(hp->cmd_cycles * k), hp->clock_hz);
        double pio = pio_ps(a, k * m->drv.cmd_bytes);
        pio_take(a, t + build, pio, k * m->drv.cmd_bytes);
        acc_busy(a, F(cmd_ps), t, t + build + pio);
        t += build + pio;
        acc_at(a, F(commands), t, (double)k);
        acc_at(a, F(pio_bytes), t, (double)(k * m->drv.cmd_bytes));
        x.entry = t;
        for (size_t j = 0; j < k; j++)
            cmd_enter(a, &x, &d->cmds[i + j]);
        start_heads(a, &x, t, false, 0);
    }
    start_heads(a, &x, HUGE_VAL, false, 0);
    /* the draw's rasterizer ticket closes with its last batch (at once without any) */
    if (x.last_frag_start >= 0)
        a->ras_gate = maxd(a->ras_gate, x.last_frag_start);
    a->host_t = t;
    a->draws_end = maxd(a->draws_end, x.end);
    if (!m->drv.pipeline)
        a->host_t = maxd(a->host_t, x.end);
    /* the host's issuing moves simulated time on (the event run's host run) */
    a->now = maxd(a->now, a->host_t);
    item_end(a, x.end);
}

/* ---- the frames ---- */

bool drv_an_swap(drv_analytic *a)
{
    an_window *w = &a->win[a->nwin - 1];
    w->swapped = true;
    w->hi = w->end > w->lo ? w->end : w->lo;
    if (window_open(a, w->hi))
        return true;
    w->swapped = false;     /* the frame stays open: later calls add to it */
    w->hi = HUGE_VAL;
    return false;
}

uint64_t drv_an_closable(drv_analytic *a, bool all)
{
    if (all)
        a->now = maxd(a->now, a->draws_end);
    uint64_t n = a->reported;
    for (size_t i = 0; i + 1 < a->nwin && a->win[i].swapped && (all || a->win[i].hi <= a->now); i++)
        n++;
    return n;
}

/* The oldest window is done with (reported, or forgotten): the next is the oldest.
** The frame being issued is never dropped: its window is swapped first. */
static void window_pop(drv_analytic *a)
{
    if (a->nwin == 1 && !drv_an_swap(a))
        memset(&a->win[0].f, 0, sizeof a->win[0].f);    /* out of memory: keep it, emptied */
    if (a->nwin > 1) {
        memmove(a->win, a->win + 1, sizeof *a->win * (a->nwin - 1));
        a->nwin--;
    }
    a->reported++;
}

sim_time drv_an_frame_time(drv_analytic *a, const drv_frame_info *fi)
{
    (void)fi;
    an_window *w = &a->win[0];
    if (!w->swapped && a->nwin == 1)
        w->hi = w->end > w->lo ? w->end : w->lo;    /* asked before its swap: its work so far */
    double d = round(w->hi) - round(w->lo);
    return d > 0 ? sim_u64_from_double(d, NULL) : 0;
}

/* A count, rounded. */
static uint64_t U(double x)
{
    return x > 0 ? (uint64_t)llround(x) : 0;
}

/* A component's figures, chips.NAME.*, from its busy and stalled time. */
static void component(stats *s, const char *name, double busy, double stalled, uint64_t items, double span)
{
    sim_component c;
    memset(&c, 0, sizeof c);
    snprintf(c.name, sizeof c.name, "%s", name);
    if (busy > span)
        busy = span;
    if (stalled > span - busy)
        stalled = span - busy;
    c.busy_ps = (sim_time)llround(busy > 0 ? busy : 0);
    c.stalled_ps = (sim_time)llround(stalled > 0 ? stalled : 0);
    c.work_items = items;
    stats_component(s, "chips.", &c, (uint64_t)llround(span));
}

static double frac(double x, double span)
{
    double v = span > 0 ? x / span : 0;
    return v > 1 ? 1 : v < 0 ? 0 : v;
}

void drv_an_report(drv_analytic *a, stats *s, const drv_frame_info *fi)
{
    drv_machine *m = a->m;
    an_frame *f = &a->win[0].f;
    double span = (double)(fi->end > fi->t0 ? fi->end - fi->t0 : 0);
    double secs = span / PS;
    /* Every key of the event simulation's report, the models idle; then the
    ** figures of this model over them. */
    drv_report_frame(s, m, m->stream, fi);
    char key[80];
    /* bus */
    stats_set_u64(s, "bus.bytes", U(f->bytes_pio + f->bytes_dma), "B", "bytes that crossed the bus");
    stats_set_u64(s, "bus.bytes_pio", U(f->bytes_pio), "B", "bytes moved by this master");
    stats_set_u64(s, "bus.bytes_dma", U(f->bytes_dma), "B", "bytes moved by this master");
    stats_set_u64(s, "bus.transactions", U(f->trans_pio + f->trans_dma), "count", "bus transactions (bursts, PIO reads/writes)");
    stats_set_u64(s, "bus.transactions_pio", U(f->trans_pio), "count", "bus transactions of this master");
    stats_set_u64(s, "bus.transactions_dma", U(f->trans_dma), "count", "bus transactions of this master");
    stats_set_u64(s, "bus.transfers_pio", U(f->xfers_pio), "count", "transfers of this master completed");
    stats_set_u64(s, "bus.transfers_dma", U(f->xfers_dma), "count", "transfers of this master completed");
    stats_set_u64(s, "bus.tenures", U(f->tenures), "count", "bus tenures granted and ended");
    double bu = frac(f->bus_ps, span);
    stats_set_f64(s, "bus.utilization", bu, "fraction", "fraction of time the bus was in a tenure");
    stats_set_f64(s, "bus.mb_per_s", secs > 0 ? (double)(f->bytes_pio + f->bytes_dma) / secs / 1e6 : 0, "MB/s",
                  "sustained rate over the window (MB = 1e6 B)");
    stats_set_f64(s, "bus.busy_frac", bu, "fraction", "fraction of the run spent busy");
    stats_set_f64(s, "bus.idle_frac", 1 - bu, "fraction", "fraction of the run spent idle");
    stats_set_u64(s, "bus.work_items", U(f->trans_pio + f->trans_dma), "count", "transactions completed");
    /* host */
    double hbusy = f->setup_ps + f->cmd_ps + f->irq_ps;
    component(s, "host", hbusy, f->wait_ps, 0, span);
    stats_set_u64(s, "host.draws", U(f->draws), "count", "volume draws issued");
    stats_set_u64(s, "host.commands", U(f->commands), "count", "block commands written by PIO");
    stats_set_u64(s, "host.interrupts", U(f->interrupts), "count", "cache-miss interrupts raised");
    stats_set_u64(s, "host.irq_handlers", U(f->handlers), "count",
                  "interrupt handler runs (each programs DMA for every miss raised by then)");
    stats_set_f64(s, "host.blocks_per_handler", f->handlers ? (double)f->dma_blocks / (double)f->handlers : 0,
                  "blocks", "blocks transferred per handler run (the paper's transfer of at least 27 blocks at once)");
    stats_set_u64(s, "host.dma_blocks", U(f->dma_blocks), "blocks", "blocks programmed for DMA");
    stats_set_u64(s, "host.dma_bytes", U(f->dma_bytes), "B", "block bytes programmed for DMA");
    stats_set_u64(s, "host.pio_bytes", U(f->pio_bytes), "B", "bytes written by PIO (state and commands)");
    stats_set_u64(s, "host.lut_downloads", U(f->luts), "count", "classification LUT downloads (the LUT changed)");
    stats_set_f64(s, "host.irq_s", f->irq_ps / PS, "s", "CPU time in interrupt handlers");
    stats_set_f64(s, "host.command_s", f->cmd_ps / PS, "s", "CPU time building and writing commands and state");
    stats_set_f64(s, "host.setup_s", f->setup_ps / PS, "s", "CPU time in per-draw setup, empty-block scans included");
    stats_set_f64(s, "host.scan_s", f->scan_ps / PS, "s", "CPU time scanning for empty blocks (new classifications)");
    stats_set_f64(s, "host.queue_wait_s", f->wait_ps / PS, "s",
                  "time the host waited for room in the board's command queue (or for the LUT)");
    /* texture chips */
    for (uint64_t c = 0; c < m->tex_p.chips; c++) {
        snprintf(key, sizeof key, "texchip%llu", (unsigned long long)c);
        if (m->tex)
            component(s, key, f->tex_ps, 0, U(f->tex_items / (double)m->tex_p.chips), span);
    }
    stats_set_u64(s, "texchip.resident_blocks", (uint64_t)a->cache.used, "blocks", "blocks resident at the end");
    stats_set_u64(s, "texchip.hits", U(f->hits), "blocks", "block references found in the cache");
    stats_set_u64(s, "texchip.misses", U(f->misses), "blocks", "block references that had to be loaded");
    stats_set_f64(s, "texchip.miss_rate", f->hits + f->misses ? (double)f->misses / (double)(f->hits + f->misses) : 0,
                  "fraction", "misses / (hits + misses)");
    stats_set_u64(s, "texchip.loads", U(f->loads), "blocks", "blocks written through the load port");
    stats_set_u64(s, "texchip.bytes_loaded", U(f->bytes_loaded), "B", "bytes written through the load port");
    stats_set_u64(s, "texchip.evictions", U(f->evictions), "blocks", "blocks replaced");
    stats_set_u64(s, "texchip.bytes_read", U(f->bytes_read), "B", "bytes read by the volume chips");
    stats_set_f64(s, "texchip.busy_frac_max", m->tex ? frac(f->tex_ps, span) : 0, "fraction",
                  "busy fraction of the busiest texture chip's RAM");
    /* volume chipsets */
    uint64_t nsets = m->vol_p.chipsets;
    double vsum = 0, vmax = 0, per = span * (double)nsets;
    double blocks = 0;
    for (uint64_t c = 0; c < nsets; c++) {
        snprintf(key, sizeof key, "volchip%llu", (unsigned long long)c);
        component(s, key, f->vol_ps[c], f->vol_stall_ps[c], U(f->vol_blocks[c]), span);
        vsum += frac(f->vol_ps[c], span);
        vmax = maxd(vmax, frac(f->vol_ps[c], span));
        blocks += f->vol_blocks[c];
    }
    stats_set_u64(s, "volchip.blocks", U(blocks), "blocks", "blocks processed");
    stats_set_u64(s, "volchip.voxels", U(f->voxels), "voxels", "voxels classified and shaded");
    stats_set_f64(s, "volchip.voxels_in_window", f->voxels_win, "voxels",
                  "voxels the chipsets worked through during the window, each block's spread over its "
                  "datapath time (the rate the window saw; volchip.voxels counts blocks finished)");
    stats_set_u64(s, "volchip.samples", U(f->samples), "samples", "samples interpolated");
    stats_set_u64(s, "volchip.fragments", U(f->fragments), "fragments",
                  "fragments sent to the rasterizers (accumulation path: final pixels)");
    stats_set_u64(s, "volchip.decoded_voxels", U(f->decoded), "voxels",
                  "voxels of compressed blocks decoded (blocks started in the window)");
    stats_set_u64(s, "volchip.setup_cycles", U(f->setup_cycles), "cycles",
                  "block set-up clocks charged, summed over chipsets (not hidden behind a previous block)");
    stats_set_u64(s, "volchip.accum_pixels", U(f->accum), "pixels",
                  "accumulation path: pixels read out of the accumulation buffer (blocks started)");
    stats_set_f64(s, "volchip.busy_frac_max", vmax, "fraction", "busy fraction of the busiest chipset");
    stats_set_f64(s, "volchip.busy_frac_mean", nsets ? vsum / (double)nsets : 0, "fraction",
                  "mean busy fraction of the chipsets");
    stats_set_f64(s, "volchip.stall_data_frac", frac(f->stall_data_ps, per), "fraction",
                  "chipset time stalled waiting for neighbourhood data (cache misses), mean over chipsets");
    stats_set_f64(s, "volchip.stall_raster_frac", frac(f->stall_raster_ps, per), "fraction",
                  "chipset time stalled on rasterizer back-pressure, mean over chipsets");
    stats_set_f64(s, "volchip.stall_order_frac", frac(f->stall_order_ps, per), "fraction",
                  "chipset time stalled until earlier work in API order (a clear, triangles) reached "
                  "the rasterizers, mean over chipsets");
    stats_set_f64(s, "volchip.stall_texram_frac", frac(f->stall_texram_ps, per), "fraction",
                  "chipset time stalled on texture RAM read bandwidth, mean over chipsets");
    stats_set_f64(s, "volchip.lut_bound_frac", f->jobs ? (double)f->lut_bound / (double)f->jobs : 0,
                  "fraction", "blocks whose classification waited for the LUT memory (slower than the voxel pipes)");
    /* rasterizers */
    int nr = raster_nchips(m->raster);
    double rsum = 0, rmax = 0;
    for (int c = 0; c < nr; c++) {
        snprintf(key, sizeof key, "raster%d", c);
        component(s, key, f->ras_ps[c], 0, U(f->ras_items[c]), span);
        rsum += f->ras_ps[c];
        rmax = maxd(rmax, f->ras_ps[c]);
    }
    stats_set_f64(s, "raster.imbalance", rsum > 0 ? rmax * nr / rsum : 1, "",
                  "busiest rasterizer chip's work / mean chip work (1 = balanced)");
    stats_set_f64(s, "raster.busy_frac_max", frac(rmax, span), "fraction", "busy fraction of the busiest rasterizer chip");
    stats_set_f64(s, "raster.busy_frac_mean", nr ? frac(rsum / nr, span) : 0, "fraction",
                  "mean busy fraction of the rasterizer chips");
    stats_set_u64(s, "raster.pixels", U(f->pixels), "pixels", "Gouraud z-buffered pixels written");
    stats_set_u64(s, "raster.fragments", U(f->frags), "fragments", "volume fragments z-tested and blended");
    stats_set_u64(s, "raster.clear_pixels", U(f->clear_pixels), "pixels", "pixels cleared");
    stats_set_u64(s, "raster.setups", U(f->setups), "setups", "triangle set-ups (one per chip a triangle touches)");
    stats_set_u64(s, "raster.batches", U(f->batches), "batches", "batches accepted");
    /* geometry path */
    component(s, "distributor", f->dist_ps, 0, U(f->dist_items), span);
    const lightchip_params *lp = geom_lightchip_params(m->geom);
    for (uint64_t u = 0; u < lp->count && u < 16; u++) {
        snprintf(key, sizeof key, "light%llu", (unsigned long long)u);
        component(s, key, f->light_ps[u], 0, U(f->light_items[u]), span);
    }
    component(s, "chip2d", f->c2d_ps, 0, U(f->c2d_items), span);
    component(s, "concentrator", f->conc_ps, 0, U(f->conc_items), span);
    stats_set_u64(s, "geom.batches", U(f->g_batches), "batches", "triangle batches and 2D commands submitted");
    stats_set_u64(s, "geom.commands", U(f->g_cmds), "commands", "commands dealt to the lighting chips and the 2D chip");
    stats_set_u64(s, "geom.triangles", U(f->g_tris), "triangles", "triangles submitted");
    stats_set_u64(s, "geom.vertices", U(f->g_verts), "vertices", "vertices processed by the lighting chips (strip cuts repeat 2)");
    stats_set_u64(s, "geom.strips", U(f->g_strips), "strips", "strips (independent triangles count one each) set up by the lighting chips");
    stats_set_u64(s, "geom.pixels", U(f->g_pixels), "pixels", "pixels covered by the submitted work");
    stats_set_u64(s, "geom.dma_bytes", U(f->g_dma_bytes), "B", "command and vertex bytes DMA'd to the board");
    stats_set_f64(s, "geom.triangles_per_s", secs > 0 ? (double)f->g_tris / secs : 0, "1/s",
                  "triangles rasterized per second of simulated time in the window");
    stats_set_f64(s, "geom.vertices_per_s", secs > 0 ? (double)f->g_verts / secs : 0, "1/s",
                  "lighting-chip vertices completed per second of simulated time");
    /* the summary's figures from those */
    stats_set_u64(s, "summary.cache.hits", U(f->hits), "blocks",
                  "block references (27 per block command) found resident or already loading");
    stats_set_u64(s, "summary.cache.misses", U(f->misses), "blocks", "block references that had to be loaded");
    stats_set_f64(s, "summary.cache.miss_rate", f->hits + f->misses ? (double)f->misses / (double)(f->hits + f->misses) : 0,
                  "fraction", "misses / (hits + misses)");
    stats_set_u64(s, "summary.cache.bytes_loaded", U(f->bytes_loaded), "B",
                  "bytes DMA'd into the texture RAM through the load port");
    stats_set_u64(s, "summary.cache.interrupts", U(f->interrupts), "count", "cache-miss interrupts");
    stats_set_u64(s, "summary.bus.bytes", U(f->bytes_pio + f->bytes_dma), "B", "bytes over the GSC bus");
    stats_set_f64(s, "summary.bus.utilization", bu, "fraction", "fraction of the frame the bus was in a tenure");
    drv_report_summary(s, m, fi, f->voxels_win, U(f->bytes_loaded));
    stats_set_f64(s, "host.real_time_factor", fi->wall_s > 0 ? secs / fi->wall_s : 0, "ratio",
                  "simulated seconds per wall-clock second (> 1: faster than the real machine)");
    window_pop(a);
}

void drv_an_frame_reset(drv_analytic *a)
{
    window_pop(a);
}
