/*
** tests/test_block_bounds.c -- the sizes == NULL contract of vxDrawVolume (docs/api.md,
** "Drawing a volume"): every uncompressed block is taken to hold exactly its raw size
** (vxuBlockBytes), may be read whole, and is never read past. Each block here is its
** own allocation of exactly that size, so under AddressSanitizer (make SAN=1) a read one
** byte past any block fails the test. Volumes whose edge blocks are 1, 15, 16, 17 and 31
** voxels wide (the 8-bit widening goes 16 voxels at a time), every format, gradients
** and lighting on (halos read the neighbours' faces), both orders, on the board and the
** reference; the image with sizes NULL must equal the image with exact sizes.
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>
#include "api/voxelator.h"

#define W 48

static const VXenum k_formats[6] = {
    VX_INTENSITY8, VX_INTENSITY12, VX_INTENSITY16,
    VX_INTENSITY8_INDEX8, VX_INTENSITY12_INDEX8, VX_INTENSITY16_INDEX8
};

static uint32_t g_seed = 12345;
static uint32_t rnd(void)
{
    g_seed ^= g_seed << 13;
    g_seed ^= g_seed >> 17;
    g_seed ^= g_seed << 5;
    return g_seed;
}

/* Draw once; blocks[] are exact-size allocations; sizes NULL or exact. */
static void draw(const char *machine, VXenum fmt, const int n[3], void **blocks, const VXsizei *sizes,
                 int nb, bool f2b, uint8_t *img)
{
    VXcontext *ctx = vxCreateContext(machine, W, W, NULL);
    assert_non_null(ctx);
    vxVolumeSize(n[0], n[1], n[2]);
    vxVolumeFormat(fmt);
    vxClassifyField(VX_INTENSITY, 10, 2);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 2, 0);
    if (fmt == VX_INTENSITY8_INDEX8 || fmt == VX_INTENSITY12_INDEX8 || fmt == VX_INTENSITY16_INDEX8)
        vxClassifyField(VX_INDEX, 2, 12);
    vxEnable(VX_LIGHTING);
    vxEnable(VX_LIGHT0);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-40, 40, -40, 40, -200, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxRotated(33, 1, 0.7, 0.2);
    vxTranslated(-n[0] / 2.0, -n[1] / 2.0, -n[2] / 2.0);
    vxEnable(VX_BLEND);
    if (f2b) {
        vxOrdering(VX_FRONT_TO_BACK);
        vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    } else {
        vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    }
    VXenum *act = malloc(sizeof *act * (size_t)nb);
    assert_non_null(act);
    for (int b = 0; b < nb; b++)
        act[b] = VX_RENDER_UNCOMPRESSED;
    vxClear(VX_COLOR_BUFFER_BIT);
    vxDrawVolume(nb, (const void *const *)blocks, act, sizes);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxReadPixels(0, 0, W, W, VX_RGBA, VX_UNSIGNED_BYTE, img);
    free(act);
    vxDestroyContext(ctx);
}

static void run_machine(const char *machine)
{
    VXcontext *probe = vxCreateContext(machine, 8, 8, NULL);
    assert_non_null(probe);
    VXint B = 0;
    vxGetIntegerv(VX_BLOCK_SIZE, &B);
    vxDestroyContext(probe);
    static const int tails[5] = { 1, 15, 16, 17, 31 };
    static uint8_t a[4 * W * W], c[4 * W * W];
    int draws = 0;
    for (int fi = 0; fi < 6; fi++)
        for (int ti = 0; ti < 5; ti++) {
            VXenum fmt = k_formats[fi];
            int n[3] = { B + tails[ti], B / 2 + tails[(ti + 1) % 5], tails[(ti + 2) % 5] + 2 };
            int nbx = (n[0] + B - 1) / B, nby = (n[1] + B - 1) / B, nbz = (n[2] + B - 1) / B;
            int nb = nbx * nby * nbz;
            void **blocks = calloc((size_t)nb, sizeof *blocks);
            VXsizei *sizes = calloc((size_t)nb, sizeof *sizes);
            assert_true(blocks && sizes);
            for (int b = 0; b < nb; b++) {
                size_t bytes = vxuBlockBytes(fmt, n[0], n[1], n[2], B, b);
                assert_true(bytes > 0);
                uint8_t *p = malloc(bytes);            /* exactly the documented size */
                assert_non_null(p);
                for (size_t i = 0; i < bytes; i++)
                    p[i] = (uint8_t)rnd();
                blocks[b] = p;
                sizes[b] = (VXsizei)bytes;
            }
            bool f2b = (fi + ti) % 2;
            draw(machine, fmt, n, blocks, NULL, nb, f2b, a);
            draw(machine, fmt, n, blocks, sizes, nb, f2b, c);
            long lit = 0;
            for (int i = 3; i < 4 * W * W; i += 4)
                lit += a[i] != 0;
            assert_true(lit > 0);
            assert_memory_equal(a, c, sizeof a);
            draws += 2;
            for (int b = 0; b < nb; b++)
                free(blocks[b]);
            free(blocks);
            free(sizes);
        }
    printf("%s: block edge %d, %d draws of exact-size blocks (sizes NULL and exact): same images\n",
           machine, B, draws);
}

static void test_board(void **st)
{
    (void)st;
    run_machine("vis48xp");
}

static void test_reference(void **st)
{
    (void)st;
    run_machine("reference");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_board),
        cmocka_unit_test(test_reference),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
