/*
** api/voxelator.c -- the Voxelator API layer: contexts, the state machine,
** sticky errors, validation of every argument, matrix stacks, capture hooks and
** dispatch to the context's backend (reference renderer or a machine's driver).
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
static void vx_backend_error(struct vx_context *c, VXenum e, const char *fn)
{
    const char *m = c->be->ops->last_message ? c->be->ops->last_message(c->be) : NULL;
    vx_error(c, e, fn, "%s", m && *m ? m : "backend error");
}

/* An operation the machine does not have is an error, never a silent success. */
static void vx_missing(struct vx_context *c, const char *fn, const char *op)
{
    vx_error(c, VX_INVALID_OPERATION, fn, "machine \"%s\" has no %s operation", c->machine, op);
}

static vx_capture_args vx_args(void)
{
    vx_capture_args a;
    memset(&a, 0, sizeof a);
    a.context = vx_cur ? vx_cur->id : 0;
    return a;
}

static void vx_rec(vx_opcode op, const vx_capture_args *a, const vx_capture_blob *b, int nb)
{
    vx_capture_sink *s = vx_capture;
    if (s && s->record)
        s->record(s->ctx, op, a, b, nb);
}

static void rec_i(vx_opcode op, int64_t i0, int64_t i1, int64_t i2, int64_t i3)
{
    vx_capture_args a = vx_args();
    a.i[0] = i0; a.i[1] = i1; a.i[2] = i2; a.i[3] = i3;
    vx_rec(op, &a, NULL, 0);
}

static void rec_d(vx_opcode op, int64_t i0, const double *d, int nd)
{
    vx_capture_args a = vx_args();
    a.i[0] = i0;
    for (int k = 0; k < nd && k < 16; k++)
        a.d[k] = d[k];
    vx_rec(op, &a, NULL, 0);
}

static bool finite_n(const double *v, int n)
{
    for (int k = 0; k < n; k++)
        if (!isfinite(v[k]))
            return false;
    return true;
}

static bool finite_f(const float *v, int n)
{
    for (int k = 0; k < n; k++)
        if (!isfinite(v[k]))
            return false;
    return true;
}

static double clamp01(double v)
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
        vx_capture_close();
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
    if (vx_capture_open(path) != VX_NO_ERROR)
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
        rec_i(VX_OP_DESTROY_CONTEXT, (int64_t)id, ctx && !live, 0, 0);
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
        rec_i(VX_OP_MAKE_CURRENT, live ? (int64_t)ctx->id : 0, ctx && !live, 0, 0);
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
        rec_i(VX_OP_GET_ERROR, e, 0, 0, 0);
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
        rec_i(VX_OP_SWAP_BUFFERS, 0, 0, 0, 0);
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
        rec_i(VX_OP_FINISH, 0, 0, 0, 0);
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
static int light_index(VXenum light, VXenum *err)
{
    if (light >= VX_LIGHT0 && light < VX_LIGHT0 + VX_NUM_LIGHTS)
        return (int)(light - VX_LIGHT0);
    *err = (light >= VX_LIGHT0 && light < VX_LIGHT0 + VX_LIGHT_RANGE) ? VX_INVALID_VALUE
                                                                      : VX_INVALID_ENUM;
    return -1;
}

static bool *cap_flag(struct vx_context *c, VXenum cap, VXenum *err)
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
    int l = light_index(cap, err);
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
    bool *f = cap_flag(c, cap, &err);
    if (!f) {
        vx_error(c, err, fn, "capability 0x%x", cap);
        return;
    }
    *f = on;
}

void vxEnable(VXenum cap)
{
    if (vx_capture)
        rec_i(VX_OP_ENABLE, cap, 0, 0, 0);
    set_cap("vxEnable", cap, true);
}

void vxDisable(VXenum cap)
{
    if (vx_capture)
        rec_i(VX_OP_DISABLE, cap, 0, 0, 0);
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
        bool *f = cap_flag(c, cap, &err);
        if (!f)
            vx_error(c, err, "vxIsEnabled", "capability 0x%x", cap);
        else
            r = *f ? VX_TRUE : VX_FALSE;
    }
    if (vx_capture)
        rec_i(VX_OP_IS_ENABLED, cap, r, 0, 0);
    return r;
}

/* ---- 1. capability queries ---- */

const char *vxGetString(VXenum name)
{
    struct vx_context *c = vx_cur;
    const char *r = NULL;
    if (c) {
        switch (name) {
        case VX_VENDOR:   r = "vxsim"; break;
        case VX_RENDERER: r = c->renderer; break;
        case VX_VERSION:  r = "1.0 vxsim"; break;
        default:
            vx_error(c, VX_INVALID_ENUM, "vxGetString", "name 0x%x", name);
            break;
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = name;
        a.i[1] = r != NULL;
        vx_capture_blob bl = { r, r ? strlen(r) + 1 : 0 };
        vx_rec(VX_OP_GET_STRING, &a, &bl, 1);
    }
    return r;
}

/* ---- 2. volume data definition ---- */

void vxVolumeSize(VXint nx, VXint ny, VXint nz)
{
    if (vx_capture)
        rec_i(VX_OP_VOLUME_SIZE, nx, ny, nz, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int n[3] = { nx, ny, nz };
    for (int a = 0; a < 3; a++) {
        if (n[a] < 0 || n[a] > c->caps.max_volume_dim) {
            vx_error(c, VX_INVALID_VALUE, "vxVolumeSize", "dimension %d is %d, outside 0..%d",
                     a, n[a], c->caps.max_volume_dim);
            return;
        }
    }
    if (nx > 0 && ny > 0 && nz > 0) {
        int64_t xy = (int64_t)nx * ny;
        if (xy > c->caps.max_volume_voxels / nz) {
            vx_error(c, VX_INVALID_VALUE, "vxVolumeSize", "%dx%dx%d voxels exceed the maximum %lld",
                     nx, ny, nz, (long long)c->caps.max_volume_voxels);
            return;
        }
        vx_block_geom g;
        if (!vx_block_geom_init(&g, nx, ny, nz, c->s.block)) {
            vx_error(c, VX_INVALID_VALUE, "vxVolumeSize", "block count overflows");
            return;
        }
    }
    c->s.nx = nx;
    c->s.ny = ny;
    c->s.nz = nz;
}

void vxVolumeSpacing(VXdouble sx, VXdouble sy, VXdouble sz)
{
    double v[3] = { sx, sy, sz };
    if (vx_capture)
        rec_d(VX_OP_VOLUME_SPACING, 0, v, 3);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    for (int a = 0; a < 3; a++)
        if (!isfinite(v[a]) || v[a] <= 0.0) {
            vx_error(c, VX_INVALID_VALUE, "vxVolumeSpacing", "spacing %d is %g, must be finite and > 0",
                     a, v[a]);
            return;
        }
    memcpy(c->s.spacing, v, sizeof v);
}

void vxVolumeFormat(VXenum format)
{
    if (vx_capture)
        rec_i(VX_OP_VOLUME_FORMAT, format, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int bits = vx_format_bits(format);
    if (bits == 0) {
        vx_error(c, VX_INVALID_ENUM, "vxVolumeFormat", "format 0x%x", format);
        return;
    }
    c->s.format = format;
    c->s.bits = bits;
    c->s.has_index = vx_format_has_index(format);
}

/* ---- 3. drawing a volume ---- */

static void rec_draw_volume(struct vx_context *c, VXsizei nblocks, const void *const *blocks,
                            const VXenum *actions, const VXsizei *sizes)
{
    vx_capture_args a = vx_args();
    a.i[0] = nblocks;
    a.i[1] = blocks != NULL;
    a.i[2] = actions != NULL;
    a.i[3] = sizes != NULL;
    vx_block_geom g;
    bool have = c && vx_block_geom_init(&g, c->s.nx, c->s.ny, c->s.nz, c->s.block) &&
                nblocks == g.count && blocks && actions;
    vx_capture_blob *bl = have ? calloc((size_t)nblocks + 3, sizeof *bl) : NULL;
    if (!bl) {
        vx_rec(VX_OP_DRAW_VOLUME, &a, NULL, 0);
        return;
    }
    a.i[4] = 1;
    bl[0].data = actions;
    bl[0].bytes = (size_t)nblocks * sizeof *actions;
    if (sizes) {
        bl[1].data = sizes;
        bl[1].bytes = (size_t)nblocks * sizeof *sizes;
    }
    if (c->s.visibility_test && c->s.mask) {
        a.i[5] = 1;
        bl[2].data = c->s.mask;
        bl[2].bytes = ((size_t)c->s.nx * (size_t)c->s.ny * (size_t)c->s.nz + 7) / 8;
    }
    for (int b = 0; b < nblocks; b++) {
        int lo[3], dim[3];
        vx_block_extent(&g, b, lo, dim);
        size_t raw = vx_format_raw_bytes(c->s.format, (size_t)dim[0] * dim[1] * dim[2]);
        size_t n = 0;
        if (!blocks[b])
            n = 0;
        else if (actions[b] == VX_RENDER_UNCOMPRESSED)
            n = (sizes && sizes[b] >= 0 && (size_t)sizes[b] < raw) ? (size_t)sizes[b] : raw;
        else if (actions[b] == VX_RENDER_COMPRESSED)
            n = (sizes && sizes[b] > 0) ? (size_t)sizes[b] : 0;
        if (n) {
            bl[3 + b].data = blocks[b];
            bl[3 + b].bytes = n;
        }
    }
    vx_rec(VX_OP_DRAW_VOLUME, &a, bl, nblocks + 3);
    free(bl);
}

void vxDrawVolume(VXsizei nblocks, const void *const *blocks, const VXenum *actions,
                  const VXsizei *sizes)
{
    static const char fn[] = "vxDrawVolume";
    struct vx_context *c = vx_cur;
    if (vx_capture)
        rec_draw_volume(c, nblocks, blocks, actions, sizes);
    if (!c)
        return;
    vx_state *s = &c->s;
    if (nblocks < 0) {
        vx_error(c, VX_INVALID_VALUE, fn, "nblocks %d < 0", nblocks);
        return;
    }
    vx_block_geom g;
    if (!vx_block_geom_init(&g, s->nx, s->ny, s->nz, s->block)) {
        vx_error(c, VX_INVALID_OPERATION, fn, "no volume defined (size %dx%dx%d)", s->nx, s->ny, s->nz);
        return;
    }
    /* A ray crosses at most the box diagonal: cap the samples per ray so an absurd
    ** sample distance is an error, not an endless draw. */
    double dx = (s->nx - 1) * s->spacing[0], dy = (s->ny - 1) * s->spacing[1], dz = (s->nz - 1) * s->spacing[2];
    double per_ray = sqrt(dx * dx + dy * dy + dz * dz) / s->sample_distance + 1;
    if (per_ray > VX_MAX_SAMPLES_PER_RAY) {
        vx_error(c, VX_INVALID_VALUE, fn, "sample distance %g gives up to %.3g samples per ray (at most %d)",
                 s->sample_distance, per_ray, VX_MAX_SAMPLES_PER_RAY);
        return;
    }
    if (s->field[VX_FIELD_INDEX].width > 0 && !s->has_index) {
        vx_error(c, VX_INVALID_OPERATION, fn, "index field width %d but format 0x%x has no index",
                 s->field[VX_FIELD_INDEX].width, s->format);
        return;
    }
    if (nblocks != g.count) {
        vx_error(c, VX_INVALID_OPERATION, fn, "%d blocks given, the volume has %d (%dx%dx%d of edge %d)",
                 nblocks, g.count, g.nbx, g.nby, g.nbz, g.B);
        return;
    }
    if (!blocks || !actions) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL %s array", blocks ? "actions" : "blocks");
        return;
    }
    size_t max_raw = 0;
    bool any_comp = false;
    for (int b = 0; b < nblocks; b++) {
        VXenum act = actions[b];
        if (act != VX_RENDER_UNCOMPRESSED && act != VX_RENDER_COMPRESSED && act != VX_SKIP) {
            vx_error(c, VX_INVALID_ENUM, fn, "block %d: action 0x%x", b, act);
            return;
        }
        if (act == VX_SKIP)
            continue;
        int lo[3], dim[3];
        vx_block_extent(&g, b, lo, dim);
        size_t raw = vx_format_raw_bytes(s->format, (size_t)dim[0] * dim[1] * dim[2]);
        if (!blocks[b]) {
            vx_error(c, VX_INVALID_OPERATION, fn, "block %d: NULL pointer", b);
            return;
        }
        if (sizes && sizes[b] < 0) {
            vx_error(c, VX_INVALID_VALUE, fn, "block %d: size %d < 0", b, sizes[b]);
            return;
        }
        if (act == VX_RENDER_COMPRESSED) {
            if (!sizes) {
                vx_error(c, VX_INVALID_OPERATION, fn, "block %d: compressed but sizes is NULL", b);
                return;
            }
            any_comp = true;
            if (raw > max_raw)
                max_raw = raw;
        } else if (sizes && (size_t)sizes[b] < raw) {
            vx_error(c, VX_INVALID_OPERATION, fn, "block %d: size %d smaller than its %zu raw bytes",
                     b, sizes[b], raw);
            return;
        }
    }
    /* Decode-check every compressed block first, so a bad one draws nothing. */
    if (any_comp) {
        if (c->scratch_bytes < max_raw) {
            uint8_t *p = realloc(c->scratch, max_raw);
            if (!p) {
                vx_error(c, VX_OUT_OF_MEMORY, fn, "scratch block of %zu bytes", max_raw);
                return;
            }
            c->scratch = p;
            c->scratch_bytes = max_raw;
        }
        for (int b = 0; b < nblocks; b++) {
            if (actions[b] != VX_RENDER_COMPRESSED)
                continue;
            int lo[3], dim[3];
            vx_block_extent(&g, b, lo, dim);
            const char *why = NULL;
            size_t where = 0;
            if (!vx_codec_decompress(s->format, (size_t)dim[0] * dim[1] * dim[2], blocks[b],
                                     (size_t)sizes[b], c->scratch, &why, &where)) {
                vx_error(c, VX_INVALID_OPERATION, fn, "block %d: compressed stream: %s at byte %zu",
                         b, why, where);
                return;
            }
        }
    }
    vx_block_list bl = { nblocks, blocks, actions, sizes };
    if (!c->be->ops->draw_volume) {
        vx_missing(c, fn, "draw_volume");
        return;
    }
    VXenum e = c->be->ops->draw_volume(c->be, s, &bl);
    if (e != VX_NO_ERROR)
        vx_backend_error(c, e, fn);
}

/* ---- 4. visibility ---- */

void vxVisibilityMask(const VXubyte *mask)
{
    if (vx_capture)
        rec_i(VX_OP_VISIBILITY_MASK, mask != NULL, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    c->s.mask = mask;
}

/* ---- 5. gradients ---- */

void vxGradientf(VXenum pname, VXdouble value)
{
    if (vx_capture)
        rec_d(VX_OP_GRADIENTF, pname, &value, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    double *dst;
    if (pname == VX_GRADIENT_MAGNITUDE_SCALE)
        dst = &c->s.gradient_scale;
    else if (pname == VX_GRADIENT_EPSILON)
        dst = &c->s.gradient_epsilon;
    else {
        vx_error(c, VX_INVALID_ENUM, "vxGradientf", "pname 0x%x", pname);
        return;
    }
    if (!isfinite(value) || value < 0.0) {
        vx_error(c, VX_INVALID_VALUE, "vxGradientf", "value %g must be finite and >= 0", value);
        return;
    }
    *dst = value;
}

/* ---- 6. classification ---- */

void vxClassifyField(VXenum field, VXint width, VXint shift)
{
    if (vx_capture)
        rec_i(VX_OP_CLASSIFY_FIELD, field, width, shift, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int f;
    switch (field) {
    case VX_INTENSITY:          f = VX_FIELD_INTENSITY; break;
    case VX_GRADIENT_MAGNITUDE: f = VX_FIELD_GRADIENT; break;
    case VX_INDEX:              f = VX_FIELD_INDEX; break;
    default:
        vx_error(c, VX_INVALID_ENUM, "vxClassifyField", "field 0x%x", field);
        return;
    }
    if (width < 0 || shift < 0 || width > c->lut_bits || shift > c->lut_bits ||
        width + shift > c->lut_bits) {
        vx_error(c, VX_INVALID_VALUE, "vxClassifyField", "width %d shift %d: need both >= 0 and "
                 "width + shift <= %d", width, shift, c->lut_bits);
        return;
    }
    c->s.field[f].width = width;
    c->s.field[f].shift = shift;
}

/* Every v[0..n-1] in [0,1] (NaN is not)? -1 if not; else 1 when the table differs
** bit for bit from cur, 0 when it is the same (applications re-send the same table
** every frame, and skipping the copy leaves nothing to do). Branch-free over
** runs of 64 entries so the compiler vectorises it; the caller names a bad entry. */
static int lut_check_float(const float *v, const float *cur, size_t n)
{
    uint32_t diff = 0;
    size_t k = 0;
    for (; k + 64 <= n; k += 64) {
        const float *p = v + k, *q = cur + k;
        int bad = 0;
        for (int j = 0; j < 64; j++) {
            uint32_t a, b;
            bad |= !(p[j] >= 0.0f) | !(p[j] <= 1.0f);
            memcpy(&a, p + j, sizeof a);
            memcpy(&b, q + j, sizeof b);
            diff |= a ^ b;
        }
        if (bad)
            return -1;
    }
    for (; k < n; k++) {
        uint32_t a, b;
        if (!(v[k] >= 0.0f && v[k] <= 1.0f))
            return -1;
        memcpy(&a, v + k, sizeof a);
        memcpy(&b, cur + k, sizeof b);
        diff |= a ^ b;
    }
    return diff != 0;
}

void vxLookupTable(VXsizei n, VXenum type, const void *rgba)
{
    static const char fn[] = "vxLookupTable";
    struct vx_context *c = vx_cur;
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = n;
        a.i[1] = type;
        a.i[2] = rgba != NULL;
        vx_capture_blob bl = { NULL, 0 };
        if (c && rgba && n > 0 && n <= c->s.lut_size &&
            (type == VX_FLOAT || type == VX_UNSIGNED_BYTE)) {
            a.i[3] = 1;
            bl.data = rgba;
            bl.bytes = (size_t)n * 4 * (type == VX_FLOAT ? sizeof(float) : 1);
        }
        vx_rec(VX_OP_LOOKUP_TABLE, &a, &bl, 1);
    }
    if (!c)
        return;
    if (type != VX_FLOAT && type != VX_UNSIGNED_BYTE) {
        vx_error(c, VX_INVALID_ENUM, fn, "type 0x%x", type);
        return;
    }
    if (n < 0 || n > c->s.lut_size) {
        vx_error(c, VX_INVALID_VALUE, fn, "n %d outside 0..%d", n, c->s.lut_size);
        return;
    }
    if (n > 0 && !rgba) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL table");
        return;
    }
    size_t cnt = (size_t)n * 4;
    if (n == 0)
        return;
    if (type == VX_FLOAT) {
        const float *v = rgba;
        int r = lut_check_float(v, c->s.lut, cnt);
        if (r < 0) {
            /* Only now look for the first bad entry, to name it. */
            for (size_t k = 0; k < cnt; k++)
                if (!(v[k] >= 0.0f && v[k] <= 1.0f)) {
                    vx_error(c, VX_INVALID_VALUE, fn, "entry %zu channel %zu is %g, outside [0,1]",
                             k / 4, k % 4, (double)v[k]);
                    return;
                }
        }
        if (r > 0)
            memcpy(c->s.lut, v, cnt * sizeof(float));
    } else {
        const VXubyte *v = rgba;
        for (size_t k = 0; k < cnt; k++)
            c->s.lut[k] = (float)(v[k] / 255.0);
    }
}

void vxClassifyf(VXenum pname, VXdouble value)
{
    if (vx_capture)
        rec_d(VX_OP_CLASSIFYF, pname, &value, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (pname != VX_LUT_REFERENCE_DISTANCE) {
        vx_error(c, VX_INVALID_ENUM, "vxClassifyf", "pname 0x%x", pname);
        return;
    }
    if (!isfinite(value) || value <= 0.0) {
        vx_error(c, VX_INVALID_VALUE, "vxClassifyf", "reference distance %g must be finite and > 0",
                 value);
        return;
    }
    c->s.lut_ref_distance = value;
}

/* ---- 7. lighting ---- */

/* Values a light pname takes: 4, 1, or 0 for an unknown pname. */
static int light_pname_count(VXenum pname)
{
    switch (pname) {
    case VX_AMBIENT: case VX_DIFFUSE: case VX_SPECULAR: case VX_POSITION:
        return 4;
    case VX_CONSTANT_ATTENUATION: case VX_LINEAR_ATTENUATION: case VX_QUADRATIC_ATTENUATION:
        return 1;
    default:
        return 0;
    }
}

static void rec_fv(vx_opcode op, int64_t i0, int64_t i1, int with_i1, const float *p, int n)
{
    vx_capture_args a = vx_args();
    int k = 0;
    a.i[k++] = i0;
    if (with_i1)
        a.i[k++] = i1;
    a.i[k++] = p != NULL;
    a.i[k] = p ? n : 0;
    if (p)
        for (int q = 0; q < n; q++)
            a.d[q] = p[q];
    vx_rec(op, &a, NULL, 0);
}

static void set_light(const char *fn, VXenum light, VXenum pname, const float *params, int given)
{
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    VXenum err = VX_NO_ERROR;
    int l = light_index(light, &err);
    if (l < 0) {
        vx_error(c, err, fn, "light 0x%x", light);
        return;
    }
    int n = light_pname_count(pname);
    if (n == 0 || (given == 1 && n != 1)) {
        vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        return;
    }
    if (!params) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        return;
    }
    if (!finite_f(params, n)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite parameter");
        return;
    }
    vx_light *L = &c->s.light[l];
    double v[4];
    for (int k = 0; k < n; k++)
        v[k] = params[k];
    switch (pname) {
    case VX_AMBIENT:  memcpy(L->ambient, v, sizeof v); break;
    case VX_DIFFUSE:  memcpy(L->diffuse, v, sizeof v); break;
    case VX_SPECULAR: memcpy(L->specular, v, sizeof v); break;
    case VX_POSITION: {
        double e[4];
        vx_mat_apply(c->s.modelview, v, e);
        if (!finite_n(e, 4)) {
            vx_error(c, VX_INVALID_VALUE, fn, "position not finite in eye coordinates");
            return;
        }
        memcpy(L->position, e, sizeof e);
        break;
    }
    default: {
        if (v[0] < 0.0) {
            vx_error(c, VX_INVALID_VALUE, fn, "attenuation %g < 0", v[0]);
            return;
        }
        int k = pname == VX_CONSTANT_ATTENUATION ? 0 : pname == VX_LINEAR_ATTENUATION ? 1 : 2;
        L->attenuation[k] = v[0];
        break;
    }
    }
}

void vxLightfv(VXenum light, VXenum pname, const VXfloat *params)
{
    if (vx_capture)
        rec_fv(VX_OP_LIGHTFV, light, pname, 1, params, light_pname_count(pname));
    set_light("vxLightfv", light, pname, params, 4);
}

void vxLightf(VXenum light, VXenum pname, VXfloat param)
{
    if (vx_capture) {
        double d = param;
        vx_capture_args a = vx_args();
        a.i[0] = light;
        a.i[1] = pname;
        a.d[0] = d;
        vx_rec(VX_OP_LIGHTF, &a, NULL, 0);
    }
    set_light("vxLightf", light, pname, &param, 1);
}

static int light_model_count(VXenum pname)
{
    switch (pname) {
    case VX_LIGHT_MODEL_AMBIENT: return 4;
    case VX_LIGHT_MODEL_LOCAL_VIEWER: case VX_LIGHT_MODEL_TWO_SIDE: return 1;
    default: return 0;
    }
}

void vxLightModelfv(VXenum pname, const VXfloat *params)
{
    static const char fn[] = "vxLightModelfv";
    if (vx_capture)
        rec_fv(VX_OP_LIGHT_MODELFV, pname, 0, 0, params, light_model_count(pname));
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int n = light_model_count(pname);
    if (n == 0) {
        vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        return;
    }
    if (!params) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        return;
    }
    if (!finite_f(params, n)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite parameter");
        return;
    }
    if (pname == VX_LIGHT_MODEL_AMBIENT)
        for (int k = 0; k < 4; k++)
            c->s.light_model_ambient[k] = params[k];
    else if (pname == VX_LIGHT_MODEL_LOCAL_VIEWER)
        c->s.local_viewer = params[0] != 0.0f;
    else
        c->s.two_side = params[0] != 0.0f;
}

void vxLightModeli(VXenum pname, VXint param)
{
    if (vx_capture)
        rec_i(VX_OP_LIGHT_MODELI, pname, param, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (pname == VX_LIGHT_MODEL_LOCAL_VIEWER)
        c->s.local_viewer = param != 0;
    else if (pname == VX_LIGHT_MODEL_TWO_SIDE)
        c->s.two_side = param != 0;
    else
        vx_error(c, VX_INVALID_ENUM, "vxLightModeli", "pname 0x%x", pname);
}

static int material_count(VXenum pname)
{
    switch (pname) {
    case VX_SPECULAR: case VX_EMISSION: return 4;
    case VX_SHININESS: return 1;
    default: return 0;
    }
}

static void set_material(const char *fn, VXenum pname, const float *params, int given)
{
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int n = material_count(pname);
    if (n == 0 || (given == 1 && n != 1)) {
        vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        return;
    }
    if (!params) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        return;
    }
    if (!finite_f(params, n)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite parameter");
        return;
    }
    if (pname == VX_SHININESS) {
        if (params[0] < 0.0f || params[0] > 128.0f) {
            vx_error(c, VX_INVALID_VALUE, fn, "shininess %g outside [0,128]", (double)params[0]);
            return;
        }
        c->s.mat_shininess = params[0];
        return;
    }
    double *dst = pname == VX_SPECULAR ? c->s.mat_specular : c->s.mat_emission;
    for (int k = 0; k < 4; k++)
        dst[k] = params[k];
}

void vxMaterialfv(VXenum pname, const VXfloat *params)
{
    if (vx_capture)
        rec_fv(VX_OP_MATERIALFV, pname, 0, 0, params, material_count(pname));
    set_material("vxMaterialfv", pname, params, 4);
}

void vxMaterialf(VXenum pname, VXfloat param)
{
    if (vx_capture) {
        double d = param;
        rec_d(VX_OP_MATERIALF, pname, &d, 1);
    }
    set_material("vxMaterialf", pname, &param, 1);
}

/* ---- 8. projection ---- */

static double *top_matrix(struct vx_context *c)
{
    return c->matrix_mode == VX_MODELVIEW ? c->s.modelview : c->s.projection;
}

/* Commits m as the current matrix unless it has overflowed to Inf/NaN. */
static void commit_matrix(struct vx_context *c, const char *fn, const double m[16])
{
    if (!finite_n(m, 16)) {
        vx_error(c, VX_INVALID_VALUE, fn, "resulting matrix is not finite");
        return;
    }
    memcpy(top_matrix(c), m, 16 * sizeof(double));
}

void vxMatrixMode(VXenum mode)
{
    if (vx_capture)
        rec_i(VX_OP_MATRIX_MODE, mode, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_MODELVIEW && mode != VX_PROJECTION) {
        vx_error(c, VX_INVALID_ENUM, "vxMatrixMode", "mode 0x%x", mode);
        return;
    }
    c->matrix_mode = mode;
}

void vxLoadIdentity(void)
{
    if (vx_capture)
        rec_i(VX_OP_LOAD_IDENTITY, 0, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    vx_mat_identity(top_matrix(c));
}

static void load_mult(vx_opcode op, const char *fn, const VXdouble *m, bool mult)
{
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = m != NULL;
        if (m)
            memcpy(a.d, m, 16 * sizeof(double));
        vx_rec(op, &a, NULL, 0);
    }
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!m) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL matrix");
        return;
    }
    if (!finite_n(m, 16)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite element");
        return;
    }
    double r[16];
    if (mult)
        vx_mat_mul(r, top_matrix(c), m);
    else
        memcpy(r, m, sizeof r);
    commit_matrix(c, fn, r);
}

void vxLoadMatrixd(const VXdouble *m)
{
    load_mult(VX_OP_LOAD_MATRIXD, "vxLoadMatrixd", m, false);
}

void vxMultMatrixd(const VXdouble *m)
{
    load_mult(VX_OP_MULT_MATRIXD, "vxMultMatrixd", m, true);
}

void vxPushMatrix(void)
{
    if (vx_capture)
        rec_i(VX_OP_PUSH_MATRIX, 0, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int w = c->matrix_mode == VX_MODELVIEW ? 0 : 1;
    if (c->depth[w] >= VX_STACK_DEPTH) {
        vx_error(c, VX_STACK_OVERFLOW, "vxPushMatrix", "%s stack already holds %d matrices",
                 w == 0 ? "modelview" : "projection", VX_STACK_DEPTH);
        return;
    }
    memcpy(c->stack[w][c->depth[w] - 1], top_matrix(c), 16 * sizeof(double));
    c->depth[w]++;
}

void vxPopMatrix(void)
{
    if (vx_capture)
        rec_i(VX_OP_POP_MATRIX, 0, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    int w = c->matrix_mode == VX_MODELVIEW ? 0 : 1;
    if (c->depth[w] <= 1) {
        vx_error(c, VX_STACK_UNDERFLOW, "vxPopMatrix", "%s stack holds only its top",
                 w == 0 ? "modelview" : "projection");
        return;
    }
    c->depth[w]--;
    memcpy(top_matrix(c), c->stack[w][c->depth[w] - 1], 16 * sizeof(double));
}

/* Translate, rotate, scale, ortho, frustum: finite arguments, finite result. */
static struct vx_context *xform_begin(vx_opcode op, const char *fn, const double *v, int n,
                                      double out[16])
{
    if (vx_capture)
        rec_d(op, 0, v, n);
    struct vx_context *c = vx_cur;
    if (!c)
        return NULL;
    if (!finite_n(v, n)) {
        vx_error(c, VX_INVALID_VALUE, fn, "non-finite argument");
        return NULL;
    }
    memcpy(out, top_matrix(c), 16 * sizeof(double));
    return c;
}

void vxTranslated(VXdouble x, VXdouble y, VXdouble z)
{
    double v[3] = { x, y, z }, m[16];
    struct vx_context *c = xform_begin(VX_OP_TRANSLATED, "vxTranslated", v, 3, m);
    if (!c)
        return;
    vx_mat_translate(m, x, y, z);
    commit_matrix(c, "vxTranslated", m);
}

void vxRotated(VXdouble angle_deg, VXdouble x, VXdouble y, VXdouble z)
{
    double v[4] = { angle_deg, x, y, z }, m[16];
    struct vx_context *c = xform_begin(VX_OP_ROTATED, "vxRotated", v, 4, m);
    if (!c)
        return;
    vx_mat_rotate(m, angle_deg, x, y, z);
    commit_matrix(c, "vxRotated", m);
}

void vxScaled(VXdouble x, VXdouble y, VXdouble z)
{
    double v[3] = { x, y, z }, m[16];
    struct vx_context *c = xform_begin(VX_OP_SCALED, "vxScaled", v, 3, m);
    if (!c)
        return;
    vx_mat_scale(m, x, y, z);
    commit_matrix(c, "vxScaled", m);
}

void vxOrtho(VXdouble l, VXdouble r, VXdouble b, VXdouble t, VXdouble n, VXdouble f)
{
    double v[6] = { l, r, b, t, n, f }, m[16];
    struct vx_context *c = xform_begin(VX_OP_ORTHO, "vxOrtho", v, 6, m);
    if (!c)
        return;
    if (!vx_mat_ortho(m, l, r, b, t, n, f)) {
        vx_error(c, VX_INVALID_VALUE, "vxOrtho", "l == r, b == t or n == f");
        return;
    }
    commit_matrix(c, "vxOrtho", m);
}

void vxFrustum(VXdouble l, VXdouble r, VXdouble b, VXdouble t, VXdouble n, VXdouble f)
{
    double v[6] = { l, r, b, t, n, f }, m[16];
    struct vx_context *c = xform_begin(VX_OP_FRUSTUM, "vxFrustum", v, 6, m);
    if (!c)
        return;
    if (!vx_mat_frustum(m, l, r, b, t, n, f)) {
        vx_error(c, VX_INVALID_VALUE, "vxFrustum", "need n > 0, f > 0, n != f, l != r, b != t");
        return;
    }
    commit_matrix(c, "vxFrustum", m);
}

void vxViewport(VXint x, VXint y, VXsizei w, VXsizei h)
{
    if (vx_capture)
        rec_i(VX_OP_VIEWPORT, x, y, w, h);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (w < 0 || h < 0) {
        vx_error(c, VX_INVALID_VALUE, "vxViewport", "size %dx%d negative", w, h);
        return;
    }
    /* Sizes clamp silently to the machine's maximum, as OpenGL. */
    if (w > c->caps.max_viewport[0])
        w = c->caps.max_viewport[0];
    if (h > c->caps.max_viewport[1])
        h = c->caps.max_viewport[1];
    if ((int64_t)x + w > INT_MAX || (int64_t)y + h > INT_MAX) {
        vx_error(c, VX_INVALID_VALUE, "vxViewport", "corner (%d,%d) + size overflows", x, y);
        return;
    }
    c->s.viewport[0] = x;
    c->s.viewport[1] = y;
    c->s.viewport[2] = w;
    c->s.viewport[3] = h;
}

void vxDepthRange(VXdouble n, VXdouble f)
{
    double v[2] = { n, f };
    if (vx_capture)
        rec_d(VX_OP_DEPTH_RANGE, 0, v, 2);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!finite_n(v, 2)) {
        vx_error(c, VX_INVALID_VALUE, "vxDepthRange", "non-finite argument");
        return;
    }
    c->s.depth_range[0] = clamp01(n);
    c->s.depth_range[1] = clamp01(f);
}

/* ---- 9-11. sampling, interpolation, ordering ---- */

void vxSampleDistance(VXdouble d)
{
    if (vx_capture)
        rec_d(VX_OP_SAMPLE_DISTANCE, 0, &d, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!isfinite(d) || d <= 0.0) {
        vx_error(c, VX_INVALID_VALUE, "vxSampleDistance", "distance %g must be finite and > 0", d);
        return;
    }
    c->s.sample_distance = d;
}

void vxInterpolation(VXenum mode)
{
    if (vx_capture)
        rec_i(VX_OP_INTERPOLATION, mode, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_NEAREST && mode != VX_TRILINEAR) {
        vx_error(c, VX_INVALID_ENUM, "vxInterpolation", "mode 0x%x", mode);
        return;
    }
    c->s.interpolation = mode;
}

void vxOrdering(VXenum order)
{
    if (vx_capture)
        rec_i(VX_OP_ORDERING, order, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (order != VX_FRONT_TO_BACK && order != VX_BACK_TO_FRONT) {
        vx_error(c, VX_INVALID_ENUM, "vxOrdering", "order 0x%x", order);
        return;
    }
    c->s.ordering = order;
}

void vxOrderingf(VXenum pname, VXdouble value)
{
    if (vx_capture)
        rec_d(VX_OP_ORDERINGF, pname, &value, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (pname != VX_TERMINATION_THRESHOLD) {
        vx_error(c, VX_INVALID_ENUM, "vxOrderingf", "pname 0x%x", pname);
        return;
    }
    if (!(value >= 0.0 && value <= 1.0)) {
        vx_error(c, VX_INVALID_VALUE, "vxOrderingf", "threshold %g outside [0,1]", value);
        return;
    }
    c->s.termination_threshold = value;
}

/* ---- 12. fragment operations ---- */

static bool is_func(VXenum f)
{
    return f >= VX_NEVER && f <= VX_ALWAYS;
}

static bool is_factor(VXenum f)
{
    return f == VX_ZERO || f == VX_ONE || (f >= VX_SRC_COLOR && f <= VX_ONE_MINUS_DST_COLOR);
}

void vxDepthFunc(VXenum func)
{
    if (vx_capture)
        rec_i(VX_OP_DEPTH_FUNC, func, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!is_func(func)) {
        vx_error(c, VX_INVALID_ENUM, "vxDepthFunc", "func 0x%x", func);
        return;
    }
    c->s.depth_func = func;
}

void vxDepthMask(VXboolean flag)
{
    if (vx_capture)
        rec_i(VX_OP_DEPTH_MASK, flag, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    c->s.depth_mask = flag != 0;
}

void vxAlphaFunc(VXenum func, VXdouble ref)
{
    if (vx_capture)
        rec_d(VX_OP_ALPHA_FUNC, func, &ref, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!is_func(func)) {
        vx_error(c, VX_INVALID_ENUM, "vxAlphaFunc", "func 0x%x", func);
        return;
    }
    if (!isfinite(ref)) {
        vx_error(c, VX_INVALID_VALUE, "vxAlphaFunc", "reference %g not finite", ref);
        return;
    }
    c->s.alpha_func = func;
    c->s.alpha_ref = clamp01(ref);
}

void vxBlendFunc(VXenum sfactor, VXenum dfactor)
{
    if (vx_capture)
        rec_i(VX_OP_BLEND_FUNC, sfactor, dfactor, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!is_factor(sfactor) || !is_factor(dfactor)) {
        vx_error(c, VX_INVALID_ENUM, "vxBlendFunc", "factors 0x%x, 0x%x", sfactor, dfactor);
        return;
    }
    c->s.blend_src = sfactor;
    c->s.blend_dst = dfactor;
}

void vxBlendEquation(VXenum mode)
{
    if (vx_capture)
        rec_i(VX_OP_BLEND_EQUATION, mode, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_FUNC_ADD && mode != VX_MIN && mode != VX_MAX && mode != VX_FUNC_SUBTRACT &&
        mode != VX_FUNC_REVERSE_SUBTRACT) {
        vx_error(c, VX_INVALID_ENUM, "vxBlendEquation", "mode 0x%x", mode);
        return;
    }
    c->s.blend_equation = mode;
}

void vxColorMask(VXboolean r, VXboolean g, VXboolean b, VXboolean a)
{
    if (vx_capture)
        rec_i(VX_OP_COLOR_MASK, r, g, b, a);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    c->s.color_mask[0] = r != 0;
    c->s.color_mask[1] = g != 0;
    c->s.color_mask[2] = b != 0;
    c->s.color_mask[3] = a != 0;
}

/* ---- geometry and the frame buffer ---- */

void vxClearColor(VXfloat r, VXfloat g, VXfloat b, VXfloat a)
{
    double v[4] = { r, g, b, a };
    if (vx_capture)
        rec_d(VX_OP_CLEAR_COLOR, 0, v, 4);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!finite_n(v, 4)) {
        vx_error(c, VX_INVALID_VALUE, "vxClearColor", "non-finite component");
        return;
    }
    for (int k = 0; k < 4; k++)
        c->s.clear_color[k] = clamp01(v[k]);
}

void vxClearDepth(VXdouble d)
{
    if (vx_capture)
        rec_d(VX_OP_CLEAR_DEPTH, 0, &d, 1);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (!isfinite(d)) {
        vx_error(c, VX_INVALID_VALUE, "vxClearDepth", "depth %g not finite", d);
        return;
    }
    c->s.clear_depth = clamp01(d);
}

void vxClear(VXbitfield mask)
{
    if (vx_capture)
        rec_i(VX_OP_CLEAR, mask, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mask & ~(VXbitfield)(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT)) {
        vx_error(c, VX_INVALID_VALUE, "vxClear", "mask 0x%x has unknown bits", mask);
        return;
    }
    if (mask == 0)
        return;
    if (!c->be->ops->clear) {
        vx_missing(c, "vxClear", "clear");
        return;
    }
    VXenum e = c->be->ops->clear(c->be, &c->s, mask);
    if (e != VX_NO_ERROR)
        vx_backend_error(c, e, "vxClear");
}

void vxShadeModel(VXenum mode)
{
    if (vx_capture)
        rec_i(VX_OP_SHADE_MODEL, mode, 0, 0, 0);
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_FLAT && mode != VX_SMOOTH) {
        vx_error(c, VX_INVALID_ENUM, "vxShadeModel", "mode 0x%x", mode);
        return;
    }
    c->s.shade_model = mode;
}

void vxDrawTriangles(VXenum mode, VXsizei count, const VXfloat *positions,
                     const VXfloat *normals, const VXfloat *colors)
{
    static const char fn[] = "vxDrawTriangles";
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = mode;
        a.i[1] = count;
        a.i[2] = positions != NULL;
        a.i[3] = normals != NULL;
        a.i[4] = colors != NULL;
        vx_capture_blob bl[3] = { { NULL, 0 }, { NULL, 0 }, { NULL, 0 } };
        if (count > 0) {
            size_t n = (size_t)count;
            if (positions) { bl[0].data = positions; bl[0].bytes = n * 3 * sizeof(float); }
            if (normals)   { bl[1].data = normals;   bl[1].bytes = n * 3 * sizeof(float); }
            if (colors)    { bl[2].data = colors;    bl[2].bytes = n * 4 * sizeof(float); }
        }
        vx_rec(VX_OP_DRAW_TRIANGLES, &a, bl, 3);
    }
    struct vx_context *c = vx_cur;
    if (!c)
        return;
    if (mode != VX_TRIANGLES && mode != VX_TRIANGLE_STRIP) {
        vx_error(c, VX_INVALID_ENUM, fn, "mode 0x%x", mode);
        return;
    }
    if (count < 0) {
        vx_error(c, VX_INVALID_VALUE, fn, "count %d < 0", count);
        return;
    }
    if (count == 0)
        return;
    if (!positions) {
        vx_error(c, VX_INVALID_VALUE, fn, "NULL positions");
        return;
    }
    size_t n = (size_t)count;
    for (size_t k = 0; k < n * 3; k++)
        if (!isfinite(positions[k]) || (normals && !isfinite(normals[k]))) {
            vx_error(c, VX_INVALID_VALUE, fn, "vertex %zu: non-finite %s", k / 3,
                     isfinite(positions[k]) ? "normal" : "position");
            return;
        }
    bool clamp = false;
    if (colors)
        for (size_t k = 0; k < n * 4; k++) {
            if (!isfinite(colors[k])) {
                vx_error(c, VX_INVALID_VALUE, fn, "vertex %zu: non-finite colour", k / 4);
                return;
            }
            if (colors[k] < 0.0f || colors[k] > 1.0f)
                clamp = true;
        }
    /* NULL arrays get their defaults, colours clamp to [0,1] as OpenGL's. */
    float *nrm = NULL, *col = NULL;
    if (!normals) {
        nrm = malloc(n * 3 * sizeof(float));
        if (nrm)
            for (size_t v = 0; v < n; v++) {
                nrm[3 * v] = 0.0f;
                nrm[3 * v + 1] = 0.0f;
                nrm[3 * v + 2] = 1.0f;
            }
    }
    if (!colors || clamp) {
        col = malloc(n * 4 * sizeof(float));
        if (col)
            for (size_t k = 0; k < n * 4; k++) {
                float v = colors ? colors[k] : 1.0f;
                col[k] = v < 0.0f ? 0.0f : v > 1.0f ? 1.0f : v;
            }
    }
    if ((!normals && !nrm) || ((!colors || clamp) && !col)) {
        free(nrm);
        free(col);
        vx_error(c, VX_OUT_OF_MEMORY, fn, "default arrays for %d vertices", count);
        return;
    }
    vx_tri_batch t = { mode, count, positions, normals ? normals : nrm, col ? col : colors };
    VXenum e = c->be->ops->draw_triangles ? c->be->ops->draw_triangles(c->be, &c->s, &t)
                                          : VX_INVALID_OPERATION;
    free(nrm);
    free(col);
    if (!c->be->ops->draw_triangles)
        vx_missing(c, fn, "draw_triangles");
    else if (e != VX_NO_ERROR)
        vx_backend_error(c, e, fn);
}

void vxReadPixels(VXint x, VXint y, VXsizei w, VXsizei h, VXenum format, VXenum type, void *out)
{
    static const char fn[] = "vxReadPixels";
    struct vx_context *c = vx_cur;
    bool done = false;
    if (c) {
        if (format != VX_RGBA && format != VX_DEPTH_COMPONENT)
            vx_error(c, VX_INVALID_ENUM, fn, "format 0x%x", format);
        else if (type != VX_UNSIGNED_BYTE && type != VX_FLOAT)
            vx_error(c, VX_INVALID_ENUM, fn, "type 0x%x", type);
        else if (format == VX_DEPTH_COMPONENT && type != VX_FLOAT)
            vx_error(c, VX_INVALID_OPERATION, fn, "depth is read as VX_FLOAT only");
        else if (w < 0 || h < 0)
            vx_error(c, VX_INVALID_VALUE, fn, "size %dx%d negative", w, h);
        else if (x < 0 || y < 0 || (int64_t)x + w > c->s.width || (int64_t)y + h > c->s.height)
            vx_error(c, VX_INVALID_OPERATION, fn, "rectangle (%d,%d) %dx%d outside the %dx%d drawable",
                     x, y, w, h, c->s.width, c->s.height);
        else if (w > 0 && h > 0 && !out)
            vx_error(c, VX_INVALID_VALUE, fn, "NULL output");
        else if (c->caps.timing_only)
            vx_error(c, VX_INVALID_OPERATION, fn, "timing-only context (VX_TIMING_ONLY, setting"
                     " run.image=false): no image is computed; the output is left untouched");
        else if (w > 0 && h > 0) {
            if (!c->be->ops->read_pixels)
                vx_missing(c, fn, "read_pixels");
            else {
                VXenum e = c->be->ops->read_pixels(c->be, x, y, w, h, format, type, out);
                if (e != VX_NO_ERROR)
                    vx_backend_error(c, e, fn);
                else
                    done = true;
            }
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = x; a.i[1] = y; a.i[2] = w; a.i[3] = h;
        a.i[4] = format; a.i[5] = type; a.i[6] = out != NULL; a.i[7] = done;
        size_t per = format == VX_DEPTH_COMPONENT ? sizeof(float)
                                                  : (type == VX_FLOAT ? 4 * sizeof(float) : 4);
        vx_capture_blob bl = { done ? out : NULL, done ? (size_t)w * (size_t)h * per : 0 };
        vx_rec(VX_OP_READ_PIXELS, &a, &bl, 1);
    }
}

/* ---- 13. attribute queries ---- */

enum vx_qkind { VX_Q_INT, VX_Q_BOOL, VX_Q_DOUBLE, VX_Q_COLOR };

static const VXenum vx_formats[6] = {
    VX_INTENSITY8, VX_INTENSITY12, VX_INTENSITY16,
    VX_INTENSITY8_INDEX8, VX_INTENSITY12_INDEX8, VX_INTENSITY16_INDEX8
};

/* Any state as doubles (exact for every int and enum), with its kind for the
** OpenGL conversions; returns the count, 0 for an unknown pname. */
static int vx_query(struct vx_context *c, VXenum pname, double v[16], int *kind)
{
    const vx_state *s = &c->s;
    VXenum err;
    bool *flag = cap_flag(c, pname, &err);
    if (flag) {
        *kind = VX_Q_BOOL;
        v[0] = *flag;
        return 1;
    }
    *kind = VX_Q_INT;
    vx_block_geom g;
    bool vol = vx_block_geom_init(&g, s->nx, s->ny, s->nz, s->block);
    switch (pname) {
    case VX_BLOCK_SIZE:         v[0] = c->caps.block; return 1;
    case VX_LUT_SIZE:           v[0] = c->caps.lut_size; return 1;
    case VX_MAX_VOLUME_SIZE:    v[0] = c->caps.max_volume_dim; return 1;
    case VX_MAX_VOLUME_VOXELS:  v[0] = (double)c->caps.max_volume_voxels; return 1;
    case VX_NUM_VOXEL_FORMATS:  v[0] = 6; return 1;
    case VX_VOXEL_FORMATS:
        for (int k = 0; k < 6; k++)
            v[k] = vx_formats[k];
        return 6;
    case VX_MAX_LIGHTS:         v[0] = VX_NUM_LIGHTS; return 1;
    case VX_MAX_VIEWPORT_DIMS:  v[0] = c->caps.max_viewport[0]; v[1] = c->caps.max_viewport[1]; return 2;
    case VX_MAX_MODELVIEW_STACK_DEPTH:
    case VX_MAX_PROJECTION_STACK_DEPTH: v[0] = VX_STACK_DEPTH; return 1;
    case VX_VOLUME_SIZE:        v[0] = s->nx; v[1] = s->ny; v[2] = s->nz; return 3;
    case VX_VOLUME_FORMAT:      v[0] = s->format; return 1;
    case VX_CLASSIFY_FIELD_INTENSITY:
    case VX_CLASSIFY_FIELD_GRADIENT:
    case VX_CLASSIFY_FIELD_INDEX: {
        int f = (int)(pname - VX_CLASSIFY_FIELD_INTENSITY);
        v[0] = s->field[f].width;
        v[1] = s->field[f].shift;
        return 2;
    }
    case VX_INTERPOLATION:      v[0] = s->interpolation; return 1;
    case VX_ORDERING:           v[0] = s->ordering; return 1;
    case VX_NUM_BLOCKS:         v[0] = vol ? g.count : 0; return 1;
    case VX_BLOCK_GRID:
        v[0] = vol ? g.nbx : 0; v[1] = vol ? g.nby : 0; v[2] = vol ? g.nbz : 0;
        return 3;
    case VX_MATRIX_MODE:        v[0] = c->matrix_mode; return 1;
    case VX_MODELVIEW_STACK_DEPTH:  v[0] = c->depth[0]; return 1;
    case VX_PROJECTION_STACK_DEPTH: v[0] = c->depth[1]; return 1;
    case VX_VIEWPORT:
        for (int k = 0; k < 4; k++)
            v[k] = s->viewport[k];
        return 4;
    case VX_DEPTH_FUNC:         v[0] = s->depth_func; return 1;
    case VX_ALPHA_TEST_FUNC:    v[0] = s->alpha_func; return 1;
    case VX_BLEND_SRC:          v[0] = s->blend_src; return 1;
    case VX_BLEND_DST:          v[0] = s->blend_dst; return 1;
    case VX_BLEND_EQUATION:     v[0] = s->blend_equation; return 1;
    case VX_SHADE_MODEL:        v[0] = s->shade_model; return 1;
    case VX_DRAWABLE_SIZE:      v[0] = s->width; v[1] = s->height; return 2;
    default: break;
    }
    *kind = VX_Q_BOOL;
    switch (pname) {
    case VX_DEPTH_WRITEMASK:    v[0] = s->depth_mask; return 1;
    case VX_COLOR_WRITEMASK:
        for (int k = 0; k < 4; k++)
            v[k] = s->color_mask[k];
        return 4;
    case VX_LIGHT_MODEL_LOCAL_VIEWER: v[0] = s->local_viewer; return 1;
    case VX_LIGHT_MODEL_TWO_SIDE:     v[0] = s->two_side; return 1;
    default: break;
    }
    *kind = VX_Q_DOUBLE;
    switch (pname) {
    case VX_VOLUME_SPACING:     memcpy(v, s->spacing, 3 * sizeof(double)); return 3;
    case VX_GRADIENT_MAGNITUDE_SCALE: v[0] = s->gradient_scale; return 1;
    case VX_GRADIENT_EPSILON:   v[0] = s->gradient_epsilon; return 1;
    case VX_LUT_REFERENCE_DISTANCE: v[0] = s->lut_ref_distance; return 1;
    case VX_SAMPLE_DISTANCE:    v[0] = s->sample_distance; return 1;
    case VX_TERMINATION_THRESHOLD: v[0] = s->termination_threshold; return 1;
    case VX_MODELVIEW_MATRIX:   memcpy(v, s->modelview, 16 * sizeof(double)); return 16;
    case VX_PROJECTION_MATRIX:  memcpy(v, s->projection, 16 * sizeof(double)); return 16;
    default: break;
    }
    *kind = VX_Q_COLOR;
    switch (pname) {
    case VX_DEPTH_RANGE:        memcpy(v, s->depth_range, 2 * sizeof(double)); return 2;
    case VX_ALPHA_TEST_REF:     v[0] = s->alpha_ref; return 1;
    case VX_COLOR_CLEAR_VALUE:  memcpy(v, s->clear_color, 4 * sizeof(double)); return 4;
    case VX_DEPTH_CLEAR_VALUE:  v[0] = s->clear_depth; return 1;
    case VX_LIGHT_MODEL_AMBIENT: memcpy(v, s->light_model_ambient, 4 * sizeof(double)); return 4;
    default: break;
    }
    return 0;
}

/* OpenGL's conversion to integers: round to nearest, saturating; colour and
** depth values map [-1,1] linearly onto [-INT_MAX, INT_MAX]. */
static VXint to_int(double v, int kind)
{
    if (kind == VX_Q_COLOR) {
        double x = v < -1.0 ? -1.0 : v > 1.0 ? 1.0 : v;
        return (VXint)floor(x * (double)INT_MAX + 0.5);
    }
    double r = floor(v + 0.5);
    if (r >= (double)INT_MAX)
        return INT_MAX;
    if (r <= (double)INT_MIN)
        return INT_MIN;
    return (VXint)r;
}

enum { VX_GET_INT, VX_GET_DOUBLE, VX_GET_BOOL };

static void vx_get(vx_opcode op, const char *fn, VXenum pname, void *params, int as)
{
    struct vx_context *c = vx_cur;
    double v[16];
    int kind = 0, n = 0;
    if (c) {
        n = vx_query(c, pname, v, &kind);
        VXenum lerr = VX_INVALID_ENUM;
        if (n == 0 && light_index(pname, &lerr) < 0 && lerr == VX_INVALID_VALUE)
            vx_error(c, VX_INVALID_VALUE, fn, "light 0x%x", pname);
        else if (n == 0)
            vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        else if (!params) {
            vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
            n = 0;
        } else {
            for (int k = 0; k < n; k++) {
                if (as == VX_GET_INT)
                    ((VXint *)params)[k] = to_int(v[k], kind);
                else if (as == VX_GET_DOUBLE)
                    ((VXdouble *)params)[k] = v[k];
                else
                    ((VXboolean *)params)[k] = v[k] != 0.0 ? VX_TRUE : VX_FALSE;
            }
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = pname;
        a.i[1] = params != NULL;
        a.i[2] = n;
        for (int k = 0; k < n; k++) {
            if (as == VX_GET_INT)
                a.d[k] = ((VXint *)params)[k];
            else if (as == VX_GET_DOUBLE)
                a.d[k] = ((VXdouble *)params)[k];
            else
                a.d[k] = ((VXboolean *)params)[k];
        }
        vx_rec(op, &a, NULL, 0);
    }
}

void vxGetIntegerv(VXenum pname, VXint *params)
{
    vx_get(VX_OP_GET_INTEGERV, "vxGetIntegerv", pname, params, VX_GET_INT);
}

void vxGetDoublev(VXenum pname, VXdouble *params)
{
    vx_get(VX_OP_GET_DOUBLEV, "vxGetDoublev", pname, params, VX_GET_DOUBLE);
}

void vxGetBooleanv(VXenum pname, VXboolean *params)
{
    vx_get(VX_OP_GET_BOOLEANV, "vxGetBooleanv", pname, params, VX_GET_BOOL);
}

void vxGetLightfv(VXenum light, VXenum pname, VXfloat *params)
{
    static const char fn[] = "vxGetLightfv";
    struct vx_context *c = vx_cur;
    int n = 0;
    if (c) {
        VXenum err = VX_NO_ERROR;
        int l = light_index(light, &err);
        int cnt = light_pname_count(pname);
        if (l < 0)
            vx_error(c, err, fn, "light 0x%x", light);
        else if (cnt == 0)
            vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        else if (!params)
            vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        else {
            const vx_light *L = &c->s.light[l];
            const double *src;
            switch (pname) {
            case VX_AMBIENT:  src = L->ambient; break;
            case VX_DIFFUSE:  src = L->diffuse; break;
            case VX_SPECULAR: src = L->specular; break;
            case VX_POSITION: src = L->position; break;
            case VX_CONSTANT_ATTENUATION: src = &L->attenuation[0]; break;
            case VX_LINEAR_ATTENUATION:   src = &L->attenuation[1]; break;
            default:          src = &L->attenuation[2]; break;
            }
            for (int k = 0; k < cnt; k++)
                params[k] = (float)src[k];
            n = cnt;
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = light; a.i[1] = pname; a.i[2] = params != NULL; a.i[3] = n;
        for (int k = 0; k < n; k++)
            a.d[k] = params[k];
        vx_rec(VX_OP_GET_LIGHTFV, &a, NULL, 0);
    }
}

void vxGetMaterialfv(VXenum pname, VXfloat *params)
{
    static const char fn[] = "vxGetMaterialfv";
    struct vx_context *c = vx_cur;
    int n = 0;
    if (c) {
        int cnt = material_count(pname);
        if (cnt == 0)
            vx_error(c, VX_INVALID_ENUM, fn, "pname 0x%x", pname);
        else if (!params)
            vx_error(c, VX_INVALID_VALUE, fn, "NULL params");
        else {
            const double *src = pname == VX_SPECULAR ? c->s.mat_specular
                              : pname == VX_EMISSION ? c->s.mat_emission : &c->s.mat_shininess;
            for (int k = 0; k < cnt; k++)
                params[k] = (float)src[k];
            n = cnt;
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = pname; a.i[1] = params != NULL; a.i[2] = n;
        for (int k = 0; k < n; k++)
            a.d[k] = params[k];
        vx_rec(VX_OP_GET_MATERIALFV, &a, NULL, 0);
    }
}

void vxGetLookupTable(VXsizei n, VXfloat *rgba)
{
    static const char fn[] = "vxGetLookupTable";
    struct vx_context *c = vx_cur;
    bool done = false;
    if (c) {
        if (n < 0 || n > c->s.lut_size)
            vx_error(c, VX_INVALID_VALUE, fn, "n %d outside 0..%d", n, c->s.lut_size);
        else if (n > 0 && !rgba)
            vx_error(c, VX_INVALID_VALUE, fn, "NULL output");
        else if (n > 0) {
            memcpy(rgba, c->s.lut, (size_t)n * 4 * sizeof(float));
            done = true;
        }
    }
    if (vx_capture) {
        vx_capture_args a = vx_args();
        a.i[0] = n; a.i[1] = rgba != NULL; a.i[2] = done;
        vx_capture_blob bl = { done ? rgba : NULL, done ? (size_t)n * 4 * sizeof(float) : 0 };
        vx_rec(VX_OP_GET_LOOKUP_TABLE, &a, &bl, 1);
    }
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
    return vx_capture_open(path);
}

VXenum vxEndCapture(void)
{
    if (!vx_capture) {
        vx_set_detail("vxEndCapture: no capture is active");
        return VX_INVALID_OPERATION;
    }
    vx_capture_close();
    return VX_NO_ERROR;
}
