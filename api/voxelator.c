/*
** api/voxelator.c -- the Voxelator API layer's core: contexts (created through
** the machine registry, api/vx_machine.h), sticky errors, capabilities, the
** capture hooks and frame boundaries. The calls themselves are grouped by the
** part of the pipeline they set: vx_volume.c (sections 1-6: volume, draw,
** visibility, gradients, classification), vx_shading.c (7), vx_transform.c
** (8-12), vx_framebuffer.c (clears, triangles, read-back), vx_queries.c (13),
** vx_counters.c (frames and performance counters); vx_context.h is what they share.
**
** Rules kept everywhere (docs/api.md, "Errors"): with no current context a call
** does nothing; the first error is kept until vxGetError reads it; a call that
** raises an error changes no state (new values are computed aside and committed
** only once everything has been checked). Every call is reported to the trace
** recorder, if one is active, before it is validated.
*/
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/vx_backend.h"
#include "api/vx_blocks.h"
#include "api/vx_capture_hooks.h"
#include "api/vx_context.h"
#include "api/vx_machine.h"
#include "api/vx_math.h"


vx_capture_sink *vx_capture = NULL;
static const vx_capture_recorder *vx_recorder;     /* installed by the recorder */

void vx_capture_install(const vx_capture_recorder *r)
{
    vx_recorder = r;
}

const vx_capture_recorder *vx_capture_recorder_installed(void)
{
    return vx_recorder;
}


_Thread_local struct vx_context *vx_cur;
static _Thread_local char vx_create_err[256];
static pthread_mutex_t vx_reg_lock = PTHREAD_MUTEX_INITIALIZER;
static struct vx_context *vx_reg;
static uint64_t vx_next_id = 1;
static bool vx_trace_checked;

/* ---- errors and capture helpers ---- */

void vx_error(struct vx_context *c, VXenum e, const char *fn, const char *fmt, ...)
{
    char msg[384];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    vx_set_detail("%s: %s", fn, msg);
    if (c->error == VX_NO_ERROR)
        c->error = e;
}

/* A backend operation failed: its own message, or a generic one. */
void vx_backend_error(struct vx_context *c, VXenum e, const char *fn)
{
    const char *m = c->be->ops->last_message ? c->be->ops->last_message(c->be) : NULL;
    vx_error(c, e, fn, "%s", m && *m ? m : "backend error");
}

/* An operation the machine does not have is an error, never a silent success. */
void vx_missing(struct vx_context *c, const char *fn, const char *op)
{
    vx_error(c, VX_INVALID_OPERATION, fn, "machine \"%s\" has no %s operation", c->machine, op);
}

vx_capture_args vx_args(void)
{
    vx_capture_args a;
    memset(&a, 0, sizeof a);
    a.context = vx_cur ? vx_cur->id : 0;
    return a;
}

void vx_rec(vx_opcode op, const vx_capture_args *a, const vx_capture_blob *b, int nb)
{
    vx_capture_sink *s = vx_capture;
    if (s && s->record)
        s->record(s->ctx, op, a, b, nb);
}

void vx_rec_i(vx_opcode op, int64_t i0, int64_t i1, int64_t i2, int64_t i3)
{
    vx_capture_args a = vx_args();
    a.i[0] = i0; a.i[1] = i1; a.i[2] = i2; a.i[3] = i3;
    vx_rec(op, &a, NULL, 0);
}

void vx_rec_d(vx_opcode op, int64_t i0, const double *d, int nd)
{
    vx_capture_args a = vx_args();
    a.i[0] = i0;
    for (int k = 0; k < nd && k < 16; k++)
        a.d[k] = d[k];
    vx_rec(op, &a, NULL, 0);
}

bool vx_finite_n(const double *v, int n)
{
    for (int k = 0; k < n; k++)
        if (!isfinite(v[k]))
            return false;
    return true;
}

bool vx_finite_f(const float *v, int n)
{
    for (int k = 0; k < n; k++)
        if (!isfinite(v[k]))
            return false;
    return true;
}

double vx_clamp01(double v)
{
    return v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
}

/* ---- contexts ---- */

static bool vx_registered(const struct vx_context *c)
{
    bool found = false;
    pthread_mutex_lock(&vx_reg_lock);
    for (struct vx_context *p = vx_reg; p; p = p->next)
        if (p == c) {
            found = true;
            break;
        }
    pthread_mutex_unlock(&vx_reg_lock);
    return found;
}

static void vx_close_capture_at_exit(void)
{
    if (vx_capture)
        vx_recorder->close();
}

/* VX_TRACE=path starts a capture at the process's first vxCreateContext. */
static void vx_check_trace_env(void)
{
    pthread_mutex_lock(&vx_reg_lock);
    bool first = !vx_trace_checked;
    vx_trace_checked = true;
    pthread_mutex_unlock(&vx_reg_lock);
    if (!first)
        return;
    const char *path = getenv("VX_TRACE");
    if (!path || !*path || vx_capture)
        return;
    if (!vx_recorder)
        fprintf(stderr, "voxelator: VX_TRACE=%s: no trace recorder in this program; not capturing\n", path);
    else if (vx_recorder->open(path) != VX_NO_ERROR)
        fprintf(stderr, "voxelator: VX_TRACE=%s: %s\n", path, vxuErrorDetail());
    else
        atexit(vx_close_capture_at_exit);
}

static void vx_defaults(struct vx_context *c, int w, int h)
{
    vx_state *s = &c->s;
    float *lut = s->lut;
    memset(s, 0, sizeof *s);
    s->lut = lut;
    s->width = w;
    s->height = h;
    s->spacing[0] = s->spacing[1] = s->spacing[2] = 1.0;
    s->format = VX_INTENSITY8;
    s->bits = 8;
    s->has_index = false;
    s->block = c->caps.block;
    s->gradient_scale = 1.0;
    s->gradient_epsilon = 1e-6;
    s->field[VX_FIELD_INTENSITY].width = 16;
    s->lut_size = c->caps.lut_size;
    for (int i = 0; i < s->lut_size; i++) {
        float v = (float)((double)i / (double)(s->lut_size - 1));
        for (int ch = 0; ch < 4; ch++)
            s->lut[4 * i + ch] = v;
    }
    s->lut_ref_distance = 1.0;
    for (int l = 0; l < VX_NUM_LIGHTS; l++) {
        vx_light *L = &s->light[l];
        double one = l == 0 ? 1.0 : 0.0;
        for (int ch = 0; ch < 3; ch++) {
            L->ambient[ch] = 0.0;
            L->diffuse[ch] = one;
            L->specular[ch] = one;
        }
        L->ambient[3] = L->diffuse[3] = L->specular[3] = 1.0;
        L->position[2] = 1.0;
        L->attenuation[0] = 1.0;
    }
    for (int ch = 0; ch < 3; ch++)
        s->light_model_ambient[ch] = 0.2;
    s->light_model_ambient[3] = 1.0;
    s->mat_specular[3] = 1.0;
    s->mat_emission[3] = 1.0;
    s->mat_shininess = 0.0;
    s->color_material = true;
    vx_mat_identity(s->modelview);
    vx_mat_identity(s->projection);
    s->viewport[2] = w;
    s->viewport[3] = h;
    s->depth_range[1] = 1.0;
    s->sample_distance = 1.0;
    s->interpolation = VX_TRILINEAR;
    s->ordering = VX_BACK_TO_FRONT;
    s->early_termination = true;
    s->termination_threshold = 1.0 - 1.0 / 255.0;
    s->depth_func = VX_LESS;
    s->depth_mask = true;
    s->alpha_func = VX_ALWAYS;
    s->blend_src = VX_ONE;
    s->blend_dst = VX_ZERO;
    s->blend_equation = VX_FUNC_ADD;
    for (int ch = 0; ch < 4; ch++)
        s->color_mask[ch] = true;
    s->shade_model = VX_SMOOTH;
    s->clear_depth = 1.0;
    c->matrix_mode = VX_MODELVIEW;
    c->depth[0] = c->depth[1] = 1;
}

static void vx_backend_free(vx_backend *b)
{
    if (b && b->ops && b->ops->destroy)
        b->ops->destroy(b);
}

static void vx_free_settings(char **v)
{
    for (size_t i = 0; v && v[i]; i++)
        free(v[i]);
    free(v);
}

/* A deep copy of a NULL-terminated list (an empty list for NULL); NULL without memory. */
static char **vx_copy_settings(const char *const *settings)
{
    size_t n = 0;
    while (settings && settings[n])
        n++;
    char **v = calloc(n + 1, sizeof *v);
    for (size_t i = 0; v && i < n; i++)
        if (!(v[i] = strdup(settings[i]))) {
            vx_free_settings(v);
            return NULL;
        }
    return v;
}

static VXcontext *vx_context_create_named(vx_backend *b, int width, int height,
                                          const char *machine, const char *const *settings);

VXcontext *vx_context_create(vx_backend *b, int width, int height)
{
    return vx_context_create_named(b, width, height, NULL, NULL);
}

/* machine NULL: the backend's own name. */
static VXcontext *vx_context_create_named(vx_backend *b, int width, int height,
                                          const char *machine, const char *const *settings)
{
    if (!b || !b->ops || !b->ops->caps || !b->ops->destroy) {
        snprintf(vx_create_err, sizeof vx_create_err, "backend without operations (destroy and caps"
                 " are required)");
        vx_backend_free(b);
        return NULL;
    }
    if (b->ops->abi != VX_BACKEND_ABI || b->ops->size < sizeof(vx_backend_ops)) {
        snprintf(vx_create_err, sizeof vx_create_err, "backend \"%s\": operations table of ABI %u,"
                 " %u bytes; this library needs ABI %d, %zu bytes (rebuild it against this"
                 " api/vx_backend.h)", b->ops->name ? b->ops->name : "?", (unsigned)b->ops->abi,
                 (unsigned)b->ops->size, VX_BACKEND_ABI, sizeof(vx_backend_ops));
        b->ops->destroy(b);
        return NULL;
    }
    if (width < 1 || width > VX_MAX_DRAWABLE || height < 1 || height > VX_MAX_DRAWABLE) {
        snprintf(vx_create_err, sizeof vx_create_err, "drawable %dx%d outside 1..%d",
                 width, height, VX_MAX_DRAWABLE);
        vx_backend_free(b);
        return NULL;
    }
    vx_caps caps;
    memset(&caps, 0, sizeof caps);
    b->ops->caps(b, &caps);
    const char *bad = NULL;
    if (caps.block < 1 || caps.block > VX_MAX_BLOCK_EDGE)
        bad = "block edge outside 1..512";
    else if (caps.lut_size < VX_MIN_LUT || caps.lut_size > VX_MAX_LUT ||
             (caps.lut_size & (caps.lut_size - 1)) != 0)
        bad = "LUT size not a power of two in 2^16..2^24";
    else if (caps.max_volume_dim < 1 || caps.max_volume_voxels < 1)
        bad = "no volume size";
    else if (caps.max_viewport[0] < 1 || caps.max_viewport[1] < 1)
        bad = "no viewport size";
    if (bad) {
        snprintf(vx_create_err, sizeof vx_create_err, "backend \"%s\" capabilities: %s",
                 b->ops->name ? b->ops->name : "?", bad);
        vx_backend_free(b);
        return NULL;
    }
    struct vx_context *c = calloc(1, sizeof *c);
    float *lut = c ? malloc((size_t)caps.lut_size * 4 * sizeof(float)) : NULL;
    const char *mname = machine ? machine : b->ops->name ? b->ops->name : "unknown";
    char *mcopy = c ? strdup(mname) : NULL;
    char **scopy = c ? vx_copy_settings(settings) : NULL;
    if (!c || !lut || !mcopy || !scopy) {
        free(c);
        free(lut);
        free(mcopy);
        vx_free_settings(scopy);
        snprintf(vx_create_err, sizeof vx_create_err, "out of memory");
        vx_backend_free(b);
        return NULL;
    }
    c->be = b;
    c->caps = caps;
    c->machine = mcopy;
    c->settings = scopy;
    snprintf(c->renderer, sizeof c->renderer, "%s",
             caps.renderer ? caps.renderer : (b->ops->name ? b->ops->name : "unknown"));
    c->caps.renderer = c->renderer;
    c->s.lut = lut;
    c->lut_bits = 0;
    while ((1 << c->lut_bits) < caps.lut_size)
        c->lut_bits++;
    vx_defaults(c, width, height);
    pthread_mutex_lock(&vx_reg_lock);
    c->id = vx_next_id++;
    c->next = vx_reg;
    vx_reg = c;
    pthread_mutex_unlock(&vx_reg_lock);
    vx_cur = c;
    vx_create_err[0] = '\0';
    return c;
}

static int count_settings(const char *const *settings)
{
    int n = 0;
    if (settings)
        while (settings[n])
            n++;
    return n;
}

static void rec_create(uint64_t caller, const char *machine, VXsizei w, VXsizei h,
                       const char *const *settings, const VXcontext *result)
{
    vx_capture_args a = vx_args();
    a.context = caller;
    a.i[0] = w;
    a.i[1] = h;
    a.i[2] = machine != NULL;
    a.i[3] = count_settings(settings);
    a.i[4] = (int64_t)vx_context_id(result);
    size_t sbytes = 0;
    for (int k = 0; k < a.i[3]; k++)
        sbytes += strlen(settings[k]) + 1;
    char *sb = sbytes ? malloc(sbytes) : NULL;
    size_t o = 0;
    if (sb)
        for (int k = 0; k < a.i[3]; k++) {
            size_t l = strlen(settings[k]) + 1;
            memcpy(sb + o, settings[k], l);
            o += l;
        }
    vx_capture_blob bl[2] = {
        { machine, machine ? strlen(machine) + 1 : 0 },
        { sb, sb ? sbytes : 0 }
    };
    vx_rec(VX_OP_CREATE_CONTEXT, &a, bl, 2);
    free(sb);
}

VXcontext *vxCreateContext(const char *machine, VXsizei width, VXsizei height,
                           const char *const *settings)
{
    vx_check_trace_env();
    uint64_t caller = vx_context_id(vx_cur);
    VXcontext *ctx = NULL;
    if (width < 1 || width > VX_MAX_DRAWABLE || height < 1 || height > VX_MAX_DRAWABLE) {
        snprintf(vx_create_err, sizeof vx_create_err, "drawable %dx%d outside 1..%d",
                 width, height, VX_MAX_DRAWABLE);
    } else {
        char err[256] = "";
        vx_backend *b = vx_machine_create(machine, width, height, settings, err, sizeof err);
        if (!b)
            snprintf(vx_create_err, sizeof vx_create_err, "%s",
                     err[0] ? err : "the machine could not be created");
        else
            ctx = vx_context_create_named(b, width, height, machine ? machine : "reference", settings);
    }
    if (vx_capture)
        rec_create(caller, machine, width, height, settings, ctx);
    return ctx;
}

const char *vxCreateError(void)
{
    return vx_create_err;
}

uint64_t vx_context_id(const VXcontext *ctx)
{
    return ctx ? ctx->id : 0;
}

const char *vx_context_machine(const VXcontext *ctx)
{
    return ctx ? ctx->machine : NULL;
}

const char *const *vx_context_settings(const VXcontext *ctx)
{
    return ctx ? (const char *const *)ctx->settings : NULL;
}

void vxDestroyContext(VXcontext *ctx)
{
    /* Unlink under the lock, so two threads cannot both destroy it. */
    bool live = false;
    uint64_t id = 0;
    if (ctx) {
        pthread_mutex_lock(&vx_reg_lock);
        for (struct vx_context **pp = &vx_reg; *pp; pp = &(*pp)->next)
            if (*pp == ctx) {
                *pp = ctx->next;
                live = true;
                id = ctx->id;
                break;
            }
        pthread_mutex_unlock(&vx_reg_lock);
    }
    if (vx_capture)
        vx_rec_i(VX_OP_DESTROY_CONTEXT, (int64_t)id, ctx && !live, 0, 0);
    if (!live)
        return;
    if (vx_cur == ctx)
        vx_cur = NULL;
    vx_backend_free(ctx->be);
    free(ctx->s.lut);
    free(ctx->scratch);
    vx_free_settings(ctx->settings);
    free(ctx->machine);
    free(ctx->config_text);
    free(ctx);
}

void vxMakeCurrent(VXcontext *ctx)
{
    bool live = ctx && vx_registered(ctx);
    if (vx_capture)
        vx_rec_i(VX_OP_MAKE_CURRENT, live ? (int64_t)ctx->id : 0, ctx && !live, 0, 0);
    if (!ctx) {
        vx_cur = NULL;
        return;
    }
    if (!live) {
        if (vx_cur)
            vx_error(vx_cur, VX_INVALID_OPERATION, "vxMakeCurrent", "not a live context");
        return;
    }
    vx_cur = ctx;
}

VXcontext *vxGetCurrentContext(void)
{
    return vx_cur;
}

vx_backend *vx_context_backend(VXcontext *ctx)
{
    return ctx ? ctx->be : NULL;
}

const vx_state *vx_context_state(VXcontext *ctx)
{
    return ctx ? &ctx->s : NULL;
}

VXenum vxGetError(void)
{
    struct vx_context *c = vx_cur;
    VXenum e = VX_INVALID_OPERATION;
    if (c) {
        e = c->error;
        c->error = VX_NO_ERROR;
    }
    if (vx_capture)
        vx_rec_i(VX_OP_GET_ERROR, e, 0, 0, 0);
    return e;
}

const char *vxErrorString(VXenum err)
{
    switch (err) {
    case VX_NO_ERROR:          return "no error";
    case VX_INVALID_ENUM:      return "invalid enumerant";
    case VX_INVALID_VALUE:     return "invalid value";
    case VX_INVALID_OPERATION: return "invalid operation";
    case VX_STACK_OVERFLOW:    return "stack overflow";
    case VX_STACK_UNDERFLOW:   return "stack underflow";
    case VX_OUT_OF_MEMORY:     return "out of memory";
    default:                   return "unknown error";
    }
}

void vxSwapBuffers(void)
{
    struct vx_context *c = vx_cur;
    if (vx_capture) {
        vx_rec_i(VX_OP_SWAP_BUFFERS, 0, 0, 0, 0);
        vx_capture_sink *s = vx_capture;
        if (s && s->frame)
            s->frame(s->ctx, c ? c->id : 0);
    }
    if (!c)
        return;
    if (!c->be->ops->end_frame) {
        vx_missing(c, "vxSwapBuffers", "end_frame");
        return;
    }
    VXenum e = c->be->ops->end_frame(c->be);
    if (e != VX_NO_ERROR)
        vx_backend_error(c, e, "vxSwapBuffers");
}

void vxFinish(void)
{
    struct vx_context *c = vx_cur;
    if (vx_capture)
        vx_rec_i(VX_OP_FINISH, 0, 0, 0, 0);
    if (!c)
        return;
    if (!c->be->ops->finish) {
        vx_missing(c, "vxFinish", "finish");
        return;
    }
    VXenum e = c->be->ops->finish(c->be);
    if (e != VX_NO_ERROR)
        vx_backend_error(c, e, "vxFinish");
}

/* ---- enable / disable ---- */

/* A light name beyond the 8 lights is a bad value, anything else a bad enum. */
int vx_light_index(VXenum light, VXenum *err)
{
    if (light >= VX_LIGHT0 && light < VX_LIGHT0 + VX_NUM_LIGHTS)
        return (int)(light - VX_LIGHT0);
    *err = (light >= VX_LIGHT0 && light < VX_LIGHT0 + VX_LIGHT_RANGE) ? VX_INVALID_VALUE
                                                                      : VX_INVALID_ENUM;
    return -1;
}

bool *vx_cap_flag(struct vx_context *c, VXenum cap, VXenum *err)
{
    vx_state *s = &c->s;
    switch (cap) {
    case VX_VISIBILITY_TEST:       return &s->visibility_test;
    case VX_LIGHTING:              return &s->lighting;
    case VX_DEPTH_TEST:            return &s->depth_test;
    case VX_ALPHA_TEST:            return &s->alpha_test;
    case VX_BLEND:                 return &s->blend;
    case VX_COLOR_MATERIAL:        return &s->color_material;
    case VX_EARLY_RAY_TERMINATION: return &s->early_termination;
    default: break;
    }
    int l = vx_light_index(cap, err);
    return l >= 0 ? &s->light[l].enabled : NULL;
}

static void set_cap(const char *fn, VXenum cap, bool on)
{
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (cap == VX_TIMING_ONLY) {
        vx_error(c, VX_INVALID_OPERATION, fn, "VX_TIMING_ONLY is chosen when the context is created"
                 " (setting run.image=false); vxIsEnabled reads it");
        return;
    }
    VXenum err = VX_NO_ERROR;
    bool *f = vx_cap_flag(c, cap, &err);
    if (!f) {
        vx_error(c, err, fn, "capability 0x%x", cap);
        return;
    }
    *f = on;
}

void vxEnable(VXenum cap)
{
    if (vx_capture)
        vx_rec_i(VX_OP_ENABLE, cap, 0, 0, 0);
    set_cap("vxEnable", cap, true);
}

void vxDisable(VXenum cap)
{
    if (vx_capture)
        vx_rec_i(VX_OP_DISABLE, cap, 0, 0, 0);
    set_cap("vxDisable", cap, false);
}

VXboolean vxIsEnabled(VXenum cap)
{
    struct vx_context *c = vx_cur;
    VXboolean r = VX_FALSE;
    if (c && cap == VX_TIMING_ONLY) {
        r = c->caps.timing_only ? VX_TRUE : VX_FALSE;
    } else if (c) {
        VXenum err = VX_NO_ERROR;
        bool *f = vx_cap_flag(c, cap, &err);
        if (!f)
            vx_error(c, err, "vxIsEnabled", "capability 0x%x", cap);
        else
            r = *f ? VX_TRUE : VX_FALSE;
    }
    if (vx_capture)
        vx_rec_i(VX_OP_IS_ENABLED, cap, r, 0, 0);
    return r;
}

/* ---- capture ---- */

VXenum vxBeginCapture(const char *path)
{
    if (!path || !*path) {
        vx_set_detail("vxBeginCapture: no path");
        return VX_INVALID_VALUE;
    }
    if (vx_capture) {
        vx_set_detail("vxBeginCapture: a capture is already active");
        return VX_INVALID_OPERATION;
    }
    if (!vx_recorder) {
        vx_set_detail("vxBeginCapture: no trace recorder in this program");
        return VX_INVALID_OPERATION;
    }
    /* A path given but not creatable is a capture that cannot start (the header's
    ** VX_INVALID_OPERATION), not a bad argument: whatever the recorder reports, only
    ** out of memory passes through; its reason is in vxuErrorDetail(). */
    VXenum e = vx_recorder->open(path);
    return e == VX_NO_ERROR || e == VX_OUT_OF_MEMORY ? e : VX_INVALID_OPERATION;
}

VXenum vxEndCapture(void)
{
    if (!vx_capture) {
        vx_set_detail("vxEndCapture: no capture is active");
        return VX_INVALID_OPERATION;
    }
    vx_recorder->close();
    return VX_NO_ERROR;
}
