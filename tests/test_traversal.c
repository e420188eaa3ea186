/*
** tests/test_traversal.c -- driver/vis48xp/traversal.c: every block exactly once, a valid
** front-to-back order along every ray (orthographic and perspective, many
** views, every policy, tiled or not), the reversed order for back-to-front, the
** policies and auto's choice by estimated bytes (issue 11: the 48 MiB boundary,
** the 512 MB volume), the tiles' aprons against a brute-force count of the
** voxels the datapath reads, and the error paths.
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

/* A cache of `slots` blocks of B^3 8-bit voxels, trilinear aprons. */
static drv_traversal_cfg cfg_for(drv_trav_policy pol, int B, uint64_t slots)
{
    drv_traversal_cfg c;
    memset(&c, 0, sizeof c);
    c.policy = pol;
    c.cache_bytes = slots * (uint64_t)B * B * B;
    c.voxel_bytes = 1;
    c.apron_lo = 1;
    c.apron_hi = 2;
    return c;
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
                       bool persp, drv_trav_policy pol, uint64_t slots, VXenum ordering,
                       long *steps, int *tiled)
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
    drv_traversal_cfg cfg = cfg_for(pol, B, slots);
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
    assert_int_equal(info.perspective, persp);
    *tiled += info.ntiles > 1;
    assert_int_equal(info.reversed, ordering == VX_BACK_TO_FRONT);
    int *pos = positions(order, g.count);
    *steps += check_rays(&s, &g, pos, ordering == VX_BACK_TO_FRONT);
    free(pos);
    free(order);
    drv_traversal_info_free(&info);
}

static void test_valid_order_many_views(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(48, 48);
    long steps = 0;
    int tiled = 0;
    static const double axes[][3] = {
        { 0, 1, 0 }, { 1, 0, 0 }, { 0, 0, 1 }, { 1, 1, 0 }, { 1, 2, 3 }, { -2, 1, 0.5 },
    };
    static const double degs[] = { 0, 30, 90, 135, 200, 290 };
    for (size_t a = 0; a < sizeof axes / sizeof axes[0]; a++)
        for (size_t d = 0; d < sizeof degs / sizeof degs[0]; d++)
            for (int persp = 0; persp < 2; persp++)
                for (int pol = 0; pol < DRV_TRAV_NPOLICIES; pol++)
                    for (int small = 0; small < 2; small++)
                        check_view(40, 33, 27, 8, degs[d], axes[a][0], axes[a][1], axes[a][2],
                                   persp != 0, (drv_trav_policy)pol, small ? 48 : 512,
                                   (d + a) % 2 ? VX_BACK_TO_FRONT : VX_FRONT_TO_BACK, &steps,
                                   &tiled);
    printf("  block-to-block steps along rays checked: %ld; tiled orders among them: %d\n", steps,
           tiled);
    assert_true(steps > 10000);
    assert_true(tiled >= 72);   /* tile and auto with the 48-slot cache, at least */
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
    drv_traversal_cfg cfg = cfg_for(DRV_TRAV_VIEW, 8, 512);
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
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
    drv_traversal_cfg cfg = cfg_for(DRV_TRAV_VIEW, 16, 512);
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
    assert_false(info.perspective);
    assert_int_equal(info.slow, 2);
    assert_int_equal(info.step[2], -1);
    assert_int_equal(info.step[0], 1);
    /* Nearest slab first: z = 3, then x fastest ascending. */
    assert_int_equal(order[0], 0 + 4 * (0 + 4 * 3));
    assert_int_equal(order[63], 3 + 4 * (3 + 4 * 0));
    s.ordering = VX_BACK_TO_FRONT;
    int rev[64];
    assert_true(drv_traversal_order(&s, &g, &cfg, rev, &info, err, sizeof err));
    for (int i = 0; i < 64; i++)
        assert_int_equal(rev[i], order[63 - i]);
    ctx_free(c);
}

/* Orthographic, looking down -z, on an nx x ny x nz volume. */
static vx_state down_z(int nx, int ny, int nz, int B)
{
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(0, nx, 0, ny, -4.0 * nz, 4.0 * nz);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    return state_for(nx, ny, nz, B);
}

static void test_policies(void **st)
{
    (void)st;
    /* The dense figure's volume: 512x512x256 in 32^3 blocks = 16x16x8 blocks, seen
    ** down z. The z slab holds 256 blocks: three do not fit 512 slots, and LRU
    ** refetches; x or y slabs are 128 blocks and stream once. */
    VXcontext *c = ctx_new(16, 16);
    vx_state s = down_z(512, 512, 256, 32);
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, 512, 512, 256, 32));
    int *order = malloc(sizeof *order * (size_t)g.count);
    drv_traversal_info info;
    char err[128];
    drv_traversal_cfg cfg = cfg_for(DRV_TRAV_VIEW, 32, 512);
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
    printf("  view: slow axis %d, %llu block loads per frame estimated (of %d)\n", info.slow,
           (unsigned long long)info.fetches, g.count);
    assert_int_equal(info.slow, 2);
    assert_true(info.fetches > (uint64_t)g.count);
    cfg.policy = DRV_TRAV_CACHE;
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
    assert_true(info.slow == 0 || info.slow == 1);
    assert_int_equal(info.fetches, g.count);
    assert_int_equal(info.fetch_bytes, 64u << 20);
    cfg.policy = DRV_TRAV_AUTO;
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
    printf("  auto: %d, slow axis %d; estimated bytes view %llu, cache %llu, tile %llu\n",
           (int)info.chosen, info.slow, (unsigned long long)info.cost[DRV_TRAV_VIEW],
           (unsigned long long)info.cost[DRV_TRAV_CACHE], (unsigned long long)info.cost[DRV_TRAV_TILE]);
    assert_int_equal(info.chosen, DRV_TRAV_CACHE);
    assert_int_equal(info.ntiles, 1);
    assert_int_equal(info.slot_bytes, 32768);
    /* The boundary: 768 slots hold exactly three z slabs, which the old
    ** estimate called a fit; under LRU the view order still refetches. */
    cfg = cfg_for(DRV_TRAV_AUTO, 32, 768);
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
    printf("  768 slots: estimated bytes view %llu, cache %llu: auto %d\n",
           (unsigned long long)info.cost[DRV_TRAV_VIEW], (unsigned long long)info.cost[DRV_TRAV_CACHE],
           (int)info.chosen);
    assert_true(info.cost[DRV_TRAV_VIEW] > info.cost[DRV_TRAV_CACHE]);
    assert_int_equal(info.chosen, DRV_TRAV_CACHE);
    /* A cache holding the volume keeps the view's nesting (nothing moves either way). */
    cfg = cfg_for(DRV_TRAV_AUTO, 32, 2048);
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
    assert_int_equal(info.chosen, DRV_TRAV_VIEW);
    assert_int_equal(info.slow, 2);
    assert_int_equal(info.fetches, 0);
    free(order);
    drv_traversal_info_free(&info);

    /* The paper's 512 MB volume: 32x32x16 blocks, the thinnest slab 512 blocks. */
    s = down_z(1024, 1024, 512, 32);
    assert_true(vx_block_geom_init(&g, 1024, 1024, 512, 32));
    order = malloc(sizeof *order * (size_t)g.count);
    cfg = cfg_for(DRV_TRAV_AUTO, 32, 512);
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
    uint64_t raw = (uint64_t)g.count * 32768;
    printf("  1024x1024x512: auto %d, %d tiles of %dx%dx%d blocks, %llu slots of %llu B; estimated"
           " %.4f volumes per frame (view %.3f, cache %.3f)\n", (int)info.chosen, info.ntiles,
           info.tile_w[0], info.tile_w[1], info.tile_w[2], (unsigned long long)info.capacity,
           (unsigned long long)info.slot_bytes, (double)info.fetch_bytes / (double)raw,
           (double)info.cost[DRV_TRAV_VIEW] / (double)raw, (double)info.cost[DRV_TRAV_CACHE] / (double)raw);
    assert_int_equal(info.chosen, DRV_TRAV_TILE);
    assert_true(info.ntiles > 1);
    assert_true(info.fetches <= (uint64_t)g.count);
    assert_true(info.fetch_bytes >= raw && info.fetch_bytes <= raw + raw / 20);
    assert_true(info.cost[DRV_TRAV_CACHE] > 2 * raw);
    free(order);
    drv_traversal_info_free(&info);
    ctx_free(c);
}

/* The apron and the neighbourhood against the datapath's reads, voxel by voxel:
** the voxels [lo - 1, hi + 2) of a block (clipped) are each either in a block of
** its neighbourhood (resident with it) or in its apron, never both, and the
** apron is exactly the ones in other tiles. */
static void check_apron(int nx, int ny, int nz, int B, uint64_t slots, long *checked)
{
    VXcontext *c = ctx_new(16, 16);
    vx_state s = down_z(nx, ny, nz, B);
    vxRotated(30, 1, 2, 0);
    s = state_for(nx, ny, nz, B);
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, nx, ny, nz, B));
    int *order = malloc(sizeof *order * (size_t)g.count);
    drv_traversal_info info;
    char err[128];
    drv_traversal_cfg cfg = cfg_for(DRV_TRAV_TILE, B, slots);
    assert_true(drv_traversal_order(&s, &g, &cfg, order, &info, err, sizeof err));
    printf("  %dx%dx%d in %d^3 blocks, %llu slots: %d tiles of %dx%dx%d\n", nx, ny, nz, B,
           (unsigned long long)slots, info.ntiles, info.tile_w[0], info.tile_w[1], info.tile_w[2]);
    assert_true(info.ntiles > 1);
    uint64_t most = 0;
    for (int bi = 0; bi < g.count; bi++) {
        int lo[3], dim[3], nb[27];
        vx_block_extent(&g, bi, lo, dim);
        int k = drv_traversal_neighbours(&info, &g, bi, nb);
        uint64_t apron = 0;
        for (int z = lo[2] - 1; z < lo[2] + dim[2] + 2; z++)
            for (int y = lo[1] - 1; y < lo[1] + dim[1] + 2; y++)
                for (int x = lo[0] - 1; x < lo[0] + dim[0] + 2; x++) {
                    int v = vx_block_of_voxel(&g, x, y, z);
                    if (v < 0)
                        continue;
                    bool resident = false;
                    for (int i = 0; i < k; i++)
                        resident = resident || nb[i] == v;
                    apron += !resident;
                    (*checked)++;
                }
        assert_int_equal(drv_traversal_apron_voxels(&info, &g, bi), apron);
        uint64_t vox = (uint64_t)dim[0] * dim[1] * dim[2] + apron;
        if (vox > most)
            most = vox;
        /* Neighbours in another tile are never asked to be resident. */
        int c0[3] = { bi % g.nbx, (bi / g.nbx) % g.nby, bi / g.nbx / g.nby };
        for (int i = 0; i < k; i++) {
            int c1[3] = { nb[i] % g.nbx, (nb[i] / g.nbx) % g.nby, nb[i] / g.nbx / g.nby };
            for (int a = 0; a < 3; a++)
                if (info.tile_of[a])
                    assert_int_equal(info.tile_of[a][c0[a]], info.tile_of[a][c1[a]]);
        }
    }
    uint64_t full = (uint64_t)B * B * B;
    assert_int_equal(info.slot_bytes, most > full ? most : full);
    free(order);
    drv_traversal_info_free(&info);
    ctx_free(c);
}

static void test_apron_exact(void **st)
{
    (void)st;
    long checked = 0;
    check_apron(64, 40, 24, 8, 40, &checked);       /* 8x5x3 blocks, edge blocks partial */
    check_apron(100, 96, 90, 8, 60, &checked);
    check_apron(96, 96, 96, 8, 44, &checked);       /* tiles across two axes */
    printf("  voxels checked: %ld\n", checked);
    assert_true(checked > 1000000);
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
    drv_traversal_cfg cfg = cfg_for((drv_trav_policy)9, 16, 512);
    assert_false(drv_traversal_order(&s, &g, &cfg, order, NULL, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "policy"));
    for (int i = 0; i < 16; i++)
        s.modelview[i] = 0;         /* singular */
    cfg.policy = DRV_TRAV_AUTO;
    assert_false(drv_traversal_order(&s, &g, &cfg, order, NULL, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "singular"));
    cfg.apron_hi = 99;
    assert_false(drv_traversal_order(&s, &g, &cfg, order, NULL, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "apron"));
    assert_int_equal(order[0], 7);  /* untouched */
    ctx_free(c);
}

/* The memo: an orbit of orthographic views (about a tilted axis, so octants and
** axis orders change), every policy, with and without empty blocks, gives with a
** memo kept across the draws exactly the order and estimates of a fresh estimate;
** perspective views never use it. */
static void test_memo_same_answer(void **st)
{
    (void)st;
    VXcontext *c = ctx_new(64, 64);
    enum { NX = 96, NY = 64, NZ = 80, B = 16 };
    vx_block_geom g;
    assert_true(vx_block_geom_init(&g, NX, NY, NZ, B));
    int *o1 = malloc(sizeof *o1 * (size_t)g.count), *o2 = malloc(sizeof *o2 * (size_t)g.count);
    uint8_t *kind = malloc((size_t)g.count);
    assert_non_null(o1);
    assert_non_null(o2);
    assert_non_null(kind);
    for (int i = 0; i < g.count; i++)
        kind[i] = i % 7 == 0 ? DRV_BLOCK_NEIGHBOUR : i % 11 == 0 ? DRV_BLOCK_SKIP : DRV_BLOCK_PROCESS;
    long draws = 0, persp_draws = 0;
    uint64_t reuses = 0;
    for (int pol = DRV_TRAV_AUTO; pol <= DRV_TRAV_TILE; pol++)
        for (int withkind = 0; withkind < 2; withkind++)
            for (int persp = 0; persp < 2; persp++) {
                drv_traversal_memo memo;
                memset(&memo, 0, sizeof memo);
                for (int f = 0; f < 48; f++) {
                    vx_state s0 = state_for(NX, NY, NZ, B);
                    set_view(&s0, 7.5 * f, 0.3, 1, 0.1, persp);
                    vx_state s = state_for(NX, NY, NZ, B);
                    s.ordering = f % 5 == 0 ? VX_BACK_TO_FRONT : VX_FRONT_TO_BACK;
                    drv_traversal_cfg cfg = cfg_for((drv_trav_policy)pol, B, 40);
                    cfg.kind = withkind ? kind : NULL;
                    drv_traversal_info a, b;
                    char err[128];
                    assert_true(drv_traversal_order(&s, &g, &cfg, o1, &a, err, sizeof err));
                    cfg.memo = &memo;
                    assert_true(drv_traversal_order(&s, &g, &cfg, o2, &b, err, sizeof err));
                    assert_memory_equal(o1, o2, sizeof *o1 * (size_t)g.count);
                    assert_int_equal(a.chosen, b.chosen);
                    assert_int_equal(a.ntiles, b.ntiles);
                    assert_memory_equal(a.tile_w, b.tile_w, sizeof a.tile_w);
                    assert_int_equal(a.slow, b.slow);
                    assert_int_equal(a.mid, b.mid);
                    assert_int_equal(a.fast, b.fast);
                    assert_int_equal(a.fetches, b.fetches);
                    assert_int_equal(a.fetch_bytes, b.fetch_bytes);
                    assert_memory_equal(a.cost, b.cost, sizeof a.cost);
                    assert_memory_equal(a.view_dir, b.view_dir, sizeof a.view_dir);
                    int n[3] = { g.nbx, g.nby, g.nbz };
                    for (int ax = 0; ax < 3; ax++) {
                        assert_int_equal(a.tile_of[ax] != NULL, b.tile_of[ax] != NULL);
                        if (a.tile_of[ax])
                            assert_memory_equal(a.tile_of[ax], b.tile_of[ax], sizeof(int) * (size_t)n[ax]);
                    }
                    drv_traversal_info_free(&a);
                    drv_traversal_info_free(&b);
                    draws++;
                    persp_draws += persp;
                }
                if (persp)
                    assert_int_equal(memo.reuses, 0);
                reuses += memo.reuses;
                drv_traversal_memo_free(&memo);
            }
    printf("  %ld draws (%ld perspective): the memo served %llu orthographic draws, each the same order"
           " and estimates\n", draws, persp_draws, (unsigned long long)reuses);
    assert_true(reuses > 0);
    free(o1);
    free(o2);
    free(kind);
    ctx_free(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_memo_same_answer),
        cmocka_unit_test(test_valid_order_many_views),
        cmocka_unit_test(test_eye_inside_volume),
        cmocka_unit_test(test_axis_aligned_ortho),
        cmocka_unit_test(test_policies),
        cmocka_unit_test(test_apron_exact),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
