/*
** tests/fuzz/fuzz_replay.c -- libFuzzer harness for the replayer
** (traces/replay.h) on the float64 reference renderer.
**
**   make fuzz && build-fuzz/fuzz_replay tests/fuzz/replay traces/fuzz-corpus
**
** The input is opened as a trace with checksums off (so that mutations reach
** the records and the API behind the CRCs) and replayed whole on "reference"
** contexts, whatever machine the trace names, under small limits
** (trace_replay_opts): a hostile input stops with a limit error instead of
** making one execution slow. When the trace has two frames or more, the last
** frame is replayed once more on its own (the carried-state path). Checked:
** no crash, no leak, and every failure says what went wrong, naming the trace.
*/
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/voxelator.h"
#include "traces/replay.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static VXcontext *fz_create(void *arg, const char *machine, int w, int h, const char *const *settings)
{
    (void)arg;
    (void)machine;
    (void)settings;                 /* the reference's defaults: bounded memory per context */
    return vxCreateContext("reference", w, h, NULL);
}

static void fz_must_say(const char *err)
{
    if (strncmp(err, "fuzz: ", 6) != 0 || strlen(err) < 12) {
        fprintf(stderr, "fuzz_replay: a failed replay without a reason naming the trace: \"%s\"\n", err);
        abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    trace_reader_opts ro;
    trace_reader_opts_default(&ro);
    ro.verify = false;
    ro.max_body = 4u << 20;
    ro.max_memory = 16u << 20;
    char err[800];
    trace_reader *r = trace_reader_open_mem(data, size, "fuzz", &ro, err, sizeof err);
    if (!r)
        return 0;                   /* the reader's own harness checks its errors */
    trace_replay_opts o;
    trace_replay_opts_default(&o);
    o.max_work = 1u << 18;          /* e.g. a 64x64 drawable, 64 samples a ray */
    o.max_memory = 32u << 20;
    o.max_seconds = 2;
    trace_replay *tr = trace_replay_open_reader_opts(r, &o, err, sizeof err);
    if (!tr)
        return 0;
    trace_replay_callbacks cb = { fz_create, NULL, NULL };
    if (!trace_replay_run(tr, 0, -1, &cb, err, sizeof err))
        fz_must_say(err);
    int nf = trace_replay_frames(tr);
    if (nf >= 2 && !trace_replay_run(tr, nf - 1, nf - 1, &cb, err, sizeof err))
        fz_must_say(err);
    const trace_replay_report *rep = trace_replay_last_report(tr);
    if (rep->work > o.max_work || rep->memory_peak > o.max_memory) {
        fprintf(stderr, "fuzz_replay: the report says %llu work, %llu bytes: over the limits\n",
                (unsigned long long)rep->work, (unsigned long long)rep->memory_peak);
        abort();
    }
    trace_replay_close(tr);
    return 0;
}
