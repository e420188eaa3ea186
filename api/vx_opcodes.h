/*
** api/vx_opcodes.h -- the one list of the opcodes a trace recorder is told
** about (api/vx_capture_hooks.h). Every table that knows opcodes is generated
** from it: the vx_opcode enum, the names, the replay's argument kinds, whether
** a call is recorded or draws, and the dump's layout (traces/trace_opcodes.c).
**
** Adding an opcode: append one X(...) line with the next number (numbers are
** stable: never reuse or renumber one, a trace stores them), then write its
** recorder call (api/voxelator.c) and its replay case (traces/replay.c); a dump
** layout of NULL also needs a case in sim/cmd/vxtrace.c's print_call.
**
** X(enum, number, function, recorded, kinds, draws, dump), where
**   recorded  1 if the API reports the call (0: it neither reads nor changes a
**             context, or it drives the recorder itself);
**   kinds     the replay's check of integer slot k, one letter per slot:
**             e enum/bitfield (u32), i int (i32), b VXboolean, f flag 0/1,
**             c value count 0..4, g value count 0..16, u id >= 0, - anything;
**             slots past the string are not checked;
**   draws     1 for the calls that draw or end a frame (left out when state is
**             carried over to a later first frame);
**   dump      how `vxtrace dump` prints the arguments, one letter per argument
**             taken from the next integer or double slot: i integer, e enum,
**             F blend factor, d double; "=" ends the arguments, the next letter
**             is the result; NULL: the call has its own printer.
** The comment above each entry says which slot holds what (unused slots are 0)
** and which application memory travels as blobs, in order.
*/
#ifndef VX_OPCODES_H
#define VX_OPCODES_H

#define VX_OPCODE_LIST(X)                                                                           \
    /* i0 width, i1 height, i2 machine!=NULL, i3 settings count, i4 result context id (0:           \
       failed); blobs: machine string with its NUL (empty if NULL), settings strings each with      \
       its NUL, concatenated (empty if NULL) */                                                     \
    X(VX_OP_CREATE_CONTEXT,       1,  "vxCreateContext",     1, "iifuu",    0, NULL)                \
    /* not recorded */                                                                              \
    X(VX_OP_CREATE_ERROR,         2,  "vxCreateError",       0, "",         0, NULL)                \
    /* i0 id of the context (0: NULL), i1 1 if not a live context */                                \
    X(VX_OP_DESTROY_CONTEXT,      3,  "vxDestroyContext",    1, "uf",       0, NULL)                \
    /* i0 id (0: NULL), i1 1 if not a live context */                                               \
    X(VX_OP_MAKE_CURRENT,         4,  "vxMakeCurrent",       1, "uf",       0, NULL)                \
    /* not recorded */                                                                              \
    X(VX_OP_GET_CURRENT_CONTEXT,  5,  "vxGetCurrentContext", 0, "",         0, NULL)                \
    /* i0 the error returned */                                                                     \
    X(VX_OP_GET_ERROR,            6,  "vxGetError",          1, "e",        0, NULL)                \
    /* not recorded */                                                                              \
    X(VX_OP_ERROR_STRING,         7,  "vxErrorString",       0, "",         0, NULL)                \
    /* ends a frame (then sink->frame) */                                                           \
    X(VX_OP_SWAP_BUFFERS,         8,  "vxSwapBuffers",       1, "",         1, "")                  \
    X(VX_OP_FINISH,               9,  "vxFinish",            1, "",         1, "")                  \
    /* i0 cap */                                                                                    \
    X(VX_OP_ENABLE,               10, "vxEnable",            1, "e",        0, "e")                 \
    /* i0 cap */                                                                                    \
    X(VX_OP_DISABLE,              11, "vxDisable",           1, "e",        0, "e")                 \
    /* i0 cap, i1 result */                                                                         \
    X(VX_OP_IS_ENABLED,           12, "vxIsEnabled",         1, "ef",       0, "e=i")               \
    /* i0 name, i1 result!=NULL; blob: the string with its NUL */                                   \
    X(VX_OP_GET_STRING,           13, "vxGetString",         1, "ef",       0, NULL)                \
    /* i0 nx, i1 ny, i2 nz */                                                                       \
    X(VX_OP_VOLUME_SIZE,          14, "vxVolumeSize",        1, "iii",      0, "iii")               \
    /* d0 sx, d1 sy, d2 sz */                                                                       \
    X(VX_OP_VOLUME_SPACING,       15, "vxVolumeSpacing",     1, "",         0, "ddd")               \
    /* i0 format */                                                                                 \
    X(VX_OP_VOLUME_FORMAT,        16, "vxVolumeFormat",      1, "e",        0, "e")                 \
    /* i0 nblocks, i1 blocks!=NULL, i2 actions!=NULL, i3 sizes!=NULL, i4 1 if the arrays were       \
       recorded (nblocks equals the defined volume's block count and both arrays are non-NULL),     \
       i5 1 if the mask was recorded; blobs (only when i4): actions (nblocks VXenum), sizes         \
       (nblocks VXsizei, empty if NULL), mask (ceil(nx*ny*nz/8) bytes when VX_VISIBILITY_TEST       \
       is on and a mask is set, else empty), then one blob per block: uncompressed: its raw         \
       bytes (fewer if sizes[b] says so), compressed: sizes[b] bytes, skipped or NULL: empty */     \
    X(VX_OP_DRAW_VOLUME,          17, "vxDrawVolume",        1, "ifffff",   1, NULL)                \
    /* i0 mask!=NULL (the bytes travel with each draw) */                                           \
    X(VX_OP_VISIBILITY_MASK,      18, "vxVisibilityMask",    1, "f",        0, NULL)                \
    /* i0 pname, d0 value */                                                                        \
    X(VX_OP_GRADIENTF,            19, "vxGradientf",         1, "e",        0, "ed")                \
    /* i0 field, i1 width, i2 shift */                                                              \
    X(VX_OP_CLASSIFY_FIELD,       20, "vxClassifyField",     1, "eii",      0, "eii")               \
    /* i0 n, i1 type, i2 rgba!=NULL, i3 1 if recorded; blob: 4n floats or 4n bytes (when 0 <= n     \
       <= lut size, type valid) */                                                                  \
    X(VX_OP_LOOKUP_TABLE,         21, "vxLookupTable",       1, "ieff",     0, NULL)                \
    /* i0 pname, d0 value */                                                                        \
    X(VX_OP_CLASSIFYF,            22, "vxClassifyf",         1, "e",        0, "ed")                \
    /* i0 light, i1 pname, i2 params!=NULL, i3 values recorded (4, 1, or 0 for an unknown           \
       pname); d0..d3 */                                                                            \
    X(VX_OP_LIGHTFV,              23, "vxLightfv",           1, "eefc",     0, NULL)                \
    /* i0 light, i1 pname, d0 param */                                                              \
    X(VX_OP_LIGHTF,               24, "vxLightf",            1, "ee",       0, "eed")               \
    /* i0 pname, i1 params!=NULL, i2 values recorded; d0..d3 */                                     \
    X(VX_OP_LIGHT_MODELFV,        25, "vxLightModelfv",      1, "efc",      0, NULL)                \
    /* i0 pname, i1 param */                                                                        \
    X(VX_OP_LIGHT_MODELI,         26, "vxLightModeli",       1, "ei",       0, "ei")                \
    /* i0 pname, i1 params!=NULL, i2 values recorded; d0..d3 */                                     \
    X(VX_OP_MATERIALFV,           27, "vxMaterialfv",        1, "efc",      0, NULL)                \
    /* i0 pname, d0 param */                                                                        \
    X(VX_OP_MATERIALF,            28, "vxMaterialf",         1, "e",        0, "ed")                \
    /* i0 mode */                                                                                   \
    X(VX_OP_MATRIX_MODE,          29, "vxMatrixMode",        1, "e",        0, "e")                 \
    X(VX_OP_LOAD_IDENTITY,        30, "vxLoadIdentity",      1, "",         0, "")                  \
    /* i0 m!=NULL; d0..d15 m */                                                                     \
    X(VX_OP_LOAD_MATRIXD,         31, "vxLoadMatrixd",       1, "f",        0, NULL)                \
    /* i0 m!=NULL; d0..d15 m */                                                                     \
    X(VX_OP_MULT_MATRIXD,         32, "vxMultMatrixd",       1, "f",        0, NULL)                \
    X(VX_OP_PUSH_MATRIX,          33, "vxPushMatrix",        1, "",         0, "")                  \
    X(VX_OP_POP_MATRIX,           34, "vxPopMatrix",         1, "",         0, "")                  \
    /* d0 x, d1 y, d2 z */                                                                          \
    X(VX_OP_TRANSLATED,           35, "vxTranslated",        1, "",         0, "ddd")               \
    /* d0 angle, d1 x, d2 y, d3 z */                                                                \
    X(VX_OP_ROTATED,              36, "vxRotated",           1, "",         0, "dddd")              \
    /* d0 x, d1 y, d2 z */                                                                          \
    X(VX_OP_SCALED,               37, "vxScaled",            1, "",         0, "ddd")               \
    /* d0 l, d1 r, d2 b, d3 t, d4 n, d5 f */                                                        \
    X(VX_OP_ORTHO,                38, "vxOrtho",             1, "",         0, "dddddd")            \
    /* d0 l, d1 r, d2 b, d3 t, d4 n, d5 f */                                                        \
    X(VX_OP_FRUSTUM,              39, "vxFrustum",           1, "",         0, "dddddd")            \
    /* i0 x, i1 y, i2 w, i3 h */                                                                    \
    X(VX_OP_VIEWPORT,             40, "vxViewport",          1, "iiii",     0, "iiii")              \
    /* d0 n, d1 f */                                                                                \
    X(VX_OP_DEPTH_RANGE,          41, "vxDepthRange",        1, "",         0, "dd")                \
    /* d0 d */                                                                                      \
    X(VX_OP_SAMPLE_DISTANCE,      42, "vxSampleDistance",    1, "",         0, "d")                 \
    /* i0 mode */                                                                                   \
    X(VX_OP_INTERPOLATION,        43, "vxInterpolation",     1, "e",        0, "e")                 \
    /* i0 order */                                                                                  \
    X(VX_OP_ORDERING,             44, "vxOrdering",          1, "e",        0, "e")                 \
    /* i0 pname, d0 value */                                                                        \
    X(VX_OP_ORDERINGF,            45, "vxOrderingf",         1, "e",        0, "ed")                \
    /* i0 func */                                                                                   \
    X(VX_OP_DEPTH_FUNC,           46, "vxDepthFunc",         1, "e",        0, "e")                 \
    /* i0 flag */                                                                                   \
    X(VX_OP_DEPTH_MASK,           47, "vxDepthMask",         1, "b",        0, "i")                 \
    /* i0 func, d0 ref */                                                                           \
    X(VX_OP_ALPHA_FUNC,           48, "vxAlphaFunc",         1, "e",        0, "ed")                \
    /* i0 sfactor, i1 dfactor */                                                                    \
    X(VX_OP_BLEND_FUNC,           49, "vxBlendFunc",         1, "ee",       0, "FF")                \
    /* i0 mode */                                                                                   \
    X(VX_OP_BLEND_EQUATION,       50, "vxBlendEquation",     1, "e",        0, "e")                 \
    /* i0 r, i1 g, i2 b, i3 a */                                                                    \
    X(VX_OP_COLOR_MASK,           51, "vxColorMask",         1, "bbbb",     0, "iiii")              \
    /* d0 r, d1 g, d2 b, d3 a */                                                                    \
    X(VX_OP_CLEAR_COLOR,          52, "vxClearColor",        1, "",         0, "dddd")              \
    /* d0 d */                                                                                      \
    X(VX_OP_CLEAR_DEPTH,          53, "vxClearDepth",        1, "",         0, "d")                 \
    /* i0 mask */                                                                                   \
    X(VX_OP_CLEAR,                54, "vxClear",             1, "e",        1, NULL)                \
    /* i0 mode */                                                                                   \
    X(VX_OP_SHADE_MODEL,          55, "vxShadeModel",        1, "e",        0, "e")                 \
    /* i0 mode, i1 count, i2 positions!=NULL, i3 normals!=NULL, i4 colors!=NULL; blobs (count >     \
       0): positions (3 count floats), normals (3 count or empty), colours (4 count or empty) */    \
    X(VX_OP_DRAW_TRIANGLES,       56, "vxDrawTriangles",     1, "eifff",    1, NULL)                \
    /* i0 x, i1 y, i2 w, i3 h, i4 format, i5 type, i6 out!=NULL, i7 1 if the pixels were read;      \
       blob: the pixels returned */                                                                 \
    X(VX_OP_READ_PIXELS,          57, "vxReadPixels",        1, "iiiieeff", 1, NULL)                \
    /* i0 pname, i1 params!=NULL, i2 values returned (0: error); d0.. the values returned */        \
    X(VX_OP_GET_INTEGERV,         58, "vxGetIntegerv",       1, "efg",      0, NULL)                \
    /* as VX_OP_GET_INTEGERV */                                                                     \
    X(VX_OP_GET_DOUBLEV,          59, "vxGetDoublev",        1, "efg",      0, NULL)                \
    /* as VX_OP_GET_INTEGERV */                                                                     \
    X(VX_OP_GET_BOOLEANV,         60, "vxGetBooleanv",       1, "efg",      0, NULL)                \
    /* i0 light, i1 pname, i2 params!=NULL, i3 values returned; d0..d3 */                           \
    X(VX_OP_GET_LIGHTFV,          61, "vxGetLightfv",        1, "eefc",     0, NULL)                \
    /* i0 pname, i1 params!=NULL, i2 values returned; d0..d3 */                                     \
    X(VX_OP_GET_MATERIALFV,       62, "vxGetMaterialfv",     1, "efc",      0, NULL)                \
    /* i0 n, i1 rgba!=NULL, i2 1 if returned; blob: 4n floats */                                    \
    X(VX_OP_GET_LOOKUP_TABLE,     63, "vxGetLookupTable",    1, "iff",      0, NULL)                \
    /* not recorded */                                                                              \
    X(VX_OP_BEGIN_CAPTURE,        64, "vxBeginCapture",      0, "",         0, NULL)                \
    /* not recorded */                                                                              \
    X(VX_OP_END_CAPTURE,          65, "vxEndCapture",        0, "",         0, NULL)

#endif
