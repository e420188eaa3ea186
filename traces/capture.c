/*
** traces/capture.c -- the trace recorder: the sink the API layer reports every
** call to (api/vx_capture_hooks.h), writing a trace file (traces/trace_format.h).
**
** Started by VX_TRACE=path (at the first vxCreateContext) or vxBeginCapture,
** ended by vxEndCapture or at exit. Environment:
**   VX_TRACE_IMAGES=1   store each frame's RGBA8 image at vxSwapBuffers, read
**                       through the backend, so no API state (errors) changes;
**   VX_TRACE_LEVEL=N    zstd level 1..19 (default 3), 0 to store uncompressed.
**
** The application must not notice: a write error prints one line on stderr and
** stops the recording, never the program. Records are serialised by one mutex;
** a frame is closed inside the vxSwapBuffers record, under that mutex, so the
** frames of several threads cannot interleave with their records.
**
** A context that already existed when the capture began is recreated in the
** trace from its state (a TRACE_REC_SNAPSHOT) the first time one of its calls
** is recorded. A snapshot cannot see the pending error, the matrices below the
** top of a stack, or the frame buffer's contents (docs/trace-format.md).
*/
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/vx_backend.h"
#include "api/vx_capture_hooks.h"
#include "traces/replay.h"
#include "traces/trace_format.h"

typedef struct recorder {
    pthread_mutex_t  lock;
    trace_writer    *w;
    char             path[256];
    bool             images;
    bool             failed;        /* the writer failed: nothing more is recorded */
    uint64_t        *known;         /* contexts the trace has created or snapshotted */
    size_t           nknown, capknown;
    uint64_t        *ids;           /* blob id scratch */
    size_t           idcap;
    vx_capture_sink  sink;
} recorder;

/* Set while the recorder itself calls the API (snapshot queries), whose own
** records must not re-enter it. */
static _Thread_local bool rec_busy;

static void rec_stop_failed(recorder *r)
{
    if (r->failed)
        return;
    r->failed = true;
    fprintf(stderr, "voxelator: trace %s: %s; recording stopped (the program is not affected)\n",
            r->path, trace_writer_error(r->w));
}

static bool rec_known(const recorder *r, uint64_t id)
{
    for (size_t k = 0; k < r->nknown; k++)
        if (r->known[k] == id)
            return true;
    return false;
}

static void rec_add_known(recorder *r, uint64_t id)
{
    if (rec_known(r, id))
        return;
    if (r->nknown == r->capknown) {
        size_t n = r->capknown ? r->capknown * 2 : 16;
        uint64_t *p = realloc(r->known, n * sizeof *p);
        if (!p)
            return;     /* worst case a context is snapshotted twice */
        r->known = p;
        r->capknown = n;
    }
    r->known[r->nknown++] = id;
}

/* One record with its blobs; false once the writer has failed. */
static bool rec_write(recorder *r, uint32_t op, uint64_t context, const int64_t i[8],
                      const double d[16], const vx_capture_blob *blobs, int nblobs)
{
    if (r->failed)
        return false;
    size_t n = nblobs > 0 ? (size_t)nblobs : 0;
    if (n > r->idcap) {
        uint64_t *p = realloc(r->ids, n * sizeof *p);
        if (!p) {
            fprintf(stderr, "voxelator: trace %s: out of memory; recording stopped\n", r->path);
            r->failed = true;
            return false;
        }
        r->ids = p;
        r->idcap = n;
    }
    for (size_t k = 0; k < n; k++)
        if (!trace_writer_blob(r->w, blobs[k].data, blobs[k].bytes, &r->ids[k])) {
            rec_stop_failed(r);
            return false;
        }
    if (!trace_writer_record(r->w, op, context, i, d, r->ids, (uint32_t)n, NULL)) {
        rec_stop_failed(r);
        return false;
    }
    return true;
}

/* A synthesised API record with up to four integer and sixteen double slots. */
static void syn(recorder *r, uint32_t op, uint64_t ctx, int64_t i0, int64_t i1, int64_t i2,
                int64_t i3, const double *d, int nd)
{
    int64_t i[8] = { i0, i1, i2, i3, 0, 0, 0, 0 };
    double dv[16] = { 0 };
    for (int k = 0; k < nd && k < 16; k++)
        dv[k] = d[k];
    rec_write(r, op, ctx, i, dv, NULL, 0);
}

static void syn_d(recorder *r, uint32_t op, uint64_t ctx, int64_t i0, double a, double b,
                  double c, double e)
{
    double d[4] = { a, b, c, e };
    syn(r, op, ctx, i0, 0, 0, 0, d, 4);
}

/* vxLightfv/vxMaterialfv/vxLightModelfv with four values: i slots as the API fills them. */
static void syn_fv(recorder *r, uint32_t op, uint64_t ctx, int64_t i0, int64_t i1, bool with_i1,
                   const double v[4], int n)
{
    if (with_i1)
        syn(r, op, ctx, i0, i1, 1, n, v, n);
    else
        syn(r, op, ctx, i0, 1, n, 0, v, n);
}

/* The machine a context was made with, exactly as vxCreateContext was given it
** (an INI path, a registry kind), not guessed from its renderer string. */
static void rec_context_info(recorder *r, uint64_t id, VXcontext *c)
{
    const vx_state *s = vx_context_state(c);
    const char *machine = vx_context_machine(c);
    int64_t i[8] = { (int64_t)id, s->block, s->lut_size, s->width, s->height, 0, 0, 0 };
    double d[16] = { 0 };
    vx_capture_blob b = { machine, machine ? strlen(machine) + 1 : 0 };
    rec_write(r, TRACE_REC_CONTEXT, 0, i, d, &b, 1);
}

/* The context's settings as VX_OP_CREATE_CONTEXT carries them: each string with
** its NUL, concatenated. *bytes 0 (and NULL) when there are none. */
static char *settings_blob(const char *const *set, int64_t *count, size_t *bytes)
{
    size_t n = 0;
    int64_t k = 0;
    for (; set && set[k]; k++)
        n += strlen(set[k]) + 1;
    *count = k;
    *bytes = 0;
    char *b = n ? malloc(n) : NULL;
    if (!b)
        return NULL;
    for (int64_t j = 0; j < k; j++) {
        size_t l = strlen(set[j]) + 1;
        memcpy(b + *bytes, set[j], l);
        *bytes += l;
    }
    return b;
}

/* Recreates the current context (id) from its state: a vxCreateContext with the
** machine and settings it was created with, then one call per piece of state. */
static void rec_snapshot(recorder *r, uint64_t id)
{
    VXcontext *c = vxGetCurrentContext();
    const vx_state *s = vx_context_state(c);
    if (!s)
        return;
    int64_t si[8] = { (int64_t)id, 0, 0, 0, 0, 0, 0, 0 };
    double zd[16] = { 0 };
    rec_write(r, TRACE_REC_SNAPSHOT, 0, si, zd, NULL, 0);
    rec_context_info(r, id, c);
    const char *machine = vx_context_machine(c);
    int64_t nset;
    size_t setbytes;
    char *set = settings_blob(vx_context_settings(c), &nset, &setbytes);
    if (nset > 0 && !set) {
        fprintf(stderr, "voxelator: trace %s: out of memory; recording stopped\n", r->path);
        r->failed = true;
        return;
    }
    int64_t ci[8] = { s->width, s->height, machine != NULL, nset, (int64_t)id, 0, 0, 0 };
    vx_capture_blob cb[2] = { { machine, machine ? strlen(machine) + 1 : 0 }, { set, setbytes } };
    rec_write(r, VX_OP_CREATE_CONTEXT, 0, ci, zd, cb, 2);
    free(set);

    uint64_t x = id;
    syn(r, VX_OP_VOLUME_SIZE, x, s->nx, s->ny, s->nz, 0, NULL, 0);
    syn(r, VX_OP_VOLUME_SPACING, x, 0, 0, 0, 0, s->spacing, 3);
    syn(r, VX_OP_VOLUME_FORMAT, x, s->format, 0, 0, 0, NULL, 0);
    struct { VXenum cap; bool on; } caps[] = {
        { VX_VISIBILITY_TEST, s->visibility_test }, { VX_LIGHTING, s->lighting },
        { VX_DEPTH_TEST, s->depth_test }, { VX_ALPHA_TEST, s->alpha_test }, { VX_BLEND, s->blend },
        { VX_COLOR_MATERIAL, s->color_material }, { VX_EARLY_RAY_TERMINATION, s->early_termination },
    };
    for (size_t k = 0; k < sizeof caps / sizeof caps[0]; k++)
        syn(r, caps[k].on ? VX_OP_ENABLE : VX_OP_DISABLE, x, caps[k].cap, 0, 0, 0, NULL, 0);
    syn(r, VX_OP_VISIBILITY_MASK, x, s->mask != NULL, 0, 0, 0, NULL, 0);
    syn_d(r, VX_OP_GRADIENTF, x, VX_GRADIENT_MAGNITUDE_SCALE, s->gradient_scale, 0, 0, 0);
    syn_d(r, VX_OP_GRADIENTF, x, VX_GRADIENT_EPSILON, s->gradient_epsilon, 0, 0, 0);
    static const VXenum fields[3] = { VX_INTENSITY, VX_GRADIENT_MAGNITUDE, VX_INDEX };
    for (int f = 0; f < 3; f++)
        syn(r, VX_OP_CLASSIFY_FIELD, x, fields[f], s->field[f].width, s->field[f].shift, 0, NULL, 0);
    {
        int64_t li[8] = { s->lut_size, VX_FLOAT, 1, 1, 0, 0, 0, 0 };
        vx_capture_blob lb = { s->lut, (size_t)s->lut_size * 4 * sizeof(float) };
        rec_write(r, VX_OP_LOOKUP_TABLE, x, li, zd, &lb, 1);
    }
    syn_d(r, VX_OP_CLASSIFYF, x, VX_LUT_REFERENCE_DISTANCE, s->lut_ref_distance, 0, 0, 0);
    /* Light positions are kept in eye space: load a matrix whose last column is
    ** the position and give (0,0,0,1), which the API maps onto it exactly. */
    syn(r, VX_OP_MATRIX_MODE, x, VX_MODELVIEW, 0, 0, 0, NULL, 0);
    for (int l = 0; l < VX_NUM_LIGHTS; l++) {
        const vx_light *L = &s->light[l];
        VXenum light = VX_LIGHT0 + (VXenum)l;
        syn(r, L->enabled ? VX_OP_ENABLE : VX_OP_DISABLE, x, light, 0, 0, 0, NULL, 0);
        syn_fv(r, VX_OP_LIGHTFV, x, light, VX_AMBIENT, true, L->ambient, 4);
        syn_fv(r, VX_OP_LIGHTFV, x, light, VX_DIFFUSE, true, L->diffuse, 4);
        syn_fv(r, VX_OP_LIGHTFV, x, light, VX_SPECULAR, true, L->specular, 4);
        static const VXenum att[3] = { VX_CONSTANT_ATTENUATION, VX_LINEAR_ATTENUATION,
                                       VX_QUADRATIC_ATTENUATION };
        for (int a = 0; a < 3; a++) {
            double v = L->attenuation[a];
            syn(r, VX_OP_LIGHTF, x, light, att[a], 0, 0, &v, 1);
        }
        double m[16] = { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, L->position[0], L->position[1],
                         L->position[2], L->position[3] };
        syn(r, VX_OP_LOAD_MATRIXD, x, 1, 0, 0, 0, m, 16);
        const double unit[4] = { 0, 0, 0, 1 };
        syn_fv(r, VX_OP_LIGHTFV, x, light, VX_POSITION, true, unit, 4);
    }
    syn_fv(r, VX_OP_LIGHT_MODELFV, x, VX_LIGHT_MODEL_AMBIENT, 0, false, s->light_model_ambient, 4);
    syn(r, VX_OP_LIGHT_MODELI, x, VX_LIGHT_MODEL_LOCAL_VIEWER, s->local_viewer, 0, 0, NULL, 0);
    syn(r, VX_OP_LIGHT_MODELI, x, VX_LIGHT_MODEL_TWO_SIDE, s->two_side, 0, 0, NULL, 0);
    syn_fv(r, VX_OP_MATERIALFV, x, VX_SPECULAR, 0, false, s->mat_specular, 4);
    syn_fv(r, VX_OP_MATERIALFV, x, VX_EMISSION, 0, false, s->mat_emission, 4);
    {
        double v = s->mat_shininess;
        syn(r, VX_OP_MATERIALF, x, VX_SHININESS, 0, 0, 0, &v, 1);
    }
    /* The stacks: their depth, the top matrix standing in for the hidden entries. */
    VXint depth[2] = { 1, 1 }, mode = VX_MODELVIEW;
    vxGetIntegerv(VX_MODELVIEW_STACK_DEPTH, &depth[0]);
    vxGetIntegerv(VX_PROJECTION_STACK_DEPTH, &depth[1]);
    vxGetIntegerv(VX_MATRIX_MODE, &mode);
    const VXenum modes[2] = { VX_MODELVIEW, VX_PROJECTION };
    const double *top[2] = { s->modelview, s->projection };
    for (int k = 0; k < 2; k++) {
        syn(r, VX_OP_MATRIX_MODE, x, modes[k], 0, 0, 0, NULL, 0);
        syn(r, VX_OP_LOAD_MATRIXD, x, 1, 0, 0, 0, top[k], 16);
        for (int p = 1; p < depth[k] && p < VX_STACK_DEPTH; p++)
            syn(r, VX_OP_PUSH_MATRIX, x, 0, 0, 0, 0, NULL, 0);
    }
    syn(r, VX_OP_MATRIX_MODE, x, mode, 0, 0, 0, NULL, 0);
    syn(r, VX_OP_VIEWPORT, x, s->viewport[0], s->viewport[1], s->viewport[2], s->viewport[3], NULL, 0);
    syn(r, VX_OP_DEPTH_RANGE, x, 0, 0, 0, 0, s->depth_range, 2);
    syn_d(r, VX_OP_SAMPLE_DISTANCE, x, 0, s->sample_distance, 0, 0, 0);
    syn(r, VX_OP_INTERPOLATION, x, s->interpolation, 0, 0, 0, NULL, 0);
    syn(r, VX_OP_ORDERING, x, s->ordering, 0, 0, 0, NULL, 0);
    syn_d(r, VX_OP_ORDERINGF, x, VX_TERMINATION_THRESHOLD, s->termination_threshold, 0, 0, 0);
    syn(r, VX_OP_DEPTH_FUNC, x, s->depth_func, 0, 0, 0, NULL, 0);
    syn(r, VX_OP_DEPTH_MASK, x, s->depth_mask, 0, 0, 0, NULL, 0);
    syn_d(r, VX_OP_ALPHA_FUNC, x, s->alpha_func, s->alpha_ref, 0, 0, 0);
    syn(r, VX_OP_BLEND_FUNC, x, s->blend_src, s->blend_dst, 0, 0, NULL, 0);
    syn(r, VX_OP_BLEND_EQUATION, x, s->blend_equation, 0, 0, 0, NULL, 0);
    syn(r, VX_OP_COLOR_MASK, x, s->color_mask[0], s->color_mask[1], s->color_mask[2],
        s->color_mask[3], NULL, 0);
    syn(r, VX_OP_CLEAR_COLOR, x, 0, 0, 0, 0, s->clear_color, 4);
    syn_d(r, VX_OP_CLEAR_DEPTH, x, 0, s->clear_depth, 0, 0, 0);
    syn(r, VX_OP_SHADE_MODEL, x, s->shade_model, 0, 0, 0, NULL, 0);
}

/* The frame image of the current context, if it is the one that swapped. */
static void rec_frame(recorder *r, uint64_t context)
{
    uint64_t img = 0;
    int w = 0, h = 0;
    if (r->images && context != 0) {
        VXcontext *c = vxGetCurrentContext();
        uint8_t *rgba = vx_context_id(c) == context ? trace_replay_read_image(c, &w, &h) : NULL;
        if (rgba && !trace_writer_blob(r->w, rgba, (size_t)w * (size_t)h * 4, &img))
            rec_stop_failed(r);
        free(rgba);
    }
    if (!r->failed && !trace_writer_frame(r->w, context, img, img ? (uint32_t)w : 0,
                                          img ? (uint32_t)h : 0))
        rec_stop_failed(r);
}

static void rec_record(void *ctx, vx_opcode op, const vx_capture_args *a,
                       const vx_capture_blob *blobs, int nblobs)
{
    recorder *r = ctx;
    if (rec_busy)
        return;
    pthread_mutex_lock(&r->lock);
    rec_busy = true;
    if (!r->failed) {
        /* First sight of a context from before the capture: recreate it. */
        if (a->context != 0 && !rec_known(r, a->context) &&
            vx_context_id(vxGetCurrentContext()) == a->context) {
            rec_add_known(r, a->context);
            rec_snapshot(r, a->context);
        }
        if (op == VX_OP_CREATE_CONTEXT && a->i[4] != 0) {
            uint64_t id = (uint64_t)a->i[4];
            VXcontext *c = vxGetCurrentContext();
            if (vx_context_id(c) == id)
                rec_context_info(r, id, c);
            rec_add_known(r, id);
        }
        rec_write(r, op, a->context, a->i, a->d, blobs, nblobs);
        if (op == VX_OP_SWAP_BUFFERS && !r->failed)
            rec_frame(r, a->context);
    }
    rec_busy = false;
    pthread_mutex_unlock(&r->lock);
}

static void rec_frame_hook(void *ctx, uint64_t context)
{
    /* The frame was closed by the vxSwapBuffers record itself (see the top). */
    (void)ctx;
    (void)context;
}

static void rec_stop(void *ctx)
{
    recorder *r = ctx;
    pthread_mutex_lock(&r->lock);
    char err[512];
    if (!trace_writer_close(r->w, err, sizeof err) && !r->failed)
        fprintf(stderr, "voxelator: trace %s: %s\n", r->path, err);
    r->w = NULL;
    pthread_mutex_unlock(&r->lock);
    pthread_mutex_destroy(&r->lock);
    free(r->known);
    free(r->ids);
    free(r);
}

/* An environment integer in lo..hi, or def. */
static int env_int(const char *name, int lo, int hi, int def)
{
    const char *v = getenv(name);
    if (!v || !*v)
        return def;
    char *end;
    long n = strtol(v, &end, 10);
    if (*end || n < lo || n > hi) {
        fprintf(stderr, "voxelator: %s=%s: expected an integer %d..%d; using %d\n", name, v, lo, hi, def);
        return def;
    }
    return (int)n;
}

static VXenum rec_open(const char *path)
{
    if (!path || !*path) {
        vx_set_detail("capture: no path");
        return VX_INVALID_VALUE;
    }
    if (vx_capture) {
        vx_set_detail("capture into \"%s\": a capture is already active", path);
        return VX_INVALID_OPERATION;
    }
    recorder *r = calloc(1, sizeof *r);
    if (!r) {
        vx_set_detail("capture into \"%s\": out of memory", path);
        return VX_OUT_OF_MEMORY;
    }
    trace_writer_opts o;
    trace_writer_opts_default(&o);
    o.level = env_int("VX_TRACE_LEVEL", 0, 19, 3);
    o.producer = "vxsim recorder";
    r->images = env_int("VX_TRACE_IMAGES", 0, 1, 0) == 1;
    snprintf(r->path, sizeof r->path, "%s", path);
    char err[512];
    r->w = trace_writer_create(path, &o, err, sizeof err);
    if (!r->w) {
        vx_set_detail("capture: %s", err);
        free(r);
        return VX_INVALID_VALUE;
    }
    pthread_mutex_init(&r->lock, NULL);
    r->sink.record = rec_record;
    r->sink.frame = rec_frame_hook;
    r->sink.stop = rec_stop;
    r->sink.ctx = r;
    vx_capture = &r->sink;
    return VX_NO_ERROR;
}

static void rec_close(void)
{
    vx_capture_sink *s = vx_capture;
    vx_capture = NULL;
    if (s && s->stop)
        s->stop(s->ctx);
}

/* The API names no recorder: this file installs itself when the library loads.
** A static link keeps this object only if something refers to it, so the
** Makefile and vxsim.pc pass -Wl,-u,vx_trace_recorder. */
const vx_capture_recorder vx_trace_recorder = { rec_open, rec_close };

__attribute__((constructor)) static void rec_install(void)
{
    vx_capture_install(&vx_trace_recorder);
}
