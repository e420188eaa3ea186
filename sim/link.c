/*
** sim/link.c -- bounded FIFO links with latency and optional bandwidth.
**
** A pushed message starts transferring when the link is free (the previous
** message has finished), takes ceil(bytes * 1e12 / bytes_per_s) ps, and becomes
** poppable `latency` ps after that; so arrivals are in push order. Capacity
** counts messages in flight and queued alike: a full link refuses pushes
** (back-pressure) and remembers to wake the producer when a pop makes room.
** Wake-ups are ordinary kernel events at priority 0, so they interleave with
** the models' own events deterministically.
*/
#include "sim/link.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct lk_entry {
    sim_msg      m;
    sim_time     arrive;
    sim_event_id wake;          /* its on_arrive event, 0 if none */
} lk_entry;

struct sim_link {
    sim_kernel  *k;
    char         name[64];
    sim_time     latency;
    uint32_t     capacity;
    uint64_t     bytes_per_s;

    lk_entry    *q;             /* ring, grown on demand up to capacity */
    uint32_t     qcap, head, count;
    sim_time     free_at;       /* when the last pushed message finishes transferring */

    sim_handler  arrive_fn, space_fn;
    void        *arrive_ctx, *space_ctx;
    sim_event_id space_ev;
    int          want_space;    /* a push failed since the last on_space */

    uint64_t     msgs, bytes;
    sim_time     full_ps, full_since;
    int          full;
};

static sim_time lk_add(sim_time a, sim_time b)
{
    return a > SIM_TIME_MAX - b ? SIM_TIME_MAX : a + b;
}

/* Transfer time of `bytes`, rounded up to whole ps. */
static sim_time lk_transfer(const sim_link *l, uint32_t bytes)
{
    if (l->bytes_per_s == 0 || bytes == 0) return 0;
    unsigned __int128 ps = ((unsigned __int128)bytes * SIM_PS_PER_S + l->bytes_per_s - 1)
                           / l->bytes_per_s;
    return ps > SIM_TIME_MAX ? SIM_TIME_MAX : (sim_time)ps;
}

sim_link *sim_link_create(sim_kernel *k, const char *name, sim_time latency,
                          uint32_t capacity, uint64_t bytes_per_s)
{
    if (!name) name = "link";
    if (!k) {
        fprintf(stderr, "sim_link_create(%s): no kernel\n", name);
        return NULL;
    }
    if (capacity == 0) {
        sim_set_error(k, "sim_link_create(%s): capacity must be at least 1", name);
        return NULL;
    }
    sim_link *l = calloc(1, sizeof *l);
    if (!l) {
        sim_set_error(k, "sim_link_create(%s): out of memory", name);
        return NULL;
    }
    l->k = k;
    snprintf(l->name, sizeof l->name, "%s", name);
    l->latency = latency;
    l->capacity = capacity;
    l->bytes_per_s = bytes_per_s;
    return l;
}

void sim_link_destroy(sim_link *l)
{
    if (!l) return;
    /* Pending wake-ups would name a dead link: withdraw them. */
    for (uint32_t i = 0; i < l->count; i++) {
        lk_entry *e = &l->q[(l->head + i) % l->qcap];
        if (e->wake) sim_cancel(l->k, e->wake);
    }
    if (l->space_ev) sim_cancel(l->k, l->space_ev);
    free(l->q);
    free(l);
}

const char *sim_link_name(const sim_link *l)
{
    return l ? l->name : "(null link)";
}

/* Grow the ring (never past capacity) so one more message fits. */
static int lk_reserve(sim_link *l)
{
    if (l->count < l->qcap) return 1;
    uint32_t ncap = l->qcap ? l->qcap * 2 : 8;
    if (ncap > l->capacity || ncap < l->qcap) ncap = l->capacity;
    lk_entry *nq = malloc((size_t)ncap * sizeof *nq);
    if (!nq) return 0;
    for (uint32_t i = 0; i < l->count; i++) nq[i] = l->q[(l->head + i) % l->qcap];
    free(l->q);
    l->q = nq;
    l->qcap = ncap;
    l->head = 0;
    return 1;
}

bool sim_link_push(sim_link *l, const sim_msg *m)
{
    if (!l || !m) return false;
    if (l->count >= l->capacity) {
        l->want_space = 1;
        return false;
    }
    if (!lk_reserve(l)) {
        sim_set_error(l->k, "sim_link_push(%s): out of memory queueing message %u of %u",
                      l->name, l->count + 1, l->capacity);
        return false;
    }
    sim_time now = sim_now(l->k);
    sim_time start = l->free_at > now ? l->free_at : now;
    sim_time done = lk_add(start, lk_transfer(l, m->bytes));
    lk_entry e = { *m, lk_add(done, l->latency), 0 };
    if (l->arrive_fn) {
        e.wake = sim_schedule_at(l->k, e.arrive, 0, l->arrive_fn, l->arrive_ctx,
                                 (uint64_t)(uintptr_t)l);
        if (!e.wake) return false;      /* the kernel has said why */
    }
    l->free_at = done;
    l->q[(l->head + l->count) % l->qcap] = e;
    l->count++;
    l->msgs++;
    l->bytes += m->bytes;
    if (l->count == l->capacity) {
        l->full = 1;
        l->full_since = now;
    }
    return true;
}

bool sim_link_full(const sim_link *l)
{
    return l && l->count >= l->capacity;
}

bool sim_link_pop(sim_link *l, sim_msg *out)
{
    if (!l || l->count == 0) return false;
    sim_time now = sim_now(l->k);
    lk_entry *e = &l->q[l->head];
    if (e->arrive > now) return false;
    if (out) *out = e->m;
    /* Popped before its wake-up ran (same instant): that wake-up is moot. */
    if (e->wake) sim_cancel(l->k, e->wake);
    l->head = (l->head + 1) % l->qcap;
    l->count--;
    if (l->full) {
        l->full_ps += now - l->full_since;
        l->full = 0;
    }
    if (l->want_space && l->space_fn) {
        l->want_space = 0;
        l->space_ev = sim_schedule(l->k, 0, 0, l->space_fn, l->space_ctx, (uint64_t)(uintptr_t)l);
    }
    return true;
}

sim_time sim_link_head_time(const sim_link *l)
{
    return l && l->count ? l->q[l->head].arrive : SIM_TIME_MAX;
}

size_t sim_link_count(const sim_link *l)
{
    return l ? l->count : 0;
}

sim_time sim_link_busy_until(const sim_link *l)
{
    if (!l) return 0;
    sim_time now = sim_now(l->k);
    return l->free_at > now ? l->free_at : now;
}

void sim_link_on_arrive(sim_link *l, sim_handler fn, void *ctx)
{
    if (!l) return;
    l->arrive_fn = fn;
    l->arrive_ctx = ctx;
}

void sim_link_on_space(sim_link *l, sim_handler fn, void *ctx)
{
    if (!l) return;
    l->space_fn = fn;
    l->space_ctx = ctx;
}

uint64_t sim_link_msgs(const sim_link *l)
{
    return l ? l->msgs : 0;
}

uint64_t sim_link_bytes(const sim_link *l)
{
    return l ? l->bytes : 0;
}

sim_time sim_link_full_ps(const sim_link *l)
{
    if (!l) return 0;
    sim_time now = sim_now(l->k);
    return l->full_ps + (l->full && now > l->full_since ? now - l->full_since : 0);
}
