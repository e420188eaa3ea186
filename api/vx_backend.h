/*
** api/vx_backend.h -- the interface between the API layer and a machine. The API
** validates every call, keeps the state, and hands each draw to its context's
** backend: the float64 reference renderer (api/reference.c) or a simulated
** machine's driver (driver/). Alternative machines plug in here.
*/
#ifndef VX_BACKEND_H
#define VX_BACKEND_H

#include "api/vx_state.h"

typedef struct vx_backend vx_backend;

typedef struct vx_backend_ops {
    const char *name;
    void   (*destroy)(vx_backend *b);
    void   (*caps)(vx_backend *b, vx_caps *out);
    /* Each returns VX_NO_ERROR or a VX_* error (VX_OUT_OF_MEMORY, or
    ** VX_INVALID_OPERATION for data found malformed, e.g. a compressed block
    ** that does not decode; the backend's message says which block and why). */
    VXenum (*clear)(vx_backend *b, const vx_state *s, VXbitfield mask);
    VXenum (*draw_volume)(vx_backend *b, const vx_state *s, const vx_block_list *blocks);
    VXenum (*draw_triangles)(vx_backend *b, const vx_state *s, const vx_tri_batch *t);
    /* Rectangle already validated; out gets w*h RGBA (ubyte or float) or depth (float). */
    void   (*read_pixels)(vx_backend *b, int x, int y, int w, int h, VXenum format,
                          VXenum type, void *out);
    void   (*end_frame)(vx_backend *b);     /* vxSwapBuffers */
    VXenum (*finish)(vx_backend *b);        /* vxFinish: all issued work completes, else an error */
    const char *(*last_message)(vx_backend *b);  /* detail of the last error, or "" */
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

/* The API layer's access to its context's backend, for tools such as the vxsim
** command that read a simulated machine's statistics. */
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
