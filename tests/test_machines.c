/*
** tests/test_machines.c -- the machine registry (api/vx_machine.h) and the
** versioned backend table (api/vx_backend.h): every form of machine string and
** its errors, the built-in variant gsc1x against its shipped INI, registering a
** machine at run time, the ABI check, missing operations as errors, what a
** context remembers, and two threads creating contexts at once (also run under
** ThreadSanitizer: make tsan).
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/voxelator.h"
#include "api/vx_backend.h"
#include "api/vx_machine.h"

static void test_builtin_list(void **st)
{
    (void)st;
    assert_true(vx_machine_count() >= 3);
    for (size_t i = 0; i < vx_machine_count(); i++) {
        const vx_machine_desc *d = vx_machine_at(i);
        assert_non_null(d);
        assert_non_null(d->name);
        assert_non_null(d->description);
        assert_non_null(d->create);
        assert_ptr_equal(vx_machine_find(d->name), d);
        printf("  %-10s %s\n", d->name, d->description);
    }
    assert_null(vx_machine_at(vx_machine_count()));
    assert_non_null(vx_machine_find("reference"));
    assert_non_null(vx_machine_default());
    assert_string_equal(vx_machine_default()->name, vx_default_machine_kind);
    assert_null(vx_machine_find("nosuch"));
    assert_null(vx_machine_find(NULL));
}

static const char *tmp_ini(const char *text)
{
    static char path[64];
    snprintf(path, sizeof path, "/tmp/vx_machines_%d.ini", (int)getpid());
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return path;
}

static void expect_resolve(const char *machine, const char *name, const char *ini)
{
    const vx_machine_desc *d;
    char path[256], err[512] = "";
    bool ok = vx_machine_resolve(machine, &d, path, sizeof path, err, sizeof err);
    if (!ok)
        printf("  %s: %s\n", machine, err);
    assert_true(ok);
    assert_string_equal(d->name, name);
    assert_string_equal(path, ini);
}

static void expect_refused(const char *machine, const char *needle)
{
    const vx_machine_desc *d;
    char path[256], err[512] = "";
    assert_false(vx_machine_resolve(machine, &d, path, sizeof path, err, sizeof err));
    printf("  %-30s -> %s\n", machine ? machine : "(null)", err);
    assert_non_null(strstr(err, needle));
    /* vxCreateContext says the same. */
    assert_null(vxCreateContext(machine, 8, 8, NULL));
    assert_non_null(strstr(vxCreateError(), needle));
}

static void test_machine_strings(void **st)
{
    (void)st;
    expect_resolve(NULL, "reference", "");
    expect_resolve("reference", "reference", "");
    expect_resolve("vis48xp", "vis48xp", "");
    expect_resolve("gsc1x", "gsc1x", "");
    expect_resolve("vis48xp:sim/configs/gsc1x.ini", "vis48xp", "sim/configs/gsc1x.ini");
    expect_resolve("sim/configs/gsc1x.ini", vx_default_machine_kind, "sim/configs/gsc1x.ini");
    const char *p = tmp_ini("; a file that names its machine\n[machine]\nkind = gsc1x\n\n[volchip]\nchipsets = 2\n");
    expect_resolve(p, "gsc1x", p);
    expect_refused("", "empty machine name");
    expect_refused("nosuch", "nosuch");
    expect_refused("nosuch:sim/configs/gsc1x.ini", "no such machine");
    expect_refused("vis48xp:", "no INI path");
    expect_refused("/nonexistent/machine.ini", "/nonexistent/machine.ini");
    p = tmp_ini("[machine]\nkind = tex9000\n");
    expect_refused(p, "tex9000");
    p = tmp_ini("[machine]\nkind = Not A Name\n");
    expect_refused(p, "not a machine name");
    /* The loader checks [machine] too, when a file reaches it with another key. */
    p = tmp_ini("[machine]\nkind = vis48xp\ncolour = red\n");
    assert_null(vxCreateContext(p, 8, 8, NULL));
    printf("  %s\n", vxCreateError());
    assert_non_null(strstr(vxCreateError(), "colour"));
    /* A file naming its kind builds that machine, with its own keys over it. */
    p = tmp_ini("[machine]\nkind = gsc1x\n[volchip]\nchipsets = 2\n");
    VXcontext *c = vxCreateContext(p, 8, 8, NULL);
    assert_non_null(c);
    vxMakeCurrent(c);
    const char *cfg = vxGetConfiguration();
    assert_non_null(strstr(cfg, "\"edges\":1"));
    assert_non_null(strstr(cfg, "\"chipsets\":2"));
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    unlink(p);
}

static char *config_of(const char *machine)
{
    VXcontext *c = vxCreateContext(machine, 8, 8, NULL);
    if (!c)
        printf("  %s: %s\n", machine, vxCreateError());
    assert_non_null(c);
    vxMakeCurrent(c);
    char *text = strdup(vxGetConfiguration());
    vxMakeCurrent(NULL);
    vxDestroyContext(c);
    return text;
}

/* The built-in gsc1x is exactly vis48xp with the shipped gsc1x.ini. */
static void test_gsc1x_matches_its_ini(void **st)
{
    (void)st;
    char *a = config_of("gsc1x"), *b = config_of("vis48xp:sim/configs/gsc1x.ini");
    char *v = config_of("vis48xp");
    assert_string_equal(a, b);
    assert_string_not_equal(a, v);
    free(a);
    free(b);
    free(v);
}

/* ---- a machine registered at run time: only the two required operations ---- */

typedef struct bare {
    vx_backend base;
    int       *destroyed;
} bare;

static int g_destroyed;

static void bare_destroy(vx_backend *b)
{
    (*((bare *)b)->destroyed)++;
    free(b);
}

static void bare_caps(vx_backend *b, vx_caps *out)
{
    (void)b;
    memset(out, 0, sizeof *out);
    out->renderer = "bare test machine";
    out->block = 8;
    out->lut_size = 65536;
    out->max_volume_dim = 64;
    out->max_volume_voxels = 1 << 18;
    out->max_viewport[0] = out->max_viewport[1] = 64;
}

static const vx_backend_ops bare_ops = {
    .abi = VX_BACKEND_ABI, .size = sizeof(vx_backend_ops), .name = "bare",
    .destroy = bare_destroy, .caps = bare_caps,
};
static const vx_backend_ops old_ops = {
    .abi = 1, .size = 88, .name = "old", .destroy = bare_destroy, .caps = bare_caps,
};

static vx_backend *bare_create(const vx_machine_desc *d, const char *ini, int w, int h,
                               const char *const *settings, char *err, size_t errlen)
{
    (void)ini; (void)w; (void)h; (void)settings; (void)err; (void)errlen;
    bare *b = calloc(1, sizeof *b);
    b->base.ops = strcmp(d->name, "old_abi") == 0 ? &old_ops : &bare_ops;
    b->destroyed = &g_destroyed;
    return &b->base;
}

static const vx_machine_desc bare_machine = { "bare", "two operations only", NULL, NULL, bare_create, NULL };
static const vx_machine_desc old_machine = { "old_abi", "built against ABI 1", NULL, NULL, bare_create, NULL };
static const vx_machine_desc bad_name = { "Bad Name", "", NULL, NULL, bare_create, NULL };
static const vx_machine_desc no_create = { "nocreate", "", NULL, NULL, NULL, NULL };

static void test_register_and_missing_ops(void **st)
{
    (void)st;
    char err[256];
    size_t n = vx_machine_count();
    assert_true(vx_machine_register(&bare_machine, err, sizeof err));
    assert_true(vx_machine_register(&old_machine, err, sizeof err));
    assert_int_equal(vx_machine_count(), n + 2);
    assert_false(vx_machine_register(&bare_machine, err, sizeof err));
    printf("  %s\n", err);
    assert_non_null(strstr(err, "exists"));
    assert_false(vx_machine_register(&bad_name, err, sizeof err));
    assert_non_null(strstr(err, "not a machine name"));
    assert_false(vx_machine_register(&no_create, err, sizeof err));
    assert_false(vx_machine_register(NULL, err, sizeof err));
    const vx_machine_desc *vis = vx_machine_find("vis48xp");
    assert_false(vx_machine_register(vis, err, sizeof err));

    /* A table of another ABI is refused, and the backend destroyed. */
    g_destroyed = 0;
    assert_null(vxCreateContext("old_abi", 8, 8, NULL));
    printf("  %s\n", vxCreateError());
    assert_non_null(strstr(vxCreateError(), "ABI 1"));
    assert_int_equal(g_destroyed, 1);

    /* Every missing operation is an error that names it. */
    const char *sets[] = { "any.thing=1", NULL };
    VXcontext *c = vxCreateContext("bare", 8, 8, sets);
    assert_non_null(c);
    assert_string_equal(vx_context_machine(c), "bare");
    assert_string_equal(vx_context_settings(c)[0], "any.thing=1");
    assert_null(vx_context_settings(c)[1]);
    vxMakeCurrent(c);
    vxClear(VX_COLOR_BUFFER_BIT);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "clear"));
    VXfloat pos[9] = { 0, 0, 0, 1, 0, 0, 0, 1, 0 };
    vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "draw_triangles"));
    uint8_t px[4];
    vxReadPixels(0, 0, 1, 1, VX_RGBA, VX_UNSIGNED_BYTE, px);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "read_pixels"));
    vxSwapBuffers();
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "end_frame"));
    vxFinish();
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    assert_non_null(strstr(vxuErrorDetail(), "finish"));
    assert_int_equal(vxGetFrameCount(), 0);
    assert_int_equal(vxGetError(), VX_INVALID_OPERATION);
    vxMakeCurrent(NULL);
    g_destroyed = 0;
    vxDestroyContext(c);
    assert_int_equal(g_destroyed, 1);
}

/* The viewport rule is the API's, the same on every machine: a corner outside
** the range is refused, one at its edge draws everywhere. */
static void test_viewport_rule_everywhere(void **st)
{
    (void)st;
    static const char *const machines[] = { "reference", "vis48xp" };
    for (int m = 0; m < 2; m++) {
        VXcontext *c = vxCreateContext(machines[m], 64, 64, NULL);
        assert_non_null(c);
        vxMakeCurrent(c);
        vxViewport(-100000, -100000, 4096, 4096);
        assert_int_equal(vxGetError(), VX_INVALID_VALUE);
        printf("  %-9s %s\n", machines[m], vxuErrorDetail());
        VXint vp[4];
        vxGetIntegerv(VX_VIEWPORT, vp);
        assert_int_equal(vp[0], 0);                     /* unchanged */
        vxViewport(-VX_VIEWPORT_ORIGIN_RANGE, -VX_VIEWPORT_ORIGIN_RANGE, 4096, 4096);
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        VXfloat pos[9] = { -1, -1, 0, 1, -1, 0, 0, 1, 0 };
        vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
        vxSwapBuffers();
        vxFinish();
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        vxViewport(VX_VIEWPORT_ORIGIN_RANGE, VX_VIEWPORT_ORIGIN_RANGE, 4096, 4096);
        vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
        vxFinish();
        assert_int_equal(vxGetError(), VX_NO_ERROR);
        vxMakeCurrent(NULL);
        vxDestroyContext(c);
    }
}

/* A context remembers exactly what it was created with. */
static void test_context_remembers(void **st)
{
    (void)st;
    const char *sets[] = { "volchip.chipsets=2", "bus.clock=80MHz", NULL };
    VXcontext *c = vxCreateContext("vis48xp:sim/configs/gsc1x.ini", 8, 8, sets);
    assert_non_null(c);
    assert_string_equal(vx_context_machine(c), "vis48xp:sim/configs/gsc1x.ini");
    const char *const *s = vx_context_settings(c);
    assert_string_equal(s[0], "volchip.chipsets=2");
    assert_string_equal(s[1], "bus.clock=80MHz");
    assert_null(s[2]);
    vxDestroyContext(c);
    c = vxCreateContext(NULL, 8, 8, NULL);
    assert_string_equal(vx_context_machine(c), "reference");
    assert_null(vx_context_settings(c)[0]);
    vxDestroyContext(c);
    assert_null(vx_context_machine(NULL));
}

/* ---- two threads creating contexts and drawing at once ---- */

typedef struct worker {
    const char *machine;
    double      sim_s;
    char        config[64];
    int         ok;
} worker;

static void *work(void *arg)
{
    worker *w = arg;
    for (int round = 0; round < 3; round++) {
        VXcontext *c = vxCreateContext(w->machine, 16, 16, NULL);
        if (!c)
            return NULL;
        vxMakeCurrent(c);
        vxClear(VX_COLOR_BUFFER_BIT | VX_DEPTH_BUFFER_BIT);
        VXfloat pos[9] = { -1, -1, 0, 1, -1, 0, 0, 1, 0 };
        vxDrawTriangles(VX_TRIANGLES, 3, pos, NULL, NULL);
        vxSwapBuffers();
        vxFinish();
        VXcounter t;
        if (vxGetError() != VX_NO_ERROR || !vxGetCounterByName(0, "summary.sim_time_s", &t))
            return NULL;
        w->sim_s = t.d;
        snprintf(w->config, sizeof w->config, "%.63s", vxGetConfiguration());
        vxMakeCurrent(NULL);
        vxDestroyContext(c);
    }
    w->ok = 1;
    return NULL;
}

static void test_two_threads(void **st)
{
    (void)st;
    worker w[2] = { { "vis48xp", 0, "", 0 }, { "vis48xp", 0, "", 0 } };
    pthread_t t[2];
    for (int i = 0; i < 2; i++)
        assert_int_equal(pthread_create(&t[i], NULL, work, &w[i]), 0);
    for (int i = 0; i < 2; i++)
        pthread_join(t[i], NULL);
    assert_true(w[0].ok && w[1].ok);
    printf("  both threads: %.9f s simulated\n", w[0].sim_s);
    assert_true(w[0].sim_s > 0);
    assert_true(w[0].sim_s == w[1].sim_s);
    assert_string_equal(w[0].config, w[1].config);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        /* First, while nothing in the process has built a machine yet: the first
        ** creations race for any state set up lazily. */
        cmocka_unit_test(test_two_threads),
        cmocka_unit_test(test_builtin_list),
        cmocka_unit_test(test_machine_strings),
        cmocka_unit_test(test_gsc1x_matches_its_ini),
        cmocka_unit_test(test_register_and_missing_ops),
        cmocka_unit_test(test_context_remembers),
        cmocka_unit_test(test_viewport_rule_everywhere),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
