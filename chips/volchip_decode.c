/*
** chips/volchip_decode.c -- voxel read: compressed blocks decoded once up front
** (so a malformed one fails the draw before anything is written) and kept in a
** small cache for halos; the gather of a block and its halo into a thread's
** buffer of voxel_bits values and labels.
*/
#include <stdlib.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif
#include "sim/alloc.h"
#include "chips/volchip_ctx.h"
#include "api/vx_blocks.h"
#include "sim/error.h"

/* Raw voxel bytes of block b for the gather: application memory for uncompressed
** blocks, the decode cache for compressed ones, NULL (zeros) for skipped ones. */
static const uint8_t *block_bytes(dp_ctx *x, int b)
{
    VXenum act = x->bl->action[b];
    if (act == VX_SKIP)
        return NULL;
    if (act == VX_RENDER_UNCOMPRESSED)
        return x->bl->ptr[b];
    int slot = x->decslot[b];
    return slot >= 0 ? x->dec[slot].buf : NULL;
}

/* Make every compressed block in the 3x3x3 neighbourhood of b resident (serial). */
bool dp_decode_neighbours(dp_ctx *x, int b)
{
    if (!x->dec)
        return true;
    int lo[3], dim[3];
    vx_block_extent(&x->g, b, lo, dim);
    int bc[3] = { lo[0] / x->g.B, lo[1] / x->g.B, lo[2] / x->g.B }, nb[3] = { x->g.nbx, x->g.nby, x->g.nbz };
    int want[27], nw = 0;
    for (int dz = -1; dz <= 1; dz++)
        for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++) {
                int c[3] = { bc[0] + dx, bc[1] + dy, bc[2] + dz };
                if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= nb[0] || c[1] >= nb[1] || c[2] >= nb[2])
                    continue;
                int q = dp_block_of(x, c);
                if (x->bl->action[q] == VX_RENDER_COMPRESSED)
                    want[nw++] = q;
            }
    uint64_t pin = ++x->tick;
    for (int i = 0; i < nw; i++)
        if (x->decslot[want[i]] >= 0)
            x->dec[x->decslot[want[i]]].use = pin;
    for (int i = 0; i < nw; i++) {
        int q = want[i];
        if (x->decslot[q] >= 0)
            continue;
        int victim = 0;
        for (int e = 1; e < x->ndec; e++)
            if (x->dec[e].use < x->dec[victim].use)
                victim = e;
        if (x->dec[victim].b >= 0)
            x->decslot[x->dec[victim].b] = -1;
        x->dec[victim].b = -1;
        int qlo[3], qdim[3];
        vx_block_extent(&x->g, q, qlo, qdim);
        size_t nvox = (size_t)qdim[0] * qdim[1] * qdim[2];
        const char *why = NULL;
        size_t where = 0;
        if (!vx_codec_decompress(x->s->format, nvox, x->bl->ptr[q], (size_t)x->bl->size[q],
                                 x->dec[victim].buf, &why, &where))
            return false;           /* validated before the draw: cannot happen */
        x->dec[victim].b = q;
        x->dec[victim].use = pin;
        x->decslot[q] = victim;
    }
    return true;
}

/* dr[i] = sr[i] >> sh for n 8-bit voxels: sixteen at a time where SSE2 exists. */
static void widen_u8(uint16_t *dr, const uint8_t *sr, int n, int sh)
{
    int i = 0;
#ifdef __SSE2__
    const __m128i zero = _mm_setzero_si128(), cnt = _mm_cvtsi32_si128(sh);
    for (; i + 16 <= n; i += 16) {
        __m128i v = _mm_loadu_si128((const __m128i *)(const void *)(sr + i));
        __m128i lo = _mm_srl_epi16(_mm_unpacklo_epi8(v, zero), cnt);
        __m128i hi = _mm_srl_epi16(_mm_unpackhi_epi8(v, zero), cnt);
        _mm_storeu_si128((__m128i *)(void *)(dr + i), lo);
        _mm_storeu_si128((__m128i *)(void *)(dr + i + 8), hi);
    }
#endif
    for (; i < n; i++)
        dr[i] = (uint16_t)(sr[i] >> sh);
}

/* Copy raw intensities (masked, >> in_shift) and labels of the box [r0, r1) from
** every block it touches into the thread's gather buffer (dims rd). */
void dp_gather(dp_ctx *x, dp_thread *t, const int r0[3], const int r1[3], const int rd[3])
{
    int B = x->g.B;
    int vbytes = vx_format_voxel_bytes(x->s->format);
    bool hasidx = x->s->has_index;
    for (int bz = r0[2] / B; bz <= (r1[2] - 1) / B; bz++)
        for (int by = r0[1] / B; by <= (r1[1] - 1) / B; by++)
            for (int bx = r0[0] / B; bx <= (r1[0] - 1) / B; bx++) {
                int bc[3] = { bx, by, bz };
                int q = dp_block_of(x, bc);
                int lo[3], dim[3];
                vx_block_extent(&x->g, q, lo, dim);
                int o0[3], o1[3];
                for (int c = 0; c < 3; c++) {
                    o0[c] = r0[c] > lo[c] ? r0[c] : lo[c];
                    o1[c] = r1[c] < lo[c] + dim[c] ? r1[c] : lo[c] + dim[c];
                }
                const uint8_t *src = block_bytes(x, q);
                size_t nvox = (size_t)dim[0] * dim[1] * dim[2];
                int len = o1[0] - o0[0];
                for (int z = o0[2]; z < o1[2]; z++)
                    for (int y = o0[1]; y < o1[1]; y++) {
                        size_t d = (size_t)(o0[0] - r0[0]) + (size_t)rd[0] *
                                   ((size_t)(y - r0[1]) + (size_t)rd[1] * (size_t)(z - r0[2]));
                        uint16_t *dr = t->raw + d;
                        if (!src) {
                            memset(dr, 0, (size_t)len * sizeof *dr);
                            if (hasidx)
                                memset(t->idx + d, 0, (size_t)len);
                            continue;
                        }
                        size_t so = (size_t)(o0[0] - lo[0]) + (size_t)dim[0] *
                                    ((size_t)(y - lo[1]) + (size_t)dim[1] * (size_t)(z - lo[2]));
                        if (vbytes == 1) {
                            widen_u8(dr, src + so, len, x->in_shift);
                        } else {
                            const uint8_t *sr = src + 2 * so;
                            for (int i = 0; i < len; i++) {
                                uint16_t v;
                                memcpy(&v, sr + 2 * i, 2);
                                dr[i] = (uint16_t)((v & x->vmask) >> x->in_shift);
                            }
                        }
                        if (hasidx)
                            memcpy(t->idx + d, src + nvox * (size_t)vbytes + so, (size_t)len);
                    }
            }
}


/* Decode every compressed block once, so a malformed one fails the draw before
** anything is written; also sizes the decode cache. */
VXenum dp_prepare_decode(dp_ctx *x, char *err, size_t errlen)
{
    const vx_state *s = x->s;
    int ncomp = 0;
    size_t maxraw = 0;
    for (int b = 0; b < x->g.count; b++) {
        int lo[3], dim[3];
        vx_block_extent(&x->g, b, lo, dim);
        size_t raw = vx_format_raw_bytes(s->format, (size_t)dim[0] * dim[1] * dim[2]);
        if (raw > maxraw)
            maxraw = raw;
        if (x->bl->action[b] == VX_RENDER_COMPRESSED)
            ncomp++;
    }
    x->block_raw_max = maxraw;
    if (ncomp == 0)
        return VX_NO_ERROR;
    uint8_t *tmp = sim_malloc(maxraw ? maxraw : 1);
    if (!tmp)
        goto oom;
    for (int b = 0; b < x->g.count; b++) {
        if (x->bl->action[b] != VX_RENDER_COMPRESSED)
            continue;
        int lo[3], dim[3];
        vx_block_extent(&x->g, b, lo, dim);
        const char *why = NULL;
        size_t where = 0;
        if (!vx_codec_decompress(s->format, (size_t)dim[0] * dim[1] * dim[2], x->bl->ptr[b],
                                 (size_t)x->bl->size[b], tmp, &why, &where)) {
            sim_errf(err, errlen, "volchip: block %d does not decode: %s at byte %zu", b,
                    why ? why : "?", where);
            free(tmp);
            return VX_INVALID_OPERATION;
        }
    }
    free(tmp);
    /* two slabs of the inner loops' blocks, at least a 3x3x3 neighbourhood */
    int nbmax = x->g.nbx * x->g.nby;
    if (x->g.nby * x->g.nbz > nbmax) nbmax = x->g.nby * x->g.nbz;
    if (x->g.nbx * x->g.nbz > nbmax) nbmax = x->g.nbx * x->g.nbz;
    int cap = 2 * nbmax + 27;
    int bycap = (int)(DP_DECODE_BYTES / (maxraw ? maxraw : 1));
    if (cap > bycap) cap = bycap;
    if (cap < 27) cap = 27;
    if (cap > ncomp) cap = ncomp;
    x->ndec = cap;
    x->dec = sim_calloc((size_t)cap, sizeof *x->dec);
    x->decslot = sim_malloc((size_t)x->g.count * sizeof *x->decslot);
    if (!x->dec || !x->decslot)
        goto oom;
    for (int b = 0; b < x->g.count; b++)
        x->decslot[b] = -1;
    for (int i = 0; i < cap; i++) {
        x->dec[i].b = -1;
        x->dec[i].buf = sim_malloc(maxraw);
        if (!x->dec[i].buf)
            goto oom;
    }
    return VX_NO_ERROR;
oom:
    sim_errf(err, errlen, "volchip: out of memory for decoded blocks");
    return VX_OUT_OF_MEMORY;
}
