/*
** tests/backend_frames.h -- tests' direct view of a backend's frames, through
** the backend operations (api/vx_backend.h) rather than the public counters, so
** a test can hold a frame's whole statistics registry. A backend without frames
** (the reference) has none: 0 and NULL.
*/
#ifndef TESTS_BACKEND_FRAMES_H
#define TESTS_BACKEND_FRAMES_H

#include "api/vx_backend.h"
#include "driver/vis48xp/machine.h"
#include "sim/stats.h"

static inline size_t be_frame_count(vx_backend *b)
{
    return b && b->ops->frame_count ? b->ops->frame_count(b) : 0;
}

static inline const stats *be_frame_stats_at(vx_backend *b, size_t i)
{
    return b && b->ops->frame_stats ? b->ops->frame_stats(b, i) : NULL;
}

/* The last closed frame, or NULL. */
static inline const stats *be_frame_stats(vx_backend *b)
{
    size_t n = be_frame_count(b);
    return n ? be_frame_stats_at(b, n - 1) : NULL;
}

static inline void be_set_frame_callback(vx_backend *b, vx_frame_fn fn, void *ctx)
{
    if (b && b->ops->set_frame_callback)
        b->ops->set_frame_callback(b, fn, ctx);
}

/* The board's configuration, or NULL for another backend. */
static inline const cfg *be_config(vx_backend *b)
{
    drv_machine *m = drv_backend_machine(b);
    return m ? m->cfg : NULL;
}

#endif
