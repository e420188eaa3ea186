/*
** sim/event.h -- the discrete-event kernel.
** Simulated time is integer picoseconds. Events are ordered by (time, priority,
** insertion sequence), so every run is deterministic. Nothing ticks per cycle:
** idle simulated time costs nothing.
*/
#ifndef SIM_EVENT_H
#define SIM_EVENT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef uint64_t sim_time;          /* picoseconds */
#define SIM_TIME_MAX UINT64_MAX
#define SIM_PS_PER_S 1000000000000ull

typedef struct sim_kernel sim_kernel;
typedef uint64_t sim_event_id;      /* 0 is never a valid id */

/* An event handler: ctx and arg are what was given to sim_schedule. */
typedef void (*sim_handler)(sim_kernel *k, void *ctx, uint64_t arg);

sim_kernel  *sim_create(void);
void         sim_destroy(sim_kernel *k);

/* Schedule fn(ctx, arg) at now+delay (or at absolute time `when`, which must be
** >= now). Lower priority values run first among events at the same time. */
sim_event_id sim_schedule(sim_kernel *k, sim_time delay, int priority,
                          sim_handler fn, void *ctx, uint64_t arg);
sim_event_id sim_schedule_at(sim_kernel *k, sim_time when, int priority,
                             sim_handler fn, void *ctx, uint64_t arg);
/* Cancel a pending event; false if it already ran or was cancelled. */
bool         sim_cancel(sim_kernel *k, sim_event_id id);
/* Move a pending event to absolute time `when` (>= now), keeping its priority;
** it gets a fresh sequence number. False if the event is not pending. */
bool         sim_reschedule(sim_kernel *k, sim_event_id id, sim_time when);

sim_time     sim_now(const sim_kernel *k);
size_t       sim_pending(const sim_kernel *k);
uint64_t     sim_events_run(const sim_kernel *k);   /* total handlers executed */
/* Time of the earliest pending event, SIM_TIME_MAX when none. */
sim_time     sim_next_time(const sim_kernel *k);

/* Run events with time <= until (SIM_TIME_MAX: until empty or stopped).
** Returns the number of events executed by this call. Time advances to the
** last executed event (not to `until`). */
uint64_t     sim_run(sim_kernel *k, sim_time until);
/* Execute exactly one event; false when none is pending. */
bool         sim_step(sim_kernel *k);
/* Ask a running sim_run to return after the current handler. */
void         sim_stop(sim_kernel *k);

/* Added by the kernel implementation (not part of the original contract). */
/* Why the last call that failed (returned 0/false) failed, e.g. "sim_schedule_at:
** time 5 ps is before now (10 ps)"; "" if nothing has failed. Modules built on
** the kernel (links) report their errors here too, via sim_set_error. */
const char  *sim_error(const sim_kernel *k);
/* The first overflow of simulated time: a delay that overflowed (refused, as
** sim_error says), or an event that ran at SIM_TIME_MAX, where saturated times
** end up; "" if none. Unlike sim_error it is kept for the kernel's life, so a model
** that stalls because an event could not be scheduled can say why. */
const char  *sim_overflow(const sim_kernel *k);
void         sim_set_error(sim_kernel *k, const char *fmt, ...)
                 __attribute__((format(printf, 2, 3)));
/* Tests only: tune the queue so rare paths run often. pour_max: buckets of at
** most this many events move to the front heap whole (default 64; 0 always
** splits); gen_limit: retire a slot when its generation reaches this (0: the
** default, 2^32-1); min_garbage: filter cancelled entries once more than this
** many (and more than the live count) accumulate (default 1024). */
void         sim_debug_limits(sim_kernel *k, uint32_t pour_max, uint32_t gen_limit,
                              size_t min_garbage);
/* Tests only: let `after` more internal allocations succeed, then fail one. */
void         sim_debug_fail_alloc(sim_kernel *k, uint32_t after);

#endif
