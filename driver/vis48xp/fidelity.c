/*
** driver/vis48xp/fidelity.c -- which frames a sampled run simulates in detail
** (see fidelity.h). A pure function of the frame number and the [run] keys, so
** the same run samples the same frames at any thread count.
*/
#include "driver/vis48xp/fidelity.h"

#include <math.h>

/* SplitMix64's finaliser: a well-mixed 64-bit hash. */
static uint64_t mix64(uint64_t z)
{
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* A uniform double in [0, 1) from h. */
static double unit(uint64_t h)
{
    return (double)(h >> 11) * 0x1.0p-53;
}

int drv_fidelity_frame_level(const drv_run_params *r, uint64_t n)
{
    if (r->fidelity != DRV_FID_SAMPLED)
        return r->fidelity;
    double f = r->sample_fraction;
    bool detailed;
    if (r->sampling == DRV_SAMPLING_RANDOM) {
        detailed = unit(mix64(mix64(r->sample_seed) ^ n)) < f;
    } else {
        /* Systematic: frame n is sampled when n f + u passes an integer, so one
        ** frame in every 1/f, from the offset u the seed picks. */
        double u = unit(mix64(r->sample_seed));
        detailed = floor((double)(n + 1) * f + u) > floor((double)n * f + u);
    }
    return detailed ? DRV_FID_DETAILED : DRV_FID_BLOCK;
}
