/*
** tests/figures/test_triangles.c -- paper s5: "The total system is capable of
** rendering 3.9 Million triangles per second. These are 50 pixel, Gouraud shaded
** and z-buffered triangle strips." The model (GSC-2X DMA -> distributor -> 4
** lighting chips -> concentrator -> 10 rasterizers) must give 3.9 M tri/s +/- 3%
** with the lighting chips as the bound, and must respond when they get faster.
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "chips/geometry.h"

#define SCREEN_W   1280
#define SCREEN_H   1024
#define NSTRIPS    3000
#define STRIP_TRIS 100
#define LEG        10           /* right triangles with legs of 10 pixels: 50 pixels */

typedef struct result {
    double      tri_per_s, pixels_per_tri, bus_util, raster_busy_max, light_busy_mean;
    double      imbalance, events_per_strip;
    const char *bound;
    char        bound_buf[64];
    double      bound_busy;
} result;

static void on_done(sim_kernel *k, void *ctx, uint64_t arg)
{
    (void)arg;
    sim_time *last = ctx;
    *last = sim_now(k);
}

static double get(const stats *s, const char *name)
{
    double v = -1;
    if (!stats_get_f64(s, name, &v))
        fail_msg("no statistic %s", name);
    return v;
}

/* Render NSTRIPS strips spread over the screen on the default machine with the
** given overrides; everything is deterministic (fixed LCG). */
static void run(const char *const *sets, result *out)
{
    const cfg_section *secs[GEOM_NSECTIONS + 2];
    for (int i = 0; i < GEOM_NSECTIONS; i++)
        secs[i] = geom_sections[i];
    secs[GEOM_NSECTIONS] = &raster_section;
    secs[GEOM_NSECTIONS + 1] = &gsc_section;
    cfg *c = cfg_create(secs, GEOM_NSECTIONS + 2);
    char err[256];
    assert_non_null(c);
    for (int i = 0; sets && sets[i]; i++)
        if (!cfg_set(c, sets[i], "test", err, sizeof err))
            fail_msg("%s", err);
    sim_kernel *k = sim_create();
    gsc_params bp;
    raster_params rp;
    assert_true(cfg_fill(c, "bus", &bp));
    assert_true(cfg_fill(c, "raster", &rp));
    gsc_bus *bus = gsc_create(k, &bp, "bus", err, sizeof err);
    raster_array *r = raster_create(k, &rp, err, sizeof err);
    assert_non_null(bus);
    assert_non_null(r);
    geom_path *g = geom_create(k, bus, r, c, err, sizeof err);
    if (!g)
        fail_msg("%s", err);

    vx_state s;
    memset(&s, 0, sizeof s);
    s.width = SCREEN_W;
    s.height = SCREEN_H;
    for (int i = 0; i < 4; i++)
        s.modelview[i * 5] = 1;
    s.projection[0] = 2.0 / SCREEN_W;       /* glOrtho(0, W, 0, H, -1, 1) */
    s.projection[5] = 2.0 / SCREEN_H;
    s.projection[10] = -1;
    s.projection[12] = -1;
    s.projection[13] = -1;
    s.projection[15] = 1;
    s.viewport[2] = SCREEN_W;
    s.viewport[3] = SCREEN_H;
    s.lighting = true;                       /* Gouraud: one light, per-vertex colour */
    s.light[0].enabled = true;
    s.depth_test = true;

    int nv = STRIP_TRIS + 2;
    float *pos = malloc(sizeof(float) * 3 * (size_t)nv);
    assert_non_null(pos);
    uint64_t seed = 0x5eed;
    sim_time last = 0;
    for (int i = 0; i < NSTRIPS; i++) {
        seed = seed * 6364136223846793005ull + 1442695040888963407ull;
        int x0 = (int)((seed >> 33) % (SCREEN_W - LEG * (STRIP_TRIS / 2) - 1));
        int y0 = (int)((seed >> 13) % (SCREEN_H - LEG - 1));
        for (int v = 0; v < nv; v++) {
            pos[3 * v] = (float)(x0 + LEG * (v / 2));
            pos[3 * v + 1] = (float)(y0 + (v & 1 ? LEG : 0));
            pos[3 * v + 2] = (float)((i % 7) * 0.1 - 0.3);
        }
        vx_tri_batch t = { VX_TRIANGLE_STRIP, nv, pos, NULL, NULL };
        assert_true(geom_submit(g, &s, &t, on_done, &last, (uint64_t)i));
    }
    free(pos);
    sim_run(k, SIM_TIME_MAX);
    assert_int_equal(geom_pending(g), 0);
    out->events_per_strip = (double)sim_events_run(k) / NSTRIPS;

    stats *st = stats_create();
    geom_report(g, st, last);
    raster_report(r, st, last);
    gsc_report(bus, st, last);
    double tris = get(st, "geom.triangles");
    assert_true(tris == (double)NSTRIPS * STRIP_TRIS);
    out->tri_per_s = tris / ((double)last / 1e12);
    out->pixels_per_tri = get(st, "geom.pixels") / tris;
    out->bus_util = get(st, "bus.utilization");
    out->raster_busy_max = get(st, "raster.busy_frac_max");
    out->imbalance = get(st, "raster.imbalance");
    double lsum = 0;
    int nl = (int)geom_lightchip_params(g)->count;
    for (int i = 0; i < nl; i++) {
        char key[64];
        snprintf(key, sizeof key, "chips.light%d.busy_frac", i);
        lsum += get(st, key);
    }
    out->light_busy_mean = lsum / nl;
    snprintf(out->bound_buf, sizeof out->bound_buf, "%s", stats_get_str(st, "geom.bound"));
    out->bound = out->bound_buf;
    out->bound_busy = get(st, "geom.bound_busy_frac");
    stats_destroy(st);
    geom_destroy(g);
    raster_destroy(r);
    gsc_destroy(bus);
    sim_destroy(k);
    cfg_destroy(c);
}

static void print(const char *title, const result *r)
{
    printf("  %s\n", title);
    printf("    triangles/s        %.3f M\n", r->tri_per_s / 1e6);
    printf("    pixels/triangle    %.2f\n", r->pixels_per_tri);
    printf("    bound              %s (busy %.3f)\n", r->bound, r->bound_busy);
    printf("    lighting chips     busy %.3f (mean of 4)\n", r->light_busy_mean);
    printf("    rasterizers        busy %.3f (busiest chip), imbalance %.3f\n",
           r->raster_busy_max, r->imbalance);
    printf("    GSC-2X bus         utilization %.3f\n", r->bus_util);
    printf("    kernel events      %.1f per strip of %d triangles\n", r->events_per_strip, STRIP_TRIS);
}

static void test_3_9_mtri(void **state)
{
    (void)state;
    result r;
    run(NULL, &r);
    /* Analytic lighting bound: 4 chips x 100 MHz / (strip + 102 vertices x 100 cycles). */
    double analytic = 4 * 100e6 / (50 + 102 * 100.0) * STRIP_TRIS;
    print("default machine (assumption: lighting chips 100 MHz, 100 cycles/vertex, 50 cycles/strip,"
          " chosen to reproduce 3.9 M tri/s (paper s5))", &r);
    printf("  measured %.3f M tri/s, expected 3.900 M tri/s +/- 3%% (paper s5); "
           "lighting-chip bound %.3f M\n", r.tri_per_s / 1e6, analytic / 1e6);
    assert_true(r.tri_per_s > 3.9e6 * 0.97 && r.tri_per_s < 3.9e6 * 1.03);
    assert_true(r.pixels_per_tri > 49 && r.pixels_per_tri < 51);
    assert_string_equal(r.bound, "lighting chips");
    assert_true(r.light_busy_mean > 0.97);
    assert_true(r.raster_busy_max < 0.9);   /* rasterizers are not the bound */
    assert_true(r.bus_util < 0.9);
    assert_true(r.events_per_strip < 20);   /* per command per stage, not per pixel */
}

static void test_faster_lighting_moves_bound(void **state)
{
    (void)state;
    const char *const sets[] = { "lightchip.vertex_cycles=50", NULL };
    result base, fast;
    run(NULL, &base);
    run(sets, &fast);
    print("lighting chips at 50 cycles/vertex (half)", &fast);
    printf("  measured %.3f M tri/s (x%.2f of the default), bound moved from %s to %s\n",
           fast.tri_per_s / 1e6, fast.tri_per_s / base.tri_per_s, base.bound, fast.bound);
    assert_true(fast.tri_per_s > base.tri_per_s * 1.2);
    assert_string_not_equal(fast.bound, "lighting chips");
    assert_true(fast.light_busy_mean < 0.9);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_3_9_mtri),
        cmocka_unit_test(test_faster_lighting_moves_bound),
    };
    return cmocka_run_group_tests_name("figure: 3.9 M triangles/s (paper s5)", tests, NULL, NULL);
}
