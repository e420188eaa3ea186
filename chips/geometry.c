/*
** chips/geometry.c -- the geometry path as a pipeline of chip timing models
** (see geometry.h). Flow of one command:
**   host queue --DMA--> dist_in --distributor--> unit_in[u] --lighting chip u
**   (or the 2D chip)--> unit_out[u] --concentrator, in submission order-->
**   raster_submit_prims.
** A stage is busy while it works on its command, stalled while the finished
** command cannot enter the next queue, idle when its input is empty.
*/
#include "chips/geometry.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/clock.h"
#include "sim/link.h"
#include "sim/error.h"

const cfg_section *const geom_sections[GEOM_NSECTIONS] = {
    &distributor_section, &chip2d_section, &lightchip_section, &concentrator_section
};

#define GEOM_MAX_DIM   32768        /* drawable and 2D coordinate range */
#define GEOM_SLAB      256          /* commands allocated at a time */
#define GEOM_NO_BATCH  UINT32_MAX

typedef enum { GEOM_CMD_TRI = 0, GEOM_CMD_2D = 1 } geom_cmd_kind;

/* One command: a strip piece or a triangle group (or a 2D operation), with its
** pixel and set-up counts per rasterizer chip computed at submit time. */
typedef struct geom_cmd {
    struct geom_cmd *next;          /* host queue, or free list */
    struct geom_cmd *order_next;    /* submission order, for the concentrator */
    uint32_t         batch;
    int              unit;          /* lighting chip index; nlight = the 2D chip */
    geom_cmd_kind    kind;
    chip2d_op        op2d;
    raster_op        rop;
    int              lights;
    uint32_t         strips, vertices, triangles;
    uint64_t         bytes, pixels;
    uint32_t        *pix, *prims;   /* nchips each */
} geom_cmd;

typedef struct geom_slab {
    struct geom_slab *next;
    geom_cmd         *cmds;
    uint32_t         *counts;
} geom_slab;

typedef struct geom_batch {
    sim_handler  fn;
    void        *ctx;
    uint64_t     arg;
    uint32_t     left;              /* commands not yet rasterized */
    uint32_t     unsent;            /* commands not yet accepted by the rasterizers */
    uint64_t     ticket;            /* its place in the rasterizers' input order */
    uint32_t     next_free;
    sim_event_id ev;                /* completion of an empty batch */
    bool         used;
} geom_batch;

typedef struct geom_stage {
    geom_path     *g;
    int            index;           /* unit index (lighting chips, 2D chip) */
    sim_component *comp;
    sim_clock      clock;
    geom_cmd      *cur;             /* in service, or finished and blocked */
    bool           blocked;
    sim_event_id   ev;              /* pending finish */
} geom_stage;

struct geom_path {
    sim_kernel    *k;
    gsc_bus       *bus;
    raster_array  *r;
    int            nchips, nlight, nunits;

    distributor    dist;
    lightchip      light[LIGHTCHIP_MAX];
    chip2d         c2d;
    concentrator   conc;

    geom_stage     dstage, cstage, ustage[LIGHTCHIP_MAX + 1];
    sim_link      *dist_in;
    sim_link      *unit_in[LIGHTCHIP_MAX + 1], *unit_out[LIGHTCHIP_MAX + 1];

    geom_cmd      *host_head, *host_tail;   /* awaiting DMA */
    uint32_t       dma_inflight;
    geom_cmd      *order_head, *order_tail; /* not yet taken by the concentrator */
    geom_cmd      *free_cmds;
    geom_slab     *slabs;

    geom_batch    *batches;
    uint32_t       nbatches, free_batch;
    size_t         pending;
    int            next_light;

    sim_time       window_start;
    uint64_t       n_batches, n_cmds, n_tris, n_verts, n_strips, n_pixels, dma_bytes;
    uint64_t       tris_done, verts_done;
    char           err[256];
};

static void internal_error(const char *what)
{
    /* A broken invariant of this file, never bad input: stop loudly. */
    fprintf(stderr, "chips/geometry.c: internal error: %s\n", what);
    abort();
}

/* ------------------------------------------------------------ coverage */

/* Covered pixel centres of a convex polygon (window coordinates), half-open in
** x and y, inside [x0,x1)x[y0,y1); per-chip counts added to per_chip. */
static uint64_t poly_coverage(const raster_array *r, const double (*p)[2], int n,
                              int x0, int y0, int x1, int y1, uint32_t *per_chip)
{
    if (n < 3 || x0 >= x1 || y0 >= y1)
        return 0;
    double ymin = p[0][1], ymax = p[0][1];
    for (int i = 0; i < n; i++) {
        if (!isfinite(p[i][0]) || !isfinite(p[i][1]))
            return 0;
        if (p[i][1] < ymin) ymin = p[i][1];
        if (p[i][1] > ymax) ymax = p[i][1];
    }
    double fy0 = ceil(ymin - 0.5), fy1 = ceil(ymax - 0.5);
    if (fy0 < y0) fy0 = y0;
    if (fy1 > y1) fy1 = y1;
    if (!(fy0 < fy1))
        return 0;
    int nch = raster_nchips(r);
    uint64_t total = 0;
    for (int y = (int)fy0; y < (int)fy1; y++) {
        double yc = y + 0.5, lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < n; i++) {
            const double *a = p[i], *b = p[(i + 1) % n];
            if ((a[1] <= yc) == (b[1] <= yc))
                continue;
            double x = a[0] + (yc - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if (x < lo) lo = x;
            if (x > hi) hi = x;
        }
        if (!(lo < hi))
            continue;
        double fx0 = ceil(lo - 0.5), fx1 = ceil(hi - 0.5);
        if (fx0 < x0) fx0 = x0;
        if (fx1 > x1) fx1 = x1;
        if (!(fx0 < fx1))
            continue;
        int px0 = (int)fx0;
        uint32_t len = (uint32_t)(fx1 - fx0);
        total += len;
        if (!per_chip)
            continue;
        int c0 = raster_chip_of(r, px0, y);
        uint32_t q = len / (uint32_t)nch, rem = len % (uint32_t)nch;
        if (q)
            for (int c = 0; c < nch; c++)
                per_chip[c] += q;
        for (uint32_t j = 0; j < rem; j++)
            per_chip[(c0 + (int)j) % nch]++;
    }
    return total;
}

uint64_t geom_triangle_coverage(const raster_array *r, const double xy[3][2],
                                int x0, int y0, int x1, int y1, uint32_t *per_chip)
{
    if (!r || !xy)
        return 0;
    return poly_coverage(r, xy, 3, x0, y0, x1, y1, per_chip);
}

/* Keep the part of polygon in (n vertices, clip space) where a*z + b*w + c >= 0. */
static int clip_plane(const double (*in)[4], int n, double (*out)[4], double a, double b, double c)
{
    int m = 0;
    for (int i = 0; i < n; i++) {
        const double *p = in[i], *q = in[(i + 1) % n];
        double dp = a * p[2] + b * p[3] + c, dq = a * q[2] + b * q[3] + c;
        if (dp >= 0)
            memcpy(out[m++], p, sizeof(double[4]));
        if ((dp >= 0) != (dq >= 0)) {
            double t = dp / (dp - dq);
            for (int j = 0; j < 4; j++)
                out[m][j] = p[j] + t * (q[j] - p[j]);
            m++;
        }
    }
    return m;
}

/* The clip-space to window mapping and the pixel rectangle drawn into. */
typedef struct geom_view {
    double m[16];                   /* projection * modelview, column-major */
    double vx, vy, vw, vh;
    int    x0, y0, x1, y1;
} geom_view;

static void transform(const geom_view *v, const float *pos, double out[4])
{
    double x = pos[0], y = pos[1], z = pos[2];
    for (int r = 0; r < 4; r++)
        out[r] = v->m[r] * x + v->m[4 + r] * y + v->m[8 + r] * z + v->m[12 + r];
}

/* Clip a clip-space triangle to near, far and w > 0, project it and count it. */
static uint64_t clip_triangle_coverage(const raster_array *r, const geom_view *v,
                                       const double (*tri)[4], uint32_t *per_chip)
{
    double a[8][4], b[8][4], win[8][2];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 4; j++)
            if (!isfinite(tri[i][j]))
                return 0;
    int n = clip_plane(tri, 3, a, 1, 1, 0);         /* near: z >= -w */
    n = clip_plane((const double (*)[4])a, n, b, -1, 1, 0);   /* far: z <= w */
    n = clip_plane((const double (*)[4])b, n, a, 0, 1, -1e-12); /* in front of the eye */
    if (n < 3)
        return 0;
    for (int i = 0; i < n; i++) {
        win[i][0] = v->vx + (a[i][0] / a[i][3] + 1) * 0.5 * v->vw;
        win[i][1] = v->vy + (a[i][1] / a[i][3] + 1) * 0.5 * v->vh;
    }
    return poly_coverage(r, (const double (*)[2])win, n, v->x0, v->y0, v->x1, v->y1, per_chip);
}

/* ------------------------------------------------------------ allocation */

static geom_cmd *cmd_alloc(geom_path *g)
{
    if (!g->free_cmds) {
        geom_slab *s = calloc(1, sizeof *s);
        if (!s)
            return NULL;
        s->cmds = calloc(GEOM_SLAB, sizeof *s->cmds);
        s->counts = calloc((size_t)GEOM_SLAB * 2 * (size_t)g->nchips, sizeof *s->counts);
        if (!s->cmds || !s->counts) {
            free(s->cmds);
            free(s->counts);
            free(s);
            return NULL;
        }
        for (int i = 0; i < GEOM_SLAB; i++) {
            geom_cmd *c = &s->cmds[i];
            c->pix = s->counts + (size_t)i * 2 * (size_t)g->nchips;
            c->prims = c->pix + g->nchips;
            c->next = g->free_cmds;
            g->free_cmds = c;
        }
        s->next = g->slabs;
        g->slabs = s;
    }
    geom_cmd *c = g->free_cmds;
    g->free_cmds = c->next;
    uint32_t *pix = c->pix, *prims = c->prims;
    memset(c, 0, sizeof *c);
    c->pix = pix;
    c->prims = prims;
    memset(pix, 0, 2 * (size_t)g->nchips * sizeof *pix);
    return c;
}

static void cmd_free(geom_path *g, geom_cmd *c)
{
    c->next = g->free_cmds;
    g->free_cmds = c;
}

static uint32_t batch_alloc(geom_path *g)
{
    if (g->free_batch == GEOM_NO_BATCH) {
        uint32_t n = g->nbatches ? g->nbatches * 2 : 16;
        if (n <= g->nbatches || n >= GEOM_NO_BATCH)
            return GEOM_NO_BATCH;
        geom_batch *b = realloc(g->batches, (size_t)n * sizeof *b);
        if (!b)
            return GEOM_NO_BATCH;
        for (uint32_t i = g->nbatches; i < n; i++) {
            b[i].used = false;
            b[i].next_free = i + 1 < n ? i + 1 : GEOM_NO_BATCH;
        }
        g->batches = b;
        g->free_batch = g->nbatches;
        g->nbatches = n;
    }
    uint32_t i = g->free_batch;
    g->free_batch = g->batches[i].next_free;
    memset(&g->batches[i], 0, sizeof g->batches[i]);
    g->batches[i].used = true;
    return i;
}

static void batch_finish(geom_path *g, uint32_t i)
{
    geom_batch *b = &g->batches[i];
    sim_handler fn = b->fn;
    void *ctx = b->ctx;
    uint64_t arg = b->arg;
    b->used = false;
    b->next_free = g->free_batch;
    g->free_batch = i;
    g->pending--;
    if (fn)
        fn(g->k, ctx, arg);
}

/* ------------------------------------------------------------ pipeline */

static void stage_start(geom_stage *st, geom_cmd *cmd, uint64_t cycles, sim_handler finish)
{
    sim_kernel *k = st->g->k;
    sim_time now = sim_now(k);
    st->cur = cmd;
    st->blocked = false;
    sim_comp_state(st->comp, now, SIM_BUSY);
    st->ev = sim_schedule_at(k, sim_clock_after(&st->clock, now, cycles), 0, finish, st, 0);
    if (!st->ev)
        internal_error("cannot schedule a stage's completion");
}

/* The stage's command has left: idle until the next one is taken. */
static void stage_release(geom_stage *st)
{
    st->cur = NULL;
    st->blocked = false;
    sim_comp_state(st->comp, sim_now(st->g->k), SIM_IDLE);
}

static void stage_block(geom_stage *st)
{
    if (!st->blocked)
        sim_comp_state(st->comp, sim_now(st->g->k), SIM_STALLED);
    st->blocked = true;
}

static bool push_cmd(sim_link *l, geom_cmd *cmd)
{
    sim_msg m;
    memset(&m, 0, sizeof m);
    m.ptr = cmd;
    return sim_link_push(l, &m);
}

static void dist_pump(sim_kernel *k, void *ctx, uint64_t arg);

static void dma_arrive(geom_path *g, geom_cmd *cmd)
{
    g->dma_inflight--;
    if (!push_cmd(g->dist_in, cmd))
        internal_error("distributor input overflow despite DMA credits");
}

static void dma_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    dma_arrive(ctx, (geom_cmd *)(uintptr_t)arg);
}

/* Start DMA of queued commands while the distributor's FIFO has room for them. */
static void dma_pump(geom_path *g)
{
    while (g->host_head &&
           g->dma_inflight + sim_link_count(g->dist_in) < g->dist.p.queue_depth) {
        geom_cmd *cmd = g->host_head;
        g->host_head = cmd->next;
        if (!g->host_head)
            g->host_tail = NULL;
        cmd->next = NULL;
        g->dma_inflight++;
        g->dma_bytes += cmd->bytes;
        if (!g->bus) {
            dma_arrive(g, cmd);
        } else if (!gsc_transfer(g->bus, GSC_DMA, cmd->bytes, dma_done, g,
                                 (uint64_t)(uintptr_t)cmd)) {
            snprintf(g->err, sizeof g->err, "geometry DMA refused by the bus: %s",
                     gsc_error(g->bus));
            dma_arrive(g, cmd);     /* carry on without the bus cost */
        }
    }
}

static void dist_finish(sim_kernel *k, void *ctx, uint64_t arg);

static void dist_forward(geom_path *g)
{
    geom_stage *st = &g->dstage;
    if (push_cmd(g->unit_in[st->cur->unit], st->cur)) {
        stage_release(st);
        dist_pump(g->k, g, 0);
    } else {
        stage_block(st);
    }
}

static void dist_pump(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    geom_path *g = ctx;
    if (g->dstage.cur)
        return;
    sim_msg m;
    if (!sim_link_pop(g->dist_in, &m))
        return;
    geom_cmd *cmd = m.ptr;
    stage_start(&g->dstage, cmd, distributor_charge(&g->dist, cmd->bytes), dist_finish);
    dma_pump(g);                    /* a FIFO slot is free again */
}

static void dist_finish(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    geom_stage *st = ctx;
    st->ev = 0;
    dist_forward(st->g);
}

static void dist_space(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    geom_path *g = ctx;
    if (g->dstage.blocked)
        dist_forward(g);
}

static void unit_pump(sim_kernel *k, void *ctx, uint64_t arg);
static void unit_finish(sim_kernel *k, void *ctx, uint64_t arg);

static void unit_forward(geom_stage *st)
{
    geom_path *g = st->g;
    if (push_cmd(g->unit_out[st->index], st->cur)) {
        stage_release(st);
        unit_pump(g->k, st, 0);
    } else {
        stage_block(st);
    }
}

static void unit_pump(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    geom_stage *st = ctx;
    geom_path *g = st->g;
    if (st->cur)
        return;
    sim_msg m;
    if (!sim_link_pop(g->unit_in[st->index], &m))
        return;
    geom_cmd *cmd = m.ptr;
    uint64_t cycles = st->index < g->nlight
        ? lightchip_charge(&g->light[st->index], cmd->strips, cmd->vertices, cmd->lights)
        : chip2d_charge(&g->c2d, cmd->op2d, cmd->pixels);
    stage_start(st, cmd, cycles, unit_finish);
}

static void unit_finish(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    geom_stage *st = ctx;
    st->ev = 0;
    unit_forward(st);
}

static void unit_space(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    geom_stage *st = ctx;
    if (st->blocked)
        unit_forward(st);
}

static void conc_pump(sim_kernel *k, void *ctx, uint64_t arg);
static void conc_space(sim_kernel *k, void *ctx, uint64_t arg);

static void raster_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    geom_path *g = ctx;
    geom_cmd *cmd = (geom_cmd *)(uintptr_t)arg;
    uint32_t b = cmd->batch;
    g->tris_done += cmd->triangles;
    g->verts_done += cmd->vertices;
    cmd_free(g, cmd);
    if (--g->batches[b].left == 0)
        batch_finish(g, b);
}

static void conc_forward(geom_path *g)
{
    geom_stage *st = &g->cstage;
    geom_cmd *cmd = st->cur;
    geom_batch *b = &g->batches[cmd->batch];
    if (!raster_turn(g->r, b->ticket)) {
        /* Earlier work (a volume draw) still feeds the rasterizers: wait in order. */
        stage_block(st);
        if (!raster_on_turn(g->r, conc_space, g))
            internal_error(raster_error(g->r));
        return;
    }
    uint64_t ticket = b->ticket;
    bool last = b->unsent == 1;
    if (raster_submit_ordered(g->r, ticket, cmd->rop, cmd->pix,
                              cmd->kind == GEOM_CMD_TRI ? cmd->prims : NULL,
                              raster_done, g, (uint64_t)(uintptr_t)cmd)) {
        /* (raster_done runs as its own event: b is still this batch here) */
        b->unsent--;
        if (last)
            raster_ticket_close(g->r, ticket);
        stage_release(st);
        conc_pump(g->k, g, 0);
    } else if (raster_error(g->r)[0]) {
        internal_error(raster_error(g->r));
    } else {
        stage_block(st);
        if (!raster_on_space(g->r, conc_space, g))
            internal_error(raster_error(g->r));
    }
}

static void conc_finish(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    geom_stage *st = ctx;
    st->ev = 0;
    conc_forward(st->g);
}

static void conc_pump(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    geom_path *g = ctx;
    geom_cmd *cmd = g->order_head;
    if (g->cstage.cur || !cmd)
        return;
    sim_msg m;
    if (!sim_link_pop(g->unit_out[cmd->unit], &m))
        return;                     /* the next command in order is not there yet */
    if (m.ptr != cmd)
        internal_error("concentrator input out of order");
    g->order_head = cmd->order_next;
    if (!g->order_head)
        g->order_tail = NULL;
    stage_start(&g->cstage, cmd, concentrator_charge(&g->conc, cmd->vertices), conc_finish);
}

static void conc_space(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    geom_path *g = ctx;
    if (g->cstage.blocked)
        conc_forward(g);
}

/* ------------------------------------------------------------ create */

static bool fill_section(const cfg *c, const cfg_section *sec, void *out,
                         void (*defaults)(void *), char *err, size_t errlen)
{
    if (!c) {
        defaults(out);
        return true;
    }
    if (!cfg_fill(c, sec->name, out))
        return sim_errf(err, errlen, "geom_create: the configuration has no [%s] section", sec->name);
    return true;
}

static void dist_defaults(void *p) { distributor_params_default(p); }
static void light_defaults(void *p) { lightchip_params_default(p); }
static void conc_defaults(void *p) { concentrator_params_default(p); }
static void c2d_defaults(void *p) { chip2d_params_default(p); }

static void stage_init(geom_stage *st, geom_path *g, int index, sim_component *comp, uint64_t hz)
{
    st->g = g;
    st->index = index;
    st->comp = comp;
    st->clock.name = comp->name;
    st->clock.hz = hz;
}

geom_path *geom_create(sim_kernel *k, gsc_bus *bus, raster_array *r, const cfg *c,
                       char *err, size_t errlen)
{
    distributor_params dp;
    lightchip_params lp;
    concentrator_params cp;
    chip2d_params tp;
    if (!k || !r) {
        sim_errf(err, errlen, "geom_create: no %s", k ? "rasterizers" : "kernel");
        return NULL;
    }
    if (!fill_section(c, &distributor_section, &dp, dist_defaults, err, errlen) ||
        !fill_section(c, &lightchip_section, &lp, light_defaults, err, errlen) ||
        !fill_section(c, &concentrator_section, &cp, conc_defaults, err, errlen) ||
        !fill_section(c, &chip2d_section, &tp, c2d_defaults, err, errlen))
        return NULL;
    if (!distributor_params_check(&dp, err, errlen) || !lightchip_params_check(&lp, err, errlen) ||
        !concentrator_params_check(&cp, err, errlen) || !chip2d_params_check(&tp, err, errlen))
        return NULL;
    geom_path *g = calloc(1, sizeof *g);
    if (!g) {
        sim_errf(err, errlen, "geom_create: out of memory");
        return NULL;
    }
    g->k = k;
    g->bus = bus;
    g->r = r;
    g->nchips = raster_nchips(r);
    g->nlight = (int)lp.count;
    g->nunits = g->nlight + 1;
    g->free_batch = GEOM_NO_BATCH;
    distributor_init(&g->dist, &dp, "distributor");
    concentrator_init(&g->conc, &cp, "concentrator");
    chip2d_init(&g->c2d, &tp, "chip2d");
    stage_init(&g->dstage, g, 0, &g->dist.comp, dp.clock_hz);
    stage_init(&g->cstage, g, 0, &g->conc.comp, cp.clock_hz);
    g->dist_in = sim_link_create(k, "geom.dist_in", 0, (uint32_t)dp.queue_depth, 0);
    bool ok = g->dist_in != NULL;
    for (int u = 0; u < g->nunits; u++) {
        char name[80];
        sim_component *comp;
        uint64_t depth, hz;
        if (u < g->nlight) {
            snprintf(name, sizeof name, "light%d", u);
            lightchip_init(&g->light[u], &lp, name);
            comp = &g->light[u].comp;
            depth = lp.queue_depth;
            hz = lp.clock_hz;
        } else {
            comp = &g->c2d.comp;
            depth = tp.queue_depth;
            hz = tp.clock_hz;
        }
        stage_init(&g->ustage[u], g, u, comp, hz);
        snprintf(name, sizeof name, "geom.%s_in", comp->name);
        g->unit_in[u] = sim_link_create(k, name, 0, (uint32_t)depth, 0);
        snprintf(name, sizeof name, "geom.%s_out", comp->name);
        g->unit_out[u] = sim_link_create(k, name, 0, (uint32_t)cp.queue_depth, 0);
        ok = ok && g->unit_in[u] && g->unit_out[u];
    }
    if (!ok) {
        sim_errf(err, errlen, "geom_create: cannot create the stage queues (out of memory)");
        geom_destroy(g);
        return NULL;
    }
    sim_link_on_arrive(g->dist_in, dist_pump, g);
    for (int u = 0; u < g->nunits; u++) {
        sim_link_on_space(g->unit_in[u], dist_space, g);
        sim_link_on_arrive(g->unit_in[u], unit_pump, &g->ustage[u]);
        sim_link_on_space(g->unit_out[u], unit_space, &g->ustage[u]);
        sim_link_on_arrive(g->unit_out[u], conc_pump, g);
    }
    g->window_start = sim_now(k);
    return g;
}

void geom_destroy(geom_path *g)
{
    if (!g)
        return;
    geom_stage *st[2] = { &g->dstage, &g->cstage };
    for (int i = 0; i < 2; i++)
        if (st[i]->ev)
            sim_cancel(g->k, st[i]->ev);
    for (int u = 0; u < g->nunits; u++) {
        if (g->ustage[u].ev)
            sim_cancel(g->k, g->ustage[u].ev);
        if (g->unit_in[u])
            sim_link_destroy(g->unit_in[u]);
        if (g->unit_out[u])
            sim_link_destroy(g->unit_out[u]);
    }
    if (g->dist_in)
        sim_link_destroy(g->dist_in);
    for (uint32_t i = 0; i < g->nbatches; i++)
        if (g->batches[i].used && g->batches[i].ev)
            sim_cancel(g->k, g->batches[i].ev);
    while (g->slabs) {
        geom_slab *s = g->slabs;
        g->slabs = s->next;
        free(s->cmds);
        free(s->counts);
        free(s);
    }
    free(g->batches);
    free(g);
}

const char *geom_error(const geom_path *g) { return g->err; }
size_t geom_pending(const geom_path *g) { return g->pending; }
const distributor_params *geom_distributor_params(const geom_path *g) { return &g->dist.p; }
const lightchip_params *geom_lightchip_params(const geom_path *g) { return &g->light[0].p; }
const concentrator_params *geom_concentrator_params(const geom_path *g) { return &g->conc.p; }
const chip2d_params *geom_chip2d_params(const geom_path *g) { return &g->c2d.p; }

/* ------------------------------------------------------------ submit */

static void empty_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    geom_path *g = ctx;
    g->batches[arg].ev = 0;
    batch_finish(g, (uint32_t)arg);
}

static void enqueue(geom_path *g, geom_cmd *cmd)
{
    if (g->host_tail)
        g->host_tail->next = cmd;
    else
        g->host_head = cmd;
    g->host_tail = cmd;
    if (g->order_tail)
        g->order_tail->order_next = cmd;
    else
        g->order_head = cmd;
    g->order_tail = cmd;
    g->n_cmds++;
}

/* A batch: its record, and `ncmds` fresh commands chained through ->next
** (all or nothing). */
static bool batch_begin(geom_path *g, uint64_t ncmds, sim_handler done, void *ctx, uint64_t arg,
                        uint32_t *bi, geom_cmd **cmds)
{
    *bi = batch_alloc(g);
    if (*bi == GEOM_NO_BATCH)
        goto oom;
    geom_batch *b = &g->batches[*bi];
    b->fn = done;
    b->ctx = ctx;
    b->arg = arg;
    b->left = (uint32_t)ncmds;
    b->unsent = (uint32_t)ncmds;
    *cmds = NULL;
    for (uint64_t i = 0; i < ncmds; i++) {
        geom_cmd *c = cmd_alloc(g);
        if (!c)
            goto undo;
        c->next = *cmds;
        *cmds = c;
    }
    /* The ticket last: once taken it must be closed, or later items wait forever. */
    if (!raster_ticket(g->r, &b->ticket))
        goto undo;
    g->pending++;
    g->n_batches++;
    return true;
undo:
    while (*cmds) {
        geom_cmd *n = (*cmds)->next;
        cmd_free(g, *cmds);
        *cmds = n;
    }
    b->used = false;
    b->next_free = g->free_batch;
    g->free_batch = *bi;
oom:
    snprintf(g->err, sizeof g->err, "out of memory");
    return false;
}

static int enabled_lights(const vx_state *s)
{
    int n = 0;
    if (!s->lighting)
        return 0;
    for (int i = 0; i < VX_NUM_LIGHTS; i++)
        n += s->light[i].enabled;
    return n;
}

static bool view_setup(geom_path *g, const vx_state *s, geom_view *v)
{
    if (s->width < 1 || s->width > GEOM_MAX_DIM || s->height < 1 || s->height > GEOM_MAX_DIM) {
        snprintf(g->err, sizeof g->err, "geom_submit: drawable %dx%d is out of range [1, %d]",
                 s->width, s->height, GEOM_MAX_DIM);
        return false;
    }
    const int *vp = s->viewport;
    if (vp[2] < 0 || vp[3] < 0 || vp[0] < -GEOM_MAX_DIM || vp[0] > GEOM_MAX_DIM ||
        vp[1] < -GEOM_MAX_DIM || vp[1] > GEOM_MAX_DIM || vp[2] > 2 * GEOM_MAX_DIM ||
        vp[3] > 2 * GEOM_MAX_DIM) {
        snprintf(g->err, sizeof g->err, "geom_submit: viewport (%d, %d, %d, %d) is out of range",
                 vp[0], vp[1], vp[2], vp[3]);
        return false;
    }
    for (int c = 0; c < 4; c++)
        for (int r = 0; r < 4; r++) {
            double a = 0;
            for (int j = 0; j < 4; j++)
                a += s->projection[j * 4 + r] * s->modelview[c * 4 + j];
            v->m[c * 4 + r] = a;
        }
    v->vx = vp[0];
    v->vy = vp[1];
    v->vw = vp[2];
    v->vh = vp[3];
    v->x0 = vp[0] > 0 ? vp[0] : 0;
    v->y0 = vp[1] > 0 ? vp[1] : 0;
    v->x1 = vp[0] + vp[2] < s->width ? vp[0] + vp[2] : s->width;
    v->y1 = vp[1] + vp[3] < s->height ? vp[1] + vp[3] : s->height;
    return true;
}

bool geom_submit(geom_path *g, const vx_state *s, const vx_tri_batch *t,
                 sim_handler done, void *ctx, uint64_t arg)
{
    if (!g)
        return false;
    g->err[0] = '\0';
    if (!s || !t) {
        snprintf(g->err, sizeof g->err, "geom_submit: %s is NULL", s ? "the batch" : "the state");
        return false;
    }
    bool strip = t->mode == VX_TRIANGLE_STRIP;
    if (!strip && t->mode != VX_TRIANGLES) {
        snprintf(g->err, sizeof g->err, "geom_submit: unknown mode 0x%04x (want VX_TRIANGLES or "
                 "VX_TRIANGLE_STRIP)", (unsigned)t->mode);
        return false;
    }
    if (t->count < 0 || (t->count > 0 && !t->pos)) {
        snprintf(g->err, sizeof g->err, t->count < 0 ? "geom_submit: vertex count %d is negative"
                 : "geom_submit: %d vertices but no positions", t->count);
        return false;
    }
    geom_view v;
    if (!view_setup(g, s, &v))
        return false;
    uint64_t ntri = strip ? (t->count >= 3 ? (uint64_t)t->count - 2 : 0) : (uint64_t)t->count / 3;
    uint64_t chunk = g->dist.p.chunk_triangles;
    uint64_t ncmds = (ntri + chunk - 1) / chunk;
    uint32_t bi;
    geom_cmd *cmds;
    if (!batch_begin(g, ncmds, done, ctx, arg, &bi, &cmds))
        return false;
    if (ncmds == 0) {
        raster_ticket_close(g->r, g->batches[bi].ticket);     /* nothing to rasterize */
        g->batches[bi].ev = sim_schedule(g->k, 0, 0, empty_done, g, bi);
        return true;
    }
    int lights = enabled_lights(s);
    uint32_t tri[RASTER_MAX_CHIPS];
    for (uint64_t k = 0; k < ncmds; k++) {
        geom_cmd *cmd = cmds;
        cmds = cmd->next;
        cmd->next = NULL;
        uint64_t t0 = k * chunk, t1 = t0 + chunk < ntri ? t0 + chunk : ntri;
        cmd->batch = bi;
        cmd->kind = GEOM_CMD_TRI;
        cmd->rop = RASTER_OP_PIXEL;
        cmd->unit = g->next_light;
        g->next_light = (g->next_light + 1) % g->nlight;
        cmd->lights = lights;
        cmd->triangles = (uint32_t)(t1 - t0);
        cmd->vertices = (uint32_t)(strip ? t1 - t0 + 2 : 3 * (t1 - t0));
        cmd->strips = strip ? 1 : cmd->triangles;
        cmd->bytes = distributor_command_bytes(&g->dist.p, cmd->vertices);
        double vtx[3][4];
        for (uint64_t i = t0; i < t1; i++) {
            if (!strip) {
                for (int j = 0; j < 3; j++)
                    transform(&v, t->pos + 3 * (3 * i + (uint64_t)j), vtx[j]);
            } else if (i == t0) {
                for (int j = 0; j < 3; j++)
                    transform(&v, t->pos + 3 * (i + (uint64_t)j), vtx[j]);
            } else {
                memcpy(vtx[0], vtx[1], sizeof vtx[0]);
                memcpy(vtx[1], vtx[2], sizeof vtx[1]);
                transform(&v, t->pos + 3 * (i + 2), vtx[2]);
            }
            memset(tri, 0, sizeof tri);
            uint64_t px = clip_triangle_coverage(g->r, &v, (const double (*)[4])vtx, tri);
            if (!px)
                continue;
            cmd->pixels += px;
            for (int c = 0; c < g->nchips; c++) {
                if (!tri[c])
                    continue;
                uint64_t a = (uint64_t)cmd->pix[c] + tri[c];
                cmd->pix[c] = a > UINT32_MAX ? UINT32_MAX : (uint32_t)a;
                cmd->prims[c]++;
            }
        }
        g->n_tris += cmd->triangles;
        g->n_verts += cmd->vertices;
        g->n_strips += cmd->strips;
        g->n_pixels += cmd->pixels;
        enqueue(g, cmd);
    }
    dma_pump(g);
    return true;
}

bool geom_submit_2d(geom_path *g, chip2d_op op, int x, int y, int w, int h,
                    sim_handler done, void *ctx, uint64_t arg)
{
    if (!g)
        return false;
    g->err[0] = '\0';
    if (op != CHIP2D_FILL && op != CHIP2D_BLIT) {
        snprintf(g->err, sizeof g->err, "geom_submit_2d: unknown operation %d", (int)op);
        return false;
    }
    /* Clip to [0, GEOM_MAX_DIM)^2 in 64 bits (x + w may overflow an int). */
    int64_t x0 = x > 0 ? x : 0, y0 = y > 0 ? y : 0;
    int64_t x1 = (int64_t)x + (w > 0 ? w : 0), y1 = (int64_t)y + (h > 0 ? h : 0);
    if (x1 > GEOM_MAX_DIM) x1 = GEOM_MAX_DIM;
    if (y1 > GEOM_MAX_DIM) y1 = GEOM_MAX_DIM;
    uint32_t bi;
    geom_cmd *cmd;
    if (!batch_begin(g, 1, done, ctx, arg, &bi, &cmd))
        return false;
    cmd->next = NULL;
    cmd->batch = bi;
    cmd->kind = GEOM_CMD_2D;
    cmd->op2d = op;
    cmd->rop = op == CHIP2D_FILL ? RASTER_OP_CLEAR : RASTER_OP_PIXEL;
    cmd->unit = g->nlight;
    cmd->bytes = g->dist.p.command_bytes + GEOM_2D_BYTES;
    if (x1 > x0 && y1 > y0)
        cmd->pixels = raster_count_rect(g->r, (int)x0, (int)y0, (int)(x1 - x0), (int)(y1 - y0),
                                        cmd->pix);
    g->n_pixels += cmd->pixels;
    enqueue(g, cmd);
    dma_pump(g);
    return true;
}

/* ------------------------------------------------------------ reports */

static double comp_busy(const sim_component *c, sim_time end)
{
    sim_component copy = *c;
    sim_comp_finish(&copy, end);
    return sim_comp_busy_frac(&copy, end);
}

const char *geom_bound(const geom_path *g, sim_time end, double *busy)
{
    const char *name = "distributor";
    double best = comp_busy(&g->dist.comp, end), b;
    if (g->bus) {
        stats *t = stats_create();
        char key[80];
        double u = 0;
        if (t) {
            gsc_report(g->bus, t, end);
            snprintf(key, sizeof key, "%s.utilization", gsc_component(g->bus)->name);
            stats_get_f64(t, key, &u);
            stats_destroy(t);
        }
        if (u >= best) {
            best = u;
            name = "GSC bus (DMA of vertex data)";
        }
    }
    double lmax = 0;
    for (int i = 0; i < g->nlight; i++)
        if ((b = comp_busy(&g->light[i].comp, end)) > lmax)
            lmax = b;
    if (lmax > best) {
        best = lmax;
        name = "lighting chips";
    }
    if ((b = comp_busy(&g->c2d.comp, end)) > best) {
        best = b;
        name = "2D chip";
    }
    if ((b = comp_busy(&g->conc.comp, end)) > best) {
        best = b;
        name = "concentrator";
    }
    double rmax = 0;
    for (int i = 0; i < g->nchips; i++) {
        sim_component c;
        if (raster_component_at(g->r, i, end, &c) && (b = sim_comp_busy_frac(&c, end)) > rmax)
            rmax = b;
    }
    if (rmax > best) {
        best = rmax;
        name = "rasterizers";
    }
    if (busy)
        *busy = best;
    return name;
}

static void report_comp(stats *s, const sim_component *c, sim_time end)
{
    sim_component copy = *c;
    sim_comp_finish(&copy, end);
    stats_component(s, "chips.", &copy, end > copy.start ? end - copy.start : 0);
}

void geom_report(const geom_path *g, stats *s, sim_time end)
{
    report_comp(s, &g->dist.comp, end);
    for (int i = 0; i < g->nlight; i++)
        report_comp(s, &g->light[i].comp, end);
    report_comp(s, &g->c2d.comp, end);
    report_comp(s, &g->conc.comp, end);
    double secs = end > g->window_start ? (double)(end - g->window_start) / (double)SIM_PS_PER_S : 0;
    stats_set_u64(s, "geom.batches", g->n_batches, "batches", "triangle batches and 2D commands submitted");
    stats_set_u64(s, "geom.commands", g->n_cmds, "commands",
                  "commands dealt to the lighting chips and the 2D chip");
    stats_set_u64(s, "geom.triangles", g->n_tris, "triangles", "triangles submitted");
    stats_set_u64(s, "geom.vertices", g->n_verts, "vertices",
                  "vertices processed by the lighting chips (strip cuts repeat 2)");
    stats_set_u64(s, "geom.strips", g->n_strips, "strips",
                  "strips (independent triangles count one each) set up by the lighting chips");
    stats_set_u64(s, "geom.pixels", g->n_pixels, "pixels", "pixels covered by the submitted work");
    stats_set_u64(s, "geom.dma_bytes", g->dma_bytes, "B", "command and vertex bytes DMA'd to the board");
    stats_set_f64(s, "geom.triangles_per_s", secs > 0 ? (double)g->tris_done / secs : 0, "1/s",
                  "triangles rasterized per second of simulated time in the window");
    stats_set_f64(s, "geom.vertices_per_s", secs > 0 ? (double)g->verts_done / secs : 0, "1/s",
                  "lighting-chip vertices completed per second of simulated time");
    double busy;
    const char *bound = geom_bound(g, end, &busy);
    stats_set_str(s, "geom.bound", bound, "geometry-path stage with the highest busy fraction");
    stats_set_f64(s, "geom.bound_busy_frac", busy, "", "busy fraction of that stage");
}

void geom_reset(geom_path *g, sim_time now)
{
    distributor_reset(&g->dist, now);
    for (int i = 0; i < g->nlight; i++)
        lightchip_reset(&g->light[i], now);
    chip2d_reset(&g->c2d, now);
    concentrator_reset(&g->conc, now);
    g->window_start = now;
    g->n_batches = g->n_cmds = g->n_tris = g->n_verts = g->n_strips = g->n_pixels = 0;
    g->dma_bytes = g->tris_done = g->verts_done = 0;
}

/* ------------------------------------------------------------------ model */

static void geom_model_reset(void *inst, sim_time now)
{
    geom_reset(inst, now);
}

static void geom_model_report(void *inst, stats *s, sim_time t0, sim_time end)
{
    (void)t0;   /* the path keeps its own window start */
    geom_report(inst, s, end);
}

static double reported_busy(const stats *s, const sim_component *c)
{
    char key[80];
    snprintf(key, sizeof key, "chips.%s.busy_frac", c->name);
    return sim_model_stat(s, key);
}

/* The busiest stage, as reported; ties go to the lighting chips (the busiest of
** them), then the distributor, the concentrator, the 2D chip. The bus and the
** rasterizers are models of their own. */
static void geom_model_utilization(const void *inst, const stats *s, sim_util *out)
{
    const geom_path *g = inst;
    double light = 0;
    for (int i = 0; i < g->nlight; i++) {
        double v = reported_busy(s, &g->light[i].comp);
        if (v > light)
            light = v;
    }
    const struct { const sim_component *c; const char *what; } stage[3] = {
        { &g->dist.comp, "distributor (command routing)" },
        { &g->conc.comp, "concentrator (merging, float to fixed)" },
        { &g->c2d.comp, "2D chip" },
    };
    out->busy = light;
    snprintf(out->cause, sizeof out->cause, "lighting chips (transform and lighting)");
    for (int i = 0; i < 3; i++) {
        double v = reported_busy(s, stage[i].c);
        if (v > out->busy) {
            out->busy = v;
            snprintf(out->cause, sizeof out->cause, "%s", stage[i].what);
        }
    }
}

/* The stages own their sections (geom_sections); the path has none of its own. */
const sim_model geom_model = {
    "geom", NULL, NULL,
    geom_model_reset, geom_model_report, geom_model_utilization
};
