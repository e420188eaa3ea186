/*
** tests/bench/bench_kernel.c -- the classic HOLD model on the event kernel.
** Each event is the earliest pending one; its handler schedules one new event
** at now + a random increment, so the pending count stays fixed. Increments
** come from a fixed-seed PRNG: exponential (mean 1 us, from a precomputed
** table so that log() is not charged to the kernel) and uniform on [0, 2 us).
** Each case runs three times (the machine is shared); the best and the median
** are printed, then the verdict against 20 M events/s at 64k pending.
**
**   bench_kernel                          the full table (about 10 s)
**   bench_kernel PENDING EVENTS exp|uni   one run, for profiling
*/
#include "sim/event.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "tests/bench/bench_clock.h"

#define MEAN_PS     1000000u        /* mean increment: 1 us */
#define EXP_TABLE   4096u           /* small enough to stay in L1 */
#define REPS        3
#define TARGET_MEVS 20.0

typedef struct hold {
    uint64_t rng;
    uint64_t left;                  /* events still to run before sim_stop */
    int      uniform;
    sim_time exp_inc[EXP_TABLE];
} hold;

/* splitmix64: tiny, fixed-seed, plenty for shuffling a queue. */
static uint64_t rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static sim_time hold_inc(hold *h)
{
    uint64_t r = rng_next(&h->rng);
    if (h->uniform) return (sim_time)(((r >> 32) * (2ull * MEAN_PS)) >> 32);
    return h->exp_inc[r & (EXP_TABLE - 1)];
}

static void hold_fn(sim_kernel *k, void *ctx, uint64_t arg)
{
    hold *h = ctx;
    (void)arg;
    sim_schedule(k, hold_inc(h), 0, hold_fn, h, 0);
    if (--h->left == 0) sim_stop(k);
}

/* One HOLD run: fill, warm up until the queue has its steady-state shape, then
** time `events` events. Returns the wall time of the timed part. */
static double run_hold(hold *h, size_t pending, uint64_t events, int uniform)
{
    sim_kernel *k = sim_create();
    if (!k) {
        fprintf(stderr, "bench_kernel: sim_create failed\n");
        exit(1);
    }
    h->rng = 12345;
    h->uniform = uniform;
    for (size_t i = 0; i < pending; i++)
        if (!sim_schedule(k, hold_inc(h), 0, hold_fn, h, 0)) {
            fprintf(stderr, "bench_kernel: %s\n", sim_error(k));
            exit(1);
        }
    h->left = pending < 1000000 ? 2 * pending : pending;
    sim_run(k, SIM_TIME_MAX);
    h->left = events;
    double t0 = bench_now();
    uint64_t ran = sim_run(k, SIM_TIME_MAX);
    double dt = bench_now() - t0;
    if (ran != events || sim_pending(k) != pending) {
        fprintf(stderr, "bench_kernel: ran %llu of %llu events, %zu pending of %zu\n",
                (unsigned long long)ran, (unsigned long long)events, sim_pending(k), pending);
        exit(1);
    }
    sim_destroy(k);
    return dt;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv)
{
    static hold h;
    uint64_t s = 777;
    for (unsigned i = 0; i < EXP_TABLE; i++) {
        double u = ((double)(rng_next(&s) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
        h.exp_inc[i] = (sim_time)(-log(u) * MEAN_PS);
    }
    if (argc == 4) {
        size_t pending = (size_t)strtoull(argv[1], NULL, 10);
        uint64_t events = strtoull(argv[2], NULL, 10);
        if (pending == 0 || events == 0) {
            fprintf(stderr, "usage: bench_kernel [PENDING EVENTS exp|uniform]\n");
            return 2;
        }
        int uni = argv[3][0] == 'u';
        double dt = run_hold(&h, pending, events, uni);
        printf("%-8s %9zu %10llu %8.3f %10.2f\n", uni ? "uniform" : "exp", pending,
               (unsigned long long)events, dt, (double)events / dt / 1e6);
        return 0;
    }
    if (argc != 1) {
        fprintf(stderr, "usage: bench_kernel [PENDING EVENTS exp|uniform]\n");
        return 2;
    }
    static const size_t sizes[] = { 1000, 65536, 1048576 };
    static const uint64_t events[] = { 10000000, 10000000, 3000000 };
    double at64k[2] = { 0, 0 };
    printf("HOLD model: pop the earliest event, schedule one at now + increment "
           "(mean %u ps); best and median of %d runs\n", MEAN_PS, REPS);
    printf("%-8s %9s %10s %8s %12s %12s\n", "incr", "pending", "events", "wall_s",
           "M_ev/s_best", "M_ev/s_med");
    for (int uni = 0; uni <= 1; uni++) {
        for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
            double dt[REPS];
            for (int r = 0; r < REPS; r++) dt[r] = run_hold(&h, sizes[i], events[i], uni);
            qsort(dt, REPS, sizeof dt[0], cmp_double);
            double best = (double)events[i] / dt[0] / 1e6;
            double med = (double)events[i] / dt[REPS / 2] / 1e6;
            printf("%-8s %9zu %10llu %8.3f %12.2f %12.2f\n", uni ? "uniform" : "exp", sizes[i],
                   (unsigned long long)events[i], dt[0], best, med);
            if (sizes[i] == 65536) at64k[uni] = best;
        }
    }
    double worst = at64k[0] < at64k[1] ? at64k[0] : at64k[1];
    printf("target: >= %.0f M events/s at 64k pending: %.2f (exp), %.2f (uniform) -> %s\n",
           TARGET_MEVS, at64k[0], at64k[1], worst >= TARGET_MEVS ? "PASS" : "FAIL");
    return 0;
}
