/*
** tests/test_clock.c -- clock domains: exact cycle starts (no drift), round
** trips at 40/100/180 MHz, edges, cycle charging, saturation, degenerate clocks.
*/
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdio.h>

#include "sim/clock.h"

static const sim_clock c40 = { "bus", 40000000 };
static const sim_clock c100 = { "chip", 100000000 };
static const sim_clock c180 = { "host", 180000000 };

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
    const sim_clock slow = { "1Hz", 1 };
    assert_int_equal(sim_clock_cycle_start(&slow, UINT64_MAX), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycle_start(&slow, 18446744), 18446744000000000000ull);
    assert_int_equal(sim_clock_cycle_start(&slow, 18446745), SIM_TIME_MAX);
    assert_int_equal(sim_clock_after(&slow, 0, UINT64_MAX), SIM_TIME_MAX);
    assert_int_equal(sim_clock_after(&c100, SIM_TIME_MAX, 1), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycles_ps(&slow, UINT64_MAX), SIM_TIME_MAX);
    assert_int_equal(sim_clock_cycle_at(&c180, SIM_TIME_MAX), 3320413933267719ull);
    /* A clock faster than 1 THz puts several cycles in one ps. */
    const sim_clock fast = { "3THz", 3000000000000ull };
    assert_int_equal(sim_clock_cycle_at(&fast, 0), 2);
    assert_int_equal(sim_clock_next_edge(&fast, 0), 0);
    assert_int_equal(sim_clock_after(&fast, 0, 3), 1);
    assert_int_equal(sim_clock_cycles_ps(&fast, 1), 1);
}

static void test_degenerate_clocks(void **state)
{
    (void)state;
    const sim_clock dead = { "off", 0 };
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
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_no_drift_180mhz),
        cmocka_unit_test(test_round_trips),
        cmocka_unit_test(test_edges_and_charging),
        cmocka_unit_test(test_saturation),
        cmocka_unit_test(test_degenerate_clocks),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
