/*
** tests/test_capture_replay.c -- capture and replay end to end, with the five
** sample applications (traces/apps/, each included here with their main() left
** out): every checked-in trace replays on the reference to its stored images
** bit for bit, and on the simulated board ("vis48xp", run.image=true) to the
** image and statistics of a live run of the same application in this process.
** Also: capturing changes nothing the program sees; VX_TRACE at start-up and a
** crash mid-run; vxBeginCapture on a context already in use (the snapshot,
** recording the exact machine and settings);
** frame ranges and `cut` carrying state over; capture from two threads; the
** replay re-blocking for another block edge; and the vxtrace command.
** Run from the repository root (the traces are read from traces/).
*/
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <libgen.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/backend_frames.h"
#include "api/vx_backend.h"
#include "driver/vis48xp/report.h"
#include "sim/stats.h"
#include "traces/replay.h"
#include "traces/trace_format.h"

#define TRACE_APP_NO_MAIN
#include "traces/apps/ct_viewer.c"
#include "traces/apps/classify_edit.c"
#include "traces/apps/mip_angio.c"
#include "traces/apps/mixed_geometry.c"
#include "traces/apps/partial_skip.c"

enum { MAX_FRAMES = 8 };

/* ---- the applications behind one interface ---- */

/* traces/capture.c's recorder (what it installs). */
extern const vx_capture_recorder vx_trace_recorder;

static VXenum ctv_setup_v(void *a) { return ctv_setup(a); }
static VXenum ctv_frame_v(void *a, int n, int nf, uint8_t *p) { return ctv_frame(a, n, nf, p); }
static void ctv_free_v(void *a) { ctv_free(a); }
static VXenum cle_setup_v(void *a) { return cle_setup(a); }
static VXenum cle_frame_v(void *a, int n, int nf, uint8_t *p) { return cle_frame(a, n, nf, p); }
static void cle_free_v(void *a) { cle_free(a); }
static VXenum mip_setup_v(void *a) { return mip_setup(a); }
static VXenum mip_frame_v(void *a, int n, int nf, uint8_t *p) { return mip_frame(a, n, nf, p); }
static void mip_free_v(void *a) { mip_free(a); }
static VXenum mxg_setup_v(void *a) { return mxg_setup(a); }
static VXenum mxg_frame_v(void *a, int n, int nf, uint8_t *p) { return mxg_frame(a, n, nf, p); }
static void mxg_free_v(void *a) { mxg_free(a); }
static VXenum psk_setup_v(void *a) { return psk_setup(a); }
static VXenum psk_frame_v(void *a, int n, int nf, uint8_t *p) { return psk_frame(a, n, nf, p, NULL); }
static void psk_free_v(void *a) { psk_free(a); }

typedef struct app_desc {
    const char *name;           /* traces/<name>.vxt */
    int         w, h, frames;
    size_t      size;
    VXenum    (*setup)(void *);
    VXenum    (*frame)(void *, int, int, uint8_t *);
    void      (*release)(void *);
} app_desc;

static const app_desc apps[] = {
    { "ct_viewer", CTV_W, CTV_H, CTV_FRAMES, sizeof(ctv_app), ctv_setup_v, ctv_frame_v, ctv_free_v },
    { "classify_edit", CLE_W, CLE_H, CLE_FRAMES, sizeof(cle_app), cle_setup_v, cle_frame_v, cle_free_v },
    { "mip_angio", MIP_W, MIP_H, MIP_FRAMES, sizeof(mip_app), mip_setup_v, mip_frame_v, mip_free_v },
    { "mixed_geometry", MXG_W, MXG_H, MXG_FRAMES, sizeof(mxg_app), mxg_setup_v, mxg_frame_v, mxg_free_v },
    { "partial_skip", PSK_W, PSK_H, PSK_FRAMES, sizeof(psk_app), psk_setup_v, psk_frame_v, psk_free_v },
};
#define NAPPS (sizeof apps / sizeof apps[0])

static const char *const board_set[] = { "run.image=true", NULL };
static char tmp_dir[256];
static char build_dir[512];     /* where the vxtrace command is, from argv[0] */

static const char *tmp_path(const char *name)
{
    static char buf[4][512];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmp_dir, name);
    return buf[k];
}

/* ---- what a run saw, frame by frame ---- */

typedef struct run_log {
    int      frames;
    int      w[MAX_FRAMES], h[MAX_FRAMES];
    uint8_t *img[MAX_FRAMES];   /* the drawable after each vxSwapBuffers */
    char    *stats[MAX_FRAMES]; /* the board's frame statistics as CSV, wall clock left out */
    uint64_t ctx[MAX_FRAMES];
    VXcontext *last;            /* the context of the last frame */
} run_log;

static void log_free(run_log *l)
{
    for (int k = 0; k < MAX_FRAMES; k++) {
        free(l->img[k]);
        free(l->stats[k]);
    }
    memset(l, 0, sizeof *l);
}

/* A frame's statistics as CSV, minus what depends on the host's speed. */
static char *stats_text(const stats *st)
{
    char *buf = NULL, *line = NULL;
    size_t n = 0, cap = 0;
    FILE *f = open_memstream(&buf, &n);
    assert_non_null(f);
    stats_write_csv(st, f);
    fclose(f);
    char *out = malloc(n + 1);
    assert_non_null(out);
    size_t o = 0;
    FILE *in = fmemopen(buf, n, "r");
    assert_non_null(in);
    ssize_t len;
    while ((len = getline(&line, &cap, in)) > 0)
        if (!strstr(line, "wall") && !strstr(line, "real_time")) {
            memcpy(out + o, line, (size_t)len);
            o += (size_t)len;
        }
    out[o] = '\0';
    fclose(in);
    free(line);
    free(buf);
    return out;
}

static void log_frame(run_log *l, VXcontext *ctx)
{
    assert_true(l->frames < MAX_FRAMES);
    int k = l->frames++;
    l->img[k] = trace_replay_read_image(ctx, &l->w[k], &l->h[k]);
    assert_non_null(l->img[k]);
    l->ctx[k] = vx_context_id(ctx);
    l->last = ctx;
}

/* The board closes frames as its simulation finishes them, which may be after
** the next frame has begun: finish, then take every closed frame's figures. */
static void log_stats(run_log *l)
{
    vx_backend *be = vx_context_backend(l->last);
    if (!drv_is_backend(be))
        return;
    VXcontext *saved = vxGetCurrentContext();
    vxMakeCurrent(l->last);
    vxFinish();
    vxMakeCurrent(saved);
    size_t n = be_frame_count(be);
    assert_int_equal(n, (size_t)l->frames);
    for (size_t k = 0; k < n && k < MAX_FRAMES; k++)
        l->stats[k] = stats_text(be_frame_stats_at(be, k));
}

/* Runs frames [0, frames) of an application live; capture: NULL or a trace path. */
static void live_run(const app_desc *a, const char *machine, const char *const *set, int frames,
                     const char *capture, run_log *l)
{
    memset(l, 0, sizeof *l);
    if (capture)
        assert_int_equal(vxBeginCapture(capture), VX_NO_ERROR);
    VXcontext *ctx = vxCreateContext(machine, a->w, a->h, set);
    if (!ctx)
        fail_msg("%s on %s: %s", a->name, machine, vxCreateError());
    void *app = calloc(1, a->size);
    assert_non_null(app);
    assert_int_equal(a->setup(app), VX_NO_ERROR);
    uint8_t *rgba = malloc((size_t)a->w * (size_t)a->h * 4);
    assert_non_null(rgba);
    for (int f = 0; f < frames; f++) {
        assert_int_equal(a->frame(app, f, a->frames, rgba), VX_NO_ERROR);
        log_frame(l, ctx);
    }
    free(rgba);
    log_stats(l);
    a->release(app);
    free(app);
    vxDestroyContext(ctx);
    if (capture)
        assert_int_equal(vxEndCapture(), VX_NO_ERROR);
}

/* ---- replaying into a chosen machine ---- */

typedef struct replay_cfg {
    trace_replay      *tr;
    const char        *machine;     /* NULL: the reference at the capture's block edge */
    const char *const *set;
    run_log           *log;
    int                first_frame; /* the trace frame log entry 0 stands for */
} replay_cfg;

static VXcontext *rp_cfg_create(void *arg, const char *machine, int w, int h, const char *const *set)
{
    replay_cfg *c = arg;
    (void)machine;
    (void)set;
    if (c->machine)
        return vxCreateContext(c->machine, w, h, c->set);
    char s[40];
    snprintf(s, sizeof s, "reference.block=%d", trace_replay_capture_block(c->tr));
    const char *sets[2] = { s, NULL };
    return vxCreateContext("reference", w, h, trace_replay_capture_block(c->tr) ? sets : NULL);
}

static void rp_cfg_frame(void *arg, VXcontext *ctx, int frame)
{
    replay_cfg *c = arg;
    assert_int_equal(frame, c->first_frame + c->log->frames);
    log_frame(c->log, ctx);
}

static trace_replay *open_replay(const char *path)
{
    char err[800];
    trace_replay *tr = trace_replay_open(path, err, sizeof err);
    if (!tr)
        fail_msg("%s (regenerate the sample traces with tools/make-traces.sh)", err);
    return tr;
}

static void replay_log(trace_replay *tr, const char *machine, const char *const *set, int first,
                       int last, run_log *l, trace_replay_report *rep)
{
    memset(l, 0, sizeof *l);
    replay_cfg c = { tr, machine, set, l, first };
    trace_replay_callbacks cb = { rp_cfg_create, rp_cfg_frame, &c };
    char err[800];
    if (!trace_replay_run(tr, first, last, &cb, err, sizeof err))
        fail_msg("%s", err);
    if (l->last)
        log_stats(l);       /* the replay keeps its contexts until closed */
    if (rep)
        *rep = *trace_replay_last_report(tr);
}

static void assert_same_frames(const char *what, const run_log *a, const run_log *b, int a0, int b0,
                               int n)
{
    for (int k = 0; k < n; k++) {
        const uint8_t *x = a->img[a0 + k], *y = b->img[b0 + k];
        if (a->w[a0 + k] != b->w[b0 + k] || a->h[a0 + k] != b->h[b0 + k] ||
            memcmp(x, y, (size_t)a->w[a0 + k] * (size_t)a->h[a0 + k] * 4) != 0)
            fail_msg("%s: frame %d: images differ (if an application changed, rerun "
                     "tools/make-traces.sh)", what, k);
        const char *s = a->stats[a0 + k], *t = b->stats[b0 + k];
        if ((s == NULL) != (t == NULL) || (s && strcmp(s, t) != 0))
            fail_msg("%s: frame %d: statistics differ:\n--- live\n%s\n--- replay\n%s", what, k,
                     s ? s : "(none)", t ? t : "(none)");
    }
}

/* ---- processes started with VX_TRACE (first: no context may exist yet) ---- */

static void child_app(const char *path, int frames, bool crash)
{
    setenv("VX_TRACE", path, 1);
    setenv("VX_TRACE_IMAGES", "1", 1);
    const app_desc *a = &apps[0];
    VXcontext *ctx = vxCreateContext("reference", a->w, a->h, NULL);
    if (!ctx)
        _exit(10);
    ctv_app app;
    if (ctv_setup(&app) != VX_NO_ERROR)
        _exit(11);
    for (int f = 0; f < frames; f++)
        if (ctv_frame(&app, f, a->frames, NULL) != VX_NO_ERROR)
            _exit(12);
    if (crash) {
        /* Half a frame more, then the process dies without closing the trace. */
        vxClear(VX_COLOR_BUFFER_BIT);
        vxDrawVolume(app.blocks.count, (const void *const *)app.blocks.blocks, app.blocks.actions,
                     app.blocks.sizes);
        _exit(0);
    }
    ctv_free(&app);
    vxDestroyContext(ctx);
    exit(0);                        /* the recorder closes the trace at exit */
}

static void run_child(const char *path, int frames, bool crash)
{
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0)
        child_app(path, frames, crash);
    int status = 0;
    assert_int_equal(waitpid(pid, &status, 0), pid);
    assert_true(WIFEXITED(status));
    assert_int_equal(WEXITSTATUS(status), 0);
}

static void test_env_capture_and_crash(void **state)
{
    (void)state;
    run_child(tmp_path("env.vxt"), 2, false);
    run_child(tmp_path("crash.vxt"), 2, true);
    trace_replay *tr = open_replay(tmp_path("env.vxt"));
    const trace_info *in = trace_replay_info(tr);
    assert_true(in->complete);
    assert_int_equal(in->frames, 2);
    assert_int_equal(in->images, 2);
    run_log l;
    trace_replay_report rep;
    replay_log(tr, NULL, NULL, 0, -1, &l, &rep);
    for (int k = 0; k < 2; k++) {
        int w, h;
        const uint8_t *img;
        assert_true(trace_replay_frame_image(tr, k, &w, &h, &img));
        assert_memory_equal(img, l.img[k], (size_t)w * (size_t)h * 4);
    }
    assert_int_equal(rep.mismatches, 0);
    log_free(&l);
    trace_replay_close(tr);
    /* The crashed one: readable up to its last complete frame, and says so. */
    tr = open_replay(tmp_path("crash.vxt"));
    in = trace_replay_info(tr);
    printf("crashed capture: %s\n", in->warning);
    assert_false(in->complete);
    assert_int_equal(in->frames, 2);
    assert_non_null(strstr(in->warning, "readable up to frame 1"));
    assert_non_null(strstr(in->warning, "offset "));
    replay_log(tr, NULL, NULL, 0, -1, &l, &rep);
    assert_int_equal(l.frames, 2);
    for (int k = 0; k < 2; k++) {
        int w, h;
        const uint8_t *img;
        assert_true(trace_replay_frame_image(tr, k, &w, &h, &img));
        assert_memory_equal(img, l.img[k], (size_t)w * (size_t)h * 4);
    }
    log_free(&l);
    trace_replay_close(tr);
}

/* ---- the checked-in traces ---- */

static void test_reference_bit_exact(void **state)
{
    (void)state;
    for (size_t k = 0; k < NAPPS; k++) {
        const app_desc *a = &apps[k];
        char path[256];
        snprintf(path, sizeof path, "traces/%s.vxt", a->name);
        trace_replay *tr = open_replay(path);
        const trace_info *in = trace_replay_info(tr);
        assert_true(in->complete);
        assert_int_equal(in->frames, (uint64_t)a->frames);
        assert_int_equal(in->images, (uint64_t)a->frames);
        assert_true(in->file_size < 1024 * 1024);
        run_log l;
        trace_replay_report rep;
        replay_log(tr, NULL, NULL, 0, -1, &l, &rep);
        assert_int_equal(l.frames, a->frames);
        int identical = 0;
        for (int f = 0; f < a->frames; f++) {
            int w, h;
            const uint8_t *img;
            assert_true(trace_replay_frame_image(tr, f, &w, &h, &img));
            identical += w == l.w[f] && h == l.h[f] && memcmp(img, l.img[f], (size_t)w * h * 4) == 0;
        }
        printf("%-15s %7llu bytes, %d frames on the reference: %d of %d stored images bit-exact "
               "(expected all), %llu recorded results compared, %llu differ\n", a->name,
               (unsigned long long)in->file_size, a->frames, identical, a->frames,
               (unsigned long long)rep.checks, (unsigned long long)rep.mismatches);
        assert_int_equal(identical, a->frames);
        assert_int_equal(rep.mismatches, 0);
        log_free(&l);
        trace_replay_close(tr);
    }
}

/* Frames 0-2 of each application (the suite's time budget), live and replayed. */
static void test_board_matches_live(void **state)
{
    (void)state;
    enum { N = 3 };
    for (size_t k = 0; k < NAPPS; k++) {
        const app_desc *a = &apps[k];
        run_log live, rep_log;
        live_run(a, "vis48xp", board_set, N, NULL, &live);
        char path[256];
        snprintf(path, sizeof path, "traces/%s.vxt", a->name);
        trace_replay *tr = open_replay(path);
        trace_replay_report rep;
        replay_log(tr, "vis48xp", board_set, 0, N - 1, &rep_log, &rep);
        assert_int_equal(rep_log.frames, N);
        assert_non_null(live.stats[0]);
        size_t nstats = 0;
        for (const char *p = live.stats[0]; *p; p++)
            nstats += *p == '\n';
        assert_same_frames(a->name, &live, &rep_log, 0, 0, N);
        printf("%-15s on vis48xp: %d frames, images and %zu statistics per frame identical to the "
               "live run (%llu draws re-blocked)\n", a->name, N, nstats - 1,
               (unsigned long long)rep.reblocked);
        log_free(&live);
        log_free(&rep_log);
        trace_replay_close(tr);
    }
}

/* The same trace, replayed twice on one trace_replay, gives the same frames. */
static void test_replay_again(void **state)
{
    (void)state;
    trace_replay *tr = open_replay("traces/mixed_geometry.vxt");
    run_log a, b;
    replay_log(tr, "vis48xp", board_set, 1, 2, &a, NULL);
    replay_log(tr, "vis48xp", board_set, 1, 2, &b, NULL);
    assert_int_equal(a.frames, 2);
    assert_same_frames("replayed twice", &a, &b, 0, 0, a.frames);
    log_free(&a);
    log_free(&b);
    trace_replay_close(tr);
}

/* ---- capture itself ---- */

static void test_capture_is_transparent(void **state)
{
    (void)state;
    const app_desc *a = &apps[1];
    run_log plain, captured;
    live_run(a, "reference", NULL, 3, NULL, &plain);
    setenv("VX_TRACE_IMAGES", "1", 1);
    live_run(a, "reference", NULL, 3, tmp_path("transparent.vxt"), &captured);
    unsetenv("VX_TRACE_IMAGES");
    assert_same_frames("with and without capture", &plain, &captured, 0, 0, 3);
    trace_replay *tr = open_replay(tmp_path("transparent.vxt"));
    assert_int_equal(trace_replay_info(tr)->images, 3);
    trace_replay_close(tr);
    log_free(&plain);
    log_free(&captured);
}

/* vxBeginCapture on a context already set up: the trace recreates it. */
static void test_begin_capture_midway(void **state)
{
    (void)state;
    const app_desc *a = &apps[1];           /* classify_edit: lights, LUT edits, pushes */
    VXcontext *ctx = vxCreateContext("reference", a->w, a->h, NULL);
    assert_non_null(ctx);
    cle_app app;
    assert_int_equal(cle_setup(&app), VX_NO_ERROR);
    assert_int_equal(cle_frame(&app, 0, a->frames, NULL), VX_NO_ERROR);
    vxPushMatrix();                         /* a stack deeper than one */
    vxEnable(VX_ALPHA_TEST);
    vxAlphaFunc(VX_GEQUAL, 0.0);
    const char *path = tmp_path("midway.vxt");
    assert_int_equal(vxBeginCapture(path), VX_NO_ERROR);
    run_log live;
    memset(&live, 0, sizeof live);
    for (int f = 1; f < 3; f++) {
        assert_int_equal(cle_frame(&app, f, a->frames, NULL), VX_NO_ERROR);
        log_frame(&live, ctx);
    }
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);
    assert_int_equal(vxEndCapture(), VX_INVALID_OPERATION);     /* none active */
    cle_free(&app);
    vxDestroyContext(ctx);
    trace_replay *tr = open_replay(path);
    trace_check st;
    assert_true(trace_reader_check(trace_replay_reader(tr), &st));
    assert_int_equal(st.rec_count[TRACE_REC_SNAPSHOT - TRACE_REC_FIRST], 1);
    run_log rep_log;
    trace_replay_report rep;
    replay_log(tr, NULL, NULL, 0, -1, &rep_log, &rep);
    assert_int_equal(rep_log.frames, 2);
    assert_same_frames("captured from the middle", &live, &rep_log, 0, 0, 2);
    printf("capture begun on a live context: %llu records (state snapshot included), 2 frames "
           "identical\n", (unsigned long long)trace_replay_info(tr)->records);
    log_free(&live);
    log_free(&rep_log);
    trace_replay_close(tr);
}

/* A blob of a record as bytes; the record's blob k must exist. */
static void blob_bytes(trace_reader *r, const trace_call *c, uint32_t k, const void **d, size_t *n)
{
    assert_true(k < c->nblobs);
    assert_true(trace_reader_blob(r, c->blobs[k], d, n));
}

typedef struct machine_seen {
    char machine[128];
    char settings[256];         /* "a;b;" */
} machine_seen;

static VXcontext *seen_create(void *arg, const char *machine, int w, int h, const char *const *set)
{
    machine_seen *m = arg;
    snprintf(m->machine, sizeof m->machine, "%s", machine ? machine : "NULL");
    m->settings[0] = '\0';
    for (int k = 0; set && set[k]; k++) {
        size_t l = strlen(m->settings);
        snprintf(m->settings + l, sizeof m->settings - l, "%s;", set[k]);
    }
    return vxCreateContext(machine, w, h, set);
}

/* A snapshot records the machine string and the settings the context was made
** with, not a guess from its renderer: an INI path and --set style overrides
** survive, and the replay is asked for exactly them. */
static void test_snapshot_records_machine(void **state)
{
    (void)state;
    static const char *const set[] = { "volchip.chipsets=2", "driver.pipeline=false", NULL };
    const char *machine = "sim/configs/gsc1x.ini";
    VXcontext *ctx = vxCreateContext(machine, 32, 32, set);
    assert_non_null(ctx);
    vxClearColor(0.25, 0.5, 0.75, 1);
    const char *path = tmp_path("machine.vxt");
    assert_int_equal(vxBeginCapture(path), VX_NO_ERROR);
    vxClear(VX_COLOR_BUFFER_BIT);
    vxSwapBuffers();
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);
    vxDestroyContext(ctx);

    char err[512];
    trace_reader *r = trace_reader_open(path, NULL, err, sizeof err);
    assert_non_null(r);
    trace_call c;
    bool snapshot = false, info = false, create = false;
    while (!create && trace_reader_next(r, &c) == 1) {
        const void *d;
        size_t n;
        if (c.op == TRACE_REC_SNAPSHOT)
            snapshot = true;
        if (c.op == TRACE_REC_CONTEXT) {
            blob_bytes(r, &c, 0, &d, &n);
            assert_int_equal(n, strlen(machine) + 1);
            assert_memory_equal(d, machine, n);
            info = true;
        }
        if (c.op == VX_OP_CREATE_CONTEXT) {
            assert_int_equal(c.i[0], 32);
            assert_int_equal(c.i[1], 32);
            assert_int_equal(c.i[2], 1);                /* machine != NULL */
            assert_int_equal(c.i[3], 2);                /* both settings, nothing added */
            blob_bytes(r, &c, 0, &d, &n);
            assert_int_equal(n, strlen(machine) + 1);
            assert_memory_equal(d, machine, n);
            static const char want[] = "volchip.chipsets=2\0driver.pipeline=false";
            blob_bytes(r, &c, 1, &d, &n);
            assert_int_equal(n, sizeof want);
            assert_memory_equal(d, want, n);
            create = true;
        }
    }
    assert_true(snapshot && info && create);
    trace_reader_close(r);

    /* The replay asks for the same machine and settings. */
    trace_replay *tr = open_replay(path);
    machine_seen seen = { "", "" };
    trace_replay_callbacks cb = { seen_create, NULL, &seen };
    assert_true(trace_replay_run(tr, 0, -1, &cb, err, sizeof err));
    assert_string_equal(seen.machine, machine);
    assert_string_equal(seen.settings, "volchip.chipsets=2;driver.pipeline=false;");
    trace_replay_close(tr);
}

static void test_capture_errors(void **state)
{
    (void)state;
    assert_int_equal(vxBeginCapture(NULL), VX_INVALID_VALUE);
    /* a path given that cannot be created: a capture that cannot start (voxelator.h) */
    assert_int_equal(vxBeginCapture(tmp_path("no/such/dir/x.vxt")), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "cannot create"));
    assert_int_equal(vxBeginCapture(tmp_path("twice.vxt")), VX_NO_ERROR);
    assert_int_equal(vxBeginCapture(tmp_path("twice2.vxt")), VX_INVALID_OPERATION);
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);
    trace_replay *tr = open_replay(tmp_path("twice.vxt"));
    assert_int_equal(trace_replay_info(tr)->records, 0);
    char err[400];
    trace_replay_callbacks cb = { NULL, NULL, NULL };
    assert_int_equal(trace_replay_run(tr, 0, -1, &cb, err, sizeof err), 1);
    assert_int_equal(trace_replay_run(tr, 1, 2, &cb, err, sizeof err), 0);
    assert_non_null(strstr(err, "no frames"));
    trace_replay_close(tr);
    /* A full disk stops the recording, never the program. */
    if (access("/dev/full", W_OK) == 0) {
        assert_int_equal(vxBeginCapture("/dev/full"), VX_NO_ERROR);
        VXcontext *c = vxCreateContext("reference", 8, 8, NULL);
        assert_non_null(c);
        vxClear(VX_COLOR_BUFFER_BIT);
        vxSwapBuffers();                    /* the flush fails here: one line on stderr */
        vxClear(VX_COLOR_BUFFER_BIT);
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        vxDestroyContext(c);
        assert_int_equal(vxEndCapture(), VX_NO_ERROR);
    }
}

/* ---- frame ranges and cut ---- */

static void test_frame_range_and_cut(void **state)
{
    (void)state;
    trace_replay *tr = open_replay("traces/ct_viewer.vxt");
    run_log l;
    trace_replay_report rep;
    replay_log(tr, NULL, NULL, 2, 3, &l, &rep);
    assert_int_equal(l.frames, 2);
    assert_true(rep.carried > 0);
    assert_int_equal(rep.mismatches, 0);
    for (int k = 0; k < 2; k++) {
        int w, h;
        const uint8_t *img;
        assert_true(trace_replay_frame_image(tr, 2 + k, &w, &h, &img));
        assert_memory_equal(img, l.img[k], (size_t)w * h * 4);
    }
    log_free(&l);
    char err[800];
    assert_int_equal(trace_replay_run(tr, 4, 9, NULL, err, sizeof err), 0);
    assert_non_null(strstr(err, "outside the trace's 0-5"));
    assert_int_equal(trace_replay_run(tr, -1, 2, NULL, err, sizeof err), 0);
    /* The cut replays by itself to the same two images. */
    const char *cut = tmp_path("cut.vxt");
    assert_true(trace_cut(trace_replay_reader(tr), 2, 3, cut, NULL, err, sizeof err));
    trace_replay *tc = open_replay(cut);
    assert_int_equal(trace_replay_frames(tc), 2);
    replay_log(tc, NULL, NULL, 0, -1, &l, &rep);
    assert_int_equal(l.frames, 2);
    assert_int_equal(rep.mismatches, 0);
    for (int k = 0; k < 2; k++) {
        int w, h;
        const uint8_t *a, *b;
        assert_true(trace_replay_frame_image(tr, 2 + k, &w, &h, &a));
        assert_true(trace_replay_frame_image(tc, k, &w, &h, &b));
        assert_memory_equal(a, b, (size_t)w * h * 4);
        assert_memory_equal(a, l.img[k], (size_t)w * h * 4);
    }
    printf("cut frames 2-3 of ct_viewer: %llu bytes, replays alone to the stored images\n",
           (unsigned long long)trace_replay_info(tc)->file_size);
    log_free(&l);
    trace_replay_close(tc);
    trace_replay_close(tr);
}

/* ---- re-blocking for another block edge ---- */

static void test_reblock(void **state)
{
    (void)state;
    static const char *const b16[] = { "reference.block=16", NULL };
    run_log live, rep_log;
    live_run(&apps[0], "reference", b16, 2, NULL, &live);
    trace_replay *tr = open_replay("traces/ct_viewer.vxt");
    trace_replay_report rep;
    replay_log(tr, "reference", b16, 0, 1, &rep_log, &rep);
    assert_true(rep.reblocked >= 2);
    assert_same_frames("re-blocked 32 -> 16", &live, &rep_log, 0, 0, 2);
    printf("ct_viewer captured at block 32, replayed at block 16: %llu draws re-blocked, images "
           "identical to a live run at 16\n", (unsigned long long)rep.reblocked);
    log_free(&live);
    log_free(&rep_log);
    trace_replay_close(tr);
}

/* ---- two threads capturing at once ---- */

typedef struct worker {
    int      id;
    run_log  log;
    uint64_t ctx_id;
} worker;

static void *worker_main(void *arg)
{
    worker *wk = arg;
    VXcontext *c = vxCreateContext("reference", 16, 16, NULL);
    if (!c)
        return NULL;
    wk->ctx_id = vx_context_id(c);
    float pos[12] = { 0, 0, 0, 15, 0, 0, 0, 15, 0, 15, 15, 0 };
    float col[16];
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(0, 16, 0, 16, -1, 1);
    vxMatrixMode(VX_MODELVIEW);
    for (int f = 0; f < 6; f++) {
        for (int k = 0; k < 16; k++)
            col[k] = (float)((wk->id * 7 + f * 3 + k) % 10) / 10.0f;
        vxClearColor(0.1f * (float)wk->id, 0, 0, 1);
        vxClear(VX_COLOR_BUFFER_BIT);
        vxDrawTriangles(VX_TRIANGLE_STRIP, 4, pos, NULL, col);
        vxGetError();
        vxSwapBuffers();
        log_frame(&wk->log, c);
    }
    vxDestroyContext(c);
    return NULL;
}

static void test_threads(void **state)
{
    (void)state;
    const char *path = tmp_path("threads.vxt");
    assert_int_equal(vxBeginCapture(path), VX_NO_ERROR);
    worker wk[2];
    pthread_t th[2];
    memset(wk, 0, sizeof wk);
    for (int k = 0; k < 2; k++) {
        wk[k].id = k + 1;
        assert_int_equal(pthread_create(&th[k], NULL, worker_main, &wk[k]), 0);
    }
    for (int k = 0; k < 2; k++)
        assert_int_equal(pthread_join(th[k], NULL), 0);
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);
    trace_replay *tr = open_replay(path);
    assert_true(trace_reader_check(trace_replay_reader(tr), NULL));
    assert_int_equal(trace_replay_frames(tr), 12);
    run_log l;
    trace_replay_report rep;
    memset(&l, 0, sizeof l);
    replay_cfg c = { tr, "reference", NULL, &l, 0 };
    trace_replay_callbacks cb = { rp_cfg_create, NULL, &c };
    char err[800];
    assert_int_equal(trace_replay_run(tr, 0, -1, &cb, err, sizeof err), 1);
    rep = *trace_replay_last_report(tr);
    assert_int_equal(rep.mismatches, 0);
    assert_int_equal(rep.frames, 12);
    /* Each frame of the trace belongs to one thread, in that thread's order. */
    int seen[2] = { 0, 0 };
    for (int f = 0; f < 12; f++) {
        trace_frame fr;
        assert_true(trace_reader_frame(trace_replay_reader(tr), (uint64_t)f, &fr));
        int k = fr.context == wk[0].ctx_id ? 0 : 1;
        assert_true(fr.context == wk[k].ctx_id);
        assert_true(seen[k] < 6);
        seen[k]++;
    }
    assert_int_equal(seen[0], 6);
    assert_int_equal(seen[1], 6);
    printf("two threads captured at once: 12 frames, the trace checks, replay matches every result\n");
    log_free(&l);
    log_free(&wk[0].log);
    log_free(&wk[1].log);
    trace_replay_close(tr);
}

/* ---- the vxtrace command ---- */

static int run_cmd(const char *args, const char *out)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "'%s/vxtrace' %s > '%s' 2>&1", build_dir, args, out);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static bool file_has(const char *path, const char *what)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return false;
    char buf[1 << 16];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    return strstr(buf, what) != NULL;
}

static void test_vxtrace_command(void **state)
{
    (void)state;
    char exe[600];
    snprintf(exe, sizeof exe, "%s/vxtrace", build_dir);
    if (access(exe, X_OK) != 0)
        fail_msg("%s not built (make all builds it)", exe);
    const char *out = tmp_path("vxtrace.txt");
    char args[1200];
    assert_int_equal(run_cmd("info traces/mip_angio.vxt", out), 0);
    assert_true(file_has(out, "status      complete"));
    assert_true(file_has(out, "vxDrawVolume"));
    assert_true(file_has(out, "dedup"));
    assert_int_equal(run_cmd("dump traces/mip_angio.vxt --frames 1-2", out), 0);
    assert_true(file_has(out, "# frame 1"));
    assert_true(file_has(out, "# end of frame 2"));
    assert_true(file_has(out, "vxBlendEquation(VX_MAX)") || file_has(out, "vxGetIntegerv(VX_BLEND_EQUATION"));
    snprintf(args, sizeof args, "cut traces/partial_skip.vxt --frames 3-4 -o '%s'", tmp_path("c.vxt"));
    assert_int_equal(run_cmd(args, out), 0);
    snprintf(args, sizeof args, "verify '%s'", tmp_path("c.vxt"));
    assert_int_equal(run_cmd(args, out), 0);
    assert_true(file_has(out, "2 of 2 stored images identical"));
    assert_true(file_has(out, "verify: PASS"));
    snprintf(args, sizeof args, "image traces/partial_skip.vxt 1 '%s'", tmp_path("f1.png"));
    assert_int_equal(run_cmd(args, out), 0);
    assert_int_equal(access(tmp_path("f1.png"), R_OK), 0);
    assert_int_equal(run_cmd("cut traces/partial_skip.vxt -o x.vxt", out), 2);
    assert_int_equal(run_cmd("dump traces/partial_skip.vxt --frames 5-3", out), 2);
    assert_int_equal(run_cmd("frobnicate traces/partial_skip.vxt", out), 2);
    snprintf(args, sizeof args, "info '%s'", tmp_path("missing.vxt"));
    assert_int_equal(run_cmd(args, out), 3);            /* a file (docs/vxtrace.md, "Exit status") */
    assert_true(file_has(out, "cannot open"));
}

/* A trace captured on the board verifies: replayed on the machine it names
** (vis48xp, its settings), its stored images agree bit for bit. On the reference
** they do not (the board's fixed-point datapath is within its 2-LSB bound, not
** identical), which made verify fail every board trace. */
static void test_verify_board_trace(void **state)
{
    (void)state;
    const char *path = tmp_path("board.vxt"), *out = tmp_path("verify.txt");
    const app_desc *a = &apps[0];       /* ct_viewer: shaded, so the datapath rounds */
    setenv("VX_TRACE_IMAGES", "1", 1);
    assert_int_equal(vxBeginCapture(path), VX_NO_ERROR);
    unsetenv("VX_TRACE_IMAGES");
    const char *const sets[] = { "run.image=true", "volchip.chipsets=2", NULL };
    VXcontext *ctx = vxCreateContext("vis48xp", a->w, a->h, sets);
    assert_non_null(ctx);
    vxMakeCurrent(ctx);
    ctv_app app;
    assert_int_equal(ctv_setup(&app), VX_NO_ERROR);
    for (int f = 0; f < 2; f++)
        assert_int_equal(ctv_frame(&app, f, a->frames, NULL), VX_NO_ERROR);
    vxFinish();
    ctv_free(&app);
    vxDestroyContext(ctx);
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);
    char args[1200];
    snprintf(args, sizeof args, "verify '%s'", path);
    assert_int_equal(run_cmd(args, out), 0);
    assert_true(file_has(out, "on the recorded machine vis48xp"));
    assert_true(file_has(out, "2 of 2 stored images identical"));
    assert_true(file_has(out, "verify: PASS"));
    /* The reference does differ from these images: verify checks something. */
    trace_replay *tr = open_replay(path);
    run_log l;
    trace_replay_report rep;
    replay_log(tr, NULL, NULL, 0, -1, &l, &rep);
    int w, h;
    const uint8_t *img;
    assert_true(trace_replay_frame_image(tr, 1, &w, &h, &img));
    assert_true(memcmp(img, l.img[1], (size_t)w * (size_t)h * 4) != 0);
    log_free(&l);
    trace_replay_close(tr);
}

/* vxtrace cut never writes over its input, whatever names it: the same path,
** ./path, a hard link, a symbolic link; the input is left byte for byte. */
static void test_cut_refuses_its_input(void **state)
{
    (void)state;
    char t[300], out[300], hard[300], sym[300], dotted[300];    /* tmp_path's buffers rotate */
    snprintf(t, sizeof t, "%s", tmp_path("in.vxt"));
    snprintf(out, sizeof out, "%s", tmp_path("cut.txt"));
    snprintf(hard, sizeof hard, "%s", tmp_path("hard.vxt"));
    snprintf(sym, sizeof sym, "%s", tmp_path("sym.vxt"));
    snprintf(dotted, sizeof dotted, "%s/./in.vxt", tmp_dir);
    char args[1200], cmd[2000];
    snprintf(cmd, sizeof cmd, "cp traces/ct_viewer.vxt '%s' && ln -f '%s' '%s' && ln -sf '%s' '%s'", t, t, hard,
             t, sym);
    assert_int_equal(system(cmd), 0);
    const char *outs[] = { t, dotted, hard, sym };
    for (size_t k = 0; k < 4; k++) {
        snprintf(args, sizeof args, "cut '%s' --frames 0-1 -o '%s'", t, outs[k]);
        assert_int_equal(run_cmd(args, out), 2);
        assert_true(file_has(out, "is the input trace"));
        snprintf(cmd, sizeof cmd, "cmp -s traces/ct_viewer.vxt '%s'", t);
        if (system(cmd) != 0)
            fail_msg("cut -o %s changed its input", outs[k]);
    }
    /* ./NAME from the trace's own directory, as a user types it. */
    char here[300], exe[900];
    assert_non_null(getcwd(here, sizeof here));
    snprintf(exe, sizeof exe, "%s%s%s/vxtrace", build_dir[0] == '/' ? "" : here, build_dir[0] == '/' ? "" : "/",
             build_dir);
    snprintf(cmd, sizeof cmd, "cd '%s' && '%s' cut in.vxt --frames 0-1 -o ./in.vxt >/dev/null 2>&1; "
             "test $? -eq 2 && cmp -s in.vxt '%s/traces/ct_viewer.vxt'", tmp_dir, exe, here);
    assert_int_equal(system(cmd), 0);
    /* The library refuses too: the same device and inode. */
    char err[600];
    trace_reader *r = trace_reader_open(t, NULL, err, sizeof err);
    assert_non_null(r);
    assert_false(trace_cut(r, 0, 1, hard, NULL, err, sizeof err));
    assert_non_null(strstr(err, "is the input trace"));
    trace_reader_close(r);
    /* A cut that fails while reading (a damaged chunk past the first frame) leaves
    ** an existing output as it was and no temporary beside it: it used to remove
    ** the output path. */
    FILE *f = fopen(t, "rb");
    assert_non_null(f);
    static uint8_t buf[1 << 20];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    char bad[300], old[300];
    snprintf(bad, sizeof bad, "%s", tmp_path("bad.vxt"));
    snprintf(old, sizeof old, "%s", tmp_path("old.vxt"));
    bool failed = false;
    for (size_t at = n / 2; !failed && at < n - 100; at += 61) {
        buf[at] ^= 0x10;
        f = fopen(bad, "wb");
        assert_int_equal(fwrite(buf, 1, n, f), n);
        fclose(f);
        buf[at] ^= 0x10;
        f = fopen(old, "w");
        fputs("old", f);
        fclose(f);
        r = trace_reader_open(bad, NULL, err, sizeof err);
        if (!r)
            continue;
        failed = !trace_cut(r, 0, UINT64_MAX, old, NULL, err, sizeof err);
        trace_reader_close(r);
    }
    assert_true(failed);
    printf("a cut that failed: %s\n", err);
    f = fopen(old, "r");
    assert_non_null(f);
    char got[8] = "";
    assert_non_null(fgets(got, sizeof got, f));
    fclose(f);
    assert_string_equal(got, "old");
    snprintf(cmd, sizeof cmd, "ls -a '%s' | grep -q '^\\.old\\.vxt\\.'", tmp_dir);
    assert_int_not_equal(system(cmd), 0);           /* no temporary left behind */
}

static int suite_setup(void **state)
{
    (void)state;
    const char *t = getenv("TMPDIR");
    snprintf(tmp_dir, sizeof tmp_dir, "%s/vxsim-capture-XXXXXX", t && *t ? t : "/tmp");
    return mkdtemp(tmp_dir) ? 0 : -1;
}

static int suite_teardown(void **state)
{
    (void)state;
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmp_dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* The API names no recorder: traces/capture.c installs itself at load, and
** without one vxBeginCapture is an error, not a silent no-op. */
static void test_recorder_installs_itself(void **st)
{
    (void)st;
    const vx_capture_recorder *r = vx_capture_recorder_installed();
    assert_non_null(r);
    assert_ptr_equal(r, &vx_trace_recorder);
    vx_capture_install(NULL);
    assert_int_equal(vxBeginCapture("/tmp/vx_no_recorder.vxt"), VX_INVALID_OPERATION);
    printf("  %s\n", vxuErrorDetail());
    assert_non_null(strstr(vxuErrorDetail(), "no trace recorder"));
    vx_capture_install(r);
    assert_int_equal(vxBeginCapture("/tmp/vx_no_recorder.vxt"), VX_NO_ERROR);
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);
    unlink("/tmp/vx_no_recorder.vxt");
}

int main(int argc, char **argv)
{
    (void)argc;
    /* build/tests/test_capture_replay -> build */
    char self[512];
    snprintf(self, sizeof self, "%s", argv[0]);
    snprintf(build_dir, sizeof build_dir, "%s/..", dirname(self));
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_env_capture_and_crash),   /* first: before any context exists */
        cmocka_unit_test(test_reference_bit_exact),
        cmocka_unit_test(test_board_matches_live),
        cmocka_unit_test(test_replay_again),
        cmocka_unit_test(test_capture_is_transparent),
        cmocka_unit_test(test_begin_capture_midway),
        cmocka_unit_test(test_snapshot_records_machine),
        cmocka_unit_test(test_capture_errors),
        cmocka_unit_test(test_recorder_installs_itself),
        cmocka_unit_test(test_frame_range_and_cut),
        cmocka_unit_test(test_reblock),
        cmocka_unit_test(test_threads),
        cmocka_unit_test(test_vxtrace_command),
        cmocka_unit_test(test_verify_board_trace),
        cmocka_unit_test(test_cut_refuses_its_input),
    };
    if (getenv("TEST_FILTER"))          /* e.g. TEST_FILTER=test_threads: one test, for timing */
        cmocka_set_test_filter(getenv("TEST_FILTER"));
    return cmocka_run_group_tests(tests, suite_setup, suite_teardown);
}
