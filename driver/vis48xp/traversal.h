/*
** driver/vis48xp/traversal.h -- the order in which the host driver sends a volume's blocks:
** front to back by view (reversed for VX_BACK_TO_FRONT, so the fragments of a
** pixel reach the blender in the order the application asked for).
**
** Blocks are visited in three nested loops, one per axis. Orthographic: each
** axis runs in the sign of the object-space view direction. Perspective: each
** axis runs from the eye outward (blocks sorted by their distance to the eye
** along that axis). Any nesting of such loops is a valid visibility order; the
** nesting only changes the texture cache's working set, which is why the slowest
** axis is a policy:
**   view  -- slowest = the most view-parallel axis (middle = the next one);
**   cache -- slowest = the axis with the most blocks (the thinnest slab), so the
**            neighbourhood working set (about 3 slabs under LRU) is smallest;
**   auto  -- view, unless its working set estimate exceeds the cache; then cache.
*/
#ifndef DRV_TRAVERSAL_H
#define DRV_TRAVERSAL_H

#include <stdbool.h>
#include <stdint.h>
#include "api/vx_blocks.h"
#include "api/vx_state.h"

typedef enum { DRV_TRAV_AUTO = 0, DRV_TRAV_VIEW = 1, DRV_TRAV_CACHE = 2 } drv_trav_policy;
#define DRV_TRAV_CHOICES "auto|view|cache"

typedef struct drv_traversal_info {
    bool     perspective;
    int      slow, mid, fast;       /* axes 0=x 1=y 2=z */
    int      step[3];               /* orthographic: +1 ascending, -1 descending */
    double   view_dir[3];           /* object space, unit (perspective: eye to volume centre) */
    double   eye_block[3];          /* perspective: the eye in block units */
    uint64_t working_set;           /* estimate, blocks, for the chosen nesting */
    bool     reversed;              /* back to front */
    bool     fits;                  /* working_set <= cache capacity */
} drv_traversal_info;

/* Estimated blocks the cache must hold to load every block once per frame when
** `slow` is the outermost loop: 3 slabs (the previous one still needed by the
** current one, which is needed again by the next) plus the command lookahead. */
uint64_t drv_traversal_working_set(const vx_block_geom *g, int slow, uint64_t lookahead);

/* Fill order[0..g->count-1] with every block index, in traversal order for the
** view of s. cache_blocks and lookahead feed the auto policy. False (order
** untouched) for an unknown policy or singular matrices, with the reason in err;
** info (may be NULL) says what was chosen. */
bool drv_traversal_order(const vx_state *s, const vx_block_geom *g, drv_trav_policy policy,
                         uint64_t cache_blocks, uint64_t lookahead, int *order,
                         drv_traversal_info *info, char *err, size_t errlen);

#endif
