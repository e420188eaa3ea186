/*
** tests/test_clock.c -- clock domains: exact cycle starts (no drift), round
** trips at 40/100/180 MHz, edges, cycle charging, saturation, degenerate clocks.
*/
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>

#include "sim/clock.h"
#include "sim/convert.h"

/* Built field by field, these take the general 128-bit path; test_reduced_form
** checks that sim_clock_init's 64-bit form gives the same answers. */
static const sim_clock c40 = { .name = "bus", .hz = 40000000 };
static const sim_clock c100 = { .name = "chip", .hz = 100000000 };
static const sim_clock c180 = { .name = "host", .hz = 180000000 };

static void test_no_drift_180mhz(void **state)
{
    (void)state;
    /* floor(1e9 * 1e12 / 180e6) = floor(5555555555555.55...) */
    sim_time want = 5555555555555ull;
    sim_time got = sim_clock_cycle_start(&c180, 1000000000ull);
    printf("    180 MHz cycle 1e9 starts at %llu ps (expected %llu); adding a rounded "
           "5556 ps period would give %llu\n", (unsigned long long)got,
           (unsigned long long)want, 5556ull * 1000000000ull);
    assert_int_equal(got, want);
    assert_int_equal(sim_clock_cycle_at(&c180, want), 1000000000ull);
    assert_int_equal(sim_clock_cycle_at(&c180, want - 1), 999999999ull);
    /* Exact at any distance: cycle 9 * 10^14 of 180 MHz is exactly 5 * 10^6 s. */
    assert_int_equal(sim_clock_cycle_start(&c180, 900000000000000ull), 5000000000000000000ull);
    /* And the periods alternate 5555/5556 ps so that every 9 cycles are 50000 ps. */
    assert_int_equal(sim_clock_cycle_start(&c180, 1), 5555);
    assert_int_equal(sim_clock_cycle_start(&c180, 2), 11111);
    assert_int_equal(sim_clock_cycle_start(&c180, 9), 50000);
}

static void round_trip(const sim_clock *c)
{
    static const uint64_t far[] = { 0, 1, 2, 3, 999, 1000000, 123456789, 1000000000000ull,
                                    99999999999999ull, 300000000000000ull };
    for (uint64_t n = 0; n < 100000; n++) {
        sim_time s = sim_clock_cycle_start(c, n), s1 = sim_clock_cycle_start(c, n + 1);
        assert_true(s1 > s);
        assert_int_equal(sim_clock_cycle_at(c, s), n);
        assert_int_equal(sim_clock_cycle_at(c, s1 - 1), n);
        assert_int_equal(sim_clock_next_edge(c, s), s);
        assert_int_equal(sim_clock_next_edge(c, s + 1), s1);
    }
    for (size_t i = 0; i < sizeof far / sizeof far[0]; i++) {
        uint64_t n = far[i];
        sim_time s = sim_clock_cycle_start(c, n);
        assert_int_equal(sim_clock_cycle_at(c, s), n);
        assert_int_equal(sim_clock_cycle_at(c, sim_clock_cycle_start(c, n + 1) - 1), n);
    }
}

static void test_round_trips(void **state)
{
    (void)state;
    round_trip(&c40);
    round_trip(&c100);
    round_trip(&c180);
    assert_int_equal(sim_clock_cycle_start(&c40, 7), 175000);   /* 25 ns period */
    assert_int_equal(sim_clock_cycle_start(&c100, 7), 70000);   /* 10 ns period */
    printf("    40/100/180 MHz: cycle -> start -> cycle exact for n < 1e5 and up to 3e14\n");
}

static void test_edges_and_charging(void **state)
{
    (void)state;
    assert_int_equal(sim_clock_next_edge(&c100, 0), 0);
    assert_int_equal(sim_clock_next_edge(&c100, 1), 10000);
    assert_int_equal(sim_clock_next_edge(&c100, 10000), 10000);
    /* Charging 10 cycles starting at the edge at or after t. */
    assert_int_equal(sim_clock_after(&c100, 0, 10), 100000);
    assert_int_equal(sim_clock_after(&c100, 1, 10), 110000);
    assert_int_equal(sim_clock_after(&c100, 10000, 0), 10000);
    assert_int_equal(sim_clock_after(&c100, 10001, 0), 20000);
    /* Crossing domains: a 180 MHz host handing work to a 40 MHz bus. */
    sim_time host_done = sim_clock_after(&c180, 0, 4);          /* 22222 ps */
    assert_int_equal(host_done, 22222);
    assert_int_equal(sim_clock_after(&c40, host_done, 1), 50000);
    /* Durations for reporting round up to whole ps. */
    assert_int_equal(sim_clock_cycles_ps(&c180, 1), 5556);
    assert_int_equal(sim_clock_cycles_ps(&c180, 3), 16667);
    assert_int_equal(sim_clock_cycles_ps(&c180, 9), 50000);
    assert_int_equal(sim_clock_cycles_ps(&c100, 7), 70000);
    assert_int_equal(sim_clock_cycles_ps(&c100, 0), 0);
}

static void test_saturation(void **state)
{
    (void)state;
    const sim_clock slow = { .name = "1Hz", .hz = 1 };
    assert_int_equal(sim_clock_cycle_start(&slow, UINT64_MAX), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycle_start(&slow, 18446744), 18446744000000000000ull);
    assert_int_equal(sim_clock_cycle_start(&slow, 18446745), SIM_TIME_MAX);
    assert_int_equal(sim_clock_after(&slow, 0, UINT64_MAX), SIM_TIME_MAX);
    assert_int_equal(sim_clock_after(&c100, SIM_TIME_MAX, 1), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycles_ps(&slow, UINT64_MAX), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycle_at(&c180, SIM_TIME_MAX), 3320413933267719ull);
    /* A clock faster than 1 THz puts several cycles in one ps. */
    const sim_clock fast = { .name = "3THz", .hz = 3000000000000ull };
    assert_int_equal(sim_clock_cycle_at(&fast, 0), 2);
    assert_int_equal(sim_clock_next_edge(&fast, 0), 0);
    assert_int_equal(sim_clock_after(&fast, 0, 3), 1);
    assert_int_equal(sim_clock_cycles_ps(&fast, 1), 1);
}

static void test_degenerate_clocks(void **state)
{
    (void)state;
    const sim_clock dead = { .name = "off", .hz = 0 };
    assert_int_equal(sim_clock_cycle_start(&dead, 0), 0);
    assert_int_equal(sim_clock_cycle_start(&dead, 5), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycle_at(&dead, 12345), 0);
    assert_int_equal(sim_clock_next_edge(&dead, 0), 0);
    assert_int_equal(sim_clock_next_edge(&dead, 1), SIM_TIME_MAX);
    assert_int_equal(sim_clock_after(&dead, 0, 0), 0);
    assert_int_equal(sim_clock_after(&dead, 0, 1), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycles_ps(&dead, 0), 0);
    assert_int_equal(sim_clock_cycles_ps(&dead, 1), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycle_start(NULL, 3), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycle_at(NULL, 3), 0);
    assert_int_equal(sim_clock_after(NULL, 1, 1), SIM_TIME_MAX);
    /* The edge index agrees with next_edge/after on dead and missing clocks too. */
    for (sim_time t = 0; t < 3; t++)
        for (uint64_t k = 0; k < 3; k++) {
            uint64_t n = sim_clock_edge_index(&dead, t), m = sim_clock_edge_index(NULL, t);
            assert_int_equal(sim_clock_next_edge(&dead, t), sim_clock_cycle_start(&dead, n));
            assert_int_equal(sim_clock_after(&dead, t, k), sim_clock_cycle_start(&dead, n + k));
            assert_int_equal(sim_clock_next_edge(NULL, t), sim_clock_cycle_start(NULL, m));
            assert_int_equal(sim_clock_after(NULL, t, k), sim_clock_cycle_start(NULL, m + k));
        }
}

static uint64_t next_rand(uint64_t *x)
{
    *x ^= *x << 13;
    *x ^= *x >> 7;
    *x ^= *x << 17;
    return *x;
}

/* The reduced form (sim_clock_init) against the general path, call by call:
** small and huge arguments, values near cycle boundaries and the overflow edges. */
static void check_same(const sim_clock *r, const sim_clock *g, uint64_t v, uint64_t cycles)
{
    assert_int_equal(sim_clock_cycle_start(r, v), sim_clock_cycle_start(g, v));
    assert_int_equal(sim_clock_cycle_at(r, v), sim_clock_cycle_at(g, v));
    assert_int_equal(sim_clock_next_edge(r, v), sim_clock_next_edge(g, v));
    assert_int_equal(sim_clock_after(r, v, cycles), sim_clock_after(g, v, cycles));
    /* The edge index gives both, for either form. */
    const sim_clock *both[2] = { r, g };
    for (int i = 0; i < 2; i++) {
        uint64_t n = sim_clock_edge_index(both[i], v);
        assert_int_equal(sim_clock_next_edge(g, v), n == UINT64_MAX ? SIM_TIME_MAX : sim_clock_cycle_start(g, n));
        assert_int_equal(sim_clock_after(g, v, cycles), n == UINT64_MAX || cycles > UINT64_MAX - n
                         ? SIM_TIME_MAX : sim_clock_cycle_start(g, n + cycles));
    }
}

static void test_reduced_form(void **state)
{
    (void)state;
    static const uint64_t hz[] = { 1, 3, 7, 40000000, 50000000, 80000000, 100000000, 120000000,
                                   180000000, 240000000, 333333333, 999999937, 1000000000000ull,
                                   3000000000000ull, 7000000000001ull, UINT64_MAX };
    uint64_t seed = 0x9e3779b97f4a7c15ull, checked = 0;
    for (size_t i = 0; i < sizeof hz / sizeof hz[0]; i++) {
        sim_clock r, g = { .name = "general", .hz = hz[i] };
        sim_clock_init(&r, "reduced", hz[i]);
        assert_int_equal(r.hz, hz[i]);
        assert_true(r.num > 0 && r.den > 0);
        for (uint64_t v = 0; v < 3000; v++, checked++)
            check_same(&r, &g, v, v % 7);
        for (int k = 0; k < 20000; k++, checked++) {
            uint64_t x = next_rand(&seed), sh = next_rand(&seed) % 64;
            uint64_t v = x >> sh;
            check_same(&r, &g, v, x % 100000);
            sim_time s = sim_clock_cycle_start(&g, v);
            if (s < SIM_TIME_MAX) {     /* around a cycle boundary */
                check_same(&r, &g, s, 1);
                check_same(&r, &g, s - (s > 0), 2);
                check_same(&r, &g, s + 1, 3);
            }
        }
        static const uint64_t edge[] = { UINT64_MAX, UINT64_MAX - 1, UINT64_MAX / 2,
                                         UINT64_MAX / 10000, UINT64_MAX / 10000 + 1,
                                         18446744, 18446745 };
        for (size_t e = 0; e < sizeof edge / sizeof edge[0]; e++, checked++) {
            check_same(&r, &g, edge[e], 0);
            check_same(&r, &g, edge[e], UINT64_MAX);
            check_same(&r, &g, 0, edge[e]);
        }
    }
    /* A clock whose hz changed after init falls back to the general path. */
    sim_clock r, g = { .name = "general", .hz = 180000000 };
    sim_clock_init(&r, "reduced", 100000000);
    r.hz = 180000000;
    for (uint64_t v = 0; v < 100000; v += 7)
        check_same(&r, &g, v, 3);
    sim_clock z;
    sim_clock_init(&z, "off", 0);
    assert_int_equal(z.num, 0);
    assert_int_equal(sim_clock_cycle_start(&z, 5), SIM_TIME_MAX);
    printf("    sim_clock_init's 64-bit form equals the 128-bit path at %llu points x 4 calls"
           " (expected: all)\n", (unsigned long long)checked);
}

/* The checked conversions of doubles (sim/convert.h): in range they truncate as a
** cast does; outside it they saturate and say so, never undefined behaviour. */
static void test_checked_conversions(void **state)
{
    (void)state;
    bool o = false;
    assert_int_equal(sim_u64_from_double(0, &o), 0);
    assert_int_equal(sim_u64_from_double(2.9, &o), 2);
    assert_int_equal(sim_u64_from_double(18446744073709549568.0, &o), 18446744073709549568ull);
    assert_int_equal(sim_time_from_seconds(1e-6, &o), 1000000);
    assert_int_equal(sim_time_from_seconds(0.3e-9, &o), 300);  /* the product rounds to 300.0 */
    assert_int_equal(sim_time_add(5, 7, &o), 12);
    assert_false(o);
    /* 2e21 ps (2 voxels at 1e-9 voxels/s): once cast to 0, a free scan */
    assert_int_equal(sim_time_from_seconds(2 / 1e-9, &o), SIM_TIME_MAX);
    assert_true(o);
    o = false;
    assert_int_equal(sim_u64_from_double(18446744073709551616.0, &o), UINT64_MAX);
    assert_true(o);
    o = false;
    assert_int_equal(sim_u64_from_double(INFINITY, &o), UINT64_MAX);
    assert_true(o);
    o = false;
    assert_int_equal(sim_u64_from_double(-1e-300, &o), 0);
    assert_true(o);
    o = false;
    assert_int_equal(sim_u64_from_double(NAN, &o), 0);
    assert_true(o);
    o = false;
    assert_int_equal(sim_time_add(SIM_TIME_MAX - 1, 2, &o), SIM_TIME_MAX);
    assert_true(o);
    /* the flag collects a chain and is never cleared; NULL is allowed */
    assert_int_equal(sim_time_add(1, 2, &o), 3);
    assert_true(o);
    assert_int_equal(sim_time_from_seconds(1e300, NULL), SIM_TIME_MAX);
    assert_int_equal(sim_time_add(SIM_TIME_MAX, 1, NULL), SIM_TIME_MAX);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_no_drift_180mhz),
        cmocka_unit_test(test_round_trips),
        cmocka_unit_test(test_edges_and_charging),
        cmocka_unit_test(test_saturation),
        cmocka_unit_test(test_checked_conversions),
        cmocka_unit_test(test_degenerate_clocks),
        cmocka_unit_test(test_reduced_form),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
