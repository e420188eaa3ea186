/*
** tests/test_rasterizer.c -- the rasterizer chips' timing model: throughput per
** operation, interleave balance, back-pressure and wake-up, imbalance, errors.
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "chips/rasterizer.h"
#include "sim/clock.h"
#include "sim/stats.h"

#define PS_PER_CYCLE 20000ull       /* 50 MHz */

typedef struct fixture {
    sim_kernel   *k;
    raster_array *r;
    raster_params p;
} fixture;

static int setup(void **state)
{
    static fixture f;
    char err[200];
    memset(&f, 0, sizeof f);
    f.k = sim_create();
    raster_params_default(&f.p);
    f.r = raster_create(f.k, &f.p, err, sizeof err);
    if (!f.k || !f.r)
        return -1;
    *state = &f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    raster_destroy(f->r);
    sim_destroy(f->k);
    return 0;
}

/* Completion recorder. */
typedef struct rec {
    int      n;
    sim_time t[64];
    uint64_t arg[64];
} rec;

static void on_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    rec *r = ctx;
    if (r->n < 64) {
        r->t[r->n] = sim_now(k);
        r->arg[r->n] = arg;
    }
    r->n++;
}

static void fill(uint32_t *c, int n, uint32_t v)
{
    for (int i = 0; i < n; i++)
        c[i] = v;
}

static void test_defaults(void **state)
{
    fixture *f = *state;
    assert_int_equal(raster_nchips(f->r), 10);
    assert_int_equal(f->p.clock_hz, 50000000);
    assert_int_equal(f->p.pixel_cycles, 1);
    assert_int_equal(f->p.frag_cycles, 1);
    assert_int_equal(f->p.y_step, 3);
    assert_true(raster_section.nparams >= 8);
    for (size_t i = 0; i < raster_section.nparams; i++) {
        assert_non_null(raster_section.params[i].doc);
        assert_true(strlen(raster_section.params[i].doc) > 10);
    }
}

static void test_bad_params(void **state)
{
    fixture *f = *state;
    char err[200] = "";
    raster_params p = f->p;
    p.chips = 0;
    assert_false(raster_params_check(&p, err, sizeof err));
    assert_non_null(strstr(err, "raster.chips"));
    p = f->p;
    p.queue_depth = 0;
    assert_null(raster_create(f->k, &p, err, sizeof err));
    assert_non_null(strstr(err, "raster.queue_depth"));
    p = f->p;
    p.chips = RASTER_MAX_CHIPS + 1;
    assert_null(raster_create(f->k, &p, err, sizeof err));
    assert_non_null(strstr(err, "raster.chips"));
    assert_null(raster_create(NULL, &f->p, err, sizeof err));
    assert_non_null(strstr(err, "kernel"));
    assert_false(raster_params_check(NULL, err, sizeof err));
}

static void test_interleave(void **state)
{
    fixture *f = *state;
    assert_int_equal(raster_chip_of(f->r, 0, 0), 0);
    assert_int_equal(raster_chip_of(f->r, 7, 0), 7);
    assert_int_equal(raster_chip_of(f->r, 0, 1), 3);
    assert_int_equal(raster_chip_of(f->r, 9, 1), 2);
    assert_int_equal(raster_chip_of(f->r, -1, 0), 9);
    assert_int_equal(raster_chip_of(f->r, 0, -1), 7);
    /* Any 10 consecutive pixels of a row, or of a column, hit all 10 chips. */
    int seen_row = 0, seen_col = 0;
    for (int i = 0; i < 10; i++) {
        seen_row |= 1 << raster_chip_of(f->r, 123 + i, 45);
        seen_col |= 1 << raster_chip_of(f->r, 67, 89 + i);
    }
    assert_int_equal(seen_row, 0x3ff);
    assert_int_equal(seen_col, 0x3ff);
}

/* raster_chip_of's multiply-shift remainder against the plain definition, for
** every chip count, several interleave steps and coordinates of both signs. */
static void test_interleave_exact(void **state)
{
    fixture *f = *state;
    static const int64_t ys[] = { 0, 1, 3, 7, 63, 1023 };
    static const int coord[] = { 0, 1, 2, 9, 10, 255, 4095, 65535, 1 << 20, 2147483647, -1, -10, -4096,
                                 -2147483647 - 1 };
    uint64_t checked = 0;
    for (int n = 1; n <= RASTER_MAX_CHIPS; n++)
        for (size_t s = 0; s < sizeof ys / sizeof ys[0]; s++) {
            raster_params p = f->p;
            char err[200];
            p.chips = (uint64_t)n;
            p.y_step = (uint64_t)ys[s];
            raster_array *r = raster_create(f->k, &p, err, sizeof err);
            assert_non_null(r);
            for (size_t i = 0; i < sizeof coord / sizeof coord[0]; i++)
                for (size_t j = 0; j < sizeof coord / sizeof coord[0]; j++) {
                    int x = coord[i], y = coord[j];
                    int64_t v = ((int64_t)x + ys[s] * (int64_t)y) % n;
                    assert_int_equal(raster_chip_of(r, x, y), (int)(v < 0 ? v + n : v));
                    checked++;
                }
            for (int y = 0; y < 20; y++)
                for (int x = 0; x < 200; x++, checked++)
                    assert_int_equal(raster_chip_of(r, x, y), (int)(((int64_t)x + ys[s] * y) % n));
            raster_destroy(r);
        }
    printf("    chip_of equals (x + y_step y) mod chips at %llu points (expected: all)\n",
           (unsigned long long)checked);
}

static void test_count_rect(void **state)
{
    fixture *f = *state;
    uint32_t c[RASTER_MAX_CHIPS] = { 0 };
    assert_int_equal(raster_count_rect(f->r, 0, 0, 1280, 1024, c), 1280 * 1024);
    for (int i = 0; i < 10; i++)
        assert_int_equal(c[i], 1280 * 1024 / 10);
    /* An odd rectangle: the counts add up, each within one row-worth of the mean. */
    memset(c, 0, sizeof c);
    uint64_t tot = raster_count_rect(f->r, 3, 5, 1277, 1021, c), sum = 0;
    assert_int_equal(tot, 1277ull * 1021);
    uint32_t mn = UINT32_MAX, mx = 0;
    for (int i = 0; i < 10; i++) {
        sum += c[i];
        mn = c[i] < mn ? c[i] : mn;
        mx = c[i] > mx ? c[i] : mx;
    }
    assert_int_equal(sum, tot);
    assert_true(mx - mn <= 1021 / 10 + 2);
    printf("  clear 1277x1021: per-chip min %u max %u (mean %.1f)\n", mn, mx, (double)tot / 10);
    /* Brute force agrees on a small rectangle. */
    uint32_t b[RASTER_MAX_CHIPS] = { 0 };
    memset(c, 0, sizeof c);
    raster_count_rect(f->r, -7, 11, 23, 17, c);
    for (int y = 11; y < 28; y++)
        for (int x = -7; x < 16; x++)
            b[raster_chip_of(f->r, x, y)]++;
    assert_memory_equal(b, c, sizeof b);
    assert_int_equal(raster_count_rect(f->r, 0, 0, 0, 10, c), 0);
    assert_int_equal(raster_count_rect(f->r, 0, 0, 10, -1, c), 0);
    assert_int_equal(raster_count_rect(f->r, 0, 0, 10, 10, NULL), 100);
}

/* One batch per op: exact completion time. */
static void test_op_costs(void **state)
{
    fixture *f = *state;
    uint32_t c[RASTER_MAX_CHIPS], pr[RASTER_MAX_CHIPS];
    rec d = { 0 };
    fill(c, 10, 1000);
    assert_true(raster_submit(f->r, RASTER_OP_PIXEL, c, on_done, &d, 1));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 1);
    assert_int_equal(d.t[0], 1000 * PS_PER_CYCLE);
    assert_int_equal(d.arg[0], 1);

    sim_time t0 = sim_now(f->k);
    assert_true(raster_submit(f->r, RASTER_OP_BLEND_FRAG, c, on_done, &d, 2));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.t[1] - t0, 1000 * f->p.frag_cycles * PS_PER_CYCLE);

    t0 = sim_now(f->k);
    fill(c, 10, 8000);
    assert_true(raster_submit(f->r, RASTER_OP_CLEAR, c, on_done, &d, 3));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.t[2] - t0, 8000 / f->p.clear_pixels_per_cycle * PS_PER_CYCLE);

    /* Set-ups: 100 triangles on every chip, 5 pixels each. */
    t0 = sim_now(f->k);
    fill(c, 10, 500);
    fill(pr, 10, 100);
    assert_true(raster_submit_prims(f->r, RASTER_OP_PIXEL, c, pr, on_done, &d, 4));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.t[3] - t0, (500 + 100 * f->p.setup_cycles) * PS_PER_CYCLE);

    /* Nothing to do: done at once. */
    t0 = sim_now(f->k);
    fill(c, 10, 0);
    assert_true(raster_submit(f->r, RASTER_OP_PIXEL, c, on_done, &d, 5));
    assert_int_equal(raster_outstanding(f->r), 1);
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 5);
    assert_int_equal(d.t[4], t0);
    assert_int_equal(raster_outstanding(f->r), 0);
}

/* A producer that keeps the array full through back-pressure. */
typedef struct producer {
    raster_array *r;
    raster_op     op;
    uint32_t      counts[RASTER_MAX_CHIPS];
    int           left, refused, wakes, done;
    sim_time      last;
} producer;

static void prod_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)arg;
    producer *p = ctx;
    p->done++;
    p->last = sim_now(k);
}

static void prod_run(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k;
    (void)arg;
    producer *p = ctx;
    p->wakes++;
    while (p->left > 0) {
        if (!raster_submit(p->r, p->op, p->counts, prod_done, p, 0)) {
            assert_string_equal(raster_error(p->r), "");
            p->refused++;
            assert_true(raster_on_space(p->r, prod_run, p));
            return;
        }
        p->left--;
    }
}

static void test_throughput(void **state)
{
    fixture *f = *state;
    const raster_op ops[3] = { RASTER_OP_PIXEL, RASTER_OP_BLEND_FRAG, RASTER_OP_CLEAR };
    const char *names[3] = { "Gouraud z-buffered pixels", "blended volume fragments", "cleared pixels" };
    const double per_cycle[3] = { 1.0 / (double)f->p.pixel_cycles, 1.0 / (double)f->p.frag_cycles,
                                  (double)f->p.clear_pixels_per_cycle };
    for (int o = 0; o < 3; o++) {
        producer p;
        memset(&p, 0, sizeof p);
        p.r = f->r;
        p.op = ops[o];
        p.left = 200;
        fill(p.counts, 10, 4096);
        sim_time t0 = sim_now(f->k);
        prod_run(f->k, &p, 0);
        sim_run(f->k, SIM_TIME_MAX);
        assert_int_equal(p.done, 200);
        assert_true(p.refused > 0);         /* back-pressure was exercised */
        double secs = (double)(p.last - t0) / 1e12;
        double rate = 200.0 * 4096 * 10 / secs;
        double expect = 10 * 50e6 * per_cycle[o];
        printf("  %-26s measured %.1f M/s, expected %.1f M/s (10 chips x 50 MHz)\n",
               names[o], rate / 1e6, expect / 1e6);
        assert_true(rate > expect * 0.999 && rate < expect * 1.001);
    }
}

static void test_full_screen_clear_balance(void **state)
{
    fixture *f = *state;
    uint32_t c[RASTER_MAX_CHIPS] = { 0 };
    rec d = { 0 };
    raster_count_rect(f->r, 0, 0, 1280, 1024, c);
    assert_true(raster_submit(f->r, RASTER_OP_CLEAR, c, on_done, &d, 0));
    sim_run(f->k, SIM_TIME_MAX);
    sim_time end = sim_now(f->k);
    assert_int_equal(end, 131072 / 8 * PS_PER_CYCLE);
    stats *s = stats_create();
    raster_report(f->r, s, end);
    double imb = 0, bmin = 1;
    assert_true(stats_get_f64(s, "raster.imbalance", &imb));
    printf("  full-screen clear: imbalance %.4f (expected 1.0000), %.1f us\n", imb, end / 1e6);
    assert_true(imb > 0.9999 && imb < 1.0001);
    for (int i = 0; i < 10; i++) {
        char key[64];
        double b;
        snprintf(key, sizeof key, "chips.raster%d.busy_frac", i);
        assert_true(stats_get_f64(s, key, &b));
        bmin = b < bmin ? b : bmin;
    }
    assert_true(bmin > 0.9999);
    double cl = 0;
    assert_true(stats_get_f64(s, "raster.clear_pixels", &cl));
    assert_true(cl == 1280.0 * 1024);
    stats_destroy(s);
}

static void test_back_pressure(void **state)
{
    fixture *f = *state;
    uint32_t c[RASTER_MAX_CHIPS] = { 0 };
    rec d = { 0 }, w = { 0 };
    c[0] = 100;
    for (uint64_t i = 0; i < f->p.queue_depth; i++)
        assert_true(raster_submit(f->r, RASTER_OP_PIXEL, c, on_done, &d, i));
    assert_int_equal(raster_queued(f->r, 0), f->p.queue_depth);
    assert_false(raster_submit(f->r, RASTER_OP_PIXEL, c, on_done, &d, 99));
    assert_string_equal(raster_error(f->r), "");
    /* Another chip still has room: a batch that only touches it is accepted. */
    uint32_t c1[RASTER_MAX_CHIPS] = { 0 };
    c1[1] = 10;
    assert_true(raster_submit(f->r, RASTER_OP_PIXEL, c1, on_done, &d, 50));
    assert_true(raster_on_space(f->r, on_done, &w));
    assert_true(raster_on_space(f->r, on_done, &w));    /* deduplicated */
    sim_run(f->k, 100 * PS_PER_CYCLE);
    assert_int_equal(w.n, 1);
    assert_int_equal(w.t[0], 100 * PS_PER_CYCLE);       /* first batch on chip 0 done */
    assert_int_equal(raster_queued(f->r, 0), f->p.queue_depth - 1);
    assert_true(raster_submit(f->r, RASTER_OP_PIXEL, c, on_done, &d, 5));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, (int)f->p.queue_depth + 2);
    assert_int_equal(sim_now(f->k), (f->p.queue_depth + 1) * 100 * PS_PER_CYCLE);
    stats *s = stats_create();
    raster_report(f->r, s, sim_now(f->k));
    double refused = 0;
    assert_true(stats_get_f64(s, "raster.refused", &refused));
    assert_true(refused == 1);
    stats_destroy(s);
    /* Nothing full: on_space wakes at once. */
    sim_time t0 = sim_now(f->k);
    assert_true(raster_on_space(f->r, on_done, &w));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(w.n, 2);
    assert_int_equal(w.t[1], t0);
}

static void test_imbalance_one_chip(void **state)
{
    fixture *f = *state;
    uint32_t c[RASTER_MAX_CHIPS] = { 0 };
    rec d = { 0 };
    c[3] = 5000;
    assert_true(raster_submit(f->r, RASTER_OP_BLEND_FRAG, c, on_done, &d, 0));
    sim_run(f->k, SIM_TIME_MAX);
    sim_time end = sim_now(f->k);
    /* 10x slower than the balanced array: one chip does all the work. */
    assert_int_equal(end, 5000 * PS_PER_CYCLE);
    stats *s = stats_create();
    raster_report(f->r, s, end);
    double imb = 0, b3 = 0, b4 = 1, mean = 0;
    assert_true(stats_get_f64(s, "raster.imbalance", &imb));
    assert_true(stats_get_f64(s, "chips.raster3.busy_frac", &b3));
    assert_true(stats_get_f64(s, "chips.raster4.busy_frac", &b4));
    assert_true(stats_get_f64(s, "raster.busy_frac_mean", &mean));
    printf("  all work on one chip: imbalance %.2f (expected 10.00), busy %.2f / %.2f\n", imb, b3, b4);
    assert_true(imb > 9.999 && imb < 10.001);
    assert_true(b3 > 0.999 && b4 < 0.001);
    assert_true(mean > 0.099 && mean < 0.101);
    assert_int_equal(raster_chip_cycles(f->r, 3), 5000);
    assert_int_equal(raster_chip_cycles(f->r, 4), 0);
    assert_int_equal(raster_chip_cycles(f->r, 99), 0);
    stats_destroy(s);
}

/* Busy accounting mid-batch and across a reset. */
static void test_busy_accounting(void **state)
{
    fixture *f = *state;
    uint32_t c[RASTER_MAX_CHIPS] = { 0 };
    c[0] = 1000;
    assert_true(raster_submit(f->r, RASTER_OP_PIXEL, c, NULL, NULL, 0));
    sim_component comp;
    assert_true(raster_component_at(f->r, 0, 500 * PS_PER_CYCLE, &comp));
    assert_int_equal(comp.busy_ps, 500 * PS_PER_CYCLE);
    assert_true(raster_component_at(f->r, 1, 500 * PS_PER_CYCLE, &comp));
    assert_int_equal(comp.busy_ps, 0);
    assert_false(raster_component_at(f->r, 10, 0, &comp));
    assert_false(raster_component_at(f->r, -1, 0, &comp));
    assert_int_equal(raster_busy_until(f->r), 1000 * PS_PER_CYCLE);
    sim_run(f->k, SIM_TIME_MAX);
    raster_reset(f->r, sim_now(f->k));
    stats *s = stats_create();
    raster_report(f->r, s, sim_now(f->k) + 1000);
    double imb = 0, px = 1;
    assert_true(stats_get_f64(s, "raster.imbalance", &imb));
    assert_true(stats_get_f64(s, "raster.pixels", &px));
    assert_true(imb == 1.0 && px == 0);
    stats_destroy(s);
}

static void test_errors(void **state)
{
    fixture *f = *state;
    uint32_t c[RASTER_MAX_CHIPS] = { 0 };
    assert_false(raster_submit(f->r, (raster_op)7, c, NULL, NULL, 0));
    assert_non_null(strstr(raster_error(f->r), "unknown operation"));
    assert_false(raster_submit(f->r, RASTER_OP_PIXEL, NULL, NULL, NULL, 0));
    assert_non_null(strstr(raster_error(f->r), "NULL"));
    assert_false(raster_submit(NULL, RASTER_OP_PIXEL, c, NULL, NULL, 0));
    assert_false(raster_on_space(f->r, NULL, NULL));
    assert_false(raster_on_space(NULL, on_done, NULL));
    assert_int_equal(raster_queued(f->r, 42), 0);
    raster_destroy(NULL);
}

/* Destroy with work in flight: its completions never run. */
static void test_destroy_pending(void **state)
{
    fixture *f = *state;
    char err[100];
    raster_array *r = raster_create(f->k, &f->p, err, sizeof err);
    assert_non_null(r);
    uint32_t c[RASTER_MAX_CHIPS];
    rec d = { 0 }, w = { 0 };
    fill(c, 10, 10);
    for (uint64_t i = 0; i < f->p.queue_depth; i++)
        assert_true(raster_submit(r, RASTER_OP_PIXEL, c, on_done, &d, 0));
    assert_false(raster_submit(r, RASTER_OP_PIXEL, c, on_done, &d, 0));
    assert_true(raster_on_space(r, on_done, &w));
    raster_destroy(r);
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 0);
    assert_int_equal(w.n, 0);
}

/* Parameters come through the configuration registry. */
static void test_config(void **state)
{
    (void)state;
    const cfg_section *secs[1] = { &raster_section };
    cfg *c = cfg_create(secs, 1);
    char err[200];
    assert_non_null(c);
    assert_true(cfg_set(c, "raster.chips=5", "--set", err, sizeof err));
    assert_false(cfg_set(c, "raster.chips=0", "--set", err, sizeof err));
    raster_params p;
    assert_true(cfg_fill(c, "raster", &p));
    assert_int_equal(p.chips, 5);
    assert_int_equal(p.clock_hz, 50000000);
    assert_true(raster_params_check(&p, err, sizeof err));
    cfg_destroy(c);
}

/* In-order input: a later item's batch waits for the earlier item's last batch,
** a ticket closed ahead of its turn is skipped, ticket 0 bypasses the order, and a
** waiter is woken when the turn moves on. Thousands of tickets grow the ring. */
static int turn_wakes;
static void on_turn_cb(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k; (void)ctx; (void)arg;
    turn_wakes++;
}

static void test_ticket_order(void **state)
{
    fixture *f = *state;
    uint32_t counts[RASTER_MAX_CHIPS] = { 0 };
    for (int c = 0; c < raster_nchips(f->r); c++)
        counts[c] = 10;
    uint64_t a, b, c, d;
    assert_true(raster_ticket(f->r, &a));
    assert_true(raster_ticket(f->r, &b));
    assert_true(raster_ticket(f->r, &c));
    assert_true(raster_ticket(f->r, &d));
    assert_true(a > 0 && b == a + 1 && c == b + 1 && d == c + 1);
    assert_true(raster_turn(f->r, a));
    assert_false(raster_turn(f->r, b));
    rec r = { 0 };
    /* b (a clear, say) is refused while a (a volume draw) has batches to come. */
    assert_false(raster_submit_ordered(f->r, b, RASTER_OP_CLEAR, counts, NULL, on_done, &r, 2));
    assert_string_equal(raster_error(f->r), "");
    assert_true(raster_on_turn(f->r, on_turn_cb, NULL));
    assert_true(raster_on_turn(f->r, on_turn_cb, NULL));     /* once while pending */
    assert_true(raster_submit_ordered(f->r, a, RASTER_OP_BLEND_FRAG, counts, NULL, on_done, &r, 1));
    assert_true(raster_submit_ordered(f->r, 0, RASTER_OP_PIXEL, counts, NULL, on_done, &r, 9));
    /* c has nothing to rasterize: closed ahead of its turn. */
    raster_ticket_close(f->r, c);
    assert_false(raster_turn(f->r, c));
    raster_ticket_close(f->r, a);
    assert_true(raster_turn(f->r, b));
    sim_run(f->k, 0);               /* the wake-up is an event at now */
    assert_int_equal(turn_wakes, 1);
    assert_true(raster_submit_ordered(f->r, b, RASTER_OP_CLEAR, counts, NULL, on_done, &r, 2));
    raster_ticket_close(f->r, b);
    assert_true(raster_turn(f->r, d));      /* c was skipped */
    raster_ticket_close(f->r, b);           /* twice, and unknown tickets: ignored */
    raster_ticket_close(f->r, d + 100);
    assert_true(raster_turn(f->r, d));
    raster_ticket_close(f->r, d);
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(r.n, 3);
    /* The clear (arg 2) finishes after the draw's batch (arg 1) on every chip. */
    int ia = -1, ib = -1;
    for (int i = 0; i < r.n; i++) {
        if (r.arg[i] == 1) ia = i;
        if (r.arg[i] == 2) ib = i;
    }
    assert_true(ia >= 0 && ib >= 0 && r.t[ib] > r.t[ia]);
    stats *st = stats_create();
    raster_report(f->r, st, sim_now(f->k));
    uint64_t refused = 0;
    assert_true(stats_get_u64(st, "raster.refused_order", &refused));
    assert_int_equal(refused, 1);
    stats_destroy(st);
    /* Many open tickets at once, closed in reverse: the turn jumps to the end. */
    uint64_t t[5000];
    for (int i = 0; i < 5000; i++)
        assert_true(raster_ticket(f->r, &t[i]));
    for (int i = 4999; i >= 1; i--)
        raster_ticket_close(f->r, t[i]);
    assert_true(raster_turn(f->r, t[0]));
    raster_ticket_close(f->r, t[0]);
    uint64_t next;
    assert_true(raster_ticket(f->r, &next));
    assert_true(raster_turn(f->r, next));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_defaults, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_params, setup, teardown),
        cmocka_unit_test_setup_teardown(test_interleave, setup, teardown),
        cmocka_unit_test_setup_teardown(test_interleave_exact, setup, teardown),
        cmocka_unit_test_setup_teardown(test_count_rect, setup, teardown),
        cmocka_unit_test_setup_teardown(test_op_costs, setup, teardown),
        cmocka_unit_test_setup_teardown(test_throughput, setup, teardown),
        cmocka_unit_test_setup_teardown(test_full_screen_clear_balance, setup, teardown),
        cmocka_unit_test_setup_teardown(test_back_pressure, setup, teardown),
        cmocka_unit_test_setup_teardown(test_imbalance_one_chip, setup, teardown),
        cmocka_unit_test_setup_teardown(test_busy_accounting, setup, teardown),
        cmocka_unit_test_setup_teardown(test_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_destroy_pending, setup, teardown),
        cmocka_unit_test(test_config),
        cmocka_unit_test_setup_teardown(test_ticket_order, setup, teardown),
    };
    return cmocka_run_group_tests_name("rasterizer", tests, NULL, NULL);
}
