/*
** driver/vis48xp/draw_memo.c -- reuse of the previous draw's work counts (see draw_memo.h).
*/
#include "driver/vis48xp/draw_memo.h"

#include <stdlib.h>
#include <string.h>

/* The state as the counts see it: a byte copy with the fields that only colour
** the image set to zero (classification, visibility mask, gradients' scale,
** lighting and material, early termination, fragment operations, clears). The
** counts read none of them (chips/volchip_datapath.h: a pure function of the
** geometry); every other field, padding included, is compared as it is, so a
** field this list misses costs a recount, never a wrong count. */
static void key_of(const vx_state *s, vx_state *k)
{
    memcpy(k, s, sizeof *k);
    k->visibility_test = false;
    k->mask = NULL;
    k->gradient_scale = k->gradient_epsilon = 0;
    memset(k->field, 0, sizeof k->field);
    k->lut_size = 0;
    k->lut = NULL;
    k->lut_ref_distance = 0;
    k->lighting = false;
    memset(k->light, 0, sizeof k->light);
    memset(k->light_model_ambient, 0, sizeof k->light_model_ambient);
    k->local_viewer = k->two_side = false;
    memset(k->mat_specular, 0, sizeof k->mat_specular);
    memset(k->mat_emission, 0, sizeof k->mat_emission);
    k->mat_shininess = 0;
    k->color_material = false;
    k->early_termination = false;
    k->termination_threshold = 0;
    k->depth_test = k->depth_mask = k->alpha_test = k->blend = false;
    k->depth_func = k->alpha_func = k->blend_src = k->blend_dst = k->blend_equation = 0;
    k->alpha_ref = 0;
    memset(k->color_mask, 0, sizeof k->color_mask);
    k->shade_model = 0;
    memset(k->clear_color, 0, sizeof k->clear_color);
    k->clear_depth = 0;
}

bool drv_memo_same(const drv_memo *mm, const vx_state *s, const vx_block_list *bl,
                   const dp_options *opt, uint64_t tag)
{
    size_t n = bl->count > 0 ? (size_t)bl->count : 0;
    if (mm->off || !mm->valid || mm->tag != tag || mm->count != bl->count ||
        mm->has_size != (bl->size != NULL))
        return false;
    vx_state k;
    key_of(s, &k);
    if (memcmp(&mm->s, &k, sizeof k) != 0 || memcmp(&mm->opt, opt, sizeof *opt) != 0)
        return false;
    if (n == 0)
        return true;
    return memcmp(mm->ptr, bl->ptr, n * sizeof *bl->ptr) == 0 &&
           memcmp(mm->action, bl->action, n * sizeof *bl->action) == 0 &&
           (!bl->size || memcmp(mm->size, bl->size, n * sizeof *bl->size) == 0);
}

void drv_memo_keep(drv_memo *mm, const vx_state *s, const vx_block_list *bl, const dp_options *opt,
                   uint64_t tag)
{
    size_t n = bl->count > 0 ? (size_t)bl->count : 0;
    mm->valid = false;
    if (mm->off)
        return;
    if (n > mm->cap) {
        const void **p = realloc(mm->ptr, n * sizeof *p);
        if (p)
            mm->ptr = p;
        VXenum *a = realloc(mm->action, n * sizeof *a);
        if (a)
            mm->action = a;
        VXsizei *z = realloc(mm->size, n * sizeof *z);
        if (z)
            mm->size = z;
        if (!p || !a || !z)
            return;
        mm->cap = n;
    }
    key_of(s, &mm->s);
    memcpy(&mm->opt, opt, sizeof *opt);
    mm->tag = tag;
    mm->count = bl->count;
    mm->has_size = bl->size != NULL;
    if (n) {
        memcpy(mm->ptr, bl->ptr, n * sizeof *bl->ptr);
        memcpy(mm->action, bl->action, n * sizeof *bl->action);
        if (bl->size)
            memcpy(mm->size, bl->size, n * sizeof *bl->size);
    }
    mm->valid = true;
}

void drv_memo_forget(drv_memo *mm)
{
    mm->valid = false;
}

void drv_memo_free(drv_memo *mm)
{
    free(mm->ptr);
    free(mm->action);
    free(mm->size);
    mm->ptr = NULL;
    mm->action = NULL;
    mm->size = NULL;
    mm->cap = 0;
    mm->valid = false;
}
