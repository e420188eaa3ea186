/*
** traces/apps/ct_viewer.c -- a rotating CT viewer, written as an application
** would be, against the public API only. A procedural 48^3 "head" (skin,
** skull, brain with texture, two ventricles) is classified by intensity and
** gradient magnitude (surfaces light up), shaded by two lights, and composited
** front to back while the camera orbits it in perspective.
**
** usage: ct_viewer [--machine M] [--set section.key=value]... [--frames N]
**                  [--capture FILE]
** Prints one line per frame: the checksum of the image it read back. Capture a
** trace with VX_TRACE=file (VX_TRACE_IMAGES=1 stores each frame's image), or
** with --capture, which brackets the run with vxBeginCapture/vxEndCapture.
** tests/test_capture_replay.c includes this file with TRACE_APP_NO_MAIN defined.
*/
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "api/voxelator.h"

enum { CTV_N = 48, CTV_W = 64, CTV_H = 64, CTV_FRAMES = 6 };

typedef struct ctv_app {
    VXUblocks blocks;
    float    *lut;              /* 65536 RGBA: (intensity << 8) | gradient */
} ctv_app;

static double ctv_smooth(double e0, double e1, double x)
{
    double t = (x - e0) / (e1 - e0);
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    return t * t * (3 - 2 * t);
}

/* Deterministic texture in [0,1). */
static double ctv_noise(int x, int y, int z)
{
    uint32_t h = (uint32_t)x * 73856093u ^ (uint32_t)y * 19349663u ^ (uint32_t)z * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return (h & 0xffff) / 65536.0;
}

static void ctv_volume(uint8_t *v, int n)
{
    double c = (n - 1) / 2.0, h = n / 2.0;
    for (int z = 0; z < n; z++)
        for (int y = 0; y < n; y++)
            for (int x = 0; x < n; x++) {
                double px = (x - c) / h / 0.80, py = (y - c) / h / 0.95, pz = (z - c) / h / 0.85;
                double r = sqrt(px * px + py * py + pz * pz);
                double skin = 1 - ctv_smooth(0.95, 1.02, r);
                double bone = ctv_smooth(0.82, 0.86, r) * (1 - ctv_smooth(0.90, 0.94, r));
                double brain = 1 - ctv_smooth(0.78, 0.82, r);
                double vx = fabs((x - c) / h) - 0.18, vy = (y - c) / h, vz = (z - c) / h;
                double vent = 1 - ctv_smooth(0.8, 1.1, sqrt(vx * vx / 0.012 + vy * vy / 0.08 + vz * vz / 0.03));
                double val = 60 * skin + 170 * bone + 45 * brain * (1 - bone) +
                             14 * brain * (ctv_noise(x / 3, y / 3, z / 3) - 0.5) - 50 * vent * brain;
                v[(size_t)x + (size_t)n * ((size_t)y + (size_t)n * (size_t)z)] =
                    (uint8_t)(val <= 0 ? 0 : val >= 255 ? 255 : val + 0.5);
            }
}

/* Skin faint and reddish, brain grey, bone white and opaque; opacity grows with
** the gradient so that boundaries stand out. */
static void ctv_table(float *lut)
{
    for (int i = 0; i < 256; i++)
        for (int g = 0; g < 256; g++) {
            float *e = &lut[4 * (i * 256 + g)];
            double gw = 0.25 + 0.75 * g / 255.0, a = 0;
            double rgb[3] = { 0, 0, 0 };
            if (i > 40 && i < 90) {
                a = 0.03;
                rgb[0] = 0.9; rgb[1] = 0.6; rgb[2] = 0.5;
            } else if (i >= 90 && i < 150) {
                a = 0.05;
                rgb[0] = 0.7; rgb[1] = 0.7; rgb[2] = 0.75;
            } else if (i >= 150) {
                a = 0.6;
                rgb[0] = rgb[1] = rgb[2] = 0.95;
            }
            e[0] = (float)rgb[0];
            e[1] = (float)rgb[1];
            e[2] = (float)rgb[2];
            e[3] = (float)(a * gw);
        }
}

/* Builds the volume for the current context (its block edge). VX_NO_ERROR or why not. */
static VXenum ctv_setup(ctv_app *a)
{
    memset(a, 0, sizeof *a);
    uint8_t *v = malloc((size_t)CTV_N * CTV_N * CTV_N);
    a->lut = malloc(65536 * 4 * sizeof(float));
    if (!v || !a->lut) {
        free(v);
        free(a->lut);
        return VX_OUT_OF_MEMORY;
    }
    ctv_volume(v, CTV_N);
    ctv_table(a->lut);
    VXint block = 32;
    vxGetIntegerv(VX_BLOCK_SIZE, &block);
    VXenum e = vxuBuildBlocks(VX_INTENSITY8, CTV_N, CTV_N, CTV_N, v, NULL, block, &a->blocks);
    free(v);
    if (e != VX_NO_ERROR) {
        free(a->lut);
        a->lut = NULL;
        return e;
    }
    /* State that never changes: set once, before the first frame. */
    vxVolumeFormat(VX_INTENSITY8);
    vxVolumeSize(CTV_N, CTV_N, CTV_N);
    vxVolumeSpacing(1.0, 1.0, 1.0);
    vxClassifyField(VX_INTENSITY, 8, 8);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 8, 0);
    vxGradientf(VX_GRADIENT_MAGNITUDE_SCALE, 3.0);
    vxLookupTable(65536, VX_FLOAT, a->lut);
    vxSampleDistance(0.8);
    vxClassifyf(VX_LUT_REFERENCE_DISTANCE, 1.0);
    vxOrdering(VX_FRONT_TO_BACK);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    static const float d0[4] = { 0.85f, 0.85f, 0.8f, 1 }, p0[4] = { 0.4f, 0.5f, 1.0f, 0 };
    static const float d1[4] = { 0.25f, 0.3f, 0.4f, 1 }, p1[4] = { -0.8f, -0.2f, 0.6f, 0 };
    static const float amb[4] = { 0.2f, 0.2f, 0.2f, 1 }, spec[4] = { 0.4f, 0.4f, 0.4f, 1 };
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();               /* lights in eye space: they follow the camera */
    vxLightfv(VX_LIGHT0, VX_DIFFUSE, d0);
    vxLightfv(VX_LIGHT0, VX_POSITION, p0);
    vxLightfv(VX_LIGHT0 + 1, VX_DIFFUSE, d1);
    vxLightfv(VX_LIGHT0 + 1, VX_POSITION, p1);
    vxLightModelfv(VX_LIGHT_MODEL_AMBIENT, amb);
    vxMaterialfv(VX_SPECULAR, spec);
    vxMaterialf(VX_SHININESS, 24);
    vxEnable(VX_LIGHT0);
    vxEnable(VX_LIGHT0 + 1);
    vxEnable(VX_LIGHTING);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxFrustum(-0.55, 0.55, -0.55, 0.55, 1.5, 6.0);
    vxMatrixMode(VX_MODELVIEW);
    return vxGetError();
}

/* Frame n of nframes: one turn of the orbit; reads the image back into rgba
** (CTV_W*CTV_H*4 bytes, may be NULL) and ends with vxSwapBuffers. */
static VXenum ctv_frame(ctv_app *a, int n, int nframes, uint8_t *rgba)
{
    double c = (CTV_N - 1) / 2.0;
    vxClearColor(0.02f, 0.02f, 0.05f, 0);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    vxLoadIdentity();
    vxTranslated(0, 0, -2.3);
    vxRotated(15, 1, 0, 0);
    vxRotated(360.0 * n / nframes, 0, 1, 0);
    vxScaled(1.0 / CTV_N, 1.0 / CTV_N, 1.0 / CTV_N);
    vxTranslated(-c, -c, -c);
    vxDrawVolume(a->blocks.count, (const void *const *)a->blocks.blocks, a->blocks.actions,
                 a->blocks.sizes);
    if (rgba)
        vxReadPixels(0, 0, CTV_W, CTV_H, VX_RGBA, VX_UNSIGNED_BYTE, rgba);
    VXenum e = vxGetError();
    vxSwapBuffers();
    return e;
}

static void ctv_free(ctv_app *a)
{
    vxuFreeBlocks(&a->blocks);
    free(a->lut);
    a->lut = NULL;
}

#ifndef TRACE_APP_NO_MAIN
#include "traces/apps/app_main.h"

static VXenum ctv_setup_main(void *a) { return ctv_setup(a); }
static void ctv_free_main(void *a) { ctv_free(a); }
static VXenum ctv_frame_main(void *a, int n, int nframes, uint8_t *rgba, char *note, size_t len)
{
    (void)note; (void)len;
    return ctv_frame(a, n, nframes, rgba);
}

int main(int argc, char **argv)
{
    static ctv_app app;
    const app_def d = {"ct_viewer", CTV_W, CTV_H, CTV_FRAMES, &app,
                       ctv_setup_main, ctv_frame_main, ctv_free_main, NULL};
    return app_main(argc, argv, &d);
}
#endif
