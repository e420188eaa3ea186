/*
** tests/test_accuracy.c -- accuracy of the float64 reference renderer against
** closed forms and against itself (docs/pipeline.md, "Accuracy"), through the
** public API: the Marschner-Lobb interpolation error table, opacity correction
** on a homogeneous slab, front-to-back = back-to-front, MIP order independence,
** and early ray termination. Each figure is printed next to its bound.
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
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "api/vx_rays.h"
#include "api/reference.h"

static const double pi = 3.14159265358979323846;

static uint64_t g_rng = 0x2545F4914F6CDD1Dull;
static double rnd(void)
{
    g_rng ^= g_rng << 13;
    g_rng ^= g_rng >> 7;
    g_rng ^= g_rng << 17;
    return (double)(g_rng >> 11) / 9007199254740992.0;
}

static VXcontext *ctx_new(int w, int h, const char *const *settings)
{
    VXcontext *c = vxCreateContext(NULL, w, h, settings);
    if (!c)
        printf("vxCreateContext: %s\n", vxCreateError());
    assert_non_null(c);
    vxMakeCurrent(c);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    return c;
}

static vxref_fb *ctx_fb(VXcontext *c)
{
    vxref_fb *fb = vxref_backend_fb(vx_context_backend(c));
    assert_non_null(fb);
    return fb;
}

static void ctx_free(VXcontext *c)
{
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

/* Blocks of the current context's block edge. */
static void build_blocks(VXenum format, int nx, int ny, int nz, const void *data, VXUblocks *b)
{
    VXint B = 0;
    vxGetIntegerv(VX_BLOCK_SIZE, &B);
    assert_int_equal(vxuBuildBlocks(format, nx, ny, nz, data, NULL, B, b), VX_NO_ERROR);
}

static void draw(const VXUblocks *b)
{
    vxDrawVolume(b->count, (const void *const *)b->blocks, b->actions, b->sizes);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
}

/* An exact orthographic view (power-of-two extents) looking down -z. */
static void ortho_exact(double l, double r, double b, double t)
{
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(l, r, b, t, -128, 128);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
}

static uint16_t *make_blob(int nx, int ny, int nz)
{
    uint16_t *v = malloc((size_t)nx * ny * nz * sizeof *v);
    assert_non_null(v);
    for (int k = 0; k < nz; k++)
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < nx; i++) {
                double x = (i + 0.5) / nx - 0.5, y = (j + 0.5) / ny - 0.5, z = (k + 0.5) / nz - 0.5;
                double f = exp(-(x * x + y * y + z * z) * 10.0) * (0.7 + 0.3 * sin(11 * x + 7 * y - 5 * z));
                v[i + (size_t)nx * (j + (size_t)ny * k)] = (uint16_t)floor(f * 65535 * 0.95);
            }
    return v;
}

/* A perspective, rotated, lit view of the blob with an opacity ramp. */
static void blob_scene(int n)
{
    vxVolumeFormat(VX_INTENSITY16);
    vxVolumeSize(n, n, n);
    vxVolumeSpacing(1.0, 1.0, 1.25);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxFrustum(-0.6, 0.6, -0.6, 0.6, 1.5, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxTranslated(0, 0, -2.2 * n);
    vxRotated(35, 1, 0.4, 0.2);
    vxTranslated(-n / 2.0, -n / 2.0, -n / 2.0);
    static float lut[65536 * 4];
    for (int i = 0; i < 65536; i++) {
        double v = i / 65535.0;
        lut[4 * i] = (float)v;
        lut[4 * i + 1] = (float)(1 - v);
        lut[4 * i + 2] = (float)(0.5 + 0.5 * sin(20 * v));
        lut[4 * i + 3] = (float)(v < 0.15 ? 0 : fmin(1, (v - 0.15) * 2.5));
    }
    vxLookupTable(65536, VX_FLOAT, lut);
    vxEnable(VX_LIGHTING);
    vxEnable(VX_LIGHT0);
    float spec[4] = { 0.4f, 0.4f, 0.4f, 1 };
    vxMaterialfv(VX_SPECULAR, spec);
    vxMaterialf(VX_SHININESS, 20);
    vxSampleDistance(0.7);
    vxEnable(VX_BLEND);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
}

static void set_order(VXenum order)
{
    vxOrdering(order);
    if (order == VX_BACK_TO_FRONT)
        vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    else
        vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    vxClearColor(0, 0, 0, 0);
    vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
}

static double fb_max_diff(const vxref_fb *a, const double *b)
{
    double m = 0;
    for (size_t i = 0; i < (size_t)a->w * a->h * 4; i++)
        m = fmax(m, fabs(a->rgba[i] - b[i]));
    return m;
}

static double fb_max_diff_raw(const double *a, const double *b, size_t n)
{
    double m = 0;
    for (size_t i = 0; i < n; i++)
        m = fmax(m, fabs(a[i] - b[i]));
    return m;
}

static double *fb_copy(const vxref_fb *a)
{
    size_t n = (size_t)a->w * a->h * 4;
    double *c = malloc(n * sizeof *c);
    assert_non_null(c);
    memcpy(c, a->rgba, n * sizeof *c);
    return c;
}

static double fb_alpha_sum(const vxref_fb *a)
{
    double s = 0;
    for (size_t i = 0; i < (size_t)a->w * a->h; i++)
        s += a->rgba[4 * i + 3];
    return s;
}

/* ---------------- Marschner-Lobb ---------------- */

/* accuracy-references.md: f_M = 6, alpha = 0.25, on [-1,1]^3. */
static double ml_signal(double x, double y, double z)
{
    const double fm = 6.0, al = 0.25;
    double r = sqrt(x * x + y * y);
    double rr = cos(2 * pi * fm * cos(pi * r / 2));
    return (1 - sin(pi * z / 2) + al * (1 + rr)) / (2 * (1 + al));
}

static void test_marschner_lobb_table(void **st)
{
    (void)st;
    const int levels[4] = { 21, 41, 81, 161 };
    double rms[4], mx[4];
    printf("  Marschner-Lobb, trilinear reconstruction of the field (16-bit voxels), 20000 points\n");
    printf("  %6s %10s %12s %12s %8s\n", "grid", "h", "max err", "RMS err", "ratio");
    for (int l = 0; l < 4; l++) {
        int n = levels[l];
        double h = 2.0 / (n - 1);
        VXcontext *c = ctx_new(4, 4, NULL);
        vxVolumeFormat(VX_INTENSITY16);
        vxVolumeSize(n, n, n);
        vxVolumeSpacing(h, h, h);
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        uint16_t *vol = malloc((size_t)n * n * n * sizeof *vol);
        assert_non_null(vol);
        for (int k = 0; k < n; k++)
            for (int j = 0; j < n; j++)
                for (int i = 0; i < n; i++)
                    vol[i + (size_t)n * (j + (size_t)n * k)] =
                        (uint16_t)floor(ml_signal(-1 + i * h, -1 + j * h, -1 + k * h) * 65535 + 0.5);
        VXUblocks b;
        build_blocks(VX_INTENSITY16, n, n, n, vol, &b);
        free(vol);
        vx_block_list bl = { b.count, (const void *const *)b.blocks, b.actions, b.sizes };
        char err[256];
        vxref_volume *v = vxref_volume_open(vx_context_state(c), &bl, err, sizeof err);
        assert_non_null(v);
        g_rng = 0x9E3779B97F4A7C15ull;         /* the same points at every level */
        double ss = 0, m = 0;
        const int M = 20000;
        for (int s = 0; s < M; s++) {
            double x = -1 + 2 * rnd(), y = -1 + 2 * rnd(), z = -1 + 2 * rnd();
            double p[3] = { x + 1, y + 1, z + 1 }, q[4];
            vxref_volume_sample(v, p, q);       /* default LUT: alpha = intensity */
            double e = fabs(q[3] - ml_signal(x, y, z));
            ss += e * e;
            m = fmax(m, e);
        }
        rms[l] = sqrt(ss / M);
        mx[l] = m;
        if (l == 0)
            printf("  %4d^3 %10.6f %12.6g %12.6g %8s\n", n, h, mx[l], rms[l], "-");
        else
            printf("  %4d^3 %10.6f %12.6g %12.6g %8.3f\n", n, h, mx[l], rms[l], rms[l - 1] / rms[l]);
        vxref_volume_close(v);
        vxuFreeBlocks(&b);
        ctx_free(c);
    }
    /* asymptotically O(h^2): about 4x per halving once the signal is resolved
    ** (21^3 and 41^3 undersample its f_M = 6 ripple, so their ratio is lower) */
    for (int l = 2; l < 4; l++) {
        double ratio = rms[l - 1] / rms[l];
        printf("  RMS ratio %d->%d: %.3f (bound [3, 5])\n", levels[l - 1], levels[l], ratio);
        assert_true(ratio >= 3.0 && ratio <= 5.0);
    }
    assert_true(mx[3] < mx[2] && mx[2] < mx[1]);
}

/* ---------------- opacity correction on a slab ---------------- */

/* Samples of the ray A + t D (t in [0, len]) at t = k d, k >= 0, inside the closed box
** [0, hi]: found from the geometry alone (the slab method), not from the code under
** test. Unless exact (every quantity a small binary fraction, so this arithmetic is
** exact), *ambiguous is set when a crossing falls within 1e-6 of a sample, where an
** independent computation can round to the other side of the face. */
static long slab_samples(const double A[3], const double D[3], const double hi[3], double d, double len,
                         bool exact, bool *ambiguous)
{
    double tlo = 0, thi = len;
    *ambiguous = false;
    for (int c = 0; c < 3; c++) {
        if (D[c] == 0) {
            if (A[c] < 0 || A[c] > hi[c])
                return 0;
            continue;
        }
        double t0 = (0 - A[c]) / D[c], t1 = (hi[c] - A[c]) / D[c];
        if (t0 > t1) {
            double t = t0;
            t0 = t1;
            t1 = t;
        }
        tlo = fmax(tlo, t0);
        thi = fmin(thi, t1);
    }
    if (thi < tlo)
        return 0;
    double u0 = tlo / d, u1 = thi / d;
    if (!exact && (fabs(u0 - nearbyint(u0)) < 1e-6 || fabs(u1 - nearbyint(u1)) < 1e-6))
        *ambiguous = true;
    long k0 = (long)ceil(u0), k1 = (long)floor(u1);
    return k1 >= k0 ? k1 - k0 + 1 : 0;
}

/* The rotation of glRotated(deg, x, y, z) (column vectors), as a 3x3 row-major matrix. */
static void rotation(double deg, double x, double y, double z, double R[9])
{
    double l = sqrt(x * x + y * y + z * z), c = cos(deg * pi / 180), s = sin(deg * pi / 180);
    x /= l;
    y /= l;
    z /= l;
    double t = 1 - c;
    double m[9] = { x * x * t + c, x * y * t - z * s, x * z * t + y * s,
                    y * x * t + z * s, y * y * t + c, y * z * t - x * s,
                    z * x * t - y * s, z * y * t + x * s, z * z * t + c };
    memcpy(R, m, sizeof m);
}

static void test_slab_opacity_correction(void **st)
{
    (void)st;
    enum { W = 32, NZ = 17 };
    const double a = 0.3, d0 = 1.0;
    double dist[3] = { 1.0, 0.5, 0.25 };
    uint16_t *vol = malloc((size_t)40 * 40 * NZ * sizeof *vol);
    for (int i = 0; i < 40 * 40 * NZ; i++)
        vol[i] = 40000;
    static float lut[65536 * 4];
    for (int i = 0; i < 65536; i++) {
        lut[4 * i] = lut[4 * i + 1] = lut[4 * i + 2] = 1.0f;
        lut[4 * i + 3] = (float)a;
    }
    double af = (float)a;                      /* the LUT holds floats */
    const double hi[3] = { 39, 39, NZ - 1 };
    /* The oblique view's rotation, about the slab's centre c: object = c + R^T (eye - c),
    ** and the eye ray of pixel (x, y) runs from (4.5 + x, 4.5 + y, 128) (the near plane of
    ** glOrtho(4, 36, 4, 36, -128, 128) at the pixel's centre) along -z for 256. */
    double R[9];
    rotation(25, 1, 0.5, 0, R);
    const double cen[3] = { 20, 20, 8 };
    for (int view = 0; view < 2; view++) {
        for (int t = 0; t < 3; t++) {
            VXcontext *c = ctx_new(W, W, NULL);
            vxVolumeFormat(VX_INTENSITY16);
            vxVolumeSize(40, 40, NZ);
            vxLookupTable(65536, VX_FLOAT, lut);
            vxClassifyf(VX_LUT_REFERENCE_DISTANCE, d0);
            vxSampleDistance(dist[t]);
            vxEnable(VX_BLEND);
            vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
            ortho_exact(4, 36, 4, 36);
            if (view == 1) {                    /* oblique: path lengths vary per ray */
                vxTranslated(20, 20, 8);
                vxRotated(25, 1, 0.5, 0);
                vxTranslated(-20, -20, -8);
            }
            VXUblocks b;
            build_blocks(VX_INTENSITY16, 40, 40, NZ, vol, &b);
            draw(&b);
            vxref_fb *fb = ctx_fb(c);
            vx_ray_setup rs;
            vx_rays_init(&rs, vx_context_state(c));
            double maxe = 0;
            long nmin = 1L << 30, nmax = 0, ambiguous = 0, agree = 0;
            for (int y = 0; y < W; y++)
                for (int x = 0; x < W; x++) {
                    /* the expected count, by hand from the geometry */
                    double Ae[3] = { 4.5 + x, 4.5 + y, 128 }, De[3] = { 0, 0, -1 }, A[3], D[3];
                    for (int i = 0; i < 3; i++) {
                        if (view == 0) {
                            A[i] = Ae[i];
                            D[i] = De[i];
                            continue;
                        }
                        A[i] = cen[i];
                        D[i] = 0;
                        for (int j = 0; j < 3; j++) {   /* R^T: R[j][i] */
                            A[i] += R[3 * j + i] * (Ae[j] - cen[j]);
                            D[i] += R[3 * j + i] * De[j];
                        }
                    }
                    bool amb;
                    long n = slab_samples(A, D, hi, dist[t], 256, view == 0, &amb);
                    /* the code under test's count, compared where the hand count is sure */
                    vx_ray r;
                    vx_ray_for_pixel(&rs, x, y, &r);
                    long nc = r.k1 >= r.k0 ? r.k1 - r.k0 + 1 : 0;
                    if (amb) {
                        ambiguous++;
                        continue;
                    }
                    assert_int_equal(nc, n);
                    agree++;
                    double L = n * dist[t];
                    double want = 1 - pow(1 - af, L / d0);
                    maxe = fmax(maxe, fabs(fb->rgba[4 * (y * W + x) + 3] - want));
                    maxe = fmax(maxe, fabs(fb->rgba[4 * (y * W + x) + 0] - want));
                    if (n > 0) {
                        nmin = n < nmin ? n : nmin;
                        nmax = n > nmax ? n : nmax;
                    }
                }
            if (view == 0) {
                /* face on: the closed box [0, NZ-1] holds the samples k = 0 .. (NZ-1)/d */
                long expect = lround((NZ - 1) / dist[t]) + 1;
                printf("  slab samples per ray: %ld..%ld (expected %ld = (NZ-1)/d + 1)\n", nmin, nmax, expect);
                assert_int_equal(nmin, expect);
                assert_int_equal(nmax, expect);
                assert_int_equal(ambiguous, 0);
            }
            if (view == 0)
                printf("  slab 16 thick, d = %-5g: %ld samples, L = n*d = %g, alpha %.12f,"
                       " max |err| %.3g (bound 1e-9)\n", dist[t], nmax, nmax * dist[t],
                       fb->rgba[4 * (16 * W + 16) + 3], maxe);
            else
                printf("  oblique slab, d = %-5g: %ld..%ld samples per ray (counted from the geometry;"
                       " %ld rays agree with vx_rays, %ld within 1e-6 of a face skipped),"
                       " max |err| %.3g (bound 1e-9)\n", dist[t], nmin, nmax, agree, ambiguous, maxe);
            assert_true(nmax > 0);
            assert_true(nmin < nmax || view == 0);      /* the oblique path lengths do vary */
            assert_true(ambiguous <= W * W / 100);
            assert_true(maxe < 1e-9);
            vxuFreeBlocks(&b);
            ctx_free(c);
        }
    }
    free(vol);
}

/* ---------------- compositing order ---------------- */

static void test_front_to_back_equals_back_to_front(void **st)
{
    (void)st;
    enum { W = 48, N = 28 };
    uint16_t *vol = make_blob(N, N, N);
    double *btf = NULL;
    VXenum orders[2] = { VX_BACK_TO_FRONT, VX_FRONT_TO_BACK };
    for (int o = 0; o < 2; o++) {
        VXcontext *c = ctx_new(W, W, NULL);
        blob_scene(N);
        set_order(orders[o]);
        vxOrderingf(VX_TERMINATION_THRESHOLD, 1.0);
        VXUblocks b;
        build_blocks(VX_INTENSITY16, N, N, N, vol, &b);
        draw(&b);
        vxref_fb *fb = ctx_fb(c);
        if (o == 0) {
            btf = fb_copy(fb);
            printf("  blob: alpha sum %.6g over %d pixels\n", fb_alpha_sum(fb), W * W);
            assert_true(fb_alpha_sum(fb) > W * W / 10.0);
        } else {
            double e = fb_max_diff(fb, btf);
            printf("  front-to-back (1-dst alpha, one; threshold 1) vs back-to-front (one, 1-src alpha):"
                   " max |diff| %.3g (bound 1e-12)\n", e);
            assert_true(e < 1e-12);
        }
        vxuFreeBlocks(&b);
        ctx_free(c);
    }
    free(btf);
    free(vol);
}

static void test_mip_order_independent(void **st)
{
    (void)st;
    enum { W = 40, N = 24 };
    uint16_t *vol = make_blob(N, N, N);
    double *first = NULL;
    VXenum orders[2] = { VX_BACK_TO_FRONT, VX_FRONT_TO_BACK };
    for (int o = 0; o < 2; o++) {
        VXcontext *c = ctx_new(W, W, NULL);
        blob_scene(N);
        vxDisable(VX_LIGHTING);
        vxOrdering(orders[o]);
        vxBlendEquation(VX_MAX);
        /* termination is for over-compositing; with MAX it would cut rays short */
        vxDisable(VX_EARLY_RAY_TERMINATION);
        VXUblocks b;
        build_blocks(VX_INTENSITY16, N, N, N, vol, &b);
        draw(&b);
        vxref_fb *fb = ctx_fb(c);
        if (o == 0) {
            first = fb_copy(fb);
            assert_true(fb_alpha_sum(fb) > 10);
        } else {
            bool same = memcmp(first, fb->rgba, sizeof(double) * 4 * W * W) == 0;
            printf("  MIP back-to-front vs front-to-back: max |diff| %.3g, bit-identical %s (bound: identical)\n",
                   fb_max_diff(fb, first), same ? "yes" : "NO");
            assert_true(same);
        }
        vxuFreeBlocks(&b);
        ctx_free(c);
    }
    free(first);
    free(vol);
}

/* ---------------- early ray termination ---------------- */

static void test_early_termination(void **st)
{
    (void)st;
    enum { W = 40, N = 24 };
    uint16_t *vol = make_blob(N, N, N);
    static float lut[65536 * 4];
    for (int i = 0; i < 65536; i++) {       /* dense: most rays saturate */
        double v = i / 65535.0;
        lut[4 * i] = (float)v;
        lut[4 * i + 1] = 0.5f;
        lut[4 * i + 2] = (float)(1 - v);
        lut[4 * i + 3] = (float)fmin(1, 3 * v);
    }
    /* 0: disabled, 1: threshold 1.0, 2: default threshold 1 - 1/255 */
    double *img[3];
    uint8_t *ub[3];
    for (int m = 0; m < 3; m++) {
        VXcontext *c = ctx_new(W, W, NULL);
        blob_scene(N);
        vxLookupTable(65536, VX_FLOAT, lut);
        set_order(VX_FRONT_TO_BACK);
        if (m == 0)
            vxDisable(VX_EARLY_RAY_TERMINATION);
        if (m == 1)
            vxOrderingf(VX_TERMINATION_THRESHOLD, 1.0);
        if (m == 2) {
            VXdouble t = 0;
            vxGetDoublev(VX_TERMINATION_THRESHOLD, &t);
            assert_true(t == 1.0 - 1.0 / 255.0);
            assert_true(vxIsEnabled(VX_EARLY_RAY_TERMINATION));
        }
        VXUblocks b;
        build_blocks(VX_INTENSITY16, N, N, N, vol, &b);
        draw(&b);
        img[m] = fb_copy(ctx_fb(c));
        ub[m] = malloc(W * W * 4);
        vxReadPixels(0, 0, W, W, VX_RGBA, VX_UNSIGNED_BYTE, ub[m]);
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        vxuFreeBlocks(&b);
        ctx_free(c);
    }
    bool exact = memcmp(img[0], img[1], sizeof(double) * 4 * W * W) == 0;
    int lsb = 0, changed = 0, opaque = 0;
    for (int i = 0; i < W * W * 4; i++) {
        int d = abs((int)ub[0][i] - (int)ub[2][i]);
        lsb = d > lsb ? d : lsb;
        changed += img[0][i] != img[2][i];
    }
    for (int i = 0; i < W * W; i++)
        opaque += img[0][4 * i + 3] >= 1.0 - 1.0 / 255.0;
    printf("  threshold 1.0 vs disabled: bit-identical %s\n", exact ? "yes" : "NO");
    printf("  default threshold: %d rays reach it, %d channels changed, max %d LSB (bound 1),"
           " max |diff| %.3g (bound 1/255)\n", opaque, changed, lsb, fb_max_diff_raw(img[0], img[2], W * W * 4));
    assert_true(exact);
    assert_true(opaque > W * W / 10);
    assert_true(changed > 0);                   /* termination did drop samples */
    assert_true(lsb <= 1);
    for (int m = 0; m < 3; m++) {
        free(img[m]);
        free(ub[m]);
    }
    free(vol);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_marschner_lobb_table),
        cmocka_unit_test(test_slab_opacity_correction),
        cmocka_unit_test(test_front_to_back_equals_back_to_front),
        cmocka_unit_test(test_mip_order_independent),
        cmocka_unit_test(test_early_termination),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
