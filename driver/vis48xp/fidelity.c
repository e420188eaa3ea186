/*
** driver/vis48xp/fidelity.c -- which frames a sampled run simulates in detail
** (see fidelity.h). A pure function of the frame number and the [run] keys, so
** the same run samples the same frames at any thread count.
*/
#include "driver/vis48xp/fidelity.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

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
    if (n == 0)
        return DRV_FID_DETAILED;    /* the take-all stratum: the cold first frame */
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

/* ---- the sampled level's estimate ---- */

bool drv_sampled_add(drv_sampled *s, bool detailed, bool certain, double x, double y, double voxels)
{
    s->frames++;
    s->sum_voxels += voxels;
    if (certain) {
        s->certain++;
        s->sum_y_certain += y;
        s->sum_x_certain += x;
        return true;
    }
    s->sum_x_rest += x;
    if (!detailed)
        return true;
    if (s->n == s->cap) {
        size_t cap = s->cap ? 2 * s->cap : 64;
        double *nx = realloc(s->x, cap * sizeof *nx);
        double *ny = nx ? realloc(s->y, cap * sizeof *ny) : NULL;
        if (nx)
            s->x = nx;
        if (!ny)
            return false;   /* the frame leaves the sample: a smaller one, still sound */
        s->y = ny;
        s->cap = cap;
    }
    s->x[s->n] = x;
    s->y[s->n] = y;
    s->n++;
    return true;
}

void drv_sampled_free(drv_sampled *s)
{
    free(s->x);
    free(s->y);
    memset(s, 0, sizeof *s);
}

/* The continued fraction of the incomplete beta function (Lentz's method). */
static double beta_cf(double a, double b, double x)
{
    const double tiny = 1e-300;
    double qab = a + b, qap = a + 1, qam = a - 1, c = 1, d = 1 - qab * x / qap;
    d = fabs(d) < tiny ? tiny : d;
    d = 1 / d;
    double h = d;
    for (int m = 1; m <= 300; m++) {
        int m2 = 2 * m;
        double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1 + aa * d;
        d = fabs(d) < tiny ? tiny : d;
        c = 1 + aa / c;
        c = fabs(c) < tiny ? tiny : c;
        d = 1 / d;
        h *= d * c;
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1 + aa * d;
        d = fabs(d) < tiny ? tiny : d;
        c = 1 + aa / c;
        c = fabs(c) < tiny ? tiny : c;
        d = 1 / d;
        double del = d * c;
        h *= del;
        if (fabs(del - 1) < 1e-15)
            break;
    }
    return h;
}

/* The regularised incomplete beta function I_x(a, b). */
static double beta_inc(double a, double b, double x)
{
    if (x <= 0)
        return 0;
    if (x >= 1)
        return 1;
    double lbt = lgamma(a + b) - lgamma(a) - lgamma(b) + a * log(x) + b * log(1 - x);
    double bt = exp(lbt);
    if (x < (a + 1) / (a + b + 2))
        return bt * beta_cf(a, b, x) / a;
    return 1 - bt * beta_cf(b, a, 1 - x) / b;
}

/* P(T <= t) for Student's t at df degrees of freedom. */
static double student_cdf(double t, double df)
{
    double p = 0.5 * beta_inc(0.5 * df, 0.5, df / (df + t * t));
    return t > 0 ? 1 - p : p;
}

double drv_student_t_quantile(double p, double df)
{
    if (!(p > 0 && p < 1) || !(df >= 1))
        return NAN;
    if (p == 0.5)
        return 0;
    double lo = -1, hi = 1;
    while (student_cdf(lo, df) > p)
        lo *= 2;
    while (student_cdf(hi, df) < p)
        hi *= 2;
    for (int i = 0; i < 200 && hi - lo > 1e-12 * (1 + fabs(lo)); i++) {
        double mid = 0.5 * (lo + hi);
        if (student_cdf(mid, df) < p)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

void drv_sampled_estimate(const drv_sampled *s, double confidence, drv_sampled_est *out)
{
    memset(out, 0, sizeof *out);
    out->frames = s->frames;
    out->detailed = s->certain + s->n;
    if (s->frames == 0)
        return;
    double N = (double)s->frames, NB = (double)(s->frames - s->certain), n = (double)s->n;
    double sx = 0, sy = 0;
    for (size_t i = 0; i < s->n; i++) {
        sx += s->x[i];
        sy += s->y[i];
    }
    double half = INFINITY, mean;
    if (NB == 0 || n == NB) {
        mean = (s->sum_y_certain + sy) / N;             /* every frame detailed */
        half = 0;
    } else if (s->n == 0) {
        /* no sample yet: the ratio of the detailed frames there are (the first) */
        double R = s->sum_x_certain > 0 ? s->sum_y_certain / s->sum_x_certain : 0;
        mean = (s->sum_y_certain + R * s->sum_x_rest) / N;
    } else {
        double R = sx > 0 ? sy / sx : 0;
        mean = (s->sum_y_certain + R * s->sum_x_rest) / N;
        if (s->n >= 2) {
            double ss = 0;
            for (size_t i = 0; i < s->n; i++) {
                double e = s->y[i] - R * s->x[i];
                ss += e * e;
            }
            double scale = sx > 0 ? (s->sum_x_rest / NB) / (sx / n) : 1;
            double var = (NB / N) * (NB / N) * (1 - n / NB) / n * ss / (n - 1) * scale * scale;
            half = drv_student_t_quantile(0.5 + 0.5 * confidence, n - 1) * sqrt(var);
        }
    }
    out->mean_s = mean;
    double v = s->sum_voxels / N;
    out->vps = mean > 0 ? v / mean : 0;
    if (!isfinite(half))
        return;
    out->interval = true;
    out->lo_s = mean - half > 0 ? mean - half : 0;
    out->hi_s = mean + half;
    out->vps_lo = out->hi_s > 0 ? v / out->hi_s : 0;
    out->vps_hi = out->lo_s > 0 ? v / out->lo_s : 0;
}

void drv_sampled_report(stats *s, const drv_sampled_est *e, double confidence)
{
    stats_set_u64(s, "sampled.frames", e->frames, "count", "frames of the run so far (N)");
    stats_set_u64(s, "sampled.frames_detailed", e->detailed, "count",
                  "of those, frames simulated detailed (the sample, n)");
    stats_set_f64(s, "sampled.confidence", confidence, "fraction", "the intervals' confidence level");
    stats_set_f64(s, "sampled.mean_frame_s", e->mean_s, "s",
                  "estimate of the detailed run's mean frame time over the N frames (ratio estimator)");
    stats_set_u64(s, "sampled.interval", e->interval ? 1 : 0, "bool",
                  "1 when there is an interval (at least 2 detailed frames after the first); the ends are 0 otherwise");
    stats_set_f64(s, "sampled.mean_frame_lo_s", e->lo_s, "s", "its interval's lower end");
    stats_set_f64(s, "sampled.mean_frame_hi_s", e->hi_s, "s", "its interval's upper end");
    stats_set_f64(s, "sampled.voxels_per_s", e->vps, "voxels/s",
                  "estimate of the detailed run's voxels/s: voxels processed / (N x mean frame time)");
    stats_set_f64(s, "sampled.voxels_per_s_lo", e->vps_lo, "voxels/s", "its interval's lower end");
    stats_set_f64(s, "sampled.voxels_per_s_hi", e->vps_hi, "voxels/s",
                  "its interval's upper end (0 when the frame time's lower end is 0)");
}
