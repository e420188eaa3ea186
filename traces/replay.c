/*
** traces/replay.c -- replays a trace through the public API (traces/replay.h).
**
** Each record becomes the call the application made, with its recorded
** arguments and memory; before a call, the context the application had
** current (the record's context) is made current, so calls of several threads
** replay in their recorded order on one thread. Nothing read from the file is
** trusted: every argument is checked against its C type, and every piece of
** memory handed to the API is checked to hold at least what the API will read
** from it on the replay's context, so a corrupt trace gives an error, never a
** read out of bounds. A hostile one is held within the limits of
** trace_replay_opts: work is estimated before each call, memory charged before
** it is taken, the wall time looked at between records.
*/
#include <float.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "api/vx_backend.h"
#include "api/vx_blocks.h"
#include "traces/replay.h"

typedef struct rp_ctx {
    uint64_t   id;              /* the trace's context id */
    VXcontext *ctx;             /* NULL until created (or when creation was skipped) */
    bool       gone;            /* destroyed by the trace; really destroyed at close */
    int        cap_block;       /* the capture machine's block edge (TRACE_REC_CONTEXT), 0 unknown */
} rp_ctx;

struct trace_replay {
    trace_reader        *r;
    trace_replay_opts    o;
    uint64_t             mem_ctx;       /* contexts' drawables and LUTs (rp_charge) */
    uint64_t             mem_rb;        /* the re-blocked volume held */
    struct timespec      t0;            /* when the run began (max_seconds) */
    rp_ctx              *cx;
    size_t               ncx, capcx;
    int                  creating_block;
    bool                 carry;         /* inside TRACE_REC_CARRY: results not checked */
    bool                 before;        /* before the first frame: no drawing, no checks */
    const trace_call    *c;             /* the record being replayed */
    trace_replay_report  rep;
    bool                 failed;
    char                 err[700];
    /* scratch */
    const void         **ptrs;
    size_t               ptrcap;
    uint8_t             *out, *vis;
    size_t               outcap, viscap;
    /* the last re-blocked volume, reused while the same blocks are drawn */
    VXUblocks            rb;
    bool                 rb_have;
    int64_t             *rb_key;
    size_t               rb_keyn, rb_keycap;
};

/* Stands for a pointer that was not a live context: the API compares it with
** its registry and never dereferences it. */
static char rp_not_live_tag;
static VXcontext *not_live(void) { return (VXcontext *)(void *)&rp_not_live_tag; }

/* Non-NULL pointers for arrays the API rejects before reading them. */
static const uint64_t rp_dummy[4];

static bool rp_fail(trace_replay *tr, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

static bool rp_fail(trace_replay *tr, const char *fmt, ...)
{
    if (tr->failed)
        return false;
    tr->failed = true;
    const trace_call *c = tr->c;
    int k = 0;
    if (c)
        k = snprintf(tr->err, sizeof tr->err, "%.200s: offset %" PRIu64 ": CALL chunk, body byte %"
                     PRIu64 ", record %" PRIu64 " (%s): ", trace_reader_name(tr->r), c->chunk_offset,
                     c->body_offset, c->index, trace_op_name(c->op));
    else
        k = snprintf(tr->err, sizeof tr->err, "%.200s: ", trace_reader_name(tr->r));
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(tr->err + k, sizeof tr->err - (size_t)k, fmt, ap);
    va_end(ap);
    return false;
}

/* ---- limits ---- */

static uint64_t sat_add(uint64_t a, uint64_t b) { return a > UINT64_MAX - b ? UINT64_MAX : a + b; }

/* Everything counted against max_memory that is held now. */
static uint64_t rp_memory(const trace_replay *tr)
{
    uint64_t m = sat_add(tr->mem_ctx, tr->mem_rb);
    m = sat_add(m, tr->outcap);
    m = sat_add(m, tr->viscap);
    m = sat_add(m, (uint64_t)tr->ptrcap * sizeof *tr->ptrs);
    return sat_add(m, (uint64_t)tr->rb_keycap * sizeof *tr->rb_key);
}

/* Before taking `more` bytes for `what`: false (and the run fails) if that
** would go over max_memory. */
static bool rp_charge(trace_replay *tr, uint64_t more, const char *what)
{
    uint64_t have = rp_memory(tr), max = tr->o.max_memory;
    if (max && (more > max || have > max - more))
        return rp_fail(tr, "%s needs %" PRIu64 " bytes with %" PRIu64 " already held: over the replay's "
                       "memory limit (max_memory = %" PRIu64 " bytes)", what, more, have, max);
    uint64_t now = sat_add(have, more);
    if (now > tr->rep.memory_peak)
        tr->rep.memory_peak = now;
    return true;
}

/* Before a call that may do `units` of work: false if the run's total would
** go over max_work. */
static bool rp_work(trace_replay *tr, uint64_t units)
{
    uint64_t done = tr->rep.work, max = tr->o.max_work;
    if (max && (units > max || done > max - units))
        return rp_fail(tr, "the call may do %" PRIu64 " units of work with %" PRIu64 " done: over the "
                       "replay's work limit (max_work = %" PRIu64 ")", units, done, max);
    tr->rep.work = sat_add(done, units);
    return true;
}

static double rp_elapsed(const trace_replay *tr)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)(t.tv_sec - tr->t0.tv_sec) + 1e-9 * (double)(t.tv_nsec - tr->t0.tv_nsec);
}

static bool rp_in_time(trace_replay *tr)
{
    if (!(tr->o.max_seconds > 0))
        return true;
    double t = rp_elapsed(tr);
    if (t > tr->o.max_seconds)
        return rp_fail(tr, "the replay has run %.3g s: over its time limit (max_seconds = %g)", t,
                       tr->o.max_seconds);
    return true;
}

static uint64_t to_units(double v) { return !(v >= 0) ? 0 : v >= 1.8e19 ? UINT64_MAX : (uint64_t)v; }

/* An upper bound of the work a call asks of the machine on context state s
** (docs/trace-format.md, "Replay limits"). 0 for what costs next to nothing. */
static uint64_t rp_cost(const trace_call *c, const vx_state *s)
{
    if (!s)
        return 0;
    double pix = (double)s->width * (double)s->height;
    const int64_t *i = c->i;
    switch ((vx_opcode)c->op) {
    case VX_OP_DRAW_VOLUME: {
        if (s->nx <= 0 || s->ny <= 0 || s->nz <= 0)
            return 0;
        /* The API's own bound on the samples of a ray (vxDrawVolume). */
        double dx = (s->nx - 1) * s->spacing[0], dy = (s->ny - 1) * s->spacing[1],
               dz = (s->nz - 1) * s->spacing[2];
        double per_ray = sqrt(dx * dx + dy * dy + dz * dz) / s->sample_distance + 1;
        if (per_ray > VX_MAX_SAMPLES_PER_RAY)
            return 0;                           /* the API refuses the draw */
        if (!(per_ray >= 1))
            per_ray = VX_MAX_SAMPLES_PER_RAY;   /* NaN: assume the worst */
        return to_units(pix * per_ray + (double)s->nx * s->ny * s->nz + (double)s->lut_size);
    }
    case VX_OP_CLEAR:
        return to_units(pix);
    case VX_OP_READ_PIXELS:
        return i[2] > 0 && i[3] > 0 ? to_units(fmin((double)i[2] * (double)i[3], pix)) : 0;
    case VX_OP_DRAW_TRIANGLES:
        return i[1] > 0 ? to_units((double)(i[1] / 3 + 1) * pix + (double)i[1]) : 0;
    case VX_OP_LOOKUP_TABLE:
    case VX_OP_GET_LOOKUP_TABLE:
        return i[0] > 0 ? (uint64_t)i[0] : 0;
    default:
        return 0;
    }
}

/* A recorded result compared with the replay's (not counted before the first
** frame or in carried state, where drawing calls were left out). */
static void rp_check(trace_replay *tr, bool equal, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static void rp_check(trace_replay *tr, bool equal, const char *fmt, ...)
{
    if (tr->before || tr->carry)
        return;
    tr->rep.checks++;
    if (equal)
        return;
    tr->rep.mismatches++;
    if (tr->c && tr->c->op == VX_OP_GET_ERROR)
        tr->rep.error_mismatches++;
    if (tr->rep.first_mismatch[0])
        return;
    char msg[300];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    snprintf(tr->rep.first_mismatch, sizeof tr->rep.first_mismatch, "record %" PRIu64 " (%s): %s",
             tr->c ? tr->c->index : 0, tr->c ? trace_op_name(tr->c->op) : "?", msg);
}

/* ---- contexts ---- */

static rp_ctx *cx_find(trace_replay *tr, uint64_t id)
{
    for (size_t k = 0; k < tr->ncx; k++)
        if (tr->cx[k].id == id)
            return &tr->cx[k];
    return NULL;
}

static rp_ctx *cx_add(trace_replay *tr, uint64_t id)
{
    rp_ctx *e = cx_find(tr, id);
    if (e)
        return e;
    if (tr->ncx == tr->capcx) {
        size_t n = tr->capcx ? tr->capcx * 2 : 8;
        rp_ctx *p = realloc(tr->cx, n * sizeof *p);
        if (!p) {
            rp_fail(tr, "out of memory for the context table");
            return NULL;
        }
        tr->cx = p;
        tr->capcx = n;
    }
    e = &tr->cx[tr->ncx++];
    memset(e, 0, sizeof *e);
    e->id = id;
    return e;
}

/* The live replay context of a trace id, NULL for 0, unknown or destroyed. */
static VXcontext *cx_live(trace_replay *tr, uint64_t id)
{
    rp_ctx *e = id ? cx_find(tr, id) : NULL;
    return e && e->ctx && !e->gone ? e->ctx : NULL;
}

static void cx_destroy_all(trace_replay *tr)
{
    for (size_t k = 0; k < tr->ncx; k++)
        if (tr->cx[k].ctx)
            vxDestroyContext(tr->cx[k].ctx);
    tr->ncx = 0;
    tr->mem_ctx = 0;
}

/* ---- arguments ---- */

/* Integer slot kinds come from the opcode lists (api/vx_opcodes.h explains the
** letters); the reader has refused any op without an entry. */
static bool slots_ok(trace_replay *tr, const trace_call *c)
{
    const trace_opinfo *info = trace_op_info(c->op);
    const char *k = info ? info->kinds : "";
    for (int s = 0; k && k[s]; s++) {
        int64_t v = c->i[s], lo = 0, hi = 0;
        switch (k[s]) {
        case 'e': hi = UINT32_MAX; break;
        case 'i': lo = INT32_MIN; hi = INT32_MAX; break;
        case 'b': hi = 255; break;
        case 'f': hi = 1; break;
        case 'c': hi = 4; break;
        case 'g': hi = 16; break;
        case 'u': hi = INT64_MAX; break;
        default: lo = INT64_MIN; hi = INT64_MAX; break;
        }
        if (v < lo || v > hi)
            return rp_fail(tr, "integer argument %d is %" PRId64 ", outside %" PRId64 "..%" PRId64,
                           s, v, lo, hi);
    }
    return true;
}

/* d[0..n) as floats: they were floats widened exactly, so a finite value
** beyond FLT_MAX is corruption (and converting it would be undefined). */
static bool to_floats(trace_replay *tr, const trace_call *c, int n, float out[4])
{
    for (int k = 0; k < n; k++) {
        double v = c->d[k];
        if (isfinite(v) && fabs(v) > FLT_MAX)
            return rp_fail(tr, "argument d%d = %g does not fit a float", k, v);
        out[k] = (float)v;
    }
    return true;
}

static bool blob_of(trace_replay *tr, const trace_call *c, uint32_t k, const void **data, size_t *bytes)
{
    *data = NULL;
    *bytes = 0;
    if (k >= c->nblobs)
        return true;
    if (!trace_reader_blob(tr->r, c->blobs[k], data, bytes))
        return rp_fail(tr, "%s", trace_reader_error(tr->r));
    return true;
}

/* A NUL-terminated string blob (exactly one string). */
static bool string_of(trace_replay *tr, const trace_call *c, uint32_t k, const char **s)
{
    const void *d;
    size_t n;
    if (!blob_of(tr, c, k, &d, &n))
        return false;
    if (n == 0 || ((const char *)d)[n - 1] != '\0' || strlen(d) + 1 != n)
        return rp_fail(tr, "blob %u is not one NUL-terminated string", k);
    *s = d;
    return true;
}

static bool scratch(trace_replay *tr, uint8_t **buf, size_t *cap, size_t n)
{
    if (n <= *cap)
        return true;
    if (!rp_charge(tr, n - *cap, "a replay buffer"))
        return false;
    uint8_t *p = realloc(*buf, n);
    if (!p)
        return rp_fail(tr, "out of memory for %zu bytes", n);
    *buf = p;
    *cap = n;
    return true;
}

/* ---- the calls ---- */

static bool rp_create(trace_replay *tr, const trace_call *c, const trace_replay_callbacks *cb)
{
    uint64_t id = (uint64_t)c->i[4];
    if (id == 0)
        return true;            /* it failed at capture: nothing to create */
    int w = (int)c->i[0], h = (int)c->i[1];
    if (w < 1 || w > 4096 || h < 1 || h > 4096)
        return rp_fail(tr, "drawable %dx%d of a context that was created", w, h);
    const char *machine = NULL;
    if (c->i[2] && !string_of(tr, c, 0, &machine))
        return false;
    int64_t ns = c->i[3];
    const void *sb;
    size_t sn;
    if (!blob_of(tr, c, 1, &sb, &sn))
        return false;
    if (ns > (int64_t)sn || (ns == 0) != (sn == 0))
        return rp_fail(tr, "%" PRId64 " settings in a blob of %zu bytes", ns, sn);
    const char **set = NULL;
    if (ns > 0) {
        set = malloc(((size_t)ns + 1) * sizeof *set);
        if (!set)
            return rp_fail(tr, "out of memory for %" PRId64 " settings", ns);
        const char *p = sb, *end = p + sn;
        for (int64_t k = 0; k < ns; k++) {
            const char *z = memchr(p, '\0', (size_t)(end - p));
            if (!z) {
                free(set);
                return rp_fail(tr, "settings blob holds fewer than %" PRId64 " strings", ns);
            }
            set[k] = p;
            p = z + 1;
        }
        if (p != end) {
            free(set);
            return rp_fail(tr, "settings blob holds more than %" PRId64 " strings", ns);
        }
        set[ns] = NULL;
    }
    rp_ctx *e = cx_add(tr, id);
    if (!e) {
        free(set);
        return false;
    }
    if (e->ctx) {
        free(set);
        return rp_fail(tr, "context %" PRIu64 " is created twice", id);
    }
    uint64_t fb = (uint64_t)w * (uint64_t)h * TRACE_REPLAY_PIXEL_BYTES;
    if (!rp_charge(tr, fb, "the drawable of a context")) {
        free(set);
        return false;
    }
    tr->creating_block = e->cap_block;
    VXcontext *ctx = cb && cb->create ? cb->create(cb->arg, machine, w, h, set)
                                      : vxCreateContext(machine, w, h, set);
    tr->creating_block = 0;
    free(set);
    if (!ctx)
        return rp_fail(tr, "the replay could not create context %" PRIu64 " (%dx%d, machine %s): %s",
                       id, w, h, machine ? machine : "NULL", vxCreateError());
    e->ctx = ctx;
    tr->mem_ctx = sat_add(tr->mem_ctx, fb);
    const vx_state *s = vx_context_state(ctx);
    uint64_t lut = s && s->lut_size > 0 ? (uint64_t)s->lut_size * 4 * sizeof(float) : 0;
    if (!rp_charge(tr, lut, "the lookup table of a context"))
        return false;
    tr->mem_ctx = sat_add(tr->mem_ctx, lut);
    if (vxGetCurrentContext() != ctx)
        vxMakeCurrent(ctx);
    return true;
}

/* vxGetIntegerv / vxGetDoublev / vxGetBooleanv: the values against the record. */
static void rp_get(trace_replay *tr, const trace_call *c)
{
    VXenum pname = (VXenum)c->i[0];
    int n = (int)c->i[2];
    union { VXint i[16]; VXdouble d[16]; VXboolean b[16]; } v;
    memset(&v, 0xA5, sizeof v);
    void *p = c->i[1] ? (void *)&v : NULL;
    if (c->op == VX_OP_GET_INTEGERV)
        vxGetIntegerv(pname, p);
    else if (c->op == VX_OP_GET_DOUBLEV)
        vxGetDoublev(pname, p);
    else
        vxGetBooleanv(pname, p);
    for (int k = 0; k < n; k++) {
        double got = c->op == VX_OP_GET_INTEGERV ? (double)v.i[k]
                   : c->op == VX_OP_GET_DOUBLEV ? v.d[k] : (double)v.b[k];
        bool same = memcmp(&got, &c->d[k], sizeof got) == 0;
        if (!same) {
            rp_check(tr, false, "pname 0x%x value %d: recorded %.17g, replay %.17g", pname, k,
                     c->d[k], got);
            return;
        }
    }
    rp_check(tr, true, "values");
}

static void rp_get_fv(trace_replay *tr, const trace_call *c)
{
    float v[4];
    memset(v, 0xA5, sizeof v);
    int n;
    if (c->op == VX_OP_GET_LIGHTFV) {
        vxGetLightfv((VXenum)c->i[0], (VXenum)c->i[1], c->i[2] ? v : NULL);
        n = (int)c->i[3];
    } else {
        vxGetMaterialfv((VXenum)c->i[0], c->i[1] ? v : NULL);
        n = (int)c->i[2];
    }
    bool same = true;
    for (int k = 0; k < n; k++) {
        double got = v[k];
        same = same && memcmp(&got, &c->d[k], sizeof got) == 0;
    }
    rp_check(tr, same, "values differ");
}

static bool rp_lookup_table(trace_replay *tr, const trace_call *c, VXcontext *ctx)
{
    VXsizei n = (VXsizei)c->i[0];
    VXenum type = (VXenum)c->i[1];
    const void *rgba = NULL;
    size_t bytes;
    if (c->i[3]) {
        if (!blob_of(tr, c, 0, &rgba, &bytes))
            return false;
        size_t per = type == VX_FLOAT ? 16 : type == VX_UNSIGNED_BYTE ? 4 : 0;
        if (n <= 0 || per == 0 || bytes != (size_t)n * per)
            return rp_fail(tr, "table blob of %zu bytes for %d entries of type 0x%x", bytes, n, type);
    } else if (c->i[2]) {
        /* Not recorded: the capture rejected it. If this machine would read it, the
        ** data is missing: NULL keeps the API from reading (and says so). */
        const vx_state *s = vx_context_state(ctx);
        bool reads = s && n > 0 && n <= s->lut_size && (type == VX_FLOAT || type == VX_UNSIGNED_BYTE);
        rp_check(tr, !reads, "the capture rejected this table, the replay machine takes it");
        rgba = reads ? NULL : (const void *)rp_dummy;
    }
    vxLookupTable(n, type, rgba);
    return true;
}

static bool rp_triangles(trace_replay *tr, const trace_call *c)
{
    VXsizei count = (VXsizei)c->i[1];
    const void *arr[3] = { NULL, NULL, NULL };
    static const size_t per[3] = { 12, 12, 16 };
    for (uint32_t k = 0; k < 3; k++) {
        if (!c->i[2 + k])
            continue;
        size_t bytes;
        if (!blob_of(tr, c, k, &arr[k], &bytes))
            return false;
        size_t need = count > 0 ? (size_t)count * per[k] : 0;
        if (bytes != need)
            return rp_fail(tr, "vertex array %u has %zu bytes, %d vertices need %zu", k, bytes, count, need);
        if (!arr[k])
            arr[k] = rp_dummy;  /* count <= 0: non-NULL as the application's, never read */
    }
    vxDrawTriangles((VXenum)c->i[0], count, arr[0], arr[1], arr[2]);
    return true;
}

static bool rp_read_pixels(trace_replay *tr, const trace_call *c, VXcontext *ctx)
{
    VXint x = (VXint)c->i[0], y = (VXint)c->i[1];
    VXsizei w = (VXsizei)c->i[2], h = (VXsizei)c->i[3];
    VXenum format = (VXenum)c->i[4], type = (VXenum)c->i[5];
    void *out = NULL;
    const vx_state *s = vx_context_state(ctx);
    /* The API writes only inside the drawable: size the buffer for the worst
    ** format there, or hand it a pointer it will not write through. */
    bool fits = s && w > 0 && h > 0 && x >= 0 && y >= 0 && (int64_t)x + w <= s->width &&
                (int64_t)y + h <= s->height;
    size_t cap = fits ? (size_t)w * (size_t)h * 16 : 0;
    if (c->i[6]) {
        if (fits) {
            if (!scratch(tr, &tr->out, &tr->outcap, cap))
                return false;
            memset(tr->out, 0xA5, cap);
            out = tr->out;
        } else {
            out = (void *)rp_dummy;
        }
    }
    /* The API reads back only into a buffer: pixels recorded without one are a
    ** corrupt record (and there is nothing to compare them with). */
    if (c->i[7] && !c->i[6])
        return rp_fail(tr, "pixels recorded for a call without an output buffer");
    vxReadPixels(x, y, w, h, format, type, out);
    if (c->i[7]) {
        const void *d;
        size_t bytes;
        if (!blob_of(tr, c, 0, &d, &bytes))
            return false;
        size_t pix = format == VX_DEPTH_COMPONENT ? 4 : type == VX_FLOAT ? 16 : 4;
        if (w <= 0 || h <= 0 || bytes != (size_t)w * (size_t)h * pix)
            return rp_fail(tr, "pixel blob of %zu bytes for %dx%d pixels", bytes, w, h);
        rp_check(tr, fits && memcmp(out, d, bytes) == 0, "pixels (%d,%d) %dx%d differ", x, y, w, h);
    }
    return true;
}

static bool rp_get_lut(trace_replay *tr, const trace_call *c, VXcontext *ctx)
{
    VXsizei n = (VXsizei)c->i[0];
    const vx_state *s = vx_context_state(ctx);
    bool fits = s && n > 0 && n <= s->lut_size;
    void *out = NULL;
    if (c->i[1]) {
        if (fits) {
            size_t cap = (size_t)n * 16;
            if (!scratch(tr, &tr->out, &tr->outcap, cap))
                return false;
            memset(tr->out, 0xA5, cap);
            out = tr->out;
        } else {
            out = (void *)rp_dummy;
        }
    }
    if (c->i[2] && !c->i[1])
        return rp_fail(tr, "table entries recorded for a call without an output buffer");
    vxGetLookupTable(n, out);
    if (c->i[2]) {
        const void *d;
        size_t bytes;
        if (!blob_of(tr, c, 0, &d, &bytes))
            return false;
        if (n <= 0 || bytes != (size_t)n * 16)
            return rp_fail(tr, "table blob of %zu bytes for %d entries", bytes, n);
        rp_check(tr, fits && memcmp(out, d, bytes) == 0, "table entries differ");
    }
    return true;
}

/* The mask the draw will read: the recorded bytes when they fit the volume,
** else (diverged state) every voxel visible, so the API never reads short. */
static bool rp_mask(trace_replay *tr, const trace_call *c, const vx_state *s)
{
    if (!s->visibility_test || !s->mask)
        return true;
    size_t need = ((size_t)s->nx * (size_t)s->ny * (size_t)s->nz + 7) / 8;
    const void *d = NULL;
    size_t bytes = 0;
    if (c->i[5] && !blob_of(tr, c, 2, &d, &bytes))
        return false;
    if (d && bytes == need) {
        if (s->mask != d)
            vxVisibilityMask(d);
        return true;
    }
    rp_check(tr, false, "the draw reads a mask of %zu bytes, the trace has %zu", need, bytes);
    if (!scratch(tr, &tr->vis, &tr->viscap, need ? need : 1))
        return false;
    memset(tr->vis, 0xff, need);
    if (d)
        memcpy(tr->vis, d, bytes < need ? bytes : need);
    vxVisibilityMask(tr->vis);
    return true;
}

static size_t block_raw(const vx_block_geom *g, VXenum format, int b)
{
    int lo[3], dim[3];
    vx_block_extent(g, b, lo, dim);
    return vx_format_raw_bytes(format, (size_t)dim[0] * (size_t)dim[1] * (size_t)dim[2]);
}

/* Blocks recorded at the capture's edge, converted for this machine's; the
** result stays cached while the same blocks are drawn. NULL: not convertible. */
static const VXUblocks *rp_reblock(trace_replay *tr, const trace_call *c, const vx_state *s,
                                   int B0, const VXenum *act, const VXsizei *sz)
{
    int nb = (int)c->i[0];
    vx_block_geom g0;
    if (B0 < 1 || B0 > 512 || !vx_block_geom_init(&g0, s->nx, s->ny, s->nz, B0) || g0.count != nb)
        return NULL;
    size_t keyn = 8 + 3 * (size_t)nb;
    if (keyn > tr->rb_keycap) {
        if (!rp_charge(tr, (keyn - tr->rb_keycap) * sizeof *tr->rb_key, "the re-blocking key"))
            return NULL;
        int64_t *k = realloc(tr->rb_key, keyn * sizeof *k);
        if (!k)
            return NULL;
        tr->rb_key = k;
        tr->rb_keycap = keyn;
    }
    int64_t *key = tr->rb_key;
    int64_t head[8] = { s->block, B0, s->nx, s->ny, s->nz, s->format, nb, sz != NULL };
    bool same = tr->rb_have && tr->rb_keyn == keyn && memcmp(key, head, sizeof head) == 0;
    for (int b = 0; b < nb; b++) {
        int64_t e[3] = { act[b], sz ? sz[b] : -1, (int64_t)c->blobs[3 + b] };
        same = same && memcmp(&key[8 + 3 * b], e, sizeof e) == 0;
    }
    if (same)
        return &tr->rb;
    /* Only well-formed blocks convert; anything else goes to the API as recorded. */
    bool comp = false;
    for (int b = 0; b < nb; b++) {
        const void *d;
        size_t bytes;
        if (!blob_of(tr, c, 3 + (uint32_t)b, &d, &bytes))
            return NULL;
        size_t raw = block_raw(&g0, s->format, b);
        if (act[b] == VX_SKIP)
            continue;
        if (act[b] == VX_RENDER_UNCOMPRESSED && d && bytes >= raw && (!sz || (size_t)sz[b] >= raw))
            continue;
        if (act[b] == VX_RENDER_COMPRESSED && d && sz && sz[b] > 0 && bytes >= (size_t)sz[b]) {
            comp = true;
            continue;
        }
        return NULL;
    }
    if (tr->rb_have)
        vxuFreeBlocks(&tr->rb);
    tr->rb_have = false;
    tr->mem_rb = 0;
    /* The converted volume holds every voxel (skipped blocks too), and once more
    ** compressed when the draw was. */
    double vox = (double)s->nx * (double)s->ny * (double)s->nz;
    double need = vox * (double)vx_format_raw_bytes(s->format, 1) * (comp ? 2.05 : 1.0);
    if (!rp_charge(tr, to_units(need), "re-blocking the volume"))
        return NULL;
    VXUblocks in;
    memset(&in, 0, sizeof in);
    in.nx = s->nx;
    in.ny = s->ny;
    in.nz = s->nz;
    in.block = B0;
    in.format = s->format;
    in.count = nb;
    in.nbx = g0.nbx;
    in.nby = g0.nby;
    in.nbz = g0.nbz;
    in.blocks = (void **)tr->ptrs;
    in.sizes = (VXsizei *)sz;
    in.actions = (VXenum *)act;
    if (vxuConvertBlocks(&in, s->block, &tr->rb) != VX_NO_ERROR)
        return NULL;
    if (comp) {
        /* Compressing turns every block compressed: keep the skips. */
        VXenum *keep = malloc((size_t)tr->rb.count * sizeof *keep);
        if (keep)
            memcpy(keep, tr->rb.actions, (size_t)tr->rb.count * sizeof *keep);
        if (!keep || vxuCompressBlocks(&tr->rb) != VX_NO_ERROR) {
            free(keep);
            vxuFreeBlocks(&tr->rb);
            return NULL;
        }
        for (int b = 0; b < tr->rb.count; b++)
            if (keep[b] == VX_SKIP)
                tr->rb.actions[b] = VX_SKIP;
        free(keep);
    }
    memcpy(key, head, sizeof head);
    for (int b = 0; b < nb; b++) {
        int64_t e[3] = { act[b], sz ? sz[b] : -1, (int64_t)c->blobs[3 + b] };
        memcpy(&key[8 + 3 * b], e, sizeof e);
    }
    tr->rb_keyn = keyn;
    tr->rb_have = true;
    tr->mem_rb = to_units(need);
    return &tr->rb;
}

static bool rp_draw_volume(trace_replay *tr, const trace_call *c, VXcontext *ctx, int cap_block)
{
    int nb = (int)c->i[0];
    bool hb = c->i[1], ha = c->i[2], hs = c->i[3];
    const vx_state *s = vx_context_state(ctx);
    vx_block_geom g;
    bool geom = s && vx_block_geom_init(&g, s->nx, s->ny, s->nz, s->block);
    if (!c->i[4]) {
        /* Arrays not recorded: the capture's API rejected the call before reading
        ** them. If this machine would read them, they are missing: pass NULL. */
        bool reads = geom && nb == g.count && hb && ha &&
                     !(s->field[VX_FIELD_INDEX].width > 0 && !s->has_index);
        rp_check(tr, !reads, "the capture rejected this draw, the replay machine would draw it");
        const void *const *blocks = hb && !reads ? (const void *const *)rp_dummy : NULL;
        vxDrawVolume(nb, blocks, ha ? (const VXenum *)rp_dummy : NULL,
                     hs ? (const VXsizei *)rp_dummy : NULL);
        return true;
    }
    if (nb < 1 || c->nblobs != (uint32_t)nb + 3 || !hb || !ha)
        return rp_fail(tr, "recorded arrays of %d blocks in %u blobs", nb, c->nblobs);
    const void *ad, *sd;
    size_t an, sn;
    if (!blob_of(tr, c, 0, &ad, &an) || !blob_of(tr, c, 1, &sd, &sn))
        return false;
    if (an != (size_t)nb * sizeof(VXenum) || sn != (hs ? (size_t)nb * sizeof(VXsizei) : 0))
        return rp_fail(tr, "actions (%zu bytes) or sizes (%zu bytes) do not hold %d blocks", an, sn, nb);
    const VXenum *act = ad;
    const VXsizei *sz = hs ? sd : NULL;
    if ((size_t)nb > tr->ptrcap) {
        if (!rp_charge(tr, ((uint64_t)nb - tr->ptrcap) * sizeof *tr->ptrs, "the block pointers"))
            return false;
        const void **p = realloc(tr->ptrs, (size_t)nb * sizeof *p);
        if (!p)
            return rp_fail(tr, "out of memory for %d block pointers", nb);
        tr->ptrs = p;
        tr->ptrcap = (size_t)nb;
    }
    for (int b = 0; b < nb; b++) {
        size_t bytes;
        if (!blob_of(tr, c, 3 + (uint32_t)b, &tr->ptrs[b], &bytes))
            return false;
    }
    if (geom && g.count != nb) {
        const VXUblocks *rb = rp_reblock(tr, c, s, cap_block, act, sz);
        if (tr->failed)
            return false;
        if (rb) {
            if (!rp_mask(tr, c, s))
                return false;
            tr->rep.reblocked++;
            vxDrawVolume(rb->count, (const void *const *)rb->blocks, rb->actions, rb->sizes);
            return true;
        }
    }
    if (geom && g.count == nb) {
        /* Each block must hold what the API reads from it on this context. */
        for (int b = 0; b < nb; b++) {
            const void *d;
            size_t bytes;
            if (!blob_of(tr, c, 3 + (uint32_t)b, &d, &bytes))
                return false;
            size_t raw = block_raw(&g, s->format, b);
            if (act[b] == VX_RENDER_UNCOMPRESSED) {
                bool rejected = sz && sz[b] >= 0 && (size_t)sz[b] < raw;
                if (d && bytes < raw && !rejected)
                    return rp_fail(tr, "block %d has %zu bytes, the draw reads %zu", b, bytes, raw);
            } else if (act[b] == VX_RENDER_COMPRESSED) {
                if (sz && sz[b] > 0 && d && bytes < (size_t)sz[b])
                    return rp_fail(tr, "compressed block %d has %zu bytes, its size says %d", b, bytes, sz[b]);
                if (!d && !(sz && sz[b] > 0))
                    tr->ptrs[b] = rp_dummy;  /* size <= 0: the API rejects it unread */
            }
        }
        if (!rp_mask(tr, c, s))
            return false;
    }
    vxDrawVolume(nb, tr->ptrs, act, sz);
    return true;
}

/* One record; `before`: ahead of the first frame replayed. */
static bool rp_exec(trace_replay *tr, const trace_call *c, const trace_replay_callbacks *cb)
{
    tr->c = c;
    if (!slots_ok(tr, c))
        return false;
    if (c->op >= TRACE_REC_FIRST) {
        if (c->op == TRACE_REC_CONTEXT) {
            rp_ctx *e = cx_add(tr, (uint64_t)c->i[0]);
            if (!e)
                return false;
            e->cap_block = c->i[1] >= 1 && c->i[1] <= 512 ? (int)c->i[1] : 0;
        } else if (c->op == TRACE_REC_CARRY) {
            tr->carry = c->i[0] != 0;
        }
        return true;
    }
    if (tr->before && trace_op_draws(c->op))
        return true;
    tr->rep.records++;
    if (tr->before)
        tr->rep.carried++;
    if (c->op == VX_OP_CREATE_CONTEXT)
        return rp_create(tr, c, cb);
    VXcontext *ctx = cx_live(tr, c->context);
    if (c->context && !ctx)
        tr->rep.unknown_context++;
    if (vxGetCurrentContext() != ctx)
        vxMakeCurrent(ctx);
    if (!rp_work(tr, rp_cost(c, vx_context_state(ctx))))
        return false;
    const int64_t *i = c->i;
    const double *d = c->d;
    float f[4] = { 0, 0, 0, 0 };
    switch ((vx_opcode)c->op) {
    case VX_OP_DESTROY_CONTEXT: {
        /* Kept alive for the caller (see replay.h); a destroyed current leaves none. */
        rp_ctx *e = i[0] && !i[1] ? cx_find(tr, (uint64_t)i[0]) : NULL;
        if (e && e->ctx && !e->gone) {
            e->gone = true;
            if (vxGetCurrentContext() == e->ctx)
                vxMakeCurrent(NULL);
        }
        break;
    }
    case VX_OP_MAKE_CURRENT:
        vxMakeCurrent(i[1] ? not_live() : cx_live(tr, (uint64_t)i[0]));
        break;
    case VX_OP_GET_ERROR: {
        VXenum e = vxGetError();
        rp_check(tr, e == (VXenum)i[0], "recorded 0x%x, replay 0x%x", (unsigned)i[0], e);
        break;
    }
    case VX_OP_SWAP_BUFFERS:    vxSwapBuffers(); break;
    case VX_OP_FINISH:          vxFinish(); break;
    case VX_OP_ENABLE:          vxEnable((VXenum)i[0]); break;
    case VX_OP_DISABLE:         vxDisable((VXenum)i[0]); break;
    case VX_OP_IS_ENABLED: {
        VXboolean r = vxIsEnabled((VXenum)i[0]);
        rp_check(tr, r == (VXboolean)i[1], "cap 0x%x: recorded %d, replay %d", (unsigned)i[0],
                 (int)i[1], r);
        break;
    }
    case VX_OP_GET_STRING: {
        const char *r = vxGetString((VXenum)i[0]), *rec = NULL;
        if (i[1] && !string_of(tr, c, 0, &rec))
            return false;
        rp_check(tr, (r != NULL) == (rec != NULL) && (!r || strcmp(r, rec) == 0),
                 "name 0x%x: recorded \"%s\", replay \"%s\"", (unsigned)i[0], rec ? rec : "NULL",
                 r ? r : "NULL");
        break;
    }
    case VX_OP_VOLUME_SIZE:     vxVolumeSize((VXint)i[0], (VXint)i[1], (VXint)i[2]); break;
    case VX_OP_VOLUME_SPACING:  vxVolumeSpacing(d[0], d[1], d[2]); break;
    case VX_OP_VOLUME_FORMAT:   vxVolumeFormat((VXenum)i[0]); break;
    case VX_OP_DRAW_VOLUME: {
        rp_ctx *e = cx_find(tr, c->context);
        return rp_draw_volume(tr, c, ctx, e ? e->cap_block : 0);
    }
    case VX_OP_VISIBILITY_MASK:
        /* The bytes come with each draw (rp_mask); until then a stand-in. */
        vxVisibilityMask(i[0] ? (const VXubyte *)rp_dummy : NULL);
        break;
    case VX_OP_GRADIENTF:       vxGradientf((VXenum)i[0], d[0]); break;
    case VX_OP_CLASSIFY_FIELD:  vxClassifyField((VXenum)i[0], (VXint)i[1], (VXint)i[2]); break;
    case VX_OP_LOOKUP_TABLE:    return rp_lookup_table(tr, c, ctx);
    case VX_OP_CLASSIFYF:       vxClassifyf((VXenum)i[0], d[0]); break;
    case VX_OP_LIGHTFV:
        if (!to_floats(tr, c, 4, f))
            return false;
        vxLightfv((VXenum)i[0], (VXenum)i[1], i[2] ? f : NULL);
        break;
    case VX_OP_LIGHTF:
        if (!to_floats(tr, c, 1, f))
            return false;
        vxLightf((VXenum)i[0], (VXenum)i[1], f[0]);
        break;
    case VX_OP_LIGHT_MODELFV:
        if (!to_floats(tr, c, 4, f))
            return false;
        vxLightModelfv((VXenum)i[0], i[1] ? f : NULL);
        break;
    case VX_OP_LIGHT_MODELI:    vxLightModeli((VXenum)i[0], (VXint)i[1]); break;
    case VX_OP_MATERIALFV:
        if (!to_floats(tr, c, 4, f))
            return false;
        vxMaterialfv((VXenum)i[0], i[1] ? f : NULL);
        break;
    case VX_OP_MATERIALF:
        if (!to_floats(tr, c, 1, f))
            return false;
        vxMaterialf((VXenum)i[0], f[0]);
        break;
    case VX_OP_MATRIX_MODE:     vxMatrixMode((VXenum)i[0]); break;
    case VX_OP_LOAD_IDENTITY:   vxLoadIdentity(); break;
    case VX_OP_LOAD_MATRIXD:    vxLoadMatrixd(i[0] ? d : NULL); break;
    case VX_OP_MULT_MATRIXD:    vxMultMatrixd(i[0] ? d : NULL); break;
    case VX_OP_PUSH_MATRIX:     vxPushMatrix(); break;
    case VX_OP_POP_MATRIX:      vxPopMatrix(); break;
    case VX_OP_TRANSLATED:      vxTranslated(d[0], d[1], d[2]); break;
    case VX_OP_ROTATED:         vxRotated(d[0], d[1], d[2], d[3]); break;
    case VX_OP_SCALED:          vxScaled(d[0], d[1], d[2]); break;
    case VX_OP_ORTHO:           vxOrtho(d[0], d[1], d[2], d[3], d[4], d[5]); break;
    case VX_OP_FRUSTUM:         vxFrustum(d[0], d[1], d[2], d[3], d[4], d[5]); break;
    case VX_OP_VIEWPORT:        vxViewport((VXint)i[0], (VXint)i[1], (VXsizei)i[2], (VXsizei)i[3]); break;
    case VX_OP_DEPTH_RANGE:     vxDepthRange(d[0], d[1]); break;
    case VX_OP_SAMPLE_DISTANCE: vxSampleDistance(d[0]); break;
    case VX_OP_INTERPOLATION:   vxInterpolation((VXenum)i[0]); break;
    case VX_OP_ORDERING:        vxOrdering((VXenum)i[0]); break;
    case VX_OP_ORDERINGF:       vxOrderingf((VXenum)i[0], d[0]); break;
    case VX_OP_DEPTH_FUNC:      vxDepthFunc((VXenum)i[0]); break;
    case VX_OP_DEPTH_MASK:      vxDepthMask((VXboolean)i[0]); break;
    case VX_OP_ALPHA_FUNC:      vxAlphaFunc((VXenum)i[0], d[0]); break;
    case VX_OP_BLEND_FUNC:      vxBlendFunc((VXenum)i[0], (VXenum)i[1]); break;
    case VX_OP_BLEND_EQUATION:  vxBlendEquation((VXenum)i[0]); break;
    case VX_OP_COLOR_MASK:
        vxColorMask((VXboolean)i[0], (VXboolean)i[1], (VXboolean)i[2], (VXboolean)i[3]);
        break;
    case VX_OP_CLEAR_COLOR:
        if (!to_floats(tr, c, 4, f))
            return false;
        vxClearColor(f[0], f[1], f[2], f[3]);
        break;
    case VX_OP_CLEAR_DEPTH:     vxClearDepth(d[0]); break;
    case VX_OP_CLEAR:           vxClear((VXbitfield)i[0]); break;
    case VX_OP_SHADE_MODEL:     vxShadeModel((VXenum)i[0]); break;
    case VX_OP_DRAW_TRIANGLES:  return rp_triangles(tr, c);
    case VX_OP_READ_PIXELS:     return rp_read_pixels(tr, c, ctx);
    case VX_OP_GET_INTEGERV:
    case VX_OP_GET_DOUBLEV:
    case VX_OP_GET_BOOLEANV:    rp_get(tr, c); break;
    case VX_OP_GET_LIGHTFV:
    case VX_OP_GET_MATERIALFV:  rp_get_fv(tr, c); break;
    case VX_OP_GET_LOOKUP_TABLE: return rp_get_lut(tr, c, ctx);
    default:
        return rp_fail(tr, "opcode %u cannot be replayed", c->op);
    }
    return true;
}

/* ---- the public interface ---- */

void trace_replay_opts_default(trace_replay_opts *o)
{
    o->max_work = TRACE_REPLAY_MAX_WORK;
    o->max_memory = TRACE_REPLAY_MAX_MEMORY;
    o->max_trace_memory = TRACE_REPLAY_MAX_TRACE_MEMORY;
    o->max_seconds = TRACE_REPLAY_MAX_SECONDS;
}

trace_replay *trace_replay_open_reader(trace_reader *r, char *err, size_t errlen)
{
    return trace_replay_open_reader_opts(r, NULL, err, errlen);
}

trace_replay *trace_replay_open_reader_opts(trace_reader *r, const trace_replay_opts *o,
                                            char *err, size_t errlen)
{
    if (!r) {
        snprintf(err, errlen, "trace: no reader");
        return NULL;
    }
    trace_replay *tr = calloc(1, sizeof *tr);
    if (!tr) {
        snprintf(err, errlen, "trace: out of memory");
        trace_reader_close(r);
        return NULL;
    }
    tr->r = r;
    if (o)
        tr->o = *o;
    else
        trace_replay_opts_default(&tr->o);
    return tr;
}

trace_replay *trace_replay_open(const char *path, char *err, size_t errlen)
{
    return trace_replay_open_opts(path, NULL, err, errlen);
}

trace_replay *trace_replay_open_opts(const char *path, const trace_replay_opts *o,
                                     char *err, size_t errlen)
{
    trace_replay_opts def;
    if (!o) {
        trace_replay_opts_default(&def);
        o = &def;
    }
    trace_reader_opts ro;
    trace_reader_opts_default(&ro);
    if (o->max_trace_memory) {
        ro.max_memory = o->max_trace_memory;
        if (ro.max_body > ro.max_memory)
            ro.max_body = ro.max_memory;
    }
    trace_reader *r = trace_reader_open(path, &ro, err, errlen);
    if (!r)
        return NULL;
    const trace_info *in = trace_reader_info(r);
    if (in->warning[0])
        fprintf(stderr, "trace: %s: %s\n", path, in->warning);
    return trace_replay_open_reader_opts(r, o, err, errlen);
}

void trace_replay_close(trace_replay *tr)
{
    if (!tr)
        return;
    cx_destroy_all(tr);
    if (tr->rb_have)
        vxuFreeBlocks(&tr->rb);
    free(tr->rb_key);
    free(tr->cx);
    free(tr->ptrs);
    free(tr->out);
    free(tr->vis);
    trace_reader_close(tr->r);
    free(tr);
}

const trace_info *trace_replay_info(const trace_replay *tr) { return trace_reader_info(tr->r); }
trace_reader *trace_replay_reader(trace_replay *tr) { return tr->r; }
const trace_replay_report *trace_replay_last_report(const trace_replay *tr) { return &tr->rep; }
int trace_replay_capture_block(const trace_replay *tr) { return tr->creating_block; }

int trace_replay_frames(const trace_replay *tr)
{
    uint64_t n = trace_reader_info(tr->r)->frames;
    return n > INT32_MAX ? INT32_MAX : (int)n;
}

int trace_replay_run(trace_replay *tr, int first, int last, const trace_replay_callbacks *cb,
                     char *err, size_t errlen)
{
    const trace_info *in = trace_reader_info(tr->r);
    uint64_t nf = in->frames, start = 0, end = in->records;
    tr->failed = false;
    tr->c = NULL;
    if (first < 0 || last < -1) {
        snprintf(err, errlen, "%s: frames %d-%d: negative frame number", trace_reader_name(tr->r),
                 first, last);
        return 0;
    }
    if (nf == 0) {
        if (first != 0 || last != -1) {
            snprintf(err, errlen, "%s: frames %d-%d: the trace has no frames", trace_reader_name(tr->r),
                     first, last);
            return 0;
        }
    } else {
        uint64_t l = last < 0 ? nf - 1 : (uint64_t)last;
        if ((uint64_t)first > l || l >= nf) {
            snprintf(err, errlen, "%s: frames %d-%d outside the trace's 0-%" PRIu64,
                     trace_reader_name(tr->r), first, last, nf - 1);
            return 0;
        }
        trace_frame f;
        trace_reader_frame(tr->r, (uint64_t)first, &f);
        start = f.first_record;
        trace_reader_frame(tr->r, l, &f);
        end = l == nf - 1 ? in->records : f.last_record + 1;
    }
    cx_destroy_all(tr);
    memset(&tr->rep, 0, sizeof tr->rep);
    tr->rep.memory_peak = rp_memory(tr);
    tr->carry = false;
    clock_gettime(CLOCK_MONOTONIC, &tr->t0);
    VXcontext *saved = vxGetCurrentContext();
    uint64_t fk = 0;
    trace_frame nextf = { 0, 0, 0, 0, 0, 0 };
    bool have_next = trace_reader_frame(tr->r, 0, &nextf);
    if (!trace_reader_seek(tr->r, 0))
        rp_fail(tr, "%s", trace_reader_error(tr->r));
    trace_call c;
    for (uint64_t n = 0; n < end && !tr->failed; n++) {
        int got = trace_reader_next(tr->r, &c);
        if (got != 1) {
            tr->c = NULL;
            if (got < 0)
                snprintf(tr->err, sizeof tr->err, "%s", trace_reader_error(tr->r));
            else
                snprintf(tr->err, sizeof tr->err, "%s: the records end at %" PRIu64 ", before %" PRIu64,
                         trace_reader_name(tr->r), n, end);
            tr->failed = true;
            break;
        }
        tr->before = n < start;
        tr->c = &c;
        if (!rp_in_time(tr) || !rp_exec(tr, &c, cb))
            break;
        bool boundary = have_next && nextf.last_record == n;
        if (boundary != (c.op == VX_OP_SWAP_BUFFERS)) {
            rp_fail(tr, boundary ? "frame %" PRIu64 " should end here with vxSwapBuffers"
                                 : "a vxSwapBuffers the frame table does not have (frame %" PRIu64 ")", fk);
            break;
        }
        if (boundary) {
            if (!tr->before) {
                tr->rep.frames++;
                VXcontext *ctx = cx_live(tr, c.context);
                if (cb && cb->frame && ctx)
                    cb->frame(cb->arg, ctx, fk > INT32_MAX ? INT32_MAX : (int)fk);
            }
            fk++;
            have_next = trace_reader_frame(tr->r, fk, &nextf);
        }
    }
    tr->c = NULL;
    tr->before = false;
    tr->rep.memory = rp_memory(tr);
    if (vxGetCurrentContext() != saved)
        vxMakeCurrent(saved);
    if (tr->failed) {
        snprintf(err, errlen, "%s", tr->err);
        return 0;
    }
    return 1;
}

bool trace_replay_frame_image(trace_replay *tr, int frame, int *w, int *h, const uint8_t **rgba)
{
    trace_frame f;
    *rgba = NULL;
    *w = *h = 0;
    if (frame < 0 || !trace_reader_frame(tr->r, (uint64_t)frame, &f) || !f.image_blob)
        return false;
    const void *d;
    size_t n;
    if (!trace_reader_blob(tr->r, f.image_blob, &d, &n) || n != (size_t)f.image_w * f.image_h * 4)
        return false;
    *w = (int)f.image_w;
    *h = (int)f.image_h;
    *rgba = d;
    return true;
}

uint8_t *trace_replay_read_image(VXcontext *ctx, int *w, int *h)
{
    const vx_state *s = vx_context_state(ctx);
    vx_backend *be = vx_context_backend(ctx);
    if (!s || !be || s->width < 1 || s->height < 1)
        return NULL;
    size_t n = (size_t)s->width * (size_t)s->height * 4;
    uint8_t *p = calloc(n, 1);
    if (!p)
        return NULL;
    if (be->ops && be->ops->read_pixels)
        be->ops->read_pixels(be, 0, 0, s->width, s->height, VX_RGBA, VX_UNSIGNED_BYTE, p);
    *w = s->width;
    *h = s->height;
    return p;
}
