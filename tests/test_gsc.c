/*
** tests/test_gsc.c -- the GSC bus model: sustained rates out of overheads, the raw
** ceiling, arbitration, exact small-transfer costs, determinism, error paths.
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bus/gsc.h"
#include "sim/config.h"
#include "sim/stats.h"

#define EDGE_PS 12500ull        /* half a 40 MHz clock */
#define KiB 1024ull
#define MiB (1024ull * 1024ull)

/* ---- helpers ------------------------------------------------------------ */

typedef struct tenure_log {
    gsc_tenure *t;
    size_t      n, cap;
} tenure_log;

static void log_tenure(void *ctx, const gsc_tenure *t)
{
    tenure_log *l = ctx;
    if (l->n == l->cap) {
        l->cap = l->cap ? 2 * l->cap : 256;
        l->t = realloc(l->t, l->cap * sizeof *l->t);
        assert_non_null(l->t);
    }
    l->t[l->n++] = *t;
}

/* Completion times, indexed by the transfer's arg. */
static void on_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    sim_time *t = ctx;
    t[arg] = sim_now(k);
}

static gsc_params params_2x(void)
{
    gsc_params p;
    gsc_params_default(&p);
    return p;
}

static gsc_params params_1x(void)
{
    gsc_params p = params_2x();
    p.edges = 1;
    return p;
}

static double mbs(uint64_t bytes, sim_time ps)
{
    return (double)bytes * 1e6 / (double)ps;
}

static double stat(const stats *s, const char *name)
{
    double v = -1.0;
    assert_true(stats_get_f64(s, name, &v));
    return v;
}

/* One transfer on a fresh, idle bus submitted at t=0; returns its completion time. */
static sim_time run_one(const gsc_params *p, gsc_master m, gsc_dir d, uint64_t addr, uint64_t bytes)
{
    sim_kernel *k = sim_create();
    char err[256];
    gsc_bus *b = gsc_create(k, p, "bus", err, sizeof err);
    assert_non_null(b);
    sim_time done = 0;
    gsc_xfer x = { m, d, addr, bytes, on_done, &done, 0 };
    assert_true(gsc_submit(b, &x));
    sim_run(k, SIM_TIME_MAX);
    assert_false(gsc_busy(b));
    gsc_destroy(b);
    sim_destroy(k);
    return done;
}

/* A stream of `bytes` from master m; rate from the completion time. */
static double stream_mbs(const gsc_params *p, gsc_master m, gsc_dir d, uint64_t bytes)
{
    return mbs(bytes, run_one(p, m, d, 0, bytes));
}

/* Field-by-field through the table (the struct has padding). */
static void assert_params_equal(const gsc_params *a, const gsc_params *b)
{
    for (size_t i = 0; i < gsc_section.nparams; i++) {
        const cfg_param *q = &gsc_section.params[i];
        size_t n = q->type == CFG_ENUM ? sizeof(int) : sizeof(uint64_t);
        if (memcmp((const char *)a + q->offset, (const char *)b + q->offset, n))
            fail_msg("bus.%s differs", q->key);
    }
}

static void noop(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k; (void)ctx; (void)arg;
}

/* ---- parameters and errors ---------------------------------------------- */

/* The cost formula written out with plain division, for sizes that are powers
** of two and sizes that are not (the model divides by shifts when it can). */
static uint64_t ref_span(uint64_t a, uint64_t n, uint64_t u) { return (a + n - 1) / u - a / u + 1; }

static uint64_t ref_edges(const gsc_params *p, const gsc_xfer *x)
{
    uint64_t word = p->width_bits / 8, per_word = 2 / p->edges;
    uint64_t over = 2 * p->addr_cycles + 2 * p->turnaround_cycles + 2 * p->target_wait_cycles
                  + (p->edges == 2 ? p->ddr_preamble_edges : 0);
    uint64_t size, pages = 0;
    if (x->master == GSC_PIO) {
        size = x->dir == GSC_READ ? p->pio_read_bytes : p->pio_write_bytes;
        if (x->dir == GSC_READ)
            over += 2 * p->read_latency_cycles;
    } else {
        size = p->dma_burst_bytes;
        pages = ref_span(x->addr, x->bytes, p->page_bytes);
    }
    return ref_span(x->addr, x->bytes, size) * over + ref_span(x->addr, x->bytes, word) * per_word
         + pages * 2 * p->dma_page_cycles;
}

static void test_edges_any_sizes(void **state)
{
    (void)state;
    gsc_params odd = params_2x();
    odd.width_bits = 24;                /* 3-byte words */
    odd.dma_burst_bytes = 48;
    odd.page_bytes = 4800;
    odd.dma_tenure_bytes = 960;
    odd.pio_write_bytes = 12;
    odd.pio_read_bytes = 3;
    odd.pio_tenure_bytes = 1200;
    gsc_params odd1 = odd;
    odd1.edges = 1;
    const gsc_params *ps[3] = { &odd, &odd1, NULL };
    gsc_params def = params_2x();
    ps[2] = &def;
    uint64_t x = 88172645463325252ull, checked = 0;
    for (int k = 0; k < 3; k++) {
        assert_true(gsc_params_check(ps[k], NULL, 0));
        for (int i = 0; i < 20000; i++, checked++) {
            x ^= x << 13; x ^= x >> 7; x ^= x << 17;
            gsc_xfer t = { (gsc_master)(x % 3), (gsc_dir)((x >> 8) % 2), (x >> 16) % 100000,
                           1 + (x >> 40) % 20000, NULL, NULL, 0 };
            assert_int_equal(gsc_xfer_edges(ps[k], &t), ref_edges(ps[k], &t));
        }
    }
    printf("  transfer edges equal the plain-division formula for %llu transfers, 3- and 4-byte"
           " words, 48/64-byte bursts, 4800/4096-byte pages (expected: all)\n", (unsigned long long)checked);
}

static void test_defaults(void **state)
{
    (void)state;
    gsc_params p = params_2x();
    char err[256] = "";
    assert_true(gsc_params_check(&p, err, sizeof err));
    assert_int_equal(p.clock_hz, 40000000);
    assert_int_equal(p.width_bits, 32);
    assert_int_equal(p.edges, 2);
    assert_int_equal(p.dma_burst_bytes, 64);
    assert_int_equal(p.page_bytes, 4096);
    assert_int_equal(p.dma_page_cycles, 8);
    assert_int_equal(p.arb_policy, GSC_ARB_PRIORITY);
    printf("raw GSC-2X: %.1f MB/s (expected 320.0), GSC-1X: %.1f MB/s (expected 160.0)\n",
           gsc_raw_mb_per_s(&p), gsc_raw_mb_per_s(&(gsc_params){ .clock_hz = 40000000,
           .width_bits = 32, .edges = 1 }));
    assert_true(fabs(gsc_raw_mb_per_s(&p) - 320.0) < 1e-9);
    /* Every key documents its meaning and its source, and has a sane default. */
    assert_string_equal(gsc_section.name, "bus");
    assert_int_equal(gsc_section.struct_size, sizeof(gsc_params));
    for (size_t i = 0; i < gsc_section.nparams; i++) {
        const cfg_param *q = &gsc_section.params[i];
        assert_non_null(q->doc);
        assert_true(strlen(q->doc) > 20);
        assert_true(q->def >= q->min && q->def <= q->max);
        assert_true(q->offset + (q->type == CFG_ENUM ? sizeof(int) : sizeof(uint64_t))
                    <= sizeof(gsc_params));
    }
    assert_string_equal(gsc_master_name(GSC_PIO), "pio");
    assert_string_equal(gsc_master_name(GSC_DMA), "dma");
    assert_string_equal(gsc_master_name(GSC_BOARD), "board");
    assert_string_equal(gsc_master_name((gsc_master)7), "?");
}

static void expect_bad(gsc_params p, const char *needle)
{
    char err[256] = "";
    assert_false(gsc_params_check(&p, err, sizeof err));
    if (!strstr(err, needle))
        fail_msg("message \"%s\" does not name \"%s\"", err, needle);
    /* The analytic functions refuse bad parameters rather than divide by zero. */
    assert_int_equal(gsc_transfer_ps(&p, GSC_DMA, 64), 0);
    sim_kernel *k = sim_create();
    assert_null(gsc_create(k, &p, "bus", err, sizeof err));
    assert_non_null(strstr(err, needle));
    sim_destroy(k);
}

static void test_param_errors(void **state)
{
    (void)state;
    gsc_params p;
    p = params_2x(); p.edges = 3;                expect_bad(p, "bus.edges");
    p = params_2x(); p.edges = 0;                expect_bad(p, "bus.edges");
    p = params_2x(); p.clock_hz = 0;             expect_bad(p, "bus.clock");
    p = params_2x(); p.width_bits = 12;          expect_bad(p, "bus.width");
    p = params_2x(); p.dma_burst_bytes = 0;      expect_bad(p, "bus.dma_burst_bytes");
    p = params_2x(); p.dma_burst_bytes = 66;     expect_bad(p, "bus.dma_burst_bytes");
    p = params_2x(); p.page_bytes = 4000;        expect_bad(p, "bus.page_bytes");
    p = params_2x(); p.dma_tenure_bytes = 100;   expect_bad(p, "bus.dma_tenure_bytes");
    p = params_2x(); p.pio_write_bytes = 6;      expect_bad(p, "bus.pio_write_bytes");
    p = params_2x(); p.pio_read_bytes = 2;       expect_bad(p, "bus.pio_read_bytes");
    p = params_2x(); p.pio_tenure_bytes = 24;    expect_bad(p, "bus.pio_tenure_bytes");
    /* A wider bus makes the default sizes odd: the message names the width too,
    ** the key that was set. */
    p = params_2x(); p.width_bits = 256;         expect_bad(p, "bus.width = 256 bits (32 B)");
    p = params_2x(); p.width_bits = 256;         expect_bad(p, "bus.pio_write_bytes = 16");
    p = params_2x(); p.arb_policy = 2;           expect_bad(p, "bus.arb_policy");
    p = params_2x(); p.arb_policy = -1;          expect_bad(p, "bus.arb_policy");
    p = params_2x(); p.arb_cycles = 1000;        expect_bad(p, "bus.arb_cycles");
    char err[64];
    assert_false(gsc_params_check(NULL, err, sizeof err));
    assert_non_null(strstr(err, "no parameters"));
    assert_false(gsc_params_check(&(gsc_params){ 0 }, NULL, 0));   /* no buffer: no crash */
}

static void test_create_errors(void **state)
{
    (void)state;
    gsc_params p = params_2x();
    char err[256];
    sim_kernel *k = sim_create();
    assert_null(gsc_create(NULL, &p, "bus", err, sizeof err));
    assert_non_null(strstr(err, "no kernel"));
    assert_null(gsc_create(k, NULL, "bus", err, sizeof err));
    assert_non_null(strstr(err, "no parameters"));
    assert_null(gsc_create(k, &p, "", err, sizeof err));
    assert_non_null(strstr(err, "name"));
    char longname[80];
    memset(longname, 'x', sizeof longname - 1);
    longname[sizeof longname - 1] = '\0';
    assert_null(gsc_create(k, &p, longname, err, sizeof err));
    assert_non_null(strstr(err, "47"));
    gsc_bus *b = gsc_create(k, &p, NULL, err, sizeof err);     /* NULL name: "bus" */
    assert_non_null(b);
    assert_string_equal(gsc_component(b)->name, "bus");
    gsc_destroy(b);
    gsc_destroy(NULL);
    sim_destroy(k);
}

static void test_submit_errors(void **state)
{
    (void)state;
    gsc_params p = params_2x();
    char err[256];
    sim_kernel *k = sim_create();
    gsc_bus *b = gsc_create(k, &p, "gsc0", err, sizeof err);
    assert_non_null(b);
    struct { gsc_xfer x; const char *needle; } bad[] = {
        { { (gsc_master)3, GSC_WRITE, 0, 64, NULL, NULL, 0 }, "unknown master 3" },
        { { (gsc_master)-1, GSC_WRITE, 0, 64, NULL, NULL, 0 }, "unknown master -1" },
        { { GSC_PIO, (gsc_dir)2, 0, 64, NULL, NULL, 0 }, "unknown direction 2" },
        { { GSC_DMA, GSC_WRITE, 0, 0, NULL, NULL, 0 }, "0 bytes from master dma" },
        { { GSC_BOARD, GSC_WRITE, 0, GSC_MAX_BYTES + 1, NULL, NULL, 0 }, "exceeds" },
        { { GSC_DMA, GSC_WRITE, UINT64_MAX - 10, 64, NULL, NULL, 0 }, "wraps" },
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_false(gsc_submit(b, &bad[i].x));
        if (!strstr(gsc_error(b), bad[i].needle) || !strstr(gsc_error(b), "gsc0"))
            fail_msg("error \"%s\" lacks \"%s\"", gsc_error(b), bad[i].needle);
        assert_int_equal(gsc_xfer_edges(&p, &bad[i].x), 0);
    }
    assert_false(gsc_submit(b, NULL));
    assert_non_null(strstr(gsc_error(b), "without a transfer"));
    assert_false(gsc_submit(NULL, &bad[0].x));
    assert_string_equal(gsc_error(NULL), "no bus");
    assert_int_equal(gsc_xfer_edges(&p, NULL), 0);
    assert_false(gsc_transfer(b, GSC_DMA, 0, NULL, NULL, 0));
    /* Nothing was queued and nothing runs. */
    for (int m = 0; m < GSC_NMASTERS; m++)
        assert_int_equal(gsc_queued(b, (gsc_master)m), 0);
    assert_int_equal(gsc_queued(b, (gsc_master)9), 0);
    assert_int_equal(sim_pending(k), 0);
    /* The largest legal transfer is accepted and its cost does not overflow. */
    gsc_xfer big = { GSC_DMA, GSC_WRITE, 0, GSC_MAX_BYTES, NULL, NULL, 0 };
    assert_true(gsc_xfer_ps(&p, &big) > 0);
    assert_true(gsc_xfer_ps(&p, &big) < SIM_TIME_MAX);
    gsc_params slow = p;
    slow.clock_hz = 1000000;
    slow.dma_burst_bytes = 4;
    slow.target_wait_cycles = 1024;
    slow.page_bytes = 4;
    slow.dma_page_cycles = 65536;
    slow.dma_tenure_bytes = 4;
    assert_int_equal(gsc_xfer_ps(&slow, &big), SIM_TIME_MAX);   /* saturates */
    gsc_destroy(b);
    sim_destroy(k);
}

/* ---- rates ---------------------------------------------------------------- */

static void test_dma_stream_2x(void **state)
{
    (void)state;
    gsc_params p = params_2x();
    uint64_t bytes = 16 * MiB;
    sim_kernel *k = sim_create();
    gsc_bus *b = gsc_create(k, &p, "bus", NULL, 0);
    sim_time done = 0;
    assert_true(gsc_transfer(b, GSC_DMA, bytes, on_done, &done, 0));
    assert_int_equal(gsc_queued(b, GSC_DMA), 1);
    sim_run(k, SIM_TIME_MAX);
    double r = mbs(bytes, done);
    printf("GSC-2X DMA 16 MiB: %.2f MB/s (expected 240.94, paper ~240), %llu events for %llu pages\n",
           r, (unsigned long long)sim_events_run(k), (unsigned long long)(bytes / 4096));
    /* 680 clocks per page, exactly. */
    assert_int_equal(done, (bytes / 4096) * 1360 * EDGE_PS);
    assert_true(fabs(r - 240.0) <= 5.0);
    assert_int_equal(done, gsc_transfer_ps(&p, GSC_DMA, bytes));
    /* One event per tenure (plus the first arbitration and the completion). */
    assert_true(sim_events_run(k) <= bytes / 4096 + 3);
    stats *s = stats_create();
    gsc_report(b, s, done);
    printf("report: mb_per_s %.2f, utilization %.3f, saturated %.3f, burst %.2f (published peak 256),"
           " peak %.1f\n", stat(s, "bus.mb_per_s"), stat(s, "bus.utilization"),
           stat(s, "bus.saturated_fraction"), stat(s, "bus.burst_mb_per_s"), stat(s, "bus.peak_mb_per_s"));
    assert_true(fabs(stat(s, "bus.mb_per_s") - r) < 1e-9);
    assert_true(fabs(stat(s, "bus.bytes") - (double)bytes) < 0.5);
    assert_true(fabs(stat(s, "bus.bytes_dma") - (double)bytes) < 0.5);
    assert_true(stat(s, "bus.bytes_pio") == 0.0);
    assert_true(stat(s, "bus.transactions") == (double)(bytes / 64));
    assert_true(stat(s, "bus.transfers_dma") == 1.0);
    assert_true(stat(s, "bus.tenures") == (double)(bytes / 4096));
    assert_true(fabs(stat(s, "bus.utilization") - 1.0) < 1e-12);
    assert_true(stat(s, "bus.saturated_fraction") == 0.0);
    assert_true(fabs(stat(s, "bus.peak_mb_per_s") - 320.0) < 1e-9);
    assert_true(fabs(stat(s, "bus.burst_mb_per_s") - 64.0 / 0.2625) < 1e-6);
    assert_true(stat(s, "bus.burst_mb_per_s") < 256.0);
    stats_destroy(s);
    gsc_destroy(b);
    sim_destroy(k);
}

static void test_pio_vs_dma_2x(void **state)
{
    (void)state;
    gsc_params p = params_2x();
    double dma = stream_mbs(&p, GSC_DMA, GSC_WRITE, 1 * MiB);
    double pio = stream_mbs(&p, GSC_PIO, GSC_WRITE, 1 * MiB);
    double rd = stream_mbs(&p, GSC_PIO, GSC_READ, 64 * KiB);
    double brd = stream_mbs(&p, GSC_BOARD, GSC_WRITE, 1 * MiB);
    printf("GSC-2X: DMA %.2f MB/s, PIO write %.2f MB/s (expected 142.22), PIO read %.2f MB/s"
           " (expected 17.78), board %.2f MB/s (as DMA)\n", dma, pio, rd, brd);
    assert_true(pio < dma);
    assert_true(rd < pio);
    assert_true(fabs(pio - 16.0 / 0.1125) < 1e-6);
    assert_true(fabs(rd - 4.0 / 0.225) < 1e-6);
    assert_true(fabs(brd - dma) < 1e-9);
}

static void test_gsc1x(void **state)
{
    (void)state;
    gsc_params p = params_1x();
    double dma = stream_mbs(&p, GSC_DMA, GSC_WRITE, 16 * MiB);
    double pio = stream_mbs(&p, GSC_PIO, GSC_WRITE, 4 * MiB);
    printf("GSC-1X: DMA %.2f MB/s (expected 141.24, published 142), PIO write %.2f MB/s"
           " (expected 106.67, published 106)\n", dma, pio);
    assert_true(fabs(dma - 142.0) / 142.0 <= 0.02);
    assert_true(fabs(pio - 106.0) / 106.0 <= 0.02);
    assert_true(fabs(dma - 4096.0 / 29.0) < 1e-6);     /* 1160 clocks = 29 us per page */
    assert_true(fabs(pio - 16.0 / 0.15) < 1e-6);       /* 6 clocks = 150 ns per 16 B */
    assert_true(fabs(gsc_raw_mb_per_s(&p) - 160.0) < 1e-9);
}

/* ---- the raw ceiling --------------------------------------------------------- */

/* Bytes of the logged tenures inside [w0, w1), each spread evenly over its data time. */
static double window_bytes(const tenure_log *l, sim_time w0, sim_time w1)
{
    double sum = 0;
    for (size_t i = 0; i < l->n; i++) {
        const gsc_tenure *t = &l->t[i];
        sim_time a = t->data_start > w0 ? t->data_start : w0;
        sim_time e = t->end < w1 ? t->end : w1;
        if (e > a)
            sum += (double)t->bytes * (double)(e - a) / (double)(t->end - t->data_start);
    }
    return sum;
}

static void submit_at(sim_kernel *k, void *ctx, uint64_t arg);

typedef struct scenario {
    gsc_bus  *b;
    gsc_xfer  x[64];
    sim_time  done[64];
    sim_time  submitted[64];
    size_t    n;
} scenario;

static void submit_at(sim_kernel *k, void *ctx, uint64_t arg)
{
    scenario *sc = ctx;
    sc->submitted[arg] = sim_now(k);
    assert_true(gsc_submit(sc->b, &sc->x[arg]));
}

/* A mixed workload: DMA streams, board read-back, PIO writes and reads at odd times. */
static void mixed_scenario(scenario *sc, sim_kernel *k, tenure_log *log, int policy)
{
    gsc_params p = params_2x();
    p.arb_policy = policy;
    sc->b = gsc_create(k, &p, "bus", NULL, 0);
    assert_non_null(sc->b);
    gsc_set_observer(sc->b, log_tenure, log);
    sc->n = 0;
    for (int i = 0; i < 40; i++) {
        gsc_master m = (gsc_master)(i % 3);
        uint64_t bytes = m == GSC_PIO ? 16u * (uint64_t)(1 + i % 7) : 1000u + 3000u * (uint64_t)i;
        gsc_dir d = (m == GSC_PIO && i % 2) ? GSC_READ : GSC_WRITE;
        gsc_xfer x = { m, d, 4096u * (uint64_t)i + 32u * (uint64_t)(i % 5), bytes, on_done, sc->done,
                       (uint64_t)i };
        sc->x[i] = x;
        sim_schedule_at(k, 1000u * (uint64_t)i * (uint64_t)(i % 4) + 777u, 0, submit_at, sc, (uint64_t)i);
        sc->n++;
    }
    sim_run(k, SIM_TIME_MAX);
}

static void test_raw_ceiling(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    tenure_log log = { 0 };
    scenario sc;
    mixed_scenario(&sc, k, &log, GSC_ARB_PRIORITY);
    /* Also one long stream at the end, after everything else. */
    gsc_params p = params_2x();
    double raw = gsc_raw_mb_per_s(&p);
    double worst_tenure = 0, worst_window = 0, worst_xfer = 0;
    for (size_t i = 0; i < log.n; i++) {
        const gsc_tenure *t = &log.t[i];
        assert_true(t->end > t->start);
        assert_int_equal(t->end - t->start, t->edges * EDGE_PS);
        double r = mbs(t->bytes, t->end - t->data_start);
        if (r > worst_tenure)
            worst_tenure = r;
        if (i > 0)      /* tenures never overlap */
            assert_true(t->start >= log.t[i - 1].end);
    }
    static const sim_time widths[] = { 250000, 1000000, 10000000, 100000000 };
    for (size_t w = 0; w < 4; w++)
        for (size_t i = 0; i < log.n; i++) {
            double r = window_bytes(&log, log.t[i].data_start, log.t[i].data_start + widths[w])
                     * 1e6 / (double)widths[w];
            if (r > worst_window)
                worst_window = r;
        }
    for (size_t i = 0; i < sc.n; i++) {
        assert_true(sc.done[i] > sc.submitted[i]);
        double r = mbs(sc.x[i].bytes, sc.done[i] - sc.submitted[i]);
        if (r > worst_xfer)
            worst_xfer = r;
    }
    stats *s = stats_create();
    gsc_report(sc.b, s, sim_now(k));
    printf("fastest: tenure %.2f, window %.2f, transfer %.2f, report %.2f MB/s (raw ceiling %.1f)\n",
           worst_tenure, worst_window, worst_xfer, stat(s, "bus.max_tenure_mb_per_s"), raw);
    assert_true(worst_tenure <= raw);
    assert_true(worst_window <= raw);
    assert_true(worst_xfer <= raw);
    assert_true(stat(s, "bus.max_tenure_mb_per_s") <= raw);
    assert_true(stat(s, "bus.max_tenure_mb_per_s") > 200.0);
    stats_destroy(s);
    free(log.t);
    gsc_destroy(sc.b);
    sim_destroy(k);
}

/* ---- small transfers: exact costs ---------------------------------------------- */

static void check_cost(const gsc_params *p, gsc_master m, gsc_dir d, uint64_t addr, uint64_t bytes,
                       uint64_t expect_edges, const char *what)
{
    sim_time t = run_one(p, m, d, addr, bytes);
    gsc_xfer x = { m, d, addr, bytes, NULL, NULL, 0 };
    printf("  %-34s %8.1f ns (expected %8.1f, %llu half clocks)\n", what, (double)t / 1e3,
           (double)(expect_edges * EDGE_PS) / 1e3, (unsigned long long)expect_edges);
    assert_int_equal(t, expect_edges * EDGE_PS);
    assert_int_equal(gsc_xfer_edges(p, &x), expect_edges);
    assert_int_equal(gsc_xfer_ps(p, &x), expect_edges * EDGE_PS);
}

static void test_small_transfers(void **state)
{
    (void)state;
    gsc_params p = params_2x();
    /* 2X burst of w words: 2 (address) + w + 1 (preamble) + 2 (turnaround) edges; page 16. */
    printf("GSC-2X costs:\n");
    check_cost(&p, GSC_DMA, GSC_WRITE, 0, 1, 2 + 1 + 1 + 2 + 16, "DMA 1 B");
    check_cost(&p, GSC_DMA, GSC_WRITE, 0, 63, 21 + 16, "DMA 63 B");
    check_cost(&p, GSC_DMA, GSC_WRITE, 0, 64, 21 + 16, "DMA 64 B");
    check_cost(&p, GSC_DMA, GSC_WRITE, 0, 65, 21 + 6 + 16, "DMA 65 B");
    check_cost(&p, GSC_DMA, GSC_WRITE, 0, 4096, 64 * 21 + 16, "DMA 4096 B (one page)");
    check_cost(&p, GSC_DMA, GSC_WRITE, 0, 4096 + 64, 65 * 21 + 2 * 16, "DMA 4160 B (page-crossing)");
    check_cost(&p, GSC_DMA, GSC_WRITE, 4032, 128, 2 * 21 + 2 * 16, "DMA 128 B at 4032 (crossing)");
    check_cost(&p, GSC_DMA, GSC_WRITE, 32, 64, 2 * 13 + 16, "DMA 64 B at 32 (two bursts)");
    check_cost(&p, GSC_DMA, GSC_WRITE, 2, 4, 2 + 2 + 1 + 2 + 16, "DMA 4 B at 2 (two words)");
    check_cost(&p, GSC_DMA, GSC_WRITE, 32, 4096, 65 * 5 + 1024 + 2 * 16, "DMA 4096 B at 32 (2 tenures)");
    check_cost(&p, GSC_BOARD, GSC_READ, 0, 64, 21 + 16, "board 64 B");
    check_cost(&p, GSC_PIO, GSC_WRITE, 0, 1, 2 + 1 + 1 + 2, "PIO write 1 B");
    check_cost(&p, GSC_PIO, GSC_WRITE, 0, 16, 2 + 4 + 1 + 2, "PIO write 16 B");
    check_cost(&p, GSC_PIO, GSC_WRITE, 0, 17, 9 + 6, "PIO write 17 B");
    check_cost(&p, GSC_PIO, GSC_WRITE, 0, 8192, 512 * 9, "PIO write 8 KiB (2 tenures)");
    check_cost(&p, GSC_PIO, GSC_READ, 0, 4, 2 + 1 + 1 + 2 + 12, "PIO read 4 B");
    check_cost(&p, GSC_PIO, GSC_READ, 0, 64, 16 * 18, "PIO read 64 B");
    gsc_params q = params_1x();
    printf("GSC-1X costs:\n");
    check_cost(&q, GSC_DMA, GSC_WRITE, 0, 1, 2 + 2 + 2 + 16, "DMA 1 B");
    check_cost(&q, GSC_DMA, GSC_WRITE, 0, 64, 2 + 32 + 2 + 16, "DMA 64 B");
    check_cost(&q, GSC_DMA, GSC_WRITE, 0, 4096, 64 * 36 + 16, "DMA 4096 B");
    check_cost(&q, GSC_PIO, GSC_WRITE, 0, 16, 2 + 8 + 2, "PIO write 16 B");
    /* Wait states are charged per transaction. */
    gsc_params w = params_2x();
    w.target_wait_cycles = 3;
    check_cost(&w, GSC_DMA, GSC_WRITE, 0, 128, 2 * (21 + 6) + 16, "2X DMA 128 B, 3 wait states");
    /* A request that arrives between edges starts at the next edge. */
    sim_kernel *k = sim_create();
    gsc_bus *b = gsc_create(k, &p, "bus", NULL, 0);
    sim_time done = 0;
    sim_schedule_at(k, 1000, 0, noop, NULL, 0);        /* advances time off the edge grid */
    sim_run(k, SIM_TIME_MAX);
    assert_true(gsc_transfer(b, GSC_PIO, 16, on_done, &done, 0));
    sim_run(k, SIM_TIME_MAX);
    assert_int_equal(done, EDGE_PS + 9 * EDGE_PS);
    gsc_destroy(b);
    sim_destroy(k);
}

/* ---- arbitration ---------------------------------------------------------------- */

typedef struct pio_ticker {
    gsc_bus  *b;
    sim_time  submitted[256], done[256];
    uint64_t  n, max;
    sim_time  period;
} pio_ticker;

static void pio_tick(sim_kernel *k, void *ctx, uint64_t arg)
{
    pio_ticker *t = ctx;
    (void)arg;
    t->submitted[t->n] = sim_now(k);
    assert_true(gsc_transfer(t->b, GSC_PIO, 16, on_done, t->done, t->n));
    if (++t->n < t->max)
        sim_schedule(k, t->period, 0, pio_tick, t, 0);
}

static void interleave(int policy)
{
    gsc_params p = params_2x();
    p.arb_policy = policy;
    sim_kernel *k = sim_create();
    gsc_bus *b = gsc_create(k, &p, "bus", NULL, 0);
    tenure_log log = { 0 };
    gsc_set_observer(b, log_tenure, &log);
    sim_time dma_done = 0;
    assert_true(gsc_transfer(b, GSC_DMA, 4 * MiB, on_done, &dma_done, 0));
    pio_ticker t = { .b = b, .max = 200, .period = 20000000 };   /* a store every 20 us */
    sim_schedule(k, 500000, 0, pio_tick, &t, 0);
    sim_run(k, SIM_TIME_MAX);
    sim_time tenure = 1360 * EDGE_PS + 2 * EDGE_PS;                /* a DMA page and a handover */
    sim_time worst = 0;
    for (uint64_t i = 0; i < t.n; i++) {
        assert_true(t.done[i] > t.submitted[i]);
        sim_time wait = t.done[i] - t.submitted[i] - (2 + 9) * EDGE_PS;   /* minus its own tenure */
        if (wait > worst)
            worst = wait;
    }
    /* The PIO tenures really sit between DMA tenures. */
    size_t between = 0;
    for (size_t i = 1; i + 1 < log.n; i++)
        if (log.t[i].master == GSC_PIO && log.t[i - 1].master == GSC_DMA && log.t[i + 1].master == GSC_DMA)
            between++;
    stats *s = stats_create();
    gsc_report(b, s, sim_now(k));
    printf("%s: %llu PIO stores during a 4 MiB DMA: worst wait %.2f us (bound: one tenure %.2f us),"
           " %zu between DMA tenures, DMA %.2f MB/s, saturated %.3f\n",
           policy ? "round_robin" : "priority", (unsigned long long)t.n, (double)worst / 1e6,
           (double)tenure / 1e6, between, mbs(4 * MiB, dma_done), stat(s, "bus.saturated_fraction"));
    assert_true(worst <= tenure);
    assert_true(between >= 150);
    assert_true(stat(s, "bus.wait_max_ns_pio") * 1e3 <= (double)tenure);
    assert_true(stat(s, "bus.transfers_pio") == 200.0);
    assert_true(stat(s, "bus.arb_changes") >= 2.0 * (double)between);
    /* Each store delays the DMA by two handovers and its own 4.5 clocks, exactly. */
    assert_int_equal(dma_done, gsc_transfer_ps(&p, GSC_DMA, 4 * MiB) + 200 * (2 + 9 + 2) * EDGE_PS);
    stats_destroy(s);
    free(log.t);
    gsc_destroy(b);
    sim_destroy(k);
}

static void test_interleave_priority(void **state) { (void)state; interleave(GSC_ARB_PRIORITY); }
static void test_interleave_round_robin(void **state) { (void)state; interleave(GSC_ARB_ROUND_ROBIN); }

/* Three masters, 16 KiB each (4 tenures), all queued at t=0 in the order DMA, BOARD, PIO. */
static void order_of_grants(int policy, gsc_master *order, size_t *n, sim_time *end)
{
    gsc_params p = params_2x();
    p.arb_policy = policy;
    sim_kernel *k = sim_create();
    gsc_bus *b = gsc_create(k, &p, "bus", NULL, 0);
    tenure_log log = { 0 };
    gsc_set_observer(b, log_tenure, &log);
    assert_true(gsc_transfer(b, GSC_DMA, 16 * KiB, NULL, NULL, 0));
    assert_true(gsc_transfer(b, GSC_BOARD, 16 * KiB, NULL, NULL, 0));
    assert_true(gsc_transfer(b, GSC_PIO, 16 * KiB, NULL, NULL, 0));
    sim_run(k, SIM_TIME_MAX);
    *n = log.n;
    for (size_t i = 0; i < log.n && i < 32; i++)
        order[i] = log.t[i].master;
    *end = sim_now(k);
    free(log.t);
    gsc_destroy(b);
    sim_destroy(k);
}

static void test_policies(void **state)
{
    (void)state;
    gsc_master o[32];
    size_t n;
    sim_time end;
    char line[64];
    order_of_grants(GSC_ARB_PRIORITY, o, &n, &end);
    assert_int_equal(n, 12);
    for (size_t i = 0; i < n; i++)
        line[i] = "PDB"[o[i]];
    line[n] = '\0';
    printf("priority grants:    %s (expected PPPPBBBBDDDD)\n", line);
    assert_string_equal(line, "PPPPBBBBDDDD");
    /* Exactly two handovers: the whole run is the sum of the parts plus 2 arbitration clocks. */
    gsc_params p = params_2x();
    assert_int_equal(end, gsc_transfer_ps(&p, GSC_PIO, 16 * KiB) + 2 * gsc_transfer_ps(&p, GSC_DMA, 16 * KiB)
                          + 2 * 2 * EDGE_PS);
    order_of_grants(GSC_ARB_ROUND_ROBIN, o, &n, &end);
    assert_int_equal(n, 12);
    for (size_t i = 0; i < n; i++)
        line[i] = "PDB"[o[i]];
    line[n] = '\0';
    printf("round-robin grants: %s (expected PDBPDBPDBPDB)\n", line);
    assert_string_equal(line, "PDBPDBPDBPDB");
    assert_int_equal(end, gsc_transfer_ps(&p, GSC_PIO, 16 * KiB) + 2 * gsc_transfer_ps(&p, GSC_DMA, 16 * KiB)
                          + 11 * 2 * EDGE_PS);
}

static double saturation(int policy, gsc_master a, gsc_master b2, uint64_t bytes, sim_time *end)
{
    gsc_params p = params_2x();
    p.arb_policy = policy;
    sim_kernel *k = sim_create();
    gsc_bus *b = gsc_create(k, &p, "bus", NULL, 0);
    sim_time done[2] = { 0, 0 };
    assert_true(gsc_transfer(b, a, bytes, on_done, done, 0));
    if ((int)b2 >= 0)
        assert_true(gsc_transfer(b, b2, bytes, on_done, done, 1));
    sim_run(k, SIM_TIME_MAX);
    *end = done[0] > done[1] ? done[0] : done[1];
    stats *s = stats_create();
    gsc_report(b, s, *end);
    double f = stat(s, "bus.saturated_fraction");
    stats_destroy(s);
    gsc_destroy(b);
    sim_destroy(k);
    return f;
}

static void test_saturation(void **state)
{
    (void)state;
    sim_time end;
    double two = saturation(GSC_ARB_ROUND_ROBIN, GSC_DMA, GSC_BOARD, 4 * MiB, &end);
    double one = saturation(GSC_ARB_ROUND_ROBIN, GSC_DMA, (gsc_master)-1, 4 * MiB, &end);
    double prio = saturation(GSC_ARB_PRIORITY, GSC_DMA, GSC_PIO, 1 * MiB, &end);
    gsc_params p = params_2x();
    double pio_share = (double)gsc_transfer_ps(&p, GSC_PIO, 1 * MiB) / (double)end;
    printf("saturated fraction: two streams %.4f (expected ~1), one stream %.4f (expected 0),"
           " PIO over DMA by priority %.4f (expected %.4f: the PIO phase)\n", two, one, prio, pio_share);
    assert_true(two > 0.99 && two <= 1.0);
    assert_true(one == 0.0);
    assert_true(fabs(prio - pio_share) < 0.01);
}

/* ---- accounting ------------------------------------------------------------------ */

static void test_report_window(void **state)
{
    (void)state;
    gsc_params p = params_2x();
    sim_kernel *k = sim_create();
    gsc_bus *b = gsc_create(k, &p, "gsc", NULL, 0);
    sim_time done = 0;
    assert_true(gsc_transfer(b, GSC_DMA, 64 * KiB, on_done, &done, 0));
    sim_time page = 1360 * EDGE_PS;
    /* Mid-tenure: only finished tenures count; the component is busy throughout. */
    sim_run(k, 2 * page + page / 2);
    assert_true(gsc_busy(b));
    stats *s = stats_create();
    gsc_report(b, s, 2 * page + page / 2);
    assert_true(stat(s, "gsc.bytes") == 2.0 * 4096);
    assert_true(fabs(stat(s, "gsc.utilization") - 1.0) < 1e-12);
    /* Exactly at a tenure's end, before its event has run, the tenure counts. */
    gsc_report(b, s, 3 * page);
    assert_true(stat(s, "gsc.bytes") == 3.0 * 4096);
    /* A new window from here: rates refer to it alone. */
    gsc_reset_stats(b, 2 * page + page / 2);
    sim_run(k, SIM_TIME_MAX);
    assert_int_equal(done, 16 * page);
    sim_time idle_end = done + 16 * page;          /* then as long again idle */
    gsc_report(b, s, idle_end);
    double window = (double)(idle_end - (2 * page + page / 2));
    printf("window after reset: %.0f bytes (expected %d), utilization %.4f (expected %.4f)\n",
           stat(s, "gsc.bytes"), 14 * 4096, stat(s, "gsc.utilization"), (13.5 * (double)page) / window);
    assert_true(stat(s, "gsc.bytes") == 14.0 * 4096);
    assert_true(fabs(stat(s, "gsc.utilization") - 13.5 * (double)page / window) < 1e-9);
    assert_true(fabs(stat(s, "gsc.mb_per_s") - 14.0 * 4096 * 1e6 / window) < 1e-9);
    assert_true(fabs(stat(s, "gsc.busy_frac") - stat(s, "gsc.utilization")) < 1e-12);
    assert_true(stat(s, "gsc.work_items") == 14.0 * 64);
    /* A report never changes the bus: asking twice gives the same. */
    stats *s2 = stats_create();
    gsc_report(b, s2, idle_end);
    assert_true(stat(s, "gsc.utilization") == stat(s2, "gsc.utilization"));
    /* A report for an instant before the window yields zeros, not garbage. */
    gsc_report(b, s, page);
    assert_true(stat(s, "gsc.mb_per_s") == 0.0 && stat(s, "gsc.utilization") == 0.0);
    stats_destroy(s2);
    stats_destroy(s);
    gsc_destroy(b);
    sim_destroy(k);
}

static void test_destroy_pending(void **state)
{
    (void)state;
    gsc_params p = params_2x();
    sim_kernel *k = sim_create();
    gsc_bus *b = gsc_create(k, &p, "bus", NULL, 0);
    sim_time done = 0;
    for (int i = 0; i < 100; i++)       /* grows the queue past its first allocation */
        assert_true(gsc_transfer(b, GSC_BOARD, 100, on_done, &done, 0));
    assert_int_equal(gsc_queued(b, GSC_BOARD), 100);
    assert_int_equal(sim_pending(k), 1);
    gsc_destroy(b);
    assert_int_equal(sim_pending(k), 0);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 0);
    assert_int_equal(done, 0);
    sim_destroy(k);
}

/* ---- determinism -------------------------------------------------------------------- */

static char *run_to_text(int policy, tenure_log *log, size_t *len)
{
    sim_kernel *k = sim_create();
    scenario sc;
    mixed_scenario(&sc, k, log, policy);
    stats *s = stats_create();
    gsc_report(sc.b, s, sim_now(k));
    char *buf = NULL;
    FILE *f = open_memstream(&buf, len);
    assert_non_null(f);
    stats_write_csv(s, f);
    for (size_t i = 0; i < sc.n; i++)
        fprintf(f, "done %zu %llu\n", i, (unsigned long long)sc.done[i]);
    fclose(f);
    stats_destroy(s);
    gsc_destroy(sc.b);
    sim_destroy(k);
    return buf;
}

static void test_determinism(void **state)
{
    (void)state;
    for (int policy = 0; policy < 2; policy++) {
        tenure_log l1 = { 0 }, l2 = { 0 };
        size_t n1, n2;
        char *a = run_to_text(policy, &l1, &n1);
        char *b = run_to_text(policy, &l2, &n2);
        printf("determinism (%s): %zu tenures, %zu bytes of stats, identical: %s\n",
               policy ? "round_robin" : "priority", l1.n, n1,
               n1 == n2 && !memcmp(a, b, n1) ? "yes" : "no");
        assert_int_equal(n1, n2);
        assert_memory_equal(a, b, n1);
        assert_int_equal(l1.n, l2.n);
        for (size_t i = 0; i < l1.n; i++) {
            assert_int_equal(l1.t[i].start, l2.t[i].start);
            assert_int_equal(l1.t[i].end, l2.t[i].end);
            assert_int_equal(l1.t[i].master, l2.t[i].master);
            assert_int_equal(l1.t[i].bytes, l2.t[i].bytes);
        }
        free(a);
        free(b);
        free(l1.t);
        free(l2.t);
    }
}

/* ---- machine descriptions -------------------------------------------------------------- */

/* The [bus] section of an INI file as text (other sections belong to other models). */
static char *bus_section_of(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        fail_msg("cannot open %s (run the tests from the repository root)", path);
    char *out = calloc(1, 1 << 16), line[512];
    size_t n = 0;
    bool in = false;
    assert_non_null(out);
    while (fgets(line, sizeof line, f)) {
        const char *s = line + strspn(line, " \t");
        if (*s == '[')
            in = strncmp(s, "[bus]", 5) == 0;
        if (in) {
            size_t l = strlen(line);
            assert_true(n + l < (1 << 16));
            memcpy(out + n, line, l);
            n += l;
        }
    }
    fclose(f);
    assert_true(n > 0);
    return out;
}

static void test_config_files(void **state)
{
    (void)state;
    const cfg_section *secs[] = { &gsc_section };
    cfg *c = cfg_create(secs, 1);
    assert_non_null(c);
    char err[512] = "";
    /* The registry's defaults are the table's defaults. */
    gsc_params d, q = params_2x();
    assert_true(cfg_fill(c, "bus", &d));
    assert_params_equal(&d, &q);
    char *vis = bus_section_of("sim/configs/vis48xp.ini");
    if (!cfg_load_string(c, vis, "sim/configs/vis48xp.ini", err, sizeof err))
        fail_msg("%s", err);
    gsc_params v;
    memset(&v, 0xff, sizeof v);
    assert_true(cfg_fill(c, "bus", &v));
    assert_params_equal(&v, &q);                /* the file states the defaults */
    assert_string_not_equal(cfg_origin(c, "bus", "edges"), "default");
    char *one = bus_section_of("sim/configs/gsc1x.ini");
    if (!cfg_load_string(c, one, "sim/configs/gsc1x.ini", err, sizeof err))
        fail_msg("%s", err);
    gsc_params x;
    assert_true(cfg_fill(c, "bus", &x));
    gsc_params e = params_1x();
    assert_params_equal(&x, &e);
    double dma = mbs(16 * MiB, gsc_transfer_ps(&x, GSC_DMA, 16 * MiB));
    double pio = mbs(16 * MiB, gsc_transfer_ps(&x, GSC_PIO, 16 * MiB));
    printf("gsc1x.ini: DMA %.2f MB/s (published 142), PIO %.2f MB/s (published 106)\n", dma, pio);
    assert_true(fabs(dma - 142.0) / 142.0 <= 0.02 && fabs(pio - 106.0) / 106.0 <= 0.02);
    /* The effective configuration dumps to INI (docs as comments) and reloads to the same. */
    char *dump = NULL;
    size_t dlen = 0;
    FILE *f = open_memstream(&dump, &dlen);
    assert_non_null(f);
    cfg_dump_ini(c, f);
    fclose(f);
    cfg *c2 = cfg_create(secs, 1);
    if (!cfg_load_string(c2, dump, "dump", err, sizeof err))
        fail_msg("%s", err);
    gsc_params y;
    assert_true(cfg_fill(c2, "bus", &y));
    assert_params_equal(&x, &y);
    cfg_destroy(c2);
    free(dump);
    /* A bad value is reported with its key, and leaves the configuration unchanged. */
    assert_false(cfg_set(c, "bus.edges=3", "--set", err, sizeof err));
    assert_non_null(strstr(err, "edges"));
    assert_false(cfg_load_string(c, "[bus]\nclock = 40 furlongs\n", "bad.ini", err, sizeof err));
    assert_non_null(strstr(err, "bad.ini"));
    assert_true(cfg_fill(c, "bus", &x));
    assert_int_equal(x.edges, 1);
    /* A value the table accepts but the bus refuses (cross-field) is caught by gsc_create. */
    assert_true(cfg_set(c, "bus.page_bytes=4000", "--set", err, sizeof err));
    assert_true(cfg_fill(c, "bus", &x));
    sim_kernel *k = sim_create();
    assert_null(gsc_create(k, &x, "bus", err, sizeof err));
    assert_non_null(strstr(err, "bus.page_bytes = 4000"));
    sim_destroy(k);
    free(vis);
    free(one);
    cfg_destroy(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_edges_any_sizes),
        cmocka_unit_test(test_param_errors),
        cmocka_unit_test(test_create_errors),
        cmocka_unit_test(test_submit_errors),
        cmocka_unit_test(test_dma_stream_2x),
        cmocka_unit_test(test_pio_vs_dma_2x),
        cmocka_unit_test(test_gsc1x),
        cmocka_unit_test(test_raw_ceiling),
        cmocka_unit_test(test_small_transfers),
        cmocka_unit_test(test_interleave_priority),
        cmocka_unit_test(test_interleave_round_robin),
        cmocka_unit_test(test_policies),
        cmocka_unit_test(test_saturation),
        cmocka_unit_test(test_report_window),
        cmocka_unit_test(test_destroy_pending),
        cmocka_unit_test(test_determinism),
        cmocka_unit_test(test_config_files),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
