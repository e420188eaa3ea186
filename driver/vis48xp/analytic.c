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

/* ---- what a frame asks of each resource (its report) ---- */

typedef struct an_frame {
    /* host */
    double   setup_ps, scan_ps, cmd_ps, irq_ps, wait_ps;
    uint64_t draws, commands, interrupts, handlers, dma_blocks, dma_bytes, pio_bytes, luts;
    /* bus */
    double   bus_ps;
    uint64_t bytes_pio, bytes_dma, trans_pio, trans_dma, tenures, xfers_pio, xfers_dma;
    /* volume chipsets */
    double   vol_ps[VOLCHIP_MAX_CHIPSETS], vol_stall_ps[VOLCHIP_MAX_CHIPSETS];
    uint64_t vol_blocks[VOLCHIP_MAX_CHIPSETS];
    double   stall_data_ps, stall_raster_ps, stall_order_ps, stall_texram_ps;
    uint64_t voxels, samples, fragments, decoded, setup_cycles, accum, lut_bound, jobs;
    double   voxels_win;        /* voxels worked through inside the window */
    /* texture RAM */
    double   tex_ps;
    uint64_t hits, misses, loads, bytes_loaded, evictions, reads, bytes_read, tex_items;
    /* rasterizers */
    double   ras_ps[RASTER_MAX_CHIPS];
    uint64_t ras_items[RASTER_MAX_CHIPS];
    uint64_t pixels, frags, clear_pixels, setups, batches;
    /* geometry path */
    double   dist_ps, conc_ps, c2d_ps, light_ps[16];
    uint64_t g_batches, g_cmds, g_tris, g_verts, g_strips, g_pixels, g_dma_bytes;
    uint64_t dist_items, conc_items, c2d_items, light_items[16];
    /* the frame's end, on the timeline */
    double   end;
} an_frame;

struct drv_analytic {
    drv_machine *m;
    an_cache     cache;
    /* The timeline, absolute ps since the run began: when each resource is free. */
    double       origin;        /* the last frame's close: this frame's window starts here */
    double       host_t;        /* the host CPU */
    double       bus_t;         /* the bus (its DMA queue in submission order) */
    double       tex_t;         /* the texture RAM */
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
    int          light_rr;      /* the next lighting chip */
    an_frame     f;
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

/* A transfer on the bus: its bytes, transactions and tenures. */
static void bus_count(drv_analytic *a, gsc_master who, uint64_t bytes, double ps)
{
    const gsc_params *p = &a->m->bus_p;
    an_frame *f = &a->f;
    f->bus_ps += ps;
    if (who == GSC_PIO) {
        f->bytes_pio += bytes;
        f->trans_pio += (bytes + p->pio_write_bytes - 1) / p->pio_write_bytes;
        f->tenures += (bytes + p->pio_tenure_bytes - 1) / p->pio_tenure_bytes;
        f->xfers_pio++;
    } else {
        f->bytes_dma += bytes;
        f->trans_dma += (bytes + p->dma_burst_bytes - 1) / p->dma_burst_bytes;
        f->tenures += (bytes + p->dma_tenure_bytes - 1) / p->dma_tenure_bytes;
        f->xfers_dma++;
    }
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
    if (!a->ras_q || !a->fifo) {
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
    free(a);
}

/* ---- the calls ---- */

/* An item through the geometry path: DMA of its commands (bus), then the
** distributor, one unit (a lighting chip or the 2D chip) and the concentrator,
** then the rasterizers in API order. Each stage's demand is given whole (D) and
** for one command (one: the pipeline's fill). Returns the item's end. */
typedef struct an_geom_item {
    double dma_ps, dist_ps, unit_ps, conc_ps, ras_ps;       /* demands, the unit the busiest chip's */
    double dma1, dist1, unit1, conc1, ras1;                 /* one command's */
} an_geom_item;

/* The part of [t0, t1] inside the frame's window (after the last close). */
static double inwin(const drv_analytic *a, double t0, double t1)
{
    double from = t0 > a->origin ? t0 : a->origin;
    return t1 > from ? t1 - from : 0;
}

/* The share of [t0, t1] inside the window (1 for an empty interval there). */
static double share(const drv_analytic *a, double t0, double t1)
{
    if (t1 <= t0)
        return t1 >= a->origin ? 1 : 0;
    return inwin(a, t0, t1) / (t1 - t0);
}

/* Chip k of the rasterizers takes a batch of dt at t (or when it is free):
** returns its end. Its ring keeps the last queue_depth ends (back-pressure). */
static double ras_take(drv_analytic *a, int k, double t, double dt)
{
    double *q = a->ras_q + (size_t)k * a->ras_depth;
    double last = a->ras_n[k] ? q[(a->ras_n[k] - 1) % a->ras_depth] : 0;
    double end = (t > last ? t : last) + dt;
    q[a->ras_n[k]++ % a->ras_depth] = end;
    return end;
}

/* When chip k has room for one more batch: the end of the batch queue_depth back. */
static double ras_room(const drv_analytic *a, int k)
{
    uint64_t n = a->ras_n[k];
    return n >= a->ras_depth ? a->ras_q[(size_t)k * a->ras_depth + (n - a->ras_depth) % a->ras_depth] : 0;
}

static double ras_free(const drv_analytic *a, int k)
{
    return a->ras_n[k] ? a->ras_q[(size_t)k * a->ras_depth + (a->ras_n[k] - 1) % a->ras_depth] : 0;
}

/* A PIO transfer of dt from t: the arbiter gives PIO priority at tenure
** boundaries, so it does not queue behind the DMA already submitted; the DMA
** queue moves back by its length. */
static void pio_take(drv_analytic *a, double t, double dt)
{
    a->bus_t = a->bus_t > t ? a->bus_t + dt : t + dt;
    a->f.bus_ps += inwin(a, t, t + dt);
}

/* Returns the share of the item's time inside the window (its demands count that much). */
static double geom_item(drv_analytic *a, const an_geom_item *g)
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
    double conc_end = g->dma_ps >= stagew ? bus0 + g->dma_ps + fill - g->dma1
                                           : maxd(geo0 + stagew + fill - stage1, bus0 + g->dma_ps + fill - g->dma1);
    /* The rasterizers take it in API order, after the previous item's last batch. */
    double ras0 = maxd(bus0 + fill, a->ras_gate);
    double free = 0;
    for (int k = 0; k < nchips; k++)
        free = maxd(free, ras_free(a, k));
    double end = maxd(conc_end + g->ras1, maxd(ras0, free) + g->ras_ps);
    for (int k = 0; k < nchips; k++)
        ras_take(a, k, end, 0);
    a->bus_t = bus0 + g->dma_ps;
    a->geom_t = conc_end;
    a->ras_gate = end - g->ras1;
    if (end > a->f.end)
        a->f.end = end;
    if (!m->drv.pipeline)
        a->host_t = maxd(a->host_t, end);
    return share(a, start, end);
}

void drv_an_clear(drv_analytic *a, int width, int height)
{
    drv_machine *m = a->m;
    an_frame *f = &a->f;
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
    double t[RASTER_MAX_CHIPS];
    for (int c = 0; c < nchips; c++) {
        t[c] = cyc_ps(ceil_div(pix[c], cpp), m->raster_p.clock_hz);
        g.ras_ps = maxd(g.ras_ps, t[c]);
    }
    g.ras1 = g.ras_ps;
    double w = geom_item(a, &g);
    for (int c = 0; c < nchips; c++) {
        f->ras_ps[c] += w * t[c];
        f->ras_items[c] += pix[c] > 0;
    }
    bus_count(a, GSC_DMA, bytes, w * g.dma_ps);
    f->dist_ps += w * g.dist_ps;
    f->c2d_ps += w * g.unit_ps;
    f->conc_ps += w * g.conc_ps;
    f->dist_items++, f->c2d_items++, f->conc_items++;
    f->clear_pixels += px;
    f->batches++;
    f->g_batches++, f->g_cmds++;
    f->g_pixels += px;
    f->g_dma_bytes += (uint64_t)llround(w * (double)bytes);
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
    an_frame *f = &a->f;
    /* What geom_submit refuses (the same messages). */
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
    double light_d[16] = { 0 }, pixels = 0, prims = 0, gbytes = 0;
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
        f->light_items[u]++;
        g.dma_ps += dma, g.dist_ps += dist, g.conc_ps += conc, g.ras_ps += ras;
        if (k == 0)
            g.dma1 = dma, g.dist1 = dist, g.unit1 = lit, g.conc1 = conc;
        g.ras1 = ras;
        bus_count(a, GSC_DMA, bytes, 0);
        f->dist_items++, f->conc_items++;
        f->g_verts += verts, f->g_strips += strips;
        gbytes += (double)bytes;
        pixels += cpix;
        prims += cprims;
        f->batches++;
    }
    for (int u = 0; u < nlight; u++)
        g.unit_ps = maxd(g.unit_ps, light_d[u]);
    double w = ncmds ? geom_item(a, &g) : 0;
    for (int u = 0; u < nlight; u++)
        f->light_ps[u] += w * light_d[u];
    f->bus_ps += w * g.dma_ps;
    f->g_dma_bytes += (uint64_t)llround(w * gbytes);
    f->dist_ps += w * g.dist_ps;
    f->conc_ps += w * g.conc_ps;
    uint64_t px = (uint64_t)llround(pixels);
    for (int c = 0; c < nchips; c++) {
        f->ras_ps[c] += w * g.ras_ps;
        f->ras_items[c] += ncmds;
    }
    f->pixels += px;
    f->setups += (uint64_t)llround(prims);
    f->g_batches++;
    f->g_cmds += ncmds;
    f->g_tris += ntri;
    f->g_pixels += px;
    return true;
}

/* One block command's way through the board, as a recurrence over the commands
** in order (docs/analytic.md, "The volume path"): its entry into the board's
** queue (the host's PIO burst, room in the queue), its misses (an interrupt, one
** handler run for every miss raised by then, their DMA behind the bus's earlier
** transfers), its start on its chipset (data, LUT, the chipset, the rasterizers'
** order and room), its end (the slowest pipe, the LUT memory, the texture RAM),
** its fragments on each rasterizer chip. Each resource's busy time inside the
** frame's window is added to the frame. Returns the command's last end. */
typedef struct an_draw_ctx {
    const drv_draw *d;
    double entry;           /* the command's burst is in the queue */
    double gate;            /* the earlier items' rasterizer work has gone in */
    double end;             /* the draw's last end so far */
    double last_frag_start; /* the last command with fragments started */
} an_draw_ctx;

static void volume_cmd(drv_analytic *a, an_draw_ctx *x, const drv_cmd *c)
{
    drv_machine *m = a->m;
    an_frame *f = &a->f;
    const drv_host_params *hp = &m->host;
    const volchip_params *vp = &m->vol_p;
    const texchip_params *tp = &m->tex_p;
    const raster_params *rp = &m->raster_p;
    double wbytes = (double)(tp->width_bits / 8), tchips = (double)tp->chips;
    double e = x->entry;
    /* ---- the neighbourhood in the cache ---- */
    double data = e;
    int nmiss = 0;
    int32_t miss[DRV_MAX_NBR];
    for (int k = 0; k < c->nnbr; k++) {
        bool hit = true, ev = false;
        if (!a->cache.tex)
            break;
        int32_t v = cache_ref(&a->cache, c->nbr[k].ptr, c->nbr[k].block, &hit, &ev);
        if (hit) {
            f->hits++;
            data = maxd(data, a->cache.slot[v].ready);
            continue;
        }
        miss[nmiss++] = v;
        f->misses++;
        f->evictions += ev;
        a->cache.slot[v].ready = e;   /* set below, once its DMA is placed */
        (void)k;
    }
    if (nmiss) {
        /* The interrupt: joins the handler run not yet started, else a new run
        ** irq_latency after the later of its raising and the last run's return. */
        double per = (double)hp->irq_block_ps * nmiss;
        if (a->irq_any && a->irq_start >= e) {
            a->irq_end += per;
            f->irq_ps += per * (a->irq_end >= a->origin);
        } else {
            a->irq_any = true;
            a->irq_start = maxd(e, a->irq_end) + (double)hp->irq_latency_ps;
            a->irq_end = a->irq_start + (double)hp->irq_service_ps + per;
            f->handlers++;
            f->irq_ps += inwin(a, a->irq_start, a->irq_end);
        }
        f->interrupts++;
        f->dma_blocks += (uint64_t)nmiss;
        /* The DMA of each missing block, in order behind the bus's earlier work. */
        double b0 = maxd(a->bus_t, a->irq_end), t = b0;
        for (int i = 0; i < nmiss; i++) {
            int32_t v = miss[i];
            uint64_t bytes = x->d->dma_bytes[a->cache.slot[v].block];
            double dt = dma_ps(a, bytes);
            t += dt;
            a->cache.slot[v].ready = t;
            if (t >= a->origin) {   /* loaded in this window (docs/analytic.md) */
                f->loads++;
                f->bytes_loaded += bytes;
                bus_count(a, GSC_DMA, bytes, 0);
            }
            f->dma_bytes += bytes;
            /* the load port writes every copy, the chips sharing them */
            double ld = cyc_ps(ceil_div(ceil_div((double)bytes * (double)tp->copies, tchips), wbytes), tp->clock_hz);
            double l0 = maxd(a->tex_t, t);
            a->tex_t = l0 + ld;
            f->tex_ps += inwin(a, l0, a->tex_t);
            f->tex_items += tp->chips;
        }
        f->bus_ps += inwin(a, b0, t);
        a->bus_t = t;
        data = maxd(data, t);
    }
    /* ---- the chipset's clocks: the slowest pipe, or the LUT memory ---- */
    double cyc = ceil_div((double)c->voxels, (double)vp->voxels_per_clock);
    cyc = maxd(cyc, ceil_div((double)c->samples, (double)vp->samples_per_clock));
    if (c->compressed) {
        cyc = maxd(cyc, ceil_div((double)c->voxels, (double)vp->decode_voxels_per_clock));
        f->decoded += c->voxels;
    }
    if (vp->fragment_path == VOLCHIP_PATH_ACCUMULATION) {
        cyc = maxd(cyc, ceil_div((double)c->fragments, (double)vp->accum_pixels_per_clock));
        f->accum += c->fragments;
    }
    double lut = (double)lutmem_lookup_ps(&m->lut_p, c->voxels);
    if (lut > cyc_ps(cyc, vp->clock_hz)) {
        cyc = ceil(lut * (double)vp->clock_hz / PS);
        f->lut_bound++;
    }
    /* ---- its start: queued on its chipset, round robin ---- */
    size_t set = a->rr;
    a->rr = (a->rr + 1) % (size_t)vp->chipsets;
    int nchips = raster_nchips(m->raster);
    bool frags = c->frags && c->fragments;
    double queued = maxd(e, a->set_t[set]);     /* first in its chipset's queue */
    double st = maxd(queued, maxd(data, a->lut_ready));
    const char *why = "data";
    if (frags) {
        if (x->gate > st) {
            st = x->gate;
            why = "order";
        }
        for (int k = 0; k < nchips; k++)
            if (c->frags[k] && ras_room(a, k) > st) {
                st = ras_room(a, k);
                why = "raster";
            }
    }
    if (st > queued) {
        double w = inwin(a, queued, st);
        f->vol_stall_ps[set] += w;
        if (why[0] == 'd')
            f->stall_data_ps += w;
        else if (why[0] == 'o')
            f->stall_order_ps += w;
        else
            f->stall_raster_ps += w;
    }
    /* set-up, unless pipelined behind the chipset's previous block back to back */
    if (!(vp->setup_overlap && a->set_run[set] && st == a->set_t[set])) {
        cyc += (double)vp->setup_cycles;
        f->setup_cycles += vp->setup_cycles;
    }
    double compute = st + cyc_ps(cyc, vp->clock_hz);
    /* block + halo out of the texture RAM, split over the chips */
    double rd = cyc_ps(ceil_div(ceil_div((double)c->read_bytes, tchips), wbytes), tp->clock_hz);
    double r0 = maxd(a->tex_t, st);
    a->tex_t = r0 + rd;
    f->tex_ps += inwin(a, r0, a->tex_t);
    f->tex_items += tp->chips;
    f->reads++;
    f->bytes_read += c->read_bytes;
    double end = maxd(compute, a->tex_t);
    double wb = inwin(a, st, compute), ws = inwin(a, compute, end);
    f->vol_ps[set] += wb;
    f->vol_stall_ps[set] += ws;
    f->stall_texram_ps += ws;
    f->vol_blocks[set]++;
    f->jobs++;
    f->voxels_win += (double)c->voxels * share(a, st, compute);
    a->set_t[set] = end;
    a->set_run[set] = true;
    a->fifo[a->ncmd++ % a->fifo_cap] = st;     /* it leaves the queue */
    f->voxels += c->voxels;
    f->samples += c->samples;
    f->fragments += c->fragments;
    x->end = maxd(x->end, end);
    /* ---- its fragments, one batch, on each rasterizer chip ---- */
    if (frags) {
        x->last_frag_start = st;
        for (int k = 0; k < nchips; k++) {
            if (!c->frags[k])
                continue;
            double dt = cyc_ps((double)c->frags[k] * (double)rp->frag_cycles, rp->clock_hz);
            double r = ras_take(a, k, st, dt);
            f->ras_ps[k] += inwin(a, r - dt, r);
            f->ras_items[k]++;
            x->end = maxd(x->end, r);
        }
        f->batches++;
        f->frags += c->fragments;
    }
}

void drv_an_volume(drv_analytic *a, const drv_draw *d)
{
    drv_machine *m = a->m;
    an_frame *f = &a->f;
    const drv_host_params *hp = &m->host;
    /* the cache: the machine's texture chips (a new slot size flushed them) */
    if (m->tex && a->cache.tex != m->tex && !cache_reset(&a->cache, m->tex, m->tex_p.policy == TEX_FIFO))
        return;     /* out of memory: the draw costs nothing */
    /* ---- the host's prefix: setup (and scan), the state by PIO ---- */
    double h0 = a->host_t, t = h0 + (double)d->host_setup_ps;
    f->setup_ps += inwin(a, h0, t);
    f->scan_ps += (double)d->host_scan_ps * share(a, h0, t);
    f->draws++;
    if (d->state_bytes) {
        double dt = pio_ps(a, d->state_bytes);
        pio_take(a, t, dt);
        f->cmd_ps += inwin(a, t, t + dt);
        t += dt;
        bus_count(a, GSC_PIO, d->state_bytes, 0);
        f->pio_bytes += d->state_bytes;
    }
    /* ---- the LUT: one memory, so the host waits until the earlier draws are done ---- */
    if (d->lut_bytes) {
        double w0 = t;
        t = maxd(t, a->draws_end);
        f->wait_ps += inwin(a, w0, t);
        double dt = dma_ps(a, d->lut_bytes), b0 = maxd(a->bus_t, t);
        a->bus_t = b0 + dt;
        a->lut_ready = a->bus_t;
        f->bus_ps += inwin(a, b0, a->bus_t);
        bus_count(a, GSC_DMA, d->lut_bytes, 0);
        f->luts++;
    }
    an_draw_ctx x = { d, t, a->ras_gate, t, -1 };
    if (d->lut_bytes)
        x.end = maxd(x.end, a->lut_ready);
    /* ---- the commands, in PIO bursts of cmd_batch as the queue has room ---- */
    uint64_t batch = m->drv.cmd_batch ? m->drv.cmd_batch : 1;
    size_t n = d->ncmds;
    for (size_t i = 0; i < n; i += batch) {
        size_t k = n - i < batch ? n - i : batch;
        /* room: the burst's last command enters once the command fifo_commands
        ** before it has left the queue */
        uint64_t last = a->ncmd + k - 1;
        double room = last >= a->fifo_cap ? a->fifo[(last - a->fifo_cap) % a->fifo_cap] : 0;
        if (room > t) {
            f->wait_ps += inwin(a, t, room);
            t = room;
        }
        double build = cyc_ps((double)(hp->cmd_cycles * k), hp->clock_hz);
        double pio = pio_ps(a, k * m->drv.cmd_bytes);
        pio_take(a, t + build, pio);
        f->cmd_ps += inwin(a, t, t + build + pio);
        bus_count(a, GSC_PIO, k * m->drv.cmd_bytes, 0);
        t += build + pio;
        x.entry = t;
        for (size_t j = 0; j < k; j++)
            volume_cmd(a, &x, &d->cmds[i + j]);
    }
    f->commands += n;
    f->pio_bytes += n * m->drv.cmd_bytes;
    /* the draw's rasterizer ticket closes with its last batch (at once without any) */
    if (x.last_frag_start >= 0)
        a->ras_gate = maxd(a->ras_gate, x.last_frag_start);
    a->host_t = t;
    a->draws_end = maxd(a->draws_end, x.end);
    if (!m->drv.pipeline)
        a->host_t = maxd(a->host_t, x.end);
    if (x.end > f->end)
        f->end = x.end;
}

/* ---- the frame ---- */

sim_time drv_an_frame_time(drv_analytic *a, const drv_frame_info *fi)
{
    (void)fi;
    double d = a->f.end - a->origin;
    return d > 0 ? sim_u64_from_double(round(d), NULL) : 0;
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
    an_frame *f = &a->f;
    double span = (double)(fi->end > fi->t0 ? fi->end - fi->t0 : 0);
    double secs = span / PS;
    /* Every key of the event simulation's report, the models idle; then the
    ** figures of this model over them. */
    drv_report_frame(s, m, m->stream, fi);
    char key[80];
    /* bus */
    stats_set_u64(s, "bus.bytes", f->bytes_pio + f->bytes_dma, "B", "bytes that crossed the bus");
    stats_set_u64(s, "bus.bytes_pio", f->bytes_pio, "B", "bytes moved by this master");
    stats_set_u64(s, "bus.bytes_dma", f->bytes_dma, "B", "bytes moved by this master");
    stats_set_u64(s, "bus.transactions", f->trans_pio + f->trans_dma, "count", "bus transactions (bursts, PIO reads/writes)");
    stats_set_u64(s, "bus.transactions_pio", f->trans_pio, "count", "bus transactions of this master");
    stats_set_u64(s, "bus.transactions_dma", f->trans_dma, "count", "bus transactions of this master");
    stats_set_u64(s, "bus.transfers_pio", f->xfers_pio, "count", "transfers of this master completed");
    stats_set_u64(s, "bus.transfers_dma", f->xfers_dma, "count", "transfers of this master completed");
    stats_set_u64(s, "bus.tenures", f->tenures, "count", "bus tenures granted and ended");
    double bu = frac(f->bus_ps, span);
    stats_set_f64(s, "bus.utilization", bu, "fraction", "fraction of time the bus was in a tenure");
    stats_set_f64(s, "bus.mb_per_s", secs > 0 ? (double)(f->bytes_pio + f->bytes_dma) / secs / 1e6 : 0, "MB/s",
                  "sustained rate over the window (MB = 1e6 B)");
    stats_set_f64(s, "bus.busy_frac", bu, "fraction", "fraction of the run spent busy");
    stats_set_f64(s, "bus.idle_frac", 1 - bu, "fraction", "fraction of the run spent idle");
    stats_set_u64(s, "bus.work_items", f->trans_pio + f->trans_dma, "count", "transactions completed");
    /* host */
    double hbusy = f->setup_ps + f->cmd_ps + f->irq_ps;
    component(s, "host", hbusy, f->wait_ps, 0, span);
    stats_set_u64(s, "host.draws", f->draws, "count", "volume draws issued");
    stats_set_u64(s, "host.commands", f->commands, "count", "block commands written by PIO");
    stats_set_u64(s, "host.interrupts", f->interrupts, "count", "cache-miss interrupts raised");
    stats_set_u64(s, "host.irq_handlers", f->handlers, "count",
                  "interrupt handler runs (each programs DMA for every miss raised by then)");
    stats_set_f64(s, "host.blocks_per_handler", f->handlers ? (double)f->dma_blocks / (double)f->handlers : 0,
                  "blocks", "blocks transferred per handler run (the paper's transfer of at least 27 blocks at once)");
    stats_set_u64(s, "host.dma_blocks", f->dma_blocks, "blocks", "blocks programmed for DMA");
    stats_set_u64(s, "host.dma_bytes", f->dma_bytes, "B", "block bytes programmed for DMA");
    stats_set_u64(s, "host.pio_bytes", f->pio_bytes, "B", "bytes written by PIO (state and commands)");
    stats_set_u64(s, "host.lut_downloads", f->luts, "count", "classification LUT downloads (the LUT changed)");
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
            component(s, key, f->tex_ps, 0, f->tex_items / m->tex_p.chips, span);
    }
    stats_set_u64(s, "texchip.resident_blocks", (uint64_t)a->cache.used, "blocks", "blocks resident at the end");
    stats_set_u64(s, "texchip.hits", f->hits, "blocks", "block references found in the cache");
    stats_set_u64(s, "texchip.misses", f->misses, "blocks", "block references that had to be loaded");
    stats_set_f64(s, "texchip.miss_rate", f->hits + f->misses ? (double)f->misses / (double)(f->hits + f->misses) : 0,
                  "fraction", "misses / (hits + misses)");
    stats_set_u64(s, "texchip.loads", f->loads, "blocks", "blocks written through the load port");
    stats_set_u64(s, "texchip.bytes_loaded", f->bytes_loaded, "B", "bytes written through the load port");
    stats_set_u64(s, "texchip.evictions", f->evictions, "blocks", "blocks replaced");
    stats_set_u64(s, "texchip.bytes_read", f->bytes_read, "B", "bytes read by the volume chips");
    stats_set_f64(s, "texchip.busy_frac_max", m->tex ? frac(f->tex_ps, span) : 0, "fraction",
                  "busy fraction of the busiest texture chip's RAM");
    /* volume chipsets */
    uint64_t nsets = m->vol_p.chipsets;
    double vsum = 0, vmax = 0, per = span * (double)nsets;
    uint64_t blocks = 0;
    for (uint64_t c = 0; c < nsets; c++) {
        snprintf(key, sizeof key, "volchip%llu", (unsigned long long)c);
        component(s, key, f->vol_ps[c], f->vol_stall_ps[c], f->vol_blocks[c], span);
        vsum += frac(f->vol_ps[c], span);
        vmax = maxd(vmax, frac(f->vol_ps[c], span));
        blocks += f->vol_blocks[c];
    }
    stats_set_u64(s, "volchip.blocks", blocks, "blocks", "blocks processed");
    stats_set_u64(s, "volchip.voxels", f->voxels, "voxels", "voxels classified and shaded");
    stats_set_f64(s, "volchip.voxels_in_window", f->voxels_win, "voxels",
                  "voxels the chipsets worked through during the window, each block's spread over its "
                  "datapath time (the rate the window saw; volchip.voxels counts blocks finished)");
    stats_set_u64(s, "volchip.samples", f->samples, "samples", "samples interpolated");
    stats_set_u64(s, "volchip.fragments", f->fragments, "fragments",
                  "fragments sent to the rasterizers (accumulation path: final pixels)");
    stats_set_u64(s, "volchip.decoded_voxels", f->decoded, "voxels",
                  "voxels of compressed blocks decoded (blocks started in the window)");
    stats_set_u64(s, "volchip.setup_cycles", f->setup_cycles, "cycles",
                  "block set-up clocks charged, summed over chipsets (not hidden behind a previous block)");
    stats_set_u64(s, "volchip.accum_pixels", f->accum, "pixels",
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
        component(s, key, f->ras_ps[c], 0, f->ras_items[c], span);
        rsum += f->ras_ps[c];
        rmax = maxd(rmax, f->ras_ps[c]);
    }
    stats_set_f64(s, "raster.imbalance", rsum > 0 ? rmax * nr / rsum : 1, "",
                  "busiest rasterizer chip's work / mean chip work (1 = balanced)");
    stats_set_f64(s, "raster.busy_frac_max", frac(rmax, span), "fraction", "busy fraction of the busiest rasterizer chip");
    stats_set_f64(s, "raster.busy_frac_mean", nr ? frac(rsum / nr, span) : 0, "fraction",
                  "mean busy fraction of the rasterizer chips");
    stats_set_u64(s, "raster.pixels", f->pixels, "pixels", "Gouraud z-buffered pixels written");
    stats_set_u64(s, "raster.fragments", f->frags, "fragments", "volume fragments z-tested and blended");
    stats_set_u64(s, "raster.clear_pixels", f->clear_pixels, "pixels", "pixels cleared");
    stats_set_u64(s, "raster.setups", f->setups, "setups", "triangle set-ups (one per chip a triangle touches)");
    stats_set_u64(s, "raster.batches", f->batches, "batches", "batches accepted");
    /* geometry path */
    component(s, "distributor", f->dist_ps, 0, f->dist_items, span);
    const lightchip_params *lp = geom_lightchip_params(m->geom);
    for (uint64_t u = 0; u < lp->count && u < 16; u++) {
        snprintf(key, sizeof key, "light%llu", (unsigned long long)u);
        component(s, key, f->light_ps[u], 0, f->light_items[u], span);
    }
    component(s, "chip2d", f->c2d_ps, 0, f->c2d_items, span);
    component(s, "concentrator", f->conc_ps, 0, f->conc_items, span);
    stats_set_u64(s, "geom.batches", f->g_batches, "batches", "triangle batches and 2D commands submitted");
    stats_set_u64(s, "geom.commands", f->g_cmds, "commands", "commands dealt to the lighting chips and the 2D chip");
    stats_set_u64(s, "geom.triangles", f->g_tris, "triangles", "triangles submitted");
    stats_set_u64(s, "geom.vertices", f->g_verts, "vertices", "vertices processed by the lighting chips (strip cuts repeat 2)");
    stats_set_u64(s, "geom.strips", f->g_strips, "strips", "strips (independent triangles count one each) set up by the lighting chips");
    stats_set_u64(s, "geom.pixels", f->g_pixels, "pixels", "pixels covered by the submitted work");
    stats_set_u64(s, "geom.dma_bytes", f->g_dma_bytes, "B", "command and vertex bytes DMA'd to the board");
    stats_set_f64(s, "geom.triangles_per_s", secs > 0 ? (double)f->g_tris / secs : 0, "1/s",
                  "triangles rasterized per second of simulated time in the window");
    stats_set_f64(s, "geom.vertices_per_s", secs > 0 ? (double)f->g_verts / secs : 0, "1/s",
                  "lighting-chip vertices completed per second of simulated time");
    /* the summary's figures from those */
    stats_set_u64(s, "summary.cache.hits", f->hits, "blocks",
                  "block references (27 per block command) found resident or already loading");
    stats_set_u64(s, "summary.cache.misses", f->misses, "blocks", "block references that had to be loaded");
    stats_set_f64(s, "summary.cache.miss_rate", f->hits + f->misses ? (double)f->misses / (double)(f->hits + f->misses) : 0,
                  "fraction", "misses / (hits + misses)");
    stats_set_u64(s, "summary.cache.bytes_loaded", f->bytes_loaded, "B",
                  "bytes DMA'd into the texture RAM through the load port");
    stats_set_u64(s, "summary.cache.interrupts", f->interrupts, "count", "cache-miss interrupts");
    stats_set_u64(s, "summary.bus.bytes", f->bytes_pio + f->bytes_dma, "B", "bytes over the GSC bus");
    stats_set_f64(s, "summary.bus.utilization", bu, "fraction", "fraction of the frame the bus was in a tenure");
    stats_set_f64(s, "summary.voxels_per_s", secs > 0 ? f->voxels_win / secs : 0, "voxels/s",
                  "voxels the volume chips processed in the frame's window per simulated second");
    double bpv = fi->voxels_processed ? (double)fi->voxel_bytes / (double)fi->voxels_processed : 0;
    double need = f->voxels_win * bpv, served = 0;
    if (need > 0) {
        served = 1 - (double)f->bytes_loaded / need;
        served = served < 0 ? 0 : served;
    }
    stats_set_f64(s, "summary.cache.served_frac", served, "fraction",
                  "share of the window's processed voxel bytes that did not cross the bus in the window "
                  "(served by blocks already resident): 1 - bytes_loaded / (voxels x bytes per voxel)");
    char buf[192];
    double busy = 0;
    drv_report_bottleneck(s, m, buf, sizeof buf, &busy);
    stats_set_str(s, "summary.bottleneck", buf,
                  "the resource with the highest busy fraction and why it is busy, or the latency "
                  "the chipsets waited on (docs/stats.md)");
    stats_set_f64(s, "summary.bottleneck_busy_frac", busy, "fraction", "that resource's busy fraction");
    stats_set_f64(s, "summary.raster_imbalance", rsum > 0 ? rmax * nr / rsum : 1, "ratio",
                  "busiest rasterizer chip's work / mean chip work");
    stats_set_f64(s, "host.real_time_factor", fi->wall_s > 0 ? secs / fi->wall_s : 0, "ratio",
                  "simulated seconds per wall-clock second (> 1: faster than the real machine)");
    /* The next frame: its window starts at this close, its demands cleared. */
    a->origin += span;
    memset(f, 0, sizeof *f);
    f->end = a->origin;
}
