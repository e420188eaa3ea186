/* test_lutmem -- the classification-LUT memory's lookup cost and download size. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>
#include "tests/backend_frames.h"
#include "chips/lutmem.h"
#include "sim/config.h"
#include "sim/cmd/scenes.h"
#include "sim/stats.h"
#include "api/vx_backend.h"
#include "driver/vis48xp/machine.h"
#include <string.h>

static void test_defaults_keep_up_with_the_chip(void **s)
{
    (void)s;
    lutmem_params p;
    lutmem_params_default(&p);
    char err[128];
    assert_true(lutmem_params_check(&p, err, sizeof err));
    printf("LUT memory: %.0f M lookups/s (a chipset classifies 200 M voxels/s)\n", lutmem_lookups_per_s(&p) / 1e6);
    assert_true(lutmem_lookups_per_s(&p) >= 200e6);
    /* a 32^3 block: 32768 lookups over 2 ports at 100 MHz = 16384 clocks = 163.84 us */
    assert_int_equal(lutmem_lookup_ps(&p, 32768), 163840000ull);
    assert_int_equal(lutmem_lookup_ps(&p, 1), 10000);       /* one clock */
    assert_int_equal(lutmem_lookup_ps(&p, 0), 0);
    p.lookups_per_clock = 1;
    assert_int_equal(lutmem_lookup_ps(&p, 32768), 327680000ull);
}

static void test_download_follows_precision(void **s)
{
    (void)s;
    assert_int_equal(lutmem_entry_bytes(16), 8);             /* RGBA16 */
    assert_int_equal(lutmem_entry_bytes(12), 8);
    assert_int_equal(lutmem_entry_bytes(8), 4);
    assert_int_equal(lutmem_download_bytes(65536, 16), 524288);
    printf("LUT download: %llu B at 16 bits per channel, %llu B at 8\n",
           (unsigned long long)lutmem_download_bytes(65536, 16), (unsigned long long)lutmem_download_bytes(65536, 8));
}

static void test_bad_params(void **s)
{
    (void)s;
    lutmem_params p;
    char err[128];
    lutmem_params_default(&p);
    p.entries = 100000;
    assert_false(lutmem_params_check(&p, err, sizeof err));
    printf("%s\n", err);
    lutmem_params_default(&p);
    p.entries = 32768;
    assert_false(lutmem_params_check(&p, err, sizeof err));
    const cfg_section *secs[] = {&lutmem_section};
    cfg *c = cfg_create(secs, 1);
    assert_non_null(c);
    assert_false(cfg_set(c, "lutmem.lookups_per_clock=0", "--set", err, sizeof err));
    printf("%s\n", err);
    assert_true(cfg_set(c, "lutmem.clock=200MHz", "--set", err, sizeof err));
    lutmem_params q;
    assert_true(cfg_fill(c, "lutmem", &q));
    assert_int_equal(q.clock_hz, 200000000);
    cfg_destroy(c);
}

/* On the board: a LUT memory slower than the voxel pipes bounds the chipset. */
static double resident_rate(const char *lookups, const char **bottleneck)
{
    const char *sets[] = {"run.image=false", lookups, NULL};
    VXcontext *c = vxCreateContext("vis48xp", 128, 128, sets);
    assert_non_null(c);
    vxMakeCurrent(c);
    char err[128];
    vxs_scene *sc = vxs_scene_create("resident", 2, err, sizeof err);
    assert_non_null(sc);
    for (int f = 0; f < 3; f++) { vxs_scene_frame(sc, f, 8); vxSwapBuffers(); }
    vxFinish();
    const stats *st = be_frame_stats_at(vx_context_backend(c), 2);
    assert_non_null(st);
    double v = 0;
    stats_get_f64(st, "summary.voxels_per_s", &v);
    static char bn[160];
    snprintf(bn, sizeof bn, "%s", stats_get_str(st, "summary.bottleneck"));
    *bottleneck = bn;
    vxs_scene_destroy(sc);
    vxDestroyContext(c);
    return v;
}

static void test_slow_lut_bounds_the_chipset(void **s)
{
    (void)s;
    const char *b2, *b1;
    double r2 = resident_rate("lutmem.lookups_per_clock=2", &b2);
    char keep[160];
    snprintf(keep, sizeof keep, "%s", b2);
    double r1 = resident_rate("lutmem.lookups_per_clock=1", &b1);
    printf("resident, 2 lookups/clock: %.1f M voxels/s (%s)\n", r2 / 1e6, keep);
    printf("resident, 1 lookup/clock:  %.1f M voxels/s (%s; expected 100 M)\n", r1 / 1e6, b1);
    assert_null(strstr(keep, "LUT"));
    assert_non_null(strstr(b1, "classification-LUT memory"));
    assert_true(r1 > 98e6 && r1 <= 100.0001e6);
    assert_true(r2 > r1 * 1.3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_keep_up_with_the_chip),
        cmocka_unit_test(test_download_follows_precision),
        cmocka_unit_test(test_bad_params),
        cmocka_unit_test(test_slow_lut_bounds_the_chipset),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
