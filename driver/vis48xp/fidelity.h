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
#include "sim/stats.h"

/* The level frame n runs at: the run's own, or under sampled detailed for the
** first frame and the frames of the sample (run.sampling, run.sample_fraction,
** run.sample_seed) and block for the others. */
int drv_fidelity_frame_level(const drv_run_params *r, uint64_t n);

#endif

/* ---- run.fidelity=sampled: the estimate of the run's mean frame time ----
** The first frame (an empty cache, an idle pipeline: unlike any other) is a
** stratum of its own and always detailed (a take-all stratum); of the others,
** the n of the sample are detailed: y_i. Every frame also has a control x_i
** (its time under the analytic model fed beside the event simulation). Over
** the N_B frames after the first, the ratio estimator (Cochran, Sampling
** Techniques, 6.3 and 5A for the strata):
**   mean = (y_first + R X_B) / N,  R = sum y_i / sum x_i over the sample,
**   var  = (N_B / N)^2 (1 - n/N_B) / n * sum (y_i - R x_i)^2 / (n - 1) * (xbar_B / xbar_n)^2
** with Student's t at n - 1 degrees of freedom (docs/fidelity.md). */
typedef struct drv_sampled {
    uint64_t frames;                /* N */
    uint64_t certain;               /* frames of the take-all stratum (the first) */
    double   sum_y_certain;         /* their detailed times */
    double   sum_x_certain;         /* and their controls */
    double   sum_x_rest;            /* the controls of every other frame (X_B) */
    double   sum_voxels;            /* voxels processed, every frame */
    double  *x, *y;                 /* the sample's controls and detailed times */
    size_t   n, cap;
} drv_sampled;

typedef struct drv_sampled_est {
    uint64_t frames, detailed;      /* N, and the frames run detailed (the first and the sample) */
    bool     interval;              /* false: fewer than 2 detailed frames in the sample, no interval */
    double   mean_s, lo_s, hi_s;    /* the mean frame time and its interval (lo = hi = mean
                                       when every frame was detailed; both 0 without an interval) */
    double   vps, vps_lo, vps_hi;   /* voxels/s over the run: voxels / (N mean); its interval */
} drv_sampled_est;

/* Add the next frame's figures: whether it ran detailed, whether it is of the
** take-all stratum, x its control, y its simulated time, voxels its processed
** voxels. False when out of memory: the frame then counts in N but not in the
** sample. */
bool drv_sampled_add(drv_sampled *s, bool detailed, bool certain, double x, double y, double voxels);
void drv_sampled_estimate(const drv_sampled *s, double confidence, drv_sampled_est *out);
void drv_sampled_free(drv_sampled *s);
/* Student's t quantile: P(T <= t) = p at df degrees of freedom (df >= 1, 0 < p < 1). */
double drv_student_t_quantile(double p, double df);
/* The estimate's keys (sampled.*, docs/stats.md) into a frame's report. */
void drv_sampled_report(stats *s, const drv_sampled_est *e, double confidence);
