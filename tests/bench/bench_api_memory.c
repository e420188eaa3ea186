/*
** bench_api_memory -- the API keeps no copy of the dataset: peak resident memory
** while rendering a 256 MiB volume (512^3, 16-bit) must stay within the dataset's
** size plus 64 MiB, on the reference machine and on the simulated board.
** Peak RSS is Linux's VmHWM, reset (clear_refs 5) just before each draw.
*/
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "api/voxelator.h"
#include "tests/bench/bench_clock.h"

static long status_kb(const char *key)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long v = -1;
    size_t n = strlen(key);
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, key, n) == 0) { v = atol(line + n + 1); break; }
    if (f) fclose(f);
    return v;
}

static int reset_peak(void)
{
    FILE *f = fopen("/proc/self/clear_refs", "w");
    if (!f) return 0;
    int ok = fputs("5", f) >= 0;
    return fclose(f) == 0 && ok;
}

int main(void)
{
    const int n = 512, W = 128, H = 128;
    const char *machines[] = {"reference", "vis48xp"};
    int failed = 0;
    for (int m = 0; m < 2; m++) {
        VXcontext *ctx = vxCreateContext(machines[m], W, H, NULL);
        if (!ctx) { fprintf(stderr, "bench_api_memory: %s\n", vxCreateError()); return 1; }
        vxMakeCurrent(ctx);
        VXint B = 32;
        vxGetIntegerv(VX_BLOCK_SIZE, &B);
        int nb = (n + B - 1) / B, count = nb * nb * nb;
        void **blocks = calloc((size_t)count, sizeof *blocks);
        VXenum *actions = malloc((size_t)count * sizeof *actions);
        VXsizei *sizes = malloc((size_t)count * sizeof *sizes);
        size_t dataset = 0;
        for (int b = 0; b < count && blocks && actions && sizes; b++) {
            size_t bytes = vxuBlockBytes(VX_INTENSITY16, n, n, n, B, b);
            uint16_t *p = malloc(bytes);
            if (!p) { fprintf(stderr, "bench_api_memory: out of memory\n"); return 1; }
            int bx = b % nb, by = (b / nb) % nb, bz = b / (nb * nb);
            size_t nv = bytes / 2;
            for (size_t i = 0; i < nv; i++)        /* a smooth, dense field */
                p[i] = (uint16_t)(20000 + 15000 * sin(0.01 * (bx * B + (int)(i % B)) + 0.013 * (by * B) + 0.017 * bz * B));
            blocks[b] = p;
            actions[b] = VX_RENDER_UNCOMPRESSED;
            sizes[b] = (VXsizei)bytes;
            dataset += bytes;
        }
        float *lut = malloc(65536 * 4 * sizeof(float));
        for (int i = 0; i < 65536; i++) {
            lut[4 * i] = lut[4 * i + 1] = lut[4 * i + 2] = (float)(i / 65535.0);
            lut[4 * i + 3] = (float)(0.02 * i / 65535.0);
        }
        vxVolumeFormat(VX_INTENSITY16);
        vxVolumeSize(n, n, n);
        vxLookupTable(65536, VX_FLOAT, lut);
        vxMatrixMode(VX_PROJECTION);
        vxOrtho(-1, n, -1, n, -2.0 * n, 2.0 * n);
        vxEnable(VX_BLEND);
        vxBlendFunc(VX_ONE, VX_ONE_MINUS_SRC_ALPHA);
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        long before = status_kb("VmRSS");
        int reset = reset_peak();
        double t0 = bench_now();
        vxDrawVolume(count, (const void *const *)blocks, actions, sizes);
        vxSwapBuffers();
        double t1 = bench_now();
        VXenum e = vxGetError();
        long peak = status_kb("VmHWM");
        double extra_mib = (peak - before) / 1024.0;
        printf("%-9s dataset %.1f MiB, RSS before draw %.1f MiB, peak during draw %.1f MiB: "
               "%.1f MiB above (bound 64 MiB)%s, %.2f s, %s\n",
               machines[m], dataset / 1048576.0, before / 1024.0, peak / 1024.0, extra_mib,
               reset ? "" : " [peak not resettable: lifetime peak]", t1 - t0, vxErrorString(e));
        if (e != VX_NO_ERROR || extra_mib > 64) failed = 1;
        for (int b = 0; b < count; b++) free(blocks[b]);
        free(blocks); free(actions); free(sizes); free(lut);
        vxDestroyContext(ctx);
    }
    printf("api memory: %s\n", failed ? "FAIL" : "PASS (no copy of the dataset)");
    return failed;
}
