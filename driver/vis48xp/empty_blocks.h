/*
** driver/vis48xp/empty_blocks.h -- the driver's internal list of empty blocks (paper s4:
** "the Voxelator API and underlying hardware could also keep an internal list of
** blocks that are empty"). A block is empty when every voxel's LUT entry has
** alpha exactly 0; such a block is neither processed nor sent for its own sake
** (its voxels may still travel as a neighbour's halo).
**
** The test is conservative, so skipping never changes the image: an entry with
** alpha 0 stays 0 after opacity correction and in any fixed-point datapath, and
** when the gradient field is used a voxel counts as visible if ANY gradient
** value could select a visible entry (gradients need neighbours; this does not).
**
** Lists are cached by (classification hash, block-list identity): the hash covers
** the field layout, the format and which LUT entries are transparent (colours
** do not matter); the identity covers the volume size, block edge and each
** block's pointer, action and size. Contents behind unchanged pointers are
** assumed unchanged, as a hardware list kept across frames would assume.
*/
#ifndef DRV_EMPTY_BLOCKS_H
#define DRV_EMPTY_BLOCKS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "api/vx_state.h"

typedef struct drv_empty_list {
    uint64_t class_hash, data_hash;
    int      count;                 /* blocks */
    uint8_t *empty;                 /* count flags: 1 = empty (VX_SKIP blocks: 0) */
    int      nempty;
    uint64_t scanned_voxels;        /* voxels the scan examined (host cost) */
    uint64_t last_use;
} drv_empty_list;

typedef struct drv_empty_cache drv_empty_cache;

/* A cache of at most max_entries lists (>= 1). NULL when out of memory. */
drv_empty_cache *drv_empty_create(int max_entries);
void             drv_empty_destroy(drv_empty_cache *c);

uint64_t drv_empty_class_hash(const vx_state *s);
/* The class hash in two parts, so a caller that knows the LUT is unchanged can
** keep its part: drv_empty_class_hash(s) ==
** drv_empty_class_hash_lut(s, drv_empty_lut_hash(s->lut, s->lut_size)). */
uint64_t drv_empty_lut_hash(const float *lut, int lut_size);
uint64_t drv_empty_class_hash_lut(const vx_state *s, uint64_t lut_hash);
uint64_t drv_empty_data_hash(const vx_state *s, const vx_block_list *bl);

/* The list for this draw, computed (and *computed set) when not cached. NULL with
** the reason in err on a block that does not decode or out of memory. The
** pointer stays valid until the next call. */
const drv_empty_list *drv_empty_get(drv_empty_cache *c, const vx_state *s,
                                    const vx_block_list *bl, bool *computed,
                                    char *err, size_t errlen);

/* As drv_empty_get, with the class hash given (drv_empty_class_hash(s) or its
** two-part form). */
const drv_empty_list *drv_empty_get_class(drv_empty_cache *c, const vx_state *s, uint64_t class_hash,
                                          const vx_block_list *bl, bool *computed,
                                          char *err, size_t errlen);

/* Lookups answered from the cache, and lists computed. */
uint64_t drv_empty_hits(const drv_empty_cache *c);
uint64_t drv_empty_misses(const drv_empty_cache *c);

#endif
