/*
** tests/bench/bench_frames.c -- how fast the simulator runs the board: wall time
** and real-time factor (simulated seconds per wall-clock second) for a 256^3
** shaded CT-like head, built procedurally here, orbiting over a few frames; once
** with the full bit-true image and once timing only (run.image=false), side by
** side. Targets: >= 0.2x real time with the image, >= 20x timing only.
*/
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tests/backend_frames.h"
#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "chips/volchip_datapath.h"
#include "driver/vis48xp/machine.h"
#include "sim/cmd/scenes.h"
#include "sim/stats.h"
#include "tests/bench/bench_clock.h"

#define N 256
#define FRAMES 6

/* A head: skin over skull over brain with ventricles, air around it, a little
** deterministic texture so gradients and shading have something to show. */
static uint8_t *make_head(void)
{
    uint8_t *v = malloc((size_t)N * N * N);
    if (!v)
        return NULL;
    uint32_t seed = 12345;
    for (int k = 0; k < N; k++)
        for (int j = 0; j < N; j++)
            for (int i = 0; i < N; i++) {
                double x = (i - 127.5) / 100.0, y = (j - 127.5) / 115.0, z = (k - 127.5) / 95.0;
                double r = sqrt(x * x + y * y + z * z);
                seed = seed * 1664525u + 1013904223u;
                int noise = (int)(seed >> 28) - 8;
                int val = 0;
                if (r < 0.80) {
                    double vx = (i - 118) / 14.0, vy = (j - 140) / 30.0, vz = (k - 127.5) / 10.0;
                    bool ventricle = vx * vx + vy * vy + vz * vz < 1 ||
                                     ((i - 137) / 14.0) * ((i - 137) / 14.0) + vy * vy + vz * vz < 1;
                    val = ventricle ? 35 : 100 + (int)(12 * sin(i * 0.21) * cos(j * 0.17)) + noise;
                } else if (r < 0.90) {
                    val = 210 + noise;                 /* skull */
                } else if (r < 0.97) {
                    val = 60 + noise / 2;              /* skin and fat */
                }
                v[i + N * (j + N * (size_t)k)] = (uint8_t)(val < 0 ? 0 : val > 255 ? 255 : val);
            }
    return v;
}

static void setup_state(void)
{
    static float lut[65536 * 4];
    for (int e = 0; e < 65536; e++) {
        int raw = e >> 8;
        float *p = lut + 4 * e;
        p[0] = p[1] = p[2] = p[3] = 0;
        if (raw >= 180) {           /* bone */
            p[0] = 1.0f; p[1] = 0.95f; p[2] = 0.85f; p[3] = 0.5f;
        } else if (raw >= 85) {     /* brain */
            p[0] = 0.9f; p[1] = 0.6f; p[2] = 0.55f; p[3] = 0.04f;
        } else if (raw >= 45) {     /* skin */
            p[0] = 0.9f; p[1] = 0.7f; p[2] = 0.6f; p[3] = 0.015f;
        }
    }
    vxVolumeSize(N, N, N);
    vxVolumeFormat(VX_INTENSITY8);
    vxLookupTable(65536, VX_FLOAT, lut);
    vxEnable(VX_LIGHTING);
    vxEnable(VX_LIGHT0);
    float pos[4] = { 0.3f, 0.5f, 1.0f, 0.0f };
    vxLightfv(VX_LIGHT0, VX_POSITION, pos);
    vxEnable(VX_BLEND);
    vxOrdering(VX_FRONT_TO_BACK);
    vxBlendFunc(VX_ONE_MINUS_DST_ALPHA, VX_ONE);
    vxClearColor(0, 0, 0, 0);
    vxViewport(0, 0, N, N);
    vxMatrixMode(VX_PROJECTION);
    vxLoadIdentity();
    vxOrtho(-190, 190, -190, 190, -600, 600);
}

typedef struct result {
    double wall, sim;
    uint64_t checksum;
    char bottleneck[160];
} result;

/* What is drawn: the bench's own head (blocks), or a built-in scene (scene). */
typedef struct workload {
    const VXUblocks *blocks;
    const char      *scene;
    int              w, h, frames;
} workload;

static int run(const char *mode, const workload *wl, result *out)
{
    const char *set[] = { mode, NULL };
    VXcontext *c = vxCreateContext("vis48xp", wl->w, wl->h, set);
    if (!c) {
        fprintf(stderr, "bench: %s\n", vxCreateError());
        return 1;
    }
    vxMakeCurrent(c);
    vxs_scene *sc = NULL;
    if (wl->scene) {
        char err[256];
        sc = vxs_scene_create(wl->scene, 1, err, sizeof err);
        if (!sc) {
            fprintf(stderr, "bench: scene %s: %s\n", wl->scene, err);
            return 1;
        }
    } else {
        setup_state();
    }
    const VXUblocks *b = wl->blocks;
    double t0 = bench_now();
    for (int f = 0; f < wl->frames; f++) {
        if (sc) {
            vxs_scene_frame(sc, f, wl->frames);
        } else {
            vxMatrixMode(VX_MODELVIEW);
            vxLoadIdentity();
            vxRotated(-70, 1, 0, 0);
            vxRotated(f * 15.0, 0, 0, 1);
            vxTranslated(-127.5, -127.5, -127.5);
            vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
            vxDrawVolume(b->count, (const void *const *)b->blocks, b->actions, b->sizes);
        }
        vxSwapBuffers();
    }
    vxFinish();
    out->wall = bench_now() - t0;
    vxs_scene_destroy(sc);
    if (vxGetError() != VX_NO_ERROR) {
        fprintf(stderr, "bench: API error\n");
        return 1;
    }
    vx_backend *be = vx_context_backend(c);
    out->sim = 0;
    for (size_t i = 0; i < be_frame_count(be); i++) {
        double s = 0;
        stats_get_f64(be_frame_stats_at(be, i), "summary.sim_time_s", &s);
        out->sim += s;
    }
    const char *bn = stats_get_str(be_frame_stats(be), "summary.bottleneck");
    snprintf(out->bottleneck, sizeof out->bottleneck, "%s", bn ? bn : "?");
    size_t np = (size_t)wl->w * (size_t)wl->h * 4;
    uint8_t *img = malloc(np);
    if (img)
        vxReadPixels(0, 0, wl->w, wl->h, VX_RGBA, VX_UNSIGNED_BYTE, img);
    out->checksum = 1469598103934665603ull;
    for (size_t i = 0; img && i < np; i++)
        out->checksum = (out->checksum ^ img[i]) * 1099511628211ull;
    free(img);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return 0;
}

/* The two runs side by side, against the targets. */
static void report(const result *img, const result *tim)
{
    double rtf_img = img->sim / img->wall, rtf_tim = tim->sim / tim->wall;
    printf("  %-22s %10s %12s %14s\n", "mode", "wall s", "simulated s", "real-time x");
    printf("  %-22s %10.3f %12.4f %14.3f   (target >= 0.2)%s\n", "bit-true image", img->wall, img->sim,
           rtf_img, rtf_img >= 0.2 ? "" : "  BELOW TARGET");
    printf("  %-22s %10.3f %12.4f %14.3f   (target >= 20)%s\n", "timing only", tim->wall, tim->sim,
           rtf_tim, rtf_tim >= 20 ? "" : "  BELOW TARGET");
    printf("  timing-only / image speed ratio: %.1fx; same simulated time: %s\n",
           img->wall / tim->wall, img->sim == tim->sim ? "yes" : "NO");
    printf("  last frame's bottleneck: %s; image checksum %016llx\n", img->bottleneck,
           (unsigned long long)img->checksum);
}

/* Breakdown of the timing-only frame: the datapath's counting pass alone
** (dp_count_work on each frame's state), in ms per frame; < 0 on an error. */
static double count_alone_ms(const VXUblocks *b)
{
    const char *set[] = { "run.image=false", NULL };
    VXcontext *c = vxCreateContext("vis48xp", N, N, set);
    if (!c)
        return -1;
    vxMakeCurrent(c);
    setup_state();
    vx_block_list bl = { b->count, (const void *const *)b->blocks, b->actions, b->sizes };
    double t = 0;
    bool ok = true;
    for (int f = 0; f < FRAMES && ok; f++) {
        vxMatrixMode(VX_MODELVIEW);
        vxLoadIdentity();
        vxRotated(-70, 1, 0, 0);
        vxRotated(f * 15.0, 0, 0, 1);
        vxTranslated(-127.5, -127.5, -127.5);
        vx_state st = *vx_context_state(c);
        st.block = 32;                  /* the blocks' edge, as the driver draws them */
        dp_work w;
        memset(&w, 0, sizeof w);
        double t0 = bench_now();
        ok = dp_count_work(&st, &bl, NULL, &w, NULL, 0) == VX_NO_ERROR;
        t += bench_now() - t0;
        dp_work_free(&w);
    }
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return ok ? t / FRAMES * 1e3 : -1;
}

int main(void)
{
    double tb = bench_now();
    uint8_t *head = make_head();
    VXUblocks b;
    if (!head || vxuBuildBlocks(VX_INTENSITY8, N, N, N, head, NULL, 32, &b) != VX_NO_ERROR) {
        fprintf(stderr, "bench: cannot build the head\n");
        return 1;
    }
    free(head);
    printf("bench_frames: 256^3 CT-like head (8-bit, shaded, front to back), %d frames orbiting,"
           " volume built in %.2f s\n", FRAMES, bench_now() - tb);
    result img, tim;
    workload wl = { &b, NULL, N, N, FRAMES };
    if (run("run.image=true", &wl, &img) || run("run.image=false", &wl, &tim))
        return 1;
    report(&img, &tim);
    double cms = count_alone_ms(&b);
    printf("  timing-only frame %.2f ms wall: datapath counting alone %.2f ms, the rest %.2f ms\n",
           tim.wall / FRAMES * 1e3, cms, tim.wall / FRAMES * 1e3 - cms);
    vxuFreeBlocks(&b);
    /* the default experiment, as `make run` runs it: the scene's default frame count */
    const vxs_scene_info *hi = vxs_scene_find("head");
    if (!hi)
        return 1;
    workload hw = { NULL, "head", hi->width, hi->height, hi->frames };
    printf("bench_frames: vxsim's default scene `head` (%dx%d), %d frames orbiting\n", hw.w, hw.h,
           hw.frames);
    if (run("run.image=true", &hw, &img) || run("run.image=false", &hw, &tim))
        return 1;
    report(&img, &tim);
    return 0;
}
