/*
** test_scenes -- every built-in scene renders on the simulated board, with no API
** error, and its bit-true image matches the float64 reference renderer within the
** datapath's bounds (2 LSB max, 48 dB PSNR; docs/datapath.md), at reduced size so
** the suite stays fast. Errors are printed next to their bounds.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>
#include "tests/backend_frames.h"
#include "api/vx_backend.h"
#include "driver/vis48xp/machine.h"
#include "sim/cmd/image.h"
#include "sim/cmd/scenes.h"
#include "sim/stats.h"

static uint8_t *render(const char *machine, const char *scene, int scale, int frame, int *w, int *h)
{
    const vxs_scene_info *info = vxs_scene_find(scene);
    assert_non_null(info);
    *w = info->width / 2;
    *h = info->height / 2;
    VXcontext *ctx = vxCreateContext(machine, *w, *h, NULL);
    assert_non_null(ctx);
    vxMakeCurrent(ctx);
    vxViewport(0, 0, *w, *h);
    char err[256];
    vxs_scene *s = vxs_scene_create(scene, scale, err, sizeof err);
    if (!s) fprintf(stderr, "%s\n", err);
    assert_non_null(s);
    vxs_scene_frame(s, frame, 8);
    vxSwapBuffers();
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    uint8_t *px = malloc((size_t)*w * *h * 4);
    assert_non_null(px);
    vxReadPixels(0, 0, *w, *h, VX_RGBA, VX_UNSIGNED_BYTE, px);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    if (drv_is_backend(vx_context_backend(ctx))) {
        const stats *st = be_frame_stats(vx_context_backend(ctx));
        assert_non_null(st);
        const char *b = stats_get_str(st, "summary.bottleneck");
        double vps = 0;
        stats_get_f64(st, "summary.voxels_per_s", &vps);
        printf("  %-9s board: %.1f M voxels/s, bottleneck: %s\n", scene, vps / 1e6, b ? b : "?");
        assert_non_null(b);
    }
    vxs_scene_destroy(s);
    vxDestroyContext(ctx);
    return px;
}

static void check_scene(const char *scene, int scale)
{
    int w, h, w2, h2;
    uint8_t *hw = render("vis48xp", scene, scale, 1, &w, &h);
    uint8_t *ref = render("reference", scene, scale, 1, &w2, &h2);
    vxs_image_diff d = vxs_image_compare(hw, ref, (size_t)w * h, 4);
    size_t lit = 0;
    for (size_t i = 0; i < (size_t)w * h; i++) lit += ref[4 * i] | ref[4 * i + 1] | ref[4 * i + 2] ? 1 : 0;
    printf("  %-9s 1/%d size: max %d LSB (bound 2), RMSE %.4f, PSNR %.2f dB (bound 48), %zu lit pixels\n",
           scene, scale, d.max_abs, d.rmse, d.psnr_db, lit);
    assert_true(lit > (size_t)w * h / 50);      /* the scene shows something */
    assert_true(d.max_abs <= 2);
    assert_true(d.psnr_db >= 48.0);
    free(hw);
    free(ref);
}

static void test_head(void **s)     { (void)s; check_scene("head", 4); }
static void test_vessels(void **s)  { (void)s; check_scene("vessels", 2); }
static void test_stream64(void **s) { (void)s; check_scene("stream64", 8); }
static void test_resident(void **s) { (void)s; check_scene("resident", 2); }
static void test_mixed(void **s)    { (void)s; check_scene("mixed", 2); }
static void test_labels(void **s)   { (void)s; check_scene("labels", 3); }

static void test_every_scene_is_tested(void **s)
{
    (void)s;
    static const char *tested[] = {"head", "vessels", "stream64", "resident", "mixed", "labels"};
    assert_int_equal(vxs_scene_count(), sizeof tested / sizeof tested[0]);
    for (size_t i = 0; i < vxs_scene_count(); i++)
        assert_string_equal(vxs_scene_at(i)->name, tested[i]);
    char err[128];
    assert_null(vxs_scene_create("nosuch", 1, err, sizeof err));
    printf("  unknown scene: %s\n", err);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_scene_is_tested),
        cmocka_unit_test(test_head), cmocka_unit_test(test_vessels), cmocka_unit_test(test_stream64),
        cmocka_unit_test(test_resident), cmocka_unit_test(test_mixed), cmocka_unit_test(test_labels),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
