/* sim/frames.c -- the frame ledger (see frames.h). */
#include "sim/frames.h"

#include <stdlib.h>
#include <string.h>

struct sim_ledger {
    const sim_ledger_ops *ops;
    void         *owner;
    sim_frame    *open;             /* oldest first; the last is the issuing frame */
    unsigned char *infos;           /* open[i].info points into this, ops->info_size each */
    size_t        nopen, cap;
    uint64_t      next_frame;       /* number of open[0] */
    bool          in_close;
    /* closed frames' reports: frame i is done[i % done_cap] while i >= oldest */
    stats       **done;
    size_t        ndone, done_cap;      /* frames closed; slots in the ring */
    size_t        keep;                 /* ring size wanted; 0: unbounded */
    sim_frame_fn  cb;
    void         *cb_ctx;
};

/* open[] and infos[] grow together; info pointers are re-aimed after a move. */
static void aim_infos(sim_ledger *l)
{
    for (size_t i = 0; i < l->nopen; i++)
        l->open[i].info = l->infos + i * l->ops->info_size;
}

static bool open_frame(sim_ledger *l)
{
    if (l->nopen == l->cap) {
        size_t ncap = l->cap ? 2 * l->cap : 4;
        sim_frame *f = realloc(l->open, sizeof *f * ncap);
        if (!f)
            return false;
        l->open = f;
        unsigned char *in = realloc(l->infos, (l->ops->info_size ? l->ops->info_size : 1) * ncap);
        if (!in) {
            aim_infos(l);
            return false;
        }
        l->infos = in;
        l->cap = ncap;
        aim_infos(l);
    }
    sim_frame *f = &l->open[l->nopen++];
    memset(f, 0, sizeof *f);
    f->number = l->next_frame + l->nopen - 1;
    f->info = l->infos + (l->nopen - 1) * l->ops->info_size;
    memset(f->info, 0, l->ops->info_size);
    if (l->ops->open)
        l->ops->open(l->owner, f);
    return true;
}

/* Room in the ring for frame ndone: the ring grows (doubling, then to keep) until
** it holds `keep` frames, and from then on reuses the oldest slot. Growing keeps
** every frame at its index modulo the new size. False without memory. */
static bool ring_slot(sim_ledger *l)
{
    if (l->ndone < l->done_cap || (l->keep && l->done_cap >= l->keep))
        return true;
    size_t ncap = l->done_cap ? 2 * l->done_cap : 16;
    if (l->keep && ncap > l->keep)
        ncap = l->keep;
    stats **d = realloc(l->done, sizeof *d * ncap);
    if (!d) {
        /* Stop growing: the ring stays this size, so frame i stays at i % size. */
        l->keep = l->done_cap;
        return l->done_cap > 0;
    }
    /* Until the ring first fills, frame i sits at slot i, so growing moves nothing. */
    for (size_t i = l->done_cap; i < ncap; i++)
        d[i] = NULL;
    l->done = d;
    l->done_cap = ncap;
    return true;
}

sim_ledger *sim_ledger_create(const sim_ledger_ops *ops, void *owner, size_t keep)
{
    sim_ledger *l = calloc(1, sizeof *l);
    if (!l)
        return NULL;
    l->ops = ops;
    l->owner = owner;
    l->keep = keep;
    if (!open_frame(l)) {
        sim_ledger_destroy(l);
        return NULL;
    }
    return l;
}

void sim_ledger_destroy(sim_ledger *l)
{
    if (!l)
        return;
    for (size_t i = 0; i < l->done_cap; i++)
        stats_destroy(l->done[i]);
    free(l->done);
    free(l->open);
    free(l->infos);
    free(l);
}

sim_frame *sim_ledger_issuing(sim_ledger *l)
{
    return &l->open[l->nopen - 1];
}

sim_frame *sim_ledger_frame(sim_ledger *l, uint64_t number)
{
    if (number < l->next_frame || number - l->next_frame >= l->nopen)
        return NULL;
    return &l->open[number - l->next_frame];
}

void sim_ledger_try_close(sim_ledger *l)
{
    if (l->in_close)
        return;
    l->in_close = true;
    while (l->nopen > 1 && l->open[0].swapped && l->open[0].outstanding == 0) {
        sim_frame *f = &l->open[0];
        /* Reports of a run have about the same entries: size this one like the last. */
        const stats *last = sim_ledger_at(l, l->ndone ? l->ndone - 1 : 0);
        stats *s = ring_slot(l) ? stats_create_sized(last ? stats_count(last) : 0) : NULL;
        if (l->done_cap) {
            size_t slot = l->ndone % l->done_cap;
            stats_destroy(l->done[slot]);   /* the oldest kept frame leaves the ring */
            l->done[slot] = s;              /* NULL without memory: frame not kept */
            if (s)
                l->ops->report(l->owner, f, s);
        } else {
            stats_destroy(s);
            s = NULL;
        }
        /* A frame whose report could not be stored still closes (frames.h). */
        l->ndone++;
        if (s && l->cb)
            l->cb(l->cb_ctx, f->number, s);
        l->ops->reset(l->owner);
        /* Shift the frames and their infos down by one. */
        memmove(l->open, l->open + 1, sizeof *l->open * (l->nopen - 1));
        memmove(l->infos, l->infos + l->ops->info_size, l->ops->info_size * (l->nopen - 1));
        l->nopen--;
        aim_infos(l);
        l->next_frame++;
    }
    l->in_close = false;
}

bool sim_ledger_swap(sim_ledger *l)
{
    sim_ledger_issuing(l)->swapped = true;
    if (!open_frame(l))
        return false;
    sim_ledger_try_close(l);
    return true;
}

void sim_ledger_item_done(sim_ledger *l, uint64_t frame)
{
    sim_frame *f = sim_ledger_frame(l, frame);
    if (f && f->outstanding)
        f->outstanding--;
    sim_ledger_try_close(l);
}

size_t sim_ledger_count(const sim_ledger *l)
{
    return l->ndone;
}

size_t sim_ledger_oldest(const sim_ledger *l)
{
    return l->done_cap && l->ndone > l->done_cap ? l->ndone - l->done_cap : 0;
}

const stats *sim_ledger_at(const sim_ledger *l, size_t i)
{
    if (i >= l->ndone || i < sim_ledger_oldest(l))
        return NULL;
    return l->done[i % l->done_cap];
}

void sim_ledger_set_callback(sim_ledger *l, sim_frame_fn fn, void *ctx)
{
    l->cb = fn;
    l->cb_ctx = ctx;
}
