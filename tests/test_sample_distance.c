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
#include "sim/cmd/scenes.h"
#include "tests/bittrue_dual.h"

typedef struct sd_case {
    double d;
    int    n, size;         /* volume edge, image edge of the procedural head */
} sd_case;

static const sd_case sd_cases[] = {
    { 0.5, 64, 48 }, { 0.25, 64, 48 }, { 0.1, 64, 48 }, { 1.0 / 32, 64, 48 }, { 1.0 / 64, 64, 48 },
    { 0.01, 64, 48 }, { 0.005, 64, 48 }, { 0.001, 64, 48 },
};
#define NCASES (sizeof sd_cases / sizeof sd_cases[0])

/* The shaded head of tests/test_bittrue.c (intensity x gradient LUT, two lights),
** 8-bit, orthographic, at sample distance c->d. */
static float sd_extra_alpha = -1;      /* >= 0: LUT entry 0xffff gets this alpha */

static metrics run_case(const sd_case *c, bool f2b, const dp_precision *p, int *aexp,
                        const dp_options *twin)
{
    VXcontext *ctx;
    dual *du = dual_new(c->size, c->size, 16, p, &ctx);
    if (twin)
        dual_add_twin(du, twin);
    vol v;
    vol_build(&v, V_HEAD, VX_INTENSITY8, c->n, 16);
    float *lut = calloc(65536 * 4, sizeof(float));
    assert_non_null(lut);
    lut_head(lut);
    if (sd_extra_alpha >= 0)
        lut[4 * 0xffff + 3] = sd_extra_alpha;   /* I = 255 with the steepest gradient */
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
    if (twin) {
        assert_int_equal(du->twin_work.alpha_exponent, *aexp);
        assert_true(dual_twin_same(du));
    }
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
            metrics m = run_case(c, f2b, &p, &e, NULL);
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

/* ---------------------------------------------------------------- built-in scenes */

/* The built-in scenes set d = 1 (sim/cmd/scenes.c); this backend draws their volumes
** at sd_d instead, the same state into both renderers. */
static double sd_d = 1.0;
static VXenum sd_volume(vx_backend *b, const vx_state *s, const vx_block_list *bl)
{
    vx_state t = *s;
    t.sample_distance = sd_d;
    return du_volume(b, &t, bl);
}

static metrics run_scene(const char *name, double dist, const dp_precision *p, int *aexp)
{
    static vx_backend_ops ops;
    ops = du_ops;
    ops.draw_volume = sd_volume;
    sd_d = dist;
    VXcontext *ctx;
    dual *du = dual_new(96, 96, 32, p, &ctx);
    du->base.ops = &ops;
    char err[256];
    vxs_scene *sc = vxs_scene_create(name, 4, err, sizeof err);
    assert_non_null(sc);
    vxs_scene_frame(sc, 0, vxs_scene_find(name)->frames);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    metrics m = compare(du);
    assert_true(nonzero_pixels(du) > 50);
    *aexp = du->work.alpha_exponent;
    vxs_scene_destroy(sc);
    vxDestroyContext(ctx);
    return m;
}

/* Every built-in compositing scene at 1/4 scale (96x96, frame 0) at 1/64 and 0.005
** (0.001 costs the reference 14 s a scene), the head at every distance of the list:
** max <= 2 LSB and 48 dB. Before the exponent the head measured 5 LSB at 1/64, 16 at
** 0.005 and 27 at 0.001 (docs/datapath.md, "Small sample distances"). */
static void test_builtin_scenes(void **st)
{
    (void)st;
    dp_precision p;
    dp_precision_default(&p);
    int worst = 0;
    for (size_t i = 0; i < vxs_scene_count(); i++) {
        const char *name = vxs_scene_at(i)->name;
        bool head = strcmp(name, "head") == 0;
        if (strcmp(name, "vessels") == 0)
            continue;       /* MIP: no exponent (e = 0), and its maximum of c a' fades with d */
        for (size_t k = 0; k < NCASES; k++) {
            double dist = sd_cases[k].d;
            if (!head && dist != 1.0 / 64 && dist != 0.005)
                continue;
            int e;
            metrics m = run_scene(name, dist, &p, &e);
            char label[96];
            snprintf(label, sizeof label, "%s (1/4 scale) d = %.6g, e = %d:", name, dist, e);
            report(label, m);
            assert_int_equal(e, (int)floor(-log2(dist)));
            worst = m.maxe > worst ? m.maxe : worst;
            assert_true(m.maxe <= MAX_LSB);
            assert_true(m.psnr >= MIN_PSNR);
        }
    }
    printf("    worst over the scenes: %d LSB\n", worst);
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
    metrics m = run_case(c, true, &p, &e, NULL);
    report("alpha_scale_bits = 0, d = 0.001, f2b:", m);
    assert_int_equal(e, 0);
    assert_true(m.maxe > MAX_LSB);
    m = run_scene("head", 1.0 / 64, &p, &e);
    report("alpha_scale_bits = 0, built-in head, d = 1/64:", m);
    assert_int_equal(e, 0);
    assert_true(m.maxe > MAX_LSB);
}

/* Where the exponent is cut short (docs/datapath.md): the LUT's largest corrected
** alpha limits it, so one entry of alpha 0.99 allows 5 at d = 0.005 instead of 7, and
** an entry of alpha 1 none at all. Prints the error then;
** asserts the exponent, and that with none the image is the unscaled datapath's. */
static void test_exponent_limits(void **st)
{
    (void)st;
    dp_precision p, p0;
    dp_precision_default(&p);
    p0 = p;
    p0.alpha_scale_bits = 0;
    static const sd_case c = { 0.005, 64, 48 };
    static const struct { float a; int e; } lim[] = { { 0.99f, 5 }, { 1.0f, 0 } };
    for (size_t i = 0; i < sizeof lim / sizeof lim[0]; i++) {
        sd_extra_alpha = lim[i].a;
        int e, e0;
        metrics m = run_case(&c, true, &p, &e, NULL);
        metrics m0 = run_case(&c, true, &p0, &e0, NULL);
        char name[96];
        snprintf(name, sizeof name, "d = 0.005, LUT max alpha %.2f, e = %d:", (double)lim[i].a, e);
        report(name, m);
        assert_int_equal(e, lim[i].e);
        assert_int_equal(e0, 0);
        if (lim[i].e == 0)
            assert_true(m.maxe == m0.maxe && m.rmse == m0.rmse);
    }
    sd_extra_alpha = -1;
}

/* The accumulator's low bits live with each ray between its segments: the image is
** the same at 1, 3 and 8 threads (the default draws with 2), both orders, at e = 6. */
static void test_threads_same(void **st)
{
    (void)st;
    dp_precision p;
    dp_precision_default(&p);
    static const int nt[] = { 1, 3, 8 };
    static const sd_case small = { 0.01, 40, 32 };
    for (int o = 0; o < 2; o++)
        for (size_t i = 0; i < sizeof nt / sizeof nt[0]; i++) {
            dp_options t;
            memset(&t, 0, sizeof t);          /* the defaults: rasterizer path */
            t.threads = nt[i];
            int e;
            run_case(&small, o == 0, &p, &e, &t);
            printf("    d = 0.01, %s: %d threads bit-identical to 2 (exponent %d)\n",
                   o == 0 ? "f2b" : "b2f", nt[i], e);
            assert_int_equal(e, 6);
        }
    /* the accumulation path keeps the low bits the same way: front to back into a
    ** cleared buffer it is the rasterizer path bit for bit (docs/datapath.md) */
    dp_options a;
    memset(&a, 0, sizeof a);
    a.path = DP_PATH_ACCUMULATION;
    int e;
    run_case(&small, true, &p, &e, &a);
    printf("    d = 0.01, f2b: accumulation path bit-identical to the rasterizer path\n");
}

/* The frame report says when the exponent was cut short (driver.alpha_short_draws,
** with the exponent and what the distance asked for), which `vxsim` turns into a
** warning: a 16^3 slab at d = 0.005 with a LUT whose top entry is opaque, against
** one whose top entry is 0.5. */
static void draw_short(float top, uint64_t *shortd, uint64_t *e, uint64_t *want)
{
    VXcontext *ctx = vxCreateContext("vis48xp", 24, 24, NULL);
    assert_non_null(ctx);
    vxMakeCurrent(ctx);
    enum { N = 16 };
    static uint8_t vox[N * N * N];
    for (int i = 0; i < N * N * N; i++)
        vox[i] = (uint8_t)(i % 7 == 0 ? 255 : 40 + i % 50);
    VXUblocks bl;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, N, N, N, vox, NULL, 32, &bl), VX_NO_ERROR);
    /* The whole table: the exponent looks at every entry, reachable or not. */
    static float lut[65536 * 4];
    for (int i = 0; i < 65536; i++) {
        lut[4 * i] = lut[4 * i + 1] = lut[4 * i + 2] = (float)(i & 255) / 255.0f;
        lut[4 * i + 3] = (i & 255) == 255 ? top : 0.002f * (float)(i % 50);
    }
    vxVolumeSize(N, N, N);
    vxVolumeFormat(VX_INTENSITY8);
    vxClassifyField(VX_INTENSITY, 8, 0);
    vxLookupTable(65536, VX_FLOAT, lut);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-2, 18, -2, 18, -40, 40);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxViewport(0, 0, 24, 24);
    vxSampleDistance(0.005);
    vxEnable(VX_BLEND);
    vxDepthMask(VX_FALSE);
    vxOrdering(VX_FRONT_TO_BACK);
    vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);      /* under: the exponent applies */
    vxBlendEquation(VX_FUNC_ADD);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    vxDrawVolume(bl.count, (const void *const *)bl.blocks, bl.actions, bl.sizes);
    vxSwapBuffers();
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    VXcounter c;
    assert_true(vxGetCounterByName(0, "driver.alpha_short_draws", &c));
    *shortd = c.u;
    assert_true(vxGetCounterByName(0, "driver.alpha_exponent", &c));
    *e = c.u;
    assert_true(vxGetCounterByName(0, "driver.alpha_exponent_wanted", &c));
    *want = c.u;
    vxuFreeBlocks(&bl);
    vxDestroyContext(ctx);
}

static void test_short_exponent_reported(void **st)
{
    (void)st;
    uint64_t s1, e1, w1, s2, e2, w2;
    draw_short(1.0f, &s1, &e1, &w1);
    draw_short(0.5f, &s2, &e2, &w2);
    printf("    d = 0.005, top LUT alpha 1: exponent %llu of %llu asked, short draws %llu;"
           " top alpha 0.5: %llu of %llu, short %llu\n", (unsigned long long)e1,
           (unsigned long long)w1, (unsigned long long)s1, (unsigned long long)e2,
           (unsigned long long)w2, (unsigned long long)s2);
    assert_int_equal(w1, 7);        /* floor(log2(1 / 0.005)) */
    assert_int_equal(e1, 0);
    assert_int_equal(s1, 1);
    assert_int_equal(w2, 7);
    assert_true(e2 >= 1 && e2 <= 7);
    assert_int_equal(s2, e2 < w2 ? 1 : 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_builtin_scenes),
        cmocka_unit_test(test_sample_distances),
        cmocka_unit_test(test_without_exponent),
        cmocka_unit_test(test_exponent_limits),
        cmocka_unit_test(test_threads_same),
        cmocka_unit_test(test_short_exponent_reported),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
