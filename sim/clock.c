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

static uint64_t clk_gcd(uint64_t a, uint64_t b)
{
    while (b) {
        uint64_t r = a % b;
        a = b;
        b = r;
    }
    return a;
}

void sim_clock_init(sim_clock *c, const char *name, uint64_t hz)
{
    c->name = name;
    c->hz = hz;
    c->red_hz = c->num = c->den = 0;
    if (hz) {
        uint64_t g = clk_gcd(hz, SIM_PS_PER_S);
        c->red_hz = hz;
        c->num = hz / g;
        c->den = SIM_PS_PER_S / g;
    }
}

/* The reduced form applies (set by sim_clock_init for this hz). */
static int clk_reduced(const sim_clock *c)
{
    return c->num != 0 && c->red_hz == c->hz;
}

/* The bodies are static so that calls inside this file inline (with -fPIC a
** public function cannot inline another); the public names wrap them. */

/* With hz = g num and P = g den: n P / hz = n den / num exactly, so the floors agree. */
static inline sim_time clk_start(const sim_clock *c, uint64_t n)
{
    if (!c || c->hz == 0) return n ? SIM_TIME_MAX : 0;
    uint64_t x;
    if (clk_reduced(c) && !__builtin_mul_overflow(n, c->den, &x))
        return c->num == 1 ? x : x / c->num;
    return clk_sat((clk_u128)n * SIM_PS_PER_S / c->hz);
}

/* floor(n P / f) <= t  <=>  n P < (t + 1) f  <=>  n <= ((t + 1) f - 1) / P.
** (t + 1) f < 2^128 because both factors are at most 2^64. Reduced: with
** X = (t + 1) num, floor((g X - 1) / (g den)) = floor((X - 1) / den), since
** g X - 1 differs from g (X - 1) by g - 1 < g. */
static inline uint64_t clk_at(const sim_clock *c, sim_time t)
{
    if (!c || c->hz == 0) return 0;
    uint64_t x;
    if (clk_reduced(c) && t < UINT64_MAX && !__builtin_mul_overflow(t + 1, c->num, &x))
        return (x - 1) / c->den;
    clk_u128 v = (((clk_u128)t + 1) * c->hz - 1) / SIM_PS_PER_S;
    return v > UINT64_MAX ? UINT64_MAX : (uint64_t)v;
}

sim_time sim_clock_cycle_start(const sim_clock *c, uint64_t n)
{
    return clk_start(c, n);
}

uint64_t sim_clock_cycle_at(const sim_clock *c, sim_time t)
{
    return clk_at(c, t);
}

/* Index of the first cycle starting at or after t. */
static inline uint64_t clk_first_at_or_after(const sim_clock *c, sim_time t)
{
    if (t == 0) return 0;
    uint64_t n = clk_at(c, t - 1);
    return n == UINT64_MAX ? UINT64_MAX : n + 1;
}

uint64_t sim_clock_edge_index(const sim_clock *c, sim_time t)
{
    return clk_first_at_or_after(c, t);
}

static inline sim_time clk_next_edge(const sim_clock *c, sim_time t)
{
    if (!c || c->hz == 0) return t == 0 ? 0 : SIM_TIME_MAX;
    uint64_t n = clk_first_at_or_after(c, t);
    return n == UINT64_MAX ? SIM_TIME_MAX : clk_start(c, n);
}

static inline sim_time clk_after(const sim_clock *c, sim_time t, uint64_t cycles)
{
    if (!c || c->hz == 0) return t == 0 && cycles == 0 ? 0 : SIM_TIME_MAX;
    uint64_t n = clk_first_at_or_after(c, t);
    if (n == UINT64_MAX || cycles > UINT64_MAX - n) return SIM_TIME_MAX;
    return clk_start(c, n + cycles);
}

sim_time sim_clock_next_edge(const sim_clock *c, sim_time t)
{
    return clk_next_edge(c, t);
}

sim_time sim_clock_after(const sim_clock *c, sim_time t, uint64_t cycles)
{
    return clk_after(c, t, cycles);
}

void sim_clock_span(const sim_clock *c, sim_time t, uint64_t cycles, sim_time *start, sim_time *end)
{
    if (!c || c->hz == 0) {
        *start = clk_next_edge(c, t);
        *end = clk_after(c, t, cycles);
        return;
    }
    uint64_t n = clk_first_at_or_after(c, t);
    if (n == UINT64_MAX) {
        *start = *end = SIM_TIME_MAX;
        return;
    }
    *start = clk_start(c, n);
    *end = cycles > UINT64_MAX - n ? SIM_TIME_MAX : clk_start(c, n + cycles);
}

sim_time sim_clock_cycles_ps(const sim_clock *c, uint64_t cycles)
{
    if (!c || c->hz == 0) return cycles ? SIM_TIME_MAX : 0;
    return clk_sat(((clk_u128)cycles * SIM_PS_PER_S + c->hz - 1) / c->hz);
}
