/*
** tests/install/toy_machine.c -- docs/architecture.md's "Adding a machine",
** followed for real, outside the tree: a machine built only through the installed
** headers (api/vx_backend.h, api/vx_machine.h, sim/frames.h, sim/stats.h),
** registered under the name "toy", drawn through the public API, and reporting
** its counters through it. tests/test_install.c builds and runs it.
**
** The toy board has one chip that processes `rate` voxels per second (setting
** toy.rate=N, default 1e8) and skips VX_SKIP blocks; every call completes at once,
** so each frame closes at its vxSwapBuffers.
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <voxelator.h>
#include <api/vx_backend.h>
#include <api/vx_machine.h>
#include <sim/frames.h>
#include <sim/stats.h>

typedef struct toy_frame {
    double   busy_s;                /* the chip's time on this frame's draws */
    uint64_t voxels, skipped, draws;
} toy_frame;

typedef struct toy {
    vx_backend  base;
    sim_ledger *frames;
    double      rate;               /* voxels per second */
    char        msg[128];
} toy;

static void toy_open(void *owner, sim_frame *f) { (void)owner; (void)f; }
static void toy_reset(void *owner) { (void)owner; }

/* The frame's report: the same summary keys as every timed machine. */
static void toy_report(void *owner, sim_frame *f, stats *s)
{
    (void)owner;
    const toy_frame *t = f->info;
    stats_set_u64(s, "summary.frame", f->number, "count", "frame number, from 0");
    stats_set_f64(s, "summary.sim_time_s", t->busy_s, "s", "simulated time of the frame");
    stats_set_f64(s, "summary.voxels_per_s", t->busy_s > 0 ? (double)t->voxels / t->busy_s : 0,
                  "voxels/s", "voxels processed per simulated second");
    stats_set_u64(s, "summary.voxels_processed", t->voxels, "voxels", "voxels the chip processed");
    stats_set_u64(s, "summary.voxels_skipped", t->skipped, "voxels", "voxels of VX_SKIP blocks");
    stats_set_u64(s, "summary.draws", t->draws, "count", "vxDrawVolume calls");
    stats_set_str(s, "summary.bottleneck", t->busy_s > 0 ? "toy chip" : "none (idle)",
                  "the resource with the highest busy fraction");
    stats_set_f64(s, "chips.toy0.busy_frac", t->busy_s > 0 ? 1.0 : 0.0, "fraction", "busy fraction");
}

static const sim_ledger_ops toy_ledger = { sizeof(toy_frame), toy_open, toy_report, toy_reset };

static void toy_destroy(vx_backend *b)
{
    sim_ledger_destroy(((toy *)b)->frames);
    free(b);
}

static void toy_caps(vx_backend *b, vx_caps *out)
{
    (void)b;
    memset(out, 0, sizeof *out);
    out->renderer = "toy board (one chip)";
    out->block = 16;
    out->lut_size = 65536;
    out->max_volume_dim = 1024;
    out->max_volume_voxels = (int64_t)1 << 30;
    out->max_viewport[0] = out->max_viewport[1] = 1024;
    out->timing_only = true;        /* it computes no image */
}

static VXenum toy_draw_volume(vx_backend *b, const vx_state *s, const vx_block_list *bl)
{
    toy *t = (toy *)b;
    sim_frame *f = sim_ledger_issuing(t->frames);
    toy_frame *tf = f->info;
    uint64_t per = (uint64_t)s->block * s->block * s->block;
    for (int i = 0; i < bl->count; i++) {
        if (bl->action[i] == VX_SKIP)
            tf->skipped += per;
        else
            tf->voxels += per;
    }
    tf->draws++;
    tf->busy_s = (double)tf->voxels / t->rate;
    return VX_NO_ERROR;
}

static VXenum toy_end_frame(vx_backend *b)
{
    return sim_ledger_swap(((toy *)b)->frames) ? VX_NO_ERROR : VX_OUT_OF_MEMORY;
}

static VXenum toy_finish(vx_backend *b) { (void)b; return VX_NO_ERROR; }
static const char *toy_message(vx_backend *b) { return ((toy *)b)->msg; }
static size_t toy_frame_count(vx_backend *b) { return sim_ledger_count(((toy *)b)->frames); }
static const struct stats *toy_frame_stats(vx_backend *b, size_t i)
{
    return sim_ledger_at(((toy *)b)->frames, i);
}
static void toy_set_callback(vx_backend *b, vx_frame_fn fn, void *ctx)
{
    sim_ledger_set_callback(((toy *)b)->frames, fn, ctx);
}

static const vx_backend_ops toy_ops = {
    .abi = VX_BACKEND_ABI, .size = sizeof(vx_backend_ops), .name = "toy",
    .capabilities = VX_BACKEND_CAP_TIMED,
    .destroy = toy_destroy, .caps = toy_caps, .draw_volume = toy_draw_volume,
    .end_frame = toy_end_frame, .finish = toy_finish, .last_message = toy_message,
    .frame_count = toy_frame_count, .frame_stats = toy_frame_stats,
    .set_frame_callback = toy_set_callback,
};

static vx_backend *toy_create(const vx_machine_desc *d, const char *ini, int w, int h,
                              const char *const *settings, char *err, size_t errlen)
{
    (void)d; (void)w; (void)h;
    if (ini) {
        snprintf(err, errlen, "toy: takes no INI file");
        return NULL;
    }
    double rate = 1e8;
    for (size_t i = 0; settings && settings[i]; i++) {
        if (sscanf(settings[i], "toy.rate=%lf", &rate) != 1 || !(rate > 0 && rate < 1e15)) {
            snprintf(err, errlen, "toy: setting \"%s\": the only setting is toy.rate=N (voxels/s, > 0)",
                     settings[i]);
            return NULL;
        }
    }
    toy *t = calloc(1, sizeof *t);
    if (!t || !(t->frames = sim_ledger_create(&toy_ledger, t, 16))) {
        free(t);
        snprintf(err, errlen, "toy: out of memory");
        return NULL;
    }
    t->base.ops = &toy_ops;
    t->rate = rate;
    return &t->base;
}

static const vx_machine_desc toy_machine = {
    "toy", "a one-chip toy board built outside the tree", NULL, NULL, toy_create, NULL
};

int main(void)
{
    char err[256];
    if (!vx_machine_register(&toy_machine, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    const char *sets[] = { "toy.rate=2e8", NULL };
    VXcontext *c = vxCreateContext("toy", 64, 64, sets);
    if (!c) {
        fprintf(stderr, "vxCreateContext: %s\n", vxCreateError());
        return 1;
    }
    vxMakeCurrent(c);
    vxVolumeSize(64, 64, 64);
    static unsigned char vox[64 * 64 * 64];
    VXUblocks b;
    if (vxuBuildBlocks(VX_INTENSITY8, 64, 64, 64, vox, NULL, 16, &b) != VX_NO_ERROR) {
        fprintf(stderr, "vxuBuildBlocks: %s\n", vxuErrorDetail());
        return 1;
    }
    for (int f = 0; f < 3; f++) {
        b.actions[f] = VX_SKIP;     /* frame f skips f + 1 blocks */
        vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
        vxSwapBuffers();
    }
    vxFinish();
    if (vxGetError() != VX_NO_ERROR) {
        fprintf(stderr, "error: %s\n", vxuErrorDetail());
        return 1;
    }
    printf("machine: %s (%s)\n", vxGetString(VX_RENDERER), vxIsEnabled(VX_TIMING_ONLY) ? "timing only" : "image");
    printf("frames: %d\n", vxGetFrameCount());
    for (VXint f = 0; f < vxGetFrameCount(); f++) {
        VXcounter t, v, s, bn;
        vxGetCounterByName(f, "summary.sim_time_s", &t);
        vxGetCounterByName(f, "summary.voxels_processed", &v);
        vxGetCounterByName(f, "summary.voxels_skipped", &s);
        vxGetCounterByName(f, "summary.bottleneck", &bn);
        printf("frame %d: %.9f %s, %llu voxels processed, %llu skipped, bottleneck %s\n", f, t.d, t.unit,
               v.u, s.u, bn.s);
    }
    vxuFreeBlocks(&b);
    vxDestroyContext(c);
    return 0;
}
