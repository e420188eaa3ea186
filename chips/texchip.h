/*
** chips/texchip.h -- the VISUALIZE-48XP's two texture-mapping chips and their
** texture RAM, reused by the volume board as a block cache (paper s5).
**
** Capacity: ram_bytes / copies / block_bytes slots (32 MB stored twice = 16 MB
** effective; 512 slots of 32 KiB for 8-bit 32^3 blocks). A slot holds one block
** as stored in host memory (compressed blocks stay compressed: the volume chip
** decodes them after the visibility test). Tags are (host pointer, block index),
** so a later draw of the same blocks hits, and other data misses.
**
** A block is named by its tag (host pointer, block index): several draws, of
** the same or other volumes, may be in flight at once.
** Protocol per block command:
**   texchip_reserve      -- pin the command's blocks (its 27-neighbourhood), all or
**                           nothing; absent blocks get a slot (a victim is evicted
**                           by the replacement policy among unpinned slots) and
**                           are returned as misses for the host to load;
**   texchip_loaded       -- a miss's data arrived through the load port (charged
**                           as RAM writes of every copy; the pipeline keeps running);
**   texchip_read         -- a volume chip streams a block + halo out of the RAM;
**   texchip_release      -- the command is done: unpin.
** The RAM is a busy-until server per chip: reads are split evenly over the chips
** (each holds a copy), writes go to every copy. Timing only: no texel data.
*/
#ifndef CHIPS_TEXCHIP_H
#define CHIPS_TEXCHIP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "sim/component.h"
#include "sim/config.h"
#include "sim/model.h"
#include "sim/event.h"
#include "sim/stats.h"

#define TEXCHIP_MAX_CHIPS 8
/* The smallest useful cache: one block and its 26 neighbours. */
#define TEXCHIP_MIN_SLOTS 27

typedef enum { TEX_LRU = 0, TEX_FIFO = 1, TEX_RANDOM = 2 } texchip_policy;

/* The [texchip] section. */
typedef struct texchip_params {
    uint64_t chips;                 /* texture chips (paper: 2) */
    uint64_t ram_bytes;             /* texture RAM, all chips (paper: 32 MB) */
    uint64_t copies;                /* each block stored this many times (paper: 2) */
    uint64_t clock_hz;              /* texture RAM clock */
    uint64_t width_bits;            /* RAM data path per chip */
    int      policy;                /* texchip_policy */
    uint64_t seed;                  /* for policy = random */
} texchip_params;

extern const cfg_section texchip_section;

/* The texture chips as a model (sim/model.h). */
extern const sim_model texchip_model;

void texchip_params_default(texchip_params *p);
/* The table's ranges, then copies <= chips and a whole-byte width; false with a
** message naming "texchip.key". */
bool texchip_params_check(const texchip_params *p, char *err, size_t errlen);
/* Slots for blocks of block_bytes (0 if block_bytes is 0). */
uint64_t texchip_slots(const texchip_params *p, uint64_t block_bytes);

typedef enum { TEX_ABSENT = 0, TEX_LOADING = 1, TEX_RESIDENT = 2 } texchip_state;

typedef struct texchip texchip;

/* Cache slots sized for block_bytes (the largest block); components are named
** "texchip0".. . NULL with the reason in err (bad parameters, fewer than
** TEXCHIP_MIN_SLOTS slots, out of memory). */
texchip *texchip_create(sim_kernel *k, const texchip_params *p, uint64_t block_bytes,
                        char *err, size_t errlen);
void     texchip_destroy(texchip *t);
uint64_t texchip_capacity(const texchip *t);
const texchip_params *texchip_get_params(const texchip *t);

typedef struct texchip_tag {
    const void *ptr;                /* the block's data in host memory */
    int         block;              /* its index in the volume */
} texchip_tag;

texchip_state texchip_block_state(const texchip *t, texchip_tag tag);
/* Pin tags[0..n-1] (distinct). On success every one is pinned, the absent ones
** are now LOADING and their positions in tags[] are listed in missing[0..*nmissing-1]
** (room for n). False, nothing changed, when the free and evictable slots,
** not counting the ones holding tags[] (never evicted for their own command),
** are fewer than the absent blocks. */
bool texchip_reserve(texchip *t, const texchip_tag *tags, int n, int *missing, int *nmissing);
/* As texchip_reserve, and slots[i] (room for n; may be NULL) receives the slot
** tags[i] is pinned in (-1 for a negative block; after a refusal slots[] holds
** nothing useful, the cache is unchanged). On entry slots[i] may hold a
** guess (any value; -1: none), e.g. where the block was last time: a right
** guess saves the tag lookup, a wrong one costs nothing but the check. A pinned
** block cannot be evicted, so until it is released its slot stands for its tag
** in the two calls below, which save the lookups of texchip_all_resident/_release. */
bool texchip_reserve_slots(texchip *t, const texchip_tag *tags, int n, int32_t *slots,
                           int *missing, int *nmissing);
/* True when every one of slots[0..n-1] (from texchip_reserve_slots, still pinned)
** is RESIDENT; false for -1 or out-of-range slots. */
bool texchip_slots_resident(const texchip *t, const int32_t *slots, int n);
/* Unpin slots[0..n-1] (from texchip_reserve_slots); -1 and out-of-range ones are ignored. */
void texchip_release_slots(texchip *t, const int32_t *slots, int n);
/* A LOADING block's data has arrived (bytes written to every copy). */
void texchip_loaded(texchip *t, texchip_tag tag, uint64_t bytes);
/* True when every one of tags[0..n-1] is RESIDENT. */
bool texchip_all_resident(const texchip *t, const texchip_tag *tags, int n);
void texchip_release(texchip *t, const texchip_tag *tags, int n);
/* Book a read of bytes at now; returns when the last byte is out. */
sim_time texchip_read(texchip *t, uint64_t bytes);
/* Pinned slots (for tests and for the driver's deadlock check). */
uint64_t texchip_pinned(const texchip *t);

/* Counters since the last reset. */
typedef struct texchip_counts {
    uint64_t hits, misses;          /* block references found / not found (27 per command) */
    uint64_t loads, bytes_loaded;   /* blocks written through the load port */
    uint64_t evictions;
    uint64_t reads, bytes_read;
    uint64_t refused;               /* reserve calls refused for want of slots */
} texchip_counts;
texchip_counts texchip_get_counts(const texchip *t);

/* chips.texchip<i>.{busy_frac,stalled_frac,idle_frac,work_items} and
** texchip.{capacity_blocks,resident_blocks,hits,misses,miss_rate,loads,bytes_loaded,
** evictions,bytes_read,refused} over [last reset, end]. */
void texchip_report(const texchip *t, stats *s, sim_time end);
/* New measurement window at now (contents, pins and booked RAM time kept). */
void texchip_reset(texchip *t, sim_time now);
/* Busy fraction of the busiest chip's RAM over [last reset, end]. */
double texchip_busy_frac(const texchip *t, sim_time end);

#endif
