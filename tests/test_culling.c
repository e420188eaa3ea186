/*
** tests/test_culling.c -- the modelled culling features (driver/vis48xp/culling.c,
** docs/driver.md "Culling"): driver.frustum_cull and driver.depth_cull.
**
** Frustum: over several views (zoomed in, off centre, perspective with the eye
** inside the volume) culling skips blocks yet every sample and fragment the
** chips see stays the same (a culled block had none), the image is unchanged,
** and the skipped voxels add up by reason. Depth: an opaque quad across the whole
** viewport in the middle of the volume hides the far layer of blocks exactly (the
** count follows from the geometry); zeroing those blocks leaves the image as it
** was (nothing of them could be seen); timing-only and image runs report the
** same figures with culling on; a volume draw that writes depth ends culling
** until the next depth clear; the accumulation path never depth-culls.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cjson/cJSON.h>

#include "tests/backend_frames.h"
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "sim/stats.h"

struct cJSON *stats_to_json(const stats *s);

#define N  128              /* 4x4x4 blocks of 32 */
#define NB 4
#define W  96

static uint8_t *make_data(void)
{
    uint8_t *v = malloc((size_t)N * N * N);
    assert_non_null(v);
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++)
                v[i + N * (j + N * (size_t)k)] = (uint8_t)(40 + ((i * 7 + j * 3 + k * 5) & 127));
    return v;
}

static float lut[65536 * 4];

static void setup_lut(void)
{
    for (int e = 0; e < 65536; e++) {
        float a = (float)(e >> 8) / 255.0f;
        lut[4 * e] = a;
        lut[4 * e + 1] = 1 - a;
        lut[4 * e + 2] = 0.5f;
        lut[4 * e + 3] = a * 0.05f;
    }
}

/* Views: 0..3 orthographic (whole, zoomed in, off to one side, rotated and
** zoomed), 4 perspective with the eye inside the volume. */
static void view(int v)
{
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    if (v == 4) {
        vxFrustum(-0.2, 0.2, -0.2, 0.2, 0.3, 400);
    } else {
        double h = v == 0 ? 100 : 30;
        vxOrtho(-h, h, -h, h, -400, 400);
    }
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    if (v == 2)
        vxTranslated(-40, 25, 0);
    if (v == 3) {
        vxRotated(35, 1, 0, 0);
        vxRotated(20, 0, 1, 0);
    }
    if (v == 4) {
        vxRotated(15, 0, 1, 0);
        vxTranslated(0, 0, 30);
    }
    vxTranslated(-63.5, -63.5, -63.5);
}

typedef struct run_out {
    uint8_t img[W * W * 4];
    double  sim_s, processed, skipped, samples, fragments, by_reason[4], blocks_frustum, blocks_depth;
    char   *json;               /* the last frame's report, less wall times and run.* */
} run_out;

static double stat(vx_backend *be, const char *k)
{
    double v = -1;
    assert_true(stats_get_f64(be_frame_stats(be), k, &v));
    return v;
}

/* Draw kinds: volume alone, or an opaque quad at object depth quad_z first. */
typedef struct scene {
    int    view;
    bool   quad;
    double quad_z;
    bool   volume_writes_depth;     /* depth mask on for the volume */
    int    draws;                   /* volume draws per frame */
} scene;

static void run(const char *const *settings, const uint8_t *data, const scene *sc, run_out *o)
{
    VXcontext *c = vxCreateContext("vis48xp", W, W, settings);
    assert_non_null(c);
    vxMakeCurrent(c);
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, N, N, N, data, NULL, 32, &b), VX_NO_ERROR);
    vxVolumeSize(N, N, N);
    vxVolumeFormat(VX_INTENSITY8);
    vxLookupTable(65536, VX_FLOAT, lut);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    vxOrdering(VX_FRONT_TO_BACK);
    vxViewport(0, 0, W, W);
    vxEnable(VX_DEPTH_TEST);
    view(sc->view);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    if (sc->quad) {
        float z = (float)sc->quad_z;
        float pos[12] = { -10, -10, z, 140, -10, z, -10, 140, z, 140, 140, z };
        float col[16] = { 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1 };
        vxDepthMask(VX_TRUE);
        vxDrawTriangles(VX_TRIANGLE_STRIP, 4, pos, NULL, col);
    }
    vxDepthMask(sc->volume_writes_depth ? VX_TRUE : VX_FALSE);
    for (int d = 0; d < sc->draws; d++)
        vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
    vxSwapBuffers();
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vx_backend *be = vx_context_backend(c);
    memset(o->img, 0, sizeof o->img);
    if (!vxIsEnabled(VX_TIMING_ONLY))
        vxReadPixels(0, 0, W, W, VX_RGBA, VX_UNSIGNED_BYTE, o->img);
    o->sim_s = stat(be, "summary.sim_time_s");
    o->processed = stat(be, "summary.voxels_processed");
    o->skipped = stat(be, "summary.voxels_skipped");
    o->samples = stat(be, "summary.samples");
    o->fragments = stat(be, "summary.fragments");
    o->by_reason[0] = stat(be, "summary.voxels_skipped_app");
    o->by_reason[1] = stat(be, "summary.voxels_skipped_empty");
    o->by_reason[2] = stat(be, "summary.voxels_skipped_frustum");
    o->by_reason[3] = stat(be, "summary.voxels_skipped_depth");
    o->blocks_frustum = stat(be, "summary.blocks_frustum");
    o->blocks_depth = stat(be, "summary.blocks_depth");
    assert_true(stat(be, "summary.voxels_empty") == o->by_reason[1]);
    cJSON *j = stats_to_json(be_frame_stats(be));
    cJSON *host = cJSON_GetObjectItem(j, "host");
    cJSON_DeleteItemFromObject(host, "wall_s");
    cJSON_DeleteItemFromObject(host, "real_time_factor");
    cJSON_DeleteItemFromObject(j, "run");
    o->json = cJSON_PrintUnformatted(j);
    cJSON_Delete(j);
    vxuFreeBlocks(&b);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

static void check_sum(const run_out *o)
{
    assert_true(o->skipped == o->by_reason[0] + o->by_reason[1] + o->by_reason[2] + o->by_reason[3]);
}

static void test_frustum(void **st)
{
    (void)st;
    setup_lut();
    uint8_t *d = make_data();
    const char *off[] = { "driver.frustum_cull=false", NULL };
    const char *on[] = { "driver.frustum_cull=true", NULL };
    const char *on_t[] = { "driver.frustum_cull=true", "run.image=false", NULL };
    run_out *a = malloc(sizeof *a), *b = malloc(sizeof *b), *t = malloc(sizeof *t);
    assert_non_null(a);
    assert_non_null(b);
    assert_non_null(t);
    int culled_views = 0;
    for (int v = 0; v < 5; v++) {
        scene sc = { v, false, 0, false, 1 };
        run(off, d, &sc, a);
        run(on, d, &sc, b);
        run(on_t, d, &sc, t);
        printf("  view %d: %2.0f of %d blocks outside the frustum; voxels processed %.0f -> %.0f;"
               " samples %.0f -> %.0f, fragments %.0f -> %.0f; frame %.3f -> %.3f ms\n", v,
               b->blocks_frustum, NB * NB * NB, a->processed, b->processed, a->samples, b->samples,
               a->fragments, b->fragments, a->sim_s * 1e3, b->sim_s * 1e3);
        assert_memory_equal(a->img, b->img, sizeof a->img);
        assert_true(a->samples > 0);
        assert_true(a->samples == b->samples);              /* culled blocks had no sample */
        assert_true(a->fragments == b->fragments);
        assert_true(a->by_reason[2] == 0);
        assert_true(b->processed + b->by_reason[2] == a->processed);
        check_sum(a);
        check_sum(b);
        assert_string_equal(b->json, t->json);               /* timing only: the same figures */
        culled_views += b->blocks_frustum > 0;
        if (v == 0)
            assert_true(b->blocks_frustum == 0);            /* the whole volume in view */
        free(a->json);
        free(b->json);
        free(t->json);
    }
    assert_true(culled_views >= 3);
    free(a);
    free(b);
    free(t);
    free(d);
}

/* The quad at object z = 60 hides the far layer of blocks (z in [0, 31], its
** sampling box reaching 33) and none nearer (the next layer's box reaches 65). */
static void test_depth(void **st)
{
    (void)st;
    setup_lut();
    uint8_t *d = make_data();
    const char *off[] = { NULL };
    const char *on[] = { "driver.depth_cull=true", NULL };
    const char *on_t[] = { "driver.depth_cull=true", "run.image=false", NULL };
    const char *on_acc[] = { "driver.depth_cull=true", "volchip.fragment_path=accumulation", NULL };
    run_out *a = malloc(sizeof *a), *b = malloc(sizeof *b), *t = malloc(sizeof *t);
    assert_non_null(a);
    assert_non_null(b);
    assert_non_null(t);
    scene sc = { 0, true, 60, false, 1 };
    run(off, d, &sc, a);
    run(on, d, &sc, b);
    run(on_t, d, &sc, t);
    printf("  quad at z = 60: %.0f blocks behind it (expected %d); voxels processed %.0f -> %.0f;"
           " frame %.3f -> %.3f ms\n", b->blocks_depth, NB * NB, a->processed, b->processed,
           a->sim_s * 1e3, b->sim_s * 1e3);
    assert_true(a->blocks_depth == 0);
    assert_true(b->blocks_depth == NB * NB);
    assert_true(b->by_reason[3] == (double)NB * NB * 32 * 32 * 32);
    assert_true(b->processed + b->by_reason[3] == a->processed);
    check_sum(b);
    assert_memory_equal(a->img, b->img, sizeof a->img);
    assert_string_equal(b->json, t->json);
    printf("  timing only with depth culling: the same figures as the image run\n");
    free(a->json);
    free(t->json);

    /* Nothing of the culled blocks can be seen: zero them and the image stays. */
    uint8_t *z = malloc((size_t)N * N * N);
    assert_non_null(z);
    memcpy(z, d, (size_t)N * N * N);
    memset(z, 0, (size_t)N * N * 32);                         /* z in [0, 31] */
    run(off, z, &sc, a);
    int diff = 0;
    for (size_t i = 0; i < sizeof a->img; i++)
        diff += a->img[i] != b->img[i];
    printf("  culled blocks zeroed: %d channels differ\n", diff);
    assert_int_equal(diff, 0);
    free(a->json);
    free(b->json);
    free(z);

    /* The quad nearer than the whole volume hides every block. */
    scene near = { 0, true, 130, false, 1 };
    run(on, d, &near, b);
    assert_true(b->blocks_depth == NB * NB * NB);
    free(b->json);
    /* A volume draw that writes depth: the second draw culls nothing more than
    ** the first (the depth is no longer the geometry's). */
    scene wr = { 0, true, 60, true, 2 };
    run(on, d, &wr, b);
    printf("  two draws writing depth: %.0f blocks culled (the first draw's %d only)\n", b->blocks_depth,
           NB * NB);
    assert_true(b->blocks_depth == NB * NB);
    free(b->json);
    /* The accumulation path composites before the depth test: no depth culling. */
    run(on_acc, d, &sc, b);
    assert_true(b->blocks_depth == 0);
    free(b->json);
    free(a);
    free(b);
    free(t);
    free(d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_frustum),
        cmocka_unit_test(test_depth),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
