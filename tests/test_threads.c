/*
** tests/test_threads.c -- determinism across host threads (run.threads): every
** built-in scene and every sample trace, on the board with the image, gives
** bit-identical images and every frame's statistics (all but the host's wall
** time) at 1, 2, 3 and 8 threads. Also run under ThreadSanitizer (make tsan), at
** a smaller scale.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdbool.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/voxelator.h"
#include "sim/cmd/scenes.h"
#include "traces/replay.h"

#if defined(__SANITIZE_THREAD__)
#define SCALE 8                 /* ThreadSanitizer runs 5-15x slower */
#elif defined(__SANITIZE_ADDRESS__)
#define SCALE 4
#else
#define SCALE 2
#endif

#if defined(__SANITIZE_THREAD__)
/* Under ThreadSanitizer the point is the races, which 1 to 3 threads exercise;
** two scenes and one trace keep it within a minute. */
static const int counts[] = { 1, 2, 3 };
#define THREADS_ONLY(name) (strcmp(name, "resident") == 0 || strcmp(name, "mixed") == 0)
#define NTRACES 1
#else
static const int counts[] = { 1, 2, 3, 8 };
#define THREADS_ONLY(name) 1
#define NTRACES 5
#endif
#define NCOUNTS (int)(sizeof counts / sizeof counts[0])

/* What one run produced: every frame's counters as text, and the last image. */
typedef struct result {
    char    *text;
    size_t   len, cap;
    uint8_t *image;
    int      w, h;
} result;

static void put(result *r, const char *s)
{
    size_t n = strlen(s);
    if (r->len + n + 1 > r->cap) {
        r->cap = (r->len + n + 1) * 2;
        r->text = realloc(r->text, r->cap);
        assert_non_null(r->text);
    }
    memcpy(r->text + r->len, s, n + 1);
    r->len += n;
}

/* Frame callback: every counter but the wall-clock ones. */
static void on_frame(void *user, VXint frame)
{
    result *r = user;
    char line[512];
    for (VXint i = 0; i < vxGetCounterCount(frame); i++) {
        VXcounter c;
        assert_true(vxGetCounter(frame, i, &c));
        if (strstr(c.name, "wall") || strstr(c.name, "real_time"))
            continue;
        if (c.type == VX_COUNTER_STRING)
            snprintf(line, sizeof line, "%d %s %s\n", frame, c.name, c.s);
        else
            snprintf(line, sizeof line, "%d %s %.17g\n", frame, c.name, c.d);
        put(r, line);
    }
}

static void grab_image(result *r, int w, int h)
{
    r->w = w;
    r->h = h;
    r->image = malloc((size_t)w * h * 4);
    assert_non_null(r->image);
    vxReadPixels(0, 0, w, h, VX_RGBA, VX_UNSIGNED_BYTE, r->image);
    assert_int_equal(vxGetError(), VX_NO_ERROR);
}

static const char *sets_for(int threads, char *buf, size_t n)
{
    snprintf(buf, n, "run.threads=%d", threads);
    return buf;
}

static void run_scene(const vxs_scene_info *info, int threads, bool image, result *r)
{
    char set[32], err[256];
    const char *sets[] = { sets_for(threads, set, sizeof set), image ? NULL : "run.image=false", NULL };
    (void)0;
    VXcontext *c = vxCreateContext("vis48xp", info->width, info->height, sets);
    assert_non_null(c);
    vxMakeCurrent(c);
    vxFrameCallback(on_frame, r);
    vxs_scene *sc = vxs_scene_create(info->name, SCALE, err, sizeof err);
    assert_non_null(sc);
    for (int f = 0; f < info->frames; f++) {
        vxs_scene_frame(sc, f, info->frames);
        vxSwapBuffers();
    }
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    if (image)
        grab_image(r, info->width, info->height);
    else
        r->image = calloc(1, 4), r->w = r->h = 1;   /* timing only: the counting path's figures alone */
    vxs_scene_destroy(sc);
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
}

typedef struct replay_arg {
    int        threads;
    result    *r;
    VXcontext *last;
} replay_arg;

static VXcontext *replay_create(void *arg, const char *machine, int w, int h, const char *const *settings)
{
    (void)machine; (void)settings;
    replay_arg *a = arg;
    char set[32];
    const char *sets[] = { sets_for(a->threads, set, sizeof set), NULL };
    VXcontext *c = vxCreateContext("vis48xp", w, h, sets);
    if (c) {
        VXcontext *was = vxGetCurrentContext();
        vxMakeCurrent(c);
        vxFrameCallback(on_frame, a->r);
        vxMakeCurrent(was);
        a->last = c;
    }
    return c;
}

static void run_trace(const char *path, int threads, result *r)
{
    char err[512];
    trace_replay *tr = trace_replay_open(path, err, sizeof err);
    assert_non_null(tr);
    replay_arg a = { threads, r, NULL };
    trace_replay_callbacks cb = { replay_create, NULL, &a };
    if (!trace_replay_run(tr, 0, -1, &cb, err, sizeof err))
        printf("  %s: %s\n", path, err);
    assert_non_null(a.last);
    vxMakeCurrent(a.last);
    vxFinish();
    int w = 0, h = 0;
    vxGetError();                   /* errors the trace itself left are its own */
    VXint vp[2] = { 0, 0 };
    vxGetIntegerv(VX_DRAWABLE_SIZE, vp);
    w = vp[0];
    h = vp[1];
    grab_image(r, w, h);
    trace_replay_close(tr);
}

static void compare(const char *what, result *base, result *r, int threads)
{
    if (strcmp(base->text, r->text) != 0 || base->w != r->w || base->h != r->h ||
        memcmp(base->image, r->image, (size_t)r->w * r->h * 4) != 0)
        printf("  %s: %d threads differ from 1 thread\n", what, threads);
    assert_string_equal(base->text, r->text);
    assert_int_equal(base->w, r->w);
    assert_memory_equal(base->image, r->image, (size_t)r->w * r->h * 4);
}

static void free_result(result *r)
{
    free(r->text);
    free(r->image);
    memset(r, 0, sizeof *r);
}

/* With the image (the datapath renders and counts) and timing only (the
** counting path alone), each at every thread count. */
static void test_scenes(void **st)
{
    (void)st;
    for (int image = 1; image >= 0; image--)
        for (size_t i = 0; i < vxs_scene_count(); i++) {
            const vxs_scene_info *info = vxs_scene_at(i);
            if (!THREADS_ONLY(info->name))
                continue;
            result base = { 0 };
            run_scene(info, counts[0], image, &base);
            assert_true(base.len > 100);
            for (int k = 1; k < NCOUNTS; k++) {
                result r = { 0 };
                run_scene(info, counts[k], image, &r);
                compare(info->name, &base, &r, counts[k]);
                free_result(&r);
            }
            printf("  scene %-9s (scale %d, %s): %zu bytes of figures: identical at every count\n",
                   info->name, SCALE, image ? "with the image" : "timing only", base.len);
            free_result(&base);
        }
}

static void test_traces(void **st)
{
    (void)st;
    static const char *const traces[] = { "traces/ct_viewer.vxt", "traces/classify_edit.vxt",
                                          "traces/mip_angio.vxt", "traces/mixed_geometry.vxt",
                                          "traces/partial_skip.vxt" };
    for (size_t i = 0; i < NTRACES && i < sizeof traces / sizeof traces[0]; i++) {
        result base = { 0 };
        run_trace(traces[i], counts[0], &base);
        assert_true(base.len > 100);
        for (int k = 1; k < NCOUNTS; k++) {
            result r = { 0 };
            run_trace(traces[i], counts[k], &r);
            compare(traces[i], &base, &r, counts[k]);
            free_result(&r);
        }
        printf("  %-26s %zu bytes of figures: identical at every count\n", traces[i], base.len);
        free_result(&base);
    }
}

/* The setting is checked against its range. */
static void test_threads_setting(void **st)
{
    (void)st;
    const char *bad[] = { "run.threads=17", NULL };
    assert_null(vxCreateContext("vis48xp", 8, 8, bad));
    printf("  %s\n", vxCreateError());
    assert_non_null(strstr(vxCreateError(), "threads"));
    const char *zero[] = { "run.threads=0", NULL };
    VXcontext *c = vxCreateContext("vis48xp", 8, 8, zero);
    assert_non_null(c);
    vxDestroyContext(c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_threads_setting),
        cmocka_unit_test(test_scenes),
        cmocka_unit_test(test_traces),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
