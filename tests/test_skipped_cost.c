/*
** tests/test_skipped_cost.c -- VX_SKIP blocks cost nothing per voxel, in every
** renderer (issue 10, defect 8): a draw whose blocks are all skipped classifies no
** voxel on the reference (vxref_volume_evaluations) and no block in the board's
** datapath (dp_work.classified_blocks), and a half-skipped volume classifies only
** around its live half. The images stay what the pipeline defines (a skipped block
** is the same as a zeroed one; tests/test_reference.c and test_bittrue.c check
** that). A fake machine receives each draw's exact state and block list from the
** API and runs both renderers on them.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/reference.h"
#include "api/vx_backend.h"
#include "chips/volchip_datapath.h"

#define N 64                /* 2x2x2 blocks of 32 */

typedef struct probe {
    vx_backend base;
    uint64_t   ref_evals, dp_classified, dp_samples;
    char       msg[256];
} probe;

static void pr_destroy(vx_backend *b) { free(b); }
static void pr_caps(vx_backend *b, vx_caps *o)
{
    (void)b;
    memset(o, 0, sizeof *o);
    o->renderer = "probe";
    o->block = 32;
    o->lut_size = 65536;
    o->max_volume_dim = 4096;
    o->max_volume_voxels = (int64_t)1 << 34;
    o->max_viewport[0] = o->max_viewport[1] = 4096;
}

/* Both renderers on the draw: the reference's per-voxel work over every sample
** of every ray (vxref_draw_volume's own volume), the datapath's per-block work. */
static VXenum pr_draw(vx_backend *b, const vx_state *s, const vx_block_list *bl)
{
    probe *p = (probe *)b;
    vxref_volume *v = vxref_volume_open(s, bl, p->msg, sizeof p->msg);
    assert_non_null(v);
    for (int k = 0; k < N; k += 3)          /* every voxel's neighbourhood, sampled */
        for (int j = 0; j < N; j += 3)
            for (int i = 0; i < N; i += 3) {
                double pt[3] = { i + 0.5, j + 0.5, k + 0.5 }, q[4];
                vxref_volume_sample(v, pt, q);
            }
    p->ref_evals = vxref_volume_evaluations(v);
    vxref_volume_close(v);
    dp_precision prec;
    dp_precision_default(&prec);
    raster_fb *fb = dp_fb_create(&prec, s->width, s->height, p->msg, sizeof p->msg);
    assert_non_null(fb);
    dp_work w;
    memset(&w, 0, sizeof w);
    VXenum e = dp_render_volume(fb, s, bl, &prec, NULL, &w, p->msg, sizeof p->msg);
    p->dp_classified = w.classified_blocks;
    p->dp_samples = w.samples;
    dp_work_free(&w);
    rfb_destroy(fb);
    return e;
}

static const vx_backend_ops probe_ops = {
    .abi = VX_BACKEND_ABI, .size = sizeof(vx_backend_ops), .name = "probe",
    .destroy = pr_destroy, .caps = pr_caps, .draw_volume = pr_draw,
};

static probe *draw(int live_blocks)
{
    probe *p = calloc(1, sizeof *p);
    p->base.ops = &probe_ops;
    VXcontext *c = vx_context_create(&p->base, 64, 64);
    assert_non_null(c);
    static uint8_t vox[N * N * N];
    for (size_t i = 0; i < sizeof vox; i++)
        vox[i] = (uint8_t)(60 + i % 150);
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, N, N, N, vox, NULL, 32, &b), VX_NO_ERROR);
    for (int i = live_blocks; i < b.count; i++)
        b.actions[i] = VX_SKIP;
    vxVolumeSize(N, N, N);
    float *lut = malloc(65536 * 4 * sizeof *lut);
    for (int i = 0; i < 65536; i++) {
        lut[4 * i] = lut[4 * i + 1] = lut[4 * i + 2] = 1.0f;
        lut[4 * i + 3] = 0.05f;             /* every voxel visible: nothing is empty */
    }
    vxLookupTable(65536, VX_FLOAT, lut);
    free(lut);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-48, 48, -48, 48, -200, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxRotated(25, 1, 0.5, 0);
    vxTranslated(-31.5, -31.5, -31.5);
    vxViewport(0, 0, 64, 64);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxuFreeBlocks(&b);
    probe *copy = malloc(sizeof *copy);
    memcpy(copy, p, sizeof *copy);
    vxDestroyContext(c);                    /* frees p */
    return copy;
}

static void test_all_skipped_costs_nothing(void **st)
{
    (void)st;
    probe *all = draw(8), *none = draw(0), *one = draw(1);
    printf("  live blocks 8: reference classified %llu voxels, datapath %llu blocks, %llu samples\n",
           (unsigned long long)all->ref_evals, (unsigned long long)all->dp_classified,
           (unsigned long long)all->dp_samples);
    printf("  live blocks 1: reference classified %llu voxels, datapath %llu blocks\n",
           (unsigned long long)one->ref_evals, (unsigned long long)one->dp_classified);
    printf("  live blocks 0: reference classified %llu voxels, datapath %llu blocks, %llu samples\n",
           (unsigned long long)none->ref_evals, (unsigned long long)none->dp_classified,
           (unsigned long long)none->dp_samples);
    assert_true(all->ref_evals > 50000 && all->dp_classified >= 8);
    assert_int_equal(none->ref_evals, 0);
    assert_int_equal(none->dp_classified, 0);
    /* One live block of eight: at most its voxels and the halo its trilinear
    ** neighbours read (33^3), and only the blocks whose box reaches it. */
    assert_true(one->ref_evals > 0 && one->ref_evals <= 33u * 33u * 33u);
    assert_true(one->dp_classified >= 1 && one->dp_classified <= 8);
    free(all);
    free(none);
    free(one);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_all_skipped_costs_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
