/*
** sim/link.h -- a bounded, latency-bearing connection between two components.
** A producer pushes messages; each becomes visible to the consumer `latency` ps
** later, and the link accepts at most `capacity` messages in flight or queued
** (back-pressure: push fails when full). Bandwidth is modelled by the producer
** (it decides when it may push again: sim_link_busy_until); width converts bytes
** to transfer time.
*/
#ifndef SIM_LINK_H
#define SIM_LINK_H

#include "sim/event.h"

typedef struct sim_msg {
    uint32_t type;                  /* meaning is the two ends' business */
    uint32_t bytes;                 /* payload size charged against bandwidth */
    uint64_t a, b;                  /* small arguments */
    void    *ptr;                   /* borrowed payload, never freed by the link */
} sim_msg;

typedef struct sim_link sim_link;

/* bytes_per_s == 0: no bandwidth limit (only latency). capacity >= 1. */
sim_link *sim_link_create(sim_kernel *k, const char *name, sim_time latency,
                          uint32_t capacity, uint64_t bytes_per_s);
void      sim_link_destroy(sim_link *l);
const char *sim_link_name(const sim_link *l);

/* Push at now; false (and nothing queued) when full. The message arrives at
** max(now, link free) + transfer(bytes) + latency; messages never reorder. */
bool      sim_link_push(sim_link *l, const sim_msg *m);
bool      sim_link_full(const sim_link *l);
/* Pop the oldest message that has arrived by now; false if none has. */
bool      sim_link_pop(sim_link *l, sim_msg *out);
/* Arrival time of the oldest queued message, SIM_TIME_MAX if empty. */
sim_time  sim_link_head_time(const sim_link *l);
size_t    sim_link_count(const sim_link *l);
/* Added by the implementation: when the link finishes transferring what has
** been pushed (>= now), i.e. when a message pushed now would start moving. */
sim_time  sim_link_busy_until(const sim_link *l);

/* Wake-ups: on_arrive runs (as an event) when a message becomes poppable;
** on_space runs when a push that failed could now succeed. */
void      sim_link_on_arrive(sim_link *l, sim_handler fn, void *ctx);
void      sim_link_on_space(sim_link *l, sim_handler fn, void *ctx);

/* Totals for reporting. */
uint64_t  sim_link_msgs(const sim_link *l);
uint64_t  sim_link_bytes(const sim_link *l);
sim_time  sim_link_full_ps(const sim_link *l);  /* time spent full (back-pressure) */

#endif
