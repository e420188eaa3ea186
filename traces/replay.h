/*
** traces/replay.h -- replaying a captured trace through the Voxelator API, on
** whatever machine the caller chooses (docs/trace-format.md, "Replay").
**
**   trace_replay *tr = trace_replay_open("ct_viewer.vxt", err, sizeof err);
**   trace_replay_callbacks cb = { my_create, my_frame, my_arg };
**   if (!trace_replay_run(tr, 0, -1, &cb, err, sizeof err)) ...;
**   trace_replay_close(tr);            // destroys the contexts it created
**
** The replay calls the API exactly as the application did: every recorded call
** with its recorded arguments and memory, so the same machine gives the same
** image, bit for bit, and the same statistics. Contexts come from the caller's
** create callback, which may pick another machine; when that machine's block
** edge differs from the capture's, volumes are re-blocked on the fly (exact
** only without skipped blocks: a skipped block's voxels then read as zeros).
** Calls that returned data (vxGetError, queries, vxReadPixels) are checked
** against their recorded results; differences are counted, not fatal.
**
** Frames first..last: the calls before `first` are replayed without drawing
** (no clear, draw, read-back, finish or swap), so the state they set is there
** when frame `first` begins; the machine's own state (caches) starts cold. The
** calls after the trace's last frame are replayed when `last` is that frame.
** A context the trace destroys is kept alive until trace_replay_close (or the
** next run), so the caller may still read its image and statistics.
**
** Not thread-safe: one trace_replay per thread.
*/
#ifndef TRACE_REPLAY_H
#define TRACE_REPLAY_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "api/voxelator.h"
#include "traces/trace_format.h"

typedef struct trace_replay trace_replay;

typedef struct trace_replay_callbacks {
    /* A context for a recorded (successful) vxCreateContext: the application's
    ** machine (may be NULL), drawable size and settings (NULL-terminated, may be
    ** NULL). Return NULL to fail the replay (vxCreateError() says why). NULL
    ** callback: vxCreateContext with the recorded arguments. */
    VXcontext *(*create)(void *arg, const char *machine, int width, int height,
                         const char *const *settings);
    /* After each replayed vxSwapBuffers of frames first..last, with the context
    ** that swapped (current) and the trace's frame number. May be NULL; not called
    ** for a swap made with no current context. */
    void (*frame)(void *arg, VXcontext *ctx, int frame);
    void *arg;
} trace_replay_callbacks;

typedef struct trace_replay_report {
    uint64_t records;           /* records replayed */
    uint64_t carried;           /* of which before the first frame (no drawing) */
    uint64_t frames;            /* frames replayed */
    uint64_t checks;            /* recorded results compared */
    uint64_t mismatches;        /* results that differed (first_mismatch says the first) */
    uint64_t error_mismatches;  /* of which vxGetError */
    uint64_t reblocked;         /* vxDrawVolume calls re-blocked for another block edge */
    uint64_t unknown_context;   /* calls on a context the trace never created */
    uint64_t work;              /* work counted against max_work */
    uint64_t memory;            /* bytes counted against max_memory at the end (peak: memory_peak) */
    uint64_t memory_peak;
    char     first_mismatch[400];
} trace_replay_report;

/* Resource limits, so that an untrusted trace cannot exhaust the machine
** (docs/trace-format.md, "Replay limits"). Exceeding one stops the run with an
** error naming the limit (by its field name), the record and its offset. */
typedef struct trace_replay_opts {
    /* Work the recorded calls may ask for, in all, over one trace_replay_run:
    ** a volume draw counts drawable pixels x samples per ray (the API's bound,
    ** VX_MAX_SAMPLES_PER_RAY) plus the volume's voxels and LUT entries; a clear
    ** or a read-back its pixels; triangles their count x drawable pixels. An
    ** upper bound, checked before each call. 0: no limit. */
    uint64_t max_work;
    /* Bytes the replay makes or asks for: each context's drawable (counted at
    ** TRACE_REPLAY_PIXEL_BYTES a pixel) and LUT, re-blocked volumes, buffers
    ** for read-backs and masks. A machine's own model state is not counted.
    ** 0: no limit. */
    uint64_t max_memory;
    /* Decoded trace bytes held at once (the reader's max_memory; bodies are at
    ** most this and 1 GiB). Used by trace_replay_open_opts only: a reader handed
    ** to trace_replay_open_reader_opts keeps its own. 0: the reader's default. */
    uint64_t max_trace_memory;
    /* Wall time of one trace_replay_run, in seconds, checked between records
    ** (a single call is bounded by max_work). 0: no limit. */
    double   max_seconds;
} trace_replay_opts;

#define TRACE_REPLAY_MAX_WORK         (UINT64_C(1) << 40)     /* ~1.1e12 */
#define TRACE_REPLAY_MAX_MEMORY       (UINT64_C(8) << 30)     /* 8 GiB */
#define TRACE_REPLAY_MAX_TRACE_MEMORY (UINT64_C(8) << 30)     /* 8 GiB, the reader's default */
#define TRACE_REPLAY_MAX_SECONDS      3600.0
#define TRACE_REPLAY_PIXEL_BYTES      48    /* RGBA and depth as doubles, and slack */

/* The defaults above. */
void          trace_replay_opts_default(trace_replay_opts *o);

/* Opens a trace (a cut-short one too: trace_replay_info(tr)->warning says where
** it ends, and the warning is printed on stderr), with the default limits.
** NULL with err. */
trace_replay *trace_replay_open(const char *path, char *err, size_t errlen);
/* The same with limits o (NULL: the defaults). */
trace_replay *trace_replay_open_opts(const char *path, const trace_replay_opts *o,
                                     char *err, size_t errlen);
/* The same over an open reader, which the replay takes over (closed with it). */
trace_replay *trace_replay_open_reader(trace_reader *r, char *err, size_t errlen);
trace_replay *trace_replay_open_reader_opts(trace_reader *r, const trace_replay_opts *o,
                                            char *err, size_t errlen);
void          trace_replay_close(trace_replay *tr);

const trace_info *trace_replay_info(const trace_replay *tr);
trace_reader *trace_replay_reader(trace_replay *tr);
int           trace_replay_frames(const trace_replay *tr);

/* Replays frames first..last (last = -1: to the end; a trace without frames
** replays whole with 0, -1). Returns 1, or 0 with err (a corrupt record, a
** context the callback could not create, a bad range): err names the record,
** its file offset and the reason. The thread's current context is restored. */
int           trace_replay_run(trace_replay *tr, int first, int last,
                               const trace_replay_callbacks *cb, char *err, size_t errlen);
const trace_replay_report *trace_replay_last_report(const trace_replay *tr);

/* During the create callback: the block edge of the machine the context was
** captured on (0 if the trace does not say). */
int           trace_replay_capture_block(const trace_replay *tr);

/* The RGBA8 image stored for a frame at capture time (VX_TRACE_IMAGES=1):
** rows bottom to top. False when the frame has none (or on a bad blob). */
bool          trace_replay_frame_image(trace_replay *tr, int frame, int *w, int *h,
                                       const uint8_t **rgba);

/* The whole drawable of ctx as RGBA8 (rows bottom to top, malloc'ed), read
** through its backend: no API call, so no error state changes. NULL if ctx is
** NULL or out of memory. Shared with the recorder (VX_TRACE_IMAGES). */
uint8_t      *trace_replay_read_image(VXcontext *ctx, int *w, int *h);

#endif
