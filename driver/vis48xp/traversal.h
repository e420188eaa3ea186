/*
** driver/vis48xp/traversal.h -- the order in which the host driver sends a volume's blocks,
** and the layout it sends them in: front to back by view (reversed for
** VX_BACK_TO_FRONT, so the fragments of a pixel reach the blender in the order
** the application asked for).
**
** Blocks are visited in nested loops over monotone per-axis ranks. Orthographic:
** each axis runs in the sign of the object-space view direction. Perspective:
** each axis runs from the eye outward (blocks sorted by their distance to the eye
** along that axis). Any lexicographic order of monotone functions of the three
** ranks is a valid visibility order; the nesting only changes which blocks the
** texture cache must hold at once, which is why the order is a policy:
**   view  -- three loops, slowest = the most view-parallel axis (then the next);
**   cache -- three loops, slowest = the axis with the most blocks (thinnest slab);
**   tile  -- the volume cut into tiles (along one axis, or two for huge volumes)
**            narrow enough that a tile's three-slab working set fits the cache;
**            tile by tile, three loops inside each. A block's neighbours in
**            another tile are not fetched: the block carries their voxels that
**            its datapath reads (its apron, below) in its own DMA;
**   auto  -- the one of the three that moves the fewest bytes per frame,
**            estimated by running the order through an LRU cache of the board's
**            capacity (ties: view, then cache, then tile).
**
** The apron. For a block the datapath reads the voxels [lo - apron_lo, lo + dim +
** apron_hi) on every axis, clipped to the volume (the gather of Q of the block and
** its high-side interpolation halo, plus one voxel each side for the central
** differences: apron_lo = 1, apron_hi = 2 trilinear / 1 nearest; docs/datapath.md).
** Of those, the ones inside a neighbour in another tile are the apron: copies sent
** with the block (its DMA grows by them), so the volume chip reads exactly the
** voxels it would have read from the neighbour and the image is unchanged.
*/
#ifndef DRV_TRAVERSAL_H
#define DRV_TRAVERSAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "api/vx_blocks.h"
#include "api/vx_state.h"

typedef enum { DRV_TRAV_AUTO = 0, DRV_TRAV_VIEW = 1, DRV_TRAV_CACHE = 2, DRV_TRAV_TILE = 3 } drv_trav_policy;
#define DRV_TRAV_CHOICES "auto|view|cache|tile"
#define DRV_TRAV_NPOLICIES 4

/* What was chosen, and why. */
typedef struct drv_traversal_info {
    bool     perspective;
    int      slow, mid, fast;       /* axes 0=x 1=y 2=z: the loops (inside a tile) */
    int      step[3];               /* orthographic: +1 ascending, -1 descending */
    double   view_dir[3];           /* object space, unit (perspective: eye to volume centre) */
    double   eye_block[3];          /* perspective: the eye in block units */
    bool     reversed;              /* back to front */
    drv_trav_policy chosen;         /* view, cache or tile */
    int      tile_w[3];             /* blocks per tile along each axis (= the grid: untiled) */
    int      ntiles;                /* tiles in all (1: untiled) */
    int     *tile_of[3];            /* per block coordinate along an axis: its tile (owned) */
    int      apron_lo, apron_hi;
    uint64_t voxel_bytes;
    uint64_t slot_bytes;            /* cache slot: the largest block with its apron */
    uint64_t capacity;              /* cache slots of slot_bytes */
    uint64_t fetches;               /* estimated block loads per frame (steady state) */
    uint64_t fetch_bytes;           /* their bytes, aprons included */
    uint64_t cost[DRV_TRAV_NPOLICIES]; /* auto: fetch_bytes of view, cache, tile (index = policy) */
} drv_traversal_info;

/* The last orthographic order and what was chosen, kept between draws: in an
** orthographic view the order and every estimate depend on the view only through
** the signs of its direction and the order of its components' sizes (step, the
** axes' rank), so a draw that agrees with the last one on those and on the rest
** of its inputs gets the same answer without the estimates (one LRU walk of every
** candidate order, the most of a draw's host work on a streaming volume). */
typedef struct drv_traversal_memo {
    bool     valid;
    bool     off;                   /* test hook: never reuse */
    /* the key */
    drv_trav_policy policy;
    uint64_t cache_bytes, voxel_bytes;
    int      apron_lo, apron_hi, nx, ny, nz, B, step[3], rank[3];
    bool     reversed, has_kind;
    uint8_t *kind;                  /* count bytes */
    size_t   count, kind_cap;
    /* the answer */
    int     *order;
    size_t   order_cap;
    drv_traversal_info info;        /* owns its tile_of copies */
    uint64_t reuses;                /* draws served */
} drv_traversal_memo;

void drv_traversal_memo_free(drv_traversal_memo *m);

/* What the order is chosen for. */
typedef struct drv_traversal_cfg {
    drv_trav_policy policy;
    uint64_t cache_bytes;           /* effective texture cache (ram / copies) */
    uint64_t voxel_bytes;           /* per voxel, index included (>= 1) */
    int      apron_lo, apron_hi;    /* voxels read beyond a block's low / high face */
    const uint8_t *kind;            /* per block, for the estimate (NULL: every block
                                       processed): DRV_BLOCK_SKIP, _NEIGHBOUR, _PROCESS */
    drv_traversal_memo *memo;       /* NULL: none (every draw estimated) */
} drv_traversal_cfg;

/* What a block is to the estimate: VX_SKIP (never resident), not processed but
** read by its neighbours (an empty block), or processed (a block command). */
enum { DRV_BLOCK_SKIP = 0, DRV_BLOCK_NEIGHBOUR = 1, DRV_BLOCK_PROCESS = 2 };

/* Fill order[0..g->count-1] with every block index, in traversal order for the
** view of s. False for an unknown policy, bad cfg values, singular matrices
** (order untouched) or no memory, with the reason in err; info (may be NULL) says
** what was chosen and must be released with drv_traversal_info_free (also after
** a failure, when it was given). */
bool drv_traversal_order(const vx_state *s, const vx_block_geom *g, const drv_traversal_cfg *cfg,
                         int *order, drv_traversal_info *info, char *err, size_t errlen);
void drv_traversal_info_free(drv_traversal_info *info);

/* Block bi's neighbours that must be resident with it: the block and its up to 26
** neighbours inside the grid, minus those in another tile, in z, y, x order
** (out: room for 27). Returns how many. */
int drv_traversal_neighbours(const drv_traversal_info *info, const vx_block_geom *g, int bi,
                             int *out);
/* Voxels of block bi's apron (0 when untiled). */
uint64_t drv_traversal_apron_voxels(const drv_traversal_info *info, const vx_block_geom *g, int bi);

/* Block loads per frame in steady state (the order run twice through an LRU cache
** of `capacity` blocks, the second run counted): a command per block of kind
** DRV_BLOCK_PROCESS (kind NULL: every block), each using its neighbourhood as
** drv_traversal_neighbours gives it, less DRV_BLOCK_SKIP blocks; *bytes (may be
** NULL) their bytes with aprons. UINT64_MAX when out of memory. */
uint64_t drv_traversal_lru_fetches(const drv_traversal_info *info, const vx_block_geom *g,
                                   const int *order, const uint8_t *kind, uint64_t capacity,
                                   uint64_t *bytes);

#endif
