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
** d[] (floats widened exactly). api/vx_opcodes.h, the one list of opcodes, says
** for each which slot holds what; unused slots are 0. Application memory the
** call reads (arrays, strings, blocks, the mask) travels as blobs, in the order
** given there. The numbering is stable: new opcodes are appended, none is
** renumbered.
**
** The sink may be called from several threads at once (each thread has its own
** current context, named in args.context); it must serialise itself.
*/
#ifndef VX_CAPTURE_HOOKS_H
#define VX_CAPTURE_HOOKS_H

#include <stddef.h>
#include <stdint.h>
#include "api/voxelator.h"
#include "api/vx_opcodes.h"

/* The opcodes, numbered as api/vx_opcodes.h lists them (with what each slot holds). */
#define VX_OP_ENUM_ENTRY(op, number, function, recorded, kinds, draws, dump) op = number,
typedef enum vx_opcode {
    VX_OP_NONE = 0,
    VX_OPCODE_LIST(VX_OP_ENUM_ENTRY)
    VX_OP_COUNT                     /* one more than the last opcode */
} vx_opcode;
#undef VX_OP_ENUM_ENTRY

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
    /* Ends the recording; called by the recorder's close, never by the API itself. */
    void (*stop)(void *ctx);
    void *ctx;
} vx_capture_sink;

/* The active recording, NULL when not capturing. Defined in api/voxelator.c, set
** and cleared by the recorder's open/close. Change it only while no other thread
** is calling the API. */
extern vx_capture_sink *vx_capture;

/* The trace recorder, as the API sees it: the API calls open and close (from
** vxBeginCapture/vxEndCapture, and for VX_TRACE at the first vxCreateContext and at
** exit) and knows nothing else of it. open starts recording into path: VX_NO_ERROR,
** or an error with the reason set through vx_set_detail (vxBeginCapture returns
** VX_OUT_OF_MEMORY as is and any other failure as VX_INVALID_OPERATION). close finishes the file
** and sets vx_capture to NULL. */
typedef struct vx_capture_recorder {
    VXenum (*open)(const char *path);
    void   (*close)(void);
} vx_capture_recorder;

/* Installed by the recorder itself (traces/capture.c, when the library loads);
** the API names no recorder. Without one, vxBeginCapture is VX_INVALID_OPERATION
** ("no trace recorder in this program") and VX_TRACE is ignored with a message.
** vx_capture_recorder_installed() is what installed it, or NULL. */
void vx_capture_install(const vx_capture_recorder *r);
const vx_capture_recorder *vx_capture_recorder_installed(void);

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
