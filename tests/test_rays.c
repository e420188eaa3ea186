/*
** tests/test_rays.c -- api/vx_rays.c, the one definition of the samples of a
** volume draw: k ranges exactly at the faces of the box, rays through pixel
** centres, depths, perspective and orthographic, degenerate set-ups, and
** sample positions that do not depend on the machine's block size.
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
#include "api/vx_math.h"
#include "api/vx_rays.h"
#include "api/reference.h"

static VXcontext *ctx_new(int w, int h, const char *const *settings)
{
    VXcontext *c = vxCreateContext(NULL, w, h, settings);
    if (!c)
        printf("vxCreateContext: %s\n", vxCreateError());
    assert_non_null(c);
    vxMakeCurrent(c);
    return c;
}

static void ctx_free(VXcontext *c)
{
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

static void check_close_print(const char *what, double got, double want, double tol)
{
    double e = fabs(got - want);
    printf("  %-40s got %.15g want %.15g |err| %.3g (bound %.3g)\n", what, got, want, e, tol);
    assert_true(e <= tol);
}

static bool inside_box(const vx_ray_setup *rs, const double p[3])
{
    for (int a = 0; a < 3; a++)
        if (!(p[a] >= rs->box_lo[a] && p[a] <= rs->box_hi[a]))
            return false;
    return true;
}

/* Check every property the header promises for the ray of one pixel; returns
** the number of samples. */
static long check_ray(const vx_ray_setup *rs, int px, int py, double *max_win_err)
{
    vx_ray r;
    vx_ray_for_pixel(rs, px, py, &r);
    double len = vx_len3(r.dir);
    assert_true(fabs(len - 1.0) < 1e-12);
    if (r.k1 < r.k0)
        return 0;
    assert_true(r.k0 >= 0);
    double p[3], z, zprev = -INFINITY;
    /* the first and last samples are inside, their outer neighbours are not */
    vx_ray_sample(rs, &r, r.k0, p, &z);
    assert_true(inside_box(rs, p));
    if (r.k0 > 0) {
        vx_ray_sample(rs, &r, r.k0 - 1, p, &z);
        assert_false(inside_box(rs, p));
    }
    vx_ray_sample(rs, &r, r.k1, p, &z);
    assert_true(inside_box(rs, p));
    vx_ray_sample(rs, &r, r.k1 + 1, p, &z);
    double far[4];
    {
        /* beyond k1: outside the box, or past the far point */
        bool out = !inside_box(rs, p);
        double ndc[4] = { 2.0 * (px + 0.5 - rs->vp[0]) / rs->vp[2] - 1.0,
                          2.0 * (py + 0.5 - rs->vp[1]) / rs->vp[3] - 1.0, 1.0, 1.0 };
        vx_mat_apply(rs->inv_mvp, ndc, far);
        double f3[3] = { far[0] / far[3] - r.a[0], far[1] / far[3] - r.a[1], far[2] / far[3] - r.a[2] };
        bool past = (double)(r.k1 + 1) * rs->d > vx_len3(f3);
        assert_true(out || past);
    }
    /* every sample in between is inside, projects onto the pixel centre, and
    ** its depth rises front to back */
    for (long k = r.k0; k <= r.k1; k++) {
        vx_ray_sample(rs, &r, k, p, &z);
        assert_true(inside_box(rs, p));
        assert_true(z > zprev);
        assert_true(z >= fmin(rs->dr[0], rs->dr[1]) - 1e-12 && z <= fmax(rs->dr[0], rs->dr[1]) + 1e-12);
        zprev = z;
        double obj[4] = { p[0], p[1], p[2], 1 }, clip[4];
        vx_mat_apply(rs->mvp, obj, clip);
        double wx = rs->vp[0] + (clip[0] / clip[3] + 1) * 0.5 * rs->vp[2];
        double wy = rs->vp[1] + (clip[1] / clip[3] + 1) * 0.5 * rs->vp[3];
        *max_win_err = fmax(*max_win_err, fmax(fabs(wx - (px + 0.5)), fabs(wy - (py + 0.5))));
    }
    return r.k1 - r.k0 + 1;
}

static void volume_state(int n0, int n1, int n2)
{
    vxVolumeFormat(VX_INTENSITY8);
    vxVolumeSize(n0, n1, n2);
}

/* Axis-aligned exact orthographic view: samples land exactly on both faces. */
static void test_ortho_faces(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(32, 32, NULL);
    volume_state(20, 20, 17);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-8, 24, -8, 24, -128, 128);        /* near plane at eye z = +128 */
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vx_ray_setup rs;
    vx_rays_init(&rs, vx_context_state(c));
    assert_true(rs.ok);
    vx_ray r;
    vx_ray_for_pixel(&rs, 16, 16, &r);
    /* A.z = 128, D = (0,0,-1): z = 16 at k = 112 and z = 0 at k = 128, both included */
    printf("  ortho, pixel (16,16): a = (%g, %g, %g), k %ld..%ld (want 112..128)\n",
           r.a[0], r.a[1], r.a[2], r.k0, r.k1);
    assert_true(r.dir[0] == 0 && r.dir[1] == 0 && r.dir[2] == -1);
    assert_int_equal(r.k0, 112);
    assert_int_equal(r.k1, 128);
    double p[3], z;
    vx_ray_sample(&rs, &r, 112, p, &z);
    assert_true(p[2] == 16.0);
    check_close_print("depth of z = 16: (1 - 16/128)/2", z, 0.5 - 16.0 / 256.0, 1e-15);
    vx_ray_sample(&rs, &r, 0, p, &z);
    check_close_print("depth of the near point", z, 0.0, 1e-15);
    /* pixel x maps to object x = px - 7.5: pixel 27 is x = 19.5 > 19, a miss;
    ** pixel (16,5) is y = -2.5, a miss; pixel 26 is x = 18.5, a hit */
    vx_ray_for_pixel(&rs, 16, 5, &r);
    assert_true(r.k1 < r.k0);
    vx_ray_for_pixel(&rs, 27, 16, &r);
    assert_true(r.k1 < r.k0);
    vx_ray_for_pixel(&rs, 26, 16, &r);
    assert_int_equal(r.k1 - r.k0, 16);
    /* sample distance 0.3: k*0.3 must reach [112, 128]; k0 = ceil(112/0.3) = 374 */
    vxSampleDistance(0.3);
    vx_rays_init(&rs, vx_context_state(c));
    vx_ray_for_pixel(&rs, 16, 16, &r);
    printf("  d = 0.3: k %ld..%ld (want 374..426)\n", r.k0, r.k1);
    assert_int_equal(r.k0, 374);
    assert_int_equal(r.k1, 426);
    /* reversed depth range: depths fall along the ray */
    vxDepthRange(1, 0);
    vxSampleDistance(1);
    vx_rays_init(&rs, vx_context_state(c));
    vx_ray_for_pixel(&rs, 16, 16, &r);
    double z0, z1;
    vx_ray_sample(&rs, &r, r.k0, p, &z0);
    vx_ray_sample(&rs, &r, r.k1, p, &z1);
    assert_true(z0 > z1);
    ctx_free(c);
}

/* Many oblique rays, perspective and orthographic: the exact k range promise. */
static void test_oblique_ranges(void **st)
{
    (void)st;
    for (int proj = 0; proj < 2; proj++) {
        VXcontext *c = ctx_new(40, 30, NULL);
        volume_state(23, 17, 11);
        vxVolumeSpacing(1.0, 1.5, 2.25);
        vxMatrixMode(VX_PROJECTION);
        if (proj)
            vxFrustum(-0.5, 0.5, -0.4, 0.4, 1.0, 150.0);
        else
            vxOrtho(-20, 20, -15, 15, -60, 60);
        vxMatrixMode(VX_MODELVIEW);
        vxTranslated(0, 0, proj ? -60 : 0);
        vxRotated(37, 0.3, 1, 0.1);
        vxTranslated(-11.5, -12, -12);
        vxViewport(2, -3, 36, 31);
        vxSampleDistance(0.37);
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        vx_ray_setup rs;
        vx_rays_init(&rs, vx_context_state(c));
        assert_true(rs.ok);
        long hits = 0, samples = 0;
        double werr = 0;
        for (int y = 0; y < 30; y++)
            for (int x = 0; x < 40; x++) {
                long n = check_ray(&rs, x, y, &werr);
                hits += n > 0;
                samples += n;
            }
        printf("  %s: %ld of 1200 rays hit, %ld samples; all first/last samples inside, neighbours"
               " outside; window position error %.3g px (bound 1e-9)\n",
               proj ? "perspective" : "orthographic", hits, samples, werr);
        assert_true(hits > 200 && hits < 1200);
        assert_true(werr < 1e-9);
        ctx_free(c);
    }
}

/* A one-voxel-thick volume spans the voxel's cell x in [-1/2, 1/2] (docs/pipeline.md):
** at d = 1 every ray crossing it takes the one sample x = 0, at d = 1/4 the five
** samples -1/2 .. 1/2 (both faces, exact). */
static void test_thin_volume(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(16, 16, NULL);
    volume_state(1, 8, 8);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-8, 8, -4, 12, -64, 64);
    vxMatrixMode(VX_MODELVIEW);
    /* look along +x with an exact permutation: eye = (z, y, -x) */
    const double m[16] = { 0, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1 };
    vxLoadMatrixd(m);
    vx_ray_setup rs;
    vx_rays_init(&rs, vx_context_state(c));
    assert_true(rs.ok);
    assert_true(rs.box_lo[0] == -0.5 && rs.box_hi[0] == 0.5);
    assert_true(rs.box_lo[1] == 0.0 && rs.box_hi[1] == 7.0);
    long total = 0;
    double werr = 0;
    for (int y = 0; y < 16; y++)
        for (int x = 0; x < 16; x++)
            total += check_ray(&rs, x, y, &werr);
    /* pixel centres give z = px - 7.5 and y = py - 3.5: 7 x 7 inside, one sample each */
    printf("  1x8x8 volume seen face-on along x, d = 1: %ld samples, each on x = 0 (want 49)\n", total);
    assert_int_equal(total, 49);
    vxSampleDistance(0.25);
    vx_rays_init(&rs, vx_context_state(c));
    total = 0;
    for (int y = 0; y < 16; y++)
        for (int x = 0; x < 16; x++)
            total += check_ray(&rs, x, y, &werr);
    printf("  the same at d = 1/4: %ld samples, x = -1/2 .. 1/2 (want 245)\n", total);
    assert_int_equal(total, 245);
    /* oblique: every ray's range obeys the header's promises on the cell box */
    vxRotated(20, 0, 1, 0.3);
    vx_rays_init(&rs, vx_context_state(c));
    long hit = 0;
    total = 0;
    for (int y = 0; y < 16; y++)
        for (int x = 0; x < 16; x++) {
            long n = check_ray(&rs, x, y, &werr);
            hit += n > 0;
            total += n;
        }
    printf("  oblique: %ld rays hit, %ld samples, window error %.3g px\n", hit, total, werr);
    assert_true(hit > 20);
    ctx_free(c);
}

static void test_degenerate_setups(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(8, 8, NULL);
    vx_ray_setup rs;
    vx_rays_init(&rs, vx_context_state(c));
    assert_false(rs.ok);                         /* no volume */
    vx_ray r;
    vx_ray_for_pixel(&rs, 1, 1, &r);
    assert_true(r.k1 < r.k0);
    volume_state(4, 4, 4);
    vx_rays_init(&rs, vx_context_state(c));
    assert_true(rs.ok);
    /* a singular modelview */
    vx_state s = *vx_context_state(c);
    memset(s.modelview, 0, sizeof s.modelview);
    vx_rays_init(&rs, &s);
    assert_false(rs.ok);
    /* zero-size viewport, bad sample distance */
    s = *vx_context_state(c);
    s.viewport[2] = 0;
    vx_rays_init(&rs, &s);
    assert_false(rs.ok);
    s = *vx_context_state(c);
    s.sample_distance = 0;
    vx_rays_init(&rs, &s);
    assert_false(rs.ok);
    /* a projection whose far point goes to infinity (w = 0): a miss, not a NaN */
    s = *vx_context_state(c);
    vx_mat_identity(s.projection);
    s.projection[11] = -1;                      /* w = -z */
    s.projection[15] = 0;
    s.projection[14] = 1;
    vx_rays_init(&rs, &s);
    for (int y = 0; y < 8; y++)
        for (int x = 0; x < 8; x++) {
            vx_ray_for_pixel(&rs, x, y, &r);
            if (r.k1 >= r.k0)
                for (int a = 0; a < 3; a++)
                    assert_true(isfinite(r.a[a]) && isfinite(r.dir[a]));
        }
    /* more than 2^40 samples on a ray: treated as a miss rather than run for ever */
    s = *vx_context_state(c);
    s.sample_distance = 1e-12;
    vx_rays_init(&rs, &s);
    assert_true(rs.ok);
    vx_ray_for_pixel(&rs, 1, 1, &r);
    assert_true(r.k1 < r.k0);
    /* a sample distance longer than the ray: at most the k = 0 sample */
    s = *vx_context_state(c);
    s.sample_distance = 1e6;
    vx_rays_init(&rs, &s);
    vx_ray_for_pixel(&rs, 1, 1, &r);
    assert_true(r.k1 < r.k0 || (r.k0 == 0 && r.k1 == 0));
    ctx_free(c);
}

/* Samples do not depend on the block size: images at block 8, 16, 32 are identical. */
static void test_block_size_independence(void **st)
{
    (void)st;
    enum { W = 40, NX = 37, NY = 29, NZ = 23 };
    uint16_t *vol = malloc(NX * NY * NZ * sizeof *vol);
    for (int k = 0; k < NZ; k++)
        for (int j = 0; j < NY; j++)
            for (int i = 0; i < NX; i++) {
                double x = i / (double)NX - 0.5, y = j / (double)NY - 0.5, z = k / (double)NZ - 0.5;
                double f = 0.5 + 0.5 * sin(9 * x) * cos(7 * y + 3 * z) - 1.5 * (x * x + y * y + z * z);
                vol[i + NX * (j + NY * k)] = (uint16_t)(fmin(1, fmax(0, f)) * 65535);
            }
    const char *names[3] = { "reference.block=8", "reference.block=16", "reference.block=32" };
    int edges[3] = { 8, 16, 32 };
    double *first = NULL;
    for (int m = 0; m < 3; m++) {
        const char *set[2] = { names[m], NULL };
        VXcontext *c = ctx_new(W, W, set);
        VXint B = 0;
        vxGetIntegerv(VX_BLOCK_SIZE, &B);
        assert_int_equal(B, edges[m]);
        vxVolumeFormat(VX_INTENSITY16);
        vxVolumeSize(NX, NY, NZ);
        vxVolumeSpacing(1, 1.2, 1.4);
        vxMatrixMode(VX_PROJECTION);
        vxFrustum(-0.5, 0.5, -0.5, 0.5, 2, 300);
        vxMatrixMode(VX_MODELVIEW);
        vxTranslated(0, 0, -90);
        vxRotated(40, 1, 1, 0);
        vxTranslated(-18, -17, -16);
        vxEnable(VX_LIGHTING);
        vxEnable(VX_LIGHT0);
        vxEnable(VX_BLEND);
        vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
        vxSampleDistance(0.6);
        VXUblocks b;
        assert_int_equal(vxuBuildBlocks(VX_INTENSITY16, NX, NY, NZ, vol, NULL, B, &b), VX_NO_ERROR);
        vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        vxref_fb *fb = vxref_backend_fb(vx_context_backend(c));
        assert_non_null(fb);
        double sum = 0;
        for (int i = 0; i < W * W; i++)
            sum += fb->rgba[4 * i + 3];
        if (m == 0) {
            first = malloc(sizeof(double) * 4 * W * W);
            memcpy(first, fb->rgba, sizeof(double) * 4 * W * W);
            assert_true(sum > 20);
        }
        bool same = memcmp(first, fb->rgba, sizeof(double) * 4 * W * W) == 0;
        printf("  block %2d: %4d blocks, alpha sum %.9g, bit-identical to block 8: %s\n",
               B, b.count, sum, same ? "yes" : "NO");
        assert_true(same);
        vxuFreeBlocks(&b);
        ctx_free(c);
    }
    free(first);
    free(vol);
}


/* The row-at-a-time setup the counting path uses gives, byte for byte, the rays of
** vx_ray_for_pixel: random ortho and perspective views, right angles (rays parallel
** to faces), odd spacings and sample distances, rows running past the viewport;
** then views made to take each of its paths (crossings proven from their
** estimates, checked by evaluation, redone by vx_ray_for_pixel, no vector lanes). */
static unsigned long long row_rng = 88172645463325252ull;
static double row_urand(void) { row_rng ^= row_rng << 13; row_rng ^= row_rng >> 7; row_rng ^= row_rng << 17; return (row_rng >> 11) * (1.0 / 9007199254740992.0); }

static void row_rot(double *m, double ang, int axis)
{
    double r[16]; vx_mat_identity(r);
    double c = cos(ang), s = sin(ang);
    int i = (axis + 1) % 3, j = (axis + 2) % 3;
    r[i * 4 + i] = c; r[j * 4 + j] = c; r[i * 4 + j] = s; r[j * 4 + i] = -s;
    double t[16]; vx_mat_mul(t, m, r); memcpy(m, t, sizeof t);
}

typedef struct row_tally {
    long total, hits, bad;
    vx_rays_stats st;
} row_tally;

/* Every row of the viewport and a margin around it, each started at a random
** column, set up by vx_rays_for_row and compared with vx_ray_for_pixel; vec4
** false forces the scalar path. */
static void rows_check(const vx_state *s, bool vec4, const char *what, row_tally *t)
{
    vx_ray_setup *rs = malloc(sizeof *rs);
    assert_non_null(rs);
    vx_rays_init(rs, s);
    if (!vec4)
        rs->vec4 = false;
    int W = s->viewport[2], H = s->viewport[3];
    vx_ray *row = malloc(sizeof *row * (size_t)(W + 20));
    assert_non_null(row);
    for (int y = s->viewport[1] - 2; y < s->viewport[1] + H + 2; y++) {
        int x0 = s->viewport[0] - 3 + (int)(row_urand() * 3), n = W + 6 - (int)(row_urand() * 3);
        vx_rays_for_row_stats(rs, x0, n, y, row, &t->st);
        for (int i = 0; i < n; i++) {
            vx_ray r;
            vx_ray_for_pixel(rs, x0 + i, y, &r);
            t->total++;
            t->hits += r.k1 >= r.k0;
            if (memcmp(&r, &row[i], sizeof r)) {
                if (t->bad < 5)
                    printf("MISMATCH %s px %d py %d: k %ld..%ld vs %ld..%ld\n", what, x0 + i, y, r.k0, r.k1,
                           row[i].k0, row[i].k1);
                t->bad++;
            }
        }
    }
    free(row);
    free(rs);
}

/* A W x H viewport onto an n^3 volume with spacing sp, identity matrices. */
static vx_state row_state(int n, double sp, int W, int H)
{
    vx_state s;
    memset(&s, 0, sizeof s);
    s.nx = s.ny = s.nz = n;
    s.spacing[0] = s.spacing[1] = s.spacing[2] = sp;
    s.sample_distance = 1.0;
    s.width = W;
    s.height = H;
    s.viewport[2] = W;
    s.viewport[3] = H;
    s.depth_range[1] = 1;
    vx_mat_identity(s.modelview);
    vx_mat_identity(s.projection);
    return s;
}

static void print_tally(const char *what, const row_tally *t)
{
    printf("  %-44s %7ld rays, %6ld hit: %7ld proven, %6ld evaluated, %6ld redone, %6ld scalar; %ld differ\n",
           what, t->total, t->hits, t->st.proven, t->st.evaluated, t->st.redone, t->st.scalar, t->bad);
}

static void test_rows_equal_pixels(void **state)
{
    (void)state;
    row_tally all = { 0 };
    for (int tr = 0; tr < 150; tr++) {
        vx_state s; memset(&s, 0, sizeof s);
        s.nx = 1 + (int)(row_urand() * 300); s.ny = 1 + (int)(row_urand() * 300); s.nz = 1 + (int)(row_urand() * 300);
        int kind = tr % 4;
        for (int c = 0; c < 3; c++) s.spacing[c] = kind == 0 ? 1.0 : kind == 1 ? 0.5 + row_urand() * 2 : 1 << (int)(row_urand() * 3);
        s.sample_distance = kind == 3 ? 1.0 : 0.2 + row_urand() * 2;
        int W = 16 + (int)(row_urand() * 200), H = 16 + (int)(row_urand() * 200);
        s.viewport[0] = (int)(row_urand() * 10) - 5; s.viewport[1] = (int)(row_urand() * 10) - 5; s.viewport[2] = W; s.viewport[3] = H;
        s.width = tr % 5 ? W + 10 : 0;     /* with and without the column table */
        s.depth_range[0] = 0; s.depth_range[1] = 1;
        vx_mat_identity(s.modelview);
        int snap = (tr / 4) % 3;   /* 0 random angles, 1 right angles, 2 mixed */
        for (int q = 0; q < 3; q++) {
            double ang = snap == 1 ? (int)(row_urand() * 4) * 3.14159265358979323846 / 2 : snap == 2 && q ? 0 : row_urand() * 6.28;
            row_rot(s.modelview, ang, (int)(row_urand() * 3));
        }
        double tmat[16]; vx_mat_identity(tmat);
        tmat[12] = -s.nx * s.spacing[0] / 2 + (row_urand() - 0.5) * 40;
        tmat[13] = -s.ny * s.spacing[1] / 2 + (row_urand() - 0.5) * 40;
        tmat[14] = -s.nz * s.spacing[2] / 2 + (row_urand() - 0.5) * 40;
        double t2[16]; vx_mat_mul(t2, s.modelview, tmat); memcpy(s.modelview, t2, sizeof t2);
        vx_mat_identity(s.projection);
        double R = 300 * (0.5 + row_urand());
        if (tr % 3 == 2) {   /* perspective: frustum */
            double n = 100 + row_urand() * 500, f = n + 1000, l = -R * n / 700, r = R * n / 700;
            double *p = s.projection; memset(p, 0, 16 * sizeof *p);
            p[0] = 2 * n / (r - l); p[5] = 2 * n / (r - l); p[10] = -(f + n) / (f - n); p[11] = -1; p[14] = -2 * f * n / (f - n);
            double mv2[16]; vx_mat_identity(mv2); mv2[14] = -(n + 500 + row_urand() * 200);
            vx_mat_mul(t2, mv2, s.modelview); memcpy(s.modelview, t2, sizeof t2);
        } else {
            double *p = s.projection; p[0] = 1 / R; p[5] = 1 / R; p[10] = -1 / 600.0;
        }
        rows_check(&s, true, "random view", &all);
    }
    print_tally("150 random views", &all);
    assert_int_equal(all.bad, 0);
    assert_true(all.hits > 1000);

    /* views made for one path each: the lanes of {proven, evaluated, redone,
    ** scalar} must be > 0 where want is 1; exact: the count must be 0 where want is 0 */
    enum { RC_BENCH, RC_BENCH_PERSP, RC_AXIS, RC_AXIS_PERM, RC_AXIS_D01, RC_AXIS_PERSP, RC_RIGHT, RC_TILT,
           RC_TINY, RC_HUGE, RC_SP_SMALL, RC_SP_BIG, RC_D_BIG, RC_D_SMALL, RC_ENDS, RC_SCALAR };
    typedef struct row_case { int id; const char *what; int want[4]; bool exact; } row_case;
    static const row_case cases[] = {
        { RC_BENCH, "bench_frames view (ortho, rotated)", { 1, 0, 0, 0 }, false },
        { RC_BENCH_PERSP, "its perspective", { 1, 0, 0, 0 }, false },
        { RC_AXIS, "axis-aligned ortho: whole-k crossings", { 0, 1, 0, 0 }, true },
        { RC_AXIS_PERM, "axis-aligned, flipped and permuted", { 0, 1, 0, 0 }, true },
        { RC_AXIS_D01, "axis-aligned ortho, d = 0.1 (k d inexact)", { 0, 1, 0, 0 }, false },
        { RC_AXIS_PERSP, "axis-aligned perspective", { 1, 0, 0, 0 }, false },
        { RC_RIGHT, "right angles via rotations (|dir| ~ 1e-16)", { 1, 0, 0, 0 }, false },
        { RC_TILT, "1e-20 rad off an axis (guard: |dir| < 2^-60)", { 0, 0, 1, 0 }, false },
        { RC_TINY, "tiny world, 2^-110 (guard: d < 2^-100)", { 0, 0, 1, 0 }, true },
        { RC_HUGE, "huge world, 2^105 (guard: d > 2^100)", { 0, 0, 1, 0 }, true },
        { RC_SP_SMALL, "spacing 1e-3, d 1e-3", { 1, 0, 0, 0 }, false },
        { RC_SP_BIG, "spacing 1e3, d 1e3", { 1, 0, 0, 0 }, false },
        { RC_D_BIG, "d 500 (at most a few samples)", { 1, 0, 0, 0 }, false },
        { RC_D_SMALL, "d 2^-10 on a unit-spaced volume (long rays)", { 1, 0, 0, 0 }, false },
        { RC_ENDS, "near and far planes inside: rays end inside", { 1, 0, 0, 0 }, true },
        { RC_SCALAR, "scalar path (no vector lanes)", { 0, 0, 0, 1 }, true },
    };
    row_tally sum = { 0 };
    int missing = 0;
    for (int k = 0; k < (int)(sizeof cases / sizeof cases[0]); k++) {
        vx_state s = row_state(64, 1.0, 96, 72);
        double *p = s.projection, *mv = s.modelview;
        int id = cases[k].id;
        switch (id) {
        case RC_BENCH: case RC_BENCH_PERSP: case RC_SCALAR:
            if (id == RC_BENCH_PERSP) {
                vx_mat_frustum(p, -30, 30, -30, 30, 100, 700);
                vx_mat_translate(mv, 0, 0, -400);
            } else {
                vx_mat_ortho(p, -60, 60, -45, 45, -200, 200);
            }
            vx_mat_rotate(mv, -70, 1, 0, 0);
            vx_mat_rotate(mv, 15, 0, 0, 1);
            vx_mat_translate(mv, -31.5, -31.5, -31.5);
            break;
        case RC_AXIS: case RC_AXIS_D01:     /* pixel centres at x.5, faces crossed at whole k */
            vx_mat_ortho(p, -16, 80, -4, 68, -100, 100);
            vx_mat_translate(mv, 0.5, 0.5, 0);
            if (id == RC_AXIS_D01)
                s.sample_distance = 0.1;
            break;
        case RC_AXIS_PERM: {        /* eye = (-z, -y, x) + 32: looks along +x */
            const double m[16] = { 0, 0, 1, 0, 0, -1, 0, 0, -1, 0, 0, 0, 32, 32, 32, 1 };
            memcpy(mv, m, sizeof m);
            vx_mat_ortho(p, -48, 48, -36, 36, -100, 100);
            break;
        }
        case RC_AXIS_PERSP:
            vx_mat_frustum(p, -8, 8, -6, 6, 50, 500);
            vx_mat_translate(mv, -32, -32, -150);
            break;
        case RC_RIGHT:
            vx_mat_ortho(p, -48, 48, -36, 36, -100, 100);
            vx_mat_rotate(mv, 90, 0, 1, 0);
            vx_mat_rotate(mv, 90, 1, 0, 0);
            vx_mat_translate(mv, -31.7, -31.2, -31.9);
            break;
        case RC_TILT:               /* rows at |y| < 1e-4 keep dv_y ~ 2e-18 nonzero */
            vx_mat_ortho(p, -48, 48, -1e-4, 1e-4, -100, 100);
            vx_mat_rotate(mv, 1e-18, 1, 0, 0);
            vx_mat_translate(mv, -31.7, 0, -31.9);
            break;
        case RC_TINY: case RC_HUGE: {       /* the whole scene scaled: d, spacing, extents */
            double f = id == RC_TINY ? 0x1p-110 : 0x1p105;
            s.spacing[0] = s.spacing[1] = s.spacing[2] = f;
            s.sample_distance = f;
            vx_mat_ortho(p, -48 * f, 48 * f, -36 * f, 36 * f, -100 * f, 100 * f);
            vx_mat_rotate(mv, 30, 1, 1, 0);
            vx_mat_translate(mv, -31.7 * f, -31.2 * f, -31.9 * f);
            break;
        }
        default: {
            double sp = id == RC_SP_SMALL ? 1e-3 : id == RC_SP_BIG ? 1e3 : 1.0;
            s.spacing[0] = s.spacing[1] = s.spacing[2] = sp;
            s.sample_distance = id == RC_D_BIG ? 500 : id == RC_D_SMALL ? 0x1p-10 : sp;
            if (id == RC_D_BIG || id == RC_ENDS)    /* the near point inside the volume, maybe the far */
                vx_mat_ortho(p, -48, 48, -36, 36, -20, id == RC_ENDS ? 15 : 100);
            else
                vx_mat_ortho(p, -48 * sp, 48 * sp, -36 * sp, 36 * sp, -100 * sp, 100 * sp);
            vx_mat_rotate(mv, 30, 1, 1, 0);
            vx_mat_translate(mv, -31.7 * sp, -31.2 * sp, -31.9 * sp);
            break;
        }
        }
        row_tally t = { 0 };
        rows_check(&s, id != RC_SCALAR, cases[k].what, &t);
        print_tally(cases[k].what, &t);
        assert_int_equal(t.bad, 0);
        assert_int_equal(t.st.vector + t.st.scalar, t.total);
        assert_int_equal(t.st.proven + t.st.evaluated + t.st.redone, t.st.vector);
        long got[4] = { t.st.proven, t.st.evaluated, t.st.redone, t.st.scalar };
        vx_ray_setup *rs = malloc(sizeof *rs);
        assert_non_null(rs);
        vx_rays_init(rs, &s);
        bool vector = rs->vec4;         /* false: no AVX2 here, every lane is scalar */
        free(rs);
        for (int w = 0; w < 4; w++) {
            bool want = vector ? cases[k].want[w] : w == 3;
            if ((want && got[w] == 0) || (!want && cases[k].exact && got[w] != 0)) {
                printf("  ^ path %d: %ld lanes, want %s\n", w, got[w], want ? "some" : "none");
                missing++;
            }
        }
        sum.total += t.total;
        sum.st.proven += t.st.proven;
        sum.st.evaluated += t.st.evaluated;
        sum.st.redone += t.st.redone;
        sum.st.scalar += t.st.scalar;
    }
    assert_int_equal(missing, 0);
    /* off-axis rays with exact crossings: 3-4-5 rotations (entries 0.6, 0.8) and
    ** half-integer offsets land samples exactly on faces, so estimates fall on
    ** or just beside whole k and the evaluation has to move m by -1, 0 or +1 */
    row_tally tri = { 0 };
    for (int it = 0; it < 400; it++) {
        vx_state s = row_state(8 + (int)(row_urand() * 60), 0.25 * (1 + (int)(row_urand() * 4)), 8, 8);
        static const double dd[] = { 0.1, 0.2, 0.3, 0.7, 0.9, 1.1, 0.35, 0.15 };
        s.sample_distance = dd[(int)(row_urand() * 8)];
        vx_mat_ortho(s.projection, -4, 4, -4, 4, -100, 100);
        double c = 0.8, sn = 0.6;
        if (row_urand() < 0.5) { c = 0.6; sn = 0.8; }
        if (row_urand() < 0.5) sn = -sn;
        double m[16] = { c, 0, sn, 0, 0, 1, 0, 0, -sn, 0, c, 0, 0, 0, 0, 1 };
        memcpy(s.modelview, m, sizeof m);
        vx_mat_translate(s.modelview, (int)(row_urand() * 40) * 0.5, (int)(row_urand() * 40) * 0.5,
                         (int)(row_urand() * 40) * 0.5);
        rows_check(&s, true, "3-4-5 view", &tri);
    }
    print_tally("400 3-4-5 views, whole-k crossings off axis", &tri);
    assert_int_equal(tri.bad, 0);
    if (tri.st.vector)
        assert_true(tri.st.evaluated > 0);
    sum.total += tri.total;
    sum.st.proven += tri.st.proven;
    sum.st.evaluated += tri.st.evaluated;
    sum.st.redone += tri.st.redone;
    sum.st.scalar += tri.st.scalar;
    printf("  all: %ld rays; lanes %.2f%% proven, %.2f%% evaluated, %.2f%% redone, %.2f%% scalar\n",
           all.total + sum.total,
           100.0 * (all.st.proven + sum.st.proven) / (all.total + sum.total),
           100.0 * (all.st.evaluated + sum.st.evaluated) / (all.total + sum.total),
           100.0 * (all.st.redone + sum.st.redone) / (all.total + sum.total),
           100.0 * (all.st.scalar + sum.st.scalar) / (all.total + sum.total));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ortho_faces),
        cmocka_unit_test(test_oblique_ranges),
        cmocka_unit_test(test_thin_volume),
        cmocka_unit_test(test_degenerate_setups),
        cmocka_unit_test(test_block_size_independence),
        cmocka_unit_test(test_rows_equal_pixels),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
