/*
** sim/frames.h -- the frame ledger every timed machine shares: which frames are
** open, which work items each still waits for, and the closed frames' reports.
**
** A frame is everything the application issues up to its vxSwapBuffers. It
** closes when it is swapped and its last work item (a draw, a triangle batch, a
** clear) has finished, and frames close in order: a pipelined machine lets the
** host issue frame n+1 while frame n still runs, but frame n+1 never closes
** first. At each close the machine writes the frame's report (report op) into a
** fresh statistics registry, which the ledger keeps and hands to the callback.
** It keeps the most recent `keep` reports (a ring), so memory stays bounded on
** runs of any length; a tool that wants every frame takes each from the callback.
**
** Invariants: open frames are numbered next_frame, next_frame + 1, ...; the last
** one is the frame being issued, never swapped; only the oldest can close.
** Closing is not re-entrant: a close that finishes further work (a report op that
** runs the models) cannot close a frame inside another.
** Out of memory: a frame that cannot open leaves the issuing frame open (later
** calls add to it); a report that cannot be stored is dropped, the frame still
** closes and the windows still reset, so the timeline stays right.
*/
#ifndef SIM_FRAMES_H
#define SIM_FRAMES_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sim/stats.h"

typedef struct sim_frame {
    uint64_t number;                /* 0-based */
    size_t   outstanding;           /* work items issued and not finished */
    bool     swapped;               /* vxSwapBuffers issued */
    void    *info;                  /* the machine's per-frame record (info_size bytes) */
} sim_frame;

typedef struct sim_ledger_ops {
    size_t info_size;               /* bytes of sim_frame.info, zeroed at open */
    /* A new frame opened (fill its info). May be NULL. */
    void (*open)(void *owner, sim_frame *f);
    /* The oldest frame closes now: write its report into s (empty). */
    void (*report)(void *owner, sim_frame *f, stats *s);
    /* After a close: start every model's measurement window for the next frame. */
    void (*reset)(void *owner);
} sim_ledger_ops;

typedef void (*sim_frame_fn)(void *ctx, uint64_t frame, const stats *s);

typedef struct sim_ledger sim_ledger;

/* The ledger with frame 0 open, keeping the last `keep` closed frames' reports
** (0: every one, for tests and tools that ask); NULL without memory. ops and
** owner are borrowed. */
sim_ledger *sim_ledger_create(const sim_ledger_ops *ops, void *owner, size_t keep);
void        sim_ledger_destroy(sim_ledger *l);

/* The frame the application is issuing into. */
sim_frame  *sim_ledger_issuing(sim_ledger *l);
/* An open frame by number, or NULL (closed, or not yet opened). */
sim_frame  *sim_ledger_frame(sim_ledger *l, uint64_t number);
/* vxSwapBuffers: the issuing frame is swapped, the next opens, and every leading
** frame that is complete closes. False if the next frame could not open. */
bool        sim_ledger_swap(sim_ledger *l);
/* One work item of `frame` has finished: closes what became complete. */
void        sim_ledger_item_done(sim_ledger *l, uint64_t frame);
/* Close every leading frame that is swapped and complete. */
void        sim_ledger_try_close(sim_ledger *l);

/* Frames closed so far, and frame i's report: NULL when i is not closed yet or
** no longer kept (i < sim_ledger_oldest). */
size_t       sim_ledger_count(const sim_ledger *l);
size_t       sim_ledger_oldest(const sim_ledger *l);
const stats *sim_ledger_at(const sim_ledger *l, size_t i);
void         sim_ledger_set_callback(sim_ledger *l, sim_frame_fn fn, void *ctx);

#endif
