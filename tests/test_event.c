/*
** tests/test_event.c -- the discrete-event kernel: ordering, cancel, reschedule,
** run/step/stop semantics, error paths, and 100k random operations checked
** against a simple sorted-array reference model.
*/
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/event.h"

/* ---- a log of executed events ------------------------------------------ */

typedef struct trace {
    uint64_t tag[4096];
    sim_time when[4096];
    size_t   n;
} trace;

static void record(sim_kernel *k, void *ctx, uint64_t arg)
{
    trace *t = ctx;
    if (t->n < 4096) {
        t->tag[t->n] = arg;
        t->when[t->n] = sim_now(k);
    }
    t->n++;
}

static void noop(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)k; (void)ctx; (void)arg;
}

/* ---- ordering ------------------------------------------------------------ */

static void test_time_order(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    static const sim_time when[] = { 50, 10, 40, 20, 30, 0, 1000000000000ull, 7 };
    for (size_t i = 0; i < 8; i++)
        assert_true(sim_schedule_at(k, when[i], 0, record, &t, when[i]) != 0);
    assert_int_equal(sim_pending(k), 8);
    assert_int_equal(sim_next_time(k), 0);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 8);
    static const sim_time want[] = { 0, 7, 10, 20, 30, 40, 50, 1000000000000ull };
    for (size_t i = 0; i < 8; i++) {
        assert_int_equal(t.tag[i], want[i]);
        assert_int_equal(t.when[i], want[i]);
    }
    assert_int_equal(sim_now(k), 1000000000000ull);
    assert_int_equal(sim_pending(k), 0);
    assert_int_equal(sim_events_run(k), 8);
    assert_int_equal(sim_next_time(k), SIM_TIME_MAX);
    sim_destroy(k);
}

static void test_ties_priority_then_insertion(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    /* All at t=100: priority first (lower runs first), then insertion order. */
    sim_schedule_at(k, 100, 5, record, &t, 1);
    sim_schedule_at(k, 100, -3, record, &t, 2);
    sim_schedule_at(k, 100, 5, record, &t, 3);
    sim_schedule_at(k, 100, 0, record, &t, 4);
    sim_schedule_at(k, 100, -3, record, &t, 5);
    sim_schedule_at(k, 100, INT_MIN, record, &t, 6);
    sim_schedule_at(k, 100, INT_MAX, record, &t, 7);
    sim_schedule_at(k, 99, INT_MAX, record, &t, 8);
    sim_run(k, SIM_TIME_MAX);
    static const uint64_t want[] = { 8, 6, 2, 5, 4, 1, 3, 7 };
    assert_int_equal(t.n, 8);
    for (size_t i = 0; i < 8; i++) assert_int_equal(t.tag[i], want[i]);
    sim_destroy(k);
}

/* A handler scheduling at `now` with a lower priority than pending same-time
** events still runs in (time, priority, insertion) order. */
static void sched_same_time(sim_kernel *k, void *ctx, uint64_t arg)
{
    trace *t = ctx;
    record(k, ctx, arg);
    if (arg == 1) {
        sim_schedule(k, 0, -1, record, t, 10);     /* before the prio-0 one pending */
        sim_schedule(k, 0, 0, record, t, 11);      /* after it: inserted later */
    }
}

static void test_schedule_at_now_from_handler(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    sim_schedule_at(k, 500, -5, sched_same_time, &t, 1);
    sim_schedule_at(k, 500, 0, record, &t, 2);
    sim_run(k, SIM_TIME_MAX);
    static const uint64_t want[] = { 1, 10, 2, 11 };
    assert_int_equal(t.n, 4);
    for (size_t i = 0; i < 4; i++) assert_int_equal(t.tag[i], want[i]);
    sim_destroy(k);
}

/* Many events at one time (more than the kernel pours at once) keep order. */
static void test_many_same_time(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    enum { N = 3000 };
    trace *t = calloc(1, sizeof *t);
    /* Twice: straight into the front, and (behind an earlier event) through
    ** the buckets, so that one bucket holds them all. */
    for (int round = 0; round < 2; round++) {
        sim_time at = sim_now(k) + 123456789;
        t->n = 0;
        if (round == 1) sim_schedule(k, 1, 0, noop, NULL, 0);
        for (uint64_t i = 0; i < N; i++)
            sim_schedule_at(k, at, (int)(i % 3), record, t, i);
        assert_int_equal(sim_run(k, SIM_TIME_MAX), N + (uint64_t)round);
        /* Priority 0 group first (i % 3 == 0, ascending), then 1, then 2. */
        size_t pos = 0;
        for (uint64_t p = 0; p < 3; p++)
            for (uint64_t i = p; i < N; i += 3) assert_int_equal(t->tag[pos++], i);
    }
    free(t);
    sim_destroy(k);
}

static void test_extreme_times(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    sim_schedule_at(k, SIM_TIME_MAX, 0, record, &t, 3);
    sim_schedule_at(k, SIM_TIME_MAX - 1, 0, record, &t, 2);
    sim_schedule_at(k, 1ull << 63, 0, record, &t, 1);
    sim_schedule_at(k, 0, 0, record, &t, 0);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 4);
    for (uint64_t i = 0; i < 4; i++) assert_int_equal(t.tag[i], i);
    assert_int_equal(sim_now(k), SIM_TIME_MAX);
    /* Nothing can be scheduled past the end of time. */
    assert_int_equal(sim_schedule(k, 1, 0, record, &t, 9), 0);
    assert_non_null(strstr(sim_error(k), "overflows"));
    assert_true(sim_schedule(k, 0, 0, record, &t, 9) != 0);
    sim_destroy(k);
}

/* The first overflow of simulated time is kept (sim_error is overwritten by the
** next failure), so a model that stalls because an event could not be scheduled
** can report the cause: a refused delay, or an event run at SIM_TIME_MAX, where
** saturated times end up. */
static void test_overflow_is_kept(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    assert_string_equal(sim_overflow(k), "");
    sim_schedule_at(k, 1000, 0, record, &t, 0);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);
    assert_string_equal(sim_overflow(k), "");             /* an ordinary run: none */
    assert_int_equal(sim_schedule(k, SIM_TIME_MAX - 999, 0, record, &t, 1), 0);
    assert_non_null(strstr(sim_overflow(k), "delay 18446744073709550616 ps from now (1000 ps)"));
    /* a later, different failure replaces sim_error but not the overflow */
    assert_int_equal(sim_schedule_at(k, 5, 0, record, &t, 2), 0);
    assert_non_null(strstr(sim_error(k), "before now"));
    assert_non_null(strstr(sim_overflow(k), "overflows simulated time"));
    sim_destroy(k);

    /* Scheduling at SIM_TIME_MAX is allowed; running there is the overflow. */
    k = sim_create();
    assert_true(sim_schedule_at(k, SIM_TIME_MAX, 0, record, &t, 3) != 0);
    assert_string_equal(sim_overflow(k), "");
    assert_true(sim_step(k));
    assert_non_null(strstr(sim_overflow(k), "end of simulated time"));
    sim_destroy(k);
    k = sim_create();
    sim_schedule_at(k, SIM_TIME_MAX, 0, record, &t, 3);
    assert_int_equal(sim_run(k, SIM_TIME_MAX - 1), 0);
    assert_string_equal(sim_overflow(k), "");
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);
    assert_non_null(strstr(sim_overflow(k), "18446744073709551615 ps, the end of simulated time"));
    sim_destroy(k);
    assert_string_equal(sim_overflow(NULL), "");
}

/* No per-cycle ticking: a far-future event costs one event, not 10^15. */
static void test_idle_time_is_free(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    sim_schedule(k, 1000000000000000ull, 0, record, &t, 1);   /* 1000 s */
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);
    assert_int_equal(sim_events_run(k), 1);
    assert_int_equal(sim_now(k), 1000000000000000ull);
    sim_destroy(k);
}

/* ---- cancel ---------------------------------------------------------------- */

static void test_cancel_basic(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    sim_event_id a = sim_schedule_at(k, 10, 0, record, &t, 1);
    sim_event_id b = sim_schedule_at(k, 20, 0, record, &t, 2);
    sim_event_id c = sim_schedule_at(k, 30, 0, record, &t, 3);
    assert_true(a && b && c && a != b && b != c);
    assert_true(sim_cancel(k, b));
    assert_false(sim_cancel(k, b));                 /* double cancel */
    assert_int_equal(sim_pending(k), 2);
    assert_true(sim_cancel(k, a));                  /* the earliest one */
    assert_int_equal(sim_next_time(k), 30);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);
    assert_int_equal(t.n, 1);
    assert_int_equal(t.tag[0], 3);
    assert_false(sim_cancel(k, c));                 /* already ran */
    assert_false(sim_cancel(k, 0));                 /* never valid */
    assert_false(sim_cancel(k, 0xdeadbeefcafef00dull));
    assert_false(sim_cancel(NULL, a));
    sim_destroy(k);
}

/* A stale id must never cancel the event that reuses its slot. */
static void test_cancel_stale_id(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    sim_event_id old = sim_schedule(k, 5, 0, record, &t, 1);
    assert_true(sim_cancel(k, old));
    sim_event_id fresh = sim_schedule(k, 5, 0, record, &t, 2);  /* reuses the slot */
    assert_true(fresh != old);
    assert_false(sim_cancel(k, old));
    assert_false(sim_reschedule(k, old, 50));
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);
    assert_int_equal(t.tag[0], 2);
    /* And ids of events that ran are stale too. */
    sim_event_id again = sim_schedule(k, 5, 0, record, &t, 3);
    assert_false(sim_cancel(k, fresh));
    assert_int_equal(sim_pending(k), 1);
    assert_true(sim_cancel(k, again));
    sim_destroy(k);
}

typedef struct self_cancel {
    sim_event_id me, other;
    int cancel_me, cancel_other;
    int ran;
} self_cancel;

static void cancel_inside(sim_kernel *k, void *ctx, uint64_t arg)
{
    self_cancel *s = ctx;
    (void)arg;
    s->ran++;
    s->cancel_me = sim_cancel(k, s->me);            /* running: must fail */
    s->cancel_other = sim_cancel(k, s->other);      /* pending: must work */
}

static void test_cancel_running_event(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    self_cancel s = { 0, 0, -1, -1, 0 };
    trace t = { .n = 0 };
    s.me = sim_schedule_at(k, 10, 0, cancel_inside, &s, 0);
    s.other = sim_schedule_at(k, 10, 0, record, &t, 7);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);
    assert_int_equal(s.ran, 1);
    assert_int_equal(s.cancel_me, 0);
    assert_int_equal(s.cancel_other, 1);
    assert_int_equal(t.n, 0);
    sim_destroy(k);
}

/* Slots whose generation would wrap are retired, so ids stay unique. */
static void test_generation_retirement(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    sim_debug_limits(k, 64, 3, 1024);
    sim_event_id seen[64];
    for (int i = 0; i < 64; i++) {
        seen[i] = sim_schedule(k, 1, 0, noop, NULL, 0);
        assert_true(seen[i] != 0);
        for (int j = 0; j < i; j++) assert_true(seen[j] != seen[i]);
        assert_true(sim_step(k));
    }
    for (int i = 0; i < 64; i++) assert_false(sim_cancel(k, seen[i]));
    sim_destroy(k);
}

/* Mass cancellation: garbage is filtered and the survivors keep their order. */
static void test_cancel_many_filters(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    sim_debug_limits(k, 64, 0, 16);
    enum { N = 4000 };
    sim_event_id *id = malloc(N * sizeof *id);
    trace *t = calloc(1, sizeof *t);
    for (uint64_t i = 0; i < N; i++)
        id[i] = sim_schedule_at(k, 1000 + (i * 7919) % 100000, 0, record, t, i);
    for (uint64_t i = 0; i < N; i++)
        if (i % 10) assert_true(sim_cancel(k, id[i]));
    assert_int_equal(sim_pending(k), N / 10);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), N / 10);
    assert_int_equal(t->n, N / 10);
    for (size_t i = 1; i < t->n && i < 4096; i++) assert_true(t->when[i - 1] <= t->when[i]);
    for (size_t i = 0; i < t->n && i < 4096; i++) assert_int_equal(t->tag[i] % 10, 0);
    free(id);
    free(t);
    sim_destroy(k);
}

/* ---- reschedule ---------------------------------------------------------- */

static void test_reschedule(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    sim_event_id a = sim_schedule_at(k, 100, 0, record, &t, 1);
    sim_event_id b = sim_schedule_at(k, 200, 0, record, &t, 2);
    sim_event_id c = sim_schedule_at(k, 300, 2, record, &t, 3);
    sim_schedule_at(k, 50, 2, record, &t, 4);
    assert_true(sim_reschedule(k, b, 10));          /* earlier: now first */
    assert_true(sim_reschedule(k, a, 1000));        /* later */
    assert_true(sim_reschedule(k, c, 50));          /* same time as 4, same prio: after it */
    assert_int_equal(sim_pending(k), 4);
    assert_int_equal(sim_next_time(k), 10);
    sim_run(k, SIM_TIME_MAX);
    static const uint64_t want[] = { 2, 4, 3, 1 };
    static const sim_time at[] = { 10, 50, 50, 1000 };
    assert_int_equal(t.n, 4);
    for (size_t i = 0; i < 4; i++) {
        assert_int_equal(t.tag[i], want[i]);
        assert_int_equal(t.when[i], at[i]);
    }
    assert_false(sim_reschedule(k, a, 5000));       /* already ran */
    sim_destroy(k);
}

static void test_reschedule_keeps_priority_and_id(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    sim_event_id a = sim_schedule_at(k, 100, -7, record, &t, 1);
    sim_schedule_at(k, 40, 0, record, &t, 2);
    assert_true(sim_reschedule(k, a, 40));          /* keeps -7: runs before tag 2 */
    assert_true(sim_reschedule(k, a, 40));          /* twice: the id stays valid */
    sim_run(k, SIM_TIME_MAX);
    assert_int_equal(t.n, 2);
    assert_int_equal(t.tag[0], 1);
    assert_int_equal(t.tag[1], 2);

    /* Cancel after reschedule removes it entirely (no ghost of the old entry). */
    t.n = 0;
    sim_event_id b = sim_schedule(k, 10, 0, record, &t, 3);
    assert_true(sim_reschedule(k, b, sim_now(k) + 20));
    assert_true(sim_cancel(k, b));
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 0);
    assert_int_equal(t.n, 0);
    sim_destroy(k);
}

static void test_reschedule_errors(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    sim_schedule_at(k, 100, 0, record, &t, 1);
    sim_event_id b = sim_schedule_at(k, 200, 0, record, &t, 2);
    assert_int_equal(sim_run(k, 100), 1);
    assert_false(sim_reschedule(k, b, 99));         /* before now */
    assert_non_null(strstr(sim_error(k), "sim_reschedule"));
    assert_non_null(strstr(sim_error(k), "before now"));
    assert_true(sim_reschedule(k, b, 100));         /* exactly now is fine */
    assert_false(sim_reschedule(k, 0, 100));
    assert_false(sim_reschedule(NULL, b, 100));
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);
    assert_int_equal(t.when[1], 100);
    sim_destroy(k);
}

/* ---- run / step / stop ------------------------------------------------------ */

static void chain(sim_kernel *k, void *ctx, uint64_t arg)
{
    record(k, ctx, arg);
    if (arg < 5) sim_schedule(k, 10, 0, chain, ctx, arg + 1);
}

static void test_run_until(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    sim_schedule_at(k, 10, 0, chain, &t, 0);        /* 10, 20, ..., 60 */
    sim_schedule_at(k, 35, 0, record, &t, 100);
    assert_int_equal(sim_run(k, 30), 3);            /* 10, 20, 30: until is inclusive */
    assert_int_equal(sim_now(k), 30);               /* the last event, not `until` */
    assert_int_equal(sim_next_time(k), 35);
    assert_int_equal(sim_run(k, 34), 0);
    assert_int_equal(sim_now(k), 30);
    assert_int_equal(sim_run(k, 5), 0);             /* until in the past: nothing */
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 4);  /* 35, 40, 50, 60 */
    assert_int_equal(sim_now(k), 60);
    assert_int_equal(t.n, 7);
    assert_int_equal(sim_events_run(k), 7);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 0);  /* empty */
    sim_destroy(k);
}

static void stopper(sim_kernel *k, void *ctx, uint64_t arg)
{
    record(k, ctx, arg);
    if (arg == 2) sim_stop(k);
}

static void test_stop(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    for (uint64_t i = 1; i <= 4; i++) sim_schedule_at(k, i * 10, 0, stopper, &t, i);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 2);  /* returns after handler 2 */
    assert_int_equal(sim_now(k), 20);
    assert_int_equal(sim_pending(k), 2);
    sim_stop(k);                                    /* outside a run: no effect */
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 2);
    assert_int_equal(t.n, 4);
    sim_destroy(k);
}

static void test_step(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    trace t = { .n = 0 };
    assert_false(sim_step(k));
    sim_schedule_at(k, 7, 0, record, &t, 1);
    sim_schedule_at(k, 3, 0, record, &t, 2);
    assert_true(sim_step(k));
    assert_int_equal(sim_now(k), 3);
    assert_true(sim_step(k));
    assert_int_equal(sim_now(k), 7);
    assert_false(sim_step(k));
    assert_int_equal(t.tag[0], 2);
    assert_int_equal(sim_events_run(k), 2);
    sim_destroy(k);
}

typedef struct nested {
    uint64_t run_ret;
    int step_ret;
    sim_time next;
    char err[200];
} nested;

static void reenter(sim_kernel *k, void *ctx, uint64_t arg)
{
    nested *n = ctx;
    (void)arg;
    n->next = sim_next_time(k);                     /* the queue is settled inside handlers */
    n->run_ret = sim_run(k, SIM_TIME_MAX);
    snprintf(n->err, sizeof n->err, "%s", sim_error(k));
    n->step_ret = sim_step(k);
}

static void test_reentry_refused(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    nested n = { 99, 99, 0, "" };
    sim_schedule_at(k, 1, 0, reenter, &n, 0);
    sim_schedule_at(k, 1000000, 0, noop, NULL, 0);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 2);
    assert_int_equal(n.run_ret, 0);
    assert_int_equal(n.step_ret, 0);
    assert_int_equal(n.next, 1000000);
    assert_non_null(strstr(n.err, "inside an event handler"));
    sim_destroy(k);
}

/* ---- errors ------------------------------------------------------------------ */

static void test_schedule_errors(void **state)
{
    (void)state;
    sim_kernel *k = sim_create();
    assert_string_equal(sim_error(k), "");
    assert_int_equal(sim_schedule(k, 10, 0, NULL, NULL, 0), 0);
    assert_non_null(strstr(sim_error(k), "NULL handler"));
    sim_schedule_at(k, 100, 0, noop, NULL, 0);
    sim_run(k, SIM_TIME_MAX);
    assert_int_equal(sim_schedule_at(k, 99, 0, noop, NULL, 0), 0);
    assert_non_null(strstr(sim_error(k), "99 ps is before now (100 ps)"));
    assert_int_equal(sim_pending(k), 0);
    assert_int_equal(sim_schedule(NULL, 1, 0, noop, NULL, 0), 0);
    assert_int_equal(sim_schedule_at(NULL, 1, 0, noop, NULL, 0), 0);
    assert_int_equal(sim_run(NULL, 5), 0);
    assert_false(sim_step(NULL));
    assert_int_equal(sim_now(NULL), 0);
    assert_int_equal(sim_pending(NULL), 0);
    assert_int_equal(sim_events_run(NULL), 0);
    assert_int_equal(sim_next_time(NULL), SIM_TIME_MAX);
    assert_non_null(sim_error(NULL));
    sim_stop(NULL);
    sim_destroy(NULL);
    sim_set_error(k, "custom %d", 42);
    assert_string_equal(sim_error(k), "custom 42");
    sim_destroy(k);
}

/* Allocation failures: the call fails with a message and changes nothing. */
static void test_out_of_memory(void **state)
{
    (void)state;
    trace t = { .n = 0 };
    sim_kernel *k = sim_create();
    sim_debug_fail_alloc(k, 0);                     /* the record slab */
    assert_int_equal(sim_schedule(k, 0, 0, record, &t, 1), 0);
    assert_non_null(strstr(sim_error(k), "out of memory for event records"));
    sim_debug_fail_alloc(k, 1);                     /* the front heap */
    assert_int_equal(sim_schedule(k, 0, 0, record, &t, 1), 0);
    assert_non_null(strstr(sim_error(k), "out of memory queueing"));
    assert_int_equal(sim_pending(k), 0);
    sim_event_id a = sim_schedule(k, 0, 0, record, &t, 2);
    assert_true(a != 0);
    sim_debug_fail_alloc(k, 0);                     /* the bucket pool */
    assert_int_equal(sim_schedule(k, 1000000, 0, record, &t, 3), 0);
    sim_debug_fail_alloc(k, 0);
    assert_false(sim_reschedule(k, a, 1000000));
    assert_non_null(strstr(sim_error(k), "sim_reschedule: out of memory"));
    assert_int_equal(sim_pending(k), 1);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);  /* a is intact, at t=0 */
    assert_int_equal(t.n, 1);
    assert_int_equal(t.when[0], 0);
    sim_destroy(k);

    /* Moving a big bucket forward needs memory too: the queue then refuses
    ** everything with a message rather than running events out of order. */
    k = sim_create();
    t.n = 0;
    sim_schedule(k, 1, 0, record, &t, 1);
    for (uint64_t i = 0; i < 1000; i++) sim_schedule(k, 10000000 + i * 10, 0, record, &t, i);
    sim_debug_fail_alloc(k, 0);
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 1);
    assert_non_null(strstr(sim_error(k), "out of memory moving"));
    assert_int_equal(sim_run(k, SIM_TIME_MAX), 0);
    assert_int_equal(sim_schedule(k, 5, 0, record, &t, 9), 0);
    assert_false(sim_step(k));
    sim_destroy(k);
}

/* ---- random operations against a reference model --------------------------- */

typedef struct ref_ev {
    sim_time time;
    int      prio;
    uint64_t seq;
    uint64_t tag;
    sim_event_id id;
} ref_ev;

typedef struct ref_model {
    ref_ev  *v;                     /* sorted by (time, prio, seq) */
    size_t   n, cap;
    uint64_t seq;
    sim_time now;
} ref_model;

static int ref_before(const ref_ev *a, const ref_ev *b)
{
    if (a->time != b->time) return a->time < b->time;
    if (a->prio != b->prio) return a->prio < b->prio;
    return a->seq < b->seq;
}

static void ref_insert(ref_model *m, ref_ev e)
{
    if (m->n == m->cap) {
        m->cap = m->cap ? m->cap * 2 : 1024;
        m->v = realloc(m->v, m->cap * sizeof *m->v);
    }
    size_t lo = 0, hi = m->n;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (ref_before(&m->v[mid], &e)) lo = mid + 1; else hi = mid;
    }
    memmove(&m->v[lo + 1], &m->v[lo], (m->n - lo) * sizeof *m->v);
    m->v[lo] = e;
    m->n++;
}

static long ref_find(const ref_model *m, sim_event_id id)
{
    for (size_t i = 0; i < m->n; i++)
        if (m->v[i].id == id) return (long)i;
    return -1;
}

static void ref_remove(ref_model *m, size_t i)
{
    memmove(&m->v[i], &m->v[i + 1], (m->n - i - 1) * sizeof *m->v);
    m->n--;
}

typedef struct fuzz {
    sim_kernel *k;
    ref_model   ref;
    uint64_t    rng;
    uint64_t    next_tag;
    uint64_t    last_tag;           /* what the kernel just ran */
    sim_time    last_time;
    sim_event_id *ids;              /* every id ever issued (stale ones included) */
    size_t      nids, idcap;
} fuzz;

static uint64_t fz_rand(fuzz *f)
{
    uint64_t z = (f->rng += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* Delays spanning every radix level, with many exact ties. */
static sim_time fz_delay(fuzz *f)
{
    uint64_t r = fz_rand(f);
    switch (r % 8) {
    case 0: return 0;
    case 1: return (r >> 8) % 4;
    case 2: return (r >> 8) % 100;
    case 3: return (r >> 8) % 5000;
    case 4: return (r >> 8) % 1000000;
    case 5: return (r >> 8) % 300000000;
    case 6: return (r >> 8) % 1000000000000ull;
    default: return (r >> 8) % (1ull << 50);
    }
}

static int fz_prio(fuzz *f)
{
    uint64_t r = fz_rand(f) % 16;
    if (r == 0) return INT_MIN;
    if (r == 1) return INT_MAX;
    return (int)(r % 5) - 2;
}

static void fz_handler(sim_kernel *k, void *ctx, uint64_t arg);

static void fz_schedule(fuzz *f, sim_time when, int prio)
{
    uint64_t tag = f->next_tag++;
    sim_event_id id = sim_schedule_at(f->k, when, prio, fz_handler, f, tag);
    assert_true(id != 0);
    ref_ev e = { when, prio, f->ref.seq++, tag, id };
    ref_insert(&f->ref, e);
    if (f->nids == f->idcap) {
        f->idcap = f->idcap ? f->idcap * 2 : 1024;
        f->ids = realloc(f->ids, f->idcap * sizeof *f->ids);
    }
    f->ids[f->nids++] = id;
}

/* Handlers act on the kernel too (schedule children, cancel), mirrored in the
** model in the same order, so in-handler paths are checked as well. */
static void fz_handler(sim_kernel *k, void *ctx, uint64_t arg)
{
    fuzz *f = ctx;
    f->last_tag = arg;
    f->last_time = sim_now(k);
    assert_int_equal(sim_next_time(k), f->ref.n ? f->ref.v[0].time : SIM_TIME_MAX);
    if (arg % 5 == 0) fz_schedule(f, sim_now(k) + fz_delay(f), fz_prio(f));
    if (arg % 11 == 0 && f->ref.n) {
        size_t i = fz_rand(f) % f->ref.n;
        sim_event_id id = f->ref.v[i].id;
        assert_true(sim_cancel(k, id));
        ref_remove(&f->ref, i);
    }
}

static void run_fuzz(uint64_t seed, uint32_t pour_max, uint32_t gen_limit, size_t min_garbage,
                     int ops, int phase)
{
    fuzz f;
    memset(&f, 0, sizeof f);
    f.k = sim_create();
    f.rng = seed;
    if (pour_max != 64 || gen_limit || min_garbage != 1024)
        sim_debug_limits(f.k, pour_max, gen_limit, min_garbage);
    uint64_t ran = 0, cancels = 0, stale = 0, resched = 0;
    size_t most = 0;
    for (int op = 0; op < ops; op++) {
        uint64_t r = fz_rand(&f) % 100;
        /* Keep the pending set in the hundreds, with phases of growth. */
        int grow = (op / phase) % 2 == 0;
        if (r < (grow ? 45u : 30u)) {
            fz_schedule(&f, f.ref.now + fz_delay(&f), fz_prio(&f));
        } else if (r < 70) {
            if (!f.ref.n) {
                assert_false(sim_step(f.k));
                continue;
            }
            /* The model pops its earliest event first, so that the handler's
            ** own actions are mirrored against the right state. */
            ref_ev e = f.ref.v[0];
            ref_remove(&f.ref, 0);
            f.ref.now = e.time;
            assert_true(sim_step(f.k));
            assert_int_equal(f.last_tag, e.tag);
            assert_int_equal(f.last_time, e.time);
            ran++;
        } else if (r < 80) {
            if (!f.ref.n) continue;
            size_t i = fz_rand(&f) % f.ref.n;
            assert_true(sim_cancel(f.k, f.ref.v[i].id));
            assert_false(sim_cancel(f.k, f.ref.v[i].id));
            ref_remove(&f.ref, i);
            cancels++;
        } else if (r < 90) {
            if (!f.ref.n) continue;
            size_t i = fz_rand(&f) % f.ref.n;
            ref_ev e = f.ref.v[i];
            sim_time when = f.ref.now + fz_delay(&f);
            assert_true(sim_reschedule(f.k, e.id, when));
            ref_remove(&f.ref, i);
            e.time = when;
            e.seq = f.ref.seq++;
            ref_insert(&f.ref, e);
            resched++;
        } else {
            /* A random old id: valid exactly when the model still holds it. */
            if (!f.nids) continue;
            sim_event_id id = f.ids[fz_rand(&f) % f.nids];
            long i = ref_find(&f.ref, id);
            bool ok = sim_cancel(f.k, id);
            assert_int_equal(ok, i >= 0);
            if (i >= 0) ref_remove(&f.ref, (size_t)i); else stale++;
        }
        assert_int_equal(sim_pending(f.k), f.ref.n);
        assert_int_equal(sim_next_time(f.k), f.ref.n ? f.ref.v[0].time : SIM_TIME_MAX);
        if (f.ref.n > most) most = f.ref.n;
    }
    /* Drain: the rest must come out in model order too. */
    while (f.ref.n) {
        ref_ev e = f.ref.v[0];
        ref_remove(&f.ref, 0);
        f.ref.now = e.time;
        assert_true(sim_step(f.k));
        assert_int_equal(f.last_tag, e.tag);
        ran++;
    }
    assert_false(sim_step(f.k));
    printf("    fuzz seed %llu pour %u gen %u garbage %zu: %d ops, up to %zu pending; %llu run, "
           "%llu cancelled, %llu rescheduled, %llu stale ids refused; order identical to "
           "the model\n", (unsigned long long)seed, pour_max, gen_limit, min_garbage, ops, most,
           (unsigned long long)ran, (unsigned long long)cancels,
           (unsigned long long)resched, (unsigned long long)stale);
    free(f.ref.v);
    free(f.ids);
    sim_destroy(f.k);
}

static void test_random_vs_model(void **state)
{
    (void)state;
    run_fuzz(1, 64, 0, 1024, 100000, 5000);
}

static void test_random_vs_model_tuned(void **state)
{
    (void)state;
    run_fuzz(2, 0, 0, 0, 30000, 5000);      /* always split; filter at once */
    run_fuzz(3, 1, 5, 8, 30000, 5000);      /* tiny pours; slots retire fast */
    run_fuzz(4, 64, 0, 1024, 60000, 30000); /* thousands pending */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_time_order),
        cmocka_unit_test(test_overflow_is_kept),
        cmocka_unit_test(test_ties_priority_then_insertion),
        cmocka_unit_test(test_schedule_at_now_from_handler),
        cmocka_unit_test(test_many_same_time),
        cmocka_unit_test(test_extreme_times),
        cmocka_unit_test(test_idle_time_is_free),
        cmocka_unit_test(test_cancel_basic),
        cmocka_unit_test(test_cancel_stale_id),
        cmocka_unit_test(test_cancel_running_event),
        cmocka_unit_test(test_generation_retirement),
        cmocka_unit_test(test_cancel_many_filters),
        cmocka_unit_test(test_reschedule),
        cmocka_unit_test(test_reschedule_keeps_priority_and_id),
        cmocka_unit_test(test_reschedule_errors),
        cmocka_unit_test(test_run_until),
        cmocka_unit_test(test_stop),
        cmocka_unit_test(test_step),
        cmocka_unit_test(test_reentry_refused),
        cmocka_unit_test(test_schedule_errors),
        cmocka_unit_test(test_out_of_memory),
        cmocka_unit_test(test_random_vs_model),
        cmocka_unit_test(test_random_vs_model_tuned),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
