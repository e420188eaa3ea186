/*
** chips/raster_fb.h -- functional, bit-true model of the rasterizers' frame
** buffer (docs/datapath.md, "Frame buffer"). Timing lives elsewhere
** (chips/rasterizer.c); this is what the image is made of.
**
** Colour is RGBA at a configurable precision F (color_bits, 4..16): the integer
** v stands for v / (2^F - 1), so 2^F-1 is 1.0 exactly ("0xff is 1.0"). Depth is
** an unsigned integer of z_bits (8..32), z / (2^z_bits - 1). Every product of
** two fractions is a correctly rounded division by 2^F - 1; results saturate,
** never wrap.
**
** Fragment operations are OpenGL 1.x's (docs/pipeline.md step 9): alpha test,
** depth test, blending as a read-modify-write with every blend function and
** equation, colour and depth masks. The hardware triangle path (lighting in
** float as the lighting chips, clipping, fixed-point setup with sub-pixel edge
** functions and the top-left rule, Gouraud colour and z) feeds the same
** fragment operations.
*/
#ifndef CHIPS_RASTER_FB_H
#define CHIPS_RASTER_FB_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "api/vx_state.h"

#define RFB_MAX_DIM         4096
#define RFB_MIN_COLOR_BITS  4
#define RFB_MAX_COLOR_BITS  16
#define RFB_MIN_Z_BITS      8
#define RFB_MAX_Z_BITS      32
#define RFB_MIN_SUBPIXEL    1       /* a pixel centre (x + 1/2) must be on the grid */
#define RFB_MAX_SUBPIXEL    16      /* edge functions stay inside int64 (see raster_fb.c) */

/* Plain data: row y = 0 is the bottom row; pixel (x,y) is rgba[4*(y*w + x) + c]
** and depth[y*w + x]. */
typedef struct raster_fb {
    int       w, h;
    int       color_bits, z_bits, subpixel_bits;
    uint32_t  cmax;                 /* 2^color_bits - 1: 1.0 */
    uint32_t  zmax;                 /* 2^z_bits - 1: depth 1.0 */
    uint16_t *rgba;
    uint32_t *depth;
} raster_fb;

/* Screen-space interleave of the rasterizer chips, for fragment counts:
** chip_of(ctx, x, y) in [0, nchips). chip_of NULL: every pixel on chip 0. */
typedef struct rfb_interleave {
    int   nchips;
    int (*chip_of)(const void *ctx, int x, int y);
    const void *ctx;
} rfb_interleave;

/* Colour (0,0,0,0), depth 1.0 (zmax). NULL with a reason in err on bad sizes
** (1..RFB_MAX_DIM), bad precisions or out of memory. */
raster_fb *rfb_create(int w, int h, int color_bits, int z_bits, int subpixel_bits,
                      char *err, size_t errlen);
void       rfb_destroy(raster_fb *fb);
/* Copy of colour and depth; sizes and precisions must match (false otherwise). */
bool       rfb_copy(raster_fb *dst, const raster_fb *src);

/* ---- conversions (all exact integer rounding, documented in datapath.md) ---- */
/* round(clamp(c,0,1) * cmax) */
uint32_t rfb_color_from_double(const raster_fb *fb, double c);
/* round(clamp(z,0,1) * zmax) */
uint32_t rfb_depth_from_double(const raster_fb *fb, double z);
/* The ubyte read-back of a colour value: round(v * 255 / cmax), never a tie. */
uint8_t  rfb_to_ubyte(const raster_fb *fb, uint32_t v);
/* floor(x / m + 1/2) for x >= 0 and odd m >= 1: the rounded division used everywhere. */
uint64_t rfb_rdiv(uint64_t x, uint64_t m);

/* glClear: the whole drawable through the colour and depth write masks.
** VX_INVALID_VALUE (message in err) for unknown mask bits. */
VXenum rfb_clear(raster_fb *fb, const vx_state *s, VXbitfield mask, char *err, size_t errlen);
/* Read-back as the API defines it (rectangle inside the buffer, checked by the
** caller): VX_RGBA + VX_UNSIGNED_BYTE or VX_FLOAT, or VX_DEPTH_COMPONENT + VX_FLOAT.
** Rows bottom to top, tightly packed. */
void rfb_read_pixels(const raster_fb *fb, int x, int y, int w, int h, VXenum format,
                     VXenum type, void *out);

/* ---- fragment operations, compiled once per draw from the state ---- */
typedef struct rfb_ops {
    uint32_t cmax;
    /* b. alpha test: pass iff (a_lo <= a < a_hi) == a_inside; off: always */
    bool     alpha_test, a_inside;
    uint32_t a_lo, a_hi;
    /* c. depth test and write */
    bool     depth_test, depth_write;
    VXenum   depth_func;
    /* d. blending */
    bool     blend;
    VXenum   src, dst, eq;
    /* e. colour write mask */
    bool     mask[4];
    /* a. early ray termination (volumes only): dst alpha >= term_q drops the
    ** fragment and the rest of its ray; term_q > cmax: never. */
    bool     terminate;
    uint32_t term_q;
    /* A fragment (0,0,0,0) provably leaves colour and depth unchanged, so a
    ** datapath may drop it (a pure speed-up, never visible). */
    bool     zero_noop;
} rfb_ops;

void rfb_ops_init(rfb_ops *o, const raster_fb *fb, const vx_state *s);
bool rfb_alpha_pass(const rfb_ops *o, uint32_t a);
bool rfb_depth_pass(VXenum func, uint32_t z, uint32_t zdst);
/* Blending of source s (each <= cmax) with destination d into out (step 9d). */
void rfb_blend(const rfb_ops *o, const uint32_t s[4], const uint16_t d[4], uint32_t out[4]);
/* Steps 9b-9e for one fragment at (x,y) (outside the buffer: ignored). Colour
** channels above cmax are clamped. */
void rfb_fragment(raster_fb *fb, const rfb_ops *o, int x, int y, const uint32_t c[4], uint32_t z);

/* ---- the triangle path (vxDrawTriangles) ----
** Vertices are transformed in float64 (positions bit-identical to the
** reference's), lit in float32 (the lighting chips are float units), clipped
** (Sutherland-Hodgman in clip space), divided, mapped by the viewport, then
** converted by the concentrator to fixed point: x,y with subpixel_bits
** fraction bits, z and colours with 8 guard bits. Coverage by exact integer
** edge functions with the top-left rule; colour and z interpolated from the
** fixed-point vertex values (barycentric). */
typedef struct rfb_tri_stats {
    uint64_t triangles;             /* assembled from the batch */
    uint64_t rasterized;            /* sub-triangles after clipping and fan split */
    uint64_t fragments;             /* covered pixel centres inside the drawable */
} rfb_tri_stats;

/* frags_per_chip (il->nchips counters, may be NULL) and st (may be NULL) are
** added to, not cleared. Errors (nothing drawn): unknown mode (VX_INVALID_ENUM),
** negative count or missing positions, or a viewport too wide for the sub-pixel
** precision (VX_INVALID_VALUE). */
VXenum rfb_draw_triangles(raster_fb *fb, const vx_state *s, const vx_tri_batch *t,
                          const rfb_interleave *il, uint32_t *frags_per_chip,
                          rfb_tri_stats *st, char *err, size_t errlen);

/* The lighting chips' per-vertex lighting, float32 throughout: OpenGL's model of
** docs/pipeline.md step 4 at eye position pe with eye-space normal n (normalised
** here; zero: ambient and emission only) and material ambient/diffuse. Clamped. */
void rfb_light_vertex(const vx_state *s, const double pe[4], const float n[3],
                      const float amb[3], const float dif[3], float out[3]);

#endif
