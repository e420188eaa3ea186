/*
** traces/apps/partial_skip.c -- skip actions: an 80x48x48 volume of blobs in a
** 12-block grid (at the default 32-voxel blocks) is drawn with some blocks
** marked VX_SKIP: the empty ones, found once with vxuMarkEmptyBlocks, and,
** frame by frame, a cut-away that grows from one end, as a viewer peeling the
** volume open would. One block stays compressed, to mix the three actions.
**
** usage: partial_skip [--machine M] [--set section.key=value]... [--frames N]
**                     [--capture FILE]
** Prints one line per frame: the checksum of the image it read back and the
** blocks skipped. Capture a trace with VX_TRACE=file (VX_TRACE_IMAGES=1 stores
** each frame's image).
** tests/test_capture_replay.c includes this file with TRACE_APP_NO_MAIN defined.
*/
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/voxelator.h"

enum { PSK_NX = 80, PSK_NY = 48, PSK_NZ = 48, PSK_W = 64, PSK_H = 64, PSK_FRAMES = 6 };

typedef struct psk_app {
    VXUblocks blocks;
    VXenum   *base;             /* actions after marking the empty blocks */
    VXenum   *act;              /* this frame's actions */
    const void **ptrs;          /* this frame's block pointers and sizes: */
    VXsizei  *sizes;            /* block `packed` is the compressed copy */
    void     *packed_data;
    VXsizei   packed_bytes;
    int       packed;           /* -1: none */
    VXint     block;
    VXsizei   empty;
    float    *lut;
} psk_app;

static void psk_volume(uint8_t *v)
{
    static const double blob[5][4] = { { 12, 20, 24, 9 }, { 30, 28, 20, 10 }, { 50, 18, 26, 8 },
                                       { 66, 30, 22, 7 }, { 40, 10, 36, 6 } };
    for (int z = 0; z < PSK_NZ; z++)
        for (int y = 0; y < PSK_NY; y++)
            for (int x = 0; x < PSK_NX; x++) {
                double val = 0;
                for (int b = 0; b < 5; b++) {
                    double dx = x - blob[b][0], dy = y - blob[b][1], dz = z - blob[b][2];
                    double r = sqrt(dx * dx + dy * dy + dz * dz) / blob[b][3];
                    if (r < 1)
                        val += 220 * (1 - r * r);
                }
                /* The top slab (y >= 40) is empty: vxuMarkEmptyBlocks finds nothing
                ** there only if the whole block is, so most blocks stay. */
                if (y >= 40)
                    val = 0;
                v[(size_t)x + (size_t)PSK_NX * ((size_t)y + (size_t)PSK_NY * (size_t)z)] =
                    (uint8_t)(val > 255 ? 255 : val);
            }
}

static VXenum psk_setup(psk_app *a)
{
    memset(a, 0, sizeof *a);
    size_t nv = (size_t)PSK_NX * PSK_NY * PSK_NZ;
    uint8_t *v = malloc(nv);
    a->lut = malloc(65536 * 4 * sizeof(float));
    if (!v || !a->lut) {
        free(v);
        free(a->lut);
        return VX_OUT_OF_MEMORY;
    }
    psk_volume(v);
    for (int i = 0; i < 65536; i++) {
        double t = (i >> 8) / 255.0;
        a->lut[4 * i] = (float)t;
        a->lut[4 * i + 1] = (float)(0.4 + 0.6 * t * t);
        a->lut[4 * i + 2] = (float)(1 - t);
        a->lut[4 * i + 3] = (float)(t < 0.1 ? 0 : 0.15 * t);
    }
    a->block = 32;
    vxGetIntegerv(VX_BLOCK_SIZE, &a->block);
    VXenum e = vxuBuildBlocks(VX_INTENSITY8, PSK_NX, PSK_NY, PSK_NZ, v, NULL, a->block, &a->blocks);
    free(v);
    if (e != VX_NO_ERROR)
        return e;
    vxVolumeFormat(VX_INTENSITY8);
    vxVolumeSize(PSK_NX, PSK_NY, PSK_NZ);
    vxClassifyField(VX_INTENSITY, 8, 8);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 0, 0);
    vxLookupTable(65536, VX_FLOAT, a->lut);
    /* Empty blocks under this classification are skipped for good. */
    e = vxuMarkEmptyBlocks(&a->blocks, 0.0, &a->empty);
    if (e != VX_NO_ERROR)
        return e;
    a->base = malloc((size_t)a->blocks.count * sizeof *a->base);
    a->act = malloc((size_t)a->blocks.count * sizeof *a->act);
    if (!a->base || !a->act)
        return VX_OUT_OF_MEMORY;
    memcpy(a->base, a->blocks.actions, (size_t)a->blocks.count * sizeof *a->base);
    /* The last block that is drawn travels compressed. */
    size_t nb = (size_t)a->blocks.count;
    a->ptrs = malloc(nb * sizeof *a->ptrs);
    a->sizes = malloc(nb * sizeof *a->sizes);
    if (!a->ptrs || !a->sizes)
        return VX_OUT_OF_MEMORY;
    a->packed = -1;
    for (int b = a->blocks.count - 1; b >= 0 && a->packed < 0; b--)
        if (a->base[b] != VX_SKIP)
            a->packed = b;
    for (size_t b = 0; b < nb; b++) {
        a->ptrs[b] = a->blocks.blocks[b];
        a->sizes[b] = a->blocks.sizes[b];
    }
    if (a->packed >= 0) {
        int b = a->packed;
        size_t raw = vxuBlockBytes(VX_INTENSITY8, PSK_NX, PSK_NY, PSK_NZ, a->block, b);
        size_t cap = vxuCompressBound(raw), got = 0;
        a->packed_data = malloc(cap);
        if (!a->packed_data)
            return VX_OUT_OF_MEMORY;
        e = vxuCompressBlock(VX_INTENSITY8, (VXsizei)raw, a->blocks.blocks[b], a->packed_data, cap, &got);
        if (e != VX_NO_ERROR)
            return e;
        a->packed_bytes = (VXsizei)got;
        a->ptrs[b] = a->packed_data;
        a->sizes[b] = a->packed_bytes;
        a->base[b] = VX_RENDER_COMPRESSED;
    }
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    vxOrdering(VX_BACK_TO_FRONT);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-50, 50, -50, 50, 1, 300);
    vxMatrixMode(VX_MODELVIEW);
    vxViewport(0, 0, PSK_W, PSK_H);
    return vxGetError();
}

/* Frame n: the cut-away covers the first n * nx / (nframes - 1) voxels in x;
** blocks entirely inside it are skipped. Returns the count skipped in *skipped. */
static VXenum psk_frame(psk_app *a, int n, int nframes, uint8_t *rgba, int *skipped)
{
    int cut = nframes > 1 ? n * PSK_NX / (nframes - 1) : 0;
    int nbx = a->blocks.nbx;
    int count = 0;
    for (int b = 0; b < a->blocks.count; b++) {
        int bx = b % nbx;
        int x1 = (bx + 1) * a->block;
        a->act[b] = x1 <= cut ? VX_SKIP : a->base[b];
        count += a->act[b] == VX_SKIP;
    }
    if (skipped)
        *skipped = count;
    vxLoadIdentity();
    vxTranslated(0, 0, -150);
    vxRotated(30, 1, 0, 0);
    vxRotated(35 - 6 * n, 0, 1, 0);
    vxTranslated(-PSK_NX / 2.0, -PSK_NY / 2.0, -PSK_NZ / 2.0);
    vxClearColor(0, 0, 0, 0);
    vxClear(VX_COLOR_BUFFER_BIT);
    vxDrawVolume(a->blocks.count, a->ptrs, a->act, a->sizes);
    if (rgba)
        vxReadPixels(0, 0, PSK_W, PSK_H, VX_RGBA, VX_UNSIGNED_BYTE, rgba);
    VXenum e = vxGetError();
    vxSwapBuffers();
    return e;
}

static void psk_free(psk_app *a)
{
    vxuFreeBlocks(&a->blocks);
    free(a->base);
    free(a->act);
    free(a->lut);
    free(a->ptrs);
    free(a->sizes);
    free(a->packed_data);
    a->ptrs = NULL;
    a->sizes = NULL;
    a->packed_data = NULL;
    a->base = a->act = NULL;
    a->lut = NULL;
}

#ifndef TRACE_APP_NO_MAIN
#include "traces/apps/app_main.h"

static VXenum psk_setup_main(void *a) { return psk_setup(a); }
static void psk_free_main(void *a) { psk_free(a); }
static VXenum psk_frame_main(void *a, int n, int nframes, uint8_t *rgba, char *note, size_t len)
{
    int skipped = 0;
    VXenum e = psk_frame(a, n, nframes, rgba, &skipped);
    snprintf(note, len, ", %d blocks skipped", skipped);
    return e;
}

static void psk_describe(void *v)
{
    psk_app *a = v;
    printf("%d blocks of edge %d, %d empty\n", a->blocks.count, a->block, a->empty);
}

int main(int argc, char **argv)
{
    static psk_app app;
    const app_def d = {"partial_skip", PSK_W, PSK_H, PSK_FRAMES, &app,
                       psk_setup_main, psk_frame_main, psk_free_main, psk_describe};
    return app_main(argc, argv, &d);
}
#endif
