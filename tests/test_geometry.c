/*
** tests/test_geometry.c -- the geometry path: coverage counting, the pipeline of
** distributor, lighting chips, concentrator and rasterizers (timing, order,
** round robin, strip cutting, stalls), 2D work, reports and error paths.
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <cmocka.h>

#include "chips/geometry.h"

#define W 1280
#define H 1024

typedef struct fixture {
    sim_kernel   *k;
    raster_array *r;
    cfg          *c;
    geom_path    *g;
    vx_state      s;
} fixture;

static const cfg_section *all_sections[GEOM_NSECTIONS + 1];

static cfg *make_cfg(void)
{
    for (int i = 0; i < GEOM_NSECTIONS; i++)
        all_sections[i] = geom_sections[i];
    all_sections[GEOM_NSECTIONS] = &raster_section;
    return cfg_create(all_sections, GEOM_NSECTIONS + 1);
}

/* Orthographic state mapping object (x, y) straight to window (x, y). */
static void ortho_state(vx_state *s, int w, int h)
{
    memset(s, 0, sizeof *s);
    s->width = w;
    s->height = h;
    for (int i = 0; i < 4; i++)
        s->modelview[i * 5] = 1;
    s->projection[0] = 2.0 / w;
    s->projection[5] = 2.0 / h;
    s->projection[10] = -1;
    s->projection[12] = -1;
    s->projection[13] = -1;
    s->projection[15] = 1;
    s->viewport[2] = w;
    s->viewport[3] = h;
    s->lighting = true;
    s->light[0].enabled = true;
}

/* Build (or rebuild, after cfg changes) the raster array and the path. */
static void build(fixture *f)
{
    char err[256];
    geom_destroy(f->g);
    raster_destroy(f->r);
    raster_params rp;
    assert_true(cfg_fill(f->c, "raster", &rp));
    f->r = raster_create(f->k, &rp, err, sizeof err);
    assert_non_null(f->r);
    f->g = geom_create(f->k, NULL, f->r, f->c, err, sizeof err);
    if (!f->g)
        fail_msg("geom_create: %s", err);
}

static int setup(void **state)
{
    static fixture f;
    memset(&f, 0, sizeof f);
    f.k = sim_create();
    f.c = make_cfg();
    if (!f.k || !f.c)
        return -1;
    ortho_state(&f.s, W, H);
    build(&f);
    *state = &f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    geom_destroy(f->g);
    raster_destroy(f->r);
    cfg_destroy(f->c);
    sim_destroy(f->k);
    f->g = NULL;
    f->r = NULL;
    return 0;
}

static void set(fixture *f, const char *a)
{
    char err[256];
    if (!cfg_set(f->c, a, "test", err, sizeof err))
        fail_msg("cfg_set %s: %s", a, err);
}

typedef struct rec {
    int      n;
    uint64_t arg[256];
    sim_time t[256];
} rec;

static void on_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    rec *r = ctx;
    if (r->n < 256) {
        r->arg[r->n] = arg;
        r->t[r->n] = sim_now(k);
    }
    r->n++;
}

/* A zig-zag strip of ntri right triangles with legs dx, dy (area dx*dy/2). */
static float *strip(int ntri, double x0, double y0, double dx, double dy, int *count)
{
    int n = ntri + 2;
    float *p = calloc((size_t)n * 3, sizeof *p);
    for (int i = 0; i < n; i++) {
        p[3 * i] = (float)(x0 + dx * (i / 2));
        p[3 * i + 1] = (float)(y0 + (i & 1 ? dy : 0));
    }
    *count = n;
    return p;
}

static double stat(const stats *s, const char *name)
{
    double v = -1;
    if (!stats_get_f64(s, name, &v))
        fail_msg("no statistic %s", name);
    return v;
}

/* ------------------------------------------------------------ coverage */

static uint64_t brute(const raster_array *r, const double t[3][2], uint32_t *pc)
{
    uint64_t n = 0;
    double area = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[2][0] - t[0][0]) * (t[1][1] - t[0][1]);
    double sg = area < 0 ? -1 : 1;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double px = x + 0.5, py = y + 0.5;
            bool in = true;
            for (int e = 0; e < 3 && in; e++) {
                const double *a = t[e], *b = t[(e + 1) % 3];
                double d = sg * ((b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0]));
                in = d > 0;
            }
            if (in) {
                n++;
                pc[raster_chip_of(r, x, y)]++;
            }
        }
    return n;
}

static void test_coverage_vs_brute_force(void **state)
{
    fixture *f = *state;
    uint64_t seed = 12345;
    int tested = 0;
    for (int i = 0; i < 40; i++) {
        double t[3][2];
        for (int v = 0; v < 3; v++)
            for (int j = 0; j < 2; j++) {
                seed = seed * 6364136223846793005ull + 1442695040888963407ull;
                double u = (double)(seed >> 11) / 9007199254740992.0;
                /* Small triangles near a spot, some crossing the screen edge. */
                t[v][j] = (j ? 100.0 : 200.0) * (i % 5) + u * (i % 2 ? 60 : 25) - 5;
            }
        uint32_t a[RASTER_MAX_CHIPS] = { 0 }, b[RASTER_MAX_CHIPS] = { 0 };
        uint64_t n1 = geom_triangle_coverage(f->r, t, 0, 0, W, H, a);
        uint64_t n2 = brute(f->r, t, b);
        assert_int_equal(n1, n2);
        assert_memory_equal(a, b, sizeof a);
        tested += n1 > 0;
    }
    assert_true(tested > 20);
}

static void test_coverage_shared_edges(void **state)
{
    fixture *f = *state;
    /* A 10x10 square split on its diagonal (through pixel centres): 100 exactly. */
    const double t1[3][2] = { { 0, 0 }, { 10, 0 }, { 10, 10 } };
    const double t2[3][2] = { { 0, 0 }, { 10, 10 }, { 0, 10 } };
    uint32_t pc[RASTER_MAX_CHIPS] = { 0 };
    uint64_t n = geom_triangle_coverage(f->r, t1, 0, 0, W, H, pc) +
                 geom_triangle_coverage(f->r, t2, 0, 0, W, H, pc);
    assert_int_equal(n, 100);
    for (int c = 0; c < 10; c++)
        assert_int_equal(pc[c], 10);
    /* Clip rectangle and degenerate / non-finite input. */
    const double big[3][2] = { { -1e9, -1e9 }, { 1e9, -1e9 }, { 0, 1e9 } };
    assert_int_equal(geom_triangle_coverage(f->r, big, 0, 0, 64, 32, NULL), 64 * 32);
    const double line[3][2] = { { 0, 0 }, { 5, 5 }, { 10, 10 } };
    assert_int_equal(geom_triangle_coverage(f->r, line, 0, 0, W, H, NULL), 0);
    const double bad[3][2] = { { 0, 0 }, { NAN, 5 }, { 10, 10 } };
    assert_int_equal(geom_triangle_coverage(f->r, bad, 0, 0, W, H, NULL), 0);
    const double inf[3][2] = { { 0, 0 }, { INFINITY, 5 }, { 10, 10 } };
    assert_int_equal(geom_triangle_coverage(f->r, inf, 0, 0, W, H, NULL), 0);
    assert_int_equal(geom_triangle_coverage(f->r, t1, 5, 5, 5, 10, NULL), 0);
    assert_int_equal(geom_triangle_coverage(NULL, t1, 0, 0, W, H, NULL), 0);
}

/* ------------------------------------------------------------ pipeline */

static void test_create_errors(void **state)
{
    fixture *f = *state;
    char err[256] = "";
    assert_null(geom_create(NULL, NULL, f->r, f->c, err, sizeof err));
    assert_non_null(strstr(err, "kernel"));
    assert_null(geom_create(f->k, NULL, NULL, f->c, err, sizeof err));
    assert_non_null(strstr(err, "rasterizers"));
    /* A configuration without the lightchip section. */
    const cfg_section *few[1] = { &distributor_section };
    cfg *c = cfg_create(few, 1);
    assert_null(geom_create(f->k, NULL, f->r, c, err, sizeof err));
    assert_non_null(strstr(err, "[chip2d]") ? strstr(err, "[chip2d]") : strstr(err, "[lightchip]"));
    cfg_destroy(c);
    /* Out-of-range parameters are named by their key. */
    lightchip_params lp;
    lightchip_params_default(&lp);
    lp.count = 0;
    assert_false(lightchip_params_check(&lp, err, sizeof err));
    assert_non_null(strstr(err, "lightchip.count"));
    distributor_params dp;
    distributor_params_default(&dp);
    dp.vertex_bytes = 0;
    assert_false(distributor_params_check(&dp, err, sizeof err));
    assert_non_null(strstr(err, "distributor.vertex_bytes"));
    concentrator_params cp;
    concentrator_params_default(&cp);
    cp.queue_depth = 0;
    assert_false(concentrator_params_check(&cp, err, sizeof err));
    assert_non_null(strstr(err, "concentrator.queue_depth"));
    chip2d_params tp;
    chip2d_params_default(&tp);
    tp.fill_pixels_per_cycle = 0;
    assert_false(chip2d_params_check(&tp, err, sizeof err));
    assert_non_null(strstr(err, "chip2d.fill_pixels_per_cycle"));
    assert_false(chip2d_params_check(NULL, err, sizeof err));
    assert_false(lightchip_params_check(NULL, err, sizeof err));
    assert_false(distributor_params_check(NULL, err, sizeof err));
    assert_false(concentrator_params_check(NULL, err, sizeof err));
    /* NULL cfg: defaults. */
    geom_path *g = geom_create(f->k, NULL, f->r, NULL, err, sizeof err);
    assert_non_null(g);
    assert_int_equal(geom_lightchip_params(g)->count, 4);
    assert_int_equal(geom_distributor_params(g)->vertex_bytes, 40);
    assert_int_equal(geom_concentrator_params(g)->queue_depth, 2);
    assert_int_equal(geom_chip2d_params(g)->clock_hz, 100000000);
    geom_destroy(g);
    geom_destroy(NULL);
}

static void test_submit_errors(void **state)
{
    fixture *f = *state;
    float pos[9] = { 0, 0, 0, 10, 0, 0, 0, 10, 0 };
    vx_tri_batch t = { VX_TRIANGLES, 3, pos, NULL, NULL };
    assert_false(geom_submit(f->g, NULL, &t, NULL, NULL, 0));
    assert_non_null(strstr(geom_error(f->g), "state"));
    assert_false(geom_submit(f->g, &f->s, NULL, NULL, NULL, 0));
    assert_non_null(strstr(geom_error(f->g), "batch"));
    t.mode = 0x77;
    assert_false(geom_submit(f->g, &f->s, &t, NULL, NULL, 0));
    assert_non_null(strstr(geom_error(f->g), "mode"));
    t.mode = VX_TRIANGLES;
    t.count = -3;
    assert_false(geom_submit(f->g, &f->s, &t, NULL, NULL, 0));
    assert_non_null(strstr(geom_error(f->g), "negative"));
    t.count = 3;
    t.pos = NULL;
    assert_false(geom_submit(f->g, &f->s, &t, NULL, NULL, 0));
    assert_non_null(strstr(geom_error(f->g), "positions"));
    t.pos = pos;
    vx_state s = f->s;
    s.width = 0;
    assert_false(geom_submit(f->g, &s, &t, NULL, NULL, 0));
    assert_non_null(strstr(geom_error(f->g), "drawable"));
    s = f->s;
    s.viewport[2] = -1;
    assert_false(geom_submit(f->g, &s, &t, NULL, NULL, 0));
    assert_non_null(strstr(geom_error(f->g), "viewport"));
    assert_false(geom_submit_2d(f->g, (chip2d_op)9, 0, 0, 1, 1, NULL, NULL, 0));
    assert_non_null(strstr(geom_error(f->g), "unknown operation"));
    assert_false(geom_submit(NULL, &f->s, &t, NULL, NULL, 0));
    assert_false(geom_submit_2d(NULL, CHIP2D_FILL, 0, 0, 1, 1, NULL, NULL, 0));
    assert_int_equal(geom_pending(f->g), 0);
    /* Still works after the errors. */
    rec d = { 0 };
    assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, 7));
    assert_string_equal(geom_error(f->g), "");
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 1);
}

/* One strip through the empty pipeline: the latency is the sum of the stages. */
static void test_single_strip_latency(void **state)
{
    fixture *f = *state;
    int n;
    float *p = strip(10, 100, 200, 10, 10, &n);
    vx_tri_batch t = { VX_TRIANGLE_STRIP, n, p, NULL, NULL };
    rec d = { 0 };
    assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, 42));
    assert_int_equal(geom_pending(f->g), 1);
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 1);
    assert_int_equal(d.arg[0], 42);
    assert_int_equal(geom_pending(f->g), 0);

    /* Expected: distributor, lighting, concentrator at 100 MHz, then the busiest
    ** rasterizer chip (pixels + 4 cycles per triangle it touches) at 50 MHz. */
    const distributor_params *dp = geom_distributor_params(f->g);
    const lightchip_params *lp = geom_lightchip_params(f->g);
    const concentrator_params *cp = geom_concentrator_params(f->g);
    uint64_t bytes = dp->command_bytes + (uint64_t)n * dp->vertex_bytes;
    uint64_t c1 = dp->command_cycles + dp->word_cycles * ((bytes + 3) / 4);
    uint64_t c2 = lp->strip_cycles + (uint64_t)n * lp->vertex_cycles;
    uint64_t c3 = cp->command_cycles + (uint64_t)n * cp->vertex_cycles;
    sim_time t3 = (c1 + c2 + c3) * 10000;
    uint64_t load[RASTER_MAX_CHIPS] = { 0 };
    for (int i = 0; i < 10; i++) {
        double tri[3][2];
        for (int v = 0; v < 3; v++) {
            tri[v][0] = p[3 * (i + v)];
            tri[v][1] = p[3 * (i + v) + 1];
        }
        uint32_t pc[RASTER_MAX_CHIPS] = { 0 };
        geom_triangle_coverage(f->r, (const double (*)[2])tri, 0, 0, W, H, pc);
        for (int c = 0; c < 10; c++)
            load[c] += pc[c] + (pc[c] ? 4 : 0);
    }
    uint64_t lmax = 0;
    for (int c = 0; c < 10; c++)
        lmax = load[c] > lmax ? load[c] : lmax;
    sim_time start = (t3 + 19999) / 20000 * 20000;
    sim_time expect = start + lmax * 20000;
    printf("  one 10-triangle strip: done at %.3f us, expected %.3f us\n", d.t[0] / 1e6, expect / 1e6);
    assert_int_equal(d.t[0], expect);

    stats *s = stats_create();
    geom_report(f->g, s, d.t[0]);
    assert_true(stat(s, "geom.triangles") == 10);
    assert_true(stat(s, "geom.vertices") == 12);
    assert_true(stat(s, "geom.strips") == 1);
    assert_true(stat(s, "geom.commands") == 1);
    assert_true(stat(s, "geom.pixels") == 500);
    assert_true(stat(s, "geom.dma_bytes") == (double)bytes);
    assert_true(stat(s, "chips.light0.work_items") == 1);
    assert_true(stat(s, "chips.light1.work_items") == 0);
    double b0 = stat(s, "chips.light0.busy_frac");
    assert_true(fabs(b0 - (double)c2 * 10000 / (double)d.t[0]) < 1e-9);
    stats_destroy(s);
    free(p);
}

static void test_round_robin_and_cutting(void **state)
{
    fixture *f = *state;
    int n;
    float *p = strip(10, 0, 0, 4, 4, &n);
    vx_tri_batch t = { VX_TRIANGLE_STRIP, n, p, NULL, NULL };
    rec d = { 0 };
    for (int i = 0; i < 8; i++)
        assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, (uint64_t)i));
    free(p);
    /* 600 triangles, cut at 256: 258 + 258 + 90 vertices, to lighting chips 0, 1, 2. */
    p = strip(600, 0, 300, 2, 2, &n);
    t.count = n;
    t.pos = p;
    assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, 8));
    /* 30 independent triangles = 90 vertices, 30 "strips", to chips 3, 0. */
    t.mode = VX_TRIANGLES;
    t.count = 90;
    assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, 9));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 10);
    stats *s = stats_create();
    geom_report(f->g, s, sim_now(f->k));
    assert_true(stat(s, "geom.commands") == 8 + 3 + 1);
    assert_true(stat(s, "geom.triangles") == 80 + 600 + 30);
    assert_true(stat(s, "geom.vertices") == 8 * 12 + 258 + 258 + 90 + 90);
    assert_true(stat(s, "geom.strips") == 8 + 3 + 30);
    /* 8 strips: 2 each; the cut strip: chips 0, 1, 2; the triangle group: chip 3. */
    for (int i = 0; i < 4; i++) {
        char key[64];
        snprintf(key, sizeof key, "chips.light%d.work_items", i);
        assert_true(stat(s, key) == 3);
    }
    assert_true(stat(s, "geom.batches") == 10);
    stats_destroy(s);
    free(p);
}

/* A long strip on lighting chip 0 holds back the others: the concentrator merges
** in submission order, so the short strips behind it stall their chips. */
static void test_in_order_merge_stalls(void **state)
{
    fixture *f = *state;
    set(f, "distributor.chunk_triangles=65536");
    build(f);
    int n;
    float *longs = strip(4000, 0, 0, 0.3, 1, &n);
    vx_tri_batch tl = { VX_TRIANGLE_STRIP, n, longs, NULL, NULL };
    float *shorts = strip(4, 0, 500, 4, 4, &n);
    vx_tri_batch ts = { VX_TRIANGLE_STRIP, n, shorts, NULL, NULL };
    rec d = { 0 };
    assert_true(geom_submit(f->g, &f->s, &tl, on_done, &d, 0));
    for (int i = 1; i <= 15; i++)
        assert_true(geom_submit(f->g, &f->s, &ts, on_done, &d, (uint64_t)i));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 16);
    /* Nothing passes the concentrator before the long strip has been lit. */
    const lightchip_params *lp = geom_lightchip_params(f->g);
    sim_time lit = (lp->strip_cycles + 4002 * lp->vertex_cycles) * 10000;
    for (int i = 0; i < 16; i++)
        assert_true(d.t[i] > lit);
    stats *s = stats_create();
    geom_report(f->g, s, sim_now(f->k));
    double st1 = stat(s, "chips.light1.stalled_frac");
    double b1 = stat(s, "chips.light1.busy_frac");
    printf("  behind a long strip: light1 busy %.3f stalled %.3f\n", b1, st1);
    assert_true(st1 > 0.5);
    /* light0 only waits while the concentrator converts its long strip. */
    assert_true(stat(s, "chips.light0.stalled_frac") < st1 / 5);
    assert_string_equal(stats_get_str(s, "geom.bound"), "lighting chips");
    stats_destroy(s);
    free(longs);
    free(shorts);
}

/* Rasterizer back-pressure reaches the concentrator (stalled). */
static void test_raster_back_pressure(void **state)
{
    fixture *f = *state;
    set(f, "raster.queue_depth=1");
    set(f, "raster.setup_cycles=2000");
    build(f);
    int n;
    float *p = strip(20, 0, 0, 10, 10, &n);
    vx_tri_batch t = { VX_TRIANGLE_STRIP, n, p, NULL, NULL };
    rec d = { 0 };
    for (int i = 0; i < 20; i++)
        assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, (uint64_t)i));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 20);
    stats *s = stats_create();
    geom_report(f->g, s, sim_now(f->k));
    raster_report(f->r, s, sim_now(f->k));
    double st = stat(s, "chips.concentrator.stalled_frac");
    printf("  slow rasterizers: concentrator stalled %.3f, bound %s\n", st, stats_get_str(s, "geom.bound"));
    assert_true(st > 0.5);
    assert_true(stat(s, "raster.refused") > 0);
    assert_string_equal(stats_get_str(s, "geom.bound"), "rasterizers");
    stats_destroy(s);
    free(p);
}

static void test_empty_and_clipped(void **state)
{
    fixture *f = *state;
    float pos[9] = { 0, 0, 0, 10, 0, 0, 0, 10, 0 };
    vx_tri_batch t = { VX_TRIANGLE_STRIP, 2, pos, NULL, NULL };
    rec d = { 0 };
    assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, 1));     /* no triangle */
    t.count = 0;
    t.pos = NULL;
    assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, 2));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 2);
    assert_int_equal(d.t[0], 0);
    /* Off screen, and beyond the far plane (ortho z in [-1, 1]). */
    float off[9] = { -100, -100, 0, -50, -100, 0, -100, -50, 0 };
    float far[9] = { 0, 0, 5, 10, 0, 5, 0, 10, 5 };
    t.mode = VX_TRIANGLES;
    t.count = 3;
    t.pos = off;
    assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, 3));
    t.pos = far;
    assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, 4));
    /* Half behind the near plane: clipped, the visible half still counts. */
    float half[9] = { 0, 0, -3, 100, 0, -3, 0, 100, 3 };
    t.pos = half;
    assert_true(geom_submit(f->g, &f->s, &t, on_done, &d, 5));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 5);
    stats *s = stats_create();
    geom_report(f->g, s, sim_now(f->k));
    double px = stat(s, "geom.pixels");
    printf("  clipped triangle: %.0f pixels (unclipped 5000)\n", px);
    assert_true(px > 0 && px < 5000);
    stats_destroy(s);
}

static void test_perspective(void **state)
{
    fixture *f = *state;
    vx_state s = f->s;
    /* glFrustum(-1, 1, -1, 1, 1, 100), eye at the origin looking down -z. */
    memset(s.projection, 0, sizeof s.projection);
    double n = 1, fa = 100;
    s.projection[0] = 1;
    s.projection[5] = 1;
    s.projection[10] = -(fa + n) / (fa - n);
    s.projection[11] = -1;
    s.projection[14] = -2 * fa * n / (fa - n);
    /* A triangle spanning from in front of the eye to behind it. */
    float pos[9] = { -1, -1, -2, 1, -1, -2, 0, 1, 5 };
    vx_tri_batch t = { VX_TRIANGLES, 3, pos, NULL, NULL };
    rec d = { 0 };
    assert_true(geom_submit(f->g, &s, &t, on_done, &d, 0));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 1);
    stats *st = stats_create();
    geom_report(f->g, st, sim_now(f->k));
    double px = stat(st, "geom.pixels");
    printf("  perspective triangle through the eye plane: %.0f pixels\n", px);
    assert_true(px > 0 && px <= (double)W * H);
    stats_destroy(st);
}

static void test_2d(void **state)
{
    fixture *f = *state;
    rec d = { 0 };
    assert_true(geom_submit_2d(f->g, CHIP2D_FILL, 0, 0, W, H, on_done, &d, 1));
    assert_true(geom_submit_2d(f->g, CHIP2D_BLIT, 10, 10, 100, 50, on_done, &d, 2));
    assert_true(geom_submit_2d(f->g, CHIP2D_FILL, -10, -10, 5, 5, on_done, &d, 3));     /* clipped away */
    assert_true(geom_submit_2d(f->g, CHIP2D_FILL, 2147483000, 0, 2147483000, 5, on_done, &d, 4));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 4);
    stats *s = stats_create();
    geom_report(f->g, s, sim_now(f->k));
    raster_report(f->r, s, sim_now(f->k));
    assert_true(stat(s, "raster.clear_pixels") == (double)W * H);
    assert_true(stat(s, "raster.pixels") == 5000);
    assert_true(stat(s, "chips.chip2d.work_items") == 4);
    assert_true(stat(s, "raster.imbalance") < 1.001);
    /* The 2D chip's fill (4 pixels/cycle at 100 MHz) is the busiest stage. */
    const chip2d_params *tp = geom_chip2d_params(f->g);
    uint64_t fill = chip2d_cycles(tp, CHIP2D_FILL, (uint64_t)W * H);
    assert_int_equal(fill, tp->command_cycles + (uint64_t)W * H / 4);
    assert_int_equal(chip2d_cycles(tp, CHIP2D_BLIT, 10), tp->command_cycles + 20);
    assert_int_equal(chip2d_cycles(tp, (chip2d_op)5, 10), 0);
    stats_destroy(s);
}

static void test_with_bus_and_reset(void **state)
{
    fixture *f = *state;
    char err[256];
    gsc_params bp;
    gsc_params_default(&bp);
    gsc_bus *bus = gsc_create(f->k, &bp, "bus", err, sizeof err);
    assert_non_null(bus);
    geom_path *g = geom_create(f->k, bus, f->r, f->c, err, sizeof err);
    assert_non_null(g);
    int n;
    float *p = strip(100, 10, 10, 10, 10, &n);
    vx_tri_batch t = { VX_TRIANGLE_STRIP, n, p, NULL, NULL };
    rec d = { 0 };
    for (int i = 0; i < 40; i++)
        assert_true(geom_submit(g, &f->s, &t, on_done, &d, (uint64_t)i));
    sim_run(f->k, SIM_TIME_MAX);
    assert_int_equal(d.n, 40);
    sim_time end = sim_now(f->k);
    stats *s = stats_create();
    geom_report(g, s, end);
    gsc_report(bus, s, end);
    double bytes = stat(s, "geom.dma_bytes");
    assert_true(bytes == 40.0 * (8 + 102 * 40));
    assert_true(stat(s, "bus.bytes_dma") == bytes);
    double rate = stat(s, "geom.triangles_per_s");
    printf("  40 strips with the bus: %.3f M tri/s, bound %s\n", rate / 1e6, stats_get_str(s, "geom.bound"));
    assert_true(rate > 1e6);
    stats_destroy(s);
    /* A new window: counters restart at zero. */
    geom_reset(g, end);
    s = stats_create();
    geom_report(g, s, end + 1000000);
    assert_true(stat(s, "geom.triangles") == 0);
    assert_true(stat(s, "geom.triangles_per_s") == 0);
    assert_true(stat(s, "chips.light0.busy_frac") == 0);
    stats_destroy(s);
    /* Destroy with work in flight at every stage: nothing leaks (ASan). The
    ** kernel is not run again (in-flight DMA completions would name g). */
    for (int i = 0; i < 10; i++)
        assert_true(geom_submit(g, &f->s, &t, on_done, &d, 100));
    sim_run(f->k, sim_now(f->k) + 30000000);
    assert_true(d.n < 50);
    assert_true(geom_pending(g) > 0);
    geom_destroy(g);
    gsc_destroy(bus);
    free(p);
}

/* Same input, same output: two runs give identical times. */
static void test_deterministic(void **state)
{
    fixture *f = *state;
    sim_time ends[2];
    for (int run = 0; run < 2; run++) {
        sim_kernel *k = sim_create();
        char err[256];
        raster_params rp;
        raster_params_default(&rp);
        raster_array *r = raster_create(k, &rp, err, sizeof err);
        geom_path *g = geom_create(k, NULL, r, NULL, err, sizeof err);
        assert_non_null(g);
        rec d = { 0 };
        for (int i = 0; i < 30; i++) {
            int n;
            float *p = strip(7 + i, i * 13.7, i * 11.3, 5.5, 7.25, &n);
            vx_tri_batch t = { VX_TRIANGLE_STRIP, n, p, NULL, NULL };
            assert_true(geom_submit(g, &f->s, &t, on_done, &d, (uint64_t)i));
            free(p);
        }
        sim_run(k, SIM_TIME_MAX);
        ends[run] = sim_now(k);
        geom_destroy(g);
        raster_destroy(r);
        sim_destroy(k);
    }
    assert_int_equal(ends[0], ends[1]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_coverage_vs_brute_force, setup, teardown),
        cmocka_unit_test_setup_teardown(test_coverage_shared_edges, setup, teardown),
        cmocka_unit_test_setup_teardown(test_create_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_submit_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_single_strip_latency, setup, teardown),
        cmocka_unit_test_setup_teardown(test_round_robin_and_cutting, setup, teardown),
        cmocka_unit_test_setup_teardown(test_in_order_merge_stalls, setup, teardown),
        cmocka_unit_test_setup_teardown(test_raster_back_pressure, setup, teardown),
        cmocka_unit_test_setup_teardown(test_empty_and_clipped, setup, teardown),
        cmocka_unit_test_setup_teardown(test_perspective, setup, teardown),
        cmocka_unit_test_setup_teardown(test_2d, setup, teardown),
        cmocka_unit_test_setup_teardown(test_with_bus_and_reset, setup, teardown),
        cmocka_unit_test_setup_teardown(test_deterministic, setup, teardown),
    };
    return cmocka_run_group_tests_name("geometry", tests, NULL, NULL);
}
