/*
** tests/bench/bench_fidelity.c -- run time against error, per fidelity level
** (run.fidelity; docs/fidelity.md). The set: every built-in scene (20 frames of
** its orbit) and every sample trace, each at every point of a small design
** space: 1, 2 and 4 volume chipsets, texture caches of 4, 16 and 64 MiB, the
** bus at 40 and 80 MHz. Each point runs timing only at every level, side by
** side in one process; detailed is the yardstick. Per level it prints the wall
** time, the speed-up over detailed measured in the same run, the mean and max
** frame-time error, the run's voxels/s error and the share of frames whose
** bottleneck matches; the sampled level also its estimate's error and how often
** its interval covers the detailed mean. Every row goes to a CSV
** (argument 1, default build/bench_fidelity.csv).
**
**   build/tests/bench/bench_fidelity [FILE.csv] [--quick]
**
** --quick: the default design point only (one point per scene and trace).
*/
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/voxelator.h"
#include "sim/cmd/scenes.h"
#include "tests/bench/bench_clock.h"
#include "traces/replay.h"

#define SCENE_FRAMES 20
#define MAX_FRAMES   512
#define NLEVELS      4

static const char *const levels[NLEVELS] = { "detailed", "block", "analytic", "sampled" };
static const char *const traces[] = {
    "traces/ct_viewer.vxt", "traces/classify_edit.vxt", "traces/mip_angio.vxt",
    "traces/mixed_geometry.vxt", "traces/partial_skip.vxt",
};

/* One run's frames, as the frame callback reads them. */
typedef struct run_rec {
    int    n;
    double t[MAX_FRAMES], voxels[MAX_FRAMES];
    char   bn[MAX_FRAMES][96];
    double est, lo, hi;             /* sampled: the last frame's estimate */
    int    has_est;
    int    sampled;                 /* the run is sampled: read its estimate */
    double wall;
    int    failed;
} run_rec;

static void on_frame(void *user, VXint frame)
{
    run_rec *r = user;
    if (r->n >= MAX_FRAMES)
        return;
    VXcounter c;
    int i = r->n++;
    r->t[i] = vxGetCounterByName(frame, "summary.sim_time_s", &c) ? c.d : 0;
    r->voxels[i] = vxGetCounterByName(frame, "summary.voxels_processed", &c) ? (double)c.u : 0;
    snprintf(r->bn[i], sizeof r->bn[i], "%s",
             vxGetCounterByName(frame, "summary.bottleneck", &c) ? c.s : "?");
    if (r->sampled && vxGetCounterByName(frame, "sampled.mean_frame_s", &c)) {
        r->est = c.d;
        r->lo = vxGetCounterByName(frame, "sampled.mean_frame_lo_s", &c) ? c.d : 0;
        r->hi = vxGetCounterByName(frame, "sampled.mean_frame_hi_s", &c) ? c.d : 0;
        r->has_est = vxGetCounterByName(frame, "sampled.interval", &c) && c.u;
        if (!r->has_est)
            r->has_est = -1;
    }
}

typedef struct point {
    int chipsets, cache_mib, bus_mhz;
} point;

static const char *const *settings(const point *p, int level, char buf[4][64], const char **out)
{
    snprintf(buf[0], 64, "volchip.chipsets=%d", p->chipsets);
    snprintf(buf[1], 64, "texchip.ram=%dMiB", p->cache_mib);
    snprintf(buf[2], 64, "bus.clock=%dMHz", p->bus_mhz);
    snprintf(buf[3], 64, "run.fidelity=%s", levels[level]);
    out[0] = "run.image=false";
    for (int i = 0; i < 4; i++)
        out[i + 1] = buf[i];
    out[5] = NULL;
    return out;
}

/* The trace's contexts get the point's machine, whatever was recorded. */
typedef struct trace_arg {
    const char *const *sets;
    run_rec           *rec;
    VXcontext         *ctx;             /* the last context the trace created */
} trace_arg;

static VXcontext *trace_create(void *arg, const char *machine, int w, int h, const char *const *recorded)
{
    (void)machine;
    (void)recorded;
    trace_arg *ta = arg;
    VXcontext *ctx = vxCreateContext("vis48xp", w, h, ta->sets);
    if (ctx)
        ta->ctx = ctx;
    return ctx;
}

static void run_trace(const char *path, const char *const *sets, run_rec *r, int sampled)
{
    char err[600];
    memset(r, 0, sizeof *r);
    r->sampled = sampled;
    trace_replay *tr = trace_replay_open(path, err, sizeof err);
    if (!tr) {
        fprintf(stderr, "bench_fidelity: %s\n", err);
        r->failed = 1;
        return;
    }
    trace_arg ta = { sets, r, NULL };
    trace_replay_callbacks cb = { trace_create, NULL, &ta };
    double t0 = bench_now();
    if (!trace_replay_run(tr, 0, -1, &cb, err, sizeof err)) {
        fprintf(stderr, "bench_fidelity: %s: %s\n", path, err);
        r->failed = 1;
    }
    /* Every frame closed, then read (the traces hold fewer than the 64 kept). */
    if (ta.ctx) {
        vxMakeCurrent(ta.ctx);
        vxFinish();
        r->wall = bench_now() - t0;
        for (VXint f = 0; f < vxGetFrameCount(); f++)
            on_frame(r, f);
    }
    trace_replay_close(tr);
}

static void run_scene(const char *name, vxs_scene *sc, const vxs_scene_info *info, const char *const *sets,
                      run_rec *r, int sampled)
{
    memset(r, 0, sizeof *r);
    r->sampled = sampled;
    VXcontext *ctx = vxCreateContext("vis48xp", info->width, info->height, sets);
    if (!ctx) {
        fprintf(stderr, "bench_fidelity: %s: %s\n", name, vxCreateError());
        r->failed = 1;
        return;
    }
    vxMakeCurrent(ctx);
    vxFrameCallback(on_frame, r);
    double t0 = bench_now();
    for (int f = 0; f < SCENE_FRAMES; f++) {
        vxs_scene_frame(sc, f, SCENE_FRAMES);
        vxSwapBuffers();
    }
    vxFinish();
    r->wall = bench_now() - t0;
    if (vxGetError() != VX_NO_ERROR)
        r->failed = 1;
    vxMakeCurrent(NULL);
    vxDestroyContext(ctx);
}

/* The totals of one level over the set. */
typedef struct level_sum {
    double wall, err_sum, err_max, vps_err_sum, est_err_sum;
    long   frames, agree, runs, covered, with_interval;
} level_sum;

static void compare(const run_rec *d, const run_rec *r, int level, level_sum *ls, FILE *csv,
                    const char *casename, const point *p)
{
    if (d->failed || r->failed || d->n != r->n || d->n == 0) {
        fprintf(stderr, "bench_fidelity: %s (%d chipsets, %d MiB, %d MHz) %s: %d frames against %d\n",
                casename, p->chipsets, p->cache_mib, p->bus_mhz, levels[level], r->n, d->n);
        ls->runs++;
        return;
    }
    double emax = 0, esum = 0, td = 0, tr = 0, vox = 0;
    long agree = 0;
    for (int i = 0; i < d->n; i++) {
        double e = d->t[i] > 0 ? fabs(r->t[i] / d->t[i] - 1) : (r->t[i] > 0);
        esum += e;
        emax = e > emax ? e : emax;
        agree += strcmp(d->bn[i], r->bn[i]) == 0;
        td += d->t[i];
        tr += r->t[i];
        vox += d->voxels[i];
    }
    double vd = td > 0 ? vox / td : 0, vr = tr > 0 ? vox / tr : 0;
    double verr = vd > 0 ? fabs(vr / vd - 1) : 0;
    double est_err = -1;
    int covered = -1;
    if (level == 3 && r->has_est) {
        double mean_d = td / d->n;
        est_err = mean_d > 0 ? fabs(r->est / mean_d - 1) : 0;
        if (r->has_est > 0) {
            covered = mean_d >= r->lo * (1 - 1e-12) && mean_d <= r->hi * (1 + 1e-12);
            ls->with_interval++;
            ls->covered += covered;
        }
        ls->est_err_sum += est_err;
    }
    ls->wall += r->wall;
    ls->err_sum += esum;
    ls->err_max = emax > ls->err_max ? emax : ls->err_max;
    ls->vps_err_sum += verr;
    ls->frames += d->n;
    ls->agree += agree;
    ls->runs++;
    fprintf(csv, "%s,%d,%d,%d,%s,%d,%.6f,%.3f,%.6f,%.6f,%.6f,%.4f,%.6f,%d\n", casename, p->chipsets,
            p->cache_mib, p->bus_mhz, levels[level], d->n, r->wall, r->wall > 0 ? d->wall / r->wall : 0,
            esum / d->n, emax, verr, (double)agree / d->n, est_err, covered);
}

int main(int argc, char **argv)
{
    const char *csv_path = "build/bench_fidelity.csv";
    int quick = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0)
            quick = 1;
        else
            csv_path = argv[i];
    }
    FILE *csv = fopen(csv_path, "w");
    if (!csv) {
        perror(csv_path);
        return 1;
    }
    fprintf(csv, "case,chipsets,cache_mib,bus_mhz,fidelity,frames,wall_s,speedup,mean_err,max_err,"
                 "vps_err,bottleneck_agree,estimate_err,covered\n");
    static const int chips[] = { 1, 2, 4 }, caches[] = { 4, 16, 64 }, buses[] = { 40, 80 };
    point pts[18];
    int npts = 0;
    if (quick)
        pts[npts++] = (point){ 1, 32, 40 };
    else
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                for (int c = 0; c < 2; c++)
                    pts[npts++] = (point){ chips[a], caches[b], buses[c] };
    level_sum ls[NLEVELS];
    memset(ls, 0, sizeof ls);
    static run_rec rec[NLEVELS];
    int ncases = (int)vxs_scene_count() + (int)(sizeof traces / sizeof traces[0]);
    printf("bench_fidelity: %d cases x %d design points, timing only, levels side by side\n", ncases, npts);
    /* A context for the scenes' block size (every point shares it). */
    VXcontext *probe = vxCreateContext("vis48xp", 64, 64, (const char *const[]){ "run.image=false", NULL });
    if (!probe) {
        fprintf(stderr, "bench_fidelity: %s\n", vxCreateError());
        return 1;
    }
    vxMakeCurrent(probe);
    for (int ci = 0; ci < ncases; ci++) {
        int is_scene = ci < (int)vxs_scene_count();
        const vxs_scene_info *info = is_scene ? vxs_scene_at((size_t)ci) : NULL;
        const char *name = is_scene ? info->name : traces[ci - (int)vxs_scene_count()];
        vxs_scene *sc = NULL;
        if (is_scene) {
            char err[256];
            vxMakeCurrent(probe);
            sc = vxs_scene_create(name, 1, err, sizeof err);
            if (!sc) {
                fprintf(stderr, "bench_fidelity: %s: %s\n", name, err);
                return 1;
            }
        }
        for (int pi = 0; pi < npts; pi++) {
            for (int lv = 0; lv < NLEVELS; lv++) {
                char buf[4][64];
                const char *sets[6];
                settings(&pts[pi], lv, buf, sets);
                if (is_scene)
                    run_scene(name, sc, info, sets, &rec[lv], lv == 3);
                else
                    run_trace(name, sets, &rec[lv], lv == 3);
            }
            for (int lv = 0; lv < NLEVELS; lv++)
                compare(&rec[0], &rec[lv], lv, &ls[lv], csv, name, &pts[pi]);
        }
        vxs_scene_destroy(sc);
    }
    vxMakeCurrent(NULL);
    vxDestroyContext(probe);
    fclose(csv);
    printf("%-9s %9s %9s %11s %9s %10s %10s\n", "level", "wall s", "speed-up", "mean error", "max error",
           "voxels/s", "bottleneck");
    for (int lv = 0; lv < NLEVELS; lv++) {
        level_sum *l = &ls[lv];
        double sp = l->wall > 0 ? ls[0].wall / l->wall : 0;
        double mean = l->frames ? l->err_sum / l->frames : 0, agree = l->frames ? (double)l->agree / l->frames : 0;
        printf("%-9s %9.3f %8.1fx %10.2f%% %8.2f%% %9.2f%% %9.1f%%\n", levels[lv], l->wall, sp, 100 * mean,
               100 * l->err_max, 100 * (l->runs ? l->vps_err_sum / l->runs : 0), 100 * agree);
    }
    for (int lv = 1; lv < NLEVELS; lv++) {
        level_sum *l = &ls[lv];
        printf("%s: %.1fx faster, mean error %.1f%%, max %.1f%%, bottleneck %.0f%%", levels[lv],
               l->wall > 0 ? ls[0].wall / l->wall : 0, 100 * (l->frames ? l->err_sum / l->frames : 0),
               100 * l->err_max, 100 * (l->frames ? (double)l->agree / l->frames : 0));
        if (lv == 3)
            printf("; estimate of the mean frame time %.1f%% off on average, interval covers it in %ld of %ld runs",
                   100 * (l->runs ? l->est_err_sum / l->runs : 0), l->covered, l->with_interval);
        printf("\n");
    }
    printf("rows: %s\n", csv_path);
    return 0;
}
