/*
** tests/test_link.c -- links: ordering, latency, bandwidth serialisation,
** back-pressure and wake-ups, capacity 1, time-full accounting, errors.
*/
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "sim/clock.h"
#include "sim/component.h"
#include "sim/link.h"

static sim_msg msg(uint32_t type, uint32_t bytes, uint64_t a)
{
    sim_msg m = { type, bytes, a, 0, NULL };
    return m;
}

static void noop(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k; (void)ctx; (void)arg;
}

/* Advance the kernel's clock to t with an empty event (run after anything
** else due at t, having the largest priority value). */
static void at(sim_kernel *k, sim_time t)
{
    sim_schedule_at(k, t, 100, noop, NULL, 0);
    sim_run(k, t);
}

static void test_order_and_latency(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    sim_link *l = sim_link_create(k, "a->b", 500, 8, 0);
    assert_non_null(l);
    assert_string_equal(sim_link_name(l), "a->b");
    for (uint64_t i = 0; i < 5; i++) {
        sim_msg m = msg(1, 4, i);
        assert_true(sim_link_push(l, &m));
    }
    assert_int_equal(sim_link_count(l), 5);
    assert_int_equal(sim_link_head_time(l), 500);
    sim_msg out;
    assert_false(sim_link_pop(l, &out));            /* in flight: not yet */
    at(k, 499);
    assert_false(sim_link_pop(l, &out));
    at(k, 500);
    for (uint64_t i = 0; i < 5; i++) {
        assert_true(sim_link_pop(l, &out));
        assert_int_equal(out.a, i);                 /* FIFO */
    }
    assert_false(sim_link_pop(l, &out));
    assert_int_equal(sim_link_head_time(l), SIM_TIME_MAX);
    assert_int_equal(sim_link_msgs(l), 5);
    assert_int_equal(sim_link_bytes(l), 20);
    sim_link_destroy(l);
    sim_destroy(k);
}

/* 240 MB/s: 64 bytes take ceil(64e12 / 240e6) = 266667 ps, one after another. */
static void test_bandwidth_serialises(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    sim_link *l = sim_link_create(k, "gsc", 1000, 16, 240000000);
    sim_msg m = msg(0, 64, 0);
    for (int i = 0; i < 3; i++) assert_true(sim_link_push(l, &m));
    assert_int_equal(sim_link_busy_until(l), 3 * 266667);
    sim_time arrive[3];
    sim_msg out;
    for (int i = 0; i < 3; i++) {
        arrive[i] = sim_link_head_time(l);
        at(k, arrive[i]);
        assert_true(sim_link_pop(l, &out));
    }
    printf("    arrivals %llu, %llu, %llu ps (expected 267667, 534334, 801001)\n",
           (unsigned long long)arrive[0], (unsigned long long)arrive[1],
           (unsigned long long)arrive[2]);
    assert_int_equal(arrive[0], 266667 + 1000);
    assert_int_equal(arrive[1], 2 * 266667 + 1000);
    assert_int_equal(arrive[2], 3 * 266667 + 1000);
    /* An idle link starts the next transfer at once, not at the old free time. */
    at(k, 5000000);
    assert_int_equal(sim_link_busy_until(l), 5000000);
    assert_true(sim_link_push(l, &m));
    assert_int_equal(sim_link_head_time(l), 5000000 + 266667 + 1000);
    /* Zero-byte messages cost no transfer time. */
    sim_link *z = sim_link_create(k, "z", 7, 4, 1000);
    sim_msg none = msg(0, 0, 0);
    assert_true(sim_link_push(z, &none));
    assert_int_equal(sim_link_head_time(z), 5000000 + 7);
    sim_link_destroy(z);
    sim_link_destroy(l);
    sim_destroy(k);
}

typedef struct wake_log {
    sim_link *l;
    int       arrivals, spaces;
    sim_time  arrive_at[8], space_at[8];
    uint64_t  popped[8];
    int       npopped;
    int       pop_in_arrive;
} wake_log;

static void on_arrive(sim_kernel *k, void *ctx, uint64_t arg)
{
    wake_log *w = ctx;
    assert_true((sim_link *)(uintptr_t)arg == w->l);
    if (w->arrivals < 8) w->arrive_at[w->arrivals] = sim_now(k);
    w->arrivals++;
    sim_msg m;
    if (w->pop_in_arrive && sim_link_pop(w->l, &m) && w->npopped < 8) w->popped[w->npopped++] = m.a;
}

static void on_space(sim_kernel *k, void *ctx, uint64_t arg)
{
    wake_log *w = ctx;
    assert_true((sim_link *)(uintptr_t)arg == w->l);
    if (w->spaces < 8) w->space_at[w->spaces] = sim_now(k);
    w->spaces++;
}

static void test_backpressure_and_wakeups(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    wake_log w = { 0 };
    sim_link *l = sim_link_create(k, "q", 100, 2, 0);
    w.l = l;
    sim_link_on_arrive(l, on_arrive, &w);
    sim_link_on_space(l, on_space, &w);
    sim_msg m1 = msg(0, 8, 1), m2 = msg(0, 8, 2), m3 = msg(0, 8, 3);
    assert_true(sim_link_push(l, &m1));
    assert_false(sim_link_full(l));
    assert_true(sim_link_push(l, &m2));
    assert_true(sim_link_full(l));
    assert_false(sim_link_push(l, &m3));            /* back-pressure */
    assert_int_equal(sim_link_count(l), 2);         /* nothing queued by the failure */
    assert_int_equal(sim_link_msgs(l), 2);
    sim_run(k, 100);                                /* both arrive at 100 */
    assert_int_equal(w.arrivals, 2);
    assert_int_equal(w.arrive_at[0], 100);
    assert_int_equal(w.spaces, 0);                  /* still full: no space yet */
    at(k, 400);
    assert_int_equal(sim_link_full_ps(l), 400);     /* full since t=0 */
    sim_msg out;
    assert_true(sim_link_pop(l, &out));
    assert_int_equal(out.a, 1);
    assert_int_equal(sim_link_full_ps(l), 400);     /* and no longer */
    sim_run(k, SIM_TIME_MAX);                       /* the wake-up is an event at now */
    assert_int_equal(w.spaces, 1);
    assert_int_equal(w.space_at[0], 400);
    assert_true(sim_link_push(l, &m3));             /* now it fits */
    assert_true(sim_link_full(l));
    at(k, 1000);
    assert_true(sim_link_pop(l, &out));
    assert_int_equal(out.a, 2);
    assert_int_equal(sim_link_full_ps(l), 1000);    /* 400 + 600 */
    sim_run(k, SIM_TIME_MAX);
    assert_int_equal(w.spaces, 1);                  /* no failed push since: no wake */
    printf("    full for %llu ps of 1000 (expected 1000); %d space wake-up (expected 1)\n",
           (unsigned long long)sim_link_full_ps(l), w.spaces);
    sim_link_destroy(l);
    sim_destroy(k);
}

/* A consumer that pops from its on_arrive handler, on a capacity-1 link. */
static void test_capacity_one(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    wake_log w = { 0 };
    w.pop_in_arrive = 1;
    sim_link *l = sim_link_create(k, "one", 50, 1, 0);
    w.l = l;
    sim_link_on_arrive(l, on_arrive, &w);
    sim_link_on_space(l, on_space, &w);
    sim_msg a = msg(0, 1, 10), b = msg(0, 1, 20);
    assert_true(sim_link_push(l, &a));
    assert_true(sim_link_full(l));
    assert_false(sim_link_push(l, &b));
    sim_run(k, SIM_TIME_MAX);                       /* arrive at 50, popped, space wake */
    assert_int_equal(w.npopped, 1);
    assert_int_equal(w.popped[0], 10);
    assert_int_equal(w.spaces, 1);
    assert_int_equal(w.space_at[0], 50);
    assert_int_equal(sim_link_full_ps(l), 50);
    assert_true(sim_link_push(l, &b));
    sim_run(k, SIM_TIME_MAX);
    assert_int_equal(w.npopped, 2);
    assert_int_equal(w.popped[1], 20);
    assert_int_equal(w.arrive_at[1], 100);
    sim_link_destroy(l);
    sim_destroy(k);
}

/* Popped at the arrival instant before its wake-up ran: that wake-up is dropped.
** Destroying a link withdraws its pending wake-ups. */
static void popper(sim_kernel *k, void *ctx, uint64_t arg)
{
    wake_log *w = ctx;
    (void)k; (void)arg;
    sim_msg m;
    if (sim_link_pop(w->l, &m)) w->popped[w->npopped++] = m.a;
}

static void test_wakeups_withdrawn(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    wake_log w = { 0 };
    sim_link *l = sim_link_create(k, "w", 10, 4, 0);
    w.l = l;
    sim_link_on_arrive(l, on_arrive, &w);
    sim_msg m = msg(0, 1, 42);
    assert_true(sim_link_push(l, &m));              /* wake-up at 10, priority 0 */
    sim_schedule_at(k, 10, -1, popper, &w, 0);      /* runs just before it */
    assert_int_equal(sim_pending(k), 2);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);  /* only the popper ran */
    assert_int_equal(w.npopped, 1);
    assert_int_equal(w.popped[0], 42);
    assert_int_equal(w.arrivals, 0);

    sim_link *l2 = sim_link_create(k, "w2", 10, 4, 0);
    sim_link_on_arrive(l2, on_arrive, &w);
    assert_true(sim_link_push(l2, &m));
    assert_true(sim_link_push(l2, &m));
    assert_int_equal(sim_pending(k), 2);
    sim_link_destroy(l2);
    assert_int_equal(sim_pending(k), 0);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 0);
    assert_int_equal(w.arrivals, 0);
    sim_link_destroy(l);
    sim_link_destroy(NULL);
    sim_destroy(k);
}

static void test_errors(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    assert_null(sim_link_create(k, "bad", 10, 0, 0));
    assert_non_null(strstr(sim_error(k), "sim_link_create(bad): capacity must be at least 1"));
    assert_null(sim_link_create(NULL, "nok", 10, 4, 0));
    sim_link *l = sim_link_create(k, NULL, 0, 3, 0);
    assert_non_null(l);
    assert_string_equal(sim_link_name(l), "link");
    sim_msg out;
    assert_false(sim_link_push(l, NULL));
    assert_false(sim_link_pop(l, &out));            /* empty */
    sim_msg m = msg(0, 1, 5);
    assert_true(sim_link_push(l, &m));
    assert_true(sim_link_pop(l, NULL));             /* latency 0: at once; drop it */
    assert_false(sim_link_push(NULL, &m));
    assert_false(sim_link_pop(NULL, &out));
    assert_false(sim_link_full(NULL));
    assert_int_equal(sim_link_count(NULL), 0);
    assert_int_equal(sim_link_head_time(NULL), SIM_TIME_MAX);
    assert_int_equal(sim_link_msgs(NULL), 0);
    assert_int_equal(sim_link_bytes(NULL), 0);
    assert_int_equal(sim_link_full_ps(NULL), 0);
    assert_int_equal(sim_link_busy_until(NULL), 0);
    assert_string_equal(sim_link_name(NULL), "(null link)");
    sim_link_on_arrive(NULL, NULL, NULL);
    sim_link_on_space(NULL, NULL, NULL);
    /* Huge bandwidth-times saturate rather than wrap. */
    sim_link *slow = sim_link_create(k, "slow", SIM_TIME_MAX, 2, 1);
    sim_msg big = msg(0, UINT32_MAX, 0);
    assert_true(sim_link_push(slow, &big));
    assert_int_equal(sim_link_head_time(slow), SIM_TIME_MAX);
    sim_link_destroy(slow);
    sim_link_destroy(l);
    sim_destroy(k);
}

/* A large capacity costs memory only as messages actually queue. */
static void test_large_capacity_grows(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    sim_link *l = sim_link_create(k, "deep", 1, UINT32_MAX, 0);
    assert_non_null(l);
    for (uint64_t i = 0; i < 1000; i++) {
        sim_msg m = msg(0, 1, i);
        assert_true(sim_link_push(l, &m));
        if (i % 3 == 0) {
            at(k, sim_now(k) + 1);
            sim_msg out;
            assert_true(sim_link_pop(l, &out));
        }
    }
    at(k, sim_now(k) + 1);
    uint64_t expect = 334;                          /* pops so far */
    sim_msg out;
    while (sim_link_pop(l, &out)) assert_int_equal(out.a, expect++);
    assert_int_equal(expect, 1000);
    sim_link_destroy(l);
    sim_destroy(k);
}

/* ---- the example of docs/kernel.md: a DMA engine feeding a chip ---------- */

typedef struct producer {
    sim_component comp;
    sim_link     *out;
    uint64_t      left;                 /* messages still to send */
} producer;

typedef struct consumer {
    sim_component comp;
    sim_link     *in;
    int           busy;
} consumer;

/* Push until the link refuses; on_space brings us back when it has room. */
static void produce(sim_kernel *k, void *ctx, uint64_t arg)
{
    producer *p = ctx;
    (void)arg;
    while (p->left) {
        sim_msg m = { .type = 1, .bytes = 64, .a = p->left };
        if (!sim_link_push(p->out, &m)) {
            sim_comp_state(&p->comp, sim_now(k), SIM_STALLED);
            return;
        }
        p->left--;
        p->comp.work_items++;
    }
    sim_comp_state(&p->comp, sim_now(k), SIM_IDLE);
}

static void consume_done(sim_kernel *k, void *ctx, uint64_t arg);

/* on_arrive: take the next message if idle; each costs 10 chip cycles. */
static void consume(sim_kernel *k, void *ctx, uint64_t arg)
{
    consumer *c = ctx;
    (void)arg;
    if (c->busy) return;
    sim_msg m;
    if (!sim_link_pop(c->in, &m)) {
        sim_comp_state(&c->comp, sim_now(k), SIM_IDLE);
        return;
    }
    c->busy = 1;
    sim_comp_state(&c->comp, sim_now(k), SIM_BUSY);
    sim_time done = sim_clock_after(&c->comp.clock, sim_now(k), 10);
    sim_schedule_at(k, done, 0, consume_done, c, 0);
}

static void consume_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    consumer *c = ctx;
    c->busy = 0;
    c->comp.work_items++;
    consume(k, ctx, arg);               /* the next one may be waiting */
}

static void test_docs_example(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    producer p = { .left = 100 };
    consumer c = { .busy = 0 };
    sim_comp_init(&p.comp, "dma0", "dma", 40000000);
    sim_comp_init(&c.comp, "chip0", "volume_chip", 100000000);
    /* 50 ns latency, 4 messages deep, 240 MB/s. */
    sim_link *l = sim_link_create(k, "dma0->chip0", 50000, 4, 240000000);
    p.out = c.in = l;
    sim_link_on_arrive(l, consume, &c);
    sim_link_on_space(l, produce, &p);
    sim_schedule(k, 0, 0, produce, &p, 0);
    sim_run(k, SIM_TIME_MAX);
    sim_time end = sim_now(k);
    sim_comp_finish(&p.comp, end);
    sim_comp_finish(&c.comp, end);

    /* The link is the bottleneck (266667 ps per message against 100 ns of
    ** work), so each message waits for the next 10 ns edge and then 10 cycles. */
    sim_time busy = 0, last_done = 0;
    for (uint64_t i = 1; i <= 100; i++) {
        sim_time arrive = i * 266667 + 50000;
        sim_time edge = (arrive + 9999) / 10000 * 10000;
        busy += edge + 100000 - arrive;
        last_done = edge + 100000;
    }
    printf("    chip0 busy %.4f (expected %.4f), dma0 stalled %.4f, link full %.4f of %llu ps "
           "(expected %llu)\n", sim_comp_busy_frac(&c.comp, end), (double)busy / (double)last_done,
           sim_comp_stalled_frac(&p.comp, end), (double)sim_link_full_ps(l) / (double)end,
           (unsigned long long)end, (unsigned long long)last_done);
    assert_int_equal(end, last_done);
    assert_int_equal(c.comp.busy_ps, busy);
    assert_int_equal(c.comp.work_items, 100);
    assert_int_equal(p.comp.work_items, 100);
    assert_int_equal(sim_link_msgs(l), 100);
    assert_int_equal(sim_link_bytes(l), 6400);
    /* The DMA engine stalls from t=0 (4 pushed, link full) until its last push. */
    assert_true(p.comp.stalled_ps > 0 && p.comp.stalled_ps < end);
    assert_true(sim_link_full_ps(l) > 0);
    sim_link_destroy(l);
    sim_destroy(k);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_order_and_latency),
        cmocka_unit_test(test_bandwidth_serialises),
        cmocka_unit_test(test_backpressure_and_wakeups),
        cmocka_unit_test(test_capacity_one),
        cmocka_unit_test(test_wakeups_withdrawn),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_large_capacity_grows),
        cmocka_unit_test(test_docs_example),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
