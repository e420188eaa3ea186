/*
** tests/test_vxsim_machines.c -- the vxsim command's machine options, run as a
** user would: `vxsim machines`, `--machine`, `--config` with and without
** `[machine] kind`, `config --dump` of each, a machine with no frames refused,
** and `replay --machine recorded` rebuilding exactly the machine a trace was
** captured on (its machine string and settings), checked in the JSON it writes.
*/
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <sys/wait.h>

#include "api/voxelator.h"

static char vxsim[512];
static char tmp[64];

static int run(const char *args, char *out, size_t outlen)
{
    char cmd[2048], log[128];
    snprintf(log, sizeof log, "%s/out.txt", tmp);
    snprintf(cmd, sizeof cmd, "%s %s >%s 2>&1", vxsim, args, log);
    int rc = system(cmd);
    rc = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    FILE *f = fopen(log, "r");
    size_t n = f ? fread(out, 1, outlen - 1, f) : 0;
    if (f)
        fclose(f);
    out[n] = '\0';
    printf("$ vxsim %s -> %d\n%s", args, rc, out);
    return rc;
}

static cJSON *load_json(const char *path)
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    static char buf[1 << 22];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    cJSON *j = cJSON_Parse(buf);
    assert_non_null(j);
    return j;
}

static double cfg_num(cJSON *root, const char *sec, const char *key)
{
    cJSON *c = cJSON_GetObjectItemCaseSensitive(root, "config");
    cJSON *v = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(c, sec), key);
    assert_true(cJSON_IsNumber(v));
    return v->valuedouble;
}

static void test_machines_listed_and_chosen(void **st)
{
    (void)st;
    char out[1 << 16], args[512];
    assert_int_equal(run("machines", out, sizeof out), 0);
    assert_non_null(strstr(out, "reference"));
    assert_non_null(strstr(out, "vis48xp"));
    assert_non_null(strstr(out, "gsc1x"));
    /* The gsc1x machine is vis48xp's defaults with gsc1x.ini. */
    assert_int_equal(run("config --dump --machine gsc1x", out, sizeof out), 0);
    assert_non_null(strstr(out, "edges = 1"));
    char a[1 << 16];
    assert_int_equal(run("config --dump --machine vis48xp --config sim/configs/gsc1x.ini", a, sizeof a), 0);
    assert_non_null(strstr(a, "edges = 1"));
    /* A file naming its kind. */
    char ini[128];
    snprintf(ini, sizeof ini, "%s/kind.ini", tmp);
    FILE *f = fopen(ini, "w");
    fputs("[machine]\nkind = gsc1x\n\n[volchip]\nchipsets = 2\n", f);
    fclose(f);
    snprintf(args, sizeof args, "run --scene resident --scale 8 --frames 1 --timing-only --quiet --config %s"
             " --stats %s/k.json", ini, tmp);
    assert_int_equal(run(args, out, sizeof out), 0);
    snprintf(args, sizeof args, "%s/k.json", tmp);
    cJSON *j = load_json(args);
    assert_true(cfg_num(j, "bus", "edges") == 1);
    assert_true(cfg_num(j, "volchip", "chipsets") == 2);
    cJSON_Delete(j);
    /* Errors: an unknown machine, the reference (no frames), recorded outside replay. */
    assert_int_equal(run("run --machine nosuch --quiet", out, sizeof out), 2);
    assert_non_null(strstr(out, "nosuch"));
    assert_int_equal(run("run --machine reference --scale 8 --frames 1 --quiet", out, sizeof out), 2);
    assert_non_null(strstr(out, "no frames"));
    assert_int_equal(run("run --machine recorded --quiet", out, sizeof out), 2);
    assert_non_null(strstr(out, "recorded"));
}

/* Capture on vis48xp with two chipsets, replay with --machine recorded. */
static void test_replay_recorded_machine(void **st)
{
    (void)st;
    char trace[128], args[512], out[1 << 16];
    snprintf(trace, sizeof trace, "%s/t.vxt", tmp);
    assert_int_equal(vxBeginCapture(trace), VX_NO_ERROR);
    const char *sets[] = { "volchip.chipsets=2", "run.image=false", NULL };
    VXcontext *c = vxCreateContext("vis48xp", 32, 32, sets);
    assert_non_null(c);
    static unsigned char vox[32 * 32 * 32];
    for (size_t i = 0; i < sizeof vox; i++)
        vox[i] = (unsigned char)(i * 7);
    VXUblocks b;
    assert_int_equal(vxuBuildBlocks(VX_INTENSITY8, 32, 32, 32, vox, NULL, 32, &b), VX_NO_ERROR);
    vxVolumeSize(32, 32, 32);
    vxMatrixMode(VX_PROJECTION);
    vxOrtho(-24, 24, -24, 24, -100, 100);
    vxMatrixMode(VX_MODELVIEW);
    vxTranslated(-16, -16, -16);
    vxViewport(0, 0, 32, 32);
    for (int f = 0; f < 2; f++) {
        vxClear(VX_COLOR_BUFFER_BIT);
        vxDrawVolume(b.count, (const void *const *)b.blocks, b.actions, b.sizes);
        vxSwapBuffers();
    }
    vxFinish();
    assert_int_equal(vxGetError(), VX_NO_ERROR);
    vxDestroyContext(c);
    assert_int_equal(vxEndCapture(), VX_NO_ERROR);
    vxuFreeBlocks(&b);

    snprintf(args, sizeof args, "replay %s --machine recorded --quiet --stats %s/r.json", trace, tmp);
    assert_int_equal(run(args, out, sizeof out), 0);
    snprintf(args, sizeof args, "%s/r.json", tmp);
    cJSON *j = load_json(args);
    assert_true(cfg_num(j, "volchip", "chipsets") == 2);
    assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "frames")), 2);
    cJSON_Delete(j);
    /* Without it, the replayer's own machine: the default board, one chipset. */
    snprintf(args, sizeof args, "replay %s --timing-only --quiet --stats %s/d.json", trace, tmp);
    assert_int_equal(run(args, out, sizeof out), 0);
    snprintf(args, sizeof args, "%s/d.json", tmp);
    j = load_json(args);
    assert_true(cfg_num(j, "volchip", "chipsets") == 1);
    cJSON_Delete(j);
    /* --set still goes over the recorded settings. */
    snprintf(args, sizeof args, "replay %s --machine recorded --set volchip.chipsets=4 --quiet --stats %s/s.json",
             trace, tmp);
    assert_int_equal(run(args, out, sizeof out), 0);
    snprintf(args, sizeof args, "%s/s.json", tmp);
    j = load_json(args);
    assert_true(cfg_num(j, "volchip", "chipsets") == 4);
    cJSON_Delete(j);
}

/* The replay limits on the command line: each stops a replay past it with an
** error naming the limit (exit 3); a bad value is a usage error; 0 is no limit. */
static void test_replay_limits_options(void **st)
{
    (void)st;
    char out[1 << 16];
    assert_int_equal(run("replay traces/ct_viewer.vxt --quiet --max-work 1000", out, sizeof out), 3);
    assert_non_null(strstr(out, "max_work = 1000"));
    assert_int_equal(run("replay traces/ct_viewer.vxt --quiet --max-memory 1KiB", out, sizeof out), 3);
    assert_non_null(strstr(out, "max_memory = 1024"));
    assert_int_equal(run("replay traces/ct_viewer.vxt --quiet --max-memory lots", out, sizeof out), 2);
    assert_int_equal(run("replay traces/ct_viewer.vxt --quiet --max-seconds -1", out, sizeof out), 2);
    assert_int_equal(run("replay traces/ct_viewer.vxt --quiet --timing-only --max-work 0 --max-memory 0"
                         " --max-seconds 0", out, sizeof out), 0);
    assert_int_equal(run("run --max-work 5 --quiet", out, sizeof out), 2);   /* replay only */
    char vt[600], cmd[1400];
    snprintf(vt, sizeof vt, "%s", vxsim);
    char *p = strstr(vt, "/vxsim");
    strcpy(p, "/vxtrace");
    snprintf(cmd, sizeof cmd, "%s verify traces/ct_viewer.vxt --max-work 1000 >%s/v.txt 2>&1", vt, tmp);
    int rc = system(cmd);
    assert_int_equal(WEXITSTATUS(rc), 3);
    snprintf(cmd, sizeof cmd, "%s info traces/ct_viewer.vxt --max-work 5 >%s/v.txt 2>&1", vt, tmp);
    rc = system(cmd);
    assert_int_equal(WEXITSTATUS(rc), 2);
}

int main(int argc, char **argv)
{
    (void)argc;
    snprintf(vxsim, sizeof vxsim, "%s", argv[0]);       /* build/tests/X -> build/vxsim */
    char *p = strstr(vxsim, "/tests/");
    if (p)
        strcpy(p, "/vxsim");
    snprintf(tmp, sizeof tmp, "/tmp/vxsim_machines_XXXXXX");
    if (!mkdtemp(tmp))
        return 1;
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_machines_listed_and_chosen),
        cmocka_unit_test(test_replay_recorded_machine),
        cmocka_unit_test(test_replay_limits_options),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", tmp);     /* the directory this test made */
    if (system(cmd) != 0)
        return 1;
    return rc;
}
