/*
** sim/clock.c -- clock domains. Every conversion goes through the absolute
** cycle count with a 128-bit intermediate, so cycle n of a 180 MHz clock starts
** at exactly floor(n * 1e12 / 180e6) ps however far the run goes: no drift.
** Results that do not fit simulated time saturate at SIM_TIME_MAX. A clock of
** 0 Hz never ticks: only cycle 0 exists, at t = 0.
*/
#include "sim/clock.h"

typedef unsigned __int128 clk_u128;

static sim_time clk_sat(clk_u128 v)
{
    return v > (clk_u128)SIM_TIME_MAX ? SIM_TIME_MAX : (sim_time)v;
}

sim_time sim_clock_cycle_start(const sim_clock *c, uint64_t n)
{
    if (!c || c->hz == 0) return n ? SIM_TIME_MAX : 0;
    return clk_sat((clk_u128)n * SIM_PS_PER_S / c->hz);
}

/* floor(n P / f) <= t  <=>  n P < (t + 1) f  <=>  n <= ((t + 1) f - 1) / P.
** (t + 1) f < 2^128 because both factors are at most 2^64. */
uint64_t sim_clock_cycle_at(const sim_clock *c, sim_time t)
{
    if (!c || c->hz == 0) return 0;
    clk_u128 v = (((clk_u128)t + 1) * c->hz - 1) / SIM_PS_PER_S;
    return v > UINT64_MAX ? UINT64_MAX : (uint64_t)v;
}

/* Index of the first cycle starting at or after t. */
static uint64_t clk_first_at_or_after(const sim_clock *c, sim_time t)
{
    if (t == 0) return 0;
    uint64_t n = sim_clock_cycle_at(c, t - 1);
    return n == UINT64_MAX ? UINT64_MAX : n + 1;
}

sim_time sim_clock_next_edge(const sim_clock *c, sim_time t)
{
    if (!c || c->hz == 0) return t == 0 ? 0 : SIM_TIME_MAX;
    uint64_t n = clk_first_at_or_after(c, t);
    return n == UINT64_MAX ? SIM_TIME_MAX : sim_clock_cycle_start(c, n);
}

sim_time sim_clock_after(const sim_clock *c, sim_time t, uint64_t cycles)
{
    if (!c || c->hz == 0) return t == 0 && cycles == 0 ? 0 : SIM_TIME_MAX;
    uint64_t n = clk_first_at_or_after(c, t);
    if (n == UINT64_MAX || cycles > UINT64_MAX - n) return SIM_TIME_MAX;
    return sim_clock_cycle_start(c, n + cycles);
}

sim_time sim_clock_cycles_ps(const sim_clock *c, uint64_t cycles)
{
    if (!c || c->hz == 0) return cycles ? SIM_TIME_MAX : 0;
    return clk_sat(((clk_u128)cycles * SIM_PS_PER_S + c->hz - 1) / c->hz);
}
