/*
** tests/fuzz/fuzz_codec.c -- libFuzzer harness for the block codec
** (api/vx_blocks.h, vxuCompressBlock / vxuDecompressBlock).
**
**   make fuzz && build-fuzz/fuzz_codec tests/fuzz/codec
**
** Input: byte 0 picks the voxel format (low 3 bits, one of six, 6 and 7 an
** unknown format), bytes 1-2 the voxel count (little-endian, low 13 bits,
** 1..8192: a 16^3 block and more, small enough to run fast), the
** rest is a compressed stream. Checked, each an abort when broken:
** - decoding arbitrary bytes never reads or writes out of bounds (ASan: the
**   output buffer is exactly the block's raw size) and never "succeeds" on an
**   unknown format;
** - the public call and the codec agree on every stream;
** - a stream that decodes re-encodes to a stream that decodes to the same
**   voxels, within vxuCompressBound, and that re-encoding is canonical
**   (encoding its voxels again gives the same bytes);
** - the stream's bytes taken as raw voxels encode and decode back to themselves.
*/
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/voxelator.h"
#include "api/vx_blocks.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const VXenum fz_formats[8] = {
    VX_INTENSITY8, VX_INTENSITY12, VX_INTENSITY16,
    VX_INTENSITY8_INDEX8, VX_INTENSITY12_INDEX8, VX_INTENSITY16_INDEX8,
    0, 0x1234,
};

static void fz_die(const char *what, VXenum fmt, size_t nvox)
{
    fprintf(stderr, "fuzz_codec: format 0x%x, %zu voxels: %s\n", (unsigned)fmt, nvox, what);
    abort();
}

/* Encode raw (nvox voxels) and check the encoding round-trips and is canonical. */
static void fz_encode_back(VXenum fmt, size_t nvox, const uint8_t *raw, size_t rawb)
{
    size_t cap = vxuCompressBound(rawb), n = 0, n2 = 0;
    uint8_t *enc = malloc(cap), *dec = malloc(rawb), *enc2 = malloc(cap);
    if (!enc || !dec || !enc2)
        goto out;
    if (vxuCompressBlock(fmt, (VXsizei)nvox, raw, enc, cap, &n) != VX_NO_ERROR)
        fz_die("encoding failed within vxuCompressBound", fmt, nvox);
    if (n > cap)
        fz_die("encoding longer than its capacity", fmt, nvox);
    if (vxuDecompressBlock(fmt, (VXsizei)nvox, enc, n, dec, rawb) != VX_NO_ERROR) {
        fprintf(stderr, "%s\n", vxuErrorDetail());
        fz_die("an encoding does not decode", fmt, nvox);
    }
    /* 12-bit data keeps all 16 bits through the codec: compare every byte. */
    if (memcmp(dec, raw, rawb) != 0)
        fz_die("an encoding decodes to other voxels", fmt, nvox);
    if (!vx_codec_compress(fmt, nvox, dec, enc2, cap, &n2) || n2 != n || memcmp(enc, enc2, n) != 0)
        fz_die("encoding the same voxels twice gave different streams", fmt, nvox);
    /* One byte short of the encoding is too small (the size is exact). */
    if (n > 0 && vx_codec_compress(fmt, nvox, raw, enc2, n - 1, &n2))
        fz_die("encoding fit a capacity smaller than its length", fmt, nvox);
out:
    free(enc);
    free(dec);
    free(enc2);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 3)
        return 0;
    VXenum fmt = fz_formats[data[0] & 7];
    size_t nvox = 1 + (size_t)((data[1] | (data[2] << 8)) & 0x1fff);
    const uint8_t *in = data + 3;
    size_t inb = size - 3;
    size_t rawb = vx_format_raw_bytes(fmt, nvox);

    if (rawb == 0) {
        /* Unknown format: both layers refuse, without touching a buffer. */
        uint8_t one;
        const char *why = NULL;
        if (vx_codec_decompress(fmt, nvox, in, inb, &one, &why, NULL) || !why)
            fz_die("decoded a block of an unknown format", fmt, nvox);
        if (vxuDecompressBlock(fmt, (VXsizei)nvox, in, inb, &one, 1) == VX_NO_ERROR)
            fz_die("vxuDecompressBlock took an unknown format", fmt, nvox);
        return 0;
    }
    uint8_t *raw = malloc(rawb);
    if (!raw)
        return 0;
    const char *why = NULL;
    size_t where = 0;
    bool ok = vx_codec_decompress(fmt, nvox, in, inb, raw, &why, &where);
    if (!ok && (!why || where > inb))
        fz_die("a failed decode gave no reason or a position outside the stream", fmt, nvox);
    /* The public call: same verdict (it needs a non-NULL input pointer). */
    uint8_t *raw2 = malloc(rawb);
    if (raw2 && inb > 0) {
        VXenum e = vxuDecompressBlock(fmt, (VXsizei)nvox, in, inb, raw2, rawb);
        if ((e == VX_NO_ERROR) != ok)
            fz_die("vxuDecompressBlock and the codec disagree on a stream", fmt, nvox);
        if (ok && memcmp(raw, raw2, rawb) != 0)
            fz_die("vxuDecompressBlock and the codec decode different voxels", fmt, nvox);
        if (rawb > 1 && vxuDecompressBlock(fmt, (VXsizei)nvox, in, inb, raw2, rawb - 1) == VX_NO_ERROR)
            fz_die("vxuDecompressBlock wrote into a buffer too small for the block", fmt, nvox);
    }
    free(raw2);
    if (ok)
        fz_encode_back(fmt, nvox, raw, rawb);

    /* The stream's bytes, cycled, as raw voxels. */
    if (inb > 0) {
        for (size_t k = 0; k < rawb; k++)
            raw[k] = in[k % inb];
        fz_encode_back(fmt, nvox, raw, rawb);
    }
    free(raw);
    return 0;
}
