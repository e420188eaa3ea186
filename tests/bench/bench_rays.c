/*
** tests/bench/bench_rays.c -- ray set-up speed (api/vx_rays.c): ns per ray for
** vx_rays_for_row against vx_ray_for_pixel called per pixel, side by side, on
** the view of bench_frames (256^3 volume, 256x256 viewport, ortho -190..190,
** rotate -70 about x then 15 about z), the same with a sample distance that is
** not a power of two, and a perspective view of the volume. Only the state is
** built (no volume data). Rows go into one row buffer, as in the datapath's
** counting. Each figure is the best of REPS passes over the viewport (the
** machine is shared); an untimed pass then checks that the row rays are
** byte-identical to the pixel rays and counts how vx_rays_for_row's lanes went.
**
**   bench_rays            the table
**   bench_rays REPS       more or fewer passes
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "api/vx_rays.h"
#include "tests/bench/bench_clock.h"

#define N    256
#define REPS 30

typedef struct view {
    const char *name;
    int         persp;
    double      d;                  /* sample distance */
} view;

static void set_view(const view *v)
{
    vxVolumeFormat(VX_INTENSITY8);
    vxVolumeSize(N, N, N);
    vxViewport(0, 0, N, N);
    vxSampleDistance(v->d);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    if (v->persp)
        vxFrustum(-75, 75, -75, 75, 200, 1200);     /* the head seen from 650 away */
    else
        vxOrtho(-190, 190, -190, 190, -600, 600);
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    if (v->persp)
        vxTranslated(0, 0, -650);
    vxRotated(-70, 1, 0, 0);
    vxRotated(15.0, 0, 0, 1);
    vxTranslated(-127.5, -127.5, -127.5);
}

/* One pass over the viewport into one row buffer (as the datapath's counting
** does: it stays in L1); returns the rays that hit. */
static long pass_rows(const vx_ray_setup *rs, vx_ray *row)
{
    long hits = 0;
    for (int y = 0; y < N; y++) {
        vx_rays_for_row(rs, 0, N, y, row);
        for (int x = 0; x < N; x++)
            hits += row[x].k1 >= row[x].k0;
    }
    return hits;
}

static long pass_pixels(const vx_ray_setup *rs, vx_ray *row)
{
    long hits = 0;
    for (int y = 0; y < N; y++) {
        for (int x = 0; x < N; x++)
            vx_ray_for_pixel(rs, x, y, row + x);
        for (int x = 0; x < N; x++)
            hits += row[x].k1 >= row[x].k0;
    }
    return hits;
}

/* Untimed: are the row rays byte-identical to the pixel rays; how did the lanes go. */
static bool rows_match(const vx_ray_setup *rs, vx_ray *a, vx_ray *b, vx_rays_stats *st)
{
    bool same = true;
    for (int y = 0; y < N; y++) {
        vx_rays_for_row_stats(rs, 0, N, y, a, st);
        for (int x = 0; x < N; x++)
            vx_ray_for_pixel(rs, x, y, b + x);
        same = same && memcmp(a, b, sizeof *a * N) == 0;
    }
    return same;
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : REPS;
    if (reps < 1 || reps > 100000) {
        fprintf(stderr, "bench_rays: REPS must be 1..100000, got '%s'\n", argv[1]);
        return 1;
    }
    const view views[] = {
        { "ortho, d = 1", 0, 1.0 },
        { "ortho, d = 0.7", 0, 0.7 },
        { "perspective, d = 1", 1, 1.0 },
    };
    VXcontext *c = vxCreateContext(NULL, N, N, NULL);
    if (!c) {
        fprintf(stderr, "bench_rays: %s\n", vxCreateError());
        return 1;
    }
    vxMakeCurrent(c);
    vx_ray *a = malloc(sizeof *a * N), *b = malloc(sizeof *b * N);
    if (!a || !b) {
        fprintf(stderr, "bench_rays: out of memory\n");
        return 1;
    }
    printf("bench_rays: %dx%d viewport onto a %d^3 volume, best of %d passes, ns per ray\n", N, N, N, reps);
    printf("  %-20s %6s %8s %8s %8s %10s %9s %9s %9s\n", "view", "hit %", "row", "pixel", "speedup",
           "identical", "proven %", "evald %", "redone %");
    int status = 0;
    for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
        set_view(&views[v]);
        if (vxGetError() != VX_NO_ERROR) {
            fprintf(stderr, "bench_rays: API error setting up '%s'\n", views[v].name);
            return 1;
        }
        vx_ray_setup rs;
        vx_rays_init(&rs, vx_context_state(c));
        double best_row = 1e30, best_px = 1e30;
        long hits = 0, hits_px = 0;
        for (int r = 0; r < reps; r++) {
            double t0 = bench_now();
            hits = pass_rows(&rs, a);
            double t1 = bench_now();
            hits_px = pass_pixels(&rs, b);
            double t2 = bench_now();
            best_row = t1 - t0 < best_row ? t1 - t0 : best_row;
            best_px = t2 - t1 < best_px ? t2 - t1 : best_px;
        }
        vx_rays_stats st = { 0 };
        bool same = hits == hits_px && rows_match(&rs, a, b, &st);
        double all = (double)N * N / 100.0;
        double nr = best_row / (N * N) * 1e9, np = best_px / (N * N) * 1e9;
        printf("  %-20s %6.1f %8.2f %8.2f %7.2fx %10s %9.2f %9.2f %9.2f%s\n", views[v].name,
               100.0 * hits / (N * N), nr, np, np / nr, same ? "yes" : "NO", st.proven / all,
               st.evaluated / all, st.redone / all, st.scalar ? "  (no AVX2: all scalar)" : "");
        if (!same)
            status = 1;
    }
    free(a);
    free(b);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return status;
}
