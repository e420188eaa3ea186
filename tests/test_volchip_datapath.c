/*
** tests/test_volchip_datapath.c -- the volume chip datapath (chips/volchip_datapath.c):
** the [precision] section, the fixed-point primitives, the block traversal (every
** sample exactly once, the out-of-order path), work counts (render == count-only),
** determinism across threads, fast vs generic fragment paths, the two fragment paths
** (rasterizer vs accumulation buffer), tiling, and every error path.
** Image accuracy on full scenes is tests/test_bittrue.c's job.
*/
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "api/reference.h"
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "api/vx_rays.h"
#include "chips/raster_fb.h"
#include "chips/volchip_datapath.h"
#include "sim/config.h"

/* ---------------------------------------------------------------- fixtures */

static const char *const block16[] = { "reference.block=16", NULL };

typedef struct vol {
    VXUblocks    b;
    vx_block_list bl;
    int          n[3];
} vol;

/* A smooth blob with a shell: nonzero gradients everywhere, empty corners. */
static uint16_t blob(int x, int y, int z, int n, int maxv)
{
    double c = (n - 1) / 2.0;
    double r = sqrt((x - c) * (x - c) + (y - c) * (y - c) * 1.3 + (z - c) * (z - c) * 0.8) / (n / 2.0);
    double v = r < 0.85 ? 0.45 + 0.25 * sin(x * 0.4) * cos(y * 0.3 + z * 0.2) : r < 0.95 ? 0.95 : 0.0;
    return (uint16_t)floor(v * maxv + 0.5);
}

static void vol_build(vol *v, VXenum fmt, int n, int block)
{
    memset(v, 0, sizeof *v);
    v->n[0] = v->n[1] = v->n[2] = n;
    int bits = fmt == VX_INTENSITY8 ? 8 : fmt == VX_INTENSITY12 ? 12 : 16;
    size_t nv = (size_t)n * n * n;
    void *data = malloc(nv * (bits == 8 ? 1 : 2));
    assert_non_null(data);
    for (int z = 0; z < n; z++)
        for (int y = 0; y < n; y++)
            for (int x = 0; x < n; x++) {
                size_t i = (size_t)x + (size_t)n * ((size_t)y + (size_t)n * z);
                uint16_t val = blob(x, y, z, n, (1 << bits) - 1);
                if (bits == 8)
                    ((uint8_t *)data)[i] = (uint8_t)val;
                else
                    ((uint16_t *)data)[i] = val;
            }
    assert_int_equal(vxuBuildBlocks(fmt, n, n, n, data, NULL, block, &v->b), VX_NO_ERROR);
    free(data);
    v->bl.count = v->b.count;
    v->bl.ptr = (const void *const *)v->b.blocks;
    v->bl.action = v->b.actions;
    v->bl.size = v->b.sizes;
}

static void vol_free(vol *v)
{
    vxuFreeBlocks(&v->b);
}

/* A reference context (block 16) with a standard view of an n^3 volume. */
static VXcontext *view_ctx(int w, int h, int n, bool persp, double deg)
{
    VXcontext *c = vxCreateContext(NULL, w, h, block16);
    assert_non_null(c);
    vxMakeCurrent(c);
    double cc = (n - 1) / 2.0, R = cc * 1.8 + 1;
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    if (persp)
        vxFrustum(-0.5, 0.5, -0.5, 0.5, 1.5, 10 * R);
    else
        vxOrtho(-R, R, -R, R, R, 5 * R);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxTranslated(0, 0, persp ? -2.6 * R : -3 * R);
    vxRotated(25, 1, 0, 0);
    vxRotated(deg, 0, 1, 0);
    vxTranslated(-cc, -cc, -cc);
    vxVolumeFormat(VX_INTENSITY8);
    vxVolumeSize(n, n, n);
    vxClassifyField(VX_INTENSITY, 8, 8);
    float *lut = malloc(65536 * 4 * sizeof(float));
    for (int i = 0; i < 65536; i++) {
        double t = (i >> 8) / 255.0;
        lut[4 * i] = (float)t;
        lut[4 * i + 1] = (float)(1 - t);
        lut[4 * i + 2] = 0.5f;
        lut[4 * i + 3] = (float)(t > 0.2 ? 0.05 + 0.2 * t : 0);
    }
    vxLookupTable(65536, VX_FLOAT, lut);
    free(lut);
    vxEnable(VX_BLEND);
    vxOrdering(VX_BACK_TO_FRONT);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    return c;
}

static void front_to_back(void)
{
    vxOrdering(VX_FRONT_TO_BACK);
    vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
}

static raster_fb *fb_new(const dp_precision *p, int w, int h)
{
    raster_fb *fb = dp_fb_create(p, w, h, NULL, 0);
    assert_non_null(fb);
    return fb;
}

static bool fb_same(const raster_fb *a, const raster_fb *b)
{
    size_t n = (size_t)a->w * a->h;
    return memcmp(a->rgba, b->rgba, n * 4 * sizeof *a->rgba) == 0 &&
           memcmp(a->depth, b->depth, n * sizeof *a->depth) == 0;
}

static bool work_same(const dp_work *a, const dp_work *b)
{
    if (a->nblocks != b->nblocks || a->nchips != b->nchips || a->voxels != b->voxels ||
        a->samples != b->samples || a->fragments != b->fragments || a->rays != b->rays)
        return false;
    for (int i = 0; i < a->nblocks; i++) {
        if (a->blocks[i].block != i || b->blocks[i].block != i ||
            a->blocks[i].voxels != b->blocks[i].voxels || a->blocks[i].samples != b->blocks[i].samples)
            return false;
        if (memcmp(a->blocks[i].frags_per_chip, b->blocks[i].frags_per_chip,
                   (size_t)a->nchips * sizeof(uint32_t)) != 0)
            return false;
    }
    return true;
}

static int chip10(const void *ctx, int x, int y)
{
    (void)ctx;
    return (x + 3 * y) % 10;
}

static const rfb_interleave il10 = { 10, chip10, NULL };

/* max |a - b| over ubyte read-backs */
static int ubyte_maxdiff(const raster_fb *a, const raster_fb *b)
{
    size_t n = (size_t)a->w * a->h * 4;
    uint8_t *x = malloc(n), *y = malloc(n);
    rfb_read_pixels(a, 0, 0, a->w, a->h, VX_RGBA, VX_UNSIGNED_BYTE, x);
    rfb_read_pixels(b, 0, 0, b->w, b->h, VX_RGBA, VX_UNSIGNED_BYTE, y);
    int m = 0;
    for (size_t i = 0; i < n; i++)
        if (abs(x[i] - y[i]) > m)
            m = abs(x[i] - y[i]);
    free(x);
    free(y);
    return m;
}

static int ref_maxdiff(const vxref_fb *r, const raster_fb *b)
{
    size_t n = (size_t)b->w * b->h * 4;
    uint8_t *x = malloc(n), *y = malloc(n);
    vxref_read_pixels(r, 0, 0, b->w, b->h, VX_RGBA, VX_UNSIGNED_BYTE, x);
    rfb_read_pixels(b, 0, 0, b->w, b->h, VX_RGBA, VX_UNSIGNED_BYTE, y);
    int m = 0;
    for (size_t i = 0; i < n; i++)
        if (abs(x[i] - y[i]) > m)
            m = abs(x[i] - y[i]);
    free(x);
    free(y);
    return m;
}

/* ---------------------------------------------------------------- precision */

static void test_precision_section(void **st)
{
    (void)st;
    dp_precision p;
    dp_precision_default(&p);
    assert_int_equal(p.voxel_bits, 16);
    assert_int_equal(p.lut_bits, 16);
    assert_int_equal(p.weight_bits, 12);
    assert_int_equal(p.color_bits, 16);
    assert_int_equal(p.z_bits, 24);
    char err[256];
    assert_true(dp_precision_check(&p, err, sizeof err));
    /* every key is in bits and documented */
    for (size_t i = 0; i < dp_precision_section.nparams; i++) {
        assert_int_equal(dp_precision_section.params[i].unit, CFG_UNIT_BITS);
        assert_true(strlen(dp_precision_section.params[i].doc) > 20);
    }
    /* through the registry, as a machine description would set it */
    const cfg_section *secs[] = { &dp_precision_section };
    cfg *c = cfg_create(secs, 1);
    assert_non_null(c);
    assert_true(cfg_load_string(c, "[precision]\ncolor_bits = 8 bits\nz_bits = 16\n", "test", err,
                                sizeof err));
    dp_precision q;
    assert_true(cfg_fill(c, "precision", &q));
    assert_int_equal(q.color_bits, 8);
    assert_int_equal(q.z_bits, 16);
    assert_int_equal(q.lut_bits, 16);
    assert_false(cfg_set(c, "precision.color_bits=17", "--set", err, sizeof err));
    cfg_destroy(c);
    /* range errors name the key */
    q = p;
    q.weight_bits = 0;
    assert_false(dp_precision_check(&q, err, sizeof err));
    assert_non_null(strstr(err, "weight_bits"));
    q = p;
    q.color_bits = 17;
    assert_false(dp_precision_check(&q, err, sizeof err));
    assert_non_null(strstr(err, "color_bits"));
    assert_null(dp_fb_create(&q, 4, 4, err, sizeof err));
    assert_false(dp_precision_check(NULL, err, sizeof err));
    raster_fb *fb = dp_fb_create(&p, 4, 4, err, sizeof err);
    assert_non_null(fb);
    assert_int_equal(fb->cmax, 65535);
    rfb_destroy(fb);
}

static void test_fixed_point_primitives(void **st)
{
    (void)st;
    /* rounded division by 2^F - 1 by shifts: exact for x <= M^2 */
    for (int F = 4; F <= 11; F++) {
        uint64_t M = (1u << F) - 1;
        for (uint64_t x = 0; x <= M * M; x++)
            assert_int_equal(dp_rdiv_pow2m1(x, F), rfb_rdiv(x, M));
    }
    uint64_t s = 12345;
    for (int i = 0; i < 200000; i++) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        uint64_t x = (s >> 20) % (65535ull * 65535ull + 1);
        assert_int_equal(dp_rdiv_pow2m1(x, 16), rfb_rdiv(x, 65535));
    }
    assert_int_equal(dp_rdiv_pow2m1(65535ull * 65535ull, 16), 65535);
    assert_int_equal(dp_rdiv_pow2m1(255 * 255, 8), 255);     /* 0xff * 0xff is 0xff */
    /* lerp: exact at both ends, the rounded blend between */
    for (int W = 1; W <= 15; W += 7)
        for (uint32_t a = 0; a <= 65535; a += 4097)
            for (uint32_t b = 0; b <= 65535; b += 3001) {
                assert_int_equal(dp_lerp(a, b, 0, W), a);
                assert_int_equal(dp_lerp(a, b, 1u << W, W), b);
                uint32_t w = (a + b) % (1u << W);
                double t = w / (double)(1u << W);
                assert_int_equal(dp_lerp(a, b, w, W), (uint32_t)floor(a * (1 - t) + b * t + 0.5));
            }
}

/* ---------------------------------------------------------------- traversal */

/* Sum of the per-block samples == sum over pixels of the shared ray's k range. */
static uint64_t expected_samples(const vx_state *s)
{
    vx_ray_setup rs;
    vx_rays_init(&rs, s);
    uint64_t n = 0;
    for (int y = 0; y < s->height; y++)
        for (int x = 0; x < s->width; x++) {
            vx_ray r;
            vx_ray_for_pixel(&rs, x, y, &r);
            if (r.k1 >= r.k0)
                n += (uint64_t)(r.k1 - r.k0 + 1);
        }
    return n;
}

static void test_samples_exactly_once(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY8, 40, 16);
    for (int cfgi = 0; cfgi < 6; cfgi++) {
        VXcontext *c = view_ctx(48, 40, 40, cfgi >= 3, 30.0 + 40 * cfgi);
        if (cfgi & 1)
            front_to_back();
        if (cfgi == 2 || cfgi == 5)
            vxInterpolation(VX_NEAREST);
        if (cfgi == 4)
            vxSampleDistance(0.37);
        const vx_state *s = vx_context_state(c);
        dp_work w;
        memset(&w, 0, sizeof w);
        dp_options o = { DP_PATH_RASTERIZER, 0, &il10, false, false, false, false, false };
        char err[256];
        assert_int_equal(dp_count_work(s, &v.bl, &o, &w, err, sizeof err), VX_NO_ERROR);
        uint64_t want = expected_samples(s);
        assert_int_equal(w.samples, want);
        assert_int_equal(w.fragments, want);
        assert_int_equal(w.nblocks, 27);
        assert_int_equal(w.voxels, 40 * 40 * 40);
        dp_work_free(&w);
        vxDestroyContext(c);
    }
    vol_free(&v);
}

/* Counts from a full render equal the count-only traversal, on both paths. */
static void test_render_counts_equal_count_only(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY8, 40, 16);
    dp_precision p;
    dp_precision_default(&p);
    for (int cfgi = 0; cfgi < 8; cfgi++) {
        VXcontext *c = view_ctx(48, 40, 40, cfgi & 2, 10.0 + 47 * cfgi);
        if (cfgi & 1)
            front_to_back();
        if (cfgi == 5)
            vxInterpolation(VX_NEAREST);
        v.b.actions[13] = cfgi == 6 ? VX_SKIP : VX_RENDER_UNCOMPRESSED;
        const vx_state *s = vx_context_state(c);
        dp_options o = { (cfgi & 4) ? DP_PATH_ACCUMULATION : DP_PATH_RASTERIZER, 0, &il10, false, false, false, false, false };
        dp_work wr, wc;
        memset(&wr, 0, sizeof wr);
        memset(&wc, 0, sizeof wc);
        raster_fb *fb = fb_new(&p, 48, 40);
        char err[256];
        assert_int_equal(dp_render_volume(fb, s, &v.bl, &p, &o, &wr, err, sizeof err), VX_NO_ERROR);
        assert_int_equal(dp_count_work(s, &v.bl, &o, &wc, err, sizeof err), VX_NO_ERROR);
        assert_true(work_same(&wr, &wc));
        if (o.path == DP_PATH_ACCUMULATION)
            assert_int_equal(wr.fragments, wr.rays);
        else
            assert_int_equal(wr.fragments, wr.samples);
        if (cfgi == 6) {
            assert_int_equal(wr.blocks[13].voxels, 0);      /* skipped: not processed */
            assert_int_equal(wr.voxels, 40 * 40 * 40 - 16 * 16 * 16);
        }
        assert_true(wr.classified_blocks <= 27);            /* each block once, normal views */
        assert_int_equal(wr.fallback_rays, 0);
        rfb_destroy(fb);
        dp_work_free(&wr);
        dp_work_free(&wc);
        vxDestroyContext(c);
    }
    vol_free(&v);
}

/* The counting walk proves most block exits from their estimates' error bounds
** (datapath.md, "Counting"); the counts equal the walk that evaluates every exit,
** over oblique, axis-aligned (exits exactly on integers), perspective, skewed-
** spacing, nearest and block-skipping views, on both fragment paths. */
static void test_proven_exits_equal_evaluated(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY8, 40, 16);
    int views = 0;
    uint64_t samples = 0, rays = 0, ortho = 0, refetched = 0;
    for (int cfgi = 0; cfgi < 24; cfgi++) {
        VXcontext *c = view_ctx(48, 40, 40, cfgi % 3 == 1, 7.0 + 31 * cfgi);
        if (cfgi % 4 == 3) {                /* axis-aligned: crossings land on integers */
            vxMatrixMode(VX_MODELVIEW);
            vxLoadIdentity();
            vxTranslated(0, 0, -200);
            vxRotated(90.0 * (cfgi / 4), 0, 1, 0);
            vxTranslated(-19.5, -19.5, -19.5);
        }
        if (cfgi & 1)
            front_to_back();
        if (cfgi % 5 == 2)
            vxInterpolation(VX_NEAREST);
        if (cfgi % 6 == 4)
            vxVolumeSpacing(1.0, 0.7, 1.3);
        if (cfgi % 7 == 5)
            vxSampleDistance(cfgi == 12 ? 0.37 : 20.0);   /* 20: samples skip blocks */
        const vx_state *s = vx_context_state(c);
        dp_options o = { (cfgi & 2) ? DP_PATH_ACCUMULATION : DP_PATH_RASTERIZER, 0, &il10, false, false,
                         false, false, false };
        dp_work wf, we;
        memset(&wf, 0, sizeof wf);
        memset(&we, 0, sizeof we);
        char err[256];
        assert_int_equal(dp_count_work(s, &v.bl, &o, &wf, err, sizeof err), VX_NO_ERROR);
        o.exact_exits = true;
        assert_int_equal(dp_count_work(s, &v.bl, &o, &we, err, sizeof err), VX_NO_ERROR);
        assert_true(work_same(&wf, &we));
        /* most exits failing their proof: evaluated, on the exact ray fetched for it */
        dp_work ww;
        memset(&ww, 0, sizeof ww);
        o.exact_exits = false;
        o.wide_exit_margins = true;
        assert_int_equal(dp_count_work(s, &v.bl, &o, &ww, err, sizeof err), VX_NO_ERROR);
        assert_true(work_same(&ww, &we));
        refetched += ww.ortho_refetched;
        dp_work_free(&ww);
        assert_int_equal(wf.samples, expected_samples(s));
        assert_int_equal(we.ortho_rays, 0);         /* exact_exits: every ray set up exactly */
        views++;
        samples += wf.samples;
        rays += wf.rays;
        ortho += wf.ortho_rays;
        refetched += wf.ortho_refetched;
        dp_work_free(&wf);
        dp_work_free(&we);
        vxDestroyContext(c);
    }
    printf("    proven vs evaluated: %d views, %llu samples, counts identical; %llu of %llu rays"
           " counted from the view's direction; %llu refetched exactly with wide margins\n", views,
           (unsigned long long)samples, (unsigned long long)ortho, (unsigned long long)rays,
           (unsigned long long)refetched);
    assert_true(ortho > rays / 4);                  /* the orthographic views took the fast set-up */
    assert_true(refetched > ortho / 2);             /* and the refetch ran */
    vol_free(&v);
}

/* A small deterministic generator for the random views. */
static uint32_t row_rand(uint32_t *seed)
{
    *seed = *seed * 1664525u + 1013904223u;
    return *seed >> 8;
}

/* Orthographic views counted from the frame's direction (no exact ray set-up)
** give the counts of exact set-up, over random rotations (including the
** 1e-17 leftovers of right angles), offsets, sample distances, spacings,
** interpolations, volume sizes that are not block multiples and both orders. */
static void test_ortho_counts_random(void **st)
{
    (void)st;
    uint32_t seed = 777;
    int views = 0;
    uint64_t rays = 0, ortho = 0;
    for (int vi = 0; vi < 60; vi++) {
        int n = 20 + (int)(row_rand(&seed) % 30);
        vol v;
        vol_build(&v, VX_INTENSITY8, n, 16);
        VXcontext *c = view_ctx(40, 36, n, false, 0);
        double R = (n - 1) / 2.0 * 1.8 + 1;
        vxMatrixMode(VX_PROJECTION);
        vxLoadIdentity();
        vxOrtho(-R, R, -R * 0.9, R * 0.9, -4 * R, 4 * R);
        vxMatrixMode(VX_MODELVIEW);
        vxLoadIdentity();
        int snap = vi % 5 == 0;                     /* right angles: exact and tiny components */
        double ang[3];
        for (int k = 0; k < 3; k++)
            ang[k] = snap ? 90.0 * (row_rand(&seed) % 4) : (row_rand(&seed) % 36000) / 100.0;
        vxTranslated((row_rand(&seed) % 100) / 50.0 - 1, (row_rand(&seed) % 100) / 50.0 - 1, 0);
        vxRotated(ang[0], 1, 0, 0);
        vxRotated(ang[1], 0, 1, 0);
        vxRotated(ang[2], 0, 0, 1);
        vxTranslated(-(n - 1) / 2.0, -(n - 1) / 2.0, -(n - 1) / 2.0);
        if (vi % 3 == 1)
            front_to_back();
        if (vi % 4 == 2)
            vxInterpolation(VX_NEAREST);
        if (vi % 7 == 3)
            vxVolumeSpacing(1.0, 0.75, 1.25);
        if (vi % 6 == 5)
            vxSampleDistance(0.25 + (row_rand(&seed) % 100) / 40.0);
        const vx_state *s = vx_context_state(c);
        dp_options o = { vi % 2 ? DP_PATH_ACCUMULATION : DP_PATH_RASTERIZER, 0, &il10, false, false,
                         false, false, false };
        dp_work wf, we;
        memset(&wf, 0, sizeof wf);
        memset(&we, 0, sizeof we);
        assert_int_equal(dp_count_work(s, &v.bl, &o, &wf, NULL, 0), VX_NO_ERROR);
        o.exact_exits = true;
        assert_int_equal(dp_count_work(s, &v.bl, &o, &we, NULL, 0), VX_NO_ERROR);
        if (!work_same(&wf, &we))
            printf("    MISMATCH view %d: n %d angles %g %g %g\n", vi, n, ang[0], ang[1], ang[2]);
        assert_true(work_same(&wf, &we));
        views++;
        rays += wf.rays;
        ortho += wf.ortho_rays;
        dp_work_free(&wf);
        dp_work_free(&we);
        vxDestroyContext(c);
        vol_free(&v);
    }
    printf("    random orthographic views: %d, %llu rays, %llu (%.1f%%) counted from the view's"
           " direction, counts identical to exact set-up\n", views, (unsigned long long)rays,
           (unsigned long long)ortho, rays ? 100.0 * (double)ortho / (double)rays : 0.0);
    assert_true(ortho > rays / 2);
}

/* A ray whose first sample is its near point, exactly on the box's high face,
** in a view whose w is 1 - 2^-53 (not 1): the face test must use the exact
** ray's a = na / w (found by an adversarial review; one sample per ray of the
** pixel column was lost). */
static void test_ortho_face_on_near_point(void **st)
{
    (void)st;
    static const char *const cfg[] = { "reference.block=16", NULL };
    VXcontext *c = vxCreateContext(NULL, 32, 32, cfg);
    assert_non_null(c);
    vxMakeCurrent(c);
    vxVolumeFormat(VX_INTENSITY8);
    vxVolumeSize(17, 17, 17);
    vxVolumeSpacing(0x1.bb293d188af7dp-1, 1.0, 1.0);    /* 16 sx = column 6's near point x */
    vxClassifyField(VX_INTENSITY, 8, 0);
    static float lut[256 * 4];
    vxLookupTable(256, VX_FLOAT, lut);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-16, 16, -16, 16, 0, 64);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxRotated(128, 0, 1, 0);
    vxTranslated(-8, -8, -8);
    const vx_state *s = vx_context_state(c);
    static const void *ptr[8];
    static VXenum act[8];
    for (int i = 0; i < 8; i++)
        act[i] = VX_SKIP;                       /* counts depend on the geometry only */
    vx_block_list bl = { 8, ptr, act, NULL };
    dp_options o = { DP_PATH_RASTERIZER, 1, NULL, false, false, false, false, false };
    dp_work wf, we;
    memset(&wf, 0, sizeof wf);
    memset(&we, 0, sizeof we);
    assert_int_equal(dp_count_work(s, &bl, &o, &wf, NULL, 0), VX_NO_ERROR);
    o.exact_exits = true;
    assert_int_equal(dp_count_work(s, &bl, &o, &we, NULL, 0), VX_NO_ERROR);
    vx_ray_setup *rs = malloc(sizeof *rs);
    assert_non_null(rs);
    vx_rays_init(rs, s);
    vx_ray r;
    vx_ray_for_pixel(rs, 6, 16, &r);
    printf("    near point on the face (w - 1 = %g): ray k %ld..%ld; proven %llu samples %llu rays,"
           " exact %llu samples %llu rays\n", rs->inv_mvp[15] - 1.0, r.k0, r.k1,
           (unsigned long long)wf.samples, (unsigned long long)wf.rays,
           (unsigned long long)we.samples, (unsigned long long)we.rays);
    assert_true(rs->inv_mvp[15] != 1.0);        /* the case the test is for */
    assert_true(r.k0 == 0 && r.k1 == 0);
    assert_true(work_same(&wf, &we));
    assert_true(wf.ortho_rays > 0);
    free(rs);
    dp_work_free(&wf);
    dp_work_free(&we);
    vxDestroyContext(c);
}

/* More than 2^32 - 1 fragments of one block for one chip (a 1024^2 view of one
** block at sample distance 0.001): an error naming it, never a wrapped count. */
static void test_fragment_count_limit(void **st)
{
    (void)st;
    static const char *const cfg[] = { "reference.block=32", NULL };
    VXcontext *c = vxCreateContext(NULL, 1024, 1024, cfg);
    assert_non_null(c);
    vxMakeCurrent(c);
    vxVolumeFormat(VX_INTENSITY8);
    vxVolumeSize(32, 32, 32);
    vxClassifyField(VX_INTENSITY, 8, 0);
    static float lut[256 * 4];
    vxLookupTable(256, VX_FLOAT, lut);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-16, 16, -16, 16, 0, 100);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxTranslated(0, 0, -50);
    vxRotated(30, 1, 1, 0);
    vxTranslated(-15.5, -15.5, -15.5);
    static const void *ptr[1];
    static VXenum act[1] = { VX_SKIP };
    vx_block_list bl = { 1, ptr, act, NULL };
    dp_options o = { DP_PATH_RASTERIZER, 0, NULL, false, false, false, false, false };
    dp_work w;
    memset(&w, 0, sizeof w);
    char err[256];
    vxSampleDistance(0.01);                     /* 2.75e9 fragments: fits */
    assert_int_equal(dp_count_work(vx_context_state(c), &bl, &o, &w, err, sizeof err), VX_NO_ERROR);
    assert_int_equal(w.fragments, w.blocks[0].frags_per_chip[0]);
    uint64_t fits = w.fragments;
    vxSampleDistance(0.001);                    /* 2.75e10: does not */
    assert_int_equal(dp_count_work(vx_context_state(c), &bl, &o, &w, err, sizeof err), VX_INVALID_VALUE);
    printf("    one block, one chip: %llu fragments at d = 0.01; at d = 0.001: %s\n",
           (unsigned long long)fits, err);
    assert_non_null(strstr(err, "block 0"));
    assert_non_null(strstr(err, "2^32"));
    dp_work_free(&w);
    vxDestroyContext(c);
}

/* dp_count_begin / dp_count_end: the counts of dp_count_work, with the caller
** busy in between, for one and two threads; errors leave no job. */
static void test_count_begin_end(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY8, 40, 16);
    for (int cfgi = 0; cfgi < 4; cfgi++) {
        VXcontext *c = view_ctx(600, 40, 40, cfgi & 1, 20.0 + 33 * cfgi);   /* two column runs */
        const vx_state *s = vx_context_state(c);
        dp_options o = { DP_PATH_RASTERIZER, (cfgi & 2) ? 1 : 0, &il10, false, false, false, false, false };
        dp_work w, wj;
        memset(&w, 0, sizeof w);
        memset(&wj, 0, sizeof wj);
        assert_int_equal(dp_count_work(s, &v.bl, &o, &w, NULL, 0), VX_NO_ERROR);
        dp_count_job *j = NULL;
        assert_int_equal(dp_count_begin(s, &v.bl, &o, &j, NULL, 0), VX_NO_ERROR);
        assert_non_null(j);
        volatile double busy = 0;           /* the caller's own work meanwhile */
        for (int i = 0; i < 200000; i++)
            busy += i * 0.5;
        assert_true(busy > 0);
        assert_int_equal(dp_count_end(j, &wj, NULL, 0), VX_NO_ERROR);
        assert_true(work_same(&w, &wj));
        assert_true(w.rays > 0);
        /* a job whose counts are not wanted */
        assert_int_equal(dp_count_begin(s, &v.bl, &o, &j, NULL, 0), VX_NO_ERROR);
        assert_int_equal(dp_count_end(j, NULL, NULL, 0), VX_NO_ERROR);
        dp_work_free(&w);
        dp_work_free(&wj);
        vxDestroyContext(c);
    }
    char err[256];
    dp_count_job *j = (dp_count_job *)&err;     /* must be cleared on error */
    assert_int_equal(dp_count_begin(NULL, &v.bl, NULL, &j, err, sizeof err), VX_INVALID_VALUE);
    assert_null(j);
    assert_non_null(strstr(err, "NULL"));
    assert_int_equal(dp_count_begin(NULL, &v.bl, NULL, NULL, err, sizeof err), VX_INVALID_VALUE);
    assert_int_equal(dp_count_end(NULL, NULL, NULL, 0), VX_NO_ERROR);
    vol_free(&v);
}

/* Two application threads counting at once: one takes the shared worker, the
** other starts its own; both get the counts of a lone draw. */
typedef struct conc_arg {
    const vx_state      *s;
    const vx_block_list *bl;
    const dp_work       *want;
    int                  bad;
} conc_arg;

static void *conc_main(void *arg)
{
    conc_arg *a = arg;
    for (int i = 0; i < 20; i++) {
        dp_work w;
        memset(&w, 0, sizeof w);
        if (dp_count_work(a->s, a->bl, NULL, &w, NULL, 0) != VX_NO_ERROR || !work_same(&w, a->want))
            a->bad++;
        dp_work_free(&w);
    }
    return NULL;
}

static void test_concurrent_counts(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY8, 40, 16);
    VXcontext *c = view_ctx(64, 48, 40, false, 33);
    vx_state s1 = *vx_context_state(c);
    vxMakeCurrent(NULL);
    VXcontext *c2 = view_ctx(64, 48, 40, true, 71);
    vx_state s2 = *vx_context_state(c2);
    dp_work w1, w2;
    memset(&w1, 0, sizeof w1);
    memset(&w2, 0, sizeof w2);
    assert_int_equal(dp_count_work(&s1, &v.bl, NULL, &w1, NULL, 0), VX_NO_ERROR);
    assert_int_equal(dp_count_work(&s2, &v.bl, NULL, &w2, NULL, 0), VX_NO_ERROR);
    conc_arg a1 = { &s1, &v.bl, &w1, 0 }, a2 = { &s2, &v.bl, &w2, 0 };
    pthread_t t1, t2;
    assert_int_equal(pthread_create(&t1, NULL, conc_main, &a1), 0);
    assert_int_equal(pthread_create(&t2, NULL, conc_main, &a2), 0);
    pthread_join(t1, NULL);
    pthread_join(t2, NULL);
    printf("    two threads, 20 draws each: %d and %d differ from a lone draw (expected 0)\n", a1.bad,
           a2.bad);
    assert_int_equal(a1.bad, 0);
    assert_int_equal(a2.bad, 0);
    dp_work_free(&w1);
    dp_work_free(&w2);
    vxDestroyContext(c2);
    vxDestroyContext(c);
    vol_free(&v);
}

/* Every ray through the out-of-order path gives the identical image. */
static void test_out_of_order_path(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY8, 40, 16);
    dp_precision p;
    dp_precision_default(&p);
    for (int f2b = 0; f2b < 2; f2b++) {
        VXcontext *c = view_ctx(40, 40, 40, f2b, 33);
        if (f2b)
            front_to_back();
        const vx_state *s = vx_context_state(c);
        raster_fb *a = fb_new(&p, 40, 40), *b = fb_new(&p, 40, 40);
        dp_options o = { DP_PATH_RASTERIZER, 0, NULL, false, false, false, false, false };
        dp_work wa, wb;
        memset(&wa, 0, sizeof wa);
        memset(&wb, 0, sizeof wb);
        assert_int_equal(dp_render_volume(a, s, &v.bl, &p, &o, &wa, NULL, 0), VX_NO_ERROR);
        o.reverse_order = true;
        assert_int_equal(dp_render_volume(b, s, &v.bl, &p, &o, &wb, NULL, 0), VX_NO_ERROR);
        printf("    %s: %llu of %llu rays out of order, image identical\n", f2b ? "f2b" : "b2f",
               (unsigned long long)wb.fallback_rays, (unsigned long long)wb.rays);
        assert_true(wb.fallback_rays > wb.rays / 2);
        assert_true(fb_same(a, b));
        assert_true(work_same(&wa, &wb));
        rfb_destroy(a);
        rfb_destroy(b);
        dp_work_free(&wa);
        dp_work_free(&wb);
        vxDestroyContext(c);
    }
    vol_free(&v);
}

/* ---------------------------------------------------------------- determinism */

static void test_threads_bit_identical(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY12, 48, 16);
    dp_precision p;
    dp_precision_default(&p);
    VXcontext *c = view_ctx(64, 64, 48, true, 71);
    vxVolumeFormat(VX_INTENSITY12);
    vxClassifyField(VX_INTENSITY, 12, 4);
    vxClassifyField(VX_GRADIENT_MAGNITUDE, 4, 0);
    vxEnable(VX_LIGHTING);
    vxEnable(VX_LIGHT0);
    front_to_back();
    const vx_state *s = vx_context_state(c);
    raster_fb *a = fb_new(&p, 64, 64), *b = fb_new(&p, 64, 64);
    dp_options o1 = { DP_PATH_RASTERIZER, 1, &il10, false, false, false, false, false };
    dp_options o2 = { DP_PATH_RASTERIZER, 2, &il10, false, false, false, false, false };
    dp_work wa, wb;
    memset(&wa, 0, sizeof wa);
    memset(&wb, 0, sizeof wb);
    for (int rep = 0; rep < 3; rep++) {
        assert_int_equal(dp_render_volume(a, s, &v.bl, &p, &o1, &wa, NULL, 0), VX_NO_ERROR);
        assert_int_equal(dp_render_volume(b, s, &v.bl, &p, &o2, &wb, NULL, 0), VX_NO_ERROR);
        assert_true(fb_same(a, b));
        assert_true(work_same(&wa, &wb));
    }
    rfb_destroy(a);
    rfb_destroy(b);
    dp_work_free(&wa);
    dp_work_free(&wb);
    vxDestroyContext(c);
    vol_free(&v);
}

/* The specialised fragment loops give exactly what rfb_fragment gives. */
static void test_fast_paths_equal_generic(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY8, 40, 16);
    dp_precision p;
    dp_precision_default(&p);
    for (int cfgi = 0; cfgi < 8; cfgi++) {
        VXcontext *c = view_ctx(40, 40, 40, cfgi & 1, 20 + 30 * cfgi);
        if (cfgi == 1 || cfgi == 4) {
            front_to_back();
            vxOrderingf(VX_TERMINATION_THRESHOLD, 0.6);
        }
        if (cfgi == 2 || cfgi == 3) {
            vxBlendEquation(VX_MAX);
            vxInterpolation(cfgi == 2 ? VX_NEAREST : VX_TRILINEAR);
        }
        if (cfgi >= 4) {
            vxEnable(VX_DEPTH_TEST);
            vxDepthMask(VX_FALSE);
            vxDepthFunc(cfgi == 5 ? VX_LEQUAL : VX_LESS);
        }
        raster_fb *a = fb_new(&p, 40, 40), *b = fb_new(&p, 40, 40);
        vxClearColor(0.1f, 0.2f, 0.3f, 0.0f);
        vxClearDepth(0.7);          /* cuts the volume in depth */
        const vx_state *s = vx_context_state(c);
        rfb_clear(a, s, VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT, NULL, 0);
        rfb_clear(b, s, VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT, NULL, 0);
        for (int path = 0; path < 2; path++) {
            dp_options o = { path ? DP_PATH_ACCUMULATION : DP_PATH_RASTERIZER, 0, NULL, false, false, false, false, false };
            assert_int_equal(dp_render_volume(a, s, &v.bl, &p, &o, NULL, NULL, 0), VX_NO_ERROR);
            o.generic_fragments = true;
            assert_int_equal(dp_render_volume(b, s, &v.bl, &p, &o, NULL, NULL, 0), VX_NO_ERROR);
            assert_true(fb_same(a, b));
        }
        rfb_destroy(a);
        rfb_destroy(b);
        vxDestroyContext(c);
    }
    vol_free(&v);
}

/* ---------------------------------------------------------------- fragment paths */

/* Without geometry the accumulation buffer agrees with per-sample blending: exactly
** front to back into a cleared buffer (1 - 0 = 1 is exact), within rounding back to
** front over a background. */
static void test_accumulation_agrees_without_geometry(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY8, 40, 16);
    dp_precision p;
    dp_precision_default(&p);
    for (int f2b = 0; f2b < 2; f2b++) {
        VXcontext *c = view_ctx(48, 48, 40, false, 40);
        if (f2b)
            front_to_back();
        else
            vxClearColor(0.3f, 0.5f, 0.1f, 1.0f);
        const vx_state *s = vx_context_state(c);
        raster_fb *a = fb_new(&p, 48, 48), *b = fb_new(&p, 48, 48);
        rfb_clear(a, s, VX_COLOR_BUFFER_BIT, NULL, 0);
        rfb_clear(b, s, VX_COLOR_BUFFER_BIT, NULL, 0);
        dp_options o = { DP_PATH_RASTERIZER, 0, NULL, false, false, false, false, false };
        assert_int_equal(dp_render_volume(a, s, &v.bl, &p, &o, NULL, NULL, 0), VX_NO_ERROR);
        o.path = DP_PATH_ACCUMULATION;
        assert_int_equal(dp_render_volume(b, s, &v.bl, &p, &o, NULL, NULL, 0), VX_NO_ERROR);
        int worst16 = 0;
        for (int i = 0; i < 48 * 48 * 4; i++)
            if (abs(a->rgba[i] - b->rgba[i]) > worst16)
                worst16 = abs(a->rgba[i] - b->rgba[i]);
        int worst8 = ubyte_maxdiff(a, b);
        printf("    %s: accumulation vs per-sample: max %d LSB of 16 bits, %d of 8 (bound %s)\n",
               f2b ? "front to back, cleared" : "back to front over a background", worst16, worst8,
               f2b ? "exact" : "1");
        if (f2b)
            assert_int_equal(worst16, 0);
        else
            assert_true(worst8 <= 1);
        rfb_destroy(a);
        rfb_destroy(b);
        vxDestroyContext(c);
    }
    vol_free(&v);
}

/* With an opaque triangle through the volume, per-sample fragments are depth tested
** one by one (matches float64); the accumulated pixel has one depth, so the samples
** behind the triangle leak over it (or the whole ray is lost): the documented
** limitation of the accumulation path. */
static void test_accumulation_cannot_mix_geometry(void **st)
{
    (void)st;
    int n = 40, W = 48;
    vol v;
    vol_build(&v, VX_INTENSITY8, n, 16);
    dp_precision p;
    dp_precision_default(&p);
    VXcontext *c = view_ctx(W, W, n, false, 0);
    vxClearColor(0, 0, 0, 0);
    vxEnable(VX_DEPTH_TEST);
    vxDisable(VX_BLEND);
    vx_state s = *vx_context_state(c);
    /* a square in the volume's mid plane (object space z = centre), opaque red */
    double cc = (n - 1) / 2.0;
    float pos[12] = { (float)(cc - 15), (float)(cc - 15), (float)cc, (float)(cc + 15), (float)(cc - 15),
                      (float)cc, (float)(cc - 15), (float)(cc + 15), (float)cc, (float)(cc + 15),
                      (float)(cc + 15), (float)cc };
    float col[16];
    for (int i = 0; i < 4; i++) {
        col[4 * i] = 1; col[4 * i + 1] = 0; col[4 * i + 2] = 0; col[4 * i + 3] = 1;
    }
    vx_tri_batch tb = { VX_TRIANGLE_STRIP, 4, pos, NULL, col };
    raster_fb *ras = fb_new(&p, W, W), *acc = fb_new(&p, W, W);
    vxref_fb *ref = vxref_fb_create(W, W);
    assert_int_equal(rfb_draw_triangles(ras, &s, &tb, NULL, NULL, NULL, NULL, 0), VX_NO_ERROR);
    assert_int_equal(rfb_draw_triangles(acc, &s, &tb, NULL, NULL, NULL, NULL, 0), VX_NO_ERROR);
    assert_int_equal(vxref_draw_triangles(ref, &s, &tb, NULL, 0), VX_NO_ERROR);
    vxEnable(VX_BLEND);
    vxDepthMask(VX_FALSE);
    s = *vx_context_state(c);
    dp_options o = { DP_PATH_RASTERIZER, 0, NULL, false, false, false, false, false };
    assert_int_equal(dp_render_volume(ras, &s, &v.bl, &p, &o, NULL, NULL, 0), VX_NO_ERROR);
    o.path = DP_PATH_ACCUMULATION;
    assert_int_equal(dp_render_volume(acc, &s, &v.bl, &p, &o, NULL, NULL, 0), VX_NO_ERROR);
    assert_int_equal(vxref_draw_volume(ref, &s, &v.bl, NULL, 0), VX_NO_ERROR);
    int e_ras = ref_maxdiff(ref, ras), e_acc = ref_maxdiff(ref, acc);
    printf("    opaque square in the volume: per-sample path max error %d LSB (bound 2),"
           " accumulation path %d LSB (must be large)\n", e_ras, e_acc);
    assert_true(e_ras <= 2);
    assert_true(e_acc > 20);
    rfb_destroy(ras);
    rfb_destroy(acc);
    vxref_fb_destroy(ref);
    vxDestroyContext(c);
    vol_free(&v);
}

/* A drawable wider than one 512-pixel tile, viewport partly off it. */
static void test_tiles_and_viewport(void **st)
{
    (void)st;
    int n = 24, W = 1100, H = 12;
    vol v;
    vol_build(&v, VX_INTENSITY8, n, 16);
    dp_precision p;
    dp_precision_default(&p);
    VXcontext *c = view_ctx(W, H, n, false, 15);
    vxViewport(-30, -290, W + 60, 600);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-60, 60, -30, 30, 10, 300);
    const vx_state *s = vx_context_state(c);
    raster_fb *fb = fb_new(&p, W, H);
    vxref_fb *ref = vxref_fb_create(W, H);
    dp_work w, wc;
    memset(&w, 0, sizeof w);
    memset(&wc, 0, sizeof wc);
    assert_int_equal(dp_render_volume(fb, s, &v.bl, &p, NULL, &w, NULL, 0), VX_NO_ERROR);
    assert_int_equal(dp_count_work(s, &v.bl, NULL, &wc, NULL, 0), VX_NO_ERROR);
    assert_int_equal(vxref_draw_volume(ref, s, &v.bl, NULL, 0), VX_NO_ERROR);
    int e = ref_maxdiff(ref, fb);
    printf("    1100x12 drawable (3 tiles): %llu rays, max error %d LSB (bound 2)\n",
           (unsigned long long)w.rays, e);
    assert_true(w.rays > 0);
    assert_true(e <= 2);
    assert_true(work_same(&w, &wc));
    /* a viewport off the drawable, and singular matrices: nothing drawn, no error */
    raster_fb *empty = fb_new(&p, W, H), *blank = fb_new(&p, W, H);
    vxViewport(5000, 0, 10, 10);
    assert_int_equal(dp_render_volume(empty, vx_context_state(c), &v.bl, &p, NULL, &w, NULL, 0),
                     VX_NO_ERROR);
    assert_int_equal(w.samples, 0);
    assert_int_equal(w.voxels, (uint64_t)n * n * n);
    vxViewport(0, 0, W, H);
    vxMatrixMode(VX_MODELVIEW);
    vxScaled(0, 1, 1);
    assert_int_equal(dp_render_volume(empty, vx_context_state(c), &v.bl, &p, NULL, &w, NULL, 0),
                     VX_NO_ERROR);
    assert_int_equal(w.rays, 0);
    assert_true(fb_same(empty, blank));
    rfb_destroy(fb);
    rfb_destroy(empty);
    rfb_destroy(blank);
    vxref_fb_destroy(ref);
    dp_work_free(&w);
    dp_work_free(&wc);
    vxDestroyContext(c);
    vol_free(&v);
}

/* ---------------------------------------------------------------- errors */

static void test_errors(void **st)
{
    (void)st;
    vol v;
    vol_build(&v, VX_INTENSITY8, 24, 16);
    dp_precision p;
    dp_precision_default(&p);
    VXcontext *c = view_ctx(16, 16, 24, false, 0);
    vx_state s = *vx_context_state(c);
    raster_fb *fb = fb_new(&p, 16, 16), *blank = fb_new(&p, 16, 16);
    dp_work w;
    memset(&w, 0, sizeof w);
    char err[256];
    /* arguments */
    assert_int_equal(dp_render_volume(NULL, &s, &v.bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_VALUE);
    assert_int_equal(dp_count_work(&s, &v.bl, NULL, NULL, err, sizeof err), VX_INVALID_VALUE);
    dp_precision bad = p;
    bad.lut_bits = 3;
    assert_int_equal(dp_render_volume(fb, &s, &v.bl, &bad, NULL, NULL, err, sizeof err), VX_INVALID_VALUE);
    assert_non_null(strstr(err, "lut_bits"));
    bad = p;
    bad.color_bits = 8;                         /* fb is 16-bit */
    assert_int_equal(dp_render_volume(fb, &s, &v.bl, &bad, NULL, NULL, err, sizeof err), VX_INVALID_VALUE);
    assert_non_null(strstr(err, "colour"));
    raster_fb *small = fb_new(&p, 8, 16);
    assert_int_equal(dp_render_volume(small, &s, &v.bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_VALUE);
    assert_non_null(strstr(err, "drawable"));
    rfb_destroy(small);
    dp_options o = { (dp_fragment_path)7, 0, NULL, false, false, false, false, false };
    assert_int_equal(dp_render_volume(fb, &s, &v.bl, &p, &o, NULL, err, sizeof err), VX_INVALID_VALUE);
    assert_non_null(strstr(err, "path"));
    o.path = DP_PATH_RASTERIZER;
    o.threads = DP_THREADS_MAX + 1;
    assert_int_equal(dp_count_work(&s, &v.bl, &o, &w, err, sizeof err), VX_INVALID_VALUE);
    assert_non_null(strstr(err, "threads"));
    rfb_interleave none = { 0, NULL, NULL };
    o.threads = 0;
    o.interleave = &none;
    assert_int_equal(dp_count_work(&s, &v.bl, &o, &w, err, sizeof err), VX_INVALID_VALUE);
    assert_non_null(strstr(err, "interleave"));
    /* state */
    vx_state t = s;
    t.nx = 0;
    assert_int_equal(dp_render_volume(fb, &t, &v.bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "no volume"));
    assert_int_equal(dp_count_work(&t, &v.bl, NULL, &w, err, sizeof err), VX_INVALID_OPERATION);
    t = s;
    t.field[VX_FIELD_GRADIENT].width = 8;
    t.field[VX_FIELD_GRADIENT].shift = 12;
    assert_int_equal(dp_render_volume(fb, &t, &v.bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "gradient"));
    t = s;
    t.spacing[1] = -1;
    assert_int_equal(dp_render_volume(fb, &t, &v.bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "spacing"));
    t = s;
    t.sample_distance = 0;
    assert_int_equal(dp_render_volume(fb, &t, &v.bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    t = s;
    t.lut = NULL;
    assert_int_equal(dp_render_volume(fb, &t, &v.bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "LUT"));
    t = s;
    t.bits = 7;
    assert_int_equal(dp_render_volume(fb, &t, &v.bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    /* block lists */
    vx_block_list bl = v.bl;
    bl.count = 3;
    assert_int_equal(dp_render_volume(fb, &s, &bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "blocks"));
    VXenum act[8];
    const void *ptr[8];
    VXsizei sz[8];
    for (int b = 0; b < 8; b++) {
        act[b] = v.b.actions[b];
        ptr[b] = v.b.blocks[b];
        sz[b] = v.b.sizes[b];
    }
    bl.count = 8;
    bl.ptr = ptr;
    bl.action = act;
    bl.size = sz;
    act[2] = 0x77;
    assert_int_equal(dp_render_volume(fb, &s, &bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "block 2"));
    act[2] = VX_RENDER_UNCOMPRESSED;
    ptr[4] = NULL;
    assert_int_equal(dp_render_volume(fb, &s, &bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "block 4"));
    ptr[4] = v.b.blocks[4];
    sz[5] = 10;
    assert_int_equal(dp_render_volume(fb, &s, &bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "block 5"));
    sz[5] = v.b.sizes[5];
    bl.size = NULL;
    act[6] = VX_RENDER_COMPRESSED;
    assert_int_equal(dp_render_volume(fb, &s, &bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "block 6"));
    /* a compressed block that does not decode: named, and nothing drawn */
    bl.size = sz;
    static const uint8_t junk[3] = { 0x85, 1, 2 };       /* a literal run cut short */
    ptr[6] = junk;
    sz[6] = 3;
    assert_int_equal(dp_render_volume(fb, &s, &bl, &p, NULL, NULL, err, sizeof err), VX_INVALID_OPERATION);
    assert_non_null(strstr(err, "block 6 does not decode"));
    assert_true(fb_same(fb, blank));
    /* the count-only traversal does not read voxels: it still counts */
    assert_int_equal(dp_count_work(&s, &bl, NULL, &w, err, sizeof err), VX_NO_ERROR);
    assert_true(w.samples > 0);
    dp_work_free(&w);
    dp_work_free(NULL);
    rfb_destroy(fb);
    rfb_destroy(blank);
    vxDestroyContext(c);
    vol_free(&v);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_precision_section),
        cmocka_unit_test(test_fixed_point_primitives),
        cmocka_unit_test(test_samples_exactly_once),
        cmocka_unit_test(test_render_counts_equal_count_only),
        cmocka_unit_test(test_proven_exits_equal_evaluated),
        cmocka_unit_test(test_ortho_counts_random),
        cmocka_unit_test(test_ortho_face_on_near_point),
        cmocka_unit_test(test_fragment_count_limit),
        cmocka_unit_test(test_count_begin_end),
        cmocka_unit_test(test_concurrent_counts),
        cmocka_unit_test(test_out_of_order_path),
        cmocka_unit_test(test_threads_bit_identical),
        cmocka_unit_test(test_fast_paths_equal_generic),
        cmocka_unit_test(test_accumulation_agrees_without_geometry),
        cmocka_unit_test(test_accumulation_cannot_mix_geometry),
        cmocka_unit_test(test_tiles_and_viewport),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
