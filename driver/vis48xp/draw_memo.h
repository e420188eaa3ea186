/*
** driver/vis48xp/draw_memo.h -- a simulator shortcut, never a simulated result: a
** timing-only volume draw whose counts' inputs equal the previous draw's (the whole
** rendering state, the block list's pointers, actions and sizes, the datapath
** options) reuses that draw's per-block work counts instead of walking the rays
** again (docs/driver.md, "Simulator shortcuts"). The counts are a pure function of
** those inputs (chips/volchip_datapath.h), so the figures are bit-identical with
** and without it; driver.count_reuses reports how often it served.
**
** The comparison is byte for byte and conservative: any difference, even one the
** counts ignore (a colour, a padding byte), means a recount. Image runs never use
** it: their image is recomputed whatever the counts.
*/
#ifndef DRV_DRAW_MEMO_H
#define DRV_DRAW_MEMO_H

#include <stdbool.h>
#include <stddef.h>
#include "api/vx_backend.h"
#include "api/vx_state.h"
#include "chips/volchip_datapath.h"

typedef struct drv_memo {
    bool           off;             /* test hook: recount every draw */
    bool           valid;           /* the fields below describe the counts the caller holds */
    vx_state       s;
    dp_options     opt;
    uint64_t       tag;
    int            count;
    bool           has_size;
    const void   **ptr;
    VXenum        *action;
    VXsizei       *size;
    size_t         cap;
} drv_memo;

/* Are the counts the caller kept with drv_memo_keep those of this draw? tag: anything
** else the counts depend on that s, bl and opt do not hold (e.g. how they were
** made: a fidelity level), compared as it is. */
bool drv_memo_same(const drv_memo *mm, const vx_state *s, const vx_block_list *bl,
                   const dp_options *opt, uint64_t tag);
/* Remember this draw's inputs (its counts are the caller's now); without memory
** the memo stays invalid and the next draw recounts. */
void drv_memo_keep(drv_memo *mm, const vx_state *s, const vx_block_list *bl, const dp_options *opt,
                   uint64_t tag);
void drv_memo_forget(drv_memo *mm);
void drv_memo_free(drv_memo *mm);

/* Test hook: the memo of a vis48xp backend (NULL for another backend), so a test
** can turn the shortcut off (memo->off). Defined in driver.c. */
drv_memo *drv_backend_memo(vx_backend *b);

#endif
