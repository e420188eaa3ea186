/*
** tests/install/counters_client.c -- a program built against the installed
** library only (pkg-config vxsim): it creates a vis48xp context, draws a volume
** for two frames, and prints the figures the simulator exists to report from the
** public counters. tests/test_install.c builds and runs it.
** Usage: counters_client [--list]   (--list: every counter of the last frame)
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <voxelator.h>

#define N 64

static double get(VXint frame, const char *name)
{
    VXcounter c;
    if (!vxGetCounterByName(frame, name, &c)) {
        fprintf(stderr, "no counter %s: %s\n", name, vxuErrorDetail());
        exit(1);
    }
    return c.d;
}

int main(int argc, char **argv)
{
    VXcontext *ctx = vxCreateContext("vis48xp", 128, 128, NULL);
    if (!ctx) {
        fprintf(stderr, "vxCreateContext: %s\n", vxCreateError());
        return 1;
    }
    vxMakeCurrent(ctx);
    unsigned char *vox = malloc((size_t)N * N * N);
    for (int i = 0; i < N * N * N; i++)
        vox[i] = (unsigned char)(40 + (i % N + 2 * (i / N % N) + 3 * (i / N / N)) % 100);
    VXUblocks b;
    if (vxuBuildBlocks(VX_INTENSITY8, N, N, N, vox, NULL, 32, &b) != VX_NO_ERROR)
        return 1;
    vxVolumeSize(N, N, N);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-48, 48, -48, 48, -200, 200);
    vxMatrixMode(VX_MODELVIEW);
    vxRotated(25, 1, 0.5, 0);
    vxTranslated(-31.5, -31.5, -31.5);
    vxViewport(0, 0, 128, 128);
    vxEnable(VX_BLEND);
    vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
    for (int f = 0; f < 2; f++) {
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
        vxSwapBuffers();
    }
    vxFinish();
    if (vxGetError() != VX_NO_ERROR) {
        fprintf(stderr, "error: %s\n", vxuErrorDetail());
        return 1;
    }
    printf("frames: %d\n", vxGetFrameCount());
    for (VXint f = 0; f < vxGetFrameCount(); f++) {
        VXcounter bn;
        vxGetCounterByName(f, "summary.bottleneck", &bn);
        printf("frame %d: simulated time %.9f s, voxels/s %.17g, cache misses %.0f, bus saturation %.17g,"
               " bottleneck %s\n", f, get(f, "summary.sim_time_s"), get(f, "summary.voxels_per_s"),
               get(f, "summary.cache.misses"), get(f, "summary.bus.saturated_fraction"), bn.s);
    }
    if (argc > 1 && strcmp(argv[1], "--list") == 0)
        for (VXint i = 0; i < vxGetCounterCount(VX_LAST_FRAME); i++) {
            VXcounter c;
            vxGetCounter(VX_LAST_FRAME, i, &c);
            printf("%s [%s] %s\n", c.name, c.unit, c.description);
        }
    vxuFreeBlocks(&b);
    free(vox);
    vxDestroyContext(ctx);
    return 0;
}
