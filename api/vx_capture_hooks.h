/*
** api/vx_capture_hooks.h -- how the API layer reports every call to a trace
** recorder (traces/capture.c). The API owns the switch (vx_capture, NULL = off)
** and calls the sink from every public entry point; the recorder owns the file.
**
** What is recorded: every call, with its arguments as the application passed
** them, BEFORE validation, so a replay reproduces the errors too. Calls that
** return data (vxCreateContext, vxGetError, vxIsEnabled, vxGetString, vxReadPixels
** and the vxGet* queries) are recorded when they return, with their results, so a
** replay can check them. Calls made with no current context are recorded as well
** (context 0): they do nothing, and replaying them does nothing.
** Not recorded (they neither read nor change a context): vxCreateError,
** vxGetCurrentContext, vxErrorString, vxBeginCapture, vxEndCapture and the vxu*
** utilities (their effect reaches a trace through the blocks they build).
**
** Arguments travel in one fixed struct, vx_capture_args: integers, enums,
** booleans, sizes and "pointer was non-NULL" flags in i[], floating-point values in
** d[] (floats widened exactly). The table below, per opcode, says which slot holds
** what; unused slots are 0. Application memory the call reads (arrays, strings,
** blocks, the mask) travels as blobs, in the order given. The numbering is
** stable: new opcodes are appended, none is renumbered.
**
** The sink may be called from several threads at once (each thread has its own
** current context, named in args.context); it must serialise itself.
*/
#ifndef VX_CAPTURE_HOOKS_H
#define VX_CAPTURE_HOOKS_H

#include <stddef.h>
#include <stdint.h>
#include "api/voxelator.h"

typedef enum vx_opcode {
    VX_OP_NONE = 0,
    VX_OP_CREATE_CONTEXT = 1,   /* i0 width, i1 height, i2 machine!=NULL, i3 settings count,
                                   i4 result context id (0: failed); blobs: machine string
                                   with its NUL (empty if NULL), settings strings each with
                                   its NUL, concatenated (empty if NULL) */
    VX_OP_CREATE_ERROR = 2,     /* not recorded */
    VX_OP_DESTROY_CONTEXT = 3,  /* i0 id of the context (0: NULL), i1 1 if not a live context */
    VX_OP_MAKE_CURRENT = 4,     /* i0 id (0: NULL), i1 1 if not a live context */
    VX_OP_GET_CURRENT_CONTEXT = 5, /* not recorded */
    VX_OP_GET_ERROR = 6,        /* i0 the error returned */
    VX_OP_ERROR_STRING = 7,     /* not recorded */
    VX_OP_SWAP_BUFFERS = 8,     /* (then sink->frame) */
    VX_OP_FINISH = 9,
    VX_OP_ENABLE = 10,          /* i0 cap */
    VX_OP_DISABLE = 11,         /* i0 cap */
    VX_OP_IS_ENABLED = 12,      /* i0 cap, i1 result */
    VX_OP_GET_STRING = 13,      /* i0 name, i1 result!=NULL; blob: the string with its NUL */
    VX_OP_VOLUME_SIZE = 14,     /* i0 nx, i1 ny, i2 nz */
    VX_OP_VOLUME_SPACING = 15,  /* d0 sx, d1 sy, d2 sz */
    VX_OP_VOLUME_FORMAT = 16,   /* i0 format */
    VX_OP_DRAW_VOLUME = 17,     /* i0 nblocks, i1 blocks!=NULL, i2 actions!=NULL, i3 sizes!=NULL,
                                   i4 1 if the arrays were recorded (nblocks equals the defined
                                   volume's block count and both arrays are non-NULL), i5 1 if
                                   the mask was recorded; blobs (only when i4): actions
                                   (nblocks VXenum), sizes (nblocks VXsizei, empty if NULL),
                                   mask (ceil(nx*ny*nz/8) bytes when VX_VISIBILITY_TEST is on
                                   and a mask is set, else empty), then one blob per block:
                                   uncompressed: its raw bytes (fewer if sizes[b] says so),
                                   compressed: sizes[b] bytes, skipped or NULL: empty */
    VX_OP_VISIBILITY_MASK = 18, /* i0 mask!=NULL (the bytes travel with each draw) */
    VX_OP_GRADIENTF = 19,       /* i0 pname, d0 value */
    VX_OP_CLASSIFY_FIELD = 20,  /* i0 field, i1 width, i2 shift */
    VX_OP_LOOKUP_TABLE = 21,    /* i0 n, i1 type, i2 rgba!=NULL, i3 1 if recorded; blob: 4n
                                   floats or 4n bytes (when 0 <= n <= lut size, type valid) */
    VX_OP_CLASSIFYF = 22,       /* i0 pname, d0 value */
    VX_OP_LIGHTFV = 23,         /* i0 light, i1 pname, i2 params!=NULL, i3 values recorded
                                   (4, 1, or 0 for an unknown pname); d0..d3 */
    VX_OP_LIGHTF = 24,          /* i0 light, i1 pname, d0 param */
    VX_OP_LIGHT_MODELFV = 25,   /* i0 pname, i1 params!=NULL, i2 values recorded; d0..d3 */
    VX_OP_LIGHT_MODELI = 26,    /* i0 pname, i1 param */
    VX_OP_MATERIALFV = 27,      /* i0 pname, i1 params!=NULL, i2 values recorded; d0..d3 */
    VX_OP_MATERIALF = 28,       /* i0 pname, d0 param */
    VX_OP_MATRIX_MODE = 29,     /* i0 mode */
    VX_OP_LOAD_IDENTITY = 30,
    VX_OP_LOAD_MATRIXD = 31,    /* i0 m!=NULL; d0..d15 m */
    VX_OP_MULT_MATRIXD = 32,    /* i0 m!=NULL; d0..d15 m */
    VX_OP_PUSH_MATRIX = 33,
    VX_OP_POP_MATRIX = 34,
    VX_OP_TRANSLATED = 35,      /* d0 x, d1 y, d2 z */
    VX_OP_ROTATED = 36,         /* d0 angle, d1 x, d2 y, d3 z */
    VX_OP_SCALED = 37,          /* d0 x, d1 y, d2 z */
    VX_OP_ORTHO = 38,           /* d0 l, d1 r, d2 b, d3 t, d4 n, d5 f */
    VX_OP_FRUSTUM = 39,         /* d0 l, d1 r, d2 b, d3 t, d4 n, d5 f */
    VX_OP_VIEWPORT = 40,        /* i0 x, i1 y, i2 w, i3 h */
    VX_OP_DEPTH_RANGE = 41,     /* d0 n, d1 f */
    VX_OP_SAMPLE_DISTANCE = 42, /* d0 d */
    VX_OP_INTERPOLATION = 43,   /* i0 mode */
    VX_OP_ORDERING = 44,        /* i0 order */
    VX_OP_ORDERINGF = 45,       /* i0 pname, d0 value */
    VX_OP_DEPTH_FUNC = 46,      /* i0 func */
    VX_OP_DEPTH_MASK = 47,      /* i0 flag */
    VX_OP_ALPHA_FUNC = 48,      /* i0 func, d0 ref */
    VX_OP_BLEND_FUNC = 49,      /* i0 sfactor, i1 dfactor */
    VX_OP_BLEND_EQUATION = 50,  /* i0 mode */
    VX_OP_COLOR_MASK = 51,      /* i0 r, i1 g, i2 b, i3 a */
    VX_OP_CLEAR_COLOR = 52,     /* d0 r, d1 g, d2 b, d3 a */
    VX_OP_CLEAR_DEPTH = 53,     /* d0 d */
    VX_OP_CLEAR = 54,           /* i0 mask */
    VX_OP_SHADE_MODEL = 55,     /* i0 mode */
    VX_OP_DRAW_TRIANGLES = 56,  /* i0 mode, i1 count, i2 positions!=NULL, i3 normals!=NULL,
                                   i4 colors!=NULL; blobs (count > 0): positions (3 count
                                   floats), normals (3 count or empty), colours (4 count or
                                   empty) */
    VX_OP_READ_PIXELS = 57,     /* i0 x, i1 y, i2 w, i3 h, i4 format, i5 type, i6 out!=NULL,
                                   i7 1 if the pixels were read; blob: the pixels returned */
    VX_OP_GET_INTEGERV = 58,    /* i0 pname, i1 params!=NULL, i2 values returned (0: error);
                                   d0.. the values returned */
    VX_OP_GET_DOUBLEV = 59,     /* as VX_OP_GET_INTEGERV */
    VX_OP_GET_BOOLEANV = 60,    /* as VX_OP_GET_INTEGERV */
    VX_OP_GET_LIGHTFV = 61,     /* i0 light, i1 pname, i2 params!=NULL, i3 values returned; d0..d3 */
    VX_OP_GET_MATERIALFV = 62,  /* i0 pname, i1 params!=NULL, i2 values returned; d0..d3 */
    VX_OP_GET_LOOKUP_TABLE = 63,/* i0 n, i1 rgba!=NULL, i2 1 if returned; blob: 4n floats */
    VX_OP_BEGIN_CAPTURE = 64,   /* not recorded */
    VX_OP_END_CAPTURE = 65,     /* not recorded */
    VX_OP_COUNT = 66
} vx_opcode;

typedef struct vx_capture_args {
    uint64_t context;               /* id of the caller's current context; 0: none */
    int64_t  i[8];
    double   d[16];
} vx_capture_args;

typedef struct vx_capture_blob {
    const void *data;               /* NULL when bytes == 0 */
    size_t      bytes;
} vx_capture_blob;

typedef struct vx_capture_sink {
    /* One API call; blobs are valid during the call only. */
    void (*record)(void *ctx, vx_opcode op, const vx_capture_args *a,
                   const vx_capture_blob *blobs, int nblobs);
    /* A frame boundary (vxSwapBuffers of context `context`), after its record. */
    void (*frame)(void *ctx, uint64_t context);
    /* Ends the recording; called by vx_capture_close(), never by the API itself. */
    void (*stop)(void *ctx);
    void *ctx;
} vx_capture_sink;

/* The active recorder, NULL when not capturing. Defined in api/voxelator.c, set
** and cleared by vx_capture_open/close. Change it only while no other thread
** is calling the API. */
extern vx_capture_sink *vx_capture;

/* Defined by traces/capture.c. open: start recording into path (vxBeginCapture,
** or VX_TRACE at the first vxCreateContext); VX_NO_ERROR or an error with the
** reason set through vx_set_detail. close: finish the file and set vx_capture
** to NULL (vxEndCapture; also run at exit for a VX_TRACE capture). */
VXenum vx_capture_open(const char *path);
void   vx_capture_close(void);

/* Sets the calling thread's error detail, the text vxuErrorDetail() returns
** (api/utilities.c). Shared by the API layer, the utilities and the recorder. */
void   vx_set_detail(const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 1, 2)))
#endif
    ;

/* The capture id of a context (1, 2, ... in creation order; 0 for NULL). */
uint64_t vx_context_id(const VXcontext *ctx);

#endif
