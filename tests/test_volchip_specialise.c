/*
** tests/test_volchip_specialise.c -- every specialised loop of the datapath, run
** and held against its most general form and against the float64 reference.
**
** The sample loop (chips/volchip_sample.c) and the classification row loop
** (chips/volchip_row.c) are instantiated from one list each. For every entry a
** draw is built whose state selects it; the same draw goes through a twin with
** dp_options.generic_kernels (fragment operations per sample, u by division,
** the general lighting unit, Q by division), which must give the same colours
** and depths bit for bit, and through the reference renderer, which must agree
** within the bounds of tests/test_bittrue.c. dp_work says which entry ran, so
** the coverage printed and asserted is observed, and its total is the list's.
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

#include "chips/volchip_datapath.h"
#include "tests/bittrue_dual.h"

#define SIZE 48             /* image edge */
#define NVOX 32             /* volume edge */

/* One draw's recipe: the state that selects a specialisation. */
typedef struct recipe {
    VXenum fmt;
    bool   nearest;
    int    blend;           /* B_UNDER, B_OVER, B_MAX, B_ALPHA_TEST */
    int    depth;           /* D_NONE, D_GEOMETRY (rasterizer, depth-tested), D_TRACK (accumulation) */
    bool   pow2_spacing;
    int    gradient;        /* G_NONE, G_EXACT, G_ROUNDED */
    int    light;           /* L_NONE, L_DIRECTIONAL, L_LOCAL_VIEWER */
    bool   lut16;           /* lut_bits == color_bits */
} recipe;

enum { B_UNDER, B_OVER, B_MAX, B_ALPHA_TEST };
enum { D_NONE, D_GEOMETRY, D_TRACK };
enum { G_NONE, G_EXACT, G_ROUNDED };
enum { L_NONE, L_DIRECTIONAL, L_LOCAL_VIEWER };

static const char *const blend_name[] = { "under", "over", "MAX", "over+alpha test" };
static const char *const depth_name[] = { "no depth", "depth test", "accumulation, depth" };

/* What a draw ran and how it compared. */
typedef struct outcome {
    int     seg, twin_seg, row, twin_row;
    metrics m;
} outcome;

/* An opaque quad through the volume, depth written, lighting off. */
static void opaque_quad(void)
{
    double c = (NVOX - 1) / 2.0;
    float quad[12] = { (float)(c - 20), (float)(c - 6), (float)(c - 20), (float)(c + 20), (float)(c - 1),
                       (float)(c - 20), (float)(c - 20), (float)(c + 1), (float)(c + 20), (float)(c + 20),
                       (float)(c + 6), (float)(c + 20) };
    float qn[12] = { 0, 1, -0.2f, 0, 1, -0.2f, 0, 1, -0.2f, 0, 1, -0.2f };
    float qc[16] = { 0.4f, 0.45f, 0.55f, 1, 0.5f, 0.4f, 0.3f, 1, 0.35f, 0.5f, 0.4f, 1, 0.6f, 0.6f, 0.6f, 1 };
    vxDisable(VX_LIGHTING);
    vxDisable(VX_BLEND);
    vxEnable(VX_DEPTH_TEST);
    vxDepthMask(VX_TRUE);
    vxDrawTriangles(VX_TRIANGLE_STRIP, 4, quad, qn, qc);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
}

static void set_blend(int blend)
{
    switch (blend) {
    case B_UNDER:
        compositing(true);
        break;
    case B_OVER:
        compositing(false);
        break;
    case B_MAX:
        vxEnable(VX_BLEND);
        vxOrdering(VX_FRONT_TO_BACK);
        vxBlendEquation(VX_MAX);
        vxBlendFunc(VX_ONE, VX_ONE);
        break;
    default:
        compositing(false);
        vxEnable(VX_ALPHA_TEST);
        vxAlphaFunc(VX_GREATER, 0.002);
        break;
    }
}

/* Draw r into the reference, the bit-true model and its generic twin. */
static outcome run_recipe(const recipe *r)
{
    dp_precision p;
    dp_precision_default(&p);
    if (r->gradient == G_ROUNDED)
        p.gradient_bits = 17;       /* 16-bit data: exact needs 18; one bit dropped */
    if (!r->lut16)
        p.lut_bits = 12;
    VXcontext *ctx;
    dual *d = dual_new(SIZE, SIZE, 16, &p, &ctx);
    d->opt.path = r->depth == D_TRACK ? DP_PATH_ACCUMULATION : DP_PATH_RASTERIZER;
    dp_options g = d->opt;
    g.generic_kernels = true;
    dual_add_twin(d, &g);

    vol v;
    vol_build(&v, V_HEAD, r->fmt, NVOX, 16);
    float *lut = calloc(65536 * 4, sizeof(float));
    assert_non_null(lut);
    lut_head(lut);
    static const double one[3] = { 1, 1, 1 }, aniso[3] = { 1, 1.25, 0.8 };
    view(NVOX, r->pow2_spacing ? one : aniso, false, 35, 20);
    vxClearColor(0, 0, 0, 0);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    if (r->depth == D_GEOMETRY) {
        opaque_quad();
        vxDepthMask(VX_FALSE);      /* a read-only depth test: what the fast loops take */
    } else if (r->depth == D_TRACK) {
        /* no geometry and no depth writes: otherwise the per-sample reference keeps
        ** only each ray's first sample, which the accumulation path cannot */
        vxEnable(VX_DEPTH_TEST);
        vxDepthMask(VX_FALSE);
    }
    vxLookupTable(65536, VX_FLOAT, lut);
    vxVolumeFormat(r->fmt);
    vxClassifyField(VX_INTENSITY, 8, 8);
    if (r->gradient != G_NONE) {
        vxClassifyField(VX_GRADIENT_MAGNITUDE, 8, 0);
        vxGradientf(VX_GRADIENT_MAGNITUDE_SCALE, 4.0);
    }
    if (r->light != L_NONE)
        lights(30);
    if (r->light == L_LOCAL_VIEWER)
        vxLightModeli(VX_LIGHT_MODEL_LOCAL_VIEWER, 1);
    vxInterpolation(r->nearest ? VX_NEAREST : VX_TRILINEAR);
    set_blend(r->blend);
    vol_draw(&v);

    outcome o = { d->work.segment_spec, d->twin_work.segment_spec, d->work.classify_spec,
                  d->twin_work.classify_spec, compare(d) };
    assert_true(dual_twin_same(d));
    assert_true(nonzero_pixels(d) > SIZE * SIZE / 20);
    free(lut);
    vxuFreeBlocks(&v.b);
    vxDestroyContext(ctx);
    return o;
}

/* Count i as run (once only: every recipe must select a different entry). */
static void mark(int *seen, int n, int i)
{
    assert_true(i >= 0 && i < n);
    assert_int_equal(seen[i], 0);
    seen[i] = 1;
}

static void test_segment_specialisations(void **st)
{
    (void)st;
    int n = dp_segment_spec_count();
    int *seen = calloc((size_t)n, sizeof *seen);
    assert_non_null(seen);
    int run = 0, maxe = 0;
    double minpsnr = INFINITY;
    for (int pw = 1; pw >= 0; pw--)
        for (int ne = 1; ne >= 0; ne--)
            for (int b = B_UNDER; b <= B_ALPHA_TEST; b++)
                for (int dz = D_NONE; dz <= D_TRACK; dz++) {
                    recipe r = { VX_INTENSITY8, ne, b, dz, pw, G_EXACT, L_DIRECTIONAL, true };
                    outcome o = run_recipe(&r);
                    mark(seen, n, o.seg);
                    run++;
                    /* the twin ran the most general loop of the same interpolation and depth */
                    const char *tn = dp_segment_spec_name(o.twin_seg);
                    assert_non_null(tn);
                    assert_non_null(strstr(tn, "GENERIC"));
                    assert_non_null(strstr(tn, "umul=0"));
                    char name[160];
                    snprintf(name, sizeof name, "%s (%s%s, %s, %s):", dp_segment_spec_name(o.seg),
                             ne ? "nearest" : "trilinear", pw ? "" : ", spacing 1/1.25/0.8",
                             blend_name[b], depth_name[dz]);
                    check_bounds(name, o.m);
                    maxe = o.m.maxe > maxe ? o.m.maxe : maxe;
                    minpsnr = o.m.psnr < minpsnr ? o.m.psnr : minpsnr;
                }
    int covered = 0;
    for (int i = 0; i < n; i++)
        covered += seen[i];
    printf("segment specialisations run: %d of %d (each bit-identical to the generic path; "
           "against the reference max %d LSB, min PSNR %.2f dB)\n", covered, n, maxe, minpsnr);
    assert_int_equal(run, n);
    assert_int_equal(covered, n);
    free(seen);
}

static void test_classify_row_specialisations(void **st)
{
    (void)st;
    static const char *const gname[] = { "no gradient", "exact gradient", "rounded gradient" };
    static const char *const lname[] = { "unlit", "directional lights", "local viewer" };
    int n = dp_classify_spec_count();
    int *seen = calloc((size_t)n, sizeof *seen);
    assert_non_null(seen);
    int run = 0, maxe = 0;
    double minpsnr = INFINITY;
    for (int gm = G_NONE; gm <= G_ROUNDED; gm++)
        for (int lm = L_NONE; lm <= L_LOCAL_VIEWER; lm++)
            for (int same = 1; same >= 0; same--) {
                if (gm == G_NONE && lm != L_NONE)
                    continue;           /* lighting needs the gradient: no such loop */
                recipe r = { VX_INTENSITY16, false, B_OVER, D_NONE, true, gm, lm, same };
                outcome o = run_recipe(&r);
                mark(seen, n, o.row);
                run++;
                const char *tn = dp_classify_spec_name(o.twin_row);
                assert_non_null(tn);
                assert_non_null(strstr(tn, "same_bits=0"));
                assert_null(strstr(tn, "light=FAST"));
                char name[160];
                snprintf(name, sizeof name, "%s (%s, %s, lut_bits %d):", dp_classify_spec_name(o.row),
                         gname[gm], lname[lm], same ? 16 : 12);
                check_bounds(name, o.m);
                maxe = o.m.maxe > maxe ? o.m.maxe : maxe;
                minpsnr = o.m.psnr < minpsnr ? o.m.psnr : minpsnr;
            }
    int covered = 0;
    for (int i = 0; i < n; i++)
        covered += seen[i];
    printf("classify-row specialisations run: %d of %d (each bit-identical to the generic path; "
           "against the reference max %d LSB, min PSNR %.2f dB)\n", covered, n, maxe, minpsnr);
    assert_int_equal(run, n);
    assert_int_equal(covered, n);
    free(seen);
}

/* The name tables are the lists: every entry named, nothing past the end. */
static void test_name_tables(void **st)
{
    (void)st;
    assert_true(dp_segment_spec_count() > 0);
    assert_true(dp_classify_spec_count() > 0);
    for (int i = 0; i < dp_segment_spec_count(); i++)
        assert_non_null(dp_segment_spec_name(i));
    for (int i = 0; i < dp_classify_spec_count(); i++)
        assert_non_null(dp_classify_spec_name(i));
    assert_null(dp_segment_spec_name(dp_segment_spec_count()));
    assert_null(dp_segment_spec_name(-1));
    assert_null(dp_classify_spec_name(dp_classify_spec_count()));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_name_tables),
        cmocka_unit_test(test_segment_specialisations),
        cmocka_unit_test(test_classify_row_specialisations),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
