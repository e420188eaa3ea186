/*
** chips/volchip_datapath.h -- functional, bit-true fixed-point model of the volume
** chip's datapath (docs/datapath.md). It computes the image of a vxDrawVolume
** into the rasterizers' frame buffer (chips/raster_fb.h) in the order the API
** fixes (per pixel, fragments in sample order), so the image is bit-identical
** whatever the chip count, the timing, or the number of host threads used.
**
** Work is done in block units, as the chip does: for each block, Q (classified,
** shaded, associated RGBA) of the block and its 1-voxel high-side halo is
** computed into a block-local buffer, then the samples of every ray inside the
** block are interpolated and sent as fragments. Memory is bounded by the blocks
** in flight (never a classified copy of the volume). The same traversal yields
** the per-block work counts the timing model needs; dp_count_work derives the
** identical counts without computing colours.
*/
#ifndef CHIPS_VOLCHIP_DATAPATH_H
#define CHIPS_VOLCHIP_DATAPATH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "api/vx_state.h"
#include "chips/raster_fb.h"
#include "sim/config.h"

/* The [precision] section: widths of the datapath's fixed-point numbers. Each
** key's doc line gives its meaning and source; docs/datapath.md the roundings. */
typedef struct dp_precision {
    uint64_t voxel_bits;        /* intensity bits used (top bits of the data; <= data bits) */
    uint64_t gradient_bits;     /* signed bits of each central-difference component */
    uint64_t normal_bits;       /* signed bits of each eye-space unit normal / light vector component */
    uint64_t lut_bits;          /* classification LUT entry bits per channel (colour, corrected alpha) */
    uint64_t light_bits;        /* lighting coefficient fraction bits (diffuse, specular, intensities) */
    uint64_t weight_bits;       /* trilinear interpolation weight fraction bits */
    uint64_t color_bits;        /* sample / accumulator / frame-buffer colour bits per channel */
    uint64_t z_bits;            /* depth buffer bits */
    uint64_t subpixel_bits;     /* rasterizer vertex sub-pixel fraction bits */
    uint64_t alpha_scale_bits;  /* most extra fraction bits of corrected alpha and Q at small sample
                                   distances (a per-draw exponent; docs/datapath.md) */
} dp_precision;

extern const cfg_section dp_precision_section;

void dp_precision_default(dp_precision *p);
/* Ranges (the section's) and relations; false with a message naming the key. */
bool dp_precision_check(const dp_precision *p, char *err, size_t errlen);
/* A frame buffer at this precision (color_bits, z_bits, subpixel_bits). */
raster_fb *dp_fb_create(const dp_precision *p, int w, int h, char *err, size_t errlen);

/* The two fragment paths of the board (volchip.fragment_path). */
typedef enum {
    DP_PATH_RASTERIZER = 0,     /* every sample is a fragment, blended in the frame buffer */
    DP_PATH_ACCUMULATION = 1    /* composited per ray beside the volume chip, one fragment per pixel */
} dp_fragment_path;

/* The most host threads a draw can use (dp_options.threads, run.threads). */
#define DP_THREADS_MAX 16

typedef struct dp_options {
    dp_fragment_path      path;
    int                   threads;          /* host threads: 0 = default (2), else 1..DP_THREADS_MAX;
                                               results never depend on it */
    const rfb_interleave *interleave;       /* rasterizer chips for the counts; NULL = one chip */
    bool                  generic_fragments;/* test hook: no specialised fragment paths */
    bool                  reverse_order;    /* test hook: visit blocks against the view, so every
                                               ray takes the out-of-order path (same image) */
    bool                  exact_exits;      /* test hook: the counting walk evaluates every block
                                               exit instead of proving it from its estimate
                                               (same counts) */
    bool                  wide_exit_margins;/* test hook: exit proofs need the estimate's fraction
                                               0.3 from an integer, so most exits are evaluated
                                               (same counts) */
    bool                  generic_kernels;  /* test hook: generic_fragments, and the inner loops'
                                               shortcuts off (u by division, the general lighting
                                               unit, Q by division): their most general
                                               specialisation (same image) */
} dp_options;

/* Per-block work, indexed by block number (blocks[b].block == b). Counts are a
** pure function of the state's geometry (never of colours): dp_count_work gives
** the same numbers. */
typedef struct dp_block_work {
    int       block;
    uint64_t  voxels;           /* voxels of the block processed (0 for VX_SKIP) */
    uint64_t  samples;          /* samples whose cell (trilinear) or voxel (nearest) is in the block */
    uint32_t *frags_per_chip;   /* fragments sent to each rasterizer chip: every sample on the
                                   rasterizer path; on the accumulation path one per pixel, counted
                                   at the block holding the ray's last sample in ordering */
} dp_block_work;

typedef struct dp_work {
    int            nblocks, nchips;
    dp_block_work *blocks;
    uint32_t      *frag_storage;    /* nblocks * nchips */
    uint64_t       voxels, samples, fragments;
    uint64_t       rays;            /* pixels whose ray has at least one sample */
    /* functional diagnostics (0 from dp_count_work) */
    uint64_t       classified_blocks;   /* Q computations (>= blocks with live samples) */
    uint64_t       fallback_rays;       /* rays finished out of block order (see datapath.md) */
    uint64_t       terminated_rays;     /* rays stopped by early ray termination */
    int            segment_spec;        /* the sample loop that ran (dp_segment_spec_name), -1:
                                           none (no segment sampled, or dp_count_work) */
    int            classify_spec;       /* the classification row loop that ran
                                           (dp_classify_spec_name), -1: none */
    int            alpha_exponent;      /* the draw's alpha exponent e (docs/datapath.md,
                                           "Small sample distances"), 0 when none */
    int            alpha_exponent_wanted; /* what the sample distance asked for: larger than
                                           alpha_exponent when a LUT entry near opacity 1 cut
                                           it short, and the small-distance bound is lost */
    /* diagnostics of dp_count_work (0 from dp_render_volume) */
    uint64_t       ortho_rays;          /* rays of an orthographic view counted from the frame's
                                           direction, without their exact set-up */
    uint64_t       ortho_refetched;     /* of those, rays whose exact set-up a failed proof of a
                                           block exit fetched */
} dp_work;

/* Zero-initialise a dp_work before first use; the calls (re)size it. */
void dp_work_free(dp_work *w);

/* Draw a volume into fb (sized as the state's drawable) at precision p; opt may be
** NULL (defaults), work may be NULL. Errors leave fb unchanged: VX_INVALID_OPERATION
** for bad state, block list or a compressed block that does not decode, with the
** block and reason in err; VX_INVALID_VALUE for bad precision or options;
** VX_OUT_OF_MEMORY. */
VXenum dp_render_volume(raster_fb *fb, const vx_state *s, const vx_block_list *bl,
                        const dp_precision *p, const dp_options *opt, dp_work *work,
                        char *err, size_t errlen);
/* The same counts without computing colours or reading voxel data (timing-only
** mode). Validates the state and the block list's structure only. Both calls
** return VX_INVALID_VALUE, naming the block, when one block's fragments for
** one chip exceed the 2^32 - 1 its count holds (dp_render_volume has drawn the
** image then). */
VXenum dp_count_work(const vx_state *s, const vx_block_list *bl, const dp_options *opt,
                     dp_work *work, char *err, size_t errlen);
/* The same in two halves, so the caller can work while the second host thread
** counts: dp_count_begin validates (errors as dp_count_work's; *job is NULL
** then) and starts the worker; dp_count_end counts alongside it until done,
** fills work (NULL: discard) and frees the job. s and bl must stay unchanged
** in between. */
typedef struct dp_count_job dp_count_job;
VXenum dp_count_begin(const vx_state *s, const vx_block_list *bl, const dp_options *opt,
                      dp_count_job **job, char *err, size_t errlen);
VXenum dp_count_end(dp_count_job *job, dp_work *work, char *err, size_t errlen);
/* The block fidelity's counts (run.fidelity=block; chips/volchip_estimate.c):
** the same record, each block's samples and fragments estimated in closed form
** from its footprint and the sampling geometry instead of walking rays. Not
** equal to dp_count_work's; docs/fidelity.md gives the model and its measured
** error. Errors as dp_count_work's. */
VXenum dp_estimate_work(const vx_state *s, const vx_block_list *bl, const dp_options *opt,
                        dp_work *work, char *err, size_t errlen);

/* ---- exposed pieces, for tests ---- */
/* Exact trilinear lerp of the model: (a*(2^W - w) + b*w + 2^(W-1)) >> W. */
uint32_t dp_lerp(uint32_t a, uint32_t b, uint32_t w, int weight_bits);
/* floor(x / (2^F - 1) + 1/2) by shifts, exact for x <= (2^F - 1)^2. */
uint64_t dp_rdiv_pow2m1(uint64_t x, int F);
/* The specialised loops, generated from one list each: how many there are and
** each one's name (i out of range: NULL); dp_work says which one a draw ran. */
int         dp_segment_spec_count(void);
const char *dp_segment_spec_name(int i);
int         dp_classify_spec_count(void);
const char *dp_classify_spec_name(int i);

#endif
