/*
** traces/apps/mip_angio.c -- maximum intensity projection of an angiogram: a
** procedural 64^3 vessel tree (branching capsules over a faint noisy
** background) stored as compressed blocks, projected with the VX_MAX blend
** equation while the view turns about the body axis. A visibility mask cuts
** away a slab in front ("bone removal"), and the application checks its
** settings back with the vxGet* queries, as a careful viewer does.
**
** usage: mip_angio [--machine M] [--set section.key=value]... [--frames N]
**                  [--capture FILE]
** Prints one line per frame: the checksum of the image it read back. Capture a
** trace with VX_TRACE=file (VX_TRACE_IMAGES=1 stores each frame's image).
** tests/test_capture_replay.c includes this file with TRACE_APP_NO_MAIN defined.
*/
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/voxelator.h"

enum { MIP_N = 64, MIP_W = 64, MIP_H = 64, MIP_FRAMES = 6 };

typedef struct mip_app {
    VXUblocks blocks;
    uint8_t  *mask;             /* one bit per voxel */
    float    *lut;
} mip_app;

static void mip_capsule(uint8_t *v, int n, const double a[3], const double b[3], double r)
{
    double ab[3] = { b[0] - a[0], b[1] - a[1], b[2] - a[2] };
    double l2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    int lo[3], hi[3];
    for (int k = 0; k < 3; k++) {
        lo[k] = (int)floor(fmin(a[k], b[k]) - r - 1);
        hi[k] = (int)ceil(fmax(a[k], b[k]) + r + 1);
        lo[k] = lo[k] < 0 ? 0 : lo[k];
        hi[k] = hi[k] > n - 1 ? n - 1 : hi[k];
    }
    for (int z = lo[2]; z <= hi[2]; z++)
        for (int y = lo[1]; y <= hi[1]; y++)
            for (int x = lo[0]; x <= hi[0]; x++) {
                double p[3] = { x - a[0], y - a[1], z - a[2] };
                double t = l2 > 0 ? (p[0] * ab[0] + p[1] * ab[1] + p[2] * ab[2]) / l2 : 0;
                t = t < 0 ? 0 : t > 1 ? 1 : t;
                double d2 = 0;
                for (int k = 0; k < 3; k++) {
                    double e = p[k] - t * ab[k];
                    d2 += e * e;
                }
                double val = 255 * (1 - (sqrt(d2) - r + 1) / 2);
                val = val < 0 ? 0 : val > 255 ? 255 : val;
                uint8_t *dst = &v[(size_t)x + (size_t)n * ((size_t)y + (size_t)n * (size_t)z)];
                if (val > *dst)
                    *dst = (uint8_t)val;
            }
}

static void mip_tree(uint8_t *v, int n, double p[3], double dir[3], double r, int depth, uint32_t *seed)
{
    if (depth == 0 || r < 0.7)
        return;
    double q[3];
    for (int k = 0; k < 3; k++) {
        q[k] = p[k] + dir[k] * n * 0.22;
        q[k] = q[k] < 2 ? 2 : q[k] > n - 3 ? n - 3 : q[k];
    }
    mip_capsule(v, n, p, q, r);
    for (int c = 0; c < 2; c++) {
        *seed = *seed * 1664525u + 1013904223u;
        double ang = ((*seed >> 8) & 0xffff) / 65536.0 * 6.2831853;
        double nd[3] = { dir[0] + 0.7 * cos(ang), dir[1] + 0.4, dir[2] + 0.7 * sin(ang) };
        double l = sqrt(nd[0] * nd[0] + nd[1] * nd[1] + nd[2] * nd[2]);
        for (int k = 0; k < 3; k++)
            nd[k] /= l;
        mip_tree(v, n, q, nd, r * 0.7, depth - 1, seed);
    }
}

static VXenum mip_setup(mip_app *a)
{
    memset(a, 0, sizeof *a);
    size_t nv = (size_t)MIP_N * MIP_N * MIP_N;
    uint8_t *v = calloc(nv, 1);
    a->mask = calloc((nv + 7) / 8, 1);
    a->lut = malloc(65536 * 4 * sizeof(float));
    if (!v || !a->mask || !a->lut) {
        free(v);
        free(a->mask);
        free(a->lut);
        return VX_OUT_OF_MEMORY;
    }
    uint32_t seed = 12345;
    for (size_t k = 0; k < nv; k++) {
        seed = seed * 1664525u + 1013904223u;
        v[k] = (seed >> 24) < 6 ? (uint8_t)(seed >> 26) : 0;   /* sparse speckle */
    }
    double root[3] = { MIP_N / 2.0, 3, MIP_N / 2.0 }, up[3] = { 0, 1, 0 };
    mip_tree(v, MIP_N, root, up, 3.2, 5, &seed);
    /* The mask hides the slab z > 52 (in front of the tree at frame 0). */
    for (int z = 0; z < MIP_N; z++)
        for (int y = 0; y < MIP_N; y++)
            for (int x = 0; x < MIP_N; x++) {
                size_t i = (size_t)x + (size_t)MIP_N * ((size_t)y + (size_t)MIP_N * (size_t)z);
                if (z <= 52)
                    a->mask[i >> 3] |= (uint8_t)(1u << (i & 7));
            }
    for (int i = 0; i < 65536; i++) {
        float g = (float)((i >> 8) / 255.0);
        a->lut[4 * i] = g;
        a->lut[4 * i + 1] = g;
        a->lut[4 * i + 2] = g * 0.9f + 0.1f * (g > 0);
        a->lut[4 * i + 3] = g;
    }
    VXint block = 32;
    vxGetIntegerv(VX_BLOCK_SIZE, &block);
    VXenum e = vxuBuildBlocks(VX_INTENSITY8, MIP_N, MIP_N, MIP_N, v, NULL, block, &a->blocks);
    free(v);
    if (e == VX_NO_ERROR)
        e = vxuCompressBlocks(&a->blocks);
    if (e != VX_NO_ERROR)
        return e;
    vxVolumeFormat(VX_INTENSITY8);
    vxVolumeSize(MIP_N, MIP_N, MIP_N);
    vxClassifyField(VX_INTENSITY, 8, 8);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 0, 0);
    vxLookupTable(65536, VX_FLOAT, a->lut);
    vxInterpolation(VX_NEAREST);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE);
    vxBlendEquation(VX_MAX);
    vxOrdering(VX_FRONT_TO_BACK);
    vxDisable(VX_EARLY_RAY_TERMINATION);
    vxVisibilityMask(a->mask);
    vxEnable(VX_VISIBILITY_TEST);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-48, 48, -48, 48, 1, 400);
    vxMatrixMode(VX_MODELVIEW);
    return vxGetError();
}

static VXenum mip_frame(mip_app *a, int n, int nframes, uint8_t *rgba)
{
    double c = (MIP_N - 1) / 2.0;
    vxLoadIdentity();
    vxTranslated(0, 0, -200);
    vxRotated(180.0 * n / nframes, 0, 1, 0);
    vxTranslated(-c, -c, -c);
    /* A careful viewer checks its settings back before it draws. */
    VXint eq = 0, nb = 0;
    VXdouble mv[16];
    vxGetIntegerv(VX_BLEND_EQUATION, &eq);
    vxGetIntegerv(VX_NUM_BLOCKS, &nb);
    vxGetDoublev(VX_MODELVIEW_MATRIX, mv);
    vxSampleDistance(n % 2 ? 0.75 : 1.0);
    vxClearColor(0, 0, 0, 0);
    vxClear(VX_COLOR_BUFFER_BIT);
    if (eq == VX_MAX && nb == a->blocks.count)
        vxDrawVolume(a->blocks.count, (const void *const *)a->blocks.blocks, a->blocks.actions,
                     a->blocks.sizes);
    if (rgba)
        vxReadPixels(0, 0, MIP_W, MIP_H, VX_RGBA, VX_UNSIGNED_BYTE, rgba);
    VXenum e = vxGetError();
    vxSwapBuffers();
    return e;
}

static void mip_free(mip_app *a)
{
    vxuFreeBlocks(&a->blocks);
    free(a->mask);
    free(a->lut);
    a->mask = NULL;
    a->lut = NULL;
}

#ifndef TRACE_APP_NO_MAIN
#include "traces/apps/app_main.h"

static VXenum mip_setup_main(void *a) { return mip_setup(a); }
static void mip_free_main(void *a) { mip_free(a); }
static VXenum mip_frame_main(void *a, int n, int nframes, uint8_t *rgba, char *note, size_t len)
{
    (void)note; (void)len;
    return mip_frame(a, n, nframes, rgba);
}

int main(int argc, char **argv)
{
    static mip_app app;
    const app_def d = {"mip_angio", MIP_W, MIP_H, MIP_FRAMES, &app,
                       mip_setup_main, mip_frame_main, mip_free_main, NULL};
    return app_main(argc, argv, &d);
}
#endif
