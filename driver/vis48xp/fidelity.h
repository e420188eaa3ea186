/*
** driver/vis48xp/fidelity.h -- the run's fidelity levels (run.fidelity;
** docs/fidelity.md): which level each frame runs at, and the sampled level's
** estimate of the run's mean frame time with its confidence interval.
*/
#ifndef DRV_FIDELITY_H
#define DRV_FIDELITY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "driver/vis48xp/machine.h"

/* The level frame n runs at: the run's own, or under sampled detailed for the
** frames of the sample (run.sampling, run.sample_fraction, run.sample_seed)
** and block for the others. */
int drv_fidelity_frame_level(const drv_run_params *r, uint64_t n);

#endif
