/*
** traces/apps/mixed_geometry.c -- opaque geometry and a volume in one image,
** merged by the depth test: a lit floor (a triangle strip) and a lit box (flat
** shaded triangles) are drawn first, writing depth; then a labelled 40^3
** volume (8-bit intensity plus an 8-bit index: a "tumour" inside "tissue") is
** classified by label and intensity and composited, depth-tested against the
** geometry, while the camera swings around the scene in perspective.
**
** usage: mixed_geometry [--machine M] [--set section.key=value]... [--frames N]
**                       [--capture FILE]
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

enum { MXG_N = 40, MXG_W = 64, MXG_H = 64, MXG_FRAMES = 5, MXG_BOX = 36 };

typedef struct mxg_app {
    VXUblocks blocks;
    float    *lut;
    float     floor_pos[12], floor_nrm[12], floor_col[16];
    float     box_pos[MXG_BOX * 3], box_nrm[MXG_BOX * 3], box_col[MXG_BOX * 4];
} mxg_app;

static void mxg_volume(uint8_t *v, uint8_t *lab, int n)
{
    double c = (n - 1) / 2.0;
    for (int z = 0; z < n; z++)
        for (int y = 0; y < n; y++)
            for (int x = 0; x < n; x++) {
                size_t i = (size_t)x + (size_t)n * ((size_t)y + (size_t)n * (size_t)z);
                double dx = (x - c) / c, dy = (y - c) / c, dz = (z - c) / c;
                double r = sqrt(dx * dx + dy * dy + dz * dz);
                double tx = dx - 0.25, ty = dy + 0.1, tz = dz;
                double rt = sqrt(tx * tx + ty * ty + tz * tz);
                double val = r < 0.95 ? 90 + 60 * (1 - r) + 20 * sin(7 * dx) * cos(5 * dy) : 0;
                v[i] = (uint8_t)(val < 0 ? 0 : val > 255 ? 255 : val);
                lab[i] = (uint8_t)(r >= 0.95 ? 0 : rt < 0.3 ? 2 : 1);
            }
}

/* Index (label) in the high byte, intensity in the low byte. */
static void mxg_table(float *lut)
{
    for (int label = 0; label < 256; label++)
        for (int i = 0; i < 256; i++) {
            float *e = &lut[4 * (label * 256 + i)];
            double t = i / 255.0;
            if (label == 1) {
                e[0] = 0.8f; e[1] = 0.55f; e[2] = 0.45f;
                e[3] = (float)(0.04 * t);
            } else if (label == 2) {
                e[0] = 1.0f; e[1] = 0.2f; e[2] = 0.1f;
                e[3] = (float)(0.3 + 0.5 * t);
            } else {
                e[0] = e[1] = e[2] = e[3] = 0;
            }
        }
}

static void mxg_vertex(float *pos, float *nrm, float *col, int k, double x, double y, double z,
                       double nx, double ny, double nz, double r, double g, double b)
{
    pos[3 * k] = (float)x; pos[3 * k + 1] = (float)y; pos[3 * k + 2] = (float)z;
    nrm[3 * k] = (float)nx; nrm[3 * k + 1] = (float)ny; nrm[3 * k + 2] = (float)nz;
    col[4 * k] = (float)r; col[4 * k + 1] = (float)g; col[4 * k + 2] = (float)b; col[4 * k + 3] = 1;
}

/* A floor under the volume and a box beside it, in voxel units. */
static void mxg_geometry(mxg_app *a)
{
    static const double fc[4][2] = { { -20, -20 }, { 60, -20 }, { -20, 60 }, { 60, 60 } };
    for (int k = 0; k < 4; k++)
        mxg_vertex(a->floor_pos, a->floor_nrm, a->floor_col, k, fc[k][0], -2, fc[k][1], 0, 1, 0,
                   0.3, 0.35 + 0.1 * (k & 1), 0.45);
    /* Six faces of two triangles; corners of the box [44,56] x [-2,14] x [10,22]. */
    static const int faces[6][4][3] = {
        { { 0, 0, 0 }, { 1, 0, 0 }, { 1, 1, 0 }, { 0, 1, 0 } },
        { { 0, 0, 1 }, { 0, 1, 1 }, { 1, 1, 1 }, { 1, 0, 1 } },
        { { 0, 0, 0 }, { 0, 1, 0 }, { 0, 1, 1 }, { 0, 0, 1 } },
        { { 1, 0, 0 }, { 1, 0, 1 }, { 1, 1, 1 }, { 1, 1, 0 } },
        { { 0, 0, 0 }, { 0, 0, 1 }, { 1, 0, 1 }, { 1, 0, 0 } },
        { { 0, 1, 0 }, { 1, 1, 0 }, { 1, 1, 1 }, { 0, 1, 1 } },
    };
    static const double normals[6][3] = { { 0, 0, -1 }, { 0, 0, 1 }, { -1, 0, 0 },
                                          { 1, 0, 0 }, { 0, -1, 0 }, { 0, 1, 0 } };
    static const int tri[6] = { 0, 1, 2, 0, 2, 3 };
    int k = 0;
    for (int f = 0; f < 6; f++)
        for (int t = 0; t < 6; t++) {
            const int *c = faces[f][tri[t]];
            mxg_vertex(a->box_pos, a->box_nrm, a->box_col, k++, 44 + 12 * c[0], -2 + 16 * c[1],
                       10 + 12 * c[2], normals[f][0], normals[f][1], normals[f][2], 0.2, 0.5, 0.85);
        }
}

static VXenum mxg_setup(mxg_app *a)
{
    memset(a, 0, sizeof *a);
    size_t nv = (size_t)MXG_N * MXG_N * MXG_N;
    uint8_t *v = malloc(nv), *lab = malloc(nv);
    a->lut = malloc(65536 * 4 * sizeof(float));
    if (!v || !lab || !a->lut) {
        free(v);
        free(lab);
        free(a->lut);
        return VX_OUT_OF_MEMORY;
    }
    mxg_volume(v, lab, MXG_N);
    mxg_table(a->lut);
    mxg_geometry(a);
    VXint block = 32;
    vxGetIntegerv(VX_BLOCK_SIZE, &block);
    VXenum e = vxuBuildBlocks(VX_INTENSITY8_INDEX8, MXG_N, MXG_N, MXG_N, v, lab, block, &a->blocks);
    free(v);
    free(lab);
    if (e != VX_NO_ERROR)
        return e;
    vxVolumeFormat(VX_INTENSITY8_INDEX8);
    vxVolumeSize(MXG_N, MXG_N, MXG_N);
    vxClassifyField(VX_INDEX, 8, 8);
    vxClassifyField(VX_INTENSITY, 8, 0);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 0, 0);
    vxLookupTable(65536, VX_FLOAT, a->lut);
    static const float dif[4] = { 0.9f, 0.9f, 0.85f, 1 }, pos[4] = { 0.3f, 1.0f, 0.6f, 0 };
    static const float amb[4] = { 0.25f, 0.25f, 0.3f, 1 }, spec[4] = { 0.3f, 0.3f, 0.3f, 1 };
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxLightfv(VX_LIGHT0, VX_DIFFUSE, dif);
    vxLightfv(VX_LIGHT0, VX_POSITION, pos);
    vxLightModelfv(VX_LIGHT_MODEL_AMBIENT, amb);
    vxMaterialfv(VX_SPECULAR, spec);
    vxMaterialf(VX_SHININESS, 16);
    vxEnable(VX_LIGHT0);
    vxEnable(VX_COLOR_MATERIAL);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxFrustum(-1, 1, -1, 1, 2, 300);
    vxMatrixMode(VX_MODELVIEW);
    return vxGetError();
}

static VXenum mxg_frame(mxg_app *a, int n, int nframes, uint8_t *rgba)
{
    double c = (MXG_N - 1) / 2.0;
    vxLoadIdentity();
    vxTranslated(0, 0, -110);
    vxRotated(20, 1, 0, 0);
    vxRotated(-40 + 80.0 * n / nframes, 0, 1, 0);
    vxTranslated(-c, -c, -c);
    vxClearColor(0.05f, 0.05f, 0.08f, 1);
    vxClearDepth(1.0);
    vxDepthMask(VX_TRUE);           /* the last frame left it off: a clear obeys it */
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    /* Opaque geometry first: lit, depth written. */
    vxEnable(VX_DEPTH_TEST);
    vxDepthFunc(VX_LESS);
    vxDisable(VX_BLEND);
    vxEnable(VX_LIGHTING);
    vxShadeModel(VX_SMOOTH);
    vxDrawTriangles(VX_TRIANGLE_STRIP, 4, a->floor_pos, a->floor_nrm, a->floor_col);
    vxShadeModel(VX_FLAT);
    vxPushMatrix();
    vxTranslated(0, 0, 2.0 * n);        /* the box slides towards the viewer */
    vxDrawTriangles(VX_TRIANGLES, MXG_BOX, a->box_pos, a->box_nrm, a->box_col);
    vxPopMatrix();
    /* Then the volume, depth-tested against it, not writing depth. */
    vxDisable(VX_LIGHTING);
    vxEnable(VX_BLEND);
    vxDepthMask(VX_FALSE);
    vxOrdering(VX_BACK_TO_FRONT);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    vxDrawVolume(a->blocks.count, (const void *const *)a->blocks.blocks, a->blocks.actions,
                 a->blocks.sizes);
    if (rgba)
        vxReadPixels(0, 0, MXG_W, MXG_H, VX_RGBA, VX_UNSIGNED_BYTE, rgba);
    VXenum e = vxGetError();
    vxSwapBuffers();
    return e;
}

static void mxg_free(mxg_app *a)
{
    vxuFreeBlocks(&a->blocks);
    free(a->lut);
    a->lut = NULL;
}

#ifndef TRACE_APP_NO_MAIN
#include "traces/apps/app_main.h"

static VXenum mxg_setup_main(void *a) { return mxg_setup(a); }
static void mxg_free_main(void *a) { mxg_free(a); }
static VXenum mxg_frame_main(void *a, int n, int nframes, uint8_t *rgba, char *note, size_t len)
{
    (void)note; (void)len;
    return mxg_frame(a, n, nframes, rgba);
}

int main(int argc, char **argv)
{
    static mxg_app app;
    const app_def d = {"mixed_geometry", MXG_W, MXG_H, MXG_FRAMES, &app,
                       mxg_setup_main, mxg_frame_main, mxg_free_main, NULL};
    return app_main(argc, argv, &d);
}
#endif
