/*
** api/vx_backend.h -- the interface between the API layer and a machine. The API
** validates every call, keeps the state, and hands each draw to its context's
** backend: the float64 reference renderer (api/ref_backend.c) or a simulated
** machine's driver (driver/<machine>/). New machines plug in here, also from
** outside the tree: this header is installed (docs/architecture.md, "Adding a
** machine"), and api/vx_machine.h registers a machine under a name.
**
** The table is versioned: a backend sets abi = VX_BACKEND_ABI and size =
** sizeof(vx_backend_ops) as it was compiled, and the API refuses a table of
** another ABI or one smaller than the operations it reads. Every operation but
** destroy and caps may be NULL; a call whose operation is missing does nothing
** and raises VX_INVALID_OPERATION with a message naming the operation, never a
** silent success.
*/
#ifndef VX_BACKEND_H
#define VX_BACKEND_H

#include <stddef.h>
#include <stdint.h>
#include "api/vx_state.h"

struct stats;                       /* sim/stats.h: a frame's named figures */

#define VX_BACKEND_ABI 2

/* Capability bits (vx_backend_ops.capabilities). */
#define VX_BACKEND_CAP_IMAGE   (1u << 0)  /* renders an image that vxReadPixels returns */
#define VX_BACKEND_CAP_TIMED   (1u << 1)  /* simulates time: frames and their counters */
#define VX_BACKEND_CAP_CONFIG  (1u << 2)  /* has an effective configuration (config_json) */

typedef struct vx_backend vx_backend;

/* Called as each frame closes, with its figures (valid during the call, and
** afterwards through frame_stats while the machine keeps that frame). */
typedef void (*vx_frame_fn)(void *ctx, uint64_t frame, const struct stats *s);

typedef struct vx_backend_ops {
    uint32_t    abi;                /* VX_BACKEND_ABI */
    uint32_t    size;               /* sizeof(vx_backend_ops) */
    const char *name;
    uint32_t    capabilities;       /* VX_BACKEND_CAP_* */
    void   (*destroy)(vx_backend *b);
    /* The machine's limits. timing_only set: the instance computes no image (the
    ** API then refuses vxReadPixels; docs/api.md, "Timing-only contexts"). */
    void   (*caps)(vx_backend *b, vx_caps *out);
    /* Each returns VX_NO_ERROR or a VX_* error (VX_OUT_OF_MEMORY, or
    ** VX_INVALID_OPERATION for data found malformed, e.g. a compressed block
    ** that does not decode; the backend's message says which block and why). */
    VXenum (*clear)(vx_backend *b, const vx_state *s, VXbitfield mask);
    VXenum (*draw_volume)(vx_backend *b, const vx_state *s, const vx_block_list *blocks);
    VXenum (*draw_triangles)(vx_backend *b, const vx_state *s, const vx_tri_batch *t);
    /* Rectangle already validated; out gets w*h RGBA (ubyte or float) or depth (float). */
    VXenum (*read_pixels)(vx_backend *b, int x, int y, int w, int h, VXenum format,
                          VXenum type, void *out);
    VXenum (*end_frame)(vx_backend *b);     /* vxSwapBuffers */
    VXenum (*finish)(vx_backend *b);        /* vxFinish: all issued work completes, else an error */
    const char *(*last_message)(vx_backend *b);  /* detail of the last error, or "" */

    /* ---- frames and statistics (VX_BACKEND_CAP_TIMED) ----
    ** A frame is everything issued up to its vxSwapBuffers; it closes when its
    ** last work item has finished on the machine. Frames are numbered from 0. */
    size_t (*frame_count)(vx_backend *b);                        /* frames closed so far */
    const struct stats *(*frame_stats)(vx_backend *b, size_t i); /* frame i, or NULL */
    void   (*set_frame_callback)(vx_backend *b, vx_frame_fn fn, void *ctx); /* fn NULL: none */
    /* The effective configuration as JSON text ({section: {key: value}}), malloc'd;
    ** NULL without memory (VX_BACKEND_CAP_CONFIG). */
    char  *(*config_json)(vx_backend *b);
} vx_backend_ops;

struct vx_backend {
    const vx_backend_ops *ops;
};

/* Backend constructors. machine/settings as in vxCreateContext; on failure
** they return NULL and write a reason into err. */
vx_backend *vxref_backend_create(int width, int height, const char *const *settings,
                                 char *err, size_t errlen);

/* A context around a backend built by the caller (an alternative machine, or a
** test's fake): as vxCreateContext, which uses it. The context owns b from then
** on (destroyed with it, or at once if creation fails); NULL on failure with the
** reason in vxCreateError(). */
VXcontext *vx_context_create(vx_backend *b, int width, int height);

/* The API layer's access to its context's backend and state, for tools such as
** the trace replayer. */
vx_backend *vx_context_backend(VXcontext *ctx);
const vx_state *vx_context_state(VXcontext *ctx);

/* What the context was created with, exactly: the machine string given to
** vxCreateContext ("reference" for NULL; the backend's name for vx_context_create)
** and its settings (NULL-terminated; empty, never NULL, for a live context). A
** capture records these, so a replay can rebuild the same machine. Valid while
** the context lives; NULL for NULL. */
const char *vx_context_machine(const VXcontext *ctx);
const char *const *vx_context_settings(const VXcontext *ctx);

#endif
