/*
** traces/apps/classify_edit.c -- interactive classification, as a user editing
** a transfer function would drive it: the camera stays put while, between
** frames, the application moves an opacity window across the intensities,
** replaces part of the LUT (float and byte tables), moves and recolours the
** light and changes the material. The 40^3 volume is 12-bit data (the low 12
** bits of 16-bit words) of nested soft shells; the LUT is indexed by the 12-bit
** intensity alone, so each edit replaces only its first 4096 entries.
**
** usage: classify_edit [--machine M] [--set section.key=value]... [--frames N]
**                      [--capture FILE]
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

enum { CLE_N = 40, CLE_W = 64, CLE_H = 64, CLE_FRAMES = 6, CLE_LUT = 4096 };

typedef struct cle_app {
    VXUblocks blocks;
    float    *lut;              /* CLE_LUT RGBA floats, edited between frames */
    uint8_t  *lut8;             /* a byte patch over the lowest entries */
} cle_app;

static void cle_volume(uint16_t *v, int n)
{
    double c = (n - 1) / 2.0;
    for (int z = 0; z < n; z++)
        for (int y = 0; y < n; y++)
            for (int x = 0; x < n; x++) {
                double dx = (x - c) / c, dy = (y - c) / c, dz = (z - c) / c;
                double r = sqrt(dx * dx + 1.3 * dy * dy + 0.8 * dz * dz);
                double shells = 0.5 + 0.5 * cos(r * 14.0);
                double val = r < 1 ? 4095 * (1 - r) * (0.35 + 0.65 * shells) : 0;
                /* High bits set on purpose: a 12-bit format must ignore them. */
                v[(size_t)x + (size_t)n * ((size_t)y + (size_t)n * (size_t)z)] =
                    (uint16_t)((uint16_t)val | 0xA000);
            }
}

/* The LUT for an opacity window centred on `centre` (0..1 of the 12-bit range). */
static void cle_window(float *lut, double centre, double width, double hue)
{
    for (int i = 0; i < CLE_LUT; i++) {
        double t = i / (CLE_LUT - 1.0), a = 1 - fabs(t - centre) / width;
        float *e = &lut[4 * (size_t)i];
        /* An editor's palette has 8-bit steps. */
        e[0] = (float)(floor(255 * (0.5 + 0.5 * cos(6.2832 * (t + hue)))) / 255);
        e[1] = (float)(floor(255 * (0.5 + 0.5 * cos(6.2832 * (t + hue + 0.33)))) / 255);
        e[2] = (float)(floor(255 * (0.5 + 0.5 * cos(6.2832 * (t + hue + 0.67)))) / 255);
        e[3] = (float)(a < 0 ? 0 : floor(255 * 0.35 * a * a) / 255);
    }
}

static VXenum cle_setup(cle_app *a)
{
    memset(a, 0, sizeof *a);
    uint16_t *v = malloc((size_t)CLE_N * CLE_N * CLE_N * sizeof *v);
    a->lut = malloc((size_t)CLE_LUT * 4 * sizeof(float));
    a->lut8 = malloc(1024 * 4);
    if (!v || !a->lut || !a->lut8) {
        free(v);
        free(a->lut);
        free(a->lut8);
        return VX_OUT_OF_MEMORY;
    }
    cle_volume(v, CLE_N);
    VXint block = 32;
    vxGetIntegerv(VX_BLOCK_SIZE, &block);
    VXenum e = vxuBuildBlocks(VX_INTENSITY12, CLE_N, CLE_N, CLE_N, v, NULL, block, &a->blocks);
    free(v);
    if (e != VX_NO_ERROR)
        return e;
    VXint lut_size = 0;
    vxGetIntegerv(VX_LUT_SIZE, &lut_size);
    if (lut_size < CLE_LUT)
        return VX_INVALID_VALUE;
    /* The entries past the first 4096 are never indexed: zero them once. */
    float *zero = calloc((size_t)lut_size * 4, sizeof *zero);
    if (!zero)
        return VX_OUT_OF_MEMORY;
    vxLookupTable(lut_size, VX_FLOAT, zero);
    free(zero);
    vxVolumeFormat(VX_INTENSITY12);
    vxVolumeSize(CLE_N, CLE_N, CLE_N);
    vxVolumeSpacing(1.0, 1.2, 1.0);
    vxClassifyField(VX_INTENSITY, 12, 0);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 0, 0);
    vxSampleDistance(1.0);
    vxOrdering(VX_BACK_TO_FRONT);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    vxEnable(VX_LIGHTING);
    vxEnable(VX_LIGHT0);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-30, 30, -30, 30, 10, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxTranslated(0, 0, -100);
    vxRotated(25, 1, 0, 0);
    vxRotated(-30, 0, 1, 0);
    vxTranslated(-(CLE_N - 1) / 2.0, -(CLE_N - 1) * 1.2 / 2.0, -(CLE_N - 1) / 2.0);
    return vxGetError();
}

/* Frame n: the edits of this frame, the draw, the read-back, the swap. */
static VXenum cle_frame(cle_app *a, int n, int nframes, uint8_t *rgba)
{
    double t = nframes > 1 ? (double)n / (nframes - 1) : 0;
    cle_window(a->lut, 0.2 + 0.6 * t, 0.18, 0.1 * n);
    vxLookupTable(CLE_LUT, VX_FLOAT, a->lut);
    if (n % 2 == 1) {
        /* A byte-table patch over the lowest intensities: they glow red. */
        for (int k = 0; k < 1024; k++) {
            a->lut8[4 * k] = 255;
            a->lut8[4 * k + 1] = (uint8_t)(k / 8);
            a->lut8[4 * k + 2] = 0;
            a->lut8[4 * k + 3] = (uint8_t)(k > 200 ? 6 : 0);
        }
        vxLookupTable(1024, VX_UNSIGNED_BYTE, a->lut8);
    }
    /* The light circles the volume in eye space; its colour warms up. */
    float pos[4] = { (float)cos(1.1 * n), 0.6f, (float)sin(1.1 * n), 0 };
    float dif[4] = { 0.7f + 0.05f * (float)n, 0.7f, 0.9f - 0.05f * (float)n, 1 };
    vxPushMatrix();
    vxLoadIdentity();
    vxLightfv(VX_LIGHT0, VX_POSITION, pos);
    vxPopMatrix();
    vxLightfv(VX_LIGHT0, VX_DIFFUSE, dif);
    vxLightf(VX_LIGHT0, VX_CONSTANT_ATTENUATION, 1.0f);
    vxMaterialf(VX_SHININESS, (float)(8 + 16 * n));
    vxLightModeli(VX_LIGHT_MODEL_TWO_SIDE, n >= 3);
    VXboolean lit = vxIsEnabled(VX_LIGHTING);
    vxClearColor(0.1f, 0.1f, 0.1f, 1);
    vxClear(VX_COLOR_BUFFER_BIT);
    if (lit)
        vxDrawVolume(a->blocks.count, (const void *const *)a->blocks.blocks, a->blocks.actions,
                     a->blocks.sizes);
    if (rgba)
        vxReadPixels(0, 0, CLE_W, CLE_H, VX_RGBA, VX_UNSIGNED_BYTE, rgba);
    VXenum e = vxGetError();
    vxSwapBuffers();
    return e;
}

static void cle_free(cle_app *a)
{
    vxuFreeBlocks(&a->blocks);
    free(a->lut);
    free(a->lut8);
    a->lut = NULL;
    a->lut8 = NULL;
}

#ifndef TRACE_APP_NO_MAIN
#include "traces/apps/app_main.h"

static VXenum cle_setup_main(void *a) { return cle_setup(a); }
static void cle_free_main(void *a) { cle_free(a); }
static VXenum cle_frame_main(void *a, int n, int nframes, uint8_t *rgba, char *note, size_t len)
{
    (void)note; (void)len;
    return cle_frame(a, n, nframes, rgba);
}

int main(int argc, char **argv)
{
    static cle_app app;
    const app_def d = {"classify_edit", CLE_W, CLE_H, CLE_FRAMES, &app,
                       cle_setup_main, cle_frame_main, cle_free_main, NULL};
    return app_main(argc, argv, &d);
}
#endif
