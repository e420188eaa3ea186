/*
** tests/test_sample_distance.c -- the bit-true datapath against the float64
** reference at small sample distances (issue 11, defect 5). At a distance d the
** corrected opacity a' = 1 - (1 - a)^(d/d0) is about a d, and the ray takes 1/d
** samples a voxel: a fixed-point alpha keeps few significant bits and its
** rounding is systematic along the ray (docs/datapath.md, "Small sample
** distances"). Prints the error per distance for the shaded head front to back
** (under) and back to front (over), and gates max <= 2 LSB of the 8-bit read-back
** at every distance the datapath guarantees (dp_sample_distance_bound).
*/
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "api/reference.h"
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "api/vx_blocks.h"
#include "chips/raster_fb.h"
#include "chips/volchip_datapath.h"
#include "tests/bittrue_dual.h"

typedef struct sd_case {
    double d;
    int    n, size;         /* volume edge, image edge (smaller below 0.01: the reference's time) */
} sd_case;

static const sd_case sd_cases[] = {
    { 0.5, 96, 64 }, { 0.25, 96, 64 }, { 0.1, 96, 64 }, { 1.0 / 32, 96, 64 }, { 1.0 / 64, 96, 64 },
    { 0.01, 96, 64 }, { 0.005, 96, 64 }, { 0.001, 96, 64 },
};
#define NCASES (sizeof sd_cases / sizeof sd_cases[0])

/* The shaded head of tests/test_bittrue.c (intensity x gradient LUT, two lights),
** 8-bit, orthographic, at sample distance c->d. */
static metrics run_case(const sd_case *c, bool f2b, const dp_precision *p, int *aexp)
{
    VXcontext *ctx;
    dual *du = dual_new(c->size, c->size, 16, p, &ctx);
    vol v;
    vol_build(&v, V_HEAD, VX_INTENSITY8, c->n, 16);
    float *lut = calloc(65536 * 4, sizeof(float));
    assert_non_null(lut);
    lut_head(lut);
    vxClearColor(0, 0, 0, 0);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    static const double sp[3] = { 1, 1, 1 };
    view(c->n, sp, false, 35, 20);
    vxLookupTable(65536, VX_FLOAT, lut);
    vxVolumeFormat(VX_INTENSITY8);
    vxClassifyField(VX_INTENSITY, 8, 8);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 8, 0);
    vxGradientf(VX_GRADIENT_MAGNITUDE_SCALE, 4.0);
    vxSampleDistance(c->d);
    lights(20);
    compositing(f2b);
    vol_draw(&v);
    metrics m = compare(du);
    *aexp = du->work.alpha_exponent;
    assert_true(nonzero_pixels(du) > c->size * c->size / 20);
    free(lut);
    vxuFreeBlocks(&v.b);
    vxDestroyContext(ctx);
    return m;
}

/* Max error per distance, both orders; gated at 2 LSB (MAX_LSB) and 48 dB at every
** distance down to 0.001 (docs/datapath.md, "Small sample distances": the bound
** holds while the alpha exponent reaches floor(log2(d0/d))). */
static void test_sample_distances(void **st)
{
    (void)st;
    dp_precision p;
    dp_precision_default(&p);
    int worst = 0;
    for (int o = 0; o < 2; o++) {
        bool f2b = o == 0;
        for (size_t i = 0; i < NCASES; i++) {
            const sd_case *c = &sd_cases[i];
            int e;
            metrics m = run_case(c, f2b, &p, &e);
            char name[96];
            snprintf(name, sizeof name, "d = %.6g, %s, %d^3 at %dx%d:", c->d, f2b ? "f2b" : "b2f",
                     c->n, c->size, c->size);
            report(name, m);
            /* the exponent is floor(log2(d0/d)) here: the LUT's largest corrected alpha is
            ** small enough at every distance (its alpha is at most 0.35) */
            int want = (int)floor(-log2(c->d));
            printf("      alpha exponent %d (floor(log2(d0/d)) = %d)\n", e, want);
            assert_int_equal(e, want);
            worst = m.maxe > worst ? m.maxe : worst;
            assert_true(m.maxe <= MAX_LSB);
            assert_true(m.psnr >= MIN_PSNR);
        }
    }
    printf("    worst over all distances: %d LSB\n", worst);
}

/* Without the exponent (alpha_scale_bits = 0, the datapath before issue 11) the
** error grows as d falls: the gate above is not vacuous. Measured at 0.001, where
** 16-bit alpha keeps about 3 significant bits of a 1% opacity. */
static void test_without_exponent(void **st)
{
    (void)st;
    dp_precision p;
    dp_precision_default(&p);
    p.alpha_scale_bits = 0;
    const sd_case *c = &sd_cases[NCASES - 1];
    int e;
    metrics m = run_case(c, true, &p, &e);
    report("alpha_scale_bits = 0, d = 0.001, f2b:", m);
    assert_int_equal(e, 0);
    assert_true(m.maxe > MAX_LSB);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sample_distances),
        cmocka_unit_test(test_without_exponent),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
