/*
** api/voxelator.h -- the Voxelator API: volume rendering extensions in the style
** of OpenGL, with their own prefix (vx, VX_; utilities vxu, as glu).
**
** A state machine with contexts. Every call acts on the calling thread's current
** context. Errors are sticky, as glGetError: the first error is kept until
** vxGetError() reads it, and a call that raises an error changes no state.
** docs/api.md specifies every function, enum, default and the order of stages.
**
** Sections follow the original specification's chapters: capability queries,
** volume data definition, drawing a volume, visibility testing, gradients,
** classification, lighting, projection, sampling, interpolation, ordering,
** fragment operations, attribute queries, utilities. Contexts, geometry and
** frame-buffer calls (clear, triangles, read-back) come first and last.
*/
#ifndef VOXELATOR_H
#define VOXELATOR_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef unsigned int   VXenum;
typedef unsigned char  VXboolean;
typedef unsigned int   VXbitfield;
typedef int            VXint;
typedef unsigned int   VXuint;
typedef int            VXsizei;
typedef unsigned char  VXubyte;
typedef unsigned short VXushort;
typedef float          VXfloat;
typedef double         VXdouble;
typedef struct vx_context VXcontext;

#define VX_FALSE 0
#define VX_TRUE  1

/* ---- errors (values as OpenGL's) ---- */
#define VX_NO_ERROR                 0
#define VX_INVALID_ENUM             0x0500
#define VX_INVALID_VALUE            0x0501
#define VX_INVALID_OPERATION        0x0502
#define VX_STACK_OVERFLOW           0x0503
#define VX_STACK_UNDERFLOW          0x0504
#define VX_OUT_OF_MEMORY            0x0505

/* ---- data types ---- */
#define VX_UNSIGNED_BYTE            0x1401
#define VX_UNSIGNED_SHORT           0x1403
#define VX_FLOAT                    0x1406
#define VX_DOUBLE                   0x140A

/* ---- contexts ----
** machine: NULL or "reference" -> the float64 reference renderer;
**          NAME -> a registered machine with its defaults (`vxsim machines` lists them);
**          NAME:FILE -> that machine with the INI file FILE over its defaults;
**          FILE -> an INI machine description naming its kind ([machine] kind = NAME).
** settings: NULL or a NULL-terminated list of "section.key=value" overrides.
** width, height: the drawable (frame buffer) size in pixels, 1..4096.
** The new context becomes the calling thread's current context.
** On failure returns NULL; vxCreateError() then says why. */
VXcontext  *vxCreateContext(const char *machine, VXsizei width, VXsizei height,
                            const char *const *settings);
const char *vxCreateError(void);
void        vxDestroyContext(VXcontext *ctx);       /* releases it; if current, none is */
void        vxMakeCurrent(VXcontext *ctx);          /* NULL: no current context */
VXcontext  *vxGetCurrentContext(void);
VXenum      vxGetError(void);                      /* VX_INVALID_OPERATION if no context */
const char *vxErrorString(VXenum err);

/* Ends a frame: everything drawn since the last call is complete; statistics of
** the simulated machine are closed for the frame. Also a trace frame boundary. */
void        vxSwapBuffers(void);
void        vxFinish(void);                         /* waits for completion, no frame boundary */

/* ---- enable / disable capabilities ---- */
#define VX_VISIBILITY_TEST          0x8A00
#define VX_LIGHTING                 0x0B50
#define VX_LIGHT0                   0x4000          /* VX_LIGHT0 + i, i < VX_MAX_LIGHTS */
#define VX_DEPTH_TEST               0x0B71
#define VX_ALPHA_TEST               0x0BC0
#define VX_BLEND                    0x0BE2
#define VX_COLOR_MATERIAL           0x0B57          /* geometry: vertex colour is ambient+diffuse */
#define VX_EARLY_RAY_TERMINATION    0x8A01
void        vxEnable(VXenum cap);
void        vxDisable(VXenum cap);
VXboolean   vxIsEnabled(VXenum cap);

/* ======== 1. capability queries (vxGetIntegerv / vxGetString) ======== */
#define VX_BLOCK_SIZE               0x8A10  /* 1 int: block edge in voxels, dictated by the machine */
#define VX_LUT_SIZE                 0x8A11  /* 1 int: classification LUT entries (>= 65536) */
#define VX_MAX_VOLUME_SIZE          0x8A12  /* 1 int: largest nx, ny or nz */
#define VX_MAX_VOLUME_VOXELS        0x8A13  /* 1 int (saturates at INT_MAX): largest nx*ny*nz */
#define VX_NUM_VOXEL_FORMATS        0x8A14  /* 1 int */
#define VX_VOXEL_FORMATS            0x8A15  /* VX_NUM_VOXEL_FORMATS ints */
#define VX_MAX_LIGHTS               0x0D31  /* 1 int: 8 */
#define VX_MAX_VIEWPORT_DIMS        0x0D3A  /* 2 ints */
#define VX_MAX_MODELVIEW_STACK_DEPTH  0x0D36
#define VX_MAX_PROJECTION_STACK_DEPTH 0x0D38
#define VX_VENDOR                   0x1F00  /* vxGetString */
#define VX_RENDERER                 0x1F01  /* the machine's name */
#define VX_VERSION                  0x1F02
const char *vxGetString(VXenum name);

/* ======== 2. volume data definition ======== */
/* Voxel formats. Intensity is 8 bits (1 byte), 12 bits (low 12 bits of a 16-bit
** word; the high 4 bits are ignored) or 16 bits (native-endian 16-bit word). The
** _INDEX8 formats add an 8-bit index (label) per voxel. Within a block, storage is
** planar: all intensities (x fastest, then y, then z), then, for _INDEX8, all
** indices in the same order. */
#define VX_INTENSITY8               0x8A20
#define VX_INTENSITY12              0x8A21
#define VX_INTENSITY16              0x8A22
#define VX_INTENSITY8_INDEX8        0x8A23
#define VX_INTENSITY12_INDEX8       0x8A24
#define VX_INTENSITY16_INDEX8       0x8A25
void vxVolumeSize(VXint nx, VXint ny, VXint nz);            /* default 0,0,0: no volume */
void vxVolumeSpacing(VXdouble sx, VXdouble sy, VXdouble sz); /* default 1,1,1; finite, > 0 */
void vxVolumeFormat(VXenum format);                          /* default VX_INTENSITY8 */

/* ======== 3. drawing a volume ========
** The volume is a list of blocks, nbx*nby*nbz of them with nb? = ceil(n?/B),
** B = VX_BLOCK_SIZE, block (bx,by,bz) at index bx + nbx*(by + nby*bz). Block b
** covers voxels [bx*B, min(bx*B+B, nx)) etc.: edge blocks are stored at their
** clipped size. Each block has an action. The library reads the blocks in place
** during the call and keeps no copy. sizes[b] is the stored length in bytes of
** block b: required (non-NULL) if any action is VX_RENDER_COMPRESSED; when given
** for an uncompressed block it must be at least the block's size. With sizes NULL
** nothing can check the lengths: each uncompressed block must hold its raw size
** (vxuBlockBytes), all of which may be read, and no byte past it is. */
#define VX_RENDER_UNCOMPRESSED      0x8A30
#define VX_RENDER_COMPRESSED        0x8A31
#define VX_SKIP                     0x8A32
void vxDrawVolume(VXsizei nblocks, const void *const *blocks, const VXenum *actions,
                  const VXsizei *sizes);

/* ======== 4. visibility testing ========
** One bit per voxel over the whole volume, voxel (i,j,k) at bit
** n = i + nx*(j + ny*k) = (mask[n>>3] >> (n&7)) & 1; 0 = masked (opacity 0).
** Read in place at each vxDrawVolume while VX_VISIBILITY_TEST is enabled; the
** pointer must stay valid until replaced (NULL: no mask, every voxel visible). */
void vxVisibilityMask(const VXubyte *mask);

/* ======== 5. gradients ======== */
#define VX_GRADIENT_MAGNITUDE_SCALE 0x8A40  /* default 1.0: |g| (per object-space unit, intensity in [0,1]) times this, clamped to [0,1], feeds classification */
#define VX_GRADIENT_EPSILON         0x8A41  /* default 1e-6: |g| <= eps gives a zero normal */
void vxGradientf(VXenum pname, VXdouble value);

/* ======== 6. classification ======== */
#define VX_INTENSITY                0x8A50  /* field: intensity */
#define VX_GRADIENT_MAGNITUDE       0x8A51  /* field: quantized gradient magnitude */
#define VX_INDEX                    0x8A52  /* field: index (label) */
/* LUT index = OR over fields of (quantized field value << shift), width bits each;
** shift + width <= log2(VX_LUT_SIZE). width 0 removes the field. Defaults:
** intensity 16 bits at shift 0, gradient magnitude and index 0 bits. */
void vxClassifyField(VXenum field, VXint width, VXint shift);
/* Replace entries [0, n) of the RGBA table (straight, not premultiplied, colour).
** type VX_FLOAT (values in [0,1], finite) or VX_UNSIGNED_BYTE (v/255). n <= VX_LUT_SIZE.
** Default: entry i = (v, v, v, v), v = i / (VX_LUT_SIZE - 1). */
void vxLookupTable(VXsizei n, VXenum type, const void *rgba);
#define VX_LUT_REFERENCE_DISTANCE   0x8A53  /* default 1.0: the sample distance the LUT's opacities are for */
void vxClassifyf(VXenum pname, VXdouble value);

/* ======== 7. lighting (OpenGL's model) ======== */
#define VX_AMBIENT                  0x1200
#define VX_DIFFUSE                  0x1201
#define VX_SPECULAR                 0x1202
#define VX_POSITION                 0x1203  /* transformed by the modelview matrix at the call */
#define VX_CONSTANT_ATTENUATION     0x1207
#define VX_LINEAR_ATTENUATION       0x1208
#define VX_QUADRATIC_ATTENUATION    0x1209
#define VX_EMISSION                 0x1600
#define VX_SHININESS                0x1601
#define VX_LIGHT_MODEL_LOCAL_VIEWER 0x0B51
#define VX_LIGHT_MODEL_TWO_SIDE     0x0B52
#define VX_LIGHT_MODEL_AMBIENT      0x0B53
void vxLightfv(VXenum light, VXenum pname, const VXfloat *params);
void vxLightf(VXenum light, VXenum pname, VXfloat param);
void vxLightModelfv(VXenum pname, const VXfloat *params);
void vxLightModeli(VXenum pname, VXint param);
/* Material specular, emission and shininess (ambient and diffuse come from the
** classified colour for volumes, and from the vertex colour for geometry). */
void vxMaterialfv(VXenum pname, const VXfloat *params);
void vxMaterialf(VXenum pname, VXfloat param);

/* ======== 8. projection (exactly OpenGL's) ========
** Voxel (i,j,k) sits at object-space point (i*sx, j*sy, k*sz). */
#define VX_MODELVIEW                0x1700
#define VX_PROJECTION               0x1701
void vxMatrixMode(VXenum mode);
void vxLoadIdentity(void);
void vxLoadMatrixd(const VXdouble *m);      /* column-major, as OpenGL */
void vxMultMatrixd(const VXdouble *m);
void vxPushMatrix(void);
void vxPopMatrix(void);
void vxTranslated(VXdouble x, VXdouble y, VXdouble z);
void vxRotated(VXdouble angle_deg, VXdouble x, VXdouble y, VXdouble z);
void vxScaled(VXdouble x, VXdouble y, VXdouble z);
void vxOrtho(VXdouble l, VXdouble r, VXdouble b, VXdouble t, VXdouble n, VXdouble f);
void vxFrustum(VXdouble l, VXdouble r, VXdouble b, VXdouble t, VXdouble n, VXdouble f);
/* The viewport's corner lies in [-VX_VIEWPORT_ORIGIN_RANGE, VX_VIEWPORT_ORIGIN_RANGE]
** on every machine (else VX_INVALID_VALUE); its size clamps to VX_MAX_VIEWPORT_DIMS. */
#define VX_VIEWPORT_ORIGIN_RANGE    32768
void vxViewport(VXint x, VXint y, VXsizei w, VXsizei h);
void vxDepthRange(VXdouble n, VXdouble f);

/* ======== 9. sampling ======== */
/* Distance between consecutive samples on a ray, in object-space units; default 1.0.
** vxDrawVolume raises VX_INVALID_VALUE when the volume's diagonal / d + 1 exceeds
** VX_MAX_SAMPLES_PER_RAY. */
#define VX_MAX_SAMPLES_PER_RAY      (1 << 20)
void vxSampleDistance(VXdouble d);

/* ======== 10. interpolation ======== */
#define VX_NEAREST                  0x2600
#define VX_TRILINEAR                0x8A60
void vxInterpolation(VXenum mode);          /* default VX_TRILINEAR */

/* ======== 11. ordering ======== */
#define VX_FRONT_TO_BACK            0x8A70
#define VX_BACK_TO_FRONT            0x8A71
void vxOrdering(VXenum order);              /* default VX_BACK_TO_FRONT */
/* Early ray termination (enabled by default): in front-to-back order with blending
** enabled, equation VX_FUNC_ADD and source factor VX_ONE_MINUS_DST_ALPHA
** (under-compositing), a ray's remaining samples are discarded once its pixel's destination
** alpha is >= the threshold. Default 1 - 1/255; 1.0 stops only rays already opaque,
** which later samples cannot change: the image is then exact. */
#define VX_TERMINATION_THRESHOLD    0x8A72
void vxOrderingf(VXenum pname, VXdouble value);

/* ======== 12. fragment operations (OpenGL's) ======== */
#define VX_NEVER                    0x0200
#define VX_LESS                     0x0201
#define VX_EQUAL                    0x0202
#define VX_LEQUAL                   0x0203
#define VX_GREATER                  0x0204
#define VX_NOTEQUAL                 0x0205
#define VX_GEQUAL                   0x0206
#define VX_ALWAYS                   0x0207
void vxDepthFunc(VXenum func);              /* default VX_LESS */
void vxDepthMask(VXboolean flag);           /* default VX_TRUE */
void vxAlphaFunc(VXenum func, VXdouble ref);/* default VX_ALWAYS, 0 */
#define VX_ZERO                     0
#define VX_ONE                      1
#define VX_SRC_COLOR                0x0300
#define VX_ONE_MINUS_SRC_COLOR      0x0301
#define VX_SRC_ALPHA                0x0302
#define VX_ONE_MINUS_SRC_ALPHA      0x0303
#define VX_DST_ALPHA                0x0304
#define VX_ONE_MINUS_DST_ALPHA      0x0305
#define VX_DST_COLOR                0x0306
#define VX_ONE_MINUS_DST_COLOR      0x0307
void vxBlendFunc(VXenum sfactor, VXenum dfactor);   /* default VX_ONE, VX_ZERO */
#define VX_FUNC_ADD                 0x8006
#define VX_MIN                      0x8007
#define VX_MAX                      0x8008
#define VX_FUNC_SUBTRACT            0x800A
#define VX_FUNC_REVERSE_SUBTRACT    0x800B
void vxBlendEquation(VXenum mode);          /* default VX_FUNC_ADD */
void vxColorMask(VXboolean r, VXboolean g, VXboolean b, VXboolean a);

/* ======== geometry and the frame buffer ======== */
#define VX_COLOR_BUFFER_BIT         0x00004000
#define VX_DEPTH_BUFFER_BIT         0x00000100
void vxClearColor(VXfloat r, VXfloat g, VXfloat b, VXfloat a);
void vxClearDepth(VXdouble d);
void vxClear(VXbitfield mask);
#define VX_TRIANGLES                0x0004
#define VX_TRIANGLE_STRIP           0x0005
#define VX_FLAT                     0x1D00
#define VX_SMOOTH                   0x1D01
void vxShadeModel(VXenum mode);             /* default VX_SMOOTH (Gouraud) */
/* count vertices; positions xyz (object space), normals xyz (may be NULL: (0,0,1)),
** colours rgba (may be NULL: (1,1,1,1)). Read during the call only. */
void vxDrawTriangles(VXenum mode, VXsizei count, const VXfloat *positions,
                     const VXfloat *normals, const VXfloat *colors);
#define VX_RGBA                     0x1908
#define VX_DEPTH_COMPONENT          0x1902
/* format VX_RGBA with VX_UNSIGNED_BYTE or VX_FLOAT; VX_DEPTH_COMPONENT with VX_FLOAT.
** Rows bottom to top, tightly packed. The rectangle must lie inside the drawable. */
void vxReadPixels(VXint x, VXint y, VXsizei w, VXsizei h, VXenum format, VXenum type, void *out);

/* ======== 13. attribute queries ======== */
#define VX_VOLUME_SIZE              0x8A80  /* 3 ints */
#define VX_VOLUME_SPACING           0x8A81  /* 3 doubles */
#define VX_VOLUME_FORMAT            0x8A82  /* 1 int */
#define VX_CLASSIFY_FIELD_INTENSITY 0x8A83  /* 2 ints: width, shift */
#define VX_CLASSIFY_FIELD_GRADIENT  0x8A84
#define VX_CLASSIFY_FIELD_INDEX     0x8A85
#define VX_SAMPLE_DISTANCE          0x8A86  /* 1 double */
#define VX_INTERPOLATION            0x8A87  /* 1 int */
#define VX_ORDERING                 0x8A88  /* 1 int */
#define VX_NUM_BLOCKS               0x8A89  /* 1 int: blocks of the defined volume */
#define VX_BLOCK_GRID               0x8A8A  /* 3 ints: nbx, nby, nbz */
#define VX_MATRIX_MODE              0x0BA0
#define VX_MODELVIEW_MATRIX         0x0BA6  /* 16 doubles */
#define VX_PROJECTION_MATRIX        0x0BA7  /* 16 doubles */
#define VX_MODELVIEW_STACK_DEPTH    0x0BA3
#define VX_PROJECTION_STACK_DEPTH   0x0BA4
#define VX_VIEWPORT                 0x0BA2  /* 4 ints */
#define VX_DEPTH_RANGE              0x0B70  /* 2 doubles */
#define VX_DEPTH_FUNC               0x0B74
#define VX_DEPTH_WRITEMASK          0x0B72
#define VX_ALPHA_TEST_FUNC          0x0BC1
#define VX_ALPHA_TEST_REF           0x0BC2
#define VX_BLEND_SRC                0x0BE1
#define VX_BLEND_DST                0x0BE0
#define VX_BLEND_EQUATION           0x8009
#define VX_COLOR_WRITEMASK          0x0C23  /* 4 booleans */
#define VX_COLOR_CLEAR_VALUE        0x0C22  /* 4 doubles */
#define VX_DEPTH_CLEAR_VALUE        0x0B73
#define VX_SHADE_MODEL              0x0B54
#define VX_DRAWABLE_SIZE            0x8A8B  /* 2 ints */
/* Any scalar or vector state; enums, ints and booleans convert as in OpenGL. */
void vxGetIntegerv(VXenum pname, VXint *params);
void vxGetDoublev(VXenum pname, VXdouble *params);
void vxGetBooleanv(VXenum pname, VXboolean *params);
void vxGetLightfv(VXenum light, VXenum pname, VXfloat *params);
void vxGetMaterialfv(VXenum pname, VXfloat *params);
/* Entries [0, n) of the LUT as float RGBA. */
void vxGetLookupTable(VXsizei n, VXfloat *rgba);

/* ======== 14. utilities (vxu, as glu; they return an error code, not sticky) ======== */
/* A set of blocks built by the utilities: one allocation, pointers into it. */
typedef struct VXUblocks {
    VXint    nx, ny, nz;        /* volume dimensions */
    VXint    block;             /* block edge */
    VXenum   format;
    VXsizei  count;             /* nbx*nby*nbz */
    VXint    nbx, nby, nbz;
    void   **blocks;            /* count pointers */
    VXsizei *sizes;             /* stored bytes of each block */
    VXenum  *actions;           /* each VX_RENDER_UNCOMPRESSED / _COMPRESSED / VX_SKIP */
    void    *storage;           /* owned */
} VXUblocks;
/* Bytes of one voxel plane element for a format (1 or 2), index plane aside: */
VXint  vxuVoxelBytes(VXenum format);
/* Stored (uncompressed) bytes of block b of a volume; 0 on bad arguments. */
size_t vxuBlockBytes(VXenum format, VXint nx, VXint ny, VXint nz, VXint block, VXsizei b);
/* Cut a linear volume (x fastest; intensity array, index array or NULL when the
** format has none) into blocks of edge `block`. */
VXenum vxuBuildBlocks(VXenum format, VXint nx, VXint ny, VXint nz, const void *intensity,
                      const VXubyte *index, VXint block, VXUblocks *out);
/* Re-block to another edge (decompressing compressed blocks; skipped blocks are copied). */
VXenum vxuConvertBlocks(const VXUblocks *in, VXint block, VXUblocks *out);
/* Compress every block (action becomes VX_RENDER_COMPRESSED) or decompress all. */
VXenum vxuCompressBlocks(VXUblocks *b);
VXenum vxuDecompressBlocks(VXUblocks *b);
void   vxuFreeBlocks(VXUblocks *b);
/* The block codec: runs of zero voxels plus literals, one voxel per decoder clock.
** Worst case output of compress is vxuCompressBound(raw_bytes). */
size_t vxuCompressBound(size_t raw_bytes);
VXenum vxuCompressBlock(VXenum format, VXsizei nvoxels, const void *raw, void *out,
                        size_t cap, size_t *out_bytes);
VXenum vxuDecompressBlock(VXenum format, VXsizei nvoxels, const void *in, size_t in_bytes,
                          void *raw_out, size_t raw_cap);
/* Set to VX_SKIP the action of every block whose voxels all classify (current
** context's classification, LUT and opacity correction) to opacity <= threshold;
** gradient magnitude enters with its own and its neighbours' values. Returns the
** number of blocks marked in *nskipped. */
VXenum vxuMarkEmptyBlocks(VXUblocks *b, VXdouble threshold, VXsizei *nskipped);
/* Load a raw file of nx*ny*nz voxels (format's intensity plane, then index plane)
** into a malloc'ed buffer; the file size must match exactly. */
VXenum vxuLoadRawVolume(const char *path, VXenum format, VXint nx, VXint ny, VXint nz,
                        void **out_data, size_t *out_bytes);
/* The reason of the last error raised on this thread, by a vxu call or by a vx
** call (e.g. "vxDrawVolume: block 3: compressed stream: truncated literal at byte 0"). */
const char *vxuErrorDetail(void);

/* ---- capture (traces) ---- */
/* Begin recording every API call of this process into a trace file (also started by
** the environment variable VX_TRACE=path at the first vxCreateContext); end it.
** Errors (not sticky): VX_INVALID_VALUE for a NULL or empty path; VX_INVALID_OPERATION
** when a capture is (begin) or is not (end) active or cannot start (no recorder in the
** program, a file that cannot be created); VX_OUT_OF_MEMORY; vxuErrorDetail() says why. */
VXenum vxBeginCapture(const char *path);
VXenum vxEndCapture(void);

/* ---- timing-only contexts and performance counters ----
** (docs/api.md, "Performance counters"; in the spirit of OpenGL's timer queries
** and AMD_performance_monitor.) A timed machine (every machine but "reference")
** simulates each frame and reports named figures for it: simulated time, voxels
** processed and skipped, voxels/s, samples, fragments, cache hits, misses and bytes,
** interrupts, bus bytes, utilization and saturated fraction, every chip's busy,
** stalled and idle fractions, and the bottleneck. A frame closes when its last
** work has finished on the machine; vxFinish closes every swapped frame.
** None of these calls is recorded in a trace (they read figures, not state); with
** no current context they do nothing and return 0, -1 or NULL. On the reference
** renderer they raise VX_INVALID_OPERATION ("no frames": it simulates no time).
**
** VX_TIMING_ONLY (vxIsEnabled): the context computes the timing and no image. It is
** chosen when the context is created, with the setting "run.image=false"; vxEnable
** and vxDisable of it raise VX_INVALID_OPERATION, and so does vxReadPixels on such a
** context, leaving the output untouched. */
#define VX_TIMING_ONLY              0x8AC0
#define VX_COUNTER_UINT64           0x8AC1  /* VXcounter.type: exact unsigned integer (value in u and d) */
#define VX_COUNTER_DOUBLE           0x8AC2  /* a real number (value in d) */
#define VX_COUNTER_STRING           0x8AC3  /* text (value in s), e.g. summary.bottleneck */
#define VX_LAST_FRAME               (-1)    /* frame argument: the most recent closed frame */

typedef struct VXcounter {
    const char        *name;        /* dotted, e.g. "summary.voxels_per_s", "chips.volchip0.busy_frac" */
    const char        *unit;        /* e.g. "voxels/s", "s", "B", "fraction", "count"; "" for text */
    const char        *description; /* one line */
    VXenum             type;        /* VX_COUNTER_UINT64, VX_COUNTER_DOUBLE or VX_COUNTER_STRING */
    unsigned long long u;           /* VX_COUNTER_UINT64 */
    VXdouble           d;           /* every numeric type */
    const char        *s;           /* VX_COUNTER_STRING */
} VXcounter;

/* Frames closed so far on the current context (0, 1, ...). */
VXint       vxGetFrameCount(void);
/* The counters of closed frame `frame` (0-based, or VX_LAST_FRAME): how many, one by
** index (0 .. count-1, in the report's order), or one by name. A machine keeps its
** most recent frames only (the board: run.frame_history, 64): an older frame is
** VX_INVALID_VALUE; read every frame in the callback to see them all. Strings stay
** valid while the frame is kept. A frame not closed, an index outside the range, a NULL
** out or an unknown name: VX_INVALID_VALUE, and -1 / VX_FALSE. */
VXint       vxGetCounterCount(VXint frame);
VXboolean   vxGetCounter(VXint frame, VXint index, VXcounter *out);
VXboolean   vxGetCounterByName(VXint frame, const char *name, VXcounter *out);
/* Called as each frame of the current context closes (often after its vxSwapBuffers
** returned, since the machine pipelines frames; at the latest in vxFinish), on the
** thread that made the call. fn NULL: none. The callback may read counters; it must
** not draw. */
typedef void (*VXframeproc)(void *user, VXint frame);
void        vxFrameCallback(VXframeproc fn, void *user);
/* The effective configuration of the current context's machine as JSON,
** {"section": {"key": value, ...}, ...} in base units (docs/config.md), or NULL
** with VX_INVALID_OPERATION for a machine without one. Valid until the next call. */
const char *vxGetConfiguration(void);

#ifdef __cplusplus
}
#endif
#endif
