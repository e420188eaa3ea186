/*
** api/vx_counters.c -- frames and performance counters of the public API
** (voxelator.h, "timing-only contexts and performance counters"): a read-only
** view of the figures the context's machine keeps for every closed frame
** (vx_backend_ops' frame operations), listed by index or found by name.
*/
#include <stdlib.h>
#include <string.h>

#include "api/vx_context.h"
#include "sim/stats.h"

/* The machine keeps frames (VX_BACKEND_CAP_TIMED); else the error is raised. */
static bool timed(struct vx_context *c, const char *fn)
{
    const vx_backend_ops *o = c->be->ops;
    if ((o->capabilities & VX_BACKEND_CAP_TIMED) && o->frame_count && o->frame_stats)
        return true;
    vx_error(c, VX_INVALID_OPERATION, fn, "machine \"%s\" keeps no frames (it simulates no time)",
             c->machine);
    return false;
}

/* Frame `frame` (or VX_LAST_FRAME) of the current context, or NULL with the error raised. */
static const stats *frame_of(struct vx_context *c, VXint frame, const char *fn)
{
    if (!timed(c, fn))
        return NULL;
    size_t n = c->be->ops->frame_count(c->be);
    if (frame == VX_LAST_FRAME && n > 0)
        frame = (VXint)(n - 1);
    if (frame < 0 || (size_t)frame >= n) {
        vx_error(c, VX_INVALID_VALUE, fn, "frame %d: %zu frame%s closed so far", frame, n,
                 n == 1 ? "" : "s");
        return NULL;
    }
    const stats *s = c->be->ops->frame_stats(c->be, (size_t)frame);
    if (!s)
        vx_error(c, VX_INVALID_VALUE, fn, "frame %d: its report is no longer kept (the machine keeps"
                 " the most recent frames; see its frame history setting, run.frame_history on"
                 " the board)", frame);
    return s;
}

static void fill(VXcounter *out, const stats_entry_view *v)
{
    static const VXenum types[] = { VX_COUNTER_UINT64, VX_COUNTER_DOUBLE, VX_COUNTER_STRING, 0 };
    out->name = v->name;
    out->unit = v->unit ? v->unit : "";
    out->description = v->doc ? v->doc : "";
    out->type = types[v->kind];
    out->u = v->u;
    out->d = v->f;
    out->s = v->str;
}

VXint vxGetFrameCount(void)
{
    struct vx_context *c = vx_cur;
    if (!c || !timed(c, "vxGetFrameCount"))
        return 0;
    size_t n = c->be->ops->frame_count(c->be);
    return n > (size_t)INT32_MAX ? INT32_MAX : (VXint)n;
}

VXint vxGetCounterCount(VXint frame)
{
    struct vx_context *c = vx_cur;
    const stats *s = c ? frame_of(c, frame, "vxGetCounterCount") : NULL;
    return s ? (VXint)stats_count(s) : -1;
}

VXboolean vxGetCounter(VXint frame, VXint index, VXcounter *out)
{
    static const char fn[] = "vxGetCounter";
    struct vx_context *c = vx_cur;
    if (!c)
        return VX_FALSE;
    if (!out) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL output");
        return VX_FALSE;
    }
    const stats *s = frame_of(c, frame, fn);
    stats_entry_view v;
    if (!s)
        return VX_FALSE;
    if (index < 0 || !stats_entry_at(s, (size_t)index, &v) || v.kind == STATS_HIST) {
        vx_error(c, VX_INVALID_VALUE, fn, "index %d outside 0..%zu", index, stats_count(s) - 1);
        return VX_FALSE;
    }
    fill(out, &v);
    return VX_TRUE;
}

VXboolean vxGetCounterByName(VXint frame, const char *name, VXcounter *out)
{
    static const char fn[] = "vxGetCounterByName";
    struct vx_context *c = vx_cur;
    if (!c)
        return VX_FALSE;
    if (!out || !name) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL %s", out ? "name" : "output");
        return VX_FALSE;
    }
    const stats *s = frame_of(c, frame, fn);
    if (!s)
        return VX_FALSE;
    long i = stats_index_of(s, name);
    stats_entry_view v;
    if (i < 0 || !stats_entry_at(s, (size_t)i, &v) || v.kind == STATS_HIST) {
        vx_error(c, VX_INVALID_VALUE, fn, "no counter \"%s\" in frame %d", name, frame);
        return VX_FALSE;
    }
    fill(out, &v);
    return VX_TRUE;
}

static void frame_closed(void *ctx, uint64_t frame, const stats *s)
{
    struct vx_context *c = ctx;
    (void)s;
    if (c->frame_fn)
        c->frame_fn(c->frame_user, frame > (uint64_t)INT32_MAX ? INT32_MAX : (VXint)frame);
}

void vxFrameCallback(VXframeproc fn, void *user)
{
    static const char fn_name[] = "vxFrameCallback";
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!c->be->ops->set_frame_callback) {
        if (fn)
            vx_error(c, VX_INVALID_OPERATION, fn_name, "machine \"%s\" keeps no frames", c->machine);
        return;
    }
    c->frame_fn = fn;
    c->frame_user = user;
    c->be->ops->set_frame_callback(c->be, fn ? frame_closed : NULL, fn ? c : NULL);
}

const char *vxGetConfiguration(void)
{
    struct vx_context *c = vx_cur;
    if (!c)
        return NULL;
    if (!(c->be->ops->capabilities & VX_BACKEND_CAP_CONFIG) || !c->be->ops->config_json) {
        vx_error(c, VX_INVALID_OPERATION, "vxGetConfiguration", "machine \"%s\" has no configuration",
                 c->machine);
        return NULL;
    }
    char *text = c->be->ops->config_json(c->be);
    if (!text) {
        vx_error(c, VX_OUT_OF_MEMORY, "vxGetConfiguration", "no memory for the configuration");
        return NULL;
    }
    free(c->config_text);
    c->config_text = text;
    return text;
}
