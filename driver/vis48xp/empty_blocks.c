/*
** driver/vis48xp/empty_blocks.c -- per-classification empty-block lists (empty_blocks.h).
** The scan maps each voxel to its LUT index with the gradient bits cleared and
** looks it up in a table saying whether any entry of that class is visible; a
** block stops being scanned at its first visible voxel, as a host loop would.
*/
#include "driver/vis48xp/empty_blocks.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/vx_blocks.h"

struct drv_empty_cache {
    drv_empty_list *e;
    int             n, max;
    uint64_t        tick, hits, misses;
};

/* 64-bit mixing (splitmix64's finaliser): cheap, and good enough for cache keys. */
static uint64_t mix(uint64_t h, uint64_t v)
{
    h ^= v + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
    h ^= h >> 30;
    h *= 0xbf58476d1ce4e5b9ull;
    h ^= h >> 27;
    h *= 0x94d049bb133111ebull;
    h ^= h >> 31;
    return h;
}

drv_empty_cache *drv_empty_create(int max_entries)
{
    if (max_entries < 1)
        max_entries = 1;
    drv_empty_cache *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->e = calloc((size_t)max_entries, sizeof *c->e);
    if (!c->e) {
        free(c);
        return NULL;
    }
    c->max = max_entries;
    return c;
}

void drv_empty_destroy(drv_empty_cache *c)
{
    if (!c)
        return;
    for (int i = 0; i < c->n; i++)
        free(c->e[i].empty);
    free(c->e);
    free(c);
}

uint64_t drv_empty_lut_hash(const float *lut, int lut_size)
{
    uint64_t h = mix(0x3c6ef372fe94f82bull, (uint64_t)lut_size);
    /* Only transparency matters: 64 entries per word of alpha==0 bits. */
    for (int base = 0; base < lut_size; base += 64) {
        int end = lut_size - base < 64 ? lut_size : base + 64;
        uint64_t word = 0;
        for (int i = base; lut && i < end; i++)
            word |= (uint64_t)(lut[4 * (size_t)i + 3] > 0) << (i - base);
        h = mix(h, word);
    }
    return h;
}

uint64_t drv_empty_class_hash_lut(const vx_state *s, uint64_t lut_hash)
{
    uint64_t h = mix(0x6a09e667f3bcc908ull, (uint64_t)s->bits);
    h = mix(h, (uint64_t)s->has_index);
    for (int f = 0; f < 3; f++)
        h = mix(h, ((uint64_t)(uint32_t)s->field[f].width << 32) | (uint32_t)s->field[f].shift);
    return mix(h, lut_hash);
}

uint64_t drv_empty_class_hash(const vx_state *s)
{
    return drv_empty_class_hash_lut(s, drv_empty_lut_hash(s->lut, s->lut_size));
}

uint64_t drv_empty_data_hash(const vx_state *s, const vx_block_list *bl)
{
    uint64_t h = mix(0xbb67ae8584caa73bull, (uint64_t)s->nx);
    h = mix(h, (uint64_t)s->ny);
    h = mix(h, (uint64_t)s->nz);
    h = mix(h, (uint64_t)s->block);
    h = mix(h, (uint64_t)s->format);
    h = mix(h, (uint64_t)bl->count);
    for (int b = 0; b < bl->count; b++) {
        h = mix(h, (uint64_t)(uintptr_t)bl->ptr[b]);
        h = mix(h, (uint64_t)bl->action[b]);
        h = mix(h, bl->size ? (uint64_t)(uint32_t)bl->size[b] : 0);
    }
    return h;
}

/* Quantised field values as LUT-index contributions (pipeline step 3). */
static uint32_t field_bits(uint32_t v, int from_bits, const vx_field *f)
{
    if (f->width <= 0)
        return 0;
    uint32_t q = f->width <= from_bits ? v >> (from_bits - f->width) : v << (f->width - from_bits);
    return q << f->shift;
}

/* Smallest and largest of the 64 bytes at p; branch-free, so it vectorises. */
static void minmax64(const uint8_t *p, uint8_t *mn, uint8_t *mx)
{
    uint8_t lo = 255, hi = 0;
    for (int j = 0; j < 64; j++) {
        lo = p[j] < lo ? p[j] : lo;
        hi = p[j] > hi ? p[j] : hi;
    }
    *mn = lo;
    *mx = hi;
}

/* Scan every block into l->empty. */
static bool scan(drv_empty_list *l, const vx_state *s, const vx_block_list *bl,
                 char *err, size_t errlen)
{
    vx_block_geom g;
    if (!vx_block_geom_init(&g, s->nx, s->ny, s->nz, s->block) || g.count != bl->count) {
        snprintf(err, errlen, "empty blocks: block list of %d does not match the volume",
                 bl->count);
        return false;
    }
    size_t lsize = 1;     /* a power of two >= lut_size, so an index can be masked */
    while (lsize < (size_t)(s->lut_size > 0 ? s->lut_size : 1))
        lsize <<= 1;
    const vx_field *fi = &s->field[VX_FIELD_INTENSITY], *fg = &s->field[VX_FIELD_GRADIENT],
                   *fx = &s->field[VX_FIELD_INDEX];
    uint32_t gmask = fg->width > 0 ? (((1u << fg->width) - 1u) << fg->shift) : 0;
    uint8_t *vis = calloc(lsize, 1);
    uint32_t nraw = 1u << s->bits;
    uint32_t *qi = malloc(sizeof *qi * nraw);
    uint32_t *qx = malloc(sizeof *qx * 256);
    if (!vis || !qi || !qx) {
        free(vis); free(qi); free(qx);
        snprintf(err, errlen, "empty blocks: out of memory");
        return false;
    }
    size_t lmask = lsize - 1;
    for (size_t i = 0; i < (size_t)s->lut_size; i++)
        if (s->lut && s->lut[4 * i + 3] > 0)
            vis[i & ~(size_t)gmask & lmask] = 1;
    for (uint32_t r = 0; r < nraw; r++)
        qi[r] = field_bits(r, s->bits, fi) & ~gmask;
    for (uint32_t x = 0; x < 256; x++)
        qx[x] = field_bits(x, 8, fx) & ~gmask;
    /* Without an index plane a voxel's visibility depends on its raw value alone. */
    uint8_t *visr = malloc(nraw);
    if (!visr) {
        free(vis); free(qi); free(qx);
        snprintf(err, errlen, "empty blocks: out of memory");
        return false;
    }
    for (uint32_t r = 0; r < nraw; r++)
        visr[r] = vis[(qi[r] | qx[0]) & lmask];
    /* 8-bit raw values: nvis[r] visible values below r, so a run of voxels with
    ** values in [lo, hi] can hold a visible one only if nvis[hi + 1] > nvis[lo]. */
    uint16_t nvis[257];
    nvis[0] = 0;
    for (uint32_t r = 0; r < 256; r++)
        nvis[r + 1] = (uint16_t)(nvis[r] + (r < nraw && visr[r] ? 1 : 0));
    bool ok = true;
    vx_voxel_reader *rd = vx_reader_create(s, bl, 1, err, errlen);
    if (!rd)
        ok = false;
    int vb = vx_format_voxel_bytes(s->format);
    uint32_t vmask = s->bits == 12 ? 0x0fffu : 0xffffu;
    for (int b = 0; ok && b < g.count; b++) {
        l->empty[b] = 0;
        if (bl->action[b] == VX_SKIP)
            continue;
        const uint8_t *p = vx_reader_block_ptr(rd, b);
        if (!p) {
            const char *why = vx_reader_error(rd);
            snprintf(err, errlen, "empty blocks: block %d does not decode: %s", b,
                     why ? why : "unreadable");
            ok = false;
            break;
        }
        int lo[3], dim[3];
        vx_block_extent(&g, b, lo, dim);
        size_t n = (size_t)dim[0] * dim[1] * dim[2];
        const uint8_t *ix = s->has_index ? p + n * (size_t)vb : NULL;
        size_t v = 0;
        bool visible = false;
        if (!ix && vb == 1 && nraw == 256) {
            /* 64 voxels a step while none can be visible (by their range), then
            ** voxel by voxel through a run that may hold one: the exact first. */
            while (v < n && !visible) {
                while (v + 64 <= n) {
                    uint8_t lo, hi;
                    minmax64(p + v, &lo, &hi);
                    if (nvis[hi + 1] != nvis[lo])
                        break;
                    v += 64;
                }
                size_t end = v + 64 <= n ? v + 64 : n;
                while (v < end && !visr[p[v]])
                    v++;
                if (v < end) {
                    visible = true;
                    v++;
                }
            }
        } else {
            for (; v < n && !visible; v++) {
                uint32_t raw;
                if (vb == 1) {
                    raw = p[v];
                } else {
                    uint16_t w;
                    memcpy(&w, p + 2 * v, 2);
                    raw = w & vmask;
                }
                visible = ix ? vis[(qi[raw] | qx[ix[v]]) & lmask] != 0 : visr[raw] != 0;
            }
        }
        l->scanned_voxels += v;
        if (!visible) {
            l->empty[b] = 1;
            l->nempty++;
        }
    }
    vx_reader_destroy(rd);
    free(vis); free(qi); free(qx); free(visr);
    return ok;
}

const drv_empty_list *drv_empty_get(drv_empty_cache *c, const vx_state *s,
                                    const vx_block_list *bl, bool *computed,
                                    char *err, size_t errlen)
{
    return drv_empty_get_class(c, s, drv_empty_class_hash(s), bl, computed, err, errlen);
}

const drv_empty_list *drv_empty_get_class(drv_empty_cache *c, const vx_state *s, uint64_t ch,
                                          const vx_block_list *bl, bool *computed,
                                          char *err, size_t errlen)
{
    uint64_t dh = drv_empty_data_hash(s, bl);
    if (computed)
        *computed = false;
    c->tick++;
    for (int i = 0; i < c->n; i++)
        if (c->e[i].class_hash == ch && c->e[i].data_hash == dh && c->e[i].count == bl->count) {
            c->e[i].last_use = c->tick;
            c->hits++;
            return &c->e[i];
        }
    /* Take a free entry, or replace the least recently used one. */
    int slot = c->n;
    if (c->n == c->max) {
        slot = 0;
        for (int i = 1; i < c->n; i++)
            if (c->e[i].last_use < c->e[slot].last_use)
                slot = i;
        free(c->e[slot].empty);
        c->e[slot] = c->e[--c->n];      /* keep entries [0, n) packed */
        memset(&c->e[c->n], 0, sizeof c->e[c->n]);
        slot = c->n;
    }
    drv_empty_list *l = &c->e[slot];
    memset(l, 0, sizeof *l);
    l->empty = calloc(bl->count > 0 ? (size_t)bl->count : 1, 1);
    if (!l->empty) {
        snprintf(err, errlen, "empty blocks: out of memory for %d flags", bl->count);
        return NULL;
    }
    l->count = bl->count;
    if (!scan(l, s, bl, err, errlen)) {
        free(l->empty);
        memset(l, 0, sizeof *l);
        return NULL;
    }
    l->class_hash = ch;
    l->data_hash = dh;
    l->last_use = c->tick;
    c->n++;
    c->misses++;
    if (computed)
        *computed = true;
    return l;
}

uint64_t drv_empty_hits(const drv_empty_cache *c)
{
    return c->hits;
}

uint64_t drv_empty_misses(const drv_empty_cache *c)
{
    return c->misses;
}
