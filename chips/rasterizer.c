/*
** chips/rasterizer.c -- timing model of the rasterizer chips (see rasterizer.h).
** Each chip keeps a FIFO of (start, finish) times: a batch is placed on every
** chip it touches at submit time, behind that chip's earlier work, so the
** timing is exact without an event per chip. Busy/idle transitions are applied
** to the chip's component lazily, in time order, whenever the array is touched.
*/
#include "chips/rasterizer.h"
#include "sim/error.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const cfg_param raster_table[] = {
    { "chips", CFG_U64, CFG_UNIT_NONE, offsetof(raster_params, chips), 10, 1, RASTER_MAX_CHIPS, NULL,
      "number of rasterizer chips; paper s5: 10 rasterizer chips, screen-space parallel" },
    { "clock", CFG_U64, CFG_UNIT_HZ, offsetof(raster_params, clock_hz), 50e6, 1e6, 1e9, NULL,
      "rasterizer clock; assumption (design issue 4): 10 x 50 MHz = 500 M pixels/s" },
    { "y_step", CFG_U64, CFG_UNIT_NONE, offsetof(raster_params, y_step), 3, 0, 1023, NULL,
      "interleave: chip = (x + y_step*y) mod chips; assumption: 3 is coprime to 10, so rows and columns spread" },
    { "pixel_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(raster_params, pixel_cycles), 1, 1, 1000, NULL,
      "per Gouraud-shaded z-buffered pixel; assumption (design issue 4)" },
    { "frag_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(raster_params, frag_cycles), 1, 1, 1000, NULL,
      "per blended volume fragment; assumption: pipelined SGRAM read-modify-write" },
    { "clear_pixels_per_cycle", CFG_U64, CFG_UNIT_NONE, offsetof(raster_params, clear_pixels_per_cycle),
      8, 1, 1024, NULL,
      "pixels cleared per cycle (colour and z); assumption: SGRAM block write of 8 pixels" },
    { "setup_cycles", CFG_U64, CFG_UNIT_CYCLES, offsetof(raster_params, setup_cycles), 4, 0, 10000, NULL,
      "triangle set-up on each chip the triangle touches; assumption" },
    { "queue_depth", CFG_U64, CFG_UNIT_NONE, offsetof(raster_params, queue_depth), 4, 1, 4096, NULL,
      "input queue per chip in batches (in service included), full = back-pressure; assumption" },
};

const cfg_section raster_section = {
    "raster", "the rasterizer chips: scan conversion, z-buffer, blending (screen-space interleaved)",
    raster_table, sizeof raster_table / sizeof raster_table[0], sizeof(raster_params)
};

typedef struct raster_entry {
    sim_time start, finish;
    bool     started;               /* BUSY already applied to the component */
} raster_entry;

typedef struct raster_chip {
    sim_component comp;
    raster_entry *q;                /* ring of queue_depth entries */
    size_t        head, count;
    sim_time      free_at;          /* finish of the chip's last batch */
    uint64_t      cycles;           /* charged since reset */
} raster_chip;

/* An accepted batch awaiting its completion event. */
typedef struct raster_slot {
    sim_event_id ev;
    sim_handler  fn;
    void        *ctx;
    uint64_t     arg;
    uint32_t     next_free;
    bool         used;
} raster_slot;

typedef struct raster_waiter {
    sim_handler fn;
    void       *ctx;
} raster_waiter;

/* One-shot wake-ups: `w` the registered, `woken` the spare list a wake-up swaps in,
** so a waiter that fails again re-registers into a fresh list. */
typedef struct raster_waitlist {
    raster_waiter *w, *woken;
    size_t         n, cap;
} raster_waitlist;

/* Register (fn, ctx) once; false when out of memory. */
static bool waitlist_add(raster_waitlist *l, sim_handler fn, void *ctx)
{
    for (size_t i = 0; i < l->n; i++)
        if (l->w[i].fn == fn && l->w[i].ctx == ctx)
            return true;
    if (l->n == l->cap) {
        size_t n = l->cap ? l->cap * 2 : 8;
        raster_waiter *a = realloc(l->w, n * sizeof *a);
        if (!a)
            return false;
        l->w = a;
        raster_waiter *b = realloc(l->woken, n * sizeof *b);
        if (!b)
            return false;
        l->woken = b;
        l->cap = n;
    }
    l->w[l->n].fn = fn;
    l->w[l->n].ctx = ctx;
    l->n++;
    return true;
}

/* Call every registered waiter once (they may register again meanwhile). */
static void waitlist_fire(raster_waitlist *l, sim_kernel *k)
{
    raster_waiter *w = l->w;
    size_t n = l->n;
    l->w = l->woken;
    l->woken = w;
    l->n = 0;
    for (size_t i = 0; i < n; i++)
        w[i].fn(k, w[i].ctx, 0);
}

static void waitlist_free(raster_waitlist *l)
{
    free(l->w);
    free(l->woken);
}

struct raster_array {
    sim_kernel   *k;
    raster_params p;
    sim_clock     clock;
    int           n;
    uint64_t      chip_m;           /* 2^64 / n rounded up, for raster_chip_of */
    raster_chip  *chips;
    raster_entry *entries;          /* n * queue_depth */

    raster_slot  *slots;
    uint32_t      nslots, free_slot, outstanding;

    raster_waitlist space;          /* producers waiting for a queue slot */
    sim_event_id  wake_ev;

    /* in-order input: tickets [turn, next_ticket) are open or closed ahead of
    ** their turn; closed[t & (capclosed - 1)] says which (capclosed a power of 2) */
    uint64_t      turn, next_ticket;
    uint8_t      *closed;
    size_t        capclosed;
    raster_waitlist turn_wait;      /* producers waiting for their turn */
    sim_event_id  turn_ev;

    uint64_t      pixels, frags, clears, setups, batches, refused, refused_order;
    char          err[192];
};

#define RASTER_NO_SLOT UINT32_MAX

void raster_params_default(raster_params *p)
{
    cfg_section_defaults(&raster_section, p);
}

/* Every constraint on the rasterizers is a range of one key (the table's). */
bool raster_params_check(const raster_params *p, char *err, size_t errlen)
{
    return sim_model_check(&raster_model, p, err, errlen);
}

raster_array *raster_create(sim_kernel *k, const raster_params *p, char *err, size_t errlen)
{
    if (!k) {
        sim_errf(err, errlen, "raster_create: no kernel");
        return NULL;
    }
    if (!raster_params_check(p, err, errlen))
        return NULL;
    raster_array *r = calloc(1, sizeof *r);
    if (!r) {
        sim_errf(err, errlen, "raster_create: out of memory");
        return NULL;
    }
    r->k = k;
    r->p = *p;
    r->n = (int)p->chips;
    r->chip_m = UINT64_MAX / (uint64_t)r->n + 1;
    sim_clock_init(&r->clock, "raster", p->clock_hz);
    r->chips = calloc((size_t)r->n, sizeof *r->chips);
    r->entries = calloc((size_t)r->n * (size_t)p->queue_depth, sizeof *r->entries);
    if (!r->chips || !r->entries) {
        raster_destroy(r);
        sim_errf(err, errlen, "raster_create: out of memory");
        return NULL;
    }
    for (int i = 0; i < r->n; i++) {
        char name[32];
        snprintf(name, sizeof name, "raster%d", i);
        sim_comp_init(&r->chips[i].comp, name, "rasterizer", p->clock_hz);
        r->chips[i].q = r->entries + (size_t)i * p->queue_depth;
    }
    r->free_slot = RASTER_NO_SLOT;
    r->turn = r->next_ticket = 1;
    return r;
}

void raster_destroy(raster_array *r)
{
    if (!r)
        return;
    for (uint32_t i = 0; i < r->nslots; i++)
        if (r->slots[i].used)
            sim_cancel(r->k, r->slots[i].ev);
    if (r->wake_ev)
        sim_cancel(r->k, r->wake_ev);
    if (r->turn_ev)
        sim_cancel(r->k, r->turn_ev);
    free(r->closed);
    waitlist_free(&r->turn_wait);
    free(r->slots);
    waitlist_free(&r->space);
    free(r->entries);
    free(r->chips);
    free(r);
}

const raster_params *raster_get_params(const raster_array *r) { return &r->p; }
int raster_nchips(const raster_array *r) { return r->n; }
const char *raster_error(const raster_array *r) { return r->err; }

/* The datapath asks once per pixel: a remainder by multiplication (Lemire, Kaser
** and Kurz, "Faster remainder by direct computation", exact for 32-bit operands)
** instead of a 64-bit division, whenever x + y_step y is in [0, 2^32). */
int raster_chip_of(const raster_array *r, int x, int y)
{
    int64_t t = (int64_t)x + (int64_t)r->p.y_step * (int64_t)y;
    if (t >= 0 && t <= (int64_t)UINT32_MAX) {
        uint64_t low = r->chip_m * (uint64_t)t;
        return (int)(((unsigned __int128)low * (uint64_t)r->n) >> 64);
    }
    int64_t v = t % r->n;
    return (int)(v < 0 ? v + r->n : v);
}

static void add_sat(uint32_t *c, uint64_t v)
{
    uint64_t s = (uint64_t)*c + v;
    *c = s > UINT32_MAX ? UINT32_MAX : (uint32_t)s;
}

uint64_t raster_count_rect(const raster_array *r, int x, int y, int w, int h,
                           uint32_t *per_chip)
{
    if (w <= 0 || h <= 0)
        return 0;
    uint64_t n = (uint64_t)r->n;
    uint64_t q = (uint64_t)w / n, rem = (uint64_t)w % n;
    /* Rows y and y+n start on the same chip: n distinct rows at most. */
    uint64_t distinct = (uint64_t)h < n ? (uint64_t)h : n;
    if (per_chip) {
        for (uint64_t i = 0; i < distinct; i++) {
            uint64_t rows = ((uint64_t)h - i + n - 1) / n;
            int c0 = raster_chip_of(r, x, (int)((int64_t)y + (int64_t)i));
            for (uint64_t c = 0; c < n; c++)
                add_sat(&per_chip[c], rows * q);
            for (uint64_t j = 0; j < rem; j++)
                add_sat(&per_chip[((uint64_t)c0 + j) % n], rows);
        }
    }
    return (uint64_t)w * (uint64_t)h;
}

/* Apply the chip's busy/idle transitions up to time t to its component, in
** order, and retire the batches finished by t. */
static void chip_retire(raster_array *r, raster_chip *ch, sim_time t)
{
    size_t depth = (size_t)r->p.queue_depth;
    while (ch->count) {
        raster_entry *e = &ch->q[ch->head];
        if (!e->started) {
            if (e->start > t)
                break;
            sim_comp_state(&ch->comp, e->start, SIM_BUSY);
            e->started = true;
        }
        if (e->finish > t)
            break;
        sim_comp_state(&ch->comp, e->finish, SIM_IDLE);
        ch->comp.work_items++;
        ch->head = ch->head + 1 == depth ? 0 : ch->head + 1;
        ch->count--;
    }
}

/* The same transitions applied to a copy c of the component; the chip is unchanged. */
static void chip_preview(const raster_array *r, const raster_chip *ch, sim_component *c, sim_time t)
{
    size_t depth = (size_t)r->p.queue_depth;
    for (size_t i = 0; i < ch->count; i++) {
        const raster_entry *e = &ch->q[(ch->head + i) % depth];
        if (!e->started) {
            if (e->start > t)
                break;
            sim_comp_state(c, e->start, SIM_BUSY);
        }
        if (e->finish > t)
            break;
        sim_comp_state(c, e->finish, SIM_IDLE);
        c->work_items++;
    }
}

static void sync_all(raster_array *r, sim_time now)
{
    for (int i = 0; i < r->n; i++)
        chip_retire(r, &r->chips[i], now);
}

static uint64_t op_cost(const raster_params *p, raster_op op, uint64_t count)
{
    switch (op) {
    case RASTER_OP_PIXEL:      return count * p->pixel_cycles;
    case RASTER_OP_BLEND_FRAG: return count * p->frag_cycles;
    case RASTER_OP_CLEAR:
        return (count + p->clear_pixels_per_cycle - 1) / p->clear_pixels_per_cycle;
    }
    return 0;
}

static void batch_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    raster_array *r = ctx;
    raster_slot *s = &r->slots[arg];
    sim_handler fn = s->fn;
    void *fctx = s->ctx;
    uint64_t farg = s->arg;
    s->used = false;
    s->next_free = r->free_slot;
    r->free_slot = (uint32_t)arg;
    r->outstanding--;
    sync_all(r, sim_now(k));
    if (fn)
        fn(k, fctx, farg);
}

static uint32_t slot_alloc(raster_array *r)
{
    if (r->free_slot == RASTER_NO_SLOT) {
        uint32_t n = r->nslots ? r->nslots * 2 : 16;
        if (n <= r->nslots || n >= RASTER_NO_SLOT)
            return RASTER_NO_SLOT;
        raster_slot *s = realloc(r->slots, (size_t)n * sizeof *s);
        if (!s)
            return RASTER_NO_SLOT;
        for (uint32_t i = r->nslots; i < n; i++) {
            s[i].used = false;
            s[i].next_free = i + 1 < n ? i + 1 : RASTER_NO_SLOT;
        }
        r->slots = s;
        r->free_slot = r->nslots;
        r->nslots = n;
    }
    uint32_t i = r->free_slot;
    r->free_slot = r->slots[i].next_free;
    return i;
}

bool raster_submit_prims(raster_array *r, raster_op op, const uint32_t *counts,
                         const uint32_t *prims, sim_handler done, void *ctx, uint64_t arg)
{
    return raster_submit_ordered(r, 0, op, counts, prims, done, ctx, arg);
}

bool raster_submit_ordered(raster_array *r, uint64_t ticket, raster_op op, const uint32_t *counts,
                           const uint32_t *prims, sim_handler done, void *ctx, uint64_t arg)
{
    if (!r)
        return false;
    r->err[0] = '\0';
    if (!raster_turn(r, ticket)) {
        r->refused_order++;
        return false;               /* not its turn: err stays "" */
    }
    if ((unsigned)op >= RASTER_NOPS) {
        snprintf(r->err, sizeof r->err, "raster_submit: unknown operation %d", (int)op);
        return false;
    }
    if (!counts) {
        snprintf(r->err, sizeof r->err, "raster_submit: per-chip counts are NULL");
        return false;
    }
    sim_time now = sim_now(r->k);
    sync_all(r, now);
    uint64_t cyc[RASTER_MAX_CHIPS];
    for (int c = 0; c < r->n; c++) {
        cyc[c] = op_cost(&r->p, op, counts[c]) + (prims ? (uint64_t)prims[c] * r->p.setup_cycles : 0);
        if (cyc[c] && r->chips[c].count >= r->p.queue_depth) {
            r->refused++;
            return false;           /* no room: err stays "" */
        }
    }
    uint32_t slot = slot_alloc(r);
    if (slot == RASTER_NO_SLOT) {
        snprintf(r->err, sizeof r->err, "raster_submit: out of memory");
        return false;
    }
    sim_time end = now;
    /* Idle chips all start at now: find the clock edge once per distinct start. */
    sim_time t_prev = 0, start = 0;
    uint64_t n0 = 0;
    bool have = false;
    for (int c = 0; c < r->n; c++) {
        if (!cyc[c])
            continue;
        raster_chip *ch = &r->chips[c];
        sim_time t = ch->free_at > now ? ch->free_at : now;
        size_t tail = ch->head + ch->count;     /* head < depth, count < depth here */
        raster_entry *e = &ch->q[tail >= r->p.queue_depth ? tail - r->p.queue_depth : tail];
        if (!have || t != t_prev) {
            n0 = sim_clock_edge_index(&r->clock, t);
            start = n0 == UINT64_MAX ? SIM_TIME_MAX : sim_clock_cycle_start(&r->clock, n0);
            t_prev = t;
            have = true;
        }
        e->start = start;
        e->finish = n0 == UINT64_MAX || cyc[c] > UINT64_MAX - n0 ? SIM_TIME_MAX
                                                                 : sim_clock_cycle_start(&r->clock, n0 + cyc[c]);
        e->started = false;
        ch->count++;
        ch->free_at = e->finish;
        ch->cycles += cyc[c];
        if (e->finish > end)
            end = e->finish;
    }
    uint64_t total = 0, setups = 0;
    for (int c = 0; c < r->n; c++) {
        total += counts[c];
        setups += prims ? prims[c] : 0;
    }
    switch (op) {
    case RASTER_OP_PIXEL:      r->pixels += total; break;
    case RASTER_OP_BLEND_FRAG: r->frags += total; break;
    case RASTER_OP_CLEAR:      r->clears += total; break;
    }
    r->setups += setups;
    r->batches++;
    raster_slot *s = &r->slots[slot];
    s->used = true;
    s->fn = done;
    s->ctx = ctx;
    s->arg = arg;
    s->ev = sim_schedule_at(r->k, end, 0, batch_done, r, slot);
    if (!s->ev) {
        /* Cannot happen (end >= now); undoing the chip entries is not worth it. */
        snprintf(r->err, sizeof r->err, "raster_submit: %s", sim_error(r->k));
    }
    r->outstanding++;
    return true;
}

bool raster_submit(raster_array *r, raster_op op, const uint32_t *counts,
                   sim_handler done, void *ctx, uint64_t arg)
{
    return raster_submit_prims(r, op, counts, NULL, done, ctx, arg);
}

/* ---- in-order input ---- */

bool raster_ticket(raster_array *r, uint64_t *out)
{
    if (r->next_ticket - r->turn == r->capclosed) {
        size_t n = r->capclosed ? 2 * r->capclosed : 64;
        uint8_t *c = n > r->capclosed ? malloc(n) : NULL;
        if (!c) {
            snprintf(r->err, sizeof r->err, "raster_ticket: out of memory");
            return false;
        }
        /* Re-index the open range under the new mask. */
        for (uint64_t t = r->turn; t < r->next_ticket; t++)
            c[t & (n - 1)] = r->closed[t & (r->capclosed - 1)];
        free(r->closed);
        r->closed = c;
        r->capclosed = n;
    }
    r->closed[r->next_ticket & (r->capclosed - 1)] = 0;
    *out = r->next_ticket++;
    return true;
}

bool raster_turn(const raster_array *r, uint64_t t)
{
    return t == 0 || t == r->turn;
}

static void turn_wake(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)arg;
    raster_array *r = ctx;
    r->turn_ev = 0;
    waitlist_fire(&r->turn_wait, k);
}

void raster_ticket_close(raster_array *r, uint64_t t)
{
    if (t < r->turn || t >= r->next_ticket)
        return;
    r->closed[t & (r->capclosed - 1)] = 1;
    if (t != r->turn)
        return;
    while (r->turn < r->next_ticket && r->closed[r->turn & (r->capclosed - 1)])
        r->turn++;
    if (r->turn_wait.n && !r->turn_ev)
        r->turn_ev = sim_schedule(r->k, 0, 0, turn_wake, r, 0);
}

bool raster_on_turn(raster_array *r, sim_handler fn, void *ctx)
{
    if (!r || !fn)
        return false;
    if (!waitlist_add(&r->turn_wait, fn, ctx)) {
        snprintf(r->err, sizeof r->err, "raster_on_turn: out of memory");
        return false;
    }
    return true;
}

static void schedule_wake(raster_array *r);

static void wake(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)arg;
    raster_array *r = ctx;
    r->wake_ev = 0;
    sync_all(r, sim_now(k));
    waitlist_fire(&r->space, k);
    if (r->space.n && !r->wake_ev)
        schedule_wake(r);
}

static void schedule_wake(raster_array *r)
{
    sim_time now = sim_now(r->k), t = SIM_TIME_MAX;
    sync_all(r, now);
    for (int c = 0; c < r->n; c++) {
        raster_chip *ch = &r->chips[c];
        if (ch->count >= r->p.queue_depth && ch->q[ch->head].finish < t)
            t = ch->q[ch->head].finish;
    }
    if (t == SIM_TIME_MAX)
        t = now;
    r->wake_ev = sim_schedule_at(r->k, t, 0, wake, r, 0);
}

bool raster_on_space(raster_array *r, sim_handler fn, void *ctx)
{
    if (!r || !fn)
        return false;
    if (!waitlist_add(&r->space, fn, ctx)) {
        snprintf(r->err, sizeof r->err, "raster_on_space: out of memory");
        return false;
    }
    if (!r->wake_ev)
        schedule_wake(r);
    return true;
}

size_t raster_queued(raster_array *r, int chip)
{
    if (chip < 0 || chip >= r->n)
        return 0;
    chip_retire(r, &r->chips[chip], sim_now(r->k));
    return r->chips[chip].count;
}

sim_time raster_busy_until(const raster_array *r)
{
    sim_time t = 0;
    for (int c = 0; c < r->n; c++)
        if (r->chips[c].free_at > t)
            t = r->chips[c].free_at;
    return t;
}

size_t raster_outstanding(const raster_array *r) { return r->outstanding; }

uint64_t raster_chip_cycles(const raster_array *r, int chip)
{
    return chip >= 0 && chip < r->n ? r->chips[chip].cycles : 0;
}

bool raster_component_at(const raster_array *r, int chip, sim_time end, sim_component *out)
{
    if (!r || !out || chip < 0 || chip >= r->n)
        return false;
    *out = r->chips[chip].comp;
    chip_preview(r, &r->chips[chip], out, end);
    sim_comp_finish(out, end);
    return true;
}

void raster_report(raster_array *r, stats *s, sim_time end)
{
    double bmax = 0, bsum = 0;
    uint64_t wmax = 0, wsum = 0;
    for (int c = 0; c < r->n; c++) {
        sim_component comp;
        raster_component_at(r, c, end, &comp);
        stats_component(s, "chips.", &comp, end > comp.start ? end - comp.start : 0);
        double b = sim_comp_busy_frac(&comp, end);
        bsum += b;
        if (b > bmax)
            bmax = b;
        wsum += r->chips[c].cycles;
        if (r->chips[c].cycles > wmax)
            wmax = r->chips[c].cycles;
    }
    double imb = wsum ? (double)wmax * r->n / (double)wsum : 1.0;
    stats_set_f64(s, "raster.imbalance", imb, "",
                  "busiest rasterizer chip's work / mean chip work (1 = balanced)");
    stats_set_f64(s, "raster.busy_frac_max", bmax, "", "busy fraction of the busiest rasterizer chip");
    stats_set_f64(s, "raster.busy_frac_mean", bsum / r->n, "", "mean busy fraction of the rasterizer chips");
    stats_set_u64(s, "raster.pixels", r->pixels, "pixels", "Gouraud z-buffered pixels written");
    stats_set_u64(s, "raster.fragments", r->frags, "fragments", "volume fragments z-tested and blended");
    stats_set_u64(s, "raster.clear_pixels", r->clears, "pixels", "pixels cleared");
    stats_set_u64(s, "raster.setups", r->setups, "setups", "triangle set-ups (one per chip a triangle touches)");
    stats_set_u64(s, "raster.batches", r->batches, "batches", "batches accepted");
    stats_set_u64(s, "raster.refused", r->refused, "batches",
                  "submissions refused because a chip's input queue was full (back-pressure)");
    stats_set_u64(s, "raster.refused_order", r->refused_order, "batches",
                  "submissions refused because an earlier item in API order had not submitted all its batches");
    stats_set_u64(s, "raster.queue_depth", r->p.queue_depth, "batches", "input queue depth per chip");
}

void raster_reset(raster_array *r, sim_time now)
{
    sync_all(r, now);
    for (int c = 0; c < r->n; c++) {
        sim_comp_reset(&r->chips[c].comp, now);
        r->chips[c].comp.work_items = 0;
        r->chips[c].cycles = 0;
    }
    r->pixels = r->frags = r->clears = r->setups = r->batches = r->refused = r->refused_order = 0;
}

/* ------------------------------------------------------------------ model */

static void raster_model_reset(void *inst, sim_time now)
{
    raster_reset(inst, now);
}

/* raster_report, then each chip's fractions again over the window [t0, end]
** (raster_report divides by the time since each chip's own start). */
static void raster_model_report(void *inst, stats *s, sim_time t0, sim_time end)
{
    raster_array *r = inst;
    sim_time span = end > t0 ? end - t0 : 0;
    raster_report(r, s, end);
    double rmax = 0, rsum = 0;
    int nr = raster_nchips(r);
    for (int c = 0; c < nr; c++) {
        sim_component comp;
        if (!raster_component_at(r, c, end, &comp))
            continue;
        stats_component(s, "chips.", &comp, span);
        double b = span ? (double)comp.busy_ps / (double)span : 0;
        rsum += b;
        if (b > rmax)
            rmax = b;
    }
    stats_set_f64(s, "raster.busy_frac_max", rmax, "fraction", "busy fraction of the busiest rasterizer chip");
    stats_set_f64(s, "raster.busy_frac_mean", nr ? rsum / nr : 0, "fraction",
                  "mean busy fraction of the rasterizer chips");
}

/* The busiest chip; its cause is whichever kind of work cost the chips most
** cycles (ties: fragments, then triangle pixels). */
static void raster_model_utilization(const void *inst, const stats *s, sim_util *out)
{
    const raster_array *r = inst;
    out->busy = sim_model_stat(s, "raster.busy_frac_max");
    double px = sim_model_stat(s, "raster.pixels") * (double)r->p.pixel_cycles;
    double fr = sim_model_stat(s, "raster.fragments") * (double)r->p.frag_cycles;
    double cl = sim_model_stat(s, "raster.clear_pixels") /
                (double)(r->p.clear_pixels_per_cycle ? r->p.clear_pixels_per_cycle : 1);
    const char *cause = "volume fragment blending";
    if (px > fr && px >= cl)
        cause = "triangle pixels";
    else if (cl > fr && cl > px)
        cause = "clears";
    snprintf(out->cause, sizeof out->cause, "rasterizers (%s)", cause);
}

const sim_model raster_model = {
    "raster", &raster_section, NULL,
    raster_model_reset, raster_model_report, raster_model_utilization
};
