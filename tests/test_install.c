/*
** tests/test_install.c -- the library as a program outside the tree sees it:
** `make install` into a fresh prefix, then two programs built with only
** `pkg-config --cflags --libs vxsim` against the installed headers and library:
**   tests/install/counters_client.c  a vis48xp context drawn for two frames, printing
**                                    simulated time, voxels/s, cache misses and bus
**                                    saturation from the public counters;
**   tests/install/toy_machine.c      docs/architecture.md's "Adding a machine": a
**                                    machine registered from outside, drawn, counted.
** Both run without LD_LIBRARY_PATH: pkg-config's Libs carry the prefix's lib as a
** run path. The machine INI files land where the docs say (share/vxsim/configs).
** The first program's figures must equal the same scene run here, in-process; the
** toy's must follow from its own rule (voxels / rate). Run from the repository root.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/voxelator.h"

static char g_prefix[64];

static void sh(const char *cmd)
{
    printf("$ %s\n", cmd);
    int rc = system(cmd);
    if (rc != 0)
        system("cat /tmp/vxsim_install.log");
    assert_int_equal(rc, 0);
}

/* Install once into a fresh prefix (the parent make's jobserver is not ours). */
static int setup(void **st)
{
    (void)st;
    snprintf(g_prefix, sizeof g_prefix, "/tmp/vxsim_install_XXXXXX");
    if (!mkdtemp(g_prefix))
        return 1;
    char cmd[512];
    snprintf(cmd, sizeof cmd, "env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make --no-print-directory SAN=0 install"
             " PREFIX=%s >/tmp/vxsim_install.log 2>&1", g_prefix);
    printf("$ %s\n", cmd);
    return system(cmd) == 0 ? 0 : 1;
}

static int teardown(void **st)
{
    (void)st;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", g_prefix);   /* the prefix this test made */
    return system(cmd) == 0 ? 0 : 1;
}

/* Build tests/install/NAME.c with pkg-config only and run it; its output, malloc'd. */
static char *build_and_run(const char *name)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "PKG_CONFIG_PATH=%s/lib/pkgconfig cc -std=c11 -Wall -Wextra -Werror"
             " tests/install/%s.c $(PKG_CONFIG_PATH=%s/lib/pkgconfig pkg-config --cflags --libs vxsim)"
             " -o %s/%s >/tmp/vxsim_install.log 2>&1", g_prefix, name, g_prefix, g_prefix, name);
    sh(cmd);
    char out[128];
    snprintf(out, sizeof out, "%s/%s.out", g_prefix, name);
    /* no LD_LIBRARY_PATH: the run path pkg-config gave finds the prefix's libvxsim.so */
    snprintf(cmd, sizeof cmd, "env -u LD_LIBRARY_PATH %s/%s >%s 2>/tmp/vxsim_install.log", g_prefix, name, out);
    sh(cmd);
    snprintf(cmd, sizeof cmd, "env -u LD_LIBRARY_PATH ldd %s/%s | grep -F 'libvxsim.so => %s/lib/libvxsim.so'"
             " >/tmp/vxsim_install.log 2>&1", g_prefix, name, g_prefix);
    sh(cmd);
    FILE *f = fopen(out, "r");
    assert_non_null(f);
    char *text = calloc(1, 65536);
    size_t n = fread(text, 1, 65535, f);
    fclose(f);
    text[n] = '\0';
    printf("%s", text);
    return text;
}

static void test_headers_installed(void **st)
{
    (void)st;
    static const char *const h[] = { "voxelator.h", "api/voxelator.h", "api/vx_state.h",
                                     "api/vx_backend.h", "api/vx_machine.h", "sim/stats.h",
                                     "sim/frames.h" };
    for (size_t i = 0; i < sizeof h / sizeof h[0]; i++) {
        char p[256];
        snprintf(p, sizeof p, "%s/include/vxsim/%s", g_prefix, h[i]);
        assert_int_equal(access(p, R_OK), 0);
    }
}

/* The same scene in-process: the figures the installed client must print. */
static void expected_client_lines(char *buf, size_t len)
{
    enum { N = 64 };
    VXcontext *ctx = vxCreateContext("vis48xp", 128, 128, NULL);
    assert_non_null(ctx);
    vxMakeCurrent(ctx);
    unsigned char *vox = malloc((size_t)N * N * N);
    for (int i = 0; i < N * N * N; i++)
        vox[i] = (unsigned char)(40 + (i % N + 2 * (i / N % N) + 3 * (i / N / N)) % 100);
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, N, N, N, vox, NULL, 32, &b), VX_NO_ERROR);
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
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    size_t o = (size_t)snprintf(buf, len, "frames: %d\n", vxGetFrameCount());
    for (VXint f = 0; f < 2; f++) {
        VXcounter t, v, m, s, bn;
        assert_true(vxGetCounterByName(f, "summary.sim_time_s", &t));
        assert_true(vxGetCounterByName(f, "summary.voxels_per_s", &v));
        assert_true(vxGetCounterByName(f, "summary.cache.misses", &m));
        assert_true(vxGetCounterByName(f, "summary.bus.saturated_fraction", &s));
        assert_true(vxGetCounterByName(f, "summary.bottleneck", &bn));
        o += (size_t)snprintf(buf + o, len - o, "frame %d: simulated time %.9f s, voxels/s %.17g, cache"
                              " misses %.0f, bus saturation %.17g, bottleneck %s\n", f, t.d, v.d, m.d,
                              s.d, bn.s);
    }
    vxuFreeBlocks(&b);
    free(vox);
    vxDestroyContext(ctx);
}

static void test_counters_client(void **st)
{
    (void)st;
    char *out = build_and_run("counters_client");
    char want[2048];
    expected_client_lines(want, sizeof want);
    assert_string_equal(out, want);
    assert_non_null(strstr(out, "cache misses 8"));     /* 8 blocks load on the first frame */
    free(out);
    /* The trace recorder installs itself in the shared library too: VX_TRACE captures. */
    char cmd[1024], trace[128];
    snprintf(trace, sizeof trace, "%s/client.vxt", g_prefix);
    snprintf(cmd, sizeof cmd, "env -u LD_LIBRARY_PATH VX_TRACE=%s %s/counters_client >/dev/null 2>/tmp/vxsim_install.log"
             " && %s/bin/vxtrace info %s >/tmp/vxsim_install.log 2>&1", trace, g_prefix, g_prefix, trace);
    sh(cmd);
    assert_int_equal(access(trace, R_OK), 0);
}

/* The machine descriptions: installed as docs/api.md says, identical to the tree's,
** and usable as "NAME:FILE.ini" from the prefix. */
static char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    char *t = calloc(1, 1 << 20);
    *n = fread(t, 1, (1 << 20) - 1, f);
    fclose(f);
    return t;
}

static void test_configs_installed(void **st)
{
    (void)st;
    size_t n;
    char *doc = slurp("docs/api.md", &n);
    const char *where = "PREFIX/share/vxsim/configs/";
    printf("docs/api.md names %s: %s\n", where, strstr(doc, where) ? "yes" : "no");
    assert_non_null(strstr(doc, where));
    free(doc);
    static const char *const ini[] = { "vis48xp.ini", "gsc1x.ini" };
    for (size_t i = 0; i < 2; i++) {
        char p[256], q[256];
        snprintf(p, sizeof p, "%s/share/vxsim/configs/%s", g_prefix, ini[i]);
        snprintf(q, sizeof q, "sim/configs/%s", ini[i]);
        size_t na, nb;
        char *a = slurp(p, &na), *b = slurp(q, &nb);
        assert_true(na == nb && memcmp(a, b, na) == 0);
        free(a);
        free(b);
    }
    char m[300];
    snprintf(m, sizeof m, "vis48xp:%s/share/vxsim/configs/gsc1x.ini", g_prefix);
    VXcontext *c = vxCreateContext(m, 8, 8, NULL);
    if (!c)
        printf("%s: %s\n", m, vxCreateError());
    assert_non_null(c);
    vxDestroyContext(c);
}

static void test_toy_machine(void **st)
{
    (void)st;
    char *out = build_and_run("toy_machine");
    assert_non_null(strstr(out, "machine: toy board (one chip) (timing only)\nframes: 3\n"));
    /* Frame f skips f + 1 blocks of 16^3 of the 64^3 volume; the chip runs 2e8 voxels/s. */
    for (int f = 0; f < 3; f++) {
        unsigned long long skipped = 4096ull * (unsigned long long)(f + 1), done = 262144ull - skipped;
        char line[256];
        snprintf(line, sizeof line, "frame %d: %.9f s, %llu voxels processed, %llu skipped, bottleneck toy chip\n",
                 f, (double)done / 2e8, done, skipped);
        assert_non_null(strstr(out, line));
    }
    free(out);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_headers_installed),
        cmocka_unit_test(test_counters_client),
        cmocka_unit_test(test_toy_machine),
        cmocka_unit_test(test_configs_installed),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
