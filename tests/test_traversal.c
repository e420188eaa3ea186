/*
** tests/test_traversal.c -- driver/vis48xp/traversal.c: every block exactly once, a valid
** front-to-back order along every ray (orthographic and perspective, many
** views), the reversed order for back-to-front, the slowest-axis policies and
** the error paths.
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
#include "api/vx_blocks.h"
#include "api/vx_math.h"
#include "api/vx_rays.h"
#include "driver/vis48xp/traversal.h"

/* A reference context gives a fully defaulted state; the views are set through the API. */
static VXcontext *ctx_new(int w, int h)
{
    VXcontext *c = vxCreateContext(NULL, w, h, NULL);
    assert_non_null(c);
    vxMakeCurrent(c);
    return c;
}

static void ctx_free(VXcontext *c)
{
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

static vx_state state_for(int nx, int ny, int nz, int B)
{
    vx_state s = *vx_context_state(vxGetCurrentContext());
    s.nx = nx;
    s.ny = ny;
    s.nz = nz;
    s.block = B;
    return s;
}

/* An orbit view of an n^3-ish volume: rotate about (ax,ay,az) around its centre. */
static void set_view(const vx_state *v, double deg, double ax, double ay, double az, bool persp)
{
    double cx = 0.5 * (v->nx - 1), cy = 0.5 * (v->ny - 1), cz = 0.5 * (v->nz - 1);
    double r = sqrt(cx * cx + cy * cy + cz * cz) + 1;
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    if (persp)
        vxFrustum(-0.5, 0.5, -0.5, 0.5, 1, 10 * r);
    else
        vxOrtho(-r, r, -r, r, -4 * r, 4 * r);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    if (persp)
        vxTranslated(0, 0, -2.5 * r);
    vxRotated(deg, ax, ay, az);
    vxTranslated(-cx, -cy, -cz);
}

static int *positions(const int *order, int n)
{
    int *pos = malloc(sizeof *pos * (size_t)n);
    assert_non_null(pos);
    for (int i = 0; i < n; i++)
        pos[i] = -1;
    for (int i = 0; i < n; i++) {
        assert_true(order[i] >= 0 && order[i] < n);
        assert_int_equal(pos[order[i]], -1);        /* each block once */
        pos[order[i]] = i;
    }
    return pos;
}

/* Walk the rays of a grid of pixels; the blocks each ray enters must appear in
** increasing traversal position (decreasing for back to front). Returns the
** number of block-to-block steps checked. */
static long check_rays(const vx_state *s, const vx_block_geom *g, const int *pos, bool reversed)
{
    vx_ray_setup rs;
    vx_rays_init(&rs, s);
    assert_true(rs.ok);
    long steps = 0;
    for (int py = 0; py < s->height; py += 3)
        for (int px = 0; px < s->width; px += 3) {
            vx_ray r;
            vx_ray_for_pixel(&rs, px, py, &r);
            int last = -1;
            for (long k = r.k0; k <= r.k1; k++) {
                double p[3], z;
                vx_ray_sample(&rs, &r, k, p, &z);
                int i = (int)floor(p[0] / s->spacing[0] + 0.5);
                int j = (int)floor(p[1] / s->spacing[1] + 0.5);
                int l = (int)floor(p[2] / s->spacing[2] + 0.5);
                int b = vx_block_of_voxel(g, i, j, l);
                if (b < 0 || b == last)
                    continue;
                if (last >= 0) {
                    if (reversed)
                        assert_true(pos[b] < pos[last]);
                    else
                        assert_true(pos[b] > pos[last]);
                    steps++;
                }
                last = b;
            }
        }
    return steps;
}

static void check_view(int nx, int ny, int nz, int B, double deg, double ax, double ay, double az,
                       bool persp, drv_trav_policy pol, VXenum ordering, long *steps)
{
    vx_state s0 = state_for(nx, ny, nz, B);
    set_view(&s0, deg, ax, ay, az, persp);
    vx_state s = state_for(nx, ny, nz, B);
    s.ordering = ordering;
    s.sample_distance = 0.5;
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, nx, ny, nz, B));
    int *order = malloc(sizeof *order * (size_t)g.count);
    assert_non_null(order);
    drv_traversal_info info;
    char err[128];
    assert_true(drv_traversal_order(&s, &g, pol, 512, 32, order, &info, err, sizeof err));
    assert_int_equal(info.perspective, persp);
    assert_int_equal(info.reversed, ordering == VX_BACK_TO_FRONT);
    int *pos = positions(order, g.count);
    *steps += check_rays(&s, &g, pos, ordering == VX_BACK_TO_FRONT);
    free(pos);
    free(order);
}

static void test_valid_order_many_views(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(48, 48);
    long steps = 0;
    static const double axes[][3] = {
        { 0, 1, 0 }, { 1, 0, 0 }, { 0, 0, 1 }, { 1, 1, 0 }, { 1, 2, 3 }, { -2, 1, 0.5 },
    };
    static const double degs[] = { 0, 30, 90, 135, 200, 290 };
    for (size_t a = 0; a < sizeof axes / sizeof axes[0]; a++)
        for (size_t d = 0; d < sizeof degs / sizeof degs[0]; d++)
            for (int persp = 0; persp < 2; persp++)
                for (int pol = 0; pol < 3; pol++)
                    check_view(40, 33, 27, 8, degs[d], axes[a][0], axes[a][1], axes[a][2],
                               persp != 0, (drv_trav_policy)pol,
                               (d + a) % 2 ? VX_BACK_TO_FRONT : VX_FRONT_TO_BACK, &steps);
    printf("  block-to-block steps along rays checked: %ld\n", steps);
    assert_true(steps > 10000);
    ctx_free(c);
}

static void test_eye_inside_volume(void **st)
{
    (void)st;
    /* Perspective with the eye in the middle of the volume: blocks run outward. */
    VXcontext *c = ctx_new(40, 40);
    vx_state s = state_for(64, 64, 64, 8);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxFrustum(-1, 1, -1, 1, 0.5, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxRotated(20, 1, 1, 0);
    vxTranslated(-30.5, -30.2, -33.7);
    s = state_for(64, 64, 64, 8);
    s.sample_distance = 0.5;
    s.ordering = VX_FRONT_TO_BACK;
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, 64, 64, 64, 8));
    int order[512];
    drv_traversal_info info;
    char err[128];
    assert_true(drv_traversal_order(&s, &g, DRV_TRAV_VIEW, 512, 32, order, &info, err, sizeof err));
    assert_true(info.perspective);
    /* The eye's own block comes first. */
    int eb = vx_block_of_voxel(&g, 30, 30, 34);
    assert_int_equal(order[0], eb);
    int *pos = positions(order, g.count);
    long steps = check_rays(&s, &g, pos, false);
    printf("  eye at block %d (%.2f %.2f %.2f): %ld steps checked\n", eb, info.eye_block[0],
           info.eye_block[1], info.eye_block[2], steps);
    assert_true(steps > 1000);
    free(pos);
    ctx_free(c);
}

static void test_axis_aligned_ortho(void **st)
{
    (void)st;
    /* Identity modelview, glOrtho: the viewer looks down -z, so larger z is nearer. */
    VXcontext *c = ctx_new(16, 16);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(0, 64, 0, 64, -100, 100);
    vx_state s = state_for(64, 64, 64, 16);
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, 64, 64, 64, 16));
    int order[64];
    drv_traversal_info info;
    char err[128];
    s.ordering = VX_FRONT_TO_BACK;
    assert_true(drv_traversal_order(&s, &g, DRV_TRAV_VIEW, 512, 0, order, &info, err, sizeof err));
    assert_false(info.perspective);
    assert_int_equal(info.slow, 2);
    assert_int_equal(info.step[2], -1);
    assert_int_equal(info.step[0], 1);
    /* Nearest slab first: z = 3, then x fastest ascending. */
    assert_int_equal(order[0], 0 + 4 * (0 + 4 * 3));
    assert_int_equal(order[63], 3 + 4 * (3 + 4 * 0));
    s.ordering = VX_BACK_TO_FRONT;
    int rev[64];
    assert_true(drv_traversal_order(&s, &g, DRV_TRAV_VIEW, 512, 0, rev, &info, err, sizeof err));
    for (int i = 0; i < 64; i++)
        assert_int_equal(rev[i], order[63 - i]);
    ctx_free(c);
}

static void test_policies(void **st)
{
    (void)st;
    /* The dense figure's volume: 512x512x256 in 32^3 blocks = 16x16x8 blocks, seen
    ** down z. The z slab holds 256 blocks: 3 slabs do not fit 512 slots. */
    VXcontext *c = ctx_new(16, 16);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(0, 512, 0, 512, -1000, 1000);
    vx_state s = state_for(512, 512, 256, 32);
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, 512, 512, 256, 32));
    int *order = malloc(sizeof *order * (size_t)g.count);
    drv_traversal_info info;
    char err[128];
    assert_true(drv_traversal_order(&s, &g, DRV_TRAV_VIEW, 512, 32, order, &info, err, sizeof err));
    assert_int_equal(info.slow, 2);
    printf("  view: slow axis z, working set %llu blocks (fits 512: %d)\n",
           (unsigned long long)info.working_set, info.fits);
    assert_false(info.fits);
    assert_int_equal(info.working_set, 3 * 256 + 32);
    assert_true(drv_traversal_order(&s, &g, DRV_TRAV_CACHE, 512, 32, order, &info, err, sizeof err));
    assert_true(info.slow == 0 || info.slow == 1);
    assert_true(info.fits);
    assert_true(drv_traversal_order(&s, &g, DRV_TRAV_AUTO, 512, 32, order, &info, err, sizeof err));
    printf("  auto: slow axis %d, working set %llu blocks\n", info.slow,
           (unsigned long long)info.working_set);
    assert_true(info.slow == 0 || info.slow == 1);
    assert_int_equal(info.working_set, 3 * 128 + 32);
    /* A big enough cache keeps the view's nesting. */
    assert_true(drv_traversal_order(&s, &g, DRV_TRAV_AUTO, 2048, 32, order, &info, err, sizeof err));
    assert_int_equal(info.slow, 2);
    free(order);
    /* Working set of a thin volume: fewer than 3 slabs. */
    vx_block_geom g2;
    assert_true(vx_block_geom_init(&g2, 64, 64, 32, 32));
    assert_int_equal(drv_traversal_working_set(&g2, 2, 0), 4);
    ctx_free(c);
}

static void test_errors(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(16, 16);
    vx_state s = state_for(32, 32, 32, 16);
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, 32, 32, 32, 16));
    int order[8] = { 7, 7, 7, 7, 7, 7, 7, 7 };
    char err[128] = "";
    assert_false(drv_traversal_order(&s, &g, (drv_trav_policy)9, 512, 0, order, NULL, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "policy"));
    for (int i = 0; i < 16; i++)
        s.modelview[i] = 0;         /* singular */
    assert_false(drv_traversal_order(&s, &g, DRV_TRAV_AUTO, 512, 0, order, NULL, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "singular"));
    assert_int_equal(order[0], 7);  /* untouched */
    ctx_free(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_valid_order_many_views),
        cmocka_unit_test(test_eye_inside_volume),
        cmocka_unit_test(test_axis_aligned_ortho),
        cmocka_unit_test(test_policies),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
