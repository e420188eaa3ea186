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
** frames of the sample (run.sampling, run.sample_fraction, run.sample_seed)
** and block for the others. */
int drv_fidelity_frame_level(const drv_run_params *r, uint64_t n);

#endif

/* ---- run.fidelity=sampled: the estimate of the run's mean frame time ----
** Frames of the sample (n of the N so far) are simulated detailed: y_i; every
** frame also has a control x_i (the analytic model's time for it, or 1 where
** there is none). The ratio estimator (Cochran, Sampling Techniques, 6.3)
**   mean = R xbar_N,  R = sum y_i / sum x_i over the sample,
**   var  = (1 - n/N) / n * sum (y_i - R x_i)^2 / (n - 1)
** with Student's t at n - 1 degrees of freedom: with x = 1 it is SMARTS's
** sample mean and its interval (docs/fidelity.md). */
typedef struct drv_sampled {
    uint64_t frames;                /* N */
    double   sum_x_all;             /* over every frame */
    double   sum_voxels;            /* voxels processed, every frame */
    double  *x, *y;                 /* the sample's controls and detailed times */
    size_t   n, cap;
} drv_sampled;

typedef struct drv_sampled_est {
    uint64_t frames, detailed;      /* N, n */
    bool     interval;              /* false: fewer than 2 detailed frames, no interval */
    double   mean_s, lo_s, hi_s;    /* the mean frame time and its interval (lo = hi = mean
                                       when n = N; both 0 without an interval) */
    double   vps, vps_lo, vps_hi;   /* voxels/s over the run: voxels / (N mean); its interval */
} drv_sampled_est;

/* Add frame i's figures: x its control, y its simulated time (used when
** detailed), voxels its processed voxels. False when out of memory: the frame
** then counts in N but not in the sample. */
bool drv_sampled_add(drv_sampled *s, bool detailed, double x, double y, double voxels);
void drv_sampled_estimate(const drv_sampled *s, double confidence, drv_sampled_est *out);
void drv_sampled_free(drv_sampled *s);
/* Student's t quantile: P(T <= t) = p at df degrees of freedom (df >= 1, 0 < p < 1). */
double drv_student_t_quantile(double p, double df);
/* The estimate's keys (sampled.*, docs/stats.md) into a frame's report. */
void drv_sampled_report(stats *s, const drv_sampled_est *e, double confidence);
