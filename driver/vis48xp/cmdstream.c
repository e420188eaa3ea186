/*
** driver/vis48xp/cmdstream.c -- host CPU, PIO command stream, interrupts and DMA of the
** volume draws (see cmdstream.h). The host is one state machine, host_run(),
** called whenever something it waits for happens; it never polls.
*/
#include "driver/vis48xp/cmdstream.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/clock.h"
#include "sim/error.h"

/* ---------------------------------------------------------- the host CPU */

#define HOFF(f) offsetof(drv_host_params, f)
#define US 1e6      /* picoseconds per microsecond */

static const cfg_param host_table[] = {
    { "clock", CFG_U64, CFG_UNIT_HZ, HOFF(clock_hz), 180e6, 1e6, 100e9, NULL,
      "host CPU clock; hardware-facts.md: HP C180, PA-8000 at 180 MHz" },
    { "irq_latency", CFG_U64, CFG_UNIT_TIME, HOFF(irq_latency_ps), 10 * US, 0, 1e12, NULL,
      "from a cache-miss interrupt to its handler running; assumption: 10 us (design default)" },
    { "irq_service", CFG_U64, CFG_UNIT_TIME, HOFF(irq_service_ps), 5 * US, 0, 1e12, NULL,
      "handler cost per interrupt (read miss status, return); assumption: 5 us (design default)" },
    { "irq_per_block", CFG_U64, CFG_UNIT_TIME, HOFF(irq_block_ps), 0.2 * US, 0, 1e12, NULL,
      "handler cost per block whose DMA it programs; assumption: 0.2 us (design default)" },
    { "cmd_cycles", CFG_U64, CFG_UNIT_CYCLES, HOFF(cmd_cycles), 90, 0, 1e9, NULL,
      "CPU cycles to build one block command (before its PIO write); assumption: 0.5 us at 180 MHz" },
    { "draw_cycles", CFG_U64, CFG_UNIT_CYCLES, HOFF(draw_cycles), 1800, 0, 1e12, NULL,
      "CPU cycles of per-draw setup (traversal order, state); assumption: 10 us at 180 MHz" },
    { "scan_rate", CFG_F64, CFG_UNIT_NONE, HOFF(scan_voxels_per_s), 60e6, 0, 1e12, NULL,
      "voxels/s of the host's empty-block scan, charged when a classification is new (0: free);"
      " assumption: about 3 cycles per voxel at 180 MHz" },
};

const cfg_section drv_host_section = {
    "host", "the host CPU that runs the driver",
    host_table, sizeof host_table / sizeof host_table[0], sizeof(drv_host_params)
};

enum { ACT_NONE = 0, ACT_SETUP, ACT_STATE, ACT_BUILD, ACT_PIO, ACT_IRQ, ACT_WAKE };

typedef struct irq_entry {
    drv_cmd *cmd;
    sim_time raised;
} irq_entry;

typedef struct dma_rec {
    texchip_tag tag;
    uint64_t    bytes;
    int         next_free;
} dma_rec;

/* A FIFO of pointers (ring, grows). */
typedef struct ptr_ring {
    void  **v;
    size_t  cap, head, n;
} ptr_ring;

struct drv_stream {
    drv_machine     *m;
    sim_kernel      *k;
    sim_clock        host_clk;
    sim_component    host;
    texchip         *t;
    void           (*done_fn)(void *ctx, uint64_t tag);
    void            *done_ctx;
    /* draws in flight, in submit order; hcur: the one the host is issuing */
    drv_draw        *head, *tail, *hcur;
    size_t           nflight;
    /* exposed interrupt latency: a miss waits for its handler with the host CPU
    ** and the block DMA both idle (docs/driver.md, "Bottleneck") */
    size_t           dma_inflight;
    bool             lat_on;
    sim_time         lat_since;
    /* the host's progress on hcur */
    int              act;
    sim_time         act_start;
    bool             setup_done, state_done, lut_sent;
    size_t           batch;             /* commands being built / written */
    bool             stop_when_free;
    /* the board */
    size_t           fifo;              /* commands in the board's queue */
    ptr_ring         reserve_q;         /* written, not yet reserved (in order) */
    irq_entry       *irq;               /* ring of raised interrupts */
    size_t           irq_cap, irq_head, irq_n;
    sim_time         irq_deliver;       /* when the head's handler may run */
    bool             irq_wake;
    size_t           irq_batch;         /* interrupts the running handler services */
    drv_draw        *spare;             /* a completed draw kept for reuse */
    int32_t         *hint;              /* per block index: its cache slot last time, or -1 */
    size_t           nhint;
    uint64_t         lut_version, lut_loaded;
    dma_rec         *dma;
    int              dma_cap, dma_free;
    sim_time         t0;
    drv_stream_counts n;
};

static bool ring_push(ptr_ring *r, void *p)
{
    if (r->n == r->cap) {
        size_t ncap = r->cap ? 2 * r->cap : 64;
        void **v = malloc(sizeof *v * ncap);
        if (!v)
            return false;
        for (size_t i = 0; i < r->n; i++)
            v[i] = r->v[(r->head + i) % r->cap];
        free(r->v);
        r->v = v;
        r->cap = ncap;
        r->head = 0;
    }
    r->v[(r->head + r->n++) % r->cap] = p;
    return true;
}

static void *ring_front(const ptr_ring *r)
{
    return r->n ? r->v[r->head] : NULL;
}

static void ring_pop(ptr_ring *r)
{
    if (r->n) {
        r->head = (r->head + 1) % r->cap;
        r->n--;
    }
}

drv_draw *drv_draw_alloc(size_t ncmds, int nblocks, int nchips)
{
    drv_draw *d = calloc(1, sizeof *d);
    if (!d)
        return NULL;
    size_t nb = nblocks > 0 ? (size_t)nblocks : 1;
    size_t nc = ncmds ? ncmds : 1;
    size_t nf = nc * (size_t)(nchips > 0 ? nchips : 1);
    d->cmds = calloc(nc, sizeof *d->cmds);
    d->frags = calloc(nf, sizeof *d->frags);
    d->dma_bytes = calloc(nb, sizeof *d->dma_bytes);
    d->host_addr = calloc(nb, sizeof *d->host_addr);
    if (!d->cmds || !d->frags || !d->dma_bytes || !d->host_addr) {
        drv_draw_free(d);
        return NULL;
    }
    d->ncmds = ncmds;
    d->nblocks = nblocks;
    d->cap_cmds = nc;
    d->cap_frags = nf;
    d->cap_blocks = nb;
    return d;
}

void drv_draw_free(drv_draw *d)
{
    if (!d)
        return;
    free(d->cmds);
    free(d->frags);
    free(d->dma_bytes);
    free(d->host_addr);
    free(d);
}

/* Host accounting: busy while the CPU works (or waits on its own PIO), stalled
** while commands wait for room in the board's queue (or for the LUT), idle otherwise. */
static void host_state(drv_stream *s, sim_activity st)
{
    sim_time now = sim_now(s->k);
    sim_component *c = &s->host;
    if (c->state == st)
        return;
    sim_time dt = now > c->since ? now - c->since : 0;
    if (c->state == SIM_BUSY)
        c->busy_ps += dt;
    else if (c->state == SIM_STALLED) {
        c->stalled_ps += dt;
        s->n.host_wait_ps += dt;
    }
    c->state = st;
    c->since = now;
}

static void host_run(drv_stream *s);
static void try_reserve(drv_stream *s);

/* Bring the exposed-latency books up to now and re-evaluate the condition; called
** after anything that changes the interrupts, the host's activity or the DMA. */
static void lat_update(drv_stream *s)
{
    sim_time now = sim_now(s->k);
    if (s->lat_on && now > s->lat_since)
        s->n.irq_exposed_ps += now - s->lat_since;
    s->lat_since = now;
    s->lat_on = s->irq_n > 0 && s->act == ACT_NONE && s->dma_inflight == 0;
}

static void begin_act(drv_stream *s, int act)
{
    s->act = act;
    s->act_start = sim_now(s->k);
}

/* Close an activity: charge its CPU time to the matching counter. */
static void end_act(drv_stream *s)
{
    sim_time dt = sim_now(s->k) - s->act_start;
    switch (s->act) {
    case ACT_SETUP: s->n.host_setup_ps += dt; break;
    case ACT_IRQ:   s->n.host_irq_ps += dt; break;
    case ACT_BUILD: case ACT_PIO: case ACT_STATE:
        s->n.host_cmd_ps += dt; break;
    default: break;
    }
    s->act = ACT_NONE;
}

drv_draw *drv_stream_draw_alloc(drv_stream *s, size_t ncmds, int nblocks, int nchips)
{
    drv_draw *d = s->spare;
    size_t nb = nblocks > 0 ? (size_t)nblocks : 1;
    size_t nc = ncmds ? ncmds : 1;
    size_t nf = nc * (size_t)(nchips > 0 ? nchips : 1);
    if (!d || d->cap_cmds < nc || d->cap_frags < nf || d->cap_blocks < nb)
        return drv_draw_alloc(ncmds, nblocks, nchips);
    s->spare = NULL;
    drv_cmd *cmds = d->cmds;
    uint32_t *frags = d->frags;
    uint64_t *dma_bytes = d->dma_bytes, *host_addr = d->host_addr;
    size_t cc = d->cap_cmds, cf = d->cap_frags, cb = d->cap_blocks;
    memset(d, 0, sizeof *d);
    d->cmds = cmds;
    d->frags = frags;
    d->dma_bytes = dma_bytes;
    d->host_addr = host_addr;
    d->cap_cmds = cc;
    d->cap_frags = cf;
    d->cap_blocks = cb;
    d->ncmds = ncmds;
    d->nblocks = nblocks;
    return d;
}

/* A completed draw: kept as the spare (the larger of two), else freed. */
void drv_stream_draw_recycle(drv_stream *s, drv_draw *d)
{
    if (s->spare && s->spare->cap_cmds >= d->cap_cmds && s->spare->cap_frags >= d->cap_frags &&
        s->spare->cap_blocks >= d->cap_blocks) {
        drv_draw_free(d);
        return;
    }
    drv_draw_free(s->spare);
    s->spare = d;
}

/* ---- completion ---- */

static void check_complete(drv_stream *s, drv_draw *d)
{
    if (!d->all_written || d->nfinished < d->ncmds || d->frags_pending > 0 ||
        s->lut_loaded < d->lut_version)
        return;
    drv_draw **pp = &s->head, *prev = NULL;
    while (*pp && *pp != d) {
        prev = *pp;
        pp = &(*pp)->next;
    }
    if (!*pp)
        return;
    *pp = d->next;
    if (s->tail == d)
        s->tail = prev;
    s->nflight--;
    uint64_t tag = d->tag;
    drv_stream_draw_recycle(s, d);
    if (s->done_fn)
        s->done_fn(s->done_ctx, tag);
    host_run(s);        /* a LUT download may have been waiting for this */
}

/* ---- the board's side ---- */

static bool hook_ready(void *ctx, const volchip_job *j)
{
    drv_stream *s = ctx;
    const drv_cmd *c = j->ref;
    return c->reserved && s->lut_loaded >= c->draw->lut_version &&
           texchip_slots_resident(s->t, c->slot, c->nnbr);
}

static void hook_started(void *ctx, const volchip_job *j)
{
    drv_stream *s = ctx;
    drv_cmd *c = j->ref;
    /* The draw's last fragment batch is in: the rasterizers' turn moves on. */
    if (j->fragments > 0 && j->frags && c->draw->frags_unsent && --c->draw->frags_unsent == 0)
        raster_ticket_close(s->m->raster, c->draw->ticket);
    if (s->fifo)
        s->fifo--;
    host_run(s);
}

static void hook_finished(void *ctx, const volchip_job *j)
{
    drv_stream *s = ctx;
    drv_cmd *c = j->ref;
    texchip_release_slots(s->t, c->slot, c->nnbr);
    c->finished = true;
    c->draw->nfinished++;
    try_reserve(s);
    check_complete(s, c->draw);
}

static void hook_frags_done(void *ctx, void *ref)
{
    drv_stream *s = ctx;
    drv_cmd *c = ref;
    if (c->draw->frags_pending)
        c->draw->frags_pending--;
    check_complete(s, c->draw);
}

static bool irq_push(drv_stream *s, drv_cmd *cmd)
{
    if (s->irq_n == s->irq_cap) {
        size_t ncap = s->irq_cap ? 2 * s->irq_cap : 64;
        irq_entry *q = malloc(sizeof *q * ncap);
        if (!q)
            return false;
        for (size_t i = 0; i < s->irq_n; i++)
            q[i] = s->irq[(s->irq_head + i) % s->irq_cap];
        free(s->irq);
        s->irq = q;
        s->irq_cap = ncap;
        s->irq_head = 0;
    }
    sim_time now = sim_now(s->k);
    s->irq[(s->irq_head + s->irq_n) % s->irq_cap] = (irq_entry){ cmd, now };
    if (s->irq_n++ == 0)
        s->irq_deliver = now + s->m->host.irq_latency_ps;
    lat_update(s);
    s->n.interrupts++;
    return true;
}

/* Reserve queued commands' neighbourhoods in queue order; a refusal (every slot
** pinned) stops the scan until a command finishes and unpins. */
static void try_reserve(drv_stream *s)
{
    bool raised = false;
    drv_cmd *c;
    while ((c = ring_front(&s->reserve_q)) != NULL) {
        /* Where each block was last time: usually still there, saving the lookup. */
        for (int i = 0; i < c->nnbr; i++) {
            size_t b = (size_t)c->nbr[i].block;
            c->slot[i] = b < s->nhint ? s->hint[b] : -1;
        }
        if (!texchip_reserve_slots(s->t, c->nbr, c->nnbr, c->slot, c->miss, &c->nmiss))
            break;
        for (int i = 0; i < c->nnbr; i++) {
            size_t b = (size_t)c->nbr[i].block;
            if (b < s->nhint)
                s->hint[b] = c->slot[i];
        }
        c->reserved = true;
        ring_pop(&s->reserve_q);
        if (c->nmiss > 0) {
            if (!irq_push(s, c))
                c->nmiss = 0;   /* out of memory: the end check reports the hang */
            raised = true;
        }
    }
    if (raised)
        host_run(s);
}

static void on_dma_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    drv_stream *s = ctx;
    dma_rec *r = &s->dma[arg];
    texchip_loaded(s->t, r->tag, r->bytes);
    r->next_free = s->dma_free;
    s->dma_free = (int)arg;
    if (s->dma_inflight)
        s->dma_inflight--;
    lat_update(s);
    volchip_kick(s->m->vol);
}

static void on_lut_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    drv_stream *s = ctx;
    if (arg > s->lut_loaded)
        s->lut_loaded = arg;
    volchip_kick(s->m->vol);
    /* Draws without commands finish with their LUT. */
    for (drv_draw *d = s->head, *nx; d; d = nx) {
        nx = d->next;
        check_complete(s, d);
    }
}

/* ---- the host's side ---- */

static void on_host_event(sim_kernel *k, void *ctx, uint64_t arg);

static void submit(drv_stream *s, gsc_master mst, uint64_t addr, uint64_t bytes,
                   sim_handler done, uint64_t arg)
{
    gsc_xfer x = { mst, GSC_WRITE, addr, bytes, done, s, arg };
    if (!gsc_submit(s->m->bus, &x))
        sim_schedule(s->k, 0, 0, done, s, arg);    /* refused (bad size): never hang */
}

static int dma_rec_new(drv_stream *s)
{
    if (s->dma_free < 0) {
        int ncap = s->dma_cap ? 2 * s->dma_cap : 256;
        dma_rec *r = realloc(s->dma, sizeof *r * (size_t)ncap);
        if (!r)
            return -1;
        for (int i = s->dma_cap; i < ncap; i++)
            r[i].next_free = i + 1 < ncap ? i + 1 : -1;
        s->dma = r;
        s->dma_free = s->dma_cap;
        s->dma_cap = ncap;
    }
    int i = s->dma_free;
    s->dma_free = s->dma[i].next_free;
    return i;
}

/* The host has issued its current draw: move on to the next one. */
static void next_draw(drv_stream *s)
{
    drv_draw *d = s->hcur;
    d->all_written = true;
    s->hcur = d->next;
    s->setup_done = s->state_done = s->lut_sent = false;
    check_complete(s, d);
}

/* Commands of the finished PIO burst enter the board's queue. */
static void enter_queue(drv_stream *s)
{
    drv_draw *d = s->hcur;
    for (size_t i = 0; i < s->batch; i++) {
        drv_cmd *c = &d->cmds[d->written++];
        volchip_job j;
        memset(&j, 0, sizeof j);
        j.ref = c;
        j.block = c->block;
        j.voxels = c->voxels;
        j.samples = c->samples;
        j.fragments = c->fragments;
        j.read_bytes = c->read_bytes;
        j.compressed = c->compressed;
        j.frags = c->frags;
        j.ticket = d->ticket;
        if (c->fragments > 0)
            d->frags_pending++;
        volchip_assign(s->m->vol, &j);
        ring_push(&s->reserve_q, c);
        s->fifo++;
        s->n.commands++;
    }
    s->batch = 0;
    if (d->written == d->ncmds)
        next_draw(s);       /* before anything can call host_run again */
    try_reserve(s);
    volchip_kick(s->m->vol);
}

static void on_host_event(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    drv_stream *s = ctx;
    drv_draw *d = s->hcur;
    switch (arg) {
    case ACT_SETUP:
        end_act(s);
        s->setup_done = true;
        break;
    case ACT_STATE:
        end_act(s);
        s->state_done = true;
        break;
    case ACT_BUILD:
        /* The CPU now stores the burst; it waits for the bus. */
        s->n.host_cmd_ps += sim_now(s->k) - s->act_start;
        begin_act(s, ACT_PIO);
        submit(s, GSC_PIO, 0, s->batch * s->m->drv.cmd_bytes, on_host_event, ACT_PIO);
        s->n.pio_bytes += s->batch * s->m->drv.cmd_bytes;
        return;
    case ACT_PIO:
        end_act(s);
        if (d)
            enter_queue(s);
        break;
    case ACT_IRQ: {
        end_act(s);
        for (size_t done = 0; done < s->irq_batch; done++) {
        irq_entry e = s->irq[s->irq_head];
        s->irq_head = (s->irq_head + 1) % s->irq_cap;
        s->irq_n--;
        drv_cmd *c = e.cmd;
        for (int i = 0; i < c->nmiss; i++) {
            texchip_tag tg = c->nbr[c->miss[i]];
            uint64_t bytes = c->draw->dma_bytes[tg.block];
            int r = dma_rec_new(s);
            if (r < 0)
                continue;       /* out of memory: the end check reports the hang */
            s->dma[r].tag = tg;
            s->dma[r].bytes = bytes;
            s->n.dma_blocks++;
            s->n.dma_bytes += bytes;
            s->dma_inflight++;
            submit(s, GSC_DMA, c->draw->host_addr[tg.block], bytes, on_dma_done, (uint64_t)r);
        }
        }
        s->irq_batch = 0;
        /* The next interrupt is delivered only after this one returned. */
        if (s->irq_n) {
            sim_time r = s->irq[s->irq_head].raised, now = sim_now(s->k);
            s->irq_deliver = (r > now ? r : now) + s->m->host.irq_latency_ps;
        }
        break;
    }
    default:        /* ACT_WAKE: an interrupt became deliverable */
        s->irq_wake = false;
        break;
    }
    host_run(s);
}

/* Start the host's next piece of work, if it has one and the CPU is free. */
static void host_step(drv_stream *s)
{
    sim_time now = sim_now(s->k);
    const drv_host_params *hp = &s->m->host;
    if (s->irq_n && now >= s->irq_deliver) {
        /* One handler run services every miss raised by now (the texture chips'
        ** miss FIFO), so a transfer batches the missing blocks of all those
        ** neighbourhoods: the paper's "at least 27 blocks at once". */
        uint64_t nb = 0;
        s->irq_batch = 0;
        for (size_t i = 0; i < s->irq_n; i++) {
            const irq_entry *e = &s->irq[(s->irq_head + i) % s->irq_cap];
            if (e->raised > now)
                break;
            sim_time wait = now - e->raised;
            s->n.irq_wait_ps += wait;
            if (wait > s->n.irq_wait_max_ps)
                s->n.irq_wait_max_ps = wait;
            nb += (uint64_t)e->cmd->nmiss;
            s->irq_batch++;
        }
        s->n.irq_handlers++;
        begin_act(s, ACT_IRQ);
        sim_schedule(s->k, hp->irq_service_ps + nb * hp->irq_block_ps, 0, on_host_event, s, ACT_IRQ);
        return;
    }
    while (s->hcur) {
        drv_draw *d = s->hcur;
        if (!s->setup_done) {
            begin_act(s, ACT_SETUP);
            sim_schedule(s->k, d->host_setup_ps, 0, on_host_event, s, ACT_SETUP);
            return;
        }
        if (!s->state_done) {
            begin_act(s, ACT_STATE);
            s->n.pio_bytes += d->state_bytes;
            if (d->state_bytes)
                submit(s, GSC_PIO, 0, d->state_bytes, on_host_event, ACT_STATE);
            else
                sim_schedule(s->k, 0, 0, on_host_event, s, ACT_STATE);
            return;
        }
        if (!s->lut_sent && d->lut_bytes) {
            /* One LUT memory: wait until every earlier draw is done with the old one. */
            if (s->head != d)
                return;
            s->lut_sent = true;
            s->n.lut_downloads++;
            submit(s, GSC_DMA, 0, d->lut_bytes, on_lut_done, d->lut_version);
        }
        if (d->written < d->ncmds) {
            size_t cap = (size_t)s->m->drv.fifo_commands;
            if (s->fifo >= cap)
                return;
            size_t n = d->ncmds - d->written;
            if (n > s->m->drv.cmd_batch)
                n = (size_t)s->m->drv.cmd_batch;
            if (n > cap - s->fifo)
                n = cap - s->fifo;
            s->batch = n;
            begin_act(s, ACT_BUILD);
            sim_time t = sim_clock_after(&s->host_clk, now, hp->cmd_cycles * n);
            sim_schedule_at(s->k, t, 0, on_host_event, s, ACT_BUILD);
            return;
        }
        next_draw(s);       /* no commands (all empty or skipped) */
        if (s->act != ACT_NONE)
            return;         /* the completion started the host on something else */
    }
}

static void host_run(drv_stream *s)
{
    sim_time now = sim_now(s->k);
    if (s->act == ACT_NONE)
        host_step(s);
    if (s->irq_n && now < s->irq_deliver && !s->irq_wake) {
        s->irq_wake = true;
        sim_schedule_at(s->k, s->irq_deliver, 0, on_host_event, s, ACT_WAKE);
    }
    lat_update(s);
    if (s->act != ACT_NONE)
        host_state(s, SIM_BUSY);
    else if (s->hcur)
        host_state(s, SIM_STALLED);
    else
        host_state(s, SIM_IDLE);
    if (!s->hcur && s->act == ACT_NONE && s->stop_when_free) {
        s->stop_when_free = false;
        sim_stop(s->k);
    }
}

/* ---- public ---- */

drv_stream *drv_stream_create(drv_machine *m, char *err, size_t errlen)
{
    drv_stream *s = calloc(1, sizeof *s);
    if (!s) {
        sim_errf(err, errlen, "driver: out of memory");
        return NULL;
    }
    s->m = m;
    s->k = m->k;
    m->stream = s;
    sim_clock_init(&s->host_clk, "host", m->host.clock_hz);
    sim_comp_init(&s->host, "host", "host_cpu", m->host.clock_hz);
    s->host.state = SIM_IDLE;
    s->host.since = sim_now(m->k);
    s->dma_free = -1;
    volchip_hooks h = { s, hook_ready, hook_started, hook_finished, hook_frags_done };
    volchip_set_hooks(m->vol, &h);
    return s;
}

void drv_stream_destroy(drv_stream *s)
{
    if (!s)
        return;
    volchip_set_hooks(s->m->vol, NULL);
    if (s->m->stream == s)
        s->m->stream = NULL;
    for (drv_draw *d = s->head, *nx; d; d = nx) {
        nx = d->next;
        drv_draw_free(d);
    }
    drv_draw_free(s->spare);
    free(s->hint);
    free(s->reserve_q.v);
    free(s->irq);
    free(s->dma);
    free(s);
}

void drv_stream_on_done(drv_stream *s, void (*fn)(void *ctx, uint64_t tag), void *ctx)
{
    s->done_fn = fn;
    s->done_ctx = ctx;
}

void drv_stream_submit(drv_stream *s, texchip *t, drv_draw *d)
{
    if (s->t != t) {
        /* Another cache: last time's slots mean nothing there. */
        for (size_t i = 0; i < s->nhint; i++)
            s->hint[i] = -1;
    }
    s->t = t;
    if (d->nblocks > 0 && (size_t)d->nblocks > s->nhint) {
        int32_t *h = realloc(s->hint, sizeof *h * (size_t)d->nblocks);
        if (h) {        /* without memory the hints just stay fewer */
            for (size_t i = s->nhint; i < (size_t)d->nblocks; i++)
                h[i] = -1;
            s->hint = h;
            s->nhint = (size_t)d->nblocks;
        }
    }
    d->next = NULL;
    d->written = d->nfinished = d->frags_pending = 0;
    d->all_written = false;
    d->lut_version = d->lut_bytes ? ++s->lut_version : s->lut_version;
    d->frags_unsent = 0;
    for (size_t i = 0; i < d->ncmds; i++) {
        d->cmds[i].draw = d;
        d->cmds[i].reserved = d->cmds[i].finished = false;
        d->cmds[i].nmiss = 0;
        d->frags_unsent += d->cmds[i].fragments > 0 && d->cmds[i].frags;
    }
    if (d->frags_unsent == 0)
        raster_ticket_close(s->m->raster, d->ticket);  /* nothing for the rasterizers */
    if (s->tail)
        s->tail->next = d;
    else
        s->head = d;
    s->tail = d;
    s->nflight++;
    if (!s->hcur)
        s->hcur = d;
    s->n.draws++;
    s->n.host_scan_ps += d->host_scan_ps;
    host_run(s);
}

void drv_stream_run_host(drv_stream *s)
{
    if (!s->hcur && s->act == ACT_NONE)
        return;
    s->stop_when_free = true;
    sim_run(s->k, SIM_TIME_MAX);
    s->stop_when_free = false;
}

size_t drv_stream_in_flight(const drv_stream *s)
{
    return s->nflight;
}

/* "section.key = value, ..." for every key not at its default, into buf (cut
** with "..." when it does not fit): the settings a run's overflow came from. */
static void changed_settings(const cfg *c, char *buf, size_t n)    /* n > 4 */
{
    size_t ns, len = 0;
    const cfg_section *const *secs = drv_machine_sections(&ns);
    buf[0] = '\0';
    for (size_t i = 0; i < ns; i++)
        for (size_t k = 0; k < secs[i]->nparams; k++) {
            const cfg_param *p = &secs[i]->params[k];
            const char *o = cfg_origin(c, secs[i]->name, p->key);
            if (!o || strcmp(o, "default") == 0)
                continue;
            char v[48];
            if (p->type == CFG_U64)
                snprintf(v, sizeof v, "%llu", (unsigned long long)cfg_u64(c, secs[i]->name, p->key));
            else if (p->type == CFG_F64)
                snprintf(v, sizeof v, "%g", cfg_f64(c, secs[i]->name, p->key));
            else if (p->type == CFG_BOOL)
                snprintf(v, sizeof v, "%s", cfg_bool(c, secs[i]->name, p->key) ? "true" : "false");
            else
                snprintf(v, sizeof v, "choice %d", cfg_enum(c, secs[i]->name, p->key));
            int w = snprintf(buf + len, n - len, "%s%s.%s = %s", len ? ", " : "", secs[i]->name,
                             p->key, v);
            if (w < 0 || (size_t)w >= n - len) {     /* cut: the end says so */
                memcpy(buf + n - 4, "...", 4);
                return;
            }
            len += (size_t)w;
        }
    if (!len)
        snprintf(buf, n, "none");
}

bool drv_stream_check_idle(const drv_stream *s, char *err, size_t errlen)
{
    const char *ovf = sim_overflow(s->k);
    if (*ovf) {
        /* The cause, not the stall it left: an event past 2^64 ps could not be
        ** scheduled (or ran at the last instant), so the stream stopped. */
        char set[200];
        changed_settings(s->m->cfg, set, sizeof set);
        return sim_errf(err, errlen, "driver: simulated time overflowed 2^64 ps (about 213 days)"
                        " with %zu draw(s) unfinished; settings not at their defaults: %s; kernel:"
                        " %s", s->nflight, set, ovf);
    }
    if (!s->nflight)
        return true;
    const drv_draw *d = s->head;
    return sim_errf(err, errlen, "driver: the timing model stopped with %zu draw(s) unfinished; the"
                    " oldest has %zu of %zu block commands finished (%zu written), %zu fragment"
                    " batches pending; %zu interrupts queued, %zu commands awaiting cache slots",
                    s->nflight, d->nfinished, d->ncmds, d->written, d->frags_pending, s->irq_n,
                    s->reserve_q.n);
}

drv_stream_counts drv_stream_get_counts(const drv_stream *s)
{
    return s->n;
}

void drv_stream_host_component(const drv_stream *s, sim_time end, sim_component *out)
{
    *out = s->host;
    sim_time dt = end > out->since ? end - out->since : 0;
    if (out->state == SIM_BUSY)
        out->busy_ps += dt;
    else if (out->state == SIM_STALLED)
        out->stalled_ps += dt;
    out->since = end;
}

void drv_stream_report(const drv_stream *s, stats *st, sim_time end)
{
    sim_time span = end > s->t0 ? end - s->t0 : 0;
    sim_component c;
    drv_stream_host_component(s, end, &c);
    stats_component(st, "chips.", &c, span);
    const drv_stream_counts *n = &s->n;
    stats_set_u64(st, "host.draws", n->draws, "count", "volume draws issued");
    stats_set_u64(st, "host.commands", n->commands, "count", "block commands written by PIO");
    stats_set_u64(st, "host.interrupts", n->interrupts, "count", "cache-miss interrupts raised");
    stats_set_u64(st, "host.irq_handlers", n->irq_handlers, "count",
                  "interrupt handler runs (each programs DMA for every miss raised by then)");
    stats_set_f64(st, "host.blocks_per_handler", n->irq_handlers ? (double)n->dma_blocks / (double)n->irq_handlers : 0,
                  "blocks", "blocks transferred per handler run (the paper's transfer of at least 27 blocks at once)");
    stats_set_u64(st, "host.dma_blocks", n->dma_blocks, "blocks", "blocks programmed for DMA");
    stats_set_u64(st, "host.dma_bytes", n->dma_bytes, "B", "block bytes programmed for DMA");
    stats_set_u64(st, "host.pio_bytes", n->pio_bytes, "B", "bytes written by PIO (state and commands)");
    stats_set_u64(st, "host.lut_downloads", n->lut_downloads, "count",
                  "classification LUT downloads (the LUT changed)");
    stats_set_f64(st, "host.irq_s", (double)n->host_irq_ps / 1e12, "s", "CPU time in interrupt handlers");
    stats_set_f64(st, "host.command_s", (double)n->host_cmd_ps / 1e12, "s",
                  "CPU time building and writing commands and state");
    stats_set_f64(st, "host.setup_s", (double)n->host_setup_ps / 1e12, "s",
                  "CPU time in per-draw setup, empty-block scans included");
    stats_set_f64(st, "host.scan_s", (double)n->host_scan_ps / 1e12, "s",
                  "CPU time scanning for empty blocks (new classifications)");
    stats_set_f64(st, "host.queue_wait_s", (double)n->host_wait_ps / 1e12, "s",
                  "time the host waited for room in the board's command queue (or for the LUT)");
    stats_set_f64(st, "host.irq_wait_mean_us", n->interrupts ?
                  (double)n->irq_wait_ps / (double)n->interrupts / 1e6 : 0, "us",
                  "mean time from a miss interrupt being raised to its handler running");
    sim_time exposed = n->irq_exposed_ps;
    if (s->lat_on && end > s->lat_since)
        exposed += end - s->lat_since;
    stats_set_f64(st, "host.irq_exposed_frac", span ? (double)exposed / (double)span : 0, "fraction",
                  "fraction of the window a miss interrupt waited for its handler while the host CPU "
                  "and the block DMA were both idle (exposed interrupt latency)");
    stats_set_f64(st, "host.irq_wait_max_us", (double)n->irq_wait_max_ps / 1e6, "us",
                  "longest time from a miss interrupt being raised to its handler running");
}

void drv_stream_reset(drv_stream *s, sim_time now)
{
    s->host.busy_ps = s->host.stalled_ps = 0;
    s->host.work_items = 0;
    s->host.since = now;
    memset(&s->n, 0, sizeof s->n);
    s->t0 = now;
    lat_update(s);
    s->n.irq_exposed_ps = 0;
}

/* ------------------------------------------------------------------ model */

static void host_model_reset(void *inst, sim_time now)
{
    drv_stream_reset(inst, now);
}

static void host_model_report(void *inst, stats *s, sim_time t0, sim_time end)
{
    (void)t0;   /* the stream keeps its own window start */
    if (inst)
        drv_stream_report(inst, s, end);
}

/* The host CPU; its cause is whatever took most of its time (ties: writing
** commands, interrupt service, the empty-block scan, draw setup). Or, when larger,
** the exposed interrupt latency the chipsets waited on. */
static void host_model_utilization(const void *inst, const stats *s, sim_util *out)
{
    (void)inst;
    out->busy = sim_model_stat(s, "chips.host.busy_frac");
    double irq = sim_model_stat(s, "host.irq_s"), cmd = sim_model_stat(s, "host.command_s");
    double scan = sim_model_stat(s, "host.scan_s"), setup = sim_model_stat(s, "host.setup_s") - scan;
    const char *cause = "writing commands";
    double top = cmd;
    if (irq > top) { top = irq; cause = "interrupt service"; }
    if (scan > top) { top = scan; cause = "empty-block scan"; }
    if (setup > top) { cause = "draw setup"; }
    snprintf(out->cause, sizeof out->cause, "host CPU (%s)", cause);
    /* The interrupt path's latency, which no busy fraction shows: the chipsets wait
    ** for data while the misses wait for their handler, host and DMA idle. Its
    ** share is what both cover (the smaller of the two). */
    double lat = sim_model_stat(s, "host.irq_exposed_frac");
    double data = sim_model_stat(s, "volchip.stall_data_frac");
    if (data < lat)
        lat = data;
    if (lat > out->busy) {
        out->busy = lat;
        snprintf(out->cause, sizeof out->cause, "latency: waiting for interrupt service");
    }
}

const sim_model drv_host_model = {
    "host", &drv_host_section, NULL,
    host_model_reset, host_model_report, host_model_utilization
};
