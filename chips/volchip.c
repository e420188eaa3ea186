/*
** chips/volchip.c -- volume chipset timing (see volchip.h). Each chipset is a
** small state machine: idle (no job queued), stalled (job queued but its data is
** not resident, or the rasterizers refuse its fragments), busy (one event at the
** end of the block). Accounting is kept by hand because one block can be busy
** then stalled on texture RAM, known in advance, without a second event.
*/
#include "chips/volchip.h"
#include "chips/lutmem.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/clock.h"
#include "sim/error.h"

#define OFF(f) offsetof(volchip_params, f)

static const cfg_param volchip_param_table[] = {
    { "chipsets", CFG_U64, CFG_UNIT_NONE, OFF(chipsets), 1, 1, VOLCHIP_MAX_CHIPSETS, NULL,
      "volume chipsets, blocks dealt round robin; paper s5: scales linearly with chip count" },
    { "clock", CFG_U64, CFG_UNIT_HZ, OFF(clock_hz), 100e6, 1e6, 10e9, NULL,
      "chipset clock; assumption: chosen so one chipset sustains >= 200 M voxels/s (paper s5)" },
    { "voxels_per_clock", CFG_U64, CFG_UNIT_NONE, OFF(voxels_per_clock), 2, 1, 64, NULL,
      "voxels classified and shaded per clock; assumption: chosen so one chipset sustains >= 200 M voxels/s" },
    { "samples_per_clock", CFG_U64, CFG_UNIT_NONE, OFF(samples_per_clock), 2, 1, 64, NULL,
      "samples interpolated (fragments emitted) per clock; assumption: matches the voxel pipes" },
    { "decode_voxels_per_clock", CFG_U64, CFG_UNIT_NONE, OFF(decode_voxels_per_clock), 2, 1, 64, NULL,
      "voxels decoded per clock for compressed blocks; assumption: one decoder per pipe, one voxel per decoder clock (docs/api.md)" },
    { "setup_cycles", CFG_U64, CFG_UNIT_CYCLES, OFF(setup_cycles), 64, 0, 1e6, NULL,
      "per-block setup (state, neighbour addresses); assumption" },
    { "setup_overlap", CFG_BOOL, CFG_UNIT_NONE, OFF(setup_overlap), 1, 0, 1, NULL,
      "setup pipelined behind the previous block when running back to back; assumption: chosen so >= 200 M voxels/s is sustained" },
    { "halo", CFG_U64, CFG_UNIT_NONE, OFF(halo_voxels), 1, 0, 16, NULL,
      "voxels per side read from neighbour blocks (central differences need 1); pipeline spec step 2" },
    { "fragment_path", CFG_ENUM, CFG_UNIT_NONE, OFF(fragment_path), VOLCHIP_PATH_RASTERIZER, 0, 1,
      "rasterizer|accumulation",
      "rasterizer: every sample is a fragment blended in the frame buffer; accumulation: composited beside the chip (paper s5)" },
    { "accum_pixels_per_clock", CFG_U64, CFG_UNIT_NONE, OFF(accum_pixels_per_clock), 1, 1, 64, NULL,
      "accumulation path: final pixels read out of the accumulation buffer per chipset clock; assumption" },
};

const cfg_section volchip_section = {
    "volchip", "the proposed volume chipsets (timing)",
    volchip_param_table, sizeof volchip_param_table / sizeof volchip_param_table[0],
    sizeof(volchip_params)
};

enum { ST_NONE = 0, ST_DATA = 1, ST_RASTER = 2, ST_ORDER = 3 };

typedef struct vc_set {
    sim_component comp;
    int           stall_kind;       /* while comp.state == SIM_STALLED */
    sim_time      compute_end;      /* while busy: datapath done; later = texram stall */
    volchip_job  *q;                /* queued jobs [head, tail) */
    size_t        head, tail, cap;
    bool          running;
    volchip_job   cur;
    sim_time      job_start;        /* while running: when cur started */
    double        credited;         /* cur's voxels already counted in earlier windows */
    sim_time      last_end;
    bool          has_run;
} vc_set;

struct volchip {
    sim_kernel    *k;
    volchip_params p;
    texchip       *tex;
    raster_array  *r;
    volchip_hooks  h;
    sim_clock      clk;
    bool           has_lut;
    lutmem_params  lut;             /* each chipset's LUT memory */
    vc_set        *set;
    size_t         rr;
    size_t         grant;           /* first chipset served by the next kick */
    size_t         batches;         /* raster batches outstanding */
    bool           wait_space, wait_turn;
    sim_time       t0;
    volchip_counts n;
};

void volchip_params_default(volchip_params *p)
{
    cfg_section_defaults(&volchip_section, p);
}

/* Every constraint on the volume chipsets is a range of one key (the table's). */
bool volchip_params_check(const volchip_params *p, char *err, size_t errlen)
{
    return sim_model_check(&volchip_model, p, err, errlen);
}

static uint64_t ceil_div(uint64_t a, uint64_t b)
{
    return a / b + (a % b != 0);
}

/* The running job's voxels done by t, spread evenly over its datapath time: a
** window's rate then never exceeds the chipsets' peak however it cuts a block. */
static double voxels_by(const vc_set *c, sim_time t)
{
    if (!c->running)
        return 0;
    if (t >= c->compute_end || c->compute_end <= c->job_start)
        return (double)c->cur.voxels;
    if (t <= c->job_start)
        return 0;
    return (double)c->cur.voxels * (double)(t - c->job_start) / (double)(c->compute_end - c->job_start);
}

double volchip_peak_voxels_per_s(const volchip_params *p, uint64_t block_voxels)
{
    uint64_t cyc = ceil_div(block_voxels, p->voxels_per_clock) + (p->setup_overlap ? 0 : p->setup_cycles);
    return cyc ? (double)block_voxels * (double)p->clock_hz / (double)cyc : 0;
}

volchip *volchip_create(sim_kernel *k, const volchip_params *p, texchip *tex,
                        raster_array *r, const volchip_hooks *hooks, char *err, size_t errlen)
{
    if (!volchip_params_check(p, err, errlen))
        return NULL;
    volchip *v = calloc(1, sizeof *v);
    if (!v || !(v->set = calloc((size_t)p->chipsets, sizeof *v->set))) {
        free(v);
        sim_errf(err, errlen, "volchip: out of memory");
        return NULL;
    }
    v->k = k;
    v->p = *p;
    v->tex = tex;
    v->r = r;
    if (hooks)
        v->h = *hooks;
    sim_clock_init(&v->clk, "volchip", p->clock_hz);
    for (uint64_t i = 0; i < p->chipsets; i++) {
        char name[32];
        snprintf(name, sizeof name, "volchip%llu", (unsigned long long)i);
        sim_comp_init(&v->set[i].comp, name, "volume_chip", p->clock_hz);
    }
    return v;
}

void volchip_destroy(volchip *v)
{
    if (!v)
        return;
    for (uint64_t i = 0; i < v->p.chipsets; i++)
        free(v->set[i].q);
    free(v->set);
    free(v);
}

const volchip_params *volchip_get_params(const volchip *v)
{
    return &v->p;
}

void volchip_set_texchip(volchip *v, texchip *tex)
{
    v->tex = tex;
}

void volchip_set_hooks(volchip *v, const volchip_hooks *hooks)
{
    memset(&v->h, 0, sizeof v->h);
    if (hooks)
        v->h = *hooks;
}

/* Close the current state's interval at now and enter s (stall kind for STALLED). */
static void set_state(volchip *v, vc_set *c, sim_activity s, int kind)
{
    sim_time now = sim_now(v->k);
    sim_component *m = &c->comp;
    if (m->state == s && (s != SIM_STALLED || c->stall_kind == kind))
        return;
    sim_time dt = now > m->since ? now - m->since : 0;
    if (m->state == SIM_BUSY) {
        sim_time b = c->compute_end > m->since ? c->compute_end - m->since : 0;
        if (b > dt)
            b = dt;
        m->busy_ps += b;
        m->stalled_ps += dt - b;
        v->n.stall_texram_ps += dt - b;
    } else if (m->state == SIM_STALLED) {
        m->stalled_ps += dt;
        if (c->stall_kind == ST_DATA)
            v->n.stall_data_ps += dt;
        else if (c->stall_kind == ST_ORDER)
            v->n.stall_order_ps += dt;
        else
            v->n.stall_raster_ps += dt;
    }
    m->state = s;
    m->since = now;
    c->stall_kind = s == SIM_STALLED ? kind : ST_NONE;
}

bool volchip_assign(volchip *v, const volchip_job *j)
{
    vc_set *c = &v->set[v->rr];
    if (c->head == c->tail)
        c->head = c->tail = 0;
    if (c->tail == c->cap) {
        /* Compact only when at least half the queue is consumed: each job is then
        ** moved O(1) times on average (moving on every append was quadratic). */
        if (c->head > 0 && c->head >= c->cap / 2) {
            memmove(c->q, c->q + c->head, sizeof *c->q * (c->tail - c->head));
            c->tail -= c->head;
            c->head = 0;
        } else {
            size_t ncap = c->cap ? 2 * c->cap : 16;
            volchip_job *q = realloc(c->q, sizeof *q * ncap);
            if (!q)
                return false;
            c->q = q;
            c->cap = ncap;
        }
    }
    c->q[c->tail++] = *j;
    v->rr = (v->rr + 1) % v->p.chipsets;
    return true;
}

static void on_block_end(sim_kernel *k, void *ctx, uint64_t arg);

static void on_batch_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    volchip *v = ctx;
    if (v->batches)
        v->batches--;
    if (v->h.frags_done)
        v->h.frags_done(v->h.ctx, (void *)(uintptr_t)arg);
}

static void on_space(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k; (void)arg;
    volchip *v = ctx;
    v->wait_space = false;
    volchip_kick(v);
}

static void on_turn(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k; (void)arg;
    volchip *v = ctx;
    v->wait_turn = false;
    volchip_kick(v);
}

/* Offer a job's fragments to the rasterizers: 1 accepted (or nothing to send:
** done at once), 0 refused for room (a wake-up is registered), -1 refused for bad
** input (dropped, done at once). */
static int offer_batch(volchip *v, const volchip_job *j)
{
    uint64_t ref = (uint64_t)(uintptr_t)j->ref;
    if (!v->r || !j->frags) {
        if (v->h.frags_done)
            v->h.frags_done(v->h.ctx, j->ref);
        return 1;
    }
    if (raster_submit_ordered(v->r, j->ticket, RASTER_OP_BLEND_FRAG, j->frags, NULL,
                              on_batch_done, v, ref)) {
        v->batches++;
        return 1;
    }
    if (raster_error(v->r)[0]) {
        if (v->h.frags_done)
            v->h.frags_done(v->h.ctx, j->ref);
        return -1;
    }
    if (!v->wait_space) {
        v->wait_space = true;
        raster_on_space(v->r, on_space, v);
    }
    return 0;
}

static void start_job(volchip *v, size_t ci)
{
    vc_set *c = &v->set[ci];
    volchip_job *j = &c->q[c->head];
    sim_time now = sim_now(v->k);
    uint64_t cyc = ceil_div(j->voxels, v->p.voxels_per_clock);
    uint64_t sc = ceil_div(j->samples, v->p.samples_per_clock);
    if (sc > cyc)
        cyc = sc;
    if (j->compressed) {
        v->n.decoded_voxels += j->voxels;
        uint64_t dc = ceil_div(j->voxels, v->p.decode_voxels_per_clock);
        if (dc > cyc)
            cyc = dc;
    }
    if (v->p.fragment_path == VOLCHIP_PATH_ACCUMULATION) {
        v->n.accum_pixels += j->fragments;
        uint64_t ac = ceil_div(j->fragments, v->p.accum_pixels_per_clock);
        if (ac > cyc)
            cyc = ac;
    }
    /* Classification waits for the LUT memory when it is slower than the voxel pipes. */
    bool lut_bound = false;
    if (v->has_lut) {
        sim_time lut_ps = lutmem_lookup_ps(&v->lut, j->voxels);
        if (sim_clock_after(&v->clk, now, cyc) - now < lut_ps) {
            cyc = sim_clock_cycle_at(&v->clk, now + lut_ps - 1) + 1 - sim_clock_cycle_at(&v->clk, now);
            lut_bound = true;
        }
    }
    v->n.lut_bound_jobs += lut_bound;
    v->n.jobs_started++;
    bool back_to_back = c->has_run && c->last_end == now;
    if (!(v->p.setup_overlap && back_to_back)) {
        cyc += v->p.setup_cycles;
        v->n.setup_cycles += v->p.setup_cycles;
    }
    c->cur = *j;
    c->head++;
    c->running = true;
    c->job_start = now;
    c->credited = 0;
    c->compute_end = sim_clock_after(&v->clk, now, cyc);
    sim_time end = c->compute_end;
    if (v->tex && j->read_bytes) {
        sim_time re = texchip_read(v->tex, j->read_bytes);
        if (re > end)
            end = re;
    }
    set_state(v, c, SIM_BUSY, ST_NONE);
    v->n.busy_cycles += cyc;
    if (v->h.started)
        v->h.started(v->h.ctx, &c->cur);
    sim_schedule_at(v->k, end, 0, on_block_end, v, ci);
}

void volchip_set_lutmem(volchip *v, const lutmem_params *lp)
{
    v->has_lut = lp != NULL;
    if (lp)
        v->lut = *lp;
}

void volchip_kick(volchip *v)
{
    /* Round-robin grant: under rasterizer back-pressure every chipset gets its turn. */
    size_t first = v->grant;
    for (size_t i = 0; i < v->p.chipsets; i++) {
        size_t ci = (first + i) % v->p.chipsets;
        vc_set *c = &v->set[ci];
        if (c->running)
            continue;
        if (c->head == c->tail) {
            set_state(v, c, SIM_IDLE, ST_NONE);
            continue;
        }
        volchip_job *j = &c->q[c->head];
        if (v->h.ready && !v->h.ready(v->h.ctx, j)) {
            set_state(v, c, SIM_STALLED, ST_DATA);
            continue;
        }
        if (j->fragments > 0 && v->r && j->frags && !raster_turn(v->r, j->ticket)) {
            /* An earlier clear or triangle batch has not reached the rasterizers. */
            if (!v->wait_turn) {
                v->wait_turn = true;
                raster_on_turn(v->r, on_turn, v);
            }
            set_state(v, c, SIM_STALLED, ST_ORDER);
            continue;
        }
        if (j->fragments > 0) {
            int o = offer_batch(v, j);
            if (o == 0) {
                set_state(v, c, SIM_STALLED, ST_RASTER);
                continue;
            }
        }
        start_job(v, ci);
        v->grant = (ci + 1) % v->p.chipsets;
    }
}

static void on_block_end(sim_kernel *k, void *ctx, uint64_t arg)
{
    volchip *v = ctx;
    vc_set *c = &v->set[arg];
    c->running = false;
    c->last_end = sim_now(k);
    c->has_run = true;
    c->comp.work_items++;
    v->n.blocks++;
    v->n.voxels += c->cur.voxels;
    v->n.voxels_window += (double)c->cur.voxels - c->credited;
    c->credited = 0;
    v->n.samples += c->cur.samples;
    v->n.fragments += c->cur.fragments;
    /* Leave BUSY now (the next job may start at this very instant). */
    set_state(v, c, SIM_IDLE, ST_NONE);
    if (v->h.finished)
        v->h.finished(v->h.ctx, &c->cur);
    volchip_kick(v);
}

size_t volchip_pending(const volchip *v)
{
    size_t n = v->batches;
    for (size_t ci = 0; ci < v->p.chipsets; ci++)
        n += (v->set[ci].tail - v->set[ci].head) + (v->set[ci].running ? 1 : 0);
    return n;
}

volchip_counts volchip_get_counts(const volchip *v)
{
    return v->n;
}

bool volchip_component_at(const volchip *v, int i, sim_time end, sim_component *out)
{
    if (i < 0 || (uint64_t)i >= v->p.chipsets)
        return false;
    const vc_set *c = &v->set[i];
    *out = c->comp;
    sim_time dt = end > out->since ? end - out->since : 0;
    if (out->state == SIM_BUSY) {
        sim_time b = c->compute_end > out->since ? c->compute_end - out->since : 0;
        if (b > dt)
            b = dt;
        out->busy_ps += b;
        out->stalled_ps += dt - b;
    } else if (out->state == SIM_STALLED) {
        out->stalled_ps += dt;
    }
    out->since = end;
    return true;
}

double volchip_busy_frac_max(const volchip *v, sim_time end)
{
    double best = 0;
    if (end <= v->t0)
        return 0;
    for (uint64_t i = 0; i < v->p.chipsets; i++) {
        sim_component c;
        volchip_component_at(v, (int)i, end, &c);
        double f = (double)c.busy_ps / (double)(end - v->t0);
        if (f > best)
            best = f;
    }
    return best;
}

void volchip_report(const volchip *v, stats *s, sim_time end)
{
    sim_time span = end > v->t0 ? end - v->t0 : 0;
    double sum = 0, best = 0;
    for (uint64_t i = 0; i < v->p.chipsets; i++) {
        sim_component c;
        volchip_component_at(v, (int)i, end, &c);
        stats_component(s, "chips.", &c, span);
        double f = span ? (double)c.busy_ps / (double)span : 0;
        sum += f;
        if (f > best)
            best = f;
    }
    double per = span ? (double)span * (double)v->p.chipsets : 1;
    const volchip_counts *n = &v->n;
    double in_window = n->voxels_window;
    for (uint64_t i = 0; i < v->p.chipsets; i++)
        in_window += voxels_by(&v->set[i], end) - v->set[i].credited;
    stats_set_u64(s, "volchip.chipsets", v->p.chipsets, "count", "volume chipsets");
    stats_set_u64(s, "volchip.blocks", n->blocks, "blocks", "blocks processed");
    stats_set_u64(s, "volchip.voxels", n->voxels, "voxels", "voxels classified and shaded");
    stats_set_f64(s, "volchip.voxels_in_window", in_window, "voxels",
                  "voxels the chipsets worked through during the window, each block's spread over its "
                  "datapath time (the rate the window saw; volchip.voxels counts blocks finished)");
    stats_set_u64(s, "volchip.samples", n->samples, "samples", "samples interpolated");
    stats_set_u64(s, "volchip.fragments", n->fragments, "fragments",
                  "fragments sent to the rasterizers (accumulation path: final pixels)");
    stats_set_u64(s, "volchip.decoded_voxels", n->decoded_voxels, "voxels",
                  "voxels of compressed blocks decoded (blocks started in the window)");
    stats_set_u64(s, "volchip.setup_cycles", n->setup_cycles, "cycles",
                  "block set-up clocks charged, summed over chipsets (not hidden behind a previous block)");
    stats_set_u64(s, "volchip.accum_pixels", n->accum_pixels, "pixels",
                  "accumulation path: pixels read out of the accumulation buffer (blocks started)");
    stats_set_f64(s, "volchip.busy_frac_max", best, "fraction", "busy fraction of the busiest chipset");
    stats_set_f64(s, "volchip.busy_frac_mean", v->p.chipsets ? sum / (double)v->p.chipsets : 0,
                  "fraction", "mean busy fraction of the chipsets");
    stats_set_f64(s, "volchip.stall_data_frac", (double)n->stall_data_ps / per, "fraction",
                  "chipset time stalled waiting for neighbourhood data (cache misses), mean over chipsets");
    stats_set_f64(s, "volchip.stall_raster_frac", (double)n->stall_raster_ps / per, "fraction",
                  "chipset time stalled on rasterizer back-pressure, mean over chipsets");
    stats_set_f64(s, "volchip.stall_order_frac", (double)n->stall_order_ps / per, "fraction",
                  "chipset time stalled until earlier work in API order (a clear, triangles) reached "
                  "the rasterizers, mean over chipsets");
    stats_set_f64(s, "volchip.stall_texram_frac", (double)n->stall_texram_ps / per, "fraction",
                  "chipset time stalled on texture RAM read bandwidth, mean over chipsets");
    stats_set_f64(s, "volchip.lut_bound_frac", n->jobs_started ? (double)n->lut_bound_jobs / (double)n->jobs_started : 0,
                  "fraction", "blocks whose classification waited for the LUT memory (slower than the voxel pipes)");
}

void volchip_reset(volchip *v, sim_time now)
{
    for (uint64_t i = 0; i < v->p.chipsets; i++) {
        vc_set *c = &v->set[i];
        sim_component *m = &c->comp;
        /* Carry the current state into the new window. */
        if (m->state == SIM_BUSY && c->compute_end < now)
            c->compute_end = now;
        if (c->running)
            c->credited = voxels_by(c, now);
        m->busy_ps = m->stalled_ps = 0;
        m->work_items = 0;
        m->since = now;
    }
    memset(&v->n, 0, sizeof v->n);
    v->t0 = now;
}

/* ------------------------------------------------------------------ model */

static void volchip_model_reset(void *inst, sim_time now)
{
    volchip_reset(inst, now);
}

static void volchip_model_report(void *inst, stats *s, sim_time t0, sim_time end)
{
    (void)t0;   /* the chipsets keep their own window start */
    volchip_report(inst, s, end);
}

/* The busiest chipset; its cause is the classification-LUT memory when most
** blocks waited for it, else whichever of the voxel and sample pipes had more
** clocks of work. */
static void volchip_model_utilization(const void *inst, const stats *s, sim_util *out)
{
    const volchip *v = inst;
    out->busy = sim_model_stat(s, "volchip.busy_frac_max");
    /* Clocks of each pipe's work in the window (per chipset clock, summed). */
    double vox = sim_model_stat(s, "volchip.voxels") / (double)v->p.voxels_per_clock;
    double smp = sim_model_stat(s, "volchip.samples") / (double)v->p.samples_per_clock;
    double dec = sim_model_stat(s, "volchip.decoded_voxels") / (double)v->p.decode_voxels_per_clock;
    double acc = sim_model_stat(s, "volchip.accum_pixels") / (double)v->p.accum_pixels_per_clock;
    double set = sim_model_stat(s, "volchip.setup_cycles");
    const char *cause = smp > vox ? "sample interpolation" : "voxel classification and shading";
    double top = smp > vox ? smp : vox;
    if (dec > top) { top = dec; cause = "decoding compressed blocks"; }
    if (acc > top) { top = acc; cause = "accumulation-buffer read-out"; }
    if (set > top) { top = set; cause = "block set-up"; }
    if (sim_model_stat(s, "volchip.lut_bound_frac") > 0.5)
        cause = "classification-LUT memory lookups";
    snprintf(out->cause, sizeof out->cause, "volume chips (%s)", cause);
}

const sim_model volchip_model = {
    "volchip", &volchip_section, NULL,
    volchip_model_reset, volchip_model_report, volchip_model_utilization
};
