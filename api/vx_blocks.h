/*
** api/vx_blocks.h -- block geometry, the block codec, and voxel access through a
** block list. Shared by the API layer, the reference renderer and the drivers,
** so every machine agrees on what a block holds.
**
** Rules (docs/api.md, "Blocks"):
** - block (bx,by,bz) has index bx + nbx*(by + nby*bz) and covers voxels
**   [bx*B, min(bx*B+B, nx)) x ...: edge blocks are stored at their clipped size;
** - storage is planar and linear: intensities x fastest, then the index plane;
** - a VX_SKIP block is not processed: its voxels read as intensity 0, index 0 for
**   the gradients and interpolation of their neighbours, and classify to (0,0,0,0).
*/
#ifndef VX_BLOCKS_H
#define VX_BLOCKS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "api/vx_state.h"

typedef struct vx_block_geom {
    int nx, ny, nz, B;
    int nbx, nby, nbz, count;
} vx_block_geom;

/* False on non-positive sizes or when the block count overflows int. */
bool   vx_block_geom_init(vx_block_geom *g, int nx, int ny, int nz, int B);
/* First voxel and dimensions of block b. */
void   vx_block_extent(const vx_block_geom *g, int b, int lo[3], int dim[3]);
int    vx_block_of_voxel(const vx_block_geom *g, int i, int j, int k);  /* -1 outside */
/* Bytes of the intensity element (1 or 2) and whether the format has an index plane;
** 0 / false for an unknown format. */
int    vx_format_voxel_bytes(VXenum format);
bool   vx_format_has_index(VXenum format);
int    vx_format_bits(VXenum format);               /* 8, 12, 16; 0 if unknown */
size_t vx_format_raw_bytes(VXenum format, size_t nvoxels); /* 0: unknown or overflow */

/* The largest magnitude a coordinate of m * p can reach over the points p of the
** volume's box (the cell [-s/2, s/2] on an axis one voxel thick): each row's sum of
** |m_rj| times the box's extent on axis j, plus |m_r3|; +Inf if it overflows. */
double vx_box_image_bound(const vx_state *s, const double m[16]);
/* The limit on it for the modelview and for projection x modelview: eye and clip
** coordinates of the volume, and what is computed from them, stay finite. */
#define VX_BOX_COORD_LIMIT 0x1p1000
/* Both within the limit? If not, false and the reason (no prefix) in why. */
bool   vx_box_coords_ok(const vx_state *s, char *why, size_t whylen);
/* The rules every backend relies on for the volume state of a draw: a defined
** volume, a known format, finite positive spacings and distances, a LUT, fields
** that fit it, a block edge, and matrices that keep the box's eye and clip
** coordinates within VX_BOX_COORD_LIMIT. `who` prefixes the message. */
bool   vx_volume_state_check(const vx_state *s, const char *who, char *err, size_t errlen);

/* The rules every backend relies on for a block list, checked once more where it
** is consumed (a backend may be called without the API layer, by tests and tools):
** count and arrays present, actions valid, a pointer for every drawn block, sizes
** for compressed blocks, uncompressed blocks at least as long as their voxels.
** `who` prefixes the message ("reference", "volchip"). */
bool   vx_block_list_check(const vx_block_geom *g, VXenum format, const vx_block_list *bl,
                           const char *who, char *err, size_t errlen);

/* The codec (see vxuCompressBlock). Decoding never reads past in_bytes and fails
** unless it produces exactly the block's bytes; *why says what was wrong. */
size_t vx_codec_bound(size_t raw_bytes);
bool   vx_codec_compress(VXenum format, size_t nvoxels, const void *raw, void *out,
                         size_t cap, size_t *out_bytes);
bool   vx_codec_decompress(VXenum format, size_t nvoxels, const void *in, size_t in_bytes,
                           void *raw_out, const char **why, size_t *where);

/* Voxel access through a block list: reads uncompressed blocks in place and
** decodes compressed ones into a small cache of `cache_blocks` buffers (so memory
** stays bounded by the blocks in use, never a copy of the volume). */
typedef struct vx_voxel_reader vx_voxel_reader;
vx_voxel_reader *vx_reader_create(const vx_state *s, const vx_block_list *bl,
                                  int cache_blocks, char *err, size_t errlen);
void     vx_reader_destroy(vx_voxel_reader *r);
/* Raw intensity (0..2^bits-1; 12-bit data masked to 12 bits) and index of voxel
** (i,j,k), coordinates clamped to the volume. Skipped blocks read 0. A compressed
** block that fails to decode sets the reader's error (vx_reader_error) and reads 0. */
uint16_t vx_reader_intensity(vx_voxel_reader *r, int i, int j, int k);
uint8_t  vx_reader_index(vx_voxel_reader *r, int i, int j, int k);
bool     vx_reader_skipped(vx_voxel_reader *r, int i, int j, int k);
const char *vx_reader_error(const vx_voxel_reader *r);  /* NULL if none */
/* The fast path for renderers: block b's stored planes (intensities, then the
** index plane at nvox * voxel_bytes), in place for an uncompressed block, the
** decoded cache buffer for a compressed one; NULL for a skipped or malformed
** block (read it as zeros). A cache buffer stays valid until the reader decodes
** another block, i.e. until the next reader call touching a different block when
** cache_blocks is 1. Element (x,y,z) of a block of clipped dims (dx,dy,dz), see
** vx_block_extent, is at x + dx*(y + dy*z). */
const void *vx_reader_block_ptr(vx_voxel_reader *r, int b);
/* Decode block b in full into out (its raw bytes); false with a reason on a
** malformed compressed block. Skipped blocks give zeros. */
bool     vx_reader_block(vx_voxel_reader *r, int b, void *out, char *err, size_t errlen);

#endif
