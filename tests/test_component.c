/*
** tests/test_component.c -- busy/stalled/idle accounting of sim_component.
*/
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "sim/component.h"

static void test_init(void **state)
{
    (void)state;
    sim_component c;
    memset(&c, 0x5a, sizeof c);
    sim_comp_init(&c, "volchip0", "volume_chip", 100000000);
    assert_string_equal(c.name, "volchip0");
    assert_string_equal(c.kind, "volume_chip");
    assert_int_equal(c.clock.hz, 100000000);
    assert_int_equal(c.state, SIM_IDLE);
    assert_int_equal(c.since, 0);
    assert_int_equal(c.busy_ps, 0);
    assert_int_equal(c.stalled_ps, 0);
    assert_int_equal(c.work_items, 0);
    /* Too-long names are cut to the 47 characters that fit. */
    sim_comp_init(&c, "a_component_name_that_is_much_longer_than_forty_seven_chars", NULL, 1);
    assert_int_equal(strlen(c.name), sizeof c.name - 1);
    assert_memory_equal(c.name, "a_component_name_that_is_much_longer_than_forty", 47);
    assert_string_equal(c.kind, "");
    sim_comp_init(&c, NULL, "k", 1);
    assert_string_equal(c.name, "");
    sim_comp_init(NULL, "x", "y", 1);       /* ignored */
}

/* idle 0-100, busy 100-400, stalled 400-600, idle 600-1000. */
static void test_fractions(void **state)
{
    (void)state;
    sim_component c;
    sim_comp_init(&c, "unit", "test", 100000000);
    sim_comp_state(&c, 100, SIM_BUSY);
    sim_comp_state(&c, 400, SIM_STALLED);
    sim_comp_state(&c, 600, SIM_IDLE);
    sim_comp_finish(&c, 1000);
    double b = sim_comp_busy_frac(&c, 1000), s = sim_comp_stalled_frac(&c, 1000);
    double i = sim_comp_idle_frac(&c, 1000);
    printf("    busy %.3f (expected 0.300), stalled %.3f (0.200), idle %.3f (0.500)\n", b, s, i);
    assert_int_equal(c.busy_ps, 300);
    assert_int_equal(c.stalled_ps, 200);
    assert_true(b > 0.2999999 && b < 0.3000001);
    assert_true(s > 0.1999999 && s < 0.2000001);
    assert_true(i > 0.4999999 && i < 0.5000001);
    assert_true(b + s + i > 0.9999999 && b + s + i < 1.0000001);
}

/* Repeated same-state calls and finish with the component still busy. */
static void test_open_interval_and_repeats(void **state)
{
    (void)state;
    sim_component c;
    sim_comp_init(&c, "u", "t", 1);
    sim_comp_state(&c, 0, SIM_BUSY);
    sim_comp_state(&c, 250, SIM_BUSY);              /* no change of activity */
    sim_comp_state(&c, 500, SIM_BUSY);
    /* Without finish, the open interval still counts. */
    assert_true(sim_comp_busy_frac(&c, 1000) > 0.9999999);
    sim_comp_finish(&c, 1000);
    assert_int_equal(c.busy_ps, 1000);
    assert_int_equal(c.since, 1000);
    assert_true(sim_comp_busy_frac(&c, 1000) > 0.9999999);
    assert_true(sim_comp_idle_frac(&c, 1000) < 1e-9);
    /* Finishing twice at the same time adds nothing. */
    sim_comp_finish(&c, 1000);
    assert_int_equal(c.busy_ps, 1000);
    /* Later stall from the closing time on. */
    sim_comp_state(&c, 1000, SIM_STALLED);
    sim_comp_finish(&c, 4000);
    assert_int_equal(c.stalled_ps, 3000);
    double s = sim_comp_stalled_frac(&c, 4000);
    printf("    stalled %.3f of [0, 4000] (expected 0.750)\n", s);
    assert_true(s > 0.7499999 && s < 0.7500001);
}

static void test_time_never_runs_backwards(void **state)
{
    (void)state;
    sim_component c;
    sim_comp_init(&c, "u", "t", 1);
    sim_comp_state(&c, 500, SIM_BUSY);
    sim_comp_state(&c, 300, SIM_IDLE);              /* earlier than since: adds nothing */
    assert_int_equal(c.busy_ps, 0);
    assert_int_equal(c.since, 500);
    sim_comp_finish(&c, 200);
    assert_int_equal(c.busy_ps, 0);
    assert_int_equal(c.stalled_ps, 0);
    assert_true(sim_comp_idle_frac(&c, 1000) > 0.9999999);
}

static void test_reset(void **state)
{
    (void)state;
    sim_component c;
    sim_comp_init(&c, "u", "t", 1);
    sim_comp_state(&c, 0, SIM_BUSY);
    c.work_items = 7;
    sim_comp_reset(&c, 600);                        /* new frame; still busy */
    assert_int_equal(c.busy_ps, 0);
    assert_int_equal(c.work_items, 0);
    assert_int_equal(c.state, SIM_BUSY);
    assert_int_equal(c.since, 600);
    assert_int_equal(c.start, 600);                 /* the new window starts here */
    sim_comp_state(&c, 800, SIM_IDLE);
    sim_comp_finish(&c, 1000);
    assert_int_equal(c.busy_ps, 200);               /* only [600, 800) */
    /* Fractions are of the window [600, 1000], not of [0, 1000]. */
    printf("busy over the window %.3f (expected 0.500)\n", sim_comp_busy_frac(&c, 1000));
    assert_true(sim_comp_busy_frac(&c, 1000) > 0.4999999 && sim_comp_busy_frac(&c, 1000) < 0.5000001);
    assert_true(sim_comp_idle_frac(&c, 1000) > 0.4999999 && sim_comp_idle_frac(&c, 1000) < 0.5000001);
    assert_true(sim_comp_busy_frac(&c, 600) == 0.0);   /* empty window */
}

static void test_degenerate(void **state)
{
    (void)state;
    sim_component c;
    sim_comp_init(&c, "u", "t", 1);
    assert_true(sim_comp_busy_frac(&c, 0) == 0.0);
    assert_true(sim_comp_stalled_frac(&c, 0) == 0.0);
    assert_true(sim_comp_idle_frac(&c, 0) == 1.0);
    assert_true(sim_comp_busy_frac(NULL, 10) == 0.0);
    assert_true(sim_comp_idle_frac(NULL, 10) == 0.0);
    sim_comp_state(NULL, 1, SIM_BUSY);
    sim_comp_finish(NULL, 1);
    sim_comp_reset(NULL, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init),
        cmocka_unit_test(test_fractions),
        cmocka_unit_test(test_open_interval_and_repeats),
        cmocka_unit_test(test_time_never_runs_backwards),
        cmocka_unit_test(test_reset),
        cmocka_unit_test(test_degenerate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
