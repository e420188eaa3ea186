/*
** tests/bench/bench_trace.c -- what reading a trace costs against replaying it.
** For each sample trace (traces/NAME.vxt): "read" opens it and reads everything a
** replay reads (every record decoded, every blob chunk CRC-checked,
** decompressed and hash-verified), from a cold reader; "replay" is
** trace_replay_run on a fresh open of the trace, reading included, on the
** reference renderer, on the simulated board (vis48xp, run.image=true) and,
** for information, on the board timing only (run.image=false). Best of 5.
** The target: reading costs under 5% of the replay on the reference and on
** the board with images. Run from the repository root (make bench).
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "traces/replay.h"
#include "traces/trace_format.h"
#include "tests/bench/bench_clock.h"

#define REPS        5
#define TARGET_PCT  5.0

static const char *const traces[] = {
    "traces/ct_viewer.vxt", "traces/classify_edit.vxt", "traces/mip_angio.vxt",
    "traces/mixed_geometry.vxt", "traces/partial_skip.vxt",
};

/* Everything a replay reads, from a fresh reader; seconds, -1 on error. */
static double read_once(const char *path, uint64_t *bytes_out)
{
    char err[600];
    double t0 = bench_now();
    trace_reader *r = trace_reader_open(path, NULL, err, sizeof err);
    if (!r) {
        fprintf(stderr, "bench_trace: %s\n", err);
        return -1;
    }
    trace_call c;
    int got;
    uint64_t bytes = 0;
    while ((got = trace_reader_next(r, &c)) == 1)
        for (uint32_t k = 0; k < c.nblobs; k++) {
            const void *d;
            size_t n;
            if (!trace_reader_blob(r, c.blobs[k], &d, &n)) {
                got = -1;
                break;
            }
            bytes += n;
        }
    double t = bench_now() - t0;
    if (got < 0)
        fprintf(stderr, "bench_trace: %s\n", trace_reader_error(r));
    trace_reader_close(r);
    *bytes_out = bytes;
    return got < 0 ? -1 : t;
}

typedef struct machine {
    const char        *name;
    const char *const *set;
} machine;

static VXcontext *create(void *arg, const char *m, int w, int h, const char *const *set)
{
    const machine *mc = arg;
    (void)m;
    (void)set;
    return vxCreateContext(mc->name, w, h, mc->set);
}

static double replay_once(const char *path, const machine *mc)
{
    char err[800];
    trace_replay *tr = trace_replay_open(path, err, sizeof err);
    if (!tr) {
        fprintf(stderr, "bench_trace: %s\n", err);
        return -1;
    }
    trace_replay_callbacks cb = { create, NULL, (void *)mc };
    double t0 = bench_now();
    int ok = trace_replay_run(tr, 0, -1, &cb, err, sizeof err);
    double t = bench_now() - t0;
    trace_replay_close(tr);
    if (!ok) {
        fprintf(stderr, "bench_trace: %s\n", err);
        return -1;
    }
    return t;
}

static double best(double *v)
{
    double b = v[0];
    for (int k = 1; k < REPS; k++)
        if (v[k] >= 0 && (b < 0 || v[k] < b))
            b = v[k];
    return b;
}

int main(void)
{
    static const char *const img[] = { "run.image=true", NULL };
    static const char *const timing[] = { "run.image=false", NULL };
    const machine machines[3] = { { "reference", NULL }, { "vis48xp", img }, { "vis48xp", timing } };
    printf("reading a trace (open, decode every record, decompress and verify every blob) against\n"
           "replaying it (reading included); best of %d, milliseconds\n", REPS);
    printf("%-26s %8s %10s %8s | %9s %6s | %9s %6s | %9s %6s\n", "trace", "bytes", "app bytes", "read",
           "reference", "share", "vis48xp", "share", "timing", "share");
    double worst = 0;
    int failed = 0;
    for (size_t k = 0; k < sizeof traces / sizeof traces[0]; k++) {
        double rd[REPS], rp[3][REPS];
        uint64_t app = 0;
        for (int r = 0; r < REPS; r++)
            rd[r] = read_once(traces[k], &app);
        for (int m = 0; m < 3; m++)
            for (int r = 0; r < REPS; r++)
                rp[m][r] = replay_once(traces[k], &machines[m]);
        double tr = best(rd), t[3];
        for (int m = 0; m < 3; m++)
            t[m] = best(rp[m]);
        if (tr < 0 || t[0] < 0 || t[1] < 0 || t[2] < 0) {
            failed = 1;
            continue;
        }
        trace_reader *r = trace_reader_open(traces[k], NULL, NULL, 0);
        uint64_t size = r ? trace_reader_info(r)->file_size : 0;
        trace_reader_close(r);
        double share[3];
        for (int m = 0; m < 3; m++)
            share[m] = 100.0 * tr / t[m];
        for (int m = 0; m < 2; m++)
            if (share[m] > worst)
                worst = share[m];
        printf("%-26s %8llu %10llu %8.3f | %9.2f %5.2f%% | %9.2f %5.2f%% | %9.2f %5.2f%%\n", traces[k],
               (unsigned long long)size, (unsigned long long)app, tr * 1e3, t[0] * 1e3, share[0],
               t[1] * 1e3, share[1], t[2] * 1e3, share[2]);
    }
    if (failed)
        printf("some traces could not be read or replayed (run from the repository root)\n");
    printf("target: reading < %.0f%% of the replay (reference, vis48xp with images): worst %.2f%% -> %s\n",
           TARGET_PCT, worst, !failed && worst < TARGET_PCT ? "PASS" : "FAIL");
    return failed;
}
