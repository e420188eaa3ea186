/*
** api/vx_context.h -- the API layer's context, shared by its own files
** (voxelator.c: contexts, state and dispatch; vx_counters.c: frames and
** performance counters). Private to api/: programs see VXcontext only as a handle.
*/
#ifndef VX_CONTEXT_H
#define VX_CONTEXT_H

#include <stdint.h>
#include "api/vx_backend.h"
#include "api/vx_capture_hooks.h"

enum {
    VX_MAX_DRAWABLE = 4096,         /* vxCreateContext's width/height limit */
    VX_MAX_BLOCK_EDGE = 512,        /* keeps a block's bytes within VXsizei */
    VX_MIN_LUT = 65536,
    VX_MAX_LUT = 1 << 24,
    VX_LIGHT_RANGE = 0x1000         /* VX_LIGHT0 .. +0xfff are light names */
};

struct vx_context {
    vx_state    s;
    vx_backend *be;
    vx_caps     caps;
    char        renderer[128];
    char       *machine;            /* the machine string it was created with (owned) */
    char      **settings;           /* its settings, NULL-terminated (owned) */
    uint64_t    id;
    VXenum      error;
    VXenum      matrix_mode;
    int         depth[2];           /* stack depth including the top (s.modelview/projection) */
    double      stack[2][VX_STACK_DEPTH][16];
    int         lut_bits;           /* log2(lut_size) */
    uint8_t    *scratch;            /* one decoded block, for checking compressed blocks */
    size_t      scratch_bytes;
    struct vx_context *next;        /* registry of live contexts */
    /* performance counters (api/vx_counters.c) */
    VXframeproc frame_fn;
    void       *frame_user;
    char       *config_text;        /* vxGetConfiguration's last answer (owned) */
};

/* The calling thread's current context (NULL: none). */
extern _Thread_local struct vx_context *vx_cur;

/* Raise error e on c (kept if it is the first since vxGetError) with the detail
** "fn: message" that vxuErrorDetail() returns. */
void vx_error(struct vx_context *c, VXenum e, const char *fn, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* A backend operation failed (its own message), or the machine lacks it (an
** error, never a silent success). */
void vx_backend_error(struct vx_context *c, VXenum e, const char *fn);
void vx_missing(struct vx_context *c, const char *fn, const char *op);

/* The capture's argument record for the calling thread's current context, and
** its delivery to the active recorder (vx_capture; callers test it first). */
vx_capture_args vx_args(void);
void vx_rec(vx_opcode op, const vx_capture_args *a, const vx_capture_blob *b, int nb);
void vx_rec_i(vx_opcode op, int64_t i0, int64_t i1, int64_t i2, int64_t i3);
void vx_rec_d(vx_opcode op, int64_t i0, const double *d, int nd);

/* Shared by the setters and the queries: a capability's flag in the state (NULL
** with *err set for an unknown one), a light's index (-1 with *err), and how many
** values a light or material parameter takes (0: unknown). */
bool  *vx_cap_flag(struct vx_context *c, VXenum cap, VXenum *err);
int    vx_light_index(VXenum light, VXenum *err);
int    vx_light_pname_count(VXenum pname);
int    vx_material_count(VXenum pname);

bool   vx_finite_n(const double *v, int n);
bool   vx_finite_f(const float *v, int n);
double vx_clamp01(double v);

#endif
