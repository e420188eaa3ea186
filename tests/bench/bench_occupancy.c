/*
** tests/bench/bench_occupancy.c -- what skipping empty space buys in wall time
** (issue 12, "Skip what a scene does not need"): a 256^3 volume with 10% of its
** 32^3 blocks occupied against the dense version of the same size (every block
** occupied by the same generator), four orbiting frames each, with the bit-true
** image and timing only. Prints both wall times and their ratio; target: the
** sparse volume at least 5x faster in both modes. A second part times the stages
** a scene disables (lighting off, a LUT that ignores the gradient) against the
** datapath's generic kernels (dp_options.generic_kernels), the same image.
*/
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "chips/volchip_datapath.h"
#include "tests/backend_frames.h"
#include "tests/bench/bench_clock.h"

#define N      256
#define B      32
#define NB     (N / B)
#define FRAMES 4

/* Is block (bx,by,bz) occupied? Sparse: the tenth of the blocks (51 of 512) with
** the smallest hash of their number, scattered through the volume. */
static bool occupied(int bx, int by, int bz, bool sparse)
{
    if (!sparse)
        return true;
    uint32_t h = (uint32_t)(bx + NB * (by + NB * bz)) * 2654435761u, below = 0;
    for (int i = 0; i < NB * NB * NB; i++)
        below += (uint32_t)i * 2654435761u < h;
    return below < (NB * NB * NB + 5) / 10;
}

/* Blobs and noise in the occupied blocks, zeros elsewhere. */
static uint8_t *make_volume(bool sparse, int *nocc)
{
    uint8_t *v = malloc((size_t)N * N * N);
    if (!v)
        return NULL;
    uint32_t seed = 777;
    bool occ[NB * NB * NB];
    *nocc = 0;
    for (int bz = 0; bz < NB; bz++)
        for (int by = 0; by < NB; by++)
            for (int bx = 0; bx < NB; bx++)
                *nocc += occ[bx + NB * (by + NB * bz)] = occupied(bx, by, bz, sparse);
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                seed = seed * 1664525u + 1013904223u;
                int val = 0;
                if (occ[(i / B) + NB * ((j / B) + NB * (k / B))]) {
                    double x = (i % B - 15.5) / 16.0, y = (j % B - 15.5) / 16.0, z = (k % B - 15.5) / 16.0;
                    val = 60 + (int)(120 * (1 - (x * x + y * y + z * z) / 3)) + (int)(seed >> 28);
                }
                v[i + N * (j + N * (size_t)k)] = (uint8_t)(val > 255 ? 255 : val);
            }
    return v;
}

static void setup_state(bool lighting)
{
    static float lut[65536 * 4];
    for (int e = 0; e < 65536; e++) {
        int raw = e >> 8;
        float *p = lut + 4 * e;
        p[0] = p[1] = p[2] = p[3] = 0;
        if (raw >= 40) {
            p[0] = 0.9f; p[1] = 0.7f; p[2] = (float)raw / 255.0f; p[3] = 0.02f + (float)raw / 4096.0f;
        }
    }
    vxVolumeSize(N, N, N);
    vxVolumeFormat(VX_INTENSITY8);
    vxLookupTable(65536, VX_FLOAT, lut);
    if (lighting) {
        vxEnable(VX_LIGHTING);
        vxEnable(VX_LIGHT0);
        float pos[4] = { 0.3f, 0.5f, 1.0f, 0.0f };
        vxLightfv(VX_LIGHT0, VX_POSITION, pos);
    }
    vxEnable(VX_BLEND);
    vxOrdering(VX_FRONT_TO_BACK);
    vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    vxClearColor(0, 0, 0, 0);
    vxViewport(0, 0, N, N);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-190, 190, -190, 190, -600, 600);
}

static void view(int f)
{
    vxMatrixMode(VX_MODELVIEW);
    vxLoadIdentity();
    vxRotated(-70, 1, 0, 0);
    vxRotated(f * 15.0, 0, 0, 1);
    vxTranslated(-127.5, -127.5, -127.5);
}

typedef struct result {
    double wall, sim;
    uint64_t processed;
} result;

/* FRAMES orbiting frames of the volume; the wall time of the frames alone. */
static int run(const char *mode, const char *fidelity, const VXUblocks *b, result *out)
{
    const char *set[] = { mode, fidelity, NULL };
    VXcontext *c = vxCreateContext("vis48xp", N, N, set);
    if (!c) {
        fprintf(stderr, "bench_occupancy: %s\n", vxCreateError());
        return 1;
    }
    vxMakeCurrent(c);
    setup_state(true);
    double t0 = bench_now();
    for (int f = 0; f < FRAMES; f++) {
        view(f);
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        vxDrawVolume(b->count, (const void *const *)b->blocks, b->actions, b->sizes);
        vxSwapBuffers();
    }
    vxFinish();
    out->wall = bench_now() - t0;
    if (vxGetError() != VX_NO_ERROR) {
        fprintf(stderr, "bench_occupancy: API error\n");
        return 1;
    }
    vx_backend *be = vx_context_backend(c);
    out->sim = 0;
    out->processed = 0;
    for (size_t i = 0; i < be_frame_count(be); i++) {
        double s = 0, p = 0;
        stats_get_f64(be_frame_stats_at(be, i), "summary.sim_time_s", &s);
        stats_get_f64(be_frame_stats_at(be, i), "summary.voxels_processed", &p);
        out->sim += s;
        out->processed += (uint64_t)p;
    }
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return 0;
}

/* The datapath alone on one frame of the dense volume, lit or not, specialised
** kernels or generic ones: wall ms per draw and the image's checksum. */
static double datapath_ms(const VXUblocks *b, bool lighting, bool generic, uint64_t *sum)
{
    VXcontext *c = vxCreateContext("vis48xp", N, N, NULL);
    if (!c)
        return -1;
    vxMakeCurrent(c);
    setup_state(lighting);
    view(1);
    vx_state st = *vx_context_state(c);
    st.block = B;
    vx_block_list bl = { b->count, (const void *const *)b->blocks, b->actions, b->sizes };
    dp_precision p;
    dp_precision_default(&p);
    dp_options o;
    memset(&o, 0, sizeof o);
    o.generic_kernels = generic;
    char err[256];
    raster_fb *fb = dp_fb_create(&p, N, N, err, sizeof err);
    double best = -1;
    for (int rep = 0; fb && rep < 2; rep++) {
        double t0 = bench_now();
        if (dp_render_volume(fb, &st, &bl, &p, &o, NULL, err, sizeof err) != VX_NO_ERROR) {
            fprintf(stderr, "bench_occupancy: %s\n", err);
            best = -1;
            break;
        }
        double t = (bench_now() - t0) * 1e3;
        best = best < 0 || t < best ? t : best;
    }
    *sum = 1469598103934665603ull;
    for (size_t i = 0; fb && i < (size_t)N * N * 4; i++)
        *sum = (*sum ^ fb->rgba[i]) * 1099511628211ull;
    rfb_destroy(fb);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return best;
}

/* The datapath's counting pass alone over the run's frames (dp_count_work), ms. */
static double count_ms(const VXUblocks *b)
{
    VXcontext *c = vxCreateContext("vis48xp", N, N, NULL);
    if (!c)
        return -1;
    vxMakeCurrent(c);
    setup_state(true);
    vx_block_list bl = { b->count, (const void *const *)b->blocks, b->actions, b->sizes };
    double t = 0;
    for (int f = 0; f < FRAMES; f++) {
        view(f);
        vx_state st = *vx_context_state(c);
        st.block = B;
        dp_work w;
        memset(&w, 0, sizeof w);
        double t0 = bench_now();
        if (dp_count_work(&st, &bl, NULL, &w, NULL, 0) != VX_NO_ERROR)
            t = -1e9;
        t += bench_now() - t0;
        dp_work_free(&w);
    }
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return t * 1e3;
}

int main(void)
{
    VXUblocks sb, db;
    int socc = 0, docc = 0;
    uint8_t *sv = make_volume(true, &socc), *dv = make_volume(false, &docc);
    if (!sv || !dv || vxuBuildBlocks(VX_INTENSITY8, N, N, N, sv, NULL, B, &sb) != VX_NO_ERROR ||
        vxuBuildBlocks(VX_INTENSITY8, N, N, N, dv, NULL, B, &db) != VX_NO_ERROR) {
        fprintf(stderr, "bench_occupancy: cannot build the volumes\n");
        return 1;
    }
    free(sv);
    free(dv);
    printf("bench_occupancy: 256^3 8-bit, %d of %d blocks occupied (%.1f%%) against all %d, %d frames"
           " orbiting, shaded\n", socc, NB * NB * NB, 100.0 * socc / (NB * NB * NB), docc, FRAMES);
    printf("  %-16s %12s %12s %8s %14s %14s\n", "mode", "sparse wall s", "dense wall s", "ratio",
           "sparse voxels", "dense voxels");
    const char *modes[3] = { "run.image=true", "run.image=false", "run.image=false" };
    const char *levels[3] = { "run.fidelity=detailed", "run.fidelity=detailed", "run.fidelity=block" };
    const char *names[3] = { "bit-true image", "timing only", "timing, block" };
    int below = 0;
    for (int m = 0; m < 3; m++) {
        result s, d;
        if (run(modes[m], levels[m], &sb, &s) || run(modes[m], levels[m], &db, &d))
            return 1;
        double r = d.wall / s.wall;
        printf("  %-16s %12.3f %12.3f %7.1fx %14llu %14llu   (target >= 5x)%s\n", names[m], s.wall,
               d.wall, r, (unsigned long long)s.processed, (unsigned long long)d.processed,
               r >= 5 ? "" : "  BELOW TARGET");
        below += r < 5;
    }
    printf("  timing only, the datapath's counting alone: sparse %.1f ms, dense %.1f ms (%d frames)\n",
           count_ms(&sb), count_ms(&db), FRAMES);
    /* Disabled stages: lighting off against lighting on, and each against the
    ** generic kernels (which run every stage's general form). */
    uint64_t c1, c2, c3, c4;
    double lit = datapath_ms(&db, true, false, &c1), lit_g = datapath_ms(&db, true, true, &c2);
    double unlit = datapath_ms(&db, false, false, &c3), unlit_g = datapath_ms(&db, false, true, &c4);
    printf("  disabled stages, dense volume, one image draw (datapath alone, best of 2):\n");
    printf("    lit %.1f ms (generic kernels %.1f ms, same image: %s); unlit %.1f ms (generic %.1f ms,"
           " same image: %s)\n", lit, lit_g, c1 == c2 ? "yes" : "NO", unlit, unlit_g,
           c3 == c4 ? "yes" : "NO");
    vxuFreeBlocks(&sb);
    vxuFreeBlocks(&db);
    (void)below;
    return 0;
}
