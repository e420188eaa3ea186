/*
** bus/gsc.c -- the GSC bus model (see gsc.h for the cost formulas).
** One kernel event per tenure: the arbiter grants a master, the tenure's length is
** computed from its transactions, and the event at its end arbitrates again.
*/
#include "bus/gsc.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/clock.h"
#include "sim/error.h"

#define OFF(f) offsetof(gsc_params, f)

static const cfg_param gsc_param_table[] = {
    { "clock", CFG_U64, CFG_UNIT_HZ, OFF(clock_hz), 40e6, 1e6, 1e9, NULL,
      "bus clock; paper s5 and hardware-facts.md: GSC-2X is a 40 MHz bus" },
    { "width", CFG_U64, CFG_UNIT_BITS, OFF(width_bits), 32, 8, 256, NULL,
      "data path width, a multiple of 8; paper s5: 32 bits wide data path" },
    { "edges", CFG_U64, CFG_UNIT_NONE, OFF(edges), 2, 1, 2, NULL,
      "data transfers per clock: 2 = GSC-2X (paper s5: both clock edges), 1 = GSC-1X" },
    { "addr_cycles", CFG_U64, CFG_UNIT_CYCLES, OFF(addr_cycles), 1, 0, 64, NULL,
      "address phase per transaction; gsc(4): multiplexed address/data, one clock assumed" },
    { "ddr_preamble_edges", CFG_U64, CFG_UNIT_NONE, OFF(ddr_preamble_edges), 1, 0, 64, NULL,
      "half clocks of strobe preamble per transaction, edges=2 only; assumption: gives ~240 MB/s DMA" },
    { "turnaround_cycles", CFG_U64, CFG_UNIT_CYCLES, OFF(turnaround_cycles), 1, 0, 64, NULL,
      "bus turnaround per transaction; assumption: one idle clock between drivers" },
    { "target_wait_cycles", CFG_U64, CFG_UNIT_CYCLES, OFF(target_wait_cycles), 0, 0, 1024, NULL,
      "wait states the target inserts per transaction; assumption: the board keeps up (0)" },
    { "dma_burst_bytes", CFG_U64, CFG_UNIT_BYTES, OFF(dma_burst_bytes), 64, 1, 65536, NULL,
      "DMA/board burst, aligned; assumption: 16 words, one PA-8000 cache line" },
    { "page_bytes", CFG_U64, CFG_UNIT_BYTES, OFF(page_bytes), 4096, 1, 1u << 30, NULL,
      "host page; PA-RISC 4 KiB pages" },
    { "dma_page_cycles", CFG_U64, CFG_UNIT_CYCLES, OFF(dma_page_cycles), 8, 0, 65536, NULL,
      "per page a DMA enters (descriptor / I/O TLB); assumption: gives 240 (2X) and 142 MB/s (1X)" },
    { "dma_tenure_bytes", CFG_U64, CFG_UNIT_BYTES, OFF(dma_tenure_bytes), 4096, 1, 1u << 24, NULL,
      "most bytes a DMA/board master moves per bus tenure; assumption: one page" },
    { "pio_write_bytes", CFG_U64, CFG_UNIT_BYTES, OFF(pio_write_bytes), 16, 1, 4096, NULL,
      "bytes per PIO write; assumption: PA-8000 combines uncached stores, gives GSC-1X 106 MB/s" },
    { "pio_read_bytes", CFG_U64, CFG_UNIT_BYTES, OFF(pio_read_bytes), 4, 1, 4096, NULL,
      "bytes per PIO read; assumption: one word per uncached load" },
    { "read_latency_cycles", CFG_U64, CFG_UNIT_CYCLES, OFF(read_latency_cycles), 6, 0, 65536, NULL,
      "PIO read: clocks until the target returns data; assumption" },
    { "pio_tenure_bytes", CFG_U64, CFG_UNIT_BYTES, OFF(pio_tenure_bytes), 4096, 1, 1u << 24, NULL,
      "most bytes of one PIO transfer per bus tenure; assumption: as DMA (simulation speed)" },
    { "arb_policy", CFG_ENUM, CFG_UNIT_NONE, OFF(arb_policy), 0, 0, 1, "priority|round_robin",
      "arbitration: priority (PIO > BOARD > DMA) or round_robin; assumption" },
    { "arb_cycles", CFG_U64, CFG_UNIT_CYCLES, OFF(arb_cycles), 1, 0, 64, NULL,
      "cost of handing the bus to another master (0 if it stays); assumption" },
};

const cfg_section gsc_section = {
    "bus", "the GSC system bus between host and board",
    gsc_param_table, sizeof gsc_param_table / sizeof gsc_param_table[0],
    sizeof(gsc_params)
};

static const char *const master_names[GSC_NMASTERS] = { "pio", "dma", "board" };

const char *gsc_master_name(gsc_master m)
{
    return (unsigned)m < GSC_NMASTERS ? master_names[m] : "?";
}

void gsc_params_default(gsc_params *p)
{
    cfg_section_defaults(&gsc_section, p);
}

/* A transaction size that must be whole bus words: the message names both keys,
** since either may be the one set wrong. */
static bool gsc_whole_words(const gsc_params *p, const char *key, uint64_t bytes, char *err,
                            size_t errlen)
{
    uint64_t word = p->width_bits / 8;
    if (bytes % word == 0)
        return true;
    return sim_errf(err, errlen, "bus.%s = %llu is not a multiple of the bus word, bus.width = %llu"
                    " bits (%llu B)", key, (unsigned long long)bytes,
                    (unsigned long long)p->width_bits, (unsigned long long)word);
}

/* What the table's ranges cannot say: the transaction sizes are whole bus words,
** and pages and tenures whole bursts. */
static bool gsc_relations(const void *params, char *err, size_t errlen)
{
    const gsc_params *p = params;
    if (p->width_bits % 8)
        return sim_errf(err, errlen, "bus.width = %llu bits is not a whole number of bytes",
                        (unsigned long long)p->width_bits);
    if (!gsc_whole_words(p, "dma_burst_bytes", p->dma_burst_bytes, err, errlen) ||
        !gsc_whole_words(p, "pio_write_bytes", p->pio_write_bytes, err, errlen) ||
        !gsc_whole_words(p, "pio_read_bytes", p->pio_read_bytes, err, errlen))
        return false;
    if (p->page_bytes % p->dma_burst_bytes)
        return sim_errf(err, errlen, "bus.page_bytes = %llu is not a multiple of bus.dma_burst_bytes = %llu",
                        (unsigned long long)p->page_bytes, (unsigned long long)p->dma_burst_bytes);
    if (p->dma_tenure_bytes % p->dma_burst_bytes)
        return sim_errf(err, errlen, "bus.dma_tenure_bytes = %llu is not a multiple of bus.dma_burst_bytes = %llu",
                        (unsigned long long)p->dma_tenure_bytes, (unsigned long long)p->dma_burst_bytes);
    if (p->pio_tenure_bytes % p->pio_write_bytes || p->pio_tenure_bytes % p->pio_read_bytes)
        return sim_errf(err, errlen, "bus.pio_tenure_bytes = %llu is not a multiple of bus.pio_write_bytes"
                        " = %llu and bus.pio_read_bytes = %llu", (unsigned long long)p->pio_tenure_bytes,
                        (unsigned long long)p->pio_write_bytes, (unsigned long long)p->pio_read_bytes);
    return true;
}

bool gsc_params_check(const gsc_params *p, char *err, size_t errlen)
{
    return sim_model_check(&gsc_model, p, err, errlen);
}

/* ---- the cost formulas ------------------------------------------------- */

/* a / u and a % u (u >= 1), by shift and mask when u is a power of two, as the
** sizes here usually are: a tenure costs a dozen of them. */
static inline uint64_t div_u(uint64_t a, uint64_t u)
{
    return (u & (u - 1)) == 0 ? a >> __builtin_ctzll(u) : a / u;
}

static inline uint64_t mod_u(uint64_t a, uint64_t u)
{
    return (u & (u - 1)) == 0 ? a & (u - 1) : a % u;
}

/* Units of size `unit`, aligned in address space, that [a, a+n) touches (n >= 1). */
static uint64_t span(uint64_t a, uint64_t n, uint64_t unit)
{
    return div_u(a + n - 1, unit) - div_u(a, unit) + 1;
}

/* Edges of [a, a+n) of one transfer begun at address `first`. Transactions are
** aligned to their size; whole words cross (byte enables do the rest). A chunk
** that starts inside a page the transfer already entered pays no page cost. */
static uint64_t chunk_edges(const gsc_params *p, gsc_master m, gsc_dir d,
                            uint64_t first, uint64_t a, uint64_t n,
                            uint64_t *ntrans, uint64_t *npages)
{
    uint64_t word = p->width_bits / 8;
    uint64_t per_word = div_u(2, p->edges);
    uint64_t over = 2 * p->addr_cycles + 2 * p->turnaround_cycles + 2 * p->target_wait_cycles
                  + (p->edges == 2 ? p->ddr_preamble_edges : 0);
    uint64_t size, pages = 0;
    if (m == GSC_PIO) {
        size = d == GSC_READ ? p->pio_read_bytes : p->pio_write_bytes;
        if (d == GSC_READ)
            over += 2 * p->read_latency_cycles;
    } else {
        size = p->dma_burst_bytes;
        pages = span(a, n, p->page_bytes);
        if (a != first && mod_u(a, p->page_bytes))
            pages--;
    }
    uint64_t trans = span(a, n, size);
    if (ntrans)
        *ntrans = trans;
    if (npages)
        *npages = pages;
    return trans * over + span(a, n, word) * per_word + pages * 2 * p->dma_page_cycles;
}

static bool xfer_ok(const gsc_xfer *x)
{
    return x && (unsigned)x->master < GSC_NMASTERS && (unsigned)x->dir <= GSC_READ
        && x->bytes >= 1 && x->bytes <= GSC_MAX_BYTES && x->addr <= UINT64_MAX - x->bytes;
}

uint64_t gsc_xfer_edges(const gsc_params *p, const gsc_xfer *x)
{
    if (!gsc_params_check(p, NULL, 0) || !xfer_ok(x))
        return 0;
    return chunk_edges(p, x->master, x->dir, x->addr, x->addr, x->bytes, NULL, NULL);
}

sim_time gsc_xfer_ps(const gsc_params *p, const gsc_xfer *x)
{
    uint64_t e = gsc_xfer_edges(p, x);
    if (e == 0)
        return 0;
    sim_clock c;
    sim_clock_init(&c, "gsc_edge", 2 * p->clock_hz);
    /* ceil(1e12 / f) bounds the ps per edge, so this guards the product. */
    uint64_t per = (SIM_PS_PER_S + c.hz - 1) / c.hz;
    if (e > UINT64_MAX / per)
        return SIM_TIME_MAX;
    return sim_clock_cycle_start(&c, e);
}

sim_time gsc_transfer_ps(const gsc_params *p, gsc_master m, uint64_t bytes)
{
    gsc_xfer x = { m, GSC_WRITE, 0, bytes, NULL, NULL, 0 };
    return gsc_xfer_ps(p, &x);
}

double gsc_raw_mb_per_s(const gsc_params *p)
{
    return (double)(p->width_bits / 8) * (double)p->edges * (double)p->clock_hz / 1e6;
}

/* ---- the bus ----------------------------------------------------------- */

typedef struct gsc_req {
    gsc_xfer x;
    uint64_t next;          /* address of the next byte to cross */
    sim_time submitted;
    bool     granted;       /* has had its first tenure */
} gsc_req;

typedef struct gsc_queue {  /* FIFO ring */
    gsc_req *r;
    size_t   head, count, cap;
} gsc_queue;

/* Counters of one measurement window. */
typedef struct gsc_acc {
    uint64_t bytes[GSC_NMASTERS], trans[GSC_NMASTERS], transfers[GSC_NMASTERS];
    uint64_t tenures, arb_changes;
    uint64_t waits[GSC_NMASTERS];
    sim_time wait_sum[GSC_NMASTERS], wait_max[GSC_NMASTERS];
    sim_time sat_ps;
    double   max_tenure_mbs;
} gsc_acc;

struct gsc_bus {
    sim_kernel   *k;
    gsc_params    p;
    char          name[48];
    sim_clock     edge;         /* twice the bus clock: one cycle per clock edge */
    sim_component comp;
    gsc_queue     q[GSC_NMASTERS];
    bool          busy;         /* in a tenure */
    sim_event_id  ev;           /* pending arbitration or tenure-end event, 0 if none */
    int           owner;        /* current or last owner, -1 before the first grant */
    gsc_tenure    cur;          /* the tenure in progress (valid while busy) */
    sim_time      sat_from;     /* while busy: another master waits since then */
    bool          sat;
    gsc_acc       acc;
    sim_time      window_start;
    gsc_observer  obs;
    void         *obs_ctx;
    char          err[200];
};

gsc_bus *gsc_create(sim_kernel *k, const gsc_params *p, const char *name,
                    char *err, size_t errlen)
{
    if (!name)
        name = "bus";
    if (!k) {
        sim_errf(err, errlen, "gsc_create(%s): no kernel", name);
        return NULL;
    }
    if (strlen(name) == 0 || strlen(name) >= sizeof ((gsc_bus *)0)->name) {
        sim_errf(err, errlen, "gsc_create: bus name '%s' must have 1 to 47 characters", name);
        return NULL;
    }
    if (!gsc_params_check(p, err, errlen))
        return NULL;
    gsc_bus *b = calloc(1, sizeof *b);
    if (!b) {
        sim_errf(err, errlen, "gsc_create(%s): out of memory", name);
        return NULL;
    }
    b->k = k;
    b->p = *p;
    snprintf(b->name, sizeof b->name, "%s", name);
    sim_clock_init(&b->edge, "gsc_edge", 2 * p->clock_hz);
    sim_comp_init(&b->comp, b->name, "gsc_bus", p->clock_hz);
    b->owner = -1;
    b->window_start = sim_now(k);
    return b;
}

void gsc_destroy(gsc_bus *b)
{
    if (!b)
        return;
    if (b->ev)
        sim_cancel(b->k, b->ev);
    for (int m = 0; m < GSC_NMASTERS; m++)
        free(b->q[m].r);
    free(b);
}

const char *gsc_error(const gsc_bus *b)
{
    return b ? b->err : "no bus";
}

void gsc_set_observer(gsc_bus *b, gsc_observer fn, void *ctx)
{
    b->obs = fn;
    b->obs_ctx = ctx;
}

bool gsc_busy(const gsc_bus *b) { return b->busy; }
const sim_component *gsc_component(const gsc_bus *b) { return &b->comp; }
const gsc_params *gsc_get_params(const gsc_bus *b) { return &b->p; }

size_t gsc_queued(const gsc_bus *b, gsc_master m)
{
    return (unsigned)m < GSC_NMASTERS ? b->q[m].count : 0;
}

static bool queue_push(gsc_queue *q, const gsc_req *r)
{
    if (q->count == q->cap) {
        size_t cap = q->cap ? 2 * q->cap : 16;
        if (cap > SIZE_MAX / sizeof *q->r)
            return false;
        gsc_req *n = malloc(cap * sizeof *n);
        if (!n)
            return false;
        for (size_t i = 0; i < q->count; i++)
            n[i] = q->r[(q->head + i) % q->cap];
        free(q->r);
        q->r = n;
        q->cap = cap;
        q->head = 0;
    }
    q->r[(q->head + q->count) % q->cap] = *r;
    q->count++;
    return true;
}

static void on_event(sim_kernel *k, void *ctx, uint64_t edge);

/* Does a master other than `m` have a request waiting? */
static bool others_waiting(const gsc_bus *b, int m)
{
    for (int i = 0; i < GSC_NMASTERS; i++)
        if (i != m && b->q[i].count)
            return true;
    return false;
}

bool gsc_submit(gsc_bus *b, const gsc_xfer *x)
{
    if (!b)
        return false;
    if (!x)
        return sim_errf(b->err, sizeof b->err, "%s: gsc_submit without a transfer", b->name);
    if ((unsigned)x->master >= GSC_NMASTERS)
        return sim_errf(b->err, sizeof b->err, "%s: unknown master %d (pio, dma, board are 0..2)",
                        b->name, (int)x->master);
    if ((unsigned)x->dir > GSC_READ)
        return sim_errf(b->err, sizeof b->err, "%s: unknown direction %d from master %s",
                        b->name, (int)x->dir, master_names[x->master]);
    if (x->bytes == 0)
        return sim_errf(b->err, sizeof b->err, "%s: transfer of 0 bytes from master %s"
                        " (a transfer moves at least one byte)", b->name, master_names[x->master]);
    if (x->bytes > GSC_MAX_BYTES)
        return sim_errf(b->err, sizeof b->err, "%s: transfer of %llu bytes from master %s exceeds"
                        " the %llu-byte limit", b->name, (unsigned long long)x->bytes,
                        master_names[x->master], (unsigned long long)GSC_MAX_BYTES);
    if (x->addr > UINT64_MAX - x->bytes)
        return sim_errf(b->err, sizeof b->err, "%s: transfer at 0x%llx of %llu bytes from master %s"
                        " wraps the address space", b->name, (unsigned long long)x->addr,
                        (unsigned long long)x->bytes, master_names[x->master]);
    gsc_req r = { *x, x->addr, sim_now(b->k), false };
    if (!queue_push(&b->q[x->master], &r))
        return sim_errf(b->err, sizeof b->err, "%s: out of memory queueing a transfer from master %s",
                        b->name, master_names[x->master]);
    sim_time now = sim_now(b->k);
    if (b->busy) {
        if (!b->sat && (int)x->master != b->owner) {
            b->sat = true;
            b->sat_from = now;
        }
    } else if (!b->ev) {
        /* Arbitrate at the next edge, after every request of this instant is in. */
        sim_time t = sim_clock_next_edge(&b->edge, now);
        b->ev = sim_schedule_at(b->k, t, GSC_EVENT_PRIORITY, on_event, b,
                                sim_clock_cycle_at(&b->edge, t));
    }
    return true;
}

bool gsc_transfer(gsc_bus *b, gsc_master m, uint64_t bytes,
                  sim_handler done, void *ctx, uint64_t arg)
{
    gsc_xfer x = { m, GSC_WRITE, 0, bytes, done, ctx, arg };
    return gsc_submit(b, &x);
}

static int arbitrate(const gsc_bus *b)
{
    static const int prio[GSC_NMASTERS] = { GSC_PIO, GSC_BOARD, GSC_DMA };
    for (int i = 0; i < GSC_NMASTERS; i++) {
        int m = b->p.arb_policy == GSC_ARB_ROUND_ROBIN
              ? (b->owner + 1 + i + GSC_NMASTERS) % GSC_NMASTERS : prio[i];
        if (b->q[m].count)
            return m;
    }
    return -1;
}

static void account_tenure(gsc_acc *a, const gsc_tenure *t)
{
    a->bytes[t->master] += t->bytes;
    a->trans[t->master] += t->transactions;
    a->tenures++;
    if (t->last)
        a->transfers[t->master]++;
    if (t->arb_edges)
        a->arb_changes++;
    if (t->end > t->start) {
        double mbs = (double)t->bytes * 1e6 / (double)(t->end - t->start);
        if (mbs > a->max_tenure_mbs)
            a->max_tenure_mbs = mbs;
    }
}

static void end_tenure(gsc_bus *b, sim_time now)
{
    account_tenure(&b->acc, &b->cur);
    b->comp.work_items += b->cur.transactions;
    if (b->sat) {
        b->acc.sat_ps += now - b->sat_from;
        b->sat = false;
    }
    b->busy = false;
    sim_comp_state(&b->comp, now, SIM_IDLE);
}

static void start_tenure(gsc_bus *b, int m, uint64_t edge, sim_time now)
{
    gsc_queue *q = &b->q[m];
    gsc_req *r = &q->r[q->head];
    const gsc_params *p = &b->p;
    uint64_t tsize = m == GSC_PIO ? p->pio_tenure_bytes : p->dma_tenure_bytes;
    uint64_t end = r->x.addr + r->x.bytes;
    uint64_t stop = r->next - mod_u(r->next, tsize);    /* tenures are aligned to their size */
    stop = (end - stop > tsize) ? stop + tsize : end;
    gsc_tenure *t = &b->cur;
    memset(t, 0, sizeof *t);
    t->master = (gsc_master)m;
    t->dir = r->x.dir;
    t->start = now;
    t->arb_edges = (b->owner >= 0 && b->owner != m) ? 2 * p->arb_cycles : 0;
    t->bytes = stop - r->next;
    t->edges = t->arb_edges + chunk_edges(p, t->master, t->dir, r->x.addr, r->next, t->bytes,
                                          &t->transactions, &t->pages);
    t->data_start = sim_clock_cycle_start(&b->edge, edge + t->arb_edges);
    t->end = sim_clock_cycle_start(&b->edge, edge + t->edges);
    t->last = stop == end;
    if (!r->granted) {
        sim_time w = now - r->submitted;
        r->granted = true;
        b->acc.waits[m]++;
        b->acc.wait_sum[m] += w;
        if (w > b->acc.wait_max[m])
            b->acc.wait_max[m] = w;
    }
    b->owner = m;
    b->busy = true;
    sim_comp_state(&b->comp, now, SIM_BUSY);
    b->sat = others_waiting(b, m);
    b->sat_from = now;
    b->ev = sim_schedule_at(b->k, t->end, GSC_EVENT_PRIORITY, on_event, b, edge + t->edges);
    if (t->last) {
        if (r->x.done)
            sim_schedule_at(b->k, t->end, 0, r->x.done, r->x.ctx, r->x.arg);
        q->head = q->head + 1 == q->cap ? 0 : q->head + 1;
        q->count--;
    } else {
        r->next = stop;
    }
    if (b->obs)
        b->obs(b->obs_ctx, t);
}

/* Arbitration point: a tenure has ended, or a request reached an idle bus.
** `edge` is the index of the current edge. */
static void on_event(sim_kernel *k, void *ctx, uint64_t edge)
{
    gsc_bus *b = ctx;
    sim_time now = sim_now(k);
    b->ev = 0;
    if (b->busy)
        end_tenure(b, now);
    int m = arbitrate(b);
    if (m >= 0)
        start_tenure(b, m, edge, now);
}

/* ---- reporting --------------------------------------------------------- */

void gsc_reset_stats(gsc_bus *b, sim_time now)
{
    memset(&b->acc, 0, sizeof b->acc);
    sim_comp_reset(&b->comp, now);
    b->comp.work_items = 0;
    b->window_start = now;
    if (b->sat && b->sat_from < now)
        b->sat_from = now;
}

/* n = name "." key sfx, cut to fit as snprintf would; copied by hand because the
** report builds some forty names a frame. */
static void key_join(char n[128], const char *name, const char *key, const char *sfx)
{
    size_t o = 0;
    const char *part[4] = { name, ".", key, sfx };
    for (int i = 0; i < 4; i++) {
        size_t l = strlen(part[i]);
        if (l > 127 - o)
            l = 127 - o;
        memcpy(n + o, part[i], l);
        o += l;
    }
    n[o] = '\0';
}

static void set_f(stats *s, const char *name, const char *key, const char *sfx, double v,
                  const char *unit, const char *doc)
{
    char n[128];
    key_join(n, name, key, sfx);
    stats_set_f64(s, n, v, unit, doc);
}

static void set_u(stats *s, const char *name, const char *key, const char *sfx, uint64_t v,
                  const char *unit, const char *doc)
{
    char n[128];
    key_join(n, name, key, sfx);
    stats_set_u64(s, n, v, unit, doc);
}

void gsc_report(const gsc_bus *b, stats *s, sim_time end)
{
    gsc_acc a = b->acc;
    sim_component c = b->comp;
    /* A tenure whose end event has not run yet still counts if it is over by `end`. */
    if (b->busy && b->cur.end <= end) {
        account_tenure(&a, &b->cur);
        c.work_items += b->cur.transactions;
        if (b->sat)
            a.sat_ps += b->cur.end - b->sat_from;
        sim_comp_state(&c, b->cur.end, SIM_IDLE);
    } else if (b->busy && b->sat && end > b->sat_from) {
        a.sat_ps += end - b->sat_from;
    }
    /* Before the window: nothing to report. Before the bus's last change of state
    ** (the caller should pass sim_now or later): the books close at that change. */
    bool empty = end < b->window_start;
    if (end < c.since)
        end = c.since;
    sim_comp_finish(&c, end);
    if (empty) {
        memset(&a, 0, sizeof a);
        c.busy_ps = c.stalled_ps = 0;
        c.work_items = 0;
        end = b->window_start;
    }
    double span_ps = end > b->window_start ? (double)(end - b->window_start) : 0.0;
    uint64_t bytes = 0, trans = 0;
    for (int m = 0; m < GSC_NMASTERS; m++) {
        bytes += a.bytes[m];
        trans += a.trans[m];
    }
    const char *nm = b->name;
    set_u(s, nm, "bytes", "", bytes, "B", "bytes that crossed the bus");
    for (int m = 0; m < GSC_NMASTERS; m++)
        set_u(s, nm, "bytes_", master_names[m], a.bytes[m], "B", "bytes moved by this master");
    set_u(s, nm, "transactions", "", trans, "count", "bus transactions (bursts, PIO reads/writes)");
    for (int m = 0; m < GSC_NMASTERS; m++)
        set_u(s, nm, "transactions_", master_names[m], a.trans[m], "count",
              "bus transactions of this master");
    for (int m = 0; m < GSC_NMASTERS; m++)
        set_u(s, nm, "transfers_", master_names[m], a.transfers[m], "count",
              "transfers of this master completed");
    set_u(s, nm, "tenures", "", a.tenures, "count", "bus tenures granted and ended");
    set_u(s, nm, "arb_changes", "", a.arb_changes, "count", "tenures that changed the bus owner");
    for (int m = 0; m < GSC_NMASTERS; m++) {
        double mean = a.waits[m] ? (double)a.wait_sum[m] / (double)a.waits[m] / 1e3 : 0.0;
        set_f(s, nm, "wait_mean_ns_", master_names[m], mean, "ns", "mean queue wait, submit to first grant");
        set_f(s, nm, "wait_max_ns_", master_names[m], (double)a.wait_max[m] / 1e3, "ns",
              "longest queue wait, submit to first grant");
    }
    double busy = (double)c.busy_ps;
    set_f(s, nm, "utilization", "", span_ps > 0 ? busy / span_ps : 0.0, "fraction",
          "fraction of time the bus was in a tenure");
    set_f(s, nm, "saturated_fraction", "", span_ps > 0 ? (double)a.sat_ps / span_ps : 0.0, "fraction",
          "fraction of time busy while another master had a request waiting");
    set_f(s, nm, "mb_per_s", "", span_ps > 0 ? (double)bytes * 1e6 / span_ps : 0.0, "MB/s",
          "sustained rate over the window (MB = 1e6 B)");
    set_f(s, nm, "max_tenure_mb_per_s", "", a.max_tenure_mbs, "MB/s", "fastest single tenure");
    gsc_xfer burst = { GSC_DMA, GSC_WRITE, 0, b->p.dma_burst_bytes, NULL, NULL, 0 };
    uint64_t be = chunk_edges(&b->p, GSC_DMA, GSC_WRITE, 0, 0, burst.bytes, NULL, NULL)
                - 2 * b->p.dma_page_cycles;
    set_f(s, nm, "burst_mb_per_s", "", (double)burst.bytes * 2.0 * (double)b->p.clock_hz / (double)be / 1e6,
          "MB/s", "one DMA burst within a page, analytic");
    set_f(s, nm, "peak_mb_per_s", "", gsc_raw_mb_per_s(&b->p), "MB/s", "raw rate of the data beats");
    /* After a reset the component's books cover only the window: give its length. */
    stats_component(s, "", &c, end - b->window_start);
}

/* ------------------------------------------------------------------ model */

static void gsc_model_reset(void *inst, sim_time now)
{
    gsc_reset_stats(inst, now);
}

static void gsc_model_report(void *inst, stats *s, sim_time t0, sim_time end)
{
    (void)t0;   /* the bus keeps its own window start */
    gsc_report(inst, s, end);
}

/* The bus is busy while in a tenure. Its cause is whichever master moved more
** bytes; DMA carries either texture-cache misses (the texture chips' load port)
** or vertex data (the geometry path), whichever its clients report more of. */
static void gsc_model_utilization(const void *inst, const stats *s, sim_util *out)
{
    const gsc_bus *b = inst;
    char key[64];
    snprintf(key, sizeof key, "%s.utilization", b->name);
    out->busy = sim_model_stat(s, key);
    snprintf(key, sizeof key, "%s.bytes_dma", b->name);
    double dma = sim_model_stat(s, key);
    snprintf(key, sizeof key, "%s.bytes_board", b->name);
    dma += sim_model_stat(s, key);
    snprintf(key, sizeof key, "%s.bytes_pio", b->name);
    double pio = sim_model_stat(s, key);
    const char *cause = "PIO commands";
    if (dma >= pio)
        cause = sim_model_stat(s, "texchip.bytes_loaded") >= sim_model_stat(s, "geom.dma_bytes")
                    ? "DMA of cache misses" : "DMA of vertex data";
    snprintf(out->cause, sizeof out->cause, "%s bus (%s)", b->p.edges == 2 ? "GSC-2X" : "GSC-1X",
             cause);
}

const sim_model gsc_model = {
    "bus", &gsc_section, gsc_relations,
    gsc_model_reset, gsc_model_report, gsc_model_utilization
};
